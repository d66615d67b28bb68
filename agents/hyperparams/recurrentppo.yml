# RecurrentPPO (sb3-contrib, LSTM policy) hyperparameters for the vibrogym tasks
# (rl-zoo3 format; see ppo.yml): the policy for the partially observed tasks (sensor
# lag, noise, dropout, unseen plant parameters) besides frame stacking (--frame-stack).
VibroConveyor-v0: &rppo_base
  policy: MlpLstmPolicy
  n_timesteps: 300000
  n_envs: 8
  env_kwargs: {plant_split: train}
  normalize: {norm_obs: true, norm_reward: true, clip_obs: 10.0}
  n_steps: 128
  batch_size: 256
  n_epochs: 10
  gamma: 0.95
  gae_lambda: 0.9
  learning_rate: 3.0e-4
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: {lstm_hidden_size: 64, n_lstm_layers: 1, enable_critic_lstm: true,
                  net_arch: [64]}
VibroFeedRate-v0:
  <<: *rppo_base
  env_kwargs: {plant_split: train, difficulty: medium}
  n_steps: 256
  gamma: 0.98
  gae_lambda: 0.95
default:
  <<: *rppo_base
  n_steps: 256
  gamma: 0.98
  gae_lambda: 0.95
