"""Plane shear with a local threshold mu_d(z) (issue 14): limits, symmetry, quadrature."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad

from continuum.flows.shear import solve_shear
from continuum.laws.nonlocal_threshold import ExponentialThreshold, local_inertial_number
from continuum.material import EXPONENTIAL_ILLUSTRATIVE, JOP_GLASS_BEADS, Material

M = Material()
GAP = 40 * M.d
Z = np.linspace(0.0, GAP, 81)  # symmetric about the mid-gap


# eq. (6) is flat to rounding at the small I of V = 0.05 m/s (exp(-I_d / I) ~ 1e-21), so it
# is sheared faster: I ~ 0.1
V_OF = {id(JOP_GLASS_BEADS): 0.05, id(EXPONENTIAL_ILLUSTRATIVE): 0.8}


def _profile(law, decay_in_d, boundaries="walls", dmu=0.2):
    return ExponentialThreshold.from_diameters(law.mu_min, dmu, decay_in_d, M.d, 1.0, boundaries)


@pytest.mark.parametrize("law", [JOP_GLASS_BEADS, EXPONENTIAL_ILLUSTRATIVE], ids=["jop", "exp"])
@pytest.mark.parametrize("boundaries", ["base", "walls"])
def test_zero_decay_length_is_todays_shear(law, boundaries):
    v = V_OF[id(law)]
    today = solve_shear(law, M, gap=GAP, p_wall=100.0, v_wall=v, z=Z)
    r = solve_shear(law, M, gap=GAP, p_wall=100.0, v_wall=v, z=Z,
                    threshold=_profile(law, 0.0, boundaries))  # fmt: skip
    assert r.status == "ok"
    assert r.tau == pytest.approx(today.tau, rel=1e-10)
    np.testing.assert_allclose(r.u, v * Z / GAP, rtol=0.0, atol=1e-12 * v)


def test_walls_without_gravity_symmetric_with_static_layers():
    law = JOP_GLASS_BEADS
    r = solve_shear(law, M, gap=GAP, p_wall=100.0, v_wall=0.05, z=Z, threshold=_profile(law, 3.0))
    assert r.state == "flowing"
    assert r.velocity_residual < 1e-10
    # uniform stress, threshold symmetric about D/2: u(z) + u(D - z) = V
    np.testing.assert_allclose(r.u + r.u[::-1], 0.05, rtol=0.0, atol=1e-12 * 0.05)
    # below the lower interface the grains rest, above the upper one they ride with the wall
    mu_w = r.tau / 100.0
    zc = 3.0 * M.d * math.log(0.2 / (mu_w - law.mu_min))  # mu_d(zc) = tau / P_w
    assert r.z_yield == pytest.approx(zc, rel=1e-9)
    assert np.all(r.u[zc > Z] == 0.0)
    np.testing.assert_allclose(r.u[GAP - zc < Z], 0.05, rtol=1e-12)
    # the round trip: the stress-driven problem gives back V
    back = solve_shear(law, M, gap=GAP, p_wall=100.0, tau=r.tau, z=Z, threshold=_profile(law, 3.0))
    assert back.v_wall == pytest.approx(0.05, rel=1e-10)


@pytest.mark.parametrize("law", [JOP_GLASS_BEADS, EXPONENTIAL_ILLUSTRATIVE], ids=["jop", "exp"])
def test_gravity_wall_velocity_against_quad(law):
    prof = _profile(law, 2.0)
    p_w, rg = 100.0, M.rho * M.g
    today = solve_shear(law, M, gap=GAP, p_wall=p_w, v_wall=V_OF[id(law)], gravity=True, z=Z)
    tau = 1.2 * today.tau  # the local threshold needs more stress for the same V
    r = solve_shear(law, M, gap=GAP, p_wall=p_w, tau=tau, gravity=True, z=Z, threshold=prof)
    assert r.state == "flowing"

    def rate(x):
        p = p_w + rg * (GAP - x)
        i = float(local_inertial_number(law, tau / p, prof.mu_d(x, GAP)))
        return i * math.sqrt(p) / (M.d * math.sqrt(M.rho_p))

    v_ref = quad(rate, 0.0, GAP, points=[0.5 * GAP], epsabs=0.0, epsrel=1e-12, limit=400)[0]
    # eq. (6): I ~ 1 / ln(1 / (z - z_c)) at the interface, whose infinite slope costs both
    # quadratures accuracy (8.7e-7 apart, measured); the Jop law's I is linear there
    rel = 1e-7 if law is JOP_GLASS_BEADS else 1e-5
    assert r.v_wall == pytest.approx(v_ref, rel=rel)
    # u at the output heights against the same quadrature
    k = 60
    u_ref = quad(rate, 0.0, Z[k], points=[0.5 * GAP], epsabs=0.0, epsrel=1e-12, limit=400)[0]
    assert r.u[k] == pytest.approx(u_ref, rel=rel, abs=1e-12 * v_ref)


def test_unresolvable_velocity_is_reported():
    law = EXPONENTIAL_ILLUSTRATIVE
    r = solve_shear(law, M, gap=GAP, p_wall=100.0, v_wall=0.05, z=Z, threshold=_profile(law, 0.0))
    assert r.status == "not_converged"
    assert "not resolved" in r.message


def test_threshold_shear_bad_law():
    from continuum.laws.rheology import JopLaw

    class Other(JopLaw):
        pass

    prof = _profile(JOP_GLASS_BEADS, 1.0)
    r = solve_shear(Other(0.38, 0.64, 0.279), M, gap=GAP, p_wall=100.0, v_wall=0.05, z=Z,
                    threshold=prof)  # fmt: skip
    assert r.state == "flowing"  # a subclass of a supported law is supported
    with pytest.raises(ValueError, match="local threshold"):
        solve_shear(object(), M, gap=GAP, p_wall=100.0, tau=40.0, threshold=prof)  # type: ignore[arg-type]


def test_band_curve_with_a_threshold():
    """band_thickness_curve(threshold=...): a zero decay length gives today's curve; a
    threshold raised near the fixed wall ("base") can only thin the band, and every
    point reports its status."""
    from continuum.flows.shear import band_thickness_curve

    law = JOP_GLASS_BEADS
    x = [3.0, 10.0, 30.0]
    kw = {"gap": GAP, "v_wall": 0.05, "p_wall_over_rho_g_d": x}
    today = band_thickness_curve(law, M, **kw)
    zero = band_thickness_curve(law, M, **kw, threshold=_profile(law, 0.0, "base"))
    assert today.ok
    assert zero.ok
    assert zero.status == ("ok", "ok", "ok")
    np.testing.assert_allclose(zero.band_yield_over_d, today.band_yield_over_d, rtol=1e-8)
    # band_90 of the threshold path interpolates u linearly between the nodes of its
    # 400-cell grid (0.1 d): measured within 0.0019 d of today's
    np.testing.assert_allclose(zero.band_90_over_d, today.band_90_over_d, rtol=0, atol=0.01)
    np.testing.assert_allclose(zero.mu_wall, today.mu_wall, rtol=1e-10)
    strong = band_thickness_curve(law, M, **kw, threshold=_profile(law, 3.0, "base"))
    assert strong.ok
    assert np.all(strong.band_yield_over_d <= today.band_yield_over_d + 1e-12)
    assert np.all(strong.mu_wall >= today.mu_wall - 1e-12)
    assert strong.to_dict()["point_status"] == ["ok", "ok", "ok"]
    assert strong.to_dict()["status"] == "ok"
