"""What every command shares: one-line argument errors, number types, the vehicle by
name or path, ``--init NAME=VALUE``."""

from __future__ import annotations

import argparse
import math

from .._util.errors import InputError

__all__ = [
    "InputError",
    "Parser",
    "positive",
    "count",
    "load_vehicle",
    "parse_init",
    "add_command",
    "add_vehicle",
    "add_speed",
    "add_config",
]


class Parser(argparse.ArgumentParser):
    """argparse with one-line errors (no usage dump): ``wheelrail …: error: …``, status 2."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message}\n")


def positive(name):
    def parse(text):
        try:
            val = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not a number ({text!r})") from None
        if not math.isfinite(val) or val <= 0:
            raise argparse.ArgumentTypeError(f"must be a finite number > 0 (got {text})")
        return val

    return parse


def count(name, minimum):
    def parse(text):
        try:
            val = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not an integer ({text!r})") from None
        if val < minimum:
            raise argparse.ArgumentTypeError(f"must be >= {minimum} (got {val})")
        return val

    return parse


def load_vehicle(vehicle):
    from ..io.bundled import bundled_vehicle_path
    from ..io.vehicle_file import VehicleFileError, load_vehicle

    try:
        path = bundled_vehicle_path(vehicle)
    except FileNotFoundError:
        raise InputError(f"VEHICLE: no such file or bundled vehicle: {vehicle}") from None
    try:
        return load_vehicle(path)
    except VehicleFileError as err:
        raise InputError(str(err)) from None


def parse_init(items, model):
    init = {}
    names = model.state_names()
    for item in items or []:
        if "=" not in item:
            raise InputError(f"--init: expected NAME=VALUE (got {item!r})")
        key, val = item.split("=", 1)
        key = key.strip()
        if key not in names:
            raise InputError(f"--init: unknown state '{key}' (known: {', '.join(names)})")
        try:
            num = float(val)
        except ValueError:
            raise InputError(f"--init {key}: not a number ({val!r})") from None
        if not math.isfinite(num):
            raise InputError(f"--init {key}: must be finite (got {val})")
        init[key] = num
    return init


def add_command(sub, func, name: str, **kwargs):
    """Register the subcommand ``name`` (argparse ``help=``, ``description=`` in ``kwargs``)
    that runs ``func(args)``; returns its parser for the arguments."""
    p = sub.add_parser(name, **kwargs)
    p.set_defaults(func=func)
    return p


def add_vehicle(p) -> None:
    """The positional VEHICLE: a vehicle file or a bundled name."""
    p.add_argument(
        "vehicle",
        metavar="VEHICLE",
        help="vehicle TOML file (docs/vehicle_format.md) or bundled name",
    )


def add_speed(p) -> None:
    """``--speed V`` in m/s, required and > 0."""
    p.add_argument("--speed", type=positive("--speed"), required=True, help="running speed, m/s")


def add_config(p, page: str) -> None:
    """The positional CONFIG.toml, documented on ``page``."""
    p.add_argument("config", metavar="CONFIG.toml", help=f"configuration file ({page})")


def add_positive(p, flag: str, default, help: str) -> None:
    """An option ``flag`` taking a finite number > 0 (``default`` when absent)."""
    p.add_argument(flag, type=positive(flag), default=default, help=help)
