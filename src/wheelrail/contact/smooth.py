"""Smooth, NaN-free replacements for |x|, sign(x), max(x, 0) and contact onset.

Every function here is finite in value *and* gradient for every finite input, including at
0, so that a solver or ``jax.grad`` may evaluate it anywhere (the "double-where" rule of the
developers' guide is satisfied by construction: no branch ever evaluates a singular expression).
"""

from __future__ import annotations

import jax.numpy as jnp
from jax.nn import softplus

__all__ = ["smooth_abs", "smooth_sign", "smooth_pos", "onset_ramp"]


def smooth_abs(x, eps=1e-6):
    r"""``sqrt(x**2 + eps**2)``: |x| to within ``eps``, never zero, so ``smooth_abs(x)**g`` has a
    finite value and gradient at ``x = 0`` for every ``g > 0``."""
    return jnp.sqrt(x * x + eps * eps)


def smooth_sign(x, eps):
    """Regularised sign ``x / sqrt(x**2 + eps**2)`` (Coulomb friction, eq. 11)."""
    return x / jnp.sqrt(x * x + eps * eps)


def smooth_pos(x, width):
    """Smooth ``max(x, 0)``: ``width * softplus(x / width)``; equals x to machine precision once
    x > 40 width."""
    return width * softplus(x / width)


def onset_ramp(p, width):
    r"""C¹ contact-onset ramp of a penetration ``p`` [m]: 0 for p ≤ 0, ``p²/(2 w)`` for 0 < p < w,
    ``p − w/2`` beyond. Exactly zero out of contact, slope continuous at first contact."""
    pc = jnp.clip(p, 0.0, width)
    return jnp.where(p >= width, p - 0.5 * width, pc * pc / (2.0 * width))
