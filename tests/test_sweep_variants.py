"""Sweeps over several vehicles (issue 16): ``vehicles = [...]`` (one table for a list of
vehicle files) and ``[sweep.variants]`` (one vehicle-file key varied by rewriting the file
before it is read, for keys that are not model parameters, such as a profile's tread hollow):
the configuration's checks, the same table as a grid axis where a key is both, and the command
line's files (docs/sweep_format.md)."""

from __future__ import annotations

import csv
import io
import json

import numpy as np
import pytest

from helpers import run_cli
from wheelrail.analysis import sweep as sw
from wheelrail.io.sweep_config import SweepConfigError, load_sweep_config
from wheelrail.jobs.sweep import run_sweep_config

BASE = """\
[sweep]
t_end = "0.3 s"
settle = "0.1 s"
dt = "1 ms"
metrics = ["max_abs_y1", "max_N2", "max_Tgamma"]
[sweep.init]
"ws1.y" = "8 mm"
"""


def _cfg(tmp_path, head, grid='speed = [30.0, 45.0]\n', name="s.toml"):
    """A configuration: BASE with the [sweep] keys of ``head`` (and its [sweep.variants]
    table, if any, after the others) and the grid ``grid``."""
    keys, sep, table = head.partition("[sweep.variants]\n")
    path = tmp_path / name
    path.write_text(BASE.replace("[sweep]\n", "[sweep]\n" + keys) + sep + table
                    + "[sweep.grid]\n" + grid)
    return path


@pytest.mark.parametrize("head, grid, fragment", [
    ('vehicle = "wheelset_elastic"\nvehicles = ["wheelset_free"]\n', None,
     "give one of vehicle, vehicles and [sweep.variants]"),
    ('vehicles = []\n', None, "vehicles: must be a non-empty list"),
    ('vehicles = ["wheelset_elastic", "wheelset_elastic"]\n', None, "listed twice"),
    ('vehicles = ["wheelset_elastic", "no_such_vehicle"]\n', None, "no such file or bundled"),
    ('vehicle = "wheelset_elastic"\n[sweep.variants]\n"geometry.flange_clearance" = ["6 mm"]\n'
     '"flange.f0" = [0.2]\n', None, "exactly one vehicle-file key"),
    ('vehicle = "wheelset_elastic"\n[sweep.variants]\nclearance = ["6 mm"]\n', None,
     "a vehicle-file key is section.key"),
    ('vehicle = "wheelset_elastic"\n[sweep.variants]\n"nosection.x" = ["6 mm"]\n', None,
     "has no [nosection] section"),
    ('vehicle = "wheelset_elastic"\n[sweep.variants]\n"geometry.flange_clearance" = "6 mm"\n',
     None, "must be a non-empty list"),
    ('vehicle = "wheelset_elastic"\n[sweep.variants]\n"geometry.flange_clearance" = '
     '["6 mm", "-1 mm"]\n', None, "geometry.flange_clearance[1]"),
    ('vehicles = ["wheelset_elastic", "loco_2te116_worn_profile"]\n',
     'speed = [30.0]\n"geometry.conicity" = [0.1]\n', "not a parameter of the variant"),
    ('vehicle = "wheelset_elastic"\n[sweep.variants]\n"geometry.flange_clearance" = ["6 mm"]\n',
     'speed = [30.0]\n"geometry.flange_clearance" = ["6 mm"]\n', "already varied"),
    ('vehicle = "wheelset_elastic"\n[sweep.variants]\n"geometry.flange_clearance" = '
     '["6 mm", "6 mm"]\n', None, "a value is listed twice"),
])
def test_bad_variant_configs_are_one_line(tmp_path, head, grid, fragment):
    path = _cfg(tmp_path, head, *(() if grid is None else (grid,)))
    with pytest.raises(SweepConfigError) as err:
        load_sweep_config(path)
    msg = str(err.value)
    assert "\n" not in msg and fragment in msg, msg


def test_variants_of_a_model_parameter_equal_the_grid_axis(tmp_path):
    """geometry.flange_clearance is both a file key and a model parameter: as
    [sweep.variants] (two vehicles read from rewritten files) and as a grid axis (one vehicle,
    the parameter set inside the batch) the tables agree to round-off."""
    var = load_sweep_config(_cfg(tmp_path, 'vehicle = "wheelset_elastic"\n[sweep.variants]\n'
                                           '"geometry.flange_clearance" = ["6 mm", "7.5 mm"]\n'))
    assert var["variant_axis"] == "geometry.flange_clearance" and var["variant_unit"] == "m"
    assert [label for label, _, _ in var["variants"]] == [0.006, 0.0075]
    a = run_sweep_config(var, tmp_path / "a", progress=False)
    # the second variant has the first one's structure: it ran on its compiled program
    assert [v["compile_reused"] for v in a.info["variants"]] == [False, True]
    grid = load_sweep_config(_cfg(tmp_path, 'vehicle = "wheelset_elastic"\n',
                                  'speed = [30.0, 45.0]\n'
                                  '"geometry.flange_clearance" = ["6 mm", "7.5 mm"]\n', "g.toml"))
    b = sw.run_sweep(grid["model"], grid["points"], grid["t_end"], init=grid["init"],
                     settle=grid["settle"], dt=grid["dt"], metrics=grid["metrics"],
                     progress=False)
    assert a.axes == ["speed", "geometry.flange_clearance"]
    key = lambda t, i: (t["geometry.flange_clearance"][i], t["speed"][i])  # noqa: E731
    ia = sorted(range(a.n_points), key=lambda i: key(a.table, i))
    ib = sorted(range(b.n_points), key=lambda i: key(b.table, i))
    assert a.n_points == b.n_points == 4
    for m in ("max_abs_y1", "max_N2", "max_Tgamma"):
        np.testing.assert_allclose(a.table[m][ia], b.table[m][ib], rtol=1e-9, err_msg=m)
    assert a.table["max_N2"].min() > 0  # the 8 mm start is in flange contact


def test_cli_sweep_over_vehicles_writes_one_table(tmp_path):
    path = _cfg(tmp_path, 'vehicles = ["wheelset_elastic", "wheelset_free"]\nhistories = true\n')
    proc = run_cli(tmp_path, "sweep", str(path), "--out", "out", "--quiet")
    assert proc.returncode == 0, proc.stderr
    rows = list(csv.DictReader(io.StringIO((tmp_path / "out" / "sweep.csv").read_text())))
    assert [r["vehicle"] for r in rows] == ["wheelset_elastic"] * 2 + ["wheelset_free"] * 2
    assert [float(r["speed"]) for r in rows] == [30.0, 45.0, 30.0, 45.0]
    assert list(rows[0])[:2] == ["vehicle", "speed"]
    doc = json.loads((tmp_path / "out" / "sweep.json").read_text())
    assert doc["n_points"] == 4 and doc["axes"] == ["speed", "vehicle"]
    assert [v["label"] for v in doc["info"]["variants"]] == ["wheelset_elastic", "wheelset_free"]
    assert (tmp_path / "out" / "sweep.png").stat().st_size > 1000
    npz = np.load(tmp_path / "out" / "sweep_histories.npz")  # no pickled objects
    assert list(npz["vehicle"]) == ["wheelset_elastic"] * 2 + ["wheelset_free"] * 2


def test_default_start_is_each_vehicles_own_kick_and_units_from_the_schema(tmp_path):
    """Without [sweep.init] every vehicle gets the kick on its own leading bogie and wheelsets;
    a variant axis of bare numbers takes its unit from the vehicle-file key (a length: m)."""
    path = tmp_path / "k.toml"
    path.write_text('[sweep]\nvehicles = ["wheelset_elastic", "loco_2te116_worn"]\n'
                    't_end = "0.3 s"\nkick = "5 mm"\n[sweep.grid]\nspeed = [30.0]\n')
    cfg = load_sweep_config(path)
    (_, _, init_ws), (_, _, init_loco) = cfg["variants"]
    assert init_ws == {"ws1.y": 0.005}
    assert init_loco["bogie1.y"] == 0.005 and init_loco["ws3.y"] == 0.005
    path.write_text('[sweep]\nvehicle = "wheelset_elastic"\nt_end = "0.3 s"\n'
                    '[sweep.variants]\n"geometry.flange_clearance" = [0.006, 0.0075]\n'
                    '[sweep.grid]\nspeed = [30.0]\n')
    cfg = load_sweep_config(path)
    assert cfg["variant_unit"] == "m" and [v[0] for v in cfg["variants"]] == [0.006, 0.0075]


def test_limit_state_lines_name_the_vehicle():
    """A point of a multi-vehicle sweep that reached a limit state is printed with its vehicle
    (a text axis) and its speed."""
    res = sw.SweepResult(
        table={"vehicle": np.array(["loco_2te116_worn"], dtype=object),
               "speed": np.array([108.0]), "success": np.array([False]),
               "message": np.array(["flange climb at t = 0.184 s"], dtype=object),
               "status": np.array(["flange_climb"], dtype=object)},
        axes=["speed", "vehicle"], metrics=(), info={}, units={"speed": "m/s", "vehicle": ""})
    assert res.limit_state_lines() == [
        "speed = 108 m/s, vehicle = loco_2te116_worn: flange climb at t = 0.184 s"]
