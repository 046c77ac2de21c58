"""Phase diagram of one grain on a bumpy line: the four branches of the seed's fig. 2.

Shows the solid (1), unstable-top (2), liquid (3) and flying (4) steady states in the
(v, mu) and (Phi, mu) planes, the transitions mu_s, mu_d, mu_inf, the fitted eq. (3) and
the printed eq. (4), and three trajectories (fig. 1b). Every steady state is a fixed point
of the collision-to-collision return map (core_grain.orbits). About 1.5 s at full
resolution (100 values of mu), most of it drawing the figures, and as long with --fast
(measured: BENCHMARKS.md, "Teaching cases").

Run: granflow case run phase_diagram [--fast] [--set e=0.2]
"""

from __future__ import annotations

import csv
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from scipy.optimize import brentq

from core_grain.integrator import Trajectory, simulate
from core_grain.orbits import PeriodicOrbit, push_state
from core_grain.params import GrainParams
from core_grain.sweeps import branches
from core_grain.transition_points import Transitions, transitions
from granflow.case_runner import Parameter

# Parameters (values and [fast] overrides in case.toml)
PARAMETERS = {
    "e": Parameter("float", "1", "normal restitution coefficient", lo=0.0, hi=1.0),
    "f": Parameter("float", "1", "Coulomb friction coefficient of the contacts", 0.0, 10.0),
    "j": Parameter("float", "1", "moment of inertia I / (m d^2)", 0.0, 1.0, lo_open=True),
    "lam": Parameter("float", "d", "spacing of the line grains", 1.0, 2.0, hi_open=True),
    "mu_min": Parameter("float", "1", "smallest mu = tau / P", 0.0, 10.0, lo_open=True),
    "mu_max": Parameter("float", "1", "largest mu = tau / P", 0.0, 10.0, lo_open=True),
    "n_mu": Parameter("int", "1", "number of mu values", 3, 2000),
    "tol_mu": Parameter("float", "1", "bisection tolerance on mu_d", 1e-9, 1e-2),
    "fit_fraction": Parameter(
        "float", "1", "part of the liquid branch fitted by eq. (3)", 0.0, 1.0, lo_open=True
    ),
    "mu_traj": Parameter("float_list", "1", "mu of the fig. 1b trajectories", 0.0, 10.0),
    "x_traj": Parameter("float", "d", "length of line drawn in fig. 1b", 2.0, 500.0),
    "t_traj": Parameter("float", "sqrt(m/(P d))", "longest time of a trajectory", 0.1, 1e4),
}


def validate(params: dict[str, Any]) -> None:
    """Cross-parameter checks (each parameter's own range is checked by the runner)."""
    if not params["mu_min"] < params["mu_max"]:
        msg = (
            f"mu_min={params['mu_min']} and mu_max={params['mu_max']}: "
            "mu_min must be smaller than mu_max"
        )
        raise ValueError(msg)


@dataclass(frozen=True, eq=False)
class PhaseDiagram:
    """All four branches over mu, the transitions, and the fig. 1b trajectories."""

    params: dict[str, Any]
    grain: GrainParams
    mus: np.ndarray
    branches: list[PeriodicOrbit]
    transitions: Transitions
    trajectories: list[Trajectory]


def mu_d_closed_form(lam: float) -> tuple[float, bool]:
    """mu_d at e = 0, f = 0: root of mu lam k^2/(1-k^2) + cos(theta_h) + mu lam/2 = sqrt(1+mu^2).

    On the e = 0, f = 0 liquid orbit the grain slides without friction from hollow to
    hollow. A collision in the hollow keeps k = cos(2 theta_h) of the tangential
    velocity, so just after it w^2 = 2 mu lam k^2 / (1 - k^2); the orbit exists while
    this energy lifts the grain over the top of the next grain, at tan(theta) = -mu.

    Returns (mu_d, valid): valid if the grain stays in contact down to the hollow
    (N = cos(theta_h) - mu sin(theta_h) - w^2 > 0 there), as for lam = 1; for wider
    spacings (lam = 1.2, 1.3) it takes off before and the formula does not apply.
    """
    th = math.asin(lam / 2.0)
    k2 = math.cos(2.0 * th) ** 2

    def gap(mu: float) -> float:
        return mu * lam * k2 / (1.0 - k2) + math.cos(th) + mu * lam / 2.0 - math.sqrt(1.0 + mu**2)

    mu = float(brentq(gap, 1e-9, math.tan(th), xtol=1e-14))
    w_hollow2 = 2.0 * mu * lam * k2 / (1.0 - k2) + 2.0 * mu * lam  # before the collision
    return mu, math.cos(th) - mu * math.sin(th) - w_hollow2 > 0.0


def _trajectory(p: GrainParams, x_end: float, t_end: float) -> Trajectory:
    """A grain pushed from rest in the hollow (speed 1), until it passes x_end or t_end."""
    x0, y0, vx0, vy0 = push_state(p, 1.0)
    return simulate(p, x0, y0, vx0, vy0, 0.0, t_end, stop=lambda ev: ev.x > x_end)


def run(
    params: dict[str, Any],
    fast: bool = False,
    progress: Callable[[int, int, str], None] | None = None,
) -> PhaseDiagram:
    """Branches 1-4 at n_mu values of mu, the transitions, and the trajectories."""

    def step(k: int, what: str) -> None:
        if progress is not None:
            progress(k, 3, what)

    # Model
    grain = GrainParams(
        mu=params["mu_min"], e=params["e"], f=params["f"], j=params["j"], lam=params["lam"]
    )
    # Solve
    mus = np.linspace(params["mu_min"], params["mu_max"], params["n_mu"])
    step(0, "branches 1-4")
    orbits = branches(grain, mus)
    step(1, "transitions")
    tr = transitions(grain, tol_mu=params["tol_mu"], fit_fraction=params["fit_fraction"])
    step(2, "trajectories")
    trajs = [
        _trajectory(grain.with_mu(mu), params["x_traj"], params["t_traj"])
        for mu in params["mu_traj"]
    ]
    step(3, "done")
    return PhaseDiagram(dict(params), grain, mus, orbits, tr, trajs)


def _branch(result: PhaseDiagram, b: int) -> list[PeriodicOrbit]:
    return [o for o in result.branches if o.branch == b and o.status == "converged"]


def check(result: PhaseDiagram) -> None:
    """Physics checks; raises AssertionError naming the first one that fails."""
    p, tr = result.grain, result.transitions
    mu_s = p.mu_s
    b1, b2, b3, b4 = (_branch(result, b) for b in (1, 2, 3, 4))
    # Branches 1 and 2 exist exactly for mu < mu_s (mu_s = tan(theta_h), fig. 1d).
    below = [m for m in result.mus if m < mu_s]
    assert len(b1) == len(b2) == len(below), "branches 1, 2 must exist for every mu < mu_s"
    # Branch 1 is stable, at rest in the hollow: Phi = pi / (6 lam cos(theta_h)).
    phi_h = math.pi / (6.0 * p.lam * math.cos(p.theta_h))
    assert all(o.stable and o.v == 0.0 and abs(o.phi - phi_h) < 1e-12 for o in b1), "branch 1"
    # Branch 2 is unstable, on top of a grain: tan(theta) = -mu, Phi = pi sqrt(1+mu^2)/(6 lam).
    for o in b2:
        assert not o.stable, f"branch 2 at mu={o.mu} must be unstable"
        assert abs(math.tan(o.z[0]) + o.mu) < 1e-12, f"branch 2 off the top at mu={o.mu}"
        phi_top = math.pi * math.sqrt(1.0 + o.mu**2) / (6.0 * p.lam)
        assert abs(o.phi - phi_top) < 1e-12, f"branch 2 Phi at mu={o.mu}"
    # Branch 4 is unstable, and it is eq. (4) with f = 0 and the line spacing:
    # v^2 = lam (1 + mu^2)(1 - e) / (2 mu (1 + e)) (the impulse at impact is normal).
    assert b4 or p.e == 1.0, "branch 4 not found"
    for o in b4:
        assert not o.stable, f"branch 4 at mu={o.mu} must be unstable"
        v_th = math.sqrt(p.lam * (1 + o.mu**2) * (1 - p.e) / (2 * o.mu * (1 + p.e)))
        assert abs(o.v / v_th - 1.0) < 1e-6, f"branch 4 at mu={o.mu}: v={o.v}, closed form {v_th}"
    if tr.status == "no-liquid":
        # above the triple point: no stable liquid orbit anywhere the search looked
        assert not [o for o in b3 if o.mu <= 1.2 * mu_s], "branch 3 found, but no mu_d"
        return
    _check_liquid(result, b3)


def _check_liquid(result: PhaseDiagram, b3: list[PeriodicOrbit]) -> None:
    p, tr, mu_s = result.grain, result.transitions, result.grain.mu_s
    # Transitions: the liquid branch lies between mu_d and mu_inf, and mu_d < mu_s
    # (hysteresis: a moving grain keeps moving below the threshold that starts it).
    assert tr.status == "converged", f"transitions: {tr.status}: {tr.message}"
    assert 0.0 < tr.mu_d < mu_s, f"mu_d={tr.mu_d} must lie in (0, mu_s={mu_s})"
    assert tr.mu_d < tr.mu_inf, f"mu_inf={tr.mu_inf} must exceed mu_d={tr.mu_d}"
    assert len(b3) >= 3, "too few points on the liquid branch"
    for o in b3:
        assert o.stable, f"branch 3 must be stable, mu={o.mu}"
        assert o.multiplier < 1.0, f"branch 3 multiplier {o.multiplier} at mu={o.mu}"
        assert tr.mu_d - tr.tol_mu <= o.mu <= tr.mu_inf + 1e-4, f"branch 3 outside at {o.mu}"
        assert o.residual < 1e-8, f"branch 3 fixed point not converged at mu={o.mu}"
    v3 = np.array([o.v for o in b3])
    assert np.all(np.diff(v3) > 0.0), "the liquid branch velocity must grow with mu"
    # Eq. (3) describes the lower part of the liquid branch (measured rms 0.0035 at e=f=0).
    assert tr.fit_rms < 0.02 * tr.I_d, f"eq. (3) fit rms {tr.fit_rms} vs I_d {tr.I_d}"
    # At e = 0, f = 0 mu_d has a closed form where the grain stays on the line down to
    # the hollow (see mu_d_closed_form).
    if p.e == 0.0 and p.f == 0.0:
        mu_dc, valid = mu_d_closed_form(p.lam)
        if valid:
            assert abs(tr.mu_d - mu_dc) < max(1e-4, 2 * tr.tol_mu), f"mu_d={tr.mu_d} vs {mu_dc}"
    # Fig. 1b: below mu_d the pushed grain gets trapped (solid), between mu_d and mu_inf
    # it moves at the liquid speed, above mu_inf it accelerates (gas) -- when the push
    # (speed 1) is enough to leave the first hollow, which it is for the seed's values.
    for mu, traj in zip(result.params["mu_traj"], result.trajectories, strict=True):
        assert traj.status in ("trapped", "stopped", "completed"), f"mu={mu}: {traj.message}"
        if mu < tr.mu_d:
            assert traj.status == "trapped", f"mu={mu} < mu_d: the grain must get trapped"


def _fmt(x: Any) -> Any:
    return f"{x:.10g}" if isinstance(x, float) else x


def write(result: PhaseDiagram, outdir: str | Path, fmt: str = "png") -> list[Path]:
    """branches.csv, transitions.csv, trajectories.csv and figs. 2 and 1b (png, svg or pdf)."""
    import matplotlib.pyplot as plt

    from granflow.plotting import grain as plotting

    out = Path(outdir)
    files = []
    # Data
    path = out / "branches.csv"
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(
            ["branch", "mu", "v", "phi", "stable", "multiplier", "period", "residual", "status"]
        )
        for o in result.branches:
            w.writerow(
                [
                    o.branch,
                    *map(_fmt, (o.mu, o.v, o.phi)),
                    int(o.stable),
                    *map(_fmt, (o.multiplier, o.period, o.residual)),
                    o.status,
                ]
            )
    files.append(path)
    path = out / "transitions.csv"
    tr = result.transitions.as_dict()
    tr["fit_mu_lo"], tr["fit_mu_hi"] = tr.pop("fit_range")
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(tr.keys())
        w.writerow(map(_fmt, tr.values()))
    files.append(path)
    path = out / "trajectories.csv"
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["mu", "t", "x", "y", "mode"])
        for traj in result.trajectories:
            t = np.linspace(0.0, plotting.motion_end(traj), 1000)
            x, y = traj.positions(t)
            for row in zip(t, x, y, traj.modes(t), strict=True):
                w.writerow([_fmt(traj.params.mu), *map(_fmt, map(float, row[:3])), int(row[3])])
    files.append(path)
    # Figures
    mu_max = result.params["mu_max"]
    fig = plotting.plot_fig2(result.branches, result.transitions, result.grain, mu_max=mu_max)
    files.append(plotting.save_figure(fig, out / f"phase_diagram.{fmt}"))
    n = len(result.trajectories)
    if n:
        fig, axes = plt.subplots(n, 1, figsize=(12.0, 1.9 * n + 0.6), layout="constrained")
        axes = np.atleast_1d(axes)
        x_range = (-0.6, result.params["x_traj"] + 0.6)
        for ax, traj in zip(axes, result.trajectories, strict=True):
            mu = traj.params.mu
            state = _regime(mu, result.transitions)
            plotting.plot_trajectory(traj, ax, x_range=x_range, label=rf"$\mu$ = {mu:g}: {state}")
        fig.suptitle("A grain pushed from rest in a hollow (seed fig. 1b)", fontsize=14)
        files.append(plotting.save_figure(fig, out / f"trajectories.{fmt}"))
    return files


def _regime(mu: float, tr: Transitions) -> str:
    if not (math.isfinite(tr.mu_d) and math.isfinite(tr.mu_inf)):
        return ""
    if mu < tr.mu_d:
        return "solid"
    return "liquid" if mu < tr.mu_inf else "gas"


def report(result: PhaseDiagram) -> dict[str, Any]:
    """Status of every branch and solver, and the transitions, for run.json."""
    solvers = []
    for b in (1, 2, 3, 4):
        pts = [o for o in result.branches if o.branch == b]
        solvers.append(
            {
                "name": f"branch {b}",
                "solver": "equilibrium" if b < 3 else "fixed point of the return map (MINPACK)",
                "points": len(pts),
                "converged": sum(o.status == "converged" for o in pts),
                "stable": sum(bool(o.stable) for o in pts),
                "mu_range": [
                    min((o.mu for o in pts), default=math.nan),
                    max((o.mu for o in pts), default=math.nan),
                ],
                "max_residual": max((o.residual for o in pts), default=math.nan),
                "tol": max((o.tol for o in pts), default=math.nan),
                "messages": sorted({o.message for o in pts}),
            }
        )
    tr = result.transitions
    solvers.append(
        {
            "name": "transitions",
            "status": tr.status,
            "message": tr.message,
            "tol_mu": tr.tol_mu,
            "fit_points": tr.fit_points,
            "fit_rms": tr.fit_rms,
        }
    )
    for traj in result.trajectories:
        solvers.append(
            {
                "name": f"trajectory mu={traj.params.mu:g}",
                "status": traj.status,
                "message": traj.message,
                "rtol": traj.rtol,
            }
        )
    # run.json keys in the JSON dialect of docs/cli.md: the inertial number is spelled i
    results = {
        k.lower(): getattr(tr, k)
        for k in (
            "mu_s",
            "mu_d",
            "mu_inf",
            "I_d",
            "dmu",
            "I_inf",
            "I_d_err",
            "dmu_err",
            "fit_range",
            "fit_rms",
        )
    }
    p = result.grain
    if p.e == 0.0 and p.f == 0.0:
        mu_dc, valid = mu_d_closed_form(p.lam)
        results["mu_d_closed_form"] = mu_dc if valid else None
    return {"solvers": solvers, "results": results}


if __name__ == "__main__":
    import sys

    from granflow.cli import main

    sys.exit(main(["case", "run", "phase_diagram", *sys.argv[1:]]))
