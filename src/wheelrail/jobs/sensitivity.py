"""``wheelrail sensitivity``: a sensitivity configuration, computed and written, all or nothing.

Load (:func:`wheelrail.io.sensitivity_config.load_sensitivity_config`) → the table
(:func:`wheelrail.analysis.sensitivity.sensitivities`) → ``sensitivity.csv``,
``sensitivity.json`` and ``elasticities.png``, written only once all three are made.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

from .._util.errors import SolveError
from .._util.files import atomic_write_all, json_safe
from .._util.progress import heartbeat
from ..analysis.sensitivity import SensitivityTable, sensitivities
from ..io.sensitivity_config import sensitivity_csv_text
from ..plotting.figures import render
from ..plotting.sensitivity import plot_elasticities

__all__ = ["run_sensitivity_config"]


def run_sensitivity_config(cfg: dict, out_dir, progress=None) -> tuple[SensitivityTable, dict]:
    """Compute the table of a loaded configuration and write ``sensitivity.csv``,
    ``sensitivity.json`` and ``elasticities.png`` into ``out_dir`` (nothing half-written; a
    result that is not finite raises :class:`~wheelrail.SolveError` and writes nothing).
    ``progress``: optional callable(str) for status lines (every 5 s while computing).
    Returns the table and the paths written."""
    say = progress or (lambda s: None)
    res = cfg["result"]
    name = getattr(res, "name", str(res))
    say(f"sensitivity of {name} ({cfg['vehicle']}, mode {cfg['mode']}): compiling and "
        "computing")
    with heartbeat(progress, f"computing {name}"):
        table = sensitivities(cfg["model"], res, cfg["names"], cfg["mode"])
    say(f"computed in {table.wall_s:.1f} s ({table.mode} mode); drawing and writing")
    if not math.isfinite(table.value):
        raise SolveError(f"{table.result}: the result is not finite (a failed solve, or no "
                         "hunting cycle to measure); nothing written")
    out = Path(out_dir)
    png = render(plot_elasticities(table, cfg["top"]))
    summary = {"vehicle": cfg["vehicle"], "settings": cfg["settings"], **table.as_dict()}
    js = json.dumps(json_safe(summary), indent=2, allow_nan=False)
    files = {"csv": (out / "sensitivity.csv", sensitivity_csv_text(table), "w"),
             "json": (out / "sensitivity.json", js, "w"),
             "figure": (out / "elasticities.png", png, "wb")}
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_all((path, lambda fh, c=content: fh.write(c), mode)
                     for path, content, mode in files.values())
    return table, {k: str(v[0]) for k, v in files.items()}
