"""Controller registry of the task suite (issue 15): env id -> reference, oracle, constants.

``CONTROLLERS[env_id]`` = ``{"reference": factory, "oracle": factory, "constants": [...]}``,
a factory being ``factory(env_id, difficulty, plant_split) -> Controller`` (the protocol of
:mod:`vibrogym.control`) and ``constants`` the constant actions searched for the best
constant policy.  The oracle is the reference given the true plant (it may read
``env.unwrapped.sim`` and the task state).
"""
from __future__ import annotations

from agents import resonant_reference

__all__ = ["CONTROLLERS"]

CONTROLLERS = {
    "VibroResonantDrive-v0": {
        "reference": resonant_reference.reference,
        "oracle": resonant_reference.oracle,
        "constants": [list(a) for a in resonant_reference.CONSTANT_ACTIONS],
    },
}
