r"""Transient inclined plane: start-up, steady flow, arrest and the hysteresis loop.

.. math:: \rho\,\partial_t u = \partial_z \tau + \rho g \sin\alpha(t)

on 0 < z < h, no slip at z = 0. The modified
pressure :math:`P = \rho g (h - z + d)\cos\alpha` (physics notes, "Modified
pressure") comes with the traction :math:`\tau(h) = \rho g d \sin\alpha` at the free
surface, so that :math:`\tau/P = \tan\alpha` at every depth in steady flow, as in
the steady model; the hydrostatic option uses :math:`P = \rho g (h - z)\cos\alpha`
and a stress-free surface.

Hysteresis: the *layer* carries a state, ``static`` or
``flowing``, from step to step, because the thresholds mu_s(h) and mu_d(h) belong
to the whole layer of thickness h (physics notes, "Thickness dependence"). A static
layer is held exactly at rest and starts flowing only when
:math:`\tan\alpha > \mu_s(h)`; a flowing layer obeys the law with threshold
:math:`\mu_d(h)` and is declared arrested (u set to 0, state ``static``) when
:math:`\tan\alpha \le \mu_d(h)` and its inertial number has fallen below
:math:`I_{arrest} = 100\,I_{reg}` everywhere, i.e. it has decelerated into the
regularised static (creeping) branch. No steady flow exists for
:math:`\tan\alpha \le \mu_d(h)`, at any I, so this cannot stop a real flow.
Ramping alpha up and down slowly traces the hysteresis loop.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike

from continuum.flows.column import MomentumColumn
from continuum.flows.stepping import Recorder, advance, build_result, next_dt, step_balance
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
from continuum.laws.rheology import FrictionLaw
from continuum.laws.thickness import AnyThickness, bind_thickness, law_at_thickness
from continuum.material import Material


def _alpha_function(alpha_deg: float | Callable[[float], float]) -> Callable[[float], float]:
    if callable(alpha_deg):
        func = alpha_deg

        def checked(t: float) -> float:
            return in_range("alpha_deg", func(t), 0.0, 90.0)

        checked(0.0)
        return checked
    a = in_range("alpha_deg", alpha_deg, 0.0, 90.0)
    return lambda t: a


def incline_pressure_faces(
    z_faces: FloatArray, h: float, material: Material, alpha_rad: float, pressure: str
) -> FloatArray:
    """P at the faces (Pa): rho g (h - z + d) cos(alpha) (modified) or rho g (h - z) cos(alpha)."""
    extra = material.d if pressure == "modified" else 0.0
    return material.rho * material.g * (h - z_faces + extra) * math.cos(alpha_rad)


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
        mu(I) (dimensionless). The flowing layer uses the law with its threshold set
        to mu_d(h) (continuum.laws.thickness.law_at_thickness).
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
    if not isinstance(material, Material):
        msg = f"material must be a Material, got {type(material).__name__}"
        raise ValueError(msg)
    if material.g <= 0.0:
        msg = f"g={material.g} is out of range: the inclined plane needs g > 0"
        raise ValueError(msg)
    alpha_of_t = _alpha_function(alpha_deg)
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
    if t_end is None:
        if not constant_slope:
            msg = "t_end is required when alpha_deg is a function of time"
            raise ValueError(msg)
        t_stop, open_ended = 1e5 * t0, True
    else:
        t_stop, open_ended = in_range("t_end", t_end, 0.0, math.inf), False
    u0 = initial_profile(u_initial, n_cells)

    th = bind_thickness(thickness, law)
    mu_s_h, mu_d_h = float(th.mu_s(h)), float(th.mu_d(h))
    flow_law = law_at_thickness(law, th, h)
    if flow_law is None:
        msg = (
            f"mu_d(h)={mu_d_h:.6g} at h={h} m leaves the law no flowing branch "
            f"(mu_d(h) >= the law's maximum {law.mu_max:.6g})"
        )
        raise ValueError(msg)
    thresholds = {"mu_s_h": mu_s_h, "mu_d_h": mu_d_h, "mu_max": float(flow_law.mu_max)}

    rho, g, d = material.rho, material.g, material.d
    col = MomentumColumn(n_cells, h, rho, top="traction")
    rec = Recorder(opts.snapshot_dt, on_snapshot)
    wall0 = time.perf_counter()
    u_scale = math.sqrt(g * d) * (h / d) ** 1.5  # order of a dense-flow surface velocity

    def forcing(t: float) -> tuple[float, float]:
        a_deg = alpha_of_t(t)
        a = math.radians(a_deg)
        p_faces = incline_pressure_faces(col.z_faces, h, material, a, pressure)
        top = rho * g * d * math.sin(a) if pressure == "modified" else 0.0
        col.set_forcing(flow_law, p_faces, rho * g * math.sin(a), top, d, material.rho_p,
                        n_eff, opts.i_reg)  # fmt: skip
        return a_deg, top

    t = 0.0
    alpha_now, _ = forcing(t)
    flowing = bool(np.any(u0 != 0.0))
    col.x = u0.copy()
    rec.snapshot(t, alpha_now, "flowing" if flowing else "static", u0, force=True)
    dt = opts.dt_initial * t0
    n_newton = n_fipy = 0
    last_rate: FloatArray | None = None
    finish = lambda status, detail="": build_result(  # noqa: E731
        status, detail, geometry="incline", col=col, rec=rec, n_newton=n_newton,
        n_fipy=n_fipy, t_start=wall0, thresholds=thresholds, options=opts,
    )  # fmt: skip

    try:
        while True:
            if len(rec.rows) >= opts.max_steps:
                return finish("not_converged", f"max_steps={opts.max_steps} reached at t={t:.6g} s")
            if t >= t_stop * (1.0 - 1e-12):
                break
            dt_cap = min(dt, t_stop - t)
            if opts.dt_max is not None:
                dt_cap = min(dt_cap, opts.dt_max)
            if not flowing:
                # A static layer is held at rest; it yields once tan(alpha) > mu_s(h).
                a_now = alpha_of_t(t)
                if math.tan(math.radians(a_now)) <= mu_s_h:
                    if constant_slope:
                        rec.snapshot(t, a_now, "static", col.x, force=True)
                        return finish(
                            "static",
                            f"tan(alpha)={math.tan(math.radians(a_now)):.6g} <= "
                            f"mu_s(h)={mu_s_h:.6g}",
                        )
                    t += dt_cap
                    a_deg, top = forcing(t)
                    drive = rho * g * h * math.sin(math.radians(a_deg)) + top
                    # at rest the base carries the whole driving force
                    rec.rows.append((t, dt_cap, a_deg, False, 0, 0.0, 0.0, 0.0, 0.0,
                                     drive, drive, 0.0))  # fmt: skip
                    rec.snapshot(t, a_deg, "static", col.x, force=False)
                    dt = dt_cap * opts.dt_growth if opts.dt_max is None else opts.dt_max
                    continue
                flowing = True
                last_rate = None
                rec.events.append(TransitionEvent("start", t, a_now))
                rec.snapshot(t, a_now, "flowing", col.x, force=True)
                dt = opts.dt_initial * t0
                dt_cap = min(dt, t_stop - t)

            a_deg, top = forcing(t + dt_cap)
            force_scale = rho * g * math.sin(math.radians(a_deg))
            ok, nit, nres, nasm, u_prev = advance(col, dt_cap, force_scale, last_rate, opts)
            n_newton += nit
            n_fipy += nasm
            if not ok:
                dt = dt_cap * 0.25
                if dt < 1e-9 * t0:
                    return finish("failed", f"at t={t:.6g} s, Newton residual {nres:.3g}")
                continue
            t += dt_cap
            u_new = col.x.copy()
            last_rate, du, mom, sres = step_balance(u_prev, u_new, dt_cap, rho, col.dz, force_scale)
            basal = col.basal_stress(u_new)
            drive = rho * g * h * math.sin(math.radians(a_deg)) + top
            rec.rows.append((t, dt_cap, a_deg, True, nit, nres, sres, float(u_new[-1]),
                             float(np.mean(u_new)), basal, drive, mom))  # fmt: skip
            u_ref = max(float(np.max(np.abs(u_new))), 0.01 * u_scale)
            dt = next_dt(dt_cap, nasm, du, u_ref, opts)

            tan_a = math.tan(math.radians(a_deg))
            if tan_a <= mu_d_h and col.max_inertial_number(u_new) <= ARREST_FACTOR * opts.i_reg:
                # decelerated into the regularised static branch: the layer has stopped
                col.x = np.zeros(n_cells)
                flowing = False
                last_rate = None
                rec.events.append(TransitionEvent("arrest", t, a_deg))
                rec.snapshot(t, a_deg, "static", col.x, force=True)
                if constant_slope:
                    return finish(
                        "arrested",
                        f"at t={t:.6g} s, tan(alpha)={tan_a:.6g} <= mu_d(h)={mu_d_h:.6g}",
                    )
                dt = opts.dt_initial * t0 if opts.dt_max is None else opts.dt_max
                continue
            rec.snapshot(t, a_deg, "flowing", u_new, force=False)
            if constant_slope and open_ended and sres <= opts.steady_rtol:
                rec.snapshot(t, a_deg, "flowing", u_new, force=True)
                return finish("steady", f"at t={t:.6g} s, steady residual {sres:.3g}")
    except KeyboardInterrupt:
        rec.snapshot(t, alpha_of_t(t), "flowing" if flowing else "static", col.x,
                     force=True)  # fmt: skip
        return finish("interrupted", f"at t={t:.6g} s after {len(rec.rows)} steps")

    state = "flowing" if flowing else "static"
    rec.snapshot(t, alpha_of_t(t), state, col.x, force=True)
    tan_end = math.tan(math.radians(alpha_of_t(t)))
    if flowing and tan_end >= thresholds["mu_max"]:
        return finish(
            "accelerating", f"tan(alpha)={tan_end:.6g} >= mu_max={thresholds['mu_max']:.6g}"
        )
    if open_ended:
        return finish("not_converged", f"t={t:.6g} s reached without a steady state")
    last = rec.history().steady_residual
    if constant_slope and flowing and last.size and last[-1] <= opts.steady_rtol:
        return finish("steady", f"at t_end={t:.6g} s, steady residual {last[-1]:.3g}")
    if constant_slope and not flowing:
        return finish("static", f"at rest at t_end={t:.6g} s")
    return finish("completed", f"t_end={t:.6g} s, final state {state}")
