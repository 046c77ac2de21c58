"""The leaf commands of ``granflow`` and a cheap invocation of each, shared by the CLI tests.

:data:`LEAVES` walks the argparse tree of the real parser, so a new command shows up in
every test that iterates over it; :data:`CHEAP` holds arguments that make each command
finish in well under 2 s (tests/test_cli_conventions.py fails for a command missing
there). :func:`dialect_problems` checks the key and status rules of docs/cli.md on any
JSON object. Imported by tests/test_cli_conventions.py, tests/test_cases.py and
tests/granflow/test_json_dialect.py (tests/ is on sys.path: pytest inserts the directory
of the rootdir conftest.py).
"""

from __future__ import annotations

import argparse
import re
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest

from granflow.cli import build_parser
from granflow.cli.output import KEY_PATTERN as KEY

STATUS_WORD = re.compile(r"^[a-z][a-z_-]*$")
"""A status word: lower case, words joined by - or _ (no-liquid, no_steady_state)."""

REPO = Path(__file__).resolve().parents[1]

SWEEP_TOML = """\
computation = "grain.liquid_state"
description = "two points, for the CLI conventions test"
[fixed]
n_grains = 20
[axes]
mu = [0.3, 0.4]
"""


def _sweep(tmp: Path) -> list[str]:
    f = tmp / "tiny.toml"
    f.write_text(SWEEP_TOML)
    return [str(f), "--workers", "0", "--out", str(tmp / "tiny.sweep")]


def _user_case(tmp: Path) -> list[str]:
    f = tmp / "mine.toml"
    f.write_text('case = "spacing_fig6a"\n')
    return [str(f), "--fast", "--out", str(tmp / "mine")]


# Cheap arguments for every leaf command (each run takes well under 2 s here).
# fmt: off
CHEAP: dict[tuple[str, ...], Callable[[Path], list[str]]] = {
    ("grain", "transitions"): lambda t: ["--e", "0", "--f", "0"],
    ("grain", "branches"): lambda t: ["--mu", "0.1:0.5:5", "--csv", str(t / "b.csv")],
    ("grain", "simulate"): lambda t: ["--mu", "0.3", "--t-end", "5", "--samples", "20"],
    ("grain", "rheology"): lambda t: ["--n-mu", "12"],
    ("grain", "friction"): lambda t: ["--mus", "0.3", "--pushes", "1.0", "--t-end", "5",
                                      "--n-mu", "12"],
    ("grain", "gas"): lambda t: ["--mu", "0.6:0.8:2", "--ensemble", "4",
                                 "--n-collisions", "10", "--seed", "3"],
    ("grain", "spacing"): lambda t: ["--lams", "1:1.05:2"],
    ("fit",): lambda t: ["--data", str(REPO / "cases" / "data" / "lammps_chute_mu_I.csv")],
    ("incline",): lambda t: ["--alpha", "25", "--h", "0.01", "--n-points", "21"],
    ("hstop",): lambda t: ["--theta-1", "20.9", "--theta-2", "32.76", "--thickness-l", "1e-3",
                           "--n-alpha", "10"],
    ("shear",): lambda t: ["--gap", "0.02", "--v-wall", "0.05", "--p-wall", "100",
                           "--n-points", "21"],
    ("front",): lambda t: ["--scenario", "rigid", "--length", "40", "--cells", "40",
                           "--t-end", "10", "--snapshots", "5"],
    ("case", "list"): lambda t: [],
    ("case", "show"): lambda t: ["phase_diagram"],
    ("case", "run"): lambda t: ["bagnold_profile", "--fast", "--out", str(t / "case")],
    ("run",): _user_case,
    ("incline-transient",): lambda t: ["--alpha", "25", "--h", "0.005", "--cells", "10",
                                       "--t-end", "0.05"],
    ("shear-transient",): lambda t: ["--gap", "0.01", "--p-wall", "100", "--v-wall", "0.05",
                                     "--cells", "10", "--t-end", "0.01"],
    ("sweep",): _sweep,
}
# fmt: on


def leaves(parser: argparse.ArgumentParser, path: tuple[str, ...] = ()) -> Iterator:
    """(path, subparser) of every leaf command under ``parser``, e.g. (("grain", "gas"), p)."""
    subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    if not subs:
        yield path, parser
        return
    for action in subs:
        for name, sub in action.choices.items():
            yield from leaves(sub, (*path, name))


LEAVES = dict(leaves(build_parser()))
IDS = [" ".join(p) for p in LEAVES]


def cheap(path: tuple[str, ...], tmp: Path) -> list[str]:
    """The argv of the cheap invocation of ``path`` (files go under ``tmp``)."""
    if path not in CHEAP:
        pytest.fail(f"granflow {' '.join(path)} has no cheap invocation in CHEAP: add one")
    return [*path, *CHEAP[path](tmp)]


def walk_objects(obj: Any, path: str = "") -> Iterator[tuple[str, dict]]:
    """(dotted path, object) of every JSON object inside ``obj``, ``obj`` first."""
    if isinstance(obj, dict):
        yield path, obj
        for k, v in obj.items():
            yield from walk_objects(v, f"{path}.{k}" if path else k)
    elif isinstance(obj, list):
        for v in obj:
            yield from walk_objects(v, path)


def dialect_problems(obj: Any) -> list[str]:
    """Where ``obj`` breaks the key and status rules of docs/cli.md (empty: none)."""
    problems = []
    for path, o in walk_objects(obj):
        where = path or "top level"
        problems += [f"{where}: key {k!r} is not snake_case" for k in o if not KEY.match(k)]
        if "status" in o:
            if not isinstance(o["status"], str) or not STATUS_WORD.match(o["status"]):
                problems.append(f"{where}: status {o['status']!r} is not a word")
            if not isinstance(o.get("message"), str):
                problems.append(f"{where}: status without a message")
    return problems
