"""The figure of a sweep (``sweep.png``): each metric against the first grid axis, drawn in
engineering units (mm, kN, km/h, mrad; the CSV and JSON stay in SI)."""

from __future__ import annotations

import math
import re

import numpy as np

from ..analysis.sweep import METRICS, SweepResult

__all__ = ["plot_sweep", "axis_label", "DISPLAY_UNITS"]

#: SI unit -> (unit drawn, factor from SI) for the figure
DISPLAY_UNITS = {"m": ("mm", 1e3), "N": ("kN", 1e-3), "m/s": ("km/h", 3.6),
                 "rad": ("mrad", 1e3)}


def _si_unit(result: SweepResult, name: str) -> str:
    if name in METRICS:
        found = re.search(r"\[([^\]]+)\]", METRICS[name])
        return found.group(1) if found else ""
    return result.units.get(name, "")


def _display(result: SweepResult, name: str) -> tuple[str, float]:
    """(unit drawn, factor from SI) of a column: engineering units where they apply."""
    unit = _si_unit(result, name)
    return DISPLAY_UNITS.get(unit, (unit, 1.0))


def axis_label(result: SweepResult, name: str) -> str:
    """Axis label with the unit the figure draws a metric or parameter column in
    (:data:`DISPLAY_UNITS`): ``speed, km/h``, ``max_N2, kN``, ``max_abs_y1, mm``;
    dimensionless ones have none."""
    unit = _display(result, name)[0]
    return f"{name}, {unit}" if unit and unit != "-" else name


def plot_sweep(result: SweepResult, metrics=None):
    """Each metric against the first axis, one line per value of the second axis (the maximum
    over any further axes; failed points leave gaps). Returns a matplotlib figure."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    metrics = [m for m in (metrics or result.metrics)]
    tab = result.table
    x_name = result.axes[0]
    g_name = result.axes[1] if len(result.axes) > 1 else None
    rest = result.axes[2:]
    ncols = 2 if len(metrics) > 1 else 1
    nrows = math.ceil(len(metrics) / ncols)
    fig, axs = plt.subplots(nrows, ncols, figsize=(6.0 * ncols, 3.4 * nrows), squeeze=False)
    x_all = np.asarray(tab[x_name], dtype=float)
    x_factor = _display(result, x_name)[1]
    g_unit, g_factor = _display(result, g_name) if g_name is not None else ("", 1.0)
    g_col = None if g_name is None else np.asarray(tab[g_name])
    text_groups = g_col is not None and g_col.dtype.kind not in "fiub"
    if g_col is None:
        groups = [None]
    elif text_groups:  # vehicles by name, in the order of the table
        groups = list(dict.fromkeys(g_col.tolist()))
    else:
        groups = list(np.unique(g_col.astype(float)))
    for ax, m in zip(axs.ravel(), metrics):
        val = np.asarray(tab[m], dtype=float)
        if not np.any(np.isfinite(val)):  # no fake axis for a panel with nothing to draw
            ax.set_title(METRICS[m].split(" [")[0], fontsize=8)
            ax.text(0.5, 0.5, f"{m}: no finite value\n(failed runs, or nothing to measure)",
                    ha="center", va="center", transform=ax.transAxes, fontsize=8)
            ax.set_xticks([])
            ax.set_yticks([])
            continue
        val = val * _display(result, m)[1]
        for g in groups[:12]:
            sel = np.ones(x_all.size, bool) if g is None else g_col == g
            xs = np.unique(x_all[sel])
            ys = []
            for x in xs:
                v = val[sel & (x_all == x)]
                ys.append(np.nan if np.all(np.isnan(v)) else np.nanmax(v))
            if g is None:
                label = None
            elif text_groups:
                label = str(g)
            else:
                label = (f"{g_name} = {g * g_factor:g}"
                         + (f" {g_unit}" if g_unit and g_unit != "-" else ""))
            ax.plot(xs * x_factor, ys, marker="o", ms=3, label=label)
        ax.ticklabel_format(axis="both", useOffset=False)  # no "1e-6 + 3.8e1" offsets
        ax.set_xlabel(axis_label(result, x_name))
        ax.set_ylabel(axis_label(result, m))
        ax.set_title(METRICS[m].split(" [")[0], fontsize=8)
        ax.grid(True, alpha=0.3)
        if g_name is not None and len(groups) > 1:
            ax.legend(fontsize=7)
    for ax in axs.ravel()[len(metrics):]:
        ax.set_visible(False)
    title = f"sweep of {result.info.get('vehicle', 'vehicle')}: {result.n_points} points"
    if rest:
        title += f" (max over {', '.join(rest)})"
    if result.n_failed:
        title += f", {result.n_failed} failed"
    if result.n_limit_states:
        title += f", {result.n_limit_states} reached a limit state (derailment, climb, lift)"
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig
