"""VibroDosing-v0 (vibrogym.env.dosing): API, the OIML R 61 tolerance, the fill-close rule,
determinism, vector env, mass balance, reward at a close and bad options, on a tiny soft
doser; the reference controller against the naive cut on the same plant."""

import math

import gymnasium as gym
import numpy as np
import pytest

import vibrogym  # noqa: F401  (registers the ids)
from conftest import checker_warnings
from vibrogym import benchmark as B
from vibrogym.dem import layout as L
from vibrogym.env.dosing import (DIFFICULTY, DosingConfig, FillGate,
                                 max_permissible_deviation)

ID = "vibrogym:VibroDosing-v0"
# a tiny soft doser: 40 particles (20 in the hopper), a 0.08 m trough, 2 fills of <= 1 s
TINY = dict(stiffness_scale=100.0,
            scene_overrides=dict(n_particles=40, trough_length=0.08, fill_width=0.08,
                                 hopper_capacity=20, hopper_fill=20),
            task_options=dict(fills=2, timeout=1.0, off_time=0.1, target_range=(0.02, 0.04)))


def make(**kw):
    return gym.make(ID, **{**TINY, "max_episode_steps": 60, **kw})


def test_registration_and_spaces():
    spec = gym.spec("VibroDosing-v0")
    assert spec.max_episode_steps == 400 and spec.kwargs["control_interval"] == 0.05
    assert spec.kwargs["task"] == "dosing"
    u = make().unwrapped
    assert u.cfg.obs_mode == "sensors" and u.cfg.difficulty == "medium"
    assert u.scene.name == "doser" and u.scene.right_end == "open"
    names = u.obs_names
    i = names.index("target")
    assert names[i:i + 4] == ("target", "fill_time", "fill_index", "lip_height")
    assert names[0] == "scale_history_0"
    priv = make(obs_mode="privileged").unwrapped
    assert priv.obs_names[1:3] == ("target", "fill_mass")
    assert B.RESET_OPTIONS["VibroDosing-v0"](5) == {"pile_index": 101}
    j_ref, j_random = B.REFERENCES[("VibroDosing-v0", "medium", "test_interp")]
    assert spec.reward_threshold == j_ref and j_random < j_ref < 0
    assert "VibroDosing-v0" in B.METRICS


@pytest.mark.parametrize("mode", ["sensors", "privileged"])
def test_env_checkers(mode):
    assert checker_warnings(make(obs_mode=mode)) == []


def test_difficulty_table_sets_scale_and_disturbances():
    for level, row in DIFFICULTY.items():
        u = make(difficulty=level).unwrapped
        assert u.scale_config.time_constant == row["scale_tau"]
        assert u.scale_config.noise_std == row["scale_noise"]
        opts = u.cfg.task_options
        assert (opts.supply_noise, opts.lot_changes) == (row["supply_noise"], row["lot_changes"])
        lo, hi = row["drop_range"]
        for seed in range(3):
            u.reset(seed=seed)
            h = u.task.drop_height
            assert lo <= h <= hi and u.scale.config.drop_height == h
    env = make(difficulty="hard")
    env.reset(seed=0, options={"disturbances": False})
    t = env.unwrapped.task
    assert t.drop_height == pytest.approx(0.15) and not t.lots and not np.any(t.supply)


def test_max_permissible_deviation_follows_oimlr61_table():
    # class X(1), in service (UK SI 2000/388 Sch. 5 Table 1), no particle correction
    assert max_permissible_deviation(0.03) == pytest.approx(0.09 * 0.03)
    assert max_permissible_deviation(0.08) == pytest.approx(4.5e-3)
    assert max_permissible_deviation(0.15) == pytest.approx(0.045 * 0.15)
    assert max_permissible_deviation(0.25) == pytest.approx(9e-3)
    assert max_permissible_deviation(0.25, class_factor=0.5) == pytest.approx(4.5e-3)
    # particles heavier than 0.1 MPD: + 1.5 particle masses, at most 9 % of the fill
    assert max_permissible_deviation(0.25, 6e-3) == pytest.approx(min(9e-3 + 9e-3, 0.0225))
    assert max_permissible_deviation(0.15, 6e-3) == pytest.approx(0.09 * 0.15)
    assert max_permissible_deviation(0.15, 0.5e-3) == pytest.approx(0.045 * 0.15)
    with pytest.raises(ValueError, match="mass"):
        max_permissible_deviation(0.0)


def test_fill_gate_on_a_hand_made_sequence():
    on, off = 1e-4, 1e-5
    g = FillGate(off_amplitude=3e-5, off_time=0.3, timeout=1.0)
    seq = [(on, True), (off, True), (off, False), (on, True),     # an off run broken by "on"
           (off, True), (off, True)]                              # 0.2 s off: not yet
    assert [g.update(0.1, a, s) for a, s in seq] == [None] * 6
    assert g.update(0.1, off, False) is None                     # 0.3 s off, scale not still
    assert g.update(0.1, off, True) == "settled"                 # 0.4 s off and still
    assert g.elapsed == pytest.approx(0.8)
    g = FillGate(off_amplitude=3e-5, off_time=0.3, timeout=1.0)
    out = [g.update(0.1, on, True) for _ in range(10)]
    assert out == [None] * 9 + ["timeout"]


def rollout(env, seed, n, rng_seed=0):
    rng = np.random.default_rng(rng_seed)
    obs, info = env.reset(seed=seed)
    out = [obs]
    for _ in range(n):
        obs, r, term, trunc, info = env.step(rng.uniform(-1, 1, 2))
        out.append((obs, r, info["fill_mass"], info["fill_index"]))
        if term or trunc:
            break
    return out


def test_determinism_and_vector_env_equal_single_env():
    a = rollout(make(), 5, 25)
    b = rollout(make(), 5, 25)
    assert len(a) == len(b)
    for x, y in zip(a[1:], b[1:]):
        assert np.array_equal(x[0], y[0]) and x[1:] == y[1:]
    n, seed = 2, 7
    venv = gym.make_vec(ID, num_envs=n, **{**TINY, "max_episode_steps": 60})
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
            assert infos["fill_mass"][i] == info["fill_mass"]
        assert not term.any()
    venv.close()


def test_fills_close_reward_and_mass_balance_every_step():
    """Drive on, then off: each fill closes (at the latest at the time-out); the reward at
    the close is the formula on the recorded mass; the balance's parts sum to its total,
    which changes only by the hopper refills; the tared mass is the fill's."""
    env = make(difficulty="easy")
    targets = (0.03, 0.025)
    obs, info = env.reset(seed=2, options={"targets": targets})
    u = env.unwrapped
    m_p = u.sim.scene.particle_mass
    total, removed, closes = info["mass_balance"]["total"], 0.0, []
    assert u.task.value == targets[0] and info["hopper_level"] > 0
    for k in range(60):
        on = u.task.gate.elapsed < 0.4
        obs, r, term, trunc, info = env.step(np.array([0.5 if on else -1.0, 0.5]))
        mb = info["mass_balance"]
        parts = mb["hopper"] + mb["trough"] + mb["falling"] + mb["scale"] + mb["removed"]
        assert parts == pytest.approx(mb["total"], rel=1e-12)
        assert mb["total"] == pytest.approx(total + info["refilled"] * m_p, rel=1e-12)
        total = mb["total"]
        if info["fill_closed"]:
            t, m = info["fill_target"], info["fill_delivered"]
            mpd = max_permissible_deviation(t, m_p)
            expect = -0.5 * info["fill_time"] - abs(m - t) / m_p \
                - 3.0 * max(0.0, t - mpd - m) / m_p
            assert r == pytest.approx(expect) and t == targets[len(closes)]
            assert mb["removed"] - removed == pytest.approx(m)     # tared away at the close
            assert mb["scale"] == 0.0 and info["scale_reading"] == 0.0
            assert info["fill_within"] == (abs(m - t) <= mpd)
            closes.append(k)
        else:
            assert r == 0.0
        removed = mb["removed"]
        if term:
            break
    assert term and len(closes) == 2 and info["fill_index"] == 2
    assert [rec["target"] for rec in u.task.records] == list(targets)


def test_lot_change_and_supply_noise_write_the_wall_friction():
    env = make(task_options={**TINY["task_options"], "lot_changes": 1, "lot_size": 0.3,
                             "supply_noise": 0.1})
    env.reset(seed=0)
    u = env.unwrapped
    mu0 = u.task.nominal["friction_pw"]
    env.step(np.array([0.0, 0.5]))
    assert u.sim.world.prm[L.K_MU_PW] == pytest.approx(mu0 * (1 + u.task.supply[0]))
    assert list(u.task.lots) == [1]
    assert u.sim.scene.friction_pw == pytest.approx(mu0)          # the scene stays nominal


def test_bad_options_raise_value_error():
    env = make()
    for bad in ((0.03,), (0.03, 0.5), "ab", 0.03):
        with pytest.raises(ValueError, match="targets"):
            env.reset(seed=0, options={"targets": bad})
    with pytest.raises(ValueError, match="disturbances"):
        env.reset(seed=0, options={"disturbances": "no"})
    with pytest.raises(ValueError, match="unknown reset option"):
        env.reset(seed=0, options={"setpoint_schedule_x": 1})
    with pytest.raises(ValueError, match="fills"):
        make(task_options={"fills": 0})
    with pytest.raises(ValueError, match="unknown"):
        make(task_options={"fill": 2})
    with pytest.raises(ValueError, match="drop_range"):
        DosingConfig(drop_range=(0.2, 0.1))
    with pytest.raises(ValueError, match="target_range"):
        DosingConfig(target_range=(0.0, 0.1))
    with pytest.raises(ValueError, match="off_time"):
        DosingConfig(off_time=5.0, timeout=1.0)
    with pytest.raises(ValueError, match="difficulty"):
        make(difficulty="brutal")
    with pytest.raises(ValueError, match="right_end = 'open'"):
        gym.make(ID, scene="periodic")
    with pytest.raises(ValueError, match="scale"):
        make(scale=False).reset(seed=0)


def test_metrics_by_hand():
    from vibrogym.control import run_episode
    env = make(difficulty="easy")
    record = B.METRICS["VibroDosing-v0"].record
    ep = run_episode(env, lambda obs: np.array([0.3, 0.5]), seed=0, record=record)
    m = B.METRICS["VibroDosing-v0"](ep)
    recs = env.unwrapped.task.records
    assert m["fills"] == len(recs) == 2
    bias = np.mean([r["delivered"] - r["target"] for r in recs])
    assert m["mean_bias"] == pytest.approx(bias)
    assert m["mean_fill_time"] == pytest.approx(np.mean([r["time"] for r in recs]))
    assert m["within_tolerance"] == pytest.approx(np.mean([r["within"] for r in recs]))
    assert math.isfinite(m["bias_over_mpd"])


def test_reference_phases_and_free_fall_compensation():
    """Coarse -> fine -> off on the scale reading; pre-act += 3/4 of the mean error of the
    last ``learn_every`` fills (synthetic readings on a real env's layout)."""
    from agents.dosing_reference import DosingReference, NaiveCut
    env = make(difficulty="easy")
    obs, info = env.reset(seed=0, options={"targets": (0.03, 0.03)})
    ref = DosingReference(learn_every=2)
    ref.reset(obs, info, env)
    p0, fm = ref.preact, ref.fine_mass
    assert 0 < p0 < fm
    target = 0.2                                  # a target above the fine margin
    obs_t = obs.copy()
    obs_t[ref.i_target] = target / ref.target_scale

    def step(reading, **extra):
        return ref.act(obs_t, {"scale_reading": reading, **extra})
    coarse, fine, off = (a.copy() for a in ref.actions)
    assert np.array_equal(step(0.0), coarse)
    assert np.array_equal(step(target - fm + 1e-6), fine)
    assert np.array_equal(step(target - fm - 0.01), fine)      # phases only move forward
    assert np.array_equal(step(target - p0 + 1e-6), off)
    assert np.array_equal(step(0.0), off)
    close = dict(fill_closed=True, fill_target=target, fill_delivered=0.0)
    assert np.array_equal(step(0.0, fill_reading=target + 0.004, **close), coarse)
    assert ref.preact == p0                                    # learns every 2 fills
    step(0.0, fill_reading=target + 0.002, **close)
    assert ref.preact == pytest.approx(p0 + 0.75 * 0.003)
    with pytest.raises(ValueError, match="fine"):
        DosingReference(coarse_amplitude=1e-5)
    naive = NaiveCut()
    naive.reset(obs, info, env)
    on = naive.act(obs_t, {"scale_reading": 0.0})
    assert np.array_equal(naive.act(obs_t, {"scale_reading": target}), naive.off)
    assert not np.array_equal(on, naive.off)
