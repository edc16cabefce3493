r"""Wheel–rail contact geometry behind one small interface.

The dynamics only ask a geometry for, per wheel (index 0 = wheel j = 1 = right wheel,
index 1 = wheel j = 2 = left wheel) at a lateral shift ``y`` of the wheelset relative to the
track (positive to the left):

* :meth:`tread`: rolling radius ``R_1jk`` and tread contact angle ``δ1`` (≥ 0, the normal
  leans towards the track centre);
* :meth:`flange`: the flange penetration ``p`` (> 0 when the flange presses its rail), the
  flange-contact rolling radius ``R_2jk``, the flange angle ``γ2`` and the lateral position
  of the flange contact in the wheelset frame.

:class:`ConicalWheel` is the stand-in of the core model: a coned tread of conicity ``γ`` and a
flange of angle ``γ2`` that meets the rail's gauge face after the flange clearance ``δ0``.
The profile-based :class:`~wheelrail.profiles.tables.ProfileGeometry` implements the same
interface, :class:`~wheelrail.contact.base.AbstractContactGeometry`.
"""

from __future__ import annotations

import jax.numpy as jnp

from .base import AbstractContactGeometry

__all__ = ["ConicalWheel", "SIDE"]

#: Lateral side of wheel j in the wheelset frame: j = 1 right (−1), j = 2 left (+1).
SIDE = jnp.array([-1.0, 1.0])


class ConicalWheel(AbstractContactGeometry):
    """Conical tread with a flange (SI units).

    r0: nominal rolling radius [m]; b: half the distance between the tread contact circles
    (the paper's A) [m]; conicity: tan of the cone angle, γ [-]; flange_clearance δ0: lateral
    shift at which the flange meets the rail [m]; flange_angle γ2 [rad]; flange_dr: flange
    contact radius minus r0 [m]; flange_offset: lateral distance from the tread contact to the
    flange contact, towards the track centre [m].

    No gravitational stiffness: both tread contact angles are the cone angle ``atan γ`` at any
    shift, so without flange contact (equal tread normals) the lateral components of the two
    tread normals cancel. Profile geometry
    (:class:`~wheelrail.profiles.tables.ProfileGeometry`) has it, from the contact-angle
    difference ``δ(u)`` of its tables: ``k_g = 2 Q δ'(0)/cos² δ(0)`` at the centred wheelset
    (1.27 MN/m for S1002/UIC60 1:40 at Q = 54.5 kN; ``tests/test_classical.py``). The
    gravitational *yaw* term is not modelled with either geometry: the tread normals' lateral
    force turns with the wheelset's yaw (eq. 10) instead of staying in the track's
    cross-section.
    """

    r0: jnp.ndarray
    b: jnp.ndarray
    conicity: jnp.ndarray
    flange_clearance: jnp.ndarray
    flange_angle: jnp.ndarray
    flange_dr: jnp.ndarray
    flange_offset: jnp.ndarray

    def tread(self, y):
        """Rolling radii ``R_1jk`` [m] and contact angles ``δ1`` [rad], shapes ``y.shape + (2,)``.

        The wheel on the side the wheelset moves to rolls on the larger radius:
        ``R = r0 + side·γ·y``.
        """
        y = jnp.asarray(y)[..., None]
        radius = self.r0 + SIDE * self.conicity * y
        angle = jnp.broadcast_to(jnp.arctan(self.conicity), radius.shape)
        return radius, angle

    def flange(self, y):
        """Flange penetration ``p = side·y − δ0`` [m], radius ``R_2jk`` [m], angle ``γ2`` [rad]
        and lateral contact position ``side·(b − offset)`` [m], each of shape ``y.shape + (2,)``."""
        y = jnp.asarray(y)[..., None]
        pen = SIDE * y - self.flange_clearance
        shape = pen.shape
        radius = jnp.broadcast_to(self.r0 + self.flange_dr, shape)
        angle = jnp.broadcast_to(self.flange_angle, shape)
        y_c = jnp.broadcast_to(SIDE * (self.b - self.flange_offset), shape)
        return pen, radius, angle, y_c

    @property
    def klingel_wavelength(self):
        """Klingel's kinematic wavelength of a free wheelset, 2π·sqrt(r0·b/γ) [m]."""
        return 2.0 * jnp.pi * jnp.sqrt(self.r0 * self.b / self.conicity)
