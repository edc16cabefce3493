"""Nonlinear critical speed (decreasing-speed sweep from a large perturbation, vmapped over
speeds, refined by bisection), stability map, figures and the ``critical-speed`` command."""

import json

import numpy as np
import pytest

import wheelrail as wr
from wheelrail import cli
from wheelrail.analysis import critical_speed as N
from wheelrail.plotting.critical_speed import plot_bifurcation, plot_stability_map


@pytest.fixture(scope="module")
def loco():
    return wr.bundled_vehicle("loco_2te116_worn")


@pytest.fixture(scope="module")
def elastic():
    return wr.bundled_vehicle("wheelset_elastic")


@pytest.fixture(scope="module")
def elastic_result(elastic):
    return N.nonlinear_critical_speed(elastic, v_max=44.0, v_min=28.0, n_speeds=9, t_end=20.0,
                                      tol=0.1)


def test_bad_input_is_refused(elastic):
    with pytest.raises(ValueError, match="v_min < v_max"):
        N.nonlinear_critical_speed(elastic, v_max=20.0, v_min=20.0)
    with pytest.raises(ValueError, match="v_min < v_max"):
        N.nonlinear_critical_speed(elastic, v_max=20.0, v_min=30.0)
    with pytest.raises(ValueError, match="at least 2 speeds"):
        N.nonlinear_critical_speed(elastic, v_max=40.0, v_min=30.0, n_speeds=1)
    with pytest.raises(ValueError, match="window"):
        N.nonlinear_critical_speed(elastic, v_max=40.0, v_min=30.0, t_end=10.0, window=6.0)
    with pytest.raises(ValueError, match="kick"):
        N.amplitude_sweep(elastic, [30.0], kick=-0.01)


def test_worn_locomotive_hunts_at_30_not_at_20(loco):
    """The paper's case: hunting (a limit cycle in flange contact) at 30 m/s, decay at 20 m/s."""
    sw = N.amplitude_sweep(loco, [20.0, 30.0], t_end=30.0)
    assert list(sw["persistent"]) == [False, True]
    assert sw["amplitude"][1] > 0.010  # beyond the 10 mm flange clearance: flange contact
    assert sw["amplitude"][1] == pytest.approx(sw["amplitude_prev"][1], rel=1e-3)
    assert sw["amplitude"][0] < 2e-4


def test_elastic_wheelset_nonlinear_at_or_below_linear(elastic_result):
    r = elastic_result
    assert r.found, r.message
    lo, hi = r.bracket
    assert 0 < hi - lo <= 0.1 + 1e-12  # resolved to the requested tolerance
    assert r.speed == hi
    # the bracket ends were classified as such by runs at exactly those speeds
    by_speed = dict(zip(np.round(r.speeds, 9), r.persistent))
    assert by_speed[round(hi, 9)] and not by_speed[round(lo, 9)]
    assert r.linear_speed == pytest.approx(36.64, abs=0.05)
    assert r.speed <= r.linear_speed + 0.1
    assert r.speed > 30.0
    # sweep speeds are decreasing in the branch, with the bisection runs inside the bracket
    assert np.all(np.diff(r.speeds) <= 0)
    assert {"sweep", "bisection"} == set(r.stage)
    doc = json.loads(json.dumps(r.as_dict()))
    assert doc["bracket_m_s"] == [lo, hi] and doc["linear_critical_speed_m_s"] == r.linear_speed


@pytest.fixture(scope="module")
def worn_result(loco):
    """The worn locomotive's nonlinear critical speed (every mode counts), 22-34 m/s."""
    return N.nonlinear_critical_speed(loco, v_max=34.0, v_min=22.0, n_speeds=7, t_end=40.0,
                                      tol=0.1)


@pytest.mark.slow
def test_worn_locomotive_subcritical_hopf(worn_result):
    """Flange contact keeps the worn locomotive hunting well below its linear critical speed
    (subcritical Hopf bifurcation): measured 27.44-27.50 m/s against 31.83 m/s."""
    r = worn_result
    assert r.found, r.message
    assert r.bracket[1] - r.bracket[0] <= 0.1 + 1e-12
    assert r.linear_speed == pytest.approx(31.83, abs=0.05)
    assert r.speed < r.linear_speed - 2.0
    assert 20.0 < r.speed < 30.0  # hunting at 30 m/s, none at 20 m/s


@pytest.fixture(scope="module")
def loco_new():
    return wr.bundled_vehicle("loco_2te116_new")


def test_mode_shapes_separate_carbody_from_bogie_hunting(loco, loco_new):
    """Eigenvector participation: the new-wheel locomotive's first instability (0.41 Hz at
    15.6 m/s) is a carbody mode (the body moves at the pivots more than ws1), the worn one's
    hunting at 40 m/s is the bogie's (ratio ~0.1); with mode="bogie" the linear critical speed
    of the new wheels is its bogie hunting at 43 m/s."""
    from wheelrail.dynamics.stability import carbody_ratio, jacobian

    def least_damped(model, v):
        lam, vec = np.linalg.eig(np.asarray(jacobian(model, v)))
        i = int(np.argmax(np.where(np.abs(lam.imag) > 1e-6, lam.real, -np.inf)))
        return lam[i], float(carbody_ratio(model, vec[:, i]))

    lam, r = least_damped(loco_new, 20.0)
    assert lam.real > 0 and r > 1.0
    lam, r = least_damped(loco, 40.0)
    assert lam.real > 0 and r < 0.2
    any_mode = wr.critical_speed(loco_new, v_min=5.0, v_max=80.0)
    bogie = wr.critical_speed(loco_new, v_min=5.0, v_max=80.0, mode="bogie")
    assert any_mode.speed == pytest.approx(15.62, abs=0.05) and any_mode.frequency < 0.5
    assert bogie.speed == pytest.approx(43.05, abs=0.1) and bogie.frequency > 1.0
    worn = wr.critical_speed(loco, v_min=5.0, v_max=80.0, mode="bogie")
    assert worn.speed == pytest.approx(31.83, abs=0.05)  # worn: the first mode is the bogie's
    assert wr.critical_speed(wr.bundled_vehicle("wheelset_elastic"), mode="bogie").speed == \
        pytest.approx(36.64, abs=0.05)  # no carbody: every mode counts
    with pytest.raises(ValueError, match="mode"):
        wr.critical_speed(loco, mode="carbody")


def test_vehicles_without_ws1_or_carbody():
    """A rigid bogie has no wheelset states and no carbody: every mode is the running gear's,
    and the sweep runs on its own signal."""
    from wheelrail.dynamics.stability import carbody_ratio

    bogie = wr.bundled_vehicle("bogie_rigid_3axle")
    assert "ws1.y" not in bogie.state_names()
    assert carbody_ratio(bogie, np.ones((2, bogie.n_state))).tolist() == [0.0, 0.0]
    a = wr.critical_speed(bogie, v_min=5.0, v_max=80.0)
    b = wr.critical_speed(bogie, v_min=5.0, v_max=80.0, mode="bogie")
    assert a.found == b.found and (not a.found or a.speed == pytest.approx(b.speed))
    sw = N.amplitude_sweep(bogie, [20.0], t_end=6.0, signal="bogie1.y", kick=0.005,
                           mode="bogie")
    assert np.isfinite(sw["amplitude"][0]) and sw["carbody_ratio"][0] == 0.0


def test_limit_cycles_are_classified_by_carbody_participation(loco_new):
    """New wheels: at 20 m/s a large carbody limit cycle (ratio > 1, ~0.5 Hz) that mode="bogie"
    does not count; at 50 m/s bogie hunting (ratio < 0.5, > 1 Hz) that it does."""
    sw = N.amplitude_sweep(loco_new, [20.0, 50.0], t_end=40.0, mode="bogie")
    assert sw["amplitude"][0] > 5e-3 and sw["carbody_ratio"][0] > 1.0
    assert 0.3 < sw["frequency"][0] < 0.7
    assert sw["carbody_ratio"][1] < 0.5 and sw["frequency"][1] > 1.0
    assert list(sw["persistent"]) == [False, True]
    sw_any = N.amplitude_sweep(loco_new, [20.0], t_end=40.0)
    assert bool(sw_any["persistent"][0])


@pytest.mark.slow
def test_worn_hunts_at_a_lower_speed_than_new_bogie_hunting(worn_result, loco_new):
    """Issue 6: by bogie hunting the worn locomotive is the less stable (measured 27.50 against
    44.31 m/s); the new wheels' carbody cycles (16-28 m/s) are reported, not counted."""
    new = N.nonlinear_critical_speed(loco_new, v_max=50.0, v_min=36.0, n_speeds=8, t_end=40.0,
                                     mode="bogie", linear=False)
    assert new.found, new.message
    assert 43.0 < new.speed < 46.0 and new.bracket[1] - new.bracket[0] <= 0.1 + 1e-12
    assert np.all(new.carbody_ratios[new.persistent] < 0.5)
    # the worn locomotive's cycles are all the running gear's (so mode="bogie" would give the
    # same speed; the run of worn_result, with every mode counted, is reused)
    worn = worn_result
    assert worn.found and worn.speed < new.speed - 10.0
    assert np.all(worn.carbody_ratios[worn.persistent] < 0.5)
    doc = json.loads(json.dumps(new.as_dict()))
    assert doc["mode"] == "bogie" and "carbody_ratio" in doc["branch"][0]


def test_plot_bifurcation(elastic_result, tmp_path):
    from wheelrail.plotting.figures import save

    fig = plot_bifurcation(elastic_result)
    labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert any("linear critical" in s for s in labels)
    assert any("nonlinear critical" in s for s in labels)
    save(fig, tmp_path / "b.png")
    assert (tmp_path / "b.png").stat().st_size > 1000


def test_stability_map_linear(elastic, tmp_path):
    from wheelrail.plotting.figures import save

    smap = N.stability_map(elastic, np.linspace(20.0, 60.0, 9), [0.04, 0.05, 0.08])
    assert smap.max_real.shape == (3, 9)
    # more conicity, lower critical speed; the curve sits where max Re λ changes sign
    assert np.all(np.diff(smap.linear_curve) < 0)
    assert smap.linear_curve[1] == pytest.approx(36.64, abs=0.1)
    for i, vc in enumerate(smap.linear_curve):
        assert np.all(smap.max_real[i, smap.speeds < vc - 0.5] < 0)
        assert np.all(smap.max_real[i, smap.speeds > vc + 0.5] > 0)
    save(plot_stability_map(smap), tmp_path / "m.png")
    assert (tmp_path / "m.png").stat().st_size > 1000


@pytest.mark.slow
def test_stability_map_with_limit_cycles(elastic, elastic_result):
    """One batch over the (speed, conicity) grid, then the conicities bisected together: the
    map's nonlinear speed at the vehicle's own conicity (0.05) is the one of
    nonlinear_critical_speed with the same settings, within the tolerances."""
    smap = N.stability_map(elastic, [30.0, 34.0, 38.0, 42.0], [0.05, 0.08], nonlinear=True,
                           t_end=20.0, tol=0.1)
    assert smap.amplitude.shape == (2, 4)
    lo, hi = smap.nonlinear_bracket[0]
    assert 34.0 <= lo < hi <= 38.0 and hi - lo <= 0.1 + 1e-12
    assert smap.nonlinear_curve[0] == hi
    ref = elastic_result  # nonlinear_critical_speed of the same vehicle (conicity 0.05)
    assert abs(hi - ref.speed) <= 0.2 + 1e-12, (hi, ref.speed, ref.settings)
    # more conicity, lower nonlinear critical speed; 0.08 already hunts at the lowest speed
    assert smap.persistent[1, 0] and np.isnan(smap.nonlinear_curve[1])
    doc = json.loads(json.dumps(smap.as_dict(), allow_nan=True))
    assert doc["mode"] == "any" and len(doc["nonlinear_bracket_m_s"]) == 2
    assert plot_stability_map(smap) is not None


# ------------------------------------------------------------------------------ command line

def test_cli_critical_speed_writes_json_and_figure(tmp_path, capsys):
    out = tmp_path / "cs"
    rc = cli.main(["critical-speed", "wheelset_elastic", "--method", "sweep", "--v-min", "30",
                   "--v-max", "42", "--n",
                   "4", "--t-end", "12", "--tol", "1", "--out", str(out), "--quiet",
                   "--mode", "bogie"])
    assert rc == 0
    text = capsys.readouterr().out
    assert "nonlinear critical speed" in text and "linear" in text
    doc = json.loads((out / "critical_speed.json").read_text())
    lo, hi = doc["bracket_m_s"]
    assert doc["found"] and hi - lo <= 1.0 and doc["mode"] == "bogie"
    assert doc["linear_critical_speed_m_s"] == pytest.approx(36.64, abs=0.05)
    assert (out / "bifurcation.png").stat().st_size > 1000


@pytest.mark.parametrize("argv, message", [
    (["--v-min", "40", "--v-max", "30"], "--v-min, --v-max: need v-min < v-max"),
    (["--v-min", "30", "--v-max", "30"], "need v-min < v-max"),
    (["--n", "1"], "--n: need at least 2 speeds"),
    (["--v-min", "-3"], "--v-min"),
    (["--t-end", "10", "--window", "6"], "--window"),
])
def test_cli_critical_speed_bad_input_is_one_line(tmp_path, capsys, argv, message):
    out = tmp_path / "o"
    try:
        rc = cli.main(["critical-speed", "wheelset_elastic", "--out", str(out), *argv])
    except SystemExit as exc:  # argparse's own one-line error
        rc = exc.code
    assert rc == 2
    err = capsys.readouterr().err.strip()
    assert message in err and "\n" not in err and "error" in err
    assert not out.exists()


def test_job_refuses_a_map_without_conicity_before_computing(tmp_path):
    """The stability map needs a conical wheel: refused at once, nothing written."""
    from wheelrail.jobs.critical_speed import run_critical_speed

    out = tmp_path / "o"
    with pytest.raises(wr.InputError, match="no conicity"):
        run_critical_speed("loco_2te116_worn_profile", out, with_map=True)
    assert not out.exists()


def test_cli_critical_speed_unknown_vehicle(tmp_path, capsys):
    assert cli.main(["critical-speed", "no_such_vehicle", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("wheelrail: error: VEHICLE") and "\n" not in err


def test_bracket_is_resolved_only_when_both_runs_have_settled(elastic_result):
    """The bracket's two runs: a limit cycle whose envelope still changes, or a decaying run
    still above the threshold, makes the bracket UNRESOLVED (said in the message and JSON)."""
    res = elastic_result
    lo, hi = res.bracket
    runs = {float(v): (a, p, h) for v, a, p, h in zip(res.speeds, res.amplitudes,
                                                     res.amplitudes_prev, res.persistent)}
    a, p, h = runs[hi]
    settled_hi = bool(h) and abs(a - p) <= N.SETTLE_TOL * a
    a, p, h = runs[lo]
    settled_lo = (not h) and a <= res.settings["amplitude_threshold"]
    assert res.bracket_resolved == (settled_hi and settled_lo)
    assert res.message.startswith("UNRESOLVED") == (not res.bracket_resolved)
    assert res.as_dict()["bracket_resolved"] == res.bracket_resolved


def test_unsettled_runs_are_named():
    st = N._settings(wr.bundled_vehicle("wheelset_elastic"), 20.0, None, None, 1e-3, 0.02, None,
                     None, 1e-6, 1e-8, 200_000, "ws1.y")
    assert N._unsettled(30.0, 5e-3, 5e-3, True, st) == ""
    assert "still changes" in N._unsettled(30.0, 5e-3, 4e-3, True, st)
    assert N._unsettled(30.0, 5e-4, 9e-4, False, st) == ""
    assert "still at 2.000 mm" in N._unsettled(30.0, 2e-3, 3e-3, False, st)
