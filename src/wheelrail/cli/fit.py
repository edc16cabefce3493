"""``wheelrail fit``: identification of the creep law (and f0) from curves."""

from __future__ import annotations

import sys

from ._common import InputError, add_command, add_config, count, output_path

__all__ = ["cmd_fit", "register"]


def cmd_fit(args) -> int:
    """Check the arguments, run :func:`wheelrail.jobs.fit.run_fit_config`, print the outcome
    (exit status 1 if the fit did not converge)."""
    from ..jobs.fit import run_fit_config

    if not args.out.endswith(".toml"):
        raise InputError(f"--out: the fitted vehicle file must end in .toml (got {args.out})")
    if args.plot and not args.plot.lower().endswith((".png", ".pdf", ".svg")):
        raise InputError(f"--plot: expected a .png, .pdf or .svg path (got {args.plot})")
    rep = run_fit_config(
        args.config,
        args.out,
        method=args.method,
        plot=args.plot,
        progress=not args.quiet,
        max_steps=args.max_steps,
    )
    errs = ", ".join(
        f"{k}: {v.get('rms_percent_of_peak', v.get('rms_percent_of_signal_rms')):.2f} %"
        for k, v in rep["errors"].items()
        if v.get("rms_percent_of_peak", v.get("rms_percent_of_signal_rms")) is not None
    )
    print(
        f"{rep['method']}: {rep['message']} after {rep['iterations']} iterations "
        f"({rep['wall_s']:.1f} s), loss {rep['loss']:.6g}"
    )
    print(f"RMS errors: {errs}")
    if rep.get("coordinates") == "physical":
        _print_physical(rep)
    elif rep.get("critical_speed"):
        _print_critical(rep["critical_speed"])
    nd = rep["identifiability"]["not_determined"]
    if nd and rep.get("coordinates") == "physical":
        print("poorly determined (standard deviation above 2 % in the natural coordinates): "
              + "; ".join(nd))
    elif nd:
        print("not determined by the data: " + "; ".join(nd))
    for w in rep.get("warnings", []):
        print(f"warning: {w}")
    outs = [v for v in rep["outputs"].values() if v]
    print("wrote " + ", ".join(outs))
    if not rep["converged"]:
        print(
            "wheelrail: fit did not converge; the best point and diagnostics were written",
            file=sys.stderr,
        )
        return 1
    return 0


def _print_physical(rep: dict) -> None:
    """Fitted parameters with their 95 % intervals, the creep stiffness (and Kalker's), the
    law beyond the data and the linear critical speed before and after."""
    print(f"{rep['law']} law, fitted parameters (95 % interval):")
    for name, p in rep["parameters"].items():
        lo, hi = p["ci95"]
        tag = "" if p["free"] else "  (held)"
        print(f"  {name:<11} {p['value']:.5g}  [{lo:.5g}, {hi:.5g}]{tag}")
    d = rep["derived"]
    for ax in "xy":
        if f"slope_{ax}" in d:
            kal = d.get(f"kalker_slope_{ax}")
            frac = f" = {d[f'slope_{ax}'] / kal:.3f} x Kalker's" if kal else ""
            print(f"  {ax}: creep stiffness {d[f'slope_{ax}']:.4g} per unit creepage and load"
                  f"{frac}; peak {d[f'peak_{ax}']:.4f} at creepage {d[f'eps_peak_{ax}']:.4g}; "
                  f"{d[f'at_large_{ax}']:.4f} at creepage 0.5")
    alt = (rep.get("creep_stiffness") or {}).get("free_slope_alternative")
    if alt:
        print(f"  (with the creep stiffness free: x {alt['slope_x']:.4g}, y {alt['slope_y']:.4g}, "
              f"RMS {alt['rms_percent_of_peak']:.2f} % of the peak)")
    if rep.get("held_out_rms_percent_of_peak") is not None:
        print(f"held-out points: RMS {rep['held_out_rms_percent_of_peak']:.2f} % of the peak")
    if rep.get("critical_speed"):
        _print_critical(rep["critical_speed"])


def _print_critical(cs: dict) -> None:
    def fmt(c):
        return (f"{c['speed_m_s']:.2f} m/s ({c['speed_km_h']:.0f} km/h)"
                if c["speed_m_s"] is not None else c["message"])

    print(f"linear critical speed of the vehicle: {fmt(cs['before'])} with its own creep "
          f"law, {fmt(cs['after'])} with the fitted one")
    if cs.get("nonlinear"):
        nl = cs["nonlinear"]
        print(f"nonlinear critical speed (continuation): {fmt(nl['before'])} with its own creep "
              f"law, {fmt(nl['after'])} with the fitted one")


def register(sub) -> None:
    """Add this module's commands to the CLI's subparsers."""
    ft = add_command(
        sub,
        cmd_fit,
        "fit",
        help="fit Tkachenko's coefficients and f0 to curves",
        description="Fit the adhesion coefficients a_x...g_y, Ψ0 (and f0 with "
        "time histories) to adhesion curves and/or time histories "
        "named in CONFIG.toml (see wheelrail.io.fit_config). Writes "
        "the fitted vehicle file, OUT.report.json (errors, 95 % intervals, "
        "singular values, correlations, undetermined combinations) "
        "and OUT.log.csv. Exit status 1 if the fit did not converge "
        "(its best point is still written).",
    )
    add_config(ft, "docs/fit_format.md")
    ft.add_argument(
        "--method",
        choices=["adam", "lbfgs", "lm"],
        default=None,
        help="optimiser (default: the config's, else lm = Levenberg-Marquardt)",
    )
    ft.add_argument("--out", required=True, type=output_path("--out"),
                    help="fitted vehicle file (.toml)")
    ft.add_argument("--plot", type=output_path("--plot"),
                    help="figure of data against fit (.png/.pdf/.svg)")
    ft.add_argument(
        "--max-steps",
        type=count("--max-steps", 1),
        default=None,
        help="iteration limit (default: the config's, else 300; 1000 for adhesion curves in "
        "physical coordinates)",
    )
    ft.add_argument("--quiet", action="store_true", help="no progress bar")
