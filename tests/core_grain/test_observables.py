"""The coarse-grained velocity v(t) = 1/tau(t) of the seed (core_grain.observables)."""

import numpy as np
import pytest

from core_grain import observables as ob
from core_grain.integrator import simulate
from core_grain.orbits import push_state
from core_grain.params import GrainParams


def test_free_flight_gives_the_closed_form():
    # x(t) = x0 + vx t + mu t^2 / 2 in flight, so x(t + tau/2) - x(t - tau/2) = tau (vx + mu t)
    # and the window of one diameter gives v(t) = vx + mu t exactly, for the vectorised
    # bisection (many times) and Brent's method (few times) alike
    p = GrainParams(mu=0.4)
    tr = simulate(p, 0.0, 60.0, 2.0, 0.0, 0.0, t_end=10.0)  # far above the line: no landing
    assert tr.counts["collisions"] == 0
    t = np.linspace(1.0, 9.0, 41)
    for times in (t, t[:3]):
        cv = ob.coarse_velocity(tr, times)
        assert cv.defined.all()
        np.testing.assert_allclose(cv.v, 2.0 + 0.4 * times, rtol=1e-10)


@pytest.mark.parametrize("kw", [{"mu": 0.3}, {"mu": 0.15}, {"mu": 0.3, "e": 0.5, "f": 0.25}])
def test_vectorised_roots_equal_brent_within_the_tolerance(kw):
    p = GrainParams(**kw)
    tr = simulate(p, *push_state(p), t_end=30.0)
    t = np.linspace(0.0, 30.0, 301)
    a = ob.coarse_velocity(tr, t, xtol=1e-12)
    b = ob._coarse_velocity_scalar(tr, t, 1e-12)
    np.testing.assert_array_equal(a.defined, b.defined)
    assert a.defined.sum() > 250
    moving = a.defined & (b.v > 0)
    np.testing.assert_allclose(1.0 / a.v[moving], 1.0 / b.v[moving], rtol=0, atol=2e-12)
    np.testing.assert_array_equal(a.v[a.defined & (b.v == 0)], 0.0)
    # undefined only where the window leaves the run: near t = 0 or t_end, never as NaN
    # where defined
    assert np.isfinite(a.v[a.defined]).all()
    if tr.status == "trapped":  # at rest for good at the end: v = 0 there, defined
        assert a.defined[-2]
        assert a.v[-2] == 0.0


def test_bisection_ends_at_adjacent_floats_when_xtol_cannot_be_met():
    # xtol = 0 cannot be met by halving; the search stops where lo and hi are adjacent
    p = GrainParams(mu=0.4)
    tr = simulate(p, 0.0, 60.0, 2.0, 0.0, 0.0, t_end=10.0)
    t = np.linspace(1.0, 9.0, 41)
    cv = ob.coarse_velocity(tr, t, xtol=0.0)
    np.testing.assert_allclose(cv.v, 2.0 + 0.4 * t, rtol=1e-12)
