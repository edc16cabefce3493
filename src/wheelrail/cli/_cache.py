"""JAX's persistent compilation cache for the command line (docs/compilation_cache.md).

A command's second run with the same shapes (the same vehicle structure, save grid, chunk
size ...) loads its compiled programs from disk instead of compiling them again. The cache
lives in ``$WHEELRAIL_CACHE_DIR``, else ``$XDG_CACHE_HOME/wheelrail/jax``, else
``~/.cache/wheelrail/jax``; ``WHEELRAIL_CACHE_DIR=off`` turns it off. Sweeps also store their
exported chunk programs in its ``programs/`` subfolder (``$WHEELRAIL_PROGRAM_STORE``,
:func:`wheelrail.analysis.sweep.program_store_dir`), so that a second run neither traces nor
compiles. A cache the user set up
for JAX itself (``JAX_COMPILATION_CACHE_DIR``) is left as it is. Only the command line
switches it on: a program importing wheelrail decides for itself."""

from __future__ import annotations

import os
from pathlib import Path

__all__ = ["cache_dir", "enable_compilation_cache"]

#: compilations shorter than this are not written (they are cheaper than a disk read)
MIN_COMPILE_S = 0.5

OFF = ("off", "0", "no", "none", "false")


def cache_dir(environ=None) -> Path | None:
    """The cache directory the command line uses, or None when it is switched off or JAX's
    own ``JAX_COMPILATION_CACHE_DIR`` is set."""
    env = os.environ if environ is None else environ
    if env.get("JAX_COMPILATION_CACHE_DIR"):
        return None
    raw = env.get("WHEELRAIL_CACHE_DIR")
    if raw is not None:
        return None if raw.strip().lower() in OFF or not raw.strip() else Path(raw).expanduser()
    base = env.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base).expanduser() / "wheelrail" / "jax"


def enable_compilation_cache() -> Path | None:
    """Point JAX's persistent compilation cache at :func:`cache_dir` (made if missing);
    returns the directory, or None if there is none (off, set up by the user, or not
    writable: then the command runs without it)."""
    path = cache_dir()
    if path is None:
        return None
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError:
        return None
    import jax

    jax.config.update("jax_compilation_cache_dir", str(path))
    jax.config.update("jax_persistent_cache_min_compile_time_secs", MIN_COMPILE_S)
    # sweeps also keep their exported chunk programs in it (no tracing on a second run;
    # JAX's cache ignores the subfolder)
    from ..analysis.sweep import PROGRAM_STORE_ENV

    os.environ.setdefault(PROGRAM_STORE_ENV, str(path / "programs"))
    return path
