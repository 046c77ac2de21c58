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


# --- the event searches of a sliding phase (``sliding_exact._first_fall``, ``_stick``,
# ``_critical_points``), compiled: the same closed forms, the same brackets, and Brent's
# method step for step as scipy's ``brentq`` (scipy/optimize/Zeros/brentq.c, rtol =
# 4 eps, 100 iterations), so that the roots are those of the Python path bit for bit.
# Where scipy would raise or stop on a special case (a root at a bracket end, equal
# signs, NaN, no convergence), the status asks the caller for the Python path instead.

_RTOL = 4.0 * 2.220446049250313e-16  # scipy's default rtol for brentq
_ITER = 100
_FOUND, _NO_ROOT, _FALLBACK = 1, 0, 2


@njit(cache=True)
def _exptrig(th, g):
    """``sliding_exact._ExpTrig.__call__``; g = (k, alpha, beta, theta_r, g_r, P)."""
    k, alpha, beta, thr, gr, big_p = g[0], g[1], g[2], g[3], g[4], g[5]
    d = th - thr
    s2, c2 = math.sin(0.5 * d), math.cos(0.5 * (th + thr))
    sm = math.sin(0.5 * (th + thr))
    return gr + big_p * math.expm1(k * d) + 2.0 * s2 * (alpha * c2 - beta * sm)


@njit(cache=True)
def _offset(code, x, mp):
    """``sliding_exact._Leg.offset`` at a float x, with the same operations in the same
    order (``_map`` groups the "both" map differently, so it is not reused here)."""
    d = mp[0]
    if code == 0:
        return d * x
    if code == 1:
        sgn, ua, du = mp[1], mp[2], mp[3]
        return sgn * du * x * (2.0 * ua + du * x)
    if code == 2:
        c, va, dv = mp[4], mp[5], mp[6]
        half = 0.5 * dv * x
        return 2.0 * c * math.cosh(va + half) * math.sinh(half)
    if code == 3:
        return -d * (1.0 - x) ** 2
    cq = math.cos(0.5 * math.pi * x)
    return -d * cq**2


@njit(cache=True)
def _slip(x, sp, code, mp, wp, edges, gs, offs, n_panels):
    """``sliding_exact.SlideDense.slip`` (with the mask of ``_stick``);
    sp = (masked, s, acc_sin, acc_cos, mu, om0, w0, j, sigma)."""
    if sp[0] != 0.0 and x == 0.0:
        return 1.0
    _t, int_sin, int_cos = cum(x, edges, gs, offs, n_panels)
    w = sp[1] * math.sqrt(max(_w2(_offset(code, x, mp), wp), 0.0))
    i_r = sp[2] + int_sin + sp[4] * (sp[3] + int_cos)
    om = sp[5] + (i_r - (w - sp[6])) / (2.0 * sp[7])
    return sp[8] * (w - 0.5 * om)


@njit(cache=True)
def _eval(kind, x, g, sp, code, mp, edges, gs, offs, n_panels):
    if kind == 0:
        return _exptrig(x, g)
    return _slip(x, sp, code, mp, g, edges, gs, offs, n_panels)


@njit(cache=True)
def _brent(kind, xa, xb, xtol, g, sp, code, mp, edges, gs, offs, n_panels):
    """scipy's brentq on function ``kind`` (0: the closed form g, 1: the slip).
    Returns (status, root): _FOUND, or _FALLBACK where scipy takes a special path."""
    xpre, xcur = xa, xb
    xblk, fblk, spre, scur = 0.0, 0.0, 0.0, 0.0
    fpre = _eval(kind, xpre, g, sp, code, mp, edges, gs, offs, n_panels)
    fcur = _eval(kind, xcur, g, sp, code, mp, edges, gs, offs, n_panels)
    if (
        not (math.isfinite(fpre) and math.isfinite(fcur))
        or fpre == 0.0
        or fcur == 0.0
        or (fpre < 0.0) == (fcur < 0.0)
    ):
        return _FALLBACK, 0.0
    for _ in range(_ITER):
        if fpre != 0.0 and fcur != 0.0 and (fpre < 0.0) != (fcur < 0.0):
            xblk = xpre
            fblk = fpre
            spre = scur = xcur - xpre
        if abs(fblk) < abs(fcur):
            xpre = xcur
            xcur = xblk
            xblk = xpre
            fpre = fcur
            fcur = fblk
            fblk = fpre
        delta = (xtol + _RTOL * abs(xcur)) / 2
        sbis = (xblk - xcur) / 2
        if fcur == 0.0 or abs(sbis) < delta:
            return _FOUND, xcur
        if abs(spre) > delta and abs(fcur) < abs(fpre):
            if xpre == xblk:  # interpolate
                stry = -fcur * (xcur - xpre) / (fcur - fpre)
            else:  # extrapolate
                dpre = (fpre - fcur) / (xpre - xcur)
                dblk = (fblk - fcur) / (xblk - xcur)
                stry = -fcur * (fblk * dblk - fpre * dpre) / (dblk * dpre * (fblk - fpre))
            if 2 * abs(stry) < min(abs(spre), 3 * abs(sbis) - delta):  # good short step
                spre = scur
                scur = stry
            else:  # bisect
                spre = sbis
                scur = sbis
        else:  # bisect
            spre = sbis
            scur = sbis
        xpre = xcur
        fpre = fcur
        if abs(scur) > delta:
            xcur += scur
        else:
            xcur += delta if sbis > 0 else -delta
        fcur = _eval(kind, xcur, g, sp, code, mp, edges, gs, offs, n_panels)
        if math.isnan(fcur):
            return _FALLBACK, 0.0
    return _FALLBACK, 0.0


_NO_ARR1 = np.zeros(1)
_NO_ARR2 = np.zeros((1, 2))
_NO_ARR3 = np.zeros((1, 1, 1))


@njit(cache=True)
def _pieces(g, u0, u1, out):
    """``sliding_exact._ExpTrig.pieces`` into out; returns the number of points."""
    k, alpha, beta = g[0], g[1], g[2]
    lo, hi = min(u0, u1), max(u0, u1)
    base = math.atan2(alpha - k * beta, beta + k * alpha)
    out[0] = u0
    m = 1
    for n in range(-2, 3):
        c = base + n * math.pi
        if lo < c < hi:
            out[m] = c
            m += 1
    if u1 < u0:  # in the order of travel
        out[1:m] = out[1:m][::-1].copy()
    out[m] = u1
    return m + 1


@njit(cache=True)
def first_fall(g, u0, u1):
    """``sliding_exact._first_fall`` on the closed form g = (k, alpha, beta, theta_r,
    g_r, P): (status, theta); status _NO_ROOT (None), _FOUND or _FALLBACK."""
    pts = np.empty(7)
    m = _pieces(g, u0, u1, pts)
    for i in range(m - 1):
        a, b = pts[i], pts[i + 1]
        ga, gb = _exptrig(a, g), _exptrig(b, g)
        if ga > 0.0 >= gb:
            return _brent(0, a, b, 1e-15, g, _NO_ARR1, 0, _NO_ARR1, _NO_ARR2, _NO_ARR3, _NO_ARR2, 0)
        if i == 0 and ga <= 0.0 and gb <= ga:
            return _FOUND, a
    return _NO_ROOT, 0.0


@njit(cache=True)
def critical_points(slope, w2, th_h):
    """``sliding_exact._critical_points``: rows (theta_c, W, W'') of the zeros of
    dW/dtheta (the closed form ``slope``) on [-th_h, th_h]; ok False: Python path."""
    pts = np.empty(7)
    m = _pieces(slope, -th_h, th_h, pts)
    out = np.empty((m, 3))
    count = 0
    k, alpha, beta, thr, big_p = slope[0], slope[1], slope[2], slope[3], slope[5]
    for i in range(m - 1):
        a, b = pts[i], pts[i + 1]
        ga, gb = _exptrig(a, slope), _exptrig(b, slope)
        if ga == 0.0:
            c = a
        elif gb == 0.0:
            c = b
        elif (ga > 0.0) != (gb > 0.0):
            status, c = _brent(
                0, a, b, 1e-15, slope, _NO_ARR1, 0, _NO_ARR1, _NO_ARR2, _NO_ARR3, _NO_ARR2, 0
            )
            if status != _FOUND:
                return False, out[:0]
        else:
            continue
        out[count, 0] = c
        out[count, 1] = _exptrig(c, w2)
        out[count, 2] = (
            k * big_p * math.exp(k * (c - thr)) + alpha * math.cos(c) - beta * math.sin(c)
        )
        count += 1
    return True, out[:count]


@njit(cache=True)
def _slip_node(x, ints_sin, ints_cos, sp, code, mp, wp):
    """``sliding_exact.SlideDense.slip_at`` at one scan point, given the leg's integrals
    there (the same operations as the numpy version, element by element)."""
    w = sp[1] * math.sqrt(max(_w2(_offset(code, x, mp), wp), 0.0))
    i_sin, i_cos = sp[2] + ints_sin, sp[3] + ints_cos
    om = sp[5] + ((i_sin + sp[4] * i_cos) - (w - sp[6])) / (2.0 * sp[7])
    return sp[8] * (w - 0.5 * om)


@njit(cache=True)
def stick(sp, code, mp, wp, edges, gs, offs, n_panels, xs, at, total):
    """``sliding_exact._stick``: the slip scanned at x = 0, at the nodes of every panel
    and at x = 1, and its first fall (a positive point, then a non-positive one) located
    by Brent's method. Returns (status, x): _NO_ROOT, _FOUND or _FALLBACK."""
    prev_x = 0.0
    prev = _slip_node(0.0, 0.0, 0.0, sp, code, mp, wp)
    n = xs.shape[1]
    for p in range(n_panels + 1):
        for i in range(n if p < n_panels else 1):
            if p < n_panels:
                x, v = xs[p, i], _slip_node(xs[p, i], at[p, 1, i], at[p, 2, i], sp, code, mp, wp)
            else:
                x, v = 1.0, _slip_node(1.0, total[1], total[2], sp, code, mp, wp)
            if prev > 0.0 and v <= 0.0:
                return _brent(1, prev_x, x, 1e-15, wp, sp, code, mp, edges, gs, offs, n_panels)
            prev_x, prev = x, v
    return _NO_ROOT, 0.0
