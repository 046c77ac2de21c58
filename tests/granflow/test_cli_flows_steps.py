"""The named steps of ``granflow hstop`` and ``granflow shear`` (granflow/cli/flows.py), alone."""

from __future__ import annotations

import argparse
import math
from types import SimpleNamespace

import numpy as np
import pytest

from continuum.flows.incline import threshold_curves
from continuum.flows.shear import solve_shear
from granflow.cli import UsageError, build_parser
from granflow.cli import flows as fl
from granflow.cli.options import law_from_args, material_from_args, thickness_from_args

HSTOP = ["hstop", "--theta-1", "20.9", "--theta-2", "32.76", "--thickness-l", "1e-3"]
SHEAR = ["shear", "--gap", "0.02", "--p-wall", "100", "--n-points", "21"]


def parse(argv: list[str]) -> argparse.Namespace:
    return build_parser().parse_args(argv)


# --- hstop: the option checks -------------------------------------------------------------


def test_require_thickness_names_the_options():
    with pytest.raises(UsageError, match=r"hstop needs a thickness law \(--theta-1/"):
        fl.require_thickness(None)
    law = object()
    assert fl.require_thickness(law) is law  # type: ignore[arg-type]


def test_hstop_slopes_checks_n_alpha():
    with pytest.raises(UsageError) as exc:
        fl.hstop_slopes(15.0, 40.0, 1)
    assert str(exc.value) == "--n-alpha=1 is out of range: it must be >= 2"
    np.testing.assert_array_equal(fl.hstop_slopes(15.0, 40.0, 2), [15.0, 40.0])


@pytest.mark.parametrize("bad", [[1.0, -1.0], [0.0], [2.0, math.inf], [math.nan]])
def test_rule_ratios_must_be_finite_and_positive(bad):
    with pytest.raises(UsageError, match=r"^--rule-ratios must be finite and > 0$"):
        fl.rule_ratios(bad)


def test_rule_ratios_default_and_given():
    np.testing.assert_array_equal(fl.rule_ratios(None), np.geomspace(1.05, 30.0, 20))
    np.testing.assert_array_equal(
        fl.rule_ratios([]), np.geomspace(1.05, 30.0, 20)
    )  # `--rule-ratios ,`
    np.testing.assert_array_equal(fl.rule_ratios([2.0, 5.0]), [2.0, 5.0])


# --- hstop: the default slopes of the flow rule --------------------------------------------


def test_default_rule_slopes_keep_the_inner_eight_tenths_of_the_finite_span():
    alphas = np.linspace(15.0, 40.0, 26)  # 1 degree apart
    h_stop = np.where((alphas >= 20.0) & (alphas <= 30.0), 1e-3, np.inf)
    slopes = fl.default_rule_slopes(alphas, h_stop, mu_max=10.0)
    np.testing.assert_allclose(slopes, np.linspace(21.0, 29.0, 6))


def test_default_rule_slopes_stop_below_tan_alpha_equal_mu_max():
    alphas = np.linspace(15.0, 40.0, 26)
    h_stop = np.full(alphas.shape, 1e-3)
    mu_max = math.tan(math.radians(25.5))  # 25 deg is the last slope below it
    slopes = fl.default_rule_slopes(alphas, h_stop, mu_max)
    np.testing.assert_allclose(slopes, np.linspace(16.0, 24.0, 6))


def test_default_rule_slopes_without_a_finite_h_stop_ask_for_rule_alphas():
    alphas = np.linspace(5.0, 10.0, 5)
    for h_stop in (np.full(5, np.inf), np.zeros(5), np.full(5, np.nan)):
        with pytest.raises(UsageError, match="no slope with a finite h_stop > 0 in the range"):
            fl.default_rule_slopes(alphas, h_stop, mu_max=10.0)


def test_rule_slopes_given_are_used_as_given():
    got = fl.rule_slopes([22.0, 25.0], np.array([1.0]), np.array([np.inf]), mu_max=0.0)
    np.testing.assert_array_equal(got, [22.0, 25.0])


def test_hstop_flow_rule_refuses_a_slope_without_h_stop():
    args = parse([*HSTOP, "--kappa", "0.9"])
    law, material, thickness = (
        law_from_args(args),
        material_from_args(args),
        thickness_from_args(args),
    )
    with pytest.raises(UsageError) as exc:
        fl.hstop_flow_rule(np.array([5.0, 25.0]), np.array([2.0]), law, thickness, material, args)
    assert str(exc.value) == "h_stop is not finite and > 0 at every --rule-alphas [5.0, 25.0]"


# --- hstop: CSV columns, beta, JSON object, text -------------------------------------------


@pytest.fixture(scope="module")
def hstop_result():
    args = parse([*HSTOP, "--kappa", "0.9", "--n-alpha", "5", "--plot", "h.png"])
    law, material, thickness = (
        law_from_args(args),
        material_from_args(args),
        thickness_from_args(args),
    )
    alphas = fl.hstop_slopes(args.alpha_min, args.alpha_max, args.n_alpha)
    curves = threshold_curves(alphas, law, thickness, material)
    ratios = fl.rule_ratios([2.0, 4.0])
    rule = fl.hstop_flow_rule(np.array([24.0, 27.0]), ratios, law, thickness, material, args)
    return args, material, curves, ratios, rule


def test_hstop_columns_are_the_documented_csv_header(hstop_result):
    _args, material, curves, _ratios, _rule = hstop_result
    cols = fl.hstop_columns(curves, material.d)
    assert list(cols) == ["alpha_deg", "h_start", "h_stop", "h_start_over_d", "h_stop_over_d"]
    np.testing.assert_array_equal(cols["h_stop_over_d"], curves.h_stop / material.d)


def test_rule_beta_is_none_when_nothing_flows(hstop_result):
    rule = hstop_result[4]
    assert isinstance(fl.rule_beta(rule), float)
    static = SimpleNamespace(state=np.array(["static", "static"]), beta=lambda: 1.0)
    assert fl.rule_beta(static) is None


def test_hstop_json_has_the_documented_keys(hstop_result):
    args, _material, curves, ratios, rule = hstop_result
    out = fl.hstop_json(curves, rule, ratios, 0.5, "a message", args)
    assert list(out) == [
        "status",
        "message",
        "curves",
        "flow_rule",
        "n_eff",
        "nonlocal",
        "thickness_model",
        "units",
        "plot",
    ]
    assert (out["status"], out["message"], out["plot"]) == ("ok", "a message", "h.png")
    assert set(out["flow_rule"]) == {
        "alpha_deg",
        "h_over_h_stop",
        "h",
        "froude",
        "i",
        "state",
        "beta",
        "pressure",
    }
    assert out["flow_rule"]["h_over_h_stop"] == [2.0, 4.0]
    noisy = np.array([2.0, 0.1 + 0.2])  # the grid is echoed: 0.30000000000000004 -> 0.3
    assert fl.hstop_json(curves, rule, noisy, None, "", args)["flow_rule"]["h_over_h_stop"] == [
        2.0,
        0.3,
    ]
    assert out["flow_rule"]["beta"] == 0.5
    assert set(out["units"]) == {"curves", "flow_rule", "n_eff"}
    assert set(out["units"]["curves"]) <= set(out["curves"])
    assert set(out["units"]["flow_rule"]) <= set(out["flow_rule"])
    out["units"]["curves"]["h_stop"] = "changed"  # each object has its own units block
    assert fl.hstop_json(curves, rule, ratios, 0.5, "", args)["units"]["curves"]["h_stop"] == "m"
    args.plot = None
    assert "plot" not in fl.hstop_json(curves, rule, ratios, None, "", args)


def test_print_hstop_lists_every_slope_of_a_short_curve(hstop_result, capsys):
    args, material, curves, _ratios, rule = hstop_result
    fl.print_hstop(args, curves, rule, None, "the band", material.d)
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith("h_start/h_stop at 5 slopes in [15, 40] deg")
    assert len(lines) == 1 + 5 + 1  # header, one row per slope (fewer than 10), message
    assert lines[-1] == "the band"
    fl.print_hstop(args, curves, rule, 0.25, "the band", material.d)
    assert "beta=0.25" in capsys.readouterr().out


# --- shear ---------------------------------------------------------------------------------


def test_shear_band_sweep_needs_v_wall():
    args = parse([*SHEAR, "--tau", "40", "--band-sweep", "10,100"])
    with pytest.raises(UsageError) as exc:
        fl.shear_band_sweep(args, law_from_args(args), material_from_args(args))
    assert str(exc.value) == "--band-sweep needs --v-wall (the sweep is at fixed wall velocity)"


def test_shear_band_sweep_is_none_without_the_option():
    args = parse([*SHEAR, "--tau", "40"])
    assert fl.shear_band_sweep(args, None, None) is None  # nothing is computed


def test_shear_cell_is_the_shared_solver_arguments():
    args = parse([*SHEAR, "--v-wall", "0.05", "--n-eff", "3"])
    assert fl.shear_cell(args) == {"gap": 0.02, "p_wall": 100.0, "n_eff": 3.0, "n_points": 21}


def test_shear_output_has_the_band_sweep_and_its_units():
    args = parse([*SHEAR, "--v-wall", "0.05", "--band-sweep", "10,100", "--plot", "s.png"])
    law, material = law_from_args(args), material_from_args(args)
    r = solve_shear(law, material, v_wall=args.v_wall, **fl.shear_cell(args))
    band = fl.shear_band_sweep(args, law, material)
    out = fl.shear_output(r, band, args)
    assert out["plot"] == "s.png"
    assert out["band_sweep"]["p_wall_over_rho_g_d"] == [10.0, 100.0]
    assert set(out["units"]["band_sweep"]) <= set(out["band_sweep"])
    assert "i_wall" in out
    assert "I_wall" not in out
    no_band = fl.shear_output(r, None, parse([*SHEAR, "--v-wall", "0.05"]))
    assert "band_sweep" not in no_band
    assert "band_sweep" not in no_band["units"]
    assert "plot" not in no_band


def test_print_shear_of_a_static_cell_has_no_velocity_line(capsys):
    args = parse([*SHEAR, "--tau", "1"])
    r = SimpleNamespace(state="static", message="below the yield stress")
    fl.print_shear(r, None, args, 5e-4)
    assert capsys.readouterr().out.splitlines() == [
        "plane shear, gap 0.02 m (40 d), P_w=100 Pa, no gravity: static",
        "  below the yield stress",
    ]
