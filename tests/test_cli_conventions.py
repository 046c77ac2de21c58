"""The conventions of issue 6 ("The command line") on every leaf command of ``granflow``.

The argparse tree of the real parser is walked, so a new command fails here until it
has ``--json``, ``--quiet``, examples in its ``--help`` and a cheap invocation in
:data:`CHEAP` that exits 0 and prints exactly one JSON object (and nothing on stderr)
under ``--json --quiet``, and nothing at all under ``--quiet`` alone.
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest

from granflow.cli import build_parser, main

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


def _leaves(parser: argparse.ArgumentParser, path: tuple[str, ...] = ()) -> Iterator:
    subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    if not subs:
        yield path, parser
        return
    for action in subs:
        for name, sub in action.choices.items():
            yield from _leaves(sub, (*path, name))


LEAVES = dict(_leaves(build_parser()))
IDS = [" ".join(p) for p in LEAVES]


def _cheap(path: tuple[str, ...], tmp: Path) -> list[str]:
    if path not in CHEAP:
        pytest.fail(f"granflow {' '.join(path)} has no cheap invocation in CHEAP: add one")
    return [*path, *CHEAP[path](tmp)]


def test_the_walk_finds_every_command():
    assert len(LEAVES) >= 19
    assert ("grain", "transitions") in LEAVES
    assert ("case", "run") in LEAVES
    assert set(CHEAP) == set(LEAVES), "CHEAP and the parser's leaf commands differ"


@pytest.mark.parametrize("path", LEAVES, ids=IDS)
def test_json_and_quiet_exist(path):
    options = LEAVES[path]._option_string_actions
    assert "--json" in options, f"granflow {' '.join(path)} has no --json"
    assert "--quiet" in options, f"granflow {' '.join(path)} has no --quiet"


@pytest.mark.parametrize("path", LEAVES, ids=IDS)
def test_help_shows_an_example(path, capsys):
    with pytest.raises(SystemExit) as exc:
        main([*path, "--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    assert "Example" in out
    assert f"granflow {' '.join(path)}" in out.split("Example", 1)[1]


@pytest.mark.parametrize("path", LEAVES, ids=IDS)
def test_json_quiet_prints_one_json_object(path, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)  # anything written by default lands here
    rc = main([*_cheap(path, tmp_path), "--json", "--quiet"])
    captured = capsys.readouterr()
    assert rc == 0, captured.err
    assert captured.err == ""
    obj = json.loads(captured.out)  # exactly one JSON document ...
    assert isinstance(obj, dict)  # ... and it is an object


@pytest.mark.parametrize(
    "path",
    [("grain", "transitions"), ("grain", "branches"), ("case", "show"), ("incline",), ("sweep",)],
    ids=" ".join,
)
def test_quiet_alone_prints_nothing(path, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main([*_cheap(path, tmp_path), "--quiet"]) == 0
    assert capsys.readouterr() == ("", "")


def test_json_without_quiet_keeps_stdout_clean(tmp_path, capsys):
    # the progress bar goes to stderr; stdout still holds exactly one JSON object
    argv = ["grain", "simulate", "--mu", "0.3", "--t-end", "20", "--samples", "300", "--json"]
    assert main(argv) == 0
    captured = capsys.readouterr()
    assert json.loads(captured.out)["status"] == "completed"
    assert "coarse velocity" in captured.err  # the slow part has a bar


@pytest.mark.parametrize(
    ("argv", "name"),
    [
        (["grain", "transitions", "--e", "2"], "e=2"),
        (["grain", "simulate", "--mu", "0.3", "--samples", "0"], "--samples=0"),
        (["incline", "--alpha", "95", "--h", "0.01"], "alpha"),
        (["front", "--scenario", "rigid", "--alpha", "95"], "alpha"),
        (["case", "run", "phase_diagram", "--set", "e=2"], "e=2"),
        (["shear-transient", "--gap", "0.01", "--p-wall", "-1", "--v-wall", "0.05"], "p_wall"),
    ],
    ids=lambda v: " ".join(v) if isinstance(v, list) else None,
)
def test_bad_value_is_one_line_and_exit_2(argv, name, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    err = captured.err
    assert err.startswith("granflow: error:")
    assert err.count("\n") == 1
    assert name in err
    assert "Traceback" not in err


@pytest.mark.parametrize(
    "argv",
    [["grain", "transitions", "--e", "x"], ["incline", "--alpha", "25"], ["case", "rnu"]],
    ids=" ".join,
)
def test_bad_usage_is_one_line_and_exit_2(argv, capsys):
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err.count("\n") == 1
    assert "error:" in captured.err
