"""Every case under cases/ runs at fast resolution through the runner, and its physics holds.

Each case is run once (module fixture) into a temporary directory. The generic test checks
the folder (case.toml with units and a [fast] table, README.md, a reference figure) and the
run (status ok, data, figures, run.json). The case-specific tests read the written CSV and
run.json and compare with closed forms and with the seed, independently of the case's own
check().
"""

import csv
import json
import math
import re
from dataclasses import replace
from pathlib import Path

import pytest
from cli_walk import dialect_problems
from scipy.optimize import brentq

from granflow import case_runner as cr

ROOT = Path(__file__).resolve().parents[1]
CASES_DIR = ROOT / "cases"
NAMES = [c.name for c in cr.discover(CASES_DIR)]


@pytest.fixture(scope="module")
def fast_runs(tmp_path_factory):
    cache = {}

    def get(name):
        if name not in cache:
            case = cr.get_case(name, CASES_DIR)
            out = tmp_path_factory.mktemp(name)
            cache[name] = cr.run_case(case, cr.resolve(case, fast=True), out, fast=True)
        return cache[name]

    return get


def read_csv(path: Path) -> list[dict]:
    with path.open() as fh:
        return list(csv.DictReader(fh))


def test_the_expected_cases_exist():
    assert {"phase_diagram", "transitions_fig3", "rheology_fit"} <= set(NAMES)


@pytest.mark.parametrize("name", NAMES)
def test_case_folder_is_complete(name):
    case = cr.get_case(name, CASES_DIR)
    assert case.summary, "run.py needs a docstring whose first line is the summary"
    assert (case.path / "README.md").is_file(), "README.md for a student"
    assert (case.path / cr.CASE_FILE).is_file(), "case.toml with every parameter"
    readme = (case.path / "README.md").read_text()
    assert "granflow case run" in readme or "run.py" in readme
    assert list(case.path.glob("*.png")), "a committed reference figure"
    toml_text = (case.path / cr.CASE_FILE).read_text()
    assert re.search(r"^\[fast\]", toml_text, re.M), "case.toml needs a [fast] table"
    # every parameter has a default, and a comment (its unit) on its line
    defaults = case.defaults()
    assert set(defaults) == set(case.parameters)
    for key in case.parameters:
        line = re.search(rf"^{key}\s*=.*$", toml_text, re.M)
        assert line, f"{key} not on its own line in case.toml"
        assert "#" in line.group(0), f"{key}: no comment with its unit"
    case.defaults(fast=True)  # the [fast] table validates


@pytest.mark.parametrize("name", NAMES)
def test_case_runs_fast_and_passes_its_checks(name, fast_runs):
    res = fast_runs(name)
    assert res.status == "ok", res.message
    rec = json.loads((res.outdir / "run.json").read_text())
    assert rec["check"] == "passed"
    assert rec["fast"] is True
    assert rec["solvers"], "run.json must list the status of every solver"
    problems = dialect_problems(rec)
    assert not problems, f"run.json breaks the JSON dialect of docs/cli.md: {problems}"
    assert rec["granflow_version"] != "unknown"
    if (ROOT / ".git").exists():
        assert re.fullmatch(r"[0-9a-f]{40}", rec["git"]["revision"])
    assert all(p.exists() for p in res.files)
    assert res.figures
    assert any(p.suffix == ".csv" for p in res.files)


# --- phase_diagram (seed fig. 2, e = 0, f = 0) ---------------------------------------------


def mu_d_e0_f0(lam: float) -> float:
    """Root of mu lam k^2/(1-k^2) + cos(theta_h) + mu lam/2 = sqrt(1+mu^2), k = cos(2 theta_h).

    On the e = 0, f = 0 liquid orbit the grain slides frictionlessly from hollow to
    hollow, with w_in^2 = 2 mu lam k^2 / (1 - k^2) after each hollow collision; at mu_d
    that energy just lifts it over the top of the next grain.
    """
    th = math.asin(lam / 2)
    k2 = math.cos(2 * th) ** 2
    return brentq(
        lambda mu: mu * lam * k2 / (1 - k2) + math.cos(th) + mu * lam / 2 - math.sqrt(1 + mu**2),
        1e-6,
        math.tan(th),
        xtol=1e-14,
    )


def test_phase_diagram_physics(fast_runs):
    res = fast_runs("phase_diagram")
    p = res.parameters
    assert (p["e"], p["f"], p["j"], p["lam"]) == (0.0, 0.0, 0.05, 1.0)
    rows = read_csv(res.outdir / "branches.csv")
    by = {
        b: [r for r in rows if r["branch"] == str(b) and r["status"] == "converged"]
        for b in (1, 2, 3, 4)
    }
    assert all(by.values()), "all four branches"
    mu_s = math.tan(math.pi / 6)
    # branch 1: stable, in the hollow; branch 2: unstable, on top, Phi = pi sqrt(1+mu^2)/6
    for r in by[1]:
        assert r["stable"] == "1"
        assert float(r["mu"]) < mu_s
        assert float(r["phi"]) == pytest.approx(math.pi / (6 * math.cos(math.pi / 6)), rel=1e-9)
    for r in by[2]:
        mu = float(r["mu"])
        assert r["stable"] == "0"
        assert float(r["phi"]) == pytest.approx(math.pi * math.sqrt(1 + mu * mu) / 6, rel=1e-9)
    # branch 3 (liquid) stable, branch 4 (flying) unstable and equal to eq. (4) at f = 0
    assert all(r["stable"] == "1" and float(r["multiplier"]) < 1 for r in by[3])
    for r in by[4]:
        mu = float(r["mu"])
        assert r["stable"] == "0"
        assert float(r["multiplier"]) > 1
        assert float(r["v"]) == pytest.approx(math.sqrt((1 + mu * mu) / (2 * mu)), rel=1e-6)
    # the transitions: mu_d from the closed form, mu_inf and I_inf as measured (0.4994, 1.0)
    results = json.loads((res.outdir / "run.json").read_text())["results"]
    assert results["mu_d"] == pytest.approx(mu_d_e0_f0(1.0), abs=1e-4)
    assert results["mu_d"] < min(float(r["mu"]) for r in by[3])
    assert results["mu_inf"] == pytest.approx(0.4994, abs=2e-3)
    assert max(float(r["mu"]) for r in by[3]) <= results["mu_inf"] + 1e-3
    assert results["i_inf"] == pytest.approx(1.0, abs=0.02)
    # eq. (3) fits the lower half of the liquid branch: every point there within 2 %
    v3 = {float(r["mu"]): float(r["v"]) for r in by[3]}
    lo, hi = results["fit_range"]
    for mu, v in v3.items():
        if lo <= mu <= hi:
            v_eq3 = results["i_d"] / math.log(results["dmu"] / (mu - results["mu_d"]))
            assert v_eq3 == pytest.approx(v, rel=0.02)


def test_phase_diagram_check_can_fail(fast_runs):
    res = fast_runs("phase_diagram")
    case = cr.get_case("phase_diagram", CASES_DIR)
    tr = res.result.transitions
    wrong = replace(res.result, transitions=replace(tr, mu_d=tr.mu_d + 2e-4))
    with pytest.raises(AssertionError, match="mu_d="):
        case.module.check(wrong)
    unstable = [replace(o, stable=False) if o.branch == 3 else o for o in res.result.branches]
    with pytest.raises(AssertionError, match="branch 3 must be stable"):
        case.module.check(replace(res.result, branches=unstable))


# --- transitions_fig3 (seed fig. 3) ----------------------------------------------------------


def test_transitions_fig3_physics(fast_runs):
    res = fast_runs("transitions_fig3")
    mu_s = math.tan(math.pi / 6)
    rows_f = read_csv(res.outdir / "transitions_f.csv")
    rows_e = read_csv(res.outdir / "transitions_e.csv")
    assert len(rows_f) == len(rows_e) == 3
    # (a) e = 0: a liquid branch at every f, mu_d below mu_s and not increasing with f
    mu_d = []
    for r in sorted(rows_f, key=lambda r: float(r["f"])):
        assert r["status"] == "converged", r["message"]
        assert float(r["e"]) == 0.0
        assert 0.1 < float(r["mu_d"]) < float(r["mu_inf"]) < mu_s
        mu_d.append(float(r["mu_d"]))
    assert mu_d[-1] <= mu_d[0]
    # (b) f = 0.25: liquid at e = 0 and 0.475, none at 0.95 (above the triple point, measured
    # e* = 0.912; the seed reads ~0.75); mu_d hardly moves while mu_inf and I_inf fall with e
    e_rows = {float(r["e"]): r for r in rows_e}
    assert sorted(e_rows) == [0.0, 0.475, 0.95]
    r0, r4, r9 = (e_rows[e] for e in (0.0, 0.475, 0.95))
    assert r0["status"] == r4["status"] == "converged"
    assert r9["status"] == "no-liquid"
    assert abs(float(r4["mu_d"]) - float(r0["mu_d"])) < 0.02
    assert float(r4["mu_inf"]) < float(r0["mu_inf"]) - 0.03
    assert float(r4["I_inf"]) < float(r0["I_inf"])
    # how the period-one orbit ends: a fold at e = 0, a flip (then a chaotic band) at 0.475
    assert r0["p1_end"] == "fold"
    assert r4["p1_end"] == "period-doubling"
    assert float(r4["mu_p1"]) < float(r4["mu_inf"])
    # the point (e = 0, f = 0.25) is shared by both sweeps: computed once, identical
    shared = [r for r in rows_f if float(r["f"]) == 0.25]
    assert shared
    assert shared[0]["mu_d"] == r0["mu_d"]
    rec = json.loads((res.outdir / "run.json").read_text())
    assert rec["results"]["e_star_bracket"] == [0.475, 0.95]


# --- rheology_fit (seed fig. 5a on LAMMPS data) ----------------------------------------------


def test_rheology_fit_outputs(fast_runs):
    res = fast_runs("rheology_fit")
    rows = read_csv(res.outdir / "fits.csv")
    bulk = {
        r["parameter"]: float(r["value"])
        for r in rows
        if r["data"] == "bulk" and r["law"] == "exponential"
    }
    # momentum balance fixes mu between tan(21 deg) and tan(25 deg) over the data's I range
    assert bulk["mu_d"] < math.tan(math.radians(21)) < bulk["mu_d"] + bulk["dmu"]
    assert all(r["status"] == "0" for r in rows)


@pytest.mark.slow
@pytest.mark.parametrize("name", NAMES)
def test_case_runs_at_full_resolution(name, tmp_path):
    case = cr.get_case(name, CASES_DIR)
    res = cr.run_case(case, cr.resolve(case), tmp_path)
    assert res.status == "ok", res.message
