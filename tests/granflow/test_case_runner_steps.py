"""The named steps of :func:`granflow.case_runner.run_case`, alone."""

from __future__ import annotations

import json
from pathlib import Path
from types import ModuleType

import pytest

from granflow import case_runner as cr


def test_prepare_outdir_creates_the_folder_and_reads_the_previous_files(tmp_path):
    out, previous = cr.prepare_outdir(tmp_path / "a" / "b")
    assert out.is_dir()
    assert previous == set()
    record = {"files": ["u.csv", "fig.png", "../escape.csv", "sub/x.csv", 3]}
    (out / "run.json").write_text(json.dumps(record))
    assert cr.prepare_outdir(out)[1] == {"u.csv", "fig.png"}  # plain names only


def test_remove_previous_files_keeps_this_runs_files_and_foreign_ones(tmp_path):
    for name in ("old.svg", "u.csv", "mine.txt", "run.json"):
        (tmp_path / name).write_text(name)
    previous = {"old.svg", "u.csv", "run.json", "gone.png"}  # gone.png: already deleted
    stale = cr.remove_previous_files(tmp_path, previous, [tmp_path / "u.csv"])
    assert stale == ["gone.png", "old.svg"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mine.txt", "run.json", "u.csv"]


def module(**attrs) -> ModuleType:
    mod = ModuleType("fake_case")
    for k, v in attrs.items():
        setattr(mod, k, v)
    return mod


def test_physics_check_passed_and_failed():
    def check(result):
        if result <= 0:  # raised, not asserted: pytest rewrites the message of an assert
            raise AssertionError("result must be > 0")

    assert cr.physics_check(module(check=check), 1) == ("passed", None)
    assert cr.physics_check(module(check=check), -1) == (
        "failed: result must be > 0",
        "physics check failed: result must be > 0",
    )

    def bare(result):
        raise AssertionError

    assert cr.physics_check(module(check=bare), 0) == ("failed", "physics check failed: ")


def test_physics_check_lets_other_errors_through():
    def check(result):
        raise TypeError("not a check failure")

    with pytest.raises(TypeError):
        cr.physics_check(module(check=check), 0)


class FakeCase:
    """What the runner's steps read of a Case: name, path, module, legacy, parameters."""

    def __init__(self, mod: ModuleType, legacy: bool = False, path: Path = Path("/x")):
        self.name, self.path, self.module, self.legacy = "fake", path, mod, legacy
        self.parameters = {"n": cr.Parameter("int", "1", "a count")}


def test_call_run_passes_progress_only_to_a_run_that_takes_it():
    seen = {}

    def run_with(params, fast, progress=None):
        seen["with"] = (params, fast, progress)

    def run_without(params, fast):
        seen["without"] = (params, fast)

    def report(k, n, s):
        pass

    cr.call_run(FakeCase(module(run=run_with)), {"n": 1}, True, report)
    cr.call_run(FakeCase(module(run=run_without)), {"n": 2}, False, report)
    assert seen == {"with": ({"n": 1}, True, report), "without": ({"n": 2}, False)}
    legacy = FakeCase(module(run=lambda quick: ("legacy", quick)), legacy=True)
    assert cr.call_run(legacy, {}, True) == ("legacy", True)


def test_write_files_without_write_or_plot_writes_nothing(tmp_path):
    assert cr.write_files(FakeCase(module()), None, tmp_path, {}) == []
    mod = module(write=lambda result, out, fmt="png": [out / f"r.{fmt}"])
    assert cr.write_files(FakeCase(mod), None, tmp_path, {"fmt": "svg"}) == [tmp_path / "r.svg"]


def test_run_steps_a_failing_write_keeps_the_check_and_is_recorded_as_failed(tmp_path):
    def write(result, out):
        raise OSError("disk full")

    mod = module(run=lambda params, fast: 42, check=lambda r: None, write=write)
    o = cr._run_steps(FakeCase(mod), {}, True, tmp_path, None, {}, t0=0.0)
    assert (o.status, o.message, o.check, o.result) == (
        "failed",
        "OSError: disk full",
        "passed",
        42,
    )
    assert (o.files, o.report) == ([], {})


def test_run_steps_bad_parameters_propagate(tmp_path):
    def run(params, fast):
        raise ValueError("n=-1 is out of range")

    with pytest.raises(ValueError, match="out of range"):
        cr._run_steps(FakeCase(module(run=run)), {}, True, tmp_path, None, {}, t0=0.0)


def test_record_outcome_fields():
    o = cr._Outcome(files=[Path("/o/u.csv")], report={"solvers": [{"name": "s"}]})
    o.compute_time = 1.23456
    rec = cr.record_outcome(o, wall=2.0004, cpu=1.5)
    assert rec == {
        "status": "ok",
        "message": "ran and passed its physics check",
        "check": "not run",
        "wall_time_s": 2.0,
        "compute_time_s": 1.235,
        "cpu_time_s": 1.5,
        "solvers": [{"name": "s"}],
        "results": {},
        "files": ["u.csv"],
    }


def test_record_header_echoes_the_parameters_and_their_units(tmp_path):
    case = FakeCase(module(), path=tmp_path)
    rec = cr.record_header(case, {"n": 3, "x": 0.30000000000000004}, True, None, "svg", "T")
    assert rec["source"] == str(tmp_path / cr.CASE_FILE)
    assert rec["parameters"] == {"n": 3, "x": 0.3}
    assert rec["units"]["parameters"] == {"n": "1"}
    assert (rec["fast"], rec["figure_format"], rec["started_utc"]) == (True, "svg", "T")
    assert cr.record_header(case, {}, False, "my.toml", "png", "T")["source"] == "my.toml"


def test_write_record_writes_json_without_nan(tmp_path):
    path = cr.write_record(tmp_path, {"a": float("nan"), "b": 1})
    assert path == tmp_path / "run.json"
    assert path.read_text() == '{\n  "a": null,\n  "b": 1\n}\n'
