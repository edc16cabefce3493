"""Constant steps on a uniform save grid as a plain ``lax.scan`` of the solver's Butcher tableau.

Why: a solve with constant steps ``dt`` whose save times are every ``m``-th step end needs
none of ``diffeqsolve``'s machinery (step-size control, dense output, the save loop, the
checkpointed while loop). Written as two nested scans (save intervals × steps, each step an
inner scan over the tableau's stages, the stage loop diffrax also uses), the same discrete map
compiles faster (value, gradient and JVP of the 10 s locomotive run: 7.6 s against 9.3 s,
``benchmarks/bench_core.py``) and runs faster (0.242 s against 0.286 s), and JAX differentiates it directly in
both modes: ``jax.grad`` is the exact reverse mode of the scan (no floating-point tie can move
a save, docs/adjoint.md) and ``jax.jvp``/``jax.jacfwd`` work without ``adjoint="forward"``.

The map is diffrax's explicit Runge–Kutta step with the tableau of the solver object
(``Tsit5``, ``Dopri5``, …): stage ``i`` evaluates ``f(t + c_i h, y + h Σ_j a_ij k_j)`` and
``y_1 = y + h Σ_i b_i k_i``; a first-same-as-last tableau reuses its last stage as the next
step's first. The step times are ``t0 + k·dt`` (diffrax accumulates ``t + dt``; the two differ
by rounding only). The values equal diffrax's to round-off (``tests/test_fixed_step.py``).

Memory under ``jax.grad``: the state at every save (and at every block start), plus the
residuals of one save interval, or of one block of at most :data:`BLOCK` steps when a save
interval is longer than that (then split into checkpointed blocks). Every step is evaluated
twice in the reverse pass (forward, recomputation), whatever the split.
"""

from __future__ import annotations

import diffrax
import jax
import jax.numpy as jnp
import numpy as np
from jax import lax

__all__ = ["BLOCK", "block_length", "uniform_plan", "scan_solve"]

#: At most this many steps keep their residuals at once in the reverse pass.
BLOCK = 64


def _tableau(solver):
    """``(A (s, s), c (s,), b (s,), fsal)`` of an explicit Runge–Kutta solver, or None."""
    tab = getattr(solver, "tableau", None)
    if not isinstance(solver, diffrax.AbstractERK) or not isinstance(tab, diffrax.ButcherTableau):
        return None
    if float(tab.c1) != 0.0:
        return None
    s = len(tab.a_lower) + 1
    A = np.zeros((s, s))
    for i, row in enumerate(tab.a_lower):
        A[i + 1, :len(row)] = row
    c = np.concatenate([[0.0], np.asarray(tab.c, dtype=float)])
    b = np.asarray(tab.b_sol, dtype=float)
    fsal = bool(b[-1] == 0.0 and c[-1] == 1.0 and np.array_equal(A[-1, :-1], b[:-1]))
    return A, c, b, fsal


def uniform_plan(solver, ts, dt: float, max_steps: int) -> int | None:
    """Steps per save interval ``m`` if the solve can be a scan: an explicit Runge–Kutta
    solver, a concrete (not traced) save grid of at least two times, equally spaced by an
    integer number ``m`` of steps ``dt`` (to 1e-9 of a step), and ``(len(ts) - 1)·m ≤
    max_steps``; otherwise None (the caller uses diffrax)."""
    if _tableau(solver) is None:
        return None
    try:
        t = np.asarray(ts, dtype=float)
        dt = float(dt)
    except (TypeError, jax.errors.ConcretizationTypeError, jax.errors.TracerArrayConversionError):
        return None  # a traced grid or step: diffrax's loop
    if t.ndim != 1 or t.size < 2 or not np.all(np.isfinite(t)) or not dt > 0:
        return None
    gaps = np.diff(t)
    m = float(gaps[0]) / dt
    mi = int(round(m))
    if mi < 1 or abs(m - mi) > 1e-9 * mi:
        return None
    if np.max(np.abs(gaps - mi * dt)) > 1e-9 * dt:
        return None
    if (t.size - 1) * mi > max_steps:
        return None
    return mi


def block_length(m: int) -> int:
    """Steps per checkpointed block of a save interval: ``m`` itself when short, else the
    largest divisor of ``m`` not above :data:`BLOCK`."""
    if m <= BLOCK:
        return m
    return max(d for d in range(1, BLOCK + 1) if m % d == 0)


def scan_solve(field, solver, y0, args, t0: float, dt: float, m: int, nsave: int):
    """States at ``t0 + i·m·dt`` (``i = 0 … nsave-1``) of ``y' = field(t, y, args)`` with
    constant steps ``dt`` of ``solver``'s tableau, as an ``(nsave, n)`` array; ``y0`` and the
    leaves of ``args`` may be traced and differentiated (``ts`` is ``t0``, ``dt``, ``m``)."""
    A, c, b, fsal = _tableau(solver)
    s = len(c)
    Aj, cj, bj = jnp.asarray(A), jnp.asarray(c), jnp.asarray(b)
    h = jnp.asarray(dt, dtype=float)

    def f(t, y):
        return field(t, y, args)

    def step(carry, k):
        y, k0 = carry
        t = t0 + k * h
        if not fsal:
            k0 = f(t, y)
        ks0 = jnp.zeros((s,) + y.shape, y.dtype).at[0].set(k0)

        def stage(ks, i):
            return ks.at[i].set(f(t + cj[i] * h, y + h * (Aj[i] @ ks))), None

        ks, _ = lax.scan(stage, ks0, jnp.arange(1, s))
        y1 = y + h * (bj @ ks)
        return (y1, ks[-1] if fsal else k0), None

    d = block_length(m)

    def steps(carry, first, n):
        return lax.scan(step, carry, first + jnp.arange(n))[0]

    def interval(carry, i):
        # m // d checkpointed blocks of d steps (one block when m <= BLOCK): each recomputed
        # once in the reverse pass, so every step is evaluated twice there
        blk = jax.checkpoint(lambda cr, j: (steps(cr, i * m + j * d, d), None))
        carry = lax.scan(blk, carry, jnp.arange(m // d))[0]
        return carry, carry[0]

    k0 = f(jnp.asarray(t0, dtype=float), y0) if fsal else jnp.zeros_like(y0)
    _, ys = lax.scan(interval, (y0, k0), jnp.arange(nsave - 1))
    return jnp.concatenate([y0[None], ys])

