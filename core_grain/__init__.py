"""The single grain on a bumpy line (Andreotti 2007, EPL 79, 34001, eq. (2)).

The bottom floor of granflow: one grain of diameter d = 1 on a line of fixed grains,
driven by the stress ratio mu, with restitution e and Coulomb friction f. Velocities are
in units of d sqrt(P d / m), so the mean velocity is the seed's inertial number I.

Public API (imported lazily, so ``import core_grain`` costs nothing until a name is used):

* parameters: :class:`GrainParams`, :data:`J_SEED`;
* dynamics: :func:`simulate` (event-driven hybrid integrator) -> :class:`Trajectory`,
  :func:`push_state`, :func:`coarse_velocity`;
* steady states (fig. 2) as fixed points: :func:`find_orbit`, :class:`PeriodicOrbit`,
  :func:`equilibria`, :func:`branch4`, :func:`liquid_state`, :func:`branches`;
* transitions (fig. 3): :func:`transitions` -> :class:`Transitions`, :func:`find_mu_d`,
  :func:`find_mu_inf`, :func:`eq3_velocity`, :func:`transition_sweep`,
  :func:`triple_point`; the liquid search from several starts, :func:`find_liquid` ->
  :class:`LiquidFind`;
* effective friction (fig. 4): :func:`steady_curve`, :func:`transients`,
  :func:`collapse`; the gas: :func:`gas_run`, :func:`gas_sweep`, :func:`fit_mu_g`;
* line spacing (fig. 6a): :func:`spacing_sweep`, :func:`kappa_from_grain`.

See docs/api.md for one example of each.
"""

from __future__ import annotations

from core_grain._lazy import lazy_exports

_WHERE = {
    "GrainParams": ".params",
    "J_SEED": ".params",
    "simulate": ".integrator",
    "Trajectory": ".integrator",
    "coarse_velocity": ".observables",
    "CoarseVelocity": ".observables",
    "push_state": ".orbits",
    "find_orbit": ".orbits",
    "PeriodicOrbit": ".orbits",
    "NoPeriodicOrbitError": ".orbits",
    "equilibria": ".orbits",
    "branch4": ".orbits",
    "liquid_state": ".orbits",
    "LiquidState": ".orbits",
    "branches": ".sweeps",
    "transition_sweep": ".sweeps",
    "triple_point": ".sweeps",
    "find_liquid": ".liquid_search",
    "LiquidFind": ".liquid_search",
    "transitions": ".transition_points",
    "Transitions": ".transition_points",
    "find_mu_d": ".transition_points",
    "find_mu_inf": ".transition_points",
    "eq3_velocity": ".transition_points",
    "steady_curve": ".friction",
    "SteadyCurve": ".friction",
    "transients": ".friction",
    "Transient": ".friction",
    "collapse": ".friction",
    "Collapse": ".friction",
    "gas_run": ".gas",
    "GasRun": ".gas",
    "gas_sweep": ".gas",
    "GasSweep": ".gas",
    "fit_mu_g": ".gas",
    "spacing_sweep": ".spacing",
    "SpacingSweep": ".spacing",
    "kappa_from_grain": ".spacing",
}

__all__ = sorted(_WHERE)

__getattr__, __dir__ = lazy_exports(__name__, _WHERE)
