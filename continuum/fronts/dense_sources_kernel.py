r"""Compiled source steps of the dense layer (numba): the implicit basal friction with the
Coulomb stop and the arrest (scheme.py, steps 2-3), and the grain interface exchange of
the three-layer model (:meth:`ThreeLayerSolver._grain_exchange`). Same arithmetic as the
numpy versions, one pass over the cells instead of ~150 numpy calls a step (their
overhead on 2,000 cells, issue 13).

* Friction (docs/fronts.md, section 4): w = |u| solves, in each moving cell,

  .. math:: w + a\min\{\mu_d(h) + \mu_I(w/g_s) - \mu_I(0),\ \mu_\infty\} = |u^*|,
            \qquad a = \Delta t\, g',\quad g_s = \sqrt{\phi g'/N}\,G(h),

  by the safeguarded Newton of :class:`continuum.fronts.scheme._ImplicitFriction`, every
  cell iterated until all have converged (as the vectorised version); a wet cell with
  :math:`|u^*| \le a\mu_d(h)` stops, and a stopped layer joins the bed.
* Exchange (docs/fronts_three_layer.md, section 3.4): deposition
  :math:`D = k_x U_b (\mu_d - \mu_i)_+ / (\tau_0(\mu_d - \mu_i)_+ + k)`, erosion
  :math:`E = k_x \chi(h) U_b (k - v_c(\mu_i))_+` where :math:`\mu_i > \mu_d`, capped by the
  momentum bound :math:`g' h(\mu_\infty - \mu_b)_+/|u|` below mu_s(b), rates frozen over dt
  and clipped to the bed and the layer (:mod:`continuum.fronts.interface`). Compiled
  for the bound deposition (``GrainExchange.trap_time`` None, the default); the single
  grain's trapping table (``deposition="grain"``) keeps the numpy rates.

The friction law mu_I(I) is compiled for the seed's eq. (6) (``ExponentialLaw``, code 0)
and Jop's law (``JopLaw``, code 1); the solver keeps the numpy path for any other law.
The thickness laws mu_d(h), mu_s(b) are evaluated by numpy in the caller and passed as
arrays. Units: d, sqrt(g d), sqrt(d/g). Every operation is the numpy version's, in its
order (no fastmath, no fused multiply-add), so the result is the same to the last bit
(tests/continuum/test_front_kernels.py).

Reference: Andreotti 2007, EPL 79, 34001 (eq. (6); hysteresis between mu_d and mu_s);
Jop, Forterre & Pouliquen 2006, Nature 441, 727.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

import continuum.fronts.kernel_math as _dep
from continuum.fronts.kernel_math import fmax, fmin, sign
from core_grain.kernel_cache import flush_if_dependencies_changed, module_kernels

EXPONENTIAL, JOP = 0, 1


@njit(cache=True, error_model="numpy")
def _clip(x, lo, hi):
    """np.clip of a float."""
    return fmin(fmax(x, lo), hi)


@njit(cache=True, error_model="numpy")
def law_mu(kind, p0, p1, p2, i):
    """mu_I(I): eq. (6) mu_d + dmu exp(-I_d / I) (p = mu_d, dmu, I_d) or Jop
    mu_s + (mu_2 - mu_s) I / (I_0 + I) (p = mu_s, mu_2, I_0)."""
    if kind == EXPONENTIAL:
        x = math.exp(-p2 / i) if i > 0.0 else 0.0
        return p0 + p1 * x
    ii = fmax(i, 0.0)
    return p0 + (p1 - p0) * ii / (p2 + ii)


@njit(cache=True, error_model="numpy")
def law_dmu_di(kind, p0, p1, p2, i):
    """d mu_I / dI of :func:`law_mu` (ExponentialLaw.dmu_di, JopLaw.dmu_di)."""
    if kind == EXPONENTIAL:
        safe = i if i > 0.0 else 1.0
        x = fmin(p2 / safe, 700.0)
        out = p1 / p2 * (x * x) * math.exp(-x)
        return out if (i > 0.0 and x < 700.0) else 0.0
    ii = fmax(i, 0.0)
    s = p2 + ii
    return (p1 - p0) * p2 / (s * s)


@njit(cache=True, error_model="numpy")
def law_inverse(kind, p0, p1, p2, mu):
    """I(mu) of :func:`law_mu` below its maximum (ExponentialLaw/JopLaw.inverse)."""
    if kind == EXPONENTIAL:
        x = _clip((mu - p0) / p1, 0.0, 1.0)
        return p2 / math.log(1.0 / x) if x > 0.0 else 0.0
    x = fmax(mu - p0, 0.0)
    return p2 * x / (p1 - p0 - x)


@njit(cache=True, error_model="numpy")
def shape(h, hydrostatic):
    """G(h) of continuum.fronts.model.shape_function."""
    hh = fmax(h, 0.0)
    if hydrostatic:
        return 0.4 * hh**1.5
    if hh < 1e-4:
        return hh / 2.0 + (hh * hh) / 6.0 - hh**3.0 / 32.0
    p1 = hh + 1.0
    p15 = p1 * math.sqrt(p1)
    return (2.0 / 3.0) * (p15 - 0.4 / hh * (p1 * p15 - 1.0))


@njit(cache=True, error_model="numpy")
def _newton(um, mud, gs, a, mu_inf, iterations, law):
    """w of the moving cells (_ImplicitFriction.guess then .solve); 1 if the guess's
    law inverse is out of its range (the numpy path raises there), else 0."""
    kind, p0, p1, p2, mu_min, mu_max = law
    nm = um.size
    lo = np.empty(nm)
    hi = np.empty(nm)
    x = np.empty(nm)
    mu_top = 0.999999 * (mu_inf - mu_min)
    mu_cap = mu_max * (1 - 1e-12)
    for k in range(nm):
        lo[k] = fmax(um[k] - a * mu_inf, 0.0)
        hi[k] = fmax(um[k] - a * mud[k], 0.0)
        # the better of explicit friction at |u*| and the inverse law at |u*| / a
        fr = fmin(mud[k] + law_mu(kind, p0, p1, p2, um[k] / gs[k]) - mu_min, mu_inf)
        x1 = _clip(um[k] - a * fr, lo[k], hi[k])
        mu_t = _clip(um[k] / a - mud[k], 0.0, mu_top) + mu_min
        m_in = fmin(mu_t, mu_cap)
        if not (math.isfinite(m_in) and m_in < mu_max):
            return x, 1
        x2 = _clip(gs[k] * law_inverse(kind, p0, p1, p2, m_in), lo[k], hi[k])
        r1 = x1 + a * fmin(mud[k] + law_mu(kind, p0, p1, p2, x1 / gs[k]) - mu_min, mu_inf)
        r2 = x2 + a * fmin(mud[k] + law_mu(kind, p0, p1, p2, x2 / gs[k]) - mu_min, mu_inf)
        x[k] = x1 if abs(r1 - um[k]) <= abs(r2 - um[k]) else x2
    f = np.empty(nm)
    capped = np.empty(nm, dtype=np.bool_)
    for _ in range(iterations):
        done = True
        for k in range(nm):
            mu = mud[k] + law_mu(kind, p0, p1, p2, x[k] / gs[k]) - mu_min
            capped[k] = mu >= mu_inf
            f[k] = x[k] + a * fmin(mu, mu_inf) - um[k]
            done = done and abs(f[k]) <= 1e-14 * um[k]
        if done:
            break
        for k in range(nm):
            if f[k] < 0.0:
                lo[k] = x[k]
            if f[k] > 0.0:
                hi[k] = x[k]
            i = x[k] / gs[k]
            fp = 1.0 + (0.0 if capped[k] else a * law_dmu_di(kind, p0, p1, p2, i) / gs[k])
            xn = x[k] - f[k] / fp
            x[k] = 0.5 * (lo[k] + hi[k]) if (xn < lo[k] or xn > hi[k]) else xn
    return x, 0


@njit(cache=True, error_model="numpy")
def friction_arrest(h, q, b, mud, dt, setup, law):
    """Steps 2-3: the new (h, q, b) after the implicit friction and the arrest, and a
    status (0; 1: the numpy path must be taken, see :func:`_newton`).

    ``mud`` is mu_d(h) per cell; ``setup`` = (g', h_dry, Newton iterations, mu_inf,
    sqrt(phi g'/N), hydrostatic (0/1)); ``law`` = (code, p0, p1, p2, mu_min, mu_max).
    """
    g, h_dry, iterations, mu_inf, speed_factor, hydrostatic = setup
    n = h.size
    a = dt * g
    qn = np.zeros(n)
    idx = np.empty(n, dtype=np.int64)
    nm = 0
    for i in range(n):
        if h[i] > h_dry and abs(q[i] / h[i]) > a * mud[i]:
            idx[nm] = i
            nm += 1
    w = np.zeros(n)
    if nm > 0:
        um = np.empty(nm)
        md = np.empty(nm)
        gs = np.empty(nm)
        for k in range(nm):
            i = idx[k]
            um[k] = abs(q[i] / h[i])
            md[k] = mud[i]
            gk = speed_factor * shape(h[i], hydrostatic)
            gs[k] = gk if gk > 0.0 else 1e-300
        x, status = _newton(um, md, gs, a, mu_inf, iterations, law)
        if status != 0:
            return h, q, b, status
        for k in range(nm):
            w[idx[k]] = x[k]
    hn = h.copy()
    bn = b.copy()
    for i in range(n):
        if h[i] > h_dry:
            qn[i] = sign(q[i] / h[i]) * w[i] * h[i]
        if h[i] > 0.0 and qn[i] == 0.0:  # arrest: a stopped layer joins the bed
            bn[i] = b[i] + h[i]
            hn[i] = 0.0
    return hn, qn, bn, 0


@njit(cache=True, error_model="numpy")
def grain_exchange(h, q, b, mud, mu_s, dt, setup, law):
    """The grain interface exchange, in place on (h, q, b) (ThreeLayerSolver._grain_exchange).

    ``mud`` is mu_d(h), ``mu_s`` mu_s(b) per cell; ``setup`` = (g', h_dry, tan alpha, dx,
    mu_inf, sqrt(phi g'/N), hydrostatic (0/1), phi g', N, k_x, h_e, momentum bound (0/1)).
    """
    g, h_dry, tan, dx, mu_inf, speed_factor, hydrostatic, phi_g, n_eff, factor, h_e, bound = setup
    kind, p0, p1, p2, mu_min, mu_max = law
    n = h.size
    slope = np.empty(n)
    for i in range(n):  # tan(beta_b) = tan(alpha) - db/dx, downstream difference
        nxt = b[i + 1] if i + 1 < n else b[i]
        slope[i] = tan - (nxt - b[i]) / dx
    exc_inf = mu_max - mu_min
    for i in range(n):
        hi = h[i]
        if not hi > 0.0:
            continue
        u = q[i] / hi if hi > h_dry else 0.0
        w = abs(u)
        gi = shape(hi, hydrostatic) * speed_factor
        inert = w / gi if gi > 0.0 else (math.inf if w > 0.0 else 0.0)
        if math.isfinite(inert):
            mu_b = fmin(mud[i] + (law_mu(kind, p0, p1, p2, inert) - mu_min), mu_inf)
        else:
            mu_b = fmin(mud[i] + exc_inf, mu_inf)
            inert = 0.0
        hh = fmax(hi, 0.0)
        mu_i = (hh * mu_b + slope[i]) / (hh + 1.0)
        ub = math.sqrt(phi_g * (hi + 1.0) / n_eff)
        # the kick speed of the grain one diameter above the bed (three_layer.kick_speed)
        z = fmin(hh, 1.0)
        p1h = hh + 1.0
        kick = (2.0 / 3.0) * inert * (p1h**1.5 - (p1h - z) ** 1.5) / math.sqrt(p1h)
        # deposition and erosion rates (interface.GrainExchange.rates)
        th = math.atan(mu_s[i])
        tau0 = math.sqrt(2.0 * (1.0 - math.cos(th)))
        under = fmax(mud[i] - mu_i, 0.0)
        dep = factor * ub * under / (tau0 * under + kick + 1e-300)
        if mu_i >= math.tan(th):
            v_c = 0.0
        else:
            barrier = math.sqrt(1.0 + mu_i * mu_i) - math.cos(th) - mu_i * math.sin(th)
            v_c = math.sqrt(2.0 * fmax(barrier, 0.0))
        push = fmax(kick - v_c, 0.0)
        if mu_i > mud[i]:
            ramp = _clip(2.0 * hh / h_e - 1.0, 0.0, 1.0)
            ero = factor * ramp * ub * push
        else:
            ero = 0.0
        if bound and mu_i < mu_s[i]:
            room = g * hh * fmax(mu_inf - mu_b, 0.0)
            ero = fmin(ero, room / w if w > 0.0 else math.inf)
        ero = fmin(ero * dt, b[i])
        dep = fmin(dep * dt, hi)
        h_new = hi + ero - dep
        if dep > 0.0:
            q[i] = u * h_new
        b[i] = b[i] - ero + dep
        h[i] = h_new


# the kernels above inline kernel_math.py: a cache compiled against an older version of it
# must not be served (core_grain.kernel_cache)
flush_if_dependencies_changed(
    module_kernels(globals(), __name__), [_dep.__file__], "dense_sources_kernel"
)
