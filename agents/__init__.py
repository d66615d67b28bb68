"""Controllers and runnable programs for vibrogym (open-loop drives, baselines, training).

Every controller here is a :class:`vibrogym.control.Controller` (``reset(obs, info, env)``,
``act(obs, info)``) and runs in the one episode loop, :func:`vibrogym.control.run_episode`.

* :mod:`agents.open_loop` -- scripted drives (constant, amplitude / frequency
  staircases, a slow chirp), each usable on a :class:`vibrogym.Simulation` and as
  a controller on ``VibroConveyor-v0``; the setpoint lookup (open-loop reference).
* :mod:`agents.pi_controller` -- the PI reference and its tuning procedure.
* :mod:`agents.ppo` -- PPO training and evaluation (Stable-Baselines3).
"""
from .open_loop import (AmplitudeStaircase, Chirp, ConstantDrive, FrequencyStaircase,
                        OpenLoopPolicy, OpenLoopRecord, SetpointLookup)

__all__ = ["OpenLoopPolicy", "OpenLoopRecord", "ConstantDrive", "AmplitudeStaircase",
           "FrequencyStaircase", "Chirp", "SetpointLookup"]
