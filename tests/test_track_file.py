"""The track-file reader (``wheelrail.io.track_file``, ``docs/track_format.md``): the examples in
``src/wheelrail/data/track/`` load and give the geometry they describe; every faulty input gives a one-line
:class:`TrackFileError` naming the section, the element and the key; the curve summary (cant
deficiency); and ``wheelrail simulate --track`` (CSV column ``s``, the printed cant
deficiency, exit status 2 and nothing written for a bad track file or a run past the end)."""

from __future__ import annotations

import copy
import csv
import math
import tomllib
from pathlib import Path

import numpy as np
import pytest

import wheelrail  # noqa: F401  (x64)
from wheelrail.io.irregularity_file import load_irregularity
from wheelrail.track.irregularity import generate_irregularity
from wheelrail.track.layout import GRAVITY, balance_speed, cant_deficiency
from wheelrail.io.track_file import (
    TrackFileError,
    format_summary,
    load_track,
    track_from_dict,
    track_summary,
)

TRACKS = Path(__file__).parents[1] / "src" / "wheelrail" / "data" / "track"
EXAMPLES = ("curve_600m", "straight_irregular", "turnout_1_11")
CURVE_DOC = tomllib.loads((TRACKS / "curve_600m.toml").read_text(encoding="utf-8"))
TURNOUT_DOC = tomllib.loads((TRACKS / "turnout_1_11.toml").read_text(encoding="utf-8"))
IRR_DOC = tomllib.loads((TRACKS / "straight_irregular.toml").read_text(encoding="utf-8"))


def expect_error(doc: dict, *fragments: str, base_dir=TRACKS) -> str:
    """track_from_dict(doc) must raise a one-line TrackFileError containing every fragment."""
    with pytest.raises(TrackFileError) as info:
        track_from_dict(doc, base_dir=base_dir)
    msg = str(info.value)
    assert "\n" not in msg, msg
    for frag in fragments:
        assert frag in msg, f"{frag!r} not in {msg!r}"
    return msg


# ------------------------------------------------------------------------------ examples

@pytest.mark.parametrize("name", EXAMPLES)
def test_examples_load(name):
    trk = load_track(TRACKS / f"{name}.toml")
    assert np.all(np.diff(np.asarray(trk.s_k)) > 0)


def test_curve_600m_geometry():
    trk = load_track(TRACKS / "curve_600m.toml")
    np.testing.assert_allclose(np.asarray(trk.s_k), [0, 100, 160, 560, 620, 720])
    assert float(trk.s_rail) == 1.6  # 1520 mm gauge
    assert trk.irregularity is None and trk.turnout is None
    s = np.array([50.0, 100.0, 130.0, 160.0, 300.0, 560.0, 590.0, 620.0, 700.0])
    k = 1 / 600.0
    np.testing.assert_allclose(np.asarray(trk.curvature(s)),
                               [0, 0, k / 2, k, k, k, k / 2, 0, 0], atol=1e-15)
    np.testing.assert_allclose(np.asarray(trk.cant(s)),
                               [0, 0, 0.05, 0.1, 0.1, 0.1, 0.05, 0, 0], atol=1e-15)
    # left-hand: the cant angle leans towards +y
    assert float(trk.cant_angle(300.0)) == pytest.approx(math.asin(0.1 / 1.6), rel=1e-12)
    # total turning: the curve plus half of each spiral
    assert float(trk.heading(720.0)) == pytest.approx((400 + 60) / 600.0, rel=1e-12)


def test_direction_right_gives_negative_curvature():
    doc = copy.deepcopy(CURVE_DOC)
    doc["element"][2]["direction"] = "right"
    trk = track_from_dict(doc)
    assert float(trk.curvature(300.0)) == pytest.approx(-1 / 600.0)
    assert float(trk.cant(300.0)) == pytest.approx(0.1)  # cant is >= 0 on either side
    assert float(trk.cant_angle(300.0)) == pytest.approx(-math.asin(0.1 / 1.6), rel=1e-12)
    assert float(trk.curvature(130.0)) == pytest.approx(-1 / 1200.0)


def test_straight_irregular():
    trk = load_track(TRACKS / "straight_irregular.toml")
    assert float(trk.s_rail) == 1.5  # 1435 mm gauge
    np.testing.assert_allclose(np.asarray(trk.s_k), [-50.0, 550.0])
    ref = load_irregularity(TRACKS / "alignment_example.csv")
    s = np.linspace(-30.0, 530.0, 57)
    np.testing.assert_array_equal(np.asarray(trk.irregularity.offset(s)),
                                  np.asarray(ref.offset(s)))
    assert float(trk.curvature(100.0)) == 0.0


def test_turnout_example():
    trk = load_track(TRACKS / "turnout_1_11.toml")
    to = trk.turnout
    assert to.name == "1/11-R65" and to.side == -1  # right rail: the outer rail of a left curve
    assert to.start == pytest.approx(300.0) and to.end == pytest.approx(308.3)
    assert float(trk.curvature(300.0)) > 0  # inside the left-hand curve
    assert float(trk.cant(304.0)) == pytest.approx(0.1)


def test_units_and_explicit_values():
    doc = {
        "name": "t",
        "track": {"s_rail": "1.55 m", "start": "1 km"},
        "element": [
            {"kind": "straight", "length": 50.0, "start": "1000 m"},
            {"kind": "spiral", "length": "0.04 km", "start": "1050 m"},
            {"kind": "curve", "length": "200 m", "radius": "0.9 km", "cant": "6 cm",
             "direction": "left"},
        ],
        "turnout": {"standard": "1/9-R65", "tip": "1100 m", "side": "left", "tau1": "5 mm",
                    "blade_angle": "60 deg"},
    }
    trk = track_from_dict(doc)
    assert float(trk.s_rail) == pytest.approx(1.55)
    np.testing.assert_allclose(np.asarray(trk.s_k), [1000, 1050, 1090, 1290])
    assert float(trk.curvature(1200.0)) == pytest.approx(1 / 900.0)
    assert float(trk.cant(1070.0)) == pytest.approx(0.03)
    assert trk.turnout.side == 1
    assert float(trk.turnout.tau1) == pytest.approx(0.005)
    assert float(trk.turnout.blade_angle) == pytest.approx(math.radians(60))
    # a start on the first element alone sets the track start
    doc2 = copy.deepcopy(doc)
    del doc2["track"]["start"]
    assert float(track_from_dict(doc2).s_k[0]) == 1000.0


def test_spectrum_irregularity_matches_generator():
    doc = copy.deepcopy(CURVE_DOC)
    doc["irregularity"] = {"spectrum": "fra4", "seed": 7, "length": "300 m", "start": "10 m",
                           "ds": "0.5 m", "scale": 0.5}
    trk = track_from_dict(doc)
    ref = generate_irregularity("FRA4", 300.0, 7, 0.5, (3.0, 150.0), start=10.0, scale=0.5)
    s = np.linspace(0.0, 330.0, 67)
    np.testing.assert_array_equal(np.asarray(trk.irregularity.offset(s)),
                                  np.asarray(ref.offset(s)))
    assert trk.irregularity.s_range == (10.0, 310.0)


# ------------------------------------------------------------------------------ refusals

def _set(section, key, value, index=None):
    def edit(doc):
        target = doc[section] if index is None else doc[section][index]
        target[key] = value
    return edit


def _drop(section, key, index=None):
    def edit(doc):
        target = doc[section] if index is None else doc[section][index]
        del target[key]
    return edit


def _irr(**kv):
    def edit(doc):
        doc["irregularity"] = dict(kv)
    return edit


def _turn(**kv):
    def edit(doc):
        doc["turnout"] = {"standard": "1/11-R65", "tip": "300 m", "side": "right", **kv}
    return edit


def _insert_spiral(index):
    def edit(doc):
        doc["element"].insert(index, {"kind": "spiral", "length": "10 m"})
    return edit


REFUSALS = {
    "unknown top": (lambda d: d.update(colour="red"), ["colour", "unknown"]),
    "no track": (lambda d: d.pop("track"), ["[track]", "missing"]),
    "track unknown key": (_set("track", "gage", "1520 mm"), ["[track] gage", "unknown key"]),
    "gauge missing": (_drop("track", "gauge"), ["[track] gauge", "missing"]),
    "gauge unknown": (_set("track", "gauge", "1000 mm"), ["[track] gauge", "s_rail"]),
    "gauge wrong unit": (_set("track", "gauge", "1520 kg"), ["[track] gauge", "mass"]),
    "s_rail below gauge": (_set("track", "s_rail", "1.4 m"), ["[track] s_rail", "gauge"]),
    "start nan": (_set("track", "start", math.nan), ["[track] start", "finite"]),
    "start inf": (_set("track", "start", "inf m"), ["[track] start", "finite"]),
    "no elements": (lambda d: d.pop("element"), ["[[element]]", "missing"]),
    "element table": (lambda d: d.update(element={"kind": "straight", "length": 5}),
                      ["[[element]]", "double brackets"]),
    "kind missing": (_drop("element", "kind", 0), ["[element 1] kind", "missing"]),
    "kind unknown": (_set("element", "kind", "clothoid", 1), ["[element 2] kind", "clothoid"]),
    "element unknown key": (_set("element", "colour", "red", 0),
                            ["[element 1] colour", "unknown key"]),
    "radius on straight": (_set("element", "radius", "600 m", 0),
                           ["[element 1] radius", "not used by a straight"]),
    "cant on spiral": (_set("element", "cant", "10 mm", 1),
                       ["[element 2] cant", "not used by a spiral"]),
    "length missing": (_drop("element", "length", 4), ["[element 5] length", "missing"]),
    "length zero": (_set("element", "length", "0 m", 0), ["[element 1] length", "> 0"]),
    "length negative": (_set("element", "length", -5.0, 0), ["[element 1] length", "> 0"]),
    "length unit": (_set("element", "length", "100 s", 0), ["[element 1] length", "time"]),
    "length no unit": (_set("element", "length", "100", 0), ["[element 1] length", "no unit"]),
    "length bool": (_set("element", "length", True, 0), ["[element 1] length", "number"]),
    "length nan": (_set("element", "length", "nan m", 0), ["[element 1] length", "finite"]),
    "radius missing": (_drop("element", "radius", 2), ["[element 3] radius", "missing"]),
    "radius negative": (_set("element", "radius", "-600 m", 2),
                        ["[element 3] radius", "> 0", "direction"]),
    "radius zero": (_set("element", "radius", 0, 2), ["[element 3] radius", "> 0"]),
    "radius inf": (_set("element", "radius", math.inf, 2), ["[element 3] radius", "finite"]),
    "radius tiny": (_set("element", "radius", "600 mm", 2), ["[element 3] radius", "smallest"]),
    "cant negative": (_set("element", "cant", "-10 mm", 2), ["[element 3] cant", ">= 0"]),
    "cant too large": (_set("element", "cant", "1.6 m", 2), ["[element 3] cant", "s_rail"]),
    "cant wrong unit": (_set("element", "cant", "100 deg", 2), ["[element 3] cant", "angle"]),
    "direction missing": (_drop("element", "direction", 2), ["[element 3] direction", "missing"]),
    "direction unknown": (_set("element", "direction", "up", 2),
                          ["[element 3] direction", "left, right"]),
    "spiral between spirals": (lambda d: d.update(element=[
        {"kind": "curve", "length": 10, "radius": 600, "direction": "left"},
        *({"kind": "spiral", "length": 10} for _ in range(3)),
        {"kind": "curve", "length": 10, "radius": 600, "direction": "right"}]),
        ["[element 3] kind", "between two spirals"]),
    "spiral next to spiral and straight": (_insert_spiral(2), [
        "[element 2] kind", "element 3 (spiral)", "nothing to ramp"]),
    "spiral between straights": (lambda d: d.update(element=[
        {"kind": "straight", "length": 10}, {"kind": "spiral", "length": 10},
        {"kind": "straight", "length": 10}]), ["[element 2] kind", "nothing to ramp"]),
    "overlap": (_set("element", "start", "150 m", 2),
                ["[element 3] start", "overlaps element 2", "160 m"]),
    "gap": (_set("element", "start", "165 m", 2), ["[element 3] start", "gap of 5 m"]),
    "first start differs": (_set("element", "start", "5 m", 0),
                            ["[element 1] start", "[track] start"]),
    "irregularity neither": (_irr(scale=1.0), ["[irregularity] file", "either"]),
    "irregularity both": (_irr(file="alignment_example.csv", spectrum="FRA5"),
                          ["[irregularity] file", "not both"]),
    "irregularity unknown key": (_irr(file="alignment_example.csv", colour=1),
                                 ["[irregularity] colour", "unknown key"]),
    "irregularity seed with file": (_irr(file="alignment_example.csv", seed=1),
                                    ["[irregularity] seed", "not used with file"]),
    "irregularity missing file": (_irr(file="nosuch.csv"),
                                  ["[irregularity] file", "nosuch.csv", "not found"]),
    "irregularity scale negative": (_irr(file="alignment_example.csv", scale=-1),
                                    ["[irregularity] scale", ">= 0"]),
    "irregularity taper unit": (_irr(file="alignment_example.csv", taper="20 kg"),
                                ["[irregularity] taper", "mass"]),
    "spectrum unknown": (_irr(spectrum="FRA7", seed=1, length="100 m"),
                         ["[irregularity] spectrum", "FRA7", "known"]),
    "spectrum seed missing": (_irr(spectrum="FRA5", length="100 m"),
                              ["[irregularity] seed", "missing"]),
    "spectrum seed float": (_irr(spectrum="FRA5", seed=1.5, length="100 m"),
                            ["[irregularity] seed", "whole number"]),
    "spectrum length missing": (_irr(spectrum="FRA5", seed=1), ["[irregularity] length",
                                                                "missing"]),
    "spectrum too few samples": (_irr(spectrum="FRA5", seed=1, length="0.5 m"),
                                 ["[irregularity] length", "at least 4"]),
    "spectrum ds coarse": (_irr(spectrum="FRA5", seed=1, length="100 m", ds="2 m"),
                           ["[irregularity] ds", "Nyquist"]),
    "spectrum wavelengths": (_irr(spectrum="FRA5", seed=1, length="100 m",
                                  wavelength_min="50 m", wavelength_max="20 m"),
                             ["[irregularity] wavelength_max", "exceed"]),
    "irregularity off track": (_irr(spectrum="FRA5", seed=1, length="100 m", start="5 km"),
                               ["[irregularity] start", "outside the track"]),
    "turnout standard missing": (lambda d: d.update(turnout={"tip": "300 m", "side": "right"}),
                                 ["[turnout] standard", "missing"]),
    "turnout standard unknown": (_turn(standard="1/18-R50"),
                                 ["[turnout] standard", "1/18-R50", "known"]),
    "turnout side": (_turn(side="outer"), ["[turnout] side", "left, right"]),
    "turnout tip missing": (lambda d: d.update(turnout={"standard": "1/11-R65",
                                                        "side": "right"}),
                            ["[turnout] tip", "missing"]),
    "turnout unknown key": (_turn(colour="red"), ["[turnout] colour", "unknown key"]),
    "turnout override unit": (_turn(tau1="6 kg"), ["[turnout] tau1", "mass"]),
    "turnout override negative": (_turn(blade_length="-8 m"), ["[turnout] blade_length", "> 0"]),
    "turnout transition": (_turn(transition="9 m"), ["[turnout] transition", "blade_length"]),
    "turnout before start": (_turn(tip="-5 m"), ["[turnout] tip", "before the start"]),
    "turnout past end": (_turn(tip="715 m"), ["[turnout] tip", "past the end", "720 m"]),
    "turnout longer than track": (lambda d: (d.update(element=[
        {"kind": "straight", "length": "5 m"}]), _turn(tip="0 m")(d)),
        ["[turnout] blade_length", "longer than the track"]),
}


@pytest.mark.parametrize("case", list(REFUSALS))
def test_refusals(case):
    edit, fragments = REFUSALS[case]
    doc = copy.deepcopy(CURVE_DOC)
    edit(doc)
    expect_error(doc, *fragments)


def _csv(path: Path, rows) -> Path:
    path.write_text("s_m,y_mm\n" + "".join(f"{s},{y}\n" for s, y in rows), encoding="utf-8")
    return path


def test_irregularity_file_decreasing_s(tmp_path):
    _csv(tmp_path / "bad.csv", [(0, 0), (1, 1), (3, 0), (2, 1), (4, 0)])
    doc = copy.deepcopy(IRR_DOC)
    doc["irregularity"] = {"file": "bad.csv"}
    expect_error(doc, "[irregularity] file", "bad.csv", "line 5", "s_m", "increasing",
                 base_dir=tmp_path)


def test_irregularity_file_too_short(tmp_path):
    _csv(tmp_path / "short.csv", [(0, 0), (1, 1), (2, 0)])
    doc = copy.deepcopy(IRR_DOC)
    doc["irregularity"] = {"file": "short.csv"}
    expect_error(doc, "[irregularity] file", "short.csv", "at least 4", base_dir=tmp_path)


def test_load_track_file_errors(tmp_path):
    with pytest.raises(TrackFileError, match="cannot read"):
        load_track(tmp_path / "nosuch.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[track\ngauge = 1\n", encoding="utf-8")
    with pytest.raises(TrackFileError) as info:
        load_track(bad)
    assert "not valid TOML" in str(info.value) and "\n" not in str(info.value)
    text = (TRACKS / "curve_600m.toml").read_text(encoding="utf-8")
    bad.write_text(text.replace('radius = "600 m"', 'radius = "-600 m"'), encoding="utf-8")
    with pytest.raises(TrackFileError) as info:
        load_track(bad)
    assert str(info.value).startswith("bad.toml: [element 3] radius: must be > 0")


# ------------------------------------------------------------------------------ summary

def test_track_summary():
    trk = load_track(TRACKS / "curve_600m.toml")
    (c,) = track_summary(trk, 20.0)
    assert (c["curve"], c["element"], c["direction"]) == (1, 3, "left")
    assert (c["s_start_m"], c["s_end_m"]) == (160.0, 560.0)
    assert c["radius_m"] == pytest.approx(600.0) and c["cant_mm"] == pytest.approx(100.0)
    hd = 1.6 * 20.0 ** 2 / (GRAVITY * 600.0) - 0.100
    assert c["cant_deficiency_mm"] == pytest.approx(hd * 1e3, rel=1e-12)
    assert c["cant_deficiency_mm"] == pytest.approx(8.73, abs=0.01)
    assert c["cant_deficiency_mm"] == pytest.approx(cant_deficiency(20.0, 600.0, 0.1, 1.6) * 1e3)
    assert c["uncompensated_acceleration_m_s2"] == pytest.approx(GRAVITY * hd / 1.6, rel=1e-12)
    # the same a_nc as the equations of motion see in the curve
    assert c["uncompensated_acceleration_m_s2"] == pytest.approx(
        float(trk.uncompensated_acceleration(300.0, 20.0)), rel=1e-12)
    assert c["balance_speed_m_s"] == pytest.approx(balance_speed(600.0, 0.1, 1.6))
    assert track_summary(trk, c["balance_speed_m_s"])[0]["cant_deficiency_mm"] == pytest.approx(
        0.0, abs=1e-9)
    (line,) = format_summary([c])
    assert "R 600 m left, cant 100 mm, cant deficiency 8.7 mm at 20 m/s" in line
    # below the balance speed: negative deficiency, reported as cant excess
    (slow,) = format_summary(track_summary(trk, 10.0))
    assert "cant excess" in slow
    assert track_summary(load_track(TRACKS / "straight_irregular.toml"), 20.0) == []


# ------------------------------------------------------------------------------ CLI

from helpers import run_cli  # noqa: E402  (in-process wheelrail.cli.main, see tests/helpers.py)


def assert_one_line_error(proc, *fragments):
    assert proc.returncode == 2, (proc.returncode, proc.stderr, proc.stdout)
    assert "Traceback" not in proc.stderr
    lines = proc.stderr.splitlines()
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith("wheelrail: error: "), lines[0]
    for frag in fragments:
        assert frag in lines[0], f"{frag!r} not in {lines[0]!r}"


@pytest.fixture(scope="module")
def curve_run(tmp_path_factory):
    cwd = tmp_path_factory.mktemp("simulate_track")
    proc = run_cli(cwd, "simulate", "wheelset_elastic", "--speed", "20", "--t-end", "0.5",
                   "--track", str(TRACKS / "curve_600m.toml"), "--s0", "200",
                   "--n-save", "51", "--out", "run.csv")
    return cwd, proc


def test_cli_simulate_track(curve_run):
    cwd, proc = curve_run
    assert proc.returncode == 0, proc.stderr
    assert "cant deficiency 8.7 mm at 20 m/s" in proc.stdout
    assert "R 600 m left, cant 100 mm" in proc.stdout
    with open(cwd / "run.csv", newline="") as fh:
        rows = list(csv.reader(fh))
    header, data = rows[0], np.array(rows[1:], dtype=float)
    assert header[:2] == ["t", "s"]
    assert data.shape == (51, len(header)) and np.all(np.isfinite(data))
    np.testing.assert_allclose(data[:, 1], 200.0 + 20.0 * data[:, 0], rtol=1e-9)
    # in the curve the wheelset runs outwards (towards -y in a left-hand curve)
    y = data[:, header.index("ws1.y")]
    assert y[-1] < 0


def test_cli_bad_track_file(tmp_path):
    text = (TRACKS / "curve_600m.toml").read_text(encoding="utf-8")
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace('cant = "100 mm"', 'cant = "-100 mm"'), encoding="utf-8")
    proc = run_cli(tmp_path, "simulate", "wheelset_elastic", "--speed", "20", "--t-end", "0.1",
                   "--track", str(bad), "--out", "run.csv", "--plot", "run.png")
    assert_one_line_error(proc, "bad.toml", "[element 3] cant", ">= 0")
    assert not (tmp_path / "run.csv").exists() and not (tmp_path / "run.png").exists()


def test_cli_refuses_run_past_track_end(tmp_path):
    proc = run_cli(tmp_path, "simulate", "wheelset_elastic", "--speed", "20", "--t-end", "1",
                   "--track", str(TRACKS / "curve_600m.toml"), "--s0", "710", "--out", "run.csv")
    assert_one_line_error(proc, "--t-end", "past the end of the track at 720 m", "0.5 s")
    assert not (tmp_path / "run.csv").exists()
