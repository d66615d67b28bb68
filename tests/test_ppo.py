"""PPO baseline smoke test: a tiny training run and an evaluation, in subprocesses (seconds);
evaluation takes the env from the model's training record and fails loudly (one line on
stderr, exit status 2) on a missing or corrupt model; --json is strict JSON."""
import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
MODELS = ROOT / "agents" / "models"


def strict_json(text):
    """Parse one JSON object; NaN / Infinity are not JSON and fail."""
    def refuse(name):
        raise AssertionError(f"{name} in the --json output")
    return json.loads(text, parse_constant=refuse)


def evaluate(*flags, timeout=300):
    return subprocess.run([sys.executable, "agents/ppo.py", "evaluate", "--no-progress", *flags],
                          cwd=ROOT, capture_output=True, text=True, timeout=timeout)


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
    res = evaluate("--episodes", "1", "--json", *common)
    assert res.returncode == 0, res.stderr
    out = strict_json(res.stdout)
    assert out["episodes"] == 1 and 0.0 <= out["tracking_error"] < 5.0
    assert out["env_id"] == out["trained_env_id"] == "VibroConveyor-v0"


def test_every_ppo_argument_is_a_flag():
    sys.path.insert(0, str(ROOT))
    from agents.ppo import PPOArgs, parse_args
    args = parse_args(["train", "--num-envs", "3", "--seed", "7", "--no-progress",
                       "--env-kwargs", '{"angle_deg": 25.0}'])
    assert args == PPOArgs(command="train", num_envs=3, seed=7, progress=False,
                           env_kwargs={"angle_deg": 25.0})
    assert args.given == {"num_envs", "seed", "progress", "env_kwargs"}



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
    res = evaluate("--episodes", "1", "--out", str(model), "--json")
    assert res.returncode == 0, res.stderr
    out = strict_json(res.stdout)
    assert out["episodes"] == 1 and 0.0 <= out["tracking_error"] < 1.0
    assert out["env_id"] == "VibroConveyor-v0"
    assert out["env_kwargs"]["setpoint_schedule"] == "random"      # from train.json


def test_evaluate_runs_the_env_of_the_models_training_record():
    """The committed throughput model is evaluated on VibroConveyorThroughput-v0 (its record),
    not on the default setpoint env; env flags override single kwargs of the record; a
    throughput episode has no tracking error: null in the JSON, never NaN."""
    pytest.importorskip("stable_baselines3")
    record = json.loads((MODELS / "ppo_throughput" / "train.json").read_text())
    assert record["env_id"] == "VibroConveyorThroughput-v0"
    res = evaluate("--episodes", "1", "--out", str(MODELS / "ppo_throughput"), "--json",
                   "--n-particles", "12", "--env-kwargs", '{"max_episode_steps": 4}')
    assert res.returncode == 0, res.stderr
    out = strict_json(res.stdout)
    assert out["env_id"] == out["trained_env_id"] == "VibroConveyorThroughput-v0"
    assert out["env_kwargs"] == dict(record["env_kwargs"], n_particles=12, max_episode_steps=4)
    assert out["tracking_error"] is None and out["throughput"] >= 0.0


@pytest.mark.parametrize("damage", ["missing", "corrupt zip", "corrupt record", "no record"])
def test_a_missing_or_corrupt_model_is_one_line_and_status_2(tmp_path, damage):
    pytest.importorskip("stable_baselines3")
    out = tmp_path / "model"
    if damage != "missing":
        out.mkdir()
        src = MODELS / "ppo_setpoint"
        zip_bytes = b"not a zip" if damage == "corrupt zip" else (src / "model.zip").read_bytes()
        (out / "model.zip").write_bytes(zip_bytes)
        if damage != "no record":
            record = "{broken" if damage == "corrupt record" else (src / "train.json").read_text()
            (out / "train.json").write_text(record)
    res = evaluate("--episodes", "1", "--out", str(out), "--json", timeout=120)
    assert res.returncode == 2, (res.returncode, res.stderr[-2000:])
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in res.stderr, res.stderr
    assert lines[0].startswith("ppo.py evaluate: error:") and str(out) in lines[0]
    assert res.stdout == ""
