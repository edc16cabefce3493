"""Sweep benchmark: throughput of :func:`wheelrail.analysis.sweep.run_sweep` (vehicle-seconds
simulated per wall-clock second) for the worn-flange 2TE116 locomotive, 10 s per run from the
paper's start, at batch sizes of 1, 16, 64 and 256 speeds between 10 and 40 m/s, against

The sweep is timed twice: with run_sweep's defaults (one chunk per core, run by threads at
once, points sorted by speed) and as one vmapped chunk on one thread (the vmap gain alone).

(a) a Python loop of single runs: :func:`wheelrail.solve` jitted once, called once per speed
    (the same save grid, tolerances and start; no metrics), and
(b) a loop of SciPy ``solve_ivp`` (LSODA, the rtol/atol of ``bench_core.py``) on the same
    jitted vector field in the same scaled variables. SciPy is timed on a few speeds only
    and extrapolated per run (the output says so).

Prints a Markdown table, the ratios at 64 speeds, and where the time goes: steps per solve
(mean and max over the batch — a vmapped batch runs as many steps as its slowest member),
time per batch step and compile time. The sweep time excludes compilation (reported apart).

Usage: ``python benchmarks/bench_sweep.py [--quick] [--json]``; ``--quick`` runs a tiny
version (1 s runs, batches of 1 and 4, one SciPy run) as a smoke test.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time

import wheelrail  # noqa: F401  (before JAX: x64 and wheelrail's XLA CPU flag, docs/compilation_cache.md)
import jax
import jax.numpy as jnp
import numpy as np
from scipy.integrate import solve_ivp

import wheelrail as wr
from wheelrail.dynamics.simulation import scaled_field, state_scale, solve
from wheelrail.analysis.sweep import DEFAULT_SAVE_HZ, run_sweep

RTOL, ATOL = 1e-6, 1e-8  # as bench_core.py
KICK = {"bogie1.y": 0.008, "ws1.y": 0.008, "ws2.y": 0.008, "ws3.y": 0.008}
V_MIN, V_MAX = 10.0, 40.0


def speeds_for(n):
    return np.linspace(V_MIN, V_MAX, n) if n > 1 else np.array([0.5 * (V_MIN + V_MAX)])


def bench_sweep(model, speeds, t_end, threads=None):
    """run_sweep with its defaults (chunks sized from memory, one per thread; threads = the
    cores available) or, with ``threads=1``, one vmapped chunk on one core."""
    kw = {"chunk_size": 0} if threads == 1 else {}
    res = run_sweep(model, {"speed": speeds}, t_end, init=KICK, memory_limit_mb=1e6,
                    progress=False, rtol=RTOL, atol=ATOL, threads=threads, **kw)
    assert res.table["success"].all(), set(res.table["message"])
    inf = res.info
    return {"run_s": inf["run_s"], "compile_s": inf["compile_s"], "threads": inf["threads"],
            "chunks": inf["n_chunks"], "chunk": inf["chunk_size"],
            "steps_mean": inf["steps"]["mean"], "steps_max": inf["steps"]["max"]}


def bench_loop(model, speeds, t_end, ts):
    fn = jax.jit(lambda v: solve(model, v, model.initial_state(v, **KICK), ts, solver="tsit5",
                                 rtol=RTOL, atol=ATOL))
    t0 = time.perf_counter()
    jax.block_until_ready(fn(float(speeds[0])))
    first = time.perf_counter() - t0
    steps = []
    t0 = time.perf_counter()
    for v in speeds:
        raw = jax.block_until_ready(fn(float(v)))
        steps.append(int(raw.num_steps))
    run = time.perf_counter() - t0
    return {"run_s": run, "compile_s": max(first - run / len(speeds), 0.0),
            "steps_mean": float(np.mean(steps))}


def bench_scipy(model, speeds, t_end, ts):
    """Mean wall time of one LSODA run over ``speeds`` (the field jitted once per speed, not
    timed)."""
    times, calls = [], []
    for v in speeds:
        args = model.run_args(float(v))
        scale = state_scale(model, args.speed)
        f_jit = jax.jit(lambda t, z, a=args, s=scale: scaled_field(t, z, (a, s)))
        y0 = model.initial_state(float(v), **KICK)
        z0 = np.asarray(y0 / scale)
        f_jit(0.0, z0).block_until_ready()
        n = [0]

        def f_np(t, z, f=f_jit):
            n[0] += 1
            return np.asarray(f(t, z))

        t0 = time.perf_counter()
        sol = solve_ivp(f_np, (0.0, t_end), z0, method="LSODA", rtol=RTOL, atol=ATOL,
                        t_eval=np.asarray(ts))
        times.append(time.perf_counter() - t0)
        calls.append(n[0])
        assert sol.status == 0, sol.message
    return {"per_run_s": float(np.mean(times)), "n_timed": len(speeds),
            "field_calls_mean": float(np.mean(calls)), "speeds": [float(v) for v in speeds]}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="tiny smoke-test version")
    ap.add_argument("--json", action="store_true", help="also print the numbers as JSON")
    a = ap.parse_args(argv)
    t_end = 1.0 if a.quick else 10.0
    batches = (1, 4) if a.quick else (1, 16, 64, 256)
    scipy_speeds = (25.0,) if a.quick else (10.0, 25.0, 40.0)
    ref = 4 if a.quick else 64

    model = wr.bundled_vehicle("loco_2te116_worn")
    ts = jnp.linspace(0.0, t_end, int(round(t_end * DEFAULT_SAVE_HZ)) + 1)
    rows = {}
    for b in batches:
        sp = speeds_for(b)
        s = bench_sweep(model, sp, t_end)
        s1 = bench_sweep(model, sp, t_end, threads=1)
        lp = bench_loop(model, sp, t_end, ts)
        rows[b] = {"sweep": s, "sweep_1thread": s1, "loop": lp}
        print(f"batch {b}: sweep {s['run_s']:.2f} s ({s['threads']} threads, +"
              f"{s['compile_s']:.1f} s compile), one thread {s1['run_s']:.2f} s, "
              f"loop {lp['run_s']:.2f} s", file=sys.stderr)
    sc = bench_scipy(model, scipy_speeds, t_end, ts)

    print(f"wheelrail sweep benchmark - {platform.processor() or platform.machine()}, "
          f"{os.cpu_count()} cores, jax {jax.__version__} ({jax.devices()[0].platform}, "
          f"{len(jax.devices())} device(s)), Python {sys.version.split()[0]}")
    print(f"{model.name}, {t_end:g} s per run from the paper's 8 mm start, speeds "
          f"{V_MIN:g}-{V_MAX:g} m/s, Tsit5 rtol {RTOL:g} atol {ATOL:g}, saved at "
          f"{DEFAULT_SAVE_HZ:g} Hz. Sweep: run_sweep with its defaults (chunks on all cores), "
          f"and as one vmapped chunk on one thread; metrics included, compile excluded. Loop: solve jitted once, one call per speed (no metrics). SciPy: LSODA "
          f"timed on {sc['n_timed']} speed(s) ({', '.join(f'{v:g}' for v in sc['speeds'])} "
          f"m/s, mean {sc['per_run_s']:.2f} s/run, {sc['field_calls_mean']:.0f} field calls) "
          f"and EXTRAPOLATED as n x that mean.")
    print()
    print("| speeds | sweep, s (threads x chunk) | sweep, veh-s/s | one vmapped chunk, 1 thread, s "
          "| loop, s | loop, veh-s/s | SciPy (extrap.), s | sweep vs loop | 1 thread vs loop "
          "| sweep vs SciPy | steps mean / max (1 chunk) | us per batch step (1 chunk) "
          "| us per point-step (1 chunk) | compile, s |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for b, r in rows.items():
        s, s1, lp = r["sweep"], r["sweep_1thread"], r["loop"]
        sci = sc["per_run_s"] * b
        print(f"| {b} | {s['run_s']:.2f} ({s['threads']} x {s['chunk']}) | "
              f"{b * t_end / s['run_s']:.1f} | {s1['run_s']:.2f} | {lp['run_s']:.2f} | "
              f"{b * t_end / lp['run_s']:.1f} | {sci:.1f} | {lp['run_s'] / s['run_s']:.2f}x | "
              f"{lp['run_s'] / s1['run_s']:.2f}x | "
              f"{sci / s['run_s']:.1f}x | {s1['steps_mean']:.0f} / {s1['steps_max']} | "
              f"{1e6 * s1['run_s'] / s1['steps_max']:.0f} | "
              f"{1e6 * s1['run_s'] / (s1['steps_max'] * b):.1f} | {s['compile_s']:.1f} |")
    r = rows[ref]
    s, s1, lp = r["sweep"], r["sweep_1thread"], r["loop"]
    sci = sc["per_run_s"] * ref
    print()
    print(f"At {ref} speeds: sweep {s['run_s']:.2f} s, {lp['run_s'] / s['run_s']:.2f}x the "
          f"throughput of the jitted loop ({lp['run_s']:.2f} s) and {sci / s['run_s']:.1f}x "
          f"that of SciPy LSODA (extrapolated {sci:.1f} s from {sc['n_timed']} timed run(s)).")
    print(f"Where the time goes at {ref}: the sweep ran {s['chunks']} chunks of {s['chunk']} "
          f"on {s['threads']} threads at once. As one vmapped chunk on one thread "
          f"({s1['run_s']:.2f} s, {lp['run_s'] / s1['run_s']:.2f}x the loop) the batch runs "
          f"{s1['steps_max']} steps (its slowest member; mean {s1['steps_mean']:.0f}, so "
          f"{s1['steps_mean'] / s1['steps_max']:.0%} of the batch's step slots do useful work), "
          f"{1e6 * s1['run_s'] / s1['steps_max']:.0f} us per batch step = "
          f"{1e6 * s1['run_s'] / (s1['steps_max'] * ref):.1f} us per point-step "
          f"(loop: {1e6 * lp['run_s'] / (lp['steps_mean'] * ref):.1f} us per step); compile "
          f"{s['compile_s']:.1f} s once per chunk shape (loop: {lp['compile_s']:.1f} s).")
    if a.json:
        print(json.dumps({"t_end_s": t_end, "rows": {str(k): v for k, v in rows.items()},
                          "scipy": sc}))


if __name__ == "__main__":
    main()
