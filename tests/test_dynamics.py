"""Contact dynamics against analytic results (tolerances stated per test)."""
import math

import numpy as np
import pytest

import vibrogym as vg
from vibrogym.contact_params import auto_dt

from conftest import small_scene

E_VALUES = [0.3, 0.62, 0.76, 0.95]


def free_scene(n, **kw):
    """No gravity, long walled trough: particles meet only each other."""
    base = dict(n_particles=n, gravity=0.0, right_end="wall", trough_length=0.5,
                fill_width=0.1)
    base.update(kw)
    return small_scene(**base)


@pytest.mark.parametrize("e", E_VALUES)
@pytest.mark.parametrize("p", [1.0, 0.64])
def test_binary_impact_particle_particle_restitution(e, p):
    """Head-on impact of two particles along their major axes: e within 1 %."""
    sc = free_scene(2, restitution_pp=e, flat_ratio=p, friction_pp=0.52)
    sim = vg.Simulation(sc, seed=0, settle=False)
    r = sc.major_radius
    v = 0.3
    sim.place([[0.2, 0.05], [0.2 + 2 * r + 1e-4, 0.05]], angles=[0.0, 0.0],
              velocities=[[v, 0.0], [-v, 0.0]])
    sim.advance(0.002)
    (u1, _), (u2, _) = sim.velocities
    measured = (u2 - u1) / (2 * v)
    assert abs(measured - e) < 0.01 * e, measured


@pytest.mark.parametrize("e", E_VALUES)
@pytest.mark.parametrize("p", [1.0, 0.64])
def test_binary_impact_particle_wall_restitution(e, p):
    """A particle lying flat hits the floor at 0.3 m/s (no gravity): e within 1 %."""
    sc = free_scene(1, restitution_pw=e, flat_ratio=p)
    sim = vg.Simulation(sc, seed=0, settle=False)
    b = sc.minor_radius
    sim.place([[0.2, b + 1e-4]], angles=[0.0], velocities=[[0.0, -0.3]])
    sim.advance(0.002)
    measured = sim.velocities[0, 1] / 0.3
    assert abs(measured - e) < 0.01 * e, measured


def test_energy_conserved_without_dissipation():
    """e = 1, mu = 0: a bouncing pile of ellipses in a closed box; drift < 0.5 % over 1e5 steps."""
    sc = small_scene(n_particles=24, flat_ratio=0.7, restitution_pp=1.0, restitution_pw=1.0,
                     friction_pp=0.0, friction_pw=0.0, right_end="wall", trough_length=0.08,
                     fill_width=0.08)
    sim = vg.Simulation(sc, seed=3, settle=False)
    rng = np.random.default_rng(0)
    sim.place(sim.positions, angles=sim.angles, velocities=rng.normal(0, 0.3, size=(24, 2)),
              angular_velocities=rng.normal(0, 30.0, size=24))
    sim.step(1)
    e0 = sim.energy()
    energies = []
    for _ in range(100):
        sim.step(1000)
        energies.append(sim.energy())
    drift = np.max(np.abs(np.array(energies) - e0)) / abs(e0)
    assert sim.solver_stats()["contacts"] >= 0
    assert drift < 5e-3, drift


def test_linear_momentum_conserved_in_a_pair_collision():
    """Oblique, spinning collision of two ellipses, no walls reached: 1e-10 relative."""
    sc = free_scene(2, flat_ratio=0.6, friction_pp=0.52, restitution_pp=0.62)
    sim = vg.Simulation(sc, seed=0, settle=False)
    r = sc.major_radius
    sim.place([[0.2, 0.05], [0.2 + 2.1 * r, 0.05 + 0.6 * r]], angles=[0.3, 1.2],
              velocities=[[0.4, 0.1], [-0.2, -0.3]], angular_velocities=[20.0, -35.0])
    m = sc.particle_mass
    p0 = m * sim.velocities.sum(axis=0)
    sim.advance(0.003)
    p1 = m * sim.velocities.sum(axis=0)
    assert sim.solver_stats()["solves"] > 10   # they really collided
    assert np.linalg.norm(p1 - p0) <= 1e-10 * np.linalg.norm(p0)


def _incline(alpha_deg, model, mu=0.25, duration=0.2):
    sc = small_scene(n_particles=1, rotation=False, trough_angle_deg=alpha_deg, friction_pw=mu,
                     friction_model=model, right_end="wall", trough_length=0.5, fill_width=0.1,
                     restitution_pw=0.3)
    sim = vg.Simulation(sc, seed=0, settle=False)
    b = sc.minor_radius
    sink = sc.particle_mass * sc.gravity * math.cos(sc.trough_angle) / sc.stiffness_pw
    sim.place([[0.3, b - sink]])
    sim.advance(0.02)
    x1, v1, t1 = sim.positions[0, 0], sim.velocities[0, 0], sim.time
    sim.advance(duration)
    x2, v2, t2 = sim.positions[0, 0], sim.velocities[0, 0], sim.time
    return sc, (v2 - v1) / (t2 - t1), x2 - x1, v2


@pytest.mark.parametrize("model", ["coulomb", "cundall_strack"])
@pytest.mark.parametrize("alpha_deg", [20.0, 30.0])
def test_block_slides_down_incline_with_coulomb_acceleration(model, alpha_deg):
    """Above arctan(mu): a = g (sin alpha - mu cos alpha) within 1 %."""
    sc, acc, _, _ = _incline(alpha_deg, model)
    a = math.radians(alpha_deg)
    expected = -sc.gravity * (math.sin(a) - sc.friction_pw * math.cos(a))
    assert abs(acc - expected) < 0.01 * abs(expected), (acc, expected)


def test_block_below_friction_angle_stays_put():
    """Below arctan(mu) = 14.0 deg (alpha = 10 deg).

    Cundall-Strack: displacement < 1 um over 0.2 s.  Regularised Coulomb has
    no static friction; it creeps at exactly v = g sin(alpha) / gamma_t
    (viscous branch), checked within 1 %.
    """
    sc, _, dx, _ = _incline(10.0, "cundall_strack")
    assert abs(dx) < 1e-6
    sc, _, _, v = _incline(10.0, "coulomb")
    creep = -sc.gravity * math.sin(math.radians(10.0)) / sc.tangential_damping
    assert abs(v - creep) < 0.01 * abs(creep), (v, creep)


def test_tilted_ellipse_comes_to_rest_on_its_major_axis():
    """Released at 50 deg just above a static floor it ends lying flat (|sin theta| < 0.01).

    Rolling without slip on a floor dissipates only through the normal
    dashpot and the regularised micro-slip, so the rocking decays slowly
    (amplitude 0.17 rad at 2 s, 0.014 at 20 s); e_pw = 0.3 and 30 s let it die out.
    """
    sc = small_scene(n_particles=1, flat_ratio=0.5, right_end="wall", trough_length=0.5,
                     fill_width=0.1, restitution_pw=0.3)
    sim = vg.Simulation(sc, seed=0, settle=False)
    th = math.radians(50.0)
    r, b = sc.major_radius, sc.minor_radius
    h = math.sqrt((r * math.sin(th)) ** 2 + (b * math.cos(th)) ** 2)
    sim.place([[0.25, h + 1e-4]], angles=[th])
    sim.advance(30.0)
    assert abs(math.sin(sim.angles[0])) < 0.01
    assert abs(sim.positions[0, 1] - b) < 1e-5
    assert np.linalg.norm(sim.velocities[0]) < 1e-3


def test_unstable_dt_raises_simulation_unstable():
    sc = small_scene(n_particles=20, right_end="wall", trough_length=0.1, fill_width=0.1)
    safe = auto_dt(sc)
    sim = vg.Simulation(sc.replace(dt=60 * safe), seed=0, settle=False)
    with pytest.raises(vg.SimulationUnstable) as info:
        sim.advance(0.3)
    err = info.value
    assert err.dt_used == pytest.approx(60 * safe)
    assert err.dt_safe == pytest.approx(safe)
    assert err.time > 0
    assert "dt" in str(err)
    with pytest.raises(vg.SimulationUnstable):   # a dead simulation stays dead
        sim.advance(0.01)


def test_default_dt_is_stable_for_the_same_scene():
    sc = small_scene(n_particles=20, right_end="wall", trough_length=0.1, fill_width=0.1)
    sim = vg.Simulation(sc, seed=0, settle=False)
    sim.advance(0.3)
    assert np.all(np.isfinite(sim.positions))
