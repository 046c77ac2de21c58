"""A sweep file: which computation, its fixed parameters and the swept axes (TOML).

Example (a file ``my_sweep.toml``; more in ``docs/sweep_examples/``)::

    computation = "grain.liquid_state"   # a name from granflow.sweep.tasks
    description = "liquid branch over mu and e"   # optional, free text
    seed = 20070713                      # optional entropy of the per-point seeds (default 0)

    [fixed]                              # parameters shared by every point
    f = 0.0
    n_grains = 40

    [axes]                               # swept parameters, in this order (C order)
    mu = "0.25:0.45:5"                   # START:STOP:COUNT, both ends included
    e = [0.0, 0.2, 0.4]                  # or explicit values
    h = "0.001:0.1:5:log"                # or geometric spacing with a ":log" suffix

The grid is the Cartesian product of the axes; point ``index`` is the C-order
(row-major) flat index into it, the last axis varying fastest. Unknown keys, at the
top level or among the parameters, are errors naming the key; so is a parameter
given twice (fixed and swept) or an axis with repeated values.
"""

from __future__ import annotations

import hashlib
import json
import math
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from granflow.sweep.tasks import Computation, get_computation

TOP_LEVEL_KEYS = ("computation", "description", "seed", "fixed", "axes")
MAX_POINTS = 100_000
"""The largest grid :func:`load_sweep` accepts unless told otherwise (``--grid-limit``)."""
MAX_RANGE_COUNT = 10_000_000
"""The most values a START:STOP:COUNT range makes, whatever the grid limit."""

Value = float | int | str


@dataclass(frozen=True)
class Axis:
    """One swept parameter and its values (the coordinate of a grid dimension)."""

    name: str
    values: tuple[Value, ...]

    def __len__(self) -> int:
        return len(self.values)


@dataclass(frozen=True)
class SweepSpec:
    """A validated sweep: computation, fixed parameters, axes and seed entropy.

    Parameters
    ----------
    computation : str
        Name of a registered computation (:data:`granflow.sweep.tasks.REGISTRY`).
    fixed : tuple of (name, value)
        Parameters shared by every point (only those given; the computation fills
        in its defaults).
    axes : tuple of Axis
        Swept parameters; the grid is their Cartesian product in this order.
    seed : int
        Entropy of :class:`numpy.random.SeedSequence`; point ``index`` gets
        ``SeedSequence(seed, spawn_key=(index,))`` whoever computes it.
    description : str
        Free text, kept in the results.
    """

    computation: str
    fixed: tuple[tuple[str, Value], ...]
    axes: tuple[Axis, ...]
    seed: int = 0
    description: str = ""

    @property
    def dims(self) -> tuple[str, ...]:
        return tuple(a.name for a in self.axes)

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(len(a) for a in self.axes)

    @property
    def size(self) -> int:
        return math.prod(self.shape)

    def coords(self, index: int) -> dict[str, Value]:
        """Axis values of point ``index`` (C-order flat index)."""
        if not 0 <= index < self.size:
            msg = f"index={index} is out of range: index must lie in [0, {self.size})"
            raise ValueError(msg)
        pos = np.unravel_index(index, self.shape) if self.axes else ()
        return {a.name: a.values[int(k)] for a, k in zip(self.axes, pos, strict=True)}

    def point(self, index: int) -> dict[str, Value]:
        """All given parameters of point ``index``: the fixed ones and its axis values."""
        return {**dict(self.fixed), **self.coords(index)}

    def to_dict(self) -> dict[str, Any]:
        """Canonical JSON-able form (kept beside the results, compared on --resume)."""
        return {
            "computation": self.computation,
            "description": self.description,
            "seed": self.seed,
            "fixed": dict(self.fixed),
            "axes": {a.name: list(a.values) for a in self.axes},
        }

    def fingerprint(self) -> str:
        """SHA-256 of the canonical form, without the description."""
        d = self.to_dict()
        d.pop("description")
        d["axis_order"] = list(self.dims)  # sort_keys below would hide the grid order
        text = json.dumps(d, sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()


def _parse_range(name: str, text: str) -> list[float]:
    """START:STOP:COUNT (linear) or START:STOP:COUNT:log (geometric), ends included."""
    parts = text.split(":")
    log = len(parts) == 4 and parts[3].strip() == "log"
    if len(parts) not in (3, 4) or (len(parts) == 4 and not log):
        msg = (
            f"axes.{name}={text!r} is not a range: use 'START:STOP:COUNT' or "
            "'START:STOP:COUNT:log', or a list of values"
        )
        raise ValueError(msg)
    try:
        start, stop = float(parts[0]), float(parts[1])
        count = int(parts[2])
    except ValueError:
        msg = f"axes.{name}={text!r}: START and STOP must be numbers and COUNT an integer"
        raise ValueError(msg) from None
    if not (math.isfinite(start) and math.isfinite(stop)):
        msg = f"axes.{name}={text!r}: START and STOP must be finite"
        raise ValueError(msg)
    if not 1 <= count <= MAX_RANGE_COUNT:
        msg = (
            f"axes.{name}={text!r}: COUNT={count} is out of range: COUNT must be an integer "
            f"in [1, {MAX_RANGE_COUNT}]"
        )
        raise ValueError(msg)
    if log:
        if not (start > 0.0 and stop > 0.0):
            msg = f"axes.{name}={text!r}: a log range needs START > 0 and STOP > 0"
            raise ValueError(msg)
        return [float(x) for x in np.geomspace(start, stop, count)]
    return [float(x) for x in np.linspace(start, stop, count)]


def _coerce(where: str, value: Any, comp: Computation, name: str) -> Value:
    """Check one value against the computation's declared parameter kind."""
    par = comp.param(name)
    if par.kind == "str":
        if not isinstance(value, str):
            msg = f"{where}={value!r} must be a string"
            raise ValueError(msg)
        if par.choices and value not in par.choices:
            msg = f"{where}={value!r} is not valid: {name} must be one of {list(par.choices)}"
            raise ValueError(msg)
        return value
    if isinstance(value, bool) or not isinstance(value, int | float):
        msg = f"{where}={value!r} must be a number"
        raise ValueError(msg)
    if par.kind == "int":
        if float(value) != int(value):
            msg = f"{where}={value!r} must be an integer"
            raise ValueError(msg)
        return int(value)
    return float(value)


def _axis_count(raw: Any, kind: str) -> int | None:
    """The number of values of an axis, without making them (None: not known yet)."""
    if isinstance(raw, str) and kind != "str":
        parts = raw.split(":")
        try:
            return int(parts[2]) if len(parts) in (3, 4) else None
        except ValueError:
            return None
    return len(raw) if isinstance(raw, list) else 1


def check_grid_size(counts: Mapping[str, int], limit: int | None, source: str) -> None:
    """ValueError if the grid of the axes' ``counts`` has more than ``limit`` points."""
    if limit is None:
        return
    if isinstance(limit, bool) or not isinstance(limit, int) or limit < 1:
        msg = f"grid limit={limit!r} is out of range: it must be an integer >= 1"
        raise ValueError(msg)
    total = math.prod(max(1, c) for c in counts.values())
    if total > limit:
        shape = " x ".join(f"{k} {c}" for k, c in counts.items())
        msg = (
            f"{source}: the grid has {total:.4g} points ({shape}), more than the limit "
            f"of {limit} points: sweep fewer values, or raise the limit with --grid-limit"
        )
        raise ValueError(msg)


def parse_sweep(
    data: Mapping[str, Any], source: str = "sweep", max_points: int | None = None
) -> SweepSpec:
    """Validate a parsed sweep file (a TOML document as a dict).

    ``max_points`` bounds the number of grid points (None: no bound); the bound is
    checked before any axis is made.

    Raises
    ------
    ValueError
        Unknown keys (named), an unknown computation, a parameter given twice,
        a bad range or value, a grid larger than ``max_points``; the message names
        the key.
    """
    unknown = [k for k in data if k not in TOP_LEVEL_KEYS]
    if unknown:
        msg = f"{source}: unknown key(s) {unknown}; allowed: {list(TOP_LEVEL_KEYS)}"
        raise ValueError(msg)
    if "computation" not in data:
        msg = f"{source}: missing key 'computation'"
        raise ValueError(msg)
    comp = get_computation(data["computation"])
    seed = data.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        msg = f"seed={seed!r} is out of range: seed must be an integer >= 0"
        raise ValueError(msg)
    description = data.get("description", "")
    if not isinstance(description, str):
        msg = f"description={description!r} must be a string"
        raise ValueError(msg)
    tables = {}
    for key in ("fixed", "axes"):
        table = data.get(key, {})
        if not isinstance(table, Mapping):
            msg = f"{source}: [{key}] must be a table"
            raise ValueError(msg)
        bad = [k for k in table if k not in comp.names]
        if bad:
            msg = (
                f"{source}: unknown parameter(s) {bad} in [{key}] for {comp.name}; "
                f"allowed: {list(comp.names)}"
            )
            raise ValueError(msg)
        tables[key] = table
    both = sorted(set(tables["fixed"]) & set(tables["axes"]))
    if both:
        msg = f"{source}: parameter(s) {both} are both fixed and swept"
        raise ValueError(msg)
    fixed = tuple((k, _coerce(f"fixed.{k}", v, comp, k)) for k, v in tables["fixed"].items())
    counts = {name: _axis_count(raw, comp.param(name).kind) for name, raw in tables["axes"].items()}
    check_grid_size({k: c for k, c in counts.items() if c is not None}, max_points, source)
    axes = []
    for name, raw in tables["axes"].items():
        if isinstance(raw, str) and comp.param(name).kind != "str":
            raw = _parse_range(name, raw)
        elif not isinstance(raw, list):
            raw = [raw]
        if not raw:
            msg = f"axes.{name} is empty: give at least one value"
            raise ValueError(msg)
        values = tuple(_coerce(f"axes.{name}[{i}]", v, comp, name) for i, v in enumerate(raw))
        if len(set(values)) != len(values):
            msg = f"axes.{name} has repeated values: coordinates must be unique"
            raise ValueError(msg)
        axes.append(Axis(name, values))
    missing = [p.name for p in comp.params if p.required and p.name not in dict(fixed)]
    missing = [m for m in missing if m not in tables["axes"]]
    if missing:
        msg = f"{source}: {comp.name} needs parameter(s) {missing} in [fixed] or [axes]"
        raise ValueError(msg)
    return SweepSpec(comp.name, fixed, tuple(axes), seed, description)


def load_sweep(path: str | Path, max_points: int | None = MAX_POINTS) -> SweepSpec:
    """Read and validate a TOML sweep file (see the module docstring).

    ``max_points`` bounds the grid (None: no bound); every error is a ValueError naming
    the file and the key.
    """
    p = Path(path)
    if not p.is_file():
        why = "is a directory" if p.is_dir() else "does not exist"
        msg = f"sweep file {str(p)!r} {why}"
        raise ValueError(msg)
    try:
        with p.open("rb") as fh:
            data = tomllib.load(fh)
    except tomllib.TOMLDecodeError as exc:
        msg = f"{p}: invalid TOML: {exc}"
        raise ValueError(msg) from None
    except UnicodeDecodeError as exc:
        msg = f"{p}: not a UTF-8 text file (byte {exc.start}: {exc.reason}); expected TOML"
        raise ValueError(msg) from None
    try:
        return parse_sweep(data, source=str(p), max_points=max_points)
    except ValueError as exc:  # every message names the file, then the key
        text = str(exc)
        raise ValueError(text if text.startswith(str(p)) else f"{p}: {text}") from None


def spec_from_dict(data: Mapping[str, Any]) -> SweepSpec:
    """Inverse of :meth:`SweepSpec.to_dict` (axes given as explicit lists)."""
    return parse_sweep(data, source="spec")
