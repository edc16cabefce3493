"""``wheelrail turnout``: the vehicle passes a switch in the facing direction; N2 (stock rail),
N3 (blade) and N_Σ (eq. 17 of the turnout section) against distance, the three phases, Y/Q
against Nadal's limit — the analogue of the paper's Fig. 10.

Default scenario (when no track file is given): the leading wheelset of the vehicle runs with
its flange on the outer rail of a left-hand curve (R 600 m, cant 100 mm, 1520 mm track) whose
right rail carries a 1/11-R65 switch panel with its tip 300 m into the track (so that phase I
exists: a straight approach would keep the flange off the stock rail). See
:mod:`wheelrail.track.turnout` for the geometry and its assumptions.
"""

from __future__ import annotations

from .._util.errors import SolveError

import json
import math
from pathlib import Path

import numpy as np

__all__ = ["default_turnout_track", "run_turnout", "turnout_metrics"]


def default_turnout_track(standard: str = "1/11-R65", tip: float = 300.0):
    from ..track.layout import TrackElement, build_track
    from ..track.turnout import build_turnout

    to = build_turnout(standard, tip=tip, side="right")
    return build_track([TrackElement("straight", 20.0), TrackElement("spiral", 60.0),
                        TrackElement("curve", tip + 200.0, radius=600.0, cant=0.10)],
                       s_rail=1.6, turnout=to)


def _solve(model, speed, track, margin_before=40.0, margin_after=25.0, n_save=None):
    """Run from the track's start until the leading wheelset is ``margin_after`` past the
    blade's transition, saved densely over the switch."""
    import jax.numpy as jnp

    from ..dynamics.simulation import simulate

    to = track.turnout
    asm = model.assemble()
    x_lead = float(jnp.max(asm.ws_x))
    s0 = float(track.s_k[0]) - float(jnp.min(asm.ws_x)) + 1.0
    t_end = (float(to.tip + to.transition) + margin_after - x_lead - s0) / speed
    t_from = max((float(to.tip) - margin_before - x_lead - s0) / speed, 0.0)
    n = n_save or int(max(2001, (t_end - t_from) * speed / 0.01))
    ts = np.concatenate([[0.0], np.linspace(t_from, t_end, n)]) if t_from > 0 else \
        np.linspace(0.0, t_end, n)
    sol = simulate(model, speed, ts=jnp.asarray(ts), track=track, s0=s0, solver="tsit5")
    return sol, s0


def turnout_metrics(model, sol, s0, track) -> dict:
    """Peak forces, Y/Q, phases of the wheel that meets the blade (every wheelset)."""
    import jax.numpy as jnp

    from ..analysis.safety import (
        axle_lateral_force,
        climb_risk,
        nadal_limit,
        prudhomme_limit,
        y_over_q_from_contact,
    )
    from ..track.turnout import phases, total_reaction

    to = track.turnout
    j = 0 if to.side == -1 else 1
    asm = model.assemble()
    t = np.asarray(sol.t)
    g2 = float(model.geometry.flange_angle)
    f0 = float(model.flange.f0)
    yq = np.asarray(y_over_q_from_contact(sol.contact, model.wheelsets.wheel_load, g2))
    limit = float(nadal_limit(g2, f0))
    sum_y = np.abs(np.asarray(axle_lateral_force(sol.contact.Y)))  # (nt, nw)
    axle_load = 2.0 * float(np.max(np.asarray(model.wheelsets.wheel_load)))
    out = {"speed_m_s": float(sol.speed), "standard": to.name, "tip_m": float(to.tip),
           "prudhomme_limit_kN": float(prudhomme_limit(axle_load)) / 1e3,
           "geometric_point_II_m": to.geometric_points()[0],
           "geometric_transition_end_m": to.geometric_points()[1],
           "nadal_limit": limit, "flange_angle_deg": math.degrees(g2), "f0": f0, "wheelsets": []}
    for k in range(model.n_wheelsets):
        s_w = float(s0) + float(sol.speed) * t + float(asm.ws_x[k])
        n2 = np.asarray(sol.contact.N2)[:, k, j]
        n3 = np.asarray(sol.contact.N3)[:, k, j]
        ns = np.asarray(total_reaction(jnp.asarray(n2), jnp.asarray(n3), g2, to.blade_angle))
        ph, (b2, b3) = phases(s_w, n2, n3)
        seq = [int(p) for i, p in enumerate(ph) if p and (i == 0 or p != ph[i - 1])]
        risk = climb_risk(t, yq[:, k, j], limit, speed=float(sol.speed))
        out["wheelsets"].append({
            "wheelset": k + 1, "peak_N2_kN": float(n2.max() / 1e3), "peak_N3_kN": float(n3.max() / 1e3),
            "peak_N_sigma_kN": float(ns.max() / 1e3), "max_Y_over_Q": float(yq[:, k, j].max()),
            "max_sum_Y_kN": float(sum_y[:, k].max() / 1e3),
            "phase_II_from_m": b2, "phase_III_from_m": b3, "phase_sequence": seq,
            "climb_flagged": bool(risk.flagged)})
    return out


def run_turnout(vehicle="loco_2te116_worn", speed=10.0, out=None, track=None, progress=True):
    """Run the passage and write ``turnout_<V>ms.csv``, ``turnout_<V>ms.png`` and
    ``turnout_<V>ms.json`` into ``out`` (if given). Returns the metrics dict."""
    import jax.numpy as jnp

    from ..io.bundled import bundled_vehicle
    from .._util.files import atomic_write, json_safe
    from ..track.turnout import total_reaction

    model = bundled_vehicle(vehicle) if isinstance(vehicle, str) else vehicle
    track = track if track is not None else default_turnout_track()
    if track.turnout is None:
        raise ValueError("the track has no [turnout]")
    sol, s0 = _solve(model, speed, track)
    if not sol.success:
        raise SolveError(f"solve failed: {sol.message}")
    met = turnout_metrics(model, sol, s0, track)
    if out is None:
        return met
    to = track.turnout
    j = 0 if to.side == -1 else 1
    g2 = float(model.geometry.flange_angle)
    asm = model.assemble()
    t = np.asarray(sol.t)
    s1 = s0 + speed * t + float(asm.ws_x[0])
    n2 = np.asarray(sol.contact.N2)[:, 0, j]
    n3 = np.asarray(sol.contact.N3)[:, 0, j]
    ns = np.asarray(total_reaction(jnp.asarray(n2), jnp.asarray(n3), g2, to.blade_angle))
    from ..analysis.safety import y_over_q_from_contact
    from ..track.turnout import phases

    yq = np.asarray(y_over_q_from_contact(sol.contact, model.wheelsets.wheel_load, g2))[:, 0, j]
    ph, _ = phases(s1, n2, n3)
    eta = 0.5 * math.pi - float(to.blade_angle)
    cols = {"t_s": t, "s_ws1_m": s1, "N2_kN": n2 / 1e3, "N3_kN": n3 / 1e3, "N_sigma_kN": ns / 1e3,
            "P2_kN": n2 * math.cos(g2) / 1e3, "H2_kN": n2 * math.sin(g2) / 1e3,
            "P3_kN": n3 * math.sin(eta) / 1e3, "H3_kN": n3 * math.cos(eta) / 1e3,
            "phase": ph.astype(float), "ws1_y_mm": np.asarray(sol.y[:, 0]) * 1e3, "Y_over_Q": yq,
            "w_blade_mm": np.asarray(to.protrusion(jnp.asarray(s1))) * 1e3}
    out = Path(out)
    tag = f"turnout_{speed:g}ms"
    names = list(cols)
    data = np.column_stack([cols[n] for n in names])
    fig = _figure(s1, n2, n3, ns, ph, met, to)

    def write_csv(fh):
        fh.write(",".join(names) + "\n")
        for row in data:
            fh.write(",".join(f"{v:.9g}" for v in row) + "\n")

    atomic_write(out / f"{tag}.csv", write_csv)
    atomic_write(out / f"{tag}.json", lambda fh: fh.write(json.dumps(json_safe(met), indent=2) + "\n"))
    atomic_write(out / f"{tag}.png", lambda fh: fig.savefig(fh, dpi=120, format="png"), mode="wb")
    return met


def _figure(s, n2, n3, ns, ph, met, to):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 4.2))
    sel = (s > float(to.tip) - 5.0) & (s < float(to.tip + to.transition) + 8.0)
    ax.plot(s[sel], n2[sel] / 1e3, "C0-", label="N2 (stock rail, K2)")
    ax.plot(s[sel], n3[sel] / 1e3, "C3-", label="N3 (switch blade, K3)")
    ax.plot(s[sel], ns[sel] / 1e3, "k--", lw=1.0, label="N_Σ (eq. 17)")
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
