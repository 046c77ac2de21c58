"""Parameter sweeps at scale: a TOML grid, a registry of computations, an atomic store.

Run locally on processes or on a Dask cluster (``granflow sweep FILE.toml``); see
docs/sweeps.md.

* :mod:`granflow.sweep.grid`: the sweep file (computation, fixed parameters, axes);
* :mod:`granflow.sweep.tasks`: the computations, pure functions of a parameter dict;
* :mod:`granflow.sweep.store`: one atomic record per point, assembled into xarray/netCDF;
* :mod:`granflow.sweep.runner`: the concurrent.futures runner (processes or Dask).

Names are imported lazily: a worker that unpickles ``tasks.run_point`` imports
neither xarray nor tqdm.
"""

from __future__ import annotations

import importlib
from typing import Any

_WHERE = {
    "Axis": "grid",
    "SweepSpec": "grid",
    "load_sweep": "grid",
    "parse_sweep": "grid",
    "SweepSummary": "runner",
    "run_sweep": "runner",
    "SweepStore": "store",
    "assemble": "store",
    "open_sweep": "store",
    "REGISTRY": "tasks",
    "Computation": "tasks",
    "Param": "tasks",
    "get_computation": "tasks",
    "run_point": "tasks",
}

__all__ = sorted(_WHERE)


def __getattr__(name: str) -> Any:
    if name not in _WHERE:
        msg = f"module 'granflow.sweep' has no attribute {name!r}"
        raise AttributeError(msg)
    return getattr(importlib.import_module(f"granflow.sweep.{_WHERE[name]}"), name)
