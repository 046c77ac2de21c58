"""Float helpers shared by the compiled front kernels, numpy's semantics on scalars.

``fmin``/``fmax`` are ``np.minimum``/``np.maximum`` of two floats (a NaN propagates) and
``sign`` is ``np.sign`` of a float (+0.0 for -0.0, NaN for NaN), so that the kernels
(:mod:`continuum.fronts.hyperbolic_kernel`, :mod:`continuum.fronts.gas_kernel`,
:mod:`continuum.fronts.dense_sources_kernel`) do the numpy reference path's operations
bit for bit. The kernels inline them: each kernel module guards its numba cache against
a change of this file (:func:`core_grain.kernel_cache.flush_if_dependencies_changed`).
"""

from __future__ import annotations

from numba import njit


@njit(cache=True, error_model="numpy")
def fmin(a, b):
    """np.minimum of two floats (NaN propagates)."""
    return a if (a <= b or a != a) else b


@njit(cache=True, error_model="numpy")
def fmax(a, b):
    """np.maximum of two floats (NaN propagates)."""
    return a if (a >= b or a != a) else b


@njit(cache=True, error_model="numpy")
def sign(x):
    """np.sign of a float (+0.0 for -0.0, NaN for NaN)."""
    if x > 0.0:
        return 1.0
    if x < 0.0:
        return -1.0
    if x == 0.0:
        return 0.0
    return x
