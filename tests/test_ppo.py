"""PPO baseline smoke test: a tiny training run and an evaluation, in subprocesses (seconds)."""
import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def test_ppo_train_and_evaluate_smoke(tmp_path):
    pytest.importorskip("stable_baselines3")
    pytest.importorskip("yaml")
    common = ["--n-particles", "8", "--out", str(tmp_path / "ppo"), "--no-progress"]
    res = subprocess.run([sys.executable, "agents/ppo.py", "train", "--total-timesteps", "256",
                          "--num-envs", "2", *common], cwd=ROOT, capture_output=True, text=True,
                         timeout=300)
    assert res.returncode == 0, res.stderr
    assert (tmp_path / "ppo" / "model.zip").exists()
    assert (tmp_path / "ppo" / "vecnormalize.pkl").exists()
    res = subprocess.run([sys.executable, "agents/ppo.py", "evaluate", "--episodes", "1",
                          *common], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    out = json.loads(res.stdout[res.stdout.index("{"):])
    assert out["episodes"] == 1 and out["tracking_error"] == out["tracking_error"]   # finite


def test_every_ppo_argument_is_a_flag():
    sys.path.insert(0, str(ROOT))
    from agents.ppo import PPOArgs, parse_args
    args = parse_args(["train", "--num-envs", "3", "--seed", "7", "--no-progress",
                       "--env-kwargs", '{"angle_deg": 25.0}'])
    assert args == PPOArgs(command="train", num_envs=3, seed=7, progress=False,
                           env_kwargs={"angle_deg": 25.0})



def test_ppo_trains_one_job_per_seed_on_the_dask_engine(tmp_path):
    """Scale-out: --seeds 0,1 runs two training jobs on a 2-worker local Dask cluster."""
    pytest.importorskip("stable_baselines3")
    pytest.importorskip("distributed")
    res = subprocess.run([sys.executable, "agents/ppo.py", "train", "--total-timesteps", "128",
                          "--num-envs", "2", "--n-particles", "6", "--seeds", "0,1",
                          "--workers", "2", "--out", str(tmp_path / "runs"), "--no-progress"],
                         cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr[-3000:]
    for k in (0, 1):
        job = json.loads((tmp_path / "runs" / f"seed_{k}" / "train.json").read_text())
        assert job["seed"] == k and job["total_timesteps"] == 128
        assert (tmp_path / "runs" / f"seed_{k}" / "model.zip").exists()


def test_committed_model_loads_and_runs_one_episode():
    """The committed PPO model (agents/models/ppo_setpoint) with its VecNormalize statistics
    drives one full episode of the default env from a clean clone."""
    pytest.importorskip("stable_baselines3")
    model = ROOT / "agents" / "models" / "ppo_setpoint"
    assert (model / "model.zip").exists() and (model / "vecnormalize.pkl").exists()
    res = subprocess.run([sys.executable, "agents/ppo.py", "evaluate", "--episodes", "1",
                          "--out", str(model), "--no-progress"], cwd=ROOT, capture_output=True,
                         text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    out = json.loads(res.stdout[res.stdout.index("{"):])
    assert out["episodes"] == 1 and 0.0 <= out["tracking_error"] < 1.0
