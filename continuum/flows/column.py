r"""Transient depth-resolved flows with FiPy: the inclined plane and plane shear.

Both geometries solve the 1D momentum balance across the layer (z up from the base,
SI units)

.. math:: \rho\,\partial_t u = \partial_z \tau + \rho g \sin\alpha,
          \qquad \tau = \mu(I)\,P\,\mathrm{sign}(\dot\gamma),
          \qquad I = |\dot\gamma|\, d \sqrt{\mathcal{N}\rho_p / P},

with :math:`\dot\gamma = \partial_z u`, :math:`\rho = \phi\rho_p` and the pressure
:math:`P(z)` fixed by the geometry (no normal acceleration). The constitutive law is
the seed's (Andreotti 2007, EPL 79, 34001, eq. (6) and the quasi-local I of its last
section) or any :class:`~continuum.laws.rheology.FrictionLaw`.

Inclined plane (:func:`solve_incline_transient`): no slip at z = 0. The modified
pressure :math:`P = \rho g (h - z + d)\cos\alpha` (physics notes, "Modified
pressure") comes with the traction :math:`\tau(h) = \rho g d \sin\alpha` at the free
surface, so that :math:`\tau/P = \tan\alpha` at every depth in steady flow, as in
the steady model; the hydrostatic option uses :math:`P = \rho g (h - z)\cos\alpha`
and a stress-free surface.

Plane shear (:func:`solve_shear_transient`): no slip on the fixed wall z = 0; the top
wall z = D moves at V or is driven at the shear stress :math:`\tau_w` under the normal
pressure :math:`P_w`; with gravity across the gap :math:`P = P_w + \rho g (D - z)`.

Numerics
--------
* Finite volumes on a uniform FiPy ``Grid1D``: u at cell centres, stresses at faces.
* Backward Euler in time; at each step the nonlinear balance is solved by Newton's
  method: each iteration is one FiPy solve of the linearised balance for the
  increment (DiffusionTerm with the tangent :math:`\partial\tau/\partial\dot\gamma`,
  ImplicitSourceTerm rho/dt, the NumPy residual as source), globalised by an exact
  line search on the convex energy of the implicit step.
  The time step adapts (Newton effort, change per step) and grows without bound as
  the flow settles, so the run ends on the discrete steady state, independent of dt.
* Viscoplastic limit: an *algebraic regularisation in I* (the Bercovier–Engelman
  form, J. Comput. Phys. 36 (1980) 313, written for mu(I)):
  :math:`\tau = \mu(I)\,P\,r(I/I_{reg})\,\mathrm{sign}(\dot\gamma)`,
  :math:`r(x) = x/\sqrt{1+x^2}`. Below :math:`I_{reg}` the material is a very
  viscous fluid (viscosity :math:`\mu P d\sqrt{\mathcal{N}\rho_p/P}/I_{reg}`);
  above, the law holds up to the relative stress error
  :math:`I_{reg}^2/(2I^2)`: 1e-11 for the default :math:`I_{reg} = 10^{-6}` at
  I = 2e-1, far below the discretisation error. The regularisation is smooth, which
  Newton needs: a kinked (bi-viscous) version stalls where the start-up flow sits on
  the kink (a plug sliding at the yield stress), and an exponential one
  (Papanastasiou) converges only linearly in such a plug.
* Hysteresis (inclined plane): the *layer* carries a state, ``static`` or
  ``flowing``, from step to step, because the thresholds mu_s(h) and mu_d(h) belong
  to the whole layer of thickness h (physics notes, "Thickness dependence"). A static
  layer is held exactly at rest and starts flowing only when
  :math:`\tan\alpha > \mu_s(h)`; a flowing layer obeys the law with threshold
  :math:`\mu_d(h)` and is declared arrested (u set to 0, state ``static``) when
  :math:`\tan\alpha \le \mu_d(h)` and its inertial number has fallen below
  :math:`I_{arrest} = 100\,I_{reg}` everywhere, i.e. it has decelerated into the
  regularised static (creeping) branch. No steady flow exists for
  :math:`\tan\alpha \le \mu_d(h)`, at any I, so this cannot stop a real flow.
  Ramping alpha up and down slowly traces the hysteresis loop.

Momentum balance: the finite-volume fluxes telescope, so at every converged step
:math:`\frac{d}{dt}\int_0^h \rho u\,dz = \rho g h\sin\alpha + \tau(h) - \tau_b`,
with :math:`\tau(h) = \rho g d \sin\alpha` (modified) or 0 (hydrostatic). Each step
records both sides (:class:`StepHistory`).
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from continuum.laws.rheology import FrictionLaw
from continuum.laws.thickness import AnyThickness, bind_thickness, law_at_thickness
from continuum.material import Material

log = logging.getLogger(__name__)

FloatArray = NDArray[np.float64]
SnapshotCallback = Callable[[float, float, str, FloatArray], None]
"""``callback(t, alpha_deg, state, u)`` called for every stored snapshot."""

STATUS_MESSAGES: dict[str, str] = {
    "steady": "reached a steady flowing state",
    "static": "the layer stays at rest",
    "arrested": "the flow decelerated and stopped",
    "accelerating": "no steady state: the driving exceeds the law's maximum friction",
    "completed": "ran to t_end (prescribed forcing history)",
    "not_converged": "t_end or max_steps reached before a steady state",
    "interrupted": "interrupted; the result holds everything computed so far",
    "failed": "Newton iterations failed even at the smallest time step",
}
CONVERGED_STATUSES = frozenset({"steady", "static", "arrested"})
_EPS = float(np.finfo(float).eps)
ARREST_FACTOR = 100.0
"""A layer with tan(alpha) < mu_d(h) is arrested once I < ARREST_FACTOR * i_reg everywhere."""


# ----------------------------------------------------------------------------- options


@dataclass(frozen=True)
class TransientOptions:
    """Numerical controls of the transient solvers (dimensionless unless stated).

    Parameters
    ----------
    i_reg : float
        Inertial-number scale of the regularisation factor r = x / sqrt(1 + x^2),
        x = I / i_reg, in (0, 0.1); relative stress error i_reg^2 / (2 I^2).
    newton_rtol : float
        Newton stops when max|residual| <= newton_rtol * force scale (rho g sin(alpha)
        for the incline, P_w / D for shear), in (0, 1e-3].
    max_newton : int
        Newton iterations per step before the step is retried with dt / 4, >= 2.
    steady_rtol : float
        Steady state when max|rho du/dt| <= steady_rtol * force scale, in (0, 1e-2].
    dt_initial : float
        First time step in units of the inertial time t0 (sqrt(d/g) on the incline,
        d sqrt(rho_p/P_w) in shear), > 0.
    dt_max : float or None
        Largest time step (s); None: unbounded (steady runs let dt grow to finish on
        the discrete steady state).
    dt_growth : float
        Largest factor between successive time steps, in (1, 10].
    du_rel : float
        Target largest change of u per step relative to max(max|u|, 0.01 u0), where u0
        is the velocity scale, in (0, 1]; steers dt during transients.
    max_steps : int
        Cap on accepted time steps, >= 1.
    snapshot_dt : float
        Smallest time between stored snapshots (s); 0 stores every step. The first and
        last states and every state change are always stored.
    """

    i_reg: float = 1e-6
    newton_rtol: float = 1e-10
    max_newton: int = 25
    steady_rtol: float = 1e-9
    dt_initial: float = 1e-3
    dt_max: float | None = None
    dt_growth: float = 1.6
    du_rel: float = 0.1
    max_steps: int = 20000
    snapshot_dt: float = 0.0

    def __post_init__(self) -> None:
        _in_range("i_reg", self.i_reg, 0.0, 0.1)
        _in_range("newton_rtol", self.newton_rtol, 0.0, 1e-3, upper_closed=True)
        _in_range("steady_rtol", self.steady_rtol, 0.0, 1e-2, upper_closed=True)
        _in_range("dt_initial", self.dt_initial, 0.0, math.inf)
        if self.dt_max is not None:
            _in_range("dt_max", self.dt_max, 0.0, math.inf)
        _in_range("dt_growth", self.dt_growth, 1.0, 10.0, upper_closed=True)
        _in_range("du_rel", self.du_rel, 0.0, 1.0, upper_closed=True)
        _in_range("snapshot_dt", self.snapshot_dt, 0.0, math.inf, lower_closed=True)
        for name, low in (("max_newton", 2), ("max_steps", 1)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < low:
                msg = f"{name}={value!r} is out of range: {name} must be an integer >= {low}"
                raise ValueError(msg)


def _in_range(
    name: str,
    value: float,
    low: float,
    high: float,
    *,
    lower_closed: bool = False,
    upper_closed: bool = False,
) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        msg = f"{name}={value!r} must be a real number"
        raise ValueError(msg) from None
    ok_low = x >= low if lower_closed else x > low
    ok_high = x <= high if upper_closed else x < high
    if not (math.isfinite(x) and ok_low and ok_high):
        lb = "[" if lower_closed else "("
        ub = "]" if upper_closed else ")"
        msg = f"{name}={value!r} is out of range: {name} must lie in {lb}{low:g}, {high:g}{ub}"
        raise ValueError(msg)
    return x


# ----------------------------------------------------------------------------- results


@dataclass(frozen=True)
class StepHistory:
    """Per accepted time step diagnostics (arrays of equal length, SI units).

    ``momentum_rate`` is :math:`\\frac{d}{dt}\\int\\rho u\\,dz` (backward difference,
    Pa), ``driving`` the body force plus top traction per unit area (Pa) and
    ``basal_stress`` the shear stress on the base (Pa); the balance reads
    momentum_rate = driving - basal_stress. ``steady_residual`` is
    max|rho du/dt| over the force scale; ``newton_residual`` the final Newton residual
    over the force scale.
    """

    t: FloatArray
    dt: FloatArray
    alpha_deg: FloatArray
    flowing: NDArray[np.bool_]
    newton_iterations: NDArray[np.int64]
    newton_residual: FloatArray
    steady_residual: FloatArray
    u_top: FloatArray
    u_mean: FloatArray
    basal_stress: FloatArray
    driving: FloatArray
    momentum_rate: FloatArray

    @property
    def momentum_imbalance(self) -> FloatArray:
        """|momentum_rate - (driving - basal_stress)| (Pa), per step."""
        return np.abs(self.momentum_rate - (self.driving - self.basal_stress))


@dataclass(frozen=True)
class TransitionEvent:
    """A change of the layer state: ``kind`` is 'start' or 'arrest'."""

    kind: str
    t: float
    alpha_deg: float


@dataclass(frozen=True)
class TransientResult:
    """Outcome of a transient run (SI units).

    Attributes
    ----------
    status, message : str
        One of :data:`STATUS_MESSAGES` and a sentence saying why.
    converged : bool
        True when the run ended on a steady state (steady, static or arrested).
    geometry : str
        'incline' or 'shear'.
    z : ndarray
        Cell centres (m), from the base (incline) or the fixed wall (shear).
    t : ndarray
        Snapshot times (s).
    u : ndarray, shape (len(t), len(z))
        Velocity snapshots (m/s).
    alpha_deg : ndarray
        Slope at each snapshot (deg); 0 for plane shear.
    states : tuple of str
        Layer state at each snapshot, 'static' or 'flowing'.
    history : StepHistory
        Per-step diagnostics, including the residual history.
    events : tuple of TransitionEvent
        Starts and arrests of the layer.
    n_steps, n_newton, n_fipy_solves : int
        Accepted time steps, Newton iterations, and FiPy assemblies + solves (Newton
        iterations minus the chord steps that reuse the last factorisation).
    wall_time : float
        Seconds spent in the solver.
    thresholds : dict
        mu_s(h), mu_d(h) and the law's mu_max used by the run (incline), or the law's
        mu_min and mu_max (shear).
    options : TransientOptions
        The numerical controls, tolerances included.
    """

    status: str
    message: str
    converged: bool
    geometry: str
    z: FloatArray
    t: FloatArray
    u: FloatArray
    alpha_deg: FloatArray
    states: tuple[str, ...]
    history: StepHistory
    events: tuple[TransitionEvent, ...]
    n_steps: int
    n_newton: int
    n_fipy_solves: int
    wall_time: float
    thresholds: dict[str, float] = field(default_factory=dict)
    options: TransientOptions = field(default_factory=TransientOptions)

    @property
    def u_final(self) -> FloatArray:
        """Last stored velocity profile (m/s)."""
        return self.u[-1]

    @property
    def residual_history(self) -> FloatArray:
        """Steady residual max|rho du/dt| / force scale, per accepted step."""
        return self.history.steady_residual


# ----------------------------------------------------------------------------- forcing


@dataclass(frozen=True)
class SlopeRamp:
    """Slope rising linearly from ``alpha_low_deg`` to ``alpha_high_deg`` and back.

    alpha(t) = low + (high - low) * (1 - |2 t / duration - 1|) for t in [0, duration]
    (deg), held at ``alpha_low_deg`` afterwards. Used to trace the hysteresis loop.
    """

    alpha_low_deg: float
    alpha_high_deg: float
    duration: float

    def __post_init__(self) -> None:
        _in_range("alpha_low_deg", self.alpha_low_deg, 0.0, 90.0)
        _in_range("alpha_high_deg", self.alpha_high_deg, 0.0, 90.0)
        _in_range("duration", self.duration, 0.0, math.inf)
        if self.alpha_high_deg <= self.alpha_low_deg:
            msg = (
                f"alpha_high_deg={self.alpha_high_deg} is out of range: it must exceed "
                f"alpha_low_deg={self.alpha_low_deg}"
            )
            raise ValueError(msg)

    def __call__(self, t: float) -> float:
        s = min(max(t / self.duration, 0.0), 1.0)
        return self.alpha_low_deg + (self.alpha_high_deg - self.alpha_low_deg) * (
            1.0 - abs(2.0 * s - 1.0)
        )


# ----------------------------------------------------------------------------- FiPy core


class _Column:
    """A 1D FiPy column with a Newton solver for one backward-Euler step.

    The velocity lives in ``self.x`` (NumPy, cell centres). Each Newton iteration
    solves, with FiPy, the linearised balance for the increment ``delta``

    ``rho/dt delta - d/dz(D d(delta)/dz) = -R(x)``,

    where R is the full nonlinear residual and D = dtau/dgamma at the faces; delta
    vanishes on the Dirichlet boundaries. Solving for the increment keeps the linear
    solver's relative tolerance relative to R, which goes to zero (solving for u
    itself stalls the residual near 1e-8: the right-hand side there is dominated by
    rho u_old / dt).
    """

    def __init__(self, n_cells: int, length: float, rho: float, top: str) -> None:
        import fipy as fp

        self.n = n_cells
        self.dz = length / n_cells
        self.rho = rho
        self.top = top  # "traction" or "velocity"
        self.mesh = fp.Grid1D(nx=n_cells, dx=self.dz)
        self.z_cells = np.asarray(self.mesh.cellCenters.value[0], dtype=float)
        self.z_faces = np.asarray(self.mesh.faceCenters.value[0], dtype=float)
        self.x = np.zeros(n_cells)
        self.x_old = np.zeros(n_cells)
        self.delta = fp.CellVariable(mesh=self.mesh, value=0.0)
        self.delta.constrain(0.0, self.mesh.facesLeft)
        if top == "velocity":
            self.delta.constrain(0.0, self.mesh.facesRight)
        self.coeff = fp.FaceVariable(mesh=self.mesh, value=0.0)
        self.mass = fp.CellVariable(mesh=self.mesh, value=0.0)
        self.rhs = fp.CellVariable(mesh=self.mesh, value=0.0)
        self.eq = (
            fp.DiffusionTerm(coeff=self.coeff) - fp.ImplicitSourceTerm(coeff=self.mass) - self.rhs
            == 0.0
        )
        # keep the assembled matrix and right-hand side for chord steps (see step)
        self.eq.cacheMatrix()
        self.eq.cacheRHSvector()
        # forcing (set by set_forcing)
        self.law: FrictionLaw | None = None
        self.p_faces = np.zeros(n_cells + 1)
        self.c_faces = np.zeros(n_cells + 1)
        self.body = 0.0
        self.top_value = 0.0
        self.i_reg = 1e-6

    def set_forcing(
        self,
        law: FrictionLaw,
        p_faces: FloatArray,
        body: float,
        top_value: float,
        d: float,
        rho_p: float,
        n_eff: float,
        i_reg: float,
    ) -> None:
        """Law, face pressures (Pa), body force (N/m^3), top traction (Pa) or velocity."""
        self.law = law
        self.p_faces = p_faces
        # c = dI/d|gamma_dot| = d sqrt(N rho_p / P); zero where P = 0 (stress-free top).
        safe = np.where(p_faces > 0.0, p_faces, 1.0)
        self.c_faces = np.where(p_faces > 0.0, d * np.sqrt(n_eff * rho_p / safe), 0.0)
        self.body = body
        self.top_value = top_value
        self.i_reg = i_reg

    # --- constitutive law at faces -------------------------------------------------
    def face_shear_rate(self, u: FloatArray) -> FloatArray:
        g = np.empty(self.n + 1)
        g[0] = u[0] / (0.5 * self.dz)
        g[1:-1] = np.diff(u) / self.dz
        if self.top == "velocity":
            g[-1] = (self.top_value - u[-1]) / (0.5 * self.dz)
        else:
            g[-1] = 0.0
        return g

    def stress(self, gamma: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Shear stress tau (Pa), tangent dtau/dgamma (Pa s) and I at the faces.

        tau = mu(I) P r(I / i_reg) sign(gamma) with r(x) = x / sqrt(1 + x^2).
        """
        assert self.law is not None
        p, c = self.p_faces, self.c_faces
        i_abs = c * np.abs(gamma)
        # the law is never evaluated below 1e-6 i_reg (guards 1/I in dmu/dI); there
        # r(I / i_reg) < 1e-6 makes the difference negligible
        i_eval = np.maximum(i_abs, 1e-6 * self.i_reg)
        mu = self.law.mu(i_eval)
        dmu = self.law.dmu_di(i_eval)
        x = i_abs / self.i_reg
        q = 1.0 / np.sqrt(1.0 + x * x)
        reg = x * q
        tau = mu * p * reg * np.sign(gamma)
        dtau = p * c * (dmu * reg + mu * q**3 / self.i_reg)
        if self.top == "traction":
            tau[-1] = self.top_value
            dtau[-1] = 0.0
        return tau, dtau, i_abs

    def residual(self, u: FloatArray, u_old: FloatArray, dt: float) -> FloatArray:
        tau, _, _ = self.stress(self.face_shear_rate(u))
        return self.rho * (u - u_old) / dt - np.diff(tau) / self.dz - self.body

    # --- one backward Euler step -------------------------------------------------------
    def step(
        self,
        dt: float,
        force_scale: float,
        rtol: float,
        max_newton: int,
        guess: FloatArray | None = None,
    ) -> tuple[bool, int, float, int]:
        """Advance ``x`` from ``x_old`` by dt, starting Newton from ``guess``.

        Returns (converged, Newton iterations, final residual / force_scale, FiPy
        assemblies). In the fast (quadratic) phase of Newton the Jacobian barely
        changes, so after an iteration that cut the residual tenfold the next one
        reuses the LU factors of the matrix FiPy assembled last (a chord step); a
        fresh FiPy assembly follows as soon as a chord step gains less than a factor 3.
        FiPy's assembly is ~90 % of the run time (docs/transient.md).
        """
        x = self.x_old.copy()
        r = self.residual(x, self.x_old, dt)
        if guess is not None:
            r_guess = self.residual(guess, self.x_old, dt)
            if np.linalg.norm(r_guess) < np.linalg.norm(r):
                x, r = guess.copy(), r_guess
        res = float(np.max(np.abs(r))) / force_scale
        if res <= rtol:
            self.x = x
            return True, 0, res, 0
        self.mass.setValue(self.rho / dt)
        lu = None
        rhs_scale = 1.0
        chord_next = False
        n_asm = 0
        for it in range(1, max_newton + 1):
            chord = chord_next and lu is not None
            if chord:
                step = lu.solve(rhs_scale * r)
            else:
                _, dtau, _ = self.stress(self.face_shear_rate(x))
                self.coeff.setValue(dtau)
                self.rhs.setValue(r)
                self.delta.setValue(0.0)
                self.eq.solve(var=self.delta)
                n_asm += 1
                step = np.array(self.delta.value, dtype=float)
                lu, rhs_scale = self._factorise(r)
            # Line search on the convex energy of the implicit step (see _line_search).
            r_before = float(np.max(np.abs(r)))
            _, trial, r_trial = self._line_search(x, r, step, dt)
            x, r = trial, r_trial
            res = float(np.max(np.abs(r))) / force_scale
            gain = float(np.max(np.abs(r))) / r_before if r_before > 0.0 else 0.0
            chord_next = gain < (0.3 if chord else 0.1)
            # Converged, or stagnating at round-off: in the stiff creeping branch
            # (viscosity ~ 1/i_reg) a velocity round-off of eps |u| alone gives a
            # residual near rtol, so a step at round-off level with a small residual
            # is accepted too.
            at_roundoff = float(np.max(np.abs(step))) <= 64.0 * _EPS * float(np.max(np.abs(x)))
            if res <= rtol or (at_roundoff and res <= 1e3 * rtol):
                self.x = x
                return True, it, res, n_asm
        return False, max_newton, res, n_asm

    def _factorise(self, r: FloatArray):
        """LU factors of the matrix FiPy just assembled, and the map R -> its RHS."""
        from scipy.sparse.linalg import splu

        try:
            a = self.eq.matrix.matrix.tocsc()
            b = np.asarray(self.eq.RHSvector, dtype=float)
        except AttributeError:  # FiPy did not cache the system: no chord steps
            return None, 1.0
        rr = float(np.dot(r, r))
        if rr == 0.0 or a.shape != (self.n, self.n):
            return None, 1.0
        return splu(a), float(np.dot(b, r)) / rr

    def _line_search(
        self, x: FloatArray, r: FloatArray, step: FloatArray, dt: float
    ) -> tuple[float, FloatArray, FloatArray]:
        """Exact line search along the Newton direction on the step's energy.

        The backward-Euler step minimises the strictly convex energy
        E(u) = sum rho (u - u_old)^2 / (2 dt) dz + sum_faces Phi(gamma) w - body sum u dz
        - (top work), with Phi' = tau; its derivative along the direction is
        phi'(lam) = dz R(x + lam step) . step. The Newton direction is a descent
        direction (the Jacobian is symmetric positive definite), so a root of phi' in
        (0, 1] (safeguarded secant, cheap NumPy residuals) always lowers E: this
        globalises Newton where the steep regularised sign function near gamma = 0
        makes residual-norm backtracking stall.
        """
        g0 = float(np.dot(r, step))
        full = x + step
        r_full = self.residual(full, self.x_old, dt)
        g1 = float(np.dot(r_full, step))
        if g0 >= 0.0 or g1 <= 0.0:
            return 1.0, full, r_full
        lo, glo, hi, ghi = 0.0, g0, 1.0, g1
        lam, trial, r_trial = 1.0, full, r_full
        for k in range(40):
            # secant step (Illinois-like safeguard: bisect every third iteration)
            lam = 0.5 * (lo + hi) if k % 3 == 2 else lo - glo * (hi - lo) / (ghi - glo)
            lam = min(max(lam, lo + 1e-3 * (hi - lo)), hi - 1e-3 * (hi - lo))
            trial = x + lam * step
            r_trial = self.residual(trial, self.x_old, dt)
            g = float(np.dot(r_trial, step))
            if abs(g) <= 0.1 * abs(g0):
                break
            if g < 0.0:
                lo, glo = lam, g
            else:
                hi, ghi = lam, g
        return lam, trial, r_trial

    def basal_stress(self, u: FloatArray) -> float:
        tau, _, _ = self.stress(self.face_shear_rate(u))
        return float(tau[0])

    def top_stress(self, u: FloatArray) -> float:
        tau, _, _ = self.stress(self.face_shear_rate(u))
        return float(tau[-1])

    def max_inertial_number(self, u: FloatArray) -> float:
        _, _, i_abs = self.stress(self.face_shear_rate(u))
        inner = i_abs[:-1] if self.top == "traction" else i_abs
        return float(np.max(inner))


class _Recorder:
    """Collects per-step diagnostics and snapshots; streams snapshots to a callback."""

    def __init__(self, snapshot_dt: float, callback: SnapshotCallback | None) -> None:
        self.snapshot_dt = snapshot_dt
        self.callback = callback
        self.rows: list[tuple] = []
        self.snap_t: list[float] = []
        self.snap_u: list[FloatArray] = []
        self.snap_alpha: list[float] = []
        self.snap_state: list[str] = []
        self.events: list[TransitionEvent] = []

    def snapshot(self, t: float, alpha_deg: float, state: str, u: FloatArray, *, force: bool):
        if (
            not force
            and self.snap_t
            and self.snapshot_dt > 0.0
            and t - self.snap_t[-1] < self.snapshot_dt
        ):
            return
        if self.snap_t and t == self.snap_t[-1] and state == self.snap_state[-1]:
            return
        u = np.array(u, dtype=float)
        self.snap_t.append(t)
        self.snap_u.append(u)
        self.snap_alpha.append(alpha_deg)
        self.snap_state.append(state)
        if self.callback is not None:
            self.callback(t, alpha_deg, state, u)

    def history(self) -> StepHistory:
        cols = list(zip(*self.rows, strict=True)) if self.rows else [()] * 12
        (t, dt, alpha, flowing, nit, nres, sres, utop, umean, basal, drive, mom) = cols
        f = lambda v: np.asarray(v, dtype=float)  # noqa: E731
        return StepHistory(
            t=f(t),
            dt=f(dt),
            alpha_deg=f(alpha),
            flowing=np.asarray(flowing, dtype=bool),
            newton_iterations=np.asarray(nit, dtype=np.int64),
            newton_residual=f(nres),
            steady_residual=f(sres),
            u_top=f(utop),
            u_mean=f(umean),
            basal_stress=f(basal),
            driving=f(drive),
            momentum_rate=f(mom),
        )


def _finish(
    status: str,
    detail: str,
    *,
    geometry: str,
    col: _Column,
    rec: _Recorder,
    n_newton: int,
    n_fipy: int,
    t_start: float,
    thresholds: dict[str, float],
    options: TransientOptions,
) -> TransientResult:
    message = STATUS_MESSAGES[status] + (f": {detail}" if detail else "")
    n_snap = len(rec.snap_t)
    u = np.array(rec.snap_u) if n_snap else np.zeros((0, col.n))
    return TransientResult(
        status=status,
        message=message,
        converged=status in CONVERGED_STATUSES,
        geometry=geometry,
        z=col.z_cells.copy(),
        t=np.asarray(rec.snap_t, dtype=float),
        u=u,
        alpha_deg=np.asarray(rec.snap_alpha, dtype=float),
        states=tuple(rec.snap_state),
        history=rec.history(),
        events=tuple(rec.events),
        n_steps=len(rec.rows),
        n_newton=n_newton,
        n_fipy_solves=n_fipy,
        wall_time=time.perf_counter() - t_start,
        thresholds=thresholds,
        options=options,
    )


def _check_int(name: str, value: int, low: int, high: int) -> int:
    if (
        isinstance(value, bool)
        or not isinstance(value, int | np.integer)
        or not (low <= value <= high)
    ):
        msg = f"{name}={value!r} is out of range: {name} must be an integer in [{low}, {high}]"
        raise ValueError(msg)
    return int(value)


def _initial_profile(u_initial: ArrayLike | None, n_cells: int) -> FloatArray:
    if u_initial is None:
        return np.zeros(n_cells)
    u0 = np.asarray(u_initial, dtype=float)
    if u0.shape != (n_cells,) or not np.all(np.isfinite(u0)):
        msg = f"u_initial must be a finite array of shape ({n_cells},), got shape {u0.shape}"
        raise ValueError(msg)
    return u0.copy()


def _next_dt(dt: float, iterations: int, du: float, u_ref: float, opts: TransientOptions) -> float:
    """Grow dt when Newton is easy and the profile changes little; shrink otherwise."""
    factor = opts.dt_growth if iterations <= 8 else (1.0 if iterations <= 12 else 0.7)
    if du > 0.0:
        factor = min(factor, max(0.2, 0.9 * opts.du_rel * u_ref / du))
    return dt * factor


# ----------------------------------------------------------------------------- incline


def _advance(
    col: _Column,
    dt: float,
    force_scale: float,
    last_rate: FloatArray | None,
    opts: TransientOptions,
) -> tuple[bool, int, float, int, FloatArray]:
    """One implicit (backward Euler) step of ``col`` from its current profile.

    The Newton guess extrapolates the last accepted step linearly (``last_rate``, m/s^2).
    On failure the profile is restored. Returns (ok, Newton iterations, residual, FiPy
    assemblies, the profile before the step).
    """
    u_prev = col.x.copy()
    col.x_old = u_prev
    guess = None if last_rate is None else u_prev + dt * last_rate
    ok, nit, nres, nasm = col.step(dt, force_scale, opts.newton_rtol, opts.max_newton, guess=guess)
    if not ok:
        col.x = u_prev
    return ok, nit, nres, nasm, u_prev


def _step_balance(
    u_prev: FloatArray, u_new: FloatArray, dt: float, rho: float, dz: float, force_scale: float
) -> tuple[FloatArray, float, float, float]:
    """Rate (m/s^2), largest change du (m/s), column momentum change rho sum(du) dz / dt
    (Pa) and the steady residual rho max|du| / dt / force_scale of an accepted step."""
    delta = u_new - u_prev
    du = float(np.max(np.abs(delta)))
    return delta / dt, du, rho * float(np.sum(delta)) * dz / dt, rho * du / dt / force_scale


def _alpha_function(alpha_deg: float | Callable[[float], float]) -> Callable[[float], float]:
    if callable(alpha_deg):
        func = alpha_deg

        def checked(t: float) -> float:
            return _in_range("alpha_deg", func(t), 0.0, 90.0)

        checked(0.0)
        return checked
    a = _in_range("alpha_deg", alpha_deg, 0.0, 90.0)
    return lambda t: a


def incline_pressure_faces(
    z_faces: FloatArray, h: float, material: Material, alpha_rad: float, pressure: str
) -> FloatArray:
    """P at the faces (Pa): rho g (h - z + d) cos(alpha) (modified) or rho g (h - z) cos(alpha)."""
    extra = material.d if pressure == "modified" else 0.0
    return material.rho * material.g * (h - z_faces + extra) * math.cos(alpha_rad)


def solve_incline_transient(
    material: Material,
    law: FrictionLaw,
    *,
    alpha_deg: float | Callable[[float], float],
    h: float,
    n_cells: int = 200,
    n_eff: float = 1.0,
    pressure: str = "modified",
    thickness: AnyThickness | None = None,
    t_end: float | None = None,
    u_initial: ArrayLike | None = None,
    options: TransientOptions | None = None,
    on_snapshot: SnapshotCallback | None = None,
) -> TransientResult:
    r"""Start-up, steady flow and arrest of a layer on an inclined plane.

    Solves :math:`\rho\,\partial_t u = \partial_z\tau + \rho g\sin\alpha(t)` on
    0 < z < h with u(0) = 0 and :math:`\tau(h) = \rho g d\sin\alpha` (modified
    pressure) or 0 (hydrostatic); see the module docstring for the numerics, the
    regularisation and the static/flowing hysteresis.

    Parameters
    ----------
    material : Material
        Grain diameter d (m), grain density rho_p (kg/m^3), packing fraction phi and
        gravity g (m/s^2) > 0.
    law : FrictionLaw
        mu(I) (dimensionless). The flowing layer uses the law with its threshold set
        to mu_d(h) (continuum.laws.thickness.law_at_thickness).
    alpha_deg : float or callable
        Slope (deg) in (0, 90), or a function of time t (s) returning it
        (e.g. :class:`SlopeRamp`).
    h : float
        Layer thickness (m), >= d.
    n_cells : int
        Finite volumes across the layer, in [2, 100000].
    n_eff : float
        Effective number N of the quasi-local inertial number, >= 1.
    pressure : {'modified', 'hydrostatic'}
        Pressure model (physics notes, "Modified pressure").
    thickness : thickness law or None
        mu_s(h) and mu_d(h) (continuum.laws.thickness); None: both equal the law's
        threshold (no hysteresis).
    t_end : float or None
        End time (s). None: stop at a steady state (constant slope only), with a
        default cap of 1e5 sqrt(d/g).
    u_initial : array_like or None
        Initial velocities at the cell centres (m/s); None or all zero: at rest
        (state 'static'); otherwise the layer starts 'flowing'.
    options : TransientOptions or None
        Numerical controls; defaults if None.
    on_snapshot : callable or None
        Called as ``on_snapshot(t, alpha_deg, state, u)`` for each stored snapshot,
        e.g. to stream a CSV so an interrupted run loses nothing.

    Returns
    -------
    TransientResult
        status 'steady', 'static', 'arrested', 'accelerating', 'completed',
        'not_converged', 'interrupted' or 'failed'. On KeyboardInterrupt the snapshots
        computed so far are returned with status 'interrupted'.

    Raises
    ------
    ValueError
        For a parameter out of range (the message names it and its range).
    """
    opts = options if options is not None else TransientOptions()
    if not isinstance(material, Material):
        msg = f"material must be a Material, got {type(material).__name__}"
        raise ValueError(msg)
    if material.g <= 0.0:
        msg = f"g={material.g} is out of range: the inclined plane needs g > 0"
        raise ValueError(msg)
    alpha_of_t = _alpha_function(alpha_deg)
    constant_slope = not callable(alpha_deg)
    h = _in_range("h", h, 0.0, 1e3)
    if h < material.d:
        msg = f"h={h} is out of range: h must be >= the grain diameter d={material.d}"
        raise ValueError(msg)
    n_cells = _check_int("n_cells", n_cells, 2, 100_000)
    n_eff = _in_range("n_eff", n_eff, 1.0, math.inf, lower_closed=True)
    if pressure not in ("modified", "hydrostatic"):
        msg = f"pressure={pressure!r} is out of range: pressure must be 'modified' or 'hydrostatic'"
        raise ValueError(msg)
    t0 = math.sqrt(material.d / material.g)
    if t_end is None:
        if not constant_slope:
            msg = "t_end is required when alpha_deg is a function of time"
            raise ValueError(msg)
        t_stop, open_ended = 1e5 * t0, True
    else:
        t_stop, open_ended = _in_range("t_end", t_end, 0.0, math.inf), False
    u0 = _initial_profile(u_initial, n_cells)

    th = bind_thickness(thickness, law)
    mu_s_h, mu_d_h = float(th.mu_s(h)), float(th.mu_d(h))
    flow_law = law_at_thickness(law, th, h)
    if flow_law is None:
        msg = (
            f"mu_d(h)={mu_d_h:.6g} at h={h} m leaves the law no flowing branch "
            f"(mu_d(h) >= the law's maximum {law.mu_max:.6g})"
        )
        raise ValueError(msg)
    thresholds = {"mu_s_h": mu_s_h, "mu_d_h": mu_d_h, "mu_max": float(flow_law.mu_max)}

    rho, g, d = material.rho, material.g, material.d
    col = _Column(n_cells, h, rho, top="traction")
    rec = _Recorder(opts.snapshot_dt, on_snapshot)
    wall0 = time.perf_counter()
    u_scale = math.sqrt(g * d) * (h / d) ** 1.5  # order of a dense-flow surface velocity

    def forcing(t: float) -> tuple[float, float]:
        a_deg = alpha_of_t(t)
        a = math.radians(a_deg)
        p_faces = incline_pressure_faces(col.z_faces, h, material, a, pressure)
        top = rho * g * d * math.sin(a) if pressure == "modified" else 0.0
        col.set_forcing(flow_law, p_faces, rho * g * math.sin(a), top, d, material.rho_p,
                        n_eff, opts.i_reg)  # fmt: skip
        return a_deg, top

    t = 0.0
    alpha_now, _ = forcing(t)
    flowing = bool(np.any(u0 != 0.0))
    col.x = u0.copy()
    rec.snapshot(t, alpha_now, "flowing" if flowing else "static", u0, force=True)
    dt = opts.dt_initial * t0
    n_newton = n_fipy = 0
    last_rate: FloatArray | None = None
    finish = lambda status, detail="": _finish(  # noqa: E731
        status, detail, geometry="incline", col=col, rec=rec, n_newton=n_newton,
        n_fipy=n_fipy, t_start=wall0, thresholds=thresholds, options=opts,
    )  # fmt: skip

    try:
        while True:
            if len(rec.rows) >= opts.max_steps:
                return finish("not_converged", f"max_steps={opts.max_steps} reached at t={t:.6g} s")
            if t >= t_stop * (1.0 - 1e-12):
                break
            dt_cap = min(dt, t_stop - t)
            if opts.dt_max is not None:
                dt_cap = min(dt_cap, opts.dt_max)
            if not flowing:
                # A static layer is held at rest; it yields once tan(alpha) > mu_s(h).
                a_now = alpha_of_t(t)
                if math.tan(math.radians(a_now)) <= mu_s_h:
                    if constant_slope:
                        rec.snapshot(t, a_now, "static", col.x, force=True)
                        return finish(
                            "static",
                            f"tan(alpha)={math.tan(math.radians(a_now)):.6g} <= "
                            f"mu_s(h)={mu_s_h:.6g}",
                        )
                    t += dt_cap
                    a_deg, top = forcing(t)
                    drive = rho * g * h * math.sin(math.radians(a_deg)) + top
                    # at rest the base carries the whole driving force
                    rec.rows.append((t, dt_cap, a_deg, False, 0, 0.0, 0.0, 0.0, 0.0,
                                     drive, drive, 0.0))  # fmt: skip
                    rec.snapshot(t, a_deg, "static", col.x, force=False)
                    dt = dt_cap * opts.dt_growth if opts.dt_max is None else opts.dt_max
                    continue
                flowing = True
                last_rate = None
                rec.events.append(TransitionEvent("start", t, a_now))
                rec.snapshot(t, a_now, "flowing", col.x, force=True)
                dt = opts.dt_initial * t0
                dt_cap = min(dt, t_stop - t)

            a_deg, top = forcing(t + dt_cap)
            force_scale = rho * g * math.sin(math.radians(a_deg))
            ok, nit, nres, nasm, u_prev = _advance(col, dt_cap, force_scale, last_rate, opts)
            n_newton += nit
            n_fipy += nasm
            if not ok:
                dt = dt_cap * 0.25
                if dt < 1e-9 * t0:
                    return finish("failed", f"at t={t:.6g} s, Newton residual {nres:.3g}")
                continue
            t += dt_cap
            u_new = col.x.copy()
            last_rate, du, mom, sres = _step_balance(
                u_prev, u_new, dt_cap, rho, col.dz, force_scale
            )
            basal = col.basal_stress(u_new)
            drive = rho * g * h * math.sin(math.radians(a_deg)) + top
            rec.rows.append((t, dt_cap, a_deg, True, nit, nres, sres, float(u_new[-1]),
                             float(np.mean(u_new)), basal, drive, mom))  # fmt: skip
            u_ref = max(float(np.max(np.abs(u_new))), 0.01 * u_scale)
            dt = _next_dt(dt_cap, nasm, du, u_ref, opts)

            tan_a = math.tan(math.radians(a_deg))
            if tan_a <= mu_d_h and col.max_inertial_number(u_new) <= ARREST_FACTOR * opts.i_reg:
                # decelerated into the regularised static branch: the layer has stopped
                col.x = np.zeros(n_cells)
                flowing = False
                last_rate = None
                rec.events.append(TransitionEvent("arrest", t, a_deg))
                rec.snapshot(t, a_deg, "static", col.x, force=True)
                if constant_slope:
                    return finish(
                        "arrested",
                        f"at t={t:.6g} s, tan(alpha)={tan_a:.6g} <= mu_d(h)={mu_d_h:.6g}",
                    )
                dt = opts.dt_initial * t0 if opts.dt_max is None else opts.dt_max
                continue
            rec.snapshot(t, a_deg, "flowing", u_new, force=False)
            if constant_slope and open_ended and sres <= opts.steady_rtol:
                rec.snapshot(t, a_deg, "flowing", u_new, force=True)
                return finish("steady", f"at t={t:.6g} s, steady residual {sres:.3g}")
    except KeyboardInterrupt:
        rec.snapshot(t, alpha_of_t(t), "flowing" if flowing else "static", col.x,
                     force=True)  # fmt: skip
        return finish("interrupted", f"at t={t:.6g} s after {len(rec.rows)} steps")

    state = "flowing" if flowing else "static"
    rec.snapshot(t, alpha_of_t(t), state, col.x, force=True)
    tan_end = math.tan(math.radians(alpha_of_t(t)))
    if flowing and tan_end >= thresholds["mu_max"]:
        return finish(
            "accelerating", f"tan(alpha)={tan_end:.6g} >= mu_max={thresholds['mu_max']:.6g}"
        )
    if open_ended:
        return finish("not_converged", f"t={t:.6g} s reached without a steady state")
    last = rec.history().steady_residual
    if constant_slope and flowing and last.size and last[-1] <= opts.steady_rtol:
        return finish("steady", f"at t_end={t:.6g} s, steady residual {last[-1]:.3g}")
    if constant_slope and not flowing:
        return finish("static", f"at rest at t_end={t:.6g} s")
    return finish("completed", f"t_end={t:.6g} s, final state {state}")


# ----------------------------------------------------------------------------- shear


def shear_pressure_faces(
    z_faces: FloatArray, gap: float, material: Material, p_wall: float, gravity: bool
) -> FloatArray:
    """P at the faces (Pa): P_w, plus rho g (D - z) with gravity across the gap."""
    if not gravity:
        return np.full_like(z_faces, p_wall)
    return p_wall + material.rho * material.g * (gap - z_faces)


def solve_shear_transient(
    material: Material,
    law: FrictionLaw,
    *,
    gap: float,
    p_wall: float,
    v_wall: float | None = None,
    tau_wall: float | None = None,
    gravity: bool = False,
    n_cells: int = 100,
    n_eff: float = 1.0,
    t_end: float | None = None,
    u_initial: ArrayLike | None = None,
    options: TransientOptions | None = None,
    on_snapshot: SnapshotCallback | None = None,
) -> TransientResult:
    r"""Start-up of plane shear between rough walls, to the steady profile.

    Solves :math:`\rho\,\partial_t u = \partial_z\tau` on 0 < z < D with u(0) = 0 and,
    on the top wall, u(D) = V (``v_wall``) or :math:`\tau(D) = \tau_w`
    (``tau_wall``). The pressure is :math:`P_w`, or :math:`P_w + \rho g (D - z)`
    with gravity across the gap (the fixed wall at the bottom). Numerics as in the
    module docstring; the layer is reported 'static' when I < 100 i_reg everywhere.

    Parameters
    ----------
    material : Material
        d (m), rho_p (kg/m^3), phi, g (m/s^2; used only with ``gravity``).
    law : FrictionLaw
        mu(I) (dimensionless).
    gap : float
        Gap D between the walls (m), >= d.
    p_wall : float
        Normal pressure on the top wall P_w (Pa), > 0.
    v_wall, tau_wall : float
        Exactly one: the top-wall velocity V (m/s) > 0, or its shear stress
        tau_w (Pa) > 0.
    gravity : bool
        Gravity across the gap (P grows with depth).
    n_cells : int
        Finite volumes across the gap, in [2, 100000].
    n_eff : float
        Effective number N >= 1 of the quasi-local inertial number.
    t_end : float or None
        End time (s); None: stop at the steady state (cap 1e6 inertial times).
    u_initial : array_like or None
        Initial velocities (m/s) at the cell centres; None: at rest.
    options : TransientOptions or None
        Numerical controls.
    on_snapshot : callable or None
        ``on_snapshot(t, 0.0, state, u)`` for each stored snapshot.

    Returns
    -------
    TransientResult
        geometry 'shear'; status 'steady', 'static', 'accelerating', 'completed',
        'not_converged', 'interrupted' or 'failed'.
    """
    opts = options if options is not None else TransientOptions()
    if not isinstance(material, Material):
        msg = f"material must be a Material, got {type(material).__name__}"
        raise ValueError(msg)
    gap = _in_range("gap", gap, 0.0, 1e3)
    if gap < material.d:
        msg = f"gap={gap} is out of range: gap must be >= the grain diameter d={material.d}"
        raise ValueError(msg)
    p_wall = _in_range("p_wall", p_wall, 0.0, 1e9)
    if (v_wall is None) == (tau_wall is None):
        msg = "give exactly one of v_wall (m/s) and tau_wall (Pa)"
        raise ValueError(msg)
    if v_wall is not None:
        v_wall = _in_range("v_wall", v_wall, 0.0, 1e4)
    if tau_wall is not None:
        tau_wall = _in_range("tau_wall", tau_wall, 0.0, 1e10)
    n_cells = _check_int("n_cells", n_cells, 2, 100_000)
    n_eff = _in_range("n_eff", n_eff, 1.0, math.inf, lower_closed=True)
    t0 = material.d * math.sqrt(material.rho_p / p_wall)  # inertial time
    open_ended = t_end is None
    t_stop = 1e6 * t0 if t_end is None else _in_range("t_end", t_end, 0.0, math.inf)
    u0 = _initial_profile(u_initial, n_cells)

    top = "velocity" if v_wall is not None else "traction"
    col = _Column(n_cells, gap, material.rho, top=top)
    p_faces = shear_pressure_faces(col.z_faces, gap, material, p_wall, gravity)
    top_value = float(v_wall if v_wall is not None else tau_wall)
    col.set_forcing(law, p_faces, 0.0, top_value, material.d, material.rho_p, n_eff, opts.i_reg)
    thresholds = {"mu_min": float(law.mu_min), "mu_max": float(law.mu_max)}
    force_scale = p_wall / gap
    if v_wall is not None:
        u_scale = v_wall
    else:
        u_scale = math.sqrt(p_wall / material.rho_p) * gap / material.d
    rec = _Recorder(opts.snapshot_dt, on_snapshot)
    wall0 = time.perf_counter()
    n_newton = n_fipy = 0
    finish = lambda status, detail="": _finish(  # noqa: E731
        status, detail, geometry="shear", col=col, rec=rec, n_newton=n_newton,
        n_fipy=n_fipy, t_start=wall0, thresholds=thresholds, options=opts,
    )  # fmt: skip

    def state_of(u: FloatArray) -> str:
        return "flowing" if col.max_inertial_number(u) > ARREST_FACTOR * opts.i_reg else "static"

    t = 0.0
    col.x = u0.copy()
    rec.snapshot(t, 0.0, state_of(u0), u0, force=True)
    dt = opts.dt_initial * t0
    last_rate: FloatArray | None = None
    try:
        while t < t_stop * (1.0 - 1e-12):
            if len(rec.rows) >= opts.max_steps:
                return finish("not_converged", f"max_steps={opts.max_steps} reached at t={t:.6g} s")
            dt_cap = min(dt, t_stop - t)
            if opts.dt_max is not None:
                dt_cap = min(dt_cap, opts.dt_max)
            ok, nit, nres, nasm, u_prev = _advance(col, dt_cap, force_scale, last_rate, opts)
            n_newton += nit
            n_fipy += nasm
            if not ok:
                dt = dt_cap * 0.25
                if dt < 1e-9 * t0:
                    return finish("failed", f"at t={t:.6g} s, Newton residual {nres:.3g}")
                continue
            t += dt_cap
            u_new = col.x.copy()
            last_rate, du, mom, sres = _step_balance(
                u_prev, u_new, dt_cap, material.rho, col.dz, force_scale
            )
            basal = col.basal_stress(u_new)
            drive = col.top_stress(u_new)
            state = state_of(u_new)
            row = (t, dt_cap, 0.0, state == "flowing", nit, nres, sres, float(u_new[-1]),
                   float(np.mean(u_new)), basal, drive, mom)  # fmt: skip
            rec.rows.append(row)
            u_ref = max(float(np.max(np.abs(u_new))), 0.01 * u_scale)
            dt = _next_dt(dt_cap, nasm, du, u_ref, opts)
            rec.snapshot(t, 0.0, state, u_new, force=False)
            if open_ended and sres <= opts.steady_rtol:
                rec.snapshot(t, 0.0, state, u_new, force=True)
                status = "steady" if state == "flowing" else "static"
                return finish(status, f"at t={t:.6g} s, steady residual {sres:.3g}")
    except KeyboardInterrupt:
        rec.snapshot(t, 0.0, state_of(col.x), col.x, force=True)
        return finish("interrupted", f"at t={t:.6g} s after {len(rec.rows)} steps")

    state = state_of(col.x)
    rec.snapshot(t, 0.0, state, col.x, force=True)
    if tau_wall is not None and tau_wall / p_wall >= law.mu_max:
        return finish(
            "accelerating", f"tau_wall / p_wall={tau_wall / p_wall:.6g} >= mu_max={law.mu_max:.6g}"
        )
    if open_ended:
        return finish("not_converged", f"t={t:.6g} s reached without a steady state")
    last = rec.history().steady_residual
    if last.size and last[-1] <= opts.steady_rtol:
        status = "steady" if state == "flowing" else "static"
        return finish(status, f"at t_end={t:.6g} s, steady residual {last[-1]:.3g}")
    return finish("completed", f"t_end={t:.6g} s, final state {state}")
