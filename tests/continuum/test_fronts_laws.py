"""Fronts with any friction law: the closed-form steady front x(h) and the computed front.

docs/fronts.md, section 11. The closed form is x(h) = int_0^h dh' / (mu_b(h', u) - tan alpha)
(Pouliquen 1999); the norm of the comparison is that of the eq. (6) travelling-wave test,
max |h - h_closed| / h_inf over the front, aligned at h_inf / 2 (scenarios.shape_error).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad

from continuum.fronts.model import (
    FrontModel,
    grain_law_rheology,
    illustrative_rheology,
    law_rheology,
)
from continuum.fronts.scenarios import rigid_front, shape_error
from continuum.fronts.wave import steady_front, travelling_wave
from continuum.laws.thickness import ForterrePouliquen
from continuum.material import JOP_GLASS_BEADS as JOP

ALPHA_JOP = 28.0  # between atan(mu_s) = 20.9 and atan(mu_2) = 32.76 deg
RH_JOP = law_rheology(JOP)
RH_EQ6 = illustrative_rheology(0.0, 0.0)


def _raw_distance(model: FrontModel, u: float, h: float, h_cap: float) -> float:
    """x(h) by adaptive quadrature of the raw integrand (no pole subtraction)."""

    def f(x: float) -> float:
        return 1.0 / (
            float(model.basal_friction(np.array([x]), np.array([u]))[0]) - model.tan_alpha
        )

    pts = [h_cap] if 0.0 < h_cap < h else None
    return quad(f, 0.0, h, points=pts, epsabs=1e-13, epsrel=1e-13, limit=500)[0]


@pytest.mark.parametrize(
    ("rh", "alpha"),
    [(RH_JOP, ALPHA_JOP), (RH_JOP, 24.0), (RH_EQ6, math.degrees(math.atan(0.3)))],
    ids=["jop28", "jop24", "eq6"],
)
def test_steady_front_is_the_quadrature_and_the_travelling_wave(rh, alpha) -> None:
    m = FrontModel(rh, alpha, erosion_speed=0.0)
    u = float(m.steady_speed(2.0))
    sf = steady_front(m, u)
    assert sf.status == 0
    assert sf.abserr < 1e-8
    # the uniform layer: mu_b(h_inf, u) = tan(alpha), the same h_inf that gave u
    assert sf.h_inf == pytest.approx(2.0, rel=1e-10)
    # the pole subtraction against the raw integrand, at table points (no interpolation)
    for frac in (0.3, 0.8, 0.99, 0.9999):
        i = int(np.searchsorted(sf.h, frac * sf.h_inf))
        raw = _raw_distance(m, u, float(sf.h[i]), sf.h_cap)
        assert sf.s[i] == pytest.approx(raw, rel=1e-9)
    # below h_cap the tip is at mu_inf: x = h / (mu_inf - tan alpha)
    below = sf.h < sf.h_cap
    np.testing.assert_allclose(sf.s[below], sf.h[below] / (rh.mu_inf - m.tan_alpha), rtol=1e-12)
    # an independent route: the ODE of travelling_wave (solve_ivp) from h_inf
    w = travelling_wave(m, 2.0)
    for h in (0.5, 1.0, 1.9):
        assert sf.distance(h) == pytest.approx(w.distance(h), rel=1e-5)


def test_steady_front_with_a_thickness_law() -> None:
    # mu_d(h) from a thickness law enters mu_b; Jop with Forterre-Pouliquen h_stop
    th = ForterrePouliquen(20.9, 32.76, 1e-3, curve="stop")
    rh = law_rheology(JOP, thickness=th)
    m = FrontModel(rh, 29.0, erosion_speed=0.0)
    u = float(m.steady_speed(4.0))
    sf = steady_front(m, u)
    assert sf.h_inf == pytest.approx(4.0, rel=1e-10)
    i = int(np.searchsorted(sf.h, 2.0))
    assert sf.s[i] == pytest.approx(_raw_distance(m, u, float(sf.h[i]), sf.h_cap), rel=1e-9)


def test_steady_front_rejects_bad_input() -> None:
    m = FrontModel(RH_JOP, ALPHA_JOP, erosion_speed=0.0)
    for kw, name in (
        ({"u": -1.0}, "u="),
        ({"u": 0.4, "n": 3}, "n="),
        ({"u": 0.4, "epsrel": 1.0}, "epsrel"),
    ):
        with pytest.raises(ValueError, match=name):
            steady_front(m, **kw)
    # a Jop law capped below tan(alpha) cannot carry a front
    with pytest.raises(ValueError, match="alpha_deg"):
        FrontModel(law_rheology(JOP, mu_inf=0.45), ALPHA_JOP)


def test_law_rheology_defaults() -> None:
    assert RH_JOP.mu_inf == JOP.mu_2  # the law's maximum
    assert float(RH_JOP.mu_s_of(np.array([1.0]))[0]) == JOP.mu_s  # one threshold
    with pytest.raises(ValueError, match="mu_inf"):
        law_rheology(JOP, mu_inf=0.9)


@pytest.fixture(scope="module")
def jop_runs() -> dict[int, object]:
    """Rigid front, Jop glass beads, alpha = 28 deg, h_inf = 2 d, L = 200 d (~8 s CPU)."""
    return {n: rigid_front(RH_JOP, alpha_deg=ALPHA_JOP, cells=n) for n in (400, 800)}


def test_jop_rigid_front_matches_the_closed_form(jop_runs: dict) -> None:
    res = jop_runs[800]  # dx = 0.25 d
    sf = steady_front(res.model, float(res.model.steady_speed(2.0)))
    assert res.run.mass_error < 1e-12
    assert shape_error(res.run, sf) < 0.02


def test_jop_rigid_front_converges_to_the_closed_form(jop_runs: dict) -> None:
    sf = steady_front(jop_runs[800].model, float(jop_runs[800].model.steady_speed(2.0)))
    errs = [shape_error(jop_runs[n].run, sf) for n in (400, 800)]
    order = math.log2(errs[0] / errs[1])
    assert 0.7 < order < 1.5  # first order, as for eq. (6) (minmod at the tip)
    # the front speed: Richardson-extrapolated (first order) to within 1 % of u
    v = [jop_runs[n].measurement.front_speed for n in (400, 800)]
    assert 2.0 * v[1] - v[0] == pytest.approx(sf.u, rel=0.01)


@pytest.mark.slow
def test_jop_rigid_front_finest_grid() -> None:
    res = rigid_front(RH_JOP, alpha_deg=ALPHA_JOP, cells=1600)
    sf = steady_front(res.model, float(res.model.steady_speed(2.0)))
    assert shape_error(res.run, sf) < 0.01


@pytest.mark.slow
def test_grain_law_rigid_front_matches_the_closed_form() -> None:
    rh = grain_law_rheology(0.0, 0.0)  # eq. (6) fitted to the grain's steady curve
    res = rigid_front(rh, alpha_deg=math.degrees(math.atan(0.3)), cells=800)
    sf = steady_front(res.model, float(res.model.steady_speed(2.0)))
    assert shape_error(res.run, sf) < 0.02
