"""Discharge records of :class:`vibrogym.Simulation` (a mixin): who left over the right end,
when, and in what state.

The kernel stores each particle's last discharge time over the right end
(``layout.P_T_OUT``, within one dt of the crossing); an open end freezes the particle's
state at the lip.  The discharge scale (:mod:`vibrogym.plant.scale`) and the mass balance
read these.  SI units: s, m, m/s.
"""
from __future__ import annotations

import numpy as np

from . import validation as V
from .dem import layout as L

__all__ = ["DischargeRecords"]


class DischargeRecords:
    """Discharge accessors (mixed into :class:`vibrogym.Simulation`: it works on ``world``)."""

    @property
    def discharge_times(self) -> np.ndarray:
        """Time (s) of each particle's last discharge over the right end, NaN if none (n,).

        Recorded by the kernel (``layout.P_T_OUT``) at the end of the step that took the
        centre past the lip (so within one dt of the crossing); ``place`` clears it (the
        kernel row holds ``layout.T_OUT_NONE`` = -1 for "none").
        A recirculated particle keeps the time of its last pass.
        """
        t_out = self.world.state[L.P_T_OUT]
        return np.where(t_out >= 0.0, t_out, np.nan)

    def discharged_since(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Discharges over the right end after time ``t`` (s): (indices, times), by time.

        ``indices`` (int64) are the particles whose last discharge time is > ``t``, and
        ``times`` (s) those times, sorted by time (ties by index).  Cheap: numpy over one
        state row.  An open end discharges a particle once; a recirculating end reports
        only the last pass of a particle that passed twice after ``t``.
        """
        t = V.number("t", t, "a finite number (s)")
        t_out = self.world.state[L.P_T_OUT]
        idx = np.flatnonzero((t_out > t) & (t_out >= 0.0))     # T_OUT_NONE (-1): never
        times = t_out[idx]
        order = np.lexsort((idx, times))
        return idx[order].astype(np.int64), times[order]

    def discharge_state(self, indices) -> tuple[np.ndarray, np.ndarray]:
        """Lab-frame centres (k, 2) in m and velocities (k, 2) in m/s at the lip of particles
        discharged over an open right end (trough-frame axes: x along the floor, y normal).

        An open end deactivates a particle at the step that took it past the lip and the
        kernel no longer moves it, so its stored state is its state at the lip.  A particle
        still in the trough (never discharged, or re-fed by a recirculating end) gives NaN.
        """
        idx = np.asarray(indices, dtype=np.int64).reshape(-1)
        st = self.world.state
        pos = st[[L.P_X, L.P_Y]][:, idx].T.copy()
        vel = st[[L.P_VX, L.P_VY]][:, idx].T.copy()
        gone = (st[L.P_ACTIVE, idx] == 0.0) & (st[L.P_T_OUT, idx] >= 0.0)
        pos[~gone] = np.nan
        vel[~gone] = np.nan
        return pos, vel

    @property
    def n_lost_left(self) -> int:
        """Particles that left over an open left end (no left wall) since the start."""
        return int(self.world.istate[L.I_NLOST_LEFT])
