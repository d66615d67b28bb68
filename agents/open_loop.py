"""Open-loop drive schedules, usable on a Simulation and as policies on ``VibroConveyor-v0``.

This module owns the scripted drives of sweeps and baseline episodes -- no
physics: a schedule only says which drive (amplitude m, frequency Hz, drive
angle deg) it wants at time t, and the same object either retunes a
:class:`vibrogym.Simulation` or emits the environment action that maps to that
drive.

* :class:`ConstantDrive` -- one (a, f) forever.
* :class:`AmplitudeStaircase` -- amplitudes held ``hold_time`` each at one f.
* :class:`FrequencyStaircase` -- frequencies held ``hold_time`` each at one a.
* :class:`Chirp` -- a slow linear frequency sweep f_start -> f_end over ``duration``
  at one a (the frequency is held piecewise constant per control interval;
  "slow" means many periods per interval, so each interval is quasi-steady).

Two ways to use one object::

    pol = AmplitudeStaircase([5e-5, 1e-4, 2e-4], frequency=100.0, hold_time=0.5)
    rec = pol.run(sim, interval=0.05)          # Simulation: set_drive + advance per interval
    rec.conveying_velocity                     # V_m of each interval (m/s)

    env = gymnasium.make("vibrogym:VibroConveyor-v0", angle_deg=pol.angle_deg)
    ep = vibrogym.control.run_episode(env, pol, seed=0, max_steps=pol.intervals(0.05),
                                      record=("amplitude", "conveying_velocity"))

On an env a schedule is a :class:`vibrogym.control.Controller`: ``reset(obs, info, env)``
takes the env's action ranges, drive limits and angle and restarts the schedule's clock;
``act(obs, info)`` gives the action of the next interval (``obs`` is ignored).
:meth:`OpenLoopPolicy.action_at` maps a schedule time to an action directly.

:class:`SetpointLookup` is the open-loop reference of the setpoint task: the constant
drive that a sweep says gives the setpoint the env announces (a lookup table, the
"volumetric mode" of a feeder), with no feedback of the measured V_m.

Time: the schedule's clock starts at 0 at the start of :meth:`run` (or at the
env's reset) and counts whole control intervals, t_k = k * interval, so a
staircase changes level exactly every ``hold_time / interval`` intervals
whatever the rounding of the interval to DEM steps.  The drive is sampled at the
start of each interval and held for it (the Simulation ramps to it over
``min(0.02 s, interval / 2)``, like the env).

Drive angle: the env's drive angle is fixed per env (its ``angle_deg``
keyword, default 30 deg) and an action sets only amplitude and frequency, so a
policy acting on an env must have the same ``angle_deg``; :meth:`reset` raises
``ValueError`` otherwise.  A wanted drive outside the env's ``amplitude_range``
or ``frequency_range`` (or above its ``max_acceleration`` / ``max_stroke``) cannot
be reached: the action is clipped to [-1, 1], an :class:`OpenLoopRangeWarning`
is issued and ``policy.out_of_range`` is True for that call.
"""
from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field

import numpy as np

from vibrogym.env import task as core      # V_m over an interval: the env's definition
from vibrogym.drive_rules import (DEFAULT_AMPLITUDE_RANGE, DEFAULT_FREQUENCY_RANGE,
                                  amplitude_cap, retune_ramp_time)
from vibrogym.measurement import snapshot
from vibrogym.validation import invalid, number

__all__ = ["OpenLoopPolicy", "OpenLoopRecord", "OpenLoopRangeWarning", "ConstantDrive",
           "AmplitudeStaircase", "FrequencyStaircase", "Chirp", "SetpointLookup",
           "drive_to_action", "env_config", "announced_setpoint"]

# default ranges of the env's action map (vibrogym.env.task.EnvConfig)
_LEVEL_TOL = 1e-9     # relative slack when locating t on a staircase (t_k = k*interval)


class OpenLoopRangeWarning(UserWarning):
    """The wanted drive lies outside what the environment's action can reach."""


def _amplitude(name, v):
    return number(name, v, "a finite number >= 0 (m)", lambda x: x >= 0)


def _frequency(name, v):
    return number(name, v, "a finite number > 0 (Hz)", lambda x: x > 0)


def _angle(v):
    return number("angle_deg", v, "in [-90, 90] (deg)", lambda x: -90 <= x <= 90)


def _positive(name, v):
    return number(name, v, "a finite number > 0 (s)", lambda x: x > 0)


def _levels(name, values, check) -> tuple:
    try:
        vals = list(values)
    except TypeError:
        vals = []
    if not vals:
        invalid(name, values, "a non-empty sequence")
    return tuple(check(f"{name}[{i}]", v) for i, v in enumerate(vals))


def drive_to_action(amplitude: float, frequency: float, amplitude_range=DEFAULT_AMPLITUDE_RANGE,
                    frequency_range=DEFAULT_FREQUENCY_RANGE) -> tuple[np.ndarray, bool]:
    """Inverse of the env's linear action map: (a, f) -> (action in [-1, 1]^2, in_range).

    ``action`` is float64 (the env maps it in float64, so the drive is exact to
    round-off; a float32 action would be off by ~1e-7 relative).  ``in_range`` is
    False when the drive lies outside the ranges and the action was clipped.
    """
    (a_lo, a_hi), (f_lo, f_hi) = amplitude_range, frequency_range
    u = np.array([2.0 * (amplitude - a_lo) / (a_hi - a_lo) - 1.0,
                  2.0 * (frequency - f_lo) / (f_hi - f_lo) - 1.0], dtype=np.float64)
    in_range = bool(np.all(np.abs(u) <= 1.0 + 1e-12))
    return np.clip(u, -1.0, 1.0), in_range


@dataclass
class OpenLoopRecord:
    """What an open-loop run on a Simulation did, one entry per control interval (SI units;
    an env episode gives a :class:`vibrogym.control.Episode` instead).

    ``times``: schedule time at the interval's start (k * interval, s);
    ``sim_times``: simulation time at the interval's start (s);
    ``drives``: (n, 3) scheduled (amplitude m, frequency Hz, angle deg);
    ``applied``: (n, 3) the drive in force at the interval's end (``sim.drive``);
    ``conveying_velocity``: V_m of the interval (m/s), the mean x displacement per
    second of the particles in the trough at both ends, relative to the vessel
    (the env's ``info["conveying_velocity"]``); ``n_discharged``: particles
    discharged in the interval.
    """
    times: np.ndarray
    sim_times: np.ndarray
    drives: np.ndarray
    applied: np.ndarray
    conveying_velocity: np.ndarray
    n_discharged: np.ndarray
    meta: dict = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.times)

    def to_dict(self) -> dict:
        out = {k: (None if v is None else np.asarray(v).tolist())
               for k, v in self.__dict__.items() if k != "meta"}
        out["meta"] = dict(self.meta)
        return out


class OpenLoopPolicy:
    """Base class: a drive schedule ``drive_at(t) -> (amplitude m, frequency Hz, angle deg)``.

    Subclasses implement :meth:`drive_at` and set ``angle_deg`` and ``duration``
    (the schedule's natural length in s, None when it has none).
    """

    angle_deg: float = 30.0
    duration: float | None = None

    def __init__(self):
        self.out_of_range = False       # the last action_at wanted an unreachable drive
        self.n_out_of_range = 0         # how many calls did
        self._ranges = (DEFAULT_AMPLITUDE_RANGE, DEFAULT_FREQUENCY_RANGE)
        self._limits = (None, None)     # (max_acceleration, max_stroke) of a bound env
        self._interval = None           # control interval of a bound env (s)
        self.k = 0                      # intervals acted since reset

    # ----------------------------------------------------------- schedule
    def drive_at(self, t: float) -> tuple[float, float, float]:
        raise NotImplementedError

    def __repr__(self) -> str:
        items = ", ".join(f"{k}={v!r}" for k, v in self._params().items())
        return f"{type(self).__name__}({items})"

    def _params(self) -> dict:
        return {}

    # --------------------------------------------------------- Simulation
    def run(self, sim, duration: float | None = None, interval: float = 0.05,
            ramp_time: float | None = None) -> OpenLoopRecord:
        """Drive ``sim`` for ``duration`` s (default: the schedule's) in control intervals.

        Each interval k: ``sim.set_drive(*drive_at(k * interval), ramp_time)`` with
        ``ramp_time = min(0.02, interval / 2)`` unless given, then
        ``sim.advance(interval)``.  Returns an :class:`OpenLoopRecord`.
        """
        interval = _positive("interval", interval)
        if duration is None:
            duration = self.duration
            if duration is None:
                raise ValueError(f"duration = None is invalid for {type(self).__name__}: "
                                 "give the run's duration in s (the schedule has no end)")
        duration = _positive("duration", duration)
        ramp = retune_ramp_time(interval, None if ramp_time is None else number(
            "ramp_time", ramp_time, "a finite number >= 0 (s)", lambda v: v >= 0))
        n = max(1, int(round(duration / interval)))
        rows = {k: [] for k in ("t", "ts", "drive", "applied", "v", "out")}
        for k in range(n):
            t = k * interval
            a, f, b = self.drive_at(t)
            before = snapshot(sim)
            sim.set_drive(a, f, b, ramp_time=ramp)
            sim.advance(interval)
            after = snapshot(sim)
            v_m, _ = core.interval_rates(before, after, sim.scene.particle_mass)
            rows["t"].append(t)
            rows["ts"].append(before.time)
            rows["drive"].append((a, f, b))
            rows["applied"].append(sim.drive)
            rows["v"].append(v_m)
            rows["out"].append(after.n_discharged - before.n_discharged)
        return OpenLoopRecord(np.array(rows["t"]), np.array(rows["ts"]), np.array(rows["drive"]),
                              np.array(rows["applied"]), np.array(rows["v"]),
                              np.array(rows["out"], dtype=np.int64),
                              meta={"policy": repr(self), "interval": interval, "ramp_time": ramp})

    # ----------------------------------------------------------- env
    def bind(self, env) -> "OpenLoopPolicy":
        """Take the action ranges, drive limits and angle of ``env`` for :meth:`action_at`."""
        cfg = env_config(env)
        self._check_angle(cfg)
        self._ranges = (cfg.amplitude_range, cfg.frequency_range)
        self._limits = (cfg.max_acceleration, cfg.max_stroke)
        self._interval = cfg.control_interval
        return self

    def action_at(self, t: float) -> np.ndarray:
        """The env action (float64, shape (2,)) whose drive is ``drive_at(t)``.

        Uses the ranges of the env given to :meth:`bind` (default: the env's
        default ranges).  Sets ``out_of_range`` and warns when the drive cannot be
        reached (outside the ranges, or amplitude cut by a drive limit).
        """
        a, f, _b = self.drive_at(t)
        action, ok = drive_to_action(a, f, *self._ranges)
        max_acc, max_stroke = self._limits
        if a > amplitude_cap(f, max_acc, max_stroke) * (1 + 1e-12):
            ok = False
        self.out_of_range = not ok
        if not ok:
            self.n_out_of_range += 1
            (a_lo, a_hi), (f_lo, f_hi) = self._ranges
            warnings.warn(f"{type(self).__name__} wants a = {a:.4g} m, f = {f:.4g} Hz at "
                          f"t = {t:.4g} s, outside the env's reach (amplitude_range = "
                          f"({a_lo:g}, {a_hi:g}) m, frequency_range = ({f_lo:g}, {f_hi:g}) Hz, "
                          f"max_acceleration = {max_acc}, max_stroke = {max_stroke}); "
                          "the action is clipped", OpenLoopRangeWarning, stacklevel=3)
        return action

    def reset(self, obs, info, env) -> None:
        """Controller protocol: bind to ``env`` and restart the schedule's clock at 0."""
        self.bind(env)
        self.k = 0

    def act(self, obs, info) -> np.ndarray:
        """Controller protocol: the action of the next interval, t = k * control_interval."""
        if self._interval is None:
            raise RuntimeError(f"{type(self).__name__}.act() called before reset(obs, info, env)")
        t = self.time
        self.k += 1
        return self.action_at(t)

    @property
    def time(self) -> float:
        """Schedule time of the next :meth:`act` (completed intervals * control_interval)."""
        return self.k * (self._interval or 0.0)

    def intervals(self, control_interval: float) -> int:
        """The schedule's ``duration`` in control intervals (at least 1)."""
        if self.duration is None:
            raise ValueError(f"{type(self).__name__} has no duration: give the number of steps")
        return max(1, int(round(self.duration / _positive("control_interval", control_interval))))

    def _check_angle(self, cfg) -> None:
        if abs(cfg.angle_deg - self.angle_deg) > 1e-9:
            raise ValueError(f"{type(self).__name__} has angle_deg = {self.angle_deg:g} but the "
                             f"env drives at angle_deg = {cfg.angle_deg:g} (fixed per env, not "
                             "an action): make the env with angle_deg="
                             f"{self.angle_deg:g} or the policy with angle_deg={cfg.angle_deg:g}")


def env_config(env):
    """The :class:`vibrogym.env.task.EnvConfig` of a conveyor env (wrapped or not)."""
    cfg = getattr(getattr(env, "unwrapped", env), "cfg", None)
    if cfg is None:
        invalid("env", env, "a vibrogym conveyor env (VibroConveyor-v0 or "
                "VibroConveyorThroughput-v0)")
    return cfg


def announced_setpoint(obs, env) -> float:
    """The setpoint (m/s) the env announces in ``obs`` for the next interval."""
    base = getattr(env, "unwrapped", env)
    names = getattr(base, "obs_names", ())
    if "setpoint" not in names:
        invalid("env", env, "a setpoint-task env (VibroConveyor-v0): its observation has "
                "no setpoint")
    return float(obs[names.index("setpoint")]) * base.scales.velocity


class ConstantDrive(OpenLoopPolicy):
    """One drive for ever: amplitude (m), frequency (Hz), drive angle (deg)."""

    def __init__(self, amplitude: float, frequency: float, angle_deg: float = 30.0):
        super().__init__()
        self.amplitude = _amplitude("amplitude", amplitude)
        self.frequency = _frequency("frequency", frequency)
        self.angle_deg = _angle(angle_deg)
        self.duration = None

    def _params(self):
        return dict(amplitude=self.amplitude, frequency=self.frequency, angle_deg=self.angle_deg)

    def drive_at(self, t):
        return self.amplitude, self.frequency, self.angle_deg


def _level(t: float, hold_time: float, n: int) -> int:
    """Index of the level in force at t (levels of ``hold_time``; the last one holds on)."""
    k = math.floor(max(t, 0.0) / hold_time * (1.0 + _LEVEL_TOL) + _LEVEL_TOL)
    return min(int(k), n - 1)


class AmplitudeStaircase(OpenLoopPolicy):
    """Amplitudes (m) held ``hold_time`` s each, in order, at one frequency (Hz).

    ``duration`` = len(amplitudes) * hold_time; after it the last level holds.
    """

    def __init__(self, amplitudes, frequency: float, hold_time: float, angle_deg: float = 30.0):
        super().__init__()
        self.amplitudes = _levels("amplitudes", amplitudes, _amplitude)
        self.frequency = _frequency("frequency", frequency)
        self.hold_time = _positive("hold_time", hold_time)
        self.angle_deg = _angle(angle_deg)
        self.duration = len(self.amplitudes) * self.hold_time

    def _params(self):
        return dict(amplitudes=list(self.amplitudes), frequency=self.frequency,
                    hold_time=self.hold_time, angle_deg=self.angle_deg)

    def drive_at(self, t):
        a = self.amplitudes[_level(t, self.hold_time, len(self.amplitudes))]
        return a, self.frequency, self.angle_deg


class FrequencyStaircase(OpenLoopPolicy):
    """Frequencies (Hz) held ``hold_time`` s each, in order, at one amplitude (m).

    ``duration`` = len(frequencies) * hold_time; after it the last level holds.
    """

    def __init__(self, frequencies, amplitude: float, hold_time: float, angle_deg: float = 30.0):
        super().__init__()
        self.frequencies = _levels("frequencies", frequencies, _frequency)
        self.amplitude = _amplitude("amplitude", amplitude)
        self.hold_time = _positive("hold_time", hold_time)
        self.angle_deg = _angle(angle_deg)
        self.duration = len(self.frequencies) * self.hold_time

    def _params(self):
        return dict(frequencies=list(self.frequencies), amplitude=self.amplitude,
                    hold_time=self.hold_time, angle_deg=self.angle_deg)

    def drive_at(self, t):
        f = self.frequencies[_level(t, self.hold_time, len(self.frequencies))]
        return self.amplitude, f, self.angle_deg


class Chirp(OpenLoopPolicy):
    """Slow linear chirp: f(t) = f_start + (f_end - f_start) t / duration at one amplitude.

    f holds at f_end after ``duration``.  Meant to be slow (many drive periods per
    control interval and a small change of f per interval) so that each interval
    is close to the steady state at its frequency.
    """

    def __init__(self, f_start: float, f_end: float, duration: float, amplitude: float,
                 angle_deg: float = 30.0):
        super().__init__()
        self.f_start = _frequency("f_start", f_start)
        self.f_end = _frequency("f_end", f_end)
        self.duration = _positive("duration", duration)
        self.amplitude = _amplitude("amplitude", amplitude)
        self.angle_deg = _angle(angle_deg)

    def _params(self):
        return dict(f_start=self.f_start, f_end=self.f_end, duration=self.duration,
                    amplitude=self.amplitude, angle_deg=self.angle_deg)

    def drive_at(self, t):
        s = min(max(t / self.duration, 0.0), 1.0)
        return self.amplitude, self.f_start + (self.f_end - self.f_start) * s, self.angle_deg


class SetpointLookup:
    """Open-loop reference of the setpoint task: the amplitude a sweep says gives the setpoint.

    ``amplitudes`` (m) and ``velocities`` (V_m, m/s) are a constant-drive sweep at
    ``frequency`` (Hz); the curve is made monotone (running maximum) for the inversion.
    Each interval the controller holds the amplitude for the setpoint the env announces
    (so it follows a step schedule at the step), with no feedback of the measured V_m.
    A :class:`vibrogym.control.Controller`.
    """

    def __init__(self, amplitudes, velocities, frequency: float = 100.0):
        a = np.asarray(_levels("amplitudes", amplitudes, _amplitude))
        v = np.asarray(_levels("velocities", velocities,
                               lambda n, x: number(n, x, "a finite number (m/s)")))
        if a.size != v.size or np.any(np.diff(a) <= 0):
            invalid("amplitudes", amplitudes, "increasing, one per velocity")
        self.amplitudes, self.velocities = a, np.maximum.accumulate(v)
        self.frequency = _frequency("frequency", frequency)
        self.env = None

    def __repr__(self) -> str:
        return f"SetpointLookup({self.amplitudes.size} points, frequency={self.frequency:g})"

    def amplitude_for(self, setpoint: float) -> float:
        """Smallest swept amplitude whose V_m reaches the setpoint (linear between sweep
        points); a setpoint outside the swept V_m range takes the nearest end, with a
        warning."""
        a, v = self.amplitudes, self.velocities
        if not v[0] <= setpoint <= v[-1]:
            warnings.warn(f"setpoint {setpoint * 1e3:.1f} mm/s is outside the swept V_m range "
                          f"{v[0] * 1e3:.1f}..{v[-1] * 1e3:.1f} mm/s: holding the "
                          "nearest end of the sweep", OpenLoopRangeWarning, stacklevel=2)
        k = int(np.searchsorted(v, setpoint))          # first point with v >= setpoint
        if k <= 0:
            return float(a[0])
        if k >= len(v):
            return float(a[-1])
        w = 0.0 if v[k] == v[k - 1] else (setpoint - v[k - 1]) / (v[k] - v[k - 1])
        return float(a[k - 1] + w * (a[k] - a[k - 1]))

    def reset(self, obs, info, env) -> None:
        env_config(env)
        announced_setpoint(obs, env)                   # a setpoint task, or raise now
        self.env = env

    def act(self, obs, info) -> np.ndarray:
        cfg = env_config(self.env)
        action, _ok = drive_to_action(self.amplitude_for(announced_setpoint(obs, self.env)),
                                      self.frequency, cfg.amplitude_range, cfg.frequency_range)
        return action
