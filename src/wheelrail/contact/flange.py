r"""Flange (crest) contact K_2jk: penetration force, conventional sliding speed and Coulomb
friction, eqs. (11)–(15).

Geometry of the flange contact of wheel j (side s = −1 for j = 1, the right wheel; +1 for
j = 2, the left wheel), in the wheelset frame (x' along the wheel's heading, y' along the
axle to the left, z up):

* contact point ``(x_L, s·b2, −R2)`` with the lead ``x_L = s·R2·tan γ2·sin ψ`` (a wheel
  yawed towards its rail touches ahead of the axle);
* normal force on the wheel ``N2·n``, ``n = (0, −s·sin γ2, cos γ2)`` (pushes the wheel away
  from its rail and up); in-plane direction up the flange ``e_s = (0, s·cos γ2, sin γ2)``.

The sliding velocity of the flange point over the rail ("conventional sliding speed", paper
Fig. 8 text) is computed whether or not the flange touches::

    v_x = V cos ψ − ψ̇·s·b2 − φ̇·R2,   v_y = ẏ − ẏ_p − V sin ψ + ψ̇·x_L,   v_z = −φ̇·x_L
    v_s = v·e_s,   |v| = sqrt(v_x² + v_s²)

Coulomb friction, eq. (11): ``S22 = −N2·f0·sign(v)`` along the sliding direction, split by the
sliding angle ζ (sin ζ = v_x/|v|) into ``S_x = S22 sin ζ`` (eq. 12) and ``S_s = S22 cos ζ``
(eq. 13, the paper's S_z: the component in the flange plane, nearly vertical). The sign is
regularised, ``v/sqrt(|v|² + v0²)``.

Normal force from the rail's lateral stiffness ``k_r``: the rail is pushed out by
``N2 sin γ2 − S_s cos γ2 = k_r·ramp(p)`` (C¹ onset, :func:`wheelrail.contact.smooth.onset_ramp`), so
``N2 = k_r·ramp(p) / (sin γ2 + f0·(v_s/|v|)·cos γ2)``. Real flanges have tan γ2 > f0, so the
denominator is positive; it is bounded below by 0.05 for safety.
"""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp

from .smooth import onset_ramp, smooth_pos

__all__ = ["FlangeContact", "flange_sliding_velocity", "flange_forces"]


class FlangeContact(eqx.Module):
    """Flange-contact parameters: f0 Coulomb friction coefficient [-]; rail_stiffness lateral
    stiffness of the rail under the flange [N/m]; onset_width of the C¹ onset ramp [m];
    v_reg sliding speed that regularises sign(v) [m/s]."""

    f0: jnp.ndarray
    rail_stiffness: jnp.ndarray
    onset_width: jnp.ndarray
    v_reg: jnp.ndarray


def flange_sliding_velocity(side, speed, psi, vy_rel, vpsi, omega, radius, angle, y_c):
    """Sliding velocity of the flange point over the rail (see module docstring).

    Returns ``(v_x, v_s, x_lead)``: the longitudinal and in-plane components [m/s] and the
    lead of the contact point [m]."""
    x_lead = side * radius * jnp.tan(angle) * jnp.sin(psi)
    v_x = speed * jnp.cos(psi) - vpsi * y_c - omega * radius
    v_y = vy_rel - speed * jnp.sin(psi) + vpsi * x_lead
    v_z = -omega * x_lead
    v_s = side * jnp.cos(angle) * v_y + jnp.sin(angle) * v_z
    return v_x, v_s, x_lead


def flange_forces(params: FlangeContact, penetration, angle, v_x, v_s):
    """Flange normal force and Coulomb friction, eqs. (11)–(13).

    Returns ``(N2, S_x, S_s)`` [N]: normal force, longitudinal friction and in-plane
    (≈ vertical) friction on the wheel."""
    v_norm = jnp.sqrt(v_x * v_x + v_s * v_s + params.v_reg * params.v_reg)
    sin_zeta, cos_zeta = v_x / v_norm, v_s / v_norm
    lateral_push = params.rail_stiffness * onset_ramp(penetration, params.onset_width)
    denom = jnp.sin(angle) + params.f0 * cos_zeta * jnp.cos(angle)
    denom = 0.05 + smooth_pos(denom - 0.05, 1e-3)
    n2 = lateral_push / denom
    s22 = -n2 * params.f0  # magnitude with sign along the sliding direction, eq. (11)
    return n2, s22 * sin_zeta, s22 * cos_zeta
