r"""Switch panel of a turnout for the facing move: stock rail ("frame rail") and switch blade
("studs"), and the three phases of flange contact of the paper's turnout section (Figs. 9–12,
eqs. 16–18 of that section).

Geometry (lateral, at the height where the worn flange touches; SI)
------------------------------------------------------------------
The wheel on the blade's side (``side`` = −1: the right rail, wheel j = 1; +1: the left rail,
wheel j = 2) runs with its flange at the stock rail's gauge face (contact K2, angle γ2, the
flange angle). The closed blade lies against the stock rail. Its gauge face, at the flange's
contact height, stands ``w(s)`` in front of the stock rail's gauge face (w < 0: behind it):

* before the tip the blade does not exist (w falls away quadratically, C¹);
* from the tip over the ``transition`` length the blade's head rises and widens into the
  flange's contact band: ``w`` goes from ``−τ1`` (the gap between blade and flange while the
  flange touches the stock rail, phase I) to ``+τ2`` (the blade stands proud of the stock
  rail's head, which is planed behind it: the gap τ2 between flange and stock rail, phase III)
  along a C¹ smoothstep;
* beyond the heel (``tip + blade_length``) the stock rail diverges from the straight route
  (recess ``r(s)`` growing at the turnout angle), so only the blade/closure rail guides.

Contacts: K2 penetration ``p2 = p − r(s)`` and K3 penetration ``p3 = p + w(s)``, with p the
flange penetration of the plain track (flange.py); each is a Coulomb flange contact (eqs.
11–15) with its own lateral rail stiffness and contact angle (γ2 = the flange angle at K2, γ3
at the blade). Reactions, eqs. (16) and (18) of the turnout section: ``P2 = N2 sin μ``,
``H2 = N2 cos μ`` with μ = 90° − γ2; ``P3 = N3 sin η``, ``H3 = N3 cos η`` with η = 90° − γ3;
total reaction eq. (17): ``N_Σ = sqrt(N2² + N3² + 2 N2 N3 sin(γ2 + η))`` (the magnitude of
the vector sum N̄2 + N̄3). Phase I: N3 = 0; phase II: both > 0 (N2 falling as N3 rises);
phase III: N2 = 0.

Dimensions of the named standards are **assumptions** stated here (no turnout drawing is
available to the project): see :data:`TURNOUT_STANDARDS`.
"""

from __future__ import annotations

import math

import equinox as eqx
import jax.numpy as jnp

__all__ = ["Turnout", "TURNOUT_STANDARDS", "build_turnout", "total_reaction", "phases"]

#: Named switch panels. ASSUMED values (plausible ranges in comments); the turnout angle is
#: the frog number's (1/N rad).
TURNOUT_STANDARDS = {
    "1/11-R65": {  # 1520 mm track, R65 rails (Russian type 1/11, e.g. project 2750)
        "tau1": 0.006,          # blade set back from the flange at the tip (4-10 mm)
        "tau2": 0.004,          # blade proud of the planed stock-rail head at full section (2-6 mm)
        "transition": 2.5,      # blade head enters the flange band over (1.5-4 m)
        "blade_length": 8.3,    # tip to heel of the straight blade (6.5-12.5 m)
        "blade_angle": 1.134,   # γ3 = 65 deg: planed blade face (55-72 deg)
        "blade_stiffness": 30e6,  # lateral stiffness of the blade under the flange (15-40 MN/m)
        "angle": 1.0 / 11.0,    # turnout angle (frog 1/11)
    },
    "1/9-R65": {  # shorter, sharper panel
        "tau1": 0.006,
        "tau2": 0.004,
        "transition": 2.0,
        "blade_length": 6.5,
        "blade_angle": 1.134,
        "blade_stiffness": 30e6,
        "angle": 1.0 / 9.0,
    },
}


class Turnout(eqx.Module):
    """A switch panel (see module docstring). ``tip`` [m]: s of the blade tip; ``side``: −1
    right rail (wheel j = 1), +1 left rail (wheel j = 2)."""

    tip: jnp.ndarray
    tau1: jnp.ndarray
    tau2: jnp.ndarray
    transition: jnp.ndarray
    blade_length: jnp.ndarray
    blade_angle: jnp.ndarray
    blade_stiffness: jnp.ndarray
    angle: jnp.ndarray
    side: int = eqx.field(static=True, default=-1)
    name: str = eqx.field(static=True, default="turnout")

    @property
    def start(self) -> float:
        return float(self.tip)

    @property
    def end(self) -> float:
        return float(self.tip + self.blade_length)

    def protrusion(self, s):
        """w(s) [m]: the blade's gauge face in front of the stock rail's (negative: behind)."""
        s = jnp.asarray(s, dtype=float)
        u = (s - self.tip) / self.transition
        t = jnp.clip(u, 0.0, 1.0)
        smooth = t * t * (3.0 - 2.0 * t)
        w = -self.tau1 + (self.tau1 + self.tau2) * smooth
        before = jnp.minimum(s - self.tip, 0.0)
        # no blade before the tip: it falls away (C¹ at the tip, 1 m deep 1 m before it)
        return w - before * before

    def recess(self, s):
        """r(s) [m]: the stock rail's divergence from the straight route beyond the heel."""
        d = jnp.maximum(jnp.asarray(s, dtype=float) - (self.tip + self.blade_length), 0.0)
        return self.angle * d * d / (d + 1.0)  # C¹ at the heel, slope → the turnout angle

    def geometric_points(self):
        """s of point II (w = 0: the blade reaches the flange) and of the end of the
        transition (w = τ2), from the geometry alone (rigid contacts)."""
        # smoothstep(t) = τ1/(τ1 + τ2)
        target = float(self.tau1 / (self.tau1 + self.tau2))
        lo, hi = 0.0, 1.0
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            if mid * mid * (3 - 2 * mid) < target:
                lo = mid
            else:
                hi = mid
        return (float(self.tip + lo * self.transition), float(self.tip + self.transition))


def build_turnout(standard: str, tip: float, side: str | int = "right", **overrides) -> Turnout:
    """A :class:`Turnout` of a named standard (:data:`TURNOUT_STANDARDS`) at s = ``tip``, blade
    on the ``side`` ("right"/"left" or −1/+1) rail; keyword overrides replace dimensions."""
    if standard not in TURNOUT_STANDARDS:
        raise ValueError(f"unknown turnout standard '{standard}' (known: {', '.join(TURNOUT_STANDARDS)})")
    p = dict(TURNOUT_STANDARDS[standard])
    for k, v in overrides.items():
        if k not in p:
            raise ValueError(f"unknown turnout dimension '{k}' (known: {', '.join(p)})")
        p[k] = float(v)
    sd = {"right": -1, "left": 1, -1: -1, 1: 1}.get(side)
    if sd is None:
        raise ValueError(f"turnout side: '{side}' is not 'left' or 'right'")
    for k, v in p.items():
        if not (math.isfinite(v) and v > 0):
            raise ValueError(f"turnout {k}: must be a finite number > 0 (got {v})")
    if p["transition"] > p["blade_length"]:
        raise ValueError("turnout transition: must not exceed blade_length")
    return Turnout(**{k: jnp.asarray(v, dtype=float) for k, v in p.items()},
                   tip=jnp.asarray(float(tip)), side=sd, name=standard)


def total_reaction(n2, n3, flange_angle, blade_angle):
    """N_Σ of eq. (17): ``sqrt(N2² + N3² + 2 N2 N3 sin(γ2 + η))``, η = 90° − γ3."""
    eta = 0.5 * jnp.pi - blade_angle
    return jnp.sqrt(n2 * n2 + n3 * n3 + 2.0 * n2 * n3 * jnp.sin(flange_angle + eta))


def phases(s, n2, n3, threshold=1.0):
    """Phase per sample: 1 (K2 only), 2 (both), 3 (K3 only), 0 (no flange contact);
    ``threshold`` [N] separates contact from none. Returns ``(phase, boundaries)`` with the s
    of the first sample of phase II and of phase III (nan if absent)."""
    import numpy as np

    n2, n3, s = np.asarray(n2), np.asarray(n3), np.asarray(s)
    c2, c3 = n2 > threshold, n3 > threshold
    ph = np.where(c2 & c3, 2, np.where(c2, 1, np.where(c3, 3, 0)))
    b2 = s[np.argmax(ph == 2)] if np.any(ph == 2) else float("nan")
    b3 = s[np.argmax(ph == 3)] if np.any(ph == 3) else float("nan")
    return ph, (float(b2), float(b3))
