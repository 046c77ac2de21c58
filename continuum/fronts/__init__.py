"""Avalanche fronts: a depth-averaged flowing layer over a rigid or erodible bed.

The front slopes are selected at mu_d and mu_inf of the single grain (Andreotti 2007,
EPL 79, 34001). Scenarios: :func:`rigid_front` (feed or release on a rigid incline,
compared with the :func:`travelling_wave` of the same model) and :func:`erodible_front`
(a front on an erodible pile) -> :class:`ScenarioResult`. The rheology of a front is a
:class:`FrontRheology`, built from the grain by :func:`params_from_grain`, and the
model it drives is a :class:`FrontModel`; the scheme's
options are :class:`SchemeOptions`; :func:`measure_front` measures a run (its window
means: :class:`WindowSlopes`); :func:`steady_front` is the closed-form steady front of any
law. The three-layer model (docs/fronts_three_layer.md) takes the gas closures
:class:`GasClosures` (derived defaults: :func:`gas_closures`) and the grain interface
:class:`GrainExchange` as ``ejection=`` and ``interface=`` of :func:`erodible_front` and
:func:`heap_fill` (a heap filled from a point feed); its deposition may use the single
grain's trapping time, :class:`TrapTime` (:func:`load_trap_time`).
"""

from __future__ import annotations

from core_grain._lazy import lazy_exports

_WHERE = {
    "FrontRheology": ".model",
    "FrontModel": ".model",
    "params_from_grain": ".model",
    "rigid_front": ".scenarios",
    "erodible_front": ".scenarios",
    "ScenarioResult": ".scenarios",
    "SchemeOptions": ".scheme",
    "measure_front": ".measure",
    "FrontMeasurement": ".measure",
    "travelling_wave": ".wave",
    "TravellingWave": ".wave",
    "steady_front": ".wave",
    "SteadyFront": ".wave",
    "heap_fill": ".heap",
    "GasClosures": ".gas",
    "gas_closures": ".gas",
    "GrainExchange": ".interface",
    "TrapTime": ".trapping",
    "load_trap_time": ".trapping",
    "WindowSlopes": ".measure",
}

__all__ = sorted(_WHERE)

__getattr__, __dir__ = lazy_exports(__name__, _WHERE)
