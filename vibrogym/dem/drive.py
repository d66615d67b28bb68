"""Prescribed vessel motion, eq. (1) of the paper, with continuous retuning.

The vessel translates along a line at angle beta to the trough floor:
``X = a cos(beta) sin(phi)``, ``Y = a sin(beta) sin(phi)``, ``phi' = 2 pi f``.
When the drive is retuned, amplitude, frequency and angle move from their old
to their new values along a smoothstep ramp ``S(s) = 3 s^2 - 2 s^3`` whose
derivative vanishes at both ends, and the phase is the exact integral of the
ramped frequency.  Position and velocity of the vessel are therefore
continuous through any retuning (only the acceleration changes within the ramp).
"""
import math

import numba as nb

from .layout import (DR_A0, DR_A1, DR_B0, DR_B1, DR_F0, DR_F1, DR_PHASE0,
                     DR_T0, DR_TRAMP)

TWO_PI = 2.0 * math.pi


@nb.njit(cache=True, error_model="numpy", inline="always")
def _ramp(t, drive):
    """Ramp progress S in [0, 1], dS/dt (1/s), and int_0^tau S dt' / T (-)."""
    t_ramp = drive[DR_TRAMP]
    tau = t - drive[DR_T0]
    if t_ramp <= 0.0 or tau >= t_ramp:
        return 1.0, 0.0, 0.5 + (tau - t_ramp) / t_ramp if t_ramp > 0.0 else 0.0
    if tau <= 0.0:
        return 0.0, 0.0, 0.0
    s = tau / t_ramp
    return s * s * (3.0 - 2.0 * s), 6.0 * s * (1.0 - s) / t_ramp, s * s * s * (1.0 - 0.5 * s)


@nb.njit(cache=True, error_model="numpy", inline="always")
def ramp(t, drive):
    """The retuning ramp at time t: progress S in [0, 1] and dS/dt (1/s) (for :mod:`.tray`)."""
    s_val, ds, _si = _ramp(t, drive)
    return s_val, ds


@nb.njit(cache=True, error_model="numpy")
def drive_phase(t, drive):
    """Accumulated phase phi(t) (rad) of the drive schedule."""
    tau = t - drive[DR_T0]
    f0 = drive[DR_F0]
    f1 = drive[DR_F1]
    t_ramp = drive[DR_TRAMP]
    if t_ramp <= 0.0:
        return drive[DR_PHASE0] + TWO_PI * f1 * tau
    s_val, _ds, s_int = _ramp(t, drive)
    return drive[DR_PHASE0] + TWO_PI * (f0 * tau + (f1 - f0) * t_ramp * s_int)


@nb.njit(cache=True, error_model="numpy")
def drive_values(t, drive):
    """Instantaneous amplitude (m), frequency (Hz) and angle (rad) of the drive."""
    s_val, _ds, _si = _ramp(t, drive)
    return (drive[DR_A0] + (drive[DR_A1] - drive[DR_A0]) * s_val,
            drive[DR_F0] + (drive[DR_F1] - drive[DR_F0]) * s_val,
            drive[DR_B0] + (drive[DR_B1] - drive[DR_B0]) * s_val)


@nb.njit(cache=True, error_model="numpy")
def vessel_kinematics(t, drive):
    """Vessel displacement (m) and velocity (m/s) in the trough frame at time t."""
    s_val, ds, _si = _ramp(t, drive)
    amp = drive[DR_A0] + (drive[DR_A1] - drive[DR_A0]) * s_val
    amp_rate = (drive[DR_A1] - drive[DR_A0]) * ds
    freq = drive[DR_F0] + (drive[DR_F1] - drive[DR_F0]) * s_val
    beta = drive[DR_B0] + (drive[DR_B1] - drive[DR_B0]) * s_val
    beta_rate = (drive[DR_B1] - drive[DR_B0]) * ds
    phase = drive_phase(t, drive)
    sp = math.sin(phase)
    cp = math.cos(phase)
    cb = math.cos(beta)
    sb = math.sin(beta)
    omega = TWO_PI * freq
    disp_x = amp * cb * sp
    disp_y = amp * sb * sp
    vel_x = amp_rate * cb * sp - amp * sb * beta_rate * sp + amp * cb * cp * omega
    vel_y = amp_rate * sb * sp + amp * cb * beta_rate * sp + amp * sb * cp * omega
    return disp_x, disp_y, vel_x, vel_y


@nb.njit(cache=True, error_model="numpy")
def ramp_done(t, drive):
    """True when the drive's ramp is over at time t (then it stays over)."""
    return drive[DR_TRAMP] <= 0.0 or t - drive[DR_T0] >= drive[DR_TRAMP]


@nb.njit(cache=True, error_model="numpy")
def steady_constants(drive):
    """Amplitude (m), angular frequency (rad/s), cos and sin of the drive angle after the
    ramp: the factors ``vessel_kinematics`` evaluates at S = 1 (same arithmetic)."""
    amp = drive[DR_A0] + (drive[DR_A1] - drive[DR_A0]) * 1.0
    freq = drive[DR_F0] + (drive[DR_F1] - drive[DR_F0]) * 1.0
    beta = drive[DR_B0] + (drive[DR_B1] - drive[DR_B0]) * 1.0
    return amp, TWO_PI * freq, math.cos(beta), math.sin(beta)


@nb.njit(cache=True, error_model="numpy", inline="always")
def steady_vessel_kinematics(t, drive, amp, omega, cb, sb):
    """``vessel_kinematics`` after the ramp, with ``steady_constants`` hoisted (two trig
    calls per step instead of four; identical results)."""
    phase = drive_phase(t, drive)
    sp = math.sin(phase)
    cp = math.cos(phase)
    return amp * cb * sp, amp * sb * sp, amp * cb * cp * omega, amp * sb * cp * omega
