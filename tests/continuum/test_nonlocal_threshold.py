"""Local threshold profiles mu_s(z), mu_d(z) (issue 14): criterion, limits, convergence."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad

from continuum.flows.incline import flow_rule, solve_incline
from continuum.laws.nonlocal_threshold import (
    CalibratedThreshold,
    ExponentialThreshold,
    local_inertial_number,
)
from continuum.laws.rheology import ExponentialLaw, JopLaw
from continuum.laws.thickness import (
    ForterrePouliquen,
    PouliquenExponential,
    TabulatedThickness,
)
from continuum.material import EXPONENTIAL_ILLUSTRATIVE, JOP_GLASS_BEADS, Material

MAT = Material()
D = MAT.d
T1, T2, L = 20.9, 32.76, 0.825e-3  # glass beads (issue 14)
FP = ForterrePouliquen(T1, T2, L)


def tand(x):
    return math.tan(math.radians(x))


def _exp_profile(decay_in_d, boundaries="base", kappa=1.0):
    # mu_d(inf) = tan theta_1 and mu_d(0) = tan theta_2, as the Forterre-Pouliquen curve
    return ExponentialThreshold.from_diameters(
        tand(T1) / kappa, (tand(T2) - tand(T1)) / kappa, decay_in_d, D, kappa, boundaries
    )


@pytest.mark.parametrize("law", [JOP_GLASS_BEADS, EXPONENTIAL_ILLUSTRATIVE], ids=["jop", "exp"])
def test_local_inverse_is_the_law_at_the_local_threshold(law, rng):
    mu = rng.uniform(law.mu_min, law.mu_max - 1e-3, 200)
    # thresholds from well below mu to above it, keeping mu below the local mu_max
    span = law.mu_max - law.mu_min
    thr = rng.uniform(np.maximum(0.5 * law.mu_min, mu - span + 1e-3), law.mu_max)
    got = local_inertial_number(law, mu, thr)
    want = []
    for m, th in zip(mu, thr, strict=True):
        if m <= th:
            want.append(0.0)
            continue
        try:
            want.append(float(law.with_threshold(float(th)).inverse(m)))
        except ValueError:  # the Jop law refuses a threshold >= mu_2
            want.append(0.0)
    np.testing.assert_allclose(got, want, rtol=1e-13, atol=0.0)


def test_exponential_profile_gives_pouliquen_1999_stop_curve():
    # base: h_stop = lambda ln(kappa dmu / (tan a - kappa mu_inf)), Pouliquen's A = lambda / d
    kappa = 0.8
    prof = _exp_profile(3.0, "base", kappa)
    pq = PouliquenExponential.from_a(T1, T2, 3.0, D)
    alphas = np.linspace(21.5, 32.0, 12)
    np.testing.assert_allclose(prof.h_stop(alphas), pq.h_stop(alphas), rtol=1e-12)
    # start from rest: mu_s = mu_d / kappa, i.e. the stop curve at atan(kappa tan a)
    a_start = np.degrees(np.arctan(kappa * np.tan(np.radians(alphas))))
    np.testing.assert_allclose(prof.h_start(alphas), pq.h_stop(a_start), rtol=1e-12)
    walls = _exp_profile(3.0, "walls", kappa)
    np.testing.assert_allclose(walls.h_stop(alphas), 2.0 * pq.h_stop(alphas), rtol=1e-12)
    assert prof.h_stop(20.0) == np.inf
    assert prof.h_stop(33.0) == 0.0


def _h_stop_by_criterion(prof, alpha, h_hi):
    """Bisection in h on 'some depth of a fine grid can flow' (independent of layer_mu_d)."""
    t = tand(alpha)

    def flows(h):
        z = np.linspace(0.0, h, 4001)
        return bool(np.any(prof.mu_d(z, h) < t))

    lo, hi = 0.0, h_hi
    assert flows(hi)
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if flows(mid) else (mid, hi)
    return 0.5 * (lo + hi)


TAB = TabulatedThickness(
    tuple(np.array([1.0, 2.0, 4.0, 8.0, 16.0, 32.0]) * D),
    (31.0, 28.5, 25.6, 23.4, 22.1, 21.4),
)


@pytest.mark.parametrize("curve", [FP, TAB], ids=["forterre_pouliquen", "tabulated"])
@pytest.mark.parametrize("boundaries", ["base", "walls"])
def test_calibrated_profile_reproduces_its_stop_curve(curve, boundaries):
    prof = CalibratedThreshold(curve, boundaries)
    alphas = [22.0, 24.0, 26.0, 28.0] if curve is FP else [21.8, 23.0, 25.0, 27.0]
    for a in alphas:
        want = float(curve.h_stop(a))
        got = _h_stop_by_criterion(prof, a, 4.0 * want + 10 * D)
        assert got == pytest.approx(want, rel=1e-2)  # the 1 % of the issue
        assert float(prof.h_stop(a)) == pytest.approx(want, rel=1e-12)


@pytest.mark.parametrize("boundaries", ["base", "walls"])
def test_flux_vanishes_exactly_where_no_depth_can_flow(boundaries):
    prof = CalibratedThreshold(FP, boundaries)
    alpha = 25.0
    hs = float(prof.h_stop(alpha))
    below = solve_incline(alpha, hs * (1 - 1e-3), JOP_GLASS_BEADS, MAT, threshold=prof)
    above = solve_incline(alpha, hs * (1 + 1e-3), JOP_GLASS_BEADS, MAT, threshold=prof)
    assert below.state == "static"
    assert below.flux == 0.0
    assert above.state == "flowing"
    assert above.flux > 0.0


@pytest.mark.parametrize("law", [JOP_GLASS_BEADS, EXPONENTIAL_ILLUSTRATIVE], ids=["jop", "exp"])
@pytest.mark.parametrize("pressure", ["modified", "hydrostatic"])
def test_zero_decay_length_is_todays_profile(law, pressure):
    alpha, h = 27.0, 20 * D
    base = solve_incline(alpha, h, law, MAT, pressure=pressure, n_points=101)
    for lam_over_h in (0.0, 1e-13):
        prof = ExponentialThreshold(law.mu_min, 0.2, lam_over_h * h)
        r = solve_incline(alpha, h, law, MAT, pressure=pressure, n_points=101, threshold=prof)
        assert r.state == "flowing"
        scale = base.u_surface
        assert np.max(np.abs(r.u - base.u)) <= 1e-12 * scale
        assert abs(r.u_mean - base.u_mean) <= 1e-12 * scale
        assert abs(r.u_surface - base.u_surface) <= 1e-12 * scale


def test_static_base_and_local_inertial_number():
    prof = CalibratedThreshold(FP)
    alpha = 25.0
    h = 3.0 * float(FP.h_stop(alpha))
    r = solve_incline(alpha, h, JOP_GLASS_BEADS, MAT, threshold=prof, n_points=301)
    (zc,) = r.z_interfaces
    assert zc == pytest.approx(float(FP.h_stop(alpha)), rel=1e-12)  # mu_d(z_c) = tan(alpha)
    static = r.z <= zc
    assert np.all(r.u[static] == 0.0)
    assert np.all(r.I[static] == 0.0)
    assert np.all(np.diff(r.u[~static]) > 0.0)
    # I(z) above the interface: the Jop law with threshold mu_d(z), in closed form
    t = tand(alpha)
    law = JOP_GLASS_BEADS
    want = law.i0 * (t - FP.mu_d(r.z[~static])) / (law.mu_2 - t)
    np.testing.assert_allclose(r.I[~static], want, rtol=1e-12)
    assert r.i_flow == pytest.approx(float(want[-1]), rel=1e-12)  # largest I at the surface


def _reference_u(z, prof, law, alpha, h, zc, pressure="modified"):
    mat = MAT
    s = mat.d if pressure == "modified" else 0.0
    c = math.cos(math.radians(alpha))
    t = tand(alpha)

    def gdot(x):
        p = mat.rho * mat.g * c * (h - x + s)
        i = float(local_inertial_number(law, t, prof.mu_d(x, h)))
        return i * math.sqrt(max(p, 0.0)) / (mat.d * math.sqrt(mat.rho_p))

    out = np.zeros_like(z)
    for k, zk in enumerate(z):
        if zk > zc:
            out[k] = quad(gdot, zc, zk, epsabs=0.0, epsrel=1e-12, limit=200)[0]
    return out


@pytest.mark.parametrize("profile", ["calibrated", "exponential"])
def test_grid_convergence_with_interface_inside_a_cell(profile):
    alpha = 25.0
    prof = CalibratedThreshold(FP) if profile == "calibrated" else _exp_profile(3.0)
    h = 2.5 * float(prof.h_stop(alpha))
    law = JOP_GLASS_BEADS
    zc = solve_incline(alpha, h, law, MAT, threshold=prof, n_points=3).z_interfaces[0]
    z_out = np.linspace(0.0, h, 9)
    ref = _reference_u(z_out, prof, law, alpha, h, zc)
    errs, ns = [], [24, 48, 96, 192]
    for n in ns:
        z = np.linspace(0.0, h, n + 1)
        k = np.searchsorted(z, zc)
        assert 0.05 < (zc - z[k - 1]) / (z[k] - z[k - 1]) < 0.95  # inside a cell
        r = solve_incline(alpha, h, law, MAT, threshold=prof, z=z)
        errs.append(np.max(np.abs(np.interp(z_out, z, r.u) - ref)) / ref[-1])
        # u at the output heights that are grid points; 9 divides every n
    order = -np.polyfit(np.log(ns), np.log(errs), 1)[0]
    assert 1.8 < order < 2.3, (errs, order)


def test_flow_rule_with_threshold_uses_its_own_h_stop():
    prof = _exp_profile(3.0)
    fr = flow_rule(
        [25.0],
        np.array([2.0]) * float(prof.h_stop(25.0)),
        JOP_GLASS_BEADS,
        None,
        MAT,
        threshold=prof,
        n_points=101,
    )
    assert fr.h_over_h_stop[0, 0] == pytest.approx(2.0, rel=1e-12)
    assert fr.state[0, 0] == "flowing"
    assert 0.0 < fr.froude[0, 0] < 0.136 * 2.0 * 2


def test_bad_inputs_name_the_parameter():
    with pytest.raises(ValueError, match="decay_length"):
        ExponentialThreshold(0.4, 0.2, -1.0)
    with pytest.raises(ValueError, match="kappa"):
        ExponentialThreshold(0.4, 0.2, 1e-3, kappa=0.0)
    with pytest.raises(ValueError, match="boundaries"):
        ExponentialThreshold(0.4, 0.2, 1e-3, boundaries="top")
    with pytest.raises(ValueError, match="curve"):
        CalibratedThreshold(JOP_GLASS_BEADS)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="exclusive"):
        solve_incline(25.0, 5e-3, JOP_GLASS_BEADS, MAT, thickness=FP, threshold=_exp_profile(3.0))


def test_walls_give_a_static_lid_riding_on_the_flow():
    prof = CalibratedThreshold(FP, "walls")
    alpha = 25.0
    h = 3.0 * float(prof.h_stop(alpha))
    r = solve_incline(alpha, h, JOP_GLASS_BEADS, MAT, threshold=prof, n_points=301)
    lo, mid, hi = r.z_interfaces
    assert mid == pytest.approx(0.5 * h)
    assert hi == pytest.approx(h - lo, rel=1e-12)
    lid = r.z >= hi
    assert np.all(r.gamma_dot[lid] == 0.0)
    np.testing.assert_allclose(r.u[lid], r.u_surface, rtol=1e-14)  # a rigid plug
    assert r.u_surface > 0.0
    # the laws of the module: JopLaw and ExponentialLaw are the vectorised ones
    assert isinstance(JOP_GLASS_BEADS, JopLaw)
    assert isinstance(EXPONENTIAL_ILLUSTRATIVE, ExponentialLaw)


def test_flow_rule_uniform_closed_form_and_local_threshold_slower():
    # uniform threshold tan theta_1, hydrostatic: Fr = (2/5) sqrt(phi) I_0 (L/d) h/h_stop^FP
    # at every slope, since I h_stop = I_0 L for the Jop law (Jop et al. 2005)
    alphas = np.array([22.0, 26.0, 30.0])
    ratios = np.array([1.5, 5.0, 20.0])
    h = FP.h_stop(alphas)[:, None] * ratios[None, :]
    uni = flow_rule(alphas, h, JOP_GLASS_BEADS, None, MAT, pressure="hydrostatic")
    beta = 0.4 * math.sqrt(MAT.phi) * JOP_GLASS_BEADS.i0 * L / D
    np.testing.assert_allclose(uni.froude, beta * ratios[None, :] * np.ones((3, 1)), rtol=1e-10)
    # a local threshold >= the uniform one at every depth can only slow the layer down
    loc = flow_rule(
        alphas,
        h,
        JOP_GLASS_BEADS,
        None,
        MAT,
        pressure="hydrostatic",
        threshold=CalibratedThreshold(FP),
        n_points=201,
    )
    np.testing.assert_allclose(loc.h_over_h_stop, np.ones((3, 1)) * ratios, rtol=1e-12)
    assert np.all(loc.froude > 0.0)
    assert np.all(loc.froude < uni.froude)


@pytest.mark.parametrize("boundaries", ["base", "walls"])
def test_start_criterion_and_hysteresis(boundaries):
    # stop curve with kappa = 0.8: mu_s = mu_d / kappa, so h_start > h_stop (bistable band)
    curve = ForterrePouliquen(T1, T2, L, curve="stop", kappa=0.8)
    prof = CalibratedThreshold(curve, boundaries)
    alpha = 27.0
    t = tand(alpha)

    def starts(h):
        z = np.linspace(0.0, h, 4001)
        return bool(np.any(prof.mu_s(z, h) < t))

    lo, hi = 0.0, 100 * D
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if starts(mid) else (mid, hi)
    h_start = float(curve.h_start(alpha))
    assert 0.5 * (lo + hi) == pytest.approx(h_start, rel=1e-2)
    h_stop = float(prof.h_stop(alpha))
    assert h_stop < h_start
    mid_band = solve_incline(alpha, 0.5 * (h_stop + h_start), JOP_GLASS_BEADS, MAT, threshold=prof)
    assert (mid_band.state_from_rest, mid_band.state_from_flow) == ("static", "flowing")
    assert mid_band.bistable
    thick = solve_incline(alpha, 1.01 * h_start, JOP_GLASS_BEADS, MAT, threshold=prof)
    assert thick.state_from_rest == "flowing"
