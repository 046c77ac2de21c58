"""The single grain's trapping time and the deposition closure built on it.

core_grain.trapping.trap_time against the integrator; the stored tables of
continuum.fronts.trapping re-measured entry by entry; the interpolation and its
extrapolation; GrainExchange's deposition rate with the table (docs/fronts_three_layer.md,
section 3.4)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from continuum.fronts.interface import GrainExchange
from continuum.fronts.model import ILLUSTRATIVE
from continuum.fronts.trapping import MU_FRACTIONS, PUSHES, load_trap_time, table_path
from core_grain.params import GrainParams
from core_grain.trapping import trap_table, trap_time

P00 = ILLUSTRATIVE[(0.0, 0.0)]


def _table(e: float, f: float):
    p = ILLUSTRATIVE[(e, f)]
    return load_trap_time(e, f, p["mu_d"], p["dmu"], p["i_d"])


def _raw(e: float, f: float) -> np.ndarray:
    rows = [r for r in table_path(e, f).read_text().splitlines() if not r.startswith("#")]
    return np.array([[float(x) for x in r.split(",")[1:]] for r in rows[1:]])


def test_trap_time_is_the_start_of_rest_and_inf_for_a_liquid_grain():
    p = GrainParams(mu=0.1, e=0.0, f=0.0)
    t = trap_time(p, 0.6)
    assert 0.0 < t < 100.0
    # a shorter run that ends before the rest is not trapped: the grain is still moving
    assert trap_time(p, 0.6, t_max=0.5 * t) == math.inf
    # above mu_d (and below mu_inf) a grain pushed into the liquid stays liquid
    assert trap_time(GrainParams(mu=0.3, e=0.0, f=0.0), 1.0, t_max=200.0) == math.inf
    with pytest.raises(ValueError, match="push"):
        trap_time(p, 0.0)
    with pytest.raises(ValueError, match="mu must lie"):
        trap_table(0.0, 0.0, P00["mu_d"], [0.1, 0.2], [0.5, 1.0])


@pytest.mark.parametrize(("e", "f"), [(0.0, 0.0), (0.5, 0.25)])
def test_stored_table_is_the_grain_measured_again(e, f):
    """Three entries of the stored table re-measured: identical to the last bit."""
    raw = _raw(e, f)
    mu_d = ILLUSTRATIVE[(e, f)]["mu_d"]
    assert raw.shape == (MU_FRACTIONS.size, PUSHES.size)
    for a, b in ((0, 3), (7, 9), (13, 13)):
        p = GrainParams(mu=float(mu_d * MU_FRACTIONS[a]), e=e, f=f)
        assert trap_time(p, float(PUSHES[b])) == raw[a, b]


def test_envelope_is_monotone_and_bounds_the_measured_times():
    tt = _table(0.0, 0.0)
    raw = _raw(0.0, 0.0)
    assert np.all(tt.time >= raw)
    assert np.all(np.diff(tt.time, axis=0) >= 0.0)
    assert np.all(np.diff(tt.time, axis=1) >= 0.0)
    # at the nodes the interpolation is the envelope
    mu, k = np.meshgrid(tt.mu, tt.push, indexing="ij")
    np.testing.assert_allclose(tt(mu, k), tt.time, rtol=1e-12)
    # between them it stays monotone in both
    fine_mu = np.linspace(-0.05, P00["mu_d"], 57)
    fine_k = np.geomspace(1e-3, 3.0, 61)
    grid = tt(fine_mu[:, None], fine_k[None, :])
    assert np.all(np.diff(grid, axis=0) >= -1e-12)
    assert np.all(np.diff(grid, axis=1) >= -1e-12)


def test_extrapolation_above_the_largest_push():
    """Above k_max the grain decelerates at the law's mu_I(k_max) - mu from the last time."""
    tt = _table(0.0, 0.0)
    k_max = tt.push[-1]
    mu = 0.1
    decel = P00["mu_d"] + P00["dmu"] * math.exp(-P00["i_d"] / k_max) - mu
    t_max = float(tt(mu, k_max))
    assert float(tt(mu, k_max + 2.0)) == pytest.approx(t_max + 2.0 / decel, rel=1e-12)


def test_grain_deposition_rate():
    """D = k_x U_b / t_trap(mu_i, I) where mu_i < mu_d, 0 elsewhere; E unchanged."""
    tt = _table(0.0, 0.0)
    md = P00["mu_d"]
    h = np.array([0.0, 2.0, 2.0, 2.0, 2.0])
    inertial = np.array([0.5, 0.5, 0.05, 0.8, 0.8])
    mu_i = np.array([0.1, 0.1, 0.17, md + 0.05, md])
    mu_s, ub = math.tan(math.pi / 6), np.full(5, 1.7)
    grain = GrainExchange(factor=2.0, trap_time=tt)
    bound = GrainExchange(factor=2.0)
    assert (grain.deposition, bound.deposition) == ("grain", "bound")
    ero_g, dep_g = grain.rates(h, inertial, mu_i, md, mu_s, ub)
    ero_b, dep_b = bound.rates(h, inertial, mu_i, md, mu_s, ub)
    np.testing.assert_array_equal(ero_g, ero_b)
    assert dep_g[0] == 0.0  # dry
    np.testing.assert_allclose(dep_g[1:3], 2.0 * 1.7 / tt(mu_i[1:3], inertial[1:3]), rtol=1e-14)
    assert np.all(dep_g[3:] == 0.0)  # at or above mu_d: no deposition
    # near mu_d the grain traps far sooner than the bound says (fig. 4a transients)
    assert dep_g[2] > 5.0 * dep_b[2]
