r"""The two front scenarios of docs/fronts.md (section 7), runnable from the API and the CLI.

1. :func:`rigid_front`: a uniform flow of thickness h_inf fed at x = 0 runs down a
   rigid rough incline (no bed, no exchange) and its front reaches a travelling
   wave (Pouliquen 1999, Phys. Fluids 11, 1956). Compared with the independent
   ODE solution of :mod:`continuum.fronts.wave`.
2. :func:`erodible_front`: a static layer of thickness H on the incline, at a
   slope mu_d < tan(alpha) < min(mu_s, mu_inf) (metastable: it stays at rest
   unless disturbed), is fed at the top or triggered by releasing a patch of
   its surface (Daerr & Douady 1999, Nature 399, 241). The avalanche erodes it
   and the free-surface and interface slopes at the front are measured.

Units: d, sqrt(g d), sqrt(d/g).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

import numpy as np

from continuum.fronts.gas import GasClosures
from continuum.fronts.interface import GrainExchange
from continuum.fronts.measure import FrontMeasurement, measure_front
from continuum.fronts.model import FrontModel, FrontRheology
from continuum.fronts.scheme import Boundaries, FrontRun, Grid, SchemeOptions, solve
from continuum.fronts.three_layer import gas_summary, solve_three_layer
from continuum.fronts.wave import TravellingWave, travelling_wave

Trigger = Literal["feed", "release"]


@dataclass(frozen=True)
class ScenarioResult:
    """A scenario run, its measurements and (rigid case) the travelling wave.

    ``shape_error`` is max abs(h_num - h_tw) / h_inf over the front (rigid case,
    NaN otherwise), both profiles aligned where h = h_inf / 2.
    """

    name: str
    model: FrontModel
    run: FrontRun
    measurement: FrontMeasurement
    wave: TravellingWave | None
    shape_error: float
    setup: dict[str, float | str]
    status: int
    message: str

    def summary(self) -> dict[str, object]:
        """JSON-ready summary (the CLI prints it)."""
        rh = self.model.rheology
        out: dict[str, object] = {"scenario": self.name, **self.setup}
        out.update(self.measurement.to_dict())
        out.update(
            {
                "mass_error": self.run.mass_error,
                "min_h": self.run.min_h,
                "steps": self.run.steps,
                "mu_d": rh.law.mu_min,
                "mu_inf": rh.mu_inf,
                "mu_s": float(rh.mu_s_of(np.array([1.0]))[0]),
                "atan_mu_d_deg": math.degrees(math.atan(rh.law.mu_min)),
                "atan_mu_inf_deg": math.degrees(math.atan(rh.mu_inf)),
                "status": self.status,
                "message": self.message,
            }
        )
        if "bed" in self.setup:  # thickness-dependent threshold of the initial layer
            mu_d_bed = float(rh.mu_d(np.array([float(self.setup["bed"])]))[0])
            out["mu_d_bed"] = mu_d_bed
            out["atan_mu_d_bed_deg"] = math.degrees(math.atan(mu_d_bed))
        out["retries"] = self.run.retries
        if "g" in self.run.diagnostics:  # three-layer run (ejection on)
            out.update(gas_summary(self.run))
            out["exchange_number"] = exchange_number(self)
        if self.wave is not None:
            out["wave_speed"] = self.wave.c
            out["shape_error"] = self.shape_error if math.isfinite(self.shape_error) else None
        return out


def exchange_number(result: ScenarioResult) -> float:
    """Ex = front speed / exchange speed (docs/fronts_three_layer.md, section 3.4).

    The exchange speed is V_e for today's closure and k_x sqrt(phi g' (h_ref + 1) / N)
    for the grain closures, h_ref the largest dense thickness of the last snapshot used by
    the measurement. NaN without exchange (V_e = 0, k_x = 0) or without a front speed.
    """
    speed = result.measurement.front_speed
    itf = result.setup.get("interface_factor")
    m = result.model
    if isinstance(itf, float):
        found = np.nonzero(np.isfinite(result.measurement.x_tip))[0]
        last = int(found[-1]) if found.size else result.run.h.shape[0] - 1
        h_ref = float(np.max(result.run.h[last]))
        vx = itf * math.sqrt(m.phi * m.g_normal * (h_ref + 1.0) / m.n_eff)
    else:
        vx = m.erosion_speed
    if not (vx > 0.0 and math.isfinite(speed)):
        return math.nan
    return float(speed / vx)


def shape_error(run: FrontRun, wave: TravellingWave, k: int = -1) -> float:
    """max |h - h_tw| / h_inf over the front region of snapshot k (aligned at h_inf / 2).

    The region is from 2 h_inf / (mu_inf - tan alpha) behind the half-height point
    to the tip; the simulated x at h = h_inf/2 is found by interpolation.
    """
    x, h = run.x, run.h[k]
    half = 0.5 * wave.h_inf
    wet = np.nonzero(h >= half)[0]
    if wet.size == 0 or wet[-1] == h.size - 1:
        return math.nan
    i = int(wet[-1])
    x_half = x[i] + (h[i] - half) / (h[i] - h[i + 1]) * (x[i + 1] - x[i])
    x_tip = x_half + wave.distance(half)  # tip of the aligned wave
    span = wave.s[-1]
    sel = (x >= x_tip - span) & (x <= x_tip + 5.0 * run.dx)
    if np.count_nonzero(sel) < 3:
        return math.nan
    h_tw = wave.thickness(x_tip - x[sel])
    return float(np.max(np.abs(h[sel] - h_tw)) / wave.h_inf)


def rigid_front(
    rheology: FrontRheology,
    *,
    alpha_deg: float,
    h_inf: float = 2.0,
    length: float = 200.0,
    cells: int = 400,
    t_end: float | None = None,
    options: SchemeOptions | None = None,
    n_snapshots: int = 41,
    progress: Callable[[float, float], None] | None = None,
    ejection: GasClosures | None = None,
    **model_kwargs: float | str,
) -> ScenarioResult:
    """Scenario 1: front fed with the uniform flow of thickness ``h_inf`` (d) on a rigid incline.

    The flow initially fills x < 0.1 L; ``t_end`` defaults to the time for the
    front to cross 0.8 of the domain at the wave speed. ``ejection``: run the
    three-layer model with these gas closures (None: today's solver).
    """
    model = FrontModel(rheology, alpha_deg, erosion_speed=0.0, **model_kwargs)  # type: ignore[arg-type]
    grid = Grid(length, cells)
    c = float(model.steady_speed(h_inf))
    if c <= 0.0:
        msg = (
            f"h_inf={h_inf} does not flow at alpha_deg={alpha_deg}: tan(alpha) must exceed "
            f"mu_d(h_inf)={float(rheology.mu_d(np.array([h_inf]))[0]):.4g}"
        )
        raise ValueError(msg)
    if t_end is None:
        t_end = 0.7 * length / c
    x = grid.x
    h0 = np.where(x < 0.1 * length, h_inf, 0.0)
    u0 = np.where(x < 0.1 * length, c, 0.0)
    bc = Boundaries(left="inflow", right="outflow", h_in=h_inf, u_in=c)
    if ejection is None:
        run = solve(
            model,
            grid,
            h0,
            u0,
            np.zeros(cells),
            t_end,
            boundaries=bc,
            options=options,
            n_snapshots=n_snapshots,
            progress=progress,
        )
    else:
        run = solve_three_layer(
            model,
            grid,
            h0,
            u0,
            np.zeros(cells),
            t_end,
            gas=ejection,
            boundaries=bc,
            options=options,
            n_snapshots=n_snapshots,
            progress=progress,
        )
    meas = measure_front(run, h_ref=h_inf)
    wave = travelling_wave(model, h_inf)
    err = shape_error(run, wave)
    setup = {
        "alpha_deg": alpha_deg,
        "h_inf": h_inf,
        "length": length,
        "cells": cells,
        "t_end": t_end,
        "dx": grid.dx,
    }
    if ejection is not None:
        setup["ejection"] = "on"
        setup["ejection_speed"] = ejection.ejection_speed
        setup["mu_g"] = ejection.mu_g
    status = max(run.status, wave.status)
    message = f"run: {run.message}; travelling wave: {wave.message}"
    return ScenarioResult("rigid", model, run, meas, wave, err, setup, status, message)


def erodible_front(
    rheology: FrontRheology,
    *,
    alpha_deg: float,
    bed: float = 5.0,
    trigger: Trigger = "feed",
    h_in: float = 2.0,
    release_length: float = 20.0,
    release_depth: float = 2.0,
    erosion_speed: float = 1.0,
    length: float = 400.0,
    cells: int = 800,
    t_end: float = 300.0,
    options: SchemeOptions | None = None,
    n_snapshots: int = 41,
    progress: Callable[[float, float], None] | None = None,
    ejection: GasClosures | None = None,
    interface: GrainExchange | None = None,
    **model_kwargs: float | str,
) -> ScenarioResult:
    """Scenario 2: avalanche on a static layer of thickness ``bed`` (d), fed or triggered.

    ``trigger="feed"``: the uniform flow of thickness ``h_in`` at tan(alpha)
    enters at x = 0 on top of the layer. ``"release"``: the top ``release_depth``
    of the layer over x in [0.05 L, 0.05 L + release_length] is set flowing at
    rest, the left end is a wall.

    ``ejection``: the gas closures of the three-layer model
    (docs/fronts_three_layer.md); None (default) is today's two-layer model, run by
    today's solver. ``interface``: the grain exchange closures (ejection on only);
    None keeps today's exchange E of :meth:`FrontModel.exchange_rate`.
    """
    if interface is not None and ejection is None:
        msg = "interface closures need ejection: give ejection=GasClosures(...) too"
        raise ValueError(msg)
    model = FrontModel(rheology, alpha_deg, erosion_speed=erosion_speed, **model_kwargs)  # type: ignore[arg-type]
    t = model.tan_alpha
    mu_d_bed = float(rheology.mu_d(np.array([bed]))[0])
    mu_s_bed = float(rheology.mu_s_of(np.array([bed]))[0])
    if not mu_d_bed < t < mu_s_bed:
        msg = (
            f"alpha_deg={alpha_deg} is out of range for a metastable layer: tan(alpha)={t:.4g} "
            f"must lie between mu_d={mu_d_bed:.4g} and mu_s={mu_s_bed:.4g}"
        )
        raise ValueError(msg)
    if not (math.isfinite(bed) and bed > 0):
        msg = f"bed={bed!r} is out of range: bed must be finite and > 0 (d)"
        raise ValueError(msg)
    grid = Grid(length, cells)
    x = grid.x
    b0 = np.full(cells, float(bed))
    h0 = np.zeros(cells)
    if trigger == "feed":
        u_in = float(model.steady_speed(h_in))
        bc = Boundaries(left="inflow", right="outflow", h_in=h_in, u_in=u_in)
    elif trigger == "release":
        if not 0 < release_depth <= bed:
            msg = f"release_depth={release_depth!r} is out of range: it must lie in (0, bed={bed}]"
            raise ValueError(msg)
        patch = (x >= 0.05 * length) & (x <= 0.05 * length + release_length)
        h0 = np.where(patch, release_depth, 0.0)
        b0 = b0 - h0
        bc = Boundaries(left="wall", right="outflow")
    else:
        msg = f"trigger={trigger!r} is not valid: choose 'feed' or 'release'"
        raise ValueError(msg)
    if ejection is None:
        run = solve(
            model,
            grid,
            h0,
            np.zeros(cells),
            b0,
            t_end,
            boundaries=bc,
            options=options,
            n_snapshots=n_snapshots,
            progress=progress,
        )
    else:
        run = solve_three_layer(
            model,
            grid,
            h0,
            np.zeros(cells),
            b0,
            t_end,
            gas=ejection,
            interface=interface,
            boundaries=bc,
            options=options,
            n_snapshots=n_snapshots,
            progress=progress,
        )
    meas = measure_front(run)
    setup = {
        "alpha_deg": alpha_deg,
        "bed": bed,
        "trigger": trigger,
        "length": length,
        "cells": cells,
        "t_end": t_end,
        "dx": grid.dx,
        "erosion_speed": erosion_speed,
    }
    if trigger == "feed":
        setup["h_in"] = h_in
    if ejection is not None:
        setup["ejection"] = "on"
        setup["ejection_speed"] = ejection.ejection_speed
        setup["mu_g"] = ejection.mu_g
        setup["hop_time"] = ejection.hop_time
        setup["capture"] = ejection.capture
        setup["interface"] = "today" if interface is None else "grain"
    if interface is not None:
        setup["interface_factor"] = float(interface.factor)
        setup["erosion_thickness"] = float(interface.erosion_thickness)
        setup["erosion_bound"] = "on" if interface.momentum_bound else "off"
        setup["deposition"] = interface.deposition
    return ScenarioResult(
        "erodible", model, run, meas, None, math.nan, setup, run.status, run.message
    )
