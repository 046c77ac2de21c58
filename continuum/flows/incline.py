r"""Steady uniform flow down a rough inclined plane with a mu(I) law.

Geometry: slope alpha, layer thickness h, z up from the base (z = 0, no slip) to the
free surface (z = h). Momentum balance of a steady uniform layer gives the shear
stress and the pressure; the seed's surface correction (Andreotti 2007, EPL 79,
34001, "Non-local effects" ii; physics-notes.md "Continuum") adds the weight of one
grain layer d to both:

.. math::
    P(z) = \rho g \cos\alpha\,(h - z + s), \qquad
    \tau(z) = \rho g \sin\alpha\,(h - z + s), \qquad \rho = \phi\rho_p,

with s = d ("modified", the default) or s = 0 ("hydrostatic", Bagnold). In both
cases :math:`\mu = \tau/P = \tan\alpha` at every depth, so the inertial number
:math:`I = \mu^{-1}(\tan\alpha)` is uniform. The quasi-local inertial number
:math:`I = \dot\gamma d \sqrt{\mathcal N \rho_p / P}` then gives the shear rate
:math:`\dot\gamma = (I/d)\sqrt{P/(\mathcal N\rho_p)}` and

.. math::
    u(z) = \frac{2}{3}\frac{I}{d}\sqrt{\frac{\phi g\cos\alpha}{\mathcal N}}
    \left[(h+s)^{3/2} - (h+s-z)^{3/2}\right].

With s = 0 this is Bagnold's profile (shear rate 0 at the surface); with s = d the
surface shear rate stays finite, :math:`(I/d)\sqrt{\phi g d\cos\alpha/\mathcal N}`.
The solver does not use this closed form: it evaluates mu, I and the shear rate
on the grid and integrates the shear rate cell by cell (product quadrature: the
mean I of the cell times the exact integral of sqrt(P) for P linear in z; exact
when I is uniform, second order otherwise). :func:`incline_closed_form` gives the
closed form for the tests.

Thresholds: a thickness law gives mu_s(h) and mu_d(h). A layer flowing at slope alpha
keeps flowing only if tan(alpha) > mu_d(h); a layer at rest starts only if
tan(alpha) > mu_s(h) (hysteresis). With ``thickness_model="arrest"`` (the default) a
flowing layer obeys the bulk law unchanged, so the flow rule keeps a finite Froude
number down to h_stop; with ``"threshold"`` the law's mu_d (the Jop law's mu_s) is
replaced by mu_d(h) for the whole layer (continuum.laws.thickness.layer_thresholds_of).
Above the law's maximum friction no dense steady flow exists ("accelerating").
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from continuum.flows.checks import check_alpha, check_grid, check_n_eff, check_positive
from continuum.laws.nonlocal_threshold import AnyThreshold, local_inertial_number
from continuum.laws.rheology import FrictionLaw
from continuum.laws.thickness import (
    AnyThickness,
    ThicknessModel,
    bind_thickness,
    check_thickness_model,
    layer_thresholds_of,
)
from continuum.material import GLASS_BEADS, Material

PressureModel = Literal["modified", "hydrostatic"]
State = Literal["static", "flowing", "accelerating"]
_PRESSURES = ("modified", "hydrostatic")
_QUADRATURES = ("product", "trapezoid")


# The former private names, kept importable for callers elsewhere in the package.
_check_alpha = check_alpha
_check_positive = check_positive
_check_n_eff = check_n_eff
_check_grid = check_grid


def sqrt_linear_cell_integrals(
    p: NDArray[np.float64], dz: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    r"""Exact cell integrals of sqrt(P) for P linear in z on each cell.

    With :math:`a = \sqrt{P_k}`, :math:`b = \sqrt{P_{k+1}}` and cell width
    :math:`\Delta z`:

    .. math::
        \int_{z_k}^{z_{k+1}}\!\sqrt{P}\,dz = \frac{2\Delta z}{3}\frac{a^2+ab+b^2}{a+b},
        \qquad
        \int_{z_k}^{z_{k+1}}\!\int_{z_k}^{z}\!\sqrt{P}\,dz'\,dz
        = \frac{2\Delta z^2}{3}\,\frac{Q}{(a+b)^2},\quad
        Q = \tfrac25 b^3+\tfrac45 ab^2+\tfrac65 a^2b+\tfrac35 a^3.

    Both forms stay exact and finite when P is uniform (a = b) or vanishes at one
    end (the hydrostatic free surface). Returns (single, double) integrals
    divided by nothing, in units of sqrt(Pa) m and sqrt(Pa) m^2.
    """
    a = np.sqrt(p[:-1])
    b = np.sqrt(p[1:])
    s = a + b
    single = (2.0 / 3.0) * dz * (a * a + a * b + b * b) / s
    q = 0.4 * b**3 + 0.8 * a * b * b + 1.2 * a * a * b + 0.6 * a**3
    double = (2.0 / 3.0) * dz * dz * q / (s * s)
    return single, double


@dataclass(frozen=True)
class InclineClosedForm:
    """Closed-form steady profile for a uniform inertial number (see module docstring)."""

    u: NDArray[np.float64]
    gamma_dot: NDArray[np.float64]
    u_surface: float
    u_mean: float


def incline_closed_form(
    z: ArrayLike,
    alpha_deg: float,
    h: float,
    i_flow: float,
    material: Material = GLASS_BEADS,
    *,
    n_eff: float = 1.0,
    pressure: PressureModel = "modified",
) -> InclineClosedForm:
    r"""Velocity, shear rate, surface and mean velocity for a uniform I (SI units).

    .. math::
        C = \frac{I}{d}\sqrt{\frac{\phi g \cos\alpha}{\mathcal N}},\quad
        \dot\gamma = C\sqrt{h+s-z},\quad
        u = \tfrac23 C\,[(h+s)^{3/2} - (h+s-z)^{3/2}],

    .. math::
        u_s = \tfrac23 C\,[(h+s)^{3/2} - s^{3/2}],\quad
        \bar u = \tfrac23 C\left[(h+s)^{3/2} - \frac{2}{5h}\left((h+s)^{5/2}-s^{5/2}\right)\right],

    s = d (modified pressure) or 0 (hydrostatic). For s = 0: u_s = (2/3) C h^{3/2}
    and :math:`\bar u = (3/5) u_s` (Bagnold); the Froude number is then
    :math:`Fr = \bar u/\sqrt{g h\cos\alpha} = \tfrac25 I \sqrt{\phi/\mathcal N}\, h/d`.
    """
    alpha = math.radians(check_alpha(alpha_deg))
    h = check_positive("h", h, "m")
    _check_pressure(pressure)
    s = surface_offset(pressure, material)
    c = float(i_flow) / material.d * math.sqrt(material.phi * material.g * math.cos(alpha) / n_eff)
    zz = np.asarray(z, dtype=float)
    depth = np.clip(h + s - zz, 0.0, None)
    u = (2.0 / 3.0) * c * ((h + s) ** 1.5 - depth**1.5)
    u_s = (2.0 / 3.0) * c * ((h + s) ** 1.5 - s**1.5)
    u_mean = (2.0 / 3.0) * c * ((h + s) ** 1.5 - 0.4 / h * ((h + s) ** 2.5 - s**2.5))
    return InclineClosedForm(u=u, gamma_dot=c * np.sqrt(depth), u_surface=u_s, u_mean=u_mean)


@dataclass(frozen=True)
class InclineResult:
    """Steady inclined-plane solution on a grid (SI units).

    Attributes
    ----------
    alpha_deg, h : float
        Slope (degrees) and thickness (m).
    pressure : str
        "modified" (P = rho g (h - z + d) cos alpha) or "hydrostatic".
    n_eff : float
        Effective number N of the quasi-local inertial number.
    material : Material
    law : FrictionLaw or None
        The law the flowing layer obeys: the bulk law ("arrest" thickness model) or
        the law with its threshold set to mu_d(h) ("threshold"); None if mu_d(h)
        leaves no flowing branch.
    mu_s_h, mu_d_h : float
        Start and stop thresholds at this thickness.
    state : {"static", "flowing", "accelerating"}
        State of a layer that was flowing (the steady-flow solution); equal to
        ``state_from_flow``.
    state_from_rest, state_from_flow : str
        State reached by a layer initially at rest (flows only if tan(alpha) >
        mu_s(h)) and by a layer initially flowing (stops if tan(alpha) <= mu_d(h)).
    z : ndarray
        Heights above the base (m), the user grid.
    P, tau, mu : ndarray
        Pressure (Pa), shear stress (Pa), tau / P (= tan(alpha)).
    u, gamma_dot, I : ndarray or None
        Velocity (m/s), shear rate (1/s), inertial number; zeros when static,
        None when accelerating (no steady state).
    i_flow : float or None
        The uniform inertial number (None when accelerating).
    u_surface, u_mean, flux, froude : float or None
        Surface velocity (m/s), depth-averaged velocity (m/s), flux per unit
        width h u_mean (m^2/s), Fr = u_mean / sqrt(g h cos alpha).
    quadrature : str
        "product" (exact for uniform I) or "trapezoid" (for convergence studies).
    status : {"ok", "no_steady_state"}
    message : str
    threshold : local threshold profile or None
        mu_s(z), mu_d(z) of :mod:`continuum.laws.nonlocal_threshold`; with it mu_s_h, mu_d_h
        are the layer's minima (its start and stop thresholds) and ``i_flow`` the
        largest I in the layer.
    z_interfaces : tuple of float
        Heights (m) where mu_d(z) = tan(alpha) (static/flowing interfaces; with
        ``boundaries="walls"`` also the mid-depth kink h/2); empty without threshold.
    fluidity : FluidityModel or None
        The non-local fluidity model (:mod:`continuum.laws.fluidity`); with it mu_s_h =
        mu_d_h = tan theta_stop(h) and ``i_flow`` is the largest I in the layer.
    fluidity_g : ndarray or None
        The fluidity g = gamma_dot / mu (1/s) on the grid, with ``fluidity``.
    thickness_model : str or None
        "arrest" or "threshold": how the thickness law acted; None without one.
    """

    alpha_deg: float
    h: float
    pressure: str
    n_eff: float
    material: Material
    law: FrictionLaw | None
    mu_s_h: float
    mu_d_h: float
    state: str
    state_from_rest: str
    state_from_flow: str
    z: NDArray[np.float64] = field(repr=False)
    P: NDArray[np.float64] = field(repr=False)
    tau: NDArray[np.float64] = field(repr=False)
    mu: NDArray[np.float64] = field(repr=False)
    u: NDArray[np.float64] | None = field(repr=False)
    gamma_dot: NDArray[np.float64] | None = field(repr=False)
    I: NDArray[np.float64] | None = field(repr=False)  # noqa: E741 - the inertial number
    i_flow: float | None
    u_surface: float | None
    u_mean: float | None
    flux: float | None
    froude: float | None
    quadrature: str
    status: str
    message: str
    threshold: AnyThreshold | None = field(default=None, repr=False)
    z_interfaces: tuple[float, ...] = ()
    fluidity: Any = field(default=None, repr=False)
    fluidity_g: NDArray[np.float64] | None = field(default=None, repr=False)
    thickness_model: str | None = None

    @property
    def bistable(self) -> bool:
        """True where the state depends on history (mu_d(h) < tan(alpha) <= mu_s(h))."""
        return self.state_from_rest != self.state_from_flow

    def columns(self) -> dict[str, NDArray[np.float64]]:
        """Profile columns, SI and dimensionless (z/d, u/sqrt(g d), P/(rho g d))."""
        m = self.material
        cols: dict[str, NDArray[np.float64]] = {
            "z": self.z,
            "z_over_d": self.z / m.d,
            "P": self.P,
            "tau": self.tau,
            "mu": self.mu,
            "P_over_rho_g_d": self.P / (m.rho * m.g * m.d),
        }
        if self.fluidity_g is not None:
            cols["g"] = self.fluidity_g
        if self.u is not None and self.gamma_dot is not None and self.I is not None:
            cols["u"] = self.u
            cols["u_over_sqrt_gd"] = self.u / m.velocity_scale
            cols["gamma_dot"] = self.gamma_dot
            cols["gamma_dot_sqrt_d_over_g"] = self.gamma_dot * math.sqrt(m.d / m.g)
            cols["I"] = self.I
        return cols

    def to_dict(self) -> dict[str, Any]:
        """Scalars for JSON (SI units, plus dimensionless u_surface / sqrt(g d))."""
        vs = self.material.velocity_scale
        law = self.law
        return {
            "alpha_deg": self.alpha_deg,
            "h": self.h,
            "h_over_d": self.h / self.material.d,
            "pressure": self.pressure,
            "n_eff": self.n_eff,
            "material": self.material.as_dict(),
            "law": None if law is None else {"name": type(law).__name__, **vars(law)},
            "mu_s_h": self.mu_s_h,
            "mu_d_h": self.mu_d_h,
            "thickness_model": self.thickness_model,
            "tan_alpha": math.tan(math.radians(self.alpha_deg)),
            "state": self.state,
            "state_from_rest": self.state_from_rest,
            "state_from_flow": self.state_from_flow,
            "bistable": self.bistable,
            "I": self.i_flow,
            "u_surface": self.u_surface,
            "u_mean": self.u_mean,
            "flux": self.flux,
            "froude": self.froude,
            "u_surface_over_sqrt_gd": None if self.u_surface is None else self.u_surface / vs,
            "u_mean_over_sqrt_gd": None if self.u_mean is None else self.u_mean / vs,
            "quadrature": self.quadrature,
            "n_points": int(self.z.size),
            "status": self.status,
            "message": self.message,
            "units": {
                "alpha_deg": "deg",
                "h": "m",
                "u_surface": "m/s",
                "u_mean": "m/s",
                "flux": "m^2/s (per unit width)",
                "I": "1",
                "froude": "1",
            },
        }


# ----------------------------------------------------------------------------- the steps
# solve_incline below is the driver; each function here is one step of it.


def _check_pressure(pressure: str) -> None:
    if pressure not in _PRESSURES:
        msg = f"pressure={pressure!r} is not valid: pressure must be 'modified' or 'hydrostatic'"
        raise ValueError(msg)


def _check_incline_inputs(
    alpha_deg: float,
    h: float,
    n_eff: float,
    pressure: str,
    quadrature: str,
    material: Material,
    z: ArrayLike | None,
    n_points: int,
) -> tuple[float, float, float, NDArray[np.float64]]:
    """Validated (alpha_deg, h, n_eff, user grid z); ValueError names the bad argument."""
    alpha_deg = check_alpha(alpha_deg)
    h = check_positive("h", h, "m")
    n_eff = check_n_eff(n_eff)
    _check_pressure(pressure)
    if quadrature not in _QUADRATURES:
        msg = f"quadrature={quadrature!r} is not valid: use 'product' or 'trapezoid'"
        raise ValueError(msg)
    if not material.g > 0.0:
        msg = f"g={material.g} is out of range: the inclined plane needs g > 0"
        raise ValueError(msg)
    return alpha_deg, h, n_eff, check_grid(z, h, n_points, "h")


def layer_thresholds(
    h: float,
    law: FrictionLaw,
    thickness: AnyThickness | None = None,
    thickness_model: ThicknessModel = "arrest",
) -> tuple[float, float, FrictionLaw | None]:
    """(mu_s(h), mu_d(h), the law a flowing layer obeys) for a layer of thickness h (m).

    ``thickness_model="arrest"``: the bulk law, mu_d(h) and mu_s(h) only decide where
    the layer stops and starts; ``"threshold"``: the law with its threshold (mu_d, or
    mu_s for the Jop law) replaced by mu_d(h), None when mu_d(h) leaves it no flowing
    branch (:func:`continuum.laws.thickness.layer_thresholds_of`). Without a thickness
    law both thresholds are the law's own mu_min.
    """
    return layer_thresholds_of(law, thickness, h, thickness_model)


def _dynamic_state(t: float, mu_d_h: float, law: FrictionLaw | None) -> State:
    """State of a flowing layer at tan(alpha) = t: stops at t <= mu_d(h), runs away at mu_max."""
    if t <= mu_d_h:
        return "static"
    if law is None or t >= law.mu_max:
        return "accelerating"
    return "flowing"


def layer_states(
    t: float, mu_s_h: float, mu_d_h: float, law_h: FrictionLaw | None
) -> tuple[State, State]:
    """(state_from_rest, state_from_flow) of a layer at tan(alpha) = t.

    A flowing layer stops if t <= mu_d(h) and accelerates if t >= mu_max of the
    law at h (or if no law is left); a layer at rest starts only if t > mu_s(h).
    The two differ (bistable layer) for mu_d(h) < t <= mu_s(h).
    """
    from_flow = _dynamic_state(t, mu_d_h, law_h)
    from_rest: State = "static" if t <= mu_s_h else _dynamic_state(t, mu_d_h, law_h)
    return from_rest, from_flow


def incline_states(
    alpha_deg: float,
    h: float,
    law: FrictionLaw,
    thickness: AnyThickness | None = None,
    thickness_model: ThicknessModel = "arrest",
) -> tuple[State, State, float, float, FrictionLaw | None]:
    """(state_from_rest, state_from_flow, mu_s(h), mu_d(h), law at h) for slope and thickness.

    A layer at rest flows only if tan(alpha) > mu_s(h); a flowing layer stops if
    tan(alpha) <= mu_d(h); above the law's mu_max the flow accelerates.
    """
    t = math.tan(math.radians(check_alpha(alpha_deg)))
    h = check_positive("h", h, "m")
    mu_s_h, mu_d_h, law_h = layer_thresholds(h, law, thickness, thickness_model)
    from_rest, from_flow = layer_states(t, mu_s_h, mu_d_h, law_h)
    return from_rest, from_flow, mu_s_h, mu_d_h, law_h


def surface_offset(pressure: PressureModel, material: Material) -> float:
    """The s of P = rho g cos(alpha) (h - z + s): one grain diameter d ("modified") or 0 (m)."""
    return material.d if pressure == "modified" else 0.0


def pressure_profile(
    z: ArrayLike, alpha_deg: float, h: float, material: Material, pressure: PressureModel
) -> NDArray[np.float64]:
    r"""Pressure of a steady uniform layer, :math:`P = \rho g\cos\alpha\,(h - z + s)` (Pa).

    :math:`\rho = \phi\rho_p`; s = d for the "modified" pressure (the weight of one
    grain layer more, Andreotti 2007 "Non-local effects" ii) or 0 ("hydrostatic").
    z (m) from the base; heights above h + s give negative values (not clipped).
    """
    s = surface_offset(pressure, material)
    zz = np.asarray(z, dtype=float)
    return material.rho * material.g * math.cos(math.radians(alpha_deg)) * (h - zz + s)


def shear_stress_profile(
    z: ArrayLike, alpha_deg: float, h: float, material: Material, pressure: PressureModel
) -> NDArray[np.float64]:
    r"""Shear stress of a steady uniform layer, :math:`\tau = \rho g\sin\alpha\,(h - z + s)` (Pa).

    Same s as :func:`pressure_profile`, so tau / P = tan(alpha) at every depth.
    """
    s = surface_offset(pressure, material)
    zz = np.asarray(z, dtype=float)
    return material.rho * material.g * math.sin(math.radians(alpha_deg)) * (h - zz + s)


def integration_grid(z: NDArray[np.float64], h: float) -> NDArray[np.float64]:
    """The user grid plus the base z = 0 and the surface z = h (m), sorted, no duplicates."""
    return np.union1d(z, [0.0, h])


def inertial_number_from_law(mu: ArrayLike, law: FrictionLaw) -> NDArray[np.float64]:
    r"""The inertial number where the friction is mu: :math:`I = \mu^{-1}(\mu)` (dimensionless)."""
    return np.asarray(law.inverse(mu), dtype=float)


def _rate_scale(material: Material, n_eff: float) -> float:
    # 1 / (d sqrt(N rho_p)), so that gamma_dot = I sqrt(P) * scale (1/s for P in Pa)
    return 1.0 / (material.d * math.sqrt(n_eff * material.rho_p))


def shear_rate(
    i: NDArray[np.float64], p: NDArray[np.float64], material: Material, n_eff: float
) -> NDArray[np.float64]:
    r"""Shear rate of the quasi-local inertial number (1/s).

    .. math:: \dot\gamma = \frac{I}{d}\sqrt{\frac{P}{\mathcal N \rho_p}}

    the inverse of :math:`I = \dot\gamma d\sqrt{\mathcal N\rho_p/P}` (Andreotti 2007),
    with P in Pa, d in m and rho_p in kg/m^3.
    """
    return i * np.sqrt(p) * _rate_scale(material, n_eff)


def velocity_profile(
    z: NDArray[np.float64],
    p: NDArray[np.float64],
    i: NDArray[np.float64],
    material: Material,
    n_eff: float,
    quadrature: Literal["product", "trapezoid"] = "product",
    i_cell_mean: NDArray[np.float64] | None = None,
) -> tuple[NDArray[np.float64], float]:
    r"""Velocity :math:`u(z) = \int_0^z \dot\gamma\,dz'` (m/s) and its depth average.

    z (m) runs from the no-slip base z[0] = 0 to the surface z[-1] = h; p (Pa, >= 0)
    and i are the pressure and the inertial number at the nodes, and
    :math:`\dot\gamma` is :func:`shear_rate`. Returns (u at the nodes,
    :math:`\bar u = h^{-1}\int_0^h u\,dz`).

    "product": on each cell the mean I times the exact integrals of sqrt(P) for P
    linear in z (:func:`sqrt_linear_cell_integrals`), for u and for its mean;
    exact when I is uniform, second order otherwise. "trapezoid": the plain rule
    on gamma_dot and on u (first order at a hydrostatic surface, where
    gamma_dot ~ sqrt(h - z)). ``i_cell_mean`` (one value per cell) replaces the
    product rule's cell mean of I, (I_k + I_k+1) / 2, e.g. by a Gauss mean when I
    varies inside a cell faster than its nodes show.
    """
    dz = np.diff(z)
    depth = float(z[-1] - z[0])
    if quadrature == "product":
        single, double = sqrt_linear_cell_integrals(p, dz)
        i_mean = 0.5 * (i[:-1] + i[1:]) if i_cell_mean is None else i_cell_mean
        i_cell = i_mean * _rate_scale(material, n_eff)
        u = np.concatenate(([0.0], np.cumsum(i_cell * single)))
        return u, float(np.sum(u[:-1] * dz + i_cell * double)) / depth
    gdot = shear_rate(i, p, material, n_eff)
    u = np.concatenate(([0.0], np.cumsum(0.5 * dz * (gdot[:-1] + gdot[1:]))))
    return u, float(np.sum(0.5 * dz * (u[:-1] + u[1:]))) / depth


def froude_number(u_mean: float, h: float, alpha_deg: float, material: Material) -> float:
    r"""Froude number :math:`Fr = \bar u/\sqrt{g h\cos\alpha}` (u_mean in m/s, h in m)."""
    return u_mean / math.sqrt(material.g * h * math.cos(math.radians(alpha_deg)))


def _accelerating_result(common: dict[str, Any], t: float) -> InclineResult:
    """No steady state: tan(alpha) at or above the law's maximum friction."""
    law_h = common["law"]
    mu_max = "none" if law_h is None else f"{law_h.mu_max:.6g}"
    return InclineResult(
        **common,
        u=None,
        gamma_dot=None,
        I=None,
        i_flow=None,
        u_surface=None,
        u_mean=None,
        flux=None,
        froude=None,
        status="no_steady_state",
        message=(
            f"tan(alpha)={t:.6g} is at or above the law's maximum friction "
            f"mu_max={mu_max} at h={common['h']:.6g} m: no dense steady flow (accelerating)"
        ),
    )


def _static_result(common: dict[str, Any], t: float) -> InclineResult:
    """A layer at rest whatever its history: zero velocity, shear rate and I."""
    zero = np.zeros_like(common["z"])
    return InclineResult(
        **common,
        u=zero,
        gamma_dot=zero.copy(),
        I=zero.copy(),
        i_flow=0.0,
        u_surface=0.0,
        u_mean=0.0,
        flux=0.0,
        froude=0.0,
        status="ok",
        message=(
            f"tan(alpha)={t:.6g} <= mu_d(h)={common['mu_d_h']:.6g}: the layer is at rest "
            "whatever its history"
        ),
    )


def _flowing_result(
    common: dict[str, Any],
    profiles: tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]],
    i_flow: float,
    u_surface: float,
    u_mean: float,
) -> InclineResult:
    """The steady flow: profiles (u, gamma_dot, I) on the user grid and the observables."""
    h = common["h"]
    u, gamma_dot, i = profiles
    bistable = common["state_from_rest"] != common["state_from_flow"]
    return InclineResult(
        **common,
        u=u,
        gamma_dot=gamma_dot,
        I=i,
        i_flow=i_flow,
        u_surface=u_surface,
        u_mean=u_mean,
        flux=u_mean * h,
        froude=froude_number(u_mean, h, common["alpha_deg"], common["material"]),
        status="ok",
        message=(
            f"steady flow, uniform I={i_flow:.6g}"
            + (
                "; a layer at rest would stay at rest "
                f"(tan(alpha) <= mu_s(h)={common['mu_s_h']:.6g})"
                if bistable
                else ""
            )
        ),
    )


# ----------------------------------------------------------------------------- the driver


def solve_incline(
    alpha_deg: float,
    h: float,
    law: FrictionLaw,
    material: Material = GLASS_BEADS,
    *,
    thickness: AnyThickness | None = None,
    n_eff: float = 1.0,
    pressure: PressureModel = "modified",
    z: ArrayLike | None = None,
    n_points: int = 201,
    quadrature: Literal["product", "trapezoid"] = "product",
    threshold: AnyThreshold | None = None,
    fluidity: Any = None,
    thickness_model: ThicknessModel = "arrest",
) -> InclineResult:
    """Steady uniform flow of a layer of thickness h on a slope alpha_deg.

    Check the inputs; find the thresholds mu_s(h), mu_d(h) and the state of the
    layer; build the pressure and stress profiles; if the layer flows, take I(z)
    from the law, integrate the shear rate into u(z) and compute the observables.

    Parameters
    ----------
    alpha_deg : float
        Slope (degrees), in (0, 90).
    h : float
        Layer thickness (m), > 0.
    law : FrictionLaw
        mu(I) law of the flowing grains (with ``thickness_model="threshold"`` its
        threshold is replaced by mu_d(h) of ``thickness``).
    material : Material
        Grains and gravity (SI); needs g > 0.
    thickness : thickness law or None
        mu_s(h), mu_d(h); None keeps the law's threshold at every h (no hysteresis).
    n_eff : float
        Effective number N >= 1 of the quasi-local inertial number.
    pressure : {"modified", "hydrostatic"}
        P = rho g (h - z + d) cos(alpha) (seed) or rho g (h - z) cos(alpha) (Bagnold).
    z : array_like or None
        Output heights (m), strictly increasing in [0, h]; default ``n_points``
        uniform points. The integration also uses z = 0 and z = h, so u_surface and
        u_mean do not depend on the grid.
    n_points : int
        Number of default grid points (>= 2).
    quadrature : {"product", "trapezoid"}
        Cell rule for u = int gamma_dot dz: "product" integrates sqrt(P) exactly
        (exact for the uniform I of the incline); "trapezoid" is the plain rule,
        kept to show the convergence the product rule avoids.
    threshold : local threshold profile or None
        mu_s(z), mu_d(z) = kappa mu_s(z) inside the layer
        (:mod:`continuum.laws.nonlocal_threshold`), instead of one threshold for the whole
        layer; exclusive with ``thickness``. The layer flows where
        tan(alpha) > mu_d(z), with I(z) from the law at the local threshold, and
        stops when no depth can flow. The static/flowing interfaces are added to
        the integration grid; with a varying I(z) u_surface and u_mean then
        depend on the grid (second order, docs/continuum.md).
    fluidity : FluidityModel or None
        The non-local fluidity model (:mod:`continuum.laws.fluidity`,
        :mod:`continuum.flows.incline_fluidity`) instead of a threshold; exclusive with
        ``thickness`` and ``threshold``. g(z) is solved on the grid (second order).
    thickness_model : {"arrest", "threshold"}
        How ``thickness`` acts. "arrest" (default): mu_d(h) and mu_s(h) decide where
        the layer stops and starts, and a flowing layer obeys the bulk law, so Fr stays
        finite down to h_stop (the Forterre–Pouliquen flow rule). "threshold": the
        law's threshold is replaced by mu_d(h) in the whole layer (Fr -> 0 at h_stop).

    Returns
    -------
    InclineResult

    Raises
    ------
    ValueError
        Bad input (the message names the parameter and its range).
    """
    alpha_deg, h, n_eff, zu = _check_incline_inputs(
        alpha_deg, h, n_eff, pressure, quadrature, material, z, n_points
    )
    thickness_model = check_thickness_model(thickness_model)
    if fluidity is not None:
        if thickness is not None or threshold is not None:
            msg = "fluidity excludes thickness and threshold: give one thickness model"
            raise ValueError(msg)
        from continuum.flows.incline_fluidity import solve_incline_fluidity

        return solve_incline_fluidity(
            alpha_deg, h, law, material, fluidity, n_eff, pressure, zu, quadrature
        )
    if threshold is not None:
        if thickness is not None:
            msg = "thickness and threshold are exclusive: give one threshold model"
            raise ValueError(msg)
        return _solve_with_threshold(
            alpha_deg, h, law, material, threshold, n_eff, pressure, zu, quadrature
        )
    states = incline_states(alpha_deg, h, law, thickness, thickness_model)
    from_flow = states[1]
    t = math.tan(math.radians(alpha_deg))  # = tau / P at every depth
    common = _common_fields(alpha_deg, h, material, pressure, n_eff, states, zu, quadrature)
    common["thickness_model"] = None if thickness is None else thickness_model
    if from_flow == "accelerating":
        return _accelerating_result(common, t)
    if from_flow == "static":
        return _static_result(common, t)

    law_h = common["law"]
    assert law_h is not None  # flowing implies a flowing branch
    zi = integration_grid(zu, h)
    p = np.clip(pressure_profile(zi, alpha_deg, h, material, pressure), 0.0, None)  # >= 0
    i_nodes = inertial_number_from_law(np.full(zi.shape, t), law_h)
    u, u_mean = velocity_profile(zi, p, i_nodes, material, n_eff, quadrature)
    gdot = shear_rate(i_nodes, p, material, n_eff)
    on_user = np.searchsorted(zi, zu)
    profiles = (u[on_user], gdot[on_user], i_nodes[on_user])
    return _flowing_result(common, profiles, float(i_nodes[0]), float(u[-1]), u_mean)


# Gauss-Legendre nodes and weights on [0, 1] for the cell means of I(z).
_GL_X, _GL_W = np.polynomial.legendre.leggauss(4)
_GL_X, _GL_W = 0.5 * (_GL_X + 1.0), 0.5 * _GL_W


def threshold_states(
    alpha_deg: float, h: float, law: FrictionLaw, threshold: AnyThreshold
) -> tuple[State, State, float, float, FrictionLaw | None]:
    """(state_from_rest, state_from_flow, min mu_s, min mu_d, law at the weakest depth).

    A flowing layer stops when no depth can flow, tan(alpha) <= min_z mu_d(z); a
    layer at rest starts when tan(alpha) > min_z mu_s(z); it accelerates when
    tan(alpha) reaches mu_max of the law at its weakest depth
    (continuum.laws.nonlocal_threshold, "Arrest and start criteria").
    """
    t = math.tan(math.radians(check_alpha(alpha_deg)))
    h = check_positive("h", h, "m")
    mu_d_h = threshold.layer_mu_d(h)
    mu_s_h = threshold.layer_mu_s(h)
    try:
        law_h: FrictionLaw | None = law.with_threshold(mu_d_h)
    except ValueError:
        law_h = None
    from_rest, from_flow = layer_states(t, mu_s_h, mu_d_h, law_h)
    return from_rest, from_flow, mu_s_h, mu_d_h, law_h


def _cell_mean_inertial_number(
    zi: NDArray[np.float64], h: float, t: float, law: FrictionLaw, threshold: AnyThreshold
) -> NDArray[np.float64]:
    """Mean of I(z) over each cell of zi by 4-point Gauss-Legendre (dimensionless).

    The interfaces are nodes of zi, so I(z) is smooth inside every cell; the Gauss
    mean sees a threshold that decays within a cell, which the nodes alone miss.
    """
    pts = zi[:-1, None] + np.diff(zi)[:, None] * _GL_X[None, :]
    i_pts = local_inertial_number(law, t, threshold.mu_d(pts, h))
    return np.asarray(i_pts @ _GL_W, dtype=float)


def _common_fields(
    alpha_deg: float,
    h: float,
    material: Material,
    pressure: PressureModel,
    n_eff: float,
    states: tuple,
    zu: NDArray[np.float64],
    quadrature: Literal["product", "trapezoid"],
) -> dict:
    """The InclineResult fields every state shares: the inputs, the states (from rest, from
    flow, mu_s(h), mu_d(h), the law at h) and P, tau and mu = tan(alpha) on the grid zu."""
    from_rest, from_flow, mu_s_h, mu_d_h, law_h = states
    return {
        "alpha_deg": alpha_deg,
        "h": h,
        "pressure": pressure,
        "n_eff": n_eff,
        "material": material,
        "law": law_h,
        "mu_s_h": mu_s_h,
        "mu_d_h": mu_d_h,
        "state": from_flow,
        "state_from_rest": from_rest,
        "state_from_flow": from_flow,
        "z": zu,
        "P": pressure_profile(zu, alpha_deg, h, material, pressure),
        "tau": shear_stress_profile(zu, alpha_deg, h, material, pressure),
        # tau / P = tan(alpha) at every depth; also the limit at a hydrostatic surface
        "mu": np.full(zu.shape, math.tan(math.radians(alpha_deg))),
        "quadrature": quadrature,
    }


def _solve_with_threshold(
    alpha_deg: float,
    h: float,
    law: FrictionLaw,
    material: Material,
    threshold: AnyThreshold,
    n_eff: float,
    pressure: PressureModel,
    zu: NDArray[np.float64],
    quadrature: Literal["product", "trapezoid"],
) -> InclineResult:
    """solve_incline with a local threshold profile mu_d(z) (continuum.laws.nonlocal_threshold)."""
    states = threshold_states(alpha_deg, h, law, threshold)
    from_flow = states[1]
    t = math.tan(math.radians(alpha_deg))
    faces = threshold.interfaces(h, t)
    common = {
        **_common_fields(alpha_deg, h, material, pressure, n_eff, states, zu, quadrature),
        "threshold": threshold,
        "z_interfaces": tuple(float(x) for x in faces),
    }
    if from_flow == "accelerating":
        return _accelerating_result(common, t)
    if from_flow == "static":
        return _static_result(common, t)
    zi = np.union1d(integration_grid(zu, h), faces)
    p = np.clip(pressure_profile(zi, alpha_deg, h, material, pressure), 0.0, None)
    i_nodes = local_inertial_number(law, t, threshold.mu_d(zi, h))
    i_mean = _cell_mean_inertial_number(zi, h, t, law, threshold)
    u, u_mean = velocity_profile(zi, p, i_nodes, material, n_eff, quadrature, i_mean)
    gdot = shear_rate(i_nodes, p, material, n_eff)
    on_user = np.searchsorted(zi, zu)
    i_max = float(np.max(i_nodes))
    res = _flowing_result(
        common, (u[on_user], gdot[on_user], i_nodes[on_user]), i_max, float(u[-1]), u_mean
    )
    static = ", ".join(f"{x:.6g}" for x in faces) or "none"
    return replace(
        res,
        message=(
            f"steady flow with a local threshold: static where mu_d(z) >= tan(alpha)="
            f"{t:.6g}, interfaces z = {static} m; largest I={i_max:.6g}"
        ),
    )


@dataclass(frozen=True)
class ThresholdCurves:
    """h_start(alpha) and h_stop(alpha) in metres (0: every layer flows; inf: none does)."""

    alpha_deg: NDArray[np.float64]
    h_start: NDArray[np.float64]
    h_stop: NDArray[np.float64]
    d: float

    def to_dict(self) -> dict[str, Any]:
        def clean(a: NDArray[np.float64]) -> list[float | None]:
            return [float(x) if math.isfinite(x) else None for x in a]

        return {
            "alpha_deg": self.alpha_deg.tolist(),
            "h_start": clean(self.h_start),
            "h_stop": clean(self.h_stop),
            "h_start_over_d": clean(self.h_start / self.d),
            "h_stop_over_d": clean(self.h_stop / self.d),
        }


def threshold_curves(
    alpha_deg: ArrayLike,
    law: FrictionLaw,
    thickness: AnyThickness | None,
    material: Material = GLASS_BEADS,
) -> ThresholdCurves:
    """h_start(alpha) (from mu_s(h)) and h_stop(alpha) (from mu_d(h)) at each slope."""
    a = np.atleast_1d(np.asarray(alpha_deg, dtype=float))
    th = bind_thickness(thickness, law)
    return ThresholdCurves(alpha_deg=a, h_start=th.h_start(a), h_stop=th.h_stop(a), d=material.d)


@dataclass(frozen=True)
class FlowRule:
    """Froude number against h / h_stop(alpha) over slopes and thicknesses.

    Arrays have shape (n_alpha, n_h); froude is 0 where the layer is static and
    NaN-free: accelerating points are flagged in ``state`` and carry froude = inf.
    """

    alpha_deg: NDArray[np.float64]
    h: NDArray[np.float64]
    h_stop: NDArray[np.float64]
    h_over_h_stop: NDArray[np.float64]
    froude: NDArray[np.float64]
    i_flow: NDArray[np.float64]
    state: NDArray[np.str_]
    pressure: str
    n_eff: float

    def beta(self) -> float:
        """Least-squares slope of Fr = beta h / h_stop through flowing points."""
        ok = self.state == "flowing"
        x, y = self.h_over_h_stop[ok], self.froude[ok]
        if x.size == 0:
            msg = "no flowing point in the flow rule"
            raise ValueError(msg)
        return float(np.dot(x, y) / np.dot(x, x))


def flow_rule(
    alpha_deg: ArrayLike,
    h: ArrayLike,
    law: FrictionLaw,
    thickness: AnyThickness | None,
    material: Material = GLASS_BEADS,
    *,
    n_eff: float = 1.0,
    pressure: PressureModel = "modified",
    threshold: AnyThreshold | None = None,
    n_points: int = 401,
    fluidity: Any = None,
    thickness_model: ThicknessModel = "arrest",
) -> FlowRule:
    """Fr = u_mean / sqrt(g h cos alpha) for every (alpha, h) pair (Pouliquen 1999 flow rule).

    ``h`` is either a 1D array of thicknesses (m) shared by all slopes or an
    array of shape (n_alpha, n_h). With a local ``threshold`` profile
    (``thickness`` must then be None) h_stop is the profile's and each layer is
    integrated on ``n_points`` uniform points plus its interfaces; without it the
    uniform I makes two points exact. With a ``fluidity`` model (thickness and threshold
    None) h_stop is the model's cAd/sqrt(tan alpha - mu_s) and each layer is solved on
    ``n_points`` uniform points. ``thickness_model`` is that of :func:`solve_incline`.
    """
    a = np.atleast_1d(np.asarray(alpha_deg, dtype=float))
    hh = np.asarray(h, dtype=float)
    hh = np.broadcast_to(hh, (a.size, hh.shape[-1])) if hh.ndim <= 1 else hh
    if hh.shape[0] != a.size:
        msg = f"h has shape {hh.shape}; expected (n_h,) or ({a.size}, n_h)"
        raise ValueError(msg)
    if threshold is not None and thickness is not None:
        msg = "thickness and threshold are exclusive: give one threshold model"
        raise ValueError(msg)
    if fluidity is not None and (threshold is not None or thickness is not None):
        msg = "fluidity excludes thickness and threshold: give one thickness model"
        raise ValueError(msg)
    th = bind_thickness(thickness, law)
    if fluidity is not None:
        hs_a = fluidity.h_stop(a, law.mu_min, material.d)
    else:
        hs_a = th.h_stop(a) if threshold is None else threshold.h_stop(a)
    resolved = threshold is not None or fluidity is not None
    hs = np.broadcast_to(hs_a[:, None], hh.shape)
    fr = np.zeros(hh.shape)
    i_fl = np.zeros(hh.shape)
    state = np.empty(hh.shape, dtype="<U12")
    for i, alpha in enumerate(a):
        for j, hij in enumerate(hh[i]):
            r = solve_incline(
                float(alpha),
                float(hij),
                law,
                material,
                thickness=None if resolved else th,
                n_eff=n_eff,
                pressure=pressure,
                z=None if resolved else [0.0, float(hij)],
                n_points=n_points,
                threshold=threshold,
                fluidity=fluidity,
                thickness_model=thickness_model,
            )
            state[i, j] = r.state
            fr[i, j] = np.inf if r.froude is None else r.froude
            i_fl[i, j] = np.inf if r.i_flow is None else r.i_flow
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(hs > 0, hh / np.where(hs > 0, hs, 1.0), np.inf)
    ratio = np.where(np.isinf(hs), 0.0, ratio)
    return FlowRule(
        alpha_deg=a,
        h=np.array(hh),
        h_stop=np.array(hs),
        h_over_h_stop=ratio,
        froude=fr,
        i_flow=i_fl,
        state=state,
        pressure=pressure,
        n_eff=n_eff,
    )
