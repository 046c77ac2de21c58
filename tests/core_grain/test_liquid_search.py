"""The complete liquid search: orbits found by independent routes, order of the starts,
the homoclinic lower end, and how the period-one orbit ends (issue 12)."""

import math

import numpy as np
import pytest

from core_grain.liquid_search import (
    find_liquid,
    homoclinic_mu,
    passes_summit,
    summit_start,
)
from core_grain.orbits import find_orbit, liquid_state
from core_grain.params import GrainParams
from core_grain.transition_points import end_kind, find_mu_d, transitions

# cheap options for the transitions calls: mu_inf is not what these tests are about
CHEAP = dict(tol_mu=1e-6, n_fit=3, n_grains_inf=60)

# the comparisons with independent routes take about a minute: their own tier (-m search),
# which CI runs after the quick tier
search = pytest.mark.search


def continued_in_e(f: float, mu: float, e_to: float, de: float = 0.01):
    """Independent route: the stable orbit at (e = 0, mu), continued in e in small steps.

    Returns {e: orbit} for every e reached with a stable orbit (the continuation stops
    at the first e where the orbit is lost or unstable).
    """
    p = GrainParams(mu=mu, e=0.0, f=f)
    st = liquid_state(p, n_grains=60)
    assert st.orbit is not None, "no liquid orbit at e = 0"
    assert st.orbit.stable
    out, z = {0.0: st.orbit}, st.orbit.z
    for e in np.arange(de, e_to + 1e-12, de):
        o = find_orbit(GrainParams(mu=mu, e=round(float(e), 10), f=f), z)
        if not (o.status == "converged" and o.stable):
            break
        out[round(float(e), 10)] = o
        z = o.z
    return out


@pytest.fixture(scope="module")
def ladder_f025():
    # mu = 0.178 lies in the liquid window up to e = 0.85 at f = 0.25
    return continued_in_e(0.25, 0.178, 0.85)


@pytest.fixture(scope="module")
def ladder_f01():
    # mu = 0.18 lies in the liquid window up to e = 0.8 at f = 0.1
    return continued_in_e(0.1, 0.18, 0.8)


@search
@pytest.mark.parametrize(("f", "e"), [(0.25, 0.5), (0.25, 0.7), (0.25, 0.8), (0.25, 0.85)])
def test_orbit_continued_in_e_is_found_by_transitions_f025(ladder_f025, f, e):
    assert e in ladder_f025, f"the independent continuation did not reach e={e}"
    t = transitions(GrainParams(e=e, f=f), **CHEAP)
    assert t.status == "converged", t.message
    # the independently found stable orbit lies inside the window transitions reports
    assert t.mu_d < 0.178 <= t.mu_p1 + 1e-6


@search
@pytest.mark.parametrize("e", [0.6, 0.8])
def test_orbit_continued_in_e_is_found_by_transitions_f01(ladder_f01, e):
    assert e in ladder_f01, f"the independent continuation did not reach e={e}"
    t = transitions(GrainParams(e=e, f=0.1), **CHEAP)
    assert t.status == "converged", t.message
    assert t.mu_d < 0.18 <= t.mu_p1 + 1e-6


@search
def test_a_push_misses_what_the_summit_finds():
    """e = 0.8, f = 0.25: no push of the grid reaches the liquid, the summit start does."""
    p = GrainParams(e=0.8, f=0.25)
    by_push = find_liquid(p, ("push",))
    assert by_push.orbit is None
    by_summit = find_liquid(p, ("summit",))
    assert by_summit.orbit is not None
    assert by_summit.start == "summit"
    assert by_summit.orbit.multiplier < 1.0


@pytest.mark.parametrize(("e", "f"), [(0.0, 0.0), pytest.param(0.85, 0.25, marks=search)])
def test_same_transitions_whatever_the_order_of_the_starts(e, f):
    p = GrainParams(e=e, f=f)
    a = transitions(p, tol_mu=1e-6, n_fit=4, starts=("seed", "push", "summit"))
    b = transitions(p, tol_mu=1e-6, n_fit=4, starts=("summit", "seed", "push"))
    assert a.status == b.status == "converged"
    assert a.mu_d == pytest.approx(b.mu_d, abs=2e-6)
    assert a.mu_p1 == pytest.approx(b.mu_p1, abs=2e-6)
    # here bounded motion ends with the period-one orbit (a fold, a non-smooth end)
    assert a.mu_inf == pytest.approx(b.mu_inf, abs=1e-4)


def test_homoclinic_passage_and_orbit_existence_give_the_same_mu_d():
    """Two routes to mu_d: the summit start's passage, and Newton on the orbit."""
    for e, f in ((0.0, 0.0), (0.7, 0.25)):
        p = GrainParams(e=e, f=f)
        mu_h = homoclinic_mu(p)
        orb = find_liquid(p, ("summit",)).orbit
        assert find_mu_d(p, orb.mu, orb.z, 1e-8) == pytest.approx(mu_h, abs=1e-6)
        # and the passage flips there
        assert passes_summit(p.with_mu(mu_h + 1e-6))[0]
        assert not passes_summit(p.with_mu(mu_h - 1e-6))[0]


def test_summit_start_is_past_the_unstable_equilibrium():
    p = GrainParams(mu=0.3)
    x, y, vx, vy, om = summit_start(p, 1e-3)
    assert math.hypot(x, y) == pytest.approx(1.0)
    assert math.atan2(x, y) == pytest.approx(-math.atan(0.3) + 1e-3)
    assert vx == vy == om == 0.0


def test_the_period_one_orbit_ends_in_a_fold_at_e0_f0():
    # e = f = 0: a fold, the multiplier goes to +1; the orbit's velocity there is I_inf
    t = transitions(GrainParams(e=0.0, f=0.0), tol_mu=1e-7, n_fit=4, n_grains_inf=500)
    assert t.p1_end == "fold"
    assert t.p1_multiplier > 0.99
    assert t.mu_inf == t.mu_p1
    assert t.I_inf == t.I_p1


@search
def test_the_period_one_orbit_ends_in_a_flip_at_e05_f025():
    # e = 0.5, f = 0.25: a flip (multiplier -> -1), then a chaotic band up to mu_inf
    t = transitions(GrainParams(e=0.5, f=0.25), tol_mu=1e-6, n_fit=4, n_grains_inf=200)
    assert t.p1_end == "period-doubling"
    assert t.p1_multiplier < -0.99
    assert t.mu_inf > t.mu_p1 + 0.03


def test_end_kind_classifies_the_multiplier():
    assert end_kind(complex(0.995, 0.0)) == "fold"
    assert end_kind(complex(-0.995, 0.0)) == "period-doubling"
    assert end_kind(complex(0.0, 0.99)) == "torus"
    assert end_kind(complex(-0.16, 0.83)) == "non-smooth"
    assert end_kind(complex(math.nan, 0.0)) == "non-smooth"


@search
def test_no_liquid_only_when_every_start_failed():
    t = transitions(GrainParams(e=0.95, f=0.25), **CHEAP)
    assert t.status == "no-liquid"
    assert t.start == "none"
    assert [s.split(":")[0] for s in t.starts_tried] == ["seed", "summit", "push"]


def test_a_neighbours_orbit_is_a_start():
    # the stable orbit at (e = 0.5, mu = 0.2) is the guess at e = 0.52
    orb = find_liquid(GrainParams(e=0.5, f=0.25), ("push",), mus=[0.2]).orbit
    found = find_liquid(GrainParams(e=0.52, f=0.25), ("seed",), seeds=[(orb.mu, orb.z)])
    assert found.start == "seed"
    assert found.orbit.stable
    assert found.orbit.mu == orb.mu
    assert found.orbit.v != orb.v


def test_bad_starts_name_the_parameter():
    with pytest.raises(ValueError, match="starts"):
        find_liquid(GrainParams(), ("push", "push"))
    with pytest.raises(ValueError, match="starts"):
        find_liquid(GrainParams(), ("hollow",))
    with pytest.raises(ValueError, match="n_grains_inf"):
        transitions(GrainParams(), n_grains_inf=5)
    with pytest.raises(ValueError, match="tol_mu"):
        transitions(GrainParams(), tol_mu=0.0)


@search
def test_fig2_branches_find_the_liquid_where_no_push_does():
    """e = 0.8, f = 0.25: branch 3 of fig. 2 from the summit start, inside the window."""
    from core_grain.sweeps import branches

    p = GrainParams(e=0.8, f=0.25)
    mus = np.linspace(0.17, 0.19, 21)
    liquid = [o for o in branches(p, mus) if o.branch == 3]
    t = transitions(p, **CHEAP)
    inside = mus[(mus > t.mu_d) & (mus < t.mu_p1)]
    assert len(inside) >= 5
    # every grid point inside the stable window has its orbit, and none outside
    assert sorted(o.mu for o in liquid) == pytest.approx(list(inside))
    assert all(o.stable for o in liquid)


@search
def test_eq3_is_not_reported_from_a_window_too_narrow_to_fix_it():
    """e = 0.9, f = 0.25: a window ~1e-5 wide; the fit would sit on its bounds."""
    t = transitions(GrainParams(e=0.9, f=0.25), tol_mu=1e-5, n_fit=6, n_grains_inf=60)
    assert t.status == "converged"
    assert 0.0 < t.mu_p1 - t.mu_d < 1e-4
    assert math.isnan(t.I_d)
    assert math.isnan(t.dmu)
    assert "not fitted" in t.message
