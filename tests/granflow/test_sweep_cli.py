"""granflow sweep: a real SIGKILL and --resume lose nothing and recompute nothing finished."""

import json
import os
import signal
import subprocess
import sys
import time

import pytest
import xarray as xr

from granflow.cli import main
from granflow.sweep.tasks import run_point

SWEEP = """\
computation = "grain.liquid_state"
description = "kill and resume"
seed = 5
[fixed]
n_grains = 20
[axes]
mu = "0.22:0.44:12"
e = [0.0, 0.1]
"""


def _granflow(*args: str, **kw) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "granflow", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        **kw,
    )


def _snapshot(points) -> dict[str, tuple[int, bytes]]:
    return {f.name: (f.stat().st_ino, f.read_bytes()) for f in points.glob("*.json")}


def test_sigkill_then_resume_loses_nothing(tmp_path):
    f = tmp_path / "kill.toml"
    f.write_text(SWEEP)
    out = tmp_path / "kill.sweep"
    points = out / "points"
    n = 24
    # start_new_session: the kill hits the runner and its worker processes at once,
    # as a cluster scheduler or a closed terminal would
    proc = _granflow(
        "sweep", str(f), "--workers", "2", "--quiet", cwd=tmp_path, start_new_session=True
    )
    deadline = time.monotonic() + 60.0
    while time.monotonic() < deadline and proc.poll() is None:
        if points.is_dir() and len(list(points.glob("*.json"))) >= 4:
            break
        time.sleep(0.02)
    assert proc.poll() is None, "the sweep ended before it could be killed"
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait(timeout=30)
    assert proc.returncode == -signal.SIGKILL
    before = _snapshot(points)
    k = len(before)
    assert 4 <= k < n, k
    assert not (out / "results.nc").exists()

    res = _granflow("sweep", str(f), "--workers", "2", "--resume", "--json", cwd=tmp_path)
    stdout, stderr = res.communicate(timeout=120)
    assert res.returncode == 0, stderr
    summary = json.loads(stdout)
    # nothing finished is recomputed, nothing is lost
    assert (summary["skipped"], summary["computed"], summary["pending"]) == (k, n - k, 0)
    after = _snapshot(points)
    assert len(after) == n
    for name, (ino, data) in before.items():
        assert after[name] == (ino, data), f"{name} was rewritten"
    ds = xr.open_dataset(out / "results.nc")
    assert set(ds.status.values.ravel()) == {"ok"}
    # records of both runs equal an in-process computation of the same points, bit for bit
    spec_points = {int(name[:8]) for name in before}
    for i in (min(spec_points), max(spec_points), *sorted(set(range(n)) - spec_points)[:2]):
        rec = json.loads((points / f"{i:08d}.json").read_text())
        mu_i, e_i = divmod(i, 2)
        params = {"n_grains": 20, "mu": float(ds.mu.values[mu_i]), "e": float(ds.e.values[e_i])}
        ref = run_point("grain.liquid_state", params, 5, i)
        assert json.dumps(rec["outputs"]) == json.dumps(ref["outputs"])


def test_unknown_key_exits_2_naming_it(tmp_path, capsys):
    f = tmp_path / "bad.toml"
    f.write_text('computation = "continuum.incline"\n[fixed]\nalpha_deg = 25.0\nhh = 0.01\n')
    assert main(["sweep", str(f)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert "unknown parameter(s) ['hh'] in [fixed] for continuum.incline" in err


def test_cli_incline_sweep_json_and_failed_points(tmp_path, capsys):
    f = tmp_path / "incline.toml"
    f.write_text(
        'computation = "continuum.incline"\n[fixed]\nh = 0.01\n'
        '[axes]\nalpha_deg = [15.0, 25.0, 40.0, 95.0]\npressure = ["modified", "hydrostatic"]\n'
    )
    out = tmp_path / "o"
    assert main(["sweep", str(f), "--out", str(out), "--status"]) == 2  # nothing there yet
    capsys.readouterr()
    assert main(["sweep", str(f), "--workers", "0", "--out", str(out), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert main(["sweep", str(f), "--out", str(out), "--status", "--json"]) == 0
    status = json.loads(capsys.readouterr().out)
    assert (status["ok"], status["error"], status["pending"]) == (6, 2, 0)
    assert (summary["points"], summary["ok"], summary["error"]) == (8, 6, 2)
    ds = xr.open_dataset(summary["netcdf"])
    assert list(ds.state.sel(pressure="modified").values[:3]) == [
        "static",
        "flowing",
        "accelerating",
    ]
    assert all("alpha_deg=95.0 is out of range" in r for r in ds.reason.sel(alpha_deg=95.0).values)
    # Bagnold (hydrostatic) layer is slower at the surface than with the seed's extra layer d
    flowing = ds.u_surface.sel(alpha_deg=25.0)
    assert flowing.sel(pressure="hydrostatic") < flowing.sel(pressure="modified")


@pytest.mark.parametrize(
    ("args", "match"),
    [
        (["--retry-failed"], "--retry-failed needs --resume"),
        (["--workers", "2", "--scheduler", "tcp://127.0.0.1:1"], "exclude each other"),
    ],
)
def test_bad_option_combinations(tmp_path, capsys, args, match):
    f = tmp_path / "s.toml"
    f.write_text('computation = "continuum.incline"\n[fixed]\nalpha_deg = 25.0\nh = 0.01\n')
    assert main(["sweep", str(f), *args]) == 2
    assert match in capsys.readouterr().err
