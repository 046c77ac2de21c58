"""Sweep files: ranges, C-order indexing, validation naming the offending key."""

import numpy as np
import pytest

from granflow.sweep.grid import load_sweep, parse_sweep


def _liquid(**extra):
    return {"computation": "grain.liquid_state", **extra}


def test_ranges_lists_and_c_order(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text(
        'computation = "grain.liquid_state"\nseed = 7\n'
        "[fixed]\nn_grains = 20\n"
        '[axes]\nmu = "0.1:0.5:5"\ne = [0.0, 0.5]\nlam = "1.0:1.5:3:log"\n'
    )
    spec = load_sweep(f)
    assert spec.dims == ("mu", "e", "lam")
    assert spec.shape == (5, 2, 3)
    assert spec.size == 30
    np.testing.assert_array_equal(spec.axes[0].values, np.linspace(0.1, 0.5, 5))
    np.testing.assert_array_equal(spec.axes[2].values, np.geomspace(1.0, 1.5, 3))
    assert spec.axes[2].values[0] == 1.0
    assert spec.axes[2].values[-1] == pytest.approx(1.5, rel=1e-15)
    # the flat index is the C-order index: the last axis varies fastest
    for i in (0, 1, 7, 29):
        a, b, c = np.unravel_index(i, spec.shape)
        assert spec.point(i) == {
            "n_grains": 20,
            "mu": spec.axes[0].values[a],
            "e": spec.axes[1].values[b],
            "lam": spec.axes[2].values[c],
        }
    assert isinstance(spec.point(0)["n_grains"], int)
    with pytest.raises(ValueError, match="index=30 is out of range"):
        spec.point(30)


def test_unknown_top_level_key_is_named():
    with pytest.raises(ValueError, match=r"unknown key\(s\) \['sedd'\]"):
        parse_sweep(_liquid(sedd=3))


def test_unknown_parameter_is_named():
    with pytest.raises(ValueError, match=r"\['muu'\] in \[axes\] for grain.liquid_state"):
        parse_sweep(_liquid(axes={"muu": [0.1]}))
    with pytest.raises(ValueError, match=r"\['alpha'\] in \[fixed\]"):
        parse_sweep(_liquid(fixed={"alpha": 1.0}))


def test_unknown_computation_lists_known():
    with pytest.raises(ValueError, match=r"computation='grain\.nope' is not known"):
        parse_sweep({"computation": "grain.nope"})


@pytest.mark.parametrize(
    ("data", "match"),
    [
        (_liquid(fixed={"mu": 0.2}, axes={"mu": [0.1]}), "both fixed and swept"),
        (_liquid(axes={"mu": [0.1, 0.1]}), "repeated values"),
        (_liquid(axes={"mu": []}), "axes.mu is empty"),
        (_liquid(axes={"mu": "0.1:0.5"}), "is not a range"),
        (_liquid(axes={"mu": "0.1:0.5:0"}), "COUNT=0 is out of range"),
        (_liquid(axes={"mu": "0:1:3:log"}), "log range needs START > 0"),
        (_liquid(axes={"mu": "a:1:3"}), "START and STOP must be numbers"),
        (_liquid(fixed={"n_grains": 2.5}), r"fixed.n_grains=2.5 must be an integer"),
        (_liquid(fixed={"mu": "x"}), "fixed.mu='x' must be a number"),
        (_liquid(fixed={"mu": True}), "fixed.mu=True must be a number"),
        (_liquid(seed=-1), "seed=-1 is out of range"),
        ({"computation": "continuum.incline", "fixed": {"h": 0.01}}, r"needs parameter\(s\)"),
        (
            {"computation": "continuum.incline", "axes": {"law": ["jop", "bagnold"]}},
            "law must be one of",
        ),
    ],
)
def test_bad_files_name_the_key(data, match):
    with pytest.raises(ValueError, match=match):
        parse_sweep(data)


def test_fingerprint_depends_on_grid_not_description():
    a = parse_sweep(_liquid(axes={"mu": [0.1, 0.2], "e": [0.0, 0.5]}))
    b = parse_sweep(_liquid(axes={"e": [0.0, 0.5], "mu": [0.1, 0.2]}))
    c = parse_sweep(_liquid(axes={"mu": [0.1, 0.2], "e": [0.0, 0.5]}, description="x"))
    d = parse_sweep(_liquid(axes={"mu": [0.1, 0.2], "e": [0.0, 0.5]}, seed=1))
    assert a.fingerprint() != b.fingerprint()  # same points, other order: other indices
    assert a.fingerprint() == c.fingerprint()
    assert a.fingerprint() != d.fingerprint()
