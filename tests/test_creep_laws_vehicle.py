"""Creep laws selectable in the vehicle file: Kalker's linear law from the Hertz ellipse, and
Tkachenko's law with its initial slopes scaled to Kalker's; linear and nonlinear results on one
model."""

import tomllib
from pathlib import Path

import numpy as np
import pytest

import wheelrail as wr
from wheelrail.contact.hertz import KalkerLinear, hertz_ellipse, kalker_stiffness, relative_curvatures

ELASTIC = Path(__file__).resolve().parents[1] / "src" / "wheelrail" / "data" / "vehicles" / "wheelset_elastic.toml"


def _doc():
    return tomllib.loads(ELASTIC.read_text())


def _kalker_by_hand(q_tread, r0=0.525, r_rail=0.3, e=210e9, nu=0.28):
    a_c, b_c = relative_curvatures(r0, np.inf, r_rail)
    a, b, _ = hertz_ellipse(q_tread, a_c, b_c, E=e, nu=nu)
    return kalker_stiffness(a, b, e / (2 * (1 + nu)), nu)[:2]


def test_kalker_linear_law_from_file():
    doc = _doc()
    doc["creep"] = {"law": "kalker_linear", "E": "210 GPa", "nu": 0.28, "rail_head_radius": "300 mm"}
    model = wr.vehicle_from_dict(doc)
    assert isinstance(model.creep, KalkerLinear)
    q1 = 113e3 * np.sqrt(1 + 0.05**2)
    f11, f22 = _kalker_by_hand(q1)
    assert float(model.creep.f11) == pytest.approx(float(f11), rel=1e-9)
    assert 5e6 < float(model.creep.f11) < 2e7  # the order of magnitude of the literature


def test_tkachenko_scaled_to_kalker_has_kalker_slopes():
    doc = _doc()
    doc["creep"]["scale_to_kalker"] = True
    model = wr.vehicle_from_dict(doc)
    q1 = 113e3 * np.sqrt(1 + 0.05**2)
    f11, f22 = _kalker_by_hand(q1)
    sx, sy = model.creep.slopes()
    assert float(q1 * model.creep.psi0 * sx) == pytest.approx(float(f11), rel=1e-9)
    assert float(q1 * model.creep.psi0 * sy) == pytest.approx(float(f22), rel=1e-9)


def test_linear_and_nonlinear_laws_share_the_linear_critical_speed():
    """Same initial slopes -> same linearised model -> same critical speed; at large amplitude
    the nonlinear law saturates and the runs differ."""
    lin_doc, non_doc = _doc(), _doc()
    lin_doc["creep"] = {"law": "kalker_linear"}
    non_doc["creep"]["scale_to_kalker"] = True
    lin, non = wr.vehicle_from_dict(lin_doc), wr.vehicle_from_dict(non_doc)
    c_lin, c_non = wr.critical_speed(lin, v_min=5, v_max=150), wr.critical_speed(non, v_min=5, v_max=150)
    assert c_lin.found and c_non.found
    assert c_lin.speed == pytest.approx(c_non.speed, rel=1e-3)
    big = {"ws1.y": 0.006, "ws1.psi": 0.004}
    a = wr.simulate(lin, 20.0, 1.0, init=big)
    b = wr.simulate(non, 20.0, 1.0, init=big)
    assert a.success and b.success
    assert float(np.max(np.abs(np.asarray(a.y) - np.asarray(b.y)))) > 1e-4
