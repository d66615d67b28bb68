"""The batch-dosing task (``VibroDosing-v0``): consecutive fills to a target mass.

This module owns everything of task ``"dosing"`` (T2 of ``research/control_tasks.md``) that
the generic env shell does not: its options (:class:`DosingConfig`, the difficulty table
:data:`DIFFICULTY`), the legal tolerance (:func:`max_permissible_deviation`, OIML R 61),
the fill-close rule (:class:`FillGate`), the per-episode task state (:class:`DosingTask`:
the targets, the fill in progress, the records of the closed fills, the disturbances)
and its reward and physical metrics.

**Plant.**  A hopper-fed short trough (scene ``doser``) discharges over its open end onto
a scale ``drop_height`` below: what leaves the lip after the drive stops and what is in
flight when it stops land afterwards, so the feed must be cut before the target
("pre-act", free-fall compensation).

**An episode** is ``fills`` consecutive fills.  Fill i has a target M*_i (kg, drawn
uniformly in ``target_range``, or the reset option ``targets``).  It *closes* when the
drive amplitude has been below ``off_amplitude`` for ``off_time`` s and the scale is
still (nothing falling, and the load cell's output within ``still_band`` of the landed
mass), or after ``timeout`` s.  At the close the delivered mass M (the mass landed on
the scale since the fill began) is recorded, the scale is tared (the container leaves:
the mass moves to the balance's ``removed``), the hopper is topped up from the
discharged particles' slots, and the next fill begins; material still falling then
belongs to the next fill.  The episode terminates when the last fill closes.

**Reward** (0 except at a close): with m_p the particle mass (kg) and MPD the maximum
permissible deviation of OIML R 61 class X(1) (:func:`max_permissible_deviation`),
``objective="penalty"`` (``VibroDosing-v0``):
``r = -c_t T - c_e |M - M*| / m_p - 3 c_e max(0, M* - MPD - M) / m_p`` (T the fill time,
s; ``time_weight`` c_t per s, ``error_weight`` c_e per particle);
``objective="good_fills"`` (``VibroDosing-v1``, :mod:`vibrogym.env.dosing_line`): +1 for
a fill within the MPD (accepted), -1 for one short by more than the MPD (rejected, and a
short-weight incident), 0 for one over by more than the MPD (rejected): the episode's
return is the filling line's count of good fills less its short fills.

**Episode length.**  ``duration = 0``: ``fills`` fills, then the env terminates.
``duration > 0`` (``VibroDosing-v1``): back-to-back fills for ``duration`` s (the env's
``max_episode_steps`` truncates the episode there; the fill then in progress is not
scored); ``fills`` becomes the most fills that can close in that time
(``duration / off_time`` + 1), and the lot changes fall on the first fill boundary after
times drawn uniformly in the middle 80 % of the episode.

**Disturbances** (per :data:`DIFFICULTY`): the scale's lag and noise; the drop height
(so the in-flight mass) drawn per episode in ``drop_range``; a per-fill change of the wall
friction by up to +- ``supply_noise`` (relative; the choke flow follows it: "supply
noise"); ``lot_changes`` lot changes at fill boundaries (friction times 1 +- ``lot_size``,
restitution the other way, as in :mod:`vibrogym.env.feed_rate`).  Mid-episode plant
changes write the kernel's parameter array ``sim.world.prm`` in place (both envs see
them); the drop height is set on the episode's scale (``env.scale.config``).

SI units (kg, s, m).
"""
from __future__ import annotations


import math
from dataclasses import dataclass, replace

import numpy as np

from .. import validation as V
from .plugins import level_scale, options_from_spec
from ..contact_params import damping_ratio
from ..dem import layout as L
from ..plant import ScaleConfig
from ..plant.sensors import Sensor, laser_height

__all__ = ["DosingConfig", "DosingTask", "FillGate", "DIFFICULTY", "TARGET_RANGE", "OBJECTIVES",
           "max_permissible_deviation", "episode_metrics", "fill_reward"]

ENV_ID = "VibroDosing-v0"
OBJECTIVES = ("penalty", "good_fills")
TARGET_RANGE = (0.10, 0.20)      # kg: 16-33 particles of 6.06 g (p = 0.81), MPD 9-18 g

# OIML R 61 (automatic gravimetric filling instruments), class X(1), in-service maximum
# permissible deviation of each fill from the average; UK SI 2000/388 Schedule 5, Table 1:
# (upper mass bound in kg, value, "abs" kg | "rel" fraction of the fill)
R61_X1_IN_SERVICE = ((0.050, 0.09, "rel"), (0.100, 4.5e-3, "abs"), (0.200, 0.045, "rel"),
                     (0.300, 9.0e-3, "abs"), (0.500, 0.03, "rel"), (1.000, 15e-3, "abs"),
                     (10.0, 0.015, "rel"), (15.0, 0.150, "abs"), (math.inf, 0.01, "rel"))

# difficulty -> scale lag (s) and noise (kg), drop-height range (m), per-fill supply noise
# (relative friction change), lot changes per episode and their relative size
DIFFICULTY = {
    "easy":   dict(scale_tau=0.05, scale_noise=0.2e-3, drop_range=(0.15, 0.15),
                   supply_noise=0.0, lot_changes=0, lot_size=0.0),
    "medium": dict(scale_tau=0.2, scale_noise=0.5e-3, drop_range=(0.10, 0.20),
                   supply_noise=0.1, lot_changes=1, lot_size=0.3),
    "hard":   dict(scale_tau=0.2, scale_noise=1.0e-3, drop_range=(0.08, 0.22),
                   supply_noise=0.2, lot_changes=2, lot_size=0.5),
}


def max_permissible_deviation(mass: float, particle_mass: float = 0.0,
                              class_factor: float = 1.0) -> float:
    """OIML R 61 maximum permissible deviation (kg) of a fill of ``mass`` kg, in service,
    class X(``class_factor``): Table 1 times x; when the particle mass exceeds 0.1 of it,
    plus 1.5 particle masses, but at most x * 9 % of the fill (UK SI 2000/388 Sch. 5)."""
    m = V.number("mass", mass, "a finite number > 0 (kg)", lambda v: v > 0)
    for upper, value, kind in R61_X1_IN_SERVICE:
        if m <= upper:
            base = class_factor * (value * m if kind == "rel" else value)
            break
    if particle_mass > 0.1 * base:
        base = min(base + 1.5 * particle_mass, class_factor * 0.09 * m)
    return float(base)


def positive_range(name: str, value, unit: str) -> tuple[float, float]:
    """A ``(low, high)`` pair of finite numbers with 0 < low <= high (a point is allowed)."""
    allowed = f"(low, high) in {unit} with 0 < low <= high"
    try:
        lo, hi = value
    except (TypeError, ValueError):
        V.invalid(name, value, allowed)
    lo, hi = V.number(name, lo, allowed), V.number(name, hi, allowed)
    if not 0 < lo <= hi:
        V.invalid(name, value, allowed)
    return (lo, hi)


@dataclass(frozen=True)
class DosingConfig:
    """Options of the dosing task (env kwarg ``task_options``: a dict of these fields).

    The difficulty's entries of :data:`DIFFICULTY` are the defaults of the disturbance
    fields left None here.
    """
    difficulty: str = "medium"
    fills: int = 4                       # fills per episode
    target_range: tuple = TARGET_RANGE   # kg, targets drawn uniformly
    timeout: float = 5.0                 # s, a fill closes at the latest after this
    off_amplitude: float = 3.0e-5        # m, "drive off": amplitude below this
    off_time: float = 0.3                # s the drive must stay off before a close
    still_band: float = 0.5e-3           # kg, scale still: load cell within this of the landed mass
    time_weight: float = 0.5             # c_t, reward per s of fill time
    error_weight: float = 1.0            # c_e, reward per particle of |M - M*|
    class_factor: float = 1.0            # OIML R 61 accuracy class X(x)
    objective: str = "penalty"           # the reward at a close: "penalty" | "good_fills" (module docstring)
    duration: float = 0.0                # s; > 0: back-to-back fills for this long (``fills`` is then derived)
    refill_level: float = 0.5            # top the hopper up when below this fraction (0 = only at closes)
    drop_range: tuple | None = None      # m, drop height from the lip to the scale, per episode
    supply_noise: float | None = None    # relative per-fill change of the wall friction (+-)
    lot_changes: int | None = None       # per episode, at fill boundaries
    lot_size: float | None = None        # relative change of friction_pw (+-) and restitution_pw (-)

    # plugin attributes (vibrogym.env.plugins)
    DEFAULT_SCENE = "doser"
    DEFAULT_OBS_MODE = "sensors"
    RESET_OPTIONS = ("targets", "disturbances")
    PRIVILEGED_NAMES = ("target", "fill_mass")
    SENSOR_NAMES = ("target", "fill_time", "fill_index", "lip_height")

    def __post_init__(self):
        s = object.__setattr__
        V.choice("task_options['difficulty']", self.difficulty, tuple(DIFFICULTY))
        s(self, "fills", V.integer("task_options['fills']", self.fills, "an integer >= 1",
                                   lambda v: v >= 1))
        s(self, "target_range", positive_range("task_options['target_range']",
                                               self.target_range, "kg"))
        for name in ("timeout", "off_amplitude", "off_time", "still_band", "class_factor"):
            s(self, name, V.number(f"task_options[{name!r}]", getattr(self, name),
                                   "a finite number > 0", lambda v: v > 0))
        for name in ("time_weight", "error_weight", "duration"):
            s(self, name, V.number(f"task_options[{name!r}]", getattr(self, name),
                                   "a finite number >= 0", lambda v: v >= 0))
        V.choice("task_options['objective']", self.objective, OBJECTIVES)
        if self.off_time >= self.timeout:
            V.invalid("task_options['off_time']", self.off_time,
                      f"a time shorter than timeout = {self.timeout:g} s")
        if self.duration > 0:     # every fill lasts at least off_time: the most that fit
            s(self, "fills", int(self.duration / self.off_time) + 1)
        table = DIFFICULTY[self.difficulty]
        drop = table["drop_range"] if self.drop_range is None else self.drop_range
        s(self, "drop_range", positive_range("task_options['drop_range']", drop, "m"))
        value = table["lot_changes"] if self.lot_changes is None else self.lot_changes
        s(self, "lot_changes", V.integer("task_options['lot_changes']", value,
                                         "an integer >= 0", lambda v: v >= 0))
        for name in ("supply_noise", "lot_size", "refill_level"):
            value = getattr(self, name)
            if value is None:
                value = table.get(name)
            s(self, name, V.number(f"task_options[{name!r}]", value,
                                   "a finite number in [0, 1)", lambda v: 0 <= v < 1))

    @classmethod
    def from_spec(cls, spec, difficulty=None) -> "DosingConfig":
        return options_from_spec(cls, 'task_options', spec, difficulty)

    def scale_config(self, scale=None):
        """The env's ``scale`` argument at this difficulty: None -> the level's scale (lag,
        noise of :data:`DIFFICULTY`, drop height the middle of ``drop_range``); a dict ->
        that scale with those fields changed; anything else (False, a ScaleConfig) as given."""
        t = DIFFICULTY[self.difficulty]
        level = ScaleConfig(time_constant=t["scale_tau"], noise_std=t["scale_noise"],
                            drop_height=0.5 * sum(self.drop_range))
        return level_scale(level, scale)

    def check_scene(self, scene) -> None:
        """Fills are what leaves over an open right end onto the scale."""
        if scene.right_end != "open":
            V.invalid("scene", scene.name, "a scene with right_end = 'open' for a dosing task "
                      "(the fill is what falls over the open end onto the scale, e.g. "
                      "scene='doser')")

    def plant_params(self, split, rng) -> dict:
        """No task-specific plant parameters beyond the shared split (plant_split.py)."""
        return {}

    def check_targets(self, value) -> tuple:
        """Reset option ``targets``: ``fills`` numbers in ``target_range`` (kg); with
        ``duration > 0`` any number >= 1 of them, repeated in turn for as many fills as the
        episode closes."""
        lo, hi = self.target_range
        count = "one or more" if self.duration > 0 else f"{self.fills}"
        allowed = f"a sequence of {count} numbers in target_range = [{lo:g}, {hi:g}] kg"
        try:
            values = [float(v) for v in value]
        except (TypeError, ValueError):
            V.invalid("reset option targets", value, allowed)
        n_ok = len(values) >= 1 if self.duration > 0 else len(values) == self.fills
        if not n_ok or isinstance(value, (str, bytes)) or \
                not all(lo <= v <= hi for v in values):
            V.invalid("reset option targets", value, allowed)
        if self.duration > 0:
            values = [values[k % len(values)] for k in range(self.fills)]
        return tuple(values)


class FillGate:
    """The fill-close rule: closed after the drive has been off (amplitude below
    ``off_amplitude``) for ``off_time`` s while the scale is still, or at ``timeout`` s.

    :meth:`update` takes one control interval (its span in s, the interval's applied
    amplitude in m, whether the scale is still at its end) and returns None or the reason
    of the close ("settled" | "timeout").  :attr:`elapsed` is the time into the fill (s).
    A duration counts as reached within half an interval (an interval of whole DEM steps
    is a little shorter or longer than the control interval: 100 of them make 5 s to +-1e-3).
    """

    def __init__(self, off_amplitude: float, off_time: float, timeout: float):
        self.off_amplitude, self.off_time, self.timeout = off_amplitude, off_time, timeout
        self.elapsed = 0.0
        self.off_for = 0.0

    def update(self, span: float, amplitude: float, still: bool):
        self.elapsed += span
        self.off_for = self.off_for + span if amplitude < self.off_amplitude else 0.0
        if self.off_for >= self.off_time - 0.5 * span and still:
            return "settled"
        if self.elapsed >= self.timeout - 0.5 * span:
            return "timeout"
        return None


class DosingTask:
    """One episode of the dosing task (see the module docstring; hooks of
    :mod:`vibrogym.env.plugins`).  Reset options: ``targets`` (``fills`` targets, kg) and
    ``disturbances=False`` (no supply noise, lot changes or drop-height draw: the drop
    height is then the middle of ``drop_range``)."""

    def __init__(self, cfg, opts: DosingConfig, rng: np.random.Generator, options: dict):
        self.cfg, self.opts, self.rng = cfg, opts, rng
        lo, hi = opts.target_range
        if options.get("targets") is not None:
            self.targets = opts.check_targets(options["targets"])
        else:
            self.targets = tuple(float(v) for v in rng.uniform(lo, hi, opts.fills))
        disturb = options.get("disturbances", True)
        if not isinstance(disturb, (bool, np.bool_)):
            V.invalid("reset option disturbances", disturb, "True or False")
        self.disturbances = bool(disturb)
        d_lo, d_hi = opts.drop_range
        self.drop_height = float(rng.uniform(d_lo, d_hi)) if self.disturbances else \
            0.5 * (d_lo + d_hi)
        n = opts.fills
        self.supply = (rng.uniform(-1.0, 1.0, n) * opts.supply_noise if self.disturbances
                       else np.zeros(n))
        self.lots = {}                       # fill index -> relative friction of the new lot
        self.lot_times = []                  # duration > 0: (time s, relative friction), in order
        self.clock = 0.0                     # s into the episode
        if self.disturbances and opts.duration > 0:
            times = np.sort(rng.uniform(0.1, 0.9, opts.lot_changes)) * opts.duration
            signs = np.where(rng.random(opts.lot_changes) < 0.5, 1.0, -1.0)
            self.lot_times = [(float(t), 1.0 + float(g) * opts.lot_size)
                              for t, g in zip(times, signs)]
        elif self.disturbances and n > 1:
            for _ in range(min(opts.lot_changes, n - 1)):    # distinct fills (redraw a taken one)
                sign = 1.0 if rng.random() < 0.5 else -1.0
                fill = int(rng.integers(1, n))
                while fill in self.lots:
                    fill = int(rng.integers(1, n))
                self.lots[fill] = 1.0 + sign * opts.lot_size
        self.laser_rng = rng.spawn(1)[0]
        self.fill = 0                        # index of the fill in progress
        self.value = self.targets[0]         # target (kg) of the fill in progress
        self.records = []                    # one dict per closed fill
        self.terminated = False
        self.last_close = None               # the record of a close in the last interval
        self.gate = FillGate(opts.off_amplitude, opts.off_time, opts.timeout)
        self._start_fill = True              # apply the fill's plant changes before its first step

    # ---------------------------------------------------------------- hooks
    def start(self, env) -> None:
        sim = env.sim
        if env.scale is None:
            V.invalid("scale", False, "a discharge scale (None or a ScaleConfig / dict) for "
                      "a dosing task: the fills are weighed")
        prm = sim.world.prm
        self.nominal = {"friction_pw": float(prm[L.K_MU_PW]),
                        "restitution_pw": sim.scene.restitution_pw}
        self.particle_mass = sim.scene.particle_mass
        self.lot_factor = 1.0
        self.lot = 0
        self.friction_pw = self.nominal["friction_pw"]
        if env.scale is not None:            # the episode's drop height (in-flight mass)
            env.scale.config = replace(env.scale.config, drop_height=self.drop_height)
        self.fall_time = math.sqrt(2.0 * self.drop_height / sim.scene.gravity)
        self.refilled = 0
        self.lip_x = sim.scene.trough_length - sim.scene.major_radius
        suite = getattr(env, "sensor_suite", None)
        self.laser = None if suite is None else Sensor(suite.laser, self.cfg.control_interval,
                                                       self.laser_rng)
        self.lip = laser_height(sim, self.lip_x)
        if self.laser is not None:
            self.lip = self.laser.reset(self.lip)
        self.height_scale = 10.0 * sim.scene.major_radius

    def _begin_fill(self, env) -> None:
        """Plant changes at the start of fill ``self.fill``: a lot change, the supply noise."""
        prm = env.sim.world.prm
        new_lot = None
        if self.fill in self.lots:
            new_lot = self.lots[self.fill]
        while self.lot_times and self.clock >= self.lot_times[0][0]:
            new_lot = self.lot_times.pop(0)[1]      # (two changes in one fill: the later holds)
        if new_lot is not None:
            self.lot += 1
            self.lot_factor = new_lot
            e = min(0.99, self.nominal["restitution_pw"] * (2.0 - self.lot_factor))
            prm[L.K_ZETA_PW] = damping_ratio(e)
        self.friction_pw = self.nominal["friction_pw"] * self.lot_factor * \
            (1.0 + float(self.supply[self.fill]))
        prm[L.K_MU_PW] = self.friction_pw

    def before_step(self, env) -> None:
        self.refilled = 0
        sim = env.sim
        if self._start_fill:
            self._begin_fill(env)
            self._start_fill = False
        if self.opts.refill_level > 0 and \
                sim.hopper_level < self.opts.refill_level * sim.scene.reservoir_capacity:
            self.refilled += env.refill_hopper()

    def scale_still(self, scale) -> bool:
        """Nothing falling and the load cell's output within ``still_band`` of the landed mass."""
        return scale.n_falling == 0 and abs(scale.filtered - scale.landed_mass) <= \
            self.opts.still_band

    def reward(self, env, throughput, setpoint, cmd, span) -> tuple[float, dict]:
        o, scale = self.opts, env.scale
        self.last_close = None
        reason = self.gate.update(span, cmd.amplitude, self.scale_still(scale))
        self.clock += span
        rew = 0.0
        # the fill_* keys are 0 / False except in the interval of a close (NaN would make
        # two identical steps' infos compare unequal)
        terms = {"fill_closed": False, "fill_target": 0.0, "fill_delivered": 0.0,
                 "fill_reading": 0.0, "fill_time": 0.0, "fill_within": False,
                 "fill_mpd": 0.0, "fill_timeout": False, "fill_short": False,
                 "reward_time": 0.0, "reward_error": 0.0, "reward_underfill": 0.0}
        if reason is not None:
            target, mass = self.value, float(scale.landed_mass)
            mpd = max_permissible_deviation(target, self.particle_mass, o.class_factor)
            t_fill = self.gate.elapsed
            r_time, r_err, r_under = fill_reward(o, t_fill, mass, target, mpd,
                                                 self.particle_mass)
            rew = r_time + r_err + r_under
            rec = {"fill": self.fill, "target": target, "delivered": mass,
                   "reading": float(scale.reading), "time": t_fill, "mpd": mpd,
                   "within": abs(mass - target) <= mpd, "timeout": reason == "timeout",
                   "drop_height": self.drop_height, "friction_pw": self.friction_pw}
            self.records.append(rec)
            self.last_close = rec
            terms.update(fill_closed=True, fill_target=target, fill_delivered=mass,
                         fill_reading=rec["reading"], fill_time=t_fill,
                         fill_within=bool(rec["within"]), fill_mpd=mpd,
                         fill_timeout=rec["timeout"], fill_short=bool(mass < target - mpd),
                         reward_time=r_time, reward_error=r_err, reward_underfill=r_under)
            scale.tare()                             # the container leaves
            if env.sim.scene.has_hopper:
                self.refilled += env.refill_hopper()  # top-up between fills
            self.fill += 1
            if self.fill >= o.fills:
                self.terminated = True
            else:
                self.value = self.targets[self.fill]
                self.gate = FillGate(o.off_amplitude, o.off_time, o.timeout)
                self._start_fill = True
        self._fill_mass = self.fill_mass(env)
        self.read_lip(env)
        terms.update(fill_index=self.fill, target=self.value, time_into_fill=self.gate.elapsed,
                     fill_mass=self._fill_mass, particle_mass=self.particle_mass,
                     refilled=self.refilled, lot=self.lot, friction_pw=self.friction_pw,
                     drop_height=self.drop_height, lip_height=self.lip)
        return rew, terms

    def advance(self) -> None:
        pass

    # ------------------------------------------------------------ observation
    def fill_mass(self, env) -> float:
        """True mass (kg) of the fill in progress: landed plus falling."""
        scale = env.scale
        return float(scale.landed_mass + scale.falling_mass) if scale is not None else 0.0

    def scaled_value(self, cfg) -> float:
        return self.value / self.opts.target_range[1]

    def sensor_entries(self, cfg) -> list:
        """target / M_hi, time into the fill / timeout, fill index / fills (with ``duration
        > 0``: time into the episode / duration), and the lip laser's bed height / (10 r)
        (the suite's laser model, read once per interval)."""
        o = self.opts
        progress = self.clock / o.duration if o.duration > 0 else self.fill / o.fills
        return [self.scaled_value(cfg), self.gate.elapsed / o.timeout, progress,
                self.lip / self.height_scale]

    def read_lip(self, env) -> None:
        h = laser_height(env.sim, self.lip_x)
        self.lip = self.laser.read(h)[0] if self.laser is not None else h

    def privileged_entries(self) -> tuple[float, float]:
        return self.value / self.opts.target_range[1], self._fill_mass / self.opts.target_range[1]

    _fill_mass = 0.0


DosingConfig.TASK_CLASS = DosingTask


def fill_reward(opts: DosingConfig, fill_time: float, mass: float, target: float, mpd: float,
                particle_mass: float) -> tuple[float, float, float]:
    """The reward of one closed fill as (time, error, underfill) terms (their sum is the
    reward; module docstring): ``"penalty"``: -c_t T, -c_e |M - M*| / m_p and
    -3 c_e max(0, M* - MPD - M) / m_p; ``"good_fills"``: 0, +1 when |M - M*| <= MPD (else
    0), -1 when M < M* - MPD (else 0).  Masses in kg, ``fill_time`` in s."""
    if opts.objective == "good_fills":
        return 0.0, 1.0 if abs(mass - target) <= mpd else 0.0, \
            -1.0 if mass < target - mpd else 0.0
    return (-opts.time_weight * fill_time,
            -opts.error_weight * abs(mass - target) / particle_mass,
            -3.0 * opts.error_weight * max(0.0, target - mpd - mass) / particle_mass)


# the task's benchmark entries, registered by vibrogym.benchmark (see its end)
METRIC_RECORD = ("fill_closed", "fill_target", "fill_delivered", "fill_time", "fill_within",
                 "fill_mpd", "fill_timeout", "fill_short", "particle_mass")
# (J_ref, J_random) at medium on test_interp: agents/dosing_reference.DosingReference() and
# random_policy(seed=0) over 50 episodes each (seeds 10000-10049; episode sd 6.44 and 36.75),
# python benchmarks/tasks_report.py --tasks VibroDosing-v0 (2026-12-18; docs/tasks.md; the
# first values, 6 and 4 episodes of benchmarks/dosing_gates.py, were -14.983, -246.585)
REFERENCE = (-15.514, -248.957)


def episode_metrics(episode) -> dict:
    """Per episode over its closed fills: ``mean_fill_time`` (s), ``within_tolerance``
    (fraction of fills with |M - M*| <= MPD), ``mean_bias`` (kg, mean M - M*),
    ``bias_over_mpd`` (mean bias / mean MPD), ``timeouts`` (fraction), ``fills``,
    ``good_fills`` (fills within the MPD), ``short_fills`` (fills short by more than the
    MPD) and ``good_fills_per_min`` (good fills per minute of closed fills)."""
    info = episode.info
    closed = np.asarray(info["fill_closed"], dtype=bool)
    if not closed.any():
        return {"mean_fill_time": math.nan, "within_tolerance": math.nan, "mean_bias": math.nan,
                "bias_over_mpd": math.nan, "timeouts": math.nan, "fills": 0,
                "good_fills": 0, "short_fills": 0, "good_fills_per_min": math.nan}
    target = np.asarray(info["fill_target"], dtype=float)[closed]
    delivered = np.asarray(info["fill_delivered"], dtype=float)[closed]
    mpd = np.asarray(info["fill_mpd"], dtype=float)[closed]     # at the episode's class
    times = np.asarray(info["fill_time"], dtype=float)[closed]
    within = np.asarray(info["fill_within"], dtype=bool)[closed]
    bias = float(np.mean(delivered - target))
    return {"mean_fill_time": float(np.mean(times)),
            "within_tolerance": float(np.mean(within)),
            "mean_bias": bias, "bias_over_mpd": bias / float(np.mean(mpd)),
            "timeouts": float(np.mean(np.asarray(info["fill_timeout"], dtype=bool)[closed])),
            "fills": int(closed.sum()), "good_fills": int(within.sum()),
            "short_fills": int(np.sum(delivered < target - mpd)),
            "good_fills_per_min": float(60.0 * within.sum() / times.sum())}
