"""granflow fit: exit 0 and a JSON fit on good data; one line and exit 2 on bad input."""

import json

import numpy as np
import pytest

from continuum.laws.rheology import ExponentialLaw
from granflow.cli import main


@pytest.fixture
def good_csv(tmp_path, rng):
    i = np.geomspace(0.02, 0.6, 25)
    mu = ExponentialLaw(0.38, 0.26, 0.1).mu(i) + rng.normal(0.0, 0.005, i.size)
    p = tmp_path / "good.csv"
    p.write_text(
        "# synthetic\nI,mu,sigma\n"
        + "".join(f"{a},{b},0.005\n" for a, b in zip(i, mu, strict=True))
    )
    return p


@pytest.mark.parametrize("law", ["exponential", "jop"])
def test_fit_json_and_plot(good_csv, tmp_path, capsys, law):
    png = tmp_path / "fig5a.png"
    rc = main(["fit", "--data", str(good_csv), "--law", law, "--json", "--plot", str(png)])
    out = json.loads(capsys.readouterr().out)
    assert rc == 0
    assert out["law"] == law
    assert out["n_points"] == 25
    assert png.stat().st_size > 10_000
    if law == "exponential":
        # generated with mu_d = 0.38, dmu = 0.26, I_d = 0.1 and sigma = 0.005
        for name, true in (("mu_d", 0.38), ("dmu", 0.26), ("i_d", 0.1)):
            assert abs(out["fitted"][name] - true) < 3 * out["uncertainties"][name]
    assert out["status"] == "converged"  # a word, the integer kept as status_code
    assert out["status_code"] == 0


def test_text_output(good_csv, capsys):
    assert main(["fit", "--data", str(good_csv)]) == 0
    out = capsys.readouterr().out
    assert "mu_d" in out
    assert "reduced chi2" in out


def one_line_error(capsys) -> str:
    err = capsys.readouterr().err.strip()
    assert "\n" not in err
    assert "Traceback" not in err
    return err


def test_missing_file(tmp_path, capsys):
    assert main(["fit", "--data", str(tmp_path / "nope.csv")]) == 2
    assert "not found" in one_line_error(capsys)


def test_missing_column(tmp_path, capsys):
    p = tmp_path / "bad.csv"
    p.write_text("I,tau\n0.1,0.4\n")
    assert main(["fit", "--data", str(p)]) == 2
    assert "missing required column(s) ['mu']" in one_line_error(capsys)


def test_nan_value(tmp_path, capsys):
    p = tmp_path / "nan.csv"
    p.write_text("I,mu\n0.1,0.4\n0.2,nan\n0.3,0.5\n0.4,0.52\n")
    assert main(["fit", "--data", str(p)]) == 2
    assert "non-finite" in one_line_error(capsys)


def test_too_few_points(tmp_path, capsys):
    p = tmp_path / "few.csv"
    p.write_text("I,mu\n0.1,0.4\n0.2,0.45\n")
    assert main(["fit", "--data", str(p)]) == 2
    assert "at least 4 points" in one_line_error(capsys)


def test_unknown_law(good_csv, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["fit", "--data", str(good_csv), "--law", "linear"])
    assert exc.value.code == 2
    assert "invalid choice: 'linear'" in one_line_error(capsys)


def test_bad_plot_extension(good_csv, tmp_path, capsys):
    assert main(["fit", "--data", str(good_csv), "--plot", str(tmp_path / "f.jpeg")]) == 2
    assert "unsupported extension" in one_line_error(capsys)
