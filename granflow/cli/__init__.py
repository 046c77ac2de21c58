"""The ``granflow`` command line: one parser, subcommands registered by modules.

Each module in :data:`COMMAND_MODULES` exposes ``register(subparsers)``, which adds
its subcommands and sets ``func`` on them. ``func(args)`` returns an exit status.

Exit status: 0 success, 1 a computation failed or its result is flagged (the reason is
printed), 2 bad usage or input (one line, never a traceback). :func:`main` is the one
place that turns an exception into that line (:func:`error_line`); an unexpected one
becomes a one-line "internal error" with a hint to rerun with ``--debug``, which lets the
traceback through. Before a command runs, :mod:`granflow.cli.checks` refuses what no
command accepts: a non-finite number, a negative count, an output path that cannot be
written and an input file that cannot be read.
"""

from __future__ import annotations

import argparse
import importlib
import os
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


DEBUG_FLAG = "--debug"
DEBUG_ENV = "GRANFLOW_DEBUG"
_HINT = f"rerun with {DEBUG_FLAG} for the traceback"


def one_line(text: object) -> str:
    """``text`` on one line: every run of whitespace (newlines too) becomes one space."""
    return " ".join(str(text).split())


def _os_error(exc: OSError) -> str:
    """An OSError as 'PATH: reason', the path(s) it names first."""
    paths = [repr(str(p)) for p in (exc.filename, exc.filename2) if p is not None]
    reason = exc.strerror or (exc.args[0] if exc.args else type(exc).__name__)
    return f"{' -> '.join(paths)}: {reason}" if paths else str(reason)


_PATH_ERRORS = (
    FileNotFoundError,
    FileExistsError,
    IsADirectoryError,
    NotADirectoryError,
    PermissionError,
)


def error_line(exc: BaseException) -> tuple[int, str]:
    """(exit status, the one line for stderr) of an exception escaping a command.

    Bad input (ValueError, KeyError, an OSError naming a path) is exit 2; a
    computation that failed (RuntimeError, ArithmeticError, MemoryError, an OSError of no
    path) exit 1; anything else is an internal error, exit 1, with the --debug hint.
    """
    if isinstance(exc, UnicodeDecodeError):  # a reader that did not name its file
        return 2, f"granflow: error: a file is not UTF-8 text ({one_line(exc.reason)})"
    if isinstance(exc, ValueError | KeyError):
        msg = exc.args[0] if exc.args else type(exc).__name__
        return 2, f"granflow: error: {one_line(msg)}"
    if isinstance(exc, OSError) and (exc.filename is not None or isinstance(exc, _PATH_ERRORS)):
        return 2, f"granflow: error: {one_line(_os_error(exc))}"
    if isinstance(exc, MemoryError):
        return 1, f"granflow: computation failed: out of memory ({one_line(exc) or 'MemoryError'})"
    if isinstance(exc, RuntimeError | ArithmeticError | OSError):
        text = _os_error(exc) if isinstance(exc, OSError) else exc
        return 1, f"granflow: computation failed: {one_line(text)}"
    name = type(exc).__name__
    return 1, f"granflow: internal error: {name}: {one_line(exc)} ({_HINT})"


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
    parser.add_argument(
        DEBUG_FLAG,
        action="store_true",
        help="let an unexpected error through with its traceback (also after the command, "
        f"or with {DEBUG_ENV}=1)",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``granflow`` console script.

    ``--debug`` may stand anywhere in ``argv``; it is taken out before parsing.
    """
    argv = list(sys.argv[1:] if argv is None else argv)
    debug = DEBUG_FLAG in argv or os.environ.get(DEBUG_ENV, "") not in ("", "0")
    argv = [a for a in argv if a != DEBUG_FLAG]
    parser = build_parser()
    args = parser.parse_args(argv)
    func = getattr(args, "func", None)
    if func is None:
        parser.print_help()
        return 2
    try:
        from granflow.cli.checks import check_common

        check_common(args)
        return int(func(args) or 0)
    except KeyboardInterrupt:
        print("granflow: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # e.g. `granflow ... | head`: stop quietly, as Unix tools do
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 141
    except Exception as exc:  # the one place an exception becomes the line on stderr
        if debug:
            raise
        code, line = error_line(exc)
        print(line, file=sys.stderr)
        return code


if __name__ == "__main__":
    sys.exit(main())
