"""Contact parameters derived from a scene: damping from restitution, time step.

Damping.  With tension clipped (f_N >= 0) a linear spring-dashpot contact ends
when the *force* returns to zero, which happens before the overlap does, so
eq. (11) of the paper rebounds with a higher restitution than asked
(0.62 -> ~0.65).  Here the damping ratio zeta is solved from the exact
rebound velocity of the no-tension oscillator (see arXiv:2204.10917, without
gravity): with w_d = w0 sqrt(1 - zeta^2) the force vanishes first at
w_d t* = pi - atan2(2 zeta sqrt(1 - zeta^2), 1 - 2 zeta^2), and
e(zeta) = exp(-zeta w0 t*) |cos(w_d t*) - zeta/sqrt(1 - zeta^2) sin(w_d t*)|.
The dashpot coefficient of a contact is c = 2 zeta sqrt(m_eff k) with the
pair's reduced mass m_eff (the particle mass for a wall).

Time step.  The shortest contact duration pi sqrt(m_eff/k) is taken over the
particle-particle and particle-wall contacts with the *smallest* effective
mass a contact point can see: 1/m_eff = 1/m + l^2/I per body with the longest
lever arm l = r (a tangential or rotational mode at a flat ellipse's tip is
faster than the normal mode through the centre).  The automatic step is
``dt_fraction`` times that duration.  The regularised Coulomb friction
(``coulomb``) integrates its viscous branch implicitly
(``vibrogym.dem.forces.implicit_coulomb_force``), so gamma_t does not limit dt;
the explicit dashpot of ``cundall_strack`` still caps dt at the resolution of
its rate gamma_t (1 + m r^2/I).
"""
from __future__ import annotations

import math

from . import validation as V
from .scene import Scene


def rebound_restitution(zeta: float) -> float:
    """Restitution realised by a no-tension linear spring-dashpot of damping ratio zeta."""
    if zeta <= 0.0:
        return 1.0
    if zeta >= 1.0:
        raise ValueError(f"damping ratio zeta = {zeta!r} must be < 1 (underdamped)")
    root = math.sqrt(1.0 - zeta * zeta)
    theta = math.pi - math.atan2(2.0 * zeta * root, 1.0 - 2.0 * zeta * zeta)
    return math.exp(-zeta * theta / root) * abs(math.cos(theta) - zeta / root * math.sin(theta))


def damping_ratio(restitution: float) -> float:
    """Damping ratio zeta whose no-tension rebound has the given restitution e in (0, 1]."""
    V.number("restitution", restitution, "a finite number in (0, 1]", lambda v: 0.0 < v <= 1.0)
    if restitution == 1.0:
        return 0.0
    lo, hi = 0.0, 0.999999
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if rebound_restitution(mid) > restitution:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def paper_damping_ratio(restitution: float) -> float:
    """Damping ratio of the paper's eq. (11), c = 2 sqrt(m k)/sqrt(1 + (pi/ln e)^2)."""
    if restitution >= 1.0:
        return 0.0
    return 1.0 / math.sqrt(1.0 + (math.pi / math.log(restitution)) ** 2)


def min_effective_masses(scene: Scene) -> tuple[float, float]:
    """Smallest effective mass (kg) a particle-particle and a particle-wall contact can see."""
    m = scene.particle_mass
    inv = 1.0 / m
    if scene.rotation:
        inv += scene.major_radius ** 2 / scene.particle_inertia
    return 1.0 / (2.0 * inv), 1.0 / inv


def contact_duration(scene: Scene) -> float:
    """Shortest contact duration pi sqrt(m_eff/k) (s) over the scene's contacts."""
    m_pp, m_pw = min_effective_masses(scene)
    return min(math.pi * math.sqrt(m_pp / scene.stiffness_pp),
               math.pi * math.sqrt(m_pw / scene.stiffness_pw))


def normal_contact_duration(scene: Scene, wall: bool = False) -> float:
    """Duration (s) of an undamped central impact: pi sqrt(m_eff/k)."""
    m = scene.particle_mass
    if wall:
        return math.pi * math.sqrt(m / scene.stiffness_pw)
    return math.pi * math.sqrt(0.5 * m / scene.stiffness_pp)


TANGENTIAL_MARGIN = 0.5   # largest gamma_t-rate x dt of an explicit viscous friction term


def tangential_rate(scene: Scene) -> float:
    """Decay rate (1/s) of slip under the viscous branch of regularised Coulomb friction.

    f_t = -gamma_t m_eff v_t acting through the tangential effective mass
    (lever arm up to r) gives d v_t/dt = -gamma_t (1 + m r^2 / I) v_t for a pair
    and for a wall contact alike (without rotation the factor is 1).
    """
    lever = scene.particle_mass * scene.major_radius ** 2 / scene.particle_inertia \
        if scene.rotation else 0.0
    return scene.tangential_damping * (1.0 + lever)


def auto_dt(scene: Scene) -> float:
    """The automatic time step (s).

    ``dt_fraction`` x the shortest contact duration (normal mode, and the
    rotational mode of a contact at a flat ellipse's tip through the lever arm r
    in the effective mass).  For ``cundall_strack`` also at most
    ``TANGENTIAL_MARGIN`` / ``tangential_rate``, so that its explicit viscous
    term is resolved (beyond rate x dt = 2 it chatters between +-mu f_N; the
    limit binds from gamma_t ~ 7e4 1/s for the paper disks).  ``coulomb`` has
    no such limit: its viscous branch is implicit and stable at any gamma_t dt.
    """
    dt = scene.dt_fraction * contact_duration(scene)
    if scene.friction_model == "cundall_strack":
        rate = tangential_rate(scene)
        if rate > 0.0:
            dt = min(dt, TANGENTIAL_MARGIN / rate)
    return dt


def scene_dt(scene: Scene) -> float:
    """The time step (s) a simulation of this scene uses."""
    return scene.dt if scene.dt is not None else auto_dt(scene)
