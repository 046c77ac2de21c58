"""Run a sweep on a ``concurrent.futures`` executor: local processes or a Dask cluster.

The runner writes no scheduler of its own. It submits
:func:`granflow.sweep.tasks.run_point` for every unfinished grid point to

* a :class:`concurrent.futures.ProcessPoolExecutor` with ``workers`` processes
  (the default, one per core), or
* the executor of a :class:`dask.distributed.Client` connected to ``scheduler``
  (``Client(address).get_executor()``), or
* any executor passed in, or none at all (``workers=0``: in this process, serially).

It keeps at most a few tasks per worker in flight and writes each result as soon as
it arrives (:class:`granflow.sweep.store.SweepStore`), so a kill loses at most the
points in flight, which ``resume=True`` computes again; finished points are never
recomputed. The result of a point depends only on its parameters and its seed
``SeedSequence(seed, spawn_key=(index,))``, hence not on the executor nor on the
number of workers.

Failures: a point whose computation raises or does not converge comes back as a
record ("error" / "failed") from the worker. If a worker process dies (a crash, the
OOM killer), a process pool is rebuilt and the points that were in flight are run
again one at a time, so that the point that kills a worker alone is recorded as
"crashed" and the others are computed; Dask reschedules lost tasks itself and
reports a point that keeps killing workers, recorded as "crashed".
"""

from __future__ import annotations

import contextlib
import fcntl
import multiprocessing
import os
import sys
import time
from collections import deque
from collections.abc import Callable, Iterator
from concurrent.futures import FIRST_COMPLETED, Executor, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from granflow.sweep.grid import SweepSpec
from granflow.sweep.store import SweepStore
from granflow.sweep.tasks import get_computation, run_point


@dataclass(frozen=True)
class SweepSummary:
    """What a run did. ``computed`` counts points computed by this run only."""

    out: str
    netcdf: str | None
    computation: str
    points: int
    computed: int
    skipped: int
    ok: int
    failed: int
    error: int
    crashed: int
    pending: int
    executor: str
    elapsed_s: float
    status: str  # "complete" | "incomplete"
    message: str
    rejected: tuple[dict[str, str], ...] = ()  # unsound records moved aside, recomputed

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


class _Serial(Executor):
    """Runs each task in this process at submit time (``workers=0``)."""

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Future:
        fut: Future = Future()
        try:
            fut.set_result(fn(*args, **kwargs))
        except BaseException as exc:  # pragma: no cover - run_point does not raise
            fut.set_exception(exc)
        return fut


def _has_granflow() -> bool:
    import importlib.util

    return importlib.util.find_spec("granflow.sweep.tasks") is not None


def _mp_context(preload: tuple[str, ...] = ()) -> multiprocessing.context.BaseContext:
    """Forkserver where available (else spawn): workers are not forks of a process
    holding threads (tqdm, dask); the server imports ``preload`` once, so the workers
    forked from it start with the computation's modules (scipy, ...) already loaded."""
    if "forkserver" not in multiprocessing.get_all_start_methods():
        return multiprocessing.get_context("spawn")
    ctx = multiprocessing.get_context("forkserver")
    ctx.set_forkserver_preload(["granflow.sweep.tasks", *preload])  # used when it starts
    return ctx


def _pool(n: int, preload: tuple[str, ...]) -> ProcessPoolExecutor:
    return ProcessPoolExecutor(max_workers=n, mp_context=_mp_context(preload))


@contextlib.contextmanager
def _lock(path: Path) -> Iterator[None]:
    """Exclusive lock on the sweep directory, released even on SIGKILL (flock).

    ValueError naming the lock file if it cannot be opened (a read-only folder).
    """
    try:
        fh = (path / ".lock").open("a")
    except OSError as exc:
        msg = (
            f"out={str(path)!r}: cannot take the lock {str(path / '.lock')!r} "
            f"({exc.strerror}): the sweep folder must be writable"
        )
        raise ValueError(msg) from None
    try:
        fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        fh.close()
        msg = f"out={str(path)!r} is being written by another running sweep"
        raise ValueError(msg) from None
    try:
        yield
    finally:
        fcntl.flock(fh, fcntl.LOCK_UN)
        fh.close()


def _crash_record(index: int, reason: str) -> dict[str, Any]:
    return {
        "index": index,
        "status": "crashed",
        "reason": reason,
        "outputs": {},
        "elapsed_s": float("nan"),
        "cpu_s": float("nan"),
        "worker": "",
        "warnings": "",
    }


def run_sweep(
    spec: SweepSpec,
    out: str | Path,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    executor: Executor | None = None,
    resume: bool = False,
    retry_failed: bool = False,
    quiet: bool = True,
    netcdf: bool = True,
    max_points: int | None = None,
) -> SweepSummary:
    """Compute every unfinished point of ``spec`` and store it in the directory ``out``.

    Parameters
    ----------
    spec : SweepSpec
        The sweep (see :func:`granflow.sweep.grid.load_sweep`).
    out : str or Path
        Sweep directory (:class:`granflow.sweep.store.SweepStore`).
    workers : int or None
        Local worker processes (default: the number of cores); 0 runs serially in
        this process. Ignored with ``scheduler`` or ``executor``.
    scheduler : str or None
        Address of a Dask scheduler, e.g. ``"tcp://10.0.0.1:8786"``.
    executor : concurrent.futures.Executor or None
        Use this executor (e.g. ``Client(cluster).get_executor()``); not shut down.
    resume : bool
        Continue a sweep already in ``out``; points with a record are not recomputed.
    retry_failed : bool
        With ``resume``: also recompute points recorded as failed, error or crashed.
    quiet : bool
        No progress bar.
    netcdf : bool
        Write ``out/results.nc`` at the end.
    max_points : int or None
        Compute at most this many points in this run (the rest stays pending).

    Returns
    -------
    SweepSummary

    Raises
    ------
    ValueError
        Bad ``workers``, ``out`` holding another sweep or locked by a running one,
        an unreachable scheduler or workers without granflow.
    """
    t0 = time.perf_counter()
    out = Path(out)
    _check_arguments(workers, scheduler, executor)
    _check_out(out, resume)
    out.mkdir(parents=True, exist_ok=True)
    with _lock(out):  # before anything in OUT is written, moved or removed
        store = SweepStore(out, spec, resume=resume)
        store.remove_stale_temporaries()
        rejected = store.reject(store.scan()[1]) if resume else []
        plan = _plan(spec, store, retry_failed=retry_failed, max_points=max_points)
        ex = _open_executor(
            spec, plan.todo, workers=workers, scheduler=scheduler, executor=executor
        )
        # closed in this order on the way out, also on an error: the bar, then the executor
        with ex, _Tally(spec, store, plan, quiet) as tally:
            flight = _InFlight(spec, ex, plan.todo, tally.finish)
            while flight.busy:
                flight.fill()
                flight.collect()
        nc = str(store.write_netcdf()) if netcdf else None
    return _summary(spec, out, nc, tally, plan, ex.label, t0, rejected)


def _check_out(out: Path, resume: bool) -> None:
    """ValueError for an ``out`` that is a file, or that holds no sweep to resume."""
    if out.exists() and not out.is_dir():
        msg = f"out={str(out)!r} exists and is not a directory"
        raise ValueError(msg)
    if resume and not (out / "spec.json").is_file():
        where = "does not exist" if not out.exists() else "holds no sweep (no spec.json)"
        msg = f"out={str(out)!r} {where}: nothing to resume (run without --resume to start)"
        raise ValueError(msg)


@dataclass(frozen=True)
class _Plan:
    """What a run computes: ``todo``, in index order; ``skipped`` points found finished."""

    todo: list[int]
    counts: dict[str, int]  # the records found finished, by status
    skipped: int


def _check_arguments(workers: int | None, scheduler: str | None, executor: Executor | None) -> None:
    """ValueError for a bad ``workers``, or for both a scheduler and an executor."""
    if sum(x is not None for x in (scheduler, executor)) > 1:
        msg = "give at most one of scheduler and executor"
        raise ValueError(msg)
    if workers is not None and (
        isinstance(workers, bool) or int(workers) != workers or workers < 0
    ):
        msg = f"workers={workers!r} is out of range: workers must be an integer >= 0"
        raise ValueError(msg)


def _plan(
    spec: SweepSpec, store: SweepStore, *, retry_failed: bool, max_points: int | None
) -> _Plan:
    """The points with no record (with ``retry_failed`` also those not "ok"), at most
    ``max_points`` of them, and the counts of the records kept as finished."""
    records = list(store.records())
    done = {r["index"] for r in records}
    if retry_failed:
        done -= {r["index"] for r in records if r["status"] != "ok"}
    todo = [i for i in range(spec.size) if i not in done]
    if max_points is not None:
        todo = todo[: max(0, int(max_points))]
    counts = {"ok": 0, "failed": 0, "error": 0, "crashed": 0}
    for r in records:
        if r["index"] in done:
            counts[r["status"]] += 1
    return _Plan(todo, counts, len(done))


@dataclass
class _Executor:
    """The executor of a run, its label, its slots (tasks kept in flight) and what the
    run opened and so closes: a local process pool (``pool``, rebuilt when it breaks)
    or a Dask client. An executor passed in is neither rebuilt nor shut down."""

    executor: Executor
    label: str
    slots: int
    pool: ProcessPoolExecutor | None = None
    client: Any = None  # a dask.distributed Client
    n_local: int = 0
    preload: tuple[str, ...] = ()

    def rebuild(self) -> None:
        """Shut the broken local pool down and start a new one of the same size."""
        assert self.pool is not None
        self.pool.shutdown(wait=True, cancel_futures=True)
        self.pool = self.executor = _pool(self.n_local, self.preload)

    def close(self) -> None:
        if self.pool is not None:
            self.pool.shutdown(wait=True, cancel_futures=True)
        if self.client is not None:
            self.client.close()

    def __enter__(self) -> _Executor:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()


def _open_executor(
    spec: SweepSpec,
    todo: list[int],
    *,
    workers: int | None,
    scheduler: str | None,
    executor: Executor | None,
) -> _Executor:
    """The given executor, else a Dask client's, else serial (``workers=0`` or nothing
    to compute), else a pool of ``workers`` local processes (default: one per core)."""
    preload = get_computation(spec.computation).modules
    if executor is not None:
        return _Executor(executor, type(executor).__name__, 2 * (os.cpu_count() or 1))
    if scheduler is not None:
        client = _connect(scheduler)
        dask_ex = client.get_executor()
        nthreads = sum(client.nthreads().values()) or 1
        label = f"dask {scheduler} ({nthreads} threads)"
        return _Executor(dask_ex, label, 2 * nthreads, client=client)
    if not todo:
        return _Executor(_Serial(), "none (nothing to compute)", 1)
    if workers == 0:
        return _Executor(_Serial(), "serial (in process)", 1)
    n = workers or os.cpu_count() or 1
    pool = _pool(n, preload)
    return _Executor(pool, f"{n} local processes", 2 * n, pool=pool, n_local=n, preload=preload)


class _Tally:
    """Writes each record as it arrives, counts the records by status and the points
    computed by this run, and shows them on a progress bar (erased on close)."""

    def __init__(self, spec: SweepSpec, store: SweepStore, plan: _Plan, quiet: bool) -> None:
        from tqdm import tqdm

        self.size, self.store = spec.size, store
        self.counts = dict(plan.counts)
        self.computed = 0
        self.bar = tqdm(
            total=spec.size,
            initial=plan.skipped,
            disable=quiet,
            file=sys.stderr,
            unit="pt",
            desc=spec.computation,
            dynamic_ncols=True,
            leave=False,  # erased when done, like every granflow bar; a summary follows
        )

    def finish(self, rec: dict[str, Any]) -> None:
        """Store one point's record and count it."""
        self.store.write(rec)
        self.counts[rec["status"]] += 1
        self.computed += 1
        self.bar.set_postfix(
            done=sum(self.counts.values()),
            failed=self.counts["failed"] + self.counts["error"] + self.counts["crashed"],
            remaining=self.size - sum(self.counts.values()),
            refresh=False,
        )
        self.bar.update(1)

    def __enter__(self) -> _Tally:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.bar.close()


class _InFlight:
    """The points still to compute and those in flight on an executor that may break.

    Queued points are kept up to ``slots`` in flight. When a local pool breaks, the
    points that were in flight become suspects and run again one at a time (``solo``:
    nothing else is submitted meanwhile), so that the one that kills its worker is
    recorded as "crashed" and the others are computed.
    """

    def __init__(
        self,
        spec: SweepSpec,
        ex: _Executor,
        todo: list[int],
        finish: Callable[[dict[str, Any]], None],
    ) -> None:
        self.spec, self.ex, self.finish = spec, ex, finish
        self.queue = deque(todo)
        self.suspects: deque[int] = deque()  # in flight when a process pool broke
        self.pending: dict[Future, int] = {}
        self.solo = False  # a suspect runs alone: nothing else is submitted meanwhile
        self.rebuilds = 0  # consecutive pool breaks with no point in flight

    @property
    def busy(self) -> bool:
        """Points remain queued, suspected or in flight."""
        return bool(self.queue or self.suspects or self.pending)

    def fill(self) -> None:
        """Submit the next suspect alone once nothing is in flight, else queued points
        until the slots are full."""
        if not self.pending:
            self.solo = False
        if self.suspects and not self.pending:
            self.solo = self.submit(self.suspects.popleft(), self.suspects)
        while (
            self.queue and not self.suspects and not self.solo and len(self.pending) < self.ex.slots
        ):
            if not self.submit(self.queue.popleft(), self.queue):
                break

    def submit(self, i: int, origin: deque[int]) -> bool:
        """Submit point ``i``; False if the pool broke meanwhile (``i`` back in ``origin``)."""
        try:
            fut = self.ex.executor.submit(
                run_point, self.spec.computation, self.spec.point(i), self.spec.seed, i
            )
        except BrokenProcessPool:  # the pool broke since the last wait
            origin.appendleft(i)  # it never ran
            self.pool_broke([])
            return False
        self.pending[fut] = i
        return True

    def collect(self) -> None:
        """Wait for at least one point in flight and record every finished one."""
        if not self.pending:
            return
        finished, _ = wait(list(self.pending), return_when=FIRST_COMPLETED)
        broken: list[int] = []
        for fut in finished:
            i = self.pending.pop(fut)
            try:
                rec = fut.result()
            except BrokenProcessPool:
                broken.append(i)
            except Exception as exc:  # e.g. dask KilledWorker: recorded, not lost
                self.finish(_crash_record(i, f"{type(exc).__name__}: {exc}"))
            else:
                self.finish(rec)
        if broken:
            self.pool_broke(broken)

    def pool_broke(self, in_flight: list[int]) -> None:
        """Rebuild a broken process pool; isolate the points that were in flight.

        RuntimeError if the executor is not ours (its points in flight recorded as
        "crashed") or if our pool keeps breaking with no point in flight.
        """
        for fut, i in list(self.pending.items()):  # a broken pool fails all but the finished
            if fut.done() and not fut.cancelled() and fut.exception() is None:
                self.finish(fut.result())
            else:
                in_flight.append(i)
        self.pending.clear()
        if self.ex.pool is None:
            for i in in_flight:
                self.finish(_crash_record(i, "the executor broke while computing it"))
            msg = "the executor broke (a worker died); finished points are saved"
            raise RuntimeError(msg)
        self.rebuilds = self.rebuilds + 1 if not in_flight else 0
        if self.rebuilds > 3:  # broke with nothing running, again and again: give up
            msg = "the local worker pool keeps breaking with no point running"
            raise RuntimeError(msg)
        self.ex.rebuild()
        if len(in_flight) == 1:  # it ran alone: it is the one that kills its worker
            self.finish(_crash_record(in_flight[0], "the worker process died computing it"))
        else:
            self.suspects.extend(sorted(in_flight))


def _summary(
    spec: SweepSpec,
    out: Path,
    nc: str | None,
    tally: _Tally,
    plan: _Plan,
    label: str,
    t0: float,
    rejected: list[dict[str, str]] | None = None,
) -> SweepSummary:
    """The summary of a run from its final counts."""
    counts = tally.counts
    done = sum(counts.values())
    pending = spec.size - done
    failed = counts["failed"] + counts["error"] + counts["crashed"]
    message = (
        f"{done}/{spec.size} points done ({failed} failed), "
        f"{tally.computed} computed in this run, {plan.skipped} found finished"
    )
    if rejected:
        message += f", {len(rejected)} unsound record(s) moved to {out / 'rejected'} and recomputed"
    return SweepSummary(
        out=str(out),
        netcdf=nc,
        computation=spec.computation,
        points=spec.size,
        computed=tally.computed,
        skipped=plan.skipped,
        ok=counts["ok"],
        failed=counts["failed"],
        error=counts["error"],
        crashed=counts["crashed"],
        pending=pending,
        executor=label,
        elapsed_s=time.perf_counter() - t0,
        status="complete" if pending == 0 else "incomplete",
        message=message,
        rejected=tuple(rejected or ()),
    )


WORKER_WAIT_S = 10.0  # how long a sweep waits for the scheduler's first worker


def _connect(address: str) -> Any:
    """A dask.distributed Client on ``address`` whose workers can import granflow."""
    try:
        from distributed import Client
    except ImportError:
        msg = "--scheduler needs dask.distributed: pip install 'granflow[cluster]'"
        raise ValueError(msg) from None
    try:
        client = Client(address, timeout="10s")
    except (OSError, TimeoutError) as exc:
        msg = f"scheduler={address!r} is not reachable: {exc}"
        raise ValueError(msg) from None
    # a worker started just before the sweep may not have registered yet: wait for one
    # (none after the wait is reported just below)
    with contextlib.suppress(TimeoutError, OSError):
        client.wait_for_workers(1, timeout=WORKER_WAIT_S)
    ok = client.run(_has_granflow)
    if not ok:
        client.close()
        msg = (
            f"scheduler={address!r} has no workers after {WORKER_WAIT_S:g} s: start some "
            f"with 'dask worker {address}'"
        )
        raise ValueError(msg)
    bad = sorted(w for w, has in ok.items() if not has)
    if bad:
        client.close()
        msg = f"dask worker(s) {bad} cannot import granflow: install it on every worker"
        raise ValueError(msg)
    return client
