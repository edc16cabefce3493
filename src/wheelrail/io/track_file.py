"""The track file format (TOML) and its validating reader.

A track file lists the elements of the design line (straights, transition spirals, circular
curves with cant) from a start distance, and optionally a lateral alignment irregularity (a
CSV file or a named spectrum) and a turnout's switch panel. :func:`load_track` reads it into a
:class:`wheelrail.track.layout.Track`; :func:`track_from_dict` does the same for a parsed document.
See ``docs/track_format.md`` for every key and ``src/wheelrail/data/track/*.toml`` for examples.

Numbers are SI; strings ``"number unit"`` are converted (``"600 m"``, ``"100 mm"``). A missing
key, an unknown key, a wrong unit, a NaN/inf, a value out of range or elements that do not fit
together raise :class:`TrackFileError` with one line naming the section (``[track]``,
``[element 3]``, ``[irregularity]``, ``[turnout]``), the key and the problem.

:func:`track_summary` lists every circular curve of a track with its balance speed, cant
deficiency and uncompensated lateral acceleration at a running speed (what ``wheelrail
simulate --track`` prints).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .._util.errors import InputError
from .._util.ranges import check_range
from ..track.layout import (
    GRAVITY,
    Track,
    TrackElement,
    balance_speed,
    build_track,
    cant_deficiency,
)
from .fields import (ANY, NONNEG, POS, check_keys, choice, integer, one_line, quantity, shown,
                     table, text)
from .toml import load_document

__all__ = [
    "GAUGES",
    "MIN_RADIUS",
    "TrackFileError",
    "format_summary",
    "load_track",
    "track_from_dict",
    "track_summary",
]

#: nominal track gauge [m] -> distance between the rails' running circles s_rail [m].
GAUGES: dict[float, float] = {1.435: 1.5, 1.520: 1.6}
#: smallest curve radius accepted [m]: below it the small-angle track model
#: (:mod:`wheelrail.track.layout`) no longer holds over a vehicle's length.
MIN_RADIUS = 50.0
#: two element boundaries closer than this [m] are the same point.
S_TOLERANCE = 1e-6

TOP_LEVEL = ("name", "description", "track", "element", "irregularity", "turnout")
TRACK_KEYS = {"gauge": ("length", POS), "s_rail": ("length", POS), "start": ("length", ANY)}
ELEMENT_KEYS = {
    "straight": ("kind", "length", "start"),
    "spiral": ("kind", "length", "start"),
    "curve": ("kind", "length", "start", "radius", "cant", "direction"),
}
KINDS = tuple(ELEMENT_KEYS)
DIRECTIONS = ("left", "right")
IRREGULARITY_FILE_KEYS = ("file", "scale", "taper", "ds")
IRREGULARITY_SPECTRUM_KEYS = ("spectrum", "seed", "length", "start", "ds", "wavelength_min",
                              "wavelength_max", "scale", "taper")
#: dimension of the turnout dimensions that may override :data:`TURNOUT_STANDARDS` values
#: (a key not listed here reads as a bare SI number).
TURNOUT_DIMENSIONS = {
    "tau1": "length", "tau2": "length", "transition": "length", "blade_length": "length",
    "blade_angle": "angle", "blade_stiffness": "stiffness", "angle": "angle",
}
SPECTRUM_DS = 0.25
WAVELENGTHS = (3.0, 150.0)


class TrackFileError(InputError):
    """A track file that cannot be used; the message is one line naming the section, the
    element index and the key."""


# ------------------------------------------------------------------------------ helpers

def _quantity(where: str, key: str, raw, dim: str, rule=ANY) -> float:
    """``[section] key`` read by :func:`wheelrail.io.fields.quantity`."""
    return quantity(raw, f"{where} {key}", dim, rule, error=TrackFileError)


def _m(v: float) -> str:
    """A length for messages: metres, up to 6 significant digits."""
    return f"{v:.6g} m"


# ------------------------------------------------------------------------------ sections

def _track_section(doc: dict) -> tuple[float, float | None]:
    """(s_rail, start or None) from [track]."""
    raw = table(doc, "track", error=TrackFileError)
    if raw is None:
        raise TrackFileError("[track]: missing section (give at least gauge = \"1435 mm\" "
                             "or \"1520 mm\", or s_rail)")
    check_keys(raw, "[track]", TRACK_KEYS, error=TrackFileError)
    val = {k: _quantity("[track]", k, raw[k], *TRACK_KEYS[k]) for k in raw}
    gauge, s_rail = val.get("gauge"), val.get("s_rail")
    if s_rail is None:
        if gauge is None:
            raise TrackFileError("[track] gauge: missing key (give gauge = \"1435 mm\" or "
                                 "\"1520 mm\", or s_rail)")
        for g, s in GAUGES.items():
            if abs(gauge - g) <= S_TOLERANCE:
                s_rail = s
                break
        else:
            known = ", ".join(f"{g * 1e3:g} mm" for g in GAUGES)
            raise TrackFileError(
                f"[track] gauge: no default s_rail for a gauge of {gauge * 1e3:g} mm (known: "
                f"{known}); give s_rail, the distance between the running circles")
    elif gauge is not None and not s_rail > gauge:
        raise TrackFileError(
            f"[track] s_rail: must exceed the gauge ({s_rail * 1e3:g} mm <= {gauge * 1e3:g} mm):"
            f" it is the distance between the wheels' running circles")
    return s_rail, val.get("start")


def _kc(e: TrackElement) -> tuple[float, float]:
    return (1.0 / e.radius, e.cant) if e.kind == "curve" else (0.0, 0.0)


def _describe(elements, i: int) -> str:
    if i < 0 or i >= len(elements):
        return "the track start" if i < 0 else "the track end"
    e = elements[i]
    if e.kind == "curve":
        side = "left" if e.radius > 0 else "right"
        return f"element {i + 1} (curve R {abs(e.radius):g} m {side}, cant {e.cant * 1e3:g} mm)"
    return f"element {i + 1} ({e.kind})"


def _elements(doc: dict, s_rail: float, start: float | None):
    """(elements, start) from the [[element]] array."""
    raw_list = doc.get("element")
    if raw_list is None:
        raise TrackFileError("[[element]]: missing (give at least one [[element]] table)")
    if isinstance(raw_list, dict):
        raise TrackFileError("[[element]]: write each element as an array table [[element]] "
                             "(double brackets), not [element]")
    if not isinstance(raw_list, list) or not raw_list:
        raise TrackFileError("[[element]]: must be one or more [[element]] tables")
    elements: list[TrackElement] = []
    s = start
    first_start = start
    for i, raw in enumerate(raw_list, 1):
        where = f"[element {i}]"
        if not isinstance(raw, dict):
            raise TrackFileError(f"{where}: must be a table of key = value lines")
        if "kind" not in raw:
            raise TrackFileError(f"{where} kind: missing key ({', '.join(KINDS)})")
        kind = choice(raw["kind"], f"{where} kind", KINDS, error=TrackFileError)
        allowed = ELEMENT_KEYS[kind]
        for key in raw:
            if key not in allowed:
                if any(key in keys for keys in ELEMENT_KEYS.values()):
                    raise TrackFileError(
                        f"{where} {key}: not used by a {kind} (radius, cant and direction "
                        f"belong to a curve)")
                raise TrackFileError(
                    f"{where} {key}: unknown key for a {kind} (known: {', '.join(allowed)})")
        if "length" not in raw:
            raise TrackFileError(f"{where} length: missing key")
        length = _quantity(where, "length", raw["length"], "length", POS)
        if "start" in raw:
            given = _quantity(where, "start", raw["start"], "length")
            if s is None:
                s = first_start = given
            elif abs(given - s) > S_TOLERANCE * max(1.0, abs(s)):
                after = (f"element {i - 1}, which ends at {_m(s)}" if i > 1
                         else f"the [track] start {_m(s)}")
                what = (f"overlaps {after}, by {_m(s - given)}" if given < s
                        else f"leaves a gap of {_m(given - s)} after {after}")
                raise TrackFileError(
                    f"{where} start: {_m(given)} {what}; elements must follow each other "
                    f"without gaps or overlaps")
        if s is None:
            s = first_start = 0.0
        radius, cant = math.inf, 0.0
        if kind == "curve":
            for key in ("radius", "direction"):
                if key not in raw:
                    raise TrackFileError(
                        f"{where} {key}: missing key" + (" (left or right)" if key == "direction"
                                                         else ""))
            radius = _quantity(where, "radius", raw["radius"], "length")
            if not radius > 0:
                raise TrackFileError(
                    f"{where} radius: must be > 0 (got {shown(raw['radius'])}); give the side "
                    f"with direction = \"left\" or \"right\"")
            if radius < MIN_RADIUS:
                raise TrackFileError(
                    f"{where} radius: {_m(radius)} is below the smallest radius accepted "
                    f"({MIN_RADIUS:g} m)")
            cant = _quantity(where, "cant", raw.get("cant", 0.0), "length", NONNEG)
            if cant >= s_rail:
                raise TrackFileError(
                    f"{where} cant: {cant * 1e3:g} mm must be smaller than s_rail "
                    f"({s_rail * 1e3:g} mm)")
            check_range(f"{where} cant", cant, "track.cant", raw.get("cant", 0.0),
                        error=TrackFileError)
            direction = choice(raw["direction"], f"{where} direction", DIRECTIONS,
                               error=TrackFileError)
            radius = radius if direction == "left" else -radius
        elements.append(TrackElement(kind, length, radius, cant))
        s += length
    # a spiral ramps from the previous element's curvature and cant to the next one's (a
    # neighbouring spiral, or nothing, counts as curvature 0 and cant 0 there)
    n = len(elements)
    for i, e in enumerate(elements):
        if e.kind != "spiral":
            continue
        spiral = [0 <= j < n and elements[j].kind == "spiral" for j in (i - 1, i + 1)]
        ends = [_kc(elements[j]) if 0 <= j < n and not sp else (0.0, 0.0)
                for j, sp in zip((i - 1, i + 1), spiral)]
        if ends[0] != ends[1]:
            continue
        where = f"[element {i + 1}] kind"
        if all(spiral):
            raise TrackFileError(f"{where}: a spiral between two spirals has nothing to ramp "
                                 f"(its curvature and cant would be 0 at both ends)")
        note = ("; a spiral beside a spiral ramps to curvature 0 at their junction"
                if any(spiral) else "")
        raise TrackFileError(
            f"{where}: a spiral between {_describe(elements, i - 1)} and "
            f"{_describe(elements, i + 1)} has nothing to ramp (the same curvature and cant at "
            f"both ends{note})")
    return elements, first_start


def _irregularity(doc: dict, base_dir, start: float, end: float):
    from ..track.irregularity import (
        DEFAULT_TAPER,
        MAX_INTERVALS,
        MIN_SAMPLES,
        SPECTRA,
        IrregularityError,
        generate_irregularity,
    )
    from .irregularity_file import load_irregularity

    raw = table(doc, "irregularity", error=TrackFileError)
    if raw is None:
        return None
    where = "[irregularity]"
    if ("file" in raw) == ("spectrum" in raw):
        raise TrackFileError(
            f"{where} file: give either file = \"...csv\" or spectrum = \"...\"" +
            (", not both" if "file" in raw else ""))
    mode = "file" if "file" in raw else "spectrum"
    known = IRREGULARITY_FILE_KEYS if mode == "file" else IRREGULARITY_SPECTRUM_KEYS
    for key in raw:
        if key not in known:
            other = key in IRREGULARITY_FILE_KEYS + IRREGULARITY_SPECTRUM_KEYS
            raise TrackFileError(
                f"{where} {key}: " + (f"not used with {mode} = ... (known: {', '.join(known)})"
                                      if other else f"unknown key (known: {', '.join(known)})"))
    scale = _quantity(where, "scale", raw.get("scale", 1.0), "dimensionless", NONNEG)
    taper = _quantity(where, "taper", raw.get("taper", DEFAULT_TAPER), "length", POS)
    ds = (_quantity(where, "ds", raw["ds"], "length", POS) if "ds" in raw
          else (None if mode == "file" else SPECTRUM_DS))
    if mode == "file":
        path = Path(text(raw["file"], f"{where} file", "a file name", error=TrackFileError))
        if not path.is_absolute() and base_dir is not None:
            path = Path(base_dir) / path
        try:
            irr = load_irregularity(path, ds=ds, taper=taper, scale=scale)
        except IrregularityError as err:
            raise TrackFileError(one_line(f"{where} file: {err}")) from None
        a, b = irr.s_range
        key = "file"
    else:
        spectrum = raw["spectrum"]
        match = [n for n in SPECTRA if isinstance(spectrum, str) and spectrum.strip().lower()
                 == n.lower()]
        if not match:
            raise TrackFileError(
                f"{where} spectrum: unknown spectrum {shown(spectrum)} (known: "
                f"{', '.join(SPECTRA)})")
        if "seed" not in raw:
            raise TrackFileError(f"{where} seed: missing key (an integer >= 0)")
        seed = integer(raw["seed"], f"{where} seed", 0, error=TrackFileError)
        if "length" not in raw:
            raise TrackFileError(f"{where} length: missing key")
        length = _quantity(where, "length", raw["length"], "length", POS)
        s_first = _quantity(where, "start", raw.get("start", start), "length")
        lmin = _quantity(where, "wavelength_min", raw.get("wavelength_min", WAVELENGTHS[0]),
                         "length", POS)
        lmax = _quantity(where, "wavelength_max", raw.get("wavelength_max", WAVELENGTHS[1]),
                         "length", POS)
        if not lmax > lmin:
            raise TrackFileError(
                f"{where} wavelength_max: must exceed wavelength_min ({_m(lmax)} <= {_m(lmin)})")
        if lmin < 2.0 * ds * (1.0 - 1e-12):
            raise TrackFileError(
                f"{where} ds: {_m(ds)} is too coarse for wavelength_min {_m(lmin)} (at most "
                f"half of it, the Nyquist limit)")
        n = round(length / ds) + 1
        if n < MIN_SAMPLES:
            raise TrackFileError(
                f"{where} length: {_m(length)} gives {n} sample(s) at ds = {_m(ds)}; at least "
                f"{MIN_SAMPLES} are needed")
        if n - 1 > MAX_INTERVALS:
            raise TrackFileError(
                f"{where} length: {_m(length)} at ds = {_m(ds)} gives {n} samples (at most "
                f"{MAX_INTERVALS + 1}); use a larger ds")
        try:
            irr = generate_irregularity(match[0], length, seed, ds, (lmin, lmax),
                                        start=s_first, taper=taper, scale=scale)
        except IrregularityError as err:
            raise TrackFileError(one_line(f"{where} length: {err}")) from None
        a, b = irr.s_range
        key = "start"
    if b < start or a > end:
        raise TrackFileError(
            f"{where} {key}: the irregularity covers s = {a:g} to {b:g} m, wholly outside the "
            f"track ({start:g} to {end:g} m)")
    return irr


def _turnout(doc: dict, start: float, end: float):
    from ..track.turnout import TURNOUT_STANDARDS, build_turnout

    raw = table(doc, "turnout", error=TrackFileError)
    if raw is None:
        return None
    where = "[turnout]"
    for key in ("standard", "tip", "side"):
        if key not in raw:
            hint = {"standard": f" ({', '.join(TURNOUT_STANDARDS)})",
                    "side": " (left or right: the rail that carries the switch blade)"}.get(key, "")
            raise TrackFileError(f"{where} {key}: missing key{hint}")
    standard = raw["standard"]
    if not isinstance(standard, str) or standard not in TURNOUT_STANDARDS:
        raise TrackFileError(
            f"{where} standard: unknown standard {shown(standard)} (known: "
            f"{', '.join(TURNOUT_STANDARDS)})")
    dims = dict(TURNOUT_STANDARDS[standard])
    known = ("standard", "tip", "side", *dims)
    check_keys(raw, where, known, error=TrackFileError)
    tip = _quantity(where, "tip", raw["tip"], "length")
    side = choice(raw["side"], f"{where} side", DIRECTIONS, error=TrackFileError)
    overrides = {k: _quantity(where, k, raw[k], TURNOUT_DIMENSIONS.get(k, "dimensionless"), POS)
                 for k in dims if k in raw}
    dims.update(overrides)
    if dims["transition"] > dims["blade_length"]:
        raise TrackFileError(
            f"{where} transition: must not exceed blade_length ({_m(dims['transition'])} > "
            f"{_m(dims['blade_length'])})")
    blade = dims["blade_length"]
    if blade > end - start:
        raise TrackFileError(
            f"{where} blade_length: the switch panel ({_m(blade)}) is longer than the track "
            f"({_m(end - start)})")
    if tip < start:
        raise TrackFileError(
            f"{where} tip: {_m(tip)} lies before the start of the track ({_m(start)})")
    if tip + blade > end + S_TOLERANCE:
        raise TrackFileError(
            f"{where} tip: the switch panel from {_m(tip)} to {_m(tip + blade)} (tip + "
            f"blade_length) runs past the end of the track ({_m(end)})")
    try:
        return build_turnout(standard, tip, side, **overrides)
    except ValueError as err:
        raise TrackFileError(one_line(f"{where}: {err}")) from None


# ------------------------------------------------------------------------------ public API

def track_from_dict(doc: dict, base_dir=None) -> Track:
    """Build a :class:`~wheelrail.track.layout.Track` from a parsed track document (see
    ``docs/track_format.md``); ``base_dir`` is the folder that a relative irregularity
    ``file`` is taken from (None: the working folder)."""
    if not isinstance(doc, dict):
        raise TrackFileError("track document: must be a table")
    for key in doc:
        if key not in TOP_LEVEL:
            raise TrackFileError(f"{key}: unknown section or key (known: {', '.join(TOP_LEVEL)})")
    for key in ("name", "description"):
        if key in doc and not isinstance(doc[key], str):
            raise TrackFileError(f"{key}: must be a string (got {shown(doc[key])})")
    s_rail, start = _track_section(doc)
    elements, start = _elements(doc, s_rail, start)
    end = start + sum(e.length for e in elements)
    irregularity = _irregularity(doc, base_dir, start, end)
    turnout = _turnout(doc, start, end)
    try:
        return build_track(elements, s_rail=s_rail, start=start, irregularity=irregularity,
                           turnout=turnout)
    except ValueError as err:  # checked above; kept for a one-line message in any case
        raise TrackFileError(one_line(f"[[element]]: {err}")) from None


def load_track(path) -> Track:
    """Read and validate a track TOML file (see ``docs/track_format.md``); a relative
    irregularity ``file`` is taken from the track file's folder. Errors: one-line
    :class:`TrackFileError` starting with the file name."""
    return load_document(path, track_from_dict, TrackFileError, "a track file")


def track_summary(track: Track, speed: float) -> list[dict]:
    """One dict per circular curve of ``track`` (a piece of constant, non-zero curvature and
    cant, i.e. a ``curve`` element), at running speed ``speed`` [m/s]:

    ``curve`` (1, 2, … along the track), ``element`` (its 1-based element index), ``s_start_m``,
    ``s_end_m``, ``radius_m`` (signed: > 0 left-hand), ``direction`` ("left"/"right"),
    ``cant_mm`` (installed cant h), ``balance_speed_m_s`` (√(g h |R| / s_rail)),
    ``speed_m_s``, ``cant_deficiency_mm`` (h_d = s_rail V²/(g|R|) − h; negative: cant
    excess) and ``uncompensated_acceleration_m_s2`` (a_nc = V²/|R| − g h/s_rail = g h_d /
    s_rail, positive outwards)."""
    speed = float(speed)
    s_k = np.asarray(track.s_k, dtype=float)
    k0, k1 = np.asarray(track.k0, dtype=float), np.asarray(track.k1, dtype=float)
    h0, h1 = np.asarray(track.h0, dtype=float), np.asarray(track.h1, dtype=float)
    s_rail = float(track.s_rail)
    out = []
    for i in range(k0.size):
        if not (k0[i] == k1[i] and k0[i] != 0.0 and h0[i] == h1[i]):
            continue
        radius, cant = 1.0 / float(k0[i]), float(h0[i])
        hd = cant_deficiency(speed, radius, cant, s_rail)
        out.append({
            "curve": len(out) + 1,
            "element": i + 1,
            "s_start_m": float(s_k[i]),
            "s_end_m": float(s_k[i + 1]),
            "radius_m": radius,
            "direction": "left" if radius > 0 else "right",
            "cant_mm": cant * 1e3,
            "balance_speed_m_s": balance_speed(radius, cant, s_rail),
            "speed_m_s": speed,
            "cant_deficiency_mm": hd * 1e3,
            "uncompensated_acceleration_m_s2": speed * speed / abs(radius)
            - GRAVITY * cant / s_rail,
        })
    return out


def format_summary(summary: list[dict]) -> list[str]:
    """One line per curve of :func:`track_summary`, e.g. ``curve 1 (element 3, s 160-560 m):
    R 600 m left, cant 100 mm, cant deficiency 8.7 mm at 20 m/s (uncompensated lateral
    acceleration 0.053 m/s^2, balance speed 19.2 m/s)``."""
    lines = []
    for c in summary:
        hd = c["cant_deficiency_mm"]
        excess = f" (cant excess {-hd:.1f} mm)" if hd < 0 else ""
        lines.append(
            f"curve {c['curve']} (element {c['element']}, s {c['s_start_m']:g}-"
            f"{c['s_end_m']:g} m): R {abs(c['radius_m']):g} m {c['direction']}, cant "
            f"{c['cant_mm']:g} mm, cant deficiency {hd:.1f} mm{excess} at {c['speed_m_s']:g} m/s "
            f"(uncompensated lateral acceleration {c['uncompensated_acceleration_m_s2']:.3f} "
            f"m/s^2, balance speed {c['balance_speed_m_s']:.1f} m/s)")
    return lines
