r"""Depth-averaged model of avalanche fronts with an erodible static bed (docs/fronts.md).

Units: lengths in grain diameters d, velocities in :math:`\sqrt{g d}`, times in
:math:`\sqrt{d/g}` (so g = d = 1). x runs down a rigid rough base inclined at
alpha, thicknesses are normal to it. Fields: flowing thickness h(x, t), mean
velocity u(x, t), static bed thickness b(x, t), free surface s = b + h.

.. math::
    \partial_t h + \partial_x (h u) = E, \qquad \partial_t b = -E,

    \partial_t (h u) + \partial_x\left(h u^2 + \tfrac12 g' h^2\right)
      = g' h \left(\tan\alpha - \partial_x b - \mu_b(h, u)\,\mathrm{sgn}\,u\right)
        + u \min(E, 0)

with :math:`g' = g\cos\alpha`; eroded grains join the layer at rest (no momentum
source), deposited grains leave it with its velocity (docs/fronts.md, section 3).

Basal friction (section 2): the steady inclined-plane solution with the modified
pressure :math:`P = \rho g (h - z + d)\cos\alpha` has a uniform I, and its
depth-averaged velocity is :math:`\bar u = I\,\sqrt{\phi g\cos\alpha/\mathcal N}\,G(h)`:

.. math::
    G(h) = \frac{2}{3 d}\left[(h + d)^{3/2}
           - \frac{2}{5 h}\left((h + d)^{5/2} - d^{5/2}\right)\right]

so :math:`\mu_b(h, u) = \min\{\mu_d(h) + [\mu_I(I) - \mu_I(0)],\ \mu_\infty\}` with
:math:`I = |u| / (\sqrt{\phi\cos\alpha/\mathcal N}\,G(h))`. The cap at mu_inf is
the liquid-gas transition: above I_inf = mu_I^{-1}(mu_inf) surface grains are
ejected (seed, "From a single grain to an avalanche").

Exchange (section 3): the top grain layer of the bed carries its own weight
(one layer d, driven along the bed slope) and the flowing layer (h, shear ratio
mu_b), as in the modified pressure. Its stress ratio

.. math:: \mu_i = \frac{h\,\mu_b + d\,(\tan\alpha - \partial_x b)}{h + d}

is compared with mu_d(h):
:math:`E = V_e\,\frac{h}{h + d}\,[\mu_i - \mu_d(h)]`, erosion if positive.

References
----------
Andreotti 2007, EPL 79, 34001 (seed). Savage & Hutter 1989, J. Fluid Mech. 199,
177. Pouliquen 1999, Phys. Fluids 11, 1956 ("On the shape of granular fronts
down rough inclined planes"). Pouliquen & Forterre 2002, J. Fluid Mech. 453, 133.
Bouchaud, Cates, Ravi Prakash & Edwards 1994, J. Phys. I France 4, 1383.
Boutreux, Raphaël & de Gennes 1998, Phys. Rev. E 58, 4692. Bouchut, Fernández-Nieto,
Mangeney & Lagrée 2008, Acta Mech. 199, 181.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from continuum.laws.rheology import ExponentialLaw, FrictionLaw
from continuum.laws.thickness import NoThickness, ThicknessLaw

_MU_S_LINE = math.tan(math.pi / 6)  # touching line grains, seed fig. 1d
PressureModel = Literal["modified", "hydrostatic"]
_PRESSURES = ("modified", "hydrostatic")
ExchangeClosure = Literal["stress", "slope"]
_EXCHANGES = ("stress", "slope")

#: Single-grain transitions for (e, f), computed by ``core_grain.transition_points``
#: (the complete liquid search of issue 12, tol_mu = 1e-6, mu_inf over 2000-grain runs;
#: I_d and dmu from its fit of the seed's eq. (3) on the stable period-one branch),
#: stored because the computation takes 3-20 s. tests/continuum/test_fronts.py
#: checks the table against a live computation. :func:`params_from_grain`
#: computes other (e, f) on the fly.
ILLUSTRATIVE: dict[tuple[float, float], dict[str, float]] = {
    (0.0, 0.0): {
        "mu_d": 0.18006938341512432,
        "dmu": 1.2102979249756929,
        "i_d": 1.119968896196012,
        "mu_inf": 0.4991013658369996,
        "mu_s": _MU_S_LINE,
    },
    (0.5, 0.25): {
        "mu_d": 0.15339432620097632,
        "dmu": 0.9470139205566311,
        "i_d": 0.9903661489067613,
        "mu_inf": 0.3713741922288085,
        "mu_s": _MU_S_LINE,
    },
}


def _finite(name: str, value: float, lo: float, hi: float, text: str) -> float:
    x = float(value)
    if not (math.isfinite(x) and lo <= x <= hi):
        msg = f"{name}={value!r} is out of range: {name} must lie in {text}"
        raise ValueError(msg)
    return x


@dataclass(frozen=True)
class FrontRheology:
    r"""Friction of the flowing layer: liquid law mu_I(I), the gas cap mu_inf, mu_s(h), mu_d(h).

    Parameters
    ----------
    law : FrictionLaw
        Liquid branch :math:`\mu_I(I)` (dimensionless); its ``mu_min`` is the
        thick-layer mu_d. Thickness dependence shifts it additively,
        :math:`\mu_I(I) - \mu_I(0) + \mu_d(h)` (for eq. (6) that is
        ``law.with_threshold(mu_d(h))``).
    mu_inf : float
        Liquid-gas transition (dimensionless), in (law.mu_min, law.mu_max].
    thickness : ThicknessLaw or None
        mu_s(h), mu_d(h) with h in metres (continuum.laws.thickness). ``None``: no
        thickness dependence with mu_s = ``mu_s``.
    mu_s : float
        Static friction used when ``thickness`` is None, in [law.mu_min, 10].
    grain_diameter_m : float
        Grain diameter (m) to convert h (in d) for the thickness law, > 0.
    """

    law: FrictionLaw
    mu_inf: float
    thickness: Any = None
    mu_s: float = math.tan(math.pi / 6)
    grain_diameter_m: float = 5e-4

    def __post_init__(self) -> None:
        if not isinstance(self.law, FrictionLaw):
            msg = f"law={self.law!r} is not a FrictionLaw"
            raise ValueError(msg)
        lo, hi = self.law.mu_min, self.law.mu_max
        mu_inf = float(self.mu_inf)
        if not (math.isfinite(mu_inf) and lo < mu_inf <= hi):
            msg = f"mu_inf={self.mu_inf!r} is out of range: mu_inf must lie in ({lo:.6g}, {hi:.6g}]"
            raise ValueError(msg)
        object.__setattr__(self, "mu_inf", mu_inf)
        _finite("mu_s", self.mu_s, lo, 10.0, f"[mu_d={lo:.6g}, 10]")
        _finite("grain_diameter_m", self.grain_diameter_m, 1e-9, 1.0, "[1e-9, 1] m")
        if self.thickness is None:
            kappa = lo / self.mu_s if self.mu_s > 0 else 1.0
            object.__setattr__(self, "thickness", NoThickness(kappa=max(kappa, 1e-12), mu_d0=lo))
        elif isinstance(self.thickness, NoThickness) and self.thickness.mu_d0 is None:
            object.__setattr__(self, "thickness", replace(self.thickness, mu_d0=lo))
        elif not isinstance(self.thickness, ThicknessLaw):
            msg = f"thickness={self.thickness!r} is not a thickness law (mu_s(h), mu_d(h))"
            raise ValueError(msg)

    def mu_d(self, h: ArrayLike) -> NDArray[np.float64]:
        """Dynamic friction mu_d(h) of a layer of thickness h (in d)."""
        hh = np.maximum(np.asarray(h, dtype=float), 0.0)
        return np.asarray(self.thickness.mu_d(hh * self.grain_diameter_m), dtype=float)

    def mu_s_of(self, h: ArrayLike) -> NDArray[np.float64]:
        """Static friction mu_s(h) of a layer of thickness h (in d)."""
        hh = np.maximum(np.asarray(h, dtype=float), 0.0)
        return np.asarray(self.thickness.mu_s(hh * self.grain_diameter_m), dtype=float)

    @property
    def i_inf(self) -> float:
        """Inertial number where the liquid law reaches mu_inf (inf if mu_inf = mu_max)."""
        if self.mu_inf >= self.law.mu_max:
            return math.inf
        return float(self.law.inverse(self.mu_inf))

    def excess(self, i: ArrayLike) -> NDArray[np.float64]:
        """Rate-dependent part mu_I(I) - mu_I(0) (dimensionless)."""
        return self.law.mu(i) - self.law.mu_min

    def inverse_excess(self, dmu: ArrayLike) -> NDArray[np.float64]:
        """I such that mu_I(I) - mu_I(0) = dmu; 0 for dmu <= 0."""
        return self.law.inverse(np.asarray(dmu, dtype=float) + self.law.mu_min)


def illustrative_rheology(e: float = 0.0, f: float = 0.0, **kwargs: Any) -> FrontRheology:
    """The stored single-grain rheology for (e, f) in :data:`ILLUSTRATIVE`.

    Extra keyword arguments go to :class:`FrontRheology` (e.g. ``thickness``).
    """
    key = (float(e), float(f))
    if key not in ILLUSTRATIVE:
        msg = f"(e, f)={key} has no illustrative parameters: choose one of {sorted(ILLUSTRATIVE)}"
        raise ValueError(msg)
    p = ILLUSTRATIVE[key]
    law = ExponentialLaw(p["mu_d"], p["dmu"], p["i_d"])
    return FrontRheology(law=law, mu_inf=p["mu_inf"], mu_s=p["mu_s"], **kwargs)


def params_from_grain(grain: Any, **kwargs: Any) -> FrontRheology:
    """The front rheology of the single grain ``grain`` (a core_grain GrainParams).

    Uses the stored table for tabulated (e, f) with the seed's j and lam, and
    otherwise runs ``core_grain.transition_points.transitions(grain)`` (seconds).
    Extra keyword arguments go to :class:`FrontRheology`.

    Raises
    ------
    ValueError
        If the grain has no liquid state (mu_inf <= mu_d, above the triple point).
    """
    key = (float(grain.e), float(grain.f))
    if key in ILLUSTRATIVE and grain.j == 1.0 / 20.0 and grain.lam == 1.0:
        return illustrative_rheology(*key, **kwargs)
    from core_grain.transition_points import transitions

    tr = transitions(grain)
    if tr.status != "converged" or not tr.mu_inf > tr.mu_d:
        msg = f"grain {key} has no usable liquid state: {tr.status}: {tr.message}"
        raise ValueError(msg)
    law = ExponentialLaw(tr.mu_d, tr.dmu, tr.I_d)
    return FrontRheology(law=law, mu_inf=min(tr.mu_inf, law.mu_max), mu_s=tr.mu_s, **kwargs)


def law_rheology(
    law: FrictionLaw,
    *,
    mu_inf: float | None = None,
    mu_s: float | None = None,
    **kwargs: Any,
) -> FrontRheology:
    r"""The front rheology of any mu(I) law (Jop, eq. (6), ...; docs/fronts.md, section 11).

    ``mu_inf`` (the cap of the basal friction) defaults to the law's maximum
    :math:`\mu_{max}` (Jop: mu_2, eq. (6): mu_d + dmu): a continuum law has no liquid
    end of its own, and at its maximum the cap binds only at the tip (I -> infinity).
    ``mu_s`` defaults to the law's threshold mu(0) (one threshold, no hysteresis).
    Extra keyword arguments go to :class:`FrontRheology` (``thickness``, ...).
    """
    return FrontRheology(
        law=law,
        mu_inf=law.mu_max if mu_inf is None else mu_inf,
        mu_s=law.mu_min if mu_s is None else mu_s,
        **kwargs,
    )


def grain_law_rheology(
    e: float,
    f: float,
    *,
    mu_inf: float | None = None,
    mu_s: float | None = None,
    **kwargs: Any,
) -> FrontRheology:
    """Eq. (6) fitted to the single grain's steady curve (``granflow incline --law grain``).

    The law is :func:`continuum.laws.from_grain.exponential_law_from_grain` (seconds; the
    curve is cached); ``mu_inf`` defaults to the grain's liquid end (its report's mu_inf,
    at most the law's maximum), ``mu_s`` to that of touching line grains, tan 30 deg.
    """
    from continuum.laws.from_grain import exponential_law_from_grain

    law, report = exponential_law_from_grain(e, f)
    return FrontRheology(
        law=law,
        mu_inf=min(report.mu_inf, law.mu_max) if mu_inf is None else mu_inf,
        mu_s=_MU_S_LINE if mu_s is None else mu_s,
        **kwargs,
    )


def shape_function(h: ArrayLike, pressure: PressureModel = "modified") -> NDArray[np.float64]:
    r"""G(h): depth-averaged velocity of a uniform-I layer over :math:`I\sqrt{\phi g' / N}`.

    ``modified`` (P with the +d layer, units d = 1):
    :math:`G = \tfrac23[(h+1)^{3/2} - \tfrac{2}{5h}((h+1)^{5/2} - 1)]`,
    series :math:`h/2 + h^2/6 - h^3/32` for h < 1e-4. ``hydrostatic``
    (Bagnold): :math:`G = \tfrac25 h^{3/2}`. G(0) = 0.
    """
    hh = np.maximum(np.asarray(h, dtype=float), 0.0)
    if pressure == "hydrostatic":
        return 0.4 * hh**1.5
    small = hh < 1e-4
    hs = np.where(small, 1.0, hh)
    p1 = hs + 1.0
    p15 = p1 * np.sqrt(p1)  # (h + 1)^{3/2} without a general power
    full = (2.0 / 3.0) * (p15 - 0.4 / hs * (p1 * p15 - 1.0))
    series = hh / 2.0 + hh**2 / 6.0 - hh**3 / 32.0
    return np.where(small, series, full)


def velocity_profile(
    z: ArrayLike,
    h: float,
    i: float,
    phi: float,
    cos_alpha: float,
    n_eff: float = 1.0,
    pressure: PressureModel = "modified",
) -> NDArray[np.float64]:
    r"""Steady profile u(z) (in sqrt(g d)) of a layer with uniform I, no slip at z = 0.

    :math:`u(z) = \tfrac23 I\sqrt{\phi\cos\alpha/N}\,[(h+1)^{3/2} - (h+1-z)^{3/2}]`
    (modified pressure; Bagnold without the +1).
    """
    zz = np.clip(np.asarray(z, dtype=float), 0.0, h)
    k = i * math.sqrt(phi * cos_alpha / n_eff)
    off = 1.0 if pressure == "modified" else 0.0
    return (2.0 / 3.0) * k * ((h + off) ** 1.5 - (h + off - zz) ** 1.5)


@dataclass(frozen=True)
class FrontModel:
    r"""The depth-averaged equations of docs/fronts.md on a base inclined at ``alpha_deg``.

    Parameters
    ----------
    rheology : FrontRheology
        Friction of the flowing layer (mu_I, mu_inf, mu_s(h), mu_d(h)).
    alpha_deg : float
        Inclination of the rigid base (degrees), in [0, 60].
    phi : float
        Packing fraction of the flowing layer (dimensionless), in (0, 0.75].
    n_eff : float
        Effective number of coherently moving grains N >= 1 (seed, last section).
    pressure : {"modified", "hydrostatic"}
        P = rho g (h - z + d) cos(alpha) (default, physics notes) or Bagnold's.
    erosion_speed : float
        Exchange velocity V_e (in sqrt(g d)), >= 0; 0 makes the bed inert
        (rigid incline). BRdG 1998 estimate it of order sqrt(g d).
    exchange : {"stress", "slope"}
        Interface stress ratio: ``stress`` (default) the load-weighted
        mu_i = (h mu_b + tan beta_b)/(h + 1); ``slope`` the bed slope alone,
        mu_i = tan beta_b (BCRE 1994), for comparison.
    """

    rheology: FrontRheology
    alpha_deg: float
    phi: float = 0.6
    n_eff: float = 1.0
    pressure: PressureModel = "modified"
    erosion_speed: float = 1.0
    exchange: ExchangeClosure = "stress"

    def __post_init__(self) -> None:
        _finite("alpha_deg", self.alpha_deg, 0.0, 60.0, "[0, 60] degrees")
        _finite("phi", self.phi, 1e-6, 0.75, "(0, 0.75]")
        _finite("n_eff", self.n_eff, 1.0, 1e6, "[1, 1e6]")
        _finite("erosion_speed", self.erosion_speed, 0.0, 1e6, "[0, 1e6] sqrt(g d)")
        if self.exchange not in _EXCHANGES:
            msg = f"exchange={self.exchange!r} is not valid: choose one of {_EXCHANGES}"
            raise ValueError(msg)
        if self.pressure not in _PRESSURES:
            msg = f"pressure={self.pressure!r} is not valid: choose one of {_PRESSURES}"
            raise ValueError(msg)
        if self.tan_alpha >= self.rheology.mu_inf:
            msg = (
                f"alpha_deg={self.alpha_deg} is out of range: tan(alpha)={self.tan_alpha:.4g} "
                f"must be below mu_inf={self.rheology.mu_inf:.4g} (no dense flow above it)"
            )
            raise ValueError(msg)

    @property
    def tan_alpha(self) -> float:
        return math.tan(math.radians(self.alpha_deg))

    @property
    def g_normal(self) -> float:
        """g' = g cos(alpha) (units of g)."""
        return math.cos(math.radians(self.alpha_deg))

    @property
    def speed_factor(self) -> float:
        """sqrt(phi cos(alpha) / N): u = I * speed_factor * G(h)."""
        return math.sqrt(self.phi * self.g_normal / self.n_eff)

    def inertial_number(self, h: ArrayLike, w: ArrayLike) -> NDArray[np.float64]:
        """I(h, |u|) of the steady layer of thickness h and mean speed w (inf at h = 0, w > 0)."""
        g = shape_function(h, self.pressure) * self.speed_factor
        w = np.abs(np.asarray(w, dtype=float))
        with np.errstate(divide="ignore", invalid="ignore"):
            i = np.where(g > 0.0, w / np.where(g > 0.0, g, 1.0), np.where(w > 0.0, np.inf, 0.0))
        return i

    def basal_friction(self, h: ArrayLike, w: ArrayLike) -> NDArray[np.float64]:
        r"""mu_b(h, |u|) = min(mu_d(h) + mu_I(I) - mu_I(0), mu_inf) (dimensionless)."""
        rh = self.rheology
        i = self.inertial_number(h, w)
        exc = np.where(
            np.isfinite(i),
            rh.excess(np.where(np.isfinite(i), i, 1.0)),
            rh.law.mu_max - rh.law.mu_min,
        )
        return np.minimum(rh.mu_d(h) + exc, rh.mu_inf)

    def basal_friction_dw(self, h: ArrayLike, w: ArrayLike) -> NDArray[np.float64]:
        """d mu_b / d|u| (0 where the cap mu_inf holds or h = 0)."""
        rh = self.rheology
        g = shape_function(h, self.pressure) * self.speed_factor
        w = np.abs(np.asarray(w, dtype=float))
        gs = np.where(g > 0.0, g, 1.0)
        i = w / gs
        capped = (rh.mu_d(h) + rh.excess(i)) >= rh.mu_inf
        d = rh.law.dmu_di(i) / gs
        return np.where((g > 0.0) & ~capped, d, 0.0)

    def steady_speed(self, h: ArrayLike, mu: float | None = None) -> NDArray[np.float64]:
        """Mean speed of the steady uniform layer of thickness h at stress ratio ``mu``.

        ``mu`` defaults to tan(alpha). 0 where mu <= mu_d(h) (no steady flow).
        """
        m = self.tan_alpha if mu is None else float(mu)
        rh = self.rheology
        if m >= rh.mu_inf:
            msg = f"mu={m:.6g} is at or above mu_inf={rh.mu_inf:.6g}: no dense steady flow"
            raise ValueError(msg)
        i = rh.inverse_excess(m - rh.mu_d(h))
        return i * self.speed_factor * shape_function(h, self.pressure)

    def interface_stress_ratio(
        self, h: ArrayLike, mu_b: ArrayLike, bed_slope: ArrayLike
    ) -> NDArray[np.float64]:
        r""":math:`\mu_i = (h\mu_b + \tan\beta_b)/(h + 1)`, tan(beta_b) = tan(alpha) - db/dx."""
        hh = np.maximum(np.asarray(h, dtype=float), 0.0)
        return (hh * np.asarray(mu_b) + np.asarray(bed_slope)) / (hh + 1.0)

    def exchange_rate(
        self, h: ArrayLike, mu_b: ArrayLike, bed_slope: ArrayLike
    ) -> NDArray[np.float64]:
        r"""E = V_e h/(h+1) (mu_i - mu_d(h)) (d per sqrt(d/g)); > 0 erodes the bed.

        mu_i is :meth:`interface_stress_ratio` (``exchange="stress"``) or the bed
        slope tan(beta_b) (``exchange="slope"``).
        """
        hh = np.maximum(np.asarray(h, dtype=float), 0.0)
        if self.exchange == "slope":
            mu_i = np.asarray(bed_slope, dtype=float)
        else:
            mu_i = self.interface_stress_ratio(hh, mu_b, bed_slope)
        return self.erosion_speed * hh / (hh + 1.0) * (mu_i - self.rheology.mu_d(hh))

    def bed_fails(self, b: ArrayLike, bed_slope: ArrayLike) -> NDArray[np.bool_]:
        """A bare static bed fails where its slope exceeds mu_s(b) (solid state ends at mu_s)."""
        bb = np.asarray(b, dtype=float)
        return (bb > 0.0) & (np.asarray(bed_slope) > self.rheology.mu_s_of(bb))
