"""Figures with matplotlib (Agg backend): time histories like the paper's Figs. 4–8, the
profile pair of ``wheelrail profiles``; :func:`render` and :func:`save` turn a figure into
PNG bytes or a file."""

from __future__ import annotations

import io

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .._util.files import atomic_write  # noqa: E402
from ..dynamics.simulation import Solution  # noqa: E402

__all__ = ["plot_run", "plot_lateral", "plot_yaw", "plot_spin", "plot_normal_loads",
           "plot_sliding", "plot_profile_pair", "render", "save"]


def save(fig, path):
    """Write ``fig`` as a PNG file (130 dpi, all or nothing) and close it."""
    atomic_write(path, lambda fh: fig.savefig(fh, format="png", dpi=130), mode="wb")
    plt.close(fig)


def render(fig, format: str = "png", dpi: int = 130) -> bytes:
    """``fig`` as image bytes, then closed. Jobs render every figure before they write any
    file, so that a figure that fails leaves no output behind."""
    buf = io.BytesIO()
    fig.savefig(buf, format=format, dpi=dpi)
    plt.close(fig)
    return buf.getvalue()


def _window(sol, t_range):
    """Time vector and index mask for a plotting window ``(t0, t1)`` (None: whole run)."""
    t = np.asarray(sol.t)
    if t_range is None:
        return t, np.ones(t.shape, bool)
    return t, (t >= t_range[0]) & (t <= t_range[1])


def _ax(title, ylabel):
    fig, ax = plt.subplots(figsize=(8, 4))
    ax.set_title(title)
    ax.set_xlabel("t, s")
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
    return fig, ax


def plot_lateral(sol: Solution, wheelsets=(0, 1, 2), bogie=0, t_range=None):
    """Fig. 4: lateral displacement of wheelsets and the bogie frame [mm]."""
    v = float(sol.speed)
    fig, ax = _ax(f"Lateral displacement, V = {v:g} m/s", "y, mm")
    t, w = _window(sol, t_range)
    for k in wheelsets:
        ax.plot(t[w], 1e3 * np.asarray(sol.y)[w, k], label=f"y{k + 1} (wheelset {k + 1})")
    if sol.bogie_y.shape[1] > bogie:
        ax.plot(t[w], 1e3 * np.asarray(sol.bogie_y)[w, bogie], "k--",
                label=f"yt (bogie {bogie + 1})")
    ax.legend(loc="upper right", fontsize=8)
    return fig


def _plot_per_wheelset(sol, values, title, ylabel, symbol, wheelsets, t_range):
    fig, ax = _ax(f"{title}, V = {float(sol.speed):g} m/s", ylabel)
    t, w = _window(sol, t_range)
    for k in wheelsets:
        ax.plot(t[w], np.asarray(values)[w, k], label=f"{symbol}{k + 1}")
    ax.legend(loc="upper right", fontsize=8)
    return fig


def plot_yaw(sol: Solution, wheelsets=(0, 1, 2), t_range=None):
    """Fig. 5: wheelset yaw angles [rad]."""
    return _plot_per_wheelset(sol, sol.psi, "Wheelset yaw", "ψ, rad", "ψ", wheelsets, t_range)


def plot_spin(sol: Solution, wheelsets=(0, 1, 2), t_range=None):
    """Fig. 6: wheelset angular velocity about the axle [rad/s]."""
    return _plot_per_wheelset(sol, sol.omega, "Wheelset angular velocity", "ω, rad/s", "ω",
                              wheelsets, t_range)


def plot_normal_loads(sol: Solution, wheelset=0, t_range=None):
    """Fig. 7: normal loads on the tread (N1jk) and flange (N2jk) contacts [kN]."""
    fig, ax = _ax(f"Normal loads, wheelset {wheelset + 1}, V = {float(sol.speed):g} m/s", "N, kN")
    (t, w), k = _window(sol, t_range), wheelset
    for i, name in ((1, "N1"), (2, "N2")):
        arr = np.asarray(getattr(sol.contact, name))
        for j in range(2):
            ax.plot(t[w], arr[w, k, j] / 1e3, label=f"N{i}{j + 1}{k + 1}")
    ax.legend(loc="upper right", fontsize=8)
    return fig


def plot_sliding(sol: Solution, wheelset=2, t_range=None):
    """Fig. 8: conventional sliding speed in the flange contacts (longitudinal part) [m/s]."""
    fig, ax = _ax(f"Conventional sliding speed, flange contacts of wheelset {wheelset + 1}, "
                  f"V = {float(sol.speed):g} m/s", "v, m/s")
    t, w = _window(sol, t_range)
    vx = np.asarray(sol.contact.v_slide_x)
    for j in range(2):
        ax.plot(t[w], vx[w, wheelset, j], label=f"V{j + 1}{wheelset + 1}")
    ax.legend(loc="upper right", fontsize=8)
    return fig


def plot_run(sol: Solution):
    """Overview of a run: lateral displacements, yaw, spin and flange loads of all wheelsets."""
    fig, axes = plt.subplots(4, 1, figsize=(9, 10), sharex=True)
    t = np.asarray(sol.t)
    nw = sol.y.shape[1]
    for k in range(nw):
        axes[0].plot(t, 1e3 * np.asarray(sol.y[:, k]), label=f"ws{k + 1}")
        axes[1].plot(t, 1e3 * np.asarray(sol.psi[:, k]))
        axes[2].plot(t, np.asarray(sol.omega[:, k]))
        axes[3].plot(t, np.asarray(sol.contact.N2[:, k]).max(axis=-1) / 1e3)
    for ax, lab in zip(axes, ("y, mm", "ψ, mrad", "ω, rad/s", "max flange N2, kN")):
        ax.set_ylabel(lab)
        ax.grid(True, alpha=0.3)
    axes[0].legend(ncol=min(nw, 6), fontsize=8)
    axes[0].set_title(f"V = {float(sol.speed):g} m/s")
    axes[-1].set_xlabel("t, s")
    fig.tight_layout()
    return fig


def plot_profile_pair(wheel, rail, tab, taping_half, gauge, conicity_rows):
    """The profile pair with contact points at several shifts, Δr(y), contact angle and the
    equivalent conicity against amplitude (``wheelrail profiles --plot``)."""
    fig, axes = plt.subplots(2, 2, figsize=(11, 8))
    ax = axes[0, 0]
    rail_origin = 0.5 * gauge - _gauge_y(rail)
    ax.plot(1e3 * (np.asarray(rail.y) + rail_origin), 1e3 * np.asarray(rail.z), "k", label="rail")
    ax.plot(1e3 * (np.asarray(wheel.y) + taping_half), 1e3 * np.asarray(wheel.z), "b", label="wheel (u = 0)")
    for u in (-0.006, -0.003, 0.0, 0.003, 0.006):
        i = int(np.argmin(np.abs(tab.u - u)))
        yc = tab.y_tread[i] + taping_half
        zc = float(np.interp(tab.y_tread[i], np.asarray(wheel.y), np.asarray(wheel.z)))
        ax.plot(1e3 * yc, 1e3 * zc, "o", ms=4, label=f"contact, u = {u * 1e3:+.0f} mm")
    ax.set_xlabel("y from track centre, mm")
    ax.set_ylabel("z, mm")
    ax.set_title("profiles (wheel at zero shift, not dropped)")
    ax.legend(fontsize=7)
    ax.grid(True, alpha=0.3)
    u = tab.u
    axes[0, 1].plot(1e3 * u, 1e3 * (tab.r_tread - tab.r_tread[::-1]))
    axes[0, 1].set_xlabel("wheelset shift y, mm")
    axes[0, 1].set_ylabel("Δr, mm")
    axes[0, 1].set_title("rolling-radius difference")
    axes[1, 0].plot(1e3 * u, np.degrees(tab.angle_tread), label="tread contact")
    axes[1, 0].plot(1e3 * u, np.degrees(tab.angle_flange), "--", label="flange point")
    axes[1, 0].set_xlabel("outward shift of the wheel u, mm")
    axes[1, 0].set_ylabel("contact angle, deg")
    axes[1, 0].legend(fontsize=8)
    if np.isfinite(tab.onset):
        for a in (axes[0, 1], axes[1, 0]):
            a.axvline(1e3 * tab.onset, color="r", lw=0.8)
    rows = np.asarray(conicity_rows, float).reshape(-1, 2)
    axes[1, 1].plot(1e3 * rows[:, 0], rows[:, 1], "o-")
    axes[1, 1].set_xlabel("amplitude, mm")
    axes[1, 1].set_ylabel("tan γe")
    axes[1, 1].set_title("equivalent conicity (EN 15302 Annex B)")
    for a in axes.flat:
        a.grid(True, alpha=0.3)
    fig.tight_layout()
    return fig


def _gauge_y(rail, depth=0.014):
    from ..profiles.tables import gauge_point

    return gauge_point(np.asarray(rail.y), np.asarray(rail.z), depth)
