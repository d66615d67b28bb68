"""The Gymnasium environments: API conformance, determinism, actions, tasks, piles, frames.

Small, soft scenes (10 particles, stiffness / 100, 10 ms control interval) keep
this file fast; the physics of the env is the Simulation's, tested elsewhere.
"""
import math
import subprocess
import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest

import vibrogym as vg  # (also registers the envs)
from vibrogym.env import task as core
from vibrogym.env.config import EnvConfig
from vibrogym.env.piles import PILES, geometric_twin
from vibrogym.env.conveyor_env import VibroConveyorEnv
from vibrogym.env.render import FrameRenderer

SMALL = dict(n_particles=10, stiffness_scale=100.0, control_interval=0.01)
# a short recirculating trough with a few particles: discharges within a few steps
SMALL_THROUGHPUT = dict(task="throughput", scene="paper", stiffness_scale=100.0,
                        control_interval=0.02, flat_ratio=0.81,
                        scene_overrides=dict(n_particles=12, trough_length=0.06, fill_width=0.04))
PAPER_POINT = np.array([2 * (1e-4 - 2e-5) / (3e-4 - 2e-5) - 1, 0.5], dtype=np.float32)


def make(**kw):
    return gym.make("VibroConveyor-v0", **{**SMALL, **kw})


def rollout(env, seed, actions, options=None):
    obs, _ = env.reset(seed=seed, options=options)
    out_obs, out_rew = [obs], []
    for a in actions:
        obs, rew, _te, _tr, _info = env.step(a)
        out_obs.append(obs)
        out_rew.append(rew)
    return np.array(out_obs), np.array(out_rew)


@pytest.fixture(scope="module")
def actions():
    return np.random.default_rng(5).uniform(-1, 1, size=(6, 2)).astype(np.float32)


# ------------------------------------------------------------- registration
def test_ids_are_registered_with_entry_point_and_episode_length():
    for env_id, task in (("VibroConveyor-v0", "setpoint"),
                         ("VibroConveyorThroughput-v0", "throughput")):
        spec = gym.spec(env_id)
        assert spec.entry_point == "vibrogym.env.conveyor_env:VibroConveyorEnv"
        assert spec.max_episode_steps == 100
        assert spec.kwargs["task"] == task


def test_make_with_module_prefix_works_in_a_fresh_process_without_import():
    code = ("import sys, gymnasium as gym\n"
            "assert 'vibrogym' not in sys.modules\n"
            "env = gym.make('vibrogym:VibroConveyor-v0', n_particles=8)\n"
            "print(env.spec.id, env.spec.max_episode_steps, env.action_space.shape, "
            "env.observation_space.shape)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["VibroConveyor-v0", "100", "(2,)", "(11,)"]


# ------------------------------------------------------------------ checkers
def test_gymnasium_env_checker_passes_without_warnings():
    from gymnasium.utils.env_checker import check_env
    env = make(render_mode="rgb_array")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        warnings.simplefilter("ignore", vg.PileNotSettledWarning)   # physics, not the API
        check_env(env.unwrapped)
    assert [str(w.message) for w in caught] == []


def test_gymnasium_env_checker_throughput_task():
    """No checker warnings.  The recirculating pile keeps trickling round its re-feeding
    end, so it does not come to rest: that is reported (a RuntimeWarning from settling and
    ``info["settled"]``), not hidden; the checker itself must not warn."""
    from gymnasium.utils.env_checker import check_env
    env = gym.make("VibroConveyorThroughput-v0", **{k: v for k, v in SMALL_THROUGHPUT.items()
                                                     if k != "task"})
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped)
    rest = [w for w in caught if issubclass(w.category, vg.PileNotSettledWarning)]
    assert [str(w.message) for w in caught if w not in rest] == []
    _obs, info = env.reset(seed=0)
    assert isinstance(info["settled"], bool)


def test_sb3_env_checker_passes_without_warnings():
    pytest.importorskip("stable_baselines3")
    from stable_baselines3.common.env_checker import check_env
    env = make(render_mode="rgb_array")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        warnings.simplefilter("ignore", vg.PileNotSettledWarning)   # physics, not the API
        check_env(env)
    assert [str(w.message) for w in caught] == []


def test_spaces():
    env = make()
    assert env.action_space == gym.spaces.Box(-1, 1, (2,), np.float32)
    assert env.observation_space.dtype == np.float32
    assert env.observation_space.shape == (11,)
    assert len(env.unwrapped.obs_names) == 11


# --------------------------------------------------------------- determinism
def test_same_seed_and_actions_give_identical_observations_and_rewards(actions):
    a = rollout(make(setpoint_schedule="random"), 11, actions)
    b_env = make(setpoint_schedule="random")
    rollout(b_env, 3, actions[:2])            # a different history first
    b = rollout(b_env, 11, actions)
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
    assert np.all(np.isfinite(a[0])) and np.all(np.isfinite(a[1]))


def test_different_piles_give_different_observations(actions):
    env = make()
    o0, _ = rollout(env, 0, actions[:1], options={"pile_index": 0})
    o1, _ = rollout(env, 0, actions[:1], options={"pile_index": 1})
    assert not np.array_equal(o0, o1)


def test_reset_reuses_settled_piles():
    env = make(pile_cache_size=2)
    for seed in range(2):
        env.reset(options={"pile_index": seed})
    settles = PILES.settles
    for seed in range(6):
        env.reset(seed=seed)
    assert PILES.settles == settles      # no new pile settled
    sim = env.unwrapped.sim
    assert sim.time == 0.0 and sim.drive[0] == 0.0   # vessel at rest, fresh clock


# ------------------------------------------------------------------- actions
def test_action_map_and_paper_operating_point():
    env = make()
    env.reset(seed=0)
    _o, _r, _te, _tr, info = env.step(PAPER_POINT)
    assert info["amplitude"] == pytest.approx(1e-4, rel=1e-6)
    assert info["frequency"] == pytest.approx(100.0, rel=1e-6)
    a, f, beta = env.unwrapped.sim.drive      # the ramp (5 ms) is over within the 10 ms interval
    assert (a, f, beta) == pytest.approx((1e-4, 100.0, 30.0), rel=1e-9)
    assert not info["action_clipped"] and not info["drive_limited"]
    assert info["acceleration"] == pytest.approx(1e-4 * (2 * math.pi * 100) ** 2)


def test_out_of_range_actions_are_clipped_and_flagged():
    env = make()
    env.reset(seed=0)
    obs, rew, *_rest, info = env.step(np.array([3.0, -7.0], dtype=np.float32))
    assert info["action_clipped"]
    assert info["amplitude"] == pytest.approx(3e-4) and info["frequency"] == pytest.approx(40.0)
    assert np.all(np.isfinite(obs)) and math.isfinite(rew)
    assert obs[9] == pytest.approx(1.0) and obs[10] == pytest.approx(-1.0)


@pytest.mark.parametrize("bad", [[np.nan, 0.0], [0.0, np.inf], [0.0, 0.0, 0.0]])
def test_non_finite_or_misshapen_actions_raise(bad):
    env = make()
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action"):
        env.step(np.array(bad, dtype=np.float32))


def test_drive_limits_scale_the_amplitude_and_are_reported():
    cfg = EnvConfig(max_acceleration=50.0)
    cmd = core.map_action([1.0, 1.0], cfg)
    assert cmd.drive_limited and cmd.amplitude_requested == pytest.approx(3e-4)
    assert cmd.amplitude * (2 * math.pi * 120.0) ** 2 == pytest.approx(50.0)
    cmd = core.map_action([1.0, 1.0], EnvConfig(max_stroke=2e-4))
    assert cmd.drive_limited and cmd.amplitude == pytest.approx(1e-4)
    cmd = core.map_action([-1.0, -1.0], EnvConfig(max_acceleration=50.0, max_stroke=2e-4))
    assert not cmd.drive_limited and cmd.amplitude == pytest.approx(2e-5)


# ----------------------------------------------------------------- bad input
@pytest.mark.parametrize("kwargs, name", [
    (dict(bogus=1), "bogus"),
    (dict(amplitude_range=(3e-4, 1e-4)), "amplitude_range"),
    (dict(frequency_range=(0.0, 10.0)), "frequency_range"),
    (dict(control_interval=-0.1), "control_interval"),
    (dict(control_interval=1e-7), "control_interval"),
    (dict(task="fly"), "task"),
    (dict(fidelity="nope"), "fidelity"),
    (dict(flat_ratio=1.5), "flat_ratio"),
    (dict(n_particles=0), "n_particles"),
    (dict(stiffness_scale=0.0), "stiffness_scale"),
    (dict(setpoint_schedule="sine"), "setpoint_schedule"),
    (dict(max_acceleration=-1.0), "max_acceleration"),
    (dict(randomize={"density": (1, 2)}), "density"),
    (dict(randomize={"flat_ratio": (0.5, 1.2)}), "flat_ratio"),
    (dict(scene="no_such_scene"), "no_such_scene"),
    (dict(render_mode="ansi"), "render_mode"),
    (dict(pile_cache_size=0), "pile_cache_size"),
])
def test_bad_kwargs_raise_value_error_naming_them(kwargs, name):
    with pytest.raises(ValueError, match=name):
        VibroConveyorEnv(**{**SMALL, **kwargs})


def test_bad_reset_options_raise_value_error_naming_them():
    env = make()
    with pytest.raises(ValueError, match="colour"):
        env.reset(options={"colour": "red"})
    with pytest.raises(ValueError, match="flat_ratio"):
        env.reset(options={"flat_ratio": -1.0})
    with pytest.raises(ValueError, match="schedule"):
        env.reset(options={"schedule": "sine"})
    with pytest.raises(ValueError, match="pile_index"):
        env.reset(options={"pile_index": -1})
    with pytest.raises(ValueError, match="pile_index"):
        env.reset(options={"pile_index": 2.5})


def test_throughput_task_rejects_a_periodic_scene():
    with pytest.raises(ValueError, match="scene"):
        VibroConveyorEnv(task="throughput", scene="periodic")


# -------------------------------------------------------------- tasks, rewards
def test_setpoint_reward_terms_and_observation_entries():
    env = make(effort_weight=0.3, setpoint=0.03)
    env.reset(seed=1)
    obs, rew, _te, _tr, info = env.step(PAPER_POINT)
    v, sp = info["conveying_velocity"], info["setpoint"]
    assert sp == 0.03
    assert info["reward_tracking"] == pytest.approx(-abs(v - sp) / 0.05)
    assert info["reward_effort"] == pytest.approx(-0.3 * (1e-4 * 100 / (3e-4 * 120)) ** 2)
    assert rew == pytest.approx(info["reward_tracking"] + info["reward_effort"])
    assert obs[0] == pytest.approx(v / 0.2, rel=1e-6)
    assert obs[1] == pytest.approx(sp / 0.2, rel=1e-6)
    assert obs[2] == pytest.approx((sp - v) / 0.2, rel=1e-5, abs=1e-7)
    assert -1.0 <= obs[7] <= 1.0


def test_interval_velocities_add_up_to_the_total_displacement():
    """Sum of V_m * interval = mean displacement minus the vessel's (telescoping, eq. 15)."""
    env = make()
    env.reset(seed=2)
    sim = env.unwrapped.sim
    x0, X0, t0 = sim.unwrapped_x.copy(), sim.vessel[0], sim.time
    total = 0.0
    t_prev = t0
    for _ in range(5):
        *_, info = env.step(PAPER_POINT)
        total += info["conveying_velocity"] * (info["time"] - t_prev)
        t_prev = info["time"]
    expected = np.mean(sim.unwrapped_x - x0) - (sim.vessel[0] - X0)
    assert total == pytest.approx(expected, rel=1e-9, abs=1e-15)
    assert sim.time > t0


def test_step_and_random_schedules():
    env = make(setpoint_schedule="step", setpoint=0.02, setpoint_step=0.07, setpoint_step_time=0.03)
    _o, info = env.reset(seed=0)
    steps = [env.step(PAPER_POINT) for _ in range(5)]
    # info: the setpoint of the interval just run; obs[1]: the setpoint of the next one
    assert [info["setpoint"]] + [s[4]["setpoint"] for s in steps] == [0.02] * 4 + [0.07] * 2
    assert [s[0][1] for s in steps] == pytest.approx([0.1, 0.1, 0.35, 0.35, 0.35])
    env = make(setpoint_schedule="random", setpoint_switch_time=0.01, setpoint_range=(0.01, 0.05))
    _o, info = env.reset(seed=4)
    seen = [env.step(PAPER_POINT)[4]["setpoint"] for _ in range(5)]
    assert seen[0] == info["setpoint"]
    assert len(set(seen)) == 5 and all(0.01 <= s <= 0.05 for s in seen)
    # reset options override the schedule for that episode only
    _o, info = env.reset(seed=4, options={"schedule": "constant", "setpoint": 0.033})
    assert info["setpoint"] == 0.033 and env.step(PAPER_POINT)[4]["setpoint"] == 0.033
    _o, info = env.reset(seed=4)
    assert info["setpoint"] == seen[0]


def test_throughput_task_counts_discharged_mass():
    env = gym.make("VibroConveyorThroughput-v0", **{k: v for k, v in SMALL_THROUGHPUT.items()
                                                     if k != "task"})
    env.reset(seed=0)
    uw = env.unwrapped
    assert uw.sim.scene.right_end == "recirculate"
    m = uw.sim.scene.particle_mass
    total, t_prev = 0, uw.sim.time
    for _ in range(8):
        obs, rew, _te, _tr, info = env.step(np.array([1.0, 1.0], np.float32))
        total += info["n_discharged"]
        span = info["time"] - t_prev          # the interval in whole DEM steps (~0.02 s)
        t_prev = info["time"]
        assert span == pytest.approx(0.02, rel=0.01)
        assert info["throughput"] == pytest.approx(info["n_discharged"] * m / span, rel=1e-9)
        assert info["reward_throughput"] == pytest.approx(info["throughput"] / uw.scales.throughput)
        assert obs[1] == pytest.approx(info["throughput"] / uw.scales.throughput, rel=1e-5)
        assert info["n_active"] == 12        # recirculated, never lost
    assert total > 0
    assert obs[2] == pytest.approx(total * m / info["time"] / uw.scales.throughput, rel=1e-3)


# ------------------------------------------------------- physical parameters
def test_physical_parameters_per_episode_and_randomised():
    env = make(friction_pw=0.4, randomize={"restitution_pp": (0.5, 0.7), "n_particles": [8, 10]})
    _o, info = env.reset(seed=0)
    assert info["friction_pw"] == 0.4 and 0.5 <= info["restitution_pp"] <= 0.7
    assert info["n_particles"] in (8, 10)
    sim = env.unwrapped.sim
    assert sim.scene.stiffness_pp == pytest.approx(5.8e6 / 100)
    _o, info2 = env.reset(seed=0)
    assert info2 == info                                   # draws follow the seed
    _o, info3 = env.reset(seed=0, options={"flat_ratio": 0.8, "n_particles": 9})
    assert info3["flat_ratio"] == 0.8 and info3["n_particles"] == 9
    assert env.unwrapped.sim.positions.shape == (9, 2)
    _o, info4 = env.reset(seed=0)                          # options last one episode
    assert info4 == info


def test_donor_pile_is_used_for_non_geometric_changes():
    env = make()
    env.reset(seed=0, options={"pile_index": 0})
    before = PILES.settles
    env.reset(seed=0, options={"pile_index": 0, "friction_pp": 0.31})
    assert PILES.settles == before + 1                # one short re-settle, no new fill
    scene = env.unwrapped.sim.scene
    assert geometric_twin(scene, env.unwrapped.scene)


# ------------------------------------------------------------------ rendering
def test_rgb_frames_have_a_fixed_size_and_cover_the_particle_area():
    env = make(render_mode="rgb_array", render_size=(400, 200))
    env.reset(seed=0)
    frames = [env.render()]
    for _ in range(2):
        env.step(PAPER_POINT)
        frames.append(env.render())
    for f in frames:
        assert f.shape == (200, 400, 3) and f.dtype == np.uint8
    sim = env.unwrapped.sim
    ren = env.unwrapped.renderer
    frame = frames[-1]
    # particle pixels = neither background, vessel body nor wall grey (particles are coloured)
    coloured = ~((frame[..., 0] == frame[..., 1]) & (frame[..., 1] == frame[..., 2]))
    rim = np.all(frame == 20, axis=2)
    sc = sim.scene
    # one period [0, L): periodic images fill in exactly what crosses its ends
    c0, c1 = (int(round((x - ren.x_lo) * ren.scale)) for x in (0.0, sc.trough_length))
    area_px = (coloured | rim)[:, c0:c1].sum()
    expected = sc.n_particles * math.pi * sc.major_radius * sc.minor_radius * ren.scale ** 2
    assert area_px == pytest.approx(expected, rel=0.08)


def test_renderer_draws_an_ellipse_with_its_orientation():
    import vibrogym as vg
    sc = vg.load_scene("paper").replace(n_particles=1, flat_ratio=0.5, trough_length=0.05,
                                        fill_width=0.05, right_end="wall")
    sim = vg.Simulation(sc, seed=0, settle=False)
    ren = FrameRenderer(sc, (500, 300))
    for angle, wide in ((0.0, True), (math.pi / 2, False)):
        sim.place([[0.025, 0.02]], angles=[angle])
        img = ren.frame(sim)
        mask = ~((img[..., 0] == img[..., 1]) & (img[..., 1] == img[..., 2])) | np.all(img == 20, 2)
        rows, cols = np.nonzero(mask)
        w, h = np.ptp(cols) + 1, np.ptp(rows) + 1
        assert (w > 1.8 * h) if wide else (h > 1.8 * w)
        assert w * h > 0 and max(w, h) == pytest.approx(2 * sc.major_radius * ren.scale, abs=2)


def test_action_rate_limit_and_action_change_cost():
    """Issue 14.5: each entry moves at most the rate limit per step from the last applied
    action (the episode starts at (-1, -1)); the change cost is -w sum((du/2)^2)/2."""
    env = make(action_rate_limit=0.5, action_change_weight=2.0)
    env.reset(seed=0)
    _o, r, _t, _tr, info = env.step(np.array([1.0, 1.0], dtype=np.float32))
    assert info["rate_limited"]
    assert np.allclose(env.unwrapped.last_action, [-0.5, -0.5])
    assert info["action_change"] == pytest.approx(0.5 * 2 * 0.25 ** 2)
    assert info["reward_action_change"] == pytest.approx(-2.0 * info["action_change"])
    assert r == pytest.approx(info["reward_tracking"] + info["reward_effort"]
                              + info["reward_action_change"])
    _o, _r, _t, _tr, info = env.step(np.array([-0.4, -0.5], dtype=np.float32))
    assert not info["rate_limited"] and np.allclose(env.unwrapped.last_action, [-0.4, -0.5])
    with pytest.raises(ValueError, match="action_rate_limit"):
        make(action_rate_limit=0.0)
    plain = make()
    plain.reset(seed=0)
    assert plain.step(np.array([1.0, 1.0], dtype=np.float32))[4]["reward_action_change"] == 0.0


def test_plant_split_draws_disjoint_shapes_and_rejects_unknown_splits():
    """train / test_interp / test_extrap give the shapes of their table; a pile index >= 100
    (evaluation piles) is accepted; an unknown split is a ValueError naming plant_split."""
    from vibrogym.env.plant_split import SPLITS
    with pytest.raises(ValueError, match="plant_split"):
        make(plant_split="validation")
    seen = {}
    for split in ("train", "test_interp", "test_extrap"):
        env = make(plant_split=split, n_particles=12)
        shapes, frictions, angles = set(), [], []
        for seed in range(4):
            _, info = env.reset(seed=seed, options={"pile_index": 100 + seed % 2})
            shapes.add(info["flat_ratio"])
            frictions.append(info["friction_pw"])
            angles.append(info["trough_angle_deg"])
        seen[split] = shapes
        assert shapes <= set(SPLITS[split]["flat_ratio"])
        if split == "test_extrap":
            assert set(frictions) == {0.35} and set(np.abs(angles)) == {3.0}
        else:
            assert all(0.2 <= f <= 0.3 for f in frictions) and all(abs(a) <= 2 for a in angles)
    assert not (seen["train"] & seen["test_interp"]) and not (seen["train"] & seen["test_extrap"])


def test_explicit_kwargs_win_over_the_plant_split():
    """An env made with friction_pw= and a plant split keeps the user's friction; the split
    still draws the shape and the incline."""
    env = make(plant_split="test_extrap", n_particles=12, friction_pw=0.4)
    _, info = env.reset(seed=0, options={"pile_index": 100})
    assert info["friction_pw"] == 0.4
    assert info["flat_ratio"] == 0.72 and abs(info["trough_angle_deg"]) == 3.0


@pytest.mark.parametrize("env_id", ["VibroFeedRate-v0", "VibroDosing-v0", "VibroResonantDrive-v0",
                                    "VibroSurge-v0"])
def test_task_options_and_difficulty_kwarg_must_agree(env_id):
    """A task_options dict naming another level than difficulty= is a ValueError (no silent
    mix of two levels' disturbances); the same level, or none, is accepted."""
    with pytest.raises(ValueError, match="difficulty"):
        gym.make(env_id, difficulty="easy", task_options={"difficulty": "hard"})
    env = gym.make(env_id, difficulty="easy", task_options={"difficulty": "easy"})
    assert env.unwrapped.cfg.difficulty == "easy"
