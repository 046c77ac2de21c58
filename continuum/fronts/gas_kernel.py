r"""Compiled gas steps 4-7 of the three-layer solver (numba): same arithmetic as the numpy
methods of :class:`continuum.fronts.three_layer.ThreeLayerSolver`, one pass per step over
the cells instead of ~70 numpy calls (their overhead on 2,000 cells, issue 13).

Steps of docs/fronts_three_layer.md, section 4 (units d, sqrt(g d), sqrt(d/g); g' =
cos(alpha), tan(beta_s) = tan(alpha) - ds/dx by the downstream difference):

4. ejection at frozen slope, the exact solution of
   :math:`\dot h = -a\min(h, 1)`, :math:`a = V_g(\tan\beta_s - \mu_\infty)_+`
   (:meth:`GasClosures.ejected_after`), dense -> gas with momentum u;
5. donor-cell transport of (g, g v);
6. :math:`v^* = v + \Delta t\, g'\tan\beta_s`, then |v| reduced by
   :math:`\Delta t\, g'\mu_g` (to 0);
7. landing :math:`\Delta = g\,(1 - e^{-p_c \Delta t / t_h})`, gas -> dense with momentum v.

Every operation is the numpy version's, in its order (no fastmath, no fused multiply-add),
so the result is the same to the last bit (tests/continuum/test_front_kernels.py). The
masses moved are returned as per-cell arrays, summed by numpy (pairwise) in the caller.
Reference: Andreotti 2007, EPL 79, 34001 ("From a single grain to an avalanche").
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

import continuum.fronts.kernel_math as _dep
from continuum.fronts.kernel_math import fmax, fmin, sign
from core_grain.kernel_cache import flush_if_dependencies_changed, module_kernels

_G_DRY = 1e-14  # GasState.velocity's default


@njit(cache=True, error_model="numpy")
def _gas_velocity(g, qg, v):
    for i in range(g.size):
        v[i] = qg[i] / g[i] if g[i] > _G_DRY else 0.0


@njit(cache=True, error_model="numpy")
def _surface_slope(h, b, tan, dx, out):
    """tan(alpha) - ds/dx, s = h + b, downstream difference, zero gradient at the end."""
    n = h.size
    for i in range(n):
        eta = h[i] + b[i]
        nxt = h[i + 1] + b[i + 1] if i + 1 < n else eta
        out[i] = tan - (nxt - eta) / dx


@njit(cache=True, error_model="numpy")
def _ejected_after(h, slope, mu_inf, vg, dt):
    """GasClosures.ejected_after for one cell."""
    h0 = fmax(h, 0.0)
    a = vg * fmax(slope - mu_inf, 0.0)
    if not a > 0.0:
        return h0
    if h0 > 1.0:
        t1 = (h0 - 1.0) / a
        out = h0 - a * dt if a * dt <= h0 - 1.0 else math.exp(-a * (dt - t1))
    else:
        out = h0 * math.exp(-a * dt)
    return fmin(fmax(out, 0.0), h0)


@njit(cache=True, error_model="numpy")
def gas_steps(h, q, b, g, qg, dt, setup):
    """Steps 4-7 in place on (h, q) of the dense layer and (g, qg) of the gas; b is read.

    ``setup`` = (tan alpha, g', dx, h_dry, mu_inf, V_g, mu_g, tau_h, I_inf, p_c,
    left outflow (0/1), right outflow (0/1)). Returns (ejected, landed, gas_out): the
    per-cell ejected and landed thicknesses (d) and the gas mass that left (d^2).
    """
    tan, gn, dx, h_dry, mu_inf, vg, mu_g, tau_h, i_inf, p_c, left_out, right_out = setup
    n = h.size
    slope = np.empty(n)
    v = np.empty(n)
    # 4. ejection
    _surface_slope(h, b, tan, dx, slope)
    ejected = np.empty(n)
    h_left = np.empty(n)
    any_ejected = False
    for i in range(n):
        h_left[i] = _ejected_after(h[i], slope[i], mu_inf, vg, dt)
        ejected[i] = h[i] - h_left[i]
        any_ejected = any_ejected or ejected[i] > 0.0
    if any_ejected:
        for i in range(n):
            d = ejected[i]
            u = q[i] / h[i] if h[i] > h_dry else 0.0
            h[i] = h_left[i]
            q[i] = q[i] - d * u
            g[i] = g[i] + d
            qg[i] = qg[i] + d * u
    else:
        ejected[:] = 0.0
    # 5. transport, donor cell
    gas_out = 0.0
    if np.any(g > 0.0):
        _gas_velocity(g, qg, v)
        fg = np.zeros(n + 1)
        fq = np.zeros(n + 1)
        for k in range(1, n):
            vp, vm = fmax(v[k - 1], 0.0), fmin(v[k], 0.0)
            fg[k] = g[k - 1] * vp + g[k] * vm
            fq[k] = qg[k - 1] * vp + qg[k] * vm
        if right_out:
            vp = fmax(v[n - 1], 0.0)
            fg[n], fq[n] = g[n - 1] * vp, qg[n - 1] * vp
        if left_out:
            vm = fmin(v[0], 0.0)
            fg[0], fq[0] = g[0] * vm, qg[0] * vm
        r = dt / dx
        for i in range(n):
            g[i] = fmax(g[i] - r * (fg[i + 1] - fg[i]), 0.0)
            qg[i] = qg[i] - r * (fq[i + 1] - fq[i]) if g[i] > 0.0 else 0.0
        gas_out = dt * (fg[n] - fg[0])
    # 6. gravity and friction of the gas, on the surface after the ejection
    if np.any(g > 0.0):
        _surface_slope(h, b, tan, dx, slope)
        _gas_velocity(g, qg, v)
        push = dt * gn
        stop = dt * gn * mu_g
        for i in range(n):
            vs = v[i] + push * slope[i]
            w = fmax(abs(vs) - stop, 0.0)
            qg[i] = g[i] * sign(vs) * w if g[i] > 0.0 else 0.0
    # 7. landing
    landed = np.zeros(n)
    if np.any(g > 0.0):
        _gas_velocity(g, qg, v)
        floor = i_inf * math.sqrt(gn)
        rate = -p_c * dt
        for i in range(n):
            th = tau_h * fmax(abs(v[i]), floor) / gn
            d = -g[i] * math.expm1(rate / th)
            d = fmin(fmax(d, 0.0), g[i])
            landed[i] = d
            h[i] = h[i] + d
            q[i] = q[i] + d * v[i]
            g[i] = g[i] - d
            qg[i] = g[i] * v[i] if g[i] > 0.0 else 0.0
    return ejected, landed, gas_out


# the kernels above inline kernel_math.py: a cache compiled against an older version of it
# must not be served (core_grain.kernel_cache)
flush_if_dependencies_changed(module_kernels(globals(), __name__), [_dep.__file__], "gas_kernel")
