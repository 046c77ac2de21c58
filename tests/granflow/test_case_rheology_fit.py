"""The rheology_fit case (seed fig. 5a on LAMMPS data) and its data tables."""

import importlib.util
import math
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from continuum.laws.fitting import fit_law
from granflow.io.friction_data import load_friction_data

ROOT = Path(__file__).resolve().parents[2]


def load_module(path: Path):
    spec = importlib.util.spec_from_file_location(path.stem + "_under_test", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses resolve annotations through sys.modules
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def case():
    return load_module(ROOT / "cases" / "rheology_fit" / "run.py")


def test_case_runs_checks_and_plots(case):
    result = case.run(quick=True)
    case.check(result)
    fig = case.plot(result)
    assert len(fig.axes) == 2


def test_case_check_can_fail(case):
    # a law that saturates below tan(25 deg) must be rejected by check()
    result = case.run(quick=True)
    bad = fit_law(result.bulk.i, result.bulk.mu * 0.5, result.bulk.sigma)
    with pytest.raises(AssertionError):
        case.check(replace(result, bulk_fits={"exponential": bad}))


def test_tables_are_what_the_script_makes(tmp_path):
    make = load_module(ROOT / "cases" / "data" / "make_lammps_friction.py")
    for path in make.main(tmp_path):
        committed = ROOT / "cases" / "data" / path.name
        assert path.read_text() == committed.read_text(), f"regenerate {committed.name}"


def test_tables_selection_and_sigma():
    full = load_friction_data(ROOT / "cases" / "data" / "lammps_chute_mu_I.csv")
    bulk = load_friction_data(ROOT / "cases" / "data" / "lammps_chute_mu_I_bulk.csv")
    assert full.series_names == bulk.series_names == ("theta21", "theta25")
    # 21 deg: 42 rows, 4 with nan I, 4 more within 3 d of the base -> 34 (bulk: 29)
    counts = {n: int(np.sum(np.asarray(full.series) == n)) for n in full.series_names}
    assert counts == {"theta21": 34, "theta25": 36}
    assert len(bulk) == 60
    for name in full.series_names:
        m = np.asarray(full.series) == name
        # sigma is the scatter of mu within the flow, one value per flow
        assert np.ptp(full.sigma[m]) == 0.0
        assert full.sigma[m][0] == pytest.approx(np.std(full.mu[m], ddof=1), rel=1e-4)
    # momentum balance of the bulk bins: mean mu = tan(theta) within 1 %
    for name, theta in (("theta21", 21.0), ("theta25", 25.0)):
        m = np.asarray(bulk.series) == name
        assert np.mean(bulk.mu[m]) == pytest.approx(math.tan(math.radians(theta)), rel=0.01)
