r"""Thickness dependence of the flow thresholds on an inclined plane: mu_s(h) and mu_d(h).

A layer of thickness h at rest on a rough incline starts to flow only above
:math:`\tan\theta_{start}(h) = \mu_s(h)`; a flowing layer stops below
:math:`\tan\theta_{stop}(h) = \mu_d(h)`. The seed (Andreotti 2007, EPL 79, 34001,
fig. 6a and "Non-local effects") predicts :math:`\mu_d(h) = \kappa\,\mu_s(h)` with
the ratio :math:`\kappa = \mu_d / \mu_s` of the single-grain model. Experiments give
one of the two curves:

* ``curve="start"``: the data are :math:`\theta_{start}(h)`, so
  :math:`\mu_s(h) = \tan\theta(h)` and :math:`\mu_d(h) = \kappa \tan\theta(h)`;
* ``curve="stop"``: the data are :math:`\theta_{stop}(h)` (the usual
  :math:`h_{stop}(\theta)` measurement), so :math:`\mu_d(h) = \tan\theta(h)` and
  :math:`\mu_s(h) = \tan\theta(h) / \kappa`.

Three forms of the measured curve :math:`\tan\theta(h)`:

* :class:`ForterrePouliquen` (Forterre & Pouliquen 2003, J. Fluid Mech. 486, 21;
  Jop, Forterre & Pouliquen 2005, J. Fluid Mech. 541, 167):

  .. math:: \tan\theta(h) = \tan\theta_1 + \frac{\tan\theta_2 - \tan\theta_1}{1 + h/L}

* :class:`PouliquenExponential` (Pouliquen 1999, Phys. Fluids 11, 542):

  .. math:: \tan\theta(h) = \tan\theta_1 + (\tan\theta_2 - \tan\theta_1)\,e^{-h/(A d)},
     \qquad h_{stop}(\theta) = A d \ln\frac{\tan\theta_2 - \tan\theta_1}
     {\tan\theta - \tan\theta_1}

* :class:`TabulatedThickness`: measured (h, theta) pairs, interpolated by a
  monotone cubic (PCHIP) in tan(theta), held constant outside the data.

:class:`NoThickness` keeps the law's own threshold at every thickness.

The inverse curves ``h_start(alpha_deg)`` and ``h_stop(alpha_deg)`` are in metres:
0 where every layer flows (tan(alpha) at or above the thin-layer limit),
``inf`` where no layer does (at or below the thick-layer limit).
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Literal, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.interpolate import PchipInterpolator

from continuum.laws.rheology import FrictionLaw

CurveKind = Literal["start", "stop"]
_CURVES = ("start", "stop")


def _angle(name: str, value: float) -> float:
    x = float(value)
    if not (math.isfinite(x) and 0.0 < x < 90.0):
        msg = f"{name}={value!r} is out of range: {name} must lie in (0, 90) degrees"
        raise ValueError(msg)
    return x


def _check_common(obj: Any) -> None:
    curve = obj.curve
    if curve not in _CURVES:
        msg = f"curve={curve!r} is not valid: curve must be 'start' or 'stop'"
        raise ValueError(msg)
    kappa = float(obj.kappa)
    if not (math.isfinite(kappa) and 0.0 < kappa <= 1.0):
        msg = f"kappa={obj.kappa!r} is out of range: kappa must lie in (0, 1]"
        raise ValueError(msg)
    object.__setattr__(obj, "kappa", kappa)


def _thickness_array(h: ArrayLike) -> NDArray[np.float64]:
    arr = np.asarray(h, dtype=float)
    if np.any(~np.isfinite(arr)) or np.any(arr < 0.0):
        msg = "h must be finite and >= 0 (m)"
        raise ValueError(msg)
    return arr


def _tan_alpha(alpha_deg: ArrayLike) -> NDArray[np.float64]:
    a = np.asarray(alpha_deg, dtype=float)
    if np.any(~np.isfinite(a)) or np.any(a <= 0.0) or np.any(a >= 90.0):
        msg = f"alpha_deg={alpha_deg!r} is out of range: alpha_deg must lie in (0, 90)"
        raise ValueError(msg)
    return np.tan(np.radians(a))


@runtime_checkable
class ThicknessLaw(Protocol):
    """Interface of a thickness law: thresholds in h (m) and their inverses."""

    kappa: float

    def mu_s(self, h: ArrayLike) -> NDArray[np.float64]: ...

    def mu_d(self, h: ArrayLike) -> NDArray[np.float64]: ...

    def h_start(self, alpha_deg: ArrayLike) -> NDArray[np.float64]: ...

    def h_stop(self, alpha_deg: ArrayLike) -> NDArray[np.float64]: ...


class _Curve:
    """Start/stop bookkeeping shared by the measured-curve laws.

    Subclasses provide ``tan_theta(h)`` (the measured curve, decreasing in h) and
    ``_h_of_tan(t)`` (its inverse, 0 above the thin limit, inf below the thick one).
    """

    curve: str
    kappa: float

    def tan_theta(self, h: ArrayLike) -> NDArray[np.float64]:
        raise NotImplementedError

    def _h_of_tan(self, t: NDArray[np.float64]) -> NDArray[np.float64]:
        raise NotImplementedError

    def mu_s(self, h: ArrayLike) -> NDArray[np.float64]:
        """Static friction mu_s(h) of a layer of thickness h (m), dimensionless."""
        t = self.tan_theta(h)
        return t if self.curve == "start" else t / self.kappa

    def mu_d(self, h: ArrayLike) -> NDArray[np.float64]:
        """Dynamic friction mu_d(h) = kappa mu_s(h), dimensionless."""
        t = self.tan_theta(h)
        return t if self.curve == "stop" else self.kappa * t

    def _tan_thick(self) -> float:
        # tan(theta_1), the thick-layer limit of both closed forms; TabulatedThickness overrides
        return float(self.tan_1)  # type: ignore[attr-defined]

    @property
    def mu_d_thick(self) -> float:
        """The thick-layer limit of mu_d(h), h -> infinity (dimensionless)."""
        t = self._tan_thick()
        return t if self.curve == "stop" else self.kappa * t

    def h_start(self, alpha_deg: ArrayLike) -> NDArray[np.float64]:
        """Thickest layer that stays at rest at slope alpha (m): mu_s(h_start) = tan(alpha)."""
        t = _tan_alpha(alpha_deg)
        return self._h_of_tan(t if self.curve == "start" else self.kappa * t)

    def h_stop(self, alpha_deg: ArrayLike) -> NDArray[np.float64]:
        """Thickness where a flowing layer stops at slope alpha (m): mu_d(h_stop) = tan(alpha)."""
        t = _tan_alpha(alpha_deg)
        return self._h_of_tan(t if self.curve == "stop" else t / self.kappa)


@dataclass(frozen=True)
class ForterrePouliquen(_Curve):
    r"""Forterre–Pouliquen curve :math:`\tan\theta_1 + (\tan\theta_2-\tan\theta_1)/(1+h/L)`.

    Inverse: :math:`h(\theta) = L(\tan\theta_2 - \tan\theta)/(\tan\theta - \tan\theta_1)`.

    Parameters
    ----------
    theta_1_deg : float
        Thick-layer limit of the curve (degrees), in (0, theta_2_deg).
    theta_2_deg : float
        Thin-layer limit h -> 0 (degrees), in (theta_1_deg, 90).
    length : float
        Length scale L (m), > 0.
    curve : {"stop", "start"}
        Which threshold the data describe (module docstring).
    kappa : float
        mu_d(h) / mu_s(h), in (0, 1]; 1 means no hysteresis.

    References
    ----------
    Forterre & Pouliquen 2003, J. Fluid Mech. 486, 21; Jop, Forterre & Pouliquen
    2005, J. Fluid Mech. 541, 167.
    """

    theta_1_deg: float
    theta_2_deg: float
    length: float
    curve: CurveKind = "stop"
    kappa: float = 1.0

    def __post_init__(self) -> None:
        _check_angles_and_length(self)
        _check_common(self)

    @property
    def tan_1(self) -> float:
        return math.tan(math.radians(self.theta_1_deg))

    @property
    def tan_2(self) -> float:
        return math.tan(math.radians(self.theta_2_deg))

    def tan_theta(self, h: ArrayLike) -> NDArray[np.float64]:
        """The measured curve tan(theta(h)) for h in metres."""
        hh = _thickness_array(h)
        return self.tan_1 + (self.tan_2 - self.tan_1) / (1.0 + hh / self.length)

    def _h_of_tan(self, t: NDArray[np.float64]) -> NDArray[np.float64]:
        t1, t2 = self.tan_1, self.tan_2
        inside = (t > t1) & (t < t2)
        safe = np.where(inside, t, 0.5 * (t1 + t2))
        out = self.length * (t2 - safe) / (safe - t1)
        return np.where(inside, out, np.where(t >= t2, 0.0, np.inf))


@dataclass(frozen=True)
class PouliquenExponential(_Curve):
    r"""Pouliquen (1999) curve :math:`\tan\theta_1 + (\tan\theta_2-\tan\theta_1)e^{-h/L}`.

    Pouliquen writes the length as :math:`L = A d` (A dimensionless, d the grain
    diameter); build it that way with :meth:`from_a`. Inverse:
    :math:`h(\theta) = L \ln[(\tan\theta_2-\tan\theta_1)/(\tan\theta-\tan\theta_1)]`.

    Parameters
    ----------
    theta_1_deg, theta_2_deg : float
        Thick- and thin-layer limits (degrees), 0 < theta_1 < theta_2 < 90.
    length : float
        Decay length L = A d (m), > 0.
    curve : {"stop", "start"}
        Which threshold the data describe.
    kappa : float
        mu_d(h) / mu_s(h), in (0, 1].

    References
    ----------
    Pouliquen 1999, "Scaling laws in granular flows down rough inclined planes",
    Phys. Fluids 11, 542.
    """

    theta_1_deg: float
    theta_2_deg: float
    length: float
    curve: CurveKind = "stop"
    kappa: float = 1.0

    def __post_init__(self) -> None:
        _check_angles_and_length(self)
        _check_common(self)

    @classmethod
    def from_a(
        cls,
        theta_1_deg: float,
        theta_2_deg: float,
        a: float,
        d: float,
        curve: CurveKind = "stop",
        kappa: float = 1.0,
    ) -> PouliquenExponential:
        """Build with Pouliquen's L = A d (A dimensionless, d in m)."""
        for name, value in (("a", a), ("d", d)):
            if not (math.isfinite(float(value)) and float(value) > 0.0):
                msg = f"{name}={value!r} is out of range: {name} must be finite and > 0"
                raise ValueError(msg)
        return cls(theta_1_deg, theta_2_deg, float(a) * float(d), curve, kappa)

    @property
    def tan_1(self) -> float:
        return math.tan(math.radians(self.theta_1_deg))

    @property
    def tan_2(self) -> float:
        return math.tan(math.radians(self.theta_2_deg))

    def tan_theta(self, h: ArrayLike) -> NDArray[np.float64]:
        """The measured curve tan(theta(h)) for h in metres."""
        hh = _thickness_array(h)
        return self.tan_1 + (self.tan_2 - self.tan_1) * np.exp(-hh / self.length)

    def _h_of_tan(self, t: NDArray[np.float64]) -> NDArray[np.float64]:
        t1, t2 = self.tan_1, self.tan_2
        inside = (t > t1) & (t < t2)
        safe = np.where(inside, t, 0.5 * (t1 + t2))
        out = self.length * np.log((t2 - t1) / (safe - t1))
        return np.where(inside, out, np.where(t >= t2, 0.0, np.inf))


def _check_angles_and_length(obj: ForterrePouliquen | PouliquenExponential) -> None:
    t1 = _angle("theta_1_deg", obj.theta_1_deg)
    t2 = _angle("theta_2_deg", obj.theta_2_deg)
    if not t1 < t2:
        msg = f"theta_2_deg={t2} is out of range: theta_2_deg must lie in (theta_1_deg={t1}, 90)"
        raise ValueError(msg)
    length = float(obj.length)
    if not (math.isfinite(length) and length > 0.0):
        msg = f"length={obj.length!r} is out of range: length must be finite and > 0 (m)"
        raise ValueError(msg)
    object.__setattr__(obj, "theta_1_deg", t1)
    object.__setattr__(obj, "theta_2_deg", t2)
    object.__setattr__(obj, "length", length)


@dataclass(frozen=True)
class TabulatedThickness(_Curve):
    """Measured (h, theta) pairs, monotone cubic (PCHIP) interpolation of tan(theta) in h.

    Outside the data tan(theta) is held at its end values, so ``h_stop`` (or
    ``h_start``) is 0 at or above the thinnest layer's threshold and ``inf`` at or
    below the thickest one's. The inverse is computed on the interpolant itself
    (bisection inside the bracketing data interval), so it is its exact inverse.

    Parameters
    ----------
    h : sequence of float
        Thicknesses (m), >= 0, strictly increasing, at least 2 points.
    theta_deg : sequence of float
        Threshold angles (degrees), in (0, 90), strictly decreasing with h.
    curve : {"stop", "start"}
        Which threshold the data describe.
    kappa : float
        mu_d(h) / mu_s(h), in (0, 1].
    """

    h: tuple[float, ...]
    theta_deg: tuple[float, ...]
    curve: CurveKind = "stop"
    kappa: float = 1.0
    _interp: PchipInterpolator = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        h = np.asarray(self.h, dtype=float).ravel()
        th = np.asarray(self.theta_deg, dtype=float).ravel()
        if h.size != th.size or h.size < 2:
            msg = f"h and theta_deg must have the same length >= 2 (got {h.size} and {th.size})"
            raise ValueError(msg)
        if np.any(~np.isfinite(h)) or np.any(h < 0.0) or np.any(np.diff(h) <= 0.0):
            msg = "h must be finite, >= 0 (m) and strictly increasing"
            raise ValueError(msg)
        if np.any(~np.isfinite(th)) or np.any(th <= 0.0) or np.any(th >= 90.0):
            msg = "theta_deg must lie in (0, 90) degrees"
            raise ValueError(msg)
        if np.any(np.diff(th) >= 0.0):
            msg = "theta_deg must decrease strictly with h (thicker layers are less stable)"
            raise ValueError(msg)
        _check_common(self)
        object.__setattr__(self, "h", tuple(h.tolist()))
        object.__setattr__(self, "theta_deg", tuple(th.tolist()))
        object.__setattr__(self, "_interp", PchipInterpolator(h, np.tan(np.radians(th))))

    @classmethod
    def from_csv(
        cls, path: str | Path, curve: CurveKind = "stop", kappa: float = 1.0
    ) -> TabulatedThickness:
        """Read a CSV with header columns ``h`` (m) and ``theta_deg`` ('#' lines skipped).

        Every error (not UTF-8 text, a missing column, a cell that is not a finite
        number, values out of range) is a ValueError naming the file (and the line).
        """
        try:
            with Path(path).open(newline="", encoding="utf-8-sig") as fh:
                lines = list(enumerate(fh, start=1))
        except UnicodeDecodeError as exc:
            msg = f"{path}: not a UTF-8 text file (byte {exc.start}: {exc.reason}); expected a CSV"
            raise ValueError(msg) from None
        rows = [(n, t) for n, t in lines if t.strip() and not t.lstrip().startswith("#")]
        reader = csv.DictReader([t for _, t in rows])
        cols = reader.fieldnames or []
        if "h" not in cols or "theta_deg" not in cols:
            msg = f"{path}: thickness data need columns 'h' (m) and 'theta_deg'; found {cols}"
            raise ValueError(msg)
        hs, ths = [], []
        for k, row in enumerate(reader, start=1):
            line = rows[k][0] if k < len(rows) else "?"
            try:
                h, th = float(row["h"]), float(row["theta_deg"])
            except (TypeError, ValueError):
                msg = f"{path}, line {line}: h={row['h']!r}, theta_deg={row['theta_deg']!r} "
                msg += "must be numbers"
                raise ValueError(msg) from None
            if not (math.isfinite(h) and math.isfinite(th)):
                msg = f"{path}, line {line}: h={h!r}, theta_deg={th!r} must be finite"
                raise ValueError(msg)
            hs.append(h)
            ths.append(th)
        order = np.argsort(hs)
        try:
            return cls(tuple(np.asarray(hs)[order]), tuple(np.asarray(ths)[order]), curve, kappa)
        except ValueError as exc:
            raise ValueError(f"{path}: {exc}") from None

    def _tan_thick(self) -> float:
        return math.tan(math.radians(self.theta_deg[-1]))

    def tan_theta(self, h: ArrayLike) -> NDArray[np.float64]:
        """Interpolated tan(theta(h)) for h in metres (constant outside the data)."""
        hh = _thickness_array(h)
        lo, hi = self.h[0], self.h[-1]
        return np.asarray(self._interp(np.clip(hh, lo, hi)), dtype=float)

    def _h_of_tan(self, t: NDArray[np.float64]) -> NDArray[np.float64]:
        hn = np.asarray(self.h)
        tn = np.tan(np.radians(np.asarray(self.theta_deg)))  # decreasing
        tt = np.atleast_1d(t).astype(float)
        out = np.empty_like(tt)
        thin, thick = tn[0], tn[-1]
        out[tt >= thin] = 0.0
        out[tt <= thick] = np.inf
        inside = (tt < thin) & (tt > thick)
        if np.any(inside):
            ti = tt[inside]
            # interval k with tn[k] >= t > tn[k+1]; searchsorted on the increasing -tn
            k = np.clip(np.searchsorted(-tn, -ti, side="left") - 1, 0, hn.size - 2)
            a, b = hn[k].copy(), hn[k + 1].copy()
            for _ in range(64):  # PCHIP is monotone on each interval: bisection converges
                mid = 0.5 * (a + b)
                above = self._interp(mid) > ti
                a = np.where(above, mid, a)
                b = np.where(above, b, mid)
            out[inside] = 0.5 * (a + b)
        return out.reshape(np.shape(t))


@dataclass(frozen=True)
class NoThickness:
    """No thickness dependence: mu_d(h) = mu_d0 and mu_s(h) = mu_d0 / kappa for every h.

    Parameters
    ----------
    kappa : float
        mu_d / mu_s, in (0, 1]; 1 means no hysteresis.
    mu_d0 : float or None
        The constant dynamic friction; ``None`` means "the law's own threshold",
        filled in by :func:`bind_thickness`.
    """

    kappa: float = 1.0
    mu_d0: float | None = None

    def __post_init__(self) -> None:
        kappa = float(self.kappa)
        if not (math.isfinite(kappa) and 0.0 < kappa <= 1.0):
            msg = f"kappa={self.kappa!r} is out of range: kappa must lie in (0, 1]"
            raise ValueError(msg)
        object.__setattr__(self, "kappa", kappa)
        if self.mu_d0 is not None:
            m = float(self.mu_d0)
            if not (math.isfinite(m) and m >= 0.0):
                msg = f"mu_d0={self.mu_d0!r} is out of range: mu_d0 must be finite and >= 0"
                raise ValueError(msg)
            object.__setattr__(self, "mu_d0", m)

    def _mu0(self) -> float:
        if self.mu_d0 is None:
            msg = "NoThickness has no mu_d0: bind it to a law first (bind_thickness)"
            raise ValueError(msg)
        return self.mu_d0

    def mu_d(self, h: ArrayLike) -> NDArray[np.float64]:
        return np.full(np.shape(_thickness_array(h)), self._mu0())

    def mu_s(self, h: ArrayLike) -> NDArray[np.float64]:
        return self.mu_d(h) / self.kappa

    def h_start(self, alpha_deg: ArrayLike) -> NDArray[np.float64]:
        t = _tan_alpha(alpha_deg)
        return np.where(t > self._mu0() / self.kappa, 0.0, np.inf)

    def h_stop(self, alpha_deg: ArrayLike) -> NDArray[np.float64]:
        t = _tan_alpha(alpha_deg)
        return np.where(t > self._mu0(), 0.0, np.inf)


AnyThickness = ForterrePouliquen | PouliquenExponential | TabulatedThickness | NoThickness


def bind_thickness(thickness: AnyThickness | None, law: FrictionLaw) -> AnyThickness:
    """Fill in the law's threshold where the thickness law defers to it.

    ``None`` and ``NoThickness(mu_d0=None)`` become ``NoThickness`` with
    ``mu_d0 = law.mu_min``; other laws are returned unchanged.
    """
    if thickness is None:
        return NoThickness(kappa=1.0, mu_d0=law.mu_min)
    if isinstance(thickness, NoThickness) and thickness.mu_d0 is None:
        return replace(thickness, mu_d0=law.mu_min)
    if not isinstance(thickness, ThicknessLaw):
        msg = f"thickness={thickness!r} is not a thickness law"
        raise ValueError(msg)
    return thickness


ThicknessModel = Literal["arrest", "threshold"]
THICKNESS_MODELS: tuple[str, ...] = ("arrest", "threshold")


def check_thickness_model(model: str) -> ThicknessModel:
    """The thickness model, checked: "arrest" (the default) or "threshold"."""
    if model not in THICKNESS_MODELS:
        msg = f"thickness_model={model!r} is not valid: use 'arrest' or 'threshold'"
        raise ValueError(msg)
    return model  # type: ignore[return-value]


def layer_thresholds_of(
    law: FrictionLaw, thickness: AnyThickness | None, h: float, model: ThicknessModel
) -> tuple[float, float, FrictionLaw | None]:
    r"""(mu_s(h), mu_d(h), the law a flowing layer obeys) for a layer of thickness h (m).

    Two ways for the thickness law to act (docs/continuum.md, "Thickness laws"):

    * ``"arrest"`` (the default): the thickness law decides where a *flowing state
      exists*, not how it flows. A flowing layer stops when
      :math:`\tan\alpha \le \mu_d(h)`, a layer at rest starts when
      :math:`\tan\alpha > \mu_s(h)` (seed, "Non-local effects" i, with
      :math:`\mu_d = \kappa\mu_s`), and while it flows the grains obey the bulk law:
      the law with its threshold set to the thick-layer limit :math:`\mu_d(\infty)`
      of the curve (``mu_d_thick``: tan theta_1 of the Forterre–Pouliquen curve, the
      Jop law's mu_s for the glass beads). A uniform layer then keeps the
      Forterre–Pouliquen flow rule, Fr finite down to h_stop (Forterre & Pouliquen
      2003), and shears in depth as the DEM chute flows do near arrest. The arrest is
      a layer-scale closure: the grain model does not derive it.
    * ``"threshold"``: the law's threshold is replaced by mu_d(h) for the whole layer
      (:func:`law_at_thickness`); Fr then vanishes at h_stop.

    The law is ``None`` when the threshold (mu_d(h), or mu_d(infinity)) leaves it no
    flowing branch.
    """
    th = bind_thickness(thickness, law)
    mu_s_h, mu_d_h = float(th.mu_s(h)), float(th.mu_d(h))
    if check_thickness_model(model) == "threshold" or isinstance(th, NoThickness):
        return mu_s_h, mu_d_h, law_at_thickness(law, th, h)
    bulk = _with_threshold_or_none(law, th.mu_d_thick)
    if bulk is None:
        return mu_s_h, mu_d_h, None
    return max(mu_s_h, bulk.mu_min), max(mu_d_h, bulk.mu_min), bulk


def _with_threshold_or_none(law: FrictionLaw, mu_d: float) -> FrictionLaw | None:
    try:
        return law.with_threshold(mu_d)
    except ValueError:
        return None


def law_at_thickness(law: FrictionLaw, thickness: AnyThickness, h: float) -> FrictionLaw | None:
    """The law with its threshold replaced by mu_d(h); ``None`` if no flowing branch is left.

    For the exponential law mu_d becomes mu_d(h); for the Jop law its mu_s does
    (seed, "Non-local effects"). ``None`` is returned when mu_d(h) is at or above
    what the law allows (e.g. mu_d(h) >= mu_2 for the Jop law).
    """
    mu_d = float(bind_thickness(thickness, law).mu_d(h))
    if isinstance(thickness, NoThickness) and thickness.mu_d0 is None:
        return law
    try:
        return law.with_threshold(mu_d)
    except ValueError:
        return None
