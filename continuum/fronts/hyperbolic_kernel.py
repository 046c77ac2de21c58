r"""Compiled hyperbolic operator of the front solver (numba): same arithmetic as the numpy
:meth:`continuum.fronts.scheme.Solver.rhs`, one pass over the cells instead of ~80 numpy
calls (their overhead on 2,000 cells was most of the operator's cost, issue 13).

The operator (docs/fronts.md, section 4): ghost cells by the boundary conditions, MUSCL
minmod face values of h, u and the free surface eta = h + b, HLL fluxes between the
states of the hydrostatic reconstruction :math:`h^* = \max(0, h + b - \max(b_L, b_R))`
(Audusse et al. 2004, SIAM J. Sci. Comput. 25, 2050) with their centred bed source, and

.. math:: \partial_t h = -\frac{F_{i+1/2} - F_{i-1/2}}{\Delta x},\qquad
          \partial_t q = -\frac{G^-_{i+1/2} - G^+_{i-1/2}}{\Delta x}
          + \frac{S_i}{\Delta x} + g' \tan\alpha\, h_i .

Units: d, sqrt(g d), sqrt(d/g). Every operation is the numpy version's, in its order
(no fastmath, no fused multiply-add), so the result is the same to the last bit
(tests/continuum/test_front_kernels.py). ``continuum.fronts.scheme`` uses it unless
numba is missing or GRANFLOW_PURE_PYTHON=1.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

import continuum.fronts.kernel_math as _dep
from continuum.fronts.kernel_math import fmax, fmin
from core_grain.kernel_cache import flush_if_dependencies_changed, module_kernels

#: Boundary codes of :func:`rhs_kernel` (scheme.Boundaries.left / .right).
LEFT_CODES = {"wall": 0, "inflow": 1, "outflow": 2}
RIGHT_CODES = {"wall": 0, "outflow": 1}


@njit(cache=True, error_model="numpy")
def _minmod(a, b):
    if a * b > 0.0:
        m = fmin(abs(a), abs(b))
        return m if a > 0.0 else -m
    return 0.0


@njit(cache=True, error_model="numpy")
def _padded(h, u, b, left, h_in, u_in, right):
    """h, u, b with two ghost cells each side (scheme.Solver._ghost)."""
    n = h.size
    hp = np.empty(n + 4)
    up = np.empty(n + 4)
    bp = np.empty(n + 4)
    hp[2:-2] = h
    up[2:-2] = u
    bp[2:-2] = b
    if left == 1:  # inflow: the mass flux h_in u_in through a ghost state
        hg = h[0] if h[0] > 0.5 * h_in else h_in
        ug = h_in * u_in / hg if hg > 0.0 else 0.0
        for k in range(2):
            hp[k], up[k], bp[k] = hg, ug, b[0]
    elif left == 0:  # wall: mirror
        for k in range(2):
            hp[k], up[k], bp[k] = h[1 - k], -u[1 - k], b[1 - k]
    else:
        for k in range(2):
            hp[k], up[k], bp[k] = h[0], u[0], b[0]
    if right == 0:
        for k in range(2):
            hp[n + 2 + k], up[n + 2 + k], bp[n + 2 + k] = h[n - 1 - k], -u[n - 1 - k], b[n - 1 - k]
    else:
        for k in range(2):
            hp[n + 2 + k], up[n + 2 + k], bp[n + 2 + k] = h[n - 1], u[n - 1], b[n - 1]
    return hp, up, bp


@njit(cache=True, error_model="numpy")
def rhs_kernel(h, q, b, g, tan, dx, order, h_dry, left, h_in, u_in, right, dh, dq, fh):
    """dh/dt, dq/dt (written into dh, dq, n values) and the n + 1 face mass fluxes (into
    fh) of the hyperbolic part with slope gravity; ``left``/``right`` are the codes of
    :data:`LEFT_CODES`/:data:`RIGHT_CODES`."""
    n = h.size
    u = np.empty(n)
    for i in range(n):
        u[i] = 0.0 if h[i] <= h_dry else q[i] / h[i]
    hp, up, bp = _padded(h, u, b, left, h_in, u_in, right)
    m = n + 2  # face values of the padded cells 1..n+2
    h_m = np.empty(m)
    h_p = np.empty(m)
    u_m = np.empty(m)
    u_p = np.empty(m)
    b_m = np.empty(m)
    b_p = np.empty(m)
    for j in range(m):
        c = j + 1
        hc, uc, ec = hp[c], up[c], hp[c] + bp[c]
        if order == 2:
            sh = _minmod(hp[c] - hp[c - 1], hp[c + 1] - hp[c])
            su = _minmod(up[c] - up[c - 1], up[c + 1] - up[c])
            se = _minmod(ec - (hp[c - 1] + bp[c - 1]), (hp[c + 1] + bp[c + 1]) - ec)
            if not hc > h_dry:
                su = 0.0
        else:
            sh = su = se = 0.0
        h_m[j], h_p[j] = hc - 0.5 * sh, hc + 0.5 * sh
        u_m[j], u_p[j] = uc - 0.5 * su, uc + 0.5 * su
        b_m[j], b_p[j] = (ec - 0.5 * se) - h_m[j], (ec + 0.5 * se) - h_p[j]
    fq_left = np.empty(n + 1)
    fq_right = np.empty(n + 1)
    half_g = 0.5 * g
    for k in range(n + 1):
        hl, ul, bl = h_p[k], u_p[k], b_p[k]
        hr, ur, br = h_m[k + 1], u_m[k + 1], b_m[k + 1]
        bstar = fmax(bl, br)
        hls = fmax(0.0, hl + bl - bstar)
        hrs = fmax(0.0, hr + br - bstar)
        f_h, f_q = _hll(hls, ul, hrs, ur, g)
        fh[k] = f_h
        fq_left[k] = f_q + half_g * (hl * hl - hls * hls)
        fq_right[k] = f_q + half_g * (hr * hr - hrs * hrs)
    gt = g * tan
    for i in range(n):
        sc = half_g * (h_m[i + 1] + h_p[i + 1]) * (b_m[i + 1] - b_p[i + 1])
        dh[i] = -(fh[i + 1] - fh[i]) / dx
        dq[i] = -(fq_left[i + 1] - fq_right[i]) / dx + sc / dx + gt * h[i]


@njit(cache=True, error_model="numpy")
def _hll(hl, ul, hr, ur, g):
    """HLL flux (mass, momentum) with wet/dry wave speeds (scheme._hll, one face)."""
    cl, cr = math.sqrt(g * hl), math.sqrt(g * hr)
    dry_l, dry_r = hl <= 0.0, hr <= 0.0
    if dry_l:
        sl = ur - 2.0 * cr
    elif dry_r:
        sl = ul - cl
    else:
        sl = fmin(ul - cl, ur - cr)
    if dry_r:
        sr = ul + 2.0 * cl
    elif dry_l:
        sr = ur + cr
    else:
        sr = fmax(ul + cl, ur + cr)
    slm = fmin(sl, 0.0)
    srp = fmax(sr, 0.0)
    qlv, qrv = hl * ul, hr * ur
    half_g = 0.5 * g
    fl_q = qlv * ul + half_g * hl * hl
    fr_q = qrv * ur + half_g * hr * hr
    den = srp - slm
    if not den > 0.0:
        den = 1.0
    prod = slm * srp
    fh = (srp * qlv - slm * qrv + prod * (hr - hl)) / den
    fq = (srp * fl_q - slm * fr_q + prod * (qrv - qlv)) / den
    return fh, fq


# the kernels above inline kernel_math.py: a cache compiled against an older version of it
# must not be served (core_grain.kernel_cache)
flush_if_dependencies_changed(
    module_kernels(globals(), __name__), [_dep.__file__], "hyperbolic_kernel"
)
