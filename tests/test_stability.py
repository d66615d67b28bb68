"""Where the explicit integrator holds: the default dt has margin; far beyond, the guard trips.

The stability map (benchmarks/frontier.py --part stability, docs/stability.md) charts where
the integrator breaks against dt, stiffness and flat ratio.  These tests check, for every
shipped scene at every shipped fidelity preset, with the drive at the corners of the
environment's action range: 1x and MARGIN x the preset's dt run cleanly (finite, speeds
< 2 m/s, overlaps < 5 % of the minor semi-axis at 1x), and 30x raises SimulationUnstable
naming the dt used and the safe dt.  MARGIN: 4 for `paper` (dt = 0.05 contact durations;
measured stable to 12x); 1.25 for `fast` (dt = 0.4 contact durations, 8x paper, chosen by the
operating-box study; 1.5x breaks the single block with p = 0.64 and e_pw = 0.3 -- heavy
dashpot damping lowers the explicit limit below 2/omega -- and the periodic disk bed breaks
from dt_fraction 0.6, so the preset sits 1.25-1.5x inside the limit).
"""
import math

import numpy as np
import pytest

import vibrogym as vg
from vibrogym.contact_params import auto_dt
from vibrogym.env.config import EnvConfig
from vibrogym.fidelity import available_fidelities, load_fidelity


def drive_corners():
    cfg = EnvConfig(task="setpoint")
    (a_lo, a_hi), (f_lo, f_hi) = cfg.amplitude_range, cfg.frequency_range
    return [(a, f) for a in (a_lo, a_hi) for f in (f_lo, f_hi)]


def run_corners(scene, factor, duration=0.05):
    """The env's action-box corners: amplitude x frequency, or on a resonant tray duty
    (0 and 1, the env's action -1 and +1) x frequency."""
    sim = vg.Simulation(scene.replace(dt=factor * auto_dt(scene)), seed=0)
    for a, f in drive_corners():
        if scene.drive_model == "resonant":
            sim.set_drive_resonant(0.0 if a == drive_corners()[0][0] else 1.0, f, 30.0)
        else:
            sim.set_drive(a, f, 30.0)
        sim.advance(duration)
    return sim


def scene_at(name, preset, **changes):
    sc = vg.load_scene(name)
    return load_fidelity(preset).apply(sc.replace(**changes) if changes else sc)


MARGIN = {"paper": 4.0, "fast": 1.25}
CASES = [(name, preset) for name in vg.available_scenes() for preset in available_fidelities()]


@pytest.mark.parametrize("name,preset", CASES)
@pytest.mark.parametrize("margin", [False, True])
def test_default_dt_is_stable_with_margin_over_the_action_range(name, preset, margin):
    factor = MARGIN.get(preset, 2.0) if margin else 1.0
    sim = run_corners(scene_at(name, preset), factor)
    assert np.all(np.isfinite(sim.positions))
    assert sim.stats().max_speed < 2.0
    if factor == 1.0:
        assert sim.solver_stats()["max_overlap_ratio"] < 0.05


@pytest.mark.parametrize("name,preset", CASES)
def test_far_too_large_dt_raises_instead_of_returning_garbage(name, preset):
    sc = scene_at(name, preset)
    with pytest.raises(vg.SimulationUnstable) as info:
        run_corners(sc, 30.0)
    err = info.value
    assert err.dt_safe == pytest.approx(auto_dt(sc))
    assert err.dt_used == pytest.approx(30.0 * auto_dt(sc))
    assert math.isfinite(err.time) and err.time >= 0.0


@pytest.mark.parametrize("preset", available_fidelities())
def test_flat_ellipses_down_to_p_0_2_are_stable_at_the_default_dt(preset):
    """The thinnest shape of the stability map: its fast rotational mode is inside the
    automatic dt (lever arm r in the effective mass), also at the drive corners and at
    the preset's margin."""
    run_corners(scene_at("periodic", preset, flat_ratio=0.2, n_particles=30),
                MARGIN.get(preset, 2.0))
    sim = run_corners(scene_at("periodic", preset, flat_ratio=0.2, n_particles=30), 1.0)
    assert np.all(np.isfinite(sim.positions))
    assert sim.solver_stats()["unconverged"] == 0
    with pytest.raises(vg.SimulationUnstable):
        run_corners(scene_at("periodic", preset, flat_ratio=0.2, n_particles=30), 30.0)


def test_almost_unregularised_coulomb_law_creeps_at_the_automatic_dt():
    """gamma_t = 1e8 1/s (close to sign(v_t)): the viscous branch is implicit, so the
    automatic dt does not shrink with gamma_t (gamma_t dt ~ 400) and a block below its
    friction angle still creeps at the regularised rate g sin(alpha)/gamma_t (5 %)
    instead of chattering."""
    sc = vg.load_scene("paper").replace(n_particles=1, rotation=False, trough_angle_deg=10.0,
                                        right_end="wall", trough_length=0.5, fill_width=0.1,
                                        restitution_pw=0.3, tangential_damping=1e8)
    assert auto_dt(sc) * sc.tangential_damping > 100.0
    sim = vg.Simulation(sc, seed=0, settle=False)
    sink = sc.particle_mass * sc.gravity * math.cos(sc.trough_angle) / sc.stiffness_pw
    sim.place([[0.3, sc.minor_radius - sink]])
    sim.advance(2e-3)
    creep = sc.gravity * math.sin(sc.trough_angle) / sc.tangential_damping
    v = -sim.velocities[0, 0]
    assert abs(v - creep) < 0.05 * creep, (v, creep)
