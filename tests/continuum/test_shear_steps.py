"""The steps of solve_shear, each against its closed form."""

import math

import numpy as np
import pytest

from continuum.flows.shear import (
    gap_pressure,
    inertial_number_profile,
    shear_state,
    solve_shear,
    uniform_inertial_number,
    yield_height,
)
from continuum.laws.rheology import inertial_number
from continuum.material import EXPONENTIAL_ILLUSTRATIVE, JOP_GLASS_BEADS, Material

MAT = Material()
D = MAT.d
GAP = 20 * D
RHO_G = MAT.rho * MAT.g
P_W = 5 * RHO_G * D


def test_gap_pressure_grows_with_depth_below_the_moving_wall():
    z = np.array([0.0, 0.5 * GAP, GAP])
    p = gap_pressure(z, GAP, P_W, RHO_G)
    np.testing.assert_allclose(p, P_W + RHO_G * (GAP - z), rtol=1e-15)
    assert p[-1] == P_W


def test_gap_pressure_is_uniform_without_gravity():
    np.testing.assert_array_equal(gap_pressure([0.0, 0.3 * GAP, GAP], GAP, P_W, 0.0), P_W)


def test_yield_height_where_friction_falls_to_mu_min():
    mu_min = 0.4
    tau = 0.5 * P_W
    zy = yield_height(tau, mu_min, GAP, P_W, RHO_G)
    assert 0.0 < zy < GAP
    assert tau / float(gap_pressure(zy, GAP, P_W, RHO_G)) == pytest.approx(mu_min, rel=1e-12)


def test_yield_height_is_clipped_to_the_gap():
    assert yield_height(0.1 * P_W, 0.4, GAP, P_W, RHO_G) == GAP  # tau/P_w < mu_min: no flow
    assert yield_height(1e6 * P_W, 0.4, GAP, P_W, RHO_G) == 0.0  # the whole gap flows
    assert yield_height(0.5 * P_W, 0.4, GAP, P_W, 0.0) == 0.0  # no gravity
    assert yield_height(0.5 * P_W, 0.0, GAP, P_W, RHO_G) == 0.0  # no threshold


@pytest.mark.parametrize("n_eff", [1.0, 3.0])
def test_uniform_inertial_number_of_the_wall_shear_rate(n_eff):
    v = 0.05
    i = uniform_inertial_number(v, GAP, P_W, MAT, n_eff)
    expected = inertial_number(v / GAP, P_W, d=D, rho_p=MAT.rho_p, n_eff=n_eff)
    assert i == pytest.approx(float(expected), rel=1e-14)


@pytest.mark.parametrize(
    ("mu_wall", "imposed", "expected"),
    [
        (0.1, False, "static"),
        (JOP_GLASS_BEADS.mu_min, False, "static"),
        (JOP_GLASS_BEADS.mu_min, True, "flowing"),  # V > 0 imposed: it flows
        (0.5, False, "flowing"),
        (JOP_GLASS_BEADS.mu_max, False, "accelerating"),
        (JOP_GLASS_BEADS.mu_max, True, "accelerating"),
    ],
)
def test_shear_state(mu_wall, imposed, expected):
    assert shear_state(mu_wall, JOP_GLASS_BEADS, imposed_velocity=imposed) == expected


@pytest.mark.parametrize("law", [JOP_GLASS_BEADS, EXPONENTIAL_ILLUSTRATIVE], ids=["jop", "exp"])
def test_inertial_number_profile_is_zero_where_grains_rest(law):
    mu = np.array([0.5 * law.mu_min, law.mu_min, 0.5 * (law.mu_min + law.mu_max)])
    i = inertial_number_profile(mu, law)
    assert i[0] == 0.0
    assert i[1] == 0.0
    assert i[2] > 0.0
    assert float(law.mu(i[2])) == pytest.approx(mu[2], rel=1e-13)


def test_no_gravity_driver_is_uniform_shear():
    v = 0.05
    r = solve_shear(JOP_GLASS_BEADS, MAT, gap=GAP, p_wall=P_W, v_wall=v, n_points=5)
    i = uniform_inertial_number(v, GAP, P_W, MAT, 1.0)
    np.testing.assert_array_equal(r.I, i)
    assert r.tau == float(JOP_GLASS_BEADS.mu(i)) * P_W
    np.testing.assert_allclose(r.u, v * r.z / GAP, rtol=1e-15)
    assert r.band_90 == pytest.approx(0.9 * GAP, rel=1e-15)


def test_gravity_driver_yields_where_the_closed_form_says():
    law = JOP_GLASS_BEADS
    tau = 0.5 * (law.mu_min + law.mu_max) * P_W
    r = solve_shear(law, MAT, gap=GAP, p_wall=P_W, tau=tau, gravity=True, n_points=21)
    assert r.z_yield == yield_height(tau, law.mu_min, GAP, P_W, RHO_G)
    below = r.z < r.z_yield
    assert np.all(r.u[below] == 0.0)
    assert r.u[-1] == pytest.approx(r.v_wall, rel=1e-12)
    assert math.isfinite(r.band_90)
