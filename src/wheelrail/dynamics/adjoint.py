"""Reverse mode through a diffrax solve that does not depend on floating-point ties.

Why (docs/adjoint.md): with ``RecursiveCheckpointAdjoint`` diffrax 0.7.2 / equinox 0.13.8
recompute parts of the forward loop in the backward pass and assume the recomputation is
bitwise identical. XLA folds ``ConstantStepSize``'s ``t0 + (t1 - t0)·(k/n)`` differently in
the two copies, so a step end moves by 1 ULP; diffrax decides which step writes a save point
with the exact compare ``ts[i] <= tnext``, and a save whose time sits on the step grid can lose
its cotangent (that row of the Jacobian becomes exactly 0).

What :func:`solve_discrete_adjoint` does instead: the primal is the caller's own solve (its
values are returned unchanged). The backward pass

1. takes the accepted step times ``t_0 < t_1 < … < t_n``: for ``ConstantStepSize`` from
   diffrax's formula and the primal's step count; for other controllers from one recording
   solve (``SaveAt(steps=True)``, n floats);
2. assigns every save time to the step that contains it, once, with integer search
   (``searchsorted``): nothing recomputed later can change the assignment;
3. replays the steps with diffrax's own ``solver.step`` (so the discrete map is the one
   diffrax integrates) in chunks of ``C`` steps, storing only chunk-boundary states, and
   walks the chunks backwards, each one recomputed once inside ``jax.vjp`` (two-level
   checkpointing); every save is evaluated with the solver's dense interpolation of its step,
   as diffrax does.

The gradient is therefore that of the replayed discrete map with the step times frozen (the
same map diffrax's adjoint differentiates: diffrax stops gradients through the step-size
controller). Memory: the step times (n + 1 floats), ``⌈N/C⌉`` boundary states and one chunk's
residuals; the chunk length is ``⌈N / max(checkpoints, √N)⌉`` for a bound ``N`` on the step
count, so ``checkpoints`` trades memory for nothing but speed, never for correctness.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import diffrax
import equinox as eqx
import equinox.internal as eqxi
import jax
import jax.numpy as jnp
from jax import lax

__all__ = ["ReplayConfig", "chunk_length", "replay_states", "solve_discrete_adjoint",
           "step_times_constant"]

#: saves handled per vectorised block in the backward pass
_SAVE_BLOCK = 8


@dataclass(frozen=True, eq=False)
class ReplayConfig:
    """What the backward pass needs to replay a solve: the term (``diffrax.ODETerm``), the
    solver, the step-size controller, ``dt0``, ``max_steps``, the ``checkpoints`` count
    (None: ``√N``) and ``n_bound``, a static bound on the accepted steps (None: ``max_steps``)."""

    term: diffrax.AbstractTerm
    solver: diffrax.AbstractSolver
    controller: diffrax.AbstractStepSizeController
    dt0: Any
    max_steps: int
    checkpoints: int | None = None
    n_bound: int | None = None


def chunk_length(n_bound: int, checkpoints: int | None) -> int:
    """Steps per checkpointed chunk: ``⌈N / max(checkpoints, ⌈√N⌉)⌉``, at least 1."""
    n_bound = max(int(n_bound), 1)
    k = max(int(checkpoints or 0), math.ceil(math.sqrt(n_bound)))
    return max(1, math.ceil(n_bound / k))


def step_times_constant(t0, t1, dt0, n_bound: int, n=None):
    """Step ends of ``diffrax.ConstantStepSize`` (diffrax 0.7.2, ``constant.py``): ``n`` steps
    (default diffrax's ``ceil((t1 - t0)/nextafter(dt0))``; pass the primal's count where it
    succeeded), ``t_1 = min(t0 + dt0, t1)``, ``t_k = t0 + (t1 - t0)·(k/n)``, ``t_n = t1``;
    entries past ``n`` are ``t1``. Shape ``(n_bound + 1,)``."""
    k = jnp.arange(n_bound + 1)
    dtype = jnp.result_type(t0, t1, float)
    if n is None:
        n = jnp.ceil((t1 - t0) / eqxi.nextafter(jnp.asarray(dt0, dtype))).astype(jnp.int32)
    kf = k.astype(dtype)
    nf = jnp.maximum(n, 1).astype(dtype)
    t = t0 + (t1 - t0) * (kf / nf)
    t = jnp.where(k == 1, jnp.minimum(t0 + dt0, t1), t)
    t = jnp.where(k >= n, t1, t)
    return jnp.where(k == 0, t0, t)


def _recorded_step_times(cfg: ReplayConfig, t0, t1, y0, args):
    """Accepted step ends of one re-run of the solve (``SaveAt(steps=True)``, times only)."""
    rec = diffrax.diffeqsolve(
        cfg.term, cfg.solver, t0=t0, t1=t1, dt0=cfg.dt0, y0=y0, args=args,
        saveat=diffrax.SaveAt(steps=True, fn=lambda t, y, a: t),
        stepsize_controller=cfg.controller, max_steps=cfg.max_steps, throw=False)
    n = rec.stats["num_accepted_steps"]
    times = jnp.concatenate([jnp.reshape(t0, (1,)).astype(rec.ts.dtype), rec.ts])
    k = jnp.arange(times.shape[0])
    return jnp.where(k <= n, times, t1), n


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


def _split(tree):
    return eqx.partition(tree, eqx.is_inexact_array)


def _make_chunk(solver, term, times, n, C, dense_out: bool):
    """``chunk(c, y, state_diff, state_rest, args) -> (y, state, dense)``: steps
    ``cC … cC + C - 1``; steps past ``n`` (step times ``t1 → t1``) are computed and masked
    out with ``where``, which on the CPU is cheaper than a ``lax.cond`` per step."""

    def chunk(c, y, st_diff, st_rest, args):
        st = eqx.combine(st_diff, st_rest)

        def one(carry, j):
            y, st = carry
            k = c * C + j
            ta, tb = times[k], times[k + 1]

            y1, _, dense, st1, _ = solver.step(term, ta, tb, y, args, st, False)
            ok = k < n

            def keep(a, b):
                return jnp.where(ok, a, b)

            return (keep(y1, y), jax.tree.map(keep, st1, st)), (dense if dense_out else None)

        (y, st), dense = lax.scan(one, (y, st), jnp.arange(C))
        return y, st, dense

    return chunk


def replay_states(cfg: ReplayConfig, y0, args, times, n):
    """Forward replay over the frozen step times ``times`` (diagnostics): the state after
    every step, ``(len(times) - 1, …)``; steps past ``n`` repeat the last state."""
    solver = _replay_solver(cfg)
    nb = times.shape[0] - 1

    def one(carry, k):
        y, st = carry
        y1, _, _, st1, _ = solver.step(cfg.term, times[k], times[k + 1], y, args, st, False)
        ok = k < n

        def keep(a, b):
            return jnp.where(ok, a, b)

        return (keep(y1, y), jax.tree.map(keep, st1, st)), keep(y1, y)

    st0 = solver.init(cfg.term, times[0], times[1], y0, args)
    return lax.scan(one, (y0, st0), jnp.arange(nb))[1]


def _vjp(cfg: ReplayConfig, times, n, y0, args, ts, ct_ys, want_y0: bool, args_mask):
    """VJP of ``ys(y0, args)`` of the replayed solve over ``times`` (n steps): returns
    ``(ct_y0, ct_args)`` (``ct_args`` with None where ``args_mask`` is False)."""
    solver = _replay_solver(cfg)
    term = cfg.term
    nb = times.shape[0] - 1
    C = chunk_length(nb, cfg.checkpoints)
    n_slots = -(-nb // C)
    n = jnp.minimum(n, nb)
    nc = (n + C - 1) // C

    a_diff, a_rest = eqx.partition(args, args_mask)
    a_zero = jax.tree.map(jnp.zeros_like, a_diff)

    st0_full = solver.init(term, times[0], times[1], y0, args)
    st0_diff = _split(st0_full)[0]

    chunk_nd = _make_chunk(solver, term, times, n, C, dense_out=False)
    chunk_d = _make_chunk(solver, term, times, n, C, dense_out=True)

    # 1. forward replay: chunk-boundary states
    Yb = jnp.zeros((n_slots,) + y0.shape, y0.dtype)
    Sb = jax.tree.map(lambda a: jnp.zeros((n_slots,) + a.shape, a.dtype), st0_full)

    def fwd_body(c, carry):
        y, st, Yb, Sb = carry
        Yb = Yb.at[c].set(y)
        Sb = jax.tree.map(lambda B, a: B.at[c].set(a), Sb, st)
        sd, sr = _split(st)
        y, st, _ = chunk_nd(c, y, sd, sr, args)
        return y, st, Yb, Sb

    _, _, Yb, Sb = lax.fori_loop(0, nc, fwd_body, (y0, st0_full, Yb, Sb))

    # 2. saves: step index of every save time (first step whose end is >= the time)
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

    # 3. backward over the chunks, each recomputed once under jax.vjp
    def bwd_body(r, carry):
        ct_y, ct_sd, ct_a = carry
        c = nc - 1 - r
        y_c = Yb[c]
        st_c = jax.tree.map(lambda B: B[c], Sb)
        sd, sr = _split(st_c)

        def f(y, sd, a):
            y1, st1, dense = chunk_d(c, y, sd, sr, eqx.combine(a, a_rest))
            return y1, _split(st1)[0], dense

        (_, _, dense), f_vjp = jax.vjp(f, y_c, sd, a_diff)
        G = save_cotangents(c, dense)
        gy, gsd, ga = f_vjp((ct_y, ct_sd, G))
        ct_a = jax.tree.map(jnp.add, ct_a, ga)
        return gy, gsd, ct_a

    ct_sd0 = jax.tree.map(jnp.zeros_like, st0_diff)
    ct_y, ct_sd, ct_a = lax.fori_loop(0, nc, bwd_body, (jnp.zeros_like(y0), ct_sd0, a_zero))

    # 4. the solver's initial state (FSAL) and saves at or before the first step (n == 0)
    def init_diff(y, a):
        return _split(solver.init(term, times[0], times[1], y, eqx.combine(a, a_rest)))[0]

    _, init_vjp = jax.vjp(init_diff, y0, a_diff)
    gy0, ga0 = init_vjp(ct_sd)
    ct_y = ct_y + gy0
    ct_a = jax.tree.map(jnp.add, ct_a, ga0)
    ct_y = ct_y + jnp.where(n == 0, jnp.sum(ct_ys, axis=0), 0.0)
    return (ct_y if want_y0 else None), ct_a


@eqx.filter_custom_vjp
def _solve(inputs, primal, cfg, ts):
    y0, args = inputs
    return primal(y0, args, ts)


@_solve.def_fwd
def _solve_fwd(perturbed, inputs, primal, cfg, ts):
    y0, args = inputs
    out = primal(y0, args, ts)
    return out, (out[1], out[2])


@_solve.def_bwd
def _solve_bwd(residuals, grad_out, perturbed, inputs, primal, cfg, ts):
    y0, args = inputs
    pert_y0, pert_args = perturbed
    ct_ys = grad_out[0]
    if ct_ys is None:
        return None, jax.tree.map(lambda _: None, args)
    t0, t1 = ts[0], ts[-1]
    nb = cfg.n_bound or cfg.max_steps
    result, n_primal = residuals
    if isinstance(cfg.controller, diffrax.ConstantStepSize):
        n = jnp.minimum(n_primal, nb)  # steps the primal took (fewer if it failed)
        formula = jnp.ceil((t1 - t0) / eqxi.nextafter(jnp.asarray(cfg.dt0, t1.dtype)))
        # a successful primal took exactly its num_steps: use its count, not a recomputed one
        n_grid = jnp.where(result == 0, n, formula.astype(n.dtype))
        times = step_times_constant(t0, t1, cfg.dt0, nb, n_grid)
    else:
        times, n = _recorded_step_times(cfg, t0, t1, y0, args)
    args_mask = jax.tree.map(lambda p: bool(p), pert_args)
    ct_y0, ct_args = _vjp(cfg, times, n, y0, args, ts, ct_ys, bool(pert_y0), args_mask)
    return ct_y0, ct_args


def solve_discrete_adjoint(primal: Callable, cfg: ReplayConfig, y0, args, ts):
    """``primal(y0, args, ts) -> (ys, result, num_accepted_steps)`` with its values
    unchanged and a reverse-mode rule from the discrete adjoint of the replayed steps (module
    docstring). ``ys`` are the states at the save times ``ts`` (increasing; ``ts[0]`` and
    ``ts[-1]`` are the ends of the solve); ``y0`` (array) and the array leaves of ``args`` are
    differentiable, ``ts`` is not (differentiating it raises). Forward mode is not defined
    here (use ``diffrax.ForwardMode`` for ``jax.jvp``/``jax.jacfwd``)."""
    if isinstance(cfg.controller, diffrax.ClipStepSizeController) and (
            cfg.controller.jump_ts is not None):
        raise ValueError("solve_discrete_adjoint: jump_ts (made_jump) is not replayed; "
                         "use diffrax.RecursiveCheckpointAdjoint(checkpoints=max_steps)")
    return _solve((y0, args), primal, cfg, ts)
