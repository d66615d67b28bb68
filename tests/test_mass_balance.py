"""Discharge events and the mass balance of every env, at every step.

* ``Simulation.discharged_since``: kernel-recorded discharge times over an open and a
  recirculating right end, the lip state, ``place`` clearing them.
* ``info["mass_balance"]`` of every registered env id (``ENV_IDS`` and every gymnasium id
  starting with "VibroConveyor"), single and vector env, random actions: the parts
  (hopper, trough, falling, scale, removed) sum to ``total`` at reset and every step
  (counts exactly, kg to 1e-12 relative), ``total`` stays the episode's particle count
  times the particle mass, and an open-end scene really puts particles on the scale;
  a hopper-fed env (the feeder scene, setpoint and throughput task) with dumps into its
  hopper: ``hopper`` is the reservoir's mass and ``total`` grows by exactly the dumps.
"""
import math

import gymnasium as gym
import numpy as np
import pytest

import vibrogym as vg
from vibrogym.env.registration import ENV_IDS
from vibrogym.plant import PARTS, MassLedger, ScaleConfig

SMALL = dict(n_particles=10, stiffness_scale=100.0, control_interval=0.02)
SHORT_TROUGH = dict(scene="paper", stiffness_scale=100.0, control_interval=0.02, flat_ratio=0.81)
OPEN = dict(SHORT_TROUGH, scene_overrides=dict(right_end="open", n_particles=10,
                                               trough_length=0.06, fill_width=0.04))
THROUGHPUT = dict(SHORT_TROUGH, task="throughput",
                  scene_overrides=dict(n_particles=10, trough_length=0.06, fill_width=0.04))
FEEDER = dict(scene="feeder", stiffness_scale=100.0, control_interval=0.02,
              scene_overrides=dict(n_particles=16, trough_length=0.06, fill_width=0.06,
                                   gate_height=0.021, gate_x=0.021, hopper_head=0.0))
# the feed-rate task on that feeder: its own top-ups off (the test dumps), every event in 0.9 s
FEED_RATE = dict(FEEDER, feed_rate=dict(refill_level=0.0, horizon=0.9, tares=2, lot_changes=1,
                                        blockages=1, blockage_duration=0.2))
# the dosing task on a small doser: no top-ups and no fill closes in the test's 0.9 s (the test
# dumps; closes, tares and top-ups are balanced in tests/test_dosing.py)
DOSING = dict(scene="doser", stiffness_scale=100.0, control_interval=0.02,
              scene_overrides=dict(n_particles=16, trough_length=0.06, fill_width=0.06,
                                   gate_height=0.021, gate_x=0.021, hopper_head=0.0,
                                   hopper_capacity=8, hopper_fill=8),
              task_options=dict(refill_level=0.0, timeout=10.0))
# (env id, kwargs, label): small configs of every id; the open end is the scale case
CASES = [("VibroConveyor-v0", SMALL, "periodic"), ("VibroConveyor-v0", OPEN, "open"),
         ("VibroConveyorThroughput-v0", THROUGHPUT, "recirculate"),
         ("VibroConveyor-v0", FEEDER, "hopper"),
         ("VibroConveyorThroughput-v0", FEEDER, "hopper-throughput"),
         ("VibroFeedRate-v0", FEED_RATE, "feed-rate"),
         ("VibroResonantDrive-v0", dict(SMALL, task_options=dict(horizon=0.9)), "resonant-drive"),
         ("VibroDosing-v0", DOSING, "dosing"),
         ("VibroDosing-v1", DOSING, "dosing-line"),
         # the surge task dumps into its hopper itself (a dump every 5-15 steps, spills)
         ("VibroSurge-v0", dict(stiffness_scale=100.0, control_interval=0.02,
                                scene_overrides=dict(n_particles=70, hopper_capacity=30),
                                task_options=dict(dump_size=(10, 20), dump_interval=(0.1, 0.3))),
          "surge"),
         ("VibroSurge-v1", dict(stiffness_scale=100.0, control_interval=0.02,
                                scene_overrides=dict(n_particles=70, hopper_capacity=30),
                                task_options=dict(dump_size=(10, 20), dump_interval=(0.1, 0.3))),
          "surge-small-dumps")]
FED = ("hopper", "hopper-throughput", "feed-rate", "dosing", "dosing-line")


def dump_some(env, rng):
    """Dump 0-2 particles (as many as are outside the plant) into a hopper env; the count."""
    u = env.unwrapped
    n = min(int(rng.integers(0, 3)), u.sim.n_outside,
            u.sim.scene.reservoir_capacity - u.sim.hopper_level)
    return u.dump_into_hopper(n) if n else 0
N_STEPS = 45


def registered_ids():
    return sorted(set(ENV_IDS) | {i for i in gym.registry if i.startswith("VibroConveyor")
                                  or i.startswith("VibroFeedRate")})


def test_every_registered_env_id_has_a_mass_balance_case():
    assert set(registered_ids()) <= {c[0] for c in CASES}


def open_sim(seed=0):
    sc = vg.load_scene("paper").replace(n_particles=10, trough_length=0.06, fill_width=0.04,
                                        flat_ratio=0.81, stiffness_pp=5.8e4, stiffness_pw=11.5e4)
    return vg.Simulation(sc, seed=seed)


def test_discharged_since_gives_kernel_times_inside_each_interval_and_the_lip_state():
    sim = open_sim()
    assert np.all(np.isnan(sim.discharge_times))
    sim.set_drive(2e-4, 60.0, 30.0)
    seen, t_prev = [], sim.time
    for _ in range(12):
        sim.advance(0.05)
        idx, t = sim.discharged_since(t_prev)
        assert np.all((t > t_prev) & (t <= sim.time + 1e-12)) and np.all(np.diff(t) >= 0)
        assert not sim.active[idx].any()
        seen += list(idx)
        t_prev = sim.time
    assert len(seen) == len(set(seen)) == sim.n_discharged > 0
    idx, t = sim.discharged_since(-1.0)
    assert sorted(idx) == sorted(seen)
    pos, vel = sim.discharge_state(idx)
    x_lip = 0.06          # + the vessel's displacement at that time: |X| <= a = 0.2 mm
    assert np.all(pos[:, 0] > x_lip - 2e-4) and np.all(pos[:, 0] < x_lip + 2e-4 + 0.25e-3)
    assert np.all(vel[:, 0] > 0)                    # conveyed forward over the lip
    assert np.all(np.isnan(sim.discharge_state(np.flatnonzero(sim.active))[0]))
    k = np.arange(10)
    sim.place(np.column_stack([0.006 + 0.011 * (k % 5), 0.006 + 0.011 * (k // 5)]))
    assert np.all(np.isnan(sim.discharge_times))    # place re-activates and clears


def test_ledger_counts_discharge_events_so_reused_slots_and_refills_balance():
    """No scale: discharges are removed; re-activating the discharged slots (as a hopper
    would re-dump them) with a documented refill keeps every part and the total exact."""
    sim = open_sim()
    led = MassLedger(sim)
    sim.set_drive(2e-4, 60.0, 30.0)
    sim.advance(0.5)
    c = led.counts(sim)
    k = sim.n_discharged
    assert k > 0 and (c.trough, c.removed, c.total, c.unaccounted) == (10 - k, k, 10, 0)
    sim.place(sim.positions * 0 + np.column_stack([0.006 + 0.011 * (np.arange(10) % 5),
                                                   0.006 + 0.011 * (np.arange(10) // 5)]))
    led.refill(k)                  # k new particles into the plant, in the reused slots
    c = led.counts(sim)
    assert (c.trough, c.removed, c.total, c.unaccounted) == (10, k, 10 + k, 0)
    assert MassLedger(sim).counts(sim).removed == 0            # a new ledger: new baseline


def test_recirculating_end_records_the_pass_and_keeps_the_particle_in_the_trough():
    sc = vg.load_scene("paper").replace(n_particles=10, trough_length=0.06, fill_width=0.04,
                                        flat_ratio=0.81, stiffness_pp=5.8e4, stiffness_pw=11.5e4,
                                        right_end="recirculate")
    sim = vg.Simulation(sc, seed=0)
    t0 = sim.time
    led = MassLedger(sim)
    sim.set_drive(2e-4, 60.0, 30.0)
    sim.advance(0.6)
    idx, t = sim.discharged_since(t0)
    assert sim.n_discharged >= idx.size > 0 and sim.active.all()
    c = led.counts(sim)
    assert (c.trough, c.falling, c.scale, c.removed, c.unaccounted) == (10, 0, 0, 0, 0)


def check_balance(mb, counts, total_n, m):
    assert set(mb) == set(PARTS) | {"total"} and set(counts) == set(mb)
    assert sum(counts[p] for p in PARTS) == counts["total"] == total_n
    assert sum(mb[p] for p in PARTS) == pytest.approx(mb["total"], rel=1e-12, abs=0)
    assert mb["total"] == pytest.approx(total_n * m, rel=1e-15)
    assert all(counts[p] >= 0 for p in PARTS)


@pytest.mark.parametrize("env_id,kwargs,label", CASES, ids=[c[2] for c in CASES])
def test_single_env_mass_balance_holds_at_every_step_with_random_actions(env_id, kwargs, label):
    env = gym.make(env_id, **kwargs)
    env.action_space.seed(1)
    obs, info = env.reset(seed=4)
    sim = env.unwrapped.sim
    sc = sim.scene
    n, m = sc.n_particles - sim.n_outside, sc.particle_mass    # in the plant at reset
    check_balance(info["mass_balance"], info["mass_balance_counts"], n, m)
    peak = dict.fromkeys(PARTS, 0)
    tared = False
    rng, dumped = np.random.default_rng(3), 0
    for k in range(N_STEPS):
        obs, _r, term, trunc, info = env.step(env.action_space.sample())
        n += info.get("dumped", 0)          # the surge task's own dumps (refills of the ledger)
        check_balance(info["mass_balance"], info["mass_balance_counts"], n, m)
        if label in FED:
            assert info["mass_balance"]["hopper"] == pytest.approx(sim.hopper_mass, rel=1e-12)
            taken = dump_some(env, rng)
            n += taken
            dumped += taken
            now = env.unwrapped.plant_info()
            check_balance(now["mass_balance"], now["mass_balance_counts"], n, m)
        for p in PARTS:
            peak[p] = max(peak[p], info["mass_balance_counts"][p])
        if label == "open" and not tared and info["mass_balance_counts"]["scale"] >= 2:
            removed = env.unwrapped.tare_scale()
            assert removed == pytest.approx(info["mass_balance"]["scale"], rel=1e-12)
            tared = True
        if term or trunc:
            break
    if label == "open":
        assert "scale_reading" in info and peak["falling"] > 0 and peak["scale"] > 0 and tared
        assert info["mass_balance_counts"]["removed"] >= 2
    elif label in FED:
        assert dumped >= 2 and peak["falling"] > 0 and peak["scale"] > 0 and peak["hopper"] > 0
    elif label.startswith("surge"):     # the task dumps (counted in n), onto a scale
        assert n > sc.n_particles - 60 and peak["hopper"] > 0
    else:
        assert "scale_reading" not in info
        assert info["mass_balance_counts"]["trough"] == n     # nothing leaves these troughs


@pytest.mark.parametrize("env_id,kwargs,label", CASES, ids=[c[2] for c in CASES])
def test_vector_env_mass_balance_holds_at_every_step_and_matches_the_single_env(env_id, kwargs,
                                                                                label):
    venv = gym.make_vec(env_id, num_envs=2, max_episode_steps=15, **kwargs)
    rng = np.random.default_rng(2)
    acts = rng.uniform(-1, 1, size=(30, 2, 2)).astype(np.float32)
    _obs, infos = venv.reset(seed=7)
    envs = venv.unwrapped.envs
    m = envs[0].sim.scene.particle_mass
    readings = []
    dumped = 0
    expected = {}           # sub-env -> (its episode's ledger, particles in its plant)

    def check(infos):
        for i in range(2):
            assert infos["_mass_balance"][i]
            mb = {k: v[i] for k, v in infos["mass_balance"].items() if not k.startswith("_")}
            counts = {k: int(v[i]) for k, v in infos["mass_balance_counts"].items()
                      if not k.startswith("_")}
            # the plant's particles, counted here: those in the trough and the hopper when the
            # episode began (nothing falls at a reset) plus the dumps since
            sim = envs[i].sim
            if i not in expected or expected[i][0] is not envs[i].ledger:
                expected[i] = [envs[i].ledger, sim.n_in_trough + sim.hopper_level]
            if "dumped" in infos:       # the surge task's own dumps
                expected[i][1] += int(infos["dumped"][i])
            check_balance(mb, counts, expected[i][1], m)
            assert counts["hopper"] == sim.hopper_level
            assert counts["trough"] == sim.n_in_trough

    check(infos)
    for a in acts:        # past the horizon of 15: autoreset steps checked too
        _obs, _r, _te, _tr, infos = venv.step(a)
        check(infos)
        if label in FED:
            for i, env in enumerate(envs):
                if env.sim.n_outside:
                    taken = env.dump_into_hopper(1)
                    expected[i][1] += taken
                    dumped += taken
        if label == "open":
            readings.append(infos["scale_reading"][1])
    if label in FED:
        assert dumped >= 2
    if label == "open":   # sub-env 1 (seed 8) is the single env with seed 8, scale included
        env = gym.make(env_id, **kwargs)
        env.reset(seed=8)
        single = [env.step(a[1])[4]["scale_reading"] for a in acts[:15]]
        assert single == readings[:15]
        assert max(readings) > 0


def test_scale_argument_is_validated_and_can_be_switched_off():
    with pytest.raises(ValueError, match="scale"):
        gym.make("VibroConveyor-v0", scale=ScaleConfig(), **SMALL)         # periodic: no lip
    with pytest.raises(ValueError, match="scale"):
        gym.make("VibroConveyor-v0", scale="big", **OPEN)
    with pytest.raises(ValueError, match="time_constant"):
        gym.make("VibroConveyor-v0", scale=dict(time_constant=-1), **OPEN)
    env = gym.make("VibroConveyor-v0", scale=False, **OPEN)
    _obs, info = env.reset(seed=0)
    assert "scale_reading" not in info and env.unwrapped.scale is None
    env = gym.make("VibroConveyor-v0", scale=dict(drop_height=0.15, noise_std=0.0), **OPEN)
    env.reset(seed=0)
    assert env.unwrapped.scale.config.drop_height == 0.15
    assert env.observation_space.shape == (11,)            # observations unchanged


def run_until_discharged(env, n_min=2, max_steps=60):
    env.reset(seed=0)
    act = np.array([0.6, 0.0], dtype=np.float32)
    for _ in range(max_steps):
        info = env.step(act)[4]
        if info["mass_balance_counts"]["trough"] <= 10 - n_min:
            return info
    raise AssertionError("no discharge")


def test_open_end_without_scale_counts_discharges_as_removed():
    env = gym.make("VibroConveyor-v0", scale=False, **OPEN)
    info = run_until_discharged(env)
    c = info["mass_balance_counts"]
    assert c["removed"] == 10 - c["trough"] >= 2 and c["falling"] == c["scale"] == 0
    assert c["removed"] == env.unwrapped.sim.n_discharged


def test_ballistic_fall_uses_the_upward_lab_velocity_at_the_lip():
    env = gym.make("VibroConveyor-v0", scale=dict(fall_model="ballistic", drop_height=0.1),
                   **OPEN)
    info = run_until_discharged(env, n_min=1)
    u = env.unwrapped
    idx, t_d = u.sim.discharged_since(-1.0)
    _pos, vel = u.sim.discharge_state(idx)
    alpha = u.sim.scene.trough_angle
    v_up = vel[:, 0] * math.sin(alpha) + vel[:, 1] * math.cos(alpha)
    g, h = u.sim.scene.gravity, 0.1
    land = t_d + (v_up + np.sqrt(v_up ** 2 + 2 * g * h)) / g
    falling = land[land > u.sim.time]
    np.testing.assert_allclose(u.scale.landing_times, np.sort(falling), rtol=1e-13)
    assert u.scale.n_falling + u.scale.n_landed == idx.size
    assert not np.allclose(land - t_d, math.sqrt(2 * h / g))   # v_up matters here
