r"""Gaseous regime of the single grain: ensemble-averaged acceleration (seed fig. 4b).

Andreotti 2007 (EPL 79, 34001). Once the grain makes large hops, the positions of its
impacts are random and mu_I = mu - v' is scattered, so the seed averages the
acceleration over an ensemble of initial conditions. In the accelerated regime
(v >> 1) the average follows eq. (5) with a constant friction,

.. math:: \langle \dot v \rangle = \mu - \mu_g ,

and the seed finds mu_g ~ 0.32.

Protocol (all in the seed's rescaled units):

* **Initial conditions** (:func:`gas_starts`): the grain in flight above the line,
  x0 uniform over one spacing, y0 uniform in [1.2, 1.7] d (above every line grain),
  speed uniform in ``v0`` (default [3, 6] d sqrt(P d / m), i.e. v >> I_inf ~ 1) at an
  angle uniform in [-0.3, 0.3] rad from the downhill direction, no spin. Drawn with
  ``numpy.random.default_rng`` from a seed; a sweep gives every mu its own
  ``SeedSequence`` child, so a run is reproducible from (seed, mus, ensemble).
* **One run** lasts ``n_collisions`` collisions, or ends earlier if the speed just after
  a collision falls below ``v_exit`` (default 1, about I_inf: the grain is back in the
  dense regime) or exceeds ``v_max`` (default 100: the grain has escaped; beyond, the
  flights last thousands of time units and a few collisions carry the whole run).
  Its acceleration is the time average of the coarse-grained v' over the run,
  (v(t_b) - v(t_a)) / (t_b - t_a), with v = 1 / tau
  (:func:`core_grain.observables.coarse_velocity`) at the first and last times whose
  window lies inside the run.
* **Ensemble**: mean over the M runs and its standard error std / sqrt(M). A point is
  used in the fit of mu_g only if at least ``gas_fraction_min`` of its runs stayed
  gaseous to the end (near and below mu_g, grains fall back into the liquid).
* **Fit**: with slope 1 (eq. (5)), mu_g is the weighted mean of mu - <v'> (weights
  1 / s.e.^2), with its standard error and the reduced chi^2; a free-slope fit
  <v'> = s (mu - mu_g) is also reported as a check of the slope.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from core_grain.integrator import simulate
from core_grain.observables import coarse_velocity
from core_grain.params import GrainParams

Progress = Callable[[int, int], None]


def gas_starts(
    rng: np.random.Generator, n: int, lam: float = 1.0, v0: tuple[float, float] = (3.0, 6.0)
) -> np.ndarray:
    """``n`` random gaseous initial states (x0, y0, vx0, vy0, omega0), one per row."""
    x0 = rng.uniform(0.0, lam, n)
    y0 = rng.uniform(1.2, 1.7, n)
    speed = rng.uniform(v0[0], v0[1], n)
    angle = rng.uniform(-0.3, 0.3, n)
    return np.column_stack([x0, y0, speed * np.cos(angle), speed * np.sin(angle), np.zeros(n)])


@dataclass(frozen=True)
class GasRun:
    """One run: mean acceleration over [t_a, t_b] and whether it stayed gaseous."""

    accel: float  # (v_b - v_a) / (t_b - t_a), P d^2 / m units (d sqrt(P d/m) per time)
    v_a: float
    v_b: float
    t_a: float
    t_b: float
    collisions: int
    gaseous: bool  # reached n_collisions or v_max without the speed dropping below v_exit
    status: str  # "ok" | "no-window"


def _v_at(traj, candidates: Sequence[float], t_eff: float) -> tuple[float, float] | None:
    """First candidate time whose coarse-grained window lies inside [0, t_eff]."""
    # one candidate at a time: each costs a root search over the trajectory
    for tc in (c for c in candidates if 0.0 < c < t_eff):
        cv = coarse_velocity(traj, [tc], xtol=1e-10)
        v, ok = float(cv.v[0]), bool(cv.defined[0])
        if ok and v > 0.0 and tc + 0.5 / v <= t_eff and tc - 0.5 / v >= 0.0:
            return float(tc), v
    return None


def gas_run(
    p: GrainParams,
    start: Sequence[float],
    n_collisions: int = 200,
    v_exit: float = 1.0,
    v_max: float = 100.0,
    t_max: float = 1e4,
) -> GasRun:
    """Run one gaseous initial state and measure its mean coarse-grained acceleration.

    The run ends after ``n_collisions`` collisions, when the speed just after a
    collision leaves [v_exit, v_max], or at ``t_max``.
    """
    count = {"n": 0, "exit": False, "escaped": False}

    def stop(ev) -> bool:
        if ev.kind != "collision":
            return False
        count["n"] += 1
        speed = math.hypot(ev.vx, ev.vy)
        if speed < v_exit:
            count["exit"] = True
            return True
        if speed > v_max:
            count["escaped"] = True
            return True
        return count["n"] >= n_collisions

    traj = simulate(p, *map(float, start), t_end=t_max, stop=stop)
    # the run may end before t_max (stop rule, max_events): only its segments are valid
    t_eff = max(s.t1 for s in traj.segments)
    early = _v_at(traj, [0.05, 0.1, 0.2, 0.4, 0.8, 1.6], t_eff)
    late = _v_at(traj, [t_eff - d for d in (0.05, 0.1, 0.2, 0.4, 0.8, 1.6, 3.2)], t_eff)
    gaseous = (count["n"] >= n_collisions or count["escaped"]) and not count["exit"]
    if early is None or late is None or not late[0] > early[0]:
        return GasRun(
            math.nan, math.nan, math.nan, math.nan, math.nan, count["n"], gaseous, "no-window"
        )
    (ta, va), (tb, vb) = early, late
    return GasRun((vb - va) / (tb - ta), va, vb, ta, tb, count["n"], gaseous, "ok")


@dataclass(frozen=True, eq=False)
class GasPoint:
    """Ensemble average of the acceleration at one mu.

    ``mean`` and ``sem`` are over the runs with a measurable window (``n``);
    ``gas_fraction`` is the fraction of all runs that stayed gaseous to the end.
    """

    mu: float
    mean: float
    sem: float
    std: float
    n: int
    n_failed: int
    gas_fraction: float
    v_end_median: float
    used_in_fit: bool
    accels: np.ndarray


def gas_point(
    p: GrainParams,
    ensemble: int = 100,
    seed: int | np.random.SeedSequence | None = 0,
    *,
    n_collisions: int = 200,
    v0: tuple[float, float] = (3.0, 6.0),
    v_exit: float = 1.0,
    v_max: float = 100.0,
    gas_fraction_min: float = 0.95,
    progress: Progress | None = None,
) -> GasPoint:
    """Mean acceleration <v'> at ``p.mu`` over ``ensemble`` random gaseous starts.

    Raises
    ------
    ValueError
        For an ensemble below 2, n_collisions below 2 or a bad v0 range.
    """
    _check(ensemble, n_collisions, v0, v_exit, v_max, gas_fraction_min)
    rng = np.random.default_rng(seed)
    starts = gas_starts(rng, int(ensemble), p.lam, v0)
    runs = []
    for k, s in enumerate(starts):
        runs.append(gas_run(p, s, int(n_collisions), v_exit, v_max))
        if progress is not None:
            progress(k + 1, len(starts))
    acc = np.array([r.accel for r in runs if r.status == "ok"])
    n = int(acc.size)
    if n >= 2:
        mean, std = float(np.mean(acc)), float(np.std(acc, ddof=1))
        sem = std / math.sqrt(n)
    else:
        mean = std = sem = math.nan
    frac = float(np.mean([r.gaseous for r in runs]))
    v_end = [r.v_b for r in runs if r.status == "ok"]
    acc.setflags(write=False)
    return GasPoint(
        float(p.mu),
        mean,
        sem,
        std,
        n,
        len(runs) - n,
        frac,
        float(np.median(v_end)) if v_end else math.nan,
        bool(n >= 2 and frac >= gas_fraction_min),
        acc,
    )


def _check(ensemble, n_collisions, v0, v_exit, v_max, gas_fraction_min) -> None:
    if not 2 <= int(ensemble) <= 10_000_000:
        msg = f"ensemble={ensemble} is out of range: ensemble must lie in [2, 1e7]"
        raise ValueError(msg)
    if not 2 <= int(n_collisions) <= 10_000_000:
        msg = f"n_collisions={n_collisions} is out of range: n_collisions must lie in [2, 1e7]"
        raise ValueError(msg)
    lo, hi = (float(v) for v in v0)
    if not (math.isfinite(lo) and math.isfinite(hi) and 0.0 < lo <= hi <= 100.0):
        msg = f"v0={v0} is out of range: v0 must be (lo, hi) with 0 < lo <= hi <= 100"
        raise ValueError(msg)
    if not (math.isfinite(v_exit) and 0.0 <= v_exit < lo):
        msg = f"v_exit={v_exit} is out of range: v_exit must lie in [0, v0 lo={lo})"
        raise ValueError(msg)
    if not (math.isfinite(v_max) and v_max > hi):
        msg = f"v_max={v_max} is out of range: v_max must be > v0 hi={hi}"
        raise ValueError(msg)
    if not 0.0 <= gas_fraction_min <= 1.0:
        msg = f"gas_fraction_min={gas_fraction_min} is out of range: must lie in [0, 1]"
        raise ValueError(msg)


@dataclass(frozen=True, eq=False)
class GasSweep:
    """<v'>(mu) over a range of mu and the fit <v'> = mu - mu_g (seed fig. 4b).

    Attributes
    ----------
    mu_g, mu_g_err : float
        Fitted gaseous friction (slope fixed to 1) and its standard error.
    reduced_chi2 : float
        Of the slope-1 fit (about 1 if mu_I is constant within the error bars).
    slope, slope_err, mu_g_free, mu_g_free_err : float
        Free-slope fit <v'> = slope (mu - mu_g_free).
    n_fit : int
        Points used in the fits.
    status : str
        "converged" or "failed" (fewer than 2 usable points).
    """

    e: float
    f: float
    j: float
    lam: float
    points: tuple[GasPoint, ...]
    ensemble: int
    seed: int | None
    n_collisions: int
    v0: tuple[float, float]
    v_exit: float
    v_max: float
    mu_g: float
    mu_g_err: float
    reduced_chi2: float
    slope: float
    slope_err: float
    mu_g_free: float
    mu_g_free_err: float
    n_fit: int
    status: str
    message: str

    def as_dict(self) -> dict:
        return {
            "e": self.e,
            "f": self.f,
            "j": self.j,
            "lam": self.lam,
            "ensemble": self.ensemble,
            "seed": self.seed,
            "n_collisions": self.n_collisions,
            "v0": list(self.v0),
            "v_exit": self.v_exit,
            "v_max": self.v_max,
            "mu_g": self.mu_g,
            "mu_g_err": self.mu_g_err,
            "reduced_chi2": self.reduced_chi2,
            "slope": self.slope,
            "slope_err": self.slope_err,
            "mu_g_free": self.mu_g_free,
            "mu_g_free_err": self.mu_g_free_err,
            "n_fit": self.n_fit,
            "status": self.status,
            "message": self.message,
            "points": [
                {
                    "mu": q.mu,
                    "mean": q.mean,
                    "sem": q.sem,
                    "n": q.n,
                    "n_failed": q.n_failed,
                    "gas_fraction": q.gas_fraction,
                    "v_end_median": q.v_end_median,
                    "used_in_fit": q.used_in_fit,
                }
                for q in self.points
            ],
        }


def fit_mu_g(
    mu: np.ndarray, mean: np.ndarray, sem: np.ndarray
) -> tuple[float, float, float, float, float, float, float]:
    """Fits of <v'> = mu - mu_g (slope 1) and <v'> = s (mu - mu_g').

    Returns (mu_g, err, reduced_chi2, s, err_s, mu_g', err_mu_g'). Needs >= 2 points
    (>= 3 for a finite reduced chi2 of the free fit; NaN where undefined).
    """
    mu, mean, sem = (np.asarray(a, dtype=float) for a in (mu, mean, sem))
    w = 1.0 / np.maximum(sem, 1e-300) ** 2
    y = mu - mean
    mu_g = float(np.sum(w * y) / np.sum(w))
    err = float(1.0 / math.sqrt(np.sum(w)))
    chi2 = float(np.sum(w * (y - mu_g) ** 2))
    red = chi2 / (mu.size - 1) if mu.size > 1 else math.nan
    # free slope: mean = a + b mu, weighted linear least squares
    a_mat = np.column_stack([np.ones_like(mu), mu]) * np.sqrt(w)[:, None]
    coef, *_ = np.linalg.lstsq(a_mat, mean * np.sqrt(w), rcond=None)
    cov = np.linalg.pinv(a_mat.T @ a_mat)
    a, b = float(coef[0]), float(coef[1])
    err_b = float(math.sqrt(max(cov[1, 1], 0.0)))
    if b != 0.0:
        mg = -a / b
        # d(mg) = -da / b + a db / b^2
        gvec = np.array([-1.0 / b, a / b**2])
        err_mg = float(math.sqrt(max(gvec @ cov @ gvec, 0.0)))
    else:
        mg, err_mg = math.nan, math.nan
    return mu_g, err, red, b, err_b, mg, err_mg


def gas_sweep(
    e: float,
    f: float,
    mus: Sequence[float],
    ensemble: int = 100,
    seed: int | None = 0,
    *,
    j: float = 1.0 / 20.0,
    lam: float = 1.0,
    n_collisions: int = 200,
    v0: tuple[float, float] = (3.0, 6.0),
    v_exit: float = 1.0,
    v_max: float = 100.0,
    gas_fraction_min: float = 0.95,
    progress: Progress | None = None,
) -> GasSweep:
    """<v'> at each mu (independent ensembles from ``SeedSequence(seed).spawn``) and mu_g.

    ``progress(done, total)`` is called after every run (total = len(mus) * ensemble).
    """
    _check(ensemble, n_collisions, v0, v_exit, v_max, gas_fraction_min)
    mus = [float(m) for m in mus]
    if not mus:
        msg = "mus is empty: give at least one shear stress"
        raise ValueError(msg)
    children = np.random.SeedSequence(seed).spawn(len(mus))
    total = len(mus) * int(ensemble)
    points = []
    for k, (mu, child) in enumerate(zip(mus, children, strict=True)):
        p = GrainParams(mu=mu, e=e, f=f, j=j, lam=lam)
        off = k * int(ensemble)

        def prog(done, _n, off=off):
            if progress is not None:
                progress(off + done, total)

        points.append(
            gas_point(
                p,
                ensemble,
                child,
                n_collisions=n_collisions,
                v0=v0,
                v_exit=v_exit,
                v_max=v_max,
                gas_fraction_min=gas_fraction_min,
                progress=prog,
            )
        )
    used = [q for q in points if q.used_in_fit and q.sem > 0.0]
    nan7 = (math.nan,) * 7
    if len(used) >= 2:
        fit = fit_mu_g(
            np.array([q.mu for q in used]),
            np.array([q.mean for q in used]),
            np.array([q.sem for q in used]),
        )
        status = "converged"
        message = (
            f"mu_g from {len(used)} points where >= {gas_fraction_min:.0%} of the runs stayed "
            f"gaseous; slope-1 fit, reduced chi2 = {fit[2]:.3g}"
        )
    else:
        fit = nan7
        status = "failed"
        message = (
            f"only {len(used)} point(s) with >= {gas_fraction_min:.0%} gaseous runs: "
            "raise mu or the ensemble"
        )
    return GasSweep(
        float(e),
        float(f),
        float(j),
        float(lam),
        tuple(points),
        int(ensemble),
        seed,
        int(n_collisions),
        (float(v0[0]), float(v0[1])),
        float(v_exit),
        float(v_max),
        *fit,
        len(used),
        status,
        message,
    )
