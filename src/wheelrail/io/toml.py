"""Reading the project's TOML input files with one-line errors: the vehicle and track files
and the configuration files of ``wheelrail fit``, ``sweep`` and ``sensitivity``."""

from __future__ import annotations

import tomllib
from pathlib import Path

from .fields import check_keys, one_line, read_text

__all__ = ["read_toml", "read_section", "load_document"]


def read_toml(path, error: type[Exception], what: str = "a TOML file") -> dict:
    """The parsed TOML document at ``path``; a file that cannot be read
    (:func:`~wheelrail.io.fields.read_text`; ``what`` names the file expected) or invalid TOML
    raise ``error`` with one line naming the file."""
    text = read_text(path, what, error=error)
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise error(one_line(f"{path}: not valid TOML ({str(err).splitlines()[0]})")) from None


def load_document(path, from_dict, error: type[Exception], what: str = "a TOML file"):
    """``from_dict(document, base_dir=<the file's folder>)`` of the TOML file at ``path``
    (:func:`read_toml`); an ``error`` raised while building is prefixed with the file's
    name."""
    path = Path(path)
    doc = read_toml(path, error, what)
    try:
        return from_dict(doc, base_dir=path.parent)
    except error as err:
        raise error(f"{path.name}: {err}") from None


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
    check_keys(sec, f"{path}: [{section}]", sorted(keys), error=error)
    return sec
