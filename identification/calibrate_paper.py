"""How the worn-flange locomotive was calibrated to the paper's straight-track results.

The paper gives, at 30 m/s: period 0.72 s, wavelength 21.6 m, maximum wheelset yaw 0.0028 rad.
Of the locomotive's parameters, the equivalent conicity of the worn profile and the flange
clearance of the worn flanges are not public and govern exactly these quantities: the conicity
sets the kinematic wavelength (rigid-bogie Klingel: λ = 2π sqrt(r0 b/γ (1 + 2 l²/(3 b²))) with
l = 1.85 m) and the linear critical speed; the clearance bounds the hunting amplitude, hence
the maximum yaw. The primary suspension was set nearly rigid (jaw-type axle boxes), without
which the bogie hunts at a ~10 m wavelength for any plausible conicity (see README).

This script scans the two over plausible ranges with the same procedure as ``wheelrail paper``
and prints the three quantities and the linear critical speed; the shipped values (conicity
0.22, clearance 10 mm) are the point of the scan closest to the paper (score = sum of the
three relative errors: 0.019). Run:
``python identification/calibrate_paper.py``.
"""

from __future__ import annotations

import itertools

import equinox as eqx
import jax.numpy as jnp

import wheelrail as wr
from wheelrail.analysis.paper_metrics import PAPER_VALUES, paper_metrics
from wheelrail.dynamics.initial import lateral_kick


def main():
    base = wr.bundled_vehicle("loco_2te116_worn")
    print(f"{'conicity':>8s} {'clear.mm':>8s} {'Vc m/s':>7s} {'period s':>9s} {'wavel. m':>9s}"
          f" {'max yaw':>8s} {'score':>6s}")
    best = None
    for gamma, clearance in itertools.product((0.18, 0.19, 0.20, 0.21, 0.22),
                                              (0.008, 0.010, 0.012)):
        m = eqx.tree_at(lambda m: (m.geometry.conicity, m.geometry.flange_clearance), base,
                        (jnp.asarray(gamma), jnp.asarray(clearance)))
        sol = wr.simulate(m, 30.0, 20.0, init=lateral_kick(m, 0.008), solver="tsit5", n_save=4001)
        met = paper_metrics(sol, 12.0)
        vc = wr.critical_speed(m, v_min=5.0, v_max=80.0).speed
        score = sum(abs(met[k] / PAPER_VALUES[k] - 1) for k in PAPER_VALUES)
        print(f"{gamma:8.2f} {clearance * 1e3:8.0f} {vc:7.2f} {met['period_s']:9.3f}"
              f" {met['wavelength_m']:9.2f} {met['max_yaw_rad']:8.5f} {score:6.3f}")
        if best is None or score < best[0]:
            best = (score, gamma, clearance)
    print(f"closest to the paper: conicity {best[1]}, flange clearance {best[2] * 1e3:.0f} mm")


if __name__ == "__main__":
    main()
