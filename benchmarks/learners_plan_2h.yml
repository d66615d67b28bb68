# What one ~2 h background run on one core can afford (session of 2026-12-17: the VM ran the
# kernels ~4x slower than the speeds in docs/speed.md's first tables, so ~40-60 env steps/s
# per training process; SAC/TQC ~15-20 env steps/s with their gradient steps): the entry
# task with every algorithm, SAC (the sample-efficient candidate) on 3 seeds (run
# 2026-12-17: 6458 s wall, 85,720 env steps; docs/benchmark.md).  5 evaluation
# episodes per (controller, seed, split).  Far below benchmarks/learners_plan.yml: a first
# measured row per algorithm, not a budget that can be expected to reach the reference.
#   NUMBA_NUM_THREADS=1 python benchmarks/learners.py --plan benchmarks/learners_plan_2h.yml
episodes: 5
validation_episodes: 1
splits: [test_interp, test_extrap]
tasks:
  VibroConveyor-v0:
    difficulties: [null]
    constants: [[-0.785714, 0.5], [-0.428571, 0.5], [-0.071429, 0.5]]   # 0.05, 0.1, 0.15 mm at 100 Hz
    learners:
      sac: {timesteps: 15000, seeds: [0, 1, 2]}
      ppo: {timesteps: 20000, seeds: [0]}
      tqc: {timesteps: 10000, seeds: [0]}
      recurrentppo: {timesteps: 10000, seeds: [0]}
      # residual SAC on the PI reference (agents/residual.py; third run, 2026-12-17: 657 /
      # 977 / 979 s of training; test_interp 101.9 [99.9, 103.1], paired +1.7 [+0.7, +2.7])
      sac_residual: {algo: sac, residual: reference, residual_scale: 0.25, timesteps: 10000,
                     seeds: [0, 1, 2], eval_episodes: 3, eval_every: 2000,
                     hp: {gradient_steps: 8, learning_starts: 1000}}
  # second run (2026-12-17): the resonant drive, the issue-15 task that passes its gates;
  # 60,432 env steps, 4311 s of training.  SAC and PPO of the committed rows trained on the
  # build before that day's schedule/drift change, TQC and RecurrentPPO on the shipped one
  # (docs/benchmark.md); a fresh run trains all four on the shipped build
  VibroResonantDrive-v0:
    difficulties: [medium]
    constants: [[-0.2, 0.0], [0.0, 0.0], [0.2, 0.0]]   # duty 0.4 / 0.5 / 0.6 at 100 Hz (the gates' best of 12 is [0.0, -0.2]: 96 Hz)
    learners:
      sac: {timesteps: 10000, seeds: [0, 1, 2]}
      ppo: {timesteps: 10000, seeds: [0]}
      tqc: {timesteps: 10000, seeds: [0]}
      recurrentppo: {timesteps: 10000, seeds: [0]}
      # third run (2026-12-17): SAC at 4x the env steps and update-to-data 1 (8 gradient
      # steps per 8 transitions instead of 2: ~22 ms each on this VM against ~60 ms of
      # simulation per transition), 3 validation episodes per curve point.  Not finished:
      # seed 0 was stopped at 8 k steps (-270 / -381 on validation at 4 k / 8 k against the
      # reference's -177) to give its core to sac_residual; resumable from its checkpoint
      sac_utd1: {algo: sac, timesteps: 40000, seeds: [0, 1], eval_episodes: 3,
                 eval_every: 4000, hp: {gradient_steps: 8}}
      # residual SAC (agents/residual.py): a correction of authority 0.25 on top of the
      # reference cascade, 8 single envs in DummyVecEnv, update-to-data 1 (run 2026-12-17:
      # 2538 / 2363 / 1591 s; test_interp 119.7 [114.2, 124.5], paired +15.3 [+5.6, +24.8])
      sac_residual: {algo: sac, residual: reference, residual_scale: 0.25, timesteps: 20000,
                     seeds: [0, 1, 2], eval_episodes: 3, eval_every: 2000,
                     hp: {gradient_steps: 8, learning_starts: 1000}}
      # the same with residual policy learning's start-up (fourth run, below): does the
      # recipe the full plan uses keep the gain where the plain one has it?
      sac_residual_c: {algo: sac, residual: reference, residual_scale: 0.25, timesteps: 10000,
                       seeds: [0], eval_episodes: 3, eval_every: 2000, zero_init: true,
                       critic_burn_in: 2000,
                       hp: {gradient_steps: 8, learning_starts: 1000, use_sde_at_warmup: true}}
      # the same models with the reference's interlock after the learned layer (over-stroke
      # cut and duty slew limit, agents/residual.py): evaluation only, no training
      sac_residual_il: {from: sac_residual, interlock: true}
      sac_residual_c_il: {from: sac_residual_c, interlock: true}
  # fourth run (2026-12-17, session 2): the three tasks that do not pass issue 15's gates,
  # one seed each of the residual SAC -- the recipe above (sac_residual) and the same with
  # residual policy learning's start-up (sac_residual_c: a zero-initialised actor output,
  # so the untrained residual is the reference; warm-up transitions from that policy's
  # gSDE noise instead of uniform residuals; 2000 env steps of critic burn-in; a curve
  # point at 0 steps).  The best constant of each task's gates only (these episodes cost
  # 300-600 intervals each).  Figures: docs/benchmark.md, fourth-run reading.
  VibroFeedRate-v0:
    difficulties: [medium]
    constants: [[-0.571429, 0.5]]     # 0.08 mm at 100 Hz: the gates' best constant
    learners:
      sac_residual: {algo: sac, residual: reference, residual_scale: 0.25, timesteps: 12000,
                     seeds: [0, 1, 2], eval_episodes: 2, eval_every: 3000,
                     hp: {gradient_steps: 8, learning_starts: 1000}}
      # commit: false -- the plain recipe's model is the task's residual SAC (better on
      # validation, -101.0 against -104.3)
      sac_residual_c: {algo: sac, residual: reference, residual_scale: 0.25, timesteps: 12000,
                       seeds: [0], eval_episodes: 2, eval_every: 2000, zero_init: true,
                       commit: false,
                       critic_burn_in: 2000,
                       hp: {gradient_steps: 8, learning_starts: 1000, use_sde_at_warmup: true}}
      # sixth run (2026-12-17, session 4): one seed of each remaining algorithm from scratch
      # (the protocol's "at least 1 for every other (task, algorithm)"), 8 k env steps,
      # 1 validation episode per curve point; PPO / RecurrentPPO with 128-step rollouts
      # (8 updates of 8 x 128)
      tqc: {timesteps: 8000, seeds: [0], eval_episodes: 1, eval_every: 2000}
      ppo: {timesteps: 8192, seeds: [0], eval_episodes: 1, eval_every: 2048, hp: {n_steps: 128}}
      recurrentppo: {timesteps: 8192, seeds: [0], eval_episodes: 1, eval_every: 2048,
                     hp: {n_steps: 128}}
  VibroSurge-v0:
    difficulties: [medium]
    constants: [[-0.630, 0.5]]        # 1.15 Q_nom (0.072 mm at 100 Hz): the gates' best
    # the textbook feed-forward of the upstream rate signal on the reference (docs/tasks.md)
    comparisons: {feedforward: "agents.surge_reference:SurgeLevelPFF"}
    learners:
      # seventh run (2026-12-18): the observation has the upstream rate signal (supply_rate,
      # docs/tasks.md); every earlier surge learner (fifth and sixth runs: SAC, TQC and PPO
      # from scratch, the LSTM residual, residuals with and without a strided history --
      # all below or tied with the reference) trained on the observation without it and is
      # withdrawn (docs/benchmark.md keeps their numbers).  Residual SAC on the reference:
      # authority 0.5 (a supply at 2.5 Q_nom needs about +0.05 mm, 0.36 of the action's
      # half-range), zero-initialised, critic burn-in, entropy coefficient from 0.01 (a
      # surge step's reward is about -0.25: from 1 the entropy bonus outweighs it)
      # (run to 12 k first; validation still rising, so resumed to 20 k on all three seeds)
      # commit: false since the eighth run: sac_residual_lin below holds the task's SAC model
      sac_residual: {algo: sac, residual: reference, residual_scale: 0.5, timesteps: 20000,
                     seeds: [0, 1, 2], eval_episodes: 3, eval_every: 3000, zero_init: true,
                     critic_burn_in: 2000, checkpoint_every: 3000, commit: false,
                     hp: {gradient_steps: 8, learning_starts: 1000, use_sde_at_warmup: true,
                          ent_coef: auto_0.01}}
      # eighth run (2026-12-18): the same residual with a linear actor (the action mean is
      # one linear layer of the normalised observation; the critic keeps its 128 x 128 net).
      # The seventh run's net actor chattered (action TV 62-75 against the feed-forward's
      # 10.5) and peaked mid-run; the feed-forward it should find is linear in supply_rate.
      sac_residual_lin: {algo: sac, residual: reference, residual_scale: 0.5, timesteps: 15000,
                         seeds: [0, 1, 2], eval_episodes: 3, eval_every: 3000, zero_init: true,
                         critic_burn_in: 2000, checkpoint_every: 3000,
                         hp: {gradient_steps: 8, learning_starts: 1000, use_sde_at_warmup: true,
                              ent_coef: auto_0.01,
                              policy_kwargs: {log_std_init: -3,
                                              net_arch: {pi: [], qf: [128, 128]}}}}
      # from scratch on the 31-entry observation (eighth run), as on feed rate and dosing
      # (8 k env steps, 1 validation episode per point); TQC on 3 seeds after seed 0's test
      # (+45.8 paired); commit: false for SAC -- the residual holds the task's SAC model
      sac: {timesteps: 8000, seeds: [0], eval_episodes: 1, eval_every: 2000, commit: false}
      tqc: {timesteps: 8000, seeds: [0, 1, 2], eval_episodes: 1, eval_every: 2000}
      # from scratch, as on feed rate and dosing (8 k env steps, 128-step rollouts)
      ppo: {timesteps: 8192, seeds: [0], eval_episodes: 1, eval_every: 2048, hp: {n_steps: 128}}
      recurrentppo: {timesteps: 8192, seeds: [0], eval_episodes: 1, eval_every: 2048,
                     hp: {n_steps: 128}}
  VibroDosing-v0:
    difficulties: [medium]
    constants: [[-0.75, 0.5]]         # 0.055 mm at 100 Hz: the gates' best constant
    learners:
      # seeds 1 and 2: fifth run (the protocol's 3 seeds for the task's best learner)
      sac_residual_c: {algo: sac, residual: reference, residual_scale: 0.25, timesteps: 10000,
                       seeds: [0, 1, 2], eval_episodes: 2, eval_every: 2000, zero_init: true,
                       critic_burn_in: 2000,
                       hp: {gradient_steps: 8, learning_starts: 1000, use_sde_at_warmup: true}}
      # fifth run: from scratch; commit: false -- the residual above stays the task's SAC
      # model (best validation -43.1 against -232.1)
      sac: {timesteps: 12000, seeds: [0], eval_episodes: 2, eval_every: 3000, commit: false}
      # sixth run: the remaining algorithms from scratch (as the feed-rate entries)
      tqc: {timesteps: 8000, seeds: [0], eval_episodes: 1, eval_every: 2000}
      ppo: {timesteps: 8192, seeds: [0], eval_episodes: 1, eval_every: 2048, hp: {n_steps: 128}}
      recurrentppo: {timesteps: 8192, seeds: [0], eval_episodes: 1, eval_every: 2048,
                     hp: {n_steps: 128}}
quick:
  tasks: [VibroConveyor-v0]
  episodes: 1
  validation_episodes: 1
  timesteps: 64
  train:
    ppo: {num_envs: 2, hp: {n_steps: 32, batch_size: 32}}
    sac: {num_envs: 2, hp: {learning_starts: 16, batch_size: 16}}
    tqc: {num_envs: 2, hp: {learning_starts: 16, batch_size: 16}}
    recurrentppo: {num_envs: 2, hp: {n_steps: 32, batch_size: 32}}
