"""Effective friction mu_I: steady curve, transients and their collapse (seed fig. 4a)."""

import numpy as np
import pytest

from core_grain.friction import collapse, steady_curve, transient, transients
from core_grain.orbits import liquid_state
from core_grain.params import GrainParams
from core_grain.transition_points import transitions


@pytest.fixture(scope="module")
def curve():
    tr = transitions(GrainParams(), tol_mu=1e-6, n_fit=4)
    return steady_curve(trans=tr, n_mu=16)


@pytest.fixture(scope="module")
def runs():
    # the seed's three shear stresses, three pushes each (coarse sampling for speed)
    return transients(mus=(0.15, 0.30, 0.45), pushes=(0.6, 1.0, 1.5), t_end=20.0, dt=0.1)


def test_steady_curve_is_the_inverted_liquid_branch(curve):
    assert curve.status == "converged", curve.message
    assert np.all(np.diff(curve.v) > 0)
    assert np.all(np.diff(curve.mu) > 0)
    assert curve.mu_d < curve.mu[0]
    assert curve.mu[-1] < curve.mu_inf
    # an independent forward run at mu = 0.3 settles on an orbit whose v maps back to 0.3
    st = liquid_state(GrainParams(mu=0.3), n_grains=80)
    assert st.kind == "periodic"
    assert float(curve.mu_i(st.v)) == pytest.approx(0.3, abs=2e-3)
    with pytest.raises(ValueError, match="out of range"):
        curve.mu_i(2.0)


def test_transient_relaxes_to_the_steady_friction(curve):
    # after the transient the coarse-grained v is constant (periodic orbit): mu_I = mu
    r = transient(GrainParams(mu=0.3), push=1.0, t_end=30.0, dt=0.1)
    late = r.t > 20.0
    dev = np.abs(r.mu_i[late] - 0.3)
    # the approach is geometric (stable orbit): ~3e-6 at t = 20, ~3e-8 at t = 30
    assert np.max(dev) < 1e-5
    assert dev[-1] < 1e-7
    assert np.mean(r.v[late]) == pytest.approx(float(np.interp(0.3, curve.mu, curve.v)), rel=2e-3)


def test_transients_collapse_on_the_steady_curve_in_the_dense_liquid(curve, runs):
    coll = collapse(runs, curve, tol=0.035, n_bins=12)
    assert coll.status == "converged", coll.message
    # measured: 95 % of the points within 0.035 over the whole steady range
    # (0.12 <= v <= 0.88); the worst single point there is about 0.04 off
    assert coll.v_lo <= 0.2
    assert coll.v_hi >= 0.6
    assert coll.max_deviation < 0.06
    # the decelerating grain (mu = 0.15) sits slightly above the curve at small v
    assert np.nanmax(coll.bias[:4]) > 0.0


def test_pointwise_derivative_does_not_collapse(curve):
    # the coarse-grained (one-window) acceleration is what makes v alone set mu_I:
    # the pointwise derivative of v oscillates with the phase inside a grain
    r = transients(mus=(0.15,), pushes=(1.0, 1.5), t_end=20.0, dt=0.1, method="gradient")
    coll = collapse(r, curve, tol=0.035, n_bins=12)
    assert coll.status == "failed" or coll.v_hi - coll.v_lo < 0.3


def test_bad_input_is_named():
    with pytest.raises(ValueError, match="method"):
        transient(GrainParams(), method="spline")
    with pytest.raises(ValueError, match="t_end"):
        transient(GrainParams(), t_end=-1.0)
    with pytest.raises(ValueError, match="push"):
        transient(GrainParams(), push=0.0)
