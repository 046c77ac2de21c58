"""Steady inclined plane: closed forms, hydrostatic limit, balances, convergence, states."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from continuum.flows.incline import (
    flow_rule,
    incline_closed_form,
    solve_incline,
    sqrt_linear_cell_integrals,
    threshold_curves,
)
from continuum.laws.rheology import JopLaw, inertial_number
from continuum.laws.thickness import ForterrePouliquen, PouliquenExponential
from continuum.material import EXPONENTIAL_ILLUSTRATIVE, JOP_GLASS_BEADS, Material

MAT = Material()
D = MAT.d
LAWS = [JOP_GLASS_BEADS, EXPONENTIAL_ILLUSTRATIVE]


def tand(x):
    return math.tan(math.radians(x))


@pytest.mark.parametrize("law", LAWS, ids=["jop", "exponential"])
@pytest.mark.parametrize("pressure", ["modified", "hydrostatic"])
@pytest.mark.parametrize("n_eff", [1.0, 4.0])
def test_solver_matches_closed_form(law, pressure, n_eff, rng):
    alpha, h = 27.0, 30 * D
    z = np.sort(rng.uniform(0.0, h, 57))  # a non-uniform user grid, without 0 and h
    r = solve_incline(alpha, h, law, MAT, n_eff=n_eff, pressure=pressure, z=z)
    assert r.state == "flowing"
    assert r.status == "ok"
    i_exact = float(law.inverse(tand(alpha)))
    assert r.i_flow == pytest.approx(i_exact, rel=1e-14)
    cf = incline_closed_form(z, alpha, h, i_exact, MAT, n_eff=n_eff, pressure=pressure)
    np.testing.assert_allclose(r.u, cf.u, rtol=0, atol=1e-10 * cf.u_surface)
    np.testing.assert_allclose(r.gamma_dot, cf.gamma_dot, rtol=1e-12)
    assert r.u_surface == pytest.approx(cf.u_surface, rel=1e-10)
    assert r.u_mean == pytest.approx(cf.u_mean, rel=1e-10)
    assert r.flux == pytest.approx(h * cf.u_mean, rel=1e-10)
    assert r.froude == pytest.approx(
        cf.u_mean / math.sqrt(MAT.g * h * math.cos(math.radians(alpha))), rel=1e-10
    )


def test_closed_form_against_direct_quadrature():
    """The closed form itself, checked against scipy quad of gamma_dot (independent)."""
    from scipy.integrate import quad

    alpha, h, i = 24.0, 12 * D, 0.1
    for pressure in ("modified", "hydrostatic"):
        cf = incline_closed_form([0.0, 0.3 * h, h], alpha, h, i, MAT, pressure=pressure)
        s = D if pressure == "modified" else 0.0

        def gdot(zz, s=s):
            p = MAT.rho * MAT.g * math.cos(math.radians(alpha)) * (h - zz + s)
            return i / D * math.sqrt(p / MAT.rho_p)

        for zz, uu in zip([0.3 * h, h], cf.u[1:], strict=True):
            assert uu == pytest.approx(quad(gdot, 0.0, zz, epsabs=0, epsrel=1e-13)[0], rel=1e-11)
        u_of_z = lambda zz, s=s: quad(gdot, 0.0, zz, epsabs=0, epsrel=1e-13)[0]  # noqa: E731
        mean = quad(u_of_z, 0.0, h, epsabs=0, epsrel=1e-12)[0] / h
        assert cf.u_mean == pytest.approx(mean, rel=1e-10)


def test_hydrostatic_limit_bagnold():
    """s = 0: u_mean = (3/5) u_s, zero surface shear rate, Fr = (2/5) I sqrt(phi) h / d."""
    alpha, h = 26.0, 40 * D
    r = solve_incline(alpha, h, JOP_GLASS_BEADS, MAT, pressure="hydrostatic")
    assert r.u_mean == pytest.approx(0.6 * r.u_surface, rel=1e-12)
    assert r.gamma_dot[-1] == 0.0
    assert r.froude == pytest.approx(0.4 * r.i_flow * math.sqrt(MAT.phi) * h / D, rel=1e-12)
    m = solve_incline(alpha, h, JOP_GLASS_BEADS, MAT, pressure="modified")
    # the surface correction: finite surface shear rate (I/d) sqrt(phi g d cos alpha)
    expected = m.i_flow / D * math.sqrt(MAT.phi * MAT.g * D * math.cos(math.radians(alpha)))
    assert m.gamma_dot[-1] == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize("ratio", [10.0, 100.0, 1000.0])
def test_modified_tends_to_hydrostatic_for_thick_layers(ratio):
    """u_s(mod)/u_s(hyd) - 1 = 3/2 (d/h) - (d/h)^{3/2} + O((d/h)^2): the d shift vanishes."""
    alpha, h = 25.0, ratio * D
    m = solve_incline(alpha, h, JOP_GLASS_BEADS, MAT, pressure="modified")
    b = solve_incline(alpha, h, JOP_GLASS_BEADS, MAT, pressure="hydrostatic")
    eps = 1.0 / ratio
    rel = m.u_surface / b.u_surface - 1.0
    assert rel == pytest.approx(1.5 * eps - eps**1.5, abs=0.4 * eps**2)


def test_stress_balance_and_inertial_number_consistency():
    alpha, h = 28.0, 25 * D
    r = solve_incline(alpha, h, EXPONENTIAL_ILLUSTRATIVE, MAT, n_eff=2.0, n_points=301)
    a = math.radians(alpha)
    # momentum balance: d tau / dz = -rho g sin(alpha), base stress = weight + one layer
    np.testing.assert_allclose(np.gradient(r.tau, r.z), -MAT.rho * MAT.g * math.sin(a), rtol=1e-9)
    assert r.tau[0] == pytest.approx(MAT.rho * MAT.g * math.sin(a) * (h + D), rel=1e-14)
    np.testing.assert_allclose(r.tau / r.P, math.tan(a), rtol=1e-14)
    # I from the computed shear rate and pressure (rheology.inertial_number) is uniform
    i_back = inertial_number(r.gamma_dot, r.P, MAT.d, MAT.rho_p, 2.0)
    np.testing.assert_allclose(i_back, r.i_flow, rtol=1e-12)
    np.testing.assert_allclose(EXPONENTIAL_ILLUSTRATIVE.mu(i_back), math.tan(a), rtol=1e-12)
    # u is increasing and its gradient is gamma_dot
    assert np.all(np.diff(r.u) > 0)


def test_trapezoid_converges_to_closed_form_with_observed_order():
    """The plain trapezoid rule converges at order 2 (modified P) and, in the max norm, 3/2
    (hydrostatic: sqrt singularity at the free surface); the product rule is exact."""
    alpha, h = 25.0, 20 * D
    orders = {}
    for pressure in ("modified", "hydrostatic"):
        errs, ns = [], [50, 100, 200, 400]
        for n in ns:
            rt = solve_incline(
                alpha,
                h,
                JOP_GLASS_BEADS,
                MAT,
                pressure=pressure,
                n_points=n,
                quadrature="trapezoid",
            )
            cf = incline_closed_form(rt.z, alpha, h, rt.i_flow, MAT, pressure=pressure)
            errs.append(np.max(np.abs(rt.u - cf.u)) / cf.u_surface)  # max norm
            rp = solve_incline(alpha, h, JOP_GLASS_BEADS, MAT, pressure=pressure, n_points=n)
            assert np.max(np.abs(rp.u - cf.u)) < 1e-13 * cf.u_surface
        orders[pressure] = -np.polyfit(np.log(ns), np.log(errs), 1)[0]
    assert orders["modified"] == pytest.approx(2.0, abs=0.1)
    assert orders["hydrostatic"] == pytest.approx(1.5, abs=0.1)


def test_sqrt_cell_integrals_exact_and_stable():
    from scipy.integrate import quad

    p = np.array([4.0, 1.0, 1.0, 0.0])
    dz = np.array([0.5, 0.25, 0.125])
    single, double = sqrt_linear_cell_integrals(p, dz)
    z = np.concatenate(([0.0], np.cumsum(dz)))
    for k in range(3):

        def sq(x, k=k):
            return math.sqrt(p[k] + (p[k + 1] - p[k]) * (x - z[k]) / dz[k])

        assert single[k] == pytest.approx(quad(sq, z[k], z[k + 1])[0], rel=1e-12)
        inner = lambda x, k=k, sq=sq: quad(sq, z[k], x, epsabs=0, epsrel=1e-13)[0]  # noqa: E731
        assert double[k] == pytest.approx(
            quad(inner, z[k], z[k + 1], epsabs=0, epsrel=1e-12)[0], rel=1e-10
        )
    assert double[2] == pytest.approx(0.4 * dz[2] ** 2, rel=1e-14)  # P: 1 -> 0, exact 2/5 dz^2


def test_grid_independence_of_integrals():
    alpha, h = 25.0, 15 * D
    r1 = solve_incline(alpha, h, JOP_GLASS_BEADS, MAT, z=[0.5 * h])
    r2 = solve_incline(alpha, h, JOP_GLASS_BEADS, MAT, n_points=1001)
    assert r1.u_surface == pytest.approx(r2.u_surface, rel=1e-13)
    assert r1.u_mean == pytest.approx(r2.u_mean, rel=1e-13)
    assert r1.u[0] == pytest.approx(np.interp(0.5 * h, r2.z, r2.u), rel=1e-5)


@pytest.mark.parametrize("model", ["arrest", "threshold"])
def test_states_and_hysteresis_window(model):
    fp = ForterrePouliquen(20.9, 32.76, 2 * D, curve="stop", kappa=0.93)
    alpha = 26.0
    hs, hst = float(fp.h_stop(alpha)), float(fp.h_start(alpha))
    assert 0 < hs < hst
    kw = {"thickness": fp, "thickness_model": model}
    below = solve_incline(alpha, 0.8 * hs, JOP_GLASS_BEADS, MAT, **kw)
    window = solve_incline(alpha, 0.5 * (hs + hst), JOP_GLASS_BEADS, MAT, **kw)
    above = solve_incline(alpha, 1.5 * hst, JOP_GLASS_BEADS, MAT, **kw)
    assert (below.state_from_rest, below.state_from_flow) == ("static", "static")
    assert (window.state_from_rest, window.state_from_flow) == ("static", "flowing")
    assert window.bistable
    assert (above.state_from_rest, above.state_from_flow) == ("flowing", "flowing")
    assert below.u_surface == 0.0
    assert np.all(below.u == 0.0)
    assert window.u_surface > 0.0
    assert window.to_dict()["thickness_model"] == model
    if model == "threshold":
        # just above h_stop, I is small and grows with h; the threshold follows mu_d(h)
        assert 0 < window.i_flow < above.i_flow
        assert window.law.mu_s == pytest.approx(float(fp.mu_d(0.5 * (hs + hst))))
    else:
        # the bulk law at every thickness: I is that of the thick layer, tan theta_1
        assert window.i_flow == above.i_flow > 0
        assert window.law.mu_s == pytest.approx(math.tan(math.radians(20.9)), rel=1e-15)


def test_accelerating_state():
    r = solve_incline(34.0, 20 * D, JOP_GLASS_BEADS, MAT)  # tan 34 > mu_2 = tan 32.76
    assert r.state == "accelerating"
    assert r.status == "no_steady_state"
    assert r.u is None
    assert r.u_surface is None
    assert "accelerating" in r.message
    d = r.to_dict()
    assert d["state"] == "accelerating"
    assert d["u_surface"] is None
    # exponential law: mu_max = mu_d + dmu = 0.64
    e = solve_incline(33.0, 20 * D, EXPONENTIAL_ILLUSTRATIVE, MAT)
    assert e.state == "accelerating"
    # a thickness law whose mu_d(h) exceeds the Jop law's mu_2: no flowing branch
    steep = ForterrePouliquen(20.9, 40.0, 2 * D)
    t = solve_incline(38.0, 0.1 * D, JOP_GLASS_BEADS, MAT, thickness=steep)
    assert t.state == "static"  # tan 38 < mu_d(0.1 d)
    kw = {"thickness": steep, "thickness_model": "threshold"}
    t2 = solve_incline(39.9, 0.01 * D, JOP_GLASS_BEADS, MAT, **kw)
    assert t2.law is None
    assert t2.state in ("static", "accelerating")
    # "arrest" keeps the bulk law: a layer that may flow (tan 36 > mu_d(2 d)) runs away
    t3 = solve_incline(36.0, 2 * D, JOP_GLASS_BEADS, MAT, thickness=steep)
    assert t3.law is not None
    assert t3.state == "accelerating"


def test_flow_rule_closed_form_jop_forterre_pouliquen():
    """Jop law + Forterre-Pouliquen stop curve with theta_2 = atan(mu_2), hydrostatic P:
    I = I0 (h - h_stop) / (h_stop (1 + h/L)), so
    Fr = (2/5) sqrt(phi/N) I0 (h/d) (h - h_stop) / (h_stop (1 + h/L))
    -> beta h / h_stop with beta = (2/5) sqrt(phi/N) I0 L / d for h >> L."""
    length = 3 * D
    fp = ForterrePouliquen(20.9, 32.76, length, curve="stop")
    law = JOP_GLASS_BEADS
    alphas = np.array([22.0, 24.0, 26.0, 28.0])
    hs = fp.h_stop(alphas)
    ratios = np.array([1.2, 2.0, 4.0, 10.0, 40.0])
    hh = hs[:, None] * ratios[None, :]
    n = 2.0
    rule = flow_rule(
        alphas, hh, law, fp, MAT, n_eff=n, pressure="hydrostatic", thickness_model="threshold"
    )
    assert np.all(rule.state == "flowing")
    np.testing.assert_allclose(rule.h_over_h_stop, np.broadcast_to(ratios, hh.shape), rtol=1e-12)
    expected = (
        0.4
        * math.sqrt(MAT.phi / n)
        * law.i0
        * (hh / D)
        * (hh - hs[:, None])
        / (hs[:, None] * (1.0 + hh / length))
    )
    np.testing.assert_allclose(rule.froude, expected, rtol=1e-10)
    beta = 0.4 * math.sqrt(MAT.phi / n) * law.i0 * length / D
    big = solve_incline(
        24.0,
        1e4 * float(fp.h_stop(24.0)),
        law,
        MAT,
        thickness=fp,
        n_eff=n,
        pressure="hydrostatic",
        z=[0.0],
        thickness_model="threshold",
    )
    assert big.froude / 1e4 == pytest.approx(beta, rel=2e-3)
    # the modified pressure only shifts the rule slightly for h >> d
    mod = flow_rule(alphas, hh, law, fp, MAT, n_eff=n, thickness_model="threshold")
    assert np.all(np.abs(mod.froude / rule.froude - 1) < 3.0 * D / hh + 1e-12)
    # below h_stop: static, Fr = 0
    low = flow_rule([24.0], [0.5 * float(fp.h_stop(24.0))], law, fp, MAT)
    assert low.state[0, 0] == "static"
    assert low.froude[0, 0] == 0.0


def test_flow_rule_arrest_model_is_forterre_pouliquen_exactly():
    """The default "arrest" thickness model, Jop law + Forterre-Pouliquen stop curve with
    tan theta_1 = mu_s and tan theta_2 = mu_2, hydrostatic P: the layer flows on the bulk
    law, I = I0 (tan a - mu_s)/(mu_2 - tan a) = I0 L / h_stop, so
    Fr = (2/5) sqrt(phi/N) I0 h / d = beta h / h_stop at every h > h_stop, with
    beta = (2/5) sqrt(phi/N) I0 L / d; Fr = 0 below h_stop, and finite (beta) at it."""
    length = 3 * D
    fp = ForterrePouliquen(20.9, 32.76, length, curve="stop")
    law = JOP_GLASS_BEADS
    alphas = np.array([22.0, 24.0, 26.0, 28.0, 31.0])
    hs = fp.h_stop(alphas)
    ratios = np.array([0.5, 0.999, 1.001, 1.5, 2.0, 5.0, 20.0])
    hh = hs[:, None] * ratios[None, :]
    n = 2.0
    rule = flow_rule(alphas, hh, law, fp, MAT, n_eff=n, pressure="hydrostatic")
    beta = 0.4 * math.sqrt(MAT.phi / n) * law.i0 * length / D
    flows = ratios > 1.0
    assert np.all(rule.state[:, flows] == "flowing")
    assert np.all(rule.state[:, ~flows] == "static")
    assert np.all(rule.froude[:, ~flows] == 0.0)
    np.testing.assert_allclose(
        rule.froude[:, flows], beta * rule.h_over_h_stop[:, flows], rtol=1e-10
    )
    # the old layer-wide threshold misses it by far near h_stop (Fr -> 0 there)
    old = flow_rule(alphas, hh, law, fp, MAT, n_eff=n, pressure="hydrostatic",
                    thickness_model="threshold")  # fmt: skip
    assert np.all(old.froude[:, 2] < 0.01 * rule.froude[:, 2])


def test_threshold_curves_exponential_form():
    pe = PouliquenExponential.from_a(20.9, 32.76, 2.0, D, curve="stop", kappa=0.9)
    alpha = np.linspace(15.0, 40.0, 100)
    c = threshold_curves(alpha, JOP_GLASS_BEADS, pe, MAT)
    fin = np.isfinite(c.h_start) & (c.h_start > 0)
    assert np.all(c.h_start[fin] > c.h_stop[fin])
    dd = c.to_dict()
    assert dd["h_stop"][0] is None  # inf -> null in JSON
    assert dd["h_stop"][-1] == 0.0


@pytest.mark.parametrize(
    ("kwargs", "word"),
    [
        ({"alpha_deg": 95.0}, "alpha_deg"),
        ({"alpha_deg": 0.0}, "alpha_deg"),
        ({"h": -1e-3}, "h="),
        ({"h": math.nan}, "h="),
        ({"n_eff": 0.5}, "n_eff"),
        ({"pressure": "bagnold"}, "pressure"),
        ({"quadrature": "simpson"}, "quadrature"),
        ({"z": [0.0, 2.0]}, "z must lie"),
        ({"z": [0.001, 0.0005]}, "increasing"),
        ({"z": [math.nan]}, "finite"),
        ({"n_points": 1}, "n_points"),
        ({"material": Material(g=0.0)}, "g="),
    ],
)
def test_validation(kwargs, word):
    args = {"alpha_deg": 25.0, "h": 0.01, "law": JOP_GLASS_BEADS}
    args.update(kwargs)
    with pytest.raises(ValueError, match=word):
        solve_incline(**args)


def test_columns_dimensionless():
    r = solve_incline(25.0, 10 * D, JopLaw(0.38, 0.64, 0.3), MAT, n_points=11)
    c = r.columns()
    np.testing.assert_allclose(c["z_over_d"], np.linspace(0, 10, 11), rtol=1e-13)
    np.testing.assert_allclose(c["u_over_sqrt_gd"] * math.sqrt(MAT.g * D), r.u, rtol=1e-14)
    assert set(r.to_dict()) >= {"state", "u_surface", "u_mean", "flux", "froude", "I"}
    assert r.to_dict()["units"]["u_surface"] == "m/s"  # SI, named in the JSON


@settings(max_examples=60, deadline=None)
@given(
    alpha=st.floats(min_value=21.0, max_value=32.7),
    h_over_d=st.floats(min_value=1.0, max_value=1000.0),
    n_eff=st.floats(min_value=1.0, max_value=50.0),
    pressure=st.sampled_from(["modified", "hydrostatic"]),
)
def test_closed_form_property(alpha, h_over_d, n_eff, pressure):
    h = h_over_d * D
    z = np.linspace(0.0, h, 7)
    r = solve_incline(alpha, h, JOP_GLASS_BEADS, MAT, n_eff=n_eff, pressure=pressure, z=z)
    assert r.state == "flowing"
    cf = incline_closed_form(z, alpha, h, r.i_flow, MAT, n_eff=n_eff, pressure=pressure)
    assert r.u_surface == pytest.approx(cf.u_surface, rel=1e-10)
    assert r.u_mean == pytest.approx(cf.u_mean, rel=1e-10)
    np.testing.assert_allclose(r.u, cf.u, rtol=0, atol=1e-10 * cf.u_surface)
    assert 0.0 < r.u_mean < r.u_surface
