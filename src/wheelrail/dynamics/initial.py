"""Initial states shared by the jobs and analyses: the paper's lateral kick."""

from __future__ import annotations

__all__ = ["LEADING_STATES", "lateral_kick"]

#: The states the paper displaces at t = 0: the leading bogie and its three wheelsets.
LEADING_STATES = ("bogie1.y", "ws1.y", "ws2.y", "ws3.y")


def lateral_kick(model, kick: float) -> dict[str, float]:
    """``{name: kick}`` for the leading bogie and its wheelsets (those of
    :data:`LEADING_STATES` that ``model`` has), the paper's start: every body shifted
    ``kick`` [m] to the left."""
    names = model.state_names()
    init = {n: kick for n in LEADING_STATES if n in names}
    if not init:
        raise ValueError("the vehicle has no state ws1.y to displace")
    return init
