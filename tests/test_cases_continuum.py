"""The physics checks of the continuum cases can fail: each rejects a wrong result.

tests/test_cases.py runs every case at fast resolution and requires its check() to pass.
These tests feed the checks of bagnold_profile, hysteresis_hstop, plane_shear,
front_rigid and front_erodible results with one physical quantity made wrong (or a grid
too coarse for the claim), and require a failure that names it. About 10 s.
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from granflow import case_runner as cr

CASES_DIR = Path(__file__).resolve().parents[1] / "cases"


def _fast(name: str, **sets):
    case = cr.get_case(name, CASES_DIR)
    params = cr.resolve(case, fast=True, sets=sets or None)
    return case.module, case.module.run(params, True)


def test_bagnold_check_rejects_a_sheared_bagnold_surface_and_a_wrong_profile():
    mod, res = _fast("bagnold_profile")
    mod.check(res)
    rates = dict(res.surface_shear_rate, hydrostatic=1e-3)
    with pytest.raises(AssertionError, match="hydrostatic: surface shear rate"):
        mod.check(replace(res, surface_shear_rate=rates))
    errors = dict(res.closed_form_error, modified=1e-9)
    with pytest.raises(AssertionError, match="u_closed"):
        mod.check(replace(res, closed_form_error=errors))
    with pytest.raises(AssertionError, match="eps"):
        mod.check(replace(res, sweep_ratio=1.5 / res.sweep_h_over_d))  # the leading term only


def test_plane_shear_check_rejects_a_wrong_yield_height_and_a_shrinking_band():
    mod, res = _fast("plane_shear")
    mod.check(res)
    g0 = res.gravity[0]
    moved = replace(g0, z_yield=g0.z_yield + 0.01 * g0.material.d)
    with pytest.raises(AssertionError, match="z_y="):
        mod.check(replace(res, gravity=[moved, *res.gravity[1:]]))
    c0 = res.bands[0]
    flipped = replace(c0, band_yield_over_d=c0.band_yield_over_d[::-1].copy())
    with pytest.raises(AssertionError, match="not growing with P_w"):
        mod.check(replace(res, bands=[flipped, *res.bands[1:]]))


def test_hysteresis_check_rejects_an_arrest_above_mu_d_and_a_start_below_mu_s():
    mod, res = _fast("hysteresis_hstop")
    mod.check(res)
    a_s, a_d = mod.ramp_thresholds(res)
    start, arrest = res.ramp.events
    late = replace(arrest, alpha_deg=a_d + 0.2)
    with pytest.raises(AssertionError, match="arrest at"):
        mod.check(replace(res, ramp=replace(res.ramp, events=(start, late))))
    early = replace(start, alpha_deg=a_s - 0.2)
    with pytest.raises(AssertionError, match="start at"):
        mod.check(replace(res, ramp=replace(res.ramp, events=(early, arrest))))
    # a layer that flowed below h_stop would break the probe of the stop curve
    probes = [dict(p, state="flowing") if p["h_over_h_curve"] < 1 else p for p in res.probes]
    with pytest.raises(AssertionError, match="expected static"):
        mod.check(replace(res, probes=probes))


def test_front_rigid_check_fails_on_a_grid_too_coarse_for_the_speed_claim():
    # on 200 cells (dx = 1 d) the front runs 2.3 % fast: beyond the 2 % of the check
    mod, res = _fast("front_rigid", cells=[200])
    assert mod.speed_error(res.finest) > 0.02
    with pytest.raises(AssertionError, match="front speed off the wave speed"):
        mod.check(res)


def test_front_erodible_check_asserts_the_model_not_the_seed():
    mod, res = _fast("front_erodible")
    mod.check(res)
    fine = res.finest
    a_inf, a_d = mod.seed_slopes(fine)
    # the seed's slopes, put into the strong-entrainment run, fail the model's tip balance
    m = fine.measurement
    seed_like = replace(m, front_slope_deg=a_inf, interface_slope_deg=a_d + 0.5)
    with pytest.raises(AssertionError, match="tip balance"):
        mod.check(replace(res, runs=[replace(fine, measurement=seed_like)]))
    # and a weak-entrainment front away from atan(mu_inf) fails too
    wm = res.weak.measurement
    off = replace(wm, front_slope_deg=a_inf + 2.0)
    weak_off = replace(res.weak, measurement=off)
    with pytest.raises(AssertionError, match=r"front slope|atan mu_inf"):
        mod.check(replace(res, weak=weak_off))
    rec = mod.report(res)["results"]
    assert rec["seed_slopes_selected"] is False
    assert rec["front_minus_atan_mu_inf_deg"] > 5.0
    assert math.isfinite(rec["interface_minus_atan_mu_d_deg"])
    assert np.isfinite(rec["atan_mu_d_deg"])


def test_front_selection_check_rejects_an_unselected_front_and_a_selecting_control():
    mod, res = _fast("front_selection")
    mod.check(res)
    run = res.runs[0]
    a_inf, _ = mod.seed_slopes(run)
    w, cy = run.measurement.window, run.measurement.cycles
    # a front 2 deg above atan(mu_inf) is not selected, whether measured by its window
    # (no whole cycle) or by its cycles
    no_cycles = replace(cy, surge_times=(), mean_deg=math.nan)
    for meas in (
        replace(run.measurement, window=replace(w, front_mean_deg=a_inf + 2.0), cycles=no_cycles),
        replace(run.measurement, cycles=replace(cy, surge_times=(1.0, 2.0), mean_deg=a_inf + 2.0)),
    ):
        steep = replace(run, measurement=meas)
        with pytest.raises(AssertionError, match="vs atan mu_inf"):
            mod.check(replace(res, runs=[steep, *res.runs[1:]]))
    # a control (ejection off) that selects atan(mu_inf) would leave nothing to explain
    c = res.control
    cw = replace(c.measurement.window, front_mean_deg=a_inf + 1.0)
    with pytest.raises(AssertionError, match="control"):
        mod.check(replace(res, control=replace(c, measurement=replace(c.measurement, window=cw))))
    rec = mod.report(res)["results"]
    assert rec["control_front_slope_mean_deg"] > a_inf + 3.0
    assert len(rec["front_slope_mean_deg"]) == len(res.params["angles_deg"])


def test_thin_layers_check_rejects_a_moving_base_and_profiles_leaving_bagnold():
    mod, res = _fast("thin_layers")
    mod.check(res)
    with pytest.raises(AssertionError, match="distance to Bagnold"):
        mod.check(replace(res, bagnold_rms=res.bagnold_rms[::-1].copy()))
    r0 = res.profiles[0]
    moved = replace(r0, z_interfaces=(1.01 * r0.z_interfaces[0],))
    with pytest.raises(AssertionError, match="interfaces"):
        mod.check(replace(res, profiles=[moved, *res.profiles[1:]]))
    fr = dict(res.froude, arrest=1.01 * res.froude["arrest"])
    with pytest.raises(AssertionError, match="arrest-model Fr"):
        mod.check(replace(res, froude=fr))
    with pytest.raises(AssertionError, match=r"0\.99, 1\.01 h_stop"):
        mod.check(replace(res, froude_around_stop=(1e-3, res.froude_around_stop[1])))
    fr = dict(res.froude, local=res.froude["arrest"] * 1.001)
    with pytest.raises(AssertionError, match="local < layer-wide"):
        mod.check(replace(res, froude=fr))
