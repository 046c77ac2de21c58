"""Effective friction of one grain: mu_I(v) from steady states and transients, and the gas.

Reproduces the seed's fig. 4 (Andreotti 2007, EPL 79, 34001). (a) the steady curve mu_I(v)
(the liquid branch read the other way round), the transients mu_I = mu - dv/dt at
mu = 0.15, 0.30, 0.45 from several pushes, and their collapse on the steady curve; the
seed's eq. (6) fitted to the steady curve. (b) the ensemble-averaged acceleration in the
gaseous regime and the fit <dv/dt> = mu - mu_g. About 8 s at full resolution,
2 s with --fast (measured: BENCHMARKS.md, "Teaching cases").

Run: granflow case run friction_fig4 [--fast] [--set ensemble=500]
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from continuum.laws.from_grain import GrainLawReport, exponential_law_from_grain
from continuum.laws.rheology import ExponentialLaw
from core_grain.friction import Collapse, Transient, collapse, transients
from core_grain.gas import GasSweep, gas_sweep
from granflow.case_runner import Parameter
from granflow.cli.output import FIT_STATUS, coded_status

_POS = {"lo": 0.0, "lo_open": True}
PARAMETERS = {
    "e": Parameter("float", "1", "normal restitution coefficient", lo=0.0, hi=1.0),
    "f": Parameter("float", "1", "Coulomb friction coefficient of the contacts", 0.0, 10.0),
    "j": Parameter("float", "1", "moment of inertia I / (m d^2)", 0.0, 1.0, lo_open=True),
    "lam": Parameter("float", "d", "spacing of the line grains", 1.0, 2.0, hi_open=True),
    "n_mu": Parameter("int", "1", "steady liquid states on the branch", 4, 2000),
    "mus": Parameter("float_list", "1", "shear stresses of the transients", 0.0, 10.0),
    "pushes": Parameter("float_list", "d sqrt(P d/m)", "initial push speeds", 0.01, 20.0),
    "t_end": Parameter("float", "sqrt(m/(P d))", "duration of a transient", 1.0, 1e4),
    "dt": Parameter("float", "sqrt(m/(P d))", "sampling of v(t)", 1e-3, 1.0),
    "tol_collapse": Parameter("float", "1", "collapse tolerance on mu_I", 1e-4, 1.0),
    "fit_fraction": Parameter(
        "float", "1", "part of the liquid range fitted", 0.0, 1.0, lo_open=True
    ),
    "gas_mu_min": Parameter("float", "1", "smallest mu of the gas sweep", 0.0, 10.0),
    "gas_mu_max": Parameter("float", "1", "largest mu of the gas sweep", 0.0, 10.0),
    "gas_n_mu": Parameter("int", "1", "number of mu of the gas sweep", 1, 1000),
    "ensemble": Parameter("int", "1", "initial conditions per mu", 2, 10_000_000),
    "seed": Parameter("int", "1", "random seed", 0, None),
    "n_collisions": Parameter("int", "1", "collisions per run at most", 2, 10_000_000),
    "v0_min": Parameter("float", "d sqrt(P d/m)", "lowest initial speed", 0.0, 100.0, lo_open=True),
    "v0_max": Parameter(
        "float", "d sqrt(P d/m)", "highest initial speed", 0.0, 100.0, lo_open=True
    ),
    "v_exit": Parameter(
        "float", "d sqrt(P d/m)", "arrival speed below which a run ends", 0.0, 100.0
    ),
    "v_max": Parameter(
        "float", "d sqrt(P d/m)", "arrival speed above which a run ends", 0.0, 1e6, lo_open=True
    ),
    "n_skip": Parameter("int", "1", "collisions before each run's window", 0, 10_000_000),
}


def validate(params: dict[str, Any]) -> None:
    """Cross-parameter checks (each parameter's own range is checked by the runner)."""
    if not params["gas_mu_min"] <= params["gas_mu_max"]:
        msg = "gas_mu_min must not exceed gas_mu_max"
        raise ValueError(msg)
    if not params["v_exit"] < params["v0_min"] <= params["v0_max"] < params["v_max"]:
        msg = "the speeds must satisfy v_exit < v0_min <= v0_max < v_max"
        raise ValueError(msg)
    if not params["n_skip"] < params["n_collisions"]:
        msg = "n_skip must be below n_collisions (a window needs one collision)"
        raise ValueError(msg)


@dataclass(frozen=True, eq=False)
class FrictionFig4:
    """Steady curve and law (a), transients and collapse (a), gas sweep (b)."""

    params: dict[str, Any]
    law: ExponentialLaw
    law_report: GrainLawReport
    runs: list[Transient]
    collapse: Collapse
    gas: GasSweep


def run(params: dict[str, Any], fast: bool = False, progress=None) -> FrictionFig4:
    """Steady curve and eq. (6) fit, transients, collapse, gas ensemble and mu_g."""
    p = params
    # Steady curve (branch 3 from mu_d to mu_inf) and the fit of eq. (6) with I = v
    law, rep = exponential_law_from_grain(
        p["e"], p["f"], p["j"], p["lam"], n_mu=p["n_mu"], fit_fraction=p["fit_fraction"]
    )
    # Transients mu_I = mu - dv/dt
    runs = transients(
        p["e"],
        p["f"],
        p["j"],
        p["lam"],
        mus=p["mus"],
        pushes=p["pushes"],
        t_end=p["t_end"],
        dt=p["dt"],
        progress=None if progress is None else (lambda k, n: progress(k, n, "transients")),
    )
    coll = collapse(runs, rep.curve, tol=p["tol_collapse"])
    # Gas ensemble
    mus = np.linspace(p["gas_mu_min"], p["gas_mu_max"], p["gas_n_mu"])
    gas = gas_sweep(
        p["e"],
        p["f"],
        mus,
        p["ensemble"],
        p["seed"],
        j=p["j"],
        lam=p["lam"],
        n_collisions=p["n_collisions"],
        v0=(p["v0_min"], p["v0_max"]),
        v_exit=p["v_exit"],
        v_max=p["v_max"],
        n_skip=p["n_skip"],
        progress=None if progress is None else (lambda k, n: progress(k, n, "gas runs")),
    )
    return FrictionFig4(dict(params), law, rep, runs, coll, gas)


def check(result: FrictionFig4) -> None:
    """Physics checks; raises AssertionError naming the first one that fails."""
    rep, coll, gas = result.law_report, result.collapse, result.gas
    curve = rep.curve
    # The steady curve is the liquid branch: mu and v grow together from mu_d to mu_inf.
    assert curve.status == "converged", curve.message
    assert np.all(np.diff(curve.v) > 0.0), "steady v must grow with mu"
    assert curve.mu_d < curve.mu[0], "steady states below the bisected mu_d"
    assert curve.mu[-1] <= curve.mu_inf + 1e-4, "steady states above mu_inf"
    # Eq. (6) describes the fitted part of the branch, and its threshold is mu_d.
    assert rep.status == 0, rep.message
    assert rep.fit.rms < 0.01, f"eq. (6) rms residual {rep.fit.rms}"
    err = rep.fit.errors[0]
    assert abs(rep.fit.values[0] - rep.mu_d_bisection) < 3 * err + 1e-4, rep.message
    # On a steady state v' = 0 exactly: a liquid transient settles with mu_I -> mu
    # (geometrically; measured |mu_I - mu| < 2e-3 at t = 20 for every liquid run).
    for r in result.runs:
        if r.status == "completed" and r.t.size and curve.in_range(r.v[-1]):
            assert abs(r.mu_i[-1] - r.mu) < 5e-3, f"mu={r.mu}, push={r.push} not settled"
    # The transients collapse on the steady curve in the dense liquid (seed: "for moderate
    # v"). Measured: 95 % of the points within 0.03 for 0.17 <= v <= 0.64 (full run).
    assert coll.status == "converged", coll.message
    assert coll.v_hi - coll.v_lo > 0.3, coll.message
    # Gas: collisions only remove momentum, so <dv/dt> < mu; above mu_g it accelerates.
    for q in gas.points:
        assert q.sem > 0.0, f"no error bar at mu={q.mu}"
        assert q.mean < q.mu, f"<dv/dt> = {q.mean} above mu = {q.mu}"
    assert gas.status == "converged", gas.message
    # The seed reads mu_g ~ 0.32 off its fig. 4b; the model gives 0.295 (e = f = 0; free
    # slope 0.958: mu_I rises a little with mu, docs/grain_rheology.md).
    assert 0.15 < gas.mu_g < 0.4, f"mu_g = {gas.mu_g}"
    assert abs(gas.slope - 1.0) < 0.3, f"slope of <dv/dt>(mu) = {gas.slope}"


def _fmt(x: Any) -> Any:
    return f"{x:.10g}" if isinstance(x, float) else x


def write(result: FrictionFig4, outdir: str | Path) -> list[Path]:
    """steady.csv, transients.csv, gas.csv, fig4a.png and fig4b.png."""
    from granflow.plotting.grain_rheology import save_friction, save_gas

    out = Path(outdir)
    files = []
    curve = result.law_report.curve
    path = out / "steady.csv"
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["mu", "v", "v_err", "kind", "mu_law"])
        for m, v, ve, k in zip(curve.mu, curve.v, curve.v_err, curve.kind, strict=True):
            w.writerow(
                [_fmt(float(m)), _fmt(float(v)), _fmt(float(ve)), k, _fmt(float(result.law.mu(v)))]
            )
    files.append(path)
    path = out / "transients.csv"
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["mu", "push", "t", "v", "dvdt", "mu_I"])
        for r in result.runs:
            for row in zip(r.t, r.v, r.dvdt, r.mu_i, strict=True):
                w.writerow([r.mu, r.push, *(_fmt(float(x)) for x in row)])
    files.append(path)
    path = out / "gas.csv"
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["mu", "mean_dvdt", "sem", "n", "gas_fraction", "v_end_median", "used_in_fit"])
        for q in result.gas.points:
            w.writerow(
                [
                    _fmt(q.mu),
                    _fmt(q.mean),
                    _fmt(q.sem),
                    q.n,
                    _fmt(q.gas_fraction),
                    _fmt(q.v_end_median),
                    int(q.used_in_fit),
                ]
            )
    files.append(path)
    save_friction(curve, result.runs, str(out / "fig4a.png"), result.collapse, result.law)
    save_gas(result.gas, str(out / "fig4b.png"))
    files += [out / "fig4a.png", out / "fig4b.png"]
    return files


def report(result: FrictionFig4) -> dict[str, Any]:
    """Status of every solver, and the measured figures, for run.json."""
    rep, coll, gas = result.law_report, result.collapse, result.gas
    solvers = [
        {"name": "steady curve", "status": rep.curve.status, "message": rep.curve.message},
        # the fit's integer status as a word, the code kept (docs/cli.md)
        {
            "name": "eq. (6) fit",
            **coded_status({"status": rep.status, "message": rep.message}, FIT_STATUS),
        },
        {"name": "collapse", "status": coll.status, "message": coll.message},
        {"name": "gas sweep", "status": gas.status, "message": gas.message},
    ]
    solvers += [
        {
            "name": f"transient mu={r.mu:g} push={r.push:g}",
            "status": r.status,
            "message": r.message,
            "points": int(r.t.size),
        }
        for r in result.runs
    ]
    law = result.law
    results = {
        "mu_d": law.mu_d,
        "dmu": law.dmu,
        "i_d": law.i_d,
        "uncertainties": dict(zip(("mu_d", "dmu", "i_d"), rep.fit.errors, strict=True)),
        "fit_rms": rep.fit.rms,
        "mu_d_bisection": rep.mu_d_bisection,
        "mu_inf": rep.mu_inf,
        "i_inf": rep.i_inf,
        "collapse_tol": coll.tol,
        "collapse_v_range": [coll.v_lo, coll.v_hi],
        "collapse_max_deviation": coll.max_deviation,
        "mu_g": gas.mu_g,
        "mu_g_err": gas.mu_g_err,
        "mu_g_reduced_chi2": gas.reduced_chi2,
        "gas_slope": gas.slope,
        "gas_slope_err": gas.slope_err,
        "mu_g_free": gas.mu_g_free,
    }
    return {"solvers": solvers, "results": {k: _finite(v) for k, v in results.items()}}


def _finite(v: Any) -> Any:
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if isinstance(v, list):
        return [_finite(x) for x in v]
    if isinstance(v, dict):
        return {k: _finite(x) for k, x in v.items()}
    return v


if __name__ == "__main__":
    import sys

    from granflow.cli import main

    sys.exit(main(["case", "run", "friction_fig4", *sys.argv[1:]]))
