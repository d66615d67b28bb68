"""Reference controller of ``VibroFeedRate-v0``: PI on the scale-derived mass flow plus a
lookup feed-forward (the "gravimetric mode" of a loss-in-weight feeder, run gain-on-weight).

* **Flow estimate.**  Each step the controller takes the scale's held sample W_k (kg, the
  env's ``info["scale_reading"]``, the newest entry of the observation's scale history),
  keeps the cumulative mass C_k = W_k + offset, and estimates the flow as the least-squares
  slope of C over the last ``window`` s.  **Tare handling:** a drop of the reading by more
  than ``tare_threshold`` (kg) and by more than ``tare_fraction`` of the previous reading
  is a tare (a tare empties the scale: the reading falls to about 0): the previous reading
  is added to the offset, so C stays continuous (what landed in the tare's interval is in
  W_k).  The relative condition keeps the scale's noise from faking tares: with an
  absolute threshold of 3 g alone, a scale of 2 g noise (sd) faked 9 tares in a 30 s
  episode and the loop ran away (docs/tasks.md, VibroFeedRate-v0).
* **Feed-forward.**  a_ff(Q*) interpolates ``lookup`` (pairs (Q kg/s, amplitude m) at
  ``frequency``), by default the default feeder's measured flow (docs/tasks.md).
* **PI.**  a = sat(a_ff(Q*) + Kc e + I), I += Kc dt / tau_I e with e = Q* - Q_est; the
  integral is clamped so that a stays in the amplitude range (anti-windup) and held at 0
  until ``start_mass`` (kg) has reached the scale (the episode starts with a part-filled
  trough; its start-up delay would wind the integral up).

The setpoint is the observation's ``setpoint`` entry (times the task's flow scale).  A
:class:`vibrogym.control.Controller`.  SI units.
"""
from __future__ import annotations

from collections import deque

import numpy as np

from agents.open_loop import drive_to_action, env_config

# default feeder (envs/feeder.toml, fast preset), 100 Hz, 30 deg: steady discharge (kg/s)
# at amplitude (m), the mean over 8-20 s of a constant drive, seed 0, hopper topped up
# (docs/tasks.md)
DEFAULT_LOOKUP = ((0.0030, 3.0e-5), (0.0212, 4.5e-5), (0.0419, 6.0e-5), (0.0505, 7.0e-5),
                  (0.0636, 8.0e-5), (0.0787, 9.0e-5), (0.0878, 1.0e-4), (0.1115, 1.2e-4),
                  (0.1358, 1.5e-4), (0.1731, 2.0e-4))


class FeedRatePI:
    """PI + lookup feed-forward on the scale-derived flow (see the module docstring)."""

    def __init__(self, kc: float = 4.0e-4, tau_i: float = 1.5, frequency: float = 100.0,
                 lookup=DEFAULT_LOOKUP, window: float = 1.0, tare_threshold: float = 3e-3,
                 feed_forward: bool = True, start_mass: float = 0.02,
                 tare_fraction: float = 0.5):
        self.kc, self.tau_i, self.frequency = float(kc), float(tau_i), float(frequency)
        q, a = np.asarray(lookup, dtype=float).T
        if np.any(np.diff(q) <= 0):
            raise ValueError("lookup must have increasing flows")
        self.lookup_q, self.lookup_a = q, a
        self.window, self.tare_threshold = float(window), float(tare_threshold)
        self.tare_fraction = float(tare_fraction)
        if not 0.0 <= self.tare_fraction < 1.0:
            raise ValueError(f"tare_fraction = {tare_fraction!r} is invalid: a number in [0, 1)")
        self.feed_forward = bool(feed_forward)
        self.start_mass = float(start_mass)
        self.env = None

    def __repr__(self) -> str:
        return (f"FeedRatePI(kc={self.kc:.3g}, tau_i={self.tau_i:.3g}, "
                f"frequency={self.frequency:g}, feed_forward={self.feed_forward})")

    def reset(self, obs, info, env) -> None:
        cfg = env_config(env)
        if cfg.task != "feed_rate":
            raise ValueError("FeedRatePI needs a feed_rate env (VibroFeedRate-v0)")
        u = env.unwrapped
        self.env, self.cfg = env, cfg
        self.dt = cfg.control_interval
        self.i_setpoint = list(u.obs_names).index("setpoint")
        self.flow_scale = cfg.feed_rate.flow_scale
        self.integral = 0.0
        self.offset = 0.0
        self.last_reading = float(info.get("scale_reading", 0.0))
        self.mass = deque([self.last_reading], maxlen=max(2, int(round(self.window / self.dt)) + 1))
        self.flow = 0.0
        self.tares = 0
        self.started = False

    def measure(self, info) -> None:
        """Update the flow estimate from a step's info (the scale reading; tares)."""
        w = float(info.get("scale_reading", 0.0))
        drop = self.last_reading - w
        if drop > self.tare_threshold and drop > self.tare_fraction * self.last_reading:
            # a tare (the scale emptied): keep C continuous
            self.offset += self.last_reading
            self.tares += 1
        self.last_reading = w
        self.started = self.started or w + self.offset > self.start_mass
        self.mass.append(w + self.offset)
        c = np.asarray(self.mass)
        if c.size >= 3:
            t = np.arange(c.size) * self.dt
            self.flow = float(np.polyfit(t, c, 1)[0])

    def act(self, obs, info) -> np.ndarray:
        if self.env is None:
            raise RuntimeError("FeedRatePI.act() called before reset(obs, info, env)")
        if "mass_flow" in info:                 # a step's info (not the reset's)
            self.measure(info)
        q_set = float(obs[self.i_setpoint]) * self.flow_scale
        a_lo, a_hi = self.cfg.amplitude_range
        a_ff = float(np.interp(q_set, self.lookup_q, self.lookup_a)) if self.feed_forward \
            else a_lo
        e = q_set - self.flow
        if self.started:          # start-up: no integral action before material reaches the scale
            self.integral += self.kc * self.dt / self.tau_i * e
        # anti-windup: the integral keeps the output inside the amplitude range
        self.integral = float(np.clip(self.integral, a_lo - a_ff - self.kc * e,
                                      a_hi - a_ff - self.kc * e))
        a = float(np.clip(a_ff + self.kc * e + self.integral, a_lo, a_hi))
        action, _ = drive_to_action(a, self.frequency, self.cfg.amplitude_range,
                                    self.cfg.frequency_range)
        return action
