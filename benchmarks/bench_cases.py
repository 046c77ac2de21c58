"""How long each teaching case takes, at full resolution and with ``--fast`` (issue 6).

Every case under ``cases/`` is run as ``granflow case run NAME [--fast] --out DIR`` in a
fresh process, as a user would, into a scratch folder. The time the user waits, and the
wall and CPU times recorded in its ``run.json``, are reported with its status. The
baseline is the same case at ``[fast]`` resolution, measured in the same run.

Run: python benchmarks/bench_cases.py [--quick]
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _report import standalone, table

from granflow import case_runner as cr

TITLE = "Teaching cases"
QUICK_CASES = ("phase_diagram", "rheology_fit")
GRANFLOW = [sys.executable, "-c", "import sys; from granflow.cli import main; sys.exit(main())"]


def measure(quick: bool = False) -> dict:
    """Wall and CPU seconds of every case, full and fast, from its run.json."""
    cases = [c for c in cr.discover() if not quick or c.name in QUICK_CASES]
    out: dict = {"cases": {}}
    with tempfile.TemporaryDirectory() as tmp:
        for case in cases:
            row = {}
            # full first: a cold file cache, if any, then costs the larger run
            for mode in ("fast",) if quick else ("full", "fast"):
                outdir = Path(tmp) / f"{case.name}-{mode}"
                cmd = [*GRANFLOW, "case", "run", case.name, "--out", str(outdir), "--quiet"]
                t0 = time.perf_counter()
                proc = subprocess.run(
                    cmd + (["--fast"] if mode == "fast" else []),
                    capture_output=True,
                    text=True,
                    timeout=3600,
                )
                waited = time.perf_counter() - t0
                run_json = outdir / "run.json"
                if not run_json.exists():  # refused before running: report, do not crash
                    last = (proc.stderr.strip().splitlines() or ["no output"])[-1]
                    rec = {
                        "wall_time_s": waited,
                        "cpu_time_s": 0.0,
                        "files": [],
                        "status": f"exit {proc.returncode}",
                        "message": last,
                    }
                else:
                    rec = json.loads(run_json.read_text())
                row[mode] = {
                    "command_s": waited,
                    "exit_status": proc.returncode,
                    "wall_s": rec["wall_time_s"],
                    "cpu_s": rec["cpu_time_s"],
                    "status": rec["status"],
                    "message": rec["message"],
                    "figures": sum(Path(f).suffix == ".png" for f in rec["files"]),
                }
            out["cases"][case.name] = {"summary": case.summary, **row}
    return out


def _cell(r: dict | None) -> str:
    if r is None:
        return "not run"
    text = f"{r['wall_s']:.1f} s (CPU {r['cpu_s']:.1f} s; command {r['command_s']:.1f} s)"
    return text if r["status"] == "ok" else f"{text}, **{r['status']}**: {r['message']}"


def render(r: dict) -> str:
    rows, total = [], {"fast": 0.0, "full": 0.0}
    for name, c in r["cases"].items():
        full, fast = c.get("full"), c.get("fast")
        ratio = f"{full['wall_s'] / fast['wall_s']:.1f}" if full and fast else ""
        rows.append([f"`{name}`", _cell(full), _cell(fast), ratio])
        for mode in total:
            total[mode] += c[mode]["wall_s"] if c.get(mode) else 0.0
    ok = sum(
        m["status"] == "ok" for c in r["cases"].values() for k, m in c.items() if k != "summary"
    )
    runs = sum(1 for c in r["cases"].values() for k in c if k != "summary")
    return (
        "Each case run once as `granflow case run NAME [--fast]`, in a fresh process, full "
        "resolution first. The first figure is the wall time recorded in the case's "
        "`run.json` (the computation and its figures); *command* is the time the user "
        "waits, interpreter start-up and imports included. CPU is the main process's time: "
        "`transitions_fig3` computes on one process per core, whose CPU is not counted. "
        "The baseline is the same case at `[fast]` resolution.\n\n"
        + table(["case", "full", "`--fast`", "full / fast"], rows)
        + f"\n\n{ok} of {runs} runs passed their physics checks. All cases: "
        f"{total['full']:.0f} s at full resolution, {total['fast']:.0f} s with `--fast`.\n"
    )


def main() -> None:
    standalone(measure, render, TITLE)


if __name__ == "__main__":
    main()
