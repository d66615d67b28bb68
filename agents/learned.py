"""Learned controllers: the algorithms of ``agents/train.py`` and their saved models as Controllers.

This module owns what a trained model directory is and how it drives an env:

* :data:`ALGOS` -- ``--algo`` name -> (module, class, default policy) of the
  Stable-Baselines3 / sb3-contrib algorithms: ``ppo``, ``sac``, ``tqc``, ``recurrentppo``.
* :class:`LearnedPolicy` -- a :class:`vibrogym.control.Controller` over a model:
  observations normalised with the saved ``VecNormalize`` statistics (fixed), stacked
  over the last ``frame_stack`` intervals as SB3's ``VecFrameStack`` does (zeros before
  the episode's first observation, newest last; normalisation before stacking, as
  rl-zoo3 wraps them), the LSTM state of a recurrent policy carried across steps and
  reset with the episode; deterministic actions.
* :func:`load_learner` -- a model directory (``model.zip``, optional ``vecnormalize.pkl``,
  ``train.json``) as ``(LearnedPolicy, record)``; raises :class:`LearnerError` (a
  ``ValueError``, one line) when something is missing or unreadable.

A model directory is what ``agents/train.py`` writes (``OUT/`` for the final model,
``OUT/best/`` for the best one by the validation curve); ``train.json`` names the algo,
env id, difficulty, plant split, env kwargs and frame stack.
"""
from __future__ import annotations

import json
import pickle
from importlib import import_module
from pathlib import Path

import numpy as np

__all__ = ["ALGOS", "algo_class", "LearnedPolicy", "load_learner", "load_record", "LearnerError"]

ALGOS = {
    "ppo": ("stable_baselines3", "PPO", "MlpPolicy"),
    "sac": ("stable_baselines3", "SAC", "MlpPolicy"),
    "tqc": ("sb3_contrib", "TQC", "MlpPolicy"),
    "recurrentppo": ("sb3_contrib", "RecurrentPPO", "MlpLstmPolicy"),
}


class LearnerError(ValueError):
    """A saved model, its statistics or its training record is missing or unreadable."""


def _one_line(exc: BaseException) -> str:
    return " ".join(f"{type(exc).__name__}: {exc}".split())


def algo_class(algo: str):
    """The algorithm class of ``algo`` (a key of :data:`ALGOS`)."""
    if algo not in ALGOS:
        raise ValueError(f"algo = {algo!r} is invalid: one of {', '.join(ALGOS)}")
    module, name, _policy = ALGOS[algo]
    try:
        return getattr(import_module(module), name)
    except ImportError:
        raise ValueError(f"algo = {algo!r} needs {module}: pip install -e '.[rl]'") from None


class LearnedPolicy:
    """A trained SB3 / sb3-contrib model as a Controller (see the module docstring).

    ``normalize``: a ``VecNormalize`` (or None); ``frame_stack``: the number of stacked
    observations the model was trained on (1 = none); ``recurrent``: carry an LSTM state.
    """

    def __init__(self, model, normalize=None, frame_stack: int = 1, recurrent: bool = False):
        if not callable(getattr(model, "predict", None)):
            raise ValueError(f"model = {model!r} is invalid: an object with predict()")
        if normalize is not None:
            normalize.training = False
            normalize.norm_reward = False
        if int(frame_stack) < 1:
            raise ValueError(f"frame_stack = {frame_stack!r} is invalid: an integer >= 1")
        self.model, self.normalize = model, normalize
        self.frame_stack, self.recurrent = int(frame_stack), bool(recurrent)
        self.stack = None
        self.state = None
        self.episode_start = True

    def reset(self, obs, info, env) -> None:
        want = getattr(self.model.observation_space, "shape", None)
        have = getattr(env.observation_space, "shape", None) if env is not None else None
        if want is not None and have is not None:
            have = (have[0] * self.frame_stack,) + tuple(have[1:])
            if tuple(want) != have:
                raise ValueError(f"the model's observation space has shape {tuple(want)} but the "
                                 f"env's (x frame_stack {self.frame_stack}) has {have}: the model "
                                 "was trained on another env")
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
        action, _ = self.model.predict(o, deterministic=True)
        return action

    def __repr__(self) -> str:
        extra = f", frame_stack={self.frame_stack}" if self.frame_stack > 1 else ""
        return f"LearnedPolicy({type(self.model).__name__}{extra})"


def load_record(model_dir) -> dict:
    """The training record ``train.json`` of ``model_dir`` (or of its parent, for ``best/``)."""
    here = Path(model_dir)
    for path in (here / "train.json", here.parent / "train.json"):
        if path.exists():
            try:
                record = json.loads(path.read_text())
            except (OSError, ValueError) as exc:
                raise LearnerError(f"cannot read the training record {path}: "
                                   f"{_one_line(exc)}") from None
            if not isinstance(record, dict) or record.get("algo") not in ALGOS \
                    or not isinstance(record.get("env_id"), str):
                raise LearnerError(f"the training record {path} is corrupt: it needs algo (one of "
                                   f"{', '.join(ALGOS)}) and a string env_id")
            return record
    raise LearnerError(f"no training record train.json in {here} or {here.parent}")


def load_learner(model_dir) -> tuple[LearnedPolicy, dict]:
    """``(LearnedPolicy, record)`` of the model saved in ``model_dir`` (see the module
    docstring); :class:`LearnerError` (one line) when a file is missing or unreadable."""
    import torch
    torch.set_num_threads(1)
    here = Path(model_dir)
    record = load_record(here)
    cls = algo_class(record["algo"])
    zip_path = here / "model.zip"
    if not zip_path.is_file():
        raise LearnerError(f"no model at {zip_path} (train one with agents/train.py)")
    try:
        model = cls.load(zip_path, device="cpu")
    except Exception as exc:    # noqa: BLE001 - SB3 raises anything on a bad zip
        raise LearnerError(f"cannot load the {record['algo']} model {zip_path}: "
                           f"{_one_line(exc)}") from None
    norm = None
    norm_path = here / "vecnormalize.pkl"
    if norm_path.exists():
        try:
            with open(norm_path, "rb") as fh:
                norm = pickle.load(fh)
        except Exception as exc:    # noqa: BLE001 - unpickling raises anything on a bad file
            raise LearnerError(f"cannot load the VecNormalize statistics {norm_path}: "
                               f"{_one_line(exc)}") from None
    policy = LearnedPolicy(model, norm, frame_stack=max(1, int(record.get("frame_stack", 1))),
                           recurrent=record["algo"] == "recurrentppo")
    return policy, record
