"""Continuum steady incline against the LAMMPS chute-flow profiles (soft-sphere DEM).

Not an exact solution: the checks bound the agreement measured in docs/continuum.md."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from continuum.material import JOP_GLASS_BEADS
from granflow.io.chute_data import compare_chute, load_chute_profile

DATA = Path(__file__).resolve().parents[1] / "data" / "lammps"


@pytest.fixture(scope="module")
def profiles():
    return {a: load_chute_profile(DATA / f"profile_theta{a}.csv") for a in (21, 25)}


def test_loader_reads_header(profiles):
    p = profiles[25]
    assert p.alpha_deg == 25.0
    assert p.h == pytest.approx(21.5)
    assert p.zeta.size == p.u.size > 40
    assert np.all(np.diff(p.zeta) > 0)


@pytest.mark.parametrize("alpha", [21, 25])
@pytest.mark.parametrize("pressure", ["modified", "hydrostatic"])
def test_one_parameter_fit_recovers_dem_inertial_number(profiles, alpha, pressure):
    """Fitting I (and a base slip) to the DEM velocity profile gives back the DEM's own
    stress-based I within 6 %, with an rms misfit below 2 % of the surface velocity."""
    c = compare_chute(profiles[alpha], JOP_GLASS_BEADS, pressure=pressure)
    assert c.i_fit == pytest.approx(c.i_dem, rel=0.06)
    assert c.rms_fit < 0.02 * c.u_dem[-1]
    assert 0.0 < c.slip_fit < 0.1 * c.u_dem[-1]


def test_glass_bead_law_is_less_mobile_than_this_dem(profiles):
    """The Jop glass-bead law predicts I = 0.133 at 25 deg; the DEM flows at I ~ 0.2:
    the DEM grains (friction 0.5, soft contacts) are not glass beads."""
    c = compare_chute(profiles[25], JOP_GLASS_BEADS)
    assert c.i_law == pytest.approx(float(JOP_GLASS_BEADS.inverse(np.tan(np.radians(25.0)))))
    assert c.i_law < 0.8 * c.i_dem
    assert c.u_law[-1] < 0.8 * c.u_dem[-1]


def test_modified_pressure_fit_matches_dem_i_at_25deg(profiles):
    """At 25 deg the modified-pressure fit gives the DEM's I to 1 %, the hydrostatic one
    overestimates it by about 5 % (measured: 0.1965 and 0.206 against 0.197)."""
    mod = compare_chute(profiles[25], JOP_GLASS_BEADS, pressure="modified")
    hyd = compare_chute(profiles[25], JOP_GLASS_BEADS, pressure="hydrostatic")
    assert abs(mod.i_fit / mod.i_dem - 1) < 0.01
    assert hyd.i_fit / hyd.i_dem - 1 > 0.03


@pytest.mark.parametrize("alpha", [21, 25])
def test_surface_shear_rate_is_finite_in_the_dem(profiles, alpha):
    """The seed's point: the shear rate does not vanish at the free surface. Relative to
    z = 5 d, the DEM keeps more surface shear than the modified pressure gives (0.40 and
    0.75 against 0.31 and 0.32), and the hydrostatic profile gives least (0.21, 0.22)."""
    z_top, dem, mod, hyd = profiles[alpha].surface_shear_ratio(5.0)
    assert z_top > profiles[alpha].h - 2.0
    assert dem > mod > hyd > 0.0
