"""PI controller: SIMC tuning, FOPDT identification, anti-windup, limits, and closed loop."""
import math

import gymnasium as gym
import numpy as np
import pytest

import vibrogym  # noqa: F401  (registers the envs)
from agents.open_loop import ConstantDrive
from agents.pi_controller import FOPDT, PIController, identify_fopdt, simc_gains, tune_on_env
from vibrogym.control import run_episode


def test_simc_gains_follow_skogestad_rules():
    kc, tau_i = simc_gains(FOPDT(gain=2.0, time_constant=1.0, dead_time=0.5), interval=0.1)
    assert kc == pytest.approx(1.0 / (2.0 * (0.5 + 0.5)))      # tau / (K (tau_c + theta))
    assert tau_i == pytest.approx(1.0)                          # min(tau, 4 (tau_c + theta))
    with pytest.raises(ValueError, match="model"):
        simc_gains(FOPDT(-1.0, 1.0, 0.0), 0.1)


def test_fopdt_identification_recovers_a_known_model():
    interval, k_step, gain, tau, theta = 0.05, 20, 400.0, 0.3, 0.1
    a0, a1 = 5e-5, 1e-4
    v = []
    for k in range(80):        # interval averages of the exact FOPDT step response
        t0, t1 = (k - k_step) * interval, (k - k_step + 1) * interval
        ts = np.linspace(t0, t1, 201)
        resp = np.where(ts > theta, 1.0 - np.exp(-(ts - theta) / tau), 0.0)
        v.append(gain * a0 + gain * (a1 - a0) * resp.mean())
    model = identify_fopdt(v, interval, k_step, a0, a1)
    assert model.gain == pytest.approx(gain, rel=0.02)
    assert abs(model.dead_time - theta) <= interval
    assert abs(model.time_constant - tau) <= interval


def test_anti_windup_and_drive_limits():
    pi = PIController(kc=1e-3, tau_i=0.05, frequency=100.0, interval=0.05,
                      initial_amplitude=1e-4, max_acceleration=60.0)
    a_cap = 60.0 / (2 * math.pi * 100.0) ** 2           # 152 um, below the range's 300 um
    for _ in range(50):                                  # unreachable setpoint: saturate
        a = pi.update(setpoint=1.0, measured=0.05)
    assert a == pytest.approx(a_cap) and pi.saturated
    a = pi.update(setpoint=0.0, measured=0.05)           # leaves saturation at once
    assert a < a_cap


def test_pi_binds_to_the_env_and_updates_on_the_measured_velocity():
    """reset(obs, info, env) takes the env's interval, ranges and limits; the first act only
    applies the initial amplitude, each later one is update(announced setpoint, last V_m)."""
    env = gym.make("vibrogym:VibroConveyor-v0", n_particles=8, stiffness_scale=100.0,
                   control_interval=0.01, amplitude_range=(1e-5, 2e-4), max_stroke=3e-4)
    pi = PIController(kc=1e-3, tau_i=0.05, frequency=100.0, initial_amplitude=6e-5)
    twin = PIController(kc=1e-3, tau_i=0.05, frequency=100.0, interval=0.01,
                        amplitude_range=(1e-5, 2e-4), initial_amplitude=6e-5, max_stroke=3e-4)
    ep = run_episode(env, pi, seed=0, max_steps=4,
                     record=("amplitude", "conveying_velocity", "setpoint"))
    assert pi.interval == 0.01 and pi.amplitude_range == (1e-5, 2e-4) and pi.max_stroke == 3e-4
    want = [twin.amplitude]
    for v, sp in zip(ep.info["conveying_velocity"][:-1], ep.info["setpoint"][1:]):
        want.append(twin.update(sp, v))
    np.testing.assert_allclose(ep.info["amplitude"], want, rtol=1e-6)
    tenv = gym.make("vibrogym:VibroConveyorThroughput-v0", n_particles=8)
    with pytest.raises(ValueError, match="setpoint"):
        pi.reset(np.zeros(11), {}, tenv)


def test_pi_tracks_a_setpoint_step_better_than_the_fixed_drive():
    kw = dict(n_particles=12, fidelity="fast", setpoint_schedule="step")
    env = gym.make("vibrogym:VibroConveyor-v0", **kw)
    model, kc, tau_i = tune_on_env(env, 6e-5, 1.2e-4, 100.0)
    assert model.gain > 0
    pi = PIController(kc, tau_i, 100.0, initial_amplitude=6e-5)
    keys = ("time", "conveying_velocity", "setpoint", "amplitude")
    ep = run_episode(env, pi, seed=1, record=keys)
    t, vm, sp, amp = (ep.info[k] for k in keys)
    late = t > 1.0
    pi_error = np.mean(np.abs(vm[late] - sp[late]) / sp[late])
    # the fixed drive that holds the first setpoint (PI's mean amplitude before the step)
    fixed_amp = float(np.mean(amp[(t > 1.0) & (t < 2.5)]))
    fixed = run_episode(env, ConstantDrive(fixed_amp, 100.0), seed=1,
                        record=("conveying_velocity",)).info["conveying_velocity"]
    fixed_error = np.mean(np.abs(fixed[late] - sp[late]) / sp[late])
    assert pi_error < 0.15
    assert pi_error < 0.5 * fixed_error
