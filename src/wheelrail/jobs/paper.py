"""The main job: reproduce the paper's straight-track results (Figs. 4–8 and the reported
period, wavelength and maximum yaw) with the worn-flange 2TE116 locomotive.

Procedure: the leading bogie and its three wheelsets start displaced laterally by ``kick``
(default 8 mm, just inside the flange clearance); the locomotive runs on straight track at
10, 20 and 30 m/s for ``t_end`` seconds. Metrics are taken over ``t >= settle``, once the
transient is over: the period from the zero crossings of wheelset 1's lateral displacement,
wavelength = V·period, and the maximum |ψ| of the leading bogie's wheelsets.
"""

from __future__ import annotations

import json
from pathlib import Path

from .._util.errors import SolveError
from .._util.files import atomic_write_all, json_safe
from ..analysis.paper_metrics import PAPER_VALUES, TOLERANCES, paper_metrics
from ..dynamics.initial import lateral_kick
from ..dynamics.simulation import simulate
from ..dynamics.stability import critical_speed
from ..io.vehicle_file import load_vehicle_ref
from ..plotting import figures as plotting

__all__ = ["format_table", "run_paper"]


def run_paper(out_dir, vehicle="loco_2te116_worn", speeds=(10.0, 20.0, 30.0),
              t_end: float = 20.0, settle: float | None = None, kick: float = 0.008,
              progress: bool = True, n_save: int = 4001) -> dict:
    """Run the reproduction with ``vehicle`` (a model, a bundled name or a vehicle file), write
    the figures and ``summary.json`` to ``out_dir``, return the summary. Nothing is written
    unless every run succeeds and every figure is drawn."""
    from tqdm import tqdm

    if settle is None:
        settle = min(12.0, 0.6 * t_end)
    if not 0.0 <= settle < t_end:
        raise ValueError(f"settle: must lie in [0, t_end) (got {settle:g} with t_end {t_end:g})")
    out = Path(out_dir)
    model = load_vehicle_ref(vehicle, "vehicle") if isinstance(vehicle, (str, Path)) else vehicle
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
    images = {name: plotting.render(fig) for name, fig in figures.items()}
    body = json.dumps(json_safe(summary), indent=2, allow_nan=False)
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_all([(out / name, lambda fh, data=data: fh.write(data), "wb")
                      for name, data in images.items()]
                     + [(out / "summary.json", lambda fh: fh.write(body), "w")])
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
