"""The ``granflow`` command line: one parser, subcommands registered by modules.

Each module in :data:`COMMAND_MODULES` exposes ``register(subparsers)``, which adds
its subcommands and sets ``func`` on them. ``func(args)`` returns an exit status.

Exit status: 0 success, 1 a computation failed (the reason is printed),
2 bad usage or input (one line, never a traceback).
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

COMMAND_MODULES: tuple[str, ...] = (
    "granflow.cli.grain",
    "granflow.cli.grain_rheology",
    "granflow.cli.fit",
    "granflow.cli.flows",
    "granflow.cli.fronts",
    "granflow.cli.cases",
    "granflow.cli.transient",
    "granflow.cli.sweep",
)


class UsageError(ValueError):
    """Bad command-line input; reported in one line with exit status 2."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, exit status 2
        self.exit(2, f"{self.prog}: error: {message}\n")


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("granflow")
    except PackageNotFoundError:
        return "unknown"


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="granflow",
        description=(
            "From a single grain on a bumpy line to granular rheology and flows "
            "(Andreotti 2007, EPL 79, 34001)."
        ),
        epilog="Examples:\n  granflow grain transitions --e 0 --f 0 --json\n",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"granflow {_version()}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``granflow`` console script."""
    parser = build_parser()
    args = parser.parse_args(argv)
    func = getattr(args, "func", None)
    if func is None:
        parser.print_help()
        return 2
    try:
        return int(func(args) or 0)
    except (UsageError, ValueError, FileNotFoundError, KeyError) as exc:
        msg = exc.args[0] if exc.args else exc
        print(f"granflow: error: {msg}", file=sys.stderr)
        return 2
    except (RuntimeError, ArithmeticError) as exc:
        print(f"granflow: computation failed: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("granflow: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # e.g. `granflow ... | head`: stop quietly, as Unix tools do
        import os

        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 141


if __name__ == "__main__":
    sys.exit(main())
