"""Plots of friction data and fitted laws mu(I): the seed's fig. 5a for any data.

Only this module (and the CLI) imports matplotlib. Functions draw on an Axes and
return it; they never show or save, except :func:`save_figure`, which takes a path.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from continuum.laws.fitting import FitResult
from granflow.io.friction_data import FrictionData

_LAW_LABEL = {
    "exponential": r"eq. (6): $\mu_d + \delta\mu\, e^{-I_d/I}$",
    "jop": r"JFP: $\mu_s + (\mu_2-\mu_s)/(I_0/I+1)$",
}
_MARKERS = ("o", "s", "^", "D", "v", "P", "X")
_SAVE_FORMATS = (".png", ".svg", ".pdf")


# the fit's parameter names as the symbols of the equations
_PARAM_SYMBOL = {
    "mu_d": r"\mu_d",
    "dmu": r"\delta\mu",
    "i_d": r"I_d",
    "mu_s": r"\mu_s",
    "mu_2": r"\mu_2",
    "i0": r"I_0",
}
_THETA_SERIES = re.compile(r"theta(\d+(?:\.\d+)?)")


def param_symbol(name: str) -> str:
    """Mathtext symbol of a fitted parameter (``dmu`` -> ``$\\delta\\mu$``); else the name."""
    return f"${_PARAM_SYMBOL[name]}$" if name in _PARAM_SYMBOL else name


def series_label(name: str) -> str:
    """Legend text of a data series: ``theta21`` -> ``θ = 21°`` (a chute angle), else the name."""
    m = _THETA_SERIES.fullmatch(name)
    return f"θ = {m.group(1)}°" if m else name


def _law_label(fit: FitResult) -> str:
    pars = ", ".join(
        f"{param_symbol(n)} = {v:.3g} ± {e:.2g}"
        for n, v, e in zip(fit.param_names, fit.values, fit.errors, strict=True)
    )
    return f"{_LAW_LABEL[fit.law_name]}\n{pars}"


def plot_friction_data(data: FrictionData, ax: Axes | None = None) -> Axes:
    """Data points mu_I(I) with error bars (one symbol per series).

    Parameters
    ----------
    data : FrictionData
        The points; ``sigma`` (if any) gives the error bars, ``series`` the symbols.
    ax : Axes or None
        Where to draw; a new figure if None.
    """
    if ax is None:
        _, ax = plt.subplots(figsize=(6.0, 4.2), layout="constrained")
    names = data.series_names or ("data",)
    labels = np.asarray(data.series) if data.series is not None else np.full(len(data), "data")
    for k, name in enumerate(names):
        m = labels == name
        yerr = None if data.sigma is None else data.sigma[m]
        ax.errorbar(
            data.i[m],
            data.mu[m],
            yerr=yerr,
            fmt=_MARKERS[k % len(_MARKERS)],
            ms=4,
            mfc="none",
            capsize=2,
            lw=0.8,
            label=series_label(str(name)),
        )
    ax.set_xlabel(r"inertial number $I$")
    ax.set_ylabel(r"$\mu_I = \tau/P$")
    return ax


def plot_excluded(data: FrictionData, ax: Axes, *, label: str = "not fitted") -> Axes:
    """Points left out of a fit, drawn as small grey symbols without error bars."""
    ax.plot(data.i, data.mu, "x", color="0.55", ms=4, label=label)
    return ax


def plot_fit_curve(
    fit: FitResult, ax: Axes, *, i_max: float | None = None, color: str | None = None
) -> Axes:
    """The fitted law mu(I) from I = 0 to ``i_max`` (default 1.2 x the data's largest I).

    The curve is solid over the data's I range and dashed outside it, where the fit
    is an extrapolation.
    """
    lo, hi = fit.i_range
    top = 1.2 * hi if i_max is None else float(i_max)
    inside = np.linspace(lo, hi, 200)
    (line,) = ax.plot(inside, fit.law.mu(inside), "-", color=color, lw=1.6, label=_law_label(fit))
    for seg in (np.linspace(top * 1e-4, lo, 100), np.linspace(hi, top, 100)):
        ax.plot(seg, fit.law.mu(seg), "--", color=line.get_color(), lw=1.0)
    return ax


def plot_fits(
    data: FrictionData,
    fits: Sequence[FitResult],
    ax: Axes | None = None,
    *,
    title: str = "",
    excluded: FrictionData | None = None,
) -> Axes:
    """Data with error bars and one or more fitted laws: the seed's fig. 5a.

    Parameters
    ----------
    data : FrictionData
        Measured points.
    fits : sequence of FitResult
        Fits to overlay.
    ax : Axes or None
        Where to draw; a new figure if None.
    title : str
        Axes title.
    excluded : FrictionData or None
        Points not used by the fits, shown in grey.
    """
    ax = plot_friction_data(data, ax)
    i_top = float(np.max(data.i))
    if excluded is not None and len(excluded):
        plot_excluded(excluded, ax)
        i_top = max(i_top, float(np.max(excluded.i)))
    colors = ("C3", "C2", "C4", "C5")
    for k, fit in enumerate(fits):
        plot_fit_curve(fit, ax, i_max=1.2 * i_top, color=colors[k % len(colors)])
    ax.set_xlim(0.0, 1.2 * i_top)
    if title:
        ax.set_title(title, fontsize=10)
    ax.legend(fontsize=7, loc="best")
    ax.grid(alpha=0.3)
    return ax


def save_figure(fig: Figure, path: str | Path) -> Path:
    """Save ``fig`` to ``path`` (png, svg or pdf by extension) and close it."""
    p = Path(path)
    if p.suffix.lower() not in _SAVE_FORMATS:
        msg = f"plot file {str(p)!r} has an unsupported extension: use one of {_SAVE_FORMATS}"
        raise ValueError(msg)
    fig.savefig(p, dpi=150)
    plt.close(fig)
    return p
