"""The rolling-radius-difference table (EN 15302 Annex E layout) and the conicity table: the
file boundary of :mod:`wheelrail.profiles.conicity`, where millimetres appear.

* :func:`read_delta_r_csv` — a CSV file ``y_mm,delta_r_mm`` (the shared CSV layout of
  :func:`wheelrail.io.fields.read_csv_table`: optional ``# key: value`` lines, a header row,
  one row per point; other columns are ignored) → ``(y, Δr)`` in metres;
* :func:`format_csv` — the CSV text ``amplitude_mm,tan_gamma_e`` that ``wheelrail conicity``
  prints.

A table that cannot be used raises :class:`ConicityInputError`, one line naming the file, the
line and the column.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import numpy as np

from .._util.errors import InputError
from .._util.ranges import check_range
from .fields import read_csv_table

__all__ = ["ConicityInputError", "read_delta_r_csv", "format_csv", "MIN_ROWS"]

#: minimum number of data rows in a Δr file.
MIN_ROWS = 5
_COLUMNS = ("y_mm", "delta_r_mm")


class ConicityInputError(InputError):
    """A Δr table (file) that cannot be used; the message names the file and the line."""


def read_delta_r_csv(path) -> tuple[np.ndarray, np.ndarray]:
    """Read a Δr table ``y_mm,delta_r_mm`` and return (y, Δr) in metres.

    Refused with :class:`ConicityInputError`, one line naming the file and the line: a
    missing column, a missing/non-numeric/NaN/infinite cell, y not strictly increasing
    (unsorted or duplicated), fewer than :data:`MIN_ROWS` data rows.
    """
    tab = read_csv_table(path, "Δr table", error=ConicityInputError,
                         expected=f"columns {','.join(_COLUMNS)}")
    for col in _COLUMNS:
        if col not in tab.header:
            tab.fail(f"missing column '{col}' (header is: {','.join(tab.header)})",
                     line=tab.header_line)
    y, lines = tab.column("y_mm", "the column is in mm")
    d, _ = tab.column("delta_r_mm", "the column is in mm")
    for k in range(1, y.size):
        if y[k] == y[k - 1]:
            tab.fail(f"duplicated y_mm value {y[k]:g} (also on line {lines[k - 1]})",
                     line=lines[k], column="y_mm")
        if y[k] < y[k - 1]:
            tab.fail(f"y_mm not increasing: {y[k]:g} after {y[k - 1]:g} on line {lines[k - 1]}",
                     line=lines[k], column="y_mm")
    tab.need_rows(MIN_ROWS, "the Δr table")
    for col, vals, key in (("y_mm", y, "delta_r.y"), ("delta_r_mm", d, "delta_r.delta_r")):
        k = int(np.argmax(np.abs(vals)))  # the largest magnitude decides
        check_range(f"{tab.name}: line {lines[k]}, column '{col}'", vals[k] * 1e-3,
                    key, error=ConicityInputError, hint="; is the column in mm?")
    return y * 1e-3, d * 1e-3


def format_csv(rows: Iterable[Sequence[float]]) -> str:
    """CSV text ``amplitude_mm,tan_gamma_e``: amplitude in mm (1 decimal), tanγe (4 decimals).

    ``rows`` are (amplitude [m], tanγe) pairs as returned by
    :func:`wheelrail.profiles.conicity.conicity_table`.
    """
    lines = ["amplitude_mm,tan_gamma_e"]
    for amp, tg in rows:
        lines.append(f"{amp * 1e3:.1f},{tg:.4f}")
    return "\n".join(lines) + "\n"
