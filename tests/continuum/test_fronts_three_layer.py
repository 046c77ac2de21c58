"""Tests of the three-layer front model (docs/fronts_three_layer.md): gas closures, grain
interface closures, the solver's invariants (mass of b + h + g, positivity, rest)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from continuum.fronts.gas import GasClosures, gas_closures
from continuum.fronts.interface import GrainExchange, critical_push, erosion_momentum_bound
from continuum.fronts.measure import window_slopes
from continuum.fronts.model import FrontModel, illustrative_rheology
from continuum.fronts.scenarios import erodible_front
from continuum.fronts.scheme import Boundaries, Grid, State, solve
from continuum.fronts.three_layer import GasState, ThreeLayerSolver, solve_three_layer

ALPHA = math.degrees(math.atan(0.3))
RH = illustrative_rheology(0.0, 0.0)
GAS = gas_closures(0.0, 0.0, ALPHA)


# ---- closures ------------------------------------------------------------------------------


def test_derived_gas_defaults() -> None:
    assert GAS.ejection_speed == pytest.approx(math.sqrt(math.cos(math.radians(ALPHA))) / 0.9991)
    assert GAS.mu_g == pytest.approx(0.2946)
    other = gas_closures(0.5, 0.25, ALPHA)
    assert other.ejection_speed == pytest.approx(GAS.ejection_speed * 0.9991 / 0.668)
    with pytest.raises(ValueError, match="mu_g"):
        gas_closures(0.3, 0.1, ALPHA)
    assert gas_closures(0.3, 0.1, ALPHA, mu_g=0.3, i_inf=1.0).mu_g == 0.3


@pytest.mark.parametrize(
    ("name", "value"),
    [("ejection_speed", 0.0), ("mu_g", -1.0), ("hop_time", math.nan), ("capture", 2.0)],
)
def test_gas_parameters_are_checked(name: str, value: float) -> None:
    kwargs = {"ejection_speed": 1.0, "mu_g": 0.3, name: value}
    with pytest.raises(ValueError, match=name):
        GasClosures(**kwargs)


def test_ejection_rate_and_its_exact_solution() -> None:
    mu_inf = RH.mu_inf
    h = np.array([0.0, 0.3, 1.0, 3.0, 3.0, 0.5])
    slope = np.array([1.0, mu_inf + 0.2, mu_inf + 0.2, mu_inf + 0.2, mu_inf + 1.0, mu_inf])
    j = GAS.ejection_rate(h, slope, mu_inf)
    vg = GAS.ejection_speed
    assert np.allclose(j, vg * np.minimum(h, 1.0) * np.maximum(slope - mu_inf, 0.0))
    assert j[0] == 0.0
    assert j[-1] == 0.0
    dt = 4.0
    left = GAS.ejected_after(h, slope, mu_inf, dt)
    a = vg * np.maximum(slope - mu_inf, 0.0)
    # closed forms: thin, exponential; thick, linear down to 1 then exponential
    assert left[1] == pytest.approx(0.3 * math.exp(-a[1] * dt), rel=1e-14)
    assert left[2] == pytest.approx(math.exp(-a[2] * dt), rel=1e-14)
    t1 = 2.0 / a[3]
    assert dt < t1
    assert left[3] == pytest.approx(3.0 - a[3] * dt, rel=1e-14)
    t1 = 2.0 / a[4]
    assert dt > t1
    assert left[4] == pytest.approx(math.exp(-a[4] * (dt - t1)), rel=1e-12)
    assert left[0] == 0.0
    assert left[-1] == 0.5
    assert np.all((left >= 0.0) & (left <= h))
    # the ODE itself, by a fine explicit integration of one thick cell
    hh, n = 3.0, 200_000
    for _ in range(n):
        hh -= dt / n * a[4] * min(hh, 1.0)
    assert left[4] == pytest.approx(hh, rel=1e-4)


def test_landing_time_and_hop_length() -> None:
    c = math.cos(math.radians(ALPHA))
    v = np.array([0.0, 0.5, 3.0])
    th = GAS.landing_time(v, c)
    floor = GAS.i_inf * math.sqrt(c)
    assert th[0] == pytest.approx(GAS.hop_time * floor / c)
    assert th[2] == pytest.approx(GAS.hop_time * 3.0 / c)
    assert GAS.hop_length(np.array([3.0]), c)[0] == pytest.approx(GAS.hop_time * 9.0 / c)


def test_critical_push() -> None:
    mu_s = math.tan(math.pi / 6)
    assert critical_push(np.array([mu_s, 0.7]), mu_s).tolist() == [0.0, 0.0]
    vc = critical_push(np.array([0.18, 0.3, 0.5]), mu_s)
    assert np.all(np.diff(vc) < 0.0)  # a steeper slope needs a weaker push
    barrier = math.sqrt(1 + 0.18**2) - math.cos(math.pi / 6) - 0.18 * 0.5
    assert vc[0] == pytest.approx(math.sqrt(2 * barrier))


def test_grain_exchange_rates() -> None:
    x = GrainExchange()
    mu_s = math.tan(math.pi / 6)
    h = np.array([0.0, 0.4, 0.75, 2.0, 2.0, 2.0])
    i = np.array([0.5, 0.5, 0.5, 0.5, 0.1, 0.5])
    mu_i = np.array([0.3, 0.3, 0.3, 0.3, 0.3, 0.1])
    ero, dep = x.rates(h, i, mu_i, np.full(6, 0.18), np.full(6, mu_s), np.ones(6))
    vc = float(critical_push(np.array([0.3]), mu_s)[0])
    assert ero[0] == 0.0
    assert ero[1] == 0.0
    assert ero[2] == pytest.approx(0.5 * (0.5 - vc))  # on the ramp
    assert ero[3] == pytest.approx(0.5 - vc)
    assert ero[4] == 0.0  # kick slower than the critical push
    assert ero[5] == 0.0
    assert dep[5] > 0.0
    tau0 = math.sqrt(2 * (1 - math.cos(math.pi / 6)))
    assert dep[5] == pytest.approx(0.08 / (tau0 * 0.08 + 0.5))
    assert np.all(dep[:5] == 0.0)
    with pytest.raises(ValueError, match="erosion_thickness"):
        GrainExchange(erosion_thickness=0.0)


# ---- solver invariants ---------------------------------------------------------------------


def _grain_deposition() -> GrainExchange:
    from continuum.fronts.model import ILLUSTRATIVE
    from continuum.fronts.trapping import load_trap_time

    p = ILLUSTRATIVE[(0.0, 0.0)]
    return GrainExchange(trap_time=load_trap_time(0.0, 0.0, p["mu_d"], p["dmu"], p["i_d"]))


@pytest.mark.parametrize("seed", [1, 2, 3])
@pytest.mark.parametrize(
    "interface",
    [None, GrainExchange(), _grain_deposition()],
    ids=["today", "grain", "grain-deposition"],
)
def test_mass_and_positivity_of_three_layers(seed: int, interface: GrainExchange | None) -> None:
    rng = np.random.default_rng(seed)
    m = FrontModel(RH, ALPHA, erosion_speed=rng.uniform(0.0, 3.0))
    g = Grid(120.0, 240)
    h0 = np.where(rng.random(g.cells) < 0.2, rng.uniform(0.0, 6.0, g.cells), 0.0)
    u0 = rng.normal(0.0, 1.0, g.cells)
    b0 = rng.uniform(0.0, 3.0) + np.zeros(g.cells)
    g0 = np.where(rng.random(g.cells) < 0.1, rng.uniform(0.0, 0.5, g.cells), 0.0)
    v0 = rng.normal(0.0, 2.0, g.cells)
    run = solve_three_layer(
        m,
        g,
        h0,
        u0,
        b0,
        40.0,
        gas=GAS,
        interface=interface,
        g0=g0,
        v0=v0,
        boundaries=Boundaries("outflow", "outflow"),
        n_snapshots=5,
    )
    assert run.status == 0
    assert run.mass_error < 1e-12
    assert run.min_h >= 0.0
    assert np.all(run.b >= 0.0)
    assert np.all(run.diagnostics["g"] >= 0.0)
    assert run.diagnostics["ejected"][-1] > 0.0  # the random state has steep surfaces


def test_mass_with_inflow_and_outflow() -> None:
    m = FrontModel(RH, ALPHA)
    grid = Grid(100.0, 200)
    bc = Boundaries(left="inflow", right="outflow", h_in=2.0, u_in=float(m.steady_speed(2.0)))
    run = solve_three_layer(
        m,
        grid,
        np.zeros(200),
        np.zeros(200),
        np.full(200, 5.0),
        150.0,
        gas=GAS,
        interface=GrainExchange(),
        boundaries=bc,
        n_snapshots=5,
    )
    assert run.inflow > 0.0
    assert run.outflow > 0.0
    assert run.mass_error < 1e-12
    assert run.diagnostics["ejected"][-1] > 0.0


@pytest.mark.parametrize(
    "interface",
    [None, GrainExchange(), _grain_deposition()],
    ids=["today", "grain", "grain-deposition"],
)
def test_pile_below_threshold_stays_bitwise_at_rest(interface: GrainExchange | None) -> None:
    m = FrontModel(RH, ALPHA)
    g = Grid(100.0, 200)
    heap = np.clip(10.0 - 0.2 * np.abs(g.x - 50.0), 0.0, None)
    b0 = 5.0 + heap
    z = np.zeros(g.cells)
    run = solve_three_layer(m, g, z, z, b0, 200.0, gas=GAS, interface=interface, n_snapshots=3)
    assert np.array_equal(run.b[-1], b0)
    assert np.all(run.h[-1] == 0.0)
    assert np.all(run.diagnostics["g"] == 0.0)


def test_gas_accelerates_at_the_gas_friction_and_lands() -> None:
    # a gas slab on a bare rigid base (h = b = 0, surface slope tan(alpha)), wall-free
    m = FrontModel(RH, ALPHA)
    grid = Grid(100.0, 100)
    solver = ThreeLayerSolver(m, grid, GAS, Boundaries("outflow", "outflow"))
    c = m.g_normal
    s = State(np.zeros(100), np.zeros(100), np.zeros(100))
    gs = GasState(np.full(100, 0.1), np.full(100, 0.1 * 2.0))
    dt = 0.01
    solver._gas_friction(s, gs, dt)
    v = gs.velocity()
    assert np.allclose(v, 2.0 + dt * c * (m.tan_alpha - GAS.mu_g), rtol=1e-14)
    th = float(GAS.landing_time(np.array([v[50]]), c)[0])
    g_before = gs.g.copy()
    landed = solver._land(s, gs, dt)
    assert gs.g[50] == pytest.approx(g_before[50] * math.exp(-dt / th), rel=1e-13)
    assert s.h[50] == pytest.approx(g_before[50] - gs.g[50], rel=1e-13)
    assert s.q[50] == pytest.approx(s.h[50] * v[50], rel=1e-13)  # landed with its momentum
    assert landed == pytest.approx(float(np.sum(s.h)) * grid.dx)
    # a slow gas below mu_g stops (Coulomb) in one step if dt g' mu_g exceeds its speed
    gs2 = GasState(np.full(100, 0.1), np.full(100, 0.1 * 1e-3))
    flat = ThreeLayerSolver(FrontModel(RH, 0.0), grid, GAS)
    flat._gas_friction(s, gs2, 0.1)
    assert np.all(gs2.qg == 0.0)


def test_gas_transport_is_upwind_and_conservative() -> None:
    m = FrontModel(RH, ALPHA)
    grid = Grid(10.0, 10)
    solver = ThreeLayerSolver(m, grid, GAS, Boundaries("wall", "wall"))
    g = np.zeros(10)
    g[3] = 1.0
    gs = GasState(g, g * 2.0)
    out = solver._transport(gs, 0.25)  # |v| dt / dx = 0.5
    assert out == 0.0
    assert gs.g[3] == pytest.approx(0.5)
    assert gs.g[4] == pytest.approx(0.5)
    assert np.allclose(gs.velocity()[3:5], 2.0)
    assert float(np.sum(gs.g)) == pytest.approx(1.0, rel=1e-15)


# ---- today's model is kept ------------------------------------------------------------------


def test_ejection_off_is_todays_model_bit_for_bit() -> None:
    # numbers from main (commit 1bb6931) before the three-layer work
    r = erodible_front(RH, alpha_deg=18.0, cells=200, length=200.0, t_end=60.0, n_snapshots=5)
    assert float(np.sum(r.run.h[-1])) == 203.25502091065587
    assert float(np.sum(r.run.b[-1])) == 871.9018311509928
    assert float(r.measurement.x_front[-1]) == 64.01700478906204
    assert r.run.steps == 352
    assert "g" not in r.run.diagnostics


def test_three_layer_without_ejection_equals_todays_solver() -> None:
    # with a vanishing ejection speed the three-layer solver is today's, up to the tiny
    # ejection at the release edges (steeper than mu_inf there)
    m = FrontModel(RH, 5.0, erosion_speed=0.0)
    grid = Grid(60.0, 120)
    h0 = np.where(np.abs(grid.x - 30) < 5, 0.5, 0.0)
    today = solve(m, grid, h0, np.full(120, 0.1), np.zeros(120), 5.0, n_snapshots=3)
    three = solve_three_layer(
        m,
        grid,
        h0,
        np.full(120, 0.1),
        np.zeros(120),
        5.0,
        gas=GasClosures(ejection_speed=1e-12, mu_g=0.3),
        n_snapshots=3,
    )
    assert np.max(np.abs(today.h - three.h)) < 1e-10
    assert np.max(np.abs(today.b - three.b)) < 1e-10
    assert three.diagnostics["ejected"][-1] < 1e-10


# ---- scenario and CLI -----------------------------------------------------------------------


def test_erodible_scenario_with_ejection_reports_the_gas() -> None:
    res = erodible_front(
        RH,
        alpha_deg=ALPHA,
        cells=100,
        length=100.0,
        t_end=40.0,
        n_snapshots=5,
        ejection=GAS,
        interface=GrainExchange(),
    )
    s = res.summary()
    assert res.run.mass_error < 1e-12
    assert s["ejection"] == "on"
    assert s["interface"] == "grain"
    assert s["ejected_mass"] > 0.0
    assert s["landed_mass"] > 0.0
    assert s["gas_mass"] >= 0.0
    assert "exchange_number" in s
    with pytest.raises(ValueError, match="interface"):
        erodible_front(RH, alpha_deg=ALPHA, cells=50, t_end=1.0, interface=GrainExchange())


def test_cli_front_ejection(capsys: pytest.CaptureFixture[str]) -> None:
    import json

    from granflow.cli import main

    args = ["front", "--scenario", "erodible", "--cells", "100", "--length", "100"]
    args += ["--t-end", "30", "--snapshots", "4", "--json", "--quiet"]
    assert main([*args, "--ejection", "on", "--ejection-speed", "2.0"]) == 0
    on = json.loads(capsys.readouterr().out)
    assert on["ejection"] == "on"
    assert on["ejection_speed"] == 2.0
    assert on["ejected_mass"] > 0.0
    assert on["mass_error"] < 1e-12
    assert main(args) == 0
    off = json.loads(capsys.readouterr().out)
    # today's JSON, without the three-layer keys
    assert "ejection" not in off
    assert "ejected_mass" not in off
    assert main(["front", "--scenario", "rigid", "--ejection", "on", "--quiet"]) == 2
    assert "erodible" in capsys.readouterr().err
    # --exchange reaches the model (it was parsed and ignored): the slope closure erodes
    # by the bed slope alone, so the run differs from the default stress closure
    assert main([*args, "--exchange", "slope"]) == 0
    slope = json.loads(capsys.readouterr().out)
    assert slope["front_position"] != off["front_position"]


def test_rigid_front_with_ejection_keeps_the_travelling_wave() -> None:
    # the cap already holds the tip at mu_inf: ejecting the excess changes the front by
    # less than 0.1 deg and keeps the shape within 1 % of the travelling wave
    from continuum.fronts.scenarios import rigid_front

    off = rigid_front(RH, alpha_deg=ALPHA, cells=800)
    on = rigid_front(RH, alpha_deg=ALPHA, cells=800, ejection=GAS)
    assert on.summary()["ejected_mass"] > 0.0
    assert on.run.mass_error < 1e-12
    assert on.shape_error < 0.01
    assert on.measurement.front_speed == pytest.approx(on.wave.c, rel=0.01)
    assert abs(on.measurement.front_slope_deg - off.measurement.front_slope_deg) < 0.1
    assert abs(on.measurement.front_slope_deg - math.degrees(math.atan(RH.mu_inf))) < 1.0


def test_kick_speed_limits() -> None:
    from continuum.fronts.model import shape_function
    from continuum.fronts.three_layer import kick_speed

    i = np.array([0.7])
    # thick layer: the shear rate at the base times d, I in the bed grain's unit
    assert kick_speed(np.array([1e6]), i)[0] == pytest.approx(0.7, rel=1e-5)
    # thin layer: twice the mean speed I G(h) sqrt(phi g'/N), over U_b = sqrt(phi g'/N)
    h = np.array([1e-4])
    assert kick_speed(h, i)[0] == pytest.approx(2 * 0.7 * shape_function(h)[0], rel=1e-3)


@pytest.mark.parametrize("on", [False, True], ids=["off", "on"])
def test_heap_fill_builds_a_static_flank_below_mu_d(on: bool) -> None:
    from continuum.fronts.heap import heap_fill

    kw = {"ejection": gas_closures(0.0, 0.0, 0.0), "interface": GrainExchange()} if on else {}
    res = heap_fill(RH, t_end=120.0, cells=200, length=100.0, n_snapshots=7, **kw)
    s = res.setup
    assert res.run.mass_error < 1e-12
    assert s["heap_height"] > 2.0
    assert s["heap_slope_cells"] >= 3
    # the static flank lies below the liquid's end at mu_d and above the flat base
    assert 2.0 < s["heap_slope_deg"] < math.degrees(math.atan(RH.law.mu_min))
    with pytest.raises(ValueError, match="alpha_deg"):
        heap_fill(RH, alpha_deg=15.0, t_end=1.0)


def test_critical_push_matches_the_single_grain() -> None:
    # the energy-barrier v_c against pushes of the single grain (e = f = 0) out of the hollow,
    # tangent to the next grain (core_grain.orbits.push_state): bisected escape threshold
    from core_grain.integrator import simulate
    from core_grain.orbits import push_state
    from core_grain.params import GrainParams

    def escapes(mu: float, v: float) -> bool:
        p = GrainParams(mu=mu, e=0.0, f=0.0)
        x0, y0, vx, vy = push_state(p, v)
        return simulate(p, x0, y0, vx, vy, 0.0, t_end=8.0).final[0] > p.lam

    for mu in (0.2, 0.4):
        lo, hi = 0.0, 1.0
        for _ in range(16):
            mid = 0.5 * (lo + hi)
            lo, hi = (lo, mid) if escapes(mu, mid) else (mid, hi)
        vc = float(critical_push(np.array([mu]), math.tan(math.pi / 6))[0])
        assert vc == pytest.approx(hi, abs=1e-3)


def test_erosion_momentum_bound() -> None:
    """E_m |u| + g' h mu_b = g' h mu_inf (Iverson 2012 jump condition at the cap)."""
    h = np.array([0.0, 1.0, 2.0, 2.0, 3.0])
    u = np.array([1.0, 2.0, 0.0, 1.5, -1.5])
    mu_b = np.array([0.3, 0.3, 0.3, 0.6, 0.4])
    em = erosion_momentum_bound(h, u, mu_b, 0.5, 0.9)
    assert em[0] == 0.0
    assert em[1] == pytest.approx(0.9 * 1.0 * 0.2 / 2.0)
    assert em[2] == math.inf  # nothing to accelerate
    assert em[3] == 0.0  # at or above the cap: no momentum left for erosion
    assert em[4] == pytest.approx(0.9 * 3.0 * 0.1 / 1.5)


@pytest.mark.parametrize("bound", [True, False])
def test_erosion_drag_never_exceeds_the_liquid_cap(bound: bool) -> None:
    """One exchange step: the entrained mass gets its momentum from the layer, and the
    drag it implies, ero |u| / dt, plus the friction stays below g' h mu_inf with the
    bound, and exceeds it somewhere without (fast kicks)."""
    m = FrontModel(RH, ALPHA)
    n = 40
    solver = ThreeLayerSolver(m, Grid(20.0, n), GAS, interface=GrainExchange(momentum_bound=bound))
    h = np.linspace(0.6, 4.0, n)
    u = np.linspace(3.0, 0.5, n)
    s = State(h.copy(), h * u, np.full(n, 5.0), 0.0)
    dt = 1e-3
    mu_b = m.basal_friction(h, u)
    solver._grain_exchange(s, dt)
    ero = s.h - h
    assert np.all(ero >= 0.0)
    assert np.allclose(s.h + s.b, h + 5.0, rtol=0, atol=1e-12)  # erosion keeps the surface
    total = solver.g * h * mu_b + ero / dt * u
    cap = solver.g * h * RH.mu_inf
    if bound:
        assert np.all(total <= cap * (1 + 1e-12))
    else:
        assert np.any(total > cap * 1.01)


def test_window_slopes_mean_spread_and_drift() -> None:
    """Window statistics of the per-snapshot slopes: a constant series has no spread and
    no drift; a linear trend in degrees drifts by half its span; NaN snapshots are left
    out; the geometric angle is alpha + atan(tan(beta) - tan(alpha))."""
    n = 20
    sel = np.zeros(n, dtype=bool)
    sel[10:] = True
    const = np.full(n, 0.5)
    w = window_slopes(ALPHA, const, const, sel)
    assert w.front_mean_deg == pytest.approx(math.degrees(math.atan(0.5)))
    assert w.front_sd_deg == pytest.approx(0.0, abs=1e-12)
    assert w.drift_deg[0] == pytest.approx(0.0, abs=1e-12)
    assert w.front_geometric_deg == pytest.approx(ALPHA + math.degrees(math.atan(0.2)))
    deg = np.linspace(20.0, 30.0, n)
    trend = np.tan(np.radians(deg))
    trend[12] = math.nan
    w = window_slopes(ALPHA, trend, const, sel)
    kept = np.delete(deg[10:], 2)
    assert w.n == 9
    assert w.front_mean_deg == pytest.approx(float(np.mean(kept)))
    assert w.drift_deg[0] == pytest.approx(float(np.mean(kept[4:]) - np.mean(kept[:4])))


def test_a_covered_bed_above_mu_s_collapses_past_the_momentum_bound() -> None:
    """Where the interface stress ratio reaches mu_s(b) the bed fails under its own load:
    its erosion is the kick rate, not capped by the interface's momentum (else a step in
    the bed under a flow stays frozen)."""
    m = FrontModel(RH, ALPHA)
    n = 20
    solver = ThreeLayerSolver(m, Grid(10.0, n), GAS, interface=GrainExchange())
    h = np.full(n, 2.0)
    u = np.full(n, 2.0)
    b = np.where(np.arange(n) <= 9, 5.0, 2.0)  # a 3 d step down between cells 9 and 10
    s = State(h.copy(), h * u, b.copy(), 0.0)
    dt = 1e-3
    mu_b = m.basal_friction(h, u)
    bound = erosion_momentum_bound(h, u, mu_b, RH.mu_inf, solver.g)
    solver._grain_exchange(s, dt)
    ero = s.h - h
    mu_i = m.interface_stress_ratio(h, mu_b, solver._bed_slope(b))
    assert mu_i[9] >= RH.mu_s_of(b)[9]  # the step's lip is beyond the solid's end
    assert ero[9] > bound[9] * dt * 1.5
    flat = np.arange(n) != 9
    assert np.all(ero[flat] <= bound[flat] * dt * (1 + 1e-12))


@pytest.mark.parametrize("scenario", ["erodible", "rigid"])
def test_cli_front_refuses_three_layer_options_without_ejection(
    scenario: str, capsys: pytest.CaptureFixture[str]
) -> None:
    from granflow.cli import main

    args = ["front", "--scenario", scenario, "--cells", "20", "--t-end", "1", "--quiet"]
    assert main([*args, "--erosion-bound", "off", "--capture", "0.5"]) == 2
    err = capsys.readouterr().err
    assert "--erosion-bound" in err
    assert "--capture" in err
    assert "--ejection on" in err
    assert len(err.strip().splitlines()) == 1


def _relaxation_series(t: np.ndarray, period: float, t0: float = 0.0) -> np.ndarray:
    """A surge cycle in degrees: a jump to 40 deg at each t0 + k period, then an exponential
    relaxation to 25 deg with time scale period / 8 (time mean over a cycle in closed form)."""
    phase = np.mod(t - t0, period)
    return 25.0 + 15.0 * np.exp(-8.0 * phase / period)


def test_cycle_slopes_mean_over_whole_cycles() -> None:
    """The cycle mean of a periodic surge series is its closed-form cycle mean, whatever the
    record's start phase and length (whole cycles only); the period and the surges are
    found; the drift and the phase sensitivity vanish to the sampling error."""
    from continuum.fronts.measure import cycle_slopes

    period = 100.0
    exact = 25.0 + 15.0 * (1.0 - math.exp(-8.0)) / 8.0
    for start, end in ((0.0, 450.0), (37.0, 530.0), (61.0, 390.0)):
        t = np.arange(start, end, 0.25)
        deg = _relaxation_series(t, period, t0=0.0)
        ft = np.tan(np.radians(deg))
        c = cycle_slopes(ALPHA, t, ft, ft, np.ones(t.size, dtype=bool))
        assert c.cycles == len(c.surge_times) - 1 >= 2
        assert c.period == pytest.approx(period, abs=0.25)
        assert c.mean_deg == pytest.approx(exact, abs=0.02)
        assert c.drift_deg < 0.01
        assert c.sem_deg < 0.01
        assert c.max_deg == pytest.approx(40.0, abs=0.5)
        assert c.min_deg == pytest.approx(25.0 + 15.0 * math.exp(-8.0), abs=0.05)
        # the interface series is the same record here, so its cycle mean is the same
        assert c.interface_mean_deg == pytest.approx(c.mean_deg)


def test_cycle_slopes_needs_two_surges_and_ignores_small_wiggles() -> None:
    """A steady front with wiggles below the prominence, or a record with a single surge,
    has no whole cycle: NaN means and zero cycles. A bad prominence is refused."""
    from continuum.fronts.measure import cycle_slopes

    t = np.arange(0.0, 300.0, 1.0)
    wiggle = 26.5 + 1.0 * np.sin(2 * math.pi * t / 30.0)
    ft = np.tan(np.radians(wiggle))
    sel = np.ones(t.size, dtype=bool)
    c = cycle_slopes(ALPHA, t, ft, ft, sel, prominence_deg=3.0)
    assert c.cycles == 0
    assert math.isnan(c.mean_deg)
    assert cycle_slopes(ALPHA, t, ft, ft, sel, prominence_deg=1.0).cycles >= 8
    one = np.tan(np.radians(_relaxation_series(t, 1000.0, t0=50.0)))
    c1 = cycle_slopes(ALPHA, t, one, one, sel)
    assert len(c1.surge_times) == 1
    assert c1.cycles == 0
    assert math.isnan(c1.mean_deg)
    with pytest.raises(ValueError, match="prominence_deg"):
        cycle_slopes(ALPHA, t, ft, ft, sel, prominence_deg=math.nan)


def test_cycle_slopes_drift_is_the_change_when_the_run_is_one_cycle_shorter() -> None:
    """A series whose level rises by 0.5 deg a cycle (equal cycles) has a cycle mean that
    changes by 0.25 deg when the last cycle is dropped; the standard error of the cycle
    means is that of an arithmetic sequence of step 0.5."""
    from continuum.fronts.measure import cycle_slopes

    period = 80.0
    t = np.arange(0.0, 400.0, 0.5)
    deg = _relaxation_series(t, period) + 0.5 * np.floor(t / period)
    ft = np.tan(np.radians(deg))
    c = cycle_slopes(ALPHA, t, ft, ft, np.ones(t.size, dtype=bool))
    assert c.cycles >= 3
    assert c.drift_deg == pytest.approx(0.25, abs=0.02)
    n = c.cycles
    sem = 0.5 * math.sqrt(n * (n + 1) / 12.0) / math.sqrt(n)
    assert c.sem_deg == pytest.approx(sem, rel=0.02)


def test_cycle_mean_of_a_real_front_converges_in_the_snapshots() -> None:
    """On a short erodible run (three-layer model, grain rates), the cycle mean does not
    depend on how densely the run is sampled once the snapshots resolve the surges
    (150 and 300 snapshots over ~6 cycles), and its cycle-to-cycle drift is below 0.2 deg."""
    out = []
    for n in (151, 301):
        res = erodible_front(
            RH, alpha_deg=ALPHA, cells=400, length=200.0, t_end=150.0, n_snapshots=n,
            ejection=GAS, interface=GrainExchange(),
        )  # fmt: skip
        c = res.measurement.cycles
        assert c is not None
        assert c.cycles >= 3
        assert c.drift_deg < 0.2
        out.append(c.mean_deg)
    assert abs(out[0] - out[1]) < 0.05


def test_surge_peaks_are_those_of_scipy_find_peaks() -> None:
    """The hand-written peak search of the cycle measurement finds the same peaks as
    scipy.signal.find_peaks(y, prominence=p) on random walks, noisy surge series and series
    with flat tops, for several prominences."""
    from scipy.signal import find_peaks

    from continuum.fronts.measure import _peaks

    rng = np.random.default_rng(7)
    t = np.arange(0.0, 400.0, 1.0)
    series = [np.cumsum(rng.normal(size=400)) for _ in range(20)]
    series += [_relaxation_series(t, 90.0, t0=s) + rng.normal(0, 0.5, 400) for s in (0, 33)]
    series += [np.round(np.cumsum(rng.normal(size=300))) for _ in range(10)]  # plateaus
    for y in series:
        for p in (0.5, 1.0, 3.0, 8.0):
            np.testing.assert_array_equal(_peaks(y, p), find_peaks(y, prominence=p)[0])
