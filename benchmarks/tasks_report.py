"""The gates of the task suite (issue 15 item 5), measured and written in one resumable run.

    python benchmarks/tasks_report.py                      # every task of the registry
    python benchmarks/tasks_report.py --tasks VibroFeedRate-v0 --episodes 50
    python benchmarks/tasks_report.py --quick --tasks VibroConveyor-v0 \\
        --data /tmp/q.jsonl --json /tmp/q.json --markdown /tmp/q.md     # smoke (tests)

For every task of ``agents/task_controllers.CONTROLLERS`` (or ``--tasks``) it evaluates with
:func:`vibrogym.benchmark.evaluate` (fixed evaluation seeds 10 000 + k, held-out piles of
``RESET_OPTIONS``) at ``difficulty="medium"``, ``plant_split="test_interp"``:

* J_random: ``random_policy(seed=0)``;
* the best constant policy: each of the registry's ``constants`` on the first
  ``--search-episodes`` episodes, then the best of them (by mean return) on all
  ``--episodes`` (its search episodes are reused: a slight selection bias in its favour,
  which makes gate 1 stricter, not looser);
* J_ref: the registry's reference; its seed spread = how much the ``--episodes`` mean
  moves between evaluation seeds, sd(episode returns, ddof 0) / sqrt(episodes) (the
  episodes are independent draws); the sd of single episodes is reported beside it;
* the oracle (when registered);
* the reference at ``difficulty="easy"``: its mean physical metrics against the task's
  ``spec`` (``agents/task_controllers``).

A task without difficulty levels (``VibroConveyor-v0``: not a plugin task) runs at
``difficulty=None`` for both "medium" and "easy" (one evaluation serves both).  Score S =
100 (J - J_random) / (J_ref - J_random).  Gates: (1) S(best constant) <= 50; (2) the
reference meets the spec at easy; (3) S(oracle) >= 120; (4) the seed spread of J_ref <
10 % of J_ref - J_random (the research note's wording, ``../shared/research/control_tasks.md``
section 6; docs/tasks.md says why this reading and gives the per-episode one too).

**Parallel.** ``--shard K/N`` runs only every N-th batch (those with index = K mod N) of
the plan, so N processes with K = 0 .. N-1 share the work of one plan on N cores (they
append to the same ``--data`` file under a lock, and a shard writes no docs); a last
run without ``--shard`` adds what is left (the best constant's episodes, when the shards
finished their search at different times) and writes the summaries.

**Resumable.** Every evaluation is a batch of ``--batch`` consecutive episodes
(``evaluate(..., start=k0, episodes=b)``; batches concatenate to one evaluation of all
episodes) appended as one JSON line to ``--data`` (default
``benchmarks/data/tasks_report.jsonl``) keyed by (task, controller, difficulty, split,
start, episodes, env kwargs); a rerun skips the batches already there, so an interrupted
run continues where it stopped.  Summaries go to ``--json`` (``docs/tasks_gates.json``) and
the ``tasks-gates`` block of ``--markdown`` (``docs/tasks.md``).  ``--quick``: each task's
``smoke_kwargs`` (a tiny scene, five steps), 2 episodes in batches of 1, 2 constants, its
own data file and no docs unless ``--json`` / ``--markdown`` are given (for the tests).

Cost: one evaluation episode is the task's ``max_episode_steps`` env steps on one core;
the plan (episodes per task) is printed first.
"""
from __future__ import annotations

import argparse
import fcntl
import json
import os
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402

import vibrogym  # noqa: E402,F401
from agents import task_controllers as TC  # noqa: E402
from vibrogym.benchmark import constant_policy, evaluate, random_policy  # noqa: E402
from vibrogym.env.plugins import TASK_PLUGINS  # noqa: E402
from vibrogym.jsonout import json_text  # noqa: E402
from vibrogym.studies.docs_blocks import replace_block  # noqa: E402

SPLIT = "test_interp"
DATA = ROOT / "benchmarks" / "data" / "tasks_report.jsonl"
QUICK_DATA = ROOT / "benchmarks" / "data" / "tasks_report_quick.jsonl"
GATES_JSON = ROOT / "docs" / "tasks_gates.json"
TASKS_MD = ROOT / "docs" / "tasks.md"
BLOCK = "tasks-gates"
FORMAT = 1                 # version of the data lines (a new format never reuses old lines)


def has_levels(env_id: str) -> bool:
    """Whether the env takes ``difficulty=`` (a plugin task)."""
    return gym.spec(env_id).kwargs.get("task") in TASK_PLUGINS


def level(env_id: str, name: str):
    return name if has_levels(env_id) else None


def batches(n: int, size: int) -> list:
    return [(s, min(size, n - s)) for s in range(0, n, size)]


class Store:
    """The JSON-lines file of finished batches (one record per line), keyed by :func:`key`."""

    def __init__(self, path: Path):
        self.path = Path(path)
        self.records = {}
        self.refresh()

    def refresh(self) -> None:
        """Read the file again (other shards may have added batches)."""
        if self.path.exists():
            for line in self.path.read_text().splitlines():
                if line.strip():
                    rec = json.loads(line)
                    if rec.get("format") == FORMAT:
                        self.records[self.key(**rec["key"])] = rec

    @staticmethod
    def key(task, controller, difficulty, plant_split, start, episodes, env_kwargs) -> str:
        return json.dumps([task, controller, difficulty, plant_split, start, episodes,
                           env_kwargs], sort_keys=True)

    def get(self, **k):
        return self.records.get(self.key(**k))

    def add(self, k: dict, result) -> dict:
        rec = {"format": FORMAT, "key": k, "policy": result.policy,
               "seeds": list(result.seeds), "returns": list(result.returns),
               "lengths": list(result.lengths),
               "episode_metrics": [dict(m) for m in result.episode_metrics],
               "wall_s": result.wall_time_s,
               "time": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}
        rec = json.loads(json_text(rec))
        self.path.parent.mkdir(parents=True, exist_ok=True)
        with open(self.path, "a") as fh:
            fcntl.flock(fh, fcntl.LOCK_EX)         # one whole line at a time (--shard)
            fh.write(json.dumps(rec) + "\n")
            fh.flush()
            os.fsync(fh.fileno())
            fcntl.flock(fh, fcntl.LOCK_UN)
        self.records[self.key(**k)] = rec
        return rec


class Task:
    """The plan of one task: which (controller, difficulty, episodes) to evaluate."""

    def __init__(self, env_id: str, args):
        self.env_id = env_id
        self.args = args
        self.kwargs = TC.smoke_kwargs(env_id) if args.quick else {}
        self.kwargs_key = json.loads(json_text(self.kwargs))
        self.medium, self.easy = level(env_id, "medium"), level(env_id, "easy")
        self.constants = TC.constants(env_id)[:2 if args.quick else None]
        self.missing = {}                 # role -> why it is not evaluated
        self.best_planned = False         # the best constant's batches are in the plan
        self.roles = set()                # the roles with a controller
        for role in TC.ROLES:
            try:
                TC.make_controller(env_id, role, self.medium, SPLIT)   # fails early if missing
                self.roles.add(role)
            except NotImplementedError as exc:
                self.missing[role] = str(exc)

    def key(self, controller, difficulty, start, episodes) -> dict:
        return {"task": self.env_id, "controller": controller, "difficulty": difficulty,
                "plant_split": SPLIT, "start": start, "episodes": episodes,
                "env_kwargs": self.kwargs_key}

    def policy(self, controller, difficulty):
        if controller == "random":
            return random_policy(seed=0)
        if controller.startswith("constant:"):
            return constant_policy(self.constants[int(controller.split(":")[1])])
        return TC.make_controller(self.env_id, controller, difficulty, SPLIT)

    def jobs_phase1(self) -> list:
        a = self.args
        out = [("random", self.medium, s, n) for s, n in batches(a.episodes, a.batch)]
        for i in range(len(self.constants)):
            out += [(f"constant:{i}", self.medium, s, n)
                    for s, n in batches(a.search_episodes, a.batch)]
        for role in TC.ROLES:
            if role in self.roles:
                out += [(role, self.medium, s, n) for s, n in batches(a.episodes, a.batch)]
        if "reference" in self.roles and self.easy != self.medium:
            out += [("reference", self.easy, s, n)
                    for s, n in batches(a.spec_episodes, a.batch)]
        return out

    def jobs_interleaved(self, store: "Store") -> list:
        """Phase 1, and the best constant's batches when its search is already stored, in
        the order of their first episode: an interrupted run then has every controller
        measured on about as many episodes (a stable sort keeps the controllers' order)."""
        jobs = self.jobs_phase1()
        best, _ = best_constant(self, store)
        self.best_planned = best is not None
        if best is not None:
            jobs += [j for j in self.jobs_best_constant(best) if j not in jobs]
        return sorted(jobs, key=lambda j: j[2])

    def jobs_best_constant(self, best: int) -> list:
        return [(f"constant:{best}", self.medium, s, n)
                for s, n in batches(self.args.episodes, self.args.batch)]


def run_job(task: Task, store: Store, job) -> dict | None:
    controller, difficulty, start, episodes = job
    k = task.key(controller, difficulty, start, episodes)
    rec = store.get(**k)
    if rec is not None:
        return rec
    result = evaluate(task.env_id, task.policy(controller, difficulty), difficulty=difficulty,
                      plant_split=SPLIT, episodes=episodes, start=start,
                      env_kwargs=task.kwargs or None)
    return store.add(k, result)


def collect(task: Task, store: Store, controller, difficulty, n_episodes) -> dict | None:
    """The concatenated batches of one controller (None unless all are in the store)."""
    recs = [store.get(**task.key(controller, difficulty, s, n))
            for s, n in batches(n_episodes, task.args.batch)]
    if any(r is None for r in recs):
        return None
    returns = np.concatenate([r["returns"] for r in recs])
    per = [m for r in recs for m in r["episode_metrics"]]
    metrics = {name: float(np.mean([m[name] for m in per if m.get(name) is not None]))
               for name in (per[0] if per else {})
               if any(m.get(name) is not None for m in per)}
    return {"mean_return": float(returns.mean()), "std_return": float(returns.std()),
            "episodes": int(returns.size), "returns": returns.tolist(), "metrics": metrics,
            "env_steps": int(sum(sum(r["lengths"]) for r in recs)),
            "wall_s": float(sum(r["wall_s"] for r in recs)),
            "policy": recs[0]["policy"]}


def best_constant(task: Task, store: Store):
    """(index, search means) of the constant with the best mean return over the search
    episodes, or (None, means) while the search is incomplete."""
    means = []
    for i in range(len(task.constants)):
        c = collect(task, store, f"constant:{i}", task.medium, task.args.search_episodes)
        means.append(None if c is None else c["mean_return"])
    if not means or any(m is None for m in means):
        return None, means
    return int(np.argmax(means)), means


def _score(j, j_ref, j_rand):
    if j is None or j_ref is None or j_rand is None or j_ref == j_rand:
        return None
    return 100.0 * (j - j_rand) / (j_ref - j_rand)


def _gate(value, passed, text):
    return {"value": value, "passed": passed, "text": text}


def gate_window(j_ref, j_oracle, j_constant, ref_std, episodes=1) -> dict | None:
    """The range of D = J_ref - J_random in which gates 1, 3 and 4 can hold together.

    With S = 100 (J - J_random) / D: gate 1 (S(best constant) <= 50) holds iff
    D <= 2 (J_ref - J_const); gate 3 (S(oracle) >= 120) iff D <= 5 (J_oracle - J_ref);
    gate 4 read per episode (sd(J_ref episodes) < 10 % of D) iff D > 10 sd (the seed spread
    of the n-episode J_ref, which the gate uses, needs only D > 10 sd / sqrt(n)).  So ``low`` = 10 sd, ``high`` = the
    smaller of the two upper bounds (``high_gate1``, ``high_gate3``), ``feasible`` =
    low < high (``low`` = 10 sd / sqrt(episodes), gate 4 as used; ``low_per_episode`` =
    10 sd and ``feasible_per_episode`` for the stricter reading): when it is False no random baseline can pass all three, and the task (its
    disturbances or sensing) must widen the oracle's or the constant's gap to the reference.
    None when a number is missing."""
    if None in (j_ref, j_oracle, j_constant, ref_std):
        return None
    h1, h3 = 2.0 * (j_ref - j_constant), 5.0 * (j_oracle - j_ref)
    low, high = 10.0 * ref_std / np.sqrt(max(1, episodes)), min(h1, h3)
    return {"low": low, "high": high, "high_gate1": h1, "high_gate3": h3,
            "feasible": bool(low < high), "low_per_episode": 10.0 * ref_std,
            "feasible_per_episode": bool(10.0 * ref_std < high)}


def summarise(task: Task, store: Store) -> dict:
    a = task.args
    rand = collect(task, store, "random", task.medium, a.episodes)
    ref = collect(task, store, "reference", task.medium, a.episodes) \
        if "reference" in task.roles else None
    orc = collect(task, store, "oracle", task.medium, a.episodes) \
        if "oracle" in task.roles else None
    ref_easy = collect(task, store, "reference", task.easy, a.spec_episodes) \
        if "reference" in task.roles else None
    best, search = best_constant(task, store)
    const = None if best is None else \
        collect(task, store, f"constant:{best}", task.medium, a.episodes)
    j = {name: (None if c is None else c["mean_return"])
         for name, c in (("random", rand), ("best_constant", const), ("reference", ref),
                         ("oracle", orc))}
    scores = {name: _score(v, j["reference"], j["random"]) for name, v in j.items()}
    spread = None if ref is None or rand is None or j["reference"] == j["random"] else \
        ref["std_return"] / abs(j["reference"] - j["random"])
    # standard errors of the scores from the episodes' spread (J_ref, J_random held fixed),
    # to tell a gate on the line from one passed or failed; and the other reading of gate 4:
    # the standard error of the n-episode mean J_ref over J_ref - J_random
    score_se = {name: (None if c is None or j["reference"] is None or j["random"] is None
                       or j["reference"] == j["random"] else
                       100.0 * c["std_return"] / np.sqrt(max(1, len(c["returns"])))
                       / abs(j["reference"] - j["random"]))
                for name, c in (("best_constant", const), ("oracle", orc), ("reference", ref))}
    # gate 4, "the seed spread of J_ref" (docs/tasks.md, research note section 6): how much
    # the n-episode mean J_ref moves from one evaluation seed to another, sd / sqrt(n) of
    # the episodes (they are independent draws); `spread` (single episodes) is the
    # stricter reading, recorded beside it
    seed_spread = None if spread is None else spread / np.sqrt(max(1, len(ref["returns"])))
    # paired differences from the reference on the same episodes (same seeds and piles):
    # mean and its standard error, in return units and in score points
    paired = {}
    for name, c in (("best_constant", const), ("oracle", orc)):
        if c is None or ref is None or len(c["returns"]) != len(ref["returns"]):
            paired[name] = None
            continue
        diff = np.asarray(c["returns"]) - np.asarray(ref["returns"])
        se = float(diff.std(ddof=1) / np.sqrt(diff.size)) if diff.size > 1 else None
        span = None if j["random"] is None or j["reference"] == j["random"] else \
            abs(j["reference"] - j["random"])
        paired[name] = {"mean": float(diff.mean()), "se": se,
                        "score_mean": None if span is None else 100.0 * float(diff.mean()) / span,
                        "score_se": None if span is None or se is None else 100.0 * se / span}
    spec_fn = TC.spec(task.env_id)
    if ref_easy is None or spec_fn is None:
        spec_met, spec_text = None, ("no spec defined in agents/task_controllers.py"
                                     if spec_fn is None else "reference at easy not measured")
    else:
        spec_met, spec_text = spec_fn(ref_easy["metrics"])
    s_const, s_orc = scores["best_constant"], scores["oracle"]
    gates = {
        "best_constant_score_le_50": _gate(s_const, None if s_const is None else s_const <= 50,
                                           "S(best constant) <= 50"),
        "reference_spec_at_easy": _gate(None if ref_easy is None else ref_easy["metrics"],
                                        spec_met, spec_text),
        "oracle_score_ge_120": _gate(s_orc, None if s_orc is None else s_orc >= 120,
                                     "S(oracle) >= 120" + (f" ({task.missing['oracle']})"
                                                           if "oracle" in task.missing else "")),
        "reference_spread_lt_10pct": _gate(
            seed_spread, None if seed_spread is None else seed_spread < 0.1,
            f"seed spread of J_ref (sd / sqrt({a.episodes}) of its episodes) < 10 % of "
            "J_ref - J_random"),
    }
    parts = [c for c in (rand, ref, orc, const) + ((ref_easy,) if task.easy != task.medium
                                                    else ()) if c is not None]
    complete = all(g["passed"] is not None for g in gates.values())
    return {
        "env_id": task.env_id, "difficulty": task.medium, "easy_difficulty": task.easy,
        "plant_split": SPLIT, "episodes": a.episodes, "search_episodes": a.search_episodes,
        "spec_episodes": a.spec_episodes,
        "env_kwargs": task.kwargs_key, "J": j, "scores": scores,
        "reference_std": None if ref is None else ref["std_return"],
        "reference_episode_spread": spread,
        "score_se": score_se,
        "paired": paired,
        "best_constant": {"index": best, "action": None if best is None else task.constants[best],
                          "search_means": search, "constants": task.constants},
        "reference_easy": None if ref_easy is None else
        {"mean_return": ref_easy["mean_return"], "metrics": ref_easy["metrics"]},
        "metrics": {name: c["metrics"] for name, c in (("random", rand), ("best_constant", const),
                                                     ("reference", ref), ("oracle", orc))
                    if c is not None},
        "policies": {name: c["policy"] for name, c in (("random", rand), ("best_constant", const),
                                                     ("reference", ref), ("oracle", orc))
                     if c is not None},
        "gate_window": gate_window(j["reference"], j["oracle"], j["best_constant"],
                                   None if ref is None else ref["std_return"],
                                   0 if ref is None else len(ref["returns"])),
        "gates": gates, "all_gates_passed": complete and all(g["passed"] for g in gates.values()),
        "missing": task.missing,
        "reward_threshold_measured": j["reference"],
        "env_steps": int(sum(c["env_steps"] for c in parts)),
        "wall_s": float(sum(c["wall_s"] for c in parts)),
    }


def _f(v, fmt="{:.2f}"):
    return "—" if v is None else fmt.format(v)


def _g(gate):
    return {True: "pass", False: "**fail**", None: "n/a"}[gate["passed"]]


def markdown(summaries: list, args, eval_wall: float) -> str:
    rows = ["| task | difficulty / split | episodes | J_random | best constant: J (S) | "
            "reference: J (sd) | oracle: J (S) | 1: S(const) <= 50 | 2: spec at easy | "
            "3: S(oracle) >= 120 | 4: seed spread of J_ref < 10 % (single episodes) |",
            "|" + "---|" * 11]
    for s in summaries:
        j, sc, g = s["J"], s["scores"], s["gates"]
        rows.append(
            f"| `{s['env_id']}` | {s['difficulty'] or '(none)'} / {s['plant_split']} | "
            f"{s['episodes']} | {_f(j['random'])} | {_f(j['best_constant'])} "
            f"({_f(sc['best_constant'], '{:.0f}')}) | {_f(j['reference'])} "
            f"({_f(s['reference_std'])}) | {_f(j['oracle'])} ({_f(sc['oracle'], '{:.0f}')}) | "
            f"{_g(g['best_constant_score_le_50'])} | {_g(g['reference_spec_at_easy'])} | "
            f"{_g(g['oracle_score_ge_120'])} | {_g(g['reference_spread_lt_10pct'])} "
            f"({_f(g['reference_spread_lt_10pct']['value'], '{:.1%}')} "
            f"({_f(s.get('reference_episode_spread'), '{:.1%}')})) |")
    notes = []
    for s in summaries:
        g = s["gates"]
        spread = s.get("reference_episode_spread")
        se = s.get("score_se") or {}
        w = s.get("gate_window")
        window = "" if w is None or s["J"]["random"] is None else (
            f" Gates 1, 3, 4 can hold together only for {w['low']:.1f} < J_ref - J_random <= "
            f"{w['high']:.1f} (gate 1 <= {w['high_gate1']:.1f}, gate 3 <= {w['high_gate3']:.1f}, "
            f"gate 4 > {w['low']:.1f}): "
            + (f"{'empty' if not w['feasible'] else 'open'}; measured "
               f"{s['J']['reference'] - s['J']['random']:.1f}; gate 4 read per episode "
               f"needs > {w.get('low_per_episode', w['low']):.1f} ("
               f"{'open' if w.get('feasible_per_episode', w['feasible']) else 'empty'})."))
        notes.append(f"* `{s['env_id']}`: spec at easy ({s['easy_difficulty'] or 'no levels'}): "
                     f"{g['reference_spec_at_easy']['text']}; reference sd / (J_ref - J_random) "
                     f"= {_f(spread, '{:.3f}')} per episode, "
                     f"{_f(None if se.get('reference') is None else se['reference'] / 100, '{:.3f}')}"
                     f" for the {s['episodes']}-episode mean; standard errors of S: best constant "
                     f"{_f(se.get('best_constant'), '{:.1f}')}, oracle "
                     f"{_f(se.get('oracle'), '{:.1f}')}; "
                     + "".join(f"{name.replace('_', ' ')} - reference on the same episodes "
                               f"{pr['mean']:+.2f} +- {_f(pr['se'])} "
                               f"({pr['score_mean']:+.1f} score points); "
                               for name, pr in (s.get("paired") or {}).items()
                               if pr is not None and pr["score_mean"] is not None)
                     + "best constant "
                     f"{s['best_constant']['action']}; "
                     + ("; ".join(f"{k}: {v}" for k, v in s["missing"].items()) or "all roles "
                        "registered")
                     + f"; {s['env_steps']} env steps, {s['wall_s']:.0f} s in the evaluations "
                       "summarised (the constant search besides)." + window)
    cmd = "python benchmarks/tasks_report.py " + " ".join(args.argv)
    return "\n".join(rows) + "\n\n" + "\n".join(notes) + (
        f"\n\nS = 100 (J - J_random) / (J_ref - J_random); J = mean return over the "
        f"evaluation episodes (seeds 10000 + k, `vibrogym.benchmark.evaluate`).  Generated by "
        f"`{cmd.strip()}` ({time.strftime('%Y-%m-%d', time.gmtime())}; wall time of all its "
        f"stored batches {eval_wall:.0f} s on {os.cpu_count()} shared cores, load "
        f"{os.getloadavg()[0]:.1f} at the end).")


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--tasks", nargs="+", default=None,
                   help="env ids (default: every id of agents/task_controllers.CONTROLLERS)")
    p.add_argument("--episodes", type=int, default=None,
                   help="evaluation episodes per controller (default 50; --quick 2)")
    p.add_argument("--search-episodes", type=int, default=None,
                   help="episodes per constant in the search (default 5; --quick 1)")
    p.add_argument("--spec-episodes", type=int, default=None,
                   help="episodes of the reference at easy for the spec (gate 2; default: "
                        "--episodes)")
    p.add_argument("--batch", type=int, default=None,
                   help="episodes per stored batch (default 5; --quick 1)")
    p.add_argument("--quick", action="store_true", help="tiny tasks (smoke_kwargs) for a test")
    p.add_argument("--data", default=None, help="the JSON-lines store of finished batches")
    p.add_argument("--json", default=None, help=f"summary JSON (default {GATES_JSON})")
    p.add_argument("--markdown", default=None,
                   help=f"Markdown file whose '{BLOCK}' block gets the table (default {TASKS_MD})")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--shard", default=None, metavar="K/N",
                   help="run only the batches with index = K mod N (N parallel processes; "
                        "writes no docs: finish with a run without --shard)")
    args = p.parse_args(argv)
    shard = None
    if args.shard is not None:
        try:
            k_shard, n_shard = (int(v) for v in args.shard.split("/"))
        except ValueError:
            p.error(f"--shard {args.shard!r}: K/N with integers 0 <= K < N")
        if not 0 <= k_shard < n_shard:
            p.error(f"--shard {args.shard!r}: K/N with integers 0 <= K < N")
        shard = (k_shard, n_shard)
    args.argv = argv
    q = args.quick
    args.episodes = args.episodes or (2 if q else 50)
    args.search_episodes = args.search_episodes or (1 if q else 5)
    args.batch = args.batch or (1 if q else 5)
    for name in ("episodes", "search_episodes", "batch"):
        if getattr(args, name) < 1:
            p.error(f"--{name.replace('_', '-')} must be >= 1")
    args.search_episodes = min(args.search_episodes, args.episodes)
    args.spec_episodes = args.spec_episodes or args.episodes
    if args.spec_episodes < 1:
        p.error("--spec-episodes must be >= 1")
    data = Path(args.data or (QUICK_DATA if q else DATA))
    out_json = args.json or (None if q else GATES_JSON)
    out_md = args.markdown or (None if q else TASKS_MD)
    if shard is not None:
        out_json = out_md = None
    ids = args.tasks or list(TC.registered())
    for env_id in ids:
        if env_id not in TC.CONTROLLERS:
            p.error(f"--tasks: {env_id!r} has no entry in agents/task_controllers.CONTROLLERS "
                    f"(registered: {', '.join(TC.registered())})")
    store = Store(data)
    tasks = [Task(env_id, args) for env_id in ids]
    plan = {t.env_id: t.jobs_interleaved(store) for t in tasks}
    if shard is not None:
        plan = {e: [j for i, j in enumerate(jobs) if i % shard[1] == shard[0]]
                for e, jobs in plan.items()}
    extra = {t.env_id: 0 if t.best_planned else max(0, args.episodes - args.search_episodes)
             for t in tasks}
    total = sum(n for jobs in plan.values() for *_, n in jobs) + sum(extra.values())
    for t in tasks:
        n = sum(j[-1] for j in plan[t.env_id]) + extra[t.env_id]
        steps = gym.spec(t.env_id).max_episode_steps if not q else \
            t.kwargs.get("max_episode_steps", gym.spec(t.env_id).max_episode_steps)
        print(f"{t.env_id}: {n} episodes planned (<= {n * steps} env steps)"
              + "".join(f"; no {r}: {m}" for r, m in t.missing.items()), flush=True)
    bar = None
    if not args.no_progress:
        from tqdm.auto import tqdm
        bar = tqdm(total=total, unit="episode", desc="tasks_report")
    t0 = time.perf_counter()
    summaries = []
    for t in tasks:
        for job in plan[t.env_id]:
            if bar is not None:
                bar.set_postfix_str(f"{t.env_id} {job[0]} {job[1]} @{job[2]}")
            run_job(t, store, job)
            if bar is not None:
                bar.update(job[-1])
        store.refresh()
        best, _ = best_constant(t, store)
        if best is not None and not t.best_planned:
            jobs = t.jobs_best_constant(best)
            if shard is not None:
                jobs = [j for i, j in enumerate(jobs) if i % shard[1] == shard[0]]
            for job in jobs:
                counted = job[2] + job[3] <= args.search_episodes    # run in the search
                run_job(t, store, job)
                if bar is not None and not counted:
                    bar.update(job[-1])
        summaries.append(summarise(t, store))
    if bar is not None:
        bar.close()
    wall = time.perf_counter() - t0
    if out_json is not None:
        old = {}
        if Path(out_json).exists() and not q:
            old = {s["env_id"]: s for s in json.loads(Path(out_json).read_text()).get("tasks", [])}
        old.update({s["env_id"]: s for s in summaries})
        doc = {"generated": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
               "command": "python benchmarks/tasks_report.py " + " ".join(argv),
               "plant_split": SPLIT, "tasks": list(old.values())}
        Path(out_json).parent.mkdir(parents=True, exist_ok=True)
        Path(out_json).write_text(json_text(doc, indent=1) + "\n")
        summaries = list(old.values())
    if out_md is not None:
        listed = {s["env_id"] for s in summaries}
        eval_wall = sum(r["wall_s"] for r in store.records.values()
                        if r["key"]["task"] in listed)
        replace_block(out_md, BLOCK, markdown(summaries, args, eval_wall))
    for s in summaries:
        print(json_text({k: s[k] for k in ("env_id", "J", "scores", "all_gates_passed")}))
    print(f"tasks_report: {wall:.1f} s", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
