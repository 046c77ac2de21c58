"""Lazy re-exports for a package's ``__init__`` (PEP 562), shared by granflow's packages.

A package lists its public names and the module that defines each; a name is imported on
first use, so ``import core_grain`` (or ``granflow``) loads no submodule until one of its
names is asked for. That keeps the command line's start-up to what a command uses.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from typing import Any


def lazy_exports(
    package: str, where: Mapping[str, str]
) -> tuple[Callable[[str], Any], Callable[[], list[str]]]:
    """``__getattr__`` and ``__dir__`` for ``package``, resolving ``name`` in ``where[name]``.

    ``where`` maps a public name to the module that defines it, relative to ``package``
    (``".params"``) or absolute (``"core_grain"``).
    """

    def __getattr__(name: str) -> Any:
        if name not in where:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(where[name], package), name)
        setattr(importlib.import_module(package), name, value)  # next look-up is direct
        return value

    def __dir__() -> list[str]:
        return sorted(set(vars(importlib.import_module(package))) | set(where))

    return __getattr__, __dir__
