"""Free flights: exact parabolas and quartic impact times (physics-notes, "Flights").

The impact time of :mod:`core_grain.flight` is checked against a brute-force root: the
squared distance to every reachable line grain, sampled on a fine grid, refined with
``brentq`` (and ``minimize_scalar`` for near-grazing passes). A wrong choice among the
quartic's roots (a receding root, a root of a grain further away, a missed grain) shows
up as a different time or grain. Sampled trajectories never overlap a line grain.
"""

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from scipy.optimize import brentq, minimize_scalar

from core_grain import flight, orbits
from core_grain.integrator import simulate
from core_grain.params import GrainParams

FAST = settings(max_examples=40, deadline=None, database=None)
NOISE = 1e-12  # |d|^2 - 1 below this is round-off, not a penetration


def _pos(p0, v0, mu, t):
    return p0[0] + v0[0] * t + 0.5 * mu * t * t, p0[1] + v0[1] * t - 0.5 * t * t


def brute_first_impact(p0, v0, mu, lam, n_samples=40001):
    """First time a flight penetrates a line grain, by sampling and bracketing."""
    vy, y0 = v0[1], p0[1]
    t_low = vy + math.sqrt(vy * vy + 2.0 * y0)  # y would reach 0: certainly past an impact
    t = np.linspace(0.0, t_low, n_samples)
    x, _ = _pos(p0, v0, mu, t)
    best_t, best_n = math.inf, -1
    for n in range(math.floor((x.min() - 1.0) / lam), math.ceil((x.max() + 1.0) / lam) + 1):
        cx = n * lam

        def d(s, cx=cx):
            xs, ys = _pos(p0, v0, mu, s)
            return (xs - cx) ** 2 + ys**2 - 1.0

        dd = d(t)
        roots = []
        k = np.nonzero((dd[:-1] >= 0.0) & (dd[1:] < -NOISE))[0]
        if len(k):
            roots.append(brentq(d, t[k[0]], t[k[0] + 1], xtol=1e-15, rtol=1e-15))
        # near-grazing passes that dip inside between two samples
        m = np.nonzero((dd[1:-1] <= dd[:-2]) & (dd[1:-1] <= dd[2:]) & (dd[1:-1] > 0.0))[0] + 1
        for i in m[dd[m] < 1e-3]:
            res = minimize_scalar(
                d, bounds=(t[i - 1], t[i + 1]), method="bounded", options={"xatol": 1e-14}
            )
            if res.fun < -NOISE:
                roots.append(brentq(d, t[i - 1], res.x, xtol=1e-15, rtol=1e-15))
        if roots and min(roots) < best_t:
            best_t, best_n = min(roots), n
    return best_t, best_n


def test_parabola_is_exact():
    p0, v0, mu = (0.3, 1.2), (0.7, 0.4), 0.35
    for t in (0.0, 0.5, 1.7):
        x, y, vx, vy = flight.position(p0, v0, mu, t)
        assert x == pytest.approx(0.3 + 0.7 * t + 0.5 * mu * t * t, abs=1e-15)
        assert y == pytest.approx(1.2 + 0.4 * t - 0.5 * t * t, abs=1e-15)
        assert (vx, vy) == pytest.approx((0.7 + mu * t, 0.4 - t), abs=1e-15)


@pytest.mark.parametrize("lam", [1.0, 1.5])
def test_vertical_drop_on_top_of_a_grain(lam):
    # mu = 0, dropped at rest above grain 2 from height 3: lands on its top at t = 2
    t, n = flight.next_impact((2 * lam, 3.0), (0.0, 0.0), 0.0, lam)
    assert n == 2
    assert t == pytest.approx(2.0, rel=1e-14)


def test_drop_into_a_hollow_hits_a_neighbour():
    # dropped above the hollow between grains 0 and 1, slightly downstream: grain 1 first
    lam = 1.0
    x0 = 0.5 + 1e-3
    t, n = flight.next_impact((x0, 2.0), (0.0, 0.0), 0.0, lam)
    y_hit = math.sqrt(1.0 - (x0 - 1.0) ** 2)
    assert n == 1
    assert t == pytest.approx(math.sqrt(2.0 * (2.0 - y_hit)), rel=1e-13)


def _check_against_brute(p0, v0, mu, lam, start):
    t_q, n_q = flight.next_impact(p0, v0, mu, lam, start)
    t_b, n_b = brute_first_impact(p0, v0, mu, lam)
    assert math.isfinite(t_b)  # lam < 2: a falling grain cannot pass between line grains
    assert n_q == n_b
    assert t_q == pytest.approx(t_b, abs=1e-10 * (1.0 + t_b))


lams = st.floats(1.0, 1.99)
mus = st.floats(0.0, 1.0)
vels = st.floats(-3.0, 3.0)


@FAST
@given(lams, mus, st.floats(-1.0, 1.0), st.floats(0.3, 3.0), vels, vels)
def test_free_flight_impact_matches_brute_force(lam, mu, x0, y0, vx, vy):
    x0 *= lam
    assume(min(math.hypot(x0 - m * lam, y0) for m in (-2, -1, 0, 1, 2)) > 1.0 + 1e-6)
    _check_against_brute((x0, y0), (vx, vy), mu, lam, ())


@FAST
@given(lams, mus, st.floats(-0.98, 0.98), st.floats(1e-3, 3.0), vels)
def test_bounce_impact_matches_brute_force(lam, mu, frac, rd, w):
    # start on grain 0's contact circle just after a bounce (rdot > 0)
    th = frac * math.asin(lam / 2.0)
    s, c = math.sin(th), math.cos(th)
    p0 = (s, c)
    v0 = (rd * s + w * c, rd * c - w * s)
    _check_against_brute(p0, v0, mu, lam, (0,))


@FAST
@given(lams, mus, st.floats(-0.98, 0.98), st.floats(-1e-16, 1e-16), st.floats(0.0, 1.0))
def test_grazing_start_is_a_double_root(lam, mu, frac, rd, excess):
    """A flight leaving a circle tangentially (r' at round-off, N = cos th - mu sin th -
    w^2 < 0) does not hit that circle again at once. Its next impact is that of the same
    flight started clearly receding (r' = 1e-10, where t = 0 is a simple root: the cubic
    path, checked against brute force above), to the ~2e-10 / (-N) the push moves it by. Once, a
    root t ~ 1e-14 there made an endless chain of zero-length flights."""
    th = frac * math.asin(lam / 2.0)
    s, c = math.sin(th), math.cos(th)
    n_max = c - mu * s
    assume(n_max > 1e-3)
    w = math.sqrt(n_max + 1e-3 + excess * n_max)  # N from -1e-3 to -n_max - 1e-3
    p0 = (s, c)
    t, n = flight.next_impact(p0, (rd * s + w * c, rd * c - w * s), mu, lam, (0,))
    t_ref, n_ref = flight.next_impact(p0, (1e-10 * s + w * c, 1e-10 * c - w * s), mu, lam, (0,))
    assert t > 1e-6
    assert n == n_ref
    assert t == pytest.approx(t_ref, abs=1e-6)
    t_py, n_py = flight.next_impact_python(p0, (rd * s + w * c, rd * c - w * s), mu, lam, (0,))
    assert (t_py, n_py) == (pytest.approx(t, rel=1e-12), n)


def test_the_grazing_state_of_the_zero_length_flight_loop():
    """The state that looped (e = 0, f = 0.0501, mu = 0.4994): it leaves grain 173 with
    r' = -5.6e-17 and N = -0.0096, and lands on grain 174, in both implementations."""
    x, y, vx, vy = 172.5843741138504, 0.9095356632712985, 0.9654257556884668, 0.4411656974246398
    args = ((x, y), (vx, vy), 0.4993751892997398, 1.0, (173,), None)
    for impl in (flight.next_impact, flight.next_impact_python):
        t, n = impl(*args)
        assert n == 174
        assert t == pytest.approx(0.8628479220503388, rel=1e-12)


RUNS = [
    {"mu": 0.3, "e": 0.0, "f": 0.0},  # liquid, rolling and hopping
    {"mu": 0.3, "e": 0.0, "f": 10.0},  # liquid with rolling phases
    {"mu": 0.3, "e": 0.5, "f": 0.25, "j": 0.1},  # bouncing liquid
    {"mu": 0.45, "e": 0.9, "f": 0.0},  # gas: ever longer flights over many grains
    {"mu": 0.2, "e": 1.0, "f": 0.0},  # elastic: skipping along a grain
    {"mu": 0.6, "e": 0.3, "f": 0.5, "lam": 1.3},  # spaced line, bouncing liquid
]
GAS_SPACED = {"mu": 1.0, "e": 0.6, "f": 0.2, "lam": 1.3}


def _run(kw, t_end=30.0):
    p = GrainParams(**kw)
    x0, y0, vx0, vy0 = orbits.push_state(p)
    return simulate(p, x0, y0, vx0, vy0, 0.0, t_end)


@pytest.mark.parametrize("kw", RUNS)
def test_simulated_impacts_match_brute_force(kw):
    """Each flight after an event ends at the next collision, the brute-force first impact."""
    tr = _run(kw)
    p = tr.params
    ev_times = np.array([ev.t for ev in tr.events])
    checked = 0
    for seg in tr.segments:
        # flights that start at an event (take-off, bounce)
        if seg.kind != "flight" or not np.any(ev_times == seg.t0):
            continue
        after = [ev for ev in tr.events if ev.t > seg.t0 + 1e-15 and ev.kind == "collision"]
        if not after or after[0].t > tr.t_end:
            continue
        t_b, n_b = brute_first_impact(seg.p0, seg.v0, p.mu, p.lam)
        if not math.isfinite(t_b) or seg.t0 + t_b > tr.t_end:
            continue
        assert after[0].grain == n_b
        assert after[0].t - seg.t0 == pytest.approx(t_b, abs=1e-10 * (1.0 + t_b))
        checked += 1
    assert checked >= 5


@pytest.mark.parametrize("kw", [*RUNS, GAS_SPACED])
def test_trajectory_never_overlaps_a_line_grain(kw):
    tr = _run(kw)
    lam, mu = tr.params.lam, tr.params.mu

    def min_dist(x, y):
        n = np.floor(x / lam + 0.5)
        return np.min([np.hypot(x - (n + m) * lam, y) for m in (-1, 0, 1)], axis=0)

    # the whole trajectory through positions(), on a uniform grid
    x, y = tr.positions(np.linspace(0.0, tr.t_end, 20_001))
    assert min_dist(x, y).min() >= 1.0 - 1e-9
    # every flight finely (a missed impact shows up as a flight through a grain)
    flights = [s for s in tr.segments if s.kind == "flight"]
    for seg in flights:
        xf, yf = _pos(seg.p0, seg.v0, mu, np.linspace(0.0, seg.t1 - seg.t0, 5001))
        assert min_dist(xf, yf).min() >= 1.0 - 1e-9
    # and the runs do touch the line: not a vacuous check
    assert min_dist(x, y).min() <= 1.0 + 1e-12
    assert len(flights) >= 3


@pytest.mark.parametrize("kw", [{"mu": 0.45, "e": 0.9}, {"mu": 0.3, "f": 10.0}])
def test_every_flight_starts_at_an_event(kw):
    """A flight begins at t = 0, a take-off or a bounce: never at a spurious impact.

    Regression: after a tangential take-off (N = 0) the deflated cubic had a round-off
    root t ~ 1e-8 that was taken as an impact, splitting the flight without an event.
    """
    tr = _run(kw, t_end=10.0)
    starts = {0.0} | {ev.t for ev in tr.events}
    flights = [seg for seg in tr.segments if seg.kind == "flight"]
    assert len(flights) >= 3
    assert all(seg.t0 in starts for seg in flights)
