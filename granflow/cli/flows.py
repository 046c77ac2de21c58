"""``granflow incline``, ``granflow hstop``, ``granflow shear``: the steady continuum flows.

Examples::

    granflow incline --alpha 25 --h 0.01 --d 5e-4 --json
    granflow incline --alpha 25 --h 0.005 --law exponential --mu-d 0.38 --dmu 0.26 --i-d 0.3 \\
        --thickness-curve stop --theta-1 20.9 --theta-2 32.76 --thickness-l 1e-3 --kappa 0.9
    granflow hstop --theta-1 20.9 --theta-2 32.76 --thickness-l 1e-3 --kappa 0.9 --plot hstop.png
    granflow shear --gap 0.02 --v-wall 0.05 --p-wall 100 --gravity --json

SI in, SI out; CSV files carry dimensionless columns too (z/d, u/sqrt(g d)).
"""

from __future__ import annotations

import argparse
import copy
import csv
import math
from pathlib import Path
from typing import Any

import numpy as np

from continuum.flows.incline import ThresholdCurves, flow_rule, solve_incline, threshold_curves
from continuum.flows.shear import band_thickness_curve, solve_shear
from continuum.laws.thickness import AnyThickness, bind_thickness
from granflow.cli import UsageError
from granflow.cli.checks import check_count
from granflow.cli.options import (
    add_law_options,
    add_material_options,
    add_nonlocal_options,
    add_output_options,
    add_shear_cell_options,
    add_thickness_options,
    fluidity_from_args,
    law_from_args,
    material_from_args,
    nonlocal_from_args,
    thickness_from_args,
    thickness_model_from_args,
)
from granflow.cli.output import DIMENSIONLESS, echo, emit_json

MATERIAL_UNITS: dict[str, str] = {"d": "m", "rho_p": "kg/m^3", "phi": "1", "g": "m/s^2"}
"""SI units of the ``material`` block (continuum.material.Material)."""


def echo_setup(out: dict[str, Any], args: argparse.Namespace, keys: tuple[str, ...]) -> None:
    """Round the echoed inputs of a steady flow's JSON in place: ``keys``, material, law.

    The law is echoed only when it was given (``--law jop|exponential`` and their
    defaults); ``--law grain`` computes it, so its parameters keep every digit.
    """
    for k in keys:
        out[k] = echo(out[k])
    out["material"] = echo(out["material"])
    if out.get("law") is not None and args.law != "grain":
        out["law"] = echo(out["law"])


def _law_units(law: dict[str, Any] | None) -> dict[str, str]:
    return {k: DIMENSIONLESS for k in (law or {}) if k != "name"}


def incline_json(r, args: argparse.Namespace) -> dict[str, Any]:  # type: ignore[no-untyped-def]
    """``incline --json``: the steady layer (SI), the inertial number spelled ``i``."""
    out = {("i" if k == "I" else k): v for k, v in r.to_dict().items()}
    thr = r.threshold
    out["nonlocal"] = "none" if thr is None else thr.boundaries
    out["decay_length"] = getattr(thr, "decay_length", None)
    out["z_interfaces"] = list(r.z_interfaces)
    fl = r.fluidity
    if fl is not None:  # --nonlocal fluidity (continuum.laws.fluidity)
        out["nonlocal"] = "fluidity"
        h_stop = float(fl.h_stop(r.alpha_deg, r.law.mu_min, r.material.d))
        out["fluidity"] = {
            **fl.as_dict(),
            "mu_s": r.law.mu_min,
            "h_stop": h_stop if math.isfinite(h_stop) else None,
            "h_stop_over_d": h_stop / r.material.d if math.isfinite(h_stop) else None,
            "h_over_h_stop": r.h / h_stop if 0.0 < h_stop < math.inf else None,
            "g_surface": None if r.fluidity_g is None else float(r.fluidity_g[-1]),
        }
    echo_setup(out, args, ("alpha_deg", "h", "n_eff"))
    units = {("i" if k == "I" else k): u for k, u in out["units"].items()}
    units.update(
        {
            "h_over_d": DIMENSIONLESS,
            "n_eff": DIMENSIONLESS,
            "material": MATERIAL_UNITS,
            "law": _law_units(out["law"]),
            "mu_s_h": DIMENSIONLESS,
            "mu_d_h": DIMENSIONLESS,
            "tan_alpha": DIMENSIONLESS,
            "u_surface_over_sqrt_gd": DIMENSIONLESS,
            "u_mean_over_sqrt_gd": DIMENSIONLESS,
            "decay_length": "m",
            "z_interfaces": "m",
        }
    )
    if fl is not None:
        units["fluidity"] = {
            "amplitude": DIMENSIONLESS,
            "mu_s": DIMENSIONLESS,
            "h_stop": "m",
            "h_stop_over_d": DIMENSIONLESS,
            "h_over_h_stop": DIMENSIONLESS,
            "g_surface": "1/s",
        }
    out["units"] = units
    return out


def shear_json(r, args: argparse.Namespace) -> dict[str, Any]:  # type: ignore[no-untyped-def]
    """``shear --json``: the steady shear cell (SI), the inertial number spelled ``i``."""
    out = {("i_wall" if k == "I_wall" else k): v for k, v in r.to_dict().items()}
    out["nonlocal"] = "none" if r.threshold is None else r.threshold.boundaries
    given = ("v_wall",) if args.v_wall is not None else ("tau",)  # the other one is computed
    echo_setup(out, args, ("gap", "p_wall", "n_eff", *given))
    out["units"] = {
        "gap": "m",
        "gap_over_d": DIMENSIONLESS,
        "p_wall": "Pa",
        "p_wall_over_rho_g_d": DIMENSIONLESS,
        "v_wall": "m/s",
        "tau": "Pa",
        "mu_wall": DIMENSIONLESS,
        "n_eff": DIMENSIONLESS,
        "material": MATERIAL_UNITS,
        "law": _law_units(out["law"]),
        "z_yield": "m",
        "band_yield": "m",
        "band_90": "m",
        "band_yield_over_d": DIMENSIONLESS,
        "band_90_over_d": DIMENSIONLESS,
        "i_wall": DIMENSIONLESS,
        "tolerance": DIMENSIONLESS,
        "velocity_residual": DIMENSIONLESS,
    }
    return out


def _write_columns(path: str | Path, cols: dict[str, np.ndarray]) -> None:
    names = list(cols)
    rows = np.column_stack([np.asarray(cols[n], dtype=float) for n in names])
    with Path(path).open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(names)
        for row in rows:
            w.writerow([repr(float(x)) for x in row])


def _floats(text: str) -> list[float]:
    try:
        return [float(x) for x in text.split(",") if x.strip()]
    except ValueError:
        msg = f"expected comma-separated numbers, got {text!r}"
        raise argparse.ArgumentTypeError(msg) from None


_INCLINE_EXAMPLES = """\
Examples:
  granflow incline --alpha 25 --h 0.01 --d 5e-4 --json
  granflow incline --alpha 25 --h 0.005 --law exponential --mu-d 0.38 --dmu 0.26 --i-d 0.3 \\
      --csv u.csv --plot u.png
"""

_HSTOP_EXAMPLES = """\
Examples:
  granflow hstop --theta-1 20.9 --theta-2 32.76 --thickness-l 1e-3 --kappa 0.9 --plot hstop.png
  granflow hstop --thickness-data theta_stop.csv --json
"""

_SHEAR_EXAMPLES = """\
Examples:
  granflow shear --gap 0.02 --v-wall 0.05 --p-wall 100 --gravity --json
  granflow shear --gap 0.02 --tau 40 --p-wall 100 --plot shear.png
"""


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "incline",
        help="steady flow down a rough incline: u(z), I, flux, Froude, state",
        description=(
            "Steady uniform flow of a layer of thickness h on a slope alpha with a mu(I) "
            "law. P = rho g (h - z + d) cos(alpha) (seed, default) or hydrostatic."
        ),
        epilog=_INCLINE_EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--alpha", type=float, required=True, metavar="DEG", help="slope in degrees")
    p.add_argument("--h", type=float, required=True, metavar="H", help="layer thickness in m")
    p.add_argument(
        "--pressure",
        choices=("modified", "hydrostatic"),
        default="modified",
        help="pressure model (default %(default)s)",
    )
    p.add_argument("--n-points", type=int, default=201, help="grid points (default 201)")
    add_material_options(p)
    add_law_options(p)
    add_thickness_options(p, model=True)
    add_nonlocal_options(p, fluidity=True)
    add_output_options(p)
    p.set_defaults(func=run_incline)

    q = sub.add_parser(
        "hstop",
        help="h_start(alpha), h_stop(alpha) and the flow rule Fr vs h/h_stop",
        description=(
            "Threshold curves of a thickness law and the flow rule Fr = u_mean/sqrt(g h "
            "cos alpha) against h/h_stop(alpha) (Pouliquen 1999). Needs a thickness law."
        ),
        epilog=_HSTOP_EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    q.add_argument(
        "--alpha-min",
        type=float,
        default=15.0,
        metavar="DEG",
        help="smallest slope of the curves, in degrees (default %(default)g)",
    )
    q.add_argument(
        "--alpha-max",
        type=float,
        default=40.0,
        metavar="DEG",
        help="largest slope of the curves, in degrees (default %(default)g)",
    )
    q.add_argument("--n-alpha", type=int, default=100, help="slopes of the curves (default 100)")
    q.add_argument(
        "--rule-alphas",
        type=_floats,
        default=None,
        metavar="A1,A2,...",
        help="slopes of the flow rule (default 6 slopes where h_stop is finite)",
    )
    q.add_argument(
        "--rule-ratios",
        type=_floats,
        default=None,
        metavar="R1,R2,...",
        help="h/h_stop values of the flow rule (default 1.05 .. 30)",
    )
    q.add_argument("--pressure", choices=("modified", "hydrostatic"), default="modified")
    add_material_options(q)
    add_law_options(q)
    add_thickness_options(q, model=True)
    add_nonlocal_options(q, fluidity=True)
    add_output_options(q)
    _set_help(
        q,
        "--csv",
        "write the threshold curves: alpha_deg, h_start, h_stop (m), h_start_over_d, "
        "h_stop_over_d (one row per slope)",
    )
    q.set_defaults(func=run_hstop)

    s = sub.add_parser(
        "shear",
        help="steady plane shear between rough walls (with or without gravity)",
        description=(
            "Top wall at z = D moving at V (or driven at tau) under normal stress P_w; "
            "with --gravity, P grows with depth and the flow localises at the moving wall."
        ),
        epilog=_SHEAR_EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    add_shear_cell_options(s)
    s.add_argument("--n-points", type=int, default=201, help="grid points (default 201)")
    s.add_argument(
        "--band-sweep",
        type=_floats,
        default=None,
        metavar="X1,X2,...",
        help="also report the band thickness for these P_w/(rho g d) at this V",
    )
    add_material_options(s)
    add_law_options(s)
    add_thickness_options(s)
    add_nonlocal_options(s)
    add_output_options(s)
    s.set_defaults(func=run_shear)


def _set_help(parser: argparse.ArgumentParser, option: str, text: str) -> None:
    """Replace the help of ``option`` added by a shared helper (argparse keeps no public setter)."""
    for action in parser._actions:
        if option in action.option_strings:
            action.help = text
            return
    msg = f"no option {option} to document"
    raise KeyError(msg)


def _band_message(curves) -> str:  # type: ignore[no-untyped-def]
    """Say whether h_start > h_stop somewhere (a hysteresis band) or the curves coincide."""
    hs, ht = curves.h_stop, curves.h_start
    both = np.isfinite(hs) & np.isfinite(ht)
    gap = np.zeros(hs.shape, dtype=bool)
    gap[both] = np.abs(ht[both] - hs[both]) > 1e-9 * np.maximum(hs[both], ht[both])
    gap |= np.isfinite(hs) != np.isfinite(ht)  # h_stop finite, h_start infinite: band too
    if not np.any(gap):
        return "h_start = h_stop at every slope (kappa = 1): no hysteresis band"
    a = curves.alpha_deg[gap]
    return (
        f"hysteresis band: h_start > h_stop for {a.min():.4g} <= alpha <= {a.max():.4g} deg "
        "(layers in between flow or rest depending on their history)"
    )


def _save(fig, path: str) -> None:  # type: ignore[no-untyped-def]
    from granflow.plotting.flows import save_figure

    save_figure(fig, path)


N_POINTS_MAX = 100_000
"""The finest grid of the steady profiles (``--n-points``)."""
N_ALPHA_MAX = 10_000
"""The most slopes of ``hstop``'s curves (``--n-alpha``)."""


def check_thick(value: float, option: str, d: float, what: str) -> None:
    """UsageError unless ``value`` (a layer or a gap, m) spans at least one grain ``d``."""
    if value < d:
        msg = (
            f"{option}={value:g} is out of range: the {what} must be at least one grain "
            f"thick, {option} >= --d = {d:g} m"
        )
        raise UsageError(msg)


def run_incline(args: argparse.Namespace) -> int:
    check_count(args.n_points, "--n-points", 2, N_POINTS_MAX)
    material = material_from_args(args)
    check_thick(args.h, "--h", material.d, "layer")
    law = law_from_args(args)
    fluidity = fluidity_from_args(args)
    threshold = nonlocal_from_args(args, material.d)
    local = threshold is not None or fluidity is not None
    thickness = None if local else thickness_from_args(args)
    thickness_model_from_args(args, thickness)
    kw = {
        "thickness": thickness,
        "threshold": threshold,
        "fluidity": fluidity,
        "n_eff": args.n_eff,
        "n_points": args.n_points,
        "thickness_model": args.thickness_model,
    }
    r = solve_incline(args.alpha, args.h, law, material, pressure=args.pressure, **kw)
    if args.csv:
        _write_columns(args.csv, r.columns())
    if args.plot:
        from granflow.plotting.flows import plot_incline

        other = "hydrostatic" if args.pressure == "modified" else "modified"
        r2 = solve_incline(args.alpha, args.h, law, material, pressure=other, **kw)
        _save(plot_incline([r, r2]), args.plot)
    if args.json:
        out = incline_json(r, args)
        if args.csv:
            out["csv"] = str(args.csv)
        if args.plot:
            out["plot"] = str(args.plot)
        emit_json(out, args.pretty)
    elif not args.quiet:
        vs = material.velocity_scale
        print(
            f"incline alpha={args.alpha:g} deg, h={args.h:g} m ({args.h / material.d:.4g} d), "
            f"{args.pressure} pressure: {r.state}"
        )
        print(
            f"  mu_d(h)={r.mu_d_h:.5g}, mu_s(h)={r.mu_s_h:.5g}, tan(alpha)="
            f"{math.tan(math.radians(args.alpha)):.5g}; from rest: {r.state_from_rest}"
        )
        if r.u_surface is not None:
            print(
                f"  I={r.i_flow:.5g}  u_surface={r.u_surface:.5g} m/s ({r.u_surface / vs:.4g} "
                f"sqrt(gd))  u_mean={r.u_mean:.5g} m/s  flux={r.flux:.5g} m^2/s  "
                f"Fr={r.froude:.5g}"
            )
        print(f"  {r.message}")
    return 0


def require_thickness(thickness: AnyThickness | None) -> AnyThickness:
    """``hstop`` option check: the thickness law the curves are made of must be given."""
    if thickness is None:
        msg = "hstop needs a thickness law (--theta-1/--theta-2/--thickness-l or --thickness-data)"
        raise UsageError(msg)
    return thickness


def hstop_slopes(alpha_min: float, alpha_max: float, n_alpha: int) -> np.ndarray:
    """``hstop`` option check: the ``--n-alpha`` slopes of the curves, in degrees.

    Each end in (0, 90) degrees, --alpha-min < --alpha-max, --n-alpha in [2, 10000].
    """
    if n_alpha < 2:
        msg = f"--n-alpha={n_alpha} is out of range: it must be >= 2"
        raise UsageError(msg)
    check_count(n_alpha, "--n-alpha", 2, N_ALPHA_MAX)
    for option, a in (("--alpha-min", alpha_min), ("--alpha-max", alpha_max)):
        if not 0.0 < a < 90.0:
            msg = f"{option}={a:g} is out of range: {option} must lie in (0, 90) degrees"
            raise UsageError(msg)
    if not alpha_min < alpha_max:
        msg = f"--alpha-min={alpha_min:g} must be below --alpha-max={alpha_max:g}"
        raise UsageError(msg)
    return np.linspace(alpha_min, alpha_max, n_alpha)


def default_rule_slopes(alphas: np.ndarray, h_stop: np.ndarray, mu_max: float) -> np.ndarray:
    """The 6 default slopes of the flow rule: inside the span where h_stop is finite.

    The span is that of the slopes with a finite h_stop > 0 and tan(alpha) < mu_max (a
    steeper slope accelerates without bound); its outer tenths are left out, where
    h_stop runs off to 0 or infinity.
    """
    ok = np.isfinite(h_stop) & (h_stop > 0)
    ok &= np.tan(np.radians(alphas)) < mu_max
    if not np.any(ok):
        msg = "no slope with a finite h_stop > 0 in the range; give --rule-alphas"
        raise UsageError(msg)
    sel = alphas[ok]
    span = sel[-1] - sel[0]
    return np.linspace(sel[0] + 0.1 * span, sel[-1] - 0.1 * span, 6)


def rule_slopes(
    given: list[float] | None, alphas: np.ndarray, h_stop: np.ndarray, mu_max: float
) -> np.ndarray:
    """The slopes of the flow rule: ``--rule-alphas``, else :func:`default_rule_slopes`."""
    if given is not None:
        if not given or not all(0.0 < a < 90.0 for a in given):
            msg = f"--rule-alphas={given}: every slope must lie in (0, 90) degrees"
            raise UsageError(msg)
        return np.asarray(given, dtype=float)
    return default_rule_slopes(alphas, h_stop, mu_max)


def rule_ratios(given: list[float] | None) -> np.ndarray:
    """``hstop`` option check: the h/h_stop of the flow rule (default 20 from 1.05 to 30)."""
    ratios = np.asarray(given or np.geomspace(1.05, 30.0, 20), dtype=float)
    if np.any(~np.isfinite(ratios)) or np.any(ratios <= 0):
        msg = "--rule-ratios must be finite and > 0"
        raise UsageError(msg)
    return ratios


def hstop_flow_rule(
    rule_alphas: np.ndarray,
    ratios: np.ndarray,
    law: Any,
    thickness: AnyThickness,
    material: Any,
    args: argparse.Namespace,
    threshold: Any = None,
    fluidity: Any = None,
) -> Any:
    """The flow rule Fr(h/h_stop) on the grid ``rule_alphas`` x ``ratios``.

    With a local ``threshold`` profile (``--nonlocal``) h_stop and the profiles are
    the profile's and ``thickness`` is not used; likewise with the ``fluidity`` model
    (``--nonlocal fluidity``). Raises UsageError if h_stop is not finite and > 0 at one
    of the slopes (no layer thickness h/h_stop exists there).
    """
    if fluidity is not None:
        hs = fluidity.h_stop(rule_alphas, law.mu_min, material.d)
        thickness = None
    elif threshold is not None:
        hs = threshold.h_stop(rule_alphas)
        thickness = None
    else:
        hs = bind_thickness(thickness, law).h_stop(rule_alphas)
    if np.any(~np.isfinite(hs)) or np.any(hs <= 0):
        msg = f"h_stop is not finite and > 0 at every --rule-alphas {rule_alphas.tolist()}"
        raise UsageError(msg)
    return flow_rule(
        rule_alphas,
        hs[:, None] * ratios[None, :],
        law,
        thickness,
        material,
        n_eff=args.n_eff,
        pressure=args.pressure,
        threshold=threshold,
        fluidity=fluidity,
        thickness_model=args.thickness_model or "arrest",  # resolved by run_hstop
    )


def hstop_columns(curves: Any, d: float) -> dict[str, np.ndarray]:
    """``hstop --csv``: the threshold curves, one row per slope, SI and in grain diameters."""
    return {
        "alpha_deg": curves.alpha_deg,
        "h_start": curves.h_start,
        "h_stop": curves.h_stop,
        "h_start_over_d": curves.h_start / d,
        "h_stop_over_d": curves.h_stop / d,
    }


def rule_beta(rule: Any) -> float | None:
    """The slope beta of Fr ~ beta h/h_stop, or None if no point of the rule flows."""
    return rule.beta() if np.any(rule.state == "flowing") else None


HSTOP_UNITS: dict[str, Any] = {
    "curves": {
        "alpha_deg": "deg",
        "h_start": "m",
        "h_stop": "m",
        "h_start_over_d": DIMENSIONLESS,
        "h_stop_over_d": DIMENSIONLESS,
    },
    "flow_rule": {
        "alpha_deg": "deg",
        "h_over_h_stop": DIMENSIONLESS,
        "h": "m",
        "froude": DIMENSIONLESS,
        "i": DIMENSIONLESS,
        "beta": DIMENSIONLESS,
    },
    "n_eff": DIMENSIONLESS,
}
"""The ``units`` block of ``hstop --json`` (docs/cli.md)."""


def hstop_json(
    curves: Any,
    rule: Any,
    ratios: np.ndarray,
    beta: float | None,
    message: str,
    args: argparse.Namespace,
) -> dict[str, Any]:
    """``hstop --json``: the threshold curves and the flow rule, the grids echoed."""
    # the slopes and ratios are the grids the curves were computed on: inputs, echoed
    out: dict[str, Any] = {
        "status": "ok",
        "message": message,
        "curves": {**curves.to_dict(), "alpha_deg": echo(curves.alpha_deg)},
        "flow_rule": {
            "alpha_deg": echo(rule.alpha_deg),
            "h_over_h_stop": echo(ratios),
            "h": rule.h.tolist(),
            "froude": rule.froude.tolist(),
            "i": rule.i_flow.tolist(),
            "state": rule.state.tolist(),
            "beta": beta,
            "pressure": rule.pressure,
        },
        "n_eff": echo(args.n_eff),
        "nonlocal": getattr(args, "nonlocal_mode", "none"),
        "thickness_model": getattr(args, "thickness_model_echo", None),
        "units": copy.deepcopy(HSTOP_UNITS),
    }
    fl = getattr(args, "fluidity_model", None)
    if fl is not None:
        out["fluidity"] = fl.as_dict()
    if args.plot:
        out["plot"] = str(args.plot)
    return out


def print_hstop(
    args: argparse.Namespace,
    curves: Any,
    rule: Any,
    beta: float | None,
    message: str,
    d: float,
) -> None:
    """``hstop`` text: about ten rows of the curves in grain diameters, beta, the band."""
    n = curves.alpha_deg.size
    print(
        f"h_start/h_stop at {n} slopes in [{args.alpha_min:g}, "
        f"{args.alpha_max:g}] deg (h in grain diameters; inf: no layer flows):"
    )
    rows = list(zip(curves.alpha_deg, curves.h_start, curves.h_stop, strict=True))
    for a, h1, h2 in rows[:: max(1, n // 10)]:
        print(f"  alpha={a:6.2f}  h_start/d={h1 / d:10.4g}  h_stop/d={h2 / d:10.4g}")
    if beta is not None:
        n_flowing = int((rule.state == "flowing").sum())
        print(
            f"flow rule: Fr ~ beta h/h_stop with beta={beta:.4g} "
            f"({n_flowing} flowing points, {args.pressure} pressure)"
        )
    print(message)


def run_hstop(args: argparse.Namespace) -> int:
    """``granflow hstop``: the threshold curves h_start, h_stop and the flow rule.

    Check the options, compute the curves on the slopes, then the flow rule on its own
    grid, and write (CSV of the curves, plot), then print (JSON or text).
    """
    alphas = hstop_slopes(args.alpha_min, args.alpha_max, args.n_alpha)
    ratios = rule_ratios(args.rule_ratios)
    material = material_from_args(args)
    law = law_from_args(args)
    fluidity = fluidity_from_args(args)
    args.fluidity_model = fluidity
    threshold = nonlocal_from_args(args, material.d)
    if fluidity is not None:  # the fluidity model's own h_stop (= h_start, no hysteresis)
        thickness = None
        hs = fluidity.h_stop(alphas, law.mu_min, material.d)
        curves = ThresholdCurves(alphas, hs, hs.copy(), material.d)
    elif threshold is None:
        thickness: AnyThickness | None = require_thickness(thickness_from_args(args))
        curves = threshold_curves(alphas, law, thickness, material)
    else:  # the local profile's own curves (continuum.laws.nonlocal_threshold)
        thickness = None
        curves = ThresholdCurves(
            alphas, threshold.h_start(alphas), threshold.h_stop(alphas), material.d
        )
    thickness_model_from_args(args, thickness)
    rule_alphas = rule_slopes(args.rule_alphas, alphas, curves.h_stop, law.mu_max)
    rule = hstop_flow_rule(rule_alphas, ratios, law, thickness, material, args, threshold, fluidity)
    if args.csv:
        _write_columns(args.csv, hstop_columns(curves, material.d))
    if args.plot:
        from granflow.plotting.flows import plot_hstop

        _save(plot_hstop(curves, rule), args.plot)
    beta = rule_beta(rule)
    message = _band_message(curves)
    if fluidity is not None:
        message = "h_start = h_stop at every slope: the fluidity model has no hysteresis"
    if args.json:
        emit_json(hstop_json(curves, rule, ratios, beta, message, args), args.pretty)
    elif not args.quiet:
        print_hstop(args, curves, rule, beta, message, material.d)
    return 0


def shear_cell(args: argparse.Namespace) -> dict[str, Any]:
    """The options of the shear cell shared by every solve: gap, P_w, n_eff, grid."""
    return {
        "gap": args.gap,
        "p_wall": args.p_wall,
        "n_eff": args.n_eff,
        "n_points": args.n_points,
    }


def shear_threshold(args: argparse.Namespace, d: float) -> Any:
    """``shear --nonlocal``: the local threshold profile across the gap, or None.

    The thickness-curve options give mu_d far from and at the walls (--theta-1,
    --theta-2) or the curve to calibrate on; without --nonlocal they are an error (the
    shear cell has no layer thickness).
    """
    threshold = nonlocal_from_args(args, d)
    if threshold is None and (args.theta_1 is not None or args.thickness_data is not None):
        msg = "shear has no layer thickness: --theta-1/--thickness-data need --nonlocal"
        raise UsageError(msg)
    return threshold


def shear_band_sweep(
    args: argparse.Namespace, law: Any, material: Any, threshold: Any = None
) -> Any:
    """The band thickness over ``--band-sweep`` P_w/(rho g d) at ``--v-wall``, or None;
    with the local ``threshold`` profile of ``--nonlocal`` if given.

    Raises UsageError if the cell is driven at ``--tau``: the sweep is at fixed velocity.
    """
    if args.band_sweep is None:
        return None
    if not args.band_sweep or not all(x > 0 for x in args.band_sweep):
        msg = f"--band-sweep={args.band_sweep}: give P_w/(rho g d) values, each > 0"
        raise UsageError(msg)
    if args.v_wall is None:
        msg = "--band-sweep needs --v-wall (the sweep is at fixed wall velocity)"
        raise UsageError(msg)
    return band_thickness_curve(
        law,
        material,
        gap=args.gap,
        v_wall=args.v_wall,
        p_wall_over_rho_g_d=args.band_sweep,
        n_eff=args.n_eff,
        threshold=threshold,
    )


def plot_shear_runs(r: Any, law: Any, material: Any, args: argparse.Namespace) -> None:
    """``shear --plot``: the profile, next to the other gravity case if velocity-driven."""
    from granflow.plotting.flows import plot_shear

    runs = [r]
    if r.u is not None and r.driven == "velocity":  # compare with the other gravity case
        other = solve_shear(
            law,
            material,
            v_wall=args.v_wall,
            gravity=not args.gravity,
            threshold=getattr(args, "threshold", None),
            **shear_cell(args),
        )
        runs.append(other)
    _save(plot_shear(runs), args.plot)


BAND_SWEEP_UNITS: dict[str, str] = {
    "p_wall_over_rho_g_d": DIMENSIONLESS,
    "band_yield_over_d": DIMENSIONLESS,
    "band_90_over_d": DIMENSIONLESS,
    "mu_wall": DIMENSIONLESS,
    "gap_over_d": DIMENSIONLESS,
    "v_wall": "m/s",
    "n_eff": DIMENSIONLESS,
}
"""The units of ``shear --json``'s ``band_sweep`` block (docs/cli.md)."""


def shear_output(r: Any, band: Any, args: argparse.Namespace) -> dict[str, Any]:
    """``shear --json``: :func:`shear_json`, the band sweep (if any) and the plot file."""
    out = shear_json(r, args)
    if band is not None:
        sweep = band.to_dict()
        for k in ("p_wall_over_rho_g_d", "v_wall", "n_eff"):  # --band-sweep and the cell
            sweep[k] = echo(sweep[k])
        out["band_sweep"] = sweep
        out["units"]["band_sweep"] = dict(BAND_SWEEP_UNITS)
    if args.plot:
        out["plot"] = str(args.plot)
    return out


def print_shear(r: Any, band: Any, args: argparse.Namespace, d: float) -> None:
    """``shear`` text: the state, the wall's V and tau, the band widths in grain diameters."""
    print(
        f"plane shear, gap {args.gap:g} m ({args.gap / d:.4g} d), "
        f"P_w={args.p_wall:g} Pa, {'gravity' if args.gravity else 'no gravity'}: {r.state}"
    )
    if r.state == "flowing":
        print(f"  V={r.v_wall:.5g} m/s  tau={r.tau:.5g} Pa  tau/P_w={r.tau / r.p_wall:.5g}")
        print(
            f"  flowing layer {r.band_yield / d:.4g} d, 90% of the shear in {r.band_90 / d:.4g} d"
        )
    print(f"  {r.message}")
    if band is not None:
        for x, by, b9, st in zip(
            band.p_wall_over_rho_g_d,
            band.band_yield_over_d,
            band.band_90_over_d,
            band.status,
            strict=True,
        ):
            note = "" if st == "ok" else f" [{st}]"
            print(f"  P_w/(rho g d)={x:8.4g}: band {by:.4g} d (yield), {b9:.4g} d (90%){note}")


def run_shear(args: argparse.Namespace) -> int:
    """``granflow shear``: the steady plane-shear cell, driven at V or at tau.

    Solve the cell, then the optional band sweep, and write (CSV of the profile, plot),
    then print (JSON or text).
    """
    check_count(args.n_points, "--n-points", 2, N_POINTS_MAX)
    material = material_from_args(args)
    check_thick(args.gap, "--gap", material.d, "gap")
    law = law_from_args(args)
    args.threshold = shear_threshold(args, material.d)
    if args.band_sweep is not None and args.v_wall is None:
        shear_band_sweep(args, law, material)  # refuses --band-sweep with --tau, up front
    r = solve_shear(
        law,
        material,
        v_wall=args.v_wall,
        tau=args.tau,
        gravity=args.gravity,
        threshold=args.threshold,
        **shear_cell(args),
    )
    band = shear_band_sweep(args, law, material, args.threshold)
    if args.csv:
        _write_columns(args.csv, r.columns())
    if args.plot:
        plot_shear_runs(r, law, material, args)
    if args.json:
        emit_json(shear_output(r, band, args), args.pretty)
    elif not args.quiet:
        print_shear(r, band, args, material.d)
    return 0
