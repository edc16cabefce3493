"""Creep-law fits in physical terms (wheelrail.analysis.creep_fit, issue 14): Polach's own
parameters with intervals that cover the truth, Tkachenko's law in physical coordinates with
its creep stiffness tied, loads and speeds, robust losses, held-out points, and the command.

The synthetic curves come from Polach's model (wheelrail.contact.polach, checked against the
paper's formula in test_polach.py) on the creepage grid of the bundled reference curves, with
Gaussian noise of 1 % of each curve's peak; every test is seeded."""

from __future__ import annotations

import json
import tomllib

import numpy as np
import pytest

import wheelrail as wr
from wheelrail.analysis import creep_fit as cf
from wheelrail.contact.polach import PolachLaw, adhesion_curve
from wheelrail.io.curves import AdhesionCurve, write_adhesion_curve

GRID = np.concatenate([np.linspace(0.0, 0.02, 41), np.linspace(0.025, 0.2, 36)])
CONTACT = cf.CurveContact(wheel_radius=0.525, rail_head_radius=0.3)
#: five parameter sets from dry to wet. Polach's dry set has k_a = 1.00, on the bound of the
#: vehicle format (0 < k_s <= k_a <= 1); 0.95 keeps it inside so that an interval can cover it
SETS = {
    "dry": dict(k_a=0.95, k_s=0.40, mu0=0.55, A=0.40, B=0.60),
    "between 1": dict(k_a=0.80, k_s=0.30, mu0=0.48, A=0.40, B=0.50),
    "new user's case": dict(k_a=0.60, k_s=0.25, mu0=0.42, A=0.45, B=0.35),
    "between 3": dict(k_a=0.45, k_s=0.15, mu0=0.36, A=0.40, B=0.30),
    "wet": dict(k_a=0.30, k_s=0.10, mu0=0.30, A=0.40, B=0.20),   # Polach's wet set
}
USER = SETS["new user's case"]


def truth(P, load, speed):
    return PolachLaw.from_contact(**P, wheel_load=load, r_wheel=CONTACT.wheel_radius,
                                  r_rail_head=CONTACT.rail_head_radius, speed_ref=speed)


def synthetic(P, load=100e3, speed=10.0, seed=0, noise=0.01, grid=GRID, source=""):
    """x and y curves of Polach's law with Gaussian noise of ``noise`` × the peak."""
    law = truth(P, load, speed)
    rng = np.random.default_rng(seed)
    d, s, a = [], [], []
    for ax in "xy":
        clean = np.asarray(adhesion_curve(law, grid, direction=ax))
        d += [ax] * grid.size
        s.append(grid)
        a.append(clean + noise * clean.max() * rng.standard_normal(grid.size))
    return AdhesionCurve(np.array(d), np.concatenate(s), np.concatenate(a), np.ones(len(d)),
                         source=source, wheel_load=load, speed=speed)


def test_polach_intervals_cover_the_truth():
    """20 seeded noisy repetitions of each of the five sets: every parameter's 95 % interval
    holds the truth in at least 18 of 20 (90 %). (For a true 95 % interval, 18 or more of 20
    happens with probability 0.92 per cell; measured here: 18-20 in every cell.)"""
    table = {}
    for name, P in SETS.items():
        hits = dict.fromkeys(P, 0)
        for seed in range(20):
            r = cf.fit_creep_law([synthetic(P, seed=1000 + seed)], [100e3], [10.0], CONTACT,
                                 law="polach")
            assert r.converged, (name, seed, r.report["message"])
            for k, v in P.items():
                lo, hi = r.intervals[k]
                hits[k] += lo <= v <= hi
        table[name] = hits
    bad = {n: {k: h for k, h in hits.items() if h < 18} for n, hits in table.items()}
    assert not any(bad.values()), table


def test_polach_slope_is_kalker_times_mean_reduction():
    """The fitted creep stiffness per unit load is Kalker's f11/Q × (k_a + k_s)/2 (Polach's
    initial slope), within 2 % of the truth's on the new user's curve."""
    r = cf.fit_creep_law([synthetic(USER, seed=1)], [100e3], [10.0], CONTACT, law="polach")
    fx, fy = (float(v) / 100e3 for v in truth(USER, 100e3, 10.0).slopes())
    assert r.derived["slope_x"] == pytest.approx(fx, rel=0.02)
    assert r.derived["slope_y"] == pytest.approx(fy, rel=0.02)
    kx, _ = cf.kalker_slopes(CONTACT, 100e3)
    assert r.derived["kalker_slope_x"] == pytest.approx(kx)
    assert r.rms_percent < 1.2  # noise 1 %


def test_polach_one_fit_at_two_loads_and_two_speeds():
    """Curves at 80 and 120 kN, 10 and 30 m/s, fitted at once: the load enters through the
    Hertz ellipse (creep stiffness per unit load ∝ Q^(-1/3)), the speed through the slip
    velocity; one parameter set reproduces all four at the noise level and its intervals hold
    the truth. Tkachenko's law, per unit load and independent of speed, cannot."""
    curves, loads, speeds = [], [], []
    for i, (q, v) in enumerate([(80e3, 10.0), (120e3, 10.0), (80e3, 30.0), (120e3, 30.0)]):
        curves.append(synthetic(USER, q, v, seed=40 + i, source=f"c{i}.csv"))
        loads.append(q)
        speeds.append(v)
    r = cf.fit_creep_law(curves, loads, speeds, CONTACT, law="polach")
    for k, v in USER.items():  # one realisation: within 3 standard deviations (coverage of
        lo, hi = r.intervals[k]  # the 95 % intervals is the test above)
        mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
        assert abs(v - mid) <= 1.53 * half, (k, v, lo, hi)
    per = {k: c["rms_percent_of_peak"] for k, c in r.report["curves"].items()}
    assert len(per) == 8 and max(per.values()) < 1.3, per
    # the scaling itself: the fitted law's stiffness per unit load at 80 and 120 kN
    pts = cf.curve_points(curves[:2], loads[:2], speeds[:2], CONTACT)
    small = np.asarray(pts.creepage) == GRID[1]
    f = np.asarray(cf.law_adhesion("polach", {k: np.asarray(v) for k, v in r.values.items()},
                                   pts))[small & np.asarray(pts.is_x)]
    assert f[0] / f[1] == pytest.approx((80 / 120) ** (-1 / 3), rel=0.01)
    tk = cf.fit_creep_law(curves, loads, speeds, CONTACT, law="tkachenko",
                          creep_stiffness="free")
    assert tk.rms_percent > 2 * r.rms_percent, (tk.rms_percent, r.rms_percent)


def test_tkachenko_physical_coordinates_round_trip():
    """The map physical → coefficients is exact where the peak conditions need no floor:
    the law's own slope, peak and creepage at the peak are the coordinates."""
    p = {"slope_x": 80.0, "peak_x": 0.35, "eps_peak_x": 0.03, "g_x": 1.2, "u_x": 0.1,
         "slope_y": 70.0, "peak_y": 0.33, "eps_peak_y": 0.035, "g_y": 0.9, "u_y": 0.1}
    for d in "xy":
        a, b = cf.unfloored_ab(p, d)
        assert a > 0 and b > 0
    c = cf.tkachenko_from_physical({k: np.asarray(v) for k, v in p.items()})
    assert float(c["dx"]) == 1.0 and float(c["dy"]) == 1.0
    back = cf.tkachenko_physical(c)
    for k, v in p.items():
        # peak, its creepage and u from a grid of 6000 points (relative step 2.4e-3)
        tol = {"slope": 1e-9, "g": 1e-12, "peak": 1e-6}.get(k[:-2], 3e-3)
        assert back[k] == pytest.approx(v, rel=tol), k
    law = wr.TkachenkoLaw(**{k: np.asarray(float(c[k])) for k in wr.TKACHENKO_KEYS})
    assert float(law.kx(np.asarray(0.03))) == pytest.approx(1.0, rel=1e-6)  # max k_x = 1


def test_tkachenko_default_gets_the_creep_stiffness_right():
    """The new user's case (Polach kA 0.6, kS 0.25, μ0 0.42, A 0.45, B 0.35; 100 kN, 10 m/s,
    1 % noise) with the defaults: the creep stiffness comes within 5 % of the truth's (it was
    40-48 % too high), the coefficient the shape pushes below zero is flagged, and the report
    gives the free-slope alternative (slope far off, lower RMS): the trade-off."""
    c = synthetic(USER, seed=1)
    r = cf.fit_creep_law([c], [100e3], [10.0], CONTACT, law="tkachenko")
    assert r.converged and r.report["creep_stiffness"]["mode"] == "polach"
    fx, fy = (float(v) / 100e3 for v in truth(USER, 100e3, 10.0).slopes())
    assert r.derived["slope_x"] == pytest.approx(fx, rel=0.05)
    assert r.derived["slope_y"] == pytest.approx(fy, rel=0.05)
    alt = r.report["creep_stiffness"]["free_slope_alternative"]
    assert alt["slope_x"] > 1.3 * fx and alt["rms_percent_of_peak"] < r.rms_percent
    # measured trade-off: slope held, RMS 3.8 % of the peak; free, 1.4 % with the slope +49 %
    assert 3.0 < r.rms_percent < 4.5 and 1.0 < alt["rms_percent_of_peak"] < 2.0
    assert any(f["parameter"] == "a_x" for f in r.flags), r.flags
    assert any("a_x" in w for w in r.warnings)
    grid = np.geomspace(1e-6, 0.5, 20000)
    tx = np.asarray(adhesion_curve(truth(USER, 100e3, 10.0), grid, direction="x"))
    assert r.derived["peak_x"] == pytest.approx(tx.max(), rel=0.03)


def test_tkachenko_free_slope_warns():
    r = cf.fit_creep_law([synthetic(USER, seed=2)], [None], [None], CONTACT, law="tkachenko")
    assert r.report["creep_stiffness"]["mode"] == "free"
    assert any("creep stiffness free" in w for w in r.warnings)


def test_kalker_prior_pulls_towards_its_value():
    """creep_stiffness = "kalker" with a prior of 5 %: the slope lies between the free fit's
    and the prior's; held (std 0), it is the prior exactly."""
    c = synthetic(USER, seed=3)
    kx, _ = cf.kalker_slopes(CONTACT, 100e3)
    held = cf.fit_creep_law([c], [100e3], [10.0], CONTACT, creep_stiffness="kalker",
                            kalker_factor=0.425)
    assert held.derived["slope_x"] == pytest.approx(0.425 * kx, rel=1e-9)
    prior = cf.fit_creep_law([c], [100e3], [10.0], CONTACT, creep_stiffness="kalker",
                             kalker_factor=0.425, kalker_factor_std=0.05)
    free = prior.report["creep_stiffness"]["free_slope_alternative"]["slope_x"]
    assert 0.425 * kx < prior.derived["slope_x"] < free


def test_robust_loss_resists_outliers_and_held_out_points_are_scored():
    """Five points of the rise pushed up by 30 % of the peak: Huber's loss recovers k_a within
    its interval, the plain least squares does not get closer. Points outside fit_creepage are
    held out and their error is reported."""
    c = synthetic(USER, seed=4)
    a = c.adhesion.copy()
    idx = np.arange(5, 30, 5)
    a[idx] += 0.3 * a.max()
    bad = AdhesionCurve(c.direction, c.creepage, a, c.weight, wheel_load=100e3, speed=10.0)
    l2 = cf.fit_creep_law([bad], [100e3], [10.0], CONTACT, law="polach")
    hub = cf.fit_creep_law([bad], [100e3], [10.0], CONTACT, law="polach", loss="huber",
                           loss_scale=0.02)
    assert abs(hub.values["k_a"] - USER["k_a"]) < abs(l2.values["k_a"] - USER["k_a"])
    assert abs(hub.values["k_a"] / USER["k_a"] - 1) < 0.05
    cv = cf.fit_creep_law([c], [100e3], [10.0], CONTACT, law="polach", fit_creepage=[0.0, 0.05])
    # fitted on 0...0.05, the fall of the friction (A, B) is barely seen: the held-out points
    # (0.05...0.2) show it, 7.6 % of the peak against 0.9 % inside (measured)
    held = cv.report["held_out_rms_percent_of_peak"]
    assert held is not None and held > 3 * cv.rms_percent, (held, cv.rms_percent)
    assert sum(v["n_held_out"] for v in cv.report["curves"].values()) == 2 * 30


def _config(tmp_path, body, curve=None):
    c = curve or synthetic(USER, seed=1)
    write_adhesion_curve(tmp_path / "user.csv", c.direction, c.creepage, c.adhesion,
                         meta={"wheel_load": "100 kN", "speed": "36 km/h",
                               "origin": "synthetic, Polach, 1 % noise"})
    p = tmp_path / "fit.toml"
    p.write_text('[fit]\nvehicle = "loco_2te116_worn"\n' + body
                 + '\n[contact]\nwheel_radius = "525 mm"\n[quasi_static]\ncurves = ["user.csv"]\n')
    return p


def test_cli_fit_polach_writes_a_polach_vehicle(tmp_path, capsys):
    from wheelrail.cli import main

    cfg = _config(tmp_path, 'law = "polach"\n')
    out = tmp_path / "fitted.toml"
    rc = main(["fit", str(cfg), "--out", str(out), "--plot", str(tmp_path / "fit.png"),
               "--quiet"])
    text = capsys.readouterr().out
    assert rc == 0, text
    assert "k_a" in text and "linear critical speed of the vehicle" in text
    model = wr.load_vehicle(out)
    assert isinstance(model.creep, PolachLaw)
    rep = json.loads(out.with_suffix(".report.json").read_text())
    assert float(model.creep.k_a) == pytest.approx(rep["parameters"]["k_a"]["value"])
    for k, v in USER.items():
        lo, hi = rep["parameters"][k]["ci95"]
        assert lo <= v <= hi
    cs = rep["critical_speed"]
    assert cs["before"]["speed_m_s"] == pytest.approx(31.83, abs=0.05)  # the bundled law's
    assert cs["after"]["speed_m_s"] is not None
    creep = out.read_text().split("[creep]")[1].split("[flange]")[0]
    assert "user.csv at 100 kN, 10 m/s" in creep and "Polach" in creep and "RMS error" in creep
    assert "Levenberg-Marquardt" in creep and "Tkachenko's law fitted to Polach" not in creep
    assert tomllib.loads(out.read_text())["creep"]["law"] == "polach"
    assert (tmp_path / "fit.png").stat().st_size > 10_000


def test_cli_fit_default_is_physical_with_the_stiffness_held(tmp_path, capsys):
    from wheelrail.cli import main

    cfg = _config(tmp_path, "critical_speed = false\n")
    out = tmp_path / "fitted.toml"
    rc = main(["fit", str(cfg), "--out", str(out), "--quiet"])
    text = capsys.readouterr().out
    assert rc == 0, text
    rep = json.loads(out.with_suffix(".report.json").read_text())
    assert rep["coordinates"] == "physical" and rep["creep_stiffness"]["mode"] == "polach"
    fx = float(truth(USER, 100e3, 10.0).slopes()[0]) / 100e3
    assert rep["derived"]["slope_x"] == pytest.approx(fx, rel=0.05)
    assert rep["flags"] and "AT BOUND" not in text and "a_x = 0 is at its lower bound" in text
    law = wr.load_vehicle(out).creep
    assert isinstance(law, wr.TkachenkoLaw)
    slope = float(law.psi0 * law.dx / (law.cx * law.ex))
    assert slope == pytest.approx(rep["derived"]["slope_x"], rel=1e-8)


@pytest.mark.parametrize("body,frag", [
    ('law = "polach"\ncoordinates = "coefficients"\n', "[fit] law"),
    ('loss = "tukey"\n', "[fit] loss"),
    ('fit_creepage = [0.1, 0.05]\n', "[fit] fit_creepage"),
    ('law = "polach"\ncreep_stiffness = "kalker"\n', "[fit] creep_stiffness"),
    ('law = "polach"\nfree = ["cx"]\n', "[fit] law"),
    ('nonlinear_critical_speed = 1\n', "[fit] nonlinear_critical_speed"),
    ('critical_speed = false\nnonlinear_critical_speed = true\n', "needs critical_speed"),
])
def test_fit_config_physical_keys_refused(tmp_path, capsys, body, frag):
    from wheelrail.cli import main

    cfg = _config(tmp_path, body)
    out = tmp_path / "fitted.toml"
    rc = main(["fit", str(cfg), "--out", str(out), "--quiet"])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and err.count("\n") == 0 and frag in err, err
    assert not out.exists()


def test_polach_needs_load_and_speed(tmp_path, capsys):
    from wheelrail.cli import main

    c = synthetic(USER, seed=1)
    write_adhesion_curve(tmp_path / "bare.csv", c.direction, c.creepage, c.adhesion)
    p = tmp_path / "fit.toml"
    p.write_text('[fit]\nlaw = "polach"\n[quasi_static]\ncurves = ["bare.csv"]\n')
    rc = main(["fit", str(p), "--out", str(tmp_path / "f.toml"), "--quiet"])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and "bare.csv" in err and "wheel_load" in err and "speed" in err, err


def test_tkachenko_slope_is_the_laws_own_derivative():
    """The coordinate slope_x against a central difference of the law's adhesion at 1e-4
    creepage (g > 1, so the law is linear to O(ε) there and the smooth |ε| is negligible)."""
    p = {"slope_x": 80.0, "peak_x": 0.35, "eps_peak_x": 0.03, "g_x": 1.6, "u_x": 0.1,
         "slope_y": 70.0, "peak_y": 0.33, "eps_peak_y": 0.035, "g_y": 1.4, "u_y": 0.1}
    c = cf.tkachenko_from_physical({k: np.asarray(v) for k, v in p.items()})
    law = wr.TkachenkoLaw(**{k: np.asarray(float(c[k])) for k in wr.TKACHENKO_KEYS})
    h = 1e-7
    for d, k in (("x", law.kx), ("y", law.ky)):
        slope = float(c["psi0"]) * (float(k(np.asarray(h))) - float(k(np.asarray(-h)))) / (2 * h)
        assert slope == pytest.approx(p[f"slope_{d}"], rel=1e-3), d


def test_cauchy_loss_with_held_out_points_stays_finite():
    """Held-out points have residual 0: the robust transforms must keep the Jacobian finite."""
    r = cf.fit_creep_law([synthetic(USER, seed=5)], [100e3], [10.0], CONTACT, law="polach",
                         loss="cauchy", fit_creepage=[0.0, 0.1])
    assert r.converged and np.isfinite(r.rms_percent)
    assert all(np.isfinite(v) for v in r.values.values())
    assert abs(r.values["k_a"] / USER["k_a"] - 1) < 0.05


def test_one_direction_only_and_negative_creepages():
    """Curves with x data only: the y law follows x with Kalker's c22/c11 on the slope, and a
    warning says so. Creepages and adhesions mirrored to negative values give the same fit
    (the laws are odd)."""
    c = synthetic(USER, seed=6)
    sel = c.direction == "x"
    cx = AdhesionCurve(c.direction[sel], c.creepage[sel], c.adhesion[sel], c.weight[sel],
                       wheel_load=100e3, speed=10.0)
    r = cf.fit_creep_law([cx], [100e3], [10.0], CONTACT)
    assert any("no y data" in w for w in r.warnings)
    _, _, c11, c22, _ = CONTACT.ellipse(100e3)
    assert r.values["slope_y"] / r.values["slope_x"] == pytest.approx(c22 / c11, rel=1e-9)
    assert r.values["peak_y"] == pytest.approx(r.values["peak_x"], rel=1e-12)
    neg = AdhesionCurve(cx.direction, -cx.creepage, -cx.adhesion, cx.weight,
                        wheel_load=100e3, speed=10.0)
    for law in ("polach", "tkachenko"):
        a = cf.fit_creep_law([cx], [100e3], [10.0], CONTACT, law=law)
        b = cf.fit_creep_law([neg], [100e3], [10.0], CONTACT, law=law)
        for k in a.values:
            assert b.values[k] == pytest.approx(a.values[k], rel=1e-6, abs=1e-9), (law, k)


def test_kalker_needs_the_load_only():
    c = synthetic(USER, seed=7)
    r = cf.fit_creep_law([c], [100e3], [None], CONTACT, creep_stiffness="kalker",
                         kalker_factor=0.425)
    kx, _ = cf.kalker_slopes(CONTACT, 100e3)
    assert r.values["slope_x"] == pytest.approx(0.425 * kx, rel=1e-9)


@pytest.mark.parametrize("body,argv,frag", [
    ('law = "polach"\n', ["--method", "adam"], "method adam"),
    ('coordinates = "physical"\nmethod = "lbfgs"\n', [], "method lbfgs"),
])
def test_physical_fits_refuse_other_optimisers(tmp_path, capsys, body, argv, frag):
    from wheelrail.cli import main

    cfg = _config(tmp_path, body)
    rc = main(["fit", str(cfg), "--out", str(tmp_path / "f.toml"), "--quiet", *argv])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and frag in err and err.count("\n") == 0, err


def test_replace_toml_section_keeps_arrays_and_the_next_sections_comments():
    from wheelrail.io.fit_config import replace_toml_section

    text = ('[geometry]\nr0 = 0.46\n\n[creep]\nlaw = "tkachenko"\nx = [\n  [0.0, 1.0],\n]\n'
            "# about the flange\n[flange]\nf0 = 0.25\n")
    out = replace_toml_section(text, "creep", "# new\nlaw = \"polach\"\n")
    doc = tomllib.loads(out)
    assert doc["creep"] == {"law": "polach"} and doc["flange"]["f0"] == 0.25
    assert "# about the flange\n[flange]" in out and doc["geometry"]["r0"] == 0.46
    assert tomllib.loads(replace_toml_section("[a]\nb = 1\n", "creep", "law = \"x\"\n"))[
        "creep"] == {"law": "x"}
