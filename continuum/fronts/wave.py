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
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.integrate import solve_ivp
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
