"""Transient inclined plane and plane shear (continuum.flows.transient, FiPy).

Checks against the closed-form steady profile (continuum.flows.incline), the steady
plane-shear solver (continuum.flows.shear), the momentum balance, the start/stop
thresholds mu_s(h), mu_d(h) and their hysteresis, and convergence under refinement.
"""

from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest

from continuum.flows.incline import incline_closed_form, solve_incline
from continuum.flows.shear import solve_shear
from continuum.flows.transient import (
    SlopeRamp,
    TransientOptions,
    solve_incline_transient,
    solve_shear_transient,
)
from continuum.laws.thickness import ForterrePouliquen
from continuum.material import EXPONENTIAL_ILLUSTRATIVE, JOP_GLASS_BEADS, Material

M = Material()  # 0.5 mm glass beads
H = 20 * M.d
EXP = EXPONENTIAL_ILLUSTRATIVE  # mu_d = 0.38, dmu = 0.26, I_d = 0.3
JOP = JOP_GLASS_BEADS
# thresholds at h = 10 d: mu_d(h) = 0.4385 (23.68 deg), mu_s(h) = 0.5159 (27.29 deg)
THICK = ForterrePouliquen(20.0, 32.0, 4 * M.d, curve="stop", kappa=0.85)
H_THICK = 10 * M.d


def _l2_rel(u: np.ndarray, ref: np.ndarray) -> float:
    return float(np.sqrt(np.sum((u - ref) ** 2) / np.sum(ref**2)))


def _closed(result, law, alpha_deg, h, pressure="modified", n_eff=1.0):
    i_flow = float(law.inverse(math.tan(math.radians(alpha_deg))))
    return incline_closed_form(result.z, alpha_deg, h, i_flow, M, n_eff=n_eff, pressure=pressure).u


# ----------------------------------------------------------------------------- steady limit


@pytest.mark.parametrize("pressure", ["modified", "hydrostatic"])
def test_startup_reaches_closed_form_profile(pressure):
    r = solve_incline_transient(M, EXP, alpha_deg=25.0, h=H, n_cells=50, pressure=pressure)
    assert r.status == "steady", r.message
    assert r.converged
    assert r.states[0] == "static"
    assert r.states[-1] == "flowing"
    assert [e.kind for e in r.events] == ["start"]
    ref = _closed(r, EXP, 25.0, H, pressure)
    assert _l2_rel(r.u_final, ref) < 1.5e-4  # discretisation error, O(dz^2)
    # the steady solver of continuum.flows.incline agrees on the same points
    steady = solve_incline(25.0, H, EXP, M, pressure=pressure, z=r.z)
    assert _l2_rel(r.u_final, steady.u) < 1.5e-4
    assert r.residual_history[-1] <= r.options.steady_rtol
    assert np.all(np.isfinite(r.u))


# The 50-cell start-up (EXP, 25 deg, modified pressure) of the previous implementation
# (Newton with chord steps, FiPy assembling every iteration, revision fc2492c): the surface
# velocity, the mean velocity (m/s) and the L2 error against the closed form.
PREVIOUS_50 = {
    "u_top": 0.8891339468849465,
    "u_mean": 0.5230437596495879,
    "l2": 6.464511553837459e-05,
}


def test_startup_equals_previous_implementation():
    """Both end on the same discrete steady state, to the steady tolerance: the final
    profiles agree to ~1e-9 relative (steady_rtol 1e-9), the L2 error to 1e-6 relative."""
    r = solve_incline_transient(M, EXP, alpha_deg=25.0, h=H, n_cells=50)
    assert r.status == "steady", r.message
    assert float(r.u_final[-1]) == pytest.approx(PREVIOUS_50["u_top"], rel=1e-8)
    assert float(np.mean(r.u_final)) == pytest.approx(PREVIOUS_50["u_mean"], rel=1e-8)
    assert _l2_rel(r.u_final, _closed(r, EXP, 25.0, H)) == pytest.approx(
        PREVIOUS_50["l2"], rel=1e-6
    )
    assert np.max(r.history.momentum_imbalance) < 1e-10 * np.max(r.history.driving)


def test_startup_newton_iterations_per_step_are_few():
    """Exact Newton on the start-up: a few iterations a step, fewer than the chord Newton
    (907 over 80 steps at 200 cells). The worst steps are those where the sheared layer
    grows into the creeping plug; once the whole layer flows Newton converges
    quadratically (at most 4 iterations) and one linear solve is one iteration."""
    r = solve_incline_transient(M, EXP, alpha_deg=25.0, h=H, n_cells=50)
    nit = r.history.newton_iterations
    assert r.n_fipy_solves == r.n_newton == int(np.sum(nit))
    assert np.median(nit) <= 6
    assert np.max(nit) <= 16
    assert np.all(nit[-20:] <= 4)


def test_convergence_order_fast():
    """L2 error against the closed form at 25, 50, 100 cells: second order."""
    cells = np.array([25, 50, 100])
    errs = []
    for n in cells:
        r = solve_incline_transient(M, JOP, alpha_deg=24.0, h=H, n_cells=int(n))
        assert r.status == "steady", r.message
        errs.append(_l2_rel(r.u_final, _closed(r, JOP, 24.0, H)))
    order = np.polyfit(np.log(H / cells), np.log(errs), 1)[0]
    assert 1.9 < order < 2.1, (errs, order)


@pytest.mark.slow
def test_convergence_table_50_to_400():
    """The table of docs/transient.md: 50, 100, 200, 400 cells, seed's law."""
    cells = np.array([50, 100, 200, 400])
    errs = []
    for n in cells:
        r = solve_incline_transient(M, EXP, alpha_deg=25.0, h=H, n_cells=int(n))
        assert r.status == "steady", r.message
        errs.append(_l2_rel(r.u_final, _closed(r, EXP, 25.0, H)))
    order = np.polyfit(np.log(H / cells), np.log(errs), 1)[0]
    assert 1.95 < order < 2.05, (errs, order)
    assert errs[-1] < 2e-6


def test_n_eff_scales_velocity():
    """u is proportional to 1/sqrt(N) at fixed I (closed form); the solver follows."""
    r1 = solve_incline_transient(M, JOP, alpha_deg=24.0, h=H, n_cells=16)
    r4 = solve_incline_transient(M, JOP, alpha_deg=24.0, h=H, n_cells=16, n_eff=4.0)
    assert r4.status == "steady"
    np.testing.assert_allclose(r4.u_final, 0.5 * r1.u_final, rtol=1e-7)
    assert _l2_rel(r4.u_final, _closed(r4, JOP, 24.0, H, n_eff=4.0)) < 1e-3


def test_regularisation_leaves_steady_flow_unchanged():
    r6 = solve_incline_transient(M, JOP, alpha_deg=24.0, h=H, n_cells=16)
    r4 = solve_incline_transient(
        M, JOP, alpha_deg=24.0, h=H, n_cells=16, options=TransientOptions(i_reg=1e-4)
    )
    # relative stress error i_reg^2 / (2 I^2) with I ~ 0.1: 5e-7 at i_reg = 1e-4
    np.testing.assert_allclose(r4.u_final, r6.u_final, rtol=1e-4)
    assert not np.allclose(r4.u_final, r6.u_final, rtol=1e-12, atol=0.0)


# ----------------------------------------------------------------------------- momentum


@pytest.mark.parametrize("pressure", ["modified", "hydrostatic"])
def test_momentum_balance(pressure):
    """d/dt int rho u dz = rho g h sin(alpha) + tau(h) - tau_b, at every step and overall."""
    r = solve_incline_transient(M, JOP, alpha_deg=24.0, h=H, n_cells=40, pressure=pressure)
    hist = r.history
    a = math.radians(24.0)
    weight = M.rho * M.g * H * math.sin(a)
    top = M.rho * M.g * M.d * math.sin(a) if pressure == "modified" else 0.0
    np.testing.assert_allclose(hist.driving, weight + top, rtol=1e-14)
    assert np.max(hist.momentum_imbalance) < 1e-8 * weight
    # integrated form: the momentum at the end is the time integral of the net force
    dz = H / 40
    momentum_end = M.rho * float(np.sum(r.u_final)) * dz
    impulse = float(np.sum((hist.driving - hist.basal_stress) * hist.dt))
    assert momentum_end == pytest.approx(impulse, rel=1e-8)
    # steady state: the base carries the weight and the surface traction
    assert hist.basal_stress[-1] == pytest.approx(weight + top, rel=1e-8)
    # a real transient: the net force exceeds the Coulomb excess over the law's threshold
    # (the smallest friction a flowing base can exert) at first, and vanishes at the end
    excess = M.rho * M.g * (H + M.d) * (math.sin(a) - JOP.mu_s * math.cos(a))
    assert np.max(hist.momentum_rate) > excess
    assert abs(hist.momentum_rate[-1]) < 1e-6 * weight


def test_arrest_below_mu_d_and_stopping_time():
    """A flow put on a slope below mu_d decelerates and stops, within Coulomb bounds."""
    z = (np.arange(30) + 0.5) * H / 30
    u_start = solve_incline(25.0, H, EXP, M, z=z).u
    alpha = 18.0
    r = solve_incline_transient(M, EXP, alpha_deg=alpha, h=H, n_cells=30, u_initial=u_start)
    assert r.status == "arrested", r.message
    assert r.converged
    assert r.states[0] == "flowing"
    assert r.states[-1] == "static"
    assert np.all(r.u_final == 0.0)
    (event,) = r.events
    assert event.kind == "arrest"
    # net deceleration of the mean velocity lies between the Coulomb values with mu_d
    # (I -> 0 at the base) and mu_max: g (1 + d/h)(mu cos(alpha) - sin(alpha))
    a = math.radians(alpha)
    u0 = float(np.mean(u_start))
    decel = [
        M.g * (1 + M.d / H) * (mu * math.cos(a) - math.sin(a)) for mu in (EXP.mu_d, EXP.mu_max)
    ]
    assert u0 / decel[1] < event.t < u0 / decel[0]
    hist = r.history
    assert np.max(hist.momentum_imbalance) < 1e-8 * np.max(hist.driving)


# ----------------------------------------------------------------------------- thresholds


@pytest.mark.parametrize("model", ["arrest", "threshold"])
def test_layer_at_rest_starts_only_above_mu_s(model):
    # 25 deg: mu_d(h) < tan < mu_s(h): bistable; 28 deg: above mu_s(h)
    kw = {"thickness": THICK, "thickness_model": model}
    rest = solve_incline_transient(M, EXP, alpha_deg=25.0, h=H_THICK, n_cells=20, **kw)
    assert rest.status == "static"
    assert rest.converged
    assert rest.events == ()
    assert np.all(rest.u == 0.0)
    assert rest.thresholds["mu_d_h"] < math.tan(math.radians(25.0)) < rest.thresholds["mu_s_h"]
    moving = solve_incline_transient(M, EXP, alpha_deg=28.0, h=H_THICK, n_cells=12, **kw)
    assert moving.status == "steady", moving.message
    # a layer already flowing at 25 deg keeps flowing (the other branch of the loop)
    z = (np.arange(20) + 0.5) * H_THICK / 20
    u_28 = solve_incline(28.0, H_THICK, EXP, M, z=z, **kw).u
    kept = solve_incline_transient(
        M, EXP, alpha_deg=25.0, h=H_THICK, n_cells=20, u_initial=u_28, **kw
    )
    assert kept.status == "steady", kept.message
    # the flowing law: the threshold mu_d(h) ("threshold") or the thick-layer mu_d ("arrest")
    mu_flow = float(THICK.mu_d(H_THICK)) if model == "threshold" else THICK.mu_d_thick
    i_flow = float(EXP.with_threshold(mu_flow).inverse(math.tan(math.radians(25.0))))
    ref = incline_closed_form(kept.z, 25.0, H_THICK, i_flow, M).u
    assert _l2_rel(kept.u_final, ref) < 2e-3


def test_arrest_model_stops_a_fast_layer_below_h_stop():
    """'arrest': a layer flowing at the bulk law's speed, thinner than h_stop(alpha),
    decelerates on the law with threshold mu_d(h) and stops; the same layer just
    thicker than h_stop keeps the bulk law's profile."""
    alpha = 24.0
    h_stop = float(THICK.h_stop(alpha))
    z = np.arange(20) + 0.5
    for factor, status in ((0.9, "arrested"), (1.1, "steady")):
        h = factor * h_stop
        u0 = solve_incline(26.0, h, EXP, M, thickness=THICK, z=z * h / 20).u
        r = solve_incline_transient(
            M, EXP, alpha_deg=alpha, h=h, n_cells=20, thickness=THICK, u_initial=u0
        )
        assert r.status == status, r.message
        if status == "steady":
            i_flow = float(
                EXP.with_threshold(THICK.mu_d_thick).inverse(math.tan(math.radians(alpha)))
            )
            ref = incline_closed_form(r.z, alpha, h, i_flow, M).u
            assert _l2_rel(r.u_final, ref) < 2e-3


def test_no_thickness_law_rest_below_law_threshold():
    r = solve_incline_transient(M, EXP, alpha_deg=20.0, h=H, n_cells=20)  # tan < 0.38
    assert r.status == "static"
    assert r.thresholds["mu_s_h"] == r.thresholds["mu_d_h"] == EXP.mu_d


@pytest.mark.parametrize("model", ["arrest", "threshold"])
def test_slow_ramp_traces_hysteresis_loop(model):
    ramp = SlopeRamp(22.0, 29.0, 30.0)
    r = solve_incline_transient(
        M,
        EXP,
        alpha_deg=ramp,
        h=H_THICK,
        n_cells=10,
        thickness=THICK,
        t_end=30.0,
        options=TransientOptions(dt_max=0.15),
        thickness_model=model,
    )
    assert r.status == "completed", r.message
    kinds = [e.kind for e in r.events]
    assert kinds == ["start", "arrest"]
    start, arrest = r.events
    alpha_s = math.degrees(math.atan(r.thresholds["mu_s_h"]))
    alpha_d = math.degrees(math.atan(r.thresholds["mu_d_h"]))
    rate = 2 * (29.0 - 22.0) / 30.0  # deg/s
    # starts at the first step past alpha_start; stops after passing below alpha_stop
    assert alpha_s < start.alpha_deg <= alpha_s + rate * 0.15 + 1e-9
    assert alpha_d - 1.0 < arrest.alpha_deg <= alpha_d
    hist = r.history
    up = hist.t < ramp.duration / 2
    # the rising branch is at rest below alpha_start; the falling branch flows above alpha_stop
    assert np.all(hist.u_mean[up & (hist.alpha_deg < alpha_s)] == 0.0)
    falling = ~up & (hist.alpha_deg > alpha_d + 0.5)
    assert np.all(hist.u_mean[falling] > 0.0)
    # the falling branch is quasi-steady: close to the steady mean velocity at 26 deg
    k = int(np.argmin(np.abs(np.where(~up, hist.alpha_deg, np.inf) - 26.0)))
    steady = solve_incline(
        hist.alpha_deg[k], H_THICK, EXP, M, thickness=THICK, thickness_model=model
    )
    # "arrest" flows faster, on the bulk law, and lags the ramp more (measured 5.1 %)
    assert hist.u_mean[k] == pytest.approx(
        steady.u_mean, rel=0.05 if model == "threshold" else 0.07
    )


def test_accelerating_above_mu_max():
    r = solve_incline_transient(M, JOP, alpha_deg=40.0, h=H, n_cells=10, t_end=1.0)
    assert r.status == "accelerating"
    assert not r.converged
    hist = r.history
    late = hist.t > 0.5
    slope = np.polyfit(hist.t[late], hist.u_mean[late], 1)[0]
    a = math.radians(40.0)
    g_eff = M.g * (1 + M.d / H)
    assert g_eff * (math.sin(a) - JOP.mu_max * math.cos(a)) < slope < g_eff * math.sin(a)


# ----------------------------------------------------------------------------- plane shear


def test_shear_without_gravity_is_linear():
    gap, p_w, v = 20 * M.d, 100.0, 0.2
    r = solve_shear_transient(M, JOP, gap=gap, p_wall=p_w, v_wall=v, n_cells=10)
    assert r.status == "steady", r.message
    np.testing.assert_allclose(r.u_final, v * r.z / gap, atol=1e-8 * v)
    steady = solve_shear(JOP, M, gap=gap, p_wall=p_w, v_wall=v)
    assert r.history.basal_stress[-1] == pytest.approx(steady.tau, rel=1e-8)
    assert r.history.driving[-1] == pytest.approx(steady.tau, rel=1e-8)


def test_shear_stress_driven_uniform_rate():
    gap, p_w = 20 * M.d, 100.0
    tau = 0.45 * p_w
    r = solve_shear_transient(M, JOP, gap=gap, p_wall=p_w, tau_wall=tau, n_cells=10)
    assert r.status == "steady", r.message
    steady = solve_shear(JOP, M, gap=gap, p_wall=p_w, tau=tau, z=r.z)
    np.testing.assert_allclose(r.u_final, steady.u, rtol=1e-7)


def test_shear_with_gravity_localises_like_steady_solver():
    gap, p_w, v = 20 * M.d, 100.0, 0.05
    r = solve_shear_transient(M, EXP, gap=gap, p_wall=p_w, v_wall=v, gravity=True, n_cells=80)
    assert r.status == "steady", r.message
    steady = solve_shear(EXP, M, gap=gap, p_wall=p_w, v_wall=v, gravity=True, z=r.z)
    assert r.history.basal_stress[-1] == pytest.approx(steady.tau, rel=2e-3)
    assert np.max(np.abs(r.u_final - steady.u)) < 0.02 * v
    # shear band: the lower part of the gap is (regularised) static
    assert np.all(r.u_final[r.z < steady.z_yield - 2 * gap / 80] < 1e-4 * v)


# ----------------------------------------------------------------------------- robustness


def test_interrupt_keeps_what_was_computed():
    seen = []

    def stop_after_five(t, alpha, state, u):
        seen.append(t)
        if len(seen) == 5:
            raise KeyboardInterrupt

    r = solve_incline_transient(
        M, JOP, alpha_deg=24.0, h=H, n_cells=20, on_snapshot=stop_after_five
    )
    assert r.status == "interrupted"
    assert not r.converged
    assert r.t.size >= 5
    assert r.u.shape == (r.t.size, 20)
    np.testing.assert_array_equal(r.t[:5], seen[:5])
    assert r.n_steps >= 3


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"alpha_deg": 95.0}, "alpha_deg"),
        ({"alpha_deg": float("nan")}, "alpha_deg"),
        ({"h": 0.1 * M.d}, "h="),
        ({"n_cells": 1}, "n_cells"),
        ({"pressure": "lithostatic"}, "pressure"),
        ({"n_eff": 0.5}, "n_eff"),
        ({"t_end": -1.0}, "t_end"),
        ({"u_initial": np.zeros(3)}, "u_initial"),
    ],
)
def test_incline_bad_input_names_parameter(kwargs, name):
    args = {"alpha_deg": 24.0, "h": H, "n_cells": 10} | kwargs
    with pytest.raises(ValueError, match=name):
        solve_incline_transient(M, JOP, **args)


def test_bad_options_and_shear_input():
    with pytest.raises(ValueError, match="i_reg"):
        TransientOptions(i_reg=0.5)
    with pytest.raises(ValueError, match="max_newton"):
        TransientOptions(max_newton=1)
    with pytest.raises(ValueError, match="exactly one"):
        solve_shear_transient(M, JOP, gap=H, p_wall=100.0)
    with pytest.raises(ValueError, match="p_wall"):
        solve_shear_transient(M, JOP, gap=H, p_wall=-1.0, v_wall=0.1)
    with pytest.raises(ValueError, match="t_end"):
        solve_incline_transient(M, JOP, alpha_deg=SlopeRamp(20.0, 25.0, 1.0), h=H)


# ----------------------------------------------------------------------------- CLI, plots


def test_cli_incline_transient_writes_csv_json_plot(tmp_path, capsys):
    from granflow.cli import main

    csv_path, png = tmp_path / "u.csv", tmp_path / "st.png"
    argv = ["incline-transient", "--alpha", "24", "--h", str(H), "--cells", "12",
            "--csv", str(csv_path), "--plot", str(png), "--json"]  # fmt: skip
    assert main(argv) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["status"] == "steady"
    assert out["converged"] is True
    with csv_path.open() as fh:
        rows = list(csv.DictReader(fh))
    assert {"t", "z", "z_over_d", "u", "u_over_sqrt_gd", "alpha_deg", "state"} <= set(rows[0])
    last_t = max(float(row["t"]) for row in rows)
    final = [float(row["u"]) for row in rows if float(row["t"]) == last_t]
    assert len(final) == 12
    assert final[-1] == pytest.approx(out["u_top_cell"], rel=1e-12)
    assert out["l2_error_vs_closed_form"] < 5e-3
    assert png.stat().st_size > 0


def test_cli_bad_input_exit_2(capsys):
    from granflow.cli import main

    assert main(["incline-transient", "--alpha", "95", "--h", str(H)]) == 2
    assert "alpha" in capsys.readouterr().err


def test_space_time_plot_axes():
    from granflow.plotting.transient import plot_space_time

    r = solve_incline_transient(M, JOP, alpha_deg=24.0, h=H, n_cells=10)
    ax = plot_space_time(r, M)
    assert "z" in ax.get_ylabel()
    assert "t" in ax.get_xlabel()


def test_csv_stream_keeps_snapshots_of_an_interrupted_run(tmp_path):
    from granflow.cli.transient import _CsvStream

    n = 8
    path = tmp_path / "u.csv"
    stream = _CsvStream(str(path), (np.arange(n) + 0.5) * H / n, M)
    calls = []

    def writer_then_stop(t, alpha, state, u):
        stream(t, alpha, state, u)
        calls.append(t)
        if len(calls) == 4:
            raise KeyboardInterrupt

    r = solve_incline_transient(
        M, JOP, alpha_deg=24.0, h=H, n_cells=n, on_snapshot=writer_then_stop
    )
    # the file is complete up to the interruption even before it is closed
    with path.open() as fh:
        rows = list(csv.DictReader(fh))
    stream.close()
    assert r.status == "interrupted"
    assert len(rows) == 4 * n
    np.testing.assert_allclose([float(row["u"]) for row in rows[-n:]], r.u[3], rtol=0, atol=0)


# ----------------------------------------------------------------------------- primal-dual Newton

PD = TransientOptions(newton="primal-dual")


def test_primal_dual_startup_ends_on_the_same_steady_state():
    """The primal-dual Newton ends on the discrete steady state of the primal one: final
    profiles equal to the steady tolerance (1e-9 a time step), the closed form's L2 error
    unchanged, and its iterations recorded step by step in the history."""
    a = solve_incline_transient(M, EXP, alpha_deg=25.0, h=H, n_cells=50)
    b = solve_incline_transient(M, EXP, alpha_deg=25.0, h=H, n_cells=50, options=PD)
    assert a.status == b.status == "steady", b.message
    assert b.options.newton == "primal-dual"
    scale = float(np.max(np.abs(a.u_final)))
    assert np.max(np.abs(b.u_final - a.u_final)) < 1e-8 * scale
    ref = _closed(a, EXP, 25.0, H)
    assert _l2_rel(b.u_final, ref) == pytest.approx(_l2_rel(a.u_final, ref), rel=1e-3)
    nit = b.history.newton_iterations
    assert nit.size == b.n_steps
    assert int(np.sum(nit)) == b.n_newton == b.n_fipy_solves
    assert np.all(b.history.newton_residual <= 1e3 * b.options.newton_rtol)
    assert np.max(b.history.momentum_imbalance) < 1e-10 * np.max(b.history.driving)


def test_primal_dual_arrest_and_shear():
    """Arrest below mu_d, plane shear with and without gravity and the local-threshold
    layer with the primal-dual Newton: the statuses and results of the primal one."""
    z = (np.arange(30) + 0.5) * H / 30
    u_start = solve_incline(25.0, H, EXP, M, z=z).u
    runs = {
        newton: solve_incline_transient(M, EXP, alpha_deg=18.0, h=H, n_cells=30,
                                        u_initial=u_start,
                                        options=TransientOptions(newton=newton))
        for newton in ("primal", "primal-dual")
    }  # fmt: skip
    assert runs["primal-dual"].status == "arrested"
    t_pd, t_p = (runs[k].events[0].t for k in ("primal-dual", "primal"))
    assert t_pd == pytest.approx(t_p, rel=0.02)  # backward Euler's time error, not Newton's
    gap, p_w = 20 * M.d, 100.0
    r = solve_shear_transient(M, JOP, gap=gap, p_wall=p_w, v_wall=0.2, n_cells=10, options=PD)
    assert r.status == "steady", r.message
    np.testing.assert_allclose(r.u_final, 0.2 * r.z / gap, atol=1e-8 * 0.2)
    g = {
        newton: solve_shear_transient(M, EXP, gap=gap, p_wall=p_w, v_wall=0.05, gravity=True,
                                      n_cells=40, options=TransientOptions(newton=newton))
        for newton in ("primal", "primal-dual")
    }  # fmt: skip
    assert g["primal-dual"].status == g["primal"].status == "steady"
    np.testing.assert_allclose(g["primal-dual"].u_final, g["primal"].u_final, rtol=0.0,
                               atol=1e-7 * 0.05)  # fmt: skip
