"""Plots of transient runs: space-time u(z, t), profiles, and the hysteresis loop."""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.colors import Normalize
from matplotlib.figure import Figure
from numpy.typing import NDArray

from continuum.flows.transient import TransientResult
from continuum.material import Material


def _time_axis(t: NDArray[np.float64], log_time: bool | None) -> tuple[NDArray[np.float64], bool]:
    """Log time if asked, or by default when the snapshots span over two decades."""
    positive = t[t > 0.0]
    if log_time is None:
        log_time = positive.size > 2 and positive[-1] / positive[0] > 100.0
    log = bool(log_time) and positive.size > 1
    return (positive if log else t), log


def plot_space_time(
    result: TransientResult,
    material: Material,
    ax: Axes | None = None,
    *,
    log_time: bool | None = None,
) -> Axes:
    """Colour map of u(z, t) / sqrt(g d) against t (s) and z / d.

    By default time is logarithmic when the run spans more than two decades (start-up
    runs end with very long implicit steps); ``log_time`` forces the choice.
    """
    if ax is None:
        _, ax = plt.subplots(figsize=(6.4, 4.0), layout="constrained")
    t, log = _time_axis(result.t, log_time)
    u = result.u[result.t > 0.0] if log else result.u
    z = result.z / material.d
    vs = math.sqrt(material.g * material.d) if material.g > 0.0 else 1.0
    scaled = u / vs
    top = float(np.max(scaled)) if scaled.size and np.max(scaled) > 0.0 else 1.0
    mesh = ax.pcolormesh(t, z, scaled.T, shading="nearest", cmap="viridis",
                         norm=Normalize(0.0, top))  # fmt: skip
    if log:
        ax.set_xscale("log")
    ax.set_xlabel("time t (s)")
    ax.set_ylabel("height z / d")
    label = r"$u/\sqrt{g d}$" if material.g > 0.0 else "u (m/s)"
    ax.figure.colorbar(mesh, ax=ax, label=label)
    ax.set_title(f"u(z, t): {result.status}")
    return ax


def plot_profiles(
    result: TransientResult,
    material: Material,
    ax: Axes | None = None,
    *,
    n_profiles: int = 7,
    reference: NDArray[np.float64] | None = None,
) -> Axes:
    """Velocity profiles z/d against u/sqrt(g d) at snapshot times spread in log t."""
    if ax is None:
        _, ax = plt.subplots(figsize=(4.5, 4.0), layout="constrained")
    vs = math.sqrt(material.g * material.d) if material.g > 0.0 else 1.0
    z = result.z / material.d
    t = result.t
    positive = np.flatnonzero(t > 0.0)
    if positive.size:
        targets = np.geomspace(t[positive[0]], t[-1], n_profiles)
        picks = sorted({int(positive[np.argmin(np.abs(np.log(t[positive] / x)))]) for x in targets})
    else:
        picks = [len(t) - 1]
    colours = plt.cm.plasma(np.linspace(0.0, 0.85, len(picks)))
    for k, c in zip(picks, colours, strict=True):
        ax.plot(result.u[k] / vs, z, color=c, label=f"t = {t[k]:.3g} s")
    if reference is not None:
        ax.plot(reference / vs, z, "k--", lw=1.2, label="steady closed form")
    ax.set_xlabel(r"$u/\sqrt{g d}$" if material.g > 0.0 else "u (m/s)")
    ax.set_ylabel("height z / d")
    ax.legend(fontsize="small")
    return ax


def plot_hysteresis_loop(
    result: TransientResult,
    material: Material,
    ax: Axes | None = None,
    *,
    steady_branch: tuple[NDArray[np.float64], NDArray[np.float64]] | None = None,
) -> Axes:
    """Depth-averaged velocity against the slope along a ramp, with the thresholds.

    ``steady_branch`` = (alpha_deg, u_mean in m/s) of the steady flowing solutions,
    drawn as a reference line.
    """
    if ax is None:
        _, ax = plt.subplots(figsize=(5.0, 4.0), layout="constrained")
    hist = result.history
    vs = math.sqrt(material.g * material.d)
    alpha, um = hist.alpha_deg, hist.u_mean / vs
    rising = np.r_[True, np.diff(alpha) >= 0.0]
    ax.plot(alpha[rising], um[rising], ".", ms=2.5, color="tab:red", label="slope rising")
    ax.plot(alpha[~rising], um[~rising], ".", ms=2.5, color="tab:blue", label="slope falling")
    if steady_branch is not None:
        ax.plot(steady_branch[0], steady_branch[1] / vs, "k-", lw=0.8, label="steady flow")
    for key, style, text in (("mu_s_h", ":", r"$\tan^{-1}\mu_s(h)$"),
                             ("mu_d_h", "--", r"$\tan^{-1}\mu_d(h)$")):  # fmt: skip
        if key in result.thresholds:
            ax.axvline(math.degrees(math.atan(result.thresholds[key])), color="k", ls=style,
                       lw=1.0, label=text)  # fmt: skip
    ax.set_xlabel(r"slope $\alpha$ (deg)")
    ax.set_ylabel(r"depth-averaged velocity $\bar u/\sqrt{g d}$")
    ax.legend(fontsize="small")
    return ax


def transient_figure(
    result: TransientResult,
    material: Material,
    *,
    reference: NDArray[np.float64] | None = None,
    loop: bool = False,
    steady_branch: tuple[NDArray[np.float64], NDArray[np.float64]] | None = None,
) -> Figure:
    """Space-time map beside the profiles (constant slope) or the hysteresis loop (ramp).

    A ramp is drawn on a linear time axis, a start-up on a logarithmic one.
    """
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11.0, 4.2), layout="constrained")
    plot_space_time(result, material, ax=a1, log_time=None if not loop else False)
    if loop:
        plot_hysteresis_loop(result, material, ax=a2, steady_branch=steady_branch)
    else:
        plot_profiles(result, material, ax=a2, reference=reference)
    return fig


def save_figure(fig: Figure, path: str | Path) -> None:
    """Save to png, svg or pdf (by extension) and close the figure."""
    p = Path(path)
    if p.suffix.lower() not in (".png", ".svg", ".pdf"):
        msg = f"plot file {str(p)!r} must end in .png, .svg or .pdf"
        raise ValueError(msg)
    fig.savefig(p, dpi=150)
    plt.close(fig)
