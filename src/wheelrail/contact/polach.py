r"""Polach's creep-force model with friction falling with the slip velocity (pure JAX).

Sources: O. Polach, "Creep forces in simulations of traction vehicles running on adhesion
limit", *Wear* 258 (2005) 992–1000; built on O. Polach, "A fast wheel–rail forces calculation
computer code", *Vehicle System Dynamics* Suppl. 33 (1999) 728–739.

Model (Polach 2005, with the 1999 method)
-----------------------------------------

With the longitudinal and lateral creepages ``s_x``, ``s_y`` (dimensionless) and the rolling
speed ``V`` [m/s]:

* total creepage ``s = √(s_x² + s_y²)``, slip velocity ``w = s·V`` [m/s];
* friction falling with the slip velocity: ``μ = μ0 [(1 − A) exp(−B w) + A]``, with the
  maximum friction ``μ0``, the ratio ``A = μ∞/μ0`` and ``B`` [s/m];
* Hertz ellipse at the wheel load N: ``a = a_ref (N/Q_ref)^{1/3}``, ``b = b_ref (N/Q_ref)^{1/3}``
  (``a`` along the rolling direction x, ``b`` lateral);
* ``C = (3/8)(G/a) √((c11 s_x/s)² + (c22 s_y/s)²)`` with Kalker's linear coefficients c11, c22;
* gradient of the tangential stress ``ε = (2/3) C π a² b s/(N μ)``;
* resultant force, with the reduction factors ``kA`` (area of adhesion) and ``kS`` (area of
  slip), ``kS ≤ kA ≤ 1``::

      F = (2 N μ / π) [ kA ε / (1 + (kA ε)²) + arctan(kS ε) ]

* components along the creepage, ``F_x = F s_x/s``, ``F_y = F s_y/s``.

Since ``C s = (3/8)(G/a) q`` with ``q = √(c11² s_x² + c22² s_y²)``, the model is evaluated as
``ε = (π/4) G a b q/(N μ)`` and ``F_x = ½ G a b · g(ε²) · (q/s) · s_x`` (likewise y), where
``g = kA/(1 + kA² ε²) + arctan(kS ε)/ε`` is an even, smooth function of ε (``g(0) = kA + kS``);
this is algebraically the formula above.

Initial slope (zero creepage, pure longitudinal or pure lateral creepage)::

    dF_x/ds_x = (kA + kS)/2 · G a b c11,     dF_y/ds_y = (kA + kS)/2 · G a b c22

i.e. Kalker's linear stiffness ``f11 = G ab c11`` (``f22``) reduced by ``(kA + kS)/2``
(from ``F ≈ (2Nμ/π)(kA + kS) ε`` and ``ε ≈ (π/4) G a b c11 s_x/(Nμ)``; μ cancels).

Saturation: for ``kS ≤ kA`` the bracket increases monotonically from 0 to π/2, so ``|F| < μ N``
and ``F → μ(w) N`` as ε → ∞ (at B = 0 or V = 0: ``F → μ0 N``).

Sign convention (the same as :mod:`wheelrail.contact.creep`): a positive creepage means the wheel slides
forward (or to the left) over the rail; :meth:`PolachLaw.forces` returns the force of the rail
on the wheel, which opposes the creepage: ``S_x = −F_x``, ``S_y = −F_y``.

Neglected: spin creepage (Polach's spin correction of the lateral force is not included), the
dependence of c11, c22 on the load (the axis ratio a/b of a Hertz ellipse is independent of N,
so they are constants), any temperature or contamination dynamics beyond the chosen parameter
set; the creep force is quasi-static.

Regularisation (so that value and ``jax.grad`` are finite everywhere): the direction factor
``q/s`` is evaluated as ``√(q² + c_i² δ²)/√(s² + δ²)`` with ``c_i = c11`` for the x component
and ``c22`` for the y component and ``δ = 1e-9``, and the slip velocity as ``√(s² + δ²)·V``. Away
from zero creepage (s ≫ δ) this differs from the model by ``O(δ²/s²)``; at exactly zero
creepage the Jacobian ``∂(F_x, F_y)/∂(s_x, s_y)`` is ``diag((kA+kS)/2·G ab c11,
(kA+kS)/2·G ab c22)``, the linear-theory form, which is what a linearisation about the centred
run needs (the unregularised model is not differentiable at s = 0: its slope depends on the
direction of approach). A load N ≤ 0 gives zero force with finite gradients (double-where).
"""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp

from .base import AbstractCreepLaw

from .hertz import hertz_ellipse, kalker_coefficients, relative_curvatures

__all__ = ["POLACH_DRY", "POLACH_WET", "PolachLaw", "adhesion_curve"]

#: Polach (2005), parameter set for dry conditions.
POLACH_DRY = {"k_a": 1.00, "k_s": 0.40, "mu0": 0.55, "A": 0.40, "B": 0.60}
#: Polach (2005), parameter set for wet conditions.
POLACH_WET = {"k_a": 0.30, "k_s": 0.10, "mu0": 0.30, "A": 0.40, "B": 0.20}

_EPS_DIR = 1e-9  # creepage scale δ of the regularisation at s = 0 (physically negligible)
_SMALL_X2 = 1e-8  # below this (k_S ε)², arctan(x)/x is evaluated by its series


def _as_float(x):
    return jnp.asarray(x, dtype=float)


def _arctan_over_x(x2):
    """``arctan(√x2)/√x2`` for ``x2 ≥ 0``, finite in value and gradient at 0 (double-where)."""
    small = x2 < _SMALL_X2
    xs = jnp.sqrt(jnp.where(small, 1.0, x2))
    return jnp.where(small, 1.0 - x2 / 3.0 + x2 * x2 / 5.0, jnp.arctan(xs) / xs)


class PolachLaw(AbstractCreepLaw):
    r"""Polach's (2005) creep-force law; see the module docstring for the equations.

    Fields (SI, stored as float arrays): ``k_a``, ``k_s`` reduction factors in the areas of
    adhesion and slip; ``mu0`` maximum friction; ``A = μ∞/μ0``; ``B`` [s/m] rate of the friction
    decrease with the slip velocity; ``a_ref``, ``b_ref`` [m] the Hertz semi-axes (rolling,
    lateral) at the reference load ``q_ref`` [N]; ``G`` [Pa] shear modulus; ``c11``, ``c22``
    Kalker's coefficients; ``speed_ref`` [m/s] the rolling speed used when ``forces`` gets no
    speed.

    Same interface and sign convention as :class:`wheelrail.contact.creep.TkachenkoLaw` and
    :class:`wheelrail.contact.hertz.KalkerLinear`.
    """

    k_a: jnp.ndarray = eqx.field(converter=_as_float)
    k_s: jnp.ndarray = eqx.field(converter=_as_float)
    mu0: jnp.ndarray = eqx.field(converter=_as_float)
    A: jnp.ndarray = eqx.field(converter=_as_float)
    B: jnp.ndarray = eqx.field(converter=_as_float)
    a_ref: jnp.ndarray = eqx.field(converter=_as_float)
    b_ref: jnp.ndarray = eqx.field(converter=_as_float)
    q_ref: jnp.ndarray = eqx.field(converter=_as_float)
    G: jnp.ndarray = eqx.field(converter=_as_float)
    c11: jnp.ndarray = eqx.field(converter=_as_float)
    c22: jnp.ndarray = eqx.field(converter=_as_float)
    speed_ref: jnp.ndarray = eqx.field(converter=_as_float)

    @classmethod
    def from_contact(cls, k_a, k_s, mu0, A, B, wheel_load, r_wheel, r_rail_head, speed_ref,
                     E=2.1e11, nu=0.28):
        r"""Polach law for a conical tread (``r_wheel`` rolling radius [m]) on a rail head of
        transverse radius ``r_rail_head`` [m] under the reference ``wheel_load`` [N].

        ``a_ref, b_ref`` from :func:`wheelrail.contact.hertz.hertz_ellipse` with the curvatures of
        :func:`wheelrail.contact.hertz.relative_curvatures` ``(r_wheel, ∞, r_rail_head)``; ``c11, c22``
        from :func:`wheelrail.contact.hertz.kalker_coefficients` at ``a/b`` and ``nu``;
        ``G = E/(2(1+ν))``. Polach's parameter sets: ``PolachLaw.from_contact(**POLACH_DRY, …)``.
        """
        A_c, B_c = relative_curvatures(r_wheel, jnp.inf, r_rail_head)
        a, b, _ = hertz_ellipse(wheel_load, A_c, B_c, E=E, nu=nu)
        c11, c22, _ = kalker_coefficients(a / b, nu)
        G = E / (2.0 * (1.0 + nu))
        return cls(k_a=k_a, k_s=k_s, mu0=mu0, A=A, B=B, a_ref=a, b_ref=b, q_ref=wheel_load,
                   G=G, c11=c11, c22=c22, speed_ref=speed_ref)

    def friction(self, slip_velocity):
        """Friction coefficient ``μ = μ0 [(1 − A) exp(−B w) + A]`` at the slip velocity w [m/s]."""
        return self.mu0 * ((1.0 - self.A) * jnp.exp(-self.B * slip_velocity) + self.A)

    def semi_axes(self, normal):
        """Hertz semi-axes ``(a, b)`` [m] at the load N > 0: ``a_ref (N/Q_ref)^{1/3}``, b alike."""
        r = jnp.cbrt(normal / self.q_ref)
        return self.a_ref * r, self.b_ref * r

    def forces(self, normal, eps_x, eps_y, speed=None):
        """Creep forces ``(S_x, S_y)`` [N] of the rail on the wheel (opposing the creepage) at the
        normal load ``normal`` [N], creepages ``eps_x``, ``eps_y`` and rolling speed ``speed``
        [m/s] (default ``speed_ref``). Elementwise; broadcasts over its arguments."""
        V = self.speed_ref if speed is None else jnp.asarray(speed, dtype=float)
        N = jnp.asarray(normal, dtype=float)
        sx = jnp.asarray(eps_x, dtype=float)
        sy = jnp.asarray(eps_y, dtype=float)
        pos = N > 0.0
        N_s = jnp.where(pos, N, self.q_ref)  # double-where: no cbrt(0), 1/0 in the gradient
        a, b = self.semi_axes(N_s)
        d2 = _EPS_DIR * _EPS_DIR
        s2 = sx * sx + sy * sy
        s_reg2 = s2 + d2
        q2 = (self.c11 * sx) ** 2 + (self.c22 * sy) ** 2
        mu = self.friction(jnp.sqrt(s_reg2) * V)
        kappa = 0.25 * jnp.pi * self.G * a * b / (N_s * mu)  # ε = κ q
        eps2 = kappa * kappa * q2
        ka2e2 = self.k_a * self.k_a * eps2
        g = self.k_a / (1.0 + ka2e2) + self.k_s * _arctan_over_x(self.k_s * self.k_s * eps2)
        half_gab = 0.5 * self.G * a * b * g
        dir_x = jnp.sqrt((q2 + (self.c11 * self.c11) * d2) / s_reg2)  # q/s, regularised
        dir_y = jnp.sqrt((q2 + (self.c22 * self.c22) * d2) / s_reg2)
        fx = half_gab * dir_x * sx
        fy = half_gab * dir_y * sy
        zero = jnp.zeros_like(fx)
        return -jnp.where(pos, fx, zero), -jnp.where(pos, fy, zero)

    def slopes(self):
        """Force per unit creepage at zero creepage and the reference load, ``(f_x, f_y)`` [N]:
        ``(kA + kS)/2 · G a_ref b_ref · (c11, c22)``."""
        f = 0.5 * (self.k_a + self.k_s) * self.G * self.a_ref * self.b_ref
        return f * self.c11, f * self.c22

    def creep_stiffness(self, normal):
        """:meth:`slopes` at the load ``normal`` [N]: the ellipse area a·b grows as N^(2/3)."""
        fx, fy = self.slopes()
        r = jnp.cbrt(jnp.asarray(normal, dtype=float) / self.q_ref) ** 2
        return fx * r, fy * r


def adhesion_curve(law: PolachLaw, creepage, direction="x", speed=None, normal=None):
    r"""Adhesion coefficient ``F/N`` (positive for positive creepage) for pure longitudinal
    (``direction="x"``) or pure lateral (``"y"``) creepage; ``creepage`` may be an array.
    ``speed`` [m/s] defaults to ``law.speed_ref``, ``normal`` [N] to ``law.q_ref``."""
    if direction not in ("x", "y"):
        raise ValueError(f"direction must be 'x' or 'y', not {direction!r}")
    s = jnp.asarray(creepage, dtype=float)
    N = law.q_ref if normal is None else jnp.asarray(normal, dtype=float)
    zero = jnp.zeros_like(s)
    if direction == "x":
        S, _ = law.forces(N, s, zero, speed)
    else:
        _, S = law.forces(N, zero, s, speed)
    return -S / N
