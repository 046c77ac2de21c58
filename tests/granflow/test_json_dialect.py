"""One JSON dialect for every ``granflow`` command (issue 11), checked against docs/cli.md.

Every leaf command of the real parser (tests/cli_walk.py), and the modes of ``sweep`` with
a schema of their own, runs once with ``--json --quiet`` and once with ``--pretty --quiet``.
The printed object must be one line, and the same object indented with ``--pretty``. Every
key at every depth must be snake_case. ``status`` must be a word of the command's
documented vocabulary, with a ``message`` beside it wherever it sits. A ``units`` block
must mirror the object and give the documented units. Echoed inputs must carry no
representation noise. docs/cli.md must document exactly the top-level keys each command
prints, so that the page cannot drift from the code.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import re
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from cli_walk import IDS, LEAVES, REPO, STATUS_WORD, cheap, dialect_problems, walk_objects
from cli_walk import _sweep as sweep_argv

from granflow.cli import main
from granflow.cli.output import (
    FIT_STATUS,
    GRAIN_ACCELERATION,
    GRAIN_LENGTH,
    GRAIN_TIME,
    GRAIN_VELOCITY,
    KEY_PATTERN,
    coded_status,
    echo,
    emit_json,
    json_safe,
)

DOC = REPO / "docs" / "cli.md"


def _sweep_status(tmp: Path) -> list[str]:
    argv = ["sweep", *sweep_argv(tmp)]
    assert _run([*argv, "--quiet"], tmp) == ""  # a finished sweep to count
    k = argv.index("--workers")  # --status computes nothing: --workers is refused there
    return [*argv[:k], *argv[k + 2 :], "--status"]


# The leaf commands, and the modes of a leaf with an object of their own in docs/cli.md.
COMMANDS: dict[str, Callable[[Path], list[str]]] = {
    **{" ".join(p): (lambda t, p=p: cheap(p, t)) for p in LEAVES},
    "sweep --status": _sweep_status,
    "sweep --list": lambda t: ["sweep", "--list"],
}
NAMES = list(COMMANDS)

# Objects without dimensional quantities (names, paths and counts only): no units block.
NO_UNITS = {"case list", "case show", "sweep --status", "sweep --list"}

# Spot checks of the three unit systems (docs/cli.md, "Units"): path in units -> unit.
V, T, L, A = GRAIN_VELOCITY, GRAIN_TIME, GRAIN_LENGTH, GRAIN_ACCELERATION
REQUIRED_UNITS: dict[str, dict[str, str]] = {
    "grain transitions": {"i_d": V, "i_inf": V, "i_d_err": V, "mu_d": "1", "params.lam": L},
    "grain branches": {"points.v": V, "points.mu": "1"},
    "grain simulate": {"x_final": L, "t_end": T},
    "grain rheology": {"i_d": V, "i_inf": V, "v_range": V, "uncertainties.i_d": V},
    "grain friction": {"t_end": T, "steady.v_range": V, "collapse.v_lo": V},
    "grain gas": {"v0": V, "points.mean": A, "points.v_end_median": V},
    "grain spacing": {"points.lam": L, "kappa": "1"},
    "fit": {"i_range": "1", "fitted.mu_d": "1"},
    "incline": {"h": "m", "u_surface": "m/s", "flux": "m^2/s (per unit width)", "i": "1",
                "material.d": "m", "material.rho_p": "kg/m^3"},
    "hstop": {"curves.h_stop": "m", "flow_rule.alpha_deg": "deg", "flow_rule.i": "1"},
    "shear": {"gap": "m", "p_wall": "Pa", "v_wall": "m/s", "tau": "Pa", "i_wall": "1"},
    "front": {"front_position": "d", "front_speed": "sqrt(g d)", "t_end": "sqrt(d/g)",
              "length": "d", "h_inf": "d", "wave_speed": "sqrt(g d)"},
    "incline-transient": {"t_final": "s", "u_mean": "m/s", "h": "m", "events.t": "s"},
    "shear-transient": {"gap": "m", "basal_stress": "Pa", "v_wall": "m/s"},
    "case run": {"wall_time_s": "s", "parameters.h_over_d": "d", "parameters.d": "m"},
    "run": {"cpu_time_s": "s", "parameters.lam_min": "d"},
    "sweep": {"elapsed_s": "s"},
}  # fmt: skip

# Inputs echoed back, beyond the params blocks (checked everywhere): path -> must be rounded.
ECHOED: dict[str, tuple[str, ...]] = {
    "grain branches": ("points.mu",),  # the --mu grid: 0.30000000000000004 in a linspace
    "grain gas": ("points.mu", "v0", "v_exit", "v_max"),
    "grain spacing": ("points.lam",),
    "grain friction": ("transients.mu", "transients.push", "collapse.tol", "t_end", "dt"),
    "grain transitions": ("tol_mu",),
    "incline": ("alpha_deg", "h", "n_eff", "material", "law"),
    "hstop": ("curves.alpha_deg", "flow_rule.alpha_deg", "flow_rule.h_over_h_stop", "n_eff"),
    "shear": ("gap", "p_wall", "v_wall", "n_eff", "material", "law"),
    "front": ("alpha_deg", "h_inf", "length", "t_end"),  # --alpha defaults to atan(0.3)
    "incline-transient": ("alpha_deg", "h", "options.i_reg"),
    "shear-transient": ("gap", "p_wall", "v_wall", "options.i_reg"),
    "case show": ("parameters.default", "parameters.fast"),
    "case run": ("parameters",),
    "run": ("parameters",),
}

# Values that differ between two runs of the same command (timings, clocks).
VOLATILE = {"wall_time", "wall_time_s", "compute_time_s", "cpu_time_s", "started_utc", "elapsed_s"}


def _run(argv: list[str], tmp: Path) -> str:
    """stdout of ``granflow ARGV`` run in ``tmp``; the command must exit 0."""
    out, cwd = io.StringIO(), Path.cwd()
    os.chdir(tmp)
    try:
        with contextlib.redirect_stdout(out):
            rc = main(argv)
    finally:
        os.chdir(cwd)
    assert rc == 0, f"granflow {' '.join(argv)} exited {rc}"
    return out.getvalue()


@dataclass(frozen=True)
class Printed:
    text: str
    tmp: Path

    @property
    def obj(self) -> Any:
        return json.loads(self.text)


@pytest.fixture(scope="module")
def printed(tmp_path_factory) -> Callable[[str, bool], Printed]:
    """What ``COMMANDS[name]`` prints with ``--json`` (or ``--pretty``), each run once."""
    cache: dict[tuple[str, bool], Printed] = {}

    def get(name: str, pretty: bool = False) -> Printed:
        if (name, pretty) not in cache:
            tmp = tmp_path_factory.mktemp(re.sub(r"\W+", "_", name))
            argv = COMMANDS[name](tmp)
            text = _run([*argv, "--pretty" if pretty else "--json", "--quiet"], tmp)
            cache[name, pretty] = Printed(text, tmp)
        return cache[name, pretty]

    return get


# --- docs/cli.md, parsed ----------------------------------------------------------------


@dataclass(frozen=True)
class Row:
    key: str
    type: str
    unit: str
    meaning: str

    @property
    def optional(self) -> bool:
        return re.search(r"\bonly (with|for|when)\b", self.meaning) is not None


@dataclass(frozen=True)
class Section:
    words: tuple[str, ...]
    rows: dict[str, Row]


def _cells(line: str) -> list[str]:
    """The cells of a markdown table row; ``\\|`` is a literal bar."""
    cells = re.split(r"(?<!\\)\|", line.strip())[1:-1]
    return [c.strip().replace("\\|", "|") for c in cells]


def parse_doc(text: str) -> dict[str, Section]:
    """Command name (``grain transitions``, ``sweep --list``) -> its section of the page."""
    sections: dict[str, Section] = {}
    for block in re.split(r"^### ", text, flags=re.M)[1:]:
        heading, _, body = block.partition("\n")
        names = re.findall(r"`granflow ([^`]+)`", heading)
        found = re.search(r"^Status words: (.*?)(?:\n\n|\n\|)", body, flags=re.M | re.S)
        words = tuple(re.findall(r"`([^`]+)`", found.group(1))) if found else ()
        rows = {}
        for line in body.splitlines():
            if line.startswith("| `"):
                key, typ, unit, meaning = _cells(line)
                rows[key.strip("`")] = Row(key.strip("`"), typ, unit, meaning)
        for name in names:
            sections[name] = Section(words, rows)
    return sections


SECTIONS = parse_doc(DOC.read_text())


def _at(obj: Any, path: str) -> list[Any]:
    """The values at a dotted path; lists are walked through (``points.mu``: every mu)."""
    values = [obj]
    for part in path.split("."):
        nxt = []
        for v in values:
            for x in v if isinstance(v, list) else [v]:
                if isinstance(x, dict) and part in x:
                    nxt.append(x[part])
        values = nxt
    return values


def _floats(obj: Any) -> Iterator[float]:
    if isinstance(obj, float):
        yield obj
    elif isinstance(obj, dict):
        for v in obj.values():
            yield from _floats(v)
    elif isinstance(obj, list):
        for v in obj:
            yield from _floats(v)


def _noisy(obj: Any) -> list[float]:
    return [x for x in _floats(obj) if float(f"{x:.15g}") != x]


# --- the parser and the page --------------------------------------------------------------


def test_the_commands_include_every_leaf_and_the_sweep_modes():
    assert len(NAMES) >= 21
    assert {"grain transitions", "front", "case run", "sweep --status", "sweep --list"} <= set(
        NAMES
    )


@pytest.mark.parametrize("path", LEAVES, ids=IDS)
def test_every_leaf_has_pretty_next_to_json(path):
    options = LEAVES[path]._option_string_actions
    assert "--json" in options
    assert "--pretty" in options, f"granflow {' '.join(path)} has --json but no --pretty"


def test_the_page_has_a_section_for_every_command():
    assert set(SECTIONS) == set(NAMES)
    for name, sec in SECTIONS.items():
        assert sec.words, f"docs/cli.md: granflow {name} has no 'Status words:' line"
        assert {"status", "message"} <= set(sec.rows), name


def test_the_doc_parser_reads_a_section():
    sec = parse_doc(
        "### `granflow a`, `granflow b --x`\n\nStatus words: `ok`, `no-liquid` (x).\n\n"
        "| key | type | unit | meaning |\n|---|---|---|---|\n"
        "| `v` | number | m/s | \\|u\\| (only with `--y`) |\n| `n` | integer | | a count |\n"
    )
    assert set(sec) == {"a", "b --x"}
    assert sec["a"].words == ("ok", "no-liquid")
    assert sec["a"].rows["v"] == Row("v", "number", "m/s", "|u| (only with `--y`)")
    assert sec["a"].rows["v"].optional
    assert not sec["a"].rows["n"].optional


# --- every command ------------------------------------------------------------------------


@pytest.mark.parametrize("name", NAMES)
def test_one_line_one_object(name, printed):
    text = printed(name).text
    assert text.endswith("\n")
    assert text.count("\n") == 1, f"granflow {name} --json prints more than one line"
    assert isinstance(json.loads(text), dict)


def _masked(obj: Any, tmp: Path) -> Any:
    """``obj`` without its clocks and with its temporary directory named <tmp>."""
    if isinstance(obj, dict):
        return {k: ("<volatile>" if k in VOLATILE else _masked(v, tmp)) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_masked(v, tmp) for v in obj]
    if isinstance(obj, str):
        return obj.replace(str(tmp), "<tmp>")
    return obj


@pytest.mark.parametrize("name", NAMES)
def test_pretty_is_the_same_object_indented(name, printed):
    line, pretty = printed(name), printed(name, pretty=True)
    assert pretty.text.startswith('{\n  "')
    assert pretty.text.count("\n") > 2
    assert _masked(pretty.obj, pretty.tmp) == _masked(line.obj, line.tmp)


@pytest.mark.parametrize("name", NAMES)
def test_keys_are_snake_case_at_every_depth(name, printed):
    obj = printed(name).obj
    bad = {
        f"{path}.{k}" if path else k
        for path, o in walk_objects(obj)
        for k in o
        if not KEY_PATTERN.match(k)
    }
    assert not bad, f"granflow {name}: keys not in snake_case: {sorted(bad)}"
    assert not dialect_problems(obj)


@pytest.mark.parametrize("name", NAMES)
def test_status_is_a_documented_word_with_a_message(name, printed):
    obj = printed(name).obj
    assert obj["status"] in SECTIONS[name].words, (obj["status"], SECTIONS[name].words)
    assert not [p for p in dialect_problems(obj) if "status" in p]
    for path, o in walk_objects(obj):
        if "status" in o:
            where = f"granflow {name}: {path or 'top level'}"
            assert isinstance(o["status"], str), f"{where}: status {o['status']!r} is no word"
            assert STATUS_WORD.match(o["status"]), where
            assert isinstance(o.get("message"), str), f"{where}: status without a message"
        if "status_code" in o:
            assert isinstance(o["status_code"], int)


def _mirror(units: dict, obj: dict, where: str) -> None:
    """Every key of ``units`` names a key of ``obj``; child mappings mirror its children."""
    for k, u in units.items():
        assert k in obj, f"{where}: units name {k!r}, which the object does not have"
        if isinstance(u, dict):
            children = obj[k] if isinstance(obj[k], list) else [obj[k]]
            for child in children:
                if child is not None:
                    assert isinstance(child, dict), f"{where}.{k}: units of a non-object"
                    _mirror(u, child, f"{where}.{k}")
        else:
            assert isinstance(u, str), f"{where}.{k}: unit {u!r}"
            assert u, f"{where}.{k}: empty unit"


@pytest.mark.parametrize("name", NAMES)
def test_units_block_mirrors_the_object(name, printed):
    obj = printed(name).obj
    if name in NO_UNITS:
        return
    assert isinstance(obj.get("units"), dict), f"granflow {name} has no units block"
    for path, o in walk_objects(obj):
        if isinstance(o.get("units"), dict):
            _mirror(o["units"], o, f"granflow {name}: {path or 'top level'}")
    for path, unit in REQUIRED_UNITS.get(name, {}).items():
        assert _at(obj["units"], path) == [unit], f"granflow {name}: units of {path}"


def test_every_command_with_units_has_spot_checks():
    assert set(REQUIRED_UNITS) == set(NAMES) - NO_UNITS


@pytest.mark.parametrize("name", NAMES)
def test_echoed_inputs_have_no_representation_noise(name, printed):
    obj = printed(name).obj
    params = [o["params"] for _, o in walk_objects(obj) if isinstance(o.get("params"), dict)]
    assert not _noisy(params), f"granflow {name}: params not rounded"
    for path in ECHOED.get(name, ()):
        values = _at(obj, path)
        assert values, f"granflow {name}: no {path} to check"
        assert not _noisy(values), f"granflow {name}: {path} not rounded"


def test_a_noisy_grid_is_echoed_as_typed(printed):
    # linspace(0.1, 0.5, 5) holds 0.30000000000000004: the JSON says 0.3
    mus = [p["mu"] for p in printed("grain branches").obj["points"]]
    assert 0.3 in mus
    assert "0.30000000000000004" not in printed("grain branches").text


def test_lam_is_echoed_as_typed(tmp_path):
    text = _run(["grain", "transitions", "--lam", "1.8", "--tol", "1e-3", "--json"], tmp_path)
    assert json.loads(text)["params"] == {"e": 0.0, "f": 0.0, "j": 0.05, "lam": 1.8}
    assert "1.7999999999999998" not in text


@pytest.mark.parametrize("name", NAMES)
def test_the_page_documents_every_top_level_key(name, printed):
    obj, sec = printed(name).obj, SECTIONS[name]
    undocumented = set(obj) - set(sec.rows)
    assert not undocumented, f"docs/cli.md, granflow {name}: document {sorted(undocumented)}"
    missing = {k for k, r in sec.rows.items() if not r.optional} - set(obj)
    assert not missing, f"docs/cli.md, granflow {name}: {sorted(missing)} not printed"
    units = obj.get("units", {})
    for k, row in sec.rows.items():
        if k in obj and k != "units" and not isinstance(units.get(k), dict):
            assert row.unit == units.get(k, ""), f"docs/cli.md, granflow {name}: unit of {k}"


# --- the module that prints it ------------------------------------------------------------


def test_echo_rounds_representation_noise_only():
    assert echo(1.7999999999999998) == 1.8
    assert echo({"a": [0.30000000000000004, 2], "b": True, "c": "x"}) == {
        "a": [0.3, 2],
        "b": True,
        "c": "x",
    }
    assert echo(1 / 3) == float(f"{1 / 3:.15g}")
    assert echo(float("inf")) == float("inf")


def test_json_safe_gives_plain_json():
    out = json_safe(
        {"a": np.float64("nan"), "b": np.int64(3), "c": (np.bool_(True),), 4: Path("p")}
    )
    assert out == {"a": None, "b": 3, "c": [True], "4": "p"}
    assert type(out["b"]) is int
    assert type(out["c"][0]) is bool


def test_emit_json_one_line_or_indented(capsys):
    emit_json({"a": 1, "b": [1.5, float("inf")]})
    assert capsys.readouterr().out == '{"a": 1, "b": [1.5, null]}\n'
    emit_json({"a": 1}, pretty=True)
    assert capsys.readouterr().out == '{\n  "a": 1\n}\n'


def test_coded_status_keeps_the_code():
    assert coded_status({"status": 1, "message": "m"}, FIT_STATUS) == {
        "status": "at-bound",
        "message": "m",
        "status_code": 1,
    }
    assert coded_status({"status": 9}, FIT_STATUS)["status"] == "failed"
