"""Issue 13's checks on a locomotive (too long for the test suite): the limit-cycle branch by
continuation, its fold, the fold's gradient against central differences of the fold speed,
the fold with halved steps, and 200 s brute-force runs from the stable cycle at
V_fold ± 0.2 m/s. Prints one block of figures (docs/continuation.md quotes them).

    .venv/bin/python benchmarks/continuation_loco.py [loco_2te116_worn] [--fast]

``--fast`` skips the step-halving continuation and the brute-force runs.
"""

from __future__ import annotations

import sys
import time

import wheelrail  # noqa: F401  (before JAX: x64 and wheelrail's XLA CPU flag, docs/compilation_cache.md)
import jax

jax.config.update("jax_enable_x64", True)

import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

from wheelrail.analysis import continuation as C  # noqa: E402
from wheelrail.dynamics.parameters import get_parameter, set_parameter  # noqa: E402
from wheelrail.dynamics.simulation import solve  # noqa: E402
from wheelrail.io import bundled_vehicle  # noqa: E402

NAMES = ["geometry.flange_clearance", "geometry.conicity", "flange.f0"]
UNITS = {"geometry.flange_clearance": "m/s per m", "geometry.conicity": "m/s per unit",
         "flange.f0": "m/s per unit"}


def main(argv):
    name = next((a for a in argv if not a.startswith("--")), "loco_2te116_worn")
    fast = "--fast" in argv
    model = bundled_vehicle(name)
    t0 = time.perf_counter()
    branch = C.continue_limit_cycles(model, mode="bogie", v_top=60.0, beyond_fold=0.3)
    t_branch = time.perf_counter() - t0
    sh = branch.shooter
    print(f"{name}: {branch.report()}")
    print(f"branch: {len(branch.orbits)} orbits in {t_branch:.1f} s (with compilation), "
          f"{branch.n_jacobians} Jacobians, {sh.n_residuals} residual solves")
    t0 = time.perf_counter()
    again = C.continue_limit_cycles(model, mode="bogie", v_top=60.0, beyond_fold=0.3)
    t_again = time.perf_counter() - t0
    print(f"the same continuation again (compiled): {t_again:.1f} s, "
          f"{t_again / len(again.orbits):.2f} s per orbit (continuation step); fold "
          f"{again.nonlinear_critical_speed:.6f} m/s")
    # the cost of one Jacobian and one residual, compiled
    args = sh.flow_args(branch.folds[0].w)
    for fn, label in ((C._flow_and_jacobian, "Jacobian (n+2 tangents)"),
                      (C._flow_only, "residual")):
        jax.block_until_ready(fn(*args))
        t1 = time.perf_counter()
        for _ in range(3):
            jax.block_until_ready(fn(*args))
        print(f"one {label}: {(time.perf_counter() - t1) / 3:.3f} s")
    fold = min(branch.folds, key=lambda f: f.speed)
    t1 = time.perf_counter()
    grad = C.fold_gradient(fold, NAMES)
    print(f"fold {fold.speed:.6f} m/s, amplitude {fold.orbit.amplitude * 1e3:.3f} mm, "
          f"period {fold.orbit.period:.4f} s; gradient in {time.perf_counter() - t1:.1f} s")
    for n in NAMES:
        v = float(get_parameter(model, n))
        h = 1e-3 * abs(v)
        vp = C.refine_fold(set_parameter(model, n, v + h), fold).speed
        vm = C.refine_fold(set_parameter(model, n, v - h), fold).speed
        cd = (vp - vm) / (2 * h)
        print(f"  d V_fold / d {n}: {grad[n]:.8g} (IFT)  {cd:.8g} (central, h = {h:.3g})  "
              f"rel. diff {abs(grad[n] / cd - 1):.2e}  [{UNITS[n]}]")
    fine = C.refine_fold(model, fold, n_steps=2 * branch.n_steps)
    print(f"fold with {2 * branch.steps_per_period} steps per period: {fine.speed:.6f} m/s "
          f"(change {fine.speed - fold.speed:+.2e} m/s)")
    if fast:
        return
    half = C.continue_limit_cycles(model, mode="bogie", v_top=60.0, beyond_fold=0.3,
                                   ds=0.025, ds_max=0.25)
    fh = min(half.folds, key=lambda f: f.speed)
    print(f"fold with halved continuation steps: {fh.speed:.6f} m/s "
          f"(change {fh.speed - fold.speed:+.2e} m/s)")
    stable = [o for o in branch.orbits if o.stable and o.speed > fold.speed]
    start = min(stable, key=lambda o: abs(o.speed - fold.speed - 0.2))
    orb = C.periodic_orbit(model, fold.speed + 0.2, start.state, start.period,
                           n_steps=branch.n_steps, scale=sh.scale, symmetric=branch.symmetric)
    iy = model.state_names().index("ws1.y")
    ts = jnp.linspace(0.0, 200.0, 20001)
    for v in (fold.speed + 0.2, fold.speed - 0.2):
        t1 = time.perf_counter()
        raw = solve(model, v, jnp.asarray(orb.state), ts, solver="tsit5", rtol=1e-9,
                    atol=1e-11, adjoint="forward", max_steps=4_000_000)
        ys, tt = np.asarray(raw.ys), np.asarray(ts)
        env = [np.max(np.abs(ys[(tt >= a) & (tt < a + 10.0), iy])) * 1e3
               for a in (0.0, 50.0, 100.0, 150.0, 190.0)]
        print(f"200 s run at {v:.4f} m/s from the stable cycle of {orb.speed:.4f} m/s "
              f"({orb.amplitude * 1e3:.3f} mm): max |ws1.y| per 10 s window at 0/50/100/150/190 s "
              + " / ".join(f"{e:.3f}" for e in env) + f" mm ({time.perf_counter() - t1:.0f} s)")


if __name__ == "__main__":
    main(sys.argv[1:])
