"""``granflow front --json``: status fields in words, their integer codes kept and documented."""

from __future__ import annotations

import json

import pytest

from granflow.cli import main
from granflow.cli.fronts import named_status


def test_rigid_json_names_its_statuses(capsys):
    argv = ["front", "--scenario", "rigid", "--length", "60", "--cells", "60", "--t-end", "30"]
    assert main([*argv, "--snapshots", "6", "--json", "--quiet"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["status"] == "completed"
    assert out["status_code"] == 0
    # a rigid incline has no bed, hence no interface slope: measured in part, and said so
    assert out["measure_status"] == "partial"
    assert out["measure_status_code"] == 1
    assert "no interface" in out["measure_message"]
    assert out["interface_slope_deg"] is None


@pytest.mark.parametrize(
    ("status", "measure", "words"),
    [
        (0, 0, ("completed", "complete")),
        (1, 2, ("failed", "no_speed")),
        (3, 1, ("failed", "partial")),
    ],
)
def test_named_status_maps_every_code(status, measure, words):
    out = named_status({"status": status, "measure_status": measure, "x": 1.0})
    assert (out["status"], out["measure_status"]) == words
    assert (out["status_code"], out["measure_status_code"]) == (status, measure)
    assert out["x"] == 1.0


def test_help_documents_the_status_words(capsys):
    with pytest.raises(SystemExit):
        main(["front", "--help"])
    text = capsys.readouterr().out
    for word in ("completed", "failed", "complete", "partial", "no_speed", "status_code"):
        assert word in text


# ---- --law: the laws of granflow incline (docs/fronts.md, section 11) ----------------------

_SHORT = ["front", "--scenario", "rigid", "--length", "40", "--cells", "40", "--t-end", "10"]


def _front_json(capsys, *extra):
    # a short run of a slow law is flagged too_short (exit 1); its JSON is printed all the same
    code = main([*_SHORT, "--snapshots", "5", "--json", "--quiet", *extra])
    out = capsys.readouterr().out
    assert code == 0 or (code == 1 and json.loads(out)["domain"]["status"] == "too_short")
    return out


def test_default_law_is_the_transitions_of_the_grain(capsys):
    from continuum.fronts.model import ILLUSTRATIVE

    text = _front_json(capsys)
    assert _front_json(capsys, "--law", "transitions", "--e", "0", "--f", "0") == text
    out = json.loads(text)
    row = ILLUSTRATIVE[(0.0, 0.0)]
    assert (out["mu_d"], out["mu_inf"]) == (row["mu_d"], row["mu_inf"])
    assert "law" not in out  # today's keys only


def test_jop_law_caps_at_mu_2(capsys):
    from continuum.material import JOP_GLASS_BEADS as jop

    out = json.loads(_front_json(capsys, "--law", "jop", "--alpha", "28"))
    assert out["law"]["name"] == "JopLaw"
    assert out["law"]["i0"] == jop.i0
    assert out["mu_inf"] == pytest.approx(jop.mu_2, rel=1e-12)
    assert out["mu_s"] == pytest.approx(jop.mu_s, rel=1e-12) == out["mu_d"]
    assert out["units"]["law"] == {"mu_s": "1", "mu_2": "1", "i0": "1"}
    out = json.loads(_front_json(capsys, "--law", "jop", "--alpha", "28", "--mu-inf", "0.6"))
    assert out["mu_inf"] == 0.6


def test_exponential_law_takes_the_static_friction(capsys):
    out = json.loads(_front_json(capsys, "--law", "exponential", "--alpha", "25", "--mu-s", "0.5"))
    assert (out["mu_d"], out["mu_s"], out["mu_inf"]) == pytest.approx((0.38, 0.5, 0.64))


@pytest.mark.parametrize(
    ("extra", "word"),
    [
        (["--law", "jop", "--mu-d", "0.3"], "--mu-d"),
        (["--law", "jop", "--e", "0"], "--e"),
        (["--law", "jop", "--alpha", "28", "--mu-inf", "0.9"], "mu_inf"),
        (["--law", "transitions", "--mu-2", "0.7"], "--mu-2"),
        (["--law", "grain"], "--e"),
        (["--law", "exponential", "--mu-s", "0.1"], "mu_s"),
        (["--law", "jop", "--alpha", "10"], "alpha_deg"),
    ],
)
def test_impossible_law_combinations_exit_2_in_one_line(capsys, extra, word):
    assert main([*_SHORT, "--quiet", *extra]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert word in err


def test_ejection_with_a_continuum_law_needs_the_gas_constants(capsys):
    argv = ["front", "--scenario", "erodible", "--law", "jop", "--mu-s", "0.3", "--quiet"]
    assert main([*argv, "--ejection", "on"]) == 2
    assert "--mu-g and --i-inf" in capsys.readouterr().err


def test_heap_with_the_grain_deposition_time(capsys):
    argv = ["front", "--scenario", "heap", "--ejection", "on", "--length", "40", "--cells"]
    argv += ["80", "--t-end", "40", "--snapshots", "3", "--json", "--quiet"]
    assert main([*argv, "--deposition", "grain"]) == 0
    grain = json.loads(capsys.readouterr().out)
    assert grain["deposition"] == "grain"
    assert main(argv) == 0
    bound = json.loads(capsys.readouterr().out)
    assert bound["deposition"] == "bound"
    assert grain["heap_height"] != bound["heap_height"]


# a grain with no stored tables, its gas constants given
OTHER_GRAIN = ["--ejection", "on", "--e", "0.3", "--f", "0.1", "--mu-g", "0.3", "--i-inf", "0.9"]


@pytest.mark.parametrize(
    ("extra", "word"),
    [
        (["--ejection", "on", "--interface", "today", "--deposition", "grain"], "--interface"),
        (["--deposition", "grain"], "--ejection on"),
        ([*OTHER_GRAIN, "--deposition", "grain"], "stored tables"),
    ],
)
def test_grain_deposition_refused_where_it_has_no_meaning(extra, word, capsys):
    argv = ["front", "--scenario", "heap", "--length", "40", "--t-end", "5", "--quiet"]
    assert main([*argv, *extra]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err
    assert word in err
