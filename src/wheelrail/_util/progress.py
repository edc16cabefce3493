"""Progress for work that runs inside one long JAX call (compilation and a solve hold no
Python loop to report from): a daemon thread says how long it has been running."""

from __future__ import annotations

import contextlib
import threading
import time
from collections.abc import Callable

__all__ = ["heartbeat"]


@contextlib.contextmanager
def heartbeat(say: Callable[[str], None] | None, what: str, every: float = 5.0):
    """Within the block, ``say(f"{what} … {n} s")`` every ``every`` seconds (JAX releases the
    GIL while it compiles and runs, so the thread gets its turn); ``say`` None: silent."""
    if say is None:
        yield
        return
    stop = threading.Event()
    t0 = time.perf_counter()

    def beat():
        while not stop.wait(every):
            say(f"{what} ... {time.perf_counter() - t0:.0f} s")

    thread = threading.Thread(target=beat, daemon=True)
    thread.start()
    try:
        yield
    finally:
        stop.set()
        thread.join()
