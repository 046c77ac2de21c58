r"""Closures of the gas layer of ejected grains (docs/fronts_three_layer.md, section 3).

Units: model units of :mod:`continuum.fronts.model` (d, sqrt(g d), sqrt(d/g)). A surface
grain carries its own weight, so the single grain's velocity unit is sqrt(g' d) =
sqrt(cos alpha) sqrt(g d) and its time unit sqrt(d / g') there.

* **Ejection** (section 3.1): surface grains leave the dense layer where the free-surface
  stress ratio exceeds mu_inf, one grain layer per escape time
  t_esc = I_inf / (tan beta_s - mu_inf) (grain units),

  .. math:: J = V_g \min(h, d)\,(\tan\beta_s - \mu_\infty)_+ ,
            \qquad V_g = \sqrt{\cos\alpha} / I_\infty .

* **Gas friction** (section 3.2): d_t v = g' (tan beta_s - mu_g sgn v), seed eq. (5) with
  mu_g of ``core_grain.gas``.
* **Landing** (section 3.3): one hop of duration tau_h |v| (grain units), captured with
  probability p_c: L = p_c g / t_h, t_h = tau_h max(|v|, I_inf sqrt(cos alpha)) / cos alpha.

Reference: Andreotti 2007, EPL 79, 34001 (seed: eq. (5), fig. 4b, "From a single grain to
an avalanche"); the measured constants are in docs/grain_rheology.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from continuum.fronts.model import _finite as _check

Array = NDArray[np.float64]

#: Single-grain gas constants for (e, f): mu_g (slope-1 fit of <v'> = mu - mu_g, case
#: friction_fig4 and docs/gas_variants.py), tau_h (flight time per unit launch speed of the
#: gas windows at mu = 0.4, docs/grain_rheology.md) and I_inf (mean speed of the liquid at
#: mu_inf, core_grain.transition_points). At (0.5, 0.25) eq. (5) does not hold (reduced
#: chi^2 = 84) and tau_h was not measured: the e = f = 0 value is used (flagged).
GAS_TABLE: dict[tuple[float, float], dict[str, float]] = {
    (0.0, 0.0): {"mu_g": 0.2946, "tau_h": 0.436, "i_inf": 0.9991},
    (0.5, 0.25): {"mu_g": 0.3508, "tau_h": 0.436, "i_inf": 0.668},
}


@dataclass(frozen=True)
class GasClosures:
    """Ejection, gas friction and landing of the gas layer (module docstring).

    Parameters
    ----------
    ejection_speed : float
        V_g (sqrt(g d)), in (0, 1e3]: ejected thickness per unit time and unit excess of
        tan(beta_s) over mu_inf, for a layer at least one grain thick.
    mu_g : float
        Gas-regime friction (dimensionless), in [0, 10].
    hop_time : float
        tau_h, flight time per unit launch speed in grain units, in (0, 100].
    i_inf : float
        I_inf, mean speed of the liquid at mu_inf in grain units, in (0, 100]: the floor
        of the hop speed.
    capture : float
        p_c, probability that a landing grain is captured (not derived), in [0.01, 1].
    """

    ejection_speed: float
    mu_g: float
    hop_time: float = 0.436
    i_inf: float = 1.0
    capture: float = 1.0

    def __post_init__(self) -> None:
        _check("ejection_speed", self.ejection_speed, 1e-12, 1e3, "(0, 1e3] sqrt(g d)")
        _check("mu_g", self.mu_g, 0.0, 10.0, "[0, 10]")
        _check("hop_time", self.hop_time, 1e-12, 100.0, "(0, 100] grain times per speed")
        _check("i_inf", self.i_inf, 1e-12, 100.0, "(0, 100] grain velocity units")
        _check("capture", self.capture, 0.01, 1.0, "[0.01, 1]")

    def ejection_rate(self, h: ArrayLike, tan_beta_s: ArrayLike, mu_inf: float) -> Array:
        r""":math:`J = V_g \min(h, 1)(\tan\beta_s - \mu_\infty)_+` (d per sqrt(d/g))."""
        hh = np.maximum(np.asarray(h, dtype=float), 0.0)
        excess = np.maximum(np.asarray(tan_beta_s, dtype=float) - mu_inf, 0.0)
        return self.ejection_speed * np.minimum(hh, 1.0) * excess

    def ejected_after(self, h: ArrayLike, tan_beta_s: ArrayLike, mu_inf: float, dt: float) -> Array:
        r"""Dense thickness left after dt of ejection at frozen slope: the exact solution of
        :math:`\dot h = -a\min(h, 1)`, a = V_g (tan beta_s - mu_inf)_+:
        h0 - a t while h > 1, then exponential decay. 0 <= result <= h0."""
        h0 = np.maximum(np.asarray(h, dtype=float), 0.0)
        a = self.ejection_speed * np.maximum(np.asarray(tan_beta_s, dtype=float) - mu_inf, 0.0)
        with np.errstate(divide="ignore", invalid="ignore"):
            t1 = np.where(h0 > 1.0, (h0 - 1.0) / np.where(a > 0.0, a, 1.0), 0.0)
        linear = h0 - a * dt
        thick = np.where(a * dt <= h0 - 1.0, linear, np.exp(-a * (dt - t1)))
        out = np.where(h0 > 1.0, thick, h0 * np.exp(-a * dt))
        return np.where(a > 0.0, np.clip(out, 0.0, h0), h0)

    def landing_time(self, v: ArrayLike, cos_alpha: float) -> Array:
        """t_h = tau_h max(|v|, I_inf sqrt(cos alpha)) / cos alpha (sqrt(d/g)): one hop."""
        w = np.maximum(np.abs(np.asarray(v, dtype=float)), self.i_inf * math.sqrt(cos_alpha))
        return self.hop_time * w / cos_alpha

    def hop_length(self, v: ArrayLike, cos_alpha: float) -> Array:
        """|v| t_h (d): the distance a gas grain travels before it lands (p_c = 1)."""
        return np.abs(np.asarray(v, dtype=float)) * self.landing_time(v, cos_alpha)


def gas_closures(
    e: float,
    f: float,
    alpha_deg: float,
    *,
    ejection_speed: float | None = None,
    mu_g: float | None = None,
    hop_time: float | None = None,
    capture: float = 1.0,
    i_inf: float | None = None,
) -> GasClosures:
    """The grain-derived gas closures for (e, f) on a slope alpha_deg, each overridable.

    V_g defaults to sqrt(cos alpha) / I_inf. For (e, f) outside :data:`GAS_TABLE`, mu_g
    and i_inf must be given (a gas sweep takes minutes; hop_time defaults to 0.436).
    """
    _check("alpha_deg", alpha_deg, 0.0, 89.0, "[0, 89] degrees")
    row = GAS_TABLE.get((float(e), float(f)))
    if row is None and (mu_g is None or i_inf is None):
        msg = (
            f"(e, f)={(e, f)} has no stored gas constants: give mu_g and i_inf "
            f"(stored: {sorted(GAS_TABLE)})"
        )
        raise ValueError(msg)
    row = row or {}
    ii = float(row["i_inf"] if i_inf is None else i_inf)
    _check("i_inf", ii, 1e-12, 100.0, "(0, 100] grain velocity units")
    vg = math.sqrt(math.cos(math.radians(alpha_deg))) / ii
    return GasClosures(
        ejection_speed=vg if ejection_speed is None else ejection_speed,
        mu_g=float(row["mu_g"] if mu_g is None else mu_g),
        hop_time=float(row.get("tau_h", 0.436) if hop_time is None else hop_time),
        i_inf=ii,
        capture=capture,
    )
