r"""Wheel and rail profiles: one convention, file readers, built-in standard profiles and a
differentiable wear family.

Convention (every :class:`Profile` in wheelrail)
-----------------------------------------------
A profile is the cross-section of the **LEFT** wheel or the **LEFT** rail seen from behind
(looking in the direction of travel), as a function ``z(y)``:

* ``y`` lateral, **positive towards the field side** (outwards, away from the track centre); for
  the left wheel/rail this is the vehicle's +y (left). ``y`` is strictly increasing. Metres.
* ``z`` vertical, **positive up**. Metres.
* **Wheel**: origin at the taping line (nominal rolling circle; 70 mm from the wheel's inner/back
  face for S1002 and for the 1520 mm profiles) with ``z = 0`` there. The flange lies at negative
  ``y`` and reaches below the tread, to negative ``z`` (S1002 flange tip at ``z = -28 mm``,
  ``y = -55 mm``; inner face at ``y = -70 mm``). The wheel material is *above* the curve; wear
  (material removed) raises ``z``. A worn profile keeps the frame of its new profile (same back
  face, same taping-line position): a hollow of depth ``d`` shows as ``z(0) = d``.
* **Rail**: origin at the top of the rail head on its centre line (symmetry axis) of the
  **upright** rail, i.e. BEFORE canting. :func:`cant` rotates a rail about that origin, so the
  origin stays at (0, 0) and is no longer the highest point: for UIC60 at 1:40 the crown's
  highest point is at ``y = +7.50 mm, z = +0.094 mm``. The gauge face is at negative ``y``; the
  rail material is *below* the curve. Inward cant (the normal use, inclination > 0, e.g. 1/40)
  tilts the head towards the track centre: the gauge side goes down, the field side up.

SIMPACK ``.prw``/``.prr`` files, and how their signs map onto this convention
----------------------------------------------------------------------------
Established on the shared Manchester benchmark files and the CONTACT reader (Vollebregt):

* After SIMPACK's own processing steps, applied in the order the header numbers them (1
  ``point.dist.min``, 2 ``shift.y/shift.z``, 3 ``rotate``, 4 ``bound.*``, 5 ``mirror.y`` /
  ``mirror.z``, 6 ``inversion``, 7 unit factor), SIMPACK's profile frame has ``y`` towards the
  field side, like ours, and ``z`` **downwards**. Evidence: ``MBench_UIC60_v3.prr`` (no
  mirroring) is canted 1:40, and its crown's highest point is 7.5 mm on the +y side of the head's
  axis, which is an inward cant only if +y is the field side; ``MBench_S1002_v3.prw`` lists the
  flange at +y with ``mirror.y = 1`` (so the flange ends at -y, the gauge side) and the flange tip
  at z = +28 (z down).
* Mapping: ``y = y_sp / f``, ``z = -z_sp / f`` with ``f = units.len.f`` (user units per metre).
* Point order after processing: wheel points run from the field side to the flange (``y``
  decreasing), rail points from the gauge side to the field side (``y`` increasing). The reader
  checks this order AFTER all header transformations (so ``inversion`` and ``mirror.y`` matter),
  reports a wrongly directed file (``strict_order=False`` accepts either direction), and stores
  the points with ``y`` increasing.

Errors
------
Every malformed input raises :class:`ProfileError` (a ``ValueError``) with one line
``<file>:<line>: <message>``.

Built-ins (sources in each docstring): :func:`s1002` (exact analytic EN 13715 / UIC 510-2),
:func:`uic60` (60E1 head arcs), :func:`gost_loco_tyre` and :func:`r65` (APPROXIMATE, from main
dimensions). :func:`load_profile` also knows them by name (``"s1002"``, ``"uic60"``/``"60e1"``,
``"gost11018"``, ``"r65"``); rails by name are returned UPRIGHT so the caller cants them.
"""

from __future__ import annotations

from .._util.errors import InputError

import math
import re
import warnings
from functools import lru_cache
from pathlib import Path

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from scipy.interpolate import CubicSpline
from scipy.optimize import brentq

__all__ = [
    "BUILTIN_PROFILES",
    "S1002_MIN_FLANGE_THICKNESS",
    "Profile",
    "ProfileError",
    "cant",
    "flange_height",
    "flange_qr",
    "flange_thickness",
    "gost_loco_tyre",
    "head_width",
    "load_profile",
    "r65",
    "read_csv_profile",
    "read_simpack",
    "s1002",
    "s1002_exact_z",
    "top_of_rail",
    "translate",
    "uic60",
    "worn_wheel",
    "worn_wheel_z",
]

MM = 1e-3
#: Condemning limit of the S1002 flange thickness (EN 15313): 22 mm (new 32.5 mm).
S1002_MIN_FLANGE_THICKNESS = 0.022


class ProfileError(InputError):
    """A malformed profile file or an impossible profile operation (one line: file:line: what)."""


def _err(path, line, msg) -> ProfileError:
    msg = " ".join(str(msg).split())  # one line
    return ProfileError(f"{path}:{line}: {msg}")


def _f64(a):
    return None if a is None else np.asarray(a, dtype=np.float64)


# ---------------------------------------------------------------------------------------------
# Profile
# ---------------------------------------------------------------------------------------------

class Profile(eqx.Module):
    """A wheel or rail profile in the module convention (see the module docstring).

    y: lateral coordinates [m], strictly increasing, towards the field side; z: heights [m], up;
    kind: ``"wheel"`` or ``"rail"``; name, source: text; weight: per-point weights from the file
    (or None); canted: whether a rail is already inclined; inclination: tan of the inclination
    applied (0 upright, nan when a file says it is canted without saying by how much).
    """

    y: np.ndarray = eqx.field(converter=_f64)
    z: np.ndarray = eqx.field(converter=_f64)
    kind: str = eqx.field(static=True)
    name: str = eqx.field(static=True, default="")
    source: str = eqx.field(static=True, default="")
    weight: np.ndarray | None = eqx.field(default=None, converter=_f64)
    canted: bool = eqx.field(static=True, default=False)
    inclination: float = eqx.field(static=True, default=0.0)

    def __check_init__(self):
        if self.kind not in ("wheel", "rail"):
            raise ProfileError(f"{self.name or 'profile'}:0: kind must be 'wheel' or 'rail', got {self.kind!r}")
        y, z = self.y, self.z
        if y.ndim != 1 or y.shape != z.shape:
            raise ProfileError(f"{self.name or 'profile'}:0: y and z must be 1-D of equal length")
        if y.size < 2 or not (np.all(np.isfinite(y)) and np.all(np.isfinite(z))):
            raise ProfileError(f"{self.name or 'profile'}:0: need at least 2 finite points")
        if not np.all(np.diff(y) > 0):
            raise ProfileError(f"{self.name or 'profile'}:0: y must be strictly increasing")

    # -- smooth interpolation ------------------------------------------------------------------
    def z_at(self, y):
        """Height ``z(y)`` [m] from a C² cubic spline (not-a-knot) through the points; outside
        ``[y[0], y[-1]]`` the end tangent is continued. ``y`` may be a JAX tracer (the profile
        data must be concrete); the result is differentiable in ``y``."""
        return _pp_eval(jnp.asarray(y, dtype=jnp.float64), *_spline(self.y, self.z), deriv=0)

    def slope_at(self, y):
        """``dz/dy`` of the same spline (for a wheel: tan of the contact angle, sign included)."""
        return _pp_eval(jnp.asarray(y, dtype=jnp.float64), *_spline(self.y, self.z), deriv=1)

    @property
    def n(self) -> int:
        return int(self.y.size)


def _spline(y: np.ndarray, z: np.ndarray):
    return _spline_cached(np.ascontiguousarray(y).tobytes(), np.ascontiguousarray(z).tobytes())


@lru_cache(maxsize=64)
def _spline_cached(yb: bytes, zb: bytes):
    y = np.frombuffer(yb, dtype=np.float64)
    z = np.frombuffer(zb, dtype=np.float64)
    cs = CubicSpline(y, z, bc_type="not-a-knot" if y.size >= 4 else "natural")
    s0, s1 = float(cs(y[0], 1)), float(cs(y[-1], 1))
    return jnp.asarray(y), jnp.asarray(cs.c), jnp.asarray([z[0], z[-1], s0, s1])


def _pp_eval(x, breaks, c, ends, deriv=0):
    """Evaluate a scipy-style cubic PPoly (c[0] highest power) in jnp, linear beyond the ends."""
    i = jnp.clip(jnp.searchsorted(breaks, x, side="right") - 1, 0, breaks.shape[0] - 2)
    t = x - breaks[i]
    c3, c2, c1, c0 = c[0, i], c[1, i], c[2, i], c[3, i]
    if deriv == 0:
        inside = ((c3 * t + c2) * t + c1) * t + c0
        lo = ends[0] + ends[2] * (x - breaks[0])
        hi = ends[1] + ends[3] * (x - breaks[-1])
    else:
        inside = (3.0 * c3 * t + 2.0 * c2) * t + c1
        lo, hi = ends[2], ends[3]
    return jnp.where(x < breaks[0], lo, jnp.where(x > breaks[-1], hi, inside))


def translate(profile: Profile, dy: float = 0.0, dz: float = 0.0, name: str | None = None) -> Profile:
    """The same profile shifted by (dy, dz) [m] (e.g. to move a measured wheel's origin)."""
    return Profile(y=profile.y + dy, z=profile.z + dz, kind=profile.kind,
                   name=profile.name if name is None else name,
                   source=f"{profile.source}; translated by ({dy:g}, {dz:g}) m",
                   weight=profile.weight, canted=profile.canted, inclination=profile.inclination)


def cant(profile: Profile, inclination: float, fold: str = "trim") -> Profile:
    """Incline a rail by ``inclination`` (tan of the angle; 1/40 = 0.025, 1/20 = 0.05), rotating
    it about its origin (top of the upright head on its centre line). Positive = inward cant:
    the head tilts towards the track centre (gauge side down, field side up). Inclinations add
    up when a canted rail is canted again.

    A flank that becomes vertical or overhanging (e.g. a 1:20 flank canted 1:20) is no longer a
    function of y. ``fold="trim"`` (default) keeps what is visible from above: walking outwards
    from the highest point, a point is kept only if it lies further out than every point kept
    before it (by more than 1/1000 of its distance to the last kept point, i.e. slopes steeper
    than 1000:1 are cut), as CONTACT's ``delete_foldback``; the number of points dropped is
    noted in ``source``. ``fold="error"`` raises :class:`ProfileError` instead. A wheel is an
    error."""
    if profile.kind != "rail":
        raise ProfileError(f"{profile.name or 'profile'}:0: cant() needs a rail profile, got a {profile.kind}")
    if fold not in ("trim", "error"):
        raise ValueError(f"fold must be 'trim' or 'error', got {fold!r}")
    a = math.atan(float(inclination))
    ca, sa = math.cos(a), math.sin(a)
    y = profile.y * ca - profile.z * sa
    z = profile.y * sa + profile.z * ca
    keep = _visible_from_above(y, z)
    dropped = int(keep.size - np.count_nonzero(keep))
    if dropped and fold == "error":
        raise ProfileError(f"{profile.name or 'profile'}:0: canting by {inclination:g} folds the profile "
                           f"back ({dropped} points of an overhanging flank); use fold='trim'")
    w = None if profile.weight is None else profile.weight[keep]
    prev = profile.inclination
    total = math.tan(math.atan(prev) + a) if np.isfinite(prev) else float("nan")
    note = f" ({dropped} points of an overhanging flank dropped)" if dropped else ""
    return Profile(y=y[keep], z=z[keep], kind="rail", name=profile.name,
                   source=f"{profile.source}; canted {_ratio(inclination)} about the origin{note}",
                   weight=w, canted=bool(total != 0.0), inclination=total)


def _visible_from_above(y, z, rel=1e-3):
    """Mask of the points of a rail polyline (in list order) that are visible from above."""
    n = y.size
    keep = np.zeros(n, dtype=bool)
    top = int(np.argmax(z))
    keep[top] = True
    for step in (1, -1):
        last = top
        for k in range(top + step, n if step > 0 else -1, step):
            dy = (y[k] - y[last]) * step
            if dy > rel * math.hypot(y[k] - y[last], z[k] - z[last]):
                keep[k] = True
                last = k
    return keep


def _ratio(incl: float) -> str:
    return f"1:{1.0 / incl:g}" if incl else "0"


# ---------------------------------------------------------------------------------------------
# SIMPACK reader
# ---------------------------------------------------------------------------------------------

_HEADER_FIELDS = {"version": "int", "type": "int"}
_SPLINE_FIELDS = {
    "approx.smooth": "real", "file": "str", "file.mtime": "int", "comment": "str", "type": "int",
    "point.dist.min": "real", "shift.y": "real", "shift.z": "real", "rotate": "real",
    "bound.y.min": "real", "bound.y.max": "real", "bound.z.min": "real", "bound.z.max": "real",
    "mirror.y": "int", "mirror.z": "int", "inversion": "int",
    "units.len": "str", "units.ang": "str", "units.len.f": "real", "units.ang.f": "real",
}
_LEN_UNITS = {"m": 1.0, "cm": 100.0, "mm": 1000.0}
_ANG_UNITS = {"rad": 1.0, "deg": 180.0 / math.pi}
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


def _number(tok: str) -> float:
    return float(tok.replace("D", "E").replace("d", "e"))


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
            try:
                num = _number(val)
            except ValueError:
                raise _err(path, ln, f"field '{key}': value '{val}' is not a number") from None
            if not math.isfinite(num):
                raise _err(path, ln, f"field '{key}': value '{val}' is not finite")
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
    ProfileError naming the file."""
    try:
        return path.read_text(encoding="utf-8", errors="replace").splitlines()
    except FileNotFoundError:
        raise
    except OSError as err:
        raise _err(path, 0, f"cannot read: {err.strerror}") from None


def _numbers(path, ln, toks, prefix="") -> list[float]:
    """Finite numbers of one data line, or a ProfileError naming the file, line and token."""
    try:
        vals = [_number(t) for t in toks]
    except ValueError:
        bad = next(t for t in toks if not _is_number(t))
        raise _err(path, ln, f"{prefix}'{bad}' is not a number") from None
    if not all(math.isfinite(v) for v in vals):
        raise _err(path, ln, f"{prefix}NaN or infinite value")
    return vals


def _is_number(tok: str) -> bool:
    try:
        _number(tok)
        return True
    except ValueError:
        return False


def _section_line(lines, sec: str) -> int:
    for ln, raw in enumerate(lines, start=1):
        if _strip_comment(raw).strip().lower() == f"{sec}.begin":
            return ln
    return len(lines)


# ---------------------------------------------------------------------------------------------
# CSV reader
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
    return Profile(y=y, z=z, kind=kind, name=name or meta.get("name", (path.stem, 0))[0],
                   source=f"CSV file {path}", weight=w)


# ---------------------------------------------------------------------------------------------
# Geometry helpers for the built-ins: arcs and lines sampled at uniform arc length
# ---------------------------------------------------------------------------------------------

def _arc_pts(yc, zc, r, upper: bool, y0, y1, ds):
    """Points of the circle (yc, zc, r) between y0 < y1, upper half (centre below, convex
    rail-like) or lower half (centre above), uniform in arc length (exact points)."""
    p0 = math.asin(max(-1.0, min(1.0, (y0 - yc) / r)))
    p1 = math.asin(max(-1.0, min(1.0, (y1 - yc) / r)))
    n = max(2, math.ceil(r * abs(p1 - p0) / ds) + 1)
    p = np.linspace(p0, p1, n)
    s = 1.0 if upper else -1.0
    return yc + r * np.sin(p), zc + s * r * np.cos(p)


def _line_pts(ya, za, yb, zb, ds):
    n = max(2, math.ceil(math.hypot(yb - ya, zb - za) / ds) + 1)
    t = np.linspace(0.0, 1.0, n)
    return ya + t * (yb - ya), za + t * (zb - za)


def _fn_pts(f, y0, y1, ds):
    """Points of z = f(y) on [y0, y1], uniform in arc length (evaluated exactly)."""
    yd = np.linspace(y0, y1, 4001)
    zd = f(yd)
    s = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(yd), np.diff(zd)))])
    n = max(2, math.ceil(s[-1] / ds) + 1)
    y = np.interp(np.linspace(0.0, s[-1], n), s, yd)
    y[0], y[-1] = y0, y1
    return y, f(y)


def _chain(parts):
    """Concatenate sampled segments, dropping each shared junction point once."""
    ys, zs = [parts[0][0]], [parts[0][1]]
    for y, z in parts[1:]:
        ys.append(y[1:])
        zs.append(z[1:])
    y, z = np.concatenate(ys), np.concatenate(zs)
    keep = np.concatenate([[True], np.diff(y) > 1e-12])  # drop coincident junctions
    return y[keep], z[keep]


def _fillet(p1, u1, p2, u2, r):
    """Circular fillet of radius r between line 1 (point p1, direction u1, travelled first) and
    line 2 (p2, u2). Returns (tangent point on line 1, centre, tangent point on line 2, upper):
    ``upper`` True when the centre lies below the curve."""
    p1, u1, p2, u2 = (np.asarray(v, float) for v in (p1, u1, p2, u2))
    u1, u2 = u1 / np.linalg.norm(u1), u2 / np.linalg.norm(u2)
    a = np.array([u1, -u2]).T
    t = np.linalg.solve(a, p2 - p1)
    x = p1 + t[0] * u1
    turn = u1[0] * u2[1] - u1[1] * u2[0]  # > 0: turning left (anticlockwise)
    theta = math.acos(max(-1.0, min(1.0, float(u1 @ u2))))
    d = r * math.tan(theta / 2.0)
    t1, t2 = x - d * u1, x + d * u2
    n1 = np.array([-u1[1], u1[0]]) * (1.0 if turn > 0 else -1.0)
    c = t1 + r * n1
    return t1, c, t2, bool(c[1] < t1[1])


# ---------------------------------------------------------------------------------------------
# Built-in profiles
# ---------------------------------------------------------------------------------------------

# S1002 sections (y = S in mm, z = -F in mm), coefficients of the standard's polynomial/arc form.
_S1002_B = (0.0, 3.358537058e-02, 1.565681624e-03, 2.810427944e-05, 5.844240864e-08,
            1.562379023e-08, 5.309217349e-15, 5.957839843e-12, 2.646656573e-13)
_S1002_C = (4.320221063e+03, 1.038384026e+03, 1.065501873e+02, 6.051367875, 2.054332446e-01,
            4.169739389e-03, 4.687195829e-05, 2.252755540e-07)
_S1002_Y = (-70.0, -62.764705882, -49.662510381, -39.764473993, -38.426669071, -35.0, -26.0,
            32.15796, 60.0)


def _s1002_F(S):
    """S1002 in the standard's own form: F(S) [mm], positive DOWN, S [mm] towards the field
    side, flange at S < 0 (sections H, G, F, E, D, C, B, A from the back face to the field side)."""
    S = np.asarray(S, dtype=np.float64)
    sq = lambda v: np.sqrt(np.maximum(v, 0.0))
    B, C = _S1002_B, _S1002_C
    fa = 1.364323640 - 0.066666667 * S
    fb = (B[0] - B[1] * S + B[2] * S**2 - B[3] * S**3 + B[4] * S**4 - B[5] * S**5 + B[6] * S**6
          - B[7] * S**7 + B[8] * S**8)
    fc = -sum(C[k] * S**k for k in range(8))
    fd = 16.446 - sq(13.0**2 - (S + 26.210665) ** 2)
    fe = -93.576667419 - 2.747477419 * S
    ff = 8.834924130 + sq(20.0**2 - (S + 58.558326413) ** 2)
    fg = 16.0 + sq(12.0**2 - (S + 55.0) ** 2)
    fh = 9.519259302 + sq(20.5**2 - (S + 49.5) ** 2)
    Y = _S1002_Y
    return np.select([S < Y[1], S < Y[2], S < Y[3], S < Y[4], S < Y[5], S < Y[6], S < Y[7]],
                     [fh, fg, ff, fe, fd, fc, fb], fa)


def s1002_exact_z(y):
    """Exact S1002 height z(y) [m] (module convention) from the analytic definition (numpy)."""
    return -_s1002_F(np.asarray(y, dtype=np.float64) / MM) * MM


def s1002(ds: float = 1e-4) -> Profile:
    """S1002 wheel profile, new (EN 13715 / UIC 510-2, flange height 28 mm, flange thickness
    32.5 mm at 10 mm above the taping line, qR 10.8 mm), from its STANDARD ANALYTIC DEFINITION:
    sections A (line), B (8th-degree polynomial), C (7th-degree polynomial), D (arc R13),
    E (line, 70° flank), F (arc R20), G (arc R12, flange tip), H (arc R20.5, back of the flange),
    with the coefficients and section bounds of the standard's table (y from -70 mm, the inner
    face, to +60 mm). Coefficients as distributed with the standard's formulas by H. Netter (DLR
    Oberpfaffenhofen), e.g. in the ``s1002(S)`` routine of the Lund University numerical-analysis
    course material found in public repositories. The curve is sampled exactly (arcs by angle,
    other sections at uniform arc length, spacing ``ds`` [m]); :func:`s1002_exact_z` evaluates
    the definition itself. Deviation from the Manchester benchmark v3 file: 1.6e-6 mm.
    """
    Y, d = _S1002_Y, ds / MM
    f = lambda s: -_s1002_F(s)
    parts = [
        _arc_pts(-49.5, -9.519259302, 20.5, False, Y[0], Y[1], d),  # H
        _arc_pts(-55.0, -16.0, 12.0, False, Y[1], Y[2], d),  # G (tip)
        _arc_pts(-58.558326413, -8.834924130, 20.0, False, Y[2], Y[3], d),  # F
        _line_pts(Y[3], f(Y[3]), Y[4], f(Y[4]), d),  # E
        _arc_pts(-26.210665, -16.446, 13.0, True, Y[4], Y[5], d),  # D
        _fn_pts(f, Y[5], Y[6], d),  # C
        _fn_pts(f, Y[6], Y[7], d),  # B
        _line_pts(Y[7], f(Y[7]), Y[8], f(Y[8]), d),  # A
    ]
    y, z = _chain(parts)
    return Profile(y=y * MM, z=z * MM, kind="wheel", name="S1002",
                   source="EN 13715 / UIC 510-2 S1002, analytic sections A-H (H. Netter, DLR)")


def _rail_head(r1, r2, r3, x1, half_width, flank_slope, depth):
    """Symmetric upright rail head (mm, origin at the top, z up): crown arc r1 to |y| = x1,
    arc r2, corner arc r3 tangent to a flank of slope ``flank_slope`` (dy per dz, the head
    widening downwards) at |y| = half_width, the flank down to ``depth`` below the top. The r2
    extent follows from tangency. Returns the half-profile pieces for y >= 0 and the centres."""
    th1 = math.asin(x1 / r1)
    phi3 = math.atan(1.0 / flank_slope)  # angle of the flank tangent point from the vertical
    c2 = np.array([(r1 - r2) * math.sin(th1), -r1 + (r1 - r2) * math.cos(th1)])
    s2 = (half_width - c2[0] - r3 * math.sin(phi3)) / (r2 - r3)
    if not (math.sin(th1) < s2 < math.sin(phi3)):
        raise ProfileError(f"rail head:0: no tangent arc chain for x1 = {x1} mm, half width {half_width} mm")
    th2 = math.asin(s2)
    x2 = c2[0] + r2 * s2
    c3 = c2 + (r2 - r3) * np.array([math.sin(th2), math.cos(th2)])
    tp = c3 + r3 * np.array([math.sin(phi3), math.cos(phi3)])  # corner/flank tangent point
    zb = -depth
    yb = tp[0] + (tp[1] - zb) * flank_slope
    return {"x1": x1, "x2": x2, "c2": c2, "c3": c3, "tp": tp, "bottom": (yb, zb), "r": (r1, r2, r3)}


def _rail_from_head(h, ds_mm):
    r1, r2, r3 = h["r"]
    c2, c3, tp, (yb, zb) = h["c2"], h["c3"], h["tp"], h["bottom"]
    right = [
        _arc_pts(0.0, -r1, r1, True, 0.0, h["x1"], ds_mm),
        _arc_pts(c2[0], c2[1], r2, True, h["x1"], h["x2"], ds_mm),
        _arc_pts(c3[0], c3[1], r3, True, h["x2"], tp[0], ds_mm),
        _line_pts(tp[0], tp[1], yb, zb, ds_mm),
    ]
    yr, zr = _chain(right)
    y = np.concatenate([-yr[:0:-1], yr])
    z = np.concatenate([zr[:0:-1], zr])
    return y, z


def uic60(cant: float = 1.0 / 40.0, *, x1: float = 0.020456 / 2, ds: float = 1e-4) -> Profile:
    """UIC60 / 60E1 rail head (EN 13674-1, UIC 861-3), inclined by ``cant`` (tan; default 1:40,
    0 for upright), rotated about the origin = top of the upright head on its centre line.

    Head definition: crown arc R300 for |y| <= x1 (default 10.228 mm, i.e. the standard drawing's
    breakpoint width 20.456 mm), arc R80, gauge/field corner arcs R13 tangent to the 1:20 head
    flanks at |y| = 36 mm (head width 72 mm, at 14.30 mm below the top), flanks down to 40 mm
    below the top (no web or foot). The R80 extent follows from tangency (to |y| = 26.026 mm,
    the drawing's 52.053 mm). Breakpoints as in GENSYS's "Creation of a rail profile from a
    drawing" (create_UIC60, gensys.se/doc_html/kpf/create_UIC60.html). The flank is made exactly
    tangent to R13 (the tangent point at |y| = 36.0003 mm). The Manchester benchmark v3 UIC60 is
    the same construction with the R300 zone to |y| = 10.5 mm (``x1=0.0105`` reproduces it to
    0.001 mm); with the default it differs by at most 0.044 mm (in the R80 zone).
    """
    h = _rail_head(300.0, 80.0, 13.0, x1 / MM, 36.0, 1.0 / 20.0, 40.0)
    y, z = _rail_from_head(h, ds / MM)
    p = Profile(y=y * MM, z=z * MM, kind="rail", name="UIC60",
                source=f"EN 13674-1 60E1 head R300/R80/R13, 1:20 flanks (R300 to ±{x1 / MM:g} mm, "
                       "breakpoints after GENSYS create_UIC60)")
    return cant_profile(p, cant) if cant else p


def r65(cant: float = 0.0, *, x1: float = 0.010, ds: float = 1e-4) -> Profile:
    """R65 rail head (1520 mm network, GOST R 51685 / GOST 8161), inclined by ``cant``
    (default upright; 1:20 is usual on 1520 mm track).

    APPROXIMATE: built from the main dimensions of GOST R 51685 / GOST 8161 — head width 75 mm,
    crown radius R300, intermediate arc R80 and corner arcs R15 — in the construction used for
    UIC60 (arcs mutually tangent, corner arcs tangent to 1:20 flanks at |y| = 37.5 mm, flanks to
    40 mm below the top). The R300/R80 breakpoint (|y| = ``x1`` = 10 mm), the R80 radius and the
    1:20 flank are ASSUMED (the exact standard drawing was not available).
    """
    h = _rail_head(300.0, 80.0, 15.0, x1 / MM, 37.5, 1.0 / 20.0, 40.0)
    y, z = _rail_from_head(h, ds / MM)
    p = Profile(y=y * MM, z=z * MM, kind="rail", name="R65",
                source="APPROXIMATE R65 head from main dimensions (GOST R 51685: width 75 mm, R300, "
                       "R15; R80 and breakpoints assumed)")
    return cant_profile(p, cant) if cant else p


def gost_loco_tyre(*, flange_height: float = 0.030, flange_thickness: float = 0.033,
                   flange_angle_deg: float = 65.0, tip_radius: float = 0.012,
                   back_radius: float = 0.0205, root_radius: float = 0.015,
                   ds: float = 1e-4) -> Profile:
    """Locomotive tyre profile, new, for the 1520 mm network (GOST 11018).

    APPROXIMATE: built from the main dimensions of GOST 11018 — flange height 30 mm and flange
    thickness 33 mm (measured 20 mm below the flange tip, i.e. 10 mm above the taping line),
    taping line 70 mm from the inner face, tread taper 1:20 from the flange root to 30 mm outside
    the taping line, then 1:7 to y = +64 mm (the start of the outer chamfer, not modelled).
    ASSUMED (not from the standard): flank angle 65° (the project's assumption for the new
    2TE116 flange, range 60-70°), flange tip arc R12, back-of-flange arc R20.5 ending vertical
    at the inner face (as S1002), flange-root fillet R15 and a R100 fillet at the 1:20/1:7 kink.
    The exact standard drawing was not available.
    """
    H, T = flange_height / MM, flange_thickness / MM
    rt, rb, rr = tip_radius / MM, back_radius / MM, root_radius / MM
    m = math.tan(math.radians(flange_angle_deg))
    d = ds / MM
    yref, zref = -70.0 + T, -10.0  # thickness reference point on the flank
    # tip arc: lowest point at z = -H, tangent to the flank through (yref, zref)
    zt = -H + rt
    yt = yref + (zt - zref - rt * math.sqrt(1.0 + m * m)) / m
    # back arc: vertical at the inner face y = -70, internally tangent to the tip arc
    cb_y = -70.0 + rb
    dy = cb_y - yt
    if abs(dy) >= rb - rt:
        raise ProfileError("gost_loco_tyre:0: the back arc cannot meet the tip arc (dimensions inconsistent)")
    cb_z = zt + math.sqrt((rb - rt) ** 2 - dy * dy)
    u = np.array([yt - cb_y, zt - cb_z]) / (rb - rt)
    p_bt = np.array([cb_y, cb_z]) + rb * u  # back/tip tangent point
    sb = math.sin(math.atan(m))
    cbeta = math.cos(math.atan(m))
    p_ft = np.array([yt + rt * sb, zt - rt * cbeta])  # tip/flank tangent point
    flank_dir = np.array([cbeta, sb])
    t1, c_r, t2, up_r = _fillet(p_ft, flank_dir, (0.0, 0.0), (1.0, 1.0 / 20.0), rr)
    t3, c_k, t4, up_k = _fillet((0.0, 0.0), (1.0, 1.0 / 20.0), (30.0, 1.5), (1.0, 1.0 / 7.0), 100.0)
    y_end = 64.0
    z_end = 1.5 + (y_end - 30.0) / 7.0
    parts = [
        _arc_pts(cb_y, cb_z, rb, False, -70.0, p_bt[0], d),
        _arc_pts(yt, zt, rt, False, p_bt[0], p_ft[0], d),
        _line_pts(p_ft[0], p_ft[1], t1[0], t1[1], d),
        _arc_pts(c_r[0], c_r[1], rr, up_r, t1[0], t2[0], d),
        _line_pts(t2[0], t2[1], t3[0], t3[1], d),
        _arc_pts(c_k[0], c_k[1], 100.0, up_k, t3[0], t4[0], d),
        _line_pts(t4[0], t4[1], y_end, z_end, d),
    ]
    if not (p_ft[1] < zref < t1[1]):
        raise ProfileError("gost_loco_tyre:0: the thickness reference point is not on the straight flank")
    y, z = _chain(parts)
    return Profile(y=y * MM, z=z * MM, kind="wheel", name="GOST11018 loco tyre",
                   source="APPROXIMATE GOST 11018 locomotive tyre from main dimensions (flange 30 mm "
                          f"high, 33 mm thick, 1:20 / 1:7 tread; flank {flange_angle_deg:g}° and radii assumed)")


cant_profile = cant  # alias usable inside functions whose parameter is named `cant`

#: Built-in profiles by name (rails upright, so callers cant them themselves).
BUILTIN_PROFILES = {
    "s1002": s1002,
    "uic60": lambda: uic60(cant=0.0),
    "60e1": lambda: uic60(cant=0.0),
    "gost11018": gost_loco_tyre,
    "gost_loco": gost_loco_tyre,
    "r65": lambda: r65(cant=0.0),
}


def load_profile(path_or_name, kind: str | None = None, **kwargs) -> Profile:
    """A profile from a file (``.prw``/``.prr`` SIMPACK, ``.csv``) or a built-in name (see
    :data:`BUILTIN_PROFILES`, case-insensitive). ``kind`` is the kind expected (a mismatch is a
    :class:`ProfileError`). A :class:`Profile` is returned as is (after the kind check)."""
    if isinstance(path_or_name, Profile):
        prof = path_or_name
    else:
        s = str(path_or_name)
        p = Path(s)
        ext = p.suffix.lower()
        if ext in (".prw", ".prr"):
            if not p.exists():
                raise FileNotFoundError(f"{s}: no such profile file")
            return read_simpack(p, kind=kind, **kwargs)
        if ext == ".csv":
            if not p.exists():
                raise FileNotFoundError(f"{s}: no such profile file")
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
        raise ProfileError(f"{prof.name}:0: a {prof.kind} profile, but a {kind} profile is expected")
    return prof


# ---------------------------------------------------------------------------------------------
# Measurements
# ---------------------------------------------------------------------------------------------

def _need(profile, kind):
    if profile.kind != kind:
        raise ProfileError(f"{profile.name or 'profile'}:0: needs a {kind} profile, got a {profile.kind}")


def _tip(profile: Profile) -> tuple[float, float]:
    """Flange tip (y, z) of a wheel: the minimum of the spline near the lowest point."""
    i = int(np.argmin(profile.z))
    lo, hi = profile.y[max(i - 2, 0)], profile.y[min(i + 2, profile.n - 1)]
    yy = np.linspace(lo, hi, 401)
    zz = np.asarray(profile.z_at(yy))
    k = int(np.argmin(zz))
    return float(yy[k]), float(zz[k])


def _flank_y(profile: Profile, z_level: float, y_tip: float, y_end: float = 0.0) -> float:
    """y of the field-side flank (between the flange tip and y_end) at height z_level."""
    sel = (profile.y > y_tip) & (profile.y < y_end)
    ys, zs = profile.y[sel], profile.z[sel] - z_level
    idx = np.nonzero(np.diff(np.sign(zs)) != 0)[0]
    if idx.size == 0:
        raise ProfileError(f"{profile.name or 'profile'}:0: the flank does not reach z = {z_level * 1e3:g} mm")
    i = int(idx[0])
    f = lambda v: float(profile.z_at(v)) - z_level
    return float(brentq(f, ys[i], ys[i + 1], xtol=1e-13))


def flange_height(profile: Profile) -> float:
    """Flange height Sh [m]: z at the taping line (y = 0) minus z of the flange tip."""
    _need(profile, "wheel")
    return float(profile.z_at(0.0)) - _tip(profile)[1]


def flange_thickness(profile: Profile, height: float = 0.010, back_face: float = -0.070) -> float:
    """Flange thickness Sd [m]: from the inner face ``back_face`` (y = -70 mm in the convention)
    to the field-side flank at ``height`` above the tread at the taping line (EN 15313: 10 mm;
    1520 mm practice: 20 mm below the tip of a 30 mm flange, the same point)."""
    _need(profile, "wheel")
    yt, _ = _tip(profile)
    return _flank_y(profile, float(profile.z_at(0.0)) - height, yt) - back_face


def flange_qr(profile: Profile) -> float:
    """qR [m] (EN 15313): lateral distance between the flank points at the Sd height (10 mm
    above the taping line) and 2 mm above the flange tip."""
    _need(profile, "wheel")
    yt, zt = _tip(profile)
    return _flank_y(profile, float(profile.z_at(0.0)) - 0.010, yt) - _flank_y(profile, zt + 0.002, yt)


def top_of_rail(profile: Profile) -> tuple[float, float]:
    """Highest point (y, z) [m] of a rail profile (spline maximum)."""
    _need(profile, "rail")
    i = int(np.argmax(profile.z))
    lo, hi = profile.y[max(i - 3, 0)], profile.y[min(i + 3, profile.n - 1)]
    yy = np.linspace(lo, hi, 2001)
    zz = np.asarray(profile.z_at(yy))
    k = int(np.argmax(zz))
    return float(yy[k]), float(zz[k])


def head_width(profile: Profile, depth: float = 0.0143) -> float:
    """Width [m] of an UPRIGHT rail head at ``depth`` below its highest point (UIC60: 72 mm at
    the R13/flank tangent points, 14.30 mm below the top)."""
    _need(profile, "rail")
    yt, zt = top_of_rail(profile)
    level = zt - depth
    f = lambda v: float(profile.z_at(v)) - level
    out = []
    for sel in (profile.y < yt, profile.y > yt):
        ys, zs = profile.y[sel], profile.z[sel] - level
        idx = np.nonzero(np.diff(np.sign(zs)) != 0)[0]
        if idx.size == 0:
            raise ProfileError(f"{profile.name or 'profile'}:0: the head does not reach {depth * 1e3:g} mm depth")
        i = int(idx[-1] if sel[0] else idx[0])
        out.append(brentq(f, ys[i], ys[i + 1], xtol=1e-13))
    return float(out[1] - out[0])


# ---------------------------------------------------------------------------------------------
# Wear family
# ---------------------------------------------------------------------------------------------

def _smoothstep(x):
    """C² step 0 -> 1 on [0, 1] (quintic), constant outside."""
    x = jnp.clip(x, 0.0, 1.0)
    return x * x * x * (x * (6.0 * x - 15.0) + 10.0)


@lru_cache(maxsize=32)
def _wear_frame_cached(yb: bytes, zb: bytes, name: str, min_thickness: float):
    p = Profile(y=np.frombuffer(yb, np.float64).copy(), z=np.frombuffer(zb, np.float64).copy(),
                kind="wheel", name=name)
    y_tip, _ = _tip(p)
    z_ref = float(p.z_at(0.0)) - 0.010
    y_ref = _flank_y(p, z_ref, y_tip)
    t_max = (y_ref + 0.070) - min_thickness
    if not t_max > 0.0:
        raise ProfileError(f"{name or 'wheel'}:0: flange thickness {1e3 * (y_ref + 0.070):g} mm is "
                           f"already below the limit {1e3 * min_thickness:g} mm")
    y_a = y_ref - t_max
    if not y_a > y_tip + 1e-3:
        raise ProfileError(f"{name or 'wheel'}:0: flange too narrow for the wear family")
    return y_tip, y_a, y_ref, t_max


def _wear_frame(base: Profile, min_thickness: float):
    _need(base, "wheel")
    return _wear_frame_cached(base.y.tobytes(), base.z.tobytes(), base.name, float(min_thickness))


def _concrete(x):
    return not isinstance(x, jax.core.Tracer)


def worn_wheel_z(y, base: Profile, flange_thinning=0.0, tread_hollow=0.0, *,
                 hollow_center: float = 0.0, hollow_width: float = 0.060,
                 min_thickness: float = S1002_MIN_FLANGE_THICKNESS, root_blend: float = 0.022):
    r"""Height z(y) [m] of the worn wheel (JAX, differentiable in ``flange_thinning`` and
    ``tread_hollow``; ``y`` may be traced too).

    Flange thinning ``t`` [m], 0 <= t <= t_max = Sd(base) - ``min_thickness`` (S1002: 32.5 -> 22
    mm, t_max = 10.5 mm): the field-side flank (the one facing the rail's gauge face) moves
    towards the back of the wheel, z_w(y) = z_b(y + t·g(y)), with a weight g that is 0 up to the
    flange tip y_tip, rises (C², quintic) to 1 at y_ref - t_max, stays 1 up to y_ref (the flank
    point at the Sd height, 10 mm above the taping line) and falls back to 0 over ``root_blend``
    towards the tread. The flank point at the Sd height thus moves by exactly t (the flange
    thickness drops by exactly t), the worn curve joins the unworn profile smoothly at the flange
    tip (which keeps its height) and in the tread beyond the flange root, and it only ever
    removes material (z_w >= z_b) while remaining a function of y (the map y -> y + t·g is
    monotonic for t <= t_max).

    Tread hollow ``d`` [m]: z_w += d·cos²(π (y - c)/w) for |y - c| < w/2 (c = ``hollow_center``,
    w = ``hollow_width``, default a 60 mm wide hollow centred on the taping line); material is
    removed, so the tread at the taping line rises by d and the flange height grows by d. The
    profile keeps the base's frame (no re-zeroing).

    Concrete parameters outside [0, t_max] (thinning) or below 0 (hollow) raise ProfileError.
    """
    y_tip, y_a, y_ref, t_max = _wear_frame(base, min_thickness)
    if _concrete(flange_thinning):
        t = float(flange_thinning)
        if not (0.0 <= t <= t_max * (1 + 1e-12)):
            raise ProfileError(f"{base.name or 'wheel'}:0: flange_thinning {t * 1e3:g} mm outside "
                               f"[0, {t_max * 1e3:g}] mm (condemning limit {min_thickness * 1e3:g} mm)")
    if _concrete(tread_hollow) and float(tread_hollow) < 0.0:
        raise ProfileError(f"{base.name or 'wheel'}:0: tread_hollow must be >= 0 (material removed)")
    y = jnp.asarray(y, dtype=jnp.float64)
    t = jnp.asarray(flange_thinning, dtype=jnp.float64)
    d = jnp.asarray(tread_hollow, dtype=jnp.float64)
    g = _smoothstep((y - y_tip) / (y_a - y_tip)) * (1.0 - _smoothstep((y - y_ref) / root_blend))
    z = base.z_at(y + t * g)
    u = (y - hollow_center) / hollow_width
    bump = jnp.where(jnp.abs(u) < 0.5, jnp.cos(jnp.pi * u) ** 2, 0.0)
    return z + d * bump


def worn_wheel(base: Profile, flange_thinning: float = 0.0, tread_hollow: float = 0.0, **kwargs) -> Profile:
    """The worn wheel of :func:`worn_wheel_z` as a :class:`Profile` on the base's y points.
    Zero wear returns the base profile's points unchanged."""
    z = np.asarray(worn_wheel_z(base.y, base, flange_thinning, tread_hollow, **kwargs))
    return Profile(y=base.y, z=z, kind="wheel",
                   name=f"{base.name} worn (thinning {flange_thinning * 1e3:g} mm, hollow {tread_hollow * 1e3:g} mm)",
                   source=f"{base.source}; worn_wheel(flange_thinning={flange_thinning:g} m, "
                          f"tread_hollow={tread_hollow:g} m)")
