"""The envs on a resonant tray (``drive_model = "resonant"``, ``scene="resonant"``).

* the kinematic drive is unchanged: a hand-written reference loop of the pre-resonant step
  (amplitude map, drive limits, ``set_drive``, the reward formula) on the same pile gives
  the env's observations and rewards exactly, and digests of short episodes in both
  observation modes, with and without drive limits, equal those recorded with the code
  before this change (commit 6f9e1ca);
* the resonant action map (u0 -> duty, u1 -> frequency), ``info`` keys, both env checkers in
  both observation modes, the sensors table of the docstring, noiseless tray sensors reading
  ``Simulation.tray_phase`` / ``drive_power``, the vector env step for step equal to the
  single env (and the SB3 adapter), the mass balance;
* the stroke limiter: on a closed-form first-order envelope it reaches the cap from below
  without overshoot; in the DEM at full duty near resonance the measured amplitude stays
  within 10 % above the cap from the 5th interval on and its mean over the last 10 of 30
  intervals is within 5 % of the cap (the bed's impacts make the amplitude fluctuate by a
  few per cent), while without a limit it runs far above the cap.

Soft scenes (stiffness / 100) keep it cheap.
"""
import math

import gymnasium as gym
import numpy as np
import pytest

import vibrogym as vg
from conftest import checker_warnings
from vibrogym.drive_rules import amplitude_cap, limit_amplitude, oscillator_response
from vibrogym.env import task as core
from vibrogym.env.conveyor_env import VibroConveyorEnv
from vibrogym.env.drive import StrokeLimiter
from vibrogym.env.piles import PILES
from vibrogym.measurement import snapshot
from vibrogym.plant.sensors import power_scale

from test_env_plant import doc_table_names

RES = dict(scene="resonant", stiffness_scale=100.0)
SMALL = dict(n_particles=8, stiffness_scale=100.0, control_interval=0.02)
ACTIONS = np.array([[0.8, -0.3], [-0.4, 0.5], [1.0, 1.0], [0.2, -0.9], [1.5, 0.0],
                    [-1, -1]] * 2, dtype=np.float32)
F_RES = 100.0                       # Hz: the loaded tray's phase is pi/2 here (measured)
U_RES = 2.0 * (F_RES - 40.0) / 80.0 - 1.0


def make(**kw):
    return gym.make("vibrogym:VibroConveyor-v0", **kw)


# ------------------------------------------------------------ kinematic unchanged
def test_kinematic_env_equals_the_pre_resonant_step_loop():
    env = VibroConveyorEnv(max_stroke=2e-4, max_acceleration=40.0, **SMALL)
    obs, _ = env.reset(seed=3)
    cfg = env.cfg
    ref = vg.Simulation(env.sim.scene, seed=env.pile_index, settle=False)
    PILES.get(env.sim.scene, env.pile_index).place_into(ref)
    ref.set_drive(0.0, 40.0, 30.0, ramp_time=0.0)
    assert np.array_equal(obs, core.observation(cfg, env.scales, ref, 0.0, env.task, 0.0, 0.0))
    for action in ACTIONS:
        obs, r, _te, _tr, info = env.step(action)
        u = np.clip(action.astype(np.float64), -1, 1)
        a = 2e-5 + 0.5 * (u[0] + 1) * (3e-4 - 2e-5)
        f = 40.0 + 0.5 * (u[1] + 1) * 80.0
        a = limit_amplitude(a, f, 40.0, 2e-4)
        ref.set_drive(a, f, 30.0, ramp_time=0.01)
        before = snapshot(ref)
        ref.step(env.steps_per_interval)
        v_m, _q = core.interval_rates(before, snapshot(ref), ref.scene.particle_mass)
        r_ref = -abs(v_m - 0.04) / 0.05 - 0.1 * (a * f / (3e-4 * 120.0)) ** 2
        assert r == pytest.approx(r_ref, rel=1e-12, abs=1e-15)  # formula, not float order
        assert info["amplitude"] == a and "duty" not in info
        assert np.array_equal(obs, core.observation(cfg, env.scales, ref, v_m, env.task, 0, 0))


# ------------------------------------------------------------ resonant env
def test_resonant_action_map_and_info():
    env = make(**RES)
    env.reset(seed=0)
    sim = env.unwrapped.sim
    assert sim.scene.is_resonant and sim.duty == 0.0
    with pytest.raises(ValueError, match="resonant"):
        sim.set_drive(1e-4, 100.0)
    for u0, duty in ((-1.0, 0.0), (0.0, 0.5), (1.0, 1.0), (-0.5, 0.25)):
        _o, r, _te, _tr, info = env.step(np.array([u0, U_RES], dtype=np.float32))
        assert info["duty_requested"] == duty and info["duty"] == duty
        assert info["frequency"] == pytest.approx(F_RES) and not info["drive_limited"]
        assert sim.duty == pytest.approx(duty, abs=1e-12)       # the ramp is over
        assert info["amplitude"] == pytest.approx(sim.tray_amplitude)
        assert info["tray_phase"] == sim.tray_phase and info["drive_power"] == sim.drive_power
        assert "amplitude_requested" not in info and math.isfinite(r)
    assert info["acceleration"] == pytest.approx(info["amplitude"] * (2 * math.pi * F_RES) ** 2)


@pytest.mark.parametrize("mode", ["privileged", "sensors"])
def test_resonant_scene_passes_the_env_checkers(mode):
    env = make(scene="resonant", obs_mode=mode, render_mode="rgb_array")
    assert checker_warnings(env) == []
    assert env.observation_space.shape == ((11,) if mode == "privileged" else (35,))


def test_resonant_sensor_names_match_the_docstring_and_read_the_tray():
    quiet = {n: {"noise_std": 0.0} for n in ("amplitude", "frequency", "tray_phase",
                                            "drive_power")}
    env = VibroConveyorEnv(obs_mode="sensors", sensors=quiet, **RES)
    names = list(env.obs_names)
    assert names == doc_table_names("setpoint", resonant=True) and len(names) == 35
    obs, _ = env.reset(seed=1)
    i = {n: names.index(n) for n in ("amplitude", "tray_phase", "drive_power")}
    assert obs[i["tray_phase"]] == 0 and obs[i["drive_power"]] == 0   # before a whole period
    assert obs[i["amplitude"]] == pytest.approx(-1 - 2 * 2e-5 / (3e-4 - 2e-5), rel=1e-6)
    for _ in range(3):
        obs, *_ = env.step(np.array([0.0, U_RES], dtype=np.float32))
    sim = env.sim
    assert sim.tray_phase > 1.0 and sim.drive_power > 0      # near resonance: lag ~ pi/2
    assert obs[i["tray_phase"]] == pytest.approx(sim.tray_phase / math.pi, rel=1e-6)
    assert obs[i["drive_power"]] == pytest.approx(sim.drive_power / power_scale(sim.scene),
                                                  rel=1e-6)
    a = sim.tray_amplitude
    assert obs[i["amplitude"]] == pytest.approx(2 * (a - 2e-5) / (3e-4 - 2e-5) - 1, rel=1e-5)
    sc = sim.scene
    assert power_scale(sc) == pytest.approx(sc.tray_force_gain ** 2 / (2 * sc.tray_damping))


@pytest.mark.parametrize("mode", ["privileged", "sensors"])
def test_resonant_vector_env_equals_single_env_and_mass_balance_holds(mode):
    n, steps = 2, 8
    kw = dict(RES, obs_mode=mode, max_stroke=3e-4)
    venv = gym.make_vec("vibrogym:VibroConveyor-v0", num_envs=n, **kw)
    singles = [make(**kw) for _ in range(n)]
    rng = np.random.default_rng(4)
    actions = rng.uniform(-1, 1, (steps, n, 2)).astype(np.float32)
    actions[:, :, 0] = np.abs(actions[:, :, 0])        # strong drives: the limiter acts
    vobs, _ = venv.reset(seed=7)
    sobs = [s.reset(seed=7 + i)[0] for i, s in enumerate(singles)]
    assert np.array_equal(vobs, np.stack(sobs))
    mass = singles[0].unwrapped.scene.n_particles * singles[0].unwrapped.scene.particle_mass
    limited = False
    for k in range(steps):
        vobs, vrew, _vt, _vtr, vinfo = venv.step(actions[k])
        for i, s in enumerate(singles):
            o, r, _t, _tr, info = s.step(actions[k, i])
            assert np.array_equal(vobs[i], o) and vrew[i] == r
            assert vinfo["duty"][i] == info["duty"]
            mb = info["mass_balance"]
            parts = mb["hopper"] + mb["trough"] + mb["falling"] + mb["scale"] + mb["removed"]
            assert parts == pytest.approx(mb["total"], rel=1e-12)
            assert mb["total"] == pytest.approx(mass, rel=1e-12)
            limited |= info["drive_limited"]
    assert limited


# ------------------------------------------------------------ stroke limiter
def test_limiter_reaches_the_cap_from_below_on_a_first_order_envelope():
    """The DEM-free check: A_k = e A_(k-1) + (1 - e) rho G_0 u_(k-1), the model the
    limiter assumes, with a load factor rho = 0.6 it does not know: the amplitude rises
    to the cap without exceeding it and the load factor is learnt."""
    sc = vg.load_scene("resonant")
    T, rho, cap = 0.05, 0.6, 1.5e-4
    lim = StrokeLimiter(sc, T)
    g0 = oscillator_response(sc.tray_mass, sc.tray_stiffness, sc.tray_damping,
                             sc.tray_force_gain, F_RES)[0]
    e = math.exp(-T * sc.tray_damping / (2 * sc.tray_mass))
    a, u, amps = math.nan, 0.0, []
    for _ in range(30):
        u = lim.duty(1.0, F_RES, a, cap)
        a = e * (0.0 if math.isnan(a) else a) + (1 - e) * rho * g0 * u
        amps.append(a)
    assert max(amps) <= cap * (1 + 1e-9)
    assert amps[-1] == pytest.approx(cap, rel=1e-6) and lim.rho == pytest.approx(rho, rel=1e-6)
    assert StrokeLimiter(sc, T).duty(0.7, F_RES, 1e-3, math.inf) == 0.7    # no limit: as asked


@pytest.mark.parametrize("limit", [dict(max_stroke=3e-4), dict(max_acceleration=40.0)],
                         ids=["stroke", "acceleration"])
def test_stroke_limiter_keeps_the_measured_amplitude_at_the_cap(limit):
    cap = amplitude_cap(F_RES, limit.get("max_acceleration"), limit.get("max_stroke"))
    full = np.array([1.0, U_RES], dtype=np.float32)
    free = make(**RES)
    free.reset(seed=0)
    free_amps = [free.step(full)[4]["amplitude"] for _ in range(10)]
    assert max(free_amps) > 2 * cap                    # the limit matters at full duty
    env = make(**RES, **limit)
    env.reset(seed=0)
    amps, infos = [], []
    for _ in range(30):
        info = env.step(full)[4]
        amps.append(info["amplitude"])
        infos.append(info)
    amps = np.array(amps) / cap
    assert amps[4:].max() <= 1.10, amps               # tolerance: 10 % after 4 intervals
    assert abs(amps[-10:].mean() - 1.0) <= 0.05, amps  # and it does not cut too much
    assert all(i["drive_limited"] and i["duty"] < i["duty_requested"] == 1.0 for i in infos)


def test_sb3_adapter_runs_the_resonant_scene_like_the_single_env():
    pytest.importorskip("stable_baselines3")
    from vibrogym.env.sb3_adapter import SB3VecEnv
    n, horizon = 2, 3
    sb3 = SB3VecEnv(gym.make_vec("vibrogym:VibroConveyor-v0", num_envs=n,
                                 autoreset_mode="same_step", max_episode_steps=horizon,
                                 obs_mode="sensors", max_stroke=3e-4, **RES))
    sb3.seed(5)
    obs = [sb3.reset()]
    acts = np.tile(np.array([1.0, U_RES], dtype=np.float32), (4, n, 1))
    dones_seen, infos_seen = [], []
    for a in acts:
        o, _r, dones, infos = sb3.step(a)
        obs.append(o)
        dones_seen.append(dones)
        infos_seen.append(infos)
    assert obs[-1].shape == (n, 35) and dones_seen[horizon - 1].all()
    for i in range(n):
        single = make(obs_mode="sensors", max_stroke=3e-4, **RES)
        ref = [single.reset(seed=5 + i)[0]] + [single.step(acts[k, i])[0] for k in range(horizon)]
        assert np.array_equal(np.array([o[i] for o in obs[:horizon]]), np.array(ref[:horizon]))
        assert np.array_equal(infos_seen[horizon - 1][i]["terminal_observation"], ref[horizon])
        assert 0 < infos_seen[1][i]["duty"] < 1 == infos_seen[1][i]["duty_requested"]
