"""Computations a sweep can run: pure functions of a parameter dict.

Each registered :class:`Computation` maps the parameters of one grid point (those
the sweep file gives; the computation fills in its defaults) and the point's
:class:`numpy.random.SeedSequence` to a flat dict of numbers and strings, plus
``status`` ("ok" or "failed": the solver ran but did not converge) and
``reason``. :func:`run_point` is what a worker executes: it wraps the call so that
an exception (bad parameters, a bug, a floating-point error) becomes a record with
status "error" and its reason, never a lost point.

Registered computations:

* ``grain.liquid_state``: forward run of the single grain from a push and the
  classification of its long-time state (core_grain.orbits.liquid_state);
* ``grain.transitions``: mu_s, mu_d, mu_inf, I_d, dmu, I_inf for one (e, f, j, lam)
  (core_grain.transition_points.transitions);
* ``grain.gas``: ensemble-averaged acceleration of the gaseous grain from random
  starts drawn from the point's seed (core_grain.gas.gas_point);
* ``continuum.incline``: steady inclined plane with a mu(I) law and an optional
  thickness law (continuum.flows.incline.solve_incline);
* ``continuum.shear``: steady plane shear between rough walls, with or without
  gravity across the gap, and its shear band (continuum.flows.shear.solve_shear);
* ``continuum.front``: one avalanche-front scenario, rigid or erodible incline, and
  the measured front speed and slopes (continuum.fronts.scenarios).

Deterministic computations ignore the seed; stochastic ones (ensembles) must draw
every random number from it, so that a point's result does not depend on which
worker computes it, nor on how many there are.
"""

from __future__ import annotations

import math
import os
import socket
import time
import warnings
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

Outputs = dict[str, float | int | str]
TaskFunc = Callable[[Mapping[str, Any], np.random.SeedSequence], Outputs]

STATUSES = ("ok", "failed", "error", "crashed")
"""Record statuses: computed; solver did not converge; exception; worker process died."""


@dataclass(frozen=True)
class Param:
    """A parameter of a computation: name, kind ("float", "int", "str"), default, meaning."""

    name: str
    kind: str
    default: Any
    doc: str
    choices: tuple[str, ...] = ()

    @property
    def required(self) -> bool:
        return self.default is None


@dataclass(frozen=True)
class Computation:
    """A named pure function of a parameter dict and a seed, with its parameters."""

    name: str
    func: TaskFunc
    params: tuple[Param, ...]
    summary: str
    stochastic: bool = False
    modules: tuple[str, ...] = ()  # imported once by a forkserver before it forks workers

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(p.name for p in self.params)

    def param(self, name: str) -> Param:
        for p in self.params:
            if p.name == name:
                return p
        msg = f"unknown parameter {name!r} for {self.name}; allowed: {list(self.names)}"
        raise ValueError(msg)

    def resolve(self, given: Mapping[str, Any]) -> dict[str, Any]:
        """Defaults completed by the given values; unknown or missing names are errors."""
        unknown = [k for k in given if k not in self.names]
        if unknown:
            msg = f"unknown parameter(s) {unknown} for {self.name}; allowed: {list(self.names)}"
            raise ValueError(msg)
        out = {p.name: p.default for p in self.params}
        out.update(given)
        missing = [k for k, v in out.items() if v is None and self.param(k).required]
        if missing:
            msg = f"{self.name} needs parameter(s) {missing}"
            raise ValueError(msg)
        return out


def _finite_or_nan(x: float | None) -> float:
    return math.nan if x is None else float(x)


# --- grain.liquid_state --------------------------------------------------------------

_GRAIN_PARAMS = (
    Param("mu", "float", 0.3, "rescaled shear stress tau/P, in [0, 10]"),
    Param("e", "float", 0.0, "normal restitution, in [0, 1]"),
    Param("f", "float", 0.0, "contact friction, in [0, 10]"),
    Param("j", "float", 1.0 / 20.0, "moment of inertia I/(m d^2), in (0, 1]"),
    Param("lam", "float", 1.0, "spacing of the line grains / d, in [1, 2)"),
)


def _grain(params: Mapping[str, Any]):
    from core_grain.params import GrainParams

    return GrainParams(
        mu=params["mu"], e=params["e"], f=params["f"], j=params["j"], lam=params["lam"]
    )


def liquid_state_task(params: Mapping[str, Any], seed: np.random.SeedSequence) -> Outputs:
    """Long-time state of a grain pushed from a hollow (Andreotti 2007, fig. 2 branch 3).

    Outputs: ``kind`` (periodic, period-k, irregular, gas, solid, unresolved), mean
    velocity ``v`` and its standard error ``v_err`` (d sqrt(P d / m)), and for a
    periodic orbit its ``period``, packing fraction ``phi``, largest Floquet
    ``multiplier`` and ``stable`` (1/0; -1 without a periodic orbit). "unresolved"
    (the run ended before n_grains grains) and a non-finite velocity of a bounded
    state are "failed".
    """
    from core_grain.orbits import liquid_state

    p = _grain(params)
    n = int(params["n_grains"])
    if n < 20:  # liquid_state needs 10 batches of at least one grain in its second half
        msg = f"n_grains={n} is out of range: n_grains must be >= 20"
        raise ValueError(msg)
    st = liquid_state(p, n_grains=n, speed=float(params["speed"]))
    orb = st.orbit
    out: Outputs = {
        "kind": st.kind,
        "v": float(st.v),
        "v_err": float(st.v_err),
        "period": math.nan if orb is None else float(orb.period),
        "phi": math.nan if orb is None else float(orb.phi),
        "multiplier": math.nan if orb is None else float(orb.multiplier),
        "stable": -1 if orb is None else int(bool(orb.stable)),
        "n_impacts": len(st.states),
    }
    if st.kind == "unresolved":
        return {**out, "status": "failed", "reason": "run ended before n_grains grains"}
    if st.kind == "gas":
        return {**out, "status": "ok", "reason": "gas: the grain accelerates, no mean velocity"}
    if not math.isfinite(st.v):
        return {**out, "status": "failed", "reason": f"{st.kind} state with a non-finite v"}
    return {**out, "status": "ok", "reason": st.kind}


# --- grain.transitions ---------------------------------------------------------------


def transitions_task(params: Mapping[str, Any], seed: np.random.SeedSequence) -> Outputs:
    """Transition points mu_s, mu_d, mu_inf and the eq. (3) fit I_d, dmu for (e, f, j, lam).

    The grain's mu is irrelevant (each transition is a value of mu). "no-liquid"
    (above the triple point) is a result, status "ok"; the core's "failed" is "failed".
    """
    from core_grain.transition_points import transitions

    p = _grain({**params, "mu": 0.3})
    tr = transitions(
        p,
        tol_mu=float(params["tol_mu"]),
        fit_fraction=float(params["fit_fraction"]),
        n_fit=int(params["n_fit"]),
    )
    out: Outputs = {
        k: float(getattr(tr, k))
        for k in ("mu_s", "mu_d", "mu_inf", "I_d", "dmu", "I_inf", "I_d_err", "dmu_err")
    }
    out.update(
        fit_lo=float(tr.fit_range[0]),
        fit_hi=float(tr.fit_range[1]),
        fit_points=int(tr.fit_points),
        fit_rms=float(tr.fit_rms),
        solver_status=tr.status,
    )
    status = "failed" if tr.status == "failed" else "ok"
    return {**out, "status": status, "reason": tr.message}


# --- grain.gas -----------------------------------------------------------------------


def gas_task(params: Mapping[str, Any], seed: np.random.SeedSequence) -> Outputs:
    """Ensemble-averaged acceleration <v'> of the gaseous grain at one mu (seed fig. 4b).

    ``ensemble`` random gaseous starts drawn from the point's SeedSequence
    (core_grain.gas.gas_point). Outputs: ``accel`` = <v'> and its standard error
    ``accel_sem`` (P d^2 / m units), ``mu_g_est`` = mu - <v'> (eq. (5) predicts the
    constant mu_g in the accelerated regime), the gaseous fraction and ``used_in_fit``.
    Fewer than 2 runs with a measurable window is "failed".
    """
    from core_grain.gas import gas_point

    p = _grain(params)
    g = gas_point(
        p,
        ensemble=int(params["ensemble"]),
        seed=seed,
        n_collisions=int(params["n_collisions"]),
        v0=(float(params["v0_lo"]), float(params["v0_hi"])),
        v_exit=float(params["v_exit"]),
        v_max=float(params["v_max"]),
        n_skip=int(params["n_skip"]),
        gas_fraction_min=float(params["gas_fraction_min"]),
    )
    out: Outputs = {
        "accel": g.mean,
        "accel_sem": g.sem,
        "accel_std": g.std,
        "mu_g_est": p.mu - g.mean,
        "n_runs": g.n,
        "n_failed": g.n_failed,
        "gas_fraction": g.gas_fraction,
        "v_end_median": g.v_end_median,
        "used_in_fit": int(g.used_in_fit),
    }
    if g.n < 2:
        reason = f"only {g.n} of {g.n + g.n_failed} runs had a measurable window"
        return {**out, "status": "failed", "reason": reason}
    return {**out, "status": "ok", "reason": f"{g.n} runs, gaseous fraction {g.gas_fraction:.3g}"}


# --- continuum.incline ---------------------------------------------------------------

_JOP = ("mu_s", "mu_2", "i0")
_EXP = ("mu_d", "dmu", "i_d")
_THICK = ("theta_1_deg", "theta_2_deg", "thickness_l", "curve", "kappa")


def _incline_defaults() -> tuple[Param, ...]:
    # defaults are the package's default law and material, read where they are defined
    from continuum.material import EXPONENTIAL_ILLUSTRATIVE as ex
    from continuum.material import GLASS_BEADS as gb
    from continuum.material import JOP_GLASS_BEADS as jop

    return (
        Param("alpha_deg", "float", None, "slope (degrees), in (0, 90)"),
        Param("h", "float", None, "layer thickness (m), > 0"),
        Param("law", "str", "jop", "mu(I) law", ("jop", "exponential")),
        Param("mu_s", "float", jop.mu_s, "Jop law: mu at I -> 0"),
        Param("mu_2", "float", jop.mu_2, "Jop law: mu at I -> infinity"),
        Param("i0", "float", jop.i0, "Jop law: I_0"),
        Param("mu_d", "float", ex.mu_d, "exponential law (eq. 6): mu_d"),
        Param("dmu", "float", ex.dmu, "exponential law: dmu"),
        Param("i_d", "float", ex.i_d, "exponential law: I_d"),
        Param("d", "float", gb.d, "grain diameter (m)"),
        Param("rho_p", "float", gb.rho_p, "grain density (kg/m^3)"),
        Param("phi", "float", gb.phi, "solid fraction"),
        Param("g", "float", gb.g, "gravity (m/s^2)"),
        Param("n_eff", "float", 1.0, "effective N of the quasi-local inertial number, >= 1"),
        Param("pressure", "str", "modified", "pressure model", ("modified", "hydrostatic")),
        Param("n_points", "int", 201, "grid points across the layer, >= 2"),
        Param(
            "thickness",
            "str",
            "none",
            "thickness law mu_d(h)",
            ("none", "forterre", "pouliquen1999"),
        ),
        Param("theta_1_deg", "float", math.nan, "thickness law: thick-layer angle (deg)"),
        Param("theta_2_deg", "float", math.nan, "thickness law: thin-layer angle (deg)"),
        Param("thickness_l", "float", math.nan, "thickness law: length L (m)"),
        Param("curve", "str", "stop", "thickness law describes", ("stop", "start")),
        Param("kappa", "float", 1.0, "mu_d(h) / mu_s(h), in (0, 1]"),
        Param(
            "thickness_model",
            "str",
            "arrest",
            "how the thickness law acts: stop/start only (arrest) or the layer's threshold",
            ("arrest", "threshold"),
        ),
    )


def _law(params: Mapping[str, Any]):
    """The Jop or eq. (6) law of ``params``; a parameter of the other law is an error."""
    from continuum.laws.rheology import ExponentialLaw, JopLaw

    given = params.get("_given", ())
    law_name = params["law"]
    other = _EXP if law_name == "jop" else _JOP
    stray = [k for k in other if k in given]
    if stray:
        own = _JOP if law_name == "jop" else _EXP
        msg = f"parameter(s) {stray} do not apply to law={law_name!r}, which takes {list(own)}"
        raise ValueError(msg)
    if law_name == "jop":
        return JopLaw(params["mu_s"], params["mu_2"], params["i0"])
    return ExponentialLaw(params["mu_d"], params["dmu"], params["i_d"])


def _material(params: Mapping[str, Any]):
    from continuum.material import Material

    return Material(d=params["d"], rho_p=params["rho_p"], phi=params["phi"], g=params["g"])


def _thickness_law(params: Mapping[str, Any], *, kappa_alone: bool = True):
    """The thickness law of ``params`` (None: no thickness dependence).

    ``kappa_alone``: with thickness "none", kappa != 1 still gives NoThickness(kappa)
    (incline); otherwise (fronts, where mu_s is its own parameter) it is an error.
    """
    from continuum.laws.thickness import ForterrePouliquen, NoThickness, PouliquenExponential

    given = params.get("_given", ())
    kind = params["thickness"]
    if kind == "none":
        stray = [k for k in (_THICK if not kappa_alone else _THICK[:3]) if k in given]
        if stray:
            msg = f"parameter(s) {stray} need thickness='forterre' or 'pouliquen1999'"
            raise ValueError(msg)
        return None if params["kappa"] == 1.0 else NoThickness(kappa=params["kappa"])
    missing = [k for k in _THICK[:3] if not math.isfinite(params[k])]
    if missing:
        msg = f"thickness={kind!r} needs parameter(s) {missing}"
        raise ValueError(msg)
    cls = ForterrePouliquen if kind == "forterre" else PouliquenExponential
    return cls(
        params["theta_1_deg"],
        params["theta_2_deg"],
        params["thickness_l"],
        curve=params["curve"],
        kappa=params["kappa"],
    )


def incline_task(params: Mapping[str, Any], seed: np.random.SeedSequence) -> Outputs:
    """Steady uniform flow on an incline: state, I, surface and mean velocity, Froude.

    Outputs in SI units (velocities m/s, flux m^2/s) and ``u_surface_over_sqrt_gd``.
    An accelerating layer (no steady state) is a result: status "ok" with
    ``state`` "accelerating" and NaN velocities.
    """
    from continuum.flows.incline import solve_incline

    law, mat = _law(params), _material(params)
    thickness = _thickness_law(params)
    r = solve_incline(
        params["alpha_deg"],
        params["h"],
        law,
        mat,
        thickness=thickness,
        n_eff=params["n_eff"],
        pressure=params["pressure"],
        n_points=params["n_points"],
        thickness_model=params["thickness_model"],
    )
    d = r.to_dict()
    out: Outputs = {
        "state": r.state,
        "state_from_rest": r.state_from_rest,
        "bistable": int(r.bistable),
        "mu_s_h": float(r.mu_s_h),
        "mu_d_h": float(r.mu_d_h),
        "I": _finite_or_nan(r.i_flow),
        "u_surface": _finite_or_nan(r.u_surface),
        "u_mean": _finite_or_nan(r.u_mean),
        "flux": _finite_or_nan(r.flux),
        "froude": _finite_or_nan(r.froude),
        "u_surface_over_sqrt_gd": _finite_or_nan(d["u_surface_over_sqrt_gd"]),
        "solver_status": r.status,
    }
    return {**out, "status": "ok", "reason": r.message}


# --- continuum.shear -----------------------------------------------------------------

_GRAVITY = {"off": False, "on": True}


def _shear_params() -> tuple[Param, ...]:
    # law and material parameters are those of continuum.incline (same defaults)
    shared = {p.name: p for p in _incline_defaults()}
    return (
        Param("gap", "float", None, "gap D between the walls (m), > 0"),
        Param("p_wall", "float", None, "normal stress P_w of the moving wall (Pa), > 0"),
        Param(
            "v_wall",
            "float",
            math.nan,
            "imposed wall velocity V (m/s), >= 0; give exactly one of v_wall and tau",
        ),
        Param(
            "tau",
            "float",
            math.nan,
            "imposed shear stress (Pa), >= 0; give exactly one of v_wall and tau",
        ),
        Param(
            "gravity",
            "str",
            "off",
            "gravity across the gap: 'on' P = P_w + rho g (D - z) (the flow localises at "
            "the moving wall), 'off' P = P_w (linear profile)",
            tuple(_GRAVITY),
        ),
        *(shared[k] for k in ("law", *_JOP, *_EXP, "d", "rho_p", "phi", "g", "n_eff")),
    )


def shear_task(params: Mapping[str, Any], seed: np.random.SeedSequence) -> Outputs:
    """Steady plane shear between rough walls (continuum.flows.shear.solve_shear).

    Outputs (SI): ``state`` (static, flowing, accelerating), ``driven`` (velocity or
    stress), ``wall_velocity`` V (m/s) and ``shear_stress`` tau (Pa), the imposed one
    and the computed one (output names differ from the parameters v_wall and tau so
    that both can be swept), ``mu_wall`` = tau / P_w, ``I_wall`` at the moving wall,
    the band thicknesses ``band_yield`` (where mu > mu_min) and ``band_90`` (u falls
    from V to V/10), also over d,
    ``z_yield``, ``gap_over_d``, ``p_wall_over_rho_g_d`` and the solver's
    ``velocity_residual``, ``iterations``, ``tolerance``, ``solver_status``.
    Accelerating (tau / P_w >= mu_max) is a result, status "ok": ``wall_velocity``,
    ``I_wall`` and ``band_90`` are NaN and ``state`` says why. A Brent search that
    finds no steady tau for an imposed V is "failed". Each point costs well under a
    millisecond without gravity and a few with it (two-point output grid).
    """
    from continuum.flows.shear import solve_shear

    v, t = float(params["v_wall"]), float(params["tau"])
    if math.isnan(v) == math.isnan(t):
        got = "neither" if math.isnan(v) else "both"
        msg = f"continuum.shear needs exactly one of v_wall (m/s) and tau (Pa); got {got}"
        raise ValueError(msg)
    law, mat = _law(params), _material(params)
    gap = float(params["gap"])
    try:
        r = solve_shear(
            law,
            mat,
            gap=gap,
            p_wall=params["p_wall"],
            v_wall=None if math.isnan(v) else v,
            tau=None if math.isnan(t) else t,
            gravity=_GRAVITY[params["gravity"]],
            n_eff=params["n_eff"],
            z=[0.0, gap] if math.isfinite(gap) and gap > 0.0 else None,  # scalars only
        )
    except RuntimeError as exc:  # Brent on V(tau) = V: no bracket or no convergence
        return {"state": "no_steady_state", "status": "failed", "reason": str(exc)}
    flowing = r.state != "accelerating"
    rgd = mat.rho * mat.g * mat.d
    out: Outputs = {
        "state": r.state,
        "driven": r.driven,
        "wall_velocity": float(r.v_wall) if flowing else math.nan,
        "shear_stress": float(r.tau),
        "mu_wall": float(r.tau / r.p_wall),
        "I_wall": float(r.I[-1]) if r.I is not None else math.nan,
        "z_yield": float(r.z_yield),
        "band_yield": float(r.band_yield),
        "band_90": float(r.band_90) if flowing else math.nan,
        "band_yield_over_d": float(r.band_yield / mat.d),
        "band_90_over_d": float(r.band_90 / mat.d) if flowing else math.nan,
        "gap_over_d": float(r.gap / mat.d),
        "p_wall_over_rho_g_d": float(r.p_wall / rgd) if rgd > 0.0 else math.nan,
        "velocity_residual": float(r.velocity_residual),
        "iterations": int(r.iterations),
        "tolerance": float(r.tolerance),
        "solver_status": r.status,
    }
    reason = r.message
    if not flowing:
        reason += "; wall_velocity, I_wall and band_90 are NaN (no steady profile)"
    if rgd <= 0.0:
        reason += "; g = 0: p_wall_over_rho_g_d is NaN"
    return {**out, "status": "ok", "reason": reason}


# --- continuum.front -----------------------------------------------------------------

_FRONT_LAW = ("mu_d", "dmu", "i_d", "mu_inf", "mu_s")
_FRONT_LAWS = ("transitions", "jop", "exponential", "grain")
# parameters that a law does not take (e, f: of the grain; mu_s is every law's)
_NOT_FOR_LAW = {
    "transitions": ("mu_2", "i0"),
    "jop": ("mu_d", "dmu", "i_d", "e", "f"),
    "exponential": ("mu_2", "i0", "e", "f"),
    "grain": ("mu_d", "dmu", "i_d", "mu_2", "i0"),
}
_GAS = ("ejection_speed", "mu_g", "hop_time", "capture", "i_inf", "interface")
_GRAIN_EXCHANGE = ("exchange_factor", "erosion_thickness", "erosion_bound", "deposition")
_RIGID_ONLY = ("h_inf",)
_ERODIBLE_ONLY = (
    "bed",
    "trigger",
    "h_in",
    "release_length",
    "release_depth",
    "erosion_speed",
    "exchange",
)


def _front_params() -> tuple[Param, ...]:
    thick = {p.name: p for p in _incline_defaults()}
    return (
        Param("scenario", "str", "rigid", "front scenario", ("rigid", "erodible")),
        Param(
            "alpha_deg",
            "float",
            math.degrees(math.atan(0.3)),
            "incline angle (deg); rigid: mu_d(h_inf) < tan(alpha) < mu_inf, erodible: "
            "mu_d(bed) < tan(alpha) < mu_s(bed)",
        ),
        Param(
            "e",
            "float",
            0.0,
            "restitution of the single grain giving the rheology; (e, f) = (0, 0) and "
            "(0.5, 0.25) are tabulated (instant),"
            " others run core_grain.transition_points (seconds)",
        ),
        Param("f", "float", 0.0, "contact friction of the single grain"),
        Param(
            "law",
            "str",
            "transitions",
            "mu(I) law: eq. (6) of the grain's transitions for (e, f) (today's default), or "
            "those of continuum.incline (jop, exponential) or eq. (6) fitted to the grain "
            "(grain, seconds); mu_inf defaults to the law's maximum for jop and exponential",
            _FRONT_LAWS,
        ),
        *(
            Param(
                k,
                "float",
                math.nan,
                f"{k}: override (transitions) or the law's parameter (NaN: default)",
            )
            for k in _FRONT_LAW
        ),
        Param("mu_2", "float", math.nan, "jop: mu at I -> infinity (NaN: glass beads)"),
        Param("i0", "float", math.nan, "jop: I_0 (NaN: glass beads)"),
        Param(
            "thickness",
            "str",
            "none",
            "thickness law mu_d(h), mu_s(h) (none: thresholds mu_d and mu_s)",
            ("none", "forterre", "pouliquen1999"),
        ),
        *(thick[k] for k in _THICK),
        Param(
            "grain_diameter", "float", 5e-4, "grain diameter (m), converts h for the thickness law"
        ),
        Param("phi", "float", 0.6, "packing fraction of the flowing layer, in (0, 0.75]"),
        Param("n_eff", "float", 1.0, "effective N of the quasi-local inertial number, >= 1"),
        Param("pressure", "str", "modified", "pressure model", ("modified", "hydrostatic")),
        Param("h_inf", "float", 2.0, "rigid: thickness of the fed uniform flow (d)"),
        Param("bed", "float", 5.0, "erodible: thickness of the static layer (d), > 0"),
        Param(
            "trigger",
            "str",
            "feed",
            "erodible: feed the uniform flow at x = 0, or release a surface patch at rest",
            ("feed", "release"),
        ),
        Param("h_in", "float", 2.0, "erodible feed: thickness of the fed flow (d)"),
        Param("release_length", "float", 20.0, "erodible release: patch length (d)"),
        Param("release_depth", "float", 2.0, "erodible release: patch depth (d), in (0, bed]"),
        Param("erosion_speed", "float", 1.0, "erodible: exchange velocity V_e (sqrt(g d)), >= 0"),
        Param(
            "exchange",
            "str",
            "stress",
            "erodible: interface stress ratio, load-weighted or the bed slope alone (BCRE)",
            ("stress", "slope"),
        ),
        Param(
            "length",
            "float",
            100.0,
            "domain length L (d); 100 with 200 cells keeps a point under ~1 s "
            "(0.4-0.8 s measured), well below the ~5 s budget of a sweep point",
        ),
        Param(
            "cells",
            "int",
            200,
            "cells, >= 4; dx = L / cells <= 0.5 d resolves the front band 0.02-0.2 h_ref "
            "(at dx = 1 d it is not resolved); the cost grows about as cells at fixed L",
        ),
        Param(
            "t_end",
            "float",
            math.nan,
            "end time (sqrt(d/g)); NaN: rigid 0.7 L / c (front near 0.8 L), erodible 0.75 L",
        ),
        Param("n_snapshots", "int", 41, "stored snapshots (the speed fit uses the last half)"),
        Param("cfl", "float", 0.4, "Courant number, in (0, 0.5]"),
        Param("order", "int", 2, "spatial order of the scheme, 1 or 2"),
        Param(
            "ejection",
            "str",
            "off",
            "erodible: gas layer of grains ejected above mu_inf (docs/fronts_three_layer.md)",
            ("off", "on"),
        ),
        Param("ejection_speed", "float", math.nan, "V_g (sqrt(g d)); NaN: sqrt(cos a) / I_inf"),
        Param("mu_g", "float", math.nan, "gas friction; NaN: stored for the grain (e, f)"),
        Param("hop_time", "float", math.nan, "flight time per launch speed; NaN: 0.436"),
        Param("capture", "float", 1.0, "capture probability per hop, in [0.01, 1]"),
        Param("i_inf", "float", math.nan, "liquid speed at mu_inf (grain units); NaN: stored"),
        Param(
            "interface",
            "str",
            "grain",
            "ejection on: the grain exchange closures or today's E",
            ("grain", "today"),
        ),
        Param("exchange_factor", "float", 1.0, "k_x of the grain deposition and erosion rates"),
        Param("erosion_thickness", "float", 1.0, "h_e (d) of the grain erosion closure"),
        Param(
            "erosion_bound",
            "str",
            "on",
            "grain erosion capped by the momentum the interface (at most mu_inf) can give",
            ("on", "off"),
        ),
        Param(
            "deposition",
            "str",
            "bound",
            "grain deposition time: the bound tau_0 + I/(mu_d - mu_i) or the single grain's",
            ("bound", "grain"),
        ),
    )


def _front_rheology(params: Mapping[str, Any]):
    """FrontRheology of ``law`` with its parameters, as ``granflow front`` builds it."""
    from continuum.fronts.model import (
        FrontRheology,
        grain_law_rheology,
        law_rheology,
        params_from_grain,
    )
    from continuum.laws.rheology import ExponentialLaw, JopLaw
    from continuum.material import EXPONENTIAL_ILLUSTRATIVE, JOP_GLASS_BEADS
    from core_grain.params import GrainParams

    name = params["law"]
    stray = [k for k in _NOT_FOR_LAW[name] if k in params.get("_given", ())]
    if stray:
        msg = f"parameter(s) {stray} do not apply to law={name!r}"
        raise ValueError(msg)

    def given(k: str, default: float | None = None) -> float | None:
        return default if math.isnan(float(params[k])) else float(params[k])

    common = {
        "thickness": _thickness_law(params, kappa_alone=False),
        "grain_diameter_m": params["grain_diameter"],
    }
    if name == "jop":  # mu_s is the law's (one threshold)
        j = JOP_GLASS_BEADS
        law = JopLaw(given("mu_s", j.mu_s), given("mu_2", j.mu_2), given("i0", j.i0))
        return law_rheology(law, mu_inf=given("mu_inf"), **common)
    if name == "exponential":
        x = EXPONENTIAL_ILLUSTRATIVE
        law = ExponentialLaw(given("mu_d", x.mu_d), given("dmu", x.dmu), given("i_d", x.i_d))
        return law_rheology(law, mu_inf=given("mu_inf"), mu_s=given("mu_s"), **common)
    if name == "grain":
        return grain_law_rheology(
            params["e"], params["f"], mu_inf=given("mu_inf"), mu_s=given("mu_s"), **common
        )
    base = params_from_grain(GrainParams(e=params["e"], f=params["f"]))
    law = base.law
    own = {
        "mu_d": law.mu_d,
        "dmu": law.dmu,
        "i_d": law.i_d,
        "mu_inf": base.mu_inf,
        "mu_s": base.mu_s,
    }
    v = {k: own[k] if math.isnan(float(params[k])) else float(params[k]) for k in _FRONT_LAW}
    return FrontRheology(
        ExponentialLaw(v["mu_d"], v["dmu"], v["i_d"]),
        v["mu_inf"],
        mu_s=v["mu_s"],
        **common,
    )


def _front_three_layer(params: Mapping[str, Any], alpha_deg: float):
    """Gas and interface closures of ``ejection="on"`` (None, None when off)."""
    given = params.get("_given", ())
    if params["ejection"] == "off":
        stray = [k for k in (*_GAS, *_GRAIN_EXCHANGE) if k in given]
        if stray:
            msg = f"parameter(s) {stray} need ejection='on'"
            raise ValueError(msg)
        return None, None
    if params["scenario"] != "erodible":
        msg = "ejection='on' is implemented for scenario='erodible' only"
        raise ValueError(msg)
    from continuum.fronts.gas import gas_closures
    from continuum.fronts.interface import GrainExchange

    def opt(k: str) -> float | None:
        return None if math.isnan(float(params[k])) else float(params[k])

    grain = params["law"] in ("transitions", "grain")
    if not grain and (math.isnan(float(params["mu_g"])) or math.isnan(float(params["i_inf"]))):
        msg = (
            f"ejection='on' with law={params['law']!r} needs mu_g and i_inf (the gas constants "
            "are stored only for the grains (e, f) of law='transitions' or 'grain')"
        )
        raise ValueError(msg)
    gas = gas_closures(
        params["e"] if grain else math.nan,
        params["f"] if grain else math.nan,
        alpha_deg,
        ejection_speed=opt("ejection_speed"),
        mu_g=opt("mu_g"),
        hop_time=opt("hop_time"),
        capture=float(params["capture"]),
        i_inf=opt("i_inf"),
    )
    if params["interface"] == "today":
        stray = [k for k in _GRAIN_EXCHANGE if k in given]
        if stray:
            msg = f"parameter(s) {stray} need interface='grain'"
            raise ValueError(msg)
        return gas, None
    trap = None
    if params["deposition"] == "grain":
        from continuum.fronts.trapping import stored_trap_time

        e, f = (params["e"], params["f"]) if grain else (math.nan, math.nan)
        trap = stored_trap_time(e, f)
    exchange = GrainExchange(
        erosion_thickness=float(params["erosion_thickness"]),
        factor=float(params["exchange_factor"]),
        momentum_bound=params["erosion_bound"] == "on",
        trap_time=trap,
    )
    return gas, exchange


def _slope_status(value: float, cells_missing: str) -> str:
    return "measured" if math.isfinite(value) else cells_missing


def front_task(params: Mapping[str, Any], seed: np.random.SeedSequence) -> Outputs:
    """One avalanche-front scenario (continuum.fronts.scenarios), its measured front.

    Units d, sqrt(g d), sqrt(d/g). Outputs: ``front_speed`` (and its standard error,
    ``speed_status``), the free-surface slope at the front ``front_slope_deg`` (atan
    of the thin-layer stress ratio; also ``_tan`` and ``_geometric_deg``, with
    ``front_slope_status``), the interface slope likewise (``interface_slope_*``),
    their drifts over the last quarter of the snapshots, ``measure_status``
    (complete, partial, no_speed) and ``measure_message``, ``mass_error``,
    ``min_h``, ``steps``, ``retries``, ``t_final``, ``dx``, the rheology used
    (``used_mu_d``, ``used_mu_inf``, ``used_mu_s``, after the overrides) and the angles
    ``atan_mu_d_deg``, ``atan_mu_inf_deg``, ``mu_d_layer`` (mu_d of h_inf or of the bed) and, rigid
    only, the travelling wave's ``wave_speed`` and ``shape_error`` (``wave_status``);
    ``gas_mass``, ``ejected_mass``, ``landed_mass`` (d^2), ``ejected_flux`` (0 with
    ejection off) and ``exchange_number`` (front speed / exchange speed).
    A slope that is not measured is NaN and its status says why. A run that stops
    before t_end (or a travelling wave that fails) is "failed".
    """
    _check_front_params(params)
    rheology = _front_rheology(params)
    res, layer = _front_scenario(params, rheology)
    out: Outputs = {
        "solver_status": "completed" if res.run.status == 0 else "failed",
        **_front_measurement(res.measurement, params["scenario"]),
        **_front_run(res),
        **_front_rheology_used(rheology, layer),
        **_front_wave(res),
        **_front_gas(res),
    }
    status = "ok" if res.status == 0 else "failed"
    return {**out, "status": status, "reason": _front_reason(res)}


def _check_front_params(params: Mapping[str, Any]) -> None:
    """ValueError for a parameter given that the scenario (and trigger) does not use."""
    given = params.get("_given", ())
    scenario = params["scenario"]
    stray = [k for k in (_ERODIBLE_ONLY if scenario == "rigid" else _RIGID_ONLY) if k in given]
    if params["trigger"] == "feed":
        stray += [k for k in ("release_length", "release_depth") if k in given]
    else:
        stray += [k for k in ("h_in",) if k in given]
    if stray:
        msg = f"parameter(s) {stray} do not apply to scenario={scenario!r}"
        if scenario == "erodible":
            msg += f" with trigger={params['trigger']!r}"
        raise ValueError(msg)


def _front_scenario(params: Mapping[str, Any], rheology: Any) -> tuple[Any, float]:
    """Run the rigid or erodible scenario; its result and the layer that sets mu_d
    (h_inf or the bed). NaN ``t_end``: the scenario's default end time."""
    from continuum.fronts.scenarios import erodible_front, rigid_front
    from continuum.fronts.scheme import SchemeOptions

    length, t_end = float(params["length"]), float(params["t_end"])
    common = {
        "alpha_deg": params["alpha_deg"],
        "length": length,
        "cells": params["cells"],
        "options": SchemeOptions(cfl=params["cfl"], order=params["order"]),
        "n_snapshots": params["n_snapshots"],
        "phi": params["phi"],
        "n_eff": params["n_eff"],
        "pressure": params["pressure"],
    }
    if params["scenario"] == "rigid":
        _front_three_layer(params, float(params["alpha_deg"]))  # ejection: erodible only
        res = rigid_front(
            rheology, h_inf=params["h_inf"], t_end=None if math.isnan(t_end) else t_end, **common
        )
        return res, float(params["h_inf"])
    gas, interface = _front_three_layer(params, float(params["alpha_deg"]))
    res = erodible_front(
        rheology,
        ejection=gas,
        interface=interface,
        bed=params["bed"],
        trigger=params["trigger"],
        h_in=params["h_in"],
        release_length=params["release_length"],
        release_depth=params["release_depth"],
        erosion_speed=params["erosion_speed"],
        exchange=params["exchange"],
        t_end=0.75 * length if math.isnan(t_end) else t_end,
        **common,
    )
    return res, float(params["bed"])


def _front_measurement(m: Any, scenario: str) -> Outputs:
    """The measured front: position, speed, free-surface and interface slopes, drifts."""
    band = f"{m.band[0]:g}-{m.band[1]:g} h_ref"
    no_interface = (
        "no_interface: rigid incline"
        if scenario == "rigid"
        else "no_interface: no eroded wedge behind the front"
    )
    return {
        "front_position": float(m.x_front[-1]),
        "front_speed": float(m.front_speed),
        "front_speed_stderr": float(m.front_speed_stderr),
        "speed_status": "measured" if math.isfinite(m.front_speed) else "no_speed",
        "front_slope_deg": float(m.front_slope_deg),
        "front_slope_tan": float(m.front_slope_tan),
        "front_slope_geometric_deg": float(m.front_slope_geometric_deg),
        "front_slope_status": _slope_status(
            m.front_slope_tan, f"not_resolved: fewer than 3 cells in the band {band}"
        ),
        "interface_slope_deg": float(m.interface_slope_deg),
        "interface_slope_tan": float(m.interface_slope_tan),
        "interface_slope_geometric_deg": float(m.interface_slope_geometric_deg),
        "interface_slope_status": _slope_status(m.interface_slope_tan, no_interface),
        "front_slope_drift_deg": float(m.slope_drift_deg[0]),
        "interface_slope_drift_deg": float(m.slope_drift_deg[1]),
        "measure_status": {0: "complete", 1: "partial", 2: "no_speed"}.get(m.status, "unknown"),
        "measure_message": m.message,
    }


def _front_run(res: Any) -> Outputs:
    """The solver's run: mass error, least thickness, steps, retries, final time, dx."""
    run = res.run
    return {
        "mass_error": float(run.mass_error),
        "min_h": float(run.min_h),
        "steps": int(run.steps),
        "retries": int(run.retries),
        "t_final": float(res.setup["t_end"]),
        "dx": float(res.setup["dx"]),
    }


def _front_rheology_used(rheology: Any, layer: float) -> Outputs:
    """The rheology after the overrides, its angles and mu_d of the layer ``layer``."""
    mu_d_layer = float(rheology.mu_d(np.array([layer]))[0])
    return {
        "used_mu_d": float(rheology.law.mu_min),
        "used_mu_inf": float(rheology.mu_inf),
        "used_mu_s": float(rheology.mu_s_of(np.array([1.0]))[0]),
        "atan_mu_d_deg": math.degrees(math.atan(rheology.law.mu_min)),
        "atan_mu_inf_deg": math.degrees(math.atan(rheology.mu_inf)),
        "mu_d_layer": mu_d_layer,
        "atan_mu_d_layer_deg": math.degrees(math.atan(mu_d_layer)),
    }


def _front_wave(res: Any) -> Outputs:
    """Rigid only: the travelling wave's speed and the shape error of the front to it."""
    if res.wave is None:
        return {
            "wave_speed": math.nan,
            "shape_error": math.nan,
            "wave_status": "none: the erodible scenario has no travelling-wave reference",
        }
    shape_err = float(res.shape_error)
    wave_status = "ok" if res.wave.status == 0 else f"failed: {res.wave.message}"
    if wave_status == "ok" and not math.isfinite(shape_err):
        wave_status = "ok; shape_error not measured (no front inside the domain)"
    return {"wave_speed": float(res.wave.c), "shape_error": shape_err, "wave_status": wave_status}


def _front_gas(res: Any) -> Outputs:
    """Gas mass, ejected and landed masses (d^2), mean ejected flux (0 with ejection off)
    and the exchange number front speed / exchange speed (NaN without exchange)."""
    from continuum.fronts.scenarios import exchange_number
    from continuum.fronts.three_layer import gas_summary

    return {**gas_summary(res.run), "exchange_number": exchange_number(res)}


def _front_reason(res: Any) -> str:
    """The scenario's and the measurement's messages, and why a drift is NaN."""
    m = res.measurement
    notes = [f"{res.message}; measurement: {m.message}"]
    for name, slope, drift in (
        ("front", m.front_slope_tan, m.slope_drift_deg[0]),
        ("interface", m.interface_slope_tan, m.slope_drift_deg[1]),
    ):
        if math.isfinite(slope) and not math.isfinite(drift):
            notes.append(
                f"{name}_slope_drift_deg is NaN: the slope was not measured a quarter of "
                "the snapshots earlier"
            )
    return "; ".join(notes)


REGISTRY: dict[str, Computation] = {}


def register(comp: Computation) -> Computation:
    """Add a computation to the registry (its name must be new)."""
    if comp.name in REGISTRY:
        msg = f"computation {comp.name!r} is already registered"
        raise ValueError(msg)
    REGISTRY[comp.name] = comp
    return comp


register(
    Computation(
        "grain.liquid_state",
        liquid_state_task,
        (
            *_GRAIN_PARAMS,
            Param("n_grains", "int", 60, "grains crossed by the forward run, >= 20"),
            Param("speed", "float", 1.0, "initial push speed (d sqrt(P d / m))"),
        ),
        "long-time state of a pushed grain: kind, v, periodic orbit (core_grain.orbits)",
        modules=("core_grain.orbits",),
    )
)
register(
    Computation(
        "grain.transitions",
        transitions_task,
        (
            *(p for p in _GRAIN_PARAMS if p.name != "mu"),
            Param("tol_mu", "float", 1e-6, "bisection tolerance on mu_d"),
            Param("fit_fraction", "float", 0.5, "part of the liquid branch fitted by eq. (3)"),
            Param("n_fit", "int", 12, "orbits in the eq. (3) fit"),
        ),
        "mu_s, mu_d, mu_inf, I_d, dmu, I_inf of the grain model (core_grain.transition_points)",
        modules=("core_grain.transition_points",),
    )
)
register(
    Computation(
        "grain.gas",
        gas_task,
        (
            *(p if p.name != "mu" else Param("mu", "float", 0.8, p.doc) for p in _GRAIN_PARAMS),
            Param("ensemble", "int", 100, "random gaseous starts averaged, >= 2"),
            Param("n_collisions", "int", 200, "collisions per run, >= 2"),
            Param("v0_lo", "float", 3.0, "lowest initial speed (d sqrt(P d / m))"),
            Param("v0_hi", "float", 6.0, "highest initial speed (d sqrt(P d / m))"),
            Param("v_exit", "float", 1.0, "a run ends as dense arriving below this speed"),
            Param("v_max", "float", 100.0, "a run ends as escaped arriving above this speed"),
            Param("n_skip", "int", 1, "collisions skipped before each run's window, >= 0"),
            Param("gas_fraction_min", "float", 0.95, "gaseous fraction to use a point in a fit"),
        ),
        "ensemble-averaged acceleration <v'> of the gaseous grain (core_grain.gas)",
        stochastic=True,
        modules=("core_grain.gas",),
    )
)
register(
    Computation(
        "continuum.incline",
        incline_task,
        _incline_defaults(),
        "steady inclined-plane flow with a mu(I) law (continuum.flows.incline.solve_incline)",
        modules=("continuum.incline",),
    )
)

register(
    Computation(
        "continuum.shear",
        shear_task,
        _shear_params(),
        "steady plane shear between rough walls, shear band (continuum.flows.shear.solve_shear)",
        modules=("continuum.shear",),
    )
)
register(
    Computation(
        "continuum.front",
        front_task,
        _front_params(),
        "avalanche front on a rigid or erodible incline: speed, slopes (continuum.fronts)",
        modules=("continuum.fronts.scenarios",),
    )
)


def get_computation(name: Any) -> Computation:
    """The registered computation ``name``; ValueError listing the known names."""
    if not isinstance(name, str) or name not in REGISTRY:
        msg = f"computation={name!r} is not known; known: {sorted(REGISTRY)}"
        raise ValueError(msg)
    return REGISTRY[name]


def point_seed(entropy: int, index: int) -> np.random.SeedSequence:
    """Seed of grid point ``index``: ``SeedSequence(entropy, spawn_key=(index,))``."""
    return np.random.SeedSequence(entropy, spawn_key=(int(index),))


def _clean_outputs(raw: Mapping[str, Any]) -> Outputs:
    out: Outputs = {}
    for k, v in raw.items():
        if isinstance(v, bool | np.bool_ | int | np.integer):
            out[k] = int(v)
        elif isinstance(v, float | np.floating):
            out[k] = float(v)
        elif isinstance(v, str):
            out[k] = v
        else:
            msg = f"output {k!r}={v!r} is not a number or a string"
            raise TypeError(msg)
    return out


def run_point(
    computation: str, params: Mapping[str, Any], entropy: int, index: int
) -> dict[str, Any]:
    """Compute one grid point; never raises for a failure of the computation itself.

    Floating-point errors raise inside the computation (``np.errstate(all="raise",
    under="ignore")``), whatever the worker's global setting, so that a point's
    outcome is the same in every process. Warnings are caught and recorded.

    Returns
    -------
    dict
        ``index``, ``status`` (:data:`STATUSES`), ``reason``, ``outputs`` (flat
        dict), ``elapsed_s`` (wall) and ``cpu_s`` (CPU time of the worker process),
        ``worker`` ("host:pid") and ``warnings``.
    """
    comp = get_computation(computation)
    t0, c0 = time.perf_counter(), time.process_time()
    caught: list[str] = []
    try:
        full = comp.resolve(params)
        full["_given"] = tuple(params)
        with (
            warnings.catch_warnings(record=True) as wlist,
            np.errstate(all="raise", under="ignore"),
        ):
            warnings.simplefilter("always")
            raw = dict(comp.func(full, point_seed(entropy, index)))
            caught = [f"{w.category.__name__}: {w.message}" for w in wlist]
        status = raw.pop("status")
        reason = str(raw.pop("reason", ""))
        if status not in ("ok", "failed"):
            msg = f"{computation} returned status={status!r}; expected 'ok' or 'failed'"
            raise TypeError(msg)
        outputs = _clean_outputs(raw)
    except Exception as exc:  # a failing point is recorded, never lost
        status, reason, outputs = "error", f"{type(exc).__name__}: {exc}", {}
    return {
        "index": int(index),
        "status": status,
        "reason": reason,
        "outputs": outputs,
        "elapsed_s": time.perf_counter() - t0,
        "cpu_s": time.process_time() - c0,
        "worker": f"{socket.gethostname()}:{os.getpid()}",
        "warnings": "; ".join(dict.fromkeys(caught)),
    }
