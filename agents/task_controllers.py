"""The controller registry of the task suite: each task's reference, oracle and constants.

This module owns :data:`CONTROLLERS`, what ``benchmarks/tasks_report.py`` (the gates of
issue 15) and the learners' benchmark evaluate on a task besides the random policy.  It
maps a registered env id to a dict with

* ``"reference"``: ``factory(env_id, difficulty, plant_split) -> Controller``, the task's
  shipped classical reference (its return is J_ref of the score);
* ``"oracle"``: the same signature, the reference given the **true** plant parameters (it
  may read ``env.unwrapped.sim.scene`` or the task's state: that is what oracle means), or
  None when the task has none;
* ``"constants"``: constant actions (each a list of floats in the env's action box) among
  which the report searches the best constant policy;
* ``"spec"`` (optional): ``fn(metrics) -> (met: bool, text: str)``, the task's physical
  specification, judged on the mean episode metrics of the reference at easy difficulty
  (``vibrogym.benchmark.evaluate(...).metrics``); None or absent: not defined yet;
* ``"smoke_kwargs"`` (optional): ``gymnasium.make`` keywords of a tiny version of the task
  (few particles, soft contacts, a few steps) for tests and ``tasks_report.py --quick``;
  :func:`smoke_kwargs` falls back to :data:`DEFAULT_SMOKE_KWARGS` for an id without them.

Controllers follow :class:`vibrogym.control.Controller` (``reset(obs, info, env)``,
``act(obs, info)``).  A task helper adds its entry here (one dict per id); the
integrator merges the entries.  Use :func:`make_controller` rather than the dicts'
factories directly: it checks the role and names what is missing.
"""
from __future__ import annotations

import copy

from agents.open_loop import drive_to_action
from vibrogym.validation import choice, invalid

__all__ = ["CONTROLLERS", "ROLES", "DEFAULT_SMOKE_KWARGS", "make_controller", "constants",
           "spec", "smoke_kwargs", "registered"]

ROLES = ("reference", "oracle")

# gymnasium.make keywords of a tiny task for tests / --quick: soft contacts (dt x10) and
# five steps; a task entry's "smoke_kwargs" replace these
DEFAULT_SMOKE_KWARGS = {"stiffness_scale": 100.0, "max_episode_steps": 5}
# tiny versions of registered ids without a controller entry
SMOKE_ONLY = {
    # a short recirculating trough with 12 particles (tests/test_env.py SMALL_THROUGHPUT)
    "VibroConveyorThroughput-v0": {"scene": "paper", "stiffness_scale": 100.0,
                                   "control_interval": 0.02, "flat_ratio": 0.81,
                                   "scene_overrides": {"n_particles": 12, "trough_length": 0.06,
                                                       "fill_width": 0.04},
                                   "max_episode_steps": 5},
}


def _at_100hz(*amplitudes_m) -> list:
    """Constant actions of the given amplitudes (m) at 100 Hz on the default action box."""
    return [[round(float(v), 6) for v in drive_to_action(a, 100.0)[0]] for a in amplitudes_m]


# --------------------------------------------------------------- VibroConveyor-v0
# SIMC gains of docs/agents.md, the J_ref of vibrogym.benchmark.REFERENCES
CONVEYOR_PI_GAINS = {"kc": 1.12e-3, "tau_i": 0.056, "frequency": 100.0}
# spec of the setpoint task (a choice of this module, not a measurement): mean tracking
# error over the episode, start-up included, at most 20 % of the default 0.04 m/s setpoint
CONVEYOR_TRACKING_SPEC = 0.008       # m/s


def _conveyor_reference(env_id, difficulty, plant_split):
    from agents.pi_controller import PIController
    return PIController(**CONVEYOR_PI_GAINS)


def _conveyor_spec(metrics: dict):
    err = metrics.get("tracking_error")
    if err is None:
        return False, "no tracking_error metric"
    return bool(err <= CONVEYOR_TRACKING_SPEC), (
        f"mean |V_m - setpoint| = {1e3 * err:.2f} mm/s (spec <= "
        f"{1e3 * CONVEYOR_TRACKING_SPEC:g} mm/s)")


# --------------------------------------------------------------- VibroFeedRate-v0
def _feed_rate_reference(env_id, difficulty, plant_split):
    from agents.feed_rate_reference import make_reference
    return make_reference(env_id, difficulty, plant_split)


def _feed_rate_oracle(env_id, difficulty, plant_split):
    from agents.feed_rate_reference import make_oracle
    return make_oracle(env_id, difficulty, plant_split)


# spec of the feed-rate task at easy (a choice of this module, after LIW practice of a
# +-2 % (2 sigma) short-term repeatability of setpoint for good feeders, loosened for a
# 20-diameter trough whose catches hold a handful of particles): repeatability (2 sigma
# of 2 s catches, % of setpoint; feed_rate.CATCH_SECONDS) <= 20 % and mean |Q - Q*| <= 10 g/s
FEED_RATE_SPEC = {"repeatability": 20.0, "tracking_error": 0.010}


def _feed_rate_spec(metrics: dict):
    rep, err = metrics.get("repeatability"), metrics.get("tracking_error")
    if rep is None or err is None:
        return False, "no repeatability / tracking_error metric"
    ok = rep <= FEED_RATE_SPEC["repeatability"] and err <= FEED_RATE_SPEC["tracking_error"]
    return bool(ok), (f"repeatability 2 sigma = {rep:.1f} % of 2 s catches (spec <= 20 %), "
                      f"mean |Q - Q*| = {1e3 * err:.1f} g/s (spec <= 10 g/s)")


def _resonant(name):
    def factory(env_id, difficulty, plant_split):
        from agents import resonant_reference
        return getattr(resonant_reference, name)(env_id, difficulty, plant_split)
    factory.__name__ = f"resonant_{name}"
    return factory


def _resonant_constants() -> list:
    from agents import resonant_reference
    return [list(a) for a in resonant_reference.CONSTANT_ACTIONS]


# spec of the resonant-drive task at easy (docs/tasks.md, VibroResonantDrive-v0; a choice of
# the task): mean |V - V*| <= 10 mm/s (10 % of the top setpoint) and the tray never strikes
RESONANT_SPEC = {"tracking_error": 10e-3, "striking": 0.0}


def _resonant_spec(metrics: dict):
    err, strikes = metrics.get("tracking_error"), metrics.get("striking")
    if err is None or strikes is None:
        return False, "no tracking_error / striking metric"
    ok = err <= RESONANT_SPEC["tracking_error"] and strikes <= RESONANT_SPEC["striking"]
    return bool(ok), (f"mean |V - V*| = {1e3 * err:.1f} mm/s (spec <= 10 mm/s), striking "
                      f"{strikes:g} per episode (spec 0)")


def _dosing(name):
    def factory(env_id, difficulty, plant_split):
        from agents import dosing_reference
        return getattr(dosing_reference, name)(env_id, difficulty, plant_split)
    factory.__name__ = f"dosing_{name}"
    return factory


def _dosing_constants() -> list:
    from agents import dosing_reference
    return [list(c) for c in dosing_reference.CONSTANTS]


# spec of the dosing task at easy (OIML R 61's preset limit on the mean error of fills):
# |mean bias| <= 0.25 MPD (the metric bias_over_mpd) -- docs/tasks.md, VibroDosing-v0
def _dosing_spec(metrics: dict):
    bias = metrics.get("bias_over_mpd")
    if bias is None:
        return False, "no bias_over_mpd metric"
    return bool(abs(bias) <= 0.25), f"mean bias = {bias:+.2f} MPD (spec |bias| <= 0.25 MPD)"


CONTROLLERS: dict[str, dict] = {
    "VibroDosing-v0": {
        "reference": _dosing("reference"),
        "oracle": _dosing("oracle"),
        "constants": _dosing_constants(),
        "spec": _dosing_spec,
        # a fill times out after 0.1 s, so a 5-step episode closes fills (rewards are paid
        # at a close only)
        "smoke_kwargs": {"stiffness_scale": 100.0, "max_episode_steps": 5,
                         "task_options": {"timeout": 0.1, "off_time": 0.05}},
    },
    # the same plant and controllers scored as a filling line (vibrogym.env.dosing_line)
    "VibroDosing-v1": {
        "reference": _dosing("reference"),
        "oracle": _dosing("oracle"),
        "constants": _dosing_constants(),
        "spec": _dosing_spec,
        # fills time out after 0.1 s within a 0.25 s episode of 5 steps
        "smoke_kwargs": {"stiffness_scale": 100.0, "max_episode_steps": 5,
                         "task_options": {"timeout": 0.1, "off_time": 0.05, "duration": 0.25}},
    },
    "VibroResonantDrive-v0": {
        "reference": _resonant("reference"),
        "oracle": _resonant("oracle"),
        "constants": _resonant_constants(),
        "spec": _resonant_spec,
    },
    "VibroConveyor-v0": {
        "reference": _conveyor_reference,
        "oracle": None,          # none yet: the entry task has no oracle of issue 15
        # 0.03 .. 0.2 mm at 100 Hz (0.1 mm is the paper's point)
        "constants": _at_100hz(3e-5, 5e-5, 7e-5, 1e-4, 1.5e-4, 2e-4),
        "spec": _conveyor_spec,
        "smoke_kwargs": {"n_particles": 8, "stiffness_scale": 100.0, "control_interval": 0.02,
                         "max_episode_steps": 5},
    },
    "VibroFeedRate-v0": {
        "reference": _feed_rate_reference,
        "oracle": _feed_rate_oracle,
        # the lookup amplitudes of 21, 42, 64, 88, 112, 136 g/s (agents/feed_rate_pi.py)
        "constants": _at_100hz(4.5e-5, 6e-5, 8e-5, 1e-4, 1.2e-4, 1.5e-4),
        "spec": _feed_rate_spec,
        # a tiny soft feeder (tests/test_feed_rate.py): 60 particles, a 0.1 m trough
        "smoke_kwargs": {"stiffness_scale": 100.0, "control_interval": 0.05,
                         "scene_overrides": {"n_particles": 60, "trough_length": 0.1},
                         "feed_rate": {"horizon": 2.0, "step_every": (0.5, 1.0),
                                       "blockage_duration": 0.3},
                         "max_episode_steps": 5},
    },
}
# VibroSurge-v0 (branch surge): reference, oracle, constants, spec and smoke kwargs
from agents import surge_reference  # noqa: E402
CONTROLLERS["VibroSurge-v0"] = surge_reference.TASK_ENTRY
CONTROLLERS["VibroSurge-v1"] = surge_reference.TASK_ENTRY     # smaller dumps, same controllers


def registered() -> tuple:
    """The env ids with an entry."""
    return tuple(CONTROLLERS)


def _entry(env_id: str) -> dict:
    if env_id not in CONTROLLERS:
        invalid("env_id", env_id, "an env id of agents/task_controllers.CONTROLLERS ("
                + ", ".join(CONTROLLERS) + ")")
    return CONTROLLERS[env_id]


def make_controller(env_id: str, role: str, difficulty=None, plant_split=None):
    """The ``role`` ("reference" | "oracle") controller of ``env_id`` for that level and
    split.  Raises ``NotImplementedError`` when the task has no such controller (yet)."""
    choice("role", role, ROLES)
    factory = _entry(env_id).get(role)
    if factory is None:
        raise NotImplementedError(f"{env_id} has no {role} controller registered in "
                                  "agents/task_controllers.py")
    return factory(env_id, difficulty, plant_split)


def constants(env_id: str) -> list:
    """The constant actions of ``env_id`` for the best-constant search."""
    return [list(map(float, a)) for a in _entry(env_id).get("constants", ())]


def spec(env_id: str):
    """The task's spec function ``fn(metrics) -> (met, text)`` or None."""
    return _entry(env_id).get("spec")


def smoke_kwargs(env_id: str) -> dict:
    """``gymnasium.make`` keywords of a tiny version of ``env_id`` (any registered id)."""
    if env_id in CONTROLLERS and "smoke_kwargs" in CONTROLLERS[env_id]:
        return copy.deepcopy(CONTROLLERS[env_id]["smoke_kwargs"])
    return copy.deepcopy(SMOKE_ONLY.get(env_id, DEFAULT_SMOKE_KWARGS))
