r"""Constitutive laws mu(I) for dense granular flow.

Two laws share one interface (:class:`FrictionLaw`):

* :class:`ExponentialLaw`, the seed's eq. (6) (Andreotti 2007, EPL 79, 34001):

  .. math:: \mu(I) = \mu_d + \delta\mu \, \exp(-I_d / I)

* :class:`JopLaw`, Jop, Forterre & Pouliquen (2006, Nature 441, 727):

  .. math:: \mu(I) = \mu_s + \frac{\mu_2 - \mu_s}{I_0 / I + 1}

All quantities are dimensionless. I is the inertial number, see
:func:`inertial_number` for its quasi-local form.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray


def _positive(name: str, value: float, *, allow_zero: bool = False) -> float:
    x = float(value)
    ok = math.isfinite(x) and (x >= 0.0 if allow_zero else x > 0.0)
    if not ok:
        rng = "[0, inf)" if allow_zero else "(0, inf)"
        msg = f"{name}={value!r} is out of range: {name} must be finite and in {rng}"
        raise ValueError(msg)
    return x


def inertial_number(
    gamma_dot: ArrayLike, pressure: ArrayLike, d: float, rho_p: float, n_eff: float = 1.0
) -> NDArray[np.float64]:
    r"""Quasi-local inertial number (seed, abstract and last section).

    .. math:: I = \dot\gamma\, d \sqrt{\mathcal{N} \rho_p / P}

    Parameters
    ----------
    gamma_dot : array_like
        Shear rate (1/s).
    pressure : array_like
        Pressure P (Pa), > 0.
    d : float
        Grain diameter (m).
    rho_p : float
        Grain density (kg/m^3).
    n_eff : float
        Effective number of grains moving coherently, N >= 1 (N = 1: local).
    """
    _positive("d", d)
    _positive("rho_p", rho_p)
    if not (math.isfinite(n_eff) and n_eff >= 1.0):
        msg = f"n_eff={n_eff!r} is out of range: n_eff must be finite and >= 1"
        raise ValueError(msg)
    p = np.asarray(pressure, dtype=float)
    if np.any(~np.isfinite(p)) or np.any(p <= 0.0):
        msg = "pressure must be finite and > 0 everywhere"
        raise ValueError(msg)
    return np.asarray(gamma_dot, dtype=float) * d * np.sqrt(n_eff * rho_p / p)


@runtime_checkable
class FrictionLaw(Protocol):
    """Interface of a friction law mu(I) (dimensionless)."""

    @property
    def mu_min(self) -> float:
        """Friction at I -> 0+ (flow threshold)."""

    @property
    def mu_max(self) -> float:
        """Supremum of mu(I) over I > 0: no dense steady flow above it."""

    def mu(self, i: ArrayLike) -> NDArray[np.float64]: ...

    def dmu_di(self, i: ArrayLike) -> NDArray[np.float64]: ...

    def inverse(self, mu: ArrayLike) -> NDArray[np.float64]:
        """I(mu): 0 for mu <= mu_min; ValueError for mu >= mu_max."""

    def with_threshold(self, mu_threshold: float) -> FrictionLaw:
        """Same law with its threshold friction (mu_d or mu_s) replaced."""


def _check_below_max(law: FrictionLaw, mu: NDArray[np.float64]) -> None:
    if np.any(~np.isfinite(mu)):
        msg = "mu must be finite"
        raise ValueError(msg)
    if np.any(mu >= law.mu_max):
        msg = (
            f"mu={float(np.max(mu)):.6g} is at or above the law's maximum "
            f"mu_max={law.mu_max:.6g}: no dense steady flow exists (accelerating)"
        )
        raise ValueError(msg)


@dataclass(frozen=True)
class ExponentialLaw:
    r"""The seed's law, eq. (6): :math:`\mu(I) = \mu_d + \delta\mu\,e^{-I_d/I}`.

    Parameters
    ----------
    mu_d : float
        Dynamic friction, the limit I -> 0 (dimensionless), >= 0.
    dmu : float
        Friction increase at I -> infinity (dimensionless), > 0.
    i_d : float
        Inertial-number scale I_d (dimensionless), > 0.
    """

    mu_d: float
    dmu: float
    i_d: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "mu_d", _positive("mu_d", self.mu_d, allow_zero=True))
        object.__setattr__(self, "dmu", _positive("dmu", self.dmu))
        object.__setattr__(self, "i_d", _positive("i_d", self.i_d))

    @property
    def mu_min(self) -> float:
        return self.mu_d

    @property
    def mu_max(self) -> float:
        return self.mu_d + self.dmu

    def mu(self, i: ArrayLike) -> NDArray[np.float64]:
        i = np.asarray(i, dtype=float)
        with np.errstate(divide="ignore", over="ignore"):
            x = np.where(i > 0.0, np.exp(-self.i_d / np.where(i > 0.0, i, 1.0)), 0.0)
        return self.mu_d + self.dmu * x

    def dmu_di(self, i: ArrayLike) -> NDArray[np.float64]:
        i = np.asarray(i, dtype=float)
        safe = np.where(i > 0.0, i, 1.0)
        # x = I_d / I; the derivative dmu x^2 e^{-x} / I_d vanishes as x -> inf, so cap x
        # (e^{-700} x^2 is below 1e-298) instead of letting x^2 or I^-2 overflow.
        with np.errstate(over="ignore"):
            x = self.i_d / safe
        x = np.minimum(x, 700.0)
        out = self.dmu / self.i_d * x**2 * np.exp(-x)
        return np.where((i > 0.0) & (x < 700.0), out, 0.0)

    def inverse(self, mu: ArrayLike) -> NDArray[np.float64]:
        m = np.asarray(mu, dtype=float)
        _check_below_max(self, m)
        x = np.clip((m - self.mu_d) / self.dmu, 0.0, 1.0)
        with np.errstate(divide="ignore"):
            out = np.where(x > 0.0, self.i_d / np.log(1.0 / np.where(x > 0.0, x, 0.5)), 0.0)
        return out

    def with_threshold(self, mu_threshold: float) -> ExponentialLaw:
        return replace(self, mu_d=mu_threshold)


@dataclass(frozen=True)
class JopLaw:
    r"""Jop–Forterre–Pouliquen law: :math:`\mu_s + (\mu_2-\mu_s)/(I_0/I + 1)`.

    Parameters
    ----------
    mu_s : float
        Friction at I -> 0 (dimensionless), >= 0.
    mu_2 : float
        Friction at I -> infinity (dimensionless), > mu_s.
    i0 : float
        Inertial-number scale I_0 (dimensionless), > 0.
    """

    mu_s: float
    mu_2: float
    i0: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "mu_s", _positive("mu_s", self.mu_s, allow_zero=True))
        object.__setattr__(self, "i0", _positive("i0", self.i0))
        mu_2 = float(self.mu_2)
        if not (math.isfinite(mu_2) and mu_2 > self.mu_s):
            msg = f"mu_2={self.mu_2!r} is out of range: mu_2 must be finite and > mu_s={self.mu_s}"
            raise ValueError(msg)
        object.__setattr__(self, "mu_2", mu_2)

    @property
    def mu_min(self) -> float:
        return self.mu_s

    @property
    def mu_max(self) -> float:
        return self.mu_2

    def mu(self, i: ArrayLike) -> NDArray[np.float64]:
        i = np.clip(np.asarray(i, dtype=float), 0.0, None)
        return self.mu_s + (self.mu_2 - self.mu_s) * i / (self.i0 + i)

    def dmu_di(self, i: ArrayLike) -> NDArray[np.float64]:
        i = np.clip(np.asarray(i, dtype=float), 0.0, None)
        return (self.mu_2 - self.mu_s) * self.i0 / (self.i0 + i) ** 2

    def inverse(self, mu: ArrayLike) -> NDArray[np.float64]:
        m = np.asarray(mu, dtype=float)
        _check_below_max(self, m)
        x = np.clip(m - self.mu_s, 0.0, None)
        return self.i0 * x / (self.mu_2 - self.mu_s - x)

    def with_threshold(self, mu_threshold: float) -> JopLaw:
        return replace(self, mu_s=mu_threshold)
