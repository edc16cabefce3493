"""Helpers shared by the tests.

:func:`run_cli` runs the ``wheelrail`` command line in this process (``wheelrail.cli.main``)
with its own working folder and captured stdout/stderr, and returns a
``subprocess.CompletedProcess``. It checks what a subprocess run checks (exit status, the
one-line error on stderr, the files written) without paying the JAX start-up and the
compilations again for every command; a handful of tests still start ``python -m wheelrail``
as a real subprocess, to cover the entry point itself (:func:`run_cli_subprocess`)."""

from __future__ import annotations

import contextlib
import io
import os
import subprocess
import sys
import traceback
from pathlib import Path


def run_cli(cwd: Path, *args: str, timeout: float | None = None) -> subprocess.CompletedProcess:
    """``wheelrail ARGS`` in-process, in folder ``cwd``. An uncaught exception is reported on
    stderr with its traceback and status 1, as the interpreter would."""
    from wheelrail.cli import main

    out, err = io.StringIO(), io.StringIO()
    old = os.getcwd()
    os.chdir(cwd)
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                code = main(list(args))
            except SystemExit as exc:  # argparse: --help (0) and usage errors (2)
                code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
            except Exception:  # noqa: BLE001 - reported like an uncaught exception
                traceback.print_exc()
                code = 1
    finally:
        os.chdir(old)
    return subprocess.CompletedProcess(["wheelrail", *args], code, out.getvalue(), err.getvalue())


def run_cli_subprocess(cwd: Path, *args: str, timeout: float = 600) -> subprocess.CompletedProcess:
    """``python -m wheelrail ARGS`` as a real subprocess in folder ``cwd``."""
    return subprocess.run([sys.executable, "-m", "wheelrail", *args], cwd=cwd,
                          capture_output=True, text=True, timeout=timeout)
