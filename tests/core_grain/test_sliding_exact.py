"""Coulomb sliding in closed form (core_grain.sliding_exact) against DOP853.

Along a slide with slip sign sigma, W = theta_dot^2 obeys a linear ODE in theta, so
W(theta) = C exp(2 sigma f theta) + A sin(theta) + B cos(theta); the clock, the spin and
the height integral are quadratures. Every phase here is also integrated by the DOP853
path (``integrate_phase(..., exact=False)``, rtol = atol = 1e-12), and the two must agree
to 1e-10 at the phase's end: time, reason, theta, w, Omega and the height integral.
"""

import dataclasses
import math

import numpy as np
import pytest
from scipy.integrate import quad, simpson

from core_grain import sliding_exact as sx
from core_grain import sliding_kernel
from core_grain.contact_phase import SLIDE
from core_grain.integrator import simulate
from core_grain.orbits import push_state
from core_grain.params import GrainParams
from core_grain.rolling import integrate_phase

TOL = 1e-10
T_END = 30.0


def both(p, sigma, th, w, om, t_end=T_END):
    """The closed-form end and the DOP853 end of the same sliding phase."""
    ex = sx.slide_phase(p, sigma, 0.0, th, w, om, t_end)
    ode = integrate_phase(p, SLIDE, sigma, 0.0, th, w, om, t_end, 1e-12, exact=False)
    return ex, ode


def assert_same_end(ex, ode, tol=TOL):
    assert ex is not None, "the closed form declined a phase it should take"
    assert ex.reason == ode.reason
    for name in ("t", "theta", "w", "omega", "y_integral"):
        assert getattr(ex, name) == pytest.approx(getattr(ode, name), abs=tol), name


def random_phase(rng, *, w_scale=1.0, omega_spread=3.0):
    """A random sliding start: f in (0, 1], mu, j, lam, sigma = +-1, theta in the
    sector, |w| below the take-off speed, Omega so that the slip has the sign sigma."""
    p = GrainParams(
        mu=rng.uniform(0.0, 1.2),
        f=rng.uniform(1e-3, 1.0),
        j=rng.uniform(0.02, 0.5),
        lam=rng.choice([1.0, 1.3, 1.9]),
    )
    sigma = float(rng.choice([-1.0, 1.0]))
    while True:
        th = rng.uniform(-p.theta_h, p.theta_h)
        n_max = math.cos(th) - p.mu * math.sin(th)
        if n_max > 1e-3:
            break
    w = w_scale * rng.uniform(-1.0, 1.0) * math.sqrt(n_max)
    om = 2.0 * (w - sigma * rng.uniform(1e-3, omega_spread))
    return p, sigma, th, w, om


# ---------------------------------------------------------------- against DOP853


@pytest.mark.parametrize("seed", range(8))
def test_random_phases_match_dop853(seed):
    """40 random phases per seed: every event kind, both slip signs."""
    rng = np.random.default_rng(seed)
    reasons = set()
    for _ in range(40):
        ex, ode = both(*random_phase(rng))
        assert_same_end(ex, ode)
        reasons.add(ode.reason)
    assert len(reasons) >= 3, f"only {reasons}: the seed does not exercise the events"


@pytest.mark.parametrize("seed", range(3))
def test_starts_near_a_turning_point_match_dop853(seed):
    """|w| of 1e-6 to 1e-2, either way, and starts at rest (w = 0)."""
    rng = np.random.default_rng(100 + seed)
    for k in range(30):
        p, sigma, th, w, _om = random_phase(rng)
        w = 0.0 if k % 5 == 0 else math.copysign(10.0 ** rng.uniform(-6, -2), w)
        ex, ode = both(p, sigma, th, w, 2.0 * (w - sigma * 0.5))
        assert_same_end(ex, ode)


@pytest.mark.parametrize("seed", range(3))
def test_starts_near_takeoff_match_dop853(seed):
    """N at the start between 1e-8 and 1e-2 of its static value: take-off soon or not."""
    rng = np.random.default_rng(200 + seed)
    for _ in range(30):
        p, sigma, th, w, om = random_phase(rng)
        n_static = math.cos(th) - p.mu * math.sin(th)
        w_new = math.copysign(math.sqrt(n_static * (1.0 - 10.0 ** rng.uniform(-8, -2))), w)
        om += 2.0 * (w_new - w)  # the same slip, of sign sigma
        ex, ode = both(p, sigma, th, w_new, om)
        assert_same_end(ex, ode)


@pytest.mark.parametrize(
    ("kw", "sigma", "th", "w"),
    [
        ({"mu": 0.3, "f": 0.25, "j": 0.1}, 1.0, -0.5, 0.6),  # over the top to the hollow
        ({"mu": 0.1, "f": 0.25}, -1.0, -0.5, 0.3),  # turns back before the top
        ({"mu": 0.2, "f": 0.01}, 1.0, -math.pi / 6, 0.5),  # from the hollow, weak friction
        ({"mu": 0.3, "f": 1.0}, -1.0, 0.4, -0.2),  # strong friction
        ({"mu": 0.0, "f": 10.0}, 1.0, 0.1, 0.2),  # f at its upper bound
    ],
)
def test_named_phases_and_dense_output_match_dop853(kw, sigma, th, w):
    p = GrainParams(**kw)
    for spread in (0.05, 1.0, 5.0):  # slip: sticks soon, later, not at all
        om = 2.0 * (w - sigma * spread)
        ex, ode = both(p, sigma, th, w, om)
        assert_same_end(ex, ode)
        t = np.linspace(0.0, ex.t, 17)
        np.testing.assert_allclose(ex.sol(t), ode.sol(t), atol=1e-9)
        np.testing.assert_allclose(ex.sol.theta(t), ode.sol(t)[0], atol=1e-9)


def test_t_end_inside_a_phase():
    p = GrainParams(mu=0.3, f=0.25, j=0.1)
    full, _ = both(p, 1.0, -0.5, 0.6, -5.0)
    for frac in (0.1, 0.5, 0.9):
        ex, ode = both(p, 1.0, -0.5, 0.6, -5.0, t_end=frac * full.t)
        assert ex.reason == "t_end"
        assert ex.t == frac * full.t
        assert_same_end(ex, ode)


# ---------------------------------------------------------------- invariants


@pytest.mark.parametrize("seed", range(2))
def test_dense_output_obeys_the_equations_of_motion(seed):
    """Central differences of the dense output (step 1e-5): theta' = w,
    w' = -sigma f N + sin + mu cos, Omega' = sigma f N / (2j), d(int y)/dt = cos theta."""
    rng = np.random.default_rng(300 + seed)
    h, checked = 1e-5, 0
    for _ in range(20):
        p, sigma, th0, w0, om0 = random_phase(rng)
        end = sx.slide_phase(p, sigma, 0.0, th0, w0, om0, T_END)
        if end.t < 20 * h:
            continue
        t = np.linspace(2 * h, end.t - 2 * h, 31)
        th, w, om, _yi = end.sol(t)
        thp, wp, omp, yip = end.sol(t + h)
        thm, wm, omm, yim = end.sol(t - h)
        n = np.cos(th) - p.mu * np.sin(th) - w * w
        np.testing.assert_allclose((thp - thm) / (2 * h), w, atol=1e-7)
        acc = -sigma * p.f * n + np.sin(th) + p.mu * np.cos(th)
        np.testing.assert_allclose((wp - wm) / (2 * h), acc, atol=1e-7)
        np.testing.assert_allclose((omp - omm) / (2 * h), sigma * p.f * n / (2 * p.j), atol=1e-6)
        np.testing.assert_allclose((yip - yim) / (2 * h), np.cos(th), atol=1e-7)
        assert np.all(n >= -1e-12)  # in contact
        assert np.all(sigma * (w - 0.5 * om) >= -1e-12)  # the slip keeps its sign
        checked += 1
    assert checked >= 10


def test_height_integral_is_the_integral_of_cos_theta():
    p = GrainParams(mu=0.3, f=0.25, j=0.1)
    end = sx.slide_phase(p, 1.0, 0.0, -0.5, 0.6, -5.0, T_END)
    t = np.linspace(0.0, end.t, 2001)
    assert end.sol.height_integral() == end.y_integral
    assert end.y_integral == pytest.approx(simpson(np.cos(end.sol.theta(t)), x=t), abs=1e-10)


def test_stick_ends_with_zero_slip_and_a_turning_point_with_w_zero():
    """A stick puts Omega = 2 w; a phase through a turning point passes w = 0 there."""
    p = GrainParams(mu=0.1, f=0.25)
    end = sx.slide_phase(p, 1.0, 0.0, -0.5, 0.2, -1.0, T_END)  # up, back, and sticks
    assert end.reason == "stick"
    assert end.w - 0.5 * end.omega == pytest.approx(0.0, abs=1e-12)
    (t_turn,) = [leg[1] for leg in end.sol.legs[:-1]]  # one turning point
    assert end.sol(np.array([t_turn]))[1, 0] == pytest.approx(0.0, abs=1e-12)


# ---------------------------------------------------------------- the named steps


def test_w2_solves_the_linear_equation_in_theta():
    """dW/dtheta - 2 sigma f W = 2[(1 + sigma f mu) sin + (mu - sigma f) cos]."""
    mu, f = 0.3, 0.4
    for sigma in (-1.0, 1.0):
        sl = sx._Slide(mu, f, sigma, 0.2, 0.35)
        assert sl.w2(0.2) == 0.35
        th, h = np.linspace(-0.5, 0.5, 11), 1e-6
        dw = (sl.w2.vec(th + h) - sl.w2.vec(th - h)) / (2 * h)
        rhs = 2 * ((1 + sigma * f * mu) * np.sin(th) + (mu - sigma * f) * np.cos(th))
        np.testing.assert_allclose(dw - 2 * sigma * f * sl.w2.vec(th), rhs, atol=1e-8)
        np.testing.assert_allclose([sl.slope()(x) for x in th], dw, atol=1e-8)
        n = sl.normal(sl.w2)
        np.testing.assert_allclose(
            [n(x) for x in th], np.cos(th) - mu * np.sin(th) - sl.w2.vec(th), atol=1e-15
        )


def test_first_fall_finds_the_first_root_either_way():
    """g = P e^{k th} + a sin + b cos has at most two roots on an interval shorter than
    pi; _first_fall returns the first one crossed downwards, against a fine sampling."""
    rng = np.random.default_rng(7)
    for _ in range(200):
        k, a, b = rng.uniform(-4, 4), rng.uniform(-2, 2), rng.uniform(-2, 2)
        g = sx._ExpTrig(k, a, b, 0.0, rng.uniform(-1, 1))
        u0, u1 = (-1.4, 1.4) if rng.uniform() < 0.5 else (1.4, -1.4)
        grid = np.linspace(u0, u1, 200001)
        vals = g.vec(grid)
        if vals[0] <= 0.0:
            continue
        falls = np.nonzero((vals[:-1] > 0.0) & (vals[1:] <= 0.0))[0]
        got = sx._first_fall(g, u0, u1)
        if not len(falls):
            assert got is None
        else:
            assert got == pytest.approx(grid[falls[0]], abs=2e-5)
            assert abs(g(got)) < 1e-14


def test_leg_quadrature_matches_adaptive_quadrature():
    """The clock and the integrals of sin, cos over a leg ending at a turning point
    against QUADPACK in u, theta = theta_t - u^2 (dt = 2u du / sqrt(W), smooth)."""
    p = GrainParams(mu=0.1, f=0.25)
    sl = sx._Slide(p.mu, p.f, 1.0, -0.5, 0.04)
    th_b, reason = sx._turn_or_hollow(sl.w2, -0.5, 1.0, p.theta_h, False)
    assert reason == "turn"
    w2 = sl.anchor(th_b, 0.0)
    leg = sx._Leg(w2, -0.5, th_b, False, True)
    assert leg.ok
    u_max = math.sqrt(th_b + 0.5)

    def dt_du(u):  # QUADPACK's nodes are inside the interval: u > 0
        return 2.0 * u / math.sqrt(w2.offset(np.array([-u * u]))[0])

    for row, fn in enumerate((lambda th: 1.0, math.sin, math.cos)):
        ref = quad(lambda u, fn=fn: fn(th_b - u * u) * dt_du(u), 0.0, u_max, epsabs=1e-14)[0]
        assert leg.total[row] == pytest.approx(ref, abs=1e-12)


def test_declines_where_the_clock_diverges():
    """At rest where theta_ddot = 0, and on the separatrix of the effective top: None
    (the DOP853 path takes over, as for rolling_exact)."""
    p = GrainParams(mu=0.3, f=0.25)
    sigma = 1.0
    top = math.atan(sigma * p.f) - math.atan(p.mu)  # theta_ddot = 0 at rest
    assert sx.slide_phase(p, sigma, 0.0, top, 0.0, -3.0, T_END) is None
    assert sx.slide_phase(p, sigma, 0.0, top + 1e-6, 0.0, -3.0, T_END) is None
    assert sx.slide_phase(p, sigma, 0.0, top + 1e-3, 0.0, -3.0, T_END) is not None


# ---------------------------------------------------------------- whole runs


@pytest.mark.parametrize(
    "kw",
    [
        {"mu": 0.2, "e": 0.5, "f": 0.25, "j": 0.1},
        {"mu": 0.25, "e": 0.0, "f": 0.01},
        {"mu": 0.2, "e": 0.0, "f": 0.05},
        {"mu": 0.5, "e": 0.0, "f": 0.1, "lam": 1.3},
    ],
)
def test_whole_runs_agree_with_dop853_phases(kw):
    p = GrainParams(**kw)
    a = simulate(p, *push_state(p), t_end=40.0)
    b = simulate(p, *push_state(p), t_end=40.0, exact_phases=False)
    slides = sum(s.kind == SLIDE for s in a.segments)
    assert slides >= 3, "no Coulomb slide: the comparison would be vacuous"
    assert [e.kind for e in a.events] == [e.kind for e in b.events]
    np.testing.assert_allclose([e.t for e in a.events], [e.t for e in b.events], atol=1e-8)
    assert a.final == pytest.approx(b.final, abs=1e-8)


# ---------------------------------------------------------------- the compiled panels


def test_kernel_is_in_use():
    assert sx._KERNEL is not None


@pytest.mark.parametrize("seed", [11, 12])
def test_compiled_panels_match_the_numpy_reference(seed, monkeypatch):
    """sliding_kernel.build_panels and cum against _Leg._build and its numpy cum, on the
    legs of random phases (every map: linear, square root, sinh, turning ends)."""
    rng = np.random.default_rng(seed)
    legs = []
    build = sx._Leg.__init__

    def keep(self, *args, **kw):
        build(self, *args, **kw)
        legs.append((args, kw, self))

    monkeypatch.setattr(sx._Leg, "__init__", keep)
    for _ in range(40):
        p, sigma, th, w, om = random_phase(rng)
        sx.slide_phase(p, sigma, 0.0, th, w, om, T_END)
    monkeypatch.setattr(sx._Leg, "__init__", build)
    assert {leg.map for *_, leg in legs} >= {"lin", "sqrt", "sinh", "turn_b"}
    monkeypatch.setattr(sx, "_KERNEL", None)
    xs = np.linspace(0.0, 1.0, 13)
    for args, kw, compiled in legs:
        ref = sx._Leg(*args, **kw)
        assert ref.ok == compiled.ok
        if not ref.ok:
            continue
        assert ref.n_panels == compiled.n_panels
        np.testing.assert_allclose(compiled.edges, ref.edges, rtol=0, atol=0)
        np.testing.assert_allclose(compiled.total, ref.total, rtol=0, atol=1e-14)
        np.testing.assert_allclose(compiled.scan_ints, ref.scan_ints, rtol=0, atol=1e-14)
        args = (compiled.edges, compiled.gs, compiled.offs, compiled.n_panels)
        got = np.array([sliding_kernel.cum(x, *args) for x in xs]).T
        np.testing.assert_allclose(got, ref.cum_vec(xs), rtol=0, atol=1e-14)


@pytest.mark.parametrize("seed", [13, 14])
def test_compiled_event_searches_match_scipy_bit_for_bit(seed, monkeypatch):
    """sliding_kernel.first_fall, critical_points and stick (scipy's brentq, compiled)
    against the Python searches with scipy's brentq on the same compiled panels: every
    end of random phases equal bit for bit, with turning points, take-offs and sticks."""
    rng = np.random.default_rng(seed)
    phases = [random_phase(rng) for _ in range(60)]

    def run():
        return [sx.slide_phase(p, sigma, 0.0, th, w, om, T_END) for p, sigma, th, w, om in phases]

    fast = run()
    fallback = sliding_kernel._FALLBACK
    monkeypatch.setattr(sliding_kernel, "first_fall", lambda *a: (fallback, 0.0))
    monkeypatch.setattr(sliding_kernel, "critical_points", lambda *a: (False, np.empty((0, 3))))
    monkeypatch.setattr(sliding_kernel, "stick", lambda *a: (fallback, 0.0))
    slow = run()
    assert sum(a is not None for a in fast) >= 40
    assert {a.reason for a in fast if a is not None} >= {"stick", "takeoff"}
    for a, b in zip(fast, slow, strict=True):
        assert (a is None) == (b is None)
        if a is not None:
            assert (a.t, a.theta, a.w, a.omega, a.y_integral, a.reason) == (
                b.t, b.theta, b.w, b.omega, b.y_integral, b.reason
            )  # fmt: skip


# ---------------------------------------------------------------- degenerate starts


def test_a_start_just_after_a_stick_near_rest_slides_on():
    """A grain chattering to rest in a hollow (e = 0, f = 0.0501, from a transitions run
    that hung): the new slide starts at the stick with |w| ~ 4e-7, where the closed form
    reads the slip ~1e-11 below 0 at the first nodes. That is not a stick; the phase runs
    to the back hollow, as DOP853 says (the closed form once ended it at t0, forever)."""
    p = GrainParams(mu=0.14433831715306888, e=0.0, f=float(np.geomspace(0.01, 0.3, 20)[9]), j=0.05)
    args = (-1.0, -0.523598775595063, 3.579248368906874e-07, 7.15849673781374e-07)
    ex, ode = both(p, *args)
    assert ex.t > 1e-6
    assert ex.reason == ode.reason == "hollow_back"
    assert_same_end(ex, ode)


def test_repeated_zero_duration_phases_go_to_dop853(monkeypatch):
    """The integrator's guard: a closed form that keeps ending its phase where it began
    hands that phase to DOP853 after a few, so a run cannot spin on one instant."""
    import core_grain.integrator as integ

    real = integ.integrate_phase

    def stuck(p, mode, sigma, t0, theta, w, omega, t_end, rtol, exact=True):
        end = real(p, mode, sigma, t0, theta, w, omega, t_end, rtol, exact)
        if exact and mode == SLIDE:  # a degenerate closed form: a stick at t0, every time
            return dataclasses.replace(end, t=t0, reason="stick")
        return end

    p = GrainParams(mu=0.2, e=0.0, f=0.05)
    ref = simulate(p, *push_state(p), t_end=20.0, exact_phases=False)
    monkeypatch.setattr(integ, "integrate_phase", stuck)
    run = simulate(p, *push_state(p), t_end=20.0, max_events=5000)
    assert run.status == ref.status != "max_events"
    assert run.counts["zero_phase_fallbacks"] > 0
