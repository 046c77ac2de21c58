"""``granflow grain rheology|friction|gas|spacing``: the grain-derived rheology (issue 3).

* ``rheology``: eq. (6) fitted to the steady curve (mu_d, dmu, i_d, fit quality);
* ``friction``: the seed's fig. 4a (steady curve and transients, collapse range);
* ``gas``: the seed's fig. 4b (ensemble-averaged acceleration, mu_g);
* ``spacing``: the seed's fig. 6a analogue (mu_d against mu_s over line spacings).

Registered into the ``grain`` command of :mod:`granflow.cli.grain` (listed before this
module in ``granflow.cli.COMMAND_MODULES``).
"""

from __future__ import annotations

import argparse
import copy
import csv
import math
import sys
from typing import Any

from core_grain.params import J_SEED
from granflow.cli import UsageError
from granflow.cli.grain import PARAMS_UNITS, grain_params, parse_range
from granflow.cli.output import (
    DIMENSIONLESS,
    FIT_STATUS,
    GRAIN_ACCELERATION,
    GRAIN_LENGTH,
    GRAIN_TIME,
    GRAIN_VELOCITY,
    add_json_options,
    coded_status,
    echo,
    emit_json,
)
from granflow.progress import busy, progress_bar

_V, _1 = GRAIN_VELOCITY, DIMENSIONLESS
_LAW_UNITS = {"mu_d": _1, "dmu": _1, "i_d": _V}  # eq. (6) with I = v


def rheology_json(rep, args) -> dict[str, Any]:  # type: ignore[no-untyped-def]
    """``grain rheology --json``: the fit of eq. (6), its status as a word."""
    d = rep.to_dict()
    d.pop("grain")  # the grain's parameters: echoed in params
    out = coded_status(d, FIT_STATUS)
    out["fit_fraction"] = echo(out["fit_fraction"])
    out["params"] = grain_params(args)
    out["units"] = {
        **_LAW_UNITS,
        "uncertainties": _LAW_UNITS,
        "rms": _1,
        "max_abs_residual": _1,
        "v_range": _V,
        "fit_fraction": _1,
        "mu_d_bisection": _1,
        "mu_inf": _1,
        "i_inf": _V,
        "mu_max_law": _1,
        "params": PARAMS_UNITS,
    }
    return out


def _add_grain(p: argparse.ArgumentParser, lam: bool = True) -> None:
    """--e, --f, --j and (unless the command sweeps the spacing itself) --lam."""
    p.add_argument("--e", type=float, default=0.0, help="restitution, in [0, 1] (default 0)")
    p.add_argument("--f", type=float, default=0.0, help="contact friction, >= 0 (default 0)")
    p.add_argument(
        "--j", type=float, default=J_SEED, help="moment of inertia / (m d^2) (default 1/20)"
    )
    if lam:
        p.add_argument("--lam", type=float, default=1.0, help="line spacing / d, in [1, 2)")


def _add_out(p: argparse.ArgumentParser, csv_help: str | None) -> None:
    add_json_options(p)
    if csv_help:
        p.add_argument("--csv", metavar="FILE", help=csv_help)
        p.add_argument("--plot", metavar="FILE", help="figure file (.png, .svg, .pdf)")
    p.add_argument("--quiet", action="store_true", help="no progress bar or text output")


def _bar(args, total: int, desc: str):
    return progress_bar(total, desc, args.quiet)


def _floats(text: str, name: str) -> list[float]:
    """Option check: ``text`` as a non-empty list of finite numbers (UsageError naming ``name``)."""
    try:
        vals = [float(x) for x in text.split(",") if x.strip()]
    except ValueError:
        msg = f"{name}={text!r} must be a comma-separated list of numbers, e.g. 0.15,0.3"
        raise UsageError(msg) from None
    if not vals or not all(math.isfinite(v) for v in vals):
        msg = f"{name}={text!r} must hold at least one finite number"
        raise UsageError(msg)
    return vals


def _cmd_rheology(args) -> int:
    from continuum.laws.from_grain import exponential_law_from_grain
    from core_grain.transition_points import check_spacing

    check_spacing(args.lam)

    with busy("steady curve and fit", args.quiet):
        law, rep = exponential_law_from_grain(
            args.e, args.f, args.j, args.lam, n_mu=args.n_mu, fit_fraction=args.fit_fraction
        )
    out = rheology_json(rep, args)
    if args.json:
        emit_json(out, args.pretty)
    elif not args.quiet:
        u = out["uncertainties"]
        print(f"mu_d  {law.mu_d:.6f} +- {u['mu_d']:.2g}  (bisection {rep.mu_d_bisection:.6f})")
        print(f"dmu   {law.dmu:.6f} +- {u['dmu']:.2g}")
        print(f"i_d   {law.i_d:.6f} +- {u['i_d']:.2g}")
        print(
            f"rms   {out['rms']:.2g} over {out['n_points']} steady states, v in "
            f"[{out['v_range'][0]:.3g}, {out['v_range'][1]:.3g}]"
        )
        print(f"status {out['status']}: {rep.message}")
    return 0 if rep.status == 0 else 1


def friction_steady_curve(args: argparse.Namespace) -> Any:
    """The grain's steady curve mu(v); RuntimeError if it did not converge."""
    from core_grain.friction import steady_curve

    with busy("steady curve", args.quiet):
        curve = steady_curve(args.e, args.f, args.j, args.lam, n_mu=args.n_mu)
    if curve.status != "converged":
        msg = f"no steady curve: {curve.message}"
        raise RuntimeError(msg)
    return curve


def friction_transients(args: argparse.Namespace, mus: list[float], pushes: list[float]) -> Any:
    """One transient v(t) per (mu, push): the grain pushed out of its hollow at each mu."""
    from core_grain.friction import transients

    with _bar(args, len(mus) * len(pushes), "transients") as bar:
        return transients(
            args.e,
            args.f,
            args.j,
            args.lam,
            mus=mus,
            pushes=pushes,
            t_end=args.t_end,
            dt=args.dt,
            progress=lambda k, n: bar.update(1),
        )


def write_friction_csv(path: str, curve: Any, runs: Any) -> None:
    """``friction --csv``: kind,mu,push,t,v,mu_I; the steady rows, then the transients'."""
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["kind", "mu", "push", "t", "v", "mu_I"])
        for m, v in zip(curve.mu, curve.v, strict=True):
            w.writerow(["steady", f"{m:.10g}", "", "", f"{v:.10g}", f"{m:.10g}"])
        for r in runs:
            for t, v, mi in zip(r.t, r.v, r.mu_i, strict=True):
                w.writerow(["transient", r.mu, r.push, f"{t:.6g}", f"{v:.10g}", f"{mi:.10g}"])


def plot_friction(args: argparse.Namespace, curve: Any, runs: Any, coll: Any) -> None:
    """``friction --plot``: fig. 4a, with eq. (6) fitted to the steady curve."""
    from continuum.laws.from_grain import exponential_law_from_grain
    from granflow.plotting.grain_rheology import save_friction

    law, _rep = exponential_law_from_grain(args.e, args.f, args.j, args.lam, curve=curve)
    save_friction(curve, runs, args.plot, coll, law)


FRICTION_UNITS: dict[str, Any] = {
    "params": PARAMS_UNITS,
    "steady": {"mu_d": _1, "mu_inf": _1, "i_inf": _V, "v_range": _V},
    "transients": {"mu": _1, "push": _V},
    "collapse": {"tol": _1, "v_lo": _V, "v_hi": _V, "max_deviation": _1},
    "t_end": GRAIN_TIME,
    "dt": GRAIN_TIME,
}
"""The ``units`` block of ``grain friction --json`` (docs/cli.md)."""


def friction_json(curve: Any, runs: Any, coll: Any, args: argparse.Namespace) -> dict[str, Any]:
    """``grain friction --json``: the collapse verdict, the steady curve and the transients."""
    return {
        "status": coll.status,  # the command's verdict: do the transients collapse?
        "message": coll.message,
        "params": grain_params(args),
        "steady": {
            "mu_d": curve.mu_d,
            "mu_inf": curve.mu_inf,
            "i_inf": curve.i_inf,
            "v_range": list(curve.v_range),
            "points": len(curve.v),
            "status": curve.status,
            "message": curve.message,
        },
        "transients": [
            {
                "mu": echo(r.mu),
                "push": echo(r.push),
                "points": len(r.t),
                "status": r.status,
                "message": r.message,
            }
            for r in runs
        ],
        "collapse": {
            "tol": echo(coll.tol),
            "quantile": coll.quantile,
            "v_lo": coll.v_lo,
            "v_hi": coll.v_hi,
            "max_deviation": coll.max_deviation,
            "status": coll.status,
            "message": coll.message,
        },
        "t_end": echo(args.t_end),
        "dt": echo(args.dt),
        "units": copy.deepcopy(FRICTION_UNITS),
    }


def check_friction(args: argparse.Namespace, mus: list[float], pushes: list[float]) -> None:
    """``grain friction`` option checks, before anything is computed.

    Every --mus in [0, 10], every --pushes > 0, --t-end in (0, 1e5], --dt in (0, --t-end],
    --tol in (0, 1], --lam a spacing the transitions can be searched at.
    """
    from core_grain.transition_points import check_spacing
    from granflow.cli.checks import check_positive

    bad = [m for m in mus if not 0.0 <= m <= 10.0]
    if bad:
        msg = f"--mus={args.mus!r}: mu={bad[0]:g} is out of range: each mu must lie in [0, 10]"
        raise UsageError(msg)
    bad = [v for v in pushes if not v > 0.0]
    if bad:
        msg = f"--pushes={args.pushes!r}: push={bad[0]:g} is out of range: each must be > 0"
        raise UsageError(msg)
    check_positive(args.t_end, "--t-end", 1e5)
    check_positive(args.dt, "--dt", args.t_end)
    check_positive(args.tol, "--tol", 1.0)  # a tolerance on mu_I: beyond 1 all collapses
    check_spacing(args.lam)


def _cmd_friction(args: argparse.Namespace) -> int:
    """``granflow grain friction``: the seed's fig. 4a, and do the transients collapse?

    Check the options, compute the steady curve, the transients and their collapse onto
    it, write (CSV, plot), then print (JSON, or the verdict on stderr). Exit 1 if the
    transients do not collapse.
    """
    from core_grain.friction import collapse

    mus = _floats(args.mus, "--mus")
    pushes = _floats(args.pushes, "--pushes")
    check_friction(args, mus, pushes)
    curve = friction_steady_curve(args)
    runs = friction_transients(args, mus, pushes)
    coll = collapse(runs, curve, tol=args.tol)
    if args.csv:
        write_friction_csv(args.csv, curve, runs)
    if args.plot:
        plot_friction(args, curve, runs, coll)
    if args.json:
        emit_json(friction_json(curve, runs, coll, args), args.pretty)
    elif not args.quiet:
        print(coll.message, file=sys.stderr)
    return 0 if coll.status == "converged" else 1


def gas_json(sw, args) -> dict[str, Any]:  # type: ignore[no-untyped-def]
    """``grain gas --json``: mu_g and the ensemble averages, the grain in ``params``."""
    out = {k: v for k, v in sw.as_dict().items() if k not in ("e", "f", "j", "lam")}
    for k in ("ensemble", "seed", "n_collisions", "v0", "v_exit", "v_max", "n_skip"):
        out[k] = echo(out[k])
    for q in out["points"]:
        q["mu"] = echo(q["mu"])  # the --mu grid
    out["params"] = grain_params(args)
    out["units"] = {
        "v0": _V,
        "v_exit": _V,
        "v_max": _V,
        "mu_g": _1,
        "mu_g_err": _1,
        "slope": _1,
        "slope_err": _1,
        "mu_g_free": _1,
        "mu_g_free_err": _1,
        "points": {
            "mu": _1,
            "mean": GRAIN_ACCELERATION,
            "sem": GRAIN_ACCELERATION,
            "gas_fraction": _1,
            "v_end_median": _V,
        },
        "params": PARAMS_UNITS,
    }
    return out


def spacing_json(sw, args) -> dict[str, Any]:  # type: ignore[no-untyped-def]
    """``grain spacing --json``: mu_d / mu_s over the spacings, each point with its message."""
    out = {k: v for k, v in sw.as_dict().items() if k not in ("e", "f", "j")}
    out["points"] = [
        {
            "lam": echo(q.lam),  # the --lams grid
            "mu_s": q.mu_s,
            "mu_d": q.mu_d,
            "ratio": q.ratio,
            "status": q.status,
            "message": q.message,
        }
        for q in sw.points
    ]
    out["params"] = grain_params(args, "e", "f", "j")
    units = {k: _1 for k in ("kappa", "kappa_std", "kappa_min", "kappa_max", "spread")}
    out["units"] = {
        **units,
        "points": {"lam": GRAIN_LENGTH, "mu_s": _1, "mu_d": _1, "ratio": _1},
        "params": {k: PARAMS_UNITS[k] for k in ("e", "f", "j")},
    }
    return out


def _cmd_gas(args) -> int:
    from core_grain.gas import gas_sweep

    mus = parse_range(args.mu)
    if (mus < 0).any() or (mus > 10).any():
        msg = f"--mu={args.mu!r}: mu must lie in [0, 10]"
        raise ValueError(msg)
    with _bar(args, len(mus) * args.ensemble, "gas runs") as bar:
        sw = gas_sweep(
            args.e,
            args.f,
            mus,
            args.ensemble,
            args.seed,
            j=args.j,
            lam=args.lam,
            n_collisions=args.n_collisions,
            v0=(args.v0_min, args.v0_max),
            v_exit=args.v_exit,
            v_max=args.v_max,
            n_skip=args.n_skip,
            progress=lambda k, n: bar.update(1),
        )
    if args.csv:
        with open(args.csv, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(
                [
                    "mu",
                    "mean_dvdt",
                    "sem",
                    "n",
                    "n_failed",
                    "gas_fraction",
                    "v_end_median",
                    "used_in_fit",
                ]
            )
            for q in sw.points:
                w.writerow(
                    [
                        f"{q.mu:.10g}",
                        f"{q.mean:.10g}",
                        f"{q.sem:.10g}",
                        q.n,
                        q.n_failed,
                        f"{q.gas_fraction:.6g}",
                        f"{q.v_end_median:.6g}",
                        int(q.used_in_fit),
                    ]
                )
    if args.plot:
        from granflow.plotting.grain_rheology import save_gas

        save_gas(sw, args.plot)
    if args.json:
        emit_json(gas_json(sw, args), args.pretty)
    elif not args.quiet:
        print(
            f"mu_g = {sw.mu_g:.4f} +- {sw.mu_g_err:.4f} (slope-1 fit); free slope "
            f"{sw.slope:.3f} +- {sw.slope_err:.3f}; {sw.message}",
            file=sys.stderr,
        )
    return 0 if sw.status == "converged" else 1


def _cmd_spacing(args) -> int:
    from core_grain.spacing import spacing_sweep

    lams = parse_range(args.lams, "--lams")
    with _bar(args, len(lams), "spacings") as bar:
        sw = spacing_sweep(
            args.e, args.f, lams, j=args.j, tol_mu=args.tol, progress=lambda k, n: bar.update(1)
        )
    if args.csv:
        with open(args.csv, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(["lam", "mu_s", "mu_d", "ratio", "status"])
            for q in sw.points:
                w.writerow(
                    [
                        f"{q.lam:.10g}",
                        f"{q.mu_s:.10g}",
                        f"{q.mu_d:.10g}",
                        f"{q.ratio:.10g}",
                        q.status,
                    ]
                )
    if args.plot:
        from granflow.plotting.grain_rheology import save_spacing

        save_spacing([sw], args.plot)
    if args.json:
        emit_json(spacing_json(sw, args), args.pretty)
    elif not args.quiet:
        print(sw.message, file=sys.stderr)
    return 0 if sw.status == "converged" else 1


def register(sub: argparse._SubParsersAction) -> None:
    grain = sub.choices.get("grain")
    if grain is None:  # pragma: no cover - a misordered COMMAND_MODULES
        msg = "granflow.cli.grain must be registered before granflow.cli.grain_rheology"
        raise RuntimeError(msg)
    gsub = next(a for a in grain._actions if isinstance(a, argparse._SubParsersAction))
    fmt = argparse.RawDescriptionHelpFormatter

    r = gsub.add_parser(
        "rheology",
        help="eq. (6) fitted to the steady curve: mu_d, dmu, i_d",
        description="Fit mu_I(I) = mu_d + dmu exp(-I_d/I) to the grain's steady curve (I = v).",
        epilog="Example:\n  granflow grain rheology --e 0 --f 0 --json\n",
        formatter_class=fmt,
    )
    _add_grain(r)
    r.add_argument("--n-mu", type=int, default=40, help="steady states computed (default 40)")
    r.add_argument(
        "--fit-fraction",
        type=float,
        default=0.75,
        help="fit mu_d < mu <= mu_d + F (mu_inf - mu_d) (default 0.75)",
    )
    _add_out(r, None)
    r.set_defaults(func=_cmd_rheology)

    fr = gsub.add_parser(
        "friction",
        help="fig. 4a: steady curve and transients mu_I = mu - dv/dt",
        description="Effective friction mu_I = mu - dv/dt against v (seed fig. 4a).",
        epilog="Example:\n  granflow grain friction --e 0 --f 0 --csv f.csv --plot fig4a.png\n",
        formatter_class=fmt,
    )
    _add_grain(fr)
    fr.add_argument("--mus", default="0.15,0.30,0.45", help="shear stresses of the transients")
    fr.add_argument(
        "--pushes",
        default="0.3,0.6,1.0,1.5,2.0",
        help="initial push speeds out of the hollow (d sqrt(P d/m))",
    )
    fr.add_argument("--t-end", type=float, default=30.0, help="run duration (default 30)")
    fr.add_argument("--dt", type=float, default=0.05, help="sampling of v(t) (default 0.05)")
    fr.add_argument("--n-mu", type=int, default=40, help="steady states computed (default 40)")
    fr.add_argument(
        "--tol", type=float, default=0.03, help="collapse tolerance on mu_I (default 0.03)"
    )
    _add_out(fr, "CSV: kind,mu,push,t,v,mu_I (steady rows, then transient rows)")
    fr.set_defaults(func=_cmd_friction)

    g = gsub.add_parser(
        "gas",
        help="fig. 4b: ensemble-averaged acceleration in the gas, mu_g",
        description="Ensemble average of dv/dt in the gaseous regime (seed fig. 4b).",
        epilog="Example:\n  granflow grain gas --e 0 --f 0 --mu 0.3:1.0:8 --ensemble 200 --seed 1 "
        "--csv g.csv --plot fig4b.png\n",
        formatter_class=fmt,
    )
    _add_grain(g)
    g.add_argument("--mu", required=True, help="START:STOP:COUNT")
    g.add_argument("--ensemble", type=int, default=100, help="initial conditions per mu")
    g.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    g.add_argument("--n-collisions", type=int, default=200, help="collisions per run")
    g.add_argument("--v0-min", type=float, default=3.0, help="lowest initial speed (default 3)")
    g.add_argument("--v0-max", type=float, default=6.0, help="highest initial speed (default 6)")
    g.add_argument(
        "--v-exit",
        type=float,
        default=1.0,
        help="a run ends at a collision it arrives at below this speed (back to the liquid)",
    )
    g.add_argument(
        "--v-max",
        type=float,
        default=100.0,
        help="a run ends at a collision it arrives at above this speed (escaped)",
    )
    g.add_argument(
        "--n-skip",
        type=int,
        default=1,
        help="collisions skipped before each run's window (default 1; 0: from the start)",
    )
    _add_out(g, "CSV: mu,mean_dvdt,sem,n,n_failed,gas_fraction,v_end_median,used_in_fit")
    g.set_defaults(func=_cmd_gas)

    s = gsub.add_parser(
        "spacing",
        help="fig. 6a: mu_d against mu_s over line spacings",
        description="mu_s(lam) and mu_d(lam) at fixed e, f; is mu_d proportional to mu_s?",
        epilog="Example:\n  granflow grain spacing --lams 1:1.9:10 --csv s.csv --plot fig6a.png\n",
        formatter_class=fmt,
    )
    _add_grain(s, lam=False)  # the spacings are --lams
    s.add_argument("--lams", default="1:1.9:10", help="START:STOP:COUNT in [1, 1.99]")
    s.add_argument("--tol", type=float, default=1e-6, help="bisection tolerance on mu_d")
    _add_out(s, "CSV: lam,mu_s,mu_d,ratio,status")
    s.set_defaults(func=_cmd_spacing)
