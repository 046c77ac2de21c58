"""Rheology fit: the seed's fig. 5a, mu_I(I) from two LAMMPS chute flows, fitted by eq. (6).

Shows how a friction law mu_I(I) is measured: every depth bin of a steady chute flow is
one point (I, mu_I = tau / P). The seed's law, eq. (6), mu_d + dmu exp(-I_d / I), and the
Jop-Forterre-Pouliquen law are fitted by weighted least squares, first to every bin more
than 3 d above the base, then to the bulk only (also more than 3 d below the free
surface). Takes well under a second.

Run from the repository root: python cases/rheology_fit/run.py
(writes rheology_fit.png next to this file). Data: cases/data/, made by
cases/data/make_lammps_friction.py from tests/data/lammps/.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from continuum.laws.fitting import FitResult, fit_law
from granflow.cli.output import FIT_STATUS, coded_status
from granflow.io.friction_data import FrictionData, load_friction_data

DATA_DIR = Path(__file__).resolve().parents[1] / "data"

# Parameters
THETA_DEG = {"theta21": 21.0, "theta25": 25.0}  # inclinations of the two LAMMPS flows
LAWS = ("exponential", "jop")


@dataclass(frozen=True, eq=False)
class RheologyFit:
    """Both data tables and the fits of both laws to each."""

    data: FrictionData  # all bins > 3 d above the base
    bulk: FrictionData  # and > 3 d below the free surface
    fits: dict[str, FitResult]  # law -> fit to ``data``
    bulk_fits: dict[str, FitResult]  # law -> fit to ``bulk``


def run(quick: bool = False) -> RheologyFit:
    """Load the tables and fit both laws to each (``quick`` changes nothing: < 1 s)."""
    # Data
    data = load_friction_data(DATA_DIR / "lammps_chute_mu_I.csv")
    bulk = load_friction_data(DATA_DIR / "lammps_chute_mu_I_bulk.csv")
    # Fits
    fits = {law: fit_law(data.i, data.mu, data.sigma, law=law) for law in LAWS}
    bulk_fits = {law: fit_law(bulk.i, bulk.mu, bulk.sigma, law=law) for law in LAWS}
    return RheologyFit(data=data, bulk=bulk, fits=fits, bulk_fits=bulk_fits)


def check(result: RheologyFit) -> None:
    """Physics checks on the data and the fits; raises AssertionError if one fails."""
    for name, theta in THETA_DEG.items():
        mu = result.bulk.mu[np.asarray(result.bulk.series) == name]
        # Momentum balance of a steady uniform flow: tau / P = tan(theta) at every depth.
        # Measured: within 0.4 % (21 deg) and 0.7 % (25 deg) in the bulk.
        assert abs(np.mean(mu) / math.tan(math.radians(theta)) - 1.0) < 0.01, name

    tan21, tan25 = (math.tan(math.radians(t)) for t in THETA_DEG.values())
    for fit in (*result.fits.values(), *result.bulk_fits.values()):
        assert fit.success, fit.message
        # Both flows are steady, so each law must allow flow at 21 deg and not
        # saturate before 25 deg: mu_min < tan(21) and mu_max > tan(25).
        assert fit.law.mu_min < tan21 < tan25 < fit.law.mu_max, fit.law

    # The bulk is described by a local law within the scatter ...
    for fit in result.bulk_fits.values():
        assert fit.reduced_chi2 < 1.5, fit.message
        assert fit.p_value > 0.01, fit.message
        # ... which gives tan(theta) at each flow's mean I within 1 % (measured <= 0.7 %)
        for name, theta in THETA_DEG.items():
            m = np.asarray(result.bulk.series) == name
            mu_pred = float(fit.law.mu(np.mean(result.bulk.i[m])))
            assert abs(mu_pred / math.tan(math.radians(theta)) - 1.0) < 0.01, (name, fit.law)
    # ... but with the near-surface bins the data are not a function of I at all:
    # at the same I (within 0.01) the two flows differ in mu by more than 5 sigma.
    d = result.data
    s21, s25 = (np.asarray(d.series) == n for n in THETA_DEG)
    di = np.abs(d.i[s21][:, None] - d.i[s25][None, :])
    dmu = np.abs(d.mu[s21][:, None] - d.mu[s25][None, :])
    sig = np.hypot(d.sigma[s21][:, None], d.sigma[s25][None, :])
    assert np.any((di < 0.01) & (dmu > 5.0 * sig))
    for fit in result.fits.values():
        assert fit.reduced_chi2 > 2.0, fit.message


def plot(result: RheologyFit) -> Figure:
    """Fig. 5a for the LAMMPS flows: (a) all bins, (b) the bulk, with both laws."""
    import matplotlib.pyplot as plt

    from granflow.plotting.rheology import plot_fits

    fig, axes = plt.subplots(1, 2, figsize=(11.0, 4.4), sharey=True, layout="constrained")
    plot_fits(
        result.data,
        list(result.fits.values()),
        axes[0],
        title="(a) bins > 3 d above the base",
    )
    # the near-surface bins: in the full table but not in the bulk table
    in_bulk = set(zip(result.bulk.series, result.bulk.i, result.bulk.mu, strict=True))
    rows = zip(result.data.series, result.data.i, result.data.mu, strict=True)
    surface = np.array([row not in in_bulk for row in rows])
    plot_fits(
        result.bulk,
        list(result.bulk_fits.values()),
        axes[1],
        title="(b) bulk: also > 3 d below the free surface",
        excluded=result.data.select(surface),
    )
    axes[1].set_ylabel("")
    for ax in axes:
        for theta in THETA_DEG.values():
            tan = math.tan(math.radians(theta))
            ax.axhline(tan, color="0.7", lw=0.6, ls=":")
            ax.annotate(
                f"tan {theta:g}°",
                (0.99, tan),
                xycoords=("axes fraction", "data"),
                xytext=(0, 2),
                textcoords="offset points",
                ha="right",
                fontsize=7,
            )
    fig.suptitle("Effective friction of LAMMPS chute flows (seed fig. 5a)", fontsize=11)
    return fig


def write(result: RheologyFit, outdir: str | Path) -> list[Path]:
    """For ``granflow case run rheology_fit``: fits.csv (one row per fit) and the figure."""
    import csv

    import matplotlib.pyplot as plt

    out = Path(outdir)
    path = out / "fits.csv"
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["data", "law", "parameter", "value", "error", "reduced_chi2", "status"])
        for label, fits in (("all bins", result.fits), ("bulk", result.bulk_fits)):
            for law, fit in fits.items():
                for n, v, e in zip(fit.param_names, fit.values, fit.errors, strict=True):
                    w.writerow(
                        [
                            label,
                            law,
                            n,
                            f"{v:.6g}",
                            f"{e:.3g}",
                            f"{fit.reduced_chi2:.4g}",
                            fit.status,
                        ]
                    )
    fig = plot(result)
    fig_path = out / "rheology_fit.png"
    fig.savefig(fig_path, dpi=150)
    plt.close(fig)
    return [path, fig_path]


def report(result: RheologyFit) -> dict:
    """Status of every fit, for the runner's run.json."""
    # the fits' integer statuses as words, the codes kept (docs/cli.md)
    solvers = [
        {
            "name": f"{label}: {law}",
            **coded_status({"status": fit.status, "message": fit.message}, FIT_STATUS),
        }
        for label, fits in (("all bins", result.fits), ("bulk", result.bulk_fits))
        for law, fit in fits.items()
    ]
    results = {
        f"{label}_{law}": dict(zip(fit.param_names, fit.values, strict=True))
        for label, fits in (("all", result.fits), ("bulk", result.bulk_fits))
        for law, fit in fits.items()
    }
    return {"solvers": solvers, "results": results}


if __name__ == "__main__":
    result = run()
    check(result)
    for label, fits in (("all bins", result.fits), ("bulk", result.bulk_fits)):
        for law, fit in fits.items():
            pars = ", ".join(
                f"{n} = {v:.4g} ± {e:.2g}"
                for n, v, e in zip(fit.param_names, fit.values, fit.errors, strict=True)
            )
            print(f"{label:8s} {law:11s} {pars}; chi2/dof = {fit.reduced_chi2:.2f}")
    plot(result).savefig(Path(__file__).with_name("rheology_fit.png"), dpi=150)
