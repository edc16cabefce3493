"""Figures of the nonlinear critical speed (:mod:`wheelrail.analysis.critical_speed`): the
limit-cycle amplitude against speed, and the stability map over (speed, conicity)."""

from __future__ import annotations

import math

import numpy as np

from ..analysis.continuation import Branch
from ..analysis.critical_speed import NonlinearCriticalSpeed, StabilityMap

__all__ = ["plot_bifurcation", "plot_branch", "plot_stability_map"]


def plot_branch(branch: Branch, sweep: NonlinearCriticalSpeed | None = None):
    """The limit-cycle branch by continuation: amplitude max |ws1.y| [mm] against speed
    (stable cycles solid, unstable dashed), the Hopf point and the folds marked, and the
    sweep method's runs over it when given."""
    import matplotlib.pyplot as plt

    from . import figures  # noqa: F401  (Agg backend)

    fig, ax = plt.subplots(figsize=(8, 4.5))
    v = np.array([o.speed for o in branch.orbits])
    a = np.array([o.amplitude for o in branch.orbits]) * 1e3
    st = np.array([o.stable for o in branch.orbits])
    v = np.concatenate([[branch.hopf_speed], v])
    a = np.concatenate([[0.0], a])
    st = np.concatenate([[st[0] if st.size else False], st])
    labelled = set()
    for i in range(len(v) - 1):  # each segment styled by the stability of its end
        stable = bool(st[i + 1])
        lab = "stable limit cycles" if stable else "unstable limit cycles"
        ax.plot(v[i:i + 2], a[i:i + 2], "-" if stable else "--",
                color="tab:red" if stable else "tab:blue", lw=1.8,
                label=None if lab in labelled else lab)
        labelled.add(lab)
    ax.plot([branch.hopf_speed], [0.0], "ko",
            label=f"Hopf ({branch.hopf_kind}) {branch.hopf_speed:.3f} m/s")
    for k, f in enumerate(branch.folds):
        ax.plot([f.speed], [f.orbit.amplitude * 1e3], "k^",
                label=f"fold {f.speed:.3f} m/s" if k < 3 else None)
    if sweep is not None:
        ax.scatter(sweep.speeds, sweep.amplitudes * 1e3, marker="o", facecolors="none",
                   edgecolors="0.3", label="sweep runs (last window)")
    if math.isfinite(branch.nonlinear_critical_speed):
        ax.axvline(branch.nonlinear_critical_speed, color="tab:red", ls=":", lw=1,
                   label=f"nonlinear critical {branch.nonlinear_critical_speed:.3f} m/s "
                   f"({branch.nonlinear_critical_speed * 3.6:.1f} km/h)")
    ax.set_xlabel("V, m/s")
    top = ax.secondary_xaxis("top", functions=(lambda x: x * 3.6, lambda x: x / 3.6))
    top.set_xlabel("V, km/h")
    ax.set_ylabel("limit-cycle amplitude max |ws1.y|, mm")
    ax.set_title(f"{branch.vehicle}: limit cycles by continuation from the Hopf point"
                 + (" (bogie modes)" if branch.mode == "bogie" else ""), fontsize=10)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, loc="best")
    fig.tight_layout()
    return fig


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
