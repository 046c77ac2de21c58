r"""Material of a granular continuum: grain size and density, packing, gravity (SI units).

The bulk density is :math:`\rho = \phi\,\rho_p`. The defaults are 0.5 mm glass
beads (d = 0.5 mm, rho_p = 2500 kg/m^3, phi = 0.6) under Earth gravity, the
material of the inclined-plane experiments the seed compares with
(Andreotti 2007, EPL 79, 34001, fig. 5; GDR MiDi 2004).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any

from continuum.laws.rheology import ExponentialLaw, JopLaw
from core_grain.params import check_finite as _finite


@dataclass(frozen=True)
class Material:
    """Validated, immutable granular material (SI units).

    Parameters
    ----------
    d : float
        Grain diameter (m), in (0, 1].
    rho_p : float
        Grain (solid) density (kg/m^3), in (0, 1e5].
    phi : float
        Solid volume fraction (dimensionless), in (0, 1).
    g : float
        Gravitational acceleration (m/s^2), in [0, 1e3]. Zero is allowed for
        gravity-free plane shear; the inclined plane needs g > 0.

    Raises
    ------
    ValueError
        If a parameter is not a finite number in its range; the message names
        the parameter and the range.
    """

    d: float = 5e-4
    rho_p: float = 2500.0
    phi: float = 0.6
    g: float = 9.81

    def __post_init__(self) -> None:
        checks = {
            "d": (lambda x: 0.0 < x <= 1.0, "(0, 1] m"),
            "rho_p": (lambda x: 0.0 < x <= 1e5, "(0, 1e5] kg/m^3"),
            "phi": (lambda x: 0.0 < x < 1.0, "(0, 1)"),
            "g": (lambda x: 0.0 <= x <= 1e3, "[0, 1e3] m/s^2"),
        }
        for name, (ok, text) in checks.items():
            x = _finite(name, getattr(self, name))
            if not ok(x):
                msg = f"{name}={x} is out of range: {name} must lie in {text}"
                raise ValueError(msg)
            object.__setattr__(self, name, x)

    @property
    def rho(self) -> float:
        """Bulk density phi * rho_p (kg/m^3)."""
        return self.phi * self.rho_p

    @property
    def velocity_scale(self) -> float:
        """sqrt(g d) (m/s), the unit of the dimensionless velocities u / sqrt(g d)."""
        return math.sqrt(self.g * self.d)

    def as_dict(self) -> dict[str, float]:
        return {fl.name: getattr(self, fl.name) for fl in fields(self)}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Material:
        """Build from a mapping; unknown keys are an error."""
        known = {fl.name for fl in fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            msg = f"unknown material parameter(s) {unknown}; allowed: {sorted(known)}"
            raise ValueError(msg)
        return cls(**data)


GLASS_BEADS = Material()
"""0.5 mm glass beads, the default material."""


JOP_GLASS_BEADS = JopLaw(
    mu_s=math.tan(math.radians(20.9)), mu_2=math.tan(math.radians(32.76)), i0=0.279
)
"""Jop law for glass beads (Jop, Forterre & Pouliquen 2006, Nature 441, 727):
mu_s = tan(20.9 deg), mu_2 = tan(32.76 deg), I_0 = 0.279. The default law."""

EXPONENTIAL_ILLUSTRATIVE = ExponentialLaw(mu_d=0.38, dmu=0.26, i_d=0.3)
"""The seed's eq. (6) with illustrative values mu_d = 0.38, dmu = 0.26, I_d = 0.3
(not a fit; for examples until the grain model supplies them)."""
