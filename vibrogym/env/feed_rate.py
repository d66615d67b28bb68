"""The feed-rate task (``VibroFeedRate-v0``): gravimetric control of a feeder's mass flow.

This module owns everything of task ``"feed_rate"`` (T1 of ``research/control_tasks.md``)
that the generic env shell does not: its options (:class:`FeedRateConfig`, the
difficulty table :data:`DIFFICULTY`), the per-episode task state (:class:`FeedRateTask`:
the setpoint schedule in kg/s, the disturbance events, the true mass flow over the last
``flow_window`` s measured from the kernel's discharge events) and its reward.

**Extension point.**  :func:`vibrogym.env.task.make_task` returns a task object; the env
shell (single and native vector env alike) calls, when the object has them,

* ``task.start(env)`` at the end of ``reset`` (``env.sim``, ``env.scale``,
  ``env.ledger`` exist): remembers the plant's nominal parameters;
* ``task.before_step(env)`` in ``begin_step``, before the physics: applies the events
  due in this interval (lot change, blockage and its end, tare) to the running
  simulation / scale, and tops the hopper up when it runs low (``refill_level``; a
  refill of the mass balance, ``info["refilled"]`` particles; the plant would otherwise
  run dry: the task's 200 particles are 1.15 kg, 13 s at 90 g/s);
* ``task.reward(env, throughput, setpoint, cmd, span)`` in ``finish_step`` instead of
  :func:`vibrogym.env.task.reward`, returning ``(reward, terms)``; ``terms`` go into
  ``info``;
* ``task.scaled_value(cfg)`` (the setpoint entry of the sensor observation) and
  ``task.privileged_entries()`` (entries 1 and 2 of the privileged observation);
* ``task.advance()`` after each interval, ``task.value`` the setpoint (SI) the agent sees.

Mid-episode plant changes write the kernel's parameter array ``sim.world.prm`` in
place (a view into the vector env's stacked arrays, so both envs see them);
``sim.scene`` keeps the episode's nominal scene.  A **blockage** restricts the hopper's
supply (the inlet's least insertion interval, ``K_INLET_INTERVAL``, raised to
m / (``blockage_fraction`` * high end of ``flow_range``)), a bridge over the outlet; it
does *not* lower the gate: the API would allow writing ``K_INLET_GATE_H``, but an instant
lower gate lands on the particles under it and the step goes unstable (overlap > 25 %
of b, seen on the soft test feeder), so a lower gate is per episode only
(``scene_overrides={"gate_height": ...}``).

**Physical metrics** (:func:`flow_metrics`; :func:`episode_metrics` is registered with
:mod:`vibrogym.benchmark` when that module is imported): tracking error,
repeatability (2 sigma of 2 s catches at a held setpoint), linearity, settling and
start-up time; the evaluation's held-out piles (``pile_index`` 100 + k % 4) and the
reference returns are registered there too.  SI units (kg, s, m).
"""
from __future__ import annotations


import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from .. import validation as V
from .plugins import level_scale, options_from_spec
from ..contact_params import damping_ratio
from ..dem import layout as L
from ..plant import ScaleConfig
from .task import effort

__all__ = ["FeedRateConfig", "FeedRateTask", "DIFFICULTY", "FLOW_RANGE", "flow_metrics",
           "episode_metrics"]

# setpoints the task's feeder (envs/feed_rate.toml, 100 Hz) reaches: 33 g/s at a = 0.05 mm,
# 126 g/s at 0.12 mm, 153 g/s at 0.15 mm, 184 g/s at 0.2 mm (docs/tasks.md)
FLOW_RANGE = (0.03, 0.15)        # kg/s

# difficulty -> scale lag (s), scale noise (kg), lot changes, their relative size,
# blockages, the hopper's supply during one (a fraction of flow_range's high end), tares
DIFFICULTY = {
    "easy":   dict(scale_tau=0.05, scale_noise=0.2e-3, lot_changes=0, lot_size=0.0,
                   blockages=0, blockage_fraction=1.0, tares=0),
    "medium": dict(scale_tau=0.2, scale_noise=0.5e-3, lot_changes=1, lot_size=0.3,
                   blockages=1, blockage_fraction=0.5, tares=1),
    "hard":   dict(scale_tau=0.2, scale_noise=1.0e-3, lot_changes=2, lot_size=0.5,
                   blockages=2, blockage_fraction=0.3, tares=2),
}


@dataclass(frozen=True)
class FeedRateConfig:
    """Options of the feed-rate task (env kwarg ``feed_rate``: a dict of these fields).

    The difficulty's entries of :data:`DIFFICULTY` are the defaults of the disturbance
    fields left None here.
    """
    difficulty: str = "medium"
    flow_range: tuple = FLOW_RANGE       # kg/s, setpoints of the schedules
    flow_scale: float = 0.1              # kg/s, Q_scale: a flow error giving reward -1
    flow_window: float = 1.0             # s, Q_true = mass discharged over the last window / window
    step_every: tuple = (10.0, 20.0)     # s, time between setpoint steps ("random" schedule)
    horizon: float = 30.0                # s, events are drawn in [0.15, 0.9] of it
    lot_changes: int | None = None       # per episode
    lot_size: float | None = None        # relative change of friction_pw (+-) and restitution_pw (-)
    blockages: int | None = None         # per episode
    blockage_fraction: float | None = None   # supply during a blockage / flow_range high end
    blockage_duration: float = 2.0       # s
    tares: int | None = None             # tare events per episode
    refill_level: float = 0.5            # top the hopper up to capacity when its level falls
                                         # below this fraction of it (0 = never)

    # plugin attributes (vibrogym.env.plugins)
    DEFAULT_SCENE = "feed_rate"
    DEFAULT_OBS_MODE = "sensors"
    RESET_OPTIONS = ("disturbances",)
    PRIVILEGED_NAMES = ("setpoint", "mass_flow")
    SENSOR_NAMES = ("setpoint",)

    def __post_init__(self):
        s = object.__setattr__
        V.choice("feed_rate['difficulty']", self.difficulty, tuple(DIFFICULTY))
        s(self, "flow_range", V.number_pair("feed_rate['flow_range']", self.flow_range,
                                            "(low, high) in kg/s with 0 < low < high",
                                            lambda lo, hi: lo > 0))
        try:
            lo, hi = (float(v) for v in self.step_every)
        except (TypeError, ValueError):
            lo = hi = math.nan
        if not (0 < lo <= hi < math.inf):
            V.invalid("feed_rate['step_every']", self.step_every,
                      "(low, high) in s with 0 < low <= high")
        s(self, "step_every", (lo, hi))
        for name in ("flow_scale", "flow_window", "horizon", "blockage_duration"):
            s(self, name, V.number(f"feed_rate[{name!r}]", getattr(self, name),
                                   "a finite number > 0", lambda v: v > 0))
        table = DIFFICULTY[self.difficulty]
        for name in ("lot_changes", "blockages", "tares"):
            value = table[name] if getattr(self, name) is None else getattr(self, name)
            s(self, name, V.integer(f"feed_rate[{name!r}]", value, "an integer >= 0",
                                    lambda v: v >= 0))
        for name in ("lot_size", "blockage_fraction", "refill_level"):
            value = table[name] if getattr(self, name) is None else getattr(self, name)
            s(self, name, V.number(f"feed_rate[{name!r}]", value, "a finite number in [0, 1]",
                                   lambda v: 0 <= v <= 1))

    @classmethod
    def from_spec(cls, spec, difficulty=None) -> "FeedRateConfig":
        return options_from_spec(cls, 'feed_rate', spec, difficulty)

    def scale_config(self, scale=None):
        """The env's ``scale`` argument for this difficulty: None -> the level's scale
        (lag and noise of :data:`DIFFICULTY`); a dict -> the level's scale with those
        fields changed; anything else (False, a ScaleConfig) as given."""
        t = DIFFICULTY[self.difficulty]
        level = ScaleConfig(time_constant=t["scale_tau"], noise_std=t["scale_noise"])
        return level_scale(level, scale)

    def check_scene(self, scene) -> None:
        """The mass flow is what leaves over an open right end."""
        if scene.right_end != "open":
            V.invalid("scene", scene.name, "a scene with right_end = 'open' for task='feed_rate' "
                      "(the mass flow is what leaves over the open end, e.g. scene='feed_rate')")

    def plant_params(self, split, rng) -> dict:
        """No task-specific plant parameters beyond the shared split (plant_split.py)."""
        return {}

    def check_flow(self, name, value) -> float:
        lo, hi = self.flow_range
        return V.number(name, value, f"a finite number in flow_range = [{lo:g}, {hi:g}] kg/s",
                        lambda v: lo <= v <= hi)


class FeedRateTask:
    """One episode of the feed-rate task (see the module docstring for the hooks).

    Schedules (reset option ``schedule``): ``"random"`` (default: a first setpoint
    uniform in ``flow_range``, a new one every U(``step_every``) s), ``"step"``
    (``setpoint`` then ``setpoint_step`` from ``setpoint_step_time``), ``"constant"``.
    Reset option ``disturbances=False`` switches the events off for that episode.
    """

    def __init__(self, cfg, fr: FeedRateConfig, rng: np.random.Generator, options: dict):
        self.cfg, self.fr = cfg, fr
        self.rng = rng
        dt = cfg.control_interval
        self.k = 0
        n_window = max(1, int(round(fr.flow_window / dt)))
        self._window = deque(maxlen=n_window)
        self.window_span = n_window * dt
        self.schedule = options.get("schedule", options.get("setpoint_schedule", "random"))
        V.choice("reset option schedule", self.schedule, ("constant", "step", "random"))
        lo, hi = fr.flow_range
        first = options.get("setpoint")
        self.value = (float(rng.uniform(lo, hi)) if first is None
                      else fr.check_flow("reset option setpoint", first))
        self._changes = {}                   # step index -> new setpoint
        if self.schedule == "step":
            after = fr.check_flow("reset option setpoint_step",
                                  options.get("setpoint_step", 0.5 * (lo + hi)))
            t = V.number("reset option setpoint_step_time",
                         options.get("setpoint_step_time", 0.5 * fr.horizon),
                         "a finite number >= 0 (s)", lambda v: v >= 0)
            self._changes[int(round(t / dt))] = after
        elif self.schedule == "random":
            t = 0.0
            while True:
                t += float(rng.uniform(*fr.step_every))
                if t >= fr.horizon:
                    break
                self._changes[int(round(t / dt))] = float(rng.uniform(lo, hi))
        self.events = {}                     # step index -> list of (kind, value)
        if options.get("disturbances", True):
            self._draw_events(rng, dt)
        self.mass_flow = 0.0
        self.lot = 0
        self.nominal = None

    def _add(self, k, kind, value=None):
        self.events.setdefault(int(k), []).append((kind, value))

    def _draw_events(self, rng, dt):
        fr = self.fr
        span = (0.15 * fr.horizon, 0.9 * fr.horizon)
        for _ in range(fr.lot_changes):
            sign = 1.0 if rng.random() < 0.5 else -1.0
            self._add(round(rng.uniform(*span) / dt), "lot", 1.0 + sign * fr.lot_size)
        for _ in range(fr.blockages):
            k0 = round(rng.uniform(*span) / dt)
            self._add(k0, "block", fr.blockage_fraction)
            self._add(k0 + max(1, round(fr.blockage_duration / dt)), "unblock")
        for _ in range(fr.tares):
            self._add(round(rng.uniform(*span) / dt), "tare")

    # ---------------------------------------------------------------- hooks
    def start(self, env) -> None:
        prm = env.sim.world.prm
        self.nominal = {k: float(prm[k]) for k in (L.K_MU_PW, L.K_INLET_INTERVAL)}
        self.nominal["restitution_pw"] = env.sim.scene.restitution_pw
        self.particle_mass = env.sim.scene.particle_mass
        self.supply = math.inf                   # kg/s the hopper can deliver (inf: unblocked)
        self.friction_pw = self.nominal[L.K_MU_PW]
        self.tared = False
        self.refilled = 0

    def before_step(self, env) -> None:
        """Apply the events of this interval (in place on the running simulation)."""
        self.tared = False
        self.refilled = 0
        sim = env.sim
        if sim.scene.has_hopper and self.fr.refill_level > 0 and \
                sim.hopper_level < self.fr.refill_level * sim.scene.reservoir_capacity:
            self.refilled = env.refill_hopper()      # a top-up: a refill of the mass balance
        prm = sim.world.prm
        for kind, value in self.events.get(self.k, ()):
            if kind == "lot":                # a new material lot: wall friction and bounce
                self.lot += 1
                self.friction_pw = self.nominal[L.K_MU_PW] * value
                prm[L.K_MU_PW] = self.friction_pw
                e = min(0.99, self.nominal["restitution_pw"] * (2.0 - value))
                prm[L.K_ZETA_PW] = damping_ratio(e)
            elif kind == "block" and sim.scene.has_hopper:   # a bridge in the hopper
                self.supply = value * self.fr.flow_range[1]
                prm[L.K_INLET_INTERVAL] = max(self.nominal[L.K_INLET_INTERVAL],
                                              self.particle_mass / max(self.supply, 1e-12))
            elif kind == "unblock" and sim.scene.has_hopper:
                self.supply = math.inf
                prm[L.K_INLET_INTERVAL] = self.nominal[L.K_INLET_INTERVAL]
            elif kind == "tare" and env.scale is not None:
                env.scale.tare()
                self.tared = True

    def reward(self, env, throughput, setpoint, cmd, span) -> tuple[float, dict]:
        """-|Q_true - Q*| / Q_scale - effort_weight E - action_change_weight C, with Q_true
        the mass discharged over the last ``flow_window`` s (from the discharge events;
        before a whole window, over the time elapsed) and Q* the setpoint the agent saw."""
        self._window.append(throughput * span)
        self.mass_flow = sum(self._window) / (len(self._window) * span)
        tracking = -abs(self.mass_flow - setpoint) / self.fr.flow_scale
        eff = -self.cfg.effort_weight * effort(cmd.amplitude, cmd.frequency, self.cfg)
        change = -self.cfg.action_change_weight * cmd.action_change
        terms = {"reward_tracking": tracking, "reward_effort": eff,
                 "reward_action_change": change, "mass_flow": self.mass_flow,
                 "lot": self.lot, "supply": self.supply, "tared": self.tared, "refilled": self.refilled,
                 "friction_pw": self.friction_pw}
        return tracking + eff + change, terms

    def advance(self) -> None:
        self.k += 1
        if self.k in self._changes:
            self.value = self._changes[self.k]

    def scaled_value(self, cfg) -> float:
        return self.value / self.fr.flow_scale

    def sensor_entries(self, cfg) -> list:
        """The sensor observation's task entry: the setpoint / Q_scale."""
        return [self.scaled_value(cfg)]

    def privileged_entries(self) -> tuple[float, float]:
        """(setpoint, true mass flow), both / Q_scale."""
        return self.value / self.fr.flow_scale, self.mass_flow / self.fr.flow_scale


FeedRateConfig.TASK_CLASS = FeedRateTask


# ------------------------------------------------------------------ physical metrics
SETTLE_BAND = 0.15        # settled: the 1 s flow within +-15 % of the setpoint ...
SETTLE_HOLD = 2.0         # s, ... for this long (or to the segment's end)
CATCH_AFTER = 5.0         # s after a setpoint change: catches from here on are "held setpoint"
# s, the length of a catch sample: 2 s, not 1 s, because a 1 s catch at the low setpoints
# holds 5-10 particles and its scatter is the discharge's granularity (on the reference at
# easy, 6 episodes, 2 sigma was 25.2 % with 1 s catches, 11.1 % with 2 s: a fall by 2.3x,
# more than the sqrt(2) of independent samples -- adjacent seconds are anti-correlated, a
# particle late for one second lands in the next; docs/tasks.md)
CATCH_SECONDS = 2
METRIC_KEYS = ("mass_flow", "setpoint", "time")


def _segments(setpoint) -> list:
    """(start, stop) step indices of the runs of one setpoint."""
    sp = np.asarray(setpoint, dtype=float)
    cuts = [0] + [int(i) + 1 for i in np.flatnonzero(np.diff(sp) != 0)] + [sp.size]
    return list(zip(cuts[:-1], cuts[1:]))


def flow_metrics(mass_flow, setpoint, time, flow_high=FLOW_RANGE[1],
                 catch_seconds: int = CATCH_SECONDS) -> dict:
    """Physical metrics of one feed-rate episode from its per-step ``info`` values.

    ``mass_flow``: Q_true, the mass discharged over the last second per second (kg/s),
    ``setpoint`` (kg/s) and ``time`` (s, the interval ends).  A **catch** is the mass
    discharged in ``catch_seconds`` consecutive whole seconds (the mean of ``mass_flow``
    at the steps whose end time is a whole second, in blocks of ``catch_seconds`` within a
    setpoint's held part; a left-over partial block is dropped).  Held seconds: those that
    end at least ``CATCH_AFTER`` + 1 s after the setpoint changed.

    * ``tracking_error`` (kg/s): mean |Q_true - Q*| over the steps;
    * ``repeatability`` (%): 2 sigma of the held catches relative to the mean catch of
      their setpoint (pooled over the setpoints; a feeder's catch-test repeatability);
    * ``linearity`` (% of full scale ``flow_high``): the largest |mean held catch - Q*|
      over the setpoints;
    * ``settling_time`` (s): mean over the setpoint changes (the episode's start is not
      one) of the time until Q_true lies within +-``SETTLE_BAND`` of Q* for
      ``SETTLE_HOLD`` s (or to the next change; a segment that never settles counts its
      length);
    * ``startup_time`` (s): the same from the episode's start.
    NaN where there is nothing to measure (e.g. no setpoint change).
    """
    q = np.asarray(mass_flow, dtype=float)
    sp = np.asarray(setpoint, dtype=float)
    t = np.asarray(time, dtype=float)
    dt = float(t[0]) if t.size == 1 else float(np.median(np.diff(t)))
    whole = np.abs(t - np.round(t)) < 0.25 * dt
    devs, biases, settles, startup = [], [], [], math.nan
    for i, (a, b) in enumerate(_segments(sp)):
        t0 = t[a] - dt                                  # the segment's setpoint is on from t0
        held = [j for j in range(a, b) if whole[j] and t[j] >= t0 + CATCH_AFTER + 1.0 - 1e-9]
        n_catch = len(held) // catch_seconds
        if n_catch >= 2:
            c = q[held[:n_catch * catch_seconds]].reshape(n_catch, catch_seconds).mean(axis=1)
            devs.extend(c / c.mean() - 1.0)
            biases.append(abs(c.mean() - sp[a]))
        inside = np.abs(q[a:b] - sp[a]) <= SETTLE_BAND * sp[a]
        n_hold = max(1, int(round(SETTLE_HOLD / dt)))
        settle = t[b - 1] - t0
        for j in range(b - a):
            run = inside[j:j + n_hold]
            if run.all():
                settle = t[a + j] - t0
                break
        if i == 0:
            startup = settle
        else:
            settles.append(settle)
    nan = math.nan
    return {"tracking_error": float(np.mean(np.abs(q - sp))) if q.size else nan,
            "repeatability": float(200.0 * np.std(devs)) if len(devs) >= 2 else nan,
            "linearity": float(100.0 * max(biases) / flow_high) if biases else nan,
            "settling_time": float(np.mean(settles)) if settles else nan,
            "startup_time": float(startup)}


# the task's benchmark entries, registered by vibrogym.benchmark (see its end)
ENV_ID = "VibroFeedRate-v0"
METRIC_RECORD = METRIC_KEYS
# (J_ref, J_random) at medium on test_interp: 50 episodes (seeds 10000-10049) of
# benchmarks/tasks_report.py (2026-12-18); agents/feed_rate_reference.FeedRateReference()
# (episode sd 12.1) and random_policy(seed=0) (sd 83.3); docs/tasks.md (the 10-episode
# values of 2026-12-17 were -69.38, -265.12)
REFERENCE = (-68.62, -233.37)


def episode_metrics(episode) -> dict:
    """:func:`flow_metrics` of the episode, and the drive use."""
    from ..benchmark import drive_metrics       # benchmark imports this module at its end
    return {**flow_metrics(episode.info["mass_flow"], episode.info["setpoint"],
                           episode.info["time"]), **drive_metrics(episode)}
