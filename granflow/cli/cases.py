"""``granflow case list|show|run`` and ``granflow run FILE.toml``: the cases of ``cases/``.

See :mod:`granflow.case_runner` for the case layout and the parameter layering.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from granflow import case_runner as cr
from granflow.cli.output import add_json_options, echo, emit_json
from granflow.progress import StepProgress

_EXAMPLES = """\
Examples:
  granflow case list
  granflow case show phase_diagram
  granflow case run                      # the default case, phase_diagram
  granflow case run transitions_fig3 --fast --out /tmp/fig3
  granflow case run phase_diagram --set e=0.3 --set n_mu=40
  granflow run my_case.toml              # a case.toml with case = "phase_diagram"
"""


def _add_run_options(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--out",
        metavar="DIR",
        help=f"output directory (default: ./{cr.DEFAULT_OUT}/NAME)",
    )
    p.add_argument(
        "--set",
        metavar="KEY=VALUE",
        action="append",
        default=[],
        dest="sets",
        help="override one parameter (TOML value: 0.3, 40, true, [0.1, 0.4]); repeatable",
    )
    p.add_argument(
        "--fast", action="store_true", help="reduced resolution (the case's [fast] table)"
    )
    p.add_argument(
        "--format",
        choices=cr.FIG_FORMATS,
        default="png",
        dest="fig_format",
        help="figure format (default: png; svg and pdf are vector)",
    )
    add_json_options(p, help="print one JSON object (the record of run.json, with outdir)")
    p.add_argument("--quiet", action="store_true", help="no progress bar, print nothing but errors")


def _add_listing_options(p: argparse.ArgumentParser) -> None:
    add_json_options(p)
    p.add_argument(
        "--quiet", action="store_true", help="no text output (--json still prints its object)"
    )


def register(sub: argparse._SubParsersAction) -> None:
    case = sub.add_parser(
        "case",
        help="list, show and run the teaching cases (cases/)",
        description="The cases of cases/: each a case.toml, a run.py and a README.",
        epilog=_EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    csub = case.add_subparsers(dest="case_command", metavar="CASE_COMMAND")
    fmt = argparse.RawDescriptionHelpFormatter
    ls = csub.add_parser(
        "list",
        help="the cases with one-line summaries",
        epilog="Examples:\n  granflow case list\n  granflow case list --json\n",
        formatter_class=fmt,
    )
    _add_listing_options(ls)
    ls.set_defaults(func=_list)
    show = csub.add_parser(
        "show",
        help="a case's parameters, units, defaults and ranges",
        epilog="Examples:\n  granflow case show phase_diagram\n"
        "  granflow case show plane_shear --json\n"
        "  granflow case show NAME --quiet     # exit status 0 if the case exists, else 2\n",
        formatter_class=fmt,
    )
    show.add_argument("name", metavar="NAME")
    _add_listing_options(show)
    show.set_defaults(func=_show)
    run = csub.add_parser(
        "run",
        help="run a case into DIR (CSV, PNG figures, run.json)",
        epilog=_EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    run.add_argument(
        "name", metavar="NAME", nargs="?", default=cr.DEFAULT_CASE, help="default: %(default)s"
    )
    _add_run_options(run)
    run.set_defaults(func=_run_named)
    case.set_defaults(func=lambda _a: case.print_help() or 2)

    file_run = sub.add_parser(
        "run",
        help='run your own case file (a case.toml with case = "NAME")',
        epilog=_EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    file_run.add_argument("file", metavar="FILE.toml")
    _add_run_options(file_run)
    file_run.set_defaults(func=_run_file)


def _list(args: argparse.Namespace) -> int:
    cases = cr.discover()
    if args.json:
        rows = [{"name": c.name, "summary": c.summary, "path": str(c.path)} for c in cases]
        message = f"{len(rows)} cases"
        emit_json({"status": "ok", "message": message, "cases": rows}, args.pretty)
        return 0
    if args.quiet:
        return 0
    width = max((len(c.name) for c in cases), default=4)
    for c in cases:
        print(f"{c.name:<{width}}  {c.summary}")
    return 0


def _show(args: argparse.Namespace) -> int:
    case = cr.get_case(args.name)
    defaults, fast = case.defaults(False), case.defaults(True)
    rows = [
        {
            "name": k,
            "default": echo(defaults.get(k)),
            "fast": echo(fast.get(k)),
            "unit": p.unit,
            "allowed": p.allowed(),
            "help": p.help,
        }
        for k, p in case.parameters.items()
    ]
    if args.json:
        out = {
            "status": "ok",
            "message": f"case {case.name}: {len(rows)} parameters",
            "case": case.name,
            "summary": case.summary,
            "parameters": rows,
        }
        emit_json(out, args.pretty)
        return 0
    if args.quiet:
        return 0
    print(f"{case.name}: {case.summary}\n  {case.path}")
    print("  name = default (fast: value with --fast)  [unit; 1 = dimensionless]  meaning\n")
    for r in rows:
        fast_txt = f" (fast: {r['fast']})" if r["fast"] != r["default"] else ""
        print(
            f"  {r['name']} = {r['default']}{fast_txt}  [{r['unit']}]  {r['help']}; {r['allowed']}"
        )
    return 0


def _execute(
    case: cr.Case, params: dict, args: argparse.Namespace, source: str, default_name: str
) -> int:
    outdir = Path(args.out) if args.out else cr.DEFAULT_OUT / default_name
    cr.check_format(case, args.fig_format)
    if not args.quiet and not args.json:
        print(f"running case {case.name} ({'fast' if args.fast else 'full'} resolution) ...")
    with StepProgress(case.name, args.quiet) as progress:
        res = cr.run_case(
            case,
            params,
            outdir,
            fast=args.fast,
            progress=progress,
            source=source,
            fig_format=args.fig_format,
        )
    if args.json:
        emit_json({**res.record, "outdir": str(res.outdir)}, args.pretty)
    elif not args.quiet:
        print(f"{res.case}: {res.status} in {res.wall_time:.1f} s: {res.message}")
        print(f"output in {res.outdir}/")
        for p in res.figures:
            print(f"  figure: {p}")
        data = [p for p in res.files if p.suffix == ".csv"]
        if data:
            print(f"  data:   {', '.join(p.name for p in data)}; record: run.json")
    if res.status != "ok":
        print(f"granflow: computation failed: {res.message}", file=sys.stderr)
        return 1
    return 0


def _run_named(args: argparse.Namespace) -> int:
    case = cr.get_case(args.name)
    sets = cr.parse_set(args.sets)
    params = cr.resolve(case, fast=args.fast, sets=sets)
    return _execute(case, params, args, str(case.path / cr.CASE_FILE), case.name)


def _run_file(args: argparse.Namespace) -> int:
    path = Path(args.file)
    case, cfg = cr.load_user_file(path)
    sets = cr.parse_set(args.sets)
    params = cr.resolve(case, fast=args.fast, user=cfg, user_source=str(path), sets=sets)
    return _execute(case, params, args, str(path), path.stem)
