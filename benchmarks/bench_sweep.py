"""Benchmark of the sweep runner (issue 7): 2 workers against 1, and cost growth with points.

* 2 local worker processes against 1 on the same grain sweep (``grain.gas`` on 32
  points: an ensemble of 200 gaseous runs per point, about half a second each, so
  that the pool start-up does not dominate), in 3 pairs of runs alternated (1, 2 |
  2, 1 | 1, 2) so that a change of the machine's load hits both. Reported for each
  run: the load average before it, the whole-run wall time (pool start-up and netCDF
  assembly included), the compute window (first point start to last point end, from
  the records' write times minus their elapsed times), *busy* (sum of the point wall
  times / (wall x workers)) and *cores* (sum of the point CPU times / wall, and /
  window). Two ratios: the whole run, wall(1) / wall(2), and the throughput, which
  excludes the fixed start-up, window(1) / window(2).
* The same sweep on a dask.distributed LocalCluster with 2 workers (cluster start-up
  excluded) and serially in this process, for reference.
* Cost growth with the number of points: the grain sweep on 2 workers at 8, 16 and 32
  points (linear fit start-up + N x per-point, and the exponent); the cheap
  ``continuum.incline`` computation (201-point profile) swept serially over 100, 400
  and 1,600 points, against the bare computation (``run_point``) measured in the same
  run, and the exponent of the wall time in N.

Every run checks that its results equal the serial ones bit for bit. The points of
``grain.liquid_state`` (the sweep used before) now cost about 2 ms each, since its
forward runs stop once the state repeats, so they no longer measure the workers.

Run: python benchmarks/bench_sweep.py [--quick] [--json FILE]
"""

from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path

import numpy as np
import xarray as xr
from _report import ms, sec, standalone, table

from granflow.sweep.grid import parse_sweep
from granflow.sweep.runner import run_sweep
from granflow.sweep.tasks import run_point

TITLE = "Sweeps"

MU_RANGE = (0.4, 0.6)


def grain_spec(n: int, ensemble: int) -> dict:
    lo, hi = MU_RANGE
    return {
        "computation": "grain.gas",
        "fixed": {"ensemble": ensemble},
        "axes": {"mu": f"{lo}:{hi}:{n}"},
    }


def incline_spec(n: int) -> dict:
    return {
        "computation": "continuum.incline",
        "fixed": {"h": 0.01},
        "axes": {"alpha_deg": f"21:32:{n}"},
    }


def same_bits(a: xr.Dataset, b: xr.Dataset) -> bool:
    """Every variable equal bit for bit, timing columns aside."""
    for k in a.data_vars:
        if k in ("elapsed_s", "cpu_s", "worker"):
            continue
        x, y = a[k].values, b[k].values
        if x.dtype.kind == "f":
            if not np.array_equal(x.view(np.uint64), y.view(np.uint64)):
                return False
        elif not np.array_equal(x, y):
            return False
    return True


def run(data: dict, out: Path, **kw) -> tuple[dict, xr.Dataset]:
    """One sweep: wall time, load before, busy/cores and the compute window."""
    load = os.getloadavg()[0]
    t_unix0 = time.time()
    t0 = time.perf_counter()
    s = run_sweep(parse_sweep(data), out, **kw)
    wall = time.perf_counter() - t0
    if s.status != "complete" or s.ok != s.points:
        msg = f"benchmark sweep did not finish cleanly: {s.message}"
        raise RuntimeError(msg)
    ds = xr.open_dataset(s.netcdf).load()
    # a record is written as soon as its point is back: its mtime is the point's end
    ends = np.array([p.stat().st_mtime for p in sorted((out / "points").glob("*.json"))])
    elapsed = ds.elapsed_s.values.ravel()  # C order = point index = sorted file names
    starts = ends - elapsed
    fig = {
        "points": int(s.points),
        "wall_s": wall,
        "load_before": round(load, 2),
        "sum_point_wall_s": float(elapsed.sum()),
        "sum_point_cpu_s": float(ds.cpu_s.sum()),
        "first_start_s": float(starts.min() - t_unix0),
        "window_s": float(ends.max() - starts.min()),
        "after_last_s": float(wall - (ends.max() - t_unix0)),
    }
    return fig, ds


def _busy_cores(f: dict, workers: int) -> dict:
    return {
        "busy": f["sum_point_wall_s"] / (f["wall_s"] * workers),
        "cores": f["sum_point_cpu_s"] / f["wall_s"],
        "cores_window": f["sum_point_cpu_s"] / f["window_s"],
    }


def measure(quick: bool = False) -> dict:
    """Run the sweeps; every figure in seconds unless named otherwise."""
    ensemble = 10 if quick else 200
    n_main = 4 if quick else 32
    growth_sizes = [2, 3] if quick else [8, 16]  # on 2 workers; n_main is added
    pairs = 2 if quick else 3
    inc_sizes = [10, 40] if quick else [100, 400, 1600]
    out: dict = {
        "cores": os.cpu_count(),
        "computation": "grain.gas",
        "ensemble": ensemble,
        "mu_range": list(MU_RANGE),
        "points": n_main,
    }
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        k = [0]

        def fresh(tag: str) -> Path:
            k[0] += 1
            return root / f"{k[0]:03d}_{tag}.sweep"

        # the first pool of a process also starts the forkserver: measured apart
        warm, _ = run(grain_spec(2, ensemble), fresh("warm"), workers=2)
        out["first_pool_wall_s"] = warm["wall_s"]

        serial, ref = run(grain_spec(n_main, ensemble), fresh("serial"), workers=0)
        out["serial"] = {**serial, **_busy_cores(serial, 1)}

        # 1 and 2 workers alternated: 1, 2 | 2, 1 | 1, 2 ...
        runs: list[dict] = []
        for pair in range(pairs):
            for w in (1, 2) if pair % 2 == 0 else (2, 1):
                f, ds = run(grain_spec(n_main, ensemble), fresh(f"w{w}p{pair}"), workers=w)
                f.update(workers=w, pair=pair, identical=same_bits(ds, ref), **_busy_cores(f, w))
                runs.append(f)
        out["runs"] = runs

        growth = []
        for n in growth_sizes:
            ref_n = run(grain_spec(n, ensemble), fresh(f"serial{n}"), workers=0)[1]
            f, ds = run(grain_spec(n, ensemble), fresh(f"g{n}"), workers=2)
            f.update(identical=same_bits(ds, ref_n), **_busy_cores(f, 2))
            growth.append(f)
        last2 = [x for x in runs if x["workers"] == 2][-1]
        growth.append({**last2})
        ns, walls = [g["points"] for g in growth], [g["wall_s"] for g in growth]
        per_point, start_up = np.polyfit(ns, walls, 1)
        out["growth"] = growth
        out["growth_fit"] = {
            "start_up_s": float(start_up),
            "per_point_s": float(per_point),
            "exponent": float(np.polyfit(np.log(ns), np.log(walls), 1)[0]),
        }

        try:
            from distributed import Client, LocalCluster
        except ImportError:
            out["dask"] = None
        else:
            with (
                LocalCluster(
                    n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
                ) as cluster,
                Client(cluster) as client,
            ):
                # import the computation on the workers first (and load its compiled
                # kernel), as the pool's forkserver does for its workers
                client.run(run_point, "grain.gas", {"mu": 0.5, "ensemble": 2}, 0, 0)
                f, ds = run(
                    grain_spec(n_main, ensemble), fresh("dask"), scheduler=cluster.scheduler_address
                )
            f.update(identical=same_bits(ds, ref), **_busy_cores(f, 2))
            out["dask"] = f

        params = {"alpha_deg": 25.0, "h": 0.01}
        n_bare = 20 if quick else 200
        run_point("continuum.incline", params, 0, 0)  # first call: imports, caches
        t0 = time.perf_counter()
        for _ in range(n_bare):
            run_point("continuum.incline", params, 0, 0)
        out["incline_bare_s"] = (time.perf_counter() - t0) / n_bare
        inc = []
        for n in inc_sizes:
            f, _ = run(incline_spec(n), fresh(f"inc{n}"), workers=0)
            inc.append({"points": n, "wall_s": f["wall_s"], "load_before": f["load_before"]})
        out["incline"] = inc
        out["incline_exponent"] = float(
            np.polyfit(np.log(inc_sizes), np.log([r["wall_s"] for r in inc]), 1)[0]
        )
    return out


def _span(xs: list[float], fmt: str = ".2f") -> str:
    lo, hi = min(xs), max(xs)
    return f"{lo:{fmt}}" if f"{lo:{fmt}}" == f"{hi:{fmt}}" else f"{lo:{fmt}}–{hi:{fmt}}"


def render(r: dict) -> str:
    n = r["points"]
    lo, hi = r["mu_range"]
    s, runs, d = r["serial"], r["runs"], r.get("dask")
    parts = [
        f"The grain sweep is `{r['computation']}` on {n} points (mu from {lo} to {hi}, "
        f"{r['ensemble']} gaseous runs per point), run serially in this process, then with 1 "
        "and 2 local worker processes, alternated so that a change of the machine's load hits "
        "both. *wall* is the whole run, pool start-up and netCDF assembly included. The "
        "*window* runs from the first point's start to the last point's end (the records' "
        "write times minus their elapsed times; the first point of each worker also loads "
        "the compiled kernel). *busy* = sum of the point wall times / "
        "(wall x workers) says how well the runner keeps its workers fed; *cores* = sum of "
        "the point CPU times / wall (or / window) says how much CPU the machine gave. The "
        "load before each run is the 1-minute load average, which includes the benchmark's "
        "own earlier runs.\n"
    ]

    def row(label: str, f: dict) -> list[str]:
        return [
            label,
            f"{f['load_before']:.2f}",
            sec(f["wall_s"]),
            sec(f["first_start_s"]),
            sec(f["window_s"]),
            sec(f["after_last_s"]),
            f"{f['busy']:.2f}",
            f"{f['cores']:.2f} / {f['cores_window']:.2f}",
        ]

    rows = [row("serial in process", s)]
    for f in runs:
        rows.append(row(f"{f['workers']} worker{'s' if f['workers'] > 1 else ''}", f))
    if d:
        rows.append(row("dask LocalCluster, 2 workers (cluster start-up excluded)", d))
    parts.append(
        table(
            [
                "run",
                "load before",
                "wall",
                "first point starts after",
                "window",
                "after the last point",
                "busy",
                "cores (wall / window)",
            ],
            rows,
        )
    )
    pairs = sorted({f["pair"] for f in runs})
    whole, thr = [], []
    for p in pairs:
        one = next(f for f in runs if f["pair"] == p and f["workers"] == 1)
        two = next(f for f in runs if f["pair"] == p and f["workers"] == 2)
        whole.append(one["wall_s"] / two["wall_s"])
        thr.append(one["window_s"] / two["window_s"])
    ratio_rows = [
        [f"pair {p + 1}", f"**{w:.2f}**", f"**{t:.2f}**"]
        for p, w, t in zip(pairs, whole, thr, strict=True)
    ]
    if d:
        last1 = [f for f in runs if f["workers"] == 1][-1]
        ratio_rows.append(
            [
                "dask, 2 workers, against the last 1-worker run",
                f"{last1['wall_s'] / d['wall_s']:.2f}",
                f"{last1['window_s'] / d['window_s']:.2f}",
            ]
        )
    parts.append(
        "\n2 workers against 1 (ideal 2 on a 2-core machine):\n\n"
        + table(
            ["", "whole run: wall(1) / wall(2)", "throughput: window(1) / window(2)"],
            ratio_rows,
        )
    )

    # the explanation, from the figures above
    one = {f["pair"]: f for f in runs if f["workers"] == 1}
    two = {f["pair"]: f for f in runs if f["workers"] == 2}
    loads = [f["load_before"] for f in runs]
    identical = all(f["identical"] for f in runs + r["growth"]) and (not d or d["identical"])
    fixed = [f["first_start_s"] + f["after_last_s"] for f in runs]
    # a fair pair: the machine gave 2 cores to the 2 workers and 1 to the 1 worker
    fair = [p for p in pairs if two[p]["cores_window"] >= 1.8 and one[p]["cores_window"] >= 0.9]
    short = [p for p in pairs if p not in fair]
    prose = [
        "\nEvery run's results equal the serial ones bit for bit: "
        f"{'yes' if identical else '**NO**'}. Load average before the runs: {_span(loads)}. "
        f"The runner kept its workers busy {_span([f['busy'] for f in runs])} of the run."
    ]
    if fair:
        cpu_ratio = [two[p]["sum_point_cpu_s"] / one[p]["sum_point_cpu_s"] for p in fair]
        prose.append(
            f"In {'pair' if len(fair) == 1 else 'pairs'} "
            f"{', '.join(str(p + 1) for p in fair)} the machine gave the 2 workers "
            f"{_span([two[p]['cores_window'] for p in fair])} cores while the points ran (1 "
            f"worker {_span([one[p]['cores_window'] for p in fair])}), and 2 workers did the "
            f"work {_span([thr[p] for p in fair])} times as fast (whole run "
            f"{_span([whole[p] for p in fair])}). The throughput ratio is the ratio of cores "
            "divided by the ratio of the points' CPU times, which was "
            f"{_span(cpu_ratio)} (2 workers over 1, the same points): above 1, each core did "
            "a little less per second with both busy (likely causes, not measured here: "
            "shared caches and memory bandwidth); below 1, the 1-worker run was the slower "
            "one, which is machine noise, and the ratio can exceed 2."
        )
    if short:
        prose.append(
            f"In {'pair' if len(short) == 1 else 'pairs'} "
            f"{', '.join(str(p + 1) for p in short)} the machine did not give 2 cores: the 2 "
            f"workers got {_span([two[p]['cores_window'] for p in short])} (1 worker "
            f"{_span([one[p]['cores_window'] for p in short])}), so the ratio there, "
            f"{_span([thr[p] for p in short])}, measures the share of the machine they got, not "
            "the runner."
        )
    at_most = all(w <= t for w, t in zip(whole, thr, strict=True))
    prose.append(
        f"The whole-run ratio {'is at most' if at_most else 'differs from'} the throughput "
        f"ratio because each run has a fixed cost, {_span(fixed)} s here (pool start-up "
        "before the first point, netCDF assembly after the last), which 2 workers do not "
        "halve. The first pool of the process also starts the forkserver (which imports the "
        f"computation's modules): {sec(r['first_pool_wall_s'])} for a 2-point sweep."
    )
    parts.append(" ".join(prose) + "\n")

    g, gf = r["growth"], r["growth_fit"]
    parts.append(
        "Cost growth with the number of points. The grain sweep on 2 workers took "
        + " / ".join(sec(x["wall_s"]) for x in g)
        + " for "
        + " / ".join(str(x["points"]) for x in g)
        + " points (loads before "
        + " / ".join(f"{x['load_before']:.2f}" for x in g)
        + "): wall "
        f"~ N^{gf['exponent']:.2f}, or linearly {sec(gf['start_up_s'])} + "
        f"{gf['per_point_s']:.3f} s per point"
        + (
            ""
            if all(x["cores_window"] >= 1.8 for x in g)
            else " (but not every run got 2 cores: "
            + " / ".join(f"{x['cores_window']:.2f}" for x in g)
            + " cores while the points ran, so this fit is not clean)"
        )
        + ". The cheap `continuum.incline` (201-point "
        f"profile), serially, against the bare `run_point` ({ms(r['incline_bare_s'])} per "
        "point, same run):\n"
    )
    inc, bare = r["incline"], r["incline_bare_s"]
    parts.append(
        table(
            ["points", "load before", "wall", "per point", "ratio to bare run_point"],
            [
                [
                    f"{x['points']:,}",
                    f"{x['load_before']:.2f}",
                    sec(x["wall_s"]),
                    ms(x["wall_s"] / x["points"]),
                    f"{x['wall_s'] / x['points'] / bare:.2f}",
                ]
                for x in inc
            ],
        )
    )
    extra = [x["wall_s"] / x["points"] - bare for x in inc]
    parts.append(
        f"\nWall time ~ N^{r['incline_exponent']:.2f}; the sweep machinery (record write, "
        f"assembly, netCDF) adds {ms(min(extra))} to {ms(max(extra))} per point to the bare "
        "computation.\n"
    )
    return "\n".join(parts)


def main() -> None:
    standalone(measure, render, TITLE)


if __name__ == "__main__":
    main()
