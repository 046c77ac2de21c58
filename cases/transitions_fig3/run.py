"""Transitions versus friction f and restitution e: mu_d, mu_inf, I_d, I_inf (seed fig. 3).

Shows how the ends of the liquid branch move with the contact parameters: mu_d(f) at
e = 0 (fig. 3a), mu_d(e) and mu_inf(e) at f = 0.25 (fig. 3b), and I_d(e), I_inf(e)
(fig. 3c), with the triple point e* above which no liquid state exists. Each point is one
call of core_grain.transition_points (bisections on the existence of the liquid state and a fit
of eq. (3)). The points run on one
local process per core (``workers``); the results do not depend on their number.

Run: granflow case run transitions_fig3 [--fast] [--set n_e=10]
"""

from __future__ import annotations

import csv
import math
import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from core_grain.params import GrainParams
from core_grain.sweeps import transitions_many, triple_point
from core_grain.transition_points import Transitions
from granflow.case_runner import Parameter

# Parameters (values and [fast] overrides in case.toml)
PARAMETERS = {
    "j": Parameter("float", "1", "moment of inertia I / (m d^2)", 0.0, 1.0, lo_open=True),
    "lam": Parameter("float", "d", "spacing of the line grains", 1.0, 2.0, hi_open=True),
    "e_f": Parameter("float", "1", "restitution of the f sweep", 0.0, 1.0),
    "f_min": Parameter("float", "1", "smallest contact friction", 0.0, 10.0, lo_open=True),
    "f_max": Parameter("float", "1", "largest contact friction", 0.0, 10.0, lo_open=True),
    "n_f": Parameter("int", "1", "number of f values", 1, 200),
    "f_spacing": Parameter("str", "-", "spacing of the f values", choices=("log", "linear")),
    "f_e": Parameter("float", "1", "contact friction of the e sweep", 0.0, 10.0),
    "e_min": Parameter("float", "1", "smallest restitution", 0.0, 1.0, hi_open=True),
    "e_max": Parameter("float", "1", "largest restitution", 0.0, 1.0, True, True),
    "n_e": Parameter("int", "1", "number of e values", 1, 200),
    "tol_mu": Parameter("float", "1", "bisection tolerance on mu_d", 1e-8, 1e-2),
    "n_fit": Parameter("int", "1", "points of the eq. (3) fit", 3, 100),
    "n_grains_inf": Parameter("int", "1", "grains per run of the bounded-motion test", 20, 100000),
    "triple_point": Parameter("bool", "-", "bisect for the triple point e*"),
    "workers": Parameter("int", "1", "local processes (0: one per core)", 0, 256),
}


def validate(params: dict[str, Any]) -> None:
    """Cross-parameter checks (each parameter's own range is checked by the runner)."""
    for lo, hi in (("f_min", "f_max"), ("e_min", "e_max")):
        if not params[lo] <= params[hi]:
            msg = f"{lo}={params[lo]} and {hi}={params[hi]}: {lo} must not exceed {hi}"
            raise ValueError(msg)


@dataclass(frozen=True, eq=False)
class Fig3:
    """Transitions along f (at e = e_f) and along e (at f = f_e), and the triple point."""

    params: dict[str, Any]
    sweep_f: list[Transitions]
    sweep_e: list[Transitions]
    e_star: float  # NaN if not computed or not bracketed
    e_star_message: str
    e_star_bracket: tuple[float, float]  # last e with, first e without a liquid state


def sweep_values(params: dict[str, Any]) -> tuple[np.ndarray, np.ndarray]:
    """The f values (log or linear) and the e values (linear) of the two sweeps."""
    f_lo, f_hi, n_f = params["f_min"], params["f_max"], params["n_f"]
    if params["f_spacing"] == "log":
        fs = np.geomspace(f_lo, f_hi, n_f)
    else:
        fs = np.linspace(f_lo, f_hi, n_f)
    return fs, np.linspace(params["e_min"], params["e_max"], params["n_e"])


def run(
    params: dict[str, Any],
    fast: bool = False,
    progress: Callable[[int, int, str], None] | None = None,
) -> Fig3:
    """Transitions at every (e_f, f) and (e, f_e); points shared by both sweeps run once."""
    # Model
    base = GrainParams(mu=0.3, e=0.0, f=0.0, j=params["j"], lam=params["lam"])
    fs, es = sweep_values(params)
    points = [(params["e_f"], float(f)) for f in fs] + [(float(e), params["f_e"]) for e in es]
    # Solve
    todo = list(dict.fromkeys(points))
    grains = [GrainParams(mu=0.3, e=e, f=f, j=base.j, lam=base.lam) for e, f in todo]
    # each point is deterministic, so the result does not depend on the number of workers
    workers = params["workers"] or os.cpu_count() or 1

    def tick(k: int, n: int) -> None:
        if progress is not None:
            progress(k, n, f"transitions e={todo[k - 1][0]:.3g} f={todo[k - 1][1]:.3g}")

    found = transitions_many(
        grains,
        tick,
        workers=workers,
        tol_mu=params["tol_mu"],
        n_fit=params["n_fit"],
        n_grains_inf=params["n_grains_inf"],
    )
    done: dict[tuple[float, float], Transitions] = dict(zip(todo, found, strict=True))
    sweep_f = [done[pt] for pt in points[: len(fs)]]
    sweep_e = [done[pt] for pt in points[len(fs) :]]
    # Triple point: bisect between the last e with a liquid state and the first without
    liquid = [t.e for t in sweep_e if _liquid(t)]
    none = [t.e for t in sweep_e if t.status == "no-liquid" and (not liquid or t.e > max(liquid))]
    e_star, msg, bracket = math.nan, "not bracketed by the e sweep", (math.nan, math.nan)
    if liquid and none:
        bracket = (max(liquid), min(none))
        msg = f"bracketed by the sweep: e* in [{bracket[0]:g}, {bracket[1]:g}]"
        if params["triple_point"]:
            at_f_e = GrainParams(mu=0.3, f=params["f_e"], j=base.j, lam=base.lam)
            e_star, how = triple_point(at_f_e, *bracket)
            msg += f"; {how}"
    return Fig3(dict(params), sweep_f, sweep_e, e_star, msg, bracket)


def _liquid(t: Transitions) -> bool:
    return t.status == "converged" and t.mu_inf > t.mu_d


def check(result: Fig3) -> None:
    """Physics checks; raises AssertionError naming the first one that fails."""
    tol = result.params["tol_mu"]
    seed_a = result.params["e_f"] == 0.0  # the seed's panel (a)
    # (a) Where a liquid branch exists it lies between mu_d and mu_inf, below mu_s; at
    # e = 0 it exists at every f ...
    for t in result.sweep_f:
        if seed_a:
            assert _liquid(t), f"f={t.f}: no liquid branch ({t.status}: {t.message})"
        if _liquid(t):
            assert 0.0 < t.mu_d < t.mu_s, f"f={t.f}: mu_d={t.mu_d} outside (0, mu_s={t.mu_s})"
            assert t.I_d > 0.0, f"f={t.f}: I_d={t.I_d}"
    # ... and mu_d does not increase with f (the seed: it "very slightly decreases" from
    # f = 0.01 to 0.1; measured 0.1846 -> 0.1460, then flat to 0.1417 at f = 0.3).
    if seed_a:
        fs = np.array([t.f for t in result.sweep_f])
        mu_d = np.array([t.mu_d for t in result.sweep_f])[np.argsort(fs)]
        assert np.all(np.diff(mu_d) <= 2.0 * tol + 1e-9), f"mu_d(f) increases: {mu_d}"
    # (b) Along e: liquid below the triple point, none above it (a single threshold).
    flags = [_liquid(t) for t in sorted(result.sweep_e, key=lambda t: t.e)]
    assert flags == sorted(flags, reverse=True), f"liquid / no liquid not separated: {flags}"
    if result.params["e_min"] == 0.0:
        assert flags[0], "no liquid state at e = 0"
    liq = sorted((t for t in result.sweep_e if _liquid(t)), key=lambda t: t.e)
    if not liq:
        return
    # mu_d hardly depends on e (the liquid branch is "almost independent of e and f"): it
    # rises slowly, measured 0.1417 (e = 0) to 0.1813 (e = 0.9) at f = 0.25, spread 0.040
    mu_d_e = [t.mu_d for t in liq]
    spread = max(mu_d_e) - min(mu_d_e)
    assert spread < 0.05, f"mu_d(e) spreads by {spread}"
    assert np.all(np.diff(mu_d_e) >= -2.0 * tol), f"mu_d(e) falls with e: {mu_d_e}"
    # mu_inf and I_inf fall with e (the liquid-gas transition is controlled by e).
    if len(liq) >= 2 and liq[-1].e >= liq[0].e + 0.3:
        assert liq[-1].mu_inf < liq[0].mu_inf, "mu_inf must fall with e"
        assert liq[-1].I_inf < liq[0].I_inf, "I_inf must fall with e"
    if math.isfinite(result.e_star):
        lo, hi = result.e_star_bracket
        assert lo <= result.e_star <= hi, f"e*={result.e_star} outside the sweep's [{lo}, {hi}]"


_COLUMNS = (
    "e",
    "f",
    "j",
    "lam",
    "mu_s",
    "mu_d",
    "mu_inf",
    "I_d",
    "dmu",
    "I_inf",
    "I_d_err",
    "dmu_err",
    "fit_points",
    "fit_rms",
    "tol_mu",
    "mu_p1",
    "I_p1",
    "p1_end",
    "p1_multiplier",
    "n_grains_inf",
    "start",
    "status",
    "message",
)


def _write_sweep(path: Path, sweep: list[Transitions]) -> Path:
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow([*_COLUMNS, "fit_mu_lo", "fit_mu_hi"])
        for t in sweep:
            row = [getattr(t, c) for c in _COLUMNS] + list(t.fit_range)
            w.writerow([f"{x:.10g}" if isinstance(x, float) else x for x in row])
    return path


def write(result: Fig3, outdir: str | Path, fmt: str = "png") -> list[Path]:
    """transitions_f.csv, transitions_e.csv and fig. 3 (transitions.png, .svg or .pdf)."""
    from granflow.plotting import grain as plotting

    out = Path(outdir)
    files = [
        _write_sweep(out / "transitions_f.csv", result.sweep_f),
        _write_sweep(out / "transitions_e.csv", result.sweep_e),
    ]
    mark = result.e_star if math.isfinite(result.e_star) else result.e_star_bracket
    fig = plotting.plot_transitions(result.sweep_f, result.sweep_e, mark)
    fig.suptitle(
        f"Transitions of one grain (seed fig. 3): j = {result.params['j']:g}, "
        f"λ = {result.params['lam']:g}",
        fontsize=14,
    )
    files.append(plotting.save_figure(fig, out / f"transitions.{fmt}"))
    return files


def report(result: Fig3) -> dict[str, Any]:
    """Status of every transitions computation and the triple point, for run.json."""
    solvers = [
        {
            "name": f"transitions e={t.e:g} f={t.f:g}",
            "status": t.status,
            "message": t.message,
            "tol_mu": t.tol_mu,
            "fit_points": t.fit_points,
        }
        for t in result.sweep_f + result.sweep_e
    ]
    solvers.append(
        {
            "name": "triple point",
            "status": "converged" if math.isfinite(result.e_star) else "not-computed",
            "message": result.e_star_message,
        }
    )
    results = {
        "f": [t.f for t in result.sweep_f],
        "mu_d_of_f": [t.mu_d for t in result.sweep_f],
        "e": [t.e for t in result.sweep_e],
        "mu_d_of_e": [t.mu_d for t in result.sweep_e],
        "mu_inf_of_e": [t.mu_inf for t in result.sweep_e],
        "i_d_of_e": [t.I_d for t in result.sweep_e],
        "i_inf_of_e": [t.I_inf for t in result.sweep_e],
        "e_star": result.e_star,
        "e_star_bracket": list(result.e_star_bracket),
    }
    return {"solvers": solvers, "results": results}


if __name__ == "__main__":
    import sys

    from granflow.cli import main

    sys.exit(main(["case", "run", "transitions_fig3", *sys.argv[1:]]))
