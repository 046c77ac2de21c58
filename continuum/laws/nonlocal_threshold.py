r"""Local threshold profiles: mu_s and mu_d depending on the distance to a boundary.

The seed (Andreotti 2007, EPL 79, 34001, "Non-local effects" i) says that the
thickness effect "can be integrated into eq. (6) through a dependence of the
parameter mu_s with the distance to the boundary", with mu_d proportional to mu_s.
A threshold profile gives, at height z in a layer of thickness h (m),

.. math::
    \mu_s(z) = \mu_s(\zeta), \qquad \mu_d(z) = \kappa\,\mu_s(\zeta),

where zeta (m) is the distance to the rough base (``boundaries="base"``,
:math:`\zeta = z`) or to the nearest of the base and the free surface
(``boundaries="walls"``, :math:`\zeta = \min(z, h - z)`). The mu(I) law at z is the
law with its threshold (mu_d of eq. (6), mu_s of the Jop law) replaced by
mu_d(z) (:func:`local_inertial_number`).

**Arrest and start criteria.** In a steady uniform layer the stresses follow from
statics alone and :math:`\tau/P = \tan\alpha` at every depth (modified pressure,
physics-notes.md). With a local law, grains shear wherever
:math:`\tan\alpha > \mu_d(z)` and are at rest elsewhere, so a static base below a
flowing layer is an admissible steady state. A flowing layer therefore stops only
when *no depth can flow*,

.. math:: \tan\alpha \le \min_{0\le z\le h}\mu_d(z),

which for a steady layer is the same as "the mean flux vanishes" (u >= 0 and
u > 0 above any flowing depth). A layer at rest starts when some depth fails,
:math:`\tan\alpha > \min_z \mu_s(z)`. The weakest depth is the free surface for
``"base"`` (:math:`\zeta = h`) and mid-depth for ``"walls"`` (:math:`\zeta = h/2`),
because mu_s(zeta) decreases with zeta. Hence

.. math::
    \tan\theta_{stop}(h) = \kappa\,\mu_s(h) \;(\text{base}),\qquad
    \tan\theta_{stop}(h) = \kappa\,\mu_s(h/2) \;(\text{walls}).

Two profiles:

* :class:`ExponentialThreshold`, the decay length lambda a free parameter:
  :math:`\mu_s(\zeta) = \mu_{s,\infty} + \delta\mu_s\,e^{-\zeta/\lambda}`. An
  exponential is the simplest screening of a boundary perturbation of the potential
  landscape over a fixed number of grain layers; with the criterion above it gives,
  for ``"base"``, exactly Pouliquen's (1999) exponential stop curve
  :math:`h_{stop} = \lambda\ln[\kappa\delta\mu_s/(\tan\alpha - \kappa\mu_{s,\infty})]`,
  i.e. A = lambda / d. lambda = 0 is the uniform threshold mu_s_inf.
* :class:`CalibratedThreshold`, calibrated on a measured stop (or start) curve
  (Forterre–Pouliquen, Pouliquen 1999 or tabulated; continuum.laws.thickness):
  by the criterion above the calibration is explicit,
  :math:`\mu_d(\zeta) = \tan\theta_{stop}(\zeta)` for ``"base"`` and
  :math:`\tan\theta_{stop}(2\zeta)` for ``"walls"``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import brentq

from continuum.laws.rheology import ExponentialLaw, FrictionLaw, JopLaw
from continuum.laws.thickness import ForterrePouliquen, PouliquenExponential, TabulatedThickness

Boundaries = Literal["base", "walls"]
_BOUNDARIES = ("base", "walls")

__all__ = [
    "Boundaries",
    "CalibratedThreshold",
    "ExponentialThreshold",
    "PointwiseThresholdLaw",
    "ThresholdProfile",
    "local_inertial_number",
]


def _check_boundaries(value: str) -> None:
    if value not in _BOUNDARIES:
        msg = f"boundaries={value!r} is not valid: boundaries must be 'base' or 'walls'"
        raise ValueError(msg)


def _tan(alpha_deg: ArrayLike) -> NDArray[np.float64]:
    a = np.asarray(alpha_deg, dtype=float)
    if np.any(~np.isfinite(a)) or np.any(a <= 0.0) or np.any(a >= 90.0):
        msg = f"alpha_deg={alpha_deg!r} is out of range: alpha_deg must lie in (0, 90)"
        raise ValueError(msg)
    return np.tan(np.radians(a))


def boundary_distance(z: ArrayLike, h: float, boundaries: Boundaries) -> NDArray[np.float64]:
    """Distance zeta (m) of height z (m) to the base, or to the nearest of base and surface."""
    zz = np.clip(np.asarray(z, dtype=float), 0.0, h)
    return zz if boundaries == "base" else np.minimum(zz, h - zz)


@runtime_checkable
class ThresholdProfile(Protocol):
    """Interface of a local threshold profile (module docstring)."""

    kappa: float
    boundaries: str

    def mu_s_of_distance(self, zeta: ArrayLike) -> NDArray[np.float64]: ...

    def mu_d_of_distance(self, zeta: ArrayLike) -> NDArray[np.float64]: ...

    def mu_s(self, z: ArrayLike, h: float) -> NDArray[np.float64]: ...

    def mu_d(self, z: ArrayLike, h: float) -> NDArray[np.float64]: ...

    def layer_mu_s(self, h: float) -> float: ...

    def layer_mu_d(self, h: float) -> float: ...

    def interfaces(self, h: float, tan_alpha: float) -> NDArray[np.float64]: ...

    def h_stop(self, alpha_deg: ArrayLike) -> NDArray[np.float64]: ...

    def h_start(self, alpha_deg: ArrayLike) -> NDArray[np.float64]: ...


class _Profile:
    """Shared geometry of the profiles: z -> zeta, the weakest depth, the interfaces."""

    kappa: float
    boundaries: str

    def mu_s_of_distance(self, zeta: ArrayLike) -> NDArray[np.float64]:
        raise NotImplementedError

    def mu_d_of_distance(self, zeta: ArrayLike) -> NDArray[np.float64]:
        raise NotImplementedError

    def mu_s(self, z: ArrayLike, h: float) -> NDArray[np.float64]:
        """Static friction at height z (m) in a layer of thickness h (m)."""
        return self.mu_s_of_distance(boundary_distance(z, h, self.boundaries))  # type: ignore[arg-type]

    def mu_d(self, z: ArrayLike, h: float) -> NDArray[np.float64]:
        """Dynamic friction kappa mu_s at height z (m) in a layer of thickness h (m)."""
        return self.mu_d_of_distance(boundary_distance(z, h, self.boundaries))  # type: ignore[arg-type]

    def weakest_distance(self, h: float) -> float:
        """Distance of the weakest depth: h (base) or h / 2 (walls), m."""
        return float(h) if self.boundaries == "base" else 0.5 * float(h)

    def layer_mu_d(self, h: float) -> float:
        """min over the layer of mu_d(z): a flowing layer stops at tan(alpha) <= this."""
        return float(self.mu_d_of_distance(self.weakest_distance(h)))

    def layer_mu_s(self, h: float) -> float:
        """min over the layer of mu_s(z): a layer at rest starts at tan(alpha) > this."""
        return float(self.mu_s_of_distance(self.weakest_distance(h)))

    def interfaces(self, h: float, tan_alpha: float) -> NDArray[np.float64]:
        """Heights (m) inside (0, h) where mu_d(z) = tan(alpha): the static/flowing interfaces.

        mu_d(zeta) is non-increasing, so there is at most one root per half (Brent,
        xtol 1e-15 h); for ``"walls"`` the mid-depth kink z = h/2 is returned too.
        """
        h = float(h)
        zmax = self.weakest_distance(h)
        out: list[float] = []

        def g(zeta: float) -> float:
            return float(self.mu_d_of_distance(zeta)) - tan_alpha

        if g(0.0) > 0.0 > g(zmax):
            zc = brentq(g, 0.0, zmax, xtol=1e-15 * h, rtol=4.0 * np.finfo(float).eps)
            out.append(zc)
            if self.boundaries == "walls":
                out.append(h - zc)
        if self.boundaries == "walls":
            out.append(0.5 * h)
        return np.unique(np.asarray(out, dtype=float))


@dataclass(frozen=True)
class ExponentialThreshold(_Profile):
    r"""Threshold decaying away from the boundary over a free length lambda.

    .. math::
        \mu_s(\zeta) = \mu_{s,\infty} + \delta\mu_s\,e^{-\zeta/\lambda},\qquad
        \mu_d(\zeta) = \kappa\,\mu_s(\zeta).

    For ``"base"`` the layer's stop curve is Pouliquen's (1999) exponential,
    :math:`h_{stop}(\alpha) = \lambda\ln[\kappa\delta\mu_s/(\tan\alpha -
    \kappa\mu_{s,\infty})]` (twice that for ``"walls"``), and h_start the same with
    kappa = 1 on tan(alpha).

    Parameters
    ----------
    mu_s_inf : float
        Static friction far from the boundaries (dimensionless), >= 0.
    dmu_s : float
        Excess static friction at the boundary (dimensionless), >= 0.
    decay_length : float
        lambda (m), >= 0; 0 gives the uniform threshold mu_s_inf (the boundary
        value is then a set of measure zero and is dropped). Build it in grain
        diameters with :meth:`from_diameters`.
    kappa : float
        mu_d / mu_s, in (0, 1] (seed, fig. 6a).
    boundaries : {"base", "walls"}
        Distance to the base only, or to the nearest of base and free surface.

    References
    ----------
    Andreotti 2007, EPL 79, 34001, "Non-local effects"; Pouliquen 1999, Phys.
    Fluids 11, 542 (the exponential h_stop curve).
    """

    mu_s_inf: float
    dmu_s: float
    decay_length: float
    kappa: float = 1.0
    boundaries: Boundaries = "base"

    def __post_init__(self) -> None:
        for name in ("mu_s_inf", "dmu_s", "decay_length"):
            x = float(getattr(self, name))
            if not (math.isfinite(x) and x >= 0.0):
                value = getattr(self, name)
                msg = f"{name}={value!r} is out of range: {name} must be finite and >= 0"
                raise ValueError(msg)
            object.__setattr__(self, name, x)
        k = float(self.kappa)
        if not (math.isfinite(k) and 0.0 < k <= 1.0):
            msg = f"kappa={self.kappa!r} is out of range: kappa must lie in (0, 1]"
            raise ValueError(msg)
        object.__setattr__(self, "kappa", k)
        _check_boundaries(self.boundaries)

    @classmethod
    def from_diameters(
        cls,
        mu_s_inf: float,
        dmu_s: float,
        decay_in_d: float,
        d: float,
        kappa: float = 1.0,
        boundaries: Boundaries = "base",
    ) -> ExponentialThreshold:
        """Build with lambda = decay_in_d * d (decay_in_d in grain diameters, d in m)."""
        if not (math.isfinite(float(d)) and float(d) > 0.0):
            msg = f"d={d!r} is out of range: d must be finite and > 0 (m)"
            raise ValueError(msg)
        if not (math.isfinite(float(decay_in_d)) and float(decay_in_d) >= 0.0):
            msg = f"decay_length={decay_in_d!r} is out of range: it must be finite and >= 0 (d)"
            raise ValueError(msg)
        return cls(mu_s_inf, dmu_s, float(decay_in_d) * float(d), kappa, boundaries)

    def mu_s_of_distance(self, zeta: ArrayLike) -> NDArray[np.float64]:
        """mu_s at distance zeta (m) from the boundary, dimensionless."""
        zz = np.asarray(zeta, dtype=float)
        if self.decay_length == 0.0:
            return np.full(zz.shape, self.mu_s_inf)
        return self.mu_s_inf + self.dmu_s * np.exp(-zz / self.decay_length)

    def mu_d_of_distance(self, zeta: ArrayLike) -> NDArray[np.float64]:
        """mu_d = kappa mu_s at distance zeta (m), dimensionless."""
        return self.kappa * self.mu_s_of_distance(zeta)

    def _h_of_threshold(self, t: NDArray[np.float64]) -> NDArray[np.float64]:
        # mu_s(h_w) = t with h_w the weakest distance; inf below mu_s_inf, 0 above mu_s(0)
        lo, hi = self.mu_s_inf, self.mu_s_inf + self.dmu_s
        inside = (t > lo) & (t < hi)
        safe = np.where(inside, t, 0.5 * (lo + hi) if hi > lo else lo + 1.0)
        with np.errstate(divide="ignore", invalid="ignore"):
            zeta = self.decay_length * np.log(self.dmu_s / (safe - lo))
        zeta = np.where(inside, zeta, np.where(t >= hi, 0.0, np.inf))
        zeta = np.where((t > lo) & (self.decay_length == 0.0), 0.0, zeta)
        return zeta if self.boundaries == "base" else 2.0 * zeta

    def h_stop(self, alpha_deg: ArrayLike) -> NDArray[np.float64]:
        """Thickness (m) below which a flowing layer stops: kappa mu_s(weakest) = tan(alpha)."""
        return self._h_of_threshold(_tan(alpha_deg) / self.kappa)

    def h_start(self, alpha_deg: ArrayLike) -> NDArray[np.float64]:
        """Thickness (m) above which a layer at rest starts: mu_s(weakest) = tan(alpha)."""
        return self._h_of_threshold(_tan(alpha_deg))


MeasuredCurve = ForterrePouliquen | PouliquenExponential | TabulatedThickness


@dataclass(frozen=True)
class CalibratedThreshold(_Profile):
    r"""Threshold profile calibrated so that the layer reproduces a measured curve.

    By the arrest criterion (module docstring) a layer of thickness h stops at
    :math:`\tan\alpha = \mu_d(\zeta_w(h))`, zeta_w = h (base) or h/2 (walls). The
    profile reproducing the curve's :math:`\mu_d(h)` and :math:`\mu_s(h)`
    (continuum.laws.thickness, with its kappa and its "stop"/"start" kind) is
    therefore

    .. math::
        \mu_d(\zeta) = \mu_d^{curve}(c\,\zeta),\qquad
        \mu_s(\zeta) = \mu_s^{curve}(c\,\zeta),\qquad c = 1\ (\text{base}),\ 2\ (\text{walls}).

    For the Forterre–Pouliquen stop curve this is
    :math:`\mu_d(\zeta) = \tan\theta_1 + (\tan\theta_2 - \tan\theta_1)/(1 + c\zeta/L)`:
    an algebraic, not exponential, decay.

    Parameters
    ----------
    curve : ForterrePouliquen, PouliquenExponential or TabulatedThickness
        The measured threshold curve (lengths in m).
    boundaries : {"base", "walls"}

    References
    ----------
    Forterre & Pouliquen 2003, J. Fluid Mech. 486, 21; Pouliquen 1999, Phys.
    Fluids 11, 542.
    """

    curve: MeasuredCurve
    boundaries: Boundaries = "base"

    def __post_init__(self) -> None:
        if not isinstance(
            self.curve, ForterrePouliquen | PouliquenExponential | TabulatedThickness
        ):
            msg = f"curve={self.curve!r} is not a measured thickness curve"
            raise ValueError(msg)
        _check_boundaries(self.boundaries)

    @property
    def kappa(self) -> float:  # type: ignore[override]
        return self.curve.kappa

    def _scale(self) -> float:
        return 1.0 if self.boundaries == "base" else 2.0

    def mu_s_of_distance(self, zeta: ArrayLike) -> NDArray[np.float64]:
        """mu_s at distance zeta (m): the curve's mu_s at thickness c zeta."""
        return self.curve.mu_s(self._scale() * np.clip(np.asarray(zeta, dtype=float), 0.0, None))

    def mu_d_of_distance(self, zeta: ArrayLike) -> NDArray[np.float64]:
        """mu_d at distance zeta (m): the curve's mu_d at thickness c zeta."""
        return self.curve.mu_d(self._scale() * np.clip(np.asarray(zeta, dtype=float), 0.0, None))

    def h_stop(self, alpha_deg: ArrayLike) -> NDArray[np.float64]:
        """The curve's h_stop(alpha) (m), which the criterion reproduces by construction."""
        return self.curve.h_stop(alpha_deg)

    def h_start(self, alpha_deg: ArrayLike) -> NDArray[np.float64]:
        """The curve's h_start(alpha) (m)."""
        return self.curve.h_start(alpha_deg)


AnyThreshold = ExponentialThreshold | CalibratedThreshold


def local_inertial_number(
    law: FrictionLaw, mu: ArrayLike, mu_threshold: ArrayLike
) -> NDArray[np.float64]:
    r"""I where the friction is mu and the law's threshold is mu_threshold (pointwise).

    Equal to ``law.with_threshold(m).inverse(mu)`` at each point, vectorised:

    * Jop law: :math:`I = I_0 (\mu - \mu_{thr})_+ / (\mu_2 - \mu)`;
    * eq. (6): :math:`I = I_d / \ln[\delta\mu / (\mu - \mu_{thr})]` for
      :math:`\mu > \mu_{thr}`, 0 otherwise.

    0 where mu <= mu_threshold (locally static). mu must lie below the law's
    mu_max at every point where it exceeds the threshold (ValueError otherwise).
    """
    m = np.asarray(mu, dtype=float)
    thr = np.asarray(mu_threshold, dtype=float)
    m, thr = np.broadcast_arrays(m, thr)
    if isinstance(law, JopLaw):
        x = np.clip(m - thr, 0.0, None)
        if np.any((x > 0.0) & (m >= law.mu_2)):
            msg = f"mu is at or above mu_2={law.mu_2:.6g}: no dense steady flow (accelerating)"
            raise ValueError(msg)
        return law.i0 * x / np.where(x > 0.0, law.mu_2 - m, 1.0)
    if isinstance(law, ExponentialLaw):
        x = (m - thr) / law.dmu
        if np.any(x >= 1.0):
            msg = "mu is at or above mu_d + dmu: no dense steady flow (accelerating)"
            raise ValueError(msg)
        flowing = x > 0.0
        with np.errstate(divide="ignore"):
            return np.where(flowing, law.i_d / np.log(1.0 / np.where(flowing, x, 0.5)), 0.0)
    out = np.zeros(m.shape)  # any other law: one with_threshold per point
    for k in np.ndindex(m.shape):
        if m[k] > thr[k]:
            out[k] = float(law.with_threshold(float(thr[k])).inverse(m[k]))
    return out


@dataclass(frozen=True, eq=False)
class PointwiseThresholdLaw:
    r"""A mu(I) law whose threshold varies from point to point (fixed points, e.g. faces).

    .. math::
        \mu_k(I) = \mu_{thr,k} + (\mu_2 - \mu_{thr,k})\frac{I}{I_0 + I}\ (\text{Jop}),\qquad
        \mu_k(I) = \mu_{thr,k} + \delta\mu\,e^{-I_d/I}\ (\text{eq. (6)}),

    i.e. ``law.with_threshold(thresholds[k])`` at point k, vectorised for the transient
    column, which evaluates mu and dmu/dI on arrays of the points' shape. ``mu_min`` and
    ``mu_max`` are those of the weakest point (dimensionless).

    Parameters
    ----------
    law : JopLaw or ExponentialLaw
    thresholds : array
        mu_d at each point (dimensionless), e.g. ``profile.mu_d(z_faces, h)``.
    """

    law: JopLaw | ExponentialLaw
    thresholds: NDArray[np.float64]

    def __post_init__(self) -> None:
        if not isinstance(self.law, JopLaw | ExponentialLaw):
            msg = f"law={self.law!r} is not supported: use a JopLaw or an ExponentialLaw"
            raise ValueError(msg)
        thr = np.asarray(self.thresholds, dtype=float)
        if thr.size == 0 or np.any(~np.isfinite(thr)) or np.any(thr < 0.0):
            msg = "thresholds must be a non-empty array of finite values >= 0"
            raise ValueError(msg)
        object.__setattr__(self, "thresholds", thr)

    @property
    def mu_min(self) -> float:
        return float(np.min(self.thresholds))

    @property
    def mu_max(self) -> float:
        if isinstance(self.law, JopLaw):
            return self.law.mu_2
        return self.mu_min + self.law.dmu

    def mu(self, i: ArrayLike) -> NDArray[np.float64]:
        thr = self.thresholds
        if isinstance(self.law, JopLaw):
            ii = np.clip(np.asarray(i, dtype=float), 0.0, None)
            return thr + np.clip(self.law.mu_2 - thr, 0.0, None) * ii / (self.law.i0 + ii)
        return thr + (self.law.mu(i) - self.law.mu_d)

    def dmu_di(self, i: ArrayLike) -> NDArray[np.float64]:
        if isinstance(self.law, JopLaw):
            ii = np.clip(np.asarray(i, dtype=float), 0.0, None)
            gap = np.clip(self.law.mu_2 - self.thresholds, 0.0, None)
            return gap * self.law.i0 / (self.law.i0 + ii) ** 2
        return self.law.dmu_di(i) + 0.0 * self.thresholds

    def inverse(self, mu: ArrayLike) -> NDArray[np.float64]:
        return local_inertial_number(self.law, mu, self.thresholds)

    def with_threshold(self, mu_threshold: float) -> FrictionLaw:
        """The underlying law with one threshold for every point."""
        return self.law.with_threshold(mu_threshold)
