"""Controller registry of the task suite (issue 15): env id -> its classical controllers.

``TASK_CONTROLLERS[env_id]`` is a dict with

* ``"reference"``: ``factory(env_id, difficulty, plant_split) -> Controller``, the shipped
  classical reference (J_ref of the score);
* ``"oracle"``: the same signature, the reference given the true plant parameters;
* ``"constants"``: constant actions searched for the best constant policy.
"""
from __future__ import annotations

from agents import feed_rate_reference as _feed_rate
from agents.open_loop import drive_to_action

__all__ = ["TASK_CONTROLLERS"]


def _feed_rate_constants() -> list:
    # 100 Hz at the amplitudes of about 70, 90 and 110 g/s on the default plant
    return [drive_to_action(a, 100.0)[0].tolist() for a in (0.07e-3, 0.085e-3, 0.10e-3)]


TASK_CONTROLLERS = {
    "VibroFeedRate-v0": {"reference": _feed_rate.make_reference,
                         "oracle": _feed_rate.make_oracle,
                         "constants": _feed_rate_constants()},
}
