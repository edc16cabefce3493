"""Identification: fits of Tkachenko's law (eqs. 1-3) and f0 to reference curves.

Three layers: against references (Polach's curves, the shipped defaults, a twin experiment),
gradient checks of the dynamic loss against central finite differences, and invariants (the
exact symmetries of the law are null directions of every Jacobian; gauge normalisation leaves
the curves unchanged)."""

from __future__ import annotations

import json
import sys
import tomllib
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import wheelrail as wr
from wheelrail.analysis import identification as idf
from wheelrail.io.curves import TimeHistory, load_adhesion_curve, load_time_history
from wheelrail.io.fit_config import FitConfigError, load_fit_config, update_toml_values
from wheelrail.jobs.fit import run_fit_config

ROOT = Path(__file__).resolve().parents[1]
REF = ROOT / "src" / "wheelrail" / "data" / "reference_curves"
CFG = ROOT / "identification" / "configs"
sys.path.insert(0, str(ROOT / "identification"))


# ------------------------------------------------------------------ reference data and defaults

def test_shipped_polach_curves_are_the_model():
    from make_reference_curves import curves

    for name, (d, s, a, _) in curves().items():
        c = load_adhesion_curve(REF / f"polach_{name}.csv")
        assert np.array_equal(c.direction, d)
        np.testing.assert_allclose(c.creepage, s, atol=1e-12)
        np.testing.assert_allclose(c.adhesion, a, rtol=1e-10, atol=1e-12)
        assert "polach" in c.meta["origin"].lower() and "licence" in c.meta


@pytest.fixture(scope="module")
def dry_fit(tmp_path_factory):
    cfg = load_fit_config(CFG / "polach_dry.toml")
    out = tmp_path_factory.mktemp("fit") / "dry.toml"
    return cfg, run_fit_config(cfg, out, plot=out.with_suffix(".png"), progress=False), out


def test_polach_dry_fit_within_two_percent_and_shipped(dry_fit):
    cfg, rep, out = dry_fit
    for key in ("polach_dry.csv:x", "polach_dry.csv:y"):
        assert rep["errors"][key]["rms_percent_of_peak"] <= 2.0, rep["errors"]
    assert rep["converged"], rep["message"]
    # the shipped defaults are this fit (identification/fit_polach_defaults.py): compared as
    # curves, since undetermined coefficients (a_x, a_y -> 0) may drift with round-off
    shipped = tomllib.loads((ROOT / "src" / "wheelrail" / "data" / "vehicles" / "loco_2te116_worn.toml").read_text())["creep"]
    fits = json.loads((REF / "tkachenko_fits.json").read_text())["fits"]
    eps = jnp.linspace(0.0, 0.2, 401)
    for source in (shipped, fits["dry"]["coefficients"]):
        for ax in ("kx", "ky"):
            a = source["psi0"] * getattr(idf.law_from(source), ax)(eps)
            b = rep["fitted"]["psi0"] * getattr(idf.law_from(rep["fitted"]), ax)(eps)
            np.testing.assert_allclose(np.asarray(a), np.asarray(b), atol=1e-4 * 0.4)
    # outputs: a loadable vehicle with the fitted law, a report, a log and a figure
    model = wr.load_vehicle(out)
    assert float(model.creep.cx) == pytest.approx(rep["fitted"]["cx"], rel=1e-9)
    report = json.loads(out.with_suffix(".report.json").read_text())
    assert report["identifiability"]["singular_values"] == sorted(
        report["identifiability"]["singular_values"], reverse=True)
    assert out.with_suffix(".log.csv").read_text().startswith("iter,loss,")
    assert out.with_suffix(".png").stat().st_size > 10_000


def test_polach_wet_fit_within_two_percent(tmp_path):
    cfg = load_fit_config(CFG / "polach_wet.toml")
    rep = run_fit_config(cfg, tmp_path / "wet.toml", progress=False)
    for key, err in rep["errors"].items():
        assert err["rms_percent_of_peak"] <= 2.0, (key, err)
    assert rep["fitted"]["psi0"] == pytest.approx(0.2234, abs=0.005)  # Ψ0 = peak adhesion


# ------------------------------------------------------------------ gauge and identifiability

def test_known_symmetries_are_null_directions(dry_fit):
    _, rep, _ = dry_fit
    g = rep["gauge_check"]
    for label, resid in g["symmetries"].items():
        assert resid < 1e-12, (label, resid)
    assert g["n_null"] >= 3


def test_gauge_normalisation_keeps_the_curves(dry_fit):
    _, rep, _ = dry_fit
    v0, v1 = rep["fitted_in_fit_gauge"], rep["fitted"]
    eps = jnp.linspace(-0.3, 0.3, 601)
    for ax in ("kx", "ky"):
        k0 = v0["psi0"] * getattr(idf.law_from(v0), ax)(eps)
        k1 = v1["psi0"] * getattr(idf.law_from(v1), ax)(eps)
        np.testing.assert_allclose(np.asarray(k1), np.asarray(k0), rtol=1e-12, atol=1e-15)
    assert v1["dx"] == 1.0 and v1["dy"] == 1.0
    kmax = float(jnp.max(idf.law_from(v1).kx(jnp.geomspace(1e-6, 0.5, 4000))))
    assert kmax == pytest.approx(1.0, abs=1e-12)


def test_report_statistics_are_consistent(dry_fit):
    _, rep, _ = dry_fit
    ident = rep["identifiability"]
    corr = np.asarray(ident["correlation"])
    finite = np.isfinite([ident["parameters"][n]["std_log"] for n in ident["names"]])
    sub = corr[np.ix_(finite, finite)]
    np.testing.assert_allclose(sub, sub.T, atol=1e-12)
    np.testing.assert_allclose(np.diag(sub), 1.0, atol=1e-9)
    for n, p in ident["parameters"].items():
        lo, hi = p["ci95"]
        assert lo <= p["value"] <= hi
    labels = {d["label"] for d in ident["directions"]}
    assert "identifiable" in labels
    # a_x and a_y went to ~0: the curves do not need the ε² term; the report says so
    assert any("ax" in c for c in ident["not_determined"])


def _tkachenko_curve(values, eps):
    law = idf.law_from(values)
    d = np.repeat(np.array(["x", "y"]), eps.size)
    adh = np.concatenate([np.asarray(values["psi0"] * law.kx(eps)),
                          np.asarray(values["psi0"] * law.ky(eps))])
    return type("C", (), {"direction": d, "creepage": np.concatenate([eps, eps]),
                          "adhesion": adh, "weight": np.ones(2 * eps.size)})()


TRUE_QS = {"psi0": 0.3, "ax": 0.5, "bx": 2.0, "cx": 0.01, "dx": 1.0, "ex": 0.3, "gx": 1.2,
           "ay": 0.8, "by": 2.5, "cy": 0.012, "dy": 1.0, "ey": 0.25, "gy": 1.1}


@pytest.mark.parametrize("method,steps", [("lm", 300), ("lbfgs", 500), ("adam", 4000)])
def test_optimisers_recover_a_known_law(method, steps):
    """Data made by Tkachenko's law itself: LM and L-BFGS recover the curves to 1e-6 of the
    peak; Adam (first order) to 1e-3. Start: every free coefficient 30 % off."""
    eps = jnp.asarray(np.concatenate([np.linspace(0, 0.02, 41), np.linspace(0.025, 0.2, 36)]))
    data = idf.quasi_static_data([_tkachenko_curve(TRUE_QS, eps)])
    fn = lambda v: idf.quasi_static_residuals(v, data)  # noqa: E731
    start = {k: (v * 1.3 if k not in idf.GAUGE_FIXED else v) for k, v in TRUE_QS.items()}
    space = idf.default_space(start, dynamic=False)
    res = idf.fit(fn, space, start, method=method, max_steps=steps, progress=False,
                  learning_rate=0.02)
    r = np.asarray(fn(res.values))
    rms = float(np.sqrt(np.mean(r ** 2)))
    assert rms < (1e-6 if method != "adam" else 1e-3), (method, rms, res.message)
    assert len(res.log) >= 1 and "loss" in res.log[0]


# ------------------------------------------------------------------ dynamic loss

@pytest.fixture(scope="module")
def twin_short():
    """The twin-experiment histories cut to their first 1 s (three speeds)."""
    model = wr.bundled_vehicle("loco_2te116_worn")
    hs = [_first_seconds(load_time_history(REF / f"twin_worn_{v}ms.csv"), 1.0)
          for v in (10, 20, 30)]
    return model, idf.dynamic_data(model, hs, dt=1e-3)


def _first_seconds(h, t_end):
    """A time history cut to ``t <= t_end``."""
    n = int(np.searchsorted(h.t, t_end)) + 1
    return TimeHistory(t=h.t[:n], signals={k: s[:n] for k, s in h.signals.items()},
                       weights={k: w[:n] for k, w in h.weights.items()}, mask=h.mask[:n],
                       speed=h.speed, meta=h.meta, source=h.source, units=h.units)


def test_dynamic_loss_gradient_matches_finite_differences(twin_short):
    model, data = twin_short
    base = idf.model_parameters(model)
    names = ("cx", "ey", "f0")

    def loss(lp, adjoint):
        v = {k: jnp.asarray(x) for k, x in base.items()}
        for i, n in enumerate(names):
            v[n] = jnp.exp(lp[i])
        r = idf.dynamic_residuals(v, model, data.with_adjoint(adjoint))
        return 0.5 * jnp.sum(r * r)

    lp0 = jnp.log(jnp.asarray([base[n] for n in names]))
    g_rev = np.asarray(jax.jit(jax.grad(lambda p: loss(p, "reverse")))(lp0))
    g_fwd = np.asarray(jax.jit(jax.jacfwd(lambda p: loss(p, "forward")))(lp0))
    f = jax.jit(lambda p: loss(p, "forward"))
    h = 1e-6
    g_fd = np.array([(float(f(lp0.at[i].add(h))) - float(f(lp0.at[i].add(-h)))) / (2 * h)
                     for i in range(len(names))])
    scale = np.max(np.abs(g_fd))
    np.testing.assert_allclose(g_fwd, g_fd, rtol=1e-5, atol=1e-5 * scale)
    np.testing.assert_allclose(g_rev, g_fd, rtol=1e-5, atol=1e-5 * scale)


def test_fit_of_three_speeds_traces_once(twin_short, monkeypatch):
    """LM over a three-speed dynamic problem: the solves are vmapped (one trace for all
    speeds); a second fit with the same residual function and free set, from another start
    and for more iterations, traces nothing: its initialisation and step are compiled."""
    model, data = twin_short
    calls = []
    orig = idf.simulate_signals

    def counting(m, d):
        calls.append(d.speeds.shape)
        return orig(m, d)

    monkeypatch.setattr(idf, "simulate_signals", counting)
    start = idf.model_parameters(model)
    space = idf.default_space(start, True, free=["cx", "f0"])
    fn = lambda v: idf.dynamic_residuals(v, model, data)  # noqa: E731
    r2 = idf.fit(fn, space, start, method="lm", max_steps=2, progress=False)
    n2 = len(calls)
    assert n2 >= 2  # the initialisation and the step
    start6 = {**start, "cy": start["cy"] * 1.01}  # other fixed values: arrays, no recompile
    space6 = idf.default_space(start6, True, free=["cx", "f0"])
    r6 = idf.fit(fn, space6, start6, method="lm", max_steps=6, progress=False)
    assert len(calls) == n2, calls
    assert all(shape == (3,) for shape in calls)
    assert r6.n_iter > r2.n_iter and np.isfinite(r6.loss)


def test_failed_solve_is_masked_not_nan(twin_short):
    import dataclasses

    model, data = twin_short
    starved = dataclasses.replace(data, max_steps=50)  # cannot reach t = 1 s with dt = 1 ms
    vals = {k: jnp.asarray(v) for k, v in idf.model_parameters(model).items()}
    rev = starved.with_adjoint("reverse")

    def loss(c):
        r, ok = idf.dynamic_residuals({**vals, "cx": c}, model, rev, with_ok=True)
        return 0.5 * jnp.sum(r ** 2), (r, ok)

    # residuals, mask and gradient from one compiled program (run eagerly, every
    # post-processing op would compile alone)
    (_, (r, ok)), g = jax.jit(jax.value_and_grad(loss, has_aux=True))(vals["cx"])
    assert not bool(np.any(np.asarray(ok)))
    assert np.all(np.asarray(r) == 0.0)
    assert np.isfinite(float(g))


@pytest.mark.slow
def test_twin_experiment_recovers_truth(tmp_path):
    """Twin experiment on 1 %-noise synthetic histories at 10, 20, 30 m/s (their first 1.5 s,
    which keeps the test short: 15 LM iterations): LM on (c_x, c_y, f0) from the shipped
    defaults recovers f0 within 3 % and c_x, c_y within 5 % (measured: within 0.1 %); the
    report calls the three identifiable and the gauge check confirms the exact symmetries."""
    truth = json.loads((REF / "twin_truth.json").read_text())["truth"]
    cfg = load_fit_config(CFG / "twin_worn.toml")
    cfg["histories"] = [_first_seconds(h, 1.5) for h in cfg["histories"]]
    cfg["dynamic"] = idf.dynamic_data(cfg["model"], cfg["histories"],
                                      signals=cfg["dynamic"].signals, dt=cfg["dynamic"].dt)
    cfg["stages"] = []
    cfg["space"] = idf.default_space(cfg["start"], True, free=["cx", "cy", "f0"])
    cfg["max_steps"] = 40
    rep = run_fit_config(cfg, tmp_path / "twin.toml", progress=False)
    fit = rep["fitted_in_fit_gauge"]
    assert abs(fit["f0"] / truth["f0"] - 1) < 0.03, fit["f0"]
    for k in ("cx", "cy"):
        assert abs(fit[k] / truth[k] - 1) < 0.05, (k, fit[k], truth[k])
    assert rep["loss"] < 1.2 * 0.5 * rep["n_residuals"] * rep["rms_residual"] ** 2 + 1e-9
    assert sorted(rep["identifiability"]["parameters"]) == ["cx", "cy", "f0"]
    assert not rep["identifiability"]["not_determined"], rep["identifiability"]["not_determined"]
    sym = rep["gauge_check"]["symmetries"]
    assert sym and max(sym.values()) < 1e-8, sym


# ------------------------------------------------------------------ configuration and files

def test_update_toml_values_keeps_comments():
    text = "[creep]\nlaw = \"tkachenko\"\npsi0 = 0.25   # dry\nax = 1.0\n\n[flange]\nf0 = 0.2 # c\n"
    out = update_toml_values(text, "creep", {"psi0": 0.4, "bx": 3.0})
    doc = tomllib.loads(out)
    assert doc["creep"]["psi0"] == 0.4 and doc["creep"]["bx"] == 3.0
    assert doc["flange"]["f0"] == 0.2
    assert "# dry" in out and "# c" in out
    out2 = update_toml_values(out, "flange", {"f0": 0.3})
    assert tomllib.loads(out2)["flange"]["f0"] == 0.3


@pytest.mark.parametrize("body,frag", [
    ("[fit]\nmethod = \"sgd\"\n[quasi_static]\ncurves = [\"c.csv\"]\n", "[fit] method"),
    ("[fit]\nfree = [\"zz\"]\n[quasi_static]\ncurves = [\"c.csv\"]\n", "unknown parameter 'zz'"),
    ("[fit]\nfree = [\"f0\"]\n[quasi_static]\ncurves = [\"c.csv\"]\n", "f0 needs [dynamic]"),
    ("[start]\ncx = -1\n[quasi_static]\ncurves = [\"c.csv\"]\n", "[start] cx"),
    ("[fit]\n", "no data"),
    ("[fitt]\n", "[fitt]: unknown section"),
    ("[fit]\nmax_steps = 0\n[quasi_static]\ncurves = [\"c.csv\"]\n", "max_steps"),
])
def test_bad_fit_config_one_line(tmp_path, body, frag):
    (tmp_path / "c.csv").write_text("direction,creepage,adhesion\nx,0,0\nx,0.01,0.3\n")
    p = tmp_path / "fit.toml"
    p.write_text(body)
    with pytest.raises(FitConfigError) as info:
        load_fit_config(p)
    assert frag in str(info.value) and "\n" not in str(info.value)


def test_fit_config_takes_vehicle_file_keys(tmp_path):
    """Parameters may be named by their vehicle-file keys, as in sweeps and sensitivities."""
    (tmp_path / "c.csv").write_text("direction,creepage,adhesion\nx,0,0\nx,0.01,0.3\n")
    p = tmp_path / "fit.toml"
    p.write_text('[fit]\nfree = ["creep.cx", "cy"]\nstages = [["creep.cx"]]\n'
                 '[start]\ncreep.cx = 0.003\n[quasi_static]\ncurves = ["c.csv"]\n')
    cfg = load_fit_config(p)
    assert cfg["space"].free == ("cx", "cy") and cfg["stages"] == [("cx",)]
    assert cfg["start"]["cx"] == 0.003
    p.write_text('[fit]\nfree = ["creep.cz"]\n[quasi_static]\ncurves = ["c.csv"]\n')
    with pytest.raises(FitConfigError, match=r"\[fit\] free: unknown parameter 'creep.cz'; did you mean"):
        load_fit_config(p)


def test_polach_law_selectable_in_vehicle_file():
    from wheelrail.contact.polach import PolachLaw

    doc = tomllib.loads((ROOT / "src" / "wheelrail" / "data" / "vehicles" / "loco_2te116_worn.toml").read_text())
    doc["creep"] = {"law": "polach", "k_a": 1.0, "k_s": 0.4, "mu0": 0.55, "A": 0.4, "B": 0.6}
    model = wr.vehicle_from_dict(doc)
    assert isinstance(model.creep, PolachLaw)
    sol = wr.simulate(model, 20.0, 1.0, init={"bogie1.y": 0.005}, solver="tsit5", n_save=101)
    assert sol.success and np.all(np.isfinite(np.asarray(sol.state)))
    doc["creep"]["k_s"] = 1.0
    doc["creep"]["k_a"] = 0.5
    with pytest.raises(wr.VehicleFileError, match=r"\[creep\] k_s"):
        wr.vehicle_from_dict(doc)


# ------------------------------------------------------------------ command line

def _qs_config(tmp_path, csv_text, extra=""):
    (tmp_path / "c.csv").write_text(csv_text)
    p = tmp_path / "fit.toml"
    p.write_text(f"[fit]\nmax_steps = 200\n{extra}\n[quasi_static]\ncurves = [\"c.csv\"]\n")
    return p


def _polach_points():
    c = load_adhesion_curve(REF / "polach_dry.csv")
    rows = [f"{d},{float(s)!r},{float(a)!r}" for d, s, a in zip(c.direction, c.creepage, c.adhesion)]
    return "direction,creepage,adhesion\n" + "\n".join(rows) + "\n"


def test_cli_fit_writes_outputs(tmp_path, capsys):
    from wheelrail.cli import main

    cfg = _qs_config(tmp_path, _polach_points())
    out = tmp_path / "out" / "fitted.toml"
    rc = main(["fit", str(cfg), "--out", str(out), "--plot", str(tmp_path / "fit.png"), "--quiet"])
    text = capsys.readouterr().out
    assert rc == 0, text
    assert "RMS errors" in text and out.exists() and (tmp_path / "fit.png").exists()
    assert wr.load_vehicle(out).creep.psi0 > 0.3


def test_cli_fit_not_converged_still_writes(tmp_path, capsys):
    from wheelrail.cli import main

    cfg = _qs_config(tmp_path, _polach_points())
    out = tmp_path / "fitted.toml"
    rc = main(["fit", str(cfg), "--out", str(out), "--max-steps", "2", "--quiet"])
    err = capsys.readouterr().err
    assert rc == 1 and "did not converge" in err
    rep = json.loads(out.with_suffix(".report.json").read_text())
    assert rep["converged"] is False and rep["identifiability"]["singular_values"]
    assert out.exists() and out.with_suffix(".log.csv").exists()


@pytest.mark.parametrize("csv_text,frag", [
    ("direction,creepage\nx,0\nx,0.01\n", "adhesion"),                              # missing column
    ("direction,creepage,creepage_percent,adhesion\nx,0,0,0\nx,0.01,1,0.3\n", "creepage"),  # mixed units
    ("direction,creepage,adhesion\nx,0,0\nx,nan,0.3\nx,0.02,0.35\n", "line 3"),    # NaN row
    ("direction,creepage,adhesion\nx,0.01,0.3\n", "at least 2"),                        # single point
])
def test_cli_fit_refuses_bad_curves(tmp_path, capsys, csv_text, frag):
    from wheelrail.cli import main

    cfg = _qs_config(tmp_path, csv_text)
    out = tmp_path / "fitted.toml"
    rc = main(["fit", str(cfg), "--out", str(out), "--quiet"])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and err.count("\n") == 0 and frag in err, err
    assert not out.exists()
