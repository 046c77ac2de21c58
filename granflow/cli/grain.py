"""``granflow grain ...``: command-line access to the single-grain model.

Sub-commands: ``transitions`` (mu_s, mu_d, mu_inf, i_d, dmu, i_inf as JSON),
``branches`` (the four branches of the seed's fig. 2 as CSV, with a plot) and
``simulate`` (one trajectory as CSV, with a plot).

The progress bars come from :mod:`granflow.cli.options`, shared by every ``granflow``
command (this is the CLI layer; the model modules of core_grain never import continuum).
"""

from __future__ import annotations

import argparse
import csv
import math
import sys

import numpy as np

from core_grain.params import J_SEED, GrainParams
from granflow.cli import UsageError
from granflow.cli.output import (
    DIMENSIONLESS,
    GRAIN_LENGTH,
    GRAIN_TIME,
    GRAIN_VELOCITY,
    add_json_options,
    echo,
    emit_json,
)
from granflow.progress import StepProgress, TimeProgress, busy

_FMT = argparse.RawDescriptionHelpFormatter


def parse_range(text: str, name: str = "--mu") -> np.ndarray:
    """Parse ``START:STOP:COUNT`` into a linspace; errors name the option."""
    parts = text.split(":")
    try:
        if len(parts) != 3:
            raise ValueError
        a, b, n = float(parts[0]), float(parts[1]), int(parts[2])
    except ValueError:
        msg = f"{name}={text!r} must be START:STOP:COUNT, e.g. 0.05:0.8:100"
        raise ValueError(msg) from None
    if not (math.isfinite(a) and math.isfinite(b)) or n < 1 or n > 100_000:
        msg = f"{name}={text!r}: START and STOP must be finite and COUNT in [1, 100000]"
        raise ValueError(msg)
    return np.linspace(a, b, n)


def _add_params(p: argparse.ArgumentParser, mu: bool = False) -> None:
    if mu:
        p.add_argument("--mu", type=float, required=True, help="shear stress ratio tau/P")
    p.add_argument("--e", type=float, default=0.0, help="restitution, in [0, 1] (default 0)")
    p.add_argument("--f", type=float, default=0.0, help="contact friction, >= 0 (default 0)")
    p.add_argument(
        "--j",
        type=float,
        default=J_SEED,
        help="moment of inertia / (m d^2) (default 1/20 as printed; sphere 1/10)",
    )
    p.add_argument("--lam", type=float, default=1.0, help="line spacing / d, in [1, 2)")


def _params(args, mu: float = 0.3) -> GrainParams:
    return GrainParams(mu=mu, e=args.e, f=args.f, j=args.j, lam=args.lam)


PARAMS_UNITS: dict[str, str] = {"e": "1", "f": "1", "j": "1", "lam": GRAIN_LENGTH}
"""Units of the grain's parameters (j is I / (m d^2), lam the line spacing)."""


def grain_params(args, *names: str) -> dict[str, float]:
    """The ``params`` block of a grain command: the grain's parameters, echoed."""
    return echo({k: getattr(args, k) for k in (names or ("e", "f", "j", "lam"))})


# the keys of core_grain's Transitions spelled in the JSON dialect (the inertial number is i)
_TRANSITION_KEYS = {
    "I_d": "i_d",
    "I_inf": "i_inf",
    "I_d_err": "i_d_err",
    "I_inf_err": "i_inf_err",
    "I_p1": "i_p1",
}
_TRANSITION_UNITS = {
    "mu_s": DIMENSIONLESS,
    "mu_d": DIMENSIONLESS,
    "mu_inf": DIMENSIONLESS,
    "i_d": GRAIN_VELOCITY,
    "dmu": DIMENSIONLESS,
    "i_inf": GRAIN_VELOCITY,
    "i_inf_err": GRAIN_VELOCITY,
    "i_d_err": GRAIN_VELOCITY,
    "dmu_err": DIMENSIONLESS,
    "fit_range": DIMENSIONLESS,
    "fit_rms": GRAIN_VELOCITY,
    "tol_mu": DIMENSIONLESS,
    "mu_p1": DIMENSIONLESS,
    "i_p1": GRAIN_VELOCITY,
    "p1_multiplier": DIMENSIONLESS,
    "params": PARAMS_UNITS,
}


def transitions_json(t, args) -> dict:  # type: ignore[no-untyped-def]
    """``grain transitions --json``: the transition points, the grain in ``params``."""
    out = {
        _TRANSITION_KEYS.get(k, k): v
        for k, v in t.as_dict().items()
        if k not in ("e", "f", "j", "lam")  # echoed in params
    }
    out["tol_mu"] = echo(out["tol_mu"])
    out["params"] = grain_params(args)
    out["units"] = _TRANSITION_UNITS
    return out


def _cmd_transitions(args) -> int:
    from core_grain.transition_points import check_spacing, transitions

    p = _params(args)
    check_spacing(p.lam)
    with busy("transitions", args.quiet):  # no progress hook: elapsed time
        t = transitions(p, tol_mu=args.tol, n_grains_inf=args.n_grains_inf)
    out = transitions_json(t, args)
    if args.json:
        emit_json(out, args.pretty)
    elif not args.quiet:
        for k in ("mu_s", "mu_d", "mu_inf", "i_d", "dmu", "i_inf"):
            print(f"{k:7s} {out[k]:.6g}")
        print(f"status  {t.status}: {t.message}")
    return 0 if t.status in ("converged", "no-liquid") else 1


def _cmd_branches(args) -> int:
    from core_grain.sweeps import branches

    mus = parse_range(args.mu)
    if np.any(mus < 0) or np.any(mus > 10):
        msg = f"--mu={args.mu!r}: mu must lie in [0, 10]"
        raise ValueError(msg)
    p = _params(args)
    tr = None
    with busy("branches", args.quiet):  # no progress hook: elapsed time
        rows = branches(p, mus)
        if args.plot:  # mu_d and mu_inf marked on the figure, as in the case (~0.3 s)
            from core_grain.transition_points import transitions

            tr = transitions(p)
    columns = ("branch", "mu", "v", "phi", "stable", "multiplier")
    if args.csv:
        with open(args.csv, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(columns)
            for o in rows:
                w.writerow(
                    [
                        o.branch,
                        f"{o.mu:.10g}",
                        f"{o.v:.10g}",
                        f"{o.phi:.10g}",
                        int(o.stable),
                        f"{o.multiplier:.10g}",
                    ]
                )
    if args.plot:
        from granflow.plotting.grain import plot_fig2, save_figure

        # the x axis spans the requested mu range, not only where branches exist
        save_figure(plot_fig2(rows, tr, p, mu_max=float(np.max(mus))), args.plot)
    counts = {b: sum(o.branch == b for o in rows) for b in (1, 2, 3, 4)}
    message = f"{len(rows)} branch points over {mus.size} values of mu (per branch: " + (
        ", ".join(str(n) for n in counts.values()) + ")"
    )
    if args.json:
        out = {
            "status": "ok",
            "message": message,
            "params": grain_params(args),
            "n_mu": int(mus.size),
            "counts": {f"branch_{b}": n for b, n in counts.items()},
            "points": [
                {
                    "branch": o.branch,
                    "mu": echo(o.mu),  # the --mu grid
                    "v": o.v,
                    "phi": o.phi,
                    "stable": bool(o.stable),
                    "multiplier": o.multiplier,
                }
                for o in rows
            ],
            "csv": args.csv,
            "plot": args.plot,
            "units": {
                "params": PARAMS_UNITS,
                "points": {"mu": DIMENSIONLESS, "v": GRAIN_VELOCITY, "phi": DIMENSIONLESS},
            },
        }
        emit_json(out, args.pretty)
    elif not args.quiet:
        where = f" to {args.csv}" if args.csv else ""
        print(f"wrote {len(rows)} branch points{where} (per branch: {counts})", file=sys.stderr)
        if args.plot:
            print(f"wrote {args.plot}", file=sys.stderr)
    return 0


def _cmd_simulate(args) -> int:
    from core_grain.integrator import simulate
    from core_grain.observables import coarse_velocity
    from core_grain.orbits import push_state

    p = GrainParams(mu=args.mu, e=args.e, f=args.f, j=args.j, lam=args.lam)
    check_simulate(args)
    x0, y0, vx0, vy0 = push_state(p, 1.0 if args.push is None else args.push)
    x0 = args.x0 if args.x0 is not None else x0
    y0 = args.y0 if args.y0 is not None else y0
    vx0 = args.vx0 if args.vx0 is not None else vx0
    vy0 = args.vy0 if args.vy0 is not None else vy0
    if not 1 <= args.samples <= 10_000_000:
        msg = f"--samples={args.samples} is out of range: must lie in [1, 1e7]"
        raise ValueError(msg)
    with TimeProgress(args.t_end, "simulate", args.quiet, unit="") as bar:

        def tick(ev) -> bool:  # called at every event; never stops the run
            bar(ev.t)
            return False

        tr = simulate(p, x0, y0, vx0, vy0, args.omega0, args.t_end, stop=tick)
    t = np.linspace(0.0, args.t_end, args.samples)
    x, y = tr.positions(t)
    modes = tr.modes(t)
    # v(t) = 1/tau(t): a root search per sample, vectorised over a chunk; 10 chunks keep the
    # bar moving without losing the vectorisation (chunks of at least 200 samples)
    chunks = np.array_split(np.arange(t.size), max(1, min(10, t.size // 200)))
    v = np.empty(t.size)
    defined = np.empty(t.size, dtype=bool)
    with StepProgress("coarse velocity", args.quiet, unit="sample") as step:
        for idx in chunks:
            part = coarse_velocity(tr, t[idx])
            v[idx], defined[idx] = part.v, part.defined
            step(int(idx[-1]) + 1, t.size)
    if args.csv:
        _write_trajectory(args.csv, t, x, y, modes, v, defined)
    if args.plot:
        from granflow.plotting.grain import plot_trajectory, save_figure

        save_figure(plot_trajectory(tr).figure, args.plot)
    summary = {
        "status": tr.status,
        "message": tr.message,
        "params": grain_params(args, "mu", "e", "f", "j", "lam"),
        "t_end": echo(args.t_end),
        "events": len(tr.events),
        "counts": tr.counts,
        "x_final": tr.final[0],
        "rtol": tr.rtol,
        "csv": args.csv,
        "units": {
            "params": {"mu": DIMENSIONLESS, **PARAMS_UNITS},
            "t_end": GRAIN_TIME,
            "x_final": GRAIN_LENGTH,
        },
    }
    if args.json:
        emit_json(summary, args.pretty)
    elif not args.quiet:
        where = f"; wrote {args.csv}" if args.csv else ""
        print(f"{tr.status}: {tr.message}; {len(tr.events)} events{where}", file=sys.stderr)
        if args.plot:
            print(f"wrote {args.plot}", file=sys.stderr)
    return 0 if tr.success else 1


T_END_MAX = 1e6
"""The longest ``grain simulate`` run (sqrt(m/(P d)) units)."""
POSITION_MAX = 1e6
"""The largest |x0|, |y0| of ``grain simulate`` (d)."""
SPEED_MAX = 1e4
"""The largest push, |vx0|, |vy0| and |omega0| of ``grain simulate`` (grain units)."""


def check_simulate(args: argparse.Namespace) -> None:
    """``grain simulate`` option checks: the duration, the push and the initial state.

    Each is finite (main's checks) and bounded; --push is refused when --x0, --y0,
    --vx0 and --vy0 are all given (it would be ignored).
    """
    from granflow.cli.checks import check_positive

    check_positive(args.t_end, "--t-end", T_END_MAX)
    if args.push is not None and not 0.0 <= args.push <= SPEED_MAX:
        msg = f"--push={args.push!r} is out of range: --push must lie in [0, {SPEED_MAX:g}]"
        raise UsageError(msg)
    bounds = {"x0": POSITION_MAX, "y0": POSITION_MAX, "vx0": SPEED_MAX, "vy0": SPEED_MAX,
              "omega0": SPEED_MAX}  # fmt: skip
    for k, hi in bounds.items():
        v = getattr(args, k)
        if v is not None and not abs(v) <= hi:
            msg = f"--{k}={v!r} is out of range: --{k} must lie in [-{hi:g}, {hi:g}]"
            raise UsageError(msg)
    overrides = [getattr(args, k) for k in ("x0", "y0", "vx0", "vy0")]
    if all(v is not None for v in overrides) and args.push is not None:
        msg = "--push is ignored when --x0, --y0, --vx0 and --vy0 are all given: drop it"
        raise UsageError(msg)


def _write_trajectory(path, t, x, y, modes, v, defined) -> None:
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["t", "x", "y", "mode", "v_coarse", "v_defined"])
        for row in zip(t, x, y, modes, v, defined, strict=True):
            w.writerow(
                [
                    f"{row[0]:.10g}",
                    f"{row[1]:.12g}",
                    f"{row[2]:.12g}",
                    int(row[3]),
                    f"{row[4]:.10g}",
                    int(row[5]),
                ]
            )


def register(sub: argparse._SubParsersAction) -> None:
    grain = sub.add_parser(
        "grain",
        help="the single grain on a bumpy line (seed figs. 1-3)",
        description="The single grain on a bumpy line (Andreotti 2007, eq. 2).",
        epilog="Examples:\n  granflow grain transitions --e 0 --f 0 --json\n"
        "  granflow grain branches --mu 0.02:0.8:100 --csv b.csv --plot fig2.png\n"
        "  granflow grain simulate --mu 0.3 --t-end 50 --csv traj.csv --plot traj.png\n",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    gsub = grain.add_subparsers(
        dest="grain_command", metavar="GRAIN_COMMAND", parser_class=type(grain)
    )
    grain.set_defaults(func=lambda _a: (grain.print_help(), 2)[1])

    t = gsub.add_parser(
        "transitions",
        help="mu_s, mu_d, mu_inf, i_d, dmu, i_inf",
        description="The transition points of the seed's fig. 3 at one (e, f).",
        epilog="Examples:\n  granflow grain transitions --e 0 --f 0 --json\n"
        "  granflow grain transitions --e 0.5 --f 0.4 --lam 1.2\n",
        formatter_class=_FMT,
    )
    _add_params(t)
    t.add_argument("--tol", type=float, default=1e-6, help="bisection tolerance on mu")
    t.add_argument(
        "--n-grains-inf",
        type=int,
        default=2000,
        help="grains per run of the bounded-motion test of mu_inf (default 2000, within "
        "3e-3 of the long-run value in a chaotic band; docs/core_grain.md)",
    )
    _add_out(t, csv=False, plot=False)
    t.set_defaults(func=_cmd_transitions)

    b = gsub.add_parser(
        "branches",
        help="the four branches of fig. 2 (CSV, plot, JSON)",
        description="Branches 1-4 of the seed's fig. 2 (v and phi against mu).",
        epilog="Examples:\n"
        "  granflow grain branches --mu 0.02:0.8:100 --csv b.csv --plot fig2.png\n"
        "  granflow grain branches --mu 0.1:0.5:9 --e 0.3 --json\n",
        formatter_class=_FMT,
    )
    _add_params(b)
    b.add_argument("--mu", required=True, help="START:STOP:COUNT")
    _add_out(b, csv="output CSV: branch,mu,v,phi,stable,multiplier", plot="figs. 2a and 2b")
    b.set_defaults(func=_cmd_branches)

    s = gsub.add_parser(
        "simulate",
        help="one trajectory (CSV, plot, JSON summary)",
        description="One trajectory of the grain (eq. 2) from a push out of the hollow.",
        epilog="Examples:\n"
        "  granflow grain simulate --mu 0.3 --t-end 50 --csv traj.csv --plot traj.png\n"
        "  granflow grain simulate --mu 0.45 --e 0.5 --t-end 200 --samples 500 --json\n",
        formatter_class=_FMT,
    )
    _add_params(s, mu=True)
    s.add_argument("--t-end", type=float, default=50.0, help="duration, sqrt(m/(P d)) units")
    s.add_argument(
        "--push",
        type=float,
        default=None,
        help="initial speed from the hollow, tangent to the next grain (default 1)",
    )
    for k in ("x0", "y0", "vx0", "vy0"):
        s.add_argument(f"--{k}", type=float, default=None, help=f"initial {k} (overrides --push)")
    s.add_argument("--omega0", type=float, default=0.0, help="initial spin")
    s.add_argument("--samples", type=int, default=2001, help="time samples written")
    _add_out(s, csv="output CSV: t,x,y,mode,v_coarse,v_defined", plot="the trajectory")
    s.set_defaults(func=_cmd_simulate)


def _add_out(p: argparse.ArgumentParser, csv: str | None = None, plot: str | None = None) -> None:
    g = p.add_argument_group("output")
    add_json_options(g)
    if csv:
        g.add_argument("--csv", metavar="FILE", help=csv)
    if plot:
        g.add_argument("--plot", metavar="FILE", help=f"figure file (.png, .svg, .pdf): {plot}")
    g.add_argument("--quiet", action="store_true", help="no progress bar and no text output")
