"""Stable-Baselines3 ``VecEnv`` over a Gymnasium ``VectorEnv`` (the native vector env).

SB3 expects the old vector API: ``step`` returns (obs, rewards, dones, infos)
with one info dict per sub-env, finished sub-envs already reset, the last
observation of a finished episode in ``info["terminal_observation"]``,
``info["TimeLimit.truncated"]`` for time limits and the new episode's reset info in
``reset_infos``, as SB3's ``DummyVecEnv`` does.  The adapter runs the vector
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
    """Gymnasium's dict-of-arrays infos (with ``_key`` masks) -> one dict per sub-env;
    nested dicts (``final_info``, ``mass_balance``, ...) are split the same way, at any depth."""
    out: list[dict] = [{} for _ in range(n)]
    for key, value in infos.items():
        if key.startswith("_"):
            continue
        mask = infos.get("_" + key)
        parts = _split_infos(value, n) if isinstance(value, dict) else None
        for i in range(n):
            if mask is None or mask[i]:
                out[i][key] = parts[i] if parts is not None else value[i]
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
        for i in np.flatnonzero(dones):    # SB3: the last step's info; the reset's info aside
            reset_info = per_env[i]
            step_info = reset_info.pop("final_info")
            step_info["terminal_observation"] = reset_info.pop("final_obs")
            step_info["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
            self.reset_infos[i] = reset_info
            per_env[i] = step_info
        return obs, rewards.astype(np.float32), dones, per_env

    def close(self) -> None:
        self.venv.close()

    # the sub-envs: a native vector env's ``envs``; any other vector env counts as one
    def _targets(self, indices) -> list:
        envs = getattr(self.venv, "envs", None)
        if envs is None:
            return [self.venv for _ in self._get_indices(indices)]
        return [envs[i] for i in self._get_indices(indices)]

    def get_attr(self, attr_name: str, indices=None) -> list[Any]:
        """The attribute of each sub-env (through its wrappers), as SB3's DummyVecEnv."""
        return [env.get_wrapper_attr(attr_name) for env in self._targets(indices)]

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        """Set the attribute on each sub-env of ``indices``."""
        for env in self._targets(indices):
            setattr(env, attr_name, value)

    def env_method(self, method_name: str, *method_args, indices=None, **method_kwargs):
        """Call the method of each sub-env of ``indices``; one result per sub-env."""
        return [env.get_wrapper_attr(method_name)(*method_args, **method_kwargs)
                for env in self._targets(indices)]

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        """Whether each sub-env is wrapped by ``wrapper_class`` (the native vector env's
        sub-envs are bare, so False unless a wrapper was put around them)."""
        from stable_baselines3.common.env_util import is_wrapped
        return [is_wrapped(env, wrapper_class) for env in self._targets(indices)]

    def get_images(self):
        frames = self.venv.render()
        return list(frames) if frames is not None else [None] * self.num_envs
