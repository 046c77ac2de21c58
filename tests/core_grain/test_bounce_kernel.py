"""The compiled free stretches (core_grain.bounce_kernel) against the Python event loop.

The kernel runs passes of collisions and flights in compiled code and hands back every
other pass; the Python loop replays its events. The two must give the same run bit for
bit: same events (times, grains, states), same segments, final state, status and counts.
"""

import math
import os
import subprocess
import sys

import numpy as np
import pytest

import core_grain.integrator as integ
from core_grain import orbits
from core_grain.integrator import simulate
from core_grain.params import GrainParams

pytestmark = pytest.mark.skipif(
    integ._bounce_kernel() is None, reason="no compiled kernel (GRANFLOW_PURE_PYTHON=1)"
)


def fingerprint(tr):
    """Everything a run returns, as plain values compared with == (bit for bit)."""
    segs = [
        (s.kind, s.t0, s.t1, s.grain, s.p0, s.v0, s.omega, s.y_integral, s.sol is None)
        for s in tr.segments
    ]
    return tr.events, segs, tr.final, tr.status, tr.counts


def both(p, start, t_end, **kw):
    a = simulate(p, *start, t_end=t_end, **kw)
    b = simulate(p, *start, t_end=t_end, compiled=False, **kw)
    return a, b


def pushed(kw):
    p = GrainParams(**kw)
    return p, (*orbits.push_state(p), 0.0)


# tests/core_grain/test_flight.py RUNS, and a grid over e, f, lam
RUNS = [
    {"mu": 0.3, "e": 0.0, "f": 0.0},
    {"mu": 0.3, "e": 0.0, "f": 10.0},
    {"mu": 0.3, "e": 0.5, "f": 0.25, "j": 0.1},
    {"mu": 0.45, "e": 0.9, "f": 0.0},
    {"mu": 0.2, "e": 1.0, "f": 0.0},
    {"mu": 0.6, "e": 0.3, "f": 0.5, "lam": 1.3},
    {"mu": 1.0, "e": 0.6, "f": 0.2, "lam": 1.3},
] + [
    {"mu": mu, "e": e, "f": f, "lam": lam}
    for mu in (0.2, 0.3, 0.45)
    for e in (0.0, 0.5, 0.9)
    for f in (0.0, 0.25)
    for lam in (1.0, 1.3)
]


@pytest.mark.parametrize("kw", RUNS)
def test_compiled_run_is_the_python_loop_bit_for_bit(kw):
    p, start = pushed(kw)
    a, b = both(p, start, 60.0)
    assert fingerprint(a) == fingerprint(b)
    assert len(a.events) >= 5


@pytest.mark.parametrize("rule", ["coulomb", "printed"])
def test_collision_rules_and_thresholds(rule):
    p, start = pushed({"mu": 0.3, "e": 0.5, "f": 0.25})
    for zeno, rest in ((1e-9, 1e-6), (1e-4, 1e-3), (1e-12, 1e-8), (0.0, 0.0)):
        kw = {"collision_rule": rule, "zeno_velocity": zeno, "rest_speed": rest}
        assert outcome(p, start, 40.0, True, **kw) == outcome(p, start, 40.0, False, **kw)


def outcome(p, start, t_end, compiled, **kw):
    """The run's fingerprint, or the error it raised (zeno = rest = 0: a hollow cascade
    that never ends)."""
    try:
        return fingerprint(simulate(p, *start, t_end=t_end, compiled=compiled, **kw))
    except RuntimeError as err:
        return str(err)


@pytest.mark.parametrize(
    ("kw", "vel"),
    [
        ({"mu": 0.0, "e": 0.9, "f": 0.0, "lam": 1.999}, (0.0, -1.0)),  # 90-collision cascade
        ({"mu": 0.0, "e": 0.9, "f": 0.0, "lam": 1.9999}, (0.3, -1.0)),  # 3500: Python's
        ({"mu": 0.0, "e": 0.99, "f": 0.3, "lam": 1.9999}, (0.0, -1.0)),
        ({"mu": 0.7, "e": 0.5, "f": 0.25, "lam": 1.9}, (0.0, -1.0)),  # rest, then rolls out
    ],
)
def test_hollow_cascades_and_rest(kw, vel):
    """Cascades in a hollow, longer than a batch's margin or buffer, and the rest rule."""
    p = GrainParams(**kw)
    start = (0.5 * p.lam, math.cos(p.theta_h), *vel, 0.0)
    a, b = both(p, start, 5.0)
    assert fingerprint(a) == fingerprint(b)


def test_full_buffers(monkeypatch):
    """Batches of the smallest size (2 MARGIN rows): many FULL hand-backs, same run."""
    monkeypatch.setattr(integ, "_BATCH_MIN", 1)
    monkeypatch.setattr(integ, "_BATCH_MAX", 1)
    for kw in ({"mu": 0.2, "e": 0.9, "f": 0.0, "lam": 1.3}, {"mu": 0.3, "e": 0.5, "f": 0.0}):
        p, start = pushed(kw)
        a, b = both(p, start, 200.0)
        assert len(a.events) > 1000
        assert fingerprint(a) == fingerprint(b)
    p = GrainParams(mu=0.0, e=0.9, f=0.0, lam=1.999)  # a 90-collision cascade in 128 rows
    start = (0.5 * p.lam, math.cos(p.theta_h), 0.0, -1.0, 0.0)
    a, b = both(p, start, 5.0)
    assert fingerprint(a) == fingerprint(b)


@pytest.mark.parametrize("k", [1, 2, 7, 64, 129, 500])
def test_stop_mid_batch(k):
    """A stop condition that asks to stop at the k-th event: the run ends there, with the
    events, segments and counts up to it, and the state after that event."""
    p, start = pushed({"mu": 0.2, "e": 0.9, "f": 0.0, "lam": 1.3})
    seen = {}

    def stop(ev):
        seen["n"] = seen.get("n", 0) + 1
        return seen["n"] == k

    a = simulate(p, *start, t_end=200.0, stop=stop)
    n_a = seen.pop("n")
    b = simulate(p, *start, t_end=200.0, stop=stop, compiled=False)
    assert n_a == seen["n"] == k  # called once per event, in order, up to the stop
    assert a.status == "stopped"
    assert fingerprint(a) == fingerprint(b)
    ev = a.events[-1]
    assert a.final == (ev.x, ev.y, ev.vx, ev.vy, ev.omega)


def test_max_events():
    p = GrainParams(mu=0.3, e=0.5, f=0.25)
    start = (*orbits.push_state(p), 0.0)
    for n in (1, 3, 17, 100, 101, 1000):
        a, b = both(p, start, 200.0, max_events=n)
        assert fingerprint(a) == fingerprint(b)


def _orbit_calls(q):
    full = np.array([0.3, -0.2, 0.8, 0.5])
    im = orbits.return_map(q, full)
    x0, y0, vx0, vy0 = orbits.push_state(q)
    states, times, status = orbits.first_impacts(q, x0, y0, vx0, vy0, 0.0, 200, 2000.0)
    segs = [(s.kind, s.t0, s.t1, s.y_integral) for s in im.segments]
    return im.z.tolist(), im.period, im.status, segs, states.tolist(), times.tolist(), status


@pytest.mark.parametrize("kw", [{"e": 0.5, "f": 0.25}, {"e": 0.0, "f": 0.01}, {"e": 0.9}])
def test_orbit_stop_rules(kw, monkeypatch):
    """The stop conditions of orbits.return_map (first collision on another grain) and
    orbits.first_impacts (first impact on each new grain, escape, periodic repeat)."""
    for mu in (0.2, 0.3, 0.45):
        q = GrainParams(mu=mu, **kw)
        with_kernel = _orbit_calls(q)
        with monkeypatch.context() as m:
            m.setitem(integ._BOUNCE, "kernel", None)
            m.setitem(integ._BOUNCE, "loaded", True)
            assert integ._bounce_kernel() is None
            without = _orbit_calls(q)
        assert with_kernel == without


def test_kernel_stall_guard_and_cap_hand_back():
    """At the stall guard's limit, or with the events at their cap, the kernel does no
    pass: the Python loop raises or ends the run."""
    from core_grain import bounce_kernel as bk
    from core_grain.flight_kernel import _NONE

    prm = np.zeros(bk.N_PARAMS)
    prm[bk.P_MU], prm[bk.P_E], prm[bk.P_J], prm[bk.P_LAM] = 0.3, 0.5, 0.05, 1.0
    prm[bk.P_ZENO], prm[bk.P_REST], prm[bk.P_TEND] = 1e-9, 1e-6, 10.0
    prm[bk.P_QLO], prm[bk.P_QHI] = -math.inf, math.inf  # no stop condition
    ev, ev_seg, seg = integ._buffers(bk, 256)
    start = np.zeros(bk.ST_SIZE)
    start[:6] = [1.0, 0.3, 5.0, 0.1, 0.0, 0.0]
    for n_events, still in ((0, integ._STALL_STEPS), (100, 0)):
        st = start.copy()
        out = bk.bounce_kernel(st, _NONE, prm, n_events, 100, 1.0, still, 10_000, ev, ev_seg, seg)
        assert out[:3] == (bk.HANDBACK, 0, 0)
        assert np.array_equal(st, start)
    st = start.copy()  # and otherwise it runs to t_end
    out = bk.bounce_kernel(st, _NONE, prm, 0, 10**6, 0.0, 0, 10_000, ev, ev_seg, seg)
    assert out[0] == bk.COMPLETED
    assert st[0] == 10.0
    assert out[1] > 3
    first = ev[0].copy()
    prm[bk.P_QLO] = prm[bk.P_QHI] = first[1]  # a stop that only watches other grains
    st = start.copy()
    out = bk.bounce_kernel(st, _NONE, prm, 0, 10**6, 0.0, 0, 10_000, ev, ev_seg, seg)
    assert out[0] == bk.LOUD  # back after the pass with the first such collision
    grains = ev[: out[1], 1]
    assert np.all(grains[:-1] == first[1])
    assert grains[-1] != first[1]
    assert out[2] == ev_seg[out[1] - 1] + 1  # that pass's flight is done, no more


def test_py_hypot_is_math_hypot():
    from core_grain import bounce_kernel as bk

    assert bk.hypot_matches_python(n=50_000, seed=7)


def test_pure_python_disables_the_kernel():
    code = (
        "import sys\n"
        "from core_grain import integrator, orbits\n"
        "from core_grain.params import GrainParams\n"
        "p = GrainParams(mu=0.3, e=0.5, f=0.25)\n"
        "tr = integrator.simulate(p, *orbits.push_state(p), 0.0, 20.0)\n"
        "assert len(tr.events) > 5\n"
        "assert integrator._bounce_kernel() is None\n"
        "assert 'core_grain.bounce_kernel' not in sys.modules\n"
        "assert 'numba' not in sys.modules\n"
        "print('ok')\n"
    )
    env = {**os.environ, "GRANFLOW_PURE_PYTHON": "1"}
    out = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=False
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "ok"


def test_replayed_objects_are_the_dataclasses():
    """The replay's fast constructors build the same Event and Segment objects."""
    from dataclasses import fields

    from core_grain.integrator import FLIGHT, Event, Segment

    seg = integ._flight_segment(1.0, 2.0, 0.1, 0.9, 0.2, 0.3, 0.4, 0.5)
    ref = Segment(FLIGHT, 1.0, 2.0, -1, (0.1, 0.9), (0.2, 0.3), 0.4, y_integral=0.5)
    assert seg == ref
    assert list(vars(seg)) == [f.name for f in fields(Segment)]
    assert hash(seg.p0) == hash(ref.p0)
    p, start = pushed({"mu": 0.3, "e": 0.5, "f": 0.25})
    tr = simulate(p, *start, t_end=20.0)
    ev = tr.events[0]
    assert type(ev) is Event
    assert list(vars(ev)) == [f.name for f in fields(Event)]
    assert ev == Event(*(getattr(ev, f.name) for f in fields(Event)))
    assert hash(ev) == hash(Event(*(getattr(ev, f.name) for f in fields(Event))))


@pytest.mark.parametrize("compiled", [True, False])
def test_record_false_and_quiet_grains(compiled):
    """record=False keeps no events or segments but the same status, final state and
    counts; a stop condition's quiet_grains only spares calls that would return False."""
    p, start = pushed({"mu": 0.3, "e": 0.5, "f": 0.25})  # ~7 collisions a grain
    calls = {"loud": [], "quiet": []}

    def make(name, quiet):
        seen = {"max": 0}

        def stop(ev):
            calls[name].append(ev)
            if ev.kind == "collision" and ev.grain > seen["max"]:
                seen["max"] = ev.grain
                if quiet:
                    stop.quiet_grains = (-(2**62), ev.grain)
                return ev.grain >= 40
            return False

        if quiet:
            stop.quiet_grains = (-(2**62), 0)
        return stop

    ref = simulate(p, *start, t_end=500.0, stop=make("loud", False), compiled=False)
    for record in (True, False):
        calls["quiet"] = []
        tr = simulate(
            p, *start, t_end=500.0, stop=make("quiet", True), compiled=compiled, record=record
        )
        assert (tr.status, tr.final, tr.counts) == (ref.status, ref.final, ref.counts)
        assert tr.status == "stopped"
        if record:
            assert fingerprint(tr) == fingerprint(ref)
        else:
            assert tr.events == tr.segments == ()
        news = [ev for ev in calls["loud"] if ev.kind != "collision" or ev in calls["quiet"]]
        assert calls["quiet"][-1] == ref.events[-1]
        if not compiled:  # the Python loop calls stop on every event
            assert calls["quiet"] == calls["loud"]
        else:  # the kernel's stretches skip the quiet collisions, and only them
            assert set(calls["quiet"]) <= set(calls["loud"])
            skipped = [ev for ev in calls["loud"] if ev not in set(calls["quiet"])]
            assert skipped
            assert all(ev.kind == "collision" for ev in skipped)
        assert news


def test_kernel_starts_a_zeno_contact():
    """At e = 0 a collision leaves r' = 0: the Zeno rule starts a contact phase, which the
    kernel reports (code CONTACT) with the collision kept, as integrator._impact does."""
    from core_grain import bounce_kernel as bk
    from core_grain.flight_kernel import _NONE

    p = GrainParams(mu=0.3, e=0.0, f=0.0)
    prm = np.zeros(bk.N_PARAMS)
    prm[bk.P_MU], prm[bk.P_E], prm[bk.P_J], prm[bk.P_LAM] = p.mu, p.e, p.j, p.lam
    prm[bk.P_ZENO], prm[bk.P_REST], prm[bk.P_TEND] = 1e-9, 1e-6, 10.0
    prm[bk.P_QLO], prm[bk.P_QHI] = -math.inf, math.inf
    ev, ev_seg, seg = integ._buffers(bk, 256)
    st = np.zeros(bk.ST_SIZE)
    th = 0.2  # on grain 0, falling onto it
    st[:6] = [1.0, math.sin(th), math.cos(th), 0.3, -0.5, 0.0]
    out = bk.bounce_kernel(st, _NONE, prm, 0, 10**6, 0.0, 0, 10_000, ev, ev_seg, seg)
    assert out[:3] == (bk.CONTACT, 1, 0)
    assert st[6:9].tolist() == [0.0, 2.0, 0.0]  # grain 0, frictionless slide
    assert (ev[0, 4] * math.sin(th) + ev[0, 5] * math.cos(th)) == pytest.approx(0.0, abs=1e-15)
    tr = simulate(p, *st[1:6].tolist(), t_end=1.0)  # and the run from there slides
    assert tr.segments[0].kind == "slide"
