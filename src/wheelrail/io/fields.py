"""The one field-reader toolkit behind every file format of wheelrail.

Every reader (vehicle, track, curve, profile and configuration files) takes its values
through these functions, so every error has the same form: one line
``<field>: <problem> (got <value>)`` raised as the reader's own error class (a subclass of
:class:`wheelrail.InputError`). ``field`` names where the value sits, e.g.
``"[primary] k_y"`` or ``"curves.csv:12 creepage"``.

Quantities are SI inside; a file may give a bare number (SI) or ``"number unit"``
(:mod:`wheelrail._util.units`).
"""

from __future__ import annotations

import difflib
import math
from pathlib import Path

from .._util.errors import InputError
from .._util.units import UNITS, UnitError, normalise_unit, parse_quantity

__all__ = ["POS", "NONNEG", "ANY", "one_line", "shown", "check_rule", "quantity", "choice",
           "integer", "boolean", "text", "quantity_list", "check_keys", "table", "did_you_mean",
           "vehicle_path", "load_vehicle_ref"]

#: value rules: > 0, >= 0, anything finite; a tuple ``(lo, hi)`` means the open interval
POS, NONNEG, ANY = "> 0", ">= 0", "any"


def one_line(text) -> str:
    """``text`` on one line (a file name or a message with line breaks)."""
    return " ".join(str(text).splitlines())


def shown(raw) -> str:
    """How a raw value is quoted in a message: strings with quotes, numbers as they are."""
    return repr(raw) if isinstance(raw, str) else str(raw)


def did_you_mean(name: str, known) -> str:
    """``"; did you mean a, b?"`` for the closest names in ``known``, or ``""``."""
    close = difflib.get_close_matches(str(name), [str(k) for k in known], n=3)
    return f"; did you mean {', '.join(close)}?" if close else ""


def check_rule(field: str, val: float, rule=ANY, raw=None, *, error=InputError) -> float:
    """``val`` if it is finite and obeys ``rule`` (:data:`POS`, :data:`NONNEG`, :data:`ANY` or
    an open interval ``(lo, hi)``), else ``error``."""
    got = shown(raw) if raw is not None else f"{val:g}"
    if not math.isfinite(val):
        raise error(f"{field}: must be a finite number (got {got})")
    if rule == POS and not val > 0:
        raise error(f"{field}: must be > 0 (got {got})")
    if rule == NONNEG and not val >= 0:
        raise error(f"{field}: must be >= 0 (got {got})")
    if isinstance(rule, tuple) and not rule[0] < val < rule[1]:
        raise error(f"{field}: must lie in ({rule[0]:g}, {rule[1]:g}) in SI (got {got})")
    return val


def infer_dimension(raw) -> str:
    """The dimension a ``"number unit"`` string's unit belongs to (a bare number:
    dimensionless)."""
    if not isinstance(raw, str):
        return "dimensionless"
    parts = raw.strip().split(None, 1)
    unit = normalise_unit(parts[1]) if len(parts) > 1 else ""
    dims = [d for d, t in UNITS.items() if unit in t and (unit or d == "dimensionless")]
    return dims[0] if dims else "dimensionless"


def quantity(raw, field: str, dimension: str | None, rule=ANY, *, error=InputError,
             raw_in_message: bool = True) -> float:
    """A quantity in SI from a bare number or ``"number unit"`` of ``dimension`` (None: the
    dimension of the unit given), checked against ``rule``."""
    dim = infer_dimension(raw) if dimension is None else dimension
    try:
        val = parse_quantity(raw, dim)
    except UnitError as err:
        raise error(f"{field}: {err}") from None
    return check_rule(field, val, rule, raw if raw_in_message else None, error=error)


def quantity_list(raw, field: str, dimension: str | None, rule=ANY, *, error=InputError,
                  min_len: int = 0) -> list[float]:
    """A list of quantities (each read by :func:`quantity`, named ``field[i]``)."""
    if not isinstance(raw, list):
        raise error(f"{field}: must be a list (got {shown(raw)})")
    if len(raw) < min_len:
        raise error(f"{field}: needs at least {min_len} value{'s' * (min_len != 1)} "
                    f"(got {len(raw)})")
    return [quantity(v, f"{field}[{i}]", dimension, rule, error=error) for i, v in enumerate(raw)]


def choice(raw, field: str, choices, *, error=InputError) -> str:
    """One of ``choices`` (strings)."""
    if not isinstance(raw, str) or raw not in choices:
        raise error(f"{field}: must be one of {', '.join(choices)} (got {shown(raw)})")
    return raw


def integer(raw, field: str, minimum: int | None = None, maximum: int | None = None, *,
            error=InputError) -> int:
    """A whole number (not a bool, not a float) within [minimum, maximum]."""
    if isinstance(raw, bool) or not isinstance(raw, int):
        raise error(f"{field}: must be a whole number (got {shown(raw)})")
    if minimum is not None and raw < minimum:
        raise error(f"{field}: must be >= {minimum} (got {raw})")
    if maximum is not None and raw > maximum:
        raise error(f"{field}: must be <= {maximum} (got {raw})")
    return raw


def boolean(raw, field: str, *, error=InputError) -> bool:
    """``true`` or ``false``."""
    if not isinstance(raw, bool):
        raise error(f"{field}: must be true or false (got {shown(raw)})")
    return raw


def text(raw, field: str, what: str = "a non-empty string", *, error=InputError) -> str:
    """A non-empty string."""
    if not isinstance(raw, str) or not raw.strip():
        raise error(f"{field}: must be {what} (got {shown(raw)})")
    return raw


def table(doc: dict, name: str, *, error=InputError, needed: bool = False) -> dict | None:
    """The sub-table ``[name]`` of a parsed TOML document (None if absent and not needed)."""
    raw = doc.get(name)
    if raw is None:
        if needed:
            raise error(f"[{name}]: missing section")
        return None
    if not isinstance(raw, dict):
        raise error(f"[{name}]: must be a table ([{name}] followed by key = value lines)")
    return raw


def check_keys(raw: dict, where: str, known, *, error=InputError, hint: str = "") -> None:
    """Refuse the first key of ``raw`` that is not in ``known``, with the known keys."""
    for key in raw:
        if key not in known:
            raise error(f"{where} {key}: unknown key{hint} (known: {', '.join(known)})")


def vehicle_path(raw, field: str, base_dir=None, *, error=InputError) -> Path:
    """The vehicle file named by ``raw``: a bundled name (``loco_2te116_worn``) or a path,
    relative to ``base_dir`` (the folder of the file that names it) when given."""
    from .bundled import BUNDLED, bundled_vehicle_path

    text(raw, field, "a vehicle file or a bundled vehicle name", error=error)
    cand = Path(raw)
    if base_dir is not None and not cand.is_absolute() and (Path(base_dir) / cand).exists():
        cand = Path(base_dir) / cand
    if cand.suffix == ".toml" and cand.is_file():
        return cand
    try:
        return bundled_vehicle_path(raw)
    except FileNotFoundError:
        raise error(f"{field}: no such file or bundled vehicle: {raw} (bundled: "
                    f"{', '.join(BUNDLED)})") from None


def load_vehicle_ref(raw, field: str, base_dir=None, *, error=InputError):
    """The :class:`~wheelrail.dynamics.vehicle.VehicleModel` of a bundled name or file path
    (see :func:`vehicle_path`); a faulty vehicle file raises ``error`` with its one line."""
    from .vehicle_file import VehicleFileError, load_vehicle

    path = vehicle_path(raw, field, base_dir, error=error)
    try:
        return load_vehicle(path)
    except VehicleFileError as err:
        raise error(str(err)) from None
