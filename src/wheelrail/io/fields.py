"""The one field-reader toolkit behind every file format of wheelrail.

Every reader (vehicle, track, curve, profile and configuration files) takes its values
through these functions, so every error has the same form: one line
``<field>: <problem> (got <value>)`` raised as the reader's own error class (a subclass of
:class:`wheelrail.InputError`). ``field`` names where the value sits, e.g.
``"[primary] k_y"`` or ``"curves.csv:12 creepage"``.

Quantities are SI inside; a file may give a bare number (SI) or ``"number unit"``
(:mod:`wheelrail._util.units`).

Files: :func:`read_text` reads any input file (``<file>: cannot read: <why>``). The CSV files
(curves, irregularities, Δr tables) share one layout, read by :func:`read_csv_table`:
optional ``# key: value`` metadata lines, a header row naming the columns (units in the
names), then one row per sample with plain numbers (:func:`plain_number`); a fault reads
``<file>: line N, column 'c': <problem>``. :func:`metadata_lines` and :func:`write_csv_table`
write the same layout back.
"""

from __future__ import annotations

import csv
import difflib
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

from .._util.errors import InputError
from .._util.ranges import check_range
from .._util.units import UNITS, UnitError, normalise_unit, parse_quantity

__all__ = ["POS", "NONNEG", "ANY", "one_line", "shown", "check_rule", "quantity", "choice",
           "integer", "boolean", "text", "quantity_list", "state_dimension", "STATE_DIMENSIONS", "check_keys", "table", "did_you_mean",
           "read_text", "plain_number", "NUMBER_RE",
           "KEY_RE", "CsvTable", "read_csv_table", "metadata_lines", "write_csv_table"]

#: value rules: > 0, >= 0, anything finite; a tuple ``(lo, hi)`` means the open interval
from .._util.ranges import ANY, NONNEG, POS  # noqa: E402  (the sign rules, defined once)


def one_line(text) -> str:
    """``text`` on one line (a file name or a message with line breaks)."""
    return " ".join(str(text).splitlines())


def shown(raw) -> str:
    """How a raw value is quoted in a message: strings with quotes, numbers as they are."""
    return repr(raw) if isinstance(raw, str) else str(raw)


def did_you_mean(name: str, known) -> str:
    """``"; did you mean a, b?"`` for the closest names in ``known``, or ``""``."""
    close = difflib.get_close_matches(str(name), [str(k) for k in known], n=3)
    return f"; did you mean {', '.join(close)}?" if close else ""


def check_rule(field: str, val: float, rule=ANY, raw=None, *, error=InputError) -> float:
    """``val`` if it is finite and obeys ``rule`` (:data:`POS`, :data:`NONNEG`, :data:`ANY` or
    an open interval ``(lo, hi)``), else ``error``."""
    got = shown(raw) if raw is not None else f"{val:g}"
    if not math.isfinite(val):
        raise error(f"{field}: must be a finite number (got {got})")
    if rule == POS and not val > 0:
        raise error(f"{field}: must be > 0 (got {got})")
    if rule == NONNEG and not val >= 0:
        raise error(f"{field}: must be >= 0 (got {got})")
    if isinstance(rule, tuple) and not rule[0] < val < rule[1]:
        raise error(f"{field}: must lie in ({rule[0]:g}, {rule[1]:g}) in SI (got {got})")
    return val


def infer_dimension(raw) -> str:
    """The dimension a ``"number unit"`` string's unit belongs to (a bare number:
    dimensionless)."""
    if not isinstance(raw, str):
        return "dimensionless"
    parts = raw.strip().split(None, 1)
    unit = normalise_unit(parts[1]) if len(parts) > 1 else ""
    dims = [d for d, t in UNITS.items() if unit in t and (unit or d == "dimensionless")]
    return dims[0] if dims else "dimensionless"


def quantity(raw, field: str, dimension: str | None, rule=ANY, *, error=InputError,
             raw_in_message: bool = True, plausible: str | None = None) -> float:
    """A quantity in SI from a bare number or ``"number unit"`` of ``dimension`` (None: the
    dimension of the unit given), checked against ``rule`` and, with ``plausible`` (a key of
    :data:`wheelrail._util.ranges.RANGES`), against its plausibility range
    (:func:`~wheelrail._util.ranges.check_range`)."""
    dim = infer_dimension(raw) if dimension is None else dimension
    try:
        val = parse_quantity(raw, dim)
    except UnitError as err:
        raise error(f"{field}: {err}") from None
    val = check_rule(field, val, rule, raw if raw_in_message else None, error=error)
    if plausible is not None:
        check_range(field, val, plausible, raw, error=error)
    return val


#: last component of a state name (``ws1.y``, ``bogie1.vpsi``) -> dimension
STATE_DIMENSIONS = {"y": "length", "psi": "angle", "vy": "speed", "vpsi": "angular_speed",
                    "omega": "angular_speed"}


def state_dimension(name: str) -> str | None:
    """The dimension of a state named like ``ws1.y`` (None: not a known state component)."""
    return STATE_DIMENSIONS.get(name.rsplit(".", 1)[-1])


def quantity_list(raw, field: str, dimension: str | None, rule=ANY, *, error=InputError,
                  min_len: int = 0, raw_in_message: bool = True,
                  plausible: str | None = None) -> list[float]:
    """A list of quantities (each read by :func:`quantity`, named ``field[i]``)."""
    if not isinstance(raw, list):
        raise error(f"{field}: must be a list (got {shown(raw)})")
    if len(raw) < min_len:
        raise error(f"{field}: needs at least {min_len} value{'s' * (min_len != 1)} "
                    f"(got {len(raw)})")
    return [quantity(v, f"{field}[{i}]", dimension, rule, error=error,
                     raw_in_message=raw_in_message, plausible=plausible)
            for i, v in enumerate(raw)]


def choice(raw, field: str, choices, *, error=InputError) -> str:
    """One of ``choices`` (strings)."""
    if not isinstance(raw, str) or raw not in choices:
        raise error(f"{field}: must be one of {', '.join(choices)} (got {shown(raw)})")
    return raw


def integer(raw, field: str, minimum: int | None = None, maximum: int | None = None, *,
            error=InputError) -> int:
    """A whole number (not a bool, not a float) within [minimum, maximum]."""
    if isinstance(raw, bool) or not isinstance(raw, int):
        raise error(f"{field}: must be a whole number (got {shown(raw)})")
    if minimum is not None and raw < minimum:
        raise error(f"{field}: must be >= {minimum} (got {raw})")
    if maximum is not None and raw > maximum:
        raise error(f"{field}: must be <= {maximum} (got {raw})")
    return raw


def boolean(raw, field: str, *, error=InputError) -> bool:
    """``true`` or ``false``."""
    if not isinstance(raw, bool):
        raise error(f"{field}: must be true or false (got {shown(raw)})")
    return raw


def text(raw, field: str, what: str = "a non-empty string", *, error=InputError) -> str:
    """A non-empty string."""
    if not isinstance(raw, str) or not raw.strip():
        raise error(f"{field}: must be {what} (got {shown(raw)})")
    return raw


def table(doc: dict, name: str, *, error=InputError, needed: bool = False) -> dict | None:
    """The sub-table ``[name]`` of a parsed TOML document (None if absent and not needed)."""
    raw = doc.get(name)
    if raw is None:
        if needed:
            raise error(f"[{name}]: missing section")
        return None
    if not isinstance(raw, dict):
        raise error(f"[{name}]: must be a table ([{name}] followed by key = value lines)")
    return raw


def check_keys(raw: dict, where: str, known, *, error=InputError, hint: str = "") -> None:
    """Refuse the first key of ``raw`` that is not in ``known``, with the known keys."""
    for key in raw:
        if key not in known:
            raise error(f"{where} {key}: unknown key{hint} (known: {', '.join(known)})")


# ------------------------------------------------------------------------------ files

def read_text(path, what: str = "a text file", *, error=InputError,
              decode_errors: str = "strict") -> str:
    """The text of the file at ``path`` (UTF-8; a byte-order mark is dropped). A missing file,
    a folder, an unreadable or a non-UTF-8 file raise ``error``: ``<file>: cannot read:
    <why>`` (``what`` names the file expected, e.g. ``"a track file"``). ``decode_errors``
    as in :meth:`bytes.decode` (``"replace"`` for formats whose comments may hold any
    bytes)."""
    name = one_line(path)
    try:
        return Path(path).read_text(encoding="utf-8-sig", errors=decode_errors)
    except FileNotFoundError:
        raise error(f"{name}: cannot read: file not found") from None
    except IsADirectoryError:
        raise error(f"{name}: cannot read: is a folder, not {what}") from None
    except UnicodeDecodeError:
        raise error(f"{name}: cannot read: not UTF-8 text") from None
    except OSError as err:
        raise error(one_line(f"{name}: cannot read: {err.strerror or err}")) from None


# ------------------------------------------------------------------------------ numbers in text

_DIGITS = r"[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)"
#: a plain decimal number (what a CSV cell holds)
NUMBER_RE = re.compile(_DIGITS + r"(?:[eE][+-]?[0-9]+)?")
_FORTRAN_RE = re.compile(_DIGITS + r"(?:[eEdD][+-]?[0-9]+)?")
_NONFINITE_RE = re.compile(r"[+-]?(?:nan|inf|infinity)", re.IGNORECASE)
_NUMBER_UNIT_RE = re.compile(_DIGITS + r"(?:[eE][+-]?[0-9]+)?\s*[A-Za-zµ%°][A-Za-z0-9/%°µ·^*² ]*")
#: a metadata key: a letter, then letters, digits, ``_ . -``
KEY_RE = re.compile(r"[A-Za-z][A-Za-z0-9_.\-]*")
_META_RE = re.compile(r"([A-Za-z][A-Za-z0-9_.\-]*)\s*:(?:\s+(.*))?")


def plain_number(cell: str, *, hint: str = "", nan_hint: str = "", fortran: bool = False) -> float:
    """The finite number written in ``cell`` (no unit, no NaN/inf); ``fortran`` also accepts
    the exponent letter ``D`` (``1.5D-3``). Anything else raises :class:`ValueError` whose
    message is the problem (``missing value``, ``'3 mm' is not a plain number; units belong in
    the header (<hint>)``, ...); ``nan_hint`` is appended to the NaN/inf message."""
    cell = cell.strip()
    if (_FORTRAN_RE if fortran else NUMBER_RE).fullmatch(cell):
        val = float(cell.replace("D", "E").replace("d", "e") if fortran else cell)
        if not math.isfinite(val):
            raise ValueError(f"number too large ({cell[:20]})")
        return val
    if not cell:
        raise ValueError("missing value")
    if _NONFINITE_RE.fullmatch(cell):
        what = "NaN" if "nan" in cell.lower() else "infinite value"
        raise ValueError(f"{what} ({cell}): every cell must be a finite number{nan_hint}")
    if _NUMBER_UNIT_RE.fullmatch(cell):
        raise ValueError(f"{cell!r} is not a plain number; units belong in the header"
                         + (f" ({hint})" if hint else ""))
    raise ValueError(f"{cell!r} is not a plain number")


# ------------------------------------------------------------------------------ CSV tables

@dataclass
class CsvTable:
    """A CSV file as read by :func:`read_csv_table`: ``meta`` (lower-cased keys, string
    values; free ``#`` text under ``"comment"``) with the line of each key, the ``header``
    (column names) and its line, and the data ``rows`` as ``(line, [cells])``. Its methods
    read cells and raise ``error`` with the table's one-line form."""

    name: str
    error: type = InputError
    meta: dict = field(default_factory=dict)
    meta_line: dict = field(default_factory=dict)
    header: list = field(default_factory=list)
    header_line: int = 0
    rows: list = field(default_factory=list)

    def fail(self, msg: str, line: int | None = None, column: str | None = None, key=None):
        """Raise ``error``: ``<file>: line N, column 'c', metadata 'k': msg`` (the parts
        given)."""
        where = [w for w in (f"line {line}" if line is not None else None,
                             f"column '{column}'" if column is not None else None,
                             f"metadata '{key}'" if key is not None else None) if w]
        head = self.name + (": " + ", ".join(where) if where else "")
        raise self.error(one_line(f"{head}: {msg}"))

    def number(self, cell: str, line: int, column: str, hint: str = "",
               nan_hint: str = "") -> float:
        """One cell as a finite number (:func:`plain_number`)."""
        try:
            return plain_number(cell, hint=hint, nan_hint=nan_hint)
        except ValueError as err:
            self.fail(str(err), line=line, column=column)

    def column(self, col: str, hint: str = "", nan_hint: str = ""):
        """(values, lines) of the column ``col``, every cell a finite number."""
        import numpy as np

        j = self.header.index(col)
        vals = [self.number(cells[j], line, col, hint, nan_hint) for line, cells in self.rows]
        return np.asarray(vals, dtype=float), [line for line, _ in self.rows]

    def need_rows(self, minimum: int, what: str = "the table", n: int | None = None) -> None:
        """Refuse fewer than ``minimum`` data rows (``n``, default all), at the last row."""
        n = len(self.rows) if n is None else n
        if n < minimum:
            last = self.rows[-1][0] if self.rows else self.header_line
            self.fail(f"{what} has {n} data row(s); at least {minimum} are needed", line=last)

    def meta_quantity(self, key: str, dimension: str, rule=POS) -> float:
        """The metadata value ``key`` as a quantity in SI (a bare number is SI, as in the TOML
        files; see :func:`quantity`)."""
        raw = self.meta[key]
        line = self.meta_line.get(key)
        where = self.name + ": " + ", ".join(
            ([f"line {line}"] if line is not None else []) + [f"metadata '{key}'"])
        val = quantity(float(raw) if NUMBER_RE.fullmatch(raw) else raw, where, dimension,
                       error=self.error)
        return check_rule(where, val, rule, raw, error=self.error)


def _cells(table: CsvTable, line: str, lineno: int) -> list[str]:
    try:
        return [c.strip() for c in next(csv.reader([line], strict=True))]
    except csv.Error as exc:
        table.fail(f"unreadable CSV ({exc})", line=lineno)


def _metadata(table: CsvTable, body: str, lineno: int) -> None:
    match = _META_RE.fullmatch(body)
    if match and match.group(1).lower() != "comment":
        key = match.group(1).lower()
        if key in table.meta:
            table.fail(f"given twice (lines {table.meta_line[key]} and {lineno})", line=lineno,
                       key=key)
        table.meta[key] = (match.group(2) or "").strip()
        table.meta_line[key] = lineno
        return
    text = (match.group(2) or "").strip() if match else body
    if text or match:
        meta = table.meta
        meta["comment"] = f"{meta['comment']}\n{text}" if "comment" in meta else text


def read_csv_table(path, what: str, *, error=InputError, expected: str | None = None) -> CsvTable:
    """Read a CSV file of the shared layout (module docstring) into a :class:`CsvTable`.

    Refused here, with ``error``: an unreadable file, no header row, a header cell that is
    empty, a number or repeated, a ``#`` line after the header, a row with another number of
    fields than the header. ``what`` names the file's kind in messages (``"time history"``);
    ``expected`` says what the header should hold (default: the columns of the ``what``)."""
    name = one_line(path)
    article = "an" if what[:1].lower() in "aeiou" else "a"
    text = read_text(path, f"{article} {what} file", error=error)
    expected = expected or f"a header row naming the columns of the {what}"
    lines = text.splitlines()
    table = CsvTable(name, error)
    if not any(ln.strip() for ln in lines):
        table.fail(f"empty file: no header row (expected {expected}, then the data)")
    i = 0
    while i < len(lines) and (not lines[i].strip() or lines[i].strip().startswith("#")):
        if lines[i].strip():
            _metadata(table, lines[i].strip()[1:].strip(), i + 1)
        i += 1
    if i == len(lines):
        table.fail(f"no header row (only metadata lines; expected {expected}, then the data)")
    table.header_line = hl = i + 1
    names = _cells(table, lines[i], hl)
    numeric = [n for n in names if NUMBER_RE.fullmatch(n)]
    if numeric:
        table.fail(f"missing header row? column name {numeric[0]!r} is a number (expected "
                   f"{expected})", line=hl)
    for k, n in enumerate(names):
        if not n:
            table.fail(f"empty column name at position {k + 1} (header is: {','.join(names)})",
                       line=hl)
        if names.index(n) != k:
            table.fail(f"duplicate column '{n}' (positions {names.index(n) + 1} and {k + 1})",
                       line=hl)
    table.header = names
    for j in range(i + 1, len(lines)):
        raw = lines[j].strip()
        if not raw:
            continue
        if raw.startswith("#"):
            table.fail("comment/metadata lines must come before the header row", line=j + 1)
        cells = _cells(table, lines[j], j + 1)
        if len(cells) != len(names):
            table.fail(f"row has {len(cells)} field(s) but the header has {len(names)} "
                       f"({','.join(names)})", line=j + 1)
        table.rows.append((j + 1, cells))
    return table


def metadata_lines(meta, name: str, *, error=InputError, drop=()) -> list[str]:
    """``# key: value`` lines of ``meta`` for a CSV file that :func:`read_csv_table` reads
    back (keys lower-cased; a multi-line ``comment`` becomes one ``# comment:`` line per line,
    last). Keys must be plain names (:data:`KEY_RE`), values one line; ``drop`` lists keys
    left out."""
    out = []
    comment = None
    for key, value in (meta or {}).items():
        k = str(key).strip().lower()
        if not KEY_RE.fullmatch(k):
            raise error(f"{name}: metadata key {key!r}: must start with a letter and hold "
                        "only letters, digits, '_', '.', '-'")
        if k in drop:
            continue
        if k == "comment":
            comment = str(value)
            continue
        v = str(value)
        if "\n" in v or "\r" in v:
            raise error(f"{name}: metadata '{k}': value must be one line")
        out.append(f"# {k}: {v.strip()}")
    if comment is not None:
        out.extend(f"# comment: {ln.strip()}" for ln in comment.splitlines())
    return out


def write_csv_table(path, head, columns, rows) -> None:
    """Write ``head`` lines (:func:`metadata_lines`), the header ``columns`` and ``rows``
    (sequences of cell strings) as CSV, atomically."""
    from .._util.files import atomic_write

    def _write(fh):
        for ln in head:
            fh.write(ln + "\n")
        wr = csv.writer(fh, lineterminator="\n")
        wr.writerow(columns)
        wr.writerows(rows)

    atomic_write(path, _write)
