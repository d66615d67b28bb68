"""Task logic of the conveyor environments: action map, schedules, observation, reward.

This module owns everything the Gymnasium environments compute *around* the
physics, as plain functions and small classes over a :class:`Simulation` (or
its arrays) and a task state, so that the single env
(:mod:`vibrogym.env.conveyor_env`) and the native vector env run exactly the same
code and the physics exists once:

* :func:`map_action` -- action in [-1, 1]^2 -> amplitude (m) and frequency
  (Hz), with clipping and the drive limits (max acceleration, max stroke); for a
  resonant tray duty (-) and frequency, whose limits act on the measured response
  (:mod:`vibrogym.env.drive`).
* :class:`SetpointTask` -- the setpoint schedule of one episode.
* :func:`interval_rates` -- V_m (:mod:`vibrogym.measurement`) and discharged mass per
  second over one control interval.
* :func:`observation` / :func:`reward` -- the scaled float32 observation and the
  reward terms.
* :func:`resolve_scale` / :func:`make_plant` / :func:`advance_plant` / :func:`plant_info`
  -- the discharge scale and mass balance of an episode (:mod:`vibrogym.plant`):
  ``info["mass_balance"]``, ``info["mass_balance_counts"]``, ``info["scale_reading"]``.
* :func:`episode_scene` -- the per-episode physical configuration (the options are
  :class:`vibrogym.env.config.EnvConfig`; the settled-pile cache that makes ``reset``
  cheap is :mod:`vibrogym.env.piles`).

SI units throughout (m, s, kg, Hz).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from .. import validation as V
from ..drive_rules import limit_amplitude
from ..fidelity import Fidelity, load_fidelity
from ..scene import Scene, load_scene
from ..measurement import PositionSnapshot, conveying_velocity
from ..plant import DischargeScale, MassLedger, ScaleConfig
from ..simulation import Simulation
from .config import PHYSICAL_PARAMS, SCHEDULES, EnvConfig, task_scene
from .plugins import TASK_PLUGINS, plugin_config

OBS_LOW, OBS_HIGH = -10.0, 10.0      # observation box; entries are scaled to about [-1, 1]
OBS_NAMES = {
    "setpoint": ("conveying_velocity", "setpoint", "setpoint_error", "centroid_x",
                 "centroid_y", "spread_x", "height", "in_flight", "rms_speed",
                 "amplitude", "frequency"),
    "throughput": ("conveying_velocity", "throughput", "mean_throughput", "centroid_x",
                   "centroid_y", "spread_x", "height", "in_flight", "rms_speed",
                   "amplitude", "frequency"),
}


def privileged_names(task: str) -> tuple:
    """Names of the privileged observation's 11 entries for ``task`` (a plugin task names
    entries 1 and 2 itself: ``PRIVILEGED_NAMES``)."""
    if task in TASK_PLUGINS:
        second, third = plugin_config(task).PRIVILEGED_NAMES
        base = OBS_NAMES["setpoint"]
        return (base[0], second, third) + base[3:]
    return OBS_NAMES[task]
OBS_SIZE = 11


# ------------------------------------------------------------------ action
@dataclass(frozen=True)
class DriveCommand:
    """The drive one action asks for and what is applied after clipping and limits."""
    amplitude: float             # m, applied
    frequency: float             # Hz, applied
    amplitude_requested: float   # m, from the (clipped) action before the drive limits
    action_clipped: bool         # the action had entries outside [-1, 1]
    drive_limited: bool          # the amplitude was scaled down by a drive limit
    action: np.ndarray = field(default_factory=lambda: np.full(2, -1.0))  # applied, in [-1, 1]
    rate_limited: bool = False   # the change from the previous action was cut to the rate limit
    action_change: float = 0.0   # sum((du / 2)^2) / 2 in [0, 1]: the size of the change
    # resonant drive (drive_model = "resonant"; NaN for the kinematic drive): the duty
    # applied after the stroke limiter and asked for by the action (-, in [0, 1]); the
    # amplitude fields then hold the tray's measured amplitude (vibrogym.env.drive)
    duty: float = math.nan
    duty_requested: float = math.nan


# the applied action before the first step of an episode: the lowest drive of the box
INITIAL_ACTION = np.array([-1.0, -1.0])


def map_action(action, cfg: EnvConfig, previous=None, resonant: bool = False) -> DriveCommand:
    """Map an action in [-1, 1]^2 linearly to (amplitude, frequency); see ``VibroConveyorEnv``.

    ``resonant`` (a scene with drive_model = "resonant"): the first entry maps to the duty
    u = (u0 + 1) / 2 in [0, 1] (``duty_requested`` = ``duty``; the amplitude fields are
    NaN until the tray's response is measured) and the drive limits are left to the
    stroke limiter of :mod:`vibrogym.env.drive`.

    Entries outside [-1, 1] are clipped (``action_clipped``); a non-finite, boolean or
    complex entry or a wrong shape raises ``ValueError``.  With ``action_rate_limit`` r,
    each entry moves at most r from ``previous`` (the last applied action, default
    :data:`INITIAL_ACTION`) per step (``rate_limited``).  ``max_acceleration`` (on
    a*(2 pi f)^2) and ``max_stroke`` (on 2a) scale the amplitude down (``drive_limited``).
    """
    raw = np.asarray(action)
    if raw.dtype.kind not in "iuf":
        V.invalid("action", action, "real numbers (not booleans, complex numbers or strings)")
    u = raw.astype(np.float64)
    if u.shape != (2,):
        raise ValueError(f"action has shape {u.shape}, expected (2,)")
    if not np.all(np.isfinite(u)):
        raise ValueError(f"action = {u.tolist()!r} is invalid: entries must be finite")
    clipped = bool(np.any(np.abs(u) > 1.0))
    u = np.clip(u, -1.0, 1.0)
    prev = INITIAL_ACTION if previous is None else np.asarray(previous, dtype=np.float64)
    rate_limited = False
    if cfg.action_rate_limit is not None:
        step = np.clip(u - prev, -cfg.action_rate_limit, cfg.action_rate_limit)
        rate_limited = bool(np.any(np.abs(step - (u - prev)) > 1e-12))
        u = prev + step
    change = float(0.5 * np.sum((0.5 * (u - prev)) ** 2))
    (a_lo, a_hi), (f_lo, f_hi) = cfg.amplitude_range, cfg.frequency_range
    if resonant:
        f = f_lo + 0.5 * (u[1] + 1.0) * (f_hi - f_lo)
        duty = 0.5 * (u[0] + 1.0)
        return DriveCommand(math.nan, float(f), math.nan, clipped, False, u.copy(),
                            rate_limited, change, float(duty), float(duty))
    a = a_lo + 0.5 * (u[0] + 1.0) * (a_hi - a_lo)
    f = f_lo + 0.5 * (u[1] + 1.0) * (f_hi - f_lo)
    a_req = a
    a = limit_amplitude(a, f, cfg.max_acceleration, cfg.max_stroke)
    return DriveCommand(float(a), float(f), float(a_req), clipped, bool(a < a_req), u.copy(),
                        rate_limited, change)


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

    def scaled_value(self, cfg) -> float:
        """The setpoint entry of the sensor observation (/ velocity_scale)."""
        return self.value / cfg.velocity_scale


def make_task(cfg: EnvConfig, rng: np.random.Generator, options: dict) -> SetpointTask | None:
    """The episode's task state (None for the throughput task); options override cfg.

    A plugin task (:mod:`vibrogym.env.plugins`, e.g. ``"feed_rate"``): its ``TASK_CLASS``
    (its own rng stream, spawned from ``rng``), whose hooks the env calls."""
    if cfg.task in TASK_PLUGINS:
        return type(cfg.task_options).TASK_CLASS(cfg, cfg.task_options, rng.spawn(1)[0], options)
    if cfg.task != "setpoint":
        return None
    sched = options.get("schedule", options.get("setpoint_schedule", cfg.setpoint_schedule))
    V.choice("reset option schedule", sched, SCHEDULES)
    sp, after = options.get("setpoint", cfg.setpoint), options.get("setpoint_step", cfg.setpoint_step)
    if sched != "random":      # the values this schedule uses lie in setpoint_range
        sp = cfg.check_setpoint("reset option setpoint", sp)
    if sched == "step":
        after = cfg.check_setpoint("reset option setpoint_step", after)
    t_step = V.number("reset option setpoint_step_time",
                     options.get("setpoint_step_time", cfg.setpoint_step_time),
                     "a finite number >= 0 (s)", lambda v: v >= 0)
    return SetpointTask(sched, sp, after, t_step, cfg.setpoint_range, cfg.setpoint_switch_time,
                        cfg.control_interval, rng)


# ------------------------------------------------------------ measurement
def interval_rates(before: PositionSnapshot, after: PositionSnapshot,
                   particle_mass: float) -> tuple[float, float]:
    """(V_m in m/s, discharged mass per second in kg/s) over one control interval.

    V_m is eq. (15) over the interval (:func:`vibrogym.measurement.conveying_velocity`)
    relative to the vessel, which removes the vessel's own oscillation from a window
    shorter than a drive period; 0 when no particle stayed in the trough.
    """
    span = after.time - before.time
    if span <= 0:
        return 0.0, 0.0
    v_m = conveying_velocity(before, after, relative_to_vessel=True, empty=0.0)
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
    if math.isnan(a):         # a resonant tray before its first whole period: at rest
        a = 0.0
    vs = scales.velocity
    if isinstance(task, SetpointTask):
        second, third = task.value / vs, (task.value - v_m) / vs
    elif task is not None:       # the extension point (e.g. feed_rate: setpoint, true flow)
        second, third = task.privileged_entries()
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
    terms = dict(main, reward_effort=pen,
                 reward_action_change=-cfg.action_change_weight * command.action_change)
    return float(sum(terms.values())), terms


# ------------------------------------------------------------ scenes
def base_scene(scene, task: str) -> Scene:
    """The env's nominal scene from a name, path, Scene or None (the task's default)."""
    if scene is None:
        sc = load_scene(task_scene(task))
    elif isinstance(scene, Scene):
        sc = scene
    elif isinstance(scene, str):
        sc = load_scene(scene)
    else:
        V.invalid("scene", scene, "None, a scene name, a path to a TOML file or a vibrogym.Scene")
    if task == "throughput" and sc.right_end != "recirculate" and not sc.has_hopper:
        if sc.is_periodic:
            V.invalid("scene", sc.name, "a trough with ends for task='throughput' (right_end "
                 "'open', 'wall' or 'recirculate'; it is run as 'recirculate'), not periodic")
        sc = sc.replace(right_end="recirculate")
    if task in TASK_PLUGINS:
        plugin_config(task)().check_scene(sc)
    return sc


def resolve_fidelity(fidelity, stiffness_scale=None) -> Fidelity:
    """The env's fidelity preset (name, path or Fidelity), with ``stiffness_scale``
    (if not None) replacing the preset's stiffness factor."""
    fid = load_fidelity(fidelity)
    if stiffness_scale is not None:
        scale = V.number("stiffness_scale", stiffness_scale, "None or a finite number > 0",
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
        V.invalid("randomize", randomize, "None or a dict {parameter: (low, high) or [choices]}")
    out = {}
    for name, spec in randomize.items():
        if name not in PHYSICAL_PARAMS:
            V.invalid(f"randomize key {name!r}", spec, "a key among " + ", ".join(PHYSICAL_PARAMS))
        if isinstance(spec, list):
            if not spec:
                V.invalid(f"randomize[{name!r}]", spec, "a non-empty list of values")
            values = list(spec)
        else:
            try:
                lo, hi = spec
            except (TypeError, ValueError):
                V.invalid(f"randomize[{name!r}]", spec, "a (low, high) tuple or a list of values")
            if name == "n_particles" and not all(isinstance(v, (int, np.integer))
                                                 and not isinstance(v, bool) for v in (lo, hi)):
                V.invalid(f"randomize[{name!r}]", spec, "a (low, high) tuple of integers")
            if isinstance(lo, bool) or isinstance(hi, bool) or not lo <= hi:
                V.invalid(f"randomize[{name!r}]", spec, "a (low, high) tuple with low <= high")
            values = [lo, hi]
            spec = (lo, hi)
        for v in values:
            try:
                nominal.replace(**{name: v})
            except ValueError as exc:
                raise ValueError(f"randomize[{name!r}] = {spec!r} is invalid: {exc}") from None
        out[name] = spec
    return out



# ------------------------------------------------------------ plant
def resolve_scale(scale, scene: Scene) -> ScaleConfig | None:
    """The env's scale config: ``None`` = a default :class:`ScaleConfig` under an open right
    end (with gravity) and no scale otherwise; ``False`` = no scale; a ``ScaleConfig`` or a
    dict of its fields = that scale (needs ``right_end = "open"`` and gravity > 0)."""
    if scale is None:
        return ScaleConfig() if scene.right_end == "open" and scene.gravity > 0 else None
    if scale is False:
        return None
    if isinstance(scale, dict):
        scale = ScaleConfig(**scale)
    if not isinstance(scale, ScaleConfig):
        V.invalid("scale", scale, "None, False, a vibrogym.plant.ScaleConfig or a dict of "
                  "its fields")
    if scene.right_end != "open" or not scene.gravity > 0:
        V.invalid("scale", scale, f"None or False for scene '{scene.name}' (right_end = "
                  f"{scene.right_end!r}, gravity = {scene.gravity:g} m/s^2): a discharge scale "
                  "needs right_end = 'open' and gravity > 0")
    return scale


def make_plant(scale_config: ScaleConfig | None, sim: Simulation,
               rng: np.random.Generator) -> tuple[DischargeScale | None, MassLedger]:
    """An episode's scale (or None) and mass ledger, starting at ``sim.time``.  The scale's
    noise Generator is spawned from ``rng`` (``Generator.spawn``: the env's own stream of
    draws is not consumed, so adding a scale changes no other random draw)."""
    ledger = MassLedger(sim, n_hopper=sim.hopper_level)    # the reservoir is in the plant
    if scale_config is None:
        return None, ledger
    return DischargeScale(scale_config, rng.spawn(1)[0], sim.scene.gravity, sim.time), ledger


def advance_plant(scale: DischargeScale | None, sim: Simulation, t_from: float) -> None:
    """Feed the scale the discharges after ``t_from`` (s) and advance it to ``sim.time``."""
    if scale is not None:
        scale.take_discharges(sim, t_from)


def plant_info(ledger: MassLedger, sim: Simulation, scale: DischargeScale | None,
               n_hopper: int | None = None) -> dict:
    """The plant's info keys: ``mass_balance`` (kg), ``mass_balance_counts`` (particles),
    ``hopper_level`` (particles in the reservoir) and, with a scale, ``scale_reading``
    (kg).  ``n_hopper``: the reservoir's count (None = ``sim.hopper_level``)."""
    n_hopper = sim.hopper_level if n_hopper is None else n_hopper
    counts = ledger.counts(sim, scale, n_hopper)
    out = {"mass_balance": counts.masses(ledger.particle_mass),
           "mass_balance_counts": counts.as_dict(), "hopper_level": int(n_hopper)}
    if scale is not None:
        out["scale_reading"] = scale.reading
    return out
