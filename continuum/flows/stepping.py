"""Time stepping shared by the transient drivers: the implicit step, its balance, the
time-step rule, the recorder of diagnostics and snapshots, and the result.

The time step adapts (Newton effort, change per step) and grows without bound as the
flow settles, so an open-ended run ends on the discrete steady state, independent of dt.
"""

from __future__ import annotations

import time

import numpy as np

from continuum.flows.column import MomentumColumn
from continuum.flows.transient_types import (
    CONVERGED_STATUSES,
    STATUS_MESSAGES,
    FloatArray,
    SnapshotCallback,
    StepHistory,
    TransientOptions,
    TransientResult,
    TransitionEvent,
)


class Recorder:
    """Collects per-step diagnostics and snapshots; streams snapshots to a callback."""

    def __init__(self, snapshot_dt: float, callback: SnapshotCallback | None) -> None:
        self.snapshot_dt = snapshot_dt
        self.callback = callback
        self.rows: list[tuple] = []
        self.snap_t: list[float] = []
        self.snap_u: list[FloatArray] = []
        self.snap_alpha: list[float] = []
        self.snap_state: list[str] = []
        self.events: list[TransitionEvent] = []

    def snapshot(self, t: float, alpha_deg: float, state: str, u: FloatArray, *, force: bool):
        if (
            not force
            and self.snap_t
            and self.snapshot_dt > 0.0
            and t - self.snap_t[-1] < self.snapshot_dt
        ):
            return
        if self.snap_t and t == self.snap_t[-1] and state == self.snap_state[-1]:
            return
        u = np.array(u, dtype=float)
        self.snap_t.append(t)
        self.snap_u.append(u)
        self.snap_alpha.append(alpha_deg)
        self.snap_state.append(state)
        if self.callback is not None:
            self.callback(t, alpha_deg, state, u)

    def history(self) -> StepHistory:
        cols = list(zip(*self.rows, strict=True)) if self.rows else [()] * 12
        (t, dt, alpha, flowing, nit, nres, sres, utop, umean, basal, drive, mom) = cols
        f = lambda v: np.asarray(v, dtype=float)  # noqa: E731
        return StepHistory(
            t=f(t),
            dt=f(dt),
            alpha_deg=f(alpha),
            flowing=np.asarray(flowing, dtype=bool),
            newton_iterations=np.asarray(nit, dtype=np.int64),
            newton_residual=f(nres),
            steady_residual=f(sres),
            u_top=f(utop),
            u_mean=f(umean),
            basal_stress=f(basal),
            driving=f(drive),
            momentum_rate=f(mom),
        )


def build_result(
    status: str,
    detail: str,
    *,
    geometry: str,
    col: MomentumColumn,
    rec: Recorder,
    n_newton: int,
    n_fipy: int,
    t_start: float,
    thresholds: dict[str, float],
    options: TransientOptions,
) -> TransientResult:
    message = STATUS_MESSAGES[status] + (f": {detail}" if detail else "")
    n_snap = len(rec.snap_t)
    u = np.array(rec.snap_u) if n_snap else np.zeros((0, col.n))
    return TransientResult(
        status=status,
        message=message,
        converged=status in CONVERGED_STATUSES,
        geometry=geometry,
        z=col.z_cells.copy(),
        t=np.asarray(rec.snap_t, dtype=float),
        u=u,
        alpha_deg=np.asarray(rec.snap_alpha, dtype=float),
        states=tuple(rec.snap_state),
        history=rec.history(),
        events=tuple(rec.events),
        n_steps=len(rec.rows),
        n_newton=n_newton,
        n_fipy_solves=n_fipy,
        wall_time=time.perf_counter() - t_start,
        thresholds=thresholds,
        options=options,
    )


def next_dt(dt: float, iterations: int, du: float, u_ref: float, opts: TransientOptions) -> float:
    """Grow dt when Newton is easy and the profile changes little; shrink otherwise."""
    factor = opts.dt_growth if iterations <= 8 else (1.0 if iterations <= 12 else 0.7)
    if du > 0.0:
        factor = min(factor, max(0.2, 0.9 * opts.du_rel * u_ref / du))
    return dt * factor


def advance(
    col: MomentumColumn,
    dt: float,
    force_scale: float,
    last_rate: FloatArray | None,
    opts: TransientOptions,
) -> tuple[bool, int, float, int, FloatArray]:
    """One implicit (backward Euler) step of ``col`` from its current profile.

    The Newton guess extrapolates the last accepted step linearly (``last_rate``, m/s^2).
    On failure the profile is restored. Returns (ok, Newton iterations, residual, FiPy
    assemblies, the profile before the step).
    """
    u_prev = col.x.copy()
    col.x_old = u_prev
    guess = None if last_rate is None else u_prev + dt * last_rate
    ok, nit, nres, nasm = col.step(dt, force_scale, opts.newton_rtol, opts.max_newton, guess=guess)
    if not ok:
        col.x = u_prev
    return ok, nit, nres, nasm, u_prev


def step_balance(
    u_prev: FloatArray, u_new: FloatArray, dt: float, rho: float, dz: float, force_scale: float
) -> tuple[FloatArray, float, float, float]:
    """Rate (m/s^2), largest change du (m/s), column momentum change rho sum(du) dz / dt
    (Pa) and the steady residual rho max|du| / dt / force_scale of an accepted step."""
    delta = u_new - u_prev
    du = float(np.max(np.abs(delta)))
    return delta / dt, du, rho * float(np.sum(delta)) * dz / dt, rho * du / dt / force_scale
