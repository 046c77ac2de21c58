r"""The implicit momentum column: one backward-Euler step of the 1D momentum balance.

.. math:: \rho\,\partial_t u = \partial_z \tau + f,
          \qquad \tau = \mu(I)\,P\,r(I/I_{reg})\,\mathrm{sign}(\dot\gamma),
          \qquad I = |\dot\gamma|\, d \sqrt{\mathcal{N}\rho_p / P},

on 0 < z < L with no slip at z = 0 and, at z = L, a prescribed traction or velocity
(SI units; f is the body force per unit volume). The geometry (pressure P(z), body
force, top condition) is set by the drivers in :mod:`continuum.flows.incline_transient`
and :mod:`continuum.flows.shear_transient`.

Numerics
--------
* Finite volumes on a uniform FiPy ``Grid1D``: u at cell centres, stresses at faces.
* Backward Euler in time; at each step the nonlinear balance is solved by Newton's
  method: each iteration is one FiPy solve of the linearised balance for the
  increment (DiffusionTerm with the tangent :math:`\partial\tau/\partial\dot\gamma`,
  ImplicitSourceTerm rho/dt, the NumPy residual as source), globalised by an exact
  line search on the convex energy of the implicit step.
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

Momentum balance: the finite-volume fluxes telescope, so at every converged step
:math:`\frac{d}{dt}\int_0^L \rho u\,dz = f L + \tau(L) - \tau(0)`.
"""

from __future__ import annotations

import numpy as np

from continuum.flows.transient_types import FloatArray
from continuum.laws.rheology import FrictionLaw

_EPS = float(np.finfo(float).eps)


class MomentumColumn:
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
        """n_cells finite volumes on 0 < z < length (m), bulk density rho (kg/m^3); the
        top face z = length carries a prescribed ``"traction"`` or ``"velocity"``."""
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
        self._build_increment_equation()
        # forcing (set by set_forcing)
        self.law: FrictionLaw | None = None
        self.p_faces = np.zeros(n_cells + 1)
        self.c_faces = np.zeros(n_cells + 1)
        self.body = 0.0
        self.top_value = 0.0
        self.i_reg = 1e-6

    def _build_increment_equation(self) -> None:
        """The FiPy equation of the Newton increment (class docstring): delta vanishes at
        the base, and on the top face under a prescribed velocity."""
        import fipy as fp

        self.delta = fp.CellVariable(mesh=self.mesh, value=0.0)
        self.delta.constrain(0.0, self.mesh.facesLeft)
        if self.top == "velocity":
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
        """du/dz (1/s) at the faces: no slip at the base (half cell), the wall velocity
        on a moving top (half cell), 0 on a traction top (its stress is prescribed)."""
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
        """R(u) = rho (u - u_old) / dt - d(tau)/dz - body (N/m^3) per cell, zero at the
        backward-Euler solution."""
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
        x, r = self._starting_iterate(dt, guess)
        res = float(np.max(np.abs(r))) / force_scale
        if res <= rtol:
            self.x = x
            return True, 0, res, 0
        self.mass.setValue(self.rho / dt)
        lu, rhs_scale, chord_next, n_asm = None, 1.0, False, 0
        for it in range(1, max_newton + 1):
            chord = chord_next and lu is not None
            if chord:
                step = lu.solve(rhs_scale * r)
            else:
                step = self._assembled_direction(x, r)
                n_asm += 1
                lu, rhs_scale = self._factorise(r)
            # Line search on the convex energy of the implicit step (see _line_search).
            r_before = float(np.max(np.abs(r)))
            _, x, r = self._line_search(x, r, step, dt)
            res = float(np.max(np.abs(r))) / force_scale
            chord_next = chord_pays(float(np.max(np.abs(r))), r_before, chord)
            if newton_converged(res, step, x, rtol):
                self.x = x
                return True, it, res, n_asm
        return False, max_newton, res, n_asm

    def _starting_iterate(
        self, dt: float, guess: FloatArray | None
    ) -> tuple[FloatArray, FloatArray]:
        """Newton's first iterate and its residual: u_old, or the guess if its residual
        has the smaller 2-norm."""
        x = self.x_old.copy()
        r = self.residual(x, self.x_old, dt)
        if guess is not None:
            r_guess = self.residual(guess, self.x_old, dt)
            if np.linalg.norm(r_guess) < np.linalg.norm(r):
                x, r = guess.copy(), r_guess
        return x, r

    def _assembled_direction(self, x: FloatArray, r: FloatArray) -> FloatArray:
        """The Newton increment from a fresh FiPy assembly and solve at x (see class
        docstring): the tangent dtau/dgamma at the faces, the residual as source."""
        _, dtau, _ = self.stress(self.face_shear_rate(x))
        self.coeff.setValue(dtau)
        self.rhs.setValue(r)
        self.delta.setValue(0.0)
        self.eq.solve(var=self.delta)
        return np.array(self.delta.value, dtype=float)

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
        """Shear stress on the base (Pa)."""
        tau, _, _ = self.stress(self.face_shear_rate(u))
        return float(tau[0])

    def top_stress(self, u: FloatArray) -> float:
        """Shear stress on the top face (Pa)."""
        tau, _, _ = self.stress(self.face_shear_rate(u))
        return float(tau[-1])

    def max_inertial_number(self, u: FloatArray) -> float:
        """Largest I at the faces (the stress-free top of a traction column excluded)."""
        _, _, i_abs = self.stress(self.face_shear_rate(u))
        inner = i_abs[:-1] if self.top == "traction" else i_abs
        return float(np.max(inner))


def chord_pays(r_after: float, r_before: float, chord: bool) -> bool:
    """Reuse the last LU factors next (a chord step) when the residual max|R| fell from
    r_before to r_after by more than 10 after a fresh assembly, or 3 after a chord step."""
    gain = r_after / r_before if r_before > 0.0 else 0.0
    return gain < (0.3 if chord else 0.1)


def newton_converged(res: float, step: FloatArray, x: FloatArray, rtol: float) -> bool:
    """Newton stops at a residual res <= rtol (over the force scale), or when the
    increment is at round-off, max|step| <= 64 eps max|x|, and res <= 1e3 rtol.

    In the stiff creeping branch (viscosity ~ 1/i_reg) a velocity round-off of eps |u|
    alone gives a residual near rtol, so a step at round-off with a small residual is
    accepted too.
    """
    at_roundoff = float(np.max(np.abs(step))) <= 64.0 * _EPS * float(np.max(np.abs(x)))
    return res <= rtol or (at_roundoff and res <= 1e3 * rtol)
