"""The vehicle-file reader: bad input gives one line naming the field; units convert to SI.

Everything works on copies of ``src/wheelrail/data/vehicles/loco_2te116_worn.toml`` (see
``docs/vehicle_format.md``)."""

from __future__ import annotations

import copy
import math
import tomllib
from pathlib import Path

import numpy as np
import pytest

import wheelrail
from wheelrail import VehicleFileError, load_vehicle, vehicle_from_dict
from wheelrail.io.bundled import BUNDLED
from wheelrail.io import UnitError, parse_quantity

VEHICLES = Path(__file__).parents[1] / "src" / "wheelrail" / "data" / "vehicles"
LOCO = VEHICLES / "loco_2te116_worn.toml"
LOCO_TEXT = LOCO.read_text(encoding="utf-8")
LOCO_DOC = tomllib.loads(LOCO_TEXT)


@pytest.fixture
def doc() -> dict:
    """A fresh, mutable copy of the parsed worn-flange locomotive."""
    return copy.deepcopy(LOCO_DOC)


def expect_error(doc: dict, *fragments: str) -> str:
    """vehicle_from_dict(doc) must raise a one-line VehicleFileError containing every fragment."""
    with pytest.raises(VehicleFileError) as info:
        vehicle_from_dict(doc)
    msg = str(info.value)
    assert "\n" not in msg, msg
    for frag in fragments:
        assert frag in msg, f"{frag!r} not in {msg!r}"
    return msg


def expect_file_error(path: Path, *fragments: str) -> str:
    """load_vehicle(path) must raise a one-line VehicleFileError containing every fragment."""
    with pytest.raises(VehicleFileError) as info:
        load_vehicle(path)
    msg = str(info.value)
    assert "\n" not in msg, msg
    for frag in fragments:
        assert frag in msg, f"{frag!r} not in {msg!r}"
    return msg


def write_loco(tmp_path: Path, old: str, new: str, name: str = "loco.toml") -> Path:
    """A copy of the locomotive file with the text ``old`` (which must occur) replaced by ``new``."""
    assert old in LOCO_TEXT
    path = tmp_path / name
    path.write_text(LOCO_TEXT.replace(old, new, 1), encoding="utf-8")
    return path


# ---------------------------------------------------------------- keys and sections


def test_missing_key(doc):
    del doc["wheelset"]["mass"]
    expect_error(doc, "[wheelset] mass", "missing key")


def test_unknown_key(doc):
    doc["wheelset"]["masss"] = "3800 kg"
    expect_error(doc, "[wheelset] masss", "unknown key", "mass")


def test_unknown_section(doc):
    doc["bogies"] = {"mass": "11500 kg"}
    expect_error(doc, "bogies", "unknown section")


def test_section_not_a_table(doc):
    doc["geometry"] = 5
    expect_error(doc, "[geometry]", "must be a table")


@pytest.mark.parametrize("section", ["layout", "geometry", "creep", "flange", "wheelset"])
def test_missing_required_section(doc, section):
    del doc[section]
    expect_error(doc, f"[{section}]", "missing section")


@pytest.mark.parametrize("section", ["primary", "bogie", "secondary", "carbody"])
def test_missing_section_needed_by_layout(doc, section):
    # the locomotive (carbody, two bogies on the carbody, elastic wheelsets) needs all four
    del doc[section]
    expect_error(doc, f"[{section}]", "missing section")


def test_traction_is_optional_and_defaults_to_zero(doc):
    del doc["traction"]
    model = vehicle_from_dict(doc)
    for c in ("c0", "c1", "c2"):
        assert float(getattr(model.traction, c)) == 0.0


def test_flange_defaults(doc):
    del doc["flange"]["onset_width"], doc["flange"]["v_reg"]
    model = vehicle_from_dict(doc)
    assert float(model.flange.onset_width) == pytest.approx(0.5e-3)
    assert float(model.flange.v_reg) == pytest.approx(0.01)


def test_secondary_not_needed_for_free_bogies(doc):
    doc["layout"].update(carbody=False, bogie_mount="free")
    del doc["secondary"], doc["carbody"]
    model = vehicle_from_dict(doc)
    assert model.n_bogies == 2 and not model.has_carbody


def test_primary_not_needed_for_rigid_wheelsets(doc):
    doc["layout"]["wheelset_mount"] = "rigid"
    del doc["primary"]
    model = vehicle_from_dict(doc)
    assert all(model.wheelset_rigid)
    assert model.n_state == 2 * 2 * 3 + 6  # carbody + 2 bogies own y, psi; 6 spins


# ---------------------------------------------------------------- values


def test_negative_mass(doc):
    doc["wheelset"]["mass"] = "-3800 kg"
    expect_error(doc, "[wheelset] mass", "> 0")


def test_zero_where_positive_required(doc):
    doc["geometry"]["conicity"] = 0.0
    expect_error(doc, "[geometry] conicity", "> 0")


def test_negative_where_nonnegative_required(doc):
    doc["primary"]["c_y"] = "-1 kN s/m"
    expect_error(doc, "[primary] c_y", ">= 0")


def test_nan_in_toml(tmp_path):
    path = write_loco(tmp_path, 'mass = "3800 kg"', "mass = nan")
    expect_file_error(path, "loco.toml", "[wheelset] mass", "finite")


@pytest.mark.parametrize("value", ["inf", "-inf", "+inf"])
def test_inf_in_toml(tmp_path, value):
    path = write_loco(tmp_path, 'mass = "3800 kg"', f"mass = {value}")
    expect_file_error(path, "[wheelset] mass", "finite")


@pytest.mark.parametrize("value", [math.nan, math.inf, "nan kg", "inf kg"])
def test_non_finite_values(doc, value):
    doc["wheelset"]["mass"] = value
    expect_error(doc, "[wheelset] mass", "finite")


def test_wrong_unit_names_dimension(doc):
    doc["wheelset"]["mass"] = "3800 mm"
    msg = expect_error(doc, "[wheelset] mass", "is a length", "expected a mass")
    assert "kg" in msg  # lists the accepted units


def test_unknown_unit(doc):
    doc["wheelset"]["mass"] = "3800 lb"
    expect_error(doc, "[wheelset] mass", "unknown unit")


def test_unit_on_dimensionless_key(doc):
    doc["geometry"]["conicity"] = "0.21 m"
    expect_error(doc, "[geometry] conicity", "is a length")


@pytest.mark.parametrize("value", ["abc kg", "3800kg", "", "   "])
def test_unparseable_number(doc, value):
    doc["wheelset"]["mass"] = value
    expect_error(doc, "[wheelset] mass", "cannot read a number")


def test_bool_is_not_a_number(doc):
    doc["wheelset"]["mass"] = True
    expect_error(doc, "[wheelset] mass", "expected a number")


def test_table_is_not_a_number(doc):
    doc["wheelset"]["mass"] = {"value": 3800}
    expect_error(doc, "[wheelset] mass", "expected a number")


@pytest.mark.parametrize("value", ["4.3 m", 4.3, {"a": 1}])
def test_list_expected(doc, value):
    doc["layout"]["bogie_x"] = value
    expect_error(doc, "[layout] bogie_x", "must be a list")


def test_list_element_is_checked(doc):
    doc["layout"]["wheelset_x"] = ["1.85 m", "0 kg", "-1.85 m"]
    expect_error(doc, "[layout] wheelset_x[1]", "is a mass", "expected a length")


def test_list_element_nan(doc):
    doc["layout"]["bogie_x"] = ["4.3 m", math.nan]
    expect_error(doc, "[layout] bogie_x[1]", "finite")


@pytest.mark.parametrize("value", ["yes", 1, "true"])
def test_bool_expected(doc, value):
    doc["layout"]["carbody"] = value
    expect_error(doc, "[layout] carbody", "true or false")


@pytest.mark.parametrize(
    ("section", "key", "value"),
    [("layout", "wheelset_mount", "sprung"), ("layout", "bogie_mount", "rail"),
     ("geometry", "kind", "spline"), ("creep", "law", "fastsim"), ("layout", "wheelset_mount", 1)],
)
def test_text_choice(doc, section, key, value):
    doc[section][key] = value
    expect_error(doc, f"[{section}] {key}", "must be one of")


@pytest.mark.parametrize("value", ["95 deg", "90 deg", "0 deg", "-10 deg", 2.0])
def test_flange_angle_out_of_range(doc, value):
    doc["geometry"]["flange_angle"] = value
    expect_error(doc, "[geometry] flange_angle", "must lie in")


@pytest.mark.parametrize("value", [0.0, 1.0, 1.5])
def test_flange_friction_out_of_range(doc, value):
    doc["flange"]["f0"] = value
    expect_error(doc, "[flange] f0", "must lie in")


def test_flange_offset_inside_half_contact_base(doc):
    doc["geometry"]["flange_offset"] = "790 mm"
    expect_error(doc, "[geometry] flange_offset", "half_contact_base")


# ---------------------------------------------------------------- layout combinations


def test_rigid_wheelsets_need_bogies(doc):
    doc["layout"].update(carbody=False, bogie_x=[], wheelset_mount="rigid")
    expect_error(doc, "[layout] wheelset_mount", "'rigid'", "needs bogies")


def test_elastic_wheelsets_need_bogies(doc):
    doc["layout"].update(carbody=False, bogie_x=[], wheelset_mount="elastic")
    expect_error(doc, "[layout] wheelset_mount", "needs bogies")


@pytest.mark.parametrize("mount", ["track", "free"])
def test_track_or_free_wheelsets_without_bogies_only(doc, mount):
    doc["layout"]["wheelset_mount"] = mount
    expect_error(doc, "[layout] wheelset_mount", "without bogies")


def test_carbody_needs_bogies(doc):
    doc["layout"].update(bogie_x=[], wheelset_mount="free")
    expect_error(doc, "[layout] carbody", "needs bogies")


def test_bogies_on_carbody_need_a_carbody(doc):
    doc["layout"]["carbody"] = False
    expect_error(doc, "[layout] bogie_mount", "carbody = false")


def test_no_wheelsets(doc):
    doc["layout"]["wheelset_x"] = []
    expect_error(doc, "[layout] wheelset_x", "at least one wheelset")


# ---------------------------------------------------------------- files


def test_missing_file(tmp_path):
    expect_file_error(tmp_path / "nope.toml", "nope.toml", "cannot read")


def test_directory_instead_of_file(tmp_path):
    expect_file_error(tmp_path, "cannot read")


def test_invalid_toml(tmp_path):
    path = write_loco(tmp_path, "[layout]", "[layout", name="broken.toml")
    expect_file_error(path, "broken.toml", "not valid TOML", "line")


def test_file_errors_are_prefixed_with_the_file_name(tmp_path):
    path = write_loco(tmp_path, 'axle_load = "226 kN"', 'axle_load = "22.6 t"', name="heavy.toml")
    msg = expect_file_error(path, "[wheelset] axle_load", "is a mass", "expected a force")
    assert msg.startswith("heavy.toml: ")


def test_vehicle_file_error_is_a_value_error():
    assert issubclass(VehicleFileError, ValueError)


def test_every_reader_error_is_an_input_error():
    """Each file reader's error class derives from InputError (the CLI's exit status 2)."""
    from wheelrail import InputError
    from wheelrail.io.curves import CurveError
    from wheelrail.io.delta_r import ConicityInputError
    from wheelrail.io.track_file import TrackFileError
    from wheelrail.profiles.profile import ProfileError
    from wheelrail.track.irregularity import IrregularityError

    for cls in (VehicleFileError, TrackFileError, CurveError, IrregularityError, ProfileError,
                ConicityInputError, UnitError):
        assert issubclass(cls, InputError), cls


# ---------------------------------------------------------------- known bugs (see report)


def test_unitless_string_for_dimensional_field(doc):
    doc["geometry"]["r0"] = "0.525"
    with pytest.raises(VehicleFileError):
        vehicle_from_dict(doc)


def test_non_utf8_file(tmp_path):
    path = tmp_path / "utf16.toml"
    path.write_bytes(LOCO_TEXT.encode("utf-16"))
    expect_file_error(path, "utf16.toml")


def test_huge_integer(tmp_path):
    path = write_loco(tmp_path, 'mass = "3800 kg"', "mass = 1" + "0" * 400)
    expect_file_error(path, "[wheelset] mass")


# ---------------------------------------------------------------- good files and units


@pytest.mark.parametrize("path", sorted(VEHICLES.glob("*.toml")), ids=lambda p: p.stem)
def test_bundled_files_load(path):
    model = load_vehicle(path)
    assert model.n_wheelsets >= 1
    assert model.n_state == 2 * model.n_q + model.n_wheelsets
    assert model.name == tomllib.loads(path.read_text(encoding="utf-8"))["name"]


def test_bundled_list_matches_data_folder():
    assert {p.stem for p in VEHICLES.glob("*.toml")} == set(BUNDLED)
    assert wheelrail.bundled_vehicle("wheelset_free").n_wheelsets == 1


def test_locomotive_layout():
    model = load_vehicle(LOCO)
    assert model.n_wheelsets == 6
    assert model.n_bogies == 2
    assert model.has_carbody
    assert model.n_state == 42
    np.testing.assert_allclose(model.wheelsets.x, [1.85, 0.0, -1.85] * 2)
    np.testing.assert_allclose(model.bogies.x, [4.3, -4.3])
    assert model.wheelset_parent == (0, 0, 0, 1, 1, 1)


@pytest.mark.parametrize(("name", "n_wheelsets", "n_bogies", "n_state"), [
    ("wheelset_free", 1, 0, 5), ("wheelset_elastic", 1, 0, 5), ("bogie_rigid_3axle", 3, 1, 7),
])
def test_small_layouts(name, n_wheelsets, n_bogies, n_state):
    model = load_vehicle(VEHICLES / f"{name}.toml")
    assert (model.n_wheelsets, model.n_bogies, model.n_state) == (n_wheelsets, n_bogies, n_state)
    assert not model.has_carbody


def test_units_convert_to_si(doc):
    doc["geometry"]["r0"] = "1050 mm"
    doc["geometry"]["flange_angle"] = "65 deg"
    model = vehicle_from_dict(doc)
    g = model.geometry
    assert float(g.r0) == pytest.approx(1.05)
    assert float(g.b) == pytest.approx(0.79)
    assert float(g.flange_clearance) == pytest.approx(0.010)
    assert float(g.flange_angle) == pytest.approx(math.radians(65.0))
    np.testing.assert_allclose(model.wheelsets.wheel_load, np.full(6, 113000.0))
    np.testing.assert_allclose(model.wheelsets.mass, np.full(6, 3800.0))
    np.testing.assert_allclose(model.wheelsets.yaw_inertia, np.full(6, 1700.0))
    assert float(model.flange.rail_stiffness) == pytest.approx(30e6)
    assert float(model.flange.onset_width) == pytest.approx(0.5e-3)
    np.testing.assert_allclose(model.primary.k_y, np.full(6, 100e6))
    np.testing.assert_allclose(model.primary.c_y, np.full(6, 20e3))
    np.testing.assert_allclose(model.primary.k_psi, np.full(6, 1000e6))
    np.testing.assert_allclose(model.primary.c_psi, np.full(6, 20e3))
    np.testing.assert_allclose(model.secondary.k_y, np.full(2, 0.8e6))
    np.testing.assert_allclose(model.carbody.mass, [92400.0])
    np.testing.assert_allclose(model.carbody.yaw_inertia, [2.6e6])


def test_bare_numbers_are_si(doc):
    unit_model = vehicle_from_dict(copy.deepcopy(doc))
    doc["geometry"].update(r0=0.525, flange_angle=math.radians(70.0))
    doc["wheelset"].update(mass=3800, axle_load=226e3)
    doc["flange"]["rail_stiffness"] = 3e7
    doc["carbody"]["yaw_inertia"] = 2.6e6
    doc["layout"]["wheelset_x"] = [1.85, 0, -1.85]
    si_model = vehicle_from_dict(doc)
    assert float(si_model.geometry.r0) == pytest.approx(float(unit_model.geometry.r0))
    assert float(si_model.geometry.flange_angle) == pytest.approx(
        float(unit_model.geometry.flange_angle))
    np.testing.assert_allclose(si_model.wheelsets.wheel_load, unit_model.wheelsets.wheel_load)
    np.testing.assert_allclose(si_model.wheelsets.x, unit_model.wheelsets.x)
    assert float(si_model.flange.rail_stiffness) == float(unit_model.flange.rail_stiffness)


# ---------------------------------------------------------------- parse_quantity


@pytest.mark.parametrize(("value", "dimension", "expected"), [
    (0.525, "length", 0.525),
    (3800, "mass", 3800.0),
    ("1050 mm", "length", 1.05),
    ("226 kN", "force", 226e3),
    ("65 deg", "angle", math.radians(65.0)),
    ("30 MN/m", "stiffness", 30e6),
    ("30 kN/mm", "stiffness", 30e6),
    ("2.6e6 kg m2", "inertia", 2.6e6),
    ("2.6e6 kg·m²", "inertia", 2.6e6),
    ("2.6e6 kg m^2", "inertia", 2.6e6),
    ("40 t m2", "inertia", 40e3),
    ("20 kN s/m", "damping", 20e3),
    ("1000 MN m/rad", "rot_stiffness", 1e9),
    ("20 kN m s/rad", "rot_damping", 20e3),
    ("100 km/h", "speed", 100 / 3.6),
    ("11.5 t", "mass", 11500.0),
    ("5 mrad", "angle", 5e-3),
    ("2 ms", "time", 2e-3),
    ("0.05", "dimensionless", 0.05),
    ("0.05 -", "dimensionless", 0.05),
    ("  7 MM ", "length", 7e-3),
])
def test_parse_quantity(value, dimension, expected):
    assert parse_quantity(value, dimension) == pytest.approx(expected)
    assert isinstance(parse_quantity(value, dimension), float)


@pytest.mark.parametrize(("value", "dimension", "fragments"), [
    ("3800 mm", "mass", ("is a length", "expected a mass")),
    ("226 kN", "length", ("is a force", "expected a length")),
    ("30 MN m/rad", "stiffness", ("is a rot stiffness", "expected a stiffness")),
    ("0.21 m", "dimensionless", ("is a length",)),
    ("3 furlong", "length", ("unknown unit 'furlong'",)),
    ("abc", "length", ("cannot read a number",)),
    ("1050mm", "length", ("cannot read a number",)),
    (True, "mass", ("expected a number",)),
    ([1.0], "length", ("expected a number",)),
    (None, "length", ("expected a number",)),
])
def test_parse_quantity_errors(value, dimension, fragments):
    with pytest.raises(UnitError) as info:
        parse_quantity(value, dimension)
    for frag in fragments:
        assert frag in str(info.value)


def test_unit_error_is_a_value_error():
    assert issubclass(UnitError, ValueError)
