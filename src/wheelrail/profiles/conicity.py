"""Equivalent conicity from a rolling-radius-difference function, per EN 15302 (UIC 519).

Inside this module everything is SI (metres); millimetres appear only at the file boundary,
:mod:`wheelrail.io.delta_r` (the Δr table file and the printed conicity table).

* :func:`equivalent_conicity_annex_b` — EN 15302 Annex B: integrate the nonlinear kinematic
  wheelset equation over one wave and compare its wavelength with Klingel's formula.
  This is the method that reproduces the standard's reference results (Annex E cases with the
  Annex F tolerances).
* :func:`equivalent_conicity_annex_c` — EN 15302 Annex C: linear regression of the Δr function
  over the amplitude range, weighted with the probability density of a sinusoidal motion.
* :func:`conicity_table` — equivalent conicity against amplitude, by either method.

Conventions
-----------
``e`` is **half** the lateral distance between the two wheel–rail contact points (≈ 0.75 m
for standard gauge) and ``r0`` the nominal rolling radius.  For a conical wheelset with cone
angle γ the rolling radius difference is Δr = 2·tanγ·y, the kinematic (Klingel) equation is

    y'' = −Δr(y) / (2·r0·e)            (derivatives with respect to the distance run x)

and its wavelength is Klingel's λ = 2π·sqrt(r0·e / tanγ).  For an arbitrary Δr(y) the
equivalent conicity of a wave of amplitude ŷ is therefore defined by

    tanγe = (2π/λ)² · r0 · e .

EN 15302 (and ``shared/validation/README.md``) write the same thing with the *full* contact
point distance e_std = 2e: y'' = −Δr/(r0·e_std) and tanγe = (2π/λ)²·r0·e_std/2.  Both forms
are identical; the result depends neither on e nor on r0 (both scale out of λ²), which the
tests check.

Sign of Δr: a restoring wheelset has Δr increasing with y (the wheel displaced towards the
outside rolls on the larger radius).  The Annex E tables shipped in ``shared/validation``
already use that orientation (Δr < 0 for y < 0).  Tables in the opposite orientation (Δr
decreasing with y, i.e. r_right − r_left against a left-positive y or vice versa) are turned
round automatically: the sign of the covariance of Δr with y over the whole table decides,
and Δr is negated when it is negative.  Both methods see the same oriented table.

The tabulated Δr is interpolated piecewise linearly (linear extrapolation by the end segments
is used only for the tiny excursions of an asymmetric wave's far turning point; a wave that
genuinely leaves the table is refused).  Linear interpolation was chosen after comparing it
with PCHIP, Akima and cubic splines on cases E1–E4: linear, PCHIP and Akima all reproduce
the reference values to ≤ 0.0007 (the references are rounded to 0.001), while a cubic spline
overshoots at the jumps of E2/E3/E4 and is off by up to 4.6 in tanγe there.  Linear is
also exact for the trapezoidal Δr integrals the standard's own procedure uses.
"""

from __future__ import annotations

import math
from bisect import bisect_right

import numpy as np
from scipy.integrate import solve_ivp


__all__ = [
    "conicity_table",
    "equivalent_conicity_annex_b",
    "equivalent_conicity_annex_c",
]

#: relative / absolute tolerances of the Annex B wave integration (scaled state y/ŷ).
RTOL = 1e-10
ATOL = 1e-12
#: longest run [m] searched for a turning point before a wave is declared not to close.
X_MAX = 1e6
# --------------------------------------------------------------------------------------------
# common helpers
# --------------------------------------------------------------------------------------------


def _as_table(y, delta_r) -> tuple[np.ndarray, np.ndarray]:
    """Validate a Δr table and return it oriented so that Δr increases with y (see module doc)."""
    y = np.asarray(y, dtype=float).ravel()
    d = np.asarray(delta_r, dtype=float).ravel()
    if y.shape != d.shape:
        raise ValueError(f"y and delta_r differ in length ({y.size} vs {d.size})")
    if y.size < 2:
        raise ValueError("a Δr table needs at least two points")
    if not (np.all(np.isfinite(y)) and np.all(np.isfinite(d))):
        raise ValueError("y and delta_r must be finite")
    if np.any(np.diff(y) <= 0.0):
        raise ValueError("y must be strictly increasing")
    cov = float(np.sum((y - y.mean()) * d))
    if cov < 0.0:
        d = -d
    return y, d


def _amplitudes(amplitudes) -> np.ndarray:
    a = np.atleast_1d(np.asarray(amplitudes, dtype=float)).ravel()
    if not np.all(np.isfinite(a)) or np.any(a <= 0.0):
        raise ValueError("amplitudes must be finite and > 0 (metres)")
    return a


def _check_in_table(y: np.ndarray, lo: float, hi: float, amp: float) -> None:
    tol = 1e-9 * (y[-1] - y[0])
    if lo < y[0] - tol or hi > y[-1] + tol:
        raise ValueError(
            f"amplitude {amp * 1e3:.4g} mm: the motion spans y = {lo * 1e3:.4g}..{hi * 1e3:.4g} mm,"
            f" outside the Δr table ({y[0] * 1e3:.4g}..{y[-1] * 1e3:.4g} mm)"
        )


def _is_odd(y: np.ndarray, d: np.ndarray) -> bool:
    """True when the table is point-symmetric: y(-i) = -y(i) and Δr(-y) = -Δr(y)."""
    scale_y = max(abs(y[0]), abs(y[-1]))
    scale_d = max(float(np.max(np.abs(d))), 1e-300)
    return bool(
        np.allclose(y, -y[::-1], rtol=0.0, atol=1e-12 * scale_y)
        and np.allclose(d, -d[::-1], rtol=0.0, atol=1e-12 * scale_d)
    )


class _PiecewiseLinear:
    """Fast scalar evaluation of the linear interpolant (linear extrapolation at the ends)."""

    def __init__(self, y: np.ndarray, d: np.ndarray) -> None:
        self.y = y.tolist()
        self.d = d.tolist()
        self.s = (np.diff(d) / np.diff(y)).tolist()
        self.last = len(self.y) - 2

    def __call__(self, q: float) -> float:
        i = bisect_right(self.y, q) - 1
        if i < 0:
            i = 0
        elif i > self.last:
            i = self.last
        return self.d[i] + self.s[i] * (q - self.y[i])


# --------------------------------------------------------------------------------------------
# Annex B — integration of the nonlinear kinematic wheelset equation
# --------------------------------------------------------------------------------------------


def _event(fun, direction: float):
    fun.terminal = True
    fun.direction = direction
    return fun


def _wavelength(f: _PiecewiseLinear, amp: float, k: float, span: float, quarter: bool):
    """Wavelength [m] of the kinematic wave started at y = amp, y' = 0, and its far turning point.

    The state is scaled, u = y/amp and u' = du/dx, so that the tolerances are relative to the
    amplitude.  ``quarter``: Δr is odd, so the wave is symmetric and λ = 4 × (time to u = 0);
    falls back to the full wave if the motion turns before reaching the centre.  Otherwise
    λ = time to the far turning point (u' returns to zero, from below) + time back to the next
    maximum (u' returns to zero, from above).  Returns (λ, y_min).
    """
    c = k / amp

    def rhs(_x, s):
        return [s[1], -c * f(amp * s[0])]

    escape = _event(lambda _x, s: abs(s[0]) - 10.0 * span / amp, 1.0)
    turn_low = _event(lambda _x, s: s[1], 1.0)  # u' from − to +: far (minimum) turning point
    turn_high = _event(lambda _x, s: s[1], -1.0)  # u' from + to −: next maximum
    opts = {"method": "DOP853", "rtol": RTOL, "atol": ATOL}

    if quarter:
        centre = _event(lambda _x, s: s[0], -1.0)
        sol = solve_ivp(rhs, (0.0, X_MAX), [1.0, 0.0], events=[centre, turn_low, escape], **opts)
        if sol.t_events[0].size:
            return 4.0 * float(sol.t_events[0][0]), -amp
        # turned before the centre (Δr < 0 somewhere inside): do the full wave below
    sol = solve_ivp(rhs, (0.0, X_MAX), [1.0, 0.0], events=[turn_low, escape], **opts)
    if not sol.t_events[0].size:
        raise ValueError(
            f"amplitude {amp * 1e3:.4g} mm: the wheelset does not return (no turning point within"
            f" {X_MAX:g} m); Δr does not restore it"
        )
    x1 = float(sol.t_events[0][0])
    u_min = float(sol.y_events[0][0][0])
    sol = solve_ivp(rhs, (0.0, X_MAX), [u_min, 0.0], events=[turn_high, escape], **opts)
    if not sol.t_events[0].size:
        raise ValueError(f"amplitude {amp * 1e3:.4g} mm: the wave does not close")
    return x1 + float(sol.t_events[0][0]), amp * u_min


def equivalent_conicity_annex_b(y, delta_r, r0: float, amplitudes, e: float = 0.75) -> np.ndarray:
    """Equivalent conicity tanγe per EN 15302 Annex B (nonlinear kinematic wheelset equation).

    For each amplitude ŷ the kinematic equation y'' = −Δr(y)/(2·r0·e) is integrated from
    y = ŷ, y' = 0 over one full wave (scipy ``solve_ivp``, DOP853, rtol 1e-10, turning points
    located by events).  When the table is point-symmetric (Δr(−y) = −Δr(y)) a quarter wave is
    integrated (to y = 0) and multiplied by 4; otherwise the wavelength is the distance between
    two successive maxima (through the far turning point, which need not be −ŷ).  Then, by
    Klingel's formula, tanγe = (2π/λ)²·r0·e.  A pure cone Δr = 2·γ·y gives γ at every ŷ.

    Parameters
    ----------
    y, delta_r : lateral displacement [m] (strictly increasing) and Δr(y) [m]; interpolated
        linearly; orientation handled as in the module docstring.
    r0 : nominal rolling radius [m];  e : half the distance between contact points [m].
        (Neither changes the result; they are kept so that λ is the physical wavelength.)
    amplitudes : wheelset amplitudes ŷ [m], > 0.

    Returns the array of tanγe (0 where Δr(ŷ) = 0: the wheelset is then at rest, λ = ∞).
    Raises ValueError if the wave leaves the table or Δr does not restore the wheelset.
    """
    if not (r0 > 0.0 and e > 0.0):
        raise ValueError("r0 and e must be > 0")
    yt, dt = _as_table(y, delta_r)
    amps = _amplitudes(amplitudes)
    f = _PiecewiseLinear(yt, dt)
    k = 1.0 / (2.0 * r0 * e)
    span = float(yt[-1] - yt[0])
    odd = _is_odd(yt, dt)
    scale_d = float(np.max(np.abs(dt)))
    out = np.empty(amps.size)
    for i, amp in enumerate(amps):
        _check_in_table(yt, -amp if odd else amp, amp, amp)
        d0 = f(amp)
        if abs(d0) <= 1e-14 * scale_d:
            out[i] = 0.0  # no restoring force at ŷ: neutral equilibrium, infinite wavelength
            continue
        if d0 < 0.0:
            raise ValueError(
                f"amplitude {amp * 1e3:.4g} mm: Δr(ŷ) < 0, the wheelset is pushed outwards"
            )
        lam, y_min = _wavelength(f, float(amp), k, span, quarter=odd)
        _check_in_table(yt, y_min, amp, amp)
        out[i] = (2.0 * math.pi / lam) ** 2 * r0 * e
    return out


# --------------------------------------------------------------------------------------------
# Annex C — weighted linear regression of Δr
# --------------------------------------------------------------------------------------------

_GL_X, _GL_W = np.polynomial.legendre.leggauss(10)


def equivalent_conicity_annex_c(y, delta_r, amplitudes) -> np.ndarray:
    """Equivalent conicity tanγe per EN 15302 Annex C (linear regression of the Δr function).

    For each amplitude ŷ, Δr(y) ≈ a + 2·tanγe·y is fitted by least squares over |y| ≤ ŷ, each
    y weighted by the probability density of a sinusoidal motion of amplitude ŷ,
    p(y) = 1/(π·sqrt(ŷ² − y²)).  The integrable singularity at |y| = ŷ is removed by the
    substitution y = ŷ·sinθ (p(y)·dy = dθ/π, θ uniform on [−π/2, π/2]); the θ-integrals are
    done by 10-point Gauss–Legendre on each sub-interval between the images of the table's
    knots, so they are exact to rounding for the linearly interpolated Δr.  Because the weight
    is even the intercept a does not affect the slope, and the result equals the first-harmonic
    (describing-function) gain tanγe = (1/(2πŷ))·∫₀^{2π} Δr(ŷ sinθ)·sinθ dθ.

    The normative text of Annex C could not be consulted (the standard is not openly
    available), so this follows the definition above.  It equals Annex B for a cone and
    for gently nonlinear Δr, but weights the ends of the range more and so over-estimates
    tanγe just past a jump in Δr (cases E2, E3, E4; see the tests).

    ``y`` [m] strictly increasing, ``delta_r`` [m] (oriented as in the module docstring),
    ``amplitudes`` ŷ [m] > 0 with [−ŷ, ŷ] inside the table.  Returns an array of tanγe.
    """
    yt, dt = _as_table(y, delta_r)
    amps = _amplitudes(amplitudes)
    out = np.empty(amps.size)
    for i, amp in enumerate(amps):
        _check_in_table(yt, -amp, amp, amp)
        inside = yt[(yt > -amp) & (yt < amp)]
        theta = np.unique(
            np.concatenate(([-0.5 * math.pi, 0.5 * math.pi], np.arcsin(inside / amp)))
        )
        a, b = theta[:-1, None], theta[1:, None]
        t = 0.5 * (a + b) + 0.5 * (b - a) * _GL_X
        w = (0.5 * (b - a) * _GL_W).ravel() / math.pi  # sums to 1: the density's measure
        yy = (amp * np.sin(t)).ravel()
        dr = np.interp(yy, yt, dt)
        my, md = w @ yy, w @ dr
        var = w @ (yy * yy) - my * my
        cov = w @ (yy * dr) - my * md
        out[i] = 0.5 * cov / var
    return out


def conicity_table(
    y, delta_r, r0: float, amplitudes, method: str = "B", e: float = 0.75
) -> list[tuple[float, float]]:
    """Equivalent conicity against amplitude: list of (ŷ [m], tanγe).

    ``method``: "B" (EN 15302 Annex B, :func:`equivalent_conicity_annex_b`) or "C"
    (Annex C, :func:`equivalent_conicity_annex_c`; r0 and e are then unused).
    """
    m = str(method).strip().upper()
    amps = _amplitudes(amplitudes)
    if m == "B":
        vals = equivalent_conicity_annex_b(y, delta_r, r0, amps, e=e)
    elif m == "C":
        vals = equivalent_conicity_annex_c(y, delta_r, amps)
    else:
        raise ValueError(f"unknown method {method!r}: expected 'B' (Annex B) or 'C' (Annex C)")
    return [(float(a), float(v)) for a, v in zip(amps, vals)]
