"""Bottom layer: what every other subpackage may use (errors, units, plausibility ranges,
file writing).

Imports nothing from the rest of wheelrail."""

from .errors import InputError as InputError
from .errors import SolveError as SolveError
from .files import atomic_write as atomic_write
from .files import json_safe as json_safe
from .progress import heartbeat as heartbeat
from .ranges import RANGES as RANGES
from .ranges import RangeWarning as RangeWarning
from .ranges import check_range as check_range
from .ranges import range_checks as range_checks
from .units import UNITS as UNITS
from .units import normalise_unit as normalise_unit
from .units import parse_quantity as parse_quantity
from .units import UnitError as UnitError
