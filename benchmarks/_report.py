"""Shared helpers of the benchmark scripts: timing, machine facts and Markdown rendering.

Every ``bench_*.py`` module in this folder follows one protocol, so that
``python benchmarks/run_all.py`` can run them all and regenerate BENCHMARKS.md:

* ``TITLE``: the section heading in BENCHMARKS.md;
* ``measure(quick: bool = False) -> dict``: run the benchmark and return every measured
  figure as JSON-serialisable data (``quick`` shrinks the work to a smoke test of a few
  seconds; its figures are not meant to be quoted);
* ``render(results: dict) -> str``: the section body in Markdown, every number taken from
  ``results``;
* ``main()``, which ``standalone`` provides: measure and print the section.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import subprocess
import sys
import time
import timeit
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent


def best(fn: Callable[[], Any], number: int, repeat: int = 7) -> float:
    """Best time per call (s) over ``repeat`` runs of ``number`` calls."""
    return min(timeit.repeat(fn, number=number, repeat=repeat)) / number


def timed(fn: Callable[[], Any], repeat: int = 3) -> tuple[float, Any]:
    """Best wall time (s) over ``repeat`` calls, and the last result."""
    t_best, out = math.inf, None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        t_best = min(t_best, time.perf_counter() - t0)
    return t_best, out


def _git(*args: str) -> str:
    return subprocess.run(
        ["git", *args], cwd=ROOT, capture_output=True, text=True, check=True, timeout=10
    ).stdout.strip()


def git_revision() -> str:
    """Short git revision of the work tree, with ``+dirty`` if it has changes; "" outside git."""
    try:
        rev = _git("rev-parse", "--short", "HEAD")
        dirty = _git("status", "--porcelain", "--untracked-files=no")
    except (OSError, subprocess.SubprocessError):
        return ""
    return rev + ("+dirty" if dirty else "")


def machine() -> dict[str, Any]:
    """Facts that decide how far times from different runs compare."""
    import numpy as np
    import scipy

    return {
        "cores": os.cpu_count(),
        "load_average": round(os.getloadavg()[0], 2),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "platform": platform.platform(terse=True),
    }


def table(header: Sequence[str], rows: Sequence[Sequence[Any]]) -> str:
    """A Markdown table; cells are converted with ``str``."""
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    out += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(out)


def ms(seconds: float, digits: int = 3) -> str:
    """Seconds as milliseconds, e.g. ``0.184 ms``."""
    return f"{seconds * 1e3:.{digits}f} ms"


def sec(seconds: float, digits: int = 2) -> str:
    """Seconds, e.g. ``12.40 s``."""
    return f"{seconds:.{digits}f} s"


def standalone(
    measure: Callable[..., dict],
    render: Callable[[dict], str],
    title: str,
    argv: Sequence[str] | None = None,
) -> dict:
    """``main()`` of a benchmark script: measure, print the section, optionally save JSON."""
    ap = argparse.ArgumentParser(description=title)
    ap.add_argument("--quick", action="store_true", help="tiny sizes: a smoke test")
    ap.add_argument("--json", metavar="FILE", help="also write the measured figures here")
    args = ap.parse_args(argv)
    results = measure(quick=args.quick)
    print(f"## {title}\n\n{render(results)}")
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=1) + "\n")
    return results


if __name__ == "__main__":  # pragma: no cover
    sys.exit("this module is imported by the benchmark scripts")
