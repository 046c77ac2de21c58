"""Benchmark of the steady continuum flows (issue 4 targets).

* steady incline profile on 1,000 points (target < 1 ms), against the closed-form
  evaluation on the same grid as baseline;
* h_start / h_stop curves at 100 slopes (target < 0.1 s), against the bare numpy
  formula of the Forterre-Pouliquen inverse as baseline;
* for information: the flow rule on 5 x 20 (alpha, h) points and one plane-shear
  solve with gravity (root finding on tau);
* local threshold mu_d(z) (issue 14 targets): a steady profile on 1,000 points
  (target < 2 ms), calibrated on the Forterre-Pouliquen curve and exponential, against
  the same solve without a threshold in the same run; h_start + h_stop of the local
  profiles at 100 slopes (target < 50 ms) against the bare numpy formula.

Run: python benchmarks/bench_continuum_steady.py [--quick]
"""

from __future__ import annotations

import math

import numpy as np
from _report import best, ms, standalone, table

from continuum.flows.incline import flow_rule, incline_closed_form, solve_incline, threshold_curves
from continuum.flows.shear import solve_shear
from continuum.laws.nonlocal_threshold import CalibratedThreshold, ExponentialThreshold
from continuum.laws.thickness import ForterrePouliquen, PouliquenExponential, TabulatedThickness
from continuum.material import GLASS_BEADS, JOP_GLASS_BEADS

TITLE = "Steady continuum flows"


def measure(quick: bool = False) -> dict:
    """Best-of-``repeat`` times (s) of the steady solvers and of their baselines."""
    repeat, number = (2, 5) if quick else (7, 200)
    m, law = GLASS_BEADS, JOP_GLASS_BEADS
    h, alpha = 20 * m.d, 25.0
    i_flow = float(law.inverse(math.tan(math.radians(alpha))))
    z = np.linspace(0.0, h, 1000)
    out: dict = {"repeat": repeat, "profile": {}, "thresholds": {}}
    for pressure in ("modified", "hydrostatic"):
        t_solver = best(
            lambda p=pressure: solve_incline(alpha, h, law, m, pressure=p, z=z), number, repeat
        )
        t_closed = best(
            lambda p=pressure: incline_closed_form(z, alpha, h, i_flow, m, pressure=p),
            number,
            repeat,
        )
        out["profile"][pressure] = {"solver_s": t_solver, "closed_form_s": t_closed}

    alphas = np.linspace(15.0, 40.0, 100)
    fp = ForterrePouliquen(20.9, 32.76, 2 * m.d, kappa=0.9)
    hh = np.geomspace(1e-4, 5e-2, 40)
    tab = TabulatedThickness(tuple(hh), tuple(np.degrees(np.arctan(fp.tan_theta(hh)))), kappa=0.9)
    laws = {
        "Forterre–Pouliquen": fp,
        "Pouliquen 1999 exponential": PouliquenExponential(20.9, 32.76, 2 * m.d, kappa=0.9),
        "tabulated (40 points, PCHIP, bisection inverse)": tab,
    }
    t1, t2 = math.tan(math.radians(20.9)), math.tan(math.radians(32.76))

    def baseline() -> np.ndarray:
        t = np.tan(np.radians(alphas))
        return np.where((t > t1) & (t < t2), 2 * m.d * (t2 - t) / np.clip(t - t1, 1e-300, None), 0)

    out["threshold_baseline_s"] = best(baseline, 10 * number, repeat)
    for name, th in laws.items():
        out["thresholds"][name] = best(
            lambda th=th: threshold_curves(alphas, law, th, m), number, repeat
        )

    ra = np.array([22.0, 24.0, 26.0, 28.0, 30.0])
    hs = fp.h_stop(ra)[:, None] * np.geomspace(1.05, 30.0, 20)[None, :]
    out["flow_rule_s"] = best(lambda: flow_rule(ra, hs, law, fp, m), 1 if quick else 3, 3)
    rgd = m.rho * m.g * m.d
    out["shear_gravity_s"] = best(
        lambda: solve_shear(law, m, gap=40 * m.d, p_wall=10 * rgd, v_wall=0.05, gravity=True),
        1 if quick else 3,
        3,
    )
    out["nonlocal"] = _measure_nonlocal(m, law, alphas, number, repeat)
    out["nonlocal"]["uniform_threshold_s"] = out["profile"]["modified"]["solver_s"]
    out["nonlocal"]["threshold_baseline_s"] = out["threshold_baseline_s"]
    return out


def _measure_nonlocal(m, law, alphas: np.ndarray, number: int, repeat: int) -> dict:
    """Steady profiles with a local threshold (1,000 points) and its h_start + h_stop."""
    fp = ForterrePouliquen(20.9, 32.76, 0.825e-3)
    hs = float(fp.h_stop(25.0))
    z = np.linspace(0.0, 3.0 * hs, 1000)
    profiles = {
        "calibrated on Forterre–Pouliquen": CalibratedThreshold(fp),
        "exponential, lambda = 3 d": ExponentialThreshold(
            math.tan(math.radians(20.9)),
            math.tan(math.radians(32.76)) - math.tan(math.radians(20.9)),
            3 * m.d,
        ),
    }
    out: dict = {"profile_s": {}, "curves_s": {}, "h_over_h_stop": 3.0}
    out["uniform_same_grid_s"] = best(
        lambda: solve_incline(25.0, 3.0 * hs, law, m, z=z), number, repeat
    )
    for name, thr in profiles.items():
        out["profile_s"][name] = best(
            lambda t=thr: solve_incline(25.0, 3.0 * hs, law, m, z=z, threshold=t), number, repeat
        )
        out["curves_s"][name] = best(
            lambda t=thr: (t.h_start(alphas), t.h_stop(alphas)), number, repeat
        )
    return out


def _render_nonlocal(nl: dict) -> list[list[str]]:
    base = nl["uniform_same_grid_s"]
    rows = []
    for name, t in nl["profile_s"].items():
        rows.append(
            [
                f"steady incline profile with a local threshold ({name}), 1,000 points, "
                f"h = {nl['h_over_h_stop']:g} h_stop",
                ms(t),
                "< 2 ms (issue 14)",
                f"same solve without a threshold {ms(base)} (ratio {t / base:.1f})",
            ]
        )
    tb = nl["threshold_baseline_s"]
    for name, t in nl["curves_s"].items():
        rows.append(
            [
                f"h_start + h_stop at 100 slopes, local threshold ({name})",
                ms(t, 4),
                "< 50 ms (issue 14)",
                f"bare numpy formula {ms(tb, 4)} (ratio {t / tb:.0f})",
            ]
        )
    return rows


def render(r: dict) -> str:
    rows = []
    for pressure, label in (("modified", "modified pressure"), ("hydrostatic", "hydrostatic")):
        p = r["profile"][pressure]
        rows.append(
            [
                f"steady incline profile, 1,000 points, {label}",
                ms(p["solver_s"]),
                "< 1 ms",
                f"closed form on the same grid {ms(p['closed_form_s'])} "
                f"(ratio {p['solver_s'] / p['closed_form_s']:.0f})",
            ]
        )
    base = r["threshold_baseline_s"]
    for name, t in r["thresholds"].items():
        rows.append(
            [
                f"h_start + h_stop at 100 slopes, {name}",
                ms(t),
                "< 0.1 s",
                f"bare numpy formula {ms(base, 4)} (ratio {t / base:.0f})",
            ]
        )
    rows.append(
        [
            "flow rule, 5 slopes x 20 thicknesses",
            f"{ms(r['flow_rule_s'], 1)} ({r['flow_rule_s'] / 100 * 1e6:.0f} µs/point)",
            "",
            "",
        ]
    )
    rows.append(
        [
            "plane shear with gravity, imposed V (Brent on tau), 201 points",
            ms(r["shear_gravity_s"], 1),
            "",
            "",
        ]
    )
    if "nonlocal" in r:
        rows.extend(_render_nonlocal(r["nonlocal"]))
    return (
        f"Best of {r['repeat']} repeats.\n\n"
        + table(["what", "measured", "target (issue 4)", "baseline in the same run"], rows)
        + "\n"
    )


def main() -> None:
    standalone(measure, render, TITLE)


if __name__ == "__main__":
    main()
