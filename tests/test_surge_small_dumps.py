"""VibroSurge-v1 (vibrogym.env.surge_small_dumps): v0's surge plant with every level's dumps
half the size and twice as often -- the registration and the table, the same mean inflow,
identity with v0 given v1's dumps, and the reference's gain that follows the largest dump."""

import gymnasium as gym
import numpy as np
import pytest

import vibrogym  # noqa: F401  (registers the ids)
from vibrogym import benchmark
from vibrogym.env import surge
from vibrogym.env.surge_small_dumps import DIFFICULTY, SmallDumpSurgeConfig
from agents.surge_reference import SurgeLevelP
from agents.task_controllers import CONTROLLERS

TINY = dict(stiffness_scale=100.0, control_interval=0.05,
            scene_overrides=dict(n_particles=70, hopper_capacity=30))


def test_registration_and_table():
    s1, s0 = gym.spec("VibroSurge-v1"), gym.spec("VibroSurge-v0")
    assert s1.max_episode_steps == s0.max_episode_steps == 300
    assert s1.kwargs["control_interval"] == s0.kwargs["control_interval"] == 0.1
    assert DIFFICULTY["medium"]["dump_size"] == (5, 20)
    assert DIFFICULTY["medium"]["dump_interval"] == (1.0, 2.0)
    for level, row in DIFFICULTY.items():
        v0 = surge.DIFFICULTY[level]
        assert row["dump_size"] == (v0["dump_size"][0] // 2, v0["dump_size"][1] // 2)
        # every other entry is v0's: supply range, sensing
        assert {k: v for k, v in row.items() if not k.startswith("dump_")} == \
            {k: v for k, v in v0.items() if not k.startswith("dump_")}
        o1 = SmallDumpSurgeConfig(difficulty=level)
        o0 = surge.SurgeConfig(difficulty=level)
        assert o1.dump_size == row["dump_size"]
        # the same mean inflow: Q_nom (kg/s) of v1 equals v0's at every level
        assert o1.nominal_rate(0.006) == pytest.approx(o0.nominal_rate(0.006), rel=1e-12)
    u = gym.make("VibroSurge-v1", **TINY).unwrapped
    assert u.cfg.task == "surge_small_dumps" and isinstance(u.cfg.task_options,
                                                            SmallDumpSurgeConfig)
    j_ref, j_random = benchmark.REFERENCES[("VibroSurge-v1", "medium", "test_interp")]
    assert s1.reward_threshold == j_ref and j_random < j_ref < 0
    assert "VibroSurge-v1" in benchmark.METRICS
    assert benchmark.RESET_OPTIONS["VibroSurge-v1"](5) == {"pile_index": 101}
    assert CONTROLLERS["VibroSurge-v1"]["reference"] is CONTROLLERS["VibroSurge-v0"]["reference"]
    with pytest.raises(ValueError, match="difficulty"):
        SmallDumpSurgeConfig(difficulty="extreme")


def _rollout(env_id, options=None, n=60):
    env = gym.make(env_id, **TINY, task_options=options, max_episode_steps=n)
    rng = np.random.default_rng(1)
    obs, info = env.reset(seed=7, options={"pile_index": 2})
    out = [np.concatenate([obs, np.zeros(5)])]
    for _ in range(n):
        obs, r, term, trunc, info = env.step(rng.uniform(-1, 1, 2))
        out.append(np.concatenate([obs, [r, info["mass_flow"], info["hopper_level"],
                                         info["dumped"], info["spilled"]]]))
    return np.array(out)


def test_v1_is_v0_with_its_dumps():
    """Given v1's medium dumps, v0 runs the same episode step for step: v1 changes the
    dump table only."""
    row = DIFFICULTY["medium"]
    a = _rollout("VibroSurge-v1")
    b = _rollout("VibroSurge-v0", dict(dump_size=row["dump_size"],
                                       dump_interval=row["dump_interval"]))
    assert np.array_equal(a, b)
    assert a[1:, -2].sum() > 0                     # dumps landed
    c = _rollout("VibroSurge-v0")                  # v0's own dumps: another episode
    assert not np.array_equal(a, c)


def test_reference_gain_follows_the_largest_dump():
    """SurgeLevelP sizes its gain for the largest dump (Q_nom / D_max): twice v0's on v1."""
    gains = {}
    for env_id in ("VibroSurge-v0", "VibroSurge-v1"):
        env = gym.make(env_id, **TINY, max_episode_steps=4)
        c = SurgeLevelP()
        obs, info = env.reset(seed=3)
        c.reset(obs, info, env)
        gains[env_id] = c.d_max
        for _ in range(4):
            obs, r, term, trunc, info = env.step(c.act(obs, info))
            assert np.isfinite(r)
    assert gains == {"VibroSurge-v0": 40.0, "VibroSurge-v1": 20.0}
