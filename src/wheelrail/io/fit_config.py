"""The fit configuration file of ``wheelrail fit`` (TOML), and writing fitted values back into
a vehicle file with its comments kept.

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
    cx = 0.003                    # parameters by short key or vehicle-file key (creep.cx)

    [quasi_static]
    curves = ["polach_dry.csv"]   # adhesion curves (docs/curve_format.md)

    [dynamic]
    histories = ["twin_10.csv", "twin_20.csv", "twin_30.csv"]  # time histories
    signals = ["ws1.y", "ws1.psi", "ws1.w2.N2"]  # optional: default every shared signal
    dt = "1 ms"                   # constant step of the solves (one compile for all speeds)

Every value goes through the field readers of :mod:`wheelrail.io.fields`; an error is one line
``<config path>: [section] key: problem`` raised as :class:`FitConfigError`. The run and its
outputs: :func:`wheelrail.jobs.fit.run_fit_config`.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

from .._util.errors import InputError
from ..analysis import identification as idf
from .curves import load_adhesion_curve, load_time_history
from .fields import (
    NONNEG,
    POS,
    check_keys,
    check_rule,
    choice,
    did_you_mean,
    integer,
    quantity,
    shown,
    table,
    text,
)
from .toml import read_toml
from .vehicle_file import load_vehicle_ref, vehicle_path

__all__ = ["FitConfigError", "FIT_KEYS", "METHODS", "COORDINATES", "load_fit_config",
           "update_toml_values", "replace_toml_section"]


class FitConfigError(InputError):
    """A fit configuration that cannot be used (one line, naming the key)."""


#: keys of the ``[fit]`` section
FIT_KEYS = ("coordinates", "creep_stiffness", "critical_speed", "fit_creepage", "free",
            "kalker_factor", "kalker_factor_std", "law", "learning_rate", "loss", "loss_scale",
            "max_steps", "method", "nonlinear_critical_speed", "rtol", "stages", "stall_rtol",
            "vehicle")
METHODS = ("lm", "adam", "lbfgs")
COORDINATES = ("physical", "coefficients")
SECTIONS = ("contact", "dynamic", "fit", "quasi_static", "start")
DYNAMIC_KEYS = ("dt", "histories", "signals")
CONTACT_KEYS = ("E", "nu", "rail_head_radius", "wheel_radius")


def _names(raw, field: str, what: str, error) -> list[str]:
    """A non-empty list of non-empty strings (file or parameter names)."""
    if not isinstance(raw, list) or not raw:
        raise error(f"{field}: must be a non-empty list of {what} (got {shown(raw)})")
    return [text(v, f"{field}[{i}]", f"one of the {what}", error=error)
            for i, v in enumerate(raw)]


def _parameter(name: str, field: str, error) -> str:
    """The short key (``cx``) of a parameter named by it or by its vehicle-file key
    (``creep.cx``, ``flange.f0``), as sweeps and sensitivities name them."""
    try:
        return idf.fit_key(name)
    except ValueError as err:
        raise error(f"{field}: {err}") from None


def load_fit_config(path) -> dict:
    """Read and check a fit configuration; returns a dict with the resolved vehicle, the
    loaded curves/histories and their stacked data (``quasi_static``:
    :class:`~wheelrail.analysis.identification.QuasiStaticData` or None, ``dynamic``:
    :class:`~wheelrail.analysis.identification.DynamicData` or None). Raises
    :class:`FitConfigError` or :class:`wheelrail.io.curves.CurveError`."""
    path = Path(path)
    base = path.parent

    def error(message):  # every message names the configuration file first
        return FitConfigError(f"{path}: {message}")

    doc = read_toml(path, FitConfigError)
    for key in doc:
        if key not in SECTIONS:
            raise error(f"[{key}]: unknown section{did_you_mean(key, SECTIONS)} "
                        f"(known: {', '.join(SECTIONS)})")
    fit = table(doc, "fit", error=error) or {}
    check_keys(fit, "[fit]", FIT_KEYS, error=error)
    vpath = vehicle_path(fit.get("vehicle", "loco_2te116_worn"), "[fit] vehicle", base,
                         error=error)
    model = load_vehicle_ref(str(vpath), "[fit] vehicle", error=error)
    method = choice(fit.get("method", "lm"), "[fit] method", METHODS, error=error)
    max_steps = integer(fit.get("max_steps", 300), "[fit] max_steps", minimum=1, error=error)
    positive = {key: quantity(fit[key], f"[fit] {key}", "dimensionless", POS, error=error)
                for key in ("learning_rate", "rtol", "stall_rtol") if key in fit}
    try:
        start = idf.model_parameters(model)
    except ValueError as err:
        raise error(f"[fit] vehicle: {err}") from None
    start_doc = {}
    for key, raw in (table(doc, "start", error=error) or {}).items():
        if isinstance(raw, dict):  # creep.cx = 0.003 is the table {creep = {cx = 0.003}}
            start_doc.update({f"{key}.{sub}": v for sub, v in raw.items()})
        else:
            start_doc[key] = raw
    for key, raw in start_doc.items():
        name = _parameter(key, f"[start] {key}", error)
        val = quantity(raw, f"[start] {key}", "dimensionless", POS, error=error)
        if name in idf.BOUNDS:
            check_rule(f"[start] {key}", val, idf.BOUNDS[name], raw, error=error)
        start[name] = val

    def files(section, key):
        sec = table(doc, section, error=error)
        if sec is None:
            return []
        return [base / p for p in _names(sec.get(key), f"[{section}] {key}", "file names",
                                         error)]

    check_keys(table(doc, "quasi_static", error=error) or {}, "[quasi_static]", ("curves",),
               error=error)
    curves = [load_adhesion_curve(p, check_signs=True) for p in files("quasi_static", "curves")]
    histories = [load_time_history(p) for p in files("dynamic", "histories")]
    if not curves and not histories:
        raise error("no data: give [quasi_static] curves or [dynamic] histories")
    dyn = table(doc, "dynamic", error=error) or {}
    check_keys(dyn, "[dynamic]", DYNAMIC_KEYS, error=error)
    signals = dyn.get("signals")
    if signals is not None:
        signals = _names(signals, "[dynamic] signals", "signal names", error)
    raw_dt = dyn.get("dt", "1 ms")
    dt = quantity(raw_dt, "[dynamic] dt", "time", POS, error=error)
    if not dt <= 0.01:
        raise error(f"[dynamic] dt: must lie in (0, 10 ms] (got {shown(raw_dt)})")
    free = fit.get("free")
    if free is not None:
        free = [_parameter(f, "[fit] free", error)
                for f in _names(free, "[fit] free", "parameter names", error)]
        if "f0" in free and not histories:
            raise error("[fit] free: f0 needs [dynamic] histories (adhesion curves do not "
                        "depend on it)")
    try:
        space = idf.default_space(start, dynamic=bool(histories), free=free)
    except ValueError as err:
        raise error(f"[fit] free: {err}") from None
    stages = fit.get("stages", [])
    if not isinstance(stages, list):
        raise error(f"[fit] stages: must be a list of non-empty lists of parameter names "
                    f"(got {shown(stages)})")
    stages = [tuple(_parameter(n, f"[fit] stages[{i}]", error)
                    for n in _names(st, f"[fit] stages[{i}]", "parameter names", error))
              for i, st in enumerate(stages)]
    for st in stages:
        for n in st:
            if n not in space.free:
                raise error(f"[fit] stages: '{n}' is not a free parameter of the fit")
    qs_data = idf.quasi_static_data(curves) if curves else None
    dyn_data = None
    if histories:
        try:
            dyn_data = idf.dynamic_data(model, histories, signals=signals, dt=dt)
        except (ValueError, KeyError) as err:
            raise error(f"[dynamic] {err}") from None
    phys = _physical_settings(fit, doc, vpath, curves, histories, start_doc, error)
    if phys["coordinates"] == "physical" and (fit.get("free") is not None or stages):
        raise error("[fit] free/stages: they name Tkachenko's coefficients; set [fit] "
                    "coordinates = \"coefficients\" to use them")
    return {**phys, "path": path, "vehicle_path": Path(vpath), "model": model, "method": method,
            "max_steps": max_steps, "max_steps_given": "max_steps" in fit,
            "learning_rate": positive.get("learning_rate", 0.05),
            "rtol": positive.get("rtol", 1e-8), "start": start, "space": space,
            "stall_rtol": positive.get("stall_rtol", idf.STALL_RTOL),
            "stages": stages, "curves": curves, "histories": histories,
            "quasi_static": qs_data, "dynamic": dyn_data}


def _physical_settings(fit: dict, doc: dict, vpath, curves, histories, start_doc, error) -> dict:
    """The keys of a fit in physical coordinates (:mod:`wheelrail.analysis.creep_fit`): law,
    coordinates, creep stiffness, loss, held-out range and the ``[contact]`` (defaults from
    the vehicle file: ``[geometry] r0`` and ``[creep]`` rail_head_radius, E, nu)."""
    from ..analysis import creep_fit as cf

    law = choice(fit.get("law", "tkachenko"), "[fit] law", cf.LAWS, error=error)
    default = ("coefficients" if histories or fit.get("free") is not None or fit.get("stages")
               or start_doc else "physical")
    coords = choice(fit.get("coordinates", default), "[fit] coordinates", COORDINATES,
                    error=error)
    if law == "polach" and coords != "physical":
        raise error("[fit] law: Polach's law is fitted in its own parameters to adhesion curves "
                    "(coordinates = \"physical\"; no time histories, free, stages or [start])")
    if coords == "physical" and histories:
        raise error("[fit] coordinates: physical coordinates fit adhesion curves only; time "
                    "histories need coordinates = \"coefficients\"")
    mode = fit.get("creep_stiffness")
    if mode is not None:
        mode = choice(mode, "[fit] creep_stiffness", cf.CREEP_STIFFNESS_MODES, error=error)
        if law == "polach":
            raise error("[fit] creep_stiffness: applies to Tkachenko's law (Polach's creep "
                        "stiffness is Kalker's × (k_a + k_s)/2)")
    factor = quantity(fit.get("kalker_factor", 1.0), "[fit] kalker_factor", "dimensionless",
                      POS, error=error)
    factor_std = quantity(fit.get("kalker_factor_std", 0.0), "[fit] kalker_factor_std",
                          "dimensionless", NONNEG, error=error)
    loss = choice(fit.get("loss", "l2"), "[fit] loss", cf.LOSSES, error=error)
    loss_scale = quantity(fit.get("loss_scale", 0.02), "[fit] loss_scale", "dimensionless", POS,
                          error=error)
    rng = fit.get("fit_creepage")
    if rng is not None:
        if not (isinstance(rng, list) and len(rng) == 2):
            raise error(f"[fit] fit_creepage: must be [lo, hi], the creepage range fitted (the "
                        f"rest is held out; got {shown(rng)})")
        rng = [quantity(v, f"[fit] fit_creepage[{i}]", "dimensionless", (0.0, 1.0), error=error)
               for i, v in enumerate(rng)]
        if not rng[0] < rng[1]:
            raise error(f"[fit] fit_creepage: lo must be below hi (got {shown(fit['fit_creepage'])})")
    crit = fit.get("critical_speed", True)
    if not isinstance(crit, bool):
        raise error(f"[fit] critical_speed: must be true or false (got {shown(crit)})")
    nonlin = fit.get("nonlinear_critical_speed", False)
    if not isinstance(nonlin, bool):
        raise error(f"[fit] nonlinear_critical_speed: must be true or false (got {shown(nonlin)})")
    if nonlin and not crit:
        raise error("[fit] nonlinear_critical_speed: needs critical_speed = true")
    vdoc = read_toml(Path(vpath), FitConfigError)
    vcreep = vdoc.get("creep", {}) if isinstance(vdoc.get("creep"), dict) else {}
    vgeo = vdoc.get("geometry", {}) if isinstance(vdoc.get("geometry"), dict) else {}
    con = table(doc, "contact", error=error) or {}
    check_keys(con, "[contact]", CONTACT_KEYS, error=error)
    defaults = {"wheel_radius": vgeo.get("r0", "460 mm"),
                "rail_head_radius": vcreep.get("rail_head_radius", "300 mm"),
                "E": vcreep.get("E", "210 GPa"), "nu": vcreep.get("nu", 0.28)}
    dims = {"wheel_radius": ("length", POS), "rail_head_radius": ("length", POS),
            "E": ("pressure", POS), "nu": ("dimensionless", (0.0, 0.5))}
    vals = {}
    for key, (dim, rule) in dims.items():
        where = f"[contact] {key}" if key in con else f"[contact] {key} (from the vehicle file)"
        vals[key] = quantity(con.get(key, defaults[key]), where, dim, rule, error=error,
                             plausible="geometry.r0" if key == "wheel_radius" else None)
    contact = cf.CurveContact(vals["wheel_radius"], vals["rail_head_radius"], vals["E"], vals["nu"])
    if coords == "physical" and (law == "polach" or mode in ("polach", "kalker")):
        need = ("wheel_load", "speed") if (law == "polach" or mode == "polach") else ("wheel_load",)
        for c in curves:
            missing = [k for k in need if getattr(c, k) is None]
            if missing:
                what = "Polach's law" if law == "polach" else f"creep_stiffness = \"{mode}\""
                raise error(f"[quasi_static] curves: {c.source}: {what} needs the curve's "
                            + " and ".join(f"'# {k}:'" for k in missing) + " line")
    return {"law": law, "coordinates": coords, "coordinates_explicit": "coordinates" in fit,
            "creep_stiffness": mode, "kalker_factor": factor,
            "kalker_factor_std": factor_std, "loss": loss, "loss_scale": loss_scale,
            "fit_creepage": rng, "critical_speed": crit, "nonlinear_critical_speed": nonlin,
            "contact": contact}


def replace_toml_section(text: str, section: str, body: str) -> str:
    """Replace the body of ``[section]`` (everything between its header and the next header,
    comments included) by ``body``; the section is appended where the text has none."""
    lines = text.splitlines(keepends=True)
    # a table header alone on its line (an array value like [0.0, 1.0] has commas or numbers)
    header = re.compile(r"^\s*\[\s*([A-Za-z_][A-Za-z0-9_.\-]*)\s*\]\s*(#.*)?$")
    start = end = None
    for i, line in enumerate(lines):
        head = header.match(line.rstrip("\r\n"))
        if head:
            if start is not None and end is None:
                end = i
            if head.group(1) == section and start is None:
                start = i
    if not body.endswith("\n"):
        body += "\n"
    if start is None:
        sep = "" if text.endswith("\n\n") or not text else ("\n" if text.endswith("\n") else "\n\n")
        return text + sep + f"[{section}]\n" + body
    if end is None:
        end = len(lines)
    # comment lines right above the next header belong to it: keep them
    keep_from = end
    while keep_from > start + 1 and lines[keep_from - 1].lstrip().startswith("#"):
        keep_from -= 1
    tail = lines[keep_from:]
    return "".join(lines[:start + 1]) + body + ("\n" if tail else "") + "".join(tail)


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
