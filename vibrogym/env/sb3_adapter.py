"""Stable-Baselines3 ``VecEnv`` over a Gymnasium ``VectorEnv`` (the native vector env).

SB3 expects the old vector API: ``step`` returns (obs, rewards, dones, infos)
with one info dict per sub-env, finished sub-envs already reset, the last
observation of a finished episode in ``info["terminal_observation"]`` and
``info["TimeLimit.truncated"]`` for time limits.  The adapter runs the vector
env in ``SAME_STEP`` autoreset mode, which gives exactly that.  Requires the
``rl`` extra (stable-baselines3).
"""
from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode

try:
    from stable_baselines3.common.vec_env.base_vec_env import VecEnv
except ImportError as exc:  # pragma: no cover - exercised only without the rl extra
    raise ImportError("vibrogym.env.sb3_adapter needs stable-baselines3: pip install -e '.[rl]'") from exc


def _split_infos(infos: dict, n: int) -> list[dict]:
    """Gymnasium's dict-of-arrays infos (with ``_key`` masks) -> one dict per sub-env."""
    out: list[dict] = [{} for _ in range(n)]
    for key, value in infos.items():
        if key.startswith("_"):
            continue
        mask = infos.get("_" + key)
        for i in range(n):
            if mask is None or mask[i]:
                out[i][key] = value[i] if not isinstance(value, dict) else \
                    {k: v[i] for k, v in value.items() if not k.startswith("_")}
    return out


class SB3VecEnv(VecEnv):
    """Present a Gymnasium vector env (``autoreset_mode`` SAME_STEP) as an SB3 VecEnv."""

    def __init__(self, vector_env):
        mode = vector_env.metadata.get("autoreset_mode")
        if mode != AutoresetMode.SAME_STEP:
            raise ValueError(f"vector_env autoreset_mode = {mode!r} is invalid: SB3VecEnv needs "
                             "AutoresetMode.SAME_STEP (make_vec(..., autoreset_mode='same_step'))")
        self.venv = vector_env
        super().__init__(vector_env.num_envs, vector_env.single_observation_space,
                         vector_env.single_action_space)
        self.render_mode = getattr(vector_env, "render_mode", None)
        self._actions: np.ndarray | None = None

    def reset(self):
        seeds = None if all(sd is None for sd in self._seeds) else list(self._seeds)
        options = self._options[0] if self._options and self._options[0] else None
        obs, infos = self.venv.reset(seed=seeds, options=options)
        self._reset_seeds()
        self._reset_options()
        self.reset_infos = _split_infos(infos, self.num_envs)
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions, dtype=np.float32)

    def step_wait(self):
        obs, rewards, terminated, truncated, infos = self.venv.step(self._actions)
        dones = np.logical_or(terminated, truncated)
        per_env = _split_infos(infos, self.num_envs)
        final = infos.get("final_obs")
        for i in np.flatnonzero(dones):
            per_env[i]["terminal_observation"] = final[i]
            per_env[i]["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
        return obs, rewards.astype(np.float32), dones, per_env

    def close(self) -> None:
        self.venv.close()

    def get_attr(self, attr_name: str, indices=None) -> list[Any]:
        return [getattr(self.venv, attr_name) for _ in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        setattr(self.venv, attr_name, value)

    def env_method(self, method_name: str, *method_args, indices=None, **method_kwargs):
        fn = getattr(self.venv, method_name)
        return [fn(*method_args, **method_kwargs) for _ in self._get_indices(indices)]

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        return [False for _ in self._get_indices(indices)]

    def get_images(self):
        frames = self.venv.render()
        return list(frames) if frames is not None else [None] * self.num_envs
