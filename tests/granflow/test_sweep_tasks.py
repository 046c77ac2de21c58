"""Computations of a sweep point: physics against closed forms, failures recorded."""

import math

import numpy as np
import pytest

from continuum.flows.incline import incline_closed_form
from continuum.material import GLASS_BEADS, JOP_GLASS_BEADS
from granflow.sweep.tasks import get_computation, point_seed, run_point


def test_incline_points_follow_the_closed_form_and_the_thresholds():
    """Flowing below mu_2, static at or below mu_s, accelerating at or above mu_2."""
    law, m = JOP_GLASS_BEADS, GLASS_BEADS
    h = 20 * m.d
    a_s, a_2 = math.degrees(math.atan(law.mu_s)), math.degrees(math.atan(law.mu_2))
    for alpha in (a_s - 1.0, 0.5 * (a_s + a_2), a_s + 0.2 * (a_2 - a_s), a_2 + 0.5):
        rec = run_point("continuum.incline", {"alpha_deg": alpha, "h": h}, 0, 0)
        assert rec["status"] == "ok", rec["reason"]
        o = rec["outputs"]
        t = math.tan(math.radians(alpha))
        if t <= law.mu_s:
            assert o["state"] == "static"
            assert o["u_surface"] == 0.0
        elif t >= law.mu_2:
            assert o["state"] == "accelerating"
            assert math.isnan(o["u_surface"])
            assert o["solver_status"] == "no_steady_state"
        else:
            assert o["state"] == "flowing"
            i_flow = float(law.inverse(t))
            cf = incline_closed_form(np.array([0.0, h]), alpha, h, i_flow, m)
            assert o["I"] == pytest.approx(i_flow, rel=1e-14)
            assert o["u_surface"] == pytest.approx(cf.u_surface, rel=1e-12)
            assert o["u_mean"] == pytest.approx(cf.u_mean, rel=1e-12)
            assert o["flux"] == pytest.approx(cf.u_mean * h, rel=1e-12)


def test_incline_rejects_parameters_of_the_other_law():
    rec = run_point("continuum.incline", {"alpha_deg": 25.0, "h": 0.01, "mu_d": 0.3}, 0, 0)
    assert rec["status"] == "error"
    assert "['mu_d'] do not apply to law='jop'" in rec["reason"]
    rec = run_point(
        "continuum.incline",
        {"alpha_deg": 25.0, "h": 0.01, "law": "exponential", "mu_d": 0.3},
        0,
        0,
    )
    assert rec["status"] == "ok"
    assert rec["outputs"]["mu_d_h"] == 0.3


def test_bad_parameter_is_an_error_record_not_an_exception():
    rec = run_point("grain.liquid_state", {"mu": 0.3, "e": 1.5, "n_grains": 20}, 0, 4)
    assert rec["index"] == 4
    assert rec["status"] == "error"
    assert rec["reason"] == "ValueError: e=1.5 is out of range: e must lie in [0, 1]"
    assert rec["outputs"] == {}


def test_liquid_state_point_is_the_core_result():
    from core_grain.orbits import liquid_state
    from core_grain.params import GrainParams

    rec = run_point("grain.liquid_state", {"mu": 0.3, "n_grains": 20}, 0, 0)
    st = liquid_state(GrainParams(mu=0.3), n_grains=20)
    assert rec["status"] == "ok"
    assert rec["outputs"]["kind"] == st.kind == "periodic"
    assert rec["outputs"]["v"] == st.v  # bit for bit: same code, same inputs
    assert rec["outputs"]["stable"] == 1


def test_point_seed_rule():
    """Point i of a sweep with entropy s draws from SeedSequence(s, spawn_key=(i,))."""
    a = np.random.default_rng(point_seed(5, 3)).random(4)
    b = np.random.default_rng(np.random.SeedSequence(5, spawn_key=(3,))).random(4)
    c = np.random.default_rng(point_seed(5, 4)).random(4)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


def test_registry_parameters_are_documented():
    for name in ("grain.liquid_state", "grain.transitions", "continuum.incline"):
        comp = get_computation(name)
        assert comp.params
        assert all(p.doc for p in comp.params)


def test_transitions_point_is_the_core_result():
    from core_grain.params import GrainParams
    from core_grain.transition_points import transitions

    rec = run_point("grain.transitions", {"e": 0.0, "f": 0.0}, 0, 0)
    tr = transitions(GrainParams(e=0.0, f=0.0))
    assert rec["status"] == "ok", rec["reason"]
    o = rec["outputs"]
    assert o["solver_status"] == tr.status == "converged"
    for k in ("mu_s", "mu_d", "mu_inf", "I_d", "dmu", "I_inf"):
        assert o[k] == getattr(tr, k), k  # bit for bit
    assert (o["fit_lo"], o["fit_hi"]) == tr.fit_range
    # the liquid branch lies between its ends, below the static friction of the line
    assert 0.0 < o["mu_d"] < o["mu_s"]
    assert o["mu_d"] < o["mu_inf"]
