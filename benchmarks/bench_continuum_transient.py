"""Benchmark of the transient FiPy solvers (continuum.flows.transient), issues 4 and 7.

Measures, in one run:

* the start-up from rest to the steady state of a 20 d layer on 200 cells (target
  < 10 s), with its step, Newton and FiPy-solve counts, against two baselines measured
  here: one FiPy assembly + solve of the same linear system, and the steady solver
  (continuum.flows.incline) on the same grid;
* a cProfile of that run, grouped into FiPy matrix assembly, the FiPy linear solve,
  the NumPy residuals (line search included) and the LU of the chord steps;
* the convergence table and the cost growth with the number of cells: L2 error against
  the closed form, steps, solves, wall and CPU at 50, 100, 200, 400 and 800 cells; the
  observed order (polyfit of log error against log dz) and the exponent of the CPU
  time in the number of cells;
* plane shear start-up on 100 cells, without and with gravity.

Run: ``python benchmarks/bench_continuum_transient.py [--quick] [--json FILE]``
"""

from __future__ import annotations

import cProfile
import math
import pstats
import time

import numpy as np
from _report import best, ms, sec, standalone, table

from continuum.flows.incline import incline_closed_form, solve_incline
from continuum.flows.transient import solve_incline_transient, solve_shear_transient
from continuum.material import EXPONENTIAL_ILLUSTRATIVE, JOP_GLASS_BEADS, Material

TITLE = "Transient continuum flows"

M = Material()
H = 20 * M.d
ALPHA = 25.0
LAW = EXPONENTIAL_ILLUSTRATIVE


def _timed(fn, *args, **kwargs):
    w, c = time.perf_counter(), time.process_time()
    out = fn(*args, **kwargs)
    return out, time.perf_counter() - w, time.process_time() - c


def _one_fipy_solve(n: int, repeat: int) -> float:
    """Best wall time (s) of one assembly + solve of the Newton system on n cells."""
    import fipy as fp

    mesh = fp.Grid1D(nx=n, dx=H / n)
    delta = fp.CellVariable(mesh=mesh, value=0.0)
    delta.constrain(0.0, mesh.facesLeft)
    coeff = fp.FaceVariable(mesh=mesh, value=1.0)
    mass = fp.CellVariable(mesh=mesh, value=1.0)
    rhs = fp.CellVariable(mesh=mesh, value=1.0)
    eq = fp.DiffusionTerm(coeff=coeff) - fp.ImplicitSourceTerm(coeff=mass) - rhs == 0.0
    k = [0]

    def solve() -> None:
        k[0] += 1
        coeff.setValue(1.0 + 1e-3 * k[0])  # a new coefficient each time, as in Newton
        eq.solve(var=delta)

    solve()  # first call builds FiPy's caches
    return best(solve, 1, repeat)


def _l2(r) -> float:
    i_flow = float(LAW.inverse(math.tan(math.radians(ALPHA))))
    ref = incline_closed_form(r.z, ALPHA, H, i_flow, M).u
    return float(np.sqrt(np.sum((r.u_final - ref) ** 2) / np.sum(ref**2)))


def _run(n: int, repeat_solve: int) -> dict:
    r, wall, cpu = _timed(solve_incline_transient, M, LAW, alpha_deg=ALPHA, h=H, n_cells=n)
    hist = r.history
    return {
        "cells": n,
        "dz_over_d": H / n / M.d,
        "status": r.status,
        "message": r.message,
        "wall_s": wall,
        "cpu_s": cpu,
        "steps": int(r.n_steps),
        "newton": int(r.n_newton),
        "fipy_solves": int(r.n_fipy_solves),
        "l2_error": _l2(r),
        "steady_residual": float(hist.steady_residual[-1]),
        "momentum_imbalance": float(np.max(hist.momentum_imbalance) / np.max(hist.driving)),
        "one_fipy_solve_s": _one_fipy_solve(n, repeat_solve),
    }


def _profile(n: int) -> dict:
    """cProfile of the n-cell start-up, grouped (cumulative times, s)."""
    pr = cProfile.Profile()
    pr.enable()
    solve_incline_transient(M, LAW, alpha_deg=ALPHA, h=H, n_cells=n)
    pr.disable()
    st = pstats.Stats(pr)

    def cum(fragment: str, func: str) -> float:
        return sum(v[3] for k, v in st.stats.items() if fragment in k[0] and k[2] == func)

    return {
        "cells": n,
        "total_s": float(st.total_tt),
        "fipy_term_solve_s": cum("fipy/terms/term.py", "solve"),
        "fipy_assembly_s": cum("fipy/terms/term.py", "_prepareLinearSystem"),
        "residual_s": cum("continuum/flows/column.py", "residual"),
        "chord_lu_s": cum("continuum/flows/column.py", "_factorise"),
    }


def measure(quick: bool = False) -> dict:
    """Single runs (wall and process CPU time, s) of the transient solvers."""
    cells = [20, 40] if quick else [50, 100, 200, 400, 800]
    n_main = 40 if quick else 200
    n_shear = 20 if quick else 100
    repeat_solve = 3 if quick else 20
    out: dict = {"main_cells": n_main, "alpha_deg": ALPHA, "h_over_d": H / M.d}
    out["law"] = {"mu_d": LAW.mu_d, "dmu": LAW.dmu, "i_d": LAW.i_d}
    runs = [_run(n, repeat_solve) for n in cells]
    out["runs"] = runs
    main = next(r for r in runs if r["cells"] == n_main)
    z = (np.arange(n_main) + 0.5) * H / n_main
    out["steady_solver_s"] = best(
        lambda: solve_incline(ALPHA, H, LAW, M, z=z), 10, 3 if quick else 7
    )
    out["profile"] = None if quick else _profile(n_main)
    ns = np.array(cells, dtype=float)
    out["order"] = float(np.polyfit(np.log(H / ns), np.log([r["l2_error"] for r in runs]), 1)[0])
    out["cpu_exponent"] = float(np.polyfit(np.log(ns), np.log([r["cpu_s"] for r in runs]), 1)[0])
    out["solves_exponent"] = float(
        np.polyfit(np.log(ns), np.log([r["fipy_solves"] for r in runs]), 1)[0]
    )
    out["main"] = main
    shear = []
    for grav, law in ((False, JOP_GLASS_BEADS), (True, LAW)):
        r, wall, cpu = _timed(solve_shear_transient, M, law, gap=H, p_wall=100.0,
                              v_wall=0.05, gravity=grav, n_cells=n_shear)  # fmt: skip
        shear.append(
            {
                "gravity": grav,
                "status": r.status,
                "wall_s": wall,
                "cpu_s": cpu,
                "steps": int(r.n_steps),
                "fipy_solves": int(r.n_fipy_solves),
            }
        )
    out["shear_cells"] = n_shear
    out["shear"] = shear
    return out


def render(r: dict) -> str:
    m, n = r["main"], r["main_cells"]
    law = r["law"]
    steady = r["steady_solver_s"]
    sh = {s["gravity"]: s for s in r["shear"]}
    rows = [
        [
            f"incline start-up from rest to steady, {n} cells (seed's law, "
            f"{r['alpha_deg']:g} deg, h = {r['h_over_d']:g} d)",
            f"{sec(m['wall_s'])} wall, {sec(m['cpu_s'])} CPU; {m['steps']} steps, "
            f"{m['newton']} Newton iterations, {m['fipy_solves']} FiPy solves ({m['status']})",
            "< 10 s",
            f"one FiPy assembly + solve {ms(m['one_fipy_solve_s'], 2)} (the run is "
            f"{m['wall_s'] / m['one_fipy_solve_s']:.0f} of them); steady solver "
            f"{ms(steady)} (ratio {m['wall_s'] / steady:.2g})",
        ],
        [
            f"plane shear start-up, {r['shear_cells']} cells, without / with gravity",
            f"{sec(sh[False]['wall_s'])} / {sec(sh[True]['wall_s'])} wall, "
            f"{sec(sh[False]['cpu_s'])} / {sec(sh[True]['cpu_s'])} CPU; "
            f"{sh[False]['steps']} / {sh[True]['steps']} steps "
            f"({sh[False]['status']} / {sh[True]['status']})",
            "",
            "",
        ],
    ]
    parts = [
        f"Single runs; the law is eq. (6) with mu_d = {law['mu_d']}, dmu = {law['dmu']}, "
        f"I_d = {law['i_d']}. CPU is the process time, the one-core cost on a shared machine.\n",
        table(["what", "measured", "target (issue 4)", "baseline in the same run"], rows),
        f"\nAt {n} cells the L2 error against the closed form is {m['l2_error']:.2e}, the final "
        f"steady residual {m['steady_residual']:.1e} and the largest momentum imbalance "
        f"{m['momentum_imbalance']:.1e} of the driving force.",
    ]
    p = r.get("profile")
    if p:
        tot = p["total_s"]
        lin = p["fipy_term_solve_s"] - p["fipy_assembly_s"]
        parts.append(
            f"\ncProfile of the {p['cells']}-cell start-up ({sec(tot)} under the profiler): "
            "FiPy's matrix assembly (`Term._prepareLinearSystem`) "
            f"{100 * p['fipy_assembly_s'] / tot:.0f} %, "
            f"the rest of FiPy's solve (linear solve) {100 * lin / tot:.0f} %, the NumPy "
            f"residuals (line search included) {100 * p['residual_s'] / tot:.0f} %, the LU of "
            f"the chord steps {100 * p['chord_lu_s'] / tot:.0f} %."
        )
    parts.append(
        "\nConvergence to the closed-form steady profile (modified pressure) and cost growth "
        "with the number of cells:\n"
    )
    rows = [
        [
            str(x["cells"]),
            f"{x['dz_over_d']:.3f}",
            f"{x['l2_error']:.3e}",
            str(x["steps"]),
            str(x["newton"]),
            str(x["fipy_solves"]),
            ms(x["one_fipy_solve_s"], 2),
            f"{x['fipy_solves'] * x['one_fipy_solve_s'] / x['wall_s']:.2f}",
            sec(x["wall_s"]),
            sec(x["cpu_s"]),
        ]
        for x in r["runs"]
    ]
    parts.append(
        table(
            [
                "cells",
                "dz / d",
                "L2 error (relative)",
                "steps",
                "Newton",
                "FiPy solves",
                "one FiPy solve",
                "solves x one solve / wall",
                "wall",
                "CPU",
            ],
            rows,
        )
    )
    runs = r["runs"]
    cells = [x["cells"] for x in runs]
    one = [x["one_fipy_solve_s"] for x in runs]
    share = [x["fipy_solves"] * x["one_fipy_solve_s"] / x["wall_s"] for x in runs]
    parts.append(
        f"\nObserved order (polyfit of log error against log dz): {r['order']:.3f}. CPU time "
        f"~ cells^{r['cpu_exponent']:.2f} over {cells[0]} to {cells[-1]} cells. One FiPy "
        f"assembly + solve costs {ms(min(one), 2)} to {ms(max(one), 2)} from {cells[0]} to "
        f"{cells[-1]} cells, and the FiPy solves times that cost make "
        f"{min(share):.2f}–{max(share):.2f} of the wall time: the cost follows the number of "
        f"FiPy solves (~ cells^{r['solves_exponent']:.2f}, more steps and Newton iterations "
        "on finer grids) more than the size of each solve."
    )
    return "\n".join(parts) + "\n"


def main() -> None:
    standalone(measure, render, TITLE)


if __name__ == "__main__":
    main()
