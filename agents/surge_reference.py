"""Reference and oracle controllers of ``VibroSurge-v0`` and ``-v1`` (steady output, random dumps).

* :class:`SurgeLevelP` -- the **reference**: P-only averaging level control (the classic
  surge-vessel rule).  The hopper level L (particles) comes from the observation's
  ``hopper_level`` entry (noisy, lagged; held on a dropout), low-pass filtered with time
  constant ``filter_tau``; the output rate asked for is

      Q_cmd = Q_nom (1 + (L_f - L_sp) / D_max)

  with L_sp = half the hopper's capacity and the **gain sized for the largest dump** D_max
  (the difficulty's ``dump_size`` high end): a largest dump landing at the set level doubles
  the output rate, and an empty hopper stops it.  Q_nom is the task's nominal mean inflow
  (a constant of the task).  Q_cmd maps to the amplitude at 100 Hz by :data:`FLOW_MAP`, the
  surge scene's measured steady flow (nominal plant, docs/tasks.md); no integral action:
  the level absorbs the flow map's error on another plant.
* :class:`SurgeLevelPFF` -- a comparison, not the reference: the P law plus a feed-forward
  of the observation's upstream rate signal ``supply_rate`` (c_meas - 1, noisy and late),
  Q_cmd = Q_nom (1 + (c_meas - 1) + (L_f - L_sp) / D_max).
* :class:`SurgeOracle` -- the same controller given what no plant measures: the **true
  level** (``env.unwrapped.sim.hopper_level``, no noise, lag or filter) and the **true
  supply rate** Q_in(t) (``env.unwrapped.task.supply_rate``) as its feed-forward in place
  of Q_nom, with a gentler level gain (it need not absorb the supply's changes):

      Q_cmd = Q_in(t) + (L - L_sp) m / T_fb,   T_fb = ``feedback_time`` = 10 s

  (m the episode's particle mass).
* :data:`CONSTANTS` -- constant-policy candidates: 100 Hz at the flow map's amplitude for
  0.7, 0.85, 1, 1.15 and 1.3 x the nominal inflow.
* :data:`TASK_ENTRY` -- this task's entry of ``agents/task_controllers.py`` (reference and
  oracle factories, constants, the physical spec, tiny smoke kwargs), for both versions.

Controllers of the :class:`vibrogym.control.Controller` protocol.  SI units; levels and
dumps in particles.
"""
from __future__ import annotations

import math

import numpy as np

from agents.open_loop import drive_to_action, env_config

__all__ = ["SurgeLevelP", "SurgeLevelPFF", "SurgeOracle", "FLOW_MAP", "CONSTANTS", "SURGE_TASKS",
           "flow_to_amplitude",
           "constant_actions", "make_reference", "make_oracle", "spec", "TASK_ENTRY"]

# envs/surge.toml (fast preset, nominal plant p = 0.81), 100 Hz, 30 deg: steady discharge
# (kg/s) at amplitude (m), the mean over 4-10 s of a constant drive with the hopper topped up,
# seed 0 (docs/tasks.md)
FLOW_MAP = ((0.0, 2.0e-5), (0.0071, 3.0e-5), (0.0262, 4.0e-5), (0.0343, 5.0e-5),
            (0.0485, 6.5e-5), (0.0697, 8.0e-5), (0.0989, 1.0e-4), (0.1332, 1.3e-4),
            (0.1696, 1.7e-4), (0.1978, 2.2e-4))
FREQUENCY = 100.0          # Hz, held by every controller here
SURGE_TASKS = ("surge", "surge_small_dumps")   # VibroSurge-v0 and -v1 (the env's ``task``)
CONSTANT_FACTORS = (0.7, 0.85, 1.0, 1.15, 1.3)


def flow_to_amplitude(q: float, flow_map=FLOW_MAP) -> float:
    """The amplitude (m) of ``flow_map`` for the flow ``q`` (kg/s), linear between points."""
    qs, amps = np.asarray(flow_map, dtype=float).T
    return float(np.interp(q, qs, amps))


def constant_actions(q_nom: float = 0.0505, factors=CONSTANT_FACTORS, cfg=None) -> list:
    """Constant actions at 100 Hz for the flows ``factors`` x ``q_nom`` (kg/s) by the flow
    map (default action box: 0.02-0.3 mm, 40-120 Hz)."""
    a_range = (2e-5, 3e-4) if cfg is None else cfg.amplitude_range
    f_range = (40.0, 120.0) if cfg is None else cfg.frequency_range
    return [tuple(float(v) for v in drive_to_action(flow_to_amplitude(c * q_nom), FREQUENCY,
                                                    a_range, f_range)[0]) for c in factors]


# Q_nom of the default (medium) surge env: 25 particles of 6.06 g every 3 s
CONSTANTS = constant_actions()


class _SurgeBase:
    def __init__(self, frequency: float = FREQUENCY, flow_map=FLOW_MAP):
        self.frequency = float(frequency)
        self.flow_map = flow_map
        self.env = None

    def _setup(self, env):
        cfg = env_config(env)
        if cfg.task not in SURGE_TASKS:
            raise ValueError(f"{type(self).__name__} needs a surge env (VibroSurge-v0 or -v1)")
        u = env.unwrapped
        self.env, self.cfg, self.u = env, cfg, u
        self.so = cfg.task_options
        self.dt = cfg.control_interval
        self.mass = u.scene.particle_mass                 # kg, the configured scene's
        self.capacity = u.scene.reservoir_capacity
        self.q_nom = self.so.nominal_rate(self.mass)      # kg/s
        self.level_sp = 0.5 * self.capacity

    def _action(self, q_cmd: float) -> np.ndarray:
        a = flow_to_amplitude(max(q_cmd, 0.0), self.flow_map)
        if q_cmd <= 0.0:
            a = self.cfg.amplitude_range[0]
        action, _ = drive_to_action(a, self.frequency, self.cfg.amplitude_range,
                                    self.cfg.frequency_range)
        return action


class SurgeLevelP(_SurgeBase):
    """P-only averaging level control on the measured level (see the module docstring)."""

    def __init__(self, filter_tau: float = 0.5, gain_dump: float | None = None, **kw):
        super().__init__(**kw)
        self.filter_tau = float(filter_tau)
        self.gain_dump = gain_dump        # None = the difficulty's largest dump

    def __repr__(self) -> str:
        return f"SurgeLevelP(filter_tau={self.filter_tau:g}, gain_dump={self.gain_dump})"

    def reset(self, obs, info, env) -> None:
        self._setup(env)
        self.i_level = list(self.u.obs_names).index("hopper_level") \
            if self.cfg.obs_mode == "sensors" else 1
        self.d_max = float(self.so.dump_size[1] if self.gain_dump is None else self.gain_dump)
        self.level = float(obs[self.i_level]) * self.capacity

    def act(self, obs, info) -> np.ndarray:
        if self.env is None:
            raise RuntimeError("SurgeLevelP.act() called before reset(obs, info, env)")
        measured = float(obs[self.i_level]) * self.capacity
        w = 1.0 - math.exp(-self.dt / self.filter_tau) if self.filter_tau > 0 else 1.0
        self.level += w * (measured - self.level)
        q = self.q_nom * (1.0 + (self.level - self.level_sp) / max(self.d_max, 1.0))
        return self._action(q)


class SurgeLevelPFF(SurgeLevelP):
    """The reference plus a feed-forward of the upstream rate signal: Q_cmd = (the P law's
    Q_cmd) + (c_meas - 1) Q_nom, with c_meas - 1 the sensor observation's ``supply_rate``
    entry.  The classical answer to a measured disturbance (not the task's reference, which
    is P-only as the research note's T4 baseline): a comparison row that says how much of a
    learner's gain a textbook feed-forward gets too (docs/tasks.md)."""

    def __repr__(self) -> str:
        return f"SurgeLevelPFF(filter_tau={self.filter_tau:g}, gain_dump={self.gain_dump})"

    def reset(self, obs, info, env) -> None:
        super().reset(obs, info, env)
        if self.cfg.obs_mode != "sensors":
            raise ValueError("SurgeLevelPFF reads the supply_rate entry: obs_mode='sensors'")
        self.i_supply = list(self.u.obs_names).index("supply_rate")

    def act(self, obs, info) -> np.ndarray:
        if self.env is None:
            raise RuntimeError("SurgeLevelPFF.act() called before reset(obs, info, env)")
        measured = float(obs[self.i_level]) * self.capacity
        w = 1.0 - math.exp(-self.dt / self.filter_tau) if self.filter_tau > 0 else 1.0
        self.level += w * (measured - self.level)
        q = self.q_nom * (1.0 + float(obs[self.i_supply])
                          + (self.level - self.level_sp) / max(self.d_max, 1.0))
        return self._action(q)


class SurgeOracle(SurgeLevelP):
    """The reference given the true level and the true supply rate (module docstring)."""

    def __init__(self, feedback_time: float = 10.0, **kw):
        super().__init__(filter_tau=0.0, **kw)
        self.feedback_time = float(feedback_time)

    def __repr__(self) -> str:
        return f"SurgeOracle(feedback_time={self.feedback_time:g})"

    def reset(self, obs, info, env) -> None:
        super().reset(obs, info, env)
        self.task = self.u.task
        self.mass = self.u.sim.scene.particle_mass        # the episode's (true) particle mass
        self.k = 0

    def act(self, obs, info) -> np.ndarray:
        if self.env is None:
            raise RuntimeError("SurgeOracle.act() called before reset(obs, info, env)")
        t = self.k * self.dt
        self.k += 1
        level = self.u.sim.hopper_level
        q = self.task.supply_rate(t) + (level - self.level_sp) * self.mass / self.feedback_time
        return self._action(q)


# ------------------------------------------------- task-suite registry entry (task_controllers)
def make_reference(env_id=None, difficulty=None, plant_split=None) -> SurgeLevelP:
    """The reference of ``VibroSurge-v0`` (the J_ref of its score) at any level and split."""
    return SurgeLevelP()


def make_oracle(env_id=None, difficulty=None, plant_split=None) -> SurgeOracle:
    """The oracle of ``VibroSurge-v0``: true level and supply rate."""
    return SurgeOracle()


# the physical spec judged on the reference's mean metrics at easy (a choice of this module):
# no more than one particle spilt and 0.5 s starved per episode on average, and the 1 s output
# rate's standard deviation at most 25 % of the nominal inflow (48-50 g/s)
SPEC_SPILL_KG = 0.0061
SPEC_STARVATION_S = 0.5
SPEC_RATE_STD = 0.0125       # kg/s


def spec(metrics: dict):
    """``(met, text)``: the surge spec on mean episode metrics (see the constants above)."""
    try:
        spill, starve, std = (metrics[k] for k in ("spill_kg", "starvation_s", "output_rate_std"))
    except KeyError as exc:
        return False, f"no {exc.args[0]} metric"
    met = spill <= SPEC_SPILL_KG and starve <= SPEC_STARVATION_S and std <= SPEC_RATE_STD
    return bool(met), (f"spill {1e3 * spill:.1f} g (<= {1e3 * SPEC_SPILL_KG:g}), starvation "
                       f"{starve:.2f} s (<= {SPEC_STARVATION_S:g}), output-rate std "
                       f"{1e3 * std:.1f} g/s (<= {1e3 * SPEC_RATE_STD:g})")


# a tiny soft surge feeder for tests / tasks_report --quick (tests/test_surge.py)
SMOKE_KWARGS = {"stiffness_scale": 100.0, "control_interval": 0.05,
                "scene_overrides": {"n_particles": 70, "hopper_capacity": 30},
                "task_options": {"dump_size": (10, 20), "dump_interval": (0.1, 0.3)},
                "max_episode_steps": 5}

TASK_ENTRY = {"reference": make_reference, "oracle": make_oracle,
              "constants": [list(a) for a in CONSTANTS], "spec": spec,
              "smoke_kwargs": SMOKE_KWARGS}
