"""The package as a user gets it: a wheel of the working tree, installed into a fresh virtual
environment outside the source tree, runs ``wheelrail paper`` and ``wheelrail stability
loco_2te116_worn`` with its bundled data (package data read through ``importlib.resources``).

Why this shape:

* **Offline.** Tests must not need the network (CI's network is for installing). The wheel is
  built with ``pip wheel --no-deps --no-build-isolation --no-index``, i.e. by the setuptools
  installed with the ``[test]`` extra, and installed with ``--no-deps --no-index``.
* **A copy of the tree.** setuptools builds in the source folder and keeps a ``build/`` folder
  whose stale files (modules moved away since) would end up in the next wheel; building from a
  fresh copy of ``pyproject.toml``, ``README.md`` and ``src/`` tests exactly the working tree
  and writes nothing into it.
* **A fresh venv that borrows the dependencies.** The new environment gets no copy of JAX and
  co. (no network, and it would take minutes): one ``.pth`` line puts the test interpreter's
  site-packages after its own. A path added by a ``.pth`` line is not itself scanned for
  ``.pth`` files, so the editable install's hook (which puts ``src/`` on the path) stays off;
  ``--system-site-packages`` would not do, the system Python has no JAX. The commands then run
  from a temporary folder with ``PYTHONPATH`` unset, and the test checks that ``wheelrail`` is
  imported from the new environment, not from the source tree.
"""

from __future__ import annotations

import json
import os
import shutil
import site
import subprocess
import sys
import sysconfig
import tomllib
import zipfile
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

import pytest
from packaging.requirements import Requirement
from packaging.utils import canonicalize_name

ROOT = Path(__file__).resolve().parent.parent
SRC = ROOT / "src" / "wheelrail"
FIGURES = ["fig4_lateral.png", "fig5_yaw.png", "fig6_spin_10ms.png", "fig6_spin_20ms.png",
           "fig6_spin_30ms.png", "fig7_normal_loads.png", "fig8_sliding_speed.png",
           "overview_30ms.png"]


def _run(cmd, cwd, timeout=600):
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}
    env.update(MPLBACKEND="Agg", PIP_NO_INPUT="1", PIP_DISABLE_PIP_VERSION_CHECK="1")
    # the suite's persistent compilation cache (tests/conftest.py): compiled programs do not
    # depend on where the package is installed, so a warm cache saves the compile time
    cache = os.environ.get("WHEELRAIL_TEST_JAX_CACHE", str(ROOT / ".pytest_cache" / "jax"))
    if cache:
        env.update(JAX_COMPILATION_CACHE_DIR=cache, JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS="0.2",
                   JAX_PERSISTENT_CACHE_MIN_ENTRY_SIZE_BYTES="0")
    out = subprocess.run([str(c) for c in cmd], cwd=cwd, env=env, capture_output=True,
                         text=True, timeout=timeout)
    assert out.returncode == 0, f"{cmd} exited {out.returncode}\n{out.stdout}\n{out.stderr}"
    return out.stdout


@pytest.fixture(scope="module")
def wheel(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("wheel")
    tree = tmp / "tree"
    tree.mkdir()
    for name in ("pyproject.toml", "README.md"):
        shutil.copy2(ROOT / name, tree / name)
    shutil.copytree(ROOT / "src", tree / "src",
                    ignore=shutil.ignore_patterns("__pycache__", "*.pyc", "*.egg-info"))
    _run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "--no-index",
          "-q", "-w", tmp / "dist", tree], cwd=tmp)
    (whl,) = (tmp / "dist").glob("wheelrail-*.whl")
    return whl


@pytest.fixture(scope="module")
def venv(wheel, tmp_path_factory):
    env_dir = tmp_path_factory.mktemp("venv") / "env"
    _run([sys.executable, "-m", "venv", env_dir], cwd=env_dir.parent)
    py = env_dir / "bin" / "python"
    purelib = Path(_run([py, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                        cwd=env_dir).strip())
    deps = dict.fromkeys([*site.getsitepackages(), sysconfig.get_paths()["purelib"],
                          sysconfig.get_paths()["platlib"]])
    (purelib / "zz_test_dependencies.pth").write_text("".join(f"{d}\n" for d in deps))
    _run([py, "-m", "pip", "install", "--no-deps", "--no-index", "-q", wheel], cwd=env_dir)
    return env_dir


def test_wheel_holds_every_module_and_data_file(wheel):
    names = set(zipfile.ZipFile(wheel).namelist())
    expected = {"wheelrail/" + p.relative_to(SRC).as_posix() for p in SRC.rglob("*")
                if p.is_file() and "__pycache__" not in p.parts and p.suffix != ".pyc"}
    assert expected - names == set()
    data = {n for n in names if n.startswith("wheelrail/data/")}
    for must in ("vehicles/loco_2te116_worn.toml", "sweeps/loco_worn_speed.toml",
                 "validation/profiles/MBench_S1002_v3.prw", "validation/en15302/LICENSE-B_ECC.txt",
                 "reference_curves/polach_dry.csv", "track/README.md"):
        assert "wheelrail/data/" + must in data
    assert not [n for n in names if "__pycache__" in n or n.endswith(".pyc")]


def test_constraints_pin_versions_inside_the_ranges():
    """constraints.txt (the versions tested) must satisfy pyproject.toml's ranges, extras too,
    and pin every requirement, so that CI tests what the ranges promise."""
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    reqs = [Requirement(r) for r in project["dependencies"]]
    reqs += [Requirement(r) for extra in project["optional-dependencies"].values() for r in extra]
    pins = {}
    for line in (ROOT / "constraints.txt").read_text().splitlines():
        line = line.split("#")[0].strip()
        if line:
            name, _, ver = line.partition("==")
            assert ver, f"constraints.txt: {line!r} is not an exact pin"
            pins[canonicalize_name(name)] = ver
    for r in reqs:
        assert not any(s.operator == "==" for s in r.specifier), f"{r}: a range, not a pin"
        assert canonicalize_name(r.name) in pins, f"{r.name} is not in constraints.txt"
        assert r.specifier.contains(pins[canonicalize_name(r.name)]), \
            f"{r.name}=={pins[canonicalize_name(r.name)]} (constraints.txt) is outside {r}"
        try:
            installed = version(r.name)
        except PackageNotFoundError:
            continue  # an extra that is not installed here
        assert installed == pins[canonicalize_name(r.name)], \
            f"{r.name} {installed} installed, constraints.txt pins {pins[canonicalize_name(r.name)]}"


@pytest.mark.slow
def test_installed_wheel_runs_paper_and_stability_outside_the_tree(venv, tmp_path):
    bin_ = venv / "bin"
    where = json.loads(_run([bin_ / "python", "-c",
                             "import json, sys, importlib.resources as r, wheelrail; "
                             "print(json.dumps({'file': wheelrail.__file__, 'path': sys.path, "
                             "'data': str(r.files('wheelrail') / 'data')}))"], cwd=tmp_path))
    assert Path(where["file"]).resolve().is_relative_to(venv.resolve())
    assert Path(where["data"]).resolve().is_relative_to(venv.resolve())
    assert not [p for p in where["path"] if p and Path(p).resolve().is_relative_to(ROOT / "src")]

    out = tmp_path / "paper_out"
    text = _run([bin_ / "wheelrail", "paper", "--out", out, "--t-end", "3", "--quiet"],
                cwd=tmp_path)
    assert "linear critical speed" in text
    summary = json.loads((out / "summary.json").read_text())
    assert sorted(summary["runs"], key=float) == ["10", "20", "30"]
    assert summary["settings"]["t_end_s"] == 3.0
    for fig in FIGURES:
        assert (out / fig).stat().st_size > 1000, fig

    text = _run([bin_ / "wheelrail", "stability", "loco_2te116_worn"], cwd=tmp_path)
    assert "linear critical speed 31.8" in text
