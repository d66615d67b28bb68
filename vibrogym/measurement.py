"""The conveying velocity V_m of eq. (15): one definition for every measurement.

Eq. (15) of the seed paper: V_m is the mean over the particles of their displacement along
the trough per second over a measuring window.  This module owns that rule, used by
:meth:`vibrogym.Simulation.measure` (a long window in sub-windows) and by the envs (one
control interval):

* :class:`PositionSnapshot` / :func:`snapshot` -- what the rule needs from the state at a
  window's start or end: time, unwrapped x (periodic wraps and re-feeds undone), the
  vessel's x displacement, which particles are in the trough, discharged count;
* :func:`conveying_velocity` -- V_m between two snapshots, averaged over the particles in
  the trough at *both* ends.  ``relative_to_vessel=False`` measures displacements in the
  trough's rest frame (eq. (15) as written; over whole drive periods the vessel's own
  displacement cancels); ``True`` subtracts the vessel's x displacement, which removes its
  oscillation over windows shorter than a period (the env's control intervals).

SI units: m, s, m/s.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["PositionSnapshot", "snapshot", "conveying_velocity"]


@dataclass(frozen=True)
class PositionSnapshot:
    """The state a V_m window needs at one instant (SI units, trough frame)."""
    time: float            # s
    x: np.ndarray          # m, unwrapped x of every particle
    vessel_x: float        # m, the vessel's x displacement
    active: np.ndarray     # bool, particles in the trough
    n_discharged: int      # particles discharged since the start


def snapshot(sim) -> PositionSnapshot:
    """The :class:`PositionSnapshot` of a :class:`vibrogym.Simulation` now (new arrays)."""
    return PositionSnapshot(sim.time, sim.unwrapped_x, sim.vessel[0], sim.active,
                            sim.n_discharged)


def conveying_velocity(before: PositionSnapshot, after: PositionSnapshot,
                       relative_to_vessel: bool = False, empty: float = math.nan) -> float:
    """V_m (m/s) of eq. (15) between two snapshots: the mean over the particles in the
    trough at both ends of their x displacement divided by the elapsed time.

    ``relative_to_vessel``: subtract the vessel's x displacement (see the module docstring).
    ``empty`` is returned when no particle stayed in the trough or no time elapsed.
    """
    span = after.time - before.time
    keep = before.active & after.active
    if span <= 0.0 or not keep.any():
        return float(empty)
    dx = after.x[keep] - before.x[keep]
    if relative_to_vessel:
        dx = dx - (after.vessel_x - before.vessel_x)
    return float(np.mean(dx) / span)
