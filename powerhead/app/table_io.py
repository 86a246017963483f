"""CSV tables of numbers: reading with clear errors, writing atomically.

Lines starting with ``#`` are comments (the paper's tables carry their units there). The first
other line is the header. Every value in a required column must be a finite number.
"""

from __future__ import annotations

import csv
import io
import re
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path

import numpy as np

from powerhead._atomic import atomic_path
from powerhead.exceptions import InputError, shown
from powerhead.numbers import parse_float_cells
from powerhead.types import FloatArray

#: The most data rows read from one table: a batch of this size stays well under 2 GB.
MAX_ROWS = 1_000_000


def read_columns(
    path: str | Path,
    required: Sequence[str],
    optional: Sequence[str] = (),
    *,
    any_of: Sequence[Sequence[str]] = (),
) -> dict[str, FloatArray]:
    """Read the named numeric columns of a CSV file into (N,) float arrays, in file order.

    Args:
        path: the file.
        required: columns that must be present.
        optional: columns read when present.
        any_of: groups of which exactly one column must be present (e.g. z_platform/z_tool).

    Raises:
        InputError: missing or unreadable file, missing column, empty table, non-numeric or
            non-finite value (the message names the row, counted from 1 after the header).
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError as exc:
        raise InputError("file", str(path), "does not exist") from exc
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError("file", str(path), f"cannot be read as UTF-8 text ({exc})") from exc
    if text.count("\n") > MAX_ROWS + 1000:  # before any work: the rows' memory is bounded
        raise InputError(
            "file", str(path),
            f"has {text.count(chr(10))} lines; powerhead reads at most {MAX_ROWS} rows a file "
            "(split it)",
        )  # fmt: skip
    lines = [ln for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    if not lines:
        raise InputError("file", str(path), "has no header line")
    reader = csv.reader(io.StringIO("\n".join(lines)))
    try:
        header = [h.strip() for h in next(reader)]
        rows = list(reader)
    except csv.Error as exc:  # e.g. a cell over the csv module's field limit (128 kB)
        raise InputError("file", str(path), f"is not a CSV table of numbers ({exc})") from exc
    if not rows:
        raise InputError("file", str(path), "has a header but no data rows")
    if len(rows) > MAX_ROWS:
        raise InputError(
            "file",
            str(path),
            f"has {len(rows)} rows; powerhead reads at most {MAX_ROWS} (split it)",
        )
    twice = sorted({h for h in header if header.count(h) > 1})
    if twice:
        raise InputError(f"column {twice[0]}", None, f"appears more than once in {path}")
    wanted = list(required)
    for col in required:
        if col not in header:
            raise InputError(f"column {col}", None, f"is missing from {path} (has {header})")
    for group in any_of:
        present = [c for c in group if c in header]
        if len(present) != 1:
            raise InputError(
                "columns " + "/".join(group),
                present or None,
                f"exactly one must be present in {path} (has {header})",
            )
        wanted.append(present[0])
    wanted += [c for c in optional if c in header]
    wanted.sort(key=header.index)  # keep the file's column order
    out: dict[str, FloatArray] = {}
    for col in wanted:
        j = header.index(col)
        cells = [row[j].strip() if j < len(row) else "" for row in rows]
        values, bad = parse_float_cells(cells)
        if bad is not None:
            raise InputError(
                f"{path.name} row {bad + 1} column {col}",
                shown(cells[bad]),
                "must be a finite decimal number (e.g. 0.6269)",
            )
        out[col] = values
    return out


#: Rows formatted at once: memory O(block), and whole columns of a block at a time.
CSV_BLOCK = 65_536


def csv_chunks(columns: Mapping[str, Sequence[object] | FloatArray]) -> Iterator[str]:
    """CSV text of columns of equal length, in pieces of :data:`CSV_BLOCK` rows: floats with
    15 significant digits, bools as 1/0, text quoted as the csv module quotes it
    (QUOTE_MINIMAL)."""
    names = list(columns)
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(names)
    if len(names) < 2:  # csv quotes a lone empty field: keep its rules for one column
        for value in list(columns[names[0]]) if names else []:
            writer.writerow([_cell(value)])
        yield buf.getvalue()
        return
    yield buf.getvalue()
    n = len(columns[names[0]])
    for start in range(0, n, CSV_BLOCK):
        sl = slice(start, min(start + CSV_BLOCK, n))
        cells = [_column_cells(columns[name][sl]) for name in names]
        yield "\n".join(map(",".join, zip(*cells, strict=True))) + "\n"


def format_csv(columns: Mapping[str, Sequence[object] | FloatArray]) -> str:
    """Render columns of equal length as CSV text (see :func:`csv_chunks`)."""
    return "".join(csv_chunks(columns))


_FLOAT = "{:.15g}".format
_SPECIAL = re.compile(r'[,"\n]')  # what csv's QUOTE_MINIMAL quotes with lineterminator \n


def _column_cells(values: Sequence[object] | FloatArray) -> list[str]:
    """One column's cells as text (see :func:`format_csv`)."""
    if isinstance(values, np.ndarray) and values.ndim == 1:
        kind = values.dtype.kind
        if kind == "b":
            return np.where(values, "1", "0").tolist()
        if kind == "f":
            return list(map(_FLOAT, values.tolist()))
        if kind in "iu":
            return list(map(str, values.tolist()))
        if kind == "U":  # text: each distinct value quoted once (a column of names repeats)
            distinct, inverse = np.unique(values, return_inverse=True)
            cells = np.array([_quoted(str(v)) for v in distinct.tolist()], dtype=object)
            return cells[inverse].tolist()
    return [_quoted(_cell(v)) for v in values]


def _cell(value: object) -> str:
    if isinstance(value, bool | np.bool_):
        return "1" if value else "0"
    if isinstance(value, float | np.floating):
        return format(float(value), ".15g")
    return str(value)


def _quoted(text: str) -> str:
    if _SPECIAL.search(text):
        return '"' + text.replace('"', '""') + '"'
    return text


def write_columns(path: str | Path, columns: Mapping[str, Sequence[object] | FloatArray]) -> None:
    """Write columns to a CSV file atomically, a block of rows at a time (see
    :func:`csv_chunks`)."""
    with atomic_path(Path(path)) as tmp, tmp.open("w", encoding="utf-8", newline="") as f:
        for chunk in csv_chunks(columns):
            f.write(chunk)
