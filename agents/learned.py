"""Learned controllers: the algorithms of ``agents/train.py`` and their saved models as Controllers.

This module owns what a trained model directory is and how it drives an env:

* :data:`ALGOS` -- ``--algo`` name -> (module, class, default policy) of the
  Stable-Baselines3 / sb3-contrib algorithms: ``ppo``, ``sac``, ``tqc``, ``recurrentppo``.
* :class:`LearnedPolicy` -- :class:`vibrogym.control.SB3Policy` (the one Controller over
  an SB3 model): observations normalised with the saved ``VecNormalize`` statistics
  (fixed), stacked over the last ``frame_stack`` intervals as SB3's ``VecFrameStack``
  does, the LSTM state of a recurrent policy carried across steps and reset with the
  episode; deterministic actions.
* :func:`load_learner` -- a model directory (``model.zip``, optional ``vecnormalize.pkl``,
  ``train.json``) as ``(LearnedPolicy, record)`` (a residual model's -- ``train.json``
  names its ``residual`` base -- as ``(agents.residual.ResidualController, record)``); raises :class:`LearnerError` (a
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

from vibrogym.control import SB3Policy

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


class LearnedPolicy(SB3Policy):
    """A trained SB3 / sb3-contrib model as a Controller: :class:`vibrogym.control.SB3Policy`
    (normalisation, frame stacking, LSTM state; see the module docstring), named for the
    models of ``agents/train.py``."""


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


def load_learner(model_dir, interlock: bool | None = None) -> tuple[LearnedPolicy, dict]:
    """``(LearnedPolicy, record)`` of the model saved in ``model_dir`` (see the module
    docstring); :class:`LearnerError` (one line) when a file is missing or unreadable.
    ``interlock`` (residual models): put the base's interlock after the learned layer
    (``agents/residual.py``); None = as the model was trained."""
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
    if record.get("residual"):       # a residual model drives on top of a fresh base controller
        from agents.residual import ResidualController, base_controller
        try:
            base = base_controller(record["env_id"], record["residual"],
                                   record.get("difficulty"), record.get("plant_split"))
            lock = bool(record.get("interlock", False)) if interlock is None else interlock
            history = None
            if record.get("history"):       # lagged differences (agents/history.py)
                from agents.history import LagDeltas
                history = LagDeltas(**record["history"])
            return ResidualController(policy, base, record.get("residual_scale"),
                                      interlock=lock, history=history), record
        except (ValueError, NotImplementedError) as exc:
            raise LearnerError(f"the residual model {zip_path} cannot get its base "
                               f"controller: {_one_line(exc)}") from None
    return policy, record
