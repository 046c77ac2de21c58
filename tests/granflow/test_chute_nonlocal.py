"""The LAMMPS chute flows against a uniform and a local threshold (issue 14).

Recomputes the comparison of docs/continuum.md (docs/make_dem_nonlocal.py prints it).
The tolerances come from the data: the DEM's own change of profile shape between its
two runs (21 and 25 deg) and the uncertainty of the predicted surface velocity from the
scatter of the DEM's bulk mu."""

from __future__ import annotations

from pathlib import Path

import pytest

from continuum.laws.nonlocal_threshold import CalibratedThreshold
from granflow.io.chute_data import (
    compare_chute_threshold,
    fit_decay_length,
    load_chute_dem,
    surface_velocity_error,
)

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def dem():
    d = load_chute_dem(
        ROOT / "cases" / "data" / "lammps_chute_mu_I_bulk.csv", ROOT / "tests" / "data" / "lammps"
    )
    return d.law, d.profiles, d.stop_curve, d.shape_spread


@pytest.mark.parametrize("alpha", [21, 25])
def test_uniform_threshold_fits_the_dem_shape_and_surface_velocity(dem, alpha):
    """The fitted law with a uniform threshold: shape closer to the DEM than the DEM's two
    runs are to each other, u_s within 4 standard errors of the bulk mu scatter."""
    law, profiles, _, spread = dem
    p = profiles[alpha]
    c = compare_chute_threshold(p, law)
    assert c.state == "flowing"
    assert c.z_static == 0.0
    assert c.shape_rms < spread
    assert abs(c.u_surface_model / c.u_surface_dem - 1.0) < 4.0 * surface_velocity_error(p, law)


def test_derived_local_threshold_misses_the_dem_near_arrest(dem):
    """The local threshold calibrated on the derived stop curve puts 21 deg (h = 1.35
    h_stop) on a static base of h_stop(21 deg): u_s is 10 times too low and the shape
    is off by more than 5 times the DEM's own spread; at 25 deg (20 h_stop) u_s is
    still low by far more than its uncertainty."""
    law, profiles, fp, spread = dem
    thr = CalibratedThreshold(fp)
    c21 = compare_chute_threshold(profiles[21], law, thr)
    assert c21.z_static == pytest.approx(float(fp.h_stop(21.0)), rel=1e-9)
    assert c21.shape_rms > 5.0 * spread
    err21 = surface_velocity_error(profiles[21], law)
    assert c21.u_surface_model / c21.u_surface_dem < 1.0 - 10.0 * err21
    c25 = compare_chute_threshold(profiles[25], law, thr)
    err25 = surface_velocity_error(profiles[25], law)
    assert c25.u_surface_model / c25.u_surface_dem < 1.0 - 10.0 * err25
    assert c25.shape_rms > compare_chute_threshold(profiles[25], law).shape_rms


def test_fitted_decay_length_is_a_fraction_of_a_grain(dem):
    """Fitted to both profiles, the exponential base threshold shrinks below half a grain:
    the DEM shows no thick strengthened base layer, and the fit is no better than the
    uniform threshold by more than the DEM's spread."""
    law, profiles, _, spread = dem
    lam, misfit = fit_decay_length(list(profiles.values()), law)
    assert 0.0 <= lam < 0.5
    uniform = sum(
        (c.u_surface_model / c.u_surface_dem - 1.0) ** 2 + c.shape_rms**2
        for c in (compare_chute_threshold(p, law) for p in profiles.values())
    )
    assert misfit <= uniform + 1e-12
    assert uniform - misfit < spread**2


@pytest.mark.parametrize("alpha", [21, 25])
def test_arrest_thickness_model_flows_as_the_uniform_law_above_h_stop(dem, alpha):
    """The derived stop curve as a thickness law: both DEM layers are thicker than its
    h_stop (1.35 and 20 h_stop), so the default "arrest" model gives the uniform law's
    profile exactly (its threshold tan theta_1 = mu_d of the fitted law), inside the DEM's
    tolerances; the layer-wide "threshold" model slows the 21 deg layer by far more than
    the u_s uncertainty."""
    law, profiles, fp, spread = dem
    p = profiles[alpha]
    assert p.h > float(fp.h_stop(float(alpha)))
    uniform = compare_chute_threshold(p, law)
    arrest = compare_chute_threshold(p, law, thickness=fp)
    assert arrest.u_surface_model == pytest.approx(uniform.u_surface_model, rel=1e-12)
    assert arrest.shape_rms == pytest.approx(uniform.shape_rms, rel=1e-9)
    assert arrest.shape_rms < spread
    err = surface_velocity_error(p, law)
    assert abs(arrest.u_surface_model / arrest.u_surface_dem - 1.0) < 4.0 * err
    layer = compare_chute_threshold(p, law, thickness=fp, thickness_model="threshold")
    if alpha == 21:
        assert layer.u_surface_model / layer.u_surface_dem < 1.0 - 10.0 * err
