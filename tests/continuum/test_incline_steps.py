"""The steps of solve_incline, each against its closed form."""

import math

import numpy as np
import pytest

from continuum.flows.incline import (
    froude_number,
    inertial_number_from_law,
    integration_grid,
    layer_states,
    layer_thresholds,
    pressure_profile,
    shear_rate,
    shear_stress_profile,
    solve_incline,
    surface_offset,
    velocity_profile,
)
from continuum.laws.rheology import inertial_number
from continuum.laws.thickness import ForterrePouliquen
from continuum.material import EXPONENTIAL_ILLUSTRATIVE, JOP_GLASS_BEADS, Material

MAT = Material()
D = MAT.d
H = 20 * D
ALPHA = 25.0


def cosd(x):
    return math.cos(math.radians(x))


def test_surface_offset_is_one_grain_or_none():
    assert surface_offset("modified", MAT) == D
    assert surface_offset("hydrostatic", MAT) == 0.0


def test_modified_pressure_is_weight_of_layer_plus_one_grain():
    z = np.array([0.0, 0.25 * H, H])
    p = pressure_profile(z, ALPHA, H, MAT, "modified")
    rho_g = MAT.phi * MAT.rho_p * MAT.g
    np.testing.assert_allclose(p, rho_g * (H - z + D) * cosd(ALPHA), rtol=1e-15)
    assert p[-1] == pytest.approx(rho_g * D * cosd(ALPHA), rel=1e-15)  # one grain at z = h


def test_hydrostatic_pressure_vanishes_at_the_surface():
    z = np.array([0.0, 0.5 * H, H])
    p = pressure_profile(z, ALPHA, H, MAT, "hydrostatic")
    assert p[-1] == 0.0
    assert p[0] == pytest.approx(MAT.rho * MAT.g * H * cosd(ALPHA), rel=1e-15)


@pytest.mark.parametrize("pressure", ["modified", "hydrostatic"])
def test_stress_ratio_is_tan_alpha(pressure):
    z = np.linspace(0.0, 0.9 * H, 7)
    ratio = shear_stress_profile(z, ALPHA, H, MAT, pressure) / pressure_profile(
        z, ALPHA, H, MAT, pressure
    )
    np.testing.assert_allclose(ratio, math.tan(math.radians(ALPHA)), rtol=1e-14)


def test_profiles_accept_lists():
    p = pressure_profile([0.0, H], ALPHA, H, MAT, "hydrostatic")
    assert p.shape == (2,)
    assert p[1] == 0.0


def test_integration_grid_adds_base_and_surface_once():
    zi = integration_grid(np.array([0.0, 0.3 * H, 0.7 * H]), H)
    np.testing.assert_array_equal(zi, [0.0, 0.3 * H, 0.7 * H, H])
    np.testing.assert_array_equal(integration_grid(np.array([0.5 * H]), H), [0.0, 0.5 * H, H])


@pytest.mark.parametrize(
    ("t", "mu_s", "mu_d", "expected"),
    [
        (0.40, 0.50, 0.45, ("static", "static")),  # below both thresholds
        (0.45, 0.50, 0.45, ("static", "static")),  # at mu_d: a flowing layer stops
        (0.48, 0.50, 0.45, ("static", "flowing")),  # bistable window mu_d < t <= mu_s
        (0.50, 0.50, 0.45, ("static", "flowing")),  # at mu_s: a layer at rest stays
        (0.55, 0.50, 0.45, ("flowing", "flowing")),
    ],
)
def test_layer_states_hysteresis_window(t, mu_s, mu_d, expected):
    law_h = JOP_GLASS_BEADS.with_threshold(mu_d)
    assert layer_states(t, mu_s, mu_d, law_h) == expected


def test_layer_states_accelerate_at_mu_max_or_without_a_law():
    law = JOP_GLASS_BEADS
    assert layer_states(law.mu_max, 0.3, 0.3, law) == ("accelerating", "accelerating")
    assert layer_states(0.5, 0.3, 0.3, None) == ("accelerating", "accelerating")
    assert layer_states(0.5, 0.6, 0.3, None) == ("static", "accelerating")


def test_layer_thresholds_without_thickness_law_are_the_laws_own():
    mu_s, mu_d, law_h = layer_thresholds(H, EXPONENTIAL_ILLUSTRATIVE)
    assert mu_s == mu_d == EXPONENTIAL_ILLUSTRATIVE.mu_min
    assert law_h == EXPONENTIAL_ILLUSTRATIVE


def test_layer_thresholds_follow_the_thickness_law():
    fp = ForterrePouliquen(20.9, 32.76, 2 * D, curve="stop", kappa=0.9)
    t1, t2 = math.tan(math.radians(20.9)), math.tan(math.radians(32.76))
    for model in ("arrest", "threshold"):
        mu_s, mu_d, law_h = layer_thresholds(H, JOP_GLASS_BEADS, fp, model)
        assert mu_d == pytest.approx(t1 + (t2 - t1) / (1.0 + H / (2 * D)), rel=1e-14)
        assert mu_s == pytest.approx(mu_d / 0.9, rel=1e-14)
        # "threshold": the law's threshold is mu_d(h); "arrest": the thick-layer tan theta_1
        assert law_h.mu_min == (mu_d if model == "threshold" else pytest.approx(t1, rel=1e-15))
        assert law_h.mu_max == JOP_GLASS_BEADS.mu_max
    with pytest.raises(ValueError, match="thickness_model"):
        layer_thresholds(H, JOP_GLASS_BEADS, fp, "layer")


def test_inertial_number_from_law_inverts_the_law():
    i = inertial_number_from_law(np.full(3, 0.5), JOP_GLASS_BEADS)
    np.testing.assert_allclose(JOP_GLASS_BEADS.mu(i), 0.5, rtol=1e-14)
    assert i.dtype == np.float64


@pytest.mark.parametrize("n_eff", [1.0, 4.0])
def test_shear_rate_inverts_the_quasi_local_inertial_number(n_eff):
    p = np.array([10.0, 100.0, 1000.0])
    i = np.array([0.01, 0.1, 0.5])
    gdot = shear_rate(i, p, MAT, n_eff)
    np.testing.assert_allclose(gdot, i / D * np.sqrt(p / (n_eff * MAT.rho_p)), rtol=1e-14)
    np.testing.assert_allclose(
        inertial_number(gdot, p, d=D, rho_p=MAT.rho_p, n_eff=n_eff), i, rtol=1e-14
    )


def bagnold(z, h, i, n_eff=1.0):
    """Bagnold's profile for uniform I and hydrostatic pressure, and its mean (SI)."""
    c = i / D * math.sqrt(MAT.phi * MAT.g * cosd(ALPHA) / n_eff)
    u = (2.0 / 3.0) * c * (h**1.5 - (h - z) ** 1.5)
    return u, 0.6 * (2.0 / 3.0) * c * h**1.5


@pytest.mark.parametrize("n_eff", [1.0, 2.5])
def test_product_rule_gives_bagnold_profile_on_a_coarse_grid(n_eff, rng):
    z = np.concatenate(([0.0], np.sort(rng.uniform(0.0, H, 5)), [H]))  # 7 uneven nodes
    p = pressure_profile(z, ALPHA, H, MAT, "hydrostatic")
    i = np.full(z.shape, 0.2)
    u, u_mean = velocity_profile(z, p, i, MAT, n_eff, "product")
    u_exact, mean_exact = bagnold(z, H, 0.2, n_eff)
    np.testing.assert_allclose(u, u_exact, rtol=1e-13, atol=1e-15)
    assert u_mean == pytest.approx(mean_exact, rel=1e-13)
    assert u_mean == pytest.approx(0.6 * u[-1], rel=1e-13)  # Bagnold: mean = 3/5 surface


def test_trapezoid_rule_is_only_approximate_on_the_same_grid():
    z = np.linspace(0.0, H, 7)
    p = pressure_profile(z, ALPHA, H, MAT, "hydrostatic")
    u, u_mean = velocity_profile(z, p, np.full(z.shape, 0.2), MAT, 1.0, "trapezoid")
    u_exact, mean_exact = bagnold(z, H, 0.2)
    assert u[0] == 0.0
    assert abs(u[-1] / u_exact[-1] - 1.0) > 1e-3  # first order at the hydrostatic surface
    assert u_mean == pytest.approx(mean_exact, rel=0.05)


def test_velocity_is_linear_in_a_uniform_pressure():
    # P uniform and I uniform: gamma_dot uniform, u = gamma_dot z, mean = u_s / 2
    z = np.array([0.0, 0.1, 0.4, 1.0])
    p = np.full(z.shape, 50.0)
    i = np.full(z.shape, 0.3)
    u, u_mean = velocity_profile(z, p, i, MAT, 1.0)
    gdot = shear_rate(i, p, MAT, 1.0)[0]
    np.testing.assert_allclose(u, gdot * z, rtol=1e-14)
    assert u_mean == pytest.approx(0.5 * gdot, rel=1e-14)


def test_product_rule_is_exact_for_i_linear_in_z_at_uniform_pressure():
    # the cell mean of a linear I is exact: u = (sqrt(P) / (d sqrt(rho_p))) (i0 z + k z^2 / 2)
    z = np.array([0.0, 0.2, 0.5, 0.6, 1.0])
    p = np.full(z.shape, 80.0)
    i0, k = 0.1, 0.4
    u, u_mean = velocity_profile(z, p, i0 + k * z, MAT, 1.0)
    c = math.sqrt(80.0 / MAT.rho_p) / D
    np.testing.assert_allclose(u, c * (i0 * z + 0.5 * k * z**2), rtol=1e-14)
    # the mean is second order: the cell's double integral takes the mean I, an
    # excess of c k dz^3 / 12 per cell over the exact c (i0 / 2 + k / 6)
    excess = c * k * np.sum(np.diff(z) ** 3) / 12.0
    assert u_mean == pytest.approx(c * (i0 / 2 + k / 6) + excess, rel=1e-13)


def test_froude_number_of_bagnold_flow():
    # Fr = (2/5) I sqrt(phi / N) h / d for the hydrostatic (Bagnold) profile
    _, u_mean = bagnold(np.array([H]), H, 0.2)
    fr = froude_number(u_mean, H, ALPHA, MAT)
    assert fr == pytest.approx(0.4 * 0.2 * math.sqrt(MAT.phi) * H / D, rel=1e-14)


def test_driver_uses_the_steps():
    r = solve_incline(ALPHA, H, JOP_GLASS_BEADS, MAT, pressure="hydrostatic", n_points=9)
    np.testing.assert_array_equal(r.P, pressure_profile(r.z, ALPHA, H, MAT, "hydrostatic"))
    assert r.froude == froude_number(r.u_mean, H, ALPHA, MAT)
    u_exact, mean_exact = bagnold(r.z, H, r.i_flow)
    np.testing.assert_allclose(r.u, u_exact, rtol=1e-12, atol=1e-15)
    assert r.u_mean == pytest.approx(mean_exact, rel=1e-12)
