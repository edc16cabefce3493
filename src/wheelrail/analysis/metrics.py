"""Metrics measured from a run: hunting period and amplitude from zero crossings, and the
regime of the oscillation (limit cycle, decaying, growing, at rest) from its envelope."""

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
    """The regime of ``signal`` after ``t_from``, from its envelope: the largest |signal| in
    the first and in the second half of the window, a1 and a2. ``"at rest"`` when a2 < ``rest``;
    ``"growing"`` when a2 > a1 (1 + ``tol``); ``"decaying"`` when a2 < a1 (1 − ``tol``);
    otherwise ``"limit cycle"`` (a settled oscillation); ``""`` when the window holds fewer
    than 4 samples or a non-finite one."""
    t, s = np.asarray(t), np.asarray(signal)
    ss = s[t >= t_from]
    if ss.size < 4 or not np.all(np.isfinite(ss)):
        return ""
    half = ss.size // 2
    a1, a2 = float(np.max(np.abs(ss[:half]))), float(np.max(np.abs(ss[half:])))
    if a2 < rest:
        return "at rest"
    if a2 > a1 * (1.0 + tol):
        return "growing"
    if a2 < a1 * (1.0 - tol):
        return "decaying"
    return "limit cycle"
