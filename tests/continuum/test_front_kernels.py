"""The compiled steps of the front solvers (numba) against their numpy references, bit for
bit: the hyperbolic operator (hyperbolic_kernel) and the gas steps 4-7 (gas_kernel), on
random states, and whole runs of both solvers with and without the kernels."""

from __future__ import annotations

import math

import numpy as np
import pytest

from continuum.fronts import scheme
from continuum.fronts.gas import gas_closures
from continuum.fronts.interface import GrainExchange
from continuum.fronts.model import FrontModel, illustrative_rheology
from continuum.fronts.scenarios import erodible_front
from continuum.fronts.scheme import Boundaries, Grid, SchemeOptions, Solver, State
from continuum.fronts.three_layer import GasState, ThreeLayerSolver

KERNELS = ("hyperbolic_kernel", "gas_kernel")
pytestmark = pytest.mark.skipif(
    any(scheme.front_kernel(k, 10**4) is None for k in KERNELS),
    reason="no compiled kernels (GRANFLOW_PURE_PYTHON=1)",
)

ALPHA = math.degrees(math.atan(0.3))
RH = illustrative_rheology(0.0, 0.0)
GAS = gas_closures(0.0, 0.0, ALPHA)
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
    small = ThreeLayerSolver(FrontModel(RH, ALPHA), Grid(10.0, n - 1), GAS)
    assert small._hyperbolic is None
    assert small._gas_kernel is None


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
