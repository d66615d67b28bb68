"""Where a surge controller loses its return: one evaluation episode in blocks of 2 s.

For each controller, one episode of the evaluation protocol (seed, held-out pile 100 +
k % 4, medium, ``test_interp``) and per 2 s block the supply's mean rate Q_in (g/s), the
mean output Q_1s (g/s), the smoothness, spill and starvation terms of the reward summed
over the block, and the mean hopper level (particles).  Controllers: ``reference``,
``oracle`` or ``constantxF`` (100 Hz at the flow map's amplitude for F x Q_nom).

    python benchmarks/surge_trace.py --env-id VibroSurge-v1 --seed 10001 --controllers constantx2.0,reference
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import vibrogym  # noqa: E402,F401  (registers the ids)
from agents.surge_reference import constant_actions  # noqa: E402
from agents.task_controllers import make_controller  # noqa: E402

BLOCK_STEPS = 20


def trace(env_id: str, seed: int, controller: str, difficulty="medium", split="test_interp"):
    """Rows (Q_in kg/s, Q_1s kg/s, smooth, spill, starvation, level) per step of one episode."""
    env = gym.make(env_id, difficulty=difficulty, plant_split=split)
    obs, info = env.reset(seed=seed, options={"pile_index": 100 + seed % 4})
    u = env.unwrapped
    if controller.startswith("constantx"):
        action = np.array(constant_actions(factors=(float(controller[9:]),), cfg=u.cfg)[0])
        policy = lambda obs, info: action     # noqa: E731
    else:
        ctrl = make_controller(env_id, controller, difficulty, split)
        ctrl.reset(obs, info, env)
        policy = ctrl.act
    rows, done = [], False
    while not done:
        obs, r, term, trunc, info = env.step(policy(obs, info))
        rows.append((u.task.q_in, info["mass_flow"], info["reward_smooth"],
                     info["reward_spill"], info["reward_starvation"], info["hopper_level"]))
        done = term or trunc
    return np.array(rows)


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--env-id", default="VibroSurge-v1")
    p.add_argument("--seed", type=int, default=10000)
    p.add_argument("--controllers", default="constantx2.0,reference")
    p.add_argument("--difficulty", default="medium")
    p.add_argument("--split", default="test_interp")
    a = p.parse_args(argv)
    dt = gym.spec(a.env_id).kwargs.get("control_interval", 0.1)
    for name in a.controllers.split(","):
        rows = trace(a.env_id, a.seed, name, a.difficulty, a.split)
        print(f"{a.env_id} seed {a.seed} {name}: return terms smooth {rows[:, 2].sum():.2f}, "
              f"spill {rows[:, 3].sum():.2f}, starvation {rows[:, 4].sum():.2f}")
        print("| t (s) | Q_in (g/s) | Q_1s (g/s) | smooth | spill | starvation | level |")
        print("|---|---|---|---|---|---|---|")
        for b in range(0, len(rows), BLOCK_STEPS):
            blk = rows[b:b + BLOCK_STEPS]
            print(f"| {b * dt:.0f}-{(b + len(blk)) * dt:.0f} | {1e3 * blk[:, 0].mean():.1f} | "
                  f"{1e3 * blk[:, 1].mean():.1f} | {blk[:, 2].sum():.2f} | {blk[:, 3].sum():.2f} | "
                  f"{blk[:, 4].sum():.0f} | {blk[:, 5].mean():.1f} |")


if __name__ == "__main__":
    main()
