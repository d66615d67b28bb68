"""The environment layer: Gymnasium envs over the simulation.

* :mod:`.conveyor_env` -- the single env ``VibroConveyorEnv`` (a thin shell);
* :mod:`.vector_env` -- the native vector env (one batched kernel call per step);
* :mod:`.config` -- the validated env options (:class:`EnvConfig`);
* :mod:`.task` -- the task logic both envs share: action map, schedules, observation,
  reward, per-episode scenes;
* :mod:`.piles` -- the cache of settled piles that makes ``reset`` cheap;
* :mod:`.render` -- the numpy frame renderer;
* :mod:`.registration` -- the Gymnasium ids (run on ``import vibrogym``);
* :mod:`.sb3_adapter` -- a Stable-Baselines3 ``VecEnv`` over the native vector env.

The physics is :class:`vibrogym.Simulation`; it exists once, shared by both envs.
"""
