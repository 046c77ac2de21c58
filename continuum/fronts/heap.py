r"""Scenario 3: a heap filled by a point feed (issue 13; docs/fronts_three_layer.md).

A flow of thickness ``h_in`` and speed ``u_in`` enters at x = 0 onto a bare rigid base,
horizontal or gently inclined at alpha (tan(alpha) below mu_d: nothing flows on the bare
base for long). The grains deposit and build a heap whose downslope flank grows; its
static slope is another place where the seed's interface angle (liquid turns solid at
mu_d) can be tested, with ``ejection`` on or off.

Measured from the bed b of each snapshot (:func:`heap_slope`): the least-squares slope
of b over the flank downstream of its crest where 0.2 b_max <= b <= 0.8 b_max (fixed
fractions of the measured height, not of an expected slope), reported as the thin-layer
stress ratio tan(alpha) - db/dx, its atan, and the geometric angle alpha + atan(-db/dx).

Units: d, sqrt(g d), sqrt(d/g).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from continuum.fronts.gas import GasClosures
from continuum.fronts.interface import GrainExchange
from continuum.fronts.measure import measure_front
from continuum.fronts.model import FrontModel, FrontRheology
from continuum.fronts.scenarios import ScenarioResult
from continuum.fronts.scheme import Boundaries, Grid, SchemeOptions, solve
from continuum.fronts.three_layer import solve_three_layer

Array = NDArray[np.float64]


def heap_slope(x: Array, b: Array, alpha_deg: float) -> tuple[float, int]:
    """(tan(alpha) - db/dx on the downslope flank, number of cells fitted); NaN if < 3."""
    if b.size == 0 or float(np.max(b)) <= 0.0:
        return math.nan, 0
    top = float(np.max(b))
    crest = int(np.argmax(b))
    sel = np.arange(crest, b.size)
    sel = sel[(b[sel] >= 0.2 * top) & (b[sel] <= 0.8 * top)]
    if sel.size < 3:
        return math.nan, int(sel.size)
    dbdx = float(np.polyfit(x[sel], b[sel], 1)[0])
    return math.tan(math.radians(alpha_deg)) - dbdx, int(sel.size)


def heap_fill(
    rheology: FrontRheology,
    *,
    alpha_deg: float = 0.0,
    h_in: float = 1.0,
    u_in: float = 1.0,
    erosion_speed: float = 1.0,
    length: float = 150.0,
    cells: int = 300,
    t_end: float = 400.0,
    options: SchemeOptions | None = None,
    n_snapshots: int = 41,
    progress: Callable[[float, float], None] | None = None,
    ejection: GasClosures | None = None,
    interface: GrainExchange | None = None,
) -> ScenarioResult:
    """Scenario 3: fill a heap from a point feed at x = 0 (module docstring).

    ``alpha_deg`` in [0, atan(mu_d)) (the base must hold the deposit); ``h_in`` (d) and
    ``u_in`` (sqrt(g d)) > 0 set the fed flux h_in u_in. ``ejection`` / ``interface`` as
    in :func:`continuum.fronts.scenarios.erodible_front`.
    """
    mu_d = rheology.law.mu_min
    if not (math.isfinite(alpha_deg) and 0.0 <= math.tan(math.radians(alpha_deg)) < mu_d):
        msg = (
            f"alpha_deg={alpha_deg!r} is out of range: the heap's base must lie in "
            f"[0, atan(mu_d) = {math.degrees(math.atan(mu_d)):.4g}) degrees"
        )
        raise ValueError(msg)
    for name, value in (("h_in", h_in), ("u_in", u_in)):
        if not (math.isfinite(value) and value > 0.0):
            msg = f"{name}={value!r} is out of range: {name} must be finite and > 0"
            raise ValueError(msg)
    if interface is not None and ejection is None:
        msg = "interface closures need ejection: give ejection=GasClosures(...) too"
        raise ValueError(msg)
    model = FrontModel(rheology, alpha_deg, erosion_speed=erosion_speed)
    grid = Grid(length, cells)
    z = np.zeros(cells)
    bc = Boundaries(left="inflow", right="outflow", h_in=h_in, u_in=u_in)
    common = {"boundaries": bc, "options": options, "n_snapshots": n_snapshots}
    if ejection is None:
        run = solve(model, grid, z, z, z, t_end, progress=progress, **common)  # type: ignore[arg-type]
    else:
        run = solve_three_layer(
            model,
            grid,
            z,
            z,
            z,
            t_end,
            gas=ejection,
            interface=interface,
            progress=progress,
            **common,  # type: ignore[arg-type]
        )
    series = np.array([heap_slope(run.x, run.b[k], alpha_deg)[0] for k in range(run.times.size)])
    tan_last, n_cells = heap_slope(run.x, run.b[-1], alpha_deg)
    q = run.times.size - 1 - run.times.size // 4

    def deg(t: float) -> float:
        return math.degrees(math.atan(t)) if math.isfinite(t) else math.nan

    drift = abs(deg(series[-1]) - deg(series[q])) if run.times.size > 1 else math.nan
    geom = (
        alpha_deg + math.degrees(math.atan(tan_last - math.tan(math.radians(alpha_deg))))
        if math.isfinite(tan_last)
        else math.nan
    )
    setup: dict[str, float | str] = {
        "alpha_deg": alpha_deg,
        "h_in": h_in,
        "u_in": u_in,
        "length": length,
        "cells": cells,
        "t_end": t_end,
        "dx": grid.dx,
        "erosion_speed": erosion_speed,
        "heap_slope_tan": tan_last,
        "heap_slope_deg": deg(tan_last),
        "heap_slope_geometric_deg": geom,
        "heap_slope_cells": float(n_cells),
        "heap_slope_drift_deg": drift,
        "heap_height": float(np.max(run.b[-1])),
    }
    if ejection is not None:
        setup["ejection"] = "on"
        setup["interface"] = "today" if interface is None else "grain"
        setup["ejection_speed"] = ejection.ejection_speed
        setup["mu_g"] = ejection.mu_g
    if interface is not None:
        setup["interface_factor"] = float(interface.factor)
        setup["erosion_bound"] = "on" if interface.momentum_bound else "off"
        setup["deposition"] = interface.deposition
    meas = measure_front(run)
    return ScenarioResult("heap", model, run, meas, None, math.nan, setup, run.status, run.message)
