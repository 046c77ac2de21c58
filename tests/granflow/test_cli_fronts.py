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
