"""The discharge scale: a load cell under the open right end of the trough.

This module owns the scale model (design building block B1, ``research/control_tasks.md``):

* **Fall.** A particle discharged over the lip at time t_d lands on the scale at
  t_d + t_f.  ``fall_model="lip"`` (the default, as in the issue): t_f = sqrt(2 H / g),
  the free fall of the drop height H from rest, whatever the particle's velocity at
  the lip.  ``fall_model="ballistic"``: the exact fall time of a centre leaving the lip
  with upward lab-frame velocity v_up, t_f = (v_up + sqrt(v_up^2 + 2 g H)) / g (equal to
  sqrt(2H/g) for v_up = 0; horizontal velocity does not change it).
* **Load cell.** The landed mass M(t) (piecewise constant, steps at landings) drives a
  first-order lag, tau y' = M - y (``time_constant`` tau; 0 = no lag), integrated
  *exactly* between events: y(t) = M + (y(t_e) - M) exp(-(t - t_e) / tau).  A mass m
  landing at t0 on an empty, settled scale reads m (1 - exp(-(t - t0) / tau)).
* **Transmitter.** Sampled at ``sample_rate`` (Hz) at the absolute times k / sample_rate;
  a sample is y + N(0, ``noise_std``^2) (one draw per sample, in time order, from the
  scale's numpy Generator), then rounded to a multiple of ``resolution`` (kg; 0 = none).
  The reading is the last sample (zero-order hold).
* **Tare.** :meth:`DischargeScale.tare` empties the container: the landed mass moves to
  ``removed``, and the lag state and held reading are set to 0 at once (a tare zeroes
  the display); particles still falling land afterwards.

The scale is advanced by the env once per control interval: :meth:`discharge` queues
that interval's discharge events (their exact times, from the kernel), :meth:`advance`
integrates to the interval's end, handling every landing and sample tick inside it at
its own time, so the result does not depend on how time is cut into intervals.  Given
the same events and the same Generator state, it is deterministic.  SI units: kg, s, m.
"""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from .. import validation as V
from ..dem import layout as L

__all__ = ["ScaleConfig", "DischargeScale", "FALL_MODELS", "DIFFICULTY_PRESETS"]

FALL_MODELS = ("lip", "ballistic")
HISTORY_LENGTH = 256            # samples kept for :meth:`DischargeScale.history`
# the research note's difficulty levels (section 5, "Difficulty"): tau (s), noise std (kg)
DIFFICULTY_PRESETS = {"easy": (0.05, 0.2e-3), "medium": (0.2, 0.5e-3), "hard": (0.2, 1.0e-3)}
_TICK_EPS = 1e-9                # a time within 1e-9 sample periods of a tick counts as on it


@dataclass(frozen=True)
class ScaleConfig:
    """Validated parameters of the discharge scale (SI units).

    Defaults are the research note's B1 scale at its "easy" level: a drop of 0.1 m
    (t_f = 0.143 s at g = 9.81), tau = 0.05 s, 0.2 g noise, 0.1 g resolution, 50 Hz.
    """
    drop_height: float = 0.1         # m, H: from the lip to the scale's landing surface
    time_constant: float = 0.05      # s, tau of the first-order lag; 0 = no lag
    noise_std: float = 0.2e-3        # kg, standard deviation of the Gaussian sample noise
    resolution: float = 0.1e-3       # kg, quantisation step of a sample; 0 = none
    sample_rate: float = 50.0        # Hz, samples at k / sample_rate, held in between
    fall_model: str = "lip"          # "lip": sqrt(2H/g); "ballistic": with v_up at the lip

    def __post_init__(self):
        s = object.__setattr__
        s(self, "drop_height", V.number("drop_height", self.drop_height,
                                        "a finite number > 0 (m)", lambda v: v > 0))
        for name, unit in (("time_constant", "s"), ("noise_std", "kg"), ("resolution", "kg")):
            s(self, name, V.number(name, getattr(self, name), f"a finite number >= 0 ({unit})",
                                   lambda v: v >= 0))
        s(self, "sample_rate", V.number("sample_rate", self.sample_rate,
                                        "a finite number > 0 (Hz)", lambda v: v > 0))
        V.choice("fall_model", self.fall_model, FALL_MODELS)

    @classmethod
    def for_difficulty(cls, difficulty: str, **changes) -> "ScaleConfig":
        """The research note's scale at ``difficulty`` "easy" | "medium" | "hard"
        (tau 0.05 / 0.2 / 0.2 s, noise 0.2 / 0.5 / 1 g); ``changes`` override fields."""
        V.choice("difficulty", difficulty, tuple(DIFFICULTY_PRESETS))
        tau, std = DIFFICULTY_PRESETS[difficulty]
        return cls(**{"time_constant": tau, "noise_std": std, **changes})

    def fall_time(self, gravity: float, v_up=0.0):
        """Fall time (s) from the lip to the scale; ``v_up`` (m/s, upward lab-frame velocity
        at the lip, scalar or array) is used by the "ballistic" model only."""
        g = V.number("gravity", gravity, "a finite number > 0 (m/s^2)", lambda v: v > 0)
        h = self.drop_height
        if self.fall_model == "lip":
            return np.full(np.shape(v_up), math.sqrt(2.0 * h / g)) if np.ndim(v_up) else \
                math.sqrt(2.0 * h / g)
        v = np.asarray(v_up, dtype=float)
        t = (v + np.sqrt(v * v + 2.0 * g * h)) / g
        return t if np.ndim(v_up) else float(t)


class DischargeScale:
    """A discharge scale (see the module docstring) starting empty at time ``t0`` (s).

    ``rng``: the numpy Generator of the sample noise (needed only if noise_std > 0, but
    always kept); ``gravity`` (m/s^2) sets the fall time.  State, all at :attr:`time`:
    :attr:`reading` (kg, the held sample), :attr:`filtered` (kg, the noiseless lag
    output), :attr:`landed_mass`, :attr:`falling_mass`, :attr:`removed_mass` (kg) and the
    particle counts :attr:`n_landed`, :attr:`n_falling`, :attr:`n_removed`.
    """

    def __init__(self, config: ScaleConfig, rng: np.random.Generator, gravity: float = 9.81,
                 t0: float = 0.0):
        if not isinstance(config, ScaleConfig):
            V.invalid("config", config, "a vibrogym.plant.ScaleConfig")
        if not isinstance(rng, np.random.Generator):
            V.invalid("rng", rng, "a numpy.random.Generator")
        self.config = config
        self.rng = rng
        self.gravity = V.number("gravity", gravity, "a finite number > 0 (m/s^2) for a "
                                "discharge scale (particles must fall)", lambda v: v > 0)
        self.time = V.number("t0", t0, "a finite number (s)")
        self._y = 0.0                              # lag state (kg)
        self.landed_mass = 0.0                     # kg on the scale since the last tare
        self.removed_mass = 0.0                    # kg tared away
        self.n_landed = 0
        self.n_removed = 0
        self._land_t = np.zeros(0)                 # landing times (s) of falling particles, sorted
        self._land_m = np.zeros(0)                 # their masses (kg)
        self._land_s = np.zeros((0, 6))            # their (t_out, x, y, vx, vy, theta) at the lip
        self._tick = math.floor(self.time * config.sample_rate + _TICK_EPS)
        self._history: deque = deque(maxlen=HISTORY_LENGTH)
        self.reading = self._sample(self.time)     # a first sample at t0
        self.last_samples = (np.zeros(0), np.zeros(0))

    # ----------------------------------------------------------- state
    @property
    def filtered(self) -> float:
        """Noiseless, unquantised lag output y (kg) at :attr:`time`."""
        return self._y

    @property
    def n_falling(self) -> int:
        """Particles discharged and not landed yet."""
        return int(self._land_t.size)

    @property
    def falling_mass(self) -> float:
        """Mass (kg) discharged and not landed yet."""
        return float(self._land_m.sum())

    @property
    def landing_times(self) -> np.ndarray:
        """Landing times (s) of the particles still falling, sorted."""
        return self._land_t.copy()

    @property
    def falling_states(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The particles still falling, in landing order: (discharge times s, lip centres
        (k, 2) m and velocities (k, 2) m/s in the trough axes, angles (k,) rad); NaN where
        :meth:`discharge` was not given ``lip_states``.  Kept here, not in the simulation,
        because a discharged particle's slot may be reused (a hopper refill) in flight."""
        s = self._land_s
        return s[:, 0].copy(), s[:, 1:3].copy(), s[:, 3:5].copy(), s[:, 5].copy()

    def history(self, k: int | None = None) -> tuple[np.ndarray, np.ndarray]:
        """The last ``k`` samples (all kept, at most 256, if None): (times s, values kg)."""
        items = list(self._history)
        if k is not None:
            k = V.integer("k", k, f"None or an integer in [1, {HISTORY_LENGTH}]",
                          lambda v: 1 <= v <= HISTORY_LENGTH)
            items = items[-k:]
        if not items:
            return np.zeros(0), np.zeros(0)
        t, v = zip(*items)
        return np.array(t), np.array(v)

    # ---------------------------------------------------------- events
    def discharge(self, times, masses, v_up=None, lip_states=None) -> None:
        """Queue particles that left the lip at ``times`` (s, each >= :attr:`time`) with
        ``masses`` (kg, scalar or one each); ``v_up``: their upward lab-frame velocity at
        the lip (m/s), used by ``fall_model="ballistic"`` (None = 0); ``lip_states``:
        (k, 5) rows (x, y, vx, vy, theta) at the lip, kept for pictures
        (:attr:`falling_states`; None = unknown)."""
        t = np.asarray(times, dtype=float).reshape(-1)
        if t.size == 0:
            return
        m = np.broadcast_to(np.asarray(masses, dtype=float), t.shape).astype(float)
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(m)) and np.all(m > 0)):
            V.invalid("times / masses", (t.tolist(), m.tolist()), "finite times and masses > 0")
        if np.any(t < self.time - 1e-12):
            V.invalid("times", t.tolist(), f">= the scale's time {self.time!r} s (events of "
                      "the interval being advanced, queued before advance())")
        v = np.zeros_like(t) if v_up is None else \
            np.broadcast_to(np.asarray(v_up, dtype=float), t.shape)
        if not np.all(np.isfinite(v)):
            V.invalid("v_up", v.tolist(), "finite velocities (m/s)")
        land = t + self.config.fall_time(self.gravity, v)
        lip = np.full((t.size, 5), np.nan) if lip_states is None else \
            np.asarray(lip_states, dtype=float).reshape(t.size, 5)
        all_t = np.concatenate([self._land_t, land])
        all_m = np.concatenate([self._land_m, m])
        all_s = np.concatenate([self._land_s, np.column_stack([t, lip])])
        order = np.argsort(all_t, kind="stable")
        self._land_t, self._land_m, self._land_s = all_t[order], all_m[order], all_s[order]

    def advance(self, t_end: float) -> float:
        """Integrate to ``t_end`` (s, >= :attr:`time`); returns the reading (kg) there.

        Landings and sample ticks inside the interval happen at their own times; the
        lag is integrated exactly between them.  :attr:`last_samples` holds the
        (times, values) of this call's samples.
        """
        t_end = V.number("t_end", t_end, f"a finite number >= the scale's time {self.time!r} s",
                         lambda v: v >= self.time)
        fs = self.config.sample_rate
        k_end = math.floor(t_end * fs + _TICK_EPS)
        sample_t, sample_v = [], []
        while True:
            t_land = self._land_t[0] if self._land_t.size else math.inf
            t_tick = (self._tick + 1) / fs if self._tick < k_end else math.inf
            if t_land <= t_end and t_land <= t_tick:
                self._evolve(max(t_land, self.time))
                self.landed_mass += float(self._land_m[0])
                self.n_landed += 1
                self._land_t, self._land_m = self._land_t[1:], self._land_m[1:]
                self._land_s = self._land_s[1:]
            elif t_tick < math.inf:
                self._tick += 1
                self._evolve(min(t_tick, t_end))     # a tick rounded just past t_end: at t_end
                self.reading = self._sample(t_tick)
                sample_t.append(t_tick)
                sample_v.append(self.reading)
            else:
                break
        self._evolve(t_end)
        self.last_samples = (np.array(sample_t), np.array(sample_v))
        return self.reading

    def take_discharges(self, sim, t_from: float) -> float:
        """Queue the discharges of ``sim`` (a :class:`vibrogym.Simulation`) after ``t_from``
        (s) with their kernel-recorded times, masses and (ballistic model) upward velocity
        at the lip, then :meth:`advance` to ``sim.time``.  Returns the reading (kg)."""
        idx, times = sim.discharged_since(t_from)
        v_up = None
        if idx.size:
            pos, vel = sim.discharge_state(idx)
            if self.config.fall_model == "ballistic":
                alpha = sim.scene.trough_angle      # trough frame: x along the floor, y normal
                v_up = vel[:, 0] * math.sin(alpha) + vel[:, 1] * math.cos(alpha)
            lip = np.column_stack([pos, vel, sim.world.state[L.P_TH, idx]])
            self.discharge(times, sim.world.state[L.P_M, idx], v_up, lip)
        return self.advance(sim.time)

    def tare(self) -> float:
        """Empty the container now; returns the mass (kg) removed.  The landed mass and
        count move to ``removed``; the lag state and the held reading become 0."""
        mass = self.landed_mass
        self.removed_mass += mass
        self.n_removed += self.n_landed
        self.landed_mass = 0.0
        self.n_landed = 0
        self._y = 0.0
        self.reading = 0.0
        return mass

    # ------------------------------------------------------------ inner
    def _evolve(self, t: float) -> None:
        """Exact first-order lag from :attr:`time` to ``t`` with the current landed mass."""
        dt = t - self.time
        if dt > 0.0:
            tau = self.config.time_constant
            m = self.landed_mass
            self._y = m if tau == 0.0 else m + (self._y - m) * math.exp(-dt / tau)
            self.time = t

    def _sample(self, t: float) -> float:
        value = self._y
        if self.config.noise_std > 0.0:
            value += float(self.rng.normal(0.0, self.config.noise_std))
        q = self.config.resolution
        if q > 0.0:
            value = q * round(value / q)
        self._history.append((t, value))
        return float(value)
