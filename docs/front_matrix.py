"""The front-selection matrix of issue 13 (docs/fronts_three_layer.md, section 10).

Every run is `granflow front --scenario erodible --ejection on` with the grain-derived
rates and the options of its row; the slopes are the window means of
continuum.fronts.measure (the mean over the second half of the run, with spread and
drift). Rows: (e, f) = (0, 0) and (0.5, 0.25); four pile angles between atan(mu_d) + 2 deg
and min(atan mu_inf, atan mu_s) - 2 deg; feed (h_in = 2 and 4 d) and release triggers;
beds of 5 and 10 d; 800 cells, and 1600 cells for the grid check of the base row of each
angle. Results are appended to docs/data/front_matrix.csv row by row (an interrupted run
keeps what it computed; rows already in the file are skipped).

Run: python docs/front_matrix.py [--workers 2]   (about 20 min on 2 quiet cores)
     python docs/front_matrix.py --table          (the Markdown table of section 10)

The cycle matrix (section 11, docs/data/front_matrix_cycles.csv) reruns the same rows with
one snapshot per sqrt(d/g), so that the surges are resolved, and measures the whole-cycle
means (continuum.fronts.measure.CycleSlopes). The steep piles, whose surge cycles span
700-900 d, run on L = 2400 d to t = 500 with 2 400 cells (dx = 1 d); their grid check is
dx = 0.5 d on the base row. The gentle piles keep L = 400 d, 800 cells, t = 300.

Run: python docs/front_matrix.py --cycles [--workers 2]
     python docs/front_matrix.py --cycles --table

``--deposition grain`` runs a matrix with the single grain's own trapping time as the
deposition closure (section 12) into ``*_grain.csv`` beside the default's file.
"""

from __future__ import annotations

import argparse
import csv
import json
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

OUT = Path(__file__).parent / "data" / "front_matrix.csv"
OUT_CYCLES = Path(__file__).parent / "data" / "front_matrix_cycles.csv"
STEEP = {(0.0, 0.0): (20.0, 24.0), (0.5, 0.25): (16.0, 18.0)}
CYCLE_KEYS = (
    "front_cycles",
    "front_cycle_mean_deg",
    "front_cycle_mean_geometric_deg",
    "front_cycle_min_deg",
    "front_cycle_max_deg",
    "front_cycle_period",
    "front_cycle_drift_deg",
    "front_cycle_sem_deg",
    "front_cycle_means_deg",
    "front_cycle_phase_deg",
    "interface_cycle_mean_deg",
)
ANGLES = {(0.0, 0.0): (13.0, 16.7, 20.0, 24.0), (0.5, 0.25): (11.0, 13.5, 16.0, 18.0)}
KEYS = (
    "front_slope_mean_deg",
    "front_slope_mean_geometric_deg",
    "front_slope_sd_deg",
    "interface_slope_mean_deg",
    "interface_slope_sd_deg",
    "window_drift_deg",
    "window_snapshots",
    "front_speed",
    "exchange_number",
    "ejected_mass",
    "mass_error",
    "atan_mu_inf_deg",
    "atan_mu_d_deg",
    "measure_status",
    "status",
)


def rows() -> list[dict[str, object]]:
    out = []
    for (e, f), angles in ANGLES.items():
        for a in angles:
            for trig, h_in in (("feed", 2.0), ("feed", 4.0), ("release", 2.0)):
                for bed in (5.0, 10.0):
                    cells = [800, 1600] if (trig, h_in, bed) == ("feed", 2.0, 5.0) else [800]
                    for c in cells:
                        out.append(
                            {"e": e, "f": f, "alpha": a, "trigger": trig, "h_in": h_in}
                            | {"bed": bed, "cells": c}
                        )
    return out


def cycle_rows() -> list[dict[str, object]]:
    """The rows of :func:`rows` with the domain of the cycle matrix (module docstring);
    the steepest piles' grid rows come last, as they cost the most."""
    out, grid = [], []
    for r in rows():
        steep = r["alpha"] in STEEP[(r["e"], r["f"])]
        base = r["cells"] == 800
        if steep:
            row = r | {"length": 2400.0, "t_end": 500.0, "cells": 2400 if base else 4800}
        else:
            row = r | {"length": 400.0, "t_end": 300.0}
        (out if base else grid).append(row)
    return out + grid


def key(r: dict[str, object]) -> tuple[str, ...]:
    return tuple(str(float(r[k])) if k != "trigger" else str(r[k]) for k in rows()[0])


def run_one(
    r: dict[str, object], keys: tuple[str, ...] = KEYS, deposition: str = "bound"
) -> dict[str, object]:
    extra = ["--deposition", deposition]
    if "length" in r:
        snaps = int(float(r["t_end"])) + 1  # one a sqrt(d/g): the surges are resolved
        extra += ["--length", str(r["length"]), "--t-end", str(r["t_end"])]
    else:
        snaps = 81
    cmd = [
        sys.executable, "-m", "granflow", "front", "--scenario", "erodible",
        "--ejection", "on", "--e", str(r["e"]), "--f", str(r["f"]),
        "--alpha", str(r["alpha"]), "--trigger", str(r["trigger"]),
        "--bed", str(r["bed"]), "--cells", str(r["cells"]),
        "--snapshots", str(snaps), "--json", "--quiet", *extra,
    ]  # fmt: skip
    if r["trigger"] == "feed":  # a release has no feed: the CLI refuses --h-in there
        cmd += ["--h-in", str(r["h_in"])]
    p = subprocess.run(cmd, capture_output=True, text=True, check=False)
    try:
        d = json.loads(p.stdout)
    except json.JSONDecodeError:
        return r | {"status": f"failed: {p.stderr.strip().splitlines()[-1:]}"}
    out = dict(r)
    for k in keys:
        v = d.get(k)
        if k == "window_drift_deg":
            out["front_drift_deg"], out["interface_drift_deg"] = v if v else (None, None)
        else:
            out[k] = v
    return out


def _num(v: str, fmt: str = ".2f") -> str:
    return format(float(v), fmt) if v not in ("", "None") else "-"


def _read(path: Path) -> list[dict[str, str]]:
    with path.open() as fh:
        return list(csv.DictReader(fh))


def _lead(r: dict[str, str], key: str) -> tuple[str, str]:
    """The row's axes as Markdown cells, and the distance of ``key`` from atan(mu_inf)."""
    v = r[key]
    miss = _num(str(float(v) - float(r["atan_mu_inf_deg"])), "+.2f") if v else "-"
    axes = (
        f"| ({float(r['e']):g}, {float(r['f']):g}) | {float(r['alpha']):g} | {r['trigger']} "
        f"| {float(r['h_in']):g} | {float(r['bed']):g}"
    )
    return axes, miss


_TABLE = (
    ("cells", "cells", "s"),
    ("front (deg)", "front_slope_mean_deg", ".2f"),
    ("- atan mu_inf", None, ""),
    ("sd", "front_slope_sd_deg", ".2f"),
    ("drift", "front_drift_deg", ".2f"),
    ("geometric", "front_slope_mean_geometric_deg", ".2f"),
    ("interface (deg)", "interface_slope_mean_deg", ".2f"),
    ("drift", "interface_drift_deg", ".2f"),
    ("u_f", "front_speed", ".2f"),
    ("Ex", "exchange_number", ".2f"),
)
_CYCLE_TABLE = (
    ("L", "length", ".0f"),
    ("cells", "cells", "s"),
    ("cycles", "front_cycles", "s"),
    ("period", "front_cycle_period", ".0f"),
    ("cycle mean", "front_cycle_mean_deg", ".2f"),
    ("- atan mu_inf", None, ""),
    ("min", "front_cycle_min_deg", ".2f"),
    ("max", "front_cycle_max_deg", ".2f"),
    ("cycle drift", "front_cycle_drift_deg", ".2f"),
    ("sem", "front_cycle_sem_deg", ".2f"),
    ("phase", "front_cycle_phase_deg", ".2f"),
    ("window mean", "front_slope_mean_deg", ".2f"),
    ("window drift", "front_drift_deg", ".2f"),
    ("interface", "interface_cycle_mean_deg", ".2f"),
)


def _markdown(path: Path, columns: tuple[tuple[str, str | None, str], ...], lead: str) -> str:
    """One row per run: the axes, then ``columns`` (header, CSV key, format); the key None
    is the distance of ``lead`` from atan(mu_inf)."""
    heads = ["(e, f)", "alpha", "trigger", "h_in", "bed"] + [c[0] for c in columns]
    lines = ["| " + " | ".join(heads) + " |", "|---|--:|---|" + "--:|" * (len(heads) - 3)]
    for r in _read(path):
        axes, miss = _lead(r, lead)
        cells = [
            miss if key is None else (r[key] or "-") if fmt == "s" else _num(r[key], fmt)
            for _, key, fmt in columns
        ]
        lines.append(axes + " | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _with(path: Path, deposition: str) -> Path:
    """The CSV of the matrix with this deposition closure (the default's name for bound)."""
    return path if deposition == "bound" else path.with_name(f"{path.stem}_{deposition}.csv")


def table(deposition: str = "bound") -> str:
    """Markdown table of the CSV: one row per run, with the distance of the front's window
    mean from atan(mu_inf)."""
    return _markdown(_with(OUT, deposition), _TABLE, "front_slope_mean_deg")


def cycle_table(deposition: str = "bound") -> str:
    """Markdown table of the cycle matrix: whole-cycle and window means against atan(mu_inf)."""
    return _markdown(_with(OUT_CYCLES, deposition), _CYCLE_TABLE, "front_cycle_mean_deg")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--table", action="store_true", help="print the Markdown table and stop")
    ap.add_argument("--cycles", action="store_true", help="the cycle matrix (section 11)")
    ap.add_argument(
        "--deposition", choices=("bound", "grain"), default="bound", help="deposition closure"
    )
    args = ap.parse_args()
    if args.table:
        print(cycle_table(args.deposition) if args.cycles else table(args.deposition))
        return 0
    out_path, all_rows = (OUT_CYCLES, cycle_rows()) if args.cycles else (OUT, rows())
    out_path = _with(out_path, args.deposition)
    keys = KEYS + CYCLE_KEYS if args.cycles else KEYS
    out_path.parent.mkdir(parents=True, exist_ok=True)
    done = set()
    if out_path.exists():
        with out_path.open() as fh:
            done = {key(r) for r in csv.DictReader(fh)}
    todo = [r for r in all_rows if key(r) not in done]
    fields = list(all_rows[0]) + [k for k in keys if k != "window_drift_deg"]
    fields += ["front_drift_deg", "interface_drift_deg"]
    new = not out_path.exists()
    with out_path.open("a", newline="") as fh, ThreadPoolExecutor(args.workers) as ex:
        w = csv.DictWriter(fh, fieldnames=fields)
        if new:
            w.writeheader()
        for res in ex.map(lambda r: run_one(r, keys, args.deposition), todo):
            w.writerow(res)
            fh.flush()
            print(res, flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
