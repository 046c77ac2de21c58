"""Plane shear with and without gravity: a linear profile, then a shear band at the moving wall.

Grains between two rough walls; the top wall moves at V under the normal stress P_w.
Without gravity the pressure, hence I, is uniform and the profile is linear. With
gravity across the gap the pressure grows away from the moving wall, mu = tau / P falls,
and below the height where mu reaches the law's threshold the grains are at rest: the
flow localises in a band whose thickness grows with P_w / (rho g d). Steady solutions of
continuum.flows.shear.solve_shear and band_thickness_curve. About 1.5 s at full
resolution and 1.2 s with --fast (measured: BENCHMARKS.md, "Teaching cases").

Run: granflow case run plane_shear [--fast] [--set v_wall=0.5]
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from continuum.flows.shear import BandCurve, ShearResult, band_thickness_curve, solve_shear
from continuum.laws.rheology import JopLaw
from continuum.material import Material
from granflow.case_runner import Parameter

# Parameters (values and [fast] overrides in case.toml)
PARAMETERS = {
    "d": Parameter("float", "m", "grain diameter", 0.0, 1.0, lo_open=True),
    "rho_p": Parameter("float", "kg/m^3", "grain density", 0.0, 1e5, lo_open=True),
    "phi": Parameter("float", "1", "packing fraction", 0.0, 1.0, True, True),
    "g": Parameter("float", "m/s^2", "gravity across the gap", 0.0, 1e3, lo_open=True),
    "mu_s": Parameter("float", "1", "Jop law: friction at I -> 0", 0.0, 10.0),
    "mu_2": Parameter("float", "1", "Jop law: friction at I -> infinity", 0.0, 10.0),
    "i0": Parameter("float", "1", "Jop law: inertial-number scale", 0.0, 100.0, lo_open=True),
    "gap_over_d": Parameter("float", "d", "gap D between the walls", 1.0, 1e5),
    "v_wall": Parameter("float", "m/s", "velocity of the top wall", 0.0, 1e3, lo_open=True),
    "p_wall_over_rho_g_d": Parameter(
        "float", "1", "wall normal stress P_w / (rho g d)", 0.0, 1e7, lo_open=True
    ),
    "n_eff_values": Parameter("float_list", "1", "effective numbers N to compare", 1.0, 1e4),
    "band_sweep": Parameter(
        "float_list", "1", "values of P_w / (rho g d) of the band curve", 0.0, 1e7, True, min_len=3
    ),
    "band_n_eff": Parameter("float_list", "1", "effective numbers N of the band curves", 1.0, 1e4),
    "n_points": Parameter("int", "1", "points of the output grid across the gap", 11, 100000),
}


def make_model(params: dict[str, Any]) -> tuple[Material, JopLaw]:
    """Material and Jop law of the parameters."""
    m = Material(d=params["d"], rho_p=params["rho_p"], phi=params["phi"], g=params["g"])
    return m, JopLaw(params["mu_s"], params["mu_2"], params["i0"])


def validate(params: dict[str, Any]) -> None:
    """mu_s below mu_2."""
    if not params["mu_s"] < params["mu_2"]:
        msg = f"mu_s={params['mu_s']} and mu_2={params['mu_2']}: mu_s must be below mu_2"
        raise ValueError(msg)


@dataclass(frozen=True, eq=False)
class PlaneShear:
    """Profiles without and with gravity for each N, their stress-driven round trips, bands."""

    params: dict[str, Any]
    material: Material
    law: JopLaw
    no_gravity: list[ShearResult]
    gravity: list[ShearResult]
    round_trip_v: list[float]  # V of the gravity runs driven at their own tau (m/s)
    bands: list[BandCurve]


def run(params: dict[str, Any], fast: bool = False) -> PlaneShear:
    """Velocity-driven runs at every N, the stress-driven round trip, the band curves."""
    # Model
    m, law = make_model(params)
    gap, v = params["gap_over_d"] * m.d, params["v_wall"]
    p_w = params["p_wall_over_rho_g_d"] * m.rho * m.g * m.d
    common = {"gap": gap, "p_wall": p_w, "n_points": params["n_points"]}
    # Solve
    flat = [solve_shear(law, m, v_wall=v, n_eff=n, **common) for n in params["n_eff_values"]]
    grav = [
        solve_shear(law, m, v_wall=v, gravity=True, n_eff=n, **common)
        for n in params["n_eff_values"]
    ]
    back = [
        solve_shear(law, m, gap=gap, p_wall=p_w, tau=r.tau, gravity=True, n_eff=r.n_eff,
                    z=[0.0, gap]).v_wall
        for r in grav
    ]  # fmt: skip
    bands = [
        band_thickness_curve(
            law, m, gap=gap, v_wall=v, p_wall_over_rho_g_d=sorted(params["band_sweep"]), n_eff=n
        )
        for n in params["band_n_eff"]
    ]
    return PlaneShear(dict(params), m, law, flat, grav, back, bands)


def check(result: PlaneShear) -> None:
    """Physics checks; raises AssertionError naming the first one that fails."""
    m, law, p = result.material, result.law, result.params
    v = p["v_wall"]
    for r in result.no_gravity + result.gravity:
        assert r.status == "ok", f"N={r.n_eff}, gravity={r.gravity}: {r.status}: {r.message}"
        assert r.state == "flowing", f"N={r.n_eff}, gravity={r.gravity}: state {r.state}"
        assert r.u is not None
        assert r.I is not None
    # Without gravity: uniform I = (V/D) d sqrt(N rho_p / P_w), linear profile, tau = mu(I) P_w
    for r in result.no_gravity:
        i_exact = v / r.gap * m.d * math.sqrt(r.n_eff * m.rho_p / r.p_wall)
        lin = float(np.max(np.abs(r.u - v * r.z / r.gap))) / v
        assert lin < 1e-12, f"N={r.n_eff}, no gravity: profile off linear by {lin:.3g} V"
        assert np.allclose(r.I, i_exact, rtol=1e-12, atol=0.0), f"N={r.n_eff}: I not uniform"
        mu_exact = float(law.mu(i_exact))
        assert abs(r.tau / r.p_wall - mu_exact) < 1e-12, f"N={r.n_eff}: tau/P_w != mu(I)"
        assert r.z_yield == 0.0, f"N={r.n_eff}: a yield height without gravity"
    # With gravity: P = P_w + rho g (D - z), rest below z_y where tau / P = mu_min
    for r, v_back in zip(result.gravity, result.round_trip_v, strict=True):
        tag = f"N={r.n_eff}, gravity"
        zy = r.gap - (r.tau / law.mu_min - r.p_wall) / (m.rho * m.g)
        assert abs(r.z_yield - zy) <= 1e-12 * r.gap, f"{tag}: z_y={r.z_yield} vs closed {zy}"
        assert 0.0 < r.z_yield < r.gap, f"{tag}: the band must not fill the gap"
        assert np.all(r.u[r.z <= r.z_yield] == 0.0), f"{tag}: motion below the yield height"
        assert abs(r.u[-1] / v - 1.0) < 1e-8, f"{tag}: u(D) = {r.u[-1]} != V"
        assert r.velocity_residual < 1e-10, f"{tag}: velocity residual {r.velocity_residual}"
        assert abs(v_back / v - 1.0) < 1e-8, f"{tag}: driven at tau, the wall moves at {v_back}"
        assert np.all(np.diff(r.mu) >= 0.0), f"{tag}: mu must fall away from the moving wall"
        assert np.all(np.diff(r.u) >= 0.0), f"{tag}: u must grow towards the moving wall"
        assert 0.0 < r.band_90 < r.band_yield, f"{tag}: band_90={r.band_90} vs {r.band_yield}"
    # the weight of the grains adds to the pressure, so the same V needs a larger stress
    for rf, rg in zip(result.no_gravity, result.gravity, strict=True):
        assert rg.tau > rf.tau, f"N={rg.n_eff}: gravity must raise the wall stress"
    # A larger N needs more stress for the same V and thickens the band
    taus = [r.tau for r in result.gravity]
    bands = [r.band_yield for r in result.gravity]
    order = np.argsort([r.n_eff for r in result.gravity])
    assert np.all(np.diff(np.array(taus)[order]) > 0), f"tau must grow with N: {taus}"
    assert np.all(np.diff(np.array(bands)[order]) > 0), f"band must thicken with N: {bands}"
    # Band thickness grows with the confinement P_w / (rho g d), and never fills the gap
    for c in result.bands:
        for name, b in (("yield", c.band_yield_over_d), ("90 %", c.band_90_over_d)):
            assert np.all(np.diff(b) > 0), f"N={c.n_eff}: {name} band not growing with P_w: {b}"
            assert np.all(b < c.gap_over_d), f"N={c.n_eff}: {name} band fills the gap"
        assert np.all(c.mu_wall > law.mu_min), f"N={c.n_eff}: wall friction below mu_min"


def write(result: PlaneShear, outdir: str | Path, fmt: str = "png") -> list[Path]:
    """profiles.csv, band_thickness.csv and plane_shear (figures as png, svg or pdf)."""
    import matplotlib.pyplot as plt

    from granflow.plotting.flows import plot_band_curve, save_figure

    out, m = Path(outdir), result.material
    files = []
    path = out / "profiles.csv"
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        cols = list(result.gravity[0].columns())
        w.writerow(["gravity", "n_eff", "tau", *cols])
        for r in result.no_gravity + result.gravity:
            c = r.columns()
            for row in zip(*(c[k] for k in cols), strict=True):
                w.writerow([int(r.gravity), f"{r.n_eff:g}", f"{r.tau:.12g}",
                            *(f"{x:.12g}" for x in row)])  # fmt: skip
    files.append(path)
    path = out / "band_thickness.csv"
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["n_eff", "p_wall_over_rho_g_d", "band_yield_over_d", "band_90_over_d",
                    "mu_wall"])  # fmt: skip
        for c in result.bands:
            for row in zip(c.p_wall_over_rho_g_d, c.band_yield_over_d, c.band_90_over_d,
                           c.mu_wall, strict=True):  # fmt: skip
                w.writerow([f"{c.n_eff:g}", *(f"{x:.10g}" for x in row)])
    files.append(path)

    fig, (a1, a2, a3) = plt.subplots(1, 3, figsize=(14.0, 4.6), layout="constrained")
    top = result.params["gap_over_d"]
    r0 = result.no_gravity[0]
    a1.plot(r0.u / r0.v_wall, r0.z / m.d, "k-", lw=2.5, alpha=0.35,
            label=r"no gravity, every $\mathcal{N}$: $u = Vz/D$")  # fmt: skip
    for k, r in enumerate(result.no_gravity[1:], start=1):
        a1.plot(r.u / r.v_wall, r.z / m.d, "k", ls=(0, (1, 3 * k)), lw=1)
    for k, r in enumerate(result.gravity):
        for ax in (a1, a2):
            ax.plot(r.u / r.v_wall, r.z / m.d, color=f"C{k}", lw=1.8,
                    label=rf"gravity, $\mathcal{{N}}={r.n_eff:g}$")  # fmt: skip
            ax.axhline(r.z_yield / m.d, color=f"C{k}", lw=0.8, ls=":")
    x_w = result.params["p_wall_over_rho_g_d"]
    a1.set_title(rf"$D={top:g}\,d$, $P_w={x_w:g}\,\rho g d$, $V$={r0.v_wall:g} m/s", fontsize=10)
    a2.set_title("zoom on the moving wall (dotted: yield heights)", fontsize=10)
    zoom = min(top, 1.6 * max(r.band_yield for r in result.gravity) / m.d)
    a2.set_ylim(top - zoom, top + 0.02 * zoom)
    for ax in (a1, a2):
        ax.set_xlabel(r"$u/V$")
        ax.set_ylabel(r"height above the fixed wall $z/d$ (moving wall on top)")
        ax.set_xlim(0.0, 1.02)
        ax.grid(alpha=0.3)
    a1.set_ylim(0.0, top)
    a1.legend(fontsize=8, loc="lower right")
    plot_band_curve(result.bands, a3)
    a3.set_title(rf"band thickness at $V$={r0.v_wall:g} m/s, $D={top:g}\,d$", fontsize=10)
    a3.set_xlabel(r"confinement $P_w/(\rho g d)$")
    files.append(save_figure(fig, out / f"plane_shear.{fmt}"))
    plt.close(fig)
    return files


def report(result: PlaneShear) -> dict[str, Any]:
    """Status of every steady solution, and the figures of merit, for run.json."""
    m = result.material
    solvers = [
        {"name": f"solve_shear gravity={r.gravity} N={r.n_eff:g}", "status": r.status,
         "state": r.state, "message": r.message, "tolerance": r.tolerance,
         "velocity_residual": r.velocity_residual, "iterations": r.iterations}
        for r in result.no_gravity + result.gravity
    ]  # fmt: skip
    solvers += [
        {"name": f"band_thickness_curve N={c.n_eff:g}",
         "status": "ok" if c.ok else next(st for st in c.status if st != "ok"),
         "message": f"band thickness at {c.p_wall_over_rho_g_d.size} wall pressures",
         "points": int(c.p_wall_over_rho_g_d.size)}
        for c in result.bands
    ]  # fmt: skip
    results = {
        "no_gravity": [
            {"n_eff": r.n_eff, "i": float(r.I[0]) if r.I is not None else None,
             "mu_wall": r.tau / r.p_wall}
            for r in result.no_gravity
        ],
        "gravity": [
            {"n_eff": r.n_eff, "mu_wall": r.tau / r.p_wall, "z_yield_over_d": r.z_yield / m.d,
             "band_yield_over_d": r.band_yield / m.d, "band_90_over_d": r.band_90 / m.d}
            for r in result.gravity
        ],
        "bands": [c.to_dict() for c in result.bands],
    }  # fmt: skip
    return {"solvers": solvers, "results": results}


if __name__ == "__main__":
    import sys

    from granflow.cli import main

    sys.exit(main(["case", "run", "plane_shear", *sys.argv[1:]]))
