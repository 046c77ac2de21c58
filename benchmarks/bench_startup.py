"""Start-up: how long a user waits for a one-point command, in a fresh process (issue 16).

Each command runs as ``granflow ...`` in a new Python process, as a user would type it;
the time is the best of several runs (the first run of each, which may compile or
fill the file cache, is not counted). The baseline is ``python -c "import numpy"``,
timed in the same run: a command that does nothing but start up should cost about
that much, since the commands import only their own modules (granflow/cli/__init__.py,
COMMANDS) and ``--help`` and ``--version`` none.

Python writes the bytecode of the project's modules (``__pycache__``) in the warm-up
run, as it does for a user, even where the calling shell sets PYTHONDONTWRITEBYTECODE:
with it every timed run would compile all ~30 modules of a grain command from source
again (~40-60 ms on this machine).

Run: python benchmarks/bench_startup.py [--quick]
"""

from __future__ import annotations

import os
import subprocess
import sys
import time

from _report import ROOT, standalone, table

TITLE = "Start-up"
GRANFLOW = [sys.executable, "-c", "import sys; from granflow.cli import main; sys.exit(main())"]
BASELINE = [sys.executable, "-c", "import numpy"]
# (label, arguments, target in s or in units of the baseline)
COMMANDS: list[tuple[str, list[str], str]] = [
    ("granflow --version", ["--version"], "3x"),
    ("granflow --help", ["--help"], "3x"),
    (
        "granflow grain branches --mu 0.3:0.3:1",
        ["grain", "branches", "--mu", "0.3:0.3:1"],
        "1s",
    ),
    (
        "granflow grain transitions --e 0 --f 0 --json",
        ["grain", "transitions", "--e", "0", "--f", "0", "--json"],
        "1s",
    ),
    (
        "granflow incline --alpha 25 --h 0.01 --json",
        ["incline", "--alpha", "25", "--h", "0.01", "--json"],
        "1s",
    ),
    (
        "granflow fit --data cases/data/lammps_chute_mu_I_bulk.csv --law exponential --json",
        [
            "fit",
            "--data",
            "cases/data/lammps_chute_mu_I_bulk.csv",
            "--law",
            "exponential",
            "--json",
        ],
        "1s",
    ),
]


# the environment of a user's shell: bytecode written once, then read (module docstring)
ENV = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}


def _wall(cmd: list[str], repeat: int) -> tuple[float, int]:
    """Best wall time (s) of ``repeat`` runs after one warm-up run, and the exit status."""
    times, code = [], 0
    for k in range(repeat + 1):
        t0 = time.perf_counter()
        proc = subprocess.run(cmd, cwd=ROOT, env=ENV, capture_output=True, text=True, timeout=600)
        if k:
            times.append(time.perf_counter() - t0)
        code = proc.returncode
    return min(times), code


def measure(quick: bool = False) -> dict:
    """Best wall times of the baseline and of each command, alternated per round."""
    repeat = 2 if quick else 5
    base, _ = _wall(BASELINE, repeat)
    rows = []
    for label, args, target in COMMANDS:
        t, code = _wall([*GRANFLOW, *args], repeat)
        rows.append({"command": label, "wall_s": t, "exit": code, "target": target})
    base_after, _ = _wall(BASELINE, repeat)
    return {
        "baseline_s": min(base, base_after),
        "baseline_spread_s": abs(base - base_after),
        "repeat": repeat,
        "rows": rows,
    }


def _verdict(row: dict, base: float) -> str:
    target = row["target"]
    if target.endswith("x"):
        limit = float(target[:-1]) * base
        return f"{'met' if row['wall_s'] < limit else 'missed'} (< {target[:-1]}x the baseline)"
    limit = float(target[:-1])
    return f"{'met' if row['wall_s'] < limit else 'missed'} (< {limit:g} s wall)"


def render(r: dict) -> str:
    base = r["baseline_s"]
    rows = [
        [
            f"`{x['command']}`",
            f"{x['wall_s']:.3f} s",
            f"{x['wall_s'] / base:.2f}",
            _verdict(x, base) + ("" if x["exit"] == 0 else f"; exit status {x['exit']}"),
        ]
        for x in r["rows"]
    ]
    head = (
        "Fresh processes (bytecode written in the warm-up, as for a user: "
        f"PYTHONDONTWRITEBYTECODE dropped), best of {r['repeat']} after one warm-up run "
        "each. The baseline, "
        f'`python -c "import numpy"`, took {base:.3f} s (best of the runs before and after '
        f"the commands; they differed by {r['baseline_spread_s']:.3f} s).\n\n"
    )
    return head + table(["command", "wall", "ratio to the baseline", "target (issue 16)"], rows)


if __name__ == "__main__":
    standalone(measure, render, TITLE)
