"""Force laws: restitution calibration, Hertz line contact, friction caps."""
import math

import pytest

import vibrogym as vg
from vibrogym.contact_params import (damping_ratio, paper_damping_ratio,
                                     rebound_restitution)
from vibrogym.dem.forces import hertz_line_force, tangential_force

from conftest import small_scene


@pytest.mark.parametrize("e", [0.3, 0.62, 0.76, 0.95])
def test_calibrated_damping_realises_restitution_and_paper_formula_does_not(e):
    assert rebound_restitution(damping_ratio(e)) == pytest.approx(e, rel=1e-9)
    # the known trap: eq. (11) with tension clipped rebounds too high
    assert rebound_restitution(paper_damping_ratio(e)) > e + 1e-4


def test_hertz_line_force_solves_johnson_relation():
    length, modulus = 0.08, 5.8e6 / 0.08
    for rho1, rho2 in [(0.005, 0.005), (0.002, 0.01), (0.005, 0.005 * 0.64 ** 2)]:
        for overlap in [1e-8, 1e-7, 1e-6, 1e-5]:
            force, tangent = hertz_line_force(overlap, length, modulus, rho1, rho2)
            p = force / length
            r_star = rho1 * rho2 / (rho1 + rho2)
            a = math.sqrt(4.0 * p * r_star / (math.pi * modulus))
            back = p / (math.pi * modulus) * (math.log(4 * rho1 / a) + math.log(4 * rho2 / a) - 1)
            assert back == pytest.approx(overlap, rel=1e-9)
            # tangent stiffness = dF/d(overlap), checked by finite differences
            f2, _ = hertz_line_force(overlap * 1.001, length, modulus, rho1, rho2)
            assert (f2 - force) / (overlap * 0.001) == pytest.approx(tangent, rel=2e-3)


def test_hertz_particle_rests_on_floor_with_the_law_s_overlap():
    sc = small_scene(n_particles=1, normal_model="hertz", right_end="wall", trough_length=0.2,
                     fill_width=0.1, restitution_pw=0.3)
    sim = vg.Simulation(sc, seed=0, settle=False)
    sim.place([[0.1, sc.minor_radius]])
    sim.advance(0.2)
    overlap = sc.minor_radius - sim.positions[0, 1]
    weight = sc.particle_mass * sc.gravity
    force, _ = hertz_line_force(overlap, sc.length, sc.stiffness_pw / sc.length,
                                sc.major_radius, sc.major_radius)
    assert force == pytest.approx(weight, rel=1e-3)


def test_friction_caps_at_mu_fn_and_opposes_slip():
    for model in (0, 1):
        f_t, _ = tangential_force(model, 0.5, 10.0, 0.3, 1e4, 0.01, 0.0, 1e6, 1e-3)
        assert f_t == pytest.approx(-3.0)
        f_t, _ = tangential_force(model, -0.5, 10.0, 0.3, 1e4, 0.01, 0.0, 1e6, 1e-3)
        assert f_t == pytest.approx(3.0)
    # regularised Coulomb below the cap is viscous: -gamma m v
    f_t, _ = tangential_force(0, 1e-3, 10.0, 0.3, 1e4, 0.01, 0.0, 1e6, 1e-3)
    assert f_t == pytest.approx(-0.1)


def test_auto_dt_covers_stiff_tangential_damping():
    """gamma_t = 1e6 1/s, Cundall-Strack (explicit dashpot): the viscous friction rate, not
    the contact duration, sets dt.  (``coulomb`` is implicit: tests/test_implicit_friction.py.)"""
    from vibrogym.contact_params import TANGENTIAL_MARGIN, auto_dt, contact_duration, tangential_rate
    sc = small_scene(n_particles=6, tangential_damping=1e6, right_end="wall", trough_length=0.1,
                     fill_width=0.1, friction_model="cundall_strack")
    assert auto_dt(sc) == pytest.approx(TANGENTIAL_MARGIN / tangential_rate(sc))
    assert auto_dt(sc) < sc.dt_fraction * contact_duration(sc)
    sim = vg.Simulation(sc, seed=0)        # settles without tripping the guard
    sim.set_drive(1e-4, 100.0, 30.0)
    sim.advance(0.05)
    # the paper default is limited by the contact duration
    paper = vg.load_scene("paper")
    assert auto_dt(paper) == pytest.approx(paper.dt_fraction * contact_duration(paper))
