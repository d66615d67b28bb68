"""agents/history.py: lagged differences of observation entries, in training and evaluation."""
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from agents.history import HistoryEnv, LagDeltas, history_spec  # noqa: E402
from agents.residual import ResidualController, ResidualEnv, base_controller  # noqa: E402
from test_residual import TASK, TINY  # noqa: E402  (the residual tests' tiny entry task)
from vibrogym.control import CallablePolicy, run_episode  # noqa: E402

CHANNELS = ["conveying_velocity", "height"]


def test_lag_deltas_against_a_hand_computed_sequence():
    """Entries a, b over five calls; lags 1 and 3; the missing past is the reset value."""
    h = LagDeltas("b,a", [1, 3]).bind(["a", "x", "b"])
    seq = [np.array([a, 9.0, b]) for a, b in [(1, 10), (2, 30), (4, 60), (8, 100), (16, 150)]]
    h.reset(seq[0])
    got = np.array([h(o) for o in seq])
    # order: entries outer (b, a), lags inner (1, 3)
    want = np.array([
        [0, 0, 0, 0],                        # t=0: past = reset value
        [20, 20, 1, 1],                      # t=1: b 30-10, 30-10 (t-3 < 0); a 2-1, 2-1
        [30, 50, 2, 3],                      # t=2: b 60-30, 60-10; a 4-2, 4-1
        [40, 90, 4, 7],                      # t=3: b 100-60, 100-10; a 8-4, 8-1
        [50, 120, 8, 14],                    # t=4: b 150-100, 150-30; a 16-8, 16-2
    ], np.float32)
    assert got.dtype == np.float32 and np.array_equal(got, want)
    h.reset(seq[4])                          # a new episode forgets the old one
    assert np.array_equal(h(seq[4]), np.zeros(4, np.float32))


def test_the_training_wrapper_and_the_evaluation_controller_see_the_same_features():
    """HistoryEnv(ResidualEnv) in training and ResidualController(history=...) at
    evaluation give the learner the same observation sequence on the same seed."""
    seen = []

    def policy_fn(o):
        seen.append(np.array(o))
        return np.array([np.tanh(10 * o[-1]), 0.2], np.float32)     # uses a feature

    ctrl = ResidualController(CallablePolicy(policy_fn), base_controller(TASK, "reference"),
                              scale=0.3, history=LagDeltas(CHANNELS, [1, 2]))
    ep = run_episode(gym.make(f"vibrogym:{TASK}", **TINY), ctrl, seed=4)
    evaluation = np.array(seen)
    env = HistoryEnv(ResidualEnv(gym.make(f"vibrogym:{TASK}", **TINY),
                                 base_controller(TASK, "reference"), scale=0.3),
                     LagDeltas(CHANNELS, [1, 2]))
    obs, _ = env.reset(seed=4)
    assert env.observation_space.shape == (env.env.observation_space.shape[0] + 4,)
    training, rewards = [obs], []
    for _ in range(ep.steps):
        obs, r, *_ = env.step(policy_fn(obs))
        training.append(obs)
        rewards.append(r)
    seen.clear()
    assert np.array_equal(np.array(training[:ep.steps]), evaluation)
    assert np.array_equal(np.array(rewards), ep.rewards)
    assert np.any(evaluation[1:, -4:] != 0)          # the features moved


def test_bad_history_options_are_refused():
    with pytest.raises(ValueError, match="history_lags = '0,3' is invalid"):
        history_spec("amplitude", "0,3")
    with pytest.raises(ValueError, match="history_lags = \\[2, 2\\] is invalid"):
        history_spec(["amplitude"], [2, 2])
    with pytest.raises(ValueError, match="give both"):
        history_spec("amplitude", "")
    with pytest.raises(ValueError, match="history_channels = \\[.nope.\\] is invalid: nope not"):
        LagDeltas("nope", [1]).bind(["amplitude"])
    assert history_spec("", "") is None
    from agents.train import TrainArgs, train
    with pytest.raises(ValueError, match="history_channels = 'amplitude' is invalid without "
                                         "residual"):
        train(TrainArgs(algo="sac", env_id=TASK, timesteps=8, history_channels="amplitude",
                        history_lags="2"))


def test_a_residual_with_history_trains_saves_and_loads_with_it(tmp_path):
    pytest.importorskip("stable_baselines3")
    from agents.learned import load_learner
    from agents.train import TrainArgs, train
    from vibrogym.benchmark import evaluate
    rec = train(TrainArgs(algo="sac", env_id=TASK, timesteps=16, num_envs=2,
                          env_kwargs=dict(TINY), out=str(tmp_path / "r"), eval_episodes=1,
                          residual="reference", residual_scale=0.3,
                          history_channels=",".join(CHANNELS), history_lags="1,3",
                          hp={"learning_starts": 8, "batch_size": 8}))
    assert rec["history"] == {"channels": CHANNELS, "lags": [1, 3]}
    assert rec["settings"]["history"] == rec["history"]
    policy, _ = load_learner(tmp_path / "r")
    assert isinstance(policy, ResidualController) and policy.history.record() == rec["history"]
    res = evaluate(TASK, policy, plant_split="test_interp", episodes=1, env_kwargs=TINY)
    assert res.lengths == (6,) and np.isfinite(res.mean_return)
