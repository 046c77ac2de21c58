"""Steady plane shear: linear profile without gravity, shear band with gravity, effect of N."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad

from continuum.flows.shear import band_thickness_curve, solve_shear
from continuum.laws.rheology import inertial_number
from continuum.material import EXPONENTIAL_ILLUSTRATIVE, JOP_GLASS_BEADS, Material

MAT = Material()
D_G = MAT.d
GAP = 40 * D_G
RGD = MAT.rho * MAT.g * MAT.d
LAWS = [JOP_GLASS_BEADS, EXPONENTIAL_ILLUSTRATIVE]
IDS = ["jop", "exponential"]


@pytest.mark.parametrize("law", LAWS, ids=IDS)
@pytest.mark.parametrize("n_eff", [1.0, 9.0])
def test_no_gravity_linear_profile_and_uniform_i(law, n_eff, rng):
    p_w, v = 200.0, 0.3
    z = np.sort(rng.uniform(0, GAP, 30))
    r = solve_shear(law, MAT, gap=GAP, p_wall=p_w, v_wall=v, n_eff=n_eff, z=z)
    assert r.state == "flowing"
    np.testing.assert_allclose(r.u, v * z / GAP, rtol=1e-14)
    i_exact = v / GAP * MAT.d * math.sqrt(n_eff * MAT.rho_p / p_w)
    np.testing.assert_allclose(r.I, i_exact, rtol=1e-12)
    assert r.tau == pytest.approx(float(law.mu(i_exact)) * p_w, rel=1e-14)
    i_back = inertial_number(r.gamma_dot, r.P, MAT.d, MAT.rho_p, n_eff)
    np.testing.assert_allclose(i_back, i_exact, rtol=1e-12)
    assert r.band_yield == GAP
    # stress-driven round trip gives back V
    s = solve_shear(law, MAT, gap=GAP, p_wall=p_w, tau=r.tau, n_eff=n_eff, z=z)
    assert s.v_wall == pytest.approx(v, rel=1e-10)
    np.testing.assert_allclose(s.u, r.u, rtol=1e-10)


@pytest.mark.parametrize("law", LAWS, ids=IDS)
def test_gravity_stress_driven_against_direct_quadrature(law):
    """Imposed tau: yield height in closed form, V and u against quad in z (independent)."""
    p_w = 10 * RGD
    tau = 0.9 * law.mu_max * p_w
    r = solve_shear(law, MAT, gap=GAP, p_wall=p_w, tau=tau, gravity=True, n_points=41)
    zy = GAP - (tau / law.mu_min - p_w) / (MAT.rho * MAT.g)
    assert 0 < zy < GAP
    assert r.z_yield == pytest.approx(zy, rel=1e-12)
    assert r.band_yield == pytest.approx(GAP - zy, rel=1e-12)

    def gdot(z):
        p = p_w + MAT.rho * MAT.g * (GAP - z)
        mu = tau / p
        if mu <= law.mu_min:
            return 0.0
        return float(law.inverse(mu)) / MAT.d * math.sqrt(p / MAT.rho_p)

    v = quad(gdot, zy, GAP, epsabs=0, epsrel=1e-11, limit=500)[0]
    assert r.v_wall == pytest.approx(v, rel=1e-8)
    for zk, uk in zip(r.z[::8], r.u[::8], strict=True):
        ref = quad(gdot, zy, zk, epsabs=0, epsrel=1e-11, limit=500)[0] if zk > zy else 0.0
        assert uk == pytest.approx(ref, rel=1e-8, abs=1e-12 * v)
    assert np.all(r.u[r.z <= zy] == 0.0)
    assert np.all(np.diff(r.u) >= 0.0)
    # mu = tau / P falls with depth, the shear rate peaks at the moving wall
    assert np.all(np.diff(r.mu) > 0)
    assert np.argmax(r.gamma_dot) == r.z.size - 1
    # the 90 % band lies inside the flowing layer
    assert 0 < r.band_90 < r.band_yield


@pytest.mark.parametrize("law", LAWS, ids=IDS)
def test_gravity_velocity_driven_root_and_round_trip(law):
    p_w, v = 20 * RGD, 0.05
    r = solve_shear(law, MAT, gap=GAP, p_wall=p_w, v_wall=v, gravity=True)
    assert r.status == "ok"
    assert r.velocity_residual < 1e-10
    assert r.iterations > 0
    assert r.u[-1] == pytest.approx(v, rel=1e-10)
    s = solve_shear(law, MAT, gap=GAP, p_wall=p_w, tau=r.tau, gravity=True)
    assert s.v_wall == pytest.approx(v, rel=1e-10)


def test_band_thickness_vs_confinement():
    """Imposed wall friction: band = P_w (mu_w / mu_min - 1) / (rho g), linear in P_w
    until it fills the gap; imposed V: the band thickens with P_w / (rho g d)."""
    law = JOP_GLASS_BEADS
    mu_w = 0.45
    for x in (2.0, 5.0, 10.0, 40.0):
        r = solve_shear(
            law, MAT, gap=GAP, p_wall=x * RGD, tau=mu_w * x * RGD, gravity=True, z=[0.0, GAP]
        )
        expected = min(x * (mu_w / law.mu_min - 1.0), GAP / MAT.d)
        assert r.band_yield / MAT.d == pytest.approx(expected, rel=1e-12)
    curve = band_thickness_curve(
        law, MAT, gap=GAP, v_wall=0.05, p_wall_over_rho_g_d=[1.0, 3.0, 10.0, 30.0, 100.0]
    )
    assert np.all(np.diff(curve.band_yield_over_d) > 0)
    assert np.all(np.diff(curve.band_90_over_d) > 0)
    assert np.all(np.diff(curve.mu_wall) < 0)  # less localisation needs less friction
    assert np.all(curve.band_yield_over_d < GAP / MAT.d)
    assert set(curve.to_dict()) >= {"p_wall_over_rho_g_d", "band_yield_over_d"}


def test_weak_gravity_recovers_linear_profile():
    """P_w >> rho g D at a wall inertial number ~0.1: the whole gap flows, u ~ V z / D."""
    law = JOP_GLASS_BEADS
    p_w = 1e4 * RGD
    v = 0.1 * GAP / MAT.d * math.sqrt(p_w / MAT.rho_p)  # I ~ 0.1 without gravity
    r = solve_shear(law, MAT, gap=GAP, p_wall=p_w, v_wall=v, gravity=True, n_points=21)
    assert r.band_yield == GAP
    eps = MAT.rho * MAT.g * GAP / p_w
    assert np.max(np.abs(r.u / v - r.z / GAP)) < 2 * eps


def test_effect_of_n():
    """Fixed tau: V scales as 1/sqrt(N) exactly. Fixed V: larger N needs a larger tau and
    gives a thicker band (with gravity) or the same linear profile (without)."""
    law = JOP_GLASS_BEADS
    p_w = 10 * RGD
    tau = 0.5 * p_w
    v1 = solve_shear(law, MAT, gap=GAP, p_wall=p_w, tau=tau, gravity=True).v_wall
    v4 = solve_shear(law, MAT, gap=GAP, p_wall=p_w, tau=tau, gravity=True, n_eff=4.0).v_wall
    assert v4 == pytest.approx(v1 / 2.0, rel=1e-10)
    taus, bands = [], []
    for n in (1.0, 4.0, 16.0):
        r = solve_shear(law, MAT, gap=GAP, p_wall=p_w, v_wall=0.05, gravity=True, n_eff=n)
        taus.append(r.tau)
        bands.append(r.band_yield)
    assert np.all(np.diff(taus) > 0)
    assert np.all(np.diff(bands) > 0)
    t_ng = [solve_shear(law, MAT, gap=GAP, p_wall=p_w, v_wall=0.05, n_eff=n).tau for n in (1, 16)]
    assert t_ng[1] > t_ng[0]


def test_static_and_accelerating():
    law = JOP_GLASS_BEADS
    p_w = 50.0
    st = solve_shear(law, MAT, gap=GAP, p_wall=p_w, tau=0.9 * law.mu_min * p_w, gravity=True)
    assert st.state == "static"
    assert np.all(st.u == 0)
    assert st.v_wall == 0.0
    z0 = solve_shear(law, MAT, gap=GAP, p_wall=p_w, v_wall=0.0)
    assert z0.state == "static"
    acc = solve_shear(law, MAT, gap=GAP, p_wall=p_w, tau=1.01 * law.mu_max * p_w)
    assert acc.state == "accelerating"
    assert acc.status == "no_steady_state"
    assert acc.u is None
    assert "maximum" in acc.message


@pytest.mark.parametrize(
    ("kwargs", "word"),
    [
        ({"gap": -1.0}, "gap"),
        ({"p_wall": 0.0}, "p_wall"),
        ({"v_wall": -1.0}, "v_wall"),
        ({"v_wall": math.nan}, "v_wall"),
        ({"v_wall": 1.0, "tau": 1.0}, "exactly one"),
        ({"v_wall": None}, "exactly one"),
        ({"n_eff": 0.0}, "n_eff"),
        ({"z": [0.0, 1.0]}, "z must lie"),
        ({"gravity": True, "material": Material(g=0.0)}, "g="),
    ],
)
def test_validation(kwargs, word):
    args = {"law": JOP_GLASS_BEADS, "gap": GAP, "p_wall": 100.0, "v_wall": 0.1}
    args.update(kwargs)
    with pytest.raises(ValueError, match=word):
        solve_shear(**args)
