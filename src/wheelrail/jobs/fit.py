"""``wheelrail fit``: the fit configuration file (TOML), the run, and its outputs.

Configuration (paths relative to the configuration file)::

    [fit]
    vehicle = "loco_2te116_worn"  # bundled name or path: start values, the model of dynamic
                                  # fits, and the template of the fitted vehicle file
    method = "lm"                 # lm | adam | lbfgs (the command line's --method overrides)
    max_steps = 300
    free = ["ax", "bx", ...]      # optional; default: every coefficient but the gauge
                                  # (d_x, d_y, Ψ0), plus f0 when there are time histories
    stages = [["cx", "cy", "f0"]] # optional preliminary fits of a few parameters, in order,
                                  # each starting from the last (continuation for dynamic
                                  # fits, whose loss is not convex far from the optimum)
    learning_rate = 0.05          # Adam only
    rtol = 1e-8                   # LM's Cauchy test / Adam's relative loss change
    stall_rtol = 1e-6             # LM: converged when the loss falls by less than this
                                  # (relative) over 20 accepted steps

    [start]                       # optional start values overriding the vehicle's
    cx = 0.003

    [quasi_static]
    curves = ["polach_dry.csv"]   # adhesion curves (docs/curve_format.md)

    [dynamic]
    histories = ["twin_10.csv", "twin_20.csv", "twin_30.csv"]  # time histories
    signals = ["ws1.y", "ws1.psi", "ws1.w2.N2"]  # optional: default every shared signal
    dt = "1 ms"                   # constant step of the solves (one compile for all speeds)

Outputs of :func:`run_fit_config`: the vehicle file with the fitted ``[creep]`` (and, for
dynamic fits, ``[flange] f0``) values in place, comments kept; ``<out>.report.json`` with the
fit's outcome, errors, parameters with 95 % intervals, singular values, correlations and the
named undetermined combinations; ``<out>.log.csv`` (loss and parameters per iteration); and
optionally a figure of data against fit.
"""

from __future__ import annotations

from .._util.errors import InputError

import csv
import io
import json
import math
import re
from pathlib import Path

import jax.numpy as jnp
import numpy as np

from ..analysis import identification as idf

__all__ = ["FitConfigError", "load_fit_config", "run_fit_config", "update_toml_values"]


class FitConfigError(InputError):
    """A fit configuration that cannot be used (one line, naming the key)."""


FIT_KEYS = {"vehicle", "method", "max_steps", "free", "learning_rate", "rtol", "stages",
            "stall_rtol"}
METHODS = ("lm", "adam", "lbfgs")


def load_fit_config(path) -> dict:
    """Read and check a fit configuration; returns a dict with resolved paths and loaded
    curves/histories (raises :class:`FitConfigError` or :class:`wheelrail.io.curves.CurveError`)."""
    from ..io.curves import load_adhesion_curve, load_time_history
    from ..io.bundled import bundled_vehicle_path
    from ..io.toml import read_toml
    from .._util.units import UnitError, parse_quantity
    from ..io.vehicle_file import load_vehicle

    path = Path(path)
    doc = read_toml(path, FitConfigError)
    known = {"fit", "start", "quasi_static", "dynamic"}
    for key in doc:
        if key not in known:
            raise FitConfigError(f"{path}: [{key}]: unknown section (known: {', '.join(sorted(known))})")
    fit = doc.get("fit", {})
    if not isinstance(fit, dict):
        raise FitConfigError(f"{path}: [fit] must be a table")
    for key in fit:
        if key not in FIT_KEYS:
            raise FitConfigError(f"{path}: [fit] {key}: unknown key (known: {', '.join(sorted(FIT_KEYS))})")
    base = path.parent

    def resolve(p):
        q = Path(p)
        return q if q.is_absolute() else base / q

    vehicle_name = fit.get("vehicle", "loco_2te116_worn")
    try:
        vpath = bundled_vehicle_path(str(resolve(vehicle_name)) if str(vehicle_name).endswith(".toml")
                                     else vehicle_name)
    except FileNotFoundError as err:
        raise FitConfigError(f"{path}: [fit] vehicle: {err}") from None
    model = load_vehicle(vpath)
    method = fit.get("method", "lm")
    if method not in METHODS:
        raise FitConfigError(f"{path}: [fit] method: '{method}' is not one of {', '.join(METHODS)}")
    max_steps = fit.get("max_steps", 300)
    if not isinstance(max_steps, int) or isinstance(max_steps, bool) or max_steps < 1:
        raise FitConfigError(f"{path}: [fit] max_steps: must be an integer >= 1")
    for key in ("learning_rate", "rtol", "stall_rtol"):
        if key in fit and not (isinstance(fit[key], (int, float)) and fit[key] > 0
                               and math.isfinite(fit[key])):
            raise FitConfigError(f"{path}: [fit] {key}: must be a number > 0")
    try:
        start = idf.model_parameters(model)
    except ValueError as err:
        raise FitConfigError(f"{path}: [fit] vehicle: {err}") from None
    for key, val in doc.get("start", {}).items():
        if key not in idf.ALL_KEYS:
            raise FitConfigError(f"{path}: [start] {key}: unknown parameter (known: {', '.join(idf.ALL_KEYS)})")
        if not isinstance(val, (int, float)) or isinstance(val, bool) or not math.isfinite(val) or val <= 0:
            raise FitConfigError(f"{path}: [start] {key}: must be a finite number > 0")
        lo, hi = idf.BOUNDS.get(key, (0.0, math.inf))
        if not lo < val < hi:
            raise FitConfigError(f"{path}: [start] {key}: must lie in ({lo:g}, {hi:g})")
        start[key] = float(val)

    def file_list(section, key):
        sec = doc.get(section)
        if sec is None:
            return []
        if not isinstance(sec, dict):
            raise FitConfigError(f"{path}: [{section}] must be a table")
        items = sec.get(key)
        if not isinstance(items, list) or not items or not all(isinstance(i, str) for i in items):
            raise FitConfigError(f"{path}: [{section}] {key}: must be a non-empty list of file names")
        return [resolve(i) for i in items]

    curves = [load_adhesion_curve(p) for p in file_list("quasi_static", "curves")]
    histories = [load_time_history(p) for p in file_list("dynamic", "histories")]
    if not curves and not histories:
        raise FitConfigError(f"{path}: no data: give [quasi_static] curves or [dynamic] histories")
    dyn = doc.get("dynamic", {})
    for key in dyn:
        if key not in ("histories", "signals", "dt"):
            raise FitConfigError(f"{path}: [dynamic] {key}: unknown key (known: dt, histories, signals)")
    signals = dyn.get("signals")
    if signals is not None and (not isinstance(signals, list) or not signals
                                or not all(isinstance(s, str) for s in signals)):
        raise FitConfigError(f"{path}: [dynamic] signals: must be a non-empty list of names")
    try:
        dt = parse_quantity(dyn.get("dt", "1 ms"), "time")
    except UnitError as err:
        raise FitConfigError(f"{path}: [dynamic] dt: {err}") from None
    if not (0 < dt <= 0.01):
        raise FitConfigError(f"{path}: [dynamic] dt: must lie in (0, 10 ms]")
    free = fit.get("free")
    if free is not None:
        if not isinstance(free, list) or not free or not all(isinstance(f, str) for f in free):
            raise FitConfigError(f"{path}: [fit] free: must be a non-empty list of parameter names")
        for f in free:
            if f not in idf.ALL_KEYS:
                raise FitConfigError(f"{path}: [fit] free: unknown parameter '{f}' (known: {', '.join(idf.ALL_KEYS)})")
        if "f0" in free and not histories:
            raise FitConfigError(f"{path}: [fit] free: f0 needs [dynamic] histories (adhesion curves do not depend on it)")
    try:
        space = idf.default_space(start, dynamic=bool(histories), free=free)
    except ValueError as err:
        raise FitConfigError(f"{path}: [fit] free: {err}") from None
    stages = fit.get("stages", [])
    if not isinstance(stages, list) or not all(
            isinstance(st, list) and st and all(isinstance(n, str) for n in st) for st in stages):
        raise FitConfigError(f"{path}: [fit] stages: must be a list of non-empty lists of parameter names")
    for st in stages:
        for n in st:
            if n not in space.free:
                raise FitConfigError(f"{path}: [fit] stages: '{n}' is not a free parameter of the fit")
    dyn_data = None
    if histories:
        try:
            dyn_data = idf.dynamic_data(model, histories, signals=signals, dt=dt)
        except (ValueError, KeyError) as err:
            raise FitConfigError(f"{path}: [dynamic] {err}") from None
    return {"path": path, "vehicle_path": Path(vpath), "model": model, "method": method,
            "max_steps": max_steps, "learning_rate": float(fit.get("learning_rate", 0.05)),
            "rtol": float(fit.get("rtol", 1e-8)), "start": start, "space": space,
            "stall_rtol": float(fit.get("stall_rtol", idf.STALL_RTOL)),
            "stages": [tuple(st) for st in stages],
            "curves": curves, "histories": histories, "dynamic": dyn_data}


def residual_function(cfg: dict, adjoint: str = "forward"):
    """The stacked residuals of every data set in the configuration (dynamic solves with
    ``adjoint`` "forward" or "reverse")."""
    qs = idf.quasi_static_data(cfg["curves"]) if cfg["curves"] else None
    dyn, model = cfg["dynamic"], cfg["model"]
    if dyn is not None:
        dyn = dyn.with_adjoint(adjoint)

    def fn(values):
        parts = []
        if qs is not None:
            parts.append(idf.quasi_static_residuals(values, qs))
        if dyn is not None:
            parts.append(idf.dynamic_residuals(values, model, dyn))
        return jnp.concatenate(parts)

    return fn


def update_toml_values(text: str, section: str, values: dict) -> str:
    """Replace ``key = value`` lines of ``[section]`` in a TOML text (comments kept); keys not
    present are added at the end of the section."""
    lines = text.splitlines(keepends=True)
    out, current, done, insert_at = [], None, set(), None
    pat = re.compile(r"^(\s*)([A-Za-z0-9_]+)(\s*=\s*)([^#\n]*?)(\s*#.*)?(\r?\n)?$")
    for line in lines:
        head = re.match(r"^\s*\[([^\]]+)\]", line)
        if head:
            if current == section:
                insert_at = len(out)
            current = head.group(1).strip()
        elif current == section:
            m = pat.match(line)
            if m and m.group(2) in values:
                key = m.group(2)
                comment = m.group(5) or ""
                new_val = _fmt(values[key])
                pad = " " * max(1, len(m.group(4)) - len(new_val)) if comment else ""
                line = f"{m.group(1)}{key}{m.group(3)}{new_val}{pad if comment else ''}{comment}{m.group(6) or ''}"
                done.add(key)
        out.append(line)
    if current == section and insert_at is None:
        insert_at = len(out)
    missing = [k for k in values if k not in done]
    if missing:
        if insert_at is None:
            out.append(f"\n[{section}]\n")
            insert_at = len(out)
        while insert_at > 0 and out[insert_at - 1].strip() == "":
            insert_at -= 1
        add = [f"{k} = {_fmt(values[k])}\n" for k in missing]
        out[insert_at:insert_at] = add
    return "".join(out)


def _fmt(v) -> str:
    if isinstance(v, str):
        return json.dumps(v)
    return f"{float(v):.10g}"


def errors_summary(cfg: dict, values: dict) -> dict:
    """RMS errors: per adhesion curve and direction in % of its peak; per time-history signal
    in % of its RMS."""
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
        sim, ok = idf.simulate_signals(idf.apply_parameters(cfg["model"], vals), dyn)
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


def run_fit_config(cfg: dict, out, method=None, plot=None, progress=True) -> dict:
    """Run the fit of a loaded configuration and write its outputs (see module docstring).
    Returns the report dict (``report["converged"]`` says whether the fit converged; the
    best point and the diagnostics are written either way)."""
    from .._util.files import atomic_write, json_safe

    method = method or cfg["method"]
    fn = residual_function(cfg)  # forward mode: LM, Adam (jacfwd), identifiability
    fn_opt = residual_function(cfg, "reverse") if method == "lbfgs" else fn
    space = cfg["space"]
    kw = dict(method=method, max_steps=cfg["max_steps"], rtol=cfg["rtol"],
              learning_rate=cfg["learning_rate"], progress=progress, grad="forward",
              stall_rtol=cfg.get("stall_rtol", idf.STALL_RTOL))
    current, stage_log, iters, wall = dict(cfg["start"]), [], 0, 0.0
    for st in cfg.get("stages", []):
        sp = idf.default_space(current, dynamic=cfg["dynamic"] is not None, free=list(st))
        r = idf.fit(fn_opt, sp, current, **kw)
        current = r.values
        iters, wall = iters + r.n_iter, wall + r.wall_s
        stage_log.append({"free": list(st), "iterations": r.n_iter, "loss": r.loss,
                          "message": r.message, "wall_s": r.wall_s})
    space = idf.ParameterSpace(space.free, {k: v for k, v in current.items() if k not in space.free})
    res = idf.fit(fn_opt, space, current, **kw)
    res.n_iter += iters
    res.wall_s += wall
    ident = idf.identifiability(fn, res.values, space.free)
    keys = [k for k in idf.TKACHENKO_KEYS] + (["f0"] if cfg["dynamic"] is not None else [])
    gauge = idf.gauge_check(fn, res.values, keys=tuple(keys))
    values = idf.normalise_gauge(res.values)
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
        "errors": errors_summary(cfg, res.values),
        "identifiability": ident, "gauge_check": gauge,
        "data": {"curves": [str(c.source) for c in cfg["curves"]],
                 "histories": [str(h.source) for h in cfg["histories"]]},
    }
    out = Path(out)
    creep = {k: values[k] for k in idf.TKACHENKO_KEYS}
    text = cfg["vehicle_path"].read_text()
    text = update_toml_values(text, "creep", creep)
    if cfg["dynamic"] is not None and "f0" in space.free:
        text = update_toml_values(text, "flange", {"f0": values["f0"]})
    report_path = out.with_suffix(".report.json")
    log_path = out.with_suffix(".log.csv")
    body = json.dumps(json_safe(report), indent=2, ensure_ascii=False)
    log_text = _log_csv(res.log, space.free)
    figure = _fit_figure(cfg, res.values) if plot else None
    atomic_write(out, lambda fh: fh.write(text))
    atomic_write(report_path, lambda fh: fh.write(body + "\n"))
    atomic_write(log_path, lambda fh: fh.write(log_text))
    if figure is not None:
        atomic_write(plot, lambda fh: figure.savefig(fh, dpi=120, format=Path(plot).suffix[1:] or "png"),
                     mode="wb")
    report["outputs"] = {"vehicle": str(out), "report": str(report_path), "log": str(log_path),
                         "plot": str(plot) if plot else None}
    return report


def _log_csv(log, names) -> str:
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(["iter", "loss", *names])
    for e in log:
        w.writerow([e["iter"], f"{e['loss']:.10g}", *(f"{e[n]:.10g}" for n in names)])
    return buf.getvalue()


def _fit_figure(cfg, values):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    vals = {k: jnp.asarray(v) for k, v in values.items()}
    law = idf.law_from(vals)
    panels = []
    for c in cfg["curves"]:
        for ax in c.directions:
            panels.append(("qs", c, ax))
    dyn = cfg["dynamic"]
    if dyn is not None:
        sim, _ = idf.simulate_signals(idf.apply_parameters(cfg["model"], vals), dyn)
        sim = np.asarray(sim)
        for i in range(len(cfg["histories"])):
            for j in range(len(dyn.signals)):
                panels.append(("dyn", i, j))
    n = len(panels)
    ncol = min(3, n)
    nrow = math.ceil(n / ncol)
    fig, axes = plt.subplots(nrow, ncol, figsize=(4.2 * ncol, 3.0 * nrow), squeeze=False)
    for ax_, panel in zip(axes.ravel(), panels):
        if panel[0] == "qs":
            _, c, d = panel
            s, a, _ = c.select(d)
            grid = np.linspace(0, float(np.max(s)), 400)
            k = law.kx(jnp.asarray(grid)) if d == "x" else law.ky(jnp.asarray(grid))
            ax_.plot(s, a, "k.", ms=3, label="data")
            ax_.plot(grid, np.asarray(law.psi0 * k), "C3-", label="Tkachenko fit")
            ax_.set_xlabel(f"creepage ε_{d}")
            ax_.set_ylabel("adhesion coefficient")
            ax_.set_title(f"{Path(c.source).stem} ({d})", fontsize=9)
            ax_.legend(fontsize=8)
        else:
            _, i, j = panel
            h = cfg["histories"][i]
            nt = len(h.t)
            ax_.plot(h.t, np.asarray(dyn.target)[i, j, :nt], "k-", lw=0.8, label="data")
            ax_.plot(h.t, sim[i, j, :nt], "C3--", lw=1.0, label="fit")
            ax_.set_xlabel("t [s]")
            ax_.set_ylabel(dyn.signals[j] + " [SI]")
            ax_.set_title(f"{Path(h.source).stem}, V = {h.speed:g} m/s", fontsize=9)
            ax_.legend(fontsize=8)
    for ax_ in axes.ravel()[n:]:
        ax_.set_visible(False)
    fig.tight_layout()
    return fig
