"""The conventions of issue 6 ("The command line") on every leaf command of ``granflow``.

The argparse tree of the real parser is walked (tests/cli_walk.py), so a new command fails
here until it has ``--json``, ``--quiet``, examples in its ``--help`` and a cheap invocation
in :data:`cli_walk.CHEAP` that exits 0 and prints exactly one JSON object (and nothing on
stderr) under ``--json --quiet``, and nothing at all under ``--quiet`` alone. The JSON
object itself is checked against docs/cli.md by tests/granflow/test_json_dialect.py.
"""

from __future__ import annotations

import json

import pytest
from cli_walk import CHEAP, IDS, LEAVES
from cli_walk import cheap as _cheap

from granflow.cli import main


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
