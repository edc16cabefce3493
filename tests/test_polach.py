"""Polach's (2005) creep-force law, :mod:`wheelrail.contact.polach`.

Expected values are computed here in numpy directly from Polach's equations as printed
(``C`` with the direction cosines, ``ε = (2/3) C π a² b s/(Nμ)``, ``F = (2Nμ/π)[…]``), i.e.
not through the rearranged, regularised form the package evaluates.
"""

import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import wheelrail  # noqa: F401  (turns on x64)
from wheelrail.contact.hertz import (
    hertz_ellipse,
    kalker_coefficients,
    kalker_stiffness,
    relative_curvatures,
)
from wheelrail.contact.polach import POLACH_DRY, POLACH_WET, PolachLaw, adhesion_curve

Q = 113e3  # [N] reference wheel load
R_WHEEL = 0.525  # [m]
R_RAIL = 0.3  # [m]
V = 20.0  # [m/s]


def make(params=POLACH_DRY, speed=V):
    return PolachLaw.from_contact(**params, wheel_load=Q, r_wheel=R_WHEEL, r_rail_head=R_RAIL,
                                  speed_ref=speed)


DRY = make(POLACH_DRY)
WET = make(POLACH_WET)


def polach_numpy(law, N, sx, sy, speed):
    """Polach (2005) resultant and components, straight from the paper's formulas (numpy)."""
    p = {k: float(getattr(law, k)) for k in
         ("k_a", "k_s", "mu0", "A", "B", "a_ref", "b_ref", "q_ref", "G", "c11", "c22")}
    s = math.hypot(sx, sy)
    w = s * speed
    mu = p["mu0"] * ((1 - p["A"]) * math.exp(-p["B"] * w) + p["A"])
    a = p["a_ref"] * (N / p["q_ref"]) ** (1 / 3)
    b = p["b_ref"] * (N / p["q_ref"]) ** (1 / 3)
    C = 3 / 8 * p["G"] / a * math.sqrt((p["c11"] * sx / s) ** 2 + (p["c22"] * sy / s) ** 2)
    eps = 2 / 3 * C * math.pi * a * a * b / (N * mu) * s
    ka, ks = p["k_a"], p["k_s"]
    F = 2 * N * mu / math.pi * (ka * eps / (1 + (ka * eps) ** 2) + math.atan(ks * eps))
    return F, F * sx / s, F * sy / s, mu, eps


def test_from_contact_matches_hertz_and_kalker():
    A_c, B_c = relative_curvatures(R_WHEEL, jnp.inf, R_RAIL)
    a, b, _ = hertz_ellipse(Q, A_c, B_c)
    c11, c22, _ = kalker_coefficients(a / b, 0.28)
    np.testing.assert_allclose([DRY.a_ref, DRY.b_ref, DRY.c11, DRY.c22], [a, b, c11, c22],
                               rtol=1e-14)
    np.testing.assert_allclose(DRY.G, 2.1e11 / (2 * 1.28), rtol=1e-15)
    assert float(DRY.a_ref) > float(DRY.b_ref)  # tread on a rail head: a > b
    # slopes(): Kalker's f11, f22 reduced by (kA + kS)/2
    f11, f22, _ = kalker_stiffness(a, b, DRY.G, 0.28)
    red = 0.5 * (POLACH_DRY["k_a"] + POLACH_DRY["k_s"])
    np.testing.assert_allclose(DRY.slopes(), (red * f11, red * f22), rtol=1e-13)


@pytest.mark.parametrize("sx, sy, N, speed", [(0.01, 0.004, 90e3, 15.0), (-0.002, 0.0, Q, 20.0),
                                             (0.0, 0.05, 60e3, 30.0), (0.3, -0.2, 150e3, 0.0)])
def test_value_against_hand_computation(sx, sy, N, speed):
    _, Fx, Fy, _, _ = polach_numpy(DRY, N, sx, sy, speed)
    Sx, Sy = DRY.forces(N, sx, sy, speed)
    np.testing.assert_allclose([Sx, Sy], [-Fx, -Fy], rtol=1e-12, atol=1e-9)


def test_value_hand_computed_point():
    # one point written out: sx = 0.01, sy = 0, N = Q, V = 20 m/s, dry parameters
    a, b = float(DRY.a_ref), float(DRY.b_ref)
    mu = 0.55 * (0.6 * math.exp(-0.6 * 0.01 * 20.0) + 0.4)
    C = 3 / 8 * float(DRY.G) / a * float(DRY.c11)
    eps = 2 / 3 * C * math.pi * a * a * b / (Q * mu) * 0.01
    F = 2 * Q * mu / math.pi * (eps / (1 + eps**2) + math.atan(0.4 * eps))
    Sx, Sy = DRY.forces(Q, 0.01, 0.0)  # speed defaults to speed_ref = 20 m/s
    np.testing.assert_allclose(Sx, -F, rtol=1e-12)
    assert float(Sy) == 0.0
    np.testing.assert_allclose(adhesion_curve(DRY, 0.01), F / Q, rtol=1e-12)


@jax.jit  # one compiled program for both laws (run eagerly, every primitive compiles alone)
def _initial_slopes(law, s0):
    dfx = jax.grad(lambda e: -law.forces(Q, e, 0.0)[0])(s0)
    dfy = jax.grad(lambda e: -law.forces(Q, 0.0, e)[1])(s0)
    return dfx, dfy


_zero_creep_jacobian = jax.jit(
    lambda law: jax.jacobian(lambda e: jnp.stack(law.forces(Q, e[0], e[1])))(jnp.zeros(2)))


@pytest.mark.parametrize("law", [DRY, WET], ids=["dry", "wet"])
def test_initial_slope(law):
    red = 0.5 * (float(law.k_a) + float(law.k_s))
    gab = float(law.G) * float(law.a_ref) * float(law.b_ref)
    fx_exp, fy_exp = red * gab * float(law.c11), red * gab * float(law.c22)
    np.testing.assert_allclose(law.slopes(), (fx_exp, fy_exp), rtol=1e-14)
    for s0 in (0.0, 1e-7, -1e-7):
        dfx, dfy = _initial_slopes(law, s0)
        np.testing.assert_allclose(dfx, fx_exp, rtol=1e-6)
        np.testing.assert_allclose(dfy, fy_exp, rtol=1e-6)
    # at exactly zero creepage the Jacobian is diagonal (linear-theory form)
    J = _zero_creep_jacobian(law)
    np.testing.assert_allclose(J, -np.diag([fx_exp, fy_exp]), rtol=1e-12, atol=1e-6)


def test_odd_symmetry_and_direction():
    rng = np.random.default_rng(0)
    for law in (DRY, WET):
        for _ in range(20):
            sx, sy = rng.normal(scale=0.02, size=2)
            N = rng.uniform(30e3, 150e3)
            speed = rng.uniform(0.0, 40.0)
            Sx, Sy = (float(v) for v in law.forces(N, sx, sy, speed))
            Mx, My = (float(v) for v in law.forces(N, -sx, -sy, speed))
            np.testing.assert_allclose([Mx, My], [-Sx, -Sy], rtol=1e-14, atol=1e-12)
            F = math.hypot(Sx, Sy)
            s = math.hypot(sx, sy)
            assert abs(Sx * sy - Sy * sx) <= 1e-12 * F * s  # resultant along the creepage
            assert Sx * sx + Sy * sy < 0.0  # and opposing it


@jax.jit  # one compiled program for all the points and both laws
def _all_grads_jit(law, N, sx, sy, speed):
    def total(lw, N, sx, sy, speed):
        Sx, Sy = lw.forces(N, sx, sy, speed)
        return Sx + 2.0 * Sy

    val = total(law, N, sx, sy, speed)
    g_law = eqx.filter_grad(total)(law, N, sx, sy, speed)
    g_args = jax.grad(total, argnums=(1, 2, 3, 4))(law, N, sx, sy, speed)
    return [val, *g_args, *jax.tree_util.tree_leaves(g_law)]


def _all_grads(law, N, sx, sy, speed):
    return np.array([float(x) for x in _all_grads_jit(law, N, sx, sy, speed)])


@pytest.mark.parametrize("N, sx, sy", [(Q, 0.0, 0.0), (0.0, 0.01, 0.0), (0.0, 0.0, 0.0),
                                       (-5e3, 0.01, -0.02), (1e-3, 0.01, 0.0)])
def test_finite_at_zero_creepage_and_zero_load(N, sx, sy):
    for law in (DRY, WET):
        vals = _all_grads(law, jnp.asarray(N), jnp.asarray(sx), jnp.asarray(sy), jnp.asarray(V))
        assert np.all(np.isfinite(vals)), vals
    if N <= 0.0:
        Sx, Sy = DRY.forces(N, sx, sy)
        assert float(Sx) == 0.0 and float(Sy) == 0.0
    if sx == 0.0 and sy == 0.0:
        Sx, Sy = DRY.forces(N, sx, sy)
        assert float(Sx) == 0.0 and float(Sy) == 0.0


# compiled once per direction and shape for the loops below (eagerly, every primitive compiles
# alone at every new shape)
_adhesion_curve = jax.jit(adhesion_curve, static_argnames="direction")
_friction = jax.jit(lambda law, w: law.friction(w))


def test_saturation_bounded_by_mu0():
    s = jnp.concatenate([jnp.zeros(1), jnp.logspace(-7, 3, 400)])
    for law in (DRY, WET, make(POLACH_DRY, 0.0)):
        for speed in (0.0, 5.0, 20.0, 60.0):
            for N in (20e3, Q, 200e3):
                for direction in "xy":
                    k = np.asarray(_adhesion_curve(law, s, direction, speed, N))
                    assert np.all(k >= 0.0)
                    assert np.all(k < float(law.mu0))
                    # never above the local friction μ(w) either
                    mu = np.asarray(_friction(law, np.asarray(s) * speed))
                    assert np.all(k <= mu * (1 + 1e-14))


def test_saturation_asymptote():
    # as ε → ∞ the bracket → π/2, so F → N μ(w); with B = 0 (or V = 0) F/N → μ0.
    # Deficit: bracket = π/2 − (1/kS − 1/kA)/ε + O(ε⁻³).
    law0 = eqx.tree_at(lambda lw: lw.B, DRY, jnp.asarray(0.0))
    for s in (1.0, 10.0, 100.0):
        k = float(adhesion_curve(law0, s, speed=20.0))
        _, _, _, mu, eps = polach_numpy(law0, Q, s, 0.0, 20.0)
        assert mu == 0.55
        deficit = 2 / math.pi * (1 / 0.4 - 1 / 1.0) / eps
        np.testing.assert_allclose(1.0 - k / 0.55, deficit, rtol=1e-3)
    assert abs(float(adhesion_curve(law0, 1e3, speed=20.0)) - 0.55) < 1e-4
    # with B > 0 and V > 0: F/N → μ(sV) → μ∞ = A μ0
    for s in (10.0, 100.0):
        k = float(adhesion_curve(DRY, s, speed=20.0))
        mu = float(DRY.friction(s * 20.0))
        assert abs(k / mu - 1.0) < 5e-3
    np.testing.assert_allclose(adhesion_curve(DRY, 100.0, speed=20.0), 0.4 * 0.55, rtol=5e-3)


def test_falling_friction_peak():
    s = jnp.linspace(0.0, 0.2, 4001)
    peaks = {}
    for name, law in (("dry", DRY), ("wet", WET)):
        for direction in "xy":
            k = np.asarray(_adhesion_curve(law, s, direction, speed=20.0))
            i = int(np.argmax(k))
            assert 0 < i < len(s) - 1
            assert np.all(np.diff(k[: i + 1]) > 0.0)  # rises up to the peak
            assert np.all(np.diff(k[i:]) < 0.0)  # and falls after it
            peaks[name, direction] = (float(k[i]), float(s[i]))
    for direction in "xy":
        assert peaks["dry", direction][1] < 0.05
        assert peaks["wet", direction][0] < peaks["dry", direction][0]
    # Polach's dry set at 20 m/s: peak adhesion ≈ 0.40 near 2.6 % creepage
    assert 0.38 < peaks["dry", "x"][0] < 0.42
    assert 0.21 < peaks["wet", "x"][0] < 0.24
    # without the falling friction (V = 0) the curve rises monotonically
    k0 = np.asarray(_adhesion_curve(DRY, s, speed=0.0))
    assert np.all(np.diff(k0) > 0.0)


def test_load_scaling_linear_range():
    a1, b1 = DRY.semi_axes(Q)
    a2, b2 = DRY.semi_axes(2 * Q)
    np.testing.assert_allclose([a2 / a1, b2 / b1], [2 ** (1 / 3)] * 2, rtol=1e-14)
    for sx, sy in ((1e-6, 0.0), (0.0, 1e-6), (7e-7, -5e-7)):
        F1 = np.hypot(*DRY.forces(Q, sx, sy))
        F2 = np.hypot(*DRY.forces(2 * Q, sx, sy))
        np.testing.assert_allclose(F2 / F1, 2 ** (2 / 3), rtol=1e-6)


@pytest.mark.parametrize("name", ["k_a", "mu0", "B"])
@pytest.mark.parametrize("sx, sy", [(0.01, 0.003), (0.002, -0.004), (0.08, 0.0)])
def test_parameter_gradients_vs_finite_differences(name, sx, sy):
    def force(p):
        law = eqx.tree_at(lambda lw: getattr(lw, name), DRY, p)
        Sx, Sy = law.forces(95e3, sx, sy, 20.0)
        return Sx + 0.7 * Sy

    p0 = getattr(DRY, name)
    g = float(jax.grad(force)(p0))
    h = 1e-5 * float(p0)
    fd = (float(force(p0 + h)) - float(force(p0 - h))) / (2 * h)
    assert abs(g) > 0.0
    np.testing.assert_allclose(g, fd, rtol=1e-6)


def test_jit_and_vmap():
    s = jnp.linspace(-0.05, 0.05, 101)
    ref_x, ref_y = DRY.forces(Q, s, 0.5 * s, 20.0)  # broadcasting
    f = jax.jit(lambda law, e: law.forces(Q, e, 0.5 * e, 20.0))
    jx, jy = f(DRY, s)
    # the vmapped functions below are jitted: one compiled program each, not op by op
    vx, vy = jax.jit(jax.vmap(lambda e: DRY.forces(Q, e, 0.5 * e, 20.0)))(s)
    for a, b in ((jx, ref_x), (jy, ref_y), (vx, ref_x), (vy, ref_y)):
        np.testing.assert_allclose(a, b, rtol=1e-13, atol=1e-9)
    # vmap over the load and the speed, jit of the adhesion curve, vmap of its gradient
    loads = jnp.array([50e3, Q, 150e3])
    k = jax.jit(jax.vmap(lambda n: adhesion_curve(DRY, s, normal=n)))(loads)
    assert k.shape == (3, 101)
    kj = jax.jit(adhesion_curve, static_argnames="direction")(DRY, s, direction="y")
    np.testing.assert_allclose(kj, adhesion_curve(DRY, s, "y"), rtol=1e-13)
    dk = jax.jit(jax.vmap(jax.grad(lambda e: adhesion_curve(DRY, e))))(s)
    assert np.all(np.isfinite(dk))
    # a law with batched parameters under vmap
    laws = jax.vmap(lambda mu: eqx.tree_at(lambda lw: lw.mu0, DRY, mu))(jnp.array([0.3, 0.55]))
    kb = jax.jit(jax.vmap(lambda lw: adhesion_curve(lw, 0.03)))(laws)
    assert kb.shape == (2,) and float(kb[0]) < float(kb[1])


def test_adhesion_curve_direction_and_sign():
    s = jnp.array([-0.02, 0.0, 0.02])
    k = adhesion_curve(DRY, s, "x")
    assert float(k[0]) < 0.0 == float(k[1]) < float(k[2])
    with pytest.raises(ValueError):
        adhesion_curve(DRY, s, "z")
