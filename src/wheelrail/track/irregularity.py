r"""Lateral track-alignment irregularity as a differentiable input of the simulation.

The irregularity is the lateral offset :math:`y_p(s)` [m] of the track centre line (alignment,
both rails together) from its design position, against the distance :math:`s` [m] along the
track, positive to the left (the project's y axis, see :mod:`wheelrail.dynamics.vehicle`).  A wheelset
at distance ``s`` then sees the relative lateral displacement ``y − y_p(s)``, and the rail's
lateral velocity entering the creepages (paper eq. 7, :math:`\dot y_p`) is

.. math::  \dot y_p = \frac{dy_p}{dt} = \frac{dy_p}{ds}\,\frac{ds}{dt} = V\,y_p'(s),

with ``V`` the running speed and ``s = s_0 + ∫V dt``: use :meth:`Irregularity.slope` times
``V`` (or :meth:`Irregularity.lateral_velocity`).

Where things live:

* :class:`Irregularity` — an ``equinox.Module``: B-spline coefficients on a uniform internal
  grid, evaluated in pure JAX (``jit``/``vmap``/``grad`` friendly, also with respect to ``s``
  and to the amplitude multiplier ``scale``); :meth:`Irregularity.zero` is perfect track;
* :func:`check_samples` — the checks every set of samples passes (the CSV file itself,
  ``s_m,y_mm`` or ``s_m,y_m``, is read and written by :mod:`wheelrail.io.irregularity_file`,
  refused with a one-line :class:`IrregularityError`);
* :func:`spectrum_psd`, :func:`generate_samples`, :func:`generate_irregularity` — the FRA
  classes 1–6 and ERRI B176 low/high alignment spectra and random samples of them;
* :func:`estimate_psd` — Welch estimate in the same convention as :func:`spectrum_psd`.

Interpolation
-------------
Samples at any spacing are turned into a uniform cubic B-spline (C², so offset and slope are
continuous, the curvature too).  The grid starts at the first sample and ends at the last;
its spacing is the requested ``ds`` (default: the smallest sample spacing) shortened so that
a whole number of intervals fits.  The coefficients are the *minimum-curvature interpolant*:
they minimise :math:`\int y_p''^2 ds` subject to passing exactly through every sample, which
is the natural cubic spline of the samples when they lie on the grid, and its closest
analogue on the uniform grid otherwise.  When ``ds`` is not larger than the smallest sample
spacing every sample is reproduced to rounding error (~1e-15 m); with a coarser ``ds`` the
natural cubic spline of the samples is resampled at the grid nodes instead (exact at the
nodes only).

Outside the sampled range ``[s_first, s_last]`` the offset goes to zero over ``taper`` metres
(default :data:`DEFAULT_TAPER` = 20 m) by a quintic that matches value, slope and curvature at
the end sample and is zero with zero slope and curvature at ``s_first − taper`` and
``s_last + taper``; beyond, the track is perfect (offset and slope exactly 0).  The whole
curve is therefore C² everywhere; a vehicle started at ``s < s_first − taper`` starts on
perfect track.  The taper lies *outside* the samples, so the samples are never altered.

Spectral conventions (read this before comparing numbers)
----------------------------------------------------------
All PSDs here are **one-sided** and per **rad/m**: :math:`S(\Omega)` in m²/(rad/m) with the
spatial (angular) frequency :math:`\Omega = 2\pi/\lambda` [rad/m], such that the variance is

.. math::  \sigma^2 = \int_0^\infty S(\Omega)\, d\Omega .

Conversions: per cycles/m (:math:`f = 1/\lambda`, what ``scipy.signal.welch`` returns with
``fs = 1/ds``) the one-sided density is :math:`G(f) = 2\pi\, S(\Omega)`; a two-sided density
(over −∞…∞) is half the one-sided one, :math:`S_2(\Omega) = S(\Omega)/2`.  A harmonic
:math:`a\cos(\Omega s + \varphi)` has variance :math:`a^2/2`, so the synthesis below uses
:math:`a_k = \sqrt{2 S(\Omega_k) \Delta\Omega}`.

The literature is not unanimous on whether the FRA and ERRI/ORE formulas are one- or
two-sided.  We read both as one-sided per rad/m, which is how the GENSYS ``TRC_IPSD``
manual tabulates ORE B176 (its m²/(1/m) values are exactly 2π·S(Ω) of the formula below) and
how public FRA implementations convert the FRA table (S[m²/(1/m)] = 2π·S(Ω)).  If a source
treats them as two-sided, its sample variance is twice ours: pass ``scale=sqrt(2)``.

Spectra
-------
**FRA classes 1–6** (US Federal Railroad Administration; A. Hamid and T.-L. Yang,
*Analytical descriptions of track geometry variations*, Transportation Research Record 838,
1981; tabulated in V. K. Garg and R. V. Dukkipati, *Dynamics of Railway Vehicle Systems*,
Academic Press 1984, ch. 2), alignment:

.. math::  S_a(\Omega) = \frac{k\, A_a\, \Omega_c^2}{\Omega^2(\Omega^2 + \Omega_c^2)},\qquad k = 0.25,

with :math:`A_a` in the original in cm²·rad/m (S then in cm²/(rad/m)); here converted to SI
(1 cm² = 1e-4 m²): :data:`FRA_ALIGNMENT`.  The table's stated validity is wavelengths
1.524–304.8 m (5–1000 ft).  The numbers were checked against an independent public
implementation (an ``FRA_irregularities`` Python class: ``Aa = 3.3634e-4 … 0.0339e-4 m²·rad/m,
omega_c = 0.8245``, k = 0.25); the original TRR paper and the book were not accessible here.

**ERRI B176 (ORE B176) low / high** irregularity level (ORE B176, *Bogies with steered or
steering wheelsets*, Report 1, Utrecht 1989; often called the "German" spectrum):

.. math::  S_a(\Omega) = \frac{A_a\, \Omega_c^2}{(\Omega^2 + \Omega_r^2)(\Omega^2 + \Omega_c^2)},

:math:`\Omega_c = 0.8246` rad/m, :math:`\Omega_r = 0.0206` rad/m, :math:`A_a = 2.119\times
10^{-7}` m·rad (low) and :math:`6.125\times10^{-7}` m·rad (high).  Checked against the GENSYS
``TRC_IPSD`` manual (www.gensys.se), whose tabulated ORE B176 *high* lateral PSD
(4.6657e-3, 2.3194e-4, 6.1608e-6, 7.3333e-7 m²/(1/m) at 314.16, 50, 10, 5 m) is reproduced
by the formula with 6.125e-7 to 5 digits (6.124e-7 misses by 1.6e-4 relative), and against
several public implementations that all use 2.119e-7 / 6.125e-7, 0.8246, 0.0206.  The
original ORE report was not accessible here.

Generation (:func:`generate_samples`) is random-phase harmonic superposition on the FFT
frequencies :math:`\Omega_k = 2\pi k / (N\,ds)` of the sample (amplitudes
:math:`\sqrt{2S\Delta\Omega}`, phases uniform from ``numpy.random.default_rng(seed)``) inside
the wavelength range, summed by an inverse real FFT: same seed, same samples bit for bit on a
given numpy build.  The sample is periodic with period ``N·ds``; its mean is zero.
"""

from __future__ import annotations

from .._util.errors import InputError

import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

__all__ = [  # noqa: RUF022  (grouped: model, samples, spectra)
    "IrregularityError",
    "Irregularity",
    "DEFAULT_TAPER",
    "MIN_SAMPLES",
    "MAX_INTERVALS",
    "check_samples",
    "SPECTRA",
    "FRA_ALIGNMENT",
    "ERRI_ALIGNMENT",
    "spectrum_psd",
    "spectrum_variance",
    "generate_samples",
    "generate_irregularity",
    "estimate_psd",
]

#: default length [m] of the C² run-in / run-out to perfect track at both ends.
DEFAULT_TAPER = 20.0
#: minimum number of samples of an irregularity.
MIN_SAMPLES = 4
#: largest internal grid (number of intervals) accepted.
MAX_INTERVALS = 1_000_000

#: FRA alignment: class -> (A_a [m²·rad/m], Ω_c [rad/m]); A_a (cm²·rad/m) × 1e-4.  k = 0.25.
FRA_ALIGNMENT: dict[int, tuple[float, float]] = {
    1: (3.3634e-4, 0.8245),
    2: (1.2107e-4, 0.8245),
    3: (0.4128e-4, 0.8245),
    4: (0.3027e-4, 0.8245),
    5: (0.0762e-4, 0.8245),
    6: (0.0339e-4, 0.8245),
}
FRA_K = 0.25
#: ERRI B176 alignment: level -> (A_a [m·rad], Ω_c [rad/m], Ω_r [rad/m]).
ERRI_ALIGNMENT: dict[str, tuple[float, float, float]] = {
    "low": (2.119e-7, 0.8246, 0.0206),
    "high": (6.125e-7, 0.8246, 0.0206),
}
#: the spectrum names accepted by :func:`spectrum_psd` and :func:`generate_irregularity`.
SPECTRA: tuple[str, ...] = tuple(f"FRA{c}" for c in FRA_ALIGNMENT) + ("ERRI-low", "ERRI-high")


class IrregularityError(InputError):
    """An irregularity (file or samples) that cannot be used; the message is one line naming
    the file, the line and the column where the fault is, and the problem."""


# --------------------------------------------------------------------------------------------
# the model
# --------------------------------------------------------------------------------------------

# Quintic Hermite blends on u ∈ [0, 1] that vanish with slope and curvature at u = 0 and give
# value / slope / curvature 1 at u = 1 (the other two zero there).
def _quintic(u):
    u2 = u * u
    u3 = u2 * u
    h_val = u3 * (10.0 - 15.0 * u + 6.0 * u2)
    h_slope = u3 * (-4.0 + 7.0 * u - 3.0 * u2)
    h_curv = 0.5 * u3 * (1.0 - 2.0 * u + u2)
    d_val = u2 * (30.0 - 60.0 * u + 30.0 * u2)
    d_slope = u2 * (-12.0 + 28.0 * u - 15.0 * u2)
    d_curv = 0.5 * u2 * (3.0 - 8.0 * u + 5.0 * u2)
    return (h_val, h_slope, h_curv), (d_val, d_slope, d_curv)


class Irregularity(eqx.Module):
    r"""Lateral alignment :math:`y_p(s)` [m] on a uniform cubic B-spline grid (see the module
    docstring for the interpolation, the taper and the conventions).

    Fields: ``coef`` (B-spline coefficients, ``n + 3`` for ``n`` intervals, metres), ``scale``
    (amplitude multiplier, differentiable, default 1); static: ``s0`` and ``ds`` (grid start
    and spacing [m]), ``n`` (intervals), ``taper`` [m], ``source`` (file or spectrum),
    ``meta`` (metadata as (key, value) pairs).  The sampled range is ``[s0, s0 + n·ds]``.

    Build with :meth:`from_samples`, :func:`wheelrail.io.irregularity_file.load_irregularity`,
    :func:`generate_irregularity` or :meth:`zero`.  Differentiate with respect to the amplitude with
    ``jax.grad(lambda a: irr.with_scale(a).offset(s))``.
    """

    coef: jax.Array
    scale: jax.Array = eqx.field(converter=jnp.asarray, default=1.0)
    s0: float = eqx.field(static=True, default=0.0)
    ds: float = eqx.field(static=True, default=1.0)
    n: int = eqx.field(static=True, default=1)
    taper: float = eqx.field(static=True, default=DEFAULT_TAPER)
    source: str = eqx.field(static=True, default="")
    meta: tuple = eqx.field(static=True, default=())

    # ---- constructors ------------------------------------------------------------------

    @classmethod
    def zero(cls) -> Irregularity:
        """Perfect track: offset and slope 0 everywhere."""
        return cls(coef=jnp.zeros(4), scale=1.0, s0=0.0, ds=1.0, n=1, taper=1.0,
                   source="zero")

    @classmethod
    def from_samples(cls, s, y, *, ds: float | None = None, taper: float = DEFAULT_TAPER,
                     scale=1.0, source: str = "", meta=()) -> Irregularity:
        """Irregularity through samples ``y`` [m] at distances ``s`` [m] (any spacing, strictly
        increasing, ≥ 4 finite samples).  ``ds`` is the internal grid spacing (default: the
        smallest sample spacing, which reproduces every sample exactly)."""
        s, y = check_samples(s, y, source or "samples")
        taper = float(taper)
        if not (math.isfinite(taper) and taper > 0.0):
            raise IrregularityError(f"taper must be a positive length in m (got {taper!r})")
        coef, s0, h, n = _fit_uniform_spline(s, y, ds, source or "samples")
        meta = tuple((str(k), str(v)) for k, v in (meta.items() if isinstance(meta, dict)
                                                  else meta))
        return cls(coef=jnp.asarray(coef), scale=scale, s0=s0, ds=h, n=n, taper=taper,
                   source=source, meta=meta)

    def with_scale(self, scale) -> Irregularity:
        """The same irregularity with amplitude multiplier ``scale`` (differentiable)."""
        return eqx.tree_at(lambda r: r.scale, self, jnp.asarray(scale, dtype=self.coef.dtype))

    # ---- geometry ----------------------------------------------------------------------

    @property
    def s_range(self) -> tuple[float, float]:
        """(first, last) sampled distance [m]."""
        return self.s0, self.s0 + self.n * self.ds

    @property
    def support(self) -> tuple[float, float]:
        """Where the offset may be non-zero: the sampled range widened by the taper [m]."""
        a, b = self.s_range
        return a - self.taper, b + self.taper

    def grid(self) -> tuple[np.ndarray, np.ndarray]:
        """(s, y_p) at the internal grid nodes, numpy, metres (``scale`` applied)."""
        s = self.s0 + self.ds * np.arange(self.n + 1)
        return s, np.asarray(self.offset(jnp.asarray(s)))

    # ---- evaluation (pure JAX) ---------------------------------------------------------

    def _spline(self, s):
        """(value, slope, curvature) of the B-spline at s clipped to the sampled range."""
        a, b = self.s_range
        u = (jnp.clip(s, a, b) - a) / self.ds
        j = jnp.clip(jnp.floor(u), 0, self.n - 1)
        t = u - j
        j = j.astype(jnp.int32)
        c0, c1, c2, c3 = (self.coef[j + k] for k in range(4))
        t2, t3 = t * t, t * t * t
        omt = 1.0 - t
        val = (omt * omt * omt * c0 + (3.0 * t3 - 6.0 * t2 + 4.0) * c1
               + (-3.0 * t3 + 3.0 * t2 + 3.0 * t + 1.0) * c2 + t3 * c3) / 6.0
        slope = (-omt * omt * c0 + (3.0 * t2 - 4.0 * t) * c1 + (-3.0 * t2 + 2.0 * t + 1.0) * c2
                 + t2 * c3) / (2.0 * self.ds)
        curv = (omt * c0 + (3.0 * t - 2.0) * c1 + (1.0 - 3.0 * t) * c2 + t * c3) / (
            self.ds * self.ds)
        return val, slope, curv

    def _end(self, at_start: bool):
        a, b = self.s_range
        v, m, k = self._spline(jnp.asarray(a if at_start else b, dtype=self.coef.dtype))
        return v, m, k

    def offset_and_slope(self, s):
        """(y_p(s) [m], dy_p/ds(s) [-]) at distance(s) ``s`` [m]; any shape, pure JAX."""
        s = jnp.asarray(s, dtype=self.coef.dtype)
        a, b = self.s_range
        L = self.taper
        v_in, m_in, _ = self._spline(s)
        # run-in: u = 0 at a − L, u = 1 at a  (du/ds = 1/L)
        va, ma, ka = self._end(True)
        u = jnp.clip((s - (a - L)) / L, 0.0, 1.0)
        (hv, hm, hk), (dv, dm, dk) = _quintic(u)
        v_l = va * hv + ma * L * hm + ka * L * L * hk
        m_l = (va * dv + ma * L * dm + ka * L * L * dk) / L
        # run-out: u = 1 at b, u = 0 at b + L  (du/ds = −1/L)
        vb, mb, kb = self._end(False)
        u = jnp.clip((b + L - s) / L, 0.0, 1.0)
        (hv, hm, hk), (dv, dm, dk) = _quintic(u)
        v_r = vb * hv - mb * L * hm + kb * L * L * hk
        m_r = -(vb * dv - mb * L * dm + kb * L * L * dk) / L
        val = jnp.where(s < a, v_l, jnp.where(s > b, v_r, v_in))
        slope = jnp.where(s < a, m_l, jnp.where(s > b, m_r, m_in))
        return self.scale * val, self.scale * slope

    def offset(self, s):
        """Lateral offset y_p(s) [m] of the track centre line, positive to the left."""
        return self.offset_and_slope(s)[0]

    def slope(self, s):
        """dy_p/ds at s [-]; the rail's lateral velocity is ẏ_p = V·slope(s)."""
        return self.offset_and_slope(s)[1]

    def lateral_velocity(self, s, speed):
        """ẏ_p = V·dy_p/ds [m/s] at distance s [m] and running speed V [m/s] (paper eq. 7)."""
        return speed * self.slope(s)


# --------------------------------------------------------------------------------------------
# fitting the uniform B-spline (numpy / scipy, not traced)
# --------------------------------------------------------------------------------------------


def check_samples(s, y, name: str) -> tuple[np.ndarray, np.ndarray]:
    """``(s, y)`` as 1-D float arrays if they are of equal length, at least
    :data:`MIN_SAMPLES`, finite and ``s`` strictly increasing; else :class:`IrregularityError`
    naming ``name``."""
    s = np.asarray(s, dtype=float).ravel()
    y = np.asarray(y, dtype=float).ravel()
    if s.shape != y.shape:
        raise IrregularityError(f"{name}: s and y differ in length ({s.size} and {y.size})")
    if s.size < MIN_SAMPLES:
        raise IrregularityError(
            f"{name}: {s.size} sample(s); at least {MIN_SAMPLES} are needed")
    for arr, what in ((s, "s"), (y, "y")):
        bad = np.flatnonzero(~np.isfinite(arr))
        if bad.size:
            raise IrregularityError(
                f"{name}: {what}[{bad[0]}] = {arr[bad[0]]!r}; every value must be finite")
    d = np.diff(s)
    bad = np.flatnonzero(d <= 0.0)
    if bad.size:
        i = bad[0] + 1
        raise IrregularityError(
            f"{name}: s not strictly increasing at index {i} ({s[i]!r} after {s[i - 1]!r})")
    return s, y


def _local_basis(s, a, h, n):
    u = (s - a) / h
    j = np.clip(np.floor(u), 0, n - 1).astype(np.int64)
    t = u - j
    omt = 1.0 - t
    w = np.stack([omt ** 3, 3 * t ** 3 - 6 * t ** 2 + 4, -3 * t ** 3 + 3 * t ** 2 + 3 * t + 1,
                  t ** 3], axis=-1) / 6.0
    return j, w


def _natural_on_grid(y: np.ndarray) -> np.ndarray:
    """B-spline coefficients (n + 3) of the natural cubic spline through y at the n + 1 grid
    nodes: c1 = y0, c_{n+1} = y_n, c0 / c_{n+2} from zero end curvature, tridiagonal inside."""
    from scipy.linalg import solve_banded

    n = y.size - 1
    c = np.empty(n + 3)
    c[1], c[n + 1] = y[0], y[n]
    m = n - 1  # unknowns c2..cn
    if m > 0:
        rhs = 6.0 * y[1:n].copy()
        rhs[0] -= c[1]
        rhs[-1] -= c[n + 1]
        ab = np.empty((3, m))
        ab[0, :] = 1.0
        ab[1, :] = 4.0
        ab[2, :] = 1.0
        c[2:n + 1] = solve_banded((1, 1), ab, rhs)
    c[0] = 2.0 * c[1] - c[2]
    c[n + 2] = 2.0 * c[n + 1] - c[n]
    return c


def _min_curvature(s: np.ndarray, y: np.ndarray, a: float, h: float, n: int) -> np.ndarray:
    """Coefficients minimising ∫_a^b f''² subject to f(s_i) = y_i (sparse KKT system)."""
    import scipy.sparse as sp
    from scipy.sparse.linalg import spsolve

    nc = n + 3
    # roughness: per interval, f'' = Σ c_{j+k} q_k(t) / h² with q linear: endpoints below
    q0 = np.array([1.0, -2.0, 1.0, 0.0])
    q1 = np.array([0.0, 1.0, -2.0, 1.0])
    g = (np.outer(q0, q0) + np.outer(q1, q1)) / 3.0 + (np.outer(q0, q1) + np.outer(q1, q0)) / 6.0
    g /= h ** 3
    jj = np.arange(n)[:, None, None] + np.arange(4)[None, :, None]
    kk = np.arange(n)[:, None, None] + np.arange(4)[None, None, :]
    rows = np.broadcast_to(jj, (n, 4, 4)).ravel()
    cols = np.broadcast_to(kk, (n, 4, 4)).ravel()
    vals = np.broadcast_to(g, (n, 4, 4)).ravel()
    K = sp.csc_matrix((vals, (rows, cols)), shape=(nc, nc))
    j, w = _local_basis(s, a, h, n)
    m = s.size
    E = sp.csc_matrix((w.ravel(), (np.repeat(np.arange(m), 4),
                                   (j[:, None] + np.arange(4)[None, :]).ravel())),
                      shape=(m, nc))
    A = sp.bmat([[K, E.T], [E, None]], format="csc")
    rhs = np.concatenate([np.zeros(nc), y])
    sol = spsolve(A, rhs)
    return np.asarray(sol[:nc])


def _fit_uniform_spline(s, y, ds, name):
    a, b = float(s[0]), float(s[-1])
    dmin = float(np.min(np.diff(s)))
    if ds is None:
        h_req = dmin
    else:
        h_req = float(ds)
        if not (math.isfinite(h_req) and h_req > 0.0):
            raise IrregularityError(f"{name}: ds must be a positive length in m (got {ds!r})")
    n = max(1, math.ceil((b - a) / h_req * (1.0 - 1e-12)))
    if n > MAX_INTERVALS:
        raise IrregularityError(
            f"{name}: internal grid of {n} intervals (ds = {h_req:g} m over {b - a:g} m) is "
            f"too fine (at most {MAX_INTERVALS}); pass a larger ds")
    h = (b - a) / n
    nodes = a + h * np.arange(n + 1)
    uniform = s.size == n + 1 and np.allclose(s, nodes, rtol=0.0, atol=1e-9 * max(h, 1.0))
    if uniform:
        coef = _natural_on_grid(y)
    elif h <= dmin * (1.0 + 1e-9):
        coef = _min_curvature(s, y, a, h, n)
    else:
        from scipy.interpolate import CubicSpline

        coef = _natural_on_grid(CubicSpline(s, y, bc_type="natural")(nodes))
        return coef, a, h, n
    j, w = _local_basis(s, a, h, n)
    fit = np.sum(w * coef[j[:, None] + np.arange(4)[None, :]], axis=1)
    err = float(np.max(np.abs(fit - y)))
    if not np.all(np.isfinite(coef)) or err > 1e-9 * max(1.0, float(np.max(np.abs(y)))) + 1e-12:
        raise IrregularityError(
            f"{name}: cannot fit the uniform spline (residual {err:.3g} m); try another ds")
    return coef, a, h, n


# --------------------------------------------------------------------------------------------
# spectra
# --------------------------------------------------------------------------------------------


def _spectrum_params(spectrum: str):
    key = str(spectrum).strip()
    for name in SPECTRA:
        if key.lower() == name.lower():
            if name.startswith("FRA"):
                return name, ("FRA",) + FRA_ALIGNMENT[int(name[3:])]
            return name, ("ERRI",) + ERRI_ALIGNMENT[name.split("-")[1]]
    raise IrregularityError(f"unknown spectrum {spectrum!r}; known: {', '.join(SPECTRA)}")


def spectrum_psd(spectrum: str, omega) -> np.ndarray:
    """One-sided alignment PSD S(Ω) [m²/(rad/m)] of a named spectrum (:data:`SPECTRA`) at
    spatial frequency Ω [rad/m] (> 0); numpy.  See the module docstring for the sources."""
    _, par = _spectrum_params(spectrum)
    w2 = np.asarray(omega, dtype=float) ** 2
    if par[0] == "FRA":
        A, wc = par[1], par[2]
        return FRA_K * A * wc * wc / (w2 * (w2 + wc * wc))
    A, wc, wr = par[1], par[2], par[3]
    return A * wc * wc / ((w2 + wr * wr) * (w2 + wc * wc))


def spectrum_variance(spectrum: str, wavelength_range=(3.0, 150.0)) -> float:
    """σ² [m²] = ∫ S dΩ of a named spectrum over a wavelength range (numerical quadrature)."""
    from scipy.integrate import quad

    lo, hi = _omega_band(wavelength_range)
    return float(quad(lambda w: float(spectrum_psd(spectrum, w)), lo, hi, limit=200)[0])


def _omega_band(wavelength_range) -> tuple[float, float]:
    try:
        lmin, lmax = (float(v) for v in wavelength_range)
    except (TypeError, ValueError):
        raise IrregularityError(
            f"wavelength_range must be (shortest, longest) in m (got {wavelength_range!r})"
        ) from None
    if not (math.isfinite(lmin) and math.isfinite(lmax) and 0.0 < lmin < lmax):
        raise IrregularityError(
            f"wavelength_range must be 0 < shortest < longest (got {wavelength_range!r})")
    return 2.0 * math.pi / lmax, 2.0 * math.pi / lmin


def generate_samples(spectrum: str, length: float, seed: int, ds: float = 0.25,
                     wavelength_range=(3.0, 150.0), *, start: float = 0.0
                     ) -> tuple[np.ndarray, np.ndarray]:
    """Random alignment samples ``(s, y)`` [m] of a named spectrum: ``N = round(length/ds) + 1``
    samples from ``start`` at spacing ``ds``, harmonics Ω_k = 2πk/(N·ds) inside the wavelength
    range, amplitudes √(2 S(Ω_k) ΔΩ), phases from ``numpy.random.default_rng(seed)``."""
    name, _ = _spectrum_params(spectrum)
    ds, length, start = float(ds), float(length), float(start)
    if not (math.isfinite(ds) and ds > 0.0):
        raise IrregularityError(f"ds must be a positive length in m (got {ds!r})")
    if not (math.isfinite(length) and length > 0.0):
        raise IrregularityError(f"length must be a positive length in m (got {length!r})")
    if not math.isfinite(start):
        raise IrregularityError(f"start must be a finite distance in m (got {start!r})")
    lo, hi = _omega_band(wavelength_range)
    if hi > math.pi / ds * (1.0 + 1e-12):
        raise IrregularityError(
            f"shortest wavelength {2 * math.pi / hi:g} m is below 2·ds = {2 * ds:g} m "
            f"(Nyquist); use a smaller ds")
    n = round(length / ds) + 1
    if n < MIN_SAMPLES:
        raise IrregularityError(f"length {length:g} m gives {n} samples at ds = {ds:g} m; "
                                f"at least {MIN_SAMPLES} are needed")
    period = n * ds
    dw = 2.0 * math.pi / period
    k = np.arange(n // 2 + 1)
    w = k * dw
    band = (w >= lo * (1.0 - 1e-12)) & (w <= hi * (1.0 + 1e-12)) & (k > 0)
    if not np.any(band):
        raise IrregularityError(
            f"length {length:g} m is too short for the wavelength range {tuple(wavelength_range)}"
            f" (no harmonic of period {period:g} m inside it)")
    rng = np.random.default_rng(seed)
    phase = rng.uniform(0.0, 2.0 * math.pi, size=int(np.count_nonzero(band)))
    amp = np.sqrt(2.0 * spectrum_psd(name, w[band]) * dw)
    X = np.zeros(k.size, dtype=complex)
    X[band] = 0.5 * n * amp * np.exp(1j * phase)
    if n % 2 == 0:  # Nyquist bin: irfft takes its real part only once
        X[-1] = X[-1].real * 2.0 if band[-1] else 0.0
    y = np.fft.irfft(X, n=n)
    s = start + ds * np.arange(n)
    return s, y


def generate_irregularity(spectrum: str, length: float, seed: int, ds: float = 0.25,
                          wavelength_range=(3.0, 150.0), *, start: float = 0.0,
                          taper: float = DEFAULT_TAPER, scale=1.0) -> Irregularity:
    """:class:`Irregularity` through :func:`generate_samples` (grid = the samples): a random
    track of ``length`` m from ``start`` with the named one-sided alignment PSD."""
    s, y = generate_samples(spectrum, length, seed, ds, wavelength_range, start=start)
    name, _ = _spectrum_params(spectrum)
    meta = {"spectrum": name, "seed": str(seed), "ds": f"{float(ds)!r} m",
            "wavelength_range": f"{tuple(float(v) for v in wavelength_range)} m"}
    return Irregularity.from_samples(s, y, ds=ds, taper=taper, scale=scale,
                                     source=f"generated:{name}:seed={seed}", meta=meta)


def estimate_psd(s, y, *, nperseg: int | None = None, overlap: float = 0.5,
                 window: str = "hann", detrend: str = "constant"
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Welch estimate ``(Ω [rad/m], S(Ω) [m²/(rad/m)])`` of uniformly spaced samples, one-sided
    per rad/m like :func:`spectrum_psd`: ``scipy.signal.welch`` with ``fs = 1/ds`` gives the
    one-sided density per cycles/m G(f); returned are Ω = 2πf and S = G/(2π) (the zero
    frequency bin is dropped).  ``nperseg`` defaults to the largest power of 2 ≤ N/4 (≈ 7
    averaged segments at 50 % overlap); the resolution is ΔΩ = 2π/(nperseg·ds)."""
    from scipy.signal import welch

    s = np.asarray(s, dtype=float).ravel()
    y = np.asarray(y, dtype=float).ravel()
    if s.shape != y.shape or s.size < 8:
        raise IrregularityError(f"estimate_psd needs ≥ 8 samples in s and y of equal length "
                                f"(got {s.size} and {y.size})")
    d = np.diff(s)
    ds = float(np.mean(d))
    if not (ds > 0.0 and np.all(np.abs(d - ds) <= 1e-6 * ds)):
        raise IrregularityError("estimate_psd needs uniformly spaced s; resample first, e.g. "
                                "Irregularity.from_samples(s, y).grid()")
    if nperseg is None:
        nperseg = 1 << max(3, math.floor(math.log2(s.size / 4)))
    nperseg = int(min(nperseg, s.size))
    f, g = welch(y, fs=1.0 / ds, window=window, nperseg=nperseg,
                 noverlap=round(overlap * nperseg), detrend=detrend,
                 return_onesided=True, scaling="density")
    return 2.0 * math.pi * f[1:], g[1:] / (2.0 * math.pi)
