"""Classical single-particle theory of vibratory conveying (rigid contact, one block).

This module owns the reference model the DEM is checked against: one block (a point
mass, no rotation) on a rigid trough floor, solved exactly piece by piece with event
location.  SI units throughout (m, s, m/s, rad; angles in arguments ``*_deg`` are degrees).

Model
-----
The trough translates along a line at angle ``beta`` to its floor, eq. (1) of the paper:
X = a cos(beta) sin(phi), Y = a sin(beta) sin(phi), phi = w t, w = 2 pi f.  The floor is
inclined by ``alpha`` (positive = conveying uphill), so in the trough frame gravity has
components -g sin(alpha) along and -g cos(alpha) normal to the floor.  Relative to the
trough (x along, y normal; u = x', v = y') the block feels, per unit mass,

    x'' = -g sin(alpha) + a w^2 cos(beta) sin(phi) + F_t/m
    y'' = -g cos(alpha) + a w^2 sin(beta) sin(phi) + N/m

Regimes (each has a relative acceleration A + B sin(phi), integrated in closed form):

* ``stick``: u = 0, friction F_t/m = g sin(alpha) - a w^2 cos(beta) sin(phi) as long as
  |F_t| <= mu N, with N/m = g cos(alpha) - a w^2 sin(beta) sin(phi) (= g cos(alpha) + Y'').
* forward / backward slip: F_t = -sign(u) mu N (kinetic Coulomb friction).
* free flight: N would become negative (sin(phi) > 1/Gamma), the block lifts off.
* impact on landing (relative normal velocity v_n < 0): normal impulse (1+e) m |v_n|;
  tangential impulse of magnitude <= mu (1+e) m |v_n| that stops the relative tangential
  velocity if it can (the block then sticks tangentially), else reduces it by that much.
  The block rebounds with e |v_n|; when the rebound falls below a tiny threshold
  (``chatter_threshold`` times max(a w, g/w)), the impact sequence is taken to have
  accumulated (chattering) and the block is put in contact.

Events -- N = 0 (lift-off), |F_t| = mu N (stick -> slip), u = 0 (slip -> stick or
reversal), y = 0 (landing) -- are located by sampling the analytic event function on a
grid (geometric near the segment start, T/512 after) and ``scipy.optimize.brentq`` on the
first bracketed sign change (time tolerance 1e-14 T).  Segments are also cut at every
period boundary, where the displacement and the Poincare-section state are recorded.

V_m is the mean relative displacement per second (= lab velocity along the floor, the
trough's own motion being periodic) over ``periods_average`` whole periods after
``periods_transient`` periods.  The orbit counts as converged when the per-period
displacement and section state repeat with some period m <= ``MAX_ORBIT`` over the whole
averaging window; V_m is then averaged over a whole number of orbit periods.

Public API: :func:`throw_number`, :func:`conveying_velocity` (-> :class:`TheoryResult`),
:func:`simulate_block` (-> :class:`BlockTrajectory`), :func:`multistability_scan`
(-> :class:`MultistabilityResult`), :func:`bouncing_orbit` (the closed-form orbit that
flies one period, -> :class:`BouncingOrbit`), and :func:`dem_conveying_velocity`, the
matching one-particle DEM measurement.  ``benchmarks/theory_report.py`` regenerates
the tables and the figure of ``docs/theory.md``; the solver itself is in
``vibrogym.theory.solver``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

__all__ = ["TheoryResult", "BlockTrajectory", "MultistabilityResult", "BouncingOrbit",
           "throw_number", "conveying_velocity", "simulate_block", "multistability_scan",
           "bouncing_orbit", "dem_conveying_velocity", "default_starts"]

from .. import validation as V
from .solver import BACKWARD, FLIGHT, FORWARD, MAX_ORBIT, block_params, segment_position, BlockSolver


def throw_number(amplitude: float, frequency: float, angle_deg: float,
                 trough_angle_deg: float = 0.0, gravity: float = 9.81) -> float:
    """Throw number Gamma = a w^2 sin(beta) / (g cos(alpha)) (-); > 1 means the block flies."""
    w = 2.0 * math.pi * frequency
    return amplitude * w * w * math.sin(math.radians(angle_deg)) / (
        gravity * math.cos(math.radians(trough_angle_deg)))


# --------------------------------------------------------------------------- results
@dataclass(frozen=True)
class BlockTrajectory:
    """Per-period record of one solve (SI units).

    ``displacement[k]``: relative (= lab, whole periods) displacement along the floor in
    period k (m); ``section[k]``: (mode, u, y, v) at the end of period k (mode codes
    0 stick, 1 forward slip, 2 backward slip, 3 flight); ``mode_time[k, mode]``: seconds
    spent in each mode; ``impacts[k]``: landings in period k.
    """
    period: float
    displacement: np.ndarray
    section: np.ndarray
    mode_time: np.ndarray
    impacts: np.ndarray


@dataclass(frozen=True)
class TheoryResult:
    """Steady conveying of one rigid block (see the module docstring).

    velocity: V_m (m/s), the mean velocity along the floor (lab frame) over the averaging
    periods; regime: 'stick' (never moves relative to the trough), 'slide' (slips, never
    flies), 'hop' (flies, periodic orbit), 'chaotic' (flies, no periodic orbit of period
    <= MAX_ORBIT found); throw_number: Gamma; flight_fraction, slip_fraction: share of the
    averaging time in flight / slipping on the floor; converged: the motion repeats with
    ``orbit_periods`` drive periods over the whole averaging window (0 if not);
    impacts_per_period: mean landings per period; period_velocity_std: standard deviation
    of the per-period velocities (m/s).
    """
    velocity: float
    regime: str
    throw_number: float
    flight_fraction: float
    slip_fraction: float
    converged: bool
    orbit_periods: int
    impacts_per_period: float
    period_velocity_std: float
    periods_average: int = 0
    trajectory: BlockTrajectory | None = field(default=None, repr=False, compare=False)


def default_starts(amplitude: float, frequency: float) -> list[tuple[float, float, float]]:
    """Initial conditions (phase rad, u m/s, v m/s) used by :func:`multistability_scan`.

    Rest on the floor at four phases, and launches with relative normal velocities of
    0.25, 0.5, 1 and 1.5 times a w at two phases, with a backward or forward tangential
    velocity of 0.5 a w.
    """
    aw = amplitude * 2.0 * math.pi * frequency
    starts = [(ph, 0.0, 0.0) for ph in (0.0, 0.5 * math.pi, math.pi, 1.5 * math.pi)]
    for k, c in enumerate((0.25, 0.5, 1.0, 1.5)):
        for ph in (0.0, math.pi):
            starts.append((ph, (-0.5 if k % 2 else 0.5) * aw, c * aw))
    return starts


def simulate_block(amplitude, frequency, angle_deg, mu, restitution, trough_angle_deg=0.0,
                   gravity=9.81, *, periods=300, initial=None, chatter_threshold=1e-6):
    """Integrate the rigid block for ``periods`` drive periods; returns a BlockTrajectory.

    ``initial`` = (phase rad, u m/s, v m/s): the block on the floor at drive phase
    ``phase`` with relative velocity u along and v >= 0 normal to the floor (v > 0: it
    takes off); default (0, 0, 0), at rest on the floor at phase 0.
    """
    p = block_params(amplitude, frequency, angle_deg, mu, restitution, trough_angle_deg, gravity,
                chatter_threshold)
    phase, u, v = (0.0, 0.0, 0.0) if initial is None else (float(c) for c in initial)
    if v < 0:
        V.invalid("initial normal velocity", v, ">= 0 (m/s)")
    disp, section, times, impacts = BlockSolver(p, phase, u, v).run(int(periods))
    return BlockTrajectory(p.T, disp, section, times, impacts)


def _orbit_period(disp, section, tol_d, tol_v):
    n = len(disp)
    for m in range(1, min(MAX_ORBIT, n // 2) + 1):
        if (np.all(np.abs(disp[m:] - disp[:-m]) <= tol_d)
                and np.all(section[m:, 0] == section[:-m, 0])
                and np.all(np.abs(section[m:, 1] - section[:-m, 1]) <= tol_v)
                and np.all(np.abs(section[m:, 3] - section[:-m, 3]) <= tol_v)):
            return m
    return 0


def conveying_velocity(amplitude: float, frequency: float, angle_deg: float, mu: float,
                       restitution: float, trough_angle_deg: float = 0.0, gravity: float = 9.81,
                       *, periods_transient: int = 150, periods_average: int = 100,
                       initial=None, chatter_threshold: float = 1e-6,
                       keep_trajectory: bool = False) -> TheoryResult:
    """Steady conveying velocity V_m (m/s) of the rigid block; see :class:`TheoryResult`.

    amplitude a (m), frequency f (Hz), drive angle beta to the floor (deg), friction mu,
    normal restitution e in [0, 1), trough angle alpha (deg, positive uphill), gravity
    (m/s^2).  ``initial`` as in :func:`simulate_block`.
    """
    if periods_average < 1 or periods_transient < 0:
        raise ValueError(f"periods_average = {periods_average!r} must be >= 1 and "
                         f"periods_transient = {periods_transient!r} >= 0")
    traj = simulate_block(amplitude, frequency, angle_deg, mu, restitution, trough_angle_deg,
                          gravity, periods=periods_transient + periods_average, initial=initial,
                          chatter_threshold=chatter_threshold)
    T = traj.period
    disp = traj.displacement[periods_transient:]
    sec = traj.section[periods_transient:]
    times = traj.mode_time[periods_transient:].sum(axis=0)
    w = 2.0 * math.pi * frequency
    v_scale = max(amplitude * w, gravity / w)
    m = _orbit_period(disp, sec, 1e-6 * v_scale * T, 1e-6 * v_scale)
    used = disp[len(disp) - (len(disp) // m) * m:] if m else disp
    velocity = float(np.mean(used) / T)
    total = times.sum()
    flight = float(times[FLIGHT] / total)
    slip = float((times[FORWARD] + times[BACKWARD]) / total)
    if flight > 0.0:
        regime = "hop" if m else "chaotic"
    elif slip > 0.0:
        regime = "slide"
    else:
        regime = "stick"
    return TheoryResult(velocity, regime, throw_number(amplitude, frequency, angle_deg,
                                                       trough_angle_deg, gravity),
                        flight, slip, bool(m), int(m),
                        float(traj.impacts[periods_transient:].mean()),
                        float(np.std(disp / T)), int(periods_average),
                        traj if keep_trajectory else None)


@dataclass(frozen=True)
class MultistabilityResult:
    """V_m of one drive from several starts.

    starts: the (phase, u, v) initial conditions; velocities (m/s) and converged flags per
    start; orbits: the distinct converged V_m values (m/s, clustered within ``tol``);
    spread: max - min of the converged V_m (m/s); multistable: more than one orbit.
    """
    throw_number: float
    starts: list
    velocities: np.ndarray
    converged: np.ndarray
    regimes: list
    orbits: list
    spread: float
    multistable: bool


def multistability_scan(amplitude: float, frequency: float, angle_deg: float, mu: float,
                        restitution: float, trough_angle_deg: float = 0.0,
                        gravity: float = 9.81, *, starts=None, periods_transient: int = 300,
                        periods_average: int = 100, tol: float = 2e-4) -> MultistabilityResult:
    """Run :func:`conveying_velocity` from several starts and report the spread of V_m.

    ``starts`` defaults to :func:`default_starts`; ``tol`` (m/s) is the V_m difference
    below which two converged orbits count as the same.
    """
    starts = default_starts(amplitude, frequency) if starts is None else list(starts)
    res = [conveying_velocity(amplitude, frequency, angle_deg, mu, restitution, trough_angle_deg,
                              gravity, periods_transient=periods_transient,
                              periods_average=periods_average, initial=s) for s in starts]
    vel = np.array([r.velocity for r in res])
    conv = np.array([r.converged for r in res])
    orbits: list[float] = []
    for v in sorted(vel[conv]):
        if not orbits or v - orbits[-1] > tol:
            orbits.append(float(v))
    spread = float(vel[conv].max() - vel[conv].min()) if conv.any() else math.nan
    return MultistabilityResult(throw_number(amplitude, frequency, angle_deg, trough_angle_deg,
                                             gravity), starts, vel, conv,
                                [r.regime for r in res], orbits, spread, len(orbits) > 1)


@dataclass(frozen=True)
class BouncingOrbit:
    """The closed-form period-1 bouncing orbit (see :func:`bouncing_orbit`).

    velocity: V_m (m/s); launch_phase: drive phase (rad) of the impact / take-off;
    launch_velocity: relative normal take-off velocity e g cos(alpha) T/(1+e) (m/s);
    min_throw_number: pi (1-e)/(1+e), the smallest Gamma at which it exists.
    """
    velocity: float
    launch_phase: float
    launch_velocity: float
    min_throw_number: float


def bouncing_orbit(amplitude: float, frequency: float, angle_deg: float, mu: float,
                   restitution: float, trough_angle_deg: float = 0.0,
                   gravity: float = 9.81) -> BouncingOrbit | None:
    """Closed-form orbit that flies exactly one period between impacts, or None.

    The block takes off at phase phi0 with zero relative tangential velocity (the
    previous impact stopped it) and relative normal velocity v0.  Over one whole period
    the sinusoidal terms integrate to zero in the velocity, so it lands with
    v_n = v0 - g cos(alpha) T; periodicity v0 = e |v_n| gives v0 = e g cos(alpha) T/(1+e),
    and y(T) = 0 gives a w sin(beta) cos(phi0) = g cos(alpha) T/2 - v0.  The landing
    tangential velocity -g sin(alpha) T is stopped by the impulse if tan|alpha| <= mu.
    Then V_m = a w cos(beta) cos(phi0) - g sin(alpha) T/2
             = g T [cot(beta) cos(alpha) (1-e) / (2 (1+e)) - sin(alpha)/2],
    independent of the amplitude; it exists for Gamma >= pi (1-e)/(1+e).  Existence
    is checked (including that the block stays above the floor in flight); stability
    is not -- run :func:`conveying_velocity` with ``initial=(launch_phase, 0,
    launch_velocity)`` to see whether the orbit attracts.
    """
    p = block_params(amplitude, frequency, angle_deg, mu, restitution, trough_angle_deg, gravity, 1e-6)
    if p.ay <= 0.0 or abs(p.gt) > p.mu * p.gn:
        return None
    v0 = p.e * p.gn * p.T / (1.0 + p.e)
    c = (0.5 * p.gn * p.T - v0) * p.w / p.ay          # a w sin(beta) = ay / w
    if c > 1.0:
        return None
    phi0 = math.acos(c)
    tau = np.linspace(0.0, p.T, 2001)[1:-1]
    if np.any(segment_position(tau, 0.0, v0, -p.gn, p.ay, p.w, phi0) <= 0.0):
        return None
    return BouncingOrbit(float(p.ax / p.w * c - 0.5 * p.gt * p.T), phi0, v0,
                         math.pi * (1.0 - p.e) / (1.0 + p.e))


# ------------------------------------------------------------------ DEM counterpart
# Regularised Coulomb friction with gamma_t = 1e5 1/s: the scene default 1e4 lets the
# block creep ~ a w^2 cos(beta)/gamma_t relative to the floor while "stuck" and smears
# each slip reversal over ~1e-4 s, which costs up to 5 % of V_m in the sliding regime;
# 1e5 is still resolved by the automatic dt (gamma_t dt = 0.4) and converged in dt.
# Cundall-Strack (k_t = 2/7 k_n) was 3-4 % off: its tangential spring rings at ~3 % of
# the drive period.  See docs/theory.md.
DEM_FRICTION = {"friction_model": "coulomb", "tangential_damping": 1e5}


def dem_conveying_velocity(amplitude: float, frequency: float, angle_deg: float, mu: float,
                           restitution: float, trough_angle_deg: float = 0.0, *,
                           transient: float = 0.5, duration: float = 1.0, seed: int = 0,
                           launch=None, **scene_changes):
    """V_m (m/s) and its standard error from the one-particle DEM (``single`` scene).

    The scene gets ``restitution_pw``, ``friction_pw``, ``trough_angle_deg`` and, unless
    overridden by ``scene_changes``, the friction of ``DEM_FRICTION``.  The block settles,
    the drive ramps up, ``transient`` seconds pass, then V_m is measured over
    ``duration`` seconds.  ``launch`` = (phase rad, u, v) as ``initial`` of
    :func:`simulate_block`: after the ramp the block is put on the floor at that drive
    phase with that velocity relative to the trough.
    """
    from ..dem.drive import drive_phase
    from ..scene import load_scene
    from ..drive_rules import DEFAULT_RAMP_TIME
    from ..simulation import Simulation
    changes = dict(DEM_FRICTION)
    changes.update(scene_changes)
    sc = load_scene("single").replace(restitution_pw=restitution, friction_pw=mu,
                                      trough_angle_deg=trough_angle_deg, **changes)
    sim = Simulation(sc, seed=seed)
    sim.set_drive(amplitude=amplitude, frequency=frequency, angle_deg=angle_deg)
    if launch is not None:
        sim.advance(DEFAULT_RAMP_TIME)
        phase, u, v = (float(c) for c in launch)
        now = drive_phase(sim.time, sim.world.drive) % (2.0 * math.pi)
        w = 2.0 * math.pi * frequency
        sim.step(int(round(((phase - now) % (2.0 * math.pi)) / w / sim.dt)))
        _, ves_y, ves_vx, ves_vy = sim.vessel
        pos = sim.positions
        pos[0, 1] = ves_y + sc.minor_radius
        sim.place(pos, velocities=[[ves_vx + u, ves_vy + v]])
    sim.advance(transient)
    res = sim.measure(duration)
    return res.conveying_velocity, res.conveying_velocity_stderr


# ------------------------------------------------------------ docs/theory.md tables
# (a m, f Hz, beta deg, mu, e, alpha deg): sliding (Gamma < 1) and low-restitution hopping
# (e <= 0.3, Gamma <= 1.45, where V_m depends neither on the start nor on e)
COMPARISON_POINTS = {
    "slide": [(4e-5, 100.0, 30.0, 0.25, 0.3, 0.0), (2e-4, 30.0, 10.0, 0.4, 0.3, 0.0),
              (1e-4, 50.0, 20.0, 0.5, 0.3, 5.0), (5e-4, 20.0, 40.0, 0.3, 0.3, 0.0)],
    "hop": [(7e-5, 100.0, 30.0, 0.25, 0.3, 0.0), (4.5e-5, 100.0, 45.0, 0.5, 0.1, 0.0),
            (3.5e-4, 50.0, 20.0, 0.4, 0.3, 0.0), (1.9e-4, 60.0, 30.0, 0.5, 0.05, 0.0),
            (2e-4, 80.0, 15.0, 0.3, 0.2, 0.0)],
}
# Gamma 1.6 - 1.8, still a unique orbit: the rigid V_m is steep or discontinuous in a and e
SENSITIVE_POINTS = {
    "hop": [(7.952e-5, 100.0, 30.0, 0.25, 0.3, 0.0), (8.946e-5, 100.0, 30.0, 0.25, 0.1, 0.0),
            (6e-5, 100.0, 45.0, 0.5, 0.1, 0.0), (4.650e-4, 50.0, 20.0, 0.4, 0.3, 0.0),
            (2.4e-4, 80.0, 15.0, 0.3, 0.3, 0.0)],
}
