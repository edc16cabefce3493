"""`wheelrail conicity` and `wheelrail profiles` on the command line: the EN 15302 reference
case from a Δr file, the Manchester S1002/UIC60 pair, an amplitude without kinematic
oscillation (nan and a note, not a traceback), and bad input (one line, exit 2)."""

import csv
import io
from pathlib import Path

import numpy as np
import pytest

from wheelrail import cli

SHARED = Path(__file__).resolve().parents[1] / "src" / "wheelrail" / "data" / "validation"


def need(path):
    """The validation file (shipped in the package data, so a fresh clone has it)."""
    assert path.is_file(), f"validation file missing: {path}"
    return path


def rows(text):
    lines = text[text.index("amplitude_mm,tan_gamma_e"):].splitlines()
    lines = [lines[0]] + [ln for ln in lines[1:] if ln[:1].isdigit()]
    return {float(r["amplitude_mm"]): float(r["tan_gamma_e"])
            for r in csv.DictReader(io.StringIO("\n".join(lines)))}


def test_conicity_from_delta_r_file_within_tolerance(capsys):
    dr = need(SHARED / "en15302" / "E1_delta_r.csv")
    assert cli.main(["conicity", "--delta-r", str(dr), "--r0", "0.46"]) == 0
    got = rows(capsys.readouterr().out)
    ref = {}
    with open(SHARED / "en15302" / "E1_reference_conicity.csv") as fh:
        for r in csv.DictReader(fh):
            ref[round(float(r["amplitude_mm"]), 1)] = (float(r["ref_lower_tol"]),
                                                       float(r["ref_upper_tol"]))
    assert sorted(got) == [1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0, 4.5, 5.0, 5.5, 6.0]
    for a, g in got.items():
        lo, hi = ref[a]
        assert lo <= g <= hi, (a, g)


def test_profiles_manchester_pair(capsys, tmp_path):
    w = need(SHARED / "profiles" / "MBench_S1002_v3.prw")
    r = SHARED / "profiles" / "MBench_UIC60_v3.prr"
    png = tmp_path / "pair.png"
    assert cli.main(["profiles", str(w), str(r), "--r0", "0.46", "--plot", str(png)]) == 0
    out = capsys.readouterr().out
    assert "flange contact (two-point) from a shift of 6.60 mm" in out
    assert rows(out)[3.0] == pytest.approx(0.180, abs=0.002)
    assert png.stat().st_size > 1000


def test_amplitude_without_oscillation_is_nan_with_a_note(capsys):
    """The measured heavy-haul wheel on R65 1:20 at 1520 mm with taping lines at ±785 mm
    has Δr < 0 at small shifts (the wheelset is pushed outwards): tan γe is undefined there."""
    w = need(SHARED / "profiles" / "worn_high_mileage.prw")
    rc = cli.main(["profiles", str(w), "r65", "--gauge", "1.52", "--cant", "0.05", "--r0",
                   "0.525", "--taping-half", "0.785"])
    assert rc == 0
    cap = capsys.readouterr()
    got = rows(cap.out)
    assert np.isnan(got[1.0]) and np.isfinite(got[6.0])
    assert "Traceback" not in cap.err
    notes = [ln for ln in cap.err.splitlines() if ln]
    assert notes and all(ln.startswith("wheelrail: note: amplitude") for ln in notes)


@pytest.mark.parametrize("argv, fragment", [
    (["conicity", "--delta-r", "no_such_file.csv"], "no_such_file.csv: cannot read"),
    (["conicity"], "give --delta-r"),
    (["profiles", "no_such_wheel", "r65"], "no_such_wheel"),
])
def test_bad_input_is_one_line(capsys, argv, fragment):
    try:
        rc = cli.main(argv)
    except SystemExit as exc:
        rc = exc.code
    assert rc == 2
    err = capsys.readouterr().err.strip()
    assert fragment in err and "\n" not in err and "Traceback" not in err
