"""transitions_many: the same transitions on any number of processes, options passed on."""

import dataclasses

import numpy as np
import pytest

from core_grain.params import GrainParams
from core_grain.sweeps import transitions_many
from core_grain.transition_points import transitions

POINTS = [GrainParams(e=0.0, f=0.0), GrainParams(e=0.0, f=0.0, lam=1.2)]


def _numbers(t):
    return np.array([v for v in dataclasses.astuple(t) if isinstance(v, float)])


def test_two_processes_equal_one_bit_for_bit_and_options_reach_each_call():
    calls = []
    serial = transitions_many(POINTS, lambda k, n: calls.append((k, n)), tol_mu=1e-4, n_fit=4)
    parallel = transitions_many(POINTS, workers=2, tol_mu=1e-4, n_fit=4)
    assert calls == [(1, 2), (2, 2)]
    for a, b in zip(serial, parallel, strict=True):
        assert a.status == b.status == "converged"
        assert a.tol_mu == 1e-4  # the option reached transitions()
        np.testing.assert_array_equal(_numbers(a), _numbers(b))
    # and the serial path is transitions() itself
    direct = transitions(POINTS[1], tol_mu=1e-4, n_fit=4)
    np.testing.assert_array_equal(_numbers(direct), _numbers(serial[1]))
    assert serial[1].mu_s > serial[0].mu_s  # lam = 1.2 sits deeper: larger mu_s


@pytest.mark.parametrize("workers", [0, -1, 1.5])
def test_bad_worker_count_names_the_parameter(workers):
    with pytest.raises(ValueError, match="workers"):
        transitions_many(POINTS, workers=workers)
