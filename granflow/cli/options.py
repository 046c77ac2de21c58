"""Command-line options shared by the continuum commands: material, LAW, thickness law.

Every continuum command takes the same options (issue 4, "Interfaces")::

    --law jop --mu-s X --mu-2 Y --i0 Z          (default law, glass beads)
    --law exponential --mu-d X --dmu Y --i-d Z   (the seed's eq. (6))
    --law grain --e E --f F                      (from the single-grain model)
    --thickness-curve stop|start --theta-1 DEG --theta-2 DEG --thickness-l L [--kappa K]
        [--thickness-form forterre|pouliquen1999]
    --thickness-data FILE.csv [--thickness-curve stop|start] [--kappa K]

Use :func:`add_material_options`, :func:`add_law_options` and
:func:`add_thickness_options` on a subparser, then :func:`material_from_args`,
:func:`law_from_args` and :func:`thickness_from_args` on the parsed namespace.
Inconsistent combinations raise :class:`granflow.cli.UsageError` (exit status 2).
"""

from __future__ import annotations

import argparse
import math

from continuum.laws.fluidity import HENANN_KAMRIN_A, FluidityModel
from continuum.laws.nonlocal_threshold import CalibratedThreshold, ExponentialThreshold
from continuum.laws.rheology import ExponentialLaw, FrictionLaw, JopLaw
from continuum.laws.thickness import (
    AnyThickness,
    ForterrePouliquen,
    NoThickness,
    PouliquenExponential,
    TabulatedThickness,
)
from continuum.material import EXPONENTIAL_ILLUSTRATIVE, JOP_GLASS_BEADS, Material
from granflow.cli import UsageError
from granflow.cli.output import add_json_options

LAW_CHOICES = ("jop", "exponential", "grain")
_LAW_PARAMS = {
    "jop": ("mu_s", "mu_2", "i0"),
    "exponential": ("mu_d", "dmu", "i_d"),
    "grain": ("e", "f"),
}


def _flag(name: str) -> str:
    return "--" + name.replace("_", "-")


def add_material_options(parser: argparse.ArgumentParser) -> None:
    """--d, --rho-p, --phi, --g (SI), defaulting to 0.5 mm glass beads."""
    m = Material()
    g = parser.add_argument_group("material (SI units)")
    g.add_argument(
        "--d", type=float, default=m.d, help="grain diameter d in m (default %(default)s)"
    )
    g.add_argument(
        "--rho-p", type=float, default=m.rho_p, help="grain density in kg/m^3 (default %(default)s)"
    )
    g.add_argument(
        "--phi",
        type=float,
        default=m.phi,
        help="packing fraction (default %(default)s); bulk rho = phi rho_p",
    )
    g.add_argument("--g", type=float, default=m.g, help="gravity in m/s^2 (default %(default)s)")


def material_from_args(args: argparse.Namespace) -> Material:
    return Material(d=args.d, rho_p=args.rho_p, phi=args.phi, g=args.g)


def add_law_options(
    parser: argparse.ArgumentParser,
    *,
    n_eff: bool = True,
    extra_laws: tuple[str, ...] = (),
    default: str = "jop",
    title: str | None = None,
    helps: dict[str, str] | None = None,
) -> argparse._ArgumentGroup:
    """--law and its parameters (and --n-eff, the effective number N); returns the group.

    ``extra_laws`` adds choices that the caller builds itself (``granflow front``:
    ``transitions``), ``default`` is the law without --law, ``title`` the group's title
    and ``helps`` replaces the help of options by their dest name (e.g. ``mu_s``).
    """
    j, e = JOP_GLASS_BEADS, EXPONENTIAL_ILLUSTRATIVE
    text = {
        "mu_s": f"jop: mu_s (default tan 20.9 deg = {j.mu_s:.4f})",
        "mu_2": f"jop: mu_2 (default tan 32.76 deg = {j.mu_2:.4f})",
        "i0": f"jop: I_0 (default {j.i0})",
        "mu_d": f"exponential: mu_d (default {e.mu_d}, illustrative)",
        "dmu": f"exponential: delta mu (default {e.dmu})",
        "i_d": f"exponential: I_d (default {e.i_d})",
        "e": "grain: restitution coefficient e",
        "f": "grain: contact friction f",
        **(helps or {}),
    }
    g = parser.add_argument_group(
        title
        or "friction law mu(I) (default: --law jop with the glass-bead values of Jop et al. 2006)"
    )
    g.add_argument(
        "--law",
        choices=LAW_CHOICES + tuple(extra_laws),
        default=default,
        help="law (default %(default)s)",
    )
    for name in ("mu_s", "mu_2", "i0", "mu_d", "dmu", "i_d", "e", "f"):
        g.add_argument(_flag(name), type=float, help=text[name])
    if n_eff:
        g.add_argument(
            "--n-eff",
            type=float,
            default=1.0,
            help="effective number N >= 1 of the quasi-local I (default 1)",
        )
    return g


def law_from_args(args: argparse.Namespace) -> FrictionLaw:
    """The law selected by --law, with the defaults filled in.

    Raises UsageError for a parameter of another law. ``--law grain`` fits the seed's
    eq. (6) to the single grain's steady curve (continuum.laws.from_grain).
    """
    name = args.law
    for other, params in _LAW_PARAMS.items():
        if other == name:
            continue
        given = [_flag(p) for p in params if getattr(args, p, None) is not None]
        # --e/--f belong to grain only; the others to their own law
        if given:
            msg = f"{', '.join(given)} belong(s) to --law {other}, not --law {name}"
            raise UsageError(msg)
    if name == "jop":
        d = JOP_GLASS_BEADS
        return JopLaw(
            mu_s=d.mu_s if args.mu_s is None else args.mu_s,
            mu_2=d.mu_2 if args.mu_2 is None else args.mu_2,
            i0=d.i0 if args.i0 is None else args.i0,
        )
    if name == "exponential":
        d2 = EXPONENTIAL_ILLUSTRATIVE
        return ExponentialLaw(
            mu_d=d2.mu_d if args.mu_d is None else args.mu_d,
            dmu=d2.dmu if args.dmu is None else args.dmu,
            i_d=d2.i_d if args.i_d is None else args.i_d,
        )
    # --law grain
    if args.e is None or args.f is None:
        msg = "--law grain needs --e E and --f F"
        raise UsageError(msg)
    from continuum.laws.from_grain import exponential_law_from_grain

    law, _report = exponential_law_from_grain(args.e, args.f)
    return law


def add_thickness_options(parser: argparse.ArgumentParser, *, model: bool = False) -> None:
    """The thickness law mu_s(h), mu_d(h); without these there is no thickness dependence.

    ``model``: also ``--thickness-model`` (how the law acts on a depth-resolved layer).
    """
    g = parser.add_argument_group(
        "thickness law (mu_d(h) = kappa mu_s(h); default: none, thresholds independent of h)"
    )
    g.add_argument(
        "--thickness-curve",
        choices=("stop", "start"),
        help="the data are theta_stop(h) (gives mu_d(h)) or theta_start(h) "
        "(gives mu_s(h)); default stop",
    )
    g.add_argument(
        "--thickness-form",
        choices=("forterre", "pouliquen1999"),
        help="tan th1 + (tan th2 - tan th1)/(1 + h/L) (forterre, default) or "
        "tan th1 + (tan th2 - tan th1) exp(-h/L) (pouliquen1999, L = A d)",
    )
    g.add_argument("--theta-1", type=float, metavar="DEG", help="thick-layer angle theta_1")
    g.add_argument("--theta-2", type=float, metavar="DEG", help="thin-layer angle theta_2")
    g.add_argument("--thickness-l", type=float, metavar="L", help="length L of the curve in m")
    g.add_argument(
        "--kappa",
        type=_kappa_arg,
        help="mu_d(h) / mu_s(h) in (0, 1] (default 1), or 'grain': the single grain's "
        "mu_d / mu_s at the --e, --f of --law grain (the seed's non-local prediction)",
    )
    g.add_argument(
        "--thickness-data", metavar="FILE.csv", help="tabulated curve, columns h (m) and theta_deg"
    )
    if model:
        g.add_argument(
            "--thickness-model",
            choices=("arrest", "threshold"),
            default=None,
            help="arrest (default): mu_d(h), mu_s(h) decide where the layer stops and "
            "starts, and it flows on the bulk law (Fr finite down to h_stop, the "
            "Forterre-Pouliquen flow rule); threshold: the law's threshold is mu_d(h) "
            "in the whole layer (Fr -> 0 at h_stop)",
        )


def thickness_model_from_args(args: argparse.Namespace, thickness: object) -> str:
    """``--thickness-model``, checked and resolved into ``args`` (default "arrest").

    It says how a thickness law acts, so it needs one (and no ``--nonlocal``, whose
    profile replaces the law): UsageError otherwise. ``args.thickness_model_echo`` is the
    model for the JSON, None where no thickness law acts.
    """
    given = getattr(args, "thickness_model", None)
    if given is not None and thickness is None:
        msg = (
            "--thickness-model needs a thickness law (--theta-1/--theta-2/--thickness-l or "
            "--thickness-data) and no --nonlocal"
        )
        raise UsageError(msg)
    args.thickness_model = given or "arrest"
    args.thickness_model_echo = None if thickness is None else args.thickness_model
    return args.thickness_model


def _kappa_arg(text: str) -> float | str:
    if text == "grain":
        return text
    try:
        return float(text)
    except ValueError:
        msg = f"--kappa={text!r} must be a number in (0, 1] or 'grain'"
        raise argparse.ArgumentTypeError(msg) from None


def _kappa(args: argparse.Namespace) -> float:
    if args.kappa is None:
        return 1.0
    if args.kappa != "grain":
        return args.kappa
    if getattr(args, "law", None) != "grain" or args.e is None or args.f is None:
        msg = "--kappa grain needs --law grain --e E --f F"
        raise UsageError(msg)
    from core_grain.spacing import kappa_from_grain

    return kappa_from_grain(args.e, args.f)


def thickness_from_args(args: argparse.Namespace) -> AnyThickness | None:
    """The thickness law of the options, or None (no thickness dependence)."""
    curve_params = {
        "--theta-1": args.theta_1,
        "--theta-2": args.theta_2,
        "--thickness-l": args.thickness_l,
    }
    given = [k for k, v in curve_params.items() if v is not None]
    kappa = _kappa(args)
    curve = args.thickness_curve or "stop"
    if args.thickness_data is not None:
        if given or args.thickness_form is not None:
            msg = f"--thickness-data excludes {', '.join(given) or '--thickness-form'}"
            raise UsageError(msg)
        return TabulatedThickness.from_csv(args.thickness_data, curve=curve, kappa=kappa)
    if given:
        missing = [k for k, v in curve_params.items() if v is None]
        if missing:
            msg = f"the thickness curve also needs {', '.join(missing)}"
            raise UsageError(msg)
        cls = PouliquenExponential if args.thickness_form == "pouliquen1999" else ForterrePouliquen
        return cls(args.theta_1, args.theta_2, args.thickness_l, curve=curve, kappa=kappa)
    if args.thickness_curve is not None or args.thickness_form is not None:
        msg = "--thickness-curve/--thickness-form need --theta-1, --theta-2 and --thickness-l"
        raise UsageError(msg)
    if args.kappa is not None:
        return NoThickness(kappa=kappa)
    return None


def add_nonlocal_options(parser: argparse.ArgumentParser, *, fluidity: bool = False) -> None:
    """--nonlocal, --decay-length: a local threshold profile mu_s(z) (issue 14).

    With ``fluidity`` also ``--nonlocal fluidity`` and its options (non-local granular
    fluidity, continuum.laws.fluidity): --fluidity-amplitude, --fluidity-form,
    --fluidity-surface.
    """
    g = parser.add_argument_group(
        "local threshold mu_s(zeta), mu_d = kappa mu_s, zeta the distance to the boundary"
        + (", or the non-local fluidity" if fluidity else "")
        + " (default: none)"
    )
    g.add_argument(
        "--nonlocal",
        dest="nonlocal_mode",  # "nonlocal" is a Python keyword: args.nonlocal would not parse
        choices=("none", "base", "walls", "fluidity") if fluidity else ("none", "base", "walls"),
        default="none",
        help="distance to the rough base, or to the nearest of base and free surface; "
        "with a thickness curve and no --decay-length the profile is calibrated on it"
        + (
            "; fluidity: the non-local granular fluidity g = gamma_dot/mu (Kamrin & Henann "
            "2015), with the law's mu_s"
            if fluidity
            else ""
        )
        + " (default none)",
    )
    if fluidity:
        g.add_argument(
            "--fluidity-amplitude",
            type=float,
            metavar="A",
            help="non-local amplitude A in [0, 100] of xi = A d / sqrt|mu - mu_s| "
            f"(default {HENANN_KAMRIN_A}, Henann & Kamrin 2013 glass beads)",
        )
        g.add_argument(
            "--fluidity-form",
            choices=("dynamic", "steady"),
            help="steady state of the dynamic form (has an h_stop; default) or the linear "
            "steady form g = g_loc + xi^2 g'' (no h_stop)",
        )
        g.add_argument(
            "--fluidity-surface",
            choices=("neumann", "dirichlet"),
            help="free-surface condition dg/dz = 0 (default) or g = 0; g = 0 at the base",
        )
    g.add_argument(
        "--decay-length",
        type=float,
        metavar="LAMBDA",
        help="decay length in grain diameters (>= 0) of mu_d(zeta) = tan th1 + "
        "(tan th2 - tan th1) exp(-zeta/lambda); needs --theta-1, --theta-2",
    )


_FLUIDITY_OPTIONS = (
    ("fluidity_amplitude", "--fluidity-amplitude"),
    ("fluidity_form", "--fluidity-form"),
    ("fluidity_surface", "--fluidity-surface"),
)


def fluidity_from_args(args: argparse.Namespace) -> FluidityModel | None:
    """The fluidity model of ``--nonlocal fluidity`` and its options, or None.

    --fluidity-amplitude must be finite and in [0, 100]; the fluidity options need
    --nonlocal fluidity, which excludes the thickness-curve options and --decay-length
    (the model makes its own h_stop).
    """
    amp = getattr(args, "fluidity_amplitude", None)
    if amp is not None and not (math.isfinite(amp) and 0.0 <= amp <= 100.0):
        msg = f"--fluidity-amplitude={amp!r} is out of range: it must be finite and in [0, 100]"
        raise UsageError(msg)
    if getattr(args, "nonlocal_mode", "none") != "fluidity":
        for dest, option in _FLUIDITY_OPTIONS:
            if getattr(args, dest, None) is not None:
                msg = f"{option} needs --nonlocal fluidity"
                raise UsageError(msg)
        return None
    given = [
        opt
        for dest, opt in (
            ("theta_1", "--theta-1"),
            ("theta_2", "--theta-2"),
            ("thickness_l", "--thickness-l"),
            ("thickness_data", "--thickness-data"),
            ("thickness_curve", "--thickness-curve"),
            ("thickness_form", "--thickness-form"),
            ("kappa", "--kappa"),
            ("decay_length", "--decay-length"),
        )
        if getattr(args, dest, None) is not None
    ]
    if given:
        msg = (
            f"--nonlocal fluidity excludes {', '.join(given)}: the fluidity model makes its "
            "own h_stop from the law's mu_s and --fluidity-amplitude"
        )
        raise UsageError(msg)
    return FluidityModel(
        HENANN_KAMRIN_A if amp is None else amp,
        form=getattr(args, "fluidity_form", None) or "dynamic",
        surface=getattr(args, "fluidity_surface", None) or "neumann",
    )


def nonlocal_from_args(
    args: argparse.Namespace, d: float
) -> ExponentialThreshold | CalibratedThreshold | None:
    """The local threshold profile of the options, or None (``--nonlocal none|fluidity``)."""
    mode = getattr(args, "nonlocal_mode", "none")
    lam = getattr(args, "decay_length", None)
    if mode == "fluidity":
        return None
    if mode == "none":
        if lam is not None:
            msg = "--decay-length needs --nonlocal base or --nonlocal walls"
            raise UsageError(msg)
        return None
    if lam is not None:
        if not (math.isfinite(lam) and lam >= 0.0):
            msg = f"--decay-length={lam!r} is out of range: it must be finite and >= 0 (d)"
            raise UsageError(msg)
        if args.theta_1 is None or args.theta_2 is None:
            msg = "--decay-length needs --theta-1 and --theta-2 (mu_d far from and at the wall)"
            raise UsageError(msg)
        if args.thickness_l is not None or args.thickness_data is not None:
            msg = "--decay-length excludes --thickness-l and --thickness-data"
            raise UsageError(msg)
        if not 0.0 < args.theta_1 < args.theta_2 < 90.0:
            msg = "--theta-1, --theta-2 must satisfy 0 < theta_1 < theta_2 < 90 (deg)"
            raise UsageError(msg)
        kappa = _kappa(args)
        t1, t2 = (math.tan(math.radians(x)) for x in (args.theta_1, args.theta_2))
        if (args.thickness_curve or "stop") == "stop":  # the angles give mu_d
            t1, t2 = t1 / kappa, t2 / kappa
        return ExponentialThreshold.from_diameters(t1, t2 - t1, lam, d, kappa, mode)
    curve = thickness_from_args(args)
    if curve is None or isinstance(curve, NoThickness):
        msg = (
            f"--nonlocal {mode} needs a thickness curve to calibrate on "
            "(--theta-1/--theta-2/--thickness-l or --thickness-data) or --decay-length"
        )
        raise UsageError(msg)
    return CalibratedThreshold(curve, mode)


def add_shear_cell_options(parser: argparse.ArgumentParser) -> None:
    """--gap, --v-wall | --tau, --p-wall, --gravity: the plane-shear cell (SI units)."""
    parser.add_argument("--gap", type=float, required=True, metavar="D", help="gap in m")
    drive = parser.add_mutually_exclusive_group(required=True)
    drive.add_argument("--v-wall", type=float, metavar="V", help="wall velocity in m/s")
    drive.add_argument("--tau", type=float, metavar="T", help="wall shear stress in Pa")
    parser.add_argument(
        "--p-wall", type=float, required=True, metavar="P", help="wall pressure, Pa"
    )
    parser.add_argument("--gravity", action="store_true", help="gravity across the gap")


def add_output_options(parser: argparse.ArgumentParser, *, csv: bool = True) -> None:
    """--json, --pretty, --csv FILE, --plot FILE, --quiet."""
    g = parser.add_argument_group("output")
    add_json_options(g)
    if csv:
        g.add_argument("--csv", metavar="FILE", help="write the profile columns (SI and z/d, ...)")
    g.add_argument("--plot", metavar="FILE", help="save a plot (png, svg or pdf)")
    g.add_argument("--quiet", action="store_true", help="no text output")
