r"""The sensitivity configuration file (``[sensitivity]``) and the files of a sensitivity table.

::

    [sensitivity]
    vehicle = "loco_2te116_worn"     # bundled name or path (relative to this file)
    result = "max_flange_force"      # max_flange_force | yaw_amplitude | wavelength |
                                     # linear_critical_speed | nonlinear_critical_speed
    speed = "30 m/s"
    t_end = "2 s"
    settle = "0 s"                   # optional (yaw_amplitude, wavelength: half the run)
    parameters = ["geometry.conicity", "primary.k_y"]   # optional (default all): vehicle-file
                                     # keys, with an index for one body (primary.k_y[0])
    mode = "auto"                    # auto | forward | reverse
    kick = "9 mm"                    # optional start: leading bogie + wheelsets displaced
    init = { "ws1.y" = "5 mm" }      # or named initial states (instead of kick)
    fixed_dt = "1 ms"                # optional constant step (0: adaptive)
    # temperature = 500.0            # only to smooth the peak (biased; default: hard peak)
    method = "crossings"             # wavelength only: crossings | linear
    v_min = "1 m/s"                  # (non)linear_critical_speed only: the search range
    v_max = "150 m/s"
    stability_mode = "bogie"         # nonlinear_critical_speed only: any | bogie
    top = 20                         # rows in the figure

Parameter names are resolved from the vehicle's structure when the file is read, before
anything is compiled (:mod:`wheelrail.dynamics.parameters`). The table is written as CSV by
:func:`write_sensitivity_table` (``rank,name,value,unit,derivative,elasticity``, SI).
"""

from __future__ import annotations

import csv
import io
from pathlib import Path

from .._util.errors import InputError
from .._util.files import atomic_write
from ..analysis.sensitivity import MODES, RESULTS, SensitivityTable
from ..dynamics.parameters import ParameterError, ParameterVector
from .vehicle_file import load_vehicle_ref
from .fields import ANY, NONNEG, POS, choice, integer, quantity
from .toml import read_section

__all__ = ["SensitivityConfigError", "SENS_KEYS", "CSV_COLUMNS", "load_sensitivity_config",
           "sensitivity_csv_text", "write_sensitivity_table"]

SENS_KEYS = {"vehicle", "result", "stability_mode", "speed", "t_end", "settle", "parameters",
             "mode", "kick", "init", "fixed_dt", "temperature", "top", "v_min", "v_max",
             "method"}
CSV_COLUMNS = ("rank", "name", "value", "unit", "derivative", "elasticity")
_STATE_DIMENSIONS = {"y": "length", "psi": "angle", "vy": "speed", "vpsi": None, "omega": None}


class SensitivityConfigError(InputError):
    """A sensitivity configuration that cannot be used (one line naming the key)."""


_E = SensitivityConfigError


def load_sensitivity_config(path) -> dict:
    """Read and check ``[sensitivity]`` of a TOML file (see the module docstring). Returns a
    dict with the ``model``, the ``result``
    (a :class:`~wheelrail.analysis.sensitivity.ScalarResult`), ``names`` (the parameters, None:
    all), ``mode``, ``top``, ``vehicle`` and the result's
    ``settings``. Raises :class:`SensitivityConfigError` (one line)."""
    path = Path(path)
    sec = read_section(path, "sensitivity", SENS_KEYS, _E)
    where = f"{path}: [sensitivity]"

    def qty(key, dim, default, rule=ANY):
        if key not in sec:
            return default
        return quantity(sec[key], f"{where} {key}", dim, rule, error=_E)

    vname = sec.get("vehicle", "loco_2te116_worn")
    model = load_vehicle_ref(vname, f"{where} vehicle", path.parent, error=_E)
    result = sec.get("result", "max_flange_force")
    if result not in RESULTS:
        raise _E(f"{where} result: unknown result '{result}' (known: {', '.join(RESULTS)})")
    mode = choice(sec.get("mode", "auto"), f"{where} mode", MODES, error=_E)
    speed = qty("speed", "speed", 30.0, POS)
    t_end = qty("t_end", "time", 2.0, POS)
    kick = qty("kick", "length", 0.009)
    fixed_dt = qty("fixed_dt", "time", 1e-3, NONNEG)
    if fixed_dt >= t_end:
        raise _E(f"{where} fixed_dt: must lie in [0, t_end) (0: adaptive)")
    fixed_dt = fixed_dt or None
    init = sec.get("init")
    if init is not None:
        if not isinstance(init, dict):
            raise _E(f"{where} init: expected a table of state = value")
        names = model.state_names()
        for k in init:
            if k not in names:
                raise _E(f"{where} init: unknown state '{k}' (known: {', '.join(names)})")
        init = {k: quantity(v, f"{where} init {k}", _STATE_DIMENSIONS.get(k.rsplit(".", 1)[-1]),
                            error=_E) for k, v in init.items()}
    settle = qty("settle", "time", None)
    if settle is not None and not 0 <= settle < t_end:
        raise _E(f"{where} settle: must lie in [0, t_end)")
    top = integer(sec.get("top", 20), f"{where} top", 1, error=_E)
    params = sec.get("parameters")
    if params is not None:
        if (not isinstance(params, list) or not params
                or not all(isinstance(p, str) for p in params)):
            raise _E(f"{where} parameters: expected a non-empty list of names")
        try:
            ParameterVector(model).select(params)  # every name, before anything is compiled
        except ParameterError as err:
            raise _E(f"{where} parameters: {err}") from None
    method = None
    if "method" in sec:
        if result != "wavelength":
            raise _E(f"{where} method: only for result = \"wavelength\"")
        method = choice(sec["method"], f"{where} method", ("crossings", "linear"), error=_E)
    if "stability_mode" in sec and result != "nonlinear_critical_speed":
        raise _E(f"{where} stability_mode: only for result = \"nonlinear_critical_speed\"")
    if result in ("linear_critical_speed", "nonlinear_critical_speed"):
        lo, hi = (1.0, 150.0) if result == "linear_critical_speed" else (5.0, 60.0)
        kw = {"v_min": qty("v_min", "speed", lo), "v_max": qty("v_max", "speed", hi)}
        if not 0 < kw["v_min"] < kw["v_max"]:
            raise _E(f"{where} v_min, v_max: need 0 < v_min < v_max")
        if result == "nonlinear_critical_speed":
            kw["mode"] = choice(sec.get("stability_mode", "bogie"), f"{where} stability_mode",
                                ("any", "bogie"), error=_E)
    elif method == "linear":
        kw = {"speed": speed, "method": "linear"}
    else:
        kw = {"speed": speed, "t_end": t_end, "init": init, "kick": kick, "fixed_dt": fixed_dt}
        if settle is not None:
            kw["settle"] = settle
        if "temperature" in sec:
            if result == "wavelength":
                raise _E(f"{where} temperature: not used by wavelength")
            kw["temperature"] = quantity(sec["temperature"], f"{where} temperature", None, POS,
                                         error=_E)
    try:
        res = RESULTS[result](**kw)
    except ValueError as err:
        raise _E(f"{where} {err}") from None
    return {"model": model, "result": res, "names": params, "mode": mode, "top": top,
            "vehicle": vname, "settings": {k: v for k, v in kw.items() if k != "init"}}


def sensitivity_csv_text(table: SensitivityTable) -> str:
    """The ranked table as CSV text: a ``#`` line with the result, then
    ``rank,name,value,unit,derivative,elasticity`` (SI; derivative in result unit per
    parameter unit)."""
    buf = io.StringIO(newline="")
    buf.write(f"# {table.result} = {table.value:.10g} {table.result_unit}; {table.mode} mode;"
              f" {table.description}\n")
    w = csv.writer(buf)
    w.writerow(CSV_COLUMNS)
    for r in table.rows:
        w.writerow([r["rank"], r["name"], f"{r['value']:.10g}", r["unit"],
                    f"{r['derivative']:.10g}", f"{r['elasticity']:.10g}"])
    return buf.getvalue()


def write_sensitivity_table(path, table: SensitivityTable) -> None:
    """Write :func:`sensitivity_csv_text` to ``path`` (all or nothing)."""
    text = sensitivity_csv_text(table)
    atomic_write(path, lambda fh: fh.write(text))
