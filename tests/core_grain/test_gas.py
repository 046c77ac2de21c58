"""Gaseous regime: ensemble-averaged acceleration, its error bar and mu_g (seed fig. 4b)."""

import math

import numpy as np
import pytest

from core_grain.gas import fit_mu_g, gas_point, gas_run, gas_starts, gas_sweep
from core_grain.params import GrainParams

P06 = GrainParams(mu=0.6)


@pytest.fixture(scope="module")
def small():
    return gas_point(P06, ensemble=16, seed=11)


@pytest.fixture(scope="module")
def large():
    return gas_point(P06, ensemble=64, seed=12)


def test_same_seed_same_ensemble(small):
    again = gas_point(P06, ensemble=16, seed=11)
    np.testing.assert_array_equal(again.accels, small.accels)
    other = gas_point(P06, ensemble=16, seed=13)
    assert not np.array_equal(other.accels, small.accels)


def test_standard_error_shrinks_as_one_over_sqrt_m(small, large):
    assert small.n == 16
    assert large.n == 64
    assert small.sem == pytest.approx(small.std / 4.0)
    assert large.sem == pytest.approx(large.std / 8.0)
    # the scatter between runs is a property of the dynamics, not of M: with 4x the
    # runs the error bar halves (ratio 2, within the sampling error of two std estimates)
    assert 1.3 < small.sem / large.sem < 3.0


def test_two_seeds_agree_within_three_standard_errors(small, large):
    assert abs(small.mean - large.mean) < 3.0 * math.hypot(small.sem, large.sem)


def test_collisions_only_remove_momentum(large):
    # free flight accelerates at exactly mu; impacts can only slow the grain down
    assert np.all(large.accels < P06.mu)
    # and in the gas above mu_g it still accelerates on average
    assert large.mean > 0.0
    assert large.gas_fraction == 1.0


def test_a_free_flight_accelerates_at_mu():
    # launched well above the line, one parabola before the first impact: v' = mu exactly
    r = gas_run(GrainParams(mu=0.5), (0.3, 40.0, 3.0, 0.0, 0.0), n_collisions=1, v_max=1e3)
    assert r.status == "ok"
    assert r.t_b - r.t_a > 5.0
    assert r.accel == pytest.approx(0.5, rel=1e-6)


def test_mu_g_fit_recovers_a_known_constant():
    rng = np.random.default_rng(5)
    mu = np.linspace(0.4, 1.0, 7)
    sem = np.full(mu.size, 0.01)
    mean = mu - 0.3 + rng.normal(0.0, 0.01, mu.size)
    mu_g, err, red, slope, err_s, mu_g2, err2 = fit_mu_g(mu, mean, sem)
    assert abs(mu_g - 0.3) < 3 * err
    assert err == pytest.approx(0.01 / math.sqrt(7))
    assert abs(slope - 1.0) < 3 * err_s
    assert abs(mu_g2 - 0.3) < 3 * err2
    assert 0.1 < red < 3.0


def test_sweep_gives_mu_g_near_the_seed():
    sw = gas_sweep(0.0, 0.0, [0.5, 0.7, 0.9], ensemble=12, seed=3)
    assert sw.status == "converged", sw.message
    assert sw.n_fit == 3
    # measured (e = 0, f = 0, M = 200): mu_g = 0.26; the seed reads about 0.32 off fig. 4b
    assert 0.2 < sw.mu_g < 0.32
    assert abs(sw.slope - 1.0) < 0.25
    d = sw.as_dict()
    assert d["points"][0]["mu"] == 0.5


def test_starts_are_above_the_line_and_gaseous():
    s = gas_starts(np.random.default_rng(0), 1000, lam=1.0, v0=(3.0, 6.0))
    assert np.all(s[:, 1] >= 1.2)
    speed = np.hypot(s[:, 2], s[:, 3])
    assert speed.min() >= 3.0
    assert speed.max() <= 6.0


def test_bad_input_is_named():
    with pytest.raises(ValueError, match="ensemble"):
        gas_point(P06, ensemble=1)
    with pytest.raises(ValueError, match="v0"):
        gas_point(P06, ensemble=4, v0=(5.0, 3.0))
    with pytest.raises(ValueError, match="v_max"):
        gas_point(P06, ensemble=4, v_max=2.0)
    with pytest.raises(ValueError, match="mus"):
        gas_sweep(0.0, 0.0, [], ensemble=4)


@pytest.mark.slow
def test_mu_g_at_full_ensemble():
    # the case friction_fig4 at full resolution (e = f = 0, M = 200, seed 1): mu_g = 0.2598
    sw = gas_sweep(0.0, 0.0, np.linspace(0.4, 1.0, 7), ensemble=200, seed=1)
    assert sw.n_fit == 7
    assert 0.25 < sw.mu_g < 0.265
    assert sw.mu_g_err < 0.002
    # mu_I drifts down with mu beyond the error bars: the free slope exceeds 1
    assert sw.slope - 1.0 > 5 * sw.slope_err
