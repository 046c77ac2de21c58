"""The fig. 5a plot draws the data, its error bars and the fitted law itself."""

import numpy as np
import pytest

from continuum.laws.fitting import fit_law
from continuum.laws.rheology import JopLaw
from granflow.io.friction_data import FrictionData
from granflow.plotting.rheology import plot_fits, save_figure


def test_plot_fits_draws_data_and_law(tmp_path, rng):
    i = np.geomspace(0.02, 0.5, 20)
    mu = JopLaw(0.38, 0.64, 0.28).mu(i) + rng.normal(0, 0.004, i.size)
    series = ["a"] * 7 + ["theta21"] * 7 + ["theta25.5"] * 6
    data = FrictionData(i=i, mu=mu, sigma=np.full(i.size, 0.004), series=series)
    fit = fit_law(data.i, data.mu, data.sigma, law="jop")
    ax = plot_fits(data, [fit], excluded=data.select(i > 0.4))
    assert ax.get_xlabel() == "inertial number $I$"
    assert ax.get_ylabel() == r"$\mu_I = \tau/P$"
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    # series thetaNN are chute angles; other names are shown as they are
    assert {"a", "θ = 21°", "θ = 25.5°", "not fitted"} <= set(labels)
    (law,) = [t for t in labels if t.startswith("JFP")]
    for sym, v in zip((r"$\mu_s$", r"$\mu_2$", r"$I_0$"), fit.values, strict=True):
        assert f"{sym} = {v:.3g} ± " in law
    assert "mu_s=" not in law
    assert "i0" not in law.lower()
    # the solid curve is the fitted law over the data's I range
    solid = [
        ln for ln in ax.get_lines() if ln.get_linestyle() == "-" and len(ln.get_xdata()) == 200
    ]
    assert len(solid) == 1
    x, y = solid[0].get_data()
    assert x[0] == pytest.approx(i.min())
    assert x[-1] == pytest.approx(i.max())
    np.testing.assert_allclose(y, fit.law.mu(x))
    out = save_figure(ax.figure, tmp_path / "f.svg")
    assert out.stat().st_size > 1000


def test_exponential_law_label_uses_the_symbols_of_eq6():
    from granflow.plotting.rheology import param_symbol, series_label

    assert [param_symbol(n) for n in ("mu_d", "dmu", "i_d")] == [
        r"$\mu_d$",
        r"$\delta\mu$",
        r"$I_d$",
    ]
    assert param_symbol("other") == "other"
    assert series_label("theta21") == "θ = 21°"
    assert series_label("theta_21") == "theta_21"
    assert series_label("run theta21") == "run theta21"
