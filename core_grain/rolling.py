r"""Contact phases on r = 1: rolling without sliding, and Coulomb sliding.

The seed's eq. (2) (Andreotti 2007, EPL 79, 34001) with r = 1, :math:`\dot r = 0`:

* rolling, :math:`\Omega = 2\dot\theta`:
  :math:`(1 + 4j)\,\ddot\theta = \sin\theta + \mu\cos\theta`;
* sliding with sign :math:`\sigma = \mathrm{sign}(\dot\theta - \Omega/2)`:
  :math:`\ddot\theta = -\sigma f N + \sin\theta + \mu\cos\theta`,
  :math:`\dot\Omega = \sigma f N / (2j)`, :math:`N = \cos\theta - \mu\sin\theta - \dot\theta^2`.
  With f = 0 this is frictionless sliding (T = 0, :math:`\Omega` constant).

:func:`integrate_phase` takes the closed forms where they apply
(:mod:`core_grain.rolling_exact`: rolling and frictionless sliding;
:mod:`core_grain.sliding_exact`: Coulomb sliding). Otherwise, and always with
``exact=False`` (the reference path), the phase is integrated by
``scipy.integrate.solve_ivp`` (DOP853, tight tolerances) and ends at an event located by
the solver's root finding: take-off (N = 0),
slip onset (:math:`|T| = fN`), stick (:math:`s = 0`), or reaching a hollow
(:math:`\theta = \pm\theta_h`, i.e. touching the neighbour: a collision follows).
The state carries :math:`\int \cos\theta\,dt` so that orbit averages of the height
come out of the same integration.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import OdeSolution, solve_ivp

from core_grain.contact_phase import ROLL, PhaseEnd, rhs_roll, rhs_slide
from core_grain.params import GrainParams
from core_grain.rolling_exact import exact_phase

_EDGE = 1e-13  # rad; nudge off a hollow at the start of a phase (energy change ~1e-13)


def _event(fun, direction: float):
    fun.terminal = True
    fun.direction = direction
    return fun


def integrate_phase(
    p: GrainParams,
    mode: str,
    sigma: float,
    t0: float,
    theta: float,
    w: float,
    omega: float,
    t_end: float,
    rtol: float,
    exact: bool = True,
) -> PhaseEnd:
    """Integrate one contact phase from ``t0`` until its first event or ``t_end``.

    Parameters
    ----------
    p : GrainParams
        Model parameters.
    mode : {"roll", "slide"}
        Contact phase.
    sigma : float
        Sign of the slip velocity in a sliding phase (0 when f = 0).
    t0, theta, w, omega : float
        Start time and state (angle, angular velocity about the line grain, spin).
    t_end : float
        Time at which to stop if no event occurs.
    rtol : float
        Relative tolerance of DOP853; the absolute tolerance is ``rtol`` too.
    exact : bool
        Use the closed forms: :mod:`core_grain.rolling_exact` for the phases that
        conserve energy (rolling, and sliding with f = 0), :mod:`core_grain.sliding_exact`
        for Coulomb sliding (f > 0); a phase they decline (a start on a separatrix) goes
        to DOP853. False: always DOP853, the reference path.
    """
    if exact:
        if mode == ROLL or p.f == 0.0:
            end = exact_phase(p, mode, t0, theta, w, omega, t_end, rtol)
        else:  # Coulomb sliding (f > 0): its module and kernel load at the first such phase
            from core_grain.sliding_exact import slide_phase

            end = slide_phase(p, sigma, t0, theta, w, omega, t_end)
        if end is not None:
            return end
    mu, f, j, th_h = p.mu, p.f, p.j, p.theta_h
    # Start strictly inside the grain's sector: a phase that begins on a hollow and
    # returns to it within one solver step would otherwise bracket the root at t0.
    # The nudge is paid for out of the kinetic energy, never added to it, so that a
    # decaying oscillation in a hollow keeps decaying.
    edge = th_h - _EDGE
    clamped = min(max(theta, -edge), edge)
    if clamped != theta:
        m_eff = 1.0 + 4.0 * j if mode == ROLL else 1.0
        du = (math.cos(clamped) - mu * math.sin(clamped)) - (math.cos(theta) - mu * math.sin(theta))
        w2 = w * w - 2.0 * du / m_eff
        w = math.copysign(math.sqrt(w2), w) if w2 > 0.0 else 0.0
        theta = clamped
    events = [
        _event(lambda _t, s: math.cos(s[0]) - mu * math.sin(s[0]) - s[1] * s[1], -1.0),
        _event(lambda _t, s: s[0] - th_h, 1.0),
        _event(lambda _t, s: s[0] + th_h, -1.0),
    ]
    reasons = ["takeoff", "hollow_fwd", "hollow_back"]
    if mode == ROLL:
        rhs = rhs_roll(mu, j)
        k = 4.0 * j / (1.0 + 4.0 * j)
        events.append(
            _event(
                lambda _t, s: (
                    f * (math.cos(s[0]) - mu * math.sin(s[0]) - s[1] * s[1])
                    - k * abs(math.sin(s[0]) + mu * math.cos(s[0]))
                ),
                -1.0,
            )
        )
        reasons.append("slip")
        omega = 2.0 * w
    else:
        rhs = rhs_slide(mu, f, j, sigma)
        if f > 0.0:
            # sigma * s > 0 while sliding, but it is 0 at t0 after a stick or a sticking
            # collision: a first step that brackets the slip's return to 0 would locate
            # the root at t0 itself, and zero-length phases would repeat. Mask t0.
            events.append(_event(lambda t, s: sigma * (s[1] - 0.5 * s[2]) if t > t0 else 1.0, -1.0))
            reasons.append("stick")
    sol = solve_ivp(
        rhs,
        (t0, t_end),
        [theta, w, omega, 0.0],
        method="DOP853",
        rtol=rtol,
        atol=rtol,
        events=events,
        dense_output=True,
        max_step=0.25,
    )
    if sol.status == -1:
        msg = f"contact phase integration failed: {sol.message}"
        raise RuntimeError(msg)
    for k_ev, t_ev in enumerate(sol.t_events):
        if len(t_ev):
            s = sol.y_events[k_ev][0]
            return PhaseEnd(float(t_ev[0]), s[0], s[1], s[2], s[3], reasons[k_ev], sol.sol, t0)
    s = sol.y[:, -1]
    return PhaseEnd(float(sol.t[-1]), s[0], s[1], s[2], s[3], "t_end", sol.sol, t0)


def state_array(sol: OdeSolution, t: np.ndarray) -> np.ndarray:
    """Dense-output state (theta, w, omega, int cos) at times ``t``."""
    return np.atleast_2d(sol(t))
