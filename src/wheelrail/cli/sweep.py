"""``wheelrail sweep``: argument parsing and the command."""

from __future__ import annotations

from pathlib import Path

from ._common import InputError, add_command, add_config, output_path

__all__ = ["cmd_sweep", "register"]


def register(subparsers):
    """Register ``wheelrail sweep CONFIG.toml --out DIR [--quiet]`` on the CLI's subparsers."""
    sw = add_command(
        subparsers,
        cmd_sweep,
        "sweep",
        help="parameter sweep (speeds x vehicle parameters) from a TOML file",
        description="Run a vehicle over a grid of speeds and vehicle parameters (vehicle-file "
        "keys such as flange.f0, geometry.conicity, primary.k_y[0]) described in "
        "CONFIG.toml (docs/sweep_format.md), batched with vmap, chunked to a "
        "memory limit, locally or on Dask. Writes DIR/sweep.csv (one row per "
        "point), DIR/sweep.json (config, timings, steps, table) and DIR/sweep.png.",
    )
    add_config(sw, "docs/sweep_format.md")
    sw.add_argument("--out", required=True, metavar="DIR", type=output_path("--out", "folder"),
                    help="output folder")
    sw.add_argument("--quiet", action="store_true", help="no progress bar")
    return sw


def cmd_sweep(args) -> int:
    """``wheelrail sweep``: bad configuration → :class:`wheelrail.InputError` (one line,
    exit 2, every check before anything runs); every point failed → SolveError (exit 1);
    nothing is written half-way."""
    from ..io.sweep_config import load_sweep_config
    from ..jobs.sweep import run_sweep_config

    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise InputError(f"--out: {out} exists and is not a folder")
    cfg = load_sweep_config(args.config)
    res = run_sweep_config(cfg, out, progress=not args.quiet)
    inf = res.info
    print(
        f"{res.n_points} points in {inf['n_chunks']} chunks of {inf['chunk_size']} "
        f"({inf['backend']}): {inf['wall_s']:.1f} s wall, compile {inf['compile_s']:.1f} s"
        f"{' (stored program)' if inf.get('program_store') == 'loaded' else ''}, "
        f"steps mean {inf['steps']['mean']:.0f} / max {inf['steps']['max']}"
    )
    if res.n_failed:
        first = next(m for m, st in zip(res.table["message"], res.table["status"])
                     if st == "failed")
        print(f"{res.n_failed} of {res.n_points} points failed (first: {first})")
    if res.n_limit_states:
        print(f"{res.n_limit_states} of {res.n_points} points reached a limit state:")
        for line in res.limit_state_lines():
            print(f"  {line}")
    print(f"wrote {out / 'sweep.csv'}, {out / 'sweep.json'}, {out / 'sweep.png'}")
    return 0
