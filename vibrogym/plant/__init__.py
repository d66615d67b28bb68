"""Plant parts around the conveyor: what a real feeder line measures and holds.

The DEM (:mod:`vibrogym.dem`, :class:`vibrogym.Simulation`) moves the particles in the
trough; this package models the equipment around it, as plain Python over the
simulation's arrays and events (SI units: kg, s, m, Hz).  Parts:

* :mod:`.scale` -- the **discharge scale** (design building block B1): particles
  discharged over an open right end fall a drop height H onto a load cell whose
  reading is the landed mass through a first-order lag, with Gaussian noise,
  quantisation, a sample rate (zero-order hold) and ``tare()``.  Config:
  :class:`ScaleConfig`; the scale: :class:`DischargeScale`.
* :mod:`.mass_balance` -- the **mass balance** every env reports as
  ``info["mass_balance"]``: hopper, trough, falling, scale, removed and total (kg),
  kept as an integer particle-count ledger so the parts sum to the total exactly.
* :mod:`.sensors` -- **plant sensors** (laser height, camera height profile, surface
  velocity, tray amplitude) and the instrument model (noise, delay, quantisation,
  dropout) between the true value and the observation; :class:`SensorSuite`, the
  settings of every instrument an env observes with ``obs_mode="sensors"``
  (:mod:`vibrogym.env.sensor_obs`).
* :mod:`.hopper` -- the **hopper inlet**'s reservoir (design building block B2; the kernel
  side is :mod:`vibrogym.dem.inlet`): dumps, refills, level, and the choke-flow
  measurement (docs/hopper.md), and the exact save/restore of the reservoir for the
  envs' settled-pile cache.  The ledger's ``n_hopper`` argument and
  :meth:`MassLedger.refill` are its hooks into the env's mass balance (the envs'
  ``dump_into_hopper`` / ``refill_hopper``).
* the resonant drive (B3): see ``research/control_tasks.md`` (not yet).

The environments (:mod:`vibrogym.env`) own one scale and one ledger per episode and
advance them once per control interval (:mod:`vibrogym.env.task`).
"""
from .mass_balance import PARTS, MassLedger, ParticleCounts
from .scale import FALL_MODELS, DischargeScale, ScaleConfig
from .sensors import SensorConfig, SensorSuite

__all__ = ["ScaleConfig", "DischargeScale", "FALL_MODELS", "MassLedger", "ParticleCounts",
           "PARTS", "SensorConfig", "SensorSuite"]
