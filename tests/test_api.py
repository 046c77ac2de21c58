"""The public API: each package's ``__all__``, granflow's re-exports, and docs/api.md.

Every name listed resolves (lazily) to the object its module defines, importing every
submodule does not shadow one, granflow re-exports the two science packages whole, and
docs/api.md shows every name in a block that runs.
"""

from __future__ import annotations

import importlib
import pkgutil
import re
import subprocess
import sys
import types
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
API_DOC = ROOT / "docs" / "api.md"
PACKAGES = (
    "core_grain",
    "continuum",
    "continuum.laws",
    "continuum.flows",
    "continuum.fronts",
    "granflow",
)


def _blocks() -> list[tuple[str, str]]:
    """(section title, code) of every python block of docs/api.md."""
    out, section = [], ""
    for part in re.split(r"^(## .*)$", API_DOC.read_text(), flags=re.M):
        if part.startswith("## "):
            section = part[3:].strip()
            continue
        out.extend((section, code) for code in re.findall(r"```python\n(.*?)```", part, re.S))
    return out


@pytest.mark.parametrize("name", PACKAGES)
def test_all_names_resolve_to_what_their_module_defines(name: str) -> None:
    pkg = importlib.import_module(name)
    assert pkg.__all__ == sorted(set(pkg.__all__)), "sorted, no duplicates"
    for attr in pkg.__all__:
        obj = getattr(pkg, attr)
        assert not isinstance(obj, types.ModuleType), f"{name}.{attr} is a module"
        assert attr in dir(pkg)


def test_submodules_do_not_shadow_public_names() -> None:
    """Importing every submodule binds it on its package; no public name may clash."""
    before = {
        (p, a): getattr(importlib.import_module(p), a)
        for p in PACKAGES
        for a in importlib.import_module(p).__all__
    }
    for top in ("core_grain", "continuum", "granflow"):
        pkg = importlib.import_module(top)
        for info in pkgutil.walk_packages(pkg.__path__, prefix=f"{top}."):
            if not info.name.endswith("__main__"):  # running it would start the CLI
                importlib.import_module(info.name)
    for (p, a), obj in before.items():
        assert getattr(importlib.import_module(p), a) is obj, f"{p}.{a} shadowed"


def test_granflow_reexports_the_science_packages() -> None:
    import continuum
    import core_grain
    import granflow

    for pkg in (core_grain, continuum):
        missing = set(pkg.__all__) - set(granflow.__all__)
        assert not missing, missing
        for attr in pkg.__all__:
            assert getattr(granflow, attr) is getattr(pkg, attr)
    for sub in ("laws", "flows", "fronts"):
        mod = importlib.import_module(f"continuum.{sub}")
        assert set(mod.__all__) <= set(continuum.__all__)
    with pytest.raises(AttributeError, match="no attribute 'solve_everything'"):
        _ = granflow.solve_everything


def test_import_granflow_is_light() -> None:
    """``import granflow`` loads no integrator, FiPy, scipy or plotting library."""
    heavy = ("numba", "fipy", "scipy", "matplotlib", "xarray", "tqdm")
    code = (
        "import sys, granflow\n"
        f"print(','.join(sorted({{m.split('.')[0] for m in sys.modules}} & set({heavy!r}))))"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT
    )
    assert out.stdout.strip() == ""


def test_api_doc_shows_every_public_name() -> None:
    import granflow

    code = "\n".join(c for _, c in _blocks())
    shown = set(re.findall(r"\bgf\.([A-Za-z_][A-Za-z0-9_]*)", code))
    missing = sorted(set(granflow.__all__) - shown)
    assert not missing, f"docs/api.md has no example of {missing}"
    unknown = sorted(shown - set(granflow.__all__))
    assert not unknown, f"docs/api.md uses names granflow does not export: {unknown}"


@pytest.mark.parametrize(
    "code", [c for _, c in _blocks()], ids=[f"{s[:30]}-{k}" for k, (s, _) in enumerate(_blocks())]
)
def test_api_doc_block_runs(code: str, monkeypatch: pytest.MonkeyPatch, capsys) -> None:
    monkeypatch.chdir(ROOT)
    exec(compile(code, str(API_DOC), "exec"), {"__name__": "__api_doc__"})
    capsys.readouterr()
