"""How long each teaching case takes, at full resolution and with ``--fast`` (issue 6).

Every case under ``cases/`` is run in this process through the case runner
(``continuum.case_runner.run_case``, what ``granflow case run NAME [--fast]`` calls) into
a scratch folder, and the wall and CPU times recorded in its ``run.json`` are reported
with its status. The baseline is the same case at ``[fast]`` resolution, measured in the
same run. Run: python benchmarks/bench_cases.py [--quick]
"""

from __future__ import annotations

import tempfile
from pathlib import Path

from _report import standalone, table

from continuum import case_runner as cr

TITLE = "Teaching cases"
QUICK_CASES = ("phase_diagram", "rheology_fit")


def measure(quick: bool = False) -> dict:
    """Wall and CPU seconds of every case, full and fast, from its run.json."""
    cases = [c for c in cr.discover() if not quick or c.name in QUICK_CASES]
    out: dict = {"cases": {}}
    with tempfile.TemporaryDirectory() as tmp:
        for case in cases:
            row = {}
            for mode in ("fast",) if quick else ("fast", "full"):
                fast = mode == "fast"
                run = cr.run_case(
                    case, case.defaults(fast), Path(tmp) / f"{case.name}-{mode}", fast=fast
                )
                row[mode] = {
                    "wall_s": run.record["wall_time_s"],
                    "cpu_s": run.record["cpu_time_s"],
                    "status": run.status,
                    "message": run.message,
                    "figures": len(run.figures),
                }
            out["cases"][case.name] = {"summary": case.summary, **row}
    return out


def _cell(r: dict | None) -> str:
    if r is None:
        return "not run"
    text = f"{r['wall_s']:.1f} s (CPU {r['cpu_s']:.1f} s)"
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
        "Each case run once through `continuum.case_runner.run_case` (what `granflow case run "
        "NAME [--fast]` calls), in one process, so the interpreter start-up and imports "
        "(about 1 s from the command line) are not included, and the wall time is the one "
        "recorded in the case's `run.json`, figures included. CPU is this process's time: "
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
