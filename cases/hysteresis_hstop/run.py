"""Hysteresis on an incline: h_start and h_stop curves, the flow rule, and a slow slope ramp.

A layer at rest starts to flow only above mu_s(h); a flowing layer stops only below
mu_d(h) = kappa mu_s(h). The case draws h_start(alpha) and h_stop(alpha)
(continuum.flows.incline.threshold_curves), the flow rule Fr against h / h_stop(alpha)
(continuum.flows.incline.flow_rule, Pouliquen 1999) for the Jop law, and a FiPy run
(continuum.flows.transient.solve_incline_transient with a SlopeRamp) in which the slope rises
slowly and falls again, tracing the hysteresis loop. ``thickness_model`` chooses how the
thickness law acts on the flowing layer: "arrest" (the default; the layer flows on the law
alone and mu_d(h), mu_s(h) decide where it stops and starts) or "threshold" (the law's
threshold is mu_d(h) in the whole layer). About 6 s at full resolution, 2 s with --fast
(measured: BENCHMARKS.md, "Teaching cases").

Run: granflow case run hysteresis_hstop [--fast] [--set kappa=0.8]
"""

from __future__ import annotations

import csv
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from continuum.flows.incline import (
    FlowRule,
    ThresholdCurves,
    flow_rule,
    incline_states,
    solve_incline,
    threshold_curves,
)
from continuum.flows.transient import (
    SlopeRamp,
    TransientOptions,
    TransientResult,
    solve_incline_transient,
)
from continuum.laws.rheology import JopLaw
from continuum.laws.thickness import ForterrePouliquen
from continuum.material import Material
from granflow.case_runner import Parameter

_ANGLE = (0.0, 90.0, True, True)
# Parameters (values and [fast] overrides in case.toml)
PARAMETERS = {
    "d": Parameter("float", "m", "grain diameter", 0.0, 1.0, lo_open=True),
    "rho_p": Parameter("float", "kg/m^3", "grain density", 0.0, 1e5, lo_open=True),
    "phi": Parameter("float", "1", "packing fraction", 0.0, 1.0, True, True),
    "g": Parameter("float", "m/s^2", "gravity", 0.0, 1e3, lo_open=True),
    "n_eff": Parameter("float", "1", "effective number N of the inertial number", 1.0, 1e4),
    "mu_s": Parameter("float", "1", "Jop law: friction at I -> 0", 0.0, 10.0),
    "mu_2": Parameter("float", "1", "Jop law: friction at I -> infinity", 0.0, 10.0),
    "i0": Parameter("float", "1", "Jop law: inertial-number scale", 0.0, 100.0, lo_open=True),
    "theta_1": Parameter("float", "deg", "thick-layer limit of the stop curve", *_ANGLE),
    "theta_2": Parameter("float", "deg", "thin-layer limit of the stop curve", *_ANGLE),
    "thickness_l": Parameter("float", "d", "length scale L of the stop curve", 0.0, 1e4, True),
    "kappa": Parameter("float", "1", "mu_d(h) / mu_s(h)", 0.0, 1.0, lo_open=True),
    "thickness_model": Parameter(
        "str", "-", "how the thickness law acts", choices=("arrest", "threshold")
    ),
    "alpha_min": Parameter("float", "deg", "smallest slope of the curves", *_ANGLE),
    "alpha_max": Parameter("float", "deg", "largest slope of the curves", *_ANGLE),
    "n_alpha": Parameter("int", "1", "number of slopes of the curves", 2, 10000),
    "rule_alphas": Parameter("float_list", "deg", "slopes of the flow rule", 0.0, 90.0),
    "ratio_min": Parameter("float", "1", "smallest h / h_stop of the flow rule", 1.0, 1e4, True),
    "ratio_max": Parameter("float", "1", "largest h / h_stop of the flow rule", 1.0, 1e4, True),
    "n_ratio": Parameter("int", "1", "thicknesses per slope of the flow rule", 3, 1000),
    "h_over_d": Parameter("float", "d", "thickness of the layer on the ramp", 1.0, 1e4),
    "ramp_low": Parameter("float", "deg", "slope at the start and end of the ramp", *_ANGLE),
    "ramp_high": Parameter("float", "deg", "highest slope of the ramp", *_ANGLE),
    "ramp_time": Parameter("float", "s", "duration of the ramp", 0.0, 1e5, lo_open=True),
    "n_cells": Parameter("int", "1", "finite volumes across the layer", 4, 2000),
    "dt_max": Parameter("float", "s", "largest time step of the ramp", 0.0, 10.0, lo_open=True),
}


def make_model(params: dict[str, Any]) -> tuple[Material, JopLaw, ForterrePouliquen]:
    """Material, Jop law and Forterre-Pouliquen stop curve of the parameters."""
    m = Material(d=params["d"], rho_p=params["rho_p"], phi=params["phi"], g=params["g"])
    law = JopLaw(params["mu_s"], params["mu_2"], params["i0"])
    fp = ForterrePouliquen(
        params["theta_1"], params["theta_2"], params["thickness_l"] * m.d, "stop", params["kappa"]
    )
    return m, law, fp


def validate(params: dict[str, Any]) -> None:
    """Cross-parameter checks; the ramp must cross both thresholds of its layer."""
    for lo, hi in (
        ("mu_s", "mu_2"),
        ("theta_1", "theta_2"),
        ("alpha_min", "alpha_max"),
        ("ratio_min", "ratio_max"),
        ("ramp_low", "ramp_high"),
    ):
        if not params[lo] < params[hi]:
            msg = f"{lo}={params[lo]} and {hi}={params[hi]}: {lo} must be smaller than {hi}"
            raise ValueError(msg)
    m, law, fp = make_model(params)
    h = params["h_over_d"] * m.d
    a_d = math.degrees(math.atan(float(fp.mu_d(h))))
    a_s = math.degrees(math.atan(float(fp.mu_s(h))))
    if not params["ramp_low"] < a_d or not a_s < params["ramp_high"]:
        msg = (
            f"ramp_low={params['ramp_low']}, ramp_high={params['ramp_high']}: the ramp must "
            f"start below atan mu_d(h)={a_d:.4g} deg and rise above atan mu_s(h)={a_s:.4g} deg "
            f"(h = {params['h_over_d']:g} d)"
        )
        raise ValueError(msg)
    a_max = math.degrees(math.atan(law.mu_max))
    if params["ramp_high"] >= a_max:
        msg = f"ramp_high={params['ramp_high']} is out of range: it must be below {a_max:.4g} deg"
        raise ValueError(msg)
    fs = fp.h_stop(np.array(params["rule_alphas"]))
    if not np.all((fs > 0) & np.isfinite(fs)):
        msg = (
            f"rule_alphas={params['rule_alphas']} is out of range: every slope must lie "
            f"between theta_1={params['theta_1']} and theta_2={params['theta_2']} deg"
        )
        raise ValueError(msg)


@dataclass(frozen=True, eq=False)
class Hysteresis:
    """Threshold curves, states around them, flow rules and the ramp."""

    params: dict[str, Any]
    material: Material
    law: JopLaw
    thickness: ForterrePouliquen
    curves: ThresholdCurves
    probes: list[dict[str, Any]]  # states just below / above h_start and h_stop
    rules: dict[str, FlowRule]  # "modified", "hydrostatic"
    ramp: TransientResult
    steady_branch: tuple[np.ndarray, np.ndarray]  # alpha (deg), u_mean (m/s) of steady flow


def _probe_states(params: dict[str, Any], law: JopLaw, fp: ForterrePouliquen, alphas) -> list:
    """A layer 2 % thinner or thicker than h_start (from rest) and h_stop (flowing)."""
    rows = []
    for a in alphas:
        h_start, h_stop = float(fp.h_start(a)), float(fp.h_stop(a))
        for curve, h_c, key in (("h_start", h_start, 0), ("h_stop", h_stop, 1)):
            if not (math.isfinite(h_c) and h_c > 0):
                continue
            for factor in (0.98, 1.02):
                st = incline_states(float(a), factor * h_c, law, fp, params["thickness_model"])
                rows.append(
                    {"alpha_deg": float(a), "curve": curve, "h_over_h_curve": factor,
                     "state": st[key], "mu_s_h": st[2], "mu_d_h": st[3]}
                )  # fmt: skip
    return rows


def run(
    params: dict[str, Any],
    fast: bool = False,
    progress: Callable[[int, int, str], None] | None = None,
) -> Hysteresis:
    """Curves, probes and flow rules (steady, closed-form speed), then the FiPy ramp."""
    # Model
    m, law, fp = make_model(params)
    # Steady: thresholds and flow rule
    alphas = np.linspace(params["alpha_min"], params["alpha_max"], params["n_alpha"])
    curves = threshold_curves(alphas, law, fp, m)
    rule_a = np.array(params["rule_alphas"])
    probes = _probe_states(params, law, fp, rule_a)
    ratios = np.geomspace(params["ratio_min"], params["ratio_max"], params["n_ratio"])
    hh = fp.h_stop(rule_a)[:, None] * ratios[None, :]
    kw = {"n_eff": params["n_eff"], "thickness_model": params["thickness_model"]}
    rules = {
        p: flow_rule(rule_a, hh, law, fp, m, pressure=p, **kw) for p in ("modified", "hydrostatic")
    }
    if progress is not None:
        progress(1, 2, "steady curves and flow rule")
    # Transient: slope up then down, layer of thickness h
    h = params["h_over_d"] * m.d
    ramp = SlopeRamp(params["ramp_low"], params["ramp_high"], params["ramp_time"])
    res = solve_incline_transient(
        m, law, alpha_deg=ramp, h=h, n_cells=params["n_cells"], n_eff=params["n_eff"],
        thickness=fp, t_end=params["ramp_time"],
        options=TransientOptions(dt_max=params["dt_max"]),
        thickness_model=params["thickness_model"],
    )  # fmt: skip
    # Steady flowing branch at the same h, the reference for the falling part of the loop
    a_d = math.degrees(math.atan(float(fp.mu_d(h))))
    a_br = np.linspace(a_d + 1e-3, params["ramp_high"], 60)
    u_br = np.array(
        [
            solve_incline(
                float(a),
                h,
                law,
                m,
                thickness=fp,
                n_eff=params["n_eff"],
                z=[0.0, h],
                thickness_model=params["thickness_model"],
            ).u_mean
            for a in a_br
        ]
    )
    if progress is not None:
        progress(2, 2, "transient ramp")
    return Hysteresis(dict(params), m, law, fp, curves, probes, rules, res, (a_br, u_br))


def beta_thick(params: dict[str, Any]) -> float:
    """Thick-layer slope of Fr against h/h_stop: beta = (2/5) sqrt(phi/N) I_0 L/d."""
    return 0.4 * math.sqrt(params["phi"] / params["n_eff"]) * params["i0"] * params["thickness_l"]


def froude_closed_form(result: Hysteresis) -> np.ndarray:
    """Hydrostatic Fr = (2/5) sqrt(phi/N) I h/d, I = I_0 (tan a - mu_t) / (mu_2 - tan a).

    Exact for the Jop law (uniform I, docs/continuum.md "Flow rule"). The flowing
    threshold mu_t is the stop curve's tan theta_1 ("arrest") or mu_d(h) ("threshold").
    With theta_1 = atan mu_s and theta_2 = atan mu_2 this is Fr = beta h / h_stop
    ("arrest") and Fr = beta (h/L)(h - h_stop) / (h_stop (1 + h/L)) ("threshold"),
    beta = (2/5) sqrt(phi/N) I_0 L / d.
    """
    p, m, fp, law = result.params, result.material, result.thickness, result.law
    r = result.rules["hydrostatic"]
    t = np.tan(np.radians(r.alpha_deg))[:, None]
    mu_t = fp.mu_d(r.h) if p["thickness_model"] == "threshold" else fp.tan_1
    i_flow = law.i0 * (t - mu_t) / (law.mu_2 - t)
    return 0.4 * math.sqrt(m.phi / p["n_eff"]) * i_flow * r.h / m.d


def affine_fit(rule: FlowRule) -> tuple[float, float, float]:
    """Least-squares Fr = beta h/h_stop - gamma over all flowing points: beta, gamma, R^2."""
    ok = rule.state == "flowing"
    x, y = rule.h_over_h_stop[ok], rule.froude[ok]
    a = np.c_[x, np.ones_like(x)]
    (beta, c), *_ = np.linalg.lstsq(a, y, rcond=None)
    r2 = 1.0 - float(np.sum((a @ [beta, c] - y) ** 2)) / float(np.sum((y - y.mean()) ** 2))
    return float(beta), float(-c), r2


def ramp_thresholds(result: Hysteresis) -> tuple[float, float]:
    """atan mu_s(h) and atan mu_d(h) (deg) of the ramped layer."""
    th = result.ramp.thresholds
    return math.degrees(math.atan(th["mu_s_h"])), math.degrees(math.atan(th["mu_d_h"]))


def falling_branch_deviation(result: Hysteresis) -> tuple[float, float]:
    """u_mean / u_steady - 1 on the falling branch at the step nearest the probe angle.

    The probe angle is halfway between atan mu_s(h) and the top of the ramp.
    """
    p, hist = result.params, result.ramp.history
    a_s, _ = ramp_thresholds(result)
    falling = (hist.t > 0.5 * p["ramp_time"]) & hist.flowing
    if not np.any(falling):
        return math.inf, math.nan
    target = 0.5 * (a_s + p["ramp_high"])
    idx = np.nonzero(falling)[0]
    k = int(idx[np.argmin(np.abs(hist.alpha_deg[idx] - target))])
    a_br, u_br = result.steady_branch
    u_ref = float(np.interp(hist.alpha_deg[k], a_br, u_br))
    return float(hist.u_mean[k]) / u_ref - 1.0, float(hist.alpha_deg[k])


def check(result: Hysteresis) -> None:
    """Physics checks; raises AssertionError naming the first one that fails."""
    p, fp, c = result.params, result.thickness, result.curves
    # Curves: h_start >= h_stop (kappa <= 1); both inverses of their thresholds
    both = np.isfinite(c.h_start) & np.isfinite(c.h_stop)
    assert np.all(c.h_start[both] >= c.h_stop[both]), "h_start < h_stop somewhere"
    tan_a = np.tan(np.radians(c.alpha_deg))
    for name, hc, mu in (("h_stop", c.h_stop, fp.mu_d), ("h_start", c.h_start, fp.mu_s)):
        ok = np.isfinite(hc) & (hc > 0)
        assert np.any(ok), f"{name}: no finite positive value on the slopes of the case"
        err = np.max(np.abs(mu(hc[ok]) - tan_a[ok]))
        assert err < 1e-12, f"{name}: |mu(h(alpha)) - tan(alpha)| = {err:.3g}"
        assert np.all(np.diff(hc[ok]) <= 0.0), f"{name}(alpha) must decrease with alpha"
    # A layer at rest starts only above mu_s(h); a flowing layer stops only below mu_d(h)
    for row in result.probes:
        thin = row["h_over_h_curve"] < 1.0
        expected = "static" if thin else "flowing"
        assert row["state"] == expected, (
            f"alpha={row['alpha_deg']} deg, h = {row['h_over_h_curve']} {row['curve']}: state "
            f"{row['state']}, expected {expected}"
        )
    # Flow rule: the hydrostatic Froude numbers follow the closed form
    cf = froude_closed_form(result)
    rh, rm = result.rules["hydrostatic"], result.rules["modified"]
    assert np.all(rm.state == "flowing"), "a flow-rule point above h_stop is not flowing"
    err = float(np.max(np.abs(rh.froude - cf) / cf))
    assert err < 1e-10, f"hydrostatic Fr differs from the closed form by {err:.3g}"
    # ... the surface correction makes every layer faster ...
    assert np.all(rm.froude > rh.froude), "modified Fr must exceed hydrostatic Fr"
    # ... and the points of all slopes collapse on a line Fr = beta h/h_stop - gamma
    # whose slope is the thick-layer beta = (2/5) sqrt(phi/N) I_0 L/d (Pouliquen 1999)
    beta, _, r2 = affine_fit(rm)
    b_th = beta_thick(p)
    assert r2 > 0.99, f"flow rule not linear: R^2 = {r2:.4f}"
    assert abs(beta / b_th - 1.0) < 0.05, (
        f"flow-rule slope {beta:.4g} vs (2/5)sqrt(phi/N)I0 L/d={b_th:.4g}"
    )
    # Ramp: one start above atan mu_s(h), one arrest below atan mu_d(h), in that order
    r = result.ramp
    assert r.status == "completed", f"ramp: {r.status}: {r.message}"
    kinds = [e.kind for e in r.events]
    assert kinds == ["start", "arrest"], f"ramp events {kinds}, expected start then arrest"
    a_s, a_d = ramp_thresholds(result)
    start, arrest = r.events
    rate = 2.0 * (p["ramp_high"] - p["ramp_low"]) / p["ramp_time"]  # deg/s
    assert a_s < start.alpha_deg <= a_s + rate * p["dt_max"] + 1e-9, (
        f"start at {start.alpha_deg:.4f} deg, atan mu_s(h) = {a_s:.4f} deg"
    )
    assert start.t < 0.5 * p["ramp_time"] < arrest.t, (
        "start must be on the rise, arrest on the fall"
    )
    assert a_d - 1.0 < arrest.alpha_deg <= a_d, (
        f"arrest at {arrest.alpha_deg:.4f} deg, atan mu_d(h) = {a_d:.4f} deg"
    )
    hist = r.history
    rising = hist.t < 0.5 * p["ramp_time"]
    assert np.all(hist.u_mean[rising & (hist.alpha_deg < a_s)] == 0.0), "flow before the start"
    # the falling branch follows the steady flowing solution, lagging above it by the time
    # the layer needs to decelerate (measured 1.3 % at 0.117 deg/s, 5.8 % at 0.467 deg/s;
    # 1.4 % and 6.3 % with "threshold"; probed halfway between atan mu_s(h) and the top of
    # the ramp)
    rel, a_probe = falling_branch_deviation(result)
    assert 0.0 < rel < 0.1, f"falling branch at {a_probe:.3f} deg off the steady flow by {rel:.3g}"
    # momentum balance of every step
    imb = float(np.max(hist.momentum_imbalance / np.maximum(np.abs(hist.driving), 1e-300)))
    assert imb < 1e-6, f"momentum imbalance {imb:.3g} of the driving"


def write(result: Hysteresis, outdir: str | Path, fmt: str = "png") -> list[Path]:
    """thresholds.csv, flow_rule.csv, ramp.csv and hysteresis (figures as png, svg or pdf)."""
    import matplotlib.pyplot as plt

    from granflow.plotting.flows import plot_flow_rule, plot_thresholds, save_figure
    from granflow.plotting.transient import plot_hysteresis_loop

    out, m = Path(outdir), result.material
    files = []
    c = result.curves
    path = out / "thresholds.csv"
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["alpha_deg", "h_start", "h_stop", "h_start_over_d", "h_stop_over_d"])
        for row in zip(
            c.alpha_deg, c.h_start, c.h_stop, c.h_start / m.d, c.h_stop / m.d, strict=True
        ):
            w.writerow([f"{x:.10g}" for x in row])
    files.append(path)
    path = out / "flow_rule.csv"
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["pressure", "alpha_deg", "h", "h_over_d", "h_stop", "h_over_h_stop", "froude",
                    "I", "state"])  # fmt: skip
        for name, r in result.rules.items():
            for i, a in enumerate(r.alpha_deg):
                for j in range(r.h.shape[1]):
                    w.writerow([name, f"{a:.10g}", f"{r.h[i, j]:.10g}", f"{r.h[i, j] / m.d:.10g}",
                                f"{r.h_stop[i, j]:.10g}", f"{r.h_over_h_stop[i, j]:.10g}",
                                f"{r.froude[i, j]:.10g}", f"{r.i_flow[i, j]:.10g}",
                                r.state[i, j]])  # fmt: skip
    files.append(path)
    hist = result.ramp.history
    path = out / "ramp.csv"
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["t", "alpha_deg", "flowing", "u_mean", "u_mean_over_sqrt_gd", "u_top",
                    "basal_stress", "newton_iterations"])  # fmt: skip
        vs = m.velocity_scale
        for k in range(hist.t.size):
            w.writerow([f"{hist.t[k]:.8g}", f"{hist.alpha_deg[k]:.8g}", int(hist.flowing[k]),
                        f"{hist.u_mean[k]:.8g}", f"{hist.u_mean[k] / vs:.8g}",
                        f"{hist.u_top[k]:.8g}", f"{hist.basal_stress[k]:.8g}",
                        int(hist.newton_iterations[k])])  # fmt: skip
    files.append(path)

    fig, (a1, a2, a3) = plt.subplots(1, 3, figsize=(15.0, 4.6), layout="constrained")
    plot_thresholds(c, a1)
    hd = result.params["h_over_d"]
    a1.axhline(hd, color="0.4", lw=0.8, ls="-.", label=f"ramped layer, h = {hd:g} d")
    a1.legend(fontsize=8)
    a1.set_title(
        r"thresholds: $\mu_s(h)$ gives $h_{start}$, $\mu_d(h)=\kappa\mu_s(h)$ gives $h_{stop}$",
        fontsize=10,
    )
    plot_flow_rule(result.rules["modified"], a2)
    beta, gamma, _ = affine_fit(result.rules["modified"])
    x = np.linspace(1.0, float(np.max(result.rules["modified"].h_over_h_stop)), 50)
    label = rf"$Fr=\beta h/h_{{stop}}-\gamma$: $\beta$={beta:.3f}, $\gamma$={gamma:.2f}"
    a2.plot(x, beta * x - gamma, "C7-", lw=1, label=label)
    a2.legend(fontsize=7, ncol=2)
    plot_hysteresis_loop(result.ramp, m, a3, steady_branch=result.steady_branch)
    a3.set_title(
        rf"slope ramp {result.params['ramp_low']:g}$\to${result.params['ramp_high']:g}"
        rf"$\to${result.params['ramp_low']:g}$^\circ$ in {result.params['ramp_time']:g} s, "
        rf"$h$ = {hd:g} $d$ (FiPy)",
        fontsize=10,
    )
    files.append(save_figure(fig, out / f"hysteresis.{fmt}"))
    plt.close(fig)
    return files


def report(result: Hysteresis) -> dict[str, Any]:
    """Status of the steady solutions and of the FiPy ramp, and the figures of merit."""
    r = result.ramp
    n_static = {k: int(np.count_nonzero(v.state == "static")) for k, v in result.rules.items()}
    solvers = [
        {"name": "threshold_curves", "status": "ok",
         "message": f"h_start and h_stop at {result.curves.alpha_deg.size} slopes",
         "n_alpha": int(result.curves.alpha_deg.size)},
        *(
            {"name": f"flow_rule {k}", "status": "ok" if np.all(v.state == "flowing") else
             "partial", "message": f"{np.count_nonzero(v.state == 'flowing')} of {v.state.size}"
             f" points flowing, {n_static[k]} static", "points": int(v.state.size),
             "static": n_static[k]}
            for k, v in result.rules.items()
        ),
        {"name": "solve_incline_transient (slope ramp)", "status": r.status, "message": r.message,
         "converged": r.converged, "n_steps": r.n_steps, "n_newton": r.n_newton,
         "n_fipy_solves": r.n_fipy_solves, "newton_rtol": r.options.newton_rtol,
         "i_reg": r.options.i_reg, "wall_time_s": r.wall_time},
    ]  # fmt: skip
    beta, gamma, r2 = affine_fit(result.rules["modified"])
    a_s, a_d = ramp_thresholds(result)
    events = {e.kind: {"t": e.t, "alpha_deg": e.alpha_deg} for e in r.events}
    results = {
        "flow_rule_beta_origin_modified": result.rules["modified"].beta(),
        "flow_rule_beta_origin_hydrostatic": result.rules["hydrostatic"].beta(),
        "flow_rule_affine_beta": beta,
        "flow_rule_affine_gamma": gamma,
        "flow_rule_affine_r2": r2,
        "beta_thick_layer_theory": beta_thick(result.params),
        "ramp_atan_mu_s_h_deg": a_s,
        "ramp_atan_mu_d_h_deg": a_d,
        "ramp_events": events,
        "ramp_falling_branch_deviation": falling_branch_deviation(result)[0],
        "ramp_falling_branch_probe_deg": falling_branch_deviation(result)[1],
        "h_stop_over_d_at_rule_alphas": (result.thickness.h_stop(
            np.array(result.params["rule_alphas"])) / result.material.d).tolist(),
        "h_start_over_d_at_rule_alphas": (result.thickness.h_start(
            np.array(result.params["rule_alphas"])) / result.material.d).tolist(),
    }  # fmt: skip
    return {"solvers": solvers, "results": results}


if __name__ == "__main__":
    import sys

    from granflow.cli import main

    sys.exit(main(["case", "run", "hysteresis_hstop", *sys.argv[1:]]))
