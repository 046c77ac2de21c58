r"""Where the stable liquid orbit (branch 3) lives, found from several distinct starts.

The outcome of one push from the hollow is erratic in the frictional, inelastic regime
(at e = 0.7, f = 0.25, mu = 0.2, pushes of speed 0.5 and 0.9 reach the stable orbit,
0.7 and 1.0 end solid, 2.0 gaseous), so a search by pushes alone misses windows of
the liquid state. The search here tries starts that differ physically:

* **summit** (the unstable equilibrium, branch 2): the grain at rest 1e-4 rad past the
  top of a line grain, tan(theta) = -mu. Near the lower end mu_d of branch 3 the liquid
  orbit passes close to that saddle (its period diverges logarithmically there, the
  seed's eq. (3)), and mu_d is where the summit start stops reaching the next summit:
  the homoclinic connection. :func:`homoclinic_mu` bisects that one-grain passage in
  mu, and the fixed point just above it is the start. This start finds windows of the
  liquid state ~1e-5 wide in mu (e = 0.9, f = 0.25) that no grid in mu would hit;
* **push**: pushes of several speeds from the hollow at a grid of mu, each run forward
  and classified (:func:`core_grain.orbits.liquid_state`);
* **seed**: continuation from a neighbour: stable orbits (mu, z) found at nearby
  parameters (in mu, e or f) used as Newton guesses at this grain's parameters.

:func:`find_liquid` returns the first stable period-one orbit, with the name of the start
that found it and the log of every start tried; it returns no orbit only when every start
failed. Reference: Andreotti 2007, EPL 79, 34001, fig. 2 and eq. (3).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from core_grain.orbits import PeriodicOrbit, find_orbit, first_impacts, liquid_state
from core_grain.params import GrainParams

STARTS = ("seed", "summit", "push")
"""The default order of the starts: neighbours' orbits (one Newton solve each), then the
summit (it found the liquid at every point of the fig. 3 case), the push grid last (140
runs when it fails). The result does not depend on the order (to the tolerances of mu_d,
mu_p1 and mu_inf; tested)."""

PUSH_SPEEDS = (1.0, 0.5, 0.7, 0.9, 1.2, 1.5, 2.0)
"""Push speeds from the hollow, in d sqrt(P d / m)."""

# rad past the summit. The passage threshold moves as eps^2 (2.5e-9 in mu at 1e-4, 2.5e-7
# at 1e-3, measured at e = 0 and e = 0.7, 0.9 with f = 0.25): far below the first offset
# above it (1e-7). Closer to the top the start lies on the separatrix within the closed
# form's tolerance and the phase is integrated numerically, 75 times slower.
_SUMMIT_EPS = 1e-4
_OFFSETS = (1e-7, 1e-6, 1e-5, 1e-4, 1e-3, 1e-2)  # mu above the homoclinic point tried


@dataclass(frozen=True)
class LiquidFind:
    """Outcome of the search: the first stable orbit and who found it.

    ``orbit`` is None when every start failed; ``start`` is then "none". ``tried`` lists
    every start tried, in order, with its outcome; ``mu_homoclinic`` is the lower end of
    branch 3 from the summit start (NaN if that start did not run or found none).
    """

    orbit: PeriodicOrbit | None
    start: str
    tried: tuple[str, ...]
    mu_homoclinic: float


def summit_start(
    p: GrainParams, eps: float = _SUMMIT_EPS
) -> tuple[float, float, float, float, float]:
    """(x, y, vx, vy, omega): at rest on line grain 0, ``eps`` rad downhill of its summit.

    The summit is the unstable equilibrium tan(theta) = -mu of branch 2 (mu < mu_s).
    """
    th = -math.atan(p.mu) + eps
    return math.sin(th), math.cos(th), 0.0, 0.0, 0.0


def passes_summit(p: GrainParams, eps: float = _SUMMIT_EPS) -> tuple[bool, np.ndarray]:
    """Does the grain started at the summit of grain 0 reach grain 2 (over grain 1's top)?

    Returns (passes, post-collision states at the first impact on grains 1 and 2).
    """
    states, _times, _status = first_impacts(p, *summit_start(p, eps), n_grains=2, t_max=400.0)
    return len(states) >= 2, states


def homoclinic_mu(p: GrainParams, tol: float = 1e-9) -> float:
    """Lower end of the liquid branch from the summit start, by bisection in mu to ``tol``.

    Below it the grain started at a summit is trapped in the next hollow; above it the
    grain passes over the next summit. The passage is bisected on (0, mu_s), where the
    summit exists; NaN if it is not bracketed there (no passage below mu_s, or passage
    already at mu ~ 0).
    """
    lo, hi = 1e-6, p.mu_s * (1.0 - 1e-9)
    if passes_summit(p.with_mu(lo))[0] or not passes_summit(p.with_mu(hi))[0]:
        return math.nan
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        if passes_summit(p.with_mu(mid))[0]:
            hi = mid
        else:
            lo = mid
    return hi


def _stable(orb: PeriodicOrbit | None) -> bool:
    return orb is not None and orb.status == "converged" and orb.stable and orb.v > 0.0


def _from_summit(p: GrainParams) -> tuple[PeriodicOrbit | None, str, float]:
    mu_h = homoclinic_mu(p)
    if not math.isfinite(mu_h):
        return None, "summit: the summit start passes at no mu in (0, mu_s) or at all", mu_h
    for d in _OFFSETS:
        q = p.with_mu(mu_h + d)
        ok, states = passes_summit(q)
        if not ok:
            continue
        orb = find_orbit(q, states[-1], branch=3)
        if _stable(orb):
            return orb, f"summit: stable orbit at mu_homoclinic + {d:g}", mu_h
    return None, f"summit: no stable orbit just above mu_homoclinic = {mu_h:.9g}", mu_h


def _from_pushes(p: GrainParams, mus: Sequence[float]) -> tuple[PeriodicOrbit | None, str]:
    for mu in mus:
        q = p.with_mu(float(mu))
        for speed in PUSH_SPEEDS:
            st = liquid_state(q, n_grains=60, speed=speed)
            if _stable(st.orbit):
                return st.orbit, f"push: speed {speed:g} at mu = {mu:.6g}"
    return None, f"push: {len(PUSH_SPEEDS)} speeds at {len(mus)} values of mu, none liquid"


def _from_seeds(
    p: GrainParams, seeds: Iterable[tuple[float, np.ndarray]]
) -> tuple[PeriodicOrbit | None, str]:
    n = 0
    for mu, z in seeds:
        n += 1
        orb = find_orbit(p.with_mu(float(mu)), np.asarray(z, dtype=float), branch=3)
        if _stable(orb):
            return orb, f"seed: continuation of a neighbour's orbit at mu = {mu:.6g}"
    return None, f"seed: {n} neighbour orbit(s), none continued to a stable orbit"


def find_liquid(
    p: GrainParams,
    starts: Sequence[str] = STARTS,
    seeds: Iterable[tuple[float, np.ndarray]] = (),
    mus: Sequence[float] | None = None,
) -> LiquidFind:
    """First stable period-one liquid orbit of ``p`` (its mu is ignored) from ``starts``.

    ``starts`` is an ordering of "seed", "push" and "summit" (see the module docstring);
    ``seeds`` are (mu, post-collision state) pairs of stable orbits at neighbouring
    parameters; ``mus`` the grid of the pushes (default 20 values up to 1.2 mu_s). The
    result is "no liquid" (``orbit`` None) only when every start failed.

    Raises
    ------
    ValueError
        For an unknown or repeated start.
    """
    if not starts or len(set(starts)) != len(starts) or set(starts) - set(STARTS):
        msg = f"starts={tuple(starts)!r} is invalid: give distinct names among {STARTS}"
        raise ValueError(msg)
    grid = np.linspace(0.05, 1.0, 20) * p.mu_s * 1.2 if mus is None else np.asarray(mus)
    tried: list[str] = []
    mu_h = math.nan
    seeds = list(seeds)
    for name in starts:
        if name == "seed":
            orb, why = _from_seeds(p, seeds)
        elif name == "push":
            orb, why = _from_pushes(p, grid)
        else:
            orb, why, mu_h = _from_summit(p)
        tried.append(why)
        if orb is not None:
            return LiquidFind(orb, name, tuple(tried), mu_h)
    return LiquidFind(None, "none", tuple(tried), mu_h)
