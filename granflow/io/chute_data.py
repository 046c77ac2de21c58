r"""Steady chute-flow profiles from discrete-element (LAMMPS) runs, and the continuum model.

The files ``tests/data/lammps/profile_theta*.csv`` (see their README) hold depth
profiles of a 3D soft-sphere chute flow: heights in mean diameters d, velocity
in sqrt(g d), stresses in units with rho_p = 6/pi (m = 1 for d = 1). The
continuum model runs in those units directly: Material(d=1, rho_p=6/pi,
phi=<bulk phi>, g=1).

:func:`compare_chute` gives two comparisons:

* prediction: the law's uniform I at tan(alpha), the solver's profile on the
  DEM heights, shifted by the DEM velocity in the lowest bin (the model has no
  base slip);
* fit: u(z) = u_slip + I * S(z), where S is the model profile for I = 1 (the
  closed form, exact for uniform I), fitted by linear least squares over the
  bins inside the layer. The fitted I is compared with the DEM's own stress-based
  I = gamma_dot d / sqrt(P / rho_p).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from continuum.flows.incline import PressureModel, incline_closed_form, solve_incline
from continuum.laws.rheology import FrictionLaw
from continuum.material import Material


@dataclass(frozen=True)
class ChuteProfile:
    """A steady DEM chute profile (lengths in d, velocities in sqrt(g d)).

    Attributes
    ----------
    alpha_deg : float
        Slope (degrees).
    h : float
        Flow thickness above the base (d).
    zeta, u, phi, mu, i : ndarray
        Height above the base, velocity, packing fraction, tau/P and the
        stress-based inertial number (NaN where the DEM did not compute it).
    gamma_dot : ndarray
        Shear rate in sqrt(g/d) (NaN where not computed).
    source : str
    """

    alpha_deg: float
    h: float
    zeta: NDArray[np.float64] = field(repr=False)
    u: NDArray[np.float64] = field(repr=False)
    phi: NDArray[np.float64] = field(repr=False)
    mu: NDArray[np.float64] = field(repr=False)
    i: NDArray[np.float64] = field(repr=False)
    gamma_dot: NDArray[np.float64] = field(repr=False)
    source: str = ""

    def surface_shear_ratio(self, z_ref: float = 5.0) -> tuple[float, float, float]:
        """Shear rate in the highest bin where the DEM computed it over that at z_ref.

        Returns (z_top, dem_ratio, ratio_modified, ratio_hydrostatic) with the model
        ratios sqrt((h + s - z_top) / (h + s - z_ref)) of the uniform-I profile.
        """
        ok = np.isfinite(self.gamma_dot)
        z, g = self.zeta[ok], self.gamma_dot[ok]
        k_top, k_ref = int(np.argmax(z)), int(np.argmin(np.abs(z - z_ref)))
        dem = float(g[k_top] / g[k_ref])

        def model(s: float) -> float:
            return math.sqrt(max(self.h + s - z[k_top], 0.0) / (self.h + s - z[k_ref]))

        return float(z[k_top]), dem, model(1.0), model(0.0)

    def bulk(self, margin_base: float = 3.0, margin_top: float = 2.0) -> NDArray[np.bool_]:
        """Bins away from the layered base and the dilute surface."""
        return (self.zeta > margin_base) & (self.zeta < self.h - margin_top)


def load_chute_profile(path: str | Path) -> ChuteProfile:
    """Read a LAMMPS profile CSV: slope and thickness from its '#' header, then the columns."""
    p = Path(path)
    header = [ln for ln in p.read_text().splitlines() if ln.startswith("#")]
    text = "\n".join(header)
    m_a = re.search(r"theta\s*=\s*([0-9.]+)\s*deg", text)
    m_h = re.search(r"flow thickness h\s*=.*?=\s*([0-9.]+)\s*d", text)
    if m_a is None or m_h is None:
        msg = f"{p}: header must give 'theta=<deg> deg' and 'flow thickness h = ... = <h> d'"
        raise ValueError(msg)
    data = np.genfromtxt(p, delimiter=",", names=True, skip_header=len(header))
    need = ("zeta_from_base", "u_over_sqrt_gd", "phi", "mu_stress", "I_stress", "gammadot")
    missing = [c for c in need if c not in (data.dtype.names or ())]
    if missing:
        msg = f"{p}: missing columns {missing}"
        raise ValueError(msg)
    return ChuteProfile(
        alpha_deg=float(m_a.group(1)),
        h=float(m_h.group(1)),
        zeta=np.asarray(data["zeta_from_base"], dtype=float),
        u=np.asarray(data["u_over_sqrt_gd"], dtype=float),
        phi=np.asarray(data["phi"], dtype=float),
        mu=np.asarray(data["mu_stress"], dtype=float),
        i=np.asarray(data["I_stress"], dtype=float),
        gamma_dot=np.asarray(data["gammadot"], dtype=float),
        source=str(p),
    )


@dataclass(frozen=True)
class ChuteComparison:
    """Continuum model against a DEM chute profile (lengths in d, velocities in sqrt(g d))."""

    profile: ChuteProfile
    pressure: str
    n_eff: float
    phi_bulk: float
    zeta: NDArray[np.float64] = field(repr=False)
    u_dem: NDArray[np.float64] = field(repr=False)
    i_dem: float
    mu_dem: float
    i_law: float | None
    u_law: NDArray[np.float64] | None = field(repr=False)
    rms_law: float | None
    i_fit: float
    slip_fit: float
    u_fit: NDArray[np.float64] = field(repr=False)
    rms_fit: float
    state_law: str

    def to_dict(self) -> dict[str, object]:
        return {
            "source": self.profile.source,
            "alpha_deg": self.profile.alpha_deg,
            "h_over_d": self.profile.h,
            "pressure": self.pressure,
            "n_eff": self.n_eff,
            "phi_bulk": self.phi_bulk,
            "I_dem_median_bulk": self.i_dem,
            "mu_dem_mean_bulk": self.mu_dem,
            "I_law": self.i_law,
            "state_law": self.state_law,
            "rms_law": self.rms_law,
            "I_fit": self.i_fit,
            "slip_fit": self.slip_fit,
            "rms_fit": self.rms_fit,
            "u_surface_dem": float(self.u_dem[-1]),
            "u_surface_fit": float(self.u_fit[-1]),
            "u_surface_law": None if self.u_law is None else float(self.u_law[-1]),
        }


def compare_chute(
    profile: ChuteProfile,
    law: FrictionLaw,
    *,
    pressure: PressureModel = "modified",
    n_eff: float = 1.0,
) -> ChuteComparison:
    """Predict (law) and fit (I, slip) the DEM profile with the steady incline model."""
    bulk = profile.bulk()
    inside = (profile.zeta > 0.0) & (profile.zeta < profile.h)
    phi_bulk = float(np.mean(profile.phi[bulk]))
    mat = Material(d=1.0, rho_p=6.0 / math.pi, phi=phi_bulk, g=1.0)
    z = profile.zeta[inside]
    u_dem = profile.u[inside]
    i_bulk = profile.i[bulk]
    i_dem = float(np.median(i_bulk[np.isfinite(i_bulk)]))
    mu_dem = float(np.mean(profile.mu[bulk]))

    r = solve_incline(profile.alpha_deg, profile.h, law, mat, pressure=pressure, n_eff=n_eff, z=z)
    if r.u is not None and r.i_flow is not None:
        u_law = u_dem[0] + (r.u - r.u[0])
        rms_law: float | None = float(np.sqrt(np.mean((u_law - u_dem) ** 2)))
    else:
        u_law, rms_law = None, None

    shape = incline_closed_form(
        z, profile.alpha_deg, profile.h, 1.0, mat, n_eff=n_eff, pressure=pressure
    ).u
    a = np.column_stack([np.ones_like(z), shape])
    (slip, i_fit), *_ = np.linalg.lstsq(a, u_dem, rcond=None)
    u_fit = slip + i_fit * shape
    rms_fit = float(np.sqrt(np.mean((u_fit - u_dem) ** 2)))
    return ChuteComparison(
        profile=profile,
        pressure=pressure,
        n_eff=n_eff,
        phi_bulk=phi_bulk,
        zeta=z,
        u_dem=u_dem,
        i_dem=i_dem,
        mu_dem=mu_dem,
        i_law=r.i_flow,
        u_law=u_law,
        rms_law=rms_law,
        i_fit=float(i_fit),
        slip_fit=float(slip),
        u_fit=u_fit,
        rms_fit=rms_fit,
        state_law=r.state,
    )


# ------------------------------------------------------- local threshold (issue 14)


@dataclass(frozen=True)
class ThresholdComparison:
    """The steady model with a uniform or a local threshold against a DEM profile.

    The model profile is shifted by the DEM velocity of the lowest bin (no base slip in
    the model). ``shape_rms`` is the rms difference of the normalised profiles
    (u - u_0) / (u_s - u_0) over the bins inside the layer (dimensionless); u_s is the
    top bin inside the layer (sqrt(g d)); ``z_static`` the top of a static base (d, 0 if
    none).
    """

    alpha_deg: float
    state: str
    u_surface_dem: float
    u_surface_model: float
    shape_rms: float
    mean_over_surface_dem: float
    mean_over_surface_model: float
    z_static: float


def _dem_grid(profile: ChuteProfile) -> tuple[Material, NDArray[np.float64], NDArray[np.float64]]:
    inside = (profile.zeta > 0.0) & (profile.zeta < profile.h)
    mat = Material(
        d=1.0, rho_p=6.0 / math.pi, phi=float(np.mean(profile.phi[profile.bulk()])), g=1.0
    )
    return mat, profile.zeta[inside], profile.u[inside]


def _normalised(u: NDArray[np.float64]) -> NDArray[np.float64]:
    return (u - u[0]) / (u[-1] - u[0])


def compare_chute_threshold(
    profile: ChuteProfile,
    law: FrictionLaw,
    threshold: Any = None,
    *,
    pressure: PressureModel = "modified",
    fluidity: Any = None,
    thickness: Any = None,
    thickness_model: str = "arrest",
) -> ThresholdComparison:
    """The law with a uniform (``threshold=None``) or local threshold profile
    (continuum.laws.nonlocal_threshold, lengths in d) on the DEM heights, or with the
    non-local ``fluidity`` model (continuum.laws.fluidity), solved on 801 uniform points
    and interpolated (linearly) onto the DEM heights, or with a thickness law
    (``thickness``, lengths in d) acting as ``thickness_model`` ("arrest" or "threshold",
    continuum.laws.thickness.layer_thresholds_of)."""
    mat, z, u_dem = _dem_grid(profile)
    if fluidity is not None:
        rf = solve_incline(profile.alpha_deg, profile.h, law, mat, pressure=pressure,
                           n_points=801, fluidity=fluidity)  # fmt: skip
        u_on = None if rf.u is None else np.interp(z, rf.z, rf.u)
        r = replace(rf, u=u_on, z=z)
    else:
        r = solve_incline(profile.alpha_deg, profile.h, law, mat, pressure=pressure, z=z,
                          threshold=threshold, thickness=thickness,
                          thickness_model=thickness_model)  # fmt: skip
    shape_dem = _normalised(u_dem)
    if r.u is None or not np.any(r.u > 0.0):
        u_model = np.full_like(u_dem, u_dem[0])
        shape_rms, mean_model = float(np.sqrt(np.mean(shape_dem**2))), float("nan")
    else:
        u_model = u_dem[0] + (r.u - r.u[0])
        shape_rms = float(np.sqrt(np.mean((_normalised(u_model) - shape_dem) ** 2)))
        mean_model = float(np.mean(u_model) / u_model[-1])
    z_int = getattr(r, "z_interfaces", None)
    z_static = float(z_int[0]) if z_int is not None and len(z_int) else 0.0
    return ThresholdComparison(
        alpha_deg=profile.alpha_deg,
        state=r.state,
        u_surface_dem=float(u_dem[-1]),
        u_surface_model=float(u_model[-1]),
        shape_rms=shape_rms,
        mean_over_surface_dem=float(np.mean(u_dem) / u_dem[-1]),
        mean_over_surface_model=mean_model,
        z_static=z_static,
    )


def dem_shape_spread(a: ChuteProfile, b: ChuteProfile, n: int = 50) -> float:
    """rms difference of two DEM profiles' normalised shapes against zeta/h, on n points
    of [0.05, 0.95] (the DEM's own change of shape between two runs)."""
    x = np.linspace(0.05, 0.95, n)
    s = []
    for p in (a, b):
        _, z, u = _dem_grid(p)
        s.append(np.interp(x, z / p.h, _normalised(u)))
    return float(np.sqrt(np.mean((s[0] - s[1]) ** 2)))


@dataclass(frozen=True)
class ChuteDEM:
    """The inputs every comparison of docs/continuum.md with the LAMMPS chutes starts from.

    ``law`` the seed's eq. (6) fitted to the DEM's bulk (I, mu) bins; ``profiles`` the
    chute profiles by angle (deg); ``stop_curve`` the Forterre–Pouliquen curve derived
    from the law (tan theta_1 = mu_d, tan theta_2 = mu_d + dmu, L in d); ``shape_spread``
    the DEM's own change of normalised shape between its two runs (:func:`dem_shape_spread`).
    """

    law: FrictionLaw
    profiles: dict[int, ChuteProfile]
    stop_curve: Any
    shape_spread: float


GLASS_BEADS_L_OVER_D = 0.825 / 0.5
"""The glass beads' Forterre–Pouliquen length L = 0.825 mm over d = 0.5 mm."""


def load_chute_dem(
    bulk_csv: str | Path,
    profile_dir: str | Path,
    angles: tuple[int, int] = (21, 25),
    l_over_d: float = GLASS_BEADS_L_OVER_D,
) -> ChuteDEM:
    """:class:`ChuteDEM` from the bulk (I, mu) CSV and ``profile_theta{angle}.csv`` files."""
    from continuum.laws.fitting import fit_law
    from continuum.laws.thickness import ForterrePouliquen
    from granflow.io.friction_data import load_friction_data

    bulk = load_friction_data(bulk_csv)
    law = fit_law(bulk.i, bulk.mu, bulk.sigma, law="exponential").law
    folder = Path(profile_dir)
    profiles = {a: load_chute_profile(folder / f"profile_theta{a}.csv") for a in angles}
    fp = ForterrePouliquen(
        math.degrees(math.atan(law.mu_min)), math.degrees(math.atan(law.mu_max)), l_over_d
    )
    spread = dem_shape_spread(profiles[angles[0]], profiles[angles[1]])
    return ChuteDEM(law, profiles, fp, spread)


def surface_velocity_error(profile: ChuteProfile, law: FrictionLaw) -> float:
    """Relative uncertainty of the law's predicted u_s from the DEM's bulk mu scatter.

    The standard error of the mean bulk mu, sigma_mu / sqrt(n), moves the law's uniform
    I by sigma_mu / (sqrt(n) dmu/dI) at I(tan alpha), and u_s ~ I: the relative error
    of u_s is that shift over I (dimensionless).
    """
    bulk = profile.bulk()
    mu = profile.mu[bulk]
    se = float(np.std(mu, ddof=1) / math.sqrt(mu.size))
    i = float(law.inverse(math.tan(math.radians(profile.alpha_deg))))
    return se / (float(law.dmu_di(i)) * i)


def fit_fluidity_amplitude_dem(
    profiles: list[ChuteProfile], law: FrictionLaw, max_amplitude: float = 2.0
) -> tuple[float, float]:
    """The non-local amplitude A (dimensionless) of the fluidity model (dynamic form,
    g = 0 at the base, g' = 0 at the surface) that best fits DEM profiles, and the misfit.

    Same misfit as :func:`fit_decay_length`: the sum over the profiles of
    (u_s,model / u_s,DEM - 1)^2 + shape_rms^2, minimised over A in [0, max_amplitude].
    """
    from scipy.optimize import minimize_scalar

    from continuum.laws.fluidity import FluidityModel

    def misfit(amp: float) -> float:
        total = 0.0
        for p in profiles:
            c = compare_chute_threshold(p, law, fluidity=FluidityModel(amp))
            total += (c.u_surface_model / c.u_surface_dem - 1.0) ** 2 + c.shape_rms**2
        return total

    r = minimize_scalar(misfit, bounds=(0.0, max_amplitude), method="bounded",
                        options={"xatol": 1e-3})  # fmt: skip
    return float(r.x), float(r.fun)


def fit_decay_length(
    profiles: list[ChuteProfile], law: FrictionLaw, max_decay: float = 5.0
) -> tuple[float, float]:
    """The decay length lambda (d) of an exponential base threshold that best fits DEM
    profiles, and the misfit there.

    The threshold is mu_d(zeta) = mu_min + (mu_max - mu_min) exp(-zeta / lambda) on the
    law's own range (mu_d at the base is the law's maximum, as tan theta_2 = mu_2 for the
    glass beads); the misfit is the sum over the profiles of (u_s,model / u_s,DEM - 1)^2
    + shape_rms^2, minimised over lambda in [0, max_decay] (bounded Brent).
    """
    from scipy.optimize import minimize_scalar

    from continuum.laws.nonlocal_threshold import ExponentialThreshold

    def misfit(lam: float) -> float:
        thr = ExponentialThreshold(law.mu_min, law.mu_max - law.mu_min, lam)
        total = 0.0
        for p in profiles:
            c = compare_chute_threshold(p, law, thr)
            total += (c.u_surface_model / c.u_surface_dem - 1.0) ** 2 + c.shape_rms**2
        return total

    r = minimize_scalar(misfit, bounds=(0.0, max_decay), method="bounded",
                        options={"xatol": 1e-3})  # fmt: skip
    return float(r.x), float(r.fun)
