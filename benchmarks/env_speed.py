"""Environment throughput: env-steps/s and real-time factor (``docs/env.md``).

    python benchmarks/env_speed.py [--seconds 5] [--markdown out.md]

Measured with ``gymnasium.utils.performance`` on ``VibroConveyor-v0`` (the
default periodic bed of 40 paper particles, 0.05 s control interval):
the single env, the native vector env (N = 1, 4, 16 on 2 numba threads) and
SB3's ``SubprocVecEnv`` of single envs (N = 2, one process per core), each at
the ``fast`` (the env's default) and ``paper`` fidelity presets (envs/fidelity/,
docs/speed_accuracy.md).  Real-time factor = simulated seconds per wall second.
Environments are warmed up (numba compile, pile cache) before timing.
"""
from __future__ import annotations

import argparse
import sys
import time

import gymnasium as gym
import numba as nb
from gymnasium.utils.performance import benchmark_step, benchmark_vector_step

import vibrogym  # noqa: F401

ENV_ID = "vibrogym:VibroConveyor-v0"
SETTINGS = {"fast": {"fidelity": "fast"}, "paper": {"fidelity": "paper"}}


def control_interval(kwargs) -> float:
    return gym.make(ENV_ID, **kwargs).unwrapped.cfg.control_interval


def warm(env):
    """Compile the kernels and fill the settled-pile cache before timing."""
    for k in range(env.unwrapped.pile_cache_size if hasattr(env.unwrapped, "pile_cache_size")
                   else env.unwrapped.envs[0].pile_cache_size):
        env.reset(seed=k, options={"pile_index": k})
        env.step(env.action_space.sample())


def single(kwargs, seconds):
    env = gym.make(ENV_ID, **kwargs)
    warm(env)
    return benchmark_step(env, target_duration=seconds, seed=0)


def native(kwargs, n, seconds, threads=2):
    nb.set_num_threads(min(threads, nb.config.NUMBA_NUM_THREADS))
    venv = gym.make_vec(ENV_ID, num_envs=n, **kwargs)
    warm(venv)
    return benchmark_vector_step(venv, target_duration=seconds, seed=0)


def _make(kwargs):
    def thunk():
        return gym.make(ENV_ID, **kwargs)
    return thunk


def subproc(kwargs, n, seconds):
    from stable_baselines3.common.vec_env import SubprocVecEnv
    import numpy as np
    venv = SubprocVecEnv([_make(kwargs) for _ in range(n)])
    for k in range(4):       # fill each worker's pile cache (pile_cache_size = 4)
        venv.set_options({"pile_index": k})
        venv.reset()
        venv.step(np.zeros((n, 2), dtype=np.float32))
    steps, start = 0, time.time()
    while time.time() - start < seconds:
        venv.step(np.random.uniform(-1, 1, size=(n, 2)).astype(np.float32))
        steps += n
    rate = steps / (time.time() - start)
    venv.close()
    return rate


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=5.0, help="timing window per case (s)")
    parser.add_argument("--markdown", default=None, help="write the table to this file")
    args = parser.parse_args(argv)
    rows = []
    for label, kwargs in SETTINGS.items():
        ci = control_interval(kwargs)
        cases = [("single env", lambda: single(kwargs, args.seconds))]
        cases += [(f"native vector env N={n} (2 threads)",
                   lambda n=n: native(kwargs, n, args.seconds)) for n in (1, 4, 16)]
        try:
            import stable_baselines3  # noqa: F401
            cases.append(("SB3 SubprocVecEnv N=2", lambda: subproc(kwargs, 2, args.seconds)))
        except ImportError:
            pass
        for name, fn in cases:
            rate = fn()
            rows.append((label, name, rate, rate * ci))
            print(f"{label:14s} {name:36s} {rate:8.1f} env-steps/s  real-time x{rate * ci:6.2f}",
                  flush=True)
    table = ["| fidelity | environment | env-steps/s | real-time factor (all envs) |",
             "|---|---|---|---|"]
    table += [f"| {a} | {b} | {c:.1f} | {d:.2f} |" for a, b, c, d in rows]
    text = "\n".join(table) + "\n"
    if args.markdown:
        with open(args.markdown, "w") as fh:
            fh.write(text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
