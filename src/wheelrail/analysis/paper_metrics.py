"""The quantities the paper reports for its straight-track runs (Figs. 4–8): period,
wavelength and maximum wheelset yaw of the hunting motion, with the paper's values at 30 m/s
and the tolerances the reproduction is held to."""

from __future__ import annotations

import numpy as np

from .metrics import hunting_metrics

__all__ = ["PAPER_VALUES", "TOLERANCES", "paper_metrics"]

#: Reported by the paper for 30 m/s (straight track, extremely worn flanges).
PAPER_VALUES = {"period_s": 0.72, "wavelength_m": 21.6, "max_yaw_rad": 0.0028}
#: Relative tolerances of the reproduction on :data:`PAPER_VALUES`.
TOLERANCES = {"period_s": 0.10, "wavelength_m": 0.10, "max_yaw_rad": 0.30}


def paper_metrics(sol, settle: float) -> dict:
    """Period, wavelength, maximum yaw, spin oscillation and peak forces of one run, over
    ``t >= settle`` (the period from the zero crossings of wheelset 1's lateral displacement,
    wavelength = V·period, the maximum |ψ| of the leading bogie's wheelsets)."""
    t = np.asarray(sol.t)
    v = float(sol.speed)
    hm = hunting_metrics(t, np.asarray(sol.y[:, 0]), settle)
    sel = t >= settle
    psi = np.abs(np.asarray(sol.psi[sel, :3]))
    om = np.asarray(sol.omega[sel, :3])
    spin_amp = float(np.max((om.max(axis=0) - om.min(axis=0)) / 2.0))
    return {
        "speed_m_s": v,
        "period_s": hm["period"],
        "wavelength_m": hm["period"] * v,
        "max_yaw_rad": float(psi.max()),
        "max_lateral_m": float(np.abs(np.asarray(sol.y[sel, :3])).max()),
        "cycles_measured": hm["n_cycles"],
        "spin_oscillation_rad_s": spin_amp,
        "spin_oscillation_rel": spin_amp / (v / 0.525),
        "max_flange_force_N": float(np.asarray(sol.contact.N2[sel]).max()),
        "min_tread_force_N": float(np.asarray(sol.contact.N1[sel]).min()),
        "solver_steps": int(sol.num_steps),
        "solve": sol.message,
    }
