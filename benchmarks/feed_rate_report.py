"""VibroFeedRate-v0: the feeder's flow map and the task's gates, in batched runs.

    python benchmarks/feed_rate_report.py lookup [--seconds 16] [--from 6]
    python benchmarks/feed_rate_report.py gates [--episodes 16] [--difficulty medium]
        [--plant-split test_interp] [--json out.json]

``lookup``: the steady discharge (kg/s) of the task's default plant at 100 Hz over a grid
of amplitudes (one sub-env per amplitude, constant drive, no disturbances, hopper topped
up), the mean from ``--from`` s to ``--seconds`` s: the table ``FEED_RATE_LOOKUP`` of
``agents/feed_rate_reference.py``.

``gates``: the returns and physical metrics of the random policy, constant drives, the
reference (:class:`agents.feed_rate_reference.FeedRateReference`) and the oracle
(:class:`~agents.feed_rate_reference.FeedRateOracle`) on the evaluation protocol of
:func:`vibrogym.benchmark.evaluate` -- episode k resets with seed 10 000 + k and the
options ``RESET_OPTIONS["VibroFeedRate-v0"](k)`` -- but all episodes of all policies
advance together in one batched DEM call per interval (:class:`vibrogym.batch.BatchSimulation`,
bit-identical to stepping each env alone, so the returns are those ``evaluate`` gives, at a
fraction of its wall time on 2 cores).  Prints the scores against the reference and the
gates of issue 15 (best constant <= 50, oracle >= 120, reference spread < 10 % of
J_ref - J_random).
"""
from __future__ import annotations

import argparse
import json
import sys
import time

import gymnasium as gym
import numpy as np

import vibrogym  # noqa: F401
from vibrogym import benchmark as B
from vibrogym.batch import BatchSimulation
from vibrogym.control import Episode
from agents.feed_rate_reference import FeedRateOracle, FeedRateReference
from agents.open_loop import drive_to_action

ENV_ID = "VibroFeedRate-v0"
# constant drives at 100 Hz searched for the best constant policy (amplitudes, m): the
# lookups of about 70, 90 and 110 g/s (the median setpoint of 30-150 g/s is 90 g/s)
CONSTANT_AMPLITUDES = (0.07e-3, 0.085e-3, 0.10e-3)


def run_batch(jobs, make_kwargs, record=B.METRICS[ENV_ID].record) -> list:
    """Run ``jobs`` (a list of (controller, seed, options)) to their episodes' ends, all
    sub-envs in one batched DEM call per interval; returns one Episode per job."""
    spec = gym.spec(ENV_ID)
    envs = [gym.make(ENV_ID, **make_kwargs).unwrapped for _ in jobs]
    obs, infos, eps = [], [], []
    for env, (ctrl, seed, opts) in zip(envs, jobs):
        if callable(getattr(ctrl, "seed_episode", None)):
            ctrl.seed_episode(seed)
        o, info = env.reset(seed=seed, options=opts)
        ctrl.reset(o, info, env)
        obs.append(o)
        infos.append(info)
        eps.append({"rewards": [], "actions": [], "obs": [o], "info": {k: [] for k in record},
                    "reset_info": info, "terminated": False})
    batch = BatchSimulation([e.sim for e in envs])
    live = np.ones(len(jobs), dtype=bool)
    t0 = time.perf_counter()
    for k in range(spec.max_episode_steps):
        if k % 60 == 0:
            print(f"step {k}/{spec.max_episode_steps} of {len(jobs)} episodes, "
                  f"{time.perf_counter() - t0:.0f} s", file=sys.stderr, flush=True)
        pending = {}
        todo = np.zeros(len(jobs), dtype=np.int64)
        for i in np.flatnonzero(live):
            act = jobs[i][0].act(obs[i], infos[i])
            eps[i]["actions"].append(np.asarray(act))
            pending[i] = envs[i].begin_step(act)
            todo[i] = envs[i].steps_per_interval
        batch.step(todo)
        for i, p in pending.items():
            o, r, term, _tr, info = envs[i].finish_step(p)
            obs[i], infos[i] = o, info
            e = eps[i]
            e["rewards"].append(float(r))
            e["obs"].append(o)
            for key in record:
                e["info"][key].append(info[key])
            if term:
                live[i] = False
                e["terminated"] = True
        if not live.any():
            break
    out = []
    for (ctrl, seed, opts), e in zip(jobs, eps):
        r = np.asarray(e["rewards"])
        out.append(Episode(float(r.sum()), r.size, r, np.asarray(e["actions"]),
                           np.asarray(e["obs"]), {k: np.asarray(v) for k, v in e["info"].items()},
                           e["reset_info"], e["terminated"], not e["terminated"], seed, opts,
                           {"controller": repr(ctrl)}))
    return out


def gates(episodes=16, difficulty="medium", plant_split="test_interp", seed=0,
          constants=CONSTANT_AMPLITUDES, policies=("random", "constant", "reference", "oracle")):
    """Returns and metrics per policy, scores against the reference and the gates."""
    seeds = B.evaluation_seeds(seed, episodes)
    opts = B.RESET_OPTIONS[ENV_ID]
    cfg = gym.make(ENV_ID).unwrapped.cfg
    makers = {}
    if "random" in policies:
        makers["random"] = lambda: B.random_policy(seed=0)
    if "constant" in policies:
        for a in constants:
            act = drive_to_action(a, 100.0, cfg.amplitude_range, cfg.frequency_range)[0]
            makers[f"constant a={a * 1e3:.3f} mm"] = lambda act=act: B.constant_policy(act)
    if "reference" in policies:
        makers["reference"] = FeedRateReference
    if "oracle" in policies:
        makers["oracle"] = FeedRateOracle
    jobs, names = [], []
    for name, make in makers.items():
        for k, s in enumerate(seeds):
            jobs.append((make(), s, opts(k)))
            names.append(name)
    t0 = time.perf_counter()
    eps = run_batch(jobs, dict(difficulty=difficulty, plant_split=plant_split))
    wall = time.perf_counter() - t0
    metric_fn = B.METRICS[ENV_ID]
    result = {"episodes": episodes, "difficulty": difficulty, "plant_split": plant_split,
              "seeds": seeds, "wall_time_s": wall, "policies": {}}
    for name in makers:
        mine = [e for e, n in zip(eps, names) if n == name]
        ret = np.array([e.episode_return for e in mine])
        per = [metric_fn(e) for e in mine]
        result["policies"][name] = {
            "returns": ret.tolist(), "mean_return": float(ret.mean()),
            "std_return": float(ret.std()),
            "metrics": {k: float(np.nanmean([m[k] for m in per])) for k in per[0]}}
    pol = result["policies"]
    if "reference" in pol and "random" in pol:
        ref = (pol["reference"]["mean_return"], pol["random"]["mean_return"])
        for p in pol.values():
            p["score"] = B.score(p["mean_return"], ref)
        consts = [v["score"] for k, v in pol.items() if k.startswith("constant")]
        g = {"J_ref": ref[0], "J_random": ref[1],
             "spread_share": pol["reference"]["std_return"] / (ref[0] - ref[1])}
        if consts:
            g["best_constant_score"] = max(consts)
        if "oracle" in pol:
            g["oracle_score"] = pol["oracle"]["score"]
        g["pass"] = {"constant<=50": g.get("best_constant_score", np.nan) <= 50,
                     "oracle>=120": g.get("oracle_score", np.nan) >= 120,
                     "spread<10%": g["spread_share"] < 0.10}
        result["gates"] = g
    return result


def lookup(seconds=16.0, t_from=6.0, amplitudes_mm=(0.04, 0.05, 0.06, 0.08, 0.10, 0.12, 0.15,
                                                   0.20)):
    """Steady flow (kg/s) of the default plant at each amplitude (constant drive, 100 Hz)."""
    env0 = gym.make(ENV_ID).unwrapped
    cfg = env0.cfg
    n = int(round(seconds / cfg.control_interval))
    k0 = int(round(t_from / cfg.control_interval))
    jobs = []
    for a in amplitudes_mm:
        act = drive_to_action(a * 1e-3, 100.0, cfg.amplitude_range, cfg.frequency_range)[0]
        jobs.append((B.constant_policy(act), 0, {"disturbances": False, "schedule": "constant",
                                               "setpoint": 0.06, "pile_index": 0}))
    t0 = time.perf_counter()
    eps = run_batch(jobs, dict(difficulty="easy", max_episode_steps=n), record=("throughput",))
    wall = time.perf_counter() - t0
    rows = []
    for a, e in zip(amplitudes_mm, eps):
        thr = e.info["throughput"][k0:n]
        per_s = int(round(1.0 / cfg.control_interval))
        whole = thr[: thr.size // per_s * per_s].reshape(-1, per_s).mean(axis=1)
        rows.append({"amplitude_m": a * 1e-3, "flow_kg_s": float(thr.mean()),
                     "sd_1s_kg_s": float(whole.std())})
    return {"seconds": seconds, "from": t_from, "wall_time_s": wall, "rows": rows}


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="cmd", required=True)
    lk = sub.add_parser("lookup")
    lk.add_argument("--seconds", type=float, default=16.0)
    lk.add_argument("--from", dest="t_from", type=float, default=6.0)
    gt = sub.add_parser("gates")
    gt.add_argument("--episodes", type=int, default=16)
    gt.add_argument("--difficulty", default="medium")
    gt.add_argument("--plant-split", default="test_interp")
    gt.add_argument("--policies", default="random,constant,reference,oracle")
    for q in (lk, gt):
        q.add_argument("--json", default=None, help="write the result to this file")
    args = p.parse_args(argv)
    if args.cmd == "lookup":
        res = lookup(args.seconds, args.t_from)
        for r in res["rows"]:
            print(f"a = {r['amplitude_m'] * 1e3:.3f} mm: Q = {r['flow_kg_s'] * 1e3:.1f} g/s "
                  f"(sd of 1 s means {r['sd_1s_kg_s'] * 1e3:.1f} g/s)")
        print("FEED_RATE_LOOKUP = (" + ", ".join(f"({r['flow_kg_s']:.4f}, {r['amplitude_m']:.3g})"
                                                 for r in res["rows"]) + ")")
    else:
        split = None if args.plant_split in ("", "none", "None") else args.plant_split
        res = gates(args.episodes, args.difficulty, split,
                    policies=tuple(args.policies.split(",")))
        for name, v in res["policies"].items():
            m = v["metrics"]
            print(f"{name:24s} J = {v['mean_return']:8.2f} (sd {v['std_return']:.2f})"
                  + (f" score {v['score']:6.1f}" if "score" in v else "")
                  + "  " + ", ".join(f"{k} {m[k]:.4g}" for k in
                                     ("tracking_error", "repeatability", "linearity",
                                      "settling_time", "startup_time")))
        if "gates" in res:
            print("gates:", res["gates"])
    print(f"wall time {res['wall_time_s']:.0f} s")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(res, fh, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
