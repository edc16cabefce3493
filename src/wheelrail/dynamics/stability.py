"""Linear stability: eigenvalues of the vector field's Jacobian (``jax.jacfwd``) at the centred
equilibrium, linear critical speed by bisection over speed, and the hunting frequency.

The centred equilibrium on straight track has every body on the centre line and each
wheelset spinning so that its contact forces balance the traction torque
(:func:`equilibrium`, Newton on the spins). The motion is stable while every eigenvalue has a
negative real part; the critical speed is where the least damped one crosses the imaginary
axis, and its imaginary part gives the hunting frequency.
"""

from __future__ import annotations

from typing import NamedTuple

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .vehicle import VehicleModel, vector_field

__all__ = ["BOGIE_MODE_RATIO", "CriticalSpeed", "carbody_ratio", "critical_speed", "eigenvalues",
           "check_mode", "equilibrium", "gear_lateral_indices", "jacobian",
           "oscillatory_growth"]


def _equilibrium(model: VehicleModel, speed, iterations: int = 8):
    """Centred equilibrium state at ``speed``: q = q̇ = 0, spins from Newton's method on the
    spin equations (they are decoupled per wheelset at the centre)."""
    speed = jnp.asarray(speed, dtype=float)
    args = model.run_args(speed)
    y = model.initial_state(0.0)
    nq = model.n_q

    def spin_rate(omega):
        return vector_field(0.0, y.at[2 * nq :].set(omega), args)[2 * nq :]

    def newton(_, omega):
        jac = jax.jacfwd(spin_rate)(omega)
        return omega - jnp.linalg.solve(jac, spin_rate(omega))

    omega = jnp.full(model.n_wheelsets, 1.0) * speed / model.geometry.r0
    # a loop, not unrolled: eight copies of the field's Jacobian made the program 4x larger
    omega = jax.lax.fori_loop(0, iterations, newton, omega)
    return y.at[2 * nq :].set(omega)


#: :func:`_equilibrium` compiled once per vehicle structure: called eagerly, its Newton loop
#: was compiled again at every call (1.5 s each on the locomotive)
equilibrium = eqx.filter_jit(_equilibrium)


@eqx.filter_jit
def jacobian(model: VehicleModel, speed):
    """Jacobian ``∂f/∂y`` of the vector field at the centred equilibrium (``jax.jacfwd``);
    compiled once per vehicle structure."""
    speed = jnp.asarray(speed, dtype=float)
    y_eq = _equilibrium(model, speed)
    args = model.run_args(speed)
    return jax.jacfwd(lambda y: vector_field(0.0, y, args))(y_eq)


def eigenvalues(model: VehicleModel, speed) -> np.ndarray:
    """Eigenvalues of the linearised motion at ``speed`` [1/s], sorted by decreasing real part."""
    lam = np.linalg.eigvals(np.asarray(jacobian(model, jnp.asarray(speed, dtype=float))))
    return lam[np.argsort(-lam.real)]


class CriticalSpeed(NamedTuple):
    speed: float  # linear critical speed [m/s] (nan if not bracketed)
    frequency: float  # hunting frequency at the critical speed [Hz]
    bracket: tuple  # (stable speed, unstable speed) [m/s] that was resolved
    wavelength: float  # V / f at the critical speed [m]
    found: bool
    message: str


#: Mode filter "bogie": a mode (or limit cycle) is the running gear's when the carbody's lateral
#: motion at the bogie pivots is below this fraction of the leading wheelset's.
BOGIE_MODE_RATIO = 0.5


def gear_lateral_indices(model: VehicleModel) -> list[int]:
    """Indices of the running gear's lateral displacements (every ws*.y and bogie*.y)."""
    names = model.state_names()
    return [i for i, n in enumerate(names[: model.n_q])
            if n.endswith(".y") and (n.startswith("ws") or n.startswith("bogie"))]


def carbody_ratio(model: VehicleModel, states):
    """Carbody participation of a motion: max over the bogie pivots of |carbody.y + x_i
    carbody.psi| divided by the largest lateral amplitude of the running gear (any wheelset's
    or bogie's y). ``states``: array (..., n_state) of complex mode shapes or real amplitudes
    (last axis: states in :meth:`VehicleModel.state_names` order). 0 for vehicles without a
    carbody. Carbody (body) modes give ratios of about 1 and more; bogie hunting well below 1
    (the worn 2TE116: 0.1 at 30 m/s)."""
    names = model.state_names()
    s = np.asarray(states)
    if "carbody.y" not in names:
        return np.zeros(s.shape[:-1], dtype=float)
    gear = np.max(np.abs(s[..., gear_lateral_indices(model)]), axis=-1)
    cy, cp = s[..., names.index("carbody.y")], s[..., names.index("carbody.psi")]
    xs = np.atleast_1d(np.asarray(model.bogies.x, dtype=float))
    pivot = np.max(np.stack([np.abs(cy + x * cp) for x in xs]), axis=0)
    return pivot / np.maximum(gear, 1e-300)


def check_mode(mode):
    """Refuse a mode other than ``"any"`` (every instability) or ``"bogie"`` (running gear)."""
    if mode not in ("any", "bogie"):
        raise ValueError(f"mode: must be 'any' or 'bogie' (got {mode!r})")


def oscillatory_growth(model, speed, mode="any"):
    """Largest real part among the oscillatory eigenvalues (hunting candidates) and its
    angular frequency; with ``mode="bogie"`` only among the modes in which the carbody takes
    little part (:func:`carbody_ratio` < :data:`BOGIE_MODE_RATIO`), and (nan, nan) when there
    is none (counted as stable)."""
    if mode == "any":
        lam = eigenvalues(model, speed)
        osc = lam[np.abs(lam.imag) > 1e-6]
        pick = osc if osc.size else lam
    else:
        lam, vec = np.linalg.eig(np.asarray(jacobian(model, jnp.asarray(speed, dtype=float))))
        ratio = carbody_ratio(model, vec.T)
        sel = (np.abs(lam.imag) > 1e-6) & (ratio < BOGIE_MODE_RATIO)
        if not sel.any():  # no oscillatory mode of the running gear: nothing to go unstable
            return float("nan"), float("nan")
        pick = lam[sel]
    i = int(np.argmax(pick.real))
    return float(pick[i].real), float(abs(pick[i].imag))


def critical_speed(
    model: VehicleModel, v_min: float = 1.0, v_max: float = 150.0, tol: float = 1e-3,
    n_scan: int = 30, mode: str = "any",
) -> CriticalSpeed:
    """Linear critical speed: scan [v_min, v_max] for the first sign change of the largest real
    part of the oscillatory eigenvalues, then bisect to a relative width ``tol``.
    ``mode="bogie"``: only modes of the running gear (bogie/wheelset hunting), not carbody
    modes (:func:`carbody_ratio`)."""
    check_mode(mode)
    speeds = np.geomspace(v_min, v_max, n_scan)
    prev_v = None
    for v in speeds:
        g, _ = oscillatory_growth(model, v, mode)
        if g > 0:
            if prev_v is None:
                return CriticalSpeed(float("nan"), float("nan"), (float("nan"), float(v)),
                                     float("nan"), False,
                                     f"already unstable at the lowest speed {v:g} m/s")
            lo, hi = prev_v, float(v)
            break
        prev_v = float(v)
    else:
        return CriticalSpeed(float("nan"), float("nan"), (float(v_max), float("nan")),
                             float("nan"), False, f"stable up to {v_max:g} m/s")
    while (hi - lo) > tol * hi:
        mid = 0.5 * (lo + hi)
        if oscillatory_growth(model, mid, mode)[0] > 0:
            hi = mid
        else:
            lo = mid
    v_c = 0.5 * (lo + hi)
    if mode == "bogie":
        # a mode that is already growing when it first counts as the running gear's would put
        # the "crossing" where the classification changes: refuse that instead of reporting it
        g_hi = oscillatory_growth(model, hi, mode)[0]
        g_lo = oscillatory_growth(model, lo, mode)[0]
        if not (np.isfinite(g_hi) and np.isfinite(g_lo)) or g_hi - g_lo > 0.05:
            return CriticalSpeed(float("nan"), float("nan"), (lo, hi), float("nan"), False,
                                 f"the running gear's largest growth rate jumps at {v_c:.3f} "
                                 f"m/s (Re λ {g_lo:.3g} -> {g_hi:.3g} 1/s): a mode changes "
                                 f"class there (carbody ratio {BOGIE_MODE_RATIO}), no crossing")
    _, omega = oscillatory_growth(model, v_c, mode)
    f = omega / (2 * np.pi)
    return CriticalSpeed(v_c, f, (lo, hi), v_c / f if f > 0 else float("nan"), True,
                         f"critical speed {v_c:.3f} m/s, hunting at {f:.3f} Hz")
