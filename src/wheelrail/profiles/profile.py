r"""Wheel and rail profiles: one convention, built-in standard profiles and a differentiable
wear family (the file readers are in :mod:`wheelrail.io.profile_files`).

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
  (:func:`wheelrail.io.profile_files.read_simpack`) checks this order AFTER all header transformations (so ``inversion`` and ``mirror.y`` matter),
  reports a wrongly directed file (``strict_order=False`` accepts either direction), and stores
  the points with ``y`` increasing.

Errors
------
Every malformed input (a profile file, or an impossible profile operation) raises
:class:`ProfileError` (an :class:`~wheelrail.InputError`) with one line
``<file>:<line>: <message>``.

Built-ins (sources in each docstring): :func:`s1002` (exact analytic EN 13715 / UIC 510-2),
:func:`uic60` (60E1 head arcs), :func:`gost_loco_tyre` and :func:`r65` (APPROXIMATE, from main
dimensions), by name in :data:`BUILTIN_PROFILES` (``"s1002"``, ``"uic60"``/``"60e1"``,
``"gost11018"``, ``"r65"``; what :func:`wheelrail.io.profile_files.load_profile` resolves);
rails by name are UPRIGHT so the caller cants them.
"""

from __future__ import annotations

from .._util.errors import InputError

import math
from functools import lru_cache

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
    "r65",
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


# ---------------------------------------------------------------------------------------------
# Measurements
# ---------------------------------------------------------------------------------------------

def _need(profile, kind):
    if profile.kind != kind:
        raise ProfileError(f"{profile.name or 'profile'}:0: needs a {kind} profile, got a {profile.kind}")


def _extremum(profile: Profile, highest: bool, span: int, n: int) -> tuple[float, float]:
    """(y, z) of the spline's lowest (or highest) point, searched on ``n`` points within
    ``span`` points of the lowest (highest) profile point."""
    pick = np.argmax if highest else np.argmin
    i = int(pick(profile.z))
    lo, hi = profile.y[max(i - span, 0)], profile.y[min(i + span, profile.n - 1)]
    yy = np.linspace(lo, hi, n)
    zz = np.asarray(profile.z_at(yy))
    k = int(pick(zz))
    return float(yy[k]), float(zz[k])


def _tip(profile: Profile) -> tuple[float, float]:
    """Flange tip (y, z) of a wheel: the minimum of the spline near the lowest point."""
    return _extremum(profile, False, 2, 401)


def _crossing(profile: Profile, sel, level: float, last: bool = False) -> float | None:
    """y where the spline crosses height ``level`` among the points ``sel`` (the first
    crossing, or the last), or None."""
    ys, zs = profile.y[sel], profile.z[sel] - level
    idx = np.nonzero(np.diff(np.sign(zs)) != 0)[0]
    if idx.size == 0:
        return None
    i = int(idx[-1] if last else idx[0])
    f = lambda v: float(profile.z_at(v)) - level
    return float(brentq(f, ys[i], ys[i + 1], xtol=1e-13))


def _flank_y(profile: Profile, z_level: float, y_tip: float, y_end: float = 0.0) -> float:
    """y of the field-side flank (between the flange tip and y_end) at height z_level."""
    y = _crossing(profile, (profile.y > y_tip) & (profile.y < y_end), z_level)
    if y is None:
        raise ProfileError(f"{profile.name or 'profile'}:0: the flank does not reach z = {z_level * 1e3:g} mm")
    return y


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
    return _extremum(profile, True, 3, 2001)


def head_width(profile: Profile, depth: float = 0.0143) -> float:
    """Width [m] of an UPRIGHT rail head at ``depth`` below its highest point (UIC60: 72 mm at
    the R13/flank tangent points, 14.30 mm below the top)."""
    _need(profile, "rail")
    yt, zt = top_of_rail(profile)
    gauge = _crossing(profile, profile.y < yt, zt - depth, last=True)
    field = _crossing(profile, profile.y > yt, zt - depth)
    if gauge is None or field is None:
        raise ProfileError(f"{profile.name or 'profile'}:0: the head does not reach {depth * 1e3:g} mm depth")
    return float(field - gauge)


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
