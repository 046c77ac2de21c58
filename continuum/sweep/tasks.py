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
  (core_grain.transitions.transitions);
* ``grain.gas``: ensemble-averaged acceleration of the gaseous grain from random
  starts drawn from the point's seed (core_grain.gas.gas_point);
* ``continuum.incline``: steady inclined plane with a mu(I) law and an optional
  thickness law (continuum.incline.solve_incline).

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
    from core_grain.transitions import transitions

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
    )


def incline_task(params: Mapping[str, Any], seed: np.random.SeedSequence) -> Outputs:
    """Steady uniform flow on an incline: state, I, surface and mean velocity, Froude.

    Outputs in SI units (velocities m/s, flux m^2/s) and ``u_surface_over_sqrt_gd``.
    An accelerating layer (no steady state) is a result: status "ok" with
    ``state`` "accelerating" and NaN velocities.
    """
    from continuum.incline import solve_incline
    from continuum.material import Material
    from continuum.rheology import ExponentialLaw, JopLaw
    from continuum.thickness import ForterrePouliquen, NoThickness, PouliquenExponential

    given = params.get("_given", ())
    law_name = params["law"]
    other = _EXP if law_name == "jop" else _JOP
    stray = [k for k in other if k in given]
    if stray:
        own = _JOP if law_name == "jop" else _EXP
        msg = f"parameter(s) {stray} do not apply to law={law_name!r}, which takes {list(own)}"
        raise ValueError(msg)
    if law_name == "jop":
        law = JopLaw(params["mu_s"], params["mu_2"], params["i0"])
    else:
        law = ExponentialLaw(params["mu_d"], params["dmu"], params["i_d"])
    mat = Material(d=params["d"], rho_p=params["rho_p"], phi=params["phi"], g=params["g"])
    kind = params["thickness"]
    if kind == "none":
        stray = [k for k in _THICK[:3] if k in given]
        if stray:
            msg = f"parameter(s) {stray} need thickness='forterre' or 'pouliquen1999'"
            raise ValueError(msg)
        thickness = None if params["kappa"] == 1.0 else NoThickness(kappa=params["kappa"])
    else:
        missing = [k for k in _THICK[:3] if not math.isfinite(params[k])]
        if missing:
            msg = f"thickness={kind!r} needs parameter(s) {missing}"
            raise ValueError(msg)
        cls = ForterrePouliquen if kind == "forterre" else PouliquenExponential
        thickness = cls(
            params["theta_1_deg"],
            params["theta_2_deg"],
            params["thickness_l"],
            curve=params["curve"],
            kappa=params["kappa"],
        )
    r = solve_incline(
        params["alpha_deg"],
        params["h"],
        law,
        mat,
        thickness=thickness,
        n_eff=params["n_eff"],
        pressure=params["pressure"],
        n_points=params["n_points"],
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
        "mu_s, mu_d, mu_inf, I_d, dmu, I_inf of the grain model (core_grain.transitions)",
        modules=("core_grain.transitions",),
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
            Param("v_exit", "float", 1.0, "a run ends as dense below this speed"),
            Param("v_max", "float", 100.0, "a run ends as escaped above this speed"),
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
        "steady inclined-plane flow with a mu(I) law (continuum.incline.solve_incline)",
        modules=("continuum.incline",),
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
