r"""Transient inclined plane: start-up, steady flow, arrest and the hysteresis loop.

.. math:: \rho\,\partial_t u = \partial_z \tau + \rho g \sin\alpha(t)

on 0 < z < h, no slip at z = 0. The modified pressure
:math:`P = \rho g (h - z + d)\cos\alpha` (physics notes, "Modified pressure") comes with
the traction :math:`\tau(h) = \rho g d \sin\alpha` at the free surface, so that
:math:`\tau/P = \tan\alpha` at every depth in steady flow, as in the steady model; the
hydrostatic option uses :math:`P = \rho g (h - z)\cos\alpha` and a stress-free surface.

Hysteresis: the *layer* carries a state, ``static`` or ``flowing``, from step to step,
because the thresholds mu_s(h) and mu_d(h) belong to the whole layer of thickness h
(physics notes, "Thickness dependence"). A static layer is held exactly at rest and
starts flowing only when :math:`\tan\alpha > \mu_s(h)`. A flowing layer obeys the bulk
law while :math:`\tan\alpha > \mu_d(h)` (``thickness_model="arrest"``, the default: the
thickness law decides where a flowing state exists) and the law with threshold
:math:`\mu_d(h)` below it, so that it decelerates; with ``"threshold"`` it obeys the law
with threshold :math:`\mu_d(h)` at every slope. It is declared arrested (u set to 0,
state ``static``) when :math:`\tan\alpha \le \mu_d(h)` and its inertial number has fallen below
:math:`I_{arrest} = 100\,I_{reg}` everywhere, i.e. it has decelerated into the
regularised static (creeping) branch. No steady flow exists for
:math:`\tan\alpha \le \mu_d(h)`, at any I, so this cannot stop a real flow. Ramping
alpha up and down slowly traces the hysteresis loop.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from continuum.flows.column import MomentumColumn
from continuum.flows.stepping import Outcome, Recorder, TransientRun
from continuum.flows.transient_types import (
    ARREST_FACTOR,
    FloatArray,
    SnapshotCallback,
    TransientOptions,
    TransientResult,
    TransitionEvent,
    check_int,
    in_range,
    initial_profile,
)
from continuum.laws.nonlocal_threshold import AnyThreshold, PointwiseThresholdLaw
from continuum.laws.rheology import ExponentialLaw, FrictionLaw, JopLaw
from continuum.laws.thickness import (
    AnyThickness,
    ThicknessModel,
    check_thickness_model,
    layer_thresholds_of,
)
from continuum.material import Material

# ----------------------------------------------------------------------------- forcing


def incline_pressure_faces(
    z_faces: FloatArray, h: float, material: Material, alpha_rad: float, pressure: str
) -> FloatArray:
    """P at the faces (Pa): rho g (h - z + d) cos(alpha) (modified) or rho g (h - z) cos(alpha)."""
    extra = material.d if pressure == "modified" else 0.0
    return material.rho * material.g * (h - z_faces + extra) * math.cos(alpha_rad)


@dataclass(frozen=True)
class InclineForcing:
    """The forcing of a layer of thickness h at the slope alpha (SI units).

    Attributes
    ----------
    alpha_deg : float
        Slope (deg).
    p_faces : ndarray
        Pressure at the faces (Pa), :func:`incline_pressure_faces`.
    body : float
        Body force rho g sin(alpha) (N/m^3); also the force scale of the residuals.
    top : float
        Traction on the free surface (Pa): rho g d sin(alpha) (modified pressure) or 0.
    driving : float
        Body force plus top traction per unit area, rho g h sin(alpha) + top (Pa).
    """

    alpha_deg: float
    p_faces: FloatArray
    body: float
    top: float
    driving: float


def incline_forcing(
    z_faces: FloatArray, h: float, material: Material, alpha_deg: float, pressure: str
) -> InclineForcing:
    """Pressure, body force and surface traction of the layer at the slope alpha_deg (deg).

    With the modified pressure P = rho g (h - z + d) cos(alpha) and the traction
    tau(h) = rho g d sin(alpha), tau / P = tan(alpha) at the surface as at every depth of
    the steady flow (physics notes, "Modified pressure").
    """
    rho, g, d = material.rho, material.g, material.d
    a = math.radians(alpha_deg)
    sin_a = math.sin(a)
    p_faces = incline_pressure_faces(z_faces, h, material, a, pressure)
    top = rho * g * d * sin_a if pressure == "modified" else 0.0
    return InclineForcing(alpha_deg, p_faces, rho * g * sin_a, top, rho * g * h * sin_a + top)


def slope_function(alpha_deg: float | Callable[[float], float]) -> Callable[[float], float]:
    """alpha(t) (deg) from a constant slope or a function of time, checked in (0, 90).

    A function is checked at t = 0 at once and at every later call.
    """
    if callable(alpha_deg):
        func = alpha_deg

        def checked(t: float) -> float:
            return in_range("alpha_deg", func(t), 0.0, 90.0)

        checked(0.0)
        return checked
    a = in_range("alpha_deg", alpha_deg, 0.0, 90.0)
    return lambda t: a


def stays_static(alpha_deg: float, mu_s_h: float) -> bool:
    """A layer at rest stays at rest while tan(alpha) <= mu_s(h)."""
    return math.tan(math.radians(alpha_deg)) <= mu_s_h


def has_arrested(
    col: MomentumColumn, u: FloatArray, alpha_deg: float, mu_d_h: float, i_reg: float
) -> bool:
    """A flowing layer has stopped when tan(alpha) <= mu_d(h) (no steady flow exists) and
    it has decelerated into the regularised static branch: I <= ARREST_FACTOR i_reg at
    every face."""
    return (
        math.tan(math.radians(alpha_deg)) <= mu_d_h
        and col.max_inertial_number(u) <= ARREST_FACTOR * i_reg
    )


# ----------------------------------------------------------------------------- the layer


@dataclass(frozen=True)
class _InclineLayer:
    """The checked problem: material, flowing law (threshold mu_d(h)), thickness h (m),
    grid, pressure model, slope history, time horizon (s), initial profile (m/s) and the
    layer's thresholds."""

    material: Material
    flow_law: FrictionLaw
    h: float
    n_cells: int
    n_eff: float
    pressure: str
    alpha_of_t: Callable[[float], float]
    constant_slope: bool
    t0: float
    t_stop: float
    open_ended: bool
    u0: FloatArray
    mu_s_h: float
    mu_d_h: float
    # "arrest" thickness model: the law of a layer below its stop threshold (threshold mu_d(h))
    stop_law: FrictionLaw | None = None

    def law_at(self, alpha_deg: float) -> FrictionLaw:
        """The law the flowing layer obeys at this slope: the stopping law where
        tan(alpha) <= mu_d(h) ("arrest" thickness model), else the flowing law."""
        if self.stop_law is not None and math.tan(math.radians(alpha_deg)) <= self.mu_d_h:
            return self.stop_law
        return self.flow_law

    @property
    def u_scale(self) -> float:
        """sqrt(g d) (h / d)^1.5 (m/s), the order of a dense-flow surface velocity."""
        return math.sqrt(self.material.g * self.material.d) * (self.h / self.material.d) ** 1.5

    @property
    def thresholds(self) -> dict[str, float]:
        """mu_s(h), mu_d(h) and the flowing law's mu_max, as reported in the result."""
        return {"mu_s_h": self.mu_s_h, "mu_d_h": self.mu_d_h, "mu_max": float(self.flow_law.mu_max)}


def _incline_layer(
    material: Material,
    law: FrictionLaw,
    alpha_deg: float | Callable[[float], float],
    h: float,
    n_cells: int,
    n_eff: float,
    pressure: str,
    thickness: AnyThickness | None,
    t_end: float | None,
    u_initial: ArrayLike | None,
    threshold: AnyThreshold | None = None,
    thickness_model: ThicknessModel = "arrest",
) -> _InclineLayer:
    """Check the inputs (ValueError naming the parameter and its range) and derive the
    time horizon and the layer's thresholds."""
    if not isinstance(material, Material):
        msg = f"material must be a Material, got {type(material).__name__}"
        raise ValueError(msg)
    if material.g <= 0.0:
        msg = f"g={material.g} is out of range: the inclined plane needs g > 0"
        raise ValueError(msg)
    alpha_of_t = slope_function(alpha_deg)
    constant_slope = not callable(alpha_deg)
    h = in_range("h", h, 0.0, 1e3)
    if h < material.d:
        msg = f"h={h} is out of range: h must be >= the grain diameter d={material.d}"
        raise ValueError(msg)
    n_cells = check_int("n_cells", n_cells, 2, 100_000)
    n_eff = in_range("n_eff", n_eff, 1.0, math.inf, lower_closed=True)
    if pressure not in ("modified", "hydrostatic"):
        msg = f"pressure={pressure!r} is out of range: pressure must be 'modified' or 'hydrostatic'"
        raise ValueError(msg)
    t0 = math.sqrt(material.d / material.g)
    t_stop, open_ended = _time_horizon(t_end, constant_slope, t0)
    u0 = initial_profile(u_initial, n_cells)
    stop_law = None
    if threshold is None:
        mu_s_h, mu_d_h, flow_law, stop_law = _layer_thresholds(law, thickness, h, thickness_model)
    else:
        mu_s_h, mu_d_h, flow_law = _local_thresholds(law, thickness, threshold, h, n_cells)
    return _InclineLayer(material, flow_law, h, n_cells, n_eff, pressure, alpha_of_t,
                         constant_slope, t0, t_stop, open_ended, u0, mu_s_h, mu_d_h,
                         stop_law)  # fmt: skip


def _time_horizon(t_end: float | None, constant_slope: bool, t0: float) -> tuple[float, bool]:
    """(t_stop (s), open-ended): t_end, or 1e5 t0 when the run stops at a steady state."""
    if t_end is None:
        if not constant_slope:
            msg = "t_end is required when alpha_deg is a function of time"
            raise ValueError(msg)
        return 1e5 * t0, True
    return in_range("t_end", t_end, 0.0, math.inf), False


def _layer_thresholds(
    law: FrictionLaw, thickness: AnyThickness | None, h: float, model: ThicknessModel
) -> tuple[float, float, FrictionLaw, FrictionLaw | None]:
    """mu_s(h), mu_d(h), the flowing law and the stopping law.

    "threshold": the flowing law is the law with its threshold set to mu_d(h), and no
    separate stopping law. "arrest": the flowing law is the bulk law; below mu_d(h)
    the layer obeys the law with threshold mu_d(h), which decelerates it to rest
    (None when that is the bulk law already).
    """
    mu_s_h, mu_d_h, flow_law = layer_thresholds_of(law, thickness, h, model)
    stop_law = None
    if flow_law is not None and model == "arrest" and mu_d_h > flow_law.mu_min:
        stop_law = _with_threshold(law, mu_d_h)  # "arrest": only below mu_d(h)
        flow_law = None if stop_law is None else flow_law
    if flow_law is None:
        msg = (
            f"mu_d(h)={mu_d_h:.6g} at h={h} m leaves the law no flowing branch "
            f"(mu_d(h) >= the law's maximum {law.mu_max:.6g})"
        )
        raise ValueError(msg)
    return mu_s_h, mu_d_h, flow_law, stop_law


def _with_threshold(law: FrictionLaw, mu_d: float) -> FrictionLaw | None:
    """The law with its threshold set to mu_d, or None if it leaves no flowing branch."""
    try:
        return law.with_threshold(mu_d)
    except ValueError:
        return None


def _local_thresholds(
    law: FrictionLaw,
    thickness: AnyThickness | None,
    threshold: AnyThreshold,
    h: float,
    n_cells: int,
) -> tuple[float, float, FrictionLaw]:
    """Layer minima of mu_s(z), mu_d(z) and the law with mu_d(z) at the column's faces.

    The faces are z_k = k h / n_cells (the FiPy Grid1D of the column); the stress is
    evaluated there, so the threshold is too (continuum.laws.nonlocal_threshold).
    """
    if thickness is not None:
        msg = "thickness and threshold are exclusive: give one threshold model"
        raise ValueError(msg)
    if not isinstance(law, JopLaw | ExponentialLaw):
        msg = f"law={law!r}: a local threshold needs a JopLaw or an ExponentialLaw"
        raise ValueError(msg)
    z_faces = np.linspace(0.0, h, n_cells + 1)
    flow_law = PointwiseThresholdLaw(law, threshold.mu_d(z_faces, h))
    return threshold.layer_mu_s(h), threshold.layer_mu_d(h), flow_law


# ----------------------------------------------------------------------------- driver


def solve_incline_transient(
    material: Material,
    law: FrictionLaw,
    *,
    alpha_deg: float | Callable[[float], float],
    h: float,
    n_cells: int = 200,
    n_eff: float = 1.0,
    pressure: str = "modified",
    thickness: AnyThickness | None = None,
    t_end: float | None = None,
    u_initial: ArrayLike | None = None,
    options: TransientOptions | None = None,
    on_snapshot: SnapshotCallback | None = None,
    threshold: AnyThreshold | None = None,
    thickness_model: ThicknessModel = "arrest",
) -> TransientResult:
    r"""Start-up, steady flow and arrest of a layer on an inclined plane.

    Solves :math:`\rho\,\partial_t u = \partial_z\tau + \rho g\sin\alpha(t)` on
    0 < z < h with u(0) = 0 and :math:`\tau(h) = \rho g d\sin\alpha` (modified
    pressure) or 0 (hydrostatic); see the module docstring for the numerics, the
    regularisation and the static/flowing hysteresis.

    Parameters
    ----------
    material : Material
        Grain diameter d (m), grain density rho_p (kg/m^3), packing fraction phi and
        gravity g (m/s^2) > 0.
    law : FrictionLaw
        mu(I) (dimensionless), the bulk law of the flowing grains.
    alpha_deg : float or callable
        Slope (deg) in (0, 90), or a function of time t (s) returning it
        (e.g. :class:`SlopeRamp`).
    h : float
        Layer thickness (m), >= d.
    n_cells : int
        Finite volumes across the layer, in [2, 100000].
    n_eff : float
        Effective number N of the quasi-local inertial number, >= 1.
    pressure : {'modified', 'hydrostatic'}
        Pressure model (physics notes, "Modified pressure").
    thickness : thickness law or None
        mu_s(h) and mu_d(h) (continuum.laws.thickness); None: both equal the law's
        threshold (no hysteresis).
    t_end : float or None
        End time (s). None: stop at a steady state (constant slope only), with a
        default cap of 1e5 sqrt(d/g).
    u_initial : array_like or None
        Initial velocities at the cell centres (m/s); None or all zero: at rest
        (state 'static'); otherwise the layer starts 'flowing'.
    options : TransientOptions or None
        Numerical controls; defaults if None.
    on_snapshot : callable or None
        Called as ``on_snapshot(t, alpha_deg, state, u)`` for each stored snapshot,
        e.g. to stream a CSV so an interrupted run loses nothing.
    threshold : local threshold profile or None
        mu_d(z) = kappa mu_s(z) inside the layer (continuum.laws.nonlocal_threshold),
        evaluated at the faces; exclusive with ``thickness``. The layer's start and
        arrest thresholds are then its minima (no depth can flow); Jop or eq. (6) law.
    thickness_model : {'arrest', 'threshold'}
        How ``thickness`` acts (continuum.laws.thickness.layer_thresholds_of). 'arrest'
        (default): the bulk law while tan(alpha) > mu_d(h), the law with threshold
        mu_d(h) below (the layer decelerates and stops). 'threshold': the law with
        threshold mu_d(h) at every slope.

    Returns
    -------
    TransientResult
        status 'steady', 'static', 'arrested', 'accelerating', 'completed',
        'not_converged', 'interrupted' or 'failed'. On KeyboardInterrupt the snapshots
        computed so far are returned with status 'interrupted'.

    Raises
    ------
    ValueError
        For a parameter out of range (the message names it and its range).
    """
    opts = options if options is not None else TransientOptions()
    # the problem: checked inputs, slope history, the layer's thresholds mu_s(h), mu_d(h)
    layer = _incline_layer(material, law, alpha_deg, h, n_cells, n_eff, pressure, thickness,
                           t_end, u_initial, threshold,
                           check_thickness_model(thickness_model))  # fmt: skip
    # the column (no slip at the base, a traction on the surface) and its forcing at t = 0
    col = MomentumColumn(layer.n_cells, layer.h, material.rho, top="traction", newton=opts.newton)
    run = _InclineRun("incline", col, Recorder(opts.snapshot_dt, on_snapshot), opts,
                      layer.t0, layer.t_stop, layer.u_scale, layer.thresholds)  # fmt: skip
    start = _set_slope(run, layer, 0.0)
    run.flowing = bool(np.any(layer.u0 != 0.0))  # a layer given a velocity is flowing
    run.begin(layer.u0, start.alpha_deg, run.state)
    # step, record, detect starts and arrests, until a steady state, the rest or t_end
    try:
        while (outcome := run.out_of_steps()) is None and not run.time_is_up():
            if (outcome := _time_step(run, layer)) is not None:
                break
    except KeyboardInterrupt:
        outcome = run.interrupt(layer.alpha_of_t(run.t), run.state)
    return run.finish(*(outcome or _end_of_run(run, layer)))


@dataclass(eq=False)
class _InclineRun(TransientRun):
    """A run on the incline: the layer carries its state, static or flowing (hysteresis)."""

    flowing: bool = False

    @property
    def state(self) -> str:
        """'flowing' or 'static'."""
        return "flowing" if self.flowing else "static"


def _set_slope(run: _InclineRun, layer: _InclineLayer, t: float) -> InclineForcing:
    """Set the column's forcing to the slope alpha(t) (t in s)."""
    f = incline_forcing(run.col.z_faces, layer.h, layer.material, layer.alpha_of_t(t),
                        layer.pressure)  # fmt: skip
    run.col.set_forcing(layer.law_at(f.alpha_deg), f.p_faces, f.body, f.top, layer.material.d,
                        layer.material.rho_p, layer.n_eff, run.opts.i_reg)  # fmt: skip
    return f


def _time_step(run: _InclineRun, layer: _InclineLayer) -> Outcome | None:
    """One pass of the time loop: a static layer is held at rest or starts flowing; a
    flowing one takes an implicit step. Returns how the run ends, or None to go on."""
    dt = run.capped_dt()
    if not run.flowing:
        alpha_now = layer.alpha_of_t(run.t)
        if stays_static(alpha_now, layer.mu_s_h):
            return _hold_at_rest(run, layer, alpha_now, dt)
        dt = _start_flowing(run, alpha_now)
    return _flowing_step(run, layer, dt)


def _hold_at_rest(
    run: _InclineRun, layer: _InclineLayer, alpha_now: float, dt: float
) -> Outcome | None:
    """A layer at rest below mu_s(h): under a constant slope the run ends 'static';
    otherwise time advances by dt (s) with the base carrying the whole driving force."""
    if layer.constant_slope:
        run.rec.snapshot(run.t, alpha_now, "static", run.col.x, force=True)
        tan_a = math.tan(math.radians(alpha_now))
        return "static", f"tan(alpha)={tan_a:.6g} <= mu_s(h)={layer.mu_s_h:.6g}"
    run.t += dt
    f = _set_slope(run, layer, run.t)
    run.rec.rows.append((run.t, dt, f.alpha_deg, False, 0, 0.0, 0.0, 0.0, 0.0,
                         f.driving, f.driving, 0.0))  # fmt: skip
    run.rec.snapshot(run.t, f.alpha_deg, "static", run.col.x, force=False)
    run.dt = dt * run.opts.dt_growth if run.opts.dt_max is None else run.opts.dt_max
    return None


def _start_flowing(run: _InclineRun, alpha_now: float) -> float:
    """The layer yields (tan(alpha) > mu_s(h)): a start event, and the time step starts
    again from dt_initial. Returns the trial step (s)."""
    run.flowing = True
    run.last_rate = None
    run.rec.events.append(TransitionEvent("start", run.t, alpha_now))
    run.rec.snapshot(run.t, alpha_now, "flowing", run.col.x, force=True)
    run.dt = run.opts.dt_initial * run.t0
    return min(run.dt, run.t_stop - run.t)


def _flowing_step(run: _InclineRun, layer: _InclineLayer, dt: float) -> Outcome | None:
    """One implicit step of dt (s) of the flowing layer under the slope at its end, then
    the arrest and steady-state tests."""
    f = _set_slope(run, layer, run.t + dt)
    step = run.implicit_step(dt, f.body)
    if not step.accepted:
        return run.reject(step)
    u, sres = run.accept(step, alpha_deg=f.alpha_deg, flowing=True, driving=f.driving)
    if has_arrested(run.col, u, f.alpha_deg, layer.mu_d_h, run.opts.i_reg):
        return _arrest(run, layer, f.alpha_deg)
    run.rec.snapshot(run.t, f.alpha_deg, "flowing", u, force=False)
    if layer.constant_slope and layer.open_ended and sres <= run.opts.steady_rtol:
        run.rec.snapshot(run.t, f.alpha_deg, "flowing", u, force=True)
        return "steady", f"at t={run.t:.6g} s, steady residual {sres:.3g}"
    return None


def _arrest(run: _InclineRun, layer: _InclineLayer, alpha_deg: float) -> Outcome | None:
    """The layer stops: u = 0, state 'static', an arrest event. Under a constant slope
    the run ends 'arrested'; otherwise the layer waits at rest for mu_s(h)."""
    run.col.x = np.zeros(layer.n_cells)
    run.flowing = False
    run.last_rate = None
    run.rec.events.append(TransitionEvent("arrest", run.t, alpha_deg))
    run.rec.snapshot(run.t, alpha_deg, "static", run.col.x, force=True)
    if layer.constant_slope:
        tan_a = math.tan(math.radians(alpha_deg))
        return (
            "arrested",
            f"at t={run.t:.6g} s, tan(alpha)={tan_a:.6g} <= mu_d(h)={layer.mu_d_h:.6g}",
        )
    run.dt = run.opts.dt_initial * run.t0 if run.opts.dt_max is None else run.opts.dt_max
    return None


def _end_of_run(run: _InclineRun, layer: _InclineLayer) -> Outcome:
    """The status at t_stop: accelerating above mu_max, steady, static or completed."""
    t, state = run.t, run.state
    run.rec.snapshot(t, layer.alpha_of_t(t), state, run.col.x, force=True)
    tan_end = math.tan(math.radians(layer.alpha_of_t(t)))
    mu_max = run.thresholds["mu_max"]
    if run.flowing and tan_end >= mu_max:
        return "accelerating", f"tan(alpha)={tan_end:.6g} >= mu_max={mu_max:.6g}"
    if layer.open_ended:
        return "not_converged", f"t={t:.6g} s reached without a steady state"
    last = run.rec.history().steady_residual
    if layer.constant_slope and run.flowing and last.size and last[-1] <= run.opts.steady_rtol:
        return "steady", f"at t_end={t:.6g} s, steady residual {last[-1]:.3g}"
    if layer.constant_slope and not run.flowing:
        return "static", f"at rest at t_end={t:.6g} s"
    return "completed", f"t_end={t:.6g} s, final state {state}"
