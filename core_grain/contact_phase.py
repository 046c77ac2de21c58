r"""The contact phases' shared vocabulary: their names, their end, their equations of motion.

The seed's eq. (2) (Andreotti 2007, EPL 79, 34001) on r = 1, in the state
s = (theta, theta_dot, Omega, int cos(theta) dt), time in sqrt(d/g'):

* rolling without sliding, Omega = 2 theta_dot:
  (1 + 4j) theta_ddot = sin(theta) + mu cos(theta)   (:func:`rhs_roll`);
* sliding with slip sign sigma, N = cos(theta) - mu sin(theta) - theta_dot^2:
  theta_ddot = -sigma f N + sin(theta) + mu cos(theta), Omega_dot = sigma f N / (2j)
  (:func:`rhs_slide`).

The integrators of a phase, :mod:`core_grain.rolling` (DOP853), and
:mod:`core_grain.rolling_exact` and :mod:`core_grain.sliding_exact` (closed forms),
import these from here.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from scipy.integrate import OdeSolution

ROLL, SLIDE = "roll", "slide"


@dataclass(frozen=True)
class PhaseEnd:
    """End of a contact phase: time, state (theta, w, omega, int cos), reason."""

    t: float
    theta: float
    w: float
    omega: float
    y_integral: float | None  # None: on demand from sol.height_integral()
    reason: str  # "takeoff" | "hollow_fwd" | "hollow_back" | "slip" | "stick" | "t_end"
    sol: OdeSolution | None
    t0: float


def rhs_roll(mu: float, j: float) -> Callable[[float, Sequence[float]], list[float]]:
    """Right-hand side of rolling without sliding: (1 + 4j) theta_ddot = sin + mu cos."""
    k = 1.0 / (1.0 + 4.0 * j)

    def rhs(_t, s):
        th, w = s[0], s[1]
        a = k * (math.sin(th) + mu * math.cos(th))
        return [w, a, 2.0 * a, math.cos(th)]

    return rhs


def rhs_slide(
    mu: float, f: float, j: float, sigma: float
) -> Callable[[float, Sequence[float]], list[float]]:
    """Right-hand side of Coulomb sliding with slip sign sigma (f = 0: frictionless)."""

    def rhs(_t, s):
        th, w = s[0], s[1]
        c, sn = math.cos(th), math.sin(th)
        n = c - mu * sn - w * w
        tt = -sigma * f * n
        return [w, tt + sn + mu * c, -tt / (2.0 * j), c]

    return rhs
