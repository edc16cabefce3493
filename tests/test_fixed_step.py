"""Constant steps on a uniform save grid as a scan (wheelrail.dynamics.fixed_step): the same
discrete map as diffrax's solve (trajectories to round-off), exact gradients in both modes
(reverse = forward to round-off, central differences to 1e-6), the block split of long save
intervals, and when the scan is (not) used."""

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from wheelrail.dynamics.fixed_step import BLOCK, block_length, scan_solve, uniform_plan
from wheelrail.dynamics.simulation import solve, state_scale
from wheelrail.io import bundled_vehicle


def _vf(t, y, p):  # two coupled damped oscillators, forced (as in test_adjoint)
    k, c = p
    x1, v1, x2, v2 = y
    return jnp.stack([v1, -k * x1 - c * v1 + 0.5 * (x2 - x1),
                      v2, -2.0 * x2 - 0.1 * v2 + 0.5 * (x1 - x2) + 0.05 * jnp.sin(3.0 * t)])


Y0 = jnp.array([1.0, 0.0, 0.0, 0.0])


def _diffrax(solver, p, ts, dt, y0=Y0):
    return diffrax.diffeqsolve(
        diffrax.ODETerm(_vf), solver, ts[0], ts[-1], dt, y0, args=p,
        saveat=diffrax.SaveAt(ts=jnp.asarray(ts)), stepsize_controller=diffrax.ConstantStepSize(),
        max_steps=100_000).ys


@pytest.mark.parametrize("solver,m", [
    (diffrax.Tsit5(), 10),   # first same as last, one block per save interval
    (diffrax.Dopri5(), 100),  # FSAL, intervals split into blocks of 50 steps
    (diffrax.Heun(), 67),     # not FSAL; 67 steps a save (prime): blocks of one step
])
def test_scan_is_diffraxs_map_and_its_gradients_are_exact(solver, m):
    """Values equal diffrax's constant-step solve to round-off; reverse mode (jax.grad of the
    scan) equals forward mode to 1e-10 and central differences to 1e-6 (relative), with
    respect to the stiffness, the damping and the initial displacement."""
    dt, nsave = 2e-3, 13
    ts = 0.25 + np.arange(nsave) * m * dt  # starts away from 0: the step times are t0 + k dt
    assert uniform_plan(solver, ts, dt, 10 ** 6) == m
    p = jnp.array([1.3, 0.1])

    def scan(q):
        return scan_solve(_vf, solver, Y0.at[0].set(q[2]), q[:2], float(ts[0]), dt, m, nsave)

    q0 = jnp.concatenate([p, jnp.array([1.0])])
    ys = np.asarray(jax.jit(scan)(q0))
    ref = np.asarray(jax.jit(lambda p: _diffrax(solver, p, ts, dt))(p))
    np.testing.assert_allclose(ys, ref, rtol=0, atol=1e-12)
    assert np.max(np.abs(ref)) > 0.1

    w = jnp.asarray(np.random.default_rng(m).uniform(0.5, 1.5, (nsave, 4)))

    def loss(q):
        return jnp.sum(w * scan(q) ** 2)

    g_rev = np.asarray(jax.jit(jax.grad(loss))(q0))
    g_fwd = np.asarray(jax.jit(jax.jacfwd(loss))(q0))
    np.testing.assert_allclose(g_rev, g_fwd, rtol=1e-10)
    h = 1e-6 * np.abs(np.asarray(q0))
    lj = jax.jit(loss)
    fd = [(float(lj(q0.at[i].add(h[i]))) - float(lj(q0.at[i].add(-h[i])))) / (2 * h[i])
          for i in range(3)]
    np.testing.assert_allclose(g_rev, fd, rtol=1e-6)
    assert block_length(m) == {10: 10, 100: 50, 67: 1}[m] and BLOCK == 64  # the splits tested


def test_scan_only_where_it_is_the_same_map():
    """The plan refuses what the scan cannot reproduce: off-grid or uneven save times, a
    traced grid, more steps than max_steps, an implicit solver, one save time."""
    tsit = diffrax.Tsit5()
    assert uniform_plan(tsit, np.linspace(0.0, 3.0, 301), 1e-3, 3000) == 10
    assert uniform_plan(tsit, jnp.linspace(0.0, 3.0, 301), 1e-3, 3000) == 10  # concrete array
    assert uniform_plan(tsit, np.linspace(0.0, 3.0, 301), 1e-3, 2999) is None
    assert uniform_plan(tsit, np.linspace(0.0, 3.0, 301), 7e-4, 10 ** 6) is None  # 14.28 steps
    assert uniform_plan(tsit, np.array([0.0, 0.01, 0.03]), 1e-3, 10 ** 6) is None  # uneven
    assert uniform_plan(tsit, np.array([0.0]), 1e-3, 10 ** 6) is None
    assert uniform_plan(diffrax.Kvaerno5(), np.linspace(0.0, 3.0, 301), 1e-3, 10 ** 6) is None
    seen_dt = []  # a traced step (diffrax accepts one): diffrax's loop, no error
    jax.jit(lambda dt: seen_dt.append(uniform_plan(tsit, np.linspace(0.0, 3.0, 301), dt, 10 ** 6))
            or dt)(1e-3)
    assert seen_dt == [None]
    seen = []
    jax.jit(lambda ts: seen.append(uniform_plan(tsit, ts, 1e-3, 10 ** 6)) or ts)(
        jnp.linspace(0.0, 3.0, 301))
    assert seen == [None]  # traced: diffrax's solve


@pytest.fixture(scope="module")
def loco():
    return bundled_vehicle("loco_2te116_worn")


KICK = {"bogie1.y": 0.009, "ws1.y": 0.009, "ws2.y": 0.009, "ws3.y": 0.009}


def test_locomotive_scan_against_diffrax_and_central_differences(loco, monkeypatch):
    """Worn locomotive, 2 s of 1 ms steps saved every 10 ms: ``solve``'s scan (the default
    for this grid) and ``loop="diffrax"`` give the same trajectory to 1e-10 of each state's
    scale, 2000 steps, success; the gradient of a loss of wheelset 1's displacement and the
    flange forces with respect to (V, primary k_y) in reverse mode equals forward mode to
    1e-9, diffrax's discrete adjoint to 1e-8 and central differences to 1e-6."""
    ts = np.linspace(0.0, 2.0, 201)
    iy = loco.state_names().index("ws1.y")
    ky0 = loco.primary.k_y

    def run(p, loop, adjoint="reverse"):
        m = eqx.tree_at(lambda m: m.primary.k_y, loco, ky0 * p[1])
        return solve(m, p[0], m.initial_state(p[0], **KICK), ts, solver="tsit5",
                     fixed_dt=1e-3, max_steps=2010, loop=loop, adjoint=adjoint)

    def loss(p, loop="scan", adjoint="reverse"):
        ys = run(p, loop, adjoint).ys
        return jnp.mean(ys[:, iy] ** 2) * 1e4 + jnp.mean(ys[:, iy + 1] ** 2) * 1e5

    import wheelrail.dynamics.simulation as sim

    calls = []  # the scan really runs for loop="scan" (and only there)
    monkeypatch.setattr(sim, "scan_solve", lambda *a, **k: calls.append(1) or scan_solve(*a, **k))
    p0 = jnp.array([31.0, 1.05])
    jax.eval_shape(lambda p: run(p, "diffrax"), p0)
    assert calls == []
    a, b = jax.jit(lambda p: (run(p, "scan"), run(p, "diffrax")))(p0)
    assert calls == [1]
    scale = np.asarray(state_scale(loco, 31.0))
    assert int(a.result) == 0 and int(a.num_steps) == 2000 == int(b.num_steps)
    np.testing.assert_allclose(np.asarray(a.ys) / scale, np.asarray(b.ys) / scale, rtol=0,
                               atol=1e-10)
    g_scan = np.asarray(jax.jit(jax.grad(loss))(p0))
    g_fwd = np.asarray(jax.jit(jax.jacfwd(lambda p: loss(p, "scan", "forward")))(p0))
    g_dfx = np.asarray(jax.jit(jax.grad(lambda p: loss(p, "diffrax")))(p0))
    np.testing.assert_allclose(g_scan, g_fwd, rtol=1e-9)
    np.testing.assert_allclose(g_scan, g_dfx, rtol=1e-8)
    lj = jax.jit(loss)
    h = np.array([1e-7, 1e-5]) * np.asarray(p0)  # V: C1 only at the 1e-5 scale (test_adjoint)
    fd = [(float(lj(p0.at[i].add(h[i]))) - float(lj(p0.at[i].add(-h[i])))) / (2 * h[i])
          for i in range(2)]
    np.testing.assert_allclose(g_scan, fd, rtol=1e-6)
    assert np.all(g_scan != 0)
