"""Incremental, atomic storage of sweep results; assembly into an xarray Dataset / netCDF.

Layout of a sweep directory ``OUT``::

    OUT/spec.json            the canonical sweep (compared on --resume) and its fingerprint
    OUT/points/00000042.json one record per finished grid point (any status)
    OUT/results.nc           the assembled netCDF-4 file (written at the end of a run)
    OUT/rejected/            records that failed their check, moved aside by a resume

Records that cannot lie. Each record carries its point ``index``, the ``spec_hash``
(the fingerprint of the sweep it was computed for) and a ``checksum`` (SHA-256 of the
record's canonical JSON without the checksum). :meth:`SweepStore.scan` checks every
file of ``points/``: valid JSON, an object, the index of its file name, a known status,
this sweep's hash and its checksum; a file that fails is not a record. A resume moves
such a file aside (:meth:`SweepStore.reject`, into ``OUT/rejected/``), names it in its
summary and computes the point again; reading (``--status``, :func:`open_sweep`) counts
it as pending and touches nothing.

Why this layout. A record is written by the coordinating process only, to a
temporary file in the same directory and then renamed over its final name with
:func:`os.replace`, which POSIX makes atomic: after a SIGKILL at any instant a
record is either complete or absent, so ``--resume`` recomputes exactly the
points that have no record. Appending to one netCDF/HDF5 file instead can leave
the whole file unreadable when the writer is killed mid-write, and Zarr
region writes put each variable of a point in its own chunk file, which is not
atomic as a record. JSON keeps every float bit for bit (Python writes the
shortest repr that reads back to the same double, NaN and inf as tokens).

The standard product is the assembled :class:`xarray.Dataset`: one dimension per
swept axis with its values as coordinate, one variable per output, plus
``status``, ``reason``, ``elapsed_s``, ``cpu_s``, ``worker`` and ``warnings``; fixed
parameters and the sweep are attributes. It can be assembled at any time, also
from a sweep still running or killed (points without a record have status
"pending"), and is written as netCDF-4 (the format of labelled N-d scientific
data, read by xarray, netCDF4, ncdump, NCO, Panoply, MATLAB, ...).
"""

from __future__ import annotations

import hashlib
import json
import os
import re
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from granflow.sweep.grid import SweepSpec, spec_from_dict

META_VARS = ("status", "reason", "elapsed_s", "cpu_s", "worker", "warnings")
RECORD_STATUSES = ("ok", "failed", "error", "crashed")
_RECORD_DIGITS = 8
_RECORD_NAME = re.compile(rf"^[0-9]{{{_RECORD_DIGITS}}}\.json$")


def record_checksum(record: dict[str, Any]) -> str:
    """SHA-256 of ``record``'s canonical JSON (sorted keys), its ``checksum`` left out."""
    body = {k: v for k, v in record.items() if k != "checksum"}
    text = json.dumps(body, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


def check_record(data: bytes, index: int, spec_hash: str) -> tuple[dict[str, Any] | None, str]:
    """(record, "") if ``data`` is a sound record of point ``index``, else (None, why)."""
    try:
        rec = json.loads(data.decode("utf-8"))
    except UnicodeDecodeError:
        return None, "not UTF-8 text"
    except ValueError as exc:
        return None, f"not valid JSON (truncated?): {exc}"
    if not isinstance(rec, dict):
        return None, f"not a JSON object but a {type(rec).__name__}"
    if rec.get("index") != index or isinstance(rec.get("index"), bool):
        return None, f"index {rec.get('index')!r} in the file of point {index}"
    if rec.get("status") not in RECORD_STATUSES:
        return None, f"status {rec.get('status')!r} is not one of {list(RECORD_STATUSES)}"
    if not isinstance(rec.get("outputs", {}), dict):
        return None, "outputs is not a JSON object"
    if "checksum" not in rec or "spec_hash" not in rec:
        return None, "no checksum or spec hash (written by an older granflow)"
    if rec["spec_hash"] != spec_hash:
        return None, "written for another sweep (its spec hash differs)"
    if rec["checksum"] != record_checksum(rec):
        return None, "checksum mismatch: the record was edited or corrupted"
    return rec, ""


def _atomic_write_bytes(path: Path, data: bytes) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    with tmp.open("wb") as fh:
        fh.write(data)
    os.replace(tmp, path)  # atomic: readers see the old file or the new one, never a part


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("granflow")
    except PackageNotFoundError:
        return "unknown"


class SweepStore:
    """A sweep directory: spec, one record per finished point, assembled results.

    Parameters
    ----------
    path : str or Path
        The sweep directory (created if absent).
    spec : SweepSpec
        The sweep. If the directory already holds a sweep, it must be the same
        sweep (same fingerprint) and ``resume`` must be True.
    resume : bool
        Continue a sweep found in ``path``.
    readonly : bool
        Only read: make no folder and write nothing (a running sweep may own the folder).

    Raises
    ------
    ValueError
        ``path`` holds a sweep and ``resume`` is False, or holds another sweep.
    """

    def __init__(
        self, path: str | Path, spec: SweepSpec, resume: bool = False, readonly: bool = False
    ) -> None:
        self.path = Path(path)
        self.spec = spec
        self.points = self.path / "points"
        spec_file = self.path / "spec.json"
        if spec_file.exists():
            try:
                old = json.loads(spec_file.read_text())
            except ValueError as exc:
                msg = f"{spec_file}: not a sweep's spec.json ({exc}); choose another --out"
                raise ValueError(msg) from None
            if not resume:
                msg = (
                    f"out={str(self.path)!r} already holds a sweep: pass --resume to "
                    "continue it, or choose another --out"
                )
                raise ValueError(msg)
            if old.get("fingerprint") != spec.fingerprint():
                diff = _first_difference(old.get("spec", {}), spec.to_dict())
                msg = (
                    f"out={str(self.path)!r} holds a different sweep ({diff}): "
                    "resume it with its own sweep file, or choose another --out"
                )
                raise ValueError(msg)
        elif readonly:
            msg = f"out={str(self.path)!r} holds no sweep (no spec.json)"
            raise ValueError(msg)
        else:
            if self.path.exists() and not self.path.is_dir():
                msg = f"out={str(self.path)!r} exists and is not a directory"
                raise ValueError(msg)
            self.path.mkdir(parents=True, exist_ok=True)
            head = {"spec": spec.to_dict(), "fingerprint": spec.fingerprint()}
            head["granflow_version"] = _version()
            _atomic_write_bytes(spec_file, json.dumps(head, indent=1).encode())
        self.hash = spec.fingerprint()
        if not readonly:
            self.points.mkdir(exist_ok=True)

    def remove_stale_temporaries(self) -> list[Path]:
        """Delete the temporary files a killed run left in ``points/``; return them.

        Call it only while holding the sweep's lock: a running sweep owns its in-flight
        temporary files (the runner does, :func:`granflow.sweep.runner.run_sweep`).
        """
        stale = list(self.points.glob(".*.tmp")) if self.points.is_dir() else []
        for f in stale:  # left by a killed run; never a record
            f.unlink(missing_ok=True)
        return stale

    def record_path(self, index: int) -> Path:
        return self.points / f"{index:0{_RECORD_DIGITS}d}.json"

    def write(self, record: dict[str, Any]) -> None:
        """Write one point's record atomically (temporary file, then os.replace).

        The record is stamped with this sweep's ``spec_hash`` and its ``checksum``.
        """
        i = int(record["index"])
        if not 0 <= i < self.spec.size:
            msg = f"record index={i} is out of range: index must lie in [0, {self.spec.size})"
            raise ValueError(msg)
        stamped = {**record, "spec_hash": self.hash}
        stamped.pop("checksum", None)
        stamped["checksum"] = record_checksum(stamped)
        _atomic_write_bytes(self.record_path(i), json.dumps(stamped).encode())

    def scan(self) -> tuple[dict[int, dict[str, Any]], list[tuple[Path, str]]]:
        """(the sound records by index, the files of ``points/`` that are not: (path, why)).

        A file named like a record but out of the grid, or any other ``*.json``, is
        not sound either; temporary files (``.*.tmp``) are not looked at.
        """
        good: dict[int, dict[str, Any]] = {}
        bad: list[tuple[Path, str]] = []
        if not self.points.is_dir():
            return good, bad
        for f in sorted(self.points.glob("*.json")):
            if f.name.startswith("."):
                continue
            if not _RECORD_NAME.match(f.name) or not 0 <= int(f.stem) < self.spec.size:
                bad.append(
                    (f, f"not the record of a point of this sweep (0 to {self.spec.size - 1})")
                )
                continue
            try:
                data = f.read_bytes()
            except OSError as exc:
                bad.append((f, f"cannot be read: {exc.strerror}"))
                continue
            rec, why = check_record(data, int(f.stem), self.hash)
            if rec is None:
                bad.append((f, why))
            else:
                good[int(f.stem)] = rec
        return good, bad

    def reject(self, bad: Iterable[tuple[Path, str]]) -> list[dict[str, str]]:
        """Move the unsound files aside into ``OUT/rejected/``; return what went where.

        Call it only while holding the sweep's lock (a resume does).
        """
        moved = []
        target_dir = self.path / "rejected"
        for f, why in bad:
            target_dir.mkdir(exist_ok=True)
            target = target_dir / f.name
            k = 1
            while target.exists():
                target = target_dir / f"{f.name}.{k}"
                k += 1
            os.replace(f, target)
            moved.append({"file": str(f), "moved_to": str(target), "reason": why})
        return moved

    def finished(self) -> set[int]:
        """Indices of the points that have a sound record (any status)."""
        return set(self.scan()[0])

    def records(self) -> Iterator[dict[str, Any]]:
        """All sound records, in index order."""
        good, _bad = self.scan()
        for i in sorted(good):
            yield good[i]

    def to_dataset(self) -> xr.Dataset:
        """Assemble the records into a labelled Dataset (pending points have no record)."""
        return assemble(self.spec, self.records())

    def write_netcdf(self, path: str | Path | None = None) -> Path:
        """Assemble and write netCDF-4 atomically; default ``OUT/results.nc``."""
        target = self.path / "results.nc" if path is None else Path(path)
        ds = self.to_dataset()
        tmp = target.with_name(f".{target.name}.{os.getpid()}.tmp")
        ds.to_netcdf(tmp, engine="netcdf4", format="NETCDF4")
        os.replace(tmp, target)
        return target


def _first_difference(old: dict[str, Any], new: dict[str, Any]) -> str:
    for key in ("computation", "seed", "fixed", "axes"):
        if old.get(key) != new.get(key):
            return f"{key} differs: {old.get(key)!r} there, {new.get(key)!r} here"
    return "fingerprint differs"


def _column(name: str, values: list[Any], n: int, numeric: bool = False) -> np.ndarray:
    """One flat column: float64 (NaN where missing) or strings ("" where missing).

    ``numeric``: float64 even if no value is present yet (a sweep just started).
    """
    present = [v for v in values if v is not None]
    if (numeric and not present) or (
        present and all(isinstance(v, int | float) and not isinstance(v, bool) for v in present)
    ):
        return np.array([np.nan if v is None else float(v) for v in values], dtype=np.float64)
    return np.array(["" if v is None else str(v) for v in values], dtype=object)


def assemble(spec: SweepSpec, records: Iterable[dict[str, Any]]) -> xr.Dataset:
    """Labelled Dataset of a sweep from its records.

    Dimensions are the swept axes (coordinates: their values); variables are the
    outputs (float64 with NaN where a point has no value, or strings) and
    ``status`` ("pending" where a point has no record), ``reason``, ``elapsed_s``,
    ``cpu_s``, ``worker``, ``warnings``, ``point_index``. Attributes hold the computation,
    the fixed parameters, the seed entropy and the canonical sweep as JSON.
    """
    n = spec.size
    status: list[Any] = ["pending"] * n
    meta: dict[str, list[Any]] = {k: [None] * n for k in META_VARS if k != "status"}
    outs: dict[str, list[Any]] = {}
    for rec in records:
        i = int(rec["index"])
        status[i] = rec["status"]
        for k in meta:
            meta[k][i] = rec.get(k)
        for k, v in rec.get("outputs", {}).items():
            outs.setdefault(k, [None] * n)[i] = v
    shape, dims = spec.shape, spec.dims
    clash = [k for k in outs if k in dims or k in META_VARS or k == "point_index"]
    if clash:
        msg = f"output name(s) {clash} clash with axis or record names"
        raise ValueError(msg)
    data_vars: dict[str, Any] = {}
    for k in sorted(outs):
        data_vars[k] = (dims, _column(k, outs[k], n).reshape(shape))
    data_vars["status"] = (dims, np.array(status, dtype=object).reshape(shape))
    for k, vals in meta.items():
        col = _column(k, vals, n, numeric=k in ("elapsed_s", "cpu_s"))
        if k in ("elapsed_s", "cpu_s"):
            col = col.astype(float)
        data_vars[k] = (dims, col.reshape(shape))
    data_vars["point_index"] = (dims, np.arange(n, dtype=np.int64).reshape(shape))
    coords = {}
    for a in spec.axes:
        kind = object if isinstance(a.values[0], str) else None
        coords[a.name] = np.array(a.values, dtype=kind)
    attrs: dict[str, Any] = {
        "title": f"granflow sweep: {spec.computation}",
        "computation": spec.computation,
        "description": spec.description,
        "seed_entropy": spec.seed,
        "seed_rule": "point index i uses numpy SeedSequence(seed_entropy, spawn_key=(i,))",
        "sweep_json": json.dumps(spec.to_dict()),
        "fingerprint": spec.fingerprint(),
        "granflow_version": _version(),
    }
    for k, v in spec.fixed:
        attrs[f"fixed_{k}"] = v
    ds = xr.Dataset(data_vars, coords=coords, attrs=attrs)
    ds["status"].attrs["flag_values"] = "ok failed error crashed pending"
    ds["elapsed_s"].attrs.update(units="s", long_name="wall time of the point")
    ds["cpu_s"].attrs.update(units="s", long_name="CPU time of the point in its worker")
    return ds


def open_sweep(path: str | Path) -> xr.Dataset:
    """Assemble the Dataset of the sweep directory ``path`` on demand (running or done)."""
    p = Path(path)
    spec_file = p / "spec.json"
    if not spec_file.exists():
        msg = f"path={str(p)!r} is not a sweep directory (no spec.json)"
        raise ValueError(msg)
    try:
        head = json.loads(spec_file.read_text())
        spec = spec_from_dict(head["spec"])
    except (ValueError, KeyError, TypeError) as exc:
        msg = f"{spec_file}: not a sweep's spec.json ({exc})"
        raise ValueError(msg) from None
    return SweepStore(p, spec, resume=True, readonly=True).to_dataset()
