"""Regenerate the figures and numbers of docs/continuum.md (steady flows); ~5 s.

Run: python docs/make_continuum_figures.py  (writes docs/figures/continuum_*.png and
prints the figures quoted in the text).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from continuum.flows.incline import flow_rule, solve_incline, threshold_curves
from continuum.flows.shear import band_thickness_curve, solve_shear
from continuum.laws.fitting import fit_law
from continuum.laws.thickness import ForterrePouliquen
from continuum.material import GLASS_BEADS, JOP_GLASS_BEADS
from granflow.io.chute_data import compare_chute, load_chute_profile
from granflow.plotting.flows import (
    plot_band_curve,
    plot_chute_comparison,
    plot_hstop,
    plot_incline,
    plot_shear,
    save_figure,
)

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "docs" / "figures"
DATA = ROOT / "tests" / "data" / "lammps"


def main() -> dict[str, object]:
    OUT.mkdir(parents=True, exist_ok=True)
    m, law = GLASS_BEADS, JOP_GLASS_BEADS
    d = m.d
    numbers: dict[str, object] = {}

    # Bagnold profile with and without the surface correction
    runs = [solve_incline(25.0, 10 * d, law, m, pressure=p) for p in ("modified", "hydrostatic")]
    save_figure(plot_incline(runs), OUT / "continuum_incline_pressure.png")
    numbers["incline_25deg_10d"] = {r.pressure: r.to_dict() for r in runs}

    # h_start / h_stop and the flow rule (illustrative thickness law, kappa = 0.9)
    fp = ForterrePouliquen(20.9, 32.76, 2 * d, curve="stop", kappa=0.9)
    alphas = np.linspace(18.0, 36.0, 100)
    curves = threshold_curves(alphas, law, fp, m)
    rule_a = np.array([22.0, 24.0, 26.0, 28.0, 30.0])
    ratios = np.geomspace(1.05, 30.0, 20)
    hh = fp.h_stop(rule_a)[:, None] * ratios[None, :]
    rules = {p: flow_rule(rule_a, hh, law, fp, m, pressure=p) for p in ("modified", "hydrostatic")}
    save_figure(plot_hstop(curves, rules["modified"]), OUT / "continuum_hstop_flow_rule.png")
    beta_theory = 0.4 * math.sqrt(m.phi) * law.i0 * fp.length / d
    layer = {
        p: flow_rule(rule_a, hh, law, fp, m, pressure=p, thickness_model="threshold")
        for p in ("modified", "hydrostatic")
    }
    numbers["flow_rule"] = {
        "beta_modified": rules["modified"].beta(),
        "beta_hydrostatic": rules["hydrostatic"].beta(),
        "beta_modified_threshold_model": layer["modified"].beta(),
        "beta_hydrostatic_threshold_model": layer["hydrostatic"].beta(),
        "beta_thick_limit_theory": beta_theory,
        "h_stop_over_d_at_25": float(fp.h_stop(25.0)) / d,
        "h_start_over_d_at_25": float(fp.h_start(25.0)) / d,
    }

    # plane shear with and without gravity, and the effect of N
    gap, v, rgd = 40 * d, 0.05, m.rho * m.g * d
    sh = [
        solve_shear(law, m, gap=gap, p_wall=10 * rgd, v_wall=v, gravity=False),
        solve_shear(law, m, gap=gap, p_wall=10 * rgd, v_wall=v, gravity=True),
        solve_shear(law, m, gap=gap, p_wall=10 * rgd, v_wall=v, gravity=True, n_eff=4.0),
        solve_shear(law, m, gap=gap, p_wall=10 * rgd, v_wall=v, gravity=True, n_eff=16.0),
    ]
    save_figure(plot_shear(sh), OUT / "continuum_shear.png")
    save_figure(plot_shear(sh, zoom_d=8.0), OUT / "continuum_shear_zoom.png")
    x = np.geomspace(1.0, 1000.0, 13)
    bands = [
        band_thickness_curve(law, m, gap=gap, v_wall=v, p_wall_over_rho_g_d=x, n_eff=n)
        for n in (1.0, 4.0)
    ]
    ax = plot_band_curve(bands)
    save_figure(ax.figure, OUT / "continuum_shear_band.png")
    numbers["shear"] = [r.to_dict() for r in sh]
    numbers["band_curve"] = [b.to_dict() for b in bands]

    # LAMMPS chute flows
    profiles = {a: load_chute_profile(DATA / f"profile_theta{a}.csv") for a in (21, 25)}
    i_all = np.concatenate([p.i[p.bulk(3.0, 0.0) & np.isfinite(p.i)] for p in profiles.values()])
    mu_all = np.concatenate([p.mu[p.bulk(3.0, 0.0) & np.isfinite(p.i)] for p in profiles.values()])
    dem_fit = fit_law(i_all, mu_all, law="exponential")
    numbers["dem_law_fit"] = dict(zip(dem_fit.param_names, dem_fit.values, strict=True))
    chute: dict[str, object] = {}
    for a, prof in profiles.items():
        for lname, lw in (("jop_glass_beads", law), ("exponential_fit_to_dem", dem_fit.law)):
            comps = [compare_chute(prof, lw, pressure=p) for p in ("modified", "hydrostatic")]
            chute[f"{a}deg_{lname}"] = [c.to_dict() for c in comps]
            if lname == "jop_glass_beads" or a == 21:
                name = f"continuum_lammps_{a}deg_{lname}.png"
                save_figure(plot_chute_comparison(comps), OUT / name)
        zt, dem, mod, hyd = prof.surface_shear_ratio(5.0)
        chute[f"{a}deg_surface_shear_ratio"] = {
            "z_top": zt,
            "dem": dem,
            "modified": mod,
            "hydrostatic": hyd,
        }
    numbers["lammps"] = chute
    return numbers


if __name__ == "__main__":
    print(json.dumps(main(), indent=1, default=float))
