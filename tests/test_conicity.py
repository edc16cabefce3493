"""Equivalent conicity (EN 15302 Annex B and C) against cones, closed forms and the Annex E
reference cases E1-E4 (with the Annex F tolerances and envelopes)."""

import math
import re
from pathlib import Path

import numpy as np
import pytest
from scipy.special import ellipk

import wheelrail  # noqa: F401  (turns on x64)
from wheelrail.profiles import conicity as con
from wheelrail.io.delta_r import ConicityInputError, format_csv, read_delta_r_csv
from wheelrail.profiles.conicity import (
    conicity_table,
    equivalent_conicity_annex_b,
    equivalent_conicity_annex_c,
)

R0 = 0.46  # wheel diameter 920 mm (Annex E)
DATA = Path(__file__).resolve().parents[1] / "src" / "wheelrail" / "data" / "validation" / "en15302"
CASES = ["E1", "E2", "E3", "E4"]
AMPS_MM = np.round(np.arange(1.0, 6.0 + 1e-9, 0.5), 1)

def needs_data(fn):
    """Kept as a marker of the tests that read the EN 15302 files (shipped, never skipped)."""
    return fn


def cone(gamma, half_width=8e-3, n=161):
    y = np.linspace(-half_width, half_width, n)
    return y, 2.0 * gamma * y


def load_case(case):
    y, dr = read_delta_r_csv(DATA / f"{case}_delta_r.csv")
    ref = np.loadtxt(DATA / f"{case}_reference_conicity.csv", delimiter=",", skiprows=1)
    return y, dr, ref


def rows_between(ref, lo_mm, hi_mm):
    return ref[(ref[:, 0] >= lo_mm - 1e-9) & (ref[:, 0] <= hi_mm + 1e-9)]


_cache: dict = {}


def case_results(case):
    """(rows 1.0-6.0 mm, Annex B, Annex C) for a case, computed once per session."""
    if case not in _cache:
        y, dr, ref = load_case(case)
        rows = rows_between(ref, 1.0, 6.0)
        amps = rows[:, 0] * 1e-3
        _cache[case] = (
            rows,
            equivalent_conicity_annex_b(y, dr, R0, amps),
            equivalent_conicity_annex_c(y, dr, amps),
        )
    return _cache[case]


# ---------------------------------------------------------------------------- (a) pure cone


@pytest.mark.parametrize("gamma", [0.02, 0.15, 0.4])
def test_cone_annex_b_returns_gamma(gamma):
    y, dr = cone(gamma)
    amps = np.arange(1, 7) * 1e-3
    np.testing.assert_allclose(equivalent_conicity_annex_b(y, dr, R0, amps), gamma, rtol=1e-6)


@pytest.mark.parametrize("gamma", [0.02, 0.15, 0.4])
def test_cone_annex_c_returns_gamma(gamma):
    y, dr = cone(gamma)
    amps = np.arange(1, 7) * 1e-3
    np.testing.assert_allclose(equivalent_conicity_annex_c(y, dr, amps), gamma, rtol=1e-12)


def test_cone_with_reversed_sign_convention():
    """Δr tabulated decreasing with y (opposite orientation) gives the same conicity."""
    y, dr = cone(0.2)
    amps = np.array([1e-3, 4e-3])
    np.testing.assert_allclose(equivalent_conicity_annex_b(y, -dr, R0, amps), 0.2, rtol=1e-6)
    np.testing.assert_allclose(equivalent_conicity_annex_c(y, -dr, amps), 0.2, rtol=1e-12)


def test_asymmetric_cones_use_the_full_wave():
    """Cone offset from the centre, and different cones left/right: closed-form wavelengths."""
    y = np.linspace(-8e-3, 8e-3, 161)
    amps = np.arange(1, 7) * 1e-3
    off = equivalent_conicity_annex_b(y, 2 * 0.2 * (y - 0.5e-3), R0, amps)
    np.testing.assert_allclose(off, 0.2, rtol=1e-6)
    g1, g2 = 0.1, 0.4  # y > 0 and y < 0: half waves of pi/omega each
    dr = np.where(y > 0, 2 * g1 * y, 2 * g2 * y)
    expected = 4.0 / (1 / math.sqrt(g1) + 1 / math.sqrt(g2)) ** 2
    np.testing.assert_allclose(equivalent_conicity_annex_b(y, dr, R0, amps), expected, rtol=1e-6)


def test_cubic_delta_r_matches_duffing_closed_form():
    """Δr = 2γy + 2δy³: Annex B against the Duffing period 4K(m)/ω; Annex C against the
    first-harmonic gain γ + 3δŷ²/4."""
    gamma, delta, e = 0.1, 4000.0, 0.75
    y = np.linspace(-8e-3, 8e-3, 3201)
    dr = 2 * gamma * y + 2 * delta * y**3
    amps = np.array([1e-3, 3e-3, 6e-3])
    k = 1.0 / (2 * R0 * e)
    a, b = 2 * k * gamma, 2 * k * delta
    omega = np.sqrt(a + b * amps**2)
    m = b * amps**2 / (2 * (a + b * amps**2))
    lam = 4 * ellipk(m) / omega
    expected_b = (2 * np.pi / lam) ** 2 * R0 * e
    got_b = equivalent_conicity_annex_b(y, dr, R0, amps, e=e)
    np.testing.assert_allclose(got_b, expected_b, rtol=2e-5)
    np.testing.assert_allclose(
        equivalent_conicity_annex_c(y, dr, amps), gamma + 0.75 * delta * amps**2, rtol=2e-5
    )


def test_flat_delta_r_gives_zero_and_bad_inputs_refused():
    y = np.linspace(-5e-3, 5e-3, 11)
    assert equivalent_conicity_annex_b(y, np.zeros_like(y), R0, [2e-3])[0] == 0.0
    assert equivalent_conicity_annex_c(y, np.zeros_like(y), [2e-3])[0] == 0.0
    ycone, dr = cone(0.2)
    with pytest.raises(ValueError, match="outside the Δr table"):
        equivalent_conicity_annex_b(ycone, dr, R0, [9e-3])
    with pytest.raises(ValueError, match="outside the Δr table"):
        equivalent_conicity_annex_c(ycone, dr, [9e-3])
    with pytest.raises(ValueError, match="> 0"):
        equivalent_conicity_annex_b(ycone, dr, R0, [0.0])
    with pytest.raises(ValueError, match="increasing"):
        equivalent_conicity_annex_b(ycone[::-1], dr[::-1], R0, [1e-3])


# ------------------------------------------------------------------- (b) E1-E4, Annex B


@needs_data
@pytest.mark.parametrize("case", CASES)
def test_annex_b_reference_cases(case):
    """Annex B inside ref ± min(0.05; 0.5·tanγe) at every amplitude 1.0-6.0 mm, and within
    0.005 of the reference (the README's third-decimal claim; observed worst ≈ 0.0007 since
    the references are rounded to 0.001)."""
    rows, b, _ = case_results(case)
    assert rows.shape[0] == 51
    ref, upper, lower = rows[:, 1], rows[:, 2], rows[:, 3]
    bad = [(a, v, lo, hi) for a, v, lo, hi in zip(rows[:, 0], b, lower, upper) if not lo <= v <= hi]
    assert not bad, f"{case}: outside the tolerance band (ŷ mm, value, lo, hi): {bad}"
    worst = float(np.max(np.abs(b - ref)))
    assert worst <= 0.005, f"{case}: worst |B - ref| = {worst:.4f}"
    assert worst <= 0.001  # what is actually achieved: agreement to the rounding of the refs


@needs_data
@pytest.mark.parametrize("case", CASES)
def test_annex_b_up_to_table_edge(case):
    """Beyond the asked range, 6.1 mm up to the end of the Δr table (6.8 mm; E4 to 7.1 mm)."""
    y, dr, ref = load_case(case)
    rows = rows_between(ref, 6.1, y[-1] * 1e3)
    b = equivalent_conicity_annex_b(y, dr, R0, rows[:, 0] * 1e-3)
    assert np.all((b >= rows[:, 3]) & (b <= rows[:, 2]))
    assert np.max(np.abs(b - rows[:, 1])) <= 0.001


@needs_data
def test_quarter_wave_shortcut_equals_full_wave(monkeypatch):
    """The symmetric (×4 quarter wave) path and the general two-maxima path agree."""
    y, dr, _ = load_case("E3")
    amps = np.array([1.5e-3, 2.7e-3, 5.0e-3])
    quarter = equivalent_conicity_annex_b(y, dr, R0, amps)
    monkeypatch.setattr(con, "_is_odd", lambda *_: False)
    full = equivalent_conicity_annex_b(y, dr, R0, amps)
    np.testing.assert_allclose(full, quarter, rtol=1e-7)


# ------------------------------------------------------------- (c) independence of e, r0


@needs_data
@pytest.mark.parametrize("case", CASES)
def test_annex_b_independent_of_e_and_r0(case):
    y, dr, _ = load_case(case)
    amps = np.array([1.0, 2.0, 3.0, 4.5, 6.0]) * 1e-3
    b07 = equivalent_conicity_annex_b(y, dr, R0, amps, e=0.7)
    b08 = equivalent_conicity_annex_b(y, dr, R0, amps, e=0.8)
    np.testing.assert_allclose(b07, b08, rtol=1e-7, atol=1e-12)
    b_r = equivalent_conicity_annex_b(y, dr, 0.3, amps, e=0.75)
    np.testing.assert_allclose(b_r, b07, rtol=1e-7, atol=1e-12)


# ------------------------------------------------------------------ (d) Annex C on E1-E4


@needs_data
@pytest.mark.parametrize("case", CASES)
def test_annex_c_within_annex_f_envelopes(case):
    """Annex C is finite and inside the Annex F envelopes (annexF_lower..annexF_upper) at
    every amplitude 1.0-6.0 mm of all four cases."""
    rows, _, c = case_results(case)
    assert np.all(np.isfinite(c))
    bad = [
        (a, v, lo, hi)
        for a, v, lo, hi in zip(rows[:, 0], c, rows[:, 5], rows[:, 4])
        if not lo <= v <= hi
    ]
    assert not bad, f"{case}: Annex C outside the Annex F envelope: {bad}"


@needs_data
def test_annex_c_versus_annex_b():
    """Where Δr is smooth (E1) and away from jumps, C and B agree to 0.004.  Just past a jump
    of Δr the sinusoidal weighting, which concentrates at |y| ≈ ŷ, makes C overshoot: it leaves
    the reference tolerance band at E2 3.0 mm, E3 2.6-2.8 mm and E4 1.8-2.1 mm (it stays
    inside the wider Annex F envelopes, checked above)."""
    rows, b, c = case_results("E1")
    assert np.max(np.abs(c - b)) <= 0.004
    for case in CASES:
        rows, b, c = case_results(case)
        assert np.all(c >= b - 1e-3), case  # C never falls below B on these profiles
    expected_out = {"E1": [], "E2": [3.0], "E3": [2.6, 2.7, 2.8], "E4": [1.8, 1.9, 2.0, 2.1]}
    for case, amps in expected_out.items():
        rows, b, c = case_results(case)
        out = rows[(c < rows[:, 3]) | (c > rows[:, 2]), 0]
        assert out.tolist() == amps, case
        if amps:  # amps[0]: first amplitude that reaches the jump of Δr
            before = rows[:, 0] < amps[0] - 1e-9
            assert np.max(np.abs(c - b)[before]) <= 1e-4, case  # linear part: identical
            later = rows[:, 0] >= amps[0] + 1.0 - 1e-9
            assert np.max(np.abs(c - b)[later]) <= 0.02, case  # 1 mm past the jump: close again


# ----------------------------------------------------------- table, CSV output, CSV reader


def test_conicity_table_and_format_csv():
    y, dr = cone(0.15)
    amps = [1e-3, 2.5e-3, 6e-3]
    for method in ("B", "c"):
        rows = conicity_table(y, dr, R0, amps, method=method)
        assert [a for a, _ in rows] == amps
        assert all(abs(v - 0.15) < 1e-6 for _, v in rows)
        text = format_csv(rows)
        assert text == "amplitude_mm,tan_gamma_e\n1.0,0.1500\n2.5,0.1500\n6.0,0.1500\n"
    with pytest.raises(ValueError, match="unknown method"):
        conicity_table(y, dr, R0, amps, method="D")


def test_read_delta_r_csv_converts_mm(tmp_path):
    p = tmp_path / "ok.csv"
    body = "\n".join(f"{v:.1f},{0.1 * v:.5f},x" for v in np.arange(-3, 3.01, 0.5))
    p.write_text("y_mm, delta_r_mm,comment\n" + body + "\n\n")
    y, dr = read_delta_r_csv(p)
    assert y.size == 13
    np.testing.assert_allclose(y[[0, -1]], [-3e-3, 3e-3])
    np.testing.assert_allclose(dr, 0.1 * y, atol=1e-12)


@needs_data
def test_read_reference_file_in_metres():
    y, dr = read_delta_r_csv(DATA / "E1_delta_r.csv")
    assert y.size == 137 and y[0] == pytest.approx(-6.8e-3) and dr[-1] == pytest.approx(10.954e-3)


GOOD = ["-2.0,-0.1", "-1.0,-0.05", "0.0,0.0", "1.0,0.05", "2.0,0.1"]


@pytest.mark.parametrize(
    "text, line, fragment",
    [  # the shared CSV layout and messages of wheelrail.io.fields.read_csv_table
        ("y_mm,dr\n" + "\n".join(GOOD), 1, "missing column 'delta_r_mm'"),
        ("", None, "empty file: no header row"),
        ("-2.0,-0.1\n" + "\n".join(GOOD), 1, "missing header row"),
        ("y_mm,delta_r_mm\n" + "\n".join(GOOD[:2] + ["0.0,abc"] + GOOD[3:]), 4,
         "column 'delta_r_mm': 'abc' is not a plain number"),
        ("y_mm,delta_r_mm\n" + "\n".join(GOOD[:3] + ["1.0,nan"] + GOOD[4:]), 5, "NaN"),
        ("y_mm,delta_r_mm\n" + "\n".join(GOOD[:3] + ["NaN,0.05"] + GOOD[4:]), 5,
         "column 'y_mm': NaN"),
        ("y_mm,delta_r_mm\n" + "\n".join(GOOD[:3] + ["1.0,inf"] + GOOD[4:]), 5, "infinite"),
        ("y_mm,delta_r_mm\n" + "\n".join(GOOD[:3] + ["1.0"] + GOOD[4:]), 5, "1 field(s)"),
        ("y_mm,delta_r_mm\n" + "\n".join([GOOD[1], GOOD[0]] + GOOD[2:]), 3, "not increasing"),
        ("y_mm,delta_r_mm\n" + "\n".join(GOOD[:3] + [GOOD[2]] + GOOD[3:]), 5, "duplicated"),
        ("y_mm,delta_r_mm\n" + "\n".join(GOOD[:4]), 5, "at least 5"),
    ],
)
def test_read_delta_r_csv_errors(tmp_path, text, line, fragment):
    p = tmp_path / "bad_dr.csv"
    p.write_text(text + ("\n" if text else ""))
    with pytest.raises(ConicityInputError) as info:
        read_delta_r_csv(p)
    msg = str(info.value)
    assert "\n" not in msg
    assert msg.startswith(f"{p}: ") and fragment in msg, msg
    if line is not None:
        assert re.search(rf"\bline {line}\b", msg), msg
    assert isinstance(info.value, ValueError)


def test_read_delta_r_csv_missing_file(tmp_path):
    with pytest.raises(ConicityInputError, match="nope.csv"):
        read_delta_r_csv(tmp_path / "nope.csv")
