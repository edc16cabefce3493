"""Sweeps (``wheelrail.analysis.sweep``, ``wheelrail.io.sweep_config``, ``wheelrail.jobs.sweep``):
grids, parameters by their vehicle-file keys, the vmapped batch against single runs, one-line
errors (before anything is compiled), chunking, failed solves, the ``sweep`` command, sharding
over two (CPU) devices in a subprocess, and the Dask backend (fast: 50 points; slow: 10 000
points; a missing ``distributed``).

The cheap bundled ``wheelset_elastic`` (5 states) and short horizons keep this module fast;
each distinct chunk shape costs one compilation, so tests share point sets where they can."""

from __future__ import annotations

import csv
import json
import os
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import wheelrail as wr
from wheelrail.analysis import sweep as sw
from wheelrail.analysis.metrics import oscillation_regime
from wheelrail.dynamics import parameters as P
from wheelrail import InputError
from wheelrail.cli import build_parser
from wheelrail.io.sweep_config import SweepConfigError, load_sweep_config
from wheelrail.io.sweep_files import write_sweep_csv, write_sweep_json
from wheelrail.jobs.sweep import plan_sweep_config
from wheelrail.analysis.metrics import hunting_metrics
from wheelrail.dynamics.simulation import postprocess, solve

ROOT = Path(__file__).parents[1]
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
T_END = 0.5


@pytest.fixture(scope="module")
def ws():
    return wr.bundled_vehicle("wheelset_elastic")


@pytest.fixture(scope="module")
def base_points():
    """7 points (odd, so chunks of 3 pad the last one) over speed x f0."""
    return {"speed": np.array([20.0, 27.0, 34.0, 41.0, 48.0, 55.0, 62.0]),
            "flange.f0": np.array([0.2, 0.25, 0.3, 0.2, 0.25, 0.3, 0.35])}


@pytest.fixture(scope="module")
def whole(ws, base_points):
    """The base points in one chunk (chunk_size=0), with histories."""
    return sw.run_sweep(ws, base_points, T_END, chunk_size=0, progress=False,
                        keep_histories=True)


def one_line(err) -> str:
    msg = str(err.value if hasattr(err, "value") else err)
    assert "\n" not in msg and msg.strip(), repr(msg)
    return msg


def assert_tables_close(a: dict, b: dict, rtol=1e-9, rows_a=None, rows_b=None):
    assert list(a) == list(b)
    for k in a:
        x = np.asarray(a[k]) if rows_a is None else np.asarray(a[k])[rows_a]
        y = np.asarray(b[k]) if rows_b is None else np.asarray(b[k])[rows_b]
        assert x.shape == y.shape, k
        if x.dtype.kind == "f":
            assert np.array_equal(np.isnan(x), np.isnan(y)), k
            fin = ~np.isnan(x)
            np.testing.assert_allclose(x[fin], y[fin], rtol=rtol, atol=0, err_msg=k)
        else:
            assert np.array_equal(x, y), k


# ------------------------------------------------------------------------------- grid, paths

def test_grid_cartesian_product_first_axis_slowest():
    g = sw.grid(speed=[10.0, 20.0, 30.0], **{"flange.f0": [0.2, 0.3]})
    assert list(g) == ["speed", "flange.f0"]
    np.testing.assert_array_equal(g["speed"], [10, 10, 20, 20, 30, 30])
    np.testing.assert_array_equal(g["flange.f0"], [0.2, 0.3] * 3)
    assert list(g.axes) == ["speed", "flange.f0"]
    np.testing.assert_array_equal(g.axes["speed"], [10, 20, 30])
    g2 = sw.grid({"speed": np.linspace(10, 40, 4), "geometry.conicity": [0.1]})
    assert len(g2["speed"]) == 4 and np.all(g2["geometry.conicity"] == 0.1)
    g3 = sw.grid(speed=25.0)  # a scalar is a one-value axis
    assert g3["speed"].tolist() == [25.0]


def test_grid_and_points_errors_are_one_line(ws):
    with pytest.raises(ValueError) as e:
        sw.grid(speed=[10.0], **{"flange.f0": []})
    assert "flange.f0" in one_line(e) and "empty" in str(e.value)
    with pytest.raises(ValueError) as e:
        sw.grid()
    one_line(e)
    with pytest.raises(ValueError) as e:
        sw.run_sweep(ws, {"speed": []}, 1.0, progress=False)
    assert "empty" in one_line(e)
    with pytest.raises(ValueError) as e:
        sw.run_sweep(ws, {"speed": [10.0, 20.0], "flange.f0": [0.2]}, 1.0, progress=False)
    assert "length" in one_line(e)
    with pytest.raises(ValueError) as e:
        sw.run_sweep(ws, {"flange.f0": [0.2]}, 1.0, progress=False)
    assert "speed" in one_line(e)


def test_parameter_paths_with_and_without_index():
    loco = wr.bundled_vehicle("loco_2te116_worn")
    names = P.parameter_names(loco)
    for n in ("flange.f0", "geometry.conicity", "geometry.flange_clearance",
              "geometry.half_contact_base", "creep.cx", "creep.psi0", "primary.k_y",
              "wheelset.axle_load", "bogie.mass", "layout.wheelset_x"):
        assert n in names
    m = P.set_parameter(loco, "primary.k_y[2]", 1.5e6)
    np.testing.assert_array_equal(np.asarray(m.primary.k_y)[[0, 1, 3, 4, 5]],
                                  np.asarray(loco.primary.k_y)[[0, 1, 3, 4, 5]])
    assert float(m.primary.k_y[2]) == 1.5e6
    m = P.set_parameter(loco, "primary.k_y", 2.5e6)  # no index: every element
    assert np.all(np.asarray(m.primary.k_y) == 2.5e6) and m.primary.k_y.shape == (6,)
    m = P.set_parameter(loco, "geometry.flange_clearance", 0.012)
    assert float(m.geometry.flange_clearance) == 0.012
    m = P.set_parameter(P.set_parameter(loco, "creep.psi0", 0.3), "creep.cx", 0.01)
    assert float(m.creep.psi0) == 0.3 and float(m.creep.cx) == 0.01
    assert float(loco.creep.psi0) != 0.3  # the original is untouched
    # traced values (inside vmap) work too
    f = jax.vmap(lambda v: P.set_parameter(loco, "flange.f0", v).flange.f0)
    np.testing.assert_array_equal(f(jnp.array([0.1, 0.2])), [0.1, 0.2])


def test_parameter_errors_are_one_line(ws):
    with pytest.raises(ValueError) as e:
        P.set_parameter(ws, "flange.mu", 0.3)
    msg = one_line(e)
    assert "'flange.mu'" in msg and "flange.f0" in msg and "geometry.conicity" in msg
    with pytest.raises(ValueError) as e:
        sw.run_sweep(ws, {"speed": [20.0], "bogus": [1.0]}, 1.0, progress=False)
    assert "'bogus'" in one_line(e) and "primary.k_y[0]" in str(e.value)
    with pytest.raises(ValueError) as e:
        P.set_parameter(ws, "flange.f0[0]", 0.3)
    assert "scalar" in one_line(e)
    with pytest.raises(ValueError) as e:
        P.set_parameter(ws, "primary.k_y[3]", 1.0)
    assert "out of range" in one_line(e)


def test_vehicle_file_keys_in_a_grid(ws):
    """Grid axes named by vehicle-file keys set the model's fields (axle load = 2 x wheel load,
    half_contact_base = b); a deprecated model-field name is the same parameter."""
    pts = {"speed": np.array([30.0, 45.0]), "wheelset.axle_load": np.array([1.8e5, 2.2e5]),
           "geometry.half_contact_base": np.array([0.74, 0.76])}
    res = sw.run_sweep(ws, pts, T_END, chunk_size=0, dt=1e-3, progress=False)
    assert res.table["success"].all()
    assert list(res.table)[:3] == ["speed", "wheelset.axle_load", "geometry.half_contact_base"]
    assert res.units == {"speed": "m/s", "wheelset.axle_load": "N",
                         "geometry.half_contact_base": "m"}
    for i in range(2):  # the same runs on models changed beforehand
        model = eqx.tree_at(lambda m: (m.wheelsets.wheel_load, m.geometry.b), ws,
                            (jnp.full(1, pts["wheelset.axle_load"][i] / 2),
                             jnp.asarray(pts["geometry.half_contact_base"][i])))
        one = sw.run_sweep(model, {"speed": pts["speed"][i:i + 1]}, T_END, dt=1e-3,
                           progress=False)
        for m in sw.DEFAULT_METRICS:
            np.testing.assert_allclose(res.table[m][i], one.table[m][0], rtol=1e-9, err_msg=m)
    with pytest.warns(DeprecationWarning, match="geometry.half_contact_base"):
        old = sw.plan_sweep(ws, {"speed": [30.0], "geometry.b": [0.75]}, T_END, progress=False)
    assert old.spec.params[0].name == "geometry.half_contact_base"
    with pytest.warns(DeprecationWarning), pytest.raises(ValueError) as e:  # one parameter, twice
        sw.plan_sweep(ws, {"speed": [30.0], "geometry.b": [0.75],
                           "geometry.half_contact_base": [0.75]}, T_END, progress=False)
    assert "same parameter" in one_line(e)


def test_typo_in_a_grid_is_one_line_with_a_suggestion_before_compiling(tmp_path):
    cfg = tmp_path / "typo.toml"
    cfg.write_text(CONFIG.replace('"flange.f0"', '"geometry.flange_clearence"'))
    t0 = time.perf_counter()
    with pytest.raises(SweepConfigError) as e:
        load_sweep_config(cfg)
    msg = one_line(e)
    assert "did you mean geometry.flange_clearance" in msg
    assert "grid geometry.flange_clearence" in msg
    assert time.perf_counter() - t0 < 10.0  # the vehicle file is read, nothing compiled
    # a vehicle-file key of a profile geometry on a conical vehicle: said so, not "unknown"
    cfg.write_text(CONFIG.replace('"flange.f0"', '"geometry.flange_thinning"'))
    with pytest.raises(SweepConfigError) as e:
        load_sweep_config(cfg)
    assert "has no parameter 'geometry.flange_thinning'" in one_line(e)


def test_flange_thinning_of_a_profile_geometry_is_a_grid_axis(tmp_path):
    """The issue's example: ``geometry.flange_thinning`` (the vehicle-file key) is the profile
    geometry's wear, in the file's units; ``geometry.wear`` is its deprecated alias."""
    cfg = tmp_path / "wear.toml"
    text = CONFIG.replace('"wheelset_elastic"', '"loco_2te116_worn_profile"')
    cfg.write_text(text.replace('"flange.f0" = [0.2, 0.3]',
                                '"geometry.flange_thinning" = ["4 mm", "8 mm"]'))
    loaded = load_sweep_config(cfg)
    np.testing.assert_allclose(loaded["points"].axes["geometry.flange_thinning"], [0.004, 0.008])
    model = loaded["model"]
    p = P.resolve(model, "geometry.flange_thinning")
    assert (p.field, p.unit, p.value) == ("geometry.wear", "m", float(model.geometry.wear))
    assert float(P.set_parameter(model, p.name, 0.004).geometry.wear) == 0.004
    with pytest.warns(DeprecationWarning, match="geometry.flange_thinning"):
        assert P.resolve(model, "geometry.wear") == p
    with pytest.raises(P.ParameterError, match="did you mean geometry.flange_thinning"):
        P.resolve(model, "geometry.flange_thining")


def test_dask_missing_is_one_line_naming_the_extra(ws, monkeypatch, tmp_path):
    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed fails
    with pytest.raises(InputError) as e:
        sw.run_sweep(ws, {"speed": [20.0, 30.0]}, T_END, backend="dask", progress=False)
    assert 'pip install "wheelrail[distributed]"' in one_line(e)
    cfg = tmp_path / "d.toml"
    cfg.write_text(CONFIG.replace('backend = "local"', 'backend = "dask"'))
    out = tmp_path / "out"
    args = sweep_parser().parse_args(["sweep", str(cfg), "--out", str(out), "--quiet"])
    with pytest.raises(InputError) as e:
        args.func(args)
    assert "wheelrail[distributed]" in one_line(e) and not out.exists()


def test_run_errors_before_running_are_one_line(ws):
    big = sw.grid(speed=np.linspace(10, 60, 100), **{"flange.f0": np.linspace(0.1, 0.4, 100)})
    t0 = time.perf_counter()
    with pytest.raises(ValueError) as e:
        sw.run_sweep(ws, big, 10.0, chunk_size=0, memory_limit_mb=100, progress=False)
    msg = one_line(e)
    assert "chunk_size=0" in msg and "10000 points" in msg and "memory_limit_mb=100" in msg
    assert time.perf_counter() - t0 < 5.0  # refused before compiling or running anything
    cases = [
        (dict(settle=2.0), "settle"),
        (dict(metrics=("max_abs_y1", "nonsense")), "nonsense"),
        (dict(init={"ws9.y": 0.01}), "ws9.y"),
        (dict(backend="spark"), "backend"),
        (dict(chunk_size=-1), "chunk_size"),
        (dict(chunk_size=5, memory_limit_mb=1e-3), "memory_limit_mb"),
        (dict(solver="euler"), "solver"),
    ]
    for kw, frag in cases:
        with pytest.raises(ValueError) as e:
            sw.run_sweep(ws, {"speed": [20.0, 30.0]}, 1.0, progress=False, **kw)
        assert frag in one_line(e), (kw, str(e.value))
    with pytest.raises(ValueError) as e:
        sw.run_sweep(ws, {"speed": [0.0, 30.0]}, 1.0, progress=False)
    assert "speed" in one_line(e)


def test_memory_estimate_picks_the_chunk(ws):
    mb = sw.estimate_point_mb(ws, int(T_END * sw.DEFAULT_SAVE_HZ) + 1)

    def plan(limit_mb, threads):
        return sw.plan_sweep(ws, {"speed": np.linspace(20, 60, 9)}, T_END,
                             memory_limit_mb=limit_mb, progress=False, max_steps=1000,
                             devices=1, threads=threads)

    p = plan(2.5 * mb, 1)
    assert (p.chunk, p.n_chunks, p.threads) == (2, 5, 1)
    p = plan(2.5 * mb, 2)  # two threads share the budget: two chunks of one point at a time
    assert (p.chunk, p.n_chunks, p.threads) == (1, 9, 2)
    p = plan(1e3 * mb, 2)  # plenty of memory: one balanced chunk per thread
    assert (p.chunk, p.n_chunks, p.threads) == (5, 2, 2)


def test_threads_and_speed_order_do_not_change_the_table(ws):
    """Chunks run concurrently, in order of speed; the rows come back in the caller's order,
    equal to one thread's."""
    speeds = np.array([45.0, 20.0, 60.0, 30.0, 25.0])
    pts = {"speed": speeds, "flange.f0": np.array([0.2, 0.3, 0.25, 0.35, 0.3])}
    one = sw.run_sweep(ws, pts, T_END, progress=False, threads=1, chunk_size=2,
                       keep_histories=True)
    two = sw.run_sweep(ws, pts, T_END, progress=False, threads=2, chunk_size=2,
                       keep_histories=True)
    assert one.info["threads"] == 1 and two.info["threads"] == 2
    np.testing.assert_array_equal(two.table["speed"], speeds)
    for k in one.table:
        a, b = np.asarray(one.table[k]), np.asarray(two.table[k])
        if a.dtype.kind == "f":
            np.testing.assert_allclose(b, a, rtol=1e-12, equal_nan=True, err_msg=k)
        else:
            np.testing.assert_array_equal(b, a, err_msg=k)
    np.testing.assert_allclose(two.histories["ws1.y"], one.histories["ws1.y"], rtol=1e-12)
    # each row is that point's own run (not a neighbour's after the sort)
    single = sw.run_sweep(ws, {"speed": speeds[:1], "flange.f0": pts["flange.f0"][:1]}, T_END,
                          progress=False, threads=1, keep_histories=True)
    np.testing.assert_allclose(two.histories["ws1.y"][0], single.histories["ws1.y"][0],
                               rtol=1e-9, atol=1e-15)
    with pytest.raises(ValueError) as e:
        sw.run_sweep(ws, pts, T_END, progress=False, threads=0)
    assert "threads" in one_line(e)


def test_program_store_is_skipped_for_programs_with_host_callbacks(ws, monkeypatch, tmp_path):
    """With the program store on but equinox's runtime checks as host callbacks (the Python
    default, EQX_ON_ERROR=raise; the command line uses nan), the chunk program cannot be
    exported: the sweep compiles as usual, reports no stored program and writes nothing.
    (The stored path itself: tests/test_cli_startup.py, in new processes.)"""
    import equinox._errors as eqx_errors

    if eqx_errors.EQX_ON_ERROR != "raise":
        pytest.skip("this process runs with EQX_ON_ERROR=" + eqx_errors.EQX_ON_ERROR)
    store = tmp_path / "programs"
    monkeypatch.setenv(sw.PROGRAM_STORE_ENV, str(store))
    assert sw.program_store_dir() == store
    monkeypatch.setattr(sw, "_RUNNERS", {})  # compile here, not reuse another test's program
    res = sw.run_sweep(ws, {"speed": np.array([20.0, 30.0])}, T_END, progress=False)
    assert res.info["program_store"] is None and res.table["success"].all()
    assert not store.exists() or not any(store.iterdir())


# ------------------------------------------------------------------------ against single runs

def test_vmapped_sweep_equals_single_runs_constant_step(ws):
    dt, t_end, settle = 1e-3, 1.5, 0.5
    pts = {"speed": np.array([30.0, 45.0, 60.0]), "flange.f0": np.array([0.2, 0.3, 0.25]),
           "geometry.conicity": np.array([0.1, 0.2, 0.3])}
    res = sw.run_sweep(ws, pts, t_end, dt=dt, settle=settle, progress=False,
                       metrics=tuple(sw.METRICS))
    assert res.table["success"].all()
    ts = np.linspace(0.0, t_end, int(round(t_end * sw.DEFAULT_SAVE_HZ)) + 1)

    @eqx.filter_jit
    def single(model, v):
        y0 = model.initial_state(v, **{"ws1.y": 0.008})
        raw = solve(model, v, y0, jnp.asarray(ts), solver="tsit5", fixed_dt=dt)
        return raw, postprocess(model, v, raw.ys)

    sel = ts >= settle
    for i in range(3):
        model = P.set_parameter(ws, "flange.f0", pts["flange.f0"][i])
        model = P.set_parameter(model, "geometry.conicity", pts["geometry.conicity"][i])
        v = float(pts["speed"][i])
        raw, (yw, pw, _, _, con) = single(model, v)
        y1 = np.asarray(yw[:, 0])
        period = hunting_metrics(ts, y1, settle)["period"]
        Q = np.asarray(model.wheelsets.wheel_load)[:, None]
        yq = np.asarray(-wr.contact.geometry.SIDE * con.Y / Q)
        expect = {
            "max_abs_y1": np.max(np.abs(y1)),
            "hunting_amplitude": (np.max(np.abs(y1[sel])) if res.table["regime"][i] ==
                                  "limit cycle" else np.nan),
            "period": period, "wavelength": v * period,
            "max_abs_psi": np.max(np.abs(np.asarray(pw)[sel])),
            "max_N2": np.max(np.asarray(con.N2)[sel]),
            "max_Y_over_Q": np.max(yq[sel]),
        }
        # wear numbers (docs/wear_number.md): tread creep work and flange sliding work per
        # metre; both dissipate (>= 0); in the flange, Coulomb: |S2| = f0 N2 where it slides
        c = {k: np.asarray(getattr(con, k)) for k in ("Sx1", "Sy1", "eps_x", "eps_y", "N2",
                                                      "Sx2", "Ss2", "v_slide")}
        t1 = -(c["Sx1"] * c["eps_x"] + c["Sy1"] * c["eps_y"])
        s2 = np.hypot(c["Sx2"], c["Ss2"])
        t2 = np.where(c["N2"] > 0, s2 * c["v_slide"] / v, 0.0)
        assert np.all(t1 >= 0.0) and np.all(t2 >= 0.0)
        slides = (c["N2"] > 100.0) & (c["v_slide"] > 0.05)
        assert slides.any()
        np.testing.assert_allclose(s2[slides], pts["flange.f0"][i] * c["N2"][slides], rtol=0.02)
        tg = (t1 + t2)[sel]
        expect["max_Tgamma"] = np.max(tg)
        expect["wear_index"] = np.mean(np.sum(tg, axis=(-2, -1)))
        assert set(expect) == set(sw.METRICS)
        for k, val in expect.items():
            got = res.table[k][i]
            if np.isnan(val):
                assert np.isnan(got), (k, i)
            else:
                assert got == pytest.approx(val, rel=1e-9, abs=0), (k, i, got, val)
        assert res.table["steps"][i] == int(raw.num_steps)
    assert np.isfinite(res.table["period"]).any()


def test_oscillation_regime_from_the_envelope():
    """The regime column's rule (wheelrail.analysis.metrics.oscillation_regime) on signals of
    known envelope: 2 Hz, window t >= 1 s of 0-5 s."""
    t = np.linspace(0.0, 5.0, 1001)
    wave = np.sin(2 * np.pi * 2.0 * t)
    regime = lambda s: oscillation_regime(t, s, 1.0)  # noqa: E731
    assert regime(0.008 * wave) == "limit cycle"
    assert regime(0.008 * np.exp(-0.3 * t) * wave) == "decaying"
    assert regime(0.001 * np.exp(+0.3 * t) * wave) == "growing"
    assert regime(0.008 * (1 + 0.005 * t) * wave) == "limit cycle"  # within 2 %
    assert regime(5e-5 * wave) == "at rest"
    assert regime(0.007 + 5e-5 * wave) == "offset"  # resting against the flange
    assert regime(0.007 + 2e-4 * t) == "undetermined"  # a drift: no 3 crossings of the mean
    assert regime(0.008 * np.sin(2 * np.pi * 0.3 * t)) == "undetermined"  # 1.2 cycles
    assert regime(np.where(t > 3, np.nan, wave)) == ""


def test_hunting_amplitude_only_for_limit_cycles(ws):
    """Issue 16: below the elastic wheelset's fold (36.61 m/s, its limit cycles by continuation,
    tests/test_continuation.py) the 8 mm start decays, and is no hunting amplitude (NaN, regime
    "decaying"; at 36 m/s slowly: 10 s runs, the window from 2 s); above its critical speed
    (36.64 m/s) the run settles on its flange-limited cycle, whose amplitude is reported."""
    res = sw.run_sweep(ws, sw.grid(speed=[20.0, 30.0, 36.0, 45.0, 60.0]), 10.0, dt=1e-3,
                       settle=2.0, progress=False, init={"ws1.y": 0.008})
    tab = res.table
    assert list(tab["regime"]) == ["decaying", "decaying", "decaying", "limit cycle",
                                   "limit cycle"]
    assert np.isnan(tab["hunting_amplitude"][:3]).all()
    assert np.all((tab["hunting_amplitude"][3:] > 0.006) & (tab["hunting_amplitude"][3:] < 0.009))
    assert np.all(tab["max_abs_y1"][:3] >= 0.008)  # the start, still in max_abs_y1


# -------------------------------------------------------------------------------- chunking

def test_chunking_gives_the_same_table(ws, base_points, whole):
    chunked = sw.run_sweep(ws, base_points, T_END, chunk_size=3, progress=False,
                           keep_histories=True)
    assert chunked.info["n_chunks"] == 3 and chunked.info["padded_points"] == 2
    assert whole.info["n_chunks"] == 1 and whole.info["chunk_size"] == 7
    assert_tables_close(chunked.table, whole.table)
    np.testing.assert_allclose(chunked.histories["ws1.y"], whole.histories["ws1.y"],
                               rtol=1e-9, atol=1e-15)


def test_histories_and_table_columns(whole, base_points):
    tab = whole.table
    assert list(tab) == ["speed", "flange.f0", *sw.DEFAULT_METRICS, "success", "message",
                         "steps", "status", "t_limit_s", "regime"]
    assert whole.histories["ws1.y"].shape == (7, whole.histories["t"].size)
    np.testing.assert_array_equal(tab["speed"], base_points["speed"])
    h = whole.histories["ws1.y"]
    np.testing.assert_allclose(tab["max_abs_y1"], np.max(np.abs(h), axis=1), rtol=1e-12)
    assert tab["success"].all() and set(tab["message"]) == {"success"}
    assert tab["steps"].dtype.kind == "i" and (tab["steps"] > 0).all()
    assert (tab["max_N2"] > 0).all()  # the 8 mm kick is past the 7 mm flange clearance
    for key in ("compile_s", "run_s", "wall_s", "steps", "chunk_mb_compiled"):
        assert key in whole.info


def test_failed_solve_is_masked_without_touching_neighbours(ws, base_points, whole):
    steps = whole.table["steps"]
    limit = 300  # total steps (accepted + rejected): the slow, low-speed runs fail
    res = sw.run_sweep(ws, base_points, T_END, chunk_size=0, max_steps=limit, progress=False)
    ok = res.table["success"]
    assert ok.any() and (~ok).any()
    assert np.all(steps[ok] <= limit) and np.all(~ok[steps > limit])
    for i in np.nonzero(~ok)[0]:
        assert "max_steps" in res.table["message"][i], res.table["message"][i]
        for m in sw.DEFAULT_METRICS:
            assert np.isnan(res.table[m][i])
    assert_tables_close({k: v for k, v in res.table.items()},
                        {k: v for k, v in whole.table.items()}, rows_a=ok, rows_b=ok)


def test_csv_and_json_export(whole, tmp_path):
    write_sweep_csv(tmp_path / "t.csv", whole)
    write_sweep_json(tmp_path / "t.json", whole)
    rows = list(csv.DictReader((tmp_path / "t.csv").open()))
    assert len(rows) == 7 and rows[0]["success"] == "true" and rows[0]["message"] == "success"
    assert float(rows[3]["max_N2"]) == pytest.approx(whole.table["max_N2"][3], rel=1e-11)
    doc = json.loads((tmp_path / "t.json").read_text())
    assert doc["n_points"] == 7 and doc["columns"]["speed"][0] == 20.0
    assert doc["info"]["steps"]["max"] == int(whole.table["steps"].max())


# ---------------------------------------------------------------------------------- CLI

def sweep_parser():
    return build_parser()


CONFIG = """\
[sweep]
vehicle = "wheelset_elastic"
t_end = "0.5 s"
settle = "250 ms"
backend = "local"
memory_limit_mb = 500
histories = true

[sweep.grid]
speed = { from = "20 m/s", to = "62 m/s", n = 7 }
"flange.f0" = [0.2, 0.3]
"""


def test_cli_sweep_writes_csv_json_png(tmp_path, capsys):
    cfg = tmp_path / "s.toml"
    cfg.write_text(CONFIG)
    out = tmp_path / "out"
    args = sweep_parser().parse_args(["sweep", str(cfg), "--out", str(out), "--quiet"])
    assert args.func(args) == 0
    assert "14 points" in capsys.readouterr().out
    rows = list(csv.DictReader((out / "sweep.csv").open()))
    assert len(rows) == 14 and {"speed", "flange.f0", "period", "success"} <= set(rows[0])
    assert [float(r["speed"]) for r in rows[:3]] == [20.0, 20.0, 27.0]
    doc = json.loads((out / "sweep.json").read_text())
    assert doc["config"]["sweep"]["t_end"] == "0.5 s"
    assert doc["resolved"]["settle"] == 0.25 and doc["resolved"]["grid"]["flange.f0"] == [0.2, 0.3]
    assert {"compile_s", "run_s", "wall_s"} <= set(doc["info"]) and doc["info"]["steps"]["max"] > 0
    assert (out / "sweep.png").read_bytes()[:8] == PNG_MAGIC
    h = np.load(out / "sweep_histories.npz")
    assert h["ws1_y"].shape == (14, h["t"].size)


@pytest.mark.parametrize("edit, fragment", [
    (lambda t: t.replace('"flange.f0" = [0.2, 0.3]', '"flange.f0" = []'), "empty"),
    (lambda t: t.replace('"flange.f0"', '"flange.mu"'), "flange.mu"),
    (lambda t: t.replace("n = 7", "n = 0"), "n must be"),
    (lambda t: t.replace('t_end = "0.5 s"', 't_end = "0.5 m"'), "t_end"),
    (lambda t: t.replace("histories = true", "histories = true\ncolour = 1"), "colour"),
    (lambda t: t.replace('backend = "local"', 'backend = "ray"'), "backend"),
    (lambda t: t.replace("memory_limit_mb = 500", "memory_limit_mb = 0.001\nchunk_size = 0"),
     "memory_limit_mb"),
    (lambda t: t + '\n[sweep.init]\n"ws7.y" = "2 mm"\n', "ws7.y"),
    (lambda t: t.replace("[sweep.grid]", "[sweep.grid]\n\"primary.k_y[4]\" = [1e6]"), "out of range"),
    (lambda t: t.replace('"flange.f0"', '"flange.f0[0]"'), "scalar"),
    (lambda t: t.replace('"flange.f0" = [0.2, 0.3]', '"wheelset.mass" = ["1 MN/m"]'),
     "wheelset.mass"),
    (lambda t: t.replace("memory_limit_mb = 500", "memory_limit_mb = 500\nmetrics = [\"max_N3\"]"),
     "max_N3"),
])
def test_cli_bad_config_is_one_line_and_writes_nothing(tmp_path, edit, fragment):
    text = edit(CONFIG)
    assert text != CONFIG
    cfg = tmp_path / "bad.toml"
    cfg.write_text(text)
    out = tmp_path / "out"
    args = sweep_parser().parse_args(["sweep", str(cfg), "--out", str(out)])
    with pytest.raises(InputError) as e:
        args.func(args)
    assert fragment in one_line(e), str(e.value)
    assert not out.exists()


def test_example_configs_load():
    files = sorted((ROOT / "src" / "wheelrail" / "data" / "sweeps").glob("*.toml"))
    assert len(files) >= 2
    for f in files:
        cfg = load_sweep_config(f)
        assert len(cfg["points"]["speed"]) >= 2 and cfg["t_end"] > 0
        plan_sweep_config(cfg, progress=False)  # every setting accepted by the engine
    conic = load_sweep_config(ROOT / "src" / "wheelrail" / "data" / "sweeps" / "loco_worn_speed_conicity.toml")
    assert list(conic["points"].axes) == ["speed", "geometry.conicity"]
    assert conic["init"]["ws2.y"] == pytest.approx(0.008)


# ------------------------------------------------------------------------------- devices

SHARD_SCRIPT = textwrap.dedent("""
    import json, numpy as np, jax, wheelrail as wr
    from wheelrail.analysis.sweep import run_sweep
    assert len(jax.devices()) == 2, jax.devices()
    m = wr.bundled_vehicle("wheelset_elastic")
    pts = {"speed": np.array([20.0, 30.0, 40.0, 50.0, 60.0]),
           "flange.f0": np.array([0.2, 0.3, 0.25, 0.2, 0.3])}
    one = run_sweep(m, pts, 0.3, progress=False, devices=1, chunk_size=4)
    two = run_sweep(m, pts, 0.3, progress=False, chunk_size=4)
    out = {"one": {k: v.tolist() for k, v in one.table.items()},
           "two": {k: v.tolist() for k, v in two.table.items()},
           "info": {k: two.info[k] for k in ("n_devices", "chunk_size", "n_chunks")}}
    print("RESULT " + json.dumps(out))
""")


def test_sharding_over_two_cpu_devices_matches_one_device():
    env = dict(os.environ, XLA_FLAGS="--xla_force_host_platform_device_count=2",
               JAX_PLATFORMS="cpu")
    proc = subprocess.run([sys.executable, "-c", SHARD_SCRIPT], capture_output=True, text=True,
                          env=env, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    line = next(l for l in proc.stdout.splitlines() if l.startswith("RESULT "))
    doc = json.loads(line[len("RESULT "):])
    assert doc["info"] == {"n_devices": 2, "chunk_size": 4, "n_chunks": 2}
    to_np = lambda d: {k: np.asarray([np.nan if x is None else x for x in v])  # noqa: E731
                       if k not in ("message", "success") else np.asarray(v) for k, v in d.items()}
    one, two = to_np(doc["one"]), to_np(doc["two"])
    assert one["success"].all()
    assert_tables_close(two, one)


# ---------------------------------------------------------------------------------- Dask

NEEDS_DASK = "needs the [distributed] extra: pip install 'wheelrail[distributed]'"


@pytest.mark.slow
def test_dask_10k_points_on_local_cluster(ws):
    """10 000 points (100 speeds x 100 flange friction values, 0.5 s each) as 40 tasks of 250
    on a LocalCluster of 2 single-threaded workers (made and closed by run_sweep); chunks 0
    and 20 rerun locally, with the same chunk layout, agree to 1e-9. (This replaced a
    50-point comparison with the local backend: the same path, checked here on 500 points.)"""
    pytest.importorskip("distributed", reason=NEEDS_DASK)
    chunk = 250
    pts = sw.grid(speed=np.linspace(20, 60, 100), **{"flange.f0": np.linspace(0.1, 0.4, 100)})
    t0 = time.perf_counter()
    res = sw.run_sweep(ws, pts, T_END, chunk_size=chunk, backend="dask", progress=False)
    wall = time.perf_counter() - t0
    assert res.n_points == 10_000 and res.info["n_chunks"] == 40
    assert res.info["backend"] == "dask" and 1 <= len(res.info["workers"]) <= 2
    assert res.table["success"].all(), set(res.table["message"])
    rows = np.r_[0:chunk, 20 * chunk:21 * chunk]
    subset = {k: v[rows] for k, v in pts.items()}
    local = sw.run_sweep(ws, subset, T_END, chunk_size=chunk, progress=False)
    assert_tables_close(res.table, local.table, rows_a=rows)
    assert wall < 240, wall


def test_sweep_figure_in_engineering_units(ws):
    """The figure draws km/h, mm and kN (the table stays SI); a metric with no finite value
    gets a panel that says so instead of a fake axis (issue 16)."""
    from wheelrail.plotting.sweep import plot_sweep

    res = sw.run_sweep(ws, sw.grid(speed=[20.0, 30.0]), T_END, progress=False,
                       metrics=("max_abs_y1", "max_N2", "period"))
    period_nan = bool(np.all(np.isnan(res.table["period"])))
    fig = plot_sweep(res)
    axes = {ax.get_title(): ax for ax in fig.axes if ax.get_visible()}
    y1 = next(ax for ax in axes.values() if ax.get_ylabel() == "max_abs_y1, mm")
    assert y1.get_xlabel() == "speed, km/h"
    np.testing.assert_allclose(y1.get_lines()[0].get_xdata(), [72.0, 108.0])
    np.testing.assert_allclose(y1.get_lines()[0].get_ydata(),
                               1e3 * np.asarray(res.table["max_abs_y1"]))
    assert any(ax.get_ylabel() == "max_N2, kN" for ax in axes.values())
    if period_nan:  # 0.5 s of a decaying run: no period to measure
        texts = [t.get_text() for ax in fig.axes for t in ax.texts]
        assert any("period: no finite value" in t for t in texts)
