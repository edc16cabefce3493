"""The figure of a sensitivity table (``elasticities.png``): ranked elasticities."""

from __future__ import annotations

import math

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from ..analysis.sensitivity import SensitivityTable  # noqa: E402

__all__ = ["plot_elasticities"]


def plot_elasticities(table: SensitivityTable, top: int = 20):
    """Horizontal bars of the ``top`` largest elasticities ``p/f·df/dp`` (ranked, largest at
    the top), each named by its parameter's vehicle-file key; returns the matplotlib figure."""
    rows = [r for r in table.rows if math.isfinite(r["elasticity"])][:top]
    fig, ax = plt.subplots(figsize=(8, 0.32 * max(len(rows), 4) + 1.4))
    names = [r["name"] for r in rows][::-1]
    vals = [r["elasticity"] for r in rows][::-1]
    colors = ["tab:red" if v > 0 else "tab:blue" for v in vals]
    ax.barh(range(len(vals)), vals, color=colors)
    ax.set_yticks(range(len(vals)))
    ax.set_yticklabels(names, fontsize=8)
    ax.axvline(0.0, color="k", lw=0.8)
    ax.set_xlabel("elasticity  (p / f) df/dp")
    ax.set_title(f"{table.result} = {table.value:.4g} {table.result_unit}: top {len(rows)} "
                 f"elasticities ({table.mode} mode)", fontsize=10)
    ax.grid(True, axis="x", alpha=0.3)
    fig.tight_layout()
    return fig
