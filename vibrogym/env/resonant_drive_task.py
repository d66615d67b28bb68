"""The resonant-drive task (``VibroResonantDrive-v0``): conveying-velocity control of a bed
on an electromagnetically driven resonant tray.

This module owns everything of task ``"resonant_drive"`` (T3 of
``research/control_tasks.md``) that the generic env shell does not: its options
(:class:`ResonantDriveConfig`, the difficulty table :data:`DIFFICULTY`, the plant lists
:data:`PLANTS`), the per-episode task state (:class:`ResonantDriveTask`: the velocity
setpoint schedule, the stiffness drift and the mains sag, striking) and its reward, and
the task's benchmark metrics (registered when :mod:`vibrogym.benchmark` is imported).

**Plant.**  The periodic bed on the resonant tray (``envs/resonant.toml``, drive model of
``docs/plant.md`` "Resonant drive").  The action is the converter's real inputs: duty
u in [0, 1] and frequency f in [80, 120] Hz (env kwarg ``frequency_range``).  The env's
stroke limiter is *off* (no ``max_stroke`` / ``max_acceleration``): the tray may run into
its stops, which is what makes the amplitude a control problem here.  **Striking:** when
the tray's peak stroke over the last whole drive period (``Simulation.tray_peak``) exceeds
``a_max`` (0.3 mm) at the end of an interval, the episode terminates with a penalty of
``strike_penalty`` per interval left in the horizon (so hitting the stops early never pays).

**Disturbances** (per episode, own rng stream):

* bed load between episodes: the material's ``density`` from :data:`PLANTS` (a list per
  plant split; the 40-disk bed of 0.30 kg at the paper's 1190 kg/m^3), not the particle
  count: the native vector env batches worlds of one particle count, so a count drawn per
  episode would break ``make_vec`` with a plant split; the pile is settled at the nominal
  density and relaxes under the drawn one in the first steps (as for friction);
* spring stiffness drift (warm-up of the springs): the empty tray's natural frequency moves
  linearly from f_n to f_n (1 + d) over ``horizon``, |d| = ``drift`` U(0.5, 1), d < 0
  (``drift_direction="down"``, the default: warming springs soften) or of either sign
  (``"either"``, the build before 2026-12-17) or > 0 (``"up"``): ``prm[K_TRAY_K]`` =
  k (1 + d t / horizon)^2 written in place each interval (the damper c stays);
* mains sag: the force gain F0 times a factor g, drawn U(1 - ``sag``, 1 + ``sag``) at
  reset and again at ``sag_events`` random times (``prm[K_TRAY_F0]`` in place);
* load change within the episode: a load of ``load_step`` x the bed's mass riding on the
  tray (material built up on it, or a batch that moves with it) is on or off at reset
  (probability 1/2 each) and toggled at ``load_events`` random times: the tray mass
  ``prm[K_TRAY_M]`` steps by it in place (its kinetic energy change booked in the energy
  ledger), so the resonance steps (medium: 0.5 x 0.30 kg on the 1.5 kg tray moves f_n
  by about -5 %, one Q = 20 bandwidth) and the drive feels it at once.

Tray quality factor Q and natural frequency f_n per plant split (:data:`PLANTS`, lists).
The bed itself keeps its particles within an episode (a periodic bed cannot gain or lose
particles without breaking the mass balance): its load changes between episodes
(``density``) and the tray's within (the riding load above).

**Reward** per interval: -|V - V*| / ``tracking_scale`` - ``power_weight`` P_el / P_ref,
with V the interval's true conveying velocity (``info["conveying_velocity"]``), V* the
setpoint (a new one every U(``step_every``) s, uniform within one of ``setpoint_strata`` bands
of ``velocity_range`` taken in a random order: :meth:`ResonantDriveTask._stratify`), P_el the drive's
electrical power: the measured mechanical power (``Simulation.drive_power``, >= 0) plus
the coil's copper loss ``coil_loss`` P_ref (g u)^2 (assumed: a coil current proportional to
the force; at full duty the copper loss equals the empty tray's full power P_ref), P_ref
= F0^2 / (2 c) of the nominal tray (``plant.sensors.power_scale``).  The copper loss is
what makes off-resonance operation (more duty for the same stroke) cost power.

**Sensing** (``obs_mode="sensors"``, the default): the env's sensor suite with the
difficulty's noise and dropout on the tray phase and drive power
(:meth:`ResonantDriveConfig.sensor_suite`), plus the task's entries ``camera_velocity``
(a camera's conveying velocity: the bed's V over the last interval, eq. 15, through an
instrument with the difficulty's ``velocity_delay``, ``velocity_noise`` and ``dropout``;
/ ``velocity_scale``), its validity flag ``camera_velocity_valid`` and ``setpoint``
(/ ``velocity_scale``).  The suite's own ``surface_velocity`` is the top layer's
*instantaneous* velocity relative to the tray: sampled at an arbitrary phase of the
vibration, it carries the tray's velocity oscillation (about 0.1 m/s at a 0.2 mm stroke),
larger than the conveying velocity, so it is no usable velocity measurement here (measured:
-0.02 m/s read against a true 0.08 m/s).  SI units (m, s, Hz, W, kg).
"""
from __future__ import annotations


import math
from dataclasses import dataclass

import numpy as np

from .. import validation as V
from .plugins import options_from_spec
from ..dem import layout as L
from ..plant.sensors import Sensor, SensorConfig, SensorSuite, power_scale

__all__ = ["ResonantDriveConfig", "ResonantDriveTask", "DIFFICULTY", "PLANTS", "VELOCITY_RANGE"]

# the nominal 40-disk bed at the loaded resonance (about 100 Hz at strokes over 0.1 mm)
# conveys 0.04 m/s at a = 0.10 mm and 0.12 m/s at 0.27 mm (docs/tasks.md): the range
# leaves headroom under the 0.3 mm striking limit; it was (0.02, 0.08) first, where a
# constant drive scored 96 (docs/tasks.md, Gates)
VELOCITY_RANGE = (0.01, 0.10)        # m/s

# difficulty -> camera velocity delay (s) and noise (m/s), tray phase noise (rad), drive
# power noise (W), dropout of those three, stiffness drift (relative f_n change over the
# horizon), mains sag (relative force gain), sag events per episode.  Medium's camera
# (0.2 s, 8 mm/s = 10 % of the top setpoint) is the gate's choice: with the research note's
# 0.1 s / 5 mm/s the oracle scored 112 < 120 (docs/tasks.md)
DIFFICULTY = {
    "easy":   dict(velocity_delay=0.05, velocity_noise=2e-3, phase_noise=0.01,
                   power_noise=0.01, dropout=0.0, drift=0.0, sag=0.0, sag_events=0,
                   load_step=0.0, load_events=0),
    "medium": dict(velocity_delay=0.2, velocity_noise=8e-3, phase_noise=0.03,
                   power_noise=0.02, dropout=0.0, drift=0.15, sag=0.1, sag_events=1,
                   load_step=0.5, load_events=1),
    "hard":   dict(velocity_delay=0.25, velocity_noise=12e-3, phase_noise=0.05,
                   power_noise=0.05, dropout=0.02, drift=0.20, sag=0.1, sag_events=2,
                   load_step=1.0, load_events=2),
}

# plant split -> the task's scene fields (lists: every combination's piles are cached);
# the shared shape / friction / incline draws are vibrogym.env.plant_split's
# (density in kg/m^3: the bed load, 0.8 / 1.0 / 1.2 times the paper's 1190 for train)
PLANTS = {
    "train": {"density": [952.0, 1190.0, 1428.0], "tray_quality_factor": [15.0, 20.0, 30.0],
              "tray_natural_frequency": [96.0, 100.0, 104.0]},
    "test_interp": {"density": [1071.0, 1309.0], "tray_quality_factor": [25.0],
                    "tray_natural_frequency": [98.0, 102.0]},
    "test_extrap": {"density": [774.0, 1606.0], "tray_quality_factor": [12.0, 40.0],
                    "tray_natural_frequency": [92.0, 108.0]},
}


@dataclass(frozen=True)
class ResonantDriveConfig:
    """Options of the resonant-drive task (env kwarg ``task_options``: a dict of these
    fields).  The difficulty's entries of :data:`DIFFICULTY` are the defaults of the fields
    left None here."""
    difficulty: str = "medium"
    velocity_range: tuple = VELOCITY_RANGE   # m/s, setpoints of the schedules
    tracking_scale: float = 0.02         # m/s, V_s: a velocity error giving reward -1
    power_weight: float = 0.5            # lambda_P
    coil_loss: float = 1.0               # copper loss at full duty / P_ref
    a_max: float = 0.3e-3                # m, peak stroke at which the tray strikes
    strike_penalty: float = 3.0          # reward per interval left in the horizon on striking
    step_every: tuple = (2.5, 5.0)       # s, time between setpoint steps ("random" schedule)
    setpoint_strata: int = 3             # "random" schedule: setpoints cycle through this many
                                         # equal bands of velocity_range (1: plain uniform)
    horizon: float = 10.0                # s, the episode (drift span; events in [0.15, 0.9] of it)
    velocity_delay: float | None = None  # s, surface-velocity sensor delay
    velocity_noise: float | None = None  # m/s, its noise (sd)
    phase_noise: float | None = None     # rad, tray phase sensor noise
    power_noise: float | None = None     # W, drive power sensor noise
    dropout: float | None = None         # dropout of those three sensors
    drift: float | None = None           # largest relative change of f_n over the horizon
    drift_direction: str = "down"        # "down" (warm-up softens the springs) | "up" | "either"
    sag: float | None = None             # largest relative change of the force gain
    sag_events: int | None = None        # mid-episode mains sag changes
    load_step: float | None = None       # load riding on the tray, x the bed's mass (kg/kg)
    load_events: int | None = None       # mid-episode load changes (on <-> off)

    # plugin attributes (vibrogym.env.plugins)
    DEFAULT_SCENE = "resonant"
    DEFAULT_OBS_MODE = "sensors"
    RESET_OPTIONS = ("disturbances",)
    PRIVILEGED_NAMES = ("setpoint", "setpoint_error")
    SENSOR_NAMES = ("camera_velocity", "camera_velocity_valid", "setpoint")

    def __post_init__(self):
        s = object.__setattr__
        V.choice("task_options['difficulty']", self.difficulty, tuple(DIFFICULTY))
        s(self, "velocity_range", V.number_pair(
            "task_options['velocity_range']", self.velocity_range,
            "(low, high) in m/s with 0 < low < high", lambda lo, hi: lo > 0))
        try:
            lo, hi = (float(v) for v in self.step_every)
        except (TypeError, ValueError):
            lo = hi = math.nan
        if not (0 < lo <= hi < math.inf):
            V.invalid("task_options['step_every']", self.step_every,
                      "(low, high) in s with 0 < low <= high")
        s(self, "step_every", (lo, hi))
        for name in ("tracking_scale", "a_max", "horizon"):
            s(self, name, V.number(f"task_options[{name!r}]", getattr(self, name),
                                   "a finite number > 0", lambda v: v > 0))
        for name in ("power_weight", "coil_loss", "strike_penalty"):
            s(self, name, V.number(f"task_options[{name!r}]", getattr(self, name),
                                   "a finite number >= 0", lambda v: v >= 0))
        table = DIFFICULTY[self.difficulty]
        s(self, "setpoint_strata", V.integer("task_options['setpoint_strata']",
                                             self.setpoint_strata, "an integer >= 1",
                                             lambda v: v >= 1))
        for name in ("sag_events", "load_events"):
            value = table[name] if getattr(self, name) is None else getattr(self, name)
            s(self, name, V.integer(f"task_options[{name!r}]", value, "an integer >= 0",
                                    lambda v: v >= 0))
        value = table["load_step"] if self.load_step is None else self.load_step
        s(self, "load_step", V.number("task_options['load_step']", value,
                                      "a finite number >= 0 (x the bed mass)", lambda v: v >= 0))
        V.choice("task_options['drift_direction']", self.drift_direction,
                 ("down", "up", "either"))
        for name in ("velocity_delay", "velocity_noise", "phase_noise", "power_noise"):
            value = table[name] if getattr(self, name) is None else getattr(self, name)
            s(self, name, V.number(f"task_options[{name!r}]", value, "a finite number >= 0",
                                   lambda v: v >= 0))
        for name, allowed, ok in (("dropout", "a finite number in [0, 1)", lambda v: 0 <= v < 1),
                                  ("drift", "a finite number in [0, 0.5]", lambda v: 0 <= v <= 0.5),
                                  ("sag", "a finite number in [0, 0.5]", lambda v: 0 <= v <= 0.5)):
            value = table[name] if getattr(self, name) is None else getattr(self, name)
            s(self, name, V.number(f"task_options[{name!r}]", value, allowed, ok))

    @classmethod
    def from_spec(cls, spec, difficulty=None) -> "ResonantDriveConfig":
        return options_from_spec(cls, 'task_options', spec, difficulty)

    def scale_config(self, scale=None):
        """No discharge scale in the periodic bed: the env's ``scale`` argument as given."""
        return scale

    def sensor_suite(self, sensors=None) -> SensorSuite:
        """The env's ``sensors`` argument at this difficulty: None -> the default suite with
        the level's tray-phase and drive-power instruments; a dict -> that
        suite with its entries changed (a sensor's dict merged into the level's); a
        SensorSuite as given."""
        if isinstance(sensors, SensorSuite):
            return sensors
        level = {"tray_phase": {"noise_std": self.phase_noise, "dropout": self.dropout},
                 "drive_power": {"noise_std": self.power_noise, "dropout": self.dropout}}
        if sensors is None:
            return SensorSuite.from_spec(level)
        if not isinstance(sensors, dict):
            return SensorSuite.from_spec(sensors)        # raises the suite's ValueError
        spec = dict(level)
        for key, value in sensors.items():
            spec[key] = ({**level[key], **value} if key in level and isinstance(value, dict)
                         else value)
        return SensorSuite.from_spec(spec)

    def check_scene(self, scene) -> None:
        """The task needs the resonant tray (drive_model = 'resonant')."""
        if not scene.is_resonant:
            V.invalid("scene", scene.name, "a scene with drive_model = 'resonant' for "
                      "task='resonant_drive' (e.g. scene='resonant')")

    def plant_params(self, split, rng) -> dict:
        """Bed load and tray Q, f_n of a plant of ``split`` (:data:`PLANTS`, fixed order)."""
        table = PLANTS[split]
        return {name: table[name][int(rng.integers(len(table[name])))]
                for name in ("density", "tray_quality_factor", "tray_natural_frequency")}

    def check_velocity(self, name, value) -> float:
        lo, hi = self.velocity_range
        return V.number(name, value, f"a finite number in velocity_range = [{lo:g}, {hi:g}] m/s",
                        lambda v: lo <= v <= hi)


class ResonantDriveTask:
    """One episode of the resonant-drive task (hooks of :mod:`vibrogym.env.plugins`).

    Schedules (reset option ``schedule``): ``"random"`` (default), ``"step"``
    (``setpoint`` then ``setpoint_step`` from ``setpoint_step_time``), ``"constant"``.
    Reset option ``disturbances=False`` switches drift and sag off for that episode.
    """

    def __init__(self, cfg, opts: ResonantDriveConfig, rng: np.random.Generator, options: dict):
        self.cfg, self.opts = cfg, opts
        dt = cfg.control_interval
        self.dt = dt
        self.k = 0
        self.n_horizon = max(1, int(round(opts.horizon / dt)))
        self.schedule = options.get("schedule", options.get("setpoint_schedule", "random"))
        V.choice("reset option schedule", self.schedule, ("constant", "step", "random"))
        lo, hi = opts.velocity_range
        first = options.get("setpoint")
        self.value = (float(rng.uniform(lo, hi)) if first is None
                      else opts.check_velocity("reset option setpoint", first))
        self._changes = {}                   # step index -> new setpoint
        if self.schedule == "step":
            after = opts.check_velocity("reset option setpoint_step",
                                        options.get("setpoint_step", 0.5 * (lo + hi)))
            t = V.number("reset option setpoint_step_time",
                         options.get("setpoint_step_time", 0.5 * opts.horizon),
                         "a finite number >= 0 (s)", lambda v: v >= 0)
            self._changes[int(round(t / dt))] = after
        elif self.schedule == "random":
            t = 0.0
            while True:
                t += float(rng.uniform(*opts.step_every))
                if t >= opts.horizon:
                    break
                self._changes[int(round(t / dt))] = float(rng.uniform(lo, hi))
        on = bool(options.get("disturbances", True))
        # drift d and the gain factors (drawn whatever the switch, so it changes no other draw)
        d = opts.drift * float(rng.uniform(0.5, 1.0)) * (1.0 if rng.random() < 0.5 else -1.0)
        if opts.drift_direction != "either":     # the sign's draw is kept: no other draw moves
            d = abs(d) if opts.drift_direction == "up" else -abs(d)
        g0 = 1.0 + opts.sag * float(rng.uniform(-1.0, 1.0))
        self.sags = {}                       # step index -> new gain factor
        span = (0.15 * opts.horizon, 0.9 * opts.horizon)
        for _ in range(opts.sag_events):
            k = int(round(rng.uniform(*span) / dt))
            self.sags[k] = 1.0 + opts.sag * float(rng.uniform(-1.0, 1.0))
        # the load on the tray: on (load_step x the bed mass) or off at reset, toggled at
        # each of the load events (drawn after the others, so they change no other draw)
        self.load_on = bool(rng.random() < 0.5) and opts.load_events > 0
        self.load_toggles = sorted({int(round(rng.uniform(*span) / dt))
                                    for _ in range(opts.load_events)})
        if self.schedule == "random" and opts.setpoint_strata > 1:
            self._stratify(rng, first is None)
        if not on:
            d, g0, self.sags = 0.0, 1.0, {}
            self.load_on, self.load_toggles = False, []
        self.drift_total = d
        self.gain_factor = g0
        self.terminated = False
        self.struck = False
        self.nominal = None
        self.camera = Sensor(SensorConfig(noise_std=opts.velocity_noise, delay=opts.velocity_delay,
                                          dropout=opts.dropout), dt, rng.spawn(1)[0])
        self.camera_reading, self.camera_valid = self.camera.reset(0.0), True

    def _stratify(self, rng, first_drawn: bool) -> None:
        """Setpoints in bands: the episode's drawn setpoints (the first unless given, then
        each change, in time order) take the bands of ``velocity_range`` cut into
        ``setpoint_strata`` equal parts in a random order repeated; each keeps its uniform
        draw's position within the range as its position within its band.  Every episode
        so visits low, middle and high setpoints (less episode-to-episode spread of the
        returns, docs/tasks.md).  One permutation draw, after the schedule's other draws."""
        lo, hi = self.opts.velocity_range
        k = self.opts.setpoint_strata
        order = rng.permutation(k)
        width = (hi - lo) / k

        def band(i, v):
            return lo + (order[i % k] + (v - lo) / (hi - lo)) * width

        i = 0
        if first_drawn:
            self.value, i = float(band(0, self.value)), 1
        for j, step in enumerate(sorted(self._changes)):
            self._changes[step] = float(band(i + j, self._changes[step]))

    # ---------------------------------------------------------------- hooks
    def start(self, env) -> None:
        prm = env.sim.world.prm
        sc = env.sim.scene
        self.nominal = {L.K_TRAY_K: float(prm[L.K_TRAY_K]), L.K_TRAY_F0: float(prm[L.K_TRAY_F0])}
        self.tray_mass = sc.tray_mass
        self.bed_mass = sc.n_particles * sc.particle_mass
        self.length = sc.trough_length
        self.p_ref = power_scale(env.scene)          # the env's nominal tray
        prm[L.K_TRAY_F0] = self.nominal[L.K_TRAY_F0] * self.gain_factor
        self.natural_frequency = sc.tray_natural_frequency
        self.velocity = 0.0
        self.electrical_power = 0.0
        self.empty_tray_mass = float(sc.tray_mass)
        self.load_mass = self.opts.load_step * self.bed_mass
        self.set_load(env, self.load_on)

    def set_load(self, env, on: bool) -> None:
        """Put the riding load on the tray (or take it off): m_t in ``prm`` in place, at the
        tray's current velocity; the change of its kinetic energy goes to the energy ledger
        as energy brought in (as a re-fed particle's does), so the guard stays balanced."""
        world = env.sim.world
        new = self.empty_tray_mass + (self.load_mass if on else 0.0)
        old = float(world.prm[L.K_TRAY_M])
        v = float(world.drive[L.DR_V])
        world.diag[L.D_E_REMOVED] -= 0.5 * (new - old) * v * v
        world.prm[L.K_TRAY_M] = new
        self.tray_mass = new
        self.load_on = on

    def before_step(self, env) -> None:
        """Drift of the springs, mains sag and load changes for this interval (in place on
        ``prm``)."""
        prm = env.sim.world.prm
        if self.k in self.load_toggles:
            self.set_load(env, not self.load_on)
        if self.k in self.sags:
            self.gain_factor = self.sags[self.k]
            prm[L.K_TRAY_F0] = self.nominal[L.K_TRAY_F0] * self.gain_factor
        if self.drift_total != 0.0:          # f_n at the middle of this interval
            r = 1.0 + self.drift_total * min(1.0, (self.k + 0.5) / self.n_horizon)
            prm[L.K_TRAY_K] = self.nominal[L.K_TRAY_K] * r * r
        self.natural_frequency = math.sqrt(prm[L.K_TRAY_K] / self.tray_mass) / (2.0 * math.pi)

    def reward(self, env, throughput, setpoint, cmd, span) -> tuple[float, dict]:
        """See the module docstring (V is the interval's true conveying velocity)."""
        o = self.opts
        sim = env.sim
        v = env.interval_velocity        # the shell's V_m of the interval (eq. 15, vessel frame)
        self.velocity = v
        self.camera_reading, self.camera_valid = self.camera.read(v)
        p_mech = sim.drive_power
        p_mech = 0.0 if not math.isfinite(p_mech) else max(0.0, p_mech)
        duty = 0.0 if not math.isfinite(cmd.duty) else cmd.duty
        self.electrical_power = p_mech + o.coil_loss * self.p_ref * (self.gain_factor * duty) ** 2
        tracking = -abs(v - setpoint) / o.tracking_scale
        power = -o.power_weight * self.electrical_power / self.p_ref
        change = -self.cfg.action_change_weight * cmd.action_change
        peak = sim.tray_peak
        self.struck = bool(math.isfinite(peak) and peak > o.a_max)
        strike = 0.0
        if self.struck:
            self.terminated = True
            strike = -o.strike_penalty * max(1, self.n_horizon - self.k - 1)
        terms = {"reward_tracking": tracking, "reward_power": power,
                 "reward_action_change": change, "reward_strike": strike,
                 "electrical_power": self.electrical_power, "struck": self.struck,
                 "tray_peak": 0.0 if not math.isfinite(peak) else float(peak),
                 "natural_frequency": self.natural_frequency, "force_gain_factor": self.gain_factor,
                 "bed_mass": self.bed_mass,
                 "conveyed_mass_rate": self.bed_mass * v / self.length}
        return tracking + power + change + strike, terms

    def advance(self) -> None:
        self.k += 1
        if self.k in self._changes:
            self.value = self._changes[self.k]

    def scaled_value(self, cfg) -> float:
        return self.value / cfg.velocity_scale

    def sensor_entries(self, cfg) -> list:
        """The sensor observation's task entries: camera velocity / velocity_scale, its
        validity flag, setpoint / velocity_scale."""
        return [self.camera_reading / cfg.velocity_scale, 1.0 if self.camera_valid else 0.0,
                self.scaled_value(cfg)]

    def privileged_entries(self) -> tuple[float, float]:
        """(setpoint, setpoint - V), both / velocity_scale."""
        vs = self.cfg.velocity_scale
        return self.value / vs, (self.value - self.velocity) / vs


ResonantDriveConfig.TASK_CLASS = ResonantDriveTask


# the task's benchmark entries, registered by vibrogym.benchmark (see its end)
ENV_ID = "VibroResonantDrive-v0"
METRIC_RECORD = ("conveying_velocity", "setpoint", "electrical_power", "struck",
                 "conveyed_mass_rate", "time")
# (J_ref, J_random) at medium on test_interp, the build with stratified setpoints and a
# softening drift: 50 episodes (seeds 10000-10049) of benchmarks/tasks_report.py; J_ref
# agents/resonant_reference.reference() (episode sd 27.3), J_random random_policy(seed=0)
# (sd 71.1); docs/tasks.md
REFERENCE = (-171.38, -468.12)


def episode_metrics(episode) -> dict:
    """``tracking_error`` mean |V - V*| (m/s); ``energy_per_mass`` drive energy per
    conveyed mass (J/kg; the bed mass through a cross-section, m_bed V / L per second;
    NaN when it conveyed none); ``striking`` 1 when the episode ended by striking."""
    info = episode.info
    err = np.abs(info["conveying_velocity"] - info["setpoint"])
    t = np.asarray(info["time"], dtype=float)
    dt = np.diff(np.concatenate(([0.0], t)))
    energy = float(np.sum(info["electrical_power"] * dt))
    mass = float(np.sum(info["conveyed_mass_rate"] * dt))
    return {"tracking_error": float(err.mean()),
            "energy_per_mass": energy / mass if mass > 0 else float("nan"),
            "striking": float(np.sum(info["struck"]))}
