"""Cases: discover, configure, run and record the teaching and research cases (``cases/``).

A case is a folder ``cases/NAME/`` holding

* ``case.toml``: every parameter of the case with its unit in a comment, and a ``[fast]``
  table of reduced-resolution values used by ``--fast`` and by the test suite;
* ``run.py``: ``PARAMETERS`` (name -> :class:`Parameter`: type, unit, allowed range),
  ``run(params, fast) -> result``, ``check(result)`` (asserts on the physics),
  ``write(result, outdir) -> list of files`` (CSV data and PNG figures) and optionally
  ``report(result) -> {"solvers": [...], "results": {...}}`` and ``validate(params)``;
* ``README.md`` for a student, and a reference figure.

A case without ``PARAMETERS`` uses the older script protocol ``run(quick)``, ``check``,
``plot(result) -> Figure``; its figure is saved as ``NAME.png``.

Parameters are layered: the case's ``case.toml``, then its ``[fast]`` table (with
``fast``), then a user's file (``granflow run FILE.toml``: a ``case.toml`` with a
``case = "NAME"`` key; its own ``[fast]`` table too), then ``--set key=value``. Every
layer is validated: an unknown key, a wrong type or an out-of-range value raises a
ValueError naming the file, the key, the value and what is allowed.

Every run writes ``run.json`` into its output directory: the parameters, the package
version, the git revision (if the cases live in a git work tree), the wall time, the
status of the physics check and the status of every computed branch or solver.
"""

from __future__ import annotations

import difflib
import importlib.util
import inspect
import json
import math
import os
import platform
import subprocess
import sys
import time
import tomllib
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from datetime import UTC, datetime
from functools import cached_property
from pathlib import Path
from types import ModuleType
from typing import Any

from granflow.cli.output import echo, json_safe

CASE_FILE = "case.toml"
RUN_FILE = "run.py"
RESERVED_KEYS = ("case", "fast")
CASES_ENV = "GRANFLOW_CASES_DIR"
DEFAULT_CASE = "phase_diagram"
DEFAULT_OUT = Path("granflow-out")
FIG_FORMATS = ("png", "svg", "pdf")
_KINDS = ("float", "int", "bool", "str", "float_list")

Progress = Callable[[int, int, str], None]


@dataclass(frozen=True)
class Parameter:
    """Declaration of one case parameter: type, unit, meaning and allowed values.

    Parameters
    ----------
    kind : {"float", "int", "bool", "str", "float_list"}
        TOML type expected (an integer is accepted for a float, never a boolean).
    unit : str
        Unit, e.g. "1" (dimensionless), "d", "d sqrt(P d / m)".
    help : str
        One-line meaning.
    lo, hi : float or None
        Bounds of a number (of each element of a list); None = unbounded.
    lo_open, hi_open : bool
        Whether the bound itself is excluded.
    choices : tuple of str or None
        Allowed strings.
    min_len : int
        Smallest length of a list.
    """

    kind: str
    unit: str
    help: str
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    choices: tuple[str, ...] | None = None
    min_len: int = 1

    def __post_init__(self) -> None:
        if self.kind not in _KINDS:
            msg = f"parameter kind={self.kind!r} is unknown: must be one of {_KINDS}"
            raise ValueError(msg)

    def _range_text(self) -> str:
        if self.lo is None and self.hi is None:
            return ""
        if self.hi is None:
            return f" {'>' if self.lo_open else '>='} {self.lo:g}"
        if self.lo is None:
            return f" {'<' if self.hi_open else '<='} {self.hi:g}"
        left, right = "(" if self.lo_open else "[", ")" if self.hi_open else "]"
        return f" in {left}{self.lo:g}, {self.hi:g}{right}"

    def allowed(self) -> str:
        """What is allowed, in words: 'a number in [0, 1]'."""
        if self.kind == "float":
            return "a number" + self._range_text()
        if self.kind == "int":
            return "an integer" + self._range_text()
        if self.kind == "bool":
            return "true or false"
        if self.kind == "str":
            return (
                "one of " + ", ".join(repr(c) for c in self.choices) if self.choices else "a string"
            )
        size = "a non-empty list" if self.min_len == 1 else f"a list of {self.min_len} or more"
        return f"{size} of numbers, each" + (self._range_text() or " finite")

    def _in_range(self, x: float) -> bool:
        if not math.isfinite(x):
            return False
        if self.lo is not None and (x < self.lo or (self.lo_open and x == self.lo)):
            return False
        return not (self.hi is not None and (x > self.hi or (self.hi_open and x == self.hi)))

    def coerce(self, name: str, value: Any) -> Any:
        """Check ``value`` and return it in its canonical Python type.

        Raises
        ------
        ValueError
            "NAME=VALUE has the wrong type: NAME must be ..." or
            "NAME=VALUE is out of range: NAME must be ...".
        """

        def wrong_type() -> ValueError:
            return ValueError(
                f"{name}={value!r} has the wrong type: {name} must be {self.allowed()}"
            )

        def out_of_range() -> ValueError:
            return ValueError(f"{name}={value!r} is out of range: {name} must be {self.allowed()}")

        is_number = isinstance(value, int | float) and not isinstance(value, bool)
        if self.kind == "float":
            if not is_number:
                raise wrong_type()
            if not self._in_range(float(value)):
                raise out_of_range()
            return float(value)
        if self.kind == "int":
            if not isinstance(value, int) or isinstance(value, bool):
                raise wrong_type()
            if not self._in_range(float(value)):
                raise out_of_range()
            return int(value)
        if self.kind == "bool":
            if not isinstance(value, bool):
                raise wrong_type()
            return value
        if self.kind == "str":
            if not isinstance(value, str):
                raise wrong_type()
            if self.choices is not None and value not in self.choices:
                raise out_of_range()
            return value
        # float_list
        if not isinstance(value, list) or not all(
            isinstance(v, int | float) and not isinstance(v, bool) for v in value
        ):
            raise wrong_type()
        if len(value) < self.min_len or not all(self._in_range(float(v)) for v in value):
            raise out_of_range()
        return [float(v) for v in value]


@dataclass(frozen=True, eq=False)
class Case:
    """One case folder: its name, path, one-line summary and run module."""

    name: str
    path: Path

    @cached_property
    def module(self) -> ModuleType:
        """The case's ``run.py``, imported under a private module name."""
        path = self.path / RUN_FILE
        mod_name = f"granflow_case_{self.name}"
        spec = importlib.util.spec_from_file_location(mod_name, path)
        if spec is None or spec.loader is None:  # pragma: no cover - checked by discover
            msg = f"cannot import {path}"
            raise ValueError(msg)
        module = importlib.util.module_from_spec(spec)
        sys.modules[mod_name] = module  # dataclasses resolve annotations through sys.modules
        spec.loader.exec_module(module)
        return module

    @property
    def summary(self) -> str:
        """First line of the run module's docstring."""
        doc = (self.module.__doc__ or "").strip()
        return doc.splitlines()[0] if doc else ""

    @property
    def parameters(self) -> dict[str, Parameter]:
        return dict(getattr(self.module, "PARAMETERS", {}))

    @property
    def legacy(self) -> bool:
        """True for the older script protocol run(quick), check, plot."""
        return not hasattr(self.module, "PARAMETERS")

    @cached_property
    def config(self) -> dict[str, Any]:
        """The case's own ``case.toml`` (empty if a legacy case has none)."""
        path = self.path / CASE_FILE
        if not path.exists():
            if self.legacy:
                return {}
            msg = f"case {self.name!r} has no {CASE_FILE} at {path}"
            raise ValueError(msg)
        return load_toml(path)

    def defaults(self, fast: bool = False) -> dict[str, Any]:
        """Validated parameters of ``case.toml`` (and its ``[fast]`` table if ``fast``)."""
        src = str(self.path / CASE_FILE)
        cfg = self.config
        if "case" in cfg and cfg["case"] != self.name:
            msg = f"{src}: case={cfg['case']!r} does not match the folder name {self.name!r}"
            raise ValueError(msg)
        params = validate_values(self, _without_reserved(cfg), src)
        missing = sorted(set(self.parameters) - set(params))
        if missing:
            msg = f"{src}: missing parameter(s) {missing}; every parameter needs a default"
            raise ValueError(msg)
        if fast:
            params.update(validate_values(self, _fast_table(cfg, src), src + " [fast]"))
        return params


def load_toml(path: str | Path) -> dict[str, Any]:
    """Read a TOML file; a syntax error is a ValueError naming the file."""
    p = Path(path)
    if not p.is_file():
        msg = f"case file {str(p)!r} does not exist"
        raise ValueError(msg)
    try:
        with p.open("rb") as fh:
            return tomllib.load(fh)
    except tomllib.TOMLDecodeError as exc:
        msg = f"{p}: invalid TOML: {exc}"
        raise ValueError(msg) from None
    except UnicodeDecodeError as exc:
        msg = f"{p}: not a UTF-8 text file (byte {exc.start}: {exc.reason}); expected TOML"
        raise ValueError(msg) from None


def _without_reserved(cfg: Mapping[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in cfg.items() if k not in RESERVED_KEYS}


def _fast_table(cfg: Mapping[str, Any], src: str) -> dict[str, Any]:
    table = cfg.get("fast", {})
    if not isinstance(table, dict):
        msg = f"{src}: fast={table!r} has the wrong type: fast must be a table [fast]"
        raise ValueError(msg)
    return table


def validate_values(case: Case, values: Mapping[str, Any], source: str) -> dict[str, Any]:
    """Check ``values`` against the case's declared parameters; return them coerced.

    Raises
    ------
    ValueError
        Naming ``source`` (a file or "--set"), the key, the value and what is allowed.
    """
    declared = case.parameters
    out: dict[str, Any] = {}
    for key, value in values.items():
        if key not in declared:
            close = difflib.get_close_matches(key, list(declared), n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            allowed = ", ".join(sorted(declared)) or "none"
            msg = (
                f"{source}: unknown key {key!r} (value {value!r}) for case {case.name!r}{hint}; "
                f"allowed keys: {allowed}"
            )
            raise ValueError(msg)
        try:
            out[key] = declared[key].coerce(key, value)
        except ValueError as exc:
            msg = f"{source}: {exc}"
            raise ValueError(msg) from None
    return out


def parse_set(items: Sequence[str]) -> dict[str, Any]:
    """``["n_mu=40", "f=0.1"]`` -> dict; each value is read as a TOML value, else a string."""
    out: dict[str, Any] = {}
    for item in items:
        key, sep, raw = item.partition("=")
        key = key.strip()
        if not sep or not key:
            msg = f"--set {item!r}: expected KEY=VALUE, e.g. --set n_mu=40"
            raise ValueError(msg)
        if key in RESERVED_KEYS:
            msg = f"--set {item!r}: {key!r} cannot be set on the command line"
            raise ValueError(msg)
        try:
            value = tomllib.loads(f"v = {raw.strip()}")["v"]
        except tomllib.TOMLDecodeError:
            value = raw.strip()  # a bare word: a string parameter
        out[key] = value
    return out


def cases_root() -> Path:
    """The cases directory: $GRANFLOW_CASES_DIR, else ``cases/`` of this checkout.

    A non-editable install has no ``cases/`` next to the package; then ``./cases`` of the
    working directory is used if it exists.
    """
    env = os.environ.get(CASES_ENV)
    root = Path(env) if env else Path(__file__).resolve().parents[1] / "cases"
    if not env and not root.is_dir() and (Path.cwd() / "cases").is_dir():
        root = Path.cwd() / "cases"
    if not root.is_dir():
        msg = f"no cases directory at {root}: run from a checkout of granflow or set {CASES_ENV}"
        raise ValueError(msg)
    return root


def discover(root: str | Path | None = None) -> list[Case]:
    """All case folders (holding ``run.py``) under ``root``, sorted by name."""
    base = cases_root() if root is None else Path(root)
    return [
        Case(p.name, p)
        for p in sorted(base.iterdir())
        if p.is_dir() and (p / RUN_FILE).is_file() and not p.name.startswith((".", "_"))
    ]


def get_case(name: str, root: str | Path | None = None) -> Case:
    """The case called ``name``; a ValueError lists the known cases otherwise."""
    cases = {c.name: c for c in discover(root)}
    if name not in cases:
        close = difflib.get_close_matches(name, list(cases), n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        msg = f"unknown case {name!r}{hint}; known cases: {', '.join(sorted(cases))}"
        raise ValueError(msg)
    return cases[name]


def resolve(
    case: Case,
    fast: bool = False,
    user: Mapping[str, Any] | None = None,
    user_source: str = "case file",
    sets: Mapping[str, Any] | None = None,
) -> dict[str, Any]:
    """The parameters of a run: defaults < [fast] < user file (< its [fast]) < --set."""
    params = case.defaults(fast)
    if user is not None:
        params.update(validate_values(case, _without_reserved(user), user_source))
        if fast:
            fast_user = _fast_table(user, user_source)
            params.update(validate_values(case, fast_user, user_source + " [fast]"))
    if sets:
        params.update(validate_values(case, sets, "--set"))
    check_params = getattr(case.module, "validate", None)
    if check_params is not None:
        check_params(params)
    return params


def load_user_file(path: str | Path, root: str | Path | None = None) -> tuple[Case, dict]:
    """A user's case file: its ``case = "NAME"`` key picks the case's run.py."""
    cfg = load_toml(path)
    name = cfg.get("case")
    if not isinstance(name, str):
        known = ", ".join(c.name for c in discover(root))
        msg = (
            f"{path}: case={name!r}: the file must name its case with a string, "
            f'e.g. case = "{DEFAULT_CASE}" (known cases: {known})'
        )
        raise ValueError(msg)
    try:
        return get_case(name, root), cfg
    except ValueError as exc:  # name the file that names the case
        raise ValueError(f"{path}: {exc}") from None


@dataclass(frozen=True)
class CaseRun:
    """Record of one run: where it went, what it wrote, and how it ended.

    ``status`` is "ok" (ran and passed its physics check), "check-failed" (ran, but a
    physics check failed: ``message`` says which) or "failed" (the computation raised).
    """

    case: str
    outdir: Path
    files: tuple[Path, ...]
    parameters: dict[str, Any]
    fast: bool
    status: str
    message: str
    wall_time: float  # s
    record: dict[str, Any] = field(default_factory=dict)  # what went into run.json
    result: Any = field(default=None, repr=False)  # what the case's run() returned

    @property
    def figures(self) -> tuple[Path, ...]:
        return tuple(p for p in self.files if p.suffix.lower() in (".png", ".svg", ".pdf"))


def _git_revision(path: Path) -> dict[str, Any] | None:
    try:
        rev = subprocess.run(
            ["git", "-C", str(path), "rev-parse", "HEAD"],
            capture_output=True,
            text=True,
            timeout=10,
            check=False,
        )
        if rev.returncode != 0:
            return None
        dirty = subprocess.run(
            ["git", "-C", str(path), "status", "--porcelain", "--untracked-files=all", "."],
            capture_output=True,
            text=True,
            timeout=10,
            check=False,
        )
        return {
            "revision": rev.stdout.strip(),
            "case_dir_modified_or_untracked": bool(dirty.stdout.strip()),
        }
    except (OSError, subprocess.SubprocessError):
        return None


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("granflow")
    except PackageNotFoundError:
        return "unknown"


def _previous_files(out: Path) -> set[str]:
    """Names of the files a previous run recorded in ``out/run.json`` (plain names only)."""
    try:
        names = json.loads((out / "run.json").read_text()).get("files", [])
    except (OSError, ValueError, AttributeError):
        return set()
    return {
        n for n in names if isinstance(n, str) and n == Path(n).name and n not in ("", ".", "..")
    }


def check_format(case: Case, fig_format: str) -> bool:
    """True if ``fig_format`` must be passed to the case's ``write`` (not plain PNG).

    Raises
    ------
    ValueError
        For an unknown format, or a vector format asked of a PNG-only case.
    """
    if fig_format not in FIG_FORMATS:
        msg = f"fig_format={fig_format!r} is unknown: must be one of {FIG_FORMATS}"
        raise ValueError(msg)
    if fig_format == "png":
        return False
    writer = getattr(case.module, "write", None)
    if writer is None or "fmt" not in inspect.signature(writer).parameters:
        msg = f"case {case.name!r} writes PNG figures only: --format {fig_format} is not available"
        raise ValueError(msg)
    return True


def prepare_outdir(outdir: str | Path) -> tuple[Path, set[str]]:
    """Create the output folder; return it and the files its previous run recorded."""
    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    return out, _previous_files(out)


def record_header(
    case: Case,
    params: Mapping[str, Any],
    fast: bool,
    source: str | None,
    fig_format: str,
    started: str,
) -> dict[str, Any]:
    """The part of run.json known before the run: the inputs and the environment."""
    return {
        "case": case.name,
        "case_dir": str(case.path),
        "source": source or str(case.path / CASE_FILE),
        "fast": fast,
        "figure_format": fig_format,
        "parameters": echo(dict(params)),
        # mirrors the record: the parameters' units under "parameters" (docs/cli.md)
        "units": {
            "parameters": {k: p.unit for k, p in case.parameters.items()},
            "wall_time_s": "s",
            "compute_time_s": "s",
            "cpu_time_s": "s",
        },
        "granflow_version": _version(),
        "git": _git_revision(case.path),
        "python": platform.python_version(),
        "started_utc": started,
    }


def call_run(
    case: Case, params: Mapping[str, Any], fast: bool, progress: Progress | None = None
) -> Any:
    """The case's computation: ``run(quick=fast)`` (legacy) or ``run(params, fast, ...)``.

    ``progress`` is passed only to a ``run`` that takes a ``progress`` argument.
    """
    mod = case.module
    if case.legacy:
        return mod.run(quick=fast)
    kwargs = {}
    if progress is not None and "progress" in inspect.signature(mod.run).parameters:
        kwargs["progress"] = progress
    return mod.run(dict(params), fast, **kwargs)


def physics_check(mod: ModuleType, result: Any) -> tuple[str, str | None]:
    """Run the case's ``check``: ("passed", None) or ("failed: ...", the run's message)."""
    try:
        mod.check(result)
    except AssertionError as exc:
        check = f"failed: {exc}" if str(exc) else "failed"
        return check, f"physics check failed: {exc}"
    return "passed", None


def write_files(case: Case, result: Any, out: Path, write_kwargs: Mapping[str, Any]) -> list[Path]:
    """The case's files: its ``write(result, out)``, or a legacy ``plot`` saved as NAME.png."""
    mod = case.module
    if hasattr(mod, "write"):
        return [Path(p) for p in mod.write(result, out, **write_kwargs)]
    if hasattr(mod, "plot"):
        import matplotlib.pyplot as plt

        fig = mod.plot(result)
        path = out / f"{case.name}.png"
        fig.savefig(path, dpi=150)
        plt.close(fig)
        return [path]
    return []


@dataclass
class _Outcome:
    """What a run produced, filled in step by step: a failure keeps what came before it."""

    status: str = "ok"
    message: str = ""
    check: str = "not run"
    result: Any = None
    files: list[Path] = field(default_factory=list)
    report: dict[str, Any] = field(default_factory=dict)
    compute_time: float = 0.0  # s, from t0 to the end of run() (or to the failure)


def _run_steps(
    case: Case,
    params: Mapping[str, Any],
    fast: bool,
    out: Path,
    progress: Progress | None,
    write_kwargs: Mapping[str, Any],
    t0: float,
) -> _Outcome:
    """Run, check, write and report; an exception of the computation becomes "failed".

    A ValueError (bad parameters) and KeyboardInterrupt propagate: nothing is recorded.
    """
    o = _Outcome()
    mod = case.module
    try:
        o.result = call_run(case, params, fast, progress)
        o.compute_time = time.perf_counter() - t0
        o.check, failure = physics_check(mod, o.result)
        if failure is not None:
            o.status, o.message = "check-failed", failure
        o.files = write_files(case, o.result, out, write_kwargs)
        o.report = mod.report(o.result) if hasattr(mod, "report") else {}
    except (ValueError, KeyboardInterrupt):
        raise
    except Exception as exc:  # the computation failed: record it, then report exit 1
        o.status, o.message = "failed", f"{type(exc).__name__}: {exc}"
        o.compute_time = time.perf_counter() - t0  # o.report stays {}: report() is last
    return o


def record_outcome(o: _Outcome, wall: float, cpu: float) -> dict[str, Any]:
    """The part of run.json known after the run: status, check, timings, solvers, files."""
    return {
        "status": o.status,
        "message": o.message or "ran and passed its physics check",
        "check": o.check,
        "wall_time_s": round(wall, 3),
        "compute_time_s": round(o.compute_time, 3),
        "cpu_time_s": round(cpu, 3),  # wall >> cpu: a busy machine
        "solvers": o.report.get("solvers", []),
        "results": o.report.get("results", {}),
        "files": [p.name for p in o.files],
    }


def remove_previous_files(out: Path, previous: set[str], written: Sequence[Path]) -> list[str]:
    """Delete the previous run's files that this run did not write again; return their names.

    A rerun into the same folder replaces the previous run: its files that this run did
    not write again (other figure formats, other outputs) go, so that every file in the
    folder belongs to this run.json; files the runner did not write are left alone.
    """
    stale = sorted(previous - {p.name for p in written} - {"run.json"})
    for name in stale:
        (out / name).unlink(missing_ok=True)
    return stale


def write_record(out: Path, record: Mapping[str, Any]) -> Path:
    """Write ``out/run.json`` (indented, no inf or NaN); return its path."""
    run_json = out / "run.json"
    run_json.write_text(json.dumps(json_safe(record), indent=2, allow_nan=False) + "\n")
    return run_json


def run_case(
    case: Case,
    params: Mapping[str, Any],
    outdir: str | Path,
    fast: bool = False,
    progress: Progress | None = None,
    source: str | None = None,
    fig_format: str = "png",
) -> CaseRun:
    """Run ``case`` with validated ``params`` into ``outdir``; write its files and run.json.

    ``fig_format`` ("png", "svg" or "pdf") is passed to the case's ``write(result, outdir,
    fmt=...)``; a case whose ``write`` has no ``fmt`` argument writes PNG only.

    Returns
    -------
    CaseRun
        With status "ok", "check-failed" or "failed". Bad parameters raise ValueError
        before anything runs.
    """
    write_kwargs = {"fmt": fig_format} if check_format(case, fig_format) else {}
    out, previous = prepare_outdir(outdir)
    started = datetime.now(UTC).isoformat(timespec="seconds")
    t0, cpu0 = time.perf_counter(), time.process_time()
    record = record_header(case, params, fast, source, fig_format, started)
    o = _run_steps(case, params, fast, out, progress, write_kwargs, t0)
    wall = time.perf_counter() - t0
    record.update(record_outcome(o, wall, time.process_time() - cpu0))
    record["removed_from_previous_run"] = remove_previous_files(out, previous, o.files)
    run_json = write_record(out, record)
    files = (*o.files, run_json)
    return CaseRun(
        case.name,
        out,
        files,
        dict(params),
        fast,
        o.status,
        record["message"],
        wall,
        record,
        o.result,
    )
