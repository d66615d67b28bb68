"""Gate numbers of ``VibroSurge-v0``: random, constants, reference and oracle in one batch.

Runs every (controller, episode) pair as one sub-env of a single native vector env (the
physics of all of them in one batched call, 2 threads), with the seeds and reset options
of :func:`vibrogym.benchmark.evaluate` (episode k: seed 10_000 + k, ``pile_index`` 100 +
k % 4), so each episode equals the one ``evaluate`` runs (vector env = single env step for
step).  Prints one JSON object per controller (mean return, its standard deviation over
episodes, the task's metrics) and, with ``--out``, writes them as a JSON list.

    python benchmarks/surge_gates.py --difficulty medium --split test_interp --episodes 4
    python benchmarks/surge_gates.py --episodes 50 --controllers reference --steps 600 \
        --task-options '{"supply_period": [12, 18]}' --out ref.json     # a design variant
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import vibrogym  # noqa: E402,F401
from agents.surge_reference import CONSTANTS, SurgeLevelP, SurgeOracle  # noqa: E402
from vibrogym.batch import BatchSimulation  # noqa: E402
from vibrogym.benchmark import (RESET_OPTIONS, METRICS, evaluation_seeds,  # noqa: E402
                                random_policy, constant_policy)
from vibrogym.control import Episode  # noqa: E402
from vibrogym.env.registration import ENV_IDS, EPISODE_STEPS  # noqa: E402
from vibrogym.env.vector_env import VibroConveyorVectorEnv  # noqa: E402

ENV_ID = "VibroSurge-v0"


def controllers(names):
    out = {}
    for name in names:
        if name == "random":
            out[name] = lambda: random_policy(seed=0)
        elif name == "reference":
            out[name] = SurgeLevelP
        elif name == "oracle":
            out[name] = SurgeOracle
        elif name.startswith("constant"):
            i = int(name[len("constant"):])
            out[name] = (lambda a: lambda: constant_policy(a))(CONSTANTS[i])
        else:
            raise SystemExit(f"unknown controller {name!r}")
    return out


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--difficulty", default="medium")
    p.add_argument("--split", default="test_interp")
    p.add_argument("--episodes", type=int, default=4)
    p.add_argument("--controllers", default="random,constant1,constant2,constant3,reference,oracle")
    p.add_argument("--steps", type=int, default=EPISODE_STEPS[ENV_ID])
    p.add_argument("--task-options", default=None,
                   help="JSON object of SurgeConfig fields (the env's task_options), e.g. a variant")
    p.add_argument("--out", default=None)
    args = p.parse_args(argv)
    task_kwargs = {}
    if args.task_options:
        task_kwargs["task_options"] = {k: tuple(v) if isinstance(v, list) else v
                                       for k, v in json.loads(args.task_options).items()}
    makers = controllers(args.controllers.split(","))
    seeds = evaluation_seeds(0, args.episodes)
    jobs = [(name, k) for name in makers for k in range(args.episodes)]
    t0 = time.perf_counter()
    venv = VibroConveyorVectorEnv(len(jobs), max_episode_steps=None, **ENV_IDS[ENV_ID],
                                  difficulty=args.difficulty, plant_split=args.split,
                                  **task_kwargs)
    ctrls, obs = [], []
    for i, (name, k) in enumerate(jobs):
        c = makers[name]()
        if callable(getattr(c, "seed_episode", None)):
            c.seed_episode(seeds[k])
        o, info = venv.envs[i].reset(seed=seeds[k], options=RESET_OPTIONS[ENV_ID](k))
        c.reset(o, info, venv.envs[i])
        ctrls.append(c)
        obs.append(o)
    venv.batch = BatchSimulation([e.sim for e in venv.envs])   # what VectorEnv.reset builds
    metric_fn = METRICS[ENV_ID]
    rec = {key: [[] for _ in jobs] for key in metric_fn.record}
    rewards = np.zeros((len(jobs), args.steps))
    actions = np.zeros((len(jobs), args.steps, 2))
    infos = [{} for _ in jobs]
    for step in range(args.steps):
        act = np.stack([c.act(o, inf) for c, o, inf in zip(ctrls, obs, infos)])
        o_all, r, term, trunc, info = venv.step(act)
        obs = list(o_all)
        rewards[:, step] = r
        actions[:, step] = act
        infos = [{k: v[i] for k, v in info.items()
                  if not k.startswith("_") and not isinstance(v, dict)}
                 for i in range(len(jobs))]
        for key in rec:
            for i in range(len(jobs)):
                rec[key][i].append(infos[i][key])
        if np.any(term):
            raise SystemExit(f"an episode terminated at step {step}: {np.flatnonzero(term)}")
    wall = time.perf_counter() - t0
    results = []
    for name in makers:
        idx = [i for i, (n, _k) in enumerate(jobs) if n == name]
        rets = rewards[idx].sum(axis=1)
        mets = []
        for i in idx:
            ep = Episode(float(rewards[i].sum()), args.steps, rewards[i], actions[i],
                         np.zeros((args.steps + 1, 1)), {k: np.asarray(v[i]) for k, v in rec.items()},
                         {}, False, True)
            mets.append(metric_fn(ep))
        res = {"controller": name, "policy": repr(ctrls[idx[0]]), "difficulty": args.difficulty,
               "plant_split": args.split, "episodes": len(idx), "steps": args.steps,
               "task_options": task_kwargs.get("task_options"),
               "mean_return": float(rets.mean()), "std_return": float(rets.std()),
               "returns": [round(float(v), 3) for v in rets],
               **{k: float(np.mean([m[k] for m in mets])) for k in mets[0]}}
        results.append(res)
        print(json.dumps(res), flush=True)
    print(json.dumps({"wall_s": round(wall, 1), "sub_envs": len(jobs), "steps": args.steps,
                      "env_steps_per_s": round(len(jobs) * args.steps / wall, 1)}), flush=True)
    if args.out:
        Path(args.out).write_text(json.dumps(results, indent=1) + "\n")


if __name__ == "__main__":
    main()
