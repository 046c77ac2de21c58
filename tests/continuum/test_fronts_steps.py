"""The named steps of the front scheme (continuum.fronts.scheme), each tested alone.

Units: d, sqrt(g d), sqrt(d/g).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from continuum.fronts import scheme as sc
from continuum.fronts.model import FrontModel, illustrative_rheology
from continuum.fronts.scheme import Boundaries, Grid, SchemeOptions, Solver, State

RH = illustrative_rheology(0.0, 0.0)
ALPHA = math.degrees(math.atan(0.3))


def model(**kw) -> FrontModel:
    return FrontModel(RH, kw.pop("alpha_deg", ALPHA), **kw)


# ---- the hyperbolic operator ------------------------------------------------------------


def test_muscl_faces_first_order_are_the_cell_values():
    rng = np.random.default_rng(1)
    hp, up, bp = rng.uniform(0, 2, 12), rng.normal(size=12), rng.uniform(0, 1, 12)
    h_m, h_p, u_m, u_p, b_m, b_p = sc._muscl_faces(hp, up, bp, 1, 1e-10)
    for lo, hi, c in ((h_m, h_p, hp), (u_m, u_p, up)):
        np.testing.assert_array_equal(lo, c[1:-1])
        np.testing.assert_array_equal(hi, c[1:-1])
    # the bed at a face is (h + b) - h: the cell's bed up to round-off
    np.testing.assert_allclose(b_m, bp[1:-1], rtol=0, atol=1e-15)
    np.testing.assert_array_equal(b_m, b_p)


def test_muscl_faces_second_order_are_exact_on_linear_data():
    x = np.arange(10.0)
    hp, up, bp = 1.0 + 0.5 * x, 0.25 * x, 2.0 - 0.125 * x
    h_m, h_p, u_m, u_p, b_m, b_p = sc._muscl_faces(hp, up, bp, 2, 1e-10)
    xc = x[1:-1]
    np.testing.assert_allclose(h_m, 1.0 + 0.5 * (xc - 0.5), rtol=1e-15)
    np.testing.assert_allclose(h_p, 1.0 + 0.5 * (xc + 0.5), rtol=1e-15)
    np.testing.assert_allclose(u_p - u_m, 0.25, rtol=1e-15)
    np.testing.assert_allclose(b_m, 2.0 - 0.125 * (xc - 0.5), rtol=1e-15)
    np.testing.assert_allclose(b_p, 2.0 - 0.125 * (xc + 0.5), rtol=1e-15)


def test_muscl_faces_limit_at_an_extremum_and_in_dry_cells():
    hp = np.array([1.0, 2.0, 1.0, 1.0, 0.0, 0.0])
    up = np.array([0.0, 1.0, 3.0, 4.0, 5.0, 6.0])
    h_m, h_p, u_m, u_p, *_ = sc._muscl_faces(hp, up, np.zeros(6), 2, 1e-10)
    assert h_m[0] == h_p[0] == 2.0  # a peak: minmod slope 0
    assert u_m[3] == u_p[3] == 5.0  # a dry cell: no velocity slope


def test_hydrostatic_fluxes_of_a_lake_at_rest_balance_the_bed_source():
    g = 0.9
    b = np.array([0.0, 0.3, 0.8, 0.5, 0.1, 0.4])
    h = 2.0 - b  # flat free surface, u = 0
    faces = sc._muscl_faces(h, np.zeros(6), b, 2, 1e-10)
    fh, fq_left, fq_right = sc._hydrostatic_fluxes(*faces, g)
    np.testing.assert_array_equal(fh, 0.0)
    src = sc._centred_source(*faces, g)
    # per cell: -(F_right face, left-seen - F_left face, right-seen) + source = 0
    np.testing.assert_allclose(-(fq_left[1:] - fq_right[:-1]) + src, 0.0, atol=1e-15)


def test_hydrostatic_fluxes_let_no_water_onto_a_higher_dry_bed():
    g = 1.0
    hp = np.array([1.0, 1.0, 1.0, 0.0, 0.0, 0.0])
    bp = np.array([0.0, 0.0, 0.0, 2.0, 2.0, 2.0])  # a step above the free surface
    faces = sc._muscl_faces(hp, np.zeros(6), bp, 1, 1e-10)
    fh, fq_left, fq_right = sc._hydrostatic_fluxes(*faces, g)
    np.testing.assert_array_equal(fh, 0.0)
    # the wall of the step pushes back with the full hydrostatic force g h^2 / 2
    assert fq_left[1] == pytest.approx(0.5 * g * 1.0**2, rel=1e-15)  # faces 0 | 1 | 2
    assert fq_right[1] == 0.0


def test_hydrostatic_fluxes_of_a_uniform_flow_are_the_physical_flux():
    g, h, u = 1.0, 1.5, 0.7
    n = 6
    faces = sc._muscl_faces(np.full(n, h), np.full(n, u), np.zeros(n), 2, 1e-10)
    fh, fq_left, fq_right = sc._hydrostatic_fluxes(*faces, g)
    np.testing.assert_allclose(fh, h * u, rtol=1e-15)
    np.testing.assert_allclose(fq_left, h * u * u + 0.5 * g * h * h, rtol=1e-15)
    np.testing.assert_array_equal(fq_left, fq_right)  # flat bed: no hydrostatic correction
    np.testing.assert_array_equal(sc._centred_source(*faces, g), 0.0)


def test_heun_refuses_a_step_that_empties_a_cell():
    m = model(erosion_speed=0.0)
    g = Grid(20.0, 20)
    h = np.where(g.x < 10.0, 1.0, 0.0)
    s = State(h, h * 2.0, np.zeros(20))
    solver = Solver(m, g)
    assert solver._heun(s, 100.0 * solver.max_dt(s)) is None
    h2, _q2, f1, f2 = solver._heun(s, solver.max_dt(s))
    assert np.min(h2) >= 0.0
    # mass balance of the stage: sum h changes by the boundary fluxes only
    dt = solver.max_dt(s)
    assert np.sum(h2 - h) * g.dx == pytest.approx(0.5 * dt * (f1[0] + f2[0] - f1[-1] - f2[-1]))


# ---- the source steps -------------------------------------------------------------------


def test_arrest_puts_stopped_layers_into_the_bed():
    s = State(np.array([1.0, 0.5, 0.0]), np.array([0.0, 0.2, 0.0]), np.array([2.0, 2.0, 3.0]))
    sc._arrest(s)
    np.testing.assert_array_equal(s.h, [0.0, 0.5, 0.0])
    np.testing.assert_array_equal(s.b, [3.0, 2.0, 3.0])


def test_friction_stops_a_slow_layer_exactly_and_keeps_the_direction():
    m = model()
    solver = Solver(m, Grid(10.0, 4))
    h = np.array([2.0, 2.0, 2.0, 0.0])
    dt = 0.1
    a = dt * m.g_normal
    mu_d = m.rheology.mu_d(h[:3])
    u = np.array([0.5 * a * mu_d[0], -3.0, 3.0, 0.0])  # the first below the stopping speed
    q = solver._friction(h, h * u, dt)
    assert q[0] == 0.0
    assert q[3] == 0.0
    assert q[1] < 0.0 < q[2]
    assert q[2] == -q[1]
    assert abs(q[2] / h[2]) < 3.0  # friction slows it


def test_implicit_friction_solves_its_equation_inside_the_bracket():
    m = model()
    hm = np.array([0.2, 0.5, 2.0, 8.0, 20.0, 60.0])
    um = np.array([0.3, 0.3, 1.0, 4.0, 10.0, 30.0])
    a = 0.5 * m.g_normal  # a long step: the guesses are off by up to 40 %
    mud = m.rheology.mu_d(hm)
    assert np.all(um > a * mud)  # all moving
    eq = sc._ImplicitFriction.of(m, hm, um, mud, a)
    lo, hi = eq.bracket()
    assert np.max(np.abs(eq.residual(eq.guess(lo, hi))) / um) > 0.1
    w = eq.solve(30)
    assert np.all((lo <= w) & (w <= hi))
    assert np.all(np.abs(eq.residual(w)) <= 1e-13 * um)
    # the friction it implies lies between mu_d(h) and mu_inf
    mu_eff = (um - w) / a
    assert np.all(mu_eff >= mud - 1e-12)
    assert np.all(mu_eff <= RH.mu_inf + 1e-12)


def test_exchange_keeps_h_b_and_mass():
    m = model(alpha_deg=18.76, erosion_speed=5.0)
    g = Grid(20.0, 20)
    solver = Solver(m, g)
    rng = np.random.default_rng(3)
    h = rng.uniform(0.0, 0.5, 20)
    b = rng.uniform(0.0, 0.5, 20)
    s = State(h.copy(), h * rng.uniform(0.0, 3.0, 20), b.copy())
    sc._arrest(s)
    mass = np.sum(s.h + s.b)
    h_before, q_before, u_before = s.h.copy(), s.q.copy(), s.velocity(1e-10)
    solver._exchange(s, 1.0)
    assert np.all(s.h >= 0.0)
    assert np.all(s.b >= 0.0)
    assert np.sum(s.h + s.b) == pytest.approx(mass, rel=1e-14)
    eroded, deposited = s.h > h_before, (s.h < h_before) & (s.h > 0.0)
    assert np.any(eroded)
    assert np.any(deposited)
    # erosion keeps the momentum (grains join at rest), deposition keeps the velocity
    np.testing.assert_array_equal(s.q[eroded], q_before[eroded])
    np.testing.assert_allclose(s.q[deposited] / s.h[deposited], u_before[deposited], rtol=1e-14)


def test_failure_releases_the_top_layer_of_a_steep_bare_bed():
    m = model(alpha_deg=18.76)
    g = Grid(10.0, 10)
    solver = Solver(m, g)
    b = np.clip(8.0 - 1.5 * g.x, 0.0, None)  # bed slope far above mu_s where b > 0
    s = State(np.zeros(10), np.zeros(10), b.copy())
    solver._failure(s)
    released = s.h > 0.0
    assert np.any(released)
    np.testing.assert_allclose(s.h[released], np.minimum(b[released], 1.0))
    np.testing.assert_array_equal(s.h + s.b, b)
    np.testing.assert_array_equal(s.q, 0.0)  # at rest


def test_failure_leaves_a_gentle_bed():
    solver = Solver(model(alpha_deg=18.76), Grid(10.0, 10))
    s = State(np.zeros(10), np.zeros(10), np.full(10, 5.0))
    solver._failure(s)
    np.testing.assert_array_equal(s.h, 0.0)
    np.testing.assert_array_equal(s.b, 5.0)


# ---- the run ----------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("kw", "match"),
    [
        ({"t_end": math.nan}, "t_end=nan is out of range"),
        ({"n_snapshots": 1}, "n_snapshots=1 is out of range"),
        ({"h0": np.zeros(3)}, r"h0 has shape \(3,\)"),
        ({"u0": np.full(8, np.inf)}, "u0 must be finite everywhere"),
        ({"b0": np.full(8, -1.0)}, "h0 and b0 must be >= 0 everywhere"),
    ],
)
def test_check_solve_inputs_rejects(kw, match):
    args = {"h0": np.zeros(8), "u0": np.zeros(8), "b0": np.zeros(8), "t_end": 1.0}
    args["n_snapshots"] = 3
    args.update(kw)
    with pytest.raises(ValueError, match=match):
        sc._check_solve_inputs(Grid(8.0, 8), **args)


def test_initial_state_copies_and_sets_the_momentum():
    h0, u0, b0 = np.array([1.0, 2.0]), np.array([0.5, -1.0]), np.array([3.0, 0.0])
    s = sc._initial_state(h0, u0, b0)
    np.testing.assert_array_equal(s.q, [0.5, -2.0])
    assert s.t == 0.0
    s.h[0] = 9.0
    s.b[0] = 9.0
    assert h0[0] == 1.0
    assert b0[0] == 3.0


def test_mass_budget_accounts_for_the_boundary_fluxes():
    dx = 0.5
    s0 = State(np.ones(4), np.zeros(4), np.ones(4))
    budget = sc._MassBudget(sc.total_mass(s0, dx), 1.0)
    assert budget.m0 == 4.0
    s1 = State(np.array([1.0, 1.0, 1.0, 1.5]), np.zeros(4), np.ones(4))  # + 0.25 d^2
    budget.add(s1, 0.1, (0.5, 0.25), dx)
    assert (budget.steps, budget.dt_sum, budget.inflow, budget.outflow) == (1, 0.1, 0.5, 0.25)
    assert budget.mass_error == 0.0  # 4.25 = 4 + 0.5 - 0.25
    s2 = State(np.array([0.5, 1.0, 1.0, 1.5]), np.zeros(4), np.ones(4))  # 0.25 lost
    budget.add(s2, 0.2, (0.0, 0.0), dx)
    assert budget.mass_error == pytest.approx(0.25 / 4.5, rel=1e-15)
    assert budget.min_h == 0.5
    assert budget.steps == 2


def test_snapshots_record_when_due_at_the_exact_time():
    s = State(np.ones(3), np.full(3, 2.0), np.zeros(3))
    snaps = sc._Snapshots(np.linspace(0.0, 1.0, 3), 1.0, s)
    calls = []
    assert snaps.pending
    assert snaps.next_time == 0.5
    s.t = 0.4
    snaps.record_if_due(s, 1e-10, lambda t, te: calls.append((t, te)))
    assert len(snaps.h) == 1
    assert not calls
    s.t = 0.5 - 1e-14  # round-off short of the snapshot: recorded at 0.5 exactly
    snaps.record_if_due(s, 1e-10, lambda t, te: calls.append((t, te)))
    assert (len(snaps.h), s.t, calls) == (2, 0.5, [(0.5, 1.0)])
    np.testing.assert_array_equal(snaps.u[-1], 2.0)
    s.t = 1.0
    snaps.record_if_due(s, 1e-10, None)
    assert not snaps.pending


def test_advance_reports_a_collapsed_step():
    class Collapsing(Solver):
        def step(self, s, dt):
            raise ArithmeticError

    m = model()
    g = Grid(10.0, 10)
    s = State(np.ones(10), np.ones(10), np.zeros(10))
    budget = sc._MassBudget(sc.total_mass(s, g.dx), 1.0)
    s1, status = sc._advance(Collapsing(m, g), s, 1.0, budget)
    assert (s1, status, budget.steps) == (s, 2, 0)
    s2, status = sc._advance(Solver(m, g, Boundaries(right="wall")), s, 1e-3, budget)
    assert status == 0
    assert budget.steps == 1
    assert s2.t == pytest.approx(1e-3, rel=1e-15)  # cut at the next snapshot


def test_solve_reports_the_step_limit():
    m = model()
    g = Grid(10.0, 10)
    h = np.ones(10)
    run = sc.solve(m, g, h, h, np.zeros(10), 50.0, options=SchemeOptions(max_steps=3))
    assert (run.status, run.steps) == (1, 3)
    assert run.message == sc.MESSAGES[1]
    assert len(run.times) == len(run.h) == 1  # only t = 0 reached
