"""Derailment-safety indicators (wheelrail.analysis.safety): Nadal's limit, Y/Q sign convention,
Prud'homme, climb_risk, and the quasi-static check that the simulator's flange contact with
eq. (18) load redistribution reproduces Nadal's limit at tread unloading.

Wheel index 0 = j = 1 = right wheel (y = -b, side s = -1), index 1 = j = 2 = left wheel.
"""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import wheelrail  # noqa: F401  (turns on x64)
from wheelrail import ConicalWheel, FlangeContact, TkachenkoLaw, wheelset_contact
from wheelrail.contact.flange import flange_forces, flange_sliding_velocity
from wheelrail.analysis.safety import (
    axle_lateral_force,
    check_nadal_inputs,
    climb_risk,
    nadal_limit,
    prudhomme_limit,
    wheel_y_over_q,
    y_over_q_from_contact,
)

f64 = lambda v: jnp.asarray(v, dtype=jnp.float64)
rad = math.radians

# ---------------------------------------------------------------------------------------------
# Nadal's formula
# ---------------------------------------------------------------------------------------------


def _nadal_hand(g_deg, mu):
    t = math.tan(rad(g_deg))
    return (t - mu) / (1 + mu * t)


@pytest.mark.parametrize("g_deg, mu, expected", [
    # tan 70° = 2.74748: (2.74748 - 0.36)/(1 + 0.98909) = 1.2003.  NB: not 0.8 — EN 14363's
    # 0.8 is not Nadal's value of this (γ, μ) pair.
    (70.0, 0.36, 1.2003),
    (70.0, 0.25, 1.4805),   # (2.74748 - 0.25)/1.68687
    (60.0, 0.36, 0.8451),   # (1.73205 - 0.36)/1.62354
    (45.0, 0.0, 1.0000),    # tan 45° without friction
    (75.0, 0.0, 3.7321),    # tan 75°
    (58.46, 0.36, 0.8000),  # the angle that gives 0.8 at μ = 0.36
    (70.0, 0.6090, 0.8000),  # the friction that gives 0.8 at γ = 70°
])
def test_nadal_hand_values(g_deg, mu, expected):
    assert float(nadal_limit(rad(g_deg), mu)) == pytest.approx(expected, abs=1e-3)
    assert float(nadal_limit(rad(g_deg), mu)) == pytest.approx(_nadal_hand(g_deg, mu), rel=1e-12)


def test_nadal_vectorised_and_identity():
    g = jnp.radians(jnp.array([60.0, 65.0, 70.0, 75.0]))[:, None]
    mu = jnp.array([0.0, 0.1, 0.25, 0.4])[None, :]
    lim = nadal_limit(g, mu)
    assert lim.shape == (4, 4)
    np.testing.assert_allclose(lim, jnp.tan(g - jnp.arctan(mu)), rtol=1e-12)  # tan(γ - φ)


def test_nadal_monotonic():
    mus = jnp.linspace(0.0, 0.6, 61)
    gs = jnp.radians(jnp.linspace(50.0, 80.0, 61))
    for g in gs[::10]:
        assert np.all(np.diff(np.asarray(nadal_limit(g, mus))) < 0)  # decreasing in μ
    for mu in mus[::10]:
        assert np.all(np.diff(np.asarray(nadal_limit(gs, mu))) > 0)  # increasing in γ


@pytest.mark.parametrize("g_deg, mu", [(60.0, 0.1), (70.0, 0.36), (75.0, 0.4)])
def test_nadal_gradient_matches_finite_differences(g_deg, mu):
    g = rad(g_deg)
    dg, dmu = jax.grad(nadal_limit, argnums=(0, 1))(f64(g), f64(mu))
    h = 1e-6
    fd_g = (float(nadal_limit(g + h, mu)) - float(nadal_limit(g - h, mu))) / (2 * h)
    fd_mu = (float(nadal_limit(g, mu + h)) - float(nadal_limit(g, mu - h))) / (2 * h)
    assert np.isfinite(float(dg)) and np.isfinite(float(dmu))
    assert float(dg) == pytest.approx(fd_g, rel=1e-7)
    assert float(dmu) == pytest.approx(fd_mu, rel=1e-7)
    # closed forms: d/dγ = (1 + μ²) sec²γ / (1 + μ tan γ)², d/dμ = -sec²γ / (1 + μ tan γ)²
    t, sec2 = math.tan(g), 1 / math.cos(g) ** 2
    assert float(dg) == pytest.approx((1 + mu * mu) * sec2 / (1 + mu * t) ** 2, rel=1e-10)
    assert float(dmu) == pytest.approx(-sec2 / (1 + mu * t) ** 2, rel=1e-10)
    # and under jit
    assert float(jax.jit(nadal_limit)(g, mu)) == pytest.approx(_nadal_hand(g_deg, mu), rel=1e-12)


def test_check_nadal_inputs():
    g, m = check_nadal_inputs(rad(70.0), [0.1, 0.36])
    assert g.shape == m.shape == (2,)
    with pytest.raises(ValueError, match="mu must be >= 0"):
        check_nadal_inputs(rad(70.0), -0.1)
    with pytest.raises(ValueError, match="degrees"):
        check_nadal_inputs(70.0, 0.36)
    with pytest.raises(ValueError, match=r"\(0, pi/2\)"):
        check_nadal_inputs(0.0, 0.36)
    with pytest.raises(ValueError, match=r"\(0, pi/2\)"):
        check_nadal_inputs(math.pi / 2, 0.36)
    with pytest.raises(ValueError, match="non-finite"):
        check_nadal_inputs(float("nan"), 0.36)
    with pytest.raises(TypeError, match="traced"):
        jax.jit(lambda a: check_nadal_inputs(a, 0.3)[0])(1.0)


# ---------------------------------------------------------------------------------------------
# Prud'homme and ΣY
# ---------------------------------------------------------------------------------------------


def test_prudhomme_limit():
    p0 = 226e3  # 2 x 113 kN
    assert float(prudhomme_limit(p0, alpha=1.0)) == pytest.approx(10e3 + p0 / 3, rel=1e-12)
    assert float(prudhomme_limit(p0)) == pytest.approx(0.85 * (10e3 + 226e3 / 3), rel=1e-12)
    # EN 14363 form α(10 + 2 Q0/3) kN with the wheel load Q0 = P0/2
    q0_kn = 113.0
    assert float(prudhomme_limit(p0, 1.0)) == pytest.approx(1e3 * (10 + 2 * q0_kn / 3), rel=1e-12)
    np.testing.assert_allclose(prudhomme_limit(jnp.array([180e3, 225e3])),
                               0.85 * (10e3 + jnp.array([60e3, 75e3])), rtol=1e-12)


def test_axle_lateral_force():
    y = jnp.array([[[30e3, -5e3], [-2e3, 8e3]]])  # (time, wheelset, wheel)
    np.testing.assert_allclose(axle_lateral_force(y), [[25e3, 6e3]], rtol=1e-12)


# ---------------------------------------------------------------------------------------------
# the simulator's contact, shared set-up (close to tests/test_contact.py)
# ---------------------------------------------------------------------------------------------

R0, B, CON, CLEAR, DR, OFFSET = 0.525, 0.79, 0.2, 0.010, 0.012, 0.04
KR, WIDTH, VREG = 30e6, 0.0005, 0.01
Q, V = 113000.0, 30.0
DELTA1 = math.atan(CON)
_C = {"a": 1.125, "b": 0.9, "c": 0.0022222222, "d": 1.0, "e": 1.0, "g": 1.0}
LAW = TkachenkoLaw(psi0=f64(0.25),
                   ax=f64(_C["a"]), bx=f64(_C["b"]), cx=f64(_C["c"]), dx=f64(_C["d"]),
                   ex=f64(_C["e"]), gx=f64(_C["g"]),
                   ay=f64(_C["a"]), by=f64(_C["b"]), cy=f64(_C["c"]), dy=f64(_C["d"]),
                   ey=f64(_C["e"]), gy=f64(_C["g"]))


def _geom(gamma2):
    return ConicalWheel(r0=f64(R0), b=f64(B), conicity=f64(CON), flange_clearance=f64(CLEAR),
                        flange_angle=f64(gamma2), flange_dr=f64(DR), flange_offset=f64(OFFSET))


def _flange(f0):
    return FlangeContact(f0=f64(f0), rail_stiffness=f64(KR), onset_width=f64(WIDTH),
                         v_reg=f64(VREG))


@jax.jit
def _contact(geom, flange, y, psi, vy, vpsi, omega):
    a1 = lambda v: jnp.atleast_1d(f64(v))
    return wheelset_contact(geom, LAW, flange, a1(Q), V, a1(y), a1(psi), a1(vy), a1(vpsi),
                            a1(omega))


def test_y_over_q_sign_convention_mirrored():
    geom, fl = _geom(rad(70.0)), _flange(0.25)
    state = (-(CLEAR + 0.003), -0.004, 0.02, 0.03, V / R0)  # right wheel flanging
    y, psi, vy, vpsi, om = state
    c = _contact(geom, fl, y, psi, vy, vpsi, om)
    m = _contact(geom, fl, -y, -psi, -vy, -vpsi, om)     # mirror: left wheel flanging
    yq_c = np.asarray(y_over_q_from_contact(c, f64([Q]), rad(70.0)))[0]
    yq_m = np.asarray(y_over_q_from_contact(m, f64([Q]), rad(70.0)))[0]
    # the flanging wheel is pushed against its rail: positive Y/Q, and the rail's force on
    # it points to the track centre (+y for the right wheel)
    assert float(c.N2[0, 0]) > 0 and float(c.N2[0, 1]) == 0.0
    assert float(c.Y[0, 0]) > 0 and yq_c[0] > 0.3
    # the other wheel of the mirror has the same Y/Q (both wheels swap)
    np.testing.assert_allclose(yq_m[::-1], yq_c, rtol=1e-9)
    # per-wheel function agrees with the contact-based one, and the single-wheel form
    np.testing.assert_allclose(wheel_y_over_q(c.Y, Q)[0], yq_c, rtol=1e-12)
    assert float(wheel_y_over_q(c.Y[0, 0], Q, wheel=1)) == pytest.approx(yq_c[0], rel=1e-12)
    assert float(wheel_y_over_q(m.Y[0, 1], Q, wheel=2)) == pytest.approx(yq_c[0], rel=1e-9)
    # centred pure rolling: each tread normal pushes its wheel towards the centre by
    # N1 sin δ1 = Q tan δ1, i.e. Y/Q = +γ on both wheels
    c0 = _contact(geom, fl, 0.0, 0.0, 0.0, 0.0, V / R0)
    np.testing.assert_allclose(y_over_q_from_contact(c0, Q, rad(70.0))[0], [CON, CON], rtol=1e-12)
    # static and contact-rebuilt vertical force agree while the tread is loaded (eq. 18)
    yq_z = y_over_q_from_contact(c, f64([Q]), rad(70.0), tread_angle=DELTA1, vertical="contact")
    np.testing.assert_allclose(yq_z[0], yq_c, rtol=1e-10)
    with pytest.raises(ValueError, match="tread_angle"):
        y_over_q_from_contact(c, Q, rad(70.0), vertical="contact")
    with pytest.raises(ValueError, match="wheel must be"):
        wheel_y_over_q(1.0, 1.0, wheel=0)


# ---------------------------------------------------------------------------------------------
# quasi-static Nadal check
# ---------------------------------------------------------------------------------------------


def test_flange_forces_ratio_is_nadal():
    """flange.py alone: with the flange point sliding DOWN the rail (v_s < 0, pure in-plane
    sliding v_x = 0) the rail's force on the wheel has |lateral|/vertical = Nadal, for any
    penetration; sliding UP (v_s > 0) gives (tan γ + μ)/(1 − μ tan γ)."""
    for g_deg in (60.0, 65.0, 70.0, 75.0):
        for f0 in (0.1, 0.25, 0.4):
            g = rad(g_deg)
            s = -1.0  # right wheel
            for v_s, expected in ((-1.0, _nadal_hand(g_deg, f0)),
                                  (1.0, (math.tan(g) + f0) / (1 - f0 * math.tan(g)))):
                n2, sx, ss = flange_forces(_flange(f0), f64(0.004), f64(g), f64(0.0), f64(v_s))
                h2 = -s * (n2 * math.sin(g) - ss * math.cos(g))
                fz2 = n2 * math.cos(g) + ss * math.sin(g)
                assert float(sx) == 0.0 and (float(ss) > 0) == (v_s < 0)
                assert float(h2) == pytest.approx(KR * (0.004 - WIDTH / 2), rel=1e-12)
                if fz2 > 0:
                    assert float(-s * h2 / fz2) == pytest.approx(expected, rel=1e-3)
                else:  # tan γ > 1/μ: upward sliding friction pulls the wheel down
                    assert f0 * math.tan(g) > 1 and v_s > 0


def _unloading_state(g_deg, f0, psi, omega, n1_frac=0.005, mirror=False):
    """Bisection on the lateral shift towards the right rail (left with mirror) until the
    flanging wheel's tread carries only ``n1_frac`` of Q (eq. 18: N1 -> 0)."""
    geom, fl = _geom(rad(g_deg)), _flange(f0)
    sgn = -1.0 if mirror else 1.0
    j = 1 if mirror else 0
    lo, hi = CLEAR, CLEAR + 0.06  # |y|: flange onset ... 60 mm penetration
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        c = _contact(geom, fl, -sgn * mid, sgn * psi, 0.0, 0.0, omega)
        if float(c.N1[0, j]) > n1_frac * Q:
            lo = mid
        else:
            hi = mid
    c = _contact(geom, fl, -sgn * lo, sgn * psi, 0.0, 0.0, omega)
    assert float(c.N1[0, j]) == pytest.approx(n1_frac * Q, rel=1e-6)
    return geom, fl, c, j


# positive angle of attack of the right wheel: yaw towards the right rail (ψ < 0); the
# rolling flange point ahead of the axle then slides down the rail (v_s < 0)
PSI_AOA = -0.01


@pytest.mark.parametrize("g_deg", [60.0, 65.0, 70.0, 75.0])
@pytest.mark.parametrize("f0", [0.1, 0.25, 0.4])
def test_quasi_static_tread_unloading_reproduces_nadal(g_deg, f0):
    g = rad(g_deg)
    omega = V * math.cos(PSI_AOA) / (R0 + DR)  # v_x = 0 at the flange: pure in-plane sliding
    _, _, c, _ = _unloading_state(g_deg, f0, PSI_AOA, omega)
    # the flange point of the right wheel slides down the rail, friction on the wheel acts up
    v_x, v_s, _ = flange_sliding_velocity(-1.0, V, PSI_AOA, 0.0, 0.0, omega, R0 + DR, g,
                                          -(B - OFFSET))
    assert abs(float(v_x)) < 1e-12 and float(v_s) < -0.2
    assert float(c.Ss2[0, 0]) > 0
    assert float(c.Ss2[0, 0] / c.N2[0, 0]) == pytest.approx(f0, rel=1e-3)
    yq = float(y_over_q_from_contact(c, f64([Q]), g)[0, 0])
    nadal = _nadal_hand(g_deg, f0)
    assert yq == pytest.approx(nadal, rel=0.05)  # the brief's tolerance
    assert yq == pytest.approx(nadal, rel=0.01)  # actual: −0.5 % (the tread still bears 0.5 % Q)
    # mirror image: the left wheel at the same point has the same Y/Q
    _, _, m, jm = _unloading_state(g_deg, f0, PSI_AOA, omega, mirror=True)
    assert float(y_over_q_from_contact(m, f64([Q]), g)[0, jm]) == pytest.approx(yq, rel=1e-6)


def test_tread_unloading_converges_to_nadal_as_n1_vanishes():
    g_deg, f0 = 70.0, 0.36
    omega = V * math.cos(PSI_AOA) / (R0 + DR)
    errs = []
    for frac in (0.05, 0.01, 0.002):
        _, _, c, _ = _unloading_state(g_deg, f0, PSI_AOA, omega, n1_frac=frac)
        errs.append(abs(float(y_over_q_from_contact(c, f64([Q]), rad(g_deg))[0, 0])
                        / _nadal_hand(g_deg, f0) - 1))
    assert errs[0] > errs[1] > errs[2] and errs[2] < 3e-3


def test_nominal_spin_longitudinal_sliding_lowers_effective_friction():
    """With the nominal spin V/r0 the flange point also slides backward (v_x = −ω Δr): only
    the in-plane share cos ζ = v_s/|v| of the friction acts, and Y/Q at unloading is Nadal's
    limit for μ = f0 cos ζ (above Nadal's for f0: Nadal is conservative)."""
    g_deg, f0 = 70.0, 0.36
    g = rad(g_deg)
    omega = V / R0
    _, _, c, _ = _unloading_state(g_deg, f0, PSI_AOA, omega, n1_frac=0.002)
    v_x, v_s, _ = flange_sliding_velocity(-1.0, V, PSI_AOA, 0.0, 0.0, omega, R0 + DR, g,
                                          -(B - OFFSET))
    cos_zeta = float(-v_s / jnp.sqrt(v_x**2 + v_s**2 + VREG**2))
    assert 0.5 < cos_zeta < 0.95
    yq = float(y_over_q_from_contact(c, f64([Q]), g)[0, 0])
    assert yq == pytest.approx(float(nadal_limit(g, f0 * cos_zeta)), rel=5e-3)
    assert yq > _nadal_hand(g_deg, f0) * 1.05


def test_upward_sliding_unloads_at_the_larger_ratio():
    """Negative angle of attack (ψ > 0 for the right wheel): the flange point slides UP the
    rail (v_s > 0), friction on the wheel acts down the flange, and the tread unloads only at
    (tan γ + μ)/(1 − μ tan γ) — not Nadal's limit."""
    g_deg, f0 = 60.0, 0.25
    g = rad(g_deg)
    psi = 0.01
    omega = V * math.cos(psi) / (R0 + DR)
    _, _, c, _ = _unloading_state(g_deg, f0, psi, omega, n1_frac=0.002)
    assert float(c.Ss2[0, 0]) < 0
    yq = float(y_over_q_from_contact(c, f64([Q]), g)[0, 0])
    assert yq == pytest.approx((math.tan(g) + f0) / (1 - f0 * math.tan(g)), rel=0.01)


def test_wheel_lift_static_vs_contact_vertical_force():
    """Past tread unloading the model keeps pushing (no vertical DOF): Y/Q with the static
    load grows beyond Nadal, Y/Z with the rebuilt vertical force stays at Nadal's limit."""
    g_deg, f0 = 70.0, 0.25
    g = rad(g_deg)
    omega = V * math.cos(PSI_AOA) / (R0 + DR)
    geom, fl = _geom(g), _flange(f0)
    c = _contact(geom, fl, -(CLEAR + 0.012), PSI_AOA, 0.0, 0.0, omega)  # well past lift
    assert float(c.N1[0, 0]) < 1e-3 * Q
    yq_static = float(y_over_q_from_contact(c, f64([Q]), g)[0, 0])
    yq_z = float(y_over_q_from_contact(c, f64([Q]), g, tread_angle=DELTA1,
                                       vertical="contact")[0, 0])
    nadal = _nadal_hand(g_deg, f0)
    assert yq_static > 1.5 * nadal
    assert yq_z == pytest.approx(nadal, rel=2e-3)


# ---------------------------------------------------------------------------------------------
# climb_risk on synthetic signals
# ---------------------------------------------------------------------------------------------

T = np.linspace(0.0, 1.0, 10001)  # dt = 0.1 ms


def _tri(t, tc, h, peak=0.6):
    """Triangular pulse of height ``peak`` above 0.5, half-base h: above 0.8 for |t-tc| < h/2
    (duration h)."""
    return peak * np.maximum(0.0, 1.0 - np.abs(t - tc) / h)


def test_climb_risk_duration_only():
    yq = 0.5 + _tri(T, 0.2, 0.03) + _tri(T, 0.6, 0.1)
    r = climb_risk(T, yq, 0.8)  # 50 ms rule: only the 100 ms exceedance
    assert r.flagged
    assert len(r.intervals) == 1
    np.testing.assert_allclose(r.intervals[0], (0.55, 0.65), atol=1e-9)
    assert r.durations[0] == pytest.approx(0.1, abs=1e-9)
    assert r.distances is None and r.max_yq_sliding is None
    assert r.max_yq == pytest.approx(1.1, abs=1e-9)
    assert r.max_ratio_to_limit == pytest.approx(1.1 / 0.8, abs=1e-9)
    # a lower duration threshold picks both; a higher one none
    assert len(climb_risk(T, yq, 0.8, min_duration=0.02).intervals) == 2
    r_none = climb_risk(T, yq, 0.8, min_duration=0.2)
    assert not r_none.flagged and r_none.intervals == []
    assert r_none.max_yq == pytest.approx(1.1, abs=1e-9)


def test_climb_risk_distance_criterion():
    yq = 0.5 + _tri(T, 0.2, 0.03) + _tri(T, 0.6, 0.1)
    # 30 m/s: 30 ms = 0.9 m, 100 ms = 3 m -> the long one only (either rule)
    r = climb_risk(T, yq, 0.8, speed=30.0)
    assert len(r.intervals) == 1
    assert r.distances[0] == pytest.approx(3.0, abs=1e-6)
    # 2 m mean of a triangle of half-base 0.1 s at 30 m/s (window 1/15 s) centred on its peak
    w = 2.0 / 30.0
    assert r.max_yq_sliding == pytest.approx(0.5 + 0.6 * (1 - w / 4 / 0.1), abs=1e-4)
    # 100 m/s: 30 ms = 3 m > 2 m -> distance flags the short one too ("any") ...
    r_any = climb_risk(T, yq, 0.8, speed=100.0)
    assert len(r_any.intervals) == 2
    np.testing.assert_allclose(r_any.intervals[0], (0.185, 0.215), atol=1e-9)
    # ... but not when both rules must hold
    r_all = climb_risk(T, yq, 0.8, speed=100.0, combine="all")
    assert len(r_all.intervals) == 1
    # 10 m/s: 100 ms = 1 m < 2 m -> "all" flags nothing, "any" keeps the 50 ms rule
    assert not climb_risk(T, yq, 0.8, speed=10.0, combine="all").flagged
    assert len(climb_risk(T, yq, 0.8, speed=10.0).intervals) == 1
    # the same with an explicit distance array
    r_d = climb_risk(T, yq, 0.8, distance=100.0 * T)
    np.testing.assert_allclose(r_d.intervals, r_any.intervals, atol=1e-9)


def test_climb_risk_edges_and_limits():
    # starts above the limit: the interval begins at t[0]; per-sample limit
    yq = np.where(T < 0.3, 1.0, 0.5)
    r = climb_risk(T, yq, np.full_like(T, 0.8))
    assert r.flagged and r.intervals[0][0] == 0.0
    assert r.intervals[0][1] == pytest.approx(0.3, abs=1e-4)
    # ends above the limit
    r = climb_risk(T, yq[::-1], 0.8)
    assert r.intervals[0][1] == 1.0
    # a Nadal limit as the threshold
    lim = float(nadal_limit(rad(70.0), 0.36))
    assert not climb_risk(T, np.full_like(T, 1.1), lim).flagged
    with pytest.raises(ValueError, match="limit"):
        climb_risk(T, yq, -0.1)
    with pytest.raises(ValueError, match="increasing"):
        climb_risk(T[::-1], yq, 0.8)
    with pytest.raises(ValueError, match="finite"):
        climb_risk(T, np.where(T < 0.5, np.nan, 0.0), 0.8)
    with pytest.raises(ValueError, match="either distance or speed"):
        climb_risk(T, yq, 0.8, distance=T, speed=1.0)
