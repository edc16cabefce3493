"""Two-point wheel-rail contact of a wheelset (eqs. 1-18), checked against hand mechanics.

Parameters are close to src/wheelrail/data/vehicles/loco_2te116_worn.toml (conicity 0.2 instead of 0.22).
Wheel index 0 = j = 1 = right wheel (y = -b), index 1 = j = 2 = left wheel (y = +b).
"""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import wheelrail  # noqa: F401  (turns on x64)
from wheelrail import ConicalWheel, FlangeContact, TkachenkoLaw, wheelset_contact

f64 = lambda v: jnp.asarray(v, dtype=jnp.float64)  # noqa: E731

R0, B, CON, CLEAR = 0.525, 0.79, 0.2, 0.010
GAMMA2, DR, OFFSET = math.radians(70.0), 0.012, 0.04
F0, KR, WIDTH, VREG = 0.25, 30e6, 0.0005, 0.01
PSI0 = 0.25
Q = 113000.0
V = 30.0
DELTA1 = math.atan(CON)

GEOM = ConicalWheel(r0=f64(R0), b=f64(B), conicity=f64(CON), flange_clearance=f64(CLEAR),
                    flange_angle=f64(GAMMA2), flange_dr=f64(DR), flange_offset=f64(OFFSET))
FLANGE = FlangeContact(f0=f64(F0), rail_stiffness=f64(KR), onset_width=f64(WIDTH),
                       v_reg=f64(VREG))
_C = dict(a=1.125, b=0.9, c=0.0022222222, d=1.0, e=1.0, g=1.0)
LAW = TkachenkoLaw(psi0=f64(PSI0),
                   ax=f64(_C["a"]), bx=f64(_C["b"]), cx=f64(_C["c"]), dx=f64(_C["d"]),
                   ex=f64(_C["e"]), gx=f64(_C["g"]),
                   ay=f64(_C["a"]), by=f64(_C["b"]), cy=f64(_C["c"]), dy=f64(_C["d"]),
                   ey=f64(_C["e"]), gy=f64(_C["g"]))


def k_hand(eps):
    ae = abs(eps)
    return eps / (_C["a"] * eps**2 + _C["b"] * ae + _C["c"]) * _C["d"] / (_C["e"] + ae ** _C["g"])


# compiled once for all the states below (run eagerly, every primitive compiles alone)
_wheelset_contact = jax.jit(wheelset_contact)


def contact(y, psi=0.0, vy=0.0, vpsi=0.0, omega=V / R0, q=Q, speed=V, geom=GEOM):
    a1 = lambda v: jnp.atleast_1d(f64(v))  # noqa: E731  per-wheelset inputs, shape (1,)
    return _wheelset_contact(geom, LAW, FLANGE, a1(q), speed, a1(y), a1(psi), a1(vy), a1(vpsi),
                             a1(omega))


def per_wheel(c, name):
    return np.asarray(getattr(c, name))[0]


def total(c, name):
    return float(np.asarray(getattr(c, name))[0])


# ---------------------------------------------------------------------------------------------
# (a) centred wheelset, pure rolling
# ---------------------------------------------------------------------------------------------

def test_shapes():
    c = contact(0.0)
    assert c.N1.shape == (1, 2) and c.Fy.shape == (1,) and c.Mz.shape == (1,)
    # two wheelsets at once
    ys = f64([0.0, 0.004])
    c2 = wheelset_contact(GEOM, LAW, FLANGE, Q, V, ys, jnp.zeros(2), jnp.zeros(2),
                          jnp.zeros(2), jnp.full(2, V / R0))
    assert c2.N1.shape == (2, 2) and c2.Fy.shape == (2,)


def test_centred_pure_rolling():
    c = contact(0.0)
    n1 = per_wheel(c, "N1")
    np.testing.assert_allclose(n1, Q / math.cos(DELTA1), rtol=1e-12)  # 115.2 kN
    assert np.all(per_wheel(c, "N2") == 0.0)
    assert np.all(per_wheel(c, "Sx2") == 0.0) and np.all(per_wheel(c, "Ss2") == 0.0)
    for name in ("eps_x", "eps_y"):
        np.testing.assert_allclose(per_wheel(c, name), 0.0, atol=1e-14)
    for name in ("Sx1", "Sy1"):
        np.testing.assert_allclose(per_wheel(c, name), 0.0, atol=1e-8)
    assert abs(total(c, "Fy")) < 1e-8
    assert abs(total(c, "Mz")) < 1e-8
    assert abs(total(c, "Ty")) < 1e-8
    # the tread normals lean towards the track centre: right wheel pushed left, left wheel
    # pushed right, each by N1 sin(delta1) = Q tan(delta1) = 0.2 Q; they cancel in Fy
    np.testing.assert_allclose(per_wheel(c, "Y"), [Q * CON, -Q * CON], rtol=1e-12)
    np.testing.assert_allclose(per_wheel(c, "R1"), R0, rtol=1e-15)
    # flange gaps equal the clearance on both sides
    np.testing.assert_allclose(per_wheel(c, "penetration"), -CLEAR, rtol=1e-15)
    # flange points at r0 + dr slide backward at omega*dr, regardless of contact
    np.testing.assert_allclose(per_wheel(c, "v_slide_x"), -V / R0 * DR, rtol=1e-9)


# ---------------------------------------------------------------------------------------------
# (b) mirror symmetry
# ---------------------------------------------------------------------------------------------

# quantities that swap wheels and keep their sign / swap and flip sign under y -> -y
_SWAP_SAME = ("eps_x", "N1", "N2", "Sx1", "S1", "Sx2", "Ss2", "penetration", "v_slide",
              "v_slide_x", "R1")
_SWAP_FLIP = ("eps_y", "Sy1", "Y")


@pytest.mark.parametrize("state", [
    (0.004, 0.002, 0.03, 0.05, V / R0 * 1.0003),    # tread only, generic
    (0.0125, -0.003, -0.08, 0.11, V / R0 * 0.9995),  # left flange in contact
    (0.0102, 0.001, 0.2, -0.4, V / R0),              # inside the onset ramp
])
def test_mirror_symmetry(state):
    y, psi, vy, vpsi, om = state
    c = contact(y, psi, vy, vpsi, om)
    m = contact(-y, -psi, -vy, -vpsi, om)
    for name in _SWAP_SAME + _SWAP_FLIP:
        a = per_wheel(c, name)
        b = per_wheel(m, name)[::-1]
        sign = -1.0 if name in _SWAP_FLIP else 1.0
        scale = np.max(np.abs(a)) + 1e-300
        np.testing.assert_allclose(sign * b, a, rtol=1e-9, atol=1e-12 * scale, err_msg=name)
    for name, sign in (("Fy", -1.0), ("Mz", -1.0), ("Ty", 1.0)):
        a, b = total(c, name), total(m, name)
        assert sign * b == pytest.approx(a, rel=1e-9, abs=1e-9), name
    # and the states are genuinely asymmetric (non-trivial test)
    assert abs(total(c, "Fy")) > 1.0 and abs(total(c, "Mz")) > 1.0


# ---------------------------------------------------------------------------------------------
# (c) load redistribution in flange contact
# ---------------------------------------------------------------------------------------------

def test_flange_contact_load_redistribution():
    y = CLEAR + 0.003
    c = contact(y)
    n1, n2 = per_wheel(c, "N1"), per_wheel(c, "N2")
    ss = per_wheel(c, "Ss2")
    pen = per_wheel(c, "penetration")
    np.testing.assert_allclose(pen, [-y - CLEAR, y - CLEAR], rtol=1e-12)
    # right wheel: far from its rail
    assert n2[0] == 0.0
    assert n1[0] == pytest.approx(Q / math.cos(DELTA1), rel=1e-12)
    # left wheel: flange pressed by k_r * (p - w/2) (p > onset width) laterally
    assert n2[1] > 0
    lateral = n2[1] * math.sin(GAMMA2) - ss[1] * math.cos(GAMMA2)
    assert lateral == pytest.approx(KR * (0.003 - WIDTH / 2), rel=1e-12)  # 82.5 kN
    # vertical equilibrium of the left wheel, eq. (18)
    z = n1[1] * math.cos(DELTA1) + n2[1] * math.cos(GAMMA2) + ss[1] * math.sin(GAMMA2)
    assert z == pytest.approx(Q, rel=1e-10)
    # the flange carries part of the wheel load: the left tread is unloaded
    assert n1[1] < n1[0]
    assert n1[1] < Q / math.cos(DELTA1) - 0.2 * n2[1]
    # the flange pushes the wheelset back to the right
    assert total(c, "Fy") < 0
    # hand estimate of Fy (pure rolling, psi = 0, no in-plane sliding so Ss = 0):
    # H2 = -82.5 kN; treads: (N1_right - N1_left) sin(delta1); creep: lateral creepage 0
    assert abs(ss[1]) < 1e-6 * n2[1]
    n2_hand = KR * (0.003 - WIDTH / 2) / math.sin(GAMMA2)
    n1l_hand = (Q - n2_hand * math.cos(GAMMA2)) / math.cos(DELTA1)
    fy_hand = -KR * (0.003 - WIDTH / 2) + (Q / math.cos(DELTA1) - n1l_hand) * math.sin(DELTA1)
    assert total(c, "Fy") == pytest.approx(fy_hand, rel=1e-8)
    assert n2[1] == pytest.approx(n2_hand, rel=1e-8)
    assert n1[1] == pytest.approx(n1l_hand, rel=1e-8)


def test_flange_friction_in_contact_hand_value():
    # same state: the flange point slides backward at omega*dr = 0.686 m/s >> v_reg, so
    # Coulomb friction pushes the wheel forward with f0 N2 (v_s = 0)
    c = contact(CLEAR + 0.003)
    n2, sx2 = per_wheel(c, "N2"), per_wheel(c, "Sx2")
    assert sx2[0] == 0.0
    assert sx2[1] == pytest.approx(F0 * n2[1], rel=1e-3)


def test_tread_creep_forces_hand_value_flange_state():
    # psi = 0, omega = V/r0: eps_x = r0 / R1 - 1 with R1 = r0 -+ gamma y; S_x = -N1 psi0 k(eps_x)
    y = CLEAR + 0.003
    c = contact(y)
    n1 = per_wheel(c, "N1")
    for i, s in enumerate((-1.0, 1.0)):
        r1 = R0 + s * CON * y
        eps = R0 / r1 - 1.0
        assert per_wheel(c, "eps_x")[i] == pytest.approx(eps, rel=1e-10)
        assert per_wheel(c, "Sx1")[i] == pytest.approx(-n1[i] * PSI0 * k_hand(eps), rel=1e-6)


# ---------------------------------------------------------------------------------------------
# (d) NaN-free values and gradients at the singular-looking points
# ---------------------------------------------------------------------------------------------

def _all_finite(c):
    return all(np.all(np.isfinite(np.asarray(v))) for v in c)


def _onset_scalar(y_rel, psi, vy, vpsi, om):
    cc = wheelset_contact(GEOM, LAW, FLANGE, Q, V, y_rel, psi, vy, vpsi, om)
    return jnp.sum(cc.Fy ** 2 + cc.Mz ** 2) + jnp.sum(cc.Ty) + jnp.sum(cc.N1 + cc.N2)


def _onset_forces(yy, psi, vy, vpsi, om):
    cc = wheelset_contact(GEOM, LAW, FLANGE, Q, V, yy, psi, vy, vpsi, om)
    return jnp.concatenate([cc.Fy, cc.Mz])


# jitted once for the four cases (run eagerly, every primitive would compile alone)
_onset_grads = jax.jit(jax.grad(_onset_scalar, argnums=(0, 1, 2, 3, 4)))
_onset_jac = jax.jit(jax.jacfwd(_onset_forces))


@pytest.mark.parametrize("y, omega", [
    (CLEAR, V / R0),                      # flange onset, left wheel: p = 0 exactly
    (-CLEAR, V / R0),                     # flange onset, right wheel
    (0.0, V / R0),                        # centred, zero creepage
    (CLEAR, V / (R0 + CON * CLEAR)),      # onset and zero creepage on the left tread
])
def test_no_nan_at_onset_and_zero_creepage(y, omega):
    c = contact(y, omega=omega)
    assert _all_finite(c)
    if abs(y) == CLEAR:
        assert np.any(per_wheel(c, "penetration") == 0.0)  # exact onset reached
        assert np.all(per_wheel(c, "N2") == 0.0)

    args = [jnp.atleast_1d(f64(v)) for v in (y, 0.0, 0.0, 0.0, omega)]
    grads = _onset_grads(*args)
    for g in grads:
        assert np.all(np.isfinite(np.asarray(g)))
    # gradients of each force component w.r.t. y_rel (a Jacobian) are finite too
    jac = _onset_jac(*args)
    assert np.all(np.isfinite(np.asarray(jac)))


def test_gradient_wrt_parameters_finite_at_onset():
    def scalar(geom, law, flange):
        cc = wheelset_contact(geom, law, flange, Q, V, jnp.atleast_1d(f64(CLEAR)),
                              jnp.zeros(1), jnp.zeros(1), jnp.zeros(1), jnp.full(1, V / R0))
        return jnp.sum(cc.Fy ** 2 + cc.Mz ** 2 + cc.Ty)

    grads = jax.jit(jax.grad(scalar, argnums=(0, 1, 2)))(GEOM, LAW, FLANGE)  # one program
    for leaf in jax.tree_util.tree_leaves(grads):
        assert np.all(np.isfinite(np.asarray(leaf)))


# ---------------------------------------------------------------------------------------------
# (e) kinematic steering (Klingel)
# ---------------------------------------------------------------------------------------------

@pytest.mark.parametrize("y", [0.002, 0.006, 0.009])
def test_kinematic_steering_moment(y):
    # Shifted left by y, the left wheel rolls on R = r0 + gamma y, the right on r0 - gamma y.
    # Spinning at V/r0, the left wheel's contact point moves backward over the rail
    # (omega R > V: eps_x < 0) and the rail pushes it forward; the right wheel's point moves
    # forward (eps_x > 0) and is pushed backward. A forward force at y = +b and a backward
    # force at y = -b give a clockwise (negative) yaw moment: the wheelset steers its nose to
    # the right, back towards the track centre.
    c = contact(y)
    eps_x = per_wheel(c, "eps_x")
    sx = per_wheel(c, "Sx1")
    assert eps_x[1] < 0 < eps_x[0]
    assert sx[1] > 0 > sx[0]
    assert total(c, "Mz") < 0
    # hand value: Mz = -b (Sx_left - Sx_right), Sx = -N1 psi0 k(r0/R - 1), N1 = Q/cos(delta1)
    n1 = Q / math.cos(DELTA1)
    sx_l = -n1 * PSI0 * k_hand(R0 / (R0 + CON * y) - 1.0)
    sx_r = -n1 * PSI0 * k_hand(R0 / (R0 - CON * y) - 1.0)
    assert total(c, "Mz") == pytest.approx(-B * (sx_l - sx_r), rel=1e-6)
    # no lateral force from the treads at psi = 0 and zero lateral creepage
    assert abs(total(c, "Fy")) < 1e-6 * Q


def test_yaw_gives_lateral_creep_force_towards_heading():
    # yawed anticlockwise (nose left), rolling forward: the wheels slide to the right relative
    # to their heading (eps_y = -V sin psi/(omega R) < 0), so the rail pushes the wheelset left
    psi = 0.002
    c = contact(0.0, psi=psi)
    eps_y = per_wheel(c, "eps_y")
    np.testing.assert_allclose(eps_y, -math.sin(psi), rtol=1e-10)
    assert total(c, "Fy") > 0
    n1 = Q / math.cos(DELTA1)
    sy_hand = -n1 * PSI0 * k_hand(-math.sin(psi))
    sx_hand = -n1 * PSI0 * k_hand(math.cos(psi) - 1.0)  # tiny: eps_x = cos(psi) - 1
    # Fy = (sum X) sin psi + (sum Y) cos psi (eq. 10, yaw anticlockwise); tread normals cancel
    fy_hand = 2 * sx_hand * math.sin(psi) + 2 * sy_hand * math.cos(psi)
    assert total(c, "Fy") == pytest.approx(fy_hand, rel=1e-6)
    assert abs(total(c, "Mz")) < 1e-6


def test_track_frame_rotation_with_traction():
    # Traction (omega R > V) plus anticlockwise yaw: the wheel-frame longitudinal force X > 0
    # tilts with the wheelset heading and adds X sin(psi) > 0 to the track-frame lateral force
    # (eq. 10 written for yaw positive anticlockwise: F_y = X sin psi + Y cos psi).
    psi, omega = 0.004, V / R0 * 1.01
    c = contact(0.0, psi=psi, omega=omega)
    n1 = Q / math.cos(DELTA1)
    eps_x = V * math.cos(psi) / (omega * R0) - 1.0  # about -0.0099
    eps_y = -V * math.sin(psi) / (omega * R0)
    sx = -n1 * PSI0 * k_hand(eps_x)
    sy = -n1 * PSI0 * k_hand(eps_y)
    assert sx > 0 and sy > 0
    np.testing.assert_allclose(per_wheel(c, "Sx1"), sx, rtol=1e-6)
    fy_hand = 2 * sx * math.sin(psi) + 2 * sy * math.cos(psi)
    assert total(c, "Fy") == pytest.approx(fy_hand, rel=1e-6)
    # the opposite rotation (the paper's printed eq. 10 read with anticlockwise yaw) differs
    # by 4 sx sin(psi), far above the tolerance: this test does discriminate the sign
    assert abs(4 * sx * math.sin(psi)) > 1e-4 * abs(fy_hand)
    # spin torque: both treads pull forward at radius r0 -> Ty = -2 r0 sx (brakes the spin)
    assert total(c, "Ty") == pytest.approx(-2 * R0 * sx, rel=1e-6)
