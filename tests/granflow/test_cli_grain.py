"""``granflow grain branches | simulate --plot``: what the figure shows and what is printed."""

import numpy as np
import pytest

from core_grain.params import GrainParams
from granflow.cli import main
from granflow.plotting import grain as plotting


@pytest.fixture
def saved(monkeypatch):
    """The figures the CLI saves (kept open to inspect), in order."""
    figs = []
    original = plotting.save_figure

    def keep(fig, path, *args, **kw):
        figs.append(fig)
        return original(fig, path, *args, **kw)

    monkeypatch.setattr(plotting, "save_figure", keep)
    return figs


def _inside(ax, legend, x, y):
    """Which data points (x, y) lie under the legend box of ``ax``."""
    fig = ax.figure
    fig.canvas.draw()
    box = legend.get_window_extent()
    xy = ax.transData.transform(np.column_stack([x, y]))
    return (xy[:, 0] >= box.x0) & (xy[:, 0] <= box.x1) & (xy[:, 1] >= box.y0) & (xy[:, 1] <= box.y1)


def test_branches_plot_spans_the_mu_range_marks_transitions_and_prints_path(
    tmp_path, capsys, saved
):
    png, csv_path = tmp_path / "fig2.png", tmp_path / "b.csv"
    argv = ["grain", "branches", "--mu", "0.01:0.8:100", "--csv", str(csv_path)]
    assert main([*argv, "--plot", str(png)]) == 0
    err = capsys.readouterr().err
    assert f"wrote {png}" in err
    assert f"to {csv_path}" in err
    assert png.stat().st_size > 10_000
    (fig,) = saved
    ax_v, ax_phi = fig.axes
    mu_s = GrainParams().mu_s
    for ax in (ax_v, ax_phi):
        assert ax.get_xlim() == pytest.approx((0.0, 0.8))  # the requested range, not mu_s
        names = {t.get_text() for t in ax.texts}
        assert {r"$\mu_d$", r"$\mu_\infty$", r"$\mu_s$"} <= names
        xs = sorted(
            float(ln.get_xdata()[0])
            for ln in ax.get_lines()
            if ln.get_linestyle() == ":"
            and len(ln.get_xdata()) == 2
            and ln.get_xdata()[0] == ln.get_xdata()[1]
        )
        assert len(xs) == 3
        assert xs[0] == pytest.approx(0.18, abs=2e-3)  # mu_d of e = f = 0 (seed: 0.18)
        assert xs[2] == pytest.approx(mu_s)
    # panel (b): the legend covers no branch point (it sat on branch 2 near mu = 0.45)
    rows = np.genfromtxt(csv_path, delimiter=",", names=True)
    ok = np.isfinite(rows["phi"])
    under = _inside(ax_phi, ax_phi.get_legend(), rows["mu"][ok], rows["phi"][ok])
    assert not np.any(under), rows["mu"][ok][under]
    ok = np.isfinite(rows["v"]) & (rows["v"] < ax_v.get_ylim()[1])
    assert not np.any(_inside(ax_v, ax_v.get_legend(), rows["mu"][ok], rows["v"][ok]))


def test_mark_beyond_the_axis_is_not_named(saved, tmp_path, capsys):
    png = tmp_path / "f.png"
    assert main(["grain", "branches", "--mu", "0.05:0.5:12", "--plot", str(png), "--quiet"]) == 0
    assert capsys.readouterr().err == ""  # --quiet: nothing printed
    (fig,) = saved
    for ax in fig.axes:
        assert ax.get_xlim() == pytest.approx((0.0, 0.5))
        assert r"$\mu_s$" not in {t.get_text() for t in ax.texts}  # mu_s = 0.577 > 0.5


def test_simulate_prints_the_figure_path(tmp_path, capsys):
    png = tmp_path / "t.png"
    argv = ["grain", "simulate", "--mu", "0.3", "--t-end", "5", "--samples", "20"]
    assert main([*argv, "--plot", str(png)]) == 0
    assert f"wrote {png}" in capsys.readouterr().err
    assert png.stat().st_size > 5_000


def test_transitions_run_length_option_reaches_the_search(capsys):
    import json

    def run(n: int) -> dict:
        rc = main(["grain", "transitions", "--n-grains-inf", str(n), "--tol", "1e-4", "--json"])
        assert rc == 0
        return json.loads(capsys.readouterr().out)

    # e = f = 0: bounded motion ends with the orbit's fold once the runs are long enough;
    # runs of 60 grains still take the slow transient just past the fold for bounded motion
    short, long = run(60), run(500)
    assert (short["n_grains_inf"], long["n_grains_inf"]) == (60, 500)
    assert long["p1_end"] == "fold"
    assert long["mu_inf"] == long["mu_p1"]
    assert short["mu_inf"] > short["mu_p1"] + 2e-4
    assert main(["grain", "transitions", "--n-grains-inf", "5"]) == 2
    assert "n_grains_inf=5" in capsys.readouterr().err
