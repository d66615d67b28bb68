"""Controllers and the episode loop: one protocol and one loop for every policy on an env.

This module owns how anything that chooses actions meets a (single, possibly wrapped)
Gymnasium env: open-loop schedules, classical references, oracles and learned policies
all follow :class:`Controller`, and :func:`run_episode` is the only episode loop.

* :class:`Controller` -- ``reset(obs, info, env)`` once per episode, after ``env.reset``
  (``env`` is given so a controller can read the env's configuration, e.g.
  ``env.unwrapped.cfg.amplitude_range``); ``act(obs, info) -> action`` once per step, with
  the latest observation and info (the reset's on the first step, then each step's).
* :func:`as_controller` -- a Controller as is; a Stable-Baselines3 model (anything with
  ``predict(obs, deterministic=True)``), optionally with its ``VecNormalize`` statistics
  (the object or the path of its pickle); or any callable ``obs -> action``.
* :func:`run_episode` -- reset, then act / step until the episode ends (or ``max_steps``),
  returning an :class:`Episode`: the return, the steps, rewards, actions, observations and
  the per-step values of the chosen ``info`` keys as arrays.
* :func:`json_text` (from :mod:`vibrogym.jsonout`) -- JSON of records and summaries,
  with null for non-finite numbers.
"""
from __future__ import annotations

import pickle
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Iterable, Protocol, runtime_checkable

import numpy as np

from .jsonout import json_text
from .validation import integer, invalid

__all__ = ["Controller", "CallablePolicy", "SB3Policy", "Episode", "as_controller",
           "run_episode", "json_text"]


@runtime_checkable
class Controller(Protocol):
    """What :func:`run_episode` drives: ``reset`` once per episode, ``act`` once per step."""

    def reset(self, obs, info: dict, env) -> None:
        """Start an episode: ``obs, info`` are what ``env.reset`` returned."""

    def act(self, obs, info: dict):
        """The action for the next step, given the latest observation and info."""


class CallablePolicy:
    """A plain callable ``obs -> action`` as a :class:`Controller` (no state)."""

    def __init__(self, fn: Callable):
        if not callable(fn):
            invalid("policy", fn, "a callable obs -> action")
        self.fn = fn

    def reset(self, obs, info, env) -> None:
        pass

    def act(self, obs, info):
        return self.fn(obs)

    def __repr__(self) -> str:
        return f"CallablePolicy({self.fn!r})"


class SB3Policy:
    """A Stable-Baselines3 / sb3-contrib model as a :class:`Controller`: deterministic
    ``predict``.

    ``normalize``: the model's ``VecNormalize`` (an object with ``normalize_obs``) or the
    path of its pickle (``vecnormalize.pkl``); observations are normalised with its
    statistics, which are not updated.  ``frame_stack``: the number of observations the
    model was trained on stacked (SB3's ``VecFrameStack``: zeros before the episode's first
    observation, newest last, normalisation before stacking as rl-zoo3 wraps them; 1 =
    none).  ``recurrent``: carry the LSTM state of a recurrent policy (sb3-contrib's
    ``RecurrentPPO``) across steps, reset with the episode.  ``reset`` checks that the
    env's observation (x ``frame_stack``) and action shapes are the model's.
    """

    def __init__(self, model, normalize=None, frame_stack: int = 1, recurrent: bool = False):
        if not callable(getattr(model, "predict", None)):
            invalid("model", model, "an object with predict(obs, deterministic=True)")
        if isinstance(normalize, (str, Path)):
            with open(normalize, "rb") as fh:
                normalize = pickle.load(fh)
        if normalize is not None and not callable(getattr(normalize, "normalize_obs", None)):
            invalid("normalize", normalize, "None, a VecNormalize or the path of its pickle")
        if normalize is not None:
            normalize.training = False          # evaluation: statistics stay fixed
            normalize.norm_reward = False
        if isinstance(frame_stack, bool) or not isinstance(frame_stack, (int, np.integer)) \
                or frame_stack < 1:
            invalid("frame_stack", frame_stack, "an integer >= 1")
        self.model, self.normalize = model, normalize
        self.frame_stack, self.recurrent = int(frame_stack), bool(recurrent)
        self.stack = None
        self.state = None
        self.episode_start = True

    def reset(self, obs, info, env) -> None:
        for kind in ("observation", "action"):
            want = getattr(getattr(self.model, kind + "_space", None), "shape", None)
            have = getattr(getattr(env, kind + "_space", None), "shape", None)
            if want is None or have is None:
                continue
            have = tuple(have)
            if kind == "observation" and self.frame_stack > 1:
                have = (have[0] * self.frame_stack,) + have[1:]
            if tuple(want) != have:
                stacked = f" (x frame_stack {self.frame_stack})" if kind == "observation" \
                    and self.frame_stack > 1 else ""
                raise ValueError(f"the model's {kind} space has shape {tuple(want)} but the env's"
                                 f"{stacked} has {have}: the model was trained on another env")
        self.stack = None
        self.state = None
        self.episode_start = True

    def _observation(self, obs) -> np.ndarray:
        o = np.asarray(obs, dtype=np.float32)
        if self.normalize is not None:
            o = np.asarray(self.normalize.normalize_obs(o), dtype=np.float32)
        if self.frame_stack == 1:
            return o
        if self.stack is None:                   # VecFrameStack after a reset: zeros, newest last
            self.stack = np.zeros((self.frame_stack,) + o.shape, dtype=np.float32)
        self.stack = np.roll(self.stack, -1, axis=0)
        self.stack[-1] = o
        return np.concatenate(list(self.stack), axis=0)

    def act(self, obs, info):
        o = self._observation(obs)
        if self.recurrent:
            action, self.state = self.model.predict(
                o, state=self.state, episode_start=np.array([self.episode_start]),
                deterministic=True)
            self.episode_start = False
            return action
        action, _state = self.model.predict(o, deterministic=True)
        return action

    def __repr__(self) -> str:
        extra = f", frame_stack={self.frame_stack}" if self.frame_stack > 1 else ""
        return f"{type(self).__name__}({type(self.model).__name__}{extra})"


def as_controller(policy, normalize=None) -> Controller:
    """``policy`` as a :class:`Controller`.

    A Controller is returned as is; an object with ``predict`` (an SB3 model) becomes an
    :class:`SB3Policy` (``normalize``: its VecNormalize or the pickle's path); any other
    callable ``obs -> action`` a :class:`CallablePolicy`.
    """
    if normalize is not None and not callable(getattr(policy, "predict", None)):
        invalid("normalize", normalize, "None unless the policy is an SB3 model")
    if isinstance(policy, Controller):
        return policy
    if callable(getattr(policy, "predict", None)):
        return SB3Policy(policy, normalize)
    if callable(policy):
        return CallablePolicy(policy)
    invalid("policy", policy, "a Controller (reset(obs, info, env), act(obs, info)), an SB3 "
            "model (predict) or a callable obs -> action")


@dataclass
class Episode:
    """One episode of :func:`run_episode` (n steps).

    ``episode_return``: sum of the rewards; ``rewards`` (n,); ``actions`` (n, ...) as given
    to ``env.step``; ``observations`` (n + 1, ...) from the reset's on; ``info``: for each
    recorded key, its per-step values (array of n); ``reset_info``: the reset's info;
    ``terminated`` / ``truncated``: how the last step ended (both False when ``max_steps``
    stopped the loop first).
    """
    episode_return: float
    steps: int
    rewards: np.ndarray
    actions: np.ndarray
    observations: np.ndarray
    info: dict
    reset_info: dict
    terminated: bool
    truncated: bool
    seed: int | None = None
    options: dict | None = None
    meta: dict = field(default_factory=dict)

    def __len__(self) -> int:
        return self.steps

    def to_dict(self) -> dict:
        """Plain Python (lists, floats; see :func:`json_text` for the JSON)."""
        return {"episode_return": self.episode_return, "steps": self.steps,
                "rewards": self.rewards.tolist(), "actions": self.actions.tolist(),
                "info": {k: np.asarray(v).tolist() for k, v in self.info.items()},
                "terminated": self.terminated, "truncated": self.truncated,
                "seed": self.seed, "options": self.options, "meta": dict(self.meta)}


def _check_single_env(env) -> None:
    if getattr(env, "num_envs", None) is not None or not callable(getattr(env, "step", None)):
        invalid("env", env, "a single Gymnasium env (wrapped or not), not a vector env: "
                "run one episode per sub-env")


def run_episode(env, controller, seed: int | None = None, options: dict | None = None,
                max_steps: int | None = None, record: Iterable[str] | str = ()) -> Episode:
    """Run one episode of ``env`` (a single env) under ``controller``.

    ``controller``: anything :func:`as_controller` takes.  ``env.reset(seed=seed,
    options=options)``, ``controller.reset(obs, info, env)``, then ``act`` / ``step`` until
    the env terminates or truncates, or after ``max_steps`` steps.  ``record``: the info
    keys whose per-step values to keep (each step's info must have them), or ``"all"``
    (every key of the first step's info).
    """
    _check_single_env(env)
    ctrl = as_controller(controller)
    max_steps = integer("max_steps", max_steps, "None or an integer >= 1", lambda v: v >= 1,
                        none_ok=True)
    if isinstance(record, str) and record != "all":
        invalid("record", record, '"all" or a sequence of info keys')
    keys = None if record == "all" else tuple(record)
    obs, info = env.reset(seed=seed, options=options)
    reset_info = info
    ctrl.reset(obs, info, env)
    shape = getattr(env.action_space, "shape", None)
    rewards, actions, observations = [], [], [obs]
    values: dict[str, list] = {}
    terminated = truncated = False
    while max_steps is None or len(rewards) < max_steps:
        action = ctrl.act(obs, info)
        if shape is not None and np.shape(action) != tuple(shape):
            raise ValueError(f"{ctrl!r} returned an action of shape {np.shape(action)}; the "
                             f"env's action space has shape {tuple(shape)}")
        obs, reward, terminated, truncated, info = env.step(action)
        if keys is None:
            keys = tuple(info)
        for k in keys:
            if k not in info:
                raise KeyError(f"record key {k!r} is not in the step's info (it has "
                               + ", ".join(map(repr, info)) + ")")
            values.setdefault(k, []).append(info[k])
        rewards.append(float(reward))
        actions.append(np.asarray(action))
        observations.append(obs)
        if terminated or truncated:
            break
    return Episode(float(np.sum(rewards)), len(rewards), np.asarray(rewards, dtype=float),
                   np.asarray(actions), np.asarray(observations),
                   {k: np.asarray(v) for k, v in values.items()}, reset_info,
                   bool(terminated), bool(truncated), seed,
                   None if options is None else dict(options), {"controller": repr(ctrl)})


