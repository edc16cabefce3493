"""The lateral-alignment irregularity file (CSV): its strict reader and its writer.

Layout (the shared CSV layout of :func:`wheelrail.io.fields.read_csv_table`): optional
metadata lines ``# key: value`` (other ``# …`` lines are comments, kept under
``meta["comment"]``), then a header row naming exactly the columns ``s_m`` (distance in
metres) and ``y_mm`` *or* ``y_m`` (lateral offset in millimetres or metres; no other units),
then one row per sample; blank lines are skipped. Cells are plain numbers. ``s`` strictly
increasing at any spacing, at least :data:`~wheelrail.track.irregularity.MIN_SAMPLES`
samples, no NaN/inf. The model built from it, :class:`~wheelrail.track.irregularity.Irregularity`,
lives in :mod:`wheelrail.track.irregularity`.

Anything else raises :class:`~wheelrail.track.irregularity.IrregularityError`, one line:
``<file>: line N, column 'c': what`` (line numbers as in the file, 1-based).
"""

from __future__ import annotations

import numpy as np

from ..track.irregularity import (
    DEFAULT_TAPER,
    MIN_SAMPLES,
    Irregularity,
    IrregularityError,
    check_samples,
)
from .fields import metadata_lines, one_line, read_csv_table, write_csv_table

__all__ = ["read_irregularity_csv", "load_irregularity", "write_irregularity"]

#: accepted columns -> factor to metres
S_COLUMNS = {"s_m": 1.0}
Y_COLUMNS = {"y_mm": 1e-3, "y_m": 1.0}
_EXPECTED = "s_m and one of y_mm, y_m"


def read_irregularity_csv(path) -> tuple[np.ndarray, np.ndarray, dict]:
    """Read an irregularity file (module docstring) and return ``(s [m], y [m], meta)``."""
    tab = read_csv_table(path, "irregularity", error=IrregularityError,
                         expected=f"columns {_EXPECTED}")
    hl, names = tab.header_line, tab.header
    for col in names:
        if col not in S_COLUMNS and col not in Y_COLUMNS:
            base = col.rpartition("_")[0] or col
            hint = ("distance is given in metres: s_m" if base == "s"
                    else "offset is given in mm or m: y_mm or y_m" if base == "y"
                    else f"expected {_EXPECTED}")
            tab.fail(f"unknown column ({hint})", line=hl, column=col)
    ycols = [c for c in names if c in Y_COLUMNS]
    if "s_m" not in names:
        tab.fail(f"missing column 's_m' (header is: {','.join(names)})", line=hl)
    if not ycols:
        tab.fail(f"missing column 'y_mm' or 'y_m' (header is: {','.join(names)})", line=hl)
    if len(ycols) > 1:
        tab.fail("the offset is given twice (y_mm and y_m); keep one unit", line=hl,
                 column=ycols[1])
    s, lines = tab.column("s_m", _EXPECTED)
    y, _ = tab.column(ycols[0], _EXPECTED)
    for k in range(1, s.size):
        if not s[k] > s[k - 1]:
            what = "duplicated" if s[k] == s[k - 1] else "not increasing:"
            tab.fail(f"s {what} {tab.rows[k][1][names.index('s_m')]} after {s[k - 1]!r} on "
                     f"line {lines[k - 1]} (s must be strictly increasing)", line=lines[k],
                     column="s_m")
    tab.need_rows(MIN_SAMPLES, "the irregularity")
    return s, y * Y_COLUMNS[ycols[0]], dict(tab.meta)


def load_irregularity(path, *, ds: float | None = None, taper: float = DEFAULT_TAPER,
                      scale=1.0) -> Irregularity:
    """:class:`~wheelrail.track.irregularity.Irregularity` from a CSV file
    (:func:`read_irregularity_csv`); ``ds`` is the internal grid spacing (default: the
    smallest sample spacing — every sample reproduced)."""
    s, y, meta = read_irregularity_csv(path)
    name = one_line(path)
    try:
        return Irregularity.from_samples(s, y, ds=ds, taper=taper, scale=scale, source=name,
                                         meta=meta)
    except IrregularityError as exc:
        msg = str(exc)
        raise IrregularityError(msg if msg.startswith(name) else f"{name}: {msg}") from None


def _num(v: float) -> str:
    return repr(float(f"{v:.15g}"))


def write_irregularity(path, s, y, *, units: str = "mm", meta=None) -> None:
    """Write samples ``y`` [m] at ``s`` [m] as ``s_m,y_mm`` (``units="mm"``) or ``s_m,y_m``,
    with optional metadata ``{key: value}`` as ``# key: value`` lines
    (:func:`~wheelrail.io.fields.metadata_lines`); atomic (temporary file and rename).
    Numbers are written to 15 significant digits (shortest form), so reading back reproduces
    s and y to ~1e-15 relative."""
    name = one_line(path)
    s, y = check_samples(s, y, name)
    if units not in ("mm", "m"):
        raise IrregularityError(f"units must be 'mm' or 'm' (got {units!r})")
    factor = 1e3 if units == "mm" else 1.0
    head = metadata_lines(meta, name, error=IrregularityError)
    rows = ([_num(si), _num(yi)] for si, yi in zip(s.tolist(), (y * factor).tolist()))
    write_csv_table(path, head, ["s_m", f"y_{units}"], rows)
