"""A corpus of bad and implausible inputs (issue 16): every case is refused with exit status 2
and exactly one line on stderr that names the field or option (no traceback, nothing written
in the output folder), or, for the merely unusual, accepted with one line
``wheelrail: warning: …`` naming the field.

Every refusal happens before anything is compiled or simulated (argument and file checks,
docs/input_checks.md), so the whole file runs in a few seconds. The CLI runs in-process
(``tests/helpers.run_cli``); the readers are called directly where a command would go on to
compute after the warning."""

from __future__ import annotations

import re
import tomllib
import warnings
from pathlib import Path

import numpy as np
import pytest
from helpers import run_cli

DATA = Path(__file__).resolve().parents[1] / "src" / "wheelrail" / "data"
LOCO_TEXT = (DATA / "vehicles" / "loco_2te116_worn.toml").read_text(encoding="utf-8")
TRACK_TEXT = (DATA / "track" / "curve_600m.toml").read_text(encoding="utf-8")
ERROR = re.compile(r"^wheelrail[\w -]*: error: \S")
WARNING = "wheelrail: warning: "


# ------------------------------------------------------------------------------ input files

def _loco(old: str, new: str) -> str:
    assert old in LOCO_TEXT, old
    return LOCO_TEXT.replace(old, new, 1)


def _profile_csv(profile, scale=1e3, kind=None, header="y_mm,z_mm") -> str:
    y, z = np.asarray(profile.y)[::20], np.asarray(profile.z)[::20]
    head = f"# kind: {kind}\n" if kind else ""
    return head + header + "\n" + "".join(f"{a * scale:.6g},{b * scale:.6g}\n" for a, b in zip(y, z))


def _delta_r(rows) -> str:
    return "y_mm,delta_r_mm\n" + "".join(f"{y:g},{d:g}\n" for y, d in rows)


DR_OK = [(y, 0.3 * y) for y in np.linspace(-8, 8, 17)]

#: adhesion curve: braking written with negative creepage but positive adhesion
ADH_SIGNS = "direction,creepage,adhesion\n" + "".join(
    f"x,{-c:g},{0.3 * (1 - np.exp(-c / 0.003)):.6f}\n" for c in np.linspace(0.0005, 0.02, 12))
ADH_ZERO = "direction,creepage,adhesion\n" + "x,0,0.1\n" * 12


def _fit_cfg(curve: str) -> str:
    return f'[fit]\nvehicle = "loco_2te116_worn"\n\n[quasi_static]\ncurves = ["{curve}"]\n'


def _sweep_cfg(extra: str, grid: str = 'speed = [20, 30]') -> str:
    return (f'[sweep]\nvehicle = "loco_2te116_worn"\nt_end = "2 s"\n{extra}\n'
            f'[sweep.grid]\n{grid}\n')


def _files():
    from wheelrail.profiles.profile import s1002, uic60

    w, r = s1002(), uic60()
    return {
        "clear10.toml": _loco('flange_clearance = "10 mm"', "flange_clearance = 10"),
        "clear60.toml": _loco('flange_clearance = "10 mm"', 'flange_clearance = "60 mm"'),
        "clearinf.toml": _loco('flange_clearance = "10 mm"', "flange_clearance = inf"),
        "con1e6.toml": _loco("conicity = 0.19", "conicity = 1e6"),
        "con15.toml": _loco("conicity = 0.19", "conicity = 1.5"),
        "connan.toml": _loco("conicity = 0.19", "conicity = nan"),
        "r0.toml": _loco('r0 = "525 mm"', "r0 = 525"),
        "base.toml": _loco('half_contact_base = "790 mm"', "half_contact_base = 790"),
        "axle.toml": _loco('axle_load = "226 kN"', "axle_load = 226"),
        "wsmass.toml": _loco('mass = "3800 kg"', 'mass = "3800 t"'),
        "bogies_same.toml": _loco('bogie_x = ["4.3 m", "-4.3 m"]', 'bogie_x = ["4.3 m", "4.3 m"]'),
        "bogies_close.toml": _loco('bogie_x = ["4.3 m", "-4.3 m"]', 'bogie_x = ["0.2 m", "-0.2 m"]'),
        "ws_same.toml": _loco('wheelset_x = ["1.85 m", "0 m", "-1.85 m"]',
                              'wheelset_x = ["1.85 m", "1.85 m", "-1.85 m"]'),
        "ws_far.toml": _loco('wheelset_x = ["1.85 m", "0 m", "-1.85 m"]',
                             "wheelset_x = [1850, 0, -1850]"),
        "cant300.toml": TRACK_TEXT.replace('cant = "100 mm"', 'cant = "300 mm"', 1),
        "cantnan.toml": TRACK_TEXT.replace('cant = "100 mm"', "cant = nan", 1),
        "rail_marked.csv": _profile_csv(r, kind="rail"),
        "rail_plain.csv": _profile_csv(r),
        "wheel_plain.csv": _profile_csv(w),
        "wheel_1e9.csv": _profile_csv(w, scale=1e12, kind="wheel"),
        "wheel_mm_as_m.csv": _profile_csv(w, kind="wheel", header="y_m,z_m"),
        "dr_1e12.csv": _delta_r([(y, 1e12 if i == 9 else d) for i, (y, d) in enumerate(DR_OK)]),
        "dr_y_um.csv": _delta_r([(y * 1e3, d) for y, d in DR_OK]),
        "dr_60.csv": _delta_r([(y, 7.5 * y) for y, _ in DR_OK]),
        "adh_signs.csv": ADH_SIGNS,
        "adh_zero.csv": ADH_ZERO,
        "fit_signs.toml": _fit_cfg("adh_signs.csv"),
        "fit_zero.toml": _fit_cfg("adh_zero.csv"),
        "sweep_speed.toml": _sweep_cfg("", "speed = [36, 72, 1e9]"),
        "sweep_conicity.toml": _sweep_cfg("", 'speed = [20]\n"geometry.conicity" = [0.1, 1e6]'),
        "sweep_clearance.toml": _sweep_cfg("", 'speed = [20]\n"geometry.flange_clearance" = [10]'),
        "sweep_range.toml": _sweep_cfg("", 'speed = { from = "10 m/s", to = "2000 km/h", n = 4 }'),
        "sweep_init.toml": _sweep_cfg("[sweep.init]\n\"ws1.y\" = 8\n"),
        "sweep_kick.toml": _sweep_cfg('kick = "8 m"'),
        "sweep_kmh.toml": _sweep_cfg("", "speed = [36, 72, 108]"),
    }


@pytest.fixture(scope="module")
def inputs(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("inputs")
    for name, text in _files().items():
        (folder / name).write_text(text, encoding="utf-8")
    return folder


# ------------------------------------------------------------------------------ the corpus

SIM = ("simulate", "wheelset_free", "--t-end", "0.1", "--out", "run.csv")
SIM20 = (*SIM, "--speed", "20")


def _sim_vehicle(name):
    return ("simulate", "{in}/" + name, "--speed", "20", "--t-end", "0.1", "--out", "run.csv")


PAIR = ("profiles", "s1002", "uic60")

#: id -> (arguments, fragments of the one stderr line); "{in}" is the inputs folder
REFUSED = {
    # speeds and durations on the command line (units as in the files, bare numbers SI)
    "speed-1e9": ((*SIM, "--speed", "1e9"), ["--speed", "plausible"]),
    "speed-0": ((*SIM, "--speed", "0"), ["--speed", "> 0"]),
    "speed-negative": ((*SIM, "--speed", "-5"), ["--speed", "> 0"]),
    "speed-nan": ((*SIM, "--speed", "nan"), ["--speed", "finite"]),
    "speed-inf": ((*SIM, "--speed", "inf"), ["--speed", "finite"]),
    "speed-wrong-unit": ((*SIM, "--speed", "30 kg"), ["--speed", "mass"]),
    "speed-unknown-unit": ((*SIM, "--speed", "108 kmh"), ["--speed", "unknown unit"]),
    "speed-200-bare": ((*SIM, "--speed", "200"), ["--speed", "did you mean 200 km/h?"]),
    "speed-600-kmh": ((*SIM, "--speed", "600 km/h"), ["--speed", "plausible"]),
    "t-end-1e6": ((*SIM[:2], "--speed", "20", "--t-end", "1e6", "--out", "run.csv"),
                  ["--t-end", "plausible"]),
    "t-end-nan": ((*SIM[:2], "--speed", "20", "--t-end", "nan", "--out", "run.csv"),
                  ["--t-end", "finite"]),
    "init-8-bare": ((*SIM20, "--init", "ws1.y=8"), ["--init ws1.y", "did you mean 8 mm?"]),
    "init-wrong-unit": ((*SIM20, "--init", "ws1.y=8 kg"), ["--init ws1.y", "mass"]),
    "init-nan": ((*SIM20, "--init", "ws1.y=nan"), ["--init ws1.y", "finite"]),
    "init-yaw-1rad": ((*SIM20, "--init", "ws1.psi=1 rad"), ["--init ws1.psi", "plausible"]),
    "init-unknown-state": ((*SIM20, "--init", "ws9.y=1 mm"), ["--init", "ws9.y"]),
    "init-no-equals": ((*SIM20, "--init", "ws1.y"), ["--init", "NAME=VALUE"]),
    "init-twice": ((*SIM20, "--init", "ws1.y=1 mm", "ws1.y=2 mm"), ["--init ws1.y", "twice"]),
    "out-under-file": (("simulate", "wheelset_free", "--speed", "20", "--t-end", "0.1",
                        "--out", "f/run.csv"), ["--out", "is a file"]),
    "plot-under-file": ((*SIM20, "--plot", "f/run.png"), ["--plot", "is a file"]),
    "out-is-folder": (("simulate", "wheelset_free", "--speed", "20", "--t-end", "0.1",
                       "--out", "sub"), ["--out", "is a folder"]),
    "s0-nan": ((*SIM20, "--s0", "nan"), ["--s0", "finite"]),
    "stability-v-max-kmh": (("stability", "wheelset_free", "--v-max", "1e4 km/h"),
                            ["--v-max", "plausible"]),
    "stability-v-min-nan": (("stability", "wheelset_free", "--v-min", "nan"),
                            ["--v-min", "finite"]),
    "stability-v-max-0": (("stability", "wheelset_free", "--v-max", "0"), ["--v-max", "> 0"]),
    "paper-out-file": (("paper", "--out", "f", "--quiet"), ["--out", "not a folder"]),
    "paper-out-under-file": (("paper", "--out", "f/paper", "--quiet"), ["--out", "is a file"]),
    "critical-speed-v-max": (("critical-speed", "wheelset_free", "--out", "cs", "--v-max", "1e9"),
                             ["--v-max", "plausible"]),
    "critical-speed-kick-bare": (("critical-speed", "wheelset_free", "--out", "cs", "--kick", "5"),
                                 ["--kick", "did you mean 5 mm?"]),
    "turnout-speed": (("turnout", "wheelset_free", "--speed", "1e9"), ["--speed", "plausible"]),
    "sweep-out-file": (("sweep", "{in}/sweep_kmh.toml", "--out", "f"), ["--out", "not a folder"]),
    # profiles: the swapped pairs, kinds, cant, units, magnitudes, output paths
    "profiles-swapped": (("profiles", "uic60", "s1002"), ["WHEEL", "rail profile"]),
    "conicity-swapped": (("conicity", "--wheel", "uic60", "--rail", "s1002"),
                         ["--wheel", "rail profile"]),
    "profiles-two-wheels": (("profiles", "s1002", "s1002"), ["RAIL", "wheel profile"]),
    "profiles-two-rails": (("profiles", "uic60", "uic60"), ["WHEEL", "rail profile"]),
    "profiles-kind-rail-as-wheel": (("profiles", "{in}/rail_marked.csv", "uic60"),
                                    ["WHEEL", "rail_marked.csv", "a rail profile"]),
    "profiles-rail-shape-as-wheel": (("profiles", "{in}/rail_plain.csv", "uic60"),
                                     ["WHEEL", "rail_plain.csv", "shape of a rail"]),
    "profiles-wheel-shape-as-rail": (("profiles", "s1002", "{in}/wheel_plain.csv"),
                                     ["RAIL", "wheel_plain.csv", "shape of a wheel"]),
    "cant-nan": ((*PAIR, "--cant", "nan"), ["--cant", "finite"]),
    "cant-negative": ((*PAIR, "--cant", "-5"), ["--cant", ">= 0"]),
    "cant-inf": ((*PAIR, "--cant", "inf"), ["--cant", "finite"]),
    "cant-implausible": ((*PAIR, "--cant", "0.5"), ["--cant", "plausible"]),
    "gauge-bare-mm": ((*PAIR, "--gauge", "1435"), ["--gauge", "did you mean 1435 mm?"]),
    "r0-bare-mm": ((*PAIR, "--r0", "460"), ["--r0", "did you mean 460 mm?"]),
    "u-max-bare-mm": ((*PAIR, "--u-max", "12"), ["--u-max", "did you mean 12 mm?"]),
    "profile-scaled-1e9": (("profiles", "{in}/wheel_1e9.csv", "uic60"),
                           ["wheel_1e9.csv", "width of the profile"]),
    "profile-mm-declared-m": (("profiles", "{in}/wheel_mm_as_m.csv", "uic60"),
                              ["wheel_mm_as_m.csv", "width of the profile"]),
    "profile-unknown": (("profiles", "s1002", "no_such_rail"), ["RAIL", "no_such_rail"]),
    "profiles-plot-under-file": ((*PAIR, "--plot", "f/pair.png"), ["--plot", "is a file"]),
    "profiles-plot-is-folder": ((*PAIR, "--plot", "sub"), ["--plot", "is a folder"]),
    "delta-r-1e12": (("conicity", "--delta-r", "{in}/dr_1e12.csv"),
                     ["dr_1e12.csv", "column 'delta_r_mm'", "plausible"]),
    "delta-r-y-in-um": (("conicity", "--delta-r", "{in}/dr_y_um.csv"),
                        ["dr_y_um.csv", "column 'y_mm'", "plausible"]),
    "delta-r-r0-nan": (("conicity", "--delta-r", "{in}/dr_60.csv", "--r0", "nan"),
                       ["--r0", "finite"]),
    # vehicle files
    "vehicle-clearance-bare": (_sim_vehicle("clear10.toml"),
                               ["[geometry] flange_clearance", "did you mean 10 mm?"]),
    "vehicle-clearance-60mm": (_sim_vehicle("clear60.toml"),
                               ["[geometry] flange_clearance", "plausible"]),
    "vehicle-clearance-inf": (_sim_vehicle("clearinf.toml"),
                              ["[geometry] flange_clearance", "finite"]),
    "vehicle-conicity-1e6": (_sim_vehicle("con1e6.toml"), ["[geometry] conicity", "plausible"]),
    "vehicle-conicity-1.5": (_sim_vehicle("con15.toml"), ["[geometry] conicity", "plausible"]),
    "vehicle-conicity-nan": (_sim_vehicle("connan.toml"), ["[geometry] conicity", "finite"]),
    "vehicle-r0-bare": (_sim_vehicle("r0.toml"), ["[geometry] r0", "did you mean 525 mm?"]),
    "vehicle-base-bare": (_sim_vehicle("base.toml"),
                          ["[geometry] half_contact_base", "did you mean 790 mm?"]),
    "vehicle-axle-load-bare": (_sim_vehicle("axle.toml"),
                               ["[wheelset] axle_load", "did you mean 226 kN?"]),
    "vehicle-wheelset-mass": (_sim_vehicle("wsmass.toml"), ["[wheelset] mass", "plausible"]),
    "vehicle-bogies-same-position": (_sim_vehicle("bogies_same.toml"),
                                     ["[layout] bogie_x", "share a position"]),
    "vehicle-bogies-overlap": (_sim_vehicle("bogies_close.toml"),
                               ["[layout] bogie_x", "overlap"]),
    "vehicle-wheelsets-same-position": (_sim_vehicle("ws_same.toml"),
                                        ["[layout] wheelset_x", "share a position"]),
    "vehicle-wheelset-x-bare-mm": (_sim_vehicle("ws_far.toml"),
                                   ["[layout] wheelset_x[0]", "did you mean 1850 mm?"]),
    # track files
    "track-cant-300mm": ((*SIM20, "--track", "{in}/cant300.toml"), ["cant", "plausible"]),
    "track-cant-nan": ((*SIM20, "--track", "{in}/cantnan.toml"), ["cant", "finite"]),
    # sweep configurations
    "sweep-speed-1e9": (("sweep", "{in}/sweep_speed.toml", "--out", "out"),
                        ["speed[2]", "plausible"]),
    "sweep-conicity-1e6": (("sweep", "{in}/sweep_conicity.toml", "--out", "out"),
                           ["geometry.conicity[1]", "plausible"]),
    "sweep-clearance-bare": (("sweep", "{in}/sweep_clearance.toml", "--out", "out"),
                             ["geometry.flange_clearance[0]", "did you mean 10 mm?"]),
    "sweep-speed-range": (("sweep", "{in}/sweep_range.toml", "--out", "out"),
                          ["speed to", "plausible"]),
    "sweep-init-bare": (("sweep", "{in}/sweep_init.toml", "--out", "out"),
                        ["init ws1.y", "did you mean 8 mm?"]),
    "sweep-kick-8m": (("sweep", "{in}/sweep_kick.toml", "--out", "out"), ["kick", "plausible"]),
    # adhesion curves to fit a creep law to
    "fit-adhesion-signs": (("fit", "{in}/fit_signs.toml", "--out", "fitted.toml", "--quiet"),
                           ["adh_signs.csv", "column 'adhesion'", "opposite sign"]),
    "fit-adhesion-all-zero-creepage": (("fit", "{in}/fit_zero.toml", "--out", "fitted.toml",
                                        "--quiet"), ["adh_zero.csv", "every creepage is 0"]),
    "fit-out-under-file": (("fit", "{in}/fit_signs.toml", "--out", "f/fitted.toml"),
                           ["--out", "is a file"]),
}

#: accepted with one warning line: (arguments, fragments of the warning)
WARNED = {
    "r0-unusual": ((*PAIR, "--r0", "0.7"), ["--r0 = 0.7 m (700 mm)", "unusual"]),
    "cant-unusual": ((*PAIR, "--cant", "0.08"), ["--cant", "unusual"]),
    "no-range-check-delta-r": (("--no-range-check", "conicity", "--delta-r", "{in}/dr_60.csv"),
                               ["column 'delta_r_mm'", "range checks off"]),
    "no-range-check-after-command": (("conicity", "--delta-r", "{in}/dr_60.csv",
                                      "--no-range-check"), ["delta_r_mm", "range checks off"]),
}


def _args(args, inputs: Path):
    return [a.replace("{in}", str(inputs)) for a in args]


def _prepare(tmp_path: Path) -> Path:
    """The working (output) folder: an existing file ``f`` and an empty folder ``sub``."""
    (tmp_path / "f").write_text("keep")
    (tmp_path / "sub").mkdir()
    return tmp_path


def _written(tmp_path: Path) -> list[str]:
    """What is in the working folder besides ``f`` and ``sub`` (nothing, after a refusal)."""
    assert (tmp_path / "f").read_text() == "keep"
    assert not any((tmp_path / "sub").iterdir())
    return sorted(str(p.relative_to(tmp_path)) for p in tmp_path.rglob("*")
                  if p.name not in ("f", "sub"))


def _one_line(err: str) -> str:
    assert "Traceback" not in err, err
    lines = err.splitlines()
    assert len(lines) == 1, f"expected one line on stderr, got {len(lines)}:\n{err}"
    return lines[0]


def test_corpus_size():
    assert len(REFUSED) + len(WARNED) + len(READER_WARNED) >= 60


@pytest.mark.parametrize("case", list(REFUSED))
def test_refused(tmp_path, inputs, case):
    args, fragments = REFUSED[case]
    proc = run_cli(_prepare(tmp_path), *_args(args, inputs))
    line = _one_line(proc.stderr)
    assert proc.returncode == 2, (proc.returncode, proc.stderr, proc.stdout)
    assert ERROR.match(line), line
    for frag in fragments:
        assert frag in line, f"{frag!r} not in {line!r}"
    assert proc.stdout == ""
    assert _written(tmp_path) == []


@pytest.mark.parametrize("case", list(WARNED))
def test_warned(tmp_path, inputs, case):
    args, fragments = WARNED[case]
    proc = run_cli(_prepare(tmp_path), *_args(args, inputs))
    assert proc.returncode == 0, (proc.returncode, proc.stderr)
    line = _one_line(proc.stderr)
    assert line.startswith(WARNING), line
    for frag in fragments:
        assert frag in line, f"{frag!r} not in {line!r}"
    assert "tan_gamma_e" in proc.stdout
    assert _written(tmp_path) == []


# ------------------------------------------------------------------------------ readers

def _vehicle_doc(old=None, new=None):
    return tomllib.loads(_loco(old, new) if old else LOCO_TEXT)


def _read_vehicle(old, new):
    from wheelrail.io.vehicle_file import vehicle_from_dict

    return vehicle_from_dict(_vehicle_doc(old, new))


def _read_track(old, new):
    from wheelrail.io.track_file import track_from_dict

    return track_from_dict(tomllib.loads(TRACK_TEXT.replace(old, new, 1)))


def _read_sweep(inputs, name):
    from wheelrail.io.sweep_config import load_sweep_config

    return load_sweep_config(inputs / name)


#: reader calls that warn (one RangeWarning naming the field): (call, range checks, fragments)
READER_WARNED = {
    "vehicle-clearance-30mm": (lambda i: _read_vehicle('flange_clearance = "10 mm"',
                                                       'flange_clearance = "30 mm"'), True,
                               ["[geometry] flange_clearance = 0.03 m (30 mm)", "unusual"]),
    "vehicle-conicity-0.8": (lambda i: _read_vehicle("conicity = 0.19", "conicity = 0.8"), True,
                             ["[geometry] conicity", "unusual"]),
    "vehicle-clearance-10-no-check": (lambda i: _read_vehicle('flange_clearance = "10 mm"',
                                                              "flange_clearance = 10"), False,
                                      ["flange_clearance = 10 m", "did you mean 10 mm?"]),
    "vehicle-bogies-overlap-no-check": (lambda i: _read_vehicle('bogie_x = ["4.3 m", "-4.3 m"]',
                                                                'bogie_x = ["0.2 m", "-0.2 m"]'),
                                        False, ["[layout] bogie_x", "overlap"]),
    "track-cant-200mm": (lambda i: _read_track('cant = "100 mm"', 'cant = "200 mm"'), True,
                         ["cant", "unusual"]),
    "sweep-speed-108-bare": (lambda i: _read_sweep(i, "sweep_kmh.toml"), True,
                             ["speed[2] = 108 m/s", "did you mean 108 km/h?"]),
}


@pytest.mark.parametrize("case", list(READER_WARNED))
def test_reader_warned(inputs, case):
    from wheelrail import RangeWarning, range_checks

    call, checks, fragments = READER_WARNED[case]
    with warnings.catch_warnings(record=True) as caught, range_checks(checks):
        warnings.simplefilter("always")
        call(inputs)
    got = [str(w.message) for w in caught if issubclass(w.category, RangeWarning)]
    assert len(got) == 1, got
    for frag in fragments:
        assert frag in got[0], f"{frag!r} not in {got[0]!r}"


def test_bundled_inputs_give_no_warning():
    """The bundled vehicles, tracks and sweeps are plausible and usual: no warning at all."""
    from wheelrail import RangeWarning
    from wheelrail.io.bundled import BUNDLED, bundled_vehicle_path
    from wheelrail.io.track_file import load_track
    from wheelrail.io.vehicle_file import load_vehicle

    with warnings.catch_warnings():
        warnings.simplefilter("error", RangeWarning)
        for name in BUNDLED:
            load_vehicle(bundled_vehicle_path(name))
        load_vehicle(DATA / "vehicles" / "loco_2te116_worn_profile.toml")
        for track in (DATA / "track").glob("*.toml"):
            load_track(track)


# ------------------------------------------------------------------------------ before computing

def _no_simulation(monkeypatch, calls):
    """Replace the solver: the argument checks must be done before it is called; here it
    records its speed and stops as Ctrl-C would."""
    from wheelrail.dynamics import simulation

    def interrupted(model, speed, *args, **kwargs):
        calls.append(float(speed))
        raise KeyboardInterrupt

    monkeypatch.setattr(simulation, "simulate", interrupted)


def test_ctrl_c_is_one_line_and_exit_130(tmp_path, monkeypatch):
    calls = []
    _no_simulation(monkeypatch, calls)
    proc = run_cli(_prepare(tmp_path), *SIM20)
    assert proc.returncode == 130 and calls == [20.0]
    assert _one_line(proc.stderr) == "wheelrail: interrupted"
    assert _written(tmp_path) == []


@pytest.mark.parametrize("speed, init, expected", [
    ("108 km/h", "bogie1.y=8 mm", (30.0, 0.008)),
    ("30", "ws1.y=0.004", (30.0, 0.004)),
])
def test_units_on_the_command_line(tmp_path, monkeypatch, speed, init, expected):
    """``--speed "108 km/h"``, ``--init "bogie1.y=8 mm"``: the files' parser; bare numbers SI."""
    from wheelrail.dynamics import simulation

    seen = {}

    def record(model, v, *args, init=None, **kwargs):
        seen.update(speed=float(v), init=dict(init))
        raise KeyboardInterrupt

    monkeypatch.setattr(simulation, "simulate", record)
    vehicle = "loco_2te116_worn" if init.startswith("bogie") else "wheelset_free"
    proc = run_cli(_prepare(tmp_path), "simulate", vehicle, "--speed", speed, "--t-end", "0.1",
                   "--init", init, "--out", "run.csv")
    assert proc.returncode == 130, proc.stderr
    assert seen["speed"] == pytest.approx(expected[0])
    assert list(seen["init"].values()) == [pytest.approx(expected[1])]


def test_bare_108_is_108_m_s_with_a_warning(tmp_path, monkeypatch):
    """``--speed 108`` is accepted as 108 m/s (bare numbers are SI), with one warning line
    that says so before anything runs."""
    calls = []
    _no_simulation(monkeypatch, calls)
    proc = run_cli(_prepare(tmp_path), *SIM, "--speed", "108")
    assert proc.returncode == 130 and calls == [108.0]
    warning, interrupted = proc.stderr.splitlines()
    assert warning.startswith(WARNING) and "--speed = 108 m/s" in warning
    assert "did you mean 108 km/h?" in warning and interrupted == "wheelrail: interrupted"


def test_no_range_check_accepts_implausible_but_not_nan(tmp_path, monkeypatch):
    calls = []
    _no_simulation(monkeypatch, calls)
    proc = run_cli(_prepare(tmp_path), "--no-range-check", *SIM, "--speed", "200")
    assert proc.returncode == 130 and calls == [200.0]
    assert "range checks off" in proc.stderr.splitlines()[0]
    proc = run_cli(tmp_path, "--no-range-check", *SIM, "--speed", "nan")
    assert proc.returncode == 2 and "finite" in _one_line(proc.stderr)
