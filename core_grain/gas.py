r"""Gaseous regime of the single grain: ensemble-averaged acceleration (seed fig. 4b).

Andreotti 2007 (EPL 79, 34001). Once the grain makes large hops, the positions of its
impacts are random and mu_I = mu - v' is scattered, so the seed averages the
acceleration over an ensemble of initial conditions. In the accelerated regime
(v >> 1) the average follows eq. (5) with a constant friction,

.. math:: \langle \dot v \rangle = \mu - \mu_g ,

and the seed finds mu_g ~ 0.32. The model gives mu_g = 0.2946 +- 0.0012 at e = f = 0
(case friction_fig4), with a free slope of 0.958 +- 0.006: mu_I rises a little with mu,
because a collision takes a fraction of the velocity the grain arrives with, which holds
what the flight gained at mu (docs/grain_rheology.md).

Protocol (all in the seed's rescaled units):

* **Initial conditions** (:func:`gas_starts`): the grain in flight above the line,
  x0 uniform over one spacing, y0 uniform in [1.2, 1.7] d (above every line grain),
  speed uniform in ``v0`` (default [3, 6] d sqrt(P d / m), i.e. v >> I_inf ~ 1) at an
  angle uniform in [-0.3, 0.3] rad from the downhill direction, no spin. Drawn with
  ``numpy.random.default_rng`` from a seed; a sweep gives every mu its own
  ``SeedSequence`` child, so a run is reproducible from (seed, mus, ensemble).
* **One run** (:func:`gas_run`) ends at the first collision the grain *arrives* at with
  a speed below ``v_exit`` (default 1, about I_inf: the grain is back in the dense
  regime; the run is not gaseous) or above ``v_max`` (default 100: the grain has
  escaped; beyond, the flights last thousands of time units and a few collisions carry
  the whole run), or at collision ``n_collisions``. The speed on arrival is that of the
  exact parabola since the previous event (:func:`arrival_velocity`), so the decision
  to stop never looks at a collision's outcome, and the outcome of the last collision
  is part of the run.
* **Its window** runs from just after collision ``n_skip`` (default 1: the first flight
  starts from a drawn state, not from a collision; 0 starts at t = 0) to just after the
  last collision, and its acceleration is the along-slope momentum balance
  (:func:`window_acceleration`), (vx(t_b) - vx(t_a)) / (t_b - t_a): the exact time
  average of the acceleration over whole flight + collision intervals, every collision
  of the window included. In flight vx' = mu; collisions and contact phases (rolling,
  sliding: they occur when a grain falls back towards the liquid) change vx by their
  tangential impulse or force, so mu - <v'> is the mean tangential contact force mu_I.
  A run with at most ``n_skip`` collisions has no window (status "no-window").
* **Ensemble** (:func:`ensemble_acceleration`): the M windows pooled, <v'> = sum dv /
  sum dt, with the ratio estimator's standard error. Pooling (each run weighted by its
  duration) makes the mean independent of where the runs stop if mu_I is constant
  (optional stopping); the plain mean of the per-run ratios is not (its docstring). A
  point is used in the fit of mu_g only if at least ``gas_fraction_min`` of its runs
  stayed gaseous to the end (near and below mu_g, grains fall back into the liquid).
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


def window_acceleration(times: Sequence[float], vx_post: Sequence[float], n_skip: int) -> float:
    r"""Mean along-slope acceleration of one run between two post-collision instants.

    ``times[0]``, ``vx_post[0]`` are the start of the run (t = 0, the initial vx);
    ``times[k]``, ``vx_post[k]`` (k >= 1) the time of the k-th collision and the
    along-slope velocity just after it. The window runs from just after collision
    ``n_skip`` (the start itself for ``n_skip = 0``) to just after the last collision:

    .. math:: \langle \dot v \rangle = \frac{v_x^+(t_b) - v_x^+(t_a)}{t_b - t_a} .

    This is the along-slope momentum balance, exact whatever happens in between: in
    flight v_x' = mu exactly, each collision changes v_x by its tangential impulse, a
    contact phase (rolling, sliding) by the time integral of its contact force, so the
    ratio is the time average of the acceleration over whole flight + contact
    intervals and mu - ratio is the mean along-slope contact force mu_I over
    [t_a, t_b]. Every collision in the window counts, the last one included.

    Returns NaN for a window of zero duration (all its collisions at one instant).

    Raises
    ------
    ValueError
        If the arrays differ in length or are not one-dimensional, ``times`` decreases,
        or ``n_skip`` is not in [0, len(times) - 2] (the window needs one collision).
    """
    t = np.asarray(times, dtype=float)
    v = np.asarray(vx_post, dtype=float)
    if t.ndim != 1 or t.shape != v.shape:
        msg = f"times and vx_post must be 1-D of one length (got {t.shape}, {v.shape})"
        raise ValueError(msg)
    if not (isinstance(n_skip, (int, np.integer)) and 0 <= n_skip <= t.size - 2):
        msg = f"n_skip={n_skip!r} is out of range: n_skip must be an integer in [0, {t.size - 2}]"
        raise ValueError(msg)
    if np.any(np.diff(t) < 0.0):
        msg = "times must not decrease"
        raise ValueError(msg)
    dt = float(t[-1] - t[n_skip])
    return float(v[-1] - v[n_skip]) / dt if dt > 0.0 else math.nan


def arrival_velocity(prev: tuple[float, float, float], t: float, mu: float) -> tuple[float, float]:
    """Velocity (vx, vy) of the grain arriving at a collision at time ``t``.

    ``prev`` = (t, vx, vy) of the integrator's previous event (or the start). Between two
    events the grain flies, or the phase that ends at the previous event (a contact phase
    reaching a hollow, the collision before in a hollow cascade) leaves it at the same
    instant: a contact phase always ends with an event of its own (take-off, hollow,
    slip, stick), so the last piece before a collision is a parabola from ``prev``,
    v = (vx + mu dt, vy - dt), of zero length at the same instant.
    """
    dt = t - prev[0]
    return prev[1] + mu * dt, prev[2] - dt


@dataclass(frozen=True)
class GasRun:
    """One run: mean acceleration over its window [t_a, t_b] and whether it stayed gaseous.

    t_a is just after collision ``n_skip`` (the start for ``n_skip = 0``), t_b just after
    the last collision of the run; v_a, v_b are the along-slope velocities vx there.
    """

    accel: float  # (v_b - v_a) / (t_b - t_a), P d^2 / m units (d sqrt(P d/m) per time)
    v_a: float
    v_b: float
    t_a: float
    t_b: float
    collisions: int
    gaseous: bool  # reached n_collisions or v_max without arriving below v_exit
    status: str  # "ok" | "no-window"
    end: str = ""  # "n_collisions" | "v_max" | "v_exit" | the integrator's status
    contact_phases: int = 0  # rolling / sliding phases in the run


def gas_run(
    p: GrainParams,
    start: Sequence[float],
    n_collisions: int = 200,
    v_exit: float = 1.0,
    v_max: float = 100.0,
    t_max: float = 1e4,
    *,
    n_skip: int = 1,
) -> GasRun:
    """Run one gaseous initial state and measure its mean acceleration.

    The run ends at the first collision the grain *arrives* at with a speed outside
    [v_exit, v_max] (the speed just before it, from the exact parabola since the
    previous event), at collision ``n_collisions``, or at ``t_max``; that last
    collision's outcome is part of the run. The decision to stop uses only what happened
    before the collision, never its outcome. The acceleration is
    :func:`window_acceleration` from just after collision ``n_skip`` to just after the
    last collision; a run with at most ``n_skip`` collisions has no window
    (status "no-window").
    """
    x0, y0, vx0, vy0, om0 = map(float, start)
    times, vxs = [0.0], [vx0]
    rec = {"prev": (0.0, vx0, vy0), "end": ""}

    def stop(ev) -> bool:
        prev, rec["prev"] = rec["prev"], (ev.t, ev.vx, ev.vy)
        if ev.kind != "collision":
            return False
        speed_in = math.hypot(*arrival_velocity(prev, ev.t, p.mu))
        times.append(ev.t)
        vxs.append(ev.vx)
        if speed_in < v_exit:
            rec["end"] = "v_exit"
        elif speed_in > v_max:
            rec["end"] = "v_max"
        elif len(times) - 1 >= n_collisions:
            rec["end"] = "n_collisions"
        return bool(rec["end"])

    traj = simulate(p, x0, y0, vx0, vy0, om0, t_end=t_max, stop=stop)
    n = len(times) - 1
    end = rec["end"] or traj.status
    gaseous = end in ("n_collisions", "v_max")
    phases = int(traj.counts.get("contact_phases", 0))
    if n <= n_skip:
        tb, vb = times[-1], vxs[-1]
        return GasRun(math.nan, vb, vb, tb, tb, n, gaseous, "no-window", end, phases)
    accel = window_acceleration(times, vxs, n_skip)
    status = "ok" if math.isfinite(accel) else "no-window"
    return GasRun(
        accel, vxs[n_skip], vxs[-1], times[n_skip], times[-1], n, gaseous, status, end, phases
    )


def ensemble_acceleration(dv: Sequence[float], dt: Sequence[float]) -> tuple[float, float, float]:
    r"""Ensemble mean acceleration of M runs: total momentum change over total time.

    With run i changing its along-slope velocity by dv_i over a window of duration dt_i,

    .. math:: \langle \dot v \rangle = \frac{\sum_i dv_i}{\sum_i dt_i} ,

    the time average of the acceleration over all the windows together (each run
    weighted by its duration). Returns (mean, std, sem) with the ratio estimator's
    scatter std^2 = sum_i ((dv_i - mean dt_i) / mean(dt))^2 / (M - 1) and sem = std / sqrt(M).

    Why the pooled ratio and not the mean of the per-run ratios dv_i / dt_i: if mu_I is
    constant (eq. (5)), each collision interval k of a run has dv_k - <v'> dt_k of mean
    zero given the past (dv_k and dt_k may grow with the speed), so their sum over a run
    is a martingale and its mean vanishes at any stopping time (optional stopping): the
    pooled ratio does not depend on where the runs stop, as long as the decision to stop
    uses the past only. The mean of the ratios does. A run that stops once it reaches
    v_max has dv ~ v_max - v_a nearly fixed and a random duration, so
    E[dv / dt] > E[dv] / E[dt] (Jensen): +0.0027 to +0.0042 at e = f = 0, mu = 0.4-1.0
    (docs/gas_variants.py). A run stopped at a fixed count errs the other way (a
    synthetic gas in tests/core_grain/test_gas.py shows both).

    Raises
    ------
    ValueError
        If the arrays differ in length, hold fewer than 2 runs, or a duration is not > 0.
    """
    v = np.asarray(dv, dtype=float)
    t = np.asarray(dt, dtype=float)
    if v.ndim != 1 or v.shape != t.shape or v.size < 2:
        msg = f"dv and dt must be 1-D of one length >= 2 (got {v.shape}, {t.shape})"
        raise ValueError(msg)
    if not np.all(t > 0.0):  # NaN fails too
        msg = "dt must be > 0 for every run"
        raise ValueError(msg)
    mean = float(np.sum(v) / np.sum(t))
    res = (v - mean * t) / np.mean(t)
    std = float(np.std(res, ddof=1))
    return mean, std, std / math.sqrt(v.size)


@dataclass(frozen=True, eq=False)
class GasPoint:
    """Ensemble average of the acceleration at one mu.

    ``mean``, ``std`` and ``sem`` are those of :func:`ensemble_acceleration` over the
    runs with a window (``n``); ``accels`` are these runs' own accelerations and
    ``durations`` their windows t_b - t_a; ``gas_fraction`` is the fraction of all runs
    that stayed gaseous to the end.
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
    durations: np.ndarray | None = None


def gas_point(
    p: GrainParams,
    ensemble: int = 100,
    seed: int | np.random.SeedSequence | None = 0,
    *,
    n_collisions: int = 200,
    v0: tuple[float, float] = (3.0, 6.0),
    v_exit: float = 1.0,
    v_max: float = 100.0,
    n_skip: int = 1,
    gas_fraction_min: float = 0.95,
    progress: Progress | None = None,
) -> GasPoint:
    """Mean acceleration <v'> at ``p.mu`` over ``ensemble`` random gaseous starts.

    Each start is one :func:`gas_run` (window from collision ``n_skip`` to the end of the
    run); the runs are pooled by :func:`ensemble_acceleration`.

    Raises
    ------
    ValueError
        For an ensemble below 2, n_collisions below 2, a bad v0 range, v_exit, v_max,
        n_skip outside [0, n_collisions - 1] or gas_fraction_min outside [0, 1].
    """
    _check(ensemble, n_collisions, v0, v_exit, v_max, gas_fraction_min, n_skip)
    rng = np.random.default_rng(seed)
    starts = gas_starts(rng, int(ensemble), p.lam, v0)
    runs = []
    for k, s in enumerate(starts):
        runs.append(gas_run(p, s, int(n_collisions), v_exit, v_max, n_skip=int(n_skip)))
        if progress is not None:
            progress(k + 1, len(starts))
    ok = [r for r in runs if r.status == "ok"]
    acc = np.array([r.accel for r in ok])
    dur = np.array([r.t_b - r.t_a for r in ok])
    n = len(ok)
    if n >= 2:
        mean, std, sem = ensemble_acceleration([r.v_b - r.v_a for r in ok], dur)
    else:
        mean = std = sem = math.nan
    frac = float(np.mean([r.gaseous for r in runs]))
    v_end = [r.v_b for r in ok]
    acc.setflags(write=False)
    dur.setflags(write=False)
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
        dur,
    )


def _check(ensemble, n_collisions, v0, v_exit, v_max, gas_fraction_min, n_skip) -> None:
    if not 2 <= int(ensemble) <= 10_000_000:
        msg = f"ensemble={ensemble} is out of range: ensemble must lie in [2, 1e7]"
        raise ValueError(msg)
    if not 2 <= int(n_collisions) <= 10_000_000:
        msg = f"n_collisions={n_collisions} is out of range: n_collisions must lie in [2, 1e7]"
        raise ValueError(msg)
    if not (
        isinstance(n_skip, (int, np.integer))
        and not isinstance(n_skip, bool)
        and 0 <= n_skip < int(n_collisions)
    ):
        msg = (
            f"n_skip={n_skip!r} is out of range: n_skip must be an integer in "
            f"[0, n_collisions - 1 = {int(n_collisions) - 1}]"
        )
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
    n_skip: int = 1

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
            "n_skip": self.n_skip,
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
    n_skip: int = 1,
    gas_fraction_min: float = 0.95,
    progress: Progress | None = None,
) -> GasSweep:
    """<v'> at each mu (independent ensembles from ``SeedSequence(seed).spawn``) and mu_g.

    ``progress(done, total)`` is called after every run (total = len(mus) * ensemble).
    """
    _check(ensemble, n_collisions, v0, v_exit, v_max, gas_fraction_min, n_skip)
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
                n_skip=n_skip,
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
        int(n_skip),
    )
