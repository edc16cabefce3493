"""Flange contact, eqs. (11)-(13), and the smooth helpers, checked against hand formulas."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import wheelrail  # noqa: F401  (turns on x64)
from wheelrail import FlangeContact, flange_forces, flange_sliding_velocity
from wheelrail.contact.smooth import onset_ramp, smooth_abs, smooth_pos, smooth_sign

W = 0.0005  # onset width [m]
GAMMA2 = math.radians(70.0)
F0 = 0.25
KR = 30e6
VREG = 0.01


def ramp_hand(p, w=W):
    if p <= 0.0:
        return 0.0
    if p < w:
        return p * p / (2.0 * w)
    return p - w / 2.0


def params(f0=F0):
    f = lambda v: jnp.asarray(v, dtype=jnp.float64)  # noqa: E731
    return FlangeContact(f0=f(f0), rail_stiffness=f(KR), onset_width=f(W), v_reg=f(VREG))


# ---------------------------------------------------------------------------------------------
# onset_ramp
# ---------------------------------------------------------------------------------------------

def test_onset_ramp_zero_out_of_contact():
    p = jnp.array([-1.0, -1e-3, -1e-12, -0.0, 0.0])
    assert np.all(np.asarray(onset_ramp(p, W)) == 0.0)
    g = jax.vmap(jax.grad(onset_ramp), in_axes=(0, None))(p, W)
    assert np.all(np.asarray(g) == 0.0)


@pytest.mark.parametrize("p", [1e-5, 2.5e-4, 4.99e-4, 5e-4, 6e-4, 1e-3, 0.01])
def test_onset_ramp_hand_values(p):
    assert float(onset_ramp(jnp.asarray(p), W)) == pytest.approx(ramp_hand(p), rel=1e-13)


def test_onset_ramp_beyond_width_is_shifted_identity():
    p = jnp.linspace(W, 0.02, 50)
    np.testing.assert_allclose(np.asarray(onset_ramp(p, W)), np.asarray(p) - W / 2, rtol=1e-14)
    g = jax.vmap(jax.grad(onset_ramp), in_axes=(0, None))(p[1:], W)
    np.testing.assert_allclose(np.asarray(g), 1.0, rtol=0, atol=1e-14)


@pytest.mark.parametrize("p0, slope0", [(0.0, 0.0), (W, 1.0)])
def test_onset_ramp_c1_at_breakpoints(p0, slope0):
    h = 1e-10
    f = lambda p: float(onset_ramp(jnp.asarray(p), W))  # noqa: E731
    df = lambda p: float(jax.grad(onset_ramp)(jnp.asarray(p), W))  # noqa: E731
    # value continuity
    assert abs(f(p0 + h) - f(p0 - h)) < 2e-10
    assert f(p0) == pytest.approx(ramp_hand(p0), abs=1e-18)
    # slope continuity: both one-sided AD slopes and the one-sided difference quotients match
    assert df(p0 - h) == pytest.approx(slope0, abs=1e-6)
    assert df(p0 + h) == pytest.approx(slope0, abs=1e-6)
    assert (f(p0 + h) - f(p0)) / h == pytest.approx(slope0, abs=1e-6)
    assert (f(p0) - f(p0 - h)) / h == pytest.approx(slope0, abs=1e-6)


def test_onset_ramp_gradient_finite_at_zero():
    g = float(jax.grad(onset_ramp)(jnp.asarray(0.0), W))
    assert np.isfinite(g) and g == 0.0
    gg = float(jax.grad(jax.grad(onset_ramp))(jnp.asarray(0.0), W))
    assert np.isfinite(gg)


# ---------------------------------------------------------------------------------------------
# smooth helpers
# ---------------------------------------------------------------------------------------------

def test_smooth_helpers_finite_gradients_at_zero():
    x0 = jnp.asarray(0.0)
    # hand values of the derivatives at 0: |x|' -> 0, sign'(0) = 1/eps, softplus'(0) = 1/2
    assert float(jax.grad(smooth_abs)(x0)) == 0.0
    assert float(jax.grad(smooth_sign)(x0, 0.01)) == pytest.approx(100.0, rel=1e-12)
    assert float(jax.grad(smooth_pos)(x0, 1e-3)) == pytest.approx(0.5, rel=1e-12)
    # values at 0
    assert float(smooth_abs(x0)) == pytest.approx(1e-6, rel=1e-12)
    assert float(smooth_sign(x0, 0.01)) == 0.0
    assert float(smooth_pos(x0, 1e-3)) == pytest.approx(1e-3 * math.log(2.0), rel=1e-12)
    for fn in (lambda x: smooth_abs(x), lambda x: smooth_sign(x, 0.01),
               lambda x: smooth_pos(x, 1e-3)):
        assert np.isfinite(float(jax.grad(jax.grad(fn))(x0)))


def test_smooth_helpers_limits():
    x = jnp.array([-3.0, -0.2, 0.2, 3.0])
    np.testing.assert_allclose(np.asarray(smooth_abs(x)), np.abs(np.asarray(x)), rtol=1e-10)
    np.testing.assert_allclose(np.asarray(smooth_sign(x, 1e-4)), np.sign(np.asarray(x)), rtol=1e-6)
    np.testing.assert_allclose(np.asarray(smooth_pos(x, 1e-3)), [0, 0, 0.2, 3.0], atol=1e-12)


# ---------------------------------------------------------------------------------------------
# flange_forces
# ---------------------------------------------------------------------------------------------

@pytest.mark.parametrize("pen", [-0.01, -1e-6, 0.0])
def test_no_contact_zero_forces(pen):
    n2, sx, ss = flange_forces(params(), jnp.asarray(pen), GAMMA2, jnp.asarray(-0.3),
                               jnp.asarray(0.2))
    assert float(n2) == 0.0
    assert float(sx) == 0.0 and float(ss) == 0.0


@pytest.mark.parametrize("pen", [1e-4, 5e-4, 0.002, 0.006])
@pytest.mark.parametrize("vx, vs", [(-0.3, 0.2), (0.5, -0.4), (-0.006, 0.0), (0.0, -1.0), (0.0, 0.0)])
def test_rail_lateral_load_equilibrium(pen, vx, vs):
    n2, sx, ss = flange_forces(params(), jnp.asarray(pen), GAMMA2, jnp.asarray(vx), jnp.asarray(vs))
    n2, sx, ss = float(n2), float(sx), float(ss)
    assert n2 > 0
    lateral = n2 * math.sin(GAMMA2) - ss * math.cos(GAMMA2)
    assert lateral == pytest.approx(KR * ramp_hand(pen), rel=1e-12)


def test_normal_force_hand_value_no_inplane_sliding():
    # v_s = 0: the friction has no in-plane component, so N2 = k_r ramp(p) / sin(gamma2)
    pen = 0.003
    n2, sx, ss = flange_forces(params(), jnp.asarray(pen), GAMMA2, jnp.asarray(-2.0),
                               jnp.asarray(0.0))
    want = KR * (pen - W / 2) / math.sin(GAMMA2)  # 82.5 kN / 0.9397 = 87.8 kN
    assert float(n2) == pytest.approx(want, rel=1e-12)
    assert float(ss) == 0.0
    # sliding backward -> friction on the wheel forward, magnitude ~ f0 N2
    assert float(sx) == pytest.approx(F0 * want, rel=1e-4)


@pytest.mark.parametrize("vx, vs", [(-0.3, 0.2), (0.5, -0.4), (1.0, 0.0), (0.0, -1.0), (-3.0, -2.0)])
def test_friction_is_coulomb_and_opposes_sliding(vx, vs):
    n2, sx, ss = flange_forces(params(), jnp.asarray(0.002), GAMMA2, jnp.asarray(vx),
                               jnp.asarray(vs))
    n2, sx, ss = float(n2), float(sx), float(ss)
    vmag = math.hypot(vx, vs)
    assert vmag / VREG >= 30  # sliding speed >> v_reg
    # |S| = f0 N2 up to the regularisation v/sqrt(v^2 + v_reg^2)
    assert math.hypot(sx, ss) == pytest.approx(F0 * n2, rel=1e-3)
    # S antiparallel to v: S = -f0 N2 v/|v|
    assert sx == pytest.approx(-F0 * n2 * vx / vmag, rel=1e-3, abs=1e-9 * n2)
    assert ss == pytest.approx(-F0 * n2 * vs / vmag, rel=1e-3, abs=1e-9 * n2)
    assert sx * vx + ss * vs < 0
    assert abs(sx * vs - ss * vx) <= 1e-9 * n2 * vmag  # no component across the sliding


def test_friction_vanishes_smoothly_without_sliding():
    n2, sx, ss = flange_forces(params(), jnp.asarray(0.002), GAMMA2, jnp.asarray(0.0),
                               jnp.asarray(0.0))
    assert float(n2) > 0 and float(sx) == 0.0 and float(ss) == 0.0


@pytest.mark.parametrize("pen", [0.0, 1e-7, W, 0.002])
def test_flange_forces_gradients_finite(pen):
    def scalar(p, vx, vs, g2, f0):
        n2, sx, ss = flange_forces(params(f0), p, g2, vx, vs)
        return n2 + 3.0 * sx + 7.0 * ss

    grads = jax.grad(scalar, argnums=(0, 1, 2, 3, 4))(
        jnp.asarray(pen), jnp.asarray(0.0), jnp.asarray(0.0), jnp.asarray(GAMMA2),
        jnp.asarray(F0))
    assert all(np.isfinite(float(g)) for g in grads)


# ---------------------------------------------------------------------------------------------
# flange_sliding_velocity
# ---------------------------------------------------------------------------------------------

R0, DR, B2 = 0.525, 0.012, 0.79 - 0.04
V = 30.0


@pytest.mark.parametrize("side", [-1.0, 1.0])
def test_centred_wheelset_flange_slides_backward(side):
    omega = V / R0
    vx, vs, xl = flange_sliding_velocity(side, V, 0.0, 0.0, 0.0, omega, R0 + DR, GAMMA2,
                                         side * B2)
    # the flange point sits dr below the rolling circle: it moves backward at omega*dr
    assert float(vx) == pytest.approx(V - omega * (R0 + DR), rel=1e-12)
    assert float(vx) == pytest.approx(-omega * DR, rel=1e-9)  # = -0.686 m/s
    assert float(vx) < 0
    assert abs(float(vs)) < 1e-12
    assert float(xl) == 0.0


def test_flange_lead_and_yaw_rate():
    # left wheel, yawed towards its rail (psi > 0): contact ahead of the axle by R2 tan(g2) sin(psi)
    psi, vpsi, omega = 0.003, 0.05, V / R0
    r2 = R0 + DR
    vx, vs, xl = flange_sliding_velocity(1.0, V, psi, 0.0, vpsi, omega, r2, GAMMA2, B2)
    xl_hand = r2 * math.tan(GAMMA2) * math.sin(psi)
    assert float(xl) == pytest.approx(xl_hand, rel=1e-12)
    assert float(xl) > 0
    # rigid-body velocity of the point (x_L, b2, -R2) with angular velocity (0, omega, psi_dot)
    # and wheelset velocity (V cos psi, -V sin psi, 0): omega x r = (-omega R2 - psi_dot b2,
    # psi_dot x_L, -omega x_L)
    vx_h = V * math.cos(psi) - vpsi * B2 - omega * r2
    vy_h = -V * math.sin(psi) + vpsi * xl_hand
    vz_h = -omega * xl_hand
    assert float(vx) == pytest.approx(vx_h, rel=1e-12)
    # in-plane direction e_s = (0, cos g2, sin g2) for the left wheel (up the flange, outward)
    assert float(vs) == pytest.approx(math.cos(GAMMA2) * vy_h + math.sin(GAMMA2) * vz_h, rel=1e-12)
    # right wheel, same yaw: yawed away from its rail -> contact behind the axle
    _, _, xr = flange_sliding_velocity(-1.0, V, psi, 0.0, vpsi, omega, r2, GAMMA2, -B2)
    assert float(xr) == pytest.approx(-xl_hand, rel=1e-12)


def test_lateral_sliding_towards_rail_is_positive_vs():
    # left wheel moving left (towards its rail), no yaw: v_s = cos(g2) * v_y > 0
    vx, vs, _ = flange_sliding_velocity(1.0, V, 0.0, 0.1, 0.0, V / R0, R0 + DR, GAMMA2, B2)
    assert float(vs) == pytest.approx(0.1 * math.cos(GAMMA2), rel=1e-12)
    # right wheel moving right (towards its rail): the same, by symmetry
    _, vs_r, _ = flange_sliding_velocity(-1.0, V, 0.0, -0.1, 0.0, V / R0, R0 + DR, GAMMA2, -B2)
    assert float(vs_r) == pytest.approx(0.1 * math.cos(GAMMA2), rel=1e-12)
