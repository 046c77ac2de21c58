"""Compiled impact search for flights (numba): same algorithm as :func:`flight.next_impact`.

Profiling showed the pure-Python impact search to dominate gaseous ensembles and
chattering bounces (Python overhead around each small eigenvalue problem), so the same
steps -- candidate grains from the height windows, the exact linear factor after a
take-off, start grains first, then the others in x order with an exact early exit,
companion-matrix roots polished by Newton steps -- are compiled here with numba.
``flight.next_impact`` falls back to the Python version if numba is not importable, or
when the environment variable ``GRANFLOW_PURE_PYTHON=1`` asks for it.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

_NONE = -(2**62)  # "no grain" sentinel for integer arguments
_IMAG_TOL = 1e-7
_GRAZE = 1e-12  # as in flight.py: |r'| / max(1, |v|) at round-off on a start circle


@njit(cache=True)
def _quartic(qx, qy, vx, vy, mu):
    c = np.empty(5)
    c[0] = 0.25 * (mu * mu + 1.0)
    c[1] = vx * mu - vy
    c[2] = vx * vx + vy * vy + qx * mu - qy
    c[3] = 2.0 * (qx * vx + qy * vy)
    c[4] = qx * qx + qy * qy - 1.0
    return c


@njit(cache=True)
def _horner(c, deg, t):
    p = 0.0
    dp = 0.0
    for k in range(deg + 1):
        dp = dp * t + p
        p = p * t + c[k]
    return p, dp


@njit(cache=True)
def _approach(c, deg, x0, y0, vx, vy, mu, cx):
    """Earliest approaching real root t > 0 of the polynomial c[:deg+1], or inf."""
    mat = np.zeros((deg, deg))
    for k in range(deg):
        mat[0, k] = -c[k + 1] / c[0]
    for k in range(deg - 1):
        mat[k + 1, k] = 1.0
    roots = np.linalg.eigvals(mat.astype(np.complex128))
    best = np.inf
    for r in roots:
        if abs(r.imag) > _IMAG_TOL * max(1.0, abs(r.real)):
            continue
        t = r.real
        for _ in range(4):
            p, dp = _horner(c, deg, t)
            if dp == 0.0:
                break
            step = p / dp
            t -= step
            if abs(step) <= 1e-16 * max(1.0, abs(t)):
                break
        if not (1e-14 < t < best):
            continue
        x = x0 + vx * t + 0.5 * mu * t * t
        y = y0 + vy * t - 0.5 * t * t
        if (x - cx) * (vx + mu * t) + y * (vy - t) >= 0.0 or y <= 0.0:
            continue
        best = t
    return best


@njit(cache=True)
def _reach_time(x0, vx, mu, x_target):
    d = x_target - x0
    if d <= 0.0:
        return 0.0
    den = vx + math.sqrt(vx * vx + 2.0 * mu * d)
    return 2.0 * d / den if den > 0.0 else np.inf


@njit(cache=True)
def _in_ranges(n, r_lo, r_hi, nwin):
    for k in range(nwin):  # noqa: SIM110 - numba compiles no generator expressions
        if r_lo[k] <= n <= r_hi[k]:
            return True
    return False


@njit(cache=True)
def _visit(n, x0, y0, vx, vy, mu, lam, t_low, forward, start_a, start_b, osculating, best):
    """Test grain n; True when no later grain (in x order) can be hit earlier."""
    if n in (start_a, start_b, osculating):
        return False
    best_t = best[0]
    if forward and best_t < _reach_time(x0, vx, mu, n * lam - 1.0):
        return True  # later grains are reached only after the impact already found
    # The path up to the earliest impact found, or up to t_low if none yet (below the
    # hollows' height it must have hit the line), stays in the box [xmin, xmax] x
    # [y_lo, inf): a grain whose circle (with 1e-9 of slack) misses the box is not solved.
    tb = min(best_t, t_low)
    xa, xb = x0, x0 + vx * tb + 0.5 * mu * tb * tb
    xmin, xmax = min(xa, xb), max(xa, xb)
    if mu > 0.0 and 0.0 < -vx < tb * mu:
        tv = -vx / mu
        xv = x0 + vx * tv + 0.5 * mu * tv * tv
        xmin, xmax = min(xmin, xv), max(xmax, xv)
    y_lo = max(min(y0, y0 + vy * tb - 0.5 * tb * tb), 0.0)
    dx = max(0.0, max(xmin - n * lam, n * lam - xmax))
    if dx * dx + y_lo * y_lo >= 1.0 + 1e-9:
        return False
    c = _quartic(x0 - n * lam, y0, vx, vy, mu)
    t = _approach(c, 4, x0, y0, vx, vy, mu, n * lam)
    if t < best_t:
        best[0], best[1] = t, n
    return False


@njit(cache=True)
def next_impact_kernel(x0, y0, vx, vy, mu, lam, start_a, start_b, osculating):
    """(time, grain) of the first impact; start grains and osculating as in flight.py."""
    y_h = math.sqrt(max(1.0 - 0.25 * lam * lam, 0.0))
    t_low = vy + math.sqrt(vy * vy + 2.0 * max(y0 - y_h, 0.0))
    disc = vy * vy + 2.0 * (y0 - 1.0)
    nwin = 0
    wa = np.zeros(2)
    wb = np.zeros(2)
    if disc <= 0.0:
        wa[0], wb[0], nwin = 0.0, t_low, 1
    else:
        t_up, t_down = vy - math.sqrt(disc), vy + math.sqrt(disc)
        if t_up > 0.0:
            wa[nwin], wb[nwin] = 0.0, t_up
            nwin += 1
        wa[nwin], wb[nwin] = max(t_down, 0.0), t_low
        nwin += 1
    # candidate grains: one contiguous index range per window (never merged: between the
    # windows a long flight passes high above many grains)
    r_lo = np.zeros(2, dtype=np.int64)
    r_hi = np.zeros(2, dtype=np.int64)
    for k in range(nwin):
        ta, tb = wa[k], wb[k]
        xa = x0 + vx * ta + 0.5 * mu * ta * ta
        xb = x0 + vx * tb + 0.5 * mu * tb * tb
        xmin, xmax = min(xa, xb), max(xa, xb)
        if mu > 0.0 and ta * mu < -vx < tb * mu:
            tv = -vx / mu
            xv = x0 + vx * tv + 0.5 * mu * tv * tv
            xmin, xmax = min(xmin, xv), max(xmax, xv)
        r_lo[k] = math.floor((xmin - 1.0) / lam)
        r_hi[k] = math.ceil((xmax + 1.0) / lam)
    if nwin == 2 and r_lo[1] <= r_hi[0] and r_lo[0] <= r_hi[1]:  # overlapping: merge
        r_lo[0], r_hi[0] = min(r_lo[0], r_lo[1]), max(r_hi[0], r_hi[1])
        nwin = 1
    best_t = np.inf
    best_n = -1
    best = np.empty(2)  # (time, grain) of the earliest impact so far, updated by _visit
    if osculating != _NONE and _in_ranges(osculating, r_lo, r_hi, nwin):
        c = _quartic(x0 - osculating * lam, y0, vx, vy, mu)
        t = -c[1] / c[0]
        if t > 1e-14:
            x = x0 + vx * t + 0.5 * mu * t * t
            y = y0 + vy * t - 0.5 * t * t
            if (x - osculating * lam) * (vx + mu * t) + y * (vy - t) < 0.0 and y > 0.0:
                best_t, best_n = t, osculating
    for n in (start_a, start_b):  # the grains the flight starts on: deflated cubics
        if n in (_NONE, osculating) or not _in_ranges(n, r_lo, r_hi, nwin):
            continue
        c = _quartic(x0 - n * lam, y0, vx, vy, mu)
        # a grazing start (r' = c[3] / 2 at round-off): t = 0 is a double root
        graze = abs(c[3]) <= 2.0 * _GRAZE * max(1.0, math.hypot(vx, vy))
        t = _approach(c, 2 if graze else 3, x0, y0, vx, vy, mu, n * lam)
        if t < best_t:
            best_t, best_n = t, n
    best[0], best[1] = best_t, best_n
    forward = vx >= 0.0 and mu >= 0.0
    stop = False
    for w in range(nwin):
        if stop:
            break
        for n in range(r_lo[w], r_hi[w] + 1):  # ascending x: the order of arrival forward
            stop = _visit(
                n, x0, y0, vx, vy, mu, lam, t_low, forward, start_a, start_b, osculating, best
            )
            if stop:
                break
    return best[0], int(best[1])
