"""Regularised Coulomb friction with an implicit viscous branch (issue 13 item 3).

``coulomb`` integrates f_T = -sign(v_t) min(mu f_N, gamma_t m_eff |v_t|) with a
backward-Euler viscous branch (vibrogym.dem.forces.implicit_coulomb_force), so
gamma_t no longer caps dt.  References: the analytic laws and the explicit law
as written (kernel switch FRICTION_COULOMB_EXPLICIT) at the paper's default dt.
"""
import math

import numpy as np
import pytest

import vibrogym as vg
from vibrogym.contact_params import auto_dt, contact_duration
from vibrogym.dem import layout as L
from vibrogym.dem.forces import implicit_coulomb_force

LARGE = 8.0     # dt factor over the paper's default dt fraction (0.05 -> 0.4 contact durations)


def _sim(scene, factor=1.0, explicit=False, settle=False):
    sim = vg.Simulation(scene.replace(dt=factor * auto_dt(scene)), seed=0, settle=settle)
    if explicit:
        sim.world.cfg[L.C_FRICTION] = L.FRICTION_COULOMB_EXPLICIT
    return sim


def _incline(alpha_deg, factor=1.0, explicit=False, duration=0.2, **changes):
    """Mean velocity (m/s) down the incline (x < 0) of a block resting on the floor."""
    sc = vg.load_scene("single").replace(trough_angle_deg=alpha_deg, **changes)
    sim = _sim(sc, factor, explicit)
    sink = sc.particle_mass * sc.gravity * math.cos(sc.trough_angle) / sc.stiffness_pw
    sim.place([[0.05, sc.minor_radius - sink]], angles=[0.0])
    sim.advance(0.02)
    x1, u1, t1 = sim.unwrapped_x[0], sim.velocities[0, 0], sim.time
    sim.advance(duration)
    x2, u2, t2 = sim.unwrapped_x[0], sim.velocities[0, 0], sim.time
    return sc, (x2 - x1) / (t2 - t1), (u2 - u1) / (t2 - t1)


def test_law_is_backward_euler_and_never_reverses_the_free_slip():
    m_t, c, dt = 0.002, 0.01 * 1e4, 1e-5            # compliance 1/m_t, c = gamma m_eff
    comp = 1.0 / m_t
    for v_free in (1e-4, -3e-3):
        f = implicit_coulomb_force(v_free, 1e3, 0.5, 1e4, 0.01, comp, 0.0, dt, 0.0)
        v_end = v_free + dt * comp * f
        assert f == pytest.approx(-c * v_end, rel=1e-12)          # implicit in the end slip
        assert 0.0 <= v_end / v_free < 1.0                        # slip reduced, never reversed
    # sliding branch: capped at mu f_N, sign of the free slip
    assert implicit_coulomb_force(0.5, 10.0, 0.3, 1e4, 0.01, comp, 0.0, dt, 0.0) == -3.0
    # steady creep (forces balanced, so the predicted slip is the slip v): the force is
    # exactly the viscous -c v, whatever dt
    v = 2e-4
    for step in (dt, 1e3 * dt):
        f_prev = -c * v
        assert implicit_coulomb_force(v, 1e3, 0.5, 1e4, 0.01, comp, f_prev, step, step) == \
            pytest.approx(f_prev, rel=1e-12)


@pytest.mark.parametrize("rotation,p", [(False, 1.0), (True, 0.64)])
def test_static_friction_holds_on_an_incline_at_a_large_dt(rotation, p):
    """Below arctan(mu_pw) = 14 deg (alpha = 10 deg): creep at 8x the default dt no larger
    than the paper preset's (explicit law, default dt), within 0.1 %.  The regularised law
    creeps at g sin(alpha) / gamma_t for a block; the flat ellipse creeps faster (its
    single contact point tilts it) but equally with both laws."""
    _, ref, _ = _incline(10.0, 1.0, explicit=True, rotation=rotation, flat_ratio=p)
    sc, new, _ = _incline(10.0, LARGE, rotation=rotation, flat_ratio=p)
    assert ref < 0.0 and new < 0.0
    assert abs(new) <= abs(ref) * 1.001, (new, ref)
    if not rotation:
        creep = sc.gravity * math.sin(sc.trough_angle) / sc.tangential_damping
        assert abs(new + creep) < 0.01 * creep, (new, creep)


def test_stiff_regularisation_creeps_at_its_rate_without_a_dt_cap():
    """gamma_t = 1e8 1/s (almost sign(v_t)) with the automatic dt, now gamma_t dt ~ 400:
    the block creeps at exactly g sin(alpha) / gamma_t (1 %), nothing chatters."""
    sc, v, _ = _incline(10.0, 1.0, duration=0.05, tangential_damping=1e8)
    assert auto_dt(sc) * sc.tangential_damping > 100.0
    creep = sc.gravity * math.sin(sc.trough_angle) / sc.tangential_damping
    assert abs(v + creep) < 0.01 * creep, (v, creep)


@pytest.mark.parametrize("alpha_deg", [20.0, 30.0])
def test_sliding_block_has_the_coulomb_acceleration_at_a_large_dt(alpha_deg):
    """Above the friction angle at 8x the default dt: a = g (sin alpha - mu cos alpha), 1 %."""
    sc, _, acc = _incline(alpha_deg, LARGE, rotation=False)
    a = math.radians(alpha_deg)
    expected = -sc.gravity * (math.sin(a) - sc.friction_pw * math.cos(a))
    assert abs(acc - expected) < 0.01 * abs(expected), (acc, expected)


def _free(n, **changes):
    base = dict(n_particles=n, gravity=0.0, right_end="wall", trough_length=0.5, fill_width=0.1)
    base.update(changes)
    return vg.load_scene("paper").replace(**base)


@pytest.mark.parametrize("p", [1.0, 0.64])
def test_binary_impact_restitution_matches_the_explicit_law(p):
    """Head-on pair impact along the major axes with a slight tangential velocity, so
    friction acts: the realised e of both laws within 1 % of each other (paper dt), and
    of e_pp = 0.62 within 2 %."""
    sc = _free(2, flat_ratio=p, restitution_pp=0.62)
    r = sc.major_radius
    out = []
    for explicit in (False, True):
        sim = _sim(sc, explicit=explicit)
        sim.place([[0.2, 0.05], [0.2 + 2 * r + 1e-4, 0.05]], angles=[0.0, 0.0],
                  velocities=[[0.3, 0.02], [-0.3, 0.0]])
        sim.advance(0.002)
        (u1, _), (u2, _) = sim.velocities
        out.append((u2 - u1) / 0.6)
    assert abs(out[0] - out[1]) < 0.01 * out[1], out
    assert abs(out[0] - 0.62) < 0.02 * 0.62, out


@pytest.mark.parametrize("p", [1.0, 0.64])
@pytest.mark.parametrize("vx", [0.1, 0.3, 1.5])
def test_oblique_wall_impact_tangential_impulse_matches_the_explicit_law(p, vx):
    """A particle hits the floor at (vx, -0.3) m/s: the tangential impulse m dvx and the
    spin it picks up agree with the explicit law within 1 % (paper dt).  vx = 0.1 and 0.3
    end the impact rolling (the sticking branch acts), 1.5 slides throughout."""
    sc = _free(1, flat_ratio=p)
    out = []
    for explicit in (False, True):
        sim = _sim(sc, explicit=explicit)
        sim.place([[0.2, sc.minor_radius + 1e-4]], angles=[0.0], velocities=[[vx, -0.3]])
        sim.advance(0.002)
        out.append((sc.particle_mass * (sim.velocities[0, 0] - vx), sim.angular_velocities[0]))
    (j_new, w_new), (j_old, w_old) = out
    assert j_old < 0.0
    assert abs(j_new - j_old) < 0.01 * abs(j_old), out
    assert abs(w_new - w_old) < 0.01 * abs(w_old), out


def test_dense_bed_with_stiff_regularisation_is_stable_at_the_automatic_dt():
    """The environment's bed (periodic scene) with gamma_t = 1e8 1/s, gamma_t dt ~ 200,
    driven at the corners of the action range: no guard trip, finite, slow."""
    sc = vg.load_scene("periodic").replace(tangential_damping=1e8)
    assert auto_dt(sc) == pytest.approx(sc.dt_fraction * contact_duration(sc))
    sim = vg.Simulation(sc, seed=0)
    for a, f in [(2e-5, 40.0), (3e-4, 120.0)]:
        sim.set_drive(a, f, 30.0)
        sim.advance(0.05)
    assert np.all(np.isfinite(sim.positions))
    assert sim.stats().max_speed < 2.0
