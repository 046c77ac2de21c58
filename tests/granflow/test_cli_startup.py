"""Start-up of the ``granflow`` command: only the modules of the command that runs.

``granflow --help`` and ``--version`` import no module of a command (those pull in
scipy.stats, FiPy, numba and matplotlib), and a command's parser is the same whether it
is built alone or with every other command (issue 16: start-up).
"""

from __future__ import annotations

import argparse
import ast
import subprocess
import sys

import pytest

from granflow.cli import COMMAND_MODULES, COMMANDS, build_parser

HEAVY = ("scipy", "fipy", "numba", "matplotlib", "xarray", "dask", "tqdm")


def _subparsers(parser: argparse.ArgumentParser) -> argparse._SubParsersAction:
    return next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))


def _shape(parser: argparse.ArgumentParser) -> dict:
    """Every option and subcommand of a parser, recursively (what parsing depends on)."""
    out = {"options": sorted(s for a in parser._actions for s in a.option_strings)}
    for a in parser._actions:
        if isinstance(a, argparse._SubParsersAction):
            out["sub"] = {name: _shape(p) for name, p in a.choices.items()}
    return out


def test_the_command_table_matches_the_full_parser():
    full = _subparsers(build_parser())
    helps = {a.dest: a.help for a in full._choices_actions}
    assert helps == {name: text for name, (_, text) in COMMANDS.items()}
    assert {m for mods, _ in COMMANDS.values() for m in mods} == set(COMMAND_MODULES)


@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_a_command_built_alone_parses_as_in_the_full_parser(command: str):
    alone = _subparsers(build_parser(command)).choices[command]
    full = _subparsers(build_parser()).choices[command]
    assert _shape(alone) == _shape(full)


@pytest.mark.parametrize("argv", [["--version"], ["--help"], []])
def test_help_and_version_import_no_command_module(argv: list[str]):
    code = (
        "import sys\n"
        "from granflow.cli import main\n"
        "try:\n"
        f"    main({argv!r})\n"
        "except SystemExit:\n"
        "    pass\n"
        f"print(sorted(m for m in sys.modules if m.split('.')[0] in {HEAVY!r} or m in {HEAVY!r}))\n"
    )
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert run.stdout.strip().splitlines()[-1] == "[]", run.stdout
    if argv == ["--help"]:
        for name in COMMANDS:  # every command listed, with its help
            assert name in run.stdout


def test_an_unknown_command_is_one_line_and_exit_2(capsys):
    from granflow.cli import main

    with pytest.raises(SystemExit) as exc:
        main(["no-such-command"])
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1
    assert "invalid choice: 'no-such-command'" in err[0]


def test_version_is_looked_up_only_when_asked():
    """--version prints the installed version; --help (and the package import) do not
    import importlib.metadata, ~25 ms of start-up."""
    from importlib.metadata import version

    import granflow

    run = subprocess.run(
        [sys.executable, "-c", "from granflow.cli import main; main(['--version'])"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert run.returncode == 0
    assert run.stdout == f"granflow {version('granflow')}\n"
    assert granflow.__version__ == version("granflow")
    code = (
        "import sys\n"
        "import granflow\n"
        "from granflow.cli import main\n"
        "try:\n"
        "    main(['--help'])\n"
        "except SystemExit:\n"
        "    pass\n"
        "print('importlib.metadata' in sys.modules)\n"
    )
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert run.stdout.strip().splitlines()[-1] == "False"


# Loaded only where a Coulomb slide or a rolling slip-onset search runs (f > 0): the
# sliding closed form (its Chebyshev tables), its numba kernel and the slip-onset kernel.
F_POSITIVE_ONLY = (
    "core_grain.sliding_exact",
    "core_grain.sliding_kernel",
    "core_grain.rolling_kernel",
)
# Used by no grain command that writes no plot
NOT_FOR_A_GRAIN_POINT = ("matplotlib", "xarray", "fipy", "dask", "pandas", "scipy.stats")


@pytest.mark.parametrize(
    ("argv", "f_positive"),
    [
        (["grain", "branches", "--mu", "0.3:0.3:1", "--quiet"], False),
        (["grain", "transitions", "--e", "0", "--f", "0", "--quiet"], False),
        (["grain", "branches", "--mu", "0.3:0.3:1", "--f", "0.2", "--quiet"], True),
    ],
)
def test_one_point_grain_commands_import_only_what_they_use(argv: list[str], f_positive: bool):
    """A one-point grain command at f = 0 (issue 16's start-up target) imports none of the
    f > 0 machinery, and no grain command without a plot imports a plotting, data-frame or
    FiPy library; at f > 0 the machinery is there (the check is not vacuous)."""
    code = (
        "import sys\n"
        "from granflow.cli import main\n"
        f"assert main({argv!r}) == 0\n"
        f"heavy = {NOT_FOR_A_GRAIN_POINT!r} + {F_POSITIVE_ONLY!r}\n"
        "print(sorted(m for m in heavy if m in sys.modules))\n"
    )
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    loaded = ast.literal_eval(run.stdout.strip().splitlines()[-1])
    assert loaded == (sorted(F_POSITIVE_ONLY) if f_positive else [])


def test_the_exit_skips_the_cycle_collector():
    """main() has the process's exit freeze the objects of the collector (gc.freeze):
    the shutdown then skips traversing numba's and scipy's ~120,000 objects (issue 16).
    A handler registered before main() runs after granflow's (atexit is LIFO), and the
    command's stdout is complete."""
    code = (
        "import atexit, gc\n"
        "atexit.register(lambda: print('frozen at exit:', gc.get_freeze_count() > 0))\n"
        "from granflow.cli import main\n"
        "try:\n"
        "    main(['--version'])\n"
        "except SystemExit:\n"
        "    pass\n"
        "print('frozen before exit:', gc.get_freeze_count() > 0)\n"
    )
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert run.returncode == 0, run.stderr
    lines = run.stdout.splitlines()
    assert lines[0].startswith("granflow ")
    assert lines[1:] == ["frozen before exit: False", "frozen at exit: True"]
