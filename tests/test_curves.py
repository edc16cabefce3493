"""Curve files for the identification code (wheelrail.io.curves): adhesion curves and time
histories — round trips, unit conversions, metadata, and every refusal with a one-line
message that names the file, the line and the column or key."""

import numpy as np
import pytest

from wheelrail.io import curves
from wheelrail.io.curves import (
    AdhesionCurve,
    CurveError,
    TimeHistory,
    load_adhesion_curve,
    load_time_history,
    write_adhesion_curve,
    write_time_history,
)

GOOD_ADHESION = """\
direction,creepage,adhesion
x,0,0
x,0.002,0.15
y,0,0
y,0.003,0.12
"""

GOOD_HISTORY = """\
# speed: 30 m/s
t_s,ws1.y_mm,ws1.psi_mrad
0,1,0.5
0.01,2,0.4
0.02,3,0.3
"""


def put(tmp_path, text, name="c.csv"):
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return p


def refused(load, path, *parts):
    """The loader raises CurveError, one line, naming the file and every part."""
    with pytest.raises(CurveError) as info:
        load(path)
    msg = str(info.value)
    assert "\n" not in msg and "\r" not in msg
    assert str(path) in msg
    for part in parts:
        assert part in msg, (part, msg)
    return msg


# --------------------------------------------------------------------------------------------
# adhesion curves
# --------------------------------------------------------------------------------------------


def test_adhesion_round_trip(tmp_path):
    rng = np.random.default_rng(0)
    n = 9
    direction = np.array(["x"] * 5 + ["y"] * 4)
    creep = rng.uniform(-0.02, 0.02, n) * np.pi
    adh = rng.uniform(-0.4, 0.4, n) / 3.0
    weight = rng.uniform(0.0, 2.0, n)
    meta = {"Origin": "twin-disc rig", "wheel_load": "113 kN", "comment": "first\nsecond"}
    p = tmp_path / "sub" / "adh.csv"
    write_adhesion_curve(p, direction, creep, adh, weight, meta)
    c = load_adhesion_curve(p)
    assert isinstance(c, AdhesionCurve)
    assert list(c.direction) == list(direction)
    np.testing.assert_allclose(c.creepage, creep, rtol=1e-10, atol=0)
    np.testing.assert_allclose(c.adhesion, adh, rtol=1e-10, atol=0)
    np.testing.assert_allclose(c.weight, weight, rtol=1e-10, atol=0)
    assert c.meta == {"origin": "twin-disc rig", "wheel_load": "113 kN", "comment": "first\nsecond"}
    assert c.source == str(p)
    assert c.directions == ("x", "y") and len(c) == n
    cy, ay, wy = c.select("y")
    np.testing.assert_allclose(cy, creep[5:], rtol=1e-10)
    np.testing.assert_allclose(ay, adh[5:], rtol=1e-10)
    np.testing.assert_allclose(wy, weight[5:], rtol=1e-10)
    with pytest.raises(ValueError):
        c.select("z")
    assert not list(tmp_path.joinpath("sub").glob(".adh.csv*"))  # no temporary left


def test_adhesion_single_direction_string_and_default_weight(tmp_path):
    p = tmp_path / "x.csv"
    write_adhesion_curve(p, "x", [0.0, 0.001, 0.004], [0.0, 0.1, 0.3])
    assert "weight" not in p.read_text()
    c = load_adhesion_curve(p)
    assert c.directions == ("x",)
    np.testing.assert_array_equal(c.weight, 1.0)
    creep, adh, w = c.select("y")
    assert creep.size == adh.size == w.size == 0


def test_adhesion_percent_and_kn(tmp_path):
    p = put(tmp_path, """\
# origin: made up
# wheel_load: 100 kN
# speed: 20 m/s
direction,creepage_percent,force_kN,weight
x,0,0,1
X,0.5,25,0
y,-1,-12,2
y,1,12,2
""")
    c = load_adhesion_curve(p)
    np.testing.assert_allclose(c.creepage, [0, 0.005, -0.01, 0.01], rtol=1e-14)
    np.testing.assert_allclose(c.adhesion, [0, 0.25, -0.12, 0.12], rtol=1e-14)
    np.testing.assert_allclose(c.weight, [1, 0, 2, 2])
    assert list(c.direction) == ["x", "x", "y", "y"]
    assert c.meta["speed"] == "20 m/s" and c.meta["origin"] == "made up"


def test_adhesion_force_in_newton_and_bare_wheel_load(tmp_path):
    p = put(tmp_path, "# wheel_load: 50000\ndirection,creepage,force_N\nx,0,0\nx,0.01,20000\n")
    np.testing.assert_allclose(load_adhesion_curve(p).adhesion, [0.0, 0.4])


def test_metadata_parsing(tmp_path):
    p = put(tmp_path, """\

# Origin: lab measurement, 2024
#   Semi_Axes: a = 6 mm, b = 4 mm
# free text without a key
# see https://example.org/data
# licence:
#
direction,creepage,adhesion
x,0,0
x,0.01,0.3
""")
    c = load_adhesion_curve(p)
    assert c.meta == {
        "origin": "lab measurement, 2024",
        "semi_axes": "a = 6 mm, b = 4 mm",
        "comment": "free text without a key\nsee https://example.org/data",
        "licence": "",
    }


def test_adhesion_missing_column(tmp_path):
    p = put(tmp_path, "direction,adhesion\nx,0\nx,0.1\n")
    refused(load_adhesion_curve, p, "line 1", "missing column 'creepage'", "direction,adhesion")
    p = put(tmp_path, "creepage,adhesion\n0,0\n0.1,0.1\n")
    refused(load_adhesion_curve, p, "missing column 'direction'")
    p = put(tmp_path, "# a: b\ndirection,creepage\nx,0\nx,0.1\n")
    refused(load_adhesion_curve, p, "line 2", "missing column 'adhesion'")


def test_adhesion_unknown_column_and_unit(tmp_path):
    p = put(tmp_path, "direction,creepage,adhesion,temperature\nx,0,0,20\nx,0.1,0.1,20\n")
    refused(load_adhesion_curve, p, "line 1", "column 'temperature'", "unknown column")
    p = put(tmp_path, "direction,creepage_permille,adhesion\nx,0,0\nx,1,0.1\n")
    refused(load_adhesion_curve, p, "column 'creepage_permille'", "unknown unit suffix")
    p = put(tmp_path, "# wheel_load: 1 kN\ndirection,creepage,force_lbf\nx,0,0\nx,0.1,1\n")
    refused(load_adhesion_curve, p, "column 'force_lbf'", "unknown unit suffix")


def test_adhesion_mixed_units(tmp_path):
    p = put(tmp_path, "direction,creepage,creepage_percent,adhesion\nx,0,0,0\nx,0.01,1,0.1\n")
    refused(load_adhesion_curve, p, "mixed units", "creepage", "creepage_percent")
    p = put(tmp_path, "# wheel_load: 1 kN\ndirection,creepage,force_kN,force_N\nx,0,0,0\n"
                      "x,0.01,1,1000\n")
    refused(load_adhesion_curve, p, "mixed units", "force_kN", "force_N")
    p = put(tmp_path, "# wheel_load: 1 kN\ndirection,creepage,adhesion,force_kN\nx,0,0,0\n"
                      "x,0.01,0.1,0.1\n")
    refused(load_adhesion_curve, p, "mixed units", "adhesion", "force_kN")


def test_adhesion_force_needs_wheel_load(tmp_path):
    p = put(tmp_path, "direction,creepage,force_kN\nx,0,0\nx,0.01,10\n")
    refused(load_adhesion_curve, p, "metadata 'wheel_load'", "force_kN")
    p = put(tmp_path, "# wheel_load: 113 mm\ndirection,creepage,force_kN\nx,0,0\nx,0.01,10\n")
    refused(load_adhesion_curve, p, "line 1", "metadata 'wheel_load'", "length")
    p = put(tmp_path, "# wheel_load: -5 kN\ndirection,creepage,force_kN\nx,0,0\nx,0.01,10\n")
    refused(load_adhesion_curve, p, "metadata 'wheel_load'", "> 0")


def test_adhesion_cell_with_unit(tmp_path):
    p = put(tmp_path, "direction,creepage,adhesion\nx,0,0\nx,0.2 %,0.1\n")
    refused(load_adhesion_curve, p, "line 3", "column 'creepage'", "units belong in the header")
    p = put(tmp_path, "direction,creepage,adhesion\nx,0,0\nx,0.01,abc\n")
    refused(load_adhesion_curve, p, "line 3", "column 'adhesion'", "not a plain number")
    p = put(tmp_path, "direction,creepage,adhesion\nx,0,0\nx,,0.1\n")
    refused(load_adhesion_curve, p, "line 3", "column 'creepage'", "missing value")


@pytest.mark.parametrize("bad", ["nan", "NaN", "inf", "-inf", "Infinity", "1e999"])
def test_adhesion_nonfinite(tmp_path, bad):
    p = put(tmp_path, f"# origin: x\n\ndirection,creepage,adhesion\nx,0,0\nx,0.01,{bad}\n")
    refused(load_adhesion_curve, p, "line 5", "column 'adhesion'")


def test_adhesion_negative_weight(tmp_path):
    p = put(tmp_path, "direction,creepage,adhesion,weight\nx,0,0,1\nx,0.01,0.1,-0.5\n")
    refused(load_adhesion_curve, p, "line 3", "column 'weight'", "negative weight")
    p = put(tmp_path, "direction,creepage,adhesion,weight\nx,0,0,0\nx,0.01,0.1,0\n")
    refused(load_adhesion_curve, p, "column 'weight'", "direction x")


def test_adhesion_creepage_range(tmp_path):
    p = put(tmp_path, "direction,creepage,adhesion\nx,0,0\nx,1.5,0.1\n")
    refused(load_adhesion_curve, p, "line 3", "column 'creepage'", "outside [-1, 1]",
            "creepage_percent")
    p = put(tmp_path, "direction,creepage_percent,adhesion\nx,0,0\nx,-150,0.1\n")
    refused(load_adhesion_curve, p, "line 3", "column 'creepage_percent'", "outside [-1, 1]")


def test_adhesion_direction_values(tmp_path):
    p = put(tmp_path, "direction,creepage,adhesion\nx,0,0\nz,0.01,0.1\n")
    refused(load_adhesion_curve, p, "line 3", "column 'direction'", "'z'")
    p = put(tmp_path, "direction,creepage,adhesion\nlongitudinal,0,0\nx,0.01,0.1\n")
    refused(load_adhesion_curve, p, "line 2", "column 'direction'")


def test_adhesion_too_few_points(tmp_path):
    p = put(tmp_path, "direction,creepage,adhesion\nx,0.01,0.1\n")
    refused(load_adhesion_curve, p, "line 2", "1 data row", "at least 2")
    p = put(tmp_path, "# a: 1\ndirection,creepage,adhesion\n")
    refused(load_adhesion_curve, p, "line 2", "0 data row")
    p = put(tmp_path, "direction,creepage,adhesion\nx,0,0\nx,0.01,0.1\ny,0.01,0.1\n")
    refused(load_adhesion_curve, p, "line 4", "direction y has only 1 point")


def test_adhesion_wrong_field_count(tmp_path):
    p = put(tmp_path, "direction,creepage,adhesion\nx,0,0\nx,0.01,0.1,7\n")
    refused(load_adhesion_curve, p, "line 3", "4 field(s)", "header has 3")
    p = put(tmp_path, "direction,creepage,adhesion\nx,0\nx,0.01,0.1\n")
    refused(load_adhesion_curve, p, "line 2", "2 field(s)")


def test_file_level_refusals(tmp_path):
    refused(load_adhesion_curve, tmp_path / "nope.csv", "file not found")
    refused(load_time_history, tmp_path / "nope.csv", "file not found")
    refused(load_adhesion_curve, put(tmp_path, ""), "empty file")
    refused(load_adhesion_curve, put(tmp_path, "\n  \n"), "empty file")
    refused(load_time_history, put(tmp_path, "# speed: 3 m/s\n"), "no header row")
    refused(load_adhesion_curve, put(tmp_path, "x,0,0\nx,0.1,0.1\n"), "line 1",
            "missing header row")
    refused(load_adhesion_curve, put(tmp_path, "direction,,adhesion\nx,0,0\n"), "line 1",
            "empty column name")
    refused(load_adhesion_curve, put(tmp_path, "direction,creepage,creepage\nx,0,0\n"),
            "line 1", "duplicate column 'creepage'")
    refused(load_adhesion_curve,
            put(tmp_path, "direction,creepage,adhesion\nx,0,0\n# late\nx,0.1,0.1\n"),
            "line 3", "before the header")
    refused(load_adhesion_curve, put(tmp_path, "# a: 1\n# A: 2\ndirection,creepage,adhesion\n"),
            "line 2", "metadata 'a'", "given twice")
    (tmp_path / "bin.csv").write_bytes(b"\xff\xfe\x00bad")
    refused(load_adhesion_curve, tmp_path / "bin.csv", "UTF-8")


def test_blank_lines_count_in_line_numbers(tmp_path):
    p = put(tmp_path, "\n# a: 1\n\ndirection,creepage,adhesion\n\nx,0,0\n\nx,0.01,nan\n")
    refused(load_adhesion_curve, p, "line 8", "column 'adhesion'", "NaN")


def test_adhesion_writer_refuses_bad_input(tmp_path):
    p = tmp_path / "w.csv"
    with pytest.raises(CurveError, match="direction"):
        write_adhesion_curve(p, ["x", "q"], [0, 0.1], [0, 0.1])
    with pytest.raises(CurveError, match="expected 2"):
        write_adhesion_curve(p, "x", [0, 0.1], [0, 0.1, 0.2])
    with pytest.raises(CurveError, match="not finite"):
        write_adhesion_curve(p, "x", [0, np.nan], [0, 0.1])
    with pytest.raises(CurveError, match="outside"):
        write_adhesion_curve(p, "x", [0, 2.0], [0, 0.1])
    with pytest.raises(CurveError, match="weight"):
        write_adhesion_curve(p, "x", [0, 0.1], [0, 0.1], weight=[1, -1])
    with pytest.raises(CurveError, match="one line"):
        write_adhesion_curve(p, "x", [0, 0.1], [0, 0.1], meta={"origin": "a\nb"})
    assert not p.exists()


# --------------------------------------------------------------------------------------------
# time histories
# --------------------------------------------------------------------------------------------


def _signals(n):
    t = np.linspace(0.0, 1.0, n) / 3.0
    sig = {
        "ws1.y": 4e-3 * np.sin(7.0 * t) + 1e-9,
        "ws1.psi": 2e-3 * np.cos(7.0 * t) / 3.0,
        "ws2.w1.N2": 4.5e4 * np.sin(3.0 * t) ** 2 / 7.0,
        "ws1.w2.Y": -1.2e4 * t,
        "ws1.w1.penetration": 1e-4 * np.sin(t),
        "bogie1.y": 1e-3 * t,
        "carbody.psi": 1e-5 * t,
    }
    return t, sig


@pytest.mark.parametrize("units", [None, {"length": "m", "angle": "rad", "force": "N",
                                          "time": "ms"}])
def test_time_history_round_trip(tmp_path, units):
    t, sig = _signals(41)
    w = {"ws1.y": np.linspace(0, 2, t.size) / 3.0}
    mask = np.ones(t.size, dtype=bool)
    mask[5:9] = False
    meta = {"vehicle": "src/wheelrail/data/vehicles/x.toml", "init": "ws1.y = 5 mm", "synthetic": "true",
            "noise": "0.1 mm", "speed": "ignored"}
    p = tmp_path / "th.csv"
    write_time_history(p, t, sig, 100.0 / 3.6, units=units, weights=w, mask=mask, meta=meta)
    th = load_time_history(p)
    assert isinstance(th, TimeHistory)
    np.testing.assert_allclose(th.t, t, rtol=1e-10, atol=1e-300)
    assert th.names == tuple(sig)
    for k, v in sig.items():
        np.testing.assert_allclose(th.signals[k], v, rtol=1e-10, atol=0)
    np.testing.assert_allclose(th.weights["ws1.y"], w["ws1.y"], rtol=1e-10)
    np.testing.assert_array_equal(th.weights["ws1.psi"], 1.0)
    np.testing.assert_array_equal(th.mask, mask)
    assert th.speed == pytest.approx(100.0 / 3.6, rel=1e-11)
    assert th.meta["vehicle"] == "src/wheelrail/data/vehicles/x.toml" and th.meta["noise"] == "0.1 mm"
    assert th.meta["init"] == "ws1.y = 5 mm" and th.meta["synthetic"] == "true"
    assert len(th) == t.size
    header = next(ln for ln in p.read_text().splitlines() if not ln.startswith("#"))
    if units is None:
        assert header.startswith("t_s,ws1.y_mm,ws1.y_weight,ws1.psi_mrad,ws2.w1.N2_kN")
        assert th.units["ws1.y"] == "mm" and th.units["t"] == "s"
    else:
        assert header.startswith("t_ms,ws1.y_m,ws1.y_weight,ws1.psi_rad,ws2.w1.N2_N")
        assert th.units["ws2.w1.N2"] == "N" and th.units["t"] == "ms"
    assert header.endswith(",mask")


def test_time_history_conversion(tmp_path):
    p = put(tmp_path, """\
# speed: 108 km/h
# vehicle: twin
t_ms,ws1.y_mm,ws1.psi_mrad,ws2.w1.N2_kN,ws2.w1.N2_weight,mask
0,1.5,-2,10,0.5,1
10,2.5,-1,20,0,0
20,3.5,0,30,1,1
""")
    th = load_time_history(p)
    np.testing.assert_allclose(th.t, [0.0, 0.01, 0.02])
    np.testing.assert_allclose(th.signals["ws1.y"], [1.5e-3, 2.5e-3, 3.5e-3])
    np.testing.assert_allclose(th.signals["ws1.psi"], [-2e-3, -1e-3, 0.0])
    np.testing.assert_allclose(th.signals["ws2.w1.N2"], [1e4, 2e4, 3e4])
    np.testing.assert_allclose(th.weights["ws2.w1.N2"], [0.5, 0, 1])
    np.testing.assert_array_equal(th.mask, [True, False, True])
    assert th.speed == pytest.approx(30.0)
    assert set(th.signals) == {"ws1.y", "ws1.psi", "ws2.w1.N2"}


def test_time_history_speed(tmp_path):
    body = "t_s,ws1.y_mm\n0,1\n1,2\n"
    refused(load_time_history, put(tmp_path, body), "metadata 'speed'", "missing")
    refused(load_time_history, put(tmp_path, "# speed: 0 m/s\n" + body), "line 1",
            "metadata 'speed'", "> 0")
    refused(load_time_history, put(tmp_path, "# speed: -3\n" + body), "metadata 'speed'", "> 0")
    refused(load_time_history, put(tmp_path, "# speed: fast\n" + body), "metadata 'speed'")
    refused(load_time_history, put(tmp_path, "# speed: 30 kN\n" + body), "metadata 'speed'",
            "force")
    assert load_time_history(put(tmp_path, "# speed: 30\n" + body)).speed == 30.0


def test_time_history_missing_columns(tmp_path):
    p = put(tmp_path, "# speed: 30 m/s\nws1.y_mm\n1\n2\n")
    refused(load_time_history, p, "line 2", "missing time column 't_s' or 't_ms'", "ws1.y_mm")
    p = put(tmp_path, "# speed: 30 m/s\nt_s,mask\n0,1\n1,1\n")
    refused(load_time_history, p, "line 2", "no signal columns")
    p = put(tmp_path, "# speed: 30 m/s\nt,ws1.y_mm\n0,1\n1,1\n")
    refused(load_time_history, p, "column 't'", "no unit suffix")
    p = put(tmp_path, "# speed: 30 m/s\nt_s,ws1.y\n0,1\n1,1\n")
    refused(load_time_history, p, "column 'ws1.y'", "no unit suffix", "ws1.y_mm")


@pytest.mark.parametrize("col, part", [
    ("ws1.z_mm", "unknown column"),
    ("ws1.w3.N2_kN", "unknown column"),
    ("ws0.y_mm", "unknown column"),
    ("speed_kmh", "unknown column"),
    ("ws1.y_cm", "unknown unit suffix '_cm'"),
    ("ws1.psi_deg", "unknown unit suffix '_deg'"),
    ("ws2.w1.N2_MN", "unknown unit suffix '_MN'"),
    ("ws1.psi_mm", "unknown unit suffix '_mm'"),
])
def test_time_history_unknown_column_or_unit(tmp_path, col, part):
    p = put(tmp_path, f"# speed: 30 m/s\nt_s,{col}\n0,1\n1,1\n")
    refused(load_time_history, p, "line 2", f"column '{col}'", part)


def test_time_history_unknown_time_unit(tmp_path):
    p = put(tmp_path, "# speed: 30 m/s\nt_min,ws1.y_mm\n0,1\n1,1\n")
    refused(load_time_history, p, "column 't_min'", "unknown unit suffix '_min'")


def test_time_history_mixed_units(tmp_path):
    p = put(tmp_path, "# speed: 30 m/s\nt_s,ws1.y_mm,ws1.y_m\n0,1,0.001\n1,1,0.001\n")
    refused(load_time_history, p, "line 2", "mixed units", "ws1.y_mm", "ws1.y_m")
    p = put(tmp_path, "# speed: 30 m/s\nt_s,t_ms,ws1.y_mm\n0,0,1\n1,1000,1\n")
    refused(load_time_history, p, "mixed units", "t_s", "t_ms")
    p = put(tmp_path, "# speed: 30 m/s\nt_s,ws1.y_mm,ws2.y_m\n0,1,0.001\n1,1,0.001\n")
    refused(load_time_history, p, "mixed units", "mixes mm and m for lengths", "ws2.y_m")
    p = put(tmp_path, "# speed: 30 m/s\nt_s,ws1.psi_rad,ws2.psi_mrad\n0,1,1\n1,1,1\n")
    refused(load_time_history, p, "mixes rad and mrad for angles")
    p = put(tmp_path, "# speed: 30 m/s\nt_s,ws1.w1.N2_kN,ws1.w2.Y_N\n0,1,1\n1,1,1\n")
    refused(load_time_history, p, "mixes kN and N for forces")
    p = put(tmp_path, "# speed: 30 m/s\nt_s,ws1.y_mm,ws1.w1.penetration_m\n0,1,1\n1,1,1\n")
    refused(load_time_history, p, "mixes mm and m for lengths")
    # one unit per dimension, different dimensions in different scales: fine
    p = put(tmp_path, "# speed: 30 m/s\nt_ms,ws1.y_m,ws1.psi_mrad,ws1.w1.N2_N\n0,1,1,1\n1,1,1,1\n")
    assert load_time_history(p).units == {"t": "ms", "ws1.y": "m", "ws1.psi": "mrad",
                                          "ws1.w1.N2": "N"}


def test_time_history_unit_suffix_case(tmp_path):
    p = put(tmp_path, "# speed: 30 m/s\nT_S,ws1.w1.N2_KN\n0,1\n1,2\n")
    refused(load_time_history, p, "column 'T_S'", "unknown column")
    p = put(tmp_path, "# speed: 30 m/s\nt_S,ws1.w1.N2_kn\n0,1\n1,2\n")
    th = load_time_history(p)
    np.testing.assert_allclose(th.signals["ws1.w1.N2"], [1e3, 2e3])
    assert th.units == {"t": "s", "ws1.w1.N2": "kN"}


def test_time_history_time_not_increasing(tmp_path):
    p = put(tmp_path, "# speed: 30 m/s\nt_s,ws1.y_mm\n0,1\n0.1,1\n0.1,1\n")
    refused(load_time_history, p, "line 5", "column 't_s'", "not strictly increasing",
            "line 4")
    p = put(tmp_path, "# speed: 30 m/s\nt_s,ws1.y_mm\n0,1\n0.2,1\n0.1,1\n")
    refused(load_time_history, p, "line 5", "not strictly increasing")


def test_time_history_cells(tmp_path):
    head = "# speed: 30 m/s\nt_s,ws1.y_mm,ws1.y_weight,mask\n0,1,1,1\n"
    refused(load_time_history, put(tmp_path, head + '0.1,"3 mm",1,1\n'), "line 4",
            "column 'ws1.y_mm'", "units belong in the header")
    refused(load_time_history, put(tmp_path, head + "0.1,nan,1,1\n"), "line 4",
            "column 'ws1.y_mm'", "NaN", "mask")
    refused(load_time_history, put(tmp_path, head + "inf,1,1,1\n"), "line 4", "column 't_s'")
    refused(load_time_history, put(tmp_path, head + "0.1,1,-1,1\n"), "line 4",
            "column 'ws1.y_weight'", "negative weight")
    refused(load_time_history, put(tmp_path, head + "0.1,1,1,2\n"), "line 4", "column 'mask'")
    refused(load_time_history, put(tmp_path, head + "0.1,1,1\n"), "line 4", "3 field(s)",
            "header has 4")
    refused(load_time_history, put(tmp_path, "# speed: 30 m/s\nt_s,ws1.y_mm,mask\n0,1,0\n1,1,0\n"),
            "column 'mask'", "every sample")


def test_time_history_weight_without_signal(tmp_path):
    p = put(tmp_path, "# speed: 30 m/s\nt_s,ws1.y_mm,ws2.y_weight\n0,1,1\n1,1,1\n")
    refused(load_time_history, p, "line 2", "column 'ws2.y_weight'", "does not give")


def test_time_history_too_few_points(tmp_path):
    p = put(tmp_path, "# speed: 30 m/s\nt_s,ws1.y_mm\n0,1\n")
    refused(load_time_history, p, "line 3", "1 data row", "at least 2")


def test_time_history_writer_refuses_bad_input(tmp_path):
    p = tmp_path / "w.csv"
    t = np.array([0.0, 0.1, 0.2])
    y = {"ws1.y": np.zeros(3)}
    with pytest.raises(CurveError, match="mixed units"):
        write_time_history(p, t, {"ws1.y": t, "ws2.y": t}, 30.0, units={"ws1.y": "m"})
    with pytest.raises(CurveError, match="not a signal name"):
        write_time_history(p, t, {"ws1.vy": t}, 30.0)
    with pytest.raises(CurveError, match="speed"):
        write_time_history(p, t, y, 0.0)
    with pytest.raises(CurveError, match="strictly increasing"):
        write_time_history(p, t[::-1], y, 30.0)
    with pytest.raises(CurveError, match="not a unit"):
        write_time_history(p, t, y, 30.0, units={"length": "cm"})
    with pytest.raises(CurveError, match="expected 3"):
        write_time_history(p, t, {"ws1.y": [1.0, 2.0]}, 30.0)
    with pytest.raises(CurveError, match="mask"):
        write_time_history(p, t, y, 30.0, mask=[1, 0])
    with pytest.raises(CurveError, match="weights"):
        write_time_history(p, t, y, 30.0, weights={"ws2.y": [1, 1, 1]})
    assert not p.exists()
    write_time_history(p, t, {"ws1.y": t, "ws2.y": t}, 30.0, units={"ws1.y": "m", "ws2.y": "m"})
    assert load_time_history(p).units["ws2.y"] == "m"


def test_writer_is_atomic(tmp_path, monkeypatch):
    p = tmp_path / "keep.csv"
    write_adhesion_curve(p, "x", [0.0, 0.1], [0.0, 0.2])
    before = p.read_text()
    calls = []

    def fmt(v):  # fails half-way through the rows
        calls.append(v)
        if len(calls) > 3:
            raise RuntimeError("disk full")
        return f"{v:.12g}"

    monkeypatch.setattr(curves, "_fmt", fmt)
    with pytest.raises(RuntimeError, match="disk full"):
        write_adhesion_curve(p, "y", [0.0, 0.1, 0.2], [0.0, 0.2, 0.3])
    with pytest.raises(RuntimeError, match="disk full"):
        write_time_history(tmp_path / "new.csv", [0.0, 1.0], {"ws1.y": [0.0, 1.0]}, 30.0)
    assert p.read_text() == before
    assert sorted(x.name for x in tmp_path.iterdir()) == ["keep.csv"]
