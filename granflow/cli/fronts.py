"""``granflow front``: avalanche fronts on a rigid or an erodible incline (docs/fronts.md).

Examples::

    granflow front --scenario rigid --alpha 16.7 --cells 600 --json
    granflow front --scenario erodible --alpha 16.7 --trigger feed --plot front.png \\
        --animate front.gif --csv front.csv
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
from pathlib import Path
from typing import Any

from continuum.fronts.gas import GAS_TABLE, GasClosures, gas_closures
from continuum.fronts.heap import heap_fill
from continuum.fronts.interface import GrainExchange
from continuum.fronts.model import (
    ILLUSTRATIVE,
    FrontRheology,
    grain_law_rheology,
    law_rheology,
    params_from_grain,
)
from continuum.fronts.scenarios import ScenarioResult, erodible_front, rigid_front
from continuum.fronts.scheme import SchemeOptions
from continuum.laws.rheology import ExponentialLaw
from core_grain.params import GrainParams
from granflow.cli import UsageError
from granflow.cli.options import (
    add_law_options,
    add_thickness_options,
    law_from_args,
    thickness_from_args,
)
from granflow.cli.output import (
    DIMENSIONLESS,
    FRONT_LENGTH,
    FRONT_MEASURE_STATUS,
    FRONT_STATUS,
    FRONT_TIME,
    FRONT_VELOCITY,
    add_json_options,
    echo,
    emit_json,
    front_statuses,
    json_safe,
)
from granflow.progress import TimeProgress

_FRONT_EXAMPLES = """\
Examples:
  granflow front --scenario rigid --alpha 16.7 --cells 600 --json
  granflow front --scenario erodible --alpha 16.7 --trigger feed --plot front.png \\
      --animate front.gif --csv front.csv

JSON status fields:
  status          completed (the run reached t_end; rigid: the travelling wave too) or
                  failed (message says what stopped); status_code is the integer (0 = completed)
  measure_status  complete (every quantity measured), partial (a slope not measured, e.g.
                  no interface on a rigid incline: see measure_message) or no_speed (fewer
                  than 3 snapshots to fit the front speed); measure_status_code 0, 1, 2
"""

# integer codes of ScenarioResult.status and FrontMeasurement.status, named for the JSON
STATUS_NAMES = FRONT_STATUS
MEASURE_STATUS_NAMES = FRONT_MEASURE_STATUS

# units of the summary (docs/fronts.md: lengths in d, times in sqrt(d/g))
_L, _T, _V, _1 = FRONT_LENGTH, FRONT_TIME, FRONT_VELOCITY, DIMENSIONLESS
UNITS: dict[str, str] = {
    "alpha_deg": "deg",
    "h_inf": _L,
    "bed": _L,
    "h_in": _L,
    "length": _L,
    "t_end": _T,
    "dx": _L,
    "erosion_speed": _V,
    "front_position": _L,
    "front_speed": _V,
    "front_speed_stderr": _V,
    "front_slope_tan": _1,
    "front_slope_deg": "deg",
    "front_slope_geometric_deg": "deg",
    "interface_slope_tan": _1,
    "interface_slope_deg": "deg",
    "interface_slope_geometric_deg": "deg",
    "slope_drift_deg": "deg",
    "front_slope_mean_deg": "deg",
    "front_slope_mean_geometric_deg": "deg",
    "front_slope_sd_deg": "deg",
    "interface_slope_mean_deg": "deg",
    "interface_slope_mean_geometric_deg": "deg",
    "interface_slope_sd_deg": "deg",
    "window_drift_deg": "deg",
    "window_snapshots": _1,
    "front_cycles": _1,
    "front_slope_selected_deg": "deg",
    "front_surge_times": _T,
    "front_cycle_means_deg": "deg",
    "front_cycle_mean_deg": "deg",
    "front_cycle_mean_geometric_deg": "deg",
    "front_cycle_min_deg": "deg",
    "front_cycle_max_deg": "deg",
    "front_cycle_period": _T,
    "front_cycle_drift_deg": "deg",
    "front_cycle_sem_deg": "deg",
    "front_cycle_phase_deg": "deg",
    "interface_cycle_mean_deg": "deg",
    "mass_error": _1,
    "min_h": _L,
    "mu_d": _1,
    "mu_inf": _1,
    "mu_s": _1,
    "atan_mu_d_deg": "deg",
    "atan_mu_inf_deg": "deg",
    "mu_d_bed": _1,
    "atan_mu_d_bed_deg": "deg",
    "wave_speed": _V,
    "shape_error": _1,
    "ejection_speed": _V,
    "mu_g": _1,
    "hop_time": "grain time per grain velocity",
    "capture": _1,
    "interface_factor": _1,
    "erosion_thickness": _L,
    "gas_mass": "d^2",
    "ejected_mass": "d^2",
    "landed_mass": "d^2",
    "ejected_flux": "d^2 / sqrt(d/g)",
    "exchange_number": _1,
    "u_in": _V,
    "heap_slope_tan": _1,
    "heap_slope_deg": "deg",
    "heap_slope_geometric_deg": "deg",
    "heap_slope_cells": _1,
    "heap_slope_drift_deg": "deg",
    "heap_height": _L,
}
_ALPHA_DEFAULT = math.degrees(math.atan(0.3))
_ECHOED = ("alpha_deg", "h_inf", "bed", "h_in", "length", "t_end", "erosion_speed")


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "front",
        help="avalanche front on a rigid or erodible incline; measured slopes vs mu_inf, mu_d",
        description=(
            "Depth-averaged front model (docs/fronts.md). Units: lengths in grain diameters d, "
            "times in sqrt(d/g). Rheology: illustrative single-grain values for (e, f), "
            "overridable one by one."
        ),
        epilog=_FRONT_EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--scenario", choices=("rigid", "erodible", "heap"), required=True)
    p.add_argument(
        "--alpha",
        type=float,
        default=None,
        metavar="DEG",
        help=f"incline angle in degrees (default atan 0.3 = {_ALPHA_DEFAULT:.2f}; heap: 0)",
    )
    p.add_argument(
        "--length",
        type=float,
        metavar="L",
        help="domain length in d (default 200 rigid, 400 erodible)",
    )
    p.add_argument("--cells", type=int, metavar="N", help="number of cells (default 2 per d)")
    p.add_argument("--t-end", type=float, metavar="T", help="end time in sqrt(d/g)")
    p.add_argument("--snapshots", type=int, default=41, help="stored snapshots (default 41)")
    keys = ", ".join(f"({e:g}, {f:g})" for e, f in ILLUSTRATIVE)
    g = add_law_options(
        p,
        n_eff=False,
        extra_laws=("transitions",),
        default="transitions",
        title="rheology (default --law transitions: eq. (6) from the single grain's transitions "
        "for --e, --f, overridable one by one; or any law of granflow incline)",
        helps={
            "e": f"transitions, grain: restitution (transitions: default 0; stored (e, f): "
            f"{keys}, others computed by core_grain.transition_points, seconds)",
            "f": "transitions, grain: contact friction (transitions: default 0)",
            "mu_d": "transitions: override mu_d; exponential: mu_d (default 0.38, illustrative)",
            "dmu": "transitions: override dmu; exponential: delta mu (default 0.26)",
            "i_d": "transitions: override I_d; exponential: I_d (default 0.3)",
            "mu_s": "jop: mu_s of the law (default tan 20.9 deg), also the static friction; "
            "other laws: static friction of a layer at rest (default: transitions, grain "
            "tan 30 deg of the touching line grains; exponential the law's mu_d)",
        },
    )
    g.add_argument(
        "--mu-inf",
        type=float,
        help="cap of the basal friction, in (mu(0), mu_max] (default: the grain's mu_inf for "
        "transitions and grain, the law's maximum mu_2 or mu_d + dmu for jop and exponential)",
    )
    g.add_argument(
        "--grain-diameter",
        type=float,
        default=None,
        metavar="M",
        help="grain diameter in m, to evaluate the thickness law (default 5e-4; only with "
        "a thickness law)",
    )
    add_thickness_options(p)
    s = p.add_argument_group("scenario parameters")
    s.add_argument("--h-inf", type=float, default=None, help="rigid: fed thickness in d (2)")
    s.add_argument("--bed", type=float, default=None, help="erodible: static layer in d (5)")
    s.add_argument(
        "--trigger",
        choices=("feed", "release"),
        default=None,
        help="erodible: feed at the top or release a surface patch (feed)",
    )
    s.add_argument(
        "--h-in", type=float, default=None, help="erodible feed: thickness in d (2; heap: 1)"
    )
    s.add_argument("--u-in", type=float, default=None, help="heap feed: speed in sqrt(g d) (1)")
    s.add_argument(
        "--erosion-speed",
        type=float,
        default=None,
        help="erodible, heap: exchange velocity V_e in sqrt(g d) (1)",
    )
    s.add_argument(
        "--exchange",
        choices=("stress", "slope"),
        default=None,
        help="erodible: interface stress ratio, load-weighted (stress) or the "
        "bed slope alone (slope, BCRE) (stress)",
    )
    gx = p.add_argument_group(
        "three-layer model (docs/fronts_three_layer.md; erodible scenario only)"
    )
    gx.add_argument(
        "--ejection",
        choices=("on", "off"),
        default="off",
        help="gas layer of grains ejected above mu_inf (on) or today's two-layer model (off)",
    )
    gx.add_argument(
        "--ejection-speed",
        type=float,
        metavar="V_G",
        help="V_g in sqrt(g d) (default sqrt(cos alpha) / I_inf of the grain)",
    )
    stored = ", ".join(f"({e:g}, {f:g})" for e, f in GAS_TABLE)
    gx.add_argument("--mu-g", type=float, help=f"gas friction (default: stored for {stored})")
    gx.add_argument(
        "--hop-time", type=float, help="flight time per unit launch speed, grain units (0.436)"
    )
    gx.add_argument(
        "--capture", type=float, default=1.0, help="capture probability per hop (1, not derived)"
    )
    gx.add_argument(
        "--i-inf", type=float, help="liquid speed at mu_inf, grain units (default: stored)"
    )
    gx.add_argument(
        "--interface",
        choices=("grain", "today"),
        default="grain",
        help="with --ejection on: grain exchange closures (grain) or today's E (today)",
    )
    gx.add_argument(
        "--exchange-factor",
        type=float,
        default=1.0,
        help="multiplier k_x of the grain deposition and erosion rates (1)",
    )
    gx.add_argument(
        "--erosion-thickness",
        type=float,
        default=1.0,
        help="h_e in d: thinner layers erode less, below h_e/2 not at all (1, not derived)",
    )
    gx.add_argument(
        "--erosion-bound",
        choices=("on", "off"),
        default="on",
        help="cap erosion by the momentum the interface (at most mu_inf) can give (on)",
    )
    gx.add_argument(
        "--deposition",
        choices=("bound", "grain"),
        default="bound",
        help="deposition time below mu_d: the bound tau_0 + I/(mu_d - mu_i) (bound) or the "
        "single grain's own trapping time, stored for (e, f) = (0, 0), (0.5, 0.25) (grain)",
    )
    n = p.add_argument_group("numerics")
    n.add_argument("--cfl", type=float, default=0.4, help="Courant number (0.4)")
    n.add_argument("--order", type=int, choices=(1, 2), default=2, help="spatial order (2)")
    o = p.add_argument_group("output")
    add_json_options(o)
    o.add_argument("--csv", metavar="FILE", help="write t, x, h, u, b of every snapshot")
    o.add_argument("--plot", metavar="FILE", help="space-time, profiles, slopes (png/svg/pdf)")
    o.add_argument("--animate", metavar="FILE.gif", help="GIF animation of the profiles")
    o.add_argument("--quiet", action="store_true", help="no text output and no progress bar")
    p.set_defaults(func=run)


def rheology_from_args(args: argparse.Namespace) -> FrontRheology:
    """The front's rheology from ``--law`` and its parameters (docs/fronts.md, section 11).

    ``transitions`` (default): eq. (6) of the single grain's transitions for (--e, --f)
    (0, 0 if not given), each parameter overridable, mu_inf and mu_s the grain's.
    ``jop``, ``exponential``, ``grain``: the law of ``granflow incline`` (same options and
    defaults). The cap mu_inf is the law's maximum (mu_2, mu_d + dmu) for jop and
    exponential and the grain's liquid end for grain, unless --mu-inf. mu_s is the
    law's own mu_s for jop (one threshold, no hysteresis), --mu-s or the law's mu_d for
    exponential, --mu-s or tan 30 deg for grain. Raises UsageError (or ValueError naming
    the parameter and its range) for impossible combinations.
    """
    if args.law == "transitions":
        stray = [flag for flag, v in (("--mu-2", args.mu_2), ("--i0", args.i0)) if v is not None]
        if stray:
            msg = f"{', '.join(stray)} belong(s) to --law jop, not --law transitions"
            raise UsageError(msg)
        args.e = 0.0 if args.e is None else args.e
        args.f = 0.0 if args.f is None else args.f
        # tabulated (e, f) are instant; others run core_grain.transition_points (seconds)
        base = params_from_grain(GrainParams(e=args.e, f=args.f))
        law = base.law
        assert isinstance(law, ExponentialLaw)
        mu_d = law.mu_d if args.mu_d is None else args.mu_d
        dmu = law.dmu if args.dmu is None else args.dmu
        i_d = law.i_d if args.i_d is None else args.i_d
        mu_inf = base.mu_inf if args.mu_inf is None else args.mu_inf
        mu_s = base.mu_s if args.mu_s is None else args.mu_s
        return FrontRheology(
            ExponentialLaw(mu_d, dmu, i_d),
            mu_inf,
            thickness_from_args(args),
            mu_s=mu_s,
            grain_diameter_m=args.grain_diameter,
        )
    # --mu-s is the law's for jop, the static friction of the layer for the others
    static = None if args.law == "jop" else args.mu_s
    own = argparse.Namespace(**{**vars(args), "mu_s": None}) if static is not None else args
    law = law_from_args(own)  # checks the law's options too
    common = {"thickness": thickness_from_args(args), "grain_diameter_m": args.grain_diameter}
    if args.law == "grain":
        return grain_law_rheology(args.e, args.f, mu_inf=args.mu_inf, mu_s=static, **common)
    return law_rheology(law, mu_inf=args.mu_inf, mu_s=static, **common)


_THREE_LAYER_DEFAULTS = {
    "ejection_speed": None,
    "mu_g": None,
    "hop_time": None,
    "capture": 1.0,
    "i_inf": None,
    "interface": "grain",
    "exchange_factor": 1.0,
    "erosion_thickness": 1.0,
    "erosion_bound": "on",
    "deposition": "bound",
}


def ejection_from_args(args: argparse.Namespace) -> tuple[GasClosures | None, GrainExchange | None]:
    """The gas and interface closures of ``--ejection on`` (None, None when off)."""
    if args.ejection == "off":
        # the three-layer options mean nothing to the two-layer model: refuse, don't ignore
        stray = [
            f"--{k.replace('_', '-')}"
            for k, default in _THREE_LAYER_DEFAULTS.items()
            if getattr(args, k) != default
        ]
        if stray:
            msg = f"{', '.join(stray)} need(s) --ejection on (the two-layer model has no gas)"
            raise UsageError(msg)
        return None, None
    e, f = args.e, args.f
    if e is None or f is None:  # a law not from a grain: the gas constants must be given
        if args.mu_g is None or args.i_inf is None:
            msg = (
                f"--ejection on with --law {args.law} needs --mu-g and --i-inf (stored only "
                f"for the grains (e, f) of --law transitions or grain: {sorted(GAS_TABLE)})"
            )
            raise UsageError(msg)
        e, f = math.nan, math.nan
    gas = gas_closures(
        e,
        f,
        args.alpha,
        ejection_speed=args.ejection_speed,
        mu_g=args.mu_g,
        hop_time=args.hop_time,
        capture=args.capture,
        i_inf=args.i_inf,
    )
    if args.interface == "today":
        if args.deposition != "bound":
            msg = "--deposition grain needs --interface grain (today's E has no deposition time)"
            raise UsageError(msg)
        return gas, None
    return gas, GrainExchange(
        erosion_thickness=args.erosion_thickness,
        factor=args.exchange_factor,
        momentum_bound=args.erosion_bound == "on",
        trap_time=trap_time_from_args(args, e, f),
    )


def trap_time_from_args(args: argparse.Namespace, e: float, f: float) -> Any:
    """``--deposition grain``: the single grain's stored trapping table, else None."""
    if args.deposition != "grain":
        return None
    from continuum.fronts.trapping import stored_trap_time

    try:
        return stored_trap_time(e, f)
    except ValueError:
        msg = f"--deposition grain has stored tables for (e, f) = (0, 0), (0.5, 0.25), not {e, f}"
        raise UsageError(msg) from None


def write_csv(result: ScenarioResult, path: str | Path) -> Path:
    """Columns t, x, h, u, b (units d, sqrt(g d), sqrt(d/g)) for every snapshot."""
    p = Path(path)
    r = result.run
    with p.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["t", "x", "h", "u", "b"])
        for k, t in enumerate(r.times):
            for i in range(r.x.size):
                w.writerow(
                    [
                        f"{t:.6g}",
                        f"{r.x[i]:.6g}",
                        f"{r.h[k, i]:.8g}",
                        f"{r.u[k, i]:.8g}",
                        f"{r.b[k, i]:.8g}",
                    ]
                )
    return p


def _pair(summary: dict[str, object], key: str) -> str:
    """The front value of a (front, interface) pair, formatted, or '-'."""
    v = summary.get(key)
    first = v[0] if isinstance(v, list | tuple) and v else None
    return f"{first:.3g} deg" if isinstance(first, float) else "-"


def _text(summary: dict[str, object]) -> str:
    def fmt(key: str, unit: str = "") -> str:
        v = summary.get(key)
        return f"{v:.4g}{unit}" if isinstance(v, float) else str(v)

    lines = [
        f"scenario {summary['scenario']}: {summary['message']} ({summary['steps']} steps)",
        f"  front speed {fmt('front_speed')} sqrt(gd)"
        + (f", travelling wave {fmt('wave_speed')}" if "wave_speed" in summary else ""),
        f"  free-surface slope at the front {fmt('front_slope_deg', ' deg')}"
        f" (atan mu_inf = {fmt('atan_mu_inf_deg', ' deg')})",
        f"  interface slope {fmt('interface_slope_deg', ' deg')}"
        f" (atan mu_d = {fmt('atan_mu_d_deg', ' deg')})",
        f"  mass error {fmt('mass_error')}, min h {fmt('min_h')}",
    ]
    if summary.get("front_slope_mean_deg") is not None:
        lines.append(
            f"  window mean of the front slope {fmt('front_slope_mean_deg', ' deg')}"
            f" (sd {fmt('front_slope_sd_deg', ' deg')}, drift {_pair(summary, 'window_drift_deg')})"
        )
    if summary.get("front_cycle_mean_deg") is not None:
        lines.append(
            f"  surge cycles: {summary['front_cycles']}, period {fmt('front_cycle_period')}"
            f" sqrt(d/g), mean front slope {fmt('front_cycle_mean_deg', ' deg')}"
            f" (min {fmt('front_cycle_min_deg', ' deg')}, max {fmt('front_cycle_max_deg', ' deg')})"
        )
    if "heap_slope_deg" in summary:
        lines.append(
            f"  heap static slope {fmt('heap_slope_deg', ' deg')}"
            f" (drift {fmt('heap_slope_drift_deg', ' deg')}, height {fmt('heap_height', ' d')})"
        )
    if "shape_error" in summary:
        lines.append(f"  front shape vs travelling wave: max error {fmt('shape_error')} h_inf")
    lines.append(f"  measurement {summary['measure_status']}: {summary['measure_message']}")
    return "\n".join(lines)


CELLS_MAX = 100_000
"""The most cells of a front run (``--cells``)."""
SNAPSHOTS_MAX = 10_000
"""The most stored snapshots of a front run (``--snapshots``)."""
SPEED_TOLERANCE = 0.25
"""A rigid run's front speed within this fraction of the travelling wave's is measured;
further off, the domain or the run was too short for the front to reach the wave."""

# the scenario options, the scenarios that use them and their defaults there
_SCENARIO_OPTIONS: dict[str, tuple[tuple[str, ...], dict[str, Any]]] = {
    "h_inf": (("rigid",), {"rigid": 2.0}),
    "bed": (("erodible",), {"erodible": 5.0}),
    "trigger": (("erodible",), {"erodible": "feed"}),
    "h_in": (("erodible", "heap"), {"erodible": 2.0, "heap": 1.0}),
    "u_in": (("heap",), {"heap": 1.0}),
    "erosion_speed": (("erodible", "heap"), {"erodible": 1.0, "heap": 1.0}),
    "exchange": (("erodible",), {"erodible": "stress"}),
}


def scenario_options(args: argparse.Namespace) -> None:
    """Refuse the scenario options that ``--scenario`` ignores; fill in the others' defaults.

    Also checks the counts (--cells, --snapshots) and --grain-diameter, which only a
    thickness law uses.
    """
    from granflow.cli.checks import check_count, flag

    stray = [
        flag(k)
        for k, (used, _) in _SCENARIO_OPTIONS.items()
        if getattr(args, k) is not None and args.scenario not in used
    ]
    if args.scenario == "erodible" and args.trigger == "release" and args.h_in is not None:
        stray.append("--h-in")
    if stray:
        msg = f"{', '.join(stray)} do(es) not apply to --scenario {args.scenario}"
        if args.scenario == "erodible" and args.trigger == "release":
            msg += " with --trigger release"
        raise UsageError(msg + " (it would be ignored)")
    for k, (_, defaults) in _SCENARIO_OPTIONS.items():
        if getattr(args, k) is None:
            setattr(args, k, defaults.get(args.scenario))
    thickness_given = args.thickness_data is not None or args.theta_1 is not None
    if args.grain_diameter is not None and not thickness_given:
        msg = "--grain-diameter evaluates the thickness law only: give one, or drop it"
        raise UsageError(msg)
    if args.grain_diameter is None:
        args.grain_diameter = 5e-4
    if args.cells is not None:
        check_count(args.cells, "--cells", 4, CELLS_MAX)
    check_count(args.snapshots, "--snapshots", 2, SNAPSHOTS_MAX)


def run(args: argparse.Namespace) -> int:
    if args.alpha is None:
        args.alpha = 0.0 if args.scenario == "heap" else _ALPHA_DEFAULT
    if args.scenario == "rigid" and args.ejection == "on":
        msg = "--ejection on is implemented for --scenario erodible only"
        raise UsageError(msg)
    scenario_options(args)
    rheology = rheology_from_args(args)
    opts = SchemeOptions(cfl=args.cfl, order=args.order)
    with TimeProgress(None, f"front {args.scenario}", args.quiet, unit="sqrt(d/g)") as bar:
        # the scheme reports progress(t, t_end) at every stored snapshot
        common = {"options": opts, "n_snapshots": args.snapshots, "progress": bar}
        if args.scenario == "rigid":
            ejection_from_args(args)  # refuses three-layer options without ejection
            length = 200.0 if args.length is None else args.length
            cells = int(2 * length) if args.cells is None else args.cells
            try:
                result = rigid_front(
                    rheology,
                    alpha_deg=args.alpha,
                    h_inf=args.h_inf,
                    length=length,
                    cells=cells,
                    t_end=args.t_end,
                    **common,
                )
            except ValueError as exc:
                if "there is no front" not in str(exc):
                    raise
                return _no_front(args, length, cells, str(exc))
        elif args.scenario == "heap":
            length = 150.0 if args.length is None else args.length
            cells = int(2 * length) if args.cells is None else args.cells
            t_end = 400.0 if args.t_end is None else args.t_end
            gas, interface = ejection_from_args(args)
            result = heap_fill(
                rheology,
                alpha_deg=args.alpha,
                h_in=args.h_in,
                u_in=args.u_in,
                erosion_speed=args.erosion_speed,
                length=length,
                cells=cells,
                t_end=t_end,
                ejection=gas,
                interface=interface,
                **common,
            )
        else:
            length = 400.0 if args.length is None else args.length
            cells = int(2 * length) if args.cells is None else args.cells
            t_end = 300.0 if args.t_end is None else args.t_end
            gas, interface = ejection_from_args(args)
            result = erodible_front(
                rheology,
                alpha_deg=args.alpha,
                bed=args.bed,
                trigger=args.trigger,
                h_in=args.h_in,
                erosion_speed=args.erosion_speed,
                length=length,
                cells=cells,
                t_end=t_end,
                ejection=gas,
                interface=interface,
                exchange=args.exchange,
                **common,
            )
    return _report(args, result)


def _no_front(args: argparse.Namespace, length: float, cells: int, why: str) -> int:
    """The run computed but no front formed in the domain: status failed, exit 1."""
    message = (
        f"{why}: the domain (--length {length:g} d, --cells {cells}) is too short or too "
        "coarse for a front to form; lengthen --length or refine --cells"
    )
    if args.json:
        out = {
            "status": "failed",
            "status_code": 1,
            "message": message,
            "scenario": "rigid",
            "length": echo(length),
            "cells": cells,
            "units": {"length": FRONT_LENGTH},
        }
        emit_json(out, args.pretty)
    print(f"granflow: computation failed: {message}", file=sys.stderr)
    return 1


def speed_check(summary: dict[str, Any]) -> dict[str, Any] | None:
    """Rigid runs: is the front speed the travelling wave's (within SPEED_TOLERANCE)?

    Returns the ``domain`` block (status "ok" or "too_short", message, the ratio), or
    None when there is no wave or no front speed to compare.
    """
    c, v = summary.get("wave_speed"), summary.get("front_speed")
    if not (isinstance(c, float) and isinstance(v, float) and c > 0):
        return None
    ratio = v / c
    if abs(ratio - 1.0) <= SPEED_TOLERANCE:
        status = "ok"
        message = (
            f"front speed {v:.4g} within {SPEED_TOLERANCE:.0%} of the travelling wave's {c:.4g}"
        )
    else:
        status = "too_short"
        message = (
            f"front speed {v:.4g} is {ratio:.0%} of the travelling wave's {c:.4g}: the domain "
            f"(length {summary.get('length', 0):.4g} d) or the run (t_end "
            f"{summary.get('t_end', 0):.4g}) is too short for the front to reach the wave; "
            "lengthen --length or --t-end"
        )
    return {"status": status, "message": message, "front_to_wave_speed": ratio}


def named_status(summary: dict[str, Any]) -> dict[str, Any]:
    """``status`` and ``measure_status`` as words, the integers kept as ``*_code``."""
    return front_statuses(summary)


def front_json(result: ScenarioResult) -> dict[str, Any]:
    """``front --json``: the run's summary in the dialect (statuses as words, units)."""
    out = named_status(json_safe(result.summary()))
    for k in _ECHOED:
        if k in out:
            out[k] = echo(out[k])
    out["units"] = {k: u for k, u in UNITS.items() if k in out}
    return out


def law_json(summary: dict[str, Any], args: argparse.Namespace, result: ScenarioResult) -> None:
    """Add ``law`` (name and parameters, as ``granflow incline`` prints it) for an explicit
    --law jop|exponential|grain; the default (transitions) JSON stays as it was."""
    if getattr(args, "law", "transitions") == "transitions":
        return
    law = result.model.rheology.law
    block = {"name": type(law).__name__, **vars(law)}
    summary["law"] = block if args.law == "grain" else echo(block)  # grain: fitted, every digit
    summary["units"]["law"] = {k: DIMENSIONLESS for k in block if k != "name"}


def _report(args: argparse.Namespace, result: ScenarioResult) -> int:
    summary = front_json(result)
    law_json(summary, args, result)
    if args.csv:
        summary["csv"] = str(write_csv(result, args.csv))
    if args.plot or args.animate:
        from granflow.plotting.fronts import animate_front, save_front_figure

        if args.plot:
            summary["plot"] = str(save_front_figure(result, args.plot))
        if args.animate:
            summary["animation"] = str(animate_front(result.run, args.animate))
    domain = speed_check(summary) if args.scenario == "rigid" else None
    if domain is not None:
        summary["domain"] = domain
        summary["units"]["domain"] = {"front_to_wave_speed": DIMENSIONLESS}
    if args.json:
        emit_json(summary, args.pretty)
    elif not args.quiet:
        print(_text(summary))
    if domain is not None and domain["status"] != "ok" and result.status == 0:
        print(f"granflow: result flagged: {domain['message']}", file=sys.stderr)
        return 1
    return 0 if result.status == 0 else 1
