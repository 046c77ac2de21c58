"""Build the tidy (I, mu, sigma) tables of the LAMMPS chute flows, for the seed's fig. 5a.

Source: ``tests/data/lammps/profile_theta21.csv`` and ``profile_theta25.csv`` (see
``tests/data/lammps/README.md``): steady 3D discrete-element chute flows at 21 and 25
degrees, one row per depth bin of 0.5 d, with the measured stress ratio ``mu_stress``
= tau_xz / P_zz and the inertial number ``I_stress`` = gamma_dot d / sqrt(P_zz / rho_p).

Selection, the same for both flows:

* rows where ``I_stress`` is nan are dropped (the bins at the base and at the free
  surface, where the shear rate was not computed);
* bins within ``BASE_CUT`` = 3 d of the base (``zeta_from_base`` < 3) are dropped: the
  grains are layered there and the base slips;
* for the "bulk" table only, bins within ``SURFACE_CUT`` = 3 d of the free surface
  (``zeta_from_base`` > h - 3, h the flow thickness) are dropped too: there P -> 0 and I
  rises steeply at constant mu (see docs/rheology.md).

Uncertainty: ``sigma`` of a point is the sample standard deviation (ddof = 1) of
``mu_stress`` over the selected bins of its flow. A steady uniform flow has
tau / P = tan(theta) at every depth, so the scatter of mu within one flow is
measurement noise (finite time average, layering at the bin scale); all points of a
flow get the same sigma. Errors in I are not estimated.

Run from the repository root to regenerate ``cases/data/lammps_chute_mu_I.csv`` and
``cases/data/lammps_chute_mu_I_bulk.csv``::

    python cases/data/make_lammps_friction.py
"""

from __future__ import annotations

import csv
import io
import math
import re
from pathlib import Path

import numpy as np

from granflow.io.friction_data import FrictionData, write_friction_data

ROOT = Path(__file__).resolve().parents[2]
SOURCE_DIR = ROOT / "tests" / "data" / "lammps"
OUT_DIR = Path(__file__).resolve().parent
FLOWS = {"theta21": 21.0, "theta25": 25.0}
BASE_CUT = 3.0  # d: layered region above the rough base
SURFACE_CUT = 3.0  # d: low-pressure region below the free surface (bulk table only)


def read_profile(path: Path) -> tuple[dict[str, np.ndarray], float]:
    """Columns of a LAMMPS profile CSV, and the flow thickness h (d) from its header."""
    text = path.read_text()
    match = re.search(r"flow thickness h = .*?= ([0-9.]+) d", text)
    if match is None:
        msg = f"{path}: no 'flow thickness h = ... d' line in the header"
        raise ValueError(msg)
    body = [ln for ln in text.splitlines() if ln.strip() and not ln.startswith("#")]
    rows = list(csv.DictReader(io.StringIO("\n".join(body))))
    cols = {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}
    return cols, float(match.group(1))


def select(cols: dict[str, np.ndarray], h: float, surface_cut: float | None) -> np.ndarray:
    """Mask of the bins kept (see the module docstring)."""
    zeta = cols["zeta_from_base"]
    keep = np.isfinite(cols["I_stress"]) & np.isfinite(cols["mu_stress"]) & (zeta > BASE_CUT)
    if surface_cut is not None:
        keep &= zeta < h - surface_cut
    return keep


def build(surface_cut: float | None) -> tuple[FrictionData, list[str]]:
    """The tidy table over both flows and its provenance comment lines."""
    i_all, mu_all, s_all, series = [], [], [], []
    notes = []
    for name, theta in FLOWS.items():
        cols, h = read_profile(SOURCE_DIR / f"profile_{name}.csv")
        keep = select(cols, h, surface_cut)
        mu = cols["mu_stress"][keep]
        sigma = float(np.std(mu, ddof=1))
        i_all.extend(cols["I_stress"][keep])
        mu_all.extend(mu)
        s_all.extend([sigma] * mu.size)
        series.extend([name] * mu.size)
        notes.append(
            f"{name}: tan(theta)={math.tan(math.radians(theta)):.4f}, h={h:g} d, "
            f"{mu.size} bins, mean mu={np.mean(mu):.4f}, sigma={sigma:.4f}"
        )
    comments = [
        "LAMMPS chute flows (tests/data/lammps/profile_theta21.csv, profile_theta25.csv),",
        "columns I_stress -> I and mu_stress -> mu; one row per 0.5 d depth bin.",
        f"Dropped: rows with nan I; bins within {BASE_CUT:g} d of the base (layered).",
        (
            f"Dropped: bins within {surface_cut:g} d of the free surface."
            if surface_cut is not None
            else "Kept: the bins near the free surface."
        ),
        "sigma: sample std (ddof=1) of mu over the kept bins of each flow.",
        *notes,
        "Regenerate: python cases/data/make_lammps_friction.py",
    ]
    data = FrictionData(i=i_all, mu=mu_all, sigma=s_all, series=series, source="LAMMPS chute")
    return data, comments


OUTPUTS = {"lammps_chute_mu_I.csv": None, "lammps_chute_mu_I_bulk.csv": SURFACE_CUT}


def main(out_dir: Path = OUT_DIR) -> list[Path]:
    """Write both tables into ``out_dir``; returns their paths."""
    paths = []
    for fname, cut in OUTPUTS.items():
        data, comments = build(cut)
        path = Path(out_dir) / fname
        write_friction_data(path, data, comments)
        paths.append(path)
    return paths


if __name__ == "__main__":
    for p in main():
        print(f"wrote {p}")
