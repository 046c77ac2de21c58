"""Checks that every ``granflow`` command shares, run by :func:`granflow.cli.main` first.

What no command accepts is refused here, before anything is computed, in one line that
names the option (exit status 2, :class:`granflow.cli.UsageError`):

* a number option that is not finite (``--tol nan``, ``--alpha inf``), also inside a list;
* a negative count (every integer option of ``granflow`` counts something);
* an output file (``--csv``, ``--plot``, ``--animate``) that is a directory, lies in a
  folder that does not exist or under a regular file, or in a folder not writable;
  a figure whose extension no writer knows;
* an output folder (``--out``) that is a regular file, lies under one, or in a folder not
  writable;
* an input file (``--data``, ``--thickness-data``, ``FILE.toml``) that does not exist,
  is a directory or cannot be read.

The commands' own checks come after: ranges, orderings, the options a mode ignores.
Helpers for those (:func:`check_count`, :func:`check_positive`, :func:`refuse_given`)
live here too, so that every message has the same shape:
``--NAME=VALUE is out of range: NAME must ...``.
"""

from __future__ import annotations

import argparse
import math
import os
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from granflow.cli import UsageError

FIGURE_SUFFIXES = (".png", ".svg", ".pdf")
ANIMATION_SUFFIXES = (".gif",)
OUTPUT_FILES = {"csv": None, "plot": FIGURE_SUFFIXES, "animate": ANIMATION_SUFFIXES}
"""Output-file options and the extensions they accept (None: any)."""
OUTPUT_DIRS = ("out",)
INPUT_FILES = {"data": "--data", "thickness_data": "--thickness-data", "file": "FILE.toml"}


def flag(dest: str) -> str:
    """The option of an argparse ``dest``: ``t_end`` -> ``--t-end``."""
    return "--" + dest.replace("_", "-")


def _is_count(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def check_numbers(args: argparse.Namespace) -> None:
    """Every float option finite (lists too), every integer option >= 0."""
    for dest, v in vars(args).items():
        if isinstance(v, float) and not math.isfinite(v):
            msg = f"{flag(dest)}={v!r} is out of range: {flag(dest)} must be a finite number"
            raise UsageError(msg)
        if isinstance(v, list | tuple) and any(
            isinstance(x, float) and not math.isfinite(x) for x in v
        ):
            shown = ",".join(repr(x) for x in v)
            msg = f"{flag(dest)}={shown} is out of range: every value must be a finite number"
            raise UsageError(msg)
        if _is_count(v) and v < 0:
            msg = f"{flag(dest)}={v} is out of range: {flag(dest)} must be an integer >= 0"
            raise UsageError(msg)


def _existing_ancestor(p: Path) -> Path:
    """The nearest ancestor of ``p`` (``p`` excluded) that exists, "." for a bare name."""
    q = p.parent
    while not q.exists() and q != q.parent:
        q = q.parent
    return q


def check_output_file(path: str, option: str, suffixes: Iterable[str] | None = None) -> None:
    """UsageError unless ``path`` can be written as a file (named after ``option``)."""
    p = Path(path)
    shown = f"{option}={str(path)!r}"
    if str(path) == "" or p.name in ("", ".", ".."):
        msg = f"{shown} is not a file name"
        raise UsageError(msg)
    if suffixes is not None and p.suffix.lower() not in tuple(suffixes):
        msg = f"{shown} has an unsupported extension: use one of {', '.join(suffixes)}"
        raise UsageError(msg)
    if p.is_dir():
        msg = f"{shown} is a directory: give a file name"
        raise UsageError(msg)
    folder = p.parent
    if not folder.exists():
        base = _existing_ancestor(p)
        if not base.is_dir():
            msg = f"{shown} cannot be written: {str(base)!r} is a file, not a folder"
        else:
            msg = f"{shown} cannot be written: the folder {str(folder)!r} does not exist"
        raise UsageError(msg)
    if not folder.is_dir():
        msg = f"{shown} cannot be written: {str(folder)!r} is a file, not a folder"
        raise UsageError(msg)
    if not os.access(folder, os.W_OK | os.X_OK):
        msg = f"{shown} cannot be written: the folder {str(folder)!r} is not writable"
        raise UsageError(msg)
    if p.exists() and not os.access(p, os.W_OK):
        msg = f"{shown} cannot be written: the file is read-only"
        raise UsageError(msg)


def check_output_dir(path: str, option: str) -> None:
    """UsageError unless ``path`` is a folder, or one can be made there."""
    p = Path(path)
    shown = f"{option}={str(path)!r}"
    if p.exists():
        if not p.is_dir():
            msg = f"{shown} is a file, not a folder: choose another {option}"
            raise UsageError(msg)
        if not os.access(p, os.W_OK | os.X_OK):
            msg = f"{shown} cannot be written: the folder is not writable"
            raise UsageError(msg)
        return
    base = _existing_ancestor(p)
    if not base.is_dir():
        msg = f"{shown} cannot be made: {str(base)!r} is a file, not a folder"
        raise UsageError(msg)
    if not os.access(base, os.W_OK | os.X_OK):
        msg = f"{shown} cannot be made: the folder {str(base)!r} is not writable"
        raise UsageError(msg)


def check_input_file(path: str, option: str) -> None:
    """UsageError unless ``path`` is a readable regular file."""
    p = Path(path)
    shown = f"{option}={str(path)!r}" if option.startswith("-") else f"{str(path)!r}"
    if p.is_dir():
        msg = f"{shown} is a directory, not a file"
        raise UsageError(msg)
    if not p.exists():
        base = _existing_ancestor(p)
        if not base.is_dir():
            msg = f"{shown} cannot be read: {str(base)!r} is a file, not a folder"
        else:
            msg = f"{shown} not found: the file does not exist"
        raise UsageError(msg)
    if not p.is_file():
        msg = f"{shown} is not a regular file"
        raise UsageError(msg)
    if not os.access(p, os.R_OK):
        msg = f"{shown} cannot be read: permission denied"
        raise UsageError(msg)


def check_paths(args: argparse.Namespace) -> None:
    """The input files, output files and output folders of the parsed options."""
    given = vars(args)
    for dest, option in INPUT_FILES.items():
        if isinstance(given.get(dest), str):
            check_input_file(given[dest], option)
    for dest, suffixes in OUTPUT_FILES.items():
        if isinstance(given.get(dest), str):
            check_output_file(given[dest], flag(dest), suffixes)
    reading = given.get("status") is True  # sweep --status only reads its folder
    for dest in OUTPUT_DIRS:
        if isinstance(given.get(dest), str) and not reading:
            check_output_dir(given[dest], flag(dest))


def check_common(args: argparse.Namespace) -> None:
    """All of the above (called by :func:`granflow.cli.main` before the command)."""
    check_numbers(args)
    check_paths(args)


# ------------------------------------------------------------------ helpers for commands


def check_count(value: int, option: str, lo: int, hi: int) -> int:
    """``value`` if it is an integer in [lo, hi], else UsageError naming ``option``."""
    if not (_is_count(value) and lo <= value <= hi):
        msg = f"{option}={value} is out of range: {option} must be an integer in [{lo}, {hi}]"
        raise UsageError(msg)
    return value


def check_positive(value: float, option: str, hi: float | None = None) -> float:
    """``value`` if finite, > 0 (and <= ``hi``), else UsageError naming ``option``."""
    ok = math.isfinite(value) and value > 0 and (hi is None or value <= hi)
    if not ok:
        rng = "> 0" if hi is None else f"in (0, {hi:g}]"
        msg = f"{option}={value!r} is out of range: {option} must be {rng}"
        raise UsageError(msg)
    return value


def refuse_given(args: argparse.Namespace, dests: Iterable[str], why: str) -> None:
    """UsageError naming the options of ``dests`` that were given (not None): ``why``."""
    given = [flag(d) for d in dests if getattr(args, d, None) is not None]
    if given:
        msg = f"{', '.join(given)}: {why}"
        raise UsageError(msg)
