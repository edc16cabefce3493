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
from ..analysis import creep_fit as cf
from ..io.fit_config import (FitConfigError, load_fit_config, replace_toml_section,  # noqa: F401
                             update_toml_values)

__all__ = ["run_fit_config"]


def run_fit_config(cfg, out, method=None, plot=None, progress=True, max_steps=None) -> dict:
    """Run the fit of a configuration (a path, or the dict of
    :func:`~wheelrail.io.fit_config.load_fit_config`) and write its outputs (see the module
    docstring) once everything is computed and drawn. ``method`` and ``max_steps`` override
    the configuration's. Returns the report dict (``report["converged"]`` says whether the
    fit converged; the best point and the diagnostics are written either way)."""
    if not isinstance(cfg, dict):
        cfg = load_fit_config(cfg)
    if cfg.get("coordinates") == "physical":
        chosen = method or cfg["method"]
        if chosen == "lm":
            return _run_physical(cfg, out, plot, max_steps)
        if cfg.get("coordinates_explicit") or cfg.get("law") == "polach":
            what = ("Polach's law" if cfg.get("law") == "polach" else "physical coordinates")
            raise FitConfigError(f"method {chosen}: {what} are fitted by Levenberg-Marquardt "
                                 "(lm) only; adam and lbfgs fit Tkachenko's coefficients "
                                 "(coordinates = \"coefficients\")")
        # adam/lbfgs on adhesion curves with the coordinates left to their default: the
        # coefficient fit (the report's "coordinates" says so)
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
    flags = _bound_flags(res.values, space.free)
    report["flags"] = flags
    report["warnings"] = [f"{f['parameter']} = {f['value']:.4g} is at its {f['side']} bound "
                          f"{f['bound']:.4g}: the data do not hold it inside the range"
                          for f in flags]
    errs = [v["rms_percent_of_peak"] for v in report["errors"].values()
            if v.get("rms_percent_of_peak") is not None]
    sig = [v["rms_percent_of_signal_rms"] for v in report["errors"].values()
           if v.get("rms_percent_of_signal_rms") is not None]
    data = ", ".join(Path(str(x)).name for x in report["data"]["curves"] + report["data"]["histories"])
    rms_text = "; ".join(([f"RMS error {max(errs):.2f} % of the peak"] if errs else [])
                         + ([f"{max(sig):.2f} % of the signal RMS"] if sig else []))
    today = _today()
    body_lines = [
        f"# FITTED by wheelrail fit on {today}: Tkachenko's law (eqs. 1-3) to {data};",
        f"# {method} on the coefficients, {rms_text or 'no error computed'} "
        f"({_state(res.converged, res.message)}); gauge d = 1, max k_x = 1",
        f"# (psi0 = peak adhesion). Intervals and checks: {out.with_suffix('.report.json').name}",
        'law = "tkachenko"',
    ] + [f"{k} = {values[k]:.10g}" for k in idf.TKACHENKO_KEYS]
    old = _section_values(cfg["vehicle_path"].read_text(), "creep")  # contact keys stay
    body_lines += [f"{k} = {_toml_value(old[k])}" for k in ("rail_head_radius", "E", "nu")
                   if k in old]
    text = replace_toml_section(cfg["vehicle_path"].read_text(), "creep", "\n".join(body_lines))
    if dyn is not None and "f0" in space.free:
        text = update_toml_values(text, "flange", {"f0": values["f0"]})
    report["critical_speed"] = None
    if cfg.get("critical_speed", True):
        report["critical_speed"] = crit = _critical_speeds(cfg, text)
        report["warnings"].extend(_critical_speed_warning(crit))
    body = json.dumps(json_safe(report), indent=2, ensure_ascii=False)
    log_text = _log_csv(res.log, space.free)
    image = None
    if plot:  # matplotlib only when asked for
        from ..plotting.figures import render
        from ..plotting.fit import plot_fit

        fig = plot_fit(res.values, cfg["curves"], cfg["histories"], dyn,
                       None if simulated is None else simulated[0])
        image = render(fig, format=Path(plot).suffix[1:] or "png", dpi=120)
    return _write_outputs(report, out, text, body, log_text, plot, image)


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


# ---------------------------------------------------------------------------------------------
# Adhesion curves in physical coordinates (Polach's parameters, Tkachenko's slope/peak/shape)
# ---------------------------------------------------------------------------------------------

_LAW_NAMES = {"polach": "Polach's (2005) law", "tkachenko": "Tkachenko's law (eqs. 1-3)"}


def _run_physical(cfg: dict, out, plot, max_steps) -> dict:
    """A fit of :mod:`wheelrail.analysis.creep_fit` and its outputs (module docstring)."""
    import time

    curves = cfg["curves"]
    t0 = time.perf_counter()
    steps = max_steps or (cfg["max_steps"] if cfg.get("max_steps_given") else 1000)
    res = cf.fit_creep_law(
        curves, [c.wheel_load for c in curves], [c.speed for c in curves], cfg["contact"],
        law=cfg["law"], creep_stiffness=cfg["creep_stiffness"],
        kalker_factor=cfg["kalker_factor"], kalker_factor_std=cfg["kalker_factor_std"],
        loss=cfg["loss"], loss_scale=cfg["loss_scale"], fit_creepage=cfg["fit_creepage"],
        max_steps=steps, rtol=cfg["rtol"], atol=cfg["rtol"] * 1e-2)
    rep = res.report
    wall = time.perf_counter() - t0
    r0 = float(cfg["model"].geometry.r0) if hasattr(cfg["model"].geometry, "r0") else None
    if r0 is not None and abs(cfg["contact"].wheel_radius / r0 - 1) > 0.01:
        rep["warnings"].append(
            f"the curves' wheel radius {1e3 * cfg['contact'].wheel_radius:.0f} mm is not the "
            f"vehicle's r0 {1e3 * r0:.0f} mm: "
            + ("the vehicle's Polach law takes its ellipse from its own r0 and wheel load"
               if cfg["law"] == "polach" else "Kalker's stiffness differs there"))
    q_v = _vehicle_wheel_load(cfg["model"])
    loads = [c.wheel_load for c in curves if c.wheel_load]
    if cfg["law"] == "tkachenko" and q_v and loads and abs(np.mean(loads) / q_v - 1) > 0.05:
        f = (np.mean(loads) / q_v) ** (1 / 3)
        rep["warnings"].append(
            f"Tkachenko's law is per unit load: fitted at {np.mean(loads) / 1e3:.4g} kN, used "
            f"unchanged at the vehicle's {q_v / 1e3:.4g} kN, where Kalker's stiffness per unit "
            f"load is {100 * (f - 1):+.0f} % of the curves' (Polach's law scales it)")
    out = Path(out)
    names = ", ".join(Path(c.source).name for c in curves)
    conds = "; ".join(
        f"{Path(c.source).name}"
        + (f" at {c.wheel_load / 1e3:.4g} kN" if c.wheel_load else "")
        + (f", {c.speed:.4g} m/s" if c.speed else "") for c in curves)
    today = _today()
    cs = rep["creep_stiffness"] or {}
    if cfg["law"] == "polach":
        body_keys = {"law": "polach", **{k: res.values[k] for k in cf.POLACH_NAMES},
                     "rail_head_radius": cfg["contact"].rail_head_radius, "E": cfg["contact"].E,
                     "nu": cfg["contact"].nu}
        stiff = (f"creep stiffness = Kalker's x (k_a + k_s)/2 = "
                 f"{res.derived['reduction_factor']:.3f}")
    else:
        body_keys = {"law": "tkachenko", **{k: res.coefficients[k] for k in idf.TKACHENKO_KEYS}}
        # the contact keys of the old section stay (scale_to_kalker and later fits read them)
        old = _section_values(cfg["vehicle_path"].read_text(), "creep")
        body_keys.update({k: old[k] for k in ("rail_head_radius", "E", "nu") if k in old})
        mode = cs.get("mode", "free")
        stiff = {"polach": "creep stiffness held at a Polach fit's",
                 "kalker": f"creep stiffness {cs.get('reduction_factor', 1):.3g} x Kalker's"
                           + (" (held)" if cs.get("fixed") else
                              f" (prior, {100 * cs.get('rel_std', 0):.0f} %)"),
                 "free": "creep stiffness free (not determined by the form)"}[mode]
        stiff += ("; per unit load and independent of speed (gauge d = 1, max k_x = 1: psi0 is "
                  "the peak adhesion)")
    comment = [
        f"# FITTED by wheelrail fit on {today}: {_LAW_NAMES[cfg['law']]} to {conds};",
        f"# Levenberg-Marquardt in physical coordinates, loss {cfg['loss']}, RMS error "
        f"{res.rms_percent:.2f} % of the peak ({_state(res.converged, rep.get('message', ''))});",
        f"# {stiff}. Intervals and checks: {out.with_suffix('.report.json').name}",
    ]
    body = "\n".join(comment) + "\n" + "".join(f"{k} = {_toml_value(v)}\n"
                                               for k, v in body_keys.items())
    text = replace_toml_section(cfg["vehicle_path"].read_text(), "creep", body)
    crit = None
    if cfg.get("critical_speed", True):
        crit = _critical_speeds(cfg, text)
        rep["warnings"].extend(_critical_speed_warning(crit))
    report = {
        "method": "lm", "coordinates": "physical", "law": cfg["law"],
        "converged": res.converged, "message": rep.get("message", ""),
        "iterations": rep["iterations"], "wall_s": wall, "loss": rep["loss"],
        "rms_residual": math.sqrt(2 * rep["loss"] / max(rep["n_residuals"], 1)),
        "rms_percent_of_peak": rep["rms_percent_of_peak"], "stages": [],
        "fitted": body_keys, "parameters": rep["parameters"], "derived": rep["derived"],
        "flags": rep["flags"], "warnings": rep["warnings"], "creep_stiffness": cs,
        "errors": rep["curves"], "held_out_rms_percent_of_peak": rep["held_out_rms_percent_of_peak"],
        "identifiability": rep["identifiability"],
        "contact": dict(cfg["contact"]._asdict()), "critical_speed": crit,
        "per_unit_load": rep["per_unit_load"],
        "data": {"curves": [str(c.source) for c in curves], "histories": []},
        "provenance": {"date": today, "files": names},
    }
    payload = json.dumps(json_safe(report), indent=2, ensure_ascii=False)
    log_text = "iter,loss\n" + "".join(f"{e['iter']},{e['loss']:.10g}\n" for e in rep["log"])
    image = None
    if plot:
        from ..plotting.figures import render
        from ..plotting.fit import plot_curve_fit

        fig = plot_curve_fit(cfg["law"], res.values, curves, cfg["contact"],
                             cfg["fit_creepage"], res.rms_percent)
        image = render(fig, format=Path(plot).suffix[1:] or "png", dpi=120)
    return _write_outputs(report, out, text, payload, log_text, plot, image)


def _write_outputs(report, out, text, body, log_text, plot, image) -> dict:
    """The fitted vehicle, ``<out>.report.json``, ``<out>.log.csv`` and the figure, all or
    nothing; ``report["outputs"]`` names them."""
    report_path, log_path = out.with_suffix(".report.json"), out.with_suffix(".log.csv")
    writes = [(out, lambda fh: fh.write(text), "w"),
              (report_path, lambda fh: fh.write(body + "\n"), "w"),
              (log_path, lambda fh: fh.write(log_text), "w")]
    if image is not None:
        writes.append((plot, lambda fh: fh.write(image), "wb"))
    atomic_write_all(writes)
    report["outputs"] = {"vehicle": str(out), "report": str(report_path), "log": str(log_path),
                         "plot": str(plot) if plot else None}
    return report


def _toml_value(v) -> str:
    """A TOML value: a string quoted, a number with 10 significant digits."""
    return json.dumps(v) if isinstance(v, str) else format(float(v), ".10g")


def _state(converged: bool, message: str) -> str:
    if not converged:
        return "NOT converged"
    return "converged: the loss stalled" if "stalled" in message else "converged"


def _vehicle_wheel_load(model):
    """The vehicle's mean static wheel load [N] (None if it has none)."""
    try:
        return float(np.mean(np.asarray(model.wheelsets.wheel_load)))
    except (AttributeError, TypeError):
        return None


def _section_values(text: str, section: str) -> dict:
    import tomllib

    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError:
        return {}
    sec = doc.get(section, {})
    return sec if isinstance(sec, dict) else {}


def _today() -> str:
    import datetime

    return datetime.date.today().isoformat()


def _bound_flags(values: dict, free) -> list[dict]:
    """Free coefficients within 1 % of the width of their range from a bound
    (:data:`wheelrail.analysis.identification.BOUNDS`; a positive one below 1e-8: at 0)."""
    out = []
    for n in free:
        v = float(values[n])
        if n in idf.BOUNDS:
            lo, hi = idf.BOUNDS[n]
            frac = (v - lo) / (hi - lo)
            if frac < 0.01 or frac > 0.99:
                out.append({"parameter": n, "value": v, "bound": lo if frac < 0.01 else hi,
                            "side": "lower" if frac < 0.01 else "upper"})
        elif v < 1e-8:
            out.append({"parameter": n, "value": v, "bound": 0.0, "side": "lower"})
    return out


def _critical_speed_warning(crit: dict) -> list[str]:
    b, a = crit["before"]["speed_m_s"], crit["after"]["speed_m_s"]
    if b is not None and a is not None and abs(a / b - 1) > 0.1:
        return [f"the fitted law moves the vehicle's linear critical speed from {b:.2f} to "
                f"{a:.2f} m/s ({100 * (a / b - 1):+.0f} %)"]
    if (b is None) != (a is None):
        return [f"the fitted law changes the vehicle's linear critical speed: "
                f"{crit['before']['message']} -> {crit['after']['message']}"]
    return []


def _critical_speeds(cfg: dict, fitted_text: str) -> dict:
    """The vehicle's linear critical speed with its own creep law and with the fitted one."""
    import tomllib

    from ..dynamics.stability import critical_speed
    from ..io.vehicle_file import vehicle_from_dict

    after_model = vehicle_from_dict(tomllib.loads(fitted_text), base_dir=cfg["vehicle_path"].parent)
    out = {}
    for key, model in (("before", cfg["model"]), ("after", after_model)):
        c = critical_speed(model)
        out[key] = {"speed_m_s": c.speed if c.found else None,
                    "speed_km_h": c.speed * 3.6 if c.found else None,
                    "frequency_hz": c.frequency if c.found else None, "message": c.message}
    out["note"] = ("linear critical speed (eigenvalues about the centred run); the nonlinear "
                   "one: [fit] nonlinear_critical_speed = true, or wheelrail critical-speed "
                   "VEHICLE --method continuation")
    if cfg.get("nonlinear_critical_speed"):
        out["nonlinear"] = {key: _nonlinear(model) for key, model in
                            (("before", cfg["model"]), ("after", after_model))}
    return out


def _nonlinear(model) -> dict:
    """The nonlinear critical speed by continuation of the limit cycles from the Hopf point
    (:func:`wheelrail.analysis.continuation.continue_limit_cycles`, the defaults of
    ``wheelrail critical-speed``: 5-50 m/s, any mode); a failure gives its message."""
    from .._util.errors import SolveError
    from ..analysis.continuation import continue_limit_cycles

    try:
        br = continue_limit_cycles(model, v_top=50.0, v_bottom=5.0, mode="any")
    except SolveError as err:
        return {"speed_m_s": None, "message": f"not found ({err})"}
    v = float(br.nonlinear_critical_speed)
    ok = bool(np.isfinite(v))
    return {"speed_m_s": v if ok else None, "speed_km_h": 3.6 * v if ok else None,
            "hopf_speed_m_s": float(br.hopf_speed),
            "message": br.message if ok else f"not found ({br.message})"}
