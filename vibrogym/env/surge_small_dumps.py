"""The second version of the surge task (``VibroSurge-v1``): dumps half the size, twice as often.

This module owns only what ``VibroSurge-v1`` changes against ``VibroSurge-v0``
(:mod:`vibrogym.env.surge`, which owns the plant, the supply, the sensors, the reward and the
metrics): its options class :class:`SmallDumpSurgeConfig` (task name ``"surge_small_dumps"``)
with its own difficulty table :data:`DIFFICULTY`, v0's table with every level's dump sizes
and dump intervals halved.  The mean inflow at a supply-rate factor c stays c Q_nom (half
the particles, twice as often); the supply-rate changes, their range and holds, the
sensing, the episode (300 x 0.1 s) and the reward weights are v0's.  Medium: dumps of 5-20
particles every 1-2 s instead of 10-40 every 2-4 s.

Why a second version (docs/tasks.md, ``VibroSurge-v1``): v0 fails issue 15's gate 4 (the
seed spread of J_ref, 11.2 % of J_ref - J_random over its 50 episodes).  Its reference,
P-only averaging level control with the gain sized for the largest dump (Q_nom / 40
particles, research/control_tasks.md T4), delivers at most 2 Q_nom with a full hopper,
so every episode whose supply rate climbs above 2 Q_nom spills for as long as it lasts:
the episode's highest supply factor explains the reference's returns (r = -0.81 over the
50 episodes, ``benchmarks/surge_gates.py`` data and the episodes' draws).  The same rule
sized for v1's largest dump (20) gives twice the gain, enough for the whole supply range,
while the supply-rate swings that defeat a constant drive stay as they were.  v0 stays as
it was.  SI units (s); dumps in particles.
"""
from __future__ import annotations

from dataclasses import dataclass

from .surge import DIFFICULTY as V0_DIFFICULTY
from .surge import METRIC_RECORD, SurgeConfig, SurgeTask, episode_metrics

__all__ = ["SmallDumpSurgeConfig", "DIFFICULTY", "ENV_ID", "METRIC_RECORD", "episode_metrics",
           "REFERENCE"]

ENV_ID = "VibroSurge-v1"


def _halved(row: dict) -> dict:
    """A v0 level with its dump sizes and intervals halved (integer particle counts)."""
    lo, hi = row["dump_size"]
    t_lo, t_hi = row["dump_interval"]
    return dict(row, dump_size=(lo // 2, hi // 2), dump_interval=(0.5 * t_lo, 0.5 * t_hi))


# easy: 10-15 particles every 1.25-1.75 s; medium: 5-20 every 1-2 s; hard: 0-25 every 0.5-2.5 s
DIFFICULTY = {level: _halved(row) for level, row in V0_DIFFICULTY.items()}


@dataclass(frozen=True)
class SmallDumpSurgeConfig(SurgeConfig):
    """Options of ``VibroSurge-v1`` (env kwarg ``task_options``): those of
    :class:`vibrogym.env.surge.SurgeConfig`, their None fields taken from this module's
    :data:`DIFFICULTY` (v0's with the dumps halved)."""

    DIFFICULTY_TABLE = DIFFICULTY


SmallDumpSurgeConfig.TASK_CLASS = SurgeTask

# (J_ref, J_random) at medium on test_interp: agents/surge_reference.SurgeLevelP() and
# random_policy(seed=0) over 50 episodes each (seeds 10000-10049, held-out piles; episode sd
# 53.7 and 58.2), benchmarks/data/surge_small_dumps/run.sh (2026-12-18; docs/tasks.md)
REFERENCE = (-81.27, -172.54)
