"""The main job: reproduce the paper's straight-track results (Figs. 4–8 and the reported
period, wavelength and maximum yaw) with the worn-flange 2TE116 locomotive.

Procedure: the leading bogie and its three wheelsets start displaced laterally by ``kick``
(default 8 mm, just inside the flange clearance); the locomotive runs on straight track at
10, 20 and 30 m/s for ``t_end`` seconds. Metrics are taken over ``t >= settle``, once the
transient is over: the period from the zero crossings of wheelset 1's lateral displacement,
wavelength = V·period, and the maximum |ψ| of the leading bogie's wheelsets.
"""

from __future__ import annotations

from .._util.errors import SolveError

import json
from pathlib import Path

import numpy as np

from ..plotting import figures as plotting
from ..io.bundled import bundled_vehicle_path
from .._util.files import atomic_write, json_safe
from ..analysis.metrics import hunting_metrics
from ..dynamics.simulation import simulate
from ..dynamics.stability import critical_speed
from ..io.vehicle_file import load_vehicle
from ..dynamics.initial import lateral_kick

__all__ = ["PAPER_VALUES", "run_paper", "paper_metrics"]

#: Reported by the paper for 30 m/s (straight track, extremely worn flanges).
PAPER_VALUES = {"period_s": 0.72, "wavelength_m": 21.6, "max_yaw_rad": 0.0028}
TOLERANCES = {"period_s": 0.10, "wavelength_m": 0.10, "max_yaw_rad": 0.30}


def paper_metrics(sol, settle: float) -> dict:
    """Period, wavelength, maximum yaw, spin oscillation and peak forces of one run."""
    t = np.asarray(sol.t)
    v = float(sol.speed)
    hm = hunting_metrics(t, np.asarray(sol.y[:, 0]), settle)
    sel = t >= settle
    psi = np.abs(np.asarray(sol.psi[sel, :3]))
    om = np.asarray(sol.omega[sel, :3])
    spin_amp = float(np.max((om.max(axis=0) - om.min(axis=0)) / 2.0))
    return {
        "speed_m_s": v,
        "period_s": hm["period"],
        "wavelength_m": hm["period"] * v,
        "max_yaw_rad": float(psi.max()),
        "max_lateral_m": float(np.abs(np.asarray(sol.y[sel, :3])).max()),
        "cycles_measured": hm["n_cycles"],
        "spin_oscillation_rad_s": spin_amp,
        "spin_oscillation_rel": spin_amp / (v / 0.525),
        "max_flange_force_N": float(np.asarray(sol.contact.N2[sel]).max()),
        "min_tread_force_N": float(np.asarray(sol.contact.N1[sel]).min()),
        "solver_steps": int(sol.num_steps),
        "solve": sol.message,
    }


def run_paper(out_dir, vehicle: str = "loco_2te116_worn", speeds=(10.0, 20.0, 30.0),
              t_end: float = 20.0, settle: float | None = None, kick: float = 0.008,
              progress: bool = True, n_save: int = 4001) -> dict:
    """Run the reproduction, write the figures and ``summary.json`` to ``out_dir``, return the
    summary. Nothing is written unless every run succeeds."""
    from tqdm import tqdm

    if settle is None:
        settle = min(12.0, 0.6 * t_end)
    if not 0.0 <= settle < t_end:
        raise ValueError(f"settle: must lie in [0, t_end) (got {settle:g} with t_end {t_end:g})")
    out = Path(out_dir)
    model = load_vehicle(bundled_vehicle_path(vehicle))
    runs = {}
    for v in tqdm(list(speeds), desc="paper runs", unit="run", disable=not progress):
        sol = simulate(model, float(v), t_end, init=lateral_kick(model, kick), solver="tsit5",
                       n_save=n_save)
        if not sol.success:
            raise SolveError(f"the run at {v:g} m/s failed: {sol.message}")
        runs[float(v)] = sol
    crit = critical_speed(model, v_min=2.0, v_max=80.0)
    metrics = {f"{v:g}": paper_metrics(s, settle) for v, s in runs.items()}
    ref_v = 30.0 if 30.0 in runs else max(runs)
    m30 = metrics[f"{ref_v:g}"]
    summary = {
        "vehicle": model.name,
        "speed_m_s": ref_v,
        "period_s": m30["period_s"],
        "wavelength_m": m30["wavelength_m"],
        "max_yaw_rad": m30["max_yaw_rad"],
        "paper": PAPER_VALUES,
        "relative_error": {k: (m30[k] - PAPER_VALUES[k]) / PAPER_VALUES[k] for k in PAPER_VALUES},
        "tolerance": TOLERANCES,
        "within_tolerance": {k: abs(m30[k] - PAPER_VALUES[k]) <= TOLERANCES[k] * PAPER_VALUES[k]
                             for k in PAPER_VALUES},
        "linear_critical_speed_m_s": crit.speed,
        "linear_hunting_frequency_hz": crit.frequency,
        "runs": metrics,
        "settings": {"t_end_s": t_end, "settle_s": settle, "kick_m": kick,
                     "initial": sorted(lateral_kick(model, kick))},
    }
    figures = {}
    sol = runs[ref_v]
    window = (max(settle, t_end - 5.0), t_end)  # the settled motion, as in the paper's figures
    figures["fig4_lateral.png"] = plotting.plot_lateral(sol, t_range=window)
    figures["fig5_yaw.png"] = plotting.plot_yaw(sol, t_range=window)
    for v, s in runs.items():
        figures[f"fig6_spin_{v:g}ms.png"] = plotting.plot_spin(s, t_range=window)
    figures["fig7_normal_loads.png"] = plotting.plot_normal_loads(sol, 0, t_range=window)
    figures["fig8_sliding_speed.png"] = plotting.plot_sliding(sol, 2, t_range=window)
    figures[f"overview_{ref_v:g}ms.png"] = plotting.plot_run(sol)
    out.mkdir(parents=True, exist_ok=True)
    for name, fig in figures.items():
        plotting.save(fig, out / name)
    atomic_write(out / "summary.json",
                 lambda fh: json.dump(json_safe(summary), fh, indent=2, allow_nan=False))
    summary["figures"] = sorted(figures)
    return summary


def format_table(summary: dict) -> str:
    """The printed table: period, wavelength, maximum yaw at 30 m/s beside the paper's values."""
    rows = [("period, s", "period_s", "{:.3f}"), ("wavelength, m", "wavelength_m", "{:.2f}"),
            ("max wheelset yaw, rad", "max_yaw_rad", "{:.5f}")]
    lines = [f"{'quantity':24s}{'wheelrail':>12s}{'paper':>10s}{'error':>9s}{'tol':>7s}"]
    for label, key, fmt in rows:
        err = summary["relative_error"][key]
        ok = "ok" if summary["within_tolerance"][key] else "OUT"
        lines.append(f"{label:24s}{fmt.format(summary[key]):>12s}"
                     f"{fmt.format(summary['paper'][key]):>10s}{err:>+8.1%}"
                     f"{TOLERANCES[key]:>6.0%} {ok}")
    lines.append("")
    lines.append(f"{'V, m/s':>8s}{'period, s':>11s}{'max yaw, rad':>14s}{'spin osc., rad/s':>18s}"
                 f"{'max N2, kN':>12s}")
    for key, m in summary["runs"].items():
        lines.append(f"{float(key):8.0f}{m['period_s']:11.3f}{m['max_yaw_rad']:14.5f}"
                     f"{m['spin_oscillation_rad_s']:18.4f}{m['max_flange_force_N'] / 1e3:12.1f}")
    lines.append(f"linear critical speed {summary['linear_critical_speed_m_s']:.2f} m/s, "
                 f"hunting {summary['linear_hunting_frequency_hz']:.2f} Hz")
    return "\n".join(lines)
