"""Top layer: the ``wheelrail`` command line, one module per command group.

Nothing in wheelrail imports this package; it imports the jobs (and, for checks before a
run, io) lazily inside each command, so that parsing the arguments is cheap."""

from ._main import build_parser as build_parser, main as main
from ._main import make_solves_storable as make_solves_storable
