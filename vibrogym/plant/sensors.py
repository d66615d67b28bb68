"""Plant sensors: what a feeder line measures, with the faults real instruments have.

This module owns two things (SI units: m, m/s, kg, s):

* the **measurements** a plant can take of the bed, as pure functions of a
  :class:`vibrogym.Simulation` (no noise): :func:`laser_height` (a triangulation laser
  looking down at one point of the trough), :func:`height_profile` (a camera: the bed
  height in equal bins along the trough), :func:`surface_velocity` (an optical-flow or
  laser-Doppler sensor: the mean velocity along the trough, relative to the tray, of the
  particles in the bed's top layer), :func:`tray_amplitude` (an accelerometer on the
  tray: the drive amplitude, or a resonant tray's measured amplitude) and, for a resonant
  tray, :func:`tray_phase` (its lag behind the drive force) and :func:`drive_power`
  (the drive's mean power);
* the **instrument** between the true value and the observation: :class:`SensorConfig`
  (noise, delay, quantisation, dropout) and :class:`Sensor`, which turns one true sample
  per control interval into what the plant sees: the value ``delay`` seconds ago (whole
  control intervals), plus Gaussian noise, rounded to the quantum, and on a dropout the
  last delivered value again with ``valid = False``.  A sensor is deterministic given its
  numpy Generator.  A sensor's value may be a scalar or a fixed-length vector (a height
  profile, a scale's sample history): the noise is drawn per element, a dropout loses the
  whole reading;
* the **suite** of a plant's sensors, :class:`SensorSuite`: one :class:`SensorConfig` per
  instrument (scale history, laser, camera profile, surface velocity, accelerometer
  amplitude and frequency, hopper level; with a resonant tray also its phase and the drive
  power, :data:`RESONANT_SENSOR_NAMES`) and the layout parameters (history length, laser
  position, profile bins), with defaults after ``research/control_tasks.md`` (B4).
"""
from __future__ import annotations

import dataclasses
import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from .. import validation as V

__all__ = ["SensorConfig", "Sensor", "SensorSuite", "SENSOR_NAMES", "RESONANT_SENSOR_NAMES",
           "laser_height", "height_profile", "surface_velocity", "tray_amplitude",
           "tray_phase", "drive_power", "power_scale", "particle_tops"]


@dataclass(frozen=True)
class SensorConfig:
    """An instrument's faults, in the unit of the signal it measures.

    noise_std: standard deviation of additive Gaussian noise; delay (s): transport or
    processing lag, rounded to whole control intervals; quantum: resolution (0 = none);
    dropout: probability in [0, 1) that a sample is lost (the last value is held and the
    sample is flagged invalid).
    """
    noise_std: float = 0.0
    delay: float = 0.0
    quantum: float = 0.0
    dropout: float = 0.0

    def __post_init__(self):
        for name in ("noise_std", "delay", "quantum"):
            V.number(f"SensorConfig.{name}", getattr(self, name), "a finite number >= 0",
                     lambda v: v >= 0)
        V.number("SensorConfig.dropout", self.dropout, "a finite number in [0, 1)",
                 lambda v: 0 <= v < 1)


class Sensor:
    """One instrument sampled once per control interval (see the module docstring).

    Values are floats or 1-d arrays of a fixed length (set by :meth:`reset`); readings
    have the same type.  Every :meth:`read` draws one dropout number and then the noise
    (one normal per element), whether or not the sample is lost, so a dropout does not
    shift later noise.
    """

    def __init__(self, config: SensorConfig, interval: float, rng: np.random.Generator):
        if not isinstance(config, SensorConfig):
            V.invalid("config", config, "a vibrogym.plant.sensors.SensorConfig")
        self.config = config
        interval = V.number("interval", interval, "a finite number > 0 (s)", lambda v: v > 0)
        self.lag = int(round(config.delay / interval))       # control intervals
        self.rng = rng
        self._line: deque = deque(maxlen=self.lag + 1)
        self.last = 0.0

    @staticmethod
    def _copy(value):
        return np.array(value, dtype=float) if np.ndim(value) else float(value)

    def reset(self, value):
        """Start with the true ``value`` everywhere in the delay line; returns the reading."""
        value = self._copy(value)
        self._line.clear()
        self._line.extend([value] * (self.lag + 1))
        self.last = self._instrument(value)
        return self._copy(self.last)

    def read(self, value):
        """Push this interval's true ``value``; return (reading, valid)."""
        self._line.append(self._copy(value))
        delayed = self._line[0]
        # draw both numbers every time, so a dropout does not shift later noise
        lost = self.rng.random() < self.config.dropout
        noisy = self._instrument(delayed)
        if lost:
            return self._copy(self.last), False
        self.last = noisy
        return self._copy(noisy), True

    def _instrument(self, value):
        c = self.config
        if np.ndim(value):
            out = np.array(value, dtype=float)
            if c.noise_std:
                out = out + c.noise_std * self.rng.standard_normal(out.shape)
            if c.quantum > 0:
                out = c.quantum * np.floor(out / c.quantum + 0.5)
            return out
        out = value + (c.noise_std * float(self.rng.standard_normal()) if c.noise_std else 0.0)
        if c.quantum > 0:
            out = c.quantum * math.floor(out / c.quantum + 0.5)
        return out


# the instruments of a SensorSuite, in observation order (each a SensorConfig field)
SENSOR_NAMES = ("scale", "laser", "profile", "surface_velocity", "amplitude", "frequency",
                "hopper_level")
# the instruments a resonant tray adds (drive_model = "resonant"), after those above
RESONANT_SENSOR_NAMES = ("tray_phase", "drive_power")


@dataclass(frozen=True)
class SensorSuite:
    """The plant's sensors as an env observes them (``obs_mode="sensors"``), SI units.

    One :class:`SensorConfig` per instrument, in the unit of its signal:

    * ``scale`` (kg): the discharge scale's transmitted samples (the scale's own lag, noise
      and resolution are its :class:`vibrogym.plant.ScaleConfig`; this adds transmission
      delay, dropout or extra noise; default none);
    * ``laser`` (m): bed height under a laser at ``laser_x`` (default 0.5 mm noise, 0.1 mm
      resolution, after the research note);
    * ``profile`` (m): a camera's bed height in ``profile_bins`` bins (1 mm noise, one
      frame = one control interval of delay 0 by default);
    * ``surface_velocity`` (m/s): the top layer's mean velocity along the trough relative
      to the tray (5 mm/s noise, 0.05 s delay);
    * ``amplitude`` (m) and ``frequency`` (Hz): the tray accelerometer (1 um, 0.1 Hz noise);
    * ``hopper_level`` (particles): the reservoir's level sensor (1 particle noise);
    * resonant tray only (``drive_model = "resonant"``; unused otherwise): ``tray_phase``
      (rad): the tray's lag behind the drive force from the accelerometer and the coil
      current (0.01 rad noise, assumed: a phase meter of about 0.5 degree);
      ``drive_power`` (W): the drive's mean electrical-to-mechanical power (0.01 W noise,
      assumed: about 0.4 % of the default tray's full power, :func:`power_scale`).

    ``scale_history``: samples of the scale in the observation (the last k, newest last);
    ``laser_x`` (m from the tray's left end; None = 2/3 of the trough length);
    ``profile_bins``: bins of the height profile.  :meth:`from_spec` builds one from an
    env kwarg (a dict overriding fields; a sensor's entry a SensorConfig or a dict of its
    fields, merged into the default).
    """
    scale: SensorConfig = SensorConfig()
    laser: SensorConfig = SensorConfig(noise_std=0.5e-3, quantum=0.1e-3)
    profile: SensorConfig = SensorConfig(noise_std=1e-3)
    surface_velocity: SensorConfig = SensorConfig(noise_std=5e-3, delay=0.05)
    amplitude: SensorConfig = SensorConfig(noise_std=1e-6)
    frequency: SensorConfig = SensorConfig(noise_std=0.1)
    hopper_level: SensorConfig = SensorConfig(noise_std=1.0)
    tray_phase: SensorConfig = SensorConfig(noise_std=0.01)
    drive_power: SensorConfig = SensorConfig(noise_std=0.01)
    scale_history: int = 10
    laser_x: float | None = None
    profile_bins: int = 8

    def __post_init__(self):
        for name in SENSOR_NAMES + RESONANT_SENSOR_NAMES:
            if not isinstance(getattr(self, name), SensorConfig):
                V.invalid(f"sensors[{name!r}]", getattr(self, name),
                          "a vibrogym.plant.sensors.SensorConfig or a dict of its fields")
        V.integer("sensors['scale_history']", self.scale_history, "an integer in [1, 256]",
                  lambda v: 1 <= v <= 256)
        V.integer("sensors['profile_bins']", self.profile_bins, "an integer >= 1",
                  lambda v: v >= 1)
        object.__setattr__(self, "laser_x", V.number(
            "sensors['laser_x']", self.laser_x, "None or a finite number >= 0 (m)",
            lambda v: v >= 0, none_ok=True))

    @classmethod
    def from_spec(cls, spec) -> "SensorSuite":
        """None -> the defaults; a SensorSuite as is; a dict -> the defaults with its entries
        (unknown keys raise ``ValueError`` naming them)."""
        if spec is None:
            return cls()
        if isinstance(spec, cls):
            return spec
        if not isinstance(spec, dict):
            V.invalid("sensors", spec, "None, a vibrogym.plant.sensors.SensorSuite or a dict "
                      "of its fields")
        allowed = (SENSOR_NAMES + RESONANT_SENSOR_NAMES
                   + ("scale_history", "laser_x", "profile_bins"))
        unknown = sorted(set(spec) - set(allowed))
        if unknown:
            V.invalid("sensors", spec, "a dict with keys among " + ", ".join(allowed)
                      + " (unknown: " + ", ".join(map(repr, unknown)) + ")")
        base = cls()
        changes = {}
        for key, value in spec.items():
            if key in SENSOR_NAMES + RESONANT_SENSOR_NAMES and isinstance(value, dict):
                try:
                    value = dataclasses.replace(getattr(base, key), **value)
                except TypeError as exc:
                    raise ValueError(f"sensors[{key!r}] = {value!r} is invalid: {exc}") from None
            changes[key] = value
        return dataclasses.replace(base, **changes)


# ------------------------------------------------------------------ measurements
def particle_tops(sim) -> tuple[np.ndarray, np.ndarray]:
    """(x, top height) of the particles in the trough, relative to the tray (m): x from the
    tray's left end (the period start for a periodic trough), top = highest point above
    the floor."""
    X, Y, _vx, _vy = sim.vessel
    act = sim.active
    pos, th = sim.positions[act], sim.angles[act]
    r, b = sim.scene.major_radius, sim.scene.minor_radius
    half_h = np.sqrt((r * np.sin(th)) ** 2 + (b * np.cos(th)) ** 2)
    x = pos[:, 0] - (0.0 if sim.scene.is_periodic else X)
    return x, pos[:, 1] - Y + half_h


def laser_height(sim, x: float, spot: float | None = None) -> float:
    """Bed height (m) under a laser at ``x`` (m from the tray's left end): the highest
    particle top whose centre lies within ``spot`` / 2 of x (default spot: one particle
    diameter); 0 over an empty floor."""
    spot = 2.0 * sim.scene.major_radius if spot is None else spot
    xs, tops = particle_tops(sim)
    near = np.abs(xs - x) <= 0.5 * spot
    if sim.scene.is_periodic:
        L = sim.scene.trough_length
        near |= np.abs(np.abs(xs - x) - L) <= 0.5 * spot
    return float(tops[near].max()) if near.any() else 0.0


def height_profile(sim, n_bins: int) -> np.ndarray:
    """Bed height (m) in ``n_bins`` equal bins along the trough: the highest particle top
    whose centre falls in the bin (0 for an empty bin)."""
    n_bins = V.integer("n_bins", n_bins, "an integer >= 1", lambda v: v >= 1)
    xs, tops = particle_tops(sim)
    L = sim.scene.trough_length
    idx = np.clip((xs / L * n_bins).astype(int), 0, n_bins - 1)
    out = np.zeros(n_bins)
    inside = (xs >= 0) & (xs <= L)
    np.maximum.at(out, idx[inside], tops[inside])
    return out


def surface_velocity(sim, depth: float | None = None) -> float:
    """Mean velocity along the trough (m/s), relative to the tray, of the particles whose
    top lies within ``depth`` (default one particle diameter) of the bed's highest point;
    0 with no particle in the trough."""
    xs, tops = particle_tops(sim)
    if tops.size == 0:
        return 0.0
    depth = 2.0 * sim.scene.major_radius if depth is None else depth
    top = tops >= tops.max() - depth
    _X, _Y, vvx, _vvy = sim.vessel
    return float(np.mean(sim.velocities[sim.active][top, 0]) - vvx)


def _measured(value: float) -> float:
    # a resonant tray's outputs are NaN before its first whole period: the tray starts at
    # rest, so the instrument reads 0 until then
    return 0.0 if math.isnan(value) else float(value)


def tray_amplitude(sim) -> float:
    """The tray's vibration amplitude (m) as an accelerometer on it reports it: the drive's
    current amplitude (kinematic drive: the vessel follows its command exactly); with a
    resonant tray its measured amplitude over the last whole period
    (``Simulation.tray_amplitude``), 0 before the first."""
    if sim.scene.is_resonant:
        return _measured(sim.tray_amplitude)
    return float(sim.drive[0])


def tray_phase(sim) -> float:
    """Resonant tray: its lag (rad) behind the drive force over the last whole period
    (``Simulation.tray_phase``: 0 well below resonance, pi/2 at it), 0 before the first."""
    return _measured(sim.tray_phase)


def drive_power(sim) -> float:
    """Resonant tray: the drive force's mean power (W) over the last whole period
    (``Simulation.drive_power``), 0 before the first."""
    return _measured(sim.drive_power)


def power_scale(scene) -> float:
    """Observation scale of the drive power (W): F0^2 / (2 c), the empty tray's mean power
    at resonance and full duty (2.39 W with the default tray fields); 1 W when F0 = 0."""
    p = scene.tray_force_gain ** 2 / (2.0 * scene.tray_damping)
    return p if p > 0 else 1.0
