"""``wheelrail conicity`` and ``profiles``: a wheel/rail profile pair, its contact geometry
and its equivalent conicity (EN 15302)."""

from __future__ import annotations

import sys

from ._common import InputError, add_command, add_positive, nonnegative, output_path

__all__ = ["AMPLITUDES_MM", "cmd_conicity", "cmd_profiles", "register"]


def _load(name, kind: str, option: str):
    """The ``kind`` profile named by ``option`` (WHEEL, --rail …): a wheel profile given as
    the rail (or the other way round, by its file's type, ``# kind:`` line or built-in name)
    is refused with one line."""
    from ..io.profile_files import load_profile
    from ..profiles.profile import ProfileError

    try:
        return load_profile(name, kind=kind)
    except ProfileError as err:
        raise InputError(f"{option}: {err}") from None
    except (FileNotFoundError, KeyError, ValueError) as err:
        raise InputError(f"{option}: {err}") from None


def _pair_tables(args):
    """Contact tables of a wheel/rail profile pair named on the command line."""
    from ..profiles.profile import cant
    from ..profiles.tables import contact_tables

    positional = args.command == "profiles"
    wheel = _load(args.wheel, "wheel", "WHEEL" if positional else "--wheel")
    rail = _load(args.rail, "rail", "RAIL" if positional else "--rail")
    if args.cant > 0 and not rail.canted:
        rail = cant(rail, args.cant)
    half = args.taping_half if args.taping_half else (0.75 if args.gauge < 1.5 else 0.79)
    try:
        tab = contact_tables(
            wheel.y,
            wheel.z,
            rail.y,
            rail.z,
            r0=args.r0,
            gauge=args.gauge,
            taping_half=half,
            u_max=args.u_max,
        )
    except ValueError as err:
        raise InputError(f"profiles: {err}") from None
    return wheel, rail, tab, half


def _delta_r_of(tab):
    """Δr(y) = r_left − r_right for a wheelset shifted by y (left wheel outward shift +y)."""
    return tab.u, tab.r_tread - tab.r_tread[::-1]


AMPLITUDES_MM = [1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0, 4.5, 5.0, 5.5, 6.0]


def cmd_conicity(args) -> int:
    import numpy as np

    from ..io.delta_r import format_csv, read_delta_r_csv

    amps = np.asarray(AMPLITUDES_MM) * 1e-3
    if args.delta_r:
        if args.wheel or args.rail:
            raise InputError("--delta-r: give either --delta-r or --wheel/--rail, not both")
        y, dr = read_delta_r_csv(args.delta_r)  # ConicityInputError: an InputError, exit 2
    elif args.wheel and args.rail:
        _, _, tab, _ = _pair_tables(args)
        y, dr = _delta_r_of(tab)
        inside = np.abs(y) < (tab.onset if np.isfinite(tab.onset) else np.inf)
        y, dr = y[inside], dr[inside]
    else:
        raise InputError("give --delta-r FILE.csv, or --wheel W and --rail R")
    amps = amps[amps <= np.max(np.abs(y))]
    rows = _conicity_rows(y, dr, args.r0, amps, args.method)
    sys.stdout.write(format_csv(rows))
    return 0


def _conicity_rows(y, dr, r0, amps, method="B"):
    """conicity_table, but an amplitude at which the equivalent conicity is undefined (Δr(ŷ)
    ≤ 0: no kinematic oscillation of that amplitude) gives nan, with a note on stderr,
    instead of failing the whole table."""
    from ..profiles.conicity import conicity_table

    try:
        return conicity_table(y, dr, r0, amps, method=method)
    except ValueError as err:
        if not str(err).startswith("amplitude "):  # about the whole table: a real error
            raise
        rows = []
        for a in amps:
            try:
                rows += conicity_table(y, dr, r0, [a], method=method)
            except ValueError as err1:
                if not str(err1).startswith("amplitude "):
                    raise
                print(
                    f"wheelrail: note: {str(err1).splitlines()[0]}; tan_gamma_e written as nan",
                    file=sys.stderr,
                )
                rows.append((float(a), float("nan")))
        return rows


def cmd_profiles(args) -> int:
    import numpy as np

    wheel, rail, tab, half = _pair_tables(args)
    y, dr = _delta_r_of(tab)
    onset = tab.onset
    inside = np.abs(y) < (onset if np.isfinite(onset) else np.inf)
    amps = np.asarray([a for a in AMPLITUDES_MM if a * 1e-3 <= np.max(np.abs(y[inside]))]) * 1e-3
    conic = _conicity_rows(y[inside], dr[inside], args.r0, amps, "B")
    print(
        f"wheel {wheel.name} on rail {rail.name}, "
        f"gauge {args.gauge * 1e3:.1f} mm, cant {args.cant:g}, taping lines ±{half * 1e3:.1f} mm"
    )
    print(
        f"flange contact (two-point) from a shift of {onset * 1e3:.2f} mm"
        if np.isfinite(onset)
        else "no flange contact within the shift range"
    )
    if tab.jumps.size:
        print(
            "tread contact-point jumps at shifts (mm): "
            + ", ".join(f"{u * 1e3:.2f}" for u in tab.jumps)
        )
    print("amplitude_mm,tan_gamma_e")
    for a, c in conic:
        print(f"{a * 1e3:.1f},{c:.4f}")
    if args.plot:
        from ..plotting.figures import plot_profile_pair, save

        save(plot_profile_pair(wheel, rail, tab, half, args.gauge, conic), args.plot)
        print(f"wrote {args.plot}")
    return 0


def _add_pair_options(p):
    add_positive(p, "--gauge", 1.435,
        "track gauge, m (default 1.435)")
    p.add_argument(
        "--cant",
        type=nonnegative("--cant"),
        default=0.025,
        help="rail inclination, e.g. 0.025 for 1:40 (default), 0.05 for 1:20",
    )
    add_positive(p, "--taping-half", None,
        "half distance between the taping lines, m (default 0.75 for 1435 mm, 0.79 for 1520 mm)")
    add_positive(p, "--u-max", 0.012,
        "largest wheelset shift tabulated, m (default 0.012)")


def register(sub) -> None:
    """Add this module's commands to the CLI's subparsers."""
    co = add_command(
        sub,
        cmd_conicity,
        "conicity",
        help="equivalent conicity per EN 15302",
        description="Equivalent conicity (EN 15302) against wheelset amplitude "
        "1-6 mm, from a Δr(y) table (CSV y_mm,delta_r_mm) or from a "
        "wheel/rail profile pair; prints CSV amplitude_mm,tan_gamma_e.",
    )
    co.add_argument("--delta-r", metavar="FILE.csv", help="Δr(y) table, columns y_mm,delta_r_mm")
    co.add_argument("--wheel", help="wheel profile: built-in name or .prw/.csv file")
    co.add_argument("--rail", help="rail profile: built-in name or .prr/.csv file")
    add_positive(co, "--r0", 0.46,
        "nominal rolling radius, m (default 0.46)")
    co.add_argument(
        "--method",
        choices=["B", "C"],
        default="B",
        help="B: integration of the kinematic equation (Annex B, default); C: linear regression (Annex C)",
    )
    _add_pair_options(co)

    pr = add_command(
        sub,
        cmd_profiles,
        "profiles",
        help="contact geometry of a wheel/rail profile pair",
        description="Contact points, rolling-radius difference, contact angle, "
        "flange-contact onset and equivalent conicity of a profile pair.",
    )
    pr.add_argument("wheel", metavar="WHEEL", help="built-in name or .prw/.csv file")
    pr.add_argument("rail", metavar="RAIL", help="built-in name or .prr/.csv file")
    add_positive(pr, "--r0", 0.46,
        "nominal rolling radius, m")
    pr.add_argument(
        "--plot", type=output_path("--plot"), help="write a PNG: profiles, contact points, Δr(y), contact angle, conicity"
    )
    _add_pair_options(pr)
