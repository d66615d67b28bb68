"""Open-loop policies (agents/open_loop.py): schedules, on a Simulation and on VibroConveyor-v0
(as Controllers in vibrogym.control.run_episode), and the setpoint lookup.

One policy object drives both: on a Simulation the drive in force at the end
of each interval (``sim.drive``) must be the scheduled one; on the env the
drive the env applies (``info["amplitude"]``, ``info["frequency"]``) must equal
the policy's drive to 1e-9 relative (the action is the exact inverse of the
env's linear map).  Scenes are softened 100x (8 particles) so this file is fast.
"""
import math

import gymnasium as gym
import numpy as np
import pytest

import vibrogym as vg
from agents.open_loop import (AmplitudeStaircase, Chirp, ConstantDrive, FrequencyStaircase,
                              OpenLoopRangeWarning, SetpointLookup, drive_to_action)
from vibrogym.control import run_episode
from vibrogym.env import task as core
from vibrogym.env.config import EnvConfig

SOFT = dict(n_particles=8, stiffness_pp=5.8e4, stiffness_pw=1.15e5)
ENV = dict(n_particles=8, stiffness_scale=100.0, control_interval=0.01)


def small_sim(seed=0):
    return vg.Simulation(vg.load_scene("periodic").replace(**SOFT), seed=seed)


# ------------------------------------------------------------- schedules
def test_staircase_levels_change_exactly_every_hold_time():
    pol = AmplitudeStaircase([1e-4, 2e-4, 5e-5], frequency=100.0, hold_time=0.1)
    got = [pol.drive_at(k * 0.05)[0] for k in range(9)]     # 3 * 0.1 etc. carry round-off
    assert got == [1e-4, 1e-4, 2e-4, 2e-4, 5e-5, 5e-5, 5e-5, 5e-5, 5e-5]
    assert pol.drive_at(0.3)[0] == 5e-5 and pol.drive_at(0.1 - 1e-6)[0] == 1e-4
    assert pol.duration == pytest.approx(0.3)
    fs = FrequencyStaircase([60.0, 80.0], amplitude=1e-4, hold_time=0.02, angle_deg=20.0)
    assert [fs.drive_at(k * 0.01) for k in range(5)] == \
        [(1e-4, 60.0, 20.0)] * 2 + [(1e-4, 80.0, 20.0)] * 3
    assert ConstantDrive(1e-4, 100.0).drive_at(12.3) == (1e-4, 100.0, 30.0)


@pytest.mark.parametrize("f0, f1", [(40.0, 120.0), (110.0, 50.0)])
def test_chirp_is_linear_and_monotone(f0, f1):
    ch = Chirp(f0, f1, duration=1.0, amplitude=1e-4)
    t = np.linspace(-0.2, 1.3, 301)
    f = np.array([ch.drive_at(v)[1] for v in t])
    d = np.diff(f) * np.sign(f1 - f0)
    assert np.all(d >= 0)                                    # monotone everywhere
    inside = (t[:-1] >= 0.0) & (t[1:] <= 1.0)
    assert inside.sum() > 100 and np.all(d[inside] > 0)      # strictly inside the sweep
    assert f[0] == f0 and f[-1] == f1                        # holds at both ends
    assert ch.drive_at(0.25)[1] == pytest.approx(f0 + 0.25 * (f1 - f0), rel=1e-12)


def test_invalid_policies_raise_naming_the_field():
    for make, word in [(lambda: ConstantDrive(-1e-4, 100.0), "amplitude"),
                       (lambda: ConstantDrive(1e-4, 0.0), "frequency"),
                       (lambda: ConstantDrive(1e-4, 100.0, angle_deg=95), "angle_deg"),
                       (lambda: AmplitudeStaircase([], 100.0, 0.1), "amplitudes"),
                       (lambda: AmplitudeStaircase([1e-4, math.nan], 100.0, 0.1), "amplitudes[1]"),
                       (lambda: FrequencyStaircase([50.0], 1e-4, 0.0), "hold_time"),
                       (lambda: Chirp(40.0, 120.0, -1.0, 1e-4), "duration")]:
        with pytest.raises(ValueError, match=word.replace("[", r"\[").replace("]", r"\]")):
            make()
    with pytest.raises(ValueError, match="duration"):
        ConstantDrive(1e-4, 100.0).run(small_sim())          # no natural end: say how long


def test_drive_to_action_inverts_the_env_map():
    cfg = EnvConfig()
    rng = np.random.default_rng(3)
    for a, f in zip(rng.uniform(2e-5, 3e-4, 20), rng.uniform(40.0, 120.0, 20)):
        u, ok = drive_to_action(a, f, cfg.amplitude_range, cfg.frequency_range)
        cmd = core.map_action(u, cfg)
        assert ok and not cmd.action_clipped
        assert cmd.amplitude == pytest.approx(a, rel=1e-12)
        assert cmd.frequency == pytest.approx(f, rel=1e-12)


# ------------------------------------------------------------ Simulation
def test_staircase_on_a_simulation_sets_the_scheduled_drive_each_interval():
    sim = small_sim()
    pol = AmplitudeStaircase([5e-5, 1e-4, 2e-4], frequency=100.0, hold_time=0.04, angle_deg=30.0)
    t0 = sim.time
    rec = pol.run(sim, interval=0.02)
    assert len(rec) == 6
    np.testing.assert_allclose(rec.times, 0.02 * np.arange(6), rtol=0, atol=1e-15)
    np.testing.assert_array_equal(rec.drives[:, 0], [5e-5, 5e-5, 1e-4, 1e-4, 2e-4, 2e-4])
    np.testing.assert_array_equal(rec.drives[:, 1], 100.0)
    # the drive in force at each interval's end is the scheduled one (ramp 0.01 s < 0.02 s)
    np.testing.assert_allclose(rec.applied[:, :2], rec.drives[:, :2], rtol=1e-12, atol=0)
    np.testing.assert_allclose(rec.applied[:, 2], 30.0, rtol=0, atol=1e-9)
    steps = int(round(0.02 / sim.dt))
    np.testing.assert_allclose(rec.sim_times, t0 + steps * sim.dt * np.arange(6), rtol=1e-12)
    assert np.all(np.isfinite(rec.conveying_velocity)) and np.all(rec.n_discharged == 0)
    assert sim.drive[0] == pytest.approx(2e-4, rel=1e-12)


def test_frequency_staircase_and_chirp_on_a_simulation():
    sim = small_sim()
    rec = FrequencyStaircase([60.0, 90.0], amplitude=1e-4, hold_time=0.02,
                             angle_deg=25.0).run(sim, interval=0.01)
    np.testing.assert_allclose(rec.applied[:, 1], [60.0, 60.0, 90.0, 90.0], rtol=1e-12)
    np.testing.assert_allclose(rec.applied[:, 2], 25.0, atol=1e-9)
    rec = Chirp(80.0, 120.0, duration=0.1, amplitude=1e-4, angle_deg=25.0).run(sim, interval=0.01)
    assert len(rec) == 10 and np.all(np.diff(rec.applied[:, 1]) > 0)   # monotone on the sim too
    np.testing.assert_allclose(rec.applied[:, 1], 80.0 + 400.0 * rec.times, rtol=1e-12)


# -------------------------------------------------------------------- env
RECORD = ("amplitude", "frequency", "conveying_velocity")


def scheduled(pol, ep, interval):
    """(n, 2) scheduled (a, f) of each step of the episode."""
    return np.array([pol.drive_at(k * interval)[:2] for k in range(ep.steps)])


def applied(ep):
    return np.column_stack([ep.info["amplitude"], ep.info["frequency"]])


def test_the_same_policy_object_drives_the_env():
    pol = AmplitudeStaircase([5e-5, 1e-4, 2e-4], frequency=100.0, hold_time=0.02)
    env = gym.make("vibrogym:VibroConveyor-v0", **ENV)
    ep = run_episode(env, pol, seed=0, max_steps=pol.intervals(0.01), record=RECORD)
    assert ep.steps == 6 and not ep.truncated
    np.testing.assert_array_equal(scheduled(pol, ep, 0.01)[:, 0],
                                  [5e-5, 5e-5, 1e-4, 1e-4, 2e-4, 2e-4])
    np.testing.assert_allclose(applied(ep), scheduled(pol, ep, 0.01), rtol=1e-9, atol=0)
    # by hand: the Controller protocol gives action_at(k * interval) at step k
    obs, info = env.reset(seed=1)
    pol.reset(obs, info, env)
    for k in range(3):
        u = pol.act(obs, info)
        np.testing.assert_array_equal(u, pol.action_at(k * 0.01))
        obs, _r, _te, _tr, info = env.step(u)
        a, f, _b = pol.drive_at(k * 0.01)
        assert not info["action_clipped"] and not pol.out_of_range
        assert info["amplitude"] == pytest.approx(a, rel=1e-9)
        assert info["frequency"] == pytest.approx(f, rel=1e-9)
        # the Simulation underneath runs the same drive the policy's run() would set
        assert env.unwrapped.sim.drive[0] == pytest.approx(a, rel=1e-9)
    # a reset restarts the schedule's clock
    pol.reset(*env.reset(seed=1), env)
    assert pol.time == 0.0
    chirp = Chirp(45.0, 115.0, duration=0.05, amplitude=2.5e-4)
    ep = run_episode(env, chirp, seed=0, max_steps=chirp.intervals(0.01), record=RECORD)
    np.testing.assert_allclose(applied(ep), scheduled(chirp, ep, 0.01), rtol=1e-9, atol=0)
    assert np.all(np.diff(ep.info["frequency"]) > 0)
    env.close()


def test_unreachable_drive_warns_and_clips_and_angle_must_match():
    env = gym.make("vibrogym:VibroConveyor-v0", **ENV)
    obs, info = env.reset(seed=0)
    pol = ConstantDrive(5e-4, 100.0)                     # above amplitude_range[1] = 3e-4
    pol.reset(obs, info, env)
    with pytest.warns(OpenLoopRangeWarning, match="amplitude_range"):
        u = pol.act(obs, info)
    assert u[0] == 1.0 and pol.out_of_range and pol.n_out_of_range == 1
    _obs, _r, _te, _tr, info = env.step(u)
    assert info["amplitude"] == pytest.approx(3e-4, rel=1e-12)
    with pytest.raises(ValueError, match="angle_deg"):
        run_episode(env, ConstantDrive(1e-4, 100.0, angle_deg=45.0), seed=0, max_steps=1)
    env45 = gym.make("vibrogym:VibroConveyor-v0", angle_deg=45.0, **ENV)
    ep = run_episode(env45, ConstantDrive(1e-4, 100.0, angle_deg=45.0), seed=0, max_steps=1,
                     record=RECORD)
    assert ep.info["amplitude"][0] == pytest.approx(1e-4, rel=1e-9)
    assert env45.unwrapped.sim.drive[2] == pytest.approx(45.0, abs=1e-9)


def test_setpoint_lookup_inverts_its_table_and_follows_the_announced_setpoint():
    lookup = SetpointLookup([1e-4, 2e-4, 3e-4], [0.02, 0.05, 0.04], frequency=100.0)
    np.testing.assert_allclose(lookup.velocities, [0.02, 0.05, 0.05])   # made monotone
    assert lookup.amplitude_for(0.035) == pytest.approx(1.5e-4, rel=1e-12)
    with pytest.warns(OpenLoopRangeWarning, match="outside the swept"):
        assert lookup.amplitude_for(0.2) == 3e-4          # the end of the sweep
    with pytest.raises(ValueError, match="amplitudes"):
        SetpointLookup([2e-4, 1e-4], [0.01, 0.02])
    env = gym.make("vibrogym:VibroConveyor-v0", setpoint_schedule="step", setpoint=0.03,
                   setpoint_step=0.045, setpoint_step_time=0.02, **ENV)
    ep = run_episode(env, lookup, seed=0, max_steps=4, record=("amplitude", "setpoint"))
    np.testing.assert_allclose(ep.info["setpoint"], [0.03, 0.03, 0.045, 0.045])
    np.testing.assert_allclose(ep.info["amplitude"], [lookup.amplitude_for(s)
                                                      for s in ep.info["setpoint"]], rtol=1e-6)
    tenv = gym.make("vibrogym:VibroConveyorThroughput-v0", n_particles=8)
    with pytest.raises(ValueError, match="setpoint"):
        lookup.reset(np.zeros(11), {}, tenv)             # no setpoint to look up
