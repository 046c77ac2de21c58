"""The compiled steps of the front solvers (numba) against their numpy references, bit for
bit: the hyperbolic operator (hyperbolic_kernel), the dense sources (dense_sources_kernel:
friction, arrest, grain exchange) and the gas steps 4-7 (gas_kernel), on random states,
and whole runs of both solvers with and without the kernels."""

from __future__ import annotations

import math

import numpy as np
import pytest

from continuum.fronts import scheme
from continuum.fronts.gas import gas_closures
from continuum.fronts.interface import GrainExchange
from continuum.fronts.model import FrontModel, FrontRheology, illustrative_rheology
from continuum.fronts.scenarios import erodible_front
from continuum.fronts.scheme import Boundaries, Grid, SchemeOptions, Solver, State, _arrest
from continuum.fronts.three_layer import GasState, ThreeLayerSolver
from continuum.laws.rheology import JopLaw
from continuum.laws.thickness import ForterrePouliquen

KERNELS = ("hyperbolic_kernel", "dense_sources_kernel", "gas_kernel")
pytestmark = pytest.mark.skipif(
    any(scheme.front_kernel(k, 10**4) is None for k in KERNELS),
    reason="no compiled kernels (GRANFLOW_PURE_PYTHON=1)",
)

ALPHA = math.degrees(math.atan(0.3))
RH = illustrative_rheology(0.0, 0.0)
GAS = gas_closures(0.0, 0.0, ALPHA)
JOP = FrontRheology(law=JopLaw(0.2, 0.55, 0.3), mu_inf=0.5, mu_s=0.45)
FP = illustrative_rheology(0.0, 0.0, thickness=ForterrePouliquen(9.0, 20.0, 2e-3, kappa=0.8))
BOUNDARIES = [
    Boundaries("wall", "outflow"),
    Boundaries("inflow", "wall", h_in=2.0, u_in=1.5),
    Boundaries("outflow", "outflow"),
    Boundaries("inflow", "outflow", h_in=0.5, u_in=-0.2),
]


def _state(rng: np.random.Generator, n: int) -> State:
    """A rough state: dry cells, films below h_dry and below 1e-4 (the shape function's
    series), thick cells, both signs of u, a bed with steps."""
    h = rng.choice([0.0, 1e-12, 3e-5, 0.3, 1.0, 4.0], n) * rng.uniform(0.5, 1.5, n)
    h[rng.random(n) < 0.3] = 0.0
    u = rng.normal(0.0, 2.0, n) * rng.choice([1e-6, 0.1, 1.0, 5.0], n)
    b = np.maximum(rng.normal(5.0, 3.0, n), 0.0)
    b[rng.random(n) < 0.2] = 0.0
    return State(h, h * u, b)


def test_kernels_are_in_use_from_the_threshold_on() -> None:
    n = scheme.KERNEL_MIN_CELLS
    s = ThreeLayerSolver(FrontModel(RH, ALPHA), Grid(10.0, n), GAS)
    assert s._hyperbolic is not None
    assert s._gas_kernel is not None
    assert s.law_code is not None
    assert Solver(FrontModel(JOP, ALPHA), Grid(10.0, n)).law_code is not None
    small = ThreeLayerSolver(FrontModel(RH, ALPHA), Grid(10.0, n - 1), GAS)
    assert small._hyperbolic is None
    assert small._gas_kernel is None
    assert small.law_code is None


@pytest.mark.parametrize("order", [1, 2])
@pytest.mark.parametrize("bc", BOUNDARIES)
def test_hyperbolic_operator_is_numpys_bit_for_bit(order: int, bc: Boundaries) -> None:
    rng = np.random.default_rng(order)
    n = 200
    solver = Solver(FrontModel(RH, ALPHA), Grid(50.0, n), bc, SchemeOptions(order=order))
    for _ in range(20):
        s = _state(rng, n)
        got = solver.rhs(s.h, s.q, s.b)
        ref = solver._rhs_numpy(s.h, s.q, s.b)
        for a, r in zip(got, ref, strict=True):
            assert np.array_equal(a, r)


@pytest.mark.parametrize("rheology", [RH, JOP, FP], ids=["eq6", "jop", "eq6-thickness"])
@pytest.mark.parametrize("pressure", ["modified", "hydrostatic"])
def test_friction_and_arrest_are_numpys_bit_for_bit(rheology, pressure: str) -> None:
    rng = np.random.default_rng(3)
    n = 300
    solver = Solver(FrontModel(rheology, ALPHA, pressure=pressure), Grid(50.0, n))
    moving = 0
    for dt in (1e-3, 0.05, 0.3, 2.0):
        for _ in range(5):
            s = _state(rng, n)
            ref = s.copy()
            ref.q = solver._friction(ref.h, ref.q, dt)
            _arrest(ref)
            got = s.copy()
            mud = solver._friction_arrest(got, dt)
            assert mud is not None  # the compiled path was taken
            for a, r in ((got.h, ref.h), (got.q, ref.q), (got.b, ref.b)):
                assert np.array_equal(a, r)
            moving += int(np.count_nonzero(ref.q))
    assert moving > 1000  # the Newton solve was exercised


@pytest.mark.parametrize("rheology", [RH, JOP, FP], ids=["eq6", "jop", "eq6-thickness"])
@pytest.mark.parametrize("bound", [True, False])
def test_grain_exchange_is_numpys_bit_for_bit(rheology, bound: bool) -> None:
    rng = np.random.default_rng(4)
    n = 300
    itf = GrainExchange(erosion_thickness=1.5, factor=3.0, momentum_bound=bound)
    solver = ThreeLayerSolver(FrontModel(rheology, ALPHA), Grid(50.0, n), GAS, interface=itf)
    for dt in (1e-3, 0.05, 0.5):
        for _ in range(5):
            s = _state(rng, n)
            ref = s.copy()
            solver._grain_exchange(ref, dt)
            got = s.copy()
            mud = rheology.mu_d(got.h)
            mu_s = rheology.mu_s_of(got.b)
            solver._sources_kernel.grain_exchange(
                got.h, got.q, got.b, mud, mu_s, dt, solver._exchange_setup(), solver.law_code
            )
            for a, r in ((got.h, ref.h), (got.q, ref.q), (got.b, ref.b)):
                assert np.array_equal(a, r)
            assert not np.array_equal(ref.h, s.h)  # something was exchanged


@pytest.mark.parametrize("bc", BOUNDARIES)
def test_gas_steps_are_numpys_bit_for_bit(bc: Boundaries) -> None:
    rng = np.random.default_rng(5)
    n = 200
    solver = ThreeLayerSolver(FrontModel(RH, ALPHA), Grid(20.0, n), GAS, bc)
    dx = solver.grid.dx
    for dt in (1e-3, 0.02, 0.1):
        for k in range(6):
            s = _state(rng, n)
            s.b = s.b * rng.choice([0.0, 1.0, 20.0])  # surface slopes far above mu_inf too
            g = np.maximum(rng.normal(0.0, 0.5, n), 0.0) * (k > 0)  # first: no gas at all
            gs = GasState(g, g * rng.normal(0.0, 3.0, n))
            ref, rg = s.copy(), GasState(gs.g.copy(), gs.qg.copy())
            ejected = solver._eject(ref, rg, dt)
            out = solver._transport(rg, dt)
            solver._gas_friction(ref, rg, dt)
            landed = solver._land(ref, rg, dt)
            got, gg = s.copy(), GasState(gs.g.copy(), gs.qg.copy())
            ej, la, out_k = solver._gas_kernel.gas_steps(
                got.h, got.q, got.b, gg.g, gg.qg, dt, solver._gas_setup()
            )
            assert float(np.sum(ej) * dx) == ejected
            assert float(np.sum(la) * dx) == landed
            assert out_k == out
            for a, r in ((got.h, ref.h), (got.q, ref.q), (gg.g, rg.g), (gg.qg, rg.qg)):
                assert np.array_equal(a, r)


def _without_kernels(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(scheme, "KERNEL_MIN_CELLS", 10**9)


@pytest.mark.parametrize("layers", [2, 3])
def test_whole_runs_are_the_numpy_runs_bit_for_bit(
    layers: int, monkeypatch: pytest.MonkeyPatch
) -> None:
    rh = illustrative_rheology(0.0, 0.0)
    alpha = math.degrees(math.atan(0.5 * (rh.law.mu_min + min(rh.mu_inf, rh.mu_s))))
    extra = {}
    if layers == 3:
        extra = {"ejection": gas_closures(0.0, 0.0, alpha), "interface": GrainExchange()}

    def run():
        return erodible_front(rh, alpha_deg=alpha, cells=200, length=200.0, t_end=40.0, **extra)

    assert scheme.KERNEL_MIN_CELLS <= 200  # the first run is compiled
    fast = run()
    _without_kernels(monkeypatch)
    slow = run()
    assert fast.run.steps == slow.run.steps > 100
    for name in ("h", "u", "b"):
        assert np.array_equal(getattr(fast.run, name), getattr(slow.run, name))
    for name, value in slow.run.diagnostics.items():
        assert np.array_equal(fast.run.diagnostics[name], value)
    assert fast.summary() == slow.summary() or _same_with_nan(fast.summary(), slow.summary())
    if layers == 3:
        assert slow.run.diagnostics["ejected"][-1] > 0.0  # the gas layer was exercised


def _same_with_nan(a: dict, b: dict) -> bool:
    def norm(v):
        return "nan" if isinstance(v, float) and math.isnan(v) else v

    return {k: norm(v) for k, v in a.items()} == {k: norm(v) for k, v in b.items()}


def test_another_law_takes_the_numpy_path() -> None:
    class OtherLaw(JopLaw):
        """Jop's law under another type: not compiled."""

    rh = FrontRheology(law=OtherLaw(0.2, 0.55, 0.3), mu_inf=0.5, mu_s=0.45)
    solver = Solver(FrontModel(rh, ALPHA), Grid(10.0, 400))
    assert solver._sources_kernel is not None
    assert solver.law_code is None
    s = _state(np.random.default_rng(6), 400)
    assert solver._friction_arrest(s, 0.1) is None


def test_deposition_from_the_trapping_table_takes_the_numpy_exchange(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """deposition="grain" (a TrapTime table) is not compiled: the solver takes the numpy
    rates, and the run equals the all-numpy run bit for bit."""
    from continuum.fronts.trapping import load_trap_time

    law = RH.law
    trap = load_trap_time(0.0, 0.0, law.mu_d, law.dmu, law.i_d)
    itf = GrainExchange(trap_time=trap)
    calls = []
    numpy_exchange = ThreeLayerSolver._grain_exchange

    def counted(self, s, dt):
        calls.append(dt)
        numpy_exchange(self, s, dt)

    monkeypatch.setattr(ThreeLayerSolver, "_grain_exchange", counted)
    alpha = math.degrees(math.atan(0.5 * (law.mu_min + min(RH.mu_inf, RH.mu_s))))
    extra = {"ejection": gas_closures(0.0, 0.0, alpha), "interface": itf}

    def run():
        return erodible_front(RH, alpha_deg=alpha, cells=200, length=200.0, t_end=20.0, **extra)

    fast = run()
    assert len(calls) == fast.run.steps
    _without_kernels(monkeypatch)
    slow = run()
    for name in ("h", "u", "b"):
        assert np.array_equal(getattr(fast.run, name), getattr(slow.run, name))
