"""The ``wheelrail`` command line in a temporary folder: help texts, one-line errors with exit
status 2 for bad input (and nothing written), status 1 for a failed solve, a real ``simulate``
run with its CSV and PNG, ``stability``, and (slow) ``paper``.

The commands run in-process (``tests/helpers.run_cli``: ``wheelrail.cli.main`` with captured
output), which checks the same exit codes, stderr lines and files without a JAX start-up per
command; the entry point itself (``python -m wheelrail``) runs as a real subprocess in
:func:`test_entry_point_subprocess`. The successful ``simulate`` run is made once per module
and checked by several tests."""

from __future__ import annotations

import csv
import json
import math
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

VEHICLES = Path(__file__).parents[1] / "src" / "wheelrail" / "data" / "vehicles"
LOCO_TEXT = (VEHICLES / "loco_2te116_worn.toml").read_text(encoding="utf-8")
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
ERROR_LINE = re.compile(r"^wheelrail[\w ]*: error: \S")
TIMEOUT = 600


from helpers import run_cli, run_cli_subprocess  # noqa: E402


def assert_one_line_error(proc: subprocess.CompletedProcess, status: int, *fragments: str) -> str:
    """Exit ``status``, stderr exactly one non-empty line containing every fragment, no traceback."""
    err = proc.stderr
    assert proc.returncode == status, (proc.returncode, err, proc.stdout)
    assert "Traceback" not in err, err
    lines = err.splitlines()
    assert len(lines) == 1, f"expected one line on stderr, got {len(lines)}:\n{err}"
    assert lines[0].strip(), repr(err)
    for frag in fragments:
        assert frag in lines[0], f"{frag!r} not in {lines[0]!r}"
    return lines[0]


def loco_variant(tmp_path: Path, edit) -> Path:
    """A copy of the worn locomotive file, changed by ``edit(text) -> text`` (which must change it)."""
    text = edit(LOCO_TEXT)
    assert text != LOCO_TEXT
    path = tmp_path / "loco.toml"
    path.write_text(text, encoding="utf-8")
    return path


def _drop_wheelset_mass(text: str) -> str:
    lines = text.splitlines(keepends=True)
    start = lines.index("[wheelset]\n")
    for i in range(start + 1, len(lines)):
        if lines[i].startswith("["):
            break
        if lines[i].startswith("mass ="):
            return "".join(lines[:i] + lines[i + 1:])
    raise AssertionError("no mass line in [wheelset]")


def _once(old: str, new: str):
    def edit(text: str) -> str:
        assert old in text, old
        return text.replace(old, new, 1)
    return edit


# the first `mass = "3800 kg"` of the file is the one in [wheelset] (bogie: 11500 kg, carbody: 92400 kg)
assert LOCO_TEXT.index('mass = "3800 kg"') > LOCO_TEXT.index("[wheelset]")

BAD_FILES = {
    "missing_key": (_drop_wheelset_mass, "[wheelset] mass"),
    "unknown_key": (_once("[wheelset]\n", '[wheelset]\ncolour = "red"\n'), "[wheelset] colour"),
    "negative_mass": (_once('mass = "3800 kg"', 'mass = "-3800 kg"'), "[wheelset] mass"),
    "nan": (_once("\npsi0 = ", "\npsi0 = nan\n#"), "[creep] psi0"),
    "wrong_unit": (_once('mass = "3800 kg"', 'mass = "3800 mm"'), "[wheelset] mass"),
}


# ---------------------------------------------------------------------------------------- help

@pytest.mark.parametrize("args,status", [(["--help"], 0), (["simulate", "--speed", "x"], 2),
                                         (["stability", "no_such_vehicle"], 2)])
def test_entry_point_subprocess(tmp_path, args, status):
    """``python -m wheelrail`` itself: help on stdout, usage and input errors as one line on
    stderr with status 2, no traceback."""
    proc = run_cli_subprocess(tmp_path, *args)
    assert proc.returncode == status, proc.stderr
    assert "Traceback" not in proc.stderr
    if status == 0:
        assert "usage: wheelrail" in proc.stdout
    else:
        assert len(proc.stderr.splitlines()) == 1 and "error:" in proc.stderr, proc.stderr


@pytest.mark.parametrize("command", [None, "simulate", "stability", "paper", "fit", "turnout",
                                     "critical-speed"])
def test_help(tmp_path, command):
    args = ["--help"] if command is None else [command, "--help"]
    proc = run_cli(tmp_path, *args)
    assert proc.returncode == 0, proc.stderr
    assert "usage: wheelrail" in proc.stdout
    if command is None:
        for sub in ("simulate", "stability", "paper"):
            assert sub in proc.stdout
    else:
        assert f"wheelrail {command}" in proc.stdout
    assert "Traceback" not in proc.stderr


# ----------------------------------------------------------------------------------- bad input

@pytest.mark.parametrize("case", list(BAD_FILES))
def test_simulate_bad_vehicle_file(tmp_path, case):
    edit, field = BAD_FILES[case]
    path = loco_variant(tmp_path, edit)
    proc = run_cli(tmp_path, "simulate", str(path), "--speed", "20", "--t-end", "0.1",
                   "--out", "run.csv", "--plot", "run.png")
    line = assert_one_line_error(proc, 2, field)
    assert ERROR_LINE.match(line), line
    assert not (tmp_path / "run.csv").exists()
    assert not (tmp_path / "run.png").exists()


@pytest.mark.parametrize("args, field", [
    (["--speed", "0"], "--speed"),
    (["--speed", "-5"], "--speed"),
    (["--speed", "nan"], "--speed"),
    (["--speed", "20", "--t-end", "0"], "--t-end"),
    (["--speed", "20", "--init", "nosuch.y=0.001"], "nosuch.y"),
    (["--speed", "20", "--init", "ws1.y=abc"], "ws1.y"),
], ids=["speed0", "speed-5", "speed-nan", "t-end0", "init-unknown", "init-not-number"])
def test_simulate_bad_arguments(tmp_path, args, field):
    if "--t-end" not in args:
        args = [*args, "--t-end", "0.1"]
    proc = run_cli(tmp_path, "simulate", "wheelset_elastic", *args, "--out", "run.csv",
                   "--plot", "run.png")
    line = assert_one_line_error(proc, 2, field)
    assert ERROR_LINE.match(line), line
    assert not (tmp_path / "run.csv").exists()
    assert not (tmp_path / "run.png").exists()


def test_simulate_nonexistent_vehicle_file(tmp_path):
    proc = run_cli(tmp_path, "simulate", "nosuch.toml", "--speed", "20", "--t-end", "0.1",
                   "--out", "run.csv")
    line = assert_one_line_error(proc, 2, "VEHICLE", "nosuch.toml")
    assert ERROR_LINE.match(line), line
    assert not (tmp_path / "run.csv").exists()


def test_simulate_bad_n_save(tmp_path):
    proc = run_cli(tmp_path, "simulate", "wheelset_elastic", "--speed", "20", "--t-end", "0.1",
                   "--n-save", "0", "--out", "run.csv")
    assert not (tmp_path / "run.csv").exists()
    assert_one_line_error(proc, 2, "--n-save")


def test_stability_bad_vehicle_file(tmp_path):
    path = loco_variant(tmp_path, BAD_FILES["negative_mass"][0])
    proc = run_cli(tmp_path, "stability", str(path), "--json")
    assert_one_line_error(proc, 2, "[wheelset] mass")
    assert proc.stdout == ""


def test_paper_bad_vehicle_file(tmp_path):
    path = loco_variant(tmp_path, BAD_FILES["unknown_key"][0])
    proc = run_cli(tmp_path, "paper", "--out", "out", "--vehicle", str(path), "--quiet")
    assert_one_line_error(proc, 2, "[wheelset] colour")
    assert not (tmp_path / "out").exists()


# ------------------------------------------------------------------------------ failed solve

def test_simulate_failed_solve(tmp_path):
    # The CLI does not pass max_steps, so simulate() uses its default of 200 000 steps. A
    # reliable failure with the CLI's own flags: the explicit Tsit5 forced at 0.5 m/s, where
    # creep damping makes the equations stiff (time constants ~m V / (2 f22) ~ 4e-5 s), is
    # stability-limited to steps of that size and needs ~10^6 of them for 20 s, whatever the
    # tolerances. (--rtol 1e-14 --atol 1e-16 at 20 m/s also fails here, but that count of
    # tolerance-limited steps is less certain.)
    proc = run_cli(tmp_path, "simulate", "wheelset_elastic", "--speed", "0.5", "--t-end", "20",
                   "--solver", "tsit5", "--init", "ws1.y=0.001", "--out", "run.csv",
                   "--plot", "run.png")
    assert_one_line_error(proc, 1, "solve failed", "max_steps")
    assert not (tmp_path / "run.csv").exists()
    assert not (tmp_path / "run.png").exists()
    assert not list(tmp_path.glob(".run.*")), "temporary file left behind"


# ---------------------------------------------------------------------------- successful run

@pytest.fixture(scope="module")
def elastic_run(tmp_path_factory):
    """One ``simulate wheelset_elastic`` run at 20 m/s for 0.5 s, shared by the tests below."""
    cwd = tmp_path_factory.mktemp("simulate")
    proc = run_cli(cwd, "simulate", "wheelset_elastic", "--speed", "20", "--t-end", "0.5",
                   "--init", "ws1.y=0.001", "--out", "run.csv", "--plot", "run.png")
    return cwd, proc


def test_simulate_succeeds(elastic_run):
    cwd, proc = elastic_run
    assert proc.returncode == 0, proc.stderr
    assert "Traceback" not in proc.stderr
    assert "run.csv" in proc.stdout
    assert (cwd / "run.csv").is_file()
    assert (cwd / "run.png").is_file()


def test_simulate_csv_header(elastic_run):
    cwd, proc = elastic_run
    assert proc.returncode == 0, proc.stderr
    with open(cwd / "run.csv", newline="") as fh:
        header = next(csv.reader(fh))
    assert header[0] == "t"
    for name in ("ws1.y", "ws1.psi", "ws1.omega", "ws1.w1.N1", "ws1.w2.N2", "ws1.w1.v_slide"):
        assert name in header, name
    assert len(set(header)) == len(header), "duplicate column names"


def test_simulate_csv_content(elastic_run):
    cwd, proc = elastic_run
    assert proc.returncode == 0, proc.stderr
    with open(cwd / "run.csv", newline="") as fh:
        rows = list(csv.reader(fh))
    header, body = rows[0], rows[1:]
    data = np.array(body, dtype=float)
    assert data.shape == (2001, len(header))  # default --n-save 2001
    col = {name: data[:, i] for i, name in enumerate(header)}
    assert np.all(np.isfinite(data))
    assert col["t"][0] == 0.0
    assert col["t"][-1] == pytest.approx(0.5, abs=1e-12)
    assert np.all(np.diff(col["t"]) > 0)
    assert col["ws1.y"][0] == pytest.approx(0.001, rel=1e-9)
    # the same file through numpy's reader (names=True mangles the dots, so check by position)
    arr = np.genfromtxt(cwd / "run.csv", delimiter=",", skip_header=1)
    np.testing.assert_allclose(arr, data)


def test_simulate_png(elastic_run):
    cwd, proc = elastic_run
    assert proc.returncode == 0, proc.stderr
    assert (cwd / "run.png").read_bytes()[:8] == PNG_MAGIC


# -------------------------------------------------------------------------------- stability

def test_stability_json(tmp_path):
    proc = run_cli(tmp_path, "stability", "wheelset_elastic", "--json")
    assert proc.returncode == 0, proc.stderr
    res = json.loads(proc.stdout)
    for key in ("critical_speed_m_s", "hunting_frequency_hz", "found"):
        assert key in res, key
    assert res["found"] is True
    v = res["critical_speed_m_s"]
    assert isinstance(v, float) and math.isfinite(v) and 5.0 < v < 150.0, v
    f = res["hunting_frequency_hz"]
    assert isinstance(f, float) and math.isfinite(f) and f > 0, f


def test_stability_text(tmp_path):
    proc = run_cli(tmp_path, "stability", "wheelset_elastic")
    assert proc.returncode == 0, proc.stderr
    assert "critical speed" in proc.stdout


# ------------------------------------------------------------------------------------ paper

FIGURES = ("fig4_lateral.png", "fig5_yaw.png", "fig7_normal_loads.png", "fig8_sliding_speed.png",
           "fig6_spin_30ms.png")


def check_paper_output(tmp_path: Path, proc: subprocess.CompletedProcess, full: bool) -> None:
    assert proc.returncode == 0, proc.stderr
    assert "Traceback" not in proc.stderr
    out = tmp_path / "out"
    summary = json.loads((out / "summary.json").read_text())
    for key in ("period_s", "wavelength_m", "max_yaw_rad", "paper"):
        assert key in summary, key
    for name in FIGURES:
        assert (out / name).read_bytes()[:8] == PNG_MAGIC, name
    assert "period" in proc.stdout
    assert "0.720" in proc.stdout  # the paper's period beside ours
    if full:
        assert math.isfinite(summary["period_s"])
        assert summary["period_s"] == pytest.approx(0.72, rel=0.10)


@pytest.mark.slow
def test_paper_short(tmp_path):
    proc = run_cli(tmp_path, "paper", "--out", "out", "--t-end", "4", "--quiet")
    check_paper_output(tmp_path, proc, full=False)


@pytest.mark.slow
def test_paper(tmp_path):
    # 15 s: settling time 0.6 * 15 = 9 s leaves enough hunting cycles to measure a period
    proc = run_cli(tmp_path, "paper", "--out", "out", "--t-end", "15", "--quiet")
    check_paper_output(tmp_path, proc, full=True)


# ------------------------------------------------- the command line's compilation cache

def test_cache_dir_resolution(tmp_path):
    from wheelrail.cli._cache import cache_dir

    home = Path.home()
    assert cache_dir({}) == home / ".cache" / "wheelrail" / "jax"
    assert cache_dir({"XDG_CACHE_HOME": str(tmp_path)}) == tmp_path / "wheelrail" / "jax"
    assert cache_dir({"WHEELRAIL_CACHE_DIR": str(tmp_path / "c"),
                      "XDG_CACHE_HOME": "/x"}) == tmp_path / "c"
    for off in ("off", "OFF", "0", ""):
        assert cache_dir({"WHEELRAIL_CACHE_DIR": off}) is None
    # JAX's own setting wins: the command line leaves it alone
    assert cache_dir({"JAX_COMPILATION_CACHE_DIR": "/j", "WHEELRAIL_CACHE_DIR": "/w"}) is None


def test_second_run_loads_compiled_programs_from_the_cache(tmp_path):
    """A command fills its cache; a second run in a new process reads it (no new entries);
    WHEELRAIL_CACHE_DIR=off writes no wheelrail cache under XDG_CACHE_HOME."""
    import os

    env = {k: v for k, v in os.environ.items()
           if not k.startswith("JAX_COMPILATION_CACHE") and k != "WHEELRAIL_CACHE_DIR"}

    def run(**extra):
        proc = subprocess.run([sys.executable, "-m", "wheelrail", "stability", "wheelset_elastic",
                               "--json"], cwd=tmp_path, env={**env, **extra},
                              capture_output=True, text=True, timeout=600)
        assert proc.returncode == 0, proc.stderr[-2000:]
        return json.loads(proc.stdout)

    cache = tmp_path / "cache"
    first = run(WHEELRAIL_CACHE_DIR=str(cache))
    entries = sorted(p.name for p in cache.rglob("*") if p.is_file())
    assert entries, "nothing cached"
    second = run(WHEELRAIL_CACHE_DIR=str(cache))
    assert sorted(p.name for p in cache.rglob("*") if p.is_file()) == entries
    assert second == first
    xdg = tmp_path / "xdg"
    run(WHEELRAIL_CACHE_DIR="off", XDG_CACHE_HOME=str(xdg))
    assert not (xdg / "wheelrail").exists()  # (matplotlib keeps its font list there)
