"""The import arrows of the project point one way: science below, application above.

Floors, bottom to top (a module may import its own floor and the floors below it):

1. ``core_grain``: the single grain (numpy, scipy, numba);
2. ``continuum``: the continuum physics, laws, flows and fronts (numpy, scipy, fipy, numba
   for the fronts' compiled steps, and ``core_grain``);
3. ``granflow``: the application and interface (command line, case runner, sweeps, data
   readers, progress reporting, plots) and the public API's face.

Nothing imports ``tests``, and the science floors never import the application's
libraries (tqdm, matplotlib, xarray, netCDF4, dask). Every import is checked, those inside
functions included, by parsing each module's source (nothing is executed).
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
FLOORS = {"core_grain": 1, "continuum": 2, "granflow": 3}
APP_ONLY = ("tqdm", "matplotlib", "xarray", "netCDF4", "dask")
# Trees whose modules are checked, with the floor they sit on (cases and benchmarks are
# users of the package: they may import any floor, but never tests).
TREES = {"core_grain": 1, "continuum": 2, "granflow": 3, "cases": 4, "benchmarks": 4}


def imported_modules(source: str, filename: str = "<string>") -> list[tuple[int, str]]:
    """(line, absolute module name) of every import statement in ``source``."""
    out: list[tuple[int, str]] = []
    for node in ast.walk(ast.parse(source, filename)):
        if isinstance(node, ast.Import):
            out.extend((node.lineno, a.name) for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            out.append((node.lineno, node.module))
    return out


def violations(source: str, floor: int, filename: str = "<string>") -> list[str]:
    """The upward arrows of a module on ``floor``, one line each ('' list: none)."""
    bad = []
    for line, mod in imported_modules(source, filename):
        top = mod.split(".")[0]
        if top == "tests":
            bad.append(f"{filename}:{line} imports {mod} (nothing imports the tests)")
        elif top in FLOORS and FLOORS[top] > floor:
            bad.append(f"{filename}:{line} imports {mod} (an arrow up, floor {floor} -> {top})")
        elif top in APP_ONLY and floor <= FLOORS["continuum"]:
            bad.append(f"{filename}:{line} imports {mod} (the science floors stay free of it)")
    return bad


def _modules() -> list[tuple[Path, int]]:
    mods = []
    for tree, floor in TREES.items():
        mods.extend((p, floor) for p in sorted((ROOT / tree).rglob("*.py")))
    return mods


def test_every_tree_has_modules() -> None:
    counts = {t: len(list((ROOT / t).rglob("*.py"))) for t in FLOORS}
    assert all(n > 3 for n in counts.values()), counts


@pytest.mark.parametrize(
    ("source", "floor", "expected"),
    [
        ("import continuum.laws.rheology\n", 1, 1),  # grain -> continuum
        ("def f():\n    from granflow.cli import main\n", 2, 1),  # inside a function
        ("from tests.conftest import x\n", 3, 1),
        ("import matplotlib.pyplot as plt\n", 2, 1),
        ("from tqdm import tqdm\n", 1, 1),
        ("import matplotlib.pyplot as plt\nfrom continuum.flows import incline\n", 3, 0),
        ("from core_grain.params import GrainParams\n", 2, 0),
        ("from . import sibling\n", 1, 0),  # relative: same package
    ],
)
def test_checker_sees_arrows(source: str, floor: int, expected: int) -> None:
    assert len(violations(source, floor)) == expected


def test_no_arrow_points_up() -> None:
    bad: list[str] = []
    for path, floor in _modules():
        rel = str(path.relative_to(ROOT))
        bad.extend(violations(path.read_text(encoding="utf-8"), floor, rel))
    assert not bad, "\n".join(bad)


def test_science_packages_import_without_the_application() -> None:
    """Importing the science floors loads neither granflow nor the application's libraries."""
    import subprocess
    import sys

    code = (
        "import sys, core_grain, continuum, continuum.flows, continuum.laws, continuum.fronts\n"
        "bad = sorted(m for m in sys.modules if m.split('.')[0] in "
        f"{('granflow', *APP_ONLY)!r})\n"
        "print(','.join(bad))"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT
    )
    assert out.stdout.strip() == ""
