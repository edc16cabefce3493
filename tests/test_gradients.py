"""Gradient checks through the diffrax solve (reverse and forward mode) against central
finite differences, finiteness at zero creepage and flange onset, vmap over speeds, reverse
mode on a curved track and through ``simulate``, and the reporting of failed solves. The
reverse-mode path itself (wheelrail.dynamics.adjoint) is tested in tests/test_adjoint.py."""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import wheelrail as wr
from wheelrail.dynamics.simulation import simulate, solve
from wheelrail.track.layout import TrackElement, build_track

KICK = {"bogie1.y": 0.009, "ws1.y": 0.009, "ws2.y": 0.009, "ws3.y": 0.009}


@pytest.fixture(scope="module")
def loco():
    return wr.bundled_vehicle("loco_2te116_worn")


def _loss_factory(model, t_end=5.0, n=251, **solve_kw):
    """Mean square lateral displacement of wheelset 1 plus the mean flange force of wheel 2
    over a run with flange contact, as a function of (Ψ0, f0, a_x, V)."""
    ts = jnp.linspace(0.0, t_end, n)
    iy = model.state_names().index("ws1.y")

    def loss(p, adjoint="reverse"):
        psi0, f0, ax, v = p
        m = eqx.tree_at(lambda m: (m.creep.psi0, m.flange.f0, m.creep.ax), model, (psi0, f0, ax))
        y0 = m.initial_state(v, **KICK)
        raw = solve(m, v, y0, ts, solver="tsit5", adjoint=adjoint, **solve_kw)
        con = m.contact(m.assemble(), v, raw.ys)
        return jnp.mean(raw.ys[:, iy] ** 2) * 1e4 + jnp.mean(con.N2[:, 0, 1]) * 1e-4

    return loss


def _central_fd(f, p, rel=1e-6):
    out = []
    for i in range(p.size):
        h = rel * abs(float(p[i]))
        e = jnp.zeros(p.size).at[i].set(h)
        out.append((f(p + e) - f(p - e)) / (2 * h))
    return np.asarray(out)


@pytest.mark.slow
def test_gradient_adaptive_solve_matches_finite_differences(loco):
    """Adaptive controller: AD differentiates the accepted step sequence as frozen, while FD
    also sees the steps move, so the two differ by about the solver's error, not by 1e-6.
    At rtol 1e-10 (FD step 1e-4 relative, above the step-size noise) they agree to 0.5 %;
    the exact 1e-6 check of constant-step solves is in tests/test_adjoint.py."""
    loss = _loss_factory(loco, t_end=4.0, n=201, rtol=1e-10, atol=1e-12, max_steps=50_000)
    p0 = jnp.array([0.25, 0.25, 1.125, 30.0])
    g = np.asarray(jax.jit(jax.grad(loss))(p0))
    fd = _central_fd(jax.jit(loss), p0, rel=1e-4)
    np.testing.assert_allclose(g[[0, 1, 3]], fd[[0, 1, 3]], rtol=5e-3)


def test_no_nan_at_zero_creepage_and_flange_onset(loco):
    args = loco.run_args(30.0)
    names = loco.state_names()
    centred = loco.initial_state(30.0)  # pure rolling: every creepage is exactly zero
    onset = centred.at[names.index("ws1.y")].set(float(loco.geometry.flange_clearance))
    # jitted (one compilation for both states; run eagerly, every primitive compiles alone)
    jac_fn = jax.jit(jax.jacfwd(lambda s: wr.vector_field(0.0, s, args)))
    for y in (centred, onset):
        jac = jac_fn(y)
        assert np.all(np.isfinite(np.asarray(jac)))

    def scalar(model, y):
        return jnp.sum(wr.vector_field(0.0, y, model.run_args(30.0)) ** 2)

    grad_fn = eqx.filter_jit(eqx.filter_grad(scalar))
    for y in (centred, onset):
        grads = grad_fn(loco, y)
        leaves = jax.tree_util.tree_leaves(grads)
        assert all(np.all(np.isfinite(np.asarray(leaf))) for leaf in leaves)


def test_vmap_over_speeds_equals_single_runs(loco):
    ts = jnp.linspace(0.0, 2.0, 101)
    speeds = jnp.array([12.0, 22.0, 31.0])

    def run(v):
        # constant steps: an adaptive controller may accept a different step sequence when
        # batched kernels round differently, which moves results by up to the solver tolerance
        return solve(loco, v, loco.initial_state(v, **KICK), ts, solver="tsit5",
                     fixed_dt=1e-3).ys

    batch = jax.jit(jax.vmap(run))(speeds)
    single = jax.jit(run)
    for i, v in enumerate(speeds):
        # batched kernels may round differently (seen: 5e-9 relative after 2 s of hunting);
        # any modelling difference between the paths would show at the 1e-3 level
        np.testing.assert_allclose(np.asarray(batch[i]), np.asarray(single(v)), rtol=1e-7, atol=1e-10)


def test_reverse_mode_on_a_curved_track_matches_forward_mode(loco):
    """Tracks enter through the same vector field: reverse mode on a spiral into a 1500 m
    curve equals forward mode (constant steps, saves on the step grid)."""
    trk = build_track([TrackElement("straight", 10.0), TrackElement("spiral", 20.0),
                       TrackElement("curve", 200.0, radius=1500.0, cant=0.05)])
    ts = jnp.linspace(0.0, 1.0, 101)
    iy = loco.state_names().index("ws1.y")

    def loss(p, adjoint):
        v, ky = p
        m = eqx.tree_at(lambda m: m.primary.k_y, loco, loco.primary.k_y * ky)
        raw = solve(m, v, m.initial_state(v, **{"ws1.y": 0.004}), ts, solver="tsit5",
                    fixed_dt=1e-3, max_steps=1010, track=trk, adjoint=adjoint)
        return jnp.mean(raw.ys[:, iy] ** 2) * 1e4

    p = jnp.array([25.0, 1.0])
    g_rev = np.asarray(jax.jit(jax.grad(lambda p: loss(p, "reverse")))(p))
    g_fwd = np.asarray(jax.jit(jax.jacfwd(lambda p: loss(p, "forward")))(p))
    assert np.all(g_fwd != 0)
    np.testing.assert_allclose(g_rev, g_fwd, rtol=1e-9)


def test_reverse_mode_through_simulate_adaptive(loco):
    """jax.grad through simulate (adaptive Tsit5, save grid traced inside its jit) equals
    forward mode (both differentiate the accepted steps frozen; they differ by round-off in
    the step sequence, ~5e-10 seen)."""

    def loss(v, adjoint):
        sol = simulate(loco, v, 0.5, init={"ws1.y": 0.005}, n_save=51, solver="tsit5",
                       max_steps=4000, adjoint=adjoint)
        return jnp.mean(sol.y[:, 0] ** 2) * 1e4

    # jitted: run eagerly, every post-processing primitive of the derivative compiles alone
    g = float(jax.jit(jax.grad(loss), static_argnums=1)(30.0, "reverse"))
    ref = float(jax.jit(jax.jacfwd(loss), static_argnums=1)(30.0, "forward"))
    assert g != 0.0
    np.testing.assert_allclose(g, ref, rtol=1e-8)


def test_failed_solve_reports_why(loco):
    sol = wr.simulate(loco, 30.0, 5.0, init=KICK, max_steps=20)
    assert not sol.success
    assert "max_steps_reached" in sol.message


def test_linear_stability_uses_jacfwd_eigenvalues(loco):
    """The eigenvalues at 20 m/s (stable) all have negative real parts; at 35 m/s the hunting
    pair is unstable."""
    assert np.max(wr.eigenvalues(loco, 20.0).real) < 0
    lam = wr.eigenvalues(loco, 35.0)
    assert lam[0].real > 0 and abs(lam[0].imag) > 1.0
