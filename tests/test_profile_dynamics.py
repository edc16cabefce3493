"""The locomotive on profile-based geometry: gradients with respect to the flange-wear parameter
through a full simulation against finite differences, and a vmap sweep over wear that compiles
once."""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import wheelrail as wr
from wheelrail.dynamics.simulation import solve

KICK = {"bogie1.y": 0.018, "ws1.y": 0.018, "ws2.y": 0.018, "ws3.y": 0.018}


@pytest.fixture(scope="module")
def loco():
    return wr.bundled_vehicle("loco_2te116_worn_profile")


def _loss(model, ts):
    iy = model.state_names().index("ws1.y")

    def loss(wear):
        m = eqx.tree_at(lambda m: m.geometry.wear, model, wear)
        raw = solve(m, 30.0, m.initial_state(30.0, **KICK), ts, solver="tsit5", fixed_dt=1e-3,
                    max_steps=4000)
        con = m.contact(m.assemble(), 30.0, raw.ys)
        return jnp.mean(raw.ys[:, iy] ** 2) * 1e4 + jnp.mean(con.N2) * 1e-4

    return loss


# the contact of a state, jitted (run eagerly, every primitive of the profile contact would
# compile alone)
_contact = eqx.filter_jit(lambda m, y: m.contact(m.assemble(), 30.0, y))


@pytest.mark.slow
def test_gradient_wrt_flange_wear_through_simulation(loco):
    loss = _loss(loco, jnp.linspace(0.0, 2.0, 101))
    # one compiled program for the values and the gradient (the values under jax.grad are
    # those of the plain solve, docs/adjoint.md); a second program would cost more than the
    # two extra reverse passes
    vg = jax.jit(jax.value_and_grad(loss))
    f = lambda w: vg(w)[0]  # noqa: E731
    w0 = 0.006
    con = _contact(loco, loco.initial_state(30.0, **KICK))
    assert float(jnp.max(con.N2)) > 0  # the run starts in flange contact
    grad = float(vg(w0)[1])
    # the tables are C¹ (Catmull–Rom), not C², so the central difference converges only once
    # h is well below the table steps (seen: 1e-6 -> 3.5e-4 rel., 1e-7 -> 1.6e-5, 1e-8 -> 1e-7)
    h = 1e-8
    fd = float((f(w0 + h) - f(w0 - h)) / (2 * h))
    assert np.isfinite(grad) and abs(fd) > 0
    assert grad == pytest.approx(fd, rel=1e-5)


def test_vmap_sweep_over_wear_compiles_once(loco):
    traces = []
    ts = jnp.linspace(0.0, 0.5, 26)

    def run(wear):
        traces.append(1)
        m = eqx.tree_at(lambda m: m.geometry.wear, loco, wear)
        return solve(m, 30.0, m.initial_state(30.0, **KICK), ts, solver="tsit5").ys

    sweep = jax.jit(jax.vmap(run))
    a = sweep(jnp.array([0.0, 0.004, 0.008]))
    b = sweep(jnp.array([0.001, 0.002, 0.003]))
    assert len(traces) == 1
    assert np.all(np.isfinite(np.asarray(a))) and np.all(np.isfinite(np.asarray(b)))
    # more thinning = more clearance: at the same start the flange force falls with wear
    wears = (0.0, 0.004, 0.008)
    n2 = []
    for i, w in enumerate(wears):
        m = eqx.tree_at(lambda m: m.geometry.wear, loco, jnp.asarray(w))
        n2.append(float(jnp.max(_contact(m, a[i, 0]).N2[0])))
    assert n2[0] > n2[1] > n2[2] > 0
