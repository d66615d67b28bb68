"""The plant in the envs: a hopper-fed env, the sensor observation, the plant in the frames.

* hopper: the settled pile restores the reservoir (particles, insertion angles) and the
  active mask exactly as ``Simulation(scene, seed=k)`` left them; dumps and refills go
  through the ledger (total changes by exactly the count taken); errors;
* ``obs_mode="sensors"``: both env checkers, names and size against the docstring's
  table, determinism per seed, the vector env step for step equal to the single env, the
  instrument settings reaching the observation (a noiseless laser reads the closed-form
  height; dropout flags), argument checks;
* pictures: the frame shows the hopper fill, falling particles and the scale bar; the
  falling particles follow p0 + v0 t - g t^2/2 from their lip state.

Tiny soft scenes (16 particles, stiffness / 100) keep it cheap.
"""
import importlib.util
import math
import re

import gymnasium as gym
import numpy as np
import pytest

import vibrogym as vg
from conftest import checker_warnings
from vibrogym.dem import layout as L
from vibrogym.env.conveyor_env import VibroConveyorEnv
from vibrogym.env.piles import PILES
from vibrogym.env import render as R
from vibrogym.picture import plant_geometry
from vibrogym.plant.sensors import SENSOR_NAMES, Sensor, SensorConfig, SensorSuite, laser_height

FEEDER = dict(scene="feeder", stiffness_scale=100.0, control_interval=0.02,
              scene_overrides=dict(n_particles=16, trough_length=0.06, fill_width=0.06,
                                   gate_height=0.021, gate_x=0.021, hopper_head=0.0))
SMALL = dict(n_particles=8, stiffness_scale=100.0, control_interval=0.02)
FAST = np.array([0.8, -0.3], dtype=np.float32)      # conveys: particles discharge within 0.5 s


def feeder(**kw):
    return gym.make("VibroConveyor-v0", **{**FEEDER, **kw})


# ------------------------------------------------------------------ hopper
def test_feeder_pile_restores_reservoir_and_active_mask_exactly():
    env = feeder()
    _obs, info = env.reset(seed=0, options={"pile_index": 1})
    u = env.unwrapped
    ref = vg.Simulation(u.sim.scene, seed=1)            # what the cache settled
    a, b = u.sim.world.state, ref.world.state
    for row in (L.P_ACTIVE, L.P_RESERVOIR):
        assert np.array_equal(a[row], b[row])
    res = b[L.P_RESERVOIR] != 0
    assert res.sum() == u.sim.hopper_level == ref.hopper_level > 0
    assert np.array_equal(a[L.P_INSERT_TH, res], b[L.P_INSERT_TH, res])
    act = ref.active
    assert np.array_equal(u.sim.positions[act], ref.positions[act])
    c = info["mass_balance_counts"]
    n_plant = ref.hopper_level + ref.n_in_trough     # + ref.n_outside (left while settling)
    assert (c["hopper"], c["trough"], c["total"]) == (ref.hopper_level, ref.n_in_trough, n_plant)
    assert info["mass_balance"]["hopper"] == pytest.approx(u.sim.hopper_mass, rel=1e-12)
    assert info["hopper_level"] == ref.hopper_level


def test_cache_does_not_change_a_hopper_episode():
    def run():
        env = feeder()
        env.reset(seed=3, options={"pile_index": 0})
        out = [env.step(FAST)[0] for _ in range(5)]
        return np.array(out), env.unwrapped.sim.world.state.copy()
    o1, s1 = run()
    PILES.clear()
    o2, s2 = run()
    assert np.array_equal(o1, o2) and np.array_equal(s1, s2)


def test_dumps_and_refills_change_total_by_the_count_taken():
    env = feeder(max_episode_steps=None)
    info0 = env.reset(seed=0)[1]
    u = env.unwrapped
    n0 = info0["mass_balance_counts"]["total"]
    added = 0
    for _ in range(40):
        info = env.step(FAST)[4]
        if u.sim.n_outside:
            level, total = u.sim.hopper_level, info["mass_balance_counts"]["total"]
            taken = u.dump_into_hopper(1)
            added += taken
            c = u.plant_info()["mass_balance_counts"]
            assert taken == 1 and c["total"] == total + 1 and c["hopper"] == level + 1
    assert added >= 2
    c = u.plant_info()["mass_balance_counts"]
    assert c["total"] == n0 + added and sum(c[p] for p in vg.plant.PARTS) == c["total"]
    free = u.sim.scene.reservoir_capacity - u.sim.hopper_level
    with pytest.raises(ValueError, match="free capacity|outside the trough"):
        u.dump_into_hopper(free + 1)
    before = u.plant_info()["mass_balance_counts"]["total"]
    taken = u.refill_hopper()
    after = u.plant_info()["mass_balance_counts"]
    assert after["total"] == before + taken and after["hopper"] == u.sim.hopper_level
    assert u.sim.n_outside == 0 or u.sim.hopper_level == u.sim.scene.reservoir_capacity


def test_hopper_calls_need_a_hopper_and_a_reset():
    env = VibroConveyorEnv(**FEEDER)
    with pytest.raises(RuntimeError, match="before reset"):
        env.dump_into_hopper(1)
    plain = VibroConveyorEnv(**SMALL)
    plain.reset(seed=0)
    with pytest.raises(RuntimeError, match="no hopper"):
        plain.refill_hopper()
    assert plain.reset(seed=0)[1]["mass_balance"]["hopper"] == 0.0


def test_throughput_task_keeps_a_hopper_scene_open_ended():
    env = gym.make("VibroConveyorThroughput-v0", **FEEDER)
    env.reset(seed=0)
    assert env.unwrapped.sim.scene.right_end == "open" and env.unwrapped.scale is not None


# ------------------------------------------------------------------ sensors
def doc_table_names(task: str, resonant: bool = False) -> list:
    """Names of the sensors table in the env docstring, ranges expanded (``resonant``: with
    the rows a resonant tray adds)."""
    doc = VibroConveyorEnv.__doc__
    table = doc[doc.index('**obs_mode = "sensors"**'):doc.index("## Rewards")]
    names = []
    for line in table.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) < 4 or not cells[1] or cells[1] == "Name" or set(cells[1]) <= set("-"):
            continue
        name = cells[1]
        if name == "setpoint" and task != "setpoint":
            continue
        if "resonant drive only" in cells[2] and not resonant:
            continue
        m = re.fullmatch(r"(\w+?)_(\d+) \.\. \w+?_(\d+)", name)
        if m:
            names += [f"{m.group(1)}_{k}" for k in range(int(m.group(2)), int(m.group(3)) + 1)]
        elif name == "valid_scale .. valid_hopper_level":
            names += [f"valid_{s}" for s in SENSOR_NAMES]
        elif ", " in name:
            names += name.split(", ")
        else:
            names.append(name)
    return names


@pytest.mark.parametrize("task", ["setpoint", "throughput"])
def test_sensor_obs_names_and_size_match_the_docstring_table(task):
    env = VibroConveyorEnv(task=task, obs_mode="sensors", **FEEDER)
    assert list(env.obs_names) == doc_table_names(task)
    assert env.observation_space.shape == (len(env.obs_names),)
    assert len(env.obs_names) == (31 if task == "setpoint" else 30)
    obs, _ = env.reset(seed=0)
    assert obs.shape == env.observation_space.shape and obs.dtype == np.float32
    priv = VibroConveyorEnv(task=task, **FEEDER)
    assert priv.observation_space.shape == (11,)        # the default is unchanged


@pytest.mark.parametrize("kwargs", [FEEDER, SMALL], ids=["feeder", "periodic"])
@pytest.mark.parametrize("mode", ["privileged", "sensors"])
def test_env_checkers_pass_in_both_modes(kwargs, mode):
    env = gym.make("VibroConveyor-v0", obs_mode=mode, render_mode="rgb_array", **kwargs)
    assert checker_warnings(env) == []


def test_sensor_obs_is_deterministic_per_seed_and_noisy_across_seeds():
    def run(seed):
        env = feeder(obs_mode="sensors")
        obs = [env.reset(seed=seed, options={"pile_index": 0})[0]]
        obs += [env.step(FAST)[0] for _ in range(6)]
        return np.array(obs)
    a, b, c = run(5), run(5), run(6)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)      # same pile and actions: only the sensor noise differs


def test_vector_env_equals_single_env_in_sensors_mode_with_dumps():
    n, steps = 2, 12
    venv = gym.make_vec("VibroConveyor-v0", num_envs=n, max_episode_steps=8,
                        obs_mode="sensors", **FEEDER)
    acts = np.random.default_rng(0).uniform(-1, 1, size=(steps, n, 2)).astype(np.float32)
    def dump(env):                    # dumps drawn from each env's own seeded generator
        if env.sim.n_outside:
            env.dump_into_hopper(1)

    obs_v = [venv.reset(seed=11)[0]]
    for a in acts:
        obs_v.append(venv.step(a)[0])
        for sub in venv.unwrapped.envs:
            dump(sub)
    obs_v = np.array(obs_v)
    for i in range(n):
        env = feeder(obs_mode="sensors")
        single = [env.reset(seed=11 + i)[0]]
        for a in acts[:8]:                                # up to the vector env's horizon
            single.append(env.step(a[i])[0])
            dump(env.unwrapped)
        assert np.array_equal(obs_v[:9, i], np.array(single))
        assert env.unwrapped.ledger.n_refilled > 0
    if importlib.util.find_spec("stable_baselines3") is None:
        return                          # the SB3 part needs the rl extra (README test line: dev)
    from vibrogym.env.sb3_adapter import SB3VecEnv
    sb3 = SB3VecEnv(gym.make_vec("VibroConveyor-v0", num_envs=n, autoreset_mode="same_step",
                                 max_episode_steps=3, obs_mode="sensors", **FEEDER))
    sb3.seed(11)
    o = sb3.reset()
    ends = 0
    for a in acts[:4]:
        o, _r, dones, infos = sb3.step(a)
        assert o.shape == (n, 31)
        for i in np.flatnonzero(dones):
            assert infos[i]["terminal_observation"].shape == (31,)
            ends += 1
    assert ends == n                     # the horizon of 3 ended each sub-env once


def test_instrument_settings_reach_the_observation():
    exact = dict(noise_std=0.0, quantum=0.0)
    env = feeder(obs_mode="sensors", sensors={"laser": exact, "laser_x": 0.03,
                                              "surface_velocity": {"dropout": 0.5}})
    u = env.unwrapped
    k = u.obs_names.index("laser_height")
    flag = u.obs_names.index("valid_surface_velocity")
    flags = []
    env.reset(seed=0)
    for _ in range(30):
        obs = env.step(FAST)[0]
        r = u.sim.scene.major_radius
        assert obs[k] == np.float32(laser_height(u.sim, 0.03) / (10 * r))
        flags.append(obs[flag])
        assert obs[u.obs_names.index("valid_laser")] == 1.0
    assert set(flags) == {0.0, 1.0}
    lvl = obs[u.obs_names.index("hopper_level")]
    assert lvl == pytest.approx(u.sim.hopper_level / u.sim.scene.reservoir_capacity,
                                abs=4.0 / u.sim.scene.reservoir_capacity)   # 1 particle noise


def test_sensor_arguments_are_validated():
    with pytest.raises(ValueError, match="obs_mode"):
        VibroConveyorEnv(obs_mode="camera", **SMALL)
    with pytest.raises(ValueError, match="sensors"):
        VibroConveyorEnv(sensors={"laser": {"noise_std": 1.0}}, **SMALL)   # privileged mode
    with pytest.raises(ValueError, match="unknown: 'lidar'"):
        VibroConveyorEnv(obs_mode="sensors", sensors={"lidar": {}}, **SMALL)
    with pytest.raises(ValueError, match="SensorConfig.dropout"):
        VibroConveyorEnv(obs_mode="sensors", sensors={"laser": {"dropout": 1.5}}, **SMALL)
    with pytest.raises(ValueError, match="profile_bins"):
        SensorSuite(profile_bins=0)
    env = VibroConveyorEnv(obs_mode="sensors", sensors={"profile_bins": 3, "scale_history": 2},
                           **SMALL)
    assert env.observation_space.shape == (2 + 1 + 3 + 4 + 1 + 7,)
    obs, _ = env.reset(seed=0)
    assert obs[env.obs_names.index("hopper_level")] == 0.0      # no hopper
    assert np.all(obs[:2] == 0.0)                                # no scale


def test_vector_sensor_noise_per_element_and_dropout_of_the_whole_reading():
    s = Sensor(SensorConfig(noise_std=0.1, dropout=0.3), 0.05, np.random.default_rng(1))
    s.reset(np.zeros(4))
    reads = [s.read(np.full(4, float(k))) for k in range(1, 3001)]
    fresh = np.array([v - k for k, (v, ok) in enumerate(reads, start=1) if ok])
    assert fresh.std() == pytest.approx(0.1, rel=0.05) and abs(fresh.mean()) < 0.01
    assert np.corrcoef(fresh[:, 0], fresh[:, 1])[0, 1] == pytest.approx(0.0, abs=0.06)
    for k in range(1, len(reads)):
        if not reads[k][1]:
            assert np.array_equal(reads[k][0], reads[k - 1][0])   # the whole vector held


# ------------------------------------------------------------------ pictures
def test_frame_shows_hopper_fill_falling_particles_and_scale_bar():
    env = feeder(render_mode="rgb_array", max_episode_steps=None)
    env.reset(seed=0)
    u = env.unwrapped

    def count(img, colour):
        return int(np.all(img == np.array(colour, dtype=np.uint8), axis=-1).sum())

    fill0 = count(env.render(), R.HOPPER_FILL)
    assert fill0 > 0
    saw_falling = saw_bar = False
    for _ in range(60):
        env.step(FAST)
        img = env.render()
        if u.scale.n_falling:
            saw_falling |= count(img, R.FALLING) > 0
        saw_bar |= u.scale.reading > 0 and count(img, R.SCALE_BAR) > 0
        if saw_falling and saw_bar:
            break
    assert saw_falling and saw_bar
    assert u.sim.hopper_level < u.sim.scene.reservoir_capacity
    assert count(img, R.HOPPER_FILL) < fill0        # the level dropped, so did the fill


def test_falling_particles_follow_the_ballistic_path_from_the_lip():
    env = feeder(max_episode_steps=None)
    env.reset(seed=0)
    u = env.unwrapped
    for _ in range(80):
        env.step(FAST)
        if u.scale.n_falling:
            break
    geo = plant_geometry(u.sim, u.scale)
    assert len(geo.falling) == u.scale.n_falling >= 1
    idx, t_out = u.sim.discharged_since(u.sim.time - u.scale.config.fall_time(9.81))
    pos, vel = u.sim.discharge_state(idx)
    tau = u.sim.time - t_out
    g = u.sim.scene.gravity
    expect = pos + vel * tau[:, None] - 0.5 * g * tau[:, None] ** 2 * np.array([0.0, 1.0])
    for p in geo.falling:            # a horizontal trough: the lab vertical is the y axis
        assert np.min(np.abs(expect - p).max(axis=1)) < 1e-12
    drawn = geo.falling
    assert u.refill_hopper() >= 1    # reuses the falling particles' slots: still drawn
    geo = plant_geometry(u.sim, u.scale)
    assert np.array_equal(geo.falling, drawn)
    assert np.all(geo.falling[:, 1] > -u.scale.config.drop_height - 1e-9 - 0.02)
    x0, x1, y0, y1 = geo.scale_box
    assert y1 == -u.scale.config.drop_height and x0 < u.sim.scene.trough_length < x1
    assert geo.scale_reading == u.scale.reading
    assert math.isclose(geo.hopper_fill, u.sim.hopper_level / u.sim.scene.reservoir_capacity)
