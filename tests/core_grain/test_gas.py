"""Gaseous regime: ensemble-averaged acceleration, its error bar and mu_g (seed fig. 4b)."""

import math

import numpy as np
import pytest

from core_grain.gas import (
    arrival_velocity,
    ensemble_acceleration,
    fit_mu_g,
    gas_point,
    gas_run,
    gas_starts,
    gas_sweep,
    window_acceleration,
)
from core_grain.integrator import simulate
from core_grain.params import GrainParams

P06 = GrainParams(mu=0.6)


@pytest.fixture(scope="module")
def small():
    return gas_point(P06, ensemble=16, seed=11)


@pytest.fixture(scope="module")
def large():
    return gas_point(P06, ensemble=64, seed=12)


# ---------------------------------------------------------------- the estimators


def _synthetic_run(rng, accel, mu, v0, v_max, n_max=10_000):
    """Collisions at random times; each removes what keeps vx(t_k+) = v0 + accel t_k.

    In flight vx grows at mu; the run stops at the first collision the grain arrives at
    faster than v_max, that collision included. Returns (times, vx_post, vx_pre).
    """
    t, vx = [0.0], [v0]
    pre = [math.nan]
    for _ in range(n_max):
        dt = rng.exponential(vx[-1] / 3.0) + 1e-3  # long flights at high speed, as in the gas
        t.append(t[-1] + dt)
        pre.append(vx[-1] + mu * dt)
        vx.append(v0 + accel * t[-1])
        if pre[-1] > v_max:
            break
    return np.array(t), np.array(vx), np.array(pre)


@pytest.mark.parametrize("v_max", [8.0, 30.0, 100.0, 300.0])
@pytest.mark.parametrize("n_skip", [0, 1, 5])
def test_window_recovers_a_constant_acceleration_wherever_the_run_stops(v_max, n_skip):
    rng = np.random.default_rng(int(v_max) + n_skip)
    t, vx, pre = _synthetic_run(rng, accel=0.3, mu=0.7, v0=4.0, v_max=v_max)
    assert t.size > n_skip + 2
    assert window_acceleration(t, vx, n_skip) == pytest.approx(0.3, rel=1e-12)
    # the old way, ending with the velocity before the last collision, is biased high by
    # that collision's loss (mu - accel) dt_last / duration
    before = (pre[-1] - vx[n_skip]) / (t[-1] - t[n_skip])
    assert before > 0.3 + 1e-6


def test_window_acceleration_names_bad_input():
    t, vx = [0.0, 1.0, 2.0], [1.0, 1.5, 2.0]
    with pytest.raises(ValueError, match="n_skip"):
        window_acceleration(t, vx, 2)  # the window would hold no collision
    with pytest.raises(ValueError, match="n_skip"):
        window_acceleration(t, vx, -1)
    with pytest.raises(ValueError, match="one length"):
        window_acceleration(t, vx[:2], 0)
    with pytest.raises(ValueError, match="decrease"):
        window_acceleration([0.0, 2.0, 1.0], vx, 0)
    assert math.isnan(window_acceleration([0.0, 1.0, 1.0], vx, 1))  # zero duration


def _multiplicative_runs(rng, m, mu, v_max, n_coll):
    """Synthetic gas: flight time v tau, loss lam v_in (tau, lam i.i.d.); per-run dv, dt.

    Its long-time acceleration is mu - E[lam] (1 + mu E[tau]) / E[tau] exactly, whatever
    the speed (the increments scale with v and are independent of the past).
    """
    dv, dt, ratio = np.empty(m), np.empty(m), np.empty(m)
    for i in range(m):
        v = v_a = rng.uniform(3.0, 6.0)
        t = 0.0
        for _ in range(n_coll):
            d = v * rng.uniform(0.2, 0.7)
            v_in = v + mu * d
            v, t = v_in * (1.0 - rng.uniform(0.0, 0.2)), t + d
            if v_in > v_max:
                break
        dv[i], dt[i], ratio[i] = v - v_a, t, (v - v_a) / t
    return dv, dt, ratio


@pytest.mark.parametrize(("v_max", "n_coll"), [(30.0, 10**6), (300.0, 10**6), (math.inf, 5)])
def test_pooled_mean_does_not_depend_on_where_the_runs_stop(v_max, n_coll):
    mu, truth = 0.6, 0.6 - 0.1 * (1.0 + 0.6 * 0.45) / 0.45
    dv, dt, ratio = _multiplicative_runs(np.random.default_rng(3), 1500, mu, v_max, n_coll)
    mean, std, sem = ensemble_acceleration(dv, dt)
    assert sem == pytest.approx(std / math.sqrt(1500))
    assert abs(mean - truth) < 3.0 * sem
    # the mean of the per-run ratios is not: high when a run stops at a fixed gain in v
    # (v_max), low when it stops at a fixed count (measured: +4.4 to +4.6 and -5 to -8
    # standard errors at M = 2000)
    r_sem = np.std(ratio, ddof=1) / math.sqrt(ratio.size)
    assert abs(np.mean(ratio) - truth) > 3.0 * r_sem


def test_ensemble_acceleration_names_bad_input():
    with pytest.raises(ValueError, match="dv and dt"):
        ensemble_acceleration([1.0], [1.0])
    with pytest.raises(ValueError, match="dt"):
        ensemble_acceleration([1.0, 1.0], [1.0, 0.0])


# ---------------------------------------------------------------- one run


def _events_and_segments(p, start, n_coll):
    count = {"n": 0}

    def stop(ev):
        count["n"] += ev.kind == "collision"
        return count["n"] >= n_coll

    traj = simulate(p, *map(float, start), t_end=1e4, stop=stop)
    return traj


def test_arrival_velocity_is_the_parabola_since_the_previous_event():
    # below mu_g the grains fall back into the liquid and roll and slide on the line (with
    # these starts about 700 rolling and 700 sliding phases); the stop rule needs the
    # arrival speed there too. The piece before each collision must be a flight from the
    # previous event, whatever that event (take-off, hollow, slip, stick, collision).
    p = GrainParams(mu=0.2, e=0.0, f=0.25)
    starts = gas_starts(np.random.default_rng(2), 6, p.lam)
    phases, checked = set(), 0
    for s in starts:
        traj = _events_and_segments(p, s, 150)
        phases |= {g.kind for g in traj.segments}
        prev = (0.0, float(s[2]), float(s[3]))
        flights = {(g.t0, g.t1): g for g in traj.segments if g.kind == "flight"}
        for ev in traj.events:
            if ev.kind == "collision" and ev.t > prev[0]:
                g = flights[(prev[0], ev.t)]  # KeyError: the piece was not a flight from prev
                assert g.v0 == pytest.approx(prev[1:], abs=1e-12)
                want = (g.v0[0] + p.mu * (g.t1 - g.t0), g.v0[1] - (g.t1 - g.t0))
                assert arrival_velocity(prev, ev.t, p.mu) == pytest.approx(want, abs=1e-12)
                checked += 1
            prev = (ev.t, ev.vx, ev.vy)
    assert {"roll", "slide"} <= phases, "no contact phase: the test does not cover them"
    assert checked > 100


def test_a_run_counts_every_collision_of_its_window():
    # along-slope momentum balance from the events: mu T plus the jumps of every
    # collision of the window, the last one included (no contact phase at mu = 0.6)
    p = P06
    start = gas_starts(np.random.default_rng(4), 1, p.lam)[0]
    r = gas_run(p, start, v_max=50.0, n_skip=2)
    assert r.status == "ok"
    assert r.end == "v_max"
    assert r.contact_phases == 0
    traj = _events_and_segments(p, start, r.collisions)
    coll = [ev for ev in traj.events if ev.kind == "collision"]
    assert len(coll) == r.collisions
    assert (coll[1].t, coll[-1].t) == (r.t_a, r.t_b)
    jumps, prev = 0.0, (coll[1].t, coll[1].vx, coll[1].vy)
    for ev in coll[2:]:
        jumps += ev.vx - arrival_velocity(prev, ev.t, p.mu)[0]
        prev = (ev.t, ev.vx, ev.vy)
    assert r.accel == pytest.approx(p.mu + jumps / (r.t_b - r.t_a), rel=1e-10)
    # the stop looks at the arrival only: the last collision arrived above v_max, and
    # the run with that many collisions and no v_max is the same run
    same = gas_run(p, start, n_collisions=r.collisions, v_max=1e6, n_skip=2)
    assert same.end == "n_collisions"
    assert (same.accel, same.t_b, same.v_b) == (r.accel, r.t_b, r.v_b)


def test_stop_does_not_select_on_the_outcome():
    # a rule on the speed just after the collision would end every run above v_max; on
    # the arrival speed, the last collision may bring the grain back below it
    p = GrainParams(mu=0.8)
    after = []
    for s in gas_starts(np.random.default_rng(5), 12, p.lam):
        r = gas_run(p, s, v_max=20.0)
        assert r.end == "v_max"
        last = [ev for ev in _events_and_segments(p, s, r.collisions).events][-1]
        assert (last.kind, last.t, last.vx) == ("collision", r.t_b, r.v_b)
        after.append(math.hypot(last.vx, last.vy))
    assert min(after) < 20.0 < max(after)


def test_too_short_a_run_has_no_window():
    r = gas_run(P06, (0.3, 1.5, 4.0, 0.0, 0.0), n_collisions=3, n_skip=3, v_max=1e6)
    assert r.status == "no-window"
    assert math.isnan(r.accel)
    assert r.collisions == 3


# ---------------------------------------------------------------- ensembles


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


def test_the_point_is_the_pooled_window(large):
    dv = large.accels * large.durations
    assert large.mean == pytest.approx(np.sum(dv) / np.sum(large.durations), rel=1e-12)


def test_collisions_remove_momentum_over_every_run(large):
    # free flight accelerates at exactly mu; over a run the collisions take more
    # along-slope momentum than they give
    assert np.all(large.accels < P06.mu)
    # and in the gas above mu_g it still accelerates on average
    assert large.mean > 0.0
    assert large.gas_fraction == 1.0


def _paired(a, b):
    """Difference of two pooled means over the same starts, and its standard error."""
    assert a.n == b.n  # every run has a window in both: the runs pair one to one
    res = []
    for q in (a, b):
        dv = q.accels * q.durations
        res.append((dv - q.mean * q.durations) / np.mean(q.durations))
    return b.mean - a.mean, float(np.std(res[1] - res[0], ddof=1) / math.sqrt(a.n))


@pytest.mark.parametrize(
    "change", [dict(v_max=30.0), dict(v_max=300.0), dict(n_skip=5), dict(n_collisions=10)]
)
def test_mean_does_not_depend_on_the_stop_or_the_window(change):
    # same starts (seed 21), mu = 0.5: 45 collisions to v_max = 100, so n_skip = 5 and a
    # cap of 10 collisions change the window of every run; v_max changes where it ends
    p = GrainParams(mu=0.5)
    ref = gas_point(p, ensemble=40, seed=21)
    other = gas_point(p, ensemble=40, seed=21, **change)
    d, err = _paired(ref, other)
    assert err > 0.0
    assert abs(d) < 3.0 * err, (change, d, err)


def test_the_first_flight_from_a_drawn_start_is_a_transient():
    # why n_skip = 1: the interval from the drawn start to the first collision is not one
    # of the gas (measured: mu_I higher by 0.0008 +- 0.0002 here, 0.0004 to 0.0025 at
    # mu = 0.4-1.0 with M = 200), while skipping more changes nothing (previous test)
    p = GrainParams(mu=0.5)
    d, err = _paired(gas_point(p, ensemble=40, seed=21), gas_point(p, 40, 21, n_skip=0))
    assert d < -3.0 * err


# ---------------------------------------------------------------- fits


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
    assert sw.n_skip == 1
    # measured (case friction_fig4, e = f = 0, M = 200): mu_g = 0.2946 +- 0.0012; the seed
    # reads 0.32 and the old estimator, which left out each run's last collision, 0.260
    assert 0.27 < sw.mu_g < 0.33
    assert abs(sw.slope - 1.0) < 0.25
    d = sw.as_dict()
    assert d["points"][0]["mu"] == 0.5
    assert d["n_skip"] == 1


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
    with pytest.raises(ValueError, match="n_skip"):
        gas_point(P06, ensemble=4, n_collisions=10, n_skip=10)
    with pytest.raises(ValueError, match="n_skip"):
        gas_sweep(0.0, 0.0, [0.6], ensemble=4, n_skip=-1)
    with pytest.raises(ValueError, match="mus"):
        gas_sweep(0.0, 0.0, [], ensemble=4)


@pytest.mark.slow
def test_mu_g_at_full_ensemble():
    # the case friction_fig4 at full resolution (e = f = 0, M = 200, seed 1): measured
    # mu_g = 0.2946 +- 0.0012, reduced chi2 7.8, free slope 0.958 +- 0.006
    sw = gas_sweep(0.0, 0.0, np.linspace(0.2, 1.0, 9), ensemble=200, seed=1)
    assert sw.n_fit == 7
    assert sw.mu_g == pytest.approx(0.2946, abs=2e-4)
    assert sw.mu_g_err < 0.002
    # mu_I = mu - <v'> rises with mu (0.289 at mu = 0.4 to 0.31 at 0.9-1.0): each impact
    # takes a fraction of the arrival velocity, which holds what the flight gained at mu
    assert 1.0 - sw.slope > 5 * sw.slope_err
    assert sw.reduced_chi2 > 3.0
