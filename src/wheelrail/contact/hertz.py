r"""Hertz normal contact of the wheel–rail pair and Kalker's linear creep theory.

Everything used in the dynamics is pure JAX: finite in value *and* in ``jax.grad`` for every
admissible input (including a circular contact A = B and very slender ellipses), SI units.

Hertz contact (H. Hertz, 1882; S. Timoshenko & J. N. Goodier, *Theory of Elasticity*, 3rd ed.,
McGraw-Hill 1970, §140 "Pressure between two bodies in contact. General case")
----------------------------------------------------------------------------------------------

The undeformed gap between the two bodies near the first point of contact is
``h(x, y) = A x² + B y²`` with the *relative principal curvatures*
``A = ½(1/R1x + 1/R2x)``, ``B = ½(1/R1y + 1/R2y)`` (both > 0). Here, for the wheel–rail pair,
``x`` is the rolling (longitudinal) direction and ``y`` the lateral direction in the contact
plane; see :func:`relative_curvatures`. Under a normal load N the contact area is an ellipse
with semi-axes

* ``a`` — along x, the **rolling direction**,
* ``b`` — along y, the **lateral direction**,

and the semi-ellipsoidal Hertz pressure with peak ``p0 = 3N/(2πab)``. The axis along the
direction of the *smaller* curvature is the major one: A < B (usual on the tread: wheel
rolling radius ≈ 0.46 m, rail head 0.3 m) gives a > b; A > B gives a < b.

Timoshenko & Goodier write ``a_major = m·c0``, ``a_minor = n·c0`` with
``c0 = (3πN(k1+k2)/(4(A+B)))^{1/3}``, ``k = (1−ν²)/(πE)``, and tabulate m, n against
``θ = arccos(|B−A|/(A+B))``. With the eccentricity ``e² = 1 − g²``, ``g = a_minor/a_major``,
and the complete elliptic integrals K(e), E(e):

* curvature ratio ``B'/A' = (E/g² − K)/(K − E)`` (B' the larger curvature),
* ``m = (2E/(π g²))^{1/3}``, ``n = m·g`` (so m = n = 1 for θ = 90°).

The eccentricity relation is solved for ``t = ln(a/b)`` (signed: t > 0 ⇔ a > b ⇔ A < B) by a
fixed number of Newton iterations on ``ln(B/A) = sign(t)·L(|t|)``; ``L`` is convex with slope
between 3/2 (circle) and 2 (slender ellipse), so Newton started at ``|ln(B/A)|/1.5`` (right of
the root) converges monotonically. The derivative is supplied by the implicit-function theorem
(:func:`jax.custom_jvp`), so gradients are exact and never NaN. K and E are computed with the
arithmetic–geometric mean in a form without the cancellation of ``K − E`` near the circle
(Abramowitz & Stegun, *Handbook of Mathematical Functions*, §17.6); near the circle √(ab) is
written with Carlson's symmetric integral R_G (E(e) = 2 R_G(0, 1−e², 1)), smooth in t, so that
second derivatives are right at A = B too.

Kalker's linear theory
----------------------

Creep coefficients C11, C22, C23 from J. J. Kalker, *Three-dimensional elastic bodies in
rolling contact*, Kluwer 1990, Table E.3 (as embedded in Vollebregt's CONTACT, repository
``eve70a/CONTACT``, file ``src/m_hertz.f90``, subroutine ``linrol``; the numbers were checked
against a second public transcription, the ORVD project's
``libs/wheel_rail_contact/src/kalker_coefficient_table.cc``). Creep stiffnesses
``f11 = G ab C11``, ``f22 = G ab C22``, ``f23 = G (ab)^{3/2} C23`` (Kalker 1990; the usual
form of the linear theory in wheel–rail texts, e.g. Knothe & Stichel, *Rail Vehicle Dynamics*).
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .base import AbstractCreepLaw
from .creep import TkachenkoLaw

__all__ = [
    "KALKER_TABLE_E3",
    "KalkerLinear",
    "hertz_ellipse",
    "hertz_mn",
    "hertz_theta",
    "kalker_coefficients",
    "kalker_stiffness",
    "relative_curvatures",
    "scale_tkachenko",
]

_AGM_ITERS = 12  # AGM converges quadratically; 12 steps suffice for g = b/a down to 1e-100
_NEWTON_ITERS = 8  # monotone Newton from the right: |error| < 1e-15 for |ln(B/A)| ≤ 60
_CURV_FLOOR = 1e-12  # [1/m] curvatures are floored here (Hertz needs A, B > 0)


# ---------------------------------------------------------------------------------------------
# Geometry
# ---------------------------------------------------------------------------------------------

def relative_curvatures(r_wheel_rolling, r_wheel_transverse, r_rail_transverse):
    r"""Relative principal curvatures ``(A, B)`` [1/m] of a wheel on a straight rail.

    ``A = ½(1/r_wheel_rolling + 1/R_rail,x)`` with ``R_rail,x = ∞`` (straight rail): the
    curvature in the rolling direction x.
    ``B = ½(1/r_wheel_transverse + 1/r_rail_transverse)``: the curvature in the lateral
    direction y (in the plane of the profiles).

    Sign convention for the transverse radii: **positive = convex** (the surface bulges towards
    the other body, centre of curvature inside its own body), **negative = concave**. The rail
    head is convex (r_rail_transverse > 0, e.g. 0.3 m for UIC60); a conical tread has
    ``r_wheel_transverse = jnp.inf``; a hollow-worn tread or the flange root is concave
    (r_wheel_transverse < 0, with ``|r_wheel_transverse| > r_rail_transverse`` for a Hertz
    contact, B > 0). Pass ``jnp.inf`` for a straight generator; all radii in metres.
    """
    A = 0.5 / jnp.asarray(r_wheel_rolling)
    B = 0.5 * (1.0 / jnp.asarray(r_wheel_transverse) + 1.0 / jnp.asarray(r_rail_transverse))
    return A, B


def hertz_theta(A, B):
    r"""Timoshenko & Goodier's auxiliary angle ``θ = arccos(|B − A|/(A + B))`` in degrees
    (90° for a circular contact, → 0° for a very slender ellipse)."""
    A = jnp.asarray(A)
    B = jnp.asarray(B)
    return jnp.degrees(jnp.arccos(jnp.abs(B - A) / (A + B)))


# ---------------------------------------------------------------------------------------------
# Complete elliptic integrals by the AGM, written without cancellation near the circle
# ---------------------------------------------------------------------------------------------

def _agm_elliptic(g, delta):
    r"""K(m), E(m) and ``σ = S/δ`` for the parameter ``m = 1 − g²`` (modulus² e² = m),
    ``0 < g ≤ 1``, ``δ = 1 − g`` (passed separately so that it is accurate for g → 1).

    AGM (A&S §17.6): ``a0 = 1, b0 = g, c0² = m``; ``a_{n+1} = (a_n+b_n)/2``,
    ``b_{n+1} = √(a_n b_n)``, ``c_{n+1} = c_n²/(4 a_{n+1})``; ``K = π/(2 a_∞)``,
    ``E = K (1 − S)``, ``S = Σ 2^{n−1} c_n²``. All c_n (n ≥ 1) are proportional to δ, so
    we carry ``γ_n = c_n/δ`` and ``σ = S/δ`` and never subtract nearly equal numbers:
    ``K − E = K δ σ``.
    """
    sigma = 0.5 * (1.0 + g)  # n = 0 term: c0²/2 /δ = (1+g)/2
    a = 0.5 * (1.0 + g)
    b = jnp.sqrt(g)
    gamma = 0.5 * jnp.ones_like(g)  # c1/δ
    sigma = sigma + delta * gamma * gamma  # n = 1: 2^0 c1²/δ

    def agm_step(n, carry):
        a, b, gamma, sigma = carry
        a_next = 0.5 * (a + b)
        b = jnp.sqrt(a * b)
        gamma = delta * gamma * gamma / (4.0 * a_next)  # c_{n+1}/δ
        sigma = sigma + (2.0**n) * delta * gamma * gamma
        return a_next, b, gamma, sigma

    # a loop, not unrolled: the program (and its derivatives) compile several times faster
    a, b, gamma, sigma = jax.lax.fori_loop(1, _AGM_ITERS, agm_step, (a, b, gamma, sigma))
    K = jnp.pi / (2.0 * a)
    E = K * (1.0 - delta * sigma)
    return K, E, sigma


def _log_curvature_ratio(s):
    r"""``L(s) = ln(B'/A')`` (larger over smaller curvature) for an ellipse with
    ``ln(a_major/a_minor) = s ≥ 0``: ``B'/A' = (E/g² − K)/(K − E) = (1 + g − σ)/(g² σ)``."""
    g = jnp.exp(-s)
    delta = -jnp.expm1(-s)
    _, _, sigma = _agm_elliptic(g, delta)
    return jnp.log(1.0 + g - sigma) - jnp.log(sigma) + 2.0 * s


_dlog_curvature_ratio = jax.jit(jnp.vectorize(jax.grad(_log_curvature_ratio)))


@jax.jit
def _newton_log_axis_ratio(u):
    v = jnp.abs(u)
    t = v / 1.5  # L(s) ≥ 1.5 s: start right of the root; L convex ⇒ monotone convergence
    dL = _dlog_curvature_ratio

    def newton_step(_, t):
        return jnp.maximum(t - (_log_curvature_ratio(t) - v) / dL(t), 0.0)

    t = jax.lax.fori_loop(0, _NEWTON_ITERS, newton_step, t)
    return jnp.sign(u) * t


@jax.custom_jvp
def _log_axis_ratio(u):
    """Signed ``t = ln(a/b)`` solving ``ln(B/A) = u = sign(t)·L(|t|)`` (see module doc)."""
    return _newton_log_axis_ratio(u)


@_log_axis_ratio.defjvp
def _log_axis_ratio_jvp(primals, tangents):
    (u,), (u_dot,) = primals, tangents
    t = _log_axis_ratio(u)
    # implicit function theorem: dt/du = 1/F'(t), F'(t) = L'(|t|) (even, ≥ 3/2, never 0)
    dF = _dlog_curvature_ratio(jnp.abs(t))
    return t, u_dot / dF


@jax.jit
def _mean_radius_factor(t):
    r"""``√(ab)/c0 = (4 R_G(0, e^t, e^{−t})/π)^{1/3}`` with Carlson's symmetric integral R_G
    (``E(e) = 2 R_G(0, 1−e², 1)``, so this equals ``(2E(e)/π)^{1/3} e^{|t|/6}``, i.e.
    a_major = m c0, a_minor = n c0 with m³ = 2E/(π g²)). An even, smooth function of t.

    Near the circle (|t| < 1) it is evaluated by the AGM started at ``(e^{t/2}, e^{−t/2})``,
    whose first step is ``(cosh(t/2), 1)``, ``c1 = sinh(t/2)`` — smooth in t, so derivatives of
    every order are right at t = 0; further out by the |t| form, which has no cancellation there.
    """
    # symmetric form: R_G(0, b0², a0²) = π/(4M)·((a0²+b0²)/2 − Σ_{n≥1} 2^{n−1} c_n²)
    ts = jnp.clip(t, -1.0, 1.0)
    a = jnp.cosh(0.5 * ts)
    b = jnp.ones_like(ts)
    c = jnp.sinh(0.5 * ts)
    total = jnp.cosh(ts) - c * c

    def agm_step(n, carry):
        a, b, c, total = carry
        a_next = 0.5 * (a + b)
        b = jnp.sqrt(a * b)
        c = c * c / (4.0 * a_next)
        return a_next, b, c, total - (2.0**n) * c * c

    a, b, c, total = jax.lax.fori_loop(1, _AGM_ITERS, agm_step, (a, b, c, total))
    near = jnp.cbrt(total / a)  # (4/π · π/(4M) · total)^{1/3}
    # |t| form: (2E(e)/π)^{1/3} e^{|t|/6}, g = e^{−|t|}
    s = jnp.maximum(jnp.abs(t), 0.5)
    g = jnp.exp(-s)
    _, E, _ = _agm_elliptic(g, -jnp.expm1(-s))
    far = jnp.cbrt(2.0 * E / jnp.pi) * jnp.exp(s / 6.0)
    return jnp.where(jnp.abs(t) < 1.0, near, far)


# ---------------------------------------------------------------------------------------------
# Public Hertz functions
# ---------------------------------------------------------------------------------------------

def hertz_mn(theta_deg):
    r"""Hertz coefficients ``(m, n)`` of Timoshenko & Goodier (1970, §140) for
    ``θ = arccos(|B−A|/(A+B))`` in degrees, ``0 < θ ≤ 90``.

    ``a_major = m·c0``, ``a_minor = n·c0``, ``c0 = (3πN(k1+k2)/(4(A+B)))^{1/3}``; m ≥ 1 ≥ n,
    m = n = 1 at θ = 90° (circle); m → ∞, n → 0 as θ → 0. Computed exactly from the complete
    elliptic integrals (not interpolated from the table): ``m³ = 2E(e)/(π(1−e²))``,
    ``n = m·√(1−e²)``, with e solving ``(1+cos θ)/(1−cos θ) = (E/(1−e²) − K)/(K − E)``.
    """
    th = jnp.radians(jnp.asarray(theta_deg, dtype=float))
    c = jnp.clip(jnp.cos(th), 0.0, 1.0 - 1e-15)
    u = jnp.log1p(c) - jnp.log1p(-c)  # ln(B'/A') ≥ 0
    t = _log_axis_ratio(u)
    s = jnp.abs(t)
    g = jnp.exp(-s)
    _, E, _ = _agm_elliptic(g, -jnp.expm1(-s))
    m = jnp.cbrt(2.0 * E / jnp.pi) * jnp.exp(2.0 * s / 3.0)  # (2E/(π g²))^{1/3}
    return m, m * g


def hertz_ellipse(normal_load, A, B, E=2.1e11, nu=0.28):
    r"""Hertz contact ellipse of two bodies of the same material.

    Parameters: ``normal_load`` N [N] (≤ 0 gives a = b = p0 = 0 with finite gradients);
    ``A``, ``B`` relative principal curvatures [1/m] along the rolling direction x and the
    lateral direction y (see :func:`relative_curvatures`; must be > 0, floored at 1e-12);
    ``E`` Young's modulus [Pa], ``nu`` Poisson's ratio of both bodies (k1 = k2 = (1−ν²)/(πE)).

    Returns ``(a, b, p0)``: ``a`` the semi-axis in the **rolling direction** x [m], ``b`` the
    semi-axis in the **lateral direction** y [m], ``p0 = 3N/(2πab)`` the peak pressure [Pa].
    A < B gives a > b (a = m·c0, b = n·c0); A > B gives a < b (a = n·c0, b = m·c0); A = B
    gives the circle a = b = (3N R/(4E*))^{1/3} with R = 1/(2A), E* = E/(2(1−ν²)).
    Differentiable in all arguments; the axis ratio is the Newton/implicit-gradient solution
    described in the module docstring.
    """
    N = jnp.asarray(normal_load, dtype=float)
    A = jnp.maximum(jnp.asarray(A, dtype=float), _CURV_FLOOR)
    B = jnp.maximum(jnp.asarray(B, dtype=float), _CURV_FLOOR)
    pos = N > 0.0
    N_safe = jnp.where(pos, N, 1.0)  # double-where: no cbrt(0) in the gradient
    k = (1.0 - nu * nu) / (jnp.pi * E)
    c0 = jnp.cbrt(3.0 * jnp.pi * N_safe * (2.0 * k) / (4.0 * (A + B)))
    t = _log_axis_ratio(jnp.log(B) - jnp.log(A))  # ln(a/b)
    sqrt_ab = c0 * _mean_radius_factor(t)
    a = sqrt_ab * jnp.exp(0.5 * t)
    b = sqrt_ab * jnp.exp(-0.5 * t)
    p0 = 3.0 * N_safe / (2.0 * jnp.pi * a * b)
    zero = jnp.zeros_like(a)
    return jnp.where(pos, a, zero), jnp.where(pos, b, zero), jnp.where(pos, p0, zero)


# ---------------------------------------------------------------------------------------------
# Kalker's creep coefficients, Table E.3
# ---------------------------------------------------------------------------------------------

# Kalker (1990), Table E.3, as transcribed in eve70a/CONTACT src/m_hertz.f90 (subroutine linrol,
# array cij). Rows: g = 0.1, 0.2, ..., 1.0; per row (C11 at ν = 0, .25, .5), (C22 ...), (C23 ...).
# "a<b": g = a/b; "a>b": g = b/a. (CONTACT's example program usetab_table.f90 has a typo,
# 1.15 for C23(a/b = 0.8, ν = .25); Table E.3 and m_hertz.f90 read 1.25.)
KALKER_TABLE_E3 = {
    "g": (0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0),
    "nu": (0.0, 0.25, 0.5),
    "a<b": (
        ((2.51, 3.31, 4.85), (2.51, 2.52, 2.53), (0.334, 0.473, 0.731)),
        ((2.59, 3.37, 4.81), (2.59, 2.63, 2.66), (0.483, 0.603, 0.809)),
        ((2.68, 3.44, 4.80), (2.68, 2.75, 2.81), (0.607, 0.715, 0.889)),
        ((2.78, 3.53, 4.82), (2.78, 2.88, 2.98), (0.720, 0.823, 0.977)),
        ((2.88, 3.62, 4.83), (2.88, 3.01, 3.14), (0.827, 0.929, 1.07)),
        ((2.98, 3.72, 4.91), (2.98, 3.14, 3.31), (0.930, 1.03, 1.18)),
        ((3.09, 3.81, 4.97), (3.09, 3.28, 3.48), (1.03, 1.14, 1.29)),
        ((3.19, 3.91, 5.05), (3.19, 3.41, 3.65), (1.13, 1.25, 1.40)),
        ((3.29, 4.01, 5.12), (3.29, 3.54, 3.82), (1.23, 1.36, 1.51)),
        ((3.40, 4.12, 5.20), (3.40, 3.67, 3.98), (1.33, 1.47, 1.63)),
    ),
    "a>b": (
        ((10.7, 11.7, 12.9), (10.7, 12.8, 16.0), (12.2, 14.6, 18.0)),
        ((6.96, 7.78, 8.82), (6.96, 8.14, 9.79), (5.72, 6.63, 7.89)),
        ((5.57, 6.34, 7.34), (5.57, 6.40, 7.51), (3.79, 4.32, 5.01)),
        ((4.84, 5.57, 6.57), (4.84, 5.48, 6.31), (2.88, 3.24, 3.70)),
        ((4.37, 5.10, 6.11), (4.37, 4.90, 5.56), (2.35, 2.62, 2.96)),
        ((4.06, 4.78, 5.80), (4.06, 4.50, 5.04), (2.01, 2.23, 2.50)),
        ((3.82, 4.54, 5.58), (3.82, 4.21, 4.67), (1.76, 1.95, 2.18)),
        ((3.65, 4.36, 5.42), (3.65, 3.99, 4.39), (1.58, 1.75, 1.94)),
        ((3.51, 4.22, 5.30), (3.51, 3.81, 4.16), (1.44, 1.59, 1.77)),
        ((3.40, 4.12, 5.20), (3.40, 3.67, 3.98), (1.33, 1.47, 1.63)),
    ),
}


def _build_kalker_splines():
    """Natural cubic splines of ln C against x = ln(a/b) on Kalker's 19 nodes, per (coef, ν)."""
    g = np.asarray(KALKER_TABLE_E3["g"])
    lo = np.asarray(KALKER_TABLE_E3["a<b"], dtype=float)  # (10, 3 coef, 3 nu), a/b = g
    hi = np.asarray(KALKER_TABLE_E3["a>b"], dtype=float)  # (10, 3, 3), a/b = 1/g
    x = np.concatenate([np.log(g), -np.log(g[-2::-1])])  # ascending, 19 nodes
    vals = np.concatenate([lo, hi[-2::-1]], axis=0)  # (19, 3, 3)
    y = np.log(vals).reshape(len(x), 9).T  # (9, 19)
    n = len(x)
    h = np.diff(x)
    # natural spline: M0 = M_{n-1} = 0; tridiagonal system for interior second derivatives
    mat = np.zeros((n, n))
    rhs = np.zeros((9, n))
    mat[0, 0] = mat[-1, -1] = 1.0
    for i in range(1, n - 1):
        mat[i, i - 1] = h[i - 1] / 6.0
        mat[i, i] = (h[i - 1] + h[i]) / 3.0
        mat[i, i + 1] = h[i] / 6.0
        rhs[:, i] = (y[:, i + 1] - y[:, i]) / h[i] - (y[:, i] - y[:, i - 1]) / h[i - 1]
    M = np.linalg.solve(mat, rhs.T).T  # (9, 19)
    slope0 = (y[:, 1] - y[:, 0]) / h[0] - h[0] * (2 * M[:, 0] + M[:, 1]) / 6.0
    slope1 = (y[:, -1] - y[:, -2]) / h[-1] + h[-1] * (M[:, -2] + 2 * M[:, -1]) / 6.0
    return x, y, M, slope0, slope1


_KX, _KY, _KM, _KS0, _KS1 = _build_kalker_splines()


def _kalker_log_spline(x):
    """ln C for the 9 (coef, ν) tables at x = ln(a/b); shape (9, *x.shape). C² everywhere
    (natural spline inside [ln 0.1, ln 10], linear continuation of ln C outside)."""
    xs = jnp.asarray(_KX)
    ys = jnp.asarray(_KY)
    Ms = jnp.asarray(_KM)
    xc = jnp.clip(x, xs[0], xs[-1])
    i = jnp.clip(jnp.searchsorted(xs, xc, side="right") - 1, 0, len(_KX) - 2)
    x0, x1 = xs[i], xs[i + 1]
    h = x1 - x0
    wa = (x1 - xc) / h
    wb = 1.0 - wa
    y0, y1 = ys[:, i], ys[:, i + 1]
    M0, M1 = Ms[:, i], Ms[:, i + 1]
    inner = wa * y0 + wb * y1 + ((wa**3 - wa) * M0 + (wb**3 - wb) * M1) * h * h / 6.0
    s0 = jnp.asarray(_KS0).reshape((9,) + (1,) * jnp.ndim(x))
    s1 = jnp.asarray(_KS1).reshape((9,) + (1,) * jnp.ndim(x))
    y_first = ys[:, 0].reshape(s0.shape)
    y_last = ys[:, -1].reshape(s1.shape)
    below = y_first + s0 * (x - xs[0])
    above = y_last + s1 * (x - xs[-1])
    return jnp.where(x < xs[0], below, jnp.where(x > xs[-1], above, inner))


def kalker_coefficients(axis_ratio, nu=0.28):
    r"""Kalker's creep coefficients ``(C11, C22, C23)`` for the semi-axis ratio
    ``axis_ratio = a/b`` (a rolling, b lateral) and Poisson's ratio ``nu`` ∈ [0, 0.5].

    Source: Kalker (1990), Table E.3 (see :data:`KALKER_TABLE_E3`; exact at the table's nodes
    a/b = 0.1, …, 1.0 and b/a = 0.1, …, 0.9 for ν = 0, 0.25, 0.5). Interpolation:

    * in a/b: natural cubic spline of ``ln C`` in ``ln(a/b)`` (C², positive), continued
      linearly in ``ln C`` beyond the table (a/b < 0.1 or > 10), which keeps C¹/C² continuity
      but is an extrapolation — Kalker's slender-ellipse asymptotes are not used;
    * in ν: quadratic Lagrange interpolation of ``1/C`` through ν = 0, 0.25, 0.5, as in
      CONTACT's ``linrol`` (``1/C11`` is exactly linear in ν for slender ellipses,
      C11 → π²/(4(1−ν))).

    Differentiable (continuous first and second derivatives) in both arguments.
    """
    x = jnp.log(jnp.maximum(jnp.asarray(axis_ratio, dtype=float), 1e-300))
    logc = _kalker_log_spline(x)  # (9, ...)
    inv = jnp.exp(-logc).reshape((3, 3) + jnp.shape(x))  # (coef, nu, ...)
    nu = jnp.asarray(nu, dtype=float)
    w0 = 8.0 * (nu - 0.25) * (nu - 0.5)
    w1 = -16.0 * nu * (nu - 0.5)
    w2 = 8.0 * nu * (nu - 0.25)
    c = 1.0 / (w0 * inv[:, 0] + w1 * inv[:, 1] + w2 * inv[:, 2])
    return c[0], c[1], c[2]


def kalker_stiffness(a, b, G, nu):
    r"""Kalker's linear creep stiffnesses ``(f11, f22, f23)`` for a Hertz ellipse with semi-axes
    ``a`` (rolling) and ``b`` (lateral) [m], shear modulus ``G`` [Pa] and Poisson ratio ``nu``:
    ``f11 = G ab C11`` [N], ``f22 = G ab C22`` [N], ``f23 = G (ab)^{3/2} C23`` [N·m]
    (Kalker 1990). ``G = E/(2(1+ν))``. A vanished ellipse (a or b ≤ 0, e.g. from
    :func:`hertz_ellipse` at zero load) gives zero stiffnesses with finite gradients.
    """
    a = jnp.asarray(a, dtype=float)
    b = jnp.asarray(b, dtype=float)
    pos = (a > 0.0) & (b > 0.0)
    a_s = jnp.where(pos, a, 1.0)  # double-where: no 0/0 or √0 in the gradient
    b_s = jnp.where(pos, b, 1.0)
    c11, c22, c23 = kalker_coefficients(a_s / b_s, nu)
    ab = a_s * b_s
    zero = jnp.zeros_like(ab)
    f11 = jnp.where(pos, G * ab * c11, zero)
    f22 = jnp.where(pos, G * ab * c22, zero)
    f23 = jnp.where(pos, G * ab * jnp.sqrt(ab) * c23, zero)
    return f11, f22, f23


# ---------------------------------------------------------------------------------------------
# Creep laws
# ---------------------------------------------------------------------------------------------

def _tanh_over_x_sq(q):
    """tanh(√q)/√q for q ≥ 0, finite in value and gradient at q = 0 (double-where)."""
    small = q < 1e-8
    qs = jnp.where(small, 1.0, q)
    r = jnp.sqrt(qs)
    return jnp.where(small, 1.0 - q / 3.0 + 2.0 * q * q / 15.0, jnp.tanh(r) / r)


class KalkerLinear(AbstractCreepLaw):
    r"""Kalker's linear creep law: ``S_x = −f11 ε_x``, ``S_y = −f22 ε_y`` (spin ``f23`` is carried
    for completeness; the present dynamics has no spin creepage).

    Same interface and sign convention as :class:`wheelrail.contact.creep.TkachenkoLaw`:
    ``forces(normal, eps_x, eps_y) -> (S_x, S_y)`` [N], the force of the rail on the wheel,
    opposing the creepage. ``normal`` is only used by the optional Coulomb cap: with
    ``mu`` given, the linear force ``F_lin`` is saturated smoothly,
    ``F = F_lin · tanh(|F_lin|/(μN))·μN/|F_lin|`` (slope f11, f22 at zero creepage,
    ``|F| → μN`` at large creepage, zero for N ≤ 0). Default: no cap (``mu=None``).
    """

    f11: jnp.ndarray
    f22: jnp.ndarray
    f23: jnp.ndarray = eqx.field(default_factory=lambda: jnp.asarray(0.0))
    mu: jnp.ndarray | None = None

    def forces(self, normal, eps_x, eps_y, speed=None):
        """Creep forces ``(S_x, S_y)`` [N] in the wheel's contact frame (``speed`` unused)."""
        fx = -self.f11 * eps_x
        fy = -self.f22 * eps_y
        if self.mu is None:
            return fx, fy
        mun = jnp.maximum(self.mu * normal, 0.0)
        pos = mun > 0.0
        mun_safe = jnp.where(pos, mun, 1.0)
        q = (fx * fx + fy * fy) / (mun_safe * mun_safe)
        factor = jnp.where(pos, _tanh_over_x_sq(q), 0.0)
        return fx * factor, fy * factor

    def slopes(self):
        """Force per unit creepage at zero creepage, ``(f11, f22)`` [N].

        (For :class:`TkachenkoLaw`, ``slopes()`` is the dimensionless ``dk/dε``; its force
        slope is ``N Ψ0 dk/dε``.)"""
        return self.f11, self.f22

    def creep_stiffness(self, normal):
        """``(f11, f22)`` [N]: the linear law's slopes do not depend on the load here (they
        were computed from the Hertz ellipse of the static wheel load)."""
        return self.f11, self.f22


def scale_tkachenko(law: TkachenkoLaw, f11, f22, normal) -> TkachenkoLaw:
    r"""Copy of a Tkachenko law whose initial force slopes equal Kalker's ``f11``, ``f22``.

    The initial slope of ``S_x = −N Ψ0 k_x(ε_x)`` is ``N Ψ0 d_x/(c_x e_x)`` (Tkachenko's
    ``dk/dε(0) = d/(c e)``); it is set to ``f11`` by ``c_x ← N Ψ0 d_x/(e_x f11)`` (likewise
    ``c_y`` with ``f22``) via :func:`equinox.tree_at`. All other coefficients (a, b, d, e, g,
    Ψ0) are kept, so the large-creepage part of the curve, where ``a ε² + b|ε| ≫ c``, keeps its
    shape and saturation level; only the creepage scale of the initial rise changes. ``normal``
    is the wheel load N [N] at which the slopes are matched (the Tkachenko force is ∝ N, Kalker's
    f11 ∝ N^{2/3}, so the match holds at that load only).
    """
    n_psi = jnp.asarray(normal, dtype=float) * law.psi0
    cx = n_psi * law.dx / (law.ex * jnp.asarray(f11, dtype=float))
    cy = n_psi * law.dy / (law.ey * jnp.asarray(f22, dtype=float))
    return eqx.tree_at(lambda lw: (lw.cx, lw.cy), law, (cx, cy))

