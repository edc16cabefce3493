"""Figure of a creep-law fit (``wheelrail fit --plot``): every adhesion curve and every
time-history signal against the fitted model."""

from __future__ import annotations

import math
from pathlib import Path

import jax.numpy as jnp
import numpy as np

from ..analysis.identification import law_from

__all__ = ["plot_fit"]


def plot_fit(values: dict, curves=(), histories=(), dynamic=None, simulated=None):
    """One panel per adhesion curve and direction (data and Ψ0·k(ε) of the fitted ``values``,
    eqs. 1-3) and, with ``dynamic`` (:class:`~wheelrail.analysis.identification.DynamicData`
    of ``histories``) and ``simulated`` (its signals simulated with the fitted values, shape
    (histories, signals, time)), one per history and signal."""
    import matplotlib.pyplot as plt

    from . import figures  # noqa: F401  (Agg backend)

    vals = {k: jnp.asarray(v) for k, v in values.items()}
    law = law_from(vals)
    panels = []
    for c in curves:
        for ax in c.directions:
            panels.append(("qs", c, ax))
    if dynamic is not None:
        sim = np.asarray(simulated)
        for i in range(len(histories)):
            for j in range(len(dynamic.signals)):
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
            h = histories[i]
            nt = len(h.t)
            ax_.plot(h.t, np.asarray(dynamic.target)[i, j, :nt], "k-", lw=0.8, label="data")
            ax_.plot(h.t, sim[i, j, :nt], "C3--", lw=1.0, label="fit")
            ax_.set_xlabel("t [s]")
            ax_.set_ylabel(dynamic.signals[j] + " [SI]")
            ax_.set_title(f"{Path(h.source).stem}, V = {h.speed:g} m/s", fontsize=9)
            ax_.legend(fontsize=8)
    for ax_ in axes.ravel()[n:]:
        ax_.set_visible(False)
    fig.tight_layout()
    return fig
