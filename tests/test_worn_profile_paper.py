"""The hollow-worn GOST tyre of the profile-based worn locomotive: the [geometry] hollow keys
(``hollow_center``, ``hollow_width``), the equivalent conicity of the calibrated hollow, and
(slow) the paper's straight-track figures at 30 m/s with the paper's tolerances."""

from __future__ import annotations

import copy
import tomllib

import numpy as np
import pytest

import wheelrail as wr
from wheelrail import VehicleFileError, vehicle_from_dict
from wheelrail.profiles.conicity import conicity_table
from wheelrail.io.bundled import bundled_vehicle_path
from wheelrail.analysis.paper_metrics import PAPER_VALUES, TOLERANCES, paper_metrics
from wheelrail.dynamics.initial import lateral_kick
from wheelrail.profiles.tables import contact_tables
from wheelrail.io.profile_files import load_profile
from wheelrail.profiles.profile import cant, worn_wheel_z

PATH = bundled_vehicle_path("loco_2te116_worn_profile")
DOC = tomllib.loads(PATH.read_text())


def _doc(**geometry):
    doc = copy.deepcopy(DOC)
    doc["geometry"].update(geometry)
    for key in [k for k, v in geometry.items() if v is None]:
        del doc["geometry"][key]
    return doc


def _refused(doc, *fragments):
    with pytest.raises(VehicleFileError) as info:
        vehicle_from_dict(doc, PATH.parent)
    msg = str(info.value)
    assert "\n" not in msg
    for frag in fragments:
        assert frag in msg, (frag, msg)


def test_shipped_file_has_the_calibrated_hollow():
    geo = DOC["geometry"]
    assert geo["flange_thinning"] == "8 mm"  # the condemning limit: "extremely worn flanges"
    assert (geo["tread_hollow"], geo["hollow_center"], geo["hollow_width"]) == (
        "3 mm", "15 mm", "85 mm")


@pytest.mark.parametrize("value", ["0 mm", "-10 mm", 0.0])
def test_hollow_width_must_be_positive(value):
    _refused(_doc(hollow_width=value), "[geometry] hollow_width", "> 0")


@pytest.mark.parametrize("key", ["hollow_center", "hollow_width"])
def test_hollow_keys_need_a_length(key):
    _refused(_doc(**{key: "15 kg"}), f"[geometry] {key}")


def test_hollow_center_not_finite_refused():
    _refused(_doc(hollow_center=float("nan")), "[geometry] hollow_center", "finite")


def test_hollow_keys_unknown_for_conical_geometry():
    doc = tomllib.loads(bundled_vehicle_path("loco_2te116_worn").read_text())
    doc["geometry"]["hollow_center"] = "10 mm"
    _refused(doc, "[geometry] hollow_center", "unknown key")


@pytest.fixture(scope="module")
def tables():
    """Tread tables of four wear states (each build tabulates six thinning states)."""
    def r_tread(**geo):
        return np.asarray(vehicle_from_dict(_doc(**geo), PATH.parent).geometry.r_tread)

    return {
        "shipped": r_tread(),
        "no hollow": r_tread(tread_hollow="0 mm"),
        "centred": r_tread(hollow_center="0 mm"),  # negative/flange-side centres are allowed too
        "flange side": r_tread(hollow_center="-10 mm", hollow_width="60 mm"),
        "defaults": r_tread(hollow_center=None, hollow_width=None),
        "explicit defaults": r_tread(hollow_center="0 mm", hollow_width="60 mm"),
    }


def test_hollow_changes_the_tables(tables):
    base = tables["no hollow"]
    for key in ("shipped", "centred", "flange side"):
        assert np.max(np.abs(tables[key] - base)) > 1e-4, key  # > 0.1 mm of rolling radius
    assert np.max(np.abs(tables["shipped"] - tables["centred"])) > 1e-4
    # material removed: the centred wheelset rolls on a smaller radius (seen: 0.33 mm less, the
    # contact point moving across the hollow's flank)
    mid = base.shape[-1] // 2
    assert np.all(tables["shipped"][:, mid] < base[:, mid] - 1e-4)
    np.testing.assert_array_equal(tables["defaults"], tables["explicit defaults"])


def _conicity(depth, centre, width, amplitudes):
    wheel, rail = load_profile("gost11018"), cant(load_profile("r65"), 0.05)
    z = np.asarray(worn_wheel_z(wheel.y, wheel, 0.008, depth, hollow_center=centre,
                                hollow_width=width))
    tab = contact_tables(wheel.y, z, rail.y, rail.z, r0=0.525, gauge=1.52, taping_half=0.79)
    y, dr = tab.u, tab.r_tread - tab.r_tread[::-1]
    inside = np.abs(y) < tab.onset
    return np.array([g for _, g in conicity_table(y[inside], dr[inside], 0.525, amplitudes)])


def test_calibrated_hollow_raises_the_equivalent_conicity():
    amps = [0.001, 0.003, 0.005]
    new = _conicity(0.0, 0.0, 0.06, amps)
    worn = _conicity(0.003, 0.015, 0.085, amps)
    np.testing.assert_allclose(new, 0.05, atol=0.002)  # the 1:20 cone of the unworn tread
    assert np.all((worn > 0.12) & (worn < 0.16)), worn
    assert np.ptp(worn) < 0.01  # nearly constant over 1-5 mm


@pytest.mark.slow
def test_profile_worn_loco_meets_the_paper():
    """The paper's procedure (``wheelrail paper``): 8 mm kick, 20 s at 30 m/s, metrics over
    t >= 12 s, against the paper's values with its tolerances (``paper.TOLERANCES``).
    Measured +9.6 %, +9.6 %, -17 %. The figures are met, the mechanism is not: this vehicle's
    linear critical speed is 7.5 m/s and its cycle stays off the flange (see the CAVEAT in the
    vehicle file and the README); the conical loco_2te116_worn is the paper reproduction."""
    m = wr.bundled_vehicle("loco_2te116_worn_profile")
    sol = wr.simulate(m, 30.0, 20.0, init=lateral_kick(m, 0.008), solver="tsit5", n_save=4001)
    assert sol.success, sol.message
    met = paper_metrics(sol, 12.0)
    assert met["cycles_measured"] >= 5  # a sustained hunting cycle, not a decaying transient
    for key, ref in PAPER_VALUES.items():
        assert met[key] == pytest.approx(ref, rel=TOLERANCES[key]), (key, met[key])
