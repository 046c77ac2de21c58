"""How the liquid window of the single grain closes: Floquet multipliers and e* (issue 12).

Writes docs/figures/grain_floquet_end.png (the leading Floquet multiplier of the stable
period-one orbit against mu, through the end of the orbit, for several e at f = 0.25 and
at e = f = 0) and prints:

* the end of the stable period-one orbit (mu_p1), how it ends, and the multiplier there;
* the width w(e) = mu_p1 - mu_d of the stable window near the triple point, and e* from
  two routes: the bisection of core_grain.sweeps.triple_point, and a fit of
  w = A (e* - e)^beta to the measured widths.

Run: python docs/liquid_window.py   (about 2-4 minutes on one core)
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
from scipy.optimize import curve_fit

from core_grain.liquid_search import find_liquid
from core_grain.orbits import find_orbit
from core_grain.params import GrainParams
from core_grain.sweeps import liquid_window, triple_point
from core_grain.transition_points import bisect_mu_d, stable_end

OUT = Path(__file__).resolve().parent / "figures" / "grain_floquet_end.png"
CURVES = ((0.0, 0.0), (0.5, 0.25), (0.7, 0.25), (0.8, 0.25), (0.85, 0.25))


def multipliers(e: float, f: float):
    """mu_d, the last stable orbit, how it ends, and (mu, multiplier) along the branch."""
    p = GrainParams(e=e, f=f)
    orb = find_liquid(p).orbit
    mu_d, z = bisect_mu_d(p, orb.mu, orb.z, 1e-8)
    low = find_orbit(p.with_mu(mu_d), z)
    path = [low]
    top, kind = stable_end(p, low, 1e-8, path=path)
    return mu_d, top, kind, [(o.mu, o.leading) for o in path]


def plot(curves, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11.0, 5.0), layout="constrained")
    for (e, f), (mu_d, top, kind, rows) in curves.items():
        mu = np.array([r[0] for r in rows])
        lead = np.array([r[1] for r in rows])
        x = (top.mu - mu) / (top.mu - mu_d)
        keep = x > 0
        label = f"e={e:g}, f={f:g}: {kind}"
        (line,) = axes[0].plot(x[keep], lead.real[keep], ".-", lw=1.2, ms=4, label=label)
        axes[1].plot(x[keep], np.abs(lead[keep]), ".-", lw=1.2, ms=4, color=line.get_color())
    for ax in axes:
        ax.set_xscale("log")
        ax.invert_xaxis()
        ax.set_xlabel(r"$(\mu_{p1}-\mu)/(\mu_{p1}-\mu_d)$  (distance to the end)")
        ax.grid(alpha=0.3)
    axes[0].axhline(1.0, color="0.5", lw=0.8, ls=":")
    axes[0].axhline(-1.0, color="0.5", lw=0.8, ls=":")
    axes[0].set_ylabel(r"Re $m$, leading Floquet multiplier")
    axes[1].axhline(1.0, color="0.5", lw=0.8, ls=":")
    axes[1].set_ylabel(r"$|m|$")
    fig.legend(loc="outside lower center", ncols=3, fontsize=9)
    fig.suptitle("End of the stable period-one liquid orbit (single grain, j = 1/20)")
    fig.savefig(path, dpi=120)


def widths(es) -> list[tuple[float, float]]:
    rows = []
    for e in es:
        p = GrainParams(e=float(e), f=0.25)
        _lo, hi, _kind, orb = liquid_window(p, tol_mu=1e-9)
        if orb is None:
            continue
        mu_d, _z = bisect_mu_d(p, orb.mu, orb.z, 1e-10)
        rows.append((float(e), hi - mu_d))
    return rows


def main() -> None:
    t0 = time.perf_counter()
    curves = {}
    print("e     f     mu_d        mu_p1       end              multiplier at the end")
    for e, f in CURVES:
        curves[(e, f)] = mu_d, top, kind, rows = multipliers(e, f)
        lead = top.leading
        print(
            f"{e:<5} {f:<5} {mu_d:.8f}  {top.mu:.8f}  {kind:15s}  {lead.real:+.4f}{lead.imag:+.4f}j"
        )
    plot(curves, OUT)
    print(f"wrote {OUT}")
    rows = widths([0.8, 0.84, 0.86, 0.88, 0.89, 0.9, 0.905, 0.91, 0.911])
    print("e      w = mu_p1 - mu_d")
    for e, w in rows:
        print(f"{e:<6} {w:.4g}")
    e_arr, w_arr = np.array(rows).T
    near = e_arr >= 0.86

    def law(e, log_a, e_star, beta):
        return log_a + beta * np.log(np.maximum(e_star - e, 1e-12))

    popt, pcov = curve_fit(law, e_arr[near], np.log(w_arr[near]), p0=[0.0, 0.915, 2.0])
    err = np.sqrt(np.diag(pcov))
    print(
        f"fit w = A (e* - e)^beta over e >= 0.86: e* = {popt[1]:.4f} +- {err[1]:.4f}, "
        f"beta = {popt[2]:.2f} +- {err[2]:.2f}"
    )
    e_star, how = triple_point(GrainParams(f=0.25), 0.9, 0.95, tol=2e-4)
    print(f"bisection: e* = {e_star:.4f} ({how})")
    print(f"total {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
