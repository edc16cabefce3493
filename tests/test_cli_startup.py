"""Start-up of the command line (issue 15): ``import wheelrail`` loads its public names on
first use, so ``wheelrail --help`` imports no JAX; x64 is on however JAX gets imported; a
fresh command-line process makes diffrax's solve programs storable in the persistent cache
(``EQX_ON_ERROR=nan``), so a second run of a sweep loads its batch instead of compiling it.

Each check runs in a new interpreter (the test process has JAX imported already)."""

from __future__ import annotations

import os
import re
import subprocess
import sys

import pytest


def _python(code: str, **env) -> str:
    base = {k: v for k, v in os.environ.items() if k not in ("EQX_ON_ERROR", "JAX_ENABLE_X64")}
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=300, env={**base, **env})
    assert proc.returncode == 0, proc.stderr[-2000:]
    return proc.stdout.strip()


@pytest.mark.parametrize("argv", [["--help"], ["sweep", "--help"], ["fit", "--help"],
                                  ["simulate", "--help"]])
def test_help_imports_no_jax(argv):
    out = _python(
        "import sys\nfrom wheelrail.cli import main\n"
        f"try:\n    main({argv!r})\nexcept SystemExit as e:\n    assert e.code == 0\n"
        "print('JAX', 'jax' in sys.modules, 'equinox' in sys.modules)")
    assert out.splitlines()[-1] == "JAX False False", out


def test_x64_whichever_is_imported_first():
    assert _python("import wheelrail, jax.numpy as jnp\nprint(jnp.zeros(1).dtype)") == "float64"
    assert _python("import jax, jax.numpy as jnp, wheelrail\nprint(jnp.zeros(1).dtype)") == "float64"
    out = _python("import sys, wheelrail\nprint('jax' in sys.modules)\n"
                  "from wheelrail import solve, TkachenkoLaw\nprint(callable(solve), "
                  "TkachenkoLaw.__module__)")
    assert out.splitlines() == ["False", "True wheelrail.contact.creep"]


def test_cpu_codegen_flag_added_unless_named_or_jax_first():
    """wheelrail imported before JAX adds its XLA CPU flag to XLA_FLAGS (after the user's
    flags); a value the user named is kept; a JAX imported first keeps XLA's default."""
    code = "import os, wheelrail\nprint(repr(os.environ.get('XLA_FLAGS')))"
    env = {k: v for k, v in os.environ.items() if k != "XLA_FLAGS"}
    flag = "--xla_cpu_use_fusion_emitters=false"

    def run(code, **extra):
        proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                              env={**env, **extra}, timeout=300)
        assert proc.returncode == 0, proc.stderr[-2000:]
        return proc.stdout.strip()

    assert run(code) == repr(flag)
    assert run(code, XLA_FLAGS="--xla_dump_to=/tmp/x") == repr(f"--xla_dump_to=/tmp/x {flag}")
    assert run(code, XLA_FLAGS="  ") == repr(flag)
    named = "--xla_cpu_use_fusion_emitters=true"
    assert run(code, XLA_FLAGS=named) == repr(named)
    jax_first = "import os, jax, wheelrail\nprint(repr(os.environ.get('XLA_FLAGS')))"
    assert run(jax_first) == "None"


def test_command_line_makes_solves_storable_unless_told_otherwise():
    code = ("import equinox._errors as e\nfrom wheelrail.cli import make_solves_storable\n"
            "make_solves_storable()\nprint(e.EQX_ON_ERROR)")
    # equinox imported before: the setting of the process stays
    assert _python(code) == "raise"
    fresh = ("from wheelrail.cli import make_solves_storable\nmake_solves_storable()\n"
             "import equinox._errors as e\nprint(e.EQX_ON_ERROR)")
    assert _python(fresh) == "nan"
    assert _python(fresh, EQX_ON_ERROR="raise") == "raise"


def test_second_sweep_loads_its_solve_from_the_cache(tmp_path):
    """Two runs of a small sweep in new processes: the first stores its chunk program (exported
    with ``jax.export`` into ``programs/``, and compiled into JAX's cache), the second adds
    nothing, prints that it used the stored program with under 2 s of compilation (issue 15:
    no tracing, no lowering of the solve, the compiled code from the cache) and writes the
    same table byte for byte; a damaged stored program is replaced, with the same table."""
    cfg = tmp_path / "s.toml"
    cfg.write_text('[sweep]\nvehicle = "wheelset_elastic"\nt_end = "2 s"\nsettle = "1 s"\n'
                   'histories = false\nmetrics = ["max_abs_y1"]\n\n[sweep.grid]\n'
                   'speed = { from = "10 m/s", to = "20 m/s", n = 2 }\n')
    env = {k: v for k, v in os.environ.items()
           if not k.startswith("JAX_COMPILATION_CACHE") and k not in ("WHEELRAIL_CACHE_DIR",
                                                                      "EQX_ON_ERROR")}
    cache = tmp_path / "cache"

    def run(out):
        proc = subprocess.run([sys.executable, "-m", "wheelrail", "sweep", str(cfg), "--out",
                               str(tmp_path / out)], capture_output=True, text=True,
                              timeout=600, env={**env, "WHEELRAIL_CACHE_DIR": str(cache)})
        assert proc.returncode == 0, proc.stderr[-2000:]
        summary = next(line for line in proc.stdout.splitlines() if " points in " in line)
        files = sorted(str(p.relative_to(cache)) for p in cache.rglob("*") if p.is_file())
        return files, summary

    first, s1 = run("a")
    assert any(f.startswith("programs/sweep-") and f.endswith(".jaxexport") for f in first), first
    assert any(not f.startswith("programs/") for f in first), first  # the compiled code
    second, s2 = run("b")
    assert second == first
    assert "(stored program)" not in s1 and "(stored program)" in s2, (s1, s2)
    compile_s = float(re.search(r"compile ([0-9.]+) s", s2).group(1))
    assert compile_s < 2.0, s2
    assert (tmp_path / "a" / "sweep.csv").read_bytes() == (tmp_path / "b" / "sweep.csv").read_bytes()
    # a damaged stored program is exported again, with the same table
    prog = next(cache.glob("programs/*.jaxexport"))
    prog.write_bytes(b"not a program")
    third, s3 = run("c")
    assert third == first and "(stored program)" not in s3 and prog.stat().st_size > 1000
    assert (tmp_path / "a" / "sweep.csv").read_bytes() == (tmp_path / "c" / "sweep.csv").read_bytes()


def test_console_run_with_a_quantity_option_is_storable_and_python_calls_are_not(tmp_path):
    """The console script (``main()`` with no argv) sets the mode before the arguments are
    parsed (``--speed`` is read by the file parser, which imports equinox); ``main(argv)``
    from Python leaves the process's mode alone."""
    out = tmp_path / "run.csv"
    code = ("import sys\nfrom wheelrail.cli import main\n"
            f"sys.argv = ['wheelrail', 'simulate', 'wheelset_free', '--speed', '20', '--t-end', "
            f"'0.2', '--out', {str(out)!r}]\nrc = main()\n"
            "import equinox._errors as e\nprint(rc, e.EQX_ON_ERROR)")
    assert _python(code, WHEELRAIL_CACHE_DIR="off").splitlines()[-1] == "0 nan"
    assert out.exists()
    code = ("from wheelrail.cli import main\n"
            f"rc = main(['simulate', 'wheelset_free', '--speed', '20', '--t-end', '0.2', "
            f"'--out', {str(out)!r}])\nimport equinox._errors as e\nprint(rc, e.EQX_ON_ERROR)")
    assert _python(code, WHEELRAIL_CACHE_DIR="off").splitlines()[-1] == "0 raise"
