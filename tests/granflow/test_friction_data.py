"""Reading friction data CSV files: accepted format and clear errors."""

import numpy as np
import pytest

from granflow.io.friction_data import FrictionData, load_friction_data, write_friction_data


def write(tmp_path, text, name="data.csv"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_reads_columns_comments_and_series(tmp_path):
    p = write(
        tmp_path,
        "# from somewhere\nI,mu,sigma,series\n0.1,0.40,0.01,a\n0.2, 0.45 ,0.02,b\n\n"
        "# trailing note\n0.3,0.48,0.01,a\n",
    )
    d = load_friction_data(p)
    np.testing.assert_allclose(d.i, [0.1, 0.2, 0.3])
    np.testing.assert_allclose(d.mu, [0.40, 0.45, 0.48])
    np.testing.assert_allclose(d.sigma, [0.01, 0.02, 0.01])
    assert d.series == ("a", "b", "a")
    assert d.series_names == ("a", "b")
    assert d.comments == ("from somewhere", "trailing note")
    assert len(d) == 3
    assert d.select(np.array([True, False, True])).series == ("a", "a")


def test_sigma_is_optional_and_order_free(tmp_path):
    d = load_friction_data(write(tmp_path, "mu,I\n0.4,0.1\n0.5,0.2\n"))
    assert d.sigma is None
    assert d.series is None
    np.testing.assert_allclose(d.i, [0.1, 0.2])


def test_write_then_read_round_trip(tmp_path):
    d = FrictionData(i=[0.05, 0.1], mu=[0.38, 0.41], sigma=[0.005, 0.006], series=["x", "y"])
    p = tmp_path / "out.csv"
    write_friction_data(p, d, comments=["made by a test"])
    back = load_friction_data(p)
    np.testing.assert_allclose(back.i, d.i)
    np.testing.assert_allclose(back.mu, d.mu)
    np.testing.assert_allclose(back.sigma, d.sigma)
    assert back.series == d.series
    assert back.comments == ("made by a test",)


def test_missing_file(tmp_path):
    with pytest.raises(FileNotFoundError, match=r"data file .*nope\.csv.* not found"):
        load_friction_data(tmp_path / "nope.csv")


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("I,sigma\n0.1,0.01\n", r"missing required column\(s\) \['mu'\]"),
        ("I,mu,x\n0.1,0.4,1\n", r"unknown column\(s\) \[.x.\]"),
        ("I,mu,Sigma\n0.1,0.4,0.01\n", r"unknown column\(s\) \['Sigma'\].*case-sensitive"),
        ("I,mu,mu\n0.1,0.4,0.4\n", "more than once"),
        ("I,mu\n0.1,nan\n", r"line 2: column 'mu' holds the non-finite value 'nan'"),
        ("I,mu\ninf,0.4\n", r"column 'I' holds the non-finite value 'inf'"),
        ("I,mu\n0.1,\n", r"line 2: column 'mu' is empty"),
        ("I,mu\n0.1,abc\n", "'abc', which is not a number"),
        ("I,mu\n0.1,0.4,9\n", "3 cells, but the header has 2"),
        ("I,mu\n-0.1,0.4\n", r"I=-0.1 at point 0 is out of range: I must be > 0"),
        ("I,mu,sigma\n0.1,0.4,0\n", r"sigma=0.0 at point 0 is out of range"),
        ("I,mu\n", "no data rows"),
        ("# only a comment\n", "no header line"),
    ],
)
def test_bad_files_raise_value_error_naming_the_problem(tmp_path, text, match):
    with pytest.raises(ValueError, match=match):
        load_friction_data(write(tmp_path, text))


def test_frictiondata_validates_lengths():
    with pytest.raises(ValueError, match="same length"):
        FrictionData(i=[0.1, 0.2], mu=[0.4])
    with pytest.raises(ValueError, match="sigma has 1 values"):
        FrictionData(i=[0.1, 0.2], mu=[0.4, 0.5], sigma=[0.1])
    with pytest.raises(ValueError, match="empty"):
        FrictionData(i=[], mu=[])
