r"""Observables of a trajectory: the seed's coarse-grained velocity v(t).

Andreotti 2007 (EPL 79, 34001): v(t) = 1 / tau(t), where tau(t) is the time needed
to move by one grain diameter, centred on t:

.. math:: x(t + \tau/2) - x(t - \tau/2) = 1 .

tau is found by bracketing and Brent's method (``scipy.optimize.brentq``). Near the
ends of the run, or while the grain is trapped, tau does not exist; those times are
reported in ``defined`` = False (v is then 0 for a grain at rest, and NaN only where
the window leaves the run, flagged by ``defined``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from core_grain.integrator import Trajectory


@dataclass(frozen=True)
class CoarseVelocity:
    """Coarse-grained velocity on a time grid, with where it is defined."""

    t: np.ndarray
    v: np.ndarray
    defined: np.ndarray
    xtol: float


#: Up to this many times, each root is found by Brent's method; more are solved together
#: by a vectorised bisection (one ``positions`` call per halving for all of them).
_SCALAR_MAX = 8


def coarse_velocity(traj: Trajectory, t, xtol: float = 1e-12) -> CoarseVelocity:
    """The seed's v(t) = 1/tau(t) at the times ``t`` (rescaled units: v in d sqrt(P d / m)).

    tau(t) solves x(t + tau/2) - x(t - tau/2) = 1: its bracket is shrunk geometrically from
    the widest window that fits in the run to the first crossing (x may back-track), then
    the root is found to ``xtol`` by Brent's method (a few times) or by a bisection
    vectorised over all the times (many). Both stop within ``xtol`` of the root.

    Parameters
    ----------
    traj : Trajectory
        A run of :func:`core_grain.integrator.simulate`.
    t : array_like
        Times in [0, traj.t_end].
    xtol : float
        Absolute tolerance on tau.
    """
    t = np.atleast_1d(np.asarray(t, dtype=float))
    if t.size <= _SCALAR_MAX:
        return _coarse_velocity_scalar(traj, t, xtol)
    v = np.full(t.shape, np.nan)
    ok = np.zeros(t.shape, dtype=bool)
    t_end = traj.t_end

    def gap(tau: np.ndarray, tc: np.ndarray) -> np.ndarray:
        x, _ = traj.positions(np.concatenate([tc - 0.5 * tau, tc + 0.5 * tau]))
        return x[tc.size :] - x[: tc.size] - 1.0

    tau_max = 2.0 * np.minimum(t, t_end - t)
    idx = np.flatnonzero(tau_max > 0.0)
    if idx.size == 0:
        return CoarseVelocity(t, v, ok, xtol)
    short = gap(tau_max[idx], t[idx]) < 0.0
    if traj.status == "trapped":  # at rest for good: v = 0, defined
        rest = idx[short & (t[idx] >= traj.segments[-1].t0)]
        v[rest], ok[rest] = 0.0, True
    idx = idx[~short]
    tc, tau = t[idx], tau_max[idx].copy()
    # shrink each bracket geometrically to the first crossing (x may back-track)
    active = np.ones(idx.size, dtype=bool)
    while True:
        act = np.flatnonzero(active & (tau > 1e-9))
        if act.size == 0:
            break
        wide = gap(0.5 * tau[act], tc[act]) >= 0.0
        tau[act[wide]] *= 0.5
        active[act[~wide]] = False
    lo, hi = 0.5 * tau, tau
    good = gap(lo, tc) < 0.0  # gap(hi) >= 0 by construction
    idx, tc, lo, hi = idx[good], tc[good], lo[good], hi[good]
    while True:
        mid = 0.5 * (lo + hi)
        # stop at xtol, or where lo and hi are adjacent floats (a large tau, or xtol = 0)
        wide = np.flatnonzero((hi - lo > xtol) & (mid > lo) & (mid < hi))
        if wide.size == 0:
            break
        mid = mid[wide]
        up = gap(mid, tc[wide]) >= 0.0
        hi[wide[up]] = mid[up]
        lo[wide[~up]] = mid[~up]
    v[idx], ok[idx] = 1.0 / (0.5 * (lo + hi)), True
    return CoarseVelocity(t, v, ok, xtol)


def _coarse_velocity_scalar(traj: Trajectory, t: np.ndarray, xtol: float) -> CoarseVelocity:
    v = np.full(t.shape, np.nan)
    ok = np.zeros(t.shape, dtype=bool)
    t_end = traj.t_end

    def gap(tau, tc):
        x, _ = traj.positions([tc - 0.5 * tau, tc + 0.5 * tau])
        return x[1] - x[0] - 1.0

    for k, tc in enumerate(t):
        tau_max = 2.0 * min(tc, t_end - tc)
        if tau_max <= 0.0:
            continue
        if gap(tau_max, tc) < 0.0:
            if traj.status == "trapped" and tc >= traj.segments[-1].t0:
                v[k], ok[k] = 0.0, True
            continue
        # shrink the bracket geometrically to the first crossing (x may back-track)
        tau = tau_max
        while tau > 1e-9 and gap(0.5 * tau, tc) >= 0.0:
            tau *= 0.5
        lo, hi = 0.5 * tau, tau
        if gap(lo, tc) >= 0.0:
            continue
        root = brentq(gap, lo, hi, args=(tc,), xtol=xtol)
        v[k], ok[k] = 1.0 / root, True
    return CoarseVelocity(t, v, ok, xtol)
