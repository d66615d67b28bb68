# The learners' benchmark plan of issue 16's protocol (benchmarks/learners.py): per task the
# difficulties to train and evaluate, per learner the env-step budget per seed and the
# seeds.  Every task of the suite, every algorithm on >= 1 seed, 3 seeds of each task's
# best candidate (the residual SAC on the reference, agents/residual.py; on
# VibroConveyor-v0 also plain SAC), 10 evaluation episodes per (controller, seed, split).
# Compute (docs/benchmark.md, "Compute plan"): ~2.0 M env steps of training; at the
# training rates measured on this 2-core machine on 2026-12-17 (8-15 env steps/s per
# single-thread process, gradient steps included) about 52 h of one core, ~26 h on the
# two cores, plus ~3 h of evaluation -- run it in pieces (it resumes) or on a Dask cluster
# (--address).  benchmarks/learners_plan_2h.yml is what has run (docs/benchmark.md);
# benchmarks/learners_plan_60min.yml a one-hour check of the pipeline.  Other keys of a
# learner are agents/train.py flags (TrainArgs fields; "hp": hyperparameter overrides).
episodes: 10                 # evaluation episodes per (controller, seed, split)
validation_episodes: 2       # per learning-curve point (training split)
splits: [test_interp, test_extrap]
tasks:
  VibroConveyor-v0:      # the entry task: no difficulty levels
    difficulties: [null]
    learners:
      sac: {timesteps: 60000, seeds: [0, 1, 2]}
      tqc: {timesteps: 60000, seeds: [0]}
      ppo: {timesteps: 200000, seeds: [0]}
      recurrentppo: {timesteps: 100000, seeds: [0]}
      sac_residual_c: {algo: sac, residual: reference, residual_scale: 0.25, timesteps: 20000,
                       seeds: [0, 1, 2], eval_every: 2000, zero_init: true, critic_burn_in: 2000,
                       hp: {gradient_steps: 8, learning_starts: 1000, use_sde_at_warmup: true}}
  VibroResonantDrive-v0:
    difficulties: [medium]
    learners:
      sac: {timesteps: 40000, seeds: [0]}
      tqc: {timesteps: 40000, seeds: [0]}
      ppo: {timesteps: 150000, seeds: [0]}
      recurrentppo: {timesteps: 80000, seeds: [0]}
      sac_residual_c: {algo: sac, residual: reference, residual_scale: 0.25, timesteps: 20000,
                       seeds: [0, 1, 2], eval_every: 2000, zero_init: true, critic_burn_in: 2000,
                       hp: {gradient_steps: 8, learning_starts: 1000, use_sde_at_warmup: true}}
      # the same models with the reference's interlock after the learned layer (no training)
      sac_residual_c_il: {from: sac_residual_c, interlock: true}
  VibroFeedRate-v0:
    difficulties: [medium]
    learners:
      sac: {timesteps: 40000, seeds: [0]}
      tqc: {timesteps: 40000, seeds: [0]}
      ppo: {timesteps: 150000, seeds: [0]}
      recurrentppo: {timesteps: 80000, seeds: [0]}
      sac_residual_c: {algo: sac, residual: reference, residual_scale: 0.25, timesteps: 20000,
                       seeds: [0, 1, 2], eval_every: 2000, zero_init: true, critic_burn_in: 2000,
                       hp: {gradient_steps: 8, learning_starts: 1000, use_sde_at_warmup: true}}
  VibroDosing-v0:
    difficulties: [medium]
    learners:
      sac: {timesteps: 40000, seeds: [0]}
      tqc: {timesteps: 40000, seeds: [0]}
      ppo: {timesteps: 150000, seeds: [0]}
      recurrentppo: {timesteps: 80000, seeds: [0]}
      sac_residual_c: {algo: sac, residual: reference, residual_scale: 0.25, timesteps: 20000,
                       seeds: [0, 1, 2], eval_every: 2000, zero_init: true, critic_burn_in: 2000,
                       hp: {gradient_steps: 8, learning_starts: 1000, use_sde_at_warmup: true}}
  VibroDosing-v1:        # the filling line (2400-step episodes): not trained yet
    difficulties: [medium]
    learners:
      sac: {timesteps: 40000, seeds: [0]}
      tqc: {timesteps: 40000, seeds: [0]}
      ppo: {timesteps: 150000, seeds: [0]}
      recurrentppo: {timesteps: 80000, seeds: [0]}
      sac_residual_c: {algo: sac, residual: reference, residual_scale: 0.25, timesteps: 20000,
                       seeds: [0, 1, 2], eval_every: 2000, zero_init: true, critic_burn_in: 2000,
                       hp: {gradient_steps: 8, learning_starts: 1000, use_sde_at_warmup: true}}
  VibroSurge-v0:         # 0.1 s intervals
    difficulties: [medium]
    learners:
      sac: {timesteps: 30000, seeds: [0]}
      tqc: {timesteps: 30000, seeds: [0]}
      ppo: {timesteps: 100000, seeds: [0]}
      recurrentppo: {timesteps: 60000, seeds: [0]}
      sac_residual_c: {algo: sac, residual: reference, residual_scale: 0.25, timesteps: 20000,
                       seeds: [0, 1, 2], eval_every: 2000, zero_init: true, critic_burn_in: 2000,
                       hp: {gradient_steps: 8, learning_starts: 1000, use_sde_at_warmup: true}}
  VibroSurge-v1:         # dumps half the size, twice as often: not trained yet
    difficulties: [medium]
    learners:
      sac: {timesteps: 30000, seeds: [0]}
      tqc: {timesteps: 30000, seeds: [0]}
      ppo: {timesteps: 100000, seeds: [0]}
      recurrentppo: {timesteps: 60000, seeds: [0]}
      sac_residual_c: {algo: sac, residual: reference, residual_scale: 0.25, timesteps: 20000,
                       seeds: [0, 1, 2], eval_every: 2000, zero_init: true, critic_burn_in: 2000,
                       hp: {gradient_steps: 8, learning_starts: 1000, use_sde_at_warmup: true}}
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
