"""``wheelrail sweep``: a sweep configuration, run and written, all or nothing.

Load (:func:`wheelrail.io.sweep_config.load_sweep_config`) → plan and check
(:func:`wheelrail.analysis.sweep.plan_sweep`, before anything is compiled) → run → figure and
files (:mod:`wheelrail.io.sweep_files`), written only once every point has run.
"""

from __future__ import annotations

import time

import numpy as np

from .._util.errors import InputError, SolveError
from ..analysis.sweep import SweepPlan, SweepResult, execute_sweep, plan_sweep
from ..io.sweep_config import SweepConfigError
from ..io.sweep_files import write_sweep_files
from ..plotting.figures import render
from ..plotting.sweep import plot_sweep

__all__ = ["merge_variants", "plan_sweep_config", "run_sweep_config"]

#: the settings of a configuration repeated, resolved to SI, in ``sweep.json``
_RESOLVED = ("vehicle", "t_end", "settle", "backend", "chunk_size", "memory_limit_mb",
             "histories", "metrics", "solver", "dt", "rtol", "atol", "max_steps", "save_hz",
             "init", "n_workers")


def plan_sweep_config(cfg: dict, progress: bool = True, model=None, init=None) -> SweepPlan:
    """The checked :class:`~wheelrail.analysis.sweep.SweepPlan` of a loaded configuration
    (for ``model`` from ``init``, default the configuration's vehicle and start); a setting
    the engine refuses raises :class:`~wheelrail.io.sweep_config.SweepConfigError` (one
    line), before anything is compiled."""
    try:
        return plan_sweep(cfg["model"] if model is None else model, cfg["points"],
                          cfg["t_end"], init=cfg["init"] if init is None else init,
                          metrics=cfg["metrics"], settle=cfg["settle"],
                          chunk_size=cfg["chunk_size"], memory_limit_mb=cfg["memory_limit_mb"],
                          dt=cfg["dt"], solver=cfg["solver"], progress=progress,
                          keep_histories=cfg["histories"], backend=cfg["backend"],
                          client=cfg.get("scheduler"), rtol=cfg["rtol"], atol=cfg["atol"],
                          max_steps=cfg["max_steps"], save_hz=cfg["save_hz"], devices=None,
                          n_workers=cfg["n_workers"], threads=cfg.get("threads"))
    except InputError:
        raise
    except ValueError as err:
        raise SweepConfigError(f"{cfg['path']}: {err}") from None


def run_sweep_config(cfg: dict, out_dir, progress: bool = True) -> SweepResult:
    """Run a loaded configuration (:func:`~wheelrail.io.sweep_config.load_sweep_config`) and
    write ``sweep.csv``, ``sweep.json``, ``sweep.png`` (and ``sweep_histories.npz`` with
    ``histories = true``) to ``out_dir``, each atomically, only once everything has been
    computed. Bad settings raise :class:`~wheelrail.InputError` before anything runs; if every
    point fails, :class:`~wheelrail.SolveError` and nothing is written. Returns the
    :class:`~wheelrail.analysis.sweep.SweepResult`."""
    t0 = time.perf_counter()
    if cfg.get("variants"):
        # every variant planned (and so checked) before the first one runs
        plans = [(label, plan_sweep_config(cfg, progress, model, init))
                 for label, model, init in cfg["variants"]]
        res = merge_variants(cfg["variant_axis"],
                             [(label, execute_sweep(plan, time.perf_counter()))
                              for label, plan in plans], t0, cfg.get("variant_unit", ""))
    else:
        res = execute_sweep(plan_sweep_config(cfg, progress), t0)
    if res.n_failed == res.n_points:
        raise SolveError(f"every point of the sweep failed ({res.table['message'][0]}); "
                         f"nothing written")
    png = render(plot_sweep(res), dpi=120)
    resolved = {k: cfg[k] for k in _RESOLVED}
    resolved["threads"] = cfg.get("threads")
    if cfg.get("variants"):
        resolved["variants"] = {"axis": cfg["variant_axis"],
                                "values": [label for label, _, _ in cfg["variants"]],
                                "init": [init for _, _, init in cfg["variants"]]}
    resolved["grid"] = {k: v.tolist() for k, v in cfg["points"].axes.items()}
    write_sweep_files(out_dir, res, {"config_file": cfg["path"], "config": cfg["raw"],
                                     "resolved": resolved}, png)
    return res


def merge_variants(axis: str, results, t0: float, unit: str = "") -> SweepResult:
    """One :class:`~wheelrail.analysis.sweep.SweepResult` of the sweeps of several vehicles
    ``[(label, result), ...]``: their tables one after the other, with the column ``axis``
    (the label: a vehicle's name as given, or the varied file key's value in SI) first; the
    figure draws one line per variant (``axes``: the first grid axis, then ``axis``); ``info``
    keeps each variant's own under ``variants``, with the summed timings."""
    first = results[0][1]
    labels = [label for label, _ in results]
    numeric = all(isinstance(v, float) for v in labels)
    col = np.concatenate([np.full(r.n_points, label, dtype=float if numeric else object)
                          for label, r in results])
    table = {axis: col}
    for k in first.table:
        table[k] = np.concatenate([np.asarray(r.table[k]) for _, r in results])
    histories = None
    if first.histories is not None:
        histories = {"t": first.histories["t"],
                     "ws1.y": np.concatenate([r.histories["ws1.y"] for _, r in results])}
    info = dict(first.info)
    names = list(dict.fromkeys(str(r.info.get("vehicle", label)) for label, r in results))
    info["vehicle"] = (f"{names[0]}, {axis} varied" if len(names) == 1
                       else ", ".join(names))
    info["n_points"] = int(col.size)
    for key in ("n_chunks", "padded_points"):
        info[key] = int(sum(r.info.get(key, 0) for _, r in results))
    for key in ("compile_s", "run_s"):
        info[key] = float(sum(r.info.get(key, 0.0) for _, r in results))
    steps = table["steps"]
    info["steps"] = {"mean": float(np.mean(steps)), "max": int(np.max(steps)),
                     "total": int(np.sum(steps))}
    info["init"] = [r.info.get("init") for _, r in results]
    info["wall_s"] = time.perf_counter() - t0
    info["vehicle_seconds_per_wall_second"] = (col.size * float(info.get("t_end_s", 0.0))
                                               / info["wall_s"])
    info["variants"] = [{"label": label, **r.info} for label, r in results]
    units = dict(first.units)
    units[axis] = unit if numeric else ""
    axes = [first.axes[0], axis, *first.axes[1:]]
    return SweepResult(table=table, axes=axes, metrics=first.metrics, info=info,
                       histories=histories, units=units)
