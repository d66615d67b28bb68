"""The fused time stepper: velocity-Verlet integration, boundaries, guard.

This module owns the time loop.  Force assembly (walls, pairs) lives in
:mod:`.contacts` (``compute_forces`` is re-exported here); the integrator is a
set of inlined scalar updates: ``half_kick``, ``drift``, ``closing_half_kick``.

``advance_world`` takes many steps in one compiled call with the vessel drive
evaluated inside; ``advance_batch`` advances many independent worlds in
parallel (one thread per world, no shared sums, hence deterministic and
bit-identical to the single-world path).

One step (dt from ``prm[K_DT]``):
  1. rebuild the neighbour list if the previous drift took a particle more
     than skin/4 from its position at the last build (the speed guard keeps a
     single step below skin/4, so no pair comes within reach unlisted); the
     rebuild happens before the step changes anything, so a pair-buffer
     overflow can return and be retried;
  2. half kick with the stored forces, drift (velocity Verlet, symplectic);
     the dashpots see the half-step velocity extrapolated to the step's end;
  3. boundaries: periodic wrap, discharge over an open end (its time into
     ``state[P_T_OUT]``), re-feed; a hopper inlet's insertion (:mod:`.inlet`);
  4. new forces (a hopper inlet's gate after the walls and pairs) at the new
     positions with the half-step velocities;
  5. second half kick; work done by the vessel into the energy ledger;
     with a resonant tray (:mod:`.tray`) the tray takes the same velocity-Verlet
     step: its half kick and drift before 3., its new force (drive, spring, damper,
     the particles' reaction from 4.) and closing kick after 4.; the ledger adds the
     tray's energy and counts the drive force's work minus the damper's loss;
  6. every ``cfg[C_GUARD_EVERY]`` steps and at the end of the call: energy balance check.
Caching: numba keys a cached function on its own source file only, and the
compiled ``advance_world`` embeds ``compute_forces`` and the force laws; a
change to another kernel file needs a change here too (or a cleared cache).
(Kernel files: contacts, disk_forces, forces, geometry, neighbors, drive, tray, inlet, layout.)

A failure (non-finite or runaway state, excessive overlap, energy created
without a source) stops the call with ``istate[I_ERR]`` set; the Python layer
turns it into ``SimulationUnstable``.
"""
import math

import numba as nb

from .contacts import all_disks, compute_forces  # noqa: F401  (public entry points, re-exported)
from .drive import ramp_done, steady_constants, steady_vessel_kinematics, vessel_kinematics
from .geometry import rotate_unit
from .inlet import gate_forces, hopper_inlet, inlet_scan_due
from .layout import *  # noqa: F401,F403  (row and index names)
from .neighbors import build_pairs
from .tray import tray_close, tray_init_force, tray_kick_drift, tray_vessel


@nb.njit(cache=True, error_model="numpy", inline="always")
def half_kick(v, f, half_inv_mass):
    """First half kick of velocity Verlet, v += (dt/2) f/m (``half_inv_mass`` = dt/(2m);
    for the spin dt/(2I) with the torque).  Returns the new v and the kick itself."""
    k = half_inv_mass * f
    return v + k, k


@nb.njit(cache=True, error_model="numpy", inline="always")
def closing_half_kick(v_seen, f, half_inv_mass, k_first):
    """Second half kick with the new force; it also takes back the first kick
    ``k_first`` that extrapolated the velocity the dashpots saw (``v_seen``)."""
    return v_seen + (half_inv_mass * f - k_first)


@nb.njit(cache=True, error_model="numpy", inline="always")
def drift(x, v, dt):
    """Drift of velocity Verlet: x += v dt with the half-step velocity (also the angle)."""
    return x + v * dt


@nb.njit(cache=True, error_model="numpy", inline="always")
def particle_energy(state, i, gx, gy):
    """Kinetic plus gravitational energy (J) of particle i (unwrapped position)."""
    m = state[P_M, i]
    vx = state[P_VX, i]
    vy = state[P_VY, i]
    w = state[P_W, i]
    x = state[P_X, i] + state[P_UNWRAP, i]
    return (0.5 * m * (vx * vx + vy * vy) + 0.5 * state[P_I, i] * w * w
            - m * (gx * x + gy * state[P_Y, i]))


@nb.njit(cache=True, error_model="numpy")
def mechanical_energy(state, diag, prm):
    """Total kinetic + gravitational + elastic energy (J) of the active particles, plus a
    resonant tray's kinetic and spring energy (``diag[D_E_TRAY]``, 0 when kinematic)."""
    total = diag[D_E_ELASTIC] + diag[D_E_TRAY]
    for i in range(state.shape[1]):
        if state[P_ACTIVE, i] != 0.0:
            total += particle_energy(state, i, prm[K_GX], prm[K_GY])
    return total


@nb.njit(cache=True, error_model="numpy")
def _apply_boundaries(state, istate, diag, prm, cfg, ves_x, ves_y, ves_vx, ves_vy):
    """Periodic wrap, discharge over open ends and re-feeding at the left end."""
    n = state.shape[1]
    right = cfg[C_RIGHT_END]
    length = prm[K_TROUGH_LENGTH]
    gx = prm[K_GX]
    gy = prm[K_GY]
    for i in range(n):
        if state[P_ACTIVE, i] == 0.0:
            continue
        x = state[P_X, i]
        if right == RIGHT_PERIODIC:
            if x >= length or x < 0.0:
                shift = length * math.floor(x / length)
                state[P_X, i] = x - shift
                state[P_XREF, i] -= shift
                state[P_UNWRAP, i] += shift
            continue
        if cfg[C_LEFT_WALL] == 0 and x < ves_x:
            diag[D_E_REMOVED] += particle_energy(state, i, gx, gy)
            state[P_ACTIVE, i] = 0.0
            istate[I_NLOST_LEFT] += 1
            continue
        if x <= ves_x + length or right == RIGHT_WALL:
            continue
        istate[I_NDISCHARGED] += 1
        # discharge time: the end of the step that took the centre past the lip (error < dt);
        # an open end leaves the particle's x, y, vx, vy frozen at these lip values
        state[P_T_OUT, i] = diag[D_TIME]
        if right == RIGHT_OPEN:
            diag[D_E_REMOVED] += particle_energy(state, i, gx, gy)
            state[P_ACTIVE, i] = 0.0
            continue
        # recirculate: re-feed above the material at the left end, lying flat
        e_before = particle_energy(state, i, gx, gy)
        r = state[P_R, i]
        top = ves_y
        for j in range(n):
            if j != i and state[P_ACTIVE, j] != 0.0 and state[P_X, j] < ves_x + 4.0 * r + state[P_R, j]:
                top = max(top, state[P_Y, j] + state[P_R, j])
        new_x = ves_x + 1.05 * r
        state[P_UNWRAP, i] += x - new_x
        state[P_X, i] = new_x
        state[P_Y, i] = top + 1.1 * r
        state[P_TH, i] = 0.0
        state[P_COS, i] = 1.0
        state[P_SIN, i] = 0.0
        state[P_VX, i] = ves_vx
        state[P_VY, i] = ves_vy
        state[P_W, i] = 0.0
        state[P_XI_FLOOR, i] = 0.0
        state[P_XI_LEFT, i] = 0.0
        state[P_XI_RIGHT, i] = 0.0
        diag[D_E_REMOVED] += e_before - particle_energy(state, i, gx, gy)
        istate[I_FORCE_REBUILD] = 1


@nb.njit(cache=True, error_model="numpy")
def _fail(istate, code, particle):
    istate[I_ERR] = code
    istate[I_ERR_PARTICLE] = particle


@nb.njit(cache=True, error_model="numpy")
def advance_world(n_steps, state, pairs, pdata, pairs2, pdata2, cells, istate, diag, prm, cfg,
                  drive):
    """Advance one world by up to ``n_steps`` steps.  Returns the steps taken.

    Fewer steps are taken when the pair buffer overflows (``istate[I_OVERFLOW]``
    > 0, nothing of the failed step applied) or the guard trips
    (``istate[I_ERR]`` != 0).
    """
    n = state.shape[1]
    dt = prm[K_DT]
    half = 0.5 * dt
    skin = prm[K_SKIN]
    limit2 = (0.25 * skin) ** 2   # rebuild at skin/4: a step moves < skin/4 (speed guard)
    speed2 = prm[K_SPEED_LIMIT] ** 2
    rotation = cfg[C_ROTATION] == 1
    periodic_length = prm[K_TROUGH_LENGTH] if cfg[C_RIGHT_END] == RIGHT_PERIODIC else 0.0
    guard_every = cfg[C_GUARD_EVERY]
    act = state[P_ACTIVE]
    hopper = cfg[C_LEFT_END] == LEFT_HOPPER
    resonant = cfg[C_DRIVE_MODEL] == DRIVE_RESONANT
    istate[I_OVERFLOW] = 0
    if istate[I_ERR] != 0:
        return 0
    disks = all_disks(state)   # shapes are fixed within a call (.disk_forces when all are disks)
    c_pw = 2.0 * prm[K_ZETA_PW]
    c_pp = 2.0 * prm[K_ZETA_PP]
    for i in range(n):     # per-particle constants of the kicks and dashpots; split rows refreshed
        m = state[P_M, i]
        state[P_INV_M, i] = 1.0 / m
        state[P_INV_I, i] = 1.0 / state[P_I, i]
        state[P_C_PW, i] = c_pw * math.sqrt(m * prm[K_K_PW])
        state[P_C_PP, i] = c_pp * math.sqrt(0.5 * m * prm[K_K_PP])
        state[P_NCONTACT_PREV, i] = 0.0
    if istate[I_NPAIR] > pairs.shape[1]:     # buffers replaced without their count: rebuild
        istate[I_NPAIR] = 0
        istate[I_FORCE_REBUILD] = 1
        istate[I_FORCES_VALID] = 0
    if istate[I_FORCES_VALID] == 0:
        for i in range(n):
            state[P_COS, i] = math.cos(state[P_TH, i])
            state[P_SIN, i] = math.sin(state[P_TH, i])
        if istate[I_NPAIR] == 0 or istate[I_FORCE_REBUILD] == 1:
            if not build_pairs(state, pairs, pdata, pairs2, pdata2, cells, istate, skin,
                               periodic_length):
                return 0
            istate[I_FORCE_REBUILD] = 0
        if resonant:
            vx0, vy0, vvx0, vvy0 = tray_vessel(diag[D_TIME], drive)
        else:
            vx0, vy0, vvx0, vvy0 = vessel_kinematics(diag[D_TIME], drive)
        compute_forces(state, pairs, pdata, istate, diag, prm, cfg, vx0, vy0, vvx0, vvy0, 0.0,
                       disks)
        if hopper:
            gate_forces(state, istate, diag, prm, cfg, vx0, vy0, vvx0, vvy0, 0.0)
        if resonant:
            tray_init_force(diag[D_TIME], drive, prm, diag)
        istate[I_FORCES_VALID] = 1
        if istate[I_ERR] != 0:
            return 0
    # steps until the next energy check (a countdown: no integer division per step)
    to_guard = guard_every - istate[I_STEP] % guard_every if guard_every > 0 else -1
    steady = ramp_done(diag[D_TIME], drive)
    amp, omega, cb, sb = steady_constants(drive)
    # the inlet's scan for a free slot (.inlet) is skipped while no slot can have come free:
    # slot_margin is the last scan's clearance (-1: unknown, scan), moved a bound on how far
    # any active particle has moved relative to the vessel since (m)
    slot_margin = -1.0
    moved = 0.0
    prev_ves_x = 0.0
    prev_ves_y = 0.0
    for step in range(n_steps):
        v2_max = 0.0
        if istate[I_FORCE_REBUILD] == 1:
            if not build_pairs(state, pairs, pdata, pairs2, pdata2, cells, istate, skin,
                               periodic_length):
                return step
            istate[I_FORCE_REBUILD] = 0
            for i in range(n):
                state[P_COS, i] = math.cos(state[P_TH, i])
                state[P_SIN, i] = math.sin(state[P_TH, i])
        if resonant:
            tray_kick_drift(drive, prm, dt)
        for i in range(n):
            if act[i] == 0.0:
                continue
            inv_m = half * state[P_INV_M, i]
            vx, kx = half_kick(state[P_VX, i], state[P_FX, i], inv_m)
            vy, ky = half_kick(state[P_VY, i], state[P_FY, i], inv_m)
            x_new = drift(state[P_X, i], vx, dt)
            y_new = drift(state[P_Y, i], vy, dt)
            state[P_X, i] = x_new
            state[P_Y, i] = y_new
            ddx = x_new - state[P_XREF, i]
            ddy = y_new - state[P_YREF, i]
            if ddx * ddx + ddy * ddy > limit2:
                istate[I_FORCE_REBUILD] = 1
            # velocity seen by the dashpots: the half-step velocity extrapolated to
            # the end of the step (second order); the closing kick undoes the
            # extrapolation, so conservative forces keep plain velocity Verlet
            state[P_KX, i] = kx
            state[P_KY, i] = ky
            state[P_VX, i] = vx + kx
            state[P_VY, i] = vy + ky
            if rotation:
                w, kw = half_kick(state[P_W, i], state[P_TQ, i], half * state[P_INV_I, i])
                state[P_TH, i] = drift(state[P_TH, i], w, dt)
                if state[P_R, i] != state[P_B, i]:   # a disk's contacts ignore its angle
                    # turn (cos, sin) by w dt (a Taylor series for small turns; re-synced
                    # with the angle at every neighbour-list build)
                    state[P_COS, i], state[P_SIN, i] = rotate_unit(state[P_COS, i],
                                                                   state[P_SIN, i], w * dt)
                state[P_KW, i] = kw
                state[P_W, i] = w + kw
            v2 = vx * vx + vy * vy
            if v2 > v2_max:
                v2_max = v2
            if not (v2 <= speed2 and math.isfinite(state[P_X, i]) and math.isfinite(state[P_Y, i])
                    and math.isfinite(state[P_TH, i])):
                _fail(istate, ERR_NONFINITE if not math.isfinite(v2 + state[P_X, i] + state[P_Y, i]
                                                                + state[P_TH, i]) else ERR_SPEED, i)
                diag[D_ERR_VALUE] = math.sqrt(v2)
                diag[D_TIME] += dt
                return step
        t = diag[D_TIME] + dt
        diag[D_TIME] = t
        if resonant:
            ves_x, ves_y, ves_vx, ves_vy = tray_vessel(t, drive)
        elif steady:
            ves_x, ves_y, ves_vx, ves_vy = steady_vessel_kinematics(t, drive, amp, omega, cb, sb)
        else:
            ves_x, ves_y, ves_vx, ves_vy = vessel_kinematics(t, drive)
        if hopper:
            left_before = istate[I_NDISCHARGED] + istate[I_NLOST_LEFT]
        _apply_boundaries(state, istate, diag, prm, cfg, ves_x, ves_y, ves_vx, ves_vy)
        if hopper:   # inlet (see .inlet): insertion, then the gate's forces after the others
            # this step's displacements: |v dt| of the drift, and the vessel's
            moved += math.sqrt(v2_max) * dt + math.sqrt((ves_x - prev_ves_x) ** 2
                                                        + (ves_y - prev_ves_y) ** 2)
            prev_ves_x = ves_x
            prev_ves_y = ves_y
            if istate[I_NDISCHARGED] + istate[I_NLOST_LEFT] != left_before:
                slot_margin = -1.0      # a particle left: it may have blocked a slot
            if inlet_scan_due(slot_margin, moved):
                k_in, slot_margin = hopper_inlet(state, istate, diag, prm, ves_x, ves_y,
                                                 ves_vx, ves_vy)
                moved = 0.0
                if k_in >= 0:   # the energy it brings in, as a re-feed in the ledger
                    diag[D_E_REMOVED] -= particle_energy(state, k_in, prm[K_GX], prm[K_GY])
        power = compute_forces(state, pairs, pdata, istate, diag, prm, cfg, ves_x, ves_y, ves_vx,
                               ves_vy, dt, disks)
        if hopper:
            power += gate_forces(state, istate, diag, prm, cfg, ves_x, ves_y, ves_vx, ves_vy, dt)
        for i in range(n):
            if act[i] == 0.0:
                continue
            inv_m = half * state[P_INV_M, i]
            state[P_VX, i] = closing_half_kick(state[P_VX, i], state[P_FX, i], inv_m,
                                               state[P_KX, i])
            state[P_VY, i] = closing_half_kick(state[P_VY, i], state[P_FY, i], inv_m,
                                               state[P_KY, i])
            if rotation:
                state[P_W, i] = closing_half_kick(state[P_W, i], state[P_TQ, i],
                                                  half * state[P_INV_I, i], state[P_KW, i])
        diag[D_WORK_IN] += power * dt
        diag[D_WORK_ABS] += abs(power) * dt
        if resonant:
            p_tray, p_tray_abs = tray_close(t, drive, prm, diag, dt)
            diag[D_WORK_IN] += p_tray * dt
            diag[D_WORK_ABS] += p_tray_abs * dt
            if not (math.isfinite(drive[DR_S]) and math.isfinite(drive[DR_V])):
                _fail(istate, ERR_NONFINITE, -1)
                diag[D_ERR_VALUE] = drive[DR_V]
                return step + 1
        istate[I_STEP] += 1
        if istate[I_ERR] != 0:
            return step + 1
        # energy balance every guard_every steps and at the end of every call, so a short
        # call (a few steps of a fast impact) cannot return an energy gain unchecked
        to_guard -= 1
        if to_guard == 0:
            to_guard = guard_every
        if guard_every > 0 and (to_guard == guard_every or step == n_steps - 1):
            excess = (mechanical_energy(state, diag, prm) - diag[D_E_START] - diag[D_WORK_IN]
                      + diag[D_E_REMOVED])
            if excess > diag[D_E_TOL] + 1e-2 * diag[D_WORK_ABS]:
                _fail(istate, ERR_ENERGY, -1)
                diag[D_ERR_VALUE] = excess
                return step + 1
    return n_steps


@nb.njit(cache=True, error_model="numpy", parallel=True)
def advance_batch(steps_todo, state, pairs, pdata, pairs2, pdata2, cells, istate, diag, prm, cfg,
                  drive, steps_done):
    """Advance B independent worlds (leading axis of every array) in parallel.

    World w takes up to ``steps_todo[w]`` steps; ``steps_done[w]`` receives
    the steps it took (see ``advance_world``).  Each world runs on one
    thread and touches only its own arrays, so the result does not depend
    on the thread count or schedule.
    """
    for w in nb.prange(state.shape[0]):
        steps_done[w] = advance_world(steps_todo[w], state[w], pairs[w], pdata[w], pairs2[w],
                                      pdata2[w], cells[w], istate[w], diag[w], prm[w], cfg[w],
                                      drive[w])
