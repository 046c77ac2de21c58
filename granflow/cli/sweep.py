"""``granflow sweep``: run a TOML grid of grain-model or continuum computations.

Examples::

    # all cores, results in liquid_branch.sweep/ (in the working directory)
    granflow sweep docs/sweep_examples/liquid_branch.toml
    granflow sweep docs/sweep_examples/liquid_branch.toml --workers 2 --resume   # after a kill
    granflow sweep docs/sweep_examples/liquid_branch.toml --scheduler tcp://HOST:8786   # Dask
    granflow sweep docs/sweep_examples/liquid_branch.toml --status   # done/failed/pending
    granflow sweep --list                          # computations and their parameters

Exit status: 0 when every point has a record (some may have failed: see the
summary and the ``status`` variable), 1 when points are left pending, 2 for bad
input (unknown keys, a sweep directory holding another sweep, ...).
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from granflow.cli import UsageError
from granflow.cli.checks import check_count
from granflow.cli.output import add_json_options, emit_json
from granflow.sweep.grid import MAX_POINTS

MAX_WORKERS = 1024
"""The most local worker processes ``--workers`` starts."""

if TYPE_CHECKING:
    from granflow.sweep.grid import SweepSpec


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "sweep",
        help="run a TOML grid of computations on local processes or a Dask cluster",
        description=(
            "Run every point of the grid in FILE.toml (computation, [fixed] parameters, "
            "swept [axes]) and store one record per point in OUT (default: NAME.sweep/ in "
            "the current directory for NAME.toml), "
            "assembled into OUT/results.nc (netCDF-4, xarray). See docs/sweeps.md."
        ),
        epilog="Examples:" + __doc__.split("Exit status")[0].split("Examples::")[1],
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("file", nargs="?", metavar="FILE.toml", help="the sweep file")
    p.add_argument(
        "--workers",
        type=int,
        metavar="N",
        help="local worker processes (default: one per core; 0: serially in this process)",
    )
    p.add_argument(
        "--scheduler",
        metavar="ADDR",
        help="run on the Dask cluster of this scheduler (e.g. tcp://host:8786)",
    )
    p.add_argument(
        "--resume", action="store_true", help="continue the sweep in OUT; finished points stay"
    )
    p.add_argument(
        "--retry-failed",
        action="store_true",
        help="with --resume: also recompute points recorded as failed, error or crashed",
    )
    p.add_argument(
        "--out", metavar="PATH", help="sweep directory (default: ./NAME.sweep for NAME.toml)"
    )
    p.add_argument(
        "--grid-limit",
        type=int,
        default=MAX_POINTS,
        metavar="N",
        help=f"refuse a grid of more than N points (default {MAX_POINTS}; raise it on purpose "
        "for a larger sweep)",
    )
    add_json_options(p, help="print one JSON summary object to stdout (one line)")
    p.add_argument("--quiet", action="store_true", help="no progress bar and no text output")
    p.add_argument(
        "--list", action="store_true", help="list the computations and their parameters, then exit"
    )
    p.add_argument(
        "--status",
        action="store_true",
        help="count the points of OUT by status (also while a sweep runs) and exit",
    )
    p.set_defaults(func=run)


def _list(as_json: bool, quiet: bool = False, pretty: bool = False) -> int:
    from granflow.sweep.tasks import REGISTRY

    if as_json:
        # lists of named entries: a computation's name ("grain.liquid_state") is no key
        rows = [
            {
                "name": name,
                "summary": c.summary,
                "parameters": [
                    {
                        "name": p.name,
                        "kind": p.kind,
                        "required": p.required,
                        "default": p.default,
                        "doc": p.doc,
                        "choices": p.choices,
                    }
                    for p in c.params
                ],
            }
            for name, c in REGISTRY.items()
        ]
        message = f"{len(rows)} computations"
        emit_json({"status": "ok", "message": message, "computations": rows}, pretty)
        return 0
    if quiet:
        return 0
    for name, c in REGISTRY.items():
        print(f"{name}: {c.summary}")
        for p in c.params:
            default = "required" if p.required else f"default {p.default!r}"
            if isinstance(p.default, float) and math.isnan(p.default):
                default = "no default"
            extra = f", one of {list(p.choices)}" if p.choices else ""
            print(f"  {p.name} ({p.kind}, {default}{extra}): {p.doc}")
    return 0


def _status(
    spec: SweepSpec, out: Path, as_json: bool, quiet: bool = False, pretty: bool = False
) -> int:
    """Counts by status from the records alone; nothing is computed or written."""
    import json

    from granflow.sweep.store import SweepStore

    spec_file = out / "spec.json"
    if not spec_file.is_file():
        where = "does not exist" if not out.exists() else "holds no sweep yet (no spec.json)"
        msg = f"out={str(out)!r} {where}"
        raise UsageError(msg)
    try:
        fingerprint = json.loads(spec_file.read_text()).get("fingerprint")
    except (ValueError, AttributeError) as exc:
        msg = f"{spec_file}: not a sweep's spec.json ({exc})"
        raise UsageError(msg) from None
    if fingerprint != spec.fingerprint():
        msg = f"out={str(out)!r} holds a different sweep than {spec.computation} of this file"
        raise UsageError(msg)
    # read only: a running sweep owns the folder (its records appear one by one, atomically)
    good, bad = SweepStore(out, spec, resume=True, readonly=True).scan()
    values = [r["status"] for r in good.values()]
    counts = {k: values.count(k) for k in ("ok", "failed", "error", "crashed")}
    counts["pending"] = spec.size - len(good)  # an unsound record counts as pending
    counts["unsound"] = len(bad)
    if as_json:
        done = spec.size - counts["pending"]
        status = "complete" if counts["pending"] == 0 else "incomplete"  # as the run's summary
        message = f"{done}/{spec.size} points done ({counts['failed']} failed)"
        if bad:
            message += f"; {len(bad)} unsound record(s), recomputed by --resume"
        obj = {"status": status, "message": message, "out": str(out), "points": spec.size}
        unsound = [{"file": str(f), "reason": why} for f, why in bad]
        emit_json({**obj, **counts, "unsound_records": unsound}, pretty)
    elif not quiet:
        print(f"{out}: {spec.size} points; " + ", ".join(f"{k} {v}" for k, v in counts.items()))
        for f, why in bad:
            print(f"  unsound record {f}: {why}")
    return 0 if counts["pending"] == 0 else 1


def _check_options(args: argparse.Namespace) -> None:
    """UsageError for options that exclude each other or that the mode ignores."""
    running = {
        "--workers": args.workers is not None,
        "--scheduler": args.scheduler is not None,
        "--resume": args.resume,
        "--retry-failed": args.retry_failed,
    }
    if args.list:
        stray = [k for k, v in {**running, "--status": args.status, "--out": args.out is not None,
                                "FILE.toml": args.file is not None}.items() if v]  # fmt: skip
        if stray:
            msg = f"--list lists the computations only: {', '.join(stray)} would be ignored"
            raise UsageError(msg)
        return
    if args.file is None:
        msg = "sweep needs FILE.toml (or --list)"
        raise UsageError(msg)
    if args.status:
        stray = [k for k, v in running.items() if v]
        if stray:
            msg = f"--status only counts the records: {', '.join(stray)} would be ignored"
            raise UsageError(msg)
    if args.scheduler is not None and args.workers is not None:
        msg = "--workers and --scheduler exclude each other (the cluster has its own workers)"
        raise UsageError(msg)
    if args.retry_failed and not args.resume:
        msg = "--retry-failed needs --resume"
        raise UsageError(msg)
    if args.workers is not None:
        check_count(args.workers, "--workers", 0, MAX_WORKERS)
    check_count(args.grid_limit, "--grid-limit", 1, 10**12)


def run(args: argparse.Namespace) -> int:
    from granflow.sweep.grid import load_sweep
    from granflow.sweep.runner import run_sweep

    _check_options(args)
    if args.list:
        return _list(args.json, args.quiet, args.pretty)
    path = Path(args.file)
    spec = load_sweep(path, max_points=args.grid_limit)
    out = Path(args.out) if args.out else Path(path.stem + ".sweep")  # in the working dir
    if args.status:
        return _status(spec, out, args.json, args.quiet, args.pretty)
    summary = run_sweep(
        spec,
        out,
        workers=args.workers,
        scheduler=args.scheduler,
        resume=args.resume,
        retry_failed=args.retry_failed,
        quiet=args.quiet,
    )
    if not args.quiet:
        for r in summary.rejected:  # one line each, on stderr: the stores's faults
            print(
                f"granflow: warning: moved {r['file']} aside to {r['moved_to']}: {r['reason']}",
                file=sys.stderr,
            )
    if args.json:
        emit_json({**summary.as_dict(), "units": {"elapsed_s": "s"}}, args.pretty)
    elif not args.quiet:
        print(f"{spec.computation}: {summary.message}")
        print(
            f"ok {summary.ok}, failed {summary.failed}, error {summary.error}, "
            f"crashed {summary.crashed}, pending {summary.pending}; "
            f"{summary.elapsed_s:.2f} s on {summary.executor}"
        )
        print(f"results: {summary.netcdf}")
    return 0 if summary.status == "complete" else 1
