"""Nothing lost, nothing stale, nothing silently wrong (issue 12 items 2-4).

Each test here failed on the code before the fix it guards: settling left its gate behind
on an exception and never said when a pile did not rest; the throughput env could not
reset with contact or trough-angle options; ``place`` accepted impossible geometry;
``SimulationUnstable`` suggested a smaller dt when dt was not the cause; ``set_drive``,
``step`` and the env's actions and setpoints took nonsense.
"""
import math
import warnings

import gymnasium as gym
import numpy as np
import pytest

import vibrogym as vg
from vibrogym.dem import layout as L
from vibrogym.env.config import PHYSICAL_PARAMS
from vibrogym.env.registration import ENV_IDS

SOFT = dict(stiffness_pp=5.8e4, stiffness_pw=1.15e5)


def tiny(name="paper", **changes):
    return vg.load_scene(name).replace(**{**SOFT, **changes})


# ----------------------------------------------------------------- 2. settling
def test_settle_removes_its_gate_on_an_exception():
    sim = vg.Simulation(tiny(n_particles=12, trough_length=0.1, fill_width=0.04), settle=False)
    calls = []

    def interrupted(duration, progress=False):
        calls.append(duration)
        assert sim.world.prm[L.K_GATE] == pytest.approx(0.04)     # the gate is up meanwhile
        raise KeyboardInterrupt

    sim.advance = interrupted
    with pytest.raises(KeyboardInterrupt):
        sim.settle()
    assert calls and sim.world.prm[L.K_GATE] == 0.0


def test_a_pile_that_does_not_rest_in_time_is_reported():
    sim = vg.Simulation(tiny(n_particles=12, trough_length=0.1, fill_width=0.04), settle=False)
    with pytest.warns(vg.PileNotSettledWarning, match="did not come to rest"):
        sim.settle(max_time=0.005)
    assert sim.settled is False
    sim.settle()
    assert sim.settled is True


def test_a_scene_that_cannot_rest_is_refused_before_it_runs():
    steep = tiny("periodic", n_particles=8, trough_angle_deg=30.0)   # tan 30 deg > mu_pw 0.25
    with pytest.raises(ValueError, match="trough_angle_deg = 30.0 is invalid"):
        vg.Simulation(steep)
    # the same angle with a wall at the downhill end (alpha > 0: the left end) can rest
    held = tiny(n_particles=8, trough_angle_deg=30.0, left_wall=True)
    assert vg.Simulation(held, settle=False).settled is None


# ------------------------------------------------- 3. reset options on every env
SMALL = {"VibroConveyor-v0": dict(n_particles=8, stiffness_scale=100.0, control_interval=0.02),
         "VibroConveyorThroughput-v0": dict(
             scene="paper", stiffness_scale=100.0, control_interval=0.02, flat_ratio=0.81,
             scene_overrides=dict(n_particles=12, trough_length=0.06, fill_width=0.04)),
         "VibroFeedRate-v0": dict(
             stiffness_scale=100.0, control_interval=0.02,
             scene_overrides=dict(n_particles=16, trough_length=0.06, fill_width=0.06,
                                  gate_height=0.021, gate_x=0.021, hopper_head=0.0)),
         "VibroResonantDrive-v0": dict(n_particles=8, stiffness_scale=100.0, control_interval=0.02,
                                       task_options=dict(horizon=0.5)),
         "VibroDosing-v0": dict(
             stiffness_scale=100.0, control_interval=0.02,
             scene_overrides=dict(n_particles=16, trough_length=0.06, fill_width=0.06,
                                  gate_height=0.021, gate_x=0.021, hopper_head=0.0,
                                  hopper_capacity=8, hopper_fill=8)),
         "VibroDosing-v1": dict(
             stiffness_scale=100.0, control_interval=0.02,
             scene_overrides=dict(n_particles=16, trough_length=0.06, fill_width=0.06,
                                  gate_height=0.021, gate_x=0.021, hopper_head=0.0,
                                  hopper_capacity=8, hopper_fill=8)),
         # the surge task dumps into its own hopper (tests/test_mass_balance.py's tiny surge)
         "VibroSurge-v0": dict(stiffness_scale=100.0, control_interval=0.02,
                               scene_overrides=dict(n_particles=24, hopper_capacity=8),
                               task_options=dict(dump_size=(2, 4), dump_interval=(0.1, 0.3))),
         "VibroSurge-v1": dict(stiffness_scale=100.0, control_interval=0.02,
                               scene_overrides=dict(n_particles=24, hopper_capacity=8),
                               task_options=dict(dump_size=(2, 4), dump_interval=(0.1, 0.3)))}
OPTIONS = dict(flat_ratio=0.64, friction_pp=0.4, friction_pw=0.3, restitution_pp=0.5,
               restitution_pw=0.7, n_particles=10, trough_angle_deg=3.0)
RANDOM = dict(flat_ratio=(0.7, 0.9), friction_pp=(0.4, 0.6), friction_pw=(0.2, 0.3),
              restitution_pp=(0.5, 0.7), restitution_pw=(0.6, 0.8), n_particles=(9, 11),
              trough_angle_deg=(-2.0, 2.0))


def test_every_physical_parameter_has_a_case():
    assert set(OPTIONS) == set(RANDOM) == set(PHYSICAL_PARAMS)
    assert set(SMALL) == set(ENV_IDS)


@pytest.mark.parametrize("env_id", sorted(ENV_IDS))
@pytest.mark.parametrize("name", PHYSICAL_PARAMS)
def test_every_reset_option_works_on_the_single_env(env_id, name):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", vg.PileNotSettledWarning)     # unrested piles are reported
        env = gym.make(env_id, **SMALL[env_id])
        _obs, info = env.reset(seed=0, options={name: OPTIONS[name]})
        assert info[name] == pytest.approx(OPTIONS[name])
        obs, *_ = env.step(env.action_space.sample())
    assert np.all(np.isfinite(obs))


@pytest.mark.parametrize("env_id", sorted(ENV_IDS))
@pytest.mark.parametrize("name", PHYSICAL_PARAMS)
def test_every_randomised_field_works_single_and_vector(env_id, name):
    lo, hi = RANDOM[name]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", vg.PileNotSettledWarning)
        env = gym.make(env_id, randomize={name: RANDOM[name]}, **SMALL[env_id])
        _obs, info = env.reset(seed=1)
        assert lo <= info[name] <= hi
        env.step(env.action_space.sample())
        if name == "n_particles":          # the vector env's worlds share one count
            with pytest.raises(ValueError, match="n_particles"):
                gym.make_vec(env_id, num_envs=2, randomize={name: RANDOM[name]}, **SMALL[env_id])
            return
        venv = gym.make_vec(env_id, num_envs=2, randomize={name: RANDOM[name]}, **SMALL[env_id])
        _obs, infos = venv.reset(seed=1)
        assert all(lo <= v <= hi for v in infos[name])
        obs, *_ = venv.step(venv.action_space.sample())
        venv.close()
    assert np.all(np.isfinite(obs))


# --------------------------------------------------------- 4. errors say what is wrong
@pytest.fixture(scope="module")
def box():
    """A small walled trough, not settled."""
    return tiny(n_particles=2, trough_length=0.1, fill_width=0.1, right_end="wall")


def _place(scene, positions, angles=None):
    sim = vg.Simulation(scene, settle=False)
    sim.place(np.asarray(positions, dtype=float), angles=angles)
    return sim


def test_place_accepts_a_clear_state(box):
    r = box.major_radius
    sim = _place(box, [(0.02, r + 1e-4), (0.05, r + 1e-4)])
    assert np.allclose(sim.positions[:, 0], (0.02, 0.05))


@pytest.mark.parametrize("where,positions,match", [
    ("below the floor", [(0.02, -0.001), (0.05, 0.006)], "centre is below"),
    ("into the floor", [(0.02, 0.002), (0.05, 0.006)], "overlaps it"),
    ("into the left wall", [(0.002, 0.006), (0.05, 0.006)], "left wall"),
    ("into the right wall", [(0.02, 0.006), (0.098, 0.006)], "right wall"),
    ("into each other", [(0.03, 0.0051), (0.036, 0.0051)], "overlaps another particle"),
])
def test_place_refuses_impossible_geometry(box, where, positions, match):
    with pytest.raises(ValueError, match=match):
        _place(box, positions)


def test_unstable_message_blames_dt_only_when_dt_is_the_cause(box):
    r = box.major_radius
    fast = vg.Simulation(box, settle=False)     # default dt, an absurd placed velocity
    fast.place(np.array([(0.02, r + 1e-4), (0.05, r + 1e-4)]),
               velocities=np.array([(0.0, -1e3), (0.0, 0.0)]))
    with pytest.raises(vg.SimulationUnstable, match="the time step is not the cause"):
        fast.advance(0.01)
    coarse = vg.Simulation(box.replace(dt=60 * fast.dt), settle=False)
    coarse.place(np.array([(0.02, r + 1e-4), (0.05, r + 1e-4)]),
                 velocities=np.array([(0.0, -1.0), (0.0, 0.0)]))
    with pytest.raises(vg.SimulationUnstable, match="exceeds the scene's safe step") as info:
        coarse.advance(0.2)
    assert info.value.dt_safe == pytest.approx(fast.dt)


def test_set_drive_refuses_a_frequency_the_step_cannot_resolve(box):
    sim = vg.Simulation(box, settle=False)
    f_max = 1.0 / (10 * sim.dt)
    sim.set_drive(1e-4, 0.99 * f_max)
    with pytest.raises(ValueError, match="frequency = .* is invalid: must be a finite number in"):
        sim.set_drive(1e-4, 1.01 * f_max)


@pytest.mark.parametrize("bad", [2.5, True, -1, "10", None])
def test_step_takes_a_non_negative_integer(box, bad):
    sim = vg.Simulation(box, settle=False)
    with pytest.raises(ValueError, match="n_steps"):
        sim.step(bad)
    assert sim.step(np.int64(3)) == 3


@pytest.mark.parametrize("action", [np.array([1j, 0.0]), np.array([True, False]),
                                    ["a", "b"]])
def test_env_refuses_complex_boolean_or_text_actions(action):
    env = gym.make("VibroConveyor-v0", **SMALL["VibroConveyor-v0"])
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action"):
        env.step(action)


def test_setpoints_outside_the_documented_range_are_refused():
    with pytest.raises(ValueError, match=r"setpoint = 0.5 is invalid: .*setpoint_range"):
        gym.make("VibroConveyor-v0", setpoint=0.5, **SMALL["VibroConveyor-v0"])
    with pytest.raises(ValueError, match="setpoint_step = -0.01 is invalid"):
        gym.make("VibroConveyor-v0", setpoint_schedule="step", setpoint_step=-0.01,
                 **SMALL["VibroConveyor-v0"])
    env = gym.make("VibroConveyor-v0", **SMALL["VibroConveyor-v0"])
    with pytest.raises(ValueError, match="reset option setpoint = 1.0 is invalid"):
        env.reset(seed=0, options={"setpoint": 1.0})
    assert not math.isnan(env.reset(seed=0, options={"setpoint": 0.1})[1]["setpoint"])
