"""The named steps of the event-driven integrator (core_grain.integrator), each tested alone.

Units: d, sqrt(m / (P d)); the body force is (mu, -1) (seed eq. (2)).
"""

import math

import pytest
from scipy.integrate import quad

from core_grain import integrator as ig
from core_grain.contact import normal_force, rolling_torque
from core_grain.contact_phase import ROLL, SLIDE, PhaseEnd
from core_grain.params import GrainParams


def make_run(p: GrainParams, **kw) -> ig._Run:
    """A fresh run with the simulate defaults, overridden by ``kw``."""
    opts = {
        "rtol": 1e-12,
        "zeno_velocity": 1e-9,
        "rest_speed": 1e-6,
        "rule": "coulomb",
        "max_events": 100_000,
        "stop": None,
        "exact": True,
    }
    opts.update(kw)
    return ig._Run(p, **opts)


# ---------------------------------------------------------------- the initial state


@pytest.mark.parametrize(
    ("kw", "match"),
    [
        ({"t_end": 0.0}, "t_end=0.0 is out of range"),
        ({"rtol": 1e-2}, "rtol=0.01 is out of range"),
        ({"rest_speed": -1.0}, "rest_speed=-1.0 is out of range"),
        ({"zeno_velocity": math.inf}, "zeno_velocity=inf must be a finite number"),
        ({"y0": None}, "y0=None must be a finite number"),
        ({"collision_rule": "elastic"}, "collision_rule='elastic' is unknown"),
        ({"x0": 0.0, "y0": 0.99}, r"initial position \(0.0, 0.99\) overlaps a line grain"),
        ({"x0": 0.5, "y0": -2.0}, "overlaps a line grain"),
    ],
)
def test_check_inputs_rejects(kw, match):
    args = {
        "x0": 0.0,
        "y0": 2.0,
        "vx0": 0.0,
        "vy0": 0.0,
        "omega0": 0.0,
        "t_end": 1.0,
        "rtol": 1e-12,
        "zeno_velocity": 1e-9,
        "rest_speed": 1e-6,
        "collision_rule": "coulomb",
    }
    args.update(kw)
    with pytest.raises(ValueError, match=match):
        ig._check_inputs(GrainParams(mu=0.3), **args)


def test_check_inputs_accepts_a_touching_start():
    p = GrainParams(mu=0.3)
    ig._check_inputs(p, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 1e-12, 1e-9, 1e-6, "coulomb")
    ig._check_inputs(p, 0.5, math.cos(p.theta_h), 0.0, 0.0, 0.0, 1.0, 1e-12, 0.0, 0.0, "printed")


# ---------------------------------------------------------------- flights


def test_flight_is_the_free_fall_parabola_until_the_impact():
    p = GrainParams(mu=0.3)
    run = make_run(p)
    x0, y0, vx0, vy0, om = 0.2, 2.5, 0.4, 0.3, 0.7
    status, (t1, x, y, vx, vy, om1) = ig._flight(run, (1.0, x0, y0, vx0, vy0, om), 100.0, None)
    assert status is None
    seg = run.segments[-1]
    assert (seg.kind, seg.t0, seg.t1, seg.p0, seg.v0) == ("flight", 1.0, t1, (x0, y0), (vx0, vy0))
    dt = t1 - 1.0
    assert dt > 0.0
    # v = v0 + (mu, -1) t exactly; the position up to the snap onto the circle
    assert vx == pytest.approx(vx0 + p.mu * dt, abs=1e-14)
    assert vy == pytest.approx(vy0 - dt, abs=1e-14)
    assert x == pytest.approx(x0 + vx0 * dt + 0.5 * p.mu * dt * dt, abs=1e-12)
    assert y == pytest.approx(y0 + vy0 * dt - 0.5 * dt * dt, abs=1e-12)
    assert om1 == om
    # it ends on the unit circle of a line grain, approaching it
    n = round(x / p.lam)
    assert math.hypot(x - n * p.lam, y) == pytest.approx(1.0, abs=1e-15)
    assert (x - n * p.lam) * vx + y * vy < 0.0
    assert run.counts["flights"] == 1


def test_flight_stops_at_t_end_before_the_impact():
    p = GrainParams(mu=0.3)
    run = make_run(p)
    status, (t1, x, y, vx, vy, _om) = ig._flight(run, (0.0, 0.0, 3.0, 0.0, 0.0, 0.0), 0.5, None)
    assert status == "completed"
    assert t1 == 0.5
    assert (x, y, vx, vy) == pytest.approx((0.5 * p.mu * 0.25, 3.0 - 0.125, p.mu * 0.5, -0.5))
    assert run.segments[-1].t1 == 0.5


@pytest.mark.parametrize(("y0", "vy0", "dt"), [(2.0, 0.0, 1.0), (1.2, 0.8, 0.37), (3.0, -1.5, 2.1)])
def test_flight_height_integral_is_the_integral_of_the_parabola(y0, vy0, dt):
    exact = quad(lambda t: y0 + vy0 * t - 0.5 * t * t, 0.0, dt)[0]
    assert ig._flight_height_integral(y0, vy0, dt) == pytest.approx(exact, rel=1e-13, abs=1e-15)


# ---------------------------------------------------------------- collisions


@pytest.mark.parametrize("e", [0.0, 0.5, 1.0])
def test_collision_reverses_the_normal_velocity_by_e(e):
    p = GrainParams(mu=0.3, e=e, f=0.0)
    run = make_run(p)
    th = 0.3  # on the circle of grain 0, falling straight down
    x, y = math.sin(th), math.cos(th)
    stopped, vx, vy, om = ig._collisions(run, 0.0, x, y, 0.0, -1.0, 0.2, [0])
    assert not stopped
    rd_minus, w_minus = -math.cos(th), math.sin(th)  # v = (0, -1) on (u_r, u_t)
    rd_plus = vx * math.sin(th) + vy * math.cos(th)
    w_plus = vx * math.cos(th) - vy * math.sin(th)
    assert rd_plus == pytest.approx(-e * rd_minus, abs=1e-15)
    assert w_plus == pytest.approx(w_minus, abs=1e-15)  # f = 0: no tangential impulse
    assert om == 0.2
    assert run.counts["collisions"] == 1
    assert [ev.kind for ev in run.events] == ["collision"]


def test_collision_cascade_in_a_hollow_ends_with_no_grain_approaching():
    p = GrainParams(mu=0.3, e=0.0, f=0.0)
    run = make_run(p)
    x, y = 0.5 * p.lam, math.cos(p.theta_h)  # the hollow between grains 0 and 1
    stopped, vx, vy, _om = ig._collisions(run, 0.0, x, y, 0.0, -0.5, 0.0, [0, 1])
    assert not stopped
    assert run.counts["collisions"] == 2  # grain 0, then grain 1 (e = 0: v along each circle)
    for m in (0, 1):
        th = math.atan2(x - m * p.lam, y)
        assert vx * math.sin(th) + vy * math.cos(th) >= -1e-15


def test_collision_cascade_in_a_hollow_ends_at_rest_below_rest_speed():
    p = GrainParams(mu=0.3, e=0.0, f=0.0)
    run = make_run(p, rest_speed=0.2)  # |v| = 0.25 after the first collision, 0.125 after
    x, y = 0.5 * p.lam, math.cos(p.theta_h)
    stopped, vx, vy, _om = ig._collisions(run, 0.0, x, y, 0.0, -0.5, 0.0, [0, 1])
    assert not stopped
    assert (vx, vy) == (0.0, 0.0)
    assert run.counts["collisions"] == 2


def test_collisions_honour_the_stop_condition():
    p = GrainParams(mu=0.3, e=0.5)
    run = make_run(p, stop=lambda ev: ev.kind == "collision")
    stopped, *_ = ig._collisions(run, 0.0, 0.0, 1.0, 0.0, -1.0, 0.0, [0])
    assert stopped


# ---------------------------------------------------------------- stopping rules


def test_out_of_events_at_the_cap():
    run = make_run(GrainParams(), max_events=2)
    assert not ig._out_of_events(run)
    run.event(0.0, "collision", 0, 0.0, 1.0, 0.0, 0.0, 0.0)
    assert not ig._out_of_events(run)
    run.event(0.1, "collision", 0, 0.0, 1.0, 0.0, 0.0, 0.0)
    assert ig._out_of_events(run)


def test_simulate_stops_at_max_events():
    tr = ig.simulate(GrainParams(mu=0.3), 0.0, 2.0, 0.5, 0.0, 0.0, 100.0, max_events=7)
    assert tr.status == "max_events"
    assert len(tr.events) == 7


def test_rest_rule_needs_a_hollow_and_a_small_speed():
    run = make_run(GrainParams(), rest_speed=1e-6)
    assert ig._at_rest(run, [0, 1], 1e-7, 0.0)
    assert not ig._at_rest(run, [0, 1], 1e-6, 0.0)
    assert not ig._at_rest(run, [0], 0.0, 0.0)  # on one grain it can still roll off


def test_rest_in_hollow_traps_below_mu_s():
    p = GrainParams(mu=0.3)
    assert p.mu <= p.mu_s
    run = make_run(p)
    status, state, contact = ig._rest_in_hollow(run, 2.0, 0.4, [3, 4], 10.0)
    y_h = math.cos(p.theta_h)
    assert status == "trapped"
    assert contact is None
    assert state == (10.0, 3.5 * p.lam, y_h, 0.0, 0.0, 0.4)
    seg = run.segments[-1]
    assert (seg.kind, seg.t0, seg.t1, seg.p0) == ("rest", 2.0, 10.0, (3.5 * p.lam, y_h))
    assert seg.y_integral == pytest.approx(8.0 * y_h, rel=1e-15)
    assert run.events[-1].kind == "trapped"


@pytest.mark.parametrize(("f", "mode"), [(0.0, SLIDE), (0.5, ROLL)])
def test_rest_in_hollow_above_mu_s_climbs_the_downstream_grain(f, mode):
    p = GrainParams(mu=0.7, f=f)
    assert p.mu > p.mu_s
    run = make_run(p)
    status, state, contact = ig._rest_in_hollow(run, 2.0, 0.4, [3, 4], 10.0)
    assert status is None
    assert contact[:2] == (4, mode)
    assert state[0] == 2.0
    assert state[3:5] == (0.0, 0.0)
    assert state[5] == (0.4 if f == 0.0 else 0.0)  # with friction it starts without spin
    assert not run.segments


def test_zeno_rule_turns_a_graze_into_a_contact():
    p = GrainParams(mu=0.3, f=0.0)
    run = make_run(p, zeno_velocity=1e-6)
    th = -0.2
    (urx, ury), (utx, uty) = (math.sin(th), math.cos(th)), (math.cos(th), -math.sin(th))
    w, rd = 0.3, -5e-7  # sliding along grain 0 with a tiny normal velocity
    vx, vy = w * utx + rd * urx, w * uty + rd * ury
    contact, vx1, vy1 = ig._zeno_contact(run, math.sin(th), math.cos(th), vx, vy, 0.0, [0])
    assert contact == (0, SLIDE, 0.0)
    assert vx1 * urx + vy1 * ury == pytest.approx(0.0, abs=1e-16)  # r' cut to 0
    assert vx1 * utx + vy1 * uty == pytest.approx(w, abs=1e-15)
    assert run.counts["zeno_cuts"] == 1
    # a bounce faster than the threshold is no contact
    vx, vy = w * utx + 1e-5 * urx, w * uty + 1e-5 * ury
    assert ig._zeno_contact(run, math.sin(th), math.cos(th), vx, vy, 0.0, [0]) is None


# ---------------------------------------------------------------- contact phases


def test_contact_mode_choices():
    p = GrainParams(mu=0.3, f=0.5, j=0.1)
    assert ig._contact_mode(p, 0, 0.0, 1.5, 3.0) is None  # N = 1 - w^2 < 0: take-off
    assert ig._contact_mode(GrainParams(mu=0.3), 0, 0.1, 0.2, 0.0) == (0, SLIDE, 0.0)
    assert ig._contact_mode(p, 2, 0.1, 0.2, 0.0) == (2, SLIDE, 1.0)  # slip s = w - om/2 > 0
    assert ig._contact_mode(p, 2, 0.1, 0.2, 1.0) == (2, SLIDE, -1.0)
    assert ig._contact_mode(p, 2, 0.1, 0.2, 0.4) == (2, ROLL, 0.0)  # no slip, inside the cone
    weak = GrainParams(mu=0.3, f=0.01, j=0.1)
    t_roll = rolling_torque(0.1, weak.mu, weak.j)
    assert abs(t_roll) > weak.f * normal_force(0.1, 0.2, weak.mu)
    assert ig._contact_mode(weak, 2, 0.1, 0.2, 0.4) == (2, SLIDE, -math.copysign(1.0, t_roll))


def test_after_slip_or_stick():
    p = GrainParams(mu=0.3, f=0.5, j=0.1)
    t_roll = rolling_torque(0.1, p.mu, p.j)
    assert abs(t_roll) < p.f * normal_force(0.1, 0.2, p.mu)
    assert ig._after_slip_or_stick(p, 1, "stick", 0.1, 0.2) == (1, ROLL, 0.0)
    # at slip onset it slides the way the rolling torque pulls, whatever the cone says
    slide = (1, SLIDE, -math.copysign(1.0, t_roll))
    assert ig._after_slip_or_stick(p, 1, "slip", 0.1, 0.2) == slide
    weak = GrainParams(mu=0.3, f=0.01, j=0.1)
    assert ig._after_slip_or_stick(weak, 1, "stick", 0.1, 0.2)[1] == SLIDE


@pytest.mark.parametrize(("reason", "sign"), [("hollow_fwd", 1.0), ("hollow_back", -1.0)])
def test_phase_end_state_puts_a_hollow_exactly_at_theta_h(reason, sign):
    p = GrainParams(mu=0.3, lam=1.2)
    end = PhaseEnd(3.0, sign * p.theta_h * (1 - 1e-13), 0.4, 0.8, 0.0, reason, None, 1.0)
    th, (t, x, y, vx, vy, om) = ig._phase_end_state(p, 5, end)
    assert th == sign * p.theta_h
    assert (t, om) == (3.0, 0.8)
    assert (x, y) == (5 * p.lam + math.sin(th), math.cos(th))
    assert math.hypot(vx, vy) == pytest.approx(0.4, rel=1e-15)
    assert vx * math.sin(th) + vy * math.cos(th) == pytest.approx(0.0, abs=1e-16)  # tangent


def test_contact_phase_takeoff_hands_over_the_grain_left():
    p = GrainParams(mu=0.3)
    run = make_run(p)
    th = -0.2  # fast over the top of grain 0: the grain takes off
    w = 0.9
    state = (0.0, math.sin(th), math.cos(th), w * math.cos(th), -w * math.sin(th), 0.0)
    status, (t, x, y, _vx, _vy, _om), contact, leaving = ig._contact_phase(
        run, state, (0, SLIDE, 0.0), 50.0
    )
    assert status is None
    assert contact is None
    assert leaving == 0
    assert run.events[-1].kind == "takeoff"
    assert t > 0.0
    assert math.hypot(x, y) == pytest.approx(1.0, abs=1e-15)
    assert run.counts["contact_phases"] == 1
