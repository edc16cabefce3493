"""The wear number Tγ: frictional power of a contact per unit rolling speed [N = J/m].

Tγ is the energy dissipated in a contact per metre rolled, the quantity wear models work with
(Archard-type and "Tγ" wear indices, e.g. Burstow's). It is computed from the contact forces the
model already has:

* **tread** (creep, eqs. (2)–(7)): ``Tγ1 = −(S_x1 ε_x + S_y1 ε_y)`` with the creep forces of the
  rail on the wheel, which oppose the creepages, so ``Tγ1 >= 0``. The spin creepage is not in
  the model, so its share of the friction power is not either.
* **flange** (Coulomb friction, eqs. (12)–(13)): the friction force times the sliding speed,
  ``Tγ2 = |S2| · v_slide / V`` with ``|S2| = sqrt(S_x2² + S_s2²)`` (in full sliding,
  ``f0 · N2 · v_slide / V``).

The switch-blade contact K3 of a turnout (:mod:`wheelrail.track.turnout`) is not included: its
sliding speed is not kept in :class:`~wheelrail.contact.wheelset.WheelContact`.

Checked against CONTACT's exact frictional power for the Manchester benchmark case A-2.2
(``tests/test_wear_number.py``, ``data/validation/contact_a22``).
"""

from __future__ import annotations

import jax.numpy as jnp

__all__ = ["creep_wear_number", "sliding_wear_number", "wear_numbers"]


def creep_wear_number(fx, fy, eps_x, eps_y):
    """Tγ [N] of a rolling contact: ``−(F_x ε_x + F_y ε_y)``, the creep forces ``fx, fy`` [N]
    of the rail on the wheel (opposing the creepages ``eps_x, eps_y``). Elementwise."""
    return -(jnp.asarray(fx) * eps_x + jnp.asarray(fy) * eps_y)


def sliding_wear_number(fx, fs, v_slide, speed):
    """Tγ [N] of a sliding contact: the friction force ``sqrt(fx² + fs²)`` [N] times the
    sliding speed ``v_slide`` [m/s], per unit rolling speed ``speed`` [m/s]. Elementwise."""
    force = jnp.sqrt(jnp.asarray(fx) ** 2 + jnp.asarray(fs) ** 2 + 1e-12)
    return force * v_slide / speed


def wear_numbers(contact, speed):
    """``(T_tread, T_flange)`` [N] of every wheel, each of the shape of ``contact.N1``
    (``(..., n_wheelsets, 2)``), from a :class:`~wheelrail.contact.wheelset.WheelContact` at
    the running speed ``speed`` [m/s, a scalar] (module docstring)."""
    v = jnp.asarray(speed, dtype=float)
    t1 = creep_wear_number(contact.Sx1, contact.Sy1, contact.eps_x, contact.eps_y)
    t2 = sliding_wear_number(contact.Sx2, contact.Ss2, contact.v_slide, v)
    # no flange force, no flange work: v_slide is finite (regularised) even out of contact
    t2 = jnp.where(contact.N2 > 0.0, t2, 0.0)
    return t1, t2
