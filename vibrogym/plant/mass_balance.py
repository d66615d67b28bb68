"""The plant's mass balance: where every particle of an episode is, in kg.

This module owns the ledger behind ``info["mass_balance"]`` (issue 14 item 6).  Every
particle of the episode is in exactly one part:

* ``hopper`` -- in a hopper reservoir, not yet fed into the trough.  0 until a hopper
  inlet exists; its owner passes the reservoir's particle count as ``n_hopper``.
* ``trough`` -- active in the DEM (in the trough).  A *recirculating* right end re-feeds
  a discharged particle at the left end in the same time step, so it never leaves
  ``trough`` (a recirculating trough has no scale; its discharge is counted in
  ``info["throughput"]``).
* ``falling`` -- discharged over an open right end and still falling to the scale.
* ``scale`` -- landed on the scale since its last tare.
* ``removed`` -- gone from the plant: tared off the scale, discharged over an open end
  with no scale (they count as removed at once), or lost over an open left end.
* ``total`` -- the particles the episode started with plus the documented refills
  (:meth:`MassLedger.refill`, for a hopper's refills); nothing else changes it.

The ledger counts particles and *events*, not particle slots: ``falling``, ``scale`` and
``removed`` come from the scale's counts and the kernel's discharge counters (since the
ledger started), so a slot that is reused after its discharge (a hopper inlet re-dumping
it into the reservoir: pass ``n_hopper`` = the reservoir level and call :meth:`refill` for
each dump) is not counted twice.

The ledger counts particles (integers) and multiplies by the particle mass, so
``hopper + trough + falling + scale + removed == total`` holds in counts exactly and in
kg to floating-point round-off (one ulp-level rounding per part).  ``total`` is kept
independently of the parts, so a particle that is lost or counted twice shows up as a
mismatch (:attr:`ParticleCounts.unaccounted`).  SI units: kg.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import validation as V
from ..dem import layout as L

__all__ = ["PARTS", "ParticleCounts", "MassLedger"]

PARTS = ("hopper", "trough", "falling", "scale", "removed")


@dataclass(frozen=True)
class ParticleCounts:
    """Particle counts of the mass balance (see the module docstring)."""
    hopper: int
    trough: int
    falling: int
    scale: int
    removed: int
    total: int

    @property
    def unaccounted(self) -> int:
        """total - sum of the parts: 0 when every particle is in exactly one part."""
        return self.total - sum(getattr(self, p) for p in PARTS)

    def as_dict(self) -> dict:
        return {p: getattr(self, p) for p in PARTS + ("total",)}

    def masses(self, particle_mass: float) -> dict:
        """The balance in kg: each count times ``particle_mass`` (kg)."""
        return {k: v * particle_mass for k, v in self.as_dict().items()}


class MassLedger:
    """The mass balance of one episode of ``sim`` (a :class:`vibrogym.Simulation`), from now.

    The plant starts with the particles in the trough now plus ``n_hopper`` in a hopper
    reservoir (nothing falling or on the scale: start the scale at the same time); the
    kernel's discharge and left-loss counters are taken as the baseline.
    """

    def __init__(self, sim, n_hopper: int = 0):
        n_hopper = V.integer("n_hopper", n_hopper, "an integer >= 0", lambda v: v >= 0)
        self.particle_mass = V.number("particle_mass", sim.scene.particle_mass,
                                      "a finite number > 0 (kg)", lambda v: v > 0)
        self.n_initial = int(np.count_nonzero(sim.world.state[L.P_ACTIVE] != 0.0)) + n_hopper
        self.open_end = sim.scene.right_end == "open"
        self.discharged0 = int(sim.world.istate[L.I_NDISCHARGED])
        self.lost_left0 = int(sim.world.istate[L.I_NLOST_LEFT])
        self.n_refilled = 0

    @property
    def n_total(self) -> int:
        return self.n_initial + self.n_refilled

    def refill(self, n: int) -> None:
        """Record ``n`` particles added to the plant (a hopper refill): the only change of
        ``total``.  The caller adds them to the part they enter (e.g. ``n_hopper``)."""
        self.n_refilled += V.integer("n", n, "an integer >= 0", lambda v: v >= 0)

    def counts(self, sim, scale=None, n_hopper: int = 0) -> ParticleCounts:
        """The counts now, from the simulation's arrays and the scale's state.

        ``sim``: the :class:`vibrogym.Simulation`; ``scale``: its
        :class:`vibrogym.plant.DischargeScale` (None: open-end discharges are removed at
        once); ``n_hopper``: particles in a hopper reservoir (0 without a hopper).
        """
        n_trough = int(np.count_nonzero(sim.world.state[L.P_ACTIVE] != 0.0))
        # discharge events over an open right end (a recirculating end re-feeds them)
        n_out = int(sim.world.istate[L.I_NDISCHARGED]) - self.discharged0 if self.open_end else 0
        n_left = int(sim.world.istate[L.I_NLOST_LEFT]) - self.lost_left0
        if scale is None:
            falling, landed, removed = 0, 0, n_out
        else:
            falling, landed, removed = scale.n_falling, scale.n_landed, scale.n_removed
        return ParticleCounts(hopper=int(n_hopper), trough=n_trough, falling=falling,
                              scale=landed, removed=removed + n_left, total=self.n_total)

    def balance(self, sim, scale=None, n_hopper: int = 0) -> dict:
        """``info["mass_balance"]``: the parts and the total in kg (see :meth:`counts`)."""
        return self.counts(sim, scale, n_hopper).masses(self.particle_mass)
