"""The batched kernel advances independent worlds bit-identically to the single-world path."""
import numpy as np
import pytest

import vibrogym as vg
from vibrogym.batch import BatchSimulation

from conftest import small_scene


def bed(**kw):
    base = dict(n_particles=16, right_end="periodic", left_wall=False, trough_length=0.06,
                fill_width=0.06, flat_ratio=0.8)
    base.update(kw)
    return small_scene(**base)


def test_batched_worlds_match_single_world_trajectories():
    scenes = [bed(), bed(flat_ratio=0.6), bed(friction_pp=0.3)]
    singles = [vg.Simulation(sc, seed=k, settle=False) for k, sc in enumerate(scenes)]
    batched = [vg.Simulation(sc, seed=k, settle=False) for k, sc in enumerate(scenes)]
    for k, (a, b) in enumerate(zip(singles, batched)):    # each world its own drive
        for sim in (a, b):
            sim.set_drive(1e-4 * (1 + k), 100.0 - 10 * k, 30.0)
    for sim in batched + singles:
        sim.world.reset_history()
    for sim in batched:                      # tiny pair buffers: exercises overflow and regrowth
        sim.world.allocate_pairs(2)
    batch = BatchSimulation(batched)
    assert batch.arrays["pairs"].shape[2] == 2
    for _ in range(3):
        batch.step(1000)
        for a in singles:
            a.step(1000)
    for a, b in zip(singles, batched):
        assert np.array_equal(a.world.state, b.world.state)
        assert a.time == b.time
    assert not np.array_equal(batched[0].world.state, batched[2].world.state)
    assert batch.arrays["pairs"].shape[2] > 2
    # the per-simulation API keeps working on the shared storage
    assert batched[0].stats().n_active == 16


def test_batch_rejects_mixed_particle_counts():
    with pytest.raises(ValueError, match="particle counts"):
        BatchSimulation([vg.Simulation(bed(), settle=False),
                         vg.Simulation(bed(n_particles=8), settle=False)])


def test_replace_slot_and_per_world_step_counts():
    sims = [vg.Simulation(bed(), seed=k, settle=False) for k in range(2)]
    batch = BatchSimulation(sims)
    fresh = vg.Simulation(bed(flat_ratio=0.5), seed=5, settle=False)
    twin = vg.Simulation(bed(flat_ratio=0.5), seed=5, settle=False)
    batch.replace(1, fresh)
    batch.step([100, 300])
    twin.step(300)
    assert np.array_equal(fresh.world.state, twin.world.state)
    assert sims[0].solver_stats()["steps"] == 100
