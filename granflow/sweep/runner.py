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
    """Exclusive lock on the sweep directory, released even on SIGKILL (flock)."""
    fh = (path / ".lock").open("w")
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
    from tqdm import tqdm

    t0 = time.perf_counter()
    out = Path(out)
    if sum(x is not None for x in (scheduler, executor)) > 1:
        msg = "give at most one of scheduler and executor"
        raise ValueError(msg)
    if workers is not None and (
        isinstance(workers, bool) or int(workers) != workers or workers < 0
    ):
        msg = f"workers={workers!r} is out of range: workers must be an integer >= 0"
        raise ValueError(msg)
    store = SweepStore(out, spec, resume=resume)
    with _lock(out):
        done = store.finished()
        if retry_failed:
            redo = {r["index"] for r in store.records() if r["status"] != "ok"}
            done -= redo
        todo = [i for i in range(spec.size) if i not in done]
        if max_points is not None:
            todo = todo[: max(0, int(max_points))]
        counts = {"ok": 0, "failed": 0, "error": 0, "crashed": 0}
        for r in store.records():
            if r["index"] in done:
                counts[r["status"]] += 1
        skipped = len(done)

        preload = get_computation(spec.computation).modules
        client = None
        owned: ProcessPoolExecutor | None = None
        n_local = 0
        if executor is not None:
            ex, label, slots = executor, type(executor).__name__, 2 * (os.cpu_count() or 1)
        elif scheduler is not None:
            client = _connect(scheduler)
            ex = client.get_executor()
            nthreads = sum(client.nthreads().values()) or 1
            label, slots = f"dask {scheduler} ({nthreads} threads)", 2 * nthreads
        elif not todo:
            ex, label, slots = _Serial(), "none (nothing to compute)", 1
        elif workers == 0:
            ex, label, slots = _Serial(), "serial (in process)", 1
        else:
            n_local = workers or os.cpu_count() or 1
            owned = ex = _pool(n_local, preload)
            label, slots = f"{n_local} local processes", 2 * n_local

        bar = tqdm(
            total=spec.size,
            initial=skipped,
            disable=quiet,
            file=sys.stderr,
            unit="pt",
            desc=spec.computation,
            dynamic_ncols=True,
            leave=False,  # erased when done, like every granflow bar; a summary follows
        )
        computed = 0

        def finish(rec: dict[str, Any]) -> None:
            nonlocal computed
            store.write(rec)
            counts[rec["status"]] += 1
            computed += 1
            bar.set_postfix(
                done=sum(counts.values()),
                failed=counts["failed"] + counts["error"] + counts["crashed"],
                remaining=spec.size - sum(counts.values()),
                refresh=False,
            )
            bar.update(1)

        queue = deque(todo)
        suspects: deque[int] = deque()  # in flight when a process pool broke
        pending: dict[Future, int] = {}
        solo = False  # a suspect runs alone: nothing else is submitted meanwhile
        rebuilds = 0  # consecutive pool breaks with no point in flight

        def pool_broke(in_flight: list[int]) -> None:
            """Rebuild a broken process pool; isolate the points that were in flight."""
            nonlocal owned, ex, rebuilds
            for fut, i in list(pending.items()):  # a broken pool fails all but the finished
                if fut.done() and not fut.cancelled() and fut.exception() is None:
                    finish(fut.result())
                else:
                    in_flight.append(i)
            pending.clear()
            if owned is None:
                for i in in_flight:
                    finish(_crash_record(i, "the executor broke while computing it"))
                msg = "the executor broke (a worker died); finished points are saved"
                raise RuntimeError(msg)
            rebuilds = rebuilds + 1 if not in_flight else 0
            if rebuilds > 3:  # broke with nothing running, again and again: give up
                msg = "the local worker pool keeps breaking with no point running"
                raise RuntimeError(msg)
            owned.shutdown(wait=True, cancel_futures=True)
            owned = ex = _pool(n_local, preload)
            if len(in_flight) == 1:  # it ran alone: it is the one that kills its worker
                finish(_crash_record(in_flight[0], "the worker process died computing it"))
            else:
                suspects.extend(sorted(in_flight))

        def submit(i: int, origin: deque[int]) -> bool:
            try:
                fut = ex.submit(run_point, spec.computation, spec.point(i), spec.seed, i)
            except BrokenProcessPool:  # the pool broke since the last wait
                origin.appendleft(i)  # it never ran
                pool_broke([])
                return False
            pending[fut] = i
            return True

        try:
            while queue or suspects or pending:
                if not pending:
                    solo = False
                if suspects and not pending:
                    solo = submit(suspects.popleft(), suspects)
                while queue and not suspects and not solo and len(pending) < slots:
                    if not submit(queue.popleft(), queue):
                        break
                if not pending:
                    continue
                finished, _ = wait(list(pending), return_when=FIRST_COMPLETED)
                broken: list[int] = []
                for fut in finished:
                    i = pending.pop(fut)
                    try:
                        rec = fut.result()
                    except BrokenProcessPool:
                        broken.append(i)
                    except Exception as exc:  # e.g. dask KilledWorker: recorded, not lost
                        finish(_crash_record(i, f"{type(exc).__name__}: {exc}"))
                    else:
                        finish(rec)
                if broken:
                    pool_broke(broken)
        finally:
            bar.close()
            if owned is not None:
                owned.shutdown(wait=True, cancel_futures=True)
            if client is not None:
                client.close()

        pending_n = spec.size - sum(counts.values())
        nc = str(store.write_netcdf()) if netcdf else None
    status = "complete" if pending_n == 0 else "incomplete"
    failed = counts["failed"] + counts["error"] + counts["crashed"]
    message = (
        f"{sum(counts.values())}/{spec.size} points done ({failed} failed), "
        f"{computed} computed in this run, {skipped} found finished"
    )
    return SweepSummary(
        out=str(out),
        netcdf=nc,
        computation=spec.computation,
        points=spec.size,
        computed=computed,
        skipped=skipped,
        ok=counts["ok"],
        failed=counts["failed"],
        error=counts["error"],
        crashed=counts["crashed"],
        pending=pending_n,
        executor=label,
        elapsed_s=time.perf_counter() - t0,
        status=status,
        message=message,
    )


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
    ok = client.run(_has_granflow)
    if not ok:
        client.close()
        msg = f"scheduler={address!r} has no workers: start some with 'dask worker {address}'"
        raise ValueError(msg)
    bad = sorted(w for w, has in ok.items() if not has)
    if bad:
        client.close()
        msg = f"dask worker(s) {bad} cannot import granflow: install it on every worker"
        raise ValueError(msg)
    return client
