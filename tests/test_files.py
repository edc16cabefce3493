"""Output files: written all or nothing, with the permissions of a plain ``open()`` (0666 less
the umask), so that colleagues on a shared machine can read the results."""

from __future__ import annotations

import contextlib
import os
import stat

import numpy as np
import pytest

from wheelrail.io import atomic_write
from wheelrail.io.results import write_csv


@contextlib.contextmanager
def umask(mask):
    old = os.umask(mask)
    try:
        yield
    finally:
        os.umask(old)


def _mode(path):
    return stat.S_IMODE(path.stat().st_mode)


@pytest.mark.parametrize("mask, expected", [(0o022, 0o644), (0o077, 0o600), (0o002, 0o664)])
def test_atomic_write_honours_the_umask(tmp_path, mask, expected):
    with umask(mask):
        atomic_write(tmp_path / "a.txt", lambda fh: fh.write("text\n"))
        atomic_write(tmp_path / "b.bin", lambda fh: fh.write(b"\x00\x01"), mode="wb")
        with open(tmp_path / "plain.txt", "w") as fh:  # what a plain open() gives
            fh.write("x")
    assert (tmp_path / "a.txt").read_text() == "text\n"
    assert (tmp_path / "b.bin").read_bytes() == b"\x00\x01"
    assert _mode(tmp_path / "a.txt") == _mode(tmp_path / "b.bin") == expected
    assert _mode(tmp_path / "plain.txt") == expected


@pytest.mark.parametrize("mask, expected", [(0o022, 0o644), (0o077, 0o600)])
def test_results_csv_honours_the_umask(tmp_path, mask, expected):
    path = tmp_path / "out" / "run.csv"  # the folder is created too
    with umask(mask):
        write_csv(path, {"t": np.array([0.0, 0.5]), "ws1.y": np.array([1e-3, -2e-3])})
    assert path.read_text().splitlines() == ["t,ws1.y", "0,0.001", "0.5,-0.002"]
    assert _mode(path) == expected


def test_failed_write_leaves_nothing_behind(tmp_path):
    def broken(fh):
        fh.write("half of it")
        raise RuntimeError("disk on fire")

    with pytest.raises(RuntimeError, match="disk on fire"):
        atomic_write(tmp_path / "new.csv", broken)
    assert list(tmp_path.iterdir()) == []  # no target, no temporary file

    old = tmp_path / "old.csv"
    old.write_text("previous results\n")
    with pytest.raises(RuntimeError):
        atomic_write(old, broken)
    assert old.read_text() == "previous results\n"  # the old file is untouched
    assert [p.name for p in tmp_path.iterdir()] == ["old.csv"]


def test_interrupted_csv_leaves_nothing_behind(tmp_path):
    """A column that cannot be converted fails before anything is written; a KeyboardInterrupt
    during the write also removes the temporary file."""
    with pytest.raises((TypeError, ValueError)):
        write_csv(tmp_path / "run.csv", {"t": np.array([0.0, 1.0]), "bad": np.array(["a", "b"])})
    assert list(tmp_path.iterdir()) == []

    def interrupted(fh):
        fh.write("t\n0\n")
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        atomic_write(tmp_path / "run.csv", interrupted)
    assert list(tmp_path.iterdir()) == []


# ------------------------------------------------ the files of one job: all or nothing

def test_job_files_are_written_all_or_nothing(tmp_path):
    """atomic_write_all: a writer failing on the third file (or Ctrl-C there) leaves none of
    the new files and no temporary file, and the existing files as they were; a target that
    is a folder is refused before anything is written; umask honoured as for single files."""
    from wheelrail._util.files import atomic_write_all

    (tmp_path / "b.json").write_text("old")

    def boom(fh):
        fh.write(b"partial")
        raise OSError(28, "No space left on device")

    def interrupted(fh):
        raise KeyboardInterrupt

    for failing, exc in ((boom, OSError), (interrupted, KeyboardInterrupt)):
        entries = [(tmp_path / "a.csv", lambda fh: fh.write("a"), "w"),
                   (tmp_path / "b.json", lambda fh: fh.write("new"), "w"),
                   (tmp_path / "c.png", failing, "wb")]
        with pytest.raises(exc):
            atomic_write_all(entries)
        assert sorted(p.name for p in tmp_path.iterdir()) == ["b.json"]
        assert (tmp_path / "b.json").read_text() == "old"
    (tmp_path / "d.png").mkdir()
    with pytest.raises(IsADirectoryError):
        atomic_write_all([(tmp_path / "a.csv", lambda fh: fh.write("a"), "w"),
                          (tmp_path / "d.png", lambda fh: fh.write(b"x"), "wb")])
    assert sorted(p.name for p in tmp_path.iterdir()) == ["b.json", "d.png"]
    with umask(0o027):
        atomic_write_all([(tmp_path / "a.csv", lambda fh: fh.write("a"), "w"),
                          (tmp_path / "sub" / "e.bin", lambda fh: fh.write(b"e"), "wb")])
    assert (tmp_path / "a.csv").read_text() == "a" and (tmp_path / "sub" / "e.bin").read_bytes() == b"e"
    assert (tmp_path / "b.json").read_text() == "old"
    assert stat.S_IMODE((tmp_path / "a.csv").stat().st_mode) == 0o640
