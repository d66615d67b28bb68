"""VibroSurge-v0 (vibrogym.env.surge): API, checkers, dumps with spill, mass balance,
determinism, vector env, bad options, and the reference / oracle controllers, on a tiny
soft surge feeder."""

import gymnasium as gym
import numpy as np
import pytest

import vibrogym  # noqa: F401  (registers the ids)
from conftest import checker_warnings
from vibrogym import benchmark
from vibrogym.env.surge import DIFFICULTY, SurgeConfig
from agents.surge_reference import SurgeLevelP, SurgeLevelPFF, SurgeOracle, constant_actions

ID = "vibrogym:VibroSurge-v0"
# a tiny soft surge feeder: 70 particles, a 30-particle hopper; a dump every 2-6 steps
TINY = dict(stiffness_scale=100.0, control_interval=0.05,
            scene_overrides=dict(n_particles=70, hopper_capacity=30),
            task_options=dict(dump_size=(10, 20), dump_interval=(0.1, 0.3)))


def make(**kw):
    return gym.make(ID, **{**TINY, "max_episode_steps": 40, **kw})


def rollout(env, seed, n, rng_seed=0):
    rng = np.random.default_rng(rng_seed)
    obs, info = env.reset(seed=seed)
    out = [obs]
    for _ in range(n):
        obs, r, term, trunc, info = env.step(rng.uniform(-1, 1, 2))
        out.append((obs, r, info["mass_flow"], info["spilled"], info["hopper_level"]))
    return out


def test_registration_spaces_and_difficulty():
    spec = gym.spec("VibroSurge-v0")
    assert spec.max_episode_steps == 300 and spec.kwargs["control_interval"] == 0.1
    j_ref, j_random = benchmark.REFERENCES[("VibroSurge-v0", "medium", "test_interp")]
    assert spec.reward_threshold == j_ref and j_random < j_ref < 0
    env = make()
    u = env.unwrapped
    assert u.cfg.obs_mode == "sensors" and u.cfg.difficulty == "medium"
    assert "hopper_level" in u.obs_names and "scale_history_9" in u.obs_names
    assert env.observation_space.shape == (len(u.obs_names),)
    assert make(obs_mode="privileged").unwrapped.obs_names[1:3] == ("hopper_level", "mass_flow")
    for level, row in DIFFICULTY.items():
        u = gym.make(ID, difficulty=level, **{k: v for k, v in TINY.items()
                                               if k != "task_options"}).unwrapped
        assert u.scale_config.time_constant == row["scale_tau"]
        assert u.sensor_suite.hopper_level.noise_std == row["level_noise"]
        assert u.sensor_suite.hopper_level.delay == row["level_delay"]
        assert u.cfg.task_options.dump_size == row["dump_size"]
    # an explicit hopper-level sensor wins over the difficulty's
    u = make(sensors={"hopper_level": {"noise_std": 0.0}}).unwrapped
    assert u.sensor_suite.hopper_level.noise_std == 0.0


@pytest.mark.parametrize("obs_mode", ["sensors", "privileged"])
def test_env_checkers(obs_mode):
    assert checker_warnings(make(obs_mode=obs_mode)) == []


def test_bad_options_raise_value_error():
    with pytest.raises(ValueError, match="dump_size"):
        SurgeConfig(dump_size=(30, 10))
    with pytest.raises(ValueError, match="dump_size"):
        SurgeConfig(dump_size=(0, 0))
    with pytest.raises(ValueError, match="dump_interval"):
        SurgeConfig(dump_interval=(0.0, 1.0))
    with pytest.raises(ValueError, match="supply_ratio"):
        SurgeConfig(supply_ratio=0.5)
    with pytest.raises(ValueError, match="supply_period"):
        SurgeConfig(supply_period=(5.0, 1.0))
    with pytest.raises(ValueError, match="initial_level"):
        SurgeConfig(initial_level=2.0)
    with pytest.raises(ValueError, match="supply_noise"):
        SurgeConfig(supply_noise=-0.1)
    with pytest.raises(ValueError, match="supply_dropout"):
        SurgeConfig(supply_dropout=1.0)
    with pytest.raises(ValueError, match="difficulty"):
        gym.make(ID, difficulty="brutal")
    with pytest.raises(ValueError, match="unknown"):
        gym.make(ID, task_options={"dump_sise": (1, 2)})
    with pytest.raises(ValueError, match="left_end = 'hopper'"):
        gym.make(ID, scene="periodic")
    with pytest.raises(ValueError, match="unknown reset option"):
        make().reset(seed=0, options={"dump_now": 5})


def test_upstream_rate_signal_reads_the_supply_factor():
    """The supply_rate entry is c(t) - 1 of the interval starting now, ``supply_delay`` late,
    with ``supply_noise`` of std in units of Q_nom; the signal leaves the episode alone."""
    exact = make(task_options={**TINY["task_options"], "supply_noise": 0.0, "supply_delay": 0.0,
                               "supply_ratio": 3.0, "supply_period": (0.2, 0.4)})
    late = make(task_options={**TINY["task_options"], "supply_noise": 0.0, "supply_delay": 0.15,
                              "supply_ratio": 3.0, "supply_period": (0.2, 0.4)})
    noisy = make(task_options={**TINY["task_options"], "supply_noise": 0.3, "supply_delay": 0.0,
                               "supply_ratio": 3.0, "supply_period": (0.2, 0.4)})
    i = list(exact.unwrapped.obs_names).index("supply_rate")
    assert exact.unwrapped.obs_names[i + 1].startswith("valid_")   # before the validity flags
    runs = {}
    for name, env in (("exact", exact), ("late", late), ("noisy", noisy)):
        obs, _ = env.reset(seed=5)
        task, dt = env.unwrapped.task, env.unwrapped.cfg.control_interval
        entries, truth, rewards = [obs[i]], [task.supply_factor(0.0) - 1.0], []
        for k in range(1, 25):
            obs, r, *_ = env.step(np.array([-0.5, 0.5]))
            entries.append(obs[i])
            truth.append(task.supply_factor(k * dt) - 1.0)
            rewards.append(r)
        runs[name] = (np.array(entries), np.array(truth), rewards)
    e, c, _ = runs["exact"]
    assert np.ptp(c) > 0.3                                   # the supply changed
    np.testing.assert_allclose(e, c, atol=1e-6)              # float32 observation
    lag = 3                                                  # 0.15 s at 0.05 s intervals
    np.testing.assert_allclose(runs["late"][0][lag:], c[:-lag], atol=1e-6)
    np.testing.assert_allclose(runs["late"][0][:lag], c[0], atol=1e-6)
    resid = runs["noisy"][0] - c
    assert 0.15 < resid.std() < 0.5 and abs(resid.mean()) < 0.2
    # the signal's noise has its own stream: the supply, the dumps and the rewards are equal
    assert runs["exact"][2] == runs["late"][2] == runs["noisy"][2]


def test_dumps_spill_and_mass_balance():
    """Dumps land on schedule; what the full hopper refuses is spilt and never enters the
    mass balance; every particle stays in exactly one part; an empty plant does not end it."""
    env = make(max_episode_steps=60)
    obs, info = env.reset(seed=3)
    u = env.unwrapped
    cap = u.sim.scene.reservoir_capacity
    assert info["hopper_level"] == round(0.5 * cap)                # trimmed at reset
    assert info["mass_balance_counts"]["total"] == info["mass_balance_counts"]["hopper"] \
        + info["mass_balance_counts"]["trough"]
    schedule = u.task.schedule(60 * 0.05)
    total0 = info["mass_balance_counts"]["total"]
    dumped = spilled = 0
    for k in range(40):          # drive off: the hopper fills and spills
        level_before = u.sim.hopper_level
        obs, r, term, trunc, info = env.step(np.array([-1.0, -1.0]))
        counts = info["mass_balance_counts"]
        assert sum(counts[p] for p in ("hopper", "trough", "falling", "scale", "removed")) \
            == counts["total"]
        due = sum(n for t, n in schedule if k * 0.05 - 0.05 < t <= k * 0.05 + 1e-12)
        assert info["dumped"] + info["spilled"] == due
        assert info["dumped"] <= cap - level_before
        assert info["spill_mass"] == pytest.approx(info["spilled"] * u.sim.scene.particle_mass)
        if info["spilled"]:
            assert info["reward_spill"] < 0 and u.sim.hopper_level >= cap - 1
        dumped += info["dumped"]
        spilled += info["spilled"]
        assert not term
    assert spilled > 0 and counts["total"] == total0 + dumped
    mb = info["mass_balance"]
    assert mb["total"] == pytest.approx(counts["total"] * u.sim.scene.particle_mass)
    # full drive empties the plant: starvation, and no termination on an empty plant
    env = make(max_episode_steps=60)
    env.reset(seed=1, options={"disturbances": False})
    starved = 0
    for _ in range(60):
        obs, r, term, trunc, info = env.step(np.array([1.0, 1.0]))
        assert not term
        starved += info["starved"]
        if info["starved"]:
            assert info["reward_starvation"] == -1.0 and info["hopper_level"] == 0
    assert starved > 0


def test_reward_terms_add_up():
    env = make()
    env.reset(seed=2)
    for _ in range(10):
        obs, r, term, trunc, info = env.step(np.array([-0.5, 0.5]))
        parts = (info["reward_smooth"] + info["reward_spill"] + info["reward_starvation"]
                 + info["reward_effort"] + info["reward_action_change"])
        assert r == pytest.approx(parts)
        task = env.unwrapped.task
        assert info["reward_smooth"] == pytest.approx(
            -((info["mass_flow"] - task.q_in) / task.q_nom) ** 2)
        assert task.q_in == task.supply_rate((task.k - 1) * 0.05)


def test_determinism_and_vector_env_equal_single_env():
    a = rollout(make(), 5, 20)
    b = rollout(make(), 5, 20)
    for x, y in zip(a[1:], b[1:]):
        assert np.array_equal(x[0], y[0]) and x[1:] == y[1:]
    n, seed = 2, 7
    venv = gym.make_vec(ID, num_envs=n, **{**TINY, "max_episode_steps": 40})
    singles = [make() for _ in range(n)]
    obs, _ = venv.reset(seed=seed)
    for i, env in enumerate(singles):
        assert np.array_equal(obs[i], env.reset(seed=seed + i)[0])
    rng = np.random.default_rng(1)
    for t in range(20):
        act = rng.uniform(-1, 1, (n, 2))
        obs, rew, term, trunc, infos = venv.step(act)
        for i, env in enumerate(singles):
            o, r, te, tr, info = env.step(act[i])
            assert np.array_equal(obs[i], o) and rew[i] == r, (t, i)
            assert infos["hopper_level"][i] == info["hopper_level"]
            assert infos["spilled"][i] == info["spilled"]
    venv.close()


def test_controllers_and_metrics_run():
    """The reference follows the measured level (more drive at a higher level), the oracle
    reads the schedule; evaluate returns the task's metrics."""
    env = make(max_episode_steps=10, task_options={})      # Q_nom 50 g/s: within the map
    obs, info = env.reset(seed=0)
    ref = SurgeLevelP(filter_tau=0.0)
    ref.reset(obs, info, env)
    i = ref.i_level
    low, high = obs.copy(), obs.copy()
    low[i], high[i] = 0.2, 0.8
    assert ref.act(high, {})[0] > ref.act(low, {})[0]
    # the feed-forward comparison: the P law's drive at a nominal signal, more at a high one
    ff = SurgeLevelPFF(filter_tau=0.0)
    ff.reset(obs, info, env)
    nominal, surge = obs.copy(), obs.copy()
    nominal[ff.i_supply], surge[ff.i_supply] = 0.0, 1.0
    np.testing.assert_array_equal(ff.act(nominal, {}), ref.act(nominal, {}))
    assert ff.act(surge, {})[0] > ff.act(nominal, {})[0]
    oracle = SurgeOracle()
    oracle.reset(obs, info, env)
    assert np.all(np.abs(oracle.act(obs, {})) <= 1.0)
    res = benchmark.evaluate(ID, SurgeLevelP(), episodes=1,
                             env_kwargs={**TINY, "max_episode_steps": 10})
    for key in ("output_rate_std", "spill_kg", "starvation_s", "drive_total_variation"):
        assert key in res.metrics
    assert benchmark.RESET_OPTIONS["VibroSurge-v0"](5) == {"pile_index": 101}
    acts = constant_actions(0.05, (0.5, 1.0, 1.5))
    assert acts[0][0] < acts[1][0] < acts[2][0]
