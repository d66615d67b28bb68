"""Controller registry of the task suite (issue 15): env id -> reference, oracle, constants.

``CONTROLLERS[env_id]`` = ``{"reference": factory, "oracle": factory, "constants": [...],
"spec": fn, "smoke_kwargs": {...}}``, a factory being ``factory(env_id, difficulty,
plant_split) -> Controller`` (the protocol of :mod:`vibrogym.control`).  This file holds
only the surge task's entry (branch ``surge``); the integrator merges the entries of the
other task helpers (the ``suite`` helper's module owns the helpers around the dict).
"""
from __future__ import annotations

from agents import surge_reference

__all__ = ["CONTROLLERS"]

CONTROLLERS = {
    "VibroSurge-v0": surge_reference.TASK_ENTRY,
}
