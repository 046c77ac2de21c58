r"""Steady plane shear between rough walls, with or without gravity across the gap.

Geometry: the bottom wall (z = 0) is fixed, the top wall (z = D) moves at V (or is
driven at the shear stress tau) and presses on the grains with the normal stress
P_w. In a steady state the shear stress is uniform, tau(z) = tau. The pressure is

.. math:: P(z) = P_w + \rho g (D - z) \quad\text{(gravity across the gap)},
          \qquad P(z) = P_w \quad\text{(no gravity)},

so :math:`\mu(z) = \tau/P(z)` is largest at the moving wall. Where
:math:`\mu(z) > \mu_{min}` the grains flow with
:math:`\dot\gamma = (I(\mu)/d)\sqrt{P/(\mathcal N\rho_p)}`, with
:math:`I(\mu)` the law's inverse and N the effective number of the quasi-local
inertial number (Andreotti 2007, EPL 79, 34001). Below the depth where
:math:`\tau/P = \mu_{min}` they are at rest: the flow localises in a band at the
moving wall (GDR MiDi 2004, plane shear with gravity).

* Without gravity: I is uniform, the profile linear, u = V z / D, and
  :math:`\tau = \mu(I) P_w` with :math:`I = (V/D)\,d\sqrt{\mathcal N\rho_p/P_w}`.
* With gravity: the velocity :math:`V(\tau) = \int_0^D \dot\gamma\,dz` is computed
  by adaptive quadrature (scipy ``quad``) in the variable I (smooth) and, for an
  imposed V, tau is found by Brent's method on V(tau) = V. V(tau) rises from 0
  at :math:`\tau = \mu_{min} P_w` to infinity at :math:`\mu_{max} P_w`.

Band thickness: ``band_yield`` = D - z_y (the flowing layer, where mu > mu_min)
and ``band_90`` = D - z_10, the layer over which u falls from V to V/10 (90 % of
the shear).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.integrate import quad
from scipy.optimize import brentq

from continuum.flows.checks import check_grid, check_n_eff, check_positive
from continuum.laws.nonlocal_threshold import AnyThreshold, local_inertial_number
from continuum.laws.rheology import ExponentialLaw, FrictionLaw, JopLaw
from continuum.material import GLASS_BEADS, Material

_QUAD_RTOL = 1e-11
State = Literal["static", "flowing", "accelerating"]


@dataclass(frozen=True)
class ShearResult:
    """Steady plane-shear solution (SI units).

    Attributes
    ----------
    gap, p_wall : float
        Gap D (m) and wall normal stress P_w (Pa).
    v_wall, tau : float
        Wall velocity (m/s) and the uniform shear stress (Pa); one was imposed.
        v_wall is inf when no steady state exists (accelerating).
    driven : {"velocity", "stress"}
    gravity : bool
    n_eff : float
    material : Material
    law : FrictionLaw
    z, u, gamma_dot, I, P, mu : ndarray
        Heights above the fixed wall (m), velocity (m/s), shear rate (1/s),
        inertial number, pressure (Pa), tau / P.
    z_yield : float
        Height below which the grains are at rest (m); 0 if the whole gap flows.
    band_yield, band_90 : float
        Flowing-layer thickness D - z_yield and the thickness over which u drops
        from V to V/10 (m).
    state : {"static", "flowing", "accelerating"}
    status : {"ok", "no_steady_state", "not_converged"}
    message : str
    tolerance : float
        Relative tolerance of the quadrature and of the root in tau.
    velocity_residual : float
        abs(V(tau) - V) / V for an imposed V (0 without gravity, where it is exact).
    iterations : int
        Brent iterations on tau (0 when not needed).
    """

    gap: float
    p_wall: float
    v_wall: float
    tau: float
    driven: str
    gravity: bool
    n_eff: float
    material: Material
    law: FrictionLaw
    z: NDArray[np.float64] = field(repr=False)
    u: NDArray[np.float64] | None = field(repr=False)
    gamma_dot: NDArray[np.float64] | None = field(repr=False)
    I: NDArray[np.float64] | None = field(repr=False)  # noqa: E741 - the inertial number
    P: NDArray[np.float64] = field(repr=False)
    mu: NDArray[np.float64] = field(repr=False)
    z_yield: float
    band_yield: float
    band_90: float
    state: str
    status: str
    message: str
    tolerance: float
    velocity_residual: float
    iterations: int
    threshold: AnyThreshold | None = field(default=None, repr=False)

    def columns(self) -> dict[str, NDArray[np.float64]]:
        """Profile columns, SI and dimensionless (z/d, u/sqrt(g d) if g > 0, u/V)."""
        m = self.material
        cols: dict[str, NDArray[np.float64]] = {
            "z": self.z,
            "z_over_d": self.z / m.d,
            "P": self.P,
            "mu": self.mu,
        }
        if self.u is not None and self.gamma_dot is not None and self.I is not None:
            cols["u"] = self.u
            if self.v_wall > 0:
                cols["u_over_v_wall"] = self.u / self.v_wall
            if m.g > 0:
                cols["u_over_sqrt_gd"] = self.u / m.velocity_scale
            cols["gamma_dot"] = self.gamma_dot
            cols["I"] = self.I
        return cols

    def to_dict(self) -> dict[str, Any]:
        m = self.material
        rgd = m.rho * m.g * m.d
        return {
            "gap": self.gap,
            "gap_over_d": self.gap / m.d,
            "p_wall": self.p_wall,
            "p_wall_over_rho_g_d": self.p_wall / rgd if rgd > 0 else None,
            "v_wall": self.v_wall if math.isfinite(self.v_wall) else None,
            "tau": self.tau,
            "mu_wall": self.tau / self.p_wall,
            "driven": self.driven,
            "gravity": self.gravity,
            "n_eff": self.n_eff,
            "material": m.as_dict(),
            "law": {"name": type(self.law).__name__, **vars(self.law)},
            "z_yield": self.z_yield,
            "band_yield": self.band_yield,
            "band_90": self.band_90,
            "band_yield_over_d": self.band_yield / m.d,
            "band_90_over_d": self.band_90 / m.d,
            "I_wall": None if self.I is None else float(self.I[-1]),
            "state": self.state,
            "status": self.status,
            "message": self.message,
            "tolerance": self.tolerance,
            "velocity_residual": self.velocity_residual,
            "iterations": self.iterations,
        }


# ----------------------------------------------------------------------------- the steps
# solve_shear below is the driver; each function here is one step of it.


def gap_pressure(z: ArrayLike, gap: float, p_wall: float, rho_g: float) -> NDArray[np.float64]:
    r"""Pressure across the gap, :math:`P(z) = P_w + \rho g\,(D - z)` (Pa).

    z (m) from the fixed wall, D = gap (m), P_w the wall normal stress (Pa);
    rho_g = :math:`\phi\rho_p g` (Pa/m) with gravity across the gap, 0 without.
    """
    return p_wall + rho_g * (gap - np.asarray(z, dtype=float))


def yield_height(tau: float, mu_min: float, gap: float, p_wall: float, rho_g: float) -> float:
    r"""Height z_y (m) below which the grains are at rest, where :math:`\tau/P(z_y) = \mu_{min}`.

    .. math:: z_y = D - \frac{\tau/\mu_{min} - P_w}{\rho g}, \quad \text{clipped to } [0, D];

    0 (the whole gap flows) without gravity (rho_g = 0) or when mu_min <= 0.
    """
    if rho_g == 0.0 or mu_min <= 0.0:
        return 0.0
    depth = (tau / mu_min - p_wall) / rho_g
    return float(min(max(gap - depth, 0.0), gap))


class _Gap:
    """Pressure, friction and shear rate across the gap for a given tau."""

    def __init__(
        self, law: FrictionLaw, m: Material, gap: float, p_wall: float, grav: bool, n_eff: float
    ) -> None:
        self.law, self.m, self.gap, self.p_wall, self.n_eff = law, m, gap, p_wall, n_eff
        self.rg = m.rho * m.g if grav else 0.0
        self.scale = 1.0 / (m.d * math.sqrt(n_eff * m.rho_p))

    def pressure(self, z: ArrayLike) -> NDArray[np.float64]:
        return gap_pressure(z, self.gap, self.p_wall, self.rg)

    def z_yield(self, tau: float) -> float:
        """Height where tau / P = mu_min (0 if the whole gap flows)."""
        return yield_height(tau, self.law.mu_min, self.gap, self.p_wall, self.rg)

    def gdot(self, z: ArrayLike, tau: float) -> NDArray[np.float64]:
        p = self.pressure(z)
        mu = tau / p
        i = np.asarray(self.law.inverse(mu), dtype=float)
        return i * np.sqrt(p) * self.scale

    def i_at(self, z: float, tau: float) -> float:
        mu = tau / float(self.pressure(z))
        return 0.0 if mu <= self.law.mu_min else float(self.law.inverse(mu))

    def _dudi(self, i: float, tau: float) -> float:
        # u'(I) = gamma_dot dz/dI, with P = tau / mu(I) and dz = tau mu'(I) dI / (rho g mu^2)
        mu = float(self.law.mu(i))
        p = tau / mu
        return i * math.sqrt(p) * self.scale * tau * float(self.law.dmu_di(i)) / (self.rg * mu * mu)

    def integral(self, a: float, b: float, tau: float) -> tuple[float, float]:
        """int_a^b gamma_dot dz (m/s) and quad's error estimate (gravity only).

        The variable of integration is I, not z: near the yield point the shear
        rate of the exponential law vanishes like 1 / ln, which quadrature in z
        resolves poorly, while u'(I) is smooth for both laws.
        """
        zy = self.z_yield(tau)
        a = max(a, zy)
        if b <= a:
            return 0.0, 0.0
        ia, ib = self.i_at(a, tau), self.i_at(b, tau)
        if ib <= ia:
            return 0.0, 0.0
        val, err = quad(self._dudi, ia, ib, args=(tau,), epsabs=0.0, epsrel=_QUAD_RTOL, limit=200)
        return float(val), float(err)

    def velocity(self, z: NDArray[np.float64], tau: float) -> tuple[NDArray[np.float64], float]:
        """u(z) = int_0^z gamma_dot dz' (m/s) on the grid z and the wall velocity V = u(D).

        Cumulative quadrature (:meth:`integral`) cell by cell from the fixed wall.
        """
        u = np.zeros_like(z)
        acc = self.integral(0.0, float(z[0]), tau)[0] if z[0] > 0 else 0.0
        u[0] = acc
        for k in range(1, z.size):
            acc += self.integral(float(z[k - 1]), float(z[k]), tau)[0]
            u[k] = acc
        tail = self.integral(float(z[-1]), self.gap, tau)[0] if z[-1] < self.gap else 0.0
        return u, acc + tail


def _check_shear_inputs(
    gap: float,
    p_wall: float,
    n_eff: float,
    v_wall: float | None,
    tau: float | None,
    gravity: bool,
    material: Material,
    z: ArrayLike | None,
    n_points: int,
) -> tuple[float, float, float, NDArray[np.float64]]:
    """Validated (gap, p_wall, n_eff, user grid z); ValueError names the bad argument."""
    gap = check_positive("gap", gap, "m")
    p_wall = check_positive("p_wall", p_wall, "Pa")
    n_eff = check_n_eff(n_eff)
    if (v_wall is None) == (tau is None):
        msg = "give exactly one of v_wall (m/s) and tau (Pa)"
        raise ValueError(msg)
    for name, val in (("v_wall", v_wall), ("tau", tau)):
        if val is not None and not (math.isfinite(float(val)) and float(val) >= 0.0):
            msg = f"{name}={val!r} is out of range: {name} must be finite and >= 0"
            raise ValueError(msg)
    if gravity and not material.g > 0.0:
        msg = f"g={material.g} is out of range: gravity=True needs g > 0"
        raise ValueError(msg)
    return gap, p_wall, n_eff, check_grid(z, gap, n_points, "gap")


def uniform_inertial_number(
    v_wall: float, gap: float, p_wall: float, material: Material, n_eff: float
) -> float:
    r"""Inertial number of a uniform shear (no gravity across the gap).

    .. math:: I = \frac{V}{D}\, d\sqrt{\frac{\mathcal N\rho_p}{P_w}}

    V (m/s), D (m), P_w (Pa): without gravity P = P_w everywhere, the shear rate
    V / D is uniform and so is I.
    """
    return v_wall / gap * material.d * math.sqrt(n_eff * material.rho_p / p_wall)


def _stress_for_velocity(gp: _Gap, v: float) -> tuple[float, int]:
    """(tau, Brent iterations) with V(tau) = int_0^D gamma_dot dz = v (gravity across the gap).

    V(tau) rises from 0 at mu_min P_w to infinity at mu_max P_w: bracket, then Brent.
    """
    lo, hi = gp.law.mu_min * gp.p_wall, gp.law.mu_max * gp.p_wall

    def excess(t: float) -> float:
        return gp.integral(0.0, gp.gap, t)[0] - v

    # V(tau) -> infinity at mu_max P_w: find a finite upper bracket first
    t_hi = lo + 0.5 * (hi - lo)
    while excess(t_hi) < 0.0:
        t_hi = 0.5 * (t_hi + hi)
        if hi - t_hi <= 1e-15 * hi:
            msg = f"v_wall={v} needs tau at the law's maximum: no steady state"
            raise RuntimeError(msg)
    tau_v, rr = brentq(excess, lo, t_hi, xtol=1e-300, rtol=1e-14, full_output=True, maxiter=200)
    if not rr.converged:
        msg = f"Brent iterations on tau did not converge after {rr.iterations} iterations"
        raise RuntimeError(msg)
    return tau_v, rr.iterations


def _wall_stress(
    gp: _Gap, v_wall: float | None, tau: float | None, gravity: bool
) -> tuple[float, float | None, int]:
    """(tau, I if uniform and imposed by V, Brent iterations) for the imposed drive.

    Stress-driven: tau itself. Velocity-driven without gravity: tau = mu(I) P_w
    with I from :func:`uniform_inertial_number`; with gravity: tau from V(tau) = V.
    """
    if v_wall is None:
        return float(tau), None, 0  # type: ignore[arg-type]
    v = float(v_wall)
    if not gravity:
        i_w = uniform_inertial_number(v, gp.gap, gp.p_wall, gp.m, gp.n_eff)
        return float(gp.law.mu(i_w)) * gp.p_wall, i_w, 0
    tau_v, iterations = _stress_for_velocity(gp, v)
    return tau_v, None, iterations


def shear_state(mu_wall: float, law: FrictionLaw, imposed_velocity: bool) -> State:
    """State of the gap from the wall friction tau / P_w.

    "static" if tau / P_w <= mu_min, unless a wall velocity V > 0 is imposed (it
    flows even where mu(I) rounds to mu_min); "accelerating" at or above the
    law's mu_max (no dense steady flow); "flowing" otherwise.
    """
    if mu_wall <= law.mu_min and not imposed_velocity:
        return "static"
    if mu_wall >= law.mu_max:
        return "accelerating"
    return "flowing"


def inertial_number_profile(mu: NDArray[np.float64], law: FrictionLaw) -> NDArray[np.float64]:
    r"""I(z) = :math:`\mu^{-1}(\tau/P)` where tau / P > mu_min, 0 where the grains rest."""
    flowing = mu > law.mu_min
    return np.where(flowing, law.inverse(np.where(flowing, mu, law.mu_min)), 0.0)


def _velocity_profile(
    gp: _Gap,
    z: NDArray[np.float64],
    tau: float,
    gamma_dot: NDArray[np.float64],
    v_imposed: float | None,
    gravity: bool,
) -> tuple[NDArray[np.float64], float, float, float]:
    """(u(z) in m/s, wall velocity V, band_90 in m, abs(V(tau) - V) / V).

    Without gravity I is uniform: u = V z / D exactly and u falls to V / 10 at
    0.1 D. With gravity: cumulative quadrature of gamma_dot, and band_90 = D - z_10
    where u(z_10) = V / 10.
    """
    if not gravity:
        v_out = v_imposed if v_imposed is not None else float(gamma_dot[0]) * gp.gap
        return v_out * z / gp.gap, v_out, 0.9 * gp.gap, 0.0
    u, v_total = gp.velocity(z, tau)
    if v_imposed is None:
        v_out, residual = v_total, 0.0
    else:
        v_out, residual = v_imposed, abs(v_total - v_imposed) / v_imposed
    band_90 = gp.gap - _z_at_fraction(gp, tau, 0.1 * v_total, gp.z_yield(tau))
    return u, v_out, band_90, residual


def _z_at_fraction(gp: _Gap, tau: float, target: float, zy: float) -> float:
    """Height z where u(z) = int_0^z gamma_dot = target (u rises from 0 at the yield point)."""

    def f(zz: float) -> float:
        return gp.integral(0.0, zz, tau)[0] - target

    if f(gp.gap) <= 0.0:
        return gp.gap
    return float(brentq(f, zy, gp.gap, xtol=1e-15 * gp.gap, rtol=1e-13))


def _static(base: dict[str, Any], p_user: NDArray[np.float64], tau: float, why: str) -> ShearResult:
    """The grains at rest: zero velocity, shear rate and I; z_yield at the moving wall."""
    zero = np.zeros_like(base["z"])
    return ShearResult(
        **base,
        v_wall=0.0,
        tau=tau,
        u=zero,
        gamma_dot=zero.copy(),
        I=zero.copy(),
        mu=tau / p_user,
        z_yield=base["gap"],
        band_yield=0.0,
        band_90=0.0,
        state="static",
        status="ok",
        message=why,
        velocity_residual=0.0,
        iterations=0,
    )


def _accelerating(base: dict[str, Any], gp: _Gap, tau: float) -> ShearResult:
    """No steady state: tau / P_w at or above the law's mu_max (v_wall = inf)."""
    mu_top = tau / gp.p_wall
    return ShearResult(
        **base,
        v_wall=float("inf"),
        tau=tau,
        u=None,
        gamma_dot=None,
        I=None,
        mu=tau / base["P"],
        z_yield=gp.z_yield(tau),
        band_yield=gp.gap - gp.z_yield(tau),
        band_90=gp.gap,
        state="accelerating",
        status="no_steady_state",
        message=(
            f"tau/P_w={mu_top:.6g} is at or above the law's maximum "
            f"mu_max={gp.law.mu_max:.6g}: no dense steady flow"
        ),
        velocity_residual=0.0,
        iterations=0,
    )


def _flowing(
    base: dict[str, Any],
    gp: _Gap,
    tau: float,
    profiles: tuple[NDArray[np.float64], ...],
    velocity: tuple[float, float, float],
    iterations: int,
) -> ShearResult:
    """The steady shear: profiles (mu, I, gamma_dot, u) and (V, band_90, residual)."""
    mu, i, gamma_dot, u = profiles
    v_out, band_90, residual = velocity
    gap, zy = gp.gap, gp.z_yield(tau)
    return ShearResult(
        **base,
        v_wall=v_out,
        tau=tau,
        u=u,
        gamma_dot=gamma_dot,
        I=i,
        mu=mu,
        z_yield=zy,
        band_yield=gap - zy,
        band_90=band_90,
        state="flowing",
        status="ok",
        message=(
            f"steady shear, tau/P_w={tau / gp.p_wall:.6g}, flowing layer {gap - zy:.4g} m "
            f"of {gap:.4g} m"
            + (f", |V(tau)-V|/V={residual:.2g} after {iterations} iterations" if iterations else "")
        ),
        velocity_residual=residual,
        iterations=iterations,
    )


# ----------------------------------------------------------------------------- the driver


def solve_shear(
    law: FrictionLaw,
    material: Material = GLASS_BEADS,
    *,
    gap: float,
    p_wall: float,
    v_wall: float | None = None,
    tau: float | None = None,
    gravity: bool = False,
    n_eff: float = 1.0,
    z: ArrayLike | None = None,
    n_points: int = 201,
    threshold: AnyThreshold | None = None,
) -> ShearResult:
    """Steady plane shear: the top wall moves at ``v_wall`` or is driven at ``tau``.

    Check the inputs; build the pressure across the gap; find the wall stress of
    the imposed drive and the state; if the grains flow, take I(z) from the law,
    the shear rate from I, and the velocity by integrating it from the fixed wall.

    Parameters
    ----------
    law : FrictionLaw
        mu(I) law.
    material : Material
        Grains and gravity; with ``gravity=True`` it needs g > 0.
    gap : float
        Wall separation D (m), > 0.
    p_wall : float
        Normal stress of the top wall P_w (Pa), > 0.
    v_wall, tau : float
        Exactly one: wall velocity (m/s, >= 0) or shear stress (Pa, >= 0).
    gravity : bool
        Gravity across the gap (P grows downwards from the moving wall).
    n_eff : float
        Effective number N >= 1 of the quasi-local inertial number.
    z : array_like or None
        Output heights in [0, gap] (m), strictly increasing; default ``n_points``.
    threshold : local threshold profile or None
        mu_d(z) = kappa mu_s(zeta) (continuum.laws.nonlocal_threshold), zeta the
        distance to the fixed wall (``boundaries="base"``) or to the nearest wall
        (``"walls"``, the moving wall playing the free surface's part); Jop or eq. (6)
        law. The grains flow where tau / P(z) > mu_d(z); V(tau) is a Gauss-Legendre
        quadrature in z on the user grid, 400 uniform cells and the interfaces
        (:func:`_solve_with_threshold`).

    Returns
    -------
    ShearResult
    """
    gap, p_wall, n_eff, zu = _check_shear_inputs(
        gap, p_wall, n_eff, v_wall, tau, gravity, material, z, n_points
    )
    gp = _Gap(law, material, gap, p_wall, gravity, n_eff)
    p_user = gp.pressure(zu)
    base = {
        "gap": gap,
        "p_wall": p_wall,
        "driven": "velocity" if v_wall is not None else "stress",
        "gravity": bool(gravity),
        "n_eff": n_eff,
        "material": material,
        "law": law,
        "z": zu,
        "P": p_user,
        "tolerance": _QUAD_RTOL,
    }
    if threshold is not None:
        return _solve_with_threshold(base, gp, threshold, v_wall, tau)
    if v_wall is not None and float(v_wall) == 0.0:
        return _static(base, p_user, law.mu_min * p_wall, "V = 0: the grains are at rest")
    tau_w, i_wall, iterations = _wall_stress(gp, v_wall, tau, gravity)
    mu_top = tau_w / p_wall
    state = shear_state(mu_top, law, imposed_velocity=v_wall is not None)
    if state == "static":
        return _static(base, p_user, tau_w, f"tau/P_w={mu_top:.6g} <= mu_min: at rest")
    if state == "accelerating":
        return _accelerating(base, gp, tau_w)

    mu = tau_w / p_user
    # uniform I imposed by V without gravity: exact, also where mu(I) rounds to mu_min
    i = inertial_number_profile(mu, law) if i_wall is None else np.full(zu.shape, i_wall)
    gamma_dot = i * np.sqrt(p_user) * gp.scale  # (I / d) sqrt(P / (N rho_p))
    v_imposed = None if v_wall is None else float(v_wall)
    u, v_out, band_90, residual = _velocity_profile(gp, zu, tau_w, gamma_dot, v_imposed, gravity)
    profiles = (mu, i, gamma_dot, u)
    return _flowing(base, gp, tau_w, profiles, (v_out, band_90, residual), iterations)


# ----------------------------------------------------------------------------- local threshold
# Gauss-Legendre nodes and weights on [0, 1] for the cell integrals of the shear rate.
_GL_X, _GL_W = np.polynomial.legendre.leggauss(6)
_GL_X, _GL_W = 0.5 * (_GL_X + 1.0), 0.5 * _GL_W
_N_QUAD = 400  # uniform cells added to the integration grid


class _LocalGap:
    """tau / P(z) against the local threshold mu_d(z) across the gap (issue 14)."""

    def __init__(self, gp: _Gap, threshold: AnyThreshold) -> None:
        if not isinstance(gp.law, JopLaw | ExponentialLaw):
            msg = f"law={gp.law!r}: a local threshold needs a JopLaw or an ExponentialLaw"
            raise ValueError(msg)
        self.gp, self.thr = gp, threshold
        self.z_fine = np.linspace(0.0, gp.gap, 4 * _N_QUAD + 1)
        self.p_fine = gp.pressure(self.z_fine)
        self.thr_fine = threshold.mu_d(self.z_fine, gp.gap)

    def tau_static(self) -> float:
        """Below this wall stress (Pa) no depth flows: min_z mu_d(z) P(z) on the fine grid."""
        return float(np.min(self.thr_fine * self.p_fine))

    def tau_max(self) -> float:
        """At or above this stress (Pa) some depth has no steady flow: min_z mu_max(z) P(z)."""
        law = self.gp.law
        mu_max = law.mu_2 if isinstance(law, JopLaw) else self.thr_fine + law.dmu
        return float(np.min(mu_max * self.p_fine))

    def i_of(self, z: NDArray[np.float64], tau: float) -> NDArray[np.float64]:
        """I(z) = the law at the local threshold, at friction tau / P(z)."""
        return local_inertial_number(
            self.gp.law, tau / self.gp.pressure(z), self.thr.mu_d(z, self.gp.gap)
        )

    def grid(self, zu: NDArray[np.float64], tau: float) -> NDArray[np.float64]:
        """User grid, 400 uniform cells, the interfaces tau / P = mu_d (Brent) and h/2 (walls)."""
        gap = self.gp.gap
        f = tau / self.p_fine - self.thr_fine
        k = np.flatnonzero(np.sign(f[:-1]) * np.sign(f[1:]) < 0)

        def g(zz: float) -> float:
            return float(tau / self.gp.pressure(zz) - self.thr.mu_d(zz, gap))

        roots = [brentq(g, self.z_fine[j], self.z_fine[j + 1], xtol=1e-15 * gap) for j in k]
        extra = [0.5 * gap] if self.thr.boundaries == "walls" else []
        return np.union1d(np.union1d(zu, np.linspace(0.0, gap, _N_QUAD + 1)), roots + extra)

    def velocity(self, zi: NDArray[np.float64], tau: float) -> NDArray[np.float64]:
        """u at the nodes of zi (m/s): cell integrals of I sqrt(P) / (d sqrt(N rho_p))."""
        dz = np.diff(zi)
        pts = zi[:-1, None] + dz[:, None] * _GL_X[None, :]
        rate = self.i_of(pts, tau) * np.sqrt(self.gp.pressure(pts)) * self.gp.scale
        return np.concatenate(([0.0], np.cumsum(dz * (rate @ _GL_W))))

    def wall_velocity(self, zu: NDArray[np.float64], tau: float) -> float:
        return float(self.velocity(self.grid(zu, tau), tau)[-1])


def _solve_with_threshold(
    base: dict[str, Any],
    gp: _Gap,
    threshold: AnyThreshold,
    v_wall: float | None,
    tau: float | None,
) -> ShearResult:
    """solve_shear with a local threshold mu_d(z): states, tau for an imposed V, profiles."""
    lg = _LocalGap(gp, threshold)
    zu, p_user = base["z"], base["P"]
    base = {**base, "threshold": threshold}
    t_lo, t_hi = lg.tau_static(), lg.tau_max()
    iterations = 0
    if v_wall is not None:
        if float(v_wall) == 0.0:
            return _static(base, p_user, t_lo, "V = 0: the grains are at rest")
        v = float(v_wall)

        def excess(t: float) -> float:
            return lg.wall_velocity(zu, t) - v

        top = t_lo + 0.5 * (t_hi - t_lo)  # V -> infinity at t_hi: a finite upper bracket
        while excess(top) < 0.0:
            top = 0.5 * (top + t_hi)
            if t_hi - top <= 1e-15 * t_hi:
                msg = f"v_wall={v} needs tau at the law's maximum: no steady state"
                raise RuntimeError(msg)
        tau_w, rr = brentq(excess, t_lo, top, xtol=1e-300, rtol=1e-14, full_output=True)
        iterations = rr.iterations
    else:
        tau_w = float(tau)  # type: ignore[arg-type]
        if tau_w <= t_lo:
            return _static(base, p_user, tau_w, f"tau={tau_w:.6g} Pa <= min_z mu_d(z) P(z)")
        if tau_w >= t_hi:
            return _accelerating(base, gp, tau_w)
    zi = lg.grid(zu, tau_w)
    u_i = lg.velocity(zi, tau_w)
    v_out = float(u_i[-1])
    on_user = np.searchsorted(zi, zu)
    i_user = lg.i_of(zu, tau_w)
    flowing = np.flatnonzero(lg.i_of(0.5 * (zi[:-1] + zi[1:]), tau_w) > 0.0)
    zy = float(zi[flowing[0]]) if flowing.size else gp.gap
    k10 = int(np.searchsorted(u_i, 0.1 * v_out))  # first node with u >= V / 10
    w = (0.1 * v_out - u_i[k10 - 1]) / (u_i[k10] - u_i[k10 - 1]) if k10 > 0 else 0.0
    z10 = float(zi[k10 - 1] + w * (zi[k10] - zi[k10 - 1])) if k10 > 0 else 0.0
    residual = 0.0 if v_wall is None else abs(v_out - float(v_wall)) / float(v_wall)
    res = _flowing(
        base,
        gp,
        tau_w,
        (tau_w / p_user, i_user, i_user * np.sqrt(p_user) * gp.scale, u_i[on_user]),
        (v_out, gp.gap - z10, residual),
        iterations,
    )
    if residual > 1e-9:  # e.g. eq. (6) at tiny I: mu(I) - mu_d below double precision
        return replace(
            res,
            z_yield=zy,
            band_yield=gp.gap - zy,
            status="not_converged",
            message=f"V(tau) = V not resolved: |V(tau)-V|/V={residual:.2g} at tau/P_w="
            f"{tau_w / gp.p_wall:.6g} (the law's mu(I) is flat to rounding there)",
        )
    return replace(
        res,
        z_yield=zy,
        band_yield=gp.gap - zy,
        message=f"steady shear with a local threshold, tau/P_w={tau_w / gp.p_wall:.6g}, "
        f"lowest flowing height {zy:.4g} m, V={v_out:.6g} m/s",
    )


@dataclass(frozen=True)
class BandCurve:
    """Shear-band thickness against the confinement P_w / (rho g d), at fixed V."""

    p_wall_over_rho_g_d: NDArray[np.float64]
    band_yield_over_d: NDArray[np.float64]
    band_90_over_d: NDArray[np.float64]
    mu_wall: NDArray[np.float64]
    gap_over_d: float
    v_wall: float
    n_eff: float
    status: tuple[str, ...] = ()  # solve_shear's status at each point ("ok", ...)

    @property
    def ok(self) -> bool:
        """Every point of the curve solved ("ok")."""
        return all(s == "ok" for s in self.status)

    def to_dict(self) -> dict[str, Any]:
        return {
            "p_wall_over_rho_g_d": self.p_wall_over_rho_g_d.tolist(),
            "band_yield_over_d": self.band_yield_over_d.tolist(),
            "band_90_over_d": self.band_90_over_d.tolist(),
            "mu_wall": self.mu_wall.tolist(),
            "gap_over_d": self.gap_over_d,
            "v_wall": self.v_wall,
            "n_eff": self.n_eff,
            "status": "ok" if self.ok else next(s for s in self.status if s != "ok"),
            "message": self.message,
            "point_status": list(self.status),
        }

    @property
    def message(self) -> str:
        """How many points solved, in a sentence."""
        bad = [k for k, s in enumerate(self.status) if s != "ok"]
        n = len(self.status)
        if not bad:
            return f"band thickness at {n} wall pressures, every solve ok"
        return f"{len(bad)} of {n} points did not solve (indices {bad}): see point_status"


def band_thickness_curve(
    law: FrictionLaw,
    material: Material = GLASS_BEADS,
    *,
    gap: float,
    v_wall: float,
    p_wall_over_rho_g_d: ArrayLike,
    n_eff: float = 1.0,
    threshold: AnyThreshold | None = None,
) -> BandCurve:
    """Band thickness (yield and 90 % definitions) at fixed V for each P_w / (rho g d).

    With gravity, as :func:`solve_shear` (whose status each point keeps in ``status``);
    ``threshold`` is its local threshold profile mu_d(zeta) (issue 14), the same at
    every confinement.
    """
    m = material
    x = np.atleast_1d(np.asarray(p_wall_over_rho_g_d, dtype=float))
    by, b9, mw = (np.empty_like(x) for _ in range(3))
    status = []
    for k, xk in enumerate(x):
        r = solve_shear(
            law,
            m,
            gap=gap,
            p_wall=xk * m.rho * m.g * m.d,
            v_wall=v_wall,
            gravity=True,
            n_eff=n_eff,
            z=[0.0, gap],
            threshold=threshold,
        )
        by[k], b9[k], mw[k] = r.band_yield / m.d, r.band_90 / m.d, r.tau / r.p_wall
        status.append(r.status)
    return BandCurve(x, by, b9, mw, gap / m.d, v_wall, n_eff, tuple(status))
