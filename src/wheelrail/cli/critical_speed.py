"""``wheelrail critical-speed``: argument parsing and the command."""

from __future__ import annotations

from ._common import (InputError, add_command, add_positive, add_vehicle, load_vehicle,
                      output_path)

__all__ = ["cmd_critical_speed", "register"]


def register(subparsers):
    """Register ``wheelrail critical-speed VEHICLE --out DIR`` on the CLI's subparsers."""
    p = add_command(
        subparsers,
        cmd_critical_speed,
        "critical-speed",
        help="nonlinear critical speed (limit cycles) beside the linear one",
        description="--method continuation (default): periodic orbits by shooting, "
        "continued in speed from the Hopf point (the linear critical speed) through the "
        "fold of the branch; the nonlinear critical speed is the lowest speed of the "
        "branch (docs/continuation.md). --method sweep: decreasing-speed sweep from a "
        "large perturbation (flange contact), vmapped over the speeds; the lowest speed "
        "at which a limit cycle persists (amplitude of ws1.y above the threshold and "
        "not decaying between the last two windows), refined by bisection (options --n, "
        "--t-end, --window, --kick, --threshold, --tol, --fixed-dt). Writes "
        "DIR/critical_speed.json and DIR/bifurcation.png (amplitude against speed); --map "
        "also DIR/stability_map.png.",
    )
    add_vehicle(p)
    p.add_argument("--out", required=True, type=output_path("--out", "folder"),
                   help="output folder")
    add_positive(p, "--v-min", 10.0,
        "lowest speed, m/s (default 10)")
    add_positive(p, "--v-max", 50.0,
        "highest speed, m/s (default 50)")
    p.add_argument("--method", choices=("continuation", "sweep"), default="continuation",
                   help="continuation of limit cycles (default) or the sweep of kicked runs")
    p.add_argument("--gradient", action="store_true",
                   help="with --method continuation: the fold speed's derivative with "
                   "respect to every vehicle parameter, in the JSON ('gradient')")
    p.add_argument("--n", type=int, default=21, help="speeds in the sweep (>= 2, default 21)")
    add_positive(p, "--t-end", 40.0,
        "duration of each run, s (default 40)")
    add_positive(p, "--window", None,
        "length of each of the two measuring windows, s (default t_end/6)")
    add_positive(p, "--kick", None,
        "initial lateral displacement of the leading bogie and its wheelsets, m "
        "(default: flange clearance + 1 mm)")
    add_positive(p, "--threshold", 1e-3,
        "limit-cycle amplitude threshold, m (default 0.001)")
    add_positive(p, "--tol", 0.1,
        "width to which the bracket is bisected, m/s (default 0.1)")
    add_positive(p, "--fixed-dt", None,
        "constant step, s (default: adaptive Tsit5)")
    p.add_argument(
        "--mode",
        choices=("any", "bogie"),
        default="any",
        help="which instabilities count: any limit cycle and mode (default), or only "
        "the running gear's (bogie/wheelset hunting; carbody modes, in which the "
        "carbody moves at the pivots at least half as much as ws1, are reported "
        "but not counted)",
    )
    p.add_argument(
        "--map",
        action="store_true",
        help="also write the linear stability map over speed and conicity (conical wheels)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    return p


def cmd_critical_speed(args) -> int:
    """Check the arguments, run :func:`wheelrail.jobs.critical_speed.run_critical_speed`,
    print the outcome."""
    from ..contact.geometry import ConicalWheel
    from ..jobs.critical_speed import run_critical_speed

    if args.v_min >= args.v_max:
        raise InputError(
            f"--v-min, --v-max: need v-min < v-max (got {args.v_min:g} >= {args.v_max:g} m/s)"
        )
    if args.n < 2:
        raise InputError(f"--n: need at least 2 speeds (got {args.n})")
    if args.window is not None and not 2 * args.window < args.t_end:
        raise InputError(
            f"--window: need 2 window < t-end (got {args.window:g} s, t-end {args.t_end:g} s)"
        )
    if args.fixed_dt is not None and not args.fixed_dt < args.t_end:
        raise InputError("--fixed-dt: must be smaller than --t-end")
    if args.gradient and args.method != "continuation":
        raise InputError("--gradient: needs --method continuation")
    model = load_vehicle(args.vehicle)
    if args.map and not isinstance(model.geometry, ConicalWheel):
        raise InputError("--map: the vehicle's geometry has no conicity (profile geometry)")
    say = (lambda s: None) if args.quiet else (lambda s: print(s, flush=True))
    job = run_critical_speed(
        model,
        args.out,
        v_min=args.v_min,
        v_max=args.v_max,
        n_speeds=args.n,
        t_end=args.t_end,
        window=args.window,
        kick=args.kick,
        amplitude_threshold=args.threshold,
        tol=args.tol,
        fixed_dt=args.fixed_dt,
        mode=args.mode,
        with_map=args.map,
        method=args.method,
        gradient=args.gradient,
        progress=say,
    )
    res = job["result"]
    print(f"{model.name}: " + (res.report() if args.method == "continuation" else res.message))
    print("wrote " + ", ".join(str(p) for p in job["files"]))
    return 0
