r"""Static and dynamic friction of the line against its spacing (seed fig. 6a).

Andreotti 2007 (EPL 79, 34001), "Non-local effects": as mu_s characterises the energy
gap a grain must overcome, the model "predicts that mu_d should be proportional to
mu_s". The seed tests this on experiments (fig. 6a, mu_d(h) against mu_s(h) for layers
of thickness h). Here the single-grain model is tested directly: the spacing lam of the
line grains (1 <= lam < 2) changes the depth of the hollows,

.. math:: \mu_s(\lambda) = \tan\theta_h, \qquad \theta_h = \arcsin(\lambda / 2),

and mu_d(lam) is the lower end of the liquid branch at fixed (e, f, j). The ratio
kappa = mu_d / mu_s is what the continuum thickness laws use to set mu_d(h) from
mu_s(h) (:class:`continuum.laws.thickness`, ``kappa``).

mu_d is found from the first stable period-one liquid orbit, looked for from the
summit start (:mod:`core_grain.liquid_search`: the lower end of the branch is where a
grain released at a summit stops reaching the next one) and, if that fails, by scanning
mu upward over (0, mu_s) with pushes out of the hollow; the lower end of the branch is
then bisected (:func:`core_grain.transition_points.find_mu_d`) to ``tol_mu``. A point
where both fail comes back with status "no-liquid", never a silent NaN.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from core_grain.liquid_search import find_liquid
from core_grain.orbits import liquid_state
from core_grain.params import J_SEED, GrainParams
from core_grain.transition_points import check_spacing, find_mu_d


@dataclass(frozen=True)
class SpacingPoint:
    """mu_s and mu_d at one line spacing lam."""

    lam: float
    mu_s: float
    mu_d: float
    ratio: float  # mu_d / mu_s
    tol_mu: float
    status: str  # "converged" | "no-liquid"
    message: str


def mu_d_at(
    p: GrainParams,
    *,
    n_scan: int = 48,
    tol_mu: float = 1e-6,
    push: float = 0.5,
    hint: float | None = None,
) -> SpacingPoint:
    """mu_d for the parameters of ``p`` (its mu is ignored), with mu_s and their ratio.

    The summit start is tried first; the push scan only if it finds no stable orbit. The
    scan covers (0, mu_s] on ``n_scan`` points. With ``hint`` (a lower bound on
    mu_d, e.g. mu_d at a smaller spacing) it first covers [hint, (hint + mu_s) / 2] on
    ``n_scan`` points, where a narrow liquid window is then resolved 2-4 times finer.
    """
    if not 4 <= int(n_scan) <= 10_000:
        msg = f"n_scan={n_scan} is out of range: n_scan must lie in [4, 10000]"
        raise ValueError(msg)
    if not (math.isfinite(tol_mu) and 0.0 < tol_mu < 0.1):
        msg = f"tol_mu={tol_mu} is out of range: tol_mu must lie in (0, 0.1)"
        raise ValueError(msg)
    mu_s = p.mu_s

    def converged(mu: float, z: np.ndarray, how: str) -> SpacingPoint:
        mu_d = find_mu_d(p, mu, z, tol_mu)
        why = f"liquid orbit {how}; lower end bisected to {tol_mu:g}"
        return SpacingPoint(p.lam, mu_s, mu_d, mu_d / mu_s, tol_mu, "converged", why)

    found = find_liquid(p, ("summit",))
    if found.orbit is not None:
        return converged(
            found.orbit.mu, found.orbit.z, f"from the summit start, at mu = {found.orbit.mu:.7g}"
        )
    grid = np.linspace(0.02, 1.0, int(n_scan)) * mu_s
    if hint is not None and 0.0 < hint < mu_s:
        grid = np.concatenate([np.linspace(hint, 0.5 * (hint + mu_s), int(n_scan)), grid])
    tries = [(float(mu), push) for mu in grid]
    if hint is not None:  # a second push speed over the window above the hint
        tries += [(float(mu), 2.0 * push) for mu in grid[: int(n_scan)]]
    for mu, speed in tries:
        st = liquid_state(p.with_mu(mu), n_grains=60, speed=speed)
        if st.kind == "periodic" and st.orbit is not None and st.orbit.stable:
            return converged(mu, st.orbit.z, f"first found at mu = {mu:.5g} (push {speed:g})")
    return SpacingPoint(
        p.lam,
        mu_s,
        math.nan,
        math.nan,
        tol_mu,
        "no-liquid",
        f"no stable liquid orbit from the summit start ({found.tried[-1]}), nor on a "
        f"{n_scan}-point scan of (0, mu_s] from a push {push}",
    )


@dataclass(frozen=True, eq=False)
class SpacingSweep:
    """mu_s(lam), mu_d(lam) at fixed (e, f, j) and the test of mu_d proportional to mu_s.

    Attributes
    ----------
    kappa : float
        Mean of mu_d / mu_s over the converged points.
    kappa_std : float
        Standard deviation of the ratio over those points.
    kappa_min, kappa_max : float
        Extremes of the ratio.
    spread : float
        (kappa_max - kappa_min) / kappa: the relative variation of the ratio.
    slope, intercept : float
        Least-squares line mu_d = slope mu_s + intercept (proportionality: intercept 0).
    proportional : bool
        Whether the ratio is constant to ``rel_tol`` (spread <= rel_tol).
    """

    e: float
    f: float
    j: float
    points: tuple[SpacingPoint, ...]
    kappa: float
    kappa_std: float
    kappa_min: float
    kappa_max: float
    spread: float
    slope: float
    intercept: float
    rel_tol: float
    proportional: bool
    status: str
    message: str

    def as_dict(self) -> dict:
        return {
            "e": self.e,
            "f": self.f,
            "j": self.j,
            "kappa": self.kappa,
            "kappa_std": self.kappa_std,
            "kappa_min": self.kappa_min,
            "kappa_max": self.kappa_max,
            "spread": self.spread,
            "slope": self.slope,
            "intercept": self.intercept,
            "rel_tol": self.rel_tol,
            "proportional": self.proportional,
            "status": self.status,
            "message": self.message,
            "points": [
                {
                    "lam": q.lam,
                    "mu_s": q.mu_s,
                    "mu_d": q.mu_d,
                    "ratio": q.ratio,
                    "status": q.status,
                }
                for q in self.points
            ],
        }


def spacing_sweep(
    e: float,
    f: float,
    lams: Sequence[float],
    *,
    j: float = J_SEED,
    tol_mu: float = 1e-6,
    n_scan: int = 48,
    rel_tol: float = 0.1,
    progress: Callable[[int, int], None] | None = None,
) -> SpacingSweep:
    """mu_s and mu_d over the spacings ``lams`` (each in [1, 2)) and their ratio."""
    lams = [float(x) for x in lams]
    if not lams:
        msg = "lams is empty: give at least one spacing in [1, 2)"
        raise ValueError(msg)
    for lam in lams:
        check_spacing(lam)
    pts: list[SpacingPoint] = []
    for k, lam in enumerate(lams):
        # mu_d grows with lam: the last mu_d at a smaller spacing bounds the next one below
        below = [q.mu_d for q in pts if q.status == "converged" and q.lam < lam]
        hint = max(below) if below else None
        q = mu_d_at(GrainParams(e=e, f=f, j=j, lam=lam), n_scan=n_scan, tol_mu=tol_mu, hint=hint)
        pts.append(q)
        if progress is not None:
            progress(k + 1, len(lams))
    ok = [q for q in pts if q.status == "converged"]
    nan = math.nan
    if not ok:
        return SpacingSweep(
            e,
            f,
            j,
            tuple(pts),
            nan,
            nan,
            nan,
            nan,
            nan,
            nan,
            nan,
            rel_tol,
            False,
            "failed",
            "no spacing with a liquid branch",
        )
    r = np.array([q.ratio for q in ok])
    ms = np.array([q.mu_s for q in ok])
    md = np.array([q.mu_d for q in ok])
    kappa = float(np.mean(r))
    std = float(np.std(r, ddof=1)) if r.size > 1 else 0.0
    spread = float((r.max() - r.min()) / kappa)
    if ok and len(ok) >= 2:
        slope, intercept = (float(c) for c in np.polyfit(ms, md, 1))
    else:
        slope, intercept = nan, nan
    prop = bool(len(ok) >= 2 and spread <= rel_tol)
    missing = len(pts) - len(ok)
    msg = (
        f"mu_d / mu_s = {kappa:.4g} +- {std:.2g} (min {r.min():.4g}, max {r.max():.4g}, "
        f"spread {spread:.1%}) over {len(ok)} spacings: "
        + ("proportional" if prop else "not proportional")
        + f" at {rel_tol:.0%}"
    )
    if missing:
        msg += f"; {missing} spacing(s) without a liquid branch found"
    return SpacingSweep(
        float(e),
        float(f),
        float(j),
        tuple(pts),
        kappa,
        std,
        float(r.min()),
        float(r.max()),
        spread,
        slope,
        intercept,
        float(rel_tol),
        prop,
        "converged",
        msg,
    )


def kappa_from_grain(
    e: float, f: float, *, j: float = J_SEED, lam: float = 1.0, tol_mu: float = 1e-6
) -> float:
    """The ratio kappa = mu_d / mu_s of the single grain at spacing ``lam`` (default 1).

    This is the value a continuum thickness law takes to set mu_d(h) = kappa mu_s(h).
    How constant it is over spacings is measured by :func:`spacing_sweep`.

    Raises
    ------
    RuntimeError
        If no liquid branch is found at these parameters.
    """
    q = mu_d_at(GrainParams(e=e, f=f, j=j, lam=lam), tol_mu=tol_mu)
    if q.status != "converged":
        msg = f"kappa_from_grain: {q.message} (e={e}, f={f}, lam={lam})"
        raise RuntimeError(msg)
    return q.ratio
