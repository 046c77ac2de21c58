"""The gas-regime measurements quoted in docs/grain_rheology.md ("The gas (fig. 4b)").

Every line is one ensemble per mu (``core_grain.gas.gas_point``) and the fits of
``core_grain.gas.fit_mu_g``: the slope-1 fit <v'> = mu - mu_g (seed eq. (5)), its reduced
chi2, and the free-slope fit. The reference is the case ``friction_fig4`` at full
resolution restricted to its fitted points (e = f = 0, mu = 0.4-1.0, M = 200, seed 1,
v_max = 100, n_skip = 1, n_collisions = 200): each mu uses the case's own
``SeedSequence(1).spawn(9)`` child, so the reference points are the case's, bit for
bit. The variants change one setting of the protocol (where a run stops, where its
window starts) with the same starts, then the grain (restitution, friction) or the
seed. A short table per variant, then the mu_I = mu - <v'> of the reference points, the
unweighted mean of the per-run accelerations against the pooled one, and how often the
cap n_collisions and contact phases occur, the decomposition mu_I = lam / tau + lam mu, and
mu_I in bands of the speed. About a minute on one core (56 s measured).

Run: python docs/gas_variants.py
"""

from __future__ import annotations

import itertools
import math
import time

import numpy as np

from core_grain.gas import (
    arrival_velocity,
    ensemble_acceleration,
    fit_mu_g,
    gas_point,
    gas_run,
    gas_starts,
)
from core_grain.integrator import simulate
from core_grain.params import GrainParams

CASE_MUS = np.linspace(0.2, 1.0, 9)  # the case's sweep; the fit uses mu >= 0.4
FIT = slice(2, 9)  # mu = 0.4, 0.5, ..., 1.0
BASE = dict(e=0.0, f=0.0, ensemble=200, seed=1, v_max=100.0, n_skip=1, n_collisions=200)

VARIANTS = [
    ("reference (case friction_fig4)", {}),
    ("v_max = 30", dict(v_max=30.0)),
    ("v_max = 300", dict(v_max=300.0)),
    ("n_skip = 0 (window from t = 0)", dict(n_skip=0)),
    ("n_skip = 10", dict(n_skip=10)),
    ("n_skip = 10, v_max = 300", dict(n_skip=10, v_max=300.0)),
    ("n_skip = 40, v_max = 300", dict(n_skip=40, v_max=300.0)),
    ("n_collisions = 100", dict(n_collisions=100)),
    ("n_collisions = 400", dict(n_collisions=400)),
    ("n_collisions = 10, v_max = 300 (runs stopped by the count)",
     dict(n_collisions=10, v_max=300.0)),
    ("n_collisions = 40, v_max = 300", dict(n_collisions=40, v_max=300.0)),
    ("seed 2 (independent starts)", dict(seed=2)),
    ("e = 0.5, f = 0, M = 100", dict(e=0.5, ensemble=100)),
    ("e = 0.5, f = 0.25, M = 100", dict(e=0.5, f=0.25, ensemble=100)),
    ("slower gas: v0 in [1.5, 3], v_max = 10, M = 100",
     dict(v0=(1.5, 3.0), v_max=10.0, ensemble=100)),
]  # fmt: skip


def sweep(kw: dict) -> list:
    """The fitted points (mu = 0.4-1.0) of the case's sweep with the settings ``kw``."""
    kw = {**BASE, **kw}
    children = np.random.SeedSequence(kw.pop("seed")).spawn(CASE_MUS.size)[FIT]
    e, f = kw.pop("e"), kw.pop("f")
    m = kw.pop("ensemble")
    return [
        gas_point(GrainParams(mu=float(mu), e=e, f=f), m, child, **kw)
        for mu, child in zip(CASE_MUS[FIT], children, strict=True)
    ]


def fit(points: list) -> tuple:
    used = [q for q in points if q.used_in_fit and q.sem > 0.0]
    if len(used) < 2:
        return (math.nan,) * 7 + (len(used),)
    arr = [np.array([getattr(q, k) for q in used]) for k in ("mu", "mean", "sem")]
    return (*fit_mu_g(*arr), len(used))


def cap_and_phases() -> None:
    """How many reference runs the cap n_collisions stops, and contact phases per mu."""
    children = np.random.SeedSequence(1).spawn(CASE_MUS.size)
    for mu, child in zip(CASE_MUS, children, strict=True):
        p = GrainParams(mu=float(mu))
        runs = [gas_run(p, s) for s in gas_starts(np.random.default_rng(child), 200, p.lam)]
        ends = {k: sum(r.end == k for r in runs) for k in ("v_max", "v_exit", "n_collisions")}
        coll = np.array([r.collisions for r in runs])
        phases = sum(r.contact_phases for r in runs)
        runs_with = sum(r.contact_phases > 0 for r in runs)
        print(
            f"  mu = {mu:.1f}: ends {ends}, collisions per run median {np.median(coll):.0f} "
            f"(max {coll.max()}), contact phases {phases} in {runs_with} runs"
        )


def _collisions(p: GrainParams, start, v_max: float, n_collisions: int = 200) -> list:
    """(event, arrival velocity) of every collision of one run, with gas_run's stop rule."""
    out, rec = [], {"prev": (0.0, float(start[2]), float(start[3]))}

    def stop(ev) -> bool:
        prev, rec["prev"] = rec["prev"], (ev.t, ev.vx, ev.vy)
        if ev.kind != "collision":
            return False
        v_in = arrival_velocity(prev, ev.t, p.mu)
        out.append((ev, v_in))
        return math.hypot(*v_in) > v_max or len(out) >= n_collisions

    simulate(p, *map(float, start), t_end=1e4, stop=stop)
    return out


def _runs(mu: float, v_max: float) -> list:
    """The collisions of the reference runs at ``mu`` (the case's child of seed 1)."""
    p = GrainParams(mu=mu)
    child = np.random.SeedSequence(1).spawn(CASE_MUS.size)[round((mu - 0.2) / 0.1)]
    return [_collisions(p, s, v_max) for s in gas_starts(np.random.default_rng(child), 200)]


def decomposition() -> None:
    """mu_I = lam (1 / tau + mu) exactly, over the windows of the reference runs.

    Interval k runs from just after collision k - 1 (launch vx = u) to just after
    collision k; in flight vx gains mu dt, the collision takes l = vx_in - vx_out. With
    lam = sum l / sum vx_in and tau = sum dt / sum u over all intervals of all runs,
    sum l = lam (sum u + mu sum dt), so mu_I = sum l / sum dt = lam / tau + lam mu.
    """
    for mu in (0.4, 0.7, 1.0):
        loss = vin = dt = u = 0.0
        angles = []
        for coll in _runs(mu, 100.0):
            for (a, _), (b, b_in) in itertools.pairwise(coll):
                loss += b_in[0] - b.vx
                vin += b_in[0]
                dt += b.t - a.t
                u += a.vx
                angles.append(math.degrees(math.atan2(-b_in[1], b_in[0])))
        lam, tau = loss / vin, dt / u
        print(
            f"  mu = {mu:.1f}: lam = {lam:.4f}, tau = {tau:.4f}, lam / tau = {lam / tau:.4f}, "
            f"lam mu = {lam * mu:.4f}, mu_I = {loss / dt:.4f}; arrival {np.mean(angles):.1f} deg "
            "below the line"
        )


BANDS = (3.0, 10.0, 30.0, 100.0, 300.0)


def against_speed() -> None:
    """mu_I in bands of the launch speed (runs to v_max = 300, intervals after collision 1).

    An interval belongs to the band of its launch speed, known when it starts, so the
    pooled ratio per band keeps its independence of the stop.
    """
    for mu in (0.4, 0.7, 1.0):
        sums = np.zeros((200, len(BANDS) - 1, 2))
        for i, coll in enumerate(_runs(mu, 300.0)):
            for (a, _), (b, _) in itertools.pairwise(coll):
                k = int(np.searchsorted(BANDS, math.hypot(a.vx, a.vy), side="right")) - 1
                if 0 <= k < len(BANDS) - 1:
                    sums[i, k] += (b.vx - a.vx, b.t - a.t)
        cells = []
        for k in range(len(BANDS) - 1):
            m = sums[:, k, 1] > 0.0
            mean, _, sem = ensemble_acceleration(sums[m, k, 0], sums[m, k, 1])
            cells.append(f"{mu - mean:.4f} +- {sem:.4f}")
        print(f"| {mu:.1f} | " + " | ".join(cells) + " |")


def main() -> None:
    t0 = time.perf_counter()
    print("| variant | mu_g +- s.e. | reduced chi2 | free slope | free mu_g | points |")
    print("|---|---|---|---|---|---|")
    ref, rows = None, []
    for label, kw in VARIANTS:
        pts = sweep(kw)
        rows.append((label, pts))
        mg, err, red, s, s_err, mgf, mgf_err, n = fit(pts)
        print(
            f"| {label} | {mg:.4f} +- {err:.4f} | {red:.2f} | {s:.3f} +- {s_err:.3f} | "
            f"{mgf:.4f} +- {mgf_err:.4f} | {n} |",
            flush=True,
        )
        if ref is None:
            ref = pts
    print("\nmu_I = mu - <v'> per point (blank: fewer than 2 runs with a window):")
    print("| variant | " + " | ".join(f"{m:.1f}" for m in CASE_MUS[FIT]) + " |")
    print("|---" * (1 + CASE_MUS[FIT].size) + "|")
    for label, pts in rows:
        cells = [f"{q.mu - q.mean:.4f} +- {q.sem:.4f}" if q.n >= 2 else "" for q in pts]
        print(f"| {label} | " + " | ".join(cells) + " |")
    print(f"\nreference points ({time.perf_counter() - t0:.0f} s so far):")
    for q in ref:
        naive = float(np.mean(q.accels))
        print(
            f"  mu = {q.mu:.1f}: <v'> = {q.mean:.4f} +- {q.sem:.4f}, mu_I = {q.mu - q.mean:.4f}; "
            f"mean of the per-run ratios {naive:.4f} (pooled - it = {q.mean - naive:+.4f}), "
            f"gaseous {q.gas_fraction:.0%}, median v_end {q.v_end_median:.1f}"
        )
    print("\nreference runs, all mu of the case:")
    cap_and_phases()
    print("\nmu_I = lam / tau + lam mu (reference windows):")
    decomposition()
    print("\nmu_I against the launch speed (v_max = 300):")
    print(
        "| mu | " + " | ".join(f"v in [{a:g}, {b:g})" for a, b in itertools.pairwise(BANDS)) + " |"
    )
    print("|---" * len(BANDS) + "|")
    against_speed()
    print(f"\ntotal {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
