"""The event-driven hybrid integrator: invariants of issue 2 and trajectory evaluation.

Energy (rescaled units, per unit mass): E = (vx^2 + vy^2)/2 + j Omega^2/2 + y - mu x, the
work of the body force (mu, -1) included. It is conserved in rolling without sliding, in
frictionless sliding, in flight, and across elastic frictionless collisions; it never
increases otherwise. Contact phases must satisfy N >= 0 and the Coulomb cone |T| <= f N.
"""

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from scipy.integrate import simpson

from core_grain import orbits
from core_grain.contact import normal_force, rolling_torque
from core_grain.geometry import unit_vectors
from core_grain.integrator import MODE_CODES, simulate
from core_grain.params import GrainParams

# ---------------------------------------------------------------- helpers


def seg_state(p, seg, t):
    """Cartesian state (x, y, vx, vy, omega) on segment ``seg`` at times ``t``."""
    t = np.atleast_1d(np.asarray(t, dtype=float))
    if seg.kind == "flight":
        dt = t - seg.t0
        x = seg.p0[0] + seg.v0[0] * dt + 0.5 * p.mu * dt * dt
        y = seg.p0[1] + seg.v0[1] * dt - 0.5 * dt * dt
        return x, y, seg.v0[0] + p.mu * dt, seg.v0[1] - dt, np.full_like(t, seg.omega)
    if seg.kind == "rest":
        z = np.zeros_like(t)
        return z + seg.p0[0], z + seg.p0[1], z, z, z + seg.omega
    th, w, om, _ = np.atleast_2d(seg.sol(t))
    x, y = seg.grain * p.lam + np.sin(th), np.cos(th)
    return x, y, w * np.cos(th), -w * np.sin(th), om


def energy(p, x, y, vx, vy, om):
    return 0.5 * (vx * vx + vy * vy) + 0.5 * p.j * om * om + y - p.mu * x


def contact_arrays(p, seg, n=201):
    t = np.linspace(seg.t0, seg.t1, n)
    th, w, om, _ = np.atleast_2d(seg.sol(t))
    return t, th, w, om


def pushed(kw, t_end=30.0, **opts):
    p = GrainParams(**kw)
    x0, y0, vx0, vy0 = orbits.push_state(p)
    return simulate(p, x0, y0, vx0, vy0, 0.0, t_end, **opts)


def segments_of(tr, kind):
    segs = [s for s in tr.segments if s.kind == kind and s.t1 > s.t0]
    assert segs, f"no {kind} segment in this run: the check would be vacuous"
    return segs


# ---------------------------------------------------------------- energy

# contact phases in closed form (default) or by DOP853 with root-found events
EXACT = pytest.mark.parametrize("exact", [True, False], ids=["closed_form", "dop853"])

ROLLING = [
    {"mu": 0.3, "f": 10.0},
    {"mu": 0.3, "f": 10.0, "e": 0.5, "j": 0.1},
    {"mu": 0.8, "f": 10.0, "lam": 1.3},
]
SLIDING = [
    {"mu": 0.3, "f": 0.0},
    {"mu": 0.2, "f": 0.0, "e": 0.3},
    {"mu": 0.6, "f": 0.0, "e": 0.0, "lam": 1.3, "j": 0.1},
]


def _max_rel_drift(p, seg):
    t = np.linspace(seg.t0, seg.t1, 201)
    e = energy(p, *seg_state(p, seg, t))
    return np.max(np.abs(e - e[0])) / max(1.0, np.max(np.abs(e)))


@pytest.mark.parametrize("kw", ROLLING)
@EXACT
def test_energy_conserved_rolling_without_sliding(kw, exact):
    tr = pushed(kw, exact_phases=exact)
    drift = max(_max_rel_drift(tr.params, s) for s in segments_of(tr, "roll"))
    assert drift < 1e-10


@pytest.mark.parametrize("kw", SLIDING)
@EXACT
def test_energy_conserved_frictionless_sliding(kw, exact):
    tr = pushed(kw, exact_phases=exact)
    drift = max(_max_rel_drift(tr.params, s) for s in segments_of(tr, "slide"))
    assert drift < 1e-10


@pytest.mark.parametrize("kw", [{"mu": 0.2}, {"mu": 0.4, "lam": 1.2, "j": 0.1}])
def test_energy_conserved_elastic_frictionless_run(kw):
    """e = 1, f = 0: flights, slides and collisions all conserve E, over the whole run."""
    tr = pushed({**kw, "e": 1.0, "f": 0.0}, t_end=20.0)
    p = tr.params
    assert tr.counts["collisions"] >= 5
    e0 = energy(p, *seg_state(p, tr.segments[0], 0.0))[0]
    worst, scale = 0.0, 1.0
    for seg in tr.segments:
        e = energy(p, *seg_state(p, seg, np.linspace(seg.t0, seg.t1, 51)))
        scale = max(scale, np.max(np.abs(e)))
        worst = max(worst, np.max(np.abs(e - e0)))
    for ev in tr.events:  # the state right after each collision
        worst = max(worst, abs(energy(p, ev.x, ev.y, ev.vx, ev.vy, ev.omega) - e0))
    assert worst / scale < 1e-10


@pytest.mark.parametrize(
    "kw",
    [
        {"mu": 0.3, "e": 0.0, "f": 0.0},
        {"mu": 0.3, "e": 0.5, "f": 0.25, "j": 0.1},
        {"mu": 0.35, "e": 0.0, "f": 0.25},
        {"mu": 0.45, "e": 0.9, "f": 0.1},
    ],
)
def test_energy_never_increases(kw):
    tr = pushed(kw)
    p = tr.params
    t = np.linspace(0.0, tr.t_end, 20001)
    idx = np.clip(np.searchsorted([s.t0 for s in tr.segments], t, side="right") - 1, 0, None)
    e = np.empty_like(t)
    for k in np.unique(idx):
        m = idx == k
        e[m] = energy(p, *seg_state(p, tr.segments[k], t[m]))
    scale = max(1.0, np.max(np.abs(e)))
    assert np.max(np.diff(e)) <= 1e-10 * scale
    assert e[-1] < e[0]  # and it does dissipate


# ---------------------------------------------------------------- contact forces

CONE_RUNS = [
    {"mu": 0.3, "f": 10.0},
    {"mu": 0.35, "f": 0.25},
    {"mu": 0.3, "f": 0.5, "e": 0.2, "j": 0.1},
    {"mu": 0.25, "f": 0.2},
    {"mu": 0.8, "f": 0.5, "lam": 1.3},
]


@pytest.mark.parametrize("kw", CONE_RUNS)
@EXACT
def test_coulomb_cone_holds_while_rolling(kw, exact):
    tr = pushed(kw, exact_phases=exact)
    p = tr.params
    for seg in segments_of(tr, "roll"):
        _, th, w, om = contact_arrays(p, seg)
        n = np.array([normal_force(a, b, p.mu) for a, b in zip(th, w, strict=True)])
        tq = np.array([rolling_torque(a, p.mu, p.j) for a in th])
        assert np.all(np.abs(tq) <= p.f * n + 1e-9)
        np.testing.assert_allclose(om, 2.0 * w, atol=1e-9)  # no slip


@pytest.mark.parametrize("kw", CONE_RUNS)
def test_sliding_friction_saturates_cone_and_opposes_slip(kw):
    """On a slide, T = -sign(s) f N: the spin gains sign(s) f int(N) dt / (2 j)."""
    tr = pushed(kw)
    p = tr.params
    for seg in segments_of(tr, "slide"):
        t, th, w, om = contact_arrays(p, seg, n=2001)
        s = w - 0.5 * om
        sigma = math.copysign(1.0, s[len(s) // 2])
        assert np.all(sigma * s[1:-1] > -1e-12)  # the slip keeps its sign (stick ends it)
        n = np.cos(th) - p.mu * np.sin(th) - w * w
        impulse = simpson(n, x=t)
        d_om = sigma * p.f * impulse / (2.0 * p.j)
        assert om[-1] - om[0] == pytest.approx(d_om, rel=1e-7, abs=1e-10)
        # and w' = T + sin + mu cos integrates to the same friction impulse
        g_t = simpson(np.sin(th) + p.mu * np.cos(th), x=t)
        tol = 1e-8 * (abs(g_t) + p.f * abs(impulse)) + 1e-10
        assert w[-1] - w[0] == pytest.approx(g_t - sigma * p.f * impulse, abs=tol)


@pytest.mark.parametrize("kw", [*ROLLING, *SLIDING, *CONE_RUNS, {"mu": 0.45, "e": 0.9}])
@EXACT
def test_normal_force_non_negative_in_contact(kw, exact):
    tr = pushed(kw, exact_phases=exact)
    p = tr.params
    contact = [s for s in tr.segments if s.kind in ("roll", "slide") and s.t1 > s.t0]
    assert contact
    for seg in contact:
        _, th, w, _ = contact_arrays(p, seg)
        assert np.min(np.cos(th) - p.mu * np.sin(th) - w * w) >= -1e-9
        # the grain stays on its grain's contact circle, inside that grain's sector
        assert np.all(np.abs(th) <= p.theta_h + 1e-12)


@EXACT
@pytest.mark.parametrize("kw", [*ROLLING, *SLIDING])
def test_contact_phases_satisfy_the_equations_of_motion(kw, exact):
    """theta' = w, and w' = (sin + mu cos)/(1 + 4j) rolling or sin + mu cos sliding (f = 0).

    Central differences of the dense output (step 1e-5): checks the time parametrisation,
    which energy conservation alone does not.
    """
    tr = pushed(kw, exact_phases=exact)
    p = tr.params
    h = 1e-5
    checked = 0
    for seg in tr.segments:
        frictionless_slide = seg.kind == "slide" and p.f == 0.0
        if not (seg.kind == "roll" or frictionless_slide) or seg.t1 - seg.t0 < 10 * h:
            continue
        t = np.linspace(seg.t0 + 2 * h, seg.t1 - 2 * h, 41)
        th, w, om, _ = np.atleast_2d(seg.sol(t))
        thp, wp, _, _ = np.atleast_2d(seg.sol(t + h))
        thm, wm, _, _ = np.atleast_2d(seg.sol(t - h))
        m_eff = 1.0 + 4.0 * p.j if seg.kind == "roll" else 1.0
        np.testing.assert_allclose((thp - thm) / (2 * h), w, atol=1e-7)
        g_t = (np.sin(th) + p.mu * np.cos(th)) / m_eff
        np.testing.assert_allclose((wp - wm) / (2 * h), g_t, atol=1e-7)
        np.testing.assert_allclose(om, 2.0 * w if seg.kind == "roll" else om[0], atol=1e-12)
        checked += 1
    assert checked >= 1


# ---------------------------------------------------------------- static friction


@pytest.mark.parametrize("lam", [1.0, 1.3])
@pytest.mark.parametrize("e", [0.0, 0.5])
@pytest.mark.parametrize("f", [0.0, 0.5])
def test_at_rest_in_hollow_trapped_below_mu_s(lam, e, f):
    mu_s = GrainParams(lam=lam).mu_s
    p = GrainParams(mu=mu_s * (1.0 - 1e-3), e=e, f=f, lam=lam)
    tr = simulate(p, t_end=50.0)
    assert tr.status == "trapped"
    x, y = tr.positions(np.linspace(0.0, 50.0, 101))
    np.testing.assert_allclose(x, 0.5 * lam, atol=1e-12)
    np.testing.assert_allclose(y, math.cos(p.theta_h), atol=1e-12)
    assert np.all(tr.modes(np.linspace(0.0, 50.0, 11)) == MODE_CODES["rest"])


@pytest.mark.parametrize("lam", [1.0, 1.3])
@pytest.mark.parametrize("e", [0.0, 0.5])
def test_released_just_above_hollow_falls_back_and_is_trapped(lam, e):
    # at rest on grain 1, 1e-5 rad up from the hollow: gravity pulls it back (mu < mu_s)
    mu_s = GrainParams(lam=lam).mu_s
    p = GrainParams(mu=mu_s * (1.0 - 1e-3), e=e, f=0.5, lam=lam)
    th = -p.theta_h + 1e-5
    tr = simulate(p, lam + math.sin(th), math.cos(th), 0.0, 0.0, 0.0, t_end=200.0)
    assert tr.status == "trapped"
    assert tr.final[0] == pytest.approx(0.5 * lam, abs=1e-12)
    assert tr.counts["collisions"] >= 1


@pytest.mark.parametrize("lam", [1.0, 1.3])
@pytest.mark.parametrize("f", [0.0, 0.5])
def test_at_rest_in_hollow_leaves_above_mu_s(lam, f):
    mu_s = GrainParams(lam=lam).mu_s
    p = GrainParams(mu=mu_s * (1.0 + 1e-3), e=0.0, f=f, lam=lam)
    tr = simulate(p, t_end=100.0)
    assert tr.status == "completed"
    assert tr.final[0] > 0.5 * lam + 2.0 * lam  # crossed at least two more grains
    assert all(ev.kind != "trapped" for ev in tr.events)


# ---------------------------------------------------------------- tolerance


@pytest.mark.parametrize(
    "kw",
    [
        {"mu": 0.3, "e": 0.0, "f": 0.0},
        {"mu": 0.3, "e": 0.5, "f": 0.25, "j": 0.1},
        {"mu": 0.3, "e": 0.0, "f": 10.0},
    ],
)
@EXACT
def test_tightening_tolerance_tenfold_changes_nothing(kw, exact):
    a = pushed(kw, t_end=40.0, rtol=1e-11, exact_phases=exact)
    b = pushed(kw, t_end=40.0, rtol=1e-12, exact_phases=exact)
    assert [ev.kind for ev in a.events] == [ev.kind for ev in b.events]
    assert len(a.events) >= 20
    dt = max(abs(ea.t - eb.t) for ea, eb in zip(a.events, b.events, strict=True))
    assert dt < 1e-9
    np.testing.assert_allclose(a.final, b.final, rtol=0, atol=1e-9)
    t = np.linspace(0.0, 40.0, 4001)
    np.testing.assert_allclose(a.positions(t), b.positions(t), rtol=0, atol=1e-9)
    assert a.rtol == 1e-11
    assert b.rtol == 1e-12


# ---------------------------------------------------------------- periodic orbits


def _impacts(p, z, n_grains):
    """Forward run from post-collision state z on grain 0: first impact on each new grain."""
    th, rd, w, om = z
    (urx, ury), (utx, uty) = unit_vectors(th)
    rows, seen = [], {"max": 0}

    def stop(ev):
        if ev.kind == "collision" and ev.grain > seen["max"]:
            seen["max"] = ev.grain
            t1 = math.atan2(ev.x - ev.grain * p.lam, ev.y)
            (a, b), (c, d) = unit_vectors(t1)
            rows.append([ev.t, ev.grain, t1, ev.vx * a + ev.vy * b, ev.vx * c + ev.vy * d])
            return len(rows) >= n_grains
        return False

    simulate(
        p, math.sin(th), math.cos(th), rd * urx + w * utx, rd * ury + w * uty, om, 200.0, stop=stop
    )
    return np.array(rows)


@pytest.fixture(scope="module")
def liquid03():
    return orbits.liquid_state(GrainParams(mu=0.3), n_grains=60)


def test_liquid_orbit_is_a_stable_fixed_point(liquid03):
    p = GrainParams(mu=0.3)
    ls = liquid03
    assert ls.kind == "periodic"
    orb = ls.orbit
    assert orb.status == "converged"
    assert orb.residual < 1e-9
    assert orb.stable
    assert 0.0 < orb.multiplier < 1.0
    assert orb.v == pytest.approx(p.lam / orb.period, rel=1e-14)
    # independent forward run: the same post-collision state on every grain, one period apart
    rows = _impacts(p, orb.z, 4)
    np.testing.assert_array_equal(rows[:, 1], [1, 2, 3, 4])
    np.testing.assert_allclose(rows[:, 2:], np.tile(orb.z[:3], (4, 1)), atol=1e-9)
    np.testing.assert_allclose(np.diff(rows[:, 0]), orb.period, atol=1e-9)
    assert rows[0, 0] == pytest.approx(orb.period, abs=1e-9)


def test_liquid_orbit_perturbation_decays_at_the_floquet_rate(liquid03):
    p = GrainParams(mu=0.3)
    orb = liquid03.orbit
    rows = _impacts(p, orb.z + np.array([0.0, 0.0, 1e-3, 0.0]), 8)
    dev = np.max(np.abs(rows[:, 2:] - orb.z[:3]), axis=1)
    assert dev[-1] < 1e-3 * dev[0]
    np.testing.assert_allclose(dev[-3:] / dev[-4:-1], orb.multiplier, rtol=1e-3)


@pytest.mark.parametrize("e", [0.0, 0.5])
@pytest.mark.parametrize("f", [0.0, 0.25])
def test_branch4_matches_eq4_with_f0_and_is_an_unstable_fixed_point(e, f):
    # with omega = 2 w the slip vanishes at impact, so the f = 0 formula holds for any f
    mu = 0.3
    p = GrainParams(mu=mu, e=e, f=f)
    v_eq4 = math.sqrt((1.0 + mu * mu) * (1.0 - e) / (2.0 * mu * (1.0 + e)))
    period, z = orbits.branch4_exact(p)
    assert 1.0 / period == pytest.approx(v_eq4, rel=1e-14)
    # the impact is where the body force is normal to the contact: tan(theta) = -mu
    assert z[0] == pytest.approx(-math.atan(mu), rel=1e-14)
    orb = orbits.branch4(p)
    assert orb.status == "converged"
    assert orb.residual < 1e-9
    assert orb.v == pytest.approx(v_eq4, rel=1e-9)
    assert not orb.stable
    assert orb.multiplier > 1.0
    # forward runs: exactly on the orbit it repeats; a 1e-7 kick grows by the multiplier
    rows = _impacts(p, z, 3)
    np.testing.assert_allclose(rows[:, 2:], np.tile(z[:3], (3, 1)), atol=1e-9)
    rows = _impacts(p, z + np.array([0.0, 0.0, 1e-7, 0.0]), 8)
    dev = np.max(np.abs(rows[:, 2:] - z[:3]), axis=1)
    assert dev[-1] > 5.0 * dev[0]
    np.testing.assert_allclose(dev[-3:] / dev[-4:-1], orb.multiplier, rtol=2e-2)


# ---------------------------------------------------------------- trajectory evaluation


EVAL_RUNS = [
    {"mu": 0.3, "f": 10.0},
    {"mu": 0.3, "e": 0.5, "f": 0.25, "j": 0.1},
    {"mu": 0.45, "e": 0.9},
]


@pytest.mark.parametrize("kw", EVAL_RUNS)
def test_positions_continuous_across_segments(kw):
    tr = pushed(kw)
    p = tr.params
    assert len(tr.segments) >= 5
    for a, b in zip(tr.segments[:-1], tr.segments[1:], strict=True):
        assert a.t1 == pytest.approx(b.t0, abs=1e-15)
        xa, ya, *_ = seg_state(p, a, a.t1)
        xb, yb, *_ = seg_state(p, b, b.t0)
        assert abs(xa[0] - xb[0]) < 1e-9
        assert abs(ya[0] - yb[0]) < 1e-9
        # positions() itself straddling the boundary
        x, y = tr.positions([max(b.t0 - 1e-10, 0.0), b.t0, b.t0 + 1e-10])
        assert np.max(np.abs(np.diff(x))) < 1e-8
        assert np.max(np.abs(np.diff(y))) < 1e-8


@pytest.mark.parametrize("kw", EVAL_RUNS)
def test_velocity_continuous_except_at_collisions(kw):
    tr = pushed(kw)
    p = tr.params
    for a, b in zip(tr.segments[:-1], tr.segments[1:], strict=True):
        if any(ev.t == b.t0 and ev.kind == "collision" for ev in tr.events):
            continue
        sa = np.array([v[0] for v in seg_state(p, a, a.t1)])
        sb = np.array([v[0] for v in seg_state(p, b, b.t0)])
        np.testing.assert_allclose(sa, sb, atol=1e-9)


@pytest.mark.parametrize("kw", EVAL_RUNS)
def test_events_lie_on_the_trajectory(kw):
    tr = pushed(kw)
    t = np.array([ev.t for ev in tr.events])
    x, y = tr.positions(t)
    np.testing.assert_allclose(x, [ev.x for ev in tr.events], atol=1e-9)
    np.testing.assert_allclose(y, [ev.y for ev in tr.events], atol=1e-9)


@pytest.mark.parametrize("kw", EVAL_RUNS)
def test_mode_codes_match_the_geometry(kw):
    """Mode 0 (flight) is off every grain; 1 and 2 (roll, slide) on the contact circle."""
    tr = pushed(kw)
    p = tr.params
    segs = [s for s in tr.segments if s.t1 - s.t0 > 1e-6]
    mid = np.array([0.5 * (s.t0 + s.t1) for s in segs])
    codes = tr.modes(mid)
    x, y = tr.positions(mid)
    for s, c, xi, yi in zip(segs, codes, x, y, strict=True):
        assert c == {"flight": 0, "roll": 1, "slide": 2, "rest": 3}[s.kind]
        if c == 0:
            n = math.floor(xi / p.lam + 0.5)
            assert min(math.hypot(xi - m * p.lam, yi) for m in (n - 1, n, n + 1)) > 1.0
        else:
            assert math.hypot(xi - s.grain * p.lam, yi) == pytest.approx(1.0, abs=1e-12)
    assert set(codes) >= {0, 2}


def test_trapped_run_has_rest_mode():
    p = GrainParams(mu=0.2, e=0.0, f=0.0)
    x0, y0, vx0, vy0 = orbits.push_state(p, speed=0.3)
    tr = simulate(p, x0, y0, vx0, vy0, 0.0, 30.0)
    assert tr.status == "trapped"
    assert tr.success
    assert tr.message
    assert tr.modes([30.0])[0] == MODE_CODES["rest"]
    assert tr.modes([0.0])[0] != MODE_CODES["rest"]


def test_completed_run_reports_status_and_final_state():
    tr = pushed({"mu": 0.3}, t_end=10.0)
    assert tr.status == "completed"
    assert tr.success
    x, y = tr.positions([10.0])
    assert (x[0], y[0]) == pytest.approx(tr.final[:2], abs=1e-12)


# ---------------------------------------------------------------- bad input


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"x0": math.nan, "y0": 1.0}, "x0"),
        ({"x0": 0.5, "y0": math.inf}, "y0"),
        ({"vx0": math.nan}, "vx0"),
        ({"vy0": math.inf}, "vy0"),
        ({"omega0": math.nan}, "omega0"),
        ({"t_end": math.nan}, "t_end"),
        ({"t_end": 0.0}, "t_end"),
        ({"t_end": -1.0}, "t_end"),
        ({"rtol": 1e-20}, "rtol"),
        ({"rtol": 0.1}, "rtol"),
    ],
)
def test_bad_input_raises_value_error_naming_it(kwargs, name):
    with pytest.raises(ValueError, match=name):
        simulate(GrainParams(), **kwargs)


@pytest.mark.parametrize(("x0", "y0"), [(0.0, 0.5), (1.0, 0.99), (0.5, 0.5), (0.3, -2.0)])
def test_overlapping_initial_position_rejected(x0, y0):
    with pytest.raises(ValueError, match="overlap"):
        simulate(GrainParams(), x0, y0)


def test_touching_initial_position_accepted():
    tr = simulate(GrainParams(), 0.0, 1.0, t_end=0.5)  # on top of grain 0
    assert tr.status == "completed"


def test_bad_params_name_the_parameter():
    with pytest.raises(ValueError, match=r"e=1.5") as info:
        GrainParams(e=1.5)
    assert "[0, 1]" in str(info.value)


def test_positions_outside_the_run_rejected():
    tr = simulate(GrainParams(), t_end=1.0)
    with pytest.raises(ValueError, match="t"):
        tr.positions([1.5])
    with pytest.raises(ValueError, match="t"):
        tr.positions([-0.1])


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"collision_rule": "bogus"}, "collision_rule"),
        ({"zeno_velocity": math.nan}, "zeno_velocity"),
        ({"zeno_velocity": -1.0}, "zeno_velocity"),
        ({"rest_speed": math.nan}, "rest_speed"),
        ({"rest_speed": -1.0}, "rest_speed"),
    ],
)
def test_bad_options_rejected_even_when_frictionless(kwargs, name):
    # with f = 0 the collision rule is never consulted and a NaN zeno_velocity made the
    # grain fall through the line: the options must be checked up front
    p = GrainParams(mu=0.3, f=0.0)
    x0, y0, vx0, vy0 = orbits.push_state(p)
    with pytest.raises(ValueError, match=name):
        simulate(p, x0, y0, vx0, vy0, 0.0, 5.0, **kwargs)


# ---------------------------------------------------------------- symmetries, branch 2


def test_mirror_symmetry_without_driving():
    """mu = 0: x -> -x, vx -> -vx, Omega -> -Omega maps a run onto its mirror image."""
    p = GrainParams(mu=0.0, e=0.3, f=0.3)
    a = simulate(p, 0.2, 1.7, 0.9, 0.4, 1.5, t_end=15.0)
    b = simulate(p, -0.2, 1.7, -0.9, 0.4, -1.5, t_end=15.0)
    assert len(a.events) >= 50
    swap = {"hollow_fwd": "hollow_back", "hollow_back": "hollow_fwd"}
    assert [swap.get(ev.kind, ev.kind) for ev in a.events] == [ev.kind for ev in b.events]
    # (a "trapped" event names the left grain of the hollow, which does not mirror)
    ga = [ev.grain for ev in a.events if ev.kind != "trapped"]
    assert ga == [-ev.grain for ev in b.events if ev.kind != "trapped"]
    t = np.linspace(0.0, 15.0, 3001)
    xa, ya = a.positions(t)
    xb, yb = b.positions(t)
    np.testing.assert_allclose(xb, -xa, atol=1e-10)
    np.testing.assert_allclose(yb, ya, atol=1e-10)


def test_shift_by_whole_grains_is_a_symmetry():
    p = GrainParams(mu=0.3, e=0.5, f=0.25, lam=1.2)
    a = simulate(p, 0.2, 1.7, 0.9, 0.4, 1.5, t_end=15.0)
    b = simulate(p, 0.2 + 3 * 1.2, 1.7, 0.9, 0.4, 1.5, t_end=15.0)
    assert len(a.events) >= 20
    assert [ev.grain + 3 for ev in a.events] == [ev.grain for ev in b.events]
    t = np.linspace(0.0, 15.0, 3001)
    xa, ya = a.positions(t)
    xb, yb = b.positions(t)
    np.testing.assert_allclose(xb - xa, 3 * 1.2, atol=1e-10)
    np.testing.assert_allclose(yb, ya, atol=1e-10)


@pytest.mark.parametrize(("f", "mode"), [(0.0, "slide"), (0.5, "roll")])
def test_top_of_a_grain_is_unstable_at_the_stated_rate(f, mode):
    """Branch 2: tan(theta) = -mu; a displacement d0 grows as d0 cosh(lambda t).

    lambda = sqrt(sqrt(1 + mu^2) / m_eff), m_eff = 1 sliding (f = 0), 1 + 4 j rolling;
    the equilibrium's multiplier is exp(lambda) (time-1 map, orbits.equilibria).
    """
    p = GrainParams(mu=0.3, f=f)
    top = orbits.equilibria(p)[1]
    assert top.branch == 2
    assert not top.stable
    th = top.z[0]
    assert th == pytest.approx(-math.atan(0.3), rel=1e-15)
    m_eff = 1.0 + 4.0 * p.j if f > 0 else 1.0
    rate = math.sqrt(math.sqrt(1.0 + p.mu**2) / m_eff)
    assert math.log(top.multiplier) == pytest.approx(rate, rel=1e-12)
    d0 = 1e-9
    tr = simulate(p, math.sin(th + d0), math.cos(th + d0), 0.0, 0.0, 0.0, t_end=5.0)
    assert [s.kind for s in tr.segments] == [mode]
    t = np.linspace(0.0, 5.0, 6)
    x, y = tr.positions(t)
    np.testing.assert_allclose((np.arctan2(x, y) - th) / d0, np.cosh(rate * t), rtol=1e-5)


def test_slide_starting_at_zero_slip_does_not_stall():
    """Regression: a sticking collision (slip brought to 0) just outside the cone.

    The slide that follows began with its stick event at 0; when the first solver step
    bracketed the slip's return to 0, the root was located at t0 and zero-length
    stick/slide phases repeated until max_events.
    """
    p = GrainParams(mu=0.15791225969962822, e=0.0, f=0.5565394834256112, j=0.4603912511836679)
    start = (0.514412652837243, 0.9875374347866501, 3.196458350584969, 1.36934880795269)
    tr = simulate(p, *start, -0.4206182164420859, 8.0, max_events=2000)
    assert tr.status == "completed"
    assert len(tr.events) < 100
    assert all(s.t1 > s.t0 for s in tr.segments if s.kind in ("roll", "slide"))


@settings(
    max_examples=20,
    deadline=None,
    database=None,
    suppress_health_check=[HealthCheck.filter_too_much],
)
@given(
    mu=st.one_of(st.just(0.0), st.floats(1e-6, 1.2)),  # subnormal mu: bugs.md #4
    e=st.sampled_from([0.0, 0.3, 0.8, 1.0]),
    f=st.sampled_from([0.0, 0.2, 0.6, 10.0]),
    j=st.floats(0.02, 0.5),
    lam=st.sampled_from([1.0, 1.3, 1.9]),
    x0=st.floats(-1.0, 1.0),
    y0=st.floats(0.3, 2.5),
    v=st.tuples(st.floats(-3.0, 3.0), st.floats(-3.0, 3.0), st.floats(-3.0, 3.0)),
)
def test_random_runs_keep_the_invariants(mu, e, f, j, lam, x0, y0, v):
    """Any start: the run ends properly, never overlaps the line, E never increases."""
    x0 *= lam
    assume(min(math.hypot(x0 - m * lam, y0) for m in (-2, -1, 0, 1, 2)) > 1.0 + 1e-9)
    p = GrainParams(mu=mu, e=e, f=f, j=j, lam=lam)
    tr = simulate(p, x0, y0, *v, t_end=6.0, max_events=20_000)
    assert tr.success, tr.status
    t = np.linspace(0.0, tr.t_end, 3001)
    idx = np.clip(np.searchsorted([s.t0 for s in tr.segments], t, side="right") - 1, 0, None)
    en, x, y = np.empty_like(t), np.empty_like(t), np.empty_like(t)
    for k in np.unique(idx):
        m = idx == k
        state = seg_state(p, tr.segments[k], t[m])
        en[m], x[m], y[m] = energy(p, *state), state[0], state[1]
    n = np.floor(x / lam + 0.5)
    assert np.min([np.hypot(x - (n + m) * lam, y) for m in (-1, 0, 1)]) >= 1.0 - 1e-9
    assert np.max(np.diff(en)) <= 1e-9 * max(1.0, np.max(np.abs(en)))


@pytest.mark.parametrize("e", [0.5, 0.8])
def test_inelastic_collapse_on_top_of_a_grain(e):
    """Vertical bounces on a grain top (mu = 0): flights shrink by e, the Zeno cut ends them.

    Dropped from y = 2: v0 = sqrt(2) at t0 = sqrt(2); the bounces accumulate at
    t* = t0 + 2 v0 e / (1 - e). The cut at zeno_velocity neglects bounces lasting about
    2 zeno_velocity / (N (1 - e)), N = 1 here.
    """
    zeno = 1e-9
    p = GrainParams(mu=0.0, e=e)
    tr = simulate(p, 0.0, 2.0, 0.0, 0.0, 0.0, t_end=20.0, zeno_velocity=zeno)
    assert tr.status == "completed"
    assert tr.counts["zeno_cuts"] == 1
    col = np.array([ev.t for ev in tr.events if ev.kind == "collision"])
    v0 = math.sqrt(2.0)
    t_star = v0 * (1.0 + 2.0 * e / (1.0 - e))
    assert 0.0 <= t_star - col[-1] <= 2.0 * zeno / (1.0 - e) * 1.01
    np.testing.assert_allclose(np.diff(col)[1:] / np.diff(col)[:-1], e, rtol=1e-6)
    n_expected = math.log(zeno / v0) / math.log(e) + 1.0  # until e^k v0 < zeno
    assert abs(len(col) - n_expected) <= 1.0
    # then at rest on the top of the grain, in contact
    assert tr.final == pytest.approx((0.0, 1.0, 0.0, 0.0, 0.0), abs=1e-12)
    assert tr.modes([t_star + 1.0])[0] == MODE_CODES["slide"]


def test_a_loop_of_zero_length_steps_is_an_error_not_a_hang(monkeypatch):
    """The stall guard: flights that never advance the clock (as a spurious t ~ 1e-14 root
    once made) end the run with a RuntimeError naming the instant, not an endless loop.

    (The Python loop's flights; the compiled kernel hands such a pass back to it, see
    tests/core_grain/test_bounce_kernel.py.)"""
    import core_grain.integrator as integ

    def stuck(run, state, t_end, leaving):  # a flight that goes nowhere
        return None, state

    monkeypatch.setattr(integ, "_flight", stuck)
    p = GrainParams(mu=0.3, e=0.0, f=0.0)
    with pytest.raises(RuntimeError, match=r"stalled at t = 0\.0"):  # in the air
        simulate(p, 0.3, 2.0, 0.1, 0.0, 0.0, t_end=50.0, compiled=False)
