r"""Track along the distance s: straight, transition spirals, circular curves with cant, lateral
alignment irregularity, and the turnout (see :mod:`wheelrail.track.turnout`).

Conventions
-----------
* s [m] is the distance along the track centre line; the vehicle's reference point (the
  carbody centre, or the first body) is at ``s = s0 + V t``; a body at longitudinal position X
  in the vehicle (positive forward) is at ``s0 + V t + X``.
* Curvature κ = 1/R is **positive for a left-hand curve** (centre of the curve on the left,
  +y). The track heading θ(s) = ∫κ ds is anticlockwise positive, like yaw.
* Cant (superelevation) h ≥ 0 raises the outer rail; the cant angle is
  ``φ = sign(κ)·asin(h / s_rail)`` with the distance between the rails' running circles
  s_rail (1.5 m on 1435 mm, 1.6 m on 1520 mm track), so φ > 0 tilts the track plane towards
  +y (the low, inner side of a left-hand curve).
* In a curve the vehicle's coordinates y, ψ are **relative to the local track** (y to the
  track centre line, ψ to its tangent). The equations of motion then carry, per body of mass
  m and yaw inertia I at s, the lateral force ``−m (V² κ − g sin φ)`` (centrifugal less
  gravity in the canted plane: ``a_nc = V²κ − g sin φ`` is the uncompensated lateral
  acceleration) and the yaw moment ``−I V² dκ/ds``; the absolute yaw rate entering the
  creepages is ``ψ̇ + V κ`` (eqs. 5–6: the outer wheel must roll faster); and a suspension
  element between bodies at s_c (child) and s_p (parent) is pre-deflected by
  ``Δψ = θ(s_c) − θ(s_p)`` and ``Δy = Y(s_c) − Y(s_p) − θ(s_p)(s_c − s_p)`` (the versine),
  with Y = ∫θ ds (small angles over the vehicle's length).
* Curvature and cant vary linearly along a transition (a clothoid with a linear cant ramp), so
  κ(s), φ(s) are continuous and piecewise linear, θ piecewise quadratic, Y piecewise cubic.
  Before the first and after the last element the track continues with the end values.
* Cant deficiency: ``h_d = s_rail V² κ/g − h`` [m] (positive: the vehicle runs faster than the
  balance speed ``sqrt(g h/(s_rail κ))``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import equinox as eqx
import jax.numpy as jnp
import numpy as np

__all__ = ["Track", "TrackElement", "build_track", "straight_track", "GRAVITY",
           "cant_deficiency", "balance_speed"]

GRAVITY = 9.81


@dataclass(frozen=True)
class TrackElement:
    """One element: ``kind`` "straight", "spiral" (transition from the previous element's
    curvature and cant to the next one's) or "curve"; ``length`` [m]; for a curve ``radius``
    [m] (positive: left-hand) and ``cant`` h [m] (≥ 0, outer rail raised)."""

    kind: str
    length: float
    radius: float = math.inf
    cant: float = 0.0


class Track(eqx.Module):
    """Track geometry as pieces between the element boundaries ``s_k`` (n + 1 values): per
    piece the curvature ``k0 → k1`` [1/m] and cant ``h0 → h1`` [m] at its ends (linear in
    between), and at the boundaries the heading ``theta`` [rad] and the small-angle lateral
    coordinate ``Y`` [m]; ``s_rail`` [m]; the lateral ``irregularity``
    (:class:`wheelrail.track.irregularity.Irregularity` or None) and the ``turnout`` (or None)."""

    s_k: jnp.ndarray
    k0: jnp.ndarray
    k1: jnp.ndarray
    h0: jnp.ndarray
    h1: jnp.ndarray
    theta: jnp.ndarray
    Y: jnp.ndarray
    s_rail: jnp.ndarray
    irregularity: object = None
    turnout: object = None
    length: float = eqx.field(static=True, default=0.0)

    # ------------------------------------------------------------ evaluation
    def _piece(self, s):
        """Piece index, local coordinate (clipped to the piece for s outside the track: the
        track continues with its end curvature and cant)."""
        s = jnp.asarray(s, dtype=float)
        n = self.k0.shape[0]
        i = jnp.clip(jnp.searchsorted(self.s_k, s, side="right") - 1, 0, n - 1)
        L = self.s_k[i + 1] - self.s_k[i]
        u = s - self.s_k[i]
        return s, i, u, L

    def curvature(self, s):
        """κ(s) [1/m]."""
        s, i, u, L = self._piece(s)
        t = jnp.clip(u / L, 0.0, 1.0)
        return self.k0[i] + (self.k1[i] - self.k0[i]) * t

    def curvature_rate(self, s):
        """dκ/ds [1/m²] (zero outside transitions and outside the track)."""
        s, i, u, L = self._piece(s)
        inside = (u >= 0.0) & (u <= L)
        return jnp.where(inside, (self.k1[i] - self.k0[i]) / L, 0.0)

    def cant(self, s):
        """Superelevation h(s) [m] of the outer rail (≥ 0)."""
        s, i, u, L = self._piece(s)
        t = jnp.clip(u / L, 0.0, 1.0)
        return self.h0[i] + (self.h1[i] - self.h0[i]) * t

    def cant_angle(self, s):
        """φ(s) [rad]: positive towards +y (the inner side of a left-hand curve)."""
        s, i, u, L = self._piece(s)
        t = jnp.clip(u / L, 0.0, 1.0)
        k = self.k0[i] + (self.k1[i] - self.k0[i]) * t
        # the side the cant leans to: that of the curve the piece belongs to
        side = jnp.sign(jnp.where(jnp.abs(self.k1[i]) > jnp.abs(self.k0[i]), self.k1[i], self.k0[i]))
        side = jnp.where(k != 0.0, jnp.sign(k), side)
        return side * jnp.arcsin(jnp.clip(self.cant(s) / self.s_rail, 0.0, 1.0))

    def heading(self, s):
        """θ(s) = ∫κ ds [rad]."""
        s, i, u, L = self._piece(s)
        slope = (self.k1[i] - self.k0[i]) / L
        uc = jnp.clip(u, 0.0, L)
        th = self.theta[i] + self.k0[i] * uc + 0.5 * slope * uc * uc
        k_end = self.k0[i] + slope * uc
        return th + k_end * (u - uc)

    def lateral(self, s):
        """Y(s) = ∫θ ds [m] (small-angle lateral coordinate; only differences over a vehicle
        length are used)."""
        s, i, u, L = self._piece(s)
        slope = (self.k1[i] - self.k0[i]) / L
        uc = jnp.clip(u, 0.0, L)
        yy = (self.Y[i] + self.theta[i] * uc + 0.5 * self.k0[i] * uc * uc
              + slope * uc ** 3 / 6.0)
        th_end = self.theta[i] + self.k0[i] * uc + 0.5 * slope * uc * uc
        k_end = self.k0[i] + slope * uc
        d = u - uc
        return yy + th_end * d + 0.5 * k_end * d * d

    def uncompensated_acceleration(self, s, speed):
        """a_nc = V² κ − g sin φ [m/s²] (positive: outward, towards −y in a left curve)."""
        return speed * speed * self.curvature(s) - GRAVITY * jnp.sin(self.cant_angle(s))

    def rail_offset(self, s):
        """Lateral offset of the rails from the design centre line (the irregularity) and its
        slope: ``(y_p, dy_p/ds)``; zeros without irregularity."""
        if self.irregularity is None:
            z = jnp.zeros_like(jnp.asarray(s, dtype=float))
            return z, z
        return self.irregularity.offset(s), self.irregularity.slope(s)

    @property
    def is_straight(self) -> bool:
        return (self.irregularity is None and self.turnout is None
                and bool(np.all(np.asarray(self.k0) == 0.0))
                and bool(np.all(np.asarray(self.k1) == 0.0))
                and bool(np.all(np.asarray(self.h0) == 0.0))
                and bool(np.all(np.asarray(self.h1) == 0.0)))


def straight_track(length: float = 1e6, s_rail: float = 1.5, start: float = -1e3) -> Track:
    """A perfect straight track (the default)."""
    return build_track([TrackElement("straight", length)], s_rail=s_rail, start=start)


def build_track(elements, s_rail: float = 1.5, start: float = 0.0, irregularity=None,
                turnout=None) -> Track:
    """Tabulate a list of :class:`TrackElement` starting at s = ``start``.

    A spiral ramps curvature and cant linearly from the end of the previous element to the
    start of the next one (a straight counts as κ = 0, h = 0; nothing before the first or after
    the last element counts as straight). Two non-spiral elements may also meet directly (a
    step in κ)."""
    elements = list(elements)
    if not elements:
        raise ValueError("a track needs at least one element")
    n = len(elements)
    for idx, e in enumerate(elements):
        if e.kind not in ("straight", "spiral", "curve"):
            raise ValueError(f"element {idx + 1}: unknown kind '{e.kind}' (straight, spiral, curve)")
        if not (e.length > 0 and math.isfinite(e.length)):
            raise ValueError(f"element {idx + 1}: length must be > 0")

    def kc(e):
        return (1.0 / e.radius, float(e.cant)) if e.kind == "curve" else (0.0, 0.0)

    k0, k1, h0, h1 = (np.zeros(n) for _ in range(4))
    for i, e in enumerate(elements):
        if e.kind != "spiral":
            k0[i], h0[i] = k1[i], h1[i] = kc(e)
    for i, e in enumerate(elements):
        if e.kind == "spiral":
            prev = kc(elements[i - 1]) if i > 0 and elements[i - 1].kind != "spiral" else (0.0, 0.0)
            nxt = kc(elements[i + 1]) if i + 1 < n and elements[i + 1].kind != "spiral" else (0.0, 0.0)
            (k0[i], h0[i]), (k1[i], h1[i]) = prev, nxt
    s_k = float(start) + np.concatenate([[0.0], np.cumsum([e.length for e in elements])])
    theta = np.zeros(n + 1)
    Y = np.zeros(n + 1)
    for i in range(n):
        L = s_k[i + 1] - s_k[i]
        slope = (k1[i] - k0[i]) / L
        theta[i + 1] = theta[i] + k0[i] * L + 0.5 * slope * L * L
        Y[i + 1] = Y[i] + theta[i] * L + 0.5 * k0[i] * L * L + slope * L ** 3 / 6.0
    f = lambda a: jnp.asarray(a, dtype=float)  # noqa: E731
    return Track(s_k=f(s_k), k0=f(k0), k1=f(k1), h0=f(h0), h1=f(h1), theta=f(theta), Y=f(Y),
                 s_rail=f(s_rail), irregularity=irregularity, turnout=turnout,
                 length=float(s_k[-1] - s_k[0]))


def cant_deficiency(speed, radius, cant, s_rail=1.5):
    """Cant deficiency h_d = s_rail V²/(g R) − h [m] (R > 0, h the installed cant)."""
    return s_rail * speed * speed / (GRAVITY * abs(radius)) - cant


def balance_speed(radius, cant, s_rail=1.5):
    """Speed [m/s] at which gravity in the canted plane balances the centrifugal acceleration:
    V² /R = g sin φ = g h / s_rail."""
    return math.sqrt(GRAVITY * abs(radius) * cant / s_rail)
