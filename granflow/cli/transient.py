"""``granflow incline-transient`` and ``granflow shear-transient``: u(z, t) with FiPy.

Examples::

    granflow incline-transient --alpha 25 --h 0.01 --csv u_zt.csv --plot u_zt.png
    granflow incline-transient --alpha 18 --from-alpha 25 --h 0.01 --law exponential --json
    granflow incline-transient --alpha 22 --ramp-to 29 --ramp-time 40 --h 0.005 \\
        --law exponential --thickness-curve stop --theta-1 20 --theta-2 32 \\
        --thickness-l 0.002 --kappa 0.85 --dt-max 0.1 --plot loop.png
    granflow shear-transient --gap 0.01 --p-wall 100 --v-wall 0.05 --gravity --json

The CSV of u(z, t) is written snapshot by snapshot and flushed, so an interrupted run
(Ctrl-C) keeps every snapshot computed so far; the result then has status
'interrupted' and the command exits with status 130. Columns: t (s), alpha_deg,
state, z (m), z_over_d, u (m/s), u_over_sqrt_gd.
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
from pathlib import Path
from typing import IO, Any

import numpy as np

from continuum.flows.incline import incline_closed_form, solve_incline
from continuum.flows.transient import (
    SlopeRamp,
    TransientOptions,
    TransientResult,
    solve_incline_transient,
    solve_shear_transient,
)
from continuum.laws.thickness import layer_thresholds_of
from continuum.material import Material
from granflow.cli import UsageError
from granflow.cli.checks import check_count
from granflow.cli.flows import check_thick
from granflow.cli.options import (
    add_law_options,
    add_material_options,
    add_nonlocal_options,
    add_output_options,
    add_shear_cell_options,
    add_thickness_options,
    law_from_args,
    material_from_args,
    nonlocal_from_args,
    thickness_from_args,
    thickness_model_from_args,
)
from granflow.cli.output import DIMENSIONLESS, echo, emit_json
from granflow.progress import TimeProgress

CELLS_MAX = 100_000
"""The most finite volumes of a transient run (``--cells``)."""
_COLUMNS = ("t", "alpha_deg", "state", "z", "z_over_d", "u", "u_over_sqrt_gd")


class _CsvStream:
    """Writes each snapshot of u(z, t) as it is computed, flushing every time."""

    def __init__(self, path: str | None, z: np.ndarray, material: Material) -> None:
        self.fh: IO[str] | None = None
        self.z = z
        self.m = material
        self.vs = math.sqrt(material.g * material.d) if material.g > 0.0 else math.nan
        if path is not None:
            self.fh = Path(path).open("w", newline="")  # noqa: SIM115 - closed in close()
            self.w = csv.writer(self.fh)
            self.w.writerow(_COLUMNS)

    def __call__(self, t: float, alpha_deg: float, state: str, u: np.ndarray) -> None:
        if self.fh is None:
            return
        for zk, uk in zip(self.z, u, strict=True):
            self.w.writerow([repr(t), repr(alpha_deg), state, repr(float(zk)),
                             repr(float(zk) / self.m.d), repr(float(uk)),
                             repr(float(uk) / self.vs)])  # fmt: skip
        self.fh.flush()

    def close(self) -> None:
        if self.fh is not None:
            self.fh.close()


class _Snapshots:
    """The solver's snapshot callback: CSV stream and progress bar over simulated time."""

    def __init__(self, stream: _CsvStream, bar: TimeProgress) -> None:
        self.stream, self.bar = stream, bar

    def __call__(self, t: float, alpha_deg: float, state: str, u: np.ndarray) -> None:
        self.stream(t, alpha_deg, state, u)
        self.bar(t)


def _add_numerics(p: argparse.ArgumentParser, cells: int) -> None:
    g = p.add_argument_group("numerics")
    g.add_argument("--cells", type=int, default=cells, help="finite volumes (default %(default)s)")
    g.add_argument("--t-end", type=float, metavar="T", help="end time in s (default: steady)")
    g.add_argument("--dt-max", type=float, metavar="DT", help="largest time step in s")
    g.add_argument(
        "--snapshot-dt", type=float, default=0.0, metavar="DT",
        help="smallest time between stored snapshots in s (default 0: every step)",
    )  # fmt: skip
    g.add_argument(
        "--i-reg", type=float, default=TransientOptions.i_reg,
        help="regularisation inertial number (default %(default)s)",
    )  # fmt: skip


_INCLINE_EXAMPLES = """\
Examples:
  granflow incline-transient --alpha 25 --h 0.01 --csv u_zt.csv --plot u_zt.png
  granflow incline-transient --alpha 18 --from-alpha 25 --h 0.01 --law exponential --json
  granflow incline-transient --alpha 22 --ramp-to 29 --ramp-time 40 --h 0.005 --law exponential \\
      --thickness-curve stop --theta-1 20 --theta-2 32 --thickness-l 0.002 --kappa 0.85 \\
      --dt-max 0.1 --plot loop.png
"""

_SHEAR_EXAMPLES = """\
Examples:
  granflow shear-transient --gap 0.01 --p-wall 100 --v-wall 0.05 --gravity --json
  granflow shear-transient --gap 0.01 --p-wall 100 --tau 45 --t-end 2 --plot u_zt.png
"""


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "incline-transient",
        help="start-up, arrest and hysteresis of a layer on an incline (FiPy): u(z, t)",
        description=(
            "Solves rho du/dt = d tau/dz + rho g sin(alpha) across the layer from rest (or "
            "from the steady flow at --from-alpha) until a steady state, an arrest or "
            "--t-end. --ramp-to/--ramp-time raise alpha linearly to the given slope and "
            "lower it back (hysteresis loop). Writes u(z, t) as CSV and a space-time plot."
        ),
        epilog=_INCLINE_EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--alpha", type=float, required=True, metavar="DEG", help="slope in degrees")
    p.add_argument("--h", type=float, required=True, metavar="H", help="layer thickness in m")
    p.add_argument("--pressure", choices=("modified", "hydrostatic"), default="modified",
                   help="pressure model (default %(default)s)")  # fmt: skip
    p.add_argument("--from-alpha", type=float, metavar="DEG",
                   help="start from the steady flowing profile at this slope")  # fmt: skip
    p.add_argument("--ramp-to", type=float, metavar="DEG",
                   help="ramp the slope from --alpha up to this slope and back")  # fmt: skip
    p.add_argument("--ramp-time", type=float, metavar="T", help="ramp duration (up + down), s")
    add_material_options(p)
    add_law_options(p)
    add_thickness_options(p, model=True)
    add_nonlocal_options(p)
    _add_numerics(p, 200)
    add_output_options(p)
    p.set_defaults(func=run_incline_transient)

    s = sub.add_parser(
        "shear-transient",
        help="start-up of plane shear between rough walls (FiPy): u(z, t)",
        description=(
            "Solves rho du/dt = d tau/dz across the gap from rest; the top wall moves at V "
            "or is driven at tau under the normal stress P_w."
        ),
        epilog=_SHEAR_EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    add_shear_cell_options(s)
    add_material_options(s)
    add_law_options(s)
    _add_numerics(s, 100)
    add_output_options(s)
    s.set_defaults(func=run_shear_transient)


def _options(args: argparse.Namespace) -> TransientOptions:
    return TransientOptions(i_reg=args.i_reg, dt_max=args.dt_max, snapshot_dt=args.snapshot_dt)


def _summary(result: TransientResult, material: Material) -> dict[str, Any]:
    hist = result.history
    u = result.u_final
    weight = float(np.max(np.abs(hist.driving))) if hist.driving.size else 0.0
    imbalance = float(np.max(hist.momentum_imbalance)) if hist.t.size else 0.0
    return {
        "status": result.status,
        "message": result.message,
        "converged": result.converged,
        "geometry": result.geometry,
        "n_cells": int(result.z.size),
        "n_steps": result.n_steps,
        "n_newton": result.n_newton,
        "n_fipy_solves": result.n_fipy_solves,
        "wall_time": result.wall_time,
        "t_final": float(result.t[-1]),
        "final_state": result.states[-1],
        "u_top_cell": float(u[-1]),
        "u_mean": float(np.mean(u)),
        "u_top_cell_over_sqrt_gd": float(u[-1]) / material.velocity_scale
        if material.g > 0.0
        else None,
        "basal_stress": float(hist.basal_stress[-1]) if hist.t.size else None,
        "steady_residual": float(hist.steady_residual[-1]) if hist.t.size else None,
        "momentum_imbalance_max": imbalance,
        "momentum_imbalance_rel": imbalance / weight if weight > 0.0 else None,
        "events": [{"kind": e.kind, "t": e.t, "alpha_deg": e.alpha_deg} for e in result.events],
        "thresholds": result.thresholds,
        "options": {
            "i_reg": echo(result.options.i_reg),  # --i-reg
            "newton_rtol": result.options.newton_rtol,
            "steady_rtol": result.options.steady_rtol,
        },
    }


# SI units of the summary (the echoed geometry is added by each command)
_UNITS: dict[str, Any] = {
    "wall_time": "s",
    "t_final": "s",
    "u_top_cell": "m/s",
    "u_mean": "m/s",
    "u_top_cell_over_sqrt_gd": DIMENSIONLESS,
    "basal_stress": "Pa",
    "steady_residual": DIMENSIONLESS,
    "momentum_imbalance_max": "Pa",
    "momentum_imbalance_rel": DIMENSIONLESS,
    "events": {"t": "s", "alpha_deg": "deg"},
    "options": dict.fromkeys(("i_reg", "newton_rtol", "steady_rtol"), DIMENSIONLESS),
}


def _report(result: TransientResult, summary: dict[str, Any], args: argparse.Namespace) -> int:
    if args.json:
        units = {**_UNITS, "thresholds": dict.fromkeys(summary["thresholds"], DIMENSIONLESS)}
        units.update(
            (k, u)
            for k, u in (
                ("alpha_deg", "deg"),
                ("h", "m"),
                ("gap", "m"),
                ("p_wall", "Pa"),
                ("v_wall", "m/s"),
                ("tau", "Pa"),
                ("l2_error_vs_closed_form", DIMENSIONLESS),
                ("l2_error_vs_steady", DIMENSIONLESS),
            )
            if k in summary
        )
        emit_json({**summary, "units": units}, args.pretty)
    elif not args.quiet:
        print(f"status: {result.status} ({result.message})")
        print(f"steps: {result.n_steps}, Newton iterations: {result.n_newton} "
              f"({result.n_fipy_solves} linear solves), "
              f"wall time {result.wall_time:.3g} s")  # fmt: skip
        for e in result.events:
            print(f"{e.kind} at t = {e.t:.6g} s, alpha = {e.alpha_deg:.4g} deg")
        if "l2_error_vs_closed_form" in summary:
            print(f"L2 error against the closed form: {summary['l2_error_vs_closed_form']:.3e}")
        if "l2_error_vs_steady" in summary:
            print(f"L2 error against the steady profile: {summary['l2_error_vs_steady']:.3e}")
        if args.csv:
            print(f"u(z, t) written to {args.csv}")
    if result.status == "interrupted":
        return 130
    return 1 if result.status == "failed" else 0


def _steady_branch(alpha, args, law, material, thickness, threshold=None):
    """(alpha_deg, u_mean) of the steady flowing layer over a ramp's range, for the plot."""
    if not isinstance(alpha, SlopeRamp):
        return None
    angles = np.linspace(alpha.alpha_low_deg, alpha.alpha_high_deg, 200)
    means = []
    for a in angles:
        s = solve_incline(a, args.h, law, material, thickness=thickness, n_eff=args.n_eff,
                          pressure=args.pressure, threshold=threshold,
                          thickness_model=args.thickness_model,
                          n_points=2 if threshold is None else 201)  # fmt: skip
        means.append(s.u_mean if s.state == "flowing" and s.u_mean is not None else np.nan)
    return angles, np.asarray(means)


def run_incline_transient(args: argparse.Namespace) -> int:
    material = material_from_args(args)
    law = law_from_args(args)
    threshold = nonlocal_from_args(args, material.d)
    thickness = None if threshold is not None else thickness_from_args(args)
    thickness_model_from_args(args, thickness)
    opts = _options(args)
    if (args.ramp_to is None) != (args.ramp_time is None):
        msg = "--ramp-to and --ramp-time go together"
        raise UsageError(msg)
    alpha: float | SlopeRamp = args.alpha
    t_end = args.t_end
    if args.ramp_to is not None:
        alpha = SlopeRamp(args.alpha, args.ramp_to, args.ramp_time)
        t_end = args.ramp_time if t_end is None else t_end
    check_count(args.cells, "--cells", 2, CELLS_MAX)
    check_thick(args.h, "--h", material.d, "layer")
    z = (np.arange(args.cells) + 0.5) * args.h / args.cells
    u0 = None
    if args.from_alpha is not None:
        start = solve_incline(args.from_alpha, args.h, law, material, thickness=thickness,
                              n_eff=args.n_eff, pressure=args.pressure, z=z,
                              threshold=threshold,
                              thickness_model=args.thickness_model)  # fmt: skip
        if start.state != "flowing" or start.u is None:
            msg = f"--from-alpha {args.from_alpha}: no steady flow there (state {start.state})"
            raise UsageError(msg)
        u0 = start.u
    stream = _CsvStream(args.csv, z, material)
    # open-ended runs (no --t-end: until steady) show the simulated time only
    bar = TimeProgress(t_end, "incline-transient", args.quiet)
    try:
        result = solve_incline_transient(
            material, law, alpha_deg=alpha, h=args.h, n_cells=args.cells, n_eff=args.n_eff,
            pressure=args.pressure, thickness=thickness, t_end=t_end, u_initial=u0,
            options=opts, on_snapshot=_Snapshots(stream, bar), threshold=threshold,
            thickness_model=args.thickness_model,
        )  # fmt: skip
    finally:
        bar.close()
        stream.close()
    summary = _summary(result, material)
    summary.update(echo({"alpha_deg": args.alpha, "h": args.h}))
    summary["pressure"] = args.pressure
    summary["nonlocal"] = args.nonlocal_mode
    summary["thickness_model"] = None if thickness is None else args.thickness_model
    reference = None
    if result.status == "steady" and threshold is not None:  # the steady local profile
        reference = solve_incline(args.alpha, args.h, law, material, n_eff=args.n_eff,
                                  pressure=args.pressure, z=result.z,
                                  threshold=threshold).u  # fmt: skip
        assert reference is not None  # a steady transient flows where the steady solver does
        err = float(np.sqrt(np.sum((result.u_final - reference) ** 2) / np.sum(reference**2)))
        summary["l2_error_vs_steady"] = err
    elif result.status == "steady" and result.thresholds:
        law_h = layer_thresholds_of(law, thickness, args.h, args.thickness_model)[2] or law
        i_flow = float(law_h.inverse(math.tan(math.radians(args.alpha))))
        reference = incline_closed_form(result.z, args.alpha, args.h, i_flow, material,
                                        n_eff=args.n_eff, pressure=args.pressure).u  # fmt: skip
        err = float(np.sqrt(np.sum((result.u_final - reference) ** 2) / np.sum(reference**2)))
        summary["l2_error_vs_closed_form"] = err
    if args.plot:
        from granflow.plotting.transient import save_figure, transient_figure

        branch = _steady_branch(alpha, args, law, material, thickness, threshold)
        fig = transient_figure(result, material, reference=reference,
                               loop=isinstance(alpha, SlopeRamp), steady_branch=branch)  # fmt: skip
        save_figure(fig, args.plot)
    return _report(result, summary, args)


def run_shear_transient(args: argparse.Namespace) -> int:
    material = material_from_args(args)
    law = law_from_args(args)
    opts = _options(args)
    check_count(args.cells, "--cells", 2, CELLS_MAX)
    check_thick(args.gap, "--gap", material.d, "gap")
    z = (np.arange(args.cells) + 0.5) * args.gap / args.cells
    stream = _CsvStream(args.csv, z, material)
    bar = TimeProgress(args.t_end, "shear-transient", args.quiet)
    try:
        result = solve_shear_transient(
            material, law, gap=args.gap, p_wall=args.p_wall, v_wall=args.v_wall,
            tau_wall=args.tau, gravity=args.gravity, n_cells=args.cells, n_eff=args.n_eff,
            t_end=args.t_end, options=opts, on_snapshot=_Snapshots(stream, bar),
        )  # fmt: skip
    finally:
        bar.close()
        stream.close()
    summary = _summary(result, material)
    # the drive: --v-wall or --tau (the other is null)
    drive = {"v_wall": args.v_wall, "tau": args.tau}
    summary.update(echo({"gap": args.gap, "p_wall": args.p_wall, **drive}))
    summary["gravity"] = args.gravity
    if args.plot:
        from granflow.plotting.transient import save_figure, transient_figure

        save_figure(transient_figure(result, material), args.plot)
    return _report(result, summary, args)


if __name__ == "__main__":  # pragma: no cover
    from granflow.cli import main

    sys.exit(main())
