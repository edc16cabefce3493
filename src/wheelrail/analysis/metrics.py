"""Metrics measured from a run: hunting period and amplitude from zero crossings."""

from __future__ import annotations

import numpy as np

__all__ = ["hunting_metrics"]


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
