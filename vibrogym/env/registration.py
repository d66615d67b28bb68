"""Gymnasium registration of the conveyor environments (run on ``import vibrogym``).

Registers ``VibroConveyor-v0`` (setpoint tracking),
``VibroConveyorThroughput-v0`` (throughput; kept for one version, replaced by
``VibroSurge-v0``), ``VibroDosing-v0`` (batch dosing, :mod:`vibrogym.env.dosing`),
``VibroDosing-v1`` (the same plant scored as a filling line, :mod:`vibrogym.env.dosing_line`), ``VibroFeedRate-v0`` (feed-rate control, :mod:`vibrogym.env.feed_rate`),
``VibroResonantDrive-v0`` (resonant drive, :mod:`vibrogym.env.resonant_drive_task`) and
``VibroSurge-v0`` (steady output from random dumps, :mod:`vibrogym.env.surge`) and ``VibroSurge-v1``
(the same with dumps half the size, twice as often, :mod:`vibrogym.env.surge_small_dumps`) with their entry point, the native
vector env as ``vector_entry_point``, ``max_episode_steps`` and ``reward_threshold``
(:data:`REWARD_THRESHOLDS`).  ``gymnasium.make("vibrogym:VibroConveyor-v0")`` imports
``vibrogym`` first, so the ids resolve without a prior import (Gymnasium 1.x
loads no entry-point plugins).  The env module itself is imported only when an
env is made.
"""
from __future__ import annotations

from gymnasium.envs.registration import register, registry

__all__ = ["ENV_IDS", "MAX_EPISODE_STEPS", "EPISODE_STEPS", "REWARD_THRESHOLDS", "register_envs"]

ENTRY_POINT = "vibrogym.env.conveyor_env:VibroConveyorEnv"
VECTOR_ENTRY_POINT = "vibrogym.env.vector_env:VibroConveyorVectorEnv"
MAX_EPISODE_STEPS = 100          # 5 s simulated at the default control interval of 0.05 s
ENV_IDS = {
    "VibroConveyor-v0": {"task": "setpoint"},
    "VibroConveyorThroughput-v0": {"task": "throughput"},
    "VibroFeedRate-v0": {"task": "feed_rate", "control_interval": 0.05},
    "VibroResonantDrive-v0": {"task": "resonant_drive", "control_interval": 0.05,
                              "frequency_range": (80.0, 120.0)},
    "VibroDosing-v0": {"task": "dosing", "control_interval": 0.05},
    "VibroDosing-v1": {"task": "dosing_line", "control_interval": 0.05},
    "VibroSurge-v0": {"task": "surge", "control_interval": 0.1},
    "VibroSurge-v1": {"task": "surge_small_dumps", "control_interval": 0.1},
}
# per-id episode lengths (default MAX_EPISODE_STEPS): VibroFeedRate-v0 is 600 x 0.05 s = 30 s
EPISODE_STEPS = {"VibroFeedRate-v0": 600, "VibroResonantDrive-v0": 200,   # ... 200 x 0.05 s
                 # VibroDosing-v0: 4 fills of at most 5 s (100 x 0.05 s) each; the env terminates
                 # when the last fill closes, so the limit never cuts a fill short
                 "VibroDosing-v0": 400,
                 # VibroDosing-v1: 120 s of back-to-back fills (vibrogym.env.dosing_line)
                 "VibroDosing-v1": 2400,
                 "VibroSurge-v0": 300,                                     # 300 x 0.1 s, ~10 dumps
                 "VibroSurge-v1": 300}                                     # 300 x 0.1 s, ~20 dumps
# the same per task name (the env's ``task`` kwarg), for an env built without an id
TASK_EPISODE_STEPS = {kw["task"]: EPISODE_STEPS.get(env_id, MAX_EPISODE_STEPS)
                      for env_id, kw in ENV_IDS.items()}
# per-id ``reward_threshold`` (the spec's "solved" return): the classical reference's mean
# return at medium difficulty on test_interp (vibrogym.benchmark.REFERENCES; docs/tasks.md),
# None until measured (benchmarks/tasks_report.py measures it: docs/tasks_gates.json,
# "reward_threshold_measured").  VibroConveyor-v0 has no difficulty levels: its value is
# the reference PI's return on the default configuration (vibrogym.benchmark.REFERENCES,
# 50 evaluation episodes, docs/evaluate.md).
REWARD_THRESHOLDS = {
    "VibroConveyor-v0": -7.382,
    "VibroConveyorThroughput-v0": None,      # no classical reference (replaced by VibroSurge-v0)
    "VibroFeedRate-v0": -68.62,      # FeedRateReference, medium / test_interp, 50 episodes
    "VibroResonantDrive-v0": -171.38,  # ResonantCascade, medium / test_interp, 50 episodes
    "VibroDosing-v0": -15.514,       # DosingReference, medium / test_interp, 50 episodes
    "VibroDosing-v1": 24.28,         # DosingReference, medium / test_interp, 50 episodes
    "VibroSurge-v0": -122.33,    # SurgeLevelP, medium / test_interp, 50 episodes
    "VibroSurge-v1": -81.27,     # SurgeLevelP, medium / test_interp, 50 episodes
}


def register_envs() -> None:
    """Register the ids not registered yet (safe to call repeatedly)."""
    for env_id, kwargs in ENV_IDS.items():
        if env_id not in registry:
            register(id=env_id, entry_point=ENTRY_POINT, vector_entry_point=VECTOR_ENTRY_POINT,
                     max_episode_steps=EPISODE_STEPS.get(env_id, MAX_EPISODE_STEPS),
                     reward_threshold=REWARD_THRESHOLDS.get(env_id),
                     kwargs=dict(kwargs))


register_envs()
