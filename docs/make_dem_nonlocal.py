"""The LAMMPS chute flows (21 and 25 deg, h ~ 21 d) against the steady incline with a
uniform and with a local threshold (issue 14); prints the numbers of docs/continuum.md.

Law: the seed's eq. (6) fitted (``fit_law``, weighted) to the DEM's bulk (I, mu) bins,
``cases/data/lammps_chute_mu_I_bulk.csv``. Thresholds:

* uniform: the fitted law as it is;
* thickness law, derived: the Forterre–Pouliquen curve below as a thickness law, with the
  default ``thickness_model="arrest"`` and with ``"threshold"`` (layer-wide mu_d(h));
* local, derived: ``CalibratedThreshold`` on a Forterre–Pouliquen curve with
  tan theta_1 = mu_d and tan theta_2 = mu_d + dmu of the fitted law (the glass beads have
  theta_2 = atan mu_2) and L = 1.65 d (the glass beads' L / d = 0.825 / 0.5), base;
* local, fitted: ``ExponentialThreshold`` on the law's range, lambda fitted to both
  profiles (``fit_decay_length``).

Run from the repository root: ``python docs/make_dem_nonlocal.py`` (3 s).
"""

from __future__ import annotations

from pathlib import Path

from continuum.laws.nonlocal_threshold import CalibratedThreshold, ExponentialThreshold
from granflow.io.chute_data import (
    compare_chute_threshold,
    dem_shape_spread,
    fit_decay_length,
    load_chute_dem,
    surface_velocity_error,
)

ROOT = Path(__file__).resolve().parents[1]


def models():
    """The fitted law, the profiles, and the three threshold models (name -> threshold)."""
    d = load_chute_dem(
        ROOT / "cases" / "data" / "lammps_chute_mu_I_bulk.csv", ROOT / "tests" / "data" / "lammps"
    )
    law, profiles, fp = d.law, d.profiles, d.stop_curve
    lam, _ = fit_decay_length(list(profiles.values()), law)
    thresholds = {
        "uniform": None,
        "local FP (derived)": CalibratedThreshold(fp),
        f"local exp (fitted lambda = {lam:.3g} d)": ExponentialThreshold(
            law.mu_min, law.mu_max - law.mu_min, lam
        ),
    }
    return law, profiles, fp, lam, thresholds


def main() -> None:
    law, profiles, fp, lam, thresholds = models()
    print(f"law: mu_d={law.mu_d:.4f} dmu={law.dmu:.4f} I_d={law.i_d:.4f}")
    print(
        f"FP curve: theta_1={fp.theta_1_deg:.3f} deg theta_2={fp.theta_2_deg:.3f} deg "
        f"L={fp.length:.3f} d; "
        f"h_stop(21)={float(fp.h_stop(21.0)):.2f} d, h_stop(25)={float(fp.h_stop(25.0)):.2f} d"
    )
    spread = dem_shape_spread(profiles[21], profiles[25])
    print(f"DEM shape spread 21 vs 25 deg: {spread:.4f}")
    for a, p in profiles.items():
        print(f"  {a} deg: u_s error from the bulk mu scatter {surface_velocity_error(p, law):.4f}")
    runs = [(name, {"threshold": thr}) for name, thr in thresholds.items()]
    runs[1:1] = [
        (f"thickness FP (derived), {m}", {"thickness": fp, "thickness_model": m})
        for m in ("arrest", "threshold")
    ]
    for name, kw in runs:
        for a, p in profiles.items():
            c = compare_chute_threshold(p, law, **kw)
            print(
                f"{name:38s} {a} deg: u_s {c.u_surface_model:7.3f} (DEM {c.u_surface_dem:.3f}, "
                f"ratio {c.u_surface_model / c.u_surface_dem:.3f}), shape rms {c.shape_rms:.4f}, "
                f"u_mean/u_s {c.mean_over_surface_model:.3f} (DEM "
                f"{c.mean_over_surface_dem:.3f}), static base {c.z_static:.2f} d"
            )
    h = {a: p.h for a, p in profiles.items()}
    print(f"h/h_stop of the derived FP curve: 21 deg {h[21] / float(fp.h_stop(21.0)):.2f}, "
          f"25 deg {h[25] / float(fp.h_stop(25.0)):.1f}; fitted lambda {lam:.3f} d")  # fmt: skip


if __name__ == "__main__":
    main()
