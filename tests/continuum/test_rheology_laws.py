"""The friction laws of continuum.laws.rheology against their closed forms."""

import math

import numpy as np
import pytest

from continuum.laws.rheology import ExponentialLaw, FrictionLaw, JopLaw, inertial_number

LAWS = [ExponentialLaw(mu_d=0.38, dmu=0.26, i_d=0.1), JopLaw(mu_s=0.38, mu_2=0.64, i0=0.28)]
# from I_d / 10: below, exp(-I_d / I) < 5e-5 and mu(I) - mu_d nears round-off
I_GRID = np.geomspace(1e-2, 10.0, 60)


@pytest.mark.parametrize("law", LAWS, ids=["exponential", "jop"])
def test_is_a_friction_law(law):
    assert isinstance(law, FrictionLaw)


def test_exponential_closed_form():
    law = LAWS[0]
    # At I = I_d the exponential is 1/e; at I -> 0+ the law tends to mu_d.
    assert law.mu(0.1) == pytest.approx(0.38 + 0.26 / math.e, rel=1e-14)
    assert law.mu(0.0) == pytest.approx(0.38)
    assert law.mu(1e-6) == pytest.approx(0.38, abs=1e-12)
    assert law.mu(1e6) == pytest.approx(0.64, abs=1e-6)
    assert (law.mu_min, law.mu_max) == pytest.approx((0.38, 0.64))


def test_jop_closed_form():
    law = LAWS[1]
    # At I = I_0 the law is halfway between mu_s and mu_2.
    assert law.mu(0.28) == pytest.approx(0.5 * (0.38 + 0.64), rel=1e-14)
    assert law.mu(0.0) == pytest.approx(0.38)
    assert law.mu(1e8) == pytest.approx(0.64, abs=1e-8)
    assert (law.mu_min, law.mu_max) == pytest.approx((0.38, 0.64))


@pytest.mark.parametrize("law", LAWS, ids=["exponential", "jop"])
def test_monotone_and_bounded(law):
    mu = law.mu(I_GRID)
    assert np.all(np.diff(mu) > 0.0)
    assert np.all((mu > law.mu_min) & (mu < law.mu_max))


@pytest.mark.parametrize("law", LAWS, ids=["exponential", "jop"])
def test_derivative_matches_finite_differences(law):
    h = 1e-6 * I_GRID
    fd = (law.mu(I_GRID + h) - law.mu(I_GRID - h)) / (2.0 * h)
    exact = law.dmu_di(I_GRID)
    # Central differences: error O(h^2) relative plus round-off ~ eps / 1e-6.
    np.testing.assert_allclose(exact, fd, rtol=1e-6, atol=1e-9)


@pytest.mark.parametrize("law", LAWS, ids=["exponential", "jop"])
def test_derivative_is_finite_down_to_zero(law):
    i = np.array([0.0, 5e-324, 1e-300, 1e-200, 1e-20, 1e-3])
    d = law.dmu_di(i)
    assert np.all(np.isfinite(d))
    assert np.all(d >= 0.0)


@pytest.mark.parametrize("law", LAWS, ids=["exponential", "jop"])
def test_inverse_round_trip(law):
    np.testing.assert_allclose(law.inverse(law.mu(I_GRID)), I_GRID, rtol=1e-9)


@pytest.mark.parametrize("law", LAWS, ids=["exponential", "jop"])
def test_inverse_below_threshold_is_zero(law):
    below = np.array([0.0, 0.2, law.mu_min])
    np.testing.assert_array_equal(law.inverse(below), 0.0)


@pytest.mark.parametrize("law", LAWS, ids=["exponential", "jop"])
@pytest.mark.parametrize("excess", [0.0, 1e-9, 0.1, 5.0])
def test_inverse_raises_at_and_above_mu_max(law, excess):
    with pytest.raises(ValueError, match="mu_max"):
        law.inverse(law.mu_max + excess)
    # just below the maximum the inverse exists and is large
    assert law.inverse(law.mu_max - 1e-6) > 1.0


@pytest.mark.parametrize("law", LAWS, ids=["exponential", "jop"])
def test_inverse_rejects_nan(law):
    with pytest.raises(ValueError, match="finite"):
        law.inverse([0.4, np.nan])


@pytest.mark.parametrize("law", LAWS, ids=["exponential", "jop"])
def test_with_threshold(law):
    moved = law.with_threshold(0.30)
    assert moved.mu_min == pytest.approx(0.30)
    assert moved.mu_max - moved.mu_min == pytest.approx(
        0.26 if isinstance(law, ExponentialLaw) else 0.64 - 0.30
    )


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"mu_d": -0.1, "dmu": 0.2, "i_d": 0.1}, "mu_d"),
        ({"mu_d": 0.3, "dmu": 0.0, "i_d": 0.1}, "dmu"),
        ({"mu_d": 0.3, "dmu": 0.2, "i_d": -1.0}, "i_d"),
        ({"mu_d": 0.3, "dmu": float("nan"), "i_d": 0.1}, "dmu"),
    ],
)
def test_exponential_validation(kwargs, name):
    with pytest.raises(ValueError, match=f"{name}=.*out of range"):
        ExponentialLaw(**kwargs)


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"mu_s": 0.4, "mu_2": 0.3, "i0": 0.3}, "mu_2"),
        ({"mu_s": 0.4, "mu_2": 0.4, "i0": 0.3}, "mu_2"),
        ({"mu_s": 0.4, "mu_2": 0.6, "i0": 0.0}, "i0"),
        ({"mu_s": float("inf"), "mu_2": 0.6, "i0": 0.3}, "mu_s"),
    ],
)
def test_jop_validation(kwargs, name):
    with pytest.raises(ValueError, match=f"{name}=.*out of range"):
        JopLaw(**kwargs)


def test_inertial_number_closed_form():
    # I = gamma_dot d sqrt(N rho_p / P): 10/s, 1 mm, 2500 kg/m^3, 100 Pa -> 0.05 (N = 1)
    assert inertial_number(10.0, 100.0, 1e-3, 2500.0) == pytest.approx(0.05)
    # the quasi-local correction multiplies I by sqrt(N)
    assert inertial_number(10.0, 100.0, 1e-3, 2500.0, n_eff=4.0) == pytest.approx(0.10)


@pytest.mark.parametrize(
    ("args", "name"),
    [
        ((1.0, 100.0, 0.0, 2500.0, 1.0), "d"),
        ((1.0, 100.0, 1e-3, -1.0, 1.0), "rho_p"),
        ((1.0, 100.0, 1e-3, 2500.0, 0.5), "n_eff"),
        ((1.0, -5.0, 1e-3, 2500.0, 1.0), "pressure"),
        ((1.0, np.nan, 1e-3, 2500.0, 1.0), "pressure"),
    ],
)
def test_inertial_number_validation(args, name):
    with pytest.raises(ValueError, match=name):
        inertial_number(*args)
