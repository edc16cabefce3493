"""Core benchmark: 10 s of the worn-flange 2TE116 locomotive at 30 m/s on this machine.

Prints a Markdown table: run time after compilation, compile time, gradient/forward time
ratio (forward mode and reverse mode), and the ratio against SciPy's ``solve_ivp`` (LSODA, same rtol/atol, on the same jitted
vector field in the same scaled variables). Usage: ``python benchmarks/bench_core.py``.
"""

from __future__ import annotations

import json
import os
import platform
import sys
import time

import jax
import jax.numpy as jnp
import numpy as np
from scipy.integrate import solve_ivp

import wheelrail as wr
from wheelrail.dynamics.simulation import _scaled_field, _state_scale, solve

RTOL, ATOL = 1e-6, 1e-8
T_END, SPEED = 10.0, 30.0
KICK = {"bogie1.y": 0.008, "ws1.y": 0.008, "ws2.y": 0.008, "ws3.y": 0.008}


def best_of(fn, n=5):
    times = []
    for _ in range(n):
        t0 = time.perf_counter()
        jax.block_until_ready(fn())
        times.append(time.perf_counter() - t0)
    return float(np.median(times)), float(np.min(times))


def main(argv=None):
    model = wr.bundled_vehicle("loco_2te116_worn")
    ts = jnp.linspace(0.0, T_END, 1001)
    y0 = model.initial_state(SPEED, **KICK)
    iy = model.state_names().index("ws1.y")

    def forward(v):
        return solve(model, v, model.initial_state(v, **KICK), ts, solver="tsit5", rtol=RTOL,
                     atol=ATOL)

    def scalar(v):
        return jnp.mean(forward(v).ys[:, iy] ** 2)

    fwd = jax.jit(forward)
    t0 = time.perf_counter()
    raw = jax.block_until_ready(fwd(SPEED))
    first = time.perf_counter() - t0
    run_med, run_min = best_of(lambda: fwd(SPEED))
    compile_s = first - run_med
    steps = int(raw.num_steps)

    grad = jax.jit(jax.grad(scalar))
    jax.block_until_ready(grad(SPEED))
    grad_med, _ = best_of(lambda: grad(SPEED))

    def scalar_fwd(v):
        raw = solve(model, v, model.initial_state(v, **KICK), ts, solver="tsit5", rtol=RTOL,
                    atol=ATOL, adjoint="forward")
        return jnp.mean(raw.ys[:, iy] ** 2)

    jvp = jax.jit(lambda v: jax.jvp(scalar_fwd, (v,), (1.0,)))
    jax.block_until_ready(jvp(SPEED))
    jvp_med, _ = best_of(lambda: jvp(SPEED))

    # SciPy LSODA on the same jitted vector field, same scaled variables and tolerances
    args = model.run_args(SPEED)
    scale = _state_scale(model, args.speed)
    f_jit = jax.jit(lambda t, z: _scaled_field(t, z, (args, scale)))
    f_jit(0.0, y0 / scale).block_until_ready()
    z0 = np.asarray(y0 / scale)
    n_calls = [0]

    def f_np(t, z):
        n_calls[0] += 1
        return np.asarray(f_jit(t, z))

    t0 = time.perf_counter()
    sp = solve_ivp(f_np, (0.0, T_END), z0, method="LSODA", rtol=RTOL, atol=ATOL,
                   t_eval=np.asarray(ts))
    scipy_s = time.perf_counter() - t0
    ys_sp = sp.y.T * np.asarray(scale)
    diff = float(np.max(np.abs(ys_sp[:, iy] - np.asarray(raw.ys[:, iy]))))

    rows = [
        ("10 s run at 30 m/s, after compilation", f"{run_med:.3f} s", "<= 0.2 s"),
        ("compile time (first call - run)", f"{compile_s:.2f} s", "<= 10 s"),
        ("gradient / forward time, forward mode (jvp)", f"{jvp_med / run_med:.2f}", "<= 4"),
        ("gradient / forward time, reverse mode (grad)", f"{grad_med / run_med:.2f}", "<= 4"),
        ("SciPy solve_ivp LSODA / wheelrail", f"{scipy_s / run_med:.1f}x ({scipy_s:.2f} s)", ">= 10x"),
    ]
    print(f"wheelrail core benchmark - {platform.processor() or platform.machine()}, "
          f"{os.cpu_count()} cores, jax {jax.__version__}, Python {sys.version.split()[0]}")
    print(f"Tsit5, rtol {RTOL:g}, atol {ATOL:g} (scaled state), {steps} steps, "
          f"{1e6 * run_med / steps:.1f} us/step; LSODA: {n_calls[0]} field calls, "
          f"status {sp.status}, max |dy1| vs wheelrail {diff * 1e3:.3f} mm")
    print()
    print("| quantity | measured | target |")
    print("|---|---|---|")
    for r in rows:
        print(f"| {r[0]} | {r[1]} | {r[2]} |")
    if "--json" in (argv or sys.argv[1:]):
        print(json.dumps({"run_s": run_med, "run_min_s": run_min, "compile_s": compile_s,
                          "grad_over_forward": grad_med / run_med, "jvp_over_forward": jvp_med / run_med, "scipy_s": scipy_s,
                          "scipy_ratio": scipy_s / run_med, "steps": steps}))


if __name__ == "__main__":
    main()
