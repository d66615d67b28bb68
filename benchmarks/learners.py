"""The learners' benchmark of issue 16: train per plan, evaluate on the test splits, report.

    python benchmarks/learners.py                       # the plan benchmarks/learners_plan.yml
    python benchmarks/learners.py --workers 2           # training jobs on 2 Dask workers
    python benchmarks/learners.py --quick --runs /tmp/lq --docs /tmp/lq   # smoke run (minutes)
    NUMBA_NUM_THREADS=1 python benchmarks/learners.py cost --timesteps 2048 --docs docs
                                                        # env-steps/s per algo (compute plan)
    python benchmarks/learners.py report                # no training: the finished runs' rows

One resumable command: every training job (task, difficulty, algo, seed) is
``agents/train.py``'s :func:`agents.train.train` into
``RUNS/<task>/<difficulty>/<algo>/seed_<k>`` (checkpoints, resume, and a finished job is
not rerun), and every evaluation is cached in ``RUNS/evals/*.json``, so a killed run
started again continues where it stopped; delete ``RUNS`` to start over.

**Protocol.**  Learners train on ``plant_split="train"`` at the evaluated difficulty; their
model is the best point of the training curve on *training*-split validation episodes
(``OUT/best``; nothing is selected on a test split).  Every controller is evaluated with
:func:`vibrogym.benchmark.evaluate` on ``test_interp`` and ``test_extrap`` (evaluation
seed 0: reset seeds 10 000 + k, the held-out piles of ``RESET_OPTIONS``), ``episodes``
episodes: random (:func:`vibrogym.benchmark.random_policy`, seed 0), the best constant
(the plan's / registry's constant actions, each evaluated, the highest mean return on the
same split kept: an upper bound of a constant policy), the reference and the oracle of
``agents/task_controllers.py`` (when it has them), the task's ``comparisons`` (plan key:
name -> ``"module:Class"``, a controller built without arguments, e.g. a classical
feed-forward beside the reference), and each learner's seeds.

**Score and statistics.**  Episode scores ``100 (R - J_random) / (J_ref - J_random)``
with ``(J_ref, J_random)`` = :data:`vibrogym.benchmark.REFERENCES` for the (task,
difficulty, split) when registered and the env runs at its defaults, else the mean
returns of this run's reference and random rows on the same episodes.  ``score_iqm`` is
the IQM over seeds x episodes, ``ci_low`` / ``ci_high`` the 95 % two-way bootstrap
(:func:`vibrogym.benchmark_stats.crossed_bootstrap_ci`, 2000 resamples).  ``vs_reference``
[``vs_reference_ci``]: the mean paired difference of the score from the reference's on the
same episodes (episode k of every controller has reset seed 10 000 + k), with its two-way
bootstrap interval: the direct answer to "does it beat the reference".  ``action_tv``
and ``at_bounds``: drive quality means (:func:`vibrogym.benchmark.action_metrics`).
``env_steps``: a learner's env steps per seed; ``wall_s``: its training wall time summed
over seeds (0 for untrained controllers; their evaluation time is ``eval_wall_s``).

**Outputs**: ``DOCS/benchmark.json`` (rows: task, difficulty, plant_split, controller,
score_iqm, ci_low, ci_high, seeds, episodes, env_steps, wall_s, action_tv, at_bounds,
mean_return, reference, metrics, and for learners ``ci_first2``, the interval of the mean
score of the first 2 episodes, ...), the generated block of ``DOCS/benchmark.md``,
``DOCS/benchmark_curves.png`` (validation return vs env steps and vs wall time, median
and range over seeds) and, unless ``--quick``, each (task, algo)'s model of the seed with
the best validation return copied to ``agents/models/<task>/<algo>/`` (model.zip,
vecnormalize.pkl, train.json).
"""
from __future__ import annotations

import argparse
import dataclasses
import importlib
import json
import os
import shutil
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from vibrogym.jsonout import json_text  # noqa: E402

PLAN = HERE / "learners_plan.yml"
RUNS = ROOT / "runs" / "learners"
DOCS = ROOT / "docs"
MODELS = ROOT / "agents" / "models"
EVAL_SEED = 0
N_BOOT = 2000
ROW_KEYS = ("task", "difficulty", "plant_split", "controller", "score_iqm", "ci_low", "ci_high",
            "seeds", "episodes", "env_steps", "wall_s", "action_tv", "at_bounds")


# ------------------------------------------------------------------ plan
def load_plan(path, quick: bool) -> dict:
    """The plan file (YAML): ``episodes``, ``splits``, ``tasks: {env_id: {difficulties,
    env_kwargs, constants, learners: {name: {timesteps, seeds, [algo], [hp], ...train
    flags}}}}`` (``algo`` defaults to the name; see :func:`learner_algo`);
    ``--quick`` applies its ``quick`` section (tiny budgets and scenes).  An entry with
    ``from: <entry>`` trains nothing: it evaluates that entry's models (its seeds unless it
    names its own) loaded with the entry's ``load_learner`` options (``interlock``), as a
    row of its own (e.g. a residual with the base's interlock after it)."""
    import yaml
    plan = yaml.safe_load(Path(path).read_text())
    if quick:
        q = plan.get("quick", {})
        plan["episodes"] = q.get("episodes", 1)
        plan["validation_episodes"] = q.get("validation_episodes", 1)
        tasks = {}
        for task in q.get("tasks", list(plan["tasks"])):
            spec = dict(plan["tasks"][task])
            spec["difficulties"] = spec.get("difficulties", [None])[:1]
            spec["env_kwargs"] = dict(q.get("env_kwargs", {}).get(task) or smoke_kwargs(task))
            spec["learners"] = {a: quick_entry(a, l, q) for a, l in spec["learners"].items()
                                if a in q.get("algos", list(spec["learners"]))}
            tasks[task] = spec
        plan["tasks"] = tasks
    return plan


def quick_entry(name: str, entry: dict, quick: dict) -> dict:
    """A learner entry at the quick section's budget: its ``train`` flags for the entry's
    name, else for its algorithm; their ``hp`` merged over the entry's."""
    if "from" in entry:                  # evaluation only: its source's quick run
        return {k: v for k, v in entry.items() if k != "seeds"}
    train = quick.get("train", {})
    flags = dict(train.get(name) or train.get(learner_algo(name, entry)) or {})
    out = dict(entry, timesteps=quick.get("timesteps", 128), seeds=[0])
    hp = dict(entry.get("hp") or {})
    hp.update(flags.pop("hp", {}))
    out.update(flags)
    if hp:
        out["hp"] = hp
    return out


# ------------------------------------------------------------ controllers
def _registry():
    try:
        import agents.task_controllers as tc
    except ImportError:
        return None
    return tc


FALLBACK_CONSTANTS = {   # 0.03 .. 0.2 mm at 100 Hz, in action units (agents.open_loop)
    "VibroConveyor-v0": (3e-5, 5e-5, 7e-5, 1e-4, 1.5e-4, 2e-4),
    "VibroFeedRate-v0": (4.5e-5, 6e-5, 8e-5, 1e-4, 1.2e-4, 1.5e-4),
}


def smoke_kwargs(task: str) -> dict:
    tc = _registry()
    if tc is not None and callable(getattr(tc, "smoke_kwargs", None)):
        return tc.smoke_kwargs(task)
    if tc is not None and "smoke_kwargs" in tc.CONTROLLERS.get(task, {}):
        return dict(tc.CONTROLLERS[task]["smoke_kwargs"])
    return {"n_particles": 8, "stiffness_scale": 100.0, "control_interval": 0.02,
            "max_episode_steps": 5} if task == "VibroConveyor-v0" else \
        {"stiffness_scale": 100.0, "max_episode_steps": 5}


def constants(task: str, plan_task: dict) -> list:
    if plan_task.get("constants"):
        return [list(map(float, a)) for a in plan_task["constants"]]
    tc = _registry()
    if tc is not None and task in tc.CONTROLLERS:
        return [list(map(float, a)) for a in tc.CONTROLLERS[task].get("constants", ())]
    from agents.open_loop import drive_to_action
    return [[float(v) for v in drive_to_action(a, 100.0)[0]]
            for a in FALLBACK_CONSTANTS.get(task, ())]


def make_controller(task: str, role: str, difficulty, split):
    """The reference / oracle of ``task`` (None when there is none)."""
    tc = _registry()
    if tc is not None and task in tc.CONTROLLERS:    # the registry's entry (its factories)
        factory = tc.CONTROLLERS[task].get(role)
        try:
            return None if factory is None else factory(task, difficulty, split)
        except NotImplementedError:
            return None
    if role != "reference":
        return None
    if task == "VibroConveyor-v0":           # docs/agents.md's SIMC gains (REFERENCES' J_ref)
        from agents.pi_controller import PIController
        return PIController(kc=1.12e-3, tau_i=0.056, frequency=100.0)
    if task == "VibroFeedRate-v0":
        from agents.feed_rate_pi import FeedRatePI
        return FeedRatePI()
    return None


# --------------------------------------------------------------- training
def train_jobs(plan: dict, runs: Path) -> list:
    from agents.train import TrainArgs
    jobs = []
    for task, spec in plan["tasks"].items():
        for diff in spec.get("difficulties", [None]):
            for name, lp in spec["learners"].items():
                if "from" in lp:                    # evaluation only (load_plan)
                    continue
                flags = {k: v for k, v in lp.items()
                         if k not in ("timesteps", "seeds", "algo", "commit")}
                hp = flags.pop("hp", {})
                for seed in lp["seeds"]:
                    out = runs / task / str(diff) / name / f"seed_{seed}"
                    steps = int(lp["timesteps"])
                    kwargs = dict(checkpoint_every=max(1, steps // 10),
                                  eval_every=max(1, steps // 10),
                                  eval_episodes=int(plan.get("validation_episodes", 2)))
                    kwargs.update(flags)            # the entry's own train flags win
                    jobs.append(TrainArgs(
                        algo=learner_algo(name, lp), env_id=task, difficulty=diff or "",
                        plant_split="train", timesteps=steps, seed=int(seed), out=str(out),
                        env_kwargs=dict(spec.get("env_kwargs") or {}), hp=hp, **kwargs))
    return jobs


FROM_OPTIONS = ("interlock",)     # the load_learner keywords a ``from`` entry may set


def entry_source(spec: dict, name: str, entry: dict) -> tuple[str, tuple]:
    """(the entry whose runs a learner entry evaluates, its load_learner options): itself
    and none, or a ``from`` entry's source and options; bad ``from`` entries are a
    ``ValueError`` naming the field."""
    if "from" not in entry:
        return name, ()
    source = entry["from"]
    if source not in spec["learners"] or "from" in spec["learners"][source]:
        raise ValueError(f"learners.{name}.from = {source!r} is invalid: the name of a "
                         f"trained entry of the same task ({', '.join(k for k, v in spec['learners'].items() if 'from' not in v)})")
    extra = set(entry) - {"from", "seeds", *FROM_OPTIONS}
    if extra:
        raise ValueError(f"learners.{name} has {sorted(extra)}: an entry with 'from' only "
                         f"evaluates, so it takes seeds and {', '.join(FROM_OPTIONS)}")
    return source, tuple((k, entry[k]) for k in FROM_OPTIONS if k in entry)


def _run_dir(model_dir: Path) -> Path:
    return model_dir.parent if model_dir.name == "best" else model_dir


def learner_algo(name: str, entry: dict) -> str:
    """The algorithm of a plan's learner entry: its ``algo`` field, else its name (a plan
    can hold one algorithm twice under two names, e.g. ``sac`` and ``sac_utd1`` with other
    hyperparameters; runs, rows and models are keyed by the name)."""
    return str(entry.get("algo", name))


def run_jobs(fn, jobs: list, workers: int, address: str) -> list:
    """``fn`` over ``jobs``: in this process (workers 0) or on the Dask engine."""
    if not jobs:
        return []
    if workers == 0 and not address:
        return [fn(j) for j in jobs]
    from agents.train import share_repo_path
    from vibrogym.studies.engine import dask_client, default_workers, map_unordered
    share_repo_path()
    n = min(len(jobs), default_workers() if workers < 0 else workers)
    with dask_client(max(1, n), address or None) as client:
        return list(map_unordered(client, fn, jobs))


# ------------------------------------------------------------- evaluation
@dataclasses.dataclass(frozen=True)
class EvalJob:
    """One cached evaluation: a controller on (task, difficulty, split)."""
    task: str
    difficulty: str | None
    split: str
    kind: str                 # random | constant | reference | oracle | learner
    name: str                 # row / cache name: "random", "constant[0]", "ppo/seed_0" ...
    param: object             # constant action, model dir
    episodes: int
    env_kwargs: dict
    cache: str
    options: tuple = ()       # load_learner keywords of a ``from`` entry, as (key, value)s

    def controller(self):
        import vibrogym.benchmark as B
        if self.kind == "random":
            return B.random_policy(seed=0)
        if self.kind == "constant":
            return B.constant_policy(self.param)
        if self.kind == "learner":
            from agents.learned import load_learner
            return load_learner(self.param, **dict(self.options))[0]
        if self.kind == "comparison":            # "module:Class", built without arguments
            module, name = self.param.split(":")
            return getattr(importlib.import_module(module), name)()
        return make_controller(self.task, self.kind, self.difficulty, self.split)


def evaluate_job(job: EvalJob) -> dict:
    """Evaluate (or read the cache of) one :class:`EvalJob`."""
    path = Path(job.cache)
    steps = run_env_steps(Path(job.param)) if job.kind == "learner" else None
    if path.exists():
        cached = json.loads(path.read_text())
        # stale when the plan asks for another episode count, and a learner's once its
        # run has trained on (the cache is of the model it evaluated)
        if len(cached["returns"]) == job.episodes and \
                (cached.get("env_steps") is None or cached["env_steps"] == steps):
            return cached
    from vibrogym.benchmark import evaluate
    from vibrogym.studies.engine import limit_numba_threads
    limit_numba_threads()
    ctrl = job.controller()
    res = evaluate(job.task, ctrl, difficulty=job.difficulty, plant_split=job.split,
                   episodes=job.episodes, seed=EVAL_SEED, env_kwargs=job.env_kwargs or None)
    out = {"task": job.task, "difficulty": job.difficulty, "split": job.split, "kind": job.kind,
           "name": job.name, "param": job.param, "returns": list(res.returns),
           "episode_action_tv": list(res.episode_action_tv),
           "episode_at_bounds": list(res.episode_at_bounds), "metrics": res.metrics,
           "registered_reference": res.reference, "policy": res.policy,
           "eval_wall_s": res.wall_time_s, "env_steps": steps}
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json_text(out))
    os.replace(tmp, path)
    return out


def eval_jobs(plan: dict, runs: Path) -> list[EvalJob]:
    jobs = []
    for task, spec in plan["tasks"].items():
        kw = dict(spec.get("env_kwargs") or {})
        for diff in spec.get("difficulties", [None]):
            for split in plan.get("splits", ["test_interp", "test_extrap"]):
                def job(kind, name, param=None, options=()):
                    cache = runs / "evals" / f"{task}__{diff}__{split}__{name.replace('/', '__')}.json"
                    return EvalJob(task, diff, split, kind, name, param, int(plan["episodes"]),
                                   kw, str(cache), options)
                jobs.append(job("random", "random"))
                jobs += [job("constant", f"constant[{i}]", a)
                         for i, a in enumerate(constants(task, spec))]
                for role in ("reference", "oracle"):
                    if make_controller(task, role, diff, split) is not None:
                        jobs.append(job(role, role))
                jobs += [job("comparison", name, path)
                         for name, path in (spec.get("comparisons") or {}).items()]
                for algo, lp in spec["learners"].items():
                    source, options = entry_source(spec, algo, lp)
                    for seed in lp.get("seeds", spec["learners"][source]["seeds"]):
                        d = runs / task / str(diff) / source / f"seed_{seed}"
                        model = d / "best" if (d / "best" / "model.zip").exists() else d
                        jobs.append(job("learner", f"{algo}/seed_{seed}", str(model), options))
    return jobs


# ---------------------------------------------------------------- report
def run_env_steps(model_dir: Path):
    """The env steps of the finished run behind a learner's model directory (None when
    it has no record)."""
    run = model_dir.parent if model_dir.name == "best" else model_dir
    rec = run / "train.json"
    return json.loads(rec.read_text()).get("env_steps") if rec.exists() else None


def finished(model_dir: Path) -> bool:
    """Whether the training run of a learner's model directory (``seed_<k>`` or its
    ``best/``) has finished: its ``train.json`` says ``done``."""
    run = model_dir.parent if model_dir.name == "best" else model_dir
    rec = run / "train.json"
    return rec.exists() and bool(json.loads(rec.read_text()).get("done"))


def _reference_pair(evals: list[dict]) -> tuple[tuple | None, str]:
    """(J_ref, J_random) of one (task, difficulty, split) and where it comes from: the
    registry's *current* entry when the evaluations ran at the env's defaults (so a
    re-measured reference re-scores cached evaluations), else this run's rows."""
    reg = next((e for e in evals if e["registered_reference"]), None)
    if reg is not None:
        from vibrogym.benchmark import REFERENCES
        now = REFERENCES.get((reg["task"], reg["difficulty"], reg["split"]),
                             reg["registered_reference"])
        return tuple(now), "vibrogym.benchmark.REFERENCES"
    by = {e["name"]: e for e in evals}
    if "reference" in by and "random" in by:
        j_ref, j_rand = np.mean(by["reference"]["returns"]), np.mean(by["random"]["returns"])
        if j_ref != j_rand:
            return (float(j_ref), float(j_rand)), "this run's reference and random rows"
    return None, "none"


def build_rows(plan: dict, evals: list[dict], runs: Path) -> list[dict]:
    """One row per (task, difficulty, split, controller); see the module docstring."""
    from vibrogym.benchmark_stats import crossed_bootstrap_ci, iqm
    rows = []
    groups: dict = {}
    for e in evals:
        groups.setdefault((e["task"], e["difficulty"], e["split"]), []).append(e)
    for (task, diff, split), group in groups.items():
        ref, source = _reference_pair(group)
        consts = [e for e in group if e["kind"] == "constant"]
        best_const = max(consts, key=lambda e: np.mean(e["returns"])) if consts else None
        controllers: dict[str, list[dict]] = {}
        for e in group:
            if e["kind"] == "constant":
                continue
            key = e["name"].split("/")[0] if e["kind"] == "learner" else e["name"]
            controllers.setdefault(key, []).append(e)
        if best_const is not None:
            controllers["best constant"] = [best_const]
        ref_returns = np.array(controllers["reference"][0]["returns"], dtype=float) \
            if "reference" in controllers else None
        for name, es in controllers.items():
            returns = np.array([e["returns"] for e in es], dtype=float)    # seeds x episodes
            row = {"task": task, "difficulty": diff, "plant_split": split, "controller": name,
                   "seeds": len(es), "episodes": int(returns.shape[1]),
                   "mean_return": float(returns.mean()),
                   "action_tv": float(np.mean([e["episode_action_tv"] for e in es])),
                   "at_bounds": float(np.mean([e["episode_at_bounds"] for e in es])),
                   "reference": None if ref is None else list(ref), "reference_source": source,
                   "metrics": {k: float(np.mean([e["metrics"][k] for e in es
                                                 if e["metrics"].get(k) is not None] or [np.nan]))
                               for k in (es[0]["metrics"] or {})},
                   "eval_wall_s": float(sum(e["eval_wall_s"] for e in es)),
                   "env_steps": 0, "wall_s": 0.0}
            if ref is not None:
                scores = 100.0 * (returns - ref[1]) / (ref[0] - ref[1])
                row["score_iqm"] = iqm(scores.ravel())
                row["ci_low"], row["ci_high"] = crossed_bootstrap_ci(scores, n_boot=N_BOOT)
                if ref_returns is not None and name != "reference" \
                        and ref_returns.shape == returns.shape[1:]:
                    # paired with the reference on the same episodes (seed k = episode k)
                    delta = scores - 100.0 * (ref_returns - ref[1]) / (ref[0] - ref[1])
                    row["vs_reference"] = float(delta.mean())
                    row["vs_reference_ci"] = list(crossed_bootstrap_ci(delta, stat=np.mean,
                                                                       n_boot=N_BOOT))
            else:
                row["score_iqm"] = row["ci_low"] = row["ci_high"] = None
            if name == "best constant":
                row["action"] = best_const["param"]
            if es[0]["kind"] == "learner" and ref is not None and returns.shape[1] >= 2:
                # the interval of the mean score of the first 2 episodes (seeds x those 2):
                # what tests/test_train.py's reproduction check of a committed model runs
                # (on a task whose episodes differ, e.g. surge, the 5-episode IQM's interval
                # says little about the first 2)
                # (widened to every seed's own 2-episode mean: the committed seed may be
                # the best one, whose mean is the bootstrap's edge)
                lo2, hi2 = crossed_bootstrap_ci(scores[:, :2], stat=np.mean, n_boot=N_BOOT)
                own = scores[:, :2].mean(axis=1)
                row["ci_first2"] = [min(lo2, float(own.min())), max(hi2, float(own.max()))]
            if es[0]["kind"] == "learner":
                recs = [json.loads((_run_dir(Path(e["param"])) / "train.json").read_text())
                        for e in es]
                row["env_steps"] = int(max(r["env_steps"] for r in recs))
                row["wall_s"] = float(sum(r["wall_s"] for r in recs))
                row["seed_list"] = [r["seed"] for r in recs]
                row["algo"] = recs[0]["algo"]
            rows.append({k: row[k] for k in ROW_KEYS} | {k: v for k, v in row.items()
                                                           if k not in ROW_KEYS})
    return rows


def _fmt(v, spec=".1f"):
    return "–" if v is None or (isinstance(v, float) and not np.isfinite(v)) else format(v, spec)


def markdown(rows: list[dict], meta: dict) -> str:
    lines = [f"Generated by `{meta['command']}` ({meta['date']}; total wall time of this "
             f"invocation {meta['wall_s']:.0f} s, training wall time of all runs "
             f"{meta['train_wall_s']:.0f} s, {meta['train_env_steps']} env steps).", "",
             "| task | difficulty | split | controller | score IQM [95 % CI] | vs reference, "
             "paired [95 % CI] | seeds x episodes "
             "| env steps / seed | train wall (s) | action TV | at bounds |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        vs = "–" if r.get("vs_reference") is None else (
            f"{r['vs_reference']:+.1f} [{r['vs_reference_ci'][0]:+.1f}, "
            f"{r['vs_reference_ci'][1]:+.1f}]")
        lines.append(
            f"| {r['task']} | {r['difficulty'] or '–'} | {r['plant_split']} | {r['controller']} | "
            f"{_fmt(r['score_iqm'])} [{_fmt(r['ci_low'])}, {_fmt(r['ci_high'])}] | {vs} | "
            f"{r['seeds']} x {r['episodes']} | {r['env_steps'] or '–'} | "
            f"{_fmt(r['wall_s'], '.0f') if r['wall_s'] else '–'} | {_fmt(r['action_tv'], '.2f')} | "
            f"{_fmt(r['at_bounds'], '.2f')} |")
    return "\n".join(lines)


def plot_curves(plan: dict, runs: Path, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    keys = [(t, d) for t, s in plan["tasks"].items() for d in s.get("difficulties", [None])]
    fig, axes = plt.subplots(len(keys), 2, figsize=(10, 3.2 * len(keys)), squeeze=False)
    for (task, diff), (ax_s, ax_w) in zip(keys, axes):
        base = None     # a zero-initialised residual's 0-step point: the reference's return
        for algo, lp in plan["tasks"][task]["learners"].items():
            if "from" in lp:        # the same runs as its source entry
                continue
            curves = []
            for seed in lp["seeds"]:
                f = runs / task / str(diff) / algo / f"seed_{seed}" / "train.json"
                if f.exists():
                    rec = json.loads(f.read_text())
                    curves.append(rec["learning_curve"])
                    c0 = rec["learning_curve"][:1]
                    if rec.get("zero_init") and c0 and c0[0]["env_steps"] == 0:
                        base = c0[0]["mean_return"]
            if not curves:
                continue
            n = min(len(c) for c in curves)
            ret = np.array([[p["mean_return"] for p in c[:n]] for c in curves])
            steps = np.array([p["env_steps"] for p in curves[0][:n]])
            wall = np.median([[p["wall_s"] for p in c[:n]] for c in curves], axis=0)
            for ax, x in ((ax_s, steps), (ax_w, wall)):
                line, = ax.plot(x, np.median(ret, axis=0), label=f"{algo} ({len(curves)} seeds)")
                ax.fill_between(x, ret.min(axis=0), ret.max(axis=0), alpha=0.2,
                                color=line.get_color())
        if base is not None:
            for ax in (ax_s, ax_w):
                ax.axhline(base, color="k", ls="--", lw=1, label="reference")
        ax_s.set(xlabel="env steps", ylabel="validation return (train split)",
                 title=f"{task} ({diff or 'default'})")
        ax_w.set(xlabel="training wall time (s)", title="median, range over seeds")
        ax_s.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def repo_relative(path: str) -> str:
    """An absolute ``path`` into a checkout's ``agents/`` folder (the hyperparameter files)
    from that checkout's root, e.g. ``agents/hyperparams/sac.yml``; other paths as given."""
    parts = Path(path).parts
    if not Path(path).is_absolute() or "agents" not in parts:
        return path
    return str(Path(*parts[len(parts) - 1 - parts[::-1].index("agents"):]))


def commit_models(plan: dict, runs: Path, models: Path) -> list[str]:
    """Copy each (task, difficulty, algo)'s best-validation seed to ``models``; an entry
    with ``commit: false`` is left out (a second recipe of an algorithm whose other entry
    holds the task's model: the issue asks for the best model per (task, algorithm), and
    each committed model costs the test suite its evaluation)."""
    done = []
    for task, spec in plan["tasks"].items():
        for diff in spec.get("difficulties", [None]):
            for algo, lp in spec["learners"].items():
                if lp.get("commit", True) is False or "from" in lp:
                    continue
                best, best_ret = None, -np.inf
                for seed in lp["seeds"]:
                    d = runs / task / str(diff) / algo / f"seed_{seed}"
                    if not (d / "train.json").exists():
                        continue
                    rec = json.loads((d / "train.json").read_text())
                    ret = (rec.get("best") or {}).get("mean_return", -np.inf)
                    if ret is not None and ret > best_ret:
                        best, best_ret = d, ret
                if best is None:
                    continue
                src = best / "best" if (best / "best" / "model.zip").exists() else best
                dst = models / task / algo if diff in (None, "medium") and \
                    len(spec.get("difficulties", [None])) == 1 else models / task / str(diff) / algo
                dst.mkdir(parents=True, exist_ok=True)
                shutil.copy2(src / "model.zip", dst / "model.zip")
                if (src / "vecnormalize.pkl").exists():
                    shutil.copy2(src / "vecnormalize.pkl", dst / "vecnormalize.pkl")
                rec = json.loads((best / "train.json").read_text())
                rec["controller"] = algo            # the plan's name: its benchmark row
                if rec.get("hyperparams_file"):      # the record travels with the repository
                    rec["hyperparams_file"] = repo_relative(rec["hyperparams_file"])
                (dst / "train.json").write_text(json.dumps(rec))
                done.append(str(dst))
    return done


# ------------------------------------------------------------------ cost
def cost(args) -> list[dict]:
    """Env-steps/s of each algo (gradient cost included) on ``args.task`` (short runs of
    the YAML's settings, SAC / TQC learning from step 256); wall and process CPU time (run
    it with ``NUMBA_NUM_THREADS=1``: numba and torch on one thread, as one Dask worker)."""
    from agents.train import TrainArgs, train
    rows = []
    for algo in args.algos.split(","):
        out = Path(args.runs) / "cost" / algo
        shutil.rmtree(out, ignore_errors=True)
        hp = {"learning_starts": 256} if algo in ("sac", "tqc") else {}   # gradients from 256
        targs = TrainArgs(algo=algo, env_id=args.task, timesteps=args.timesteps, out=str(out),
                          eval_every=10 ** 9, eval_episodes=1, resume=False, hp=hp)
        c0, t0 = time.process_time(), time.perf_counter()
        rec = train(targs)
        cpu, wall = time.process_time() - c0, time.perf_counter() - t0
        rows.append({"algo": algo, "task": args.task, "env_steps": rec["env_steps"],
                     "train_wall_s": rec["wall_s"], "eval_wall_s": rec["eval_wall_s"],
                     "env_steps_per_s": rec["env_steps"] / rec["wall_s"],
                     "process_cpu_s": cpu, "process_wall_s": wall,
                     "load_average_1min": os.getloadavg()[0]})
        print(json_text(rows[-1]), flush=True)
    return rows


def cost_markdown(rows: list[dict]) -> str:
    """The compute-plan table of ``cost`` rows: env steps per CPU-second (numba and torch
    on one thread each: one Dask worker) and what two such workers do in 60 min."""
    lines = ["| algo | env steps | training wall (s) | env steps/s (wall) | process CPU (s) "
             "| env steps per CPU-s | in 60 min on 2 cores (2 workers) | load average |",
             "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        per_cpu = r["env_steps"] / r["process_cpu_s"]
        lines.append(f"| {r['algo']} | {r['env_steps']} | {r['train_wall_s']:.0f} | "
                     f"{r['env_steps_per_s']:.1f} | {r['process_cpu_s']:.0f} | {per_cpu:.1f} | "
                     f"{2 * 3600 * per_cpu:,.0f} | {r['load_average_1min']:.1f} |")
    return "\n".join(lines)


# ------------------------------------------------------------------- main
def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("command", nargs="?", default="run", choices=("run", "report", "cost"),
                    help="run: train what is missing, evaluate, write; report: no training, "
                         "the finished runs only; cost: the compute plan's env-steps/s")
    ap.add_argument("--plan", default=str(PLAN))
    ap.add_argument("--quick", action="store_true", help="the plan's quick section: a smoke run")
    ap.add_argument("--runs", default=str(RUNS), help="training runs and the evaluation cache")
    ap.add_argument("--docs", default=None, help="where benchmark.json / .md / _curves.png go "
                                                 "(default docs/, or --runs with --quick)")
    ap.add_argument("--workers", type=int, default=0,
                    help="-1 = all cores, 0 = in this process, N = local Dask workers")
    ap.add_argument("--address", default="", help="a Dask scheduler for the jobs")
    ap.add_argument("--no-models", action="store_true", help="do not copy to agents/models")
    ap.add_argument("--task", default="VibroConveyor-v0", help="cost: the task")
    ap.add_argument("--algos", default="ppo,sac,tqc,recurrentppo", help="cost: the algos")
    ap.add_argument("--timesteps", type=int, default=3000, help="cost: env steps per algo")
    args = ap.parse_args(argv)
    if args.command == "cost":
        rows = cost(args)
        Path(args.runs).mkdir(parents=True, exist_ok=True)
        (Path(args.runs) / "cost.json").write_text(json_text(rows))
        if args.docs:
            from vibrogym.studies.docs_blocks import replace_block
            replace_block(Path(args.docs) / "benchmark.md", "compute-plan-table",
                          cost_markdown(rows))
        return 0
    t0 = time.perf_counter()
    runs = Path(args.runs)
    docs = Path(args.docs) if args.docs else (runs if args.quick else DOCS)
    docs.mkdir(parents=True, exist_ok=True)
    plan = load_plan(args.plan, args.quick)
    from agents.train import train_job
    if args.command == "run":
        records = run_jobs(train_job, train_jobs(plan, runs), args.workers, args.address)
        print(f"training: {len(records)} jobs done", flush=True)
    jobs = eval_jobs(plan, runs)
    if args.command == "report":      # a run still training (or never started) is left out
        jobs = [j for j in jobs if j.kind != "learner" or finished(Path(j.param))]
    evals = run_jobs(evaluate_job, jobs, args.workers, args.address)
    rows = build_rows(plan, evals, runs)
    recs = [json.loads(p.read_text()) for p in runs.glob("*/*/*/seed_*/train.json")]
    from vibrogym.studies.bench import machine_info
    meta = {"command": "python benchmarks/learners.py"
            + (" report" if args.command == "report" else "") + (" --quick" if args.quick else ""),
            "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
            "wall_s": time.perf_counter() - t0,
            "train_wall_s": float(sum(r["wall_s"] for r in recs)),
            "train_env_steps": int(sum(r["env_steps"] for r in recs)),
            "eval_wall_s": float(sum(e["eval_wall_s"] for e in evals)),
            "plan": str(args.plan), "quick": args.quick, "episodes": plan["episodes"],
            # the CPU of this report; the cached evaluations may be older (same kind so far).
            # Chaotic trajectories make a score exact only on the CPU that produced it
            # (tests/test_train.py::test_committed_learners_reproduce_their_benchmark_score)
            "cpu": machine_info()["cpu"]}
    (docs / "benchmark.json").write_text(json_text({"meta": meta, "rows": rows}))
    from vibrogym.studies.docs_blocks import replace_block
    replace_block(docs / "benchmark.md", "benchmark-table", markdown(rows, meta))
    plot_curves(plan, runs, docs / "benchmark_curves.png")
    if not args.quick and not args.no_models:
        for d in commit_models(plan, runs, MODELS):
            print("model:", d)
    print(f"{len(rows)} rows -> {docs / 'benchmark.json'} ({meta['wall_s']:.0f} s)", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
