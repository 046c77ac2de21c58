"""The sweep files of docs/sweep_examples parse, and the incline one runs with sound physics."""

import itertools
from pathlib import Path

import numpy as np

from continuum.laws.thickness import ForterrePouliquen
from granflow.sweep.grid import load_sweep
from granflow.sweep.runner import run_sweep
from granflow.sweep.store import open_sweep

EXAMPLES = Path(__file__).resolve().parents[2] / "docs" / "sweep_examples"
ORDER = {"static": 0, "flowing": 1, "accelerating": 2}


def test_every_example_parses():
    files = sorted(EXAMPLES.glob("*.toml"))
    assert len(files) >= 2
    for f in files:
        assert load_sweep(f).size > 0


def test_incline_example_states_and_hysteresis(tmp_path):
    spec = load_sweep(EXAMPLES / "incline_states.toml")
    summary = run_sweep(spec, tmp_path / "inc.sweep", workers=0, netcdf=False)
    assert (summary.points, summary.ok) == (300, 300)
    ds = open_sweep(tmp_path / "inc.sweep")
    fixed = dict(spec.fixed)
    th = ForterrePouliquen(
        fixed["theta_1_deg"], fixed["theta_2_deg"], fixed["thickness_l"], kappa=fixed["kappa"]
    )
    for h in ds.h.values:
        col = ds.sel(h=h)
        # with the slope the state goes static -> flowing -> accelerating, never back
        rank = [ORDER[s] for s in col.state.values]
        assert rank == sorted(rank)
        flowing = col.state.values == "flowing"
        u = col.u_surface.values[flowing]
        assert np.all(np.diff(u) > 0)
        # bistable exactly where mu_d(h) < tan(alpha) <= mu_s(h) (a layer at rest stays)
        t = np.tan(np.radians(col.alpha_deg.values))
        mu_d, mu_s = float(th.mu_d(h)), float(th.mu_s(h))
        expected = (t > mu_d) & (t <= mu_s)
        np.testing.assert_array_equal(col.bistable.values == 1, expected)
    # thicker layers flow at gentler slopes: the first flowing slope decreases with h
    first = [
        float(ds.alpha_deg.values[np.argmax(ds.sel(h=h).state.values != "static")])
        for h in ds.h.values
    ]
    assert all(b <= a for a, b in itertools.pairwise(first))
    assert first[0] > first[-1]
