"""Benchmark of the gas ensemble (issues 3 and 7).

Run: python benchmarks/bench_gas_ensemble.py [--quick] [--json FILE]

Target (issue 3): an ensemble of 1,000 initial conditions over 200 collisions each, at
one mu, in under 20 s on one core. CPU time (``time.process_time``) is the figure that
compares with the target, because the machine is shared; wall time is given too.

* **Target run**: 1,000 gaseous starts (``core_grain.gas.gas_starts``, seed 0) at
  mu = 0.35, e = f = 0, just above mu_g ~ 0.29 so that a grain neither falls back into
  the liquid nor escapes: every run makes exactly 200 collisions (v_exit = 0, v_max and
  t_max out of reach).
* **Baselines measured in the same run**: the bare integrator (``simulate`` with the
  same stop rule, no coarse-grained velocity) on the same starts, giving the share of
  the measurement; the impact search compiled against its pure-Python version
  (``flight._KERNEL`` switched off) on the first 100 starts; and one ``numpy.roots``
  call on a quartic, the unit cost of an impact search, against the time per segment.
* **Cost growth with ensemble size** (issue 7): the first 100, 300 and 1,000 starts of
  the same ensemble; time per start and the exponent of CPU time in N.
* **Production protocol**: ``gas_point`` at mu = 0.6 with the defaults (v_max = 100:
  runs stop once the grain has escaped), as used for fig. 4b.
* **Profile**: cProfile of 100 target runs, top functions by own time.

``quick=True``: 20 starts x 50 collisions and proportionally smaller parts (a smoke test).
"""

from __future__ import annotations

import cProfile
import inspect
import math
import pstats
import time

import numpy as np
from _report import ROOT, sec, standalone, table

from core_grain import flight
from core_grain.gas import gas_point, gas_run, gas_starts
from core_grain.integrator import simulate
from core_grain.params import GrainParams

TITLE = "Gas ensemble"

MU_TARGET, MU_POINT = 0.35, 0.6
TARGET_CPU_S = 20.0  # issue 3: 1,000 starts x 200 collisions on one core
SEED = 0
QUARTIC = (1.0, -2.0, 0.5, 3.0, -1.0)


def _timed(fn):
    """(wall s, CPU s of this process, result) of one call."""
    t0, c0 = time.perf_counter(), time.process_time()
    out = fn()
    return time.perf_counter() - t0, time.process_time() - c0, out


def _target_runs(p: GrainParams, starts: np.ndarray, n_coll: int) -> list:
    return [gas_run(p, s, n_coll, v_exit=0.0, v_max=1e12, t_max=1e9) for s in starts]


def _bare_runs(p: GrainParams, starts: np.ndarray, n_coll: int) -> list:
    """The integrator alone, with the same stop rule (``n_coll`` collisions)."""
    out = []
    for s in starts:
        n = {"c": 0}

        def stop(ev, n=n):
            if ev.kind == "collision":
                n["c"] += 1
            return n["c"] >= n_coll

        out.append(simulate(p, *map(float, s), t_end=1e9, stop=stop))
    return out


def _profile(p: GrainParams, starts: np.ndarray, n_coll: int, top: int) -> dict:
    prof = cProfile.Profile()
    prof.enable()
    _target_runs(p, starts, n_coll)
    prof.disable()
    st = pstats.Stats(prof)
    total = sum(v[2] for v in st.stats.values())  # own time of every function
    rows = sorted(st.stats.items(), key=lambda kv: kv[1][2], reverse=True)[:top]
    root = str(ROOT) + "/"
    funcs = [
        {
            "where": f"{fname.split('site-packages/')[-1].replace(root, '')}:{line}",
            "function": func,
            "own_s": tt,
            "calls": nc,
        }
        for (fname, line, func), (_cc, nc, tt, _ct, _callers) in rows
    ]
    return {"runs": len(starts), "total_own_s": total, "top": funcs}


def measure(quick: bool = False) -> dict:
    """CPU and wall times (s) of the gas ensemble and of its baselines."""
    m, n_coll = (20, 50) if quick else (1000, 200)
    sizes = [5, 10, m] if quick else [100, 300, m]
    n_py = 10 if quick else 100
    n_roots = 2000 if quick else 20000
    p = GrainParams(mu=MU_TARGET)
    starts = gas_starts(np.random.default_rng(SEED), m)
    out: dict = {
        "mu": p.mu,
        "e": p.e,
        "f": p.f,
        "starts": m,
        "collisions_per_run": n_coll,
        "seed": SEED,
        "target_cpu_s": TARGET_CPU_S,
        "target_starts": 1000,
        "target_collisions": 200,
    }
    # load (or compile, on a fresh machine) the numba impact kernel outside the timings
    _w, out["kernel_load_cpu_s"], _ = _timed(lambda: _target_runs(p, starts[:1], n_coll))

    wall, cpu, runs = _timed(lambda: _target_runs(p, starts, n_coll))
    v_end = [r.v_b for r in runs if r.status == "ok"]
    out["target"] = {
        "wall_s": wall,
        "cpu_s": cpu,
        "collisions": sum(r.collisions for r in runs),
        "runs_measured": sum(r.status == "ok" for r in runs),
        "median_final_v": float(np.median(v_end)) if v_end else math.nan,
    }

    wall_b, cpu_b, trajs = _timed(lambda: _bare_runs(p, starts, n_coll))
    flights = sum(t.counts["flights"] for t in trajs)
    contacts = sum(t.counts["contact_phases"] for t in trajs)
    out["bare"] = {"wall_s": wall_b, "cpu_s": cpu_b, "flights": flights, "contacts": contacts}

    # the hot path against its pure-Python version, on the same starts
    _w, cpu_nb, _ = _timed(lambda: _bare_runs(p, starts[:n_py], n_coll))
    kernel, flight._KERNEL = flight._KERNEL, None
    try:
        _w, cpu_py, _ = _timed(lambda: _bare_runs(p, starts[:n_py], n_coll))
    finally:
        flight._KERNEL = kernel
    out["hot_path"] = {
        "runs": n_py,
        "compiled_cpu_s": cpu_nb,
        "python_cpu_s": cpu_py,
        "kernel_available": kernel is not None,
    }

    quart = np.array(QUARTIC)
    _w, c_roots, _ = _timed(lambda: [np.roots(quart) for _ in range(n_roots)])
    out["roots"] = {"calls": n_roots, "cpu_s_per_call": c_roots / n_roots}
    out["per_segment_cpu_s"] = cpu_b / max(flights + contacts, 1)

    # cost growth with the ensemble size: nested prefixes of the same starts
    growth = []
    for n in sizes:
        if n == m:
            w_n, c_n = wall, cpu  # the target run itself
        else:
            w_n, c_n, _ = _timed(lambda n=n: _target_runs(p, starts[:n], n_coll))
        growth.append({"starts": n, "wall_s": w_n, "cpu_s": c_n})
    ln_n = np.log([g["starts"] for g in growth])
    ln_c = np.log([max(g["cpu_s"], 1e-9) for g in growth])
    out["growth"] = {"sizes": growth, "cpu_exponent": float(np.polyfit(ln_n, ln_c, 1)[0])}

    q = GrainParams(mu=MU_POINT)
    kw = {"n_collisions": n_coll} if quick else {}
    wall_p, cpu_p, pt = _timed(lambda: gas_point(q, ensemble=m, seed=SEED, **kw))
    out["gas_point"] = {
        "mu": q.mu,
        "ensemble": m,
        "n_collisions": n_coll,
        "v_max": inspect.signature(gas_point).parameters["v_max"].default,
        "wall_s": wall_p,
        "cpu_s": cpu_p,
        "mean": pt.mean,
        "sem": pt.sem,
        "n": pt.n,
        "gas_fraction": pt.gas_fraction,
    }
    out["profile"] = _profile(p, starts[:n_py], n_coll, top=5)
    return out


def render(r: dict) -> str:
    tg, b, hp, g = r["target"], r["bare"], r["hot_path"], r["gas_point"]
    target = r["target_cpu_s"]
    full = r["starts"] == r["target_starts"] and r["collisions_per_run"] == r["target_collisions"]
    ratio = tg["cpu_s"] / target
    verdict = ("target met" if ratio < 1.0 else "target missed") if full else "not the target size"
    segments = b["flights"] + b["contacts"]
    rows = [
        [
            f"{r['starts']} gaseous starts x {r['collisions_per_run']} collisions, "
            f"mu = {r['mu']:g}, e = {r['e']:g}, f = {r['f']:g} ({tg['collisions']} collisions, "
            f"{tg['runs_measured']} runs measured, median final v {tg['median_final_v']:.0f})",
            f"**CPU {sec(tg['cpu_s'])}**, wall {sec(tg['wall_s'])}",
            f"< {target:g} s CPU on one core",
            f"{ratio:.2f} × the target: {verdict}",
        ],
        [
            "bare integrator (`simulate`, same starts and stop rule, no coarse-grained "
            f"velocity; {b['flights']} flights, {b['contacts']} contact phases)",
            f"CPU {sec(b['cpu_s'])}, wall {sec(b['wall_s'])}",
            "",
            f"the measurement costs {(tg['cpu_s'] - b['cpu_s']) / tg['cpu_s']:.0%} of the "
            "target run",
        ],
        [
            f"hot path, bare integrator on the first {hp['runs']} starts: compiled impact "
            "search against its pure-Python version (`flight._KERNEL` switched off)",
            f"CPU {sec(hp['compiled_cpu_s'])} compiled, {sec(hp['python_cpu_s'])} pure Python",
            "",
            f"**{hp['compiled_cpu_s'] / hp['python_cpu_s']:.2f}**"
            + ("" if hp["kernel_available"] else " (numba kernel unavailable: both pure Python)"),
        ],
        [
            f"per integrator segment (flight or contact phase; {segments} in the bare run)",
            f"{r['per_segment_cpu_s'] * 1e6:.0f} µs CPU",
            "",
            f"{r['per_segment_cpu_s'] / r['roots']['cpu_s_per_call']:.1f} × one `numpy.roots` "
            f"quartic ({r['roots']['cpu_s_per_call'] * 1e6:.0f} µs, mean of "
            f"{r['roots']['calls']} calls)",
        ],
        [
            f"fig. 4b protocol: `gas_point` at mu = {g['mu']:g}, M = {g['ensemble']}, "
            f"{g['n_collisions']} collisions, runs end at v > {g['v_max']:g} "
            f"(<v'> = {g['mean']:.4f} ± {g['sem']:.4f}, {g['n']} runs measured, gas fraction "
            f"{g['gas_fraction']:.2f})",
            f"CPU {sec(g['cpu_s'])}, wall {sec(g['wall_s'])}",
            "",
            "",
        ],
    ]
    gr = r["growth"]
    grow_rows = [
        [
            s["starts"],
            sec(s["cpu_s"]),
            sec(s["wall_s"]),
            f"{s['cpu_s'] / s['starts'] * 1e3:.1f} ms",
        ]
        for s in gr["sizes"]
    ]
    pf = r["profile"]
    prof_rows = [
        [
            f"`{f['where']}({f['function']})`",
            sec(f["own_s"]),
            f"{f['own_s'] / pf['total_own_s']:.0%}",
            f["calls"],
        ]
        for f in pf["top"]
    ]
    return (
        "CPU times are quoted against the target, because the machine is shared. The "
        f"one-off load (or compile) of the numba impact kernel, {sec(r['kernel_load_cpu_s'])} "
        "CPU with one run, is excluded from the timings. Every figure is one run.\n\n"
        + table(["what", "measured", "target (issue 3)", "baseline in the same run"], rows)
        + f"\n\nCost growth with the ensemble size (issue 7): the first N starts of the same "
        f"ensemble, {r['collisions_per_run']} collisions each. CPU time grows as "
        f"N^{gr['cpu_exponent']:.2f} (least-squares fit of log CPU on log N); the runs are "
        "independent, so growth linear in N is expected; the time per start varies with "
        "which starts are included and with the machine load.\n\n"
        + table(["starts N", "CPU", "wall", "CPU per start"], grow_rows)
        + f"\n\ncProfile of {pf['runs']} target runs, top functions by own time "
        f"(total {sec(pf['total_own_s'])} profiled):\n\n"
        + table(["function", "own time", "share", "calls"], prof_rows)
        + "\n\nEarlier figures (the pure-Python and pruned-search versions) are in "
        "[docs/performance_history.md](docs/performance_history.md).\n"
    )


def main() -> None:
    standalone(measure, render, TITLE)


if __name__ == "__main__":
    main()
