"""Figures of the grain-derived rheology: the seed's figs. 4a, 4b and 6a.

Andreotti 2007 (EPL 79, 34001). Each ``plot_*`` function draws on an Axes (new figure
if None) and returns it; each ``save_*`` helper writes a file whose format follows its
extension (png, svg, pdf).
"""

from __future__ import annotations

from collections.abc import Sequence

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes

from core_grain.friction import Collapse, SteadyCurve, Transient
from core_grain.gas import GasSweep
from core_grain.spacing import SpacingSweep

_MARKERS = {0.15: "s", 0.30: "o", 0.45: "^"}
_COLORS = ("tab:blue", "tab:red", "tab:green", "tab:purple", "tab:orange", "tab:brown")


def _axes(ax: Axes | None, size=(6.0, 4.5)) -> Axes:
    if ax is None:
        _fig, ax = plt.subplots(figsize=size, layout="constrained")
    return ax


def plot_friction(
    curve: SteadyCurve,
    runs: Sequence[Transient],
    coll: Collapse | None = None,
    law=None,
    ax: Axes | None = None,
    every: int = 4,
) -> Axes:
    """Fig. 4a: mu_I = mu - v' against v; steady curve, transients, optional eq. (6) fit.

    ``every`` thins the transient points (one in ``every`` is drawn).
    """
    ax = _axes(ax)
    mus = sorted({r.mu for r in runs})
    for k, mu in enumerate(mus):
        sel = [r for r in runs if r.mu == mu]
        v = np.concatenate([r.v for r in sel])[::every]
        m = np.concatenate([r.mu_i for r in sel])[::every]
        ax.plot(
            v,
            m,
            _MARKERS.get(round(mu, 2), "o"),
            ms=3.5,
            mfc="none",
            mew=0.7,
            color=_COLORS[k % len(_COLORS)],
            label=rf"transients $\mu = {mu:.2f}$",
        )
    ax.plot(curve.v, curve.mu, "k-", lw=2, label="steady curve (branch 3)")
    if law is not None:
        vv = np.linspace(max(1e-3, 0.5 * curve.v[0]), 1.6 * curve.v[-1], 300)
        ax.plot(vv, law.mu(vv), "k--", lw=1, label=r"eq. (6) fit $\mu_d + \delta\mu e^{-I_d/v}$")
    if coll is not None and coll.status == "converged":
        ax.axvspan(coll.v_lo, coll.v_hi, color="0.9", zorder=0, label=f"collapse within {coll.tol}")
    ax.axhline(curve.mu_d, color="0.5", lw=0.8, ls=":")
    ax.axhline(curve.mu_inf, color="0.5", lw=0.8, ls=":")
    vmax = 2.0 * max(curve.v[-1], 1.0)
    ax.set_xlim(0.0, vmax)
    ax.set_ylim(-0.05, 0.8)
    ax.set_xlabel(r"coarse-grained velocity $v$  [$d\sqrt{Pd/m}$]")
    ax.set_ylabel(r"effective friction $\mu_I = \mu - \dot v$")
    ax.set_title(f"Effective friction (e = {curve.e:g}, f = {curve.f:g}); seed fig. 4a")
    ax.legend(fontsize=7, loc="upper left")
    return ax


def save_friction(curve, runs, path: str, coll=None, law=None) -> None:
    ax = plot_friction(curve, runs, coll, law)
    ax.figure.savefig(path, dpi=150)
    plt.close(ax.figure)


def plot_gas(sweep: GasSweep, ax: Axes | None = None) -> Axes:
    """Fig. 4b: ensemble mean of v' against mu, with standard errors and the fit mu - mu_g."""
    ax = _axes(ax)
    mu = np.array([q.mu for q in sweep.points])
    mean = np.array([q.mean for q in sweep.points])
    sem = np.array([q.sem for q in sweep.points])
    used = np.array([q.used_in_fit for q in sweep.points], dtype=bool)
    ax.errorbar(
        mu[used],
        mean[used],
        yerr=sem[used],
        fmt="o",
        mfc="none",
        color="k",
        capsize=2,
        label=rf"ensemble mean $\pm$ s.e. (M = {sweep.ensemble})",
    )
    if np.any(~used):
        ax.errorbar(
            mu[~used],
            mean[~used],
            yerr=sem[~used],
            fmt="o",
            color="0.6",
            mfc="none",
            capsize=2,
            label="not all runs gaseous (not fitted)",
        )
    if np.isfinite(sweep.mu_g):
        mm = np.linspace(min(mu.min(), sweep.mu_g), mu.max(), 50)
        ax.plot(
            mm,
            mm - sweep.mu_g,
            "k-",
            label=rf"$\langle\dot v\rangle = \mu - \mu_g$, $\mu_g = {sweep.mu_g:.3f}"
            rf"\pm{sweep.mu_g_err:.3f}$",
        )
    if np.isfinite(sweep.slope):
        mm = np.linspace(mu.min(), mu.max(), 50)
        ax.plot(
            mm,
            sweep.slope * (mm - sweep.mu_g_free),
            "k--",
            lw=0.8,
            label=rf"free slope {sweep.slope:.3f}, $\mu_g = {sweep.mu_g_free:.3f}$",
        )
    ax.axhline(0.0, color="0.5", lw=0.8, ls=":")
    ax.set_xlabel(r"shear stress ratio $\mu = \tau / P$")
    ax.set_ylabel(r"mean acceleration $\langle \dot v \rangle$  [$P d^2 / m$]")
    ax.set_title(f"Gaseous regime (e = {sweep.e:g}, f = {sweep.f:g}); seed fig. 4b")
    ax.legend(fontsize=8, loc="upper left")
    return ax


def save_gas(sweep: GasSweep, path: str) -> None:
    ax = plot_gas(sweep)
    ax.figure.savefig(path, dpi=150)
    plt.close(ax.figure)


def plot_spacing(sweeps: Sequence[SpacingSweep], ax: Axes | None = None) -> Axes:
    """Fig. 6a analogue: mu_d against mu_s as the line spacing lam varies.

    Each sweep is drawn with its mean ratio as the line mu_d = kappa mu_s.
    """
    ax = _axes(ax)
    top = 0.0
    for k, sw in enumerate(sweeps):
        ok = [q for q in sw.points if q.status == "converged"]
        ms = np.array([q.mu_s for q in ok])
        md = np.array([q.mu_d for q in ok])
        c = _COLORS[k % len(_COLORS)]
        ax.plot(ms, md, "o", color=c, mfc="none", label=f"e = {sw.e:g}, f = {sw.f:g}")
        for q in ok[:: max(1, len(ok) // 5)]:
            ax.annotate(
                rf"$\lambda$={q.lam:.2f}",
                (q.mu_s, q.mu_d),
                fontsize=6,
                color=c,
                xytext=(3, -8),
                textcoords="offset points",
            )
        if ms.size:
            top = max(top, float(ms.max()))
            xx = np.array([0.0, ms.max()])
            ax.plot(
                xx,
                sw.kappa * xx,
                "--",
                color=c,
                lw=0.8,
                label=rf"$\mu_d = {sw.kappa:.3f}\,\mu_s$ (mean ratio)",
            )
    ax.set_xlim(0.0, 1.05 * top if top else 1.0)
    ax.set_ylim(0.0, None)
    ax.set_xlabel(r"static friction $\mu_s = \tan(\arcsin(\lambda/2))$")
    ax.set_ylabel(r"dynamic friction $\mu_d$")
    ax.set_title(r"$\mu_d$ against $\mu_s$ over line spacings $\lambda$; seed fig. 6a")
    ax.legend(fontsize=8, loc="upper left")
    return ax


def save_spacing(sweeps: Sequence[SpacingSweep], path: str) -> None:
    ax = plot_spacing(sweeps)
    ax.figure.savefig(path, dpi=150)
    plt.close(ax.figure)
