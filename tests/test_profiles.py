"""Profiles: the convention (proved on the shared SIMPACK files), the readers and their errors,
the built-in standard profiles against the Manchester benchmark files, and the wear family."""

from __future__ import annotations

import math
import re
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.spatial import cKDTree

import wheelrail  # noqa: F401  (turns on x64)
from wheelrail.io.profile_files import load_profile, read_csv_profile, read_simpack
from wheelrail.profiles.profile import (
    BUILTIN_PROFILES,
    Profile,
    ProfileError,
    cant,
    flange_height,
    flange_qr,
    flange_thickness,
    gost_loco_tyre,
    head_width,
    r65,
    s1002,
    s1002_exact_z,
    top_of_rail,
    uic60,
    worn_wheel,
    worn_wheel_z,
)

MM = 1e-3
SHARED = Path(__file__).resolve().parents[1] / "src" / "wheelrail" / "data" / "validation" / "profiles"
S1002_FILE = SHARED / "MBench_S1002_v3.prw"
UIC60_FILE = SHARED / "MBench_UIC60_v3.prr"
WORN_FILE = SHARED / "worn_high_mileage.prw"
ALPHA = math.atan(1.0 / 40.0)
# Highest point of the UIC60 crown (R300 about the top of the upright head) after a 1:40 cant
# about the origin: the standard's reference point used to align the Manchester rail.
TOP_1_40 = (0.300 * math.sin(ALPHA), 0.300 * (1.0 - math.cos(ALPHA)))

def needs_shared(fn):
    """Marks the tests on the Manchester/CONTACT files (shipped in the package data, never skipped)."""
    return fn


@pytest.fixture(scope="module")
def wheel_file():
    return read_simpack(S1002_FILE)


@pytest.fixture(scope="module")
def rail_file():
    return read_simpack(UIC60_FILE)


@pytest.fixture(scope="module")
def base():
    return s1002()


def in_standard_frame(rail: Profile):
    """Manchester UIC60 (origin at the canted head's highest point, not SIMPACK's standard
    reference) moved into the module frame: its top-of-rail point put on the built-in's."""
    return rail.y + TOP_1_40[0], rail.z + TOP_1_40[1]


def uncant(y, z, inclination=1.0 / 40.0):
    a = math.atan(inclination)
    return y * math.cos(a) + z * math.sin(a), -y * math.sin(a) + z * math.cos(a)


# ---------------------------------------------------------------------------------------------
# The convention, proved on the shared files
# ---------------------------------------------------------------------------------------------

@needs_shared
def test_s1002_file_maps_onto_the_convention(wheel_file):
    p = wheel_file
    assert p.kind == "wheel" and p.n == 399  # 400 point lines, the first commented out with '!'
    assert np.all(np.diff(p.y) > 0)
    assert p.y[0] == pytest.approx(-69.612628 * MM) and p.y[-1] == pytest.approx(60.0 * MM)
    i = int(np.argmin(p.z))  # flange tip: at negative y (gauge side) and BELOW the tread (z up)
    assert p.y[i] == pytest.approx(-55.0 * MM, abs=0.4 * MM)
    assert p.z[i] == pytest.approx(-28.0 * MM, abs=0.01 * MM)
    assert float(p.z_at(0.0)) == pytest.approx(0.0, abs=1e-6 * MM)  # origin at the taping line
    assert float(p.z_at(0.05)) > 0.0  # tread rises towards the field side (smaller radius)
    assert flange_height(p) == pytest.approx(28.0 * MM, abs=0.005 * MM)
    assert flange_thickness(p) == pytest.approx(32.5 * MM, abs=0.005 * MM)  # 10 mm up, from y = -70
    assert flange_qr(p) == pytest.approx(10.8 * MM, abs=0.05 * MM)


@needs_shared
def test_uic60_file_maps_onto_the_convention(rail_file):
    p = rail_file
    assert p.kind == "rail" and p.n == 495 and p.canted  # its comment says "already canted"
    assert np.all(np.diff(p.y) > 0)
    yt, zt = top_of_rail(p)
    assert abs(yt) < 0.01 * MM and abs(zt) < 1e-6 * MM  # file origin = highest point of the head
    assert np.all(p.z <= 1e-12)  # rail material below the curve, z up
    # 1:40 cant, measured on the file's own flanks (each a 1:20 line in the upright rail):
    # field flank dy/d(depth) = tan(θ + α), gauge flank tan(α − θ).
    q, y = -p.z / MM, p.y / MM
    fit = lambda sel: math.atan(np.polyfit(q[sel], y[sel], 1)[0])
    phi_f, phi_g = fit((y > 0) & (q > 20) & (q < 36)), fit((y < 0) & (q > 20) & (q < 36))
    assert math.tan((phi_f + phi_g) / 2) == pytest.approx(1 / 40, rel=1e-3)
    assert math.tan((phi_f - phi_g) / 2) == pytest.approx(1 / 20, rel=1e-3)
    # +y is the field side: inward cant puts the crown's top 7.5 mm field-side of the head axis
    # (the middle between the flanks at the 14.3 mm gauge-point level of the upright rail)
    yu, zu = uncant(*in_standard_frame(p))
    upright = Profile(y=yu, z=zu, kind="rail")
    assert head_width(upright, depth=14.30 * MM) == pytest.approx(72.0 * MM, abs=0.02 * MM)
    left = np.interp(-14.3 * MM, zu[yu < 0], yu[yu < 0])
    right = np.interp(14.3 * MM, -zu[yu > 0], yu[yu > 0])
    assert (left + right) / 2 == pytest.approx(0.0, abs=0.02 * MM)  # axis at the standard origin
    assert -(left + right) / 2 + TOP_1_40[0] == pytest.approx(7.4977 * MM, abs=0.02 * MM)


@needs_shared
def test_worn_file_reads_in_simpack_order():
    p = read_simpack(WORN_FILE)  # no mirror/inversion fields: points given field side first
    assert p.kind == "wheel" and p.n == 638 and p.weight is None
    assert np.all(np.diff(p.y) > 0)
    assert p.y[0] == pytest.approx(3.934136 * MM) and p.y[-1] == pytest.approx(143.44084 * MM)
    i = int(np.argmin(p.z))
    assert p.z[i] == pytest.approx(-35.361687 * MM)  # worn (hollow) tread: a 35 mm flange
    assert p.y[i] < np.median(p.y)  # flange at the low-y (gauge) end, tread to the field side


# ---------------------------------------------------------------------------------------------
# Built-ins against the Manchester benchmark files
# ---------------------------------------------------------------------------------------------

@needs_shared
def test_s1002_builtin_matches_manchester(wheel_file, base):
    # both have their origin at the taping line, 70 mm from the inner face: no alignment
    y, z = wheel_file.y, wheel_file.z
    flange = y <= -26.0 * MM  # sections H..C (back of flange to the root)
    dev = np.abs(z - np.asarray(base.z_at(y)))
    assert dev[flange].max() < 0.05 * MM and dev[~flange].max() < 0.05 * MM
    assert dev[flange].max() < 1e-4 * MM and dev[~flange].max() < 1e-5 * MM  # measured 2.3e-5 / 9e-7
    exact = np.abs(z - s1002_exact_z(y))
    assert exact.max() < 2e-6 * MM  # the analytic definition itself: round-off of the file


@needs_shared
@pytest.mark.parametrize("x1, tol_crown, tol_corner", [(10.228 * MM, 0.05, 0.05), (10.5 * MM, 0.002, 0.01)])
def test_uic60_builtin_matches_manchester(rail_file, x1, tol_crown, tol_corner):
    rail = uic60(1 / 40, x1=x1)
    y, z = in_standard_frame(rail_file)
    crown = np.abs(uncant(y, z)[0]) <= 26.0 * MM  # R300 + R80 ("tread"); beyond: R13 + flank
    dz = np.abs(z - np.asarray(rail.z_at(y)))
    assert dz[crown].max() < tol_crown * MM  # z at common y
    # gauge corner and near-vertical flanks: distance normal to the built-in curve
    yy = np.linspace(rail.y[0], rail.y[-1], 200001)
    dist, _ = cKDTree(np.c_[yy, np.asarray(rail.z_at(yy))]).query(np.c_[y, z])
    assert dist[~crown].max() < tol_corner * MM


# ---------------------------------------------------------------------------------------------
# Built-ins: standard dimensions
# ---------------------------------------------------------------------------------------------

def test_s1002_dimensions(base):
    assert base.kind == "wheel" and base.y[0] == pytest.approx(-70 * MM) and base.y[-1] == pytest.approx(60 * MM)
    assert float(base.z_at(0.0)) == pytest.approx(0.0, abs=1e-12)
    assert flange_height(base) == pytest.approx(28.0 * MM, abs=1e-6 * MM)
    assert flange_thickness(base) == pytest.approx(32.5 * MM, abs=1e-4 * MM)
    assert flange_qr(base) == pytest.approx(10.794 * MM, abs=1e-3 * MM)
    ym = 0.5 * (base.y[1:] + base.y[:-1])
    away = ym > -69.0 * MM  # the spline cannot follow the vertical tangent at the inner face
    assert np.abs(np.asarray(base.z_at(ym)) - s1002_exact_z(ym))[away].max() < 1e-4 * MM


def test_uic60_dimensions_and_cant():
    up = uic60(cant=0.0)
    assert not up.canted and top_of_rail(up) == pytest.approx((0.0, 0.0), abs=1e-9)
    assert head_width(up, depth=14.30 * MM) == pytest.approx(72.0 * MM, abs=0.01 * MM)
    assert float(up.z_at(5 * MM)) == pytest.approx(-(0.3 - math.sqrt(0.3**2 - 0.005**2)), rel=1e-6)
    np.testing.assert_allclose(np.asarray(up.z_at(-up.y)), up.z, atol=1e-12)  # symmetric
    c = uic60()  # 1:40 by default
    assert c.canted and c.inclination == pytest.approx(0.025)
    assert float(c.z_at(0.0)) == pytest.approx(0.0, abs=1e-9)  # origin kept (before canting)
    assert top_of_rail(c) == pytest.approx(TOP_1_40, abs=1e-7)
    same = cant(up, 1 / 40)
    np.testing.assert_allclose(same.y, c.y, atol=1e-15)
    np.testing.assert_allclose(same.z, c.z, atol=1e-15)
    twice = cant(cant(up, 1 / 80), 1 / 80)
    assert twice.inclination == pytest.approx(math.tan(2 * math.atan(1 / 80)))
    assert "dropped" not in c.source  # 1:40 on 1:20 flanks: nothing hidden
    with pytest.raises(ProfileError, match="folds"):
        cant(up, 1 / 10, fold="error")  # steeper than the 1:20 flank: the gauge flank overhangs
    steep = cant(up, 1 / 10)  # default: keep what is visible from above
    assert "dropped" in steep.source and np.all(np.diff(steep.y) > 0)
    assert steep.y[0] > c.y[0] and steep.y[-1] == pytest.approx(cant(up, 1 / 10, fold="trim").y[-1])
    with pytest.raises(ProfileError, match="rail"):
        cant(s1002(), 1 / 40)


def test_1520_profiles_main_dimensions():
    w = gost_loco_tyre()
    assert w.y[0] == pytest.approx(-70 * MM) and float(w.z_at(0.0)) == pytest.approx(0.0, abs=1e-12)
    assert flange_height(w) == pytest.approx(30.0 * MM, abs=1e-5 * MM)
    assert flange_thickness(w) == pytest.approx(33.0 * MM, abs=1e-4 * MM)
    assert float(w.slope_at(0.0)) == pytest.approx(1 / 20, rel=1e-9)  # 1:20 taper at the taping line
    assert float(w.slope_at(50 * MM)) == pytest.approx(1 / 7, rel=1e-6)
    assert "APPROXIMATE" in w.source and "APPROXIMATE" in (r65.__doc__ or "")
    r = r65()
    # the R15 corner arcs meet the 1:20 flanks at |y| = 37.5 mm: the head is 75 mm wide there
    assert float(r.slope_at(37.6 * MM)) == pytest.approx(-20.0, rel=1e-9)
    assert float(r.slope_at(-37.6 * MM)) == pytest.approx(20.0, rel=1e-9)
    depth = -float(r.z_at(37.5 * MM))
    assert head_width(r, depth=depth) == pytest.approx(75.0 * MM, abs=0.01 * MM)
    assert float(r.z_at(5 * MM)) == pytest.approx(-(0.3 - math.sqrt(0.3**2 - 0.005**2)), rel=1e-6)
    laid = cant(r, 1 / 20)  # 1520 mm track: 1:20 cant makes the 1:20 gauge flank vertical
    assert np.all(np.diff(laid.y) > 0) and "dropped" in laid.source
    assert laid.z[0] < -14.0 * MM  # the gauge side still reaches the 14 mm gauge-point depth


def test_load_profile_names_and_dispatch(tmp_path):
    assert set(BUILTIN_PROFILES) >= {"s1002", "uic60", "gost11018", "r65"}
    assert load_profile("S1002").kind == "wheel"
    rail = load_profile("uic60", kind="rail")
    assert not rail.canted  # by name: upright, the caller cants
    with pytest.raises(ProfileError, match="a wheel profile is expected"):
        load_profile("uic60", kind="wheel")
    with pytest.raises(ProfileError, match="built-in"):
        load_profile("no_such_profile")
    with pytest.raises(FileNotFoundError):
        load_profile(tmp_path / "missing.prw")
    f = tmp_path / "p.csv"
    f.write_text("y_mm,z_mm\n" + "".join(f"{v:.1f},{v / 20:.4f}\n" for v in range(-10, 10)))
    assert load_profile(f, kind="wheel").n == 20
    other = tmp_path / "p.txt"
    other.write_text("x")
    with pytest.raises(ProfileError, match="unknown profile file type"):
        load_profile(other)


# ---------------------------------------------------------------------------------------------
# SIMPACK reader: header handling and every error case (file + line in one line)
# ---------------------------------------------------------------------------------------------

def simpack_text(points, *, typ=1, fields=None, drop=(), point_lines=None):
    """A SIMPACK file; returns (text, {name: line number}). ``fields`` override/add spline
    fields; ``drop`` removes fields."""
    spline = {"mirror.y": "0", "mirror.z": "0", "inversion": "0", "units.len.f": "1000."}
    spline.update(fields or {})
    out = ["! test profile", "header.begin", "  version = 1", f"  type = {typ}   ! 0 rail, 1 wheel",
           "header.end", "spline.begin", "  comment = 'test ! not a comment'"]
    where = {"header.begin": 2, "type": 4, "spline.begin": 6}
    for k, v in spline.items():
        if k in drop:
            continue
        out.append(f"  {k} = {v}")
        where[k] = len(out)
    out.append("  point.begin")
    where["point.begin"] = len(out)
    for i, p in enumerate(points):
        out.append(point_lines[i] if point_lines and i in point_lines else "  " + "  ".join(repr(float(v)) for v in p))
        where[f"p{i}"] = len(out)
    out.append("  point.end")
    where["point.end"] = len(out)
    out += ["spline.end", "! end"]
    return "\n".join(out) + "\n", where


def wheel_pts(n=20):
    """Wheel points in SIMPACK order (y decreasing, field side first), z down, mm."""
    y = np.linspace(40.0, -40.0, n)
    return [(v, -v / 40.0 + (10.0 if v < -30 else 0.0)) for v in y]


def write(tmp_path, name, text):
    f = tmp_path / name
    f.write_text(text)
    return f


def expect_error(path, line, *fragments, **kw):
    with pytest.raises(ProfileError) as info:
        read_simpack(path, **kw) if path.suffix in (".prw", ".prr") else read_csv_profile(path, **kw)
    msg = str(info.value)
    assert "\n" not in msg
    assert msg.startswith(f"{path}:{line}: "), msg
    for frag in fragments:
        assert re.search(frag, msg), msg
    return msg


def test_simpack_header_fields_are_honoured(tmp_path):
    pts = wheel_pts()
    ref = read_simpack(write(tmp_path, "a.prw", simpack_text(pts)[0]))
    assert ref.kind == "wheel" and ref.n == 20 and np.all(np.diff(ref.y) > 0)
    assert ref.y[0] == pytest.approx(-0.040) and ref.z[-1] == pytest.approx(0.001)  # z_sp down -> z up
    assert ref.z[0] == pytest.approx(-0.011)  # the "flange" (z_sp = +11 mm) ends below the tread
    in_m = [(y * MM, z * MM) for y, z in pts]
    alt = read_simpack(write(tmp_path, "m.prw", simpack_text(in_m, fields={"units.len.f": "1"})[0]))
    np.testing.assert_allclose(alt.y, ref.y, atol=1e-15)
    named = simpack_text(pts, fields={"units.len": "'mm'"}, drop=("units.len.f",))[0]
    np.testing.assert_allclose(read_simpack(write(tmp_path, "n.prw", named)).z, ref.z)
    # mirror.y + inversion: the same wheel stored flange-first at +y (as the Manchester file)
    mir = [(-y, z) for y, z in pts][::-1]
    m = read_simpack(write(tmp_path, "mi.prw", simpack_text(mir, fields={"mirror.y": "1", "inversion": "1"})[0]))
    np.testing.assert_allclose(m.y, ref.y, atol=1e-15)
    np.testing.assert_allclose(m.z, ref.z, atol=1e-15)
    # mirror.z, shift, a weight column, commented-out points
    mz = read_simpack(write(tmp_path, "z.prw", simpack_text([(y, -z) for y, z in pts], fields={"mirror.z": "1"})[0]))
    np.testing.assert_allclose(mz.z, ref.z, atol=1e-15)
    sh = read_simpack(write(tmp_path, "s.prw", simpack_text(pts, fields={"shift.y": "2.5", "shift.z": "-1"})[0]))
    np.testing.assert_allclose(sh.y, ref.y + 2.5 * MM)
    np.testing.assert_allclose(sh.z, ref.z + 1.0 * MM)
    text, _ = simpack_text([(y, z, 2.0) for y, z in pts] + [(-50.0, 99.0)],
                           point_lines={20: "! -50.0  99.0   commented out"})
    wt = read_simpack(write(tmp_path, "w.prw", text))
    assert wt.n == 20 and np.all(wt.weight == 2.0)


def test_simpack_sortedness_is_checked_after_inversion(tmp_path):
    pts = wheel_pts()
    rev = pts[::-1]  # y increasing as stored: wrong for a wheel unless inverted
    ok = read_simpack(write(tmp_path, "inv.prw", simpack_text(rev, fields={"inversion": "1"})[0]))
    assert ok.n == 20
    text, w = simpack_text(rev)
    expect_error(write(tmp_path, "dir.prw", text), w["inversion"], "wrong way for a wheel", "inversion")
    assert read_simpack(write(tmp_path, "lax.prw", text), strict_order=False).n == 20


BAD_SIMPACK = {
    # name: (edit(points) -> (text, line key), fragments)
    "mirror value": (lambda p: simpack_text(p, fields={"mirror.y": "2"}), "mirror.y", ["mirror.y = 2"]),
    "type value": (lambda p: simpack_text(p, typ=5), "type", ["type = 5 unknown"]),
    "missing type": (lambda p: (simpack_text(p)[0].replace("  type = 1   ! 0 rail, 1 wheel\n", ""), 2), None,
                     ["missing field 'type'"]),
    "text value": (lambda p: simpack_text(p, fields={"inversion": "yes"}), "inversion",
                   ["field 'inversion': 'yes' is not a plain number"]),
    "bad units": (lambda p: simpack_text(p, fields={"units.len.f": "25.4"}), "units.len.f",
                  ["unexpected length unit"]),
    "unit name": (lambda p: simpack_text(p, fields={"units.len": "'inch'"}), "units.len", ["unknown length unit"]),
    "unit conflict": (lambda p: simpack_text(p, fields={"units.len": "'m'"}), "units.len", ["contradicts"]),
    "missing units": (lambda p: simpack_text(p, drop=("units.len.f",)), "spline.begin", ["missing units.len.f"]),
    "non-numeric point": (lambda p: simpack_text(p, point_lines={5: "  1.0  abc"}), "p5", ["'abc' is not a plain number"]),
    "nan point": (lambda p: simpack_text(p, point_lines={7: "  nan  1.0"}), "p7", ["NaN"]),
    "four values": (lambda p: simpack_text(p, point_lines={3: "  1 2 3 4"}), "p3", ["got 4 values"]),
    "too few": (lambda p: simpack_text(p[:9]), "point.end", ["only 9 points"]),
    "unsorted": (lambda p: simpack_text(p[:4] + [p[5], p[4]] + p[6:]), "p5", ["not sorted"]),
    "duplicate": (lambda p: simpack_text(p[:6] + [(p[5][0], 3.0)] + p[7:]), "p6", ["duplicates the y of line"]),
    "repeated field": (lambda p: (simpack_text(p)[0].replace("  mirror.z = 0\n", "  mirror.z = 0\n  mirror.z = 1\n"), 10),
                       None, ["given twice"]),
}


@pytest.mark.parametrize("case", sorted(BAD_SIMPACK))
def test_simpack_errors_name_file_and_line(tmp_path, case):
    make, key, frags = BAD_SIMPACK[case]
    text, where = make(wheel_pts())
    line = where[key] if key else where
    expect_error(write(tmp_path, "bad.prw", text), line, *frags)


def test_simpack_kind_and_structure_errors(tmp_path):
    text, w = simpack_text(wheel_pts())
    f = write(tmp_path, "wheel.prw", text)
    expect_error(f, w["type"], "a wheel profile, but a rail profile is expected", kind="rail")
    expect_error(write(tmp_path, "wheel_as_rail.prr", text), w["type"], "contradicts the extension .prr")
    lines = text.splitlines()
    expect_error(write(tmp_path, "open.prw", "\n".join(lines[:-2]) + "\n"), len(lines) - 2, "not closed")
    expect_error(write(tmp_path, "sec.prw", text.replace("spline.begin", "splines.begin")), w["spline.begin"],
                 "unknown section 'splines'")
    stray = text.replace("header.end", "header.end\n  mirror.y = 1")
    expect_error(write(tmp_path, "out.prw", stray), w["type"] + 2, "outside a header/spline section")
    with pytest.raises(FileNotFoundError):
        read_simpack(tmp_path / "nothing.prw")


# ---------------------------------------------------------------------------------------------
# CSV reader
# ---------------------------------------------------------------------------------------------

def csv_text(header="y_mm,z_mm", rows=None, meta=""):
    rows = rows if rows is not None else [(v, v / 20.0) for v in range(-10, 10)]
    return meta + header + "\n" + "".join(f"{y},{z}\n" for y, z in rows)


def test_csv_reader_units_and_order(tmp_path):
    mm = read_csv_profile(write(tmp_path, "a.csv", csv_text()), kind="rail")
    m = read_csv_profile(write(tmp_path, "b.csv", csv_text("y_m,z_m", [(v * MM, v * MM / 20) for v in range(-10, 10)])),
                         kind="rail")
    np.testing.assert_allclose(mm.y, m.y)
    assert mm.y[0] == pytest.approx(-0.010) and mm.kind == "rail"
    down = read_csv_profile(write(tmp_path, "c.csv", csv_text(rows=[(v, v / 20.0) for v in range(9, -11, -1)],
                                                              meta="# kind: wheel\n# name: cone\n")))
    assert down.kind == "wheel" and down.name == "cone" and np.all(np.diff(down.y) > 0)
    plain = read_csv_profile(write(tmp_path, "d.csv", csv_text("y,z")), units="mm", kind="wheel")
    np.testing.assert_allclose(plain.z, mm.z)


@pytest.mark.parametrize("case", ["no units", "mixed units", "conflict", "nan", "text", "few", "unsorted",
                                  "duplicate", "kind", "no kind", "columns"])
def test_csv_errors_name_file_and_line(tmp_path, case):
    rows = [(v, v / 20.0) for v in range(-10, 10)]
    kw = {"kind": "wheel"}
    if case == "no units":
        text, line, frag = csv_text("y,z"), 1, "names no units"
    elif case == "mixed units":
        text, line, frag = csv_text("y_mm,z_m"), 1, "different units"
    elif case == "conflict":
        text, line, frag, kw = csv_text("y_m,z_m"), 1, "header says m", {"kind": "wheel", "units": "mm"}
    elif case == "nan":
        rows[4] = (rows[4][0], "nan")
        text, line, frag = csv_text(rows=rows), 6, "NaN"
    elif case == "text":
        rows[2] = ("x1", 0.0)
        text, line, frag = csv_text(rows=rows), 4, "'x1' is not a plain number"
    elif case == "few":
        text, line, frag = csv_text(rows=rows[:5]), 6, "only 5 points"
    elif case == "unsorted":
        rows[3], rows[4] = rows[4], rows[3]
        text, line, frag = csv_text(rows=rows), 6, "out of order"
    elif case == "duplicate":
        rows[8] = (rows[7][0], 1.0)
        text, line, frag = csv_text(rows=rows), 10, "duplicates"
    elif case == "kind":
        text, line, frag = csv_text(meta="# kind: wheel\n"), 1, "a rail profile is expected"
        kw = {"kind": "rail"}
    elif case == "no kind":
        text, line, frag, kw = csv_text(), 1, "kind unknown", {}
    else:
        rows[5] = (1.0, "2.0,3.0")
        text, line, frag = csv_text(rows=rows), 7, "expected 2 values"
    expect_error(write(tmp_path, "bad.csv", text), line, frag, **kw)


# ---------------------------------------------------------------------------------------------
# Wear family
# ---------------------------------------------------------------------------------------------

def test_zero_wear_returns_the_base(base):
    w = worn_wheel(base)
    assert np.array_equal(w.y, base.y) and np.array_equal(w.z, base.z)
    y = jnp.linspace(-0.07, 0.06, 501)
    np.testing.assert_array_equal(np.asarray(worn_wheel_z(y, base, 0.0, 0.0)), np.asarray(base.z_at(y)))


@pytest.mark.parametrize("t_mm", [0.5, 3.0, 7.0, 10.5])
def test_flange_thinning_is_exact(base, t_mm):
    w = worn_wheel(base, t_mm * MM)
    assert flange_thickness(base) - flange_thickness(w) == pytest.approx(t_mm * MM, abs=1e-4 * MM)
    assert flange_height(w) == pytest.approx(flange_height(base), abs=1e-5 * MM)  # tip kept
    assert np.all(w.z >= base.z - 1e-15)  # material only removed
    far = (base.y < -55.5 * MM) | (base.y > -15.5 * MM)
    np.testing.assert_array_equal(w.z[far], base.z[far])  # blends into the unworn profile
    inner = (w.y > -69 * MM) & (w.y < 0)
    minima = np.nonzero((w.z[inner][1:-1] < w.z[inner][:-2]) & (w.z[inner][1:-1] < w.z[inner][2:]))[0]
    assert minima.size == 1  # still one flange tip: no fold-back of the mapping


def test_thinning_on_the_1520_tyre_and_limits(base):
    w = gost_loco_tyre()
    worn = worn_wheel(w, 10.0 * MM)
    assert flange_thickness(worn) == pytest.approx(23.0 * MM, abs=1e-4 * MM)
    with pytest.raises(ProfileError, match="condemning limit 22"):
        worn_wheel(base, 10.6 * MM)  # S1002: 32.5 -> 22 mm at most
    with pytest.raises(ProfileError, match=">= 0"):
        worn_wheel(base, 0.0, -1 * MM)


def test_tread_hollow(base):
    d = 1.5 * MM
    w = worn_wheel(base, 0.0, d)
    assert float(w.z_at(0.0)) == pytest.approx(d, rel=1e-12)  # the taping-line tread rises by d
    assert flange_height(w) == pytest.approx(28.0 * MM + d, abs=1e-5 * MM)
    out = np.abs(base.y) >= 30 * MM
    np.testing.assert_array_equal(w.z[out], base.z[out])
    assert np.all(np.diff(w.z[(base.y > -29 * MM) & (base.y < 29 * MM)]) != 0)


@pytest.fixture(scope="module")
def wear_functions(base):
    """The worn profile on 301 points, f = Σ w·z and its gradient; the gradient and the jitted
    worn_wheel_z compiled once for all the parametrisations below (not op by op)."""
    y = jnp.linspace(-0.069, 0.059, 301)
    wts = jnp.cos(40.0 * y)

    def f(tt, dd):
        return jnp.sum(wts * worn_wheel_z(y, base, tt, dd))

    grad_f = jax.jit(jax.grad(f, argnums=(0, 1)))
    jitted = jax.jit(lambda tt, dd: worn_wheel_z(y, base, tt, dd))
    return y, f, grad_f, jitted


@pytest.mark.parametrize("t, d", [(0.0, 0.0), (4.0 * MM, 1.0 * MM), (10.5 * MM, 2.0 * MM)])
def test_wear_gradients_finite_and_match_differences(base, wear_functions, t, d):
    y, f, grad_f, jitted = wear_functions
    gt, gd = grad_f(t, d)
    assert np.isfinite(gt) and np.isfinite(gd) and abs(float(gt)) > 0 and abs(float(gd)) > 0
    h = 1e-7
    lo_t, hi_t = (t, t + 2 * h) if t == 0.0 else ((t - 2 * h, t) if t >= 10.5 * MM else (t - h, t + h))
    fd_t = (f(hi_t, d) - f(lo_t, d)) / (hi_t - lo_t)
    fd_d = (f(t, d + h) - f(t, max(d - h, 0.0))) / (d + h - max(d - h, 0.0))
    assert float(gt) == pytest.approx(float(fd_t), rel=2e-3, abs=1e-6)
    assert float(gd) == pytest.approx(float(fd_d), rel=1e-6)
    np.testing.assert_allclose(np.asarray(jitted(t, d)), np.asarray(worn_wheel_z(y, base, t, d)), atol=1e-15)


def test_thickness_reference_point_moves_by_exactly_t_with_unit_derivative(base):
    y_ref = -70 * MM + flange_thickness(base)
    z_ref = float(base.z_at(y_ref))
    point = lambda t: worn_wheel_z(y_ref - t, base, t, 0.0)
    dpoint = jax.jit(jax.grad(point))  # one compiled program for the three t
    for t in (0.0, 2e-3, 9e-3):
        assert float(point(t)) == pytest.approx(z_ref, abs=1e-12)
        assert float(dpoint(t)) == pytest.approx(0.0, abs=1e-9)


def test_profile_validation_and_spline():
    with pytest.raises(ProfileError, match="strictly increasing"):
        Profile(y=[0.0, 0.0, 1.0], z=[0.0, 1.0, 2.0], kind="rail")
    with pytest.raises(ProfileError, match="kind"):
        Profile(y=[0.0, 1.0], z=[0.0, 1.0], kind="tyre")
    p = s1002()
    np.testing.assert_allclose(np.asarray(p.z_at(p.y)), p.z, atol=1e-15)
    slope = jax.grad(lambda v: p.z_at(v))(0.01)
    assert float(slope) == pytest.approx(float(p.slope_at(0.01)), rel=1e-12)
    h = 1e-7
    assert float(slope) == pytest.approx((s1002_exact_z(0.01 + h) - s1002_exact_z(0.01 - h)) / (2 * h), rel=1e-5)
