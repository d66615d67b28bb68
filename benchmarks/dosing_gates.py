"""Measure the gates of VibroDosing-v0 (issue 15 item 5; docs/tasks.md): random, constant,
naive-cut, reference and oracle returns at medium / test_interp, the reference's physical
spec at easy / test_interp, with vibrogym.benchmark.evaluate (fixed evaluation seeds,
held-out piles).  Resumable: each row is appended to the JSON-lines file ``--out`` and
skipped when it is there.  ``--episodes`` (default 6) per controller, ``--random-episodes``
(default 4: every random fill times out, 20 s simulated per episode) and
``--constant-episodes`` (default 1) per constant candidate (a constant drive never cuts the
feed: every fill but those of the "off" drive times out; docs/tasks.md).

    python benchmarks/dosing_gates.py --out benchmarks/data/dosing_gates.jsonl
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

from agents import dosing_reference as D  # noqa: E402
from vibrogym import benchmark as B  # noqa: E402

ENV = "VibroDosing-v0"


def rows(episodes: int, constant_episodes: int, random_episodes: int):
    yield "reference_easy", D.reference(), "easy", episodes
    yield "reference", D.reference(), "medium", episodes
    yield "oracle", D.oracle(), "medium", episodes
    yield "random", B.random_policy(seed=0), "medium", random_episodes
    yield "naive_cut", D.NaiveCut(), "medium", episodes
    for c in D.CONSTANTS:
        yield f"constant {c}", B.constant_policy(c), "medium", constant_episodes


def speed(n_envs: int = 16, steps: int = 20) -> dict:
    """env-steps/s of the native vector env (gymnasium.make_vec, ``n_envs`` sub-envs, random
    actions) over ``steps`` steps after a warm-up step (compile, pile cache)."""
    import gymnasium as gym
    import numpy as np
    venv = gym.make_vec(ENV, num_envs=n_envs)
    venv.reset(seed=0)
    rng = np.random.default_rng(0)
    venv.step(rng.uniform(-1, 1, (n_envs, 2)))
    t0 = time.perf_counter()
    for _ in range(steps):
        venv.step(rng.uniform(-1, 1, (n_envs, 2)))
    wall = time.perf_counter() - t0
    venv.close()
    return {"n_envs": n_envs, "steps": steps, "wall_s": wall,
            "env_steps_per_s": n_envs * steps / wall, "load_avg_1min": os.getloadavg()[0]}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="benchmarks/data/dosing_gates.jsonl")
    ap.add_argument("--episodes", type=int, default=6)
    ap.add_argument("--constant-episodes", type=int, default=1)
    ap.add_argument("--random-episodes", type=int, default=4)
    ap.add_argument("--split", default="test_interp")
    ap.add_argument("--speed", action="store_true",
                    help="only measure env-steps/s of make_vec(N=16) (20 steps, random actions)")
    args = ap.parse_args(argv)
    if args.speed:
        print(json.dumps(speed()), flush=True)
        return 0
    done = set()
    if os.path.exists(args.out):
        with open(args.out) as f:
            done = {json.loads(line)["name"] for line in f if line.strip()}
    for name, policy, difficulty, n in rows(args.episodes, args.constant_episodes,
                                                   args.random_episodes):
        if name in done:
            continue
        t0 = time.perf_counter()
        res = B.evaluate(ENV, policy, difficulty=difficulty, plant_split=args.split,
                         episodes=n)
        row = {"name": name, "difficulty": difficulty, "plant_split": args.split,
               "episodes": n, "mean_return": res.mean_return, "std_return": res.std_return,
               "returns": res.returns, "lengths": res.lengths, "metrics": res.metrics,
               "policy": res.policy, "wall_s": time.perf_counter() - t0}
        with open(args.out, "a") as f:
            f.write(json.dumps(row) + "\n")
        print(f"{name}: J = {res.mean_return:.3f} +- {res.std_return:.3f} "
              f"({n} episodes, {row['wall_s']:.0f} s) {res.metrics}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
