r"""Plots of the single-grain model: the seed's figs. 1b, 2a, 2b and 3a-c.

Andreotti 2007, EPL 79, 34001. Rescaled units throughout: lengths in grain diameters d,
velocities in :math:`\sqrt{P d / m}`, times in :math:`\sqrt{m / (P d)}`; ``mu`` is
:math:`\tau / P`. The branches of fig. 2 are labelled with circled numbers as in the seed:

1. rest in the hollow (stable), 2. rest on top of a grain (unstable),
3. liquid, rolling down the line (stable), 4. flying from bump to bump (unstable).

Stable branches are solid lines with filled symbols, unstable ones dashed with open
symbols. Only this module of ``core_grain`` imports matplotlib. The functions draw on an
Axes (or a new figure) and return it; only :func:`save_figure` writes a file.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.patches import Circle
from matplotlib.ticker import FixedLocator, FormatStrFormatter, NullFormatter

from core_grain.integrator import Trajectory
from core_grain.orbits import PeriodicOrbit
from core_grain.params import GrainParams
from core_grain.transition_points import Transitions, eq3_velocity

BRANCH_COLORS = {1: "tab:blue", 2: "tab:purple", 3: "tab:green", 4: "tab:red"}
_SAVE_FORMATS = (".png", ".svg", ".pdf")
_V_LABEL = r"mean velocity $v$  [$d\sqrt{Pd/m}$]"
_MU_LABEL = r"shear stress ratio $\mu = \tau/P$"
_PHI_LABEL = r"packing fraction $\Phi$"


def _slide_fonts(ax: Axes) -> None:
    """Font sizes readable on a projected slide."""
    ax.xaxis.label.set_size(13)
    ax.yaxis.label.set_size(13)
    ax.tick_params(labelsize=11)


def _branch_points(orbits: Sequence[PeriodicOrbit], branch: int) -> list[PeriodicOrbit]:
    pts = [
        o
        for o in orbits
        if o.branch == branch
        and o.status == "converged"
        and math.isfinite(o.v)
        and math.isfinite(o.phi)
    ]
    return sorted(pts, key=lambda o: o.mu)


def _label(ax: Axes, x: float, y: float, text: str, color: str) -> None:
    """A circled branch number, as in the seed's fig. 2."""
    ax.annotate(
        text,
        (x, y),
        ha="center",
        va="center",
        fontsize=12,
        fontweight="bold",
        color=color,
        bbox={"boxstyle": "circle,pad=0.25", "fc": "white", "ec": color, "lw": 1.2},
        zorder=5,
    )


def _draw_branch(ax: Axes, pts: list[PeriodicOrbit], quantity: str, branch: int) -> None:
    """One branch; stable points filled and joined by solid lines, unstable ones open, dashed."""
    if not pts:
        return
    color = BRANCH_COLORS[branch]
    mu = np.array([o.mu for o in pts])
    y = np.array([getattr(o, quantity) for o in pts])
    stable = np.array([o.stable for o in pts])
    for flag, ls, fill in ((True, "-", color), (False, "--", "none")):
        m = stable == flag
        if not np.any(m):
            continue
        ym = np.where(m, y, np.nan)  # gaps where the stability changes
        ax.plot(mu, ym, ls=ls, color=color, lw=2.0 if flag else 1.6, zorder=3)
        ax.plot(
            mu[m],
            y[m],
            "o",
            ms=3.5,
            mfc=fill,
            mec=color,
            mew=0.9,
            zorder=4,
            label=f"branch {branch} ({'stable' if flag else 'unstable'})",
        )


def _mark_transitions(
    ax: Axes, tr: Transitions | None, mu_s: float | None, mu_hi: float = math.inf
) -> None:
    """Thin vertical lines at mu_d, mu_s and mu_inf up to ``mu_hi``, named at the top."""
    marks = []
    if tr is not None and tr.status in ("converged", "failed"):
        marks += [(tr.mu_d, r"$\mu_d$"), (tr.mu_inf, r"$\mu_\infty$")]
    if mu_s is not None:
        marks.append((mu_s, r"$\mu_s$"))
    for x, name in marks:
        if not math.isfinite(x) or x > mu_hi:  # beyond the axis: its name would float outside
            continue
        ax.axvline(x, color="0.6", lw=0.8, ls=":", zorder=1)
        ax.annotate(
            name,
            (x, 1.0),
            xycoords=("data", "axes fraction"),
            xytext=(0, 3),
            textcoords="offset points",
            ha="center",
            va="bottom",
            fontsize=12,
        )


def _params_of(transitions: Transitions | None, params: GrainParams | None):
    if params is not None:
        return params.e, params.f, params.lam, params.mu_s
    if transitions is not None:
        return transitions.e, transitions.f, transitions.lam, transitions.mu_s
    return None


def eq4_velocity(mu, e: float, f: float) -> np.ndarray:
    r"""The seed's eq. (4) as printed, :math:`v = \sqrt{(1+\mu^2)(1-e) / (2(\mu-f)(1+e))}`.

    NaN where mu <= f (the formula has no real value there).
    """
    mu = np.asarray(mu, dtype=float)
    out = np.full(mu.shape, np.nan)
    ok = mu > f
    out[ok] = np.sqrt((1.0 + mu[ok] ** 2) * (1.0 - e) / (2.0 * (mu[ok] - f) * (1.0 + e)))
    return out


def plot_phase_diagram_v(
    branches: Sequence[PeriodicOrbit],
    ax: Axes | None = None,
    transitions: Transitions | None = None,
    params: GrainParams | None = None,
    v_max: float | None = None,
    mu_max: float | None = None,
) -> Axes:
    r"""Seed fig. 2a: mean velocity v of the four branches against mu.

    Parameters
    ----------
    branches : sequence of PeriodicOrbit
        Branch points, e.g. from :func:`core_grain.sweeps.branches`.
    ax : Axes or None
        Where to draw; a new figure if None.
    transitions : Transitions or None
        If given: eq. (3), :math:`v = I_d / \ln(\delta\mu / (\mu - \mu_d))` with the fitted
        (mu_d, dmu, I_d), dashed from mu_d to mu_inf; and mu_d, mu_s, mu_inf marked.
    params : GrainParams or None
        e and f for eq. (4) (taken from ``transitions`` if not given). Eq. (4),
        :math:`v = \sqrt{(1+\mu^2)(1-e)/(2(\mu-f)(1+e))}`, is drawn dotted.
    v_max : float or None
        Top of the v axis (branch 4 diverges as mu -> f); default from branch 3.
    mu_max : float or None
        Right end of the mu axis; default the largest mu of ``branches``.

    Returns
    -------
    Axes
    """
    if ax is None:
        _, ax = plt.subplots(figsize=(7.0, 5.0), layout="constrained")
    mus = np.array([o.mu for o in branches]) if branches else np.array([0.0, 1.0])
    mu_lo, mu_hi = 0.0, float(np.max(mus)) if mu_max is None else float(mu_max)
    b3 = _branch_points(branches, 3)
    if v_max is None:
        v_top = max((o.v for o in b3), default=1.0)
        if transitions is not None and math.isfinite(transitions.I_inf):
            v_top = max(v_top, transitions.I_inf)
        v_max = 2.4 * v_top
    pars = _params_of(transitions, params)
    grid = np.linspace(max(mu_lo, 1e-3), mu_hi, 400)
    if pars is not None:
        e, f, _, _ = pars
        ax.plot(grid, eq4_velocity(grid, e, f), ":", color="k", lw=1.5, label="eq. (4)", zorder=2)
    tr = transitions
    if tr is not None and tr.status == "converged" and math.isfinite(tr.I_d):
        x = tr.mu_d + (tr.mu_inf - tr.mu_d) * np.linspace(0.0, 1.0, 300)[1:] ** 2
        x = x[tr.dmu / (x - tr.mu_d) > 1.0]  # eq. (3) is real and positive there
        label = rf"eq. (3): $I_d$={tr.I_d:.3g}, $\delta\mu$={tr.dmu:.3g}, $\mu_d$={tr.mu_d:.4g}"
        ax.plot(
            np.r_[tr.mu_d, x],
            np.r_[0.0, eq3_velocity(x, tr.mu_d, tr.dmu, tr.I_d)],
            "--",
            color="k",
            lw=1.3,
            label=label,
            zorder=2,
        )
    for b in (1, 2, 4, 3):
        _draw_branch(ax, _branch_points(branches, b), "v", b)
    # labels: 1 and 2 share v = 0, so they sit on either side of mu_s / 2
    b1, b2, b4 = (_branch_points(branches, b) for b in (1, 2, 4))
    dv = 0.06 * v_max
    if b1:
        _label(ax, b1[len(b1) // 4].mu, dv, "1", BRANCH_COLORS[1])
    if b2:
        _label(ax, b2[(3 * len(b2)) // 4].mu, dv, "2", BRANCH_COLORS[2])
    if b3:
        o = b3[len(b3) // 2]
        _label(ax, o.mu - 0.05 * mu_hi, o.v + 1.5 * dv, "3", BRANCH_COLORS[3])
    vis = [o for o in b4 if o.v < 0.8 * v_max]
    if vis:
        o = vis[len(vis) // 3]
        _label(ax, o.mu + 0.05 * mu_hi, o.v + 1.5 * dv, "4", BRANCH_COLORS[4])
    _mark_transitions(ax, tr, None if pars is None else pars[3], mu_hi)
    ax.set_xlim(mu_lo, mu_hi)
    ax.set_ylim(-0.02 * v_max, v_max)
    ax.set_xlabel(_MU_LABEL)
    ax.set_ylabel(_V_LABEL)
    _legend(ax, "best")  # upper right is empty for mu up to 0.8, not for a narrower range
    _slide_fonts(ax)
    return ax


def plot_phase_diagram_phi(
    branches: Sequence[PeriodicOrbit],
    ax: Axes | None = None,
    transitions: Transitions | None = None,
    params: GrainParams | None = None,
    mu_max: float | None = None,
) -> Axes:
    r"""Seed fig. 2b: time-averaged packing fraction :math:`\Phi = \pi/(6\lambda\bar y)` against mu.

    Branch 1 has :math:`\Phi = \pi/(6\lambda\cos\theta_h)`, branch 2
    :math:`\Phi = \pi\sqrt{1+\mu^2}/(6\lambda)`; branches 3 and 4 average the height
    :math:`\bar y` of the grain centre over one period. Arguments as
    :func:`plot_phase_diagram_v` (``transitions`` marks mu_d, mu_s and mu_inf).
    """
    if ax is None:
        _, ax = plt.subplots(figsize=(7.0, 5.0), layout="constrained")
    for b in (1, 2, 4, 3):
        _draw_branch(ax, _branch_points(branches, b), "phi", b)
    phis = [o.phi for o in branches if o.status == "converged" and math.isfinite(o.phi)]
    span = (max(phis) - min(phis)) if phis else 1.0
    mus = [o.mu for o in branches] or [1.0]
    for b, where, side in ((1, 0.25, 1), (2, 0.8, -1), (3, 0.5, 1), (4, 0.5, -1)):
        pts = _branch_points(branches, b)
        if pts:
            o = pts[int(where * (len(pts) - 1))]
            _label(ax, o.mu, o.phi + side * 0.07 * span, str(b), BRANCH_COLORS[b])
    pars = _params_of(transitions, params)
    mu_hi = max(mus) if mu_max is None else float(mu_max)
    _mark_transitions(ax, transitions, None if pars is None else pars[3], mu_hi)
    ax.set_xlim(0.0, mu_hi)
    if phis:
        ax.set_ylim(min(phis) - 0.12 * span, max(phis) + 0.12 * span)
    ax.set_xlabel(_MU_LABEL)
    ax.set_ylabel(_PHI_LABEL)
    _legend(ax, "best")  # branch 2 crosses the middle right of the panel: let matplotlib avoid it
    _slide_fonts(ax)
    return ax


def plot_fig2(
    branches: Sequence[PeriodicOrbit],
    transitions: Transitions | None = None,
    params: GrainParams | None = None,
    mu_max: float | None = None,
) -> Figure:
    """Seed fig. 2 as one figure: (a) :func:`plot_phase_diagram_v`, (b)
    :func:`plot_phase_diagram_phi`, side by side, titled with (e, f, j, lam) if known."""
    fig, (ax_v, ax_phi) = plt.subplots(1, 2, figsize=(14.0, 5.4), layout="constrained")
    plot_phase_diagram_v(branches, ax_v, transitions, params, mu_max=mu_max)
    plot_phase_diagram_phi(branches, ax_phi, transitions, params, mu_max=mu_max)
    p = params
    if p is not None:
        fig.suptitle(
            f"Phase diagram of one grain (seed fig. 2): e = {p.e:g}, f = {p.f:g}, "
            f"j = {p.j:g}, λ = {p.lam:g}",
            fontsize=14,
        )
    ax_v.set_title("(a)", loc="left", fontsize=13)
    ax_phi.set_title("(b)", loc="left", fontsize=13)
    return fig


def _legend(ax: Axes, loc: str) -> None:
    handles, labels = ax.get_legend_handles_labels()
    if handles:
        order = sorted(range(len(labels)), key=lambda k: labels[k])  # eq. (3), (4), branch 1-4
        ax.legend(
            [handles[k] for k in order],
            [labels[k] for k in order],
            fontsize=9,
            loc=loc,
            framealpha=0.9,
        )


def _column(sweep: Sequence[Transitions], name: str) -> np.ndarray:
    return np.array(
        [getattr(t, name) if t.status in ("converged", "failed") else np.nan for t in sweep],
        dtype=float,
    )


def plot_transitions(
    sweep_f: Sequence[Transitions],
    sweep_e: Sequence[Transitions],
    triple_point: float | tuple[float, float] | None = None,
) -> Figure:
    r"""Seed fig. 3: (a) mu_d against f at fixed e; (b) mu_d and mu_inf against e at fixed
    f; (c) I_d and I_inf against e.

    mu_d: open circles, mu_inf: filled squares, as in the seed; mu_p1, the end of the
    stable period-one orbit (below mu_inf where a chaotic band follows it): triangles.
    Points where no liquid state was found (status "no-liquid") are marked by crosses on
    the e axis of (b). The error bars on I_d are the standard errors of the eq. (3) fit.

    Parameters
    ----------
    sweep_f, sweep_e : sequence of Transitions
        From :func:`core_grain.sweeps.transition_sweep` over f and over e.
    triple_point : float, (float, float) or None
        Restitution e* above which no liquid state exists, drawn in (b) and (c) if given:
        a line at e*, or a shaded bracket (e_lo, e_hi) when only bracketed.
    """
    fig, axes = plt.subplots(1, 3, figsize=(15.0, 4.8), layout="constrained")
    ax_a, ax_b, ax_c = axes
    if sweep_f:
        f = np.array([t.f for t in sweep_f])
        ax_a.plot(f, _column(sweep_f, "mu_d"), "o-", mfc="white", ms=7, lw=1, label=r"$\mu_d$")
        if np.all(f > 0):
            ax_a.set_xscale("log")
            ticks = [
                t
                for t in (0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1, 2, 5, 10)
                if f.min() / 1.05 <= t <= f.max() * 1.05
            ]
            if len(ticks) >= 2:
                ax_a.xaxis.set_major_locator(FixedLocator(ticks))
                ax_a.xaxis.set_minor_formatter(NullFormatter())
            ax_a.xaxis.set_major_formatter(FormatStrFormatter("%g"))
        ax_a.set_xlabel(r"contact friction $f$")
        ax_a.set_ylabel(r"$\mu_d$")
        ax_a.set_title(f"(a) $e$ = {sweep_f[0].e:g}", fontsize=13)
        ax_a.legend(fontsize=11)
    if sweep_e:
        e = np.array([t.e for t in sweep_e])
        ax_b.plot(e, _column(sweep_e, "mu_d"), "o-", mfc="white", ms=7, lw=1, label=r"$\mu_d$")
        ax_b.plot(e, _column(sweep_e, "mu_inf"), "s-", ms=7, lw=1, label=r"$\mu_\infty$")
        if all(hasattr(t, "mu_p1") for t in sweep_e):  # end of the stable period-one orbit
            ax_b.plot(
                e,
                _column(sweep_e, "mu_p1"),
                "^--",
                ms=5,
                lw=0.8,
                mfc="white",
                label=r"$\mu_{p1}$ (period one)",
            )
        none = np.array([t.status == "no-liquid" for t in sweep_e])
        if np.any(none):
            ax_b.plot(e[none], np.full(none.sum(), 0.0), "x", color="0.4", ms=8, mew=1.5)
            ax_b.plot([], [], "x", color="0.4", label="no liquid state")
        i_d, i_err = _column(sweep_e, "I_d"), _column(sweep_e, "I_d_err")
        ax_c.errorbar(
            e, i_d, yerr=i_err, fmt="o-", mfc="white", ms=7, lw=1, capsize=3, label=r"$I_d$"
        )
        i_inf_err = (
            _column(sweep_e, "I_inf_err") if hasattr(sweep_e[0], "I_inf_err") else None
        )  # standard error of the mean velocity of an irregular state at mu_inf
        ax_c.errorbar(
            e,
            _column(sweep_e, "I_inf"),
            yerr=i_inf_err,
            fmt="s-",
            ms=7,
            lw=1,
            capsize=3,
            label=r"$I_\infty$",
        )
        for ax, name in ((ax_b, r"$\mu_d$, $\mu_\infty$"), (ax_c, r"$I_d$, $I_\infty$")):
            ax.set_xlabel(r"restitution $e$")
            ax.set_ylabel(name + (r"  [$d\sqrt{Pd/m}$]" if ax is ax_c else ""))
            ax.set_xlim(-0.03, max(1.0, float(np.max(e)) + 0.03))
            _mark_triple_point(ax, triple_point)
        ax_b.set_ylim(bottom=-0.02)
        ax_c.set_ylim(bottom=0.0)
        ax_b.set_title(f"(b) $f$ = {sweep_e[0].f:g}", fontsize=13)
        ax_c.set_title(f"(c) $f$ = {sweep_e[0].f:g}", fontsize=13)
        ax_b.legend(fontsize=11, loc="center left")
        ax_c.legend(fontsize=11)
    for ax in axes:
        _slide_fonts(ax)
    return fig


def motion_end(traj: Trajectory) -> float:
    """Time the grain stops moving: end of the last segment, or start of a final rest."""
    if not traj.segments:
        return traj.t_end
    last = traj.segments[-1]
    end = last.t0 if last.kind == "rest" and last.t0 > 0.0 else last.t1
    return min(float(end), traj.t_end)


def _mark_triple_point(ax: Axes, triple_point: float | tuple[float, float] | None) -> None:
    if triple_point is None:
        return
    if isinstance(triple_point, tuple):
        lo, hi = triple_point
        if not (math.isfinite(lo) and math.isfinite(hi)):
            return
        ax.axvspan(lo, hi, color="0.85", zorder=0)
        text, x = rf"$e^*\in$[{lo:.2g}, {hi:.2g}]", hi
    else:
        if not math.isfinite(triple_point):
            return
        ax.axvline(triple_point, color="0.5", ls=":", lw=1)
        text, x = rf"$e^*$={triple_point:.3f}", triple_point
    ax.annotate(
        text,
        (x, 0.97),
        xycoords=("data", "axes fraction"),
        ha="right",
        va="top",
        fontsize=11,
        rotation=90,
    )


def plot_trajectory(
    traj: Trajectory,
    ax: Axes | None = None,
    n_snapshots: int = 12,
    n_points: int = 2000,
    label: str | None = None,
    x_range: tuple[float, float] | None = None,
) -> Axes:
    """Seed fig. 1b: the path of the grain centre over the bumpy line, to scale.

    The line grains (diameter 1) are grey circles at (n lam, 0); the moving grain is drawn
    as open circles at ``n_snapshots`` equally spaced times until it stops (see
    :func:`motion_end`); the centre's path is solid while in contact, dotted in flight.

    Parameters
    ----------
    traj : Trajectory
        From :func:`core_grain.integrator.simulate`.
    ax : Axes or None
        Where to draw; a new figure if None.
    n_snapshots : int
        Number of drawn positions of the moving grain.
    n_points : int
        Number of times at which the path is evaluated.
    label : str or None
        Text in the upper left corner (default: the value of mu).
    x_range : (float, float) or None
        Horizontal extent drawn (d); default the whole path. Use the same range for
        several panels so that they share one scale.
    """
    standalone = ax is None
    if ax is None:
        _, ax = plt.subplots(figsize=(10.0, 2.6), layout="constrained")
    p = traj.params
    t_stop = motion_end(traj)
    t = np.linspace(0.0, t_stop, n_points)
    x, y = traj.positions(t)
    flying = traj.modes(t) == 0
    x_lo, x_hi = (float(np.min(x)), float(np.max(x))) if x_range is None else x_range
    lo, hi = math.floor(x_lo / p.lam) - 1, math.ceil(x_hi / p.lam) + 1
    for n in range(lo, hi + 1):
        ax.add_patch(Circle((n * p.lam, 0.0), 0.5, fc="0.8", ec="0.45", lw=0.8))
    for tk in np.linspace(0.0, t_stop, max(n_snapshots, 2)):
        xk, yk = traj.positions(tk)
        ax.add_patch(Circle((xk[0], yk[0]), 0.5, fc="none", ec="tab:orange", lw=0.9, alpha=0.8))
    ax.plot(x, np.where(flying, np.nan, y), "-", color="k", lw=1.3, label="centre in contact")
    ax.plot(x, np.where(flying, y, np.nan), ":", color="k", lw=1.3, label="centre in flight")
    ax.set_aspect("equal")
    ax.set_xlim(lo * p.lam - 0.5, hi * p.lam + 0.5)
    if x_range is not None:
        ax.set_xlim(*x_range)
    ax.set_ylim(-0.6, max(2.0, float(np.max(y)) + 0.7))
    ax.set_xlabel(r"$x$  [$d$]")
    ax.set_ylabel(r"$y$  [$d$]")
    text = label if label is not None else rf"$\mu$ = {p.mu:g}"
    ax.text(0.01, 0.95, text, transform=ax.transAxes, ha="left", va="top", fontsize=12)
    if standalone:
        # which line style is which, and a figure as tall as the equal-aspect axes need
        ax.legend(loc="lower right", bbox_to_anchor=(1.0, 1.0), fontsize=10, ncols=2,
                  frameon=False, borderaxespad=0.2)  # fmt: skip
        x0, x1 = ax.get_xlim()
        y0, y1 = ax.get_ylim()
        ax.figure.set_size_inches(10.0, min(8.0, 1.1 + 10.0 * (y1 - y0) / (x1 - x0)))
    _slide_fonts(ax)
    return ax


def save_figure(fig: Figure, path: str | Path, dpi: int = 150) -> Path:
    """Save ``fig`` to ``path`` (png, svg or pdf, by extension) and close it."""
    out = Path(path)
    if out.suffix.lower() not in _SAVE_FORMATS:
        msg = f"plot file {str(out)!r} has an unsupported extension: use one of {_SAVE_FORMATS}"
        raise ValueError(msg)
    fig.savefig(out, dpi=dpi)
    plt.close(fig)
    return out
