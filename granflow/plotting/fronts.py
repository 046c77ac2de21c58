"""Plots of avalanche fronts: space-time diagram, profiles, slopes, GIF animation.

Only this module and the CLI import matplotlib. Functions draw on an Axes and
return it; :func:`save_front_figure` and :func:`animate_front` take a path.
Lengths in grain diameters d, times in sqrt(d/g).
"""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.animation import FuncAnimation, PillowWriter
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from continuum.fronts.scenarios import ScenarioResult
from continuum.fronts.scheme import FrontRun

_SAVE_FORMATS = (".png", ".svg", ".pdf")


def plot_space_time(
    run: FrontRun, ax: Axes | None = None, x_front: np.ndarray | None = None
) -> Axes:
    """Flowing thickness h(x, t) as colour, with the measured front x_f(t) if given."""
    if ax is None:
        ax = plt.figure(figsize=(6, 4)).add_subplot()
    mesh = ax.pcolormesh(run.x, run.times, run.h, shading="nearest", cmap="viridis")
    ax.figure.colorbar(mesh, ax=ax, label=r"$h$ ($d$)")
    if x_front is not None:
        ax.plot(x_front, run.times, "w--", lw=1.2, label=r"front $x_f(t)$")
        ax.legend(loc="upper left", fontsize=8)
    ax.set_xlabel(r"$x$ along the incline ($d$)")
    ax.set_ylabel(r"$t$ ($\sqrt{d/g}$)")
    ax.set_title("space-time diagram of the flowing layer")
    return ax


def plot_profiles(run: FrontRun, ax: Axes | None = None, n: int = 5) -> Axes:
    """Bed b and free surface b + h at ``n`` times (normal to the incline)."""
    if ax is None:
        ax = plt.figure(figsize=(6, 3.5)).add_subplot()
    ks = np.unique(np.linspace(0, run.times.size - 1, n).round().astype(int))
    colors = plt.cm.plasma(np.linspace(0.0, 0.85, ks.size))
    for k, c in zip(ks, colors, strict=True):
        ax.plot(run.x, run.b[k] + run.h[k], color=c, lw=1.3, label=f"$t$ = {run.times[k]:.0f}")
        if np.any(run.b[k] > 0):
            ax.plot(run.x, run.b[k], color=c, lw=0.9, ls=":")
    ax.set_xlabel(r"$x$ along the incline ($d$)")
    ax.set_ylabel(r"height above the base ($d$)")
    ax.set_title(r"free surface $b+h$ (solid) and static bed $b$ (dotted)")
    ax.legend(fontsize=7, ncol=2)
    return ax


def plot_slopes(result: ScenarioResult, ax: Axes | None = None) -> Axes:
    """Measured slope angles atan(tan(alpha) - d/dx) over time, with atan(mu_inf), atan(mu_d)."""
    if ax is None:
        ax = plt.figure(figsize=(6, 3.5)).add_subplot()
    m, rh = result.measurement, result.model.rheology
    deg = np.degrees(np.arctan(m.front_slope_series))
    ax.plot(m.times, deg, "o-", ms=3, label="free surface at the front")
    if np.any(np.isfinite(m.interface_slope_series)):
        ax.plot(
            m.times,
            np.degrees(np.arctan(m.interface_slope_series)),
            "s-",
            ms=3,
            label="static/flowing interface",
        )
    ax.axhline(
        math.degrees(math.atan(rh.mu_inf)), color="C3", ls="--", label=r"$\arctan\mu_\infty$"
    )
    ax.axhline(math.degrees(math.atan(rh.law.mu_min)), color="C2", ls="--", label=r"$\arctan\mu_d$")
    ax.axhline(result.model.alpha_deg, color="0.5", ls=":", label=r"incline $\alpha$")
    ax.set_xlabel(r"$t$ ($\sqrt{d/g}$)")
    ax.set_ylabel("slope angle (deg)")
    ax.set_title("measured slopes (thin-layer stress ratios)")
    ax.legend(fontsize=7)
    return ax


def front_figure(result: ScenarioResult) -> Figure:
    """Three panels: space-time diagram, profiles, slopes (plus the travelling wave if any)."""
    fig, axes = plt.subplots(3, 1, figsize=(7, 10), constrained_layout=True)
    plot_space_time(result.run, axes[0], result.measurement.x_front)
    plot_profiles(result.run, axes[1])
    if result.wave is not None:
        w = result.wave
        x_tip = result.measurement.x_front[-1] + w.distance(0.5 * w.h_inf)
        s = np.linspace(0.0, min(w.s[-1], x_tip), 400)
        axes[1].plot(x_tip - s, w.thickness(s), "k--", lw=1, label="travelling wave (ODE)")
        axes[1].legend(fontsize=7, ncol=2)
    plot_slopes(result, axes[2])
    return fig


def save_figure(fig: Figure, path: str | Path) -> Path:
    """Save ``fig`` to ``path`` (png, svg or pdf by extension) and close it."""
    p = Path(path)
    if p.suffix.lower() not in _SAVE_FORMATS:
        msg = f"plot file {str(p)!r} has an unsupported extension: use one of {_SAVE_FORMATS}"
        raise ValueError(msg)
    fig.savefig(p, dpi=120)
    plt.close(fig)
    return p


def save_front_figure(result: ScenarioResult, path: str | Path) -> Path:
    """:func:`front_figure` saved to ``path``."""
    return save_figure(front_figure(result), path)


def animate_front(run: FrontRun, path: str | Path, fps: int = 10) -> Path:
    """GIF of the free surface and bed over time (matplotlib PillowWriter)."""
    p = Path(path)
    if p.suffix.lower() != ".gif":
        msg = f"animation file {str(p)!r} must end in .gif"
        raise ValueError(msg)
    fig, ax = plt.subplots(figsize=(7, 3.2), constrained_layout=True)
    top = float(np.max(run.b + run.h)) * 1.1 or 1.0
    ax.set_xlim(run.x[0], run.x[-1])
    ax.set_ylim(0.0, top)
    ax.set_xlabel(r"$x$ along the incline ($d$)")
    ax.set_ylabel(r"height ($d$)")
    (bed,) = ax.plot([], [], color="0.4", lw=1.0, label="static bed $b$")
    (surf,) = ax.plot([], [], color="C0", lw=1.5, label="free surface $b+h$")
    fill = [ax.fill_between(run.x, 0, run.b[0], color="0.8")]
    title = ax.set_title("")
    ax.legend(loc="upper right", fontsize=8)

    def update(k: int) -> tuple:
        bed.set_data(run.x, run.b[k])
        surf.set_data(run.x, run.b[k] + run.h[k])
        fill[0].remove()
        fill[0] = ax.fill_between(run.x, 0, run.b[k], color="0.8")
        title.set_text(f"t = {run.times[k]:.1f} sqrt(d/g)")
        return bed, surf, title

    anim = FuncAnimation(fig, update, frames=run.times.size, blit=False)
    anim.save(p, writer=PillowWriter(fps=fps))
    plt.close(fig)
    return p
