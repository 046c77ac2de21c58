"""Time stepping shared by the transient drivers: the implicit step and its balance, the
time-step rule, the recorder of diagnostics and snapshots, the run's state and its result.

The time step adapts (Newton effort, change per step) and grows without bound as the
flow settles, so an open-ended run ends on the discrete steady state, independent of dt.
A driver (:mod:`continuum.flows.incline_transient`, :mod:`continuum.flows.shear_transient`)
sets the forcing and loops: :meth:`TransientRun.implicit_step`, then
:meth:`TransientRun.accept` (or :meth:`TransientRun.reject`), its own transition tests,
and :meth:`TransientRun.finish`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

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
    """Collects per-step diagnostics and snapshots; streams snapshots to a callback.

    ``rows`` holds one tuple per accepted step, in the field order of
    :class:`StepHistory`; ``events`` the starts and arrests.
    """

    def __init__(self, snapshot_dt: float, callback: SnapshotCallback | None) -> None:
        self.snapshot_dt = snapshot_dt
        self.callback = callback
        self.rows: list[tuple] = []
        self.snap_t: list[float] = []
        self.snap_u: list[FloatArray] = []
        self.snap_alpha: list[float] = []
        self.snap_state: list[str] = []
        self.events: list[TransitionEvent] = []

    def snapshot(
        self, t: float, alpha_deg: float, state: str, u: FloatArray, *, force: bool
    ) -> None:
        """Store (a copy of) u (m/s) at t (s) and pass it to the callback.

        Unless ``force``, a snapshot closer than ``snapshot_dt`` to the last stored one is
        skipped; a repeat of the last stored time and state is always skipped.
        """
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
        """The recorded rows as arrays."""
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
    """The TransientResult of a run ending with ``status`` (a key of STATUS_MESSAGES)."""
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


NEWTON_GROW = 10
"""At most this many Newton iterations in a step: the next dt may grow by dt_growth."""
NEWTON_HOLD = 16
"""At most this many (and more than NEWTON_GROW): dt is held; more: it shrinks by 0.7."""


def next_dt(dt: float, iterations: int, du: float, u_ref: float, opts: TransientOptions) -> float:
    """The step controller: grow dt when Newton is easy and the profile changes little.

    The factor on dt is dt_growth after at most NEWTON_GROW Newton iterations, 1 after at
    most NEWTON_HOLD and 0.7 after more; then at most 0.9 du_rel u_ref / du (but not below
    0.2), so that the largest change du (m/s) of the next step stays near du_rel times
    u_ref (m/s): the accuracy control of the transient.

    The thresholds count exact-Newton iterations. Their number grows only as the log of
    dt (a face that leaves the creeping branch gains a factor ~1.5 in I per iteration,
    whatever the Jacobian), so long steps are cheaper per unit time: the controller lets
    du_rel, not Newton, set dt wherever Newton converges.
    """
    if iterations <= NEWTON_GROW:
        factor = opts.dt_growth
    else:
        factor = 1.0 if iterations <= NEWTON_HOLD else 0.7
    if du > 0.0:
        factor = min(factor, max(0.2, 0.9 * opts.du_rel * u_ref / du))
    return dt * factor


def capped_dt(dt: float, t: float, t_stop: float, dt_max: float | None) -> float:
    """The trial step (s): dt, cut so as not to pass t_stop, and to at most dt_max."""
    dt_cap = min(dt, t_stop - t)
    if dt_max is not None:
        dt_cap = min(dt_cap, dt_max)
    return dt_cap


def advance(
    col: MomentumColumn,
    dt: float,
    force_scale: float,
    last_rate: FloatArray | None,
    opts: TransientOptions,
) -> tuple[bool, int, float, int, FloatArray]:
    """One implicit (backward Euler) step of ``col`` from its current profile.

    The Newton guess extrapolates the last accepted step linearly (``last_rate``, m/s^2).
    On failure the profile is restored. Returns (ok, Newton iterations, residual, linear
    solves, the profile before the step).
    """
    u_prev = col.x.copy()
    col.x_old = u_prev
    guess = None if last_rate is None else u_prev + dt * last_rate
    ok, nit, nres, nsolve = col.step(
        dt, force_scale, opts.newton_rtol, opts.max_newton, guess=guess
    )
    if not ok:
        col.x = u_prev
    return ok, nit, nres, nsolve, u_prev


def step_balance(
    u_prev: FloatArray, u_new: FloatArray, dt: float, rho: float, dz: float, force_scale: float
) -> tuple[FloatArray, float, float, float]:
    """Rate (m/s^2), largest change du (m/s), column momentum change rho sum(du) dz / dt
    (Pa) and the steady residual rho max|du| / dt / force_scale of an accepted step."""
    delta = u_new - u_prev
    du = float(np.max(np.abs(delta)))
    return delta / dt, du, rho * float(np.sum(delta)) * dz / dt, rho * du / dt / force_scale


# ----------------------------------------------------------------------------- the run

Outcome = tuple[str, str]
"""How a run ends: ``(status, detail)``, a key of STATUS_MESSAGES and what its message adds."""


@dataclass(frozen=True)
class ImplicitStep:
    """A tried implicit step: its size dt (s), force scale (N/m^3), whether Newton
    converged, its iterations, final residual (over the force scale) and linear solves,
    and the profile u_prev (m/s) it started from."""

    accepted: bool
    dt: float
    force_scale: float
    iterations: int
    residual: float
    solves: int
    u_prev: FloatArray


@dataclass(eq=False)
class TransientRun:
    """The state a transient run carries from step to step, and the bookkeeping the
    drivers share: time t (s), the next trial step dt (s), the rate of the last accepted
    step (m/s^2, the Newton guess extrapolates it) and the Newton and linear-solve counters.

    ``t0`` is the inertial time (s) that scales dt_initial and the smallest dt,
    ``u_scale`` the velocity scale (m/s) of the change-per-step control (next_dt).
    """

    geometry: str
    col: MomentumColumn
    rec: Recorder
    opts: TransientOptions
    t0: float
    t_stop: float
    u_scale: float
    thresholds: dict[str, float]
    t: float = 0.0
    dt: float = 0.0
    last_rate: FloatArray | None = None
    n_newton: int = 0
    n_fipy: int = 0
    wall0: float = field(default_factory=time.perf_counter)

    def begin(self, u0: FloatArray, alpha_deg: float, state: str) -> None:
        """Start at t = 0 from the profile u0 (m/s), stored as the first snapshot."""
        self.col.x = u0.copy()
        self.rec.snapshot(self.t, alpha_deg, state, u0, force=True)
        self.dt = self.opts.dt_initial * self.t0

    def out_of_steps(self) -> Outcome | None:
        """'not_converged' once max_steps steps are recorded, else None."""
        if len(self.rec.rows) >= self.opts.max_steps:
            return "not_converged", f"max_steps={self.opts.max_steps} reached at t={self.t:.6g} s"
        return None

    def time_is_up(self) -> bool:
        """True once t reaches t_stop (to a relative 1e-12)."""
        return self.t >= self.t_stop * (1.0 - 1e-12)

    def capped_dt(self) -> float:
        """The next trial step (s): dt, cut to land on t_stop and to at most dt_max."""
        return capped_dt(self.dt, self.t, self.t_stop, self.opts.dt_max)

    def implicit_step(self, dt: float, force_scale: float) -> ImplicitStep:
        """Try one backward-Euler step of dt (s) from the current profile (see advance)."""
        ok, nit, nres, nsolve, u_prev = advance(
            self.col, dt, force_scale, self.last_rate, self.opts
        )
        self.n_newton += nit
        self.n_fipy += nsolve
        return ImplicitStep(ok, dt, force_scale, nit, nres, nsolve, u_prev)

    def reject(self, step: ImplicitStep) -> Outcome | None:
        """After a failed Newton solve: retry with dt / 4, or end 'failed' below 1e-9 t0."""
        self.dt = step.dt * 0.25
        if self.dt < 1e-9 * self.t0:
            return "failed", f"at t={self.t:.6g} s, Newton residual {step.residual:.3g}"
        return None

    def accept(
        self, step: ImplicitStep, *, alpha_deg: float, flowing: bool, driving: float
    ) -> tuple[FloatArray, float]:
        """Advance t by an accepted step, record its diagnostics (one StepHistory row,
        ``driving`` in Pa) and choose the next dt. Returns the new profile (m/s) and the
        steady residual max|rho du/dt| over the force scale."""
        self.t += step.dt
        u_new = self.col.x.copy()
        self.last_rate, du, mom, sres = step_balance(
            step.u_prev, u_new, step.dt, self.col.rho, self.col.dz, step.force_scale
        )
        basal = self.col.basal_stress(u_new)
        self.rec.rows.append((self.t, step.dt, alpha_deg, flowing, step.iterations, step.residual,
                              sres, float(u_new[-1]), float(np.mean(u_new)), basal, driving,
                              mom))  # fmt: skip
        u_ref = max(float(np.max(np.abs(u_new))), 0.01 * self.u_scale)
        self.dt = next_dt(step.dt, step.iterations, du, u_ref, self.opts)
        return u_new, sres

    def interrupt(self, alpha_deg: float, state: str) -> Outcome:
        """On KeyboardInterrupt: store the current profile and end 'interrupted'."""
        self.rec.snapshot(self.t, alpha_deg, state, self.col.x, force=True)
        return "interrupted", f"at t={self.t:.6g} s after {len(self.rec.rows)} steps"

    def finish(self, status: str, detail: str = "") -> TransientResult:
        """The result of the run, ending with ``status``."""
        return build_result(
            status, detail, geometry=self.geometry, col=self.col, rec=self.rec,
            n_newton=self.n_newton, n_fipy=self.n_fipy, t_start=self.wall0,
            thresholds=self.thresholds, options=self.opts,
        )  # fmt: skip
