r"""Parameters of the single grain on a bumpy line (Andreotti 2007, EPL 79, 34001).

Symbols, in the rescaled units of the seed (lengths in grain diameters d, masses
in m, forces in P d^2; time unit sqrt(m / (P d)), velocity unit d sqrt(P d / m)):

========  =========  ==========================================================
name      symbol     meaning
========  =========  ==========================================================
``mu``    \mu        rescaled shear stress tau / P (tan(alpha) on an incline)
``e``     e          normal restitution coefficient, in [0, 1]
``f``     f          Coulomb contact friction coefficient, >= 0
``j``     j          moment of inertia I / (m d^2); the seed prints 1/20,
                     a solid sphere has 1/10, a disc 1/8
``lam``   \lambda    spacing of the line grains, in [1, 2); 1 = touching
``theta`` \theta     polar angle about the nearest line grain, from the vertical
``omega`` \Omega     spin of the moving grain
========  =========  ==========================================================
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from typing import Any

J_SEED = 1.0 / 20.0  # as printed in the seed; a solid sphere would be 1/10


def check_finite(name: str, value: float) -> float:
    """``float(value)``, or a ValueError naming ``name`` if it is not a finite number."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        msg = f"{name}={value!r} must be a real number"
        raise ValueError(msg) from None
    if not math.isfinite(x):
        msg = f"{name}={value!r} must be finite"
        raise ValueError(msg)
    return x


@dataclass(frozen=True)
class GrainParams:
    """Validated, immutable parameters of the single-grain model.

    Parameters
    ----------
    mu : float
        Rescaled shear stress tau / P (dimensionless), in [0, 10].
    e : float
        Normal restitution coefficient (dimensionless), in [0, 1].
    f : float
        Coulomb friction coefficient of the contacts (dimensionless), in [0, 10].
    j : float
        Moment of inertia in units of m d^2, in (0, 1]. Default 1/20 as printed
        in the seed; a solid sphere is 1/10.
    lam : float
        Spacing of the line grains in units of d, in [1, 2).

    Raises
    ------
    ValueError
        If a parameter is not a finite number in its valid range; the message
        names the parameter and the range.
    """

    mu: float = 0.3
    e: float = 0.0
    f: float = 0.0
    j: float = J_SEED
    lam: float = 1.0

    def __post_init__(self) -> None:
        ranges = {
            "mu": (0.0, 10.0, "[0, 10]"),
            "e": (0.0, 1.0, "[0, 1]"),
            "f": (0.0, 10.0, "[0, 10]"),
        }
        for name, (lo, hi, text) in ranges.items():
            x = check_finite(name, getattr(self, name))
            if not lo <= x <= hi:
                msg = f"{name}={x} is out of range: {name} must lie in {text}"
                raise ValueError(msg)
            object.__setattr__(self, name, x)
        j = check_finite("j", self.j)
        if not 0.0 < j <= 1.0:
            msg = f"j={j} is out of range: j must lie in (0, 1]"
            raise ValueError(msg)
        object.__setattr__(self, "j", j)
        lam = check_finite("lam", self.lam)
        if not 1.0 <= lam < 2.0:
            msg = f"lam={lam} is out of range: lam must lie in [1, 2)"
            raise ValueError(msg)
        object.__setattr__(self, "lam", lam)

    @property
    def theta_h(self) -> float:
        """Polar angle of the hollow about either neighbour, asin(lam / 2) (rad)."""
        return math.asin(self.lam / 2.0)

    @property
    def mu_s(self) -> float:
        """Static friction of the line, tan(theta_h) (seed fig. 1d)."""
        return math.tan(self.theta_h)

    def with_mu(self, mu: float) -> GrainParams:
        """A copy with another shear stress ``mu``."""
        return replace(self, mu=mu)

    def as_dict(self) -> dict[str, float]:
        return {fl.name: getattr(self, fl.name) for fl in fields(self)}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> GrainParams:
        """Build from a mapping; unknown keys are an error."""
        known = {fl.name for fl in fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            msg = f"unknown grain parameter(s) {unknown}; allowed: {sorted(known)}"
            raise ValueError(msg)
        return cls(**data)
