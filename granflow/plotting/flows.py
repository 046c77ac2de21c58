"""Plots of the steady flows: incline profiles, h_start/h_stop and the flow rule, plane shear.

Only plotting modules and the CLI import matplotlib. Functions draw on Axes (or
build a Figure) and return them; they never show or save, except
:func:`save_figure`, which takes a path.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from continuum.flows.incline import FlowRule, InclineResult, ThresholdCurves
from continuum.flows.shear import BandCurve, ShearResult
from granflow.io.chute_data import ChuteComparison

_SAVE_FORMATS = (".png", ".svg", ".pdf")
_PRESSURE_LABEL = {
    "modified": r"modified $P=\rho g(h-z+d)\cos\alpha$",
    "hydrostatic": r"hydrostatic (Bagnold) $P=\rho g(h-z)\cos\alpha$",
}


def save_figure(fig: Figure, path: str | Path) -> Path:
    """Save ``fig`` to ``path`` (png, svg or pdf by extension) and return the path."""
    p = Path(path)
    if p.suffix.lower() not in _SAVE_FORMATS:
        msg = f"plot file {p} must end in one of {', '.join(_SAVE_FORMATS)}"
        raise ValueError(msg)
    fig.savefig(p, dpi=150, bbox_inches="tight")
    return p


def plot_incline(results: Sequence[InclineResult], title: str = "") -> Figure:
    """Velocity u/sqrt(g d) and shear rate gamma_dot sqrt(d/g) against z/d, one line per result."""
    fig, (ax_u, ax_g) = plt.subplots(1, 2, figsize=(9.0, 4.2), sharey=True)
    styles = ("-", "--", ":", "-.")
    for k, r in enumerate(results):
        if r.u is None or r.gamma_dot is None:
            continue
        m = r.material
        label = _PRESSURE_LABEL.get(r.pressure, r.pressure)
        if r.n_eff != 1.0:
            label += rf", $\mathcal{{N}}={r.n_eff:g}$"
        ls = styles[k % len(styles)]
        ax_u.plot(r.u / m.velocity_scale, r.z / m.d, ls, lw=1.8, label=label)
        ax_g.plot(r.gamma_dot * math.sqrt(m.d / m.g), r.z / m.d, ls, lw=1.8)
    ax_u.set_xlabel(r"$u/\sqrt{g d}$")
    ax_u.set_ylabel(r"$z/d$")
    ax_g.set_xlabel(r"$\dot\gamma\,\sqrt{d/g}$")
    for ax in (ax_u, ax_g):
        ax.grid(alpha=0.3)
        ax.set_xlim(left=0.0)
        ax.set_ylim(bottom=0.0)
    ax_u.legend(fontsize=8, loc="upper left")
    if results:
        r0 = results[0]
        i_txt = "" if r0.i_flow is None else f", $I={r0.i_flow:.3g}$"
        fig.suptitle(
            title
            or rf"steady incline $\alpha={r0.alpha_deg:g}^\circ$, "
            rf"$h={r0.h / r0.material.d:.3g}\,d$ ({r0.state}{i_txt})",
            fontsize=10,
        )
    fig.tight_layout()
    return fig


def has_bistable_band(curves: ThresholdCurves, rtol: float = 1e-9) -> bool:
    """True if h_start exceeds h_stop (relatively, by more than ``rtol``) at some slope.

    With kappa = 1 the two curves coincide and there is no history-dependent band.
    """
    hs, ht = np.asarray(curves.h_stop, dtype=float), np.asarray(curves.h_start, dtype=float)
    both = np.isfinite(hs) & np.isfinite(ht)
    gap = np.abs(ht[both] - hs[both]) > rtol * np.maximum(np.abs(hs[both]), np.abs(ht[both]))
    # one curve finite where the other is not: the band is there (h_start infinite)
    return bool(np.any(gap) or np.any(np.isfinite(hs) != np.isfinite(ht)))


def plot_thresholds(curves: ThresholdCurves, ax: Axes | None = None) -> Axes:
    """h_start(alpha) and h_stop(alpha) in grain diameters; the band between is bistable."""
    if ax is None:
        _, ax = plt.subplots(figsize=(5.0, 4.0))
    a = curves.alpha_deg
    hs = np.where(np.isfinite(curves.h_stop), curves.h_stop / curves.d, np.nan)
    ht = np.where(np.isfinite(curves.h_start), curves.h_start / curves.d, np.nan)
    ax.plot(a, hs, "C0-", lw=1.8, label=r"$h_{stop}(\alpha)$: flowing layers stop below")
    ax.plot(a, ht, "C3--", lw=1.8, label=r"$h_{start}(\alpha)$: layers at rest start above")
    both = np.isfinite(hs) & np.isfinite(ht)
    if has_bistable_band(curves):  # kappa = 1: h_start = h_stop, no band to shade or name
        ax.fill_between(
            a, hs, ht, where=both, color="C1", alpha=0.15, label="bistable (history dependent)"
        )
    else:
        ax.set_title(r"$h_{start} = h_{stop}$: no hysteresis band", fontsize=9)
    ax.set_xlabel(r"slope $\alpha$ (deg)")
    ax.set_ylabel(r"$h/d$")
    top = np.nanmax(np.concatenate([hs[np.isfinite(hs)], ht[np.isfinite(ht)], [1.0]]))
    ax.set_ylim(0.0, min(top, 60.0) * 1.05)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return ax


def plot_flow_rule(rule: FlowRule, ax: Axes | None = None) -> Axes:
    """Fr = u_mean / sqrt(g h cos alpha) against h / h_stop(alpha), one symbol per slope."""
    if ax is None:
        _, ax = plt.subplots(figsize=(5.0, 4.0))
    markers = ("o", "s", "^", "D", "v", "P", "X", "<", ">")
    for k, alpha in enumerate(rule.alpha_deg):
        ok = rule.state[k] == "flowing"
        if not np.any(ok):
            continue
        ax.plot(
            rule.h_over_h_stop[k, ok],
            rule.froude[k, ok],
            markers[k % len(markers)],
            ms=4,
            mfc="none",
            label=rf"$\alpha={alpha:.1f}^\circ$",
        )
    try:
        beta = rule.beta()
        x = np.linspace(0.0, float(np.max(rule.h_over_h_stop[rule.state == "flowing"])), 50)
        ax.plot(x, beta * x, "k--", lw=1, label=rf"$Fr=\beta h/h_{{stop}}$, $\beta={beta:.3g}$")
    except ValueError:
        pass
    ax.set_xlabel(r"$h/h_{stop}(\alpha)$")
    ax.set_ylabel(r"$Fr = \bar u/\sqrt{g h \cos\alpha}$")
    ax.set_xlim(left=0.0)
    ax.set_ylim(bottom=0.0)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    ax.set_title(f"flow rule ({rule.pressure} pressure)", fontsize=10)
    return ax


def plot_hstop(curves: ThresholdCurves, rule: FlowRule | None = None) -> Figure:
    """h_start/h_stop curves and, if given, the flow rule side by side."""
    if rule is None:
        fig, ax = plt.subplots(figsize=(5.0, 4.0))
        plot_thresholds(curves, ax)
    else:
        fig, (a1, a2) = plt.subplots(1, 2, figsize=(10.0, 4.2))
        plot_thresholds(curves, a1)
        plot_flow_rule(rule, a2)
    fig.tight_layout()
    return fig


def threshold_name(law: object) -> str:
    """Symbol of a law's flow threshold mu(I -> 0) (its ``mu_min``): mu_s (Jop), mu_d (eq. 6)."""
    mu0 = float(law.mu_min)  # type: ignore[attr-defined]
    for attr, sym in (("mu_s", r"$\mu_s$"), ("mu_d", r"$\mu_d$")):
        v = getattr(law, attr, None)
        if isinstance(v, float) and v == mu0:
            return sym
    return r"$\mu(I\to 0)$"


def plot_shear(
    results: Sequence[ShearResult],
    labels: Sequence[str] | None = None,
    zoom_d: float | None = None,
) -> Figure:
    """u/V against z/d (left) and mu = tau/P (right) across the gap, one line per result.

    ``zoom_d``: show only the ``zoom_d`` grain diameters next to the moving wall.
    """
    fig, (ax_u, ax_m) = plt.subplots(1, 2, figsize=(9.0, 4.2), sharey=True)
    thresholds: dict[float, str] = {}  # mu(I -> 0) of each distinct law, with its symbol
    for k, r in enumerate(results):
        m = r.material
        lab = (
            labels[k]
            if labels is not None
            else (
                ("gravity" if r.gravity else "no gravity")
                + rf", $P_w/\rho g d={r.p_wall / (m.rho * m.g * m.d):.3g}$"
                + rf", $\mathcal{{N}}=n_{{eff}}={r.n_eff:g}$"
            )
        )
        if r.u is not None and r.v_wall > 0:
            (line,) = ax_u.plot(r.u / r.v_wall, r.z / m.d, lw=1.8, label=lab)
            if r.gravity and r.band_yield < r.gap:
                ax_u.axhline(r.z_yield / m.d, color=line.get_color(), lw=0.8, ls=":")
        ax_m.plot(r.mu, r.z / m.d, lw=1.5)
        thresholds.setdefault(float(r.law.mu_min), threshold_name(r.law))
    for k, (mu0, name) in enumerate(thresholds.items()):
        ax_m.axvline(
            mu0,
            color="0.5",
            lw=0.8,
            ls=("--", "-.", ":")[k % 3],
            label=rf"flow threshold {name}$={mu0:.3g}$",
        )
    ax_u.set_xlabel(r"$u/V$")
    ax_u.set_ylabel(r"$z/d$ (moving wall at the top)")
    ax_m.set_xlabel(r"$\mu=\tau/P$")
    if thresholds:
        ax_m.legend(fontsize=7, loc="lower right")
    for ax in (ax_u, ax_m):
        ax.grid(alpha=0.3)
    ax_u.set_xlim(0.0, 1.02)
    if zoom_d is not None and results:
        top = results[0].gap / results[0].material.d
        ax_u.set_ylim(top - zoom_d, top + 0.02 * zoom_d)
    ax_u.legend(fontsize=7, loc="lower right")
    fig.suptitle(
        "steady plane shear (dotted: yield height); "
        r"$\mathcal{N}=n_{eff}$: grains moving coherently, "
        r"$I=\dot\gamma d\sqrt{\mathcal{N}\rho_p/P}$",
        fontsize=10,
    )
    fig.tight_layout()
    return fig


def plot_band_curve(curves: Sequence[BandCurve], ax: Axes | None = None) -> Axes:
    """Band thickness / d against P_w / (rho g d) (log x), yield and 90 % definitions."""
    if ax is None:
        _, ax = plt.subplots(figsize=(5.0, 4.0))
    for k, c in enumerate(curves):
        color = f"C{k}"
        lab = rf"$\mathcal{{N}}={c.n_eff:g}$"
        ax.semilogx(
            c.p_wall_over_rho_g_d, c.band_yield_over_d, "-", color=color, label=f"yield ({lab})"
        )
        ax.semilogx(
            c.p_wall_over_rho_g_d,
            c.band_90_over_d,
            "--",
            color=color,
            label=f"90 % of the shear ({lab})",
        )
    if curves:
        ax.axhline(curves[0].gap_over_d, color="0.5", lw=0.8, ls=":", label="gap D")
    ax.set_xlabel(r"$P_w/(\rho g d)$")
    ax.set_ylabel(r"band thickness $/d$")
    ax.set_ylim(bottom=0.0)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7)
    return ax


def plot_chute_comparison(comparisons: Sequence[ChuteComparison], title: str = "") -> Figure:
    """DEM velocity profile against the continuum fits (one per pressure model) and the
    law's prediction; lengths in d, velocities in sqrt(g d)."""
    fig, ax = plt.subplots(figsize=(5.4, 4.6))
    c0 = comparisons[0]
    ax.plot(c0.u_dem, c0.zeta, "ko", ms=3.5, mfc="none", label="LAMMPS DEM")
    for k, c in enumerate(comparisons):
        ax.plot(
            c.u_fit,
            c.zeta,
            "-",
            color=f"C{k}",
            lw=1.6,
            label=f"fit, {c.pressure}: $I={c.i_fit:.3g}$, rms {c.rms_fit:.2g}",
        )
        if c.u_law is not None and c.i_law is not None:
            ax.plot(
                c.u_law,
                c.zeta,
                "--",
                color=f"C{k}",
                lw=1.2,
                label=f"law, {c.pressure}: $I={c.i_law:.3g}$, rms {c.rms_law:.2g}",
            )
    ax.axhline(c0.profile.h, color="0.5", lw=0.8, ls=":")
    ax.set_xlabel(r"$u/\sqrt{g d}$")
    ax.set_ylabel(r"height above the base $z/d$")
    ax.set_xlim(left=0.0)
    ax.set_ylim(bottom=0.0)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="upper left")
    ax.set_title(
        title
        or rf"chute flow $\alpha={c0.profile.alpha_deg:g}^\circ$, $h={c0.profile.h:g}\,d$ "
        rf"(DEM $I={c0.i_dem:.3g}$)",
        fontsize=10,
    )
    fig.tight_layout()
    return fig
