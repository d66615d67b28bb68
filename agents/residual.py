"""Residual learners: a policy that learns a correction on top of a task's classical reference.

This module owns what a *residual* controller is (Johannink et al., "Residual reinforcement
learning for robot control", ICRA 2019; Silver et al., "Residual policy learning",
arXiv:1812.06298): the drive applied to the plant is

    a = clip(a_base + scale * a_res, -1, 1)

with a_base the action of a base :class:`vibrogym.control.Controller` (the task's shipped
reference of ``agents/task_controllers.py``) and a_res in [-1, 1]^d the learner's action.
The learner observes the env's observation with a_base appended, so it sees what the loop
is about to do.  A fresh policy (a_res ~ 0) is the reference: learning starts at the
reference's score and can only add what the reference leaves on the table.  This is how
a learned controller would be commissioned on a real feeder: on top of the existing loop,
within a bounded authority ``scale`` (a fraction of the action range).

* :class:`ResidualEnv` -- a single env with the residual action and the augmented
  observation, for training (``agents/train.py --residual reference``).
* :class:`ResidualController` -- the same composition at evaluation: a trained model's
  :class:`vibrogym.control.SB3Policy` plus a fresh base controller, as one Controller
  (``agents.learned.load_learner`` returns it for a residual model's directory).
* :func:`base_controller` -- the base Controller of a (task, role, difficulty).

The base controller is called exactly once per env step, with the latest observation and
info, as :func:`vibrogym.control.run_episode` calls any controller, so training and
evaluation see the same sequence of base actions.

**Interlock after the learned layer** (``interlock=True``; off by default, so the models
trained before it reproduce).  A base with protective limits (the resonant drive's
over-stroke cut and duty slew limit) exposes them as ``base.interlock(action) -> action``;
the composed drive then passes through it last, so the residual's authority never reaches
past the base's protection -- the learned layer sits *before* the safety chain, as a
deployed feeder would wire it.  ``info["interlocked"]`` says when it changed the drive.
Asking for it on a base without the method is a ``ValueError``.
"""
from __future__ import annotations

import gymnasium as gym
import numpy as np

__all__ = ["ResidualEnv", "ResidualController", "base_controller", "interlocked", "BASES"]

BASES = ("reference",)      # the roles of agents/task_controllers.py a residual can sit on


def base_controller(env_id: str, base: str, difficulty=None, plant_split=None):
    """The base Controller ``base`` (one of :data:`BASES`) of task ``env_id``."""
    if base not in BASES:
        raise ValueError(f"residual = {base!r} is invalid: one of {', '.join(BASES)} (the "
                         "reference of agents/task_controllers.py; the oracle reads the true "
                         "plant and is no base for a deployable controller)")
    from agents.task_controllers import make_controller
    return make_controller(env_id.split(":")[-1], base, difficulty or None, plant_split)


def _check_scale(scale) -> float:
    if isinstance(scale, bool) or not isinstance(scale, (int, float)) or not 0 < scale <= 2:
        raise ValueError(f"residual_scale = {scale!r} is invalid: a number in (0, 2] (the "
                         "residual's authority as a fraction of the action range's half-width)")
    return float(scale)


def _check_interlock(base, interlock) -> bool:
    if not isinstance(interlock, bool):
        raise ValueError(f"interlock = {interlock!r} is invalid: True or False")
    if interlock and not callable(getattr(base, "interlock", None)):
        raise ValueError(f"interlock = True is invalid for the base {base!r}: it has no "
                         "interlock(action) method (VibroResonantDrive-v0's reference has)")
    return interlock


def interlocked(base, applied: np.ndarray, interlock: bool) -> tuple[np.ndarray, bool]:
    """``applied`` through ``base.interlock`` when ``interlock`` (module docstring);
    (the drive, whether the interlock changed it)."""
    if not interlock:
        return applied, False
    out = np.asarray(base.interlock(applied), np.float64).reshape(applied.shape)
    return out, bool(np.any(out != applied))


def _augmented_box(obs_space: gym.spaces.Box, act_space: gym.spaces.Box) -> gym.spaces.Box:
    low = np.concatenate([np.asarray(obs_space.low, np.float32).ravel(),
                          np.asarray(act_space.low, np.float32).ravel()])
    high = np.concatenate([np.asarray(obs_space.high, np.float32).ravel(),
                           np.asarray(act_space.high, np.float32).ravel()])
    return gym.spaces.Box(low, high, dtype=np.float32)


class ResidualEnv(gym.Wrapper):
    """``env`` with the residual action a_res in [-1, 1]^d and the observation
    [obs, a_base] (module docstring).  ``info["base_action"]`` and ``info["applied_action"]``
    record each step's two actions."""

    def __init__(self, env: gym.Env, base, scale: float = 0.25, interlock: bool = False):
        super().__init__(env)
        if not isinstance(env.action_space, gym.spaces.Box):
            raise ValueError(f"ResidualEnv needs a Box action space, not {env.action_space}")
        self.base, self.scale = base, _check_scale(scale)
        self.interlock = _check_interlock(base, interlock)
        self.low = np.asarray(env.action_space.low, np.float64)     # actions in float64, as
        self.high = np.asarray(env.action_space.high, np.float64)   # the controllers give them
        self.observation_space = _augmented_box(env.observation_space, env.action_space)
        self.action_space = gym.spaces.Box(-1.0, 1.0, env.action_space.shape, np.float32)
        self.base_action = None

    def _observe(self, obs, info):
        self.base_action = np.clip(np.asarray(self.base.act(obs, info), np.float64),
                                   self.low, self.high)
        return np.concatenate([np.asarray(obs, np.float32).ravel(),
                               self.base_action.astype(np.float32)])

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        self.base.reset(obs, info, self.env)
        return self._observe(obs, info), info

    def step(self, action):
        applied = np.clip(self.base_action + self.scale * np.asarray(action, np.float64),
                          self.low, self.high)
        applied, locked = interlocked(self.base, applied, self.interlock)
        obs, reward, terminated, truncated, info = self.env.step(applied)
        info = dict(info, base_action=self.base_action, applied_action=applied,
                    interlocked=locked)
        return self._observe(obs, info), reward, terminated, truncated, info


class _AugmentedSpaces:
    """What :meth:`vibrogym.control.SB3Policy.reset` checks: the residual env's spaces
    (with ``history``'s features appended when there is one)."""

    def __init__(self, env, scale_space, history=None):
        self.observation_space = _augmented_box(env.observation_space, env.action_space)
        if history is not None:
            from agents.history import extended_box
            self.observation_space = extended_box(self.observation_space, history.size)
        self.action_space = scale_space


class ResidualController:
    """A trained residual ``policy`` (a Controller on the augmented observation, e.g.
    :class:`vibrogym.control.SB3Policy`) on top of ``base`` (a Controller), as one
    Controller: a = clip(a_base + scale * policy([obs, a_base]), low, high), then the
    base's interlock when ``interlock``.  ``history`` (an ``agents.history.LagDeltas``, or
    None): its features are appended to [obs, a_base], as ``agents.history.HistoryEnv``
    appends them in training."""

    def __init__(self, policy, base, scale: float, interlock: bool = False, history=None):
        self.policy, self.base, self.scale = policy, base, _check_scale(scale)
        self.interlock = _check_interlock(base, interlock)
        self.history = history
        self.low = self.high = None

    def reset(self, obs, info, env) -> None:
        self.low = np.asarray(env.action_space.low, np.float64)
        self.high = np.asarray(env.action_space.high, np.float64)
        self.base.reset(obs, info, env)
        box = gym.spaces.Box(-1.0, 1.0, env.action_space.shape, np.float32)
        if self.history is not None:
            self.history.bind(env.unwrapped.obs_names).reset(obs)
        self.policy.reset(obs, info, _AugmentedSpaces(env, box, self.history))

    def act(self, obs, info):
        base = np.clip(np.asarray(self.base.act(obs, info), np.float64), self.low, self.high)
        seen = np.concatenate([np.asarray(obs, np.float32).ravel(), base.astype(np.float32)])
        if self.history is not None:
            seen = np.concatenate([seen, self.history(seen)])
        res = np.asarray(self.policy.act(seen, info), np.float64)
        applied = np.clip(base + self.scale * res.reshape(base.shape), self.low, self.high)
        return interlocked(self.base, applied, self.interlock)[0]

    def __repr__(self) -> str:
        lock = ", interlock" if self.interlock else ""
        hist = f", {self.history!r}" if self.history is not None else ""
        return (f"ResidualController({self.policy!r} on {self.base!r}, scale={self.scale:g}"
                f"{lock}{hist})")
