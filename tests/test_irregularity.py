"""Lateral track-alignment irregularity: spectra, generation, the Welch estimate, the uniform
C² spline (offset, slope, taper, gradients) and the CSV file with its one-line errors."""

from __future__ import annotations

import math
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import wheelrail  # noqa: F401  (turns on x64)
from wheelrail.io.irregularity_file import (
    load_irregularity,
    read_irregularity_csv,
    write_irregularity,
)
from wheelrail.track.irregularity import (
    DEFAULT_TAPER,
    ERRI_ALIGNMENT,
    FRA_ALIGNMENT,
    SPECTRA,
    Irregularity,
    IrregularityError,
    estimate_psd,
    generate_irregularity,
    generate_samples,
    spectrum_psd,
    spectrum_variance,
)

EXAMPLE = Path(__file__).resolve().parents[1] / "src" / "wheelrail" / "data" / "track" / "alignment_example.csv"
#: octave bands [m] strictly inside the default wavelength range 3-150 m
OCTAVES = [(4.0, 8.0), (8.0, 16.0), (16.0, 32.0), (32.0, 64.0), (64.0, 128.0)]


def band_ratios(spectrum, s, y):
    """Estimated / model band power per octave (sum over the Welch bins in the band)."""
    w, S = estimate_psd(s, y)
    model = spectrum_psd(spectrum, w)
    out = []
    for lo, hi in OCTAVES:
        sel = (w >= 2 * np.pi / hi) & (w < 2 * np.pi / lo)
        assert sel.sum() >= 8
        out.append(float(S[sel].sum() / model[sel].sum()))
    return out


# --------------------------------------------------------------------------------------------
# spectra and generation
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("spectrum, seed", [("FRA4", 7), ("FRA6", 8), ("ERRI-low", 9)])
def test_generated_spectrum_matches_model(spectrum, seed):
    # 20 km at 0.25 m; Welch segments of 4096 m (≈ 8.8 averaged); octave bands 4-128 m
    s, y = generate_samples(spectrum, 20_000.0, seed=seed, ds=0.25)
    ratios = band_ratios(spectrum, s, y)
    print(spectrum, " ".join(f"{r:.3f}" for r in ratios))
    assert all(abs(r - 1.0) <= 0.25 for r in ratios), ratios
    # variance of the sample = ∫ S dΩ over 3-150 m (random phases: exact up to discretisation)
    assert np.var(y) == pytest.approx(spectrum_variance(spectrum), rel=0.03)
    assert abs(np.mean(y)) < 1e-12


def test_seeds_reproducible_and_distinct():
    a = generate_samples("FRA5", 2000.0, seed=11)
    b = generate_samples("FRA5", 2000.0, seed=11)
    c = generate_samples("FRA5", 2000.0, seed=12)
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
    assert not np.array_equal(a[1], c[1])
    assert abs(np.corrcoef(a[1], c[1])[0, 1]) < 0.5
    ia = generate_irregularity("FRA5", 2000.0, 11)
    ib = generate_irregularity("FRA5", 2000.0, 11)
    assert np.array_equal(np.asarray(ia.coef), np.asarray(ib.coef))


def test_psd_formulas_and_constants():
    # FRA: original in cm²/(rad/m) with A in cm²·rad/m; SI = 1e-4 × that
    w = np.array([0.05, 0.3, 1.0, 2.0])
    for c, (A_cm2, wc) in [(1, (3.3634, 0.8245)), (4, (0.3027, 0.8245)), (6, (0.0339, 0.8245))]:
        cm2 = 0.25 * A_cm2 * wc**2 / (w**2 * (w**2 + wc**2))
        np.testing.assert_allclose(spectrum_psd(f"FRA{c}", w), 1e-4 * cm2, rtol=1e-14)
        assert FRA_ALIGNMENT[c][0] == pytest.approx(A_cm2 * 1e-4, rel=1e-12)
    assert ERRI_ALIGNMENT["low"] == (2.119e-7, 0.8246, 0.0206)
    # ORE B176 high, lateral, as tabulated in the GENSYS TRC_IPSD manual in m²/(1/m):
    # 2π·S(Ω) one-sided per rad/m reproduces it to 5 digits
    lam = np.array([314.16, 50.0, 10.0, 5.0])
    gensys = np.array([4.6657e-3, 2.3194e-4, 6.1608e-6, 7.3333e-7])
    np.testing.assert_allclose(2 * np.pi * spectrum_psd("ERRI-high", 2 * np.pi / lam), gensys,
                               rtol=2e-5)
    assert spectrum_psd("erri-LOW", 1.0) == spectrum_psd("ERRI-low", 1.0)


def test_unknown_spectrum_lists_known():
    with pytest.raises(IrregularityError) as exc:
        generate_irregularity("FRA7", 100.0, 1)
    msg = str(exc.value)
    assert "\n" not in msg and "FRA7" in msg
    assert all(name in msg for name in SPECTRA)
    with pytest.raises(IrregularityError, match="Nyquist"):
        generate_samples("FRA4", 100.0, 1, ds=2.0)


def test_estimate_psd_convention_on_a_sine():
    # a sine of amplitude a at Ω0: ∫ S dΩ over the peak = a²/2 (one-sided, per rad/m)
    ds, n = 0.25, 2**16
    s = ds * np.arange(n)
    w0 = 2 * np.pi * 64 / (2**14 * ds)  # on a Welch bin
    y = 3e-3 * np.sin(w0 * s)
    w, S = estimate_psd(s, y)
    dw = w[1] - w[0]
    assert dw == pytest.approx(2 * np.pi / (2**14 * ds))
    assert np.sum(S) * dw == pytest.approx(0.5 * 3e-3**2, rel=1e-6)
    assert w[np.argmax(S)] == pytest.approx(w0)
    with pytest.raises(IrregularityError, match="uniformly spaced"):
        estimate_psd(s**1.01, y)


# --------------------------------------------------------------------------------------------
# the spline: samples, C¹ (C²), taper, gradients
# --------------------------------------------------------------------------------------------


# One compiled program per irregularity and input shape for (offset, slope), which is what
# Irregularity.offset and .slope return ([0] and [1] of offset_and_slope); run eagerly, every
# primitive would compile alone at every new shape.
_offset_and_slope = jax.jit(lambda irr, s: irr.offset_and_slope(s))


def nonuniform_samples(n=400, seed=3):
    rng = np.random.default_rng(seed)
    s = 10.0 + np.cumsum(rng.uniform(0.2, 0.8, size=n))
    y = 4e-3 * np.sin(2 * np.pi * s / 37.0) + 1.5e-3 * np.cos(2 * np.pi * s / 7.3 + 0.4)
    return s, y


def test_file_round_trip_nonuniform(tmp_path):
    s, y = nonuniform_samples()
    for units in ("mm", "m"):
        path = tmp_path / f"track_{units}.csv"
        write_irregularity(path, s, y, units=units, meta={"origin": "test", "seed": 3})
        assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []
        s2, y2, meta = read_irregularity_csv(path)
        assert meta == {"origin": "test", "seed": "3"}
        np.testing.assert_allclose(s2, s, rtol=1e-14, atol=0)
        np.testing.assert_allclose(y2, y, rtol=0, atol=1e-15)
        irr = load_irregularity(path)
        assert irr.source == str(path) and dict(irr.meta)["origin"] == "test"
        err = np.max(np.abs(np.asarray(_offset_and_slope(irr, jnp.asarray(s))[0]) - y))
        assert err < 1e-9, err
        # the internal grid is uniform and not coarser than the smallest sample spacing
        assert irr.ds <= np.min(np.diff(s)) * (1 + 1e-9)
        assert irr.s_range == pytest.approx((s[0], s[-1]))
    # a coarser grid: resampled (exact at the grid nodes only), still close
    coarse = Irregularity.from_samples(s, y, ds=1.0)
    err = np.abs(np.asarray(_offset_and_slope(coarse, jnp.asarray(s))[0]) - y)
    inner = (s > s[0] + 5.0) & (s < s[-1] - 5.0)
    assert np.max(err) < 1e-4 and np.max(err[inner]) < 2e-5


def test_uniform_samples_natural_spline():
    from scipy.interpolate import CubicSpline

    s, y = generate_samples("ERRI-low", 300.0, seed=5, ds=0.5, start=100.0)
    irr = Irregularity.from_samples(s, y)
    assert irr.ds == pytest.approx(0.5) and irr.n == s.size - 1
    x = np.linspace(s[0], s[-1], 3001)
    cs = CubicSpline(s, y, bc_type="natural")
    off, sl = _offset_and_slope(irr, jnp.asarray(x))
    np.testing.assert_allclose(np.asarray(off), cs(x), atol=1e-14)
    np.testing.assert_allclose(np.asarray(sl), cs(x, 1), atol=1e-12)
    gs, gy = irr.grid()
    np.testing.assert_allclose(gs, s, atol=1e-9)
    np.testing.assert_allclose(gy, y, atol=1e-15)


def test_offset_slope_c1_and_taper():
    s, y = nonuniform_samples()
    irr = Irregularity.from_samples(s, y, taper=15.0)
    offset = lambda x: _offset_and_slope(irr, x)[0]  # noqa: E731
    slope = lambda x: _offset_and_slope(irr, x)[1]  # noqa: E731
    a, b = irr.s_range
    lo, hi = irr.support
    assert (lo, hi) == pytest.approx((a - 15.0, b + 15.0))
    # slope is the derivative of offset (central differences) everywhere, taper included
    x = np.concatenate([np.linspace(lo - 5.0, hi + 5.0, 2001), [a, b, lo, hi]])
    h = 1e-5
    fd = (np.asarray(offset(jnp.asarray(x + h))) - np.asarray(offset(jnp.asarray(x - h))))
    fd /= 2 * h
    sl = np.asarray(slope(jnp.asarray(x)))
    assert np.max(np.abs(fd - sl)) < 1e-8
    # continuity of offset and slope across grid nodes and the taper joints
    nodes = np.concatenate([irr.s0 + irr.ds * np.arange(1, irr.n), [a, b, lo, hi]])
    eps = 1e-9
    for f, tol in ((offset, 1e-11), (slope, 1e-8)):
        left = np.asarray(f(jnp.asarray(nodes - eps)))
        right = np.asarray(f(jnp.asarray(nodes + eps)))
        assert np.max(np.abs(left - right)) < tol
    # perfect track beyond the taper, and the taper reaches the end values
    far = jnp.asarray([lo - 1.0, lo - 1e-3, hi + 1e-3, hi + 100.0])
    assert np.all(np.asarray(offset(far)) == 0.0) and np.all(np.asarray(slope(far)) == 0)
    assert float(offset(a)) == pytest.approx(y[0], abs=1e-12)
    assert float(offset(b)) == pytest.approx(y[-1], abs=1e-12)
    # the taper is bounded by a few times the end value / slope scale
    xt = jnp.linspace(lo, a, 200)
    assert float(jnp.max(jnp.abs(offset(xt)))) < 3 * (abs(y[0]) + 15.0 * abs(
        float(slope(a))))


def test_zero_and_scale():
    z = Irregularity.zero()
    x = jnp.linspace(-100.0, 100.0, 11)
    assert np.all(np.asarray(z.offset(x)) == 0.0) and np.all(np.asarray(z.slope(x)) == 0.0)
    irr = generate_irregularity("FRA6", 200.0, 1)
    assert float(irr.with_scale(2.5).offset(80.0)) == pytest.approx(2.5 * float(irr.offset(80.0)))
    assert float(irr.lateral_velocity(80.0, 30.0)) == pytest.approx(30.0 * float(irr.slope(80.0)))
    assert float(irr.scale) == 1.0 and irr.taper == DEFAULT_TAPER


def test_jit_vmap_grad():
    irr = generate_irregularity("ERRI-low", 400.0, 2, ds=0.25)
    x = jnp.linspace(-30.0, 430.0, 257)
    jit_off = jax.jit(lambda r, s: r.offset(s))
    np.testing.assert_allclose(np.asarray(jit_off(irr, x)), np.asarray(irr.offset(x)),
                               rtol=1e-13, atol=1e-18)
    v = jax.vmap(irr.slope)(x)  # eager: equal to the broadcast slope to round-off (1e-18)
    np.testing.assert_allclose(np.asarray(v), np.asarray(irr.slope(x)), rtol=0, atol=1e-18)
    # d/ds offset = slope, and matches finite differences (inside and in the tapers); these
    # two are jitted: one compiled program each, not op by op
    g = jax.jit(jax.vmap(jax.grad(lambda s: irr.offset(s))))(x)
    np.testing.assert_allclose(np.asarray(g), np.asarray(irr.slope(x)), atol=1e-14)
    gs = jax.jit(jax.vmap(jax.grad(lambda s: irr.slope(s))))(x)
    h = 1e-5
    fd = (irr.slope(x + h) - irr.slope(x - h)) / (2 * h)
    assert np.all(np.isfinite(np.asarray(gs)))
    assert float(jnp.max(jnp.abs(gs - fd))) < 1e-7
    # d/dscale of a function of the offset and slope, against finite differences
    def loss(a):
        r = irr.with_scale(a)
        return jnp.sum(r.offset(x) ** 2) + jnp.sum(r.slope(x) ** 3)

    a0 = 1.3
    ga = jax.grad(loss)(a0)
    fda = (loss(a0 + 1e-6) - loss(a0 - 1e-6)) / 2e-6
    assert np.isfinite(float(ga)) and float(ga) == pytest.approx(float(fda), rel=1e-6)
    # gradient with respect to the whole module (coefficients and scale) is finite
    gm = jax.grad(lambda r: jnp.sum(r.offset(x)))(irr)
    assert np.all(np.isfinite(np.asarray(gm.coef))) and np.isfinite(float(gm.scale))


# --------------------------------------------------------------------------------------------
# the file: the example, and one-line errors
# --------------------------------------------------------------------------------------------


def test_example_file():
    s, y, meta = read_irregularity_csv(EXAMPLE)
    assert s.size == 1001 and s[0] == 0.0 and s[-1] == 500.0
    np.testing.assert_allclose(np.diff(s), 0.5)
    assert meta["licence"] == "CC0-1.0" and "FRA5" in meta["origin"]
    _, y_gen = generate_samples("FRA5", 500.0, seed=2024, ds=0.5)
    np.testing.assert_allclose(y, y_gen, atol=1e-9)  # rounded to 1e-6 mm
    irr = load_irregularity(EXAMPLE)
    assert float(irr.offset(-DEFAULT_TAPER - 1.0)) == 0.0


def write(tmp_path, text, name="bad.csv"):
    p = tmp_path / name
    p.write_text(text)
    return p


GOOD_ROWS = "0,0.1\n1,0.2\n2,0.3\n3,0.4\n"


@pytest.mark.parametrize(
    "text, where",
    [
        ("s_m,y_mm\n0,0.1\n1,0.2\n0.5,0.3\n3,0.4\n", ["line 4", "column 's_m'", "increasing"]),
        ("s_m,y_mm\n0,0.1\n1,0.2\n1,0.3\n3,0.4\n", ["line 4", "column 's_m'", "duplicated"]),
        ("s_m,y_mm\n0,0.1\n1,nan\n2,0.3\n3,0.4\n", ["line 3", "column 'y_mm'", "NaN"]),
        ("s_m,y_mm\n0,0.1\n1,inf\n2,0.3\n3,0.4\n", ["line 3", "column 'y_mm'", "infinite"]),
        ("s_m,y_mm\n0,0.1\n1,0.2\n2,0.3\n", ["line 4", "at least 4"]),
        ("# origin: x\ns_km,y_mm\n" + GOOD_ROWS, ["line 2", "column 's_km'", "metres"]),
        ("s_m,y_cm\n" + GOOD_ROWS, ["line 1", "column 'y_cm'", "y_mm or y_m"]),
        ("s,y\n" + GOOD_ROWS, ["line 1", "column 's'"]),
        ("0,0.1\n" + GOOD_ROWS, ["line 1", "is a number"]),
        ("s_m,y_mm,y_m\n0,1,2\n", ["line 1", "column 'y_m'", "twice"]),
        ("s_m\n0\n1\n2\n3\n", ["line 1", "missing column 'y_mm'"]),
        ("s_m,y_mm\n0,0.1\n1,0.2 mm\n2,0.3\n3,0.4\n", ["line 3", "column 'y_mm'", "header"]),
        ("s_m,y_mm\n0,0.1\n1\n2,0.3\n3,0.4\n", ["line 3", "field"]),
        ("s_m,y_mm\n0,0.1\n1,abc\n2,0.3\n3,0.4\n", ["line 3", "column 'y_mm'", "plain number"]),
        ("# a: 1\n# a: 2\ns_m,y_mm\n" + GOOD_ROWS, ["line 2", "twice"]),
        ("# only metadata\n", ["no header"]),
        ("", ["no header"]),
    ],
)
def test_file_errors_one_line(tmp_path, text, where):
    p = write(tmp_path, text)
    with pytest.raises(IrregularityError) as exc:
        load_irregularity(p)
    msg = str(exc.value)
    assert "\n" not in msg
    assert msg.startswith(str(p) + ":"), msg
    for w in where:
        assert w in msg, msg


def test_file_not_found_and_comments(tmp_path):
    with pytest.raises(IrregularityError, match="file not found"):
        load_irregularity(tmp_path / "missing.csv")
    p = write(tmp_path, "# a free comment\n# comment: second\n\ns_m,y_m\n\n" + GOOD_ROWS)
    _, y, meta = read_irregularity_csv(p)
    assert meta == {"comment": "a free comment\nsecond"}
    np.testing.assert_array_equal(y, [0.1, 0.2, 0.3, 0.4])


def test_sample_errors():
    with pytest.raises(IrregularityError, match="at least 4"):
        Irregularity.from_samples([0, 1, 2], [0, 0, 0])
    with pytest.raises(IrregularityError, match="strictly increasing"):
        Irregularity.from_samples([0, 2, 1, 3], [0, 0, 0, 0])
    with pytest.raises(IrregularityError, match="finite"):
        Irregularity.from_samples([0, 1, 2, 3], [0, math.nan, 0, 0])
    with pytest.raises(IrregularityError, match="units"):
        write_irregularity("/tmp/never.csv", [0, 1, 2, 3], [0, 0, 0, 0], units="cm")
