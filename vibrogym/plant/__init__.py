"""Plant parts around the conveyor: what a real feeder line measures and holds.

* :mod:`.sensors` -- plant sensors (laser height, camera height profile, surface
  velocity, tray amplitude) and the instrument model (noise, delay, quantisation,
  dropout) between the true value and the observation.
"""
