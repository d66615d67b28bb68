"""Native vector env: N conveyors whose DEM advances in one batched compiled call.

``VibroConveyorVectorEnv`` holds N :class:`VibroConveyorEnv` instances for
everything around the physics (action map, setpoints, observation, reward,
cached piles -- :mod:`vibrogym.env.task`), and steps their simulations
together with :class:`vibrogym.batch.BatchSimulation` (one thread per world,
bit-identical to stepping each alone).  Sub-env i reset with seed s + i is
step for step the single env reset with seed s + i.

Autoreset: ``NEXT_STEP`` (default; a finished sub-env is reset on the next
``step`` call, which returns its first observation with reward 0) or
``SAME_STEP`` (reset inside the step that finished it: as in gymnasium's
``SyncVectorEnv``, that sub-env's entries of ``infos`` are its new episode's reset
info, and its last observation and step info are in ``infos["final_obs"]`` /
``infos["final_info"]``).  Truncation
after ``max_episode_steps`` is handled here: by default the task's registered episode
length (``registration.TASK_EPISODE_STEPS``, e.g. 600 for ``task="feed_rate"``), the
value ``gymnasium.make_vec`` passes for its id; None never truncates.

Rendering: ``render_mode="rgb_array"`` -- ``render()`` returns the tuple of the sub-envs'
frames; ``"human"`` -- the sub-envs' frames tiled in one live matplotlib window
(:class:`vibrogym.env.render.HumanViewer`, headless-safe), drawn after every ``reset`` and
``step``; ``render()`` then returns None.
"""
from __future__ import annotations

import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from .. import validation as V
from ..batch import BatchSimulation
from .conveyor_env import VibroConveyorEnv
from .render import HumanViewer, tile_frames
from .registration import MAX_EPISODE_STEPS, TASK_EPISODE_STEPS

_MODES = {"next_step": AutoresetMode.NEXT_STEP, "same_step": AutoresetMode.SAME_STEP}


def _autoreset_mode(value) -> AutoresetMode:
    if isinstance(value, AutoresetMode) and value != AutoresetMode.DISABLED:
        return value
    if isinstance(value, str) and value.lower() in _MODES:
        return _MODES[value.lower()]
    V.invalid("autoreset_mode", value, "'next_step' or "
                     "'same_step' (or the AutoresetMode members)")


class VibroConveyorVectorEnv(VectorEnv):
    """``num_envs`` copies of ``VibroConveyorEnv(**kwargs)`` stepped by one batched call."""

    def __init__(self, num_envs: int = 1, *, max_episode_steps: int | None | str = "task",
                 autoreset_mode="next_step", render_mode=None, **kwargs):
        V.integer("num_envs", num_envs, "an integer >= 1", lambda v: v >= 1)
        if isinstance(max_episode_steps, str) and max_episode_steps == "task":
            # built directly (gymnasium.make_vec passes the id's own): the task's registered length
            max_episode_steps = TASK_EPISODE_STEPS.get(kwargs.get("task", "setpoint"),
                                                       MAX_EPISODE_STEPS)
        V.integer("max_episode_steps", max_episode_steps, "None or an integer >= 1",
                  lambda v: v >= 1, none_ok=True)
        if "n_particles" in (kwargs.get("randomize") or {}):
            raise ValueError("randomize['n_particles'] is invalid for the vector env: all "
                             "sub-envs must have the same particle count")
        mode = _autoreset_mode(autoreset_mode)
        V.choice("render_mode", render_mode, (None,) + tuple(VibroConveyorEnv.metadata[
            "render_modes"]))
        # "human": the sub-envs make frames, this env shows them tiled in one window
        sub_mode = "rgb_array" if render_mode == "human" else render_mode
        self.envs = [VibroConveyorEnv(render_mode=sub_mode, **kwargs)
                     for _ in range(int(num_envs))]
        self.num_envs = int(num_envs)
        self.max_episode_steps = None if max_episode_steps is None else int(max_episode_steps)
        self.render_mode = render_mode
        first = self.envs[0]
        self.single_observation_space = first.observation_space
        self.single_action_space = first.action_space
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.metadata = {"autoreset_mode": mode, "render_modes": first.metadata["render_modes"],
                         "render_fps": first.metadata["render_fps"]}
        self.viewer = HumanViewer(self.metadata["render_fps"], "vibrogym (vector)") \
            if render_mode == "human" else None
        self.batch: BatchSimulation | None = None
        self._elapsed = np.zeros(self.num_envs, dtype=np.int64)
        self._needs_reset = np.zeros(self.num_envs, dtype=bool)

    # ------------------------------------------------------------------ reset
    def _seeds(self, seed):
        if seed is None:
            return [None] * self.num_envs
        if isinstance(seed, (int, np.integer)) and not isinstance(seed, bool):
            return [int(seed) + i for i in range(self.num_envs)]
        seeds = list(seed)
        if len(seeds) != self.num_envs:
            raise ValueError(f"seed has {len(seeds)} entries, expected num_envs = {self.num_envs}")
        return seeds

    def _reset_one(self, i, seed=None, options=None):
        obs, info = self.envs[i].reset(seed=seed, options=options)
        self._elapsed[i] = 0
        self._needs_reset[i] = False
        if self.batch is not None:
            self.batch.replace(i, self.envs[i].sim)
        return obs, info

    def reset(self, *, seed=None, options=None):
        """Reset every sub-env; ``seed`` int s gives sub-env i the seed s + i."""
        seeds = self._seeds(seed)
        self.batch = None
        obs, infos = [], {}
        for i in range(self.num_envs):
            o, info = self._reset_one(i, seeds[i], options)
            obs.append(o)
            infos = self._add_info(infos, info, i)
        self.batch = BatchSimulation([env.sim for env in self.envs])
        if self.render_mode == "human":
            self.render()
        return np.stack(obs), infos

    # ------------------------------------------------------------------- step
    def step(self, actions):
        if self.batch is None:
            raise RuntimeError("VibroConveyorVectorEnv.step() called before reset()")
        actions = np.asarray(actions)
        if actions.shape != self.action_space.shape:
            raise ValueError(f"actions have shape {actions.shape}, expected "
                             f"{self.action_space.shape}")
        n = self.num_envs
        obs = [None] * n
        rewards = np.zeros(n, dtype=np.float64)
        terminated = np.zeros(n, dtype=bool)
        truncated = np.zeros(n, dtype=bool)
        env_infos: list = [None] * n
        restarting = self._needs_reset.copy()         # NEXT_STEP: reset instead of stepping
        for i in np.flatnonzero(restarting):
            obs[i], env_infos[i] = self._reset_one(int(i))
        pending = {}
        todo = np.zeros(n, dtype=np.int64)
        for i in range(n):
            if not restarting[i]:
                pending[i] = self.envs[i].begin_step(actions[i])
                todo[i] = self.envs[i].steps_per_interval
        self.batch.step(todo)
        for i, job in pending.items():
            o, r, term, _trunc, env_infos[i] = self.envs[i].finish_step(job)
            self._elapsed[i] += 1
            obs[i], rewards[i], terminated[i] = o, r, term
            truncated[i] = (self.max_episode_steps is not None
                            and self._elapsed[i] >= self.max_episode_steps and not term)
        done = terminated | truncated
        same_step = self.metadata["autoreset_mode"] == AutoresetMode.SAME_STEP
        infos: dict = {}
        for i in range(n):        # the order and shapes of gymnasium's SyncVectorEnv
            if same_step and done[i]:
                infos = self._add_info(infos, {"final_obs": obs[i], "final_info": env_infos[i]}, i)
                obs[i], env_infos[i] = self._reset_one(i)
            infos = self._add_info(infos, env_infos[i], i)
        self._needs_reset = np.zeros(n, dtype=bool) if same_step else done
        if self.render_mode == "human":
            self.render()
        return np.stack(obs), rewards, terminated, truncated, infos

    # ----------------------------------------------------------------- render
    def render(self):
        if self.render_mode is None:
            return None
        frames = tuple(env.render() for env in self.envs)
        if self.render_mode == "human":
            self.viewer.show(tile_frames(frames))
            return None
        return frames

    def close_extras(self, **kwargs):
        if self.viewer is not None:
            self.viewer.close()
        for env in self.envs:
            env.close()
