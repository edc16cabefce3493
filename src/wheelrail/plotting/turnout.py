"""Figure of the facing move over a switch blade (``wheelrail turnout``, the analogue of the
paper's Fig. 10): N2, N3 and N_Σ against distance with the phases I–III."""

from __future__ import annotations

import numpy as np

__all__ = ["plot_turnout"]


def plot_turnout(series: dict, metrics: dict, turnout):
    """N2 (stock rail), N3 (blade) and N_Σ (eq. 17) of the leading wheelset against its
    distance around the blade, the phases shaded, the blade tip and the geometric point II
    marked. ``series``: :func:`wheelrail.analysis.turnout.turnout_series`; ``metrics``:
    :func:`wheelrail.analysis.turnout.turnout_metrics`; ``turnout``: the track's
    :class:`~wheelrail.track.turnout.Turnout`."""
    import matplotlib.pyplot as plt

    from . import figures  # noqa: F401  (Agg backend)

    to, met = turnout, metrics
    s, ph = series["s_ws1_m"], series["phase"]
    n2, n3, ns = series["N2_kN"], series["N3_kN"], series["N_sigma_kN"]
    fig, ax = plt.subplots(figsize=(8, 4.2))
    sel = (s > float(to.tip) - 5.0) & (s < float(to.tip + to.transition) + 8.0)
    ax.plot(s[sel], n2[sel], "C0-", label="N2 (stock rail, K2)")
    ax.plot(s[sel], n3[sel], "C3-", label="N3 (switch blade, K3)")
    ax.plot(s[sel], ns[sel], "k--", lw=1.0, label="N_Σ (eq. 17)")
    colors = {1: "#dbe9f6", 2: "#f6e7c1", 3: "#f4d3d3"}
    ss, pp = s[sel], ph[sel]
    for p, c in colors.items():
        m = pp == p
        if np.any(m):
            ax.axvspan(ss[m].min(), ss[m].max(), color=c, alpha=0.6, lw=0,
                       label=f"phase {'I' * p if p < 3 else 'III'}")
    ax.axvline(met["geometric_point_II_m"], color="0.4", lw=0.8, ls=":")
    ax.axvline(float(to.tip), color="0.4", lw=0.8, ls="-.")
    ax.set_xlabel("distance of the leading wheelset, s [m] (blade tip dash-dot, geometric point II dotted)")
    ax.set_ylabel("normal force [kN]")
    w1 = met["wheelsets"][0]
    ax.set_title(f"{to.name} facing move, V = {met['speed_m_s']:g} m/s: peak N2 {w1['peak_N2_kN']:.1f} kN, "
                 f"N3 {w1['peak_N3_kN']:.1f} kN, max Y/Q {w1['max_Y_over_Q']:.2f} (Nadal {met['nadal_limit']:.2f})",
                 fontsize=8)
    ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    return fig
