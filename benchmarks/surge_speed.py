"""Env-steps/s of VibroSurge-v0 in the native vector env (N = 16, constant drive, 10 steps
after the reset): wall and per CPU-second of the process.  python benchmarks/surge_speed.py"""
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import time, json, numpy as np, gymnasium as gym, vibrogym
from agents.surge_reference import CONSTANTS
venv = gym.make_vec("VibroSurge-v0", num_envs=16)
t0 = time.perf_counter(); c0 = time.process_time()
venv.reset(seed=0)
t1 = time.perf_counter(); c1 = time.process_time()
act = np.tile(np.array(CONSTANTS[2], dtype=np.float32), (16, 1))
n = 10
for _ in range(n):
    venv.step(act)
t2 = time.perf_counter(); c2 = time.process_time()
print(json.dumps({"reset_wall_s": round(t1 - t0, 1), "steps": n, "num_envs": 16,
                  "step_wall_s": round(t2 - t1, 1), "step_cpu_s": round(c2 - c1, 1),
                  "env_steps_per_s": round(16 * n / (t2 - t1), 2),
                  "env_steps_per_cpu_s": round(16 * n / (c2 - c1), 2)}))
