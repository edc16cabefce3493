"""``wheelrail turnout``: a facing move over a switch blade."""

from __future__ import annotations

from ._common import InputError, add_command, add_speed, add_vehicle, load_vehicle, output_path

__all__ = ["cmd_turnout", "register"]


def cmd_turnout(args) -> int:
    """Load the vehicle and the track, run :func:`wheelrail.jobs.turnout.run_turnout`, print
    the phases and the peak forces."""
    from ..jobs.turnout import run_turnout

    model = load_vehicle(args.vehicle)
    track = None  # the job's default scenario
    if args.track:
        from ..io.track_file import load_track

        track = load_track(args.track)  # a TrackFileError is an InputError: one line, exit 2
        if track.turnout is None:
            raise InputError(f"--track: {args.track}: the track has no [turnout] section")
    met = run_turnout(model, args.speed, out=args.out, track=track)
    w = met["wheelsets"][0]
    roman = {1: "I", 2: "II", 3: "III"}
    seq = " -> ".join(roman[p] for p in w["phase_sequence"]) or "no flange contact"
    print(
        f"{met['standard']} facing move at {args.speed:g} m/s, leading wheelset: phases {seq}; "
        f"phase II from s = {w['phase_II_from_m']:.2f} m, III from {w['phase_III_from_m']:.2f} m "
        f"(geometric point II {met['geometric_point_II_m']:.2f} m)"
    )
    print(
        f"peak N2 {w['peak_N2_kN']:.1f} kN, N3 {w['peak_N3_kN']:.1f} kN, N_sigma "
        f"{w['peak_N_sigma_kN']:.1f} kN; max Y/Q {w['max_Y_over_Q']:.3f} (Nadal limit "
        f"{met['nadal_limit']:.3f}); max axle sum Y {w['max_sum_Y_kN']:.1f} kN (Prud'homme "
        f"{met['prudhomme_limit_kN']:.1f} kN){'; CLIMB RISK FLAGGED' if w['climb_flagged'] else ''}"
    )
    if args.out:
        print(f"wrote {args.out}/turnout_{args.speed:g}ms.csv, .json and .png")
    return 0


def register(sub) -> None:
    """Add this module's commands to the CLI's subparsers."""
    tu = add_command(
        sub,
        cmd_turnout,
        "turnout",
        help="facing move over a switch blade (paper Fig. 10)",
        description="The vehicle passes a switch in the facing direction: flange "
        "forces on the stock rail (N2) and the blade (N3), N_sigma "
        "(eq. 17), phases I-III, Y/Q against Nadal's limit. Default "
        "track: a left-hand curve R 600 m, cant 100 mm, with a "
        "1/11-R65 blade on the outer rail at 300 m "
        "(wheelrail.jobs.turnout).",
    )
    add_vehicle(tu)
    add_speed(tu)
    tu.add_argument("--track", help="track file with a [turnout] section (docs/track_format.md)")
    tu.add_argument("--out", type=output_path("--out", "folder"),
                    help="output folder for turnout_<V>ms.csv/.json/.png")
