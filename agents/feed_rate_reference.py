"""Reference and oracle controllers of ``VibroFeedRate-v0`` (issue 15, T1).

* :class:`FeedRateReference` -- **J_ref**: the PI + lookup feed-forward of
  :class:`agents.feed_rate_pi.FeedRatePI` on the scale-derived flow, **gain-scheduled**:
  the proportional gain at setpoint Q* is ``loop_gain`` times the lookup's local slope
  da/dQ (m per kg/s) at Q*, so the loop gain (plant gain dQ/da times Kc) is about
  ``loop_gain`` over the whole range (the feeder's dQ/da falls by about 3x from 30 to
  150 g/s).  The lookup is :data:`FEED_RATE_LOOKUP`, the flow map of the task's default
  plant (``envs/feed_rate.toml``, nominal material, 100 Hz) -- the "volumetric mode"
  table a feeder ships with; on another plant (a ``plant_split`` draw, a lot change) it is
  off and the PI's integral corrects it.
* :class:`FeedRateOracle` -- the same controller given the **true** plant: its feedback is
  the true mass flow over the last second (the reward's Q, ``info["mass_flow"]``; no scale
  lag, noise, quantisation or tares; ``true_flow=False``: the scale's estimate as the
  reference), and its lookup the true plant's: at
  reset it measures the flow of copies of the episode's actual plant (its scene with the
  split's draws, its pile, and every material of the episode's lot changes, read from
  the task's event list) at two amplitudes (:func:`measure_flow`), warps the nominal
  lookup onto those two points (:func:`warp_lookup`) and switches to the lot's lookup
  when a lot change happens (``info["lot"]``).  Measurements are cached per plant
  parameter set.  It reads ``env.unwrapped`` (that is what oracle means).

Both are :class:`vibrogym.control.Controller`.  SI units (kg, s, m).
"""
from __future__ import annotations

import copy

import numpy as np

from agents.feed_rate_pi import FeedRatePI
from agents.open_loop import drive_to_action

__all__ = ["FeedRateReference", "FeedRateOracle", "FEED_RATE_LOOKUP", "measure_flow",
           "warp_lookup", "make_reference", "make_oracle"]

# envs/feed_rate.toml (fast preset), 100 Hz, 30 deg, nominal material (p = 0.81, mu_pw = 0.25,
# horizontal): steady discharge (kg/s) at amplitude (m), the mean over 6-16 s of a constant
# drive, seed 0, pile 0, hopper topped up (1 s means scatter by 5-9 g/s; docs/tasks.md)
FEED_RATE_LOOKUP = ((0.0242, 4.0e-5), (0.0333, 5.0e-5), (0.0430, 6.0e-5), (0.0684, 8.0e-5),
                    (0.0963, 1.0e-4), (0.1260, 1.2e-4), (0.1526, 1.5e-4), (0.1841, 2.0e-4))


class FeedRateReference(FeedRatePI):
    """Gain-scheduled PI + lookup feed-forward (see the module docstring).

    ``loop_gain`` (dimensionless): Kc(Q*) = loop_gain * da/dQ of the lookup at Q*;
    ``tau_i`` (s): integral time; the rest as :class:`FeedRatePI`.
    """

    def __init__(self, loop_gain: float = 0.5, tau_i: float = 1.5, lookup=FEED_RATE_LOOKUP,
                 **kw):
        super().__init__(tau_i=tau_i, lookup=lookup, **kw)
        self.loop_gain = float(loop_gain)
        if not self.loop_gain > 0:
            raise ValueError(f"loop_gain = {loop_gain!r} is invalid: a number > 0")

    def __repr__(self) -> str:
        return (f"{type(self).__name__}(loop_gain={self.loop_gain:.3g}, tau_i={self.tau_i:.3g}, "
                f"frequency={self.frequency:g})")

    def slope(self, q: float) -> float:
        """da/dQ of the lookup at flow ``q`` (m per kg/s): the secant of its segment."""
        i = int(np.clip(np.searchsorted(self.lookup_q, q) - 1, 0, self.lookup_q.size - 2))
        return float((self.lookup_a[i + 1] - self.lookup_a[i])
                     / (self.lookup_q[i + 1] - self.lookup_q[i]))

    def act(self, obs, info) -> np.ndarray:
        if self.env is not None:
            q_set = float(obs[self.i_setpoint]) * self.flow_scale
            self.kc = self.loop_gain * self.slope(q_set)
        return super().act(obs, info)


# the oracle's two measuring flows (kg/s) on the nominal lookup, its copies' drive time and
# the start of their counting window (s): the first material reaches the lip after 1-2 s
MEASURE_FLOWS = (0.05, 0.12)
MEASURE_TIME = 8.0
MEASURE_FROM = 3.0
_FLOW_CACHE: dict = {}


def _plant_key(u, lot_value) -> tuple:
    return (tuple(sorted(u.sim.scene.to_dict().items())), int(u.pile_index), float(lot_value),
            float(u.cfg.control_interval))


def measure_flow(env, amplitudes, lot_values=(1.0,), frequency: float = 100.0,
                 duration: float = MEASURE_TIME, t_from: float = MEASURE_FROM) -> np.ndarray:
    """Steady flow (kg/s) of the episode's true plant at each amplitude (m) for each material.

    Copies of ``env.unwrapped`` right after its reset (its scene, pile and hopper), one per
    (material, amplitude), without the episode's events; material ``v`` is the task's lot
    change of size ``v`` (wall friction times v), applied at once.  Each copy is driven at
    its amplitude and ``frequency`` for ``duration`` s (hopper topped up by the task) in one
    batched call per interval; the flow is the mass discharged after ``t_from`` s per
    second.  Returns an array (len(lot_values), len(amplitudes)); cached per plant.
    """
    from vibrogym.batch import BatchSimulation
    u = env.unwrapped
    todo = [(v, a) for v in lot_values for a in amplitudes
            if _plant_key(u, v) + (float(a),) not in _FLOW_CACHE]
    if todo:
        copies = []
        for v, a in todo:
            c = copy.deepcopy(u)
            c.task.events = {c.task.k: [("lot", v)]} if v != 1.0 else {}
            copies.append(c)
        cfg = u.cfg
        acts = [drive_to_action(a, frequency, cfg.amplitude_range, cfg.frequency_range)[0]
                for _v, a in todo]
        batch = BatchSimulation([c.sim for c in copies])
        n = int(round(duration / cfg.control_interval))
        k0 = int(round(t_from / cfg.control_interval))
        mass = np.zeros(len(todo))
        span = np.zeros(len(todo))
        for k in range(n):
            pending = [c.begin_step(act) for c, act in zip(copies, acts)]
            batch.step(np.array([c.steps_per_interval for c in copies], dtype=np.int64))
            for i, (c, p) in enumerate(zip(copies, pending)):
                info = c.finish_step(p)[4]
                if k >= k0:
                    dt = c.cfg.control_interval
                    mass[i] += info["throughput"] * dt
                    span[i] += dt
        for (v, a), m, s in zip(todo, mass, span):
            _FLOW_CACHE[_plant_key(u, v) + (float(a),)] = m / s
    return np.array([[_FLOW_CACHE[_plant_key(u, v) + (float(a),)] for a in amplitudes]
                     for v in lot_values])


def warp_lookup(lookup_q, lookup_a, points) -> tuple:
    """The nominal lookup (flows ``lookup_q``, amplitudes ``lookup_a``) mapped onto measured
    ``points`` ((amplitude, flow) pairs of the true plant): the true plant's amplitude for
    flow Q is taken as alpha a_nom(Q) + beta, alpha and beta fitted so that the two measured
    points lie on it.  Returns (flows, amplitudes); the nominal table when the points cannot
    fix a rising map (equal or falling flows)."""
    (a1, q1), (a2, q2) = points
    n1, n2 = (float(np.interp(q, lookup_q, lookup_a)) for q in (q1, q2))
    if not (q2 > q1 > 0 and n2 > n1):
        return np.asarray(lookup_q), np.asarray(lookup_a)
    alpha = (a2 - a1) / (n2 - n1)
    beta = a1 - alpha * n1
    if alpha <= 0:
        return np.asarray(lookup_q), np.asarray(lookup_a)
    return np.asarray(lookup_q), alpha * np.asarray(lookup_a) + beta


class FeedRateOracle(FeedRateReference):
    """The reference given the true plant's lookup (see the module docstring).

    ``measure_time`` / ``measure_from`` (s): how long the plant copies are driven and when
    their counting window starts (:func:`measure_flow`)."""

    def __init__(self, measure_time: float = MEASURE_TIME, measure_from: float = MEASURE_FROM,
                 true_flow: bool = True, **kw):
        super().__init__(**kw)
        self.measure_time, self.measure_from = float(measure_time), float(measure_from)
        self.true_flow = bool(true_flow)
        if not 0 <= self.measure_from < self.measure_time:
            raise ValueError(f"measure_from = {measure_from!r} is invalid: a number in "
                             f"[0, measure_time = {measure_time!r}) s")

    def reset(self, obs, info, env) -> None:
        super().reset(obs, info, env)
        u = env.unwrapped
        if not hasattr(self, "nominal_q"):
            self.nominal_q, self.nominal_a = self.lookup_q.copy(), self.lookup_a.copy()
        events = sorted((k, v) for k, evs in u.task.events.items() for kind, v in evs
                        if kind == "lot")
        lots = [1.0] + [float(v) for _k, v in events]
        amps = [float(np.interp(q, self.nominal_q, self.nominal_a)) for q in MEASURE_FLOWS]
        self.measured_amplitudes = amps
        self.measured_flows = measure_flow(env, amps, tuple(dict.fromkeys(lots)), self.frequency,
                                           self.measure_time, self.measure_from)
        flows = self.measured_flows
        by_value = dict(zip(dict.fromkeys(lots), flows))
        self.lookups = [warp_lookup(self.nominal_q, self.nominal_a,
                                    list(zip(amps, by_value[v]))) for v in lots]
        self.lot = 0
        self.lookup_q, self.lookup_a = self.lookups[0]

    def measure(self, info) -> None:
        """``true_flow``: the true mass flow over the last second (the reward's Q,
        ``info["mass_flow"]``) instead of the scale's lagged, noisy, tared estimate."""
        if not self.true_flow:
            return super().measure(info)
        self.flow = float(info["mass_flow"])
        self.started = self.started or self.flow > 0.0

    def act(self, obs, info) -> np.ndarray:
        lot = int(info.get("lot", 0))
        if self.env is not None and lot != self.lot and lot < len(self.lookups):
            self.lot = lot
            self.lookup_q, self.lookup_a = self.lookups[lot]
        return super().act(obs, info)


def make_reference(env_id="VibroFeedRate-v0", difficulty=None, plant_split=None):
    """Factory for agents/task_controllers.py: the shipped reference (J_ref)."""
    return FeedRateReference()


def make_oracle(env_id="VibroFeedRate-v0", difficulty=None, plant_split=None):
    """Factory for agents/task_controllers.py: the reference with the true plant's lookup."""
    return FeedRateOracle()
