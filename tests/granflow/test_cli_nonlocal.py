"""``granflow incline --nonlocal none|base|walls [--decay-length L]`` (issue 14)."""

from __future__ import annotations

import json
import math

import pytest

from continuum.flows.incline import solve_incline
from continuum.laws.nonlocal_threshold import CalibratedThreshold, ExponentialThreshold
from continuum.laws.thickness import ForterrePouliquen
from continuum.material import JOP_GLASS_BEADS, Material

CURVE = ["--theta-1", "20.9", "--theta-2", "32.76"]
BASE = ["incline", "--alpha", "25", "--h", "0.005"]


def run_json(capsys, argv):
    from granflow.cli import main

    assert main(argv) == 0
    return json.loads(capsys.readouterr().out)


@pytest.mark.parametrize("mode", ["base", "walls"])
def test_calibrated_profile_json_matches_api(mode, capsys):
    argv = [*BASE, *CURVE, "--thickness-l", "0.000825", "--nonlocal", mode, "--json"]
    out = run_json(capsys, argv)
    prof = CalibratedThreshold(ForterrePouliquen(20.9, 32.76, 0.000825), mode)
    r = solve_incline(25.0, 0.005, JOP_GLASS_BEADS, Material(), threshold=prof)
    assert out["nonlocal"] == mode
    assert out["decay_length"] is None
    assert out["z_interfaces"] == pytest.approx(list(r.z_interfaces), rel=1e-14)
    assert out["u_mean"] == pytest.approx(r.u_mean, rel=1e-14)
    assert out["froude"] == pytest.approx(r.froude, rel=1e-14)


def test_decay_length_in_grain_diameters(capsys):
    out = run_json(capsys, [*BASE, *CURVE, "--nonlocal", "base", "--decay-length", "3", "--json"])
    t1, t2 = (math.tan(math.radians(x)) for x in (20.9, 32.76))
    prof = ExponentialThreshold(t1, t2 - t1, 3 * 5e-4)
    r = solve_incline(25.0, 0.005, JOP_GLASS_BEADS, Material(), threshold=prof)
    assert out["decay_length"] == pytest.approx(1.5e-3, rel=1e-14)
    assert out["u_surface"] == pytest.approx(r.u_surface, rel=1e-14)
    assert out["z_interfaces"] == pytest.approx(list(r.z_interfaces), rel=1e-14)


def test_none_is_todays_json(capsys):
    a = run_json(capsys, [*BASE, "--json"])
    b = run_json(capsys, [*BASE, "--nonlocal", "none", "--json"])
    assert a == b
    assert a["nonlocal"] == "none"
    assert a["z_interfaces"] == []


@pytest.mark.parametrize(
    ("extra", "word"),
    [
        (["--nonlocal", "base", *CURVE, "--decay-length", "-1"], "--decay-length"),
        (["--nonlocal", "base", *CURVE, "--decay-length", "nan"], "--decay-length"),
        (["--decay-length", "2"], "--decay-length"),
        (["--nonlocal", "base"], "--nonlocal"),
        (["--nonlocal", "walls", "--decay-length", "2"], "--theta-1"),
        (["--nonlocal", "top"], "--nonlocal"),
    ],
)
def test_errors_one_line_status_2(extra, word, capsys):
    from granflow.cli import main

    try:
        status = main([*BASE, *extra])
    except SystemExit as exc:  # argparse errors (a bad choice)
        status = exc.code
    assert status == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err
    assert word in err
    assert "Traceback" not in err


def test_hstop_nonlocal_flow_rule_matches_api(capsys):
    import numpy as np

    from continuum.flows.incline import flow_rule

    argv = ["hstop", *CURVE, "--decay-length", "3", "--nonlocal", "base"]
    out = run_json(capsys, [*argv, "--rule-alphas", "25", "--rule-ratios", "2,20", "--json"])
    t1, t2 = (math.tan(math.radians(x)) for x in (20.9, 32.76))
    prof = ExponentialThreshold(t1, t2 - t1, 3 * 5e-4)
    hs = float(prof.h_stop(25.0))
    fr = flow_rule(
        [25.0], hs * np.array([2.0, 20.0]), JOP_GLASS_BEADS, None, Material(), threshold=prof
    )
    assert out["nonlocal"] == "base"
    assert out["flow_rule"]["froude"][0] == pytest.approx(fr.froude[0].tolist(), rel=1e-12)
    k = out["curves"]["alpha_deg"].index(25.0) if 25.0 in out["curves"]["alpha_deg"] else None
    alphas = np.asarray(out["curves"]["alpha_deg"])
    got = [np.inf if x is None else x for x in out["curves"]["h_stop"]]
    np.testing.assert_allclose(got, prof.h_stop(alphas), rtol=1e-12)
    assert k is None or got[k] == pytest.approx(hs)


def test_incline_transient_nonlocal_reaches_the_steady_local_profile(capsys):
    argv = ["incline-transient", "--alpha", "25", "--h", "0.0052", *CURVE]
    argv += ["--thickness-l", "0.000825", "--nonlocal", "base", "--cells", "40"]
    out = run_json(capsys, [*argv, "--quiet", "--json"])
    assert out["status"] == "steady"
    assert out["nonlocal"] == "base"
    assert "l2_error_vs_closed_form" not in out
    assert out["l2_error_vs_steady"] < 1e-3  # 2.4e-4 measured on 40 cells
    # the layer-wide model's run has no such key, and the closed form's instead
    plain = run_json(capsys, ["incline-transient", "--alpha", "25", "--h", "0.0052",
                              "--cells", "20", "--quiet", "--json"])  # fmt: skip
    assert plain["nonlocal"] == "none"
    assert "l2_error_vs_steady" not in plain


def test_shear_nonlocal_json_matches_api(capsys):
    from continuum.flows.shear import solve_shear

    argv = ["shear", "--gap", "0.02", "--v-wall", "0.05", "--p-wall", "100", "--nonlocal"]
    out = run_json(capsys, [*argv, "walls", "--decay-length", "3", *CURVE, "--json"])
    t1, t2 = (math.tan(math.radians(x)) for x in (20.9, 32.76))
    prof = ExponentialThreshold(t1, t2 - t1, 3 * 5e-4, boundaries="walls")
    r = solve_shear(JOP_GLASS_BEADS, Material(), gap=0.02, p_wall=100.0, v_wall=0.05,
                    threshold=prof)  # fmt: skip
    assert out["nonlocal"] == "walls"
    assert out["tau"] == pytest.approx(r.tau, rel=1e-12)
    assert out["z_yield"] == pytest.approx(r.z_yield, rel=1e-12)
    plain = run_json(capsys, [*argv, "none", "--json"])
    assert plain["nonlocal"] == "none"
    assert plain["tau"] < out["tau"]  # a higher threshold at the walls needs more stress


def test_shear_band_sweep_with_a_local_threshold(capsys):
    """--band-sweep with --nonlocal: each point is solve_shear with the profile (gravity)."""
    from continuum.flows.shear import solve_shear

    t1, t2 = math.tan(math.radians(20.9)), math.tan(math.radians(32.76))
    argv = ["shear", "--gap", "0.02", "--v-wall", "0.05", "--p-wall", "100", "--nonlocal"]
    argv += ["base", "--decay-length", "3", "--theta-1", "20.9", "--theta-2", "32.76"]
    out = run_json(capsys, [*argv, "--band-sweep", "10,100", "--json"])
    band = out["band_sweep"]
    assert band["point_status"] == ["ok", "ok"]
    assert band["status"] == "ok"
    prof = ExponentialThreshold(t1, t2 - t1, 3 * 5e-4)
    for x, by in zip((10.0, 100.0), band["band_yield_over_d"], strict=True):
        m = Material()
        r = solve_shear(JOP_GLASS_BEADS, m, gap=0.02, p_wall=x * m.rho * m.g * m.d,
                        v_wall=0.05, gravity=True, threshold=prof, z=[0.0, 0.02])  # fmt: skip
        assert by == pytest.approx(r.band_yield / m.d, rel=1e-12)


@pytest.mark.parametrize(
    ("extra", "word"),
    [
        (["--theta-1", "20.9"], "--nonlocal"),
        (["--nonlocal", "walls", "--decay-length", "3", *CURVE, "--band-sweep", "-1"], "band"),
    ],
)
def test_shear_nonlocal_errors(extra, word, capsys):
    from granflow.cli import main

    argv = ["shear", "--gap", "0.02", "--v-wall", "0.05", "--p-wall", "100", *extra]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err
    assert word in err
