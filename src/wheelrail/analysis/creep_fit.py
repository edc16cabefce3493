r"""Creep-law fits in physical terms: Polach's (2005) parameters, and Tkachenko's law, eqs. (1)–(3),
in the coordinates an engineer reads (creep stiffness, peak adhesion, creepage at the peak),
with the wheel load and the speed of every curve.

Data: adhesion curves (:class:`wheelrail.io.curves.AdhesionCurve`) with their wheel load Q [N]
and rolling speed V [m/s] (the ``# wheel_load:`` and ``# speed:`` lines), and the contact
(:class:`CurveContact`: wheel rolling radius, rail-head radius, E, ν) that gives each curve's Hertz
ellipse and Kalker's creep coefficients (:mod:`wheelrail.contact.hertz`).

Laws
----
``"polach"`` — Polach (2005), :class:`wheelrail.contact.polach.PolachLaw`: the free parameters
``k_a, k_s, mu0, A, B``, optimised as ``k_a = σ(z₀)``, ``k_s = k_a σ(z₁)`` (so
``0 < k_s ≤ k_a ≤ 1``), ``mu0 = σ(z₂)``, ``A = σ(z₃)``, ``B = exp(z₄)`` [s/m]. The curve's load
enters through the ellipse (``a, b ∝ Q^{1/3}``: the creep stiffness per unit load falls as
``Q^{-1/3}``), its speed through the slip velocity ``w = sV`` of the falling friction.

``"tkachenko"`` — eqs. (1)–(3), per direction ``f(ε) = Ψ0 k(ε) = ε/((Aε² + Bε + C)(e + ε^g))``
(``A = a/(Ψ0 d)`` …). Its physical coordinates, per direction (x, y):

* ``slope`` s₀ = f′(0) = 1/(C e): the creep stiffness per unit load (adhesion per unit creepage;
  times Q it is the stiffness in N, compare Kalker's f11 = G ab C11);
* ``peak`` μ_p and ``eps_peak`` ε_p: f(ε_p) = μ_p, f′(ε_p) = 0;
* the shape: ``g`` (0.05…5) and ``u = ε_p^g/(e + ε_p^g)`` ∈ (0, 1), the share of the second
  factor's growth at the peak.

Given these, ``e = ε_p^g (1 − u)/u``, ``C = 1/(s₀ e)``, and the two peak conditions are linear in
``A``, ``B``::

    P_p = ε_p/(μ_p Q_p),  D = P_p (1/ε_p − g ε_p^{g−1}/Q_p),
    A = (C + D ε_p − P_p)/ε_p²,  B = D − 2 A ε_p     (Q_p = e + ε_p^g)

``A`` and ``B`` must be ≥ 0 for a law without poles; they are floored smoothly at
``1e-6·C/ε_p²`` (``1e-6·C/ε_p``), and where the floor acts the peak coordinates are not
exact: the report gives the peak and its creepage of the fitted law itself, computed on a fine
grid, beside the coordinates. The gauge is fixed once: ``d_x = d_y = 1`` and ``Ψ0 = μ_p,x``
(so ``max k_x = 1``, Ψ0 the peak longitudinal adhesion, as
:func:`wheelrail.analysis.identification.normalise_gauge` does), ``a = Ψ0 A``, ``b = Ψ0 B``,
``c = Ψ0 C``.

Tkachenko's law is per unit load and independent of speed: fitted to curves at one load and
speed, it is applied unchanged at every load and speed of the vehicle (the report says so).

Creep stiffness
---------------
Tkachenko's form does not determine its slope at zero from curves like Polach's: fitted
freely to Polach curves at 1 % noise (five parameter sets, dry to wet) it reaches an RMS error
of 1.4–1.7 % of the peak with the slope 38–49 % too high; with the slope held at the truth's
the RMS error is 3.5–4.0 % and the creepage at the peak 2–21 % off (measured; the form bends
at the origin as ε^g with g < 1 where Polach's curve is linear to O(ε³)). No setting of the
form meets slope, peak and RMS at once, so ``creep_stiffness`` decides:

* ``"polach"`` (default where every curve gives its wheel load and speed): the slope (x and
  y) is **held** at the one of a Polach fit to the same curves, whose form has contact
  theory's linear start (Kalker's slope × (k_a + k_s)/2); the report gives that fit, and the
  RMS error and slope of the free alternative beside it;
* ``"kalker"``: ``kalker_factor`` × Kalker's f11/Q (f22/Q) at the curves' mean load, held
  (``kalker_factor_std = 0``) or as a Gaussian prior on log s₀ with that relative standard
  deviation: one more residual per direction, ``σ̂ (log s₀ − log s_prior)/σ_prior``, with σ̂
  the data's noise level estimated from second differences of each curve (model-free);
* ``"free"``: fitted with the rest (a warning says the slope is not determined).

Losses, intervals, checks
-------------------------
Residuals ``√w (f − data)/peak``; ``loss = "l2"`` (½Σr²), ``"huber"`` or ``"cauchy"`` with the
scale ``loss_scale`` (in units of the peak), applied by transforming each residual
(``r → sign(r)√(2ρ(r))``) so that Levenberg–Marquardt minimises Σρ. Points outside
``fit_creepage = [lo, hi]`` are held out of the fit and their RMS error is reported (a
cross-validation on the creepage range).

95 % intervals: Gauss–Newton covariance ``σ² (JᵀJ)⁻¹`` (σ² = Σr²/(m − p)) in the optimiser's
coordinates, carried by the delta method to each physical parameter in its natural coordinate
(logit for a bounded one, log for a positive one) and back: the interval respects the bounds.
With a robust loss it is the covariance of the transformed residuals (approximate).
A parameter within 1 % of the width of its range from a bound is flagged; the singular
directions of J are named in the physical parameters. The fitted curve is checked to creepage
0.5: it must not rise again after its peak, and it must stay above ``LARGE_CREEPAGE_FRACTION``
of the peak, else a warning.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from ..contact.creep import TkachenkoLaw
from ..contact.hertz import hertz_ellipse, kalker_coefficients, relative_curvatures
from ..contact.polach import PolachLaw
from .identification import TKACHENKO_KEYS, combination_label

__all__ = [
    "LAWS",
    "POLACH_NAMES",
    "TKACHENKO_PHYSICAL_NAMES",
    "CREEP_STIFFNESS_MODES",
    "LOSSES",
    "LARGE_CREEPAGE_FRACTION",
    "CurveContact",
    "CurvePoints",
    "curve_points",
    "kalker_slopes",
    "polach_law",
    "tkachenko_from_physical",
    "tkachenko_physical",
    "unfloored_ab",
    "law_adhesion",
    "noise_level",
    "CreepFit",
    "fit_creep_law",
]

LAWS = ("polach", "tkachenko")
POLACH_NAMES = ("k_a", "k_s", "mu0", "A", "B")
_TK_DIR = ("slope", "peak", "eps_peak", "g", "u")
TKACHENKO_PHYSICAL_NAMES = tuple(f"{n}_{d}" for d in "xy" for n in _TK_DIR)
CREEP_STIFFNESS_MODES = ("polach", "kalker", "free")
LOSSES = ("l2", "huber", "cauchy")
#: warn when the fitted adhesion at creepage 0.5 falls below this fraction of its peak
LARGE_CREEPAGE_FRACTION = 0.25
#: creepage up to which the fitted curve is checked (beyond the data)
CHECK_CREEPAGE = 0.5
_G_BOUNDS = (0.05, 5.0)
_FLOOR = 1e-6


class CurveContact(NamedTuple):
    """Wheel rolling radius and rail-head transverse radius [m], Young's modulus [Pa] and
    Poisson's ratio of the contact that gives each curve's Hertz ellipse (conical tread: no
    transverse wheel curvature, as :func:`wheelrail.contact.polach.PolachLaw.from_contact`)."""

    wheel_radius: float = 0.46
    rail_head_radius: float = 0.3
    E: float = 2.1e11
    nu: float = 0.28

    def ellipse(self, load):
        """``(a, b, c11, c22, G)`` at the wheel load [N] (floats)."""
        A_c, B_c = relative_curvatures(self.wheel_radius, jnp.inf, self.rail_head_radius)
        a, b, _ = hertz_ellipse(load, A_c, B_c, E=self.E, nu=self.nu)
        c11, c22, _ = kalker_coefficients(a / b, self.nu)
        G = self.E / (2.0 * (1.0 + self.nu))
        return float(a), float(b), float(c11), float(c22), float(G)


class CurvePoints(NamedTuple):
    """Every point of the curves as flat arrays: ``is_x``, ``creepage``, ``adhesion``,
    ``weight`` (0 for held-out points), ``scale`` (the peak |adhesion| of the point's curve
    and direction), ``load`` [N], ``speed`` [m/s], the point's Hertz ellipse ``a``, ``b`` [m]
    and Kalker's ``c11``, ``c22``, ``G`` [Pa], ``curve`` (index of its curve), ``held_out``."""

    is_x: jnp.ndarray
    creepage: jnp.ndarray
    adhesion: jnp.ndarray
    weight: jnp.ndarray
    scale: jnp.ndarray
    load: jnp.ndarray
    speed: jnp.ndarray
    a: jnp.ndarray
    b: jnp.ndarray
    c11: jnp.ndarray
    c22: jnp.ndarray
    G: jnp.ndarray
    curve: np.ndarray
    held_out: np.ndarray


def curve_points(curves, loads, speeds, contact: CurveContact, fit_creepage=None) -> CurvePoints:
    """Stack curves with their wheel loads [N] and speeds [m/s] (one per curve; NaN where
    unknown: then the Polach columns are NaN and only Tkachenko's law can use them).
    ``fit_creepage = (lo, hi)`` holds out the points with |creepage| outside it."""
    cols = {k: [] for k in CurvePoints._fields}
    cache = {}
    for i, (c, q, v) in enumerate(zip(curves, loads, speeds)):
        q = float(q)
        if math.isfinite(q) and q > 0:
            if q not in cache:
                cache[q] = contact.ellipse(q)
            ell = cache[q]
        else:
            ell = (math.nan,) * 5
        for ax in ("x", "y"):
            s, a, w = c.select(ax)
            if len(s) == 0:
                continue
            n = len(s)
            s = np.asarray(s, float)
            held = np.zeros(n, bool)
            if fit_creepage is not None:
                held = (np.abs(s) < fit_creepage[0]) | (np.abs(s) > fit_creepage[1])
            cols["is_x"].append(np.full(n, ax == "x"))
            cols["creepage"].append(s)
            cols["adhesion"].append(np.asarray(a, float))
            cols["weight"].append(np.where(held, 0.0, np.asarray(w, float)))
            cols["scale"].append(np.full(n, float(np.max(np.abs(a)))))
            cols["load"].append(np.full(n, q))
            cols["speed"].append(np.full(n, float(v)))
            for k, val in zip(("a", "b", "c11", "c22", "G"), ell):
                cols[k].append(np.full(n, val))
            cols["curve"].append(np.full(n, i))
            cols["held_out"].append(held)
    if not cols["is_x"]:
        raise ValueError("no adhesion-curve points")
    out = {k: np.concatenate(v) for k, v in cols.items()}
    return CurvePoints(**{k: (out[k] if k in ("curve", "held_out") else jnp.asarray(out[k]))
                          for k in CurvePoints._fields})


def kalker_slopes(contact: CurveContact, load: float) -> tuple[float, float]:
    """Kalker's creep stiffness per unit load ``(f11/Q, f22/Q)`` at the wheel load Q [N]."""
    a, b, c11, c22, G = contact.ellipse(load)
    return G * a * b * c11 / load, G * a * b * c22 / load


def noise_level(curves) -> float:
    """Model-free estimate of the adhesion noise σ̂ in units of each curve's peak: RMS of the
    second differences of every curve and direction (sorted by creepage) divided by √6.
    Biased high where the curve bends sharply between neighbouring points."""
    d2 = []
    for c in curves:
        for ax in ("x", "y"):
            s, a, _ = c.select(ax)
            if len(s) < 3:
                continue
            o = np.argsort(s)
            y = np.asarray(a, float)[o] / float(np.max(np.abs(a)))
            d2.append(y[2:] - 2.0 * y[1:-1] + y[:-2])
    if not d2:
        return 0.01
    d2 = np.concatenate(d2)
    return max(float(np.sqrt(np.mean(d2 * d2) / 6.0)), 1e-4)


# ---------------------------------------------------------------------------------------------
# Parametrisations: optimiser coordinates z -> physical parameters -> adhesion
# ---------------------------------------------------------------------------------------------

def _sig(z, lo=0.0, hi=1.0):
    return lo + (hi - lo) * jax.nn.sigmoid(z)


def _logit(p, lo=0.0, hi=1.0):
    u = (jnp.asarray(p, float) - lo) / (hi - lo)
    return jnp.log(u) - jnp.log1p(-u)


def _polach_phys(z):
    k_a = _sig(z[0])
    return {"k_a": k_a, "k_s": k_a * _sig(z[1]), "mu0": _sig(z[2]), "A": _sig(z[3]),
            "B": jnp.exp(z[4])}


def _polach_z(p):
    return jnp.stack([_logit(p["k_a"]), _logit(p["k_s"] / p["k_a"]), _logit(p["mu0"]),
                      _logit(p["A"]), jnp.log(p["B"])])


def _tk_phys(z):
    out = {}
    for i, d in enumerate("xy"):
        zz = z[5 * i:5 * i + 5]
        out.update({f"slope_{d}": jnp.exp(zz[0]), f"peak_{d}": _sig(zz[1]),
                    f"eps_peak_{d}": jnp.exp(zz[2]), f"g_{d}": _sig(zz[3], *_G_BOUNDS),
                    f"u_{d}": _sig(zz[4])})
    return out


def _tk_z(p):
    parts = []
    for d in "xy":
        parts += [jnp.log(p[f"slope_{d}"]), _logit(p[f"peak_{d}"]), jnp.log(p[f"eps_peak_{d}"]),
                  _logit(p[f"g_{d}"], *_G_BOUNDS), _logit(p[f"u_{d}"])]
    return jnp.stack(parts)


#: natural coordinate of each physical parameter (intervals): (kind, lo, hi)
_NATURAL = {"k_a": ("logit", 0.0, 1.0), "k_s": ("log",), "mu0": ("logit", 0.0, 1.0),
            "A": ("logit", 0.0, 1.0), "B": ("log",),
            **{f"slope_{d}": ("log",) for d in "xy"}, **{f"peak_{d}": ("logit", 0.0, 1.0) for d in "xy"},
            **{f"eps_peak_{d}": ("log",) for d in "xy"},
            **{f"g_{d}": ("logit",) + _G_BOUNDS for d in "xy"},
            **{f"u_{d}": ("logit", 0.0, 1.0) for d in "xy"}}


def _to_natural(name, p):
    kind = _NATURAL[name]
    return jnp.log(p) if kind[0] == "log" else _logit(p, kind[1], kind[2])


def _from_natural(name, t):
    kind = _NATURAL[name]
    if kind[0] == "log":
        return math.exp(min(t, 700.0))
    return kind[1] + (kind[2] - kind[1]) / (1.0 + math.exp(-max(min(t, 700.0), -700.0)))


def _naturals(law, z):
    phys = _polach_phys(z) if law == "polach" else _tk_phys(z)
    names = POLACH_NAMES if law == "polach" else TKACHENKO_PHYSICAL_NAMES
    out = [_to_natural(n, phys[n]) for n in names]
    if law == "polach":  # log of the reduction factor (k_a + k_s)/2 of the creep stiffness
        out.append(jnp.log(0.5 * (phys["k_a"] + phys["k_s"])))
    return jnp.stack(out)


_natural_jac = jax.jit(jax.jacfwd(_naturals, argnums=1), static_argnums=0)


def _peak_coeffs(s0, mu_p, eps_p, g, u):
    """``(A, B, C, e)`` of one direction from its physical coordinates, before the floor
    (module docstring: the peak conditions are linear in A and B)."""
    epg = eps_p ** g
    e = epg * (1.0 - u) / u
    Qp = e + epg
    C = 1.0 / (s0 * e)
    Pp = eps_p / (mu_p * Qp)
    D = Pp * (1.0 / eps_p - g * epg / (eps_p * Qp))
    A = (C + D * eps_p - Pp) / eps_p ** 2
    return A, D - 2.0 * A * eps_p, C, e


def _tk_direction_coeffs(s0, mu_p, eps_p, g, u):
    """Per-unit-Ψ0 coefficients ``(A, B, C, e)`` of one direction from its physical
    coordinates, A and B floored smoothly (module docstring)."""
    A, B, C, e = _peak_coeffs(s0, mu_p, eps_p, g, u)
    fa = _FLOOR * C / eps_p ** 2
    fb = _FLOOR * C / eps_p
    A = 0.5 * (A + jnp.sqrt(A * A + fa * fa))  # smooth floor: no pole for A, B < 0
    B = 0.5 * (B + jnp.sqrt(B * B + fb * fb))
    return A, B, C, e


def unfloored_ab(values: dict, d: str):
    """``(A, B)`` of one direction before the floor (negative: the floor acts), floats."""
    A, B, _, _ = _peak_coeffs(*(float(values[f"{n}_{d}"]) for n in _TK_DIR))
    return A, B


def tkachenko_from_physical(p: dict) -> dict:
    """Tkachenko's 13 coefficients (``psi0``, ``ax`` … ``gy``) in the gauge ``d = 1``,
    ``Ψ0 = peak_x`` from the physical coordinates ``slope_x, peak_x, eps_peak_x, g_x, u_x``
    and the same for y (module docstring; values may be JAX scalars)."""
    psi0 = p["peak_x"]
    out = {"psi0": psi0}
    for d in "xy":
        A, B, C, e = _tk_direction_coeffs(p[f"slope_{d}"], p[f"peak_{d}"], p[f"eps_peak_{d}"],
                                          p[f"g_{d}"], p[f"u_{d}"])
        out.update({f"a{d}": psi0 * A, f"b{d}": psi0 * B, f"c{d}": psi0 * C,
                    f"d{d}": jnp.ones_like(psi0), f"e{d}": e, f"g{d}": p[f"g_{d}"]})
    return out


def tkachenko_physical(coeffs: dict, eps_max: float = CHECK_CREEPAGE) -> dict:
    """The physical description of a Tkachenko law (13 coefficients, any gauge), per
    direction: ``slope`` (= Ψ0 d/(c e)), ``peak`` and ``eps_peak`` of Ψ0 k on a fine grid up to
    ``eps_max``, ``g``, ``u``, and ``at_large`` (the adhesion at ``eps_max``). Floats."""
    grid = np.geomspace(1e-6, eps_max, 6000)
    out = {}
    psi0 = float(coeffs["psi0"])
    fs = _tk_curves_np(coeffs, grid)
    for d in "xy":
        f = fs[d]
        i = int(np.argmax(f))
        c_, d_, e_, g_ = (float(coeffs[f"{n}{d}"]) for n in "cdeg")
        out.update({f"slope_{d}": psi0 * d_ / (c_ * e_), f"peak_{d}": float(f[i]),
                    f"eps_peak_{d}": float(grid[i]), f"g_{d}": g_,
                    f"u_{d}": float(grid[i] ** g_ / (e_ + grid[i] ** g_)),
                    f"at_large_{d}": float(f[-1])})
    return out


def polach_law(p: dict, pts: CurvePoints) -> PolachLaw:
    """The Polach law of the parameters ``p`` at every point's own load, ellipse and speed."""
    return PolachLaw(k_a=p["k_a"], k_s=p["k_s"], mu0=p["mu0"], A=p["A"], B=p["B"],
                     a_ref=pts.a, b_ref=pts.b, q_ref=pts.load, G=pts.G, c11=pts.c11,
                     c22=pts.c22, speed_ref=pts.speed)


def law_adhesion(law: str, p: dict, pts: CurvePoints) -> jnp.ndarray:
    """Adhesion coefficient of the law ``"polach"`` or ``"tkachenko"`` (physical parameters
    ``p``) at every point of ``pts`` (positive for positive creepage)."""
    eps = pts.creepage
    zero = jnp.zeros_like(eps)
    if law == "polach":
        pl = polach_law(p, pts)
        sx, sy = pl.forces(pts.load, jnp.where(pts.is_x, eps, zero),
                           jnp.where(pts.is_x, zero, eps), pts.speed)
        return -jnp.where(pts.is_x, sx, sy) / pts.load
    c = tkachenko_from_physical(p)
    tl = TkachenkoLaw(**{k: jnp.asarray(c[k]) for k in TKACHENKO_KEYS})
    return c["psi0"] * jnp.where(pts.is_x, tl.kx(eps), tl.ky(eps))


_law_adhesion_jit = jax.jit(law_adhesion, static_argnums=0)


@jax.jit
def _tk_curves(coeffs, grid):
    """``(Ψ0 k_x, Ψ0 k_y)`` of Tkachenko's coefficients on a creepage grid."""
    tl = TkachenkoLaw(**{k: coeffs[k] for k in TKACHENKO_KEYS})
    return coeffs["psi0"] * tl.kx(grid), coeffs["psi0"] * tl.ky(grid)


def _tk_curves_np(coeffs, grid):
    fx, fy = _tk_curves({k: jnp.asarray(float(coeffs[k])) for k in TKACHENKO_KEYS},
                        jnp.asarray(grid))
    return {"x": np.asarray(fx), "y": np.asarray(fy)}


# ---------------------------------------------------------------------------------------------
# Residuals (module-level functions of (z, args): one compiled LM for every fit of a shape)
# ---------------------------------------------------------------------------------------------

def _robust(r, kind, delta):
    """Residual transformed so that ½ r̃² = ρ(r): 0 = l2, 1 = Huber, 2 = Cauchy."""
    # double-where throughout: a residual of exactly 0 (held-out and weight-0 points) must
    # give finite derivatives in forward and reverse mode, in the branches not taken too
    ar = jnp.abs(r)
    big = ar > delta
    ar_big = jnp.where(big, ar, 2.0 * delta)
    huber = jnp.where(big, jnp.sign(r) * jnp.sqrt(2.0 * delta * ar_big - delta * delta), r)
    x = (r / delta) ** 2
    small = x < 1e-8
    x_s = jnp.where(small, 1.0, x)
    ratio = jnp.where(small, 1.0 - 0.5 * x, jnp.log1p(x_s) / x_s)  # log1p(x)/x
    cauchy = r * jnp.sqrt(ratio)
    return jnp.where(kind == 1, huber, jnp.where(kind == 2, cauchy, r))


def _residuals(z, args, law):
    pts, free, z_fixed, prior, kind, delta = args
    zz = jnp.where(free, z, z_fixed)
    p = _polach_phys(zz) if law == "polach" else _tk_phys(zz)
    f = law_adhesion(law, p, pts)
    r = jnp.sqrt(pts.weight) * (f - pts.adhesion) / pts.scale
    r = _robust(r, kind, delta)
    if law == "tkachenko":  # prior on log slope, x then y (weight 0 when none)
        pw, pz = prior
        r = jnp.concatenate([r, pw * (zz[jnp.array([0, 5])] - pz)])
    return r


def _res_polach(z, args):
    return _residuals(z, args, "polach"), None


def _res_tk(z, args):
    return _residuals(z, args, "tkachenko"), None


_RES = {"polach": _res_polach, "tkachenko": _res_tk}


def _solve(law, z0, args, max_steps, rtol, atol):
    import optimistix as optx

    sol = optx.least_squares(_RES[law], optx.LevenbergMarquardt(rtol=rtol, atol=atol), z0,
                             args=args, max_steps=max_steps, throw=False)
    return sol.value, sol.result == optx.RESULTS.successful, sol.stats["num_steps"]


_solve_jit = jax.jit(_solve, static_argnums=(0, 3, 4, 5))


@jax.jit
def _jac_polach(z, args):
    fn = lambda zz: _residuals(zz, args, "polach")  # noqa: E731
    return fn(z), jax.jacfwd(fn)(z)


@jax.jit
def _jac_tk(z, args):
    fn = lambda zz: _residuals(zz, args, "tkachenko")  # noqa: E731
    return fn(z), jax.jacfwd(fn)(z)


_JAC = {"polach": _jac_polach, "tkachenko": _jac_tk}
_residuals_jit = jax.jit(_residuals, static_argnums=2)  # the loss of each LM call (no Jacobian)


def _rms_percent(f, pts: CurvePoints) -> float:
    """RMS error of the adhesions ``f`` at the fitted points (weight > 0, not held out), in %
    of each curve's peak."""
    used = ~pts.held_out & (np.asarray(pts.weight) > 0)
    err = (np.asarray(f) - np.asarray(pts.adhesion)) / np.asarray(pts.scale)
    return 100 * float(np.sqrt(np.mean(err[used] ** 2)))

#: iterations per Levenberg–Marquardt call; the fit has stalled (converged in a flat valley)
#: when the loss falls by less than STALL_RTOL (relative) over one call: 1e-4 of the loss is
#: far below its own statistical spread (about √(2/m), 10 % for 200 points), while the creep
#: along Tkachenko's flat (g, u) valley goes on for thousands of iterations at 1e-5 per call
CHUNK = 50
STALL_RTOL = 1e-4


def _minimise(law, z0, args, max_steps, rtol, atol):
    """Levenberg–Marquardt in calls of :data:`CHUNK` iterations (one compiled program):
    ``(z, converged, iterations, message)``."""
    z, n, prev = z0, 0, None
    log = []
    while n < max_steps:  # whole chunks: one compiled program whatever max_steps is
        z_new, ok, k = _solve_jit(law, z, args, CHUNK, float(rtol), float(atol))
        loss = 0.5 * float(jnp.sum(_residuals_jit(z_new, args, law) ** 2))
        n += int(k)
        log.append((n, loss))
        if not np.isfinite(loss):
            return z, False, n, "stopped: non-finite loss", log
        z = z_new
        if bool(ok):
            return z, True, n, "converged", log
        if prev is not None and prev - loss <= STALL_RTOL * prev:
            return z, True, n, (f"converged (the loss stalled: it changed by less than "
                                f"{STALL_RTOL:g} relative over {CHUNK} iterations)"), log
        prev = loss
    return z, False, n, f"not converged in {n} iterations", log


# ---------------------------------------------------------------------------------------------
# Start values
# ---------------------------------------------------------------------------------------------

def _data_peak(pts: CurvePoints, is_x: bool):
    sel = np.asarray(pts.is_x) == is_x
    if not np.any(sel):
        return None
    eps = np.asarray(pts.creepage)[sel]
    adh = np.asarray(pts.adhesion)[sel] * np.sign(eps)  # the law is odd: fold onto ε > 0
    eps = np.abs(eps)
    i = int(np.argmax(adh))
    small = (eps > 0) & (adh < 0.4 * adh[i])
    slope = float(np.median(adh[small] / eps[small])) if np.any(small) else 2 * adh[i] / eps[i]
    return float(adh[i]), max(float(eps[i]), 1e-4), max(slope, 1.5 * adh[i] / max(eps[i], 1e-4))


def _candidate_losses(law, zs, pts):
    """½Σr² of the data residuals at each row of ``zs`` (start-value grid searches)."""
    def one(z):
        p = _polach_phys(z) if law == "polach" else _tk_phys(z)
        f = law_adhesion(law, p, pts)
        r = jnp.sqrt(pts.weight) * (f - pts.adhesion) / pts.scale
        loss = 0.5 * jnp.sum(r * r)
        return jnp.where(jnp.isfinite(loss), loss, jnp.inf)

    return jax.vmap(one)(zs)


_candidate_losses_jit = jax.jit(_candidate_losses, static_argnums=0)


def _best(law, cands, pts):
    zs = jnp.stack([(_polach_z if law == "polach" else _tk_z)(
        {k: jnp.asarray(v) for k, v in q.items()}) for q in cands])
    losses = np.asarray(_candidate_losses_jit(law, zs, pts))
    return cands[int(np.argmin(losses))]


def _tk_start(pts: CurvePoints, slope_prior=None):
    """Physical start values: slope, peak and its creepage from the data, the shape (g, u) by
    a grid search on the loss."""
    p = {}
    for d in "xy":
        pk = _data_peak(pts, d == "x") or _data_peak(pts, d != "x")
        mu_p, eps_p, s0 = pk
        if slope_prior is not None:
            s0 = slope_prior[d]
        p.update({f"slope_{d}": s0, f"peak_{d}": min(mu_p, 0.99), f"eps_peak_{d}": eps_p})
    cands = [{**p, **{f"g_{d}": g for d in "xy"}, **{f"u_{d}": u for d in "xy"}}
             for g in (0.5, 1.0, 1.5, 2.0, 3.0) for u in (0.05, 0.1, 0.2, 0.35, 0.5, 0.65, 0.8)]
    return _best("tkachenko", cands, pts)


def _polach_start(pts: CurvePoints):
    """Polach start values: μ0 above the data's peak, a grid search for the reduction factors,
    A and B."""
    peak = float(np.max(np.asarray(pts.adhesion) * np.sign(np.asarray(pts.creepage))))
    cands = [{"k_a": k_a, "k_s": k_a * ratio, "mu0": min(peak * 1.2, 0.95), "A": A, "B": B}
             for k_a in (0.2, 0.5, 0.8) for ratio in (0.2, 0.5, 0.9) for A in (0.2, 0.4, 0.7)
             for B in (0.1, 0.3, 1.0)]
    return _best("polach", cands, pts)


# ---------------------------------------------------------------------------------------------
# The fit and its report
# ---------------------------------------------------------------------------------------------

class CreepFit(NamedTuple):
    """Outcome of :func:`fit_creep_law`. ``values``: the fitted physical parameters;
    ``coefficients``: the law's vehicle-file values (Tkachenko's 13 coefficients, or Polach's
    k_a, k_s, mu0, A, B); ``intervals``: name → [lo, hi] 95 %; ``std``: name → standard
    deviation in the parameter's natural coordinate; ``derived``: the physical description of
    the fitted law (slope, peak, creepage at the peak, adhesion at creepage 0.5, per direction,
    and the slope as a fraction of Kalker's); ``flags``: parameters at or near a bound;
    ``warnings``: lines for the user; ``report``: everything as a JSON-ready dict."""

    law: str
    values: dict
    coefficients: dict
    intervals: dict
    std: dict
    derived: dict
    flags: list
    warnings: list
    converged: bool
    rms_percent: float
    report: dict


def _loss_kind(loss):
    return LOSSES.index(loss)


def fit_creep_law(curves, loads, speeds, contact: CurveContact, law: str = "tkachenko",
                  creep_stiffness: str | None = None, kalker_factor: float = 1.0,
                  kalker_factor_std: float = 0.0, loss: str = "l2", loss_scale: float = 0.02,
                  fit_creepage=None, max_steps: int = 1000, rtol: float = 1e-8,
                  atol: float = 1e-10, start: dict | None = None) -> CreepFit:
    """Fit ``law`` (``"polach"`` or ``"tkachenko"``) to adhesion curves with their wheel
    loads and speeds (see the module docstring for the coordinates, the creep-stiffness
    modes, the losses and the report). ``creep_stiffness`` defaults to ``"polach"`` where every
    curve has a load and a speed, else ``"free"``; ``start`` overrides start values (physical
    names)."""
    if law not in LAWS:
        raise ValueError(f"law: unknown '{law}' (known: {', '.join(LAWS)})")
    if loss not in LOSSES:
        raise ValueError(f"loss: unknown '{loss}' (known: {', '.join(LOSSES)})")
    loads = [float(q) if q is not None else math.nan for q in loads]
    speeds = [float(v) if v is not None else math.nan for v in speeds]
    known = all(math.isfinite(q) and math.isfinite(v) for q, v in zip(loads, speeds))
    if law == "polach" and not known:
        bad = [str(getattr(c, "source", i)) for i, (c, q, v) in
               enumerate(zip(curves, loads, speeds)) if not (math.isfinite(q) and math.isfinite(v))]
        raise ValueError(f"Polach's law needs every curve's wheel load and speed ('# wheel_load:'"
                         f" and '# speed:' lines); missing in {', '.join(bad)}")
    pts = curve_points(curves, loads, speeds, contact, fit_creepage)
    warnings: list[str] = []
    kind = jnp.asarray(_loss_kind(loss))
    delta = jnp.asarray(float(loss_scale))
    if law == "polach":
        names = POLACH_NAMES
        p0 = {**_polach_start(pts), **(start or {})}
        z0 = _polach_z({k: jnp.asarray(float(v)) for k, v in p0.items()})
        free = jnp.ones(5, bool)
        prior = None
        prior_info = None
    else:
        names = TKACHENKO_PHYSICAL_NAMES
        mode = creep_stiffness or ("polach" if known else "free")
        if mode not in CREEP_STIFFNESS_MODES:
            raise ValueError(f"creep_stiffness: unknown '{mode}' (known: "
                             f"{', '.join(CREEP_STIFFNESS_MODES)})")
        loads_ok = all(math.isfinite(q) and q > 0 for q in loads)
        q_mean = float(np.mean(loads)) if loads_ok else math.nan
        slope_prior, rel_std, fixed = None, 0.0, False
        if mode == "polach":
            if not known:
                raise ValueError("creep_stiffness = \"polach\" needs every curve's wheel load and "
                                 "speed ('# wheel_load:' and '# speed:' lines)")
            aux = fit_creep_law(curves, loads, speeds, contact, law="polach", loss=loss,
                                loss_scale=loss_scale, fit_creepage=fit_creepage,
                                max_steps=max_steps, rtol=rtol, atol=atol)
            fx, fy = kalker_slopes(contact, q_mean)
            factor = 0.5 * (aux.values["k_a"] + aux.values["k_s"])
            slope_prior = {"x": factor * fx, "y": factor * fy}
            fixed = True
            prior_info = {"mode": "polach", "reduction_factor": factor, "fixed": True,
                          "rel_std_of_polach_slope": aux.derived["reduction_std_log"],
                          "load": q_mean,
                          "polach_fit": {k: aux.values[k] for k in POLACH_NAMES},
                          "polach_ci95": {k: aux.intervals[k] for k in POLACH_NAMES},
                          "polach_flags": aux.flags,
                          "polach_rms_percent": aux.rms_percent,
                          "polach_converged": aux.converged}
            warnings.extend(f"Polach fit of the creep stiffness: {w}" for w in aux.warnings)
            if not aux.converged:
                warnings.append("the Polach fit behind the held creep stiffness did not converge "
                                f"({aux.report['message']}): the stiffness is its best point")
        elif mode == "kalker":
            if not math.isfinite(q_mean):
                raise ValueError("creep_stiffness = \"kalker\" needs every curve's wheel load "
                                 "('# wheel_load:' lines)")
            fx, fy = kalker_slopes(contact, q_mean)
            slope_prior = {"x": kalker_factor * fx, "y": kalker_factor * fy}
            rel_std = float(kalker_factor_std)
            fixed = rel_std <= 0.0
            prior_info = {"mode": "kalker", "reduction_factor": kalker_factor,
                          "rel_std": rel_std, "fixed": fixed, "load": q_mean}
        else:
            prior_info = {"mode": "free"}
            warnings.append("creep stiffness free: Tkachenko's form does not determine its "
                            "initial slope from such curves (40-50 % off on Polach's curves "
                            "at 1 % noise); give the wheel load and speed or creep_stiffness = "
                            "\"kalker\"")
        p0 = {**_tk_start(pts, slope_prior), **(start or {})}
        z0 = _tk_z({k: jnp.asarray(float(v)) for k, v in p0.items()})
        free = jnp.ones(10, bool)
        if fixed:
            free = free.at[jnp.array([0, 5])].set(False)
        present = {d: bool(np.any(np.asarray(pts.is_x) == (d == "x"))) for d in "xy"}
        missing = [d for d in "xy" if not present[d]]
        for d in missing:  # no data in this direction: its law follows the other one's
            i = 5 * "xy".index(d)
            free = free.at[i:i + 5].set(False)
            warnings.append(f"no {d} data: the {d} law is the fitted "
                            f"{'y' if d == 'x' else 'x'} one with its creep stiffness scaled "
                            "by Kalker's c22/c11 (c11/c22)")
        sigma_hat = noise_level(curves)
        if slope_prior is not None and not fixed:
            pw = sigma_hat / rel_std
            pz = jnp.log(jnp.asarray([slope_prior["x"], slope_prior["y"]]))
            prior = (jnp.asarray(pw), pz)
        else:
            prior = (jnp.asarray(0.0), jnp.zeros(2))
        if prior_info is not None:
            prior_info["noise_estimate"] = sigma_hat
            if slope_prior is not None:
                prior_info["slope_prior"] = slope_prior
    z_fixed = z0
    args = (pts, free, z_fixed, prior, kind, delta)
    z, ok, nsteps, message, log = _minimise(law, z0, args, int(max_steps), rtol, atol)
    z = jnp.where(free, z, z_fixed)
    if law == "tkachenko" and missing:
        # the axis ratio, hence c22/c11, does not depend on the load: any load will do
        _, _, c11, c22, _ = contact.ellipse(float(np.nanmean(loads)) if known else 1e5)
        d = missing[0]
        src, dst = (5, 0) if d == "x" else (0, 5)
        ratio = math.log(c11 / c22) if d == "x" else math.log(c22 / c11)
        z = z.at[dst:dst + 5].set(z[src:src + 5]).at[dst].add(ratio)
    if law == "tkachenko" and prior_info["mode"] != "free":
        # the free-slope alternative, for the trade-off in the report (same compiled solve)
        args_free = (pts, jnp.ones(10, bool), z_fixed, (jnp.asarray(0.0), jnp.zeros(2)), kind,
                     delta)
        z_alt, ok_alt, _, _, _ = _minimise(law, z, args_free, int(max_steps), rtol, atol)
        p_alt = _tk_phys(z_alt)
        f_alt = _law_adhesion_jit("tkachenko", p_alt, pts)
        prior_info["free_slope_alternative"] = {
            "slope_x": float(p_alt["slope_x"]), "slope_y": float(p_alt["slope_y"]),
            "rms_percent_of_peak": _rms_percent(f_alt, pts),
            "converged": bool(ok_alt)}
    out = _report(law, names, z, bool(ok), int(nsteps), args, pts, curves, contact, warnings,
                  prior_info, loss)
    out.report["message"] = message
    out.report["log"] = [{"iter": i, "loss": v} for i, v in log]
    return out


def _report(law, names, z, ok, nsteps, args, pts, curves, contact, warnings, prior_info, loss):
    pts_, free, z_fixed, prior, kind, delta = args
    phys = _polach_phys if law == "polach" else _tk_phys
    r, jac = (np.asarray(a) for a in _JAC[law](z, args))
    free_np = np.asarray(free)
    jf = jac[:, free_np]
    m = int(np.sum(np.asarray(pts.weight) > 0)) + (2 if law == "tkachenko" and float(prior[0]) > 0 else 0)
    p_free = int(free_np.sum())
    sigma2 = float(np.sum(r * r)) / max(m - p_free, 1)
    u, s, vt = np.linalg.svd(jf, full_matrices=False)
    # with a coefficient held at its floor, a direction 1e-6 below the largest is null (along
    # it the law does not change): intervals are those with it fixed, and a flag says so
    values = {k: float(v) for k, v in phys(z).items()}
    floored = law == "tkachenko" and any(raw <= 0.0 for d in "xy" for raw in unfloored_ab(values, d))
    keep = s > (1e-6 if floored else 1e-10) * s[0]
    inv = np.where(keep, 1.0 / np.where(keep, s, 1.0) ** 2, 0.0)
    cov_f = (vt.T * inv) @ vt * sigma2
    cov = np.zeros((z.size, z.size))
    idx = np.flatnonzero(free_np)
    cov[np.ix_(idx, idx)] = cov_f
    intervals, std, flags = {}, {}, []
    gn = np.asarray(_natural_jac(law, z))
    # free parameters that move along a dropped (null) direction are not determined: their
    # variance is unbounded, not the 0 of the pseudo-inverse
    null_load = np.zeros(z.size)
    if np.any(~keep):
        null_load[idx] = np.max(np.abs(vt[~keep]), axis=0)
    for i_n, n in enumerate(names):
        g = gn[i_n]
        sd = float(np.sqrt(max(g @ cov @ g, 0.0)))
        if np.any(np.abs(g) * null_load > 1e-3 * np.max(np.abs(g))):
            sd = math.inf
        t = float(_to_natural(n, values[n]))
        std[n] = sd
        if math.isinf(sd):
            kind_n = _NATURAL[n]
            intervals[n] = [0.0, math.inf] if kind_n[0] == "log" else [kind_n[1], kind_n[2]]
        else:
            intervals[n] = [_from_natural(n, t - 1.96 * sd), _from_natural(n, t + 1.96 * sd)]
        kind_n = _NATURAL[n]
        if kind_n[0] == "logit":
            lo, hi = kind_n[1], kind_n[2]
            frac = (values[n] - lo) / (hi - lo)
            if frac < 0.01 or frac > 0.99:
                side = "lower" if frac < 0.01 else "upper"
                flags.append({"parameter": n, "value": values[n], "bound": lo if frac < 0.01 else hi,
                              "side": side})
    if law == "tkachenko":
        for d in "xy":
            for coef, raw in zip("ab", unfloored_ab(values, d)):
                if raw <= 0.0:
                    flags.append({"parameter": f"{coef}_{d}", "value": 0.0, "bound": 0.0,
                                  "side": "lower",
                                  "note": f"the best shape needs {coef}_{d} = {raw:.3g} < 0 "
                                          "(a pole): held at its floor, intervals with it fixed"})
    if law == "polach" and values["k_s"] > 0.99 * values["k_a"]:
        flags.append({"parameter": "k_s", "value": values["k_s"], "bound": values["k_a"],
                      "side": "upper (k_s <= k_a)"})
    for fl in flags:
        warnings.append(f"{fl['parameter']} = {fl['value']:.4g} is at its {fl['side']} bound "
                        f"{fl['bound']:.4g}: " + fl.get("note", "the data do not hold it inside "
                                                        "the range"))
    # directions, named in the physical parameters (natural coordinates)
    directions = []
    for i in range(len(s)):
        vec = {names[j]: float(vt[i, k]) for k, j in enumerate(idx)}
        sd = math.sqrt(sigma2) / float(s[i]) if keep[i] else math.inf
        label = ("identifiable" if sd < 0.02 else "poorly determined") if keep[i] else "unidentifiable"
        directions.append({"singular_value": float(s[i]), "std": sd, "label": label,
                           "combination": combination_label(vec)})
    if law == "polach":
        coeffs = {k: values[k] for k in POLACH_NAMES}
        q_mean = float(np.mean(np.asarray(pts.load)))
        fx, fy = kalker_slopes(contact, q_mean)
        red = 0.5 * (values["k_a"] + values["k_s"])
        g = gn[len(names)]
        red_std = float(np.sqrt(max(g @ cov @ g, 0.0)))
        derived = {"reduction_factor": red, "reduction_std_log": red_std,
                   "slope_x": red * fx, "slope_y": red * fy, "kalker_slope_x": fx,
                   "kalker_slope_y": fy, "load": q_mean}
        derived.update(_polach_shape(values, pts, curves))
    else:
        coeffs = {k: float(v) for k, v in tkachenko_from_physical(
            {k: jnp.asarray(v) for k, v in values.items()}).items()}
        derived = tkachenko_physical(coeffs)
        if prior_info is not None and "load" in prior_info and math.isfinite(prior_info["load"]):
            fx, fy = kalker_slopes(contact, prior_info["load"])
            derived.update({"kalker_slope_x": fx, "kalker_slope_y": fy,
                            "slope_fraction_of_kalker_x": derived["slope_x"] / fx,
                            "slope_fraction_of_kalker_y": derived["slope_y"] / fy})
        for d in "xy":
            if abs(derived[f"peak_{d}"] / values[f"peak_{d}"] - 1) > 0.01:
                warnings.append(f"{d}: the law's peak {derived[f'peak_{d}']:.4f} differs from "
                                f"the coordinate peak_{d} = {values[f'peak_{d}']:.4f} (a floored "
                                "coefficient: the shape asked for has a pole)")
    for d in "xy":
        at = derived[f"at_large_{d}"]
        pk = derived[f"peak_{d}"]
        if at < LARGE_CREEPAGE_FRACTION * pk:
            warnings.append(f"{d}: beyond the data the fitted adhesion falls to {at:.4f} at "
                            f"creepage {CHECK_CREEPAGE} ({100 * at / pk:.0f} % of its peak; "
                            f"below {100 * LARGE_CREEPAGE_FRACTION:.0f} %)")
    warnings.extend(_monotone_warnings(law, values, coeffs, pts))
    f = np.asarray(_law_adhesion_jit(law, {k: jnp.asarray(v) for k, v in values.items()}, pts))
    err = (f - np.asarray(pts.adhesion)) / np.asarray(pts.scale)
    used = ~pts.held_out & (np.asarray(pts.weight) > 0)  # the points fitted
    rms = _rms_percent(f, pts)
    per_curve = {}
    for i, c in enumerate(curves):
        for ax in ("x", "y"):
            sel = (pts.curve == i) & (np.asarray(pts.is_x) == (ax == "x"))
            if not np.any(sel):
                continue
            e = err[sel]
            ho = pts.held_out[sel]
            fit_pts = used[sel]
            name = str(getattr(c, "source", "") or "").replace("\\", "/").split("/")[-1] or str(i)
            key = f"{name}:{ax}"
            if key in per_curve:  # two curves of the same file name
                key = f"{name}[{i}]:{ax}"
            per_curve[key] = {
                "rms_percent_of_peak": (100 * float(np.sqrt(np.mean(e[fit_pts] ** 2)))
                                        if np.any(fit_pts) else None),
                "max_percent_of_peak": (100 * float(np.max(np.abs(e[fit_pts])))
                                        if np.any(fit_pts) else None),
                "held_out_rms_percent_of_peak": (100 * float(np.sqrt(np.mean(e[ho] ** 2)))
                                                 if np.any(ho) else None),
                "n_points": int(np.sum(sel)), "n_held_out": int(np.sum(ho)),
                "load_N": float(np.asarray(pts.load)[sel][0]),
                "speed_m_s": float(np.asarray(pts.speed)[sel][0]),
            }
    held = pts.held_out
    report = {
        "law": law, "loss_function": loss, "converged": ok, "iterations": nsteps,
        "rms_percent_of_peak": rms,
        "held_out_rms_percent_of_peak": (100 * float(np.sqrt(np.mean(err[held] ** 2)))
                                         if np.any(held) else None),
        "parameters": {n: {"value": values[n], "ci95": intervals[n], "std_natural": std[n],
                           "natural_coordinate": _NATURAL[n][0], "free": bool(free_np[i])}
                       for i, n in enumerate(names)},
        "coefficients": coeffs, "derived": derived, "flags": flags, "warnings": list(warnings),
        "creep_stiffness": prior_info, "sigma": math.sqrt(sigma2), "directions": directions,
        "loss": 0.5 * float(np.sum(r * r)), "n_residuals": m,
        "identifiability": {
            "singular_values": [float(x) for x in s], "directions": directions,
            "identifiable": [d["combination"] for d in directions if d["label"] == "identifiable"],
            "not_determined": [d["combination"] for d in directions
                               if d["label"] != "identifiable"]},
        "curves": per_curve,
        "per_unit_load": (law == "tkachenko"),
    }
    return CreepFit(law, values, coeffs, intervals, std, derived, flags, warnings, ok, rms,
                    report)


def _polach_shape(values, pts, curves) -> dict:
    """Peak adhesion, its creepage and the adhesion at creepage 0.5 of the fitted Polach law at
    each curve's load and speed, per direction (the first curve's for the summary keys)."""
    out = {}
    grid = np.geomspace(1e-6, CHECK_CREEPAGE, 3000)
    p = {k: jnp.asarray(v) for k, v in values.items()}
    q0 = float(np.asarray(pts.load)[0])
    v0 = float(np.asarray(pts.speed)[0])
    sel0 = (np.asarray(pts.load) == q0) & (np.asarray(pts.speed) == v0)
    one = {k: (getattr(pts, k)[np.flatnonzero(sel0)[0]]) for k in ("a", "b", "c11", "c22", "G")}
    for d in "xy":
        n = grid.size
        g_pts = CurvePoints(is_x=jnp.full(n, d == "x"), creepage=jnp.asarray(grid),
                            adhesion=jnp.zeros(n), weight=jnp.ones(n), scale=jnp.ones(n),
                            load=jnp.full(n, q0), speed=jnp.full(n, v0),
                            **{k: jnp.full(n, one[k]) for k in one},
                            curve=jnp.zeros(n, int), held_out=jnp.zeros(n, bool))
        f = np.asarray(_law_adhesion_jit("polach", p, g_pts))
        i = int(np.argmax(f))
        out.update({f"peak_{d}": float(f[i]), f"eps_peak_{d}": float(grid[i]),
                    f"at_large_{d}": float(f[-1])})
    out["shape_at"] = {"load_N": q0, "speed_m_s": v0}
    return out


def _monotone_warnings(law, values, coeffs, pts) -> list[str]:
    """A warning per direction where the fitted curve rises again after its peak (to 0.5)."""
    out = []
    grid = np.geomspace(1e-6, CHECK_CREEPAGE, 3000)
    if law == "tkachenko":
        curves = _tk_curves_np(coeffs, grid)
    else:
        return out  # Polach's bracket is monotone for k_s <= k_a; μ(w) falls monotonically
    for d, f in curves.items():
        i = int(np.argmax(f))
        after = f[i:]
        rise = np.max(after - np.minimum.accumulate(after)) if after.size > 1 else 0.0
        if rise > 1e-3 * f[i]:
            out.append(f"{d}: the fitted curve rises again after its peak (by {rise:.4f} before "
                       f"creepage {CHECK_CREEPAGE}): not an adhesion curve beyond the data")
    return out
