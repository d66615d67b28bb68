"""The filling-line version of the dosing task (``VibroDosing-v1``): good fills per episode.

This module owns only what ``VibroDosing-v1`` changes against ``VibroDosing-v0``
(:mod:`vibrogym.env.dosing`, which owns the plant, the fill-close rule, the tolerance, the
disturbances and the metrics): its options class :class:`DosingLineConfig` (task name
``"dosing_line"``) with

* ``objective = "good_fills"``: a closed fill pays +1 when within the maximum permissible
  deviation (MPD, OIML R 61 class X(1)) of its target, -1 when short by more than the MPD
  (a short-weight fill, the legal error), 0 when over by more than the MPD;
* ``duration = 120`` s: an episode is two minutes of back-to-back fills, so its return is
  the line's rating: good fills (less short ones) per two minutes.  Fill time counts
  through the number of fills that fit; a constant drive (every fill closed by the 5 s
  time-out) and a random one (every fill overfilled) earn about nothing.

Why a second version (docs/tasks.md, ``VibroDosing-v1``): under v0's penalty reward a
random drive overfills every fill for its whole time-out, which makes J_random so low
that no policy can score above S = 106.5 and the constant trickle scores 92 (issue 15's
gates 1 and 3 fail by construction); v0 stays as it was.  SI units (kg, s).
"""
from __future__ import annotations

from dataclasses import dataclass

from .dosing import DosingConfig, DosingTask, METRIC_RECORD, episode_metrics

__all__ = ["DosingLineConfig", "ENV_ID", "DURATION", "METRIC_RECORD", "episode_metrics"]

ENV_ID = "VibroDosing-v1"
DURATION = 120.0                     # s of back-to-back fills per episode


@dataclass(frozen=True)
class DosingLineConfig(DosingConfig):
    """Options of ``VibroDosing-v1`` (env kwarg ``task_options``): those of
    :class:`vibrogym.env.dosing.DosingConfig` with the filling line's objective and
    duration as defaults."""
    objective: str = "good_fills"
    duration: float = DURATION

    # the third task entry of the sensor observation: time into the episode / duration
    SENSOR_NAMES = ("target", "fill_time", "episode_time", "lip_height")


DosingLineConfig.TASK_CLASS = DosingTask

# (J_ref, J_random) at medium on test_interp: agents/dosing_reference.DosingReference() and
# random_policy(seed=0) over 50 episodes each (seeds 10000-10049; episode sd 7.37 and 0),
# python benchmarks/tasks_report.py --tasks VibroDosing-v1 --episodes 50 --search-episodes 1
# --spec-episodes 10 (2026-12-18; docs/tasks.md)
REFERENCE = (24.28, 0.0)
