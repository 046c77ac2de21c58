"""fit_law: round trip on data generated from a known law with noise of known sigma."""

import dataclasses
import json

import numpy as np
import pytest

from continuum.laws.fitting import LAWS, fit_law
from continuum.laws.rheology import ExponentialLaw, JopLaw

TRUE = {
    "exponential": ExponentialLaw(mu_d=0.38, dmu=0.26, i_d=0.1),
    "jop": JopLaw(mu_s=0.38, mu_2=0.64, i0=0.28),
}
TRUE_VALUES = {"exponential": (0.38, 0.26, 0.1), "jop": (0.38, 0.64, 0.28)}
I_DATA = np.geomspace(0.01, 1.0, 30)
SIGMA = 0.005


def synthetic(law: str, seed: int, sigma: float = SIGMA):
    rng = np.random.default_rng(seed)
    return I_DATA, TRUE[law].mu(I_DATA) + rng.normal(0.0, sigma, I_DATA.size)


@pytest.mark.parametrize("law", LAWS)
def test_exact_data_recovers_parameters(law):
    fit = fit_law(I_DATA, TRUE[law].mu(I_DATA), SIGMA, law=law)
    assert fit.success, fit.message
    np.testing.assert_allclose(fit.values, TRUE_VALUES[law], rtol=1e-6)
    assert fit.chi2 < 1e-8


@pytest.mark.parametrize("law", LAWS)
@pytest.mark.parametrize("seed", range(8))
def test_round_trip_within_three_sigma(law, seed):
    i, mu = synthetic(law, seed)
    fit = fit_law(i, mu, SIGMA, law=law)
    assert fit.success, fit.message
    pulls = (np.array(fit.values) - TRUE_VALUES[law]) / np.array(fit.errors)
    assert np.all(np.abs(pulls) < 3.0), dict(zip(fit.param_names, pulls, strict=True))
    assert isinstance(fit.law, type(TRUE[law]))
    assert fit.i_range == (pytest.approx(0.01), pytest.approx(1.0))


@pytest.mark.parametrize("law", LAWS)
def test_uncertainties_are_calibrated(law):
    """Over many noise draws the pulls (fit - true) / error have mean 0 and spread 1.

    A too-large reported error would pass a 3-sigma test but fail this one.
    """
    pulls, chi2r = [], []
    for seed in range(100, 220):
        i, mu = synthetic(law, seed)
        fit = fit_law(i, mu, SIGMA, law=law)
        pulls.append((np.array(fit.values) - TRUE_VALUES[law]) / np.array(fit.errors))
        chi2r.append(fit.reduced_chi2)
    pulls = np.array(pulls)
    # 120 draws: standard error of a mean ~0.09, of a standard deviation ~0.065
    assert np.all(np.abs(pulls.mean(axis=0)) < 0.35)
    assert np.all((pulls.std(axis=0) > 0.8) & (pulls.std(axis=0) < 1.25))
    # mean reduced chi2 of 27 dof: 1 +- sqrt(2/27)/sqrt(120) = 1 +- 0.025
    assert np.mean(chi2r) == pytest.approx(1.0, abs=0.1)


@pytest.mark.parametrize("law", LAWS)
def test_without_sigma_errors_come_from_the_scatter(law):
    i, mu = synthetic(law, 7)
    with_sigma = fit_law(i, mu, SIGMA, law=law)
    without = fit_law(i, mu, law=law)
    # same minimiser (uniform weights), uncertainties rescaled by rms / sigma
    np.testing.assert_allclose(without.values, with_sigma.values, rtol=1e-5)
    scale = np.sqrt(without.chi2 / without.dof) / SIGMA
    np.testing.assert_allclose(without.errors, np.array(with_sigma.errors) * scale, rtol=1e-4)
    assert without.rms == pytest.approx(SIGMA, rel=0.35)
    assert without.p_value is None
    assert without.sigma is None


@pytest.mark.parametrize("law", LAWS)
def test_scalar_sigma_equals_array_sigma(law):
    i, mu = synthetic(law, 3)
    a = fit_law(i, mu, SIGMA, law=law)
    b = fit_law(i, mu, np.full(i.size, SIGMA), law=law)
    np.testing.assert_allclose(a.values, b.values)
    np.testing.assert_allclose(a.errors, b.errors)


def test_relative_sigma_scales_errors():
    i, mu = synthetic("exponential", 5)
    a = fit_law(i, mu, SIGMA, absolute_sigma=True)
    b = fit_law(i, mu, SIGMA, absolute_sigma=False)
    np.testing.assert_allclose(
        np.array(b.errors), np.array(a.errors) * np.sqrt(a.reduced_chi2), rtol=1e-4
    )


def test_residuals_and_statistics():
    i, mu = synthetic("jop", 11)
    fit = fit_law(i, mu, SIGMA, law="jop")
    np.testing.assert_allclose(fit.residuals, mu - fit.law.mu(i))
    assert fit.chi2 == pytest.approx(np.sum((fit.residuals / SIGMA) ** 2))
    assert fit.dof == i.size - 3
    assert fit.rms == pytest.approx(np.sqrt(np.mean(fit.residuals**2)))
    assert 0.0 < fit.p_value < 1.0
    # mu_2 = mu_s + (mu_2 - mu_s): its variance includes the covariance term
    assert fit.covariance.shape == (3, 3)
    np.testing.assert_allclose(fit.covariance, fit.covariance.T)
    np.testing.assert_allclose(np.sqrt(np.diag(fit.covariance)), fit.errors)


def test_result_is_frozen_and_json_ready():
    i, mu = synthetic("exponential", 1)
    fit = fit_law(i, mu, SIGMA)
    with pytest.raises(dataclasses.FrozenInstanceError):
        fit.status = 3
    with pytest.raises(ValueError, match="read-only"):
        fit.residuals[0] = 1.0
    out = json.loads(json.dumps(fit.to_dict(), allow_nan=False))
    assert out["law"] == "exponential"
    assert set(out["params"]) == {"mu_d", "dmu", "i_d"}
    assert out["status"] == 0
    assert out["success"] is True


def test_flat_data_is_reported_degenerate():
    # mu independent of I: dmu -> 0 and I_d is undetermined; the fit must say so
    i = np.geomspace(0.01, 1.0, 20)
    mu = np.full(i.size, 0.4) + np.random.default_rng(0).normal(0, 1e-3, i.size)
    fit = fit_law(i, mu, 1e-3)
    assert fit.status != 0
    assert not fit.success
    assert "bound" in fit.message or "covariance" in fit.message or "determine" in fit.message


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"law": "linear"}, "law='linear' is unknown"),
        ({"i": [0.1, 0.2, 0.3], "mu": [0.4, 0.41, 0.42]}, "at least 4 points"),
        ({"i": [0.1, np.nan, 0.3, 0.4, 0.5]}, "I must be finite"),
        ({"mu": [0.4, 0.41, np.inf, 0.43, 0.44]}, "mu must be finite"),
        ({"i": [0.0, 0.2, 0.3, 0.4, 0.5]}, "I=0.0 is out of range"),
        ({"sigma": [0.01, 0.01, 0.0, 0.01, 0.01]}, "sigma must be finite and > 0"),
        ({"sigma": -0.01}, "sigma must be finite and > 0"),
        ({"mu": [0.4, 0.41, 0.42]}, "same length"),
    ],
)
def test_validation(kwargs, match):
    args = {"i": [0.1, 0.2, 0.3, 0.4, 0.5], "mu": [0.4, 0.41, 0.42, 0.43, 0.44]}
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        fit_law(**args)
