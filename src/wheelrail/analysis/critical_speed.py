r"""Nonlinear critical speed from simulated limit cycles, and stability maps.

Method (the usual one for railway vehicles with flange contact)
---------------------------------------------------------------
The vehicle is started at every speed of a sweep ``v_max → v_min`` (``n_speeds`` speeds,
decreasing) from the same **large perturbation**: the leading bogie and its wheelsets (a lone
wheelset: itself) displaced laterally by ``kick``, by default the flange clearance + 1 mm, so
the run starts in flange contact. The runs are one ``jax.vmap`` over the speeds (Tsit5, adaptive
by default, or constant steps ``fixed_dt``). Per speed the **limit-cycle amplitude** is
``max |ws1.y|`` over the last window ``[t_end − window, t_end]``; the envelope of the window
before it, ``[t_end − 2·window, t_end − window]``, tells whether the motion still decays. A
limit cycle **persists** at a speed when::

    A_last > amplitude_threshold   and   A_last ≥ (1 − decay_tol)·A_prev

The **nonlinear critical speed** is the lowest speed at which a limit cycle persists: the
lowest persistent speed of the sweep and the sweep speed below it bracket it, and bisection
(each step one more run from the same perturbation) shrinks the bracket to ``tol`` [m/s];
the reported speed is the bracket's upper end (the lowest speed *seen* hunting). The
persistent speed ranges of the sweep are reported too (``windows``): a vehicle may hunt in
more than one speed range (the 2TE116 with new wheels has a low-frequency body instability
between ~16 and ~29 m/s and its bogie hunting above ~45 m/s).

Beside it comes the **linear critical speed** of :func:`wheelrail.dynamics.stability.critical_speed`
(first crossing of the least-damped oscillatory eigenvalue at the centred equilibrium). A
nonlinear critical speed below the linear one means a subcritical Hopf bifurcation: large
perturbations (flange contact) keep hunting at speeds where small ones die out.

Limitations (stated, not hidden): the classification of a run is by its last two windows, so a
transient that decays more slowly than ``decay_tol`` per window (close to a linear critical
speed, or lingering near the fold of the limit-cycle branch) counts as persistent, and a
limit cycle that needs longer than ``t_end − 2·window`` to build up from the kick counts as
absent. Lengthen ``t_end`` / ``window`` when the bracket matters at that level. The result
says whether the two runs of the final bracket had settled (``bracket_resolved``: the limit
cycle's envelope constant to :data:`SETTLE_TOL`, the decaying run below the threshold); an
unresolved bracket is reported as such, never as a precision. The continuation method
(:mod:`wheelrail.analysis.continuation`) has no such limit.

Stability map: :func:`stability_map` over a (speed, conicity) grid gives the largest real
part of the oscillatory eigenvalues (linear) and the linear critical speed per conicity
(bisection) and, optionally, the limit-cycle amplitude of every grid point (one vmapped batch
over all (speed, conicity) pairs) with the nonlinear critical speed per conicity (all
conicities bisected together, one batch per step).

Figures: :mod:`wheelrail.plotting.critical_speed`; the job writing both:
:func:`wheelrail.jobs.critical_speed.run_critical_speed` (``wheelrail critical-speed``).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .._util.errors import SolveError
from ..contact.geometry import ConicalWheel
from ..dynamics.initial import lateral_kick
from ..dynamics.vehicle import VehicleModel

__all__ = [
    "NonlinearCriticalSpeed",
    "StabilityMap",
    "amplitude_sweep",
    "default_kick",
    "nonlinear_critical_speed",
    "stability_map",
]


def default_kick(model: VehicleModel) -> float:
    """The geometry's flange clearance + 1 mm (a start in flange contact; for profile geometry
    the flange-contact onset at its wear); 11 mm if it is not finite."""
    val = np.asarray(model.geometry.flange_clearance, dtype=float)
    if val.size and np.all(np.isfinite(val)):
        return float(np.max(val)) + 1e-3
    return 0.011


@dataclass(frozen=True)
class _Settings:
    t_end: float
    window: float
    kick: float
    amplitude_threshold: float
    decay_tol: float
    fixed_dt: float | None
    n_save: int
    rtol: float
    atol: float
    max_steps: int
    signal: str
    mode: str = "any"


def _check(v_min, v_max, n_speeds, t_end, window, amplitude_threshold, decay_tol, tol=None):
    for name, val in (("v_min", v_min), ("v_max", v_max), ("t_end", t_end),
                      ("amplitude_threshold", amplitude_threshold)):
        if not (isinstance(val, (int, float)) and math.isfinite(val) and val > 0):
            raise ValueError(f"{name}: must be a finite number > 0 (got {val!r})")
    if v_min >= v_max:
        raise ValueError(f"v_min, v_max: need v_min < v_max (got {v_min:g} >= {v_max:g} m/s)")
    if not isinstance(n_speeds, (int, np.integer)) or n_speeds < 2:
        raise ValueError(f"n_speeds: need at least 2 speeds (got {n_speeds!r})")
    if not (isinstance(window, (int, float)) and window > 0 and 2 * window < t_end):
        raise ValueError(f"window: need 0 < 2 window < t_end (got window {window!r} s, "
                         f"t_end {t_end:g} s)")
    if not 0 <= decay_tol < 1:
        raise ValueError(f"decay_tol: must lie in [0, 1) (got {decay_tol!r})")
    if tol is not None and not (isinstance(tol, (int, float)) and tol > 0):
        raise ValueError(f"tol: must be > 0 m/s (got {tol!r})")


def _sweep_fn(model: VehicleModel, st: _Settings, per_conicity: bool = False):
    """A jitted function speeds (n,) → (A_prev, A_last, result, steps, trace, frequency,
    carbody ratio) per speed; with ``per_conicity`` it takes (speeds, conicities), one
    conicity per run (conical geometry), so a whole (speed, conicity) grid is one batch."""
    from ..dynamics.simulation import solve

    names = model.state_names()
    if st.signal not in names:
        raise ValueError(f"signal: unknown state '{st.signal}'")
    iy = names.index(st.signal)
    from ..dynamics.stability import gear_lateral_indices

    has_cb = "carbody.y" in names
    icy = names.index("carbody.y") if has_cb else 0
    icp = names.index("carbody.psi") if has_cb else 0
    gear = np.asarray(gear_lateral_indices(model), dtype=int)
    xs = np.atleast_1d(np.asarray(model.bogies.x, dtype=float)) if has_cb else np.zeros(1)
    ts = np.linspace(0.0, st.t_end, st.n_save)
    w_prev = np.nonzero((ts >= st.t_end - 2 * st.window) & (ts < st.t_end - st.window))[0]
    w_last = np.nonzero(ts >= st.t_end - st.window)[0]
    init = lateral_kick(model, st.kick)
    decim = max(1, st.n_save // 2000)

    def one(v, c=None):
        m = model if c is None else _with_conicity(model, c)
        y0 = m.initial_state(v, **init)
        raw = solve(m, v, y0, ts, solver="tsit5", rtol=st.rtol, atol=st.atol,
                    max_steps=st.max_steps, fixed_dt=st.fixed_dt)
        y = raw.ys[:, iy]
        a_prev = jnp.max(jnp.abs(y[w_prev]))
        a_last = jnp.max(jnp.abs(y[w_last]))
        # dominant frequency of the last window (zero crossings about its mean) and the
        # carbody's part in the motion (lateral amplitude at the pivots / ws1.y amplitude)
        yw = y[w_last] - jnp.mean(y[w_last])
        flips = jnp.sum((yw[1:] > 0) != (yw[:-1] > 0))
        freq = flips / (2.0 * (ts[w_last[-1]] - ts[w_last[0]]))
        last = raw.ys[w_last]
        if has_cb:  # half peak-to-peak amplitudes over the last window
            half = lambda x: 0.5 * (jnp.max(x, axis=0) - jnp.min(x, axis=0))  # noqa: E731
            pivot = jnp.max(jnp.stack([half(last[:, icy] + x * last[:, icp]) for x in xs]))
            ratio = pivot / jnp.maximum(jnp.max(half(last[:, gear])), 1e-300)
        else:
            ratio = jnp.zeros(())
        return a_prev, a_last, raw.result, raw.num_steps, y[::decim], freq, ratio

    if per_conicity:
        return jax.jit(jax.vmap(one)), ts[::decim]
    return jax.jit(jax.vmap(lambda v: one(v))), ts[::decim]


def _persistent(a_prev, a_last, st: _Settings, ratio=None):
    """A limit cycle persists (module docstring); with ``mode="bogie"`` it must also be the
    running gear's: carbody ratio below :data:`wheelrail.dynamics.stability.BOGIE_MODE_RATIO`."""
    from ..dynamics.stability import BOGIE_MODE_RATIO

    a_prev, a_last = np.asarray(a_prev), np.asarray(a_last)
    out = (a_last > st.amplitude_threshold) & (a_last >= (1.0 - st.decay_tol) * a_prev)
    if st.mode == "bogie" and ratio is not None:
        out = out & (np.asarray(ratio) < BOGIE_MODE_RATIO)
    return out


def _run_batch(fn, speeds, st, conicities=None):
    extra = () if conicities is None else (jnp.asarray(conicities, dtype=float),)
    a_prev, a_last, res, steps, trace, freq, ratio = jax.block_until_ready(
        fn(jnp.asarray(speeds, dtype=float), *extra))
    res = np.asarray(res)
    finite = np.isfinite(np.asarray(a_last)) & np.isfinite(np.asarray(a_prev))
    bad = np.nonzero((res != 0) | ~finite)[0]
    if bad.size:
        from ..dynamics.simulation import result_message

        i = int(bad[0])
        at = "" if conicities is None else f", conicity {float(conicities[i]):g}"
        why = result_message(int(res[i])) if res[i] != 0 else "non-finite amplitude"
        raise SolveError(f"the run at {float(speeds[i]):g} m/s{at} failed: {why}")
    return (np.asarray(a_prev), np.asarray(a_last), np.asarray(steps), np.asarray(trace),
            np.asarray(freq, dtype=float), np.asarray(ratio, dtype=float))


def _settings(model, t_end, window, kick, amplitude_threshold, decay_tol, fixed_dt, n_save,
              rtol, atol, max_steps, signal, mode="any"):
    from ..dynamics.stability import check_mode

    check_mode(mode)
    window = t_end / 6.0 if window is None else window
    kick = default_kick(model) if kick is None else kick
    if not (isinstance(kick, (int, float)) and math.isfinite(kick) and kick > 0):
        raise ValueError(f"kick: must be a finite displacement > 0 m (got {kick!r})")
    if fixed_dt is not None and not (0 < fixed_dt < t_end):
        raise ValueError(f"fixed_dt: must lie in (0, t_end) (got {fixed_dt!r})")
    if n_save is None:
        n_save = int(round(t_end / 0.005)) + 1  # 5 ms: ≥ 100 samples per hunting cycle
    if max_steps is None:
        max_steps = int(math.ceil(t_end / fixed_dt)) + 16 if fixed_dt else 400_000
    return _Settings(float(t_end), float(window), float(kick), float(amplitude_threshold),
                     float(decay_tol), fixed_dt, int(n_save), rtol, atol, int(max_steps), signal,
                     mode)


def amplitude_sweep(model: VehicleModel, speeds, *, t_end: float = 40.0,
                    window: float | None = None, kick: float | None = None,
                    amplitude_threshold: float = 1e-3, decay_tol: float = 0.02,
                    fixed_dt: float | None = None, n_save: int | None = None,
                    rtol: float = 1e-6, atol: float = 1e-8, max_steps: int | None = None,
                    signal: str = "ws1.y", mode: str = "any") -> dict:
    """Limit-cycle amplitude of ``signal`` at each of ``speeds`` (one vmapped batch of runs from
    the large perturbation ``kick``): ``speeds``, ``amplitude`` (last window), ``amplitude_prev``
    (the window before), ``persistent`` (see the module docstring), ``frequency`` [Hz] and
    ``carbody_ratio`` of the last window, ``steps``, ``t``/``traces`` (the signal,
    decimated)."""
    speeds = np.asarray(speeds, dtype=float).ravel()
    if speeds.size < 1 or not np.all(np.isfinite(speeds)) or np.any(speeds <= 0):
        raise ValueError("speeds: need finite speeds > 0")
    st = _settings(model, t_end, window, kick, amplitude_threshold, decay_tol, fixed_dt, n_save,
                   rtol, atol, max_steps, signal, mode)
    _check(1.0, 2.0, 2, st.t_end, st.window, st.amplitude_threshold, st.decay_tol)
    fn, t_dec = _sweep_fn(model, st)
    a_prev, a_last, steps, trace, freq, ratio = _run_batch(fn, speeds, st)
    return {"speeds": speeds, "amplitude": a_last, "amplitude_prev": a_prev,
            "persistent": _persistent(a_prev, a_last, st, ratio), "frequency": freq,
            "carbody_ratio": ratio, "steps": steps, "t": t_dec, "traces": trace}


@dataclass
class NonlinearCriticalSpeed:
    """Result of :func:`nonlinear_critical_speed` (SI units: m/s, m).

    ``speed``: nonlinear critical speed (upper end of the resolved bracket; nan if not found);
    ``bracket``: (highest speed without, lowest speed with a persistent limit cycle);
    ``speeds``/``amplitudes``/``amplitudes_prev``/``persistent``: the sweep (decreasing speed)
    and the bisection runs, sorted by decreasing speed, with ``stage`` "sweep"/"bisection";
    ``windows``: persistent speed ranges of the sweep as (lowest, highest) sweep speeds;
    ``linear_speed``/``linear_frequency``/``linear_bracket``: linear critical speed [m/s],
    hunting frequency [Hz] and its bracket; ``frequencies`` [Hz] and ``carbody_ratios`` of
    every run's last window (dominant frequency; the carbody's lateral amplitude at the pivots
    over ws1.y's: about 1 or more for a carbody mode, well below 1 for bogie hunting);
    ``mode``: "any" or "bogie" (only running-gear limit cycles and modes count);
    ``found``/``message``; ``settings``; ``wall_s``; ``bracket_resolved``: whether both runs
    of the final bracket have settled (:data:`SETTLE_TOL`; the message starts with
    "UNRESOLVED bracket" and says which run has not)."""

    speed: float
    bracket: tuple
    found: bool
    message: str
    speeds: np.ndarray
    amplitudes: np.ndarray
    amplitudes_prev: np.ndarray
    persistent: np.ndarray
    stage: list
    windows: list
    linear_speed: float
    linear_frequency: float
    linear_bracket: tuple
    frequencies: np.ndarray = field(default_factory=lambda: np.zeros(0))
    carbody_ratios: np.ndarray = field(default_factory=lambda: np.zeros(0))
    mode: str = "any"
    settings: dict = field(default_factory=dict)
    vehicle: str = ""
    wall_s: float = float("nan")
    bracket_resolved: bool = False

    def as_dict(self) -> dict:
        return {
            "vehicle": self.vehicle,
            "nonlinear_critical_speed_m_s": self.speed,
            "bracket_m_s": list(self.bracket),
            "bracket_resolved": bool(self.bracket_resolved),
            "mode": self.mode,
            "found": bool(self.found),
            "message": self.message,
            "linear_critical_speed_m_s": self.linear_speed,
            "linear_hunting_frequency_hz": self.linear_frequency,
            "linear_bracket_m_s": list(self.linear_bracket),
            "persistent_windows_m_s": [list(w) for w in self.windows],
            "branch": [{"speed_m_s": float(v), "amplitude_m": float(a), "amplitude_prev_m": float(p),
                        "persistent": bool(h), "stage": s, "frequency_hz": float(f),
                        "carbody_ratio": float(r)}
                       for v, a, p, h, s, f, r in zip(self.speeds, self.amplitudes,
                                                      self.amplitudes_prev, self.persistent,
                                                      self.stage, self.frequencies,
                                                      self.carbody_ratios)],
            "settings": self.settings,
            "wall_s": self.wall_s,
        }


#: A run has settled when its envelope changed by less than this fraction between the last two
#: windows (a limit cycle), or when it decayed below the amplitude threshold.
SETTLE_TOL = 0.005


def _unsettled(v, a_last, a_prev, persistent, st) -> str:
    """Why the run at speed v has not settled ('' when it has): a persistent run whose
    envelope still grows by more than :data:`SETTLE_TOL`, or a decaying one still above the
    amplitude threshold."""
    if persistent:
        if abs(a_last - a_prev) > SETTLE_TOL * a_last:
            return (f"the run at {v:.3f} m/s counted as a limit cycle still changes "
                    f"({a_prev * 1e3:.3f} -> {a_last * 1e3:.3f} mm)")
        return ""
    if a_last > st.amplitude_threshold:
        return (f"the run at {v:.3f} m/s counted as decaying is still at "
                f"{a_last * 1e3:.3f} mm (from {a_prev * 1e3:.3f} mm)")
    return ""


def _windows(speeds_dec, persistent):
    """Persistent ranges (lowest, highest) of a decreasing sweep."""
    out, hi, lo = [], None, None
    for v, p in zip(speeds_dec, persistent):
        if p:
            hi = v if hi is None else hi
            lo = v
        elif hi is not None:
            out.append((float(lo), float(hi)))
            hi = lo = None
    if hi is not None:
        out.append((float(lo), float(hi)))
    return out


def nonlinear_critical_speed(model: VehicleModel, v_max: float = 50.0, v_min: float = 10.0,
                             n_speeds: int = 21, t_end: float = 40.0, kick: float | None = None,
                             settle: float | None = None, amplitude_threshold: float = 1e-3, *,
                             window: float | None = None, decay_tol: float = 0.02,
                             tol: float = 0.1, fixed_dt: float | None = None,
                             n_save: int | None = None, rtol: float = 1e-6, atol: float = 1e-8,
                             max_steps: int | None = None, signal: str = "ws1.y",
                             linear: bool = True, max_bisections: int = 40,
                             mode: str = "any", progress=None) -> NonlinearCriticalSpeed:
    """Nonlinear critical speed by the decreasing-speed sweep from a large perturbation, refined
    by bisection to ``tol`` [m/s] (see the module docstring). ``settle`` [s]: the measured
    part starts there (``window = (t_end − settle)/2``; default ``window = t_end/6``).
    ``linear``: also compute the linear critical speed (over [1, max(150, v_max)] m/s).
    ``mode``: "any" (every limit cycle and mode counts) or "bogie" (only those of the running
    gear: a limit cycle whose carbody ratio is below
    :data:`wheelrail.dynamics.stability.BOGIE_MODE_RATIO`, and the linear critical speed of such modes);
    a carbody (body) instability at low conicity is then reported in the sweep, not as the
    critical speed.
    ``progress``: optional callable(str) for status lines. Raises ``ValueError`` on bad input,
    ``RuntimeError`` when a run fails."""
    t0 = time.perf_counter()
    if settle is not None:
        if not (isinstance(settle, (int, float)) and 0 <= settle < t_end):
            raise ValueError(f"settle: must lie in [0, t_end) (got {settle!r})")
        if window is not None:
            raise ValueError("settle, window: give one of them")
        window = 0.5 * (t_end - settle)
    _check(v_min, v_max, n_speeds, t_end, t_end / 6.0 if window is None else window,
           amplitude_threshold, decay_tol, tol)
    st = _settings(model, t_end, window, kick, amplitude_threshold, decay_tol, fixed_dt, n_save,
                   rtol, atol, max_steps, signal, mode)
    say = progress or (lambda s: None)
    fn, _ = _sweep_fn(model, st)
    speeds = np.linspace(float(v_max), float(v_min), int(n_speeds))  # decreasing
    say(f"sweep: {n_speeds} speeds {v_max:g} -> {v_min:g} m/s, {t_end:g} s each")
    a_prev, a_last, _, _, freq, ratio = _run_batch(fn, speeds, st)
    pers = _persistent(a_prev, a_last, st, ratio)
    rows = [(float(v), float(a), float(p), bool(h), "sweep", float(f), float(r))
            for v, a, p, h, f, r in zip(speeds, a_last, a_prev, pers, freq, ratio)]
    wins = _windows(speeds, pers)
    body_note = ""
    if mode == "bogie":
        other = _persistent(a_prev, a_last, st) & ~pers
        if other.any():
            body_note = ("; carbody limit cycles (not counted, mode 'bogie') at "
                         + ", ".join(f"{a:g}-{b:g}" for a, b in _windows(speeds, other)) + " m/s")
    resolved = False
    if not pers.any():
        speed, bracket, found = float("nan"), (float(v_max), float("nan")), False
        msg = (f"no persistent limit cycle between {v_min:g} and {v_max:g} m/s "
               f"(threshold {amplitude_threshold * 1e3:g} mm)")
    elif pers[-1]:
        speed, bracket, found = float("nan"), (float("nan"), float(v_min)), False
        msg = f"a limit cycle persists down to v_min = {v_min:g} m/s; lower v_min"
    else:
        i = int(np.nonzero(pers)[0].max())  # lowest persistent sweep speed
        hi, lo = float(speeds[i]), float(speeds[i + 1])
        n_bis = 0
        while hi - lo > tol and n_bis < max_bisections:
            mid = 0.5 * (lo + hi)
            ap, al, _, _, fq, rt = _run_batch(fn, np.array([mid]), st)
            p = bool(_persistent(ap, al, st, rt)[0])
            rows.append((mid, float(al[0]), float(ap[0]), p, "bisection", float(fq[0]),
                         float(rt[0])))
            say(f"bisection {mid:.4g} m/s: amplitude {al[0] * 1e3:.3g} mm, "
                f"{'limit cycle' if p else 'decays'}")
            hi, lo = (mid, lo) if p else (hi, mid)
            n_bis += 1
        speed, bracket, found = hi, (lo, hi), True
        runs = {r[0]: r for r in rows}
        unsettled = [_unsettled(runs[v][0], runs[v][1], runs[v][2], runs[v][3], st)
                     for v in (lo, hi)]
        resolved = not any(unsettled)
        msg = (f"nonlinear critical speed {hi:.3f} m/s (bracket {lo:.3f}-{hi:.3f} m/s, "
               f"{n_bis} bisections)")
        if not resolved:
            msg = ("UNRESOLVED bracket: " + "; ".join(u for u in unsettled if u)
                   + f" (lengthen t_end, or use the continuation method); {msg}")
        if len(wins) > 1:
            msg += "; persistent ranges: " + ", ".join(f"{a:g}-{b:g}" for a, b in wins) + " m/s"
    msg += body_note
    lin_speed, lin_f, lin_br = float("nan"), float("nan"), (float("nan"), float("nan"))
    if linear:
        from ..dynamics.stability import critical_speed

        cs = critical_speed(model, v_min=1.0, v_max=max(150.0, float(v_max)), mode=mode)
        lin_speed, lin_f, lin_br = cs.speed, cs.frequency, tuple(float(b) for b in cs.bracket)
        msg += (f"; linear {cs.speed:.3f} m/s" if cs.found else f"; linear: {cs.message}")
    rows.sort(key=lambda r: -r[0])
    settings = {"v_min": float(v_min), "v_max": float(v_max), "n_speeds": int(n_speeds),
                "t_end": st.t_end, "window": st.window, "kick": st.kick,
                "amplitude_threshold": st.amplitude_threshold, "decay_tol": st.decay_tol,
                "tol": float(tol), "fixed_dt": st.fixed_dt, "solver": "tsit5",
                "rtol": st.rtol, "atol": st.atol, "n_save": st.n_save, "signal": st.signal,
                "mode": mode}
    return NonlinearCriticalSpeed(
        speed=speed, bracket=tuple(float(b) for b in bracket), found=found, message=msg,
        speeds=np.array([r[0] for r in rows]), amplitudes=np.array([r[1] for r in rows]),
        amplitudes_prev=np.array([r[2] for r in rows]),
        persistent=np.array([r[3] for r in rows], dtype=bool), stage=[r[4] for r in rows],
        windows=wins, linear_speed=lin_speed, linear_frequency=lin_f, linear_bracket=lin_br,
        frequencies=np.array([r[5] for r in rows]), carbody_ratios=np.array([r[6] for r in rows]),
        mode=mode, settings=settings, vehicle=model.name, wall_s=time.perf_counter() - t0,
        bracket_resolved=resolved)


# ---------------------------------------------------------------------------------------------
# Stability map over (speed, conicity)
# ---------------------------------------------------------------------------------------------

@dataclass
class StabilityMap:
    """``speeds`` (n_v,), ``conicities`` (n_c,); ``max_real`` (n_c, n_v): largest real part of
    the oscillatory eigenvalues [1/s]; ``linear_curve`` (n_c,): linear critical speed per
    conicity [m/s] (nan if none in the speed range); optionally ``amplitude``/``persistent``
    (n_c, n_v) and ``nonlinear_curve`` (n_c,): the nonlinear critical speed per conicity,
    bisected to ``tol`` between the grid speeds that bracket the lowest persistent one
    (``nonlinear_bracket`` (n_c, 2); the curve is nan where no grid speed is persistent, and
    where the lowest grid speed already is, with the bracket (nan, lowest speed) then). ``mode``: "any" or "bogie" (see :func:`nonlinear_critical_speed`)."""

    speeds: np.ndarray
    conicities: np.ndarray
    max_real: np.ndarray
    linear_curve: np.ndarray
    amplitude: np.ndarray | None = None
    persistent: np.ndarray | None = None
    nonlinear_curve: np.ndarray | None = None
    vehicle: str = ""
    nonlinear_bracket: np.ndarray | None = None
    mode: str = "any"

    def as_dict(self) -> dict:
        out = {"vehicle": self.vehicle, "mode": self.mode, "speeds_m_s": self.speeds.tolist(),
               "conicities": self.conicities.tolist(), "max_real_per_s": self.max_real.tolist(),
               "linear_critical_speed_m_s": self.linear_curve.tolist()}
        if self.amplitude is not None:
            out["amplitude_m"] = self.amplitude.tolist()
            out["persistent"] = self.persistent.tolist()
            out["nonlinear_critical_speed_m_s"] = self.nonlinear_curve.tolist()
            out["nonlinear_bracket_m_s"] = self.nonlinear_bracket.tolist()
        return out


def _with_conicity(model, c):
    if not isinstance(model.geometry, ConicalWheel):
        raise ValueError("conicity: the vehicle's geometry has no conicity (profile geometry); "
                         "the stability map needs a conical wheel")
    return eqx.tree_at(lambda m: m.geometry.conicity, model, jnp.asarray(c, dtype=float))


def stability_map(model: VehicleModel, speeds, conicities, *, nonlinear: bool = False,
                  mode: str = "any", tol: float = 0.25, max_bisections: int = 20,
                  batch: int = 64, **sweep_kw) -> StabilityMap:
    """Linear stability (largest real part of the oscillatory eigenvalues) on the grid
    ``conicities × speeds`` and the linear critical speed per conicity (bisection); with
    ``nonlinear`` also the limit-cycle amplitude of every grid point and the nonlinear critical
    speed per conicity. The whole grid is one vmapped batch over (speed, conicity) pairs, and
    the bisections of all conicities run together, one batch per step, to ``tol`` [m/s]
    (options of the runs as :func:`amplitude_sweep`), in padded batches of at most ``batch``
    runs so that memory stays bounded. ``mode``: "any" or "bogie" (only the running gear's
    modes and limit cycles count, see :func:`nonlinear_critical_speed`)."""
    from ..dynamics.stability import check_mode, critical_speed, oscillatory_growth

    check_mode(mode)
    speeds = np.asarray(speeds, dtype=float).ravel()
    conicities = np.asarray(conicities, dtype=float).ravel()
    if speeds.size < 2 or conicities.size < 1:
        raise ValueError("stability_map: need at least 2 speeds and 1 conicity")
    if np.any(speeds <= 0) or np.any(conicities <= 0):
        raise ValueError("stability_map: speeds and conicities must be > 0")
    if not (isinstance(tol, (int, float)) and tol > 0):
        raise ValueError(f"tol: must be > 0 m/s (got {tol!r})")
    _with_conicity(model, conicities[0])  # conical geometry, or a one-line error
    speeds = np.sort(speeds)
    n_c, n_v = conicities.size, speeds.size
    max_real = np.zeros((n_c, n_v))
    curve = np.full(n_c, np.nan)
    for i, c in enumerate(conicities):
        m = _with_conicity(model, c)
        for j, v in enumerate(speeds):
            max_real[i, j] = oscillatory_growth(m, v, mode)[0]
        cs = critical_speed(m, v_min=float(speeds[0]), v_max=float(speeds[-1]), n_scan=20,
                            mode=mode)
        curve[i] = cs.speed if cs.found else np.nan
    if not nonlinear:
        return StabilityMap(speeds, conicities, max_real, curve, vehicle=model.name, mode=mode)
    st = _settings(model, sweep_kw.pop("t_end", 40.0), sweep_kw.pop("window", None),
                   sweep_kw.pop("kick", None), sweep_kw.pop("amplitude_threshold", 1e-3),
                   sweep_kw.pop("decay_tol", 0.02), sweep_kw.pop("fixed_dt", None),
                   sweep_kw.pop("n_save", None), sweep_kw.pop("rtol", 1e-6),
                   sweep_kw.pop("atol", 1e-8), sweep_kw.pop("max_steps", None),
                   sweep_kw.pop("signal", "ws1.y"), mode)
    if sweep_kw:
        raise TypeError(f"stability_map: unknown options {', '.join(sorted(sweep_kw))}")
    _check(1.0, 2.0, 2, st.t_end, st.window, st.amplitude_threshold, st.decay_tol)
    fn, _ = _sweep_fn(model, st, per_conicity=True)
    if not (isinstance(batch, (int, np.integer)) and batch >= 1):
        raise ValueError(f"batch: must be an integer >= 1 (got {batch!r})")

    def run(v, c, size):  # fixed-size (padded) batches: one compiled shape per size
        outs = []
        for k in range(0, v.size, size):
            idx = np.minimum(np.arange(k, k + size), v.size - 1)
            outs.append(_run_batch(fn, v[idx], st, c[idx]))
        n = v.size
        return [np.concatenate([o[j] for o in outs])[:n] for j in range(len(outs[0]))]

    vv, cc = np.meshgrid(speeds, conicities)  # (n_c, n_v)
    a_prev, a_last, _, _, _, ratio = run(vv.ravel(), cc.ravel(), min(int(batch), vv.size))
    amp = a_last.reshape(n_c, n_v)
    pers = _persistent(a_prev, a_last, st, ratio).reshape(n_c, n_v)
    nl = np.full(n_c, np.nan)
    bracket = np.full((n_c, 2), np.nan)
    lo, hi = np.full(n_c, np.nan), np.full(n_c, np.nan)
    for i in range(n_c):
        if pers[i].any():
            k = int(np.nonzero(pers[i])[0].min())
            if k > 0:
                lo[i], hi[i] = speeds[k - 1], speeds[k]
            else:  # hunts already at the lowest grid speed: only an upper bound
                bracket[i, 1] = speeds[0]
    todo = np.isfinite(lo)
    n_bis = 0
    while todo.any() and np.any(hi[todo] - lo[todo] > tol) and n_bis < max_bisections:
        idx = np.nonzero(todo & (hi - lo > tol))[0]
        mid = 0.5 * (lo[idx] + hi[idx])
        ap, al, _, _, _, rt = run(mid, conicities[idx], min(n_c, int(batch)))
        p = _persistent(ap, al, st, rt)
        hi[idx] = np.where(p, mid, hi[idx])
        lo[idx] = np.where(p, lo[idx], mid)
        n_bis += 1
    nl[todo] = hi[todo]
    bracket[todo, 0], bracket[todo, 1] = lo[todo], hi[todo]
    return StabilityMap(speeds, conicities, max_real, curve, amp, pers, nl, model.name,
                        bracket, mode)
