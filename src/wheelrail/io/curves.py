"""Measured curves for the identification code: the CSV format, its strict readers and writers.

Two kinds of file (see ``docs/curve_format.md``):

* a **quasi-static adhesion curve** — adhesion coefficient against creepage, longitudinal
  (``x``) and/or lateral (``y``): :func:`load_adhesion_curve` → :class:`AdhesionCurve`,
  :func:`write_adhesion_curve`;
* a **time history** — signals named like the results columns (``ws1.y``, ``ws1.psi``,
  ``ws2.w1.N2`` …) against time, for dynamic fits: :func:`load_time_history` →
  :class:`TimeHistory`, :func:`write_time_history`.

Both start with optional metadata lines ``# key: value`` and then a header row. Units live in
the header only (``ws1.y_mm``, ``t_ms``, ``creepage_percent``, ``force_kN``); cells are plain
numbers. Everything returned is SI. **Mixed-units rule**: one quantity is given in one unit —
the same quantity in two columns (``creepage`` and ``creepage_percent``, ``ws1.y_m`` and
``ws1.y_mm``, ``t_s`` and ``t_ms``) is refused, and in a time history all the signals of one
dimension (lengths, angles, forces) use the same unit.

Anything that cannot be used raises :class:`CurveError` with one line that names the file,
the line (1-based, as in the file: metadata, header and blank lines count) and the column or
metadata key, and says what is wrong. Pure numpy, no JAX.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field

import numpy as np

from .._util.errors import InputError
from .._util.units import UNITS
from .fields import metadata_lines, one_line, read_csv_table, write_csv_table

__all__ = [  # noqa: RUF022  (the order of the brief: errors, results, readers, writers)
    "CurveError",
    "AdhesionCurve",
    "TimeHistory",
    "load_adhesion_curve",
    "load_time_history",
    "write_adhesion_curve",
    "write_time_history",
]

#: minimum number of points of an adhesion curve, per direction present, and of a time history.
MIN_POINTS = 2
#: number format of the writers (round trip exact to ~1e-12 relative).
NUMBER_FORMAT = "%.12g"

#: dimension -> {lower-cased unit suffix: (spelling, factor to SI)}; the factors are those
#: of :data:`wheelrail._util.units.UNITS`.
SIGNAL_UNITS: dict[str, dict[str, tuple[str, float]]] = {
    dim: {u.lower(): (u, UNITS[dim][u.lower()]) for u in spelled}
    for dim, spelled in {"length": ("m", "mm"), "angle": ("rad", "mrad"),
                         "force": ("N", "kN")}.items()
}
TIME_UNITS: dict[str, tuple[str, float]] = {u: (u, UNITS["time"][u]) for u in ("s", "ms")}
#: default units of :func:`write_time_history`
DEFAULT_UNITS = {"time": "s", "length": "mm", "angle": "mrad", "force": "kN"}

#: last component of a signal name -> dimension
BODY_FIELDS = {"y": "length", "psi": "angle"}
WHEEL_FIELDS = {
    "penetration": "length",
    "N1": "force", "N2": "force", "Sx1": "force", "Sy1": "force", "Sx2": "force",
    "Ss2": "force", "Y": "force",
}
_BODY_RE = re.compile(r"(?:ws|bogie)[1-9][0-9]*|carbody")
_WHEEL_RE = re.compile(r"ws[1-9][0-9]*\.w[12]")
#: the hint of a cell with a unit in a column without its own
_COLUMNS_HINT = "see the column names in docs/curve_format.md"

ADHESION_COLUMNS = ("direction", "creepage", "creepage_percent", "adhesion", "force_kN",
                    "force_N", "weight")


class CurveError(InputError):
    """A curve file (or writer input) that cannot be used; the message is one line naming the
    file, the line and column or metadata key, and the problem."""


# --------------------------------------------------------------------------------------------
# results
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class AdhesionCurve:
    """A quasi-static adhesion curve: one entry per point, both directions in one table.

    ``direction`` ("x" longitudinal, "y" lateral), ``creepage`` (dimensionless), ``adhesion``
    (tangential force / normal load), ``weight`` (≥ 0, 1 where the file has none), ``meta``
    (metadata, lower-cased keys, string values), ``source`` (the file, or "" when built here),
    ``wheel_load`` [N] and ``speed`` [m/s] from the ``# wheel_load:`` and ``# speed:`` lines
    (None where the file has none; Polach's law and Kalker's creep stiffness need them).
    """

    direction: np.ndarray
    creepage: np.ndarray
    adhesion: np.ndarray
    weight: np.ndarray
    meta: dict = field(default_factory=dict)
    source: str = ""
    wheel_load: float | None = None
    speed: float | None = None

    @property
    def directions(self) -> tuple[str, ...]:
        """Directions present, in the order "x", "y"."""
        return tuple(d for d in ("x", "y") if np.any(self.direction == d))

    def select(self, direction: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(creepage, adhesion, weight) of one direction ("x" or "y"), in file order."""
        if direction not in ("x", "y"):
            raise ValueError(f"direction must be 'x' or 'y' (got {direction!r})")
        sel = self.direction == direction
        return self.creepage[sel], self.adhesion[sel], self.weight[sel]

    def __len__(self) -> int:
        return int(self.creepage.size)


@dataclass(frozen=True, eq=False)
class TimeHistory:
    """A measured or synthetic time history, SI throughout.

    ``t`` [s] strictly increasing; ``signals`` name → values (m, rad, N), names as the results
    columns (``ws1.y``, ``ws2.w1.N2`` …) in file order; ``weights`` name → per-sample weight
    (ones where the file has no ``<signal>_weight`` column); ``mask`` bool (True = use);
    ``speed`` [m/s] from the required ``# speed:`` line; ``meta`` all metadata (lower-cased
    keys, string values); ``source`` the file; ``units`` the units the file used, per signal
    and for ``"t"``.
    """

    t: np.ndarray
    signals: dict
    weights: dict
    mask: np.ndarray
    speed: float
    meta: dict = field(default_factory=dict)
    source: str = ""
    units: dict = field(default_factory=dict)

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(self.signals)

    def __len__(self) -> int:
        return int(self.t.size)


# --------------------------------------------------------------------------------------------
# reading (the table itself: wheelrail.io.fields.read_csv_table)
# --------------------------------------------------------------------------------------------


def _split_unit(col: str) -> tuple[str, str | None]:
    base, sep, unit = col.rpartition("_")
    return (base, unit) if sep and base else (col, None)


# --------------------------------------------------------------------------------------------
# adhesion curves
# --------------------------------------------------------------------------------------------


def load_adhesion_curve(path, *, check_signs: bool = False) -> AdhesionCurve:
    """Read a quasi-static adhesion curve (see ``docs/curve_format.md``).

    Columns: ``direction`` (x/y), ``creepage`` or ``creepage_percent``, ``adhesion`` or
    ``force_kN``/``force_N`` (then ``# wheel_load: ...`` is required), optional ``weight``.
    Raises :class:`CurveError` (one line) for anything that cannot be used. ``check_signs``
    (a curve to fit a creep law to, which is odd in the creepage): every point's adhesion has
    the sign of its creepage (or one of them is 0), and each direction has a point of
    non-zero creepage.
    """
    tab = read_csv_table(path, "adhesion curve", error=CurveError)
    hl = tab.header_line
    found = ",".join(tab.header)
    creep_cols, force_cols, adh_cols = [], [], []
    for col in tab.header:
        if col in ("direction", "weight"):
            continue
        if col == "adhesion":
            adh_cols.append(col)
            continue
        base, unit = _split_unit(col)
        if col == "creepage" or base == "creepage":
            if unit is not None and unit.lower() != "percent":
                tab.fail(f"unknown unit suffix '_{unit}' for creepage (write 'creepage' for a "
                         "dimensionless value or 'creepage_percent' for %)", line=hl, column=col)
            creep_cols.append(col)
            continue
        if base == "force" or col == "force":
            if unit is None or unit.lower() not in SIGNAL_UNITS["force"]:
                what = "no unit suffix" if unit is None else f"unknown unit suffix '_{unit}'"
                tab.fail(f"{what} for a force (write force_kN or force_N)", line=hl, column=col)
            force_cols.append(col)
            continue
        tab.fail(f"unknown column (known: {', '.join(ADHESION_COLUMNS)})", line=hl, column=col)
    if "direction" not in tab.header:
        tab.fail(f"missing column 'direction' (header is: {found})", line=hl)
    if not creep_cols:
        tab.fail(f"missing column 'creepage' or 'creepage_percent' (header is: {found})", line=hl)
    if len(creep_cols) > 1:
        tab.fail(f"mixed units: creepage is given twice ({' and '.join(creep_cols)}); "
                 "give one creepage column", line=hl)
    given = adh_cols + force_cols
    if not given:
        tab.fail(f"missing column 'adhesion' (or force_kN/force_N with '# wheel_load:') "
                 f"(header is: {found})", line=hl)
    if len(given) > 1:
        tab.fail(f"mixed units: the tangential force is given twice ({' and '.join(given)}); "
                 "give one of adhesion, force_kN, force_N", line=hl)
    tab.need_rows(MIN_POINTS, "the curve")

    # direction
    jd = tab.header.index("direction")
    dirs = []
    for line, cells in tab.rows:
        d = cells[jd].lower()
        if d not in ("x", "y"):
            tab.fail(f"direction must be x (longitudinal) or y (lateral) (got {cells[jd]!r})",
                     line=line, column="direction")
        dirs.append(d)
    direction = np.asarray(dirs, dtype="<U1")

    # creepage
    ccol = creep_cols[0]
    percent = ccol != "creepage"
    creepage, lines = tab.column(ccol, "creepage_percent for %" if not percent else
                              "the column is in %")
    if percent:
        creepage = creepage * 1e-2
    for c, line in zip(creepage, lines):
        if not -1.0 <= c <= 1.0:
            hint = (f" ({c * 100:g} %)" if percent else
                    " (a value in %? name the column creepage_percent)")
            tab.fail(f"creepage {c:g} outside [-1, 1]{hint}", line=line, column=ccol)

    # adhesion
    acol = given[0]
    if acol == "adhesion":
        adhesion, _ = tab.column(acol, "adhesion is dimensionless")
    else:
        unit = SIGNAL_UNITS["force"][_split_unit(acol)[1].lower()]
        force, _ = tab.column(acol, f"the column is in {unit[0]}")
        if "wheel_load" not in tab.meta:
            tab.fail(f"column '{acol}' needs the wheel load: add a line '# wheel_load: 113 kN'",
                     key="wheel_load")
        q = tab.meta_quantity("wheel_load", "force")
        adhesion = force * unit[1] / q

    # weight
    if "weight" in tab.header:
        weight, lines = tab.column("weight", _COLUMNS_HINT)
        for w, line in zip(weight, lines):
            if w < 0:
                tab.fail(f"negative weight {w:g} (weights must be >= 0)", line=line,
                         column="weight")
    else:
        weight = np.ones_like(creepage)

    for d in ("x", "y"):
        sel = direction == d
        n = int(np.count_nonzero(sel))
        if n == 0:
            continue
        rows = [line for (line, _), s in zip(tab.rows, sel) if s]
        if check_signs:
            _check_signs(tab, d, creepage[sel], adhesion[sel], rows, ccol, acol)
        if n < MIN_POINTS:
            tab.fail(f"direction {d} has only {n} point; at least {MIN_POINTS} are needed per "
                     "direction present", line=rows[0], column="direction")
        if not np.any(weight[sel] > 0):
            tab.fail(f"every weight of direction {d} is 0", column="weight")
    load = tab.meta_quantity("wheel_load", "force") if "wheel_load" in tab.meta else None
    speed = tab.meta_quantity("speed", "speed") if "speed" in tab.meta else None
    return AdhesionCurve(direction, creepage, adhesion, weight, dict(tab.meta), tab.name,
                         load, speed)


def _check_signs(tab, d, creepage, adhesion, rows, ccol, acol) -> None:
    """Adhesion with the sign of the creepage at every point of direction ``d`` (the creep
    laws are odd: k(−ε) = −k(ε)), and some creepage that is not 0."""
    if not np.any(creepage != 0):
        tab.fail(f"direction {d}: every creepage is 0; the curve says nothing about the law",
                 line=rows[0], column=ccol)
    bad = np.nonzero(creepage * adhesion < 0)[0]
    if bad.size:
        k = int(bad[0])
        tab.fail(f"direction {d}: adhesion {adhesion[k]:g} has the opposite sign of creepage "
                 f"{creepage[k]:g} ({bad.size} of {creepage.size} points); the creep law is odd, "
                 "k(-creepage) = -k(creepage): give the adhesion with the sign of the creepage",
                 line=rows[k], column=acol)


# --------------------------------------------------------------------------------------------
# time histories
# --------------------------------------------------------------------------------------------


def _signal_dimension(sig: str) -> str | None:
    """Dimension of a results-column name (``ws1.y`` → length) or None if not a signal."""
    head, sep, last = sig.rpartition(".")
    if not sep:
        return None
    if last in BODY_FIELDS and _BODY_RE.fullmatch(head):
        return BODY_FIELDS[last]
    if last in WHEEL_FIELDS and _WHEEL_RE.fullmatch(head):
        return WHEEL_FIELDS[last]
    return None


def load_time_history(path) -> TimeHistory:
    """Read a time history (see ``docs/curve_format.md``).

    Required: ``# speed: <value> [m/s|km/h]`` (> 0), a time column ``t_s`` or ``t_ms``
    (strictly increasing), at least one signal column ``<signal>_<unit>``. Optional:
    ``<signal>_weight`` columns and a ``mask`` column (1 use, 0 ignore). Raises
    :class:`CurveError` (one line) for anything that cannot be used.
    """
    tab = read_csv_table(path, "time history", error=CurveError)
    hl = tab.header_line
    found = ",".join(tab.header)
    time_cols: list[str] = []
    sig_cols: dict[str, list[str]] = {}  # signal -> columns
    weight_cols: dict[str, str] = {}
    for col in tab.header:
        if col == "mask":
            continue
        if col in ("t", "time"):
            tab.fail("no unit suffix for time (write t_s or t_ms)", line=hl, column=col)
        base, unit = _split_unit(col)
        if base == "t":
            if unit.lower() not in TIME_UNITS:
                tab.fail(f"unknown unit suffix '_{unit}' for time (write t_s or t_ms)", line=hl,
                         column=col)
            time_cols.append(col)
            continue
        if unit is None or _signal_dimension(base) is None:
            dim = _signal_dimension(col)
            if dim is not None:
                alts = " or ".join(f"{col}_{s}" for s, _ in SIGNAL_UNITS[dim].values())
                tab.fail(f"no unit suffix (write {alts})", line=hl, column=col)
            tab.fail("unknown column (expected t_s or t_ms, <signal>_<unit> such as ws1.y_mm, "
                     "ws1.psi_mrad, ws2.w1.N2_kN, <signal>_weight, or mask)", line=hl,
                     column=col)
        dim = _signal_dimension(base)
        if unit == "weight":
            weight_cols[base] = col
            continue
        if unit.lower() not in SIGNAL_UNITS[dim]:
            tab.fail(f"unknown unit suffix '_{unit}' for {base}, a {dim} (accepted: "
                     f"{', '.join(s for s, _ in SIGNAL_UNITS[dim].values())})", line=hl,
                     column=col)
        sig_cols.setdefault(base, []).append(col)

    # mixed units
    if len(time_cols) > 1:
        tab.fail(f"mixed units: time is given twice ({' and '.join(time_cols)}); give one "
                 "time column", line=hl)
    for sig, cols in sig_cols.items():
        if len(cols) > 1:
            tab.fail(f"mixed units: {sig} is given twice ({' and '.join(cols)}); give each "
                     "signal once", line=hl)
    by_dim: dict[str, dict[str, str]] = {}
    for sig, (col,) in sig_cols.items():
        dim = _signal_dimension(sig)
        spelled = SIGNAL_UNITS[dim][_split_unit(col)[1].lower()][0]
        by_dim.setdefault(dim, {}).setdefault(spelled, col)
    for dim, units in by_dim.items():
        if len(units) > 1:
            a, b = list(units.items())[:2]
            tab.fail(f"mixed units: the file mixes {a[0]} and {b[0]} for {dim}s ({a[1]} and "
                     f"{b[1]}); give every {dim} in the same unit", line=hl)
    if not time_cols:
        tab.fail(f"missing time column 't_s' or 't_ms' (header is: {found})", line=hl)
    if not sig_cols:
        tab.fail(f"no signal columns (expected <signal>_<unit> such as ws1.y_mm; header is: "
                 f"{found})", line=hl)
    for sig, col in weight_cols.items():
        if sig not in sig_cols:
            tab.fail(f"weight column for {sig}, which the file does not give", line=hl,
                     column=col)

    # speed
    if "speed" not in tab.meta:
        tab.fail("missing: add a line '# speed: 30 m/s' (the running speed, > 0)", key="speed")
    speed = tab.meta_quantity("speed", "speed")

    tab.need_rows(MIN_POINTS, "the time history")

    tcol = time_cols[0]
    tunit = TIME_UNITS[_split_unit(tcol)[1].lower()]
    t, lines = tab.column(tcol, f"the column is in {tunit[0]}")
    t = t * tunit[1]
    for k in range(1, t.size):
        if not t[k] > t[k - 1]:
            tab.fail(f"time not strictly increasing ({t[k] / tunit[1]:.12g} after "
                     f"{t[k - 1] / tunit[1]:.12g} on line {lines[k - 1]})", line=lines[k],
                     column=tcol)

    signals, weights, units = {}, {}, {"t": tunit[0]}
    for sig, (col,) in sig_cols.items():
        spelled, factor = SIGNAL_UNITS[_signal_dimension(sig)][_split_unit(col)[1].lower()]
        vals, _ = tab.column(col, f"the column is in {spelled}",
                          " (write any number and set mask = 0 to ignore a sample)")
        signals[sig] = vals * factor
        units[sig] = spelled
    for sig in signals:
        if sig in weight_cols:
            col = weight_cols[sig]
            w, lines = tab.column(col, "weights are dimensionless")
            for v, line in zip(w, lines):
                if v < 0:
                    tab.fail(f"negative weight {v:g} (weights must be >= 0)", line=line,
                             column=col)
            weights[sig] = w
        else:
            weights[sig] = np.ones_like(t)

    if "mask" in tab.header:
        m, lines = tab.column("mask", "mask is 1 (use) or 0 (ignore)")
        for v, line in zip(m, lines):
            if v not in (0.0, 1.0):
                tab.fail(f"mask must be 1 (use) or 0 (ignore) (got {v:g})", line=line,
                         column="mask")
        mask = m == 1.0
        if not np.any(mask):
            tab.fail("every sample is masked out (mask = 0 on every row)", column="mask")
    else:
        mask = np.ones(t.shape, dtype=bool)
    return TimeHistory(t, signals, weights, mask, speed, dict(tab.meta), tab.name, units)


# --------------------------------------------------------------------------------------------
# writers
# --------------------------------------------------------------------------------------------


def _fmt(v: float) -> str:
    return NUMBER_FORMAT % v


def _array(name: str, what: str, values, n: int | None = None) -> np.ndarray:
    try:
        a = np.asarray(values, dtype=float).ravel()
    except (TypeError, ValueError):
        raise CurveError(f"{name}: {what}: must be numbers") from None
    if n is not None and a.size != n:
        raise CurveError(f"{name}: {what}: has {a.size} value(s), expected {n}")
    bad = np.nonzero(~np.isfinite(a))[0]
    if bad.size:
        raise CurveError(f"{name}: {what}: value {a[bad[0]]} at index {bad[0]} is not finite")
    return a


def write_adhesion_curve(path, direction, creepage, adhesion, weight=None, meta=None) -> None:
    """Write an adhesion curve that :func:`load_adhesion_curve` reads back exactly.

    ``direction``: one "x"/"y" for every point, or a single "x"/"y" for all; ``creepage``
    dimensionless (written as ``creepage``); ``adhesion`` dimensionless; ``weight`` optional
    (a ``weight`` column is written only when given); ``meta`` written as ``# key: value``.
    Written atomically (``results.atomic_write``).
    """
    name = one_line(path)
    c = _array(name, "creepage", creepage)
    a = _array(name, "adhesion", adhesion, c.size)
    if isinstance(direction, str):
        d = np.full(c.size, direction.lower(), dtype=object)
    else:
        d = np.asarray([str(v).lower() for v in np.asarray(direction).ravel()], dtype=object)
    if d.size != c.size:
        raise CurveError(f"{name}: direction: has {d.size} value(s), expected {c.size}")
    for k, v in enumerate(d):
        if v not in ("x", "y"):
            raise CurveError(f"{name}: direction: must be x or y (got {v!r} at index {k})")
    if np.any(np.abs(c) > 1.0):
        k = int(np.argmax(np.abs(c) > 1.0))
        raise CurveError(f"{name}: creepage: {c[k]:g} at index {k} outside [-1, 1]")
    w = None if weight is None else _array(name, "weight", weight, c.size)
    if w is not None and np.any(w < 0):
        raise CurveError(f"{name}: weight: negative value at index {int(np.argmax(w < 0))}")
    head = metadata_lines(meta, name, error=CurveError)
    cols = ["direction", "creepage", "adhesion"] + (["weight"] if w is not None else [])
    rows = ([d[k], _fmt(c[k]), _fmt(a[k])] + ([_fmt(w[k])] if w is not None else [])
            for k in range(c.size))
    write_csv_table(path, head, cols, rows)


def _unit_of(name: str, sig: str, dim: str, units: dict) -> tuple[str, float]:
    want = units.get(sig, units.get(dim, DEFAULT_UNITS[dim]))
    key = str(want).strip().lower()
    if key not in SIGNAL_UNITS[dim]:
        raise CurveError(f"{name}: units: {want!r} is not a unit for {sig}, a {dim} "
                         f"(accepted: {', '.join(s for s, _ in SIGNAL_UNITS[dim].values())})")
    return SIGNAL_UNITS[dim][key]


def write_time_history(path, t, signals: dict, speed: float, units: dict | None = None,
                       weights=None, mask=None, meta=None) -> None:
    """Write a time history that :func:`load_time_history` reads back exactly.

    ``t`` [s], strictly increasing; ``signals`` name → SI values (names as the results
    columns: ``ws1.y``, ``ws1.psi``, ``ws2.w1.N2`` …); ``speed`` [m/s] > 0 (written as
    ``# speed: … m/s``; a ``speed`` entry in ``meta`` is replaced). ``units`` chooses the file
    units by dimension (``{"length": "m", "angle": "rad", "force": "N", "time": "ms"}``) or by
    signal name; defaults mm, mrad, kN, s. The mixed-units rule applies: every signal of one
    dimension gets the same unit. ``weights``: name → per-sample weights (written as
    ``<signal>_weight``); ``mask``: bool/0-1 per sample (written as a ``mask`` column).
    Written atomically (``results.atomic_write``).
    """
    name = one_line(path)
    units = dict(units or {})
    tt = _array(name, "t", t)
    if tt.size < MIN_POINTS:
        raise CurveError(f"{name}: t: has {tt.size} value(s); at least {MIN_POINTS} are needed")
    if np.any(np.diff(tt) <= 0):
        k = int(np.argmax(np.diff(tt) <= 0)) + 1
        raise CurveError(f"{name}: t: not strictly increasing at index {k}")
    try:
        v = float(speed)
    except (TypeError, ValueError):
        raise CurveError(f"{name}: speed: must be a number in m/s (got {speed!r})") from None
    if not (math.isfinite(v) and v > 0):
        raise CurveError(f"{name}: speed: must be a finite number > 0 in m/s (got {speed!r})")
    if not signals:
        raise CurveError(f"{name}: signals: at least one signal is needed")
    tkey = str(units.get("time", units.get("t", DEFAULT_UNITS["time"]))).strip().lower()
    if tkey not in TIME_UNITS:
        raise CurveError(f"{name}: units: {tkey!r} is not a time unit (accepted: s, ms)")
    tspell, tfac = TIME_UNITS[tkey]
    for key in units:
        if key not in ("time", "t", *DEFAULT_UNITS) and key not in signals:
            raise CurveError(f"{name}: units: {key!r} is neither a dimension (time, length, "
                             "angle, force) nor one of the signals")
    cols = [f"t_{tspell}"]
    data = [tt / tfac]
    used: dict[str, dict[str, str]] = {}
    weights = dict(weights or {})
    for sig in weights:
        if sig not in signals:
            raise CurveError(f"{name}: weights: {sig!r} is not one of the signals")
    for sig, values in signals.items():
        dim = _signal_dimension(str(sig))
        if dim is None:
            raise CurveError(f"{name}: signals: {sig!r} is not a signal name (e.g. ws1.y, "
                             "ws1.psi, ws2.w1.N2, ws1.w2.Y, ws1.w1.penetration)")
        spelled, fac = _unit_of(name, sig, dim, units)
        used.setdefault(dim, {}).setdefault(spelled, sig)
        if len(used[dim]) > 1:
            (u1, s1), (u2, s2) = list(used[dim].items())[:2]
            raise CurveError(f"{name}: units: mixed units for {dim}s ({s1} in {u1}, {s2} in "
                             f"{u2}); every {dim} must use the same unit")
        cols.append(f"{sig}_{spelled}")
        data.append(_array(name, f"signals[{sig!r}]", values, tt.size) / fac)
        if sig in weights:
            w = _array(name, f"weights[{sig!r}]", weights[sig], tt.size)
            if np.any(w < 0):
                raise CurveError(f"{name}: weights[{sig!r}]: negative value at index "
                                 f"{int(np.argmax(w < 0))}")
            cols.append(f"{sig}_weight")
            data.append(w)
    m = None
    if mask is not None:
        m = np.asarray(mask).ravel()
        if m.size != tt.size:
            raise CurveError(f"{name}: mask: has {m.size} value(s), expected {tt.size}")
        if not np.all((m == 0) | (m == 1)):
            raise CurveError(f"{name}: mask: values must be 1 (use) / 0 (ignore) or booleans")
        m = m.astype(bool)
        cols.append("mask")
    head = [f"# speed: {_fmt(v)} m/s"] + metadata_lines(meta, name, error=CurveError,
                                                          drop=("speed",))
    rows = ([_fmt(col[k]) for col in data] + (["1" if m[k] else "0"] if m is not None else [])
            for k in range(tt.size))
    write_csv_table(path, head, cols, rows)
