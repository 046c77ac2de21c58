"""Thin layers near arrest with a local threshold mu_d(z): profiles and the flow rule.

Steady uniform layers on a rough incline, glass beads, Jop law. The local threshold
(continuum.laws.nonlocal_threshold.CalibratedThreshold) is calibrated on the
Forterre–Pouliquen stop curve: mu_d(zeta) = tan theta_stop(zeta), zeta the distance to
the base, so a layer stops exactly at h_stop(alpha) (no depth can flow). Above h_stop
the layer is a static base of thickness h_stop under a flowing top; as h grows the
profile approaches Bagnold's. The flow rule Fr(h/h_stop) of this model, of the default
"arrest" thickness model (the layer stops at h_stop and flows on the law alone above it)
and of the layer-wide mu_d(h) (``thickness_model="threshold"``) is drawn beside Forterre
and Pouliquen's Fr = beta h/h_stop. About 2 s.

Run: granflow case run thin_layers [--fast] [--set alpha_deg=28]
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from continuum.flows.incline import InclineResult, solve_incline
from continuum.laws.nonlocal_threshold import CalibratedThreshold
from continuum.laws.rheology import JopLaw
from continuum.laws.thickness import ForterrePouliquen
from continuum.material import Material
from granflow.case_runner import Parameter

MODELS = ("arrest", "layer-wide", "local")
LABELS = {
    "arrest": r"arrest at $h_{stop}$, the law alone above (default)",
    "layer-wide": r"layer-wide $\mu_d(h)$ (threshold model)",
    "local": r"local $\mu_d(z)$ (calibrated on $h_{stop}$)",
}

# Parameters (values and [fast] overrides in case.toml)
PARAMETERS = {
    "alpha_deg": Parameter("float", "deg", "slope", 0.0, 90.0, True, True),
    "ratios": Parameter("float_list", "1", "h/h_stop of the profiles", 1.01, 1e3),
    "rule_ratios": Parameter("float_list", "1", "h/h_stop of the flow-rule points", 1.01, 1e3),
    "pressure": Parameter("str", "-", "pressure model", choices=("hydrostatic", "modified")),
    "boundaries": Parameter(
        "str", "-", "distance to the base or to both walls", choices=("base", "walls")
    ),
    "d": Parameter("float", "m", "grain diameter", 0.0, 1.0, lo_open=True),
    "rho_p": Parameter("float", "kg/m^3", "grain density", 0.0, 1e5, lo_open=True),
    "phi": Parameter("float", "1", "packing fraction", 0.0, 1.0, True, True),
    "g": Parameter("float", "m/s^2", "gravity", 0.0, 1e3, lo_open=True),
    "mu_s": Parameter("float", "1", "Jop law: friction at I -> 0", 0.0, 10.0),
    "mu_2": Parameter("float", "1", "Jop law: friction at I -> infinity", 0.0, 10.0),
    "i0": Parameter("float", "1", "Jop law: inertial-number scale", 0.0, 100.0, lo_open=True),
    "theta_1": Parameter("float", "deg", "stop curve: thick-layer angle", 0.0, 90.0, True, True),
    "theta_2": Parameter("float", "deg", "stop curve: thin-layer angle", 0.0, 90.0, True, True),
    "length_l": Parameter("float", "m", "stop curve: length L", 0.0, 1.0, lo_open=True),
    "beta": Parameter("float", "1", "flow-rule slope of Forterre-Pouliquen", 0.0, 10.0, True),
    "n_points": Parameter("int", "1", "points across each layer", 11, 100000),
}


def validate(params: dict[str, Any]) -> None:
    """theta_1 < alpha < theta_2 (the curve has a finite h_stop), mu_s < mu_2 and
    tan(alpha) < mu_2 (a steady flow exists)."""
    if not params["mu_s"] < params["mu_2"]:
        msg = f"mu_s={params['mu_s']} and mu_2={params['mu_2']}: mu_s must be below mu_2"
        raise ValueError(msg)
    if not params["theta_1"] < params["theta_2"]:
        msg = f"theta_1={params['theta_1']} must be below theta_2={params['theta_2']}"
        raise ValueError(msg)
    hi = min(params["theta_2"], math.degrees(math.atan(params["mu_2"])))
    lo = max(params["theta_1"], math.degrees(math.atan(params["mu_s"])))
    if not lo < params["alpha_deg"] < hi:
        msg = (
            f"alpha_deg={params['alpha_deg']} is out of range: alpha_deg must lie in "
            f"({lo:.4g}, {hi:.4g}) (a finite h_stop and a steady flow)"
        )
        raise ValueError(msg)


@dataclass(frozen=True, eq=False)
class ThinLayers:
    """Profiles of the local model and the flow rule of the three models."""

    params: dict[str, Any]
    material: Material
    h_stop: float  # m, of the stop curve at alpha
    ratios: np.ndarray  # h/h_stop of the profiles (sorted)
    profiles: list[InclineResult]  # local model, one per ratio
    bagnold_rms: np.ndarray  # rms of u/u_s - Bagnold's shape over the layer
    mean_over_surface: np.ndarray  # u_mean/u_s of the local profiles
    rule_ratios: np.ndarray
    froude: dict[str, np.ndarray]  # model -> Fr at rule_ratios
    beta_uniform: float  # (2/5) sqrt(phi) I h_stop / d, the arrest model's exact slope
    froude_around_stop: tuple[float, float]  # arrest model's Fr at 0.99 and 1.01 h_stop

    def deviation(self, model: str) -> float:
        """max |Fr / (beta h/h_stop) - 1| over the flow-rule points in the issue's range
        1.5 <= h/h_stop <= 20 (all points if none is)."""
        q = self.rule_ratios
        sel = (q >= 1.5 - 1e-12) & (q <= 20.0 + 1e-12)
        sel = sel if np.any(sel) else np.ones_like(sel)
        rel = self.froude[model][sel] / (self.params["beta"] * q[sel])
        return float(np.max(np.abs(rel - 1.0)))


def make_models(params: dict[str, Any]) -> tuple[JopLaw, ForterrePouliquen, CalibratedThreshold]:
    law = JopLaw(params["mu_s"], params["mu_2"], params["i0"])
    fp = ForterrePouliquen(params["theta_1"], params["theta_2"], params["length_l"])
    return law, fp, CalibratedThreshold(fp, params["boundaries"])


def bagnold_shape(z_over_h: np.ndarray, s_over_h: float) -> np.ndarray:
    """u/u_s of a uniform-I layer: [(1+s)^(3/2) - (1+s-x)^(3/2)] / [(1+s)^(3/2) - s^(3/2)],
    s = d/h with the modified pressure, 0 with the hydrostatic one (Bagnold)."""
    top = (1.0 + s_over_h) ** 1.5
    return (top - (1.0 + s_over_h - z_over_h) ** 1.5) / (top - s_over_h**1.5)


def _solve(params, m, h, *, thickness=None, threshold=None, model="arrest") -> InclineResult:
    law, _, _ = make_models(params)
    r = solve_incline(params["alpha_deg"], h, law, m, pressure=params["pressure"],
                      thickness=thickness, threshold=threshold,
                      n_points=params["n_points"], thickness_model=model)  # fmt: skip
    if r.u is None or r.u_surface is None or r.froude is None:
        msg = f"h={h:.4g} m: {r.status}: {r.message}"
        raise RuntimeError(msg)
    return r


def run(params: dict[str, Any], fast: bool = False) -> ThinLayers:
    """The local profiles at ``ratios`` and the three flow rules at ``rule_ratios``."""
    m = Material(d=params["d"], rho_p=params["rho_p"], phi=params["phi"], g=params["g"])
    law, fp, thr = make_models(params)
    hs = float(fp.h_stop(params["alpha_deg"]))
    s_hat = 1.0 if params["pressure"] == "modified" else 0.0
    ratios = np.array(sorted(params["ratios"]))
    profiles, rms, mean = [], np.empty(ratios.size), np.empty(ratios.size)
    for k, q in enumerate(ratios):
        h = q * hs
        r = _solve(params, m, h, threshold=thr)
        x = r.z / h
        rms[k] = float(
            np.sqrt(np.mean((r.u / r.u_surface - bagnold_shape(x, s_hat * m.d / h)) ** 2))
        )
        mean[k] = float(r.u_mean / r.u_surface)
        profiles.append(r)
    rule = np.array(sorted(params["rule_ratios"]))
    froude = {model: np.empty(rule.size) for model in MODELS}
    for k, q in enumerate(rule):
        h = q * hs
        froude["arrest"][k] = _solve(params, m, h, thickness=fp).froude
        froude["layer-wide"][k] = _solve(params, m, h, thickness=fp, model="threshold").froude
        froude["local"][k] = _solve(params, m, h, threshold=thr).froude
    # the arrest model's flowing law: the law at the curve's thick-layer threshold tan theta_1
    bulk = law.with_threshold(fp.mu_d_thick)
    i_flow = float(bulk.inverse(math.tan(math.radians(params["alpha_deg"]))))
    beta_u = 0.4 * math.sqrt(m.phi) * i_flow * hs / m.d
    below, above = (_solve(params, m, q * hs, thickness=fp).froude for q in (0.99, 1.01))
    return ThinLayers(dict(params), m, hs, ratios, profiles, rms, mean, rule, froude, beta_u,
                      (float(below), float(above)))  # fmt: skip


def check(result: ThinLayers) -> None:
    """Physics checks; raises AssertionError naming the first one that fails."""
    p = result.params
    # 1. the static base is where the calibrated mu_d(z) equals tan(alpha): h_stop for
    #    "base" (the interfaces h_stop/2 from each wall for "walls"), u = 0 below
    for q, r in zip(result.ratios, result.profiles, strict=True):
        h = q * result.h_stop
        half = 0.5 * result.h_stop
        want = [result.h_stop] if p["boundaries"] == "base" else [half, h - half]
        assert len(r.z_interfaces) == len(want), f"h/h_stop={q:g}: interfaces {r.z_interfaces}"
        assert np.allclose(r.z_interfaces, want, rtol=1e-9, atol=0.0), (
            f"h/h_stop={q:g}: interfaces {r.z_interfaces} != {want} (mu_d(z) = tan alpha)"
        )
        assert np.all(r.u[r.z <= want[0]] == 0.0), f"h/h_stop={q:g}: the static base moves"
        assert r.u_surface > 0.0, f"h/h_stop={q:g}: the top does not flow"
    # 2. the profiles approach Bagnold's as h grows
    rms = result.bagnold_rms
    assert np.all(np.diff(rms) < 0.0), f"distance to Bagnold {rms} not falling with h/h_stop"
    assert rms[-1] < 0.5 * rms[0], (
        f"distance to Bagnold {rms[-1]:.3g} at {result.ratios[-1]:g} h_stop is not below half "
        f"of {rms[0]:.3g} at {result.ratios[0]:g} h_stop"
    )
    # 3. the arrest model flows on the law alone and follows its exact flow rule
    #    (hydrostatic, uniform I: Fr = (2/5) sqrt(phi) I h/d; = I_0 L/d h/h_stop when
    #    mu_s = tan theta_1 and mu_2 = tan theta_2), and it stops below h_stop with a
    #    finite Fr just above it
    fr_u, q = result.froude["arrest"], result.rule_ratios
    if p["pressure"] == "hydrostatic":
        exact = result.beta_uniform * q
        assert np.allclose(fr_u, exact, rtol=1e-9, atol=0.0), (
            f"arrest-model Fr {fr_u} != (2/5) sqrt(phi) I h_stop/d h/h_stop = {exact}"
        )
    below, above = result.froude_around_stop
    assert below == 0.0 < above, f"arrest model: Fr = {below}, {above} at 0.99, 1.01 h_stop"
    # 4. a threshold above the bulk one only slows the layer: local < layer-wide < arrest
    fr_w, fr_l = result.froude["layer-wide"], result.froude["local"]
    assert np.all(fr_l < fr_w), f"Fr not ordered local < layer-wide: {fr_l}, {fr_w}"
    assert np.all(fr_w < fr_u), f"Fr not ordered layer-wide < arrest: {fr_w}, {fr_u}"
    # 5. the local model's Fr / (beta h/h_stop) rises with h (toward the uniform model's)
    rel = fr_l / (p["beta"] * q)
    assert np.all(np.diff(rel) > 0.0), f"local Fr / (beta h/h_stop) = {rel} not rising with h"


def write(result: ThinLayers, outdir: str | Path, fmt: str = "png") -> list[Path]:
    """profiles.csv, flow_rule.csv and thin_layers (figure as png, svg or pdf)."""
    import matplotlib.pyplot as plt

    from granflow.plotting.flows import save_figure

    out = Path(outdir)
    m, p = result.material, result.params
    vs = m.velocity_scale
    files = []
    path = out / "profiles.csv"
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["h_over_h_stop", "z_over_d", "z_over_h", "u_over_sqrt_gd", "u_over_u_s", "I"])
        for q, r in zip(result.ratios, result.profiles, strict=True):
            h = q * result.h_stop
            for z, u, i in zip(r.z, r.u, r.I, strict=True):
                w.writerow([f"{q:g}", f"{z / m.d:.10g}", f"{z / h:.10g}", f"{u / vs:.10g}",
                            f"{u / r.u_surface:.10g}", f"{i:.10g}"])  # fmt: skip
    files.append(path)
    path = out / "flow_rule.csv"
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        names = [f"Fr_{k.replace('-', '_')}" for k in MODELS]
        w.writerow(["h_over_h_stop", "beta_h_over_h_stop", *names])
        for k, q in enumerate(result.rule_ratios):
            w.writerow([f"{q:g}", f"{p['beta'] * q:.10g}",
                        *(f"{result.froude[mod][k]:.10g}" for mod in MODELS)])  # fmt: skip
    files.append(path)

    fig, (a1, a2, a3) = plt.subplots(1, 3, figsize=(14.0, 4.6), layout="constrained")
    cmap = plt.get_cmap("viridis")
    n = len(result.profiles)
    for k, (q, r) in enumerate(zip(result.ratios, result.profiles, strict=True)):
        h = q * result.h_stop
        a1.plot(r.u / r.u_surface, r.z / h, color=cmap(k / max(n - 1, 1)), lw=2,
                label=rf"$h = {q:g}\,h_{{stop}}$")  # fmt: skip
    x = np.linspace(0.0, 1.0, 201)
    s_hat = 1.0 if p["pressure"] == "modified" else 0.0
    h_big = result.ratios[-1] * result.h_stop
    a1.plot(bagnold_shape(x, s_hat * m.d / h_big), x, "k--", lw=1.5, label="Bagnold (uniform $I$)")
    a1.set_xlabel(r"velocity $u/u_s$")
    a1.set_ylabel(r"height above the base $z/h$")
    a1.set_xlim(0.0, 1.02)
    a1.set_ylim(0.0, 1.0)
    a1.grid(alpha=0.3)
    a1.legend(fontsize=8, loc="upper left")
    a1.set_title(
        rf"local $\mu_d(z)$, $\alpha={p['alpha_deg']:g}^\circ$, "
        rf"$h_{{stop}}={result.h_stop / m.d:.3g}\,d$: static base, then Bagnold",
        fontsize=10,
    )
    q_line = np.geomspace(1.0, max(result.rule_ratios[-1], 20.0) * 1.1, 100)
    rule = p["beta"] * q_line
    a2.fill_between(q_line, 0.9 * rule, 1.1 * rule, color="0.85", label=r"$\pm 10\,\%$")
    fp_label = rf"Forterre–Pouliquen $Fr=\beta h/h_{{stop}}$, $\beta={p['beta']:g}$"
    a2.loglog(q_line, rule, "k-", lw=1.5, label=fp_label)
    for mod, st in zip(MODELS, ("C0s-", "C1^-", "C3o-"), strict=True):
        dev = result.deviation(mod)
        a2.loglog(result.rule_ratios, result.froude[mod], st, ms=5, mfc="none",
                  label=f"{LABELS[mod]}: max dev. {100 * dev:.0f} % (1.5-20)")  # fmt: skip
    a2.set_xlabel(r"layer thickness $h/h_{stop}$")
    a2.set_ylabel(r"Froude number $Fr = \bar u/\sqrt{g h \cos\alpha}$")
    a2.axvline(1.0, color="C0", ls=":", lw=1.2)
    a2.text(1.04, 3.5, r"arrest: $Fr = 0$ below $h_{stop}$", fontsize=8, color="C0", va="center")
    a2.set_title("flow rule: only the arrest model keeps it near $h_{stop}$", fontsize=10)
    a2.grid(alpha=0.3, which="both")
    a2.set_ylim(1e-6, 10.0)
    a2.legend(fontsize=7.5, loc="lower right")
    a3.semilogx(
        result.ratios, result.mean_over_surface, "C3o-", mfc="none", label="local $\\mu_d(z)$"
    )
    a3.axhline(0.6, color="k", ls="--", lw=1.2, label=r"Bagnold $3/5$ (arrest, layer-wide)")
    a3.axhline(0.5, color="0.5", ls=":", lw=1.2, label="linear $1/2$")
    a3.set_xlabel(r"layer thickness $h/h_{stop}$")
    a3.set_ylabel(r"shape factor $\bar u/u_s$")
    a3.set_ylim(0.0, 0.7)
    from matplotlib.ticker import FormatStrFormatter, NullFormatter

    for a in (a2, a3):
        a.set_xticks([1, 1.5, 2, 3, 5, 10, 20])
        a.xaxis.set_major_formatter(FormatStrFormatter("%g"))
        a.xaxis.set_minor_formatter(NullFormatter())
    a3.grid(alpha=0.3, which="both")
    a3.legend(fontsize=9, loc="lower right")
    a3.set_title(f"{p['pressure']} pressure, Jop glass beads", fontsize=10)
    files.append(save_figure(fig, out / f"thin_layers.{fmt}"))
    plt.close(fig)
    return files


def report(result: ThinLayers) -> dict[str, Any]:
    """Status of every steady solve and the figures of merit, for run.json."""
    solvers = [
        {"name": f"solve_incline local threshold h/h_stop={q:g}", "status": r.status,
         "state": r.state, "message": r.message, "n_points": int(r.z.size)}
        for q, r in zip(result.ratios, result.profiles, strict=True)
    ]  # fmt: skip
    results: dict[str, Any] = {
        "h_stop_over_d": result.h_stop / result.material.d,
        "ratios": result.ratios.tolist(),
        "bagnold_rms": result.bagnold_rms.tolist(),
        "u_mean_over_u_s": result.mean_over_surface.tolist(),
        "rule_ratios": result.rule_ratios.tolist(),
        "beta_uniform": result.beta_uniform,
        "froude_arrest_at_0p99_1p01_h_stop": list(result.froude_around_stop),
    }
    for mod in MODELS:
        key = mod.replace("-", "_")
        results[f"froude_{key}"] = result.froude[mod].tolist()
        results[f"max_deviation_{key}"] = result.deviation(mod)
    return {"solvers": solvers, "results": results}


if __name__ == "__main__":
    import sys

    from granflow.cli import main

    sys.exit(main(["case", "run", "thin_layers", *sys.argv[1:]]))
