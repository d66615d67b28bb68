"""Resonant tray: the vessel as a mass on springs along the drive line, driven by a force.

This module owns the kernel side of ``drive_model = "resonant"`` (``cfg[C_DRIVE_MODEL] ==
DRIVE_RESONANT``).  The tray (floor, end walls, settling gate, hopper gate: every wall
the particles touch) moves rigidly along the drive line at angle beta to the floor,
displacement s (m) from its unloaded rest position:

    m_t s'' + c s' + k s = F0 u sin(phi) + R,
    k = m_t (2 pi f_n)^2,  c = 2 pi f_n m_t / Q,   (``prm[K_TRAY_*]``)

phi the drive phase and u the duty of the drive schedule (``DR_U0`` -> ``DR_U1`` on the
same smoothstep ramp as frequency and angle, see :mod:`.drive`), and R the particles'
contact forces on the tray projected on the drive line: minus the sum of the wall
forces on the particles (``diag[D_WALL_FX]``, ``diag[D_WALL_FY]``, summed by
``compute_forces`` and ``gate_forces``) dotted with (cos beta, sin beta).  The tray's
weight is carried by the springs at the unloaded rest position (s = 0); the bed's
weight is part of R and sags the tray by m_bed g sin(beta) / k.  Motion across the
drive line is held by the springs' mounting (infinitely stiff).  The vessel then is
X = s cos beta, Y = s sin beta, (VX, VY) = v (cos beta, sin beta) plus the turn of the
line while beta ramps.

Integration: velocity Verlet in the particles' step (same dt): the tray's half kick
and drift with the stored force, the walls at the new position move with the
half-step velocity extrapolated to the step's end (as the particles' dashpots), the
new force with that velocity, the closing half kick (:func:`tray_kick_drift`,
:func:`tray_close`).  Energy: the ledger adds the tray's kinetic and spring energy
(``diag[D_E_TRAY]``) to the particles' and counts the drive force's work minus the
damper's loss as work in; the contact forces between tray and particles are internal.

Outputs: over each whole drive period (phase from 2 pi j to 2 pi (j + 1)), a
least-squares fit s = a sin(phi) + b cos(phi) of the sampled displacement gives the
first-harmonic amplitude sqrt(a^2 + b^2) and the lag of the displacement behind the
drive force atan2(-b, a) (0 well below resonance, pi / 2 at it, towards pi above);
the mean drive power is the period's drive work F0 u sin(phi) v dt over its length,
and the peak |s| is kept.  They are stored in ``DR_OUT_*`` when the period ends.
"""
import math

import numba as nb

from .drive import drive_phase, ramp
from .layout import *  # noqa: F401,F403  (row and index names)

TWO_PI = 2.0 * math.pi


@nb.njit(cache=True, error_model="numpy", inline="always")
def tray_schedule(t, drive):
    """Duty (-), drive angle (rad) and its rate (rad/s) of the schedule at time t."""
    s_val, ds = ramp(t, drive)
    duty = drive[DR_U0] + (drive[DR_U1] - drive[DR_U0]) * s_val
    beta = drive[DR_B0] + (drive[DR_B1] - drive[DR_B0]) * s_val
    return duty, beta, (drive[DR_B1] - drive[DR_B0]) * ds


@nb.njit(cache=True, error_model="numpy")
def tray_vessel(t, drive):
    """Vessel displacement (m) and velocity (m/s) in the trough frame from the tray state."""
    _u, beta, beta_rate = tray_schedule(t, drive)
    s = drive[DR_S]
    v = drive[DR_V]
    cb = math.cos(beta)
    sb = math.sin(beta)
    return s * cb, s * sb, v * cb - s * sb * beta_rate, v * sb + s * cb * beta_rate


@nb.njit(cache=True, error_model="numpy")
def tray_force(t, drive, prm, diag):
    """Total force on the tray along the drive line (N) at time t with the stored
    displacement and velocity and the wall forces of the last evaluation; also the drive
    force alone, the particles' reaction R and the phase.  Returns (total, drive, R, phase)."""
    duty, beta, _rate = tray_schedule(t, drive)
    phase = drive_phase(t, drive)
    f_drive = prm[K_TRAY_F0] * duty * math.sin(phase)
    reaction = -(diag[D_WALL_FX] * math.cos(beta) + diag[D_WALL_FY] * math.sin(beta))
    total = f_drive - prm[K_TRAY_K] * drive[DR_S] - prm[K_TRAY_C] * drive[DR_V] + reaction
    return total, f_drive, reaction, phase


@nb.njit(cache=True, error_model="numpy")
def tray_energy(drive, prm):
    """Kinetic plus spring energy of the tray (J)."""
    v = drive[DR_V]
    s = drive[DR_S]
    return 0.5 * prm[K_TRAY_M] * v * v + 0.5 * prm[K_TRAY_K] * s * s


@nb.njit(cache=True, error_model="numpy")
def tray_init_force(t, drive, prm, diag):
    """Force and energy of the current tray state (after the walls' forces are known)."""
    total, _fd, _r, _ph = tray_force(t, drive, prm, diag)
    drive[DR_FORCE] = total
    drive[DR_KICK] = 0.0
    diag[D_E_TRAY] = tray_energy(drive, prm)


@nb.njit(cache=True, error_model="numpy", inline="always")
def tray_kick_drift(drive, prm, dt):
    """First half kick and drift of the tray; leaves the extrapolated end-of-step velocity
    in ``DR_V`` (the walls' velocity for this step's contacts).  Returns the new s."""
    kick = 0.5 * dt / prm[K_TRAY_M] * drive[DR_FORCE]
    v_half = drive[DR_V] + kick
    s = drive[DR_S] + v_half * dt
    drive[DR_S] = s
    drive[DR_KICK] = kick
    drive[DR_V] = v_half + kick
    return s


@nb.njit(cache=True, error_model="numpy")
def _demodulate(t, phase, drive, s, p_drive, dt):
    """Add one sample to the current period's sums; close the period at its boundary."""
    cycle = math.floor(phase / TWO_PI)
    if cycle != drive[DR_CYCLE]:
        if drive[DR_ACC_T] > 0.0:
            sss = drive[DR_ACC_SS]
            scc = drive[DR_ACC_CC]
            ssc = drive[DR_ACC_SC]
            det = sss * scc - ssc * ssc
            if det > 0.0:
                a = (scc * drive[DR_ACC_YS] - ssc * drive[DR_ACC_YC]) / det
                b = (sss * drive[DR_ACC_YC] - ssc * drive[DR_ACC_YS]) / det
                drive[DR_OUT_AMP] = math.sqrt(a * a + b * b)
                drive[DR_OUT_LAG] = math.atan2(-b, a)
                drive[DR_OUT_POWER] = drive[DR_ACC_W] / drive[DR_ACC_T]
                drive[DR_OUT_PEAK] = drive[DR_ACC_PEAK]
                drive[DR_OUT_TIME] = t - dt
                drive[DR_OUT_COUNT] += 1.0
        drive[DR_CYCLE] = cycle
        for row in range(DR_ACC_T, DR_ACC_PEAK + 1):
            drive[row] = 0.0
    sp = math.sin(phase)
    cp = math.cos(phase)
    drive[DR_ACC_T] += dt
    drive[DR_ACC_SS] += sp * sp * dt
    drive[DR_ACC_CC] += cp * cp * dt
    drive[DR_ACC_SC] += sp * cp * dt
    drive[DR_ACC_YS] += s * sp * dt
    drive[DR_ACC_YC] += s * cp * dt
    drive[DR_ACC_W] += p_drive * dt
    drive[DR_ACC_PEAK] = max(drive[DR_ACC_PEAK], abs(s))


@nb.njit(cache=True, error_model="numpy")
def tray_close(t, drive, prm, diag, dt):
    """New force and closing half kick of the tray at time t (after the walls' forces),
    the period demodulation and the energy.  Returns the net power into tray + particles
    from outside (drive force minus damper, W) and the tray's |power| for the guard's scale."""
    v_seen = drive[DR_V]
    total, f_drive, reaction, phase = tray_force(t, drive, prm, diag)
    drive[DR_FORCE] = total
    drive[DR_V] = v_seen + (0.5 * dt / prm[K_TRAY_M] * total - drive[DR_KICK])
    diag[D_E_TRAY] = tray_energy(drive, prm)
    p_drive = f_drive * v_seen
    p_damp = prm[K_TRAY_C] * v_seen * v_seen
    _demodulate(t, phase, drive, drive[DR_S], p_drive, dt)
    # the reaction's power on the tray (R v) is minus the walls' power on the particles
    # (counted by the stepper) when the drive line does not turn: an internal exchange
    return p_drive - p_damp + reaction * v_seen, abs(p_drive) + p_damp + abs(reaction * v_seen)
