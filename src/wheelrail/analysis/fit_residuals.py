"""The residuals of a fit of the creep law (and f0): quasi-static adhesion curves and dynamic
time histories stacked into one vector, as the optimisers and the identifiability analysis of
:mod:`wheelrail.analysis.identification` take it."""

from __future__ import annotations

import jax.numpy as jnp

from . import identification as idf

__all__ = ["residual_function"]


def residual_function(model, quasi_static: idf.QuasiStaticData | None = None,
                      dynamic: idf.DynamicData | None = None, adjoint: str = "forward"):
    """``values -> residuals``: the adhesion-curve residuals of ``quasi_static`` (eqs. 1-3)
    followed by the time-history residuals of ``dynamic`` (solves of ``model`` with
    ``adjoint`` "forward" or "reverse")."""
    if quasi_static is None and dynamic is None:
        raise ValueError("residual_function: no data (give quasi_static or dynamic data)")
    if dynamic is not None:
        dynamic = dynamic.with_adjoint(adjoint)

    def fn(values):
        parts = []
        if quasi_static is not None:
            parts.append(idf.quasi_static_residuals(values, quasi_static))
        if dynamic is not None:
            parts.append(idf.dynamic_residuals(values, model, dynamic))
        return jnp.concatenate(parts)

    return fn
