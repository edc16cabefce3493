"""Reverse mode through a solve (issue 12, docs/adjoint.md): the upstream defect it works
around, a property test of the discrete adjoint on a toy ODE (run lengths, save grids on and
off the step grid, checkpoint counts, vmapped batches, traced save grids, adaptive steps), and
the worn locomotive against forward mode and central differences."""

import functools

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from wheelrail.dynamics.adjoint import ReplayConfig, solve_discrete_adjoint
from wheelrail.dynamics.simulation import solve
from wheelrail.io import bundled_vehicle

# ---------------------------------------------------------------------------------------------
# toy ODE: two coupled damped oscillators (the upstream reproducer of docs/adjoint.md)


def _vf(t, y, p):
    k, c = p
    x1, v1, x2, v2 = y
    return jnp.stack([v1, -k * x1 - c * v1 + 0.5 * (x2 - x1),
                      v2, -2.0 * x2 - 0.1 * v2 + 0.5 * (x1 - x2) + 0.05 * jnp.sin(3.0 * t)])


TERM = diffrax.ODETerm(_vf)
Y0 = jnp.array([1.0, 0.0, 0.0, 0.0])


def _raw(p, ts, adjoint, controller=None, dt0=1e-3, max_steps=16384, y0=Y0):
    """Plain diffrax, as the library calls it."""
    sol = diffrax.diffeqsolve(
        TERM, diffrax.Tsit5(), ts[0], ts[-1], dt0, y0, args=p, saveat=diffrax.SaveAt(ts=ts),
        stepsize_controller=controller or diffrax.ConstantStepSize(), adjoint=adjoint,
        max_steps=max_steps, throw=False)
    return sol


def _ours(p, ts, checkpoints, controller=None, dt0=1e-3, max_steps=16384, y0=Y0):
    """The library's reverse path: diffrax's values, wheelrail's discrete adjoint."""
    ctrl = controller or diffrax.ConstantStepSize()

    def primal(y0, p, ts):
        sol = _raw(p, ts, diffrax.RecursiveCheckpointAdjoint(checkpoints=checkpoints), ctrl,
                   dt0, max_steps, y0)
        return sol.ys, sol.result._value, sol.stats["num_accepted_steps"]

    cfg = ReplayConfig(TERM, diffrax.Tsit5(), ctrl, dt0, max_steps, checkpoints)
    return solve_discrete_adjoint(primal, cfg, y0, p, ts)[0]


# -- (a) the upstream defect ------------------------------------------------------------------

TS_BAD = jnp.linspace(0.0, 3.0, 301)  # 3000 steps of 1 ms, every 10th step end is a save time
P0 = jnp.array([1.3, 0.1])


def _rca_row(i, checkpoints=128):
    """Row i of d ys / d k by reverse mode through raw diffrax, and by forward mode."""
    def f(k):
        return _raw(jnp.array([k, 0.1]), TS_BAD,
                    diffrax.RecursiveCheckpointAdjoint(checkpoints=checkpoints)).ys

    ys, vjp = jax.vjp(f, 1.3)
    rev = vjp(jnp.zeros_like(ys).at[i].set(1.0))[0]
    fwd = jax.jacfwd(lambda k: _raw(jnp.array([k, 0.1]), TS_BAD, diffrax.ForwardMode()).ys[i])(1.3)
    return rev, jnp.sum(fwd)


@functools.cache
def _rca_rows():
    """Rows 239 (the one that loses its cotangent) and 238 (a neighbour), computed once for
    both tests below (one compiled program)."""
    return jax.tree.map(float, jax.jit(lambda: (_rca_row(239), _rca_row(238)))())


@pytest.mark.xfail(strict=True, reason=(
    "upstream defect (diffrax 0.7.2 / equinox 0.13.8, docs/adjoint.md): "
    "RecursiveCheckpointAdjoint drops the cotangent of ys[239]. If this XPASSES, upstream "
    "changed: re-evaluate wheelrail.dynamics.adjoint and docs/adjoint.md."))
def test_upstream_recursive_checkpoint_gradient_is_correct():
    rev, fwd = _rca_rows()[0]
    np.testing.assert_allclose(rev, fwd, rtol=1e-9)


def test_upstream_defect_signature():
    """Today's signature: the gradient of ys[239] is exactly 0 in reverse mode, not in forward
    mode, while the neighbouring row is right (skips once the defect is gone)."""
    (rev, fwd), (rev2, fwd2) = _rca_rows()
    if np.isclose(rev, fwd, rtol=1e-9):
        pytest.skip("the upstream defect no longer reproduces (see the xfail test)")
    assert rev == 0.0 and fwd != 0.0
    np.testing.assert_allclose(rev2, fwd2, rtol=1e-9)


# -- (b) property test on the toy -------------------------------------------------------------

def _grid(kind, T, n, rng, dt=1e-3):
    if kind == "on":  # save times on the step grid
        return np.linspace(0.0, T, n)
    inner = np.sort(rng.uniform(0.0, T, n - 2))
    if kind == "mixed":  # half of them on the grid
        inner[::2] = np.round(inner[::2] / dt) * dt
    return np.concatenate([[0.0], np.sort(inner), [T]])


_RNG = np.random.default_rng(20240612)
CASES = [  # (T [s], save grid, number of saves, checkpoints, batch, controller, traced ts)
    (3.0, "on", 301, 128, 1, "const", False),    # the upstream failing case
    (3.0, "on", 301, None, 1, "const", False),   # fails upstream too (90 checkpoints)
    (12.0, "on", 1201, 128, 3, "const", False),
    (0.5, "off", 7, 1, 1, "const", False),
    (2.5005, "on", 37, 16, 2, "const", False),   # T/dt not an integer: first step is dt0
    (float(np.round(_RNG.uniform(0.5, 12.0), 3)), "mixed", 97, 5000, 1, "const", False),
    (float(np.round(_RNG.uniform(0.5, 12.0), 3)), "off", 50, 64, 3, "const", True),
    (4.0, "on", 401, 128, 2, "pid", False),
    (float(np.round(_RNG.uniform(0.5, 12.0), 3)), "off", 61, 7, 1, "pid", True),
]


@pytest.mark.parametrize("T,kind,nsave,checkpoints,batch,ctrl,traced", CASES)
def test_discrete_adjoint_property(T, kind, nsave, checkpoints, batch, ctrl, traced):
    """Reverse mode (wheelrail's adjoint) equals forward mode to 1e-8 and central differences
    to 1e-6 (relative, gradient of a weighted sum of squares w.r.t. stiffness, damping and the
    initial displacement), for every element of a vmapped batch; values are diffrax's."""
    rng = np.random.default_rng(int(T * 1000) + nsave)
    ts = jnp.asarray(_grid(kind, T, nsave, rng))
    w = jnp.asarray(rng.uniform(0.5, 1.5, (nsave, 4)))
    controller = diffrax.PIDController(rtol=1e-9, atol=1e-11) if ctrl == "pid" else None
    dt0 = 1e-3
    max_steps = int(T / dt0) + 10 if ctrl == "const" else 16384

    def loss(q, ts, mode):
        p, y0 = q[:2], Y0.at[0].set(q[2])
        if mode == "reverse":
            ys = _ours(p, ts, checkpoints, controller, dt0, max_steps, y0)
        else:
            ys = _raw(p, ts, diffrax.ForwardMode(), controller, dt0, max_steps, y0).ys
        return jnp.sum(w * ys ** 2)

    qs = jnp.stack([jnp.array([1.3 + 0.2 * b, 0.1 + 0.03 * b, 1.0 - 0.1 * b]) for b in range(batch)])
    if traced:  # save grids as traced (and batched) arguments, as identification passes them
        tss = jnp.stack([ts] * batch)
        g_rev = jax.jit(jax.vmap(jax.grad(lambda q, t: loss(q, t, "reverse"))))(qs, tss)
        g_fwd = jax.jit(jax.vmap(jax.jacfwd(lambda q, t: loss(q, t, "forward"))))(qs, tss)
    else:
        g_rev = jax.jit(jax.vmap(jax.grad(lambda q: loss(q, ts, "reverse"))))(qs)
        g_fwd = jax.jit(jax.vmap(jax.jacfwd(lambda q: loss(q, ts, "forward"))))(qs)
    np.testing.assert_allclose(g_rev, g_fwd, rtol=1e-8, atol=1e-8 * float(jnp.max(jnp.abs(g_fwd))))

    # central differences of the last element, and its values against plain diffrax (one jit)
    q = qs[-1]
    h = 1e-6 * jnp.abs(q)
    steps = jnp.concatenate([jnp.diag(h), -jnp.diag(h)])

    def check(q):
        losses = jax.vmap(lambda d: loss(q + d, ts, "reverse"))(steps)
        y0 = Y0.at[0].set(q[2])
        ys = _ours(q[:2], ts, checkpoints, controller, dt0, max_steps, y0)
        ref = _raw(q[:2], ts, diffrax.RecursiveCheckpointAdjoint(checkpoints), controller, dt0,
                   max_steps, y0).ys
        return losses, ys, ref

    losses, ys, ref = jax.jit(check)(q)
    fd = (losses[:3] - losses[3:]) / (2 * h)
    np.testing.assert_allclose(g_rev[-1], fd, rtol=1e-6)
    assert np.array_equal(np.asarray(ys), np.asarray(ref))  # the values are diffrax's, bitwise


# -- (c), (d) the worn locomotive -------------------------------------------------------------

KICK = {"bogie1.y": 0.009, "ws1.y": 0.009, "ws2.y": 0.009, "ws3.y": 0.009}


@pytest.fixture(scope="module")
def loco():
    return bundled_vehicle("loco_2te116_worn")


# Both run lengths save 501 times on the 1 ms step grid (every 6 ms over 3 s, every 16 ms over
# 8 s) with one static step bound, so that the save grid is an argument and one compiled
# value, reverse and forward program serves both (the parameters are arguments too).
N_SAVE = 501
MAX_STEPS = 8010


def _loco_loss(model):
    """Mean square lateral displacement of wheelset 1 plus the mean flange force of wheel 2,
    constant 1 ms steps, saved on the step grid ``ts``, as a function of (f0, V, and the primary
    k_y and the creep law's Ψ0 and a_x relative to their file values)."""
    iy = model.state_names().index("ws1.y")
    ky0, psi00, ax0 = model.primary.k_y, model.creep.psi0, model.creep.ax

    def loss(p, ts, adjoint="reverse"):
        f0, v, ky, psi0, ax = p
        m = eqx.tree_at(lambda m: (m.flange.f0, m.primary.k_y, m.creep.psi0, m.creep.ax),
                        model, (f0, ky0 * ky, psi00 * psi0, ax0 * ax))
        raw = solve(m, v, m.initial_state(v, **KICK), ts, solver="tsit5", adjoint=adjoint,
                    fixed_dt=1e-3, max_steps=MAX_STEPS)
        con = m.contact(m.assemble(), v, raw.ys)
        return jnp.mean(raw.ys[:, iy] ** 2) * 1e4 + jnp.mean(con.N2[:, 0, 1]) * 1e-4

    return loss


@pytest.fixture(scope="module")
def loco_programs(loco):
    """The loss, its reverse-mode gradient and its forward-mode Jacobian, each jitted once."""
    loss = _loco_loss(loco)
    return (jax.jit(loss), jax.jit(jax.grad(loss)),
            jax.jit(jax.jacfwd(lambda p, ts: loss(p, ts, "forward"))))


# Central-difference steps (relative), from a step study at the six points of the test (CD
# against forward mode at 3e-6 ... 1e-4 of each value): the loss's f0 dependence carries noise
# at the 1e-6 level for steps below 3e-5, so f0 gets 1e-4 (errors <= 5.0e-7); V is only C1 at
# the 1e-5 scale (creep regularisation), so it gets 1e-7 (<= 8.6e-8); k_y 1e-5 (<= 8.7e-9),
# Ψ0 1e-6 (<= 1.2e-8). a_x (the Tkachenko law's coefficient, 6.9e-5 in the file) moves the loss
# by too little for central differences at 1e-6 (their error was 5e-4 ... 2 of its derivative
# at the relative steps tried, 3e-7 ... 3e-5): its reverse-mode derivative is checked against
# forward mode only.
FD_REL = (1e-4, 1e-7, 1e-5, 1e-6)


@pytest.mark.slow
@pytest.mark.parametrize("t_end", [3.0, 8.0])
def test_locomotive_reverse_and_forward_match_central_differences(loco_programs, t_end):
    """Issue 12's acceptance check: three seeded random points (f0, V in 25-35 m/s, primary
    k_y; the creep law's Ψ0 and a_x too, each drawn from its own generator so that the three
    points in (f0, V, k_y) stay those of issue 12), save grid on the step grid; reverse and
    forward mode vs central differences, 1e-6 (a_x: reverse = forward only, see FD_REL)."""
    f, g_rev, g_fwd = loco_programs
    ts = jnp.linspace(0.0, t_end, N_SAVE)
    assert np.allclose(np.asarray(ts) * 1000, np.round(np.asarray(ts) * 1000), atol=1e-9)
    rng, rng_creep, rng_ax = (np.random.default_rng(s) for s in (12, 13, 14))
    for _ in range(3):
        p = jnp.array([rng.uniform(0.2, 0.35), rng.uniform(25.0, 35.0), rng.uniform(0.8, 1.2),
                       rng_creep.uniform(0.8, 1.2), rng_ax.uniform(0.8, 1.2)])
        fd = []
        for i in range(len(FD_REL)):
            h = FD_REL[i] * abs(float(p[i]))
            e = jnp.zeros(p.size).at[i].set(h)
            fd.append((f(p + e, ts) - f(p - e, ts)) / (2 * h))
        fd = np.asarray(fd)
        rev, fwd = np.asarray(g_rev(p, ts)), np.asarray(g_fwd(p, ts))
        np.testing.assert_allclose(rev[:4], fd, rtol=1e-6)
        np.testing.assert_allclose(fwd[:4], fd, rtol=1e-6)
        assert rev[4] != 0.0
        np.testing.assert_allclose(rev, fwd, rtol=1e-8)


def test_locomotive_vmap_grad_equals_per_element(loco):
    """vmap(grad) over three speeds equals the per-element gradients to round-off (1 s,
    constant steps)."""
    ts = jnp.linspace(0.0, 1.0, 101)
    iy = loco.state_names().index("ws1.y")

    def loss(v, adjoint="reverse"):
        raw = solve(loco, v, loco.initial_state(v, **KICK), ts, solver="tsit5", fixed_dt=1e-3,
                    max_steps=1010, adjoint=adjoint)
        return jnp.mean(raw.ys[:, iy] ** 2) * 1e4

    speeds = jnp.array([25.0, 30.0, 35.0])
    batch = np.asarray(jax.jit(jax.vmap(jax.grad(loss)))(speeds))
    g = jax.jit(jax.grad(loss))
    single = np.array([float(g(v)) for v in speeds])
    assert np.all(single != 0)
    np.testing.assert_allclose(batch, single, rtol=1e-10)
