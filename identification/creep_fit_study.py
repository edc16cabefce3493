"""The measurements behind the fits in physical coordinates (wheelrail.analysis.creep_fit):
coverage of Polach's 95 % intervals, and the trade-off of Tkachenko's form between its creep
stiffness and its RMS error, on noisy synthetic curves from Polach's model.

Curves: Polach (2005) at five parameter sets from dry to wet (the sets of
tests/test_creep_fit.py), Q = 100 kN, V = 10 m/s, wheel 0.525 m on a 0.3 m rail head,
E 210 GPa, ν 0.28; x and y on the creepage grid of the bundled reference curves (0…0.2,
77 points); Gaussian noise of 1 % of each curve's peak. Writes
identification/results/creep_fit_study.json and prints the tables of the README.

    .venv/bin/python identification/creep_fit_study.py [--reps 20]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

import wheelrail as wr
from wheelrail.analysis import creep_fit as cf
from wheelrail.contact.polach import POLACH_DRY, adhesion_curve

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
from test_creep_fit import CONTACT, SETS, synthetic, truth  # noqa: E402

GRID = np.geomspace(1e-6, 0.5, 20000)


def _errors(r, P):
    law = truth(P, 100e3, 10.0)
    fx = float(law.slopes()[0]) / 100e3
    out = {"slope_error_percent": 100 * (r.derived["slope_x"] / fx - 1),
           "rms_percent_of_peak": r.rms_percent}
    for d in "xy":
        t = np.asarray(adhesion_curve(law, GRID, direction=d))
        out[f"peak_error_percent_{d}"] = 100 * (r.derived[f"peak_{d}"] / t.max() - 1)
        out[f"eps_peak_error_percent_{d}"] = 100 * (r.derived[f"eps_peak_{d}"]
                                                    / GRID[t.argmax()] - 1)
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reps", type=int, default=20)
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    coverage, tradeoff = {}, {}
    for name, P in SETS.items():
        hits = dict.fromkeys(P, 0)
        flagged = 0
        for seed in range(args.reps):
            r = cf.fit_creep_law([synthetic(P, seed=1000 + seed)], [100e3], [10.0], CONTACT,
                                 law="polach")
            flagged += bool(r.flags)
            for k, v in P.items():
                lo, hi = r.intervals[k]
                hits[k] += lo <= v <= hi
        coverage[name] = {"hits": hits, "reps": args.reps, "fits_with_a_flag": flagged}
        c = synthetic(P, seed=1)
        kx, _ = cf.kalker_slopes(CONTACT, 100e3)
        held = cf.fit_creep_law([c], [100e3], [10.0], CONTACT, creep_stiffness="kalker",
                                kalker_factor=0.5 * (P["k_a"] + P["k_s"]))
        free = cf.fit_creep_law([c], [100e3], [10.0], CONTACT, creep_stiffness="free")
        default = cf.fit_creep_law([c], [100e3], [10.0], CONTACT)
        tradeoff[name] = {"slope held at the truth's": _errors(held, P),
                          "slope free": _errors(free, P),
                          "default (slope of a Polach fit)": _errors(default, P)}
        print(f"{name}: {time.perf_counter() - t0:.0f} s", file=sys.stderr)
    # the bundled vehicles' Tkachenko law (fitted to Polach's dry curve in coefficients)
    model = wr.bundled_vehicle("loco_2te116_worn")
    law = model.creep
    slope = float(law.psi0 * law.dx / (law.cx * law.ex))
    dry = truth(POLACH_DRY, 113e3, 20.0)
    bundled = {"slope_x": slope, "polach_dry_slope_x_113kN": float(dry.slopes()[0]) / 113e3}
    out = {"coverage": coverage, "tradeoff": tradeoff, "bundled_law": bundled,
           "conditions": __doc__.split("\n\n")[1]}
    path = ROOT / "identification" / "results" / "creep_fit_study.json"
    path.write_text(json.dumps(out, indent=2) + "\n")
    print("| set | k_a | k_s | mu0 | A | B | fits with a flag |")
    print("|---|---|---|---|---|---|---|")
    for name, cv in coverage.items():
        h = cv["hits"]
        print(f"| {name} | " + " | ".join(f"{h[k]}/{cv['reps']}" for k in SETS[name])
              + f" | {cv['fits_with_a_flag']} |")
    print()
    print("| set | variant | slope error | RMS % of peak | peak error x/y | creepage at peak x/y |")
    print("|---|---|---|---|---|---|")
    for name, rows in tradeoff.items():
        for variant, e in rows.items():
            print(f"| {name} | {variant} | {e['slope_error_percent']:+.1f} % | "
                  f"{e['rms_percent_of_peak']:.2f} | {e['peak_error_percent_x']:+.1f} / "
                  f"{e['peak_error_percent_y']:+.1f} % | {e['eps_peak_error_percent_x']:+.1f} / "
                  f"{e['eps_peak_error_percent_y']:+.1f} % |")
    print()
    print(f"bundled Tkachenko law: slope {slope:.2f} per unit load, Polach dry at 113 kN "
          f"{bundled['polach_dry_slope_x_113kN']:.2f} "
          f"({100 * (slope / bundled['polach_dry_slope_x_113kN'] - 1):+.0f} %)")
    print(f"wrote {path} ({time.perf_counter() - t0:.0f} s)", file=sys.stderr)


if __name__ == "__main__":
    main()
