"""Classical checks against closed forms (not against the code): Klingel's kinematic
wavelength, its rigid-bogie form, the Routh–Hurwitz critical speed of the elastically
restrained wheelset (conical, and on S1002/UIC60 profiles with the gravitational stiffness),
decay/growth around it, and mirror symmetry y -> -y."""

import jax.numpy as jnp
import numpy as np
import pytest

import wheelrail as wr
from wheelrail.analysis.metrics import hunting_metrics


def _creep_coefficients(model):
    """Linear creep coefficients f11, f22 [N] of one wheel at the centred state, by hand:
    tread normal N1 = Q/cos(atan γ) (vertical equilibrium), f = N1 Ψ0 d/(c e)."""
    law, geo = model.creep, model.geometry
    n1 = float(model.wheelsets.wheel_load[0]) * np.sqrt(1.0 + float(geo.conicity) ** 2)
    f11 = n1 * float(law.psi0) * float(law.dx) / (float(law.cx) * float(law.ex))
    f22 = n1 * float(law.psi0) * float(law.dy) / (float(law.cy) * float(law.ey))
    return f11, f22


def _measured_wavelength(model, speed, t_end, init, body="ws1.y"):
    sol = wr.simulate(model, speed, t_end, init=init, n_save=4001,
                      rtol=1e-8, atol=1e-10)
    assert sol.success, sol.message
    col = list(sol.names).index(body)
    hm = hunting_metrics(sol.t, sol.state[:, col], t_from=0.0)
    assert hm["n_cycles"] >= 2
    return hm["period"] * speed, sol


@pytest.mark.parametrize("speed", [2.0, 5.0])
def test_free_wheelset_klingel_wavelength(speed):
    model = wr.bundled_vehicle("wheelset_free")
    geo = model.geometry
    r0, b, gamma = float(geo.r0), float(geo.b), float(geo.conicity)
    klingel = 2 * np.pi * np.sqrt(r0 * b / gamma)
    t_end = 3.3 * klingel / speed
    lam, sol = _measured_wavelength(model, speed, t_end, {"ws1.y": 0.002})
    assert abs(lam - klingel) / klingel < 0.03, (lam, klingel)
    assert float(jnp.max(sol.contact.N2)) == 0.0  # small oscillation: no flange contact


def test_free_wheelset_inertia_lengthens_wavelength():
    """At 40 m/s the wave follows the linear free-wheelset theory with inertia (roots of
    m I s⁴ + 2(m f11 b² + I f22) s³/V + 4 f11 f22 b² s²/V² + 4 f11 f22 b γ/r0 = 0), which is
    longer than Klingel's purely kinematic wave."""
    model = wr.bundled_vehicle("wheelset_free")
    geo, ws = model.geometry, model.wheelsets
    r0, b, gamma = float(geo.r0), float(geo.b), float(geo.conicity)
    m, inertia = float(ws.mass[0]), float(ws.yaw_inertia[0])
    f11, f22 = _creep_coefficients(model)
    speed = 40.0
    roots = np.roots([m * inertia, 2 * (m * f11 * b * b + inertia * f22) / speed,
                      4 * f11 * f22 * b * b / speed**2, 0.0, 4 * f11 * f22 * b * gamma / r0])
    kin = roots[np.argmin(np.abs(roots.real) + 1e9 * (np.abs(roots.imag) < 1e-9))]
    theory = 2 * np.pi * speed / abs(kin.imag)
    klingel = float(geo.klingel_wavelength)
    assert theory > klingel
    lam, _ = _measured_wavelength(model, speed, 3.3 * klingel / speed, {"ws1.y": 0.001})
    assert abs(lam - theory) / theory < 0.01, (lam, theory, klingel)
    assert lam > klingel


def test_rigid_bogie_klingel_wavelength():
    """Rigid N-axle bogie: λ = 2π sqrt(r0 b/γ · (1 + (f22/f11) Σx_k² / (N b²)))."""
    model = wr.bundled_vehicle("bogie_rigid_3axle")
    geo = model.geometry
    r0, b, gamma = float(geo.r0), float(geo.b), float(geo.conicity)
    x = np.asarray(model.wheelsets.x)
    f11, f22 = _creep_coefficients(model)
    factor = 1.0 + (f22 / f11) * np.sum(x**2) / (len(x) * b * b)
    expected = 2 * np.pi * np.sqrt(r0 * b / gamma * factor)
    speed = 3.0
    lam, _ = _measured_wavelength(model, speed, 3.3 * expected / speed,
                                  {"bogie1.y": 0.002}, body="bogie1.y")
    assert abs(lam - expected) / expected < 0.05, (lam, expected)


def _routh_hurwitz_critical_speed(model):
    """Closed form for the wheelset tied to a frame moving at V (lateral k_y, yaw k_ψ):
    m ÿ + 2 f22 ẏ/V − 2 f22 ψ + k_y y = 0,  I ψ̈ + 2 f11 b² ψ̇/V + 2 f11 b γ y/r0 + k_ψ ψ = 0.
    Quartic a4 s⁴ + … + a0 with a3 = α3/V, a2 = β + δ/V², a1 = α1/V; the Hurwitz condition
    a3 a2 a1 − a1² a4 − a3² a0 = 0 gives V² = α3 α1 δ / (α1² a4 + α3² a0 − α3 α1 β)."""
    geo, ws, pr = model.geometry, model.wheelsets, model.primary
    m, inertia = float(ws.mass[0]), float(ws.yaw_inertia[0])
    ky, kp = float(pr.k_y[0]), float(pr.k_psi[0])
    r0, b, gamma = float(geo.r0), float(geo.b), float(geo.conicity)
    f11, f22 = _creep_coefficients(model)
    a3 = 2 * (m * f11 * b * b + inertia * f22)
    a1 = 2 * (f22 * kp + f11 * b * b * ky)
    beta = m * kp + inertia * ky
    delta = 4 * f11 * f22 * b * b
    a4 = m * inertia
    a0 = ky * kp + 4 * f11 * f22 * b * gamma / r0
    return np.sqrt(a3 * a1 * delta / (a1**2 * a4 + a3**2 * a0 - a3 * a1 * beta))


def test_elastic_wheelset_critical_speed_routh_hurwitz():
    model = wr.bundled_vehicle("wheelset_elastic")
    expected = _routh_hurwitz_critical_speed(model)
    cs = wr.critical_speed(model, v_min=2.0, v_max=150.0, tol=1e-5)
    assert cs.found
    assert abs(cs.speed - expected) / expected < 0.01, (cs.speed, expected)


def test_profile_wheelset_critical_speed_with_gravitational_stiffness():
    """The same closed form for the wheelset on S1002/UIC60 1:40 profile tables (issue 17):
    the contact-angle difference of the profiles adds the gravitational stiffness
    k_g = 2 Q δ'(0)/cos² δ(0) to k_y (tread normals N1 = Q/cos δ push the wheelset back: the
    lateral component −Σ_j side_j Q tan δ(side_j y)), the conicity is the linear one,
    λ = r'(0) (Δr = 2 λ y), r0 = r(0), and f11, f22 come from N1 = Q/cos δ(0). δ(u) and r(u)
    are the geometry's tables over the outward shift u (the model's input data; their
    central differences at u = 0 are the derivatives of its C¹ interpolation there). Within
    1 %; without k_g the closed form is 41 % lower, so the stiffness is in the equations.

    Both leave out the gravitational *yaw* term of Wickens' theory (about −2 Q b tan δ0 per
    rad of yaw, 2.0 kN m/rad here, 0.7 % of k_ψ): the model turns the tread normals' lateral
    force with the wheelset (eq. 10), where on a prismatic rail it stays in the track's
    cross-section (README, Validation)."""
    model = wr.bundled_vehicle("wheelset_elastic_s1002")
    geo, law, ws, pr = model.geometry, model.creep, model.wheelsets, model.primary
    assert float(geo.wear) == float(geo.wear_start) == 0.0  # the new profile: table row 0
    du = float(geo.du)
    i0 = int(round(-float(geo.u_start) / du))
    assert abs(float(geo.u_start) + i0 * du) < 1e-12
    r, delta = np.asarray(geo.r_tread)[0], np.asarray(geo.angle_tread)[0]
    lam = (r[i0 + 1] - r[i0 - 1]) / (2 * du)
    d_delta = (delta[i0 + 1] - delta[i0 - 1]) / (2 * du)
    q = float(ws.wheel_load[0])
    k_g = 2 * q * d_delta / np.cos(delta[i0]) ** 2
    n1 = q / np.cos(delta[i0])
    f11 = n1 * float(law.psi0) * float(law.dx) / (float(law.cx) * float(law.ex))
    f22 = n1 * float(law.psi0) * float(law.dy) / (float(law.cy) * float(law.ey))
    m, inertia = float(ws.mass[0]), float(ws.yaw_inertia[0])
    kp, b = float(pr.k_psi[0]), float(geo.b)

    def closed_form(ky):
        a3 = 2 * (m * f11 * b * b + inertia * f22)
        a1 = 2 * (f22 * kp + f11 * b * b * ky)
        beta = m * kp + inertia * ky
        delta4 = 4 * f11 * f22 * b * b
        a0 = ky * kp + 4 * f11 * f22 * b * lam / r[i0]
        return np.sqrt(a3 * a1 * delta4 / (a1**2 * m * inertia + a3**2 * a0 - a3 * a1 * beta))

    # plausibility of the inputs: S1002/UIC60 1:40 centred, contact angle ~1:40, k_g >> k_y;
    # and the figures quoted in the README and in ConicalWheel's docstring
    assert 0.02 < delta[i0] < 0.03 and 0.05 < lam < 0.3 and k_g > 5 * float(pr.k_y[0])
    assert k_g == pytest.approx(1.27e6, rel=5e-3) and lam == pytest.approx(0.110, rel=5e-3)
    expected = closed_form(float(pr.k_y[0]) + k_g)
    cs = wr.critical_speed(model, v_min=2.0, v_max=150.0, tol=1e-5)
    assert cs.found
    assert abs(cs.speed - expected) / expected < 0.01, (cs.speed, expected)
    assert closed_form(float(pr.k_y[0])) < 0.7 * cs.speed


def test_conical_wheel_has_no_gravitational_stiffness():
    """Conical geometry: both tread normals lean by the same cone angle whatever the shift, so
    without flange contact their lateral components cancel (no gravitational stiffness, stated
    in ConicalWheel): with creep off (Ψ0 = 0) the lateral wheel forces sum to zero at a shift,
    where on the S1002/UIC60 tables they push the wheelset back."""
    import equinox as eqx

    for name, restoring in (("wheelset_elastic", False), ("wheelset_elastic_s1002", True)):
        model = wr.bundled_vehicle(name)
        model = eqx.tree_at(lambda m: m.creep.psi0, model, jnp.zeros_like(model.creep.psi0))
        asm = model.assemble()
        for y in (-0.004, 0.003):
            con = model.contact(asm, 20.0, model.initial_state(20.0, **{"ws1.y": y}))
            assert float(jnp.max(con.N2)) == 0.0
            total = float(jnp.sum(con.Y))
            if restoring:
                assert total * y < 0 and abs(total) > 1e3, (name, y, total)
            else:
                assert abs(total) < 1e-9 * float(model.wheelsets.wheel_load[0]), (y, total)
                _, angle = model.geometry.tread(jnp.asarray(y))
                np.testing.assert_array_equal(np.asarray(angle), np.full(2, np.asarray(angle)[0]))


@pytest.mark.parametrize("factor,grows", [(0.85, False), (1.15, True)])
def test_decay_below_growth_above_critical_speed(factor, grows):
    """Below the critical speed a small perturbation decays, above it grows, and the envelope
    changes at the rate Re λ of the least-damped eigenvalue (linear theory)."""
    model = wr.bundled_vehicle("wheelset_elastic")
    v = factor * _routh_hurwitz_critical_speed(model)
    sol = wr.simulate(model, v, 6.0, init={"ws1.y": 5e-4}, solver="tsit5", n_save=6001)
    assert sol.success
    y = np.abs(np.asarray(sol.y[:, 0]))
    t = np.asarray(sol.t)
    w_early, w_late = (t > 0.5) & (t < 2.0), t > 4.5
    i_e, i_l = np.argmax(np.where(w_early, y, 0.0)), np.argmax(np.where(w_late, y, 0.0))
    ratio = y[i_l] / y[i_e]
    ev = np.asarray(wr.eigenvalues(model, v))
    sigma = float(np.max(ev[np.abs(ev.imag) > 0.5].real))
    predicted = np.exp(sigma * (t[i_l] - t[i_e]))
    assert (ratio > 1.0) == grows and (sigma > 0) == grows
    assert abs(np.log(ratio / predicted)) < 0.05, (ratio, predicted)


def test_mirror_symmetry_locomotive():
    """Mirroring the initial state in y mirrors the whole response (flange contact included)."""
    model = wr.bundled_vehicle("loco_2te116_worn")
    init = {"bogie1.y": 0.009, "ws1.y": 0.009, "ws2.y": 0.009, "ws3.y": 0.009, "ws4.psi": 1e-3}
    mirrored = {k: -v for k, v in init.items()}
    a = wr.simulate(model, 30.0, 3.0, init=init, solver="tsit5", n_save=601, rtol=1e-9, atol=1e-11)
    b = wr.simulate(model, 30.0, 3.0, init=mirrored, solver="tsit5", n_save=601, rtol=1e-9, atol=1e-11)
    assert a.success and b.success
    assert float(jnp.max(a.contact.N2)) > 1e3  # the flanges are touched
    scale = float(jnp.max(jnp.abs(a.y)))
    np.testing.assert_allclose(np.asarray(b.y), -np.asarray(a.y), atol=1e-6 * scale)
    np.testing.assert_allclose(np.asarray(b.psi), -np.asarray(a.psi), atol=1e-6 * float(jnp.max(jnp.abs(a.psi))))
    np.testing.assert_allclose(np.asarray(b.omega), np.asarray(a.omega), rtol=1e-9)
    # wheel 1 of the mirrored run carries what wheel 2 carried
    np.testing.assert_allclose(np.asarray(b.contact.N2[..., 0]), np.asarray(a.contact.N2[..., 1]),
                               atol=1e-6 * float(jnp.max(a.contact.N2)))
