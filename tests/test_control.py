"""The one controller protocol and episode loop (vibrogym.control) on a toy env (no DEM).

The toy env's reward is the action, its observation counts the steps and it truncates after
``horizon`` steps, so every number of an episode record is known exactly.
"""
import json
import pickle

import gymnasium as gym
import numpy as np
import pytest

from vibrogym.control import (CallablePolicy, Controller, SB3Policy, as_controller, json_text,
                              run_episode)


class Toy(gym.Env):
    observation_space = gym.spaces.Box(-100.0, 100.0, (2,), np.float64)
    action_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float64)

    def __init__(self, horizon=5):
        self.horizon = horizon

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.k = 0
        self.offset = float((options or {}).get("offset", 0.0))
        return np.array([0.0, self.offset]), {"k": 0, "seed": seed}

    def step(self, action):
        self.k += 1
        obs = np.array([float(self.k), self.offset])
        return obs, float(action[0]), False, self.k >= self.horizon, {"k": self.k,
                                                                      "twice": 2 * self.k}


class Recorder:
    """A Controller that remembers what it was given."""

    def reset(self, obs, info, env):
        self.reset_args = (obs.copy(), dict(info), env)
        self.seen = []

    def act(self, obs, info):
        self.seen.append((obs.copy(), dict(info)))
        return np.array([0.5])


def test_run_episode_records_return_steps_actions_and_info():
    env = Toy()
    ctrl = Recorder()
    ep = run_episode(env, ctrl, seed=3, options={"offset": 7.0}, record=("twice",))
    assert ep.steps == len(ep) == 5 and ep.truncated and not ep.terminated
    assert ep.episode_return == pytest.approx(2.5)
    np.testing.assert_array_equal(ep.rewards, [0.5] * 5)
    assert ep.actions.shape == (5, 1) and ep.observations.shape == (6, 2)
    np.testing.assert_array_equal(ep.info["twice"], [2, 4, 6, 8, 10])
    assert ep.reset_info == {"k": 0, "seed": 3} and ep.seed == 3 and ep.options == {"offset": 7.0}
    # reset(obs, info, env) gets the reset's obs, info and the env; act the latest ones
    obs0, info0, env0 = ctrl.reset_args
    assert env0 is env and info0 == {"k": 0, "seed": 3}
    np.testing.assert_array_equal(obs0, [0.0, 7.0])
    assert [info["k"] for _o, info in ctrl.seen] == [0, 1, 2, 3, 4]
    assert [o[0] for o, _i in ctrl.seen] == [0.0, 1.0, 2.0, 3.0, 4.0]


def test_max_steps_all_keys_and_loud_failures():
    env = Toy(horizon=50)
    ep = run_episode(env, lambda obs: np.array([obs[0] / 10]), max_steps=3, record="all")
    assert ep.steps == 3 and not ep.truncated and not ep.terminated
    assert set(ep.info) == {"k", "twice"}
    np.testing.assert_allclose(ep.rewards, [0.0, 0.1, 0.2])
    with pytest.raises(KeyError, match="'missing'.*'twice'"):
        run_episode(env, lambda obs: np.array([0.0]), max_steps=2, record=("missing",))
    with pytest.raises(ValueError, match="shape"):
        run_episode(env, lambda obs: np.zeros(3), max_steps=1)
    with pytest.raises(ValueError, match="record"):
        run_episode(env, lambda obs: np.zeros(1), max_steps=1, record="twice")   # not a list
    with pytest.raises(ValueError, match="max_steps"):
        run_episode(env, lambda obs: np.zeros(1), max_steps=0)
    venv = gym.vector.SyncVectorEnv([Toy, Toy])
    with pytest.raises(ValueError, match="single Gymnasium env"):
        run_episode(venv, lambda obs: np.zeros(1))


class FakeModel:
    """An SB3-like model: predict(obs, deterministic) -> (action, state)."""
    observation_space = Toy.observation_space
    action_space = Toy.action_space

    def __init__(self):
        self.calls = []

    def predict(self, obs, deterministic=False):
        self.calls.append((np.array(obs), deterministic))
        return np.array([np.tanh(obs[0])]), None


class FakeNormalize:
    def __init__(self, mean):
        self.mean = mean
        self.training = True

    def normalize_obs(self, obs):
        return obs - self.mean


def test_as_controller_adapts_callables_sb3_models_and_controllers(tmp_path):
    rec = Recorder()
    assert as_controller(rec) is rec and isinstance(rec, Controller)
    assert isinstance(as_controller(lambda obs: obs), CallablePolicy)
    model = FakeModel()
    pol = as_controller(model, normalize=FakeNormalize(np.array([1.0, 0.0])))
    assert isinstance(pol, SB3Policy) and pol.normalize.training is False
    ep = run_episode(Toy(horizon=2), pol)
    np.testing.assert_array_equal(model.calls[0][0], [-1.0, 0.0])      # normalised obs
    assert all(det is True for _o, det in model.calls)                 # deterministic
    assert ep.rewards[0] == pytest.approx(np.tanh(-1.0))
    path = tmp_path / "vecnormalize.pkl"                               # statistics from a pickle
    path.write_bytes(pickle.dumps(FakeNormalize(np.array([2.0, 0.0]))))
    run_episode(Toy(horizon=1), SB3Policy(model, path))
    np.testing.assert_array_equal(model.calls[-1][0], [-2.0, 0.0])
    for bad, word in [(42, "policy"), ("text", "policy")]:
        with pytest.raises(ValueError, match=word):
            as_controller(bad)
    with pytest.raises(ValueError, match="normalize"):
        as_controller(lambda obs: obs, normalize=FakeNormalize(0.0))


def test_sb3_policy_refuses_an_env_of_another_shape():
    class Wide(Toy):
        observation_space = gym.spaces.Box(-1.0, 1.0, (3,), np.float64)
    with pytest.raises(ValueError, match="observation space"):
        run_episode(Wide(), FakeModel())


def test_json_text_is_strict_json_with_null_for_non_finite():
    text = json_text({"a": float("nan"), "b": [np.float32(1.5), np.int64(2), np.inf],
                      "c": np.array([1.0, np.nan]), "d": None}, indent=1)

    def no_constants(name):
        raise AssertionError(f"{name} in JSON")
    assert json.loads(text, parse_constant=no_constants) == \
        {"a": None, "b": [1.5, 2, None], "c": [1.0, None], "d": None}
