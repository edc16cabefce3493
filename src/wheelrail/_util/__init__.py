"""Bottom layer: what every other subpackage may use (errors, units, file writing).

Imports nothing from the rest of wheelrail."""

from .errors import InputError as InputError, SolveError as SolveError
