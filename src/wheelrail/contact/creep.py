r"""Tread (main) contact: creepages, eqs. (4)–(7), and Tkachenko's adhesion law, eqs. (1)–(3).

Sign conventions (see :mod:`wheelrail.conventions`): creepage is the velocity of the wheel's
contact point relative to the rail divided by the rolling speed ``ω·R``; a positive creepage
means the wheel slides forward (or to the left) over the rail, and the rail then pushes the
wheel backward (or to the right): ``S = −N·Ψ0·k(ε)`` with ``k`` odd.

Tkachenko's relative adhesion coefficient, eq. (2)/(3)::

    k(ε) = ε / (a ε² + b |ε| + c) · d / (e + |ε|^g)

The paper writes ``ε^g``; for negative creepage we use ``|ε|^g`` so that k stays odd, with a
smooth ``|·|`` (:func:`wheelrail.contact.smooth.smooth_abs`) so that value and gradient stay finite at
ε = 0 for every g > 0. Initial slope: ``dk/dε(0) = d / (c·e)``.
"""

from __future__ import annotations

import jax.numpy as jnp

from .base import AbstractCreepLaw
from .smooth import smooth_abs

__all__ = ["TkachenkoLaw", "tkachenko_k", "tread_creepages"]

_EPS_ABS = 1e-6  # creepage below which |ε| is rounded (physically negligible)


def tkachenko_k(eps, a, b, c, d, e, g):
    """Relative adhesion coefficient k(ε), eqs. (2)–(3) of the paper (odd in ε)."""
    ae = smooth_abs(eps, _EPS_ABS)
    return eps / (a * eps * eps + b * ae + c) * d / (e + ae**g)


class TkachenkoLaw(AbstractCreepLaw):
    r"""Tkachenko's adhesion law with its twelve empirical coefficients and Ψ0, eqs. (1)–(3).

    ``S_x = −N Ψ0 k_x(ε_x)``, ``S_y = −N Ψ0 k_y(ε_y)`` (eq. 1). Coefficients are dimensionless
    (creepage is dimensionless); Ψ0 is the adhesion coefficient (dry rail ≈ 0.25–0.35).
    """

    psi0: jnp.ndarray
    ax: jnp.ndarray
    bx: jnp.ndarray
    cx: jnp.ndarray
    dx: jnp.ndarray
    ex: jnp.ndarray
    gx: jnp.ndarray
    ay: jnp.ndarray
    by: jnp.ndarray
    cy: jnp.ndarray
    dy: jnp.ndarray
    ey: jnp.ndarray
    gy: jnp.ndarray

    def kx(self, eps):
        """Longitudinal relative adhesion coefficient, eq. (2)."""
        return tkachenko_k(eps, self.ax, self.bx, self.cx, self.dx, self.ex, self.gx)

    def ky(self, eps):
        """Lateral relative adhesion coefficient, eq. (3)."""
        return tkachenko_k(eps, self.ay, self.by, self.cy, self.dy, self.ey, self.gy)

    def forces(self, normal, eps_x, eps_y, speed=None):
        """Creep forces in the wheel's contact frame, eq. (1): returns ``(S_x, S_y)`` [N].
        (``speed`` is accepted for a common interface with speed-dependent laws; unused.)"""
        return -normal * self.psi0 * self.kx(eps_x), -normal * self.psi0 * self.ky(eps_y)

    def slopes(self):
        """Initial slopes ``(dk_x/dε, dk_y/dε)`` at zero creepage: ``d/(c e)``."""
        return self.dx / (self.cx * self.ex), self.dy / (self.cy * self.ey)

    def creep_stiffness(self, normal):
        """Force per unit creepage at zero creepage, ``N Ψ0 dk/dε`` [N] (eq. 1)."""
        kx, ky = self.slopes()
        return normal * self.psi0 * kx, normal * self.psi0 * ky


def tread_creepages(speed, psi, vy_rel, vpsi, omega, radius, y_contact):
    r"""Creepages of a tread contact, eqs. (4)–(7).

    ``speed`` V [m/s]; ``psi`` wheelset yaw [rad]; ``vy_rel = ẏ_k − ẏ_p`` lateral velocity of
    the wheelset relative to the rail [m/s]; ``vpsi`` yaw rate [rad/s]; ``omega`` spin φ̇_k
    [rad/s]; ``radius`` rolling radius R_1jk [m]; ``y_contact`` lateral position of the contact
    in the wheelset frame (−A for j = 1, the right wheel; +A for j = 2, the left wheel) [m].

    ε_x = (V cos ψ − ψ̇·y_c)/(φ̇ R) − 1 (eqs. 5–6: y_c = −A gives the paper's "+ψ̇A" of eq. 5);
    ε_y = (ẏ − V sin ψ − ẏ_p)/(φ̇ R) (eq. 7).
    """
    roll = omega * radius
    eps_x = (speed * jnp.cos(psi) - vpsi * y_contact) / roll - 1.0
    eps_y = (vy_rel - speed * jnp.sin(psi)) / roll
    return eps_x, eps_y
