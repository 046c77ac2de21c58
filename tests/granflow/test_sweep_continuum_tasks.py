"""Sweeps of continuum.shear and continuum.front: physics against closed forms, failures recorded.

Every sweep goes through run_sweep (workers=0) and is read back with open_sweep, as a
user would. Closed forms are written out here, not taken from the library.
"""

import math
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import simpson

from continuum.fronts.model import ILLUSTRATIVE
from continuum.material import GLASS_BEADS, JOP_GLASS_BEADS
from granflow.sweep.grid import load_sweep, parse_sweep
from granflow.sweep.runner import run_sweep
from granflow.sweep.store import open_sweep

EXAMPLES = Path(__file__).resolve().parents[2] / "docs" / "sweep_examples"
LAW, MAT = JOP_GLASS_BEADS, GLASS_BEADS
RHO_G_D = MAT.phi * MAT.rho_p * MAT.g * MAT.d  # bulk weight of one grain layer (Pa)


def _sweep(tmp_path, name, computation, fixed, axes):
    spec = parse_sweep({"computation": computation, "fixed": fixed, "axes": axes})
    summary = run_sweep(spec, tmp_path / f"{name}.sweep", workers=0, netcdf=False)
    return summary, open_sweep(tmp_path / f"{name}.sweep")


def _jop_mu(i):
    return LAW.mu_s + (LAW.mu_2 - LAW.mu_s) * i / (LAW.i0 + i)


def _jop_inverse(mu):
    return LAW.i0 * (mu - LAW.mu_s) / (LAW.mu_2 - mu)


# --- continuum.shear -----------------------------------------------------------------


def test_shear_without_gravity_is_the_closed_form(tmp_path):
    """Uniform P: linear profile over the gap, tau = mu(I) P_w, I = (V/D) d sqrt(rho_p/P_w)."""
    gap = 0.02
    v = [0.01, 0.05, 0.2]
    p = [50.0, 500.0]
    summary, ds = _sweep(
        tmp_path, "shear0", "continuum.shear", {"gap": gap}, {"v_wall": v, "p_wall": p}
    )
    assert (summary.points, summary.ok) == (6, 6)
    for vw in v:
        for pw in p:
            o = ds.sel(v_wall=vw, p_wall=pw)
            assert str(o.state.values) == "flowing"
            i = vw / gap * MAT.d * math.sqrt(MAT.rho_p / pw)
            assert float(o.I_wall) == pytest.approx(i, rel=1e-13)
            assert float(o.mu_wall) == pytest.approx(_jop_mu(i), rel=1e-13)
            assert float(o.shear_stress) == pytest.approx(_jop_mu(i) * pw, rel=1e-13)
            # the band spans the gap; 90 % of the shear in 0.9 D (linear profile)
            assert float(o.band_yield) == pytest.approx(gap, rel=1e-14)
            assert float(o.band_90) == pytest.approx(0.9 * gap, rel=1e-14)
            assert float(o.band_yield_over_d) == pytest.approx(gap / MAT.d, rel=1e-14)
    # faster walls, higher friction at fixed P_w
    assert np.all(np.diff(ds.mu_wall.sel(p_wall=50.0).values) > 0)

    # driven by the stress instead: V = D (I(mu)/d) sqrt(P_w/rho_p), and below mu_s at rest
    mus = [0.9 * LAW.mu_s, 0.45, 0.55]
    summary, ds = _sweep(
        tmp_path,
        "shear_tau",
        "continuum.shear",
        {"gap": gap, "p_wall": 100.0},
        {"tau": [100.0 * m for m in mus]},
    )
    assert summary.ok == 3
    st = ds.state.values
    assert st[0] == "static"
    assert float(ds.wall_velocity.values[0]) == 0.0
    assert float(ds.band_yield.values[0]) == 0.0
    for k in (1, 2):
        assert st[k] == "flowing"
        v_cf = gap * _jop_inverse(mus[k]) / MAT.d * math.sqrt(100.0 / MAT.rho_p)
        assert float(ds.wall_velocity.values[k]) == pytest.approx(v_cf, rel=1e-12)


def test_shear_with_gravity_localises_and_the_band_grows_with_p_wall(tmp_path):
    """P = P_w + rho g (D - z): band at the moving wall, thicker under more confinement."""
    gap = 0.02  # 40 d
    pw = [RHO_G_D * x for x in (10.0, 30.0, 100.0, 300.0)]  # I_wall < 0.25: dense flow
    summary, ds = _sweep(
        tmp_path,
        "shear_g",
        "continuum.shear",
        {"gap": gap, "v_wall": 0.05, "gravity": "on"},
        {"p_wall": pw},
    )
    assert (summary.points, summary.ok) == (4, 4)
    by, b9 = ds.band_yield.values, ds.band_90.values
    assert np.all(np.diff(by) > 0)
    assert np.all(np.diff(b9) > 0)
    assert np.all(b9 < by)
    assert np.all(by < gap)  # localised: the grains at the fixed wall are at rest
    assert by[0] < 0.1 * gap  # 10 rho g d of confinement: a band of a few d in 40 d
    assert np.all(ds.I_wall.values < 0.25)
    # mu at the moving wall is above mu_s (flowing) and below mu_2 (steady)
    assert np.all((ds.mu_wall.values > LAW.mu_s) & (ds.mu_wall.values < LAW.mu_2))
    assert np.all(ds.velocity_residual.values < 1e-10)
    np.testing.assert_allclose(ds.p_wall_over_rho_g_d.values, [10, 30, 100, 300], rtol=1e-14)


def test_shear_with_gravity_against_an_independent_integral(tmp_path):
    """Stress driven: z_yield closed form, V by Simpson; driven at that V, tau comes back."""
    gap, p_w, tau = 0.02, 100.0, 40.0
    summary, ds = _sweep(
        tmp_path,
        "shear_gi",
        "continuum.shear",
        {"gap": gap, "p_wall": p_w, "gravity": "on"},
        {"tau": [tau]},
    )
    assert summary.ok == 1
    o = ds.isel(tau=0)
    rho_g = MAT.phi * MAT.rho_p * MAT.g
    band_cf = (tau / LAW.mu_s - p_w) / rho_g  # depth where tau / P(z) = mu_s
    assert float(o.band_yield) == pytest.approx(band_cf, rel=1e-12)
    # V = int gamma_dot dz over the band, gamma_dot = (I(mu)/d) sqrt(P/rho_p)
    depth = np.linspace(0.0, band_cf, 20001)  # below the moving wall
    pz = p_w + rho_g * depth
    gdot = _jop_inverse(tau / pz) / MAT.d * np.sqrt(pz / MAT.rho_p)
    v_cf = simpson(gdot, x=depth)
    assert float(o.wall_velocity) == pytest.approx(v_cf, rel=1e-8)
    assert float(o.I_wall) == pytest.approx(_jop_inverse(tau / p_w), rel=1e-12)

    summary, ds = _sweep(
        tmp_path,
        "shear_gv",
        "continuum.shear",
        {"gap": gap, "p_wall": p_w, "gravity": "on"},
        {"v_wall": [float(o.wall_velocity)]},
    )
    assert summary.ok == 1
    assert float(ds.shear_stress.values[0]) == pytest.approx(tau, rel=1e-10)
    assert int(ds.iterations.values[0]) > 0


def test_shear_bad_points_are_recorded_with_the_parameter_named(tmp_path):
    summary, ds = _sweep(
        tmp_path,
        "shear_bad",
        "continuum.shear",
        {"p_wall": 100.0, "v_wall": 0.05},
        {"gap": [-0.01, 0.0, 0.02]},
    )
    assert (summary.points, summary.ok, summary.error) == (3, 1, 2)
    st, rs = ds.status.values, ds.reason.values
    assert list(st) == ["error", "error", "ok"]
    assert rs[0] == "ValueError: gap=-0.01 is out of range: gap must be finite and > 0 (m)"
    assert rs[1].startswith("ValueError: gap=0.0 is out of range")
    assert math.isnan(float(ds.shear_stress.values[0]))  # no value, and the status says why
    # both drives, or none, is an error naming them; tau >= mu_2 P_w is a result
    summary, ds = _sweep(
        tmp_path,
        "shear_drive",
        "continuum.shear",
        {"gap": 0.02, "p_wall": 100.0, "v_wall": 0.05},
        {"tau": [10.0, 80.0]},
    )
    assert summary.error == 2
    assert "exactly one of v_wall (m/s) and tau (Pa); got both" in ds.reason.values[0]
    summary, ds = _sweep(
        tmp_path, "shear_acc", "continuum.shear", {"gap": 0.02, "p_wall": 100.0}, {"tau": [80.0]}
    )
    assert summary.ok == 1
    assert str(ds.state.values[0]) == "accelerating"
    assert str(ds.solver_status.values[0]) == "no_steady_state"
    assert math.isnan(float(ds.wall_velocity.values[0]))
    assert "wall_velocity, I_wall and band_90 are NaN" in str(ds.reason.values[0])


def test_output_names_differ_from_parameter_names():
    """An output named like a parameter could not be stored when that parameter is swept."""
    from granflow.sweep.tasks import get_computation, run_point

    for name, params in (
        ("continuum.shear", {"gap": 0.02, "p_wall": 100.0, "v_wall": 0.05, "gravity": "on"}),
        ("continuum.front", {"cells": 40, "length": 40.0, "t_end": 5.0}),
    ):
        rec = run_point(name, params, 0, 0)
        assert rec["status"] == "ok", rec["reason"]
        assert not set(rec["outputs"]) & set(get_computation(name).names)


def test_shear_band_example_runs(tmp_path):
    spec = load_sweep(EXAMPLES / "shear_band.toml")
    summary = run_sweep(spec, tmp_path / "ex.sweep", workers=0, netcdf=False)
    assert summary.ok == summary.points == spec.size
    ds = open_sweep(tmp_path / "ex.sweep")
    for v in ds.v_wall.values:
        col = ds.sel(v_wall=v)
        assert np.all(np.diff(col.band_yield_over_d.values) > 0)


# --- continuum.front -----------------------------------------------------------------

GRAIN = ILLUSTRATIVE[(0.0, 0.0)]


def _uniform_speed(alpha_deg, h, phi=0.6):
    """Mean speed of the uniform layer: I from eq. (6) at mu = tan(alpha), times sqrt(phi
    cos alpha) G(h) with the modified-pressure shape function G (docs/fronts.md)."""
    t = math.tan(math.radians(alpha_deg))
    i = GRAIN["i_d"] / math.log(GRAIN["dmu"] / (t - GRAIN["mu_d"]))
    g = (2.0 / 3.0) * ((h + 1.0) ** 1.5 - 0.4 / h * ((h + 1.0) ** 2.5 - 1.0))
    return i * math.sqrt(phi * math.cos(math.radians(alpha_deg))) * g


def _slopes_flagged(ds):
    """A slope is NaN exactly when its status says it was not measured."""
    for name in ("front_slope", "interface_slope"):
        val = ds[f"{name}_deg"].values.ravel()
        stat = ds[f"{name}_status"].values.ravel()
        np.testing.assert_array_equal(np.isnan(val), stat != "measured")


def test_rigid_front_slope_is_atan_mu_inf_whatever_the_slope(tmp_path):
    """docs/fronts.md: the tip's stress ratio is mu_inf; the front moves at the uniform speed."""
    alphas = [14.0, math.degrees(math.atan(0.3)), 19.0]
    summary, ds = _sweep(tmp_path, "rigid", "continuum.front", {}, {"alpha_deg": alphas})
    assert (summary.points, summary.ok) == (3, 3)
    atan_inf = math.degrees(math.atan(GRAIN["mu_inf"]))
    assert np.allclose(ds.atan_mu_inf_deg.values, atan_inf, rtol=1e-14)
    # the measured slope is selected by mu_inf (26.54 deg), not by alpha (14 to 19 deg)
    assert np.all(np.abs(ds.front_slope_deg.values - atan_inf) < 1.0)
    c = [_uniform_speed(a, 2.0) for a in alphas]
    np.testing.assert_allclose(ds.wave_speed.values, c, rtol=1e-10)
    np.testing.assert_allclose(ds.front_speed.values, c, rtol=0.02)
    assert np.all(ds.mass_error.values < 1e-12)
    assert np.all(ds.shape_error.values < 0.05)
    assert list(ds.interface_slope_status.values) == ["no_interface: rigid incline"] * 3
    assert list(ds.measure_status.values) == ["partial"] * 3
    _slopes_flagged(ds)


def test_erodible_front_slopes_and_the_entrainment_drag(tmp_path):
    """Slow exchange: front at atan(mu_inf); fast: steeper, interface in (atan mu_d, alpha)."""
    alpha = math.degrees(math.atan(0.3))
    summary, ds = _sweep(
        tmp_path,
        "erodible",
        "continuum.front",
        {"scenario": "erodible"},
        {"erosion_speed": [0.05, 1.0]},
    )
    assert (summary.points, summary.ok) == (2, 2)
    atan_inf = math.degrees(math.atan(GRAIN["mu_inf"]))
    slow, fast = ds.sel(erosion_speed=0.05), ds.sel(erosion_speed=1.0)
    assert abs(float(slow.front_slope_deg) - atan_inf) < 1.0
    assert float(fast.front_slope_deg) > atan_inf + 3.0
    assert float(fast.front_speed) > float(slow.front_speed)
    assert str(fast.interface_slope_status.values) == "measured"
    atan_d = math.degrees(math.atan(GRAIN["mu_d"]))
    assert atan_d < float(fast.interface_slope_deg) < alpha
    assert np.all(ds.mass_error.values < 1e-12)
    assert (
        list(ds.wave_status.values)
        == ["none: the erodible scenario has no travelling-wave reference"] * 2
    )
    _slopes_flagged(ds)


def test_front_bad_points_are_recorded_with_the_parameter_named(tmp_path):
    summary, ds = _sweep(
        tmp_path,
        "front_bad",
        "continuum.front",
        {"scenario": "erodible", "trigger": "release", "bed": 5.0},
        {"release_depth": [6.0, -1.0]},
    )
    assert (summary.points, summary.error) == (2, 2)
    assert ds.reason.values[0] == (
        "ValueError: release_depth=6.0 is out of range: it must lie in (0, bed=5.0]"
    )
    summary, ds = _sweep(
        tmp_path, "front_stray", "continuum.front", {"bed": 5.0}, {"alpha_deg": [16.0, 30.0]}
    )
    assert summary.error == 2
    assert "['bed'] do not apply to scenario='rigid'" in ds.reason.values[0]
    summary, ds = _sweep(tmp_path, "front_steep", "continuum.front", {}, {"alpha_deg": [30.0]})
    assert summary.error == 1
    assert "alpha_deg=30.0 is out of range" in ds.reason.values[0]


def test_rigid_front_with_a_jop_law(tmp_path):
    """law='jop': the cap is mu_2, mu_s the law's, the wave speed the Jop uniform flow's."""
    alphas = [26.0, 28.0]
    fixed = {"law": "jop", "cells": 100, "length": 50.0, "t_end": 20.0}
    summary, ds = _sweep(tmp_path, "jop", "continuum.front", fixed, {"alpha_deg": alphas})
    assert (summary.points, summary.ok) == (2, 2)
    np.testing.assert_allclose(ds.used_mu_inf.values, LAW.mu_2, rtol=1e-14)
    np.testing.assert_allclose(ds.used_mu_s.values, LAW.mu_s, rtol=1e-14)
    for a in alphas:
        i = _jop_inverse(math.tan(math.radians(a)))
        g = (2.0 / 3.0) * (3.0**1.5 - 0.2 * (3.0**2.5 - 1.0))  # G(2), modified pressure
        u = i * math.sqrt(0.6 * math.cos(math.radians(a))) * g
        assert float(ds.sel(alpha_deg=a).wave_speed) == pytest.approx(u, rel=1e-10)
    assert np.all(ds.gas_mass.values == 0.0)


def test_front_law_and_three_layer_parameters_are_checked(tmp_path):
    cases = {
        "stray_law": ({"law": "jop"}, {"mu_d": [0.3]}, "['mu_d'] do not apply to law='jop'"),
        "stray_gas": ({}, {"mu_g": [0.3]}, "['mu_g'] need ejection='on'"),
        "rigid_gas": ({}, {"ejection": ["on"]}, "scenario='erodible' only"),
        "jop_gas": (
            {"scenario": "erodible", "law": "jop"},
            {"ejection": ["on"]},
            "needs mu_g and i_inf",
        ),
    }
    for name, (fixed, axes, text) in cases.items():
        summary, ds = _sweep(tmp_path, name, "continuum.front", fixed, axes)
        assert summary.error == 1, name
        assert text in ds.reason.values[0], name


def test_erodible_front_with_ejection_conserves_mass(tmp_path):
    """ejection='on': the gas layer carries ejected mass; mass over bed + dense + gas kept."""
    fixed = {"scenario": "erodible", "cells": 100, "length": 50.0, "t_end": 30.0}
    summary, ds = _sweep(tmp_path, "gas", "continuum.front", fixed, {"ejection": ["off", "on"]})
    assert (summary.points, summary.ok) == (2, 2)
    off, on = ds.sel(ejection="off"), ds.sel(ejection="on")
    assert float(off.ejected_mass) == 0.0 < float(on.ejected_mass)
    assert float(on.ejected_mass) >= float(on.landed_mass) >= 0.0
    # gas leaves through the outlet, never enters: what is aloft is at most ejected - landed
    # (the budget with the boundary fluxes is mass_error, below)
    gas_left = float(on.ejected_mass) - float(on.landed_mass)
    assert 0.0 < float(on.gas_mass) <= gas_left * (1 + 1e-12)
    assert np.all(ds.mass_error.values < 1e-12)
    assert np.all(ds.exchange_number.values > 0.0)


def test_erodible_front_erosion_bound_is_a_sweep_axis(tmp_path):
    """erosion_bound on/off: the bound limits what the layer entrains (less eroded bed)."""
    fixed = {"scenario": "erodible", "cells": 100, "length": 50.0, "t_end": 30.0}
    fixed["ejection"] = "on"
    summary, ds = _sweep(
        tmp_path, "bound", "continuum.front", fixed, {"erosion_bound": ["on", "off"]}
    )
    assert (summary.points, summary.ok) == (2, 2)
    on, off = ds.sel(erosion_bound="on"), ds.sel(erosion_bound="off")
    assert float(on.front_speed) < float(off.front_speed)
    assert np.all(ds.mass_error.values < 1e-12)
