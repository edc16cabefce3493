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
    nd = rep["identifiability"]["not_determined"]
    if nd:
        print("not determined by the data: " + "; ".join(nd))
    outs = [v for v in rep["outputs"].values() if v]
    print("wrote " + ", ".join(outs))
    if not rep["converged"]:
        print(
            "wheelrail: fit did not converge; the best point and diagnostics were written",
            file=sys.stderr,
        )
        return 1
    return 0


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
        help="iteration limit (default: the config's, else 300)",
    )
    ft.add_argument("--quiet", action="store_true", help="no progress bar")
