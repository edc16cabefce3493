"""Limit states of a run (:mod:`wheelrail.analysis.limit_states`): derailment, flange climb and
wheel lift reported, with their time, instead of ``success``.

(c) the criterion on synthetic histories (a crossing held shorter than the stated time is not
a limit state; interpolated times; ties and order); (a) runs of bundled vehicles from a start
beyond the flange clearance, through the API and ``wheelrail simulate``; (b) a sweep of the
worn locomotive at 20 and 108 m/s (issue 16: 108 m/s was reported as success with the wheelset
33 mm off centre). Short runs (2 s), few points."""

from __future__ import annotations

import csv
import json
import math

import jax.numpy as jnp
import numpy as np
import pytest

import wheelrail as wr
from wheelrail.analysis import limit_states as ls
from wheelrail.analysis import sweep as sw
from wheelrail.contact.wheelset import WheelContact
from wheelrail.io.sweep_files import sweep_csv_text, sweep_document

from helpers import run_cli


# ------------------------------------------------------------------ (c) synthetic histories

T = np.linspace(0.0, 1.0, 201)  # 5 ms samples


def _pulse(t0, t1, t=T, height=1.0):
    """+height inside (t0, t1), −height outside, with linear flanks of 1 ms."""
    return height * np.clip(np.minimum(t - t0, t1 - t) / 1e-3, -1.0, 1.0)


def test_crossing_shorter_than_the_hold_is_not_a_limit_state():
    e = _pulse(0.2025, 0.2425)  # 40 ms above
    tm, to = ls.first_held(T, e, 0.05)
    assert math.isinf(float(tm)) and math.isinf(float(to))
    tm, to = ls.first_held(T, e, 0.03)  # the same crossing, held 40 ms > 30 ms
    assert float(to) == pytest.approx(0.2025, abs=1e-9)
    assert float(tm) == pytest.approx(0.2325, abs=1e-9)


def test_first_qualifying_exceedance_and_interpolated_times():
    # a short one (20 ms), then a long one (100 ms) starting at 0.5025 s
    e = np.maximum(_pulse(0.1025, 0.1225), _pulse(0.5025, 0.6025))
    tm, t_on = ls.first_held(T, e, 0.05)
    assert float(t_on) == pytest.approx(0.5025, abs=1e-9)
    assert float(tm) == pytest.approx(0.5525, abs=1e-9)
    tm0, to0 = ls.first_held(T, e, 0.0)  # no hold: the first crossing
    assert float(tm0) == float(to0) == pytest.approx(0.1025, abs=1e-9)


def test_exceedance_at_the_record_ends():
    e = np.where(T < 0.3, 1.0, -1.0)  # exceeded from the first sample
    tm, t_on = ls.first_held(T, e, 0.1)
    assert float(t_on) == 0.0 and float(tm) == pytest.approx(0.1)
    e = np.where(T > 0.96, 1.0, -1.0)  # still exceeded at the end, but only ~40 ms
    assert math.isinf(float(ls.first_held(T, e, 0.05)[0]))
    assert float(ls.first_held(T, e, 0.02)[0]) < 1.0
    e = np.where(T > 0.5, np.nan, -1.0)  # NaN is not an exceedance
    assert math.isinf(float(ls.first_held(T, e, 0.0)[0]))


def test_per_element_holds_and_shapes():
    e = np.stack([_pulse(0.2025, 0.2425), _pulse(0.4025, 0.5025)], axis=1)[:, None, :]
    tm, _ = ls.first_held(T, e, jnp.array([[0.05, 0.05]]))
    assert tm.shape == (1, 2)
    assert math.isinf(float(tm[0, 0])) and float(tm[0, 1]) == pytest.approx(0.4525, abs=1e-9)


def _contact(pen, n1, y, nw=1):
    z = np.zeros((T.size, nw, 2))
    f = {k: z for k in WheelContact._fields}
    return WheelContact(**{**f, "penetration": pen, "N1": n1, "Y": y})


def test_the_three_criteria_on_synthetic_histories():
    model = wr.bundled_vehicle("wheelset_elastic")
    crit = ls.limit_criteria(model)
    d = crit.describe()
    assert d["flange_angle_deg"] == pytest.approx(65.0)
    assert d["flange_height_reserve_mm"] == pytest.approx(28.0 / math.tan(math.radians(65)))
    nadal = float(wr.nadal_limit(math.radians(65.0), 0.25))
    assert d["nadal_limit_at_flange_angle"] == pytest.approx(nadal)
    q = 113e3
    speed = 20.0  # 2 m take 0.1 s
    z = np.zeros((T.size, 1, 2))
    pen = z - 0.005
    # left wheel (j = 2, s = +1) pressed on its rail: Y < 0; Y/Q above Nadal for 80 ms only
    yq = np.where((T > 0.1) & (T < 0.18), 1.2 * nadal, 0.5)
    y = z.copy()
    y[:, 0, 1] = -yq * q
    n1 = z + q
    n1[:, 0, 1] = np.where((T > 0.3) & (T < 0.345), 0.0, q)  # 45 ms of lift: too short
    times = ls.limit_state_times(T, _contact(pen, n1, y), jnp.array([q]), speed, crit,
                                 geometry=model.geometry)
    state = ls.first_limit_state(ls.reduce_times(times), d)
    assert not state.reached and state.status == "success" and state.message == "success"
    # longer: climb over 0.1 s (2 m at 20 m/s), then lift over 50 ms, then derailment
    yq = np.where((T > 0.1) & (T < 0.25), 1.2 * nadal, 0.5)
    y[:, 0, 1] = -yq * q
    n1[:, 0, 1] = np.where((T > 0.3) & (T < 0.4), 0.0, q)
    pen[:, 0, 1] = np.where(T > 0.6, crit.reserve + 1e-3, -0.005)
    red = ls.reduce_times(ls.limit_state_times(T, _contact(pen, n1, y), jnp.array([q]), speed,
                                               crit, geometry=model.geometry))
    state = ls.first_limit_state(red, d)
    assert state.state == "flange_climb" and (state.wheelset, state.wheel) == (1, 2)
    assert state.t_onset == pytest.approx(0.1, abs=5e-3)
    assert state.t == pytest.approx(state.t_onset + 0.1, abs=1e-9)
    assert state.times["wheel_lift"] == pytest.approx(0.35, abs=5e-3)
    assert state.times["derailed"] == pytest.approx(0.6, abs=5e-3)
    assert state.message.startswith("flange climb at t = 0.20") and "left wheel" in state.message
    codes = ls.limit_state_codes(T, state)
    assert codes[0] == 0 and codes[T.searchsorted(0.22)] == 2 and codes[-1] == 3
    # a fixed limit (EN 14363's 0.8) instead of Nadal's
    fixed = ls.limit_criteria(model, climb_limit=0.8)
    assert "0.80" in ls.first_limit_state(
        ls.reduce_times(ls.limit_state_times(T, _contact(pen, n1, y), jnp.array([q]), speed,
                                             fixed)), fixed.describe()).message


def test_ties_go_to_the_more_severe_state():
    red = {"wheel_lift": (0.2, 0.15, 0), "derailed": (0.2, 0.2, 3),
           "flange_climb": (np.inf, np.inf, 0)}
    st = ls.first_limit_state(red)
    assert st.state == "derailed" and (st.wheelset, st.wheel) == (2, 2)
    assert st.times["flange_climb"] is None
    assert st.message.startswith("derailed at t = 0.200 s (wheelset 2, left wheel")


# ------------------------------------------------------- (a) starts beyond the flange clearance

def test_start_beyond_the_flange_clearance_is_a_limit_state():
    model = wr.bundled_vehicle("loco_2te116_worn")  # clearance 10 mm
    sol = wr.simulate(model, 20.0, 2.0, init={"ws1.y": 0.040}, n_save=401)
    assert sol.success  # the solver is happy ...
    state = wr.run_limit_state(sol, model)  # ... the wheel is 30 mm into the rail
    assert state.reached and state.status == "derailed" and state.status != "success"
    assert state.t == 0.0 and (state.wheelset, state.wheel) == (1, 2)
    assert state.message.startswith("derailed at t = 0.000 s")
    assert state.criteria["derailed_beyond_shift_mm"] == pytest.approx(20.19, abs=0.01)


def test_simulate_reports_the_limit_state(tmp_path):
    proc = run_cli(tmp_path, "simulate", "wheelset_elastic", "--speed", "20", "--t-end", "0.5",
                   "--init", "ws1.y=0.025", "--n-save", "101", "--out", "run.csv")
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    assert any(ln.startswith("status: derailed at t = 0.000 s") for ln in lines), proc.stdout
    assert "status derailed" in lines[-1] and "success" not in proc.stdout
    with open(tmp_path / "run.csv", newline="") as fh:
        rows = list(csv.reader(fh))
    assert rows[0][-1] == "limit_state"
    assert float(rows[1][-1]) == 3.0  # derailed from the first row on


# --------------------------------------------------- (b) sweep of the worn locomotive, 108 m/s

@pytest.fixture(scope="module")
def loco_sweep():
    model = wr.bundled_vehicle("loco_2te116_worn")
    return sw.run_sweep(model, {"speed": np.array([20.0, 108.0])}, 2.0, progress=False)


def test_sweep_at_108_m_s_reports_derailment_or_flange_climb(loco_sweep):
    tab = loco_sweep.table
    assert tab["status"][0] == "success" and bool(tab["success"][0])
    assert math.isnan(tab["t_limit_s"][0]) and tab["message"][0] == "success"
    assert tab["status"][1] in ("derailed", "flange_climb") and not tab["success"][1]
    t = tab["t_limit_s"][1]
    assert 0.0 < t < 1.0
    assert tab["message"][1].startswith(("derailed at t = ", "flange climb at t = "))
    assert f"{t:.3f} s" in tab["message"][1]
    assert np.isfinite(tab["max_N2"][1])  # the metrics are kept
    assert loco_sweep.n_failed == 0 and loco_sweep.n_limit_states == 1
    lines = loco_sweep.limit_state_lines()
    assert len(lines) == 1 and lines[0].startswith("speed = 108 m/s: ")
    rows = list(csv.DictReader(sweep_csv_text(loco_sweep).splitlines()))
    assert rows[1]["status"] == tab["status"][1] and rows[1]["success"] == "false"
    assert float(rows[1]["t_limit_s"]) == pytest.approx(t, rel=1e-9)
    doc = json.loads(json.dumps(sweep_document(loco_sweep)))
    assert doc["columns"]["status"] == ["success", tab["status"][1]]
    assert doc["columns"]["t_limit_s"][0] is None and doc["n_limit_states"] == 1
    assert set(doc["limit_states"]) == set(ls.LIMIT_STATES)
