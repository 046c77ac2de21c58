"""Benchmark of the avalanche-front solver (continuum.fronts), issues 5 and 7.

* Scenario 2 (erodible layer fed at the top, e = f = 0) on 2,000 cells, L = 1000 d, to
  t = 500 sqrt(d/g) (target: under 30 s on one core): wall and process (CPU) time,
  steps, cost per cell-step and its ratio to a baseline measured in the same run, the
  bare hyperbolic operator (HLL + hydrostatic reconstruction, no sources) on the same
  grid in numpy (``Solver._rhs_numpy``, the baseline of every earlier measurement), i.e.
  the number of numpy hyperbolic evaluations a full step costs; the compiled operator
  (``hyperbolic_kernel``, what the solver runs from 200 cells on) is timed too; mass error.
* The same run with the three-layer model (``--ejection on``, grain interface; issue 13,
  target: under 20 s CPU), with its ratio to the bare operator and to the two-layer run.
* Cost growth with the number of cells: the same scenario on 500, 1,000 and 2,000
  cells to a shorter t = 100 sqrt(d/g); CPU time, steps and the fitted exponents in
  the number of cells (the time step follows the CFL condition, so steps grow with
  the cells too).

Run: python benchmarks/bench_fronts.py [--quick] [--json FILE]
"""

from __future__ import annotations

import math
import time

import numpy as np
from _report import sec, standalone, table

from continuum.fronts.gas import gas_closures
from continuum.fronts.interface import GrainExchange
from continuum.fronts.model import FrontModel, illustrative_rheology
from continuum.fronts.scenarios import erodible_front
from continuum.fronts.scheme import Grid, Solver

TITLE = "Avalanche fronts"

LENGTH = 1000.0


def baseline_rhs(
    model: FrontModel, cells: int, n_calls: int, repeat: int, compiled: bool = False
) -> float:
    """Best CPU seconds per cell of one evaluation of the hyperbolic operator: numpy
    (``Solver._rhs_numpy``, the baseline), or ``compiled`` (``Solver.rhs``, compiled from
    200 cells on)."""
    solver = Solver(model, Grid(LENGTH, cells))
    rhs = solver.rhs if compiled else solver._rhs_numpy
    rng = np.random.default_rng(0)
    h = rng.uniform(0.0, 5.0, cells)
    q = h * rng.uniform(0.0, 2.0, cells)
    b = np.full(cells, 5.0)
    rhs(h, q, b)  # first call: caches
    t_best = math.inf
    for _ in range(repeat):
        c0 = time.process_time()
        for _ in range(n_calls):
            rhs(h, q, b)
        t_best = min(t_best, time.process_time() - c0)
    return t_best / (n_calls * cells)


def _finite(x: float) -> float | None:
    """A float, or None (JSON null) where the measurement has none."""
    return float(x) if math.isfinite(x) else None


def _front(
    rh, alpha: float, cells: int, t_end: float, n_snapshots: int, three_layer: bool = False
) -> dict:
    extra = {}
    if three_layer:
        extra = {"ejection": gas_closures(0.0, 0.0, alpha), "interface": GrainExchange()}
    w0, c0 = time.perf_counter(), time.process_time()
    res = erodible_front(
        rh,
        alpha_deg=alpha,
        cells=cells,
        length=LENGTH,
        t_end=t_end,
        n_snapshots=n_snapshots,
        **extra,
    )
    wall, cpu = time.perf_counter() - w0, time.process_time() - c0
    run, m = res.run, res.measurement
    return {
        "cells": cells,
        "t_end": t_end,
        "wall_s": wall,
        "cpu_s": cpu,
        "steps": int(run.steps),
        "mass_error": float(run.mass_error),
        "status": int(run.status),
        "message": run.message,
        "front_slope_deg": _finite(m.front_slope_deg),
        "interface_slope_deg": _finite(m.interface_slope_deg),
        "slope_drift_deg": [_finite(x) for x in m.slope_drift_deg],
        "measurement": m.message,
    }


def measure(quick: bool = False) -> dict:
    """Times in seconds; the main run and the growth series are single runs."""
    cells, t_end = (300, 50.0) if quick else (2000, 500.0)
    growth_cells, t_growth = ([100, 200, 300], 20.0) if quick else ([500, 1000, 2000], 100.0)
    rh = illustrative_rheology(0.0, 0.0)
    alpha = math.degrees(math.atan(0.5 * (rh.law.mu_min + min(rh.mu_inf, rh.mu_s))))
    model = FrontModel(rh, alpha)
    out: dict = {
        "alpha_deg": alpha,
        "length": LENGTH,
        "atan_mu_inf_deg": math.degrees(math.atan(rh.mu_inf)),
        "atan_mu_d_deg": math.degrees(math.atan(rh.law.mu_min)),
    }
    out["baseline_rhs_cpu_s_per_cell"] = baseline_rhs(
        model, cells, 40 if quick else 400, 3 if quick else 5
    )
    out["compiled_rhs_cpu_s_per_cell"] = baseline_rhs(
        model, cells, 40 if quick else 400, 3 if quick else 5, compiled=True
    )
    out["main"] = _front(rh, alpha, cells, t_end, 51)
    out["three_layer"] = _front(rh, alpha, cells, t_end, 51, three_layer=True)
    growth = []
    for n in growth_cells:
        f = _front(rh, alpha, n, t_growth, 11)
        f["baseline_rhs_cpu_s_per_cell"] = baseline_rhs(model, n, 40 if quick else 200, 3)
        growth.append(f)
    out["growth"] = growth
    ns = np.log(growth_cells)
    out["cpu_exponent"] = float(np.polyfit(ns, np.log([g["cpu_s"] for g in growth]), 1)[0])
    out["steps_exponent"] = float(np.polyfit(ns, np.log([g["steps"] for g in growth]), 1)[0])
    # CPU per step = fixed + per_cell x cells: the fixed part is the per-step overhead
    per_cell, fixed = np.polyfit(growth_cells, [g["cpu_s"] / g["steps"] for g in growth], 1)
    out["step_fit"] = {"fixed_s": float(fixed), "per_cell_s": float(per_cell)}
    return out


def _deg(x: float | None) -> str:
    return "not measured" if x is None else f"{x:.2f} deg"


def _per(x: dict) -> float:
    """CPU seconds per cell-step."""
    return x["cpu_s"] / (x["steps"] * x["cells"])


def render(r: dict) -> str:
    m = r["main"]
    base = r["baseline_rhs_cpu_s_per_cell"]
    per = _per(m)
    rows = [
        [
            f"scenario 2 (erodible layer, fed), {m['cells']:,} cells, L = {r['length']:g} d, "
            f"t = {m['t_end']:g} sqrt(d/g), alpha = {r['alpha_deg']:.2f} deg",
            f"**{sec(m['cpu_s'])} CPU**, {sec(m['wall_s'])} wall; {m['steps']:,} steps",
            "< 30 s on one core",
            "",
        ],
        [
            "cost per cell-step (CPU)",
            f"{per * 1e6:.3f} µs",
            "",
            f"bare hyperbolic operator (numpy) {base * 1e6:.3f} µs per cell: a step costs "
            f"{per / base:.1f} evaluations"
            + (
                f" (the compiled operator: {r['compiled_rhs_cpu_s_per_cell'] * 1e6:.3f} µs)"
                if "compiled_rhs_cpu_s_per_cell" in r  # results stored before have none
                else ""
            ),
        ],
        ["mass error (max over steps, relative)", f"{m['mass_error']:.1e}", "", ""],
    ]
    t3 = r.get("three_layer")  # results stored before issue 13 have none
    if t3 is not None:
        rows.append(
            [
                "the same with the three-layer model (--ejection on, grain interface)",
                f"**{sec(t3['cpu_s'])} CPU**, {sec(t3['wall_s'])} wall; {t3['steps']:,} steps",
                "< 20 s on one core (issue 13)",
                f"{_per(t3) / base:.1f} evaluations per step; {t3['cpu_s'] / m['cpu_s']:.2f} "
                f"x the two-layer run",
            ]
        )
    parts = [
        "Single runs. CPU is the process time, the one-core cost on a shared machine.\n",
        table(["what", "measured", "target (issue 5)", "baseline in the same run"], rows),
        f"\nFront slope {_deg(m['front_slope_deg'])} (atan mu_inf = "
        f"{r['atan_mu_inf_deg']:.2f} deg), interface slope {_deg(m['interface_slope_deg'])} "
        f"(atan mu_d = {r['atan_mu_d_deg']:.2f} deg); drifts over the last quarter "
        f"{_deg(m['slope_drift_deg'][0])} / {_deg(m['slope_drift_deg'][1])}. Details in "
        "[docs/fronts.md](docs/fronts.md).\n",
    ]
    g, sf = r["growth"], r["step_fit"]
    parts.append(
        f"Cost growth with the number of cells (same scenario, to t = {g[0]['t_end']:g} "
        "sqrt(d/g)):\n"
    )
    parts.append(
        table(
            ["cells", "steps", "CPU", "wall", "per cell-step (CPU)", "evaluations per step"],
            [
                [
                    f"{x['cells']:,}",
                    f"{x['steps']:,}",
                    sec(x["cpu_s"]),
                    sec(x["wall_s"]),
                    f"{_per(x) * 1e6:.3f} µs",
                    f"{_per(x) / x['baseline_rhs_cpu_s_per_cell']:.1f}",
                ]
                for x in g
            ],
        )
    )
    parts.append(
        f"\nCPU time ~ cells^{r['cpu_exponent']:.2f}; steps ~ cells^{r['steps_exponent']:.2f} "
        "(the time step follows the CFL condition), so the cell-steps grow as "
        f"cells^{1 + r['steps_exponent']:.2f}. The CPU time per step fits "
        f"{sf['fixed_s'] * 1e3:.3f} ms + {sf['per_cell_s'] * 1e6:.3f} µs x cells: "
        + (
            f"below {sf['fixed_s'] / sf['per_cell_s']:,.0f} cells the part of a step's cost "
            "that does not depend on the grid dominates, so the cost grows more slowly than "
            "the cell-steps.\n"
            if sf["per_cell_s"] > 0 and sf["fixed_s"] > 0
            else "no clear split into a fixed and a per-cell cost.\n"
        )
    )
    return "\n".join(parts)


def main() -> None:
    standalone(measure, render, TITLE)


if __name__ == "__main__":
    main()
