"""The argument checks shared by the steady flows: values pass through, bad ones are named."""

import numpy as np
import pytest

from continuum.flows import incline
from continuum.flows.checks import check_alpha, check_grid, check_n_eff, check_positive


def test_valid_values_come_back_as_floats():
    assert check_alpha(30) == 30.0
    assert isinstance(check_alpha(30), float)
    assert check_positive("h", 2, "m") == 2.0
    assert check_n_eff(1) == 1.0


@pytest.mark.parametrize("alpha", [0.0, 90.0, -5.0, float("nan"), float("inf")])
def test_alpha_outside_open_interval_is_rejected(alpha):
    with pytest.raises(ValueError, match=r"alpha_deg=.* must lie in \(0, 90\)"):
        check_alpha(alpha)


@pytest.mark.parametrize("value", [0.0, -1.0, float("nan"), float("inf")])
def test_positive_names_argument_and_unit(value):
    with pytest.raises(ValueError, match=r"^gap=.* gap must be finite and > 0 \(m\)$"):
        check_positive("gap", value, "m")


@pytest.mark.parametrize("n_eff", [0.999, 0.0, float("nan")])
def test_n_eff_below_one_is_rejected(n_eff):
    with pytest.raises(ValueError, match="n_eff must be finite and >= 1"):
        check_n_eff(n_eff)


def test_default_grid_is_uniform_and_ends_exactly_at_top():
    z = check_grid(None, 0.3, 4, "h")
    np.testing.assert_allclose(z, [0.0, 0.1, 0.2, 0.3], rtol=1e-15)
    assert z[-1] == 0.3


def test_user_grid_is_flattened_and_clipped_within_tolerance():
    top = 1.0
    z = check_grid([[-1e-13, 0.5, top * (1 + 1e-13)]], top, 2, "h")
    np.testing.assert_array_equal(z, [0.0, 0.5, 1.0])


@pytest.mark.parametrize(
    ("z", "n_points", "word"),
    [
        (None, 1, "n_points"),
        (None, 2.5, "n_points"),
        ([], 2, "non-empty"),
        ([0.0, float("nan")], 2, "finite"),
        ([0.2, 0.1], 2, "strictly increasing"),
        ([0.0, 1.1], 2, r"\[0, gap=1.0\]"),
    ],
)
def test_bad_grids_are_rejected_with_a_reason(z, n_points, word):
    with pytest.raises(ValueError, match=word):
        check_grid(z, 1.0, n_points, "gap")


def test_former_private_names_stay_importable_from_incline():
    assert incline._check_alpha is check_alpha
    assert incline._check_positive is check_positive
    assert incline._check_n_eff is check_n_eff
    assert incline._check_grid is check_grid
