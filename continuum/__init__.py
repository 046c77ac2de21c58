"""Continuum granular flows with the single-grain rheology (Andreotti 2007, EPL 79, 34001).

The middle floor of granflow: numpy, scipy, FiPy and :mod:`core_grain` only.

* :mod:`continuum.laws`: mu(I) laws, thickness laws, the grain-derived law, fits;
* :mod:`continuum.material`: the grains' diameter, density, packing fraction and gravity;
* :mod:`continuum.flows`: steady and transient inclined plane and plane shear;
* :mod:`continuum.fronts`: avalanche fronts on rigid and erodible beds.

Every public name of the three subpackages and of :mod:`continuum.material` is
re-exported here (lazily). See docs/api.md for one example of each.
"""

from __future__ import annotations

from core_grain._lazy import lazy_exports

_MATERIAL = ("Material", "GLASS_BEADS", "JOP_GLASS_BEADS", "EXPONENTIAL_ILLUSTRATIVE")


def _names() -> dict[str, str]:
    from continuum import flows, fronts, laws

    where = {name: ".material" for name in _MATERIAL}
    for sub, pkg in ((".laws", laws), (".flows", flows), (".fronts", fronts)):
        where.update(dict.fromkeys(pkg.__all__, sub))
    return where


_WHERE = _names()

__all__ = sorted(_WHERE)

__getattr__, __dir__ = lazy_exports(__name__, _WHERE)
