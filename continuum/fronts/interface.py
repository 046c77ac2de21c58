r"""Interface exchange from the single grain's hysteresis (docs/fronts_three_layer.md, 3.4).

Units: model units (d, sqrt(g d), sqrt(d/g)). A bed grain under a layer h carries the
modified pressure, so its velocity unit is U_b(h) = sqrt(phi g' (h + 1) / N) and the
layer's inertial number I is the speed of its kicks in that unit.

* **Deposition** where mu_i < mu_d(h): the liquid grain decelerates at mu - mu_I <=
  mu - mu_d (transients of ``core_grain.friction``) and is trapped after
  t_trap = tau_0 + I / (mu_d - mu_i) grain times, tau_0 = sqrt(2 (1 - cos theta_h)) the
  fall into the hollow; one grain layer per t_trap:

  .. math:: D = k_x U_b\,\frac{(\mu_d - \mu_i)_+}{\tau_0(\mu_d - \mu_i)_+ + I}.

  With a ``trap_time`` table (``deposition="grain"``) t_trap is instead the single grain's
  own trapping time at the push I (:mod:`continuum.fronts.trapping`):
  D = k_x U_b / t_trap(mu_i, I) where mu_i < mu_d.

* **Erosion** only under a layer at least about h_e thick, and only when the kick beats
  the critical push speed v_c(mu_i) of a grain at rest in a hollow (mu_d < mu_i):

  .. math:: E = k_x\,\chi(h)\,U_b\,(I - v_c(\mu_i))_+ ,\qquad
            \chi = \mathrm{clip}(2h/h_e - 1, 0, 1),

  with the energy-barrier estimate
  :math:`v_c(\mu) = \sqrt{2[\sqrt{1+\mu^2} - \cos\theta_h - \mu\sin\theta_h]}`
  (e = f = 0, no rotation), which vanishes at mu_s = tan(theta_h).

* **Momentum bound** (``momentum_bound=True``, the default): the eroded grains join the
  layer at rest and are brought to its speed u by the stress across the interface, which
  the liquid caps at mu_inf (no liquid state above it). The layer's total resistance,
  friction plus the momentum given to the entrained grains, is then at most mu_inf:

  .. math:: g' h\,\mu_b + E\,|u| \le g' h\,\mu_\infty
            \;\Rightarrow\; E \le E_m = g' h\,(\mu_\infty - \mu_b)_+ / |u| ,

  the jump condition of entrainment at a moving interface (Iverson 2012, J. Geophys. Res.
  117, F03006, eq. 9: E = (tau_applied - tau_resisting) / (rho u)) with the liquid's
  largest stress ratio as the applied stress. Without it the entrainment drag E u / (g' h)
  adds to mu_b and the layer resists more than any liquid state can (fronts.md, 8).
  Where the interface stress ratio reaches mu_s(b) the bed fails under its own load (the
  solid's end), which is collapse, not entrainment: the bound does not apply there (the
  solver, :meth:`ThreeLayerSolver._grain_exchange`).

Not derived: h_e (default 1 d, "about one grain") and the multiplier k_x (default 1,
the grain-derived rates; varied to study the exchange number).

Reference: Andreotti 2007, EPL 79, 34001 (hysteresis between mu_d and mu_s).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

Array = NDArray[np.float64]


def critical_push(mu: ArrayLike, mu_s: ArrayLike) -> Array:
    r"""v_c(mu) (grain velocity units) to free a grain from a hollow of angle atan(mu_s).

    Energy barrier of U = y - mu x between the hollow (angle theta_h = atan(mu_s) behind
    the next grain's top) and the summit over it: :math:`\Delta U = \sqrt{1+\mu^2} -
    \cos\theta_h - \mu\sin\theta_h`, v_c = sqrt(2 max(Delta U, 0)); 0 for mu >= mu_s.
    """
    m = np.asarray(mu, dtype=float)
    th = np.arctan(np.asarray(mu_s, dtype=float))
    barrier = np.sqrt(1.0 + m * m) - np.cos(th) - m * np.sin(th)
    return np.where(m >= np.tan(th), 0.0, np.sqrt(2.0 * np.maximum(barrier, 0.0)))


def erosion_momentum_bound(
    h: ArrayLike, speed: ArrayLike, mu_b: ArrayLike, mu_inf: float, gravity: float
) -> Array:
    r"""E_m = g' h (mu_inf - mu_b)_+ / |u| (d per sqrt(d/g)): the largest erosion rate whose
    entrained grains the interface stress, capped at mu_inf, can bring to the layer's
    speed |u| (sqrt(g d)) within its momentum balance (module docstring; Iverson 2012).
    ``gravity`` is g' = cos(alpha); +inf where |u| = 0 (nothing to accelerate)."""
    hh = np.maximum(np.asarray(h, dtype=float), 0.0)
    w = np.abs(np.asarray(speed, dtype=float))
    room = gravity * hh * np.maximum(float(mu_inf) - np.asarray(mu_b, dtype=float), 0.0)
    return np.where(w > 0.0, room / np.where(w > 0.0, w, 1.0), np.inf)


@dataclass(frozen=True)
class GrainExchange:
    """Deposition and erosion rates of the module docstring.

    Parameters
    ----------
    erosion_thickness : float
        h_e (d), in (0, 100]: layers thinner than h_e / 2 do not erode, thicker than h_e
        erode at the full rate.
    factor : float
        k_x, multiplier of both rates, in [0, 1e4] (1: grain-derived).

    momentum_bound : bool
        Cap E at :func:`erosion_momentum_bound` (module docstring); ``False`` keeps the
        kinematic kick rate alone.
    trap_time : TrapTime or None
        The single grain's trapping time (:func:`continuum.fronts.trapping.load_trap_time`)
        for the deposition rate; None (default) keeps the bound t_trap <= tau_0 + I /
        (mu_d - mu_i).
    """

    erosion_thickness: float = 1.0
    factor: float = 1.0
    momentum_bound: bool = True
    trap_time: Any = None

    @property
    def deposition(self) -> str:
        """"grain" (the single grain's trapping time) or "bound" (module docstring)."""
        return "bound" if self.trap_time is None else "grain"

    def __post_init__(self) -> None:
        for name, lo, hi, text in (
            ("erosion_thickness", 1e-12, 100.0, "(0, 100] d"),
            ("factor", 0.0, 1e4, "[0, 1e4]"),
        ):
            x = float(getattr(self, name))
            if not (math.isfinite(x) and lo <= x <= hi):
                msg = f"{name}={x!r} is out of range: {name} must lie in {text}"
                raise ValueError(msg)

    def ramp(self, h: ArrayLike) -> Array:
        """chi(h) = clip(2 h / h_e - 1, 0, 1)."""
        hh = np.asarray(h, dtype=float)
        return np.clip(2.0 * hh / self.erosion_thickness - 1.0, 0.0, 1.0)

    def rates(
        self,
        h: ArrayLike,
        inertial: ArrayLike,
        mu_i: ArrayLike,
        mu_d: ArrayLike,
        mu_s: ArrayLike,
        unit_speed: ArrayLike,
    ) -> tuple[Array, Array]:
        """(E, D) in d per sqrt(d/g), both >= 0, never both > 0; 0 where h <= 0.

        ``inertial`` is the speed of the interface grain in units of ``unit_speed``
        U_b(h) (sqrt(g d)): I for a thick layer (the solver passes the kick speed of
        :func:`continuum.fronts.three_layer.kick_speed`).
        """
        hh = np.asarray(h, dtype=float)
        i = np.asarray(inertial, dtype=float)
        mi, md = np.asarray(mu_i, dtype=float), np.asarray(mu_d, dtype=float)
        ub = np.asarray(unit_speed, dtype=float)
        wet = hh > 0.0
        tau0 = np.sqrt(2.0 * (1.0 - np.cos(np.arctan(np.asarray(mu_s, dtype=float)))))
        under = np.maximum(md - mi, 0.0)
        if self.trap_time is None:
            dep = np.where(wet, self.factor * ub * under / (tau0 * under + i + 1e-300), 0.0)
        else:
            t_trap = self.trap_time(np.minimum(mi, md), i)
            dep = np.where(wet & (under > 0.0), self.factor * ub / t_trap, 0.0)
        kick = np.maximum(i - critical_push(mi, mu_s), 0.0)
        ero = np.where(wet & (mi > md), self.factor * self.ramp(hh) * ub * kick, 0.0)
        return ero, dep
