"""Core benchmark: 10 s of the worn-flange 2TE116 locomotive at 30 m/s on this machine.

Prints a Markdown table: run time after compilation, compile time, gradient/forward time
ratios (reverse mode ``jax.grad`` and forward mode ``jax.jvp``, one parameter: the speed) for
the adaptive solve (Tsit5, rtol 1e-6) and for constant 1 ms steps (wheelrail's scan, the
default for a save grid on the step grid, and diffrax's loop, side by side), and the ratio against
SciPy's ``solve_ivp`` (LSODA, same rtol/atol, on the same jitted vector field in the same
scaled variables). Every time is the median of 5 runs after compilation; each ratio divides by
the forward run of the same solve. Usage: ``python benchmarks/bench_core.py [--json]``.
"""

from __future__ import annotations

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

RTOL, ATOL = 1e-6, 1e-8
T_END, SPEED = 10.0, 30.0
FIXED_DT = 1e-3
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

    def forward(v, adjoint="reverse", **kw):
        return solve(model, v, model.initial_state(v, **KICK), ts, solver="tsit5", rtol=RTOL,
                     atol=ATOL, adjoint=adjoint, **kw)

    fwd = jax.jit(forward)
    t0 = time.perf_counter()
    raw = jax.block_until_ready(fwd(SPEED))
    first = time.perf_counter() - t0
    run_med, run_min = best_of(lambda: fwd(SPEED))
    compile_s = first - run_med
    steps = int(raw.num_steps)

    def ratios(**kw):
        """(reverse / forward, jvp / forward, forward [s], compile [s] of the three programs)
        of the mean square of ws1.y."""
        def scalar(v, adjoint="reverse"):
            return jnp.mean(forward(v, adjoint, **kw).ys[:, iy] ** 2)

        f = jax.jit(lambda v: forward(v, **kw).ys)
        grad = jax.jit(jax.grad(scalar))
        jvp = jax.jit(lambda v: jax.jvp(lambda v: scalar(v, "forward"), (v,), (1.0,)))
        compile_s = 0.0
        for fn in (f, grad, jvp):
            t0 = time.perf_counter()
            fn.lower(SPEED).compile()
            compile_s += time.perf_counter() - t0
            jax.block_until_ready(fn(SPEED))
        f_med, _ = best_of(lambda: f(SPEED))
        grad_med, _ = best_of(lambda: grad(SPEED))
        jvp_med, _ = best_of(lambda: jvp(SPEED))
        return grad_med / f_med, jvp_med / f_med, f_med, compile_s

    rev_a, jvp_a, _, _ = ratios()
    n_fixed = round(T_END / FIXED_DT)
    # constant steps on the save grid: wheelrail's scan (the default) and diffrax's loop,
    # side by side in this run
    rev_c, jvp_c, run_c, comp_c = ratios(fixed_dt=FIXED_DT, max_steps=n_fixed + 10)
    rev_d, jvp_d, run_d, comp_d = ratios(fixed_dt=FIXED_DT, max_steps=n_fixed + 10,
                                         loop="diffrax")
    ys_c = jax.jit(lambda v: forward(v, fixed_dt=FIXED_DT, max_steps=n_fixed + 10).ys)(SPEED)
    ys_d = jax.jit(lambda v: forward(v, fixed_dt=FIXED_DT, max_steps=n_fixed + 10,
                                     loop="diffrax").ys)(SPEED)
    scan_diff = float(jnp.max(jnp.abs(ys_c[:, iy] - ys_d[:, iy])))

    # SciPy LSODA on the same jitted vector field, same scaled variables and tolerances
    args = model.run_args(SPEED)
    scale = state_scale(model, args.speed)
    f_jit = jax.jit(lambda t, z: scaled_field(t, z, (args, scale)))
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
        ("reverse mode (grad) / forward, adaptive", f"{rev_a:.2f}", "<= 3"),
        ("forward mode (jvp) / forward, adaptive", f"{jvp_a:.2f}", "<= 2"),
        (f"reverse mode (grad) / forward, constant {FIXED_DT * 1e3:g} ms steps (scan)",
         f"{rev_c:.2f}", "<= 3"),
        (f"forward mode (jvp) / forward, constant {FIXED_DT * 1e3:g} ms steps (scan)",
         f"{jvp_c:.2f}", "<= 2"),
        (f"reverse mode (grad) / forward, constant {FIXED_DT * 1e3:g} ms steps (diffrax loop)",
         f"{rev_d:.2f}", "<= 3"),
        (f"forward mode (jvp) / forward, constant {FIXED_DT * 1e3:g} ms steps (diffrax loop)",
         f"{jvp_d:.2f}", "<= 2"),
        ("constant steps, forward run: scan / diffrax loop",
         f"{run_c:.3f} s / {run_d:.3f} s", ""),
        ("constant steps, compile of value + grad + jvp: scan / diffrax loop",
         f"{comp_c:.2f} s / {comp_d:.2f} s", ""),
        ("SciPy solve_ivp LSODA / wheelrail", f"{scipy_s / run_med:.1f}x ({scipy_s:.2f} s)", ">= 10x"),
    ]
    print(f"wheelrail core benchmark - {platform.processor() or platform.machine()}, "
          f"{os.cpu_count()} cores, jax {jax.__version__}, Python {sys.version.split()[0]}")
    print(f"Tsit5, rtol {RTOL:g}, atol {ATOL:g} (scaled state), {steps} steps, "
          f"{1e6 * run_med / steps:.1f} us/step; LSODA: {n_calls[0]} field calls, "
          f"status {sp.status}, max |dy1| vs wheelrail {diff * 1e3:.3f} mm; constant steps: "
          f"{n_fixed} steps, forward {run_c:.3f} s (scan; max |dy1| scan vs diffrax loop "
          f"{scan_diff * 1e3:.1e} mm)")
    print()
    print("| quantity | measured | target |")
    print("|---|---|---|")
    for r in rows:
        print(f"| {r[0]} | {r[1]} | {r[2]} |")
    if "--json" in (argv or sys.argv[1:]):
        print(json.dumps({"run_s": run_med, "run_min_s": run_min, "compile_s": compile_s,
                          "grad_over_forward": rev_a, "jvp_over_forward": jvp_a,
                          "grad_over_forward_fixed_dt": rev_c, "jvp_over_forward_fixed_dt": jvp_c,
                          "forward_fixed_dt_s": run_c, "compile_fixed_dt_s": comp_c,
                          "grad_over_forward_fixed_dt_diffrax": rev_d,
                          "jvp_over_forward_fixed_dt_diffrax": jvp_d,
                          "forward_fixed_dt_diffrax_s": run_d, "compile_fixed_dt_diffrax_s": comp_d,
                          "scipy_s": scipy_s,
                          "scipy_ratio": scipy_s / run_med, "steps": steps}))


if __name__ == "__main__":
    main()
