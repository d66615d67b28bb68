"""Reference and oracle controllers of ``VibroResonantDrive-v0`` (K-Tron-style two loops).

* **Velocity loop (outer PI).**  A* = A_ff(V*) + Kv e + I_v, I_v += Kv dt / tau_v e, with
  e = V* - V_meas (the task's camera velocity: delayed and noisy), A_ff(V) = a0 + s_a V
  (the nominal bed's measured map at its resonance, docs/tasks.md) and A* clamped to
  [0, ``a_safe``] (anti-windup: the integral is held so that A* stays inside).
* **Amplitude loop (inner PI).**  u = A* / G0 + I_a + Ka (A* - A), I_a += Ki (A* - A) / G0,
  A the accelerometer's amplitude (last whole period), G0 the loaded tray's gain at
  resonance (m per unit duty, nameplate estimate); u clamped to [0, 1] with the integral
  held inside; the duty rises by at most ``du_max`` per interval (the tray's envelope
  builds up over tau = 2 m_t / c, 0.064 s) and the integral is frozen while it does
  (conditional integration: no start-up windup).  A measured amplitude above ``0.8 a_max``
  cuts the duty at once; :meth:`ResonantCascade.interlock` keeps a layer on top (a
  learned residual) from overriding that cut.
* **Frequency loop (slow, phase-locked).**  f += -Kf (phi - pi / 2), phi the measured lag of
  the tray behind the force: it drives the phase to 90 deg, the loaded resonance, which
  moves with the bed's effective mass (amplitude-dependent), the stiffness drift and the
  plant; only while A > ``phase_min_amplitude`` (the phase of a still tray is noise).

The **oracle** (:func:`oracle`) is the same controller given the true plant: the true
conveying velocity of the last interval (``info["conveying_velocity"]``, no delay or
noise), the true amplitude and phase (``Simulation.tray_amplitude`` / ``tray_phase``), and
the duty feed-forward scaled by the true force-gain factor (mains sag,
``info["force_gain_factor"]``).  Both are :class:`vibrogym.control.Controller` s.  SI units.
"""
from __future__ import annotations

import math

import numpy as np

from agents.open_loop import env_config

__all__ = ["ResonantCascade", "reference", "oracle", "CONSTANT_ACTIONS"]

# constant-policy candidates (duty, frequency in Hz): the best-constant search's grid
CONSTANT_DRIVES = tuple((u, f) for u in (0.3, 0.4, 0.5, 0.6) for f in (96.0, 100.0, 104.0))


def drive_action(duty: float, frequency: float, frequency_range) -> np.ndarray:
    """The env action of a resonant drive (duty in [0, 1], frequency in Hz)."""
    lo, hi = frequency_range
    return np.array([2.0 * duty - 1.0, 2.0 * (frequency - lo) / (hi - lo) - 1.0],
                    dtype=np.float32)


CONSTANT_ACTIONS = tuple(tuple(float(x) for x in drive_action(u, f, (80.0, 120.0)))
                         for u, f in CONSTANT_DRIVES)


class ResonantCascade:
    """Velocity PI -> amplitude PI -> duty, with a phase-locked frequency loop (module
    docstring).  ``true_plant``: the oracle's measurements (true V, amplitude, phase, sag)."""

    def __init__(self, kv: float = 1.0e-3, tau_v: float = 0.4, a0: float = 0.03e-3,
                 s_a: float = 1.7e-3, g0: float = 0.4e-3, ka: float = 0.3, ki: float = 0.4,
                 kf: float = 0.4, f0: float = 100.0, a_safe: float = 0.22e-3,
                 du_max: float = 0.1,
                 phase_min_amplitude: float = 0.03e-3, true_plant: bool = False):
        self.kv, self.tau_v, self.a0, self.s_a = float(kv), float(tau_v), float(a0), float(s_a)
        self.g0, self.ka, self.ki, self.kf = float(g0), float(ka), float(ki), float(kf)
        self.f0, self.a_safe, self.du_max = float(f0), float(a_safe), float(du_max)
        self.phase_min_amplitude = float(phase_min_amplitude)
        self.true_plant = bool(true_plant)
        self.env = None

    def __repr__(self) -> str:
        name = "oracle" if self.true_plant else "reference"
        return (f"ResonantCascade({name}, kv={self.kv:.3g}, tau_v={self.tau_v:.3g}, "
                f"ki={self.ki:.3g}, kf={self.kf:.3g})")

    def reset(self, obs, info, env) -> None:
        cfg = env_config(env)
        if cfg.task != "resonant_drive":
            raise ValueError("ResonantCascade needs a resonant_drive env (VibroResonantDrive-v0)")
        u = env.unwrapped
        self.env, self.cfg, self.u = env, cfg, u
        self.names = list(u.obs_names)
        self.sensors = cfg.obs_mode == "sensors"
        self.dt = cfg.control_interval
        self.a_max = cfg.task_options.a_max
        self.v_scale = cfg.velocity_scale
        self.p_scale = None
        self.i_v = 0.0
        self.i_a = 0.0
        self.f = self.f0
        self.duty = 0.0
        self.gain = 1.0
        self.near_stroke = False
        self.applied_duty = 0.0

    def _measure(self, obs, info) -> tuple[float, float, float, float]:
        """(V, V*, A, phi) in m/s, m, rad."""
        obs = np.asarray(obs, dtype=float)
        ix = self.names.index
        v_set = obs[ix("setpoint")] * self.v_scale
        sim = self.u.sim
        if self.true_plant:
            v = float(info.get("conveying_velocity", 0.0))
            a, phi = sim.tray_amplitude, sim.tray_phase
            a = 0.0 if not math.isfinite(a) else a
            phi = 0.0 if not math.isfinite(phi) else phi
            self.gain = float(info.get("force_gain_factor", self.gain))
            return v, v_set, a, phi
        lo, hi = self.cfg.amplitude_range
        if self.sensors:
            v = obs[ix("camera_velocity")] * self.v_scale
            a = lo + 0.5 * (obs[ix("amplitude")] + 1.0) * (hi - lo)
            phi = obs[ix("tray_phase")] * math.pi
        else:                    # privileged: V_m, amplitude in the observation; phase from info
            v = obs[ix("conveying_velocity")] * self.v_scale
            a = lo + 0.5 * (obs[ix("amplitude")] + 1.0) * (hi - lo)
            phi = float(info.get("tray_phase", 0.0))
        if "amplitude" not in info:          # the reset's info: the tray is at rest
            a, phi = 0.0, 0.0
        return float(v), float(v_set), float(a), float(phi)

    def act(self, obs, info) -> np.ndarray:
        if self.env is None:
            raise RuntimeError("ResonantCascade.act() called before reset(obs, info, env)")
        v, v_set, a, phi = self._measure(obs, info)
        # velocity PI -> amplitude setpoint, anti-windup inside [0, a_safe]
        e = v_set - v
        a_ff = self.a0 + self.s_a * v_set
        self.i_v += self.kv * self.dt / self.tau_v * e
        self.i_v = float(np.clip(self.i_v, -a_ff - self.kv * e, self.a_safe - a_ff - self.kv * e))
        a_set = float(np.clip(a_ff + self.kv * e + self.i_v, 0.0, self.a_safe))
        # amplitude PI -> duty (the feed-forward divided by the force-gain factor)
        ea = a_set - a
        u_ff = a_set / (self.g0 * self.gain)
        p = self.ka * ea / self.g0
        u_new = u_ff + p + self.i_a + self.ki * ea / self.g0
        if u_new <= self.duty + self.du_max:     # conditional integration: not while the
            self.i_a += self.ki * ea / self.g0   # duty is rate-limited (the tray builds up)
        self.i_a = float(np.clip(self.i_a, -u_ff - p, 1.0 - u_ff - p))
        duty = float(np.clip(u_ff + p + self.i_a, 0.0, min(1.0, self.duty + self.du_max)))
        self.near_stroke = a > min(self.a_safe, 0.8 * self.a_max)
        if a > 0.8 * self.a_max:                     # about to strike: cut at once, integral with it
            duty = min(duty, self.duty * 0.7 * self.a_max / a)
            self.i_a = duty - u_ff - p
        # phase-locked frequency loop: lag -> pi / 2
        if a > self.phase_min_amplitude:
            self.f -= self.kf * (phi - 0.5 * math.pi)
        lo, hi = self.cfg.frequency_range
        self.f = float(np.clip(self.f, lo, hi))
        self.duty = duty
        lo, hi = self.cfg.frequency_range
        return np.array([2.0 * duty - 1.0, 2.0 * (self.f - lo) / (hi - lo) - 1.0],
                        dtype=np.float32)


    def interlock(self, action) -> np.ndarray:
        """The over-stroke interlock for a layer on top of this controller (a residual,
        ``agents/residual.py``): while the amplitude the last :meth:`act` measured is above
        the cascade's own ceiling (``a_safe``, and at most the cut's 0.8 ``a_max``), the
        duty applied is at most the cascade's, so no correction can drive the stroke
        higher or override the cut; and the applied duty rises by at most ``du_max`` per
        interval (the cascade's slew limit: the tray's envelope builds up over 0.064 s, so
        a faster rise overshoots before a measured amplitude can show it)."""
        action = np.array(action, dtype=np.float64)
        duty = 0.5 * (action[0] + 1.0)
        duty = min(duty, self.applied_duty + self.du_max)   # the cascade's own slew limit
        if self.near_stroke:
            duty = min(duty, self.duty)
        self.applied_duty = duty
        action[0] = 2.0 * duty - 1.0
        return action


def reference(env_id: str = "VibroResonantDrive-v0", difficulty=None, plant_split=None,
              **kwargs) -> ResonantCascade:
    """The shipped reference (J_ref): the cascade on the plant's sensors."""
    return ResonantCascade(**kwargs)


def oracle(env_id: str = "VibroResonantDrive-v0", difficulty=None, plant_split=None,
           **kwargs) -> ResonantCascade:
    """The reference given the true plant (true V, amplitude, phase and mains sag)."""
    return ResonantCascade(true_plant=True, **kwargs)
