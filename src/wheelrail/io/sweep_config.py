"""The sweep configuration file (``[sweep]``, ``[sweep.grid]``, ``[sweep.init]``; see
``docs/sweep_format.md``) and its validating reader.

Grid axes are ``speed`` and vehicle parameters by their vehicle-file keys
(:mod:`wheelrail.dynamics.parameters`); each value takes the unit of its parameter's dimension.
Every name and value is checked here, from the vehicle's structure, before anything is
compiled; an error is one line naming the file and the key (:class:`SweepConfigError`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .._util.errors import InputError
from .._util.ranges import range_key
from ..analysis.sweep import DEFAULT_KICK, DEFAULT_METRICS, DEFAULT_SAVE_HZ, METRICS, grid
from ..dynamics.parameters import ParameterError, resolve, si_unit
from .._util.units import UNITS
from .vehicle_file import (SCHEMA, VehicleFileError, load_vehicle_ref, vehicle_from_dict,
                           vehicle_path)
from .fields import (ANY, POS, boolean, check_keys, choice, infer_dimension, integer, quantity,
                     state_dimension, text)
from .toml import read_section, read_toml

__all__ = ["SweepConfigError", "SWEEP_KEYS", "SOLVERS", "load_sweep_config"]


class SweepConfigError(InputError):
    """A sweep configuration that cannot be used (one line, naming the key)."""


SWEEP_KEYS = {
    "vehicle", "vehicles", "variants", "t_end", "settle", "backend", "chunk_size",
    "memory_limit_mb", "histories",
    "metrics", "solver", "dt", "rtol", "atol", "max_steps", "save_hz", "kick", "speed",
    "n_workers", "scheduler", "grid", "init", "threads",
}
SOLVERS = ("tsit5", "dopri5", "kvaerno5", "kvaerno3", "auto")
_AXIS_KEYS = ("from", "to", "n")
_E = SweepConfigError


def _axis(name: str, spec, where: str, dim) -> np.ndarray:
    """The values of one ``[sweep.grid]`` axis: a list, one value, or ``{from, to, n}``, each
    within the plausibility range of the parameter (:func:`~wheelrail._util.ranges.range_key`)."""
    plausible = range_key(name)
    rule = POS if name == "speed" else ANY
    if isinstance(spec, dict):
        check_keys(spec, where, _AXIS_KEYS, error=_E, hint=" (an axis range has from, to, n)")
        for key in _AXIS_KEYS:
            if key not in spec:
                raise _E(f"{where}: missing '{key}' (an axis range has from, to, n)")
        n = spec["n"]
        if not isinstance(n, int) or isinstance(n, bool) or n < 1:
            raise _E(f"{where}: n must be an integer >= 1 (got {n!r}); an empty range has no "
                    "points")
        lo = quantity(spec["from"], f"{where} from", dim, rule, error=_E, plausible=plausible)
        hi = quantity(spec["to"], f"{where} to", dim, rule, error=_E, plausible=plausible)
        return np.linspace(lo, hi, n)
    if isinstance(spec, list):
        if not spec:
            raise _E(f"{where}: empty list (give at least one value)")
        return np.asarray([quantity(v, f"{where}[{i}]", dim, rule, error=_E, plausible=plausible)
                           for i, v in enumerate(spec)])
    if isinstance(spec, (int, float, str)) and not isinstance(spec, bool):
        return np.asarray([quantity(spec, where, dim, rule, error=_E, plausible=plausible)])
    raise _E(f"{where}: expected a list of values or {{ from, to, n }}")


def load_sweep_config(path) -> dict:
    """Read and check a sweep configuration (see ``docs/sweep_format.md``). Returns the
    resolved settings: ``model``, ``points`` (a :class:`~wheelrail.analysis.sweep.Grid`),
    ``t_end`` … and ``raw`` (the parsed TOML). Raises :class:`SweepConfigError` (one line)."""
    path = Path(path)
    sw = read_section(path, "sweep", SWEEP_KEYS, _E)
    where = f"{path}: [sweep]"
    variant_axis, variants = _variants(sw, where, path.parent)
    vehicle, model = variants[0][1], variants[0][2]
    if "t_end" not in sw:
        raise _E(f"{where} t_end: missing (e.g. t_end = \"10 s\")")
    t_end = quantity(sw["t_end"], f"{where} t_end", "time", POS, error=_E)
    settle = None
    if "settle" in sw:
        settle = quantity(sw["settle"], f"{where} settle", "time", error=_E)
        if not 0 <= settle < t_end:
            raise _E(f"{where} settle: must lie in [0, t_end) (got {settle:g} s with t_end "
                    f"{t_end:g} s)")
    backend = choice(sw.get("backend", "local"), f"{where} backend", ("local", "dask"), error=_E)

    def count(key, default, minimum):
        val = sw.get(key, default)
        return None if val is None else integer(val, f"{where} {key}", minimum, error=_E)

    def positive(key, default, dimension="dimensionless"):
        if key not in sw:
            return default
        return quantity(sw[key], f"{where} {key}", dimension, POS, error=_E)

    chunk_size = count("chunk_size", None, 0)
    max_steps = count("max_steps", 200_000, 1)
    n_workers = count("n_workers", 2, 1)
    threads = count("threads", None, 1)
    memory_limit_mb = positive("memory_limit_mb", 2000.0)
    rtol = positive("rtol", 1e-6)
    atol = positive("atol", 1e-8)
    save_hz = positive("save_hz", DEFAULT_SAVE_HZ)
    dt = positive("dt", None, "time")
    if dt is not None and dt > t_end:
        raise _E(f"{where} dt: must not exceed t_end")
    histories = boolean(sw.get("histories", False), f"{where} histories", error=_E)
    metrics = sw.get("metrics", list(DEFAULT_METRICS))
    if (not isinstance(metrics, list) or not metrics
            or not all(isinstance(m, str) for m in metrics)):
        raise _E(f"{where} metrics: must be a non-empty list of names")
    for m in metrics:
        choice(m, f"{where} metrics", tuple(METRICS), error=_E)
    solver = choice(sw.get("solver", "tsit5"), f"{where} solver", SOLVERS, error=_E)
    scheduler = sw.get("scheduler")
    if scheduler is not None:
        text(scheduler, f"{where} scheduler", "an address string", error=_E)
        if backend != "dask":
            raise _E(f"{where} scheduler: only with backend = \"dask\"")
    # grid: every name resolved now, from the vehicle's structure (nothing is compiled)
    g = sw.get("grid")
    if isinstance(g, dict) and variant_axis in g:
        raise _E(f"{where}.grid {variant_axis}: already varied by "
                 f"{'vehicles' if variant_axis == 'vehicle' else '[sweep.variants]'}")
    if not isinstance(g, dict) or not g:
        raise _E(f"{where}.grid: missing or empty (e.g. speed = {{ from = \"10 m/s\", to = "
                f"\"40 m/s\", n = 16 }})")
    axes = {}
    for name, spec in g.items():
        aw = f"{where}.grid {name}"
        dim = "speed"
        if name != "speed":
            try:
                dim = resolve(model, name).dimension
            except ParameterError as err:
                raise _E(f"{aw}: {err}") from None
        vals = _axis(name, spec, aw, dim)
        if name == "speed" and np.any(vals <= 0):
            raise _E(f"{aw}: speeds must be > 0 m/s")
        for label, _, other in variants[1:]:  # every variant must take every axis
            if name != "speed":
                try:
                    resolve(other, name)
                except ParameterError as err:
                    raise _E(f"{aw}: not a parameter of the variant {label} ({err})") from None
        axes[name] = vals
    if "speed" in sw:
        if "speed" in axes:
            raise _E(f"{where} speed: given both as a key and as a grid axis")
        axes["speed"] = np.asarray([quantity(sw["speed"], f"{where} speed", "speed", POS,
                                             error=_E, plausible="speed")])
    if "speed" not in axes:
        raise _E(f"{where}.grid: no speed axis (add speed = [...] to [sweep.grid] or speed = "
                f"\"30 m/s\" to [sweep])")
    points = grid(axes)
    # initial state
    names = model.state_names()
    if "init" in sw:
        if "kick" in sw:
            raise _E(f"{where} kick: give either kick or [sweep.init], not both")
        raw_init = sw["init"]
        if not isinstance(raw_init, dict):
            raise _E(f"{where}.init: must be a table of state = value")
        init = {}
        for k, v in raw_init.items():
            if k not in names:
                raise _E(f"{where}.init {k}: unknown state (known: {', '.join(names)})")
            init[k] = quantity(v, f"{where}.init {k}", state_dimension(k), error=_E,
                               plausible=range_key(k))
    else:
        from ..dynamics.initial import lateral_kick

        kick = (quantity(sw["kick"], f"{where} kick", "length", error=_E,
                         plausible="init.y") if "kick" in sw
                else DEFAULT_KICK)
        init = lateral_kick(model, kick)
    # the start of every vehicle: [sweep.init] as given (each must have its states), or the
    # kick applied to each vehicle's own leading bogie and wheelsets
    inits = []
    for label, _, other in variants:
        if "init" in sw:
            missing = sorted(set(init) - set(other.state_names()))
            if missing:
                raise _E(f"{where}.init {missing[0]}: not a state of the vehicle {label}")
            inits.append(dict(init))
        else:
            inits.append(lateral_kick(other, kick))
    n_points = len(points["speed"]) * len(variants)
    if n_points > 10_000_000:
        raise _E(f"{where}.grid: {n_points} points is too many (at most 10^7)")
    return {"model": model, "vehicle": vehicle, "points": points, "t_end": t_end,
            "settle": settle, "backend": backend, "chunk_size": chunk_size,
            "memory_limit_mb": memory_limit_mb, "histories": histories, "metrics": metrics,
            "solver": solver, "dt": dt, "rtol": rtol, "atol": atol, "max_steps": max_steps,
            "save_hz": save_hz, "init": init, "n_workers": n_workers, "scheduler": scheduler,
            "threads": threads, "raw": {"sweep": sw}, "path": str(path),
            "variant_axis": variant_axis,
            "variant_unit": _variant_unit(sw, variant_axis),
            "variants": ([(label, m, i) for (label, _, m), i in zip(variants, inits)]
                         if "vehicles" in sw or "variants" in sw else None)}


def _variant_unit(sw: dict, axis: str) -> str:
    """The SI unit of a numeric variant axis: the dimension of its vehicle-file key (the
    schema of the section, :data:`~wheelrail.io.vehicle_file.SCHEMA`), else of its first
    value's unit; "" for vehicles."""
    if axis == "vehicle":
        return ""
    section, _, name = axis.partition(".")
    dims = [spec[name][0] for sec, spec in SCHEMA.items()
            if (sec == section or sec.startswith(section + ".")) and name in spec]
    dim = next((d for d in dims if d in UNITS), None)
    if dim is None:
        dim = infer_dimension(sw["variants"][axis][0])
    return "-" if dim == "dimensionless" else si_unit(dim)


def _variants(sw: dict, where: str, base_dir):
    """``(axis, [(label, vehicle ref, model), ...])``: the vehicles a configuration runs. One
    ``vehicle`` (axis "vehicle", one entry); ``vehicles = [...]`` (axis "vehicle", labelled by
    the names as given); or ``[sweep.variants]`` with one vehicle-file key ``section.key`` and
    a list of values, each written into the file of ``vehicle`` before it is read (so that keys
    that are not model parameters, such as a profile's ``geometry.tread_hollow``, can be
    varied; labelled by the value in SI)."""
    if "vehicles" in sw:
        if "vehicle" in sw or "variants" in sw:
            raise _E(f"{where} vehicles: give one of vehicle, vehicles and [sweep.variants]")
        refs = sw["vehicles"]
        if not isinstance(refs, list) or not refs or not all(isinstance(r, str) for r in refs):
            raise _E(f"{where} vehicles: must be a non-empty list of vehicle files or bundled "
                     "names")
        if len(set(refs)) != len(refs):
            raise _E(f"{where} vehicles: a vehicle is listed twice")
        return "vehicle", [(r, r, load_vehicle_ref(r, f"{where} vehicles", base_dir, error=_E))
                           for r in refs]
    vehicle = sw.get("vehicle", "loco_2te116_worn")
    if "variants" not in sw:
        return "vehicle", [(vehicle, vehicle,
                            load_vehicle_ref(vehicle, f"{where} vehicle", base_dir, error=_E))]
    var = sw["variants"]
    vw = f"{where}.variants"
    if not isinstance(var, dict) or len(var) != 1:
        raise _E(f"{vw}: must hold exactly one vehicle-file key with a list of values (e.g. "
                 f"\"geometry.tread_hollow\" = [\"0 mm\", \"2 mm\"])")
    (key, values), = var.items()
    section, dot, name = key.partition(".")
    if not dot or not section or not name:
        raise _E(f"{vw} {key}: a vehicle-file key is section.key (e.g. geometry.tread_hollow)")
    if not isinstance(values, list) or not values:
        raise _E(f"{vw} {key}: must be a non-empty list of values")
    if len({repr(v) for v in values}) != len(values):
        raise _E(f"{vw} {key}: a value is listed twice")
    file = vehicle_path(vehicle, f"{where} vehicle", base_dir, error=_E)
    doc = read_toml(file, _E, "a vehicle file")
    if not isinstance(doc.get(section), dict):
        raise _E(f"{vw} {key}: the vehicle file {file.name} has no [{section}] section")
    out = []
    for i, v in enumerate(values):
        edited = {k: (dict(t) if isinstance(t, dict) else t) for k, t in doc.items()}
        edited[section][name] = v
        try:
            model = vehicle_from_dict(edited, base_dir=file.parent)
        except VehicleFileError as err:
            raise _E(f"{vw} {key}[{i}]: {err}") from None
        out.append((_si_label(edited, section, name, v, model), vehicle, model))
    return key, out


def _si_label(doc, section, name, raw, model):
    """A variant's label: the value in SI as the vehicle reader took it (via the parameter
    table when the key is a model parameter), else the value as written."""
    try:
        return float(resolve(model, f"{section}.{name}").value)
    except (ParameterError, TypeError, ValueError):
        pass
    try:
        return float(quantity(raw, f"{section}.{name}", infer_dimension(raw), error=_E))
    except (InputError, TypeError, ValueError):
        return str(raw)
