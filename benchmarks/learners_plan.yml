# The learners' benchmark plan (benchmarks/learners.py): per task the difficulties to
# train and evaluate, and per algorithm the env-step budget per seed and the seeds.
# Budgets: docs/benchmark.md's compute plan (~1.6 M VibroConveyor-equivalent env
# steps, ~12 h on the 2 cores at the load measured; benchmarks/learners_plan_60min.yml is
# what fits in an hour); other keys of a learner are agents/train.py flags (TrainArgs
# fields; "hp": hyperparameter overrides).  Tasks of issue 15 are added here by id; their
# hyperparameters fall back to the "default" entries of agents/hyperparams/*.yml.
episodes: 10                 # evaluation episodes per (controller, seed, split)
validation_episodes: 2       # per learning-curve point (training split)
splits: [test_interp, test_extrap]
tasks:
  VibroConveyor-v0:
    difficulties: [null]     # the entry task has no difficulty levels
    learners:
      sac: {timesteps: 60000, seeds: [0, 1, 2]}    # the sample-efficient candidate: 3 seeds
      tqc: {timesteps: 60000, seeds: [0]}
      ppo: {timesteps: 200000, seeds: [0]}
      recurrentppo: {timesteps: 100000, seeds: [0]}
  VibroFeedRate-v0:
    difficulties: [medium]
    learners:
      sac: {timesteps: 40000, seeds: [0, 1, 2]}
      tqc: {timesteps: 40000, seeds: [0]}
      ppo: {timesteps: 150000, seeds: [0]}
      recurrentppo: {timesteps: 80000, seeds: [0]}
quick:                       # --quick: a smoke run of the whole pipeline (tiny scene)
  tasks: [VibroConveyor-v0]
  episodes: 1
  validation_episodes: 1
  timesteps: 64
  train:
    ppo: {num_envs: 2, hp: {n_steps: 32, batch_size: 32}}
    sac: {num_envs: 2, hp: {learning_starts: 16, batch_size: 16}}
    tqc: {num_envs: 2, hp: {learning_starts: 16, batch_size: 16}}
    recurrentppo: {num_envs: 2, hp: {n_steps: 32, batch_size: 32}}
