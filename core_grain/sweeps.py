"""Branches of the phase diagram over mu (seed fig. 2) and transition sweeps (fig. 3)."""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import replace

import numpy as np

from core_grain.orbits import PeriodicOrbit, branch4, equilibria
from core_grain.params import GrainParams
from core_grain.transition_points import Transitions, liquid_branch, transitions


def branches(p: GrainParams, mus: Iterable[float], tol: float = 1e-10) -> list[PeriodicOrbit]:
    """All four branches of fig. 2 at each mu in ``mus`` (points that exist).

    Branches 1 and 2 are the equilibria (mu < mu_s), branch 3 the liquid orbit traced by
    continuation (stable fixed points only), branch 4 the bouncing orbit (closed form
    checked as a fixed point of the full return map; kept only where it converges).
    """
    mus = np.sort(np.asarray(list(mus), dtype=float))
    out: list[PeriodicOrbit] = []
    for mu in mus:
        out.extend(equilibria(p.with_mu(float(mu))))
    # branch 3 by continuation downward from the top (the liquid orbit is found by a push
    # where it is the attractor, then followed)
    out.extend(o for o in liquid_branch(p, mus[::-1]) if o.status == "converged")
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


def triple_point(
    base: GrainParams, e_lo: float = 0.0, e_hi: float = 0.99, tol: float = 5e-3
) -> tuple[float, str]:
    """Restitution e* above which no liquid state exists (mu_inf <= mu_d), by bisection.

    Returns (e*, message). e_lo must have a liquid branch.
    """

    def has_liquid(e: float) -> bool:
        t = transitions(replace(base, e=e), tol_mu=1e-4, n_fit=4)
        return t.status == "converged" and t.mu_inf > t.mu_d

    if not has_liquid(e_lo):
        return math.nan, f"no liquid branch at e={e_lo}"
    if has_liquid(e_hi):
        return math.nan, f"liquid branch still present at e={e_hi}"
    while e_hi - e_lo > tol:
        mid = 0.5 * (e_lo + e_hi)
        if has_liquid(mid):
            e_lo = mid
        else:
            e_hi = mid
    return 0.5 * (e_lo + e_hi), f"bisection in e to {tol}"
