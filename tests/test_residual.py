"""agents/residual.py: a residual learner on top of the reference, in training and evaluation."""
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from agents.residual import ResidualController, ResidualEnv, base_controller  # noqa: E402
from vibrogym.control import CallablePolicy, run_episode  # noqa: E402

TINY = {"n_particles": 8, "stiffness_scale": 100.0, "control_interval": 0.02,
        "max_episode_steps": 6}
TASK = "VibroConveyor-v0"


def _env():
    return gym.make(f"vibrogym:{TASK}", **TINY)


def test_a_zero_residual_is_the_reference_step_for_step():
    """With a_res = 0 the residual env applies the reference's own actions: the same
    rewards as the reference alone on the same seed, and the observation ends with them."""
    ref = run_episode(_env(), base_controller(TASK, "reference"), seed=3)
    env = ResidualEnv(_env(), base_controller(TASK, "reference"), scale=0.3)
    obs, _ = env.reset(seed=3)
    assert env.observation_space.shape == (env.env.observation_space.shape[0] + 2,)
    assert env.observation_space.contains(obs)
    rewards, applied = [], []
    for k in range(ref.steps):
        assert np.allclose(obs[-2:], ref.actions[k], atol=1e-7)     # a_ref is observed
        obs, r, term, trunc, info = env.step(np.zeros(2, np.float32))
        rewards.append(r)
        applied.append(info["applied_action"])
    assert np.array_equal(np.array(rewards), ref.rewards)
    assert np.allclose(np.array(applied), ref.actions, atol=1e-7)


def test_the_residual_is_scaled_and_clipped_to_the_action_box():
    env = ResidualEnv(_env(), base_controller(TASK, "reference"), scale=0.5)
    env.reset(seed=0)
    base = env.base_action.copy()
    _, _, _, _, info = env.step(np.array([1.0, -1.0], np.float32))
    assert np.allclose(info["applied_action"], np.clip(base + [0.5, -0.5], -1, 1), atol=1e-7)


def test_the_evaluation_controller_composes_like_the_training_env():
    """ResidualController(policy, reference) drives the plain env exactly as ResidualEnv
    with the same policy does (same base action sequence, same applied actions)."""
    def policy_fn(o):
        return np.array([np.tanh(o[-2]), -0.5], np.float32)      # depends on a_ref
    ctrl = ResidualController(CallablePolicy(policy_fn), base_controller(TASK, "reference"),
                              scale=0.2)
    ep = run_episode(_env(), ctrl, seed=5)
    env = ResidualEnv(_env(), base_controller(TASK, "reference"), scale=0.2)
    obs, _ = env.reset(seed=5)
    rewards = []
    for _ in range(ep.steps):
        obs, r, *_ = env.step(policy_fn(obs))
        rewards.append(r)
    assert np.array_equal(np.array(rewards), ep.rewards)


def test_bad_bases_and_scales_are_refused():
    with pytest.raises(ValueError, match="residual = 'oracle'"):
        base_controller(TASK, "oracle")
    with pytest.raises(ValueError, match="residual_scale = 0"):
        ResidualEnv(_env(), base_controller(TASK, "reference"), scale=0)


def test_residual_sac_trains_saves_and_loads_as_the_composed_controller(tmp_path):
    pytest.importorskip("stable_baselines3")
    from agents.learned import load_learner
    from agents.train import TrainArgs, train
    from vibrogym.benchmark import evaluate
    rec = train(TrainArgs(algo="sac", env_id=TASK, timesteps=24, num_envs=2,
                          env_kwargs=dict(TINY), out=str(tmp_path / "r"), eval_episodes=1,
                          residual="reference", residual_scale=0.3,
                          hp={"learning_starts": 8, "batch_size": 8}))
    assert rec["residual"] == "reference" and rec["residual_scale"] == 0.3
    policy, record = load_learner(tmp_path / "r" / "best")
    assert isinstance(policy, ResidualController) and record["residual"] == "reference"
    res = evaluate(TASK, policy, plant_split="test_interp", episodes=1, env_kwargs=TINY)
    assert res.lengths == (6,) and np.isfinite(res.mean_return)


@pytest.mark.parametrize("task", ["VibroFeedRate-v0", "VibroDosing-v0", "VibroResonantDrive-v0",
                                  "VibroSurge-v0"])
def test_a_zero_residual_is_the_reference_on_every_task(task):
    """Every issue-15 task's reference is a base a residual can sit on: with a_res = 0 the
    residual env reproduces the reference's rewards step for step (its tiny version,
    ``agents.task_controllers.smoke_kwargs``, at medium on the train split), also where the
    reference keeps state across the episode (the doser's in-flight learning, the surge
    controller's level filter) and reads ``info``."""
    from agents.task_controllers import smoke_kwargs
    kw = dict(smoke_kwargs(task), difficulty="medium", plant_split="train")
    ref = run_episode(gym.make(f"vibrogym:{task}", **kw),
                      base_controller(task, "reference", "medium", "train"), seed=2)
    env = ResidualEnv(gym.make(f"vibrogym:{task}", **kw),
                      base_controller(task, "reference", "medium", "train"), scale=0.25)
    obs, _ = env.reset(seed=2)
    n = env.action_space.shape[0]
    rewards = []
    for k in range(ref.steps):
        assert np.allclose(obs[-n:], ref.actions[k], atol=1e-7)
        obs, r, term, trunc, _ = env.step(np.zeros(n, np.float32))
        rewards.append(r)
    assert term or trunc
    assert np.array_equal(np.array(rewards), ref.rewards)


def test_zero_init_and_critic_burn_in_start_the_learner_at_the_reference(tmp_path):
    """``zero_init``: the untrained residual is exactly 0, so the curve's point at 0 env
    steps is the reference's own validation return; ``critic_burn_in``: while it lasts the
    actor (and the entropy coefficient) do not move, the critic does."""
    pytest.importorskip("stable_baselines3")
    import torch
    from agents.learned import algo_class
    from agents.train import VALIDATION_SEED, TrainArgs, train
    from vibrogym.benchmark import evaluate
    args = TrainArgs(algo="sac", env_id=TASK, timesteps=32, num_envs=2, env_kwargs=dict(TINY),
                     out=str(tmp_path / "r"), eval_episodes=1, eval_every=1000,
                     residual="reference", residual_scale=0.3, zero_init=True,
                     critic_burn_in=1000, checkpoint_every=32,
                     hp={"learning_starts": 8, "batch_size": 8, "use_sde_at_warmup": True})
    rec = train(args)
    assert rec["zero_init"] and rec["critic_burn_in"] == 1000
    assert rec["settings"]["zero_init"] is True and rec["settings"]["critic_burn_in"] == 1000
    ref = evaluate(TASK, base_controller(TASK, "reference", None, "train"),
                   plant_split="train", episodes=1, seed=VALIDATION_SEED, env_kwargs=TINY)
    first = rec["learning_curve"][0]
    assert first["env_steps"] == 0 and first["mean_return"] == ref.mean_return
    model = algo_class("sac").load(tmp_path / "r" / "model.zip", device="cpu")
    mu = model.actor.mu[0] if isinstance(model.actor.mu, torch.nn.Sequential) else model.actor.mu
    assert torch.count_nonzero(mu.weight) == 0 and torch.count_nonzero(mu.bias) == 0
    # "auto" starts at log 1 = 0; the callback puts it back every env step, so at most the
    # last training call's few Adam steps (lr 7.3e-4 each) remain
    assert abs(float(model.log_ent_coef.detach())) < 0.01
    # the critics did learn: they differ from the target critics' start copies
    q = model.critic.state_dict()
    q_target = model.critic_target.state_dict()
    assert any(not torch.equal(q[k], q_target[k]) for k in q)


@pytest.mark.parametrize("algo", ["ppo", "recurrentppo"])
def test_zero_init_starts_an_on_policy_residual_at_the_reference(algo, tmp_path):
    """``zero_init`` for PPO and RecurrentPPO zeroes the action mean's layer: the
    deterministic untrained residual (feed-forward or LSTM) is exactly the reference, so
    the curve's 0-step point is the reference's validation return (SB3's own start, gain
    0.01, would move the drive and the return)."""
    pytest.importorskip("sb3_contrib")
    from agents.train import VALIDATION_SEED, TrainArgs, train
    from vibrogym.benchmark import evaluate
    args = TrainArgs(algo=algo, env_id=TASK, timesteps=16, num_envs=2, env_kwargs=dict(TINY),
                     out=str(tmp_path / algo), eval_episodes=1, eval_every=1000,
                     residual="reference", residual_scale=0.3, zero_init=True,
                     hp={"n_steps": 8, "batch_size": 8, "n_epochs": 1,
                         "policy_kwargs": {"log_std_init": -2.0}})
    rec = train(args)
    assert rec["settings"]["zero_init"] is True
    ref = evaluate(TASK, base_controller(TASK, "reference", None, "train"),
                   plant_split="train", episodes=1, seed=VALIDATION_SEED, env_kwargs=TINY)
    first = rec["learning_curve"][0]
    assert first["env_steps"] == 0 and first["mean_return"] == ref.mean_return


RESONANT_TINY = {"n_particles": 8, "stiffness_scale": 100.0, "control_interval": 0.05,
                 "max_episode_steps": 40, "difficulty": "medium", "plant_split": "train"}


@pytest.mark.parametrize("interlock", [True, False])
def test_the_interlock_keeps_a_full_push_residual_from_striking(interlock):
    """A residual of full authority that always pushes the duty to 1 strikes the resonant
    tray within a few intervals; with the reference's interlock after it the applied duty
    never exceeds the cascade's while the stroke is above its ceiling and rises by at most
    du_max per interval, and the tray does not strike in 40 intervals (2 s)."""
    from agents.open_loop import env_config
    task = "VibroResonantDrive-v0"
    base = base_controller(task, "reference", "medium", "train")
    env = ResidualEnv(gym.make(f"vibrogym:{task}", **RESONANT_TINY), base, scale=2.0,
                      interlock=interlock)
    env.reset(seed=0)
    a_max = env_config(env).task_options.a_max
    prev, locked, struck = 0.0, 0, False
    for k in range(40):
        near, base_duty = base.near_stroke, 0.5 * (env.base_action[0] + 1.0)
        _, _, term, trunc, info = env.step(np.array([1.0, 0.0], np.float32))
        duty = 0.5 * (info["applied_action"][0] + 1.0)
        locked += info["interlocked"]
        if interlock:
            assert duty <= prev + base.du_max + 1e-12
            assert not near or duty <= base_duty + 1e-6    # the base acts in float32
        else:
            assert duty == 1.0 and not info["interlocked"]
        prev = duty
        if term:
            struck = True
            break
        assert not trunc or k == 39
    if interlock:
        assert not struck and locked > 0 and info["amplitude"] < a_max
    else:
        assert struck                      # the test's push does strike without it


def test_the_interlock_is_checked():
    from agents.train import TrainArgs, train
    with pytest.raises(ValueError, match="interlock = True is invalid for the base"):
        ResidualEnv(_env(), base_controller(TASK, "reference"), scale=0.3, interlock=True)
    with pytest.raises(ValueError, match="interlock = 1 is invalid"):
        ResidualEnv(_env(), base_controller(TASK, "reference"), scale=0.3, interlock=1)
    with pytest.raises(ValueError, match="interlock = True is invalid without residual"):
        train(TrainArgs(algo="sac", env_id=TASK, timesteps=8, interlock=True))


def test_commissioning_options_are_checked():
    from agents.train import TrainArgs, train
    with pytest.raises(ValueError, match="critic_burn_in is invalid for algo = 'ppo'"):
        train(TrainArgs(algo="ppo", env_id=TASK, timesteps=8, critic_burn_in=100))
    with pytest.raises(ValueError, match="critic_burn_in = -1"):
        train(TrainArgs(algo="sac", env_id=TASK, timesteps=8, critic_burn_in=-1))
