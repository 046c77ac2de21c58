r"""Transitions of the single grain: mu_s, mu_d, mu_p1, mu_inf, I_d, dmu, I_inf.

Definitions (Andreotti 2007, EPL 79, 34001, figs. 2-3):

* mu_s = tan(theta_h): a grain at rest in a hollow leaves it above mu_s;
* mu_d: lower end of the liquid branch 3, the infimum of mu at which the period-one
  rolling orbit exists (its period diverges logarithmically there, eq. (3));
* mu_p1: upper end of the *stable* period-one orbit, found by continuation; how it
  ends is classified from its leading Floquet multiplier (``p1_end``): "fold" (a saddle
  node, multiplier -> +1), "period-doubling" (-> -1), "torus" (a complex pair on the unit
  circle) or "non-smooth" (the orbit stops being an orbit with |multiplier| < 0.99 at
  1e-11 from its end, a grazing or border-collision end);
* mu_inf: upper end of the liquid state, the supremum of mu at which the motion
  reached from the liquid state stays bounded (periodic or not) over ``n_grains_inf``
  grains. It equals mu_p1 where the orbit ends in a fold, and lies above it where a
  period-doubling cascade leaves a bounded chaotic band;
* I_inf: mean velocity at mu_inf: that of the orbit at the fold itself when bounded
  motion ends with the period-one orbit, else the batch mean of the last bounded run;
* I_d and dmu: parameters of eq. (3), v = I_d / ln(dmu / (mu - mu_d)), fitted to the
  stable period-one branch over mu_d < mu <= mu_d + fit_fraction (mu_p1 - mu_d)
  (default: the lower half), with mu_d fixed;
* triple point e*: the restitution above which the stable liquid state has no domain
  of existence (:func:`core_grain.sweeps.triple_point`).

The liquid state is looked for from several starts (:mod:`core_grain.liquid_search`):
"no-liquid" means that every start failed. mu_d is bisected on the existence of the
orbit, mu_p1 on its stability, mu_inf on bounded motion, each to its stated tolerance.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass

import numpy as np
from scipy.optimize import curve_fit

from core_grain.liquid_search import STARTS, find_liquid
from core_grain.orbits import PeriodicOrbit, find_orbit, liquid_state, start_from_state
from core_grain.params import GrainParams

N_GRAINS_INF = 2000
"""Grains per forward run when bisecting mu_inf (see docs/core_grain.md: run length)."""

_N_BRACKET = 200  # grains per run while bracketing mu_inf
_I_D_MAX, _DMU_MAX = 100.0, 1e3  # upper bounds of the eq. (3) fit
MU_MAX = 10.0  # the largest mu of GrainParams (core_grain.params)
_DMULT = 0.1  # largest change of the leading multiplier over one step on a smooth piece
_GRAZE = 1e-4  # steps at most this long cross a jump of the multiplier (a grazing point)
_JUMP = 0.05  # largest distance of a continued orbit from its prediction (rad, d sqrt(Pd/m))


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
    mu_p1: float = math.nan  # upper end of the stable period-one orbit
    I_p1: float = math.nan  # its mean velocity there
    p1_end: str = ""  # "fold" | "period-doubling" | "torus" | "non-smooth"
    p1_multiplier: float = math.nan  # leading multiplier at mu_p1 (modulus if complex)
    start: str = ""  # which start found the liquid orbit ("seed", "push", "summit", "none")
    starts_tried: tuple[str, ...] = ()
    n_grains_inf: int = N_GRAINS_INF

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


def liquid_branch(
    p: GrainParams, mus: np.ndarray, start: PeriodicOrbit | None = None
) -> list[PeriodicOrbit]:
    """Branch 3 over ``mus`` by natural continuation (last orbit found as the guess).

    The first guess is ``start`` (a stable orbit, e.g. from
    :func:`core_grain.liquid_search.find_liquid`) if given. Where continuation fails, a
    forward run from a push looks for the liquid state; once such a run ends trapped
    (solid) with mu decreasing, lower mu are not run forward again (continuation is
    still tried). Points where no stable period-one orbit exists come back with status
    "failed" and the reason.
    """
    out: list[PeriodicOrbit] = []
    mus = np.asarray(mus, dtype=float)
    descending = len(mus) < 2 or mus[0] >= mus[-1]
    guess, solid_seen = (None if start is None else start.z), False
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


def bisect_mu_d(
    p: GrainParams, mu_hi: float, guess: np.ndarray, tol_mu: float = 1e-6
) -> tuple[float, np.ndarray]:
    """Lower end of branch 3, bisected from ``mu_hi`` where the orbit exists.

    Returns (mu_d to ``tol_mu`` from above, the orbit's state there). The orbit is
    followed by Newton at any stability: mu_d is the end of its existence.
    """
    lo, hi, z_hi = 0.0, mu_hi, np.asarray(guess, dtype=float)
    while hi - lo > tol_mu:
        mid = 0.5 * (lo + hi)
        orb = find_orbit(p.with_mu(mid), z_hi, branch=3, stability=False)
        if orb.status == "converged" and orb.v > 0:
            hi, z_hi = mid, orb.z
        else:
            lo = mid
    return hi, z_hi


def find_mu_d(p: GrainParams, mu_hi: float, guess: np.ndarray, tol_mu: float = 1e-6) -> float:
    """Bisect the lower end of branch 3 from a point ``mu_hi`` where it exists."""
    return bisect_mu_d(p, mu_hi, guess, tol_mu)[0]


def stable_end(
    p: GrainParams,
    orbit: PeriodicOrbit,
    tol_mu: float = 1e-6,
    max_step: float = 0.01,
    path: list[PeriodicOrbit] | None = None,
) -> tuple[PeriodicOrbit, str]:
    """Upper end mu_p1 of the stable period-one orbit, by continuation from ``orbit``.

    The step in mu doubles (up to ``max_step``) while the continued orbit is stable and
    stays on the branch, and halves when it does not, down to ``tol_mu`` (down to 1e-11
    while the leading multiplier is still inside |m| < 0.99, so that a fold or a flip in
    a narrow window is not taken for a non-smooth end). A step stays on the branch when
    the new orbit is within ``_JUMP`` of the secant prediction (several period-one orbits
    coexist at high e; Newton must not hop from one to another), and is smooth when the
    leading multiplier changes by at most ``_DMULT``; a jump of the multiplier (a grazing
    point, where a contact phase appears or disappears) is crossed only by a step below
    max(2 tol_mu, 1e-4). mu_p1 is thus the end of the first stable interval above the
    start, a loss of stability within 1e-4 past a grazing point included. Every accepted orbit is
    appended to ``path`` if given. Returns (last stable orbit, how it ends: see the
    module docstring).
    """
    last, prev, step = orbit, None, min(1e-3, max_step)
    while step >= tol_mu or (step >= 1e-11 and end_kind(last.leading) == "non-smooth"):
        guess = last.z
        if prev is not None and step >= tol_mu:  # secant predictor along the branch
            # (not in the refinement below tol_mu: near a fold it overshoots the branch)
            guess = last.z + (last.z - prev.z) * step / (last.mu - prev.mu)
        o = find_orbit(p.with_mu(last.mu + step), guess, branch=3)
        # a jump of the multiplier is a non-smooth (grazing) point of the branch: it is
        # crossed only by a short step, so that a loss of stability just past it is not
        # stepped over
        smooth = abs(o.leading - last.leading) <= _DMULT or step < max(2.0 * tol_mu, _GRAZE)
        if (
            o.status == "converged"
            and o.stable
            and o.v > 0.0
            and float(np.max(np.abs(o.z - guess))) < _JUMP
            and smooth
        ):
            prev, last, step = last, o, min(2.0 * step, max_step)
            if path is not None:
                path.append(o)
        else:
            step *= 0.5
    return last, end_kind(last.leading)


def end_kind(leading: complex) -> str:
    """How a stable orbit whose leading Floquet multiplier is ``leading`` ends."""
    if not (math.isfinite(leading.real) and math.isfinite(leading.imag)):
        return "non-smooth"
    if abs(leading) < 0.99:
        return "non-smooth"
    if abs(leading.imag) > 1e-3 * abs(leading):
        return "torus"
    return "fold" if leading.real > 0.0 else "period-doubling"


def find_mu_inf(
    p: GrainParams,
    mu_lo: float,
    start_state: np.ndarray,
    tol_mu: float = 1e-4,
    n_grains: int = N_GRAINS_INF,
    first_step: float = 1e-3,
) -> tuple[float, float, float]:
    """Bisect the upper end of bounded motion from ``mu_lo`` where the liquid state exists.

    Returns (mu_inf, mean velocity there, its standard error). A trial mu is liquid if a
    forward run of ``n_grains`` grains, started from the liquid state at the last liquid
    mu, neither escapes (gas) nor traps (solid). The first trial is ``mu_lo +
    first_step``; the step grows by 1.5 until the state is lost, then bisection to
    ``tol_mu``. The result converges from above as the run length grows (a transient
    near a fold or a crisis lasts longer the closer mu is to it).
    """
    lo, v_lo, e_lo = mu_lo, math.nan, math.nan
    state, step = start_state, first_step

    def bounded(mu: float, n: int, state: np.ndarray):
        st = liquid_state(p.with_mu(mu), n_grains=n, start=start_from_state(p, state))
        return st.kind not in ("gas", "unresolved", "solid"), st

    # bracket with short runs: a mu whose motion is lost within them is lost for n_grains
    short, probe = min(n_grains, _N_BRACKET), state
    while True:
        trial = min(lo + step, 10.0)
        ok, st = bounded(trial, short, probe)
        if not ok or trial >= 10.0:
            hi = trial
            break
        lo, probe = trial, st.states[-1]
        step *= 1.5
    # bisect with the full run length from the last mu known bounded over n_grains
    lo = mu_lo
    while hi - lo > tol_mu:
        mid = 0.5 * (lo + hi)
        ok, st = bounded(mid, n_grains, state)
        if ok:
            lo, v_lo, e_lo, state = mid, st.v, st.v_err, st.states[-1]
        else:
            hi = mid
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
    lo_dmu = 1.0001 * float(np.max(x))
    # the linear start is only a start: clip it into the bounds of the fit
    i_d0 = min(max(1.0 / a, 1e-5), 0.99 * _I_D_MAX) if a > 0.0 else 1.0
    dmu0 = min(max(math.exp(min(b * i_d0, 6.0)), 1.01 * float(np.max(x))), 0.99 * _DMU_MAX)

    def model(m, i_d, dmu):
        return i_d / np.log(dmu / (m - mu_d))

    bounds = ([1e-6, lo_dmu], [_I_D_MAX, _DMU_MAX])
    popt, pcov = curve_fit(model, mus, vs, p0=[i_d0, dmu0], bounds=bounds)
    res = model(mus, *popt) - vs
    err = np.sqrt(np.diag(pcov))
    return (
        float(popt[0]),
        float(popt[1]),
        float(err[0]),
        float(err[1]),
        float(np.sqrt(np.mean(res**2))),
    )


def _no_liquid(base: dict, tol_mu: float, found) -> Transitions:
    nan = math.nan
    return Transitions(
        **base,
        mu_d=nan,
        mu_inf=nan,
        I_d=nan,
        dmu=nan,
        I_inf=nan,
        I_inf_err=nan,
        I_d_err=nan,
        dmu_err=nan,
        fit_range=(nan, nan),
        fit_points=0,
        fit_rms=nan,
        tol_mu=tol_mu,
        status="no-liquid",
        message="no stable liquid orbit from any start: " + "; ".join(found.tried),
        start="none",
        starts_tried=found.tried,
    )


LAM_MAX = 2.0 * math.sin(math.atan(MU_MAX))
"""The widest spacing whose mu_s = tan(asin(lam / 2)) is inside mu's range [0, MU_MAX]."""


def check_spacing(lam: float) -> float:
    """``lam`` if the transitions can be searched at it, else ValueError naming lam.

    The search bisects in mu up to mu_s = tan(asin(lam / 2)), which must be a valid
    mu: lam <= 2 sin(atan(MU_MAX)) = 1.99007.
    """
    if math.isfinite(lam) and 1.0 <= lam <= LAM_MAX:
        return lam
    mu_s = math.tan(math.asin(lam / 2.0)) if 1.0 <= lam < 2.0 else math.nan
    why = f" (mu_s = tan(asin(lam/2)) = {mu_s:.4g} exceeds mu's range [0, {MU_MAX:g}])"
    msg = f"lam={lam} is out of range for the transitions: lam must lie in [1, {LAM_MAX:.5f}]" + (
        why if math.isfinite(mu_s) else ""
    )
    raise ValueError(msg)


def transitions(
    p: GrainParams,
    tol_mu: float = 1e-6,
    fit_fraction: float = 0.5,
    n_fit: int = 12,
    *,
    starts: Sequence[str] = STARTS,
    seeds: Iterable[tuple[float, np.ndarray]] = (),
    n_grains_inf: int = N_GRAINS_INF,
) -> Transitions:
    """All transition points for the parameters of ``p`` (its mu is ignored).

    The liquid orbit is looked for from ``starts`` (an ordering of "seed", "push",
    "summit"; ``seeds`` are (mu, state) pairs of stable orbits at neighbouring
    parameters, see :func:`core_grain.liquid_search.find_liquid`). The status is
    "no-liquid" only when every start failed. From the orbit found, mu_d is bisected on
    the orbit's existence (to ``tol_mu``), mu_p1 on its stability (to ``tol_mu``),
    mu_inf on bounded motion over ``n_grains_inf`` grains (to max(tol_mu, 1e-4)).
    Which start found the orbit is in ``start``, every start tried in ``starts_tried``.

    Raises
    ------
    ValueError
        For fit_fraction outside (0, 1], tol_mu outside [1e-10, 0.1], n_fit below 3,
        n_grains_inf outside [20, 1e6] or unknown starts.
    """
    if not 0.0 < fit_fraction <= 1.0:
        msg = f"fit_fraction={fit_fraction} is out of range: fit_fraction must lie in (0, 1]"
        raise ValueError(msg)
    if not (math.isfinite(tol_mu) and 1e-10 <= tol_mu <= 0.1):
        msg = f"tol_mu={tol_mu} is out of range: tol_mu must lie in [1e-10, 0.1]"
        raise ValueError(msg)
    if not (isinstance(n_fit, int | np.integer) and 3 <= n_fit <= 1000):
        msg = f"n_fit={n_fit!r} is out of range: n_fit must be an integer in [3, 1000]"
        raise ValueError(msg)
    if not (isinstance(n_grains_inf, int | np.integer) and 20 <= n_grains_inf <= 1_000_000):
        msg = f"n_grains_inf={n_grains_inf!r} is out of range: must be an integer in [20, 1e6]"
        raise ValueError(msg)
    check_spacing(p.lam)
    base = dict(e=p.e, f=p.f, j=p.j, lam=p.lam, mu_s=p.mu_s)
    found = find_liquid(p, starts, seeds)
    if found.orbit is None:
        return _no_liquid(base, tol_mu, found)
    orb = found.orbit
    mu_d, z_d = bisect_mu_d(p, orb.mu, orb.z, tol_mu)
    # the stable window starts at mu_d (the orbit is stable next to it): continue the
    # stability from there, whatever start found the orbit, so all starts meet one end
    low = find_orbit(p.with_mu(mu_d), z_d, branch=3)
    top, p1_end = stable_end(p, low if low.status == "converged" and low.stable else orb, tol_mu)
    tol_inf = max(tol_mu, 1e-4)
    mu_inf, i_inf, i_inf_err = find_mu_inf(p, top.mu, top.z, tol_inf, n_grains_inf)
    if mu_inf - top.mu <= 2.0 * tol_inf:  # bounded motion ends with the orbit (a fold)
        mu_inf, i_inf, i_inf_err = top.mu, top.v, 0.0
    extra = dict(
        mu_p1=top.mu,
        I_p1=top.v,
        p1_end=p1_end,
        p1_multiplier=float(top.leading.real if p1_end != "torus" else abs(top.leading)),
        start=found.start,
        starts_tried=found.tried,
        n_grains_inf=int(n_grains_inf),
    )
    hi = mu_d + fit_fraction * (top.mu - mu_d)
    mus = mu_d + (hi - mu_d) * np.linspace(0.02, 1.0, n_fit) ** 2
    branch = liquid_branch(p, mus[::-1], start=top)[::-1]
    ok = [o for o in branch if o.status == "converged"]
    nan = math.nan
    fit_range, status = (mu_d, hi), "converged"
    if len(ok) < 3:
        i_d = dmu = ei = ed = rms = nan
        fit_note, status = "too few liquid orbits to fit eq. (3)", "failed"
    else:
        mus_ok, vs_ok = np.array([o.mu for o in ok]), np.array([o.v for o in ok])
        i_d, dmu, ei, ed, rms = fit_eq3(mus_ok, vs_ok, mu_d)
        fit_range, fit_note = (float(ok[0].mu), float(ok[-1].mu)), "I_d, dmu by a fit of eq. (3)"
        if dmu >= 0.999 * _DMU_MAX or not 1e-5 < i_d < 0.999 * _I_D_MAX:
            # a window far narrower than dmu: eq. (3) is not determined by it (e ~ e*)
            i_d = dmu = ei = ed = nan
            fit_note = (
                f"eq. (3) not fitted: the fit hits its bounds over a window of {hi - mu_d:.2g}"
            )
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
        fit_range=fit_range,
        fit_points=len(ok),
        fit_rms=rms,
        tol_mu=tol_mu,
        status=status,
        message=(
            f"liquid orbit from the {found.start} start; mu_d, mu_p1 ({p1_end}), mu_inf "
            f"by bisection; {fit_note}"
        ),
        **extra,
    )
