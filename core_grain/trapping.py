r"""Trapping time of a grain set moving below mu_d: how long the liquid takes to freeze.

Andreotti 2007 (EPL 79, 34001): below mu_d the single grain has no liquid state. A grain
set moving decelerates (the transients mu_I = mu - dv/dt of :mod:`core_grain.friction`)
and ends at rest in a hollow. :func:`trap_time` measures that time directly: the grain
starts at rest in the hollow between grains 0 and 1, pushed at speed ``push``
tangentially to grain 1 (:func:`core_grain.orbits.push_state`), and is run
(:func:`core_grain.integrator.simulate`) until it rests; the time is the start of its
rest segment, the event located by the integrator's root finding.

The time is not monotone in the push: a faster grain may reach a hollow in a better phase
and stop sooner, by a fraction of its time. :class:`TrapTable` keeps the measured times
and their upper envelope, monotone in the push and in mu (a grain pushed harder, or
driven harder, traps no sooner), which is what a rate closure can use (the deposition of
the avalanche fronts, ``continuum.fronts.trapping``).

Units: the seed's rescaled units (lengths in d, time in sqrt(m / (P d)), velocity in
d sqrt(P d / m)).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from core_grain.integrator import simulate
from core_grain.orbits import push_state
from core_grain.params import J_SEED, GrainParams

#: Longest run of :func:`trap_time` (sqrt(m / (P d))).
T_MAX = 5000.0


def trap_time(p: GrainParams, push: float, t_max: float = T_MAX) -> float:
    """Time (sqrt(m / (P d))) for a grain pushed out of its hollow at ``push`` to rest.

    ``push`` (d sqrt(P d / m)) must be finite and > 0. Returns ``inf`` if the grain is
    still moving at ``t_max`` (it found a liquid state: mu above mu_d, or too close to it
    for the run). Raises RuntimeError if the integration fails.
    """
    if not (math.isfinite(push) and push > 0.0):
        msg = f"push={push!r} is out of range: push must be finite and > 0"
        raise ValueError(msg)
    x0, y0, vx, vy = push_state(p, push)
    tr = simulate(p, x0, y0, vx, vy, 0.0, t_end=t_max)
    if tr.status == "trapped":
        return float(tr.segments[-1].t0)
    if tr.success:
        return math.inf
    msg = f"trap_time: mu={p.mu}, push={push}: the run failed ({tr.status}: {tr.message})"
    raise RuntimeError(msg)


@dataclass(frozen=True, eq=False)
class TrapTable:
    """Trapping times on a grid of stresses mu (< mu_d) and pushes.

    Attributes
    ----------
    e, f, j, lam : float
        The grain (:class:`core_grain.params.GrainParams`).
    mu_d : float
        The grain's mu_d, above which a pushed grain may stay liquid.
    mu, push : ndarray
        Increasing grids: stresses in [0, mu_d) and pushes (d sqrt(P d / m)) > 0.
    time : ndarray
        Measured :func:`trap_time`, shape (mu.size, push.size).
    """

    e: float
    f: float
    j: float
    lam: float
    mu_d: float
    mu: np.ndarray
    push: np.ndarray
    time: np.ndarray

    @property
    def envelope(self) -> np.ndarray:
        """The upper envelope of ``time``, non-decreasing in the push and in mu."""
        return np.maximum.accumulate(np.maximum.accumulate(self.time, axis=1), axis=0)


def trap_table(
    e: float,
    f: float,
    mu_d: float,
    mu: Sequence[float] | np.ndarray,
    push: Sequence[float] | np.ndarray,
    *,
    j: float = J_SEED,
    lam: float = 1.0,
    t_max: float = T_MAX,
) -> TrapTable:
    """:func:`trap_time` on the grid ``mu`` x ``push`` (both increasing; mu in [0, mu_d)).

    Raises ValueError for a grid out of range and RuntimeError if a grain is still moving
    at ``t_max`` (no finite trapping time to tabulate).
    """
    m = np.asarray(mu, dtype=float)
    v = np.asarray(push, dtype=float)
    for name, arr in (("mu", m), ("push", v)):
        if arr.ndim != 1 or arr.size < 2 or not np.all(np.diff(arr) > 0.0):
            msg = f"{name} must be a strictly increasing 1D grid of at least 2 values"
            raise ValueError(msg)
    if not (m[0] >= 0.0 and m[-1] < mu_d):
        msg = f"mu must lie in [0, mu_d={mu_d:.6g}): got [{m[0]:.6g}, {m[-1]:.6g}]"
        raise ValueError(msg)
    if not v[0] > 0.0:
        msg = "push must be > 0"
        raise ValueError(msg)
    t = np.empty((m.size, v.size))
    for a, mu_a in enumerate(m):
        p = GrainParams(mu=float(mu_a), e=e, f=f, j=j, lam=lam)
        for b, push_b in enumerate(v):
            t[a, b] = trap_time(p, float(push_b), t_max)
    if not np.all(np.isfinite(t)):
        a, b = np.argwhere(~np.isfinite(t))[0]
        msg = f"mu={m[a]:.6g}, push={v[b]:.6g}: the grain is still moving at t_max={t_max}"
        raise RuntimeError(msg)
    return TrapTable(e, f, j, lam, float(mu_d), m, v, t)
