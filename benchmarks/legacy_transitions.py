r"""BASELINE ONLY: the transitions search as it was before issue 12 (revision 0221a95).

Kept, unchanged but for one import, as the baseline of benchmarks/bench_liquid_search.py
(one push from the hollow on a 20-point grid of mu, 200-grain runs for mu_inf). It misses
liquid windows and is not part of the package; use core_grain.transition_points.

Transitions of the single grain: mu_s, mu_d, mu_inf, I_d, dmu, I_inf, triple point.

Definitions (Andreotti 2007, EPL 79, 34001, figs. 2-3):

* mu_s = tan(theta_h): a grain at rest in a hollow leaves it above mu_s;
* mu_d: lower end of the liquid branch 3, the infimum of mu at which the period-one
  rolling orbit exists (its period diverges logarithmically there, eq. (3));
* mu_inf: upper end of the liquid branch, the supremum of mu at which a bounded
  steady state is reached from the liquid state (periodic or not);
* I_inf: mean velocity of that state at mu_inf;
* I_d and dmu: parameters of eq. (3), v = I_d / ln(dmu / (mu - mu_d)), fitted to the
  computed liquid branch over mu_d < mu <= mu_d + fit_fraction (mu_inf - mu_d)
  (default: the lower half), with mu_d fixed;
* triple point e*: the restitution above which mu_inf <= mu_d (no liquid state).

Both ends are located by bisection on the existence of the state, to ``tol_mu``.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
from scipy.optimize import curve_fit

from core_grain.orbits import PeriodicOrbit, find_orbit, liquid_state
from core_grain.params import GrainParams

_N_INF = 200  # grains per forward run when bisecting mu_inf


@dataclass(frozen=True)
class Transitions:
    """Transition points of the single-grain model for one (e, f, j, lam)."""

    e: float
    f: float
    j: float
    lam: float
    mu_s: float
    mu_d: float
    mu_inf: float
    I_d: float
    dmu: float
    I_inf: float
    I_inf_err: float  # standard error when the state at mu_inf is not periodic
    I_d_err: float
    dmu_err: float
    fit_range: tuple[float, float]
    fit_points: int
    fit_rms: float
    tol_mu: float
    status: str  # "converged" | "no-liquid" | "failed"
    message: str

    def as_dict(self) -> dict:
        return asdict(self)


def _failed(mu: float, why: str) -> PeriodicOrbit:
    return PeriodicOrbit(
        3,
        mu,
        math.nan,
        math.nan,
        False,
        math.nan,
        np.zeros(4),
        math.inf,
        math.inf,
        "failed",
        why,
        0.0,
    )


def liquid_branch(p: GrainParams, mus: np.ndarray) -> list[PeriodicOrbit]:
    """Branch 3 over ``mus`` by natural continuation (last orbit found as the guess).

    Where continuation fails, a forward run from a push looks for the liquid state;
    once such a run ends trapped (solid) with mu decreasing, lower mu are not run
    forward again (continuation is still tried). Points where no stable period-one
    orbit exists come back with status "failed" and the reason.
    """
    out: list[PeriodicOrbit] = []
    mus = np.asarray(mus, dtype=float)
    descending = len(mus) < 2 or mus[0] >= mus[-1]
    guess, solid_seen = None, False
    for mu in mus:
        q = p.with_mu(float(mu))
        orb = find_orbit(q, guess, branch=3) if guess is not None else None
        if orb is None or orb.status != "converged" or not orb.stable:
            orb = None
            if not solid_seen:
                st = liquid_state(q, n_grains=60)
                if st.orbit is not None and st.orbit.stable:
                    orb = st.orbit
                elif st.kind == "solid" and descending:
                    solid_seen = True
        if orb is None:
            out.append(_failed(float(mu), "no stable period-one liquid orbit"))
            continue
        out.append(orb)
        guess = orb.z
    return out


def find_mu_d(p: GrainParams, mu_hi: float, guess: np.ndarray, tol_mu: float = 1e-6) -> float:
    """Bisect the lower end of branch 3 from a point ``mu_hi`` where it exists."""
    lo, hi, z_hi = 0.0, mu_hi, guess
    while hi - lo > tol_mu:
        mid = 0.5 * (lo + hi)
        orb = find_orbit(p.with_mu(mid), z_hi, branch=3, stability=False)
        if orb.status == "converged" and orb.v > 0:
            hi, z_hi = mid, orb.z
        else:
            lo = mid
    return hi


def find_mu_inf(
    p: GrainParams, mu_lo: float, start_state: np.ndarray, tol_mu: float = 1e-4
) -> tuple[float, float, float]:
    """Bisect the upper end of the liquid state from ``mu_lo`` where it exists.

    Returns (mu_inf, I_inf, standard error of I_inf). A mu is liquid if a forward run
    started from the liquid state at the last liquid mu stays bounded. Near mu_inf the
    state is often irregular: each run covers _N_INF grains, and I_inf is the mean
    velocity of the last liquid run with its batch-mean standard error.
    """
    from core_grain.orbits import start_from_state as _start_from_state

    lo, hi = mu_lo, 10.0
    v_lo, e_lo = math.nan, math.nan
    state = start_state
    # bracket: grow the step until the liquid state is lost
    step = 0.05
    while True:
        trial = min(lo + step, 10.0)
        st = liquid_state(p.with_mu(trial), n_grains=_N_INF, start=_start_from_state(p, state))
        if st.kind in ("gas", "unresolved", "solid") or trial >= 10.0:
            hi = trial
            break
        lo, v_lo, e_lo = trial, st.v, st.v_err
        state = st.states[-1]
        step *= 1.5
    while hi - lo > tol_mu:
        mid = 0.5 * (lo + hi)
        st = liquid_state(p.with_mu(mid), n_grains=_N_INF, start=_start_from_state(p, state))
        if st.kind in ("gas", "unresolved", "solid"):
            hi = mid
        else:
            lo, v_lo, e_lo, state = mid, st.v, st.v_err, st.states[-1]
    return lo, v_lo, e_lo


def eq3_velocity(mu, mu_d: float, dmu: float, i_d: float):
    """The seed's eq. (3): v = I_d / ln(dmu / (mu - mu_d))."""
    return i_d / np.log(dmu / (np.asarray(mu) - mu_d))


def fit_eq3(
    mus: np.ndarray, vs: np.ndarray, mu_d: float
) -> tuple[float, float, float, float, float]:
    """Fit (I_d, dmu) of eq. (3) with mu_d fixed; returns (I_d, dmu, err_I_d, err_dmu, rms)."""
    mus, vs = np.asarray(mus), np.asarray(vs)
    x = mus - mu_d
    # linear start: 1/v = (ln dmu - ln x) / I_d
    a, b = np.polyfit(-np.log(x), 1.0 / vs, 1)
    i_d0 = 1.0 / a
    dmu0 = math.exp(b * i_d0)
    dmu0 = max(dmu0, 1.01 * float(np.max(x)))

    def model(m, i_d, dmu):
        return i_d / np.log(dmu / (m - mu_d))

    popt, pcov = curve_fit(
        model, mus, vs, p0=[i_d0, dmu0], bounds=([1e-6, 1.0001 * float(np.max(x))], [100.0, 1e3])
    )
    res = model(mus, *popt) - vs
    err = np.sqrt(np.diag(pcov))
    return (
        float(popt[0]),
        float(popt[1]),
        float(err[0]),
        float(err[1]),
        float(np.sqrt(np.mean(res**2))),
    )


def transitions(
    p: GrainParams, tol_mu: float = 1e-6, fit_fraction: float = 0.5, n_fit: int = 12
) -> Transitions:
    """All transition points for the parameters of ``p`` (its mu is ignored)."""
    if not 0.0 < fit_fraction <= 1.0:
        msg = f"fit_fraction={fit_fraction} is out of range: fit_fraction must lie in (0, 1]"
        raise ValueError(msg)
    base = dict(e=p.e, f=p.f, j=p.j, lam=p.lam, mu_s=p.mu_s)
    # find one liquid point by scanning up from below mu_s
    found = None
    for mu in np.linspace(0.05, 1.0, 20) * p.mu_s * 1.2:
        q = p.with_mu(float(mu))
        st = liquid_state(q, n_grains=60)
        if st.orbit is not None and st.orbit.stable:
            found = st
            break
    if found is None:
        return Transitions(
            **base,
            mu_d=math.nan,
            mu_inf=math.nan,
            I_d=math.nan,
            dmu=math.nan,
            I_inf=math.nan,
            I_inf_err=math.nan,
            I_d_err=math.nan,
            dmu_err=math.nan,
            fit_range=(math.nan, math.nan),
            fit_points=0,
            fit_rms=math.nan,
            tol_mu=tol_mu,
            status="no-liquid",
            message="no stable liquid orbit found for mu in (0, 1.2 mu_s]",
        )
    mu_d = find_mu_d(p, found.mu, found.orbit.z, tol_mu)
    mu_inf, i_inf, i_inf_err = find_mu_inf(p, found.mu, found.states[-1], max(tol_mu, 1e-4))
    hi = mu_d + fit_fraction * (mu_inf - mu_d)
    mus = mu_d + (hi - mu_d) * np.linspace(0.02, 1.0, n_fit) ** 2
    branch = liquid_branch(p, mus[::-1])[::-1]
    ok = [o for o in branch if o.status == "converged"]
    if len(ok) < 3:
        return Transitions(
            **base,
            mu_d=mu_d,
            mu_inf=mu_inf,
            I_d=math.nan,
            dmu=math.nan,
            I_inf=i_inf,
            I_inf_err=i_inf_err,
            I_d_err=math.nan,
            dmu_err=math.nan,
            fit_range=(mu_d, hi),
            fit_points=len(ok),
            fit_rms=math.nan,
            tol_mu=tol_mu,
            status="failed",
            message="too few liquid orbits to fit eq. (3)",
        )
    i_d, dmu, ei, ed, rms = fit_eq3(np.array([o.mu for o in ok]), np.array([o.v for o in ok]), mu_d)
    return Transitions(
        **base,
        mu_d=mu_d,
        mu_inf=mu_inf,
        I_d=i_d,
        dmu=dmu,
        I_inf=i_inf,
        I_inf_err=i_inf_err,
        I_d_err=ei,
        dmu_err=ed,
        fit_range=(float(ok[0].mu), float(ok[-1].mu)),
        fit_points=len(ok),
        fit_rms=rms,
        tol_mu=tol_mu,
        status="converged",
        message="mu_d, mu_inf by bisection; I_d, dmu by a fit of eq. (3)",
    )
