"""``granflow incline | hstop | shear``: JSON, CSV, plots, law and thickness options, errors."""

from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest

from continuum.flows.incline import solve_incline
from continuum.laws.rheology import ExponentialLaw
from continuum.laws.thickness import ForterrePouliquen
from continuum.material import Material
from granflow.cli import main

THICK = [
    "--thickness-curve",
    "stop",
    "--theta-1",
    "20.9",
    "--theta-2",
    "32.76",
    "--thickness-l",
    "1e-3",
    "--kappa",
    "0.9",
]


def run_json(capsys, argv):
    assert main(argv) == 0
    return json.loads(capsys.readouterr().out)


def test_incline_json_matches_api(capsys):
    out = run_json(
        capsys,
        [
            "incline",
            "--alpha",
            "25",
            "--h",
            "0.005",
            "--d",
            "5e-4",
            "--law",
            "exponential",
            "--mu-d",
            "0.38",
            "--dmu",
            "0.26",
            "--i-d",
            "0.3",
            *THICK,
            "--json",
        ],
    )
    law = ExponentialLaw(0.38, 0.26, 0.3)
    fp = ForterrePouliquen(20.9, 32.76, 1e-3, curve="stop", kappa=0.9)
    r = solve_incline(25.0, 0.005, law, Material(), thickness=fp)
    for key in ("state", "u_surface", "u_mean", "flux", "froude", "i"):
        assert key in out
    assert out["state"] == r.state == "flowing"
    assert out["state_from_rest"] == "static"  # 10 d lies between h_stop and h_start here
    assert out["bistable"] is True
    assert out["u_surface"] == pytest.approx(r.u_surface, rel=1e-14)
    assert out["i"] == pytest.approx(r.i_flow, rel=1e-14)
    assert out["mu_d_h"] == pytest.approx(float(fp.mu_d(0.005)), rel=1e-14)


def test_incline_default_law_csv_and_plot(tmp_path, capsys):
    csv_path, png = tmp_path / "p.csv", tmp_path / "p.png"
    out = run_json(
        capsys,
        [
            "incline",
            "--alpha",
            "26",
            "--h",
            "0.01",
            "--n-points",
            "21",
            "--pressure",
            "hydrostatic",
            "--csv",
            str(csv_path),
            "--plot",
            str(png),
            "--json",
        ],
    )
    assert out["law"]["name"] == "JopLaw"
    assert out["law"]["mu_s"] == pytest.approx(math.tan(math.radians(20.9)))
    assert png.stat().st_size > 10_000
    with csv_path.open() as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 21
    assert {"z", "z_over_d", "u", "u_over_sqrt_gd", "I", "P", "tau"} <= set(rows[0])
    u_top = float(rows[-1]["u"])
    assert u_top == pytest.approx(out["u_surface"], rel=1e-14)
    assert float(rows[-1]["u_over_sqrt_gd"]) == pytest.approx(
        u_top / math.sqrt(9.81 * 5e-4), rel=1e-14
    )
    assert out["u_mean"] == pytest.approx(0.6 * out["u_surface"], rel=1e-12)  # Bagnold


def test_incline_text_and_accelerating(capsys):
    assert main(["incline", "--alpha", "25", "--h", "0.01"]) == 0
    assert "flowing" in capsys.readouterr().out
    out = run_json(capsys, ["incline", "--alpha", "35", "--h", "0.01", "--json"])
    assert out["state"] == "accelerating"
    assert out["u_surface"] is None
    assert out["status"] == "no_steady_state"


GLASS_FP = ["--law", "jop", "--thickness-curve", "stop", "--theta-1", "20.9", "--theta-2"]
GLASS_FP += ["32.76", "--thickness-l", "0.000825", "--pressure", "hydrostatic"]


@pytest.mark.parametrize(
    ("model", "expected"),
    [
        # the measurement of the layer-wide threshold: Fr = 0.054, 0.52 at 1.5, 5 h_stop
        ("threshold", (0.054, 0.52)),
        # the default: Fr = beta' h / h_stop with beta' = (2/5) sqrt(phi) I0 L / d = 0.1427
        ("arrest", (0.1427 * 1.5, 0.1427 * 5)),
    ],
)
def test_incline_thickness_models_on_the_glass_beads_flow_rule(capsys, model, expected):
    h_stop = float(ForterrePouliquen(20.9, 32.76, 0.000825).h_stop(25.0))
    froude = []
    for ratio in (1.5, 5.0):
        argv = ["incline", "--alpha", "25", "--h", repr(ratio * h_stop), *GLASS_FP, "--json"]
        if model == "threshold":
            argv[-1:-1] = ["--thickness-model", "threshold"]
        out = run_json(capsys, argv)
        assert out["thickness_model"] == model
        froude.append(out["froude"])
    np.testing.assert_allclose(froude, expected, rtol=5e-3)  # the issue gives 2 digits


def test_hstop_json_csv_plot(tmp_path, capsys):
    png, csv_path = tmp_path / "h.png", tmp_path / "h.csv"
    out = run_json(
        capsys,
        [
            "hstop",
            *THICK,
            "--n-alpha",
            "100",
            "--pressure",
            "hydrostatic",
            "--plot",
            str(png),
            "--csv",
            str(csv_path),
            "--json",
        ],
    )
    c = out["curves"]
    assert len(c["alpha_deg"]) == 100
    fp = ForterrePouliquen(20.9, 32.76, 1e-3, kappa=0.9)
    hs = np.array([np.inf if x is None else x for x in c["h_stop"]])
    alphas = np.linspace(15, 40, 100)  # the slopes computed; the JSON echoes them rounded
    np.testing.assert_allclose(c["alpha_deg"], alphas, rtol=1e-14)
    np.testing.assert_allclose(hs, fp.h_stop(alphas), rtol=1e-14)
    rule = out["flow_rule"]
    assert rule["beta"] > 0
    assert all(s == "flowing" for row in rule["state"] for s in row)
    assert png.stat().st_size > 10_000
    assert csv_path.read_text().startswith("alpha_deg,h_start,h_stop")


def test_shear_json_and_band_sweep(tmp_path, capsys):
    png = tmp_path / "s.png"
    out = run_json(
        capsys,
        [
            "shear",
            "--gap",
            "0.02",
            "--v-wall",
            "0.05",
            "--p-wall",
            "100",
            "--gravity",
            "--band-sweep",
            "1,10,100",
            "--plot",
            str(png),
            "--json",
        ],
    )
    assert out["state"] == "flowing"
    assert out["v_wall"] == pytest.approx(0.05)
    assert out["velocity_residual"] < 1e-10
    assert out["band_yield"] < 0.02
    b = out["band_sweep"]["band_yield_over_d"]
    assert b == sorted(b)
    assert png.stat().st_size > 10_000
    out2 = run_json(
        capsys,
        ["shear", "--gap", "0.02", "--tau", "40", "--p-wall", "100", "--json", "--n-eff", "4"],
    )
    assert out2["driven"] == "stress"
    assert out2["band_yield"] == pytest.approx(0.02)


@pytest.mark.parametrize(
    ("argv", "status", "word"),
    [
        (["incline", "--alpha", "95", "--h", "0.01"], 2, "alpha_deg"),
        (["incline", "--alpha", "25", "--h", "-1"], 2, "h="),
        (["incline", "--alpha", "25", "--h", "0.01", "--mu-d", "0.3"], 2, "--law exponential"),
        (["incline", "--alpha", "25", "--h", "0.01", "--theta-1", "20"], 2, "--theta-2"),
        (["incline", "--alpha", "25", "--h", "0.01", "--phi", "1.5"], 2, "phi"),
        (["incline", "--alpha", "25", "--h", "0.01", "--law", "jop", "--mu-2", "0.1"], 2, "mu_2"),
        (["incline", "--alpha", "25", "--h", "0.01", "--law", "grain"], 2, "--e"),
        (["incline", "--alpha", "25", "--h", "0.01", "--plot", "x.gif"], 2, "png"),
        (["hstop"], 2, "thickness law"),
        (["shear", "--gap", "0.02", "--p-wall", "100"], 2, "required"),
        (
            ["shear", "--gap", "0.02", "--tau", "10", "--p-wall", "100", "--band-sweep", "1"],
            2,
            "--v-wall",
        ),
    ],
)
def test_errors(argv, status, word, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse errors
        code = exc.code
    assert code == status
    err = capsys.readouterr().err
    assert word in err
    assert "Traceback" not in err


def test_thickness_data_option(tmp_path, capsys):
    fp = ForterrePouliquen(20.9, 32.76, 1e-3)
    h = np.geomspace(2e-4, 5e-2, 30)
    th = np.degrees(np.arctan(fp.tan_theta(h)))
    path = tmp_path / "hstop.csv"
    path.write_text(
        "h,theta_deg\n"
        + "".join(f"{a!r},{b!r}\n" for a, b in zip(h.tolist(), th.tolist(), strict=True))
    )
    out = run_json(
        capsys,
        ["incline", "--alpha", "25", "--h", "0.005", "--thickness-data", str(path), "--json"],
    )
    assert out["mu_d_h"] == pytest.approx(float(fp.mu_d(0.005)), rel=1e-3)
    code = main(
        [
            "incline",
            "--alpha",
            "25",
            "--h",
            "0.005",
            "--thickness-data",
            str(path),
            "--theta-1",
            "20",
        ]
    )
    assert code == 2


@pytest.mark.parametrize(("kappa", "band"), [("1", False), ("0.9", True)])
def test_hstop_status_message_and_band_legend(tmp_path, capsys, kappa, band):
    """kappa = 1: h_start = h_stop, so no shaded band and no legend entry naming one."""
    import matplotlib.pyplot as plt

    from granflow.plotting import flows as plotting_flows

    png = tmp_path / "h.png"
    argv = ["hstop", "--theta-1", "20.9", "--theta-2", "32.76", "--thickness-l", "0.00065"]
    out = run_json(
        capsys, [*argv, "--kappa", kappa, "--n-alpha", "60", "--json", "--plot", str(png)]
    )
    assert out["status"] == "ok"
    assert ("no hysteresis band" in out["message"]) is not band
    hs = np.array([np.inf if x is None else x for x in out["curves"]["h_stop"]])
    ht = np.array([np.inf if x is None else x for x in out["curves"]["h_start"]])
    assert np.array_equal(hs, ht) is not band
    fp = ForterrePouliquen(20.9, 32.76, 0.00065, kappa=float(kappa))
    from continuum.flows.incline import threshold_curves

    law = ExponentialLaw(0.38, 0.26, 0.3)  # any law: the thresholds come from the thickness law
    curves = threshold_curves(np.linspace(15, 40, 60), law, fp)
    assert plotting_flows.has_bistable_band(curves) is band
    ax = plotting_flows.plot_thresholds(curves)
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert ("bistable (history dependent)" in labels) is band
    assert len(ax.collections) == int(band)  # the shaded band is the only collection
    plt.close(ax.figure)
    assert png.stat().st_size > 10_000


def test_hstop_help_documents_alpha_range_and_csv(capsys):
    with pytest.raises(SystemExit):
        main(["hstop", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "smallest slope of the curves, in degrees (default 15)" in text
    assert "largest slope of the curves, in degrees (default 40)" in text
    assert "profile columns" not in text
    assert "alpha_deg, h_start, h_stop" in text


@pytest.mark.parametrize(
    ("law_args", "symbol"), [([], r"$\mu_s$"), (["--law", "exponential"], r"$\mu_d$")]
)
def test_shear_plot_names_the_threshold_and_n_eff(tmp_path, capsys, law_args, symbol):
    """The dashed line sits at the law's mu(I -> 0) and is named after it; N is n_eff."""
    from continuum.flows.shear import solve_shear
    from continuum.laws.rheology import JopLaw
    from continuum.material import Material
    from granflow.plotting import flows as plotting_flows

    png = tmp_path / "s.png"
    argv = ["shear", "--gap", "0.02", "--p-wall", "100", "--v-wall", "0.1", "--gravity"]
    out = run_json(capsys, [*argv, *law_args, "--json", "--plot", str(png)])
    assert png.stat().st_size > 10_000
    law = (
        ExponentialLaw(0.38, 0.26, 0.3)
        if law_args
        else JopLaw(math.tan(math.radians(20.9)), math.tan(math.radians(32.76)), 0.279)
    )
    assert out["law"]["name"] == type(law).__name__
    r = solve_shear(law, Material(), gap=0.02, p_wall=100.0, v_wall=0.1, gravity=True, n_points=41)
    fig = plotting_flows.plot_shear([r])
    ax_u, ax_m = fig.axes
    (thr,) = [ln for ln in ax_m.get_lines() if ln.get_label().startswith("flow threshold")]
    assert thr.get_xdata()[0] == pytest.approx(law.mu_min)
    assert thr.get_label() == rf"flow threshold {symbol}$={law.mu_min:.3g}$"
    assert "min" not in ax_m.get_xlabel()
    (lab,) = [t.get_text() for t in ax_u.get_legend().get_texts()]
    assert r"$\mathcal{N}=n_{eff}=1$" in lab
    assert "n_{eff}" in fig._suptitle.get_text()
