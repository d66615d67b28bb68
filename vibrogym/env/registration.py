"""Gymnasium registration of the conveyor environments (run on ``import vibrogym``).

Registers ``VibroConveyor-v0`` (setpoint tracking),
``VibroConveyorThroughput-v0`` (throughput), ``VibroDosing-v0`` (batch dosing,
:mod:`vibrogym.env.dosing`) and ``VibroFeedRate-v0`` (feed-rate control,
:mod:`vibrogym.env.feed_rate`) with their entry point, the native
vector env as ``vector_entry_point`` and ``max_episode_steps``.  ``gymnasium.make("vibrogym:VibroConveyor-v0")`` imports
``vibrogym`` first, so the ids resolve without a prior import (Gymnasium 1.x
loads no entry-point plugins).  The env module itself is imported only when an
env is made.
"""
from __future__ import annotations

from gymnasium.envs.registration import register, registry

__all__ = ["ENV_IDS", "MAX_EPISODE_STEPS", "register_envs"]

ENTRY_POINT = "vibrogym.env.conveyor_env:VibroConveyorEnv"
VECTOR_ENTRY_POINT = "vibrogym.env.vector_env:VibroConveyorVectorEnv"
MAX_EPISODE_STEPS = 100          # 5 s simulated at the default control interval of 0.05 s
ENV_IDS = {
    "VibroConveyor-v0": {"task": "setpoint"},
    "VibroConveyorThroughput-v0": {"task": "throughput"},
    "VibroFeedRate-v0": {"task": "feed_rate", "control_interval": 0.1},
    "VibroDosing-v0": {"task": "dosing", "control_interval": 0.05},
}
# per-id episode lengths (default MAX_EPISODE_STEPS): VibroFeedRate-v0 is 300 x 0.1 s = 30 s
EPISODE_STEPS = {"VibroFeedRate-v0": 300,
                 # VibroDosing-v0: 4 fills of at most 5 s (100 x 0.05 s) each; the env terminates
                 # when the last fill closes, so the limit never cuts a fill short
                 "VibroDosing-v0": 400}
# per-id reward_threshold (Gymnasium's "solved" return): the classical reference's mean return
# at medium difficulty (VibroDosing-v0: docs/tasks.md)
REWARD_THRESHOLDS = {"VibroDosing-v0": -14.983}


def register_envs() -> None:
    """Register the ids not registered yet (safe to call repeatedly)."""
    for env_id, kwargs in ENV_IDS.items():
        if env_id not in registry:
            register(id=env_id, entry_point=ENTRY_POINT, vector_entry_point=VECTOR_ENTRY_POINT,
                     max_episode_steps=EPISODE_STEPS.get(env_id, MAX_EPISODE_STEPS),
                     reward_threshold=REWARD_THRESHOLDS.get(env_id), kwargs=dict(kwargs))


register_envs()
