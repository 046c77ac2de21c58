"""The JSON dialect of every ``granflow`` command (docs/cli.md): one module prints it all.

Every command with ``--json`` prints one JSON object through :func:`emit_json`, on one
line, or indented with ``--pretty`` (:func:`add_json_options` adds both options). The
object follows the same rules in every command:

* keys are lower snake_case (:data:`KEY_PATTERN`) at every depth; the inertial number is
  spelled ``i`` (``i_d``, ``i_inf``, ``i_wall``);
* ``status`` is a word and ``message`` a sentence beside it, wherever a ``status`` sits;
  integer codes of a computation are kept beside the word as ``status_code``
  (:func:`coded_status` with :data:`FIT_STATUS`, :data:`FRONT_STATUS`, ...);
* ``units`` maps the object's keys to unit strings and mirrors its nesting: a child
  object's units are a mapping under the child's key (for a list of objects, the units of
  one element);
* echoed inputs (``params`` and the like) go through :func:`echo`, which rounds off the
  representation noise of a float (``1.7999999999999998`` -> ``1.8``); computed results
  are printed at full precision;
* non-finite floats become ``null`` (:func:`json_safe`; JSON has no inf or NaN).
"""

from __future__ import annotations

import argparse
import json
import math
import re
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

KEY_PATTERN = re.compile(r"^[a-z][a-z0-9_]*$")
"""Every key of a command's JSON object matches this, at every depth."""

# Units of the single grain (docs/core_grain.md, "Units": lengths in d, masses in m,
# forces in P d^2) and of the depth-averaged fronts (docs/fronts.md: g = d = 1).
GRAIN_LENGTH = "d"
GRAIN_VELOCITY = "d sqrt(P d/m)"
GRAIN_TIME = "sqrt(m/(P d))"
GRAIN_ACCELERATION = "P d^2/m"
FRONT_LENGTH = "d"
FRONT_TIME = "sqrt(d/g)"
FRONT_VELOCITY = "sqrt(g d)"
DIMENSIONLESS = "1"

# Integer codes of the computations, named for the JSON (the code stays as status_code).
FIT_STATUS: dict[int, str] = {
    0: "converged",
    1: "at-bound",
    2: "no-covariance",
    3: "undetermined",
}
"""continuum.laws.fitting: SUCCESS, AT_BOUND, NO_COVARIANCE, UNDETERMINED."""
FRONT_STATUS: dict[int, str] = {0: "completed"}
"""continuum.fronts.scenarios.ScenarioResult.status (any other code: "failed")."""
FRONT_MEASURE_STATUS: dict[int, str] = {0: "complete", 1: "partial", 2: "no_speed"}
"""continuum.fronts FrontMeasurement.status (any other code: "unknown")."""


def json_safe(obj: Any) -> Any:
    """Plain JSON types, recursively: non-finite floats become None (JSON has no inf/NaN).

    Numpy scalars and arrays become Python numbers and lists, tuples lists, paths strings.
    """
    if isinstance(obj, bool) or obj is None or isinstance(obj, str | int):
        return obj
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, Mapping):
        return {str(k): json_safe(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [json_safe(v) for v in obj]
    if isinstance(obj, Path):
        return str(obj)
    if hasattr(obj, "tolist") and callable(obj.tolist):  # numpy scalar or array
        return json_safe(obj.tolist())
    return obj


def echo(obj: Any) -> Any:
    """An input echoed back, its floats rounded of representation noise, recursively.

    ``float(f"{x:.15g}")``: a value typed with 15 significant digits or fewer comes back as
    typed (``--lam 1.8`` echoes 1.8, not the 1.7999999999999998 of a linspace). Only for
    inputs: a computed result keeps all its digits.
    """
    if isinstance(obj, bool) or not isinstance(obj, float | Mapping | list | tuple):
        if hasattr(obj, "tolist") and callable(obj.tolist):  # numpy scalar or array
            return echo(obj.tolist())
        return obj
    if isinstance(obj, float):
        return float(f"{obj:.15g}") if math.isfinite(obj) else obj
    if isinstance(obj, Mapping):
        return {k: echo(v) for k, v in obj.items()}
    return [echo(v) for v in obj]


def emit_json(obj: Mapping[str, Any], pretty: bool = False) -> None:
    """Print ``obj`` as the command's one JSON object: one line, or indented if ``pretty``."""
    text = json.dumps(json_safe(obj), allow_nan=False, indent=2 if pretty else None)
    print(text)


class _Pretty(argparse.Action):
    """``--pretty``: indented JSON; it implies ``--json``."""

    def __init__(self, option_strings: Sequence[str], dest: str, **kwargs: Any) -> None:
        super().__init__(option_strings, dest, nargs=0, default=False, **kwargs)

    def __call__(self, parser, namespace, values, option_string=None) -> None:  # type: ignore[no-untyped-def]
        namespace.pretty = True
        namespace.json = True


def add_json_options(
    parser: argparse.ArgumentParser | argparse._ArgumentGroup,
    help: str = "print one JSON object to stdout (one line)",
) -> None:
    """``--json`` (one object, one line) and ``--pretty`` (the same object, indented)."""
    parser.add_argument("--json", action="store_true", help=help)
    parser.add_argument(
        "--pretty", action=_Pretty, help="print the JSON object indented (implies --json)"
    )


def coded_status(
    obj: Mapping[str, Any],
    words: Mapping[int, str],
    *,
    key: str = "status",
    fallback: str = "failed",
) -> dict[str, Any]:
    """A copy of ``obj`` with the integer ``obj[key]`` as a word, the code kept as ``KEY_code``.

    A code missing from ``words`` becomes ``fallback``.
    """
    out = dict(obj)
    code = int(out[key])
    out[key] = words.get(code, fallback)
    out[f"{key}_code"] = code
    return out


def front_statuses(obj: Mapping[str, Any]) -> dict[str, Any]:
    """A front run's ``status`` (and ``measure_status``, if any) as words, codes kept."""
    out = coded_status(obj, FRONT_STATUS, fallback="failed")
    if "measure_status" in out:
        out = coded_status(out, FRONT_MEASURE_STATUS, key="measure_status", fallback="unknown")
    return out
