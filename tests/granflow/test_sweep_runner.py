"""The runner: results bit for bit whatever the executor, failures recorded, resume."""

import json
import multiprocessing
import os
from concurrent.futures import Executor, Future
from concurrent.futures.process import BrokenProcessPool

import numpy as np
import pytest
import xarray as xr

from granflow.sweep import runner as runner_mod
from granflow.sweep import tasks as tasks_mod
from granflow.sweep.grid import parse_sweep
from granflow.sweep.runner import run_sweep
from granflow.sweep.store import SweepStore, open_sweep

# 8 cheap grain points, one with a bad restitution (recorded as an error)
GRAIN = {
    "computation": "grain.liquid_state",
    "seed": 11,
    "fixed": {"n_grains": 20},
    "axes": {"mu": [0.25, 0.35, 0.45, 0.6], "e": [0.0, 1.5]},
}
# a stochastic computation: 8 random gaseous starts per point, drawn from the point's seed
GAS = {
    "computation": "grain.gas",
    "seed": 2007,
    "fixed": {"ensemble": 8, "n_collisions": 20},
    "axes": {"mu": [0.5, 0.8, 1.1]},
}
TIMING = ("elapsed_s", "cpu_s", "worker")


def assert_bitwise_equal(a: xr.Dataset, b: xr.Dataset) -> None:
    """Every variable and coordinate equal bit for bit (NaN payloads too), timings aside."""
    assert sorted(a.data_vars) == sorted(b.data_vars)
    for name in list(a.data_vars) + list(a.coords):
        if name in TIMING:
            continue
        x, y = a[name].values, b[name].values
        assert x.dtype == y.dtype, name
        if x.dtype.kind == "f":
            np.testing.assert_array_equal(x.view(np.uint64), y.view(np.uint64), err_msg=name)
        else:
            np.testing.assert_array_equal(x, y, err_msg=name)


@pytest.fixture(scope="module")
def serial_grain(tmp_path_factory):
    out = tmp_path_factory.mktemp("serial") / "grain.sweep"
    summary = run_sweep(parse_sweep(GRAIN), out, workers=0)
    return summary, xr.open_dataset(summary.netcdf).load()


def test_serial_sweep_records_every_point(serial_grain):
    summary, ds = serial_grain
    assert summary.status == "complete"
    assert (summary.points, summary.computed, summary.ok, summary.error) == (8, 8, 4, 4)
    assert ds.sizes == {"mu": 4, "e": 2}
    assert set(ds.status.sel(e=1.5).values) == {"error"}
    assert all("e=1.5 is out of range" in r for r in ds.reason.sel(e=1.5).values)
    ok = ds.sel(e=0.0)
    assert set(ok.status.values) == {"ok"}
    # liquid branch 3 (seed fig. 2): the mean velocity grows with mu up to mu_inf,
    # above which the grain accelerates (gas, no mean velocity)
    assert list(ok.kind.values[:2]) == ["periodic", "periodic"]
    assert ok.kind.values[3] == "gas"
    assert np.all(np.diff(ok.v.values[:3]) > 0)
    assert np.isnan(ok.v.values[3])


@pytest.fixture(scope="module")
def serial_gas(tmp_path_factory):
    out = tmp_path_factory.mktemp("serial") / "gas.sweep"
    summary = run_sweep(parse_sweep(GAS), out, workers=0)
    return xr.open_dataset(summary.netcdf).load()


def test_gas_points_use_their_own_seed_and_follow_eq5(serial_gas):
    from core_grain.gas import gas_point
    from core_grain.params import GrainParams

    ds = serial_gas
    assert set(ds.status.values) == {"ok"}
    for i, mu in enumerate(ds.mu.values):
        ref = gas_point(
            GrainParams(mu=float(mu)),
            ensemble=8,
            seed=np.random.SeedSequence(2007, spawn_key=(i,)),
            n_collisions=20,
        )
        assert ds.accel.values[i] == ref.mean  # bit for bit: the point's seed, nothing else
    # eq. (5), <v'> = mu - mu_g, at this test's precision (8 runs: s.e. ~0.015); larger
    # ensembles resolve a slow rise of mu - <v'> with mu (docs/grain_rheology.md, the gas)
    est, sem = ds.mu_g_est.values, ds.accel_sem.values
    w = 1.0 / sem**2
    mean = float(np.sum(w * est) / np.sum(w))
    assert np.all(np.abs(est - mean) < 4.0 * sem)
    assert 0.1 < mean < 0.45


def test_gas_sweep_over_mu_reproduces_core_gas_sweep(serial_gas):
    """One axis mu with seed S gives the points of core_grain.gas.gas_sweep(seed=S)."""
    from core_grain.gas import gas_sweep

    ref = gas_sweep(0.0, 0.0, list(serial_gas.mu.values), ensemble=8, seed=2007, n_collisions=20)
    np.testing.assert_array_equal(serial_gas.accel.values, [pt.mean for pt in ref.points])
    np.testing.assert_array_equal(serial_gas.accel_sem.values, [pt.sem for pt in ref.points])


def test_gas_results_change_with_the_seed_entropy(serial_gas, tmp_path):
    other = run_sweep(parse_sweep({**GAS, "seed": 2008}), tmp_path / "o.sweep", workers=0)
    ds = xr.open_dataset(other.netcdf)
    assert np.all(ds.accel.values != serial_gas.accel.values)


def test_two_processes_equal_serial_bit_for_bit(serial_grain, serial_gas, tmp_path):
    summary = run_sweep(parse_sweep(GRAIN), tmp_path / "p.sweep", workers=2)
    assert summary.executor == "2 local processes"
    assert_bitwise_equal(xr.open_dataset(summary.netcdf).load(), serial_grain[1])
    summary = run_sweep(parse_sweep(GAS), tmp_path / "g.sweep", workers=2)
    assert_bitwise_equal(xr.open_dataset(summary.netcdf).load(), serial_gas)


def test_dask_local_cluster_equals_serial_bit_for_bit(serial_grain, serial_gas, tmp_path):
    """A real dask.distributed LocalCluster with 2 worker processes, via --scheduler."""
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster:
        address = cluster.scheduler_address
        summary = run_sweep(parse_sweep(GRAIN), tmp_path / "d.sweep", scheduler=address)
        gas = run_sweep(parse_sweep(GAS), tmp_path / "dg.sweep", scheduler=address)
    assert summary.executor.startswith("dask tcp://")
    assert summary.status == gas.status == "complete"
    ds = xr.open_dataset(summary.netcdf).load()
    pids = {w.split(":")[1] for w in ds.worker.values.ravel()}
    assert str(os.getpid()) not in pids  # computed on the cluster's workers
    assert_bitwise_equal(ds, serial_grain[1])
    assert_bitwise_equal(xr.open_dataset(gas.netcdf).load(), serial_gas)


def test_a_scheduler_without_workers_is_named_after_a_wait(tmp_path, monkeypatch):
    """A sweep waits for the scheduler's first worker (one started just before may not
    have registered yet), then refuses a scheduler that has none, naming it."""
    distributed = pytest.importorskip("distributed")
    from granflow.sweep import runner

    monkeypatch.setattr(runner, "WORKER_WAIT_S", 0.5)
    cluster = distributed.LocalCluster(n_workers=0, processes=False, dashboard_address=None)
    with cluster, pytest.raises(ValueError, match=r"has no workers after 0\.5 s"):
        run_sweep(parse_sweep(GRAIN), tmp_path / "n.sweep", scheduler=cluster.scheduler_address)


def test_resume_computes_only_missing_points(tmp_path):
    spec = parse_sweep(GRAIN)
    out = tmp_path / "r.sweep"
    first = run_sweep(spec, out, workers=0, max_points=3, netcdf=False)
    assert (first.computed, first.pending, first.status) == (3, 5, "incomplete")
    part = open_sweep(out)  # assembled on demand from the records
    assert (part.status.values == "pending").sum() == 5
    with pytest.raises(ValueError, match="already holds a sweep: pass --resume"):
        run_sweep(spec, out, workers=0)
    other = parse_sweep({**GRAIN, "seed": 12})
    with pytest.raises(ValueError, match="holds a different sweep \\(seed differs"):
        run_sweep(other, out, workers=0, resume=True)
    second = run_sweep(spec, out, workers=0, resume=True)
    assert (second.computed, second.skipped, second.status) == (5, 3, "complete")
    again = run_sweep(spec, out, workers=0, resume=True, retry_failed=True)
    assert again.computed == 4  # the 4 error points, only
    assert again.error == 4


def test_store_is_atomic_and_ignores_stale_temporaries(tmp_path):
    spec = parse_sweep(GRAIN)
    store = SweepStore(tmp_path / "s", spec)
    (store.points / ".00000002.json.999.tmp").write_text('{"index": 2, "stat')  # a kill mid-write
    store.write(tasks_mod.run_point(spec.computation, spec.point(0), spec.seed, 0))
    assert store.finished() == {0}
    SweepStore(tmp_path / "s", spec, resume=True)  # reopening alone removes nothing ...
    assert list(store.points.glob(".*.tmp"))
    assert store.remove_stale_temporaries()  # ... the runner does, under the lock
    assert not list(store.points.glob(".*.tmp"))
    rec = json.loads(store.record_path(0).read_text())
    assert rec["status"] == "ok"
    with pytest.raises(ValueError, match="index=8 is out of range"):
        store.write({**rec, "index": 8})


def _crash_some(params, seed):
    if params["x"] in {float(c) for c in params["crash"].split(",")}:
        os._exit(13)  # the worker process dies, as under the OOM killer
    return {"y": 2.0 * params["x"], "status": "ok", "reason": ""}


@pytest.mark.parametrize("crash", ["5", "2,5,6"])
def test_points_that_kill_their_worker_are_recorded_as_crashed(tmp_path, monkeypatch, crash):
    comp = tasks_mod.Computation(
        "test.crash",
        _crash_some,
        (
            tasks_mod.Param("x", "float", 0.0, "x"),
            tasks_mod.Param("crash", "str", "", "the x that kill their worker"),
        ),
        "test",
    )
    monkeypatch.setitem(tasks_mod.REGISTRY, comp.name, comp)
    # forked workers inherit this test's registry entry
    monkeypatch.setattr(runner_mod, "_mp_context", lambda *_: multiprocessing.get_context("fork"))
    spec = parse_sweep(
        {"computation": "test.crash", "fixed": {"crash": crash}, "axes": {"x": "0:9:10"}}
    )
    summary = run_sweep(spec, tmp_path / "c.sweep", workers=2)
    crashed = [float(c) for c in crash.split(",")]
    assert summary.status == "complete"
    assert (summary.ok, summary.crashed) == (10 - len(crashed), len(crashed))
    ds = xr.open_dataset(summary.netcdf)
    status = ds.status.values
    np.testing.assert_array_equal(ds.x.values[status == "crashed"], crashed)
    assert all("died" in r for r in ds.reason.values[status == "crashed"])
    good = status == "ok"
    np.testing.assert_array_equal(ds.y.values[good], 2.0 * ds.x.values[good])


class _PoolBreakingAtSubmit(Executor):
    """The first pool breaks at its 3rd submit, as a pool whose worker just died."""

    created = 0

    def __init__(self):
        type(self).created += 1
        self.first = type(self).created == 1
        self.submitted = 0

    def submit(self, fn, /, *args, **kwargs):
        self.submitted += 1
        if self.first and self.submitted == 3:
            raise BrokenProcessPool("a process in the pool died")
        fut = Future()
        fut.set_result(fn(*args, **kwargs))
        return fut

    def shutdown(self, wait=True, *, cancel_futures=False):
        pass


def test_a_pool_breaking_at_submit_is_rebuilt_and_nothing_recomputed(tmp_path, monkeypatch):
    monkeypatch.setattr(runner_mod, "_pool", lambda n, preload: _PoolBreakingAtSubmit())
    spec = parse_sweep(
        {"computation": "continuum.incline", "fixed": {"h": 0.01}, "axes": {"alpha_deg": "22:30:8"}}
    )
    summary = run_sweep(spec, tmp_path / "b.sweep", workers=2)
    assert _PoolBreakingAtSubmit.created == 2
    assert (summary.computed, summary.ok, summary.status) == (8, 8, "complete")


class _FailingFutures(Executor):
    """An executor whose futures for odd points raise, as dask's do after KilledWorker."""

    def submit(self, fn, /, *args, **kwargs):
        fut = Future()
        index = args[3]
        if index % 2:
            fut.set_exception(RuntimeError(f"worker lost while computing point {index}"))
        else:
            fut.set_result(fn(*args, **kwargs))
        return fut


def test_a_future_that_raises_is_recorded_as_crashed(tmp_path):
    spec = parse_sweep(
        {"computation": "continuum.incline", "fixed": {"h": 0.01}, "axes": {"alpha_deg": "22:30:6"}}
    )
    summary = run_sweep(spec, tmp_path / "f.sweep", executor=_FailingFutures())
    assert (summary.ok, summary.crashed, summary.status) == (3, 3, "complete")
    ds = xr.open_dataset(summary.netcdf)
    assert list(ds.status.values) == ["ok", "crashed"] * 3
    assert ds.reason.values[1] == "RuntimeError: worker lost while computing point 1"
    resumed = run_sweep(spec, tmp_path / "f.sweep", workers=0, resume=True, retry_failed=True)
    assert (resumed.computed, resumed.ok) == (3, 6)


def test_a_sweep_being_written_is_locked(tmp_path):
    import fcntl

    spec = parse_sweep(GRAIN)
    out = tmp_path / "l.sweep"
    run_sweep(spec, out, workers=0, max_points=1, netcdf=False)
    with (out / ".lock").open("w") as fh:
        fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)  # as a running sweep holds it
        with pytest.raises(ValueError, match="being written by another running sweep"):
            run_sweep(spec, out, workers=0, resume=True)
    assert run_sweep(spec, out, workers=0, resume=True).status == "complete"
    with pytest.raises(ValueError, match="is not a sweep directory"):
        open_sweep(tmp_path)
