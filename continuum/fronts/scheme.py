r"""Finite-volume solver for the front model (docs/fronts.md, section 4).

One time step, of adaptive length :math:`\Delta t = C\,\Delta x / \max(|u| + \sqrt{g' h},
V_e/4)`:

1. Hyperbolic part and slope gravity, SSP-RK2 (Heun): HLL fluxes with the
   hydrostatic reconstruction of Audusse et al. (2004, SIAM J. Sci. Comput. 25,
   2050) on the bed b (well-balanced, positivity-preserving, wet/dry), MUSCL
   minmod reconstruction of h, u and the free surface h + b (``order=2``).
   A stage that would make h negative beyond round-off is redone with half the
   step.
2. Basal friction, implicit: :math:`w + \Delta t\,g'\mu_b(h, w) = |u^*|` solved
   for w = |u| by safeguarded Newton. If :math:`|u^*| \le \Delta t\,g'\mu_d(h)`
   the layer stops (u = 0 exactly): Coulomb stopping criterion.
3. Arrest: a stopped layer is static material and joins the bed, b += h, h = 0.
4. Exchange: E of :meth:`FrontModel.exchange_rate`, bed slope by the
   downstream (upwind) difference, clipped so that h, b >= 0.
5. Failure: a bare bed steeper than mu_s(b) releases its top grain layer
   (thickness min(b, 1)) into the flowing layer at rest.

Steps 3-5 move mass between h and b cell by cell, so h + b changes only by
the boundary fluxes; the run records them and reports the relative mass error.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from types import ModuleType
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from continuum.fronts.model import FrontModel, shape_function
from continuum.laws.rheology import ExponentialLaw, FrictionLaw, JopLaw
from core_grain.kernel_cache import load_kernel

Array = NDArray[np.float64]
LeftBC = Literal["wall", "inflow", "outflow"]
RightBC = Literal["wall", "outflow"]

MESSAGES = {
    0: "reached t_end",
    1: "stopped: step limit reached",
    2: "stopped: time step collapsed (dt < dt_min)",
    3: "stopped: non-finite state",
}

#: Grids of fewer cells run on the numpy path. The compiled kernels (numba) cost about
#: 0.5-1 s once per process (importing numba, its first dispatch, loading the cached
#: machine code), more than a whole run on such a grid: ``granflow front --scenario
#: rigid`` takes the same CPU both ways at 100-300 cells, half of it compiled at 600.
KERNEL_MIN_CELLS = 200

_KERNELS: dict[str, ModuleType | None] = {}


def front_kernel(name: str, cells: int) -> ModuleType | None:
    """The compiled kernel module ``continuum.fronts.<name>`` (numba) for a grid of
    ``cells`` cells, imported at its first use; None (the numpy path) below
    :data:`KERNEL_MIN_CELLS`, with GRANFLOW_PURE_PYTHON=1 or without numba. The kernels
    give the numpy path's results bit for bit (tests/continuum/test_front_kernels.py)."""
    if cells < KERNEL_MIN_CELLS:
        return None
    if name not in _KERNELS:
        _KERNELS[name] = load_kernel(f"continuum.fronts.{name}")
    return _KERNELS[name]


def compiled_law(
    law: FrictionLaw, kernel: ModuleType | None
) -> tuple[int, float, float, float, float, float] | None:
    """(code, p0, p1, p2, mu_min, mu_max) of ``law`` for the compiled source steps
    ``kernel`` (:mod:`continuum.fronts.dense_sources_kernel`: eq. (6) or Jop's law), or
    None: another law, or no kernel (the numpy path then)."""
    if kernel is None:
        return None
    if type(law) is ExponentialLaw:
        return (kernel.EXPONENTIAL, law.mu_d, law.dmu, law.i_d, law.mu_min, law.mu_max)
    if type(law) is JopLaw:
        return (kernel.JOP, law.mu_s, law.mu_2, law.i0, law.mu_min, law.mu_max)
    return None


@dataclass(frozen=True)
class Grid:
    """Uniform 1D grid on [0, length] (length in d) with ``cells`` cells."""

    length: float
    cells: int

    def __post_init__(self) -> None:
        if not (math.isfinite(self.length) and self.length > 0):
            msg = f"length={self.length!r} is out of range: length must be finite and > 0 (d)"
            raise ValueError(msg)
        if int(self.cells) != self.cells or not 4 <= self.cells <= 10_000_000:
            msg = f"cells={self.cells!r} is out of range: cells must be an integer in [4, 1e7]"
            raise ValueError(msg)

    @property
    def dx(self) -> float:
        return self.length / self.cells

    @property
    def x(self) -> Array:
        """Cell centres (d)."""
        return (np.arange(self.cells) + 0.5) * self.dx


@dataclass(frozen=True)
class Boundaries:
    """Boundary conditions: left wall, inflow or outflow; right wall or outflow.

    Inflow imposes the mass flux q_in = h_in u_in through a ghost state (the
    first cell's thickness, velocity q_in / h), so a uniform inflow of
    thickness h_in enters exactly when u_in is its steady speed.
    """

    left: LeftBC = "wall"
    right: RightBC = "outflow"
    h_in: float = 0.0
    u_in: float = 0.0

    def __post_init__(self) -> None:
        if self.left not in ("wall", "inflow", "outflow"):
            msg = f"left={self.left!r} is not valid: choose 'wall', 'inflow' or 'outflow'"
            raise ValueError(msg)
        if self.right not in ("wall", "outflow"):
            msg = f"right={self.right!r} is not valid: choose 'wall' or 'outflow'"
            raise ValueError(msg)
        if not (math.isfinite(self.h_in) and self.h_in >= 0):
            msg = f"h_in={self.h_in!r} is out of range: h_in must be finite and >= 0 (d)"
            raise ValueError(msg)
        if not math.isfinite(self.u_in):
            msg = f"u_in={self.u_in!r} must be finite (sqrt(g d))"
            raise ValueError(msg)


@dataclass(frozen=True)
class SchemeOptions:
    """Numerical options.

    Parameters
    ----------
    cfl : float
        Courant number C, in (0, 0.5].
    order : {1, 2}
        Spatial order of the reconstruction (2: MUSCL minmod).
    h_dry : float
        Thickness (d) below which a cell's velocity is taken as 0, > 0.
    max_steps : int
        Step limit (status 1 when reached).
    dt_min : float
        Smallest accepted step (status 2 below it).
    newton_iterations : int
        Iterations of the implicit friction solve.
    """

    cfl: float = 0.4
    order: int = 2
    h_dry: float = 1e-10
    max_steps: int = 5_000_000
    dt_min: float = 1e-10
    newton_iterations: int = 30

    def __post_init__(self) -> None:
        if not 0.0 < self.cfl <= 0.5:
            msg = f"cfl={self.cfl!r} is out of range: cfl must lie in (0, 0.5]"
            raise ValueError(msg)
        if self.order not in (1, 2):
            msg = f"order={self.order!r} is not valid: order must be 1 or 2"
            raise ValueError(msg)
        if not self.h_dry > 0.0:
            msg = f"h_dry={self.h_dry!r} is out of range: h_dry must be > 0"
            raise ValueError(msg)


@dataclass
class State:
    """Cell averages: flowing thickness h, momentum q = h u, bed b (d, sqrt(g d) d, d)."""

    h: Array
    q: Array
    b: Array
    t: float = 0.0

    def copy(self) -> State:
        return State(self.h.copy(), self.q.copy(), self.b.copy(), self.t)

    def velocity(self, h_dry: float = 1e-10) -> Array:
        return np.where(self.h > h_dry, self.q / np.where(self.h > h_dry, self.h, 1.0), 0.0)


@dataclass(frozen=True)
class FrontRun:
    """Result of :func:`solve`: snapshots of h, u, b and the mass budget.

    ``mass_error`` is max over steps of |M(t) - M(0) - inflow + outflow| / M_ref
    with M = sum (h + b) dx and M_ref = M(0) + inflow.
    """

    x: Array
    times: Array
    h: Array
    u: Array
    b: Array
    alpha_deg: float
    dx: float
    steps: int
    mass_error: float
    inflow: float
    outflow: float
    min_h: float
    dt_mean: float
    retries: int
    status: int
    message: str
    diagnostics: dict[str, Array] = field(default_factory=dict)


def _minmod(a: Array, b: Array) -> Array:
    return np.where(a * b > 0.0, np.sign(a) * np.minimum(np.abs(a), np.abs(b)), 0.0)


class Solver:
    """Time stepping of :class:`FrontModel` on a :class:`Grid` (see module docstring)."""

    def __init__(
        self,
        model: FrontModel,
        grid: Grid,
        boundaries: Boundaries | None = None,
        options: SchemeOptions | None = None,
    ) -> None:
        self.model = model
        self.grid = grid
        self.bc = boundaries or Boundaries()
        self.opt = options or SchemeOptions()
        self.g = model.g_normal
        self.tan = model.tan_alpha
        self.retries = 0
        self._hyperbolic = front_kernel("hyperbolic_kernel", grid.cells)
        self._sources_kernel = front_kernel("dense_sources_kernel", grid.cells)
        self.law_code = compiled_law(model.rheology.law, self._sources_kernel)

    # ---- hyperbolic operator -------------------------------------------------
    def _ghost(self, h: Array, u: Array, b: Array) -> tuple[Array, Array, Array]:
        """h, u, b padded with two ghost cells each side, by the boundary conditions."""
        ng = 2
        hp = np.empty(h.size + 2 * ng)
        up = np.empty_like(hp)
        bp = np.empty_like(hp)
        hp[ng:-ng], up[ng:-ng], bp[ng:-ng] = h, u, b
        bc = self.bc
        if bc.left == "inflow":
            # impose the mass flux q_in = h_in u_in: ghost thickness extrapolated from
            # the first cell (h_in while it is nearly dry), ghost velocity q_in / h
            hg = h[0] if h[0] > 0.5 * bc.h_in else bc.h_in
            ug = bc.h_in * bc.u_in / hg if hg > 0.0 else 0.0
            hp[:ng], up[:ng], bp[:ng] = hg, ug, b[0]
        elif bc.left == "wall":
            hp[:ng], up[:ng], bp[:ng] = h[ng - 1 :: -1], -u[ng - 1 :: -1], b[ng - 1 :: -1]
        else:
            hp[:ng], up[:ng], bp[:ng] = h[0], u[0], b[0]
        if bc.right == "wall":
            hp[-ng:], up[-ng:], bp[-ng:] = h[: -ng - 1 : -1], -u[: -ng - 1 : -1], b[: -ng - 1 : -1]
        else:
            hp[-ng:], up[-ng:], bp[-ng:] = h[-1], u[-1], b[-1]
        return hp, up, bp

    def rhs(self, h: Array, q: Array, b: Array) -> tuple[Array, Array, Array]:
        """dh/dt, dq/dt of the hyperbolic part with slope gravity; also the face mass fluxes.

        Ghost cells, MUSCL face values (:func:`_muscl_faces`), the well-balanced HLL
        fluxes of the hydrostatic reconstruction (:func:`_hydrostatic_fluxes`) and its
        centred bed source (:func:`_centred_source`), then the finite-volume balance
        with the slope gravity g' tan(alpha) h; compiled in
        :func:`continuum.fronts.hyperbolic_kernel.rhs_kernel` (the same arithmetic).
        """
        g, dx = self.g, self.grid.dx
        kernel = self._hyperbolic
        if kernel is not None:
            dh, dq, fh = np.empty(h.size), np.empty(h.size), np.empty(h.size + 1)
            bc, opt = self.bc, self.opt
            left, right = kernel.LEFT_CODES[bc.left], kernel.RIGHT_CODES[bc.right]
            setup = (g, self.tan, dx, opt.order, opt.h_dry, left, bc.h_in, bc.u_in, right)
            kernel.rhs_kernel(h, q, b, *setup, dh, dq, fh)
            return dh, dq, fh
        return self._rhs_numpy(h, q, b)

    def _rhs_numpy(self, h: Array, q: Array, b: Array) -> tuple[Array, Array, Array]:
        """:meth:`rhs` in numpy (the reference of the compiled kernel)."""
        g, dx = self.g, self.grid.dx
        dry = h <= self.opt.h_dry
        u = np.where(dry, 0.0, q / np.where(dry, 1.0, h))
        faces = _muscl_faces(*self._ghost(h, u, b), self.opt.order, self.opt.h_dry)
        fh, fq_left, fq_right = _hydrostatic_fluxes(*faces, g)
        sc = _centred_source(*faces, g)
        dh = -(fh[1:] - fh[:-1]) / dx
        dq = -(fq_left[1:] - fq_right[:-1]) / dx + sc / dx + g * self.tan * h
        return dh, dq, fh

    # ---- source steps ----------------------------------------------------------
    def _friction(self, h: Array, q: Array, dt: float) -> Array:
        """Implicit basal friction with the Coulomb stopping criterion; returns new q.

        Step 2: a wet cell with |u*| <= dt g' mu_d(h) stops (u = 0 exactly); in the
        others w = |u| solves the implicit equation of :class:`_ImplicitFriction`; the
        direction of u is kept.
        """
        a = dt * self.g
        wet = h > self.opt.h_dry
        qn = np.zeros_like(q)
        if not np.any(wet):
            return qn
        hw = h[wet]
        uw = q[wet] / hw
        big_u = np.abs(uw)
        mu0 = self.model.rheology.mu_d(hw)
        moving = big_u > a * mu0
        w = np.zeros_like(hw)
        if np.any(moving):
            eq = _ImplicitFriction.of(self.model, hw[moving], big_u[moving], mu0[moving], a)
            w[moving] = eq.solve(self.opt.newton_iterations)
        qn[wet] = np.sign(uw) * w * hw
        return qn

    def _friction_setup(self) -> tuple[float | int, ...]:
        """The constants of :func:`continuum.fronts.dense_sources_kernel.friction_arrest`."""
        m = self.model
        return (
            self.g,
            self.opt.h_dry,
            self.opt.newton_iterations,
            m.rheology.mu_inf,
            m.speed_factor,
            int(m.pressure == "hydrostatic"),
        )

    def _friction_arrest(self, s: State, dt: float) -> Array | None:
        """Steps 2-3 in place: :meth:`_friction`, then :func:`_arrest`; compiled
        (:func:`continuum.fronts.dense_sources_kernel.friction_arrest`, the same
        arithmetic) for the laws of :func:`compiled_law`, which gives s new arrays.
        Returns mu_d(h) per cell where the compiled path evaluated it (the h of the wet
        cells is unchanged), else None."""
        if self.law_code is not None:
            mud = self.model.rheology.mu_d(s.h)
            setup = self._friction_setup()
            kernel = self._sources_kernel
            h, q, b, status = kernel.friction_arrest(s.h, s.q, s.b, mud, dt, setup, self.law_code)
            if status == 0:
                s.h, s.q, s.b = h, q, b
                return mud
        s.q = self._friction(s.h, s.q, dt)
        _arrest(s)
        return None

    def _bed_slope(self, b: Array) -> Array:
        """tan(alpha) - db/dx by the downstream difference (upwind for the exchange)."""
        bn = np.empty_like(b)
        bn[:-1] = b[1:]
        bn[-1] = b[-1]  # outflow and wall: zero gradient
        return self.tan - (bn - b) / self.grid.dx

    def _sources(self, s: State, dt: float) -> None:
        """Steps 2-5 of the module docstring, in place: friction, arrest, exchange, failure."""
        self._friction_arrest(s, dt)
        if self.model.erosion_speed > 0.0:
            self._exchange(s, dt)
            self._failure(s)

    def _exchange(self, s: State, dt: float) -> None:
        """Step 4, in place: erosion (E > 0) and deposition (E < 0) at the rate E of
        :meth:`FrontModel.exchange_rate`, clipped so that h, b >= 0. Eroded grains join
        at rest (momentum kept); deposition keeps the velocity."""
        m = self.model
        wet = s.h > 0.0
        if np.any(wet):
            u = s.velocity(self.opt.h_dry)
            mu_b = m.basal_friction(s.h, np.abs(u))
            e = np.where(wet, m.exchange_rate(s.h, mu_b, self._bed_slope(s.b)), 0.0)
            ero = np.minimum(np.maximum(e, 0.0) * dt, s.b)
            dep = np.minimum(np.maximum(-e, 0.0) * dt, s.h)
            h_new = s.h + ero - dep
            # erosion: momentum kept (grains join at rest); deposition: u kept
            q_new = np.where(dep > 0.0, u * h_new, s.q)
            s.b = s.b - ero + dep
            s.h, s.q = h_new, q_new

    def _failure(self, s: State) -> None:
        """Step 5, in place: a bare bed steeper than mu_s(b) releases its top grain layer,
        min(b, 1) thick, into the flowing layer at rest."""
        bare = s.h == 0.0
        if np.any(bare & (s.b > 0.0)):
            fails = bare & self.model.bed_fails(s.b, self._bed_slope(s.b))
            if np.any(fails):
                rel = np.where(fails, np.minimum(s.b, 1.0), 0.0)
                s.b = s.b - rel
                s.h = s.h + rel

    # ---- stepping --------------------------------------------------------------
    def max_dt(self, s: State) -> float:
        """The CFL step C dx / max(|u| + sqrt(g' h), inflow speed, exchange speed)."""
        u = s.velocity(self.opt.h_dry)
        speed = float(np.max(np.abs(u) + np.sqrt(self.g * s.h), initial=0.0))
        if self.bc.left == "inflow":
            speed = max(speed, abs(self.bc.u_in) + math.sqrt(self.g * self.bc.h_in))
        # the exchange carries bed-slope information upslope at V_e h/(h+1)^2 ("stress")
        # or V_e h/(h+1) ("slope"): explicit and upwind, so it enters the CFL condition
        ve = self.model.erosion_speed * (0.25 if self.model.exchange == "stress" else 1.0)
        speed = max(speed, ve, 1e-12)
        return self.opt.cfl * self.grid.dx / speed

    def _heun(self, s: State, dt: float) -> tuple[Array, Array, Array, Array] | None:
        """Step 1, SSP-RK2 (Heun) of the hyperbolic part: (h, q, first and second stage
        face fluxes), or None if a stage makes h negative."""
        dh1, dq1, f1 = self.rhs(s.h, s.q, s.b)
        h1 = s.h + dt * dh1
        q1 = s.q + dt * dq1
        if not np.min(h1) >= 0.0:  # (a NaN fails too)
            return None
        dh2, dq2, f2 = self.rhs(h1, q1, s.b)
        h2 = 0.5 * (s.h + h1 + dt * dh2)
        q2 = 0.5 * (s.q + q1 + dt * dq2)
        if not np.min(h2) >= 0.0:
            return None
        return h2, q2, f1, f2

    def step(self, s: State, dt: float) -> tuple[State, float, tuple[float, float]]:
        """Advance by dt (halved on a positivity failure).

        Returns the new state, the dt used and the mass (d^2) that crossed the
        left face inwards and the right face outwards during the step.
        """
        while (stages := self._heun(s, dt)) is None:
            dt *= 0.5
            self.retries += 1
            if dt < self.opt.dt_min:
                msg = "time step collapsed while keeping h >= 0"
                raise ArithmeticError(msg)
        h2, q2, f1, f2 = stages
        flux_in = 0.5 * dt * (f1[0] + f2[0])
        flux_out = 0.5 * dt * (f1[-1] + f2[-1])
        out = State(h2, q2, s.b.copy(), s.t + dt)
        self._sources(out, dt)
        return out, dt, (flux_in, flux_out)


# ---- the hyperbolic operator's pieces ------------------------------------------------


def _muscl_faces(
    hp: Array, up: Array, bp: Array, order: int, h_dry: float
) -> tuple[Array, Array, Array, Array, Array, Array]:
    """Left and right face values (h_m, h_p, u_m, u_p, b_m, b_p) of the cells 1..n+2
    of the padded arrays (one ghost each side).

    ``order=2``: MUSCL minmod slopes of h, u (0 in dry cells) and the free surface
    eta = h + b, the bed at a face being eta - h there; ``order=1``: cell values.
    """
    eta = hp + bp
    if order == 2:
        sh = _minmod(hp[1:-1] - hp[:-2], hp[2:] - hp[1:-1])
        su = _minmod(up[1:-1] - up[:-2], up[2:] - up[1:-1])
        se = _minmod(eta[1:-1] - eta[:-2], eta[2:] - eta[1:-1])
        su = np.where(hp[1:-1] > h_dry, su, 0.0)
    else:
        sh = su = se = np.zeros(hp.size - 2)
    hc, uc, ec = hp[1:-1], up[1:-1], eta[1:-1]
    h_m, h_p = hc - 0.5 * sh, hc + 0.5 * sh  # left face, right face of each cell
    u_m, u_p = uc - 0.5 * su, uc + 0.5 * su
    b_m, b_p = (ec - 0.5 * se) - h_m, (ec + 0.5 * se) - h_p
    return h_m, h_p, u_m, u_p, b_m, b_p


def _hydrostatic_fluxes(
    h_m: Array, h_p: Array, u_m: Array, u_p: Array, b_m: Array, b_p: Array, g: float
) -> tuple[Array, Array, Array]:
    r"""Fluxes at the n + 1 interfaces by the hydrostatic reconstruction (Audusse 2004).

    Each side's thickness is lowered to the higher bed, :math:`h^* = \max(0, h + b -
    \max(b_L, b_R))`, the HLL flux (:func:`_hll`) taken between the h* states, and
    :math:`\tfrac g2 (h^2 - h^{*2})` added to the momentum flux each side sees. Returns
    (mass flux, momentum flux seen by the cell on the left, seen by the cell on the right).
    """
    hl, ul, bl = h_p[:-1], u_p[:-1], b_p[:-1]
    hr, ur, br = h_m[1:], u_m[1:], b_m[1:]
    bstar = np.maximum(bl, br)
    hls = np.maximum(0.0, hl + bl - bstar)
    hrs = np.maximum(0.0, hr + br - bstar)
    fh, fq = _hll(hls, ul, hrs, ur, g)
    fq_left = fq + 0.5 * g * (hl * hl - hls * hls)  # seen by the cell on the left
    fq_right = fq + 0.5 * g * (hr * hr - hrs * hrs)  # seen by the cell on the right
    return fh, fq_left, fq_right


def _centred_source(
    h_m: Array, h_p: Array, _u_m: Array, _u_p: Array, b_m: Array, b_p: Array, g: float
) -> Array:
    """Centred bed source of the second-order hydrostatic reconstruction (Audusse 2004),
    g (h_m + h_p) / 2 (b_m - b_p) in each real cell (times dx)."""
    hcm, hcp = h_m[1:-1], h_p[1:-1]
    bcm, bcp = b_m[1:-1], b_p[1:-1]
    return 0.5 * g * (hcm + hcp) * (bcm - bcp)


# ---- the source steps' pieces ---------------------------------------------------------


def _arrest(s: State) -> None:
    """Step 3, in place: a stopped (q = 0) flowing layer is static and joins the bed,
    b += h, h = 0."""
    stopped = (s.h > 0.0) & (s.q == 0.0)
    s.b = np.where(stopped, s.b + s.h, s.b)
    s.h = np.where(stopped, 0.0, s.h)


@dataclass(frozen=True)
class _ImplicitFriction:
    r"""Step 2 in the moving cells: w = |u| solves
    :math:`w + a\min(\mu_d(h) + \mu_I(w/g_s) - \mu_{min}, \mu_\infty) = |u^*|`, a = dt g'.

    ``gs`` converts the inertial number to the depth-averaged speed, u = I g_s
    (speed factor times the shape function of h); ``mud`` is mu_d(h), ``um`` is |u*|.
    """

    law: FrictionLaw
    mu_inf: float
    mud: Array
    gs: Array
    um: Array
    a: float

    @classmethod
    def of(cls, m: FrontModel, hm: Array, um: Array, mud: Array, a: float) -> _ImplicitFriction:
        """The equation of the moving cells of thickness hm, speed um and mu_d(hm) = mud."""
        gs = m.speed_factor * shape_function(hm, m.pressure)  # u = I * gs
        gs = np.where(gs > 0.0, gs, 1e-300)
        return cls(m.rheology.law, m.rheology.mu_inf, mud, gs, um, a)

    def residual(self, w: Array) -> Array:
        """w + a min(mu_d + mu_I(w / gs) - mu_min, mu_inf) - |u*|, zero at the solution."""
        law, mu_inf, mud, gs, um, a = self.law, self.mu_inf, self.mud, self.gs, self.um, self.a
        return w + a * np.minimum(mud + law.mu(w / gs) - law.mu_min, mu_inf) - um

    def bracket(self) -> tuple[Array, Array]:
        """w between friction mu_inf (lowest w) and friction mu_d(h) (highest w)."""
        lo = np.maximum(self.um - self.a * self.mu_inf, 0.0)  # friction <= mu_inf
        hi = np.maximum(self.um - self.a * self.mud, 0.0)  # friction >= mu_d(h)
        return lo, hi

    def guess(self, lo: Array, hi: Array) -> Array:
        """The better of two guesses: explicit friction at |u*| (mild cells), and
        w = gs I with mu(I) = |u*| / a (stiff thin cells, w << |u*|)."""
        law, mu_inf, mud, gs, um, a = self.law, self.mu_inf, self.mud, self.gs, self.um, self.a
        x1 = np.clip(um - a * np.minimum(mud + law.mu(um / gs) - law.mu_min, mu_inf), lo, hi)
        mu_t = np.clip(um / a - mud, 0.0, 0.999999 * (mu_inf - law.mu_min)) + law.mu_min
        x2 = np.clip(gs * law.inverse(np.minimum(mu_t, law.mu_max * (1 - 1e-12))), lo, hi)
        return np.where(np.abs(self.residual(x1)) <= np.abs(self.residual(x2)), x1, x2)

    def solve(self, iterations: int) -> Array:
        """Safeguarded Newton from :meth:`guess`: a step leaving the bracket is a
        bisection; stops when every residual is below 1e-14 |u*|."""
        law, mu_inf, mud, gs, um, a = self.law, self.mu_inf, self.mud, self.gs, self.um, self.a
        lo, hi = self.bracket()
        tol = 1e-14 * um
        x = self.guess(lo, hi)
        for _ in range(iterations):
            i = x / gs
            mu = mud + law.mu(i) - law.mu_min
            capped = mu >= mu_inf
            f = x + a * np.minimum(mu, mu_inf) - um
            if np.all(np.abs(f) <= tol):
                break
            lo = np.where(f < 0.0, x, lo)
            hi = np.where(f > 0.0, x, hi)
            fp = 1.0 + np.where(capped, 0.0, a * law.dmu_di(i) / gs)
            xn = x - f / fp
            bad = (xn < lo) | (xn > hi)
            x = np.where(bad, 0.5 * (lo + hi), xn)
        return x


def total_mass(s: State, dx: float) -> float:
    """Flowing plus static mass per unit width, sum (h + b) dx (d^2)."""
    return float(np.sum(s.h) * dx + np.sum(s.b) * dx)


# ---- the run ----------------------------------------------------------------------------


def solve(
    model: FrontModel,
    grid: Grid,
    h0: Array,
    u0: Array,
    b0: Array,
    t_end: float,
    *,
    boundaries: Boundaries | None = None,
    options: SchemeOptions | None = None,
    n_snapshots: int = 51,
    progress: Callable[[float, float], None] | None = None,
) -> FrontRun:
    """Integrate the front model from (h0, u0, b0) to ``t_end`` (in sqrt(d/g)).

    Returns a :class:`FrontRun` with ``n_snapshots`` equally spaced snapshots
    (including t = 0 and t_end) and the mass budget. Never raises on a failed
    integration: the status and message say what happened.

    The method: check the inputs, build the solver and the initial state, then step
    (:func:`_advance`: one CFL step, never past the next snapshot, and its mass
    budget) and record each snapshot when it is reached, until t_end or a failure
    (status 1-3); finish with the :class:`FrontRun`.
    """
    _check_solve_inputs(grid, h0, u0, b0, t_end, n_snapshots)
    solver = Solver(model, grid, boundaries, options)
    s = _initial_state(h0, u0, b0)
    snaps = _Snapshots(np.linspace(0.0, t_end, n_snapshots), t_end, s)
    budget = _MassBudget(total_mass(s, grid.dx), float(np.min(s.h)))
    status = 0
    while status == 0 and snaps.pending:
        s, status = _advance(solver, s, snaps.next_time, budget)
        if status == 0:
            snaps.record_if_due(s, solver.opt.h_dry, progress)
            if budget.steps >= solver.opt.max_steps:
                status = 1
    return _front_run(model, grid, solver, snaps, budget, status)


def _check_solve_inputs(
    grid: Grid, h0: Array, u0: Array, b0: Array, t_end: float, n_snapshots: int
) -> None:
    """Raise ValueError unless t_end > 0, n_snapshots >= 2 and h0, u0, b0 are finite
    arrays of one value per cell, h0 and b0 >= 0."""
    if not (math.isfinite(t_end) and t_end > 0):
        msg = f"t_end={t_end!r} is out of range: t_end must be finite and > 0 (sqrt(d/g))"
        raise ValueError(msg)
    if int(n_snapshots) != n_snapshots or n_snapshots < 2:
        msg = f"n_snapshots={n_snapshots!r} is out of range: n_snapshots must be an integer >= 2"
        raise ValueError(msg)
    arrays = {"h0": h0, "u0": u0, "b0": b0}
    for name, arr in arrays.items():
        a = np.asarray(arr, dtype=float)
        if a.shape != (grid.cells,):
            msg = f"{name} has shape {a.shape}: it must have shape ({grid.cells},)"
            raise ValueError(msg)
        if not np.all(np.isfinite(a)):
            msg = f"{name} must be finite everywhere"
            raise ValueError(msg)
    if np.any(np.asarray(h0) < 0) or np.any(np.asarray(b0) < 0):
        msg = "h0 and b0 must be >= 0 everywhere (d)"
        raise ValueError(msg)


def _initial_state(h0: Array, u0: Array, b0: Array) -> State:
    """The state at t = 0: h = h0, q = h0 u0, b = b0 (copies)."""
    h = np.asarray(h0, dtype=float).copy()
    return State(h, h * np.asarray(u0, dtype=float), np.asarray(b0, dtype=float).copy())


@dataclass
class _MassBudget:
    """Steps, mean step and mass budget of a run: the masses in and out through the
    boundaries and the largest relative error |M - M0 - in + out| / (M0 + in)."""

    m0: float
    min_h: float
    inflow: float = 0.0
    outflow: float = 0.0
    mass_error: float = 0.0
    steps: int = 0
    dt_sum: float = 0.0

    def add(self, s: State, dt: float, fluxes: tuple[float, float], dx: float) -> None:
        """Account for one step of length dt ending in state s."""
        f_in, f_out = fluxes
        self.steps += 1
        self.dt_sum += dt
        self.inflow += f_in
        self.outflow += f_out
        m = total_mass(s, dx)
        ref = max(self.m0 + self.inflow, 1e-300)
        self.mass_error = max(self.mass_error, abs(m - self.m0 - self.inflow + self.outflow) / ref)
        self.min_h = min(self.min_h, float(np.min(s.h)))


def _advance(solver: Solver, s: State, t_next: float, budget: _MassBudget) -> tuple[State, int]:
    """One CFL step (:meth:`Solver.max_dt`), cut so as not to pass the next snapshot
    at t_next, added to the budget. Returns the new state and the status: 0, 2 if the
    step collapsed (the state unchanged) or 3 if the new state is not finite."""
    dt = solver.max_dt(s)
    dt = min(dt, t_next - s.t)
    try:
        s, dt_used, fluxes = solver.step(s, dt)
    except ArithmeticError:
        return s, 2
    budget.add(s, dt_used, fluxes, solver.grid.dx)
    if not (np.all(np.isfinite(s.h)) and np.all(np.isfinite(s.q))):
        return s, 3
    return s, 0


class _Snapshots:
    """The snapshots of h, u, b at the times ``t_snap`` (the first at t = 0, from s)."""

    def __init__(self, t_snap: Array, t_end: float, s: State) -> None:
        self.t_snap, self.t_end = t_snap, t_end
        self.h, self.u, self.b = [s.h.copy()], [s.velocity()], [s.b.copy()]

    @property
    def pending(self) -> bool:
        return len(self.h) < len(self.t_snap)

    @property
    def next_time(self) -> float:
        return self.t_snap[len(self.h)]

    def record_if_due(
        self, s: State, h_dry: float, progress: Callable[[float, float], None] | None
    ) -> None:
        """Record s if it reached the next snapshot time (to round-off, 1e-12 t_end),
        its time set to that time exactly; report the progress."""
        t_k = self.next_time
        if s.t >= t_k - 1e-12 * max(self.t_end, 1.0):
            s.t = float(t_k)
            self.h.append(s.h.copy())
            self.u.append(s.velocity(h_dry))
            self.b.append(s.b.copy())
            if progress is not None:
                progress(s.t, self.t_end)


def _front_run(
    model: FrontModel,
    grid: Grid,
    solver: Solver,
    snaps: _Snapshots,
    budget: _MassBudget,
    status: int,
) -> FrontRun:
    """The FrontRun of a finished run: its snapshots, budget and status."""
    n = len(snaps.h)
    return FrontRun(
        x=grid.x,
        times=snaps.t_snap[:n].copy(),
        h=np.array(snaps.h),
        u=np.array(snaps.u),
        b=np.array(snaps.b),
        alpha_deg=model.alpha_deg,
        dx=grid.dx,
        steps=budget.steps,
        mass_error=budget.mass_error,
        inflow=budget.inflow,
        outflow=budget.outflow,
        min_h=budget.min_h,
        dt_mean=budget.dt_sum / max(budget.steps, 1),
        retries=solver.retries,
        status=status,
        message=MESSAGES[status],
    )


def _hll(hl: Array, ul: Array, hr: Array, ur: Array, g: float) -> tuple[Array, Array]:
    """HLL flux of the shallow-water system with wet/dry wave-speed estimates.

    Written with s_L^- = min(s_L, 0) and s_R^+ = max(s_R, 0), one formula covers the
    three HLL cases (F_L if s_L >= 0, F_R if s_R <= 0, the star flux otherwise).
    """
    cl, cr = np.sqrt(g * hl), np.sqrt(g * hr)
    dry_l, dry_r = hl <= 0.0, hr <= 0.0
    sl = np.minimum(ul - cl, ur - cr)
    sr = np.maximum(ul + cl, ur + cr)
    sl = np.where(dry_l, ur - 2.0 * cr, np.where(dry_r, ul - cl, sl))
    sr = np.where(dry_r, ul + 2.0 * cl, np.where(dry_l, ur + cr, sr))
    slm = np.minimum(sl, 0.0)
    srp = np.maximum(sr, 0.0)
    qlv, qrv = hl * ul, hr * ur
    fl_q = qlv * ul + 0.5 * g * hl * hl
    fr_q = qrv * ur + 0.5 * g * hr * hr
    den = srp - slm
    den = np.where(den > 0.0, den, 1.0)  # both states dry and at rest: zero flux below
    prod = slm * srp
    fh = (srp * qlv - slm * qrv + prod * (hr - hl)) / den
    fq = (srp * fl_q - slm * fr_q + prod * (qrv - qlv)) / den
    return fh, fq
