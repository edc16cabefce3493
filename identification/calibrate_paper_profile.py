"""Calibration of the wear (flange thinning and tread hollow) of the profile-based worn
locomotive to the paper, with plausibility checks.

The paper gives, for the Co-Co locomotive with extremely worn flanges at 30 m/s on straight
track: period 0.72 s, wavelength 21.6 m, maximum wheelset yaw 0.0028 rad. The conical vehicle
(``loco_2te116_worn``: conicity 0.19, flange clearance 10 mm) meets them with a flange-limited,
subcritical limit cycle (linear critical speed 31.8 m/s, decay at 20 m/s). Its profile-based
twin (``loco_2te116_worn_profile``: the approximate GOST 11018 tyre on R65 rails inclined 1:20,
1520 mm gauge) is worn by :func:`wheelrail.profiles.profile.worn_wheel_z`: the flange thinned by
``flange_thinning`` and a cos² tread hollow ``tread_hollow`` deep, centred ``hollow_center``
from the taping line (+ towards the field side), ``hollow_width`` wide. The flange clearance of
the pair is ~8.2 mm + the thinning (10.2-10.5 mm at 2 mm, ~16.5 mm at 8 mm).

Scanned (each candidate built as the vehicle file does: ``vehicle_from_dict`` on the shipped
file with the four keys replaced; thinning_max stays 8 mm):

* ``tread``: depth 0.5/1/2/3 mm x centre -5/+5/+15/+25 mm x width 60/100/140 mm, thinning
  3 mm (the tread, hence conicity and linear critical speed, hardly depends on the thinning);
* ``window``: depth 2.5-3 mm, centre +7…+13 mm, width 70-100 mm, thinning 2 mm: the hollows
  whose conicity at 3-7 mm amplitude reaches the 0.19-0.3 of the conical vehicle and whose
  linear critical speed comes down to ~30 m/s;
* ``thinning``: the 4 best-scoring hollows with Vc >= 20 m/s at thinning 2/3/4/5/6/8 mm;
* ``fine``: one-at-a-time steps (thinning ±1, depth ±0.5, centre ±5, width ±20 mm) around the
  best candidate meeting criteria 1 and 2, twice (only if there is one);
* ``shipped``: the values in the vehicle file only (all criteria evaluated).

Printed per candidate: flange clearance, EN 15302 (Annex B) equivalent conicity at 1/3/5/7/9 mm,
linear critical speed (``critical_speed``, 5-80 m/s; inf = stable up to 80 m/s, nan = unstable
already at 5 m/s), period, wavelength and maximum wheelset yaw at 30 m/s by the paper's
procedure (``wheelrail paper``: 8 mm kick of the leading bogie and its wheelsets, 20 s, metrics
over t >= 12 s), score = the sum of the three relative errors, and the criteria. A candidate is
ACCEPTABLE only if

1. (c1) period, wavelength and max yaw are within
   ``wheelrail.analysis.paper_metrics.TOLERANCES`` (10 %, 10 %, 30 %; preferably 3 %, 3 %,
   10 %),
2. (c2) the linear critical speed is >= 20 m/s (hunting at walking pace is not plausible),
3. (c3) ``amplitude_sweep(m, [20, 30], t_end=30)`` (kick = flange clearance + 1 mm) gives
   persistent == [False, True], as for the conical vehicle (run only where c1 and c2 hold);

acceptable candidates are ranked by the score.

Outcome (93 candidates, ~4 min of CPU): NO candidate is acceptable, so the shipped
values were left as they were (thinning 8 mm, hollow 3 mm, +15 mm, 85 mm: c1 holds, c2 fails
with Vc 7.5 m/s, c3 holds). The hollows split into two families. (a) Conicity 0.12-0.4
with Vc >= 30 m/s:
at 30 m/s the locomotive is linearly stable and the paper's 8 mm kick, inside the >= 10.2 mm
clearance, never reaches the flange, so the motion decays (max yaw <= 0.0015 rad after 12 s,
often ~1e-5; the period of the decaying transient is often close to 0.72 s). A flange-limited
cycle like the conical vehicle's would need the start in flange contact, which the paper's
procedure (kept unchanged) does not give. (b) Hollows with a sustained cycle at 30 m/s
(max yaw 0.0013-0.0027 rad, wavelength 22-27 m) are linearly unstable at 5-17 m/s (a
small-amplitude tread mode of the hollow), failing c2. The flange thinning (2-8 mm) changes
nothing at 30 m/s because the cycle stays below flange contact in every case. Run
``python identification/calibrate_paper_profile.py [--stage STAGE]`` (STAGE: tread, window,
thinning, fine, shipped or all; default all).
"""

from __future__ import annotations

import argparse
import copy
import itertools
import math
import sys
import time
import tomllib

import numpy as np

import wheelrail as wr
from wheelrail.profiles.conicity import conicity_table
from wheelrail.io.bundled import bundled_vehicle_path
from wheelrail.analysis.critical_speed import amplitude_sweep
from wheelrail.analysis.paper_metrics import PAPER_VALUES, TOLERANCES, paper_metrics
from wheelrail.dynamics.initial import lateral_kick
from wheelrail.profiles.tables import contact_tables
from wheelrail.io.profile_files import load_profile
from wheelrail.profiles.profile import cant, worn_wheel_z
from wheelrail.io.vehicle_file import vehicle_from_dict

VEHICLE = "loco_2te116_worn_profile"
AMPLITUDES_MM = (1.0, 3.0, 5.0, 7.0, 9.0)
MM = 1e-3
V_CRIT_MIN = 20.0  # criterion 2: lowest plausible linear critical speed [m/s]
PREFERRED = {"period_s": 0.03, "wavelength_m": 0.03, "max_yaw_rad": 0.10}

# stage "tread": the hollow (depth, centre, width) at a fixed flange thinning of 3 mm (the tread
# geometry, hence the conicity and the linear critical speed, barely depends on the thinning)
TREAD = list(itertools.product((0.5 * MM, 1 * MM, 2 * MM, 3 * MM),
                               (-5 * MM, 5 * MM, 15 * MM, 25 * MM),
                               (60 * MM, 100 * MM, 140 * MM)))
# stage "window": hollows 7-13 mm to the field side, 60-120 mm wide, 2.5-3 mm deep, where the
# conicity at 3-7 mm amplitude reaches the 0.19-0.3 of the conical calibration and the linear
# critical speed comes down to ~30 m/s; thinning 2 mm (the smallest clearance, ~10.2-10.5 mm)
WINDOW = [(2 * MM, *h) for h in itertools.product(
    (2.5 * MM, 3 * MM), (8 * MM, 10 * MM, 12 * MM), (70 * MM, 85 * MM, 100 * MM))]
WINDOW += [(2 * MM, 3 * MM, c * MM, w * MM) for c, w in
           ((7, 75), (9, 75), (11, 85), (12, 90), (13, 90), (11, 80), (12, 80))]
THINNINGS = (2 * MM, 3 * MM, 4 * MM, 5 * MM, 6 * MM, 8 * MM)
N_BEST_HOLLOWS = 4  # hollows carried into stage "thinning"
STAGES = ("tread", "window", "thinning", "fine", "shipped")

def load_doc():
    path = bundled_vehicle_path(VEHICLE)
    with open(path, "rb") as fh:
        return path, tomllib.load(fh)


def pair(doc):
    """Wheel and (canted) rail profiles of the vehicle file."""
    geo = doc["geometry"]
    wheel, rail = load_profile(geo["wheel"]), load_profile(geo["rail"])
    if geo.get("rail_cant", 0.025) > 0 and not getattr(rail, "canted", False):
        rail = cant(rail, geo.get("rail_cant", 0.025))
    return wheel, rail


def length(doc_value) -> float:
    from wheelrail.io.fields import quantity

    return quantity(doc_value, "length", "length")


def equivalent_conicity(doc, wheel, rail, thinning, depth, centre, width,
                        amplitudes_mm=AMPLITUDES_MM):
    """EN 15302 Annex B equivalent conicity of the worn pair at the given amplitudes (nan where
    the wave is not defined, e.g. Δr < 0: a wheelset pushed outwards)."""
    geo = doc["geometry"]
    z = np.asarray(worn_wheel_z(wheel.y, wheel, thinning, depth, hollow_center=centre,
                                hollow_width=width))
    r0 = length(geo["r0"])
    tab = contact_tables(wheel.y, z, rail.y, rail.z, r0=r0, gauge=length(geo["gauge"]),
                         taping_half=length(geo["half_contact_base"]))
    y, dr = tab.u, tab.r_tread - tab.r_tread[::-1]
    inside = np.abs(y) < (tab.onset if np.isfinite(tab.onset) else np.inf)
    out = []
    for a in amplitudes_mm:
        try:
            out.append(conicity_table(y[inside], dr[inside], r0, [a * MM])[0][1])
        except ValueError:
            out.append(math.nan)
    return out


def model_with(doc, path, thinning, depth, centre, width):
    d = copy.deepcopy(doc)
    d["geometry"].update(flange_thinning=thinning, tread_hollow=depth, hollow_center=centre,
                         hollow_width=width)
    return vehicle_from_dict(d, path.parent)


def rel_errors(met):
    return {k: met[k] / PAPER_VALUES[k] - 1 for k in PAPER_VALUES}


def evaluate(doc, path, wheel, rail, cand, sweep="auto"):
    """Everything the acceptance needs for one candidate (thinning, depth, centre, width).

    ``sweep``: "auto" runs the 20/30 m/s amplitude sweep (criterion 3, ~12 s) only where
    criteria 1 and 2 hold; True always; False never."""
    thinning, depth, centre, width = cand
    gam = equivalent_conicity(doc, wheel, rail, *cand)
    m = model_with(doc, path, *cand)
    clearance = float(np.max(np.asarray(m.geometry.flange_clearance)))
    crit = wr.critical_speed(m, v_min=5.0, v_max=80.0)
    # nan: either unstable already at 5 m/s, or stable up to 80 m/s (reported as inf)
    vc = math.inf if (not crit.found and crit.bracket[0] == 80.0) else crit.speed
    sol = wr.simulate(m, 30.0, 20.0, init=lateral_kick(m, 0.008), solver="tsit5", n_save=4001)
    met = paper_metrics(sol, 12.0) if sol.success else {k: math.nan for k in PAPER_VALUES}
    err = rel_errors(met)
    score = sum(abs(e) for e in err.values())
    if not math.isfinite(score):
        score = math.inf
    c1 = all(abs(err[k]) <= TOLERANCES[k] for k in PAPER_VALUES)
    c2 = bool(vc >= V_CRIT_MIN)  # False for nan
    c3 = None
    if sweep is True or (sweep == "auto" and c1 and c2):
        sw = amplitude_sweep(m, [20.0, 30.0], t_end=30.0)
        c3 = [bool(x) for x in sw["persistent"]] == [False, True]
    return {"cand": cand, "gam": gam, "clearance": clearance, "vc": vc, "met": met, "err": err,
            "score": score, "c1": c1, "c2": c2, "c3": c3,
            "preferred": all(abs(err[k]) <= PREFERRED[k] for k in PAPER_VALUES)}


HEADER = (f"{'thin':>4s} {'depth':>5s} {'centre':>6s} {'width':>5s} {'clear':>5s} "
          + " ".join(f"{'g' + format(a, 'g') + 'mm':>6s}" for a in AMPLITUDES_MM)
          + f" {'Vc m/s':>7s} {'period':>6s} {'wavel.':>6s} {'maxyaw':>7s} {'score':>6s}"
          + "  c1 c2 c3   (lengths in mm)")


def line(r, dt):
    th, depth, centre, width = (x / MM for x in r["cand"])
    g = " ".join(f"{x:6.3f}" for x in r["gam"])
    met = r["met"]
    flag = {True: "y", False: "n", None: "-"}
    return (f"{th:4.1f} {depth:5.2f} {centre:+6.1f} {width:5.0f} {r['clearance'] / MM:5.2f} {g}"
            f" {r['vc']:7.2f} {met['period_s']:6.3f} {met['wavelength_m']:6.2f}"
            f" {met['max_yaw_rad']:7.5f} {r['score']:6.3f}   {flag[r['c1']]}  {flag[r['c2']]}"
            f"  {flag[r['c3']]}   ({dt:.0f} s)")


def run(doc, path, wheel, rail, cands, results, sweep="auto"):
    for cand in cands:
        key = tuple(round(x / MM, 3) for x in cand)
        if key in results:
            continue
        t0 = time.time()
        r = evaluate(doc, path, wheel, rail, cand, sweep)
        results[key] = r
        print(line(r, time.time() - t0), flush=True)


def fine_candidates(best):
    """A refinement around one candidate: thinning ±1 mm, depth ±0.5 mm, centre ±5 mm,
    width ±20 mm (one at a time, inside the scanned ranges)."""
    th, depth, centre, width = best["cand"]
    out = []
    for i, step, lo, hi in ((0, 1 * MM, 2 * MM, 8 * MM), (1, 0.5 * MM, 0.5 * MM, 3 * MM),
                            (2, 5 * MM, -5 * MM, 25 * MM), (3, 20 * MM, 60 * MM, 140 * MM)):
        for s in (-step, step):
            c = list(best["cand"])
            c[i] = round((c[i] + s) / MM, 6) * MM
            if lo - 1e-9 <= c[i] <= hi + 1e-9:
                out.append(tuple(c))
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--stage", default="all", choices=[*STAGES, "all"])
    args = ap.parse_args(argv)
    path, doc = load_doc()
    wheel, rail = pair(doc)
    geo = doc["geometry"]
    shipped = (length(geo.get("flange_thinning", 0.0)), length(geo.get("tread_hollow", 0.0)),
               length(geo.get("hollow_center", 0.0)), length(geo.get("hollow_width", "60 mm")))
    print(HEADER)
    results = {}
    t_start = time.time()
    if args.stage == "shipped":
        print("# shipped", flush=True)
        run(doc, path, wheel, rail, [shipped], results, sweep=True)
        return 0
    print("# stage tread (flange thinning 3 mm)", flush=True)
    run(doc, path, wheel, rail, [(3 * MM, *h) for h in TREAD], results)
    if args.stage in ("window", "thinning", "fine", "all"):
        print("# stage window (flange thinning 2 mm)", flush=True)
        run(doc, path, wheel, rail, WINDOW, results)
    if args.stage in ("thinning", "fine", "all"):
        # the hollows of the best scores among those with a plausible linear critical speed
        ranked = sorted((r for r in results.values() if r["c2"]), key=lambda r: r["score"])
        hollows = list(dict.fromkeys(r["cand"][1:] for r in ranked))[:N_BEST_HOLLOWS]
        print("# stage thinning (2-8 mm) on the best hollows with Vc >= 20 m/s", flush=True)
        run(doc, path, wheel, rail, [(th, *h) for h in hollows for th in THINNINGS], results)
    if args.stage in ("fine", "all"):
        for _ in range(2):
            acc = sorted((r for r in results.values() if r["c2"] and r["c1"]),
                         key=lambda r: r["score"])
            if not acc:
                break
            print(f"# stage fine around {tuple(round(x / MM, 3) for x in acc[0]['cand'])}",
                  flush=True)
            run(doc, path, wheel, rail, fine_candidates(acc[0]), results)
    acceptable = sorted((r for r in results.values() if r["c1"] and r["c2"] and r["c3"]),
                        key=lambda r: r["score"])
    print(f"# {len(results)} candidates in {time.time() - t_start:.0f} s;"
          f" {len(acceptable)} acceptable (c1 paper tolerances, c2 Vc >= {V_CRIT_MIN:g} m/s,"
          " c3 decay at 20 m/s and a cycle at 30 m/s)")
    for r in acceptable[:5]:
        print("acceptable: " + line(r, 0.0)
              + ("  [within 3 %/3 %/10 %]" if r["preferred"] else ""))
    if not acceptable:
        for label, pool in (("lowest score", results.values()),
                            ("lowest score with Vc >= 20 m/s",
                             [r for r in results.values() if r["c2"]]),
                            ("largest max yaw with Vc >= 20 m/s",
                             [r for r in results.values() if r["c2"]])):
            key = ((lambda r: -np.nan_to_num(r["met"]["max_yaw_rad"])) if "yaw" in label
                   else (lambda r: r["score"]))
            for r in sorted(pool, key=key)[:3]:
                fails = [f"c1 ({', '.join(f'{k} {e:+.1%}' for k, e in r['err'].items())})"
                         if not r["c1"] else "", "" if r["c2"] else f"c2 (Vc {r['vc']:.1f})"]
                print(f"{label}: " + line(r, 0.0).split("   (")[0]
                      + "  fails " + "; ".join(f for f in fails if f))
    return 0


if __name__ == "__main__":
    sys.exit(main())
