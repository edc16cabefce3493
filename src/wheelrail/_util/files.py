"""Writing files all or nothing, and strict JSON."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import numpy as np

__all__ = ["atomic_write", "atomic_write_all", "json_safe"]


def _umask() -> int:
    """The process's umask, read without changing it where /proc allows (threads may be
    creating files meanwhile)."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("Umask:"):
                return int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def atomic_write(path, write_fn, mode="w", suffix=None):
    """Write through a temporary file in the same folder and rename: nothing half-written.
    ``write_fn(fh)`` writes the content; the file gets the permissions of a plain ``open()``
    (honouring the umask)."""
    path = Path(path)
    tmp = _stage(path, write_fn, mode, suffix)
    try:
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def _stage(path: Path, write_fn, mode: str, suffix=None) -> str:
    """Write ``path``'s content to a hidden temporary file beside it; returns its name."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.",
                               suffix=suffix or path.suffix)
    # mkstemp creates the file 0600; give it the mode a plain open() would (0666 less umask),
    # so that colleagues on a shared machine can read the results
    os.chmod(tmp, 0o666 & ~_umask())
    try:
        with os.fdopen(fd, mode, **({"newline": ""} if "b" not in mode else {})) as fh:
            write_fn(fh)
    except BaseException:
        os.unlink(tmp)
        raise
    return tmp


def atomic_write_all(entries):
    """The files of one job, all or nothing: ``entries`` is an iterable of ``(path, write_fn,
    mode)``. Every file is first written to a temporary file in its folder; only when all of
    them are written (a full disk, a failing writer or Ctrl-C leaves none of the new files)
    are they renamed into place, one ``os.replace`` each, which cannot fail half-way for
    lack of space. Existing files of other names in the folders are left alone."""
    entries = [(Path(p), fn, mode) for p, fn, mode in entries]
    for path, _, _ in entries:  # a rename onto a folder would fail after the first renames
        if path.is_dir():
            raise IsADirectoryError(21, "Is a directory", str(path))
    staged: list[tuple[str, Path]] = []
    try:
        for path, fn, mode in entries:
            staged.append((_stage(path, fn, mode), path))
        while staged:
            tmp, path = staged[0]
            os.replace(tmp, path)
            staged.pop(0)
    finally:  # a failed write, Ctrl-C or a failed rename: no temporary file is left
        for tmp, _ in staged:
            if os.path.exists(tmp):
                os.unlink(tmp)


def json_safe(obj):
    """Replace non-finite floats by None (strict JSON has no NaN/inf) in nested dicts/lists."""
    if isinstance(obj, dict):
        return {k: json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_safe(v) for v in obj]
    if isinstance(obj, float) and not np.isfinite(obj):
        return None
    return obj
