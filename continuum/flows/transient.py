"""Transient depth-resolved flows: re-exports of :mod:`continuum.flows.column`.

The solvers are being split into modules named for what they model; this module keeps
every public name importable from ``continuum.flows.transient``.
"""

from continuum.flows.column import (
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
    incline_pressure_faces,
    shear_pressure_faces,
    solve_incline_transient,
    solve_shear_transient,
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
