"""The surge task (``VibroSurge-v0``): a steady output rate from an irregular supply.

This module owns everything of task ``"surge"`` (T4 of ``research/control_tasks.md``) that
the generic env shell does not: its options (:class:`SurgeConfig`, the difficulty table
:data:`DIFFICULTY`), the per-episode task state (:class:`SurgeTask`: the episode's supply
rate and dump schedule, the dumps into the finite hopper with their spill, the true output
rate over the last ``flow_window`` s from the kernel's discharge events, starvation) and its
reward.  It plugs into the shell through the hooks of :mod:`vibrogym.env.plugins`.

**Plant.**  ``envs/surge.toml``: the feeder's hopper, gate and particles on a 0.1 m trough
with an open end over the discharge scale; the hopper holds ``hopper_capacity`` = 80
particles.  At reset the hopper is trimmed to ``initial_level`` of its capacity (the rest
go outside the plant, where the dumps take their particles from; a dump of particles
discharged earlier is new material for the mass balance: ``MassLedger.refill``).

**Supply.**  The upstream process's rate is not known to the controller and changes: a
supply-rate factor c, log-uniform in [1/r, r] (r = ``supply_ratio``), is drawn at reset
and drawn anew after every U(``supply_period``) s; dumps of U{``dump_size``} particles
come every U(``dump_interval``) / c s (c at the previous dump; the first dump after a
fraction U(0, 1) of one such interval).  The nominal mean inflow is
Q_nom = mean dump size * m / mean interval (50 g/s at the defaults, m = 6.06 g at
p = 0.81) and the supply's mean rate now is Q_in(t) = c(t) Q_nom.  A dump lands at the first control-interval boundary
at or after its time (``before_step``); what the hopper cannot take is **spilt**
(``dump_into_hopper(..., overflow="spill")``).  Should fewer particles be outside the plant
than a dump needs (not seen with the shipped scene: its 130 particles leave 50 for the
trough's bed of about 30), the rest is delivered later (``info["supply_backlog"]``).

**Reward** (per control interval of length dt; weights state the terms' exchange rate):

    r = -w_q ((Q_1s - Q_in(t)) / Q_nom)^2 - w_s M_spill / (Q_nom dt) - w_z z
        - effort_weight E - action_change_weight C

Q_1s is the mass discharged over the last ``flow_window`` = 1 s / 1 s (before a whole
window, over the time elapsed).  M_spill (kg) is the mass spilt in the interval, in units
of one interval's nominal output: spilling what the plant should deliver in one interval
costs w_s = 1, as much as delivering nothing for one interval costs through the first term.
z = 1 when the interval **starved** (the hopper is empty and Q_1s < ``starve_fraction`` *
Q_nom), else 0; with w_z = 1 a starved interval costs 2 in all.  E and C: the env's effort
and action-change terms (weights 0.1 and 0).  Mass balance fixes the mean output at Q_in
less the spill, so full drive does not win: it empties the hopper into starvation; a
constant drive cannot follow the supply's rate changes, so its level drifts into spill or
starvation.

Sensor observation (the default): the env's sensor suite, with the hopper-level sensor's
noise, delay and dropout of the difficulty (:meth:`SurgeConfig.sensor_suite`), and the
task's one entry ``supply_rate``: the **upstream rate signal** (what a weigher on the
belt that feeds the dumps reports), c_meas - 1 with c_meas the supply-rate factor c(t) read
through a :class:`vibrogym.plant.sensors.Sensor` with the difficulty's ``supply_noise``
(std, in units of Q_nom), ``supply_delay`` (s) and ``supply_dropout`` (the last reading is
held).  It was added because the gates showed the oracle's room (it knows c(t)) to be out
of reach of the level alone (docs/tasks.md, "Why an upstream rate signal").  Privileged: entries 1-2 are ``hopper_level`` (/ capacity) and
``mass_flow`` (Q_1s / Q_nom).  SI units (kg, s), counts in particles.
"""
from __future__ import annotations


import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from .. import validation as V
from .plugins import level_scale, options_from_spec
from ..plant import MassLedger, ScaleConfig
from ..plant.hopper import reservoir_state, restore_reservoir
from ..plant.sensors import Sensor, SensorConfig, SensorSuite
from .task import effort

__all__ = ["SurgeConfig", "SurgeTask", "DIFFICULTY"]

# difficulty -> dump sizes (particles, inclusive), dump intervals (s), supply-rate ratio r
# (factor log-uniform in [1/r, r], redrawn every U(supply_period) s), hopper-level sensor
# (noise in particles, delay s, dropout), scale lag (s) and noise (kg).  Every level has the
# same mean dump (25 particles) and mean interval (3 s): Q_nom = 50 g/s at p = 0.81.  The
# upstream rate signal (supply_rate entry): noise std (units of Q_nom), delay (s), dropout.
DIFFICULTY = {
    "easy":   dict(dump_size=(20, 30), dump_interval=(2.5, 3.5), supply_ratio=1.25,
                   level_noise=1.0, level_delay=0.0, level_dropout=0.0,
                   scale_tau=0.05, scale_noise=0.2e-3,
                   supply_noise=0.05, supply_delay=0.5, supply_dropout=0.0),
    "medium": dict(dump_size=(10, 40), dump_interval=(2.0, 4.0), supply_ratio=2.5,
                   level_noise=3.0, level_delay=0.2, level_dropout=0.0,
                   scale_tau=0.2, scale_noise=0.5e-3,
                   supply_noise=0.1, supply_delay=1.0, supply_dropout=0.0),
    "hard":   dict(dump_size=(0, 50), dump_interval=(1.0, 5.0), supply_ratio=3.0,
                   level_noise=5.0, level_delay=0.5, level_dropout=0.05,
                   scale_tau=0.2, scale_noise=1.0e-3,
                   supply_noise=0.2, supply_delay=2.0, supply_dropout=0.05),
}
_TABLE_FIELDS = tuple(DIFFICULTY["medium"])


@dataclass(frozen=True)
class SurgeConfig:
    """Options of the surge task (env kwarg ``task_options``: a dict of these fields).

    Fields left None take the difficulty's entry of :data:`DIFFICULTY`.
    """
    difficulty: str = "medium"
    dump_size: tuple | None = None        # (low, high) particles per dump, inclusive
    dump_interval: tuple | None = None    # (low, high) s between dumps at the nominal rate
    supply_ratio: float | None = None     # supply-rate factor log-uniform in [1/r, r]
    supply_period: tuple = (8.0, 12.0)    # s, the factor is redrawn after U(period)
    level_noise: float | None = None      # particles, hopper-level sensor noise (std)
    level_delay: float | None = None      # s, hopper-level sensor delay
    level_dropout: float | None = None    # probability of a lost level reading
    scale_tau: float | None = None        # s, scale lag
    scale_noise: float | None = None      # kg, scale noise (std)
    supply_noise: float | None = None     # upstream rate signal: noise std (units of Q_nom)
    supply_delay: float | None = None     # s, upstream rate signal delay
    supply_dropout: float | None = None   # probability of a lost upstream rate reading
    initial_level: float = 0.5            # hopper content at reset / capacity
    flow_window: float = 1.0              # s, Q_1s = mass discharged over the last window / window
    starve_fraction: float = 0.25         # starved: hopper empty and Q_1s < this * Q_nom
    smooth_weight: float = 1.0            # w_q
    spill_weight: float = 1.0             # w_s
    starve_weight: float = 1.0            # w_z
    horizon: float = 30.0                 # s, dump schedule drawn ahead (extended beyond as needed)

    # plugin attributes (vibrogym.env.plugins)
    DIFFICULTY_TABLE = DIFFICULTY         # the levels' disturbances and sensing
    DEFAULT_SCENE = "surge"
    DEFAULT_OBS_MODE = "sensors"
    RESET_OPTIONS = ("disturbances",)
    PRIVILEGED_NAMES = ("hopper_level", "mass_flow")
    SENSOR_NAMES = ("supply_rate",)

    def __post_init__(self):
        s = object.__setattr__
        levels = type(self).DIFFICULTY_TABLE      # a later version may ship its own table
        V.choice("task_options['difficulty']", self.difficulty, tuple(levels))
        table = levels[self.difficulty]
        for name in _TABLE_FIELDS:
            if getattr(self, name) is None:
                s(self, name, table[name])
        try:
            lo, hi = self.dump_size
            ok = all(isinstance(v, (int, np.integer)) and not isinstance(v, bool)
                     for v in (lo, hi)) and 0 <= lo <= hi and hi >= 1
        except (TypeError, ValueError):
            ok = False
        if not ok:
            V.invalid("task_options['dump_size']", self.dump_size,
                      "(low, high) integers of particles with 0 <= low <= high, high >= 1")
        s(self, "dump_size", (int(lo), int(hi)))
        try:
            lo, hi = (float(v) for v in self.dump_interval)
        except (TypeError, ValueError):
            lo = hi = math.nan
        if not (0 < lo <= hi < math.inf):
            V.invalid("task_options['dump_interval']", self.dump_interval,
                      "(low, high) in s with 0 < low <= high")
        s(self, "dump_interval", (lo, hi))
        s(self, "supply_ratio", V.number("task_options['supply_ratio']", self.supply_ratio,
                                         "a finite number >= 1", lambda v: v >= 1))
        try:
            lo, hi = (float(v) for v in self.supply_period)
        except (TypeError, ValueError):
            lo = hi = math.nan
        if not (0 < lo <= hi < math.inf):
            V.invalid("task_options['supply_period']", self.supply_period,
                      "(low, high) in s with 0 < low <= high")
        s(self, "supply_period", (lo, hi))
        for name in ("level_noise", "level_delay", "scale_tau", "scale_noise",
                     "supply_noise", "supply_delay"):
            s(self, name, V.number(f"task_options[{name!r}]", getattr(self, name),
                                   "a finite number >= 0", lambda v: v >= 0))
        for name in ("level_dropout", "supply_dropout"):
            s(self, name, V.number(f"task_options[{name!r}]", getattr(self, name),
                                   "a finite number in [0, 1)", lambda v: 0 <= v < 1))
        for name in ("initial_level", "starve_fraction"):
            s(self, name, V.number(f"task_options[{name!r}]", getattr(self, name),
                                   "a finite number in [0, 1]", lambda v: 0 <= v <= 1))
        for name in ("flow_window", "horizon"):
            s(self, name, V.number(f"task_options[{name!r}]", getattr(self, name),
                                   "a finite number > 0 (s)", lambda v: v > 0))
        for name in ("smooth_weight", "spill_weight", "starve_weight"):
            s(self, name, V.number(f"task_options[{name!r}]", getattr(self, name),
                                   "a finite number >= 0", lambda v: v >= 0))

    @classmethod
    def from_spec(cls, spec, difficulty=None) -> "SurgeConfig":
        return options_from_spec(cls, 'task_options', spec, difficulty)

    @property
    def mean_dump(self) -> float:
        """Mean dump size (particles)."""
        return 0.5 * (self.dump_size[0] + self.dump_size[1])

    @property
    def mean_interval(self) -> float:
        """Mean time between dumps at the nominal rate (s)."""
        return 0.5 * (self.dump_interval[0] + self.dump_interval[1])

    def nominal_rate(self, particle_mass: float) -> float:
        """Q_nom (kg/s): the mean inflow at supply-rate factor 1."""
        return self.mean_dump * particle_mass / self.mean_interval

    def scale_config(self, scale=None):
        """The env's ``scale`` argument: None -> the level's scale (``scale_tau``,
        ``scale_noise``); a dict -> that scale with those fields changed; else as given."""
        level = ScaleConfig(time_constant=self.scale_tau, noise_std=self.scale_noise)
        return level_scale(level, scale)

    def sensor_suite(self, sensors=None) -> SensorSuite:
        """The env's ``sensors`` argument at this difficulty: the level's hopper-level sensor
        (``level_noise``, ``level_delay``, ``level_dropout``) unless ``sensors`` sets
        ``hopper_level`` itself (a dict without that key gets it added; a SensorSuite is
        used as given)."""
        if isinstance(sensors, SensorSuite):
            return sensors
        level = SensorConfig(noise_std=self.level_noise, delay=self.level_delay,
                             dropout=self.level_dropout)
        if sensors is None:
            sensors = {"hopper_level": level}
        elif isinstance(sensors, dict) and "hopper_level" not in sensors:
            sensors = dict(sensors, hopper_level=level)
        return SensorSuite.from_spec(sensors)

    def check_scene(self, scene) -> None:
        """Dumps need a hopper; the output is what leaves over an open right end."""
        if not scene.has_hopper or scene.right_end != "open":
            V.invalid("scene", scene.name, "a scene with left_end = 'hopper' and right_end = "
                      "'open' for task='surge' (e.g. scene='surge')")

    def plant_params(self, split, rng) -> dict:
        """No task-specific plant parameters beyond the shared split (plant_split.py)."""
        return {}


class SurgeTask:
    """One episode of the surge task (see the module docstring for the hooks).

    Reset option ``disturbances=False``: no dumps (the hopper only drains).
    """

    def __init__(self, cfg, so: SurgeConfig, rng: np.random.Generator, options: dict):
        self.cfg, self.so = cfg, so
        self.rng = rng
        self.dt = cfg.control_interval
        self.k = 0
        n_window = max(1, int(round(so.flow_window / self.dt)))
        self._window = deque(maxlen=n_window)
        self.dumps_on = bool(options.get("disturbances", True))
        # the supply's rate: factor c_j from rate_times[j] on (its own stream of draws)
        self._rate_rng = rng.spawn(1)[0]
        # the upstream rate signal: its own stream (spawned after the rate's, so the supply
        # and the dumps are those of a task without it)
        self._supply_sensor = Sensor(SensorConfig(noise_std=so.supply_noise,
                                                  delay=so.supply_delay,
                                                  dropout=so.supply_dropout),
                                     self.dt, rng.spawn(1)[0])
        self.supply_reading = 1.0             # c_meas, units of Q_nom
        self.rate_times: list[float] = [0.0]
        self.rate_factors: list[float] = [self._factor()]
        self.dump_times: list[float] = []     # s, the schedule drawn so far
        self.dump_sizes: list[int] = []       # particles
        self._t_next = float(rng.uniform(0.0, 1.0)) * self._interval(0.0)
        self._extend(so.horizon)
        self._next = 0                        # index of the next dump to land
        self.value = None                     # no setpoint
        self.mass_flow = 0.0
        self.backlog = 0
        self.dumped = self.spilled = 0
        self.starved = False
        self.totals = {"dumped": 0, "spilled": 0, "starved_steps": 0}

    def _factor(self) -> float:
        r = self.so.supply_ratio
        return float(math.exp(self._rate_rng.uniform(-math.log(r), math.log(r))))

    def supply_factor(self, t: float) -> float:
        """The supply-rate factor c at time ``t`` (s; the schedule is drawn as far as needed)."""
        while self.rate_times[-1] <= t:
            self.rate_times.append(self.rate_times[-1]
                                   + float(self._rate_rng.uniform(*self.so.supply_period)))
            self.rate_factors.append(self._factor())
        j = int(np.searchsorted(self.rate_times, t, side="right")) - 1
        return self.rate_factors[j]

    def supply_rate(self, t: float) -> float:
        """Q_in(t) = c(t) Q_nom (kg/s): the supply's mean rate at time ``t`` (after ``start``)."""
        return self.supply_factor(t) * self.q_nom

    def _interval(self, t: float) -> float:
        return float(self.rng.uniform(*self.so.dump_interval)) / self.supply_factor(t)

    def _extend(self, until: float) -> None:
        """Draw the schedule up to time ``until`` (s); the same draws however far ahead."""
        lo, hi = self.so.dump_size
        while self._t_next <= until:
            self.dump_times.append(self._t_next)
            self.dump_sizes.append(int(self.rng.integers(lo, hi + 1)))
            self._t_next += self._interval(self._t_next)

    def schedule(self, until: float) -> list[tuple[float, int]]:
        """The dumps (time s, size particles) up to ``until`` s: the oracle's knowledge."""
        if not self.dumps_on:
            return []
        self._extend(until)
        return [(t, n) for t, n in zip(self.dump_times, self.dump_sizes) if t <= until]

    # ---------------------------------------------------------------- hooks
    def start(self, env) -> None:
        """Trim the hopper to ``initial_level`` (the rest goes outside the plant) and restart
        the mass balance from that state."""
        sim = env.sim
        self.particle_mass = sim.scene.particle_mass
        self.capacity = sim.scene.reservoir_capacity
        self.q_nom = self.so.nominal_rate(self.particle_mass)
        self.q_in = self.supply_rate(0.0)
        self.supply_reading = self._supply_sensor.reset(self.supply_factor(0.0))
        keep = int(round(self.so.initial_level * self.capacity))
        self._level = 0
        rows, angles = reservoir_state(sim.world)
        if rows.size > keep:
            sim.place(sim.positions, sim.angles, sim.velocities, sim.angular_velocities,
                      active=sim.active)          # empties the reservoir
            restore_reservoir(sim.world, sim.scene, rows[:keep], angles[:keep])
            env.ledger = MassLedger(sim, n_hopper=sim.hopper_level)
        self._level = sim.hopper_level            # the true level (privileged observation)

    def before_step(self, env) -> None:
        """Land the dumps due at this interval's start (spilling what does not fit)."""
        self.dumped = self.spilled = 0
        if not self.dumps_on:
            return
        t = self.k * self.dt
        self._extend(t + self.dt)
        want = self.backlog
        while self._next < len(self.dump_times) and \
                self.dump_times[self._next] <= t + 1e-9 * self.dt:
            want += self.dump_sizes[self._next]
            self._next += 1
        if want == 0:
            return
        sim = env.sim
        free = max(self.capacity - sim.hopper_level, 0)
        accept = min(want, free)
        take = min(accept, sim.n_outside)
        self.spilled = want - accept
        self.backlog = accept - take
        if take:
            env.dump_into_hopper(take)
        self.dumped = take
        self.totals["dumped"] += take
        self.totals["spilled"] += self.spilled

    def reward(self, env, throughput, setpoint, cmd, span) -> tuple[float, dict]:
        """The reward of the module docstring and its terms."""
        so = self.so
        self.q_in = self.supply_rate(self.k * self.dt)      # the rate of this interval
        self._window.append(throughput * span)
        self.mass_flow = sum(self._window) / (len(self._window) * span)
        q_unit = self.q_nom
        smooth = -so.smooth_weight * ((self.mass_flow - self.q_in) / q_unit) ** 2
        spill_mass = self.spilled * self.particle_mass
        spill = -so.spill_weight * spill_mass / (q_unit * self.dt)
        self._level = env.sim.hopper_level
        self.starved = (self._level == 0
                        and self.mass_flow < so.starve_fraction * q_unit)
        self.totals["starved_steps"] += int(self.starved)
        starve = -so.starve_weight * float(self.starved)
        eff = -self.cfg.effort_weight * effort(cmd.amplitude, cmd.frequency, self.cfg)
        change = -self.cfg.action_change_weight * cmd.action_change
        terms = {"reward_smooth": smooth, "reward_spill": spill, "reward_starvation": starve,
                 "reward_effort": eff, "reward_action_change": change,
                 "mass_flow": self.mass_flow, "dumped": self.dumped, "spilled": self.spilled,
                 "spill_mass": spill_mass, "starved": self.starved,
                 "supply_backlog": self.backlog}
        return smooth + spill + starve + eff + change, terms

    def advance(self) -> None:
        """Next interval; the upstream rate signal reads the supply-rate factor of its start."""
        self.k += 1
        self.supply_reading, _valid = self._supply_sensor.read(self.supply_factor(self.k * self.dt))

    def scaled_value(self, cfg) -> float:
        return 0.0

    def sensor_entries(self, cfg) -> list:
        """The upstream rate signal ``supply_rate``: c_meas - 1 (0 at the nominal rate)."""
        return [self.supply_reading - 1.0]

    def privileged_entries(self) -> tuple[float, float]:
        """(hopper level / capacity, Q_1s / Q_nom): the true values."""
        return self._level / self.capacity, self.mass_flow / self.q_nom


SurgeConfig.TASK_CLASS = SurgeTask
SurgeTask.ends_when_empty = False     # an empty plant waits for the next dump

# ------------------------------------------------------------------ metrics
# the task's benchmark entries, registered by vibrogym.benchmark (see its end)
ENV_ID = "VibroSurge-v0"
METRIC_RECORD = ("mass_flow", "spill_mass", "starved", "time")
# SurgeLevelP and random_policy(seed=0), medium / test_interp, 50 episodes each (seeds
# 10000-10049, benchmarks/surge_gates.py --episodes 50; docs/tasks.md): (J_ref, J_random);
# sd over the episodes 76.4 and 66.0 (the 4-episode values of 2026-12-16 were -75.48, -216.86)
REFERENCE = (-122.33, -218.77)


def episode_metrics(episode) -> dict:
    """Physical metrics of one ``VibroSurge-v0`` episode (:func:`vibrogym.benchmark.evaluate`):
    ``output_rate_std`` (kg/s; the standard deviation of the 1 s output rate Q_1s over the
    intervals after the first second), ``spill_kg`` (mass spilt), ``starvation_s`` (starved
    time, s) and the drive use of :func:`vibrogym.benchmark.drive_metrics`."""
    from ..benchmark import drive_metrics         # benchmark imports this module at its end
    info = episode.info
    t = np.asarray(info["time"], dtype=float)
    q = np.asarray(info["mass_flow"], dtype=float)
    late = q[t > 1.0 + 1e-9] if np.any(t > 1.0 + 1e-9) else q
    dt = float(t[-1] / t.size) if t.size else 0.0
    return {"output_rate_std": float(np.std(late)),
            "spill_kg": float(np.sum(info["spill_mass"])),
            "starvation_s": float(np.sum(np.asarray(info["starved"], dtype=float)) * dt),
            **drive_metrics(episode)}
