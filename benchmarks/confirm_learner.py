"""A confirmation of one learner entry of a plan on fresh test episodes.

The benchmark (``benchmarks/learners.py``) scores every controller on the same few test
episodes (k = 0 .. episodes - 1 of :func:`vibrogym.benchmark.evaluate`'s sequence).  Once a
result has been read off those episodes, this script re-tests the entry's committed recipe
-- every seed's best-validation model, as the benchmark evaluates it -- on *other* episodes
of the same split (k = ``--start`` .. ``--start + --episodes - 1``), next to the task's
reference on the same episodes, and reports what the benchmark's rows report: the score's
IQM over seeds x episodes and the paired difference from the reference, each with the 95 %
two-way (seeds x episodes) bootstrap interval of :mod:`vibrogym.benchmark_stats`, plus per
seed the mean score, the paired difference and the episodes won.  It needs the plan's
training runs under ``--runs`` (``python benchmarks/learners.py --plan PLAN``).

The reference's returns come from ``--reference-file`` (a ``benchmarks/surge_gates.py
--out`` or ``tasks_report``-style JSON list with a ``"controller": "reference"`` entry whose
returns are episodes 0, 1, ... of the same sequence) or are evaluated here.  Each
(controller, seed) evaluation is cached under ``RUNS/confirm/`` (resumable).

    python benchmarks/confirm_learner.py --task VibroSurge-v0 --entry sac_residual_lin \\
        --start 5 --episodes 10 --reference-file benchmarks/data/surge_gates50_reference.json \\
        --out benchmarks/data/confirm_surge_sac_residual_lin.json
"""
from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from vibrogym.jsonout import json_text  # noqa: E402


def _cached_eval(path: Path, make_controller, task, difficulty, split, start, episodes):
    """The returns of one controller on episodes start .. start + episodes - 1 (cached)."""
    if path.exists():
        cached = json.loads(path.read_text())
        if cached.get("start") == start and len(cached["returns"]) == episodes:
            return cached
    from vibrogym.benchmark import evaluate
    from vibrogym.studies.engine import limit_numba_threads
    limit_numba_threads()
    res = evaluate(task, make_controller(), difficulty=difficulty, plant_split=split,
                   episodes=episodes, seed=0, start=start)
    out = {"start": start, "returns": list(res.returns),
           "episode_action_tv": list(res.episode_action_tv), "metrics": res.metrics,
           "wall_s": res.wall_time_s}
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json_text(out))
    os.replace(tmp, path)
    return out


def summarise(learner: np.ndarray, reference: np.ndarray, j_ref: float, j_rand: float) -> dict:
    """Scores of ``learner`` returns (seeds x episodes) against ``reference`` returns
    (episodes), normalised by (J_ref, J_random): the IQM and paired mean with their
    two-way bootstrap intervals, and per seed the mean score, paired mean and wins."""
    from vibrogym.benchmark_stats import crossed_bootstrap_ci, iqm
    learner = np.asarray(learner, float)
    reference = np.asarray(reference, float)
    if learner.ndim != 2 or learner.shape[1] != reference.shape[0]:
        raise ValueError(f"learner returns must be seeds x {reference.shape[0]} episodes, "
                         f"got shape {learner.shape}")
    scale = 100.0 / (j_ref - j_rand)
    s_l = (learner - j_rand) * scale
    s_r = (reference - j_rand) * scale
    diff = s_l - s_r[None, :]
    return {"score_iqm": float(iqm(s_l.ravel())), "ci": list(crossed_bootstrap_ci(s_l, iqm)),
            "paired_mean": float(diff.mean()),
            "paired_ci": list(crossed_bootstrap_ci(diff, np.mean)),
            "reference_score_mean": float(s_r.mean()),
            "reference_score_iqm": float(iqm(s_r)),
            "per_seed": [{"score_mean": float(s_l[k].mean()), "paired_mean": float(diff[k].mean()),
                          "episodes_won": int((learner[k] > reference).sum())}
                         for k in range(learner.shape[0])]}


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--plan", default=str(HERE / "learners_plan_2h.yml"))
    ap.add_argument("--runs", default=str(ROOT / "runs" / "learners"))
    ap.add_argument("--task", required=True)
    ap.add_argument("--difficulty", default="medium")
    ap.add_argument("--split", default="test_interp")
    ap.add_argument("--entry", required=True, help="the learner entry's name in the plan")
    ap.add_argument("--start", type=int, default=5, help="first episode index (>= the plan's "
                    "episodes, so the episodes are fresh)")
    ap.add_argument("--episodes", type=int, default=10)
    ap.add_argument("--reference-file", default="")
    ap.add_argument("--out", default="")
    args = ap.parse_args(argv)
    import yaml
    from tqdm import tqdm
    plan = yaml.safe_load(Path(args.plan).read_text())
    spec = plan["tasks"].get(args.task)
    if spec is None or args.entry not in spec["learners"]:
        raise ValueError(f"--entry: {args.entry!r} is not a learner of {args.task!r} in "
                         f"{args.plan}")
    if args.start < int(plan["episodes"]):
        raise ValueError(f"--start: {args.start} < the plan's episodes ({plan['episodes']}): "
                         "those test episodes are the benchmark's, not fresh ones")
    if args.episodes < 1:
        raise ValueError(f"--episodes: {args.episodes} (must be >= 1)")
    from vibrogym.benchmark import REFERENCES
    if (args.task, args.difficulty, args.split) not in REFERENCES:
        raise ValueError(f"no registered (J_ref, J_random) for {args.task}, {args.difficulty}, "
                         f"{args.split}: the score needs one")
    j_ref, j_rand = REFERENCES[args.task, args.difficulty, args.split]
    from agents.learned import load_learner
    from benchmarks.learners import make_controller
    runs = Path(args.runs)
    cache = runs / "confirm"
    tag = f"{args.task}__{args.difficulty}__{args.split}"
    end = args.start + args.episodes
    if args.reference_file:
        ref_rows = [r for r in json.loads(Path(args.reference_file).read_text())
                    if r.get("controller") == "reference"]
        if not ref_rows or len(ref_rows[0]["returns"]) < end:
            raise ValueError(f"--reference-file: no reference entry with {end} episodes in "
                             f"{args.reference_file}")
        reference = np.asarray(ref_rows[0]["returns"][args.start:end])
    else:
        reference = np.asarray(_cached_eval(
            cache / f"{tag}__reference__{args.start}_{args.episodes}.json",
            lambda: make_controller(args.task, "reference", args.difficulty, args.split),
            args.task, args.difficulty, args.split, args.start, args.episodes)["returns"])
    seeds = spec["learners"][args.entry]["seeds"]
    rows = []
    for seed in tqdm(seeds, desc=f"{args.entry} seeds"):
        d = runs / args.task / str(args.difficulty) / args.entry / f"seed_{seed}"
        model = d / "best" if (d / "best" / "model.zip").exists() else d
        if not (model / "model.zip").exists():
            raise ValueError(f"--entry: no trained model of {args.entry} seed {seed} in {d} "
                             f"(train it first: python benchmarks/learners.py --plan {args.plan})")
        ev = _cached_eval(cache / f"{tag}__{args.entry}__seed_{seed}__{args.start}_{args.episodes}.json",
                          lambda: load_learner(model)[0], args.task, args.difficulty, args.split,
                          args.start, args.episodes)
        rows.append(dict(ev, seed=seed, model=str(model.relative_to(runs))))
    result = {"task": args.task, "difficulty": args.difficulty, "split": args.split,
              "entry": args.entry, "episodes": list(range(args.start, end)),
              "reference": (j_ref, j_rand), "reference_returns": reference.tolist(),
              "seeds": rows,
              **summarise(np.array([r["returns"] for r in rows]), reference, j_ref, j_rand)}
    s = result
    print(f"{args.entry} on {args.task} {args.difficulty}/{args.split}, episodes "
          f"{args.start}-{end - 1}: IQM {s['score_iqm']:.1f} [{s['ci'][0]:.1f}, {s['ci'][1]:.1f}]"
          f" (reference {s['reference_score_mean']:.1f} mean, {s['reference_score_iqm']:.1f} IQM);"
          f" paired {s['paired_mean']:+.1f} [{s['paired_ci'][0]:+.1f}, {s['paired_ci'][1]:+.1f}]")
    for r, p in zip(rows, s["per_seed"]):
        print(f"  seed {r['seed']}: score {p['score_mean']:.1f}, paired {p['paired_mean']:+.1f}, "
              f"won {p['episodes_won']}/{args.episodes}, action TV "
              f"{np.mean(r['episode_action_tv']):.1f}")
    if args.out:
        Path(args.out).write_text(json_text(result))
    return result


if __name__ == "__main__":
    main()
