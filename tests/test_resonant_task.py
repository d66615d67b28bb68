"""VibroResonantDrive-v0 (vibrogym.env.resonant_drive_task): API, both env checkers in both
observation modes, determinism, vector env = single env, mass balance, striking, drift and
sag on the running plant, plant splits, bad options, the reference controller; on a tiny
soft bed (8 disks, stiffness / 100)."""

import math

import gymnasium as gym
import numpy as np
import pytest

import vibrogym  # noqa: F401  (registers the ids)
from conftest import checker_warnings
from vibrogym import benchmark as B
from vibrogym.dem import layout as L
from vibrogym.env.resonant_drive_task import DIFFICULTY, PLANTS, ResonantDriveConfig
from agents.resonant_reference import ResonantCascade, drive_action, oracle, reference

ID = "vibrogym:VibroResonantDrive-v0"
TINY = dict(stiffness_scale=100.0, n_particles=8,
            task_options=dict(horizon=1.0, step_every=(0.3, 0.5)))


def make(**kw):
    return gym.make(ID, **{**TINY, "max_episode_steps": 20, **kw})


def rollout(env, seed, n, rng_seed=0):
    rng = np.random.default_rng(rng_seed)
    obs, info = env.reset(seed=seed)
    out = [obs]
    for _ in range(n):
        obs, r, term, trunc, info = env.step(rng.uniform(-1, 1, 2))
        out.append((obs, r, info["conveying_velocity"], info["setpoint"], term))
        if term:
            break
    return out


def test_registration_and_spaces():
    spec = gym.spec("VibroResonantDrive-v0")
    assert spec.max_episode_steps == 200
    assert spec.kwargs["frequency_range"] == (80.0, 120.0)
    assert spec.reward_threshold == B.REFERENCES.get(
        ("VibroResonantDrive-v0", "medium", "test_interp"), (None,))[0]
    u = make().unwrapped
    assert u.cfg.obs_mode == "sensors" and u.cfg.difficulty == "medium"
    names = u.obs_names
    for n in ("amplitude", "tray_phase", "drive_power", "camera_velocity", "setpoint"):
        assert n in names
    assert u.cfg.max_stroke is None and u.cfg.max_acceleration is None   # striking possible
    assert make(obs_mode="privileged").unwrapped.obs_names[1:3] == ("setpoint", "setpoint_error")


@pytest.mark.parametrize("mode", ["sensors", "privileged"])
def test_env_checkers(mode):
    assert checker_warnings(make(obs_mode=mode)) == []


def test_difficulty_table_sets_sensors_and_disturbances():
    for level, row in DIFFICULTY.items():
        u = make(difficulty=level, task_options=None).unwrapped
        o = u.cfg.task_options
        assert (o.velocity_delay, o.velocity_noise, o.drift, o.sag) == (
            row["velocity_delay"], row["velocity_noise"], row["drift"], row["sag"])
        assert u.sensor_suite.tray_phase.noise_std == row["phase_noise"]
        assert u.sensor_suite.drive_power.noise_std == row["power_noise"]
    # a sensors dict changes the level's instruments field by field
    u = make(difficulty="hard", sensors={"tray_phase": {"delay": 0.05}}).unwrapped
    assert u.sensor_suite.tray_phase.delay == 0.05
    assert u.sensor_suite.tray_phase.noise_std == DIFFICULTY["hard"]["phase_noise"]


def test_bad_options_raise_value_error():
    with pytest.raises(ValueError, match="difficulty"):
        gym.make(ID, difficulty="brutal")
    with pytest.raises(ValueError, match="drive_model = 'resonant'"):
        gym.make(ID, scene="periodic")
    with pytest.raises(ValueError, match="velocity_range"):
        ResonantDriveConfig(velocity_range=(0.08, 0.02))
    with pytest.raises(ValueError, match="a_max"):
        ResonantDriveConfig(a_max=0.0)
    with pytest.raises(ValueError, match="drift"):
        ResonantDriveConfig(drift=0.9)
    with pytest.raises(ValueError, match="setpoint_strata"):
        ResonantDriveConfig(setpoint_strata=0)
    with pytest.raises(ValueError, match="drift_direction"):
        ResonantDriveConfig(drift_direction="sideways")
    with pytest.raises(ValueError, match="unknown: 'bogus'"):
        make(task_options=dict(bogus=1))
    with pytest.raises(ValueError, match="setpoint"):
        make().reset(seed=0, options=dict(schedule="constant", setpoint=0.5))
    with pytest.raises(ValueError, match="sensors"):
        make(sensors={"nope": {}})


def test_determinism_and_vector_env_equal_single_env():
    a = rollout(make(), 5, 12)
    b = rollout(make(), 5, 12)
    for x, y in zip(a[1:], b[1:]):
        assert np.array_equal(x[0], y[0]) and x[1:] == y[1:]
    n, seed = 2, 7
    venv = gym.make_vec(ID, num_envs=n, **{**TINY, "max_episode_steps": 20})
    singles = [make() for _ in range(n)]
    obs, _ = venv.reset(seed=seed)
    for i, env in enumerate(singles):
        assert np.array_equal(obs[i], env.reset(seed=seed + i)[0])
    rng = np.random.default_rng(1)
    for t in range(12):
        act = rng.uniform(-1, 1, (n, 2)) * 0.5
        obs, rew, term, trunc, infos = venv.step(act)
        for i, env in enumerate(singles):
            o, r, te, tr, info = env.step(act[i])
            assert np.array_equal(obs[i], o) and rew[i] == r, (t, i)
            assert infos["natural_frequency"][i] == info["natural_frequency"]
    venv.close()


def test_mass_balance_and_reward_terms():
    env = make()
    obs, info = env.reset(seed=2)
    total = info["mass_balance"]["total"]
    act = drive_action(0.4, 100.0, (80.0, 120.0))
    for _ in range(10):
        obs, r, term, trunc, info = env.step(act)
        assert info["mass_balance"]["total"] == pytest.approx(total)
        assert r == pytest.approx(info["reward_tracking"] + info["reward_power"]
                                  + info["reward_action_change"] + info["reward_strike"])
        assert info["reward_tracking"] == pytest.approx(
            -abs(info["conveying_velocity"] - info["setpoint"]) / 0.02)
        assert info["electrical_power"] >= info["drive_power"] - 1e-12


def test_striking_terminates_with_a_penalty():
    env = make(task_options=dict(horizon=1.0, a_max=0.05e-3), max_episode_steps=20)
    env.reset(seed=0, options=dict(disturbances=False))
    full = drive_action(1.0, 100.0, (80.0, 120.0))
    for k in range(20):
        _obs, r, term, trunc, info = env.step(full)
        if term:
            break
    assert term and info["struck"] and info["tray_peak"] > 0.05e-3
    assert info["reward_strike"] == pytest.approx(-3.0 * max(1, 20 - k - 1))
    # under the limit nothing strikes
    env = make(task_options=dict(horizon=1.0))
    env.reset(seed=0, options=dict(disturbances=False))
    for _ in range(10):
        _obs, _r, term, _tr, info = env.step(drive_action(0.1, 100.0, (80.0, 120.0)))
        assert not term and not info["struck"]


def _phases(drift, n=25):
    env = make(task_options=dict(horizon=0.5, drift=drift, sag=0.0), max_episode_steps=n)
    env.reset(seed=4)
    task = env.unwrapped.task
    out = []
    for _ in range(n):
        _o, _r, _te, _tr, info = env.step(drive_action(0.2, 100.0, (80.0, 120.0)))
        out.append((info["tray_phase"], info["natural_frequency"]))
    return np.array(out), task, env.unwrapped.sim


def test_drift_moves_the_measured_resonance():
    still, _t, _s = _phases(0.0)
    drifted, task, sim = _phases(0.4)
    d = task.drift_total
    assert 0.2 <= abs(d) <= 0.4
    k0 = sim.scene.tray_stiffness
    assert sim.world.prm[L.K_TRAY_K] == pytest.approx(k0 * (1 + d) ** 2)
    assert drifted[-1, 1] == pytest.approx(sim.scene.tray_natural_frequency * (1 + d))
    # a stiffer tray (f_n up) lags less at a fixed drive frequency, a softer one more
    change = drifted[-5:, 0].mean() - still[-5:, 0].mean()
    assert abs(change) > 0.3 and math.copysign(1, change) == -math.copysign(1, d)


def test_sag_scales_the_force_gain_and_plant_splits_draw_the_lists():
    env = make(task_options=dict(horizon=1.0, sag=0.1, sag_events=1))
    env.reset(seed=1)
    u = env.unwrapped
    f0 = u.sim.scene.tray_force_gain
    assert u.sim.world.prm[L.K_TRAY_F0] == pytest.approx(f0 * u.task.gain_factor)
    assert 0.9 <= u.task.gain_factor <= 1.1 and u.task.gain_factor != 1.0
    (k_sag, g), = u.task.sags.items()
    for _ in range(k_sag + 1):
        env.step(drive_action(0.1, 100.0, (80.0, 120.0)))
    assert u.sim.world.prm[L.K_TRAY_F0] == pytest.approx(f0 * g)
    env = gym.make(ID, stiffness_scale=100.0, plant_split="train",
                   task_options=dict(horizon=1.0), max_episode_steps=5)
    seen = set()
    for s in range(4):
        env.reset(seed=s)
        sc = env.unwrapped.sim.scene
        assert sc.density in PLANTS["train"]["density"]
        assert sc.tray_quality_factor in PLANTS["train"]["tray_quality_factor"]
        assert sc.tray_natural_frequency in PLANTS["train"]["tray_natural_frequency"]
        seen.add((sc.density, sc.tray_natural_frequency))
    assert len(seen) > 1
    # the vector env batches worlds of one particle count: a plant split keeps it
    venv = gym.make_vec(ID, num_envs=2, stiffness_scale=100.0, n_particles=8, plant_split="train",
                        task_options=dict(horizon=1.0), max_episode_steps=5)
    venv.reset(seed=0)
    venv.step(np.zeros((2, 2)))
    venv.close()


def test_reference_and_oracle_keep_below_the_stops_and_beat_a_dead_drive():
    opts = dict(schedule="constant", setpoint=0.04, disturbances=False)
    keys = ("conveying_velocity", "setpoint", "struck")
    from vibrogym.control import run_episode
    env = make(max_episode_steps=30, difficulty="easy", task_options=dict(horizon=1.5))
    dead = run_episode(env, lambda obs: np.array([-1.0, 0.0]), seed=0, options=opts, record=keys)
    for ctrl in (reference(), oracle()):
        ep = run_episode(env, ctrl, seed=0, options=opts, record=keys)
        assert not ep.info["struck"].any() and ep.steps == 30
        assert ep.episode_return > dead.episode_return
    with pytest.raises(ValueError, match="resonant_drive"):
        ResonantCascade().reset(None, {}, gym.make("vibrogym:VibroConveyor-v0"))


def test_load_change_steps_the_tray_mass_and_books_its_energy():
    """Medium: a load of 0.5 x the bed's mass rides on the tray or not and is toggled once
    within the episode; the tray mass steps by it at that interval, the change of the tray's
    kinetic energy is booked in the energy ledger, and disturbances=False removes it."""
    env = make(difficulty="medium", max_episode_steps=None)
    env.reset(seed=0)
    u = env.unwrapped
    task, world = u.task, u.sim.world
    assert task.load_mass == pytest.approx(0.5 * u.sim.scene.n_particles
                                           * u.sim.scene.particle_mass)
    (k_toggle,) = task.load_toggles
    m_empty = u.sim.scene.tray_mass
    on0 = task.load_on
    assert world.prm[L.K_TRAY_M] == pytest.approx(m_empty + (task.load_mass if on0 else 0.0))
    action = drive_action(0.3, 100.0, (80.0, 120.0))
    for _ in range(k_toggle):
        env.step(action)
    m_before = world.prm[L.K_TRAY_M]
    env.step(action)                                   # interval k_toggle: the load changes
    dm = world.prm[L.K_TRAY_M] - m_before
    assert task.load_on is (not on0)
    assert dm == pytest.approx(-task.load_mass if on0 else task.load_mass)
    # set_load books the tray's kinetic-energy change as energy brought in: -1/2 dm v^2
    e_removed, v, m0 = world.diag[L.D_E_REMOVED], world.drive[L.DR_V], world.prm[L.K_TRAY_M]
    task.set_load(u, not task.load_on)
    dm = world.prm[L.K_TRAY_M] - m0
    assert abs(dm) == pytest.approx(task.load_mass) and v != 0.0
    assert world.diag[L.D_E_REMOVED] - e_removed == pytest.approx(-0.5 * dm * v * v, rel=1e-12)
    env.step(action)                                   # the energy guard stays balanced
    env.reset(seed=0, options={"disturbances": False})       # a fresh episode: no load
    assert u.task.load_toggles == [] and u.sim.world.prm[L.K_TRAY_M] == pytest.approx(m_empty)
    cfg = ResonantDriveConfig(difficulty="easy")
    assert cfg.load_events == 0 and cfg.load_step == 0.0
    with pytest.raises(ValueError, match="load_step"):
        ResonantDriveConfig(load_step=-1.0)


def test_setpoint_strata_cycle_the_bands_and_keep_the_other_draws():
    """With k strata the random schedule's setpoints visit the k bands of velocity_range in a
    permuted order (band index = position mod k); times, drift, sag and load draws are those of
    the plain uniform schedule (strata 1) on the same seed."""
    kw = dict(task_options=dict(horizon=10.0, step_every=(1.0, 2.0)))
    lo, hi = ResonantDriveConfig().velocity_range
    width = (hi - lo) / 3
    for seed in range(5):
        plain = make(**{**kw, "task_options": {**kw["task_options"], "setpoint_strata": 1}})
        strat = make(**{**kw, "task_options": {**kw["task_options"], "setpoint_strata": 3}})
        plain.reset(seed=seed)
        strat.reset(seed=seed)
        tp, ts = plain.unwrapped.task, strat.unwrapped.task
        assert sorted(tp._changes) == sorted(ts._changes) and len(ts._changes) >= 4
        assert (tp.drift_total, tp.gain_factor, tp.sags, tp.load_on, tp.load_toggles) == \
            (ts.drift_total, ts.gain_factor, ts.sags, ts.load_on, ts.load_toggles)
        values_p = [tp.value] + [tp._changes[k] for k in sorted(tp._changes)]
        values_s = [ts.value] + [ts._changes[k] for k in sorted(ts._changes)]
        bands = [int((v - lo) // width) for v in values_s]
        assert sorted(bands[:3]) == [0, 1, 2]                    # a permutation ...
        assert all(b == bands[i % 3] for i, b in enumerate(bands))   # ... repeated
        for vp, vs, b in zip(values_p, values_s, bands):         # same place within the band
            assert (vs - lo - b * width) / width == pytest.approx((vp - lo) / (hi - lo), abs=1e-12)


def test_drift_direction_sets_the_sign_and_keeps_the_other_draws():
    """'down' (default): f_n falls in every episode; 'either': the old random sign, with the
    same magnitude and every other draw unchanged."""
    signs = {"down": set(), "either": set(), "up": set()}
    for seed in range(8):
        tasks = {}
        for direction in signs:
            env = make(task_options=dict(horizon=1.0, step_every=(0.3, 0.5), drift=0.15,
                                         drift_direction=direction))
            env.reset(seed=seed)
            tasks[direction] = env.unwrapped.task
            signs[direction].add(np.sign(tasks[direction].drift_total))
        assert abs(tasks["down"].drift_total) == abs(tasks["either"].drift_total) == \
            abs(tasks["up"].drift_total) > 0
        assert tasks["down"].sags == tasks["either"].sags and \
            tasks["down"].load_toggles == tasks["either"].load_toggles
    assert signs["down"] == {-1.0} and signs["up"] == {1.0} and signs["either"] == {-1.0, 1.0}
