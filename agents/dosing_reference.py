"""Reference and oracle controllers of ``VibroDosing-v0`` and ``-v1``: coarse/fine feeding with
automatic free-fall (in-flight) compensation learned over the fills.

* **Coarse / fine.**  Each fill runs the drive at ``coarse_amplitude`` until the weight W
  reaches M* - ``fine_mass``, then at ``fine_amplitude`` until W reaches M* - ``preact``,
  then at the lowest amplitude of the action box (the drive off) until the env closes the
  fill.  The phases only move forward within a fill (a noisy reading cannot restart the
  feed).
* **Weight W.**  The reference reads the scale (``info["scale_reading"]``, the held,
  lagging, noisy sample the observation's scale history ends with).  The **oracle** is the
  same controller given the true fill mass in flight and landed
  (``env.unwrapped.task.fill_mass(env)``: no lag, no noise, the material in flight
  included), so its pre-act covers only what still leaves the lip after the cut.
* **Commissioning values** (from the nominal plant, before any fill): ``fine_mass`` =
  q_coarse (t_f + tau) + ``fine_margin`` and the first pre-act q_fine (t_f + tau) +
  ``ringdown``, with t_f = sqrt(2 H / g) at the scale's nominal drop height H, tau the
  scale's lag and q_coarse / q_fine the nominal doser flows (docs/tasks.md) at the two
  amplitudes; the oracle uses t_f = tau = 0 (it sees the material in flight).
* **Automatic free-fall compensation** (a commercial doser's "AFC"): after every
  ``learn_every`` fills, pre-act += ``learn_gain`` * the mean error M - M* of those fills,
  M the scale's settled reading at the close (``info["fill_reading"]``; the oracle: the
  true delivered mass).  Kept within one episode (``reset`` starts from commissioning).

A :class:`vibrogym.control.Controller`.  SI units (kg, m, s).
"""
from __future__ import annotations

import math

import numpy as np

from agents.open_loop import drive_to_action, env_config

# nominal doser flows (kg/s) at 100 Hz, 30 deg, p = 0.81 (envs/doser.toml, fast preset):
# measured with a constant drive (docs/tasks.md, VibroDosing-v0)
DOSING_TASKS = ("dosing", "dosing_line")     # the env's task names of VibroDosing-v0 / -v1
NOMINAL_FLOW = {4.5e-5: 0.021, 6.0e-5: 0.034, 1.2e-4: 0.119, 2.0e-4: 0.240}


def nominal_flow(amplitude: float) -> float:
    """Nominal flow (kg/s) at ``amplitude`` (m): linear in :data:`NOMINAL_FLOW`."""
    a, q = np.array(sorted(NOMINAL_FLOW.items())).T
    return float(np.interp(amplitude, a, q))


class DosingReference:
    """Coarse/fine feeding with automatic free-fall compensation (module docstring)."""

    def __init__(self, coarse_amplitude: float = 1.5e-4, fine_amplitude: float = 5.0e-5,
                 fine_margin: float = 0.04, ringdown: float = 0.006, learn_every: int = 2,
                 learn_gain: float = 0.75, frequency: float = 100.0, oracle: bool = False):
        if not 0 < fine_amplitude < coarse_amplitude:
            raise ValueError(f"fine_amplitude = {fine_amplitude!r} and coarse_amplitude = "
                             f"{coarse_amplitude!r} are invalid: need 0 < fine < coarse (m)")
        if not (isinstance(learn_every, int) and learn_every >= 1):
            raise ValueError(f"learn_every = {learn_every!r} is invalid: an integer >= 1")
        self.coarse_amplitude, self.fine_amplitude = float(coarse_amplitude), float(fine_amplitude)
        self.fine_margin, self.ringdown = float(fine_margin), float(ringdown)
        self.learn_every, self.learn_gain = learn_every, float(learn_gain)
        self.frequency, self.oracle = float(frequency), bool(oracle)
        self.env = None

    def __repr__(self) -> str:
        name = "DosingOracle" if self.oracle else "DosingReference"
        return (f"{name}(coarse={self.coarse_amplitude:.3g}, fine={self.fine_amplitude:.3g}, "
                f"learn_every={self.learn_every}, learn_gain={self.learn_gain:g})")

    def reset(self, obs, info, env) -> None:
        cfg = env_config(env)
        if cfg.task not in DOSING_TASKS:
            raise ValueError("DosingReference needs a dosing env (VibroDosing-v0 / -v1)")
        u = env.unwrapped
        self.env, self.cfg, self.u = env, cfg, u
        opts = cfg.task_options
        self.target_scale = opts.target_range[1]
        names = list(u.obs_names)
        self.i_target = names.index("target")
        if self.oracle:
            lag = 0.0
        else:
            sc = u.scale_config
            lag = math.sqrt(2.0 * sc.drop_height / u.scene.gravity) + sc.time_constant
        self.fine_mass = nominal_flow(self.coarse_amplitude) * lag + self.fine_margin
        self.preact = nominal_flow(self.fine_amplitude) * lag + self.ringdown
        self.errors = []
        self.phase = 0                     # 0 coarse, 1 fine, 2 off
        self.actions = [drive_to_action(a, self.frequency, cfg.amplitude_range,
                                        cfg.frequency_range)[0]
                        for a in (self.coarse_amplitude, self.fine_amplitude,
                                  cfg.amplitude_range[0])]

    def _weight(self, info) -> float:
        if self.oracle:
            return self.u.task.fill_mass(self.u)
        return float(info.get("scale_reading", 0.0))

    def act(self, obs, info) -> np.ndarray:
        if self.env is None:
            raise RuntimeError("DosingReference.act() called before reset(obs, info, env)")
        if info.get("fill_closed", False):          # a fill closed in the last interval
            mass = info["fill_delivered"] if self.oracle else info["fill_reading"]
            self.errors.append(float(mass) - float(info["fill_target"]))
            if len(self.errors) % self.learn_every == 0:
                self.preact += self.learn_gain * float(np.mean(self.errors[-self.learn_every:]))
            self.phase = 0
        target = float(obs[self.i_target]) * self.target_scale
        w = self._weight(info)
        if self.phase == 0 and w >= target - self.fine_mass:
            self.phase = 1
        if self.phase == 1 and w >= target - self.preact:
            self.phase = 2
        return self.actions[self.phase].copy()


class NaiveCut:
    """Baseline 1 of the research note: one constant amplitude, cut (drive off) when the scale
    reading reaches M* (no pre-act: what is in flight and the scale's lag overfill)."""

    def __init__(self, amplitude: float = 1.2e-4, frequency: float = 100.0):
        self.amplitude, self.frequency = float(amplitude), float(frequency)
        self.env = None

    def __repr__(self) -> str:
        return f"NaiveCut(amplitude={self.amplitude:.3g})"

    def reset(self, obs, info, env) -> None:
        cfg = env_config(env)
        if cfg.task not in DOSING_TASKS:
            raise ValueError("NaiveCut needs a dosing env (VibroDosing-v0 / -v1)")
        self.env = env
        self.i_target = list(env.unwrapped.obs_names).index("target")
        self.target_scale = cfg.task_options.target_range[1]
        self.on, self.off = (drive_to_action(a, self.frequency, cfg.amplitude_range,
                                             cfg.frequency_range)[0]
                             for a in (self.amplitude, cfg.amplitude_range[0]))
        self.cut = False

    def act(self, obs, info) -> np.ndarray:
        if self.env is None:
            raise RuntimeError("NaiveCut.act() called before reset(obs, info, env)")
        if info.get("fill_closed", False):
            self.cut = False
        target = float(obs[self.i_target]) * self.target_scale
        self.cut = self.cut or float(info.get("scale_reading", 0.0)) >= target
        return (self.off if self.cut else self.on).copy()


def reference(env_id=None, difficulty=None, plant_split=None) -> DosingReference:
    """The shipped reference (agents/task_controllers.py factory signature)."""
    return DosingReference()


def oracle(env_id=None, difficulty=None, plant_split=None) -> DosingReference:
    """The reference given the true fill mass (in flight and landed)."""
    return DosingReference(oracle=True)


# constant actions searched for the best constant policy: amplitude from off to full, 100 Hz,
# finer around -0.75 (a = 5.5e-5 m, about 30 g/s: the mean target in one 5 s time-out)
CONSTANTS = ([-1.0, 0.5], [-0.85, 0.5], [-0.8, 0.5], [-0.75, 0.5], [-0.7, 0.5], [-0.65, 0.5],
             [-0.5, 0.5], [0.0, 0.5], [0.5, 0.5], [1.0, 0.5])
