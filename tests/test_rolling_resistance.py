"""Rolling resistance for disks (``Scene.rolling_resistance``, model A of Ai et al. 2011)
against the single-disk theory of a rolling cylinder under a constant resisting torque.

A disk (I = m r^2 / 2) rolling without slip under M = mu_r r m g cos(alpha) on an incline
alpha: m a = m g sin(alpha) - F, I a / r = F r - M  =>  a = (2/3) g (sin(alpha) - mu_r cos(alpha)).
On the flat it decelerates at (2/3) mu_r g; on an incline below arctan(mu_r) a disk at rest
stays at rest; mu_r = 0 keeps today's behaviour (free rolling, a = (2/3) g sin(alpha)).
"""
import math

import numpy as np
import pytest

import vibrogym as vg

from conftest import small_scene


def _disk(alpha_deg, mu_r, v0=0.0, friction_pw=0.5):
    sc = small_scene(n_particles=1, flat_ratio=1.0, trough_angle_deg=alpha_deg,
                     friction_pw=friction_pw, rolling_resistance=mu_r, right_end="wall",
                     trough_length=1.0, fill_width=0.1, restitution_pw=0.3)
    sim = vg.Simulation(sc, seed=0, settle=False)
    r = sc.major_radius
    sink = sc.particle_mass * sc.gravity * math.cos(sc.trough_angle) / sc.stiffness_pw
    # rolling without slip: w = -v / r (x along the floor, spin positive counter-clockwise)
    sim.place([[0.5, r - sink]], velocities=[[v0, 0.0]], angular_velocities=[-v0 / r])
    return sc, sim


def _acceleration(sim, warm=0.02, span=0.1):
    sim.advance(warm)
    v1, t1 = sim.velocities[0, 0], sim.time
    sim.advance(span)
    return (sim.velocities[0, 0] - v1) / (sim.time - t1)


@pytest.mark.parametrize("mu_r", [0.05, 0.2])
def test_rolling_disk_on_the_flat_decelerates_at_two_thirds_mu_r_g(mu_r):
    sc, sim = _disk(0.0, mu_r, v0=0.5)
    acc = _acceleration(sim)
    expected = -2.0 / 3.0 * mu_r * sc.gravity
    assert abs(acc - expected) < 0.01 * abs(expected), (acc, expected)
    # still rolling without slip (the contact point at rest) within 1e-3 of the speed
    v, w, r = sim.velocities[0, 0], sim.angular_velocities[0], sc.major_radius
    assert abs(v + w * r) < 1e-3 * abs(v)


@pytest.mark.parametrize("alpha_deg", [10.0, 20.0])
def test_rolling_disk_down_an_incline_follows_the_rolling_theory(alpha_deg):
    mu_r = 0.1                       # arctan(0.1) = 5.7 deg < alpha
    sc, sim = _disk(alpha_deg, mu_r)
    acc = _acceleration(sim)
    a = math.radians(alpha_deg)
    expected = -2.0 / 3.0 * sc.gravity * (math.sin(a) - mu_r * math.cos(a))
    assert abs(acc - expected) < 0.01 * abs(expected), (acc, expected)


def test_disk_below_the_rolling_angle_stays_at_rest_and_without_resistance_rolls():
    """alpha = 4 deg < arctan(0.1) = 5.7 deg: the disk creeps no more than 1e-4 m/s (the
    regularised Coulomb branch's creep g sin(alpha) / gamma_t is 7e-5 m/s); with mu_r = 0 it
    rolls off at (2/3) g sin(alpha) within 1 %."""
    _, sim = _disk(4.0, 0.1)
    sim.advance(0.2)
    assert abs(sim.velocities[0, 0]) < 1e-4
    assert abs(sim.angular_velocities[0]) * 0.005 < 1e-4
    sc, sim = _disk(4.0, 0.0)
    acc = _acceleration(sim)
    expected = -2.0 / 3.0 * sc.gravity * math.sin(math.radians(4.0))
    assert abs(acc - expected) < 0.01 * abs(expected), (acc, expected)


def _spinning_pair(mu_r):
    """Two spinning disks meeting head-on in free space; returns (sim, scene) after the
    impact and the linear and angular momenta (about the origin) before it."""
    sc = small_scene(n_particles=2, gravity=0.0, right_end="wall", trough_length=0.5,
                     fill_width=0.1, flat_ratio=1.0, rolling_resistance=mu_r,
                     restitution_pp=0.3)
    sim = vg.Simulation(sc, seed=0, settle=False)
    r = sc.major_radius
    sim.place([[0.2, 0.05], [0.2 + 2 * r + 1e-4, 0.05]], velocities=[[0.05, 0.0], [-0.05, 0.0]],
              angular_velocities=[30.0, 10.0])
    before = _momenta(sim, sc)
    sim.advance(0.01)
    return sim, sc, before


def _momenta(sim, sc):
    m, r = sc.particle_mass, sc.major_radius
    x, v, w = sim.positions, sim.velocities, sim.angular_velocities
    lin = m * v.sum(axis=0)
    ang = float(np.sum(0.5 * m * r * r * w + m * (x[:, 0] * v[:, 1] - x[:, 1] * v[:, 0])))
    kin = float(0.5 * m * np.sum(v ** 2) + 0.25 * m * r * r * np.sum(w ** 2))
    return lin, ang, kin


def test_rolling_resistance_torques_are_equal_and_opposite_and_only_dissipate():
    """Two spinning disks collide in free space: with mu_r = 0.3 the linear and the angular
    momentum (spin + orbital, about the origin) are conserved to round-off -- the resisting
    torques on the two bodies are equal and opposite -- the relative spin drops more and the
    kinetic energy after the impact is below the mu_r = 0 impact's."""
    sim0, sc, before0 = _spinning_pair(0.0)
    sim1, _, before1 = _spinning_pair(0.3)
    lin, ang, kin = _momenta(sim1, sc)
    assert np.linalg.norm(lin - before1[0]) <= 1e-10 * np.linalg.norm(before1[0])
    assert abs(ang - before1[1]) <= 1e-9 * abs(before1[1])
    kin0 = _momenta(sim0, sc)[2]
    assert kin < kin0 < before0[2]
    spin0 = abs(np.diff(sim0.angular_velocities)[0])
    spin1 = abs(np.diff(sim1.angular_velocities)[0])
    assert spin1 < spin0


def test_rolling_resistance_is_validated():
    with pytest.raises(ValueError, match="rolling_resistance"):
        small_scene(rolling_resistance=-0.1)
    with pytest.raises(ValueError, match="rolling_resistance"):
        small_scene(rolling_resistance=1.5)
    with pytest.raises(ValueError, match="rolling_resistance.*rotation"):
        small_scene(rolling_resistance=0.1, rotation=False)
    with pytest.raises(ValueError, match="rolling_resistance.*cundall_strack"):
        small_scene(rolling_resistance=0.1, friction_model="cundall_strack")
