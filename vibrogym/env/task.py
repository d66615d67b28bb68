"""Task logic of the conveyor environments: config, action map, observation, reward, piles.

This module owns everything the Gymnasium environments compute *around* the
physics, as plain functions and small classes over a :class:`Simulation` (or
its arrays) and a task state, so that the single env
(:mod:`vibrogym.env.conveyor_env`) and the native vector env run exactly the same
code and the physics exists once:

* :class:`EnvConfig` -- the validated environment options (ranges, scales,
  task, setpoint schedule); every invalid keyword raises ``ValueError`` naming it.
* :func:`map_action` -- action in [-1, 1]^2 -> amplitude (m) and frequency
  (Hz), with clipping and the drive limits (max acceleration, max stroke).
* :class:`SetpointTask` -- the setpoint schedule of one episode.
* :class:`Snapshot` / :func:`interval_rates` -- V_m and discharged mass per
  second over one control interval.
* :func:`observation` / :func:`reward` -- the scaled float32 observation and the
  reward terms.
* :func:`episode_scene` -- the per-episode physical configuration; the cache of
  settled piles that makes ``reset`` cheap is :mod:`vibrogym.env.piles` (re-exported
  here as ``PILES``, ``PileCache``, ``donor_scene``, ...).

SI units throughout (m, s, kg, Hz).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace

import numpy as np

from ..fidelity import Fidelity, load_fidelity
from ..scene import Scene, load_scene
from .piles import (PILES, Pile, PileCache, donor_scene, geometric_twin,  # noqa: F401
                    relax_pile)
from ..simulation import Simulation

TASKS = ("setpoint", "throughput")
SCHEDULES = ("constant", "step", "random")
# physical parameters settable as env kwargs, per episode in reset(options) and in `randomize`
PHYSICAL_PARAMS = ("flat_ratio", "friction_pp", "friction_pw", "restitution_pp",
                   "restitution_pw", "n_particles", "trough_angle_deg")
# the throughput task's default trough: the paper scene on 20 diameters, re-fed at the left end
# flat_ratio 0.81 (one of the paper's shapes): disks (p = 1) roll without resistance, so a
# recirculating heap of disks keeps flowing even with the vessel at rest
THROUGHPUT_SCENE_CHANGES = {"right_end": "recirculate", "trough_length": 0.2, "flat_ratio": 0.81}

OBS_LOW, OBS_HIGH = -10.0, 10.0      # observation box; entries are scaled to about [-1, 1]
OBS_NAMES = {
    "setpoint": ("conveying_velocity", "setpoint", "setpoint_error", "centroid_x",
                 "centroid_y", "spread_x", "height", "in_flight", "rms_speed",
                 "amplitude", "frequency"),
    "throughput": ("conveying_velocity", "throughput", "mean_throughput", "centroid_x",
                   "centroid_y", "spread_x", "height", "in_flight", "rms_speed",
                   "amplitude", "frequency"),
}
OBS_SIZE = 11


def _bad(name, value, allowed):
    raise ValueError(f"{name} = {value!r} is invalid: must be {allowed}")


def check_number(name, value, allowed, ok=lambda v: True, none_ok=False):
    if value is None and none_ok:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)) \
            or not math.isfinite(float(value)) or not ok(float(value)):
        _bad(name, value, allowed)
    return float(value)


def _range(name, value, allowed, ok):
    try:
        lo, hi = value
    except (TypeError, ValueError):
        _bad(name, value, allowed)
    lo = check_number(name, lo, allowed)
    hi = check_number(name, hi, allowed)
    if not (lo < hi and ok(lo, hi)):
        _bad(name, value, allowed)
    return (lo, hi)


@dataclass(frozen=True)
class EnvConfig:
    """Validated options of a conveyor environment (SI units).  See ``VibroConveyorEnv``."""
    task: str = "setpoint"
    control_interval: float = 0.05               # s held per step
    amplitude_range: tuple = (2e-5, 3e-4)       # m, action -1 .. +1
    frequency_range: tuple = (40.0, 120.0)      # Hz, action -1 .. +1
    angle_deg: float = 30.0                     # drive angle beta to the floor
    max_acceleration: float | None = None       # m/s^2, limit on a*(2 pi f)^2
    max_stroke: float | None = None             # m, limit on the peak-to-peak stroke 2a
    ramp_time: float | None = None              # s, None = min(0.02, control_interval/2)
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

    def __post_init__(self):
        s = object.__setattr__
        if self.task not in TASKS:
            _bad("task", self.task, "one of " + ", ".join(map(repr, TASKS)))
        s(self, "control_interval", check_number("control_interval", self.control_interval,
                                            "a finite number > 0 (s)", lambda v: v > 0))
        s(self, "amplitude_range", _range("amplitude_range", self.amplitude_range,
                                          "(low, high) in m with 0 <= low < high",
                                          lambda lo, hi: lo >= 0))
        s(self, "frequency_range", _range("frequency_range", self.frequency_range,
                                          "(low, high) in Hz with 0 < low < high",
                                          lambda lo, hi: lo > 0))
        s(self, "angle_deg", check_number("angle_deg", self.angle_deg, "in [-90, 90] (deg)",
                                     lambda v: -90 <= v <= 90))
        s(self, "max_acceleration", check_number("max_acceleration", self.max_acceleration,
                                            "None or a finite number > 0 (m/s^2)",
                                            lambda v: v > 0, none_ok=True))
        s(self, "max_stroke", check_number("max_stroke", self.max_stroke,
                                      "None or a finite number > 0 (m, peak-to-peak)",
                                      lambda v: v > 0, none_ok=True))
        s(self, "ramp_time", check_number("ramp_time", self.ramp_time,
                                     "None or a finite number in [0, control_interval] (s)",
                                     lambda v: 0 <= v <= self.control_interval, none_ok=True))
        if self.setpoint_schedule not in SCHEDULES:
            _bad("setpoint_schedule", self.setpoint_schedule,
                 "one of " + ", ".join(map(repr, SCHEDULES)))
        for name in ("setpoint", "setpoint_step"):
            s(self, name, check_number(name, getattr(self, name), "a finite number (m/s)"))
        s(self, "setpoint_step_time", check_number("setpoint_step_time", self.setpoint_step_time,
                                              "a finite number >= 0 (s)", lambda v: v >= 0))
        s(self, "setpoint_range", _range("setpoint_range", self.setpoint_range,
                                         "(low, high) in m/s with low < high",
                                         lambda lo, hi: True))
        for name in ("setpoint_switch_time", "setpoint_scale", "velocity_scale"):
            s(self, name, check_number(name, getattr(self, name), "a finite number > 0",
                                  lambda v: v > 0))
        s(self, "throughput_scale", check_number("throughput_scale", self.throughput_scale,
                                            "None or a finite number > 0 (kg/s)",
                                            lambda v: v > 0, none_ok=True))
        s(self, "effort_weight", check_number("effort_weight", self.effort_weight,
                                         "a finite number >= 0", lambda v: v >= 0))

    @property
    def effective_ramp_time(self) -> float:
        """Drive retuning ramp (s): ``ramp_time`` or min(0.02, control_interval / 2)."""
        return min(0.02, self.control_interval / 2) if self.ramp_time is None else self.ramp_time

    @classmethod
    def field_names(cls) -> tuple:
        return tuple(f.name for f in fields(cls))


# ------------------------------------------------------------------ action
@dataclass(frozen=True)
class DriveCommand:
    """The drive one action asks for and what is applied after clipping and limits."""
    amplitude: float             # m, applied
    frequency: float             # Hz, applied
    amplitude_requested: float   # m, from the (clipped) action before the drive limits
    action_clipped: bool         # the action had entries outside [-1, 1]
    drive_limited: bool          # the amplitude was scaled down by a drive limit


def map_action(action, cfg: EnvConfig) -> DriveCommand:
    """Map an action in [-1, 1]^2 linearly to (amplitude, frequency); see ``VibroConveyorEnv``.

    Entries outside [-1, 1] are clipped (``action_clipped``); a non-finite entry or a
    wrong shape raises ``ValueError``.  ``max_acceleration`` (on a*(2 pi f)^2) and
    ``max_stroke`` (on 2a) scale the amplitude down (``drive_limited``).
    """
    u = np.asarray(action, dtype=np.float64)
    if u.shape != (2,):
        raise ValueError(f"action has shape {u.shape}, expected (2,)")
    if not np.all(np.isfinite(u)):
        raise ValueError(f"action = {u.tolist()!r} is invalid: entries must be finite")
    clipped = bool(np.any(np.abs(u) > 1.0))
    u = np.clip(u, -1.0, 1.0)
    (a_lo, a_hi), (f_lo, f_hi) = cfg.amplitude_range, cfg.frequency_range
    a = a_lo + 0.5 * (u[0] + 1.0) * (a_hi - a_lo)
    f = f_lo + 0.5 * (u[1] + 1.0) * (f_hi - f_lo)
    a_req = a
    if cfg.max_acceleration is not None:
        a = min(a, cfg.max_acceleration / (2.0 * math.pi * f) ** 2)
    if cfg.max_stroke is not None:
        a = min(a, 0.5 * cfg.max_stroke)
    return DriveCommand(float(a), float(f), float(a_req), clipped, bool(a < a_req))


def effort(amplitude: float, frequency: float, cfg: EnvConfig) -> float:
    """Drive effort (a f / (a_max f_max))^2: the vessel's squared peak speed, in [0, 1]."""
    return (amplitude * frequency / (cfg.amplitude_range[1] * cfg.frequency_range[1])) ** 2


# ------------------------------------------------------------------ task
class SetpointTask:
    """Setpoint schedule of one episode, advanced once per control interval.

    ``constant``: ``setpoint`` throughout.  ``step``: ``setpoint`` until the step
    that starts at ``setpoint_step_time``, then ``setpoint_step``.  ``random``:
    the first value and each new one uniform in ``setpoint_range``; after each
    interval the value switches with probability control_interval /
    ``setpoint_switch_time`` (mean time between switches ``setpoint_switch_time``).
    """

    def __init__(self, schedule: str, setpoint: float, setpoint_step: float, step_time: float,
                 value_range: tuple, switch_time: float, control_interval: float,
                 rng: np.random.Generator):
        self.schedule = schedule
        self.rng = rng
        self.range = value_range
        self.after = setpoint_step
        self.step_index = int(round(step_time / control_interval))
        self.p_switch = min(1.0, control_interval / switch_time)
        self.k = 0
        self.value = float(rng.uniform(*value_range)) if schedule == "random" else float(setpoint)
        self._update()

    def _update(self):
        if self.schedule == "step" and self.k >= self.step_index:
            self.value = float(self.after)

    def advance(self) -> None:
        """Move to the next control interval (draws from the rng for ``random``)."""
        self.k += 1
        if self.schedule == "random":
            if self.rng.random() < self.p_switch:
                self.value = float(self.rng.uniform(*self.range))
        else:
            self._update()


def make_task(cfg: EnvConfig, rng: np.random.Generator, options: dict) -> SetpointTask | None:
    """The episode's task state (None for the throughput task); options override cfg."""
    if cfg.task != "setpoint":
        return None
    sched = options.get("schedule", options.get("setpoint_schedule", cfg.setpoint_schedule))
    if sched not in SCHEDULES:
        _bad("reset option schedule", sched, "one of " + ", ".join(map(repr, SCHEDULES)))
    sp = check_number("reset option setpoint", options.get("setpoint", cfg.setpoint),
                 "a finite number (m/s)")
    after = check_number("reset option setpoint_step",
                         options.get("setpoint_step", cfg.setpoint_step), "a finite number (m/s)")
    t_step = check_number("reset option setpoint_step_time",
                     options.get("setpoint_step_time", cfg.setpoint_step_time),
                     "a finite number >= 0 (s)", lambda v: v >= 0)
    return SetpointTask(sched, sp, after, t_step, cfg.setpoint_range, cfg.setpoint_switch_time,
                        cfg.control_interval, rng)


# ------------------------------------------------------------ measurement
@dataclass(frozen=True)
class Snapshot:
    """What an interval's rates need from the state at its start or end."""
    time: float
    x_rel: np.ndarray      # m, unwrapped x minus the vessel's x displacement
    active: np.ndarray     # bool mask of particles in the trough
    n_discharged: int


def snapshot(sim: Simulation) -> Snapshot:
    return Snapshot(sim.time, sim.unwrapped_x - sim.vessel[0], sim.active, sim.n_discharged)


def interval_rates(before: Snapshot, after: Snapshot, particle_mass: float) -> tuple[float, float]:
    """(V_m in m/s, discharged mass per second in kg/s) over one interval.

    V_m is eq. (15) over the interval: the mean over the particles in the
    trough at both ends of their x displacement per second, measured relative
    to the vessel (equal to eq. (15) over whole drive periods, and free of the
    vessel's own oscillation over short windows).  0 when no particle stayed.
    """
    span = after.time - before.time
    if span <= 0:
        return 0.0, 0.0
    keep = before.active & after.active
    v_m = float(np.mean(after.x_rel[keep] - before.x_rel[keep]) / span) if keep.any() else 0.0
    rate = (after.n_discharged - before.n_discharged) * particle_mass / span
    return v_m, float(rate)


# ----------------------------------------------------------- observation
@dataclass(frozen=True)
class ObsScales:
    """Observation scales, fixed for an env's lifetime (from its nominal scene)."""
    velocity: float          # m/s
    throughput: float        # kg/s
    trough_length: float     # m
    major_radius: float      # m

    @classmethod
    def from_scene(cls, cfg: EnvConfig, scene: Scene) -> "ObsScales":
        thr = cfg.throughput_scale
        if thr is None:
            thr = scene.n_particles * scene.particle_mass * cfg.velocity_scale / scene.trough_length
        return cls(cfg.velocity_scale, thr, scene.trough_length, scene.major_radius)


def _unit(value, lo, hi):
    return 2.0 * (value - lo) / (hi - lo) - 1.0


def observation(cfg: EnvConfig, scales: ObsScales, sim: Simulation, v_m: float,
                task: SetpointTask | None, throughput: float, mean_throughput: float) -> np.ndarray:
    """The float32 observation (see the table in ``VibroConveyorEnv``)."""
    st = sim.stats()
    a, f, _b = sim.drive
    vs = scales.velocity
    if task is not None:
        second, third = task.value / vs, (task.value - v_m) / vs
    else:
        second, third = throughput / scales.throughput, mean_throughput / scales.throughput
    if st.n_active > 0:
        m_total = st.n_active * sim.scene.particle_mass
        pile = (2.0 * st.centroid_x / scales.trough_length - 1.0,
                st.centroid_y / (10.0 * scales.major_radius),
                2.0 * st.spread_x / scales.trough_length,
                st.height / (20.0 * scales.major_radius),
                2.0 * st.in_flight_fraction - 1.0,
                math.sqrt(2.0 * st.kinetic_energy / m_total) / vs)
    else:
        pile = (0.0,) * 6
    obs = np.array((v_m / vs, second, third) + pile
                   + (_unit(a, *cfg.amplitude_range), _unit(f, *cfg.frequency_range)),
                   dtype=np.float64)
    return np.clip(np.nan_to_num(obs), OBS_LOW, OBS_HIGH).astype(np.float32)


def reward(cfg: EnvConfig, scales: ObsScales, v_m: float, throughput: float,
           setpoint: float | None, command: DriveCommand) -> tuple[float, dict]:
    """Reward of one interval and its terms (``reward_*`` keys for ``info``)."""
    pen = -cfg.effort_weight * effort(command.amplitude, command.frequency, cfg)
    if cfg.task == "setpoint":
        main = {"reward_tracking": -abs(v_m - setpoint) / cfg.setpoint_scale}
    else:
        main = {"reward_throughput": throughput / scales.throughput}
    terms = dict(main, reward_effort=pen)
    return float(sum(terms.values())), terms


# ------------------------------------------------------------ scenes
def base_scene(scene, task: str) -> Scene:
    """The env's nominal scene from a name, path, Scene or None (the task's default)."""
    if scene is None:
        sc = load_scene("periodic") if task == "setpoint" else \
            load_scene("paper").replace(**THROUGHPUT_SCENE_CHANGES)
    elif isinstance(scene, Scene):
        sc = scene
    elif isinstance(scene, str):
        sc = load_scene(scene)
    else:
        _bad("scene", scene, "None, a scene name, a path to a TOML file or a vibrogym.Scene")
    if task == "throughput" and sc.right_end != "recirculate":
        if sc.is_periodic:
            _bad("scene", sc.name, "a trough with ends for task='throughput' (right_end "
                 "'open', 'wall' or 'recirculate'; it is run as 'recirculate'), not periodic")
        sc = sc.replace(right_end="recirculate")
    return sc


def resolve_fidelity(fidelity, stiffness_scale=None) -> Fidelity:
    """The env's fidelity preset (name, path or Fidelity), with ``stiffness_scale``
    (if not None) replacing the preset's stiffness factor."""
    fid = load_fidelity(fidelity)
    if stiffness_scale is not None:
        scale = check_number("stiffness_scale", stiffness_scale, "None or a finite number > 0",
                             lambda v: v > 0)
        fid = replace(fid, name=f"{fid.name}, stiffness/{scale:g}", stiffness_scale=scale)
    return fid


def episode_scene(nominal: Scene, params: dict, fidelity: Fidelity, keep=()) -> Scene:
    """The nominal scene with the episode's physical parameters, at the given fidelity.

    ``keep``: Scene fields the user set explicitly (``scene_overrides``); the preset
    leaves them alone (explicit values win, as with ``vibrogym run --set``).
    """
    changes = {k: v for k, v in params.items() if v is not None}
    scene = nominal.replace(**changes) if changes else nominal
    preset = {k: v for k, v in fidelity.changes(scene).items() if k not in set(keep)}
    return scene.replace(**preset) if preset else scene


def draw_randomized(randomize: dict, rng: np.random.Generator) -> dict:
    """One draw of each randomised parameter: (lo, hi) uniform (integers inclusive for
    ``n_particles``), a list picks one entry.  Names are drawn in sorted order."""
    out = {}
    for name in sorted(randomize):
        spec = randomize[name]
        if isinstance(spec, list):
            out[name] = spec[int(rng.integers(len(spec)))]
        elif name == "n_particles":
            out[name] = int(rng.integers(spec[0], spec[1] + 1))
        else:
            out[name] = float(rng.uniform(spec[0], spec[1]))
    return out


def check_randomize(randomize, nominal: Scene) -> dict:
    """Validate a ``randomize`` mapping (names, ranges, and the scenes at their ends)."""
    if randomize is None:
        return {}
    if not isinstance(randomize, dict):
        _bad("randomize", randomize, "None or a dict {parameter: (low, high) or [choices]}")
    out = {}
    for name, spec in randomize.items():
        if name not in PHYSICAL_PARAMS:
            _bad(f"randomize key {name!r}", spec, "a key among " + ", ".join(PHYSICAL_PARAMS))
        if isinstance(spec, list):
            if not spec:
                _bad(f"randomize[{name!r}]", spec, "a non-empty list of values")
            values = list(spec)
        else:
            try:
                lo, hi = spec
            except (TypeError, ValueError):
                _bad(f"randomize[{name!r}]", spec, "a (low, high) tuple or a list of values")
            if name == "n_particles" and not all(isinstance(v, (int, np.integer))
                                                 and not isinstance(v, bool) for v in (lo, hi)):
                _bad(f"randomize[{name!r}]", spec, "a (low, high) tuple of integers")
            if isinstance(lo, bool) or isinstance(hi, bool) or not lo <= hi:
                _bad(f"randomize[{name!r}]", spec, "a (low, high) tuple with low <= high")
            values = [lo, hi]
            spec = (lo, hi)
        for v in values:
            try:
                nominal.replace(**{name: v})
            except ValueError as exc:
                raise ValueError(f"randomize[{name!r}] = {spec!r} is invalid: {exc}") from None
        out[name] = spec
    return out

