r"""Closed-form contact phases that conserve energy.

Rolling without sliding (effective mass m = 1 + 4j) and frictionless sliding (f = 0,
m = 1) on r = 1 conserve

.. math:: E = \tfrac{m}{2}\dot\theta^2 + R\cos\psi, \qquad \psi = \theta + \varphi,
          \quad R = \sqrt{1+\mu^2}, \quad \tan\varphi = \mu ,

so the phase is a motion in the potential :math:`R\cos\psi` (Andreotti 2007, eq. (2)
with r = 1). Its events are located on :math:`\psi`, in closed form or by Brent's
method, and its duration is an incomplete elliptic integral of the first kind
(``scipy.special.ellipkinc``):

* above the top, :math:`E > R`:
  :math:`t = \sqrt{m/2}\,\frac{2}{\sqrt{E-R}}\,F(\psi/2 \mid -2R/(E-R))`;
* below it, :math:`E \le R`, the time from the turning point
  :math:`\cos\psi_t = E/R` is :math:`\tau = \sqrt{m/R}\,[K(1-a) - F(\beta \mid 1-a)]`,
  with :math:`a = (R-E)/(2R)` and :math:`\sin\beta = \cos(\psi/2)/\sqrt{1-a}`.

Events: take-off, :math:`N = R(1 + 2/m)(\cos\psi - c) = 0` with
:math:`c = 2E/(R(m+2))`; reaching a hollow, :math:`\theta = \pm\theta_h`; the turning
point (the phase goes on backwards); and, when rolling with f > 0, slip onset
:math:`fN = \tfrac{4j}{1+4j}\,R\,|\sin\psi|`, found by Brent's method. Nothing depends
on a step size; energy is conserved exactly. The integral of y = cos(theta) over the
phase (for orbit averages) is computed on demand by adaptive quadrature (``scipy.integrate.quad``)
in the variable of the elliptic integral, where the integrand is smooth.
Positions inside the phase invert the elliptic clock (vectorised bisection).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from types import ModuleType
from typing import Any

import numpy as np
from scipy.integrate import quad, solve_ivp
from scipy.optimize import brentq
from scipy.special import ellipkinc, ellipkm1

from core_grain.contact_phase import ROLL, PhaseEnd, rhs_roll, rhs_slide
from core_grain.kernel_cache import load_kernel
from core_grain.params import GrainParams

_N_SCAN = 24  # sub-intervals scanned for a sign change of the slip function
# |E - R| below which the phase starts (numerically) on the separatrix through the top,
# where the elliptic clock has no digits left; such phases go to the ODE solver
_SEPARATRIX = 1e-10

# The compiled slip-onset search (numba), unless unavailable or GRANFLOW_PURE_PYTHON=1:
# the module attribute ``_KERNEL``, loaded at its first use (rolling with f > 0 only; at
# f = 0 the module and its numba dispatchers are never imported). Tests set ``_KERNEL``
# to None for the Python path.
_KERNEL_MODULE = "core_grain.rolling_kernel"


def _kernel() -> ModuleType | None:
    """The compiled slip-onset search (:mod:`core_grain.rolling_kernel`), or None."""
    if "_KERNEL" not in globals():
        globals()["_KERNEL"] = load_kernel(_KERNEL_MODULE)
    return globals()["_KERNEL"]


def __getattr__(name: str) -> Any:
    """``_KERNEL`` on first access (PEP 562), loading the kernel then."""
    if name == "_KERNEL":
        return _kernel()
    msg = f"module {__name__!r} has no attribute {name!r}"
    raise AttributeError(msg)


class LazyDense:
    """Dense output of a contact phase, integrated (DOP853) only when first asked for."""

    def __init__(self, rhs, t0: float, t1: float, y0: list[float], rtol: float):
        self._args = (rhs, t0, t1, y0, rtol)
        self._sol = None

    def __call__(self, t):
        if self._sol is None:
            rhs, t0, t1, y0, rtol = self._args
            if t1 <= t0:
                return np.array(y0, dtype=float).reshape(-1, 1) * np.ones_like(np.atleast_1d(t))
            self._sol = solve_ivp(
                rhs,
                (t0, t1),
                y0,
                method="DOP853",
                rtol=rtol,
                atol=rtol,
                dense_output=True,
                max_step=0.25,
            ).sol
        return self._sol(t)


class ExactDense:
    """Dense output of a closed-form phase: theta(t) by inverting the elliptic clock.

    Called like an ``OdeSolution``: rows (theta, w, omega, integral of y dt since t0).
    ``theta(t)`` alone is cheaper: vectorised bisection (12 halvings), then Newton steps.
    """

    def __init__(self, legs, phi: float, omega: float | None, t0: float):
        self.legs, self.phi, self.omega, self.t0 = legs, phi, omega, t0

    def _psi(self, t: np.ndarray):
        t = np.atleast_1d(np.asarray(t, dtype=float))
        starts = np.array([lg[0] for lg in self.legs])
        which = np.clip(np.searchsorted(starts, t, side="right") - 1, 0, len(self.legs) - 1)
        psi = np.empty_like(t)
        sgn = np.empty_like(t)
        for k, (ta, tb, pa, pb, s, leg) in enumerate(self.legs):
            m = which == k
            if not np.any(m):
                continue
            target = np.clip(t[m] - ta, 0.0, tb - ta)
            ca = leg.clock(pa)
            lo = np.full(target.shape, pa)
            hi = np.full(target.shape, pb)
            for _ in range(12):  # bisection (the clock is monotone along a leg) ...
                mid = 0.5 * (lo + hi)
                ahead = np.abs(leg.clock_vec(mid) - ca) < target
                lo = np.where(ahead, mid, lo)
                hi = np.where(ahead, hi, mid)
            x = 0.5 * (lo + hi)
            a_, b_ = np.minimum(lo, hi), np.maximum(lo, hi)
            for _ in range(4):  # ... then Newton, dpsi/dt = |w| (kept inside the bracket)
                speed = np.sqrt(
                    np.maximum(0.0, 2.0 / leg.m * (leg.delta + 2.0 * leg.r * np.sin(0.5 * x) ** 2))
                )
                x = np.clip(x + s * (target - np.abs(leg.clock_vec(x) - ca)) * speed, a_, b_)
            psi[m] = x
            sgn[m] = s
        return t, psi, sgn, which

    def height_integral(self) -> float:
        """Integral of y = cos(theta) dt over the whole phase."""
        return sum(_y_integral(lg[5], lg[2], lg[3], self.phi) for lg in self.legs)

    def theta(self, t) -> np.ndarray:
        return self._psi(t)[1] - self.phi

    def __call__(self, t) -> np.ndarray:
        t, psi, sgn, which = self._psi(t)
        w = np.array(
            [
                s * math.sqrt(self.legs[k][5].speed2(ps))
                for ps, s, k in zip(psi, sgn, which, strict=True)
            ]
        )
        om = 2.0 * w if self.omega is None else np.full_like(w, self.omega)
        yint = np.empty_like(w)
        for i, (ps, k) in enumerate(zip(psi, which, strict=True)):
            done = sum(_y_integral(lg[5], lg[2], lg[3], self.phi) for lg in self.legs[:k])
            yint[i] = done + _y_integral(self.legs[k][5], self.legs[k][2], ps, self.phi)
        return np.vstack([psi - self.phi, w, om, yint])


class _Leg:
    """Motion at energy E = R + delta in R cos(psi), effective mass m.

    delta = E - R is passed in, computed without cancellation near the top as
    (m/2) w^2 - 2 R sin^2(psi/2).
    """

    def __init__(self, delta: float, r: float, m: float):
        self.delta, self.r, self.m = delta, r, m
        self.e = r + delta
        self.above = delta > 0.0
        if self.above:
            self.kappa = 2.0 * r / delta
            self.pref = math.sqrt(m / 2.0) * 2.0 / math.sqrt(delta)
        else:
            self.a = -delta / (2.0 * r)
            self.k1a = 1.0 - self.a
            self.big_k = float(ellipkm1(self.a))
            self.pref = math.sqrt(m / r)

    def clock(self, psi: float) -> float:
        """Monotone time-like function: t(psi2) - t(psi1) = |clock(psi2) - clock(psi1)|
        on one side of a turning point (above the top: everywhere)."""
        if self.above:
            return self.pref * float(ellipkinc(0.5 * psi, -self.kappa))
        return self.pref * (self.big_k - float(ellipkinc(self.beta(psi), self.k1a)))

    def beta(self, psi):
        """Amplitude beta, sin(beta) = cos(psi/2) / sqrt(1 - a), as atan2 of the two legs
        of that triangle: exact (pi/2) at the turning point, where asin loses digits."""
        u = 0.5 * np.asarray(psi, dtype=float)
        su = np.abs(np.sin(u))
        sa = math.sqrt(self.a)
        out = np.arctan2(np.cos(u), np.sqrt(np.maximum(0.0, (su - sa) * (su + sa))))
        return float(out) if out.ndim == 0 else out

    def clock_vec(self, psi: np.ndarray) -> np.ndarray:
        if self.above:
            return self.pref * ellipkinc(0.5 * psi, -self.kappa)
        return self.pref * (self.big_k - ellipkinc(self.beta(psi), self.k1a))

    def speed2(self, psi: float) -> float:
        return max(0.0, 2.0 / self.m * (self.delta + 2.0 * self.r * math.sin(0.5 * psi) ** 2))


def exact_phase(
    p: GrainParams,
    mode: str,
    t0: float,
    theta: float,
    w: float,
    omega: float,
    t_end: float,
    rtol: float,
):
    """Energy-conserving contact phase from (theta, w); same result type as the ODE path.

    The method (module docstring): the energy E of the phase (:func:`_phase_energy`);
    None on the separatrix, where the ODE path takes over; at rest on the top, an
    equilibrium until t_end (:func:`_rest_on_top`). Otherwise leg after leg, a turning
    point reversing the motion: a leg ends at the turning point or the hollow of its
    regime (:func:`_turn_or_hollow`) unless take-off (:func:`_takeoff`, closed form) or
    slip onset (:func:`_slip_onset`, Brent) comes first; it lasts the elliptic clock's
    time, cut at t_end (:func:`_psi_at`); the first leg end that is not a turning point
    ends the phase (:func:`_phase_end`).
    """
    m, r, phi, psi, delta = _phase_energy(p.mu, p.j, mode, theta, w)
    if abs(delta) < _SEPARATRIX:  # on the separatrix the clock loses its digits: use DOP853
        return None
    s = _direction(w, psi)
    if s == 0.0:  # at rest on the top: an (unstable) equilibrium until t_end
        return _rest_on_top(p, mode, t0, theta, w, omega, t_end, rtol)
    leg = _Leg(delta, r, m)
    c_to = 2.0 * (r + delta) / (r * (m + 2.0))  # take-off where cos(psi) = c_to
    k_slip = 4.0 * p.j / (1.0 + 4.0 * p.j)
    slip = _slip_margin(leg, p.f, k_slip) if mode == ROLL and p.f > 0.0 else None
    t, legs = t0, []
    for _ in range(3):
        psi_end, reason = _turn_or_hollow(leg, psi, s, phi, p.theta_h)
        psi_end, reason = _takeoff(c_to, psi, s, psi_end, reason)
        if slip is not None:
            psi_end, reason = _slip_onset(slip, psi, s, psi_end, reason)
        t1 = t + abs(leg.clock(psi_end) - leg.clock(psi))
        if t1 > t_end:  # t_end comes first: stop inside the leg
            psi_end, reason, t1 = _psi_at(leg, psi, psi_end, t_end - t), "t_end", t_end
        legs.append((t, t1, psi, psi_end, s, leg))
        if reason != "turn":
            return _phase_end(mode, omega, t0, legs, phi, p.theta_h, reason)
        t, psi, s = t1, psi_end, -s  # turning point: the phase goes on backwards
    msg = "closed-form contact phase did not end within three legs"
    raise RuntimeError(msg)


def _phase_energy(
    mu: float, j: float, mode: str, theta: float, w: float
) -> tuple[float, float, float, float, float]:
    r"""The conserved energy of a phase, :math:`E = \tfrac m2\dot\theta^2 + R\cos\psi`.

    Returns (m, R, phi, psi, delta): the effective mass m (1 + 4j rolling, 1 sliding),
    :math:`R = \sqrt{1+\mu^2}`, :math:`\tan\varphi = \mu`, :math:`\psi = \theta + \varphi`
    and delta = E - R, computed without cancellation near the top (delta = 0) as
    :math:`\tfrac m2\dot\theta^2 - 2R\sin^2(\psi/2)`. Rescaled units (m P d).
    """
    m = 1.0 + 4.0 * j if mode == ROLL else 1.0
    r, phi = math.hypot(1.0, mu), math.atan(mu)
    psi = theta + phi
    delta = 0.5 * m * w * w - 2.0 * r * math.sin(0.5 * psi) ** 2
    return m, r, phi, psi, delta


def _direction(w: float, psi: float) -> float:
    """Sign of d(psi)/dt at the start: that of w, or from rest the way the potential
    R cos(psi) pushes (away from the top, sign of sin psi); 0 at rest on the top."""
    if w != 0.0:
        return math.copysign(1.0, w)
    sn = math.sin(psi)
    return math.copysign(1.0, sn) if sn != 0.0 else 0.0


def _rest_on_top(
    p: GrainParams,
    mode: str,
    t0: float,
    theta: float,
    w: float,
    omega: float,
    t_end: float,
    rtol: float,
) -> PhaseEnd:
    """At rest on the top (psi = 0, w = 0): an unstable equilibrium until t_end.

    The height integral is cos(theta) (t_end - t0); the dense output is the ODE's,
    integrated only if asked for.
    """
    rhs = rhs_roll(p.mu, p.j) if mode == ROLL else rhs_slide(p.mu, 0.0, p.j, 0.0)
    y0 = [theta, w, 2.0 * w if mode == ROLL else omega, 0.0]
    dense = LazyDense(rhs, t0, t_end, y0, rtol)
    return PhaseEnd(t_end, theta, 0.0, y0[2], math.cos(theta) * (t_end - t0), "t_end", dense, t0)


def _turn_or_hollow(leg: _Leg, psi: float, s: float, phi: float, th_h: float) -> tuple[float, str]:
    r"""Where a leg from psi, moving as sign s, ends in its regime (closed form).

    Below the top (:math:`E \le R`) a leg going uphill (s psi < 0) turns back at
    :math:`\cos\psi_t = E/R`, i.e. :math:`\psi_t = -2s\arcsin\sqrt a`, a = (R - E)/(2R);
    otherwise (above the top, or downhill) it runs to the hollow theta = s theta_h.
    """
    if s * psi < 0.0 and not leg.above:
        return -s * 2.0 * math.asin(math.sqrt(leg.a)), "turn"
    return s * th_h + phi, "hollow_fwd" if s > 0 else "hollow_back"


def _takeoff(c_to: float, psi: float, s: float, psi_end: float, reason: str) -> tuple[float, str]:
    r"""Take-off before psi_end, in closed form, else (psi_end, reason) unchanged.

    :math:`N = R(1 + 2/m)(\cos\psi - c)` decreases through 0 where |psi| grows past
    :math:`\arccos c`, with c = ``c_to`` = 2E / (R (m + 2)).
    """
    if abs(c_to) <= 1.0:
        for cand in (math.acos(c_to), -math.acos(c_to)):
            moving_out = s * cand > 0.0
            if moving_out and s * (cand - psi) > 1e-15 and s * (psi_end - cand) >= 0.0:
                psi_end, reason = cand, "takeoff"
    return psi_end, reason


def _slip_margin(leg: _Leg, f: float, k_slip: float) -> Callable[[float], float]:
    r"""The Coulomb margin of rolling along the leg, :math:`fN - |T|` as a function of psi.

    :math:`N = R\cos\psi - \dot\theta^2` and :math:`|T| = \tfrac{4j}{1+4j}R|\sin\psi|`
    (``k_slip`` = 4j / (1 + 4j)); rolling holds while the margin is >= 0.
    """
    r = leg.r

    def slip(ps: float) -> float:
        return f * (r * math.cos(ps) - leg.speed2(ps)) - k_slip * r * abs(math.sin(ps))

    slip.args = (f, r, leg.m, leg.delta, k_slip)  # for the compiled search (rolling_kernel)
    return slip


def _slip_onset(
    slip: Callable[[float], float], psi: float, s: float, psi_end: float, reason: str
) -> tuple[float, str]:
    """Slip onset before psi_end, else (psi_end, reason) unchanged.

    The first sign change of the margin ``slip`` (from >= 0 to < 0) on a scan of
    _N_SCAN sub-intervals, the top (the kink of |sin psi|) a node, located by Brent's
    method; a margin already negative and falling at the start slips at once. Compiled
    (:func:`core_grain.rolling_kernel.slip_onset`, the same steps, bit for bit) when
    ``slip`` comes from :func:`_slip_margin`; scipy's brentq where the kernel hands back.
    """
    args = getattr(slip, "args", None)
    kernel = _kernel() if args is not None else None
    if kernel is not None:
        code, value, a_, b_ = kernel.slip_onset(psi, s, psi_end, _N_SCAN, *args)
        if code == kernel.NO_SLIP:
            return psi_end, reason
        if code == kernel._FALLBACK:
            return brentq(slip, a_, b_, xtol=1e-15), "slip"
        return value, "slip"
    grid = np.linspace(psi, psi_end, _N_SCAN + 1)
    if psi * psi_end < 0.0:  # the kink of |sin psi| at the top is a node
        grid = np.sort(np.append(grid, 0.0))[:: int(s)]
    vals = [slip(g) for g in grid]
    for a_, b_, va, vb in zip(grid[:-1], grid[1:], vals[:-1], vals[1:], strict=True):
        if vb < 0.0 <= va or (va < 0.0 and a_ == psi and vb < va):
            return (brentq(slip, a_, b_, xtol=1e-15) if va >= 0.0 else a_), "slip"
    return psi_end, reason


def _psi_at(leg: _Leg, psi: float, psi_end: float, elapsed: float) -> float:
    """The psi reached ``elapsed`` after psi on the leg towards psi_end: the elliptic
    clock inverted, |clock(psi') - clock(psi)| = elapsed, by Brent's method."""
    c0 = leg.clock(psi)
    return brentq(lambda ps: abs(leg.clock(ps) - c0) - elapsed, psi, psi_end, xtol=1e-15)


def _phase_end(
    mode: str, omega: float, t0: float, legs: list, phi: float, th_h: float, reason: str
) -> PhaseEnd:
    """The PhaseEnd at the end of the last leg, with the phase's dense output.

    theta = psi - phi (exactly s theta_h at a hollow), w = s sqrt((2/m)(E - R cos psi)),
    omega = 2 w rolling or kept sliding; the height integral is left to
    :meth:`ExactDense.height_integral` (computed on demand).
    """
    _ta, t, _pa, psi_end, s, leg = legs[-1]
    w_end = s * math.sqrt(leg.speed2(psi_end))
    om = 2.0 * w_end if mode == ROLL else omega
    th_end = s * th_h if reason.startswith("hollow") else psi_end - phi
    dense = ExactDense(legs, phi, None if mode == ROLL else omega, t0)
    return PhaseEnd(t, th_end, w_end, om, None, reason, dense, t0)


def _y_integral(leg: _Leg, psi_a: float, psi_b: float, phi: float) -> float:
    """Integral of y = cos(theta) dt between psi_a and psi_b on one leg.

    It is taken in the variable of the elliptic integral (u = psi/2 above the top,
    beta below it), where the integrand is smooth even at a turning point, by
    adaptive quadrature (QUADPACK through ``scipy.integrate.quad``).
    """
    if psi_a == psi_b:
        return 0.0
    if leg.above:

        def f_u(u):
            return math.cos(2.0 * u - phi) / math.sqrt(1.0 + leg.kappa * math.sin(u) ** 2)

        val = quad(
            f_u, 0.5 * psi_a, 0.5 * psi_b, epsabs=1e-14, epsrel=1e-12, limit=200, full_output=1
        )[0]
        return leg.pref * abs(val)
    side = 1.0 if (psi_a + psi_b) > 0.0 else -1.0
    q = math.sqrt(leg.k1a)

    beta = leg.beta

    def f_b(b):
        u = math.acos(min(1.0, q * math.sin(b)))
        return math.cos(side * 2.0 * u - phi) / math.sqrt(1.0 - leg.k1a * math.sin(b) ** 2)

    val = quad(f_b, beta(psi_a), beta(psi_b), epsabs=1e-14, epsrel=1e-12, limit=200, full_output=1)[
        0
    ]
    return leg.pref * abs(val)
