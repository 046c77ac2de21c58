"""The named steps of the sweep runner and of the front task, each tested alone."""

import math
import os
from concurrent.futures import Executor, Future
from concurrent.futures.process import BrokenProcessPool
from types import SimpleNamespace

import pytest

from granflow.sweep import runner as runner_mod
from granflow.sweep import tasks as tasks_mod
from granflow.sweep.grid import parse_sweep
from granflow.sweep.store import SweepStore

# --- the runner ------------------------------------------------------------------------


def _double(params, seed):
    return {"y": 2.0 * params["x"], "status": "ok", "reason": ""}


@pytest.fixture
def spec(monkeypatch):
    """Six points of an instant computation, registered for this test only."""
    comp = tasks_mod.Computation(
        "test.double", _double, (tasks_mod.Param("x", "float", 0.0, "x"),), "test"
    )
    monkeypatch.setitem(tasks_mod.REGISTRY, comp.name, comp)
    return parse_sweep({"computation": "test.double", "axes": {"x": "0:5:6"}})


def _record(i: int, status: str) -> dict:
    return {**runner_mod._crash_record(i, "test"), "status": status}


class _Held(Executor):
    """Futures that stay pending until the test sets them; counts the shutdowns."""

    def __init__(self):
        self.futures: list[tuple[int, Future]] = []
        self.shutdowns = 0

    def submit(self, fn, /, *args, **kwargs):
        fut = Future()
        self.futures.append((args[3], fut))
        return fut

    def shutdown(self, wait=True, *, cancel_futures=False):
        self.shutdowns += 1


@pytest.mark.parametrize(
    ("workers", "scheduler", "executor", "match"),
    [
        (-1, None, None, "workers=-1 is out of range"),
        (1.5, None, None, "workers=1.5 is out of range"),
        (True, None, None, "workers=True is out of range"),
        (None, "tcp://x:1", _Held(), "at most one of scheduler and executor"),
    ],
)
def test_check_arguments_rejects(workers, scheduler, executor, match):
    with pytest.raises(ValueError, match=match):
        runner_mod._check_arguments(workers, scheduler, executor)


@pytest.mark.parametrize("workers", [None, 0, 3, 2.0])
def test_check_arguments_accepts(workers):
    runner_mod._check_arguments(workers, None, None)


def test_plan_of_a_new_sweep_is_every_point(spec, tmp_path):
    plan = runner_mod._plan(
        spec, SweepStore(tmp_path / "s", spec), retry_failed=False, max_points=None
    )
    assert plan == runner_mod._Plan(
        [0, 1, 2, 3, 4, 5], {"ok": 0, "failed": 0, "error": 0, "crashed": 0}, 0
    )


def _store_with_records(spec, path) -> SweepStore:
    store = SweepStore(path, spec)
    for i, status in {0: "ok", 1: "failed", 3: "error", 4: "crashed", 5: "ok"}.items():
        store.write(_record(i, status))
    return SweepStore(path, spec, resume=True)


def test_plan_on_resume_skips_every_record(spec, tmp_path):
    store = _store_with_records(spec, tmp_path / "s")
    plan = runner_mod._plan(spec, store, retry_failed=False, max_points=None)
    assert plan.todo == [2]
    assert plan.counts == {"ok": 2, "failed": 1, "error": 1, "crashed": 1}
    assert plan.skipped == 5


def test_plan_with_retry_failed_redoes_all_but_ok(spec, tmp_path):
    store = _store_with_records(spec, tmp_path / "s")
    plan = runner_mod._plan(spec, store, retry_failed=True, max_points=None)
    assert plan.todo == [1, 2, 3, 4]
    assert plan.counts == {"ok": 2, "failed": 0, "error": 0, "crashed": 0}
    assert plan.skipped == 2


@pytest.mark.parametrize(
    ("max_points", "todo"), [(2, [0, 1]), (0, []), (-3, []), (9, list(range(6)))]
)
def test_plan_takes_at_most_max_points_in_index_order(spec, tmp_path, max_points, todo):
    store = SweepStore(tmp_path / "s", spec)
    assert runner_mod._plan(spec, store, retry_failed=False, max_points=max_points).todo == todo


def _no_pool(n, preload):
    raise AssertionError("no process pool may be started here")


def test_open_executor_workers_0_is_serial_and_starts_no_pool(spec, monkeypatch):
    monkeypatch.setattr(runner_mod, "_pool", _no_pool)
    ex = runner_mod._open_executor(spec, [0, 1], workers=0, scheduler=None, executor=None)
    assert isinstance(ex.executor, runner_mod._Serial)
    assert (ex.label, ex.slots, ex.pool, ex.client) == ("serial (in process)", 1, None, None)


def test_open_executor_with_nothing_to_compute_starts_no_pool(spec, monkeypatch):
    monkeypatch.setattr(runner_mod, "_pool", _no_pool)
    ex = runner_mod._open_executor(spec, [], workers=4, scheduler=None, executor=None)
    assert isinstance(ex.executor, runner_mod._Serial)
    assert (ex.label, ex.pool) == ("none (nothing to compute)", None)


def test_open_executor_given_is_used_and_never_shut_down(spec, monkeypatch):
    monkeypatch.setattr(runner_mod, "_pool", _no_pool)
    given = _Held()
    with runner_mod._open_executor(spec, [0], workers=2, scheduler=None, executor=given) as ex:
        assert ex.executor is given
        assert (ex.label, ex.slots, ex.pool) == ("_Held", 2 * (os.cpu_count() or 1), None)
    assert given.shutdowns == 0


def test_open_executor_local_pool_is_ours_rebuilt_and_shut_down(spec, monkeypatch):
    made: list[tuple[int, tuple, _Held]] = []

    def pool(n, preload):
        made.append((n, preload, _Held()))
        return made[-1][2]

    monkeypatch.setattr(runner_mod, "_pool", pool)
    with runner_mod._open_executor(spec, [0], workers=3, scheduler=None, executor=None) as ex:
        assert (ex.label, ex.slots, ex.executor, ex.pool) == (
            "3 local processes",
            6,
            made[0][2],
            made[0][2],
        )
        ex.rebuild()
        assert made[0][2].shutdowns == 1
        assert len(made) == 2
        assert made[1][:2] == made[0][:2]
        assert ex.executor is ex.pool is made[1][2]
    assert (made[0][2].shutdowns, made[1][2].shutdowns) == (1, 1)


def _flight(spec, executor, todo, *, owned=False, slots=2):
    ex = runner_mod._Executor(executor, "test", slots, pool=executor if owned else None)
    finished: list[dict] = []
    return runner_mod._InFlight(spec, ex, todo, finished.append), finished


def test_in_flight_runs_every_point_once(spec):
    flight, finished = _flight(spec, runner_mod._Serial(), [4, 0, 2])
    while flight.busy:
        flight.fill()
        flight.collect()
    # futures that finish together come back in no set order
    assert sorted((r["index"], r["status"], r["outputs"]["y"]) for r in finished) == [
        (0, "ok", 0.0),
        (2, "ok", 4.0),
        (4, "ok", 8.0),
    ]


def test_in_flight_keeps_at_most_slots_in_flight(spec):
    held = _Held()
    flight, _ = _flight(spec, held, [0, 1, 2, 3], slots=3)
    flight.fill()
    assert [i for i, _ in held.futures] == [0, 1, 2]
    assert list(flight.queue) == [3]


def test_in_flight_records_a_future_that_raises_as_crashed(spec):
    held = _Held()
    flight, finished = _flight(spec, held, [0, 1])
    flight.fill()
    held.futures[0][1].set_exception(RuntimeError("worker lost"))
    held.futures[1][1].set_result(_record(1, "ok"))
    flight.collect()
    assert sorted((r["index"], r["status"], r["reason"]) for r in finished) == [
        (0, "crashed", "RuntimeError: worker lost"),
        (1, "ok", "test"),
    ]
    assert not flight.busy


def test_a_broken_executor_not_ours_is_never_rebuilt(spec):
    held = _Held()
    flight, finished = _flight(spec, held, [0, 1, 2])
    flight.fill()
    held.futures[0][1].set_result(_record(0, "ok"))
    held.futures[1][1].set_exception(BrokenProcessPool("died"))
    with pytest.raises(RuntimeError, match="the executor broke"):
        flight.collect()
    assert [(r["index"], r["status"]) for r in finished] == [(0, "ok"), (1, "crashed")]
    assert held.shutdowns == 0


def test_a_broken_pool_is_rebuilt_and_its_points_run_again_alone(spec):
    old, new = _Held(), _Held()
    flight, finished = _flight(spec, old, [0, 1, 2, 3], owned=True)
    flight.ex.rebuild = lambda: setattr(flight.ex, "executor", new)  # as _Executor.rebuild
    flight.fill()  # 0 and 1 in flight
    old.futures[1][1].set_exception(BrokenProcessPool("died"))
    flight.collect()  # 1 broke; 0 is still in flight, so both are suspects
    assert list(flight.suspects) == [0, 1]
    assert not finished
    assert not flight.pending
    flight.fill()
    assert [i for i, _ in new.futures] == [0]  # a suspect alone, nothing queued with it
    assert flight.solo
    new.futures[0][1].set_result(_record(0, "ok"))
    flight.collect()
    flight.fill()
    assert [i for i, _ in new.futures] == [0, 1]
    new.futures[1][1].set_exception(BrokenProcessPool("died again"))
    flight.collect()  # it ran alone: it kills its worker
    assert [(r["index"], r["status"]) for r in finished] == [(0, "ok"), (1, "crashed")]
    assert "died computing it" in finished[1]["reason"]
    flight.fill()  # back to the queue, up to the slots
    assert [i for i, _ in new.futures[2:]] == [2, 3]


def test_a_pool_broken_at_submit_gets_the_point_back(spec):
    class _Broken(_Held):
        def submit(self, fn, /, *args, **kwargs):
            raise BrokenProcessPool("died")

    flight, finished = _flight(spec, _Broken(), [0, 1], owned=True)
    rebuilt = []
    flight.ex.rebuild = lambda: rebuilt.append(True)
    assert flight.submit(flight.queue.popleft(), flight.queue) is False
    assert list(flight.queue) == [0, 1]
    assert rebuilt == [True]
    assert not finished


def test_a_pool_that_keeps_breaking_with_nothing_running_gives_up(spec):
    flight, _ = _flight(spec, _Held(), [], owned=True)
    flight.ex.rebuild = lambda: None
    for _ in range(3):
        flight.pool_broke([])
    with pytest.raises(RuntimeError, match="keeps breaking with no point running"):
        flight.pool_broke([])


def test_summary_counts_and_status(spec, tmp_path):
    store = SweepStore(tmp_path / "s", spec)
    plan = runner_mod._Plan([2, 3], {"ok": 1, "failed": 1, "error": 0, "crashed": 0}, 2)
    with runner_mod._Tally(spec, store, plan, quiet=True) as tally:
        tally.finish(_record(2, "ok"))
        tally.finish(_record(3, "error"))
    assert store.finished() == {2, 3}
    s = runner_mod._summary(spec, tmp_path / "s", None, tally, plan, "test", 0.0)
    assert (s.computed, s.skipped, s.ok, s.failed, s.error, s.pending) == (2, 2, 2, 1, 1, 2)
    assert s.status == "incomplete"
    assert s.message == "4/6 points done (2 failed), 2 computed in this run, 2 found finished"


# --- the front task --------------------------------------------------------------------

FRONT = tasks_mod.get_computation("continuum.front")


def _front(**given):
    return {**FRONT.resolve(given), "_given": tuple(given)}


@pytest.mark.parametrize(
    ("given", "match"),
    [
        ({"scenario": "rigid", "bed": 3.0}, r"\['bed'\] do not apply to scenario='rigid'$"),
        (
            {"scenario": "erodible", "h_inf": 1.0, "release_depth": 1.0},
            r"\['h_inf', 'release_depth'\] do not apply .* with trigger='feed'",
        ),
        ({"scenario": "erodible", "trigger": "release", "h_in": 1.0}, r"\['h_in'\]"),
    ],
)
def test_check_front_params_names_the_stray_ones(given, match):
    with pytest.raises(ValueError, match=match):
        tasks_mod._check_front_params(_front(**given))


def test_check_front_params_accepts_defaults_not_given():
    tasks_mod._check_front_params(_front(scenario="erodible", trigger="release"))


def _measurement(**kw):
    m = {
        "band": (0.02, 0.2),
        "x_front": [1.0, 5.0],
        "front_speed": 0.5,
        "front_speed_stderr": 0.01,
        "front_slope_deg": 26.0,
        "front_slope_tan": 0.49,
        "front_slope_geometric_deg": 27.0,
        "interface_slope_deg": math.nan,
        "interface_slope_tan": math.nan,
        "interface_slope_geometric_deg": math.nan,
        "slope_drift_deg": (0.1, math.nan),
        "status": 1,
        "message": "no interface slope",
    }
    return SimpleNamespace(**{**m, **kw})


def test_front_measurement_says_why_a_slope_is_missing():
    out = tasks_mod._front_measurement(_measurement(), "rigid")
    assert (out["front_position"], out["speed_status"]) == (5.0, "measured")
    assert out["front_slope_status"] == "measured"
    assert out["interface_slope_status"] == "no_interface: rigid incline"
    assert out["measure_status"] == "partial"
    m = _measurement(front_slope_tan=math.nan, front_speed=math.nan, status=7)
    out = tasks_mod._front_measurement(m, "erodible")
    assert (
        out["front_slope_status"] == "not_resolved: fewer than 3 cells in the band 0.02-0.2 h_ref"
    )
    assert out["interface_slope_status"] == "no_interface: no eroded wedge behind the front"
    assert (out["speed_status"], out["measure_status"]) == ("no_speed", "unknown")


def test_front_wave_statuses():
    none = tasks_mod._front_wave(SimpleNamespace(wave=None))
    assert math.isnan(none["wave_speed"])
    assert none["wave_status"].startswith("none:")
    wave = SimpleNamespace(c=1.5, status=0, message="")
    ok = tasks_mod._front_wave(SimpleNamespace(wave=wave, shape_error=0.01))
    assert ok == {"wave_speed": 1.5, "shape_error": 0.01, "wave_status": "ok"}
    unmeasured = tasks_mod._front_wave(SimpleNamespace(wave=wave, shape_error=math.nan))
    assert unmeasured["wave_status"] == "ok; shape_error not measured (no front inside the domain)"
    bad = SimpleNamespace(c=1.5, status=1, message="no root")
    assert tasks_mod._front_wave(SimpleNamespace(wave=bad, shape_error=0.01))["wave_status"] == (
        "failed: no root"
    )


def test_front_reason_explains_a_nan_drift_of_a_measured_slope():
    res = SimpleNamespace(message="reached t_end", measurement=_measurement())
    assert tasks_mod._front_reason(res) == "reached t_end; measurement: no interface slope"
    res.measurement.slope_drift_deg = (math.nan, math.nan)  # the front slope is measured
    assert tasks_mod._front_reason(res) == (
        "reached t_end; measurement: no interface slope; front_slope_drift_deg is NaN: "
        "the slope was not measured a quarter of the snapshots earlier"
    )


def test_front_rheology_used_reports_the_overrides():
    params = _front(mu_d=0.2, mu_inf=0.45)
    used = tasks_mod._front_rheology_used(tasks_mod._front_rheology(params), 2.0)
    assert (used["used_mu_d"], used["used_mu_inf"]) == (0.2, 0.45)
    assert used["mu_d_layer"] == 0.2  # no thickness law: mu_d whatever the layer
    assert used["atan_mu_inf_deg"] == math.degrees(math.atan(0.45))


SMALL = {"cells": 40, "length": 20.0}


@pytest.mark.parametrize(
    ("given", "layer"),
    [({"scenario": "rigid", "h_inf": 1.5}, 1.5), ({"scenario": "erodible", "bed": 3.0}, 3.0)],
)
def test_front_scenario_returns_the_run_and_its_layer(given, layer):
    params = _front(**given, **SMALL)
    res, got = tasks_mod._front_scenario(params, tasks_mod._front_rheology(params))
    assert got == layer
    assert res.setup["dx"] == 0.5
    if given["scenario"] == "erodible":
        assert res.wave is None
        assert res.setup["t_end"] == 0.75 * SMALL["length"]
    else:
        assert res.wave is not None


def test_front_task_record_keeps_its_keys_in_order():
    out = tasks_mod.front_task(_front(scenario="rigid", **SMALL), None)
    assert list(out) == [
        "solver_status",
        "front_position",
        "front_speed",
        "front_speed_stderr",
        "speed_status",
        "front_slope_deg",
        "front_slope_tan",
        "front_slope_geometric_deg",
        "front_slope_status",
        "interface_slope_deg",
        "interface_slope_tan",
        "interface_slope_geometric_deg",
        "interface_slope_status",
        "front_slope_drift_deg",
        "interface_slope_drift_deg",
        "measure_status",
        "measure_message",
        "mass_error",
        "min_h",
        "steps",
        "retries",
        "t_final",
        "dx",
        "used_mu_d",
        "used_mu_inf",
        "used_mu_s",
        "atan_mu_d_deg",
        "atan_mu_inf_deg",
        "mu_d_layer",
        "atan_mu_d_layer_deg",
        "wave_speed",
        "shape_error",
        "wave_status",
        "gas_mass",
        "ejected_mass",
        "landed_mass",
        "ejected_flux",
        "exchange_number",
        "status",
        "reason",
    ]
    assert (out["solver_status"], out["status"]) == ("completed", "ok")
