"""mu_d against mu_s as the line spacing varies: is mu_d proportional to mu_s? (seed fig. 6a)

The seed argues that mu_s sets the energy gap a grain must jump, so that mu_d should be
proportional to mu_s (Andreotti 2007, EPL 79, 34001, "Non-local effects", fig. 6a). Here
the single-grain model is asked directly: the spacing lam of the line grains changes the
depth of the hollows, mu_s = tan(asin(lam / 2)), and mu_d is the lower end of the liquid
branch. The ratio kappa = mu_d / mu_s is what the continuum thickness laws use. About 5 s
at full resolution, the (e2, f2) comparison sweep included, and 1 s with --fast
(measured: BENCHMARKS.md, "Teaching cases").

Run: granflow case run spacing_fig6a [--fast] [--set compare=false]
"""

from __future__ import annotations

import csv
import itertools
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from scipy.optimize import brentq

from core_grain.spacing import SpacingSweep, spacing_sweep
from granflow.case_runner import Parameter

PARAMETERS = {
    "e": Parameter("float", "1", "normal restitution coefficient", lo=0.0, hi=1.0),
    "f": Parameter("float", "1", "Coulomb friction coefficient of the contacts", 0.0, 10.0),
    "j": Parameter("float", "1", "moment of inertia I / (m d^2)", 0.0, 1.0, lo_open=True),
    "lam_min": Parameter("float", "d", "smallest line spacing", 1.0, 2.0, hi_open=True),
    "lam_max": Parameter("float", "d", "largest line spacing", 1.0, 2.0, hi_open=True),
    "n_lam": Parameter("int", "1", "number of spacings", 1, 1000),
    "n_scan": Parameter("int", "1", "points of the scan in mu", 4, 10_000),
    "tol_mu": Parameter("float", "1", "bisection tolerance on mu_d", 1e-9, 1e-2),
    "rel_tol": Parameter(
        "float", "1", "tolerance on the constancy of mu_d / mu_s", 0.0, 1.0, lo_open=True
    ),
    "compare": Parameter("bool", "1", "also sweep (e2, f2)"),
    "e2": Parameter("float", "1", "restitution of the comparison sweep", 0.0, 1.0),
    "f2": Parameter("float", "1", "contact friction of the comparison sweep", 0.0, 10.0),
}


def validate(params: dict[str, Any]) -> None:
    """Cross-parameter checks."""
    if not params["lam_min"] <= params["lam_max"]:
        msg = "lam_min must not exceed lam_max"
        raise ValueError(msg)


@dataclass(frozen=True, eq=False)
class SpacingFig6a:
    params: dict[str, Any]
    sweeps: list[SpacingSweep]


def run(params: dict[str, Any], fast: bool = False, progress=None) -> SpacingFig6a:
    """mu_s and mu_d over the spacings, for (e, f) and optionally (e2, f2)."""
    p = params
    lams = np.linspace(p["lam_min"], p["lam_max"], p["n_lam"])
    pairs = [(p["e"], p["f"])] + ([(p["e2"], p["f2"])] if p["compare"] else [])
    sweeps = []
    for e, f in pairs:
        label = f"spacings (e={e:g}, f={f:g})"
        sweeps.append(
            spacing_sweep(
                e,
                f,
                lams,
                j=p["j"],
                tol_mu=p["tol_mu"],
                n_scan=p["n_scan"],
                rel_tol=p["rel_tol"],
                progress=None if progress is None else (lambda i, n, lb=label: progress(i, n, lb)),
            )
        )
    return SpacingFig6a(dict(params), sweeps)


def mu_d_closed_form(lam: float) -> float:
    """mu_d at e = 0, f = 0 while the grain slides from hollow to hollow (lam <~ 1.1).

    Root of mu lam k^2 / (1 - k^2) + cos(theta_h) + mu lam / 2 = sqrt(1 + mu^2),
    k = cos(2 theta_h): the post-collision energy just lifts the grain over the next top.
    """
    th = math.asin(lam / 2.0)
    k2 = math.cos(2.0 * th) ** 2
    return float(
        brentq(
            lambda mu: (
                mu * lam * k2 / (1 - k2) + math.cos(th) + mu * lam / 2 - math.sqrt(1 + mu**2)
            ),
            1e-9,
            math.tan(th),
            xtol=1e-14,
        )
    )


def check(result: SpacingFig6a) -> None:
    """Physics checks; raises AssertionError naming the first one that fails."""
    for sw in result.sweeps:
        assert sw.status == "converged", sw.message
        ok = [q for q in sw.points if q.status == "converged"]
        for q in sw.points:
            # mu_s is the geometry of the hollow (seed fig. 1d)
            assert abs(q.mu_s - math.tan(math.asin(q.lam / 2))) < 1e-12, f"mu_s at {q.lam}"
        for q in ok:
            # hysteresis: a moving grain keeps moving below the threshold that starts it
            assert 0.0 < q.mu_d < q.mu_s, f"mu_d={q.mu_d} not in (0, mu_s) at lam={q.lam}"
        # deeper hollows, higher threshold
        md = [q.mu_d for q in ok]
        assert all(b > a for a, b in itertools.pairwise(md)), "mu_d must grow with lam"
        if sw.e == 0.0 and sw.f == 0.0:
            for q in ok:
                if q.lam <= 1.05:  # the grain slides from hollow to hollow: closed form
                    mu_c = mu_d_closed_form(q.lam)
                    assert abs(q.mu_d - mu_c) < 2 * q.tol_mu + 1e-9, f"mu_d at {q.lam}"


def _fmt(x: Any) -> Any:
    return f"{x:.10g}" if isinstance(x, float) else x


def write(result: SpacingFig6a, outdir: str | Path) -> list[Path]:
    """spacing.csv and fig6a.png."""
    from granflow.plotting.grain_rheology import save_spacing

    out = Path(outdir)
    path = out / "spacing.csv"
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["e", "f", "lam", "mu_s", "mu_d", "ratio", "status"])
        for sw in result.sweeps:
            for q in sw.points:
                w.writerow(
                    [
                        sw.e,
                        sw.f,
                        *(_fmt(float(x)) for x in (q.lam, q.mu_s, q.mu_d, q.ratio)),
                        q.status,
                    ]
                )
    save_spacing(result.sweeps, str(out / "fig6a.png"))
    return [path, out / "fig6a.png"]


def report(result: SpacingFig6a) -> dict[str, Any]:
    solvers = []
    sweeps = []  # one entry per (e, f): a list, since "e=0,f=0" is no key of the JSON dialect
    for sw in result.sweeps:
        key = f"e={sw.e:g},f={sw.f:g}"
        solvers.append(
            {
                "name": f"spacing sweep {key}",
                "status": sw.status,
                "message": sw.message,
                "points": [
                    {"lam": q.lam, "status": q.status, "message": q.message} for q in sw.points
                ],
            }
        )
        d = sw.as_dict()
        d.pop("points")
        for k, v in d.items():
            if isinstance(v, float) and not math.isfinite(v):
                d[k] = None
        sweeps.append(d)
    return {"solvers": solvers, "results": {"sweeps": sweeps}}


if __name__ == "__main__":
    import sys

    from granflow.cli import main

    sys.exit(main(["case", "run", "spacing_fig6a", *sys.argv[1:]]))
