"""Twin experiment: recover the "true" creep coefficients and f0 from the synthetic time
histories of make_twin_data.py (1 % noise, three speeds), and compare optimisers.

1. ``wheelrail fit identification/configs/twin_worn.toml`` (Levenberg-Marquardt, optimistix,
   forward mode through diffrax): f0 against the truth, every combination the report calls
   identifiable against the truth, and the undetermined directions against the known exact
   symmetries of the law (full 14-parameter Jacobian at the fit).
2. The same dynamic problem restricted to (c_x, c_y, f0) with LM and with optax Adam, and the
   quasi-static dry-rail Polach fit with LM, L-BFGS and Adam: iterations, wall time, loss.

Writes identification/results/twin_experiment.json and prints a summary.

    .venv/bin/python identification/twin_experiment.py [--skip-optimisers]
"""

from __future__ import annotations

import argparse
import json
import math
import tempfile
from pathlib import Path

import numpy as np

import wheelrail  # noqa: F401
from wheelrail.analysis import identification as idf
from wheelrail.analysis.fit_residuals import residual_function
from wheelrail.io.fit_config import load_fit_config
from wheelrail.jobs.fit import run_fit_config
from wheelrail.io import json_safe

ROOT = Path(__file__).resolve().parents[1]
CFG = ROOT / "identification" / "configs"


def recovery(report: dict, truth: dict) -> dict:
    """Errors of f0 and of each identifiable log-combination against the truth (fit gauge)."""
    fit = report["fitted_in_fit_gauge"]
    ident = report["identifiability"]
    combos = []
    for d in ident["directions"]:
        if d["label"] != "identifiable":
            continue
        dlog = sum(c * (math.log(fit[n]) - math.log(truth[n])) for n, c in d["vector"].items())
        combos.append({"combination": d["combination"], "std_log": d["std_log"],
                       "error_percent": 100 * (math.exp(dlog) - 1)})
    return {"f0_fit": fit["f0"], "f0_true": truth["f0"],
            "f0_error_percent": 100 * (fit["f0"] / truth["f0"] - 1), "combinations": combos,
            "max_combination_error_percent": max(abs(c["error_percent"]) for c in combos)}


def null_space(report: dict) -> dict:
    """The numerically null directions of the full Jacobian and how the known symmetries lie
    in them."""
    g = report["gauge_check"]
    s = np.asarray(g["singular_values"])
    return {"n_null": g["n_null"], "relative_singular_values_smallest": list(s[-6:] / s[0]),
            "symmetry_residuals": g["symmetries"]}


def optimiser_comparison(tmp: Path) -> list:
    rows = []
    cfg = load_fit_config(CFG / "polach_dry.toml")
    for method, steps in (("lm", 400), ("lbfgs", 400), ("adam", 3000)):
        cfg["max_steps"] = steps
        rep = run_fit_config(cfg, tmp / f"qs_{method}.toml", method=method, progress=False)
        rows.append({"problem": "quasi-static, Polach dry (10 parameters)", "method": method,
                     "iterations": rep["iterations"], "wall_s": rep["wall_s"], "loss": rep["loss"],
                     "converged": rep["converged"], "message": rep["message"]})
    cfg = load_fit_config(CFG / "twin_worn.toml")
    cfg["space"] = idf.default_space(cfg["start"], True, free=["cx", "cy", "f0"])
    cfg["stages"] = []
    for method, steps, lr in (("lm", 40, None), ("adam", 150, 0.05)):
        cfg["max_steps"] = steps
        if lr:
            cfg["learning_rate"] = lr
        rep = run_fit_config(cfg, tmp / f"dyn_{method}.toml", method=method, progress=False)
        rows.append({"problem": "dynamic twin, (c_x, c_y, f0)", "method": method,
                     "iterations": rep["iterations"], "wall_s": rep["wall_s"], "loss": rep["loss"],
                     "converged": rep["converged"], "message": rep["message"],
                     "f0": rep["fitted"]["f0"]})
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--skip-optimisers", action="store_true")
    ap.add_argument("--out", default=str(ROOT / "identification" / "results"))
    args = ap.parse_args(argv)
    truth = json.loads((ROOT / "src" / "wheelrail" / "data" / "reference_curves" / "twin_truth.json").read_text())["truth"]
    cfg = load_fit_config(CFG / "twin_worn.toml")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rep = run_fit_config(cfg, out / "twin_fitted.toml", plot=out / "twin_fit.png")
    fn = residual_function(cfg["model"], cfg["quasi_static"], cfg["dynamic"])
    r_true = np.asarray(fn({k: np.asarray(v) for k, v in truth.items()}))
    summary = {
        "fit": {k: rep[k] for k in ("method", "converged", "message", "iterations", "wall_s", "loss", "stages")},
        "loss_at_truth": 0.5 * float(np.sum(r_true ** 2)),
        "recovery": recovery(rep, truth),
        "null_space": null_space(rep),
        "not_determined": rep["identifiability"]["not_determined"],
        "singular_values": rep["identifiability"]["singular_values"],
    }
    ok_f0 = abs(summary["recovery"]["f0_error_percent"]) <= 3.0
    ok_comb = summary["recovery"]["max_combination_error_percent"] <= 5.0
    sym = summary["null_space"]["symmetry_residuals"]
    ok_sym = all(v < 1e-8 for v in sym.values())
    summary["checks"] = {"f0_within_3_percent": ok_f0, "identifiable_within_5_percent": ok_comb,
                         "known_symmetries_null": ok_sym}
    if not args.skip_optimisers:
        with tempfile.TemporaryDirectory() as tmp:
            summary["optimisers"] = optimiser_comparison(Path(tmp))
    (out / "twin_experiment.json").write_text(json.dumps(json_safe(summary), indent=2, ensure_ascii=False) + "\n")
    rc = summary["recovery"]
    print(f"fit: {rep['message']}, {rep['iterations']} iterations, {rep['wall_s']:.0f} s, loss "
          f"{rep['loss']:.4f} (at the truth {summary['loss_at_truth']:.4f})")
    print(f"f0 {rc['f0_fit']:.4f} vs {rc['f0_true']} ({rc['f0_error_percent']:+.2f} %)")
    for c in rc["combinations"]:
        print(f"  identifiable {c['combination']}: {c['error_percent']:+.2f} % (std {100 * c['std_log']:.2f} %)")
    print("not determined: " + "; ".join(summary["not_determined"]))
    print(f"full Jacobian: {summary['null_space']['n_null']} null directions; symmetry residuals "
          + ", ".join(f"{v:.1e}" for v in sym.values()))
    for row in summary.get("optimisers", []):
        print(f"  {row['problem']:42s} {row['method']:6s} {row['iterations']:5d} it "
              f"{row['wall_s']:7.1f} s loss {row['loss']:.6g} {row['message']}")
    print("checks: " + ", ".join(f"{k} {'ok' if v else 'FAILED'}" for k, v in summary["checks"].items()))
    return 0 if all(summary["checks"].values()) else 1


if __name__ == "__main__":
    raise SystemExit(main())
