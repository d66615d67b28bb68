"""Generic checks over every registered env id (vibrogym.env.registration.ENV_IDS), so a new
task is covered as soon as it is registered: both env checkers in both observation modes,
a vector-env check, determinism, vector env == single env step for step, the mass balance,
the evaluation API on a random and a constant policy, human rendering without a display,
the controller registry, and the gates report's --quick run.

Each id runs in its tiny version (``agents.task_controllers.smoke_kwargs``: few particles,
soft contacts, five steps)."""
import itertools
import json
import os
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import vibrogym  # noqa: F401  (registers the ids)
from agents import task_controllers as TC
from conftest import checker_warnings
from vibrogym.benchmark import METRICS, constant_policy, evaluate, random_policy
from vibrogym.control import Controller
from vibrogym.env.registration import ENV_IDS, REWARD_THRESHOLDS

ROOT = Path(__file__).resolve().parents[1]
IDS = sorted(ENV_IDS)
COUNTING_RETURNS = {"VibroDosing-v1"}      # integer returns (events counted)
MODES = ("privileged", "sensors")


def make(env_id, **kw):
    return gym.make(env_id, **{**TC.smoke_kwargs(env_id), **kw})


def make_vec(env_id, n, **kw):
    kwargs = {**TC.smoke_kwargs(env_id), **kw}
    return gym.make_vec(env_id, num_envs=n, **kwargs)


def actions(n, seed=0, shape=(2,)):
    return np.random.default_rng(seed).uniform(-1, 1, size=(n,) + shape).astype(np.float32)


def rollout(env, seed, acts):
    obs, _ = env.reset(seed=seed)
    out = [obs]
    for a in acts:
        obs, r, term, trunc, info = env.step(a)
        out.append((obs, r, term, trunc))
        if term or trunc:
            break
    return out


# -------------------------------------------------------------------- checkers
@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("env_id", IDS)
def test_env_checkers_pass_in_both_observation_modes(env_id, mode):
    env = make(env_id, obs_mode=mode, render_mode="rgb_array")
    assert env.unwrapped.cfg.obs_mode == mode
    assert checker_warnings(env) == []
    assert set(env.metadata["render_modes"]) == {"human", "rgb_array"}


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("env_id", IDS)
def test_vector_env_spaces_shapes_and_autoreset(env_id, mode):
    """What gymnasium's vector API promises, checked on the native vector env: batched
    spaces, observations inside them, per-sub-env arrays, autoreset after the time limit."""
    n = 2
    venv = make_vec(env_id, n, obs_mode=mode, render_mode="rgb_array")
    single = venv.single_observation_space
    assert venv.observation_space == gym.vector.utils.batch_space(single, n)
    assert venv.action_space == gym.vector.utils.batch_space(venv.single_action_space, n)
    assert venv.metadata["render_modes"] == ["human", "rgb_array"]
    obs, infos = venv.reset(seed=3)
    assert obs.shape == (n,) + single.shape and obs.dtype == single.dtype
    assert venv.observation_space.contains(obs)
    assert isinstance(infos, dict)
    horizon = venv.unwrapped.max_episode_steps
    truncated_seen = np.zeros(n, dtype=bool)
    for a in actions(horizon + 1, seed=1, shape=(n, 2)):
        obs, rew, term, trunc, infos = venv.step(a)
        assert venv.observation_space.contains(obs)
        assert rew.shape == (n,) and rew.dtype == np.float64 and np.all(np.isfinite(rew))
        assert term.dtype == bool and trunc.dtype == bool
        assert "_time" in infos and infos["time"].shape == (n,)
        truncated_seen |= trunc
    assert truncated_seen.all()
    frames = venv.render()
    assert len(frames) == n and frames[0].ndim == 3 and frames[0].dtype == np.uint8
    venv.close()


# --------------------------------------------------------------- determinism
@pytest.mark.parametrize("env_id", IDS)
def test_same_seed_and_actions_give_the_same_trajectory(env_id):
    acts = actions(4, seed=2)
    a, b = (rollout(make(env_id), 7, acts) for _ in range(2))
    assert np.array_equal(a[0], b[0])
    for x, y in zip(a[1:], b[1:]):
        assert np.array_equal(x[0], y[0]) and x[1:] == y[1:]


@pytest.mark.parametrize("env_id", IDS)
def test_vector_env_equals_single_env_step_for_step(env_id):
    """Sub-env i with seed s + i is the single env with that seed, across an autoreset."""
    n, seed = 2, 5
    venv = make_vec(env_id, n)
    singles = [make(env_id) for _ in range(n)]
    obs, _ = venv.reset(seed=seed)
    for i, env in enumerate(singles):
        assert np.array_equal(obs[i], env.reset(seed=seed + i)[0])
    pending = [False] * n
    horizon = venv.unwrapped.max_episode_steps
    for a in actions(horizon + 2, seed=4, shape=(n, 2)):
        obs, rew, term, trunc, _ = venv.step(a)
        for i, env in enumerate(singles):
            if pending[i]:
                o, _ = env.reset()
                pending[i] = False
            else:
                o, r, te, tr, _ = env.step(a[i])
                assert (rew[i], term[i], trunc[i]) == (r, te, tr)
                pending[i] = te or tr
            assert np.array_equal(obs[i], o)
    venv.close()


@pytest.mark.parametrize("env_id", IDS)
def test_mass_balance_closes_every_step(env_id):
    """Every particle in exactly one part; the trough's count is the DEM's active particles;
    the total changes only by the documented refills."""
    env = make(env_id)
    _obs, info = env.reset(seed=1)
    total = info["mass_balance_counts"]["total"]
    for a in actions(5, seed=3):
        _obs, _r, term, trunc, info = env.step(a)
        c = info["mass_balance_counts"]
        assert sum(c[p] for p in ("hopper", "trough", "falling", "scale", "removed")) == c["total"]
        assert c["trough"] == info["n_active"]
        # the documented refills: feed-rate / dosing top-ups ("refilled"), surge's dumps
        assert c["total"] - total == info.get("refilled", 0) + info.get("dumped", 0)
        total = c["total"]
        mass = info["mass_balance"]
        assert mass["total"] == pytest.approx(c["total"] * env.unwrapped.sim.scene.particle_mass)
        if term or trunc:
            break


# ------------------------------------------------------------------ evaluation
@pytest.mark.parametrize("env_id", IDS)
def test_evaluate_random_and_constant_policies(env_id):
    kw = TC.smoke_kwargs(env_id)
    horizon = kw["max_episode_steps"]
    ref = (-1.0, -3.0)
    rand = evaluate(env_id, random_policy(seed=0), episodes=2, env_kwargs=kw, reference=ref)
    again = evaluate(env_id, random_policy(seed=0), episodes=2, env_kwargs=kw, reference=ref)
    assert rand.returns == again.returns
    # each episode has its own seed: different returns, or, where the return counts events
    # (VibroDosing-v1: good fills less short ones, a tie likely in a 5-step episode),
    # different actions
    counts = env_id in COUNTING_RETURNS
    assert len(set(rand.returns)) == 2 or (counts and len(set(rand.episode_action_tv)) == 2)
    assert rand.seeds == (10_000, 10_001) and all(n <= horizon for n in rand.lengths)
    assert rand.score == pytest.approx(100 * (rand.mean_return + 3.0) / 2.0)
    if env_id in METRICS:
        assert set(rand.metrics) == set(rand.episode_metrics[0])
        # a metric undefined on a 5-step episode (e.g. feed rate's repeatability: no held
        # setpoint) is NaN, never infinite; at least one is defined
        assert not any(np.isinf(v) for v in rand.metrics.values())
        assert any(np.isfinite(v) for v in rand.metrics.values())
    action = (TC.constants(env_id) if env_id in TC.CONTROLLERS else [[0.0, 0.0]])[0]
    const = evaluate(env_id, constant_policy(action), episodes=1, env_kwargs=kw)
    assert const.score is None and np.isfinite(const.mean_return)
    assert const.returns[0] != rand.returns[0] or \
        (counts and const.episode_action_tv[0] != rand.episode_action_tv[0])


def test_evaluation_in_batches_equals_one_evaluation():
    """evaluate(start=k) runs episode k of the same sequence (tasks_report's batches)."""
    env_id = "VibroConveyor-v0"
    kw = TC.smoke_kwargs(env_id)
    whole = evaluate(env_id, random_policy(seed=0), episodes=2, env_kwargs=kw)
    parts = [evaluate(env_id, random_policy(seed=0), episodes=1, start=k, env_kwargs=kw)
             for k in (0, 1)]
    assert whole.seeds == parts[0].seeds + parts[1].seeds
    assert whole.returns == parts[0].returns + parts[1].returns
    with pytest.raises(ValueError, match="episodes"):
        evaluate(env_id, random_policy(seed=0), episodes=2, start=999)


# ------------------------------------------------------------ registry, spec
def test_registry_entries_and_reward_thresholds():
    for env_id in IDS:
        assert env_id in REWARD_THRESHOLDS, f"{env_id}: add it to REWARD_THRESHOLDS"
        assert gym.spec(env_id).reward_threshold == REWARD_THRESHOLDS[env_id]
    for env_id in TC.registered():
        assert env_id in ENV_IDS
        ctrl = TC.make_controller(env_id, "reference", None, "test_interp")
        assert isinstance(ctrl, Controller)
        space = make(env_id).action_space
        for a in TC.constants(env_id):
            assert space.contains(np.asarray(a, dtype=np.float32)), (env_id, a)
    with pytest.raises(NotImplementedError, match="oracle"):
        TC.make_controller("VibroConveyor-v0", "oracle")
    with pytest.raises(ValueError, match="role"):
        TC.make_controller("VibroConveyor-v0", "expert")
    with pytest.raises(ValueError, match="env_id"):
        TC.constants("VibroNothing-v0")


def test_reference_controllers_run_an_episode_on_their_task():
    for env_id in TC.registered():
        ctrl = TC.make_controller(env_id, "reference")
        res = evaluate(env_id, ctrl, episodes=1, env_kwargs=TC.smoke_kwargs(env_id))
        assert np.isfinite(res.mean_return)


# ------------------------------------------------------------------ rendering
def test_human_render_mode_is_headless_safe():
    """render_mode="human" under MPLBACKEND=Agg without a display: no error, no warning,
    a figure is drawn (single env) and the vector env tiles its sub-envs' frames."""
    code = (
        "import warnings; warnings.simplefilter('error')\n"
        "import gymnasium as gym, numpy as np, vibrogym\n"
        "kw = dict(n_particles=8, stiffness_scale=100.0, control_interval=0.02)\n"
        "env = gym.make('VibroConveyor-v0', render_mode='human', **kw)\n"
        "env.reset(seed=0); env.step(env.action_space.sample())\n"
        "v = env.unwrapped.viewer\n"
        "assert env.render() is None and v.fig is not None and not v.interactive\n"
        "img = np.asarray(v.fig.canvas.buffer_rgba())[..., :3]\n"
        "assert img.shape == (320, 640, 3) and img.std() > 10\n"
        "env.close(); assert v.fig is None\n"
        "venv = gym.make_vec('VibroConveyor-v0', num_envs=2, render_mode='human', **kw)\n"
        "venv.reset(seed=0); venv.step(venv.action_space.sample())\n"
        "assert venv.unwrapped.viewer.image.get_array().shape == (320, 1282, 3)\n"
        "venv.close(); print('ok')\n")
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    env.update(MPLBACKEND="Agg", PYTHONPATH=str(ROOT) + os.pathsep + env.get("PYTHONPATH", ""))
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True,
                         text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-3000:]
    assert out.stdout.strip() == "ok"


# ---------------------------------------------------------------- the report
def test_tasks_report_quick_is_resumable_and_matches_evaluate(tmp_path):
    env_id = "VibroConveyor-v0"
    data, js, md = tmp_path / "d.jsonl", tmp_path / "g.json", tmp_path / "t.md"
    md.write_text("# Tasks\n\nprose stays\n")
    cmd = [sys.executable, "benchmarks/tasks_report.py", "--quick", "--tasks", env_id,
           "--no-progress", "--data", str(data), "--json", str(js), "--markdown", str(md)]
    res = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr[-3000:]
    lines = data.read_text().splitlines()
    summary = json.loads(js.read_text())["tasks"][0]
    assert summary["env_id"] == env_id and summary["episodes"] == 2
    assert set(summary["gates"]) == {"best_constant_score_le_50", "reference_spec_at_easy",
                                     "oracle_score_ge_120", "reference_spread_lt_10pct"}
    assert summary["scores"]["reference"] == pytest.approx(100.0)
    assert summary["gates"]["oracle_score_ge_120"]["passed"] is None     # none registered
    direct = evaluate(env_id, random_policy(seed=0), plant_split="test_interp", episodes=2,
                      env_kwargs=TC.smoke_kwargs(env_id))
    assert summary["J"]["random"] == pytest.approx(direct.mean_return, rel=1e-12)
    text = md.read_text()
    assert "prose stays" in text and "<!-- tasks-gates:begin -->" in text and env_id in text
    again = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert again.returncode == 0, again.stderr[-3000:]
    assert data.read_text().splitlines() == lines           # nothing re-evaluated
    assert json.loads(js.read_text())["tasks"][0]["J"] == summary["J"]


def test_tasks_report_shards_share_one_plan(tmp_path):
    """Two --shard runs and a finishing run store the same batches as one run: each batch
    once, with the same returns."""
    env_id = "VibroConveyor-v0"
    base = [sys.executable, "benchmarks/tasks_report.py", "--quick", "--tasks", env_id,
            "--no-progress"]
    one, split = tmp_path / "one.jsonl", tmp_path / "split.jsonl"
    res = subprocess.run(base + ["--data", str(one)], cwd=ROOT, capture_output=True,
                         text=True, timeout=600)
    assert res.returncode == 0, res.stderr[-3000:]
    procs = [subprocess.Popen(base + ["--data", str(split), "--shard", f"{k}/2"], cwd=ROOT,
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
             for k in (0, 1)]
    for proc in procs:
        _out, err = proc.communicate(timeout=600)
        assert proc.returncode == 0, err[-3000:]
    shard_lines = split.read_text().splitlines()
    res = subprocess.run(base + ["--data", str(split), "--json", str(tmp_path / "g.json")],
                         cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr[-3000:]

    def batches(path):
        recs = [json.loads(line) for line in path.read_text().splitlines()]
        keys = [json.dumps(r["key"], sort_keys=True) for r in recs]
        assert len(keys) == len(set(keys))                     # no batch twice
        return {k: r["returns"] for k, r in zip(keys, recs)}

    assert batches(split) == batches(one)
    assert 0 < len(shard_lines) <= len(batches(one))          # the shards did the work
    with pytest.raises(subprocess.CalledProcessError):
        subprocess.run(base + ["--data", str(split), "--shard", "2/2"], cwd=ROOT,
                       capture_output=True, text=True, timeout=600, check=True)


def test_task_gif_quick_writes_a_small_looping_gif(tmp_path):
    from PIL import Image
    env_id = "VibroConveyor-v0"
    res = subprocess.run([sys.executable, "benchmarks/task_gifs.py", "--task", env_id, "--quick",
                          "--out", str(tmp_path)], cwd=ROOT, capture_output=True, text=True,
                         timeout=600)
    assert res.returncode == 0, res.stderr[-3000:]
    path = tmp_path / f"tasks_{env_id}.gif"
    im = Image.open(path)
    assert im.format == "GIF" and im.n_frames == 3 and im.info["loop"] == 0
    assert im.size == (320, 160 + 16) and path.stat().st_size < 1_000_000


def test_gate_window_matches_the_gates_over_random_baselines():
    """gate_window's interval of J_ref - J_random is where gates 1, 3, 4 hold (brute force)."""
    import importlib.util
    spec = importlib.util.spec_from_file_location("tasks_report", ROOT / "benchmarks" /
                                                  "tasks_report.py")
    tr = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(tr)
    # the resonant drive's gate numbers of 2026-12-17: window (321.8, 342.05]
    w = tr.gate_window(-141.13, -72.72, -362.20, 32.18)
    assert w["low"] == pytest.approx(321.8) and w["high"] == pytest.approx(342.05)
    assert w["high_gate1"] == pytest.approx(442.14) and w["feasible"]
    # dosing's: empty
    assert not tr.gate_window(-14.98, -10.33, -33.45, 7.08)["feasible"]
    assert tr.gate_window(-1.0, None, -2.0, 0.1) is None
    cases = ((-141.13, -72.72, -362.20, 32.18), (-69.38, -60.60, -214.11, 9.12),
             (-10.0, -1.0, -80.0, 2.0))
    # gate 4 as the seed spread of an n-episode J_ref: sd / sqrt(n) < 10 % of D
    for (j_ref, j_or, j_c, sd), n in itertools.product(cases, (1, 50)):
        w = tr.gate_window(j_ref, j_or, j_c, sd, n)
        assert w["low_per_episode"] == pytest.approx(10.0 * sd)
        for j_rand in np.linspace(j_ref - 2000.0, j_ref - 1e-3, 20001):
            d = j_ref - j_rand
            s_c, s_o = (100.0 * (j - j_rand) / d for j in (j_c, j_or))
            all_pass = s_c <= 50 and s_o >= 120 and sd / np.sqrt(n) < 0.1 * d
            inside = w["low"] < d <= w["high"]
            assert all_pass == inside or abs(d - w["low"]) < 1e-6 or abs(d - w["high"]) < 1e-6
