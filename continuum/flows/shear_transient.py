r"""Transient plane shear between rough walls: start-up to the steady profile.

.. math:: \rho\,\partial_t u = \partial_z \tau

on 0 < z < D: no slip on the fixed wall z = 0; the top wall z = D moves at V or is
driven at the shear stress :math:`\tau_w` under the normal pressure :math:`P_w`; with
gravity across the gap :math:`P = P_w + \rho g (D - z)`.
"""

from __future__ import annotations

import math
import time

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
    check_int,
    in_range,
    initial_profile,
)
from continuum.laws.rheology import FrictionLaw
from continuum.material import Material


def shear_pressure_faces(
    z_faces: FloatArray, gap: float, material: Material, p_wall: float, gravity: bool
) -> FloatArray:
    """P at the faces (Pa): P_w, plus rho g (D - z) with gravity across the gap."""
    if not gravity:
        return np.full_like(z_faces, p_wall)
    return p_wall + material.rho * material.g * (gap - z_faces)


def solve_shear_transient(
    material: Material,
    law: FrictionLaw,
    *,
    gap: float,
    p_wall: float,
    v_wall: float | None = None,
    tau_wall: float | None = None,
    gravity: bool = False,
    n_cells: int = 100,
    n_eff: float = 1.0,
    t_end: float | None = None,
    u_initial: ArrayLike | None = None,
    options: TransientOptions | None = None,
    on_snapshot: SnapshotCallback | None = None,
) -> TransientResult:
    r"""Start-up of plane shear between rough walls, to the steady profile.

    Solves :math:`\rho\,\partial_t u = \partial_z\tau` on 0 < z < D with u(0) = 0 and,
    on the top wall, u(D) = V (``v_wall``) or :math:`\tau(D) = \tau_w`
    (``tau_wall``). The pressure is :math:`P_w`, or :math:`P_w + \rho g (D - z)`
    with gravity across the gap (the fixed wall at the bottom). Numerics as in the
    module docstring; the layer is reported 'static' when I < 100 i_reg everywhere.

    Parameters
    ----------
    material : Material
        d (m), rho_p (kg/m^3), phi, g (m/s^2; used only with ``gravity``).
    law : FrictionLaw
        mu(I) (dimensionless).
    gap : float
        Gap D between the walls (m), >= d.
    p_wall : float
        Normal pressure on the top wall P_w (Pa), > 0.
    v_wall, tau_wall : float
        Exactly one: the top-wall velocity V (m/s) > 0, or its shear stress
        tau_w (Pa) > 0.
    gravity : bool
        Gravity across the gap (P grows with depth).
    n_cells : int
        Finite volumes across the gap, in [2, 100000].
    n_eff : float
        Effective number N >= 1 of the quasi-local inertial number.
    t_end : float or None
        End time (s); None: stop at the steady state (cap 1e6 inertial times).
    u_initial : array_like or None
        Initial velocities (m/s) at the cell centres; None: at rest.
    options : TransientOptions or None
        Numerical controls.
    on_snapshot : callable or None
        ``on_snapshot(t, 0.0, state, u)`` for each stored snapshot.

    Returns
    -------
    TransientResult
        geometry 'shear'; status 'steady', 'static', 'accelerating', 'completed',
        'not_converged', 'interrupted' or 'failed'.
    """
    opts = options if options is not None else TransientOptions()
    if not isinstance(material, Material):
        msg = f"material must be a Material, got {type(material).__name__}"
        raise ValueError(msg)
    gap = in_range("gap", gap, 0.0, 1e3)
    if gap < material.d:
        msg = f"gap={gap} is out of range: gap must be >= the grain diameter d={material.d}"
        raise ValueError(msg)
    p_wall = in_range("p_wall", p_wall, 0.0, 1e9)
    if (v_wall is None) == (tau_wall is None):
        msg = "give exactly one of v_wall (m/s) and tau_wall (Pa)"
        raise ValueError(msg)
    if v_wall is not None:
        v_wall = in_range("v_wall", v_wall, 0.0, 1e4)
    if tau_wall is not None:
        tau_wall = in_range("tau_wall", tau_wall, 0.0, 1e10)
    n_cells = check_int("n_cells", n_cells, 2, 100_000)
    n_eff = in_range("n_eff", n_eff, 1.0, math.inf, lower_closed=True)
    t0 = material.d * math.sqrt(material.rho_p / p_wall)  # inertial time
    open_ended = t_end is None
    t_stop = 1e6 * t0 if t_end is None else in_range("t_end", t_end, 0.0, math.inf)
    u0 = initial_profile(u_initial, n_cells)

    top = "velocity" if v_wall is not None else "traction"
    col = MomentumColumn(n_cells, gap, material.rho, top=top)
    p_faces = shear_pressure_faces(col.z_faces, gap, material, p_wall, gravity)
    top_value = float(v_wall if v_wall is not None else tau_wall)
    col.set_forcing(law, p_faces, 0.0, top_value, material.d, material.rho_p, n_eff, opts.i_reg)
    thresholds = {"mu_min": float(law.mu_min), "mu_max": float(law.mu_max)}
    force_scale = p_wall / gap
    if v_wall is not None:
        u_scale = v_wall
    else:
        u_scale = math.sqrt(p_wall / material.rho_p) * gap / material.d
    rec = Recorder(opts.snapshot_dt, on_snapshot)
    wall0 = time.perf_counter()
    n_newton = n_fipy = 0
    finish = lambda status, detail="": build_result(  # noqa: E731
        status, detail, geometry="shear", col=col, rec=rec, n_newton=n_newton,
        n_fipy=n_fipy, t_start=wall0, thresholds=thresholds, options=opts,
    )  # fmt: skip

    def state_of(u: FloatArray) -> str:
        return "flowing" if col.max_inertial_number(u) > ARREST_FACTOR * opts.i_reg else "static"

    t = 0.0
    col.x = u0.copy()
    rec.snapshot(t, 0.0, state_of(u0), u0, force=True)
    dt = opts.dt_initial * t0
    last_rate: FloatArray | None = None
    try:
        while t < t_stop * (1.0 - 1e-12):
            if len(rec.rows) >= opts.max_steps:
                return finish("not_converged", f"max_steps={opts.max_steps} reached at t={t:.6g} s")
            dt_cap = min(dt, t_stop - t)
            if opts.dt_max is not None:
                dt_cap = min(dt_cap, opts.dt_max)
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
            last_rate, du, mom, sres = step_balance(
                u_prev, u_new, dt_cap, material.rho, col.dz, force_scale
            )
            basal = col.basal_stress(u_new)
            drive = col.top_stress(u_new)
            state = state_of(u_new)
            row = (t, dt_cap, 0.0, state == "flowing", nit, nres, sres, float(u_new[-1]),
                   float(np.mean(u_new)), basal, drive, mom)  # fmt: skip
            rec.rows.append(row)
            u_ref = max(float(np.max(np.abs(u_new))), 0.01 * u_scale)
            dt = next_dt(dt_cap, nasm, du, u_ref, opts)
            rec.snapshot(t, 0.0, state, u_new, force=False)
            if open_ended and sres <= opts.steady_rtol:
                rec.snapshot(t, 0.0, state, u_new, force=True)
                status = "steady" if state == "flowing" else "static"
                return finish(status, f"at t={t:.6g} s, steady residual {sres:.3g}")
    except KeyboardInterrupt:
        rec.snapshot(t, 0.0, state_of(col.x), col.x, force=True)
        return finish("interrupted", f"at t={t:.6g} s after {len(rec.rows)} steps")

    state = state_of(col.x)
    rec.snapshot(t, 0.0, state, col.x, force=True)
    if tau_wall is not None and tau_wall / p_wall >= law.mu_max:
        return finish(
            "accelerating", f"tau_wall / p_wall={tau_wall / p_wall:.6g} >= mu_max={law.mu_max:.6g}"
        )
    if open_ended:
        return finish("not_converged", f"t={t:.6g} s reached without a steady state")
    last = rec.history().steady_residual
    if last.size and last[-1] <= opts.steady_rtol:
        status = "steady" if state == "flowing" else "static"
        return finish(status, f"at t_end={t:.6g} s, steady residual {last[-1]:.3g}")
    return finish("completed", f"t_end={t:.6g} s, final state {state}")
