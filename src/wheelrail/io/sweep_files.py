"""The output files of a sweep (``docs/sweep_format.md``): ``sweep.csv`` (one row per point),
``sweep.json`` (info, metric definitions, the table as columns; NaN as null) and
``sweep_histories.npz`` (``t``, ``ws1_y`` and the grid columns). The text and bytes are made
first and written afterwards, each file through a temporary file."""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

import numpy as np

from .._util.files import atomic_write, atomic_write_all, json_safe
from ..analysis.limit_states import LIMIT_STATE_CRITERIA
from ..analysis.metrics import REGIME_REST, REGIME_TOL
from ..analysis.sweep import METRICS, SweepResult

__all__ = ["sweep_csv_text", "sweep_document", "sweep_json_text", "sweep_histories_bytes",
           "write_sweep_csv", "write_sweep_json", "write_sweep_files"]


#: what the ``regime`` column means (in ``sweep.json``)
REGIME_DOC = (f"ws1.y in the window t >= settle, from the largest |ws1.y - mean| a1, a2 in "
              f"its two halves: 'at rest' or 'offset' (a2 < {REGIME_REST * 1e3:g} mm, the mean "
              f"below or above it), 'growing' (a2 > a1 (1 + {REGIME_TOL:g})), 'decaying' "
              f"(a2 < a1 (1 - {REGIME_TOL:g})), 'undetermined' (fewer than 2 upward crossings of "
              f"the mean in either half: too few cycles to tell, always the case below one "
              f"period per half, never from two; checked before growing and decaying), else "
              f"'limit cycle'; empty for a failed run or a window of fewer than 4 samples. "
              f"hunting_amplitude is given for limit "
              f"cycles only.")


def _npz_column(values) -> np.ndarray:
    """A column for ``.npz``: numbers as they are, names (a vehicle axis) as unicode strings,
    which load without pickling."""
    arr = np.asarray(values)
    return arr.astype(str) if arr.dtype.kind == "O" else arr


def _csv_cell(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return f"{v:.12g}"
    return v


def sweep_csv_text(result: SweepResult) -> str:
    """The table as CSV: a header of column names, one row per point (SI units; booleans as
    ``true``/``false``, floats with 12 significant digits)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    names = list(result.table)
    w.writerow(names)
    for row in result.rows():
        w.writerow([_csv_cell(row[k]) for k in names])
    return buf.getvalue()


def sweep_document(result: SweepResult, extra: dict | None = None) -> dict:
    """The JSON document: point counts (``n_failed`` solves, ``n_limit_states``), axes, metric
    and limit-state definitions, ``info``, the ``extra`` entries at the top level, and the
    table as columns (non-finite numbers as None)."""
    doc = {"n_points": result.n_points, "n_failed": result.n_failed,
           "n_limit_states": result.n_limit_states, "axes": list(result.axes),
           "metrics": {m: METRICS[m] for m in result.metrics},
           "limit_states": dict(LIMIT_STATE_CRITERIA), "regime": REGIME_DOC,
           "info": result.info}
    if extra:
        doc.update(extra)
    doc["columns"] = result.columns()
    return json_safe(doc)


def sweep_json_text(result: SweepResult, extra: dict | None = None) -> str:
    """:func:`sweep_document` as strict JSON text."""
    return json.dumps(sweep_document(result, extra), indent=1, allow_nan=False, default=str)


def sweep_histories_bytes(result: SweepResult) -> bytes:
    """The saved ``ws1.y`` of every point as a compressed ``.npz``: ``t``, ``ws1_y`` (points ×
    saved times) and the grid columns."""
    if result.histories is None:
        raise ValueError("the sweep kept no histories (run it with keep_histories=True)")
    buf = io.BytesIO()
    np.savez_compressed(buf, t=result.histories["t"], ws1_y=result.histories["ws1.y"],
                        **{k: _npz_column(result.table[k]) for k in result.axes})
    return buf.getvalue()


def write_sweep_csv(path, result: SweepResult) -> None:
    """Write :func:`sweep_csv_text` to ``path`` (all or nothing)."""
    text = sweep_csv_text(result)
    atomic_write(path, lambda fh: fh.write(text))


def write_sweep_json(path, result: SweepResult, extra: dict | None = None) -> None:
    """Write :func:`sweep_json_text` to ``path`` (all or nothing)."""
    text = sweep_json_text(result, extra)
    atomic_write(path, lambda fh: fh.write(text))


def write_sweep_files(out_dir, result: SweepResult, extra: dict | None = None,
                      figure_png: bytes | None = None) -> dict:
    """Write ``sweep.csv``, ``sweep.json``, ``sweep.png`` (the figure's PNG bytes, if given)
    and, when the result has histories, ``sweep_histories.npz`` into ``out_dir``: every file's
    content is made before the first is written. Returns the paths by kind."""
    out = Path(out_dir)
    files = {}
    if result.histories is not None:
        files["histories"] = (out / "sweep_histories.npz", sweep_histories_bytes(result), "wb")
    if figure_png is not None:
        files["figure"] = (out / "sweep.png", figure_png, "wb")
    files["csv"] = (out / "sweep.csv", sweep_csv_text(result), "w")
    files["json"] = (out / "sweep.json", sweep_json_text(result, extra), "w")
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_all((path, lambda fh, c=content: fh.write(c), mode)
                     for path, content, mode in files.values())
    return {k: v[0] for k, v in files.items()}
