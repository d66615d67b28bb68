"""agents/train.py (every algo, flags, rl-zoo3 files, resume; every algo on every task), the
learners' statistics and drive-quality helpers, and benchmarks/learners.py --quick:
seconds-long runs on tiny scenes."""
import json
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

# 8 soft particles, 0.02 s intervals, 5-interval episodes (as agents/task_controllers' smoke)
TINY = {"n_particles": 8, "stiffness_scale": 100.0, "control_interval": 0.02,
        "max_episode_steps": 5}
FAST = {"ppo": {"n_steps": 16, "batch_size": 16, "n_epochs": 2},
        "recurrentppo": {"n_steps": 16, "batch_size": 16, "n_epochs": 2},
        "sac": {"learning_starts": 8, "batch_size": 16},
        "tqc": {"learning_starts": 8, "batch_size": 16}}


def _args(algo, out, timesteps=32, **kw):
    from agents.train import TrainArgs
    return TrainArgs(algo=algo, timesteps=timesteps, num_envs=2, env_kwargs=dict(TINY),
                     out=str(out), eval_episodes=1, hp=dict(FAST[algo]), **kw)


# ------------------------------------------------------------ statistics, drive quality
def test_crossed_bootstrap_matches_the_hand_computed_distribution():
    """scores [[0, 1], [2, 10]] (2 seeds x 2 episodes): rows and columns resampled
    independently give 16 equally likely 2x2 matrices; the IQM of 4 values is the mean of
    the middle two.  Rows (0,0): IQMs 0, .5, .5, 1; rows (1,1): 2, 6, 6, 10; mixed rows
    (twice): 1, 1.5, 1.5, 5.5.  CDF (of 16): 0:1, .5:3, 1:6, 1.5:10, 2:11, 5.5:13, 6:15,
    10:16, so the 25 / 75 % quantiles are 1 and 5.5 and the 5 / 95 % ones 0 and 10."""
    from vibrogym.benchmark_stats import crossed_bootstrap_ci, iqm
    x = [[0.0, 1.0], [2.0, 10.0]]
    assert iqm(np.ravel(x)) == pytest.approx(1.5)
    assert crossed_bootstrap_ci(x, n_boot=20000, level=0.5) == pytest.approx((1.0, 5.5))
    assert crossed_bootstrap_ci(x, n_boot=20000, level=0.9) == pytest.approx((0.0, 10.0))
    # the vectorised IQM path equals the generic one; one seed = a 1-D array
    y = np.random.default_rng(1).normal(size=(3, 7))
    generic = crossed_bootstrap_ci(y, stat=lambda v: iqm(v), n_boot=300, seed=4)
    assert crossed_bootstrap_ci(y, n_boot=300, seed=4) == pytest.approx(generic, rel=1e-12)
    assert crossed_bootstrap_ci(y[0]) == crossed_bootstrap_ci(y[:1])
    with pytest.raises(ValueError, match="scores"):
        crossed_bootstrap_ci([[1.0, np.nan]])


def test_action_metrics_by_hand():
    from vibrogym.benchmark import action_metrics
    from vibrogym.control import Episode
    u = np.array([[0.0, 0.0], [0.5, -0.5], [2.0, -0.5], [0.995, -0.5]])
    ep = Episode(0.0, 4, np.zeros(4), u, np.zeros((5, 1)), {}, {}, False, True)
    m = action_metrics(ep, -1.0, 1.0)
    # clipped (0,0) (.5,-.5) (1,-.5) (.995,-.5): |du| = 1.0, 0.5, 0.005; the last two within
    # 1 % of the range (0.02) of the upper bound
    assert m["action_tv"] == pytest.approx(1.505)
    assert m["at_bounds"] == pytest.approx(0.5)
    # other bounds are scaled to [-1, 1] first: [0, 10] -> 5 to 10 is a change of 1
    ep2 = Episode(0.0, 2, np.zeros(2), np.array([[5.0], [10.0]]), np.zeros((3, 1)), {}, {},
                  False, True)
    assert action_metrics(ep2, 0.0, 10.0) == pytest.approx({"action_tv": 1.0, "at_bounds": 0.5})


# ------------------------------------------------------------------- flags and YAML
def test_every_hyperparameter_is_a_flag_and_wins_over_the_yaml():
    pytest.importorskip("sb3_contrib")
    pytest.importorskip("yaml")
    from agents.train import parse_args, resolve
    args = parse_args(["--algo", "tqc", "--use-sde", "--learning-rate", "1e-4", "--policy-kwargs",
                       '{"net_arch": [32, 32]}', "--top-quantiles-to-drop-per-net", "3",
                       "--frame-stack", "3", "--timesteps", "500", "--env-kwargs",
                       '{"n_particles": 8}', "--train-freq", "[2, \"step\"]"])
    cfg = resolve(args)
    kw = cfg["kwargs"]
    assert kw["learning_rate"] == 1e-4 and kw["use_sde"] is True
    assert kw["policy_kwargs"] == {"net_arch": [32, 32]} and kw["train_freq"] == (2, "step")
    assert kw["top_quantiles_to_drop_per_net"] == 3 and kw["tau"] == 0.02    # tau from tqc.yml
    assert cfg["frame_stack"] == 3 and cfg["timesteps"] == 500
    assert cfg["plant_split"] == "train"                                   # tqc.yml env_kwargs
    assert cfg["env_kwargs"] == {"n_particles": 8}
    with pytest.raises(ValueError, match="n-epochs"):                      # SAC has no n_epochs
        parse_args(["--algo", "sac", "--n-epochs", "3"])
    with pytest.raises(ValueError, match="algo"):
        parse_args(["--algo", "dqn"])


def test_zoo_file_features(tmp_path):
    """The rl-zoo3 format: a 'default' entry for unknown ids, zoo strings for policy_kwargs
    and normalize (literals only, no eval), lin_<x> schedules; unknown keys are refused."""
    pytest.importorskip("stable_baselines3")
    pytest.importorskip("yaml")
    from agents.train import TrainArgs, resolve
    f = tmp_path / "ppo.yml"
    f.write_text("default:\n  n_timesteps: 1000\n  policy_kwargs: \"dict(net_arch=[8, 8])\"\n"
                 "  normalize: \"{'norm_obs': True, 'norm_reward': False}\"\n"
                 "  learning_rate: lin_0.001\n")
    cfg = resolve(TrainArgs(env_id="VibroNew-v0", hyperparams=str(f)))
    assert cfg["kwargs"]["policy_kwargs"] == {"net_arch": [8, 8]}
    assert cfg["normalize"] == {"norm_obs": True, "norm_reward": False}
    assert cfg["kwargs"]["learning_rate"](1.0) == pytest.approx(1e-3)
    assert cfg["kwargs"]["learning_rate"](0.5) == pytest.approx(5e-4)
    assert cfg["timesteps"] == 1000 and cfg["num_envs"] == 8
    f.write_text("default:\n  n_timesteps: 10\n  policy_kwargs: \"__import__('os')\"\n")
    with pytest.raises(ValueError, match="policy_kwargs"):
        resolve(TrainArgs(env_id="VibroNew-v0", hyperparams=str(f)))
    f.write_text("default:\n  n_timesteps: 10\n  n_epochs_typo: 3\n")
    with pytest.raises(ValueError, match="n_epochs_typo"):
        resolve(TrainArgs(env_id="VibroNew-v0", hyperparams=str(f)))


# ----------------------------------------------------------------- training smoke
@pytest.mark.parametrize("algo", ["ppo", "sac", "tqc", "recurrentppo"])
def test_each_algo_trains_and_evaluates(tmp_path, algo):
    pytest.importorskip("stable_baselines3")
    pytest.importorskip("sb3_contrib")
    from agents.learned import load_learner
    from agents.train import train
    from vibrogym.benchmark import evaluate
    extra = {"frame_stack": 2} if algo in ("ppo", "recurrentppo") else {}
    rec = train(_args(algo, tmp_path / algo, 32, **extra))    # SAC / TQC: gSDE (their YAML)
    assert rec["done"] and rec["env_steps"] >= 32 and rec["algo"] == algo
    assert rec["plant_split"] == "train" and rec["frame_stack"] == extra.get("frame_stack", 1)
    steps = [p["env_steps"] for p in rec["learning_curve"]]
    assert steps == sorted(steps) and steps[-1] == rec["env_steps"]
    for d in (tmp_path / algo, tmp_path / algo / "best"):
        assert (d / "model.zip").exists() and (d / "vecnormalize.pkl").exists()
        policy, record = load_learner(d)
        res = evaluate("VibroConveyor-v0", policy, plant_split="test_interp", episodes=1,
                       env_kwargs=TINY)
        assert res.lengths == (5,) and np.isfinite(res.mean_return)
        assert 0.0 <= res.at_bounds <= 1.0 and res.action_tv >= 0.0
    assert record["seed"] == 0


ISSUE15_TASKS = ["VibroFeedRate-v0", "VibroDosing-v0", "VibroResonantDrive-v0", "VibroSurge-v0"]


@pytest.mark.parametrize("task", ISSUE15_TASKS)
def test_every_algo_trains_and_evaluates_on_each_task(tmp_path, task):
    """Issue 16's smoke: each algorithm trains for a few env steps on each issue-15 task
    (its tiny version, ``agents.task_controllers.smoke_kwargs``: soft contacts, five-step
    episodes) on the train split at medium, and its saved best model is evaluated on
    test_interp through ``vibrogym.benchmark.evaluate``."""
    pytest.importorskip("stable_baselines3")
    pytest.importorskip("sb3_contrib")
    from agents.learned import load_learner
    from agents.task_controllers import smoke_kwargs
    from agents.train import TrainArgs, train
    from vibrogym.benchmark import evaluate
    tiny = smoke_kwargs(task)
    for algo in ("ppo", "sac", "tqc", "recurrentppo"):
        rec = train(TrainArgs(algo=algo, env_id=task, difficulty="medium", timesteps=16,
                              num_envs=2, env_kwargs=dict(tiny), out=str(tmp_path / algo),
                              eval_episodes=1, hp=dict(FAST[algo], **(
                                  {"n_steps": 8, "batch_size": 8} if "ppo" in algo else {}))))
        assert rec["done"] and rec["env_steps"] >= 16 and rec["env_id"] == task, algo
        assert rec["difficulty"] == "medium" and rec["plant_split"] == "train"
        policy, _ = load_learner(tmp_path / algo / "best")
        res = evaluate(task, policy, difficulty="medium", plant_split="test_interp",
                       episodes=1, env_kwargs=dict(tiny))
        assert res.lengths[0] >= 1 and np.isfinite(res.mean_return), algo
        assert 0.0 <= res.at_bounds <= 1.0 and res.action_tv >= 0.0


def test_checkpoint_resume_and_finished_runs(tmp_path):
    """A run of 64 steps with checkpoints, then the same --out asked for 96: it resumes
    from the 64-step checkpoint (the record says so, the curve goes on); asking again for
    96 does not rerun; --no-resume starts over."""
    pytest.importorskip("stable_baselines3")
    from agents.train import train
    out = tmp_path / "run"
    first = train(_args("ppo", out, 64, checkpoint_every=32, eval_every=32))
    assert first["resumes"] == [] and first["env_steps"] == 64
    last = json.loads((out / "checkpoints" / "last.json").read_text())
    assert last["env_steps"] == 64 and (out / "checkpoints" / last["dir"] / "model.zip").exists()
    second = train(_args("ppo", out, 96, checkpoint_every=32, eval_every=32))
    assert second["resumes"] == [64] and second["env_steps"] == 96
    assert [p["env_steps"] for p in second["learning_curve"]] == [32, 64, 96]
    assert second["wall_s"] > first["wall_s"]
    assert train(_args("ppo", out, 96, checkpoint_every=32)).get("skipped") is True
    fresh = train(_args("ppo", out, 32, resume=False))
    assert fresh["resumes"] == [] and fresh["env_steps"] == 32


def test_seeds_run_in_process_one_job_per_seed(tmp_path):
    pytest.importorskip("stable_baselines3")
    import dataclasses

    from agents.train import train_many
    args = dataclasses.replace(_args("ppo", tmp_path, 16), seeds="3,4", workers=0)
    recs = train_many(args)
    assert [r["seed"] for r in recs] == [3, 4]
    assert all((tmp_path / f"seed_{k}" / "model.zip").exists() for k in (3, 4))


def test_learners_benchmark_quick(tmp_path):
    """benchmarks/learners.py --quick on a one-algo plan: rows with the issue's keys, a
    score relative to this run's reference and random rows, and a rerun from the cache."""
    pytest.importorskip("stable_baselines3")
    import yaml

    from benchmarks import learners as L
    plan = yaml.safe_load(L.PLAN.read_text())
    plan["quick"]["algos"] = ["ppo"]
    plan["quick"]["timesteps"] = 16
    plan["quick"]["env_kwargs"] = {"VibroConveyor-v0": TINY}
    (tmp_path / "plan.yml").write_text(yaml.safe_dump(plan))
    argv = ["--quick", "--plan", str(tmp_path / "plan.yml"), "--runs", str(tmp_path / "runs"),
            "--docs", str(tmp_path / "docs")]
    assert L.main(argv) == 0
    data = json.loads((tmp_path / "docs" / "benchmark.json").read_text())
    rows = {(r["plant_split"], r["controller"]): r for r in data["rows"]}
    for split in ("test_interp", "test_extrap"):
        for c in ("random", "reference", "best constant", "ppo"):
            r = rows[(split, c)]
            assert set(L.ROW_KEYS) <= set(r)
        assert rows[(split, "random")]["score_iqm"] == pytest.approx(0.0)
        # paired with the reference on the same episodes: the mean scores' difference
        assert rows[(split, "random")]["vs_reference"] == pytest.approx(-100.0)
        assert "vs_reference" not in rows[(split, "reference")]
        lo, hi = rows[(split, "ppo")]["vs_reference_ci"]
        assert lo <= rows[(split, "ppo")]["vs_reference"] <= hi
        assert rows[(split, "reference")]["score_iqm"] == pytest.approx(100.0)
        assert rows[(split, "ppo")]["env_steps"] >= 16 and rows[(split, "ppo")]["wall_s"] > 0
    assert "benchmark-table:begin" in (tmp_path / "docs" / "benchmark.md").read_text()
    assert (tmp_path / "docs" / "benchmark_curves.png").exists()
    assert L.main(argv) == 0                                # resumed: everything cached
    again = json.loads((tmp_path / "docs" / "benchmark.json").read_text())
    assert [r["score_iqm"] for r in again["rows"]] == [r["score_iqm"] for r in data["rows"]]


def test_a_named_learner_entry_trains_its_algo_with_its_own_flags(tmp_path):
    """A plan can hold one algorithm twice: ``sac_utd1: {algo: sac, ...}`` trains SAC into
    its own run folder, and the entry's train flags win over the plan-wide defaults."""
    pytest.importorskip("stable_baselines3")
    from benchmarks import learners as L
    plan = {"validation_episodes": 1, "tasks": {"VibroConveyor-v0": {"learners": {
        "sac": {"timesteps": 100, "seeds": [0]},
        "sac_utd1": {"algo": "sac", "timesteps": 400, "seeds": [0, 1], "eval_episodes": 3,
                     "eval_every": 200, "hp": {"gradient_steps": 8}}}}}}
    jobs = L.train_jobs(plan, tmp_path)
    assert [(j.algo, Path(j.out).parts[-2:]) for j in jobs] == [
        ("sac", ("sac", "seed_0")), ("sac", ("sac_utd1", "seed_0")), ("sac", ("sac_utd1", "seed_1"))]
    plain, named = jobs[0], jobs[1]
    assert (plain.eval_episodes, plain.eval_every, plain.hp) == (1, 10, {})
    assert (named.eval_episodes, named.eval_every, named.hp) == (3, 200, {"gradient_steps": 8})
    assert L.learner_algo("tqc", {}) == "tqc"


def test_a_run_with_other_settings_is_not_reused(tmp_path):
    """The same --out with another hyperparameter (or residual scale) is refused with the
    differing settings named, for a finished run and for a checkpoint alike."""
    pytest.importorskip("stable_baselines3")
    from dataclasses import replace

    from agents.train import train
    out = tmp_path / "r"
    train(_args("sac", out, 16, checkpoint_every=8))
    other = dict(FAST["sac"], gamma=0.5)
    with pytest.raises(ValueError, match="other settings.*hyperparams"):
        train(replace(_args("sac", out, 16), hp=other))
    (out / "train.json").unlink()                       # only the checkpoint is left
    with pytest.raises(ValueError, match="last.json was made with other settings"):
        train(replace(_args("sac", out, 24), hp=other))
    assert train(_args("sac", out, 24))["env_steps"] >= 24      # same settings: resumes


def test_quick_entries_take_their_flags_by_name_or_algo():
    from benchmarks import learners as L
    quick = {"timesteps": 64, "train": {"sac": {"num_envs": 2, "hp": {"learning_starts": 16}}}}
    entry = {"algo": "sac", "timesteps": 20000, "seeds": [0, 1], "residual": "reference",
             "hp": {"gradient_steps": 8, "learning_starts": 1000}}
    q = L.quick_entry("sac_residual", entry, quick)
    assert q["timesteps"] == 64 and q["seeds"] == [0] and q["num_envs"] == 2
    assert q["residual"] == "reference"
    assert q["hp"] == {"gradient_steps": 8, "learning_starts": 16}


def test_report_leaves_out_runs_that_have_not_finished(tmp_path):
    """``learners.py report`` evaluates a learner only when its run's train.json says done
    (a run still training has checkpoints and best/ but no record)."""
    import json as _json

    from benchmarks import learners as L
    done, busy = tmp_path / "done" / "seed_0", tmp_path / "busy" / "seed_0"
    for d in (done, busy):
        (d / "best").mkdir(parents=True)
    (done / "train.json").write_text(_json.dumps({"done": True}))
    assert L.finished(done) and L.finished(done / "best")
    assert not L.finished(busy) and not L.finished(busy / "best")


def test_a_cached_evaluation_is_stale_for_another_episode_count(tmp_path, monkeypatch):
    """The evaluation cache is keyed by (task, difficulty, split, controller): a plan that
    asks for more episodes re-evaluates instead of reading the shorter cached run."""
    from benchmarks import learners as L
    job = L.EvalJob("VibroConveyor-v0", None, "test_interp", "random", "random", None, 1,
                    dict(TINY), str(tmp_path / "random.json"))
    first = L.evaluate_job(job)
    assert len(first["returns"]) == 1 and L.evaluate_job(job) == first       # cached
    longer = L.evaluate_job(L.EvalJob(*[2 if f == "episodes" else getattr(job, f)
                                        for f in job.__dataclass_fields__]))
    assert len(longer["returns"]) == 2


def test_seeds_on_the_dask_engine(tmp_path):
    """--seeds 0,1 --workers 2: two jobs on a local Dask cluster (workers import agents/)."""
    pytest.importorskip("stable_baselines3")
    pytest.importorskip("distributed")
    import subprocess
    res = subprocess.run([sys.executable, "agents/train.py", "--algo", "ppo", "--timesteps", "16",
                          "--num-envs", "2", "--env-kwargs", json.dumps(TINY), "--n-steps", "8",
                          "--batch-size", "8", "--eval-episodes", "1", "--seeds", "0,1",
                          "--workers", "2", "--out", str(tmp_path), "--json"],
                         cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr[-3000:]
    recs = json.loads(res.stdout)
    assert sorted(r["seed"] for r in recs) == [0, 1]
    assert all((tmp_path / f"seed_{k}" / "best" / "model.zip").exists() for k in (0, 1))


def _committed_learners():
    for rec in sorted((ROOT / "agents" / "models").glob("*/*/train.json")) + \
            sorted((ROOT / "agents" / "models").glob("*/*/*/train.json")):
        data = json.loads(rec.read_text())
        if "algo" in data and "learning_curve" in data:
            yield rec.parent


CROSS_CPU_SCORE_MARGIN = 10.0    # score points (100 = the reference): see the test below


@pytest.mark.parametrize("model_dir", list(_committed_learners()) or [None],
                         ids=lambda p: "none" if p is None else "/".join(p.parts[-2:]))
def test_committed_learners_reproduce_their_benchmark_score(model_dir):
    """Each committed learner (agents/models/<task>/<algo>/, written by
    benchmarks/learners.py) scores inside its docs/benchmark.json interval at
    test_interp on the first 2 evaluation episodes (the row's ``ci_first2``: the interval of
    the mean score over those 2 episodes and the row's seeds).  Exactly on the CPU that
    produced the benchmark (``docs/benchmark.json`` meta ``cpu``); within
    CROSS_CPU_SCORE_MARGIN of that interval on another CPU."""
    if model_dir is None:
        pytest.skip("no learner models committed yet (benchmarks/learners.py writes them)")
    pytest.importorskip("stable_baselines3")
    from agents.learned import load_learner
    from vibrogym.benchmark import evaluate
    bench = json.loads((ROOT / "docs" / "benchmark.json").read_text())
    policy, rec = load_learner(model_dir)
    row = next(r for r in bench["rows"] if r["task"] == rec["env_id"] and r["difficulty"]
               == rec["difficulty"] and r["plant_split"] == "test_interp"
               and r["controller"] == rec.get("controller", rec["algo"]))
    res = evaluate(rec["env_id"], policy, difficulty=rec["difficulty"],
                   plant_split="test_interp", episodes=2, seed=0)
    j_ref, j_rand = row["reference"]
    s = 100.0 * (res.mean_return - j_rand) / (j_ref - j_rand)
    # the row's interval for the mean score of these 2 episodes (over its seeds x these
    # episodes); rows written before it had only the 5-episode IQM's interval
    lo, hi = row.get("ci_first2") or (row["ci_low"], row["ci_high"])
    tol = 1e-9 * max(1.0, abs(s))          # the same mean, summed in another order
    from vibrogym.studies.bench import machine_info
    if machine_info()["cpu"] != bench["meta"].get("cpu", machine_info()["cpu"]):
        # another CPU: torch's kernels (and libm) round differently there, and a chaotic
        # bed turns the last bit into a different trajectory, so the score is a fresh draw
        # near the benchmarked one, not the same number (on an AMD EPYC, 2026-12-18: 20 of
        # 23 models inside their interval, the others 0.003, 0.6 and 2.6 points outside)
        tol = CROSS_CPU_SCORE_MARGIN
    assert lo - tol <= s <= hi + tol, (s, lo, hi, tol)


@pytest.mark.parametrize("plan_file", sorted(p.name for p in (ROOT / "benchmarks").glob(
    "learners_plan*.yml")))
def test_every_plan_builds_its_training_jobs(plan_file):
    """Each shipped plan parses, every learner entry becomes valid training jobs (its flags
    are agents/train.py arguments, its hyperparameters the algorithm's, its options
    pass the program's checks), and its constants are actions of the task's box."""
    pytest.importorskip("stable_baselines3")
    pytest.importorskip("sb3_contrib")
    import gymnasium as gym
    import benchmarks.learners as L
    from agents.train import _check_commissioning, resolve
    plan = L.load_plan(ROOT / "benchmarks" / plan_file, quick=False)
    jobs = L.train_jobs(plan, Path("/nonexistent"))
    assert jobs
    for job in jobs:
        cfg = resolve(job)
        _check_commissioning(job)
        assert cfg["timesteps"] == job.timesteps and job.plant_split == "train"
    assert L.eval_jobs(plan, Path("/nonexistent"))      # every ``from`` entry resolves
    for task, spec in plan["tasks"].items():
        env = gym.make(f"vibrogym:{task}")
        space = env.action_space
        env.close()
        for a in spec.get("constants") or []:
            assert space.contains(np.asarray(a, np.float32)), (plan_file, task, a)
    for job in L.eval_jobs(plan, Path("/nonexistent")):    # comparisons: importable controllers
        if job.kind == "comparison":
            ctrl = job.controller()
            assert callable(ctrl.act) and callable(ctrl.reset), job.param


def test_a_from_entry_evaluates_another_entrys_models_with_its_options():
    """``from`` entries train nothing; their evaluation jobs load the source entry's
    models (its seeds) with the entry's load_learner options; a bad source or a training
    field on such an entry is a ValueError naming it."""
    import benchmarks.learners as L
    spec = {"difficulties": ["medium"], "learners": {
        "sac_residual": {"algo": "sac", "residual": "reference", "timesteps": 64,
                         "seeds": [0, 1]},
        "sac_residual_il": {"from": "sac_residual", "interlock": True}}}
    plan = {"episodes": 1, "splits": ["test_interp"],
            "tasks": {"VibroResonantDrive-v0": spec}}
    runs = Path("/nonexistent")
    assert [j.out for j in L.train_jobs(plan, runs)] == [
        str(runs / "VibroResonantDrive-v0" / "medium" / "sac_residual" / f"seed_{k}")
        for k in (0, 1)]
    jobs = [j for j in L.eval_jobs(plan, runs) if j.name.startswith("sac_residual_il")]
    assert [j.name for j in jobs] == ["sac_residual_il/seed_0", "sac_residual_il/seed_1"]
    assert all(j.options == (("interlock", True),) and "/sac_residual/seed_" in j.param
               and j.cache.endswith(f"sac_residual_il__seed_{k}.json")
               for k, j in enumerate(jobs))
    spec["learners"]["bad"] = {"from": "nope"}
    with pytest.raises(ValueError, match="learners.bad.from = 'nope' is invalid"):
        L.eval_jobs(plan, runs)
    spec["learners"]["bad"] = {"from": "sac_residual", "timesteps": 10}
    with pytest.raises(ValueError, match=r"learners.bad has \['timesteps'\]"):
        L.eval_jobs(plan, runs)


def test_the_full_plan_covers_every_task_and_algorithm():
    """Issue 16's protocol in benchmarks/learners_plan.yml: every task with a reference,
    each of the four algorithms on >= 1 seed, and >= 3 seeds of a residual learner."""
    import yaml
    from agents.task_controllers import registered
    plan = yaml.safe_load((ROOT / "benchmarks" / "learners_plan.yml").read_text())
    assert set(plan["tasks"]) == set(registered())
    for task, spec in plan["tasks"].items():
        algos = {e.get("algo", name) for name, e in spec["learners"].items()}
        assert algos >= {"ppo", "sac", "tqc", "recurrentppo"}, task
        assert any(e.get("residual") and len(e["seeds"]) >= 3
                   for e in spec["learners"].values()), task
