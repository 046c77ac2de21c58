r"""Three-layer solver: static bed b, dense layer (h, u), gas of ejected grains (g, v).

Numerics of docs/fronts_three_layer.md, section 4. The dense part is today's
:class:`continuum.fronts.scheme.Solver` step (Heun, HLL + hydrostatic reconstruction,
implicit friction, arrest, exchange, failure); with ``interface`` given, its exchange is
replaced by the grain closures of :mod:`continuum.fronts.interface`. Then, in each step of
length dt (CFL including the gas speed |v|):

4. ejection, exact at frozen free-surface slope (:meth:`GasClosures.ejected_after`),
   dense -> gas with momentum u;
5. gas transport, donor cell (pressureless, positivity and a maximum principle on v for
   |v| dt / dx <= 1);
6. gas gravity and friction mu_g, exact at frozen slope (Coulomb stop);
7. landing, exact exponential, gas -> dense with momentum v.

Every transfer moves one number between two fields of a cell, so
sum(b + h + g) dx changes only by the boundary fluxes, which are recorded.

Units: d, sqrt(g d), sqrt(d/g).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from continuum.fronts.gas import GasClosures
from continuum.fronts.interface import GrainExchange, erosion_momentum_bound
from continuum.fronts.model import FrontModel
from continuum.fronts.scheme import (
    Boundaries,
    FrontRun,
    Grid,
    SchemeOptions,
    Solver,
    State,
    _check_solve_inputs,
    _front_run,
    _initial_state,
    _MassBudget,
    _Snapshots,
    front_kernel,
)

Array = NDArray[np.float64]


@dataclass
class GasState:
    """The gas layer: dense-equivalent thickness g (d) and momentum qg = g v."""

    g: Array
    qg: Array

    def velocity(self, g_dry: float = 1e-14) -> Array:
        return np.where(self.g > g_dry, self.qg / np.where(self.g > g_dry, self.g, 1.0), 0.0)


@dataclass
class GasFluxes:
    """Masses (d^2) moved during one step: ejected, landed, gas out through the right
    (and left, if outflow) boundary."""

    ejected: float = 0.0
    landed: float = 0.0
    out: float = 0.0


class ThreeLayerSolver(Solver):
    """Today's dense step followed by the gas steps 4-7 (module docstring)."""

    def __init__(
        self,
        model: FrontModel,
        grid: Grid,
        gas: GasClosures,
        boundaries: Boundaries | None = None,
        options: SchemeOptions | None = None,
        interface: GrainExchange | None = None,
    ) -> None:
        super().__init__(model, grid, boundaries, options)
        self.gas = gas
        self.interface = interface
        self._gas_kernel = front_kernel("gas_kernel", grid.cells)

    # ---- dense sources with the grain interface ------------------------------------
    def _sources(self, s: State, dt: float) -> None:
        if self.interface is None:
            super()._sources(s, dt)
            return
        mud = self._friction_arrest(s, dt)
        # compiled (dense_sources_kernel) for a known law and the bound deposition; the
        # single grain's trapping table (deposition "grain") keeps the numpy rates
        if mud is not None and self.interface.trap_time is None:
            mu_s = self.model.rheology.mu_s_of(s.b)
            setup = self._exchange_setup()
            kernel = self._sources_kernel
            kernel.grain_exchange(s.h, s.q, s.b, mud, mu_s, dt, setup, self.law_code)
        else:
            self._grain_exchange(s, dt)
        self._failure(s)

    def _exchange_setup(self) -> tuple[float | int, ...]:
        """The constants of :func:`continuum.fronts.dense_sources_kernel.grain_exchange`."""
        m, itf = self.model, self.interface
        assert itf is not None
        return (
            self.g,
            self.opt.h_dry,
            self.tan,
            self.grid.dx,
            m.rheology.mu_inf,
            m.speed_factor,
            int(m.pressure == "hydrostatic"),
            m.phi * self.g,
            m.n_eff,
            itf.factor,
            itf.erosion_thickness,
            int(itf.momentum_bound),
        )

    def _grain_exchange(self, s: State, dt: float) -> None:
        """Erosion E and deposition D of :class:`GrainExchange`, rates frozen over dt,
        clipped to the bed (E) and the layer (D): the exact solution of d_t h = E - D.
        The interface grain moves at the kick speed of :func:`kick_speed`."""
        assert self.interface is not None
        m, rh = self.model, self.model.rheology
        wet = np.nonzero(s.h > 0.0)[0]  # the rates vanish on bare cells: evaluate wet ones
        if wet.size == 0:
            return
        u_all = s.velocity(self.opt.h_dry)
        h, b, u = s.h[wet], s.b[wet], u_all[wet]
        w = np.abs(u)
        i = m.inertial_number(h, w)
        i = np.where(np.isfinite(i), i, 0.0)
        mu_b = m.basal_friction(h, w)
        mu_i = m.interface_stress_ratio(h, mu_b, self._bed_slope(s.b)[wet])
        ub = np.sqrt(m.phi * self.g * (h + 1.0) / m.n_eff)
        ero, dep = self.interface.rates(h, kick_speed(h, i), mu_i, rh.mu_d(h), rh.mu_s_of(b), ub)
        if self.interface.momentum_bound:
            # a bed at or above mu_s fails under its own load (solid state ends): collapse,
            # as a bare bed's failure, not entrainment paid for by the interface stress
            bound = erosion_momentum_bound(h, w, mu_b, rh.mu_inf, self.g)
            ero = np.where(mu_i < rh.mu_s_of(b), np.minimum(ero, bound), ero)
        ero = np.minimum(ero * dt, b)
        dep = np.minimum(dep * dt, h)
        h_new = h + ero - dep
        s.q = s.q.copy()
        s.q[wet] = np.where(dep > 0.0, u * h_new, s.q[wet])
        s.b = s.b.copy()
        s.b[wet] = b - ero + dep
        s.h = s.h.copy()
        s.h[wet] = h_new

    # ---- gas ------------------------------------------------------------------------
    def _gas_setup(self) -> tuple[float | int, ...]:
        """The constants of :func:`continuum.fronts.gas_kernel.gas_steps`."""
        gas, opt = self.gas, self.opt
        return (
            self.tan,
            self.g,
            self.grid.dx,
            opt.h_dry,
            self.model.rheology.mu_inf,
            gas.ejection_speed,
            gas.mu_g,
            gas.hop_time,
            gas.i_inf,
            gas.capture,
            int(self.bc.left == "outflow"),
            int(self.bc.right == "outflow"),
        )

    def surface_slope(self, s: State) -> Array:
        """tan(alpha) - ds/dx, s = b + h, by the downstream difference (zero gradient at
        the right end): the surface the grains of a cell run onto."""
        eta = s.h + s.b
        nxt = np.empty_like(eta)
        nxt[:-1] = eta[1:]
        nxt[-1] = eta[-1]
        return self.tan - (nxt - eta) / self.grid.dx

    def max_dt_gas(self, s: State, gs: GasState) -> float:
        """The CFL step with the gas speed |v| added to today's speeds."""
        dt = self.max_dt(s)
        vmax = float(np.max(np.abs(gs.velocity()), initial=0.0))
        if vmax > 0.0:
            dt = min(dt, self.opt.cfl * self.grid.dx / vmax)
        return dt

    def _eject(self, s: State, gs: GasState, dt: float) -> float:
        """Step 4, in place; returns the ejected mass (d^2)."""
        rh = self.model.rheology
        slope = self.surface_slope(s)
        h_left = self.gas.ejected_after(s.h, slope, rh.mu_inf, dt)
        delta = s.h - h_left
        if not np.any(delta > 0.0):
            return 0.0
        u = s.velocity(self.opt.h_dry)
        s.h = h_left
        s.q = s.q - delta * u
        gs.g = gs.g + delta
        gs.qg = gs.qg + delta * u
        return float(np.sum(delta) * self.grid.dx)

    def _transport(self, gs: GasState, dt: float) -> float:
        """Step 5, donor cell; returns the gas mass (d^2) that left the domain."""
        if not np.any(gs.g > 0.0):
            return 0.0
        v = gs.velocity()
        vp, vm = np.maximum(v, 0.0), np.minimum(v, 0.0)
        n = gs.g.size
        fg = np.zeros(n + 1)
        fq = np.zeros(n + 1)
        fg[1:-1] = gs.g[:-1] * vp[:-1] + gs.g[1:] * vm[1:]
        fq[1:-1] = gs.qg[:-1] * vp[:-1] + gs.qg[1:] * vm[1:]
        if self.bc.right == "outflow":
            fg[-1], fq[-1] = gs.g[-1] * vp[-1], gs.qg[-1] * vp[-1]
        if self.bc.left == "outflow":
            fg[0], fq[0] = gs.g[0] * vm[0], gs.qg[0] * vm[0]
        r = dt / self.grid.dx
        gs.g = np.maximum(gs.g - r * (fg[1:] - fg[:-1]), 0.0)
        gs.qg = gs.qg - r * (fq[1:] - fq[:-1])
        gs.qg = np.where(gs.g > 0.0, gs.qg, 0.0)
        return float(dt * (fg[-1] - fg[0]))

    def _gas_friction(self, s: State, gs: GasState, dt: float) -> None:
        """Step 6: v* = v + dt g' tan(beta_s), then |v| reduced by dt g' mu_g (to 0)."""
        wet = gs.g > 0.0
        if not np.any(wet):
            return
        v = gs.velocity() + dt * self.g * self.surface_slope(s)
        w = np.maximum(np.abs(v) - dt * self.g * self.gas.mu_g, 0.0)
        gs.qg = np.where(wet, gs.g * np.sign(v) * w, 0.0)

    def _land(self, s: State, gs: GasState, dt: float) -> float:
        """Step 7, exact: Delta = g (1 - exp(-p_c dt / t_h)) -> h with momentum Delta v."""
        if not np.any(gs.g > 0.0):
            return 0.0
        v = gs.velocity()
        th = self.gas.landing_time(v, self.g)
        delta = -gs.g * np.expm1(-self.gas.capture * dt / th)
        delta = np.clip(delta, 0.0, gs.g)
        s.h = s.h + delta
        s.q = s.q + delta * v
        gs.g = gs.g - delta
        gs.qg = np.where(gs.g > 0.0, gs.g * v, 0.0)
        return float(np.sum(delta) * self.grid.dx)

    def step3(
        self, s: State, gs: GasState, dt: float
    ) -> tuple[State, GasState, float, tuple[float, float], GasFluxes]:
        """One step of all three layers: the dense step (dt may be halved), then 4-7
        (compiled in :func:`continuum.fronts.gas_kernel.gas_steps`, the same arithmetic)."""
        out, dt_used, fluxes = self.step(s, dt)
        g = GasState(gs.g.copy(), gs.qg.copy())
        gf = GasFluxes()
        if self._gas_kernel is not None:  # in place on out (fresh arrays of the step) and g
            ejected, landed, gf.out = self._gas_kernel.gas_steps(
                out.h, out.q, out.b, g.g, g.qg, dt_used, self._gas_setup()
            )
            dx = self.grid.dx
            gf.ejected = float(np.sum(ejected) * dx)
            gf.landed = float(np.sum(landed) * dx)
            return out, g, dt_used, fluxes, gf
        gf.ejected = self._eject(out, g, dt_used)
        gf.out = self._transport(g, dt_used)
        self._gas_friction(out, g, dt_used)
        gf.landed = self._land(out, g, dt_used)
        return out, g, dt_used, fluxes, gf


def kick_speed(h: Array, inertial: Array) -> Array:
    r"""Speed of the grain one diameter above the bed (the top grain if h < d), in the
    bed grain's velocity unit U_b(h) = sqrt(phi g' (h + 1) / N).

    From the steady profile of the layer (modified pressure, fronts.md section 2),
    :math:`u(z) = \tfrac23 I \sqrt{\phi g'/N}[(h+1)^{3/2} - (h+1-z)^{3/2}]` at
    z = min(h, 1): k = u(z) / U_b. k -> I for h >> d (the shear rate times d), k -> I h
    (twice the mean speed over U_b) for h << d: a thin fast layer kicks at its own speed,
    not at its diverging inertial number.
    """
    hh = np.maximum(np.asarray(h, dtype=float), 0.0)
    z = np.minimum(hh, 1.0)
    p1 = hh + 1.0
    return (2.0 / 3.0) * inertial * (p1**1.5 - (p1 - z) ** 1.5) / np.sqrt(p1)


def total_mass3(s: State, gs: GasState, dx: float) -> float:
    """sum (b + h + g) dx (d^2)."""
    return float(np.sum(s.h) * dx + np.sum(s.b) * dx + np.sum(gs.g) * dx)


@dataclass
class _Budget3(_MassBudget):
    """Mass budget over bed + dense + gas, with the gas leaving through the boundaries."""

    gas_out: float = 0.0
    ejected: float = 0.0
    landed: float = 0.0
    min_g: float = 0.0

    def add3(
        self,
        s: State,
        gs: GasState,
        dt: float,
        fluxes: tuple[float, float],
        gf: GasFluxes,
        dx: float,
    ) -> None:
        f_in, f_out = fluxes
        self.steps += 1
        self.dt_sum += dt
        self.inflow += f_in
        self.outflow += f_out + gf.out
        self.gas_out += gf.out
        self.ejected += gf.ejected
        self.landed += gf.landed
        m = total_mass3(s, gs, dx)
        ref = max(self.m0 + self.inflow, 1e-300)
        self.mass_error = max(self.mass_error, abs(m - self.m0 - self.inflow + self.outflow) / ref)
        self.min_h = min(self.min_h, float(np.min(s.h)))
        self.min_g = min(self.min_g, float(np.min(gs.g)))


def solve_three_layer(
    model: FrontModel,
    grid: Grid,
    h0: Array,
    u0: Array,
    b0: Array,
    t_end: float,
    *,
    gas: GasClosures,
    interface: GrainExchange | None = None,
    g0: Array | None = None,
    v0: Array | None = None,
    boundaries: Boundaries | None = None,
    options: SchemeOptions | None = None,
    n_snapshots: int = 51,
    progress: Callable[[float, float], None] | None = None,
) -> FrontRun:
    """Integrate the three-layer model; like :func:`continuum.fronts.scheme.solve`.

    The returned :class:`FrontRun` has the dense fields as today and, in ``diagnostics``,
    the gas snapshots ``g`` and ``v``, the per-snapshot gas mass ``gas_mass``, and the
    cumulative ``ejected``, ``landed`` and ``gas_out`` masses (d^2) at each snapshot.
    ``mass_error`` is over b + h + g.
    """
    _check_solve_inputs(grid, h0, u0, b0, t_end, n_snapshots)
    zeros = np.zeros(grid.cells)
    g_init = zeros.copy() if g0 is None else np.asarray(g0, dtype=float).copy()
    v_init = zeros.copy() if v0 is None else np.asarray(v0, dtype=float)
    if g_init.shape != (grid.cells,) or not np.all(np.isfinite(g_init)) or np.any(g_init < 0):
        msg = f"g0 must be a finite array of shape ({grid.cells},) and >= 0 (d)"
        raise ValueError(msg)
    solver = ThreeLayerSolver(model, grid, gas, boundaries, options, interface)
    s = _initial_state(h0, u0, b0)
    gs = GasState(g_init, g_init * v_init)
    snaps = _Snapshots(np.linspace(0.0, t_end, n_snapshots), t_end, s)
    gas_snaps = {"g": [gs.g.copy()], "v": [gs.velocity()], "ejected": [0.0], "landed": [0.0]}
    gas_snaps["gas_out"] = [0.0]
    budget = _Budget3(total_mass3(s, gs, grid.dx), float(np.min(s.h)))
    status = 0
    while status == 0 and snaps.pending:
        t_next = snaps.next_time
        dt = min(solver.max_dt_gas(s, gs), t_next - s.t)
        try:
            s, gs, dt_used, fluxes, gf = solver.step3(s, gs, dt)
        except ArithmeticError:
            status = 2
            break
        budget.add3(s, gs, dt_used, fluxes, gf, grid.dx)
        if not (np.all(np.isfinite(s.h)) and np.all(np.isfinite(gs.qg))):
            status = 3
            break
        n_before = len(snaps.h)
        snaps.record_if_due(s, solver.opt.h_dry, progress)
        if len(snaps.h) > n_before:
            gas_snaps["g"].append(gs.g.copy())
            gas_snaps["v"].append(gs.velocity())
            gas_snaps["ejected"].append(budget.ejected)
            gas_snaps["landed"].append(budget.landed)
            gas_snaps["gas_out"].append(budget.gas_out)
        if budget.steps >= solver.opt.max_steps:
            status = 1
    run = _front_run(model, grid, solver, snaps, budget, status)
    g_arr = np.array(gas_snaps["g"])
    run.diagnostics.update(
        {
            "g": g_arr,
            "v": np.array(gas_snaps["v"]),
            "gas_mass": np.sum(g_arr, axis=1) * grid.dx,
            "ejected": np.array(gas_snaps["ejected"]),
            "landed": np.array(gas_snaps["landed"]),
            "gas_out": np.array(gas_snaps["gas_out"]),
            "min_g": np.array([budget.min_g]),
        }
    )
    return run


def gas_summary(run: FrontRun) -> dict[str, float]:
    """Gas mass at the end (d^2), total ejected and landed masses (d^2), and the mean
    ejected flux over the run (d^2 per sqrt(d/g)); zeros for a two-layer run."""
    d = run.diagnostics
    if "g" not in d:
        return {"gas_mass": 0.0, "ejected_mass": 0.0, "landed_mass": 0.0, "ejected_flux": 0.0}
    t = float(run.times[-1]) if run.times.size else 0.0
    ej = float(d["ejected"][-1])
    return {
        "gas_mass": float(d["gas_mass"][-1]),
        "ejected_mass": ej,
        "landed_mass": float(d["landed"][-1]),
        "ejected_flux": ej / t if t > 0 else math.nan,
    }
