"""Rules of the vessel drive that every layer shares: ranges, limits, retuning ramp, angle.

This module owns the numbers and rules a controller, the env and the simulation must agree
on (SI units):

* :data:`DEFAULT_AMPLITUDE_RANGE` (m) and :data:`DEFAULT_FREQUENCY_RANGE` (Hz) -- the env's
  default action box, which open-loop schedules and controllers also default to;
* :func:`amplitude_cap` / :func:`limit_amplitude` -- the drive limits: the peak
  acceleration a (2 pi f)^2 <= ``max_acceleration`` and the peak-to-peak stroke
  2 a <= ``max_stroke`` cap the amplitude at a given frequency;
* :data:`DEFAULT_RAMP_TIME` and :func:`retune_ramp_time` -- retuning follows a smoothstep
  ramp of ``DEFAULT_RAMP_TIME`` (20 ms), or half the control interval when that is shorter;
* :func:`check_angle_deg` -- a drive angle beta to the floor is a finite number of degrees
  in [-90, 90];
* :data:`MIN_STEPS_PER_PERIOD` -- a simulation's time step must resolve its drive: at least
  10 steps per period (f <= 1 / (10 dt)); the envs' frequencies are far below that (a
  resonant tray's natural frequency too);
* :data:`DUTY_RANGE` and :func:`check_duty` -- a resonant drive's duty u is in [0, 1];
* :func:`oscillator_response` -- the steady response of a driven damped oscillator (the
  resonant tray without particles, or with a bed riding on it as a rigid added mass):
  the reference a controller's model and the tests use.
"""
from __future__ import annotations

import math

from . import validation as V

__all__ = ["DEFAULT_AMPLITUDE_RANGE", "DEFAULT_FREQUENCY_RANGE", "DEFAULT_RAMP_TIME",
           "ANGLE_LIMIT_DEG", "MIN_STEPS_PER_PERIOD", "amplitude_cap", "limit_amplitude",
           "retune_ramp_time", "check_angle_deg", "check_limits", "DUTY_RANGE", "check_duty",
           "oscillator_response"]

DEFAULT_AMPLITUDE_RANGE = (2e-5, 3e-4)     # m, env action -1 .. +1
DEFAULT_FREQUENCY_RANGE = (40.0, 120.0)    # Hz, env action -1 .. +1
DEFAULT_RAMP_TIME = 0.02                   # s, amplitude/frequency/angle retuning ramp
ANGLE_LIMIT_DEG = 90.0                     # |beta| <= this
MIN_STEPS_PER_PERIOD = 10                  # time steps per drive period, at least
DUTY_RANGE = (0.0, 1.0)                    # resonant drive: duty u (-)


def check_angle_deg(name: str, value) -> float:
    """A drive angle (deg) in [-90, 90]; ``ValueError`` naming ``name`` otherwise."""
    return V.number(name, value, f"a finite number in [-{ANGLE_LIMIT_DEG:g}, "
                                 f"{ANGLE_LIMIT_DEG:g}] (deg)",
                    lambda v: abs(v) <= ANGLE_LIMIT_DEG)


def check_limits(max_acceleration, max_stroke) -> tuple[float | None, float | None]:
    """Validated drive limits: each None (no limit) or a finite number > 0."""
    return (V.number("max_acceleration", max_acceleration,
                     "None or a finite number > 0 (m/s^2)", lambda v: v > 0, none_ok=True),
            V.number("max_stroke", max_stroke, "None or a finite number > 0 (m, peak-to-peak)",
                     lambda v: v > 0, none_ok=True))


def amplitude_cap(frequency: float, max_acceleration: float | None = None,
                  max_stroke: float | None = None) -> float:
    """The largest amplitude (m) the drive limits allow at ``frequency`` (Hz); inf if none."""
    cap = math.inf
    if max_acceleration is not None:
        cap = min(cap, max_acceleration / (2.0 * math.pi * frequency) ** 2)
    if max_stroke is not None:
        cap = min(cap, 0.5 * max_stroke)
    return cap


def limit_amplitude(amplitude: float, frequency: float, max_acceleration: float | None = None,
                    max_stroke: float | None = None) -> float:
    """``amplitude`` (m) scaled down to the drive limits at ``frequency`` (Hz)."""
    return min(amplitude, amplitude_cap(frequency, max_acceleration, max_stroke))


def retune_ramp_time(control_interval: float, ramp_time: float | None = None) -> float:
    """The retuning ramp (s) for a control interval: ``ramp_time`` if given, else
    min(:data:`DEFAULT_RAMP_TIME`, control_interval / 2)."""
    return min(DEFAULT_RAMP_TIME, 0.5 * control_interval) if ramp_time is None else ramp_time


def check_duty(name: str, value) -> float:
    """A resonant drive's duty in [0, 1]; ``ValueError`` naming ``name`` otherwise."""
    return V.number(name, value, "a finite number in [0, 1] (duty)",
                    lambda v: DUTY_RANGE[0] <= v <= DUTY_RANGE[1])


def oscillator_response(mass: float, stiffness: float, damping: float, force: float,
                        frequency: float) -> tuple[float, float]:
    """Steady amplitude (m) and lag (rad) of m s'' + c s' + k s = F sin(2 pi f t):
    A = F / sqrt((k - m w^2)^2 + (c w)^2), lag = atan2(c w, k - m w^2) (s lags the force)."""
    w = 2.0 * math.pi * frequency
    re = stiffness - mass * w * w
    im = damping * w
    return force / math.hypot(re, im), math.atan2(im, re)
