"""The force evaluation's fast instance (all disks, linear normal law, implicit Coulomb
friction) against its general instance: the same arithmetic in the same order, so the
forces, torques, contact histories, counts and diagnostics must agree bit for bit."""
import numpy as np
import pytest

import vibrogym as vg
from vibrogym.dem import layout as L
from vibrogym.dem.contacts import all_disks, compute_forces

from conftest import small_scene


def _evaluate(sim, disks: bool):
    """compute_forces on copies of the world's arrays; the copies after the call."""
    w = sim.world
    state, pairs, pdata = w.state.copy(), w.pairs.copy(), w.pdata.copy()
    istate, diag = w.istate.copy(), w.diag.copy()
    ves = sim.vessel
    power = compute_forces(state, pairs, pdata, istate, diag, w.prm, w.cfg, ves[0], ves[1],
                           ves[2], ves[3], w.prm[L.K_DT], disks)
    return power, state, pdata, istate, diag


@pytest.mark.parametrize("changes", [
    dict(),                                                         # walls at both ends
    dict(right_end="periodic"),                                     # periodic, floor only
    dict(rolling_resistance=0.2),                                   # rolling torque on
    dict(friction_pw=0.6, restitution_pp=0.3),
], ids=["walls", "periodic", "rolling", "other-materials"])
def test_fast_instance_is_bit_identical_to_the_general_one(changes):
    sc = small_scene(n_particles=40, dt_fraction=0.4, **changes)   # fast fidelity: quick to settle
    sim = vg.Simulation(sc, seed=3)
    sim.set_drive(1.5e-4, 80.0, 30.0)
    assert all_disks(sim.world.state)
    checked = 0
    for _ in range(6):       # a few states of a driven, partly hopping bed
        sim.step(300)
        fast = _evaluate(sim, True)
        general = _evaluate(sim, False)
        assert fast[0] == general[0]
        for a, b in zip(fast[1:], general[1:]):
            assert np.array_equal(a, b)
        checked += int(fast[3][L.I_NCONTACT])
    assert checked > 40          # contacts were evaluated, not an empty bed


def test_ellipses_never_take_the_fast_instance():
    sim = vg.Simulation(small_scene(n_particles=20, flat_ratio=0.81), seed=0)
    assert not all_disks(sim.world.state)
    sim_disk = vg.Simulation(small_scene(n_particles=20), seed=0)
    sim_disk.world.state[L.P_B, 7] *= 0.9        # one ellipse among disks
    assert not all_disks(sim_disk.world.state)
