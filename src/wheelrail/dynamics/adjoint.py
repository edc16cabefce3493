"""Reverse mode through a diffrax solve that does not depend on floating-point ties.

Why (docs/adjoint.md): with ``RecursiveCheckpointAdjoint`` diffrax 0.7.2 / equinox 0.13.8
recompute parts of the forward loop in the backward pass and assume the recomputation is
bitwise identical. XLA folds ``ConstantStepSize``'s ``t0 + (t1 - t0)·(k/n)`` differently in
the two copies, so a step end moves by 1 ULP; diffrax decides which step writes a save point
with the exact compare ``ts[i] <= tnext``, and a save whose time sits on the step grid can lose
its cotangent (that row of the Jacobian becomes exactly 0).

What :func:`solve_discrete_adjoint` does instead: without differentiation the caller's own
solve runs (its values unchanged). Under ``jax.grad`` the forward pass is the same solve with
its steps recorded (``SaveAt(subs=...)``: every step's end time, N floats, and the state
after every ``C``-th step); the backward pass

1. takes the primal's own step times ``t_0 < t_1 < … < t_n`` (nothing is recomputed that a
   1-ULP difference could move) and assigns every save time to the step that contains it,
   once, with integer search (``searchsorted``);
2. walks the chunks of ``C`` steps backwards, each recomputed once inside ``jax.vjp`` from
   its recorded start state with diffrax's own ``solver.step`` (so the discrete map is the
   one diffrax integrates); every save is evaluated with the solver's dense interpolation of
   its step, as diffrax does.

The gradient is therefore that of diffrax's discrete map with the step times frozen (the same
map diffrax's adjoint differentiates: diffrax stops gradients through the step-size
controller). A chunk starts from a fresh solver state: an FSAL solver evaluates ``f(t, y)``,
the value it carried, so the derivative is the same. Memory: N step times, ``⌈N/C⌉`` states
and one chunk's residuals, with ``C = ⌈N / max(checkpoints, √N)⌉`` for a bound ``N`` on the
step count: ``checkpoints`` trades memory for speed, never for correctness. Cost: the
recording solve (one forward run; no replay, no re-solve for the step times) plus one
recomputation and transposition of every step.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
from jax import lax

__all__ = ["ReplayConfig", "chunk_length", "solve_discrete_adjoint"]

#: saves handled per vectorised block in the backward pass
_SAVE_BLOCK = 8


@dataclass(frozen=True, eq=False)
class ReplayConfig:
    """The solve being differentiated: ``diffeqsolve(term, solver, t0=ts[0], t1=ts[-1], dt0,
    y0, args, SaveAt(ts=ts), controller, max_steps)``; ``checkpoints`` (None: ``√N``) sets the
    number of chunks of the backward pass and ``n_bound`` is a static bound on the accepted
    steps (None: ``max_steps``)."""

    term: diffrax.AbstractTerm
    solver: diffrax.AbstractSolver
    controller: diffrax.AbstractStepSizeController
    dt0: Any
    max_steps: int
    checkpoints: int | None = None
    n_bound: int | None = None


def chunk_length(n_bound: int, checkpoints: int | None) -> int:
    """Steps per chunk: ``⌈N / max(checkpoints, ⌈√N⌉)⌉``, at least 1."""
    n_bound = max(int(n_bound), 1)
    k = max(int(checkpoints or 0), math.ceil(math.sqrt(n_bound)))
    return max(1, math.ceil(n_bound / k))


def _plan(cfg: ReplayConfig) -> tuple[int, int]:
    """``(N, C)``: the step bound and the chunk length (the recording solve keeps the state
    after every ``C``-th step)."""
    nb = max(int(cfg.n_bound or cfg.max_steps), 1)
    return nb, chunk_length(nb, cfg.checkpoints)


def _replay_solver(cfg: ReplayConfig):
    """The solver as ``diffeqsolve`` runs it: an implicit solver's root finder gets the
    controller's tolerances where it asks for them (diffrax ``_integrate.py``)."""
    solver = cfg.solver
    if isinstance(solver, diffrax.AbstractImplicitSolver) and isinstance(
            cfg.controller, diffrax.AbstractAdaptiveStepSizeController):
        # diffrax's marker for "take the controller's tolerance" (not re-exported)
        from diffrax._root_finder import use_stepsize_tol

        attrs = [a for a in ("rtol", "atol", "norm")
                 if getattr(solver.root_finder, a) is use_stepsize_tol]
        if attrs:
            solver = eqx.tree_at(lambda s: tuple(getattr(s.root_finder, a) for a in attrs),
                                 solver, tuple(getattr(cfg.controller, a) for a in attrs))
    return solver


def _record(cfg: ReplayConfig, y0, args, ts, nb: int, C: int):
    """The solve with its steps recorded: ``(ys, result, n, step_ends, states)``, the step
    end times (the primal's own, ``(N,)``, +inf past ``n``) and the states after every
    ``C``-th step (``(N // C, …)``)."""
    if C == 1:
        subs = [diffrax.SubSaveAt(ts=ts), diffrax.SubSaveAt(steps=1)]
    else:
        subs = [diffrax.SubSaveAt(ts=ts), diffrax.SubSaveAt(steps=1, fn=lambda t, y, a: t),
                diffrax.SubSaveAt(steps=C)]
    sol = diffrax.diffeqsolve(
        cfg.term, cfg.solver, t0=ts[0], t1=ts[-1], dt0=cfg.dt0, y0=y0, args=args,
        saveat=diffrax.SaveAt(subs=subs), stepsize_controller=cfg.controller, max_steps=nb,
        throw=False)
    n = sol.stats["num_accepted_steps"]
    return sol.ys[0], sol.result._value, n, sol.ts[1], sol.ys[-1]


def _vjp(cfg: ReplayConfig, plan, rec, y0, args, ts, ct_ys, want_y0: bool, args_mask):
    """VJP of the recorded solve's ``ys(y0, args)`` with its step times frozen: returns
    ``(ct_y0, ct_args)`` (``ct_args`` with None where ``args_mask`` is False)."""
    solver = _replay_solver(cfg)
    term = cfg.term
    nb, C = plan
    step_ends, states, n = rec
    t0 = ts[0]
    t1 = ts[-1]
    n = jnp.minimum(n, nb)
    k_all = jnp.arange(nb + 1)
    times = jnp.concatenate([jnp.reshape(t0, (1,)).astype(step_ends.dtype), step_ends])
    times = jnp.where(k_all <= n, times, t1)  # steps past n: t1 -> t1 (masked out)
    nc = (n + C - 1) // C

    a_diff, a_rest = eqx.partition(args, args_mask)
    a_zero = jax.tree.map(jnp.zeros_like, a_diff)

    def chunk_map(c, y, a):
        """Steps cC … cC + C - 1 from ``y`` with a fresh solver state (an FSAL solver
        evaluates f(t, y), the value it carried): the end state and every step's dense
        output. Steps past ``n`` are computed and masked out with ``where``, which on the
        CPU is cheaper than a ``lax.cond`` per step."""
        full = eqx.combine(a, a_rest)
        st = solver.init(term, times[c * C], times[c * C + 1], y, full)

        def one(carry, k):
            y, st = carry
            y1, _, dense, st1, _ = solver.step(term, times[k], times[k + 1], y, full, st, False)
            ok = k < n

            def keep(a, b):
                return jnp.where(ok, a, b)

            return (keep(y1, y), jax.tree.map(keep, st1, st)), dense

        (y, _), dense = lax.scan(one, (y, st), c * C + jnp.arange(C))
        return y, dense

    # saves: step index of every save time (first step whose end is >= the time)
    ks = jnp.searchsorted(times[1:], ts, side="left")
    ks = jnp.clip(ks, 0, jnp.maximum(n - 1, 0))
    nsave = ts.shape[0]
    interp_cls = solver.interpolation_cls

    def interp_vjp(ta, tb, d, t, ct):
        _, f = jax.vjp(lambda d: interp_cls(t0=ta, t1=tb, **d).evaluate(t), d)
        return f(ct)[0]

    def save_cotangents(c, dense):
        """Cotangent of the chunk's dense outputs from the saves inside it."""
        lo = jnp.searchsorted(ks, c * C, side="left")
        hi = jnp.searchsorted(ks, (c + 1) * C, side="left")
        G0 = jax.tree.map(jnp.zeros_like, dense)

        def block(b, G):
            idx = lo + b * _SAVE_BLOCK + jnp.arange(_SAVE_BLOCK)
            ok = idx < hi
            idc = jnp.clip(idx, 0, nsave - 1)
            k = ks[idc]
            j = jnp.clip(k - c * C, 0, C - 1)
            d = jax.tree.map(lambda a: a[j], dense)
            ct = jnp.where(ok[:, None], ct_ys[idc], 0.0)
            g = jax.vmap(interp_vjp)(times[k], times[k + 1], d, ts[idc], ct)
            g = jax.tree.map(lambda a: jnp.where(ok.reshape((-1,) + (1,) * (a.ndim - 1)), a, 0.0), g)
            return jax.tree.map(lambda G_, g_: G_.at[j].add(g_), G, g)

        nblk = (hi - lo + _SAVE_BLOCK - 1) // _SAVE_BLOCK
        return lax.fori_loop(0, nblk, block, G0)

    # backward over the chunks, last first; each recomputed once under jax.vjp from its
    # recorded start state (the state after step cC)
    def bwd_body(r, carry):
        ct_y, ct_a = carry
        c = nc - 1 - r
        y_c = jnp.where(c == 0, y0, states[jnp.maximum(c - 1, 0)])
        (_, dense), f_vjp = jax.vjp(lambda y, a: chunk_map(c, y, a), y_c, a_diff)
        gy, ga = f_vjp((ct_y, save_cotangents(c, dense)))
        return gy, jax.tree.map(jnp.add, ct_a, ga)

    ct_y, ct_a = lax.fori_loop(0, nc, bwd_body, (jnp.zeros_like(y0), a_zero))
    # saves at or before the first step when no step was taken (n == 0)
    ct_y = ct_y + jnp.where(n == 0, jnp.sum(ct_ys, axis=0), 0.0)
    return (ct_y if want_y0 else None), ct_a


@eqx.filter_custom_vjp
def _solve(inputs, primal, cfg, ts):
    y0, args = inputs
    return primal(y0, args, ts)


@_solve.def_fwd
def _solve_fwd(perturbed, inputs, primal, cfg, ts):
    y0, args = inputs
    nb, C = _plan(cfg)
    ys, result, n, step_ends, states = _record(cfg, y0, args, ts, nb, C)
    return (ys, result, n), (step_ends, states, n)


@_solve.def_bwd
def _solve_bwd(residuals, grad_out, perturbed, inputs, primal, cfg, ts):
    y0, args = inputs
    pert_y0, pert_args = perturbed
    ct_ys = grad_out[0]
    if ct_ys is None:
        return None, jax.tree.map(lambda _: None, args)
    args_mask = jax.tree.map(lambda p: bool(p), pert_args)
    return _vjp(cfg, _plan(cfg), residuals, y0, args, ts, ct_ys, bool(pert_y0), args_mask)


def solve_discrete_adjoint(primal: Callable, cfg: ReplayConfig, y0, args, ts):
    """``primal(y0, args, ts) -> (ys, result, num_accepted_steps)``, the solve described by
    ``cfg``, with its values unchanged and a reverse-mode rule from the discrete adjoint of
    its steps (module docstring; under ``jax.grad`` the values come from the recording solve
    of ``cfg``, the same solve). ``ys`` are the states at the save times ``ts`` (increasing; ``ts[0]`` and
    ``ts[-1]`` are the ends of the solve); ``y0`` (array) and the array leaves of ``args`` are
    differentiable, ``ts`` is not (differentiating it raises). Forward mode is not defined
    here (use ``diffrax.ForwardMode`` for ``jax.jvp``/``jax.jacfwd``)."""
    if isinstance(cfg.controller, diffrax.ClipStepSizeController) and (
            cfg.controller.jump_ts is not None):
        raise ValueError("solve_discrete_adjoint: jump_ts (made_jump) is not replayed; "
                         "use diffrax.RecursiveCheckpointAdjoint(checkpoints=max_steps)")
    return _solve((y0, args), primal, cfg, ts)
