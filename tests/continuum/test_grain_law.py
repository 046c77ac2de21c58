"""The seed's eq. (6) fitted to the single grain's steady curve (from_grain constructor)."""

import json
import math

import numpy as np
import pytest

from continuum.laws.from_grain import exponential_law_from_grain
from continuum.laws.rheology import ExponentialLaw
from core_grain.orbits import liquid_state
from core_grain.params import GrainParams
from granflow.cli import main


@pytest.fixture(scope="module")
def law00():
    return exponential_law_from_grain(0.0, 0.0)


def test_fit_of_eq6_to_the_steady_curve(law00):
    law, rep = law00
    assert isinstance(law, ExponentialLaw)
    assert rep.status == 0, rep.message
    # eq. (6) describes the lower three quarters of the branch to ~1e-3 in mu
    assert rep.fit.rms < 3e-3
    assert np.max(np.abs(rep.fit.residuals)) < 6e-3
    # the fitted threshold is the bisected end of the liquid branch (0.180069 for e = f = 0)
    mu_d, err = rep.fit.values[0], rep.fit.errors[0]
    assert abs(mu_d - rep.mu_d_bisection) < 3 * err
    assert rep.mu_d_bisection == pytest.approx(0.180069, abs=1e-5)
    # the law can only be trusted on the liquid branch, which ends at mu_inf < mu_max
    assert rep.mu_inf < law.mu_max


def test_law_inverse_gives_the_grain_velocity(law00):
    law, _ = law00
    # an independent forward run at mu = 0.3 (inside the fit range): I(mu) ~ v
    st = liquid_state(GrainParams(mu=0.3), n_grains=80)
    assert st.kind == "periodic"
    assert float(law.inverse(0.3)) == pytest.approx(st.v, rel=0.01)
    assert float(law.inverse(0.1)) == 0.0  # below mu_d: no flow


def test_eq6_is_eq3_inverted(law00):
    # eq. (3) fitted in v by core_grain.transition_points and eq. (6) fitted in mu here are the
    # same relation: their dmu and I_d agree within a few per cent
    from core_grain.transition_points import transitions

    law, _ = law00
    t = transitions(GrainParams(), n_fit=8)
    assert law.i_d == pytest.approx(t.I_d, rel=0.05)
    assert law.dmu == pytest.approx(t.dmu, rel=0.1)


def test_whole_branch_fit_is_worse(law00):
    _, rep75 = law00
    _, rep100 = exponential_law_from_grain(0.0, 0.0, fit_fraction=1.0)
    # the seed: eq. (6) ceases to be valid when approaching I_inf
    assert rep100.fit.rms > 2 * rep75.fit.rms


def test_incline_with_the_grain_law(capsys, law00):
    alpha = 15.0
    rc = main(
        [
            "incline",
            "--law",
            "grain",
            "--e",
            "0",
            "--f",
            "0",
            "--alpha",
            str(alpha),
            "--h",
            "0.01",
            "--json",
        ]
    )
    assert rc == 0
    out = json.loads(capsys.readouterr().out)
    assert out["state"] == "flowing"
    # uniform I on a steady incline: I = law.inverse(tan alpha)
    i_expected = float(law00[0].inverse(math.tan(math.radians(alpha))))
    assert out["i"] == pytest.approx(i_expected, rel=1e-6)  # the inertial number: docs/cli.md


def test_grain_rheology_cli_json(capsys):
    rc = main(["grain", "rheology", "--e", "0", "--f", "0", "--json"])
    assert rc == 0
    out = json.loads(capsys.readouterr().out)
    assert out["success"]
    assert out["status"] == "converged"  # the fit's status as a word, the code kept
    assert out["status_code"] == 0
    assert out["mu_d"] == pytest.approx(0.18, abs=2e-3)
    assert set(out["uncertainties"]) == {"mu_d", "dmu", "i_d"}


def test_bad_fit_fraction():
    with pytest.raises(ValueError, match="fit_fraction"):
        exponential_law_from_grain(0.0, 0.0, fit_fraction=0.0)
    with pytest.raises(ValueError, match="lam"):
        exponential_law_from_grain(0.0, 0.0, lam=2.5)


def test_precomputed_curve_is_used_and_checked(law00):
    law, rep = law00
    again, _ = exponential_law_from_grain(0.0, 0.0, curve=rep.curve)
    assert again == law
    with pytest.raises(ValueError, match="curve is for"):
        exponential_law_from_grain(0.5, 0.0, curve=rep.curve)


def test_no_liquid_branch_above_the_triple_point():
    # the model's triple point at f = 0.25 is e* = 0.912 (the seed reads ~0.75): above it
    # no dense steady flow, so no law
    with pytest.raises(RuntimeError, match="no steady liquid branch"):
        exponential_law_from_grain(0.95, 0.25)


def test_kappa_grain_sets_mu_d_h_from_the_single_grain(capsys):
    """--kappa grain: mu_d(h) / mu_s(h) is the grain's mu_d / mu_s (seed, fig. 6a)."""
    from core_grain.spacing import kappa_from_grain

    rc = main(
        [
            "incline",
            "--law",
            "grain",
            "--e",
            "0",
            "--f",
            "0",
            "--kappa",
            "grain",
            "--thickness-curve",
            "start",
            "--theta-1",
            "20",
            "--theta-2",
            "32",
            "--thickness-l",
            "0.002",
            "--alpha",
            "25",
            "--h",
            "0.01",
            "--json",
        ]
    )
    assert rc == 0
    out = json.loads(capsys.readouterr().out)
    assert out["mu_d_h"] / out["mu_s_h"] == pytest.approx(kappa_from_grain(0.0, 0.0), rel=1e-9)
    assert (
        main(["incline", "--law", "jop", "--kappa", "grain", "--alpha", "25", "--h", "0.01"]) == 2
    )
