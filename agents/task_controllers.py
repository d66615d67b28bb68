"""Controller registry of the task suite (issue 15): env id -> its reference, oracle and the
constant actions searched for the best constant policy.

Each entry: ``"reference"`` and ``"oracle"`` are factories ``(env_id, difficulty,
plant_split) -> Controller`` (:class:`vibrogym.control.Controller`; an oracle is the
reference given the true plant state), ``"constants"`` a list of actions.
"""
from __future__ import annotations

from agents import dosing_reference

CONTROLLERS = {
    "VibroDosing-v0": {"reference": dosing_reference.reference,
                       "oracle": dosing_reference.oracle,
                       "constants": [list(c) for c in dosing_reference.CONSTANTS]},
}
