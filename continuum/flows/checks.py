"""Argument checks shared by the steady flows (incline, plane shear).

Each check returns the value as a float (or the grid as an array) and raises
``ValueError`` with a message that names the argument, its value and its range.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["check_alpha", "check_grid", "check_n_eff", "check_positive"]


def check_alpha(alpha_deg: float) -> float:
    """A slope in degrees, finite and in (0, 90)."""
    a = float(alpha_deg)
    if not (math.isfinite(a) and 0.0 < a < 90.0):
        msg = f"alpha_deg={alpha_deg!r} is out of range: alpha_deg must lie in (0, 90)"
        raise ValueError(msg)
    return a


def check_positive(name: str, value: float, unit: str) -> float:
    """A finite quantity > 0; ``unit`` is quoted in the message."""
    x = float(value)
    if not (math.isfinite(x) and x > 0.0):
        msg = f"{name}={value!r} is out of range: {name} must be finite and > 0 ({unit})"
        raise ValueError(msg)
    return x


def check_n_eff(n_eff: float) -> float:
    """The effective number N of the quasi-local inertial number, finite and >= 1."""
    n = float(n_eff)
    if not (math.isfinite(n) and n >= 1.0):
        msg = f"n_eff={n_eff!r} is out of range: n_eff must be finite and >= 1"
        raise ValueError(msg)
    return n


def check_grid(z: ArrayLike | None, top: float, n_points: int, name: str) -> NDArray[np.float64]:
    """A strictly increasing grid inside [0, top] (m); default: n_points uniform points.

    ``name`` names ``top`` in the message ("h", "gap"). Points within 1e-12 top
    outside the interval are accepted and clipped onto it.
    """
    if z is None:
        if int(n_points) != n_points or n_points < 2:
            msg = f"n_points={n_points!r} is out of range: n_points must be an integer >= 2"
            raise ValueError(msg)
        return np.linspace(0.0, top, int(n_points))
    zz = np.asarray(z, dtype=float).ravel()
    if zz.size < 1 or np.any(~np.isfinite(zz)):
        msg = "z must be a non-empty array of finite heights (m)"
        raise ValueError(msg)
    if np.any(np.diff(zz) <= 0.0):
        msg = "z must be strictly increasing"
        raise ValueError(msg)
    tol = 1e-12 * top
    if zz[0] < -tol or zz[-1] > top + tol:
        msg = f"z must lie in [0, {name}={top!r}] (m); got [{zz[0]!r}, {zz[-1]!r}]"
        raise ValueError(msg)
    return np.clip(zz, 0.0, top)
