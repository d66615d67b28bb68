"""The plant-sensor observation of the conveyor envs (``obs_mode="sensors"``).

This module owns what an env observes when it sees only what a plant measures
(design block B4 of ``research/control_tasks.md``): :func:`sensor_obs_names` (the layout,
one name per entry, the same for the single and the vector env) and
:class:`SensorObserver`, one per episode, which reads every instrument of a
:class:`vibrogym.plant.sensors.SensorSuite` once per control interval -- the scale's last
k samples, a laser height, a camera height profile, the surface velocity, the
accelerometer's amplitude and frequency and the hopper level, and with a resonant tray
(``drive_model = "resonant"``) its phase and the drive power -- through the instrument
model of :class:`vibrogym.plant.sensors.Sensor` (noise, delay, quantisation, dropout)
and scales them to about [-1, 1] (the table in ``VibroConveyorEnv``'s docstring).

The sensors' noise comes from one Generator per episode, spawned from the env's
``np_random`` (``Generator.spawn``: no draw of the env's own stream is consumed), split
into one child per instrument, so the same seed gives the same observations and a
change of one sensor's settings leaves the others' noise alone.  SI units.
"""
from __future__ import annotations

import numpy as np

from ..plant.sensors import (RESONANT_SENSOR_NAMES, SENSOR_NAMES, Sensor, SensorSuite,
                             drive_power, height_profile, laser_height, power_scale,
                             surface_velocity, tray_amplitude, tray_phase)

from .plugins import TASK_PLUGINS, plugin_config

__all__ = ["sensor_obs_names", "SensorObserver"]


def instruments(resonant: bool) -> tuple:
    """The instruments read, in order: :data:`SENSOR_NAMES`, plus
    :data:`RESONANT_SENSOR_NAMES` with a resonant tray."""
    return SENSOR_NAMES + (RESONANT_SENSOR_NAMES if resonant else ())


def sensor_obs_names(task: str, suite: SensorSuite, resonant: bool = False) -> tuple:
    """Names of the sensor observation's entries, in order (see ``VibroConveyorEnv``);
    ``resonant``: the scene's drive_model is "resonant" (adds tray_phase, drive_power)."""
    names = [f"scale_history_{k}" for k in range(suite.scale_history)]
    names += ["laser_height"] + [f"profile_{k}" for k in range(suite.profile_bins)]
    names += ["surface_velocity", "amplitude", "frequency", "hopper_level"]
    if resonant:
        names += list(RESONANT_SENSOR_NAMES)
    if task in TASK_PLUGINS:
        names += list(plugin_config(task).SENSOR_NAMES)
    elif task == "setpoint":
        names.append("setpoint")
    names += [f"valid_{s}" for s in instruments(resonant)]
    return tuple(names)


def _unit(value, lo, hi):
    return 2.0 * (value - lo) / (hi - lo) - 1.0


class SensorObserver:
    """The sensors of one episode (see the module docstring).

    ``suite``: the :class:`SensorSuite`; ``cfg``: the env's
    :class:`vibrogym.env.config.EnvConfig` (control interval, ranges, velocity scale);
    ``scene``: the env's configured scene (the observation scales: trough length,
    semi-major axis r, fill mass n_particles * m); ``rng``: the episode's Generator for
    the sensor noise.
    """

    def __init__(self, suite: SensorSuite, cfg, scene, rng: np.random.Generator):
        self.suite = suite
        self.cfg = cfg
        self.length = scene.trough_length
        self.laser_x = (2.0 / 3.0 * scene.trough_length if suite.laser_x is None
                        else suite.laser_x)
        self.height_scale = 10.0 * scene.major_radius
        self.mass_scale = scene.n_particles * scene.particle_mass
        self.resonant = scene.is_resonant
        self.power_scale = power_scale(scene)
        # one child per instrument; a kinematic scene spawns the same 7 children as before
        self.names = instruments(self.resonant)
        self.sensors = {name: Sensor(getattr(suite, name), cfg.control_interval, child)
                        for name, child in zip(self.names, rng.spawn(len(self.names)))}

    # ------------------------------------------------------------ true values
    def true_values(self, sim, scale) -> dict:
        """The instruments' true values now (SI: kg, m, m/s, Hz, particles; rad, W)."""
        k = self.suite.scale_history
        hist = np.zeros(k)
        if scale is not None:
            _t, values = scale.history(k)
            if values.size:
                hist[k - values.size:] = values
                hist[:k - values.size] = values[0]       # before the first sample: the first
        out = {"scale": hist,
               "laser": laser_height(sim, self.laser_x),
               "profile": height_profile(sim, self.suite.profile_bins),
               "surface_velocity": surface_velocity(sim),
               "amplitude": tray_amplitude(sim),
               "frequency": float(sim.drive[1]),
               "hopper_level": float(sim.hopper_level)}
        if self.resonant:
            out["tray_phase"] = tray_phase(sim)
            out["drive_power"] = drive_power(sim)
        return out

    # ------------------------------------------------------------ readings
    def reset(self, sim, scale, task) -> np.ndarray:
        """The first observation: every delay line filled with the true value now."""
        true = self.true_values(sim, scale)
        readings = {n: self.sensors[n].reset(true[n]) for n in self.names}
        return self._vector(sim, readings, dict.fromkeys(self.names, True), task)

    def read(self, sim, scale, task) -> np.ndarray:
        """One control interval's observation (each instrument read once)."""
        true = self.true_values(sim, scale)
        readings, valid = {}, {}
        for n in self.names:
            readings[n], valid[n] = self.sensors[n].read(true[n])
        return self._vector(sim, readings, valid, task)

    def _vector(self, sim, r: dict, valid: dict, task) -> np.ndarray:
        cfg = self.cfg
        capacity = sim.scene.reservoir_capacity if sim.scene.has_hopper else 0
        parts = [np.asarray(r["scale"]) / self.mass_scale,
                 [r["laser"] / self.height_scale],
                 np.asarray(r["profile"]) / self.height_scale,
                 [r["surface_velocity"] / cfg.velocity_scale,
                  _unit(r["amplitude"], *cfg.amplitude_range),
                  _unit(r["frequency"], *cfg.frequency_range),
                  r["hopper_level"] / capacity if capacity else 0.0]]
        if self.resonant:
            parts.append([r["tray_phase"] / np.pi, r["drive_power"] / self.power_scale])
        if hasattr(task, "sensor_entries"):      # a plugin task's entries
            parts.append(list(task.sensor_entries(cfg)))
        elif task is not None:
            parts.append([task.scaled_value(cfg)])
        parts.append([1.0 if valid[n] else 0.0 for n in self.names])
        return np.concatenate([np.asarray(p, dtype=np.float64) for p in parts])
