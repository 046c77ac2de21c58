r"""The seed's friction law, eq. (6), built from the single-grain model.

Andreotti 2007 (EPL 79, 34001). The steady friction curve of the single grain,
mu_I(v) (the liquid branch read the other way round, :func:`core_grain.friction.
steady_curve`), is fitted by

.. math:: \mu_I(I) = \mu_d + \delta\mu \, \exp(-I_d / I)

with the inertial number I identified with the grain's rescaled velocity v (seed,
"From a single grain to an avalanche": v ~ gamma_dot d). The fit is the weighted
least squares of :func:`continuum.laws.fitting.fit_law` with unit weights: the steady
points are exact to the solver tolerance, so the uncertainties it reports measure how
well eq. (6) describes the curve, not numerical noise.

Fit range: mu_d < mu <= mu_d + ``fit_fraction`` (mu_inf - mu_d), default 0.75. The seed
notes that eq. (6) "ceases to be valid when approaching the maximum stable velocity
I_inf"; over the whole branch (e = f = 0) the rms residual grows to 0.007 and the fitted
mu_d falls 2.5 standard errors below the bisected threshold, over the lower half it sits
5 above: the parameters depend on the range by more than their quoted uncertainties.
The default is the range where the fitted and the bisected mu_d agree; the report gives
the bisected mu_d alongside the fitted one.

The fitted law allows dense flow up to mu_d + dmu (> 1 for e = 0, f = 0), whereas the
grain leaves the liquid branch at mu_inf (~0.5): the report carries mu_inf so that a
user can see where the law is extrapolated.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np

from continuum.laws.fitting import FitResult, fit_law
from continuum.laws.rheology import ExponentialLaw
from core_grain.friction import SteadyCurve, steady_curve
from core_grain.params import J_SEED


@dataclass(frozen=True, eq=False)
class GrainLawReport:
    """How the law was obtained from the grain model, and how well eq. (6) fits.

    Attributes
    ----------
    e, f, j, lam : float
        Grain parameters.
    fit : FitResult
        The fit of eq. (6) (parameters, uncertainties, residuals, rms).
    curve : SteadyCurve
        The whole steady curve (mu, v) of the grain.
    fit_fraction : float
        Fraction of the liquid range (mu_d, mu_inf) fitted.
    mu_d_bisection, mu_inf, i_inf : float
        Threshold of the liquid branch (bisection on the existence of the orbit),
        its upper end and the velocity there.
    status : int
        The fit status (0 success, see :mod:`continuum.laws.fitting`).
    message : str
    """

    e: float
    f: float
    j: float
    lam: float
    fit: FitResult
    curve: SteadyCurve
    fit_fraction: float
    mu_d_bisection: float
    mu_inf: float
    i_inf: float
    status: int
    message: str

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary: parameters, uncertainties, fit quality and branch ends."""

        def num(x: float) -> float | None:
            return float(x) if math.isfinite(x) else None

        fit = self.fit.to_dict()
        fit.pop("residuals", None)
        return {
            "grain": {"e": self.e, "f": self.f, "j": self.j, "lam": self.lam},
            "mu_d": fit["params"]["mu_d"],
            "dmu": fit["params"]["dmu"],
            "i_d": fit["params"]["i_d"],
            "uncertainties": fit["uncertainties"],
            "rms": fit["rms"],
            "max_abs_residual": float(np.max(np.abs(self.fit.residuals))),
            "n_points": fit["n_points"],
            "v_range": fit["i_range"],
            "fit_fraction": self.fit_fraction,
            "mu_d_bisection": num(self.mu_d_bisection),
            "mu_inf": num(self.mu_inf),
            "i_inf": num(self.i_inf),
            "mu_max_law": fit["mu_max"],
            "status": self.status,
            "success": self.status == 0,
            "message": self.message,
        }


@lru_cache(maxsize=32)
def _curve(e: float, f: float, j: float, lam: float, n_mu: int) -> SteadyCurve:
    return steady_curve(e, f, j, lam, n_mu=n_mu)


def exponential_law_from_grain(
    e: float = 0.0,
    f: float = 0.0,
    j: float = J_SEED,
    lam: float = 1.0,
    *,
    n_mu: int = 40,
    fit_fraction: float = 0.75,
    curve: SteadyCurve | None = None,
) -> tuple[ExponentialLaw, GrainLawReport]:
    """Fit the seed's eq. (6) to the single grain's steady curve mu_I(v), with I = v.

    Parameters
    ----------
    e, f, j, lam : float
        Grain parameters (see :class:`core_grain.params.GrainParams`).
    n_mu : int
        Steady states computed on the liquid branch, in [4, 2000].
    fit_fraction : float
        Fit mu_d < mu <= mu_d + fit_fraction (mu_inf - mu_d), in (0, 1].
    curve : SteadyCurve, optional
        A steady curve already computed for these (e, f, j, lam) (then ``n_mu`` is
        ignored); it must match the grain parameters.

    Returns
    -------
    (ExponentialLaw, GrainLawReport)
        The fitted law and how it was obtained. Computing the branch takes ~5-15 s;
        results are cached per (e, f, j, lam, n_mu) in the process.

    Raises
    ------
    ValueError
        For grain parameters out of range or a bad ``fit_fraction``.
    RuntimeError
        If the grain has no liquid branch, or too few states lie in the fit range.
    """
    if not (math.isfinite(fit_fraction) and 0.0 < fit_fraction <= 1.0):
        msg = f"fit_fraction={fit_fraction} is out of range: fit_fraction must lie in (0, 1]"
        raise ValueError(msg)
    if curve is None:
        curve = _curve(float(e), float(f), float(j), float(lam), int(n_mu))
    elif (curve.e, curve.f, curve.j, curve.lam) != (float(e), float(f), float(j), float(lam)):
        msg = (
            f"curve is for (e, f, j, lam) = {(curve.e, curve.f, curve.j, curve.lam)}, "
            f"not {(e, f, j, lam)}"
        )
        raise ValueError(msg)
    if curve.status != "converged":
        msg = f"no steady liquid branch for e={e}, f={f}, j={j}, lam={lam}: {curve.message}"
        raise RuntimeError(msg)
    top = curve.mu_d + fit_fraction * (curve.mu_inf - curve.mu_d)
    sel = curve.mu <= top
    if int(np.sum(sel)) < 4:
        msg = f"only {int(np.sum(sel))} steady states below mu = {top:.4g}: raise n_mu"
        raise RuntimeError(msg)
    fit = fit_law(curve.v[sel], curve.mu[sel], law="exponential")
    law = fit.law
    assert isinstance(law, ExponentialLaw)
    mu_d_fit, mu_d_err = fit.values[0], fit.errors[0]
    pull = (mu_d_fit - curve.mu_d) / mu_d_err if mu_d_err > 0 else math.inf
    message = (
        f"eq. (6) fitted to {fit.n_points} steady states, v in [{fit.i_range[0]:.3g}, "
        f"{fit.i_range[1]:.3g}], rms residual {fit.rms:.2g}; fitted mu_d is {pull:+.1f} "
        f"standard errors from the bisected threshold {curve.mu_d:.6g}; {fit.message}"
    )
    report = GrainLawReport(
        float(e),
        float(f),
        float(j),
        float(lam),
        fit,
        curve,
        float(fit_fraction),
        curve.mu_d,
        curve.mu_inf,
        curve.i_inf,
        fit.status,
        message,
    )
    return law, report
