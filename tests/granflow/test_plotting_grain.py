"""granflow.plotting.grain on hand-made branch points, transitions and a short trajectory."""

import math
from dataclasses import fields, replace

import matplotlib.pyplot as plt
import numpy as np
import pytest

from core_grain.integrator import simulate
from core_grain.orbits import PeriodicOrbit, push_state
from core_grain.params import GrainParams
from core_grain.transition_points import Transitions
from granflow.plotting import grain as plotting


def orbit(branch, mu, v, phi, stable):
    return PeriodicOrbit(
        branch, mu, v, phi, stable, 0.5, np.zeros(4), 1.0, 0.0, "converged", "", 1e-10
    )


def transitions(e=0.0, f=0.0, status="converged"):
    ok = status == "converged"
    values = {fl.name: math.nan for fl in fields(Transitions)}  # fields added later: nan
    values.update(e=e, f=f, j=0.05, lam=1.0, mu_s=math.tan(math.pi / 6), I_d_err=0.01)
    values.update(dmu_err=0.04, fit_range=(0.18, 0.34), fit_points=12, fit_rms=0.003)
    values.update(tol_mu=1e-6, status=status, message="")
    if ok:
        values.update(mu_d=0.18, mu_inf=0.5, I_d=1.12, dmu=1.21, I_inf=1.0, I_inf_err=0.02)
    return Transitions(**values)


@pytest.fixture
def points():
    mus = np.linspace(0.05, 0.55, 11)
    out = [orbit(1, m, 0.0, 0.6046, True) for m in mus]
    out += [orbit(2, m, 0.0, math.pi * math.sqrt(1 + m * m) / 6, False) for m in mus]
    out += [orbit(3, m, 0.5 + m, 0.545, True) for m in mus if 0.2 < m < 0.5]
    out += [orbit(4, m, math.sqrt((1 + m * m) / (2 * m)), 0.52, False) for m in mus]
    out.append(replace_status(orbit(3, 0.6, math.nan, math.nan, False)))
    return out


def replace_status(o):
    return replace(o, status="failed")


def texts(ax):
    return {t.get_text() for t in ax.texts}


def test_fig2a_draws_labelled_branches_and_the_seed_formulas(points):
    ax = plotting.plot_phase_diagram_v(points, transitions=transitions(), mu_max=0.8)
    assert {"1", "2", "3", "4"} <= texts(ax)  # circled branch numbers, as in the seed
    assert {r"$\mu_d$", r"$\mu_s$", r"$\mu_\infty$"} <= texts(ax)
    assert "sqrt{Pd/m}" in ax.get_ylabel()
    assert "tau/P" in ax.get_xlabel()
    assert ax.get_xlim() == (0.0, 0.8)
    lines = {ln.get_label(): ln for ln in ax.get_lines()}
    eq4 = lines["eq. (4)"]
    x, y = eq4.get_data()
    assert np.allclose(y, np.sqrt((1 + x**2) / (2 * x)))  # e = f = 0
    eq3 = next(ln for k, ln in lines.items() if k.startswith("eq. (3)"))
    x, y = eq3.get_data()
    assert y[0] == 0.0
    assert x[0] == 0.18
    assert np.allclose(y[1:], 1.12 / np.log(1.21 / (x[1:] - 0.18)))
    # stable branches are drawn solid, unstable ones dashed; failed points are not drawn
    styles = {ln.get_label(): ln for ln in ax.get_lines() if ln.get_label().startswith("branch")}
    assert styles["branch 3 (stable)"].get_markerfacecolor() != "none"
    assert styles["branch 4 (unstable)"].get_markerfacecolor() == "none"
    b3 = [o.mu for o in points if o.branch == 3 and o.status == "converged"]
    assert list(styles["branch 3 (stable)"].get_xdata()) == b3
    assert 0.6 not in b3
    plt.close("all")


def test_eq4_is_printed_formula_and_nan_below_f():
    v = plotting.eq4_velocity([0.1, 0.3, 0.5], e=0.5, f=0.3)
    assert math.isnan(v[0])
    assert math.isnan(v[1])
    assert v[2] == pytest.approx(math.sqrt(1.25 * 0.5 / (2 * 0.2 * 1.5)))


def test_fig2b_and_no_liquid(points):
    tr = transitions(status="no-liquid")
    ax = plotting.plot_phase_diagram_phi(points, transitions=tr, params=GrainParams())
    assert ax.get_ylabel().startswith("packing fraction")
    assert r"$\mu_s$" in texts(ax)
    assert r"$\mu_d$" not in texts(ax)  # nothing to mark without a liquid branch
    ax = plotting.plot_phase_diagram_v(points, transitions=tr)
    assert not [ln for ln in ax.get_lines() if ln.get_label().startswith("eq. (3)")]
    plt.close("all")


def test_fig3_three_panels_and_triple_point():
    sweep_f = [transitions(f=f) for f in (0.01, 0.1, 0.3)]
    sweep_e = [transitions(e=e, f=0.25) for e in (0.0, 0.4)]
    sweep_e.append(transitions(e=0.8, f=0.25, status="no-liquid"))
    fig = plotting.plot_transitions(sweep_f, sweep_e, triple_point=0.69)
    ax_a, ax_b, ax_c = fig.axes[:3]
    assert "sqrt{Pd/m}" in ax_c.get_ylabel()
    assert ax_a.get_xscale() == "log"
    assert r"$e^*$=0.690" in texts(ax_b)
    mu_inf = next(ln for ln in ax_b.get_lines() if ln.get_label() == r"$\mu_\infty$")
    assert np.isnan(mu_inf.get_ydata()[-1])  # no liquid at e = 0.8
    fig = plotting.plot_transitions(sweep_f, sweep_e, triple_point=(0.4, 0.8))
    assert r"$e^*\in$[0.4, 0.8]" in texts(fig.axes[1])
    plt.close("all")


def test_trajectory_to_scale_and_save(tmp_path):
    p = GrainParams(mu=0.4)
    x0, y0, vx, vy = push_state(p, 1.0)
    tr = simulate(p, x0, y0, vx, vy, 0.0, 60.0, stop=lambda ev: ev.x > 5)
    assert plotting.motion_end(tr) < tr.t_end  # stopped at x > 5, not at t_end
    ax = plotting.plot_trajectory(tr, x_range=(0.0, 6.0))
    assert ax.get_aspect() == 1.0
    circles = [p for p in ax.patches if p.get_radius() == 0.5]
    assert len(circles) >= 7 + 12  # line grains over [0, 6] and the snapshots
    out = plotting.save_figure(ax.figure, tmp_path / "t.svg")
    assert out.read_text().lstrip().startswith("<?xml")
    with pytest.raises(ValueError, match="unsupported extension"):
        plotting.save_figure(plt.figure(), tmp_path / "t.gif")
    plt.close("all")


def test_standalone_trajectory_says_which_line_is_contact_and_which_flight():
    p = GrainParams(mu=0.3)
    tr = simulate(p, *push_state(p), t_end=20.0)
    ax = plotting.plot_trajectory(tr)
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert labels == ["centre in contact", "centre in flight"]
    # the figure is about as tall as the equal-aspect axes need (no tall blank bands)
    w, h = ax.figure.get_size_inches()
    x0, x1 = ax.get_xlim()
    y0, y1 = ax.get_ylim()
    assert h < 1.2 + w * (y1 - y0) / (x1 - x0)
    plt.close(ax.figure)
    # inside a caller's figure (the case's panels) no legend is added
    fig, axes = plt.subplots(1, 2)
    assert plotting.plot_trajectory(tr, ax=axes[0]).get_legend() is None
    plt.close(fig)
