r"""Reading and writing friction data mu(I) as CSV.

The format is a plain CSV with one header line. Lines starting with ``#`` before or
after the header are comments (provenance). Columns:

==========  ========  ======================================================
column      required  meaning
==========  ========  ======================================================
``I``       yes       inertial number, > 0 (dimensionless)
``mu``      yes       effective friction mu_I = tau / P (dimensionless)
``sigma``   no        standard uncertainty of mu, > 0 (dimensionless)
``series``  no        label of the data set a point belongs to (text), e.g.
                      one flow or one experiment; used for plot symbols
==========  ========  ======================================================

Any other column is an error: a misspelt ``sigma`` would otherwise silently drop
the error bars. Empty cells, ``nan`` and ``inf`` are errors too; remove such rows
before fitting.
"""

from __future__ import annotations

import csv
import io
import math
import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

REQUIRED_COLUMNS: tuple[str, ...] = ("I", "mu")
OPTIONAL_COLUMNS: tuple[str, ...] = ("sigma", "series")


def _readonly(a: ArrayLike) -> NDArray[np.float64]:
    out = np.array(a, dtype=float)
    out.setflags(write=False)
    return out


@dataclass(frozen=True, eq=False)
class FrictionData:
    """Measured points of the friction law mu(I).

    Parameters
    ----------
    i : array_like
        Inertial numbers I (dimensionless), finite and > 0.
    mu : array_like
        Effective frictions mu_I = tau / P (dimensionless), finite.
    sigma : array_like or None
        Standard uncertainties of mu (dimensionless), finite and > 0; None if unknown.
    series : sequence of str or None
        Label of each point's data set; None if the data form one set.
    source : str
        Where the data came from (file path or description).

    Raises
    ------
    ValueError
        If the arrays differ in length, are empty, or hold values out of range.
    """

    i: NDArray[np.float64]
    mu: NDArray[np.float64]
    sigma: NDArray[np.float64] | None = None
    series: tuple[str, ...] | None = None
    source: str = ""
    comments: tuple[str, ...] = field(default=())

    def __post_init__(self) -> None:
        i = _readonly(self.i).ravel()
        mu = _readonly(self.mu).ravel()
        if i.size == 0:
            msg = "friction data is empty: need at least one (I, mu) point"
            raise ValueError(msg)
        if mu.size != i.size:
            msg = f"I has {i.size} values but mu has {mu.size}: they must have the same length"
            raise ValueError(msg)
        _check_values("I", i, positive=True)
        _check_values("mu", mu, positive=False)
        object.__setattr__(self, "i", i)
        object.__setattr__(self, "mu", mu)
        if self.sigma is not None:
            s = _readonly(self.sigma).ravel()
            if s.size != i.size:
                msg = f"sigma has {s.size} values but I has {i.size}: they must match"
                raise ValueError(msg)
            _check_values("sigma", s, positive=True)
            object.__setattr__(self, "sigma", s)
        if self.series is not None:
            labels = tuple(str(x) for x in self.series)
            if len(labels) != i.size:
                msg = f"series has {len(labels)} labels but I has {i.size} values: they must match"
                raise ValueError(msg)
            object.__setattr__(self, "series", labels)
        object.__setattr__(self, "comments", tuple(self.comments))

    def __len__(self) -> int:
        return int(self.i.size)

    @property
    def series_names(self) -> tuple[str, ...]:
        """Distinct series labels in order of first appearance (empty if none)."""
        if self.series is None:
            return ()
        return tuple(dict.fromkeys(self.series))

    def select(self, mask: ArrayLike) -> FrictionData:
        """The subset of points where ``mask`` is true."""
        m = np.asarray(mask, dtype=bool)
        if m.shape != self.i.shape:
            msg = f"mask has shape {m.shape}, expected {self.i.shape}"
            raise ValueError(msg)
        return FrictionData(
            i=self.i[m],
            mu=self.mu[m],
            sigma=None if self.sigma is None else self.sigma[m],
            series=None if self.series is None else tuple(np.asarray(self.series)[m]),
            source=self.source,
            comments=self.comments,
        )


def _check_values(name: str, a: NDArray[np.float64], *, positive: bool) -> None:
    bad = ~np.isfinite(a)
    if np.any(bad):
        k = int(np.flatnonzero(bad)[0])
        msg = f"{name} has a non-finite value ({float(a[k])!r}) at point {k}: {name} must be finite"
        raise ValueError(msg)
    if positive and np.any(a <= 0.0):
        k = int(np.flatnonzero(a <= 0.0)[0])
        msg = f"{name}={float(a[k])!r} at point {k} is out of range: {name} must be > 0"
        raise ValueError(msg)


def _parse_float(text: str, column: str, line: int, path: str) -> float:
    try:
        x = float(text)
    except ValueError:
        msg = f"{path}, line {line}: column {column!r} holds {text!r}, which is not a number"
        raise ValueError(msg) from None
    if not math.isfinite(x):
        msg = (
            f"{path}, line {line}: column {column!r} holds the non-finite value {text!r}; "
            "remove such rows before fitting"
        )
        raise ValueError(msg)
    return x


def load_friction_data(path: str | Path) -> FrictionData:
    """Read friction data from a CSV file (format in the module docstring).

    Parameters
    ----------
    path : str or Path
        CSV file with columns ``I``, ``mu`` and optionally ``sigma``, ``series``.

    Returns
    -------
    FrictionData
        The points, with the file's ``#`` comment lines kept in ``comments``.

    Raises
    ------
    FileNotFoundError
        If the file does not exist.
    ValueError
        If a required column is missing, a column is unknown or repeated, a cell is
        empty, not a number or not finite, or a value is out of range. The message
        names the column and the line.
    """
    p = Path(path)
    if not p.is_file():
        msg = f"data file {str(p)!r} not found"
        raise FileNotFoundError(msg)
    try:
        text = p.read_text(encoding="utf-8-sig")
    except UnicodeDecodeError as exc:
        msg = f"{p}: not a UTF-8 text file (byte {exc.start}: {exc.reason}); expected a CSV"
        raise ValueError(msg) from None
    if "\x00" in text:
        msg = f"{p}: holds NUL bytes, not a CSV text file"
        raise ValueError(msg)
    comments: list[str] = []
    rows: list[tuple[int, str]] = []
    for n, line in enumerate(text.splitlines(), start=1):
        stripped = line.strip()
        if not stripped:
            continue
        if stripped.startswith("#"):
            comments.append(stripped.lstrip("#").strip())
            continue
        rows.append((n, line))
    where = str(p)
    if not rows:
        msg = f"{where}: no header line; expected the columns {', '.join(REQUIRED_COLUMNS)}"
        raise ValueError(msg)

    header_line, header_text = rows[0]
    header = [h.strip() for h in next(csv.reader(io.StringIO(header_text)))]
    known = REQUIRED_COLUMNS + OPTIONAL_COLUMNS
    missing = [c for c in REQUIRED_COLUMNS if c not in header]
    if missing:
        msg = f"{where}: missing required column(s) {missing}; found columns {header}"
        raise ValueError(msg)
    unknown = [h for h in header if h not in known]
    if unknown:
        msg = (
            f"{where}: unknown column(s) {unknown}; allowed columns are {list(known)} "
            "(names are case-sensitive)"
        )
        raise ValueError(msg)
    repeated = sorted({h for h in header if header.count(h) > 1})
    if repeated:
        msg = f"{where}: column(s) {repeated} appear more than once in the header"
        raise ValueError(msg)

    values: dict[str, list[float]] = {c: [] for c in header if c != "series"}
    labels: list[str] = []
    for n, line in rows[1:]:
        cells = [c.strip() for c in next(csv.reader(io.StringIO(line)))]
        if len(cells) != len(header):
            msg = f"{where}, line {n}: {len(cells)} cells, but the header has {len(header)}"
            raise ValueError(msg)
        for name, cell in zip(header, cells, strict=True):
            if name == "series":
                labels.append(cell)
            elif cell == "":
                msg = f"{where}, line {n}: column {name!r} is empty"
                raise ValueError(msg)
            else:
                values[name].append(_parse_float(cell, name, n, where))
    if not values["I"]:
        msg = f"{where}: header found on line {header_line} but no data rows"
        raise ValueError(msg)
    try:
        return FrictionData(
            i=np.array(values["I"]),
            mu=np.array(values["mu"]),
            sigma=np.array(values["sigma"]) if "sigma" in values else None,
            series=tuple(labels) if "series" in header else None,
            source=where,
            comments=tuple(comments),
        )
    except ValueError as exc:  # a value out of range: name the file and its line
        msg = str(exc)
        k = re.search(r"at point (\d+)", msg)
        line = f", line {rows[1 + int(k.group(1))][0]}" if k is not None else ""
        raise ValueError(f"{where}{line}: {msg}") from None


def write_friction_data(path: str | Path, data: FrictionData, comments: Sequence[str] = ()) -> None:
    """Write friction data as CSV readable by :func:`load_friction_data`.

    Parameters
    ----------
    path : str or Path
        Output file; overwritten.
    data : FrictionData
        The points.
    comments : sequence of str
        Provenance lines, written first as ``# ...``.
    """
    cols = ["I", "mu"]
    if data.sigma is not None:
        cols.append("sigma")
    if data.series is not None:
        cols.append("series")
    out = io.StringIO()
    for c in comments:
        out.write(f"# {c}\n")
    w = csv.writer(out, lineterminator="\n")
    w.writerow(cols)
    for k in range(len(data)):
        row = [f"{data.i[k]:.6g}", f"{data.mu[k]:.6g}"]
        if data.sigma is not None:
            row.append(f"{data.sigma[k]:.6g}")
        if data.series is not None:
            row.append(data.series[k])
        w.writerow(row)
    Path(path).write_text(out.getvalue(), encoding="utf-8")
