"""Options of the conveyor environments: the frozen, validated :class:`EnvConfig`.

This module owns the env's task-independent options and their defaults (SI units): the
task, control interval, action box (defaults from :mod:`vibrogym.drive_rules`), drive
limits, setpoint schedule, observation scales and reward weights.  Every invalid value
raises ``ValueError`` naming it (:mod:`vibrogym.validation`).
"""
from __future__ import annotations

from dataclasses import dataclass, fields

from .. import validation as V
from ..drive_rules import (DEFAULT_AMPLITUDE_RANGE, DEFAULT_FREQUENCY_RANGE, check_angle_deg,
                           check_limits, retune_ramp_time)

__all__ = ["EnvConfig", "TASKS", "OBS_MODES", "SCHEDULES", "PHYSICAL_PARAMS", "TASK_SCENES", "PLANT_SPLIT_NAMES", "task_scene"]

from .plugins import TASK_PLUGINS, plugin_config

TASKS = ("setpoint", "throughput") + tuple(TASK_PLUGINS)
OBS_MODES = ("privileged", "sensors")     # pile statistics | what a plant measures
SCHEDULES = ("constant", "step", "random")
# physical parameters settable as env kwargs, per episode in reset(options) and in `randomize`
PHYSICAL_PARAMS = ("flat_ratio", "friction_pp", "friction_pw", "restitution_pp",
                   "restitution_pw", "n_particles", "trough_angle_deg")
# each task's default scene (a name in envs/)
TASK_SCENES = {"setpoint": "periodic", "throughput": "recirculating"}   # + each plugin's DEFAULT_SCENE
PLANT_SPLIT_NAMES = ("train", "test_interp", "test_extrap")


@dataclass(frozen=True)
class EnvConfig:
    """Validated options of a conveyor environment (SI units).  See ``VibroConveyorEnv``."""
    task: str = "setpoint"
    control_interval: float = 0.05               # s held per step
    amplitude_range: tuple = DEFAULT_AMPLITUDE_RANGE   # m, action -1 .. +1
    frequency_range: tuple = DEFAULT_FREQUENCY_RANGE   # Hz, action -1 .. +1
    angle_deg: float = 30.0                     # drive angle beta to the floor
    max_acceleration: float | None = None       # m/s^2, limit on a*(2 pi f)^2
    max_stroke: float | None = None             # m, limit on the peak-to-peak stroke 2a
    ramp_time: float | None = None              # s, None = drive_rules.retune_ramp_time
    setpoint: float = 0.04                      # m/s, constant value / value before the step
    setpoint_schedule: str = "constant"
    setpoint_step: float = 0.08                 # m/s, value after the step
    setpoint_step_time: float = 2.5             # s, time of the step
    setpoint_range: tuple = (0.01, 0.12)        # m/s, random schedule draws
    setpoint_switch_time: float = 1.0           # s, mean time between random switches
    setpoint_scale: float = 0.05                # m/s, tracking error giving reward -1
    velocity_scale: float = 0.2                 # m/s, observation scale of velocities
    throughput_scale: float | None = None       # kg/s, None = fill mass * velocity_scale / length
    effort_weight: float = 0.1
    action_rate_limit: float | None = None      # max change of each action entry per step
    action_change_weight: float = 0.0           # reward weight of the action-change cost
    obs_mode: str | None = None                 # "privileged" | "sensors"; None = the plugin
                                                # task's DEFAULT_OBS_MODE, else "privileged"
    difficulty: str | None = None               # plugin tasks only: "easy" | "medium" | "hard"
    plant_split: str | None = None              # None (the nominal plant) | "train" |
                                                # "test_interp" | "test_extrap" (plant_split.py)
    task_options: object = None                 # plugin tasks only: dict of the task's options
    feed_rate: object = None                    # feed_rate only: the same as task_options

    def __post_init__(self):
        s = object.__setattr__
        V.choice("task", self.task, TASKS)
        V.choice("plant_split", self.plant_split, (None,) + PLANT_SPLIT_NAMES)
        if self.task in TASK_PLUGINS:       # the task's own options (vibrogym.env.plugins)
            options_class = plugin_config(self.task)
            if self.obs_mode is None:
                s(self, "obs_mode", options_class.DEFAULT_OBS_MODE)
            spec = self.task_options
            if self.task == "feed_rate" and self.feed_rate is not None:
                if spec is not None:
                    V.invalid("feed_rate", self.feed_rate, "None when task_options is given "
                              "(feed_rate is another name of task_options)")
                spec = self.feed_rate
            s(self, "task_options", options_class.from_spec(spec, self.difficulty))
            s(self, "difficulty", self.task_options.difficulty)
            if self.task == "feed_rate":
                s(self, "feed_rate", self.task_options)
        elif (self.difficulty, self.task_options, self.feed_rate) != (None, None, None):
            V.invalid("difficulty / task_options", (self.difficulty, self.task_options),
                      "None for task = " + repr(self.task) + " (tasks with options: "
                      + ", ".join(TASK_PLUGINS) + ")")
        if self.obs_mode is None:
            s(self, "obs_mode", "privileged")
        V.choice("obs_mode", self.obs_mode, OBS_MODES)
        s(self, "control_interval", V.number("control_interval", self.control_interval,
                                            "a finite number > 0 (s)", lambda v: v > 0))
        s(self, "amplitude_range", V.number_pair("amplitude_range", self.amplitude_range,
                                          "(low, high) in m with 0 <= low < high",
                                          lambda lo, hi: lo >= 0))
        s(self, "frequency_range", V.number_pair("frequency_range", self.frequency_range,
                                          "(low, high) in Hz with 0 < low < high",
                                          lambda lo, hi: lo > 0))
        s(self, "angle_deg", check_angle_deg("angle_deg", self.angle_deg))
        max_acceleration, max_stroke = check_limits(self.max_acceleration, self.max_stroke)
        s(self, "max_acceleration", max_acceleration)
        s(self, "max_stroke", max_stroke)
        s(self, "ramp_time", V.number("ramp_time", self.ramp_time,
                                     "None or a finite number in [0, control_interval] (s)",
                                     lambda v: 0 <= v <= self.control_interval, none_ok=True))
        V.choice("setpoint_schedule", self.setpoint_schedule, SCHEDULES)
        s(self, "setpoint_step_time", V.number("setpoint_step_time", self.setpoint_step_time,
                                              "a finite number >= 0 (s)", lambda v: v >= 0))
        s(self, "setpoint_range", V.number_pair("setpoint_range", self.setpoint_range,
                                         "(low, high) in m/s with low < high",
                                         lambda lo, hi: True))
        # the values the schedule uses must lie in setpoint_range (the others need be finite)
        used = {"constant": ("setpoint",), "step": ("setpoint", "setpoint_step"),
                "random": ()}[self.setpoint_schedule]
        for name in ("setpoint", "setpoint_step"):
            value = getattr(self, name)
            s(self, name, self.check_setpoint(name, value) if name in used else
              V.number(name, value, "a finite number (m/s)"))
        for name in ("setpoint_switch_time", "setpoint_scale", "velocity_scale"):
            s(self, name, V.number(name, getattr(self, name), "a finite number > 0",
                                  lambda v: v > 0))
        s(self, "throughput_scale", V.number("throughput_scale", self.throughput_scale,
                                            "None or a finite number > 0 (kg/s)",
                                            lambda v: v > 0, none_ok=True))
        s(self, "effort_weight", V.number("effort_weight", self.effort_weight,
                                         "a finite number >= 0", lambda v: v >= 0))
        s(self, "action_rate_limit", V.number(
            "action_rate_limit", self.action_rate_limit,
            "None or a finite number in (0, 2] (action units per step)",
            lambda v: 0 < v <= 2, none_ok=True))
        s(self, "action_change_weight", V.number("action_change_weight",
                                                 self.action_change_weight,
                                                 "a finite number >= 0", lambda v: v >= 0))

    def check_setpoint(self, name: str, value) -> float:
        """A setpoint (m/s) within ``setpoint_range``, the env's documented range."""
        lo, hi = self.setpoint_range
        return V.number(name, value, f"a finite number in setpoint_range = [{lo:g}, {hi:g}] m/s",
                        lambda v: lo <= v <= hi)

    @property
    def effective_ramp_time(self) -> float:
        """Drive retuning ramp (s): ``ramp_time`` or min(0.02, control_interval / 2)."""
        return retune_ramp_time(self.control_interval, self.ramp_time)

    @classmethod
    def field_names(cls) -> tuple:
        return tuple(f.name for f in fields(cls))


def task_scene(task: str) -> str:
    """The default scene (a name in ``envs/``) of ``task``."""
    if task in TASK_PLUGINS:
        return plugin_config(task).DEFAULT_SCENE
    return TASK_SCENES[task]
