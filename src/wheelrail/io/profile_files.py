"""Profile files: SIMPACK ``.prw``/``.prr`` and plain CSV, read into the convention of
:mod:`wheelrail.profiles.profile`, and :func:`load_profile`, which also knows the built-in
profiles by name.

How SIMPACK's header steps and signs map onto the convention is set out in the docstring of
:mod:`wheelrail.profiles.profile`. Every malformed file raises
:class:`~wheelrail.profiles.profile.ProfileError` with one line ``<file>:<line>: <message>``;
a missing file raises :class:`FileNotFoundError`. Numbers are read by
:func:`wheelrail.io.fields.plain_number` (SIMPACK also writes Fortran ``D`` exponents).
"""

from __future__ import annotations

import math
import re
import warnings
from pathlib import Path

import numpy as np

from .._util.ranges import check_range
from .._util.units import UNITS
from ..profiles.profile import BUILTIN_PROFILES, Profile, ProfileError
from .fields import plain_number, read_text

__all__ = ["read_simpack", "read_csv_profile", "load_profile", "shape_kind"]


def _err(path, line, msg) -> ProfileError:
    msg = " ".join(str(msg).split())  # one line
    return ProfileError(f"{path}:{line}: {msg}")


def shape_kind(y, z, depth: float = 5e-3) -> str | None:
    """The kind a profile's shape shows: ``"rail"`` for a crown (the highest point inside,
    both ends at least ``depth`` lower), ``"wheel"`` for a flange (the lowest point inside,
    both ends at least ``depth`` higher), None when the shape says neither."""
    z = np.asarray(z, dtype=float)
    i, j = int(np.argmax(z)), int(np.argmin(z))
    crown = 0 < i < z.size - 1 and z[i] - max(z[0], z[-1]) >= depth
    flange = 0 < j < z.size - 1 and min(z[0], z[-1]) - z[j] >= depth
    return "rail" if crown and not flange else "wheel" if flange and not crown else None


def _check_points(path, line, y, z, unit: str, kind: str, declared: bool) -> None:
    """Magnitudes against the declared unit (the width and height of a wheel or rail profile,
    :data:`wheelrail._util.ranges.RANGES`), and, when the file does not say its kind, the kind
    its shape shows against the one expected."""
    hint = f"; are the coordinates in {unit}, as the file declares?"
    where = f"{path}:{line}:"
    check_range(f"{where} width of the profile (y span)", float(np.ptp(y)), "profile.width",
                error=ProfileError, hint=hint)
    check_range(f"{where} height of the profile (z span)", float(np.ptp(z)), "profile.height",
                error=ProfileError, hint=hint)
    if not declared:
        seen = shape_kind(y, z)
        if seen is not None and seen != kind:
            what = "a crown and no flange" if seen == "rail" else "a flange"
            raise _err(path, line, f"the points have the shape of a {seen} profile ({what}), "
                       f"but a {kind} profile is expected (add '# kind: {seen}' if it is one)")



# ---------------------------------------------------------------------------------------------
# SIMPACK
# ---------------------------------------------------------------------------------------------

_HEADER_FIELDS = {"version": "int", "type": "int"}
_SPLINE_FIELDS = {
    "approx.smooth": "real", "file": "str", "file.mtime": "int", "comment": "str", "type": "int",
    "point.dist.min": "real", "shift.y": "real", "shift.z": "real", "rotate": "real",
    "bound.y.min": "real", "bound.y.max": "real", "bound.z.min": "real", "bound.z.max": "real",
    "mirror.y": "int", "mirror.z": "int", "inversion": "int",
    "units.len": "str", "units.ang": "str", "units.len.f": "real", "units.ang.f": "real",
}
#: file units per metre / per radian (SIMPACK's units.len.f, units.ang.f)
_LEN_UNITS = {u: 1.0 / UNITS["length"][u] for u in ("m", "cm", "mm")}
_ANG_UNITS = {u: 1.0 / UNITS["angle"][u] for u in ("rad", "deg")}
_EXT_KIND = {".prw": "wheel", ".prr": "rail"}


def _strip_comment(s: str) -> str:
    """Drop a ``!`` comment (not inside quotes)."""
    q = None
    for i, ch in enumerate(s):
        if q:
            if ch == q:
                q = None
        elif ch in "'\"":
            q = ch
        elif ch == "!":
            return s[:i]
    return s


def read_simpack(path, kind: str | None = None, *, strict_order: bool = True,
                 canted: bool | None = None) -> Profile:
    """Read a SIMPACK wheel (``.prw``) or rail (``.prr``) profile into the module convention.

    Honours ``units.len.f`` / ``units.len`` (m, cm or mm only), ``point.dist.min``,
    ``shift.y``/``shift.z``, ``rotate`` (with ``units.ang.f``/``units.ang``), ``bound.*``,
    ``mirror.y``, ``mirror.z``, ``inversion`` (in that, SIMPACK's, order), the optional weight
    column and ``!`` comments (a commented-out point is not a point). ``approx.smooth`` (SIMPACK's
    spline smoothing) is not applied (a warning says so when it is non-zero).

    ``kind``: the kind expected (``"wheel"``/``"rail"``); a file whose header ``type`` says
    otherwise is an error, as is a ``type`` contradicting the extension. ``strict_order``: require
    SIMPACK's point order after all transformations (wheel: y decreasing; rail: y increasing);
    False accepts either direction. Points must be strictly monotonic in y in any case (checked
    AFTER mirroring/inversion/rotation; a duplicate or a reversal is reported at its line).
    ``canted``: whether a rail file is already inclined; default: True when the file's
    ``comment`` says "canted" (and not "not canted"/"uncanted").
    """
    path = Path(path)
    lines = _read_lines(path)
    if kind not in (None, "wheel", "rail"):
        raise ValueError(f"kind must be 'wheel', 'rail' or None, got {kind!r}")

    fields: dict[str, dict[str, tuple]] = {"header": {}, "spline": {}}
    pts: list[tuple[int, list[float]]] = []
    stack: list[tuple[str, int]] = []
    seen_sections: set[str] = set()
    point_end_line = None
    for ln, raw in enumerate(lines, start=1):
        s = _strip_comment(raw).strip()
        if not s:
            continue
        m = re.fullmatch(r"([A-Za-z_]\w*)\.(begin|end)", s)
        if m:
            sec, what = m.group(1).lower(), m.group(2)
            if sec not in ("header", "spline", "point"):
                raise _err(path, ln, f"unknown section '{sec}'")
            if what == "begin":
                parent = stack[-1][0] if stack else None
                want_parent = "spline" if sec == "point" else None
                if parent != want_parent or sec in seen_sections:
                    raise _err(path, ln, f"unexpected '{sec}.begin'"
                               + (f" inside '{parent}'" if parent else "")
                               + (" (section repeated)" if sec in seen_sections else ""))
                stack.append((sec, ln))
                seen_sections.add(sec)
            else:
                if not stack or stack[-1][0] != sec:
                    raise _err(path, ln, f"'{sec}.end' without a matching '{sec}.begin'")
                stack.pop()
                if sec == "point":
                    point_end_line = ln
            continue
        cur = stack[-1][0] if stack else None
        if "=" in s and cur != "point":
            key, _, val = s.partition("=")
            key, val = key.strip().lower(), val.strip()
            if cur is None:
                raise _err(path, ln, f"field '{key}' outside a header/spline section")
            known = _HEADER_FIELDS if cur == "header" else _SPLINE_FIELDS
            if key in fields[cur]:
                raise _err(path, ln, f"field '{key}' given twice (first on line {fields[cur][key][1]})")
            if key not in known:
                warnings.warn(f"{path}:{ln}: unknown SIMPACK field '{key}' ignored", stacklevel=2)
                continue
            typ = known[key]
            if typ == "str":
                if len(val) >= 2 and val[0] == val[-1] and val[0] in "'\"":
                    val = val[1:-1]
                fields[cur][key] = (val.strip(), ln)
                continue
            num = _numbers(path, ln, [val], f"field '{key}': ")[0]
            if typ == "int":
                if num != round(num):
                    raise _err(path, ln, f"field '{key}': value '{val}' is not an integer")
                num = round(num)
            fields[cur][key] = (num, ln)
            continue
        if cur == "point":
            toks = s.replace(",", " ").split()
            if len(toks) not in (2, 3):
                raise _err(path, ln, f"point: expected 'y z [weight]', got {len(toks)} values")
            vals = _numbers(path, ln, toks, "point: ")
            if len(vals) == 3 and vals[2] < 0:
                raise _err(path, ln, f"point: negative weight {vals[2]:g}")
            pts.append((ln, vals))
            continue
        raise _err(path, ln, f"unexpected line '{s[:40]}'" + ("" if cur else " outside any section"))
    if stack:
        sec, ln = stack[-1]
        raise _err(path, len(lines), f"section '{sec}' (opened on line {ln}) is not closed")
    for sec in ("header", "spline", "point"):
        if sec not in seen_sections:
            raise _err(path, len(lines), f"missing '{sec}.begin' ... '{sec}.end' section")

    hdr, spl = fields["header"], fields["spline"]

    # -- header: kind -------------------------------------------------------------------------
    if "type" not in hdr:
        raise _err(path, _section_line(lines, "header"), "header: missing field 'type' (0 = rail, 1 = wheel)")
    typ, typ_ln = hdr["type"]
    if typ not in (0, 1):
        raise _err(path, typ_ln, f"header: type = {typ} unknown (0 = rail, 1 = wheel)")
    file_kind = "wheel" if typ == 1 else "rail"
    ext_kind = _EXT_KIND.get(path.suffix.lower())
    if ext_kind is not None and ext_kind != file_kind:
        raise _err(path, typ_ln, f"header: type = {typ} ({file_kind} profile) contradicts the "
                                 f"extension {path.suffix} ({ext_kind} profile)")
    if kind is not None and kind != file_kind:
        raise _err(path, typ_ln, f"header: type = {typ}: a {file_kind} profile, but a {kind} profile is expected")
    if "version" in hdr and hdr["version"][0] < 1:
        raise _err(path, hdr["version"][1], f"header: version = {hdr['version'][0]} unknown")

    for key in ("mirror.y", "mirror.z", "inversion"):
        if key in spl and spl[key][0] not in (0, 1):
            raise _err(path, spl[key][1], f"{key} = {spl[key][0]}: must be 0 or 1")

    # -- units ----------------------------------------------------------------------------------
    f_len = None
    if "units.len.f" in spl:
        v, ln = spl["units.len.f"]
        match = [u for u, f in _LEN_UNITS.items() if abs(v - f) <= 1e-9 * f]
        if not match:
            raise _err(path, ln, f"units.len.f = {v:g}: unexpected length unit factor "
                                 "(1 = m, 100 = cm, 1000 = mm)")
        f_len = _LEN_UNITS[match[0]]
    if "units.len" in spl:
        u, ln = spl["units.len"]
        if u.lower() not in _LEN_UNITS:
            raise _err(path, ln, f"units.len = '{u}': unknown length unit (m, cm, mm)")
        if f_len is not None and f_len != _LEN_UNITS[u.lower()]:
            raise _err(path, ln, f"units.len = '{u}' contradicts units.len.f = {f_len:g}")
        f_len = _LEN_UNITS[u.lower()]
    if f_len is None:
        raise _err(path, _section_line(lines, "spline"),
                   "spline: missing units.len.f (or units.len); the length unit is not guessed")
    f_ang = 1.0
    if "units.ang.f" in spl:
        v, ln = spl["units.ang.f"]
        match = [u for u, f in _ANG_UNITS.items() if abs(v - f) <= 1e-9 * f]
        if not match:
            raise _err(path, ln, f"units.ang.f = {v:g}: unexpected angle unit factor (1 = rad, 57.2958 = deg)")
        f_ang = _ANG_UNITS[match[0]]
    if "units.ang" in spl:
        u, ln = spl["units.ang"]
        if u.lower() not in _ANG_UNITS:
            raise _err(path, ln, f"units.ang = '{u}': unknown angle unit (rad, deg)")
        if "units.ang.f" in spl and f_ang != _ANG_UNITS[u.lower()]:
            raise _err(path, ln, f"units.ang = '{u}' contradicts units.ang.f")
        f_ang = _ANG_UNITS[u.lower()]
    if spl.get("approx.smooth", (0.0, 0))[0] != 0.0:
        warnings.warn(f"{path}:{spl['approx.smooth'][1]}: approx.smooth is not applied "
                      "(the points are used as given)", stacklevel=2)

    # -- points and SIMPACK's processing steps --------------------------------------------------
    if len(pts) < 10:
        raise _err(path, point_end_line, f"only {len(pts)} points (at least 10 needed)")
    lns = np.array([p[0] for p in pts])
    arr = np.array([p[1] + ([1.0] if len(p[1]) == 2 else []) for p in pts], dtype=np.float64)
    has_w = any(len(p[1]) == 3 for p in pts)
    y, z, w = arr[:, 0], arr[:, 1], arr[:, 2]

    dmin = spl.get("point.dist.min", (0.0, 0))[0]  # 1: drop points too close (|dy|, as CONTACT)
    if dmin >= 1e-12:
        keep = [0]
        for i in range(1, y.size):
            if abs(y[i] - y[keep[-1]]) > dmin:
                keep.append(i)
        y, z, w, lns = y[keep], z[keep], w[keep], lns[keep]
    y = y + spl.get("shift.y", (0.0, 0))[0]  # 2: shift
    z = z + spl.get("shift.z", (0.0, 0))[0]
    rot = spl.get("rotate", (0.0, 0))[0] / f_ang  # 3: rotate about the origin
    if rot != 0.0:
        c, s_ = math.cos(rot), math.sin(rot)
        y, z = c * y - s_ * z, s_ * y + c * z
    ymin, ymax = spl.get("bound.y.min", (1.0, 0))[0], spl.get("bound.y.max", (0.0, 0))[0]
    if ymin < ymax:  # 4: bounds (active only when min < max)
        keep = (y >= ymin) & (y <= ymax)
        y, z, w, lns = y[keep], z[keep], w[keep], lns[keep]
    zmin, zmax = spl.get("bound.z.min", (1.0, 0))[0], spl.get("bound.z.max", (0.0, 0))[0]
    if zmin < zmax:
        z = np.clip(z, zmin, zmax)
    if spl.get("mirror.y", (0, 0))[0] == 1:  # 5: mirror
        y = -y
    if spl.get("mirror.z", (0, 0))[0] == 1:
        z = -z
    if spl.get("inversion", (0, 0))[0] == 1:  # 6: inversion of the order
        y, z, w, lns = y[::-1], z[::-1], w[::-1], lns[::-1]
    y, z = y / f_len, -z / f_len  # 7: units; SIMPACK z down -> ours up
    if y.size < 10:
        raise _err(path, point_end_line, f"only {y.size} points left after point.dist.min/bounds (at least 10 needed)")

    want = -1.0 if file_kind == "wheel" else 1.0
    d = np.diff(y)
    if strict_order:
        if np.all(d * want < 0):
            where = spl.get("inversion", (0, _section_line(lines, "point")))[1] or _section_line(lines, "point")
            raise _err(path, where, f"points run the wrong way for a {file_kind} profile: after "
                       f"mirror.y/inversion y must {'decrease' if want < 0 else 'increase'} "
                       "(SIMPACK order); check 'inversion'")
    else:
        want = 1.0 if (y[-1] - y[0]) > 0 else -1.0
    bad = np.nonzero(d * want <= 0)[0]
    if bad.size:
        i = int(bad[0])
        if d[i] == 0:
            raise _err(path, lns[i + 1], f"point duplicates the y of line {lns[i]} "
                       f"(y = {y[i] * f_len:g} after mirror.y/inversion)")
        raise _err(path, lns[i + 1], f"points not sorted in y after mirror.y/inversion: y = "
                   f"{y[i + 1] * f_len:g} follows {y[i] * f_len:g} (line {lns[i]})")
    if want < 0:
        y, z, w = y[::-1], z[::-1], w[::-1]

    unit = next(u for u, f in _LEN_UNITS.items() if f == f_len)
    _check_points(path, _section_line(lines, "point"), y, z, unit, file_kind, True)
    comment = spl.get("comment", ("", 0))[0]
    if canted is None:
        canted = (file_kind == "rail" and bool(re.search(r"\bcanted\b", comment, re.IGNORECASE))
                  and not re.search(r"\b(not|un)[\s-]*canted\b", comment, re.IGNORECASE))
    return Profile(y=y, z=z, kind=file_kind, name=path.stem,
                   source=f"SIMPACK file {path}" + (f" ({comment})" if comment else ""),
                   weight=w if has_w else None, canted=bool(canted),
                   inclination=float("nan") if canted else 0.0)


def _read_lines(path: Path) -> list[str]:
    """Lines of a profile file; a missing file raises FileNotFoundError, other read errors a
    ProfileError naming the file (bytes that are not UTF-8, e.g. in comments, are replaced)."""
    if not path.exists():
        raise FileNotFoundError(f"{path}: no such profile file")
    return read_text(path, "a profile file", error=ProfileError,
                     decode_errors="replace").splitlines()


def _numbers(path, ln, toks, prefix="") -> list[float]:
    """The finite numbers of one data line, or a ProfileError naming the file, line and
    token."""
    try:
        return [plain_number(t, fortran=True) for t in toks]
    except ValueError as err:
        raise _err(path, ln, f"{prefix}{err}") from None


def _section_line(lines, sec: str) -> int:
    for ln, raw in enumerate(lines, start=1):
        if _strip_comment(raw).strip().lower() == f"{sec}.begin":
            return ln
    return len(lines)


# ---------------------------------------------------------------------------------------------
# CSV
# ---------------------------------------------------------------------------------------------

def read_csv_profile(path, units: str | None = None, kind: str | None = None, *,
                     name: str | None = None) -> Profile:
    """Read a plain comma-separated profile already in the module convention (y towards the
    field side, z up, wheel origin at the taping line, rail origin at the top of the head).

    The first non-comment line is a header ``y_<u>,z_<u>[,weight]`` with ``<u>`` one of ``m``,
    ``cm``, ``mm`` (e.g. ``y_mm,z_mm``), or ``y,z`` when ``units`` is given. ``units`` given
    together with a header unit must agree. ``#`` starts a comment; the comments ``# kind: wheel``
    (or rail) and ``# name: ...`` are read. ``kind`` is required (here or in the file) and must
    agree with the file's. Points must be strictly monotonic in y (either direction; stored
    increasing).
    """
    path = Path(path)
    lines = _read_lines(path)
    if units is not None and units not in _LEN_UNITS:
        raise _err(path, 0, f"units '{units}' unknown (m, cm, mm)")
    meta: dict[str, tuple[str, int]] = {}
    header = None
    rows: list[tuple[int, list[float]]] = []
    for ln, raw in enumerate(lines, start=1):
        body, _, com = raw.partition("#")
        m = re.fullmatch(r"\s*(kind|name)\s*[:=]\s*(.*?)\s*", com) if com else None
        if m and not body.strip():
            meta[m.group(1).lower()] = (m.group(2), ln)
        s = body.strip()
        if not s:
            continue
        cols = [c.strip() for c in s.split(",")]
        if header is None:
            header = (cols, ln)
            continue
        if len(cols) != len(header[0]):
            raise _err(path, ln, f"expected {len(header[0])} values ({','.join(header[0])}), got {len(cols)}")
        vals = _numbers(path, ln, cols)
        rows.append((ln, vals))
    if header is None:
        raise _err(path, len(lines), "empty file (no header 'y_mm,z_mm')")
    cols, hln = header
    m = [re.fullmatch(r"(y|z)(?:_(m|cm|mm))?", c.lower()) for c in cols[:2]]
    if len(cols) not in (2, 3) or not all(m) or m[0].group(1) != "y" or m[1].group(1) != "z" \
            or (len(cols) == 3 and cols[2].lower() != "weight"):
        raise _err(path, hln, f"header '{','.join(cols)}': expected 'y_mm,z_mm' (or y_m/y_cm, optional ',weight')")
    hu = {mm.group(2) for mm in m}
    if len(hu) > 1:
        raise _err(path, hln, f"header '{','.join(cols)}': y and z in different units")
    hu = hu.pop()
    if hu is None and units is None:
        raise _err(path, hln, "header 'y,z' names no units and none were given (units='mm' or 'm')")
    if hu is not None and units is not None and hu != units:
        raise _err(path, hln, f"header says {hu}, but units='{units}' was given")
    f = _LEN_UNITS[hu or units]
    file_kind = meta.get("kind", (None, 0))[0]
    if file_kind is not None:
        file_kind = file_kind.lower()
        if file_kind not in ("wheel", "rail"):
            raise _err(path, meta["kind"][1], f"kind '{file_kind}' unknown (wheel, rail)")
        if kind is not None and kind != file_kind:
            raise _err(path, meta["kind"][1], f"a {file_kind} profile, but a {kind} profile is expected")
    kind = kind or file_kind
    if kind not in ("wheel", "rail"):
        raise _err(path, hln, "kind unknown: pass kind='wheel' or 'rail' (or a '# kind: wheel' line)")
    if len(rows) < 10:
        raise _err(path, len(lines), f"only {len(rows)} points (at least 10 needed)")
    lns = np.array([r[0] for r in rows])
    arr = np.array([r[1] for r in rows])
    y, z = arr[:, 0] / f, arr[:, 1] / f
    w = arr[:, 2] if arr.shape[1] == 3 else None
    d = np.diff(y)
    sign = 1.0 if y[-1] > y[0] else -1.0
    bad = np.nonzero(d * sign <= 0)[0]
    if bad.size:
        i = int(bad[0])
        what = "duplicates the y of" if d[i] == 0 else "is out of order after"
        raise _err(path, lns[i + 1], f"point y = {arr[i + 1, 0]:g} {what} line {lns[i]} (y must be strictly monotonic)")
    if sign < 0:
        y, z = y[::-1], z[::-1]
        w = None if w is None else w[::-1]
    _check_points(path, hln, y, z, hu or units, kind, file_kind is not None)
    return Profile(y=y, z=z, kind=kind, name=name or meta.get("name", (path.stem, 0))[0],
                   source=f"CSV file {path}", weight=w)


def load_profile(path_or_name, kind: str | None = None, *, base_dir=None,
                 **kwargs) -> Profile:
    """A profile from a file (``.prw``/``.prr`` SIMPACK, ``.csv``) or a built-in name (see
    :data:`~wheelrail.profiles.profile.BUILTIN_PROFILES`, case-insensitive). ``kind`` is the
    kind expected (a mismatch is a :class:`ProfileError`); a relative file name is looked up in
    ``base_dir`` first (the folder of the file that names it). A
    :class:`~wheelrail.profiles.profile.Profile` is returned as is (after the kind check).
    ``kwargs`` go to the file's reader."""
    if isinstance(path_or_name, Profile):
        prof = path_or_name
    else:
        s = str(path_or_name)
        p = Path(s)
        if base_dir is not None and not p.is_absolute() and (Path(base_dir) / p).exists():
            p = Path(base_dir) / p
        ext = p.suffix.lower()
        if ext in (".prw", ".prr"):
            return read_simpack(p, kind=kind, **kwargs)
        if ext == ".csv":
            return read_csv_profile(p, kind=kind, **kwargs)
        key = s.strip().lower().replace("-", "_")
        if key in BUILTIN_PROFILES:
            prof = BUILTIN_PROFILES[key]()
        elif p.exists():
            raise ProfileError(f"{s}:0: unknown profile file type '{p.suffix}' (.prw, .prr, .csv)")
        else:
            raise ProfileError(f"{s}:0: no such file and no built-in profile of that name "
                               f"(built-in: {', '.join(BUILTIN_PROFILES)})")
    if kind is not None and prof.kind != kind:
        name = prof.name if isinstance(path_or_name, Profile) else path_or_name
        raise ProfileError(f"{name}: built-in {prof.name} is a {prof.kind} profile, but a "
                           f"{kind} profile is expected (wheel and rail swapped?)")
    return prof
