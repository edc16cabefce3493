"""Cost of 30 parameter sensitivities against one forward run, and against central differences.

The result is the smooth maximum flange force of the worn 2TE116 locomotive over a 2 s run at
30 m/s from the paper's start (leading bogie and its wheelsets displaced 9 mm; flange contact),
constant step 1 ms (2000 Tsit5 steps). Timed, after compilation, as the median of ``--repeat``
calls on this machine:

* one forward run (the value only);
* the 30 derivatives in reverse mode (one ``jax.grad`` through the solve);
* the 30 derivatives in forward mode (``jax.jacfwd``: 30 batched jvps);
* 60 forward runs for central differences (one after the other, as a finite-difference driver
  would make them; and, for reference, as one vmapped batch of 60).

It prints each time, its ratio to one forward run, and the agreement of the two modes with
the central differences (relative step 1e-5) over the parameters whose elasticity exceeds
1e-4 of the largest. ``--quick``: a 0.3 s run and one repeat (a smoke test, not a timing).

    python benchmarks/bench_sensitivity.py [--quick] [--repeat 5] [--json out.json]

Run it on an otherwise idle machine: the ratios are what matters.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time

import wheelrail  # noqa: F401  (before JAX: x64 and wheelrail's XLA CPU flag, docs/compilation_cache.md)
import jax
import jax.numpy as jnp
import numpy as np

import wheelrail as wr
from wheelrail.analysis import sensitivity as S

#: 30 parameters across every group of the model (vehicle-file keys).
PARAMETERS = [
    "geometry.r0", "geometry.half_contact_base", "geometry.conicity", "geometry.flange_clearance",
    "geometry.flange_angle", "geometry.flange_dr", "geometry.flange_offset",
    "flange.f0", "flange.rail_stiffness",
    "creep.psi0", "creep.cx", "creep.cy", "creep.ex", "creep.ey",
    "wheelset.mass[0]", "wheelset.mass[1]", "wheelset.mass[2]", "wheelset.yaw_inertia[0]",
    "primary.k_y[0]", "primary.k_y[1]", "primary.k_y[2]",
    "primary.k_psi[0]", "primary.k_psi[1]", "primary.k_psi[2]",
    "primary.c_y[0]", "primary.c_psi[0]", "secondary.k_y[0]", "secondary.c_y[0]",
    "bogie.mass[0]", "carbody.mass",
]


def _timed(fn, arg, repeat):
    out = jax.block_until_ready(fn(arg))  # compile and warm up
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = jax.block_until_ready(fn(arg))
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def run(quick: bool = False, repeat: int = 5, rel_step: float = 1e-5) -> dict:
    model = wr.bundled_vehicle("loco_2te116_worn")
    t_end = 0.3 if quick else 2.0
    repeat = 1 if quick else repeat
    res = S.max_flange_force(30.0, t_end, kick=0.009, fixed_dt=1e-3)
    f_rev, p0, params = S.parameter_function(model, res, PARAMETERS, adjoint="reverse")
    f_fwd, _, _ = S.parameter_function(model, res, PARAMETERS, adjoint="forward")
    assert len(params) == 30
    p = jnp.asarray(p0)
    scale = np.where(p0 != 0, np.abs(p0), 1.0)
    steps = jnp.asarray(np.eye(p0.size) * (rel_step * scale))

    value = jax.jit(f_rev)
    grad = jax.jit(jax.grad(f_rev))
    jac = jax.jit(jax.jacfwd(f_fwd))
    batch = jax.jit(jax.vmap(f_rev))

    def fd_sequential(q):
        vals = [value(q + steps[i]) for i in range(p0.size)]
        vals += [value(q - steps[i]) for i in range(p0.size)]
        return jnp.stack(vals)

    def fd_batched(q):
        return jnp.concatenate([batch(q + steps), batch(q - steps)])

    t_f, f0 = _timed(value, p, repeat)
    t_rev, g_rev = _timed(grad, p, repeat)
    t_fwd, g_fwd = _timed(jac, p, repeat)
    t_fd, vals = _timed(fd_sequential, p, repeat)
    t_fdb, _ = _timed(fd_batched, p, repeat)
    vals = np.asarray(vals)
    g_fd = (vals[: p0.size] - vals[p0.size:]) / (2 * rel_step * scale)
    f0 = float(f0)
    e_fd = scale * g_fd / f0
    floor = 1e-4 * np.max(np.abs(e_fd))
    sel = np.abs(e_fd) > floor

    def worst(g):
        e = scale * np.asarray(g) / f0
        return float(np.max(np.abs(e[sel] - e_fd[sel]) / np.abs(e_fd[sel]))) if sel.any() else 0.0

    return {
        "vehicle": model.name, "t_end_s": t_end, "steps": int(round(t_end / 1e-3)),
        "n_parameters": len(params), "value_N": f0, "repeat": repeat,
        "times_s": {"forward_run": t_f, "reverse_30": t_rev, "forward_mode_30": t_fwd,
                    "central_diff_60_runs": t_fd, "central_diff_60_vmapped": t_fdb},
        "agreement_vs_central_differences": {
            "relative_step": rel_step, "floor_elasticity": float(floor),
            "checked_parameters": int(sel.sum()), "reverse_max_rel": worst(g_rev),
            "forward_max_rel": worst(g_fwd),
            "reverse_vs_forward_max_rel": float(np.max(np.abs(np.asarray(g_rev) - np.asarray(g_fwd))
                                                       / np.maximum(np.abs(np.asarray(g_fwd)), 1e-300))),
        },
        "quick": quick,
    }


def format_report(r: dict) -> str:
    t = r["times_s"]
    base = t["forward_run"]
    lines = [f"{r['vehicle']}: smooth max flange force over {r['t_end_s']:g} s "
             f"({r['steps']} constant steps), {r['n_parameters']} parameters, "
             f"median of {r['repeat']}" + ("  [--quick: smoke run, not a timing]" if r["quick"] else ""),
             f"{'what':34s}{'time, s':>10s}{'x forward run':>15s}"]
    labels = {"forward_run": "one forward run (value)",
              "reverse_30": "30 sensitivities, reverse mode",
              "forward_mode_30": "30 sensitivities, forward mode",
              "central_diff_60_runs": "60 central-difference runs",
              "central_diff_60_vmapped": "60 central-difference runs (vmap)"}
    for k, lab in labels.items():
        lines.append(f"{lab:34s}{t[k]:10.3f}{t[k] / base:15.1f}")
    a = r["agreement_vs_central_differences"]
    lines.append(f"agreement with central differences (step {a['relative_step']:g} relative, "
                 f"{a['checked_parameters']} parameters with |elasticity| > "
                 f"{a['floor_elasticity']:.2g}): reverse {a['reverse_max_rel']:.1e}, "
                 f"forward {a['forward_max_rel']:.1e} (max relative); reverse vs forward "
                 f"{a['reverse_vs_forward_max_rel']:.1e}")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="0.3 s run, one repeat (smoke test)")
    ap.add_argument("--repeat", type=int, default=5, help="timed repeats (median)")
    ap.add_argument("--json", help="also write the numbers to this JSON file")
    args = ap.parse_args(argv)
    r = run(quick=args.quick, repeat=max(1, args.repeat))
    print(format_report(r))
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(r, fh, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
