"""Turnout: the facing move over a switch blade (paper, turnout section, eqs. 16-18).

Against the model's own geometry: the three phases in order, N2 + N3 continuous through phase
II, N_Σ equal to eq. (17), phase boundaries where the blade's protrusion puts them; gradients
of the peak flange force with respect to f0, the flange wear (clearance) and the speed
against central finite differences."""

from __future__ import annotations

import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import wheelrail as wr
from wheelrail.dynamics.simulation import postprocess, solve
from wheelrail.track.layout import TrackElement, build_track
from wheelrail.track.turnout import build_turnout, total_reaction
from wheelrail.jobs.turnout import default_turnout_track, run_turnout


@pytest.fixture(scope="module")
def loco():
    return wr.bundled_vehicle("loco_2te116_worn")


@pytest.mark.parametrize("speed", [10.0, 20.0])
def test_passage_three_phases(loco, speed, tmp_path):
    met = run_turnout(loco, speed, out=tmp_path)
    w1 = met["wheelsets"][0]
    assert w1["phase_sequence"] == [1, 2, 3]
    # phase II begins a little before the geometric point II (w = 0) because the stock rail
    # is deflected by the flange (p2 = N2 sin γ2 / k_r ≈ 2 mm), and ends within the transition
    tip, p2, end = met["tip_m"], met["geometric_point_II_m"], met["geometric_transition_end_m"]
    assert tip < w1["phase_II_from_m"] < p2 < w1["phase_III_from_m"] < end
    assert 0.0 < w1["peak_N2_kN"] and 0.0 < w1["peak_N3_kN"]
    assert w1["max_Y_over_Q"] < met["nadal_limit"] and not w1["climb_flagged"]
    data = np.genfromtxt(tmp_path / f"turnout_{speed:g}ms.csv", delimiter=",", names=True)
    ph = data["phase"]
    two = ph == 2
    n2, n3, ns = data["N2_kN"], data["N3_kN"], data["N_sigma_kN"]
    # continuity through phase II: no jump in N2 + N3 between samples 1 cm apart
    tot = n2 + n3
    idx = np.nonzero(two)[0]
    assert np.max(np.abs(np.diff(tot[idx[0] - 1: idx[-1] + 2]))) < 0.05 * np.max(tot)
    # N_Σ is eq. (17)
    g2 = float(loco.geometry.flange_angle)
    eta = 0.5 * math.pi - float(default_turnout_track().turnout.blade_angle)
    expect = np.sqrt(n2 ** 2 + n3 ** 2 + 2 * n2 * n3 * np.sin(g2 + eta))
    np.testing.assert_allclose(ns, expect, rtol=1e-6, atol=1e-9)
    # in phase II N2 falls while N3 rises
    assert n2[idx[-1]] < n2[idx[0]] and n3[idx[-1]] > n3[idx[0]]


def test_total_reaction_limits():
    # perpendicular normals (γ2 + η = 0): Pythagoras; parallel (γ2 + η = 90°): plain sum
    assert float(total_reaction(3.0, 4.0, 0.3, 0.5 * math.pi + 0.3)) == pytest.approx(5.0)
    assert float(total_reaction(3.0, 4.0, 0.5 * math.pi, 0.5 * math.pi)) == pytest.approx(7.0)


def test_protrusion_is_c1_and_bounded():
    to = build_turnout("1/11-R65", tip=100.0, side="right")
    s = jnp.linspace(95.0, 110.0, 3001)
    w = np.asarray(to.protrusion(s))
    dw = np.asarray(jax.vmap(jax.grad(to.protrusion))(s))
    assert w[-1] == pytest.approx(float(to.tau2)) and np.all(np.diff(w) >= -1e-15)
    dwf = jax.grad(to.protrusion)
    for knot in (100.0, 100.0 + float(to.transition)):  # slope continuous at the joints
        assert abs(float(dwf(knot - 1e-7)) - float(dwf(knot + 1e-7))) < 1e-6
    assert np.all(np.isfinite(dw))
    assert float(to.protrusion(100.0)) == pytest.approx(-float(to.tau1))


def test_bad_turnout_input():
    with pytest.raises(ValueError, match="unknown turnout standard"):
        build_turnout("1/5-XX", tip=1.0)
    with pytest.raises(ValueError, match="side"):
        build_turnout("1/11-R65", tip=1.0, side="up")
    with pytest.raises(ValueError, match="tau1"):
        build_turnout("1/11-R65", tip=1.0, tau1=-1.0)


def _peak_flange_force(loco, f0, clearance, speed, x_lead):
    """Smooth maximum (log-sum-exp, 1 kN scale) of N2 + N3 of the leading wheelset's blade-
    side wheel over a short passage, constant-step solve."""
    to = build_turnout("1/11-R65", tip=40.0, side="right")
    trk = build_track([TrackElement("curve", 200.0, radius=600.0, cant=0.10)], s_rail=1.6,
                      turnout=to)
    m = eqx.tree_at(lambda mm: (mm.flange.f0, mm.geometry.flange_clearance), loco,
                    (f0, clearance))
    ts = jnp.linspace(0.0, 4.5, 181)  # fixed grid: the speed moves the vehicle, not the grid
    y0 = m.initial_state(speed, **{"bogie1.y": -0.01, "ws1.y": -0.012, "ws2.y": -0.01,
                                   "ws3.y": -0.008})
    raw = solve(m, speed, y0, ts, solver="tsit5", fixed_dt=1e-3, track=trk, s0=-x_lead)
    _, _, _, _, con = postprocess(m, speed, raw.ys, ts, trk, -x_lead)
    n = (con.N2[:, 0, 0] + con.N3[:, 0, 0]) / 1e3
    return jax.scipy.special.logsumexp(n) * 1.0


@pytest.mark.slow
def test_peak_flange_force_gradients_match_finite_differences(loco):
    p0 = jnp.array([0.25, 0.010, 10.0])  # f0, flange clearance (wear) [m], speed [m/s]
    xl = float(np.max(np.asarray(loco.assemble().ws_x)))
    f = jax.jit(lambda p: _peak_flange_force(loco, p[0], p[1], p[2], xl))
    g = np.asarray(jax.jit(jax.grad(lambda p: _peak_flange_force(loco, p[0], p[1], p[2], xl)))(p0))
    steps = np.array([1e-5, 1e-8, 1e-5])
    fd = np.array([(float(f(p0.at[i].add(h))) - float(f(p0.at[i].add(-h)))) / (2 * h)
                   for i, h in enumerate(steps)])
    assert np.all(np.isfinite(g)) and np.all(np.abs(fd) > 0)
    np.testing.assert_allclose(g, fd, rtol=2e-4)


@pytest.mark.parametrize("g3_deg", [60.0, 65.0, 72.0])
@pytest.mark.parametrize("f0", [0.15, 0.3])
def test_wheel_pressed_on_blade_climbs_at_nadal(g3_deg, f0):
    """Quasi-static: the right wheel's flange pressed on the blade only (stock rail recessed),
    with a positive angle of attack and no longitudinal sliding (pure sliding down the
    blade face). The tread unloads (eq. 18, N1 -> 0) when Y/Q reaches Nadal's limit for the
    blade angle γ3 and f0, within 5 %; the climb-risk indicator flags it."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).parent))
    from test_safety import B, CLEAR, DR, LAW, OFFSET, Q, R0, V, _flange, _geom  # noqa: F401

    from wheelrail.contact.wheelset import wheelset_contact
    from wheelrail.analysis.safety import climb_risk, nadal_limit, y_over_q_from_contact

    g3 = math.radians(g3_deg)
    geom, fl = _geom(math.radians(70.0)), _flange(f0)
    psi = -0.01
    omega = V * math.cos(psi) / (R0 + DR)
    a1 = lambda v: jnp.atleast_1d(jnp.asarray(v, dtype=float))  # noqa: E731
    blade = (jnp.array([[0.004, -1.0]]), jnp.array([[1.0, 0.0]]), jnp.asarray(g3),
             jnp.asarray(30e6))

    @jax.jit
    def contact(shift):
        return wheelset_contact(geom, LAW, fl, a1(Q), V, a1(-shift), a1(psi), a1(0.0), a1(0.0),
                                a1(omega), blade=blade)

    lo, hi = CLEAR - 0.004, CLEAR + 0.06
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if float(contact(mid).N1[0, 0]) > 0.005 * Q:
            lo = mid
        else:
            hi = mid
    c = contact(lo)
    assert float(c.N2[0, 0]) == 0.0 and float(c.N3[0, 0]) > 0.0
    yq = float(y_over_q_from_contact(c, jnp.asarray([Q]), g3)[0, 0])
    limit = float(nadal_limit(g3, f0))
    assert yq == pytest.approx(limit, rel=0.05), (yq, limit)
    # the indicator: a ramp of the lateral push through the limit is flagged
    t = np.linspace(0, 1, 201)
    risk = climb_risk(t, yq * (0.5 + t), limit, min_duration=0.05)
    assert risk.flagged


def test_cli_turnout(tmp_path, capsys):
    from wheelrail.cli import main

    rc = main(["turnout", "loco_2te116_worn", "--speed", "20", "--out", str(tmp_path)])
    out = capsys.readouterr().out
    assert rc == 0 and "I -> II -> III" in out and "Nadal" in out
    for ext in ("csv", "json", "png"):
        assert (tmp_path / f"turnout_20ms.{ext}").exists()
    bad = tmp_path / "no_turnout.toml"
    bad.write_text('[track]\ngauge = "1520 mm"\n[[element]]\nkind = "straight"\nlength = "500 m"\n')
    rc = main(["turnout", "loco_2te116_worn", "--speed", "20", "--track", str(bad)])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and "turnout" in err and "\n" not in err
