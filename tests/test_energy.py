"""Energy check (issue 17): with creep, damping and traction switched off and no flange
contact, the vehicle equations are conservative, so the total energy ½q̇ᵀMq̇ + ½qᵀKq (+ the
gravitational potential of profile geometry) must stay constant. M and K are the assembled
constant matrices; the gravitational potential is integrated by hand from the tread normals'
lateral components, −Σ_j side_j Q tan δ(side_j y) (N1 = Q/cos δ), with δ from the geometry's
tables, independently of the vehicle equations: trapezoidal rule on a 0.5 µm grid,
interpolated linearly (error below 1e-8 of the energy). M and K are the model's own matrices,
so a wrong spring value would still conserve energy: this checks that the equations are
conservative; the classical checks check the values."""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

import wheelrail as wr
from wheelrail.contact.geometry import SIDE
from wheelrail.dynamics.simulation import solve


def _conservative(model):
    """The model with Ψ0 = 0 (no creep forces), every damper and the traction torque at 0."""
    z = jnp.zeros_like
    model = eqx.tree_at(lambda m: m.creep.psi0, model, z(model.creep.psi0))
    model = eqx.tree_at(lambda m: (m.traction.c0, m.traction.c1, m.traction.c2), model,
                        tuple(z(x) for x in (model.traction.c0, model.traction.c1,
                                             model.traction.c2)))
    for part in ("primary", "secondary"):
        if getattr(model, part) is not None:
            model = eqx.tree_at(lambda m: (getattr(m, part).c_y, getattr(m, part).c_psi), model,
                                (z(getattr(model, part).c_y), z(getattr(model, part).c_psi)))
    return model


def _energies(model, init, speed=30.0, t_end=10.0, rtol=1e-10):
    """Kinetic plus spring energy along a run [J], and the generalised coordinates."""
    y0 = model.initial_state(speed, **init)
    ts = jnp.linspace(0.0, t_end, 2001)
    raw = solve(model, speed, y0, ts, solver="tsit5", rtol=rtol, atol=rtol * 1e-2,
                max_steps=1_000_000)
    assert int(raw.result._value) == 0
    asm = model.assemble()
    m_mat, k_mat = np.linalg.inv(np.asarray(asm.m_inv)), np.asarray(asm.k)
    ys, nq = np.asarray(raw.ys), model.n_q
    q, qd = ys[:, :nq], ys[:, nq:2 * nq]
    energy = (0.5 * np.einsum("ti,ij,tj->t", qd, m_mat, qd)
              + 0.5 * np.einsum("ti,ij,tj->t", q, k_mat, q))
    assert float(jnp.max(model.contact(asm, speed, raw.ys).N2)) == 0.0  # no flange contact
    assert np.all(ys[:, 2 * nq:] == ys[0, 2 * nq:])  # every spin stays (no creep, no torque)
    return energy, q


def _drift(energy):
    return float(np.max(np.abs(energy - energy[0])) / energy[0])


def test_locomotive_energy_conserved_without_creep_and_damping():
    """The worn locomotive (conical: no gravitational stiffness), carbody, bogies and six
    wheelsets moving: 10 s at 30 m/s (Tsit5, rtol 1e-10), energy constant to 1e-6 relative
    (measured 4.5e-8; 4.5e-10 at rtol 1e-12)."""
    model = _conservative(wr.bundled_vehicle("loco_2te116_worn"))
    init = {"ws1.y": 0.002, "bogie1.y": 0.003, "carbody.psi": 0.0005, "ws4.psi": 0.001}
    energy, q = _energies(model, init)
    assert np.max(np.abs(q)) > 1e-3  # it moved
    assert _drift(energy) < 1e-6, _drift(energy)


def test_profile_wheelset_energy_with_gravitational_potential():
    """The wheelset on S1002/UIC60 1:40 in lateral motion: the kinetic and spring energies
    alone are not constant (the gravitational stiffness, 1.27 MN/m, is six times k_y), the sum
    with the gravitational potential is, to 1e-6 relative over 10 s (Tsit5, rtol 1e-12:
    measured 2.9e-8; 6.6e-7 at rtol 1e-10)."""
    model = _conservative(wr.bundled_vehicle("wheelset_elastic_s1002"))
    geo, q_w = model.geometry, float(model.wheelsets.wheel_load[0])
    grid = np.linspace(-0.005, 0.005, 20001)
    _, delta = jax.vmap(geo.tread)(jnp.asarray(grid))  # (n, 2): right, left wheel
    force = -np.sum(np.asarray(SIDE) * q_w * np.tan(np.asarray(delta)), axis=1)
    pot = np.concatenate([[0.0], np.cumsum(-0.5 * (force[1:] + force[:-1]) * np.diff(grid))])
    pot -= np.interp(0.0, grid, pot)
    energy, q = _energies(model, {"ws1.y": 0.003}, rtol=1e-12)
    assert np.max(np.abs(q[:, 0])) < grid[-1]  # inside the tabulated potential
    total = energy + np.interp(q[:, 0], grid, pot)
    assert _drift(total) < 1e-6, _drift(total)
    assert _drift(energy) > 0.3, _drift(energy)
