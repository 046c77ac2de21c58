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
import atexit
import gc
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


# Each top-level command: the modules that register it, in order, and its one-line help.
# `main` imports only the modules of the command it runs, and `granflow --help` and
# `--version` import none (the heavy ones pull in scipy.stats, FiPy, numba, matplotlib);
# tests/granflow/test_cli_startup.py checks this table against the full parser.
COMMANDS: dict[str, tuple[tuple[str, ...], str]] = {
    "grain": (
        ("granflow.cli.grain", "granflow.cli.grain_rheology"),
        "the single grain on a bumpy line (seed figs. 1-3)",
    ),
    "fit": (("granflow.cli.fit",), "fit mu(I) (eq. 6 or Jop et al.) to CSV data; seed fig. 5a"),
    "incline": (
        ("granflow.cli.flows",),
        "steady flow down a rough incline: u(z), I, flux, Froude, state",
    ),
    "hstop": (
        ("granflow.cli.flows",),
        "h_start(alpha), h_stop(alpha) and the flow rule Fr vs h/h_stop",
    ),
    "shear": (
        ("granflow.cli.flows",),
        "steady plane shear between rough walls (with or without gravity)",
    ),
    "front": (
        ("granflow.cli.fronts",),
        "avalanche front on a rigid or erodible incline; measured slopes vs mu_inf, mu_d",
    ),
    "case": (("granflow.cli.cases",), "list, show and run the teaching cases (cases/)"),
    "run": (("granflow.cli.cases",), 'run your own case file (a case.toml with case = "NAME")'),
    "incline-transient": (
        ("granflow.cli.transient",),
        "start-up, arrest and hysteresis of a layer on an incline (FiPy): u(z, t)",
    ),
    "shear-transient": (
        ("granflow.cli.transient",),
        "start-up of plane shear between rough walls (FiPy): u(z, t)",
    ),
    "sweep": (
        ("granflow.cli.sweep",),
        "run a TOML grid of computations on local processes or a Dask cluster",
    ),
}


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


class _VersionAction(argparse.Action):
    """``--version``: print "granflow VERSION" on stdout and exit 0, as argparse's
    "version" action does, but look the version up only when asked (importlib.metadata
    and the lookup cost ~25 ms of every other command's start-up)."""

    def __init__(self, option_strings, dest=argparse.SUPPRESS, default=argparse.SUPPRESS):
        super().__init__(
            option_strings,
            dest=dest,
            default=default,
            nargs=0,
            help="show program's version number and exit",
        )

    def __call__(self, parser, namespace, values, option_string=None) -> None:
        sys.stdout.write(f"granflow {_version()}\n")
        parser.exit()


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The ``granflow`` parser: every command, or only ``command`` (its modules alone are
    imported; the other commands are listed by name and help, without options)."""
    parser = _Parser(
        prog="granflow",
        description=(
            "From a single grain on a bumpy line to granular rheology and flows "
            "(Andreotti 2007, EPL 79, 34001)."
        ),
        epilog="Examples:\n  granflow grain transitions --e 0 --f 0 --json\n",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action=_VersionAction)
    parser.add_argument(
        DEBUG_FLAG,
        action="store_true",
        help="let an unexpected error through with its traceback (also after the command, "
        f"or with {DEBUG_ENV}=1)",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    if command is None:
        for name in COMMAND_MODULES:
            importlib.import_module(name).register(sub)
        return parser
    wanted = COMMANDS[command][0] if command in COMMANDS else ()
    for name in dict.fromkeys(wanted):
        importlib.import_module(name).register(sub)
    for name, (_, text) in COMMANDS.items():  # the others, by name and help only
        if name not in sub.choices:
            sub.add_parser(name, help=text)
    return parser


def _command(argv: Sequence[str]) -> str:
    """The command word of ``argv``: its first argument that is not an option ("" if none)."""
    return next((a for a in argv if not a.startswith("-")), "")


_AT_EXIT = {"registered": False}


def skip_the_final_collection() -> None:
    """Have the interpreter's exit skip the cycle collector: :func:`gc.freeze` at exit.

    A grain command leaves ~120,000 objects tracked by the collector (numba's typing and
    lowering registries, scipy's namespaces), and the collections of the interpreter's
    shutdown traverse them all: 160-250 ms of a one-point command of ~1.2 s (issue 16,
    docs/performance_history.md). Frozen, they are not traversed; the operating system
    frees the memory. Skipped are only the finalizers of objects left in reference
    cycles at exit, which Python does not promise to run anyway; atexit handlers
    (registered later ones run first), ``weakref.finalize`` callbacks and the flush of
    stdout and stderr still happen. Registered once per process.
    """
    if not _AT_EXIT["registered"]:
        _AT_EXIT["registered"] = True
        atexit.register(gc.freeze)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``granflow`` console script.

    ``--debug`` may stand anywhere in ``argv``; it is taken out before parsing. The
    process's exit then skips the cycle collector (:func:`skip_the_final_collection`).
    """
    skip_the_final_collection()
    argv = list(sys.argv[1:] if argv is None else argv)
    debug = DEBUG_FLAG in argv or os.environ.get(DEBUG_ENV, "") not in ("", "0")
    argv = [a for a in argv if a != DEBUG_FLAG]
    parser = build_parser(_command(argv))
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
