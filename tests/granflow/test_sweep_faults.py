"""Issue 15: sweep stores that cannot lie.

Each fault of the issue is made on a finished sweep (or a running one), then the sweep
is resumed: the faulty file is named and moved aside, its point computed again, and the
store ends with every point present once and equal to an uninterrupted run. Reading the
store (``--status``) works at every moment of a run and never moves anything.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from granflow.cli import main
from granflow.sweep.grid import parse_sweep
from granflow.sweep.runner import _lock, run_sweep
from granflow.sweep.store import SweepStore, record_checksum

SWEEP = {
    "computation": "continuum.incline",
    "fixed": {"h": 0.01, "n_points": 21},
    "axes": {"alpha_deg": [22.0, 24.0, 26.0], "law": ["jop", "exponential"]},
}
SPEC = parse_sweep(SWEEP)
TIMING = ("elapsed_s", "cpu_s", "worker")  # what differs between two runs of a point


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> xr.Dataset:
    """The uninterrupted run."""
    out = tmp_path_factory.mktemp("ref") / "ref.sweep"
    run_sweep(SPEC, out, workers=0)
    return xr.load_dataset(out / "results.nc")


@pytest.fixture
def done(tmp_path) -> Path:
    """A finished sweep to break."""
    out = tmp_path / "s.sweep"
    run_sweep(SPEC, out, workers=0)
    return out


def assert_like_reference(out: Path, reference: xr.Dataset) -> None:
    """Every point present once, with a sound record, and results equal to the reference."""
    names = sorted(p.name for p in (out / "points").glob("*.json"))
    assert names == [f"{i:08d}.json" for i in range(SPEC.size)]
    store = SweepStore(out, SPEC, resume=True, readonly=True)
    good, bad = store.scan()
    assert not bad
    assert sorted(good) == list(range(SPEC.size))
    ds = xr.load_dataset(out / "results.nc")
    assert (ds.status.values != "pending").all()
    for k in reference.data_vars:
        if k not in TIMING:
            np.testing.assert_array_equal(ds[k].values, reference[k].values, err_msg=k)


def _record(out: Path, i: int) -> tuple[Path, dict]:
    path = out / "points" / f"{i:08d}.json"
    return path, json.loads(path.read_text())


def _rewrite(path: Path, rec: dict, *, checksum: bool) -> None:
    """Write ``rec`` back, with a valid checksum (a careful forger) or the stale one."""
    if checksum:
        rec = {**rec, "checksum": record_checksum(rec)}
    path.write_text(json.dumps(rec))


def fault_index_mismatch(out: Path) -> str:
    path, rec = _record(out, 2)
    _rewrite(path, {**rec, "index": 3}, checksum=True)  # only the index check can tell
    return "index 3 in the file of point 2"


def fault_index_mismatch_unsigned(out: Path) -> str:
    path, rec = _record(out, 2)
    _rewrite(path, {**rec, "index": 3}, checksum=False)
    return "index 3"


def fault_truncated(out: Path) -> str:
    path = out / "points" / "00000001.json"
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    return "not valid JSON"


def fault_bad_status(out: Path) -> str:
    path, rec = _record(out, 4)
    _rewrite(path, {**rec, "status": "bogus"}, checksum=True)
    return "status 'bogus'"


def fault_edited_value(out: Path) -> str:
    path, rec = _record(out, 0)
    key = next(k for k, v in rec["outputs"].items() if isinstance(v, float))
    rec["outputs"][key] = rec["outputs"][key] * 1.01 + 1.0
    _rewrite(path, rec, checksum=False)
    return "checksum mismatch"


def fault_other_sweep(out: Path) -> str:
    path, rec = _record(out, 5)
    _rewrite(path, {**rec, "spec_hash": "0" * 64}, checksum=True)
    return "another sweep"


def fault_legacy(out: Path) -> str:
    path, rec = _record(out, 3)
    rec.pop("checksum")
    rec.pop("spec_hash")
    path.write_text(json.dumps(rec))
    return "no checksum"


def fault_not_an_object(out: Path) -> str:
    (out / "points" / "00000002.json").write_text("[1, 2, 3]")
    return "not a JSON object"


def fault_binary(out: Path) -> str:
    (out / "points" / "00000002.json").write_bytes(bytes(range(256)))
    return "not UTF-8"


def fault_out_of_grid(out: Path) -> str:
    _, rec = _record(out, 0)
    (out / "points" / "00000099.json").write_text(json.dumps({**rec, "index": 99}))
    return "not the record of a point of this sweep"


FAULTS = [
    fault_index_mismatch,
    fault_index_mismatch_unsigned,
    fault_truncated,
    fault_bad_status,
    fault_edited_value,
    fault_other_sweep,
    fault_legacy,
    fault_not_an_object,
    fault_binary,
    fault_out_of_grid,
]


@pytest.mark.parametrize("fault", FAULTS, ids=lambda f: f.__name__.removeprefix("fault_"))
def test_a_bad_record_is_named_moved_aside_and_recomputed(fault, done, reference):
    why = fault(done)
    status = SweepStore(done, SPEC, resume=True, readonly=True).scan()[1]
    assert len(status) == 1  # reading names it, and touches nothing
    assert why in status[0][1]
    first = run_sweep(SPEC, done, workers=0, resume=True)
    assert first.status == "complete"  # the first resume already is: no second needed
    assert len(first.rejected) == 1
    [moved] = first.rejected
    assert why in moved["reason"]
    assert Path(moved["moved_to"]).parent == done / "rejected"
    assert Path(moved["moved_to"]).exists()
    recomputed = 0 if fault is fault_out_of_grid else 1
    assert first.computed == recomputed
    assert_like_reference(done, reference)
    again = run_sweep(SPEC, done, workers=0, resume=True)
    assert (again.computed, again.rejected, again.status) == (0, (), "complete")


def test_resume_after_a_kill_and_a_stale_temporary(tmp_path, reference):
    out = tmp_path / "k.sweep"
    part = run_sweep(SPEC, out, workers=0, max_points=2)  # as if killed after 2 points
    assert part.status == "incomplete"
    stale = out / "points" / ".00000003.json.999.tmp"
    stale.write_text('{"index": 3, "sta')  # killed mid-write
    rest = run_sweep(SPEC, out, workers=0, resume=True)
    assert (rest.computed, rest.skipped, rest.status) == (SPEC.size - 2, 2, "complete")
    assert not stale.exists()
    assert_like_reference(out, reference)


def test_a_late_resume_does_not_touch_a_running_sweep(tmp_path, reference):
    out = tmp_path / "r.sweep"
    run_sweep(SPEC, out, workers=0, max_points=2)
    in_flight = out / "points" / ".00000002.json.4242.tmp"
    with _lock(out):  # the running sweep holds the lock ...
        in_flight.write_text('{"index": 2')  # ... and is writing point 2
        with pytest.raises(ValueError, match="being written by another running sweep"):
            run_sweep(SPEC, out, workers=0, resume=True)
        assert in_flight.exists()  # the lock was taken before anything was removed
    in_flight.unlink()
    run_sweep(SPEC, out, workers=0, resume=True)
    assert_like_reference(out, reference)


def _status(out: Path, tmp_path: Path, capsys) -> tuple[int, dict]:
    f = tmp_path / "s.toml"
    axes = "\n".join(f"{k} = {json.dumps(v)}" for k, v in SWEEP["axes"].items())
    fixed = "\n".join(f"{k} = {json.dumps(v)}" for k, v in SWEEP["fixed"].items())
    f.write_text(f'computation = "{SWEEP["computation"]}"\n[fixed]\n{fixed}\n[axes]\n{axes}\n')
    code = main(["sweep", str(f), "--status", "--json", "--out", str(out)])
    captured = capsys.readouterr()
    assert captured.err == ""
    return code, json.loads(captured.out)


def test_status_works_at_every_moment(tmp_path, capsys):
    out = tmp_path / "m.sweep"
    store = SweepStore(out, SPEC)  # the run has written its spec, no record yet
    code, obj = _status(out, tmp_path, capsys)
    assert (code, obj["status"], obj["pending"]) == (1, "incomplete", SPEC.size)
    (out / "points").rmdir()  # even before the points folder exists
    code, obj = _status(out, tmp_path, capsys)
    assert obj["pending"] == SPEC.size
    store = SweepStore(out, SPEC, resume=True)
    with _lock(out):  # running: two records, one in flight, one unsound
        run_sweep(SPEC, tmp_path / "other.sweep", workers=0)
        for i in (0, 1):
            src = tmp_path / "other.sweep" / "points" / f"{i:08d}.json"
            (out / "points" / src.name).write_bytes(src.read_bytes())
        (out / "points" / ".00000002.json.7.tmp").write_text("{")
        (out / "points" / "00000003.json").write_text("{")
        code, obj = _status(out, tmp_path, capsys)
    assert (code, obj["ok"], obj["pending"], obj["unsound"]) == (1, 2, SPEC.size - 2, 1)
    assert "00000003.json" in obj["unsound_records"][0]["file"]
    assert (out / "points" / "00000003.json").exists()  # reading moves nothing
    assert store.finished() == {0, 1}


def test_resume_into_a_folder_with_no_sweep_is_an_error(tmp_path):
    with pytest.raises(ValueError, match="does not exist: nothing to resume"):
        run_sweep(SPEC, tmp_path / "nowhere.sweep", workers=0, resume=True)
    assert not (tmp_path / "nowhere.sweep").exists()
    (tmp_path / "empty.sweep").mkdir()
    with pytest.raises(ValueError, match="holds no sweep"):
        run_sweep(SPEC, tmp_path / "empty.sweep", workers=0, resume=True)


def test_the_cli_names_each_moved_record_on_stderr(done, tmp_path, capsys):
    fault_truncated(done)
    f = tmp_path / "s.toml"
    axes = "\n".join(f"{k} = {json.dumps(v)}" for k, v in SWEEP["axes"].items())
    fixed = "\n".join(f"{k} = {json.dumps(v)}" for k, v in SWEEP["fixed"].items())
    f.write_text(f'computation = "{SWEEP["computation"]}"\n[fixed]\n{fixed}\n[axes]\n{axes}\n')
    code = main(["sweep", str(f), "--resume", "--workers", "0", "--json", "--out", str(done)])
    captured = capsys.readouterr()
    assert code == 0
    assert json.loads(captured.out)["rejected"][0]["file"].endswith("00000001.json")
    [line] = [x for x in captured.err.splitlines() if "warning" in x]
    assert "00000001.json" in line
    assert "not valid JSON" in line
