"""Reading the project's TOML input files with one-line errors (configuration files of
``wheelrail fit``, ``sweep`` and ``sensitivity``)."""

from __future__ import annotations

import tomllib
from pathlib import Path

__all__ = ["read_toml", "read_section"]


def read_toml(path, error: type[Exception]) -> dict:
    """The parsed TOML document at ``path``; a missing file, a folder or invalid TOML raise
    ``error`` with one line naming the file."""
    path = Path(path)
    try:
        return tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise error(f"{path}: no such file") from None
    except IsADirectoryError:
        raise error(f"{path}: is a folder, expected a TOML file") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as err:
        raise error(f"{path}: not valid TOML ({str(err).splitlines()[0]})") from None


def read_section(path, section: str, keys, error: type[Exception]) -> dict:
    """The one table ``[section]`` of a single-section TOML file (sweep, sensitivity
    configurations): any other section, a missing table or a key not in ``keys`` raise
    ``error`` with one line naming the file and the key."""
    path = Path(path)
    doc = read_toml(path, error)
    for key in doc:
        if key != section:
            raise error(f"{path}: [{key}]: unknown section (known: {section})")
    sec = doc.get(section)
    if not isinstance(sec, dict):
        raise error(f"{path}: [{section}]: missing section")
    for key in sec:
        if key not in keys:
            raise error(f"{path}: [{section}] {key}: unknown key (known: "
                        f"{', '.join(sorted(keys))})")
    return sec
