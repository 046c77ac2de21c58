r"""Event-driven hybrid integrator of the single grain on a bumpy line.

Solves the seed's eq. (2) (Andreotti 2007, EPL 79, 34001) as a hybrid system:

* flights are exact parabolas; impacts are roots of a quartic (:mod:`core_grain.flight`);
* contact phases (rolling, sliding) are integrated with events located by root
  finding (:mod:`core_grain.rolling`);
* collisions are instantaneous maps with restitution e and the Coulomb impulse
  (:mod:`core_grain.contact`); a grain reaching a hollow collides with the next grain
  (binary collisions only).

Two thresholds end what would otherwise be an infinite sequence of events, both
documented and exposed as parameters:

* ``zeno_velocity``: a bounce whose normal velocity after impact is below it ends a
  chattering (inelastic-collapse) sequence; the grain is put in contact, r' = 0.
  The neglected bounces would last about 2 zeno_velocity / (N (1 - e)).
* ``rest_speed`` (default 1e-6): a grain in a hollow (touching two grains) whose speed
  after a collision is below it is at rest there; for mu <= mu_s it is trapped (the run
  ends with status "trapped"), otherwise it starts rolling up the downstream grain. The
  excursion such a grain could still make is below rest_speed^2 / (2 a) ~ 1e-12 d for a
  restoring acceleration a of order 0.1 (it grows as mu -> mu_s).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from core_grain import flight
from core_grain.contact import COLLISION_RULES, collide, normal_force, rolling_torque
from core_grain.contact_phase import ROLL, SLIDE, PhaseEnd
from core_grain.geometry import nearest_grain, unit_vectors
from core_grain.params import GrainParams
from core_grain.rolling import integrate_phase

MESSAGES = {
    "completed": "reached t_end",
    "trapped": "grain at rest in a hollow with mu <= mu_s (solid state, branch 1)",
    "max_events": "stopped after max_events events",
    "stopped": "stopped by the stop condition",
}

FLIGHT, REST = "flight", "rest"
MODE_CODES = {FLIGHT: 0, ROLL: 1, SLIDE: 2, REST: 3}


@dataclass(frozen=True)
class Event:
    """A discrete event: time, kind, line grain involved and Cartesian state after it."""

    t: float
    kind: str
    grain: int
    x: float
    y: float
    vx: float
    vy: float
    omega: float


@dataclass(frozen=True)
class Segment:
    """A smooth piece of trajectory between two events."""

    kind: str  # flight | roll | slide | rest
    t0: float
    t1: float
    grain: int  # line grain in contact (contact phases), -1 in flight
    p0: tuple[float, float] = (0.0, 0.0)  # flight / rest: start position
    v0: tuple[float, float] = (0.0, 0.0)  # flight: start velocity
    omega: float = 0.0
    sol: object = None  # contact: dense output of (theta, w, omega, int cos)
    y_integral: float | None = 0.0  # integral of y dt; None: computed on demand

    def height_integral(self) -> float:
        """Integral of the height y dt over the segment (for orbit averages)."""
        if self.y_integral is not None:
            return self.y_integral
        return self.sol.height_integral()


@dataclass(frozen=True)
class Trajectory:
    """Result of :func:`simulate`: segments, events, final state and status.

    Evaluate ``x(t)``, ``y(t)``, the contact mode and the coarse-grained velocity on any
    time grid with :meth:`positions`, :meth:`modes` and
    :func:`core_grain.observables.coarse_velocity`.
    """

    params: GrainParams
    segments: tuple[Segment, ...]
    events: tuple[Event, ...]
    t_end: float
    final: tuple[float, float, float, float, float]  # x, y, vx, vy, omega
    status: str
    message: str
    rtol: float
    counts: dict = field(default_factory=dict)

    @property
    def success(self) -> bool:
        return self.status in ("completed", "trapped", "stopped")

    def _locate(self, t: np.ndarray) -> np.ndarray:
        starts = np.array([s.t0 for s in self.segments])
        return np.clip(np.searchsorted(starts, t, side="right") - 1, 0, len(starts) - 1)

    def _times(self, t) -> np.ndarray:
        t = np.atleast_1d(np.asarray(t, dtype=float))
        if not np.all((t >= -1e-12) & (t <= self.t_end + 1e-12)):  # NaN fails too
            msg = f"t must lie in [0, t_end={self.t_end}] and be finite"
            raise ValueError(msg)
        return t

    def positions(self, t) -> tuple[np.ndarray, np.ndarray]:
        """Centre position (x, y) at times ``t`` (in [0, t_end])."""
        t = self._times(t)
        idx = self._locate(t)
        x = np.empty_like(t)
        y = np.empty_like(t)
        lam, mu = self.params.lam, self.params.mu
        for k in np.unique(idx):
            seg = self.segments[k]
            m = idx == k
            tt = np.clip(t[m], seg.t0, seg.t1)
            if seg.kind == FLIGHT:
                dt = tt - seg.t0
                x[m] = seg.p0[0] + seg.v0[0] * dt + 0.5 * mu * dt * dt
                y[m] = seg.p0[1] + seg.v0[1] * dt - 0.5 * dt * dt
            elif seg.kind == REST:
                x[m], y[m] = seg.p0
            else:
                fast = getattr(seg.sol, "theta", None)  # closed-form phases invert cheaply
                th = fast(tt) if fast is not None else np.atleast_2d(seg.sol(tt))[0]
                x[m] = seg.grain * lam + np.sin(th)
                y[m] = np.cos(th)
        return x, y

    def modes(self, t) -> np.ndarray:
        """Contact mode code at times ``t``: 0 flight, 1 roll, 2 slide, 3 rest."""
        t = self._times(t)
        idx = self._locate(t)
        return np.array([MODE_CODES[self.segments[k].kind] for k in idx])


def _touching(x: float, y: float, lam: float, tol: float = 1e-9) -> list[int]:
    n = nearest_grain(x, lam)
    return [m for m in (n - 1, n, n + 1) if abs(math.hypot(x - m * lam, y) - 1.0) < tol]


class _Run:
    """Mutable state of one integration (kept private; the result is a Trajectory)."""

    def __init__(
        self,
        p: GrainParams,
        rtol: float,
        zeno_velocity: float,
        rest_speed: float,
        rule: str,
        max_events: int,
        stop,
        exact: bool,
    ):
        self.p, self.rtol, self.rule = p, rtol, rule
        self.zeno, self.rest_speed, self.max_events = zeno_velocity, rest_speed, max_events
        self.stop, self.exact = stop, exact
        self.segments: list[Segment] = []
        self.events: list[Event] = []
        self.counts = {"collisions": 0, "flights": 0, "contact_phases": 0, "zeno_cuts": 0}

    def event(self, t, kind, grain, x, y, vx, vy, om) -> bool:
        ev = Event(t, kind, grain, x, y, vx, vy, om)
        self.events.append(ev)
        return self.stop is not None and bool(self.stop(ev))


def simulate(
    params: GrainParams,
    x0: float | None = None,
    y0: float | None = None,
    vx0: float = 0.0,
    vy0: float = 0.0,
    omega0: float = 0.0,
    t_end: float = 10.0,
    *,
    rtol: float = 1e-12,
    zeno_velocity: float = 1e-9,
    rest_speed: float = 1e-6,
    collision_rule: str = "coulomb",
    max_events: int = 100_000,
    stop=None,
    exact_phases: bool = True,
) -> Trajectory:
    """Integrate the grain from a free or touching initial state until ``t_end``.

    Parameters
    ----------
    params : GrainParams
        Model parameters (mu, e, f, j, lam).
    x0, y0 : float
        Initial centre position (d). Default: at rest in the hollow between grains
        0 and 1. The grain may touch line grains but not overlap them.
    vx0, vy0, omega0 : float
        Initial velocity (d sqrt(P d / m)) and spin.
    t_end : float
        Final time (sqrt(m / (P d))), > 0.
    rtol : float
        Tolerance of the contact-phase integration (flights are exact).
    zeno_velocity, rest_speed : float
        Thresholds that end chattering and hollow cascades (module docstring).
    collision_rule : {"coulomb", "printed"}
        Tangential impulse rule (see :mod:`core_grain.contact`).
    max_events : int
        Cap on the number of events.
    stop : callable, optional
        ``stop(event) -> bool``; the run ends (status "stopped") after the first
        event for which it returns True.
    exact_phases : bool
        Energy-conserving contact phases in closed form (default) or by DOP853.

    Returns
    -------
    Trajectory
    """
    p = params
    lam = p.lam
    if x0 is None:
        x0, y0 = 0.5 * lam, math.cos(p.theta_h)
    vals = {
        "x0": x0,
        "y0": y0,
        "vx0": vx0,
        "vy0": vy0,
        "omega0": omega0,
        "t_end": t_end,
        "rtol": rtol,
        "zeno_velocity": zeno_velocity,
        "rest_speed": rest_speed,
    }
    for k, v in vals.items():
        if v is None or not math.isfinite(float(v)):
            msg = f"{k}={v!r} must be a finite number"
            raise ValueError(msg)
    if not t_end > 0:
        msg = f"t_end={t_end} is out of range: t_end must be > 0"
        raise ValueError(msg)
    if not 1e-14 <= rtol <= 1e-3:
        msg = f"rtol={rtol} is out of range: rtol must lie in [1e-14, 1e-3]"
        raise ValueError(msg)
    for k in ("zeno_velocity", "rest_speed"):
        if vals[k] < 0.0:
            msg = f"{k}={vals[k]} is out of range: {k} must be >= 0"
            raise ValueError(msg)
    if collision_rule not in COLLISION_RULES:
        msg = f"collision_rule={collision_rule!r} is unknown: it must be one of {COLLISION_RULES}"
        raise ValueError(msg)
    n0 = nearest_grain(x0, lam)
    dmin = min(math.hypot(x0 - m * lam, y0) for m in (n0 - 1, n0, n0 + 1))
    if dmin < 1.0 - 1e-9 or y0 <= 0.0:
        msg = f"initial position ({x0}, {y0}) overlaps a line grain: centre distance must be >= 1"
        raise ValueError(msg)
    run = _Run(
        p, rtol, zeno_velocity, rest_speed, collision_rule, max_events, stop, bool(exact_phases)
    )
    status = _loop(
        run, 0.0, float(x0), float(y0), float(vx0), float(vy0), float(omega0), float(t_end)
    )
    _t, x, y, vx, vy, om = run.final
    return Trajectory(
        p,
        tuple(run.segments),
        tuple(run.events),
        float(t_end),
        (x, y, vx, vy, om),
        status,
        MESSAGES[status],
        rtol,
        run.counts,
    )


def _loop(run: _Run, t, x, y, vx, vy, om, t_end) -> str:
    p = run.p
    lam, mu = p.lam, p.mu
    contact: tuple[int, str, float] | None = None  # (grain, mode, sigma)
    take_off = False  # a take-off event (N = 0 crossing down) starts a flight at once
    contact_grain = -1
    while True:
        if len(run.events) >= run.max_events:
            run.final = (t, x, y, vx, vy, om)
            return "max_events"
        if contact is None:
            touching = _touching(x, y, lam)
            osculating = None
            if take_off:  # the parabola osculates the circle it leaves (N = 0)
                outcome = ("flight", x, y, vx, vy, om, -1, "", 0.0)
                osculating = contact_grain
                take_off = False
            else:
                outcome = _resolve(run, t, x, y, vx, vy, om, touching)
            if outcome[0] == "stopped":
                run.final = (t, *outcome[1:])
                return "stopped"
            if outcome[0] == "trapped":
                _, x, y, vx, vy, om = outcome
                run.segments.append(Segment(REST, t, t_end, -1, (x, y), y_integral=y * (t_end - t)))
                run.final = (t_end, x, y, 0.0, 0.0, om)
                return "trapped"
            kind, x, y, vx, vy, om, grain, mode, sigma = outcome
            if kind == "contact":
                contact = (grain, mode, sigma)
                continue
            # flight
            start = tuple(_touching(x, y, lam))
            dt, n = flight.next_impact((x, y), (vx, vy), mu, lam, start, osculating)
            t1 = min(t + dt, t_end)
            run.segments.append(
                Segment(
                    FLIGHT,
                    t,
                    t1,
                    -1,
                    (x, y),
                    (vx, vy),
                    om,
                    y_integral=y * (t1 - t) + 0.5 * vy * (t1 - t) ** 2 - (t1 - t) ** 3 / 6.0,
                )
            )
            run.counts["flights"] += 1
            x, y, vx, vy = flight.position((x, y), (vx, vy), mu, t1 - t)
            t = t1
            if t >= t_end:
                run.final = (t, x, y, vx, vy, om)
                return "completed"
            # snap onto the contact circle (round-off only: the root is polished)
            r = math.hypot(x - n * lam, y)
            x, y = n * lam + (x - n * lam) / r, y / r
            continue
        grain, mode, sigma = contact
        th = math.atan2(x - grain * lam, y)
        (_, _), (utx, uty) = unit_vectors(th)
        w = vx * utx + vy * uty
        end: PhaseEnd = integrate_phase(p, mode, sigma, t, th, w, om, t_end, run.rtol, run.exact)
        run.counts["contact_phases"] += 1
        run.segments.append(Segment(mode, t, end.t, grain, sol=end.sol, y_integral=end.y_integral))
        t, th, w, om = end.t, end.theta, end.w, end.omega
        if end.reason == "hollow_fwd":
            th = p.theta_h
        elif end.reason == "hollow_back":
            th = -p.theta_h
        (_, _), (utx, uty) = unit_vectors(th)
        x, y = grain * lam + math.sin(th), math.cos(th)
        vx, vy = w * utx, w * uty
        if end.reason == "t_end":
            run.final = (t, x, y, vx, vy, om)
            return "completed"
        if run.event(t, end.reason, grain, x, y, vx, vy, om):
            run.final = (t, x, y, vx, vy, om)
            return "stopped"
        if end.reason in ("slip", "stick"):
            # At slip onset the cone is saturated: slide the way the rolling torque pulls.
            # At a stick, roll if the cone allows it, otherwise the slip reverses.
            t_roll = rolling_torque(th, p.mu, p.j)
            n_force = normal_force(th, w, p.mu)
            if end.reason == "stick" and abs(t_roll) < p.f * n_force:
                contact = (grain, ROLL, 0.0)
            else:
                contact = (grain, SLIDE, -math.copysign(1.0, t_roll))
            continue
        contact = None  # take-off or hollow: resolve collisions / flight from here
        take_off = end.reason == "takeoff"
        contact_grain = grain


def _contact_mode(p: GrainParams, grain: int, th: float, w: float, om: float):
    """Contact phase that starts at (th, w, om) on r = 1, or None if the grain takes off."""
    n_force = normal_force(th, w, p.mu)
    if n_force <= 0.0:
        return None
    if p.f == 0.0:
        return (grain, SLIDE, 0.0)
    s = w - 0.5 * om
    if abs(s) > 1e-12 * max(1.0, abs(w)):
        return (grain, SLIDE, math.copysign(1.0, s))
    t_roll = rolling_torque(th, p.mu, p.j)
    if abs(t_roll) <= p.f * n_force:
        return (grain, ROLL, 0.0)
    return (grain, SLIDE, -math.copysign(1.0, t_roll))


def _resolve(run: _Run, t, x, y, vx, vy, om, touching: list[int]):
    """Collisions at one instant (a cascade in a hollow), then contact or flight."""
    p = run.p
    lam = p.lam
    for _ in range(10_000):
        rds = {}
        for m in touching:
            th = math.atan2(x - m * lam, y)
            (urx, ury), _ = unit_vectors(th)
            rds[m] = vx * urx + vy * ury
        approaching = [m for m in touching if rds[m] < -run.zeno]
        if not approaching:
            break
        m = min(approaching, key=lambda k: rds[k])
        th = math.atan2(x - m * lam, y)
        vx, vy, om, _rd_p, _w_p = collide(th, vx, vy, om, p.e, p.f, p.j, run.rule)
        run.counts["collisions"] += 1
        if run.event(t, "collision", m, x, y, vx, vy, om):
            return ("stopped", x, y, vx, vy, om)
        if len(touching) == 2 and math.hypot(vx, vy) < run.rest_speed:
            vx = vy = 0.0
            break
    else:  # pragma: no cover - guarded by rest_speed
        msg = "collision cascade in a hollow did not end"
        raise RuntimeError(msg)
    # the grain now recedes from (or slides along) every grain it touches
    if len(touching) == 2 and math.hypot(vx, vy) < run.rest_speed:
        # at rest it touches both grains: the hollow itself (the touching test has 1e-9 slack)
        x, y = (min(touching) + 0.5) * lam, math.cos(p.theta_h)
        if p.mu <= p.mu_s:
            run.event(t, "trapped", touching[0], x, y, 0.0, 0.0, om)
            return ("trapped", x, y, 0.0, 0.0, om)
        down = max(touching)  # roll up the downstream grain from rest
        th = math.atan2(x - down * lam, y)
        mode = _contact_mode(p, down, th, 0.0, om if p.f == 0.0 else 0.0)
        return ("contact", x, y, 0.0, 0.0, om if p.f == 0.0 else 0.0, *mode)
    for m in touching:
        th = math.atan2(x - m * lam, y)
        (urx, ury), (utx, uty) = unit_vectors(th)
        rd = vx * urx + vy * ury
        if abs(rd) <= run.zeno:
            w = vx * utx + vy * uty
            # moving into the other grain of a hollow along this circle: not a contact
            if len(touching) == 2 and ((th > 0 and w > 0) or (th < 0 and w < 0)):
                continue
            mode = _contact_mode(p, m, th, w, om)
            if mode is not None:
                if rd != 0.0:
                    run.counts["zeno_cuts"] += 1
                return ("contact", x, y, w * utx, w * uty, om, *mode)
    return ("flight", x, y, vx, vy, om, -1, "", 0.0)
