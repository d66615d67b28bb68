"""VibroFeedRate-v0 (vibrogym.env.feed_rate): API, events, vector env, determinism, mass
balance, and the reference PI against a constant drive, on a tiny soft feeder."""

import gymnasium as gym
import numpy as np
import pytest

import vibrogym  # noqa: F401  (registers the ids)
from conftest import checker_warnings
from vibrogym.dem import layout as L
from vibrogym.env.feed_rate import DIFFICULTY, FeedRateConfig
from agents.feed_rate_pi import FeedRatePI
from agents.feed_rate_reference import FeedRateOracle, FeedRateReference, warp_lookup
from agents.open_loop import drive_to_action
from vibrogym.benchmark import METRICS, REFERENCES, RESET_OPTIONS
from vibrogym.control import run_episode
from vibrogym.env.feed_rate import flow_metrics
from vibrogym.env.piles import PILES

ID = "vibrogym:VibroFeedRate-v0"
# a tiny soft feeder: 60 particles, a 0.1 m trough; events squeezed into 2 s
TINY = dict(stiffness_scale=100.0, control_interval=0.05,
            scene_overrides=dict(n_particles=60, trough_length=0.1),
            feed_rate=dict(horizon=2.0, step_every=(0.5, 1.0), lot_changes=1, blockages=1,
                           tares=1, blockage_duration=0.3))


def make(**kw):
    return gym.make(ID, **{**TINY, "max_episode_steps": 40, **kw})


def rollout(env, seed, n, rng_seed=0):
    rng = np.random.default_rng(rng_seed)
    obs, info = env.reset(seed=seed)
    out = [obs]
    for _ in range(n):
        obs, r, term, trunc, info = env.step(rng.uniform(-1, 1, 2))
        out.append((obs, r, info["mass_flow"], info["setpoint"]))
    return out


def test_registration_and_spaces():
    spec = gym.spec("VibroFeedRate-v0")
    assert spec.max_episode_steps == 600
    assert spec.kwargs["control_interval"] == 0.05
    ref = REFERENCES.get(("VibroFeedRate-v0", "medium", "test_interp"))   # J_ref, J_random
    if ref is None:
        assert spec.reward_threshold is None
    else:
        assert spec.reward_threshold == pytest.approx(ref[0])
    env = make()
    u = env.unwrapped
    assert u.cfg.obs_mode == "sensors" and u.cfg.difficulty == "medium"
    assert "setpoint" in u.obs_names and "scale_history_9" in u.obs_names
    assert env.observation_space.shape == (31,)
    priv = make(obs_mode="privileged").unwrapped
    assert priv.obs_names[1:3] == ("setpoint", "mass_flow")


def test_env_checkers():
    env = make()
    assert checker_warnings(env) == []


def test_difficulty_table_sets_scale_and_events():
    for level, row in DIFFICULTY.items():
        u = gym.make(ID, difficulty=level, **{k: v for k, v in TINY.items()
                                               if k != "feed_rate"}).unwrapped
        assert u.scale_config.time_constant == row["scale_tau"]
        assert u.scale_config.noise_std == row["scale_noise"]
        assert u.cfg.feed_rate.lot_changes == row["lot_changes"]
    hard = gym.make(ID, difficulty="hard", scale=dict(noise_std=0.0)).unwrapped.scale_config
    assert (hard.time_constant, hard.noise_std) == (0.2, 0.0)
    with pytest.raises(ValueError, match="difficulty"):
        gym.make(ID, difficulty="brutal")
    with pytest.raises(ValueError, match="difficulty"):
        gym.make("vibrogym:VibroConveyor-v0", difficulty="easy")
    with pytest.raises(ValueError, match="right_end = 'open'"):
        gym.make(ID, scene="periodic")
    with pytest.raises(ValueError, match="flow_range"):
        FeedRateConfig(flow_range=(0.1, 0.05))


def test_events_change_the_running_plant_and_mass_balance_holds():
    env = make()
    obs, info = env.reset(seed=3)
    u = env.unwrapped
    task = u.task
    kinds = {kind for evs in task.events.values() for kind, _ in evs}
    assert kinds == {"lot", "block", "unblock", "tare"}
    mu0, i0 = task.nominal[L.K_MU_PW], task.nominal[L.K_INLET_INTERVAL]
    seen = set()
    removed_before = 0.0
    for k in range(40):
        events = {kind for kind, _ in task.events.get(task.k, ())}
        obs, r, term, trunc, info = env.step(np.array([0.2, 0.5]))
        mb = info["mass_balance"]
        parts = mb["hopper"] + mb["trough"] + mb["falling"] + mb["scale"] + mb["removed"]
        assert parts == pytest.approx(mb["total"], rel=1e-12)
        if "lot" in events:
            assert u.sim.world.prm[L.K_MU_PW] != mu0 and info["lot"] == 1
        if "block" in events:
            assert u.sim.world.prm[L.K_INLET_INTERVAL] > i0 and info["supply"] < 1
        if "unblock" in events:
            assert u.sim.world.prm[L.K_INLET_INTERVAL] == i0 and info["supply"] == np.inf
        if "tare" in events:
            assert info["tared"] and mb["removed"] > removed_before
        removed_before = mb["removed"]
        seen |= events
        # the true flow is the mass discharged over the last second
        assert r == pytest.approx(-abs(info["mass_flow"] - info["setpoint"]) / 0.1
                                  + info["reward_effort"] + info["reward_action_change"])
    assert seen == kinds
    assert u.sim.scene.friction_pw == pytest.approx(mu0)     # the scene stays nominal


def test_determinism_and_vector_env_equal_single_env():
    a = rollout(make(), 5, 25)
    b = rollout(make(), 5, 25)
    for x, y in zip(a[1:], b[1:]):
        assert np.array_equal(x[0], y[0]) and x[1:] == y[1:]
    n, seed = 2, 7
    venv = gym.make_vec(ID, num_envs=n, **{**TINY, "max_episode_steps": 40})
    singles = [make() for _ in range(n)]
    obs, _ = venv.reset(seed=seed)
    for i, env in enumerate(singles):
        assert np.array_equal(obs[i], env.reset(seed=seed + i)[0])
    rng = np.random.default_rng(1)
    for t in range(25):
        act = rng.uniform(-1, 1, (n, 2))
        obs, rew, term, trunc, infos = venv.step(act)
        for i, env in enumerate(singles):
            o, r, te, tr, info = env.step(act[i])
            assert np.array_equal(obs[i], o) and rew[i] == r, (t, i)
            assert infos["mass_flow"][i] == info["mass_flow"]
    venv.close()


def test_reference_pi_tracks_a_step_better_than_a_constant_drive():
    opts = dict(schedule="step", setpoint=0.05, setpoint_step=0.1, setpoint_step_time=3.0,
                disturbances=False)
    env = make(max_episode_steps=120, difficulty="easy", feed_rate=dict(horizon=6.0))
    from vibrogym.control import run_episode
    cfg = env.unwrapped.cfg
    ref = FeedRatePI()
    a_const = float(np.interp(0.06, ref.lookup_q, ref.lookup_a))   # the mean setpoint's lookup
    act, _ = drive_to_action(a_const, 100.0, cfg.amplitude_range, cfg.frequency_range)
    keys = ("mass_flow", "setpoint")
    const = run_episode(env, lambda obs: act, seed=0, options=opts, record=keys)
    pi = run_episode(env, FeedRatePI(), seed=0, options=opts, record=keys)

    def mae(ep, k0):            # mean |Q_true - Q*| (kg/s) from step k0 on
        return float(np.mean(np.abs(ep.info["mass_flow"] - ep.info["setpoint"])[k0:]))
    print(f"const a={a_const:.3g} return {const.episode_return:.2f} MAE(t>=4s) "
          f"{mae(const, 80) * 1e3:.1f} g/s; PI return {pi.episode_return:.2f} "
          f"MAE(t>=4s) {mae(pi, 80) * 1e3:.1f} g/s")
    assert pi.episode_return > const.episode_return
    assert mae(pi, 80) < mae(const, 80)


def test_flow_metrics_on_a_hand_made_episode():
    """10 s at 50 g/s (start-up 2 s, catches +-10 %), then 10 s at 100 g/s (3 s at 70 g/s,
    then 102 g/s): every metric follows from the construction."""
    t = (np.arange(200) + 1) * 0.1
    sp = np.where(t <= 10.0 + 1e-9, 0.05, 0.10)
    q = np.where(t <= 2.0 + 1e-9, 0.0, 0.05)
    for sec, v in zip((6, 7, 8, 9), (0.055, 0.055, 0.045, 0.045)):
        q[sec * 10 - 1] = v                     # the catches of whole seconds 6 .. 9
    q[100:130] = 0.07
    q[130:] = 0.102
    m1 = flow_metrics(q, sp, t, catch_seconds=1)
    # 1 s catches held: 6 .. 10 s (0.055, 0.055, 0.045, 0.045, 0.05; mean 0.05) and 16 .. 20 s
    # (all 0.102): relative deviations +-0.1 four times, zero six times
    assert m1["repeatability"] == pytest.approx(200 * np.sqrt(4 * 0.01 / 10))
    m = flow_metrics(q, sp, t)          # the default 2 s catches
    # 2 s catches: 6-7 s 0.055, 8-9 s 0.045 (10 s left over), 16-17 and 18-19 s 0.102:
    # deviations +-0.1 and 0, 0
    assert m["repeatability"] == pytest.approx(200 * np.sqrt(2 * 0.01 / 4))
    assert m1["linearity"] == pytest.approx(m["linearity"])
    assert m["linearity"] == pytest.approx(100 * 0.002 / 0.15)
    assert m["settling_time"] == pytest.approx(3.1)          # 102 g/s from the step at 13.1 s
    assert m["startup_time"] == pytest.approx(2.1)
    err = (20 * 0.05 + 4 * 0.005 + 30 * 0.03 + 70 * 0.002) / 200
    assert m["tracking_error"] == pytest.approx(err)
    # registered for the benchmark, with the keys it needs and the held-out piles
    assert set(METRICS["VibroFeedRate-v0"].record) >= {"mass_flow", "setpoint", "time"}
    assert RESET_OPTIONS["VibroFeedRate-v0"](5) == {"pile_index": 101}


def test_plant_split_draws_plants_and_settles_once_per_shape():
    env = make(plant_split="train")
    before = PILES.settles
    shapes, frictions = set(), set()
    for seed in range(6):
        obs, info = env.reset(seed=seed, options={"pile_index": 0})
        shapes.add(info["flat_ratio"])
        frictions.add(info["friction_pw"])
        assert env.unwrapped.sim.world.prm[L.K_MU_PW] == pytest.approx(info["friction_pw"])
    assert shapes <= {0.81, 0.9} and len(frictions) == 6
    assert all(0.2 <= f <= 0.3 for f in frictions)
    assert PILES.settles - before <= len(shapes)         # one pile per shape, not per plant
    n = PILES.settles
    for seed in range(6):
        env.reset(seed=seed, options={"pile_index": 0})
    assert PILES.settles == n


def test_warp_lookup_goes_through_the_measured_points():
    q, a = np.array([0.01, 0.05, 0.1, 0.15]), np.array([4e-5, 6e-5, 1e-4, 1.5e-4])
    points = [(7e-5, 0.05), (1.3e-4, 0.1)]       # the true plant needs more amplitude
    wq, wa = warp_lookup(q, a, points)
    for amp, flow in points:
        assert np.interp(flow, wq, wa) == pytest.approx(amp)
    assert np.all(np.diff(wa) > 0)
    nq, na = warp_lookup(q, a, [(7e-5, 0.1), (1.3e-4, 0.05)])    # falling: nominal kept
    assert np.array_equal(na, a)


@pytest.mark.parametrize("split", [None, "test_interp"])
def test_reference_and_oracle_beat_a_constant_drive(split):
    """On the nominal plant and on a held-out plant, with a lot change, a blockage and a
    tare: the reference and the oracle (lookup measured on copies of the true plant, one
    per material) follow a setpoint step that a constant drive (at the nominal lookup of
    the range's low end) misses."""
    opts = dict(schedule="step", setpoint=0.05, setpoint_step=0.1, setpoint_step_time=3.0)
    env = make(max_episode_steps=120, plant_split=split,
               feed_rate=dict(horizon=6.0, lot_changes=1, blockages=1, tares=1,
                              blockage_duration=0.3))
    cfg = env.unwrapped.cfg
    ref = FeedRateReference()
    a_const = float(np.interp(0.03, ref.lookup_q, ref.lookup_a))
    act, _ = drive_to_action(a_const, 100.0, cfg.amplitude_range, cfg.frequency_range)
    keys = ("mass_flow", "setpoint", "lot")
    const = run_episode(env, lambda obs: act, seed=2, options=opts, record=keys)
    oracle = FeedRateOracle(measure_time=3.0, measure_from=1.5)
    eps = {name: run_episode(env, ctrl, seed=2, options=opts, record=keys)
           for name, ctrl in (("reference", ref), ("oracle", oracle))}
    assert len(oracle.lookups) == 2 and oracle.measured_flows.shape == (2, 2)
    assert np.all(oracle.measured_flows > 0)
    assert oracle.lot == eps["oracle"].info["lot"][-1] == 1      # switched to the lot's lookup

    def mae(ep, k0=60):
        return float(np.mean(np.abs(ep.info["mass_flow"] - ep.info["setpoint"])[k0:]))
    print(split, {k: (round(e.episode_return, 2), round(mae(e) * 1e3, 1)) for k, e in
                  {"constant": const, **eps}.items()})
    for ep in eps.values():
        assert ep.episode_return > const.episode_return
        assert mae(ep) < mae(const)


def test_flow_estimate_counts_real_tares_not_scale_noise():
    """FeedRatePI.measure on a synthetic scale: 100 g/s for 10 s with a tare at 5 s, read with
    2 g (sd) white noise every 0.05 s.  The one tare is found (the cumulative mass stays
    continuous, so the 1 s least-squares flow stays at 100 g/s within 5 g/s after it); noise
    drops of several grams are not tares (an absolute 3 g test alone fakes them)."""
    from collections import deque

    def estimator(**kw):
        pi = FeedRatePI(**kw)
        pi.dt, pi.offset, pi.tares, pi.started, pi.last_reading = 0.05, 0.0, 0, False, 0.0
        pi.flow = 0.0
        pi.mass = deque([0.0], maxlen=21)
        return pi

    rng = np.random.default_rng(3)
    t = np.arange(1, 201) * 0.05
    landed = 0.1 * np.where(t < 5.0, t, t - 5.0)             # tared at 5 s
    readings = landed + rng.normal(0.0, 2e-3, t.size)
    pi, naive = estimator(), estimator(tare_fraction=0.0)
    flows = []
    for w in readings:
        pi.measure({"scale_reading": w})
        naive.measure({"scale_reading": w})
        flows.append(pi.flow)
    assert pi.tares == 1
    assert naive.tares > 1                                   # the absolute test alone
    after = np.asarray(flows)[(t > 6.5)]
    assert np.all(np.abs(after - 0.1) < 5e-3)
    with pytest.raises(ValueError, match="tare_fraction"):
        FeedRatePI(tare_fraction=1.0)
