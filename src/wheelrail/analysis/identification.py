r"""Identification of Tkachenko's coefficients a_x…g_y, Ψ0 and the flange friction f0.

Two kinds of data (:mod:`wheelrail.io.curves` reads them):

* **quasi-static** adhesion curves — the adhesion coefficient ``Ψ0·k(ε)`` of eqs. (1)–(3)
  against creepage, longitudinal (x) and lateral (y);
* **dynamic** time histories — signals of a run of the vehicle (``ws1.y``, ``ws1.psi``,
  ``ws1.w2.N2`` …) at several speeds; the residuals come from diffrax solves vmapped over the
  speeds (constant step, ``diffrax.ForwardMode``), so one fit compiles once.

Residuals are dimensionless: each is ``√w·(model − data)/scale`` with the curve's peak adhesion
or the signal's RMS as the scale. Loss = ½ Σ r².

Parameters and the gauge
------------------------
The law has exact symmetries (:data:`GAUGE_DIRECTIONS`, in log coordinates):

1. ``(a_x, b_x, c_x, d_x) → λ(a_x, b_x, c_x, d_x)`` leaves k_x unchanged (likewise y);
2. ``Ψ0 → μΨ0``, ``d_x → d_x/μ``, ``d_y → d_y/μ`` leaves ``Ψ0 k`` unchanged.

So three of the thirteen coefficients are not determined by any data. The gauge is fixed
explicitly: ``d_x = d_y = 1`` and Ψ0 held at its start value during the fit; afterwards
:func:`normalise_gauge` moves along symmetry 1+2 so that ``max k_x = 1``, which makes Ψ0 the
peak longitudinal adhesion coefficient (the paper's meaning of Ψ0). The curves are unchanged
by construction.

Parameters are named by their short keys (``cx``, ``psi0``, ``f0``) or, the same, by their
vehicle-file keys (``creep.cx``, ``creep.psi0``, ``flange.f0``; :data:`FILE_KEYS`,
:func:`fit_key`), as everywhere in wheelrail (:mod:`wheelrail.dynamics.parameters`).

Free parameters are optimised in unconstrained coordinates (:class:`ParameterSpace`): log
for positive ones, logit for bounded ones (``0 < f0 < 1``, ``0 < Ψ0 < 1``,
``0.05 < g < 5``), and reported in physical ones.

Optimisers (:func:`fit`): ``"lm"`` — optimistix's Levenberg–Marquardt, stepped one iteration
at a time so that a progress bar, a log and early stopping are possible; ``"adam"`` — optax
Adam with an exponentially decaying learning rate; ``"lbfgs"`` — optax L-BFGS with its
zoom line search. Every fit returns its best point even when it did not converge.

Identifiability (:func:`identifiability`): the Jacobian of the residuals with respect to the
log of the free parameters at the optimum, its singular values, the Gauss–Newton covariance
``σ² (JᵀJ)⁺`` with ``σ² = Σr²/(m − p)``, correlations, 95 % intervals, and each singular
direction labelled ``identifiable`` (standard deviation of the log-combination below
``id_tol``), ``poorly determined`` or ``unidentifiable`` (singular value below ``1e-8·s_max``).
:func:`gauge_check` verifies on the full 14-parameter Jacobian that the known symmetries are
null directions.
"""

from __future__ import annotations

import difflib
import math
import time
from dataclasses import dataclass, field
from typing import Callable, NamedTuple

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ..contact.creep import TkachenkoLaw

__all__ = [
    "TKACHENKO_KEYS",
    "ALL_KEYS",
    "FILE_KEYS",
    "fit_key",
    "BOUNDS",
    "GAUGE_FIXED",
    "GAUGE_DIRECTIONS",
    "ParameterSpace",
    "QuasiStaticData",
    "DynamicData",
    "quasi_static_data",
    "dynamic_data",
    "quasi_static_residuals",
    "dynamic_residuals",
    "apply_parameters",
    "model_parameters",
    "normalise_gauge",
    "FitResult",
    "fit",
    "identifiability",
    "gauge_check",
    "combination_label",
]

TKACHENKO_KEYS = ("psi0", "ax", "bx", "cx", "dx", "ex", "gx", "ay", "by", "cy", "dy", "ey", "gy")
ALL_KEYS = TKACHENKO_KEYS + ("f0",)

#: The vehicle-file key of every identification parameter (its name in sweeps and
#: sensitivities): ``cx`` is ``creep.cx``, ``f0`` is ``flange.f0``.
FILE_KEYS = {**{k: f"creep.{k}" for k in TKACHENKO_KEYS}, "f0": "flange.f0"}
_SHORT = {v: k for k, v in FILE_KEYS.items()}


def fit_key(name: str) -> str:
    """The short key (``cx``) of an identification parameter named by it or by its
    vehicle-file key (``creep.cx``); a ``ValueError`` with the closest names otherwise."""
    if name in ALL_KEYS:
        return name
    if name in _SHORT:
        return _SHORT[name]
    close = difflib.get_close_matches(str(name), [*ALL_KEYS, *FILE_KEYS.values()], n=3)
    hint = f"; did you mean {', '.join(close)}?" if close else ""
    raise ValueError(f"unknown parameter '{name}'{hint} (known: {', '.join(ALL_KEYS)}, or "
                     f"their vehicle-file keys creep.psi0 ... creep.gy, flange.f0)")

#: Bounds of the bounded parameters (others are positive, log-transformed).
BOUNDS = {"psi0": (0.0, 1.0), "f0": (0.0, 1.0), "gx": (0.05, 5.0), "gy": (0.05, 5.0)}

#: Parameters held fixed to fix the gauge (Ψ0 is also held, at its start value, then
#: renormalised by :func:`normalise_gauge`).
GAUGE_FIXED = ("dx", "dy", "psi0")

#: LM stops as converged when the loss has fallen by less than this (relative) over 20
#: iterations (e.g. while a coefficient creeps towards its bound 0 without changing the fit).
STALL_RTOL = 1e-6


def _dir(**comp):
    return {k: float(v) for k, v in comp.items()}


#: Exact symmetries of eqs. (1)–(3) as directions in log-parameter space.
GAUGE_DIRECTIONS = {
    "scale a_x, b_x, c_x, d_x together": _dir(ax=1, bx=1, cx=1, dx=1),
    "scale a_y, b_y, c_y, d_y together": _dir(ay=1, by=1, cy=1, dy=1),
    "Ψ0·d_x and Ψ0·d_y (only the products act)": _dir(psi0=1, dx=-1, dy=-1),
}


# ---------------------------------------------------------------------------------------------
# Parameter space
# ---------------------------------------------------------------------------------------------

def _to_z(name, p):
    p = jnp.asarray(p, dtype=float)
    if name in BOUNDS:
        lo, hi = BOUNDS[name]
        u = (p - lo) / (hi - lo)
        return jnp.log(u) - jnp.log1p(-u)
    return jnp.log(p)


def _from_z(name, z):
    if name in BOUNDS:
        lo, hi = BOUNDS[name]
        return lo + (hi - lo) * jax.nn.sigmoid(z)
    return jnp.exp(z)


@dataclass(frozen=True)
class ParameterSpace:
    """Free parameters (in this order) in unconstrained coordinates, the rest fixed.

    ``to_physical(z)`` returns every parameter (free and fixed) as a dict of scalars;
    ``to_z(values)`` maps physical values of the free parameters to z."""

    free: tuple[str, ...]
    fixed: dict = field(default_factory=dict)

    def __post_init__(self):
        # vehicle-file keys (creep.cx, flange.f0) are stored by their short keys
        object.__setattr__(self, "free", tuple(fit_key(n) for n in self.free))
        object.__setattr__(self, "fixed", {fit_key(n): v for n, v in self.fixed.items()})
        both = set(self.free) & set(self.fixed)
        if both:
            raise ValueError(f"parameter(s) both free and fixed: {', '.join(sorted(both))}")
        if not self.free:
            raise ValueError("no free parameters")

    def to_z(self, values: dict) -> jnp.ndarray:
        return jnp.stack([_to_z(n, values[n]) for n in self.free])

    def to_physical(self, z) -> dict:
        out = {k: jnp.asarray(v, dtype=float) for k, v in self.fixed.items()}
        for i, n in enumerate(self.free):
            out[n] = _from_z(n, z[i])
        return out


def default_space(start: dict, dynamic: bool, free=None) -> ParameterSpace:
    """The default free set: every Tkachenko coefficient but the gauge (and f0 for dynamic
    fits, where the flange acts); everything else fixed at ``start``."""
    if free is None:
        free = [k for k in TKACHENKO_KEYS if k not in GAUGE_FIXED]
        if dynamic:
            free.append("f0")
    free = [fit_key(k) for k in free]
    keys = ALL_KEYS if "f0" in start else TKACHENKO_KEYS
    fixed = {k: float(start[k]) for k in keys if k not in free}
    return ParameterSpace(tuple(free), fixed)


# ---------------------------------------------------------------------------------------------
# Models and parameters
# ---------------------------------------------------------------------------------------------

def law_from(values: dict) -> TkachenkoLaw:
    return TkachenkoLaw(**{k: jnp.asarray(values[k], dtype=float) for k in TKACHENKO_KEYS})


def model_parameters(model) -> dict:
    """The identifiable parameters (Tkachenko's and f0) of a vehicle model, as floats."""
    if not isinstance(model.creep, TkachenkoLaw):
        raise ValueError("the vehicle's creep law is not Tkachenko's; identification fits "
                         "Tkachenko's coefficients (set [creep] law = \"tkachenko\")")
    out = {k: float(getattr(model.creep, k)) for k in TKACHENKO_KEYS}
    out["f0"] = float(model.flange.f0)
    return out


def apply_parameters(model, values: dict):
    """Copy of ``model`` with the Tkachenko coefficients and f0 of ``values``."""
    model = eqx.tree_at(lambda m: m.creep, model, law_from(values))
    if "f0" in values:
        model = eqx.tree_at(lambda m: m.flange.f0, model, jnp.asarray(values["f0"], dtype=float))
    return model


def normalise_gauge(values: dict, eps_max: float = 0.5) -> dict:
    """Move along the exact symmetries so that ``d_x = d_y = 1`` and ``max k_x = 1`` over
    creepages 0…eps_max; then Ψ0 is the peak longitudinal adhesion. The products Ψ0·k_x and
    Ψ0·k_y are unchanged."""
    v = {k: float(x) for k, x in values.items()}
    for ax in "xy":  # symmetry 1: divide a, b, c, d by d
        d = v[f"d{ax}"]
        for p in "abcd":
            v[f"{p}{ax}"] /= d
    v["psi0"] *= 1.0  # d already 1: symmetry 2 not needed for that
    eps = np.concatenate([np.geomspace(1e-6, eps_max, 4000)])
    kmax = float(jnp.max(law_from(v).kx(jnp.asarray(eps))))
    v["psi0"] *= kmax
    for ax in "xy":
        for p in "abc":
            v[f"{p}{ax}"] *= kmax
    return v


# ---------------------------------------------------------------------------------------------
# Data as arrays
# ---------------------------------------------------------------------------------------------

class QuasiStaticData(NamedTuple):
    """Stacked adhesion-curve points: ``is_x`` (bool), creepage, adhesion, weight, and
    ``scale`` (the peak |adhesion| of each point's curve and direction)."""

    is_x: jnp.ndarray
    creepage: jnp.ndarray
    adhesion: jnp.ndarray
    weight: jnp.ndarray
    scale: jnp.ndarray


def quasi_static_data(curves) -> QuasiStaticData:
    """Stack :class:`wheelrail.io.curves.AdhesionCurve` objects (or objects with ``direction``,
    ``creepage``, ``adhesion``, ``weight`` arrays)."""
    parts = []
    for c in curves:
        d = np.asarray(c.direction)
        for ax in ("x", "y"):
            sel = d == ax
            if not np.any(sel):
                continue
            adh = np.asarray(c.adhesion, dtype=float)[sel]
            peak = float(np.max(np.abs(adh)))
            parts.append((np.full(sel.sum(), ax == "x"), np.asarray(c.creepage, float)[sel],
                          adh, np.asarray(c.weight, float)[sel], np.full(sel.sum(), peak)))
    if not parts:
        raise ValueError("no adhesion-curve points")
    cat = [np.concatenate([p[i] for p in parts]) for i in range(5)]
    return QuasiStaticData(*(jnp.asarray(a) for a in cat))


def quasi_static_residuals(values: dict, data: QuasiStaticData) -> jnp.ndarray:
    """``√w (Ψ0 k(ε) − adhesion)/peak`` at every point, eqs. (1)–(3)."""
    law = law_from(values)
    k = jnp.where(data.is_x, law.kx(data.creepage), law.ky(data.creepage))
    return jnp.sqrt(data.weight) * (law.psi0 * k - data.adhesion) / data.scale


class DynamicData(eqx.Module):
    """Time histories at ``n_speeds`` speeds, all on grids of the same length ``nt``
    (shorter ones padded with weight 0). ``target``/``weight`` have shape
    (n_speeds, n_signals, nt); ``scale`` (n_signals,) is each signal's RMS over all speeds."""

    speeds: jnp.ndarray
    ts: jnp.ndarray
    y0: jnp.ndarray
    target: jnp.ndarray
    weight: jnp.ndarray
    scale: jnp.ndarray
    signals: tuple = eqx.field(static=True)
    dt: float = eqx.field(static=True)
    max_steps: int = eqx.field(static=True)
    adjoint: str = eqx.field(static=True, default="forward")

    def with_adjoint(self, adjoint: str) -> "DynamicData":
        """The same data solved with ``adjoint`` = ``"forward"`` (``diffrax.ForwardMode``:
        jacfwd, LM, identifiability) or ``"reverse"`` (checkpointed: ``jax.grad``, L-BFGS)."""
        import dataclasses

        return dataclasses.replace(self, adjoint=adjoint)


def _signal_picker(model, name):
    """A function ``(yw, pw, con, ys) -> (nt,)`` that extracts a named results column."""
    parts = name.split(".")
    states = model.state_names()
    if name in states:
        i = states.index(name)
        return lambda yw, pw, con, ys: ys[:, i]
    if len(parts) == 2 and parts[0].startswith("ws") and parts[1] in ("y", "psi"):
        k = int(parts[0][2:]) - 1
        if 0 <= k < model.n_wheelsets:
            if parts[1] == "y":
                return lambda yw, pw, con, ys: yw[:, k]
            return lambda yw, pw, con, ys: pw[:, k]
    if len(parts) == 3 and parts[0].startswith("ws") and parts[1] in ("w1", "w2"):
        k, j = int(parts[0][2:]) - 1, int(parts[1][1]) - 1
        from ..contact.wheelset import CONTACT_FIELDS as CONTACT_COLUMNS

        if 0 <= k < model.n_wheelsets and parts[2] in CONTACT_COLUMNS:
            fld = parts[2]
            return lambda yw, pw, con, ys: getattr(con, fld)[:, k, j]
    raise ValueError(f"signal '{name}': not a results column of this vehicle "
                     "(e.g. ws1.y, ws1.psi, ws1.w2.N2, bogie1.y)")


def dynamic_data(model, histories, signals=None, dt=1e-3, init=None) -> DynamicData:
    """Arrays of a dynamic fit from :class:`wheelrail.io.curves.TimeHistory` objects.

    ``signals`` defaults to every signal present in all histories. Each history's initial
    state is ``init`` (dict of named states) or its ``meta["init"]`` (``"bogie1.y=0.008"``,
    comma-separated, SI). Grids must start at t = 0."""
    histories = list(histories)
    if not histories:
        raise ValueError("no time histories")
    if signals is None:
        signals = [s for s in histories[0].signals if all(s in h.signals for h in histories)]
    if not signals:
        raise ValueError("the time histories share no signal")
    for s in signals:
        _signal_picker(model, s)
        for h in histories:
            if s not in h.signals:
                raise ValueError(f"{h.source}: no signal '{s}'")
    nt = max(len(h.t) for h in histories)
    ns, nsig = len(histories), len(signals)
    ts = np.zeros((ns, nt))
    target = np.zeros((ns, nsig, nt))
    weight = np.zeros((ns, nsig, nt))
    y0s, t_end = [], 0.0
    for i, h in enumerate(histories):
        t = np.asarray(h.t, float)
        if abs(t[0]) > 1e-12:
            raise ValueError(f"{h.source}: the time grid must start at t = 0 (the initial state)")
        n = len(t)
        ts[i, :n] = t
        ts[i, n:] = t[-1] + (np.arange(1, nt - n + 1)) * (t[-1] - t[-2])
        t_end = max(t_end, ts[i, -1])
        mask = np.ones(n) if getattr(h, "mask", None) is None else np.asarray(h.mask, float)
        for j, s in enumerate(signals):
            target[i, j, :n] = np.asarray(h.signals[s], float)
            w = (h.weights or {}).get(s) if getattr(h, "weights", None) else None
            weight[i, j, :n] = mask * (1.0 if w is None else np.asarray(w, float))
        y0s.append(np.asarray(model.initial_state(float(h.speed), **_init_of(h, init, model))))
    sel = weight > 0
    scale = np.array([np.sqrt(np.mean(target[:, j][sel[:, j]] ** 2)) for j in range(nsig)])
    if np.any(~np.isfinite(scale)) or np.any(scale <= 0):
        bad = [signals[j] for j in range(nsig) if not (scale[j] > 0)]
        raise ValueError(f"signal(s) {', '.join(bad)}: identically zero, nothing to fit")
    return DynamicData(
        speeds=jnp.asarray([float(h.speed) for h in histories]), ts=jnp.asarray(ts),
        y0=jnp.asarray(np.stack(y0s)), target=jnp.asarray(target), weight=jnp.asarray(weight),
        scale=jnp.asarray(scale), signals=tuple(signals), dt=float(dt),
        max_steps=int(math.ceil(t_end / dt)) + 16,
    )


def _init_of(h, init, model):
    if init is not None:
        return dict(init)
    text = (getattr(h, "meta", None) or {}).get("init", "")
    out = {}
    for item in filter(None, (p.strip() for p in str(text).split(","))):
        if "=" not in item:
            raise ValueError(f"{h.source}: init '{item}': expected NAME=VALUE")
        k, v = item.split("=", 1)
        out[k.strip()] = float(v)
    names = model.state_names()
    for k in out:
        if k not in names:
            raise ValueError(f"{h.source}: init '{k}': unknown state (known: {', '.join(names)})")
    return out


def simulate_signals(model, data: DynamicData):
    """Model signals ``(n_speeds, n_signals, nt)`` and a success flag per speed (diffrax
    result 0 and every value finite)."""
    from ..dynamics.simulation import postprocess, solve

    pickers = [_signal_picker(model, s) for s in data.signals]

    def one(speed, y0, ts):
        raw = solve(model, speed, y0, ts, solver="tsit5", fixed_dt=data.dt,
                    adjoint=data.adjoint, max_steps=data.max_steps)
        ok = (raw.result == 0) & jnp.all(jnp.isfinite(raw.ys))
        ys = jnp.where(ok, raw.ys, y0[None, :])  # double-where: no NaN from a failed solve
        yw, pw, _, _, con = postprocess(model, speed, ys)
        return jnp.stack([p(yw, pw, con, ys) for p in pickers]), ok

    return jax.vmap(one)(data.speeds, data.y0, data.ts)


def dynamic_residuals(values: dict, model, data: DynamicData, with_ok=False):
    """``√w (model − data)/RMS`` of every signal sample at every speed; a failed solve's
    residuals are masked to zero (reported through ``with_ok``)."""
    sim, ok = simulate_signals(apply_parameters(model, values), data)
    r = jnp.sqrt(data.weight) * (sim - data.target) / data.scale[None, :, None]
    r = jnp.where(ok[:, None, None], r, 0.0).ravel()
    return (r, ok) if with_ok else r


# ---------------------------------------------------------------------------------------------
# Fitting
# ---------------------------------------------------------------------------------------------

@dataclass
class FitResult:
    """Outcome of :func:`fit`: best parameters (physical, every parameter), loss ½Σr², the
    number of iterations, whether it converged (and why not), wall time [s], and the log
    (one dict per logged iteration: ``iter``, ``loss`` and the free parameters)."""

    values: dict
    z: np.ndarray
    loss: float
    n_iter: int
    converged: bool
    message: str
    wall_s: float
    log: list
    method: str
    space: ParameterSpace


def _progress(total, desc, show):
    from tqdm.auto import tqdm

    return tqdm(total=total, desc=desc, disable=not show, leave=False, dynamic_ncols=True,
                mininterval=0.5)


def fit(
    residual_fn: Callable[[dict], jnp.ndarray],
    space: ParameterSpace,
    start: dict,
    method: str = "lm",
    max_steps: int = 200,
    rtol: float = 1e-8,
    atol: float = 1e-10,
    learning_rate: float = 0.05,
    patience: int = 50,
    progress: bool = True,
    grad: str = "reverse",
    stall_rtol: float = STALL_RTOL,
) -> FitResult:
    """Minimise ½Σr² of ``residual_fn(values)`` over the free parameters of ``space``.

    ``method``: ``"lm"`` (optimistix Levenberg–Marquardt, Jacobian by forward mode),
    ``"adam"`` (optax Adam, learning rate ``learning_rate`` decaying ×0.1 over ``max_steps``),
    ``"lbfgs"`` (optax L-BFGS with zoom line search). Convergence: LM — optimistix's Cauchy
    test with ``rtol``/``atol``, or the loss falling by less than ``stall_rtol`` over 20
    accepted steps (e.g. while a coefficient drifts towards its bound 0); Adam — the same over
    ``patience`` iterations; L-BFGS — over 2 iterations. A non-finite loss or exhausting
    ``max_steps`` returns the best point with ``converged=False``. ``grad``: how Adam gets
    its gradient, ``"reverse"`` (``jax.grad``) or ``"forward"`` (``jax.jacfwd``, needed when the
    residuals come from ``diffrax.ForwardMode`` solves; cheap for a few parameters)."""
    z0 = space.to_z(start)
    res_z = lambda z: residual_fn(space.to_physical(z))  # noqa: E731
    t0 = time.perf_counter()
    if method == "lm":
        out = _fit_lm(residual_fn, space, z0, max_steps, rtol, atol, min(patience, 20),
                      progress, stall_rtol)
    elif method in ("adam", "lbfgs"):
        out = _fit_optax(res_z, z0, space.free, method, max_steps, rtol, learning_rate,
                         patience, progress, grad)
    else:
        raise ValueError(f"unknown method '{method}' (adam, lbfgs, lm)")
    z, loss, n_iter, converged, message, log = out
    values = {k: float(v) for k, v in space.to_physical(jnp.asarray(z)).items()}
    for entry in log:
        entry.update({n: float(_from_z(n, entry.pop(f"z.{n}"))) for n in space.free})
    return FitResult(values=values, z=np.asarray(z), loss=float(loss), n_iter=n_iter,
                     converged=converged, message=message, wall_s=time.perf_counter() - t0,
                     log=log, method=method, space=space)


def _log_entry(it, loss, z, names):
    d = {"iter": int(it), "loss": float(loss)}
    d.update({f"z.{n}": float(z[i]) for i, n in enumerate(names)})
    return d


class _ZResidual(eqx.Module):
    """``fn(z, args) = (residual_fn(physical(z)), None)``, the optimistix form. The residual
    function and the free names are static, the fixed values are arrays: a second fit with
    the same residual function and free set reuses the compiled step (:func:`_lm_step`)."""

    residual_fn: Callable = eqx.field(static=True)
    free: tuple = eqx.field(static=True)
    fixed: dict

    def __call__(self, z, args=None):
        out = dict(self.fixed)
        for i, n in enumerate(self.free):
            out[n] = _from_z(n, z[i])
        return self.residual_fn(out), None


@eqx.filter_jit
def _lm_init(solver, fn, z0, opts, tags):
    # jitted so that the closures optimistix keeps in its state (its Jacobian operator) are
    # the cached ones of the first trace: a later fit then hits _lm_step's compilation cache
    f_struct, aux_struct = jax.eval_shape(fn, z0, None)
    return solver.init(fn, z0, None, opts, f_struct, aux_struct, tags)


@eqx.filter_jit
def _lm_step(solver, fn, z, state, opts, tags):
    z, state, _ = solver.step(fn, z, None, opts, state, tags)
    done, result = solver.terminate(fn, z, None, opts, state, tags)
    loss = 0.5 * jnp.sum(state.f_info.residual ** 2)
    return z, state, done, result, loss


def _fit_lm(residual_fn, space, z0, max_steps, rtol, atol, patience, progress, stall_rtol):
    import optimistix as optx

    names = space.free
    solver = optx.LevenbergMarquardt(rtol=rtol, atol=atol)
    fn = _ZResidual(residual_fn, tuple(space.free),
                    {k: jnp.asarray(v, dtype=float) for k, v in space.fixed.items()})
    res_z = lambda z: fn(z)[0]  # noqa: E731
    opts = {"jac": "fwd"}
    tags = frozenset()
    state = _lm_init(solver, fn, z0, opts, tags)
    step = lambda z, state: _lm_step(solver, fn, z, state, opts, tags)  # noqa: E731

    z, log, hist, n_acc_prev = z0, [], [], 0
    best = (np.inf, np.asarray(z0))
    converged, message, n = False, f"not converged in {max_steps} iterations", 0
    with _progress(max_steps, "Levenberg-Marquardt", progress) as bar:
        for n in range(1, max_steps + 1):
            z, state, done, result, loss = step(z, state)
            loss = float(loss)
            if n > 1 and np.isfinite(loss) and loss <= best[0]:
                best = (loss, np.asarray(z))
            if n > 1:
                log.append(_log_entry(n - 1, loss, np.asarray(z), names))
                bar.set_postfix(loss=f"{loss:.4g}", refresh=False)
            bar.update(1)
            if bool(done):
                ok = result == optx.RESULTS.successful
                converged = bool(ok)
                message = "converged" if converged else f"stopped: {result}"
                break
            n_acc = int(state.num_accepted_steps)
            if n_acc > n_acc_prev:  # stall test on accepted steps only (rejections keep the loss)
                hist.append(loss)
                n_acc_prev = n_acc
                if len(hist) > patience and np.isfinite(loss):
                    old = hist[-patience - 1]
                    if old - loss <= stall_rtol * max(abs(old), 1e-300):
                        converged = True
                        message = (f"converged (loss changed by less than {stall_rtol:g} "
                                   f"relative over {patience} accepted steps)")
                        break
            if n > 1 and not np.isfinite(loss):
                message = "stopped: non-finite loss"
                break
    if not np.isfinite(best[0]):
        r = np.asarray(res_z(jnp.asarray(z0)))
        best = (0.5 * float(np.sum(r * r)), np.asarray(z0))
    return best[1], best[0], n, converged, message, log


def _fit_optax(res_z, z0, names, method, max_steps, rtol, lr, patience, progress, grad):
    import optax

    loss_fn = lambda z: 0.5 * jnp.sum(res_z(z) ** 2)  # noqa: E731
    if method == "adam":
        sched = optax.exponential_decay(lr, transition_steps=max(max_steps, 1), decay_rate=0.1)
        opt = optax.adam(sched)
    else:
        opt = optax.lbfgs()
    if method == "lbfgs":
        vg = optax.value_and_grad_from_state(loss_fn)
    elif grad == "forward":
        vg = lambda z: (loss_fn(z), jax.jacfwd(loss_fn)(z))  # noqa: E731
    else:
        vg = jax.value_and_grad(loss_fn)

    @jax.jit
    def step(z, st):
        if method == "lbfgs":
            loss, g = vg(z, state=st)
            upd, st = opt.update(g, st, z, value=loss, grad=g, value_fn=loss_fn)
        else:
            loss, g = vg(z)
            upd, st = opt.update(g, st, z)
        return optax.apply_updates(z, upd), st, loss, jnp.linalg.norm(g)

    st = opt.init(z0)
    z, log = z0, []
    best = (np.inf, np.asarray(z0))
    window: list[float] = []
    converged, message, n = False, f"not converged in {max_steps} iterations", 0
    title = "Adam" if method == "adam" else "L-BFGS"
    with _progress(max_steps, title, progress) as bar:
        for n in range(1, max_steps + 1):
            z_prev = z
            z, st, loss, gnorm = step(z, st)
            loss = float(loss)
            if not np.isfinite(loss):
                message = "stopped: non-finite loss"
                break
            if loss < best[0]:
                best = (loss, np.asarray(z_prev))
            log.append(_log_entry(n - 1, loss, np.asarray(z_prev), names))
            bar.set_postfix(loss=f"{loss:.4g}", refresh=False)
            bar.update(1)
            window.append(loss)
            span = patience if method == "adam" else 2
            if len(window) > span:
                old = window[-span - 1]
                if abs(old - loss) <= rtol * max(abs(old), 1e-300) or float(gnorm) < 1e-14:
                    converged, message = True, "converged"
                    break
    return best[1], best[0], n, converged, message, log


# ---------------------------------------------------------------------------------------------
# Identifiability
# ---------------------------------------------------------------------------------------------

def log_jacobian(residual_fn, values: dict, names, with_residuals: bool = False):
    """Jacobian of the residuals with respect to ``log p`` of the named parameters
    (forward mode), at ``values``; with ``with_residuals`` also the residuals themselves
    (from the same compiled program)."""
    names = tuple(names)
    base = {k: jnp.asarray(v, dtype=float) for k, v in values.items()}

    def f(lp):
        v = dict(base)
        for i, n in enumerate(names):
            v[n] = jnp.exp(lp[i])
        r = residual_fn(v)
        return r, r

    lp0 = jnp.log(jnp.asarray([float(values[n]) for n in names]))
    jac, r = jax.jit(jax.jacfwd(f, has_aux=True))(lp0)
    return (np.asarray(jac), np.asarray(r)) if with_residuals else np.asarray(jac)


def _columns(jac, names, want) -> np.ndarray:
    names = list(names)
    return jac[:, [names.index(n) for n in want]]


def combination_label(vec: dict, tol=0.05) -> str:
    """A log-direction as a product of powers, largest components first: ``cx^0.71·ex^0.70``."""
    items = sorted(((n, c) for n, c in vec.items() if abs(c) >= tol), key=lambda t: -abs(t[1]))
    if not items:
        return "(none)"
    return "·".join(f"{n}^{c:+.2f}" for n, c in items)


def identifiability(residual_fn, values: dict, names, id_tol: float = 0.02,
                    null_tol: float = 1e-8, residuals=None, jacobian=None) -> dict:
    """Singular values, correlations, 95 % intervals and labelled singular directions of the
    fit at ``values`` (see module docstring). ``names`` are the free parameters.
    ``jacobian=(jac, jac_names)`` and ``residuals`` reuse a :func:`log_jacobian` over a
    superset of ``names`` (one compilation for this and :func:`gauge_check`)."""
    names = tuple(names)
    if jacobian is None:
        jac, r = log_jacobian(residual_fn, values, names, with_residuals=True)
    else:
        jac = _columns(jacobian[0], jacobian[1], names)
        r = None
    if residuals is not None:
        r = np.asarray(residuals)
    elif r is None:
        r = np.asarray(jax.jit(residual_fn)({k: jnp.asarray(v) for k, v in values.items()}))
    m, p = jac.shape
    u, s, vt = np.linalg.svd(jac, full_matrices=False)
    smax = float(s[0]) if s.size else 0.0
    dof = max(m - p, 1)
    sigma2 = float(np.sum(r * r)) / dof
    keep = s > null_tol * smax
    inv_s2 = np.where(keep, 1.0 / np.where(keep, s, 1.0) ** 2, 0.0)
    cov = (vt.T * inv_s2) @ vt * sigma2
    std = np.sqrt(np.maximum(np.diag(cov), 0.0))
    # a parameter touched by an unidentifiable direction has an unbounded interval
    null_vec = vt[~keep]
    unbounded = np.any(np.abs(null_vec) > 1e-3, axis=0) if null_vec.size else np.zeros(p, bool)
    std = np.where(unbounded, np.inf, std)
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov / np.outer(np.sqrt(np.diag(cov)), np.sqrt(np.diag(cov)))
    params = {}
    for i, n in enumerate(names):
        val = float(values[n])
        half = 1.96 * float(std[i])
        bounded = half < 700.0  # exp overflows beyond: the interval is unbounded in practice
        params[n] = {"value": val, "std_log": float(std[i]),
                     "ci95": [val * math.exp(-half) if bounded else 0.0,
                              val * math.exp(half) if bounded else math.inf]}
    directions = []
    for i in range(p):
        vec = {n: float(vt[i, j]) for j, n in enumerate(names)}
        if not keep[i]:
            label, sd = "unidentifiable", math.inf
        else:
            sd = math.sqrt(sigma2) / float(s[i])
            label = "identifiable" if sd < id_tol else "poorly determined"
        directions.append({"singular_value": float(s[i]), "std_log": sd, "label": label,
                           "combination": combination_label(vec), "vector": vec})
    return {
        "n_residuals": int(m), "n_parameters": int(p), "sigma": math.sqrt(sigma2),
        "singular_values": [float(x) for x in s],
        "condition_number": float(smax / s[-1]) if s.size and s[-1] > 0 else math.inf,
        "parameters": params, "names": list(names),
        "correlation": [[float(c) for c in row] for row in np.nan_to_num(corr)],
        "directions": directions,
        "identifiable": [d["combination"] for d in directions if d["label"] == "identifiable"],
        "not_determined": [d["combination"] for d in directions if d["label"] != "identifiable"],
    }


def gauge_check(residual_fn, values: dict, keys=TKACHENKO_KEYS, jacobian=None) -> dict:
    """For each known exact symmetry, ``‖J v‖/(‖J‖₂‖v‖)`` on the Jacobian over all ``keys``
    (≈ 1e-15 confirms a null direction), and the number of numerically null singular values.
    ``jacobian=(jac, jac_names)``: columns of a :func:`log_jacobian` over a superset."""
    keys = tuple(k for k in keys if k in values)
    jac = (log_jacobian(residual_fn, values, keys) if jacobian is None
           else _columns(jacobian[0], jacobian[1], keys))
    s = np.linalg.svd(jac, compute_uv=False)
    norm = float(s[0])
    out = {}
    for label, comp in GAUGE_DIRECTIONS.items():
        v = np.array([comp.get(k, 0.0) for k in keys])
        out[label] = float(np.linalg.norm(jac @ v) / (norm * np.linalg.norm(v)))
    return {"symmetries": out, "singular_values": [float(x) for x in s],
            "n_null": int(np.sum(s < 1e-8 * norm))}
