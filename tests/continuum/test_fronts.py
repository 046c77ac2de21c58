"""Tests of the avalanche-front model, scheme, travelling wave and scenarios (docs/fronts.md)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.integrate import quad

from continuum.fronts.measure import front_position, measure_front
from continuum.fronts.model import (
    FrontModel,
    FrontRheology,
    illustrative_rheology,
    params_from_grain,
    shape_function,
    velocity_profile,
)
from continuum.fronts.scenarios import erodible_front, rigid_front
from continuum.fronts.scheme import Boundaries, Grid, SchemeOptions, Solver, State, solve
from continuum.fronts.wave import travelling_wave
from continuum.laws.rheology import ExponentialLaw
from core_grain.params import GrainParams
from granflow.cli import main

ALPHA = math.degrees(math.atan(0.3))
RH = illustrative_rheology(0.0, 0.0)
RH_OTHER = illustrative_rheology(0.5, 0.25)


@pytest.fixture(scope="module")
def rigid_runs() -> dict[int, object]:
    """Scenario 1 (h_inf = 2 d, L = 200 d) on three grids, shared by several tests."""
    return {n: rigid_front(RH, alpha_deg=ALPHA, cells=n) for n in (200, 400, 800)}


# ---- model -------------------------------------------------------------------------------


def test_shape_function_is_the_depth_average_of_the_profile() -> None:
    # independent check of the closed form: quadrature of u(z) over the depth
    for h in (0.3, 2.0, 10.0):
        i, phi, cos_a = 0.2, 0.6, 0.9
        mean = quad(lambda z, h=h: velocity_profile(z, h, 0.2, 0.6, 0.9), 0.0, h)[0] / h
        g = float(shape_function(np.array([h]))[0])
        assert mean == pytest.approx(i * math.sqrt(phi * cos_a) * g, rel=1e-10)


def test_shape_function_limits() -> None:
    h = np.array([1e-6, 1e-5, 1e-3])
    assert np.allclose(shape_function(h), h / 2 + h**2 / 6, rtol=1e-8)
    # thick layers: the +d shift is a correction of relative order 1/h to Bagnold
    big = np.array([1e4])
    ratio = shape_function(big) / shape_function(big, "hydrostatic")
    assert ratio[0] == pytest.approx(1.0, abs=5e-4)
    assert ratio[0] > 1.0
    # continuity at the switch between series and closed form
    a, b = shape_function(np.array([1e-4 * (1 - 1e-9), 1e-4 * (1 + 1e-9)]))
    assert a == pytest.approx(b, rel=1e-7)


def test_steady_speed_matches_the_incline_solver() -> None:
    # independent code: continuum.flows.incline integrates the depth-resolved profile (SI units)
    from continuum.flows.incline import solve_incline
    from continuum.material import Material

    mat = Material(d=5e-4, phi=0.6)
    m = FrontModel(RH, ALPHA, phi=mat.phi)
    for h in (0.5, 2.0, 8.0):
        res = solve_incline(ALPHA, h * mat.d, RH.law, mat)
        u_front = float(m.steady_speed(np.array([h]))[0]) * math.sqrt(mat.g * mat.d)
        assert u_front == pytest.approx(res.u_mean, rel=1e-6)


def test_basal_friction_inverts_the_steady_speed() -> None:
    m = FrontModel(RH, ALPHA)
    h = np.array([0.5, 2.0, 5.0, 20.0])
    for mu in (0.2, 0.3, 0.45):
        u = m.steady_speed(h, mu)
        assert np.allclose(m.basal_friction(h, u), mu, rtol=1e-10)


def test_friction_is_capped_at_mu_inf_and_reaches_it_at_the_tip() -> None:
    m = FrontModel(RH, ALPHA)
    h = np.geomspace(1e-8, 50.0, 200)
    mu = m.basal_friction(h, np.full_like(h, 1.0))
    assert np.all(mu <= RH.mu_inf)
    assert mu[0] == RH.mu_inf
    assert np.all(np.diff(mu) <= 1e-15)  # thinner layer at the same speed: higher I
    assert m.basal_friction(np.array([5.0]), np.array([0.0]))[0] == RH.law.mu_min


def test_exchange_closures() -> None:
    h, mu_b, slope = np.array([0.0, 0.5, 4.0]), np.array([0.3, 0.3, 0.3]), np.array([0.25] * 3)
    stress = FrontModel(RH, ALPHA, erosion_speed=2.0)
    bcre = FrontModel(RH, ALPHA, erosion_speed=2.0, exchange="slope")
    mu_i = (h * mu_b + slope) / (h + 1.0)
    mu_d = RH.law.mu_min
    assert np.allclose(stress.exchange_rate(h, mu_b, slope), 2.0 * h / (h + 1) * (mu_i - mu_d))
    assert np.allclose(bcre.exchange_rate(h, mu_b, slope), 2.0 * h / (h + 1) * (slope - mu_d))
    assert stress.exchange_rate(h, mu_b, slope)[0] == 0.0  # no flow, no exchange
    with pytest.raises(ValueError, match="exchange"):
        FrontModel(RH, ALPHA, exchange="bcre")  # type: ignore[arg-type]


def test_bad_parameters_are_rejected_with_names() -> None:
    with pytest.raises(ValueError, match="mu_inf"):
        FrontRheology(ExponentialLaw(0.2, 0.3, 0.2), mu_inf=0.6)
    with pytest.raises(ValueError, match="alpha_deg"):
        FrontModel(RH, 30.0)  # tan 30 deg > mu_inf = 0.499
    with pytest.raises(ValueError, match="alpha_deg"):
        FrontModel(RH, float("nan"))
    with pytest.raises(ValueError, match="cells"):
        Grid(10.0, 2)
    with pytest.raises(ValueError, match=r"\(e, f\)"):
        illustrative_rheology(0.3, 0.1)
    with pytest.raises(ValueError, match="metastable"):
        erodible_front(RH, alpha_deg=5.0, cells=50, t_end=1.0)


def test_stored_transitions_match_core_grain() -> None:
    from core_grain.transition_points import transitions

    tr = transitions(GrainParams(e=0.0, f=0.0))
    rh = params_from_grain(GrainParams(e=0.0, f=0.0))
    assert rh.law.mu_min == pytest.approx(tr.mu_d, abs=1e-5)
    assert rh.mu_inf == pytest.approx(tr.mu_inf, abs=1e-3)
    assert rh.law.i_d == pytest.approx(tr.I_d, rel=1e-3)


@pytest.mark.slow
def test_stored_transitions_match_core_grain_other() -> None:
    from core_grain.transition_points import transitions

    tr = transitions(GrainParams(e=0.5, f=0.25))
    rh = params_from_grain(GrainParams(e=0.5, f=0.25))
    assert rh.law.mu_min == pytest.approx(tr.mu_d, abs=1e-5)
    assert rh.mu_inf == pytest.approx(tr.mu_inf, abs=1e-3)


# ---- scheme invariants ----------------------------------------------------------------------


def test_lake_at_rest_is_exact_for_the_hyperbolic_operator() -> None:
    # alpha = 0, flat free surface over a bumpy bed, u = 0: no flux, no momentum change
    m = FrontModel(RH, 0.0)
    g = Grid(50.0, 100)
    b = 1.0 + 0.5 * np.sin(g.x / 3.0) ** 2
    h = 3.0 - b
    solver = Solver(m, g, Boundaries(left="wall", right="wall"))
    dh, dq, _ = solver.rhs(h, np.zeros_like(h), b)
    assert np.max(np.abs(dh)) == 0.0
    assert np.max(np.abs(dq)) < 1e-13


def test_pile_below_threshold_stays_exactly_at_rest() -> None:
    # static layer at mu_d < tan(alpha) < mu_s with a heap whose flanks stay below mu_s
    m = FrontModel(RH, ALPHA)
    g = Grid(100.0, 200)
    flank = 0.2  # tan(alpha) +/- 0.2 is within (0.1, 0.5) < mu_s = 0.577
    heap = np.clip(10.0 - flank * np.abs(g.x - 50.0), 0.0, None)
    b0 = 5.0 + heap
    run = solve(m, g, np.zeros(g.cells), np.zeros(g.cells), b0, 200.0, n_snapshots=3)
    assert run.status == 0
    assert np.array_equal(run.b[-1], b0)
    assert np.all(run.h[-1] == 0.0)


def test_pile_above_threshold_fails() -> None:
    # the same heap with flanks steeper than mu_s must not stay at rest
    m = FrontModel(RH, ALPHA)
    g = Grid(100.0, 200)
    heap = np.clip(10.0 - 0.9 * np.abs(g.x - 50.0), 0.0, None)
    b0 = 5.0 + heap
    run = solve(m, g, np.zeros(g.cells), np.zeros(g.cells), b0, 50.0, n_snapshots=3)
    assert not np.array_equal(run.b[-1], b0)
    assert run.mass_error < 1e-12


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_positivity_and_mass_with_random_releases(seed: int) -> None:
    rng = np.random.default_rng(seed)
    m = FrontModel(RH, ALPHA, erosion_speed=rng.uniform(0.0, 3.0))
    g = Grid(120.0, 240)
    h0 = np.where(rng.random(g.cells) < 0.2, rng.uniform(0.0, 6.0, g.cells), 0.0)
    u0 = rng.normal(0.0, 1.0, g.cells)
    b0 = rng.uniform(0.0, 3.0) + np.zeros(g.cells)
    run = solve(m, g, h0, u0, b0, 40.0, boundaries=Boundaries("wall", "outflow"), n_snapshots=5)
    assert run.status == 0
    assert run.min_h >= 0.0
    assert np.all(run.b >= 0.0)
    assert run.mass_error < 1e-12


def test_mass_is_conserved_with_inflow_outflow_and_exchange() -> None:
    res = erodible_front(RH, alpha_deg=ALPHA, cells=200, length=200.0, t_end=150.0)
    assert res.run.inflow > 0.0
    assert res.run.outflow > 0.0  # the avalanche leaves the domain
    assert res.run.mass_error < 1e-12


def test_friction_stops_a_layer_below_mu_d() -> None:
    # tan(alpha) < mu_d: a released layer stops and joins the bed; mass stays
    m = FrontModel(RH, 5.0)
    g = Grid(60.0, 120)
    h0 = np.where(np.abs(g.x - 30) < 5, 2.0, 0.0)
    run = solve(m, g, h0, np.full(g.cells, 0.5), np.zeros(g.cells), 60.0, n_snapshots=3)
    assert np.all(run.h[-1] == 0.0)
    assert np.sum(run.b[-1]) * g.dx == pytest.approx(np.sum(h0) * g.dx, rel=1e-12)


# ---- travelling wave (scenario 1) -----------------------------------------------------------


def test_travelling_wave_ode_solution() -> None:
    m = FrontModel(RH, ALPHA, erosion_speed=0.0)
    w = travelling_wave(m, 2.0)
    assert w.status == 0
    assert w.c == pytest.approx(float(m.steady_speed(2.0)))
    # the ODE dh/ds = mu_b(h, c) - tan(alpha), checked by centred differences
    k = slice(100, -100, 50)
    dhds = np.gradient(w.h, w.s)[k]
    rhs = m.basal_friction(w.h[k], np.full(w.h[k].size, w.c)) - m.tan_alpha
    assert np.allclose(dhds, rhs, rtol=2e-3, atol=1e-6)
    # tip: free-surface stress ratio tan(alpha) - dh/dx equals mu_inf exactly below h_cap
    assert 0.0 < w.h_cap < w.h_inf
    assert w.h[-1] == pytest.approx(w.h_inf, rel=1e-5)


def test_rigid_front_matches_travelling_wave(rigid_runs: dict) -> None:
    res = rigid_runs[800]  # dx = 0.25 d, the finest grid of the fast suite
    assert res.run.mass_error < 1e-12
    assert res.shape_error < 0.01
    assert res.measurement.front_speed == pytest.approx(res.wave.c, rel=0.01)
    # the cap selects the front slope: atan(mu_inf) from the field, within 1 degree
    assert abs(res.measurement.front_slope_deg - math.degrees(math.atan(RH.mu_inf))) < 1.0


def test_rigid_front_shape_error_decreases_with_refinement(rigid_runs: dict) -> None:
    errs = [rigid_runs[n].shape_error for n in (200, 400, 800)]
    assert errs[0] > errs[1] > errs[2]
    order = math.log2(errs[1] / errs[2])
    assert 0.7 < order < 2.5


def test_grid_convergence_of_front_position(rigid_runs: dict) -> None:
    # x_f(t) at the last 10 snapshots on three grids: observed order from differences
    xf = {n: rigid_runs[n].measurement.x_front[-10:] for n in (200, 400, 800)}
    d1 = np.max(np.abs(xf[200] - xf[400]))
    d2 = np.max(np.abs(xf[400] - xf[800]))
    order = math.log2(d1 / d2)
    assert 0.7 < order < 2.5


@pytest.mark.slow
def test_rigid_front_finest_grid() -> None:
    res = rigid_front(RH, alpha_deg=ALPHA, cells=3200)
    assert res.shape_error < 0.003
    assert res.run.mass_error < 1e-12


# ---- scenario 2 -----------------------------------------------------------------------------


@pytest.mark.parametrize("rh", [RH, RH_OTHER], ids=["e0_f0", "e0.5_f0.25"])
def test_erodible_front_weak_exchange_keeps_the_mu_inf_slope(rh: FrontRheology) -> None:
    # with little entrainment the free surface at the front is selected by the cap
    alpha = math.degrees(math.atan(0.5 * (rh.law.mu_min + min(rh.mu_inf, rh.mu_s))))
    res = erodible_front(
        rh, alpha_deg=alpha, erosion_speed=0.05, cells=400, length=200.0, t_end=200.0
    )
    m = res.measurement
    assert res.run.mass_error < 1e-12
    assert math.isfinite(m.front_slope_deg)
    assert abs(m.front_slope_deg - math.degrees(math.atan(rh.mu_inf))) < 1.0


@pytest.fixture(scope="module")
def erodible_runs() -> dict[str, object]:
    """Scenario 2 (feed, V_e = 1, L = 200 d, 400 cells, t_end = 150) for both rheologies."""
    out = {}
    for name, rh in (("e0_f0", RH), ("e0.5_f0.25", RH_OTHER)):
        alpha = math.degrees(math.atan(0.5 * (rh.law.mu_min + min(rh.mu_inf, rh.mu_s))))
        out[name] = erodible_front(rh, alpha_deg=alpha, cells=400, length=200.0, t_end=150.0)
    return out


@pytest.mark.xfail(
    strict=True,
    reason="the model does not select them: entrainment drag steepens the front beyond "
    "mu_inf and the interface slope lies between mu_d and tan(alpha) (docs/fronts.md, sec. 8)",
)
@pytest.mark.parametrize("name", ["e0_f0", "e0.5_f0.25"])
def test_erodible_front_selects_seed_slopes(erodible_runs: dict, name: str) -> None:
    res = erodible_runs[name]
    rh, m = res.model.rheology, res.measurement
    assert abs(m.front_slope_deg - math.degrees(math.atan(rh.mu_inf))) < 1.0
    assert abs(m.interface_slope_deg - math.degrees(math.atan(rh.law.mu_min))) < 1.0


@pytest.mark.parametrize("name", ["e0_f0", "e0.5_f0.25"])
def test_erodible_front_slope_is_mu_inf_plus_entrainment_drag(
    erodible_runs: dict, name: str
) -> None:
    # tip balance (docs/fronts.md, sec. 8): tan(alpha) - ds/dx = mu_inf + E u / (g' h), and
    # E u / (g' h) -> V_e u_f (tan(alpha) - mu_d) / cos(alpha) as h -> 0 on the intact layer
    res = erodible_runs[name]
    model, m = res.model, res.measurement
    drag = model.erosion_speed * m.front_speed * (model.tan_alpha - model.rheology.law.mu_min)
    predicted = math.degrees(math.atan(model.rheology.mu_inf + drag / model.g_normal))
    assert res.run.mass_error < 1e-12
    assert m.front_slope_deg == pytest.approx(predicted, abs=1.0)
    # and the interface lies strictly between atan(mu_d) and the pile slope
    assert math.degrees(math.atan(model.rheology.law.mu_min)) + 1.0 < m.interface_slope_deg
    assert m.interface_slope_deg < model.alpha_deg - 0.5


def test_release_trigger_starts_an_avalanche() -> None:
    res = erodible_front(
        RH, alpha_deg=ALPHA, trigger="release", cells=300, length=300.0, t_end=100.0
    )
    m = res.measurement
    assert res.run.mass_error < 1e-12
    assert m.x_front[-1] > m.x_front[1] + 20.0  # the front ran downslope
    assert np.min(res.run.b[-1]) < 5.0 - 2.0  # and eroded the layer below the released depth


# ---- measurement and CLI --------------------------------------------------------------------


def test_front_position_interpolates() -> None:
    x = np.arange(10.0)
    h = np.clip(6.0 - x, 0.0, None)
    assert front_position(x, h, 2.5) == pytest.approx(3.5)
    with pytest.raises(ValueError, match="no front"):
        front_position(x, h, 10.0)


def test_measure_reports_missing_interface_on_rigid_bed(rigid_runs: dict) -> None:
    m = measure_front(rigid_runs[200].run, h_ref=2.0)
    assert m.status == 1
    assert "interface" in m.message
    assert not math.isfinite(m.interface_slope_deg)


def test_cli_front_json(capsys: pytest.CaptureFixture[str], tmp_path) -> None:
    csv_path = tmp_path / "f.csv"
    rc = main(
        [
            "front",
            "--scenario",
            "rigid",
            "--cells",
            "100",
            "--length",
            "100",
            "--t-end",
            "40",
            "--snapshots",
            "5",
            "--json",
            "--quiet",
            "--csv",
            str(csv_path),
        ]
    )
    assert rc == 0
    out = json.loads(capsys.readouterr().out)
    for key in ("front_speed", "front_slope_deg", "interface_slope_deg", "mass_error"):
        assert key in out
    assert out["mass_error"] < 1e-12
    assert csv_path.read_text().splitlines()[0] == "t,x,h,u,b"


def test_cli_front_bad_angle(capsys: pytest.CaptureFixture[str]) -> None:
    rc = main(["front", "--scenario", "rigid", "--alpha", "95", "--quiet"])
    assert rc == 2
    assert "alpha_deg" in capsys.readouterr().err


def test_cli_front_plot_and_gif(tmp_path) -> None:
    png, gif = tmp_path / "f.png", tmp_path / "f.gif"
    rc = main(
        [
            "front",
            "--scenario",
            "erodible",
            "--cells",
            "100",
            "--length",
            "100",
            "--t-end",
            "30",
            "--snapshots",
            "4",
            "--quiet",
            "--plot",
            str(png),
            "--animate",
            str(gif),
        ]
    )
    assert rc == 0
    assert png.stat().st_size > 1000
    assert gif.read_bytes()[:3] == b"GIF"


def test_scheme_options_validation() -> None:
    with pytest.raises(ValueError, match="cfl"):
        SchemeOptions(cfl=0.9)
    with pytest.raises(ValueError, match="order"):
        SchemeOptions(order=3)
    s = State(np.ones(3), np.ones(3), np.zeros(3))
    assert np.allclose(s.velocity(), 1.0)
