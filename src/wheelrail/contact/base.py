r"""The two interfaces the dynamics use: a creep law and a contact geometry.

Both are abstract :class:`equinox.Module`\ s, in the manner of diffrax's ``AbstractSolver``:
the concrete laws and geometries subclass them, and the rest of the package relies on these
methods only (no ``hasattr`` checks).

* :class:`AbstractCreepLaw` — tread creep forces from the normal load and the creepages,
  eq. (1); implemented by :class:`~wheelrail.contact.creep.TkachenkoLaw` (eqs. 1–3),
  :class:`~wheelrail.contact.polach.PolachLaw` and :class:`~wheelrail.contact.hertz.KalkerLinear`.
* :class:`AbstractContactGeometry` — per wheel, the tread contact (rolling radius R_1jk,
  contact angle δ1) and the flange contact (penetration, R_2jk, γ2, lateral position) at a
  wheelset shift; implemented by :class:`~wheelrail.contact.geometry.ConicalWheel` and
  :class:`~wheelrail.profiles.tables.ProfileGeometry`.

Conventions: wheel index 0 is wheel j = 1 (right), index 1 is j = 2 (left); the shift ``y`` is
positive to the left; forces are those of the rail on the wheel, opposing the creepage.
"""


import abc

import equinox as eqx
import jax.numpy as jnp

__all__ = ["AbstractCreepLaw", "AbstractContactGeometry"]


class AbstractCreepLaw(eqx.Module):
    """A tread creep-force law (eq. 1: ``S = −N Ψ0 k(ε)`` for Tkachenko's)."""

    @abc.abstractmethod
    def forces(self, normal, eps_x, eps_y, speed=None):
        """Creep forces ``(S_x, S_y)`` [N] in the wheel's contact frame at the normal load
        ``normal`` [N], creepages ``eps_x``, ``eps_y`` [-] and rolling speed ``speed`` [m/s]
        (used by speed-dependent laws). Elementwise; broadcasts over its arguments."""

    @abc.abstractmethod
    def creep_stiffness(self, normal):
        """Force per unit creepage at zero creepage, ``(f_x, f_y)`` [N], at the normal load
        ``normal`` [N]: the initial slopes of the creep-force curves (Kalker's f11, f22 for the
        linear law)."""


class AbstractContactGeometry(eqx.Module):
    """Wheel–rail contact geometry of a wheelset: tread and flange contact at a shift.

    ``r0`` nominal rolling radius [m], ``b`` half the distance between the tread contact
    circles (the paper's A) [m] and ``flange_clearance`` [m] are attributes of every
    geometry."""

    r0: eqx.AbstractVar[jnp.ndarray]
    b: eqx.AbstractVar[jnp.ndarray]
    #: the shift [m] at which the flange meets its rail (two-point contact starts): a field
    #: or a property of every geometry
    flange_clearance: eqx.AbstractVar[jnp.ndarray]

    @abc.abstractmethod
    def tread(self, y):
        """Rolling radii ``R_1jk`` [m] and contact angles ``δ1`` [rad] of both wheels at the
        wheelset shift ``y`` [m], each of shape ``y.shape + (2,)``."""

    @abc.abstractmethod
    def flange(self, y):
        """Flange penetration ``p`` [m] (> 0 when the flange presses its rail), flange-contact
        radius ``R_2jk`` [m], flange angle ``γ2`` [rad] and lateral contact position in the
        wheelset frame [m] of both wheels, each of shape ``y.shape + (2,)``."""

