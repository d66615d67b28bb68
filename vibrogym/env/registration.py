"""Gymnasium registration of the conveyor environments (run on ``import vibrogym``).

Registers ``VibroConveyor-v0`` (setpoint tracking),
``VibroConveyorThroughput-v0`` (throughput; kept for one version, replaced by
``VibroSurge-v0``), ``VibroFeedRate-v0`` (feed-rate control, :mod:`vibrogym.env.feed_rate`)
and ``VibroSurge-v0`` (steady output from random dumps, :mod:`vibrogym.env.surge`) with their entry point, the native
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
    "VibroSurge-v0": {"task": "surge", "control_interval": 0.1},
}
# per-id episode lengths (default MAX_EPISODE_STEPS): VibroFeedRate-v0 is 300 x 0.1 s = 30 s
# VibroSurge-v0 is 300 x 0.1 s = 30 s (about 10 dumps)
EPISODE_STEPS = {"VibroFeedRate-v0": 300, "VibroSurge-v0": 300}
# reward_threshold: the classical reference's mean return at medium difficulty on test_interp
# (docs/tasks.md; VibroSurge-v0: SurgeLevelP, 4 evaluation episodes)
REWARD_THRESHOLDS = {"VibroSurge-v0": -75.48}


def register_envs() -> None:
    """Register the ids not registered yet (safe to call repeatedly)."""
    for env_id, kwargs in ENV_IDS.items():
        if env_id not in registry:
            register(id=env_id, entry_point=ENTRY_POINT, vector_entry_point=VECTOR_ENTRY_POINT,
                     max_episode_steps=EPISODE_STEPS.get(env_id, MAX_EPISODE_STEPS),
                     reward_threshold=REWARD_THRESHOLDS.get(env_id), kwargs=dict(kwargs))


register_envs()
