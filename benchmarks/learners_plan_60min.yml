# What fits in ~60 min on the 2 cores (docs/benchmark.md, compute plan): about 125 k env
# steps of VibroConveyor-v0 in all at the measured 16-19 env steps per CPU-second per
# worker (2 workers), evaluation included -- one seed per algorithm, 5 evaluation
# episodes, VibroConveyor-v0 only (a VibroFeedRate-v0 evaluation alone, 300-interval
# episodes on the feeder scene, would take most of the hour).  A smoke-sized benchmark,
# not one that can show a learner at the reference.
#   python benchmarks/learners.py --plan benchmarks/learners_plan_60min.yml --workers 2
episodes: 5
validation_episodes: 1
splits: [test_interp, test_extrap]
tasks:
  VibroConveyor-v0:
    difficulties: [null]
    constants: [[-0.785714, 0.5], [-0.428571, 0.5], [-0.071429, 0.5]]   # 0.05, 0.1, 0.15 mm at 100 Hz
    learners:
      sac: {timesteps: 40000, seeds: [0]}
      tqc: {timesteps: 40000, seeds: [0]}
      ppo: {timesteps: 30000, seeds: [0]}
quick:
  tasks: [VibroConveyor-v0]
  episodes: 1
  validation_episodes: 1
  timesteps: 64
  train:
    ppo: {num_envs: 2, hp: {n_steps: 32, batch_size: 32}}
    sac: {num_envs: 2, hp: {learning_starts: 16, batch_size: 16}}
    tqc: {num_envs: 2, hp: {learning_starts: 16, batch_size: 16}}
