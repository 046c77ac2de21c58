"""Avalanche front on a rigid incline: the depth-averaged flow reaches a travelling wave.

A uniform flow of thickness h_inf is fed at the top of a rough incline and runs onto the
dry plane. With the basal friction of this project's rheology (capped at mu_inf where
grains are ejected, docs/fronts.md) the front settles into a wave of constant speed c and
shape, computed independently by ODE integration (continuum.fronts.wave). The
case runs continuum.fronts.scenarios.rigid_front on several grids and compares the front
speed, the shape and the front slope with the wave. About 13 s at full resolution, 4 s
with --fast (measured: BENCHMARKS.md, "Teaching cases").

Run: granflow case run front_rigid [--fast] [--set alpha_deg=18]
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from continuum.fronts.model import FrontRheology, params_from_grain
from continuum.fronts.scenarios import ScenarioResult, rigid_front
from core_grain.params import GrainParams
from granflow.case_runner import Parameter
from granflow.cli.output import front_statuses

# Parameters (values and [fast] overrides in case.toml)
PARAMETERS = {
    "e": Parameter("float", "1", "normal restitution of the grains", 0.0, 1.0, hi_open=True),
    "f": Parameter("float", "1", "contact friction of the grains", 0.0, 10.0),
    "alpha_deg": Parameter("float", "deg", "incline slope", 0.0, 90.0, True, True),
    "h_inf": Parameter("float", "d", "thickness of the fed uniform flow", 0.0, 1e3, True),
    "length": Parameter("float", "d", "length of the incline", 10.0, 1e5),
    "cells": Parameter("float_list", "1", "grids, coarse to fine", 20.0, 1e5),
    "n_snapshots": Parameter("int", "1", "stored snapshots of each run", 5, 1000),
}


def rheology(params: dict[str, Any]) -> FrontRheology:
    """The front rheology of the grain (e, f) (seed's j = 1/20, touching line grains)."""
    return params_from_grain(GrainParams(e=params["e"], f=params["f"]))


def validate(params: dict[str, Any]) -> None:
    """Integer grid sizes; a slope with a steady flow below the ejection cap."""
    for n in params["cells"]:
        if n != int(n):
            msg = f"cells={params['cells']}: every grid size must be an integer"
            raise ValueError(msg)
    rh = rheology(params)
    t = math.tan(math.radians(params["alpha_deg"]))
    mu_d = float(rh.mu_d(np.array([params["h_inf"]]))[0])
    if not mu_d < t < rh.mu_inf:
        lo, hi = math.degrees(math.atan(mu_d)), math.degrees(math.atan(rh.mu_inf))
        msg = (
            f"alpha_deg={params['alpha_deg']} is out of range: a travelling wave needs "
            f"atan(mu_d)={lo:.4g} < alpha_deg < atan(mu_inf)={hi:.4g} for e={params['e']}, "
            f"f={params['f']}"
        )
        raise ValueError(msg)


@dataclass(frozen=True, eq=False)
class RigidFronts:
    """One scenario run per grid, coarse to fine."""

    params: dict[str, Any]
    runs: list[ScenarioResult]

    @property
    def finest(self) -> ScenarioResult:
        return self.runs[-1]


def run(
    params: dict[str, Any],
    fast: bool = False,
    progress: Callable[[int, int, str], None] | None = None,
) -> RigidFronts:
    """rigid_front on every grid (t_end: the front crosses 0.8 of the incline)."""
    rh = rheology(params)
    grids = sorted(int(n) for n in params["cells"])
    runs = []
    for k, n in enumerate(grids):
        runs.append(
            rigid_front(rh, alpha_deg=params["alpha_deg"], h_inf=params["h_inf"],
                        length=params["length"], cells=n, n_snapshots=params["n_snapshots"])
        )  # fmt: skip
        if progress is not None:
            progress(k + 1, len(grids), f"rigid front on {n} cells")
    return RigidFronts(dict(params), runs)


def speed_error(res: ScenarioResult) -> float:
    """Measured front speed over the travelling-wave speed, minus 1."""
    assert res.wave is not None
    return res.measurement.front_speed / res.wave.c - 1.0


def check(result: RigidFronts) -> None:
    """Physics checks; raises AssertionError naming the first one that fails."""
    for res in result.runs:
        n = int(res.setup["cells"])
        assert res.status == 0, f"{n} cells: {res.message}"
        assert res.run.mass_error < 1e-12, f"{n} cells: mass error {res.run.mass_error:.3g}"
        assert res.run.min_h >= 0.0, f"{n} cells: negative thickness {res.run.min_h}"
        assert res.wave is not None
        assert res.wave.status == 0, f"travelling wave: {res.wave.message}"
    fine = result.finest
    rh = fine.model.rheology
    n = int(fine.setup["cells"])
    # the front moves at the travelling-wave speed and has its shape
    err = speed_error(fine)
    assert abs(err) < 0.02, f"{n} cells: front speed off the wave speed by {100 * err:.2f} %"
    assert fine.shape_error < 0.03, f"{n} cells: shape error {fine.shape_error:.3g} of h_inf"
    # the free surface at the tip is at the ejection threshold atan(mu_inf)
    slope = fine.measurement.front_slope_deg
    target = math.degrees(math.atan(rh.mu_inf))
    if math.isfinite(slope):
        assert abs(slope - target) < 1.0, f"front slope {slope:.3f} deg vs atan mu_inf {target:.3f}"
    # refining the grid brings the front closer to the wave
    for coarse, finer in zip(result.runs, result.runs[1:], strict=False):
        nc, nf = int(coarse.setup["cells"]), int(finer.setup["cells"])
        assert abs(speed_error(finer)) < abs(speed_error(coarse)), (
            f"speed error does not fall from {nc} to {nf} cells"
        )
        assert finer.shape_error < coarse.shape_error, (
            f"shape error does not fall from {nc} to {nf} cells"
        )


def observed_orders(result: RigidFronts, key: Callable[[ScenarioResult], float]) -> list[float]:
    """log(e_coarse / e_fine) / log(dx_coarse / dx_fine) between successive grids."""
    out = []
    for a, b in zip(result.runs, result.runs[1:], strict=False):
        ea, eb = abs(key(a)), abs(key(b))
        ratio = a.run.dx / b.run.dx
        out.append(math.log(ea / eb) / math.log(ratio) if ea > 0 and eb > 0 else math.nan)
    return out


def write(result: RigidFronts, outdir: str | Path, fmt: str = "png") -> list[Path]:
    """front.csv (finest grid), convergence.csv; figures front_rigid, convergence (png/svg/pdf)."""
    import csv

    import matplotlib.pyplot as plt

    from granflow.cli.fronts import write_csv
    from granflow.plotting.fronts import front_figure, save_figure

    out = Path(outdir)
    files = [write_csv(result.finest, out / "front.csv")]
    path = out / "convergence.csv"
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["cells", "dx", "front_speed", "wave_speed", "speed_error", "shape_error",
                    "front_slope_deg", "atan_mu_inf_deg", "mass_error"])  # fmt: skip
        for res in result.runs:
            m, wave = res.measurement, res.wave
            assert wave is not None
            w.writerow([int(res.setup["cells"]), f"{res.run.dx:.6g}", f"{m.front_speed:.8g}",
                        f"{wave.c:.8g}", f"{speed_error(res):.6g}", f"{res.shape_error:.6g}",
                        f"{m.front_slope_deg:.6g}",
                        f"{math.degrees(math.atan(res.model.rheology.mu_inf)):.6g}",
                        f"{res.run.mass_error:.3g}"])  # fmt: skip
    files.append(path)
    fig = front_figure(result.finest)
    fine = result.finest
    fig.suptitle(
        rf"rigid incline $\alpha$ = {fine.model.alpha_deg:.2f}$^\circ$, "
        rf"$h_\infty$ = {result.params['h_inf']:g} $d$, {int(fine.setup['cells'])} cells "
        rf"($e$ = {result.params['e']:g}, $f$ = {result.params['f']:g})",
        fontsize=11,
    )
    files.append(save_figure(fig, out / f"front_rigid.{fmt}"))
    fig, ax = plt.subplots(figsize=(5.5, 4.2), layout="constrained")
    dx = np.array([r.run.dx for r in result.runs])
    ax.loglog(dx, [abs(speed_error(r)) for r in result.runs], "o-", label=r"$|c_{num}/c - 1|$")
    ax.loglog(dx, [r.shape_error for r in result.runs], "s-", label=r"shape error / $h_\infty$")
    ax.loglog(dx, result.runs[-1].shape_error * dx / dx[-1], "k:", lw=1,
              label="first order")  # fmt: skip
    ax.set_xlabel(r"cell size $\Delta x$ ($d$)")
    ax.set_ylabel("difference from the travelling wave")
    ax.set_title("grid convergence to the travelling wave", fontsize=10)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=9)
    files.append(save_figure(fig, out / f"convergence.{fmt}"))
    plt.close("all")
    return files


def report(result: RigidFronts) -> dict[str, Any]:
    """Status of every run and of the wave ODE, and the figures of merit."""
    solvers = []
    for res in result.runs:
        # the integer statuses as words, the codes kept (docs/cli.md)
        solvers.append(front_statuses(
            {"name": f"rigid_front {int(res.setup['cells'])} cells", "status": res.status,
             "message": res.message, "steps": res.run.steps, "retries": res.run.retries,
             "mass_error": res.run.mass_error, "measure_status": res.measurement.status,
             "measure_message": res.measurement.message}
        ))  # fmt: skip
    wave = result.finest.wave
    assert wave is not None
    ode = {"name": "travelling_wave ODE", "status": wave.status, "message": wave.message}
    solvers.append(front_statuses(ode))
    fine = front_statuses(result.finest.summary())
    results = {
        "finest": fine,
        "cells": [int(r.setup["cells"]) for r in result.runs],
        "speed_error": [speed_error(r) for r in result.runs],
        "shape_error": [r.shape_error for r in result.runs],
        "front_slope_deg": [r.measurement.front_slope_deg for r in result.runs],
        "observed_order_speed": observed_orders(result, speed_error),
        "observed_order_shape": observed_orders(result, lambda r: r.shape_error),
    }
    return {"solvers": solvers, "results": results}


if __name__ == "__main__":
    import sys

    from granflow.cli import main

    sys.exit(main(["case", "run", "front_rigid", *sys.argv[1:]]))
