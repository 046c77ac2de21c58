"""granflow grain friction|gas|spacing: outputs, exit status, bad input."""

import csv
import json

import pytest

from granflow.cli import main


def test_gas_cli_writes_csv_plot_and_json(tmp_path, capsys):
    out_csv, out_png = tmp_path / "g.csv", tmp_path / "g.png"
    argv = [
        "grain",
        "gas",
        "--mu",
        "0.6:0.8:2",
        "--ensemble",
        "4",
        "--seed",
        "3",
        "--n-collisions",
        "20",
        "--csv",
        str(out_csv),
        "--plot",
        str(out_png),
        "--json",
        "--quiet",
    ]
    assert main(argv) == 0
    d = json.loads(capsys.readouterr().out)
    rows = list(csv.DictReader(out_csv.open()))
    assert [float(r["mu"]) for r in rows] == pytest.approx([0.6, 0.8])
    assert all(float(r["sem"]) > 0 for r in rows)
    assert d["seed"] == 3
    assert d["ensemble"] == 4
    assert out_png.stat().st_size > 0
    # the same seed gives the same numbers
    assert main(argv) == 0
    assert json.loads(capsys.readouterr().out)["points"] == d["points"]


def test_gas_cli_progress_bar_on_stderr(capsys):
    # long enough (~0.5 s) for the bar to be drawn: none is drawn before the first
    # update after tqdm's 0.1 s interval
    argv = ["grain", "gas", "--mu", "0.6:0.6:1", "--ensemble", "200", "--n-collisions", "200"]
    assert main(argv) == 1  # one point cannot fit mu_g: computation status 1
    err = capsys.readouterr().err
    assert "gas runs" in err
    assert "mu_g" in err


def test_spacing_cli(tmp_path, capsys):
    out_csv = tmp_path / "s.csv"
    assert (
        main(
            [
                "grain",
                "spacing",
                "--lams",
                "1:1.05:2",
                "--tol",
                "1e-6",
                "--csv",
                str(out_csv),
                "--json",
                "--quiet",
            ]
        )
        == 0
    )
    d = json.loads(capsys.readouterr().out)
    assert d["points"][0]["mu_d"] == pytest.approx(0.180069, abs=1e-5)
    assert len(list(csv.DictReader(out_csv.open()))) == 2


def test_friction_cli(tmp_path, capsys):
    out_csv = tmp_path / "f.csv"
    assert (
        main(
            [
                "grain",
                "friction",
                "--mus",
                "0.3",
                "--pushes",
                "1.0",
                "--t-end",
                "10",
                "--dt",
                "0.2",
                "--n-mu",
                "8",
                "--csv",
                str(out_csv),
                "--json",
                "--quiet",
            ]
        )
        == 0
    )
    d = json.loads(capsys.readouterr().out)
    assert d["collapse"]["status"] == "converged"
    kinds = {r["kind"] for r in csv.DictReader(out_csv.open())}
    assert kinds == {"steady", "transient"}


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["grain", "gas", "--mu", "0.5:0.6", "--ensemble", "4"], "--mu"),
        (["grain", "gas", "--mu", "0.5:0.6:2", "--ensemble", "1"], "ensemble"),
        (["grain", "friction", "--mus", "a,b"], "--mus"),
        (["grain", "spacing", "--lams", "1.5:2.5:3"], "lam"),
    ],
)
def test_bad_input_exits_2(argv, needle, capsys):
    assert main(argv) == 2
    assert needle in capsys.readouterr().err
