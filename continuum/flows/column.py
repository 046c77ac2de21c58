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
  method with its exact Jacobian: each iteration solves the linearised balance for the
  increment (FiPy's DiffusionTerm with the tangent :math:`\partial\tau/\partial\dot\gamma`,
  ImplicitSourceTerm rho/dt, the NumPy residual as source), globalised by an exact
  line search on the convex energy of the implicit step.
* The FiPy terms are built once. Their matrix is linear in the face tangent and the cell
  coefficient rho/dt, and local (a face touches the entries of its two cells), so
  :class:`FiPyStencil` assembles it with FiPy once per coefficient colour when the
  column is built (Curtis, Powell & Reid, IMA J. Appl. Math. 13 (1974) 117: faces of
  one parity share no matrix entry) and rebuilds it for new coefficients as one product
  per entry, in FiPy's tridiagonal sparsity, solved banded (LAPACK gtsv-like
  ``solve_banded``). A random-coefficient FiPy assembly checks the map when built;
  ``assembly="fipy"`` keeps the full FiPy assembly and solve at every iteration.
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
_MAX_EXPAND = 256.0  # largest multiple of the Newton step the line search tries


class FiPyStencil:
    """FiPy's matrix and right-hand side of ``DiffusionTerm(D) - ImplicitSourceTerm(m)
    - s == 0`` as a linear map of the face coefficient D, the cell coefficient m and the
    cell source s, probed from FiPy once.

    FiPy assembles A(D, m) = sum_f D_f A_f + sum_c m_c M_c and b(s) = s b_1 (the
    solution is constrained to 0 where it is constrained, so the constraints add no
    right-hand side). A face touches only the entries of its two cells, so faces of one
    parity share no entry, and two FiPy assemblies with D = 1 on the even or the odd
    faces give every A_f (the Curtis–Powell–Reid colouring of a sparse Jacobian, IMA J.
    Appl. Math. 13 (1974) 117). :meth:`matrix_data` then costs one product per entry, in
    FiPy's own sparsity, tridiagonal on a ``Grid1D``. A FiPy assembly with random
    coefficients checks the map when the stencil is built.
    """

    def __init__(self, mesh, coeff, mass, rhs, var, eq) -> None:
        """Probe the FiPy equation ``eq`` in ``var`` (cacheMatrix / cacheRHSvector on)
        through its coefficient variables: FaceVariable ``coeff``, CellVariables
        ``mass`` and ``rhs``; ``mesh`` is its Grid1D."""
        self._coeff, self._mass, self._rhs, self._var, self._eq = coeff, mass, rhs, var, eq
        n, n_faces = mesh.numberOfCells, mesh.numberOfFaces
        self.volumes = np.asarray(mesh.cellVolumes, dtype=float)
        ones_f = np.ones(n_faces)
        a_full, _ = self._assemble(ones_f, 1.0, 1.0)
        coo = a_full.tocoo()
        self.rows, self.cols = coo.row.astype(np.intp), coo.col.astype(np.intp)
        if np.any(np.abs(self.rows - self.cols) > 1):
            msg = "FiPy's matrix is not tridiagonal: FiPyStencil needs a Grid1D"
            raise RuntimeError(msg)
        a_mass, self.b_unit = self._assemble(np.zeros(n_faces), 1.0, 1.0)
        self.w_mass = self._on_pattern(a_mass)
        # the face of each parity that touches entry (i, j): a face of cell i shared with j
        cf = np.asarray(mesh.cellFaceIDs, dtype=np.intp)
        a0, a1, b0, b1 = cf[0, self.rows], cf[1, self.rows], cf[0, self.cols], cf[1, self.cols]
        touch0, touch1 = (a0 == b0) | (a0 == b1), (a1 == b0) | (a1 == b1)
        self.face, self.w_face = [], []
        for k in (0, 1):
            face = np.where(touch0 & (a0 % 2 == k), a0, np.where(touch1 & (a1 % 2 == k), a1, -1))
            a_k, _ = self._assemble((np.arange(n_faces) % 2 == k).astype(float), 1.0, 1.0)
            w = self._on_pattern(a_k) - self.w_mass
            self.face.append(np.where(face >= 0, face, 0))
            self.w_face.append(np.where(face >= 0, w, 0.0))
        self.band = (1 + self.rows - self.cols, self.cols)  # solve_banded's (1, 1) layout
        self._check(n, n_faces)

    def _assemble(self, d, m, s):
        """FiPy's assembled (matrix, right-hand side) for the coefficients (D, m, s)."""
        self._coeff.setValue(d)
        self._mass.setValue(m)
        self._rhs.setValue(s)
        self._var.setValue(0.0)
        self._eq.solve(var=self._var)
        return self._eq.matrix.matrix.tocsr(), np.array(self._eq.RHSvector, dtype=float)

    def _on_pattern(self, a) -> FloatArray:
        return np.asarray(a[self.rows, self.cols], dtype=float).ravel()

    def _check(self, n: int, n_faces: int) -> None:
        """A FiPy assembly with random coefficients equals the map to round-off."""
        rng = np.random.default_rng(0)
        d, m, s = rng.uniform(0.5, 2.0, n_faces), rng.uniform(0.5, 2.0, n), rng.normal(size=n)
        a, b = self._assemble(d, m, s)
        data = self.matrix_data(d, m)
        scale = float(np.max(np.abs(data)))
        ok = a.nnz <= data.size and np.allclose(self._on_pattern(a), data, rtol=0.0,
                                                 atol=1e-12 * scale)  # fmt: skip
        if not ok or not np.allclose(b, self.rhs(s), rtol=1e-12, atol=0.0):
            msg = "FiPy's assembly is not the linear map FiPyStencil probed"
            raise RuntimeError(msg)

    def matrix_data(self, d: FloatArray, m: float | FloatArray) -> FloatArray:
        """The matrix entries (on ``rows``, ``cols``) FiPy assembles for D at the faces
        and m in the cells."""
        m_rows = m if np.ndim(m) == 0 else np.asarray(m)[self.rows]
        return (self.w_face[0] * d[self.face[0]] + self.w_face[1] * d[self.face[1]]
                + self.w_mass * m_rows)  # fmt: skip

    def banded(self, d: FloatArray, m: float | FloatArray) -> FloatArray:
        """The matrix for (D, m) in scipy's ``solve_banded((1, 1), ...)`` layout."""
        ab = np.zeros((3, self.volumes.size))
        ab[self.band] = self.matrix_data(d, m)
        return ab

    def rhs(self, s: FloatArray) -> FloatArray:
        """The right-hand side FiPy assembles for the cell source s."""
        return self.b_unit * s


class MomentumColumn:
    """A 1D FiPy column with a Newton solver for one backward-Euler step.

    The velocity lives in ``self.x`` (NumPy, cell centres). Each Newton iteration
    solves the linearised balance (FiPy's discretisation) for the increment ``delta``

    ``rho/dt delta - d/dz(D d(delta)/dz) = -R(x)``,

    where R is the full nonlinear residual and D = dtau/dgamma at the faces, so that
    the matrix is the exact Jacobian dR/du (times -dz); delta vanishes on the
    Dirichlet boundaries. ``assembly="stencil"`` (default) rebuilds FiPy's matrix from
    the :class:`FiPyStencil` and solves it banded; ``assembly="fipy"`` has FiPy assemble
    and solve it at every iteration (the reference, ~6 ms a solve).
    """

    def __init__(
        self, n_cells: int, length: float, rho: float, top: str, assembly: str = "stencil"
    ) -> None:
        """n_cells finite volumes on 0 < z < length (m), bulk density rho (kg/m^3); the
        top face z = length carries a prescribed ``"traction"`` or ``"velocity"``."""
        import fipy as fp

        if assembly not in ("stencil", "fipy"):
            msg = f"assembly={assembly!r} is out of range: 'stencil' or 'fipy'"
            raise ValueError(msg)
        self.n = n_cells
        self.dz = length / n_cells
        self.rho = rho
        self.top = top  # "traction" or "velocity"
        self.assembly = assembly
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
        """The FiPy equation of the Newton increment (class docstring), built once: delta
        vanishes at the base, and on the top face under a prescribed velocity."""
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
        # keep the assembled matrix and right-hand side, which the stencil probes
        self.eq.cacheMatrix()
        self.eq.cacheRHSvector()
        self.stencil = (
            FiPyStencil(self.mesh, self.coeff, self.mass, self.rhs, self.delta, self.eq)
            if self.assembly == "stencil"
            else None
        )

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

    def jacobian(self, u: FloatArray, dt: float) -> FloatArray:
        """dR/du (kg/(m^3 s)) at u, banded (scipy's ``solve_banded((1, 1), ...)`` layout):
        FiPy's matrix for D = dtau/dgamma and m = rho/dt, over -dz (the stencil)."""
        assert self.stencil is not None, "jacobian needs assembly='stencil'"
        _, dtau, _ = self.stress(self.face_shear_rate(u))
        data = (
            -self.stencil.matrix_data(dtau, self.rho / dt) / self.stencil.volumes[self.stencil.rows]
        )
        jac = np.zeros((3, self.n))
        jac[self.stencil.band] = data
        return jac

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

        Every iteration solves with the exact Jacobian at the current iterate (no chord
        steps: with the stencil a fresh matrix costs less than the residuals of the line
        search). Returns (converged, Newton iterations, final residual / force_scale,
        linear solves).
        """
        x, r = self._starting_iterate(dt, guess)
        res = float(np.max(np.abs(r))) / force_scale
        if res <= rtol:
            self.x = x
            return True, 0, res, 0
        for it in range(1, max_newton + 1):
            step = self.newton_direction(x, r, dt)
            # Line search on the convex energy of the implicit step (see _line_search).
            _, x, r = self._line_search(x, r, step, dt)
            res = float(np.max(np.abs(r))) / force_scale
            if newton_converged(res, step, x, rtol):
                self.x = x
                return True, it, res, it
        return False, max_newton, res, max_newton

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

    def newton_direction(self, x: FloatArray, r: FloatArray, dt: float) -> FloatArray:
        """The Newton increment at x for the residual r (class docstring): FiPy's system
        for D = dtau/dgamma at the faces, m = rho/dt and the residual as source."""
        _, dtau, _ = self.stress(self.face_shear_rate(x))
        if self.stencil is not None:
            from scipy.linalg import solve_banded

            ab = self.stencil.banded(dtau, self.rho / dt)
            return solve_banded((1, 1), ab, self.stencil.rhs(r), check_finite=False)
        self.coeff.setValue(dtau)
        self.mass.setValue(self.rho / dt)
        self.rhs.setValue(r)
        self.delta.setValue(0.0)
        self.eq.solve(var=self.delta)
        return np.array(self.delta.value, dtype=float)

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
        makes residual-norm backtracking stall. If E still falls steeply at the full
        step (phi'(1) < -0.1 |phi'(0)|), the bracket is expanded 4 times at a time up to
        _MAX_EXPAND steps.
        """
        g0 = float(np.dot(r, step))
        full = x + step
        r_full = self.residual(full, self.x_old, dt)
        g1 = float(np.dot(r_full, step))
        if g0 >= 0.0:
            return 1.0, full, r_full
        lo, glo, hi, ghi = 0.0, g0, 1.0, g1
        lam, trial, r_trial = 1.0, full, r_full
        # still descending at the full step: expand (the step undershoots where a face
        # comes out of the creeping branch, whose tangent is 1e6 times the flowing one)
        while ghi < -0.1 * abs(g0) and hi < _MAX_EXPAND:
            lo, glo, hi = hi, ghi, 4.0 * hi
            r_hi = self.residual(x + hi * step, self.x_old, dt)
            ghi = float(np.dot(r_hi, step))
            if ghi <= 0.0:
                lam, trial, r_trial = hi, x + hi * step, r_hi
        if ghi <= 0.0 or (hi == 1.0 and abs(g1) <= 0.1 * abs(g0)):
            return lam, trial, r_trial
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


def newton_converged(res: float, step: FloatArray, x: FloatArray, rtol: float) -> bool:
    """Newton stops at a residual res <= rtol (over the force scale), or when the
    increment is at round-off, max|step| <= 64 eps max|x|, and res <= 1e3 rtol.

    In the stiff creeping branch (viscosity ~ 1/i_reg) a velocity round-off of eps |u|
    alone gives a residual near rtol, so a step at round-off with a small residual is
    accepted too.
    """
    at_roundoff = float(np.max(np.abs(step))) <= 64.0 * _EPS * float(np.max(np.abs(x)))
    return res <= rtol or (at_roundoff and res <= 1e3 * rtol)
