"""Bagnold profile on an incline: the seed's surface-corrected pressure against the hydrostatic one.

Steady uniform layer on a rough incline with a local mu(I) law. The seed's pressure
P = rho g (h - z + d) cos(alpha) carries the weight of the surface grain layer; the
hydrostatic (Bagnold) pressure P = rho g (h - z) cos(alpha) does not. Both profiles come
from continuum.flows.incline.solve_incline and are compared with the closed form for uniform I
(continuum.flows.incline.incline_closed_form); a sweep in h/d shows the correction fading as
(3/2) d/h. About a second at either resolution.

Run: granflow case run bagnold_profile [--fast] [--set alpha_deg=28]
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from continuum.flows.incline import InclineResult, incline_closed_form, solve_incline
from continuum.laws.rheology import ExponentialLaw, JopLaw
from continuum.material import Material
from granflow.case_runner import Parameter

PRESSURES = ("modified", "hydrostatic")

# Parameters (values and [fast] overrides in case.toml)
PARAMETERS = {
    "alpha_deg": Parameter("float", "deg", "slope of the incline", 0.0, 90.0, True, True),
    "h_over_d": Parameter("float", "d", "thickness of the layer", 1.0, 1e5),
    "n_eff": Parameter("float", "1", "effective number N of the inertial number", 1.0, 1e4),
    "d": Parameter("float", "m", "grain diameter", 0.0, 1.0, lo_open=True),
    "rho_p": Parameter("float", "kg/m^3", "grain density", 0.0, 1e5, lo_open=True),
    "phi": Parameter("float", "1", "packing fraction", 0.0, 1.0, True, True),
    "g": Parameter("float", "m/s^2", "gravity", 0.0, 1e3, lo_open=True),
    "law": Parameter("str", "-", "rheology mu(I)", choices=("jop", "exponential")),
    "mu_s": Parameter("float", "1", "Jop law: friction at I -> 0", 0.0, 10.0),
    "mu_2": Parameter("float", "1", "Jop law: friction at I -> infinity", 0.0, 10.0),
    "i0": Parameter("float", "1", "Jop law: inertial-number scale", 0.0, 100.0, lo_open=True),
    "mu_d": Parameter("float", "1", "exponential law: friction at I -> 0", 0.0, 10.0),
    "dmu": Parameter("float", "1", "exponential law: friction increase", 0.0, 10.0, True),
    "i_d": Parameter("float", "1", "exponential law: inertial-number scale", 0.0, 100.0, True),
    "n_points": Parameter("int", "1", "points of the profile grid", 3, 100000),
    "h_sweep": Parameter("float_list", "d", "thicknesses of the correction sweep", 1.0, 1e6),
}


def make_law(params: dict[str, Any]) -> JopLaw | ExponentialLaw:
    """The mu(I) law named by ``params['law']``."""
    if params["law"] == "jop":
        return JopLaw(params["mu_s"], params["mu_2"], params["i0"])
    return ExponentialLaw(params["mu_d"], params["dmu"], params["i_d"])


def validate(params: dict[str, Any]) -> None:
    """The slope must give a steady dense flow: mu_min < tan(alpha) < mu_max of the law."""
    if params["law"] == "jop" and not params["mu_s"] < params["mu_2"]:
        msg = f"mu_s={params['mu_s']} and mu_2={params['mu_2']}: mu_s must be below mu_2"
        raise ValueError(msg)
    law = make_law(params)
    t = math.tan(math.radians(params["alpha_deg"]))
    if not law.mu_min < t < law.mu_max:
        lo, hi = (math.degrees(math.atan(m)) for m in (law.mu_min, law.mu_max))
        msg = (
            f"alpha_deg={params['alpha_deg']} is out of range: no steady flow; alpha_deg must "
            f"lie in ({lo:.4g}, {hi:.4g}) for this law"
        )
        raise ValueError(msg)


@dataclass(frozen=True, eq=False)
class BagnoldProfiles:
    """Both steady profiles, their closed-form errors, and the thickness sweep."""

    params: dict[str, Any]
    material: Material
    profiles: dict[str, InclineResult]
    closed_form_error: dict[str, float]  # max |u - u_closed| / u_s on the grid
    surface_shear_rate: dict[str, float]  # gamma_dot(z = h), 1/s
    surface_shear_rate_closed: dict[str, float]  # the closed form at z = h, 1/s
    sweep_h_over_d: np.ndarray
    sweep_ratio: np.ndarray  # u_s(modified) / u_s(hydrostatic) - 1
    sweep_i_flow: np.ndarray


def _solve(params: dict[str, Any], m: Material, h: float, pressure: str, n: int) -> InclineResult:
    return solve_incline(
        params["alpha_deg"], h, make_law(params), m, n_eff=params["n_eff"], pressure=pressure,
        n_points=n,
    )  # fmt: skip


def run(params: dict[str, Any], fast: bool = False) -> BagnoldProfiles:
    """Solve both pressure models on the grid and sweep the thickness."""
    # Model
    m = Material(d=params["d"], rho_p=params["rho_p"], phi=params["phi"], g=params["g"])
    h = params["h_over_d"] * m.d
    # Solve, and compare with the closed form on the same grid
    profiles, err, gs, gs_cf = {}, {}, {}, {}
    for p in PRESSURES:
        r = _solve(params, m, h, p, params["n_points"])
        if r.u is None or r.gamma_dot is None or r.i_flow is None or r.u_surface is None:
            msg = f"{p} pressure: {r.status}: {r.message}"
            raise RuntimeError(msg)
        cf = incline_closed_form(
            r.z, params["alpha_deg"], h, r.i_flow, m, n_eff=params["n_eff"], pressure=p
        )
        profiles[p] = r
        err[p] = float(np.max(np.abs(r.u - cf.u)) / r.u_surface)
        gs[p] = float(r.gamma_dot[-1])
        gs_cf[p] = float(cf.gamma_dot[-1])
    # Sweep: how much faster the corrected layer is at the surface, against h/d
    hs = np.array(sorted(params["h_sweep"]))
    ratio, i_flow = np.empty(hs.size), np.empty(hs.size)
    for k, hd in enumerate(hs):
        rm, rh = (_solve(params, m, hd * m.d, p, 3) for p in PRESSURES)
        if rm.u_surface is None or rh.u_surface is None or rm.i_flow is None:
            msg = f"h/d={hd}: no steady state ({rm.message}; {rh.message})"
            raise RuntimeError(msg)
        ratio[k] = rm.u_surface / rh.u_surface - 1.0
        i_flow[k] = rm.i_flow
    return BagnoldProfiles(dict(params), m, profiles, err, gs, gs_cf, hs, ratio, i_flow)


def correction_series(eps: np.ndarray) -> np.ndarray:
    """u_s(modified)/u_s(hydrostatic) - 1 = (1 + eps)^(3/2) - eps^(3/2) - 1, eps = d/h (exact).

    Both profiles share I and C, so the ratio of u_s = (2/3) C [(h+s)^(3/2) - s^(3/2)] is
    exact; for h >> d it is (3/2) eps - eps^(3/2) + O(eps^2).
    """
    return (1.0 + eps) ** 1.5 - eps**1.5 - 1.0


def check(result: BagnoldProfiles) -> None:
    """Physics checks; raises AssertionError naming the first one that fails."""
    m, p = result.material, result.params
    alpha = math.radians(p["alpha_deg"])
    for name in PRESSURES:
        r = result.profiles[name]
        assert r.state == "flowing", f"{name}: state {r.state} ({r.message})"
        # the solver reproduces the closed form for uniform I
        assert result.closed_form_error[name] < 1e-10, (
            f"{name}: max |u - u_closed| / u_s = {result.closed_form_error[name]:.3g} >= 1e-10"
        )
        # mu = tan(alpha) at every depth, so I is uniform
        assert np.allclose(r.mu, math.tan(alpha), rtol=1e-12, atol=0.0), f"{name}: mu not uniform"
        assert r.I is not None, f"{name}: no inertial number"
        assert float(np.ptp(r.I)) <= 1e-12 * float(r.I[0]), f"{name}: I varies"
    i_flow = result.profiles["modified"].i_flow
    assert i_flow is not None
    # surface shear rate: finite with the correction, (I/d) sqrt(phi g d cos(alpha) / N) ...
    gs_expected = i_flow / m.d * math.sqrt(m.phi * m.g * m.d * math.cos(alpha) / p["n_eff"])
    gs_mod, gs_hyd = result.surface_shear_rate["modified"], result.surface_shear_rate["hydrostatic"]
    assert gs_mod > 0.0, f"modified: surface shear rate {gs_mod} is not positive"
    assert abs(gs_mod - gs_expected) <= 1e-10 * gs_expected, (
        f"modified: surface shear rate {gs_mod} != (I/d) sqrt(phi g d cos a / N) = {gs_expected}"
    )
    # ... and zero without it (the hydrostatic pressure vanishes at the free surface)
    base_hyd = float(result.profiles["hydrostatic"].gamma_dot[0])  # type: ignore[index]
    assert gs_hyd == 0.0, f"hydrostatic: surface shear rate {gs_hyd} (base {base_hyd}) != 0"
    assert result.surface_shear_rate_closed["hydrostatic"] == 0.0, "closed form: nonzero"
    # Bagnold: u_mean = (3/5) u_s without the correction
    rh = result.profiles["hydrostatic"]
    assert rh.u_mean is not None
    assert rh.u_surface is not None
    assert abs(rh.u_mean / rh.u_surface - 0.6) < 1e-12, (
        f"Bagnold u_mean/u_s = {rh.u_mean / rh.u_surface}"
    )
    # the correction is the exact ratio (1+eps)^1.5 - eps^1.5 - 1, which fades as (3/2) d/h
    eps = 1.0 / result.sweep_h_over_d
    exact = correction_series(eps)
    assert np.allclose(result.sweep_ratio, exact, rtol=1e-10, atol=0.0), (
        f"u_s ratio - 1 = {result.sweep_ratio} != (1+eps)^1.5 - eps^1.5 - 1 = {exact}"
    )
    thick = eps <= 0.01
    if np.any(thick):
        lead = 1.5 * eps[thick] - eps[thick] ** 1.5
        assert np.all(np.abs(result.sweep_ratio[thick] - lead) <= eps[thick] ** 2), (
            "correction not (3/2) eps - eps^1.5 + O(eps^2) for h >= 100 d"
        )
    assert np.all(np.diff(result.sweep_ratio) < 0.0), "the correction must fade as h grows"
    # I is set by the slope alone, not by h or the pressure model
    assert np.allclose(result.sweep_i_flow, i_flow, rtol=1e-12), "I depends on h"


def write(result: BagnoldProfiles, outdir: str | Path, fmt: str = "png") -> list[Path]:
    """profiles.csv, correction_sweep.csv and bagnold_profile (figures as png, svg or pdf)."""
    import matplotlib.pyplot as plt

    from granflow.plotting.flows import save_figure

    out = Path(outdir)
    m = result.material
    files = []
    path = out / "profiles.csv"
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        cols = result.profiles["modified"].columns()
        w.writerow(["pressure", *cols])
        for name in PRESSURES:
            c = result.profiles[name].columns()
            for row in zip(*c.values(), strict=True):
                w.writerow([name, *(f"{x:.12g}" for x in row)])
    files.append(path)
    path = out / "correction_sweep.csv"
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["h_over_d", "us_ratio_minus_1", "exact_series", "leading_1.5_eps", "I"])
        eps = 1.0 / result.sweep_h_over_d
        for hd, r, ex, e, i in zip(
            result.sweep_h_over_d, result.sweep_ratio, correction_series(eps), 1.5 * eps,
            result.sweep_i_flow, strict=True,
        ):  # fmt: skip
            w.writerow([f"{hd:.10g}", f"{r:.12g}", f"{ex:.12g}", f"{e:.12g}", f"{i:.12g}"])
    files.append(path)

    fig, (a1, a2, a3) = plt.subplots(1, 3, figsize=(13.0, 4.4), layout="constrained")
    vs, ts = m.velocity_scale, math.sqrt(m.d / m.g)
    labels = {
        "modified": r"seed: $P=\rho g(h-z+d)\cos\alpha$",
        "hydrostatic": r"Bagnold: $P=\rho g(h-z)\cos\alpha$",
    }
    for name, ls in zip(PRESSURES, ("C3-", "C0--"), strict=True):
        r = result.profiles[name]
        assert r.u is not None
        assert r.gamma_dot is not None
        a1.plot(r.u / vs, r.z / m.d, ls, lw=2, label=labels[name])
        a2.plot(r.gamma_dot * ts, r.z / m.d, ls, lw=2, label=labels[name])
    for a, x in ((a1, r"velocity $u/\sqrt{gd}$"), (a2, r"shear rate $\dot\gamma\sqrt{d/g}$")):
        a.set_xlabel(x)
        a.set_ylabel(r"height above the base $z/d$")
        a.set_xlim(left=0.0)
        a.set_ylim(0.0, result.params["h_over_d"])
        a.grid(alpha=0.3)
        a.legend(fontsize=9, loc="lower right" if a is a2 else "upper left")
    gs = result.surface_shear_rate["modified"] * ts
    a2.annotate(
        rf"surface: $\dot\gamma\sqrt{{d/g}}$ = {gs:.3f}" "\n(zero for Bagnold)",
        xy=(gs, result.params["h_over_d"]),
        xytext=(0.04, 0.3),
        textcoords="axes fraction",
        arrowprops={"arrowstyle": "->", "color": "0.3"},
        fontsize=9,
    )
    r0 = result.profiles["modified"]
    a1.set_title(
        rf"$\alpha={r0.alpha_deg:g}^\circ$, $h={result.params['h_over_d']:g}\,d$, "
        rf"$I={r0.i_flow:.3g}$ (uniform)",
        fontsize=10,
    )
    a2.set_title("the correction keeps the surface sheared", fontsize=10)
    eps = np.geomspace(1e-3, 0.5, 200)
    a3.loglog(
        1 / eps, correction_series(eps), "k-", lw=1, label=r"$(1+\epsilon)^{3/2}-\epsilon^{3/2}-1$"
    )
    a3.loglog(1 / eps, 1.5 * eps, "k:", lw=1, label=r"$\frac{3}{2}\epsilon$, $\epsilon=d/h$")
    a3.loglog(result.sweep_h_over_d, result.sweep_ratio, "o", color="C3", mfc="none", ms=7,
              label="solver")  # fmt: skip
    a3.set_xlabel(r"layer thickness $h/d$")
    a3.set_ylabel(r"$u_s^{\rm seed}/u_s^{\rm Bagnold}-1$")
    a3.set_title("the correction fades for thick layers", fontsize=10)
    a3.grid(alpha=0.3, which="both")
    a3.legend(fontsize=9)
    files.append(save_figure(fig, out / f"bagnold_profile.{fmt}"))
    plt.close(fig)
    return files


def report(result: BagnoldProfiles) -> dict[str, Any]:
    """Status of both steady solutions, and the figures of merit, for run.json."""
    solvers = [
        {
            "name": f"solve_incline {name} pressure",
            "status": r.status,
            "state": r.state,
            "message": r.message,
            "quadrature": r.quadrature,
            "n_points": int(r.z.size),
            "closed_form_error_over_u_s": result.closed_form_error[name],
        }
        for name, r in result.profiles.items()
    ]
    m = result.material
    vs = m.velocity_scale
    results: dict[str, Any] = {"i": result.profiles["modified"].i_flow}
    for name, r in result.profiles.items():
        results[name] = {
            "u_surface_over_sqrt_gd": None if r.u_surface is None else r.u_surface / vs,
            "u_mean_over_sqrt_gd": None if r.u_mean is None else r.u_mean / vs,
            "froude": r.froude,
            "surface_shear_rate_sqrt_d_over_g": result.surface_shear_rate[name]
            * math.sqrt(m.d / m.g),
            "closed_form_error_over_u_s": result.closed_form_error[name],
        }
    results["sweep_h_over_d"] = result.sweep_h_over_d.tolist()
    results["sweep_us_ratio_minus_1"] = result.sweep_ratio.tolist()
    return {"solvers": solvers, "results": results}


if __name__ == "__main__":
    import sys

    from granflow.cli import main

    sys.exit(main(["case", "run", "bagnold_profile", *sys.argv[1:]]))
