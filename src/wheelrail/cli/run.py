"""``wheelrail simulate``, ``stability`` and ``paper``."""

from __future__ import annotations

import json
import math
import sys

from ._common import (
    InputError,
    add_command,
    add_positive,
    add_speed,
    add_vehicle,
    count,
    load_vehicle,
    output_path,
    parse_init,
    positive,
    quantity_arg,
)
from .._util.ranges import ANY

__all__ = ["cmd_paper", "cmd_simulate", "cmd_stability", "register"]


def cmd_simulate(args) -> int:
    model = load_vehicle(args.vehicle)
    init = parse_init(args.init, model)
    track, s0 = None, 0.0
    if args.track is None and args.s0 is not None:
        raise InputError("--s0: needs --track (on the default straight track it has no effect)")
    if args.track is not None:
        import numpy as np

        from ..io.track_file import (
            TrackFileError,
            format_summary,
            load_track,
            track_summary,
        )

        try:
            track = load_track(args.track)
        except TrackFileError as err:
            raise InputError(str(err)) from None
        start, end = float(track.s_k[0]), float(track.s_k[-1])
        s0 = start if args.s0 is None else args.s0
        if not math.isfinite(s0):
            raise InputError(f"--s0: must be a finite distance in m (got {args.s0})")
        if not start <= s0 <= end:
            raise InputError(f"--s0: {s0:g} m is outside the track ({start:g} m to {end:g} m)")
        # the front wheelset must not run past the end of the track (refused, not extrapolated)
        x_front = float(np.max(np.asarray(model.assemble().ws_x)))
        s_front = s0 + args.speed * args.t_end + x_front
        if s_front > end + 1e-9 * max(1.0, abs(end)):
            t_max = (end - s0 - x_front) / args.speed
            fit = (
                f"--t-end {t_max:.4g} s at most"
                if t_max > 0
                else "no --t-end (the front wheelset is already past it at t = 0)"
            )
            raise InputError(
                f"--t-end: the front wheelset would reach s = {s_front:g} m, past the end of "
                f"the track at {end:g} m; from --s0 {s0:g} m at {args.speed:g} m/s this allows "
                f"{fit}; shorten the run or lengthen the last element"
            )
        for line in format_summary(track_summary(track, args.speed)):
            print(line)
        sys.stdout.flush()
    from ..io.results import solution_columns, write_csv
    from ..dynamics.simulation import simulate

    sol = simulate(
        model,
        args.speed,
        args.t_end,
        init=init,
        solver=args.solver,
        n_save=args.n_save,
        rtol=args.rtol,
        atol=args.atol,
        track=track,
        s0=s0,
    )
    if not sol.success:
        print(f"wheelrail: solve failed: {sol.message}", file=sys.stderr)
        return 1
    from ..analysis.limit_states import run_limit_state

    limit = run_limit_state(sol, model)  # derailment, flange climb, wheel lift: never success
    cols = solution_columns(sol, limit_state=limit)
    if track is not None:  # distance of the vehicle's reference point, right after t
        t = cols.pop("t")
        cols = {"t": t, "s": s0 + args.speed * t, **cols}
    write_csv(args.out, cols)
    msg = f"wrote {args.out} ({len(sol.t)} rows, {int(sol.num_steps)} solver steps)"
    if args.plot:
        from ..plotting import figures as plotting

        plotting.save(plotting.plot_run(sol), args.plot)
        msg += f" and {args.plot}"
    if limit.reached:
        print(f"status: {limit.message}")
        msg += f"; status {limit.status} (CSV column limit_state)"
    print(msg)
    return 0


def cmd_stability(args) -> int:
    model = load_vehicle(args.vehicle)
    if args.v_max <= args.v_min:
        raise InputError(f"--v-max: must exceed --v-min ({args.v_max:g} <= {args.v_min:g})")
    from ..dynamics.stability import critical_speed

    cs = critical_speed(model, v_min=args.v_min, v_max=args.v_max)
    res = {
        "vehicle": model.name,
        "critical_speed_m_s": cs.speed,
        "critical_speed_km_h": cs.speed * 3.6,
        "hunting_frequency_hz": cs.frequency,
        "wavelength_m": cs.wavelength,
        "bracket_m_s": list(cs.bracket),
        "found": cs.found,
        "message": cs.message,
    }
    if args.json:
        from .._util.files import json_safe

        print(json.dumps(json_safe(res), indent=2, allow_nan=False))
    elif cs.found:
        print(
            f"{model.name}: linear critical speed {cs.speed:.2f} m/s ({cs.speed * 3.6:.1f} km/h),"
            f" hunting frequency {cs.frequency:.3f} Hz, wavelength {cs.wavelength:.2f} m"
        )
    else:
        print(f"{model.name}: {cs.message}")
    return 0


def cmd_paper(args) -> int:
    from ..jobs.paper import format_table, run_paper

    model = load_vehicle(args.vehicle)
    if args.t_end < 3.0:
        raise InputError(f"--t-end: must be >= 3 s for the paper job (got {args.t_end:g})")
    summary = run_paper(args.out, vehicle=model, t_end=args.t_end, progress=not args.quiet)
    print(format_table(summary))
    print(f"figures and summary.json written to {args.out}")
    return 0


def register(sub) -> None:
    """Add this module's commands to the CLI's subparsers."""
    s = add_command(
        sub,
        cmd_simulate,
        "simulate",
        help="run a vehicle on straight track or a track file, write a CSV",
        description="Integrate the vehicle at constant speed on straight track "
        "(or on the track of --track TRACK.toml, docs/track_format.md) "
        "and write every state and contact force as CSV (SI units). "
        "With --track, the CSV gets a column s (distance of the "
        "vehicle's reference point, s0 + V t), the cant deficiency of "
        "every curve is printed, and a run whose front wheelset would "
        "pass the end of the track is refused.",
    )
    add_vehicle(s)
    add_speed(s)
    s.add_argument("--t-end", type=positive("--t-end"), required=True, help="duration, s")
    s.add_argument(
        "--init",
        nargs="*",
        metavar="NAME=VALUE",
        help='initial states, SI or with a unit, e.g. ws1.y=0.005 "bogie1.y=5 mm" '
        "(names: see CSV header)",
    )
    s.add_argument("--out", required=True, type=output_path("--out"), help="output CSV path")
    s.add_argument("--plot", type=output_path("--plot"), help="also write an overview PNG")
    s.add_argument(
        "--solver",
        default="auto",
        choices=["auto", "tsit5", "dopri5", "kvaerno5", "kvaerno3"],
        help="diffrax solver; auto (default) takes the implicit kvaerno5 below 8 m/s, "
        "where creep damping makes the equations stiff, and tsit5 above",
    )
    s.add_argument(
        "--n-save",
        type=count("--n-save", 2),
        default=2001,
        help="number of saved time points (>= 2)",
    )
    s.add_argument("--rtol", type=positive("--rtol"), default=1e-6)
    s.add_argument("--atol", type=positive("--atol"), default=1e-8)
    s.add_argument(
        "--track",
        metavar="TRACK.toml",
        help="track file: elements, cant, irregularity, turnout (default: straight, "
        "perfect track)",
    )
    s.add_argument(
        "--s0",
        type=quantity_arg("--s0", ANY),
        default=None,
        help="distance s of the vehicle's reference point at t = 0, m (with --track; "
        "default: the track's start)",
    )

    st = add_command(
        sub,
        cmd_stability,
        "stability",
        help="linear critical speed and hunting frequency",
        description="Linear critical speed from the eigenvalues of the Jacobian "
        "at the centred equilibrium, by bisection over speed.",
    )
    add_vehicle(st)
    st.add_argument("--json", action="store_true", help="print JSON")
    add_positive(st, "--v-min", 1.0,
        "lowest speed, m/s")
    add_positive(st, "--v-max", 150.0,
        "highest speed, m/s")

    pp = add_command(
        sub,
        cmd_paper,
        "paper",
        help="reproduce the paper's straight-track results",
        description="The main job: the worn-flange locomotive on straight track "
        "at 10, 20, 30 m/s; writes Figs. 4-8 as PNG and summary.json, "
        "prints period, wavelength and max yaw beside the paper's.",
    )
    pp.add_argument("--out", required=True, type=output_path("--out", "folder"),
                    help="output folder")
    pp.add_argument(
        "--vehicle", default="loco_2te116_worn", help="vehicle (default: loco_2te116_worn)"
    )
    add_positive(pp, "--t-end", 20.0,
        "duration of each run, s")
    pp.add_argument("--quiet", action="store_true", help="no progress bar")
