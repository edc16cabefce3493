"""``wheelrail turnout``: the vehicle passes a switch in the facing direction; N2 (stock rail),
N3 (blade) and N_Σ (eq. 17 of the turnout section) against distance, the three phases, Y/Q
against Nadal's limit — the analogue of the paper's Fig. 10 — written as
``turnout_<V>ms.csv``, ``.json`` and ``.png``, all or nothing.

Default scenario (when no track file is given): the leading wheelset of the vehicle runs with
its flange on the outer rail of a left-hand curve (R 600 m, cant 100 mm, 1520 mm track) whose
right rail carries a 1/11-R65 switch panel with its tip 300 m into the track (so that phase I
exists: a straight approach would keep the flange off the stock rail). See
:mod:`wheelrail.track.turnout` for the geometry and its assumptions, and
:mod:`wheelrail.analysis.turnout` for the run and its metrics.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from .._util.errors import InputError
from .._util.files import atomic_write_all, json_safe
from ..analysis.turnout import solve_turnout, turnout_metrics, turnout_series
from ..io.vehicle_file import load_vehicle_ref
from ..track.layout import TrackElement, build_track
from ..track.turnout import build_turnout

__all__ = ["default_turnout_track", "run_turnout"]


def default_turnout_track(standard: str = "1/11-R65", tip: float = 300.0):
    """The default scenario's track (module docstring): straight 20 m, spiral 60 m, then the
    left-hand curve R 600 m with cant 100 mm carrying the switch on its right rail."""
    to = build_turnout(standard, tip=tip, side="right")
    return build_track([TrackElement("straight", 20.0), TrackElement("spiral", 60.0),
                        TrackElement("curve", tip + 200.0, radius=600.0, cant=0.10)],
                       s_rail=1.6, turnout=to)


def run_turnout(vehicle="loco_2te116_worn", speed=10.0, out=None, track=None, progress=True):
    """Run the passage of ``vehicle`` (a model, a bundled name or a vehicle file) at ``speed``
    [m/s] over ``track`` (default: :func:`default_turnout_track`) and write
    ``turnout_<V>ms.csv``, ``turnout_<V>ms.png`` and ``turnout_<V>ms.json`` into ``out`` (if
    given). Returns the metrics dict."""
    from ..plotting.figures import render
    from ..plotting.turnout import plot_turnout

    model = load_vehicle_ref(vehicle, "vehicle") if isinstance(vehicle, (str, Path)) else vehicle
    track = track if track is not None else default_turnout_track()
    if track.turnout is None:
        raise InputError("track: the track has no [turnout]")
    sol, s0 = solve_turnout(model, speed, track)
    met = turnout_metrics(model, sol, s0, track)
    if out is None:
        return met
    cols = turnout_series(model, sol, s0, track)
    out = Path(out)
    tag = f"turnout_{speed:g}ms"
    names = list(cols)
    data = np.column_stack([cols[n] for n in names])
    image = render(plot_turnout(cols, met, track.turnout), dpi=120)
    body = json.dumps(json_safe(met), indent=2) + "\n"

    def write_csv(fh):
        fh.write(",".join(names) + "\n")
        for row in data:
            fh.write(",".join(f"{v:.9g}" for v in row) + "\n")

    atomic_write_all([(out / f"{tag}.csv", write_csv, "w"),
                      (out / f"{tag}.json", lambda fh: fh.write(body), "w"),
                      (out / f"{tag}.png", lambda fh: fh.write(image), "wb")])
    return met
