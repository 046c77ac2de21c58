r"""Travelling-wave front on a rigid incline, integrated independently of the scheme.

In the frame :math:`\xi = x - c t` of a front of constant shape, the mass equation
gives u = c everywhere behind the tip (h (u - c) = 0 there), the inertial terms of
the momentum equation cancel, and what is left is (docs/fronts.md, section 5;
Pouliquen 1999, Phys. Fluids 11, 1956; Pouliquen & Forterre 2002, J. Fluid Mech.
453, 133):

.. math:: \frac{dh}{d\xi} = \tan\alpha - \mu_b(h, c), \qquad h(0) = 0,

with the speed fixed by the uniform flow far behind, :math:`\mu_b(h_\infty, c) =
\tan\alpha`. Writing :math:`s = -\xi` (distance behind the tip), the ODE

.. math:: \frac{ds}{dh} = \frac{1}{\mu_b(h, c) - \tan\alpha}

is integrated with scipy's ``solve_ivp`` from h = 0, split at the thickness
h_cap below which mu_b = mu_inf (there s = h / (mu_inf - tan alpha) exactly).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.integrate import quad_vec, solve_ivp
from scipy.optimize import brentq

from continuum.fronts.model import FrontModel

Array = NDArray[np.float64]


@dataclass(frozen=True)
class TravellingWave:
    """Front shape h(s), s = distance behind the tip (d), of speed ``c`` (sqrt(g d)).

    ``h_cap`` is the thickness below which the friction is capped at mu_inf
    (surface slope exactly mu_inf there); 0 if the cap is never reached.
    """

    s: Array
    h: Array
    c: float
    h_inf: float
    h_cap: float
    rtol: float
    status: int
    message: str

    def thickness(self, s: Array) -> Array:
        """h at distance s behind the tip (0 ahead of it, h_end beyond the table)."""
        ss = np.asarray(s, dtype=float)
        return np.where(ss <= 0.0, 0.0, np.interp(ss, self.s, self.h))

    def distance(self, h: float) -> float:
        """Distance behind the tip where the thickness is h (linear interpolation)."""
        if not 0.0 <= h <= self.h[-1]:
            msg = f"h={h!r} is out of range: h must lie in [0, {self.h[-1]:.6g}]"
            raise ValueError(msg)
        return float(np.interp(h, self.h, self.s))


def travelling_wave(
    model: FrontModel, h_inf: float, *, h_end_frac: float = 1.0 - 1e-6, rtol: float = 1e-10
) -> TravellingWave:
    """Integrate the travelling-wave ODE for the uniform flow of thickness ``h_inf`` (d).

    Parameters
    ----------
    model : FrontModel
        The model (its friction mu_b(h, u); the bed plays no role).
    h_inf : float
        Thickness of the uniform flow behind the front (d), > 0.
    h_end_frac : float
        Stop at h = h_end_frac * h_inf (the approach to h_inf is exponential).
    rtol : float
        Relative tolerance of ``solve_ivp`` (atol = rtol * h_inf).
    """
    if not (math.isfinite(h_inf) and h_inf > 0):
        msg = f"h_inf={h_inf!r} is out of range: h_inf must be finite and > 0 (d)"
        raise ValueError(msg)
    if not 0.5 < h_end_frac < 1.0:
        msg = f"h_end_frac={h_end_frac!r} is out of range: h_end_frac must lie in (0.5, 1)"
        raise ValueError(msg)
    t = model.tan_alpha
    c = float(model.steady_speed(h_inf))
    if c <= 0.0:
        msg = f"no steady flow of thickness h_inf={h_inf} at alpha_deg={model.alpha_deg}"
        raise ValueError(msg)
    mu_inf = model.rheology.mu_inf

    def mu_b(h: float) -> float:
        return float(model.basal_friction(np.array([h]), np.array([c]))[0])

    # thickness where the friction leaves the cap (mu_b decreases with h at fixed c)
    if mu_b(1e-12 * h_inf) < mu_inf:
        h_cap = 0.0
    elif mu_b(h_inf) >= mu_inf:
        h_cap = h_inf
    else:
        h_cap = brentq(lambda h: mu_b(h) - (mu_inf - 1e-13), 1e-12 * h_inf, h_inf, xtol=1e-14)
    h_end = h_end_frac * h_inf
    s_cap = h_cap / (mu_inf - t)
    n_lin = 50
    s_parts = [np.linspace(0.0, s_cap, n_lin)]
    h_parts = [np.linspace(0.0, h_cap, n_lin)]
    status, message = 0, "integrated to h_end"
    if h_cap < h_end:
        sol = solve_ivp(
            lambda h, s: [1.0 / max(mu_b(h) - t, 1e-300)],
            (h_cap, h_end),
            [s_cap],
            method="RK45",
            rtol=rtol,
            atol=rtol * h_inf,
            dense_output=True,
        )
        if not sol.success:
            status, message = 1, f"solve_ivp failed: {sol.message}"
        hh = np.linspace(h_cap, h_end, 4000)
        # refine close to h_inf where s grows logarithmically
        hh = np.unique(np.concatenate([hh, h_inf - (h_inf - h_cap) * np.geomspace(1.0, 1e-6, 400)]))
        hh = hh[(hh >= h_cap) & (hh <= sol.t[-1])]
        s_parts.append(sol.sol(hh)[0])
        h_parts.append(hh)
    s = np.concatenate(s_parts)
    h = np.concatenate(h_parts)
    s, idx = np.unique(s, return_index=True)
    return TravellingWave(s, h[idx], c, float(h_inf), float(h_cap), rtol, status, message)


@dataclass(frozen=True)
class SteadyFront:
    r"""Closed-form steady front x(h) at the uniform speed ``u`` (:func:`steady_front`).

    ``s`` is the distance behind the tip (d) where the thickness is ``h`` (d), as in
    :class:`TravellingWave` (so :func:`continuum.fronts.scenarios.shape_error` takes
    either). ``h_inf`` solves mu_b(h_inf, u) = tan(alpha); ``h_cap`` is the thickness
    below which mu_b = mu_inf (0 if never capped, e.g. a Jop law capped at mu_2);
    ``dmu_dh`` = d mu_b/dh at h_inf (< 0), the strength of the logarithmic tail.
    ``abserr`` is quad_vec's error estimate of s (max norm over the table, d), ``neval``
    its integrand evaluations, ``status`` 0 if it reached ``epsrel``.
    """

    s: Array
    h: Array
    u: float
    h_inf: float
    h_cap: float
    dmu_dh: float
    epsrel: float
    abserr: float
    neval: int
    status: int
    message: str

    @property
    def c(self) -> float:
        """Front speed (sqrt(g d)): the uniform speed u (mass: h (u - c) = 0)."""
        return self.u

    def thickness(self, s: Array) -> Array:
        """h at distance s behind the tip (0 ahead of it, h_end beyond the table)."""
        ss = np.asarray(s, dtype=float)
        return np.where(ss <= 0.0, 0.0, np.interp(ss, self.s, self.h))

    def distance(self, h: float) -> float:
        """x(h): distance behind the tip where the thickness is h (interpolated)."""
        if not 0.0 <= h <= self.h[-1]:
            msg = f"h={h!r} is out of range: h must lie in [0, {self.h[-1]:.6g}]"
            raise ValueError(msg)
        return float(np.interp(h, self.h, self.s))


def _uniform_thickness(mu_b: Callable[[Array], Array], t: float, u: float) -> float:
    """h_inf with mu_b(h_inf) = tan(alpha), bracketed by doubling (mu_b decreases in h)."""
    lo, hi = 1e-9, 1.0
    if not mu_b(np.array([lo]))[0] > t:
        msg = (
            f"u={u!r} is out of range: the tip friction mu_b(0, u) must exceed "
            f"tan(alpha)={t:.6g} for a front to exist"
        )
        raise ValueError(msg)
    while mu_b(np.array([hi]))[0] > t:
        hi *= 2.0
        if hi > 1e7:
            msg = f"u={u!r} is out of range: no uniform layer below 1e7 d flows at that speed"
            raise ValueError(msg)
    return float(brentq(lambda h: mu_b(np.array([h]))[0] - t, lo, hi, xtol=1e-15, rtol=1e-15))


def steady_front(
    model: FrontModel,
    u: float,
    *,
    n: int = 4000,
    h_end_frac: float = 1.0 - 1e-6,
    epsrel: float = 1e-10,
) -> SteadyFront:
    r"""Steady front of the depth-averaged model at the uniform speed ``u``, any friction law.

    In the front's frame every point behind the tip moves at u (mass), the inertial terms
    cancel (shape factor 1), and the momentum balance integrates once (Pouliquen 1999,
    Phys. Fluids 11, 1956, eq. (6); the same construction as Basilisk's mu(I) front
    example): with x measured back from the tip,

    .. math:: x(h) = \int_0^h \frac{dh'}{\mu_b(h', u) - \tan\alpha},

    where :math:`\mu_b` is :meth:`FrontModel.basal_friction` (modified pressure, cap at
    mu_inf, thickness-dependent mu_d(h)), for any :class:`FrictionLaw`. It differs from
    :func:`travelling_wave` in its input (u, not h_inf) and its method (quadrature, not
    an ODE solver), so the two check each other.

    The integrand is singular at h_inf, where mu_b = tan(alpha): with
    k = d mu_b/dh at h_inf (< 0; 5-point centred difference), the pole
    1/(k (h' - h_inf)) is integrated exactly, (1/k) ln((h_inf - h)/(h_inf - h_cap)),
    and the bounded remainder by ``scipy.integrate.quad_vec`` (Gauss-Kronrod 21, max
    norm, relative tolerance ``epsrel``) for all h of the table at once. Below h_cap
    the friction is mu_inf and x = h / (mu_inf - tan alpha) exactly.

    Parameters
    ----------
    model : FrontModel
        The model (law, mu_inf, mu_d(h), pressure, phi, N, alpha); the bed plays no role.
    u : float
        Uniform speed behind the front (sqrt(g d)), > 0, such that
        mu_b(0, u) > tan(alpha) (the tip can stand).
    n : int
        Thicknesses in the table, >= 10 (linear in h plus a geometric cluster near h_inf).
    h_end_frac : float
        Last thickness of the table over h_inf, in (0.5, 1): x grows as ln(h_inf - h).
    epsrel : float
        Relative tolerance of the quadrature, in [1e-14, 1e-3].

    Returns
    -------
    SteadyFront
        Units d; ``abserr``, ``neval`` and ``status`` report the quadrature's convergence.
    """
    if not (math.isfinite(u) and u > 0.0):
        msg = f"u={u!r} is out of range: u must be finite and > 0 (sqrt(g d))"
        raise ValueError(msg)
    if not (isinstance(n, int) and n >= 10):
        msg = f"n={n!r} is out of range: n must be an integer >= 10"
        raise ValueError(msg)
    if not 0.5 < h_end_frac < 1.0:
        msg = f"h_end_frac={h_end_frac!r} is out of range: h_end_frac must lie in (0.5, 1)"
        raise ValueError(msg)
    if not 1e-14 <= epsrel <= 1e-3:
        msg = f"epsrel={epsrel!r} is out of range: epsrel must lie in [1e-14, 1e-3]"
        raise ValueError(msg)
    t = model.tan_alpha
    rh = model.rheology

    def mu_b(h: Array) -> Array:
        return model.basal_friction(h, np.full(np.shape(h), u))

    def uncapped(h: Array) -> Array:
        return rh.mu_d(h) + rh.excess(model.inertial_number(h, np.full(np.shape(h), u)))

    h_inf = _uniform_thickness(mu_b, t, u)
    if uncapped(np.array([h_inf]))[0] >= rh.mu_inf:
        msg = f"u={u!r}: the uniform layer is capped at mu_inf (tan(alpha) >= mu_inf)"
        raise ValueError(msg)
    # h_cap: uncapped friction crosses mu_inf (it decreases with h at fixed u)
    tiny = 1e-12 * h_inf
    h_cap = 0.0
    if uncapped(np.array([tiny]))[0] > rh.mu_inf:
        h_cap = float(brentq(lambda h: uncapped(np.array([h]))[0] - rh.mu_inf, tiny, h_inf))
    # k = d mu_b / dh at h_inf; mu_b is smooth there (h_cap < h_inf)
    dh = min(1e-3 * h_inf, 0.25 * (h_inf - h_cap))
    f = mu_b(h_inf + dh * np.array([-2.0, -1.0, 1.0, 2.0]))
    k = float((f[0] - 8.0 * f[1] + 8.0 * f[2] - f[3]) / (12.0 * dh))
    if not k < 0.0:
        msg = f"d mu_b/dh = {k:.3g} at h_inf={h_inf:.6g}: the uniform layer is not an attractor"
        raise ValueError(msg)

    h_end = h_end_frac * h_inf
    n_lin = n - n // 5
    h_tab = np.concatenate(
        [
            np.linspace(0.0, h_end, n_lin),
            h_inf - (h_inf - h_cap) * np.geomspace(1.0, (h_inf - h_end) / (h_inf - h_cap), n // 5),
        ]
    )
    h_tab = np.unique(np.clip(h_tab, 0.0, h_end))
    above = h_tab > h_cap
    span = h_tab[above] - h_cap

    def remainder(tau: float) -> Array:
        # 1/(mu_b - tan alpha) minus its pole at h_inf, at h' = h_cap + tau (h - h_cap)
        hp = h_cap + tau * span
        return span * (1.0 / (mu_b(hp) - t) - 1.0 / (k * (hp - h_inf)))

    rem, err, info = quad_vec(remainder, 0.0, 1.0, epsrel=epsrel, norm="max", full_output=True)
    s = h_tab / (rh.mu_inf - t)  # below h_cap: the capped tip, exactly linear
    pole = np.log((h_inf - h_tab[above]) / (h_inf - h_cap)) / k
    s[above] = h_cap / (rh.mu_inf - t) + np.asarray(rem) + pole
    status = int(info.status)
    message = "converged" if status == 0 else f"quad_vec status {status}: tolerance not reached"
    return SteadyFront(
        s=s,
        h=h_tab,
        u=float(u),
        h_inf=h_inf,
        h_cap=h_cap,
        dmu_dh=k,
        epsrel=float(epsrel),
        abserr=float(err),
        neval=int(info.neval),
        status=status,
        message=message,
    )
