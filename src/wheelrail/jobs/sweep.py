r"""Parameter sweeps at scale: many runs of one vehicle, batched with ``vmap``, chunked to a
memory budget, sharded over local devices or spread over a Dask cluster.

A sweep is a list of *points*. Each point sets the running speed (``"speed"``, m/s) and any
number of vehicle parameters addressed by a dotted path into the
:class:`~wheelrail.dynamics.vehicle.VehicleModel` pytree: ``"flange.f0"``, ``"geometry.conicity"``,
``"geometry.flange_clearance"``, ``"creep.cx"``, ``"creep.psi0"``, ``"primary.k_y"`` (no index:
every element of the per-body array), ``"primary.k_y[0]"`` (one element). :func:`grid` builds
the Cartesian product of axes; a dict of equal-length arrays is a list of points as it is.

:func:`run_sweep` runs every point from the same start (default: the paper's, the leading bogie
and its wheelsets displaced by 8 mm), saves wheelset 1's lateral displacement on a modest grid
(200 Hz by default) and reduces each run to a few metrics inside the batched JAX function
(:data:`METRICS`; ``period`` and ``wavelength`` come from the zero crossings of the saved
``ws1.y``, in numpy, after each chunk). A failed solve (diffrax result ≠ 0, or a non-finite
state) is a row with ``success = False``, diffrax's message and NaN metrics; the other rows of
its batch are unaffected (the failed run's states are replaced before post-processing, so no
NaN spreads).

How it runs
-----------
* **Chunks.** The points are cut into chunks of equal size; the last one is padded (with
  copies of the last point, dropped afterwards), so the batch function compiles once. The
  chunk size is chosen from :func:`estimate_point_mb` (saved grid × states × 8 bytes, plus the
  contact quantities on the grid, times a safety factor for solver and XLA temporaries) so that
  one chunk fits ``memory_limit_mb``; ``chunk_size=0`` asks for a single chunk and refuses,
  before running, a sweep whose estimate exceeds the limit.
* **Devices.** With several local JAX devices (GPUs, or CPU devices made with
  ``XLA_FLAGS=--xla_force_host_platform_device_count=N``), each chunk's batch axis is sharded
  over a 1-D :class:`jax.sharding.Mesh` of the devices (``NamedSharding``); the chunk size is
  rounded to a multiple of the device count.
* **Dask.** ``backend="dask"`` sends each chunk as a task to a ``dask.distributed`` client (the
  one given, or a ``LocalCluster(n_workers=2, threads_per_worker=1, processes=True)`` made and
  closed inside). Each worker process imports wheelrail and compiles the chunk function once
  (compile cost is paid per worker, then cached there for the sweep); the rows are gathered in
  order, so the table is the same as the local backend's.
* **Threads.** On one CPU device, XLA runs a batch on one core. Chunks are therefore run
  concurrently by ``threads`` Python threads (default: the cores this process may use; JAX
  releases the GIL while a compiled chunk runs), each calling the same compiled executable.
  The memory budget is shared: at most ``memory_limit_mb / threads`` per chunk. On an
  accelerator, or with several devices (sharding), ``threads`` defaults to 1.
* **Order.** vmap runs a batch for as many steps as its slowest member needs, and the step
  count depends mostly on the speed, so the points are run in order of speed (a stable sort)
  and the rows put back in the caller's order afterwards: chunks of similar points waste less.
"""

from __future__ import annotations

from .._util.errors import SolveError

from .._util.errors import InputError

import csv
import functools
import io
import json
import math
import os
import re
import time
import uuid
from dataclasses import dataclass, field
from pathlib import Path

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

__all__ = [
    "METRICS",
    "DEFAULT_METRICS",
    "Grid",
    "SweepResult",
    "SweepConfigError",
    "grid",
    "run_sweep",
    "parameter_names",
    "set_parameter",
    "estimate_point_mb",
    "load_sweep_config",
    "run_sweep_config",
    "plot_sweep",
    "add_sweep_parser",
    "cmd_sweep",
]

#: Metrics a sweep can compute (name: meaning, unit). "Window" is ``t >= settle``.
METRICS = {
    "max_abs_y1": "largest |ws1.y| over the whole run (transient included) [m]",
    "hunting_amplitude": "largest |ws1.y| in the window t >= settle [m]",
    "period": "period of ws1.y from its upward zero crossings in the window [s] "
              "(nan with fewer than 3 crossings)",
    "wavelength": "speed x period [m]",
    "max_abs_psi": "largest |yaw| of any wheelset in the window [rad]",
    "max_N2": "largest flange normal force of any wheel in the window [N]",
    "max_Y_over_Q": "largest derailment quotient -s*Y/Q (static Q) of any wheel in the "
                    "window [-]",
}
DEFAULT_METRICS = ("max_abs_y1", "hunting_amplitude", "period", "max_N2", "max_Y_over_Q")
_NUMPY_METRICS = ("period", "wavelength")  # from the saved ws1.y, after the chunk

#: Default start: the paper's (leading bogie and its wheelsets shifted by this), m.
DEFAULT_KICK = 0.008

#: Saved grid of the metrics and histories [Hz].
DEFAULT_SAVE_HZ = 200.0

#: Safety factor of :func:`estimate_point_mb` over the arrays it counts (solver and XLA
#: temporaries). Calibrated with ``jax.jit(...).lower(...).compile().memory_analysis()`` on CPU:
#: the compiled chunk function's temporaries per point were 0.043 MB (wheelset_elastic) and
#: 0.29 MB (loco_2te116_worn) for 401 saved times, about half of this estimate (XLA fuses the
#: contact post-processing, so it adds little). ``SweepResult.info["chunk_mb_compiled"]``
#: reports the measured figure of each sweep.
MEMORY_FACTOR = 1.5

# ---------------------------------------------------------------------------------------------
# parameters
# ---------------------------------------------------------------------------------------------

_SUSPENSION_DIMS = {"k_y": "stiffness", "c_y": "damping", "k_psi": "rot_stiffness",
                    "c_psi": "rot_damping"}
_BODY_DIMS = {"mass": "mass", "yaw_inertia": "inertia", "spin_inertia": "inertia",
              "wheel_load": "force", "x": "length"}
#: Units of the parameters a config file may give with a unit ("8 mm"); others are taken as
#: numbers in SI, or by the unit's own dimension.
PARAMETER_DIMENSIONS = {
    "speed": "speed",
    "geometry.r0": "length", "geometry.b": "length", "geometry.flange_clearance": "length",
    "geometry.flange_dr": "length", "geometry.flange_offset": "length",
    "geometry.flange_angle": "angle", "geometry.conicity": "dimensionless",
    "geometry.wear": "length",
    "flange.f0": "dimensionless", "flange.rail_stiffness": "stiffness",
    "flange.onset_width": "length", "flange.v_reg": "speed",
    **{f"{s}.{k}": d for s in ("primary", "secondary") for k, d in _SUSPENSION_DIMS.items()},
    **{f"{s}.{k}": d for s in ("wheelsets", "bogies", "carbody") for k, d in _BODY_DIMS.items()},
}

_PATH_RE = re.compile(r"^([A-Za-z_]\w*(?:\.[A-Za-z_]\w*)*)(?:\[(-?\d+)\])?$")


def _leaves(model) -> dict:
    """Settable leaves of a model: dotted name -> shape (scalars and 1-D arrays, non-empty)."""
    out = {}
    for path, leaf in jax.tree_util.tree_flatten_with_path(model)[0]:
        if not all(isinstance(k, jax.tree_util.GetAttrKey) for k in path):
            continue
        shape = tuple(np.shape(leaf))
        if len(shape) > 1 or (shape and shape[0] == 0):
            continue
        if not np.issubdtype(np.asarray(leaf).dtype, np.floating):
            continue
        out[".".join(k.name for k in path)] = shape
    return out


def parameter_names(model) -> list[str]:
    """Every name a sweep can set on ``model``: ``speed`` and the dotted paths of its scalar
    and per-body parameters (a per-body array also takes an index, ``primary.k_y[0]``)."""
    return ["speed", *_leaves(model)]


@dataclass(frozen=True)
class _Param:
    name: str  # as given, e.g. "primary.k_y[0]"
    attrs: tuple  # ("primary", "k_y")
    index: int | None
    shape: tuple

    def get(self, model):
        return functools.reduce(getattr, self.attrs, model)

    def apply(self, model, value):
        old = self.get(model)
        value = jnp.asarray(value, dtype=jnp.result_type(float))
        if self.index is None:
            new = jnp.broadcast_to(value, self.shape).astype(value.dtype)
        else:
            new = jnp.asarray(old, dtype=value.dtype).at[self.index].set(value)
        return eqx.tree_at(self.get, model, new)


def _parse_param(model, name: str, leaves=None) -> _Param:
    leaves = _leaves(model) if leaves is None else leaves
    m = _PATH_RE.match(name.strip()) if isinstance(name, str) else None
    base = m.group(1) if m else None
    if base not in leaves:
        examples = ", ".join(parameter_names(model))
        raise ValueError(f"unknown parameter '{name}' for vehicle '{model.name}' (valid: "
                         f"{examples}; a per-body array takes an index, e.g. primary.k_y[0])")
    shape = leaves[base]
    index = None
    if m.group(2) is not None:
        index = int(m.group(2))
        if not shape:
            raise ValueError(f"parameter '{name}': {base} is a scalar, drop the index")
        if not 0 <= index < shape[0]:
            raise ValueError(f"parameter '{name}': index {index} out of range ({base} has "
                             f"{shape[0]} elements, 0..{shape[0] - 1})")
    return _Param(name, tuple(base.split(".")), index, shape)


def set_parameter(model, name: str, value):
    """Copy of ``model`` with parameter ``name`` (see :func:`parameter_names`) set to
    ``value``: an index sets one element, no index every element of an array field. Pure
    (``eqx.tree_at``), so it works on traced values inside ``vmap``/``grad``."""
    return _parse_param(model, name).apply(model, value)


# ---------------------------------------------------------------------------------------------
# points
# ---------------------------------------------------------------------------------------------

class Grid(dict):
    """The points of a Cartesian product (a dict of equal-length columns, first axis slowest),
    with ``axes``: each axis's own values, in order."""

    axes: dict

    def __init__(self, columns, axes):
        super().__init__(columns)
        self.axes = axes


def _axis_values(name, values) -> np.ndarray:
    arr = np.atleast_1d(np.asarray(values, dtype=float)).ravel()
    if arr.size == 0:
        raise ValueError(f"grid: axis '{name}' is empty (give at least one value)")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"grid: axis '{name}' has non-finite values")
    return arr


def grid(axes: dict | None = None, /, **more) -> Grid:
    """Cartesian product of axes: ``grid(speed=np.linspace(10, 40, 16), **{"flange.f0":
    [0.2, 0.3]})`` or ``grid({"speed": [...], "geometry.conicity": [...]})``. The first axis
    varies slowest. Returns a :class:`Grid` (a dict of columns of length ∏ n_i)."""
    ax = dict(axes or {})
    ax.update(more)
    if not ax:
        raise ValueError("grid: no axes given")
    vals = {k: _axis_values(k, v) for k, v in ax.items()}
    mesh = np.meshgrid(*vals.values(), indexing="ij")
    return Grid({k: m.ravel() for k, m in zip(vals, mesh)}, vals)


def _columns(points) -> tuple[dict, list]:
    if not isinstance(points, dict) or not points:
        raise ValueError("points: give a non-empty dict of equal-length arrays, or grid(...)")
    cols = {}
    for k, v in points.items():
        try:
            arr = np.atleast_1d(np.asarray(v, dtype=float)).ravel()
        except (TypeError, ValueError):
            raise ValueError(f"points: '{k}' is not numeric") from None
        if arr.size == 0:
            raise ValueError(f"points: '{k}' is empty (no points to run)")
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"points: '{k}' has non-finite values")
        cols[k] = arr
    sizes = {k: a.size for k, a in cols.items()}
    if len(set(sizes.values())) > 1:
        raise ValueError("points: columns differ in length ("
                         + ", ".join(f"{k}: {n}" for k, n in sizes.items()) + ")")
    axes = list(getattr(points, "axes", None) or cols)
    return cols, axes


# ---------------------------------------------------------------------------------------------
# memory
# ---------------------------------------------------------------------------------------------

def estimate_point_mb(model, n_save: int) -> float:
    """Rough memory of one point of a batch [MB]: the saved states (diffrax's buffer and the
    masked copy), a few per-wheel contact arrays and ws1.y on the saved grid, 8 bytes each,
    times :data:`MEMORY_FACTOR` for solver and XLA temporaries. Conservative by about 2x on
    CPU (see :data:`MEMORY_FACTOR`)."""
    per_t = 2 * model.n_state + 2 * 2 * model.n_wheelsets + 4
    return MEMORY_FACTOR * n_save * per_t * 8 / 2**20 + 0.01


# ---------------------------------------------------------------------------------------------
# the batched function
# ---------------------------------------------------------------------------------------------

@dataclass
class _Spec:
    """Everything a process needs to build and run the chunk function (picklable: sent to Dask
    workers)."""

    model: object  # VehicleModel with numpy leaves
    params: tuple  # _Param of the non-speed columns, in order
    init: dict
    ts: np.ndarray
    settle: float
    metrics: tuple
    solver: str
    rtol: float
    atol: float
    max_steps: int
    dt: float | None
    keep_histories: bool
    key: str = field(default_factory=lambda: uuid.uuid4().hex)

    def compile_key(self) -> str:
        """What the compiled chunk function depends on besides its arguments (the vehicle's
        array values are arguments): structure, parameter paths, start, grid, settings."""
        import hashlib

        dyn, static = eqx.partition(self.model, eqx.is_array)
        h = hashlib.sha256()
        for part in (str(jax.tree_util.tree_structure(dyn)), repr(static),
                     repr([p.name if hasattr(p, "name") else repr(p) for p in self.params]),
                     repr(sorted(self.init.items())), np.asarray(self.ts).tobytes(),
                     repr((self.settle, self.metrics, self.solver, self.rtol, self.atol,
                           self.max_steps, self.dt, self.keep_histories)),
                     repr([np.shape(x) for x in jax.tree_util.tree_leaves(dyn)])):
            h.update(part if isinstance(part, bytes) else part.encode())
        return h.hexdigest()

    def batch_fn(self):
        from ..analysis.safety import wheel_y_over_q
        from ..dynamics.simulation import postprocess, solve

        dyn0, static = eqx.partition(self.model, eqx.is_array)
        params, init, metrics = self.params, dict(self.init), self.metrics
        ts = jnp.asarray(self.ts)
        i0 = int(np.searchsorted(self.ts, self.settle - 1e-12 * max(1.0, self.settle)))
        nan = jnp.nan

        def one(dyn, speed, pv):
            model = eqx.combine(dyn, static)
            for j, p in enumerate(params):
                model = p.apply(model, pv[j])
            y0 = model.initial_state(speed, **init)
            raw = solve(model, speed, y0, ts, solver=self.solver, rtol=self.rtol,
                        atol=self.atol, max_steps=self.max_steps, fixed_dt=self.dt)
            ok = (raw.result == 0) & jnp.all(jnp.isfinite(raw.ys))
            ys = jnp.where(ok, raw.ys, y0[None, :])  # no NaN from a failed solve downstream
            yw, pw, _, _, con = postprocess(model, speed, ys)
            y1 = yw[:, 0]
            out = {}
            if "max_abs_y1" in metrics:
                out["max_abs_y1"] = jnp.max(jnp.abs(y1))
            if "hunting_amplitude" in metrics:
                out["hunting_amplitude"] = jnp.max(jnp.abs(y1[i0:]))
            if "max_abs_psi" in metrics:
                out["max_abs_psi"] = jnp.max(jnp.abs(pw[i0:]))
            if "max_N2" in metrics:
                out["max_N2"] = jnp.max(con.N2[i0:])
            if "max_Y_over_Q" in metrics:
                yq = wheel_y_over_q(con.Y[i0:], model.wheelsets.wheel_load[:, None])
                out["max_Y_over_Q"] = jnp.max(yq)
            out = {k: jnp.where(ok, v, nan) for k, v in out.items()}
            return out, jnp.where(ok, y1, nan), raw.result, raw.num_steps, ok

        def batch(dyn, speeds, pvals):
            return jax.vmap(one, in_axes=(None, 0, 0))(dyn, speeds, pvals)

        return batch, dyn0

    def finish(self, out, n_real: int) -> dict:
        """numpy columns of a computed chunk (its first ``n_real`` rows): metrics, success,
        message, steps, and the period from the saved ws1.y; plus ``_ws1_y`` with histories."""
        from ..analysis.metrics import hunting_metrics
        from ..dynamics.simulation import result_message

        mets, y1, result, steps, ok = jax.device_get(out)
        y1 = np.asarray(y1)[:n_real]
        result = np.asarray(result)[:n_real]
        ok = np.asarray(ok)[:n_real]
        cols = {k: np.asarray(v, dtype=float)[:n_real] for k, v in mets.items()}
        if any(k in self.metrics for k in _NUMPY_METRICS):
            per = np.full(n_real, np.nan)
            for i in np.nonzero(ok)[0]:
                per[i] = hunting_metrics(self.ts, y1[i], self.settle)["period"]
            cols["period"] = per
        cols["success"] = ok.astype(bool)
        msgs = []
        for c, good in zip(result, ok):
            if good:
                msgs.append("success")
            elif int(c) == 0:
                msgs.append("non-finite state (diffrax reported success)")
            else:
                msgs.append(result_message(int(c)))
        cols["message"] = np.asarray(msgs, dtype=object)
        cols["steps"] = np.asarray(steps, dtype=np.int64)[:n_real]
        if self.keep_histories:
            cols["_ws1_y"] = y1
        return cols


def _devices(devices):
    if devices is None:
        return list(jax.devices())
    if isinstance(devices, int):
        avail = jax.devices()
        if not 1 <= devices <= len(avail):
            raise ValueError(f"devices: {devices} requested, {len(avail)} available")
        return list(avail[:devices])
    return list(devices)


class _Runner:
    """Compiles the chunk function once for one chunk shape (AOT) and runs chunks on the local
    devices, sharding the batch axis when there are several."""

    def __init__(self, spec: _Spec, chunk: int, n_params: int, devices):
        self.spec = spec
        fn, dyn = spec.batch_fn()
        devs = _devices(devices)
        self.n_devices = len(devs)
        if len(devs) > 1:
            from jax.sharding import Mesh, NamedSharding, PartitionSpec

            mesh = Mesh(np.asarray(devs), ("batch",))
            self._batch = NamedSharding(mesh, PartitionSpec("batch"))
            self._rows = NamedSharding(mesh, PartitionSpec("batch", None))
            self._dyn_target = NamedSharding(mesh, PartitionSpec())
        else:
            self._batch = self._rows = devs[0]
            self._dyn_target = devs[0]
        dyn = jax.device_put(dyn, self._dyn_target)
        self.dyn = dyn
        t0 = time.perf_counter()
        sp, pv = self._put(np.ones(chunk), np.ones((chunk, n_params)))
        self.compiled = jax.jit(fn).lower(dyn, sp, pv).compile()
        self.compile_s = time.perf_counter() - t0
        self.compiled_mb = None
        try:
            ma = self.compiled.memory_analysis()
            self.compiled_mb = (ma.temp_size_in_bytes + ma.output_size_in_bytes
                                + ma.argument_size_in_bytes) / 2**20
        except Exception:  # noqa: BLE001  (not every backend reports it)
            pass

    def rebind(self, spec: "_Spec"):
        """Reuse the executable for a spec with the same :meth:`_Spec.compile_key` (only the
        vehicle's array values differ: they are arguments, not constants)."""
        self.spec = spec
        dyn, _ = eqx.partition(spec.model, eqx.is_array)
        self.dyn = jax.device_put(dyn, self._dyn_target)

    def _put(self, speeds, pvals):
        return (jax.device_put(jnp.asarray(speeds, dtype=float), self._batch),
                jax.device_put(jnp.asarray(pvals, dtype=float), self._rows))

    def run(self, speeds, pvals, n_real):
        out = self.compiled(self.dyn, *self._put(speeds, pvals))
        return self.spec.finish(out, n_real)


#: Per-process cache of compiled chunk functions (Dask workers): spec key -> _Runner.
_WORKER_RUNNERS: dict = {}


def _dask_chunk(spec: _Spec, speeds, pvals, n_real):
    """A Dask task: run one chunk in a worker process (compiled once per worker and sweep)."""
    import os

    key = (spec.compile_key(), len(speeds), pvals.shape[1])
    runner = _WORKER_RUNNERS.get(key)
    compile_s = 0.0
    if runner is None:
        _WORKER_RUNNERS.clear()  # one executable per worker: drop older ones
        runner = _Runner(spec, len(speeds), pvals.shape[1], devices=1)
        _WORKER_RUNNERS[key] = runner
        compile_s = runner.compile_s
    elif runner.spec is not spec:  # same compiled structure, a later sweep: new leaf values
        runner.rebind(spec)
    t0 = time.perf_counter()
    cols = runner.run(speeds, pvals, n_real)
    return cols, {"pid": os.getpid(), "compile_s": compile_s, "run_s": time.perf_counter() - t0}


# ---------------------------------------------------------------------------------------------
# result
# ---------------------------------------------------------------------------------------------

@dataclass
class SweepResult:
    """Outcome of :func:`run_sweep`.

    ``table``: dict of numpy columns, one row per point in the order given: every parameter
    (``speed``, ``flange.f0`` …), every metric, ``success`` (bool), ``message`` (diffrax's, or
    ``"success"``), ``steps`` (accepted solver steps). ``histories`` (with
    ``keep_histories=True``): ``{"t": (n_save,), "ws1.y": (n_points, n_save)}`` (NaN rows for
    failed runs). ``axes``: the parameter names in axis order; ``info``: chunking, devices,
    timings [s] (``compile_s``, ``run_s``, ``wall_s``) and step counts."""

    table: dict
    axes: list
    metrics: tuple
    info: dict
    histories: dict | None = None

    @property
    def n_points(self) -> int:
        return len(self.table["success"])

    @property
    def n_failed(self) -> int:
        return int(np.sum(~self.table["success"]))

    def rows(self) -> list[dict]:
        names = list(self.table)
        return [{k: _py(self.table[k][i]) for k in names} for i in range(self.n_points)]

    def csv_text(self) -> str:
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        names = list(self.table)
        w.writerow(names)
        for i in range(self.n_points):
            w.writerow([_csv_cell(self.table[k][i]) for k in names])
        return buf.getvalue()

    def to_csv(self, path) -> None:
        """One row per point, a header of column names (SI units); written atomically."""
        from .._util.files import atomic_write

        text = self.csv_text()
        atomic_write(path, lambda fh: fh.write(text))

    def to_dict(self, extra: dict | None = None) -> dict:
        from .._util.files import json_safe

        doc = {"n_points": self.n_points, "n_failed": self.n_failed, "axes": list(self.axes),
               "metrics": {m: METRICS[m] for m in self.metrics}, "info": self.info}
        if extra:
            doc.update(extra)
        doc["columns"] = {k: [_py(v) for v in self.table[k]] for k in self.table}
        return json_safe(doc)

    def to_json(self, path, extra: dict | None = None) -> None:
        """Info (chunking, timings, steps), the metric definitions and the table as columns
        (NaN as null); ``extra`` entries are added at the top level. Written atomically."""
        from .._util.files import atomic_write

        text = json.dumps(self.to_dict(extra), indent=1, allow_nan=False)
        atomic_write(path, lambda fh: fh.write(text))


def _py(v):
    if isinstance(v, (np.bool_, bool)):
        return bool(v)
    if isinstance(v, (np.integer,)):
        return int(v)
    if isinstance(v, (np.floating, float)):
        return float(v)
    return v


def _csv_cell(v):
    v = _py(v)
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return f"{v:.12g}"
    return v


# ---------------------------------------------------------------------------------------------
# run_sweep
# ---------------------------------------------------------------------------------------------

@dataclass
class _Plan:
    spec: _Spec
    cols: dict
    axes: list
    names: list
    speeds: np.ndarray
    pvals: np.ndarray
    chunk: int
    n_chunks: int
    point_mb: float
    backend: str
    client: object
    devices: object
    progress: bool
    n_workers: int
    threads: int = 1
    order: np.ndarray | None = None  # run order (sorted by speed); rows are put back after


def _available_cores() -> int:
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):  # not on Linux
        return max(1, os.cpu_count() or 1)


def _prepare(model, points, t_end, *, init, metrics, settle, chunk_size, memory_limit_mb, dt,
             solver, progress, keep_histories, backend, client, rtol, atol, max_steps,
             save_hz, devices, n_workers, threads=None) -> _Plan:
    from ..dynamics.simulation import choose_solver, make_solver

    cols, axes = _columns(points)
    if "speed" not in cols:
        raise ValueError("points: 'speed' is missing (every point needs a running speed, m/s)")
    speeds = cols["speed"]
    if np.any(speeds <= 0):
        raise ValueError(f"points: 'speed' must be > 0 m/s (got {speeds.min():g})")
    leaves = _leaves(model)
    params = tuple(_parse_param(model, k, leaves) for k in cols if k != "speed")
    try:
        t_end = float(t_end)
    except (TypeError, ValueError):
        raise ValueError(f"t_end: not a number ({t_end!r})") from None
    if not (math.isfinite(t_end) and t_end > 0):
        raise ValueError(f"t_end: must be a finite time > 0 s (got {t_end:g})")
    settle = 0.5 * t_end if settle is None else float(settle)
    if not (math.isfinite(settle) and 0.0 <= settle < t_end):
        raise ValueError(f"settle: must lie in [0, t_end) (got {settle:g} with t_end {t_end:g})")
    metrics = tuple(metrics)
    bad = [m for m in metrics if m not in METRICS]
    if bad or not metrics:
        raise ValueError(f"metrics: unknown {', '.join(map(repr, bad)) or '(none given)'} "
                         f"(known: {', '.join(METRICS)})")
    if not (isinstance(save_hz, (int, float)) and math.isfinite(save_hz) and save_hz > 0):
        raise ValueError(f"save_hz: must be > 0 (got {save_hz!r})")
    n_save = max(int(round(t_end * save_hz)) + 1, 3)
    ts = np.linspace(0.0, t_end, n_save)
    if settle > ts[-3]:
        raise ValueError(f"settle: {settle:g} s leaves fewer than 3 saved points before t_end")
    if dt is not None:
        dt = float(dt)
        if not (math.isfinite(dt) and 0 < dt <= t_end):
            raise ValueError(f"dt: must lie in (0, t_end] (got {dt:g})")
    solver = choose_solver(solver, speeds)
    try:
        make_solver(solver, rtol, atol)
    except ValueError as err:
        raise ValueError(f"solver: {err}") from None
    if not isinstance(max_steps, int) or max_steps < 1:
        raise ValueError(f"max_steps: must be an integer >= 1 (got {max_steps!r})")
    if init is None:
        from ..dynamics.initial import lateral_kick

        init = lateral_kick(model, DEFAULT_KICK)
    names = model.state_names()
    init = dict(init)
    for k, v in init.items():
        if k not in names:
            raise ValueError(f"init: unknown state '{k}' (known: {', '.join(names)})")
        try:
            init[k] = float(v)
        except (TypeError, ValueError):
            raise ValueError(f"init {k}: not a number ({v!r})") from None
        if not math.isfinite(init[k]):
            raise ValueError(f"init {k}: must be finite (got {v!r})")
    if backend not in ("local", "dask"):
        raise ValueError(f"backend: must be 'local' or 'dask' (got {backend!r})")
    if client is not None and backend != "dask":
        raise ValueError("client: only used with backend='dask'")
    n = speeds.size
    n_dev = 1 if backend == "dask" else len(_devices(devices))
    point_mb = estimate_point_mb(model, n_save)
    if not (isinstance(memory_limit_mb, (int, float)) and memory_limit_mb > 0):
        raise ValueError(f"memory_limit_mb: must be > 0 (got {memory_limit_mb!r})")
    if chunk_size is not None and (not isinstance(chunk_size, (int, np.integer))
                                   or isinstance(chunk_size, bool) or chunk_size < 0):
        raise ValueError(f"chunk_size: must be an integer >= 0 or None (got {chunk_size!r})")
    if threads is not None and (not isinstance(threads, (int, np.integer))
                                or isinstance(threads, bool) or threads < 1):
        raise ValueError(f"threads: must be an integer >= 1 or None (got {threads!r})")
    if backend == "dask" or n_dev > 1:
        n_thr = 1  # Dask workers are the parallelism; several devices are sharded
    elif threads is None:
        devs = _devices(devices)
        n_thr = _available_cores() if devs[0].platform == "cpu" else 1
    else:
        n_thr = int(threads)
    if chunk_size == 0:
        need = n * point_mb
        if need > memory_limit_mb:
            raise ValueError(
                f"chunk_size=0 (no chunking): {n} points need about {need:.0f} MB "
                f"({point_mb:.2f} MB each), over memory_limit_mb={memory_limit_mb:g}; allow "
                f"chunking (chunk_size=None) or raise the limit")
        chunk = n
    elif chunk_size is None:
        fit = int(memory_limit_mb // point_mb)
        if fit < n_dev:
            raise ValueError(
                f"memory_limit_mb={memory_limit_mb:g}: one point needs about {point_mb:.1f} MB "
                f"({n_save} saved times of {model.n_state} states); raise the limit or "
                f"lower save_hz")
        # concurrent chunks share the budget; use as many as there are threads (balanced)
        n_thr = max(1, min(n_thr, n, fit))
        per = max(1, fit // n_thr)
        n_ch = math.ceil(n / per)
        n_ch = math.ceil(n_ch / n_thr) * n_thr
        chunk = max(1, math.ceil(n / n_ch))
        if backend == "dask":  # spread over the workers, even when everything would fit
            chunk = min(chunk, max(1, math.ceil(n / (4 * max(1, n_workers)))))
    else:
        chunk = min(int(chunk_size), n)
        if chunk * point_mb > memory_limit_mb:
            raise ValueError(
                f"chunk_size={chunk_size}: about {chunk * point_mb:.0f} MB per chunk, over "
                f"memory_limit_mb={memory_limit_mb:g}")
    if n_dev > 1:  # every device gets an equal share of the batch axis
        chunk = max(n_dev, chunk - chunk % n_dev)
    n_chunks = math.ceil(n / chunk)
    # threads that can run at once: no more than the chunks, within the memory budget
    n_thr = max(1, min(n_thr, n_chunks, int(memory_limit_mb // max(chunk * point_mb, 1e-12))))
    pnames = [p.name for p in params]
    pvals = (np.column_stack([cols[k] for k in pnames]) if pnames
             else np.zeros((n, 0)))
    order = np.argsort(speeds, kind="stable")
    host_model = jax.tree_util.tree_map(
        lambda x: np.asarray(x) if eqx.is_array(x) else x, model)
    spec = _Spec(host_model, params, init, ts, settle, metrics, solver, float(rtol),
                 float(atol), max_steps, dt, bool(keep_histories))
    return _Plan(spec, cols, axes, pnames, speeds[order], pvals[order], chunk, n_chunks,
                 point_mb, backend, client, devices, progress, n_workers, n_thr, order)


def _padded(plan: _Plan, c: int):
    lo = c * plan.chunk
    hi = min(lo + plan.chunk, plan.speeds.size)
    idx = np.arange(lo, lo + plan.chunk)
    idx = np.minimum(idx, hi - 1)  # pad with copies of the last point (rows dropped)
    return plan.speeds[idx], plan.pvals[idx], hi - lo


def _execute_local(plan: _Plan, bar):
    bar.set_postfix_str("compiling")
    runner = _Runner(plan.spec, plan.chunk, plan.pvals.shape[1], plan.devices)
    bar.set_postfix_str(f"compiled in {runner.compile_s:.1f} s")
    parts = [None] * plan.n_chunks
    t0 = time.perf_counter()
    if plan.threads > 1:
        from concurrent.futures import ThreadPoolExecutor, as_completed

        pool = ThreadPoolExecutor(plan.threads, thread_name_prefix="wheelrail-sweep")
        try:
            futs = {pool.submit(runner.run, *_padded(plan, c)): c for c in range(plan.n_chunks)}
            for fut in as_completed(futs):
                parts[futs[fut]] = fut.result()
                bar.update(len(parts[futs[fut]]["success"]))
        except BaseException:  # a failed chunk or Ctrl-C: drop the chunks not yet started
            pool.shutdown(wait=True, cancel_futures=True)
            raise
        pool.shutdown(wait=True)
    else:
        for c in range(plan.n_chunks):
            sp, pv, n_real = _padded(plan, c)
            parts[c] = runner.run(sp, pv, n_real)
            bar.update(n_real)
    return parts, {"compile_s": runner.compile_s, "run_s": time.perf_counter() - t0,
                   "chunk_mb_compiled": runner.compiled_mb,
                   "n_devices": runner.n_devices, "threads": plan.threads,
                   "devices": [str(d) for d in _devices(plan.devices)]}


def _execute_dask(plan: _Plan, bar):
    from distributed import Client, LocalCluster, as_completed

    own = plan.client is None
    cluster = client = None
    t_start = time.perf_counter()
    try:
        if own:
            import logging

            cluster = LocalCluster(n_workers=plan.n_workers, threads_per_worker=1,
                                   processes=True, dashboard_address=None,
                                   silence_logs=logging.ERROR)
            client = Client(cluster)
        else:
            client = plan.client
        startup = time.perf_counter() - t_start
        t0 = time.perf_counter()
        spec_f = client.scatter(plan.spec, broadcast=True, hash=False)
        futures = {}
        for c in range(plan.n_chunks):
            sp, pv, n_real = _padded(plan, c)
            fut = client.submit(_dask_chunk, spec_f, sp, pv, n_real, pure=False,
                                key=f"wheelrail-sweep-{plan.spec.key}-{c}")
            futures[fut] = c
        parts = [None] * plan.n_chunks
        infos = [None] * plan.n_chunks
        for fut in as_completed(list(futures)):
            c = futures[fut]
            parts[c], infos[c] = fut.result()
            bar.update(len(parts[c]["success"]))
        run_s = time.perf_counter() - t0
        workers = {}
        for inf in infos:
            w = workers.setdefault(inf["pid"], {"chunks": 0, "compile_s": 0.0, "run_s": 0.0})
            w["chunks"] += 1
            w["compile_s"] += inf["compile_s"]
            w["run_s"] += inf["run_s"]
        return parts, {"cluster_startup_s": startup if own else 0.0, "run_s": run_s,
                       "compile_s": max((w["compile_s"] for w in workers.values()), default=0.0),
                       "compile_note": "compiled once per worker process",
                       "workers": [{"pid": p, **w} for p, w in workers.items()],
                       "n_devices": 1, "threads": 1, "own_cluster": own}
    finally:
        if own:
            if client is not None:
                client.close()
            if cluster is not None:
                cluster.close()


def run_sweep(model, points, t_end, *, init=None, metrics=DEFAULT_METRICS, settle=None,
              chunk_size=None, memory_limit_mb=2000, dt=None, solver="tsit5", progress=True,
              keep_histories=False, backend="local", client=None, rtol=1e-6, atol=1e-8,
              max_steps=200_000, save_hz=DEFAULT_SAVE_HZ, devices=None,
              n_workers=2, threads=None) -> SweepResult:
    """Run ``model`` at every point of ``points`` for ``t_end`` seconds and reduce each run
    to ``metrics`` (see :data:`METRICS` and the module docstring).

    ``points``: a dict of equal-length columns (``"speed"`` required, m/s; other names are
    parameters, :func:`parameter_names`) or :func:`grid`. ``init``: named initial states
    (default: the paper's start, ``bogie1.y`` and its wheelsets' ``y`` = 8 mm). ``settle``:
    start of the metric window [s] (default t_end/2). ``dt``: constant step [s] (default:
    adaptive, PID on ``rtol``/``atol``, at most ``max_steps`` steps). ``chunk_size``: None =
    from ``memory_limit_mb`` [MB per chunk], 0 = one chunk (refused beforehand if over the
    limit), n = chunks of n. ``save_hz``: saved grid of ws1.y [Hz]. ``devices``: local JAX
    devices for sharding (None: all, an int: the first n). ``backend``: ``"local"`` or
    ``"dask"`` (``client``: a ``distributed.Client``; default a LocalCluster of
    ``n_workers`` single-threaded processes). ``threads``: chunks run at once on one CPU
    device (None: the cores available; 1 on accelerators and with sharding or Dask); they
    share ``memory_limit_mb``. Points run in order of speed; the table is in the caller's
    order. Bad input raises a one-line ``ValueError`` before anything runs."""
    t_wall = time.perf_counter()
    plan = _prepare(model, points, t_end, init=init, metrics=metrics, settle=settle,
                    chunk_size=chunk_size, memory_limit_mb=memory_limit_mb, dt=dt,
                    solver=solver, progress=progress, keep_histories=keep_histories,
                    backend=backend, client=client, rtol=rtol, atol=atol, max_steps=max_steps,
                    save_hz=save_hz, devices=devices, n_workers=n_workers, threads=threads)
    return _execute(plan, t_wall)


def _execute(plan: _Plan, t_wall=None) -> SweepResult:
    from tqdm.auto import tqdm

    t_wall = time.perf_counter() if t_wall is None else t_wall
    n = plan.speeds.size
    with tqdm(total=n, desc=f"sweep ({plan.n_chunks} chunks of {plan.chunk})", unit="pt",
              disable=not plan.progress, leave=False, dynamic_ncols=True) as bar:
        if plan.backend == "dask":
            parts, info = _execute_dask(plan, bar)
        else:
            parts, info = _execute_local(plan, bar)
    merged = {}
    for k in parts[0]:
        run_order = np.concatenate([p[k] for p in parts])
        merged[k] = np.empty_like(run_order)
        merged[k][plan.order] = run_order  # back to the caller's order
    table = {k: plan.cols[k] for k in plan.cols}
    for m in plan.spec.metrics:
        if m == "wavelength":
            table[m] = merged["period"] * plan.cols["speed"]
        else:
            table[m] = merged[m]
    table["success"] = merged["success"]
    table["message"] = merged["message"]
    table["steps"] = merged["steps"]
    histories = None
    if plan.spec.keep_histories:
        histories = {"t": plan.spec.ts.copy(), "ws1.y": merged["_ws1_y"]}
    steps = table["steps"]
    info.update({
        "vehicle": plan.spec.model.name, "backend": plan.backend, "n_points": int(n), "chunk_size": plan.chunk,
        "n_chunks": plan.n_chunks, "padded_points": plan.chunk * plan.n_chunks - int(n),
        "point_mb_estimate": plan.point_mb, "chunk_mb_estimate": plan.point_mb * plan.chunk,
        "n_save": int(plan.spec.ts.size), "t_end_s": float(plan.spec.ts[-1]),
        "settle_s": plan.spec.settle, "solver": plan.spec.solver,
        "dt_s": plan.spec.dt, "rtol": plan.spec.rtol, "atol": plan.spec.atol,
        "init": plan.spec.init,
        "steps": {"mean": float(np.mean(steps)), "max": int(np.max(steps)),
                  "total": int(np.sum(steps))},
        "wall_s": time.perf_counter() - t_wall,
    })
    info["vehicle_seconds_per_wall_second"] = n * float(plan.spec.ts[-1]) / info["wall_s"]
    return SweepResult(table, list(plan.axes), plan.spec.metrics, info, histories)


# ---------------------------------------------------------------------------------------------
# figure
# ---------------------------------------------------------------------------------------------

_SI_UNITS = {"speed": "m/s", "length": "m", "angle": "rad", "stiffness": "N/m",
             "damping": "N s/m", "rot_stiffness": "N m/rad", "rot_damping": "N m s/rad",
             "mass": "kg", "inertia": "kg m2", "force": "N"}


def _label(name: str) -> str:
    """Axis label with its SI unit: ``speed, m/s``, ``max_N2, N``."""
    if name in METRICS:
        found = re.search(r"\[([^\]]+)\]", METRICS[name])
        unit = found.group(1) if found else ""
    else:
        unit = _SI_UNITS.get(PARAMETER_DIMENSIONS.get(re.sub(r"\[-?\d+\]$", "", name), ""), "")
    return f"{name}, {unit}" if unit and unit != "-" else name


def plot_sweep(result: SweepResult, metrics=None):
    """Each metric against the first axis, one line per value of the second axis (the maximum
    over any further axes; failed points leave gaps). Returns a matplotlib figure."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    metrics = [m for m in (metrics or result.metrics)]
    tab = result.table
    x_name = result.axes[0]
    g_name = result.axes[1] if len(result.axes) > 1 else None
    rest = result.axes[2:]
    ncols = 2 if len(metrics) > 1 else 1
    nrows = math.ceil(len(metrics) / ncols)
    fig, axs = plt.subplots(nrows, ncols, figsize=(6.0 * ncols, 3.4 * nrows), squeeze=False)
    x_all = np.asarray(tab[x_name], dtype=float)
    groups = [None] if g_name is None else list(np.unique(np.asarray(tab[g_name], dtype=float)))
    for ax, m in zip(axs.ravel(), metrics):
        val = np.asarray(tab[m], dtype=float)
        for g in groups[:12]:
            sel = np.ones(x_all.size, bool) if g is None else np.asarray(tab[g_name]) == g
            xs = np.unique(x_all[sel])
            ys = []
            for x in xs:
                v = val[sel & (x_all == x)]
                ys.append(np.nan if np.all(np.isnan(v)) else np.nanmax(v))
            label = None if g is None else f"{g_name} = {g:g}"
            ax.plot(xs, ys, marker="o", ms=3, label=label)
        ax.set_xlabel(_label(x_name))
        ax.set_ylabel(_label(m))
        ax.set_title(METRICS[m].split(" [")[0], fontsize=8)
        ax.grid(True, alpha=0.3)
        if g_name is not None and len(groups) > 1:
            ax.legend(fontsize=7)
    for ax in axs.ravel()[len(metrics):]:
        ax.set_visible(False)
    title = f"sweep of {result.info.get('vehicle', 'vehicle')}: {result.n_points} points"
    if rest:
        title += f" (max over {', '.join(rest)})"
    if result.n_failed:
        title += f", {result.n_failed} failed"
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig


# ---------------------------------------------------------------------------------------------
# configuration file and command line
# ---------------------------------------------------------------------------------------------

class SweepConfigError(InputError):
    """A sweep configuration that cannot be used (one line, naming the key)."""


SWEEP_KEYS = {
    "vehicle", "t_end", "settle", "backend", "chunk_size", "memory_limit_mb", "histories",
    "metrics", "solver", "dt", "rtol", "atol", "max_steps", "save_hz", "kick", "speed",
    "n_workers", "scheduler", "grid", "init", "threads",
}
_AXIS_KEYS = {"from", "to", "n"}


def _quantity(raw, where: str, dimension: str | None):
    from .._util.units import UNITS, UnitError, normalise_unit as _normalise, parse_quantity

    if dimension is None and isinstance(raw, str):
        parts = raw.strip().split(None, 1)
        unit = _normalise(parts[1]) if len(parts) > 1 else ""
        dims = [d for d, t in UNITS.items() if unit in t and (unit or d == "dimensionless")]
        dimension = dims[0] if dims else "dimensionless"
    try:
        val = parse_quantity(raw, dimension or "dimensionless")
    except UnitError as err:
        raise SweepConfigError(f"{where}: {err}") from None
    if not math.isfinite(val):
        raise SweepConfigError(f"{where}: must be finite (got {raw!r})")
    return val


def _state_dimension(name: str):
    tail = name.rsplit(".", 1)[-1]
    return {"y": "length", "psi": "angle", "vy": "speed"}.get(tail)


def load_sweep_config(path) -> dict:
    """Read and check a sweep configuration (see ``docs/sweep_format.md``). Returns the
    resolved settings: ``model``, ``points`` (a :class:`Grid`), ``t_end`` … and ``raw`` (the
    parsed TOML). Raises :class:`SweepConfigError` (one line)."""
    from ..io.bundled import bundled_vehicle_path
    from ..io.toml import read_section
    from ..io.vehicle_file import VehicleFileError, load_vehicle

    path = Path(path)
    sw = read_section(path, "sweep", SWEEP_KEYS, SweepConfigError)
    doc = {"sweep": sw}
    where = f"{path}: [sweep]"
    vehicle = sw.get("vehicle", "loco_2te116_worn")
    if not isinstance(vehicle, str) or not vehicle.strip():
        raise SweepConfigError(f"{where} vehicle: must be a bundled name or a .toml path")
    vref = vehicle
    if vehicle.endswith(".toml") and not Path(vehicle).is_absolute():
        vref = str(path.parent / vehicle)
    try:
        model = load_vehicle(bundled_vehicle_path(vref))
    except FileNotFoundError as err:
        raise SweepConfigError(f"{where} vehicle: {err}") from None
    except VehicleFileError as err:
        raise SweepConfigError(f"{where} vehicle: {err}") from None
    if "t_end" not in sw:
        raise SweepConfigError(f"{where} t_end: missing (e.g. t_end = \"10 s\")")
    t_end = _quantity(sw["t_end"], f"{where} t_end", "time")
    if t_end <= 0:
        raise SweepConfigError(f"{where} t_end: must be > 0 s")
    settle = None
    if "settle" in sw:
        settle = _quantity(sw["settle"], f"{where} settle", "time")
        if not 0 <= settle < t_end:
            raise SweepConfigError(f"{where} settle: must lie in [0, t_end) "
                                   f"(got {settle:g} s with t_end {t_end:g} s)")
    backend = sw.get("backend", "local")
    if backend not in ("local", "dask"):
        raise SweepConfigError(f"{where} backend: must be \"local\" or \"dask\" (got {backend!r})")

    def integer(key, default, minimum):
        val = sw.get(key, default)
        if val is None:
            return None
        if not isinstance(val, int) or isinstance(val, bool) or val < minimum:
            raise SweepConfigError(f"{where} {key}: must be an integer >= {minimum} (got {val!r})")
        return val

    def positive(key, default, dimension="dimensionless"):
        if key not in sw:
            return default
        val = _quantity(sw[key], f"{where} {key}", dimension)
        if not val > 0:
            raise SweepConfigError(f"{where} {key}: must be > 0 (got {sw[key]!r})")
        return val

    chunk_size = integer("chunk_size", None, 0)
    max_steps = integer("max_steps", 200_000, 1)
    n_workers = integer("n_workers", 2, 1)
    threads = integer("threads", None, 1)
    memory_limit_mb = positive("memory_limit_mb", 2000.0)
    rtol = positive("rtol", 1e-6)
    atol = positive("atol", 1e-8)
    save_hz = positive("save_hz", DEFAULT_SAVE_HZ)
    dt = positive("dt", None, "time")
    if dt is not None and dt > t_end:
        raise SweepConfigError(f"{where} dt: must not exceed t_end")
    histories = sw.get("histories", False)
    if not isinstance(histories, bool):
        raise SweepConfigError(f"{where} histories: must be true or false")
    metrics = sw.get("metrics", list(DEFAULT_METRICS))
    if (not isinstance(metrics, list) or not metrics
            or not all(isinstance(m, str) for m in metrics)):
        raise SweepConfigError(f"{where} metrics: must be a non-empty list of names")
    for m in metrics:
        if m not in METRICS:
            raise SweepConfigError(f"{where} metrics: unknown '{m}' (known: {', '.join(METRICS)})")
    solver = sw.get("solver", "tsit5")
    if solver not in ("tsit5", "dopri5", "kvaerno5", "kvaerno3", "auto"):
        raise SweepConfigError(f"{where} solver: must be one of tsit5, dopri5, kvaerno5, "
                               f"kvaerno3, auto (got {solver!r})")
    scheduler = sw.get("scheduler")
    if scheduler is not None:
        if not isinstance(scheduler, str) or not scheduler.strip():
            raise SweepConfigError(f"{where} scheduler: must be an address string")
        if backend != "dask":
            raise SweepConfigError(f"{where} scheduler: only with backend = \"dask\"")
    # grid
    g = sw.get("grid")
    if not isinstance(g, dict) or not g:
        raise SweepConfigError(f"{where}.grid: missing or empty (e.g. speed = {{ from = "
                               f"\"10 m/s\", to = \"40 m/s\", n = 16 }})")
    leaves = _leaves(model)
    axes = {}
    for name, spec in g.items():
        aw = f"{where}.grid {name}"
        if name != "speed":
            try:
                _parse_param(model, name, leaves)
            except ValueError as err:
                raise SweepConfigError(f"{aw}: {err}") from None
        base = re.sub(r"\[-?\d+\]$", "", name)
        dim = PARAMETER_DIMENSIONS.get(base)
        if isinstance(spec, dict):
            for key in spec:
                if key not in _AXIS_KEYS:
                    raise SweepConfigError(f"{aw}: unknown key '{key}' (an axis range has "
                                           f"from, to, n)")
            for key in _AXIS_KEYS:
                if key not in spec:
                    raise SweepConfigError(f"{aw}: missing '{key}' (an axis range has from, to, n)")
            n = spec["n"]
            if not isinstance(n, int) or isinstance(n, bool) or n < 1:
                raise SweepConfigError(f"{aw}: n must be an integer >= 1 (got {n!r}); an empty "
                                       f"range has no points")
            lo = _quantity(spec["from"], f"{aw} from", dim)
            hi = _quantity(spec["to"], f"{aw} to", dim)
            vals = np.linspace(lo, hi, n)
        elif isinstance(spec, list):
            if not spec:
                raise SweepConfigError(f"{aw}: empty list (give at least one value)")
            vals = np.asarray([_quantity(v, f"{aw}[{i}]", dim) for i, v in enumerate(spec)])
        elif isinstance(spec, (int, float, str)) and not isinstance(spec, bool):
            vals = np.asarray([_quantity(spec, aw, dim)])
        else:
            raise SweepConfigError(f"{aw}: expected a list of values or {{ from, to, n }}")
        if name == "speed" and np.any(vals <= 0):
            raise SweepConfigError(f"{aw}: speeds must be > 0 m/s")
        axes[name] = vals
    if "speed" in sw:
        if "speed" in axes:
            raise SweepConfigError(f"{where} speed: given both as a key and as a grid axis")
        v = _quantity(sw["speed"], f"{where} speed", "speed")
        if v <= 0:
            raise SweepConfigError(f"{where} speed: must be > 0 m/s")
        axes["speed"] = np.asarray([v])
    if "speed" not in axes:
        raise SweepConfigError(f"{where}.grid: no speed axis (add speed = [...] to [sweep.grid] "
                               f"or speed = \"30 m/s\" to [sweep])")
    points = grid(axes)
    # initial state
    names = model.state_names()
    if "init" in sw:
        if "kick" in sw:
            raise SweepConfigError(f"{where} kick: give either kick or [sweep.init], not both")
        raw_init = sw["init"]
        if not isinstance(raw_init, dict):
            raise SweepConfigError(f"{where}.init: must be a table of state = value")
        init = {}
        for k, v in raw_init.items():
            if k not in names:
                raise SweepConfigError(f"{where}.init {k}: unknown state (known: "
                                       f"{', '.join(names)})")
            init[k] = _quantity(v, f"{where}.init {k}", _state_dimension(k))
    else:
        from ..dynamics.initial import lateral_kick

        kick = _quantity(sw["kick"], f"{where} kick", "length") if "kick" in sw else DEFAULT_KICK
        init = lateral_kick(model, kick)
    n_points = len(points["speed"])
    if n_points > 10_000_000:
        raise SweepConfigError(f"{where}.grid: {n_points} points is too many (at most 10^7)")
    return {"model": model, "vehicle": vehicle, "points": points, "t_end": t_end,
            "settle": settle, "backend": backend, "chunk_size": chunk_size,
            "memory_limit_mb": memory_limit_mb, "histories": histories, "metrics": metrics,
            "solver": solver, "dt": dt, "rtol": rtol, "atol": atol, "max_steps": max_steps,
            "save_hz": save_hz, "init": init, "n_workers": n_workers, "scheduler": scheduler,
            "threads": threads,
            "raw": doc, "path": str(path)}


def _plan_config(cfg: dict, progress: bool) -> _Plan:
    return _prepare(cfg["model"], cfg["points"], cfg["t_end"], init=cfg["init"],
                    metrics=cfg["metrics"], settle=cfg["settle"], chunk_size=cfg["chunk_size"],
                    memory_limit_mb=cfg["memory_limit_mb"], dt=cfg["dt"], solver=cfg["solver"],
                    progress=progress, keep_histories=cfg["histories"],
                    backend=cfg["backend"], client=None, rtol=cfg["rtol"],
                    atol=cfg["atol"], max_steps=cfg["max_steps"], save_hz=cfg["save_hz"],
                    devices=None, n_workers=cfg["n_workers"], threads=cfg.get("threads"))


def run_sweep_config(cfg: dict, out_dir, progress: bool = True, plan: _Plan | None = None):
    """Run a loaded configuration (:func:`load_sweep_config`) and write ``sweep.csv``,
    ``sweep.json``, ``sweep.png`` (and ``sweep_histories.npz`` with ``histories = true``) to
    ``out_dir``, each atomically, only once everything has been computed. Returns the
    :class:`SweepResult`."""
    from .._util.files import atomic_write

    t0 = time.perf_counter()
    if plan is None:
        plan = _plan_config(cfg, progress)
    client = None
    if cfg.get("scheduler") and plan.client is None:
        from distributed import Client

        client = plan.client = Client(cfg["scheduler"])
    try:
        res = _execute(plan, t0)
    finally:
        if client is not None:
            client.close()
            plan.client = None
    if res.n_failed == res.n_points:
        raise SolveError(f"every point of the sweep failed ({res.table['message'][0]}); "
                           f"nothing written")
    out = Path(out_dir)
    fig = plot_sweep(res)
    csv_text = res.csv_text()
    resolved = {k: cfg[k] for k in ("vehicle", "t_end", "settle", "backend", "chunk_size",
                                    "memory_limit_mb", "histories", "metrics", "solver", "dt",
                                    "rtol", "atol", "max_steps", "save_hz", "init",
                                    "n_workers")}
    resolved["threads"] = cfg.get("threads")
    resolved["grid"] = {k: v.tolist() for k, v in cfg["points"].axes.items()}
    js = json.dumps(res.to_dict({"config_file": cfg["path"], "config": cfg["raw"],
                                 "resolved": resolved}), indent=1, allow_nan=False, default=str)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=120)
    import matplotlib.pyplot as plt

    plt.close(fig)
    out.mkdir(parents=True, exist_ok=True)
    if res.histories is not None:
        hbuf = io.BytesIO()
        np.savez_compressed(hbuf, t=res.histories["t"], ws1_y=res.histories["ws1.y"],
                            **{k: np.asarray(res.table[k]) for k in cfg["points"]})
        atomic_write(out / "sweep_histories.npz", lambda fh: fh.write(hbuf.getvalue()), mode="wb")
    atomic_write(out / "sweep.png", lambda fh: fh.write(buf.getvalue()), mode="wb")
    atomic_write(out / "sweep.csv", lambda fh: fh.write(csv_text))
    atomic_write(out / "sweep.json", lambda fh: fh.write(js))
    return res
