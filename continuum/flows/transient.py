r"""Transient depth-resolved flows with FiPy: the inclined plane and plane shear.

Both geometries solve the 1D momentum balance across the layer (z up from the base,
SI units)

.. math:: \rho\,\partial_t u = \partial_z \tau + \rho g \sin\alpha,
          \qquad \tau = \mu(I)\,P\,\mathrm{sign}(\dot\gamma),
          \qquad I = |\dot\gamma|\, d \sqrt{\mathcal{N}\rho_p / P},

with :math:`\dot\gamma = \partial_z u`, :math:`\rho = \phi\rho_p` and the pressure
:math:`P(z)` fixed by the geometry (no normal acceleration). The constitutive law is
the seed's (Andreotti 2007, EPL 79, 34001, eq. (6) and the quasi-local I of its last
section) or any :class:`~continuum.laws.rheology.FrictionLaw`.

Inclined plane (:func:`solve_incline_transient`): no slip at z = 0. The modified
pressure :math:`P = \rho g (h - z + d)\cos\alpha` (physics notes, "Modified
pressure") comes with the traction :math:`\tau(h) = \rho g d \sin\alpha` at the free
surface, so that :math:`\tau/P = \tan\alpha` at every depth in steady flow, as in
the steady model; the hydrostatic option uses :math:`P = \rho g (h - z)\cos\alpha`
and a stress-free surface.

Plane shear (:func:`solve_shear_transient`): no slip on the fixed wall z = 0; the top
wall z = D moves at V or is driven at the shear stress :math:`\tau_w` under the normal
pressure :math:`P_w`; with gravity across the gap :math:`P = P_w + \rho g (D - z)`.

Momentum balance: the finite-volume fluxes telescope, so at every converged step
:math:`\frac{d}{dt}\int_0^h \rho u\,dz = \rho g h\sin\alpha + \tau(h) - \tau_b`,
with :math:`\tau(h) = \rho g d \sin\alpha` (modified) or 0 (hydrostatic). Each step
records both sides (:class:`StepHistory`).

Where things are
----------------
* :mod:`continuum.flows.incline_transient`: the inclined-plane driver, its forcing and
  the static/flowing state of the layer (thresholds mu_s(h) and mu_d(h): hysteresis);
* :mod:`continuum.flows.shear_transient`: the plane-shear driver;
* :mod:`continuum.flows.column`: the implicit momentum column (FiPy mesh, constitutive
  law at the faces, residual, exact Newton on FiPy's probed stencil, line search,
  regularisation);
* :mod:`continuum.flows.stepping`: the implicit step, the time-step rule, the recorder
  of diagnostics and snapshots, the result;
* :mod:`continuum.flows.transient_types`: options, results, status words, SlopeRamp.

This module re-exports the public names, so ``from continuum.flows.transient import
solve_incline_transient`` keeps working.
"""

from continuum.flows.incline_transient import incline_pressure_faces, solve_incline_transient
from continuum.flows.shear_transient import shear_pressure_faces, solve_shear_transient
from continuum.flows.transient_types import (
    ARREST_FACTOR,
    CONVERGED_STATUSES,
    STATUS_MESSAGES,
    FloatArray,
    SlopeRamp,
    SnapshotCallback,
    StepHistory,
    TransientOptions,
    TransientResult,
    TransitionEvent,
)

__all__ = [
    "ARREST_FACTOR",
    "CONVERGED_STATUSES",
    "STATUS_MESSAGES",
    "FloatArray",
    "SlopeRamp",
    "SnapshotCallback",
    "StepHistory",
    "TransientOptions",
    "TransientResult",
    "TransitionEvent",
    "incline_pressure_faces",
    "shear_pressure_faces",
    "solve_incline_transient",
    "solve_shear_transient",
]
