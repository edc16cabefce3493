"""Figure of a creep-law fit (``wheelrail fit --plot``): every adhesion curve and every
time-history signal against the fitted model."""

from __future__ import annotations

import math
from pathlib import Path

import jax.numpy as jnp
import numpy as np

from ..analysis.identification import law_from

__all__ = ["plot_fit", "plot_curve_fit"]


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


def plot_curve_fit(law: str, values: dict, curves, contact, fit_creepage=None, rms=None):
    """Adhesion curves against a fit in physical coordinates
    (:mod:`wheelrail.analysis.creep_fit`): per curve (its load and speed) and direction, the
    data and the fitted law on a linear and on a logarithmic creepage axis (|ε|, folded onto
    positive creepage), the residuals in % of the peak below; marker area ∝ weight, held-out
    points (``fit_creepage``) hollow; the panel's RMS error (fitted points) in its title and
    the whole fit's (``rms``) in the figure's."""
    import matplotlib.pyplot as plt

    from ..analysis import creep_fit as cf
    from . import figures  # noqa: F401  (Agg backend)

    panels = [(i, c, d) for i, c in enumerate(curves) for d in c.directions]
    nrow = len(panels)
    fig, axes = plt.subplots(2 * nrow, 2, figsize=(9.0, 3.6 * nrow), squeeze=False,
                             gridspec_kw={"height_ratios": [3, 1] * nrow})
    p = {k: jnp.asarray(v) for k, v in values.items()}
    for row, (i, c, d) in enumerate(panels):
        s, a, w = c.select(d)
        s = np.asarray(s, float)
        a = np.asarray(a, float) * np.sign(s)  # odd law: fold onto positive creepage
        s = np.abs(s)
        smax = max(float(np.max(s)), 1e-3)
        grid = np.concatenate([np.geomspace(1e-5, smax, 300)])
        load = c.wheel_load if c.wheel_load else float("nan")
        speed = c.speed if c.speed else float("nan")
        model = np.asarray(cf.law_adhesion(law, p, cf.curve_points(
            [type(c)(np.array([d] * grid.size), grid, np.zeros(grid.size), np.ones(grid.size))],
            [load], [speed], contact)))
        at = np.asarray(cf.law_adhesion(law, p, cf.curve_points(
            [type(c)(np.array([d] * s.size), s, np.asarray(a, float), np.ones(s.size))],
            [load], [speed], contact)))
        peak = float(np.max(np.abs(a)))
        held = np.zeros(s.size, bool)
        if fit_creepage is not None:
            held = (np.abs(s) < fit_creepage[0]) | (np.abs(s) > fit_creepage[1])
        size = 4 + 12 * np.asarray(w, float) / max(float(np.max(w)), 1e-12)
        used = ~held & (np.asarray(w, float) > 0)
        panel_rms = (100 * float(np.sqrt(np.mean(((at - a) / peak)[used] ** 2)))
                     if np.any(used) else float("nan"))
        cond = ", ".join(x for x in (f"{load / 1e3:.4g} kN" if np.isfinite(load) else "",
                                      f"{speed * 3.6:.4g} km/h" if np.isfinite(speed) else "") if x)
        for col, logx in enumerate((False, True)):
            ax_ = axes[2 * row, col]
            pos = s > 0 if logx else np.ones(s.size, bool)
            ax_.scatter(s[pos & ~held], np.asarray(a)[pos & ~held], s=size[pos & ~held], c="k",
                        label="data")
            if np.any(held & pos):
                ax_.scatter(s[pos & held], np.asarray(a)[pos & held], s=size[pos & held],
                            facecolors="none", edgecolors="k", label="held out")
            ax_.plot(grid, model, "C3-", label=f"{law} fit")
            if logx:
                ax_.set_xscale("log")
            ax_.set_ylabel("adhesion coefficient F/Q")
            ax_.grid(alpha=0.3)
            title = f"{Path(c.source).stem or 'curve'} ({d}{', ' + cond if cond else ''})"
            ax_.set_title(title + f", RMS {panel_rms:.2f} % of peak", fontsize=8)
            if col == 0:
                ax_.legend(fontsize=7)
            rx = axes[2 * row + 1, col]
            rx.axhline(0.0, color="0.5", lw=0.8)
            rx.plot(s[pos], 100 * (at[pos] - np.asarray(a)[pos]) / peak, "k.", ms=3)
            if logx:
                rx.set_xscale("log")
            rx.set_xlabel(f"creepage ε_{d}" + (" (log)" if logx else ""))
            rx.set_ylabel("fit − data [% peak]", fontsize=7)
            rx.grid(alpha=0.3)
    if rms is not None:
        fig.suptitle(f"{law} fit: RMS error {rms:.2f} % of the peak (all fitted points)",
                     fontsize=10)
    if rms is not None:
        fig.suptitle(f"{law} fit: RMS error {rms:.2f} % of the peak (all fitted points)",
                     fontsize=10)
    fig.tight_layout()
    return fig
