"""Avalanche on an erodible pile: which slopes the front and the static/flowing interface select.

A static layer on a slope between its stopping and starting angles is fed at the top (or a
patch of it is released). The flow erodes the layer. The seed predicts a free surface at
atan(mu_inf) at the front and an interface at atan(mu_d); this depth-averaged model
(docs/fronts.md, continuum.fronts.scenarios.erodible_front) selects neither: entraining
grains at rest adds a drag at the tip that steepens the front beyond atan(mu_inf), and
the interface lies between atan(mu_d) and the pile slope. A second run with weak
entrainment recovers atan(mu_inf) at the front. About 18 s at full resolution, 3 s
with --fast (measured: BENCHMARKS.md, "Teaching cases").

Run: granflow case run front_erodible [--fast] [--set erosion_speed=0.3]
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from continuum.fronts.model import FrontRheology, params_from_grain
from continuum.fronts.scenarios import ScenarioResult, erodible_front
from core_grain.params import GrainParams
from granflow.case_runner import Parameter
from granflow.cli.output import front_statuses

# Parameters (values and [fast] overrides in case.toml)
PARAMETERS = {
    "e": Parameter("float", "1", "normal restitution of the grains", 0.0, 1.0, hi_open=True),
    "f": Parameter("float", "1", "contact friction of the grains", 0.0, 10.0),
    "alpha_deg": Parameter("float", "deg", "slope of the static layer", 0.0, 90.0, True, True),
    "bed": Parameter("float", "d", "thickness of the static layer", 0.0, 1e3, lo_open=True),
    "trigger": Parameter("str", "-", "how the avalanche starts", choices=("feed", "release")),
    "h_in": Parameter("float", "d", "thickness of the fed flow", 0.0, 1e3, lo_open=True),
    "release_depth": Parameter("float", "d", "depth of the released patch", 0.0, 1e3, True),
    "erosion_speed": Parameter("float", "sqrt(g d)", "exchange rate V_e", 0.0, 100.0, True),
    "weak_erosion_speed": Parameter(
        "float", "sqrt(g d)", "V_e of the weak-entrainment comparison run", 0.0, 100.0, True
    ),
    "length": Parameter("float", "d", "length of the domain", 10.0, 1e5),
    "t_end": Parameter("float", "sqrt(d/g)", "simulated time", 0.0, 1e6, lo_open=True),
    "weak_t_end": Parameter(
        "float", "sqrt(d/g)", "simulated time of the weak-entrainment run", 0.0, 1e6, True
    ),
    "cells": Parameter("float_list", "1", "grids, coarse to fine", 20.0, 1e5),
    "n_snapshots": Parameter("int", "1", "stored snapshots of each run", 5, 1000),
}


def rheology(params: dict[str, Any]) -> FrontRheology:
    """The front rheology of the grain (e, f) (seed's j = 1/20, touching line grains)."""
    return params_from_grain(GrainParams(e=params["e"], f=params["f"]))


def validate(params: dict[str, Any]) -> None:
    """Integer grid sizes; a metastable layer: mu_d < tan(alpha) < mu_s."""
    for n in params["cells"]:
        if n != int(n):
            msg = f"cells={params['cells']}: every grid size must be an integer"
            raise ValueError(msg)
    rh = rheology(params)
    t = math.tan(math.radians(params["alpha_deg"]))
    bed = np.array([params["bed"]])
    mu_d, mu_s = float(rh.mu_d(bed)[0]), float(rh.mu_s_of(bed)[0])
    if not mu_d < t < mu_s:
        lo, hi = math.degrees(math.atan(mu_d)), math.degrees(math.atan(mu_s))
        msg = (
            f"alpha_deg={params['alpha_deg']} is out of range: a layer at rest that a flow can "
            f"erode needs atan(mu_d)={lo:.4g} < alpha_deg < atan(mu_s)={hi:.4g}"
        )
        raise ValueError(msg)
    if params["trigger"] == "release" and not params["release_depth"] <= params["bed"]:
        msg = f"release_depth={params['release_depth']} is out of range: it must be <= bed"
        raise ValueError(msg)


@dataclass(frozen=True, eq=False)
class ErodibleFronts:
    """One run per grid at erosion_speed, and one weak-entrainment run on the finest grid."""

    params: dict[str, Any]
    runs: list[ScenarioResult]
    weak: ScenarioResult

    @property
    def finest(self) -> ScenarioResult:
        return self.runs[-1]


def _scenario(
    params: dict[str, Any], rh: FrontRheology, cells: int, v_e: float, t_end: float
) -> ScenarioResult:
    return erodible_front(
        rh, alpha_deg=params["alpha_deg"], bed=params["bed"], trigger=params["trigger"],
        h_in=params["h_in"], release_depth=params["release_depth"], erosion_speed=v_e,
        length=params["length"], cells=cells, t_end=t_end,
        n_snapshots=params["n_snapshots"],
    )  # fmt: skip


def run(
    params: dict[str, Any],
    fast: bool = False,
    progress: Callable[[int, int, str], None] | None = None,
) -> ErodibleFronts:
    """erodible_front on every grid, then the weak-entrainment run on the finest."""
    rh = rheology(params)
    grids = sorted(int(n) for n in params["cells"])
    runs = []
    for k, n in enumerate(grids):
        runs.append(_scenario(params, rh, n, params["erosion_speed"], params["t_end"]))
        if progress is not None:
            progress(k + 1, len(grids) + 1, f"erodible front on {n} cells")
    weak = _scenario(params, rh, grids[-1], params["weak_erosion_speed"], params["weak_t_end"])
    if progress is not None:
        progress(len(grids) + 1, len(grids) + 1, "weak entrainment")
    return ErodibleFronts(dict(params), runs, weak)


def tip_balance_deg(res: ScenarioResult) -> float:
    """Front slope from the tip momentum balance (docs/fronts.md, sec. 8), in degrees.

    tan(alpha) - ds/dx = mu_inf + E u / (g' h), and on the intact layer ahead of the tip
    E u / (g' h) -> V_e u_f (tan(alpha) - mu_d) / (g cos(alpha)) as h -> 0.
    """
    model, m = res.model, res.measurement
    drag = model.erosion_speed * m.front_speed * (model.tan_alpha - model.rheology.law.mu_min)
    return math.degrees(math.atan(model.rheology.mu_inf + drag / model.g_normal))


def seed_slopes(res: ScenarioResult) -> tuple[float, float]:
    """The seed's prediction: atan(mu_inf) at the front, atan(mu_d) at the interface (deg)."""
    rh = res.model.rheology
    return math.degrees(math.atan(rh.mu_inf)), math.degrees(math.atan(rh.law.mu_min))


def check(result: ErodibleFronts) -> None:
    """What the model does (not the seed's claim); AssertionError names the first failure."""
    for res in [*result.runs, result.weak]:
        tag = f"{int(res.setup['cells'])} cells, V_e = {res.model.erosion_speed:g}"
        assert res.status == 0, f"{tag}: {res.message}"
        assert res.run.mass_error < 1e-12, f"{tag}: mass error {res.run.mass_error:.3g}"
        assert res.run.min_h >= 0.0, f"{tag}: negative thickness {res.run.min_h}"
        assert float(np.min(res.run.b[-1])) < result.params["bed"], f"{tag}: nothing eroded"
        m = res.measurement
        assert math.isfinite(m.front_slope_deg), f"{tag}: front slope not measured ({m.message})"
        assert math.isfinite(m.interface_slope_deg), f"{tag}: interface not measured"
        # the interface lies between atan(mu_d) and the pile slope
        _, a_d = seed_slopes(res)
        assert a_d < m.interface_slope_deg < res.model.alpha_deg, (
            f"{tag}: interface {m.interface_slope_deg:.3f} deg outside (atan mu_d = {a_d:.3f}, "
            f"alpha = {res.model.alpha_deg:.3f})"
        )
        # the front slope is mu_inf plus the entrainment drag of the tip balance
        pred = tip_balance_deg(res)
        assert abs(m.front_slope_deg - pred) < 1.0, (
            f"{tag}: front slope {m.front_slope_deg:.3f} deg vs tip balance {pred:.3f} deg"
        )
    # with weak entrainment the front is at the ejection threshold atan(mu_inf)
    a_inf, _ = seed_slopes(result.weak)
    fw = result.weak.measurement.front_slope_deg
    if result.weak.model.erosion_speed <= 0.05:
        assert abs(fw - a_inf) < 1.0, f"weak entrainment: front {fw:.3f} vs atan mu_inf {a_inf:.3f}"
    # the measured slopes converge under grid refinement
    if len(result.runs) >= 2:
        a, b = result.runs[-2].measurement, result.runs[-1].measurement
        df = abs(a.front_slope_deg - b.front_slope_deg)
        di = abs(a.interface_slope_deg - b.interface_slope_deg)
        assert df < 1.0, f"front slope changes by {df:.3f} deg between the two finest grids"
        assert di < 0.1, f"interface slope changes by {di:.3f} deg between the two finest grids"


def write(result: ErodibleFronts, outdir: str | Path, fmt: str = "png") -> list[Path]:
    """front.csv (finest grid), slopes.csv; figures front_erodible and slopes (png, svg, pdf)."""
    import csv

    import matplotlib.pyplot as plt

    from granflow.cli.fronts import write_csv
    from granflow.plotting.fronts import front_figure, save_figure

    out = Path(outdir)
    files = [write_csv(result.finest, out / "front.csv")]
    path = out / "slopes.csv"
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["cells", "erosion_speed", "front_speed", "front_slope_deg",
                    "front_slope_geometric_deg", "tip_balance_deg", "atan_mu_inf_deg",
                    "interface_slope_deg", "atan_mu_d_deg", "alpha_deg", "slope_drift_front_deg",
                    "slope_drift_interface_deg", "mass_error"])  # fmt: skip
        for res in [*result.runs, result.weak]:
            m = res.measurement
            a_inf, a_d = seed_slopes(res)
            w.writerow([int(res.setup["cells"]), f"{res.model.erosion_speed:g}",
                        f"{m.front_speed:.8g}", f"{m.front_slope_deg:.6g}",
                        f"{m.front_slope_geometric_deg:.6g}", f"{tip_balance_deg(res):.6g}",
                        f"{a_inf:.6g}", f"{m.interface_slope_deg:.6g}", f"{a_d:.6g}",
                        f"{res.model.alpha_deg:.6g}", f"{m.slope_drift_deg[0]:.4g}",
                        f"{m.slope_drift_deg[1]:.4g}", f"{res.run.mass_error:.3g}"])  # fmt: skip
    files.append(path)
    fine = result.finest
    fig = front_figure(fine)
    fig.suptitle(
        rf"erodible layer of {result.params['bed']:g} $d$ at $\alpha$ = "
        rf"{fine.model.alpha_deg:.2f}$^\circ$, $V_e$ = {fine.model.erosion_speed:g} "
        rf"$\sqrt{{gd}}$, {int(fine.setup['cells'])} cells",
        fontsize=11,
    )
    files.append(save_figure(fig, out / f"front_erodible.{fmt}"))
    files.append(save_figure(_slopes_figure(result, plt), out / f"slopes.{fmt}"))
    plt.close("all")
    return files


def _slopes_figure(result: ErodibleFronts, plt: Any) -> Any:
    """Measured slopes against the grid, with the seed's and the tip-balance predictions.

    A slope is the angle beta of the thin-layer stress ratio, tan(beta) = tan(alpha) - ds/dx
    (continuum.fronts.measure), the quantity the seed compares with mu_inf and mu_d.
    """
    from matplotlib.ticker import FixedFormatter, FixedLocator, NullLocator

    fig, ax = plt.subplots(figsize=(7.0, 4.6), layout="constrained")
    cells = [int(r.setup["cells"]) for r in result.runs]
    v_e, v_w = result.finest.model.erosion_speed, result.weak.model.erosion_speed
    ax.semilogx(cells, [r.measurement.front_slope_deg for r in result.runs], "o-", color="C0",
                ms=7, label=rf"front, $V_e$ = {v_e:g}")  # fmt: skip
    ax.semilogx(cells, [tip_balance_deg(r) for r in result.runs], "x:", color="C0",
                label=r"tip balance $\mu_\infty + V_e u_f(\tan\alpha-\mu_d)/g'$")  # fmt: skip
    ax.semilogx(cells, [r.measurement.interface_slope_deg for r in result.runs], "s-",
                color="C1", ms=7, label=rf"interface, $V_e$ = {v_e:g}")  # fmt: skip
    nw = int(result.weak.setup["cells"])
    ax.semilogx([nw], [result.weak.measurement.front_slope_deg], "o", color="C2", mfc="none",
                ms=10, mew=2, label=rf"front, $V_e$ = {v_w:g}")  # fmt: skip
    ax.semilogx([nw], [result.weak.measurement.interface_slope_deg], "s", color="C4",
                mfc="none", ms=10, mew=2, label=rf"interface, $V_e$ = {v_w:g}")  # fmt: skip
    a_inf, a_d = seed_slopes(result.finest)
    ax.axhline(
        a_inf, color="C3", ls="--", label=rf"seed, front: $\arctan\mu_\infty$ = {a_inf:.1f}°"
    )
    ax.axhline(a_d, color="C2", ls="--", label=rf"seed, interface: $\arctan\mu_d$ = {a_d:.1f}°")
    ax.axhline(result.finest.model.alpha_deg, color="0.5", ls=":",
               label=rf"pile slope $\alpha$ = {result.finest.model.alpha_deg:.1f}°")  # fmt: skip
    ax.set_xlabel("cells (grid size; log scale)")
    ax.set_ylabel(r"slope angle $\beta$ (deg)")
    ax.set_title("what the model selects, against the seed's prediction", fontsize=10)
    # ticks at the grids used, plainly labelled (no 3x10^2 minor labels)
    grids = sorted({*cells, nw})
    ax.xaxis.set_major_locator(FixedLocator(grids))
    ax.xaxis.set_major_formatter(FixedFormatter([str(n) for n in grids]))
    ax.xaxis.set_minor_locator(NullLocator())
    ax.grid(alpha=0.3)
    ax.legend(
        fontsize=7,
        loc="center left",
        bbox_to_anchor=(1.01, 0.5),
        title="measured behind the tip:\n"
        r"$\tan\beta = \tan\alpha - \partial s/\partial x$"
        "\n(free surface s; interface: bed b),\nthe stress ratio a grain there feels",
        title_fontsize=7,
        alignment="left",
    )
    ax.set_xlim(min(cells) / 1.5, max(cells) * 1.5)
    return fig


def report(result: ErodibleFronts) -> dict[str, Any]:
    """Status of every run and the measured slopes against the seed's, for run.json."""
    solvers = []
    for res in [*result.runs, result.weak]:
        # the integer statuses as words, the codes kept (docs/cli.md)
        solvers.append(front_statuses(
            {"name": f"erodible_front {int(res.setup['cells'])} cells, "
                     f"V_e = {res.model.erosion_speed:g}",
             "status": res.status, "message": res.message, "steps": res.run.steps,
             "retries": res.run.retries, "mass_error": res.run.mass_error,
             "measure_status": res.measurement.status,
             "measure_message": res.measurement.message}
        ))  # fmt: skip
    fine = result.finest
    a_inf, a_d = seed_slopes(fine)
    m = fine.measurement
    results = {
        "finest": front_statuses(fine.summary()),
        "weak_entrainment": front_statuses(result.weak.summary()),
        "cells": [int(r.setup["cells"]) for r in result.runs],
        "front_slope_deg": [r.measurement.front_slope_deg for r in result.runs],
        "interface_slope_deg": [r.measurement.interface_slope_deg for r in result.runs],
        "tip_balance_deg": [tip_balance_deg(r) for r in result.runs],
        "atan_mu_inf_deg": a_inf,
        "atan_mu_d_deg": a_d,
        "front_minus_atan_mu_inf_deg": m.front_slope_deg - a_inf,
        "interface_minus_atan_mu_d_deg": m.interface_slope_deg - a_d,
        "weak_front_minus_atan_mu_inf_deg": result.weak.measurement.front_slope_deg - a_inf,
        "seed_slopes_selected": bool(
            abs(m.front_slope_deg - a_inf) < 1.0 and abs(m.interface_slope_deg - a_d) < 1.0
        ),
    }
    return {"solvers": solvers, "results": results}


if __name__ == "__main__":
    import sys

    from granflow.cli import main

    sys.exit(main(["case", "run", "front_erodible", *sys.argv[1:]]))
