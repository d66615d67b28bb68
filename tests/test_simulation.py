"""Simulation-level behaviour: determinism, drive continuity, broad phase, measurement."""
import math

import numpy as np
import pytest

import vibrogym as vg
from vibrogym.dem import layout as L
from vibrogym.dem.drive import vessel_kinematics
from vibrogym.dem.neighbors import brute_force_pairs, build_pairs
from vibrogym.world import World

from conftest import small_scene


def bed(n=16, **kw):
    base = dict(n_particles=n, right_end="periodic", left_wall=False, trough_length=0.06,
                fill_width=0.06, flat_ratio=0.8)
    base.update(kw)
    return small_scene(**base)


def run_driven(seed, duration=1.0):
    sim = vg.Simulation(bed(), seed=seed, settle=False)
    sim.set_drive(amplitude=1e-4, frequency=100.0, angle_deg=30.0)
    sim.advance(duration)
    return sim


def test_same_seed_gives_bitwise_identical_state_and_different_seeds_differ():
    a = run_driven(7)
    b = run_driven(7)
    c = run_driven(8)
    assert np.array_equal(a.world.state, b.world.state)
    assert a.time == b.time
    assert not np.array_equal(a.positions, c.positions)


def test_chunking_does_not_change_the_trajectory():
    a = vg.Simulation(bed(), seed=1, settle=False)
    b = vg.Simulation(bed(), seed=1, settle=False)
    for sim in (a, b):
        sim.set_drive(1e-4, 100.0, 30.0)
    a.step(3000)
    for _ in range(30):
        b.step(100)
    assert np.array_equal(a.world.state, b.world.state)


def test_set_drive_keeps_vessel_position_and_velocity_continuous():
    sim = vg.Simulation(bed(n=1), seed=0, settle=False)
    sim.set_drive(1e-4, 100.0, 30.0)
    sim.advance(0.0337)
    t_switch = sim.time
    before = np.array(vessel_kinematics(t_switch, sim.world.drive))
    sim.set_drive(2e-4, 60.0, 20.0, ramp_time=0.02)
    after = np.array(vessel_kinematics(t_switch, sim.world.drive))
    assert np.allclose(before, after, rtol=0, atol=1e-15)
    # inside and at the end of the ramp the velocity is the derivative of the position
    h = 1e-7
    for t in np.linspace(t_switch, t_switch + 0.03, 31):
        xm = np.array(vessel_kinematics(t - h, sim.world.drive))
        xp = np.array(vessel_kinematics(t + h, sim.world.drive))
        x0 = np.array(vessel_kinematics(t, sim.world.drive))
        assert np.allclose((xp[:2] - xm[:2]) / (2 * h), x0[2:], rtol=1e-5, atol=1e-9)
    a, f, b = sim.drive
    sim.advance(0.05)
    a, f, b = sim.drive
    assert a == pytest.approx(2e-4) and f == pytest.approx(60.0) and b == pytest.approx(20.0)


@pytest.mark.parametrize("seed", range(6))
def test_broad_phase_finds_exactly_the_all_pairs_candidates(seed):
    rng = np.random.default_rng(seed)
    periodic = seed % 2 == 0
    sc = bed(n=150, flat_ratio=float(rng.uniform(0.3, 1.0)), trough_length=0.3, fill_width=0.3) \
        if periodic else small_scene(n_particles=150, right_end="wall", trough_length=0.3,
                                     fill_width=0.3)
    w = World(sc)
    st = w.state
    st[L.P_X] = rng.uniform(0.0, 0.3, 150) if periodic else rng.uniform(-0.1, 0.4, 150)
    st[L.P_Y] = rng.uniform(0.0, 0.06, 150)
    st[L.P_ACTIVE] = (rng.uniform(size=150) > 0.1).astype(float)
    skin = w.prm[L.K_SKIN]
    plen = sc.trough_length if periodic else 0.0
    ok = build_pairs(st, w.pairs, w.pdata, w.pairs2, w.pdata2, w.cells, w.istate, skin, plen)
    if not ok:
        w.grow_pairs(int(w.istate[L.I_OVERFLOW]))
        ok = build_pairs(st, w.pairs, w.pdata, w.pairs2, w.pdata2, w.cells, w.istate, skin, plen)
    assert ok
    found = {tuple(p) for p in w.pairs[:, :w.istate[L.I_NPAIR]].T}
    ref = set(brute_force_pairs(st[L.P_X], st[L.P_Y], st[L.P_R], skin, plen, st[L.P_ACTIVE] != 0))
    assert found == ref
    assert len(ref) > 50


def test_pair_overflow_retries_and_gives_the_same_answer():
    a = vg.Simulation(bed(n=30), seed=2, settle=False)
    b = vg.Simulation(bed(n=30), seed=2, settle=False)
    b.world.allocate_pairs(2)      # far too small: forces overflow and regrowth
    for sim in (a, b):
        sim.world.reset_history()
        sim.set_drive(1e-4, 100.0, 30.0)
        sim.advance(0.05)
    assert b.world.pairs.shape[1] > 2
    assert np.array_equal(a.world.state, b.world.state)


def test_measure_reports_velocity_uncertainty_and_stats():
    sim = vg.Simulation(bed(n=12), seed=0)
    sim.set_drive(1e-4, 100.0, 30.0)
    sim.advance(0.1)
    res = sim.measure(0.3, n_windows=6)
    assert math.isfinite(res.conveying_velocity) and res.conveying_velocity > 0
    assert res.conveying_velocity_stderr > 0
    assert len(res.window_velocities) == 6
    assert res.n_measured == 12 and res.n_discharged == 0
    assert res.stats.height > 0 and res.stats.kinetic_energy > 0
    assert np.isclose(np.mean(res.window_velocities), res.conveying_velocity, rtol=1e-9)


def test_open_end_discharges_and_recirculate_refeeds():
    for end in ("open", "recirculate"):
        sc = small_scene(n_particles=3, right_end=end, trough_length=0.05, fill_width=0.05,
                         gravity=9.81)
        sim = vg.Simulation(sc, seed=0, settle=False)
        b = sc.minor_radius
        sim.place([[0.01, b], [0.03, b], [0.045, b]], velocities=[[0.5, 0], [0.5, 0], [0.5, 0]])
        sim.advance(0.2)
        assert sim.n_discharged >= 2
        if end == "open":
            assert sim.active.sum() <= 1
        else:
            assert sim.active.all()
            refed = sim.positions[:, 0] < 0.02
            assert refed.sum() >= 2                       # back at the feed end
            assert np.all(sim.unwrapped_x[refed] > 0.045)  # displacement carried through


def test_bad_drive_and_duration_inputs_raise_value_error():
    sim = vg.Simulation(bed(n=1), seed=0, settle=False)
    for kwargs, name in [(dict(amplitude=-1e-4, frequency=100), "amplitude"),
                         (dict(amplitude=1e-4, frequency=0), "frequency"),
                         (dict(amplitude=1e-4, frequency=float("nan")), "frequency"),
                         (dict(amplitude=1e-4, frequency=100, angle_deg=120), "angle_deg")]:
        with pytest.raises(ValueError, match=name):
            sim.set_drive(**kwargs)
    with pytest.raises(ValueError, match="duration"):
        sim.advance(-1.0)
    with pytest.raises(ValueError, match="positions"):
        sim.place(np.zeros((3, 2)))
    with pytest.raises(ValueError, match="seed"):
        vg.Simulation(bed(n=1), seed=-1)
