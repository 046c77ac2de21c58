"""The named steps of ``granflow grain friction`` (granflow/cli/grain_rheology.py), alone."""

from __future__ import annotations

import csv
from types import SimpleNamespace

import numpy as np
import pytest

from granflow.cli import UsageError, build_parser
from granflow.cli import grain_rheology as gr


def friction_args(*extra: str):
    return build_parser().parse_args(["grain", "friction", *extra])


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("abc", "--mus='abc' must be a comma-separated list of numbers, e.g. 0.15,0.3"),
        (",", "--mus=',' must hold at least one finite number"),
        ("0.3,inf", "--mus='0.3,inf' must hold at least one finite number"),
    ],
)
def test_floats_name_the_option(text, message):
    with pytest.raises(UsageError) as exc:
        gr._floats(text, "--mus")
    assert str(exc.value) == message


def test_floats_read_a_comma_separated_list():
    assert gr._floats("0.15, 0.3,", "--mus") == [0.15, 0.3]


def small_result():
    """A steady curve of 2 points, one transient of 2 samples, a collapse: plain objects."""
    curve = SimpleNamespace(
        mu=np.array([0.2, 0.3]),
        v=np.array([0.5, 0.9]),
        mu_d=0.18,
        mu_inf=0.41,
        i_inf=1.2,
        v_range=(0.5, 0.9),
        status="converged",
        message="steady",
    )
    run = SimpleNamespace(
        mu=0.30000000000000004,  # a linspace's noise: echoed as 0.3
        push=1.0,
        t=np.array([0.0, 0.123456789]),
        v=np.array([1.0, 0.95]),
        mu_i=np.array([0.4, 0.31]),
        status="completed",
        message="ran",
    )
    coll = SimpleNamespace(
        tol=0.03,
        quantile=0.95,
        v_lo=0.5,
        v_hi=0.9,
        max_deviation=0.01,
        status="converged",
        message="collapsed",
    )
    return curve, [run], coll


def test_write_friction_csv_steady_rows_then_transient_rows(tmp_path):
    curve, runs, _coll = small_result()
    path = tmp_path / "f.csv"
    gr.write_friction_csv(str(path), curve, runs)
    rows = list(csv.reader(path.open()))
    assert rows == [
        ["kind", "mu", "push", "t", "v", "mu_I"],
        ["steady", "0.2", "", "", "0.5", "0.2"],
        ["steady", "0.3", "", "", "0.9", "0.3"],
        ["transient", "0.30000000000000004", "1.0", "0", "1", "0.4"],
        ["transient", "0.30000000000000004", "1.0", "0.123457", "0.95", "0.31"],
    ]


def test_friction_json_has_the_documented_keys():
    curve, runs, coll = small_result()
    args = friction_args("--t-end", "5", "--lam", "1.2")
    out = gr.friction_json(curve, runs, coll, args)
    assert list(out) == [
        "status",
        "message",
        "params",
        "steady",
        "transients",
        "collapse",
        "t_end",
        "dt",
        "units",
    ]
    assert (out["status"], out["message"]) == ("converged", "collapsed")
    assert out["params"]["lam"] == 1.2
    assert out["steady"]["points"] == 2
    assert out["steady"]["v_range"] == [0.5, 0.9]
    assert out["transients"] == [
        {"mu": 0.3, "push": 1.0, "points": 2, "status": "completed", "message": "ran"}
    ]
    assert out["collapse"]["max_deviation"] == 0.01
    assert (out["t_end"], out["dt"]) == (5.0, 0.05)
    for key in ("steady", "transients", "collapse"):
        assert set(out["units"][key]) <= set(out[key] if key != "transients" else runs[0].__dict__)
    assert out["units"]["t_end"] == "sqrt(m/(P d))"
    out["units"]["steady"]["mu_d"] = "changed"  # each object has its own units block
    assert gr.friction_json(curve, runs, coll, args)["units"]["steady"]["mu_d"] == "1"


def test_friction_steady_curve_refuses_an_unconverged_curve(monkeypatch):
    import core_grain.friction

    failed = SimpleNamespace(status="failed", message="no hollow")
    monkeypatch.setattr(core_grain.friction, "steady_curve", lambda *a, **k: failed)
    with pytest.raises(RuntimeError, match=r"^no steady curve: no hollow$"):
        gr.friction_steady_curve(friction_args("--quiet"))
