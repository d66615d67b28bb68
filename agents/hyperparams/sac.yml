# SAC hyperparameters for the vibrogym tasks (rl-zoo3 format; see ppo.yml).  gSDE
# (use_sde) as rl-zoo3's PyBullet entries: state-dependent exploration noise resampled
# every sde_sample_freq steps, smoother drive commands than white Gaussian noise.
# 8 envs on the native vector env; train_freq 1 / gradient_steps 2: 2 gradient steps per
# 8 transitions (update-to-data 1/4: the gradient cost stays below the env's on 2 cores).
VibroConveyor-v0: &sac_base
  policy: MlpPolicy
  n_timesteps: 100000
  n_envs: 8
  env_kwargs: {plant_split: train}
  normalize: {norm_obs: true, norm_reward: false}
  learning_rate: 7.3e-4
  buffer_size: 100000
  learning_starts: 2000
  batch_size: 256
  tau: 0.02
  gamma: 0.95
  train_freq: 1
  gradient_steps: 2
  ent_coef: auto
  use_sde: true
  sde_sample_freq: 8
  policy_kwargs: {log_std_init: -3, net_arch: [128, 128]}
VibroFeedRate-v0:
  <<: *sac_base
  env_kwargs: {plant_split: train, difficulty: medium}
  gamma: 0.98
default:
  <<: *sac_base
  gamma: 0.98
