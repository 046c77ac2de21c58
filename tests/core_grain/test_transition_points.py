"""Transitions and branches against closed forms, the seed, and LAMMPS reference data."""

import csv
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import brentq

from core_grain.integrator import simulate
from core_grain.observables import coarse_velocity
from core_grain.orbits import branch4_exact, equilibria, liquid_state, push_state
from core_grain.params import GrainParams
from core_grain.sweeps import branches
from core_grain.transition_points import eq3_velocity, transitions

DATA = Path(__file__).resolve().parents[1] / "data" / "lammps"


def mu_d_closed_form(lam: float) -> float:
    """mu_d for e = 0, f = 0: the liquid orbit slides frictionlessly from hollow to hollow.

    Each hollow collision keeps the tangential velocity times k = cos(2 theta_h), so the
    post-collision speed is w^2 = 2 mu lam k^2 / (1 - k^2); the orbit exists while that
    energy lifts the grain over the top, w^2/2 + cos(theta_h) + mu lam/2 >= sqrt(1 + mu^2).
    """
    th = math.asin(lam / 2)
    k = math.cos(2 * th)

    def g(mu):
        return mu * lam * k * k / (1 - k * k) + math.cos(th) + mu * lam / 2 - math.sqrt(1 + mu * mu)

    mu = brentq(g, 1e-6, math.tan(th) - 1e-9)
    # valid only if the grain stays in contact up to the hollow (N > 0 there)
    w_out2 = 2 * mu * lam * k * k / (1 - k * k) + 2 * mu * lam
    assert math.cos(th) - mu * math.sin(th) - w_out2 > 0
    return mu


@pytest.fixture(scope="module")
def t00():
    return transitions(GrainParams(e=0.0, f=0.0), tol_mu=1e-7)


def test_mu_d_matches_closed_form_e0_f0(t00):
    assert t00.status == "converged"
    assert t00.mu_d == pytest.approx(mu_d_closed_form(1.0), abs=2e-7)
    assert t00.mu_s == pytest.approx(math.tan(math.pi / 6), rel=1e-15)


def test_mu_d_closed_form_other_spacing():
    lam = 1.05  # at lam = 1.2 the grain takes off before the hollow: no closed form
    t = transitions(GrainParams(e=0.0, f=0.0, lam=lam), tol_mu=1e-7, n_fit=4)
    assert t.mu_d == pytest.approx(mu_d_closed_form(lam), abs=2e-7)


def test_liquid_branch_between_mu_d_and_mu_inf(t00):
    assert t00.mu_d < t00.mu_inf < t00.mu_s
    assert 0.0 < t00.I_inf < 5.0
    # eq. (3) fitted on the lower half reproduces the computed branch there to ~1 %
    assert t00.fit_rms < 0.01
    mus = np.linspace(t00.mu_d + 0.01, t00.fit_range[1], 6)
    orbs = [o for o in branches(GrainParams(), mus) if o.branch == 3]
    v = np.array([o.v for o in orbs])
    v3 = eq3_velocity(np.array([o.mu for o in orbs]), t00.mu_d, t00.dmu, t00.I_d)
    assert np.max(np.abs(v3 / v - 1)) < 0.03


def test_branch4_is_eq4_with_f0_and_unstable():
    for e in (0.0, 0.5):
        p = GrainParams(mu=0.3, e=e)
        period, _ = branch4_exact(p)
        v4 = math.sqrt((1 + p.mu**2) * (1 - e) / (2 * p.mu * (1 + e)))
        assert 1 / period == pytest.approx(v4, rel=1e-14)
    b = [o for o in branches(GrainParams(e=0.5, f=0.25), [0.2, 0.3]) if o.branch == 4]
    assert len(b) == 2
    assert all(not o.stable and o.multiplier > 1 for o in b)
    # with the consistent Coulomb rule, f does not enter branch 4 (the seed prints mu - f)
    v_f0 = 1 / branch4_exact(GrainParams(mu=0.3, e=0.5, f=0.0))[0]
    assert b[1].v == pytest.approx(v_f0, rel=1e-9)


def test_equilibria_branches_1_and_2():
    p = GrainParams(mu=0.3)
    b1, b2 = equilibria(p)
    assert b1.stable
    assert not b2.stable
    assert b2.multiplier > 1
    assert b1.phi == pytest.approx(math.pi / (6 * math.cos(math.pi / 6)))
    assert b2.phi == pytest.approx(math.pi * math.sqrt(1 + 0.09) / 6)
    assert equilibria(GrainParams(mu=0.6)) == []


def test_coarse_velocity_converges_to_orbit_velocity():
    p = GrainParams(mu=0.3)
    orb = liquid_state(p, n_grains=40).orbit
    tr = simulate(p, *push_state(p), t_end=60.0)
    cv = coarse_velocity(tr, [40.0, 50.0])
    assert cv.defined.all()
    assert cv.v == pytest.approx(orb.v, rel=1e-6)


def _lammps(name):
    with open(DATA / name) as fh:
        return [r for r in csv.DictReader(fh)]


def test_against_lammps_e05_f025_sphere():
    """LAMMPS soft spheres (j = 1/10, e = 0.5, f = 0.25): liquid from 0.13 to 0.37."""
    rows = _lammps("v_vs_mu_e0.5_f0.25_rest_push.csv")
    liquid = [float(r["mu"]) for r in rows if r["state"] == "liquid"]
    t = transitions(GrainParams(e=0.5, f=0.25, j=0.1), tol_mu=1e-5, n_fit=4)
    # the LAMMPS grid is 0.01 in mu and its contacts are soft: agree within one step
    assert abs(t.mu_d - min(liquid)) < 0.01
    assert max(liquid) <= t.mu_inf <= max(liquid) + 0.03
    v_top = float(next(r["v_mean"] for r in rows if float(r["mu"]) == max(liquid)))
    # the state at mu_inf is irregular: compare within 5 % plus three standard errors
    assert abs(t.I_inf - v_top) < 0.05 * v_top + 3 * t.I_inf_err
    # liquid velocities within 11 %: the hard-sphere model is 3-10 % slower for
    # 0.15 <= mu <= 0.29, 7.6 % faster at 0.30, within 5 % above (docs/core_grain.md)
    p = GrainParams(e=0.5, f=0.25, j=0.1)
    for r in rows:
        mu = float(r["mu"])
        if r["state"] == "liquid" and round(mu * 100) in (15, 20, 25, 30, 35):
            st = liquid_state(p.with_mu(mu), n_grains=60)
            assert st.v == pytest.approx(float(r["v_mean"]), rel=0.11), mu


def test_cli_transitions_json():
    out = subprocess.run(
        [sys.executable, "-m", "granflow", "grain", "transitions", "--json", "--tol", "1e-4"],
        capture_output=True,
        text=True,
        check=True,
    )
    d = json.loads(out.stdout)
    for k in ("mu_s", "mu_d", "mu_inf", "i_d", "dmu", "i_inf", "params"):  # docs/cli.md
        assert k in d
    assert d["mu_d"] == pytest.approx(mu_d_closed_form(1.0), abs=2e-4)


def test_cli_bad_input_one_line_exit_2(tmp_path):
    out = subprocess.run(
        [
            sys.executable,
            "-m",
            "granflow",
            "grain",
            "branches",
            "--mu",
            "0:1",
            "--csv",
            str(tmp_path / "b.csv"),
        ],
        capture_output=True,
        text=True,
    )
    assert out.returncode == 2
    assert len(out.stderr.strip().splitlines()) == 1
    assert "--mu" in out.stderr
    out = subprocess.run(
        [sys.executable, "-m", "granflow", "grain", "transitions", "--e", "nan"],
        capture_output=True,
        text=True,
    )
    assert out.returncode == 2
    assert "Traceback" not in out.stderr
    assert "e=" in out.stderr
