"""``wheelrail sensitivity``: argument parsing and the command."""

from __future__ import annotations

import sys

from ._common import InputError, add_command, add_config, output_path

__all__ = ["cmd_sensitivity", "register"]


def register(subparsers):
    """Register ``wheelrail sensitivity CONFIG.toml --out DIR`` on the CLI's subparsers."""
    s = add_command(
        subparsers,
        cmd_sensitivity,
        "sensitivity",
        help="parameter sensitivities (elasticities) of a result",
        description="Derivatives of a scalar result (max_flange_force, yaw_amplitude, wavelength,"
        " linear_critical_speed) with respect to every vehicle parameter (or those "
        "listed, by their vehicle-file keys) in one reverse- or forward-mode pass, "
        "per the [sensitivity] table of CONFIG.toml (docs/sensitivity_format.md). "
        "Writes "
        "DIR/sensitivity.csv (ranked by |elasticity|), DIR/sensitivity.json and "
        "DIR/elasticities.png (top 20).",
    )
    add_config(s, "docs/sensitivity_format.md")
    s.add_argument("--out", required=True, type=output_path("--out", "folder"),
                   help="output folder")
    s.add_argument(
        "--top",
        type=int,
        default=None,
        help="rows printed and plotted (default: the config's top, else 20)",
    )
    s.add_argument("--quiet", action="store_true", help="no progress lines (on stderr)")
    return s


def cmd_sensitivity(args) -> int:
    """``wheelrail sensitivity``: bad configuration → :class:`wheelrail.InputError` (one line,
    exit 2, before anything is compiled); a result that is not finite → SolveError (exit 1)."""
    from ..io.sensitivity_config import load_sensitivity_config
    from ..jobs.sensitivity import run_sensitivity_config

    if args.top is not None and args.top < 1:
        raise InputError(f"--top: must be >= 1 (got {args.top})")
    cfg = load_sensitivity_config(args.config)
    if args.top is not None:
        cfg["top"] = args.top
    try:
        say = None if args.quiet else (lambda m: print(m, file=sys.stderr, flush=True))
        table, paths = run_sensitivity_config(cfg, args.out, progress=say)
    except ValueError as err:  # e.g. no critical speed in the range
        raise InputError(str(err).splitlines()[0]) from None
    print(table.format(cfg["top"]))
    print(f"({table.wall_s:.1f} s) wrote " + ", ".join(paths.values()))
    return 0
