"""Figures of the nonlinear critical speed (:mod:`wheelrail.analysis.critical_speed`): the
limit-cycle amplitude against speed, and the stability map over (speed, conicity)."""

from __future__ import annotations

import math

import numpy as np

from ..analysis.critical_speed import NonlinearCriticalSpeed, StabilityMap

__all__ = ["plot_bifurcation", "plot_stability_map"]


def plot_bifurcation(result: NonlinearCriticalSpeed):
    """Limit-cycle amplitude against speed (sweep and bisection runs; filled markers: a
    persistent limit cycle), the amplitude threshold, the nonlinear critical speed with its
    bracket and the linear critical speed."""
    import matplotlib.pyplot as plt

    from . import figures  # noqa: F401  (Agg backend)

    fig, ax = plt.subplots(figsize=(8, 4.5))
    v, a, p = result.speeds, result.amplitudes * 1e3, result.persistent
    stage = np.asarray(result.stage)
    order = np.argsort(v)
    ax.plot(v[order], a[order], "-", color="0.6", lw=1, zorder=1)
    ap = result.amplitudes_prev * 1e3
    thr_mm = result.settings.get("amplitude_threshold", 0.0) * 1e3
    dtol = result.settings.get("decay_tol", 0.0)
    body = (a > thr_mm) & (a >= (1.0 - dtol) * ap) & ~p  # carbody cycles, not counted
    for st, mk in (("sweep", "o"), ("bisection", "s")):
        sel = stage == st
        ax.scatter(v[sel & p], a[sel & p], marker=mk, color="tab:red", zorder=3,
                   label=f"limit cycle ({st})")
        if (sel & body).any():
            ax.scatter(v[sel & body], a[sel & body], marker=mk, color="tab:orange", zorder=3,
                       label=f"carbody limit cycle, not counted ({st})")
        ax.scatter(v[sel & ~p & ~body], a[sel & ~p & ~body], marker=mk, facecolors="none",
                   edgecolors="tab:blue", zorder=3, label=f"decays ({st})")
    thr = result.settings.get("amplitude_threshold")
    if thr:
        ax.axhline(thr * 1e3, color="k", ls=":", lw=1, label=f"threshold {thr * 1e3:g} mm")
    if result.found:
        lo, hi = result.bracket
        ax.axvspan(lo, hi, color="tab:red", alpha=0.15)
        ax.axvline(result.speed, color="tab:red", ls="--",
                   label=f"nonlinear critical {result.speed:.2f} m/s")
    if math.isfinite(result.linear_speed):
        ax.axvline(result.linear_speed, color="k", ls="--",
                   label=f"linear critical {result.linear_speed:.2f} m/s")
    ax.set_xlabel("V, m/s")
    ax.set_ylabel(f"max |{result.settings.get('signal', 'ws1.y')}| over the last window, mm")
    ax.set_title(f"{result.vehicle}: limit-cycle amplitude (decreasing-speed sweep from "
                 f"{result.settings.get('kick', float('nan')) * 1e3:g} mm"
                 + (", bogie modes only)" if result.mode == "bogie" else ")"), fontsize=10)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, loc="best")
    fig.tight_layout()
    return fig


def plot_stability_map(smap: StabilityMap):
    """pcolormesh of the largest real part over (speed, conicity), the linear critical-speed
    curve (Re λ = 0) and, when computed, the nonlinear one."""
    import matplotlib.pyplot as plt
    from matplotlib.colors import TwoSlopeNorm

    from . import figures  # noqa: F401  (Agg backend)

    fig, ax = plt.subplots(figsize=(8, 5))
    z = smap.max_real
    lim = float(np.nanmax(np.abs(z))) or 1.0
    norm = TwoSlopeNorm(vcenter=0.0, vmin=min(-1e-9, float(np.nanmin(z))),
                        vmax=max(1e-9, float(np.nanmax(z))))
    mesh = ax.pcolormesh(smap.speeds, smap.conicities, z, cmap="coolwarm", norm=norm,
                         shading="nearest")
    fig.colorbar(mesh, ax=ax, label="max Re λ (oscillatory), 1/s")
    if smap.conicities.size > 1 and np.nanmin(z) < 0 < np.nanmax(z):
        ax.contour(smap.speeds, smap.conicities, z, levels=[0.0], colors="k", linewidths=1.0)
        ax.plot([], [], "k-", lw=1.0, label="max Re λ = 0 (grid)")
    ok = np.isfinite(smap.linear_curve)
    ax.plot(smap.linear_curve[ok], smap.conicities[ok], "ko", ms=4,
            label="linear critical speed (first crossing, bisection)")
    if smap.nonlinear_curve is not None:
        ok = np.isfinite(smap.nonlinear_curve)
        ax.plot(smap.nonlinear_curve[ok], smap.conicities[ok], "s", color="tab:green", ms=5,
                label="nonlinear critical speed (bisection)")
    ax.set_xlabel("V, m/s")
    ax.set_ylabel("conicity γ")
    ax.set_title(f"{smap.vehicle}: stability map, max Re λ over (V, γ) (|max| {lim:.3g} 1/s)",
                 fontsize=10)
    ax.legend(fontsize=8, loc="upper right")
    fig.tight_layout()
    return fig
