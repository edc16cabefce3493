"""Fit Tkachenko's law, eqs. (1)-(3), to Polach's dry and wet adhesion curves and ship the
dry fit as the project's default creep coefficients.

Steps: (1) regenerate the reference curves (identification/make_reference_curves.py) and
check they equal the shipped src/wheelrail/data/reference_curves/polach_{dry,wet}.csv; (2) fit each from
the default start with Levenberg-Marquardt (identification/configs/polach_{dry,wet}.toml,
the same path as ``wheelrail fit``); (3) write src/wheelrail/data/reference_curves/tkachenko_fits.json and
put the dry coefficients into the [creep] section of every bundled vehicle that uses
Tkachenko's law. ``--check`` does (1)-(2) and verifies the shipped files instead of writing.

    .venv/bin/python identification/fit_polach_defaults.py [--check]
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import tomllib
from pathlib import Path

import numpy as np

import wheelrail  # noqa: F401
from wheelrail.io.curves import load_adhesion_curve
from wheelrail.io.fit_config import load_fit_config, update_toml_values
from wheelrail.jobs.fit import run_fit_config
from wheelrail.analysis.identification import TKACHENKO_KEYS

sys.path.insert(0, str(Path(__file__).resolve().parent))
from make_reference_curves import curves  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
REF = ROOT / "src" / "wheelrail" / "data" / "reference_curves"
VEHICLES = ROOT / "src" / "wheelrail" / "data" / "vehicles"
TOL_RMS = 2.0  # % of the peak adhesion (issue: RMS <= 2 % over creepages 0-0.2)


def _curve_difference(a: dict, b: dict) -> float:
    """Largest difference of Ψ0·k_x and Ψ0·k_y over creepage 0-0.2, relative to the peak."""
    import jax.numpy as jnp

    from wheelrail.analysis.identification import law_from

    eps = jnp.linspace(0.0, 0.2, 401)
    out = 0.0
    for ax in ("kx", "ky"):
        ka = np.asarray(a["psi0"] * getattr(law_from(a), ax)(eps))
        kb = np.asarray(b["psi0"] * getattr(law_from(b), ax)(eps))
        out = max(out, float(np.max(np.abs(ka - kb)) / np.max(np.abs(kb))))
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="verify the shipped files, write nothing")
    args = ap.parse_args(argv)
    for name, (d, s, a, _) in curves().items():
        shipped = load_adhesion_curve(REF / f"polach_{name}.csv")
        same = (np.array_equal(shipped.direction, d) and np.allclose(shipped.creepage, s, rtol=0, atol=1e-12)
                and np.allclose(shipped.adhesion, a, rtol=1e-10, atol=1e-12))
        print(f"polach_{name}.csv {'matches' if same else 'DIFFERS from'} the model")
        if not same:
            return 1
    fits, ok = {}, True
    with tempfile.TemporaryDirectory() as tmp:
        for name in ("dry", "wet"):
            cfg = load_fit_config(ROOT / "identification" / "configs" / f"polach_{name}.toml")
            rep = run_fit_config(cfg, Path(tmp) / f"fitted_{name}.toml", progress=True)
            errs = {k.split(":")[1]: round(v["rms_percent_of_peak"], 4) for k, v in rep["errors"].items()}
            print(f"{name}: {rep['message']} after {rep['iterations']} iterations, "
                  f"{rep['wall_s']:.2f} s; RMS error % of peak: {errs}")
            ok &= all(v <= TOL_RMS for v in errs.values())
            fits[name] = {
                "coefficients": {k: rep["fitted"][k] for k in TKACHENKO_KEYS},
                "rms_percent_of_peak": errs,
                "max_percent_of_peak": {k.split(":")[1]: v["max_percent_of_peak"] for k, v in rep["errors"].items()},
                "iterations": rep["iterations"], "converged": rep["converged"],
                "not_determined": rep["identifiability"]["not_determined"],
                "data": f"src/wheelrail/data/reference_curves/polach_{name}.csv",
            }
    doc = {"law": "Tkachenko, eqs. (1)-(3) of Sapronova", "gauge": "d_x = d_y = 1, max k_x = 1 (Ψ0 = peak adhesion)",
           "method": "Levenberg-Marquardt (optimistix), identification/configs/polach_*.toml",
           "fits": fits}
    text = json.dumps(doc, indent=2, ensure_ascii=False) + "\n"
    dry = fits["dry"]["coefficients"]
    targets = []
    for p in sorted(VEHICLES.glob("*.toml")):
        veh = tomllib.loads(p.read_text())
        if veh.get("creep", {}).get("law", "tkachenko") == "tkachenko":
            targets.append(p)
    if args.check:  # compared as curves: undetermined coefficients may drift with round-off
        shipped = json.loads((REF / "tkachenko_fits.json").read_text())
        for name in fits:
            err = _curve_difference(shipped["fits"][name]["coefficients"], fits[name]["coefficients"])
            if err > 1e-4:
                print(f"tkachenko_fits.json: {name} curves differ from the fit by {err:.2e}")
                ok = False
        for p in targets:
            err = _curve_difference(tomllib.loads(p.read_text())["creep"], dry)
            if err > 1e-4:
                print(f"{p.name}: [creep] curves differ from the fit by {err:.2e} (of the peak)")
                ok = False
        print("shipped defaults match the fit" if ok else "CHECK FAILED")
        return 0 if ok else 1
    (REF / "tkachenko_fits.json").write_text(text)
    for p in targets:
        p.write_text(update_toml_values(p.read_text(), "creep", dry))
        print(f"updated [creep] of {p.relative_to(ROOT)}")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
