"""Compiled quadrature of a sliding leg (numba): the same steps as ``sliding_exact._Leg``.

Profiling the closed-form Coulomb slide showed the Chebyshev panels of a leg (the clock,
int sin(theta) dt and int cos(theta) dt, seed eq. (2) with r = 1) to cost most of a
phase in numpy overhead on arrays of 48 nodes, so the adaptive panel loop and the
evaluation of the series are compiled here with numba. ``sliding_exact`` falls back to
its numpy version if numba is not importable, or when ``GRANFLOW_PURE_PYTHON=1``.

Map codes (``sliding_exact._MAPS``): 0 linear, 1 square root at the start, 2 sinh about a
minimum of W, 3 square root at the end, 4 both ends (see ``sliding_exact._Leg``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def _map(code, x, mp):
    """(theta(x) - anchor, dtheta/dx) for map ``code``; mp = (d, sgn, ua, du, c, va, dv)."""
    d = mp[0]
    if code == 0:
        return d * x, d
    if code == 1:
        sgn, ua, du = mp[1], mp[2], mp[3]
        return sgn * du * x * (2.0 * ua + du * x), 2.0 * sgn * du * (ua + du * x)
    if code == 2:
        c, va, dv = mp[4], mp[5], mp[6]
        half = 0.5 * dv * x
        return 2.0 * c * math.cosh(va + half) * math.sinh(half), c * dv * math.cosh(va + dv * x)
    if code == 3:
        return -d * (1.0 - x) ** 2, 2.0 * d * (1.0 - x)
    cq = math.cos(0.5 * math.pi * x)
    return -d * cq * cq, d * 0.5 * math.pi * math.sin(math.pi * x)


@njit(cache=True)
def _w2(off, wp):
    """W at offset ``off`` from its anchor; wp = (k, alpha, beta, theta_r, W_r, P)."""
    k, alpha, beta, thr, gr, big_p = wp[0], wp[1], wp[2], wp[3], wp[4], wp[5]
    av = thr + 0.5 * off
    return (
        gr
        + big_p * math.expm1(k * off)
        + 2.0 * math.sin(0.5 * off) * (alpha * math.cos(av) - beta * math.sin(av))
    )


@njit(cache=True)
def _values(code, mp, wp, anchor, x0, x1, xi, vals):
    """The three dt integrands (1, sin, cos) |dtheta/dx| / sqrt(W) at a panel's nodes."""
    h = 0.5 * (x1 - x0)
    m = 0.5 * (x0 + x1)
    for i in range(xi.size):
        off, dth = _map(code, m + h * xi[i], mp)
        th = anchor + off
        rate = abs(dth) / math.sqrt(max(_w2(off, wp), 1e-300))
        vals[0, i] = rate
        vals[1, i] = rate * math.sin(th)
        vals[2, i] = rate * math.cos(th)


@njit(cache=True)
def build_panels(code, mp, wp, anchor, xi, dct_t, cum_t, tnodes, tail, max_depth, max_panels):
    """Adaptive Chebyshev panels on [0, 1], left to right (``sliding_exact._Leg._build``).

    Returns (ok, n_panels, edges (., 2), antiderivative coefficients g (., 3, n + 1),
    offsets (., 3), node x (., n), integrals at the nodes (., 3, n)).
    """
    n = xi.size
    edges = np.empty((max_panels, 2))
    gs = np.empty((max_panels, 3, n + 1))
    offs = np.empty((max_panels, 3))
    xs = np.empty((max_panels, n))
    at = np.empty((max_panels, 3, n))
    stack = np.empty((max_depth + 2, 3))
    stack[0, 0], stack[0, 1], stack[0, 2] = 0.0, 1.0, 0.0
    top, count = 1, 0
    vals = np.empty((3, n))
    acc = np.zeros(3)
    while top > 0:
        top -= 1
        x0, x1, depth = stack[top, 0], stack[top, 1], stack[top, 2]
        _values(code, mp, wp, anchor, x0, x1, xi, vals)
        coef = vals @ dct_t
        scale = 0.0
        worst = 0.0
        finite = True
        for r in range(3):
            scale = max(scale, abs(coef[r, 0]))
            for q in range(n - 3, n):
                worst = max(worst, abs(coef[r, q]))
            for q in range(n):
                if not math.isfinite(coef[r, q]):
                    finite = False
        if finite and worst <= tail * scale:
            if count == max_panels:
                return False, 0, edges, gs, offs, xs, at
            h = 0.5 * (x1 - x0)
            g = h * (vals @ cum_t)
            edges[count, 0], edges[count, 1] = x0, x1
            gs[count] = g
            offs[count] = acc
            at[count] = g @ tnodes
            for r in range(3):
                for i in range(n):
                    at[count, r, i] += acc[r]
                for q in range(n + 1):
                    acc[r] += g[r, q]  # T_q(1) = 1
            for i in range(n):
                xs[count, i] = 0.5 * (x0 + x1) + h * xi[i]
            count += 1
        elif depth >= max_depth:
            return False, 0, edges, gs, offs, xs, at
        else:  # the right half below the left one: panels come out left to right
            xm = 0.5 * (x0 + x1)
            stack[top, 0], stack[top, 1], stack[top, 2] = xm, x1, depth + 1
            stack[top + 1, 0], stack[top + 1, 1], stack[top + 1, 2] = x0, xm, depth + 1
            top += 2
    return True, count, edges, gs, offs, xs, at


@njit(cache=True)
def cum(x, edges, gs, offs, n_panels):
    """Integrals (t, int sin dt, int cos dt) from x = 0 to x: the panel's series summed
    by the three-term recurrence of the T_k (|xi| <= 1: stable)."""
    k = 0
    while k + 1 < n_panels and edges[k + 1, 0] <= x:
        k += 1
    x0, x1 = edges[k, 0], edges[k, 1]
    xi = min(1.0, max(-1.0, (2.0 * x - x0 - x1) / (x1 - x0)))
    g = gs[k]
    t_prev, t_cur = 1.0, xi
    out0 = offs[k, 0] + g[0, 0] + g[0, 1] * xi
    out1 = offs[k, 1] + g[1, 0] + g[1, 1] * xi
    out2 = offs[k, 2] + g[2, 0] + g[2, 1] * xi
    for q in range(2, g.shape[1]):
        t_prev, t_cur = t_cur, 2.0 * xi * t_cur - t_prev
        out0 += g[0, q] * t_cur
        out1 += g[1, q] * t_cur
        out2 += g[2, q] * t_cur
    return out0, out1, out2


@njit(cache=True)
def cum_vec(x, edges, gs, offs, n_panels):
    """:func:`cum` at every x: rows (t, int sin dt, int cos dt)."""
    out = np.empty((3, x.size))
    for i in range(x.size):
        out[0, i], out[1, i], out[2, i] = cum(x[i], edges, gs, offs, n_panels)
    return out
