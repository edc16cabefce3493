"""Test-session settings: x64 and XLA's CPU code-generation flag (wheelrail sets both when it
is imported before JAX; worth 22 % of the suite's time, docs/compilation_cache.md), and JAX's persistent
compilation cache, so that the many tests that compile the same vehicle functions (fresh
closures, identical programs) compile each once per session. The cache lives in
``$WHEELRAIL_TEST_JAX_CACHE`` (default ``.pytest_cache/jax`` in the repository, ignored by
git), also for the processes the tests start; set it to an empty string to switch the
cache off."""

import os
from pathlib import Path

import wheelrail  # noqa: F401  (before JAX: x64 and the CPU code-generation flag, wheelrail/__init__.py)
import jax

_default = Path(__file__).resolve().parent.parent / ".pytest_cache" / "jax"
_cache = os.environ.get("WHEELRAIL_TEST_JAX_CACHE", str(_default))
if _cache:
    Path(_cache).mkdir(parents=True, exist_ok=True)
    jax.config.update("jax_compilation_cache_dir", _cache)
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.2)
    jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)
    # the same cache for the processes the tests start (CLI subprocesses, the installed
    # wheel, Dask's worker processes): JAX reads these at import
    os.environ["JAX_COMPILATION_CACHE_DIR"] = _cache
    os.environ["JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS"] = "0.2"
    os.environ["JAX_PERSISTENT_CACHE_MIN_ENTRY_SIZE_BYTES"] = "0"

# the command line's own compilation cache (wheelrail.cli._cache) stays out of the user's
# home: the tests' cache above (JAX_COMPILATION_CACHE_DIR, which the CLI leaves alone), or off
os.environ["WHEELRAIL_CACHE_DIR"] = _cache or "off"


# The longest files first (CPU seconds of a cold run on 2 cores, rounded): pytest-xdist hands
# out whole files (--dist loadfile, pyproject.toml), so that a file's compilations and module
# fixtures are made once; starting with the longest leaves no long file for the end.
LONGEST_FIRST = (
    "test_adjoint.py", "test_sweep.py", "test_sensitivity.py", "test_nonlinear_stability.py",
    "test_identification.py", "test_gradients.py", "test_continuation.py", "test_turnout.py",
    "test_track.py",
    "test_profile_dynamics.py", "test_cli.py", "test_hertz.py", "test_install.py",
    "test_classical.py",
)


def pytest_collection_modifyitems(session, config, items):
    rank = {name: i for i, name in enumerate(LONGEST_FIRST)}
    items.sort(key=lambda item: rank.get(item.path.name, len(rank)))  # stable within a file
