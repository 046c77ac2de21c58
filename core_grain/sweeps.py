"""Branches of the phase diagram over mu (seed fig. 2) and transition sweeps (fig. 3)."""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import replace

import numpy as np

from core_grain.liquid_search import find_liquid
from core_grain.orbits import PeriodicOrbit, branch4, equilibria
from core_grain.params import GrainParams
from core_grain.transition_points import Transitions, liquid_branch, stable_end, transitions


def branches(p: GrainParams, mus: Iterable[float], tol: float = 1e-10) -> list[PeriodicOrbit]:
    """All four branches of fig. 2 at each mu in ``mus`` (points that exist).

    Branches 1 and 2 are the equilibria (mu < mu_s), branch 3 the liquid orbit traced by
    continuation (stable fixed points only; started by pushes, or by the complete liquid
    search where no push reaches it), branch 4 the bouncing orbit (closed form
    checked as a fixed point of the full return map; kept only where it converges).
    """
    mus = np.sort(np.asarray(list(mus), dtype=float))
    out: list[PeriodicOrbit] = []
    for mu in mus:
        out.extend(equilibria(p.with_mu(float(mu))))
    # branch 3 by continuation downward from the top (the liquid orbit is found by a push
    # where it is the attractor, then followed); if no push finds it, from the orbit that
    # the complete search finds (the summit start), continued both ways
    liquid = [o for o in liquid_branch(p, mus[::-1]) if o.status == "converged"]
    if not liquid:
        found = find_liquid(p, ("summit", "push")).orbit
        if found is not None:
            down = liquid_branch(p, mus[mus <= found.mu][::-1], start=found)
            up = liquid_branch(p, mus[mus > found.mu], start=found)
            liquid = [o for o in down + up if o.status == "converged"]
    out.extend(liquid)
    for mu in mus:
        if mu <= 0.0:
            continue
        o = branch4(p.with_mu(float(mu)), tol=tol)
        if o.status == "converged":
            out.append(o)
    return sorted(out, key=lambda o: (o.branch, o.mu))


def transitions_many(
    points: Sequence[GrainParams],
    progress: Callable[[int, int], None] | None = None,
    workers: int = 1,
    **options: float | int,
) -> list[Transitions]:
    """Transitions at each of ``points``, in order.

    ``options`` go to every ``transitions`` call (e.g. ``tol_mu``, ``n_fit``).
    ``workers`` > 1 spreads the points over that many local processes
    (``concurrent.futures.ProcessPoolExecutor``, one point at a time, so slow points do
    not hold up a whole batch); each point is deterministic, so the result does not
    depend on the number of workers.
    """
    if not (isinstance(workers, int) and workers >= 1):
        msg = f"workers={workers!r} is out of range: workers must be an integer >= 1"
        raise ValueError(msg)
    points = list(points)
    one = functools.partial(transitions, **options)
    out: list[Transitions] = []
    if workers == 1 or len(points) < 2:
        for k, q in enumerate(points):
            out.append(one(q))
            if progress is not None:
                progress(k + 1, len(points))
        return out
    from concurrent.futures import ProcessPoolExecutor

    with ProcessPoolExecutor(max_workers=min(workers, len(points))) as pool:
        for k, t in enumerate(pool.map(one, points)):
            out.append(t)
            if progress is not None:
                progress(k + 1, len(points))
    return out


def transition_sweep(
    base: GrainParams,
    name: str,
    values: Iterable[float],
    progress: Callable[[int, int], None] | None = None,
    workers: int = 1,
) -> list[Transitions]:
    """Transitions for each value of parameter ``name`` ("e", "f", "j" or "lam")."""
    if name not in ("e", "f", "j", "lam"):
        msg = f"sweep parameter {name!r} is unknown: must be one of e, f, j, lam"
        raise ValueError(msg)
    return transitions_many([replace(base, **{name: float(v)}) for v in values], progress, workers)


def liquid_window(
    p: GrainParams, seeds: Iterable[tuple[float, np.ndarray]] = (), tol_mu: float = 1e-7
) -> tuple[float, float, str, PeriodicOrbit | None]:
    """(lowest stable mu found, mu_p1, how the orbit ends, the orbit found), or NaNs.

    The orbit is looked for from ``seeds`` (continuation from a neighbour) and from the
    summit start (:func:`core_grain.liquid_search.find_liquid`); the pushes are left out
    because near the triple point the window is far narrower than their grid in mu.
    """
    found = find_liquid(p, ("seed", "summit"), seeds)
    if found.orbit is None:
        return math.nan, math.nan, "none", None
    top, kind = stable_end(p, found.orbit, tol_mu)
    return found.orbit.mu, top.mu, kind, found.orbit


def triple_point(
    base: GrainParams, e_lo: float = 0.0, e_hi: float = 0.99, tol: float = 1e-3
) -> tuple[float, str]:
    """Restitution e* where the stable liquid state's domain of existence disappears.

    Bisection in e on the existence of a stable period-one orbit (:func:`liquid_window`,
    starts: summit and continuation of the orbit at the last e that has one), to ``tol``
    in e. Returns (e*, message); the message gives the bracket and the width of the
    window in mu at its lower end. Windows narrower than 1e-7 in mu are not resolved
    (the summit start tries mu_homoclinic + 1e-7 first), so e* is a lower bound within
    that resolution. e_lo must have a liquid state and e_hi none.
    """
    seeds: list[tuple[float, np.ndarray]] = []

    def has_liquid(e: float) -> tuple[bool, float]:
        q = replace(base, e=e)
        mu_lo, mu_p1, _kind, orb = liquid_window(q, seeds)
        if orb is not None:
            seeds[:] = [(orb.mu, orb.z)]
            return True, mu_p1 - mu_lo
        return False, math.nan

    ok_lo, width = has_liquid(e_lo)
    if not ok_lo:
        return math.nan, f"no liquid state at e={e_lo}"
    if has_liquid(e_hi)[0]:
        return math.nan, f"liquid state still present at e={e_hi}"
    while e_hi - e_lo > tol:
        mid = 0.5 * (e_lo + e_hi)
        ok, w = has_liquid(mid)
        if ok:
            e_lo, width = mid, w
        else:
            e_hi = mid
    return 0.5 * (e_lo + e_hi), (
        f"bisection in e to {tol:g}: a stable liquid orbit at e={e_lo:.6g} (stable over "
        f"{width:.3g} in mu above the first one found), none at e={e_hi:.6g}"
    )
