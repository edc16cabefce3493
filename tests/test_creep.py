"""Tkachenko's adhesion law, eqs. (1)-(3), and tread creepages, eqs. (4)-(7).

Every expected value is computed by hand (numpy, exact |eps|) from the paper's formulas, not
from the package's own code.
"""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import wheelrail  # noqa: F401  (turns on x64)
from wheelrail import TkachenkoLaw, tkachenko_k, tread_creepages

# Coefficients of src/wheelrail/data/vehicles/loco_2te116_worn.toml (x and y identical there).
FILE_COEF = dict(a=1.125, b=0.9, c=0.0022222222, d=1.0, e=1.0, g=1.0)
# A deliberately asymmetric set with a non-integer exponent, to exercise every coefficient.
ODD_COEF = dict(a=0.7, b=1.3, c=0.004, d=1.7, e=0.8, g=2.7)

G_VALUES = [0.3, 0.5, 1.0, 2.0, 2.7]


def k_hand(eps, a, b, c, d, e, g):
    """Eq. (2)/(3) with |eps|^g (odd extension), exact absolute value."""
    eps = np.asarray(eps, dtype=float)
    ae = np.abs(eps)
    return eps / (a * eps**2 + b * ae + c) * d / (e + ae**g)


def coef_tuple(cf):
    return cf["a"], cf["b"], cf["c"], cf["d"], cf["e"], cf["g"]


def make_law(psi0=0.25, x=FILE_COEF, y=ODD_COEF):
    f = lambda v: jnp.asarray(v, dtype=jnp.float64)  # noqa: E731
    return TkachenkoLaw(
        psi0=f(psi0),
        ax=f(x["a"]), bx=f(x["b"]), cx=f(x["c"]), dx=f(x["d"]), ex=f(x["e"]), gx=f(x["g"]),
        ay=f(y["a"]), by=f(y["b"]), cy=f(y["c"]), dy=f(y["d"]), ey=f(y["e"]), gy=f(y["g"]),
    )


# ---------------------------------------------------------------------------------------------
# eq. (2)/(3): values
# ---------------------------------------------------------------------------------------------

@pytest.mark.parametrize("coef", [FILE_COEF, ODD_COEF, dict(FILE_COEF, g=0.3)])
@pytest.mark.parametrize("eps", [0.002, 0.01, 0.04, 0.15, -0.003, -0.05, -0.4])
def test_k_matches_hand_formula(coef, eps):
    got = float(tkachenko_k(jnp.asarray(eps), *coef_tuple(coef)))
    want = float(k_hand(eps, *coef_tuple(coef)))
    # smooth |eps| (1e-6 rounding) changes |eps| by ~1e-12/(2 eps^2) relative: < 1e-6 here
    assert got == pytest.approx(want, rel=1e-7)


def test_k_hand_numbers_file_coefficients():
    # A literal hand evaluation, eps = 0.01, file coefficients:
    # denominator 1 = 1.125e-4 + 0.9e-2 + 0.0022222222 = 0.0113347222
    # k = 0.01 / 0.0113347222 * 1 / (1 + 0.01) = 0.87351...
    want = 0.01 / (1.125e-4 + 0.009 + 0.0022222222) / 1.01
    got = float(tkachenko_k(jnp.asarray(0.01), *coef_tuple(FILE_COEF)))
    # (the 1e-6 smoothing of |eps| shifts |0.01| by 5e-9 relative)
    assert got == pytest.approx(want, rel=1e-7)
    assert 0.87 < got < 0.88


@pytest.mark.parametrize("coef", [FILE_COEF, ODD_COEF] + [dict(ODD_COEF, g=g) for g in G_VALUES])
def test_k_is_odd(coef):
    eps = jnp.array([1e-7, 1e-4, 3e-3, 0.02, 0.1, 0.5, 2.0])
    kp = np.asarray(tkachenko_k(eps, *coef_tuple(coef)))
    km = np.asarray(tkachenko_k(-eps, *coef_tuple(coef)))
    np.testing.assert_allclose(km, -kp, rtol=1e-14, atol=0.0)
    assert np.all(kp > 0)


# ---------------------------------------------------------------------------------------------
# initial slope d/(c e)
# ---------------------------------------------------------------------------------------------

def test_initial_slope_central_difference_and_slopes():
    a, b, c, d, e, g = coef_tuple(FILE_COEF)
    slope_hand = d / (c * e)  # = 450.0000045
    assert slope_hand == pytest.approx(450.0, rel=1e-6)

    h = 1e-8
    fd = float((tkachenko_k(jnp.asarray(h), a, b, c, d, e, g)
                - tkachenko_k(jnp.asarray(-h), a, b, c, d, e, g)) / (2 * h))
    # The 1e-6 smoothing of |eps| adds b*1e-6 to c (relative 0.9e-6/2.2e-3 = 4e-4) and 1e-6^g to e;
    # this is a physically negligible rounding, so the slope matches d/(ce) to 1e-3.
    assert fd == pytest.approx(slope_hand, rel=1e-3)
    # the same at the exact point via AD
    ad = float(jax.grad(tkachenko_k)(jnp.asarray(0.0), a, b, c, d, e, g))
    assert ad == pytest.approx(slope_hand, rel=1e-3)

    law = make_law()
    sx, sy = law.slopes()
    assert float(sx) == pytest.approx(slope_hand, rel=1e-12)
    a2, b2, c2, d2, e2, g2 = coef_tuple(ODD_COEF)
    assert float(sy) == pytest.approx(d2 / (c2 * e2), rel=1e-12)  # 1.7/(0.004*0.8) = 531.25
    assert float(sy) == pytest.approx(531.25, rel=1e-12)


def test_initial_slope_hand_formula_limit():
    # independent check of the closed form: the exact law's difference quotient k(h)/h -> d/(ce)
    a, b, c, d, e, g = coef_tuple(ODD_COEF)
    h = 1e-9
    assert float(k_hand(h, a, b, c, d, e, g)) / h == pytest.approx(d / (c * e), rel=1e-5)


# ---------------------------------------------------------------------------------------------
# finiteness at eps = 0 exactly, and AD against finite differences
# ---------------------------------------------------------------------------------------------

@pytest.mark.parametrize("g", G_VALUES)
def test_value_and_grads_finite_at_zero(g):
    a, b, c, d, e, _ = coef_tuple(ODD_COEF)
    args = [jnp.asarray(v, dtype=jnp.float64) for v in (0.0, a, b, c, d, e, g)]
    val = tkachenko_k(*args)
    assert float(val) == 0.0
    grads = jax.grad(tkachenko_k, argnums=tuple(range(7)))(*args)
    grads = np.array([float(x) for x in grads])
    assert np.all(np.isfinite(grads)), grads
    # d k / d eps at 0 is positive and close to d/(ce) (within the |eps| rounding 1e-6^g / e)
    slope = d / (c * e)
    assert grads[0] > 0
    assert grads[0] == pytest.approx(slope, rel=2.0 * (1e-6) ** g / e + 1e-3)
    # k(0) = 0 for all coefficients, so its derivative w.r.t. every coefficient vanishes
    np.testing.assert_allclose(grads[1:], 0.0, atol=1e-12)
    # second-order: the Hessian w.r.t. eps must be finite too (used by Newton solvers)
    h2 = jax.grad(jax.grad(tkachenko_k))(*args)
    assert np.isfinite(float(h2))


@pytest.mark.parametrize("g", G_VALUES)
def test_law_forces_and_grad_finite_at_zero_creepage(g):
    law = make_law(x=dict(ODD_COEF, g=g), y=dict(FILE_COEF, g=g))

    def total(law, n, ex, ey):
        sx, sy = law.forces(n, ex, ey)
        return sx + sy

    gl, gn, gx, gy = jax.grad(total, argnums=(0, 1, 2, 3))(law, 1e5, 0.0, 0.0)
    leaves = jax.tree_util.tree_leaves(gl)
    assert len(leaves) == 13
    assert all(np.isfinite(float(v)) for v in leaves)
    assert all(np.isfinite(float(v)) for v in (gn, gx, gy))


@pytest.mark.parametrize("coef", [FILE_COEF, ODD_COEF, dict(ODD_COEF, g=0.3), dict(ODD_COEF, g=0.5)])
@pytest.mark.parametrize("eps", [0.004, 0.03, 0.2, -0.01, -0.08])
def test_grad_matches_central_difference(coef, eps):
    cf = coef_tuple(coef)
    names = "abcdeg"
    grads = jax.grad(tkachenko_k, argnums=tuple(range(7)))(
        jnp.asarray(eps), *[jnp.asarray(v) for v in cf])
    # central differences of the exact hand formula
    x0 = [eps] + list(cf)
    for i in range(7):
        h = 1e-6 * max(abs(x0[i]), 1e-3)
        xp, xm = list(x0), list(x0)
        xp[i] += h
        xm[i] -= h
        fd = (k_hand(xp[0], *xp[1:]) - k_hand(xm[0], *xm[1:])) / (2 * h)
        assert float(grads[i]) == pytest.approx(float(fd), rel=1e-6, abs=1e-9), (
            f"d k / d {('eps' + names)[i]}")


# ---------------------------------------------------------------------------------------------
# eq. (1): forces
# ---------------------------------------------------------------------------------------------

def test_forces_sign_and_magnitude():
    law = make_law(psi0=0.3)
    n = 1.1e5
    for ex, ey in [(0.01, -0.02), (-0.005, 0.003), (0.1, 0.1)]:
        sx, sy = law.forces(jnp.asarray(n), jnp.asarray(ex), jnp.asarray(ey))
        want_x = -n * 0.3 * float(k_hand(ex, *coef_tuple(FILE_COEF)))
        want_y = -n * 0.3 * float(k_hand(ey, *coef_tuple(ODD_COEF)))
        assert float(sx) == pytest.approx(want_x, rel=1e-7)
        assert float(sy) == pytest.approx(want_y, rel=1e-7)
        # the rail opposes the slip: force sign opposite to the creepage
        assert np.sign(float(sx)) == -np.sign(ex)
        assert np.sign(float(sy)) == -np.sign(ey)
    sx0, sy0 = law.forces(jnp.asarray(n), jnp.asarray(0.0), jnp.asarray(0.0))
    assert float(sx0) == 0.0 and float(sy0) == 0.0


def test_forces_saturate_near_psi0_n():
    # File coefficients peak near k ~ 1 at eps ~ 0.04: |S| <= ~N psi0
    law = make_law(psi0=0.25, y=FILE_COEF)
    eps = jnp.linspace(-0.5, 0.5, 2001)
    sx, _ = law.forces(1e5, eps, eps)
    peak = float(jnp.max(jnp.abs(sx)))
    kpeak = float(np.max(np.abs(k_hand(np.linspace(-0.5, 0.5, 2001), *coef_tuple(FILE_COEF)))))
    assert peak == pytest.approx(1e5 * 0.25 * kpeak, rel=1e-6)
    assert 0.9 < kpeak < 1.1


# ---------------------------------------------------------------------------------------------
# eqs. (4)-(7): tread creepages
# ---------------------------------------------------------------------------------------------

V, A, R = 30.0, 0.79, 0.525


def test_right_wheel_eq5_with_yaw_rate():
    psi, vpsi, omega = 0.004, 0.05, V / R * 1.001
    ex, _ = tread_creepages(V, psi, 0.0, vpsi, omega, R, -A)  # right wheel, y_c = -A
    want = (V * math.cos(psi) + vpsi * A) / (omega * R) - 1.0  # eq. (5) as printed
    assert float(ex) == pytest.approx(want, rel=1e-12)


def test_left_wheel_eq6_with_yaw_rate():
    psi, vpsi, omega = -0.002, 0.07, V / R * 0.999
    r_left = R + 0.002
    ex, _ = tread_creepages(V, psi, 0.0, vpsi, omega, r_left, A)  # left wheel, y_c = +A
    want = (V * math.cos(psi) - vpsi * A) / (omega * r_left) - 1.0  # eq. (6)
    assert float(ex) == pytest.approx(want, rel=1e-12)


def test_yaw_rate_physical_direction():
    # anticlockwise yaw rate: the right wheel (y = -A) moves forward faster -> slides forward
    # (eps_x > 0), the left wheel slides backward (eps_x < 0), by +-psi_dot*A/(omega R).
    vpsi, omega = 0.1, V / R
    ex_r, _ = tread_creepages(V, 0.0, 0.0, vpsi, omega, R, -A)
    ex_l, _ = tread_creepages(V, 0.0, 0.0, vpsi, omega, R, A)
    assert float(ex_r) == pytest.approx(vpsi * A / V, rel=1e-10)
    assert float(ex_l) == pytest.approx(-vpsi * A / V, rel=1e-10)


def test_pure_rolling_zero_creepage():
    for y_c in (-A, A):
        ex, ey = tread_creepages(V, 0.0, 0.0, 0.0, V / R, R, y_c)
        assert abs(float(ex)) < 1e-15
        assert float(ey) == 0.0
    # also on a larger radius, rolling at its own speed
    ex, ey = tread_creepages(V, 0.0, 0.0, 0.0, V / (R + 0.003), R + 0.003, A)
    assert abs(float(ex)) < 1e-15 and float(ey) == 0.0


def test_lateral_creepage_eq7():
    psi, vy, omega, r = 0.003, 0.04, V / R * 1.002, R - 0.001
    _, ey = tread_creepages(V, psi, vy, 0.2, omega, r, -A)
    want = (vy - V * math.sin(psi)) / (omega * r)
    assert float(ey) == pytest.approx(want, rel=1e-12)
    # yaw to the left at zero lateral speed: wheel slides to the right relative to its heading
    _, ey2 = tread_creepages(V, 0.002, 0.0, 0.0, V / R, R, A)
    assert float(ey2) < 0
    assert float(ey2) == pytest.approx(-math.sin(0.002), rel=1e-12)


def test_creepages_vectorised_over_wheels():
    sides = jnp.array([-1.0, 1.0])
    radii = jnp.array([R - 0.001, R + 0.001])
    psi, vy, vpsi, omega = 0.001, -0.02, 0.03, V / R
    ex, ey = tread_creepages(V, psi, vy, vpsi, omega, radii, sides * A)
    for i, s in enumerate((-1.0, 1.0)):
        r = float(radii[i])
        assert float(ex[i]) == pytest.approx(
            (V * math.cos(psi) - vpsi * s * A) / (omega * r) - 1.0, rel=1e-12)
        assert float(ey[i]) == pytest.approx((vy - V * math.sin(psi)) / (omega * r), rel=1e-12)
