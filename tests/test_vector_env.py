"""Native vector env: equals the single env step for step; autoreset modes; SB3 adapter."""
import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import vibrogym  # noqa: F401  (registers the ids)
from vibrogym.env.vector_env import VibroConveyorVectorEnv

KW = dict(n_particles=8, stiffness_scale=100.0, control_interval=0.02)


def actions(rng, n):
    return rng.uniform(-1.2, 1.2, size=(n, 2)).astype(np.float32)


def test_make_vec_uses_the_native_vector_env():
    venv = gym.make_vec("vibrogym:VibroConveyor-v0", num_envs=2, **KW)
    assert isinstance(venv.unwrapped, VibroConveyorVectorEnv)
    assert venv.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    assert venv.observation_space.shape == (2, venv.single_observation_space.shape[0])
    venv.close()


def test_sub_env_equals_single_env_with_the_same_seed_across_resets():
    n, seed, horizon = 3, 11, 4
    venv = gym.make_vec("vibrogym:VibroConveyor-v0", num_envs=n, max_episode_steps=horizon, **KW)
    singles = [gym.make("vibrogym:VibroConveyor-v0", max_episode_steps=horizon, **KW)
               for _ in range(n)]
    obs, _ = venv.reset(seed=seed)
    single_obs = [env.reset(seed=seed + i)[0] for i, env in enumerate(singles)]
    for i in range(n):
        assert np.array_equal(obs[i], single_obs[i])
    rng = np.random.default_rng(0)
    pending_reset = [False] * n
    truncations = 0
    for t in range(2 * horizon + 1):
        a = actions(rng, n)
        obs, rew, term, trunc, _ = venv.step(a)
        for i, env in enumerate(singles):
            if pending_reset[i]:          # NEXT_STEP: this step only resets sub-env i
                o, _ = env.reset()
                assert rew[i] == 0.0 and not term[i] and not trunc[i]
                pending_reset[i] = False
            else:
                o, r, te, tr, _ = env.step(a[i])
                assert rew[i] == r and term[i] == te and trunc[i] == tr
                pending_reset[i] = te or tr
            assert np.array_equal(obs[i], o), (t, i)
        truncations += int(trunc.sum())
    assert truncations == 2 * n       # two full episodes each (steps 4 and 9 of 9)
    venv.close()


def test_same_step_autoreset_reports_final_observation():
    venv = gym.make_vec("vibrogym:VibroConveyor-v0", num_envs=2, max_episode_steps=2,
                        autoreset_mode="same_step", **KW)
    venv.reset(seed=0)
    rng = np.random.default_rng(1)
    venv.step(actions(rng, 2))
    obs, _, _, trunc, info = venv.step(actions(rng, 2))
    assert trunc.all()
    assert info["_final_obs"].all() and np.stack(info["final_obs"]).shape == obs.shape
    assert not np.array_equal(info["final_obs"], obs)     # obs is already the next episode's
    obs2, _, _, trunc2, _ = venv.step(actions(rng, 2))
    assert not trunc2.any()
    venv.close()


def test_vector_env_rejects_bad_arguments():
    with pytest.raises(ValueError, match="autoreset_mode"):
        VibroConveyorVectorEnv(2, autoreset_mode="whenever", **KW)
    with pytest.raises(ValueError, match="num_envs"):
        VibroConveyorVectorEnv(0, **KW)
    with pytest.raises(ValueError, match="n_particles"):
        VibroConveyorVectorEnv(2, randomize={"n_particles": (6, 10)}, **KW)
    venv = VibroConveyorVectorEnv(2, **KW)
    venv.reset(seed=0)
    with pytest.raises(ValueError, match="shape"):
        venv.step(np.zeros((3, 2), dtype=np.float32))
    with pytest.raises(ValueError):
        venv.step(np.full((2, 2), np.nan, dtype=np.float32))


def test_sb3_adapter_trains_ppo_for_a_few_steps():
    pytest.importorskip("stable_baselines3")
    from stable_baselines3 import PPO

    from vibrogym.env.sb3_adapter import SB3VecEnv
    venv = SB3VecEnv(gym.make_vec("vibrogym:VibroConveyor-v0", num_envs=2, max_episode_steps=5,
                                  autoreset_mode="same_step", **KW))
    model = PPO("MlpPolicy", venv, n_steps=8, batch_size=8, n_epochs=1, seed=0, verbose=0)
    model.learn(total_timesteps=32)
    obs = venv.reset()
    assert obs.shape == (2, venv.observation_space.shape[0])
    venv.close()


def test_direct_construction_truncates_at_the_tasks_registered_length():
    """``VibroConveyorVectorEnv(task=...)`` built without gymnasium.make_vec gets the same
    episode length as the task's registered id (not a fixed 100 steps)."""
    import gymnasium as gym
    from vibrogym.env.registration import ENV_IDS, TASK_EPISODE_STEPS
    from vibrogym.env.vector_env import VibroConveyorVectorEnv
    for env_id, kw in ENV_IDS.items():
        assert TASK_EPISODE_STEPS[kw["task"]] == gym.spec(env_id).max_episode_steps
    assert VibroConveyorVectorEnv(1, task="feed_rate").max_episode_steps == 600
    assert VibroConveyorVectorEnv(1).max_episode_steps == 100
    assert VibroConveyorVectorEnv(1, task="surge", max_episode_steps=None).max_episode_steps is None
