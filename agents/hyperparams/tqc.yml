# TQC (sb3-contrib) hyperparameters for the vibrogym tasks (rl-zoo3 format; see ppo.yml
# and sac.yml: the same settings plus TQC's truncation of the critics' top quantiles).
VibroConveyor-v0: &tqc_base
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
  top_quantiles_to_drop_per_net: 2
  use_sde: true
  sde_sample_freq: 8
  policy_kwargs: {log_std_init: -3, net_arch: [128, 128], n_critics: 2, n_quantiles: 25}
VibroFeedRate-v0:
  <<: *tqc_base
  env_kwargs: {plant_split: train, difficulty: medium}
  gamma: 0.98
default:
  <<: *tqc_base
  gamma: 0.98
