"""Thickness laws mu_s(h), mu_d(h) and their inverses h_start(alpha), h_stop(alpha)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from continuum.laws.rheology import ExponentialLaw, JopLaw
from continuum.laws.thickness import (
    ForterrePouliquen,
    NoThickness,
    PouliquenExponential,
    TabulatedThickness,
    bind_thickness,
    law_at_thickness,
)
from continuum.material import Material

T1, T2, L = 20.9, 32.76, 1.0e-3


def tand(x):
    return np.tan(np.radians(x))


@pytest.mark.parametrize("cls", [ForterrePouliquen, PouliquenExponential])
@pytest.mark.parametrize("curve", ["stop", "start"])
def test_inverse_round_trip(cls, curve):
    law = cls(T1, T2, L, curve=curve, kappa=0.9)
    alpha = np.linspace(22.0, 31.0, 19)
    hs, hst = law.h_stop(alpha), law.h_start(alpha)
    ok_s, ok_t = np.isfinite(hs) & (hs > 0), np.isfinite(hst) & (hst > 0)
    assert ok_s.sum() > 5
    assert ok_t.sum() > 5
    np.testing.assert_allclose(law.mu_d(hs[ok_s]), tand(alpha[ok_s]), rtol=1e-13)
    np.testing.assert_allclose(law.mu_s(hst[ok_t]), tand(alpha[ok_t]), rtol=1e-13)
    # mu_d = kappa mu_s at every thickness, whichever curve was measured
    h = np.geomspace(1e-5, 1.0, 30)
    np.testing.assert_allclose(law.mu_d(h), 0.9 * law.mu_s(h), rtol=1e-14)


def test_forterre_pouliquen_closed_form_and_limits():
    law = ForterrePouliquen(T1, T2, L)
    t = tand(25.0)
    expected = L * (tand(T2) - t) / (t - tand(T1))
    assert float(law.h_stop(25.0)) == pytest.approx(expected, rel=1e-14)
    assert float(law.tan_theta(0.0)) == pytest.approx(tand(T2), rel=1e-14)
    assert float(law.tan_theta(1e9)) == pytest.approx(tand(T1), rel=1e-9)
    assert float(law.h_stop(T2 + 1.0)) == 0.0
    assert math.isinf(float(law.h_stop(T1 - 0.5)))
    assert math.isinf(float(law.h_stop(T1)))


def test_pouliquen_exponential_closed_form():
    d, a = 5e-4, 2.5
    law = PouliquenExponential.from_a(T1, T2, a, d)
    assert law.length == pytest.approx(a * d)
    t = tand(26.0)
    expected = a * d * math.log((tand(T2) - tand(T1)) / (t - tand(T1)))
    assert float(law.h_stop(26.0)) == pytest.approx(expected, rel=1e-13)


@pytest.mark.parametrize("cls", [ForterrePouliquen, PouliquenExponential])
def test_hysteresis_ordering(cls):
    """kappa < 1: a layer needs a steeper slope to start than to keep flowing."""
    for curve in ("stop", "start"):
        law = cls(T1, T2, L, curve=curve, kappa=0.92)
        alpha = np.linspace(23.0, 30.0, 8)
        hs, hst = law.h_stop(alpha), law.h_start(alpha)
        fin = np.isfinite(hst) & (hst > 0)
        assert np.all(hst[fin] > hs[fin])
        assert np.all(np.diff(hs) < 0)  # thinner deposits on steeper slopes


def test_tabulated_matches_smooth_curve_and_is_monotone(tmp_path):
    fp = ForterrePouliquen(T1, T2, L)
    h = np.geomspace(2e-4, 2e-2, 25)
    theta = np.degrees(np.arctan(fp.tan_theta(h)))
    tab = TabulatedThickness(tuple(h), tuple(theta))
    np.testing.assert_allclose(tab.tan_theta(h), fp.tan_theta(h), rtol=1e-14)  # nodes
    hf = np.geomspace(2e-4, 2e-2, 2001)
    assert np.all(np.diff(tab.tan_theta(hf)) < 0)  # PCHIP keeps monotonicity
    np.testing.assert_allclose(tab.tan_theta(hf), fp.tan_theta(hf), rtol=2e-3)
    alpha = np.linspace(22.5, 31.5, 40)
    hs = tab.h_stop(alpha)
    fin = np.isfinite(hs) & (hs > 0)
    np.testing.assert_allclose(tab.mu_d(hs[fin]), tand(alpha[fin]), rtol=1e-12)
    np.testing.assert_allclose(hs[fin], fp.h_stop(alpha[fin]), rtol=2e-2)
    # outside the data: constant extrapolation -> 0 (all flow) or inf (none flows)
    assert float(tab.h_stop(32.0)) == 0.0
    assert math.isinf(float(tab.h_stop(21.0)))
    # CSV round trip, unsorted rows and a comment line
    path = tmp_path / "hstop.csv"
    lines = ["# h_stop of glass beads", "h,theta_deg"]
    pairs = reversed(list(zip(h, theta, strict=True)))
    lines += [f"{float(hh)!r},{float(tt)!r}" for hh, tt in pairs]
    path.write_text("\n".join(lines) + "\n")
    tab2 = TabulatedThickness.from_csv(path)
    np.testing.assert_allclose(tab2.h_stop(alpha), hs, rtol=1e-14)


@settings(max_examples=40, deadline=None)
@given(st.floats(min_value=21.5, max_value=32.0), st.floats(min_value=0.5, max_value=1.0))
def test_round_trip_property(alpha, kappa):
    law = ForterrePouliquen(T1, T2, L, curve="stop", kappa=kappa)
    hs = float(law.h_stop(alpha))
    assert hs > 0
    assert float(law.mu_d(hs)) == pytest.approx(math.tan(math.radians(alpha)), rel=1e-12)


def test_no_thickness_binding_and_law_at_thickness():
    jop = JopLaw(float(tand(T1)), float(tand(T2)), 0.279)
    nt = bind_thickness(None, jop)
    assert float(nt.mu_d(0.01)) == pytest.approx(jop.mu_s)
    assert float(nt.h_stop(25.0)) == 0.0
    assert math.isinf(float(nt.h_stop(20.0)))
    nt9 = bind_thickness(NoThickness(kappa=0.9), jop)
    assert math.isinf(float(nt9.h_start(22.0)))  # 0.404 < mu_s = 0.382/0.9
    assert law_at_thickness(jop, None, 0.01) == jop
    fp = ForterrePouliquen(T1, T2, L)
    lj = law_at_thickness(jop, fp, 2e-3)
    assert lj.mu_s == pytest.approx(float(fp.mu_d(2e-3)))
    # a stop curve above the Jop law's mu_2 leaves no flowing branch
    steep = ForterrePouliquen(T1, 40.0, L)
    assert law_at_thickness(jop, steep, 1e-5) is None
    exp_law = ExponentialLaw(0.38, 0.26, 0.3)
    assert law_at_thickness(exp_law, steep, 1e-5).mu_d == pytest.approx(float(steep.mu_d(1e-5)))


@pytest.mark.parametrize(
    ("kwargs", "word"),
    [
        ({"theta_1_deg": 30.0, "theta_2_deg": 20.0, "length": L}, "theta_2_deg"),
        ({"theta_1_deg": 0.0, "theta_2_deg": 20.0, "length": L}, "theta_1_deg"),
        ({"theta_1_deg": 20.0, "theta_2_deg": 95.0, "length": L}, "theta_2_deg"),
        ({"theta_1_deg": 20.0, "theta_2_deg": 30.0, "length": -1.0}, "length"),
        ({"theta_1_deg": 20.0, "theta_2_deg": 30.0, "length": math.nan}, "length"),
        ({"theta_1_deg": 20.0, "theta_2_deg": 30.0, "length": L, "kappa": 0.0}, "kappa"),
        ({"theta_1_deg": 20.0, "theta_2_deg": 30.0, "length": L, "kappa": 1.2}, "kappa"),
        ({"theta_1_deg": 20.0, "theta_2_deg": 30.0, "length": L, "curve": "up"}, "curve"),
    ],
)
@pytest.mark.parametrize("cls", [ForterrePouliquen, PouliquenExponential])
def test_validation(cls, kwargs, word):
    with pytest.raises(ValueError, match=word):
        cls(**kwargs)


def test_validation_tabulated_and_inputs():
    with pytest.raises(ValueError, match="decrease"):
        TabulatedThickness((1e-3, 2e-3, 3e-3), (30.0, 31.0, 25.0))
    with pytest.raises(ValueError, match="increasing"):
        TabulatedThickness((1e-3, 1e-3), (30.0, 25.0))
    with pytest.raises(ValueError, match="same length"):
        TabulatedThickness((1e-3,), (30.0,))
    with pytest.raises(ValueError, match="theta_deg"):
        TabulatedThickness((1e-3, 2e-3), (95.0, 25.0))
    law = ForterrePouliquen(T1, T2, L)
    with pytest.raises(ValueError, match="alpha_deg"):
        law.h_stop(95.0)
    with pytest.raises(ValueError, match="alpha_deg"):
        law.h_stop(math.nan)
    with pytest.raises(ValueError, match="h must be"):
        law.mu_d(-1e-3)
    with pytest.raises(ValueError, match="bind"):
        NoThickness().mu_d(1e-3)
    with pytest.raises(ValueError, match="kappa"):
        NoThickness(kappa=-1)


def test_material_validation_and_bulk_density():
    m = Material()
    assert m.rho == pytest.approx(1500.0)
    assert m.velocity_scale == pytest.approx(math.sqrt(9.81 * 5e-4))
    for kw, word in [
        ({"d": 0.0}, "d="),
        ({"phi": 1.0}, "phi"),
        ({"g": -1}, "g="),
        ({"rho_p": math.inf}, "rho_p"),
        ({"d": "x"}, "real number"),
    ]:
        with pytest.raises(ValueError, match=word):
            Material(**kw)
    with pytest.raises(ValueError, match="unknown"):
        Material.from_dict({"d": 1e-3, "density": 3.0})
    assert Material.from_dict(m.as_dict()) == m
