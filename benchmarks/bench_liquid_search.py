"""The complete liquid search against the search it replaced (issue 12).

``core_grain.transition_points.transitions`` looks for the liquid orbit from several
starts (summit, pushes, neighbours), follows the stable orbit to its end and bisects
mu_inf with runs of 2000 grains. The baseline, measured in the same run, is the search it
replaced (``benchmarks/legacy_transitions.py``: one push on a grid of mu, 200-grain
runs), which misses liquid windows. The issue's bound: at e = f = 0 the complete search
is at most 2x slower than the baseline.

Run alone: ``python benchmarks/bench_liquid_search.py`` (about a minute).
"""

from __future__ import annotations

import legacy_transitions
from _report import standalone, table, timed

from core_grain.params import GrainParams
from core_grain.transition_points import transitions

TITLE = "Liquid search (transitions)"

POINTS = (
    {"e": 0.0, "f": 0.0},
    {"e": 0.5, "f": 0.25, "j": 0.1},
    {"e": 0.8, "f": 0.25},
)


def _label(kw: dict) -> str:
    return ", ".join(f"{k} = {v:g}" for k, v in kw.items())


def measure(quick: bool = False) -> dict:
    rows = []
    for kw in POINTS[:1] if quick else POINTS:
        repeat = 3 if kw == POINTS[0] and not quick else 1
        p = GrainParams(**kw)
        t_new, new = timed(lambda p=p: transitions(p), repeat)
        t_old, old = timed(lambda p=p: legacy_transitions.transitions(p), repeat)
        rows.append(
            {
                "params": kw,
                "repeat": repeat,
                "new_s": t_new,
                "legacy_s": t_old,
                "ratio": t_new / t_old,
                "new": {"status": new.status, "mu_d": new.mu_d, "mu_inf": new.mu_inf},
                "legacy": {"status": old.status, "mu_d": old.mu_d, "mu_inf": old.mu_inf},
                "start": new.start,
            }
        )
    return {"rows": rows}


def _fmt(x: dict) -> str:
    if x["status"] != "converged":
        return x["status"]
    return f"mu_d = {x['mu_d']:.6f}, mu_inf = {x['mu_inf']:.4f}"


def render(r: dict) -> str:
    body = table(
        ["transitions at", "complete search", "baseline (push only)", "ratio", "found"],
        [
            [
                _label(x["params"]),
                f"{x['new_s']:.2f} s",
                f"{x['legacy_s']:.2f} s",
                f"**{x['ratio']:.2f}**",
                f"{_fmt(x['new'])} (start: {x['start']}); baseline: {_fmt(x['legacy'])}",
            ]
            for x in r["rows"]
        ],
    )
    return (
        "The baseline is the search that the complete one replaced, run in the same process "
        "(`benchmarks/legacy_transitions.py`). Best of 3 at e = f = 0, one run elsewhere. "
        "The issue's bound is a ratio of at most 2 at e = f = 0. At e = 0.5 the complete "
        "search also follows the orbit to its flip and bisects mu_inf with 2000-grain "
        "runs (the baseline: 200); at e = 0.8 the baseline finds no liquid state.\n\n" + body
    )


def main() -> None:
    standalone(measure, render, TITLE)


if __name__ == "__main__":
    main()
