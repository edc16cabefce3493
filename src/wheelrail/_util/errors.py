"""The two kinds of failure every part of wheelrail reports.

* :class:`InputError` — bad input (a file, a config, an argument): one line that names the
  field and the problem; the command line exits with status 2 and writes nothing.
* :class:`SolveError` — a computation that could not be carried out (a failed solve, a result
  that is not finite); the command line exits with status 1 and writes nothing.

Every file/config error class of the package derives from :class:`InputError` (and so from
``ValueError``, which callers of the older API caught).
"""

from __future__ import annotations

__all__ = ["InputError", "SolveError"]


class InputError(ValueError):
    """Bad user input, reported in one line (CLI exit status 2)."""


class SolveError(RuntimeError):
    """A failed solve or a non-finite result (CLI exit status 1)."""
