"""Calibration measurements: leg readings and the tool point (or tool pose) measured at each.

A measurement file is CSV with a header naming each column and its unit; lines starting with
``#`` are comments. The columns, in any order:

- ``rho1_<u>, rho2_<u>, rho3_<u>``: the legs' encoder readings ρ_i;
- ``x_<u>, y_<u>, z_<u>``: the tool point P measured in the measuring instrument's own frame
  (a laser tracker's, say: its pose is identified with the head);
- optionally ``wx, wy, wz``: the measured spindle axis, a unit vector in the same frame;

with ``<u>`` one of ``m``, ``mm`` or ``um`` (each column its own). Every row must give every
column a finite number. :func:`read_measurements` converts to m; :func:`write_measurements`
writes mm, with ``repr`` precision, atomically.
"""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from powerhead._atomic import write_text_atomic
from powerhead.exceptions import InputError, shown
from powerhead.types import FloatArray

#: Metres per unit of a length column.
LENGTH_UNITS = {"m": 1.0, "mm": 1e-3, "um": 1e-6}
READING_COLUMNS = ("rho1", "rho2", "rho3")
POINT_COLUMNS = ("x", "y", "z")
AXIS_COLUMNS = ("wx", "wy", "wz")
#: The largest file read, bytes (about 10⁵ measurements).
MAX_BYTES = 32 * 2**20
#: How far from 1 a measured axis's length may be.
AXIS_TOLERANCE = 1e-3


@dataclass(frozen=True)
class Measurements:
    """K measurements (m, measuring frame).

    Attributes:
        readings: (K, 3) leg readings ρ_i, m.
        points: (K, 3) measured tool points, m, in the measuring frame.
        axes: (K, 3) measured spindle axes (unit), or None when only points were measured.
        lines: (K,) the line of each measurement in its file (1 for the first line), for messages.
    """

    readings: FloatArray
    points: FloatArray
    axes: FloatArray | None = None
    lines: tuple[int, ...] = ()

    def __post_init__(self) -> None:
        k = self.readings.shape[0]
        if self.readings.shape != (k, 3) or self.points.shape != (k, 3):
            raise InputError("measurements", self.readings.shape, "need (K, 3) readings and points")
        if self.axes is not None and self.axes.shape != (k, 3):
            raise InputError("measurements axes", self.axes.shape, "must be (K, 3)")
        if not self.lines:
            object.__setattr__(self, "lines", tuple(range(2, k + 2)))

    @property
    def count(self) -> int:
        """K, the number of measurements."""
        return int(self.readings.shape[0])

    def subset(self, keep: FloatArray) -> Measurements:
        """The measurements where ``keep`` (K,) bool is True."""
        idx = np.flatnonzero(keep)
        return Measurements(
            self.readings[idx],
            self.points[idx],
            None if self.axes is None else self.axes[idx],
            tuple(self.lines[i] for i in idx),
        )


def _column(name: str) -> tuple[str, float | None]:
    """(base name, metres per unit or None for the unitless axis columns)."""
    if name in AXIS_COLUMNS:
        return name, None
    base, _, unit = name.rpartition("_")
    if base in (*READING_COLUMNS, *POINT_COLUMNS) and unit in LENGTH_UNITS:
        return base, LENGTH_UNITS[unit]
    raise InputError(
        f"column {shown(name)}",
        None,
        "is not a measurement column: give rho1..rho3 and x, y, z with a unit suffix "
        "(_m, _mm or _um), and optionally wx, wy, wz",
    )


def parse_measurements(text: str, where: str = "<measurements>") -> Measurements:
    """Measurements from CSV text (module docstring); InputError names the file, line and
    column of the first defect."""
    lines = [(n, line) for n, line in enumerate(text.splitlines(), start=1)]
    body = [(n, line) for n, line in lines if line.strip() and not line.lstrip().startswith("#")]
    if not body:
        raise InputError(where, None, "holds no header and no measurement")
    (header_line, header), rows = body[0], body[1:]
    names = [c.strip() for c in next(csv.reader([header]))]
    columns = [_column(name) for name in names]
    bases = [b for b, _ in columns]
    for need in (*READING_COLUMNS, *POINT_COLUMNS):
        if need not in bases:
            raise InputError(
                f"{where}:{header_line}", None, f"the header has no {need}_<unit> column"
            )
    if len(set(bases)) != len(bases):
        dup = next(b for b in bases if bases.count(b) > 1)
        raise InputError(f"{where}:{header_line}", None, f"column {dup} is given twice")
    has_axes = any(b in AXIS_COLUMNS for b in bases)
    if has_axes and not all(a in bases for a in AXIS_COLUMNS):
        raise InputError(f"{where}:{header_line}", None, "give all of wx, wy, wz, or none")
    if not rows:
        raise InputError(where, None, "holds a header and no measurement")
    data = np.empty((len(rows), len(names)))
    for r, (n, line) in enumerate(rows):
        cells = next(csv.reader([line]))
        if len(cells) != len(names):
            raise InputError(
                f"{where}:{n}", len(cells), f"has this many cells; the header names {len(names)}"
            )
        for c, cell in enumerate(cells):
            try:
                value = float(cell)
            except ValueError:
                raise InputError(
                    f"{where}:{n} {names[c]}", shown(cell), "must be a number"
                ) from None
            if not math.isfinite(value):
                raise InputError(f"{where}:{n} {names[c]}", cell.strip(), "must be finite")
            scale = columns[c][1]
            data[r, c] = value * (1.0 if scale is None else scale)
    index = {b: k for k, b in enumerate(bases)}
    readings = data[:, [index[c] for c in READING_COLUMNS]]
    points = data[:, [index[c] for c in POINT_COLUMNS]]
    axes = data[:, [index[c] for c in AXIS_COLUMNS]] if has_axes else None
    if axes is not None:
        size = np.linalg.norm(axes, axis=1)
        bad = np.abs(size - 1.0) > AXIS_TOLERANCE
        if bad.any():
            k = int(np.flatnonzero(bad)[0])
            raise InputError(
                f"{where}:{rows[k][0]} wx, wy, wz",
                round(float(size[k]), 6),
                f"is the axis's length: a measured axis must be a unit vector (±{AXIS_TOLERANCE:g})",
            )
        axes = axes / size[:, None]
    return Measurements(readings, points, axes, tuple(n for n, _ in rows))


def read_measurements(path: str | Path) -> Measurements:
    """Measurements from a CSV file (module docstring)."""
    path = Path(path)
    try:
        size = path.stat().st_size
        if size > MAX_BYTES:
            raise InputError(str(path), size, f"bytes: a measurement file is at most {MAX_BYTES}")
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise InputError(str(path), None, f"cannot be read ({exc.strerror})") from exc
    except UnicodeDecodeError as exc:
        raise InputError(str(path), None, "is not UTF-8 text") from exc
    return parse_measurements(text, str(path))


def measurements_text(meas: Measurements, comment: str = "") -> str:
    """CSV text of measurements, in mm (module docstring)."""
    out = io.StringIO()
    for line in comment.splitlines():
        out.write(f"# {line}\n")
    header = [f"{c}_mm" for c in (*READING_COLUMNS, *POINT_COLUMNS)]
    if meas.axes is not None:
        header += list(AXIS_COLUMNS)
    out.write(",".join(header) + "\n")
    for k in range(meas.count):
        cells = [repr(float(x) * 1e3) for x in (*meas.readings[k], *meas.points[k])]
        if meas.axes is not None:
            cells += [repr(float(x)) for x in meas.axes[k]]
        out.write(",".join(cells) + "\n")
    return out.getvalue()


def write_measurements(meas: Measurements, path: str | Path, comment: str = "") -> None:
    """Write measurements as CSV in mm, atomically."""
    write_text_atomic(Path(path), measurements_text(meas, comment))
