"""The drive of the conveyor envs: kinematic (amplitude, frequency) or a resonant tray.

This module owns how a mapped action (:func:`vibrogym.env.task.map_action`) reaches the
simulation, for both drive models of :class:`vibrogym.Scene`, shared by the single and
the native vector env:

* kinematic drive (``drive_model = "kinematic"``): ``Simulation.set_drive(a, f)``; the
  drive limits have already scaled the commanded amplitude (``map_action``);
* resonant tray (``drive_model = "resonant"``): ``Simulation.set_drive_resonant(u, f)``
  with the duty u through a **stroke limiter** (:class:`StrokeLimiter`), as real drive
  controllers have: ``max_acceleration`` and ``max_stroke`` act on the tray's *measured*
  amplitude A (``Simulation.tray_amplitude``, the last whole period), not on a command.

SI units (m, Hz, s; duty and gain dimensionless).
"""
from __future__ import annotations

import math
from dataclasses import replace

from ..drive_rules import amplitude_cap, oscillator_response
from ..plant.sensors import drive_power, tray_amplitude, tray_phase
from .task import DriveCommand

__all__ = ["StrokeLimiter", "apply_drive", "measured_command", "drive_info"]


class StrokeLimiter:
    """The resonant drive's stroke limiter of one episode (see the module docstring).

    It keeps the tray's measured amplitude A at the cap = ``drive_rules.amplitude_cap(f,
    max_acceleration, max_stroke)`` by bounding the duty with the tray's *gain* G(f) (m per
    unit duty in steady state): u = min(u_requested, cap / G(f)).  G(f) = rho G_0(f), with
    G_0 the empty tray's steady response at duty 1 (``drive_rules.oscillator_response``
    with the scene's tray fields: the controller's nameplate model) and rho the load
    factor it measures: after each interval, with A (``Simulation.tray_amplitude``, the
    last whole period; NaN before the first: no update) and the duty u' applied over that
    interval, the first-order envelope A_k = e A_(k-1) + (1 - e) G u' (e = exp(-T / tau),
    T the control interval, tau = 2 m_t / c the empty tray's envelope time) gives
    G = (A_k - e A_(k-1)) / ((1 - e) u'), and rho moves half way to G / G_0.  In steady
    state this is the duty scaled down by cap / A; the model lets it act before the
    response has built up (tau = 0.064 s by default, longer than a control interval), so
    A approaches the cap without the overshoot a memoryless cut u_req cap / A (which
    settles at sqrt(A_full cap), above the cap) or a pure integral rule would have.
    Without limits (cap = inf) the duty is never cut.  rho starts at 1 (the empty tray:
    the bed only lowers the response near resonance, so the first interval is cut
    conservatively).
    """

    def __init__(self, scene, control_interval: float):
        self.scene = scene
        self.decay = math.exp(-control_interval * scene.tray_damping / (2.0 * scene.tray_mass))
        self.rho = 1.0
        self.last_amplitude = math.nan      # A at the previous call
        self.last_duty = 0.0                # duty applied since the previous call
        self.last_frequency = math.nan

    def nameplate_gain(self, frequency: float) -> float:
        """G_0(f): the empty tray's steady amplitude (m) at duty 1 and ``frequency`` (Hz)."""
        sc = self.scene
        return oscillator_response(sc.tray_mass, sc.tray_stiffness, sc.tray_damping,
                                   sc.tray_force_gain, frequency)[0]

    def duty(self, duty_requested: float, frequency: float, amplitude: float,
             cap: float) -> float:
        """Update rho from the measured ``amplitude`` (m); the duty for the next interval
        at ``frequency`` (Hz) under ``cap`` (m)."""
        e = self.decay
        if (math.isfinite(amplitude) and self.last_duty > 0.0
                and math.isfinite(self.last_frequency)):
            prev = self.last_amplitude if math.isfinite(self.last_amplitude) else 0.0
            gain = (amplitude - e * prev) / ((1.0 - e) * self.last_duty)
            g0 = self.nameplate_gain(self.last_frequency)
            if gain > 0.0 and g0 > 0.0:
                self.rho += 0.5 * (gain / g0 - self.rho)
        u = duty_requested
        if math.isfinite(cap):
            g = self.rho * self.nameplate_gain(frequency)
            if g > 0.0:
                u = min(u, cap / g)
        self.last_amplitude, self.last_duty, self.last_frequency = amplitude, u, frequency
        return u


def apply_drive(sim, cmd: DriveCommand, cfg, limiter: StrokeLimiter | None) -> DriveCommand:
    """Retune ``sim``'s drive to ``cmd`` for the next control interval; the command applied.

    Kinematic: ``set_drive(cmd.amplitude, cmd.frequency)`` and ``cmd`` unchanged.
    Resonant: the duty through ``limiter`` (``drive_limited`` when it is below the
    requested duty), then ``set_drive_resonant(duty, frequency)``.  Both with the env's
    drive angle and ``cfg.effective_ramp_time``.
    """
    if not sim.scene.is_resonant:
        sim.set_drive(cmd.amplitude, cmd.frequency, cfg.angle_deg,
                      ramp_time=cfg.effective_ramp_time)
        return cmd
    cap = amplitude_cap(cmd.frequency, cfg.max_acceleration, cfg.max_stroke)
    u = min(1.0, max(0.0, limiter.duty(cmd.duty_requested, cmd.frequency, sim.tray_amplitude, cap)))
    sim.set_drive_resonant(u, cmd.frequency, cfg.angle_deg, ramp_time=cfg.effective_ramp_time)
    return replace(cmd, duty=u, drive_limited=bool(u < cmd.duty_requested))


def measured_command(sim, cmd: DriveCommand) -> DriveCommand:
    """After the interval: a resonant command with the tray's measured amplitude (m; 0
    before its first whole period) as ``amplitude`` (what the effort and ``info`` use);
    a kinematic command unchanged."""
    if not sim.scene.is_resonant:
        return cmd
    a = tray_amplitude(sim)
    return replace(cmd, amplitude=a, amplitude_requested=a)


def drive_info(sim, cmd: DriveCommand) -> dict:
    """The drive's ``info`` keys of a step.  Both drives: ``amplitude`` (m; the resonant
    tray's measured one), ``frequency`` (Hz), ``acceleration`` a (2 pi f)^2 (m/s^2),
    ``drive_limited``.  Kinematic: ``amplitude_requested``.  Resonant: ``duty`` (applied),
    ``duty_requested``, ``tray_phase`` (rad) and ``drive_power`` (W) over the last whole
    period (0 before the first)."""
    out = {"amplitude": cmd.amplitude, "frequency": cmd.frequency}
    if sim.scene.is_resonant:
        out.update(duty=cmd.duty, duty_requested=cmd.duty_requested,
                   tray_phase=tray_phase(sim), drive_power=drive_power(sim))
    else:
        out["amplitude_requested"] = cmd.amplitude_requested
    out["acceleration"] = cmd.amplitude * (2.0 * math.pi * cmd.frequency) ** 2
    out["drive_limited"] = cmd.drive_limited
    return out
