"""``wheelrail sweep``: a sweep configuration, run and written, all or nothing.

Load (:func:`wheelrail.io.sweep_config.load_sweep_config`) → plan and check
(:func:`wheelrail.analysis.sweep.plan_sweep`, before anything is compiled) → run → figure and
files (:mod:`wheelrail.io.sweep_files`), written only once every point has run.
"""

from __future__ import annotations

import time

from .._util.errors import InputError, SolveError
from ..analysis.sweep import SweepPlan, SweepResult, execute_sweep, plan_sweep
from ..io.sweep_config import SweepConfigError
from ..io.sweep_files import write_sweep_files
from ..plotting.figures import render
from ..plotting.sweep import plot_sweep

__all__ = ["plan_sweep_config", "run_sweep_config"]

#: the settings of a configuration repeated, resolved to SI, in ``sweep.json``
_RESOLVED = ("vehicle", "t_end", "settle", "backend", "chunk_size", "memory_limit_mb",
             "histories", "metrics", "solver", "dt", "rtol", "atol", "max_steps", "save_hz",
             "init", "n_workers")


def plan_sweep_config(cfg: dict, progress: bool = True) -> SweepPlan:
    """The checked :class:`~wheelrail.analysis.sweep.SweepPlan` of a loaded configuration;
    a setting the engine refuses raises :class:`~wheelrail.io.sweep_config.SweepConfigError`
    (one line), before anything is compiled."""
    try:
        return plan_sweep(cfg["model"], cfg["points"], cfg["t_end"], init=cfg["init"],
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
    plan = plan_sweep_config(cfg, progress)
    res = execute_sweep(plan, t0)
    if res.n_failed == res.n_points:
        raise SolveError(f"every point of the sweep failed ({res.table['message'][0]}); "
                         f"nothing written")
    png = render(plot_sweep(res), dpi=120)
    resolved = {k: cfg[k] for k in _RESOLVED}
    resolved["threads"] = cfg.get("threads")
    resolved["grid"] = {k: v.tolist() for k, v in cfg["points"].axes.items()}
    write_sweep_files(out_dir, res, {"config_file": cfg["path"], "config": cfg["raw"],
                                     "resolved": resolved}, png)
    return res
