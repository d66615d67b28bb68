"""Gate numbers of ``VibroSurge-v0``/``-v1``: random, constants, reference, oracle in one batch.

Runs every (controller, episode) pair as one sub-env of a single native vector env (the
physics of all of them in one batched call, 2 threads), with the seeds and reset options
of :func:`vibrogym.benchmark.evaluate` (episode k: seed 10_000 + k, ``pile_index`` 100 +
k % 4), so each episode equals the one ``evaluate`` runs (vector env = single env step for
step).  Prints one JSON object per controller (mean return, its standard deviation over
episodes, the task's metrics) and, with ``--out``, writes them as a JSON list.

    python benchmarks/surge_gates.py --difficulty medium --split test_interp --episodes 4
    python benchmarks/surge_gates.py --env-id VibroSurge-v1 --episodes 50 --controllers reference
    python benchmarks/surge_gates.py --summary benchmarks/data/surge_v1/*.json   # the gates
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
from agents.surge_reference import (CONSTANTS, SurgeLevelP, SurgeOracle,  # noqa: E402
                                    constant_actions)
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
        elif name.startswith("constantx"):     # a factor of Q_nom, e.g. constantx1.6
            action = constant_actions(factors=(float(name[len("constantx"):]),))[0]
            out[name] = (lambda a: lambda: constant_policy(a))(action)
        elif name.startswith("constant"):      # an index into CONSTANTS (0.7 ... 1.3 Q_nom)
            i = int(name[len("constant"):])
            out[name] = (lambda a: lambda: constant_policy(a))(CONSTANTS[i])
        else:
            raise SystemExit(f"unknown controller {name!r}")
    return out


def summary(paths) -> str:
    """The four gates (docs/tasks.md) from stored result files (``--out`` of earlier runs):
    random, reference, oracle and the constants, medium; a Markdown table and the gates."""
    rows = {}
    for path in paths:
        for r in json.loads(Path(path).read_text()):     # the most episodes per controller
            key = (r["controller"], r["difficulty"])
            if key not in rows or r["episodes"] > rows[key]["episodes"]:
                rows[key] = r
    rand, ref = rows[("random", "medium")], rows[("reference", "medium")]
    j_rand, j_ref = rand["mean_return"], ref["mean_return"]
    span = j_ref - j_rand
    consts = [r for (name, lvl), r in rows.items() if name.startswith("constant") and lvl == "medium"]
    best = max((r for r in consts if r["episodes"] == ref["episodes"]), default=None,
               key=lambda r: r["mean_return"])

    def score(r):
        return 100 * (r["mean_return"] - j_rand) / span

    def se_score(r):
        return 100 * r["std_return"] / np.sqrt(r["episodes"]) / span

    lines = ["| controller | episodes | J (mean +- sd) | S | spill | starvation | output-rate std |",
             "|---|---|---|---|---|---|---|"]
    for (name, lvl), r in sorted(rows.items(), key=lambda kv: (kv[0][1], kv[1]["mean_return"])):
        s_txt = f"{score(r):.1f} +- {se_score(r):.1f}" if lvl == "medium" else "(easy)"
        lines.append(f"| {name} ({lvl}) | {r['episodes']} | {r['mean_return']:.2f} +- "
                     f"{r['std_return']:.2f} | {s_txt} | {1e3 * r['spill_kg']:.1f} g | "
                     f"{r['starvation_s']:.2f} s | {1e3 * r['output_rate_std']:.1f} g/s |")
    spread = ref["std_return"] / np.sqrt(ref["episodes"]) / span
    gates = [f"span D = J_ref - J_random = {span:.2f}"]
    if best is not None:
        gates.append(f"1: S(best constant, {best['controller']}) = {score(best):.1f} +- "
                     f"{se_score(best):.1f}: {'pass' if score(best) <= 50 else 'fail'}")
    oracle = rows.get(("oracle", "medium"))
    if oracle is not None:
        o, ra = np.array(oracle["returns"]), np.array(ref["returns"])
        gates.append(f"3: S(oracle) = {score(oracle):.1f} +- {se_score(oracle):.1f} (paired "
                     f"{np.mean(o - ra):+.2f} +- {np.std(o - ra) / np.sqrt(o.size):.2f}): "
                     f"{'pass' if score(oracle) >= 120 else 'fail'}")
    gates.append(f"4: seed spread of J_ref = sd / sqrt({ref['episodes']}) = {100 * spread:.1f} % "
                 f"of D ({100 * ref['std_return'] / span:.0f} % per episode): "
                 f"{'pass' if spread < 0.1 else 'fail'}")
    return "\n".join(lines + [""] + gates)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--env-id", default=ENV_ID, choices=("VibroSurge-v0", "VibroSurge-v1"))
    p.add_argument("--difficulty", default="medium")
    p.add_argument("--split", default="test_interp")
    p.add_argument("--episodes", type=int, default=4)
    p.add_argument("--start", type=int, default=0,
                   help="first evaluation episode (seed 10000 + start, pile 100 + start %% 4)")
    p.add_argument("--controllers", default="random,constant1,constant2,constant3,reference,oracle")
    p.add_argument("--steps", type=int, default=None,
                   help="steps per episode (default: the id's max_episode_steps)")
    p.add_argument("--task-options", default=None,
                   help="JSON object of SurgeConfig fields (the env's task_options), e.g. a variant")
    p.add_argument("--scene-overrides", default=None,
                   help="JSON object of scene fields (the env's scene_overrides), e.g. "
                        "'{\"hopper_capacity\": 120, \"n_particles\": 170}'")
    p.add_argument("--out", default=None)
    p.add_argument("--summary", nargs="+", metavar="FILE",
                   help="print the gates from stored --out files instead of running")
    args = p.parse_args(argv)
    if args.summary:
        print(summary(args.summary))
        return
    if args.steps is None:
        args.steps = EPISODE_STEPS[args.env_id]
    task_kwargs = {}
    if args.task_options:
        task_kwargs["task_options"] = {k: tuple(v) if isinstance(v, list) else v
                                       for k, v in json.loads(args.task_options).items()}
    if args.scene_overrides:
        task_kwargs["scene_overrides"] = json.loads(args.scene_overrides)
    makers = controllers(args.controllers.split(","))
    seeds = dict(zip(range(args.start, args.start + args.episodes),
                     evaluation_seeds(0, args.episodes, start=args.start)))
    jobs = [(name, k) for name in makers for k in range(args.start, args.start + args.episodes)]
    t0 = time.perf_counter()
    venv = VibroConveyorVectorEnv(len(jobs), max_episode_steps=None, **ENV_IDS[args.env_id],
                                  difficulty=args.difficulty, plant_split=args.split,
                                  **task_kwargs)
    ctrls, obs = [], []
    for i, (name, k) in enumerate(jobs):
        c = makers[name]()
        if callable(getattr(c, "seed_episode", None)):
            c.seed_episode(seeds[k])
        o, info = venv.envs[i].reset(seed=seeds[k], options=RESET_OPTIONS[args.env_id](k))
        c.reset(o, info, venv.envs[i])
        ctrls.append(c)
        obs.append(o)
    venv.batch = BatchSimulation([e.sim for e in venv.envs])   # what VectorEnv.reset builds
    metric_fn = METRICS[args.env_id]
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
        res = {"env_id": args.env_id, "controller": name, "policy": repr(ctrls[idx[0]]), "difficulty": args.difficulty,
               "plant_split": args.split, "episodes": len(idx), "start": args.start,
               "steps": args.steps,
               "task_options": task_kwargs.get("task_options"),
               "scene_overrides": task_kwargs.get("scene_overrides"),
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
