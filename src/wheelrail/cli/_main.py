"""The ``wheelrail`` command line: ``simulate``, ``stability``, ``paper``, ``conicity``,
``profiles``, ``fit``, ``turnout``, ``sweep``, ``sensitivity``, ``critical-speed``.

Bad input (an unreadable or invalid vehicle file, a speed ≤ 0, an unknown state name) ends
with one line ``wheelrail: error: …`` naming the field and exit status 2, with nothing
written. A solve that fails prints why and exits with status 1, also writing nothing.
"""

from __future__ import annotations

import sys

from . import critical_speed, fit, profiles, run, sensitivity, sweep, turnout
from ._common import InputError, Parser

__all__ = ["main"]


def build_parser() -> Parser:
    p = Parser(
        prog="wheelrail",
        description="Differentiable lateral dynamics of railway vehicles with two-point "
        "wheel-rail contact. VEHICLE is a TOML file (docs/vehicle_format.md) or a "
        "bundled name: loco_2te116_worn, loco_2te116_new, wheelset_free, "
        "wheelset_elastic, bogie_rigid_3axle.",
    )
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND", parser_class=Parser)

    for group in (run, profiles, fit, turnout, sweep, sensitivity, critical_speed):
        group.register(sub)
    return p


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except InputError as err:
        print(f"wheelrail: error: {err}", file=sys.stderr)
        return 2
    except OSError as err:
        print(f"wheelrail: error: {err.filename or ''}: {err.strerror}", file=sys.stderr)
        return 2
    except RuntimeError as err:  # SolveError (a failed solve inside a job), XLA's runtime errors
        print(f"wheelrail: {err}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
