"""Metrics measured from a run: hunting period and amplitude from zero crossings, and the
regime of the oscillation (limit cycle, decaying, growing, undetermined, offset, at rest) from
its envelope."""

from __future__ import annotations

import numpy as np

__all__ = ["REGIME_REST", "REGIME_TOL", "hunting_metrics", "oscillation_regime"]

#: an envelope below this [m] is "at rest" (no oscillation worth the name)
REGIME_REST = 1e-4
#: envelope change between the two halves of the window that still counts as settled (2 %)
REGIME_TOL = 0.02


def hunting_metrics(t, signal, t_from: float) -> dict:
    """Period [s] from upward zero crossings of ``signal − mean`` after ``t_from``, and the
    amplitude (max |signal|). Returns nan period when fewer than 3 crossings exist."""
    t, s = np.asarray(t), np.asarray(signal)
    sel = t >= t_from
    ts, ss = t[sel], s[sel]
    if ss.size < 3:
        return {"period": float("nan"), "amplitude": float("nan"), "n_cycles": 0}
    sm = ss - ss.mean()
    idx = np.nonzero((sm[:-1] < 0) & (sm[1:] >= 0))[0]
    # linear interpolation of each crossing
    tc = ts[idx] - sm[idx] * (ts[idx + 1] - ts[idx]) / (sm[idx + 1] - sm[idx])
    period = float(np.mean(np.diff(tc))) if tc.size >= 3 else float("nan")
    return {"period": period, "amplitude": float(np.max(np.abs(ss))) if ss.size else float("nan"),
            "n_cycles": int(max(tc.size - 1, 0))}


def oscillation_regime(t, signal, t_from: float, rest: float = REGIME_REST,
                       tol: float = REGIME_TOL) -> str:
    """The regime of ``signal`` after ``t_from``, from the envelope of its oscillation about
    the window mean m: the largest |signal − m| in the first and in the second half of the
    window, a1 and a2. ``"at rest"`` when a2 < ``rest`` and |m| < ``rest``; ``"offset"`` (a
    steady displacement, no oscillation) when a2 < ``rest`` and |m| >= ``rest``;
    ``"undetermined"`` when the signal crosses its mean upwards fewer than 2 times in either
    half (too few cycles to compare envelopes: a half of two periods or more always has 2
    crossings, a shorter one may not, depending on the phase); ``"growing"`` when
    a2 > a1 (1 + ``tol``); ``"decaying"`` when a2 < a1 (1 − ``tol``); otherwise
    ``"limit cycle"``; ``""`` when the window holds fewer than 4 samples or a non-finite one."""
    t, s = np.asarray(t), np.asarray(signal)
    ss = s[t >= t_from]
    if ss.size < 4 or not np.all(np.isfinite(ss)):
        return ""
    mean = float(np.mean(ss))
    d = ss - mean
    half = d.size // 2
    a1, a2 = float(np.max(np.abs(d[:half]))), float(np.max(np.abs(d[half:])))
    if a2 < rest:
        return "at rest" if abs(mean) < rest else "offset"
    up = (d[:-1] < 0) & (d[1:] >= 0)
    if min(int(np.count_nonzero(up[:half])), int(np.count_nonzero(up[half:]))) < 2:
        return "undetermined"
    if a2 > a1 * (1.0 + tol):
        return "growing"
    if a2 < a1 * (1.0 - tol):
        return "decaying"
    return "limit cycle"
