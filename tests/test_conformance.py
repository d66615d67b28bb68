"""Gymnasium and SB3 conformance of the native vector env and the SB3 adapter (issue 12.6).

The references are the libraries' own classes on the same env: gymnasium's
``SyncVectorEnv`` (SAME_STEP autoreset) and SB3's ``DummyVecEnv``.
"""
import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode, SyncVectorEnv

import vibrogym  # noqa: F401  (registers the ids)

KW = dict(n_particles=8, stiffness_scale=100.0, control_interval=0.02)
HORIZON = 3


def _sync(n):
    return SyncVectorEnv([lambda: gym.make("vibrogym:VibroConveyor-v0",
                                           max_episode_steps=HORIZON, **KW) for _ in range(n)],
                         autoreset_mode=AutoresetMode.SAME_STEP)


def _native(n):
    return gym.make_vec("vibrogym:VibroConveyor-v0", num_envs=n, max_episode_steps=HORIZON,
                        autoreset_mode="same_step", **KW)


def test_same_step_infos_match_sync_vector_env():
    """At an autoreset step ``infos`` holds the new episode's reset info and the last
    step's info sits under ``final_info``, key for key and value for value."""
    n = 2
    ref, nat = _sync(n), _native(n)
    obs_r, info_r = ref.reset(seed=5)
    obs_n, info_n = nat.reset(seed=5)
    assert np.array_equal(obs_r, obs_n)
    rng = np.random.default_rng(1)
    saw_reset = False
    for _ in range(HORIZON + 1):
        a = rng.uniform(-1, 1, size=(n, 2)).astype(np.float32)
        out_r, out_n = ref.step(a), nat.step(a)
        for x_r, x_n in zip(out_r[:4], out_n[:4]):
            assert np.array_equal(x_r, x_n)
        info_r, info_n = out_r[4], out_n[4]
        assert set(info_r) == set(info_n)
        for key in info_r:
            if key in ("final_obs", "final_info", "_final_obs", "_final_info"):
                continue
            assert np.array_equal(info_r["_" + key] if not key.startswith("_") else info_r[key],
                                  info_n["_" + key] if not key.startswith("_") else info_n[key])
        if "final_info" in info_r:
            saw_reset = True
            done = info_r["_final_info"]
            assert np.array_equal(done, info_n["_final_info"])
            for i in np.flatnonzero(done):
                assert np.array_equal(info_r["final_obs"][i], info_n["final_obs"][i])
                assert info_n["pile_index"][i] == info_r["pile_index"][i]      # reset info
                assert info_n["final_info"]["time"][i] == info_r["final_info"]["time"][i]
                assert "conveying_velocity" in info_n["final_info"]
    assert saw_reset
    ref.close()
    nat.close()


@pytest.fixture
def sb3_pair():
    pytest.importorskip("stable_baselines3")
    from stable_baselines3.common.vec_env import DummyVecEnv

    from vibrogym.env.sb3_adapter import SB3VecEnv
    dummy = DummyVecEnv([lambda: gym.make("vibrogym:VibroConveyor-v0", **KW)
                         for _ in range(3)])
    ours = SB3VecEnv(gym.make_vec("vibrogym:VibroConveyor-v0", num_envs=3,
                                  autoreset_mode="same_step", **KW))
    yield dummy, ours
    dummy.close()
    ours.close()


def test_sb3_attr_methods_act_on_sub_envs_like_dummy_vec_env(sb3_pair):
    dummy, ours = sb3_pair
    for env in (dummy, ours):
        env.seed(3)
        env.reset()
    assert ours.get_attr("pile_cache_size") == dummy.get_attr("pile_cache_size") == [4, 4, 4]
    ours.set_attr("pile_cache_size", 2, indices=[1])
    dummy.set_attr("pile_cache_size", 2, indices=[1])
    assert ours.get_attr("pile_cache_size") == dummy.get_attr("pile_cache_size") == [4, 2, 4]
    assert ours.get_attr("pile_cache_size", indices=[0, 2]) == [4, 4]
    got = ours.env_method("reset", seed=7, indices=[2])
    ref = dummy.env_method("reset", seed=7, indices=[2])
    assert len(got) == len(ref) == 1 and np.array_equal(got[0][0], ref[0][0])
    assert ours.env_is_wrapped(gym.wrappers.TimeLimit) == [False, False, False]
    assert dummy.env_is_wrapped(gym.wrappers.TimeLimit) == [True, True, True]  # make() wraps


def test_sb3_step_infos_like_dummy_vec_env():
    """A finished episode: the returned info is the last step's (with terminal_observation
    and TimeLimit.truncated), the reset info goes to ``reset_infos``."""
    pytest.importorskip("stable_baselines3")
    from vibrogym.env.sb3_adapter import SB3VecEnv
    ours = SB3VecEnv(_native(2))
    ours.seed(0)
    ours.reset()
    for _ in range(HORIZON):
        obs, _rew, dones, infos = ours.step(np.zeros((2, 2), dtype=np.float32))
    assert dones.all()
    for i in range(2):
        assert "conveying_velocity" in infos[i] and infos[i]["TimeLimit.truncated"]
        assert infos[i]["terminal_observation"].shape == obs[i].shape
        assert "pile_index" in ours.reset_infos[i] and "final_info" not in infos[i]
    ours.close()
