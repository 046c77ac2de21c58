"""Depth-resolved flows with a mu(I) law: the inclined plane and plane shear.

The stress ratio is mu(I) with the seed's modified pressure P = rho g (h - z + d)
cos(alpha) (Andreotti 2007, EPL 79, 34001) or the hydrostatic one.

* steady incline: :func:`solve_incline` -> :class:`InclineResult`,
  :func:`incline_closed_form`, :func:`threshold_curves` (h_stop, h_start),
  :func:`flow_rule` (Froude number against h / h_stop);
* steady plane shear: :func:`solve_shear` -> :class:`ShearResult`,
  :func:`band_thickness_curve`;
* transients (backward Euler in time, FiPy in depth): :func:`solve_incline_transient`,
  :func:`solve_shear_transient` -> :class:`TransientResult`, with
  :class:`TransientOptions` and a slope history :class:`SlopeRamp`.
"""

from __future__ import annotations

from core_grain._lazy import lazy_exports

_WHERE = {
    "solve_incline": ".incline",
    "InclineResult": ".incline",
    "incline_closed_form": ".incline",
    "threshold_curves": ".incline",
    "ThresholdCurves": ".incline",
    "flow_rule": ".incline",
    "FlowRule": ".incline",
    "solve_shear": ".shear",
    "ShearResult": ".shear",
    "band_thickness_curve": ".shear",
    "BandCurve": ".shear",
    "solve_incline_transient": ".transient",
    "solve_shear_transient": ".transient",
    "TransientOptions": ".transient",
    "TransientResult": ".transient",
    "SlopeRamp": ".transient",
}

__all__ = sorted(_WHERE)

__getattr__, __dir__ = lazy_exports(__name__, _WHERE)
