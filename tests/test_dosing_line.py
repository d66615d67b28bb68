"""VibroDosing-v1 (vibrogym.env.dosing_line): the dosing plant scored as a filling line --
the per-fill reward (+1 within the MPD, -1 short beyond it, 0 over), an episode of fixed
duration truncated by the time limit, lot changes placed in time, the episode-time sensor
entry, the targets option and bad options, on a tiny soft doser."""

import gymnasium as gym
import numpy as np
import pytest

import vibrogym  # noqa: F401  (registers the ids)
from vibrogym import benchmark as B
from vibrogym.dem import layout as L
from vibrogym.env.dosing import DosingConfig, fill_reward, max_permissible_deviation
from vibrogym.env.dosing_line import DURATION, DosingLineConfig

ID = "vibrogym:VibroDosing-v1"
# a tiny soft doser (tests/test_dosing.py's TINY): fills of <= 1 s for an episode of 3 s
OPTIONS = dict(duration=3.0, timeout=1.0, off_time=0.1, target_range=(0.02, 0.04))
TINY = dict(stiffness_scale=100.0,
            scene_overrides=dict(n_particles=40, trough_length=0.08, fill_width=0.08,
                                 hopper_capacity=20, hopper_fill=20),
            task_options=OPTIONS)


def make(steps=60, **kw):
    return gym.make(ID, **{**TINY, "max_episode_steps": steps, **kw})


def test_registration_defaults_and_observation():
    spec = gym.spec("VibroDosing-v1")
    assert spec.kwargs["task"] == "dosing_line" and spec.max_episode_steps == 2400
    env = gym.make(ID)
    opts = env.unwrapped.cfg.task_options
    assert isinstance(opts, DosingLineConfig) and opts.objective == "good_fills"
    assert opts.duration == DURATION == 120.0
    # 2400 steps x 0.05 s = the duration; every fill lasts >= off_time, so at most this many
    assert spec.max_episode_steps * env.unwrapped.cfg.control_interval == pytest.approx(DURATION)
    assert opts.fills == int(DURATION / opts.off_time) + 1
    names = env.unwrapped.obs_names
    assert "episode_time" in names and "fill_index" not in names
    assert "VibroDosing-v1" in B.METRICS and B.RESET_OPTIONS["VibroDosing-v1"](2) == \
        {"pile_index": 102}
    # v0 keeps its objective and episode of 4 fills
    v0 = gym.make("vibrogym:VibroDosing-v0").unwrapped.cfg.task_options
    assert v0.objective == "penalty" and v0.duration == 0.0 and v0.fills == 4
    assert "fill_index" in gym.make("vibrogym:VibroDosing-v0").unwrapped.obs_names


def test_fill_reward_by_hand():
    """Target 150 g, MPD 13.5 g (OIML R 61 X(1) with 6 g particles, docs/tasks.md)."""
    line, v0 = DosingLineConfig(), DosingConfig()
    m_p, target = 6.06e-3, 0.150
    mpd = max_permissible_deviation(target, m_p)
    assert mpd == pytest.approx(0.09 * target)
    assert fill_reward(line, 2.0, target + 0.5 * mpd, target, mpd, m_p) == (0.0, 1.0, 0.0)
    assert fill_reward(line, 2.0, target - 0.999 * mpd, target, mpd, m_p) == (0.0, 1.0, 0.0)
    assert fill_reward(line, 2.0, target + 1.01 * mpd, target, mpd, m_p) == (0.0, 0.0, 0.0)
    assert fill_reward(line, 2.0, target - 1.01 * mpd, target, mpd, m_p) == (0.0, 0.0, -1.0)
    # v0's penalty: -c_t T - c_e |M - M*| / m_p - 3 c_e (M* - MPD - M) / m_p
    mass = target - mpd - 2 * m_p
    t, e, u = fill_reward(v0, 2.0, mass, target, mpd, m_p)
    assert (t, e, u) == pytest.approx((-1.0, -(mpd + 2 * m_p) / m_p, -6.0))


def test_episode_of_fixed_duration_scores_good_fills():
    """Coarse until the fill's mass nears its target, then off: fills close back to back;
    each reward is the classification of the recorded fill; the episode never terminates,
    the time limit truncates it; the episode-time entry is the clock / duration."""
    steps = 50                                   # 50 x 0.05 s = 2.5 s of the 3 s duration
    env = make(steps=steps, difficulty="easy")
    obs, info = env.reset(seed=3)
    u = env.unwrapped
    m_p = u.sim.scene.particle_mass
    i_prog = list(u.obs_names).index("episode_time")
    t0 = u.sim.time
    closes, total = 0, 0.0
    for k in range(steps):
        on = u.task.fill_mass(u) < 0.8 * u.task.value and u.task.gate.elapsed < 0.6
        obs, r, term, trunc, info = env.step(np.array([0.3 if on else -1.0, 0.5]))
        assert obs[i_prog] == pytest.approx(u.task.clock / OPTIONS["duration"])
        total += r
        if info["fill_closed"]:
            t, m = info["fill_target"], info["fill_delivered"]
            mpd = max_permissible_deviation(t, m_p)
            expect = 1.0 if abs(m - t) <= mpd else (-1.0 if m < t - mpd else 0.0)
            assert r == expect and info["fill_short"] == (m < t - mpd)
            closes += 1
        else:
            assert r == 0.0
        assert not term
        if trunc:
            break
    assert trunc and k == steps - 1 and closes >= 2
    # the clock is the simulated time (whole DEM steps: within a step per interval)
    assert u.task.clock == pytest.approx(u.sim.time - t0, abs=1e-9)
    assert u.task.clock == pytest.approx(steps * u.cfg.control_interval, abs=steps * u.sim.dt)
    recs = u.task.records
    assert total == sum(1.0 if rec["within"] else
                        (-1.0 if rec["delivered"] < rec["target"] - rec["mpd"] else 0.0)
                        for rec in recs)


def test_lot_change_falls_on_the_first_fill_after_its_time():
    env = make(task_options={**OPTIONS, "lot_changes": 1, "lot_size": 0.3,
                             "supply_noise": 0.0})
    env.reset(seed=0)
    u = env.unwrapped
    (t_lot, factor), = u.task.lot_times
    assert 0.1 * 3.0 <= t_lot <= 0.9 * 3.0 and factor in (pytest.approx(1.3), pytest.approx(0.7))
    assert u.task.lots == {}
    mu0 = u.task.nominal["friction_pw"]
    changed_at = None
    for k in range(60):
        fill = u.task.fill
        env.step(np.array([-1.0, 0.5]))          # drive off: each fill closes after 0.1 s
        if changed_at is None and u.task.lot == 1:
            changed_at = (u.task.clock, fill)
    assert changed_at is not None and u.task.lot_times == []
    assert u.sim.world.prm[L.K_MU_PW] == pytest.approx(mu0 * factor)
    # applied at the start of the first fill that began after t_lot
    starts = [0.0] + [sum(r["time"] for r in u.task.records[:i + 1])
                      for i in range(len(u.task.records))]
    first = next(i for i, s in enumerate(starts) if s >= t_lot - 1e-9)
    assert changed_at[1] in (first - 1, first)    # the step that begins fill ``first``


def test_targets_option_is_repeated_and_bad_options_raise():
    env = make()
    env.reset(seed=0, options={"targets": (0.03, 0.025)})
    targets = env.unwrapped.task.targets
    assert len(targets) == env.unwrapped.cfg.task_options.fills
    assert targets[:4] == (0.03, 0.025, 0.03, 0.025)
    for bad in ((), (0.03, 0.5), "ab", 0.03):
        with pytest.raises(ValueError, match="targets"):
            env.reset(seed=0, options={"targets": bad})
    with pytest.raises(ValueError, match="objective"):
        make(task_options={**OPTIONS, "objective": "fastest"})
    with pytest.raises(ValueError, match="duration"):
        make(task_options={**OPTIONS, "duration": -1.0})
    with pytest.raises(ValueError, match="objective"):
        DosingConfig(objective="fills")


def test_metrics_count_good_and_short_fills():
    from vibrogym.control import run_episode
    env = make(steps=40, difficulty="easy")
    record = B.METRICS["VibroDosing-v1"].record
    ep = run_episode(env, lambda obs: np.array([0.3, 0.5]), seed=0, record=record)
    m = B.METRICS["VibroDosing-v1"](ep)
    recs = env.unwrapped.task.records
    assert m["fills"] == len(recs) >= 2          # a constant drive: every fill times out
    assert m["timeouts"] == 1.0
    assert m["good_fills"] == sum(r["within"] for r in recs)
    assert m["short_fills"] == sum(r["delivered"] < r["target"] - r["mpd"] for r in recs)
    assert m["good_fills_per_min"] == pytest.approx(
        60.0 * m["good_fills"] / sum(r["time"] for r in recs))
    assert ep.episode_return == m["good_fills"] - m["short_fills"]
