"""``wheelrail fit``: fit Tkachenko's coefficients (and f0) to the curves and time histories of
a fit configuration (:mod:`wheelrail.io.fit_config`), then write the outputs, all or nothing.

Outputs of :func:`run_fit_config`: the vehicle file with the fitted ``[creep]`` (and, for
dynamic fits, ``[flange] f0``) values in place, comments kept; ``<out>.report.json`` with the
fit's outcome, errors, parameters with 95 % intervals, singular values, correlations and the
named undetermined combinations; ``<out>.log.csv`` (loss and parameters per iteration); and
optionally a figure of data against fit (:func:`wheelrail.plotting.fit.plot_fit`).
"""

from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from .._util.files import atomic_write_all, json_safe
from ..analysis import identification as idf
from ..analysis.fit_residuals import residual_function
from ..io.fit_config import FitConfigError, load_fit_config, update_toml_values  # noqa: F401

__all__ = ["run_fit_config"]


def run_fit_config(cfg, out, method=None, plot=None, progress=True, max_steps=None) -> dict:
    """Run the fit of a configuration (a path, or the dict of
    :func:`~wheelrail.io.fit_config.load_fit_config`) and write its outputs (see the module
    docstring) once everything is computed and drawn. ``method`` and ``max_steps`` override
    the configuration's. Returns the report dict (``report["converged"]`` says whether the
    fit converged; the best point and the diagnostics are written either way)."""
    if not isinstance(cfg, dict):
        cfg = load_fit_config(cfg)
    if max_steps is not None:
        cfg = {**cfg, "max_steps": max_steps}
    method = method or cfg["method"]
    qs, dyn, model = cfg["quasi_static"], cfg["dynamic"], cfg["model"]
    fn = residual_function(model, qs, dyn)  # forward mode: LM, Adam (jacfwd), identifiability
    fn_opt = residual_function(model, qs, dyn, "reverse") if method == "lbfgs" else fn
    space = cfg["space"]
    kw = dict(method=method, max_steps=cfg["max_steps"], rtol=cfg["rtol"],
              learning_rate=cfg["learning_rate"], progress=progress, grad="forward",
              stall_rtol=cfg.get("stall_rtol", idf.STALL_RTOL))
    current, stage_log, iters, wall = dict(cfg["start"]), [], 0, 0.0
    for st in cfg.get("stages", []):
        sp = idf.default_space(current, dynamic=dyn is not None, free=list(st))
        r = idf.fit(fn_opt, sp, current, **kw)
        current = r.values
        iters, wall = iters + r.n_iter, wall + r.wall_s
        stage_log.append({"free": list(st), "iterations": r.n_iter, "loss": r.loss,
                          "message": r.message, "wall_s": r.wall_s})
    space = idf.ParameterSpace(space.free, {k: v for k, v in current.items() if k not in space.free})
    res = idf.fit(fn_opt, space, current, **kw)
    res.n_iter += iters
    res.wall_s += wall
    keys = [k for k in idf.TKACHENKO_KEYS] + (["f0"] if dyn is not None else [])
    # one Jacobian (and the residuals) over the gauge keys and the free set, for both reports
    both = tuple(dict.fromkeys([k for k in keys if k in res.values] + list(space.free)))
    jac, r = idf.log_jacobian(fn, res.values, both, with_residuals=True)
    ident = idf.identifiability(fn, res.values, space.free, residuals=r, jacobian=(jac, both))
    gauge = idf.gauge_check(fn, res.values, keys=tuple(keys), jacobian=(jac, both))
    values = idf.normalise_gauge(res.values)
    simulated = None
    if dyn is not None:  # the time histories with the fitted values (errors and figure)
        vals = {k: jnp.asarray(v) for k, v in res.values.items()}
        # one compiled program (run eagerly, every post-processing op would compile alone)
        simulated = jax.jit(lambda v: idf.simulate_signals(idf.apply_parameters(model, v), dyn))(
            vals)
    report = {
        "method": method, "converged": res.converged, "message": res.message,
        "iterations": res.n_iter, "wall_s": res.wall_s, "loss": res.loss, "stages": stage_log,
        "n_residuals": ident["n_residuals"],
        "rms_residual": math.sqrt(2 * res.loss / max(ident["n_residuals"], 1)),
        "free": list(space.free), "fixed_in_fit": dict(space.fixed),
        "gauge": ("d_x = d_y = 1 and Ψ0 held during the fit (exact symmetries of eqs. 1-3); "
                  "reported values renormalised so that max k_x = 1, i.e. Ψ0 = peak "
                  "longitudinal adhesion"),
        "start": cfg["start"], "fitted_in_fit_gauge": res.values, "fitted": values,
        "errors": _errors(cfg, res.values, simulated),
        "identifiability": ident, "gauge_check": gauge,
        "data": {"curves": [str(c.source) for c in cfg["curves"]],
                 "histories": [str(h.source) for h in cfg["histories"]]},
    }
    out = Path(out)
    creep = {k: values[k] for k in idf.TKACHENKO_KEYS}
    text = cfg["vehicle_path"].read_text()
    text = update_toml_values(text, "creep", creep)
    if dyn is not None and "f0" in space.free:
        text = update_toml_values(text, "flange", {"f0": values["f0"]})
    report_path = out.with_suffix(".report.json")
    log_path = out.with_suffix(".log.csv")
    body = json.dumps(json_safe(report), indent=2, ensure_ascii=False)
    log_text = _log_csv(res.log, space.free)
    image = None
    if plot:  # matplotlib only when asked for (``import wheelrail`` imports this module)
        from ..plotting.figures import render
        from ..plotting.fit import plot_fit

        fig = plot_fit(res.values, cfg["curves"], cfg["histories"], dyn,
                       None if simulated is None else simulated[0])
        image = render(fig, format=Path(plot).suffix[1:] or "png", dpi=120)
    writes = [(out, lambda fh: fh.write(text), "w"),
              (report_path, lambda fh: fh.write(body + "\n"), "w"),
              (log_path, lambda fh: fh.write(log_text), "w")]
    if image is not None:
        writes.append((plot, lambda fh: fh.write(image), "wb"))
    atomic_write_all(writes)
    report["outputs"] = {"vehicle": str(out), "report": str(report_path), "log": str(log_path),
                         "plot": str(plot) if plot else None}
    return report


def _errors(cfg: dict, values: dict, simulated=None) -> dict:
    """RMS errors: per adhesion curve and direction in % of its peak; per time-history signal
    in % of its RMS (``simulated``: the (signals, ok) of the fitted values)."""
    out = {}
    vals = {k: jnp.asarray(v) for k, v in values.items()}
    law = idf.law_from(vals)
    for c in cfg["curves"]:
        for ax in ("x", "y"):
            s, a, _ = c.select(ax)
            if len(s) == 0:
                continue
            k = law.kx(jnp.asarray(s)) if ax == "x" else law.ky(jnp.asarray(s))
            err = np.asarray(law.psi0 * k) - a
            out[f"{Path(c.source).name}:{ax}"] = {
                "rms_percent_of_peak": float(100 * np.sqrt(np.mean(err ** 2)) / np.max(np.abs(a))),
                "max_percent_of_peak": float(100 * np.max(np.abs(err)) / np.max(np.abs(a))),
                "peak_data": float(np.max(a)), "peak_fit": float(np.max(np.asarray(law.psi0 * k))),
            }
    dyn = cfg["dynamic"]
    if dyn is not None:
        sim, ok = simulated
        sim, tgt, w = np.asarray(sim), np.asarray(dyn.target), np.asarray(dyn.weight)
        for i, h in enumerate(cfg["histories"]):
            for j, s in enumerate(dyn.signals):
                sel = w[i, j] > 0
                e = (sim[i, j] - tgt[i, j])[sel]
                rms = np.sqrt(np.mean(tgt[i, j][sel] ** 2))
                out[f"{Path(h.source).name}:{s}"] = {
                    "rms_percent_of_signal_rms": float(100 * np.sqrt(np.mean(e ** 2)) / rms) if rms > 0 else None,
                    "solve_ok": bool(ok[i])}
    return out


def _log_csv(log, names) -> str:
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(["iter", "loss", *names])
    for e in log:
        w.writerow([e["iter"], f"{e['loss']:.10g}", *(f"{e[n]:.10g}" for n in names)])
    return buf.getvalue()
