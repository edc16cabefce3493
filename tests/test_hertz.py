"""Hertz contact ellipse, Kalker's linear creep coefficients and the Kalker/Tkachenko laws.

Every expected value comes from a reference that is independent of ``wheelrail.contact.hertz``:

* Timoshenko & Goodier, *Theory of Elasticity*, 3rd ed. (1970), §140, table of the Hertz
  coefficients m, n against θ (transcribed below; the same numbers are embedded in public
  wheel–rail codes);
* scipy's complete elliptic integrals (``scipy.special.ellipk``/``ellipe``) with
  ``scipy.optimize.brentq`` for the eccentricity, i.e. another algorithm (the package uses an
  AGM and Newton iterations in JAX);
* the Hertz relations between the pressure and the curvatures of an elliptical contact
  (Hertz theory of elliptical contact, e.g. Johnson, *Contact Mechanics*, 1985), by scipy;
* Kalker (1990), Table E.3, transcribed here per coefficient row (layout of the orvd
  transcription ``libs/wheel_rail_contact/src/kalker_coefficient_table.cc``), independently of
  the package's row-per-ratio layout (taken from eve70a/CONTACT ``src/m_hertz.f90``), and
  CONTACT's ``linrol`` interpolation rule re-implemented in numpy.
"""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.optimize import brentq
from scipy.special import ellipe, ellipk

import wheelrail  # noqa: F401  (turns on x64)
from wheelrail.contact.creep import TkachenkoLaw
from wheelrail.contact.hertz import (
    KalkerLinear,
    hertz_ellipse,
    hertz_mn,
    hertz_theta,
    kalker_coefficients,
    kalker_stiffness,
    relative_curvatures,
    scale_tkachenko,
)

# ---------------------------------------------------------------------------------------------
# (a) Timoshenko & Goodier (1970) §140 table
# ---------------------------------------------------------------------------------------------

TG_THETA = [30, 35, 40, 45, 50, 55, 60, 65, 70, 75, 80, 85, 90]
TG_M = [2.731, 2.397, 2.136, 1.926, 1.754, 1.611, 1.486, 1.378, 1.284, 1.202, 1.128, 1.061, 1.000]
TG_N = [0.493, 0.530, 0.567, 0.604, 0.641, 0.678, 0.717, 0.759, 0.802, 0.846, 0.893, 0.944, 1.000]
# Entries where the exact value rounds to the printed three decimals. The others (35°, 55°,
# 65°, 70°, and n at 75°) are off by 1–2 units of the last printed digit in the classical
# table (the Hertz tables are known to carry such errors; D. H. Cooper, "Tables of Hertzian
# contact-stress coefficients", Univ. Illinois CSL report R-387, 1968); scipy agrees with
# the package there, see test_mn_matches_scipy_reference.
TG_EXACT_M = {30, 40, 45, 50, 60, 75, 80, 85, 90}
TG_EXACT_N = {30, 40, 45, 50, 55, 60, 80, 85, 90}

# Compiled once for all the scalar calls of the tests below (run eagerly, every primitive of
# the AGM/Newton code would compile alone, ~30 ms each): one program per function and input
# structure, shared by all the parametrisations.
_hertz_mn = jax.jit(hertz_mn)
_hertz_mn_jac = jax.jit(jax.jacfwd(lambda t: jnp.stack(hertz_mn(t))))
_hertz_ellipse = jax.jit(hertz_ellipse)
_kalker_coefficients = jax.jit(kalker_coefficients)
_kalker_stiffness = jax.jit(kalker_stiffness)


@pytest.mark.parametrize("theta, m_tab, n_tab", list(zip(TG_THETA, TG_M, TG_N)))
def test_mn_timoshenko_goodier_table(theta, m_tab, n_tab):
    m, n = (float(v) for v in _hertz_mn(float(theta)))
    # whole table: three significant digits up to the classical table's own errors (≤ 0.3 %)
    assert m == pytest.approx(m_tab, rel=3e-3)
    assert n == pytest.approx(n_tab, rel=3e-3)
    if theta in TG_EXACT_M:
        assert round(m, 3) == pytest.approx(m_tab, abs=1e-9)
    if theta in TG_EXACT_N:
        assert round(n, 3) == pytest.approx(n_tab, abs=1e-9)


def scipy_mn(theta_deg):
    """m, n by brentq on the eccentricity relation with scipy's K, E (parameter m = e²)."""
    c = math.cos(math.radians(theta_deg))
    ratio = (1 + c) / (1 - c)
    if abs(ratio - 1.0) < 1e-13:
        return 1.0, 1.0

    def f(e2):
        K, E = ellipk(e2), ellipe(e2)
        return (E / (1 - e2) - K) / (K - E) - ratio

    e2 = brentq(f, 1e-9, 1 - 1e-15, xtol=1e-16, rtol=1e-15, maxiter=500)
    m = (2 * ellipe(e2) / (math.pi * (1 - e2))) ** (1 / 3)
    return m, m * math.sqrt(1 - e2)


@pytest.mark.parametrize("theta", [5.0, 10.0, 20.0, 33.3, 47.0, 61.0, 77.7, 89.0, 89.999])
def test_mn_matches_scipy_reference(theta):
    m_ref, n_ref = scipy_mn(theta)
    m, n = _hertz_mn(theta)
    assert float(m) == pytest.approx(m_ref, rel=1e-9)
    assert float(n) == pytest.approx(n_ref, rel=1e-9)


def test_theta_of_curvatures():
    assert float(hertz_theta(1.0, 1.0)) == pytest.approx(90.0)
    # |B - A|/(A + B) = 0.5 -> 60 deg, either way round
    assert float(hertz_theta(1.0, 3.0)) == pytest.approx(60.0)
    assert float(hertz_theta(3.0, 1.0)) == pytest.approx(60.0)


# ---------------------------------------------------------------------------------------------
# (b) worked ellipse: wheel r = 0.46 m (conical tread) on a UIC60-like head r = 0.3 m, 100 kN
# ---------------------------------------------------------------------------------------------

E_STEEL, NU_STEEL = 210e9, 0.3


def scipy_ellipse(N, A, B, E, nu):
    """Hertz ellipse by Timoshenko & Goodier's m, n (scipy/brentq), a along A's direction."""
    theta = math.degrees(math.acos(abs(B - A) / (A + B)))
    m, n = scipy_mn(theta)
    k = (1 - nu**2) / (math.pi * E)
    c0 = (3 * math.pi * N * 2 * k / (4 * (A + B))) ** (1 / 3)
    a, b = (m * c0, n * c0) if A <= B else (n * c0, m * c0)
    return a, b, 3 * N / (2 * math.pi * a * b)


def test_relative_curvatures_wheel_rail():
    A, B = relative_curvatures(0.46, jnp.inf, 0.3)
    assert float(A) == pytest.approx(1 / 0.92)
    assert float(B) == pytest.approx(1 / 0.6)
    # concave (hollow-worn) wheel profile of radius 0.5 m reduces B
    _, B2 = relative_curvatures(0.46, -0.5, 0.3)
    assert float(B2) == pytest.approx(0.5 * (1 / 0.3 - 1 / 0.5))


def test_worked_wheel_rail_ellipse():
    A, B = relative_curvatures(0.46, jnp.inf, 0.3)
    a, b, p0 = (float(v) for v in _hertz_ellipse(100e3, A, B, E=E_STEEL, nu=NU_STEEL))
    a_ref, b_ref, p_ref = scipy_ellipse(100e3, float(A), float(B), E_STEEL, NU_STEEL)
    assert a == pytest.approx(a_ref, rel=1e-9)
    assert b == pytest.approx(b_ref, rel=1e-9)
    assert p0 == pytest.approx(p_ref, rel=1e-9)
    # A < B: the ellipse is longer in the rolling direction; magnitudes typical of the tread
    assert a > b
    assert 6e-3 < a < 8e-3 and 4.5e-3 < b < 6e-3 and 1.0e9 < p0 < 1.5e9


@pytest.mark.parametrize("A, B", [(1.087, 1.667), (1.667, 1.087), (2.0, 0.05), (0.05, 2.0),
                                  (1.0, 40.0), (3.0, 3.3)])
def test_ellipse_satisfies_hertz_relations(A, B):
    """The pressure p0·√(1 − x²/a² − y²/b²) on the computed ellipse reproduces the curvatures:
    for semi-axes α ≥ β along directions with curvatures A' ≤ B', e² = 1 − β²/α²,
    A' = p0 β (K − E)/(E* α² e²), B' = p0 β ((α/β)² E − K)/(E* α² e²)  (Johnson 1985),
    with E* = E/(2(1 − ν²)); and N = 2π p0 a b/3."""
    N = 80e3
    a, b, p0 = (float(v) for v in _hertz_ellipse(N, A, B, E=E_STEEL, nu=NU_STEEL))
    e_star = E_STEEL / (2 * (1 - NU_STEEL**2))
    alpha, beta = max(a, b), min(a, b)
    e2 = 1 - (beta / alpha) ** 2
    K, E = ellipk(e2), ellipe(e2)
    small = p0 * beta * (K - E) / (e_star * alpha**2 * e2)
    large = p0 * beta * ((alpha / beta) ** 2 * E - K) / (e_star * alpha**2 * e2)
    A_ref, B_ref = (small, large) if a >= b else (large, small)
    assert A_ref == pytest.approx(A, rel=1e-8)
    assert B_ref == pytest.approx(B, rel=1e-8)
    assert 2 * math.pi * p0 * a * b / 3 == pytest.approx(N, rel=1e-12)


def test_swapping_curvatures_swaps_axes():
    a1, b1, p1 = _hertz_ellipse(50e3, 0.8, 2.5)
    a2, b2, p2 = _hertz_ellipse(50e3, 2.5, 0.8)
    assert float(a1) == pytest.approx(float(b2), rel=1e-12)
    assert float(b1) == pytest.approx(float(a2), rel=1e-12)
    assert float(p1) == pytest.approx(float(p2), rel=1e-12)


def test_ellipse_gradients_match_finite_differences_of_reference():
    A, B, N = 1.087, 1.667, 100e3

    def ref(x):
        return np.array(scipy_ellipse(x[2], x[0], x[1], E_STEEL, NU_STEEL))

    x0 = np.array([A, B, N])
    # jitted: one compiled program instead of op-by-op tracing
    jac = jax.jit(jax.jacfwd(lambda x: jnp.stack(hertz_ellipse(x[2], x[0], x[1], E=E_STEEL,
                                                               nu=NU_STEEL))))(jnp.asarray(x0))
    for j in range(3):
        h = 1e-5 * x0[j]
        dx = np.zeros(3)
        dx[j] = h
        fd = (ref(x0 + dx) - ref(x0 - dx)) / (2 * h)
        np.testing.assert_allclose(np.asarray(jac[:, j]), fd, rtol=1e-6)


# ---------------------------------------------------------------------------------------------
# (d) circular contact; (e) no NaN at A = B and at extreme ratios
# ---------------------------------------------------------------------------------------------

def test_circular_contact():
    A = 1.3
    N = 60e3
    a, b, p0 = (float(v) for v in _hertz_ellipse(N, A, A, E=E_STEEL, nu=NU_STEEL))
    assert a == pytest.approx(b, rel=1e-14)
    R = 1 / (2 * A)  # h = r²/(2R)
    e_star = E_STEEL / (2 * (1 - NU_STEEL**2))
    assert a == pytest.approx((3 * N * R / (4 * e_star)) ** (1 / 3), rel=1e-12)
    assert p0 == pytest.approx(3 * N / (2 * math.pi * a * a), rel=1e-12)
    m, n = _hertz_mn(90.0)
    assert float(m) == pytest.approx(1.0, rel=1e-14) and float(n) == pytest.approx(1.0, rel=1e-14)


_ELLIPSE_JAC = jax.jit(jax.jacrev(
    lambda A, B, N, E, nu: jnp.stack(hertz_ellipse(N, A, B, E=E, nu=nu)),
    argnums=(0, 1, 2, 3, 4)))


def _all_grads(A, B, N):
    jac = _ELLIPSE_JAC(*(jnp.asarray(v, dtype=float) for v in (A, B, N, 2.1e11, 0.28)))
    return np.concatenate([np.asarray(j) for j in jac])


@pytest.mark.parametrize("A, B", [(1.0, 1.0), (2.5, 2.5), (1.0, 1.0 + 1e-13), (1.0, 1e6),
                                  (1e6, 1.0), (1.0, 1e-6), (1e-9, 1e9), (1e9, 1e-9)])
def test_no_nan_values_and_gradients(A, B):
    vals = np.array([float(v) for v in _hertz_ellipse(1e5, A, B)])
    assert np.all(np.isfinite(vals)) and np.all(vals > 0)
    assert np.all(np.isfinite(_all_grads(A, B, 1e5)))


def test_gradient_continuous_across_circle():
    g_circle = _all_grads(1.0, 1.0, 1e5)
    g_near = _all_grads(1.0, 1.0 + 1e-9, 1e5)
    np.testing.assert_allclose(g_circle, g_near, rtol=1e-6, atol=1e-12)


def test_second_derivatives_continuous_across_circle():
    hess = jax.jit(jax.hessian(lambda x: jnp.stack(hertz_ellipse(1e5, x[0], x[1]))))
    h0 = np.asarray(hess(jnp.array([1.0, 1.0])))
    h1 = np.asarray(hess(jnp.array([1.0, 1.0 + 1e-8])))
    assert np.all(np.isfinite(h0))
    np.testing.assert_allclose(h0, h1, rtol=1e-5, atol=1e-12 * np.abs(h0).max())


def test_gradient_continuous_at_unit_log_axis_ratio():
    """a/b = e (where the package changes evaluation formula): B/A from scipy's K, E."""
    g = math.exp(-1.0)
    e2 = 1 - g * g
    ratio = (ellipe(e2) / g**2 - ellipk(e2)) / (ellipk(e2) - ellipe(e2))
    a, b, _ = _hertz_ellipse(1e5, 1.0, ratio)
    assert float(a) / float(b) == pytest.approx(math.e, rel=1e-12)
    for sign in (1.0, -1.0):  # a/b = e and a/b = 1/e
        B = ratio**sign
        lo = _all_grads(1.0, B * (1 - 1e-10), 1e5)
        hi = _all_grads(1.0, B * (1 + 1e-10), 1e5)
        np.testing.assert_allclose(lo, hi, rtol=1e-7, atol=1e-12)


def test_zero_and_negative_load():
    for N in (0.0, -10.0):
        vals = [float(v) for v in _hertz_ellipse(N, 1.0, 2.0)]
        assert vals == [0.0, 0.0, 0.0]
        assert np.all(np.isfinite(_all_grads(1.0, 2.0, N)))


@pytest.mark.parametrize("theta", [90.0, 45.0, 1.0, 0.01])
def test_mn_no_nan(theta):
    m, n = _hertz_mn(theta)
    dm, dn = _hertz_mn_jac(theta)
    assert all(np.isfinite(float(v)) for v in (m, n, dm, dn))
    assert float(m) >= 1.0 >= float(n) > 0.0


def test_vectorised_ellipse():
    A = jnp.array([1.0, 1.087, 2.0])
    B = jnp.array([1.0, 1.667, 0.5])
    a, b, p0 = jax.jit(hertz_ellipse)(jnp.full(3, 1e5), A, B)
    for i in range(3):
        ai, bi, pi = hertz_ellipse(1e5, float(A[i]), float(B[i]))  # eager, one scalar at a time
        assert float(a[i]) == pytest.approx(float(ai), rel=1e-13)
        assert float(b[i]) == pytest.approx(float(bi), rel=1e-13)
        assert float(p0[i]) == pytest.approx(float(pi), rel=1e-13)


# ---------------------------------------------------------------------------------------------
# (c) Kalker's coefficients, Table E.3
# ---------------------------------------------------------------------------------------------

# Kalker (1990) Table E.3 by coefficient and ν; columns a/b = 0.1 ... 1.0, then
# b/a = 0.9 ... 0.1 (i.e. a/b = 1/0.9 ... 10). Typed in per row, as in the orvd transcription.
KALKER_AB = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0] + [1 / g for g in
                                                                  (0.9, 0.8, 0.7, 0.6, 0.5,
                                                                   0.4, 0.3, 0.2, 0.1)]
KALKER_NU = [0.0, 0.25, 0.5]
KALKER_C11 = [
    [2.51, 2.59, 2.68, 2.78, 2.88, 2.98, 3.09, 3.19, 3.29, 3.40,
     3.51, 3.65, 3.82, 4.06, 4.37, 4.84, 5.57, 6.96, 10.7],
    [3.31, 3.37, 3.44, 3.53, 3.62, 3.72, 3.81, 3.91, 4.01, 4.12,
     4.22, 4.36, 4.54, 4.78, 5.10, 5.57, 6.34, 7.78, 11.7],
    [4.85, 4.81, 4.80, 4.82, 4.83, 4.91, 4.97, 5.05, 5.12, 5.20,
     5.30, 5.42, 5.58, 5.80, 6.11, 6.57, 7.34, 8.82, 12.9],
]
KALKER_C22 = [
    [2.51, 2.59, 2.68, 2.78, 2.88, 2.98, 3.09, 3.19, 3.29, 3.40,
     3.51, 3.65, 3.82, 4.06, 4.37, 4.84, 5.57, 6.96, 10.7],
    [2.52, 2.63, 2.75, 2.88, 3.01, 3.14, 3.28, 3.41, 3.54, 3.67,
     3.81, 3.99, 4.21, 4.50, 4.90, 5.48, 6.40, 8.14, 12.8],
    [2.53, 2.66, 2.81, 2.98, 3.14, 3.31, 3.48, 3.65, 3.82, 3.98,
     4.16, 4.39, 4.67, 5.04, 5.56, 6.31, 7.51, 9.79, 16.0],
]
KALKER_C23 = [
    [0.334, 0.483, 0.607, 0.720, 0.827, 0.930, 1.03, 1.13, 1.23, 1.33,
     1.44, 1.58, 1.76, 2.01, 2.35, 2.88, 3.79, 5.72, 12.2],
    [0.473, 0.603, 0.715, 0.823, 0.929, 1.03, 1.14, 1.25, 1.36, 1.47,
     1.59, 1.75, 1.95, 2.23, 2.62, 3.24, 4.32, 6.63, 14.6],
    [0.731, 0.809, 0.889, 0.977, 1.07, 1.18, 1.29, 1.40, 1.51, 1.63,
     1.77, 1.94, 2.18, 2.50, 2.96, 3.70, 5.01, 7.89, 18.0],
]
KALKER = [KALKER_C11, KALKER_C22, KALKER_C23]


@pytest.mark.parametrize("inu", [0, 1, 2])
@pytest.mark.parametrize("icol", range(19))
def test_kalker_table_nodes(inu, icol):
    got = _kalker_coefficients(KALKER_AB[icol], KALKER_NU[inu])
    for k in range(3):
        want = KALKER[k][inu][icol]
        # equal to the printed digits (the table's values are reproduced at the nodes)
        assert float(got[k]) == pytest.approx(want, rel=1e-12)


def linrol_reference(aob, nu):
    """CONTACT's linrol rule (eve70a/CONTACT src/m_hertz.f90), numpy: linear in g = min(a/b,
    b/a) within the table, then quadratic Lagrange in ν on 1/C. Valid for 0.1 ≤ g ≤ 1."""
    tab = np.asarray(KALKER)  # (coef, nu, col)
    if aob <= 1.0:
        g = aob
        cols = list(range(10))  # g = 0.1..1.0
    else:
        g = 1 / aob
        cols = [18, 17, 16, 15, 14, 13, 12, 11, 10, 9]  # b/a = 0.1..1.0
    gs = np.arange(1, 11) / 10
    c_nu = np.array([[np.interp(g, gs, tab[k, i, cols]) for i in range(3)] for k in range(3)])
    w = [8 * (nu - 0.25) * (nu - 0.5), -16 * nu * (nu - 0.5), 8 * nu * (nu - 0.25)]
    return 1.0 / (w[0] / c_nu[:, 0] + w[1] / c_nu[:, 1] + w[2] / c_nu[:, 2])


@pytest.mark.parametrize("nu", [0.1, 0.28, 0.3, 0.45])
@pytest.mark.parametrize("icol", [0, 3, 7, 9, 12, 16, 18])
def test_kalker_poisson_interpolation_matches_contact_linrol_at_nodes(nu, icol):
    got = np.array([float(v) for v in _kalker_coefficients(KALKER_AB[icol], nu)])
    np.testing.assert_allclose(got, linrol_reference(KALKER_AB[icol], nu), rtol=1e-12)


def loglog_reference(aob, nu):
    """Piecewise-linear interpolation of ln C in ln(a/b) over the 19 table columns (numpy),
    then the same quadratic rule on 1/C in ν."""
    tab = np.asarray(KALKER)
    x = np.log(KALKER_AB)
    c_nu = np.array([[math.exp(np.interp(math.log(aob), x, np.log(tab[k, i])))
                      for i in range(3)] for k in range(3)])
    w = [8 * (nu - 0.25) * (nu - 0.5), -16 * nu * (nu - 0.5), 8 * nu * (nu - 0.25)]
    return 1.0 / (w[0] / c_nu[:, 0] + w[1] / c_nu[:, 1] + w[2] / c_nu[:, 2])


@pytest.mark.parametrize("aob", [0.15, 0.27, 0.55, 0.93, 1.05, 1.6, 2.2, 3.7, 7.0])
def test_kalker_between_nodes_close_to_piecewise_interpolations(aob):
    """Between the nodes the spline stays within 1 % of piecewise-linear log-log
    interpolation; for a/b ≤ 2.2 also within 1.5 % of CONTACT's linear-in-g rule (which, for
    a > b, interpolates linearly in b/a a function that grows like (b/a)^-1 and so lies above
    the curve further out: 6-14 % high at a/b = 7)."""
    got = np.array([float(v) for v in _kalker_coefficients(aob, 0.28)])
    np.testing.assert_allclose(got, loglog_reference(aob, 0.28), rtol=0.01)
    if aob <= 2.2:
        np.testing.assert_allclose(got, linrol_reference(aob, 0.28), rtol=0.015)


def _kalker_d1_d2(r):
    """First and second derivatives of (C11, C22, C23) in a/b at ν = 0.28, each by jax.grad."""
    d1, d2 = [], []
    for k in range(3):
        def f(r, k=k):
            return kalker_coefficients(r, 0.28)[k]

        d1.append(jax.grad(f)(r))
        d2.append(jax.grad(jax.grad(f))(r))
    return jnp.stack(d1), jnp.stack(d2)


# one compiled program for all the nodes and the three points around each
_kalker_d1_d2_batch = jax.jit(jax.vmap(_kalker_d1_d2))


@pytest.mark.parametrize("icol", range(1, 18))
def test_kalker_derivative_continuous_across_nodes(icol):
    node = KALKER_AB[icol]
    d1, d2 = (np.asarray(v) for v in _kalker_d1_d2_batch(
        jnp.array([node * (1 - 1e-9), node * (1 + 1e-9), node])))
    for k in range(3):
        lo, hi, at = (float(v) for v in d1[:, k])
        assert np.isfinite(lo) and np.isfinite(hi) and np.isfinite(at)
        assert lo == pytest.approx(hi, rel=1e-6)
        assert at == pytest.approx(hi, rel=1e-6)
        # second derivative too (natural cubic spline in log-log: C²)
        lo2, hi2 = float(d2[0, k]), float(d2[1, k])
        assert lo2 == pytest.approx(hi2, rel=1e-5, abs=1e-6)


@jax.jit  # one compiled program for all the parametrisations
def _kalker_values_and_grads(aob):
    vals = kalker_coefficients(aob, 0.28)
    grads = [jax.grad(lambda r, k=k: kalker_coefficients(r, 0.28)[k])(aob) for k in range(3)]
    dnu = [jax.grad(lambda v, k=k: kalker_coefficients(aob, v)[k])(0.28) for k in range(3)]
    return vals, grads, dnu


@pytest.mark.parametrize("aob", [1e-3, 0.05, 0.1, 10.0, 30.0, 1e3])
def test_kalker_extrapolation_finite_and_smooth(aob):
    vals, grads, dnu = _kalker_values_and_grads(aob)
    assert all(np.isfinite(float(v)) and float(v) > 0 for v in vals)
    assert all(np.isfinite(float(g)) for g in grads + dnu)


def test_kalker_stiffness_formula():
    a, b, G, nu = 7.2e-3, 5.4e-3, 8.1e10, 0.3
    c11, c22, c23 = (float(v) for v in _kalker_coefficients(a / b, nu))
    f11, f22, f23 = (float(v) for v in _kalker_stiffness(a, b, G, nu))
    assert f11 == pytest.approx(G * a * b * c11, rel=1e-14)
    assert f22 == pytest.approx(G * a * b * c22, rel=1e-14)
    assert f23 == pytest.approx(G * (a * b) ** 1.5 * c23, rel=1e-14)
    # at a/b = 1, nu = 0.25: Table E.3 gives C11 = 4.12, C22 = 3.67, C23 = 1.47
    f11, f22, f23 = (float(v) for v in _kalker_stiffness(5e-3, 5e-3, 8e10, 0.25))
    assert f11 == pytest.approx(8e10 * 25e-6 * 4.12, rel=1e-12)
    assert f22 == pytest.approx(8e10 * 25e-6 * 3.67, rel=1e-12)
    assert f23 == pytest.approx(8e10 * 125e-9 * 1.47, rel=1e-12)


def test_kalker_stiffness_of_vanished_contact_is_zero_and_nan_free():
    def f(N):
        a, b, _ = hertz_ellipse(N, 1.087, 1.667)
        return jnp.stack(kalker_stiffness(a, b, 8.1e10, 0.28))

    stiff = jax.jit(f)  # one compiled program per function, not op by op
    jac = jax.jit(jax.jacfwd(f))
    assert np.all(np.asarray(stiff(0.0)) == 0.0)
    for N in (0.0, 1e5):
        assert np.all(np.isfinite(np.asarray(jac(N))))
    # f ∝ N^(2/3) (f11, f22) and N (f23), since a, b ∝ N^(1/3) at fixed a/b
    r = np.asarray(stiff(2e5)) / np.asarray(stiff(1e5))
    np.testing.assert_allclose(r, [2 ** (2 / 3), 2 ** (2 / 3), 2.0], rtol=1e-12)


# ---------------------------------------------------------------------------------------------
# (f) KalkerLinear and scale_tkachenko
# ---------------------------------------------------------------------------------------------

def test_kalker_linear_forces():
    law = KalkerLinear(f11=jnp.asarray(1.2e7), f22=jnp.asarray(1.0e7), f23=jnp.asarray(3e3))
    sx, sy = law.forces(jnp.asarray(8e4), jnp.asarray(1e-3), jnp.asarray(-2e-3))
    assert float(sx) == pytest.approx(-1.2e4)
    assert float(sy) == pytest.approx(2.0e4)
    assert tuple(float(v) for v in law.slopes()) == (1.2e7, 1.0e7)
    jx = jax.grad(lambda e: law.forces(8e4, e, 0.0)[0])(0.0)
    assert float(jx) == pytest.approx(-1.2e7)


def test_kalker_linear_with_coulomb_cap():
    mu, N = 0.3, 8e4
    law = KalkerLinear(f11=jnp.asarray(1.2e7), f22=jnp.asarray(1.0e7), mu=jnp.asarray(mu))
    # tiny creepage: linear
    sx, sy = law.forces(N, 1e-7, -2e-7)
    assert float(sx) == pytest.approx(-1.2, rel=1e-6)
    assert float(sy) == pytest.approx(2.0, rel=1e-6)
    # large creepage: |S| -> mu N, direction of the linear force
    sx, sy = law.forces(N, 0.3, 0.4)
    assert math.hypot(float(sx), float(sy)) == pytest.approx(mu * N, rel=1e-9)
    assert float(sy) / float(sx) == pytest.approx((1.0e7 * 0.4) / (1.2e7 * 0.3))
    # generic point: the stated formula
    fx, fy = -1.2e7 * 1e-3, -1.0e7 * 5e-4
    r = math.hypot(fx, fy)
    fac = math.tanh(r / (mu * N)) * mu * N / r
    sx, sy = law.forces(N, 1e-3, 5e-4)
    assert float(sx) == pytest.approx(fx * fac, rel=1e-12)
    assert float(sy) == pytest.approx(fy * fac, rel=1e-12)
    # zero creepage and zero load: finite value and gradient
    for n_, ex in ((N, 0.0), (0.0, 1e-3), (-5.0, 0.0)):
        g = jax.grad(lambda n, e: law.forces(n, e, 0.0)[0], argnums=(0, 1))(n_, ex)
        assert all(np.isfinite(float(v)) for v in g)
    assert float(law.forces(0.0, 1e-2, 1e-2)[0]) == 0.0
    assert float(jax.grad(lambda e: law.forces(N, e, 0.0)[0])(0.0)) == pytest.approx(-1.2e7)


def _tk_law():
    def f(v):
        return jnp.asarray(v, dtype=jnp.float64)

    return TkachenkoLaw(psi0=f(0.25), ax=f(1.125), bx=f(0.9), cx=f(0.0022222222), dx=f(1.0),
                        ex=f(1.0), gx=f(1.0), ay=f(0.7), by=f(1.3), cy=f(0.004), dy=f(1.7),
                        ey=f(0.8), gy=f(2.7))


def test_scale_tkachenko_slopes():
    law = _tk_law()
    N = 1e5
    a, b, _ = _hertz_ellipse(N, *relative_curvatures(0.46, jnp.inf, 0.3), E=2.1e11, nu=0.28)
    f11, f22, _ = _kalker_stiffness(a, b, 2.1e11 / (2 * 1.28), 0.28)
    new = scale_tkachenko(law, f11, f22, N)
    kx, ky = new.slopes()  # d/(c e)
    assert float(N * new.psi0 * kx) == pytest.approx(float(f11), rel=1e-12)
    assert float(N * new.psi0 * ky) == pytest.approx(float(f22), rel=1e-12)
    # by hand: c = N psi0 d/(e f)
    assert float(new.cx) == pytest.approx(N * 0.25 * 1.0 / (1.0 * float(f11)), rel=1e-12)
    assert float(new.cy) == pytest.approx(N * 0.25 * 1.7 / (0.8 * float(f22)), rel=1e-12)
    for name in ("psi0", "ax", "bx", "dx", "ex", "gx", "ay", "by", "dy", "ey", "gy"):
        assert float(getattr(new, name)) == float(getattr(law, name))
    # the force slope at zero creepage (g_x = 1: smooth |.| changes it by ~4e-4 relative)
    dsx = jax.grad(lambda e: new.forces(N, e, 0.0)[0])(0.0)
    assert float(dsx) == pytest.approx(-float(f11), rel=1e-3)
    # differentiable in the stiffness
    g = jax.grad(lambda f: scale_tkachenko(law, f, f22, N).cx)(f11)
    assert np.isfinite(float(g))
