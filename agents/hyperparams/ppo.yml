# PPO hyperparameters for the vibrogym tasks, in the rl-zoo3 format (keys: env ids, or
# "default" for a task without its own entry).  Read by agents/train.py (every key can be
# overridden by a flag) and by rl-zoo3 itself:
#   python -m rl_zoo3.train --algo ppo --env VibroConveyor-v0 --gym-packages vibrogym \
#       -n 500 -f /tmp/logs --conf-file agents/hyperparams/ppo.yml
# agents/ppo.py (the older PPO-only program) reads the algorithm's keys of this file too.
# normalize: VecNormalize of observations and rewards; env_kwargs.plant_split: training
# plants (evaluation uses test_interp / test_extrap).
VibroConveyor-v0:
  policy: MlpPolicy
  n_timesteps: 300000
  n_envs: 8
  env_kwargs: {plant_split: train}
  normalize: {norm_obs: true, norm_reward: true, clip_obs: 10.0}
  n_steps: 128          # per env; x n_envs per update
  batch_size: 256
  n_epochs: 10
  gamma: 0.95           # 20-interval (1 s) horizon: the bed responds within ~0.1 s
  gae_lambda: 0.9
  learning_rate: 3.0e-4
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: {net_arch: [64, 64]}
VibroConveyorThroughput-v0:
  policy: MlpPolicy
  n_timesteps: 80000
  n_envs: 8
  normalize: {norm_obs: true, norm_reward: true, clip_obs: 10.0}
  n_steps: 128
  batch_size: 256
  n_epochs: 10
  gamma: 0.95
  gae_lambda: 0.9
  learning_rate: 3.0e-4
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: {net_arch: [64, 64]}
VibroFeedRate-v0:
  policy: MlpPolicy
  n_timesteps: 300000
  n_envs: 8
  env_kwargs: {plant_split: train, difficulty: medium}
  normalize: {norm_obs: true, norm_reward: true, clip_obs: 10.0}
  n_steps: 256          # 0.1 s intervals: 25.6 s of each env per update
  batch_size: 256
  n_epochs: 10
  gamma: 0.98           # 50 intervals (5 s): the scale lags 0.2 s, the flow window is 1 s
  gae_lambda: 0.95
  learning_rate: 3.0e-4
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: {net_arch: [64, 64]}
default:                # the tasks of issue 15 without an entry of their own yet
  policy: MlpPolicy
  n_timesteps: 300000
  n_envs: 8
  env_kwargs: {plant_split: train}
  normalize: {norm_obs: true, norm_reward: true, clip_obs: 10.0}
  n_steps: 256
  batch_size: 256
  n_epochs: 10
  gamma: 0.98
  gae_lambda: 0.95
  learning_rate: 3.0e-4
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: {net_arch: [64, 64]}
