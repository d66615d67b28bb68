"""A classical PI controller of the conveying velocity through the drive amplitude.

This module owns the feedback baseline of the setpoint task: a discrete PI law on
the measured V_m of each control interval acting on the amplitude (frequency fixed),
with anti-windup and the drive limits respected, plus the documented tuning
procedure:

1. **Step test** (:func:`step_test`): hold amplitude a0 for a while, step to a1,
   record V_m per control interval (the env's ``info["conveying_velocity"]``).
2. **Identify** a first-order-plus-dead-time model (:func:`identify_fopdt`): process
   gain K = dV/da (m/s per m), time constant tau (s, 63 % rise) and dead time theta
   (s, first interval that moved more than 10 % of the step).
3. **SIMC rules** (Skogestad, J. Process Control 13 (2003) 291-309;
   :func:`simc_gains`): Kc = tau / (K (tau_c + theta)), tau_I = min(tau, 4 (tau_c + theta)),
   with the closed-loop time constant tau_c = max(theta, one control interval)
   ("tight" SIMC tuning).

The law (velocity form, so anti-windup is natural): each interval,
``a_k = sat(a_{k-1} + Kc (e_k - e_{k-1}) + Kc dt / tau_I e_k)`` with ``sat`` the
amplitude range and the drive limits (max acceleration a (2 pi f)^2, max stroke 2a);
when the output saturates the integral stops growing (the velocity form holds the
last achievable value), so leaving saturation is immediate.  SI units.

On an env the controller is a :class:`vibrogym.control.Controller`; episodes run with
:func:`vibrogym.control.run_episode` (``run_episode(env, pi, seed=1, record=...)``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from agents.open_loop import AmplitudeStaircase, announced_setpoint, drive_to_action, env_config
from vibrogym.control import run_episode
from vibrogym.drive_rules import DEFAULT_AMPLITUDE_RANGE, DEFAULT_FREQUENCY_RANGE, amplitude_cap
from vibrogym.validation import integer, invalid, number, number_pair


@dataclass(frozen=True)
class FOPDT:
    """First-order-plus-dead-time model of V_m (m/s) against amplitude (m)."""
    gain: float          # (m/s) per m
    time_constant: float  # s
    dead_time: float     # s


def simc_gains(model: FOPDT, interval: float, tau_c: float | None = None) -> tuple[float, float]:
    """SIMC PI gains (Kc in m per (m/s), tau_I in s) for ``model`` sampled every ``interval`` s."""
    if model.gain <= 0 or model.time_constant <= 0:
        invalid("model", model, "a FOPDT with gain and time constant > 0")
    tau_c = max(model.dead_time, interval) if tau_c is None else tau_c
    kc = model.time_constant / (model.gain * (tau_c + model.dead_time))
    tau_i = min(model.time_constant, 4.0 * (tau_c + model.dead_time))
    return kc, tau_i


def identify_fopdt(velocities, interval: float, k_step: int, a0: float, a1: float) -> FOPDT:
    """Fit K, tau, theta to a step response sampled once per control interval.

    ``velocities[k]`` is V_m (m/s) over interval k; the amplitude changed from a0
    to a1 (m) at the start of interval ``k_step``.  The level before the step is
    the mean of the second half of the intervals before it, the final level the
    mean of the last third after it.  With t10 and t63 the mid-times of the first
    intervals past 10 % and 63.2 % of the change, tau = (t63 - t10) / 0.895 and
    theta = t63 - tau (a FOPDT's two crossings); tau is at least half an interval
    (V_m is an interval average, a faster response is not resolved).
    """
    v = np.asarray(velocities, dtype=float)
    integer("k_step", k_step, f"an integer in [2, {v.size - 3}] (>= 2 intervals before the "
            "step and >= 3 after it)", lambda k: 2 <= k <= v.size - 3)
    y0 = float(v[k_step // 2:k_step].mean())
    after = v[k_step:]
    y1 = float(after[-max(1, after.size // 3):].mean())
    change = y1 - y0
    if change == 0.0 or a1 == a0:
        raise ValueError("the step produced no change of V_m; use a larger amplitude step")
    frac = (after - y0) / change
    # interval averages stand for their mid-times; a FOPDT reaches 10 % at
    # theta + 0.105 tau and 63.2 % at theta + tau
    t10 = (int(np.argmax(frac >= 0.1)) + 0.5) * interval
    t63 = (int(np.argmax(frac >= 0.632)) + 0.5) * interval
    tau = max((t63 - t10) / (1.0 - math.log(1.0 / 0.9)), 0.5 * interval)
    theta = max(t63 - tau, 0.0)
    return FOPDT(change / (a1 - a0), float(tau), float(theta))


class PIController:
    """PI on V_m through the amplitude; frequency fixed.  A :class:`vibrogym.control.Controller`
    of ``VibroConveyor-v0``.

    On an env, :meth:`reset` takes the env's control interval, action ranges and drive
    limits (they override the constructor's, which serve :meth:`update` without an env);
    each :meth:`act` after the first updates the law with the V_m measured over the last
    interval (``info["conveying_velocity"]``) against the setpoint the env announces for
    the next one, and returns the action of the new amplitude.
    """

    def __init__(self, kc: float, tau_i: float, frequency: float, interval: float | None = None,
                 amplitude_range=DEFAULT_AMPLITUDE_RANGE,
                 frequency_range=DEFAULT_FREQUENCY_RANGE,
                 initial_amplitude: float | None = None, max_acceleration: float | None = None,
                 max_stroke: float | None = None):
        positive = "a finite number > 0"
        self.kc = number("kc", kc, positive, lambda v: v > 0)
        self.tau_i = number("tau_i", tau_i, positive, lambda v: v > 0)
        self.frequency = number("frequency", frequency, positive + " (Hz)", lambda v: v > 0)
        self.interval = number("interval", interval, "None or " + positive + " (s)",
                               lambda v: v > 0, none_ok=True)
        self.amplitude_range = number_pair("amplitude_range", amplitude_range,
                                           "(low, high) in m with 0 <= low < high",
                                           lambda lo, hi: lo >= 0)
        self.frequency_range = number_pair("frequency_range", frequency_range,
                                           "(low, high) in Hz with 0 < low < high",
                                           lambda lo, hi: lo > 0)
        self.max_acceleration = number("max_acceleration", max_acceleration,
                                       "None or " + positive, lambda v: v > 0, none_ok=True)
        self.max_stroke = number("max_stroke", max_stroke, "None or " + positive,
                                 lambda v: v > 0, none_ok=True)
        self.initial_amplitude = number("initial_amplitude", initial_amplitude,
                                        "None or a finite number >= 0 (m)", lambda v: v >= 0,
                                        none_ok=True)
        self.env = None
        self.restart()

    def __repr__(self) -> str:
        return f"PIController(kc={self.kc:.3g}, tau_i={self.tau_i:.3g}, frequency={self.frequency:g})"

    def restart(self) -> None:
        """Back to the initial amplitude, with no error history."""
        lo, _hi = self.amplitude_range
        self.amplitude = self.initial_amplitude if self.initial_amplitude is not None else lo
        self._last_error = None
        self._measured = False
        self.saturated = False

    def reset(self, obs, info, env) -> None:
        """Controller protocol: bind to ``env`` (interval, ranges, limits) and restart."""
        cfg = env_config(env)
        announced_setpoint(obs, env)                   # a setpoint task, or raise now
        self.interval = cfg.control_interval
        self.amplitude_range, self.frequency_range = cfg.amplitude_range, cfg.frequency_range
        self.max_acceleration, self.max_stroke = cfg.max_acceleration, cfg.max_stroke
        self.env = env
        self.restart()

    def act(self, obs, info) -> np.ndarray:
        """Controller protocol: update on the last interval's V_m (not on the first step)."""
        if self.env is None:
            raise RuntimeError("PIController.act() called before reset(obs, info, env)")
        if self._measured:
            self.update(announced_setpoint(obs, self.env), info["conveying_velocity"])
        self._measured = True
        return self.action()

    def _limit(self, a: float) -> float:
        lo, hi = self.amplitude_range
        hi = min(hi, amplitude_cap(self.frequency, self.max_acceleration, self.max_stroke))
        self.saturated = a <= lo or a >= hi
        return min(max(a, lo), hi)

    def update(self, setpoint: float, measured: float) -> float:
        """One control interval: returns the amplitude (m) for the next interval."""
        if self.interval is None:
            raise RuntimeError("PIController.update() needs the control interval: give "
                               "interval= or reset(obs, info, env) on an env first")
        error = setpoint - measured
        previous = error if self._last_error is None else self._last_error
        step = self.kc * (error - previous) + self.kc * self.interval / self.tau_i * error
        self.amplitude = self._limit(self.amplitude + step)
        self._last_error = error
        return self.amplitude

    def action(self) -> np.ndarray:
        """The env action of the current amplitude and the fixed frequency."""
        act, _ = drive_to_action(self.amplitude, self.frequency, self.amplitude_range,
                                 self.frequency_range)
        return act


def step_test(env, a0: float, a1: float, frequency: float, k_step: int, n_intervals: int,
              seed: int = 0) -> np.ndarray:
    """Open-loop amplitude step a0 -> a1 (m) at interval ``k_step``; returns V_m per interval."""
    cfg = env_config(env)
    k_step = integer("k_step", k_step, "an integer >= 1", lambda v: v >= 1)
    stairs = AmplitudeStaircase([a0, a1], frequency, hold_time=k_step * cfg.control_interval,
                                angle_deg=cfg.angle_deg)
    ep = run_episode(env, stairs, seed=seed, max_steps=n_intervals,
                     record=("conveying_velocity",))
    return ep.info["conveying_velocity"]


def tune_on_env(env, a0: float, a1: float, frequency: float, k_step: int = 30,
                n_intervals: int = 80, seed: int = 0):
    """The documented procedure: step test -> FOPDT -> SIMC.  Returns (model, kc, tau_i)."""
    interval = env_config(env).control_interval
    vm = step_test(env, a0, a1, frequency, k_step, n_intervals, seed)
    model = identify_fopdt(vm, interval, k_step, a0, a1)
    kc, tau_i = simc_gains(model, interval)
    return model, kc, tau_i
