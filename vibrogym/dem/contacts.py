"""Force assembly: wall contacts, particle pairs and ``compute_forces``.

This module owns how a contact becomes forces on its bodies.  Both kinds of
contact -- a particle against a wall line (floor, end walls, settling gate) and
a pair of particles -- go through one routine, ``contact_force``: given the
contact normal, the lever arms from each centre to the contact point, the
bodies' velocities, the overlap and the contact's material constants, it
evaluates the normal law (eq. 6) and the tangential law (eq. 7) from
:mod:`.forces` and returns the force on the first body, its torque (eqs.
12-13, real lever arm), the updated tangential history and the stored elastic
energy.  A wall is a body of infinite mass moving with the vessel (zero lever
arm, no spin).  The geometry (overlap, normal, contact point) comes from
:mod:`.geometry`; ``compute_forces`` loops over particles (gravity, walls)
and the candidate pairs of the neighbour list and sums into ``P_FX``,
``P_FY``, ``P_TQ``, with the overlap guard and the solver statistics; an all-disk world
with the default laws goes to its bit-identical specialisation :mod:`.disk_forces`.
"""
import math

import numba as nb

from .disk_forces import disk_forces
from .forces import (implicit_coulomb_force, linear_coulomb_force, normal_force,  # noqa: F401
                     radius_of_curvature, rolling_torque, tangential_compliance,
                     tangential_force)
from .geometry import line_contact, pair_contact_cs
from .layout import *  # noqa: F401,F403  (row and index names)


@nb.njit(cache=True, error_model="numpy", inline="always")
def contact_force(prm, cfg, nx, ny, overlap, ax, ay, vix, viy, wi, bx, by, vjx, vjy, wj,
                  m_eff, k, zeta, c_lin, mu, rho_i, rho_j, xi, dt_spring, sm_i, si_i, sm_j, si_j,
                  q):
    """Force of one contact on body i.

    n = (nx, ny) is the unit normal from body i towards body j (or into the wall);
    a = (ax, ay) and b = (bx, by) are the lever arms (m) from the centres of i and j
    to the contact point, v and w their velocities (m/s) and spins (rad/s); a wall
    passes its velocity with b = 0, w_j = 0.  xi is the tangential history: the
    Cundall-Strack spring (m), or the previous friction force (N) of the implicit
    Coulomb law, whose tangential compliance uses the split inverse masses and
    inertias sm = n_c/m, si = n_c/I of each body (n_c its contact count; si = 0
    without rotation, sm_j = si_j = 0 for a wall); q >= 0 instead gives that compliance
    directly (disks: their arm is r up to half the overlap).  Returns (f_x, f_y) on i (N;
    j gets the opposite), the torque on i about its centre (N m), the updated
    history xi and the elastic energy (J) stored in the contact.  k, zeta, c_lin, mu:
    the contact's stiffness (N/m), damping ratio, linear dashpot 2 zeta sqrt(m_eff k)
    (N s/m) and friction coefficient; rho: radii of curvature (m, Hertz law); the
    rest comes from prm and cfg.  (Under 30 arguments: CPython turns longer
    calls into a *args call, which numba cannot inline.)
    """
    normal_model = cfg[C_NORMAL]
    friction_model = cfg[C_FRICTION]
    gamma_t = prm[K_GAMMA_T]
    dt = prm[K_DT]
    rel_x = (vix - wi * ay) - (vjx - wj * by)
    rel_y = (viy + wi * ax) - (vjy + wj * bx)
    if normal_model == NORMAL_LINEAR and friction_model == FRICTION_COULOMB:
        return linear_coulomb_force(
            nx, ny, overlap, ax, ay, rel_x, rel_y, k, c_lin, mu, gamma_t, m_eff,
            tangential_compliance(nx, ny, ax, ay, bx, by, sm_i, si_i, sm_j, si_j, q), xi, dt,
            dt_spring)
    k_t = prm[K_KT_RATIO] * k
    tx = -ny
    ty = nx
    rate = rel_x * nx + rel_y * ny
    slip = rel_x * tx + rel_y * ty
    f_n, e_el = normal_force(normal_model, overlap, rate, k, zeta, m_eff, prm[K_LENGTH], rho_i,
                             rho_j, dt, c_lin)
    if friction_model == FRICTION_COULOMB:
        compliance = tangential_compliance(nx, ny, ax, ay, bx, by, sm_i, si_i, sm_j, si_j, q)
        f_t = implicit_coulomb_force(slip, f_n, mu, gamma_t, m_eff, compliance, xi, dt,
                                     dt_spring)
        xi = f_t
    else:
        f_t, xi = tangential_force(friction_model, slip, f_n, mu, gamma_t, m_eff, xi, k_t,
                                   dt_spring)
        if friction_model == FRICTION_CUNDALL_STRACK:
            e_el += 0.5 * k_t * xi * xi
    # force on i: -f_n n + f_t t
    fx = -f_n * nx + f_t * tx
    fy = -f_n * ny + f_t * ty
    return fx, fy, ax * fy - ay * fx, xi, e_el


@nb.njit(cache=True, error_model="numpy", inline="always")
def wall_contact(state, i, px, py, mx, my, vwx, vwy, xi, prm, cfg, dt_spring, sm_i, si_i, q_i):
    """Particle i against the wall line through (px, py) with unit inward normal m.

    The wall moves with (vwx, vwy); sm_i, si_i, q_i: split inverse mass and inertia,
    and a disk's compliance (-1 otherwise; see ``contact_force``).  Returns force (N), torque (N m), new spring,
    power in (W), elastic energy (J) and overlap (m; <= 0 when not touching).
    """
    r = state[P_R, i]
    cx = state[P_X, i]
    cy = state[P_Y, i]
    if (cx - px) * mx + (cy - py) * my >= r:      # bounding circle clear of the line
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -1.0
    b = state[P_B, i]
    cos_t = 1.0
    sin_t = 0.0
    if r == b:      # disk: the deepest point is r below the centre, whatever the angle
        overlap = r - ((cx - px) * mx + (cy - py) * my)
        half = r - 0.5 * overlap
        qx = cx - half * mx
        qy = cy - half * my
    else:
        cos_t = state[P_COS, i]
        sin_t = state[P_SIN, i]
        overlap, qx, qy = line_contact(cx, cy, cos_t, sin_t, r, b, px, py, mx, my)
    if overlap <= 0.0:
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, overlap
    # n = -m points from the particle into the wall
    nx = -mx
    ny = -my
    k = prm[K_K_PW]
    rho_p = 1.0
    if cfg[C_NORMAL] != NORMAL_LINEAR:
        rho_p = radius_of_curvature(nx, ny, cos_t, sin_t, r, b)
    fx, fy, tq, xi, e_el = contact_force(
        prm, cfg, nx, ny, overlap, qx - cx, qy - cy,
        state[P_VX, i], state[P_VY, i], state[P_W, i], 0.0, 0.0, vwx, vwy, 0.0,
        state[P_M, i], k, prm[K_ZETA_PW], state[P_C_PW, i], prm[K_MU_PW], rho_p, rho_p, xi,
        dt_spring, sm_i, si_i, 0.0, 0.0, q_i)
    power = fx * vwx + fy * vwy
    return fx, fy, tq, xi, power, e_el, overlap


@nb.njit(cache=True, error_model="numpy")
def all_disks(state):
    """True when every particle of the world is a disk (r == b): ``compute_forces``'s
    ``disks`` argument (shapes do not change within a stepper call)."""
    for i in range(state.shape[1]):
        if state[P_R, i] != state[P_B, i]:
            return False
    return True


@nb.njit(cache=True, error_model="numpy")
def compute_forces(state, pairs, pdata, istate, diag, prm, cfg, ves_x, ves_y, ves_vx, ves_vy,
                   dt_spring, disks):
    """Forces and torques of the current state into P_FX, P_FY, P_TQ.

    Returns the power (W) the vessel puts into the particles; the sum of the walls'
    forces on the particles goes to ``diag[D_WALL_FX]``, ``diag[D_WALL_FY]`` (N).  Sets
    ``istate[I_ERR]`` on an overlap beyond the limit.  ``disks``: every particle is a disk
    (``all_disks(state)``); with the default laws the evaluation is then ``disk_forces``.
    """
    if disks and cfg[C_NORMAL] == NORMAL_LINEAR and cfg[C_FRICTION] == FRICTION_COULOMB:
        return disk_forces(state, pairs, pdata, istate, diag, prm, cfg, ves_x, ves_y, ves_vx,
                           ves_vy, dt_spring)
    n = state.shape[1]
    act = state[P_ACTIVE]
    fxs = state[P_FX]
    fys = state[P_FY]
    tqs = state[P_TQ]
    gx = prm[K_GX]
    gy = prm[K_GY]
    limit = prm[K_OVERLAP_LIMIT]
    max_ratio = diag[D_MAX_OVERLAP]
    length = prm[K_TROUGH_LENGTH]
    right = cfg[C_RIGHT_END]
    periodic = right == RIGHT_PERIODIC
    # right-hand wall: the settling gate when set (it stands in front of any end wall)
    if prm[K_GATE] > 0.0:
        right_x = prm[K_GATE]
    else:
        right_x = length if right == RIGHT_WALL else 0.0
    power = 0.0
    elastic = 0.0
    wall_fx = 0.0     # the walls' forces on the particles: the tray's reaction (.tray)
    wall_fy = 0.0
    has_left = not periodic and cfg[C_LEFT_WALL] == 1
    has_right = not periodic and right_x > 0.0
    rotation = cfg[C_ROTATION] == 1
    split = cfg[C_FRICTION] == FRICTION_COULOMB    # the implicit friction's mass splitting
    mu_roll = prm[K_MU_ROLL] if rotation else 0.0  # rolling resistance (0: off)
    dt = prm[K_DT]
    for i in range(n):
        if act[i] == 0.0:
            continue
        m = state[P_M, i]
        b_i = state[P_B, i]
        r_i = state[P_R, i]
        sm_i = 0.0
        si_i = 0.0
        q_i = -1.0
        if split:
            # split inverse mass and inertia with the contact count of the last
            # evaluation, refreshed only when the count changes (it seldom does)
            n_c = max(state[P_NCONTACT, i], 1.0)
            if n_c != state[P_NCONTACT_PREV, i]:
                state[P_NCONTACT_PREV, i] = n_c
                state[P_SPLIT_M, i] = n_c * state[P_INV_M, i]
                state[P_SPLIT_I, i] = n_c * state[P_INV_I, i] if rotation else 0.0
                state[P_SPLIT_Q, i] = state[P_SPLIT_M, i] + state[P_SPLIT_I, i] * r_i * r_i
            sm_i = state[P_SPLIT_M, i]
            si_i = state[P_SPLIT_I, i]
            if r_i == b_i:
                q_i = state[P_SPLIT_Q, i]
        fx = m * gx
        fy = m * gy
        tq = 0.0
        cx = state[P_X, i]
        touching = 0.0
        for wall in range(3):
            # 0: floor y = ves_y; 1: left wall x = ves_x; 2: right wall or settling gate
            if wall == 0:
                if state[P_Y, i] - ves_y >= r_i:        # bounding circle above the floor
                    state[P_XI_FLOOR, i] = 0.0
                    continue
                wx, mx, my, row = ves_x, 0.0, 1.0, P_XI_FLOOR
            elif wall == 1:
                if not has_left or cx - ves_x >= r_i:
                    state[P_XI_LEFT, i] = 0.0
                    continue
                wx, mx, my, row = ves_x, 1.0, 0.0, P_XI_LEFT
            else:
                if not has_right or ves_x + right_x - cx >= r_i:
                    state[P_XI_RIGHT, i] = 0.0
                    continue
                wx, mx, my, row = ves_x + right_x, -1.0, 0.0, P_XI_RIGHT
            cfx, cfy, ctq, xi, pw, e_el, ovl = wall_contact(
                state, i, wx, ves_y, mx, my, ves_vx, ves_vy, state[row, i], prm, cfg, dt_spring,
                sm_i, si_i, q_i)
            state[row, i] = xi
            if ovl > 0.0:
                touching += 1.0
                if mu_roll > 0.0:       # a wall does not spin; R_r = the semi-major axis
                    ctq += rolling_torque(mu_roll, r_i, cfx * mx + cfy * my, state[P_W, i],
                                          state[P_INV_I, i] * max(state[P_NCONTACT_PREV, i], 1.0),
                                          dt)
            fx += cfx
            fy += cfy
            wall_fx += cfx
            wall_fy += cfy
            tq += ctq
            power += pw
            elastic += e_el
            if ovl > max_ratio * b_i:
                max_ratio = ovl / b_i
            if ovl > limit * b_i:
                istate[I_ERR] = ERR_OVERLAP
                istate[I_ERR_PARTICLE] = i
                diag[D_ERR_VALUE] = ovl / b_i
        fxs[i] = fx
        fys[i] = fy
        tqs[i] = tq
        state[P_NCONTACT, i] = touching
    # particle-particle
    tol = prm[K_TOL]
    max_iter = cfg[C_MAX_ITER]
    k = prm[K_K_PP]
    zeta = prm[K_ZETA_PP]
    mu = prm[K_MU_PP]
    normal_model = cfg[C_NORMAL]
    half_length = 0.5 * length
    contacts = 0
    iter_sum = 0
    solves = 0
    iter_max = 0
    fallbacks = 0
    unconverged = 0
    # pairs are sorted by i: the force on i is summed in registers and stored when i changes
    cur = -1
    acc_x = 0.0
    acc_y = 0.0
    acc_t = 0.0
    acc_n = 0.0
    for p in range(istate[I_NPAIR]):
        i = pairs[0, p]
        j = pairs[1, p]
        if i != cur:
            if cur >= 0:
                fxs[cur] += acc_x
                fys[cur] += acc_y
                tqs[cur] += acc_t
                state[P_NCONTACT, cur] += acc_n
            cur = i
            acc_x = 0.0
            acc_y = 0.0
            acc_t = 0.0
            acc_n = 0.0
        if act[i] == 0.0 or act[j] == 0.0:
            pdata[PD_WARM, p] = 0.0
            pdata[PD_XI, p] = 0.0
            continue
        dx = state[P_X, j] - state[P_X, i]
        if periodic:     # positions are wrapped into [0, length): one image shift suffices
            if dx > half_length:
                dx -= length
            elif dx < -half_length:
                dx += length
        dy = state[P_Y, j] - state[P_Y, i]
        r_i = state[P_R, i]
        r_j = state[P_R, j]
        reach = r_i + r_j
        dist2 = dx * dx + dy * dy
        if dist2 >= reach * reach:
            pdata[PD_WARM, p] = 0.0
            pdata[PD_XI, p] = 0.0
            continue
        b_i = state[P_B, i]
        b_j = state[P_B, j]
        ci = 1.0
        si = 0.0
        cj = 1.0
        sj = 0.0
        disks = r_i == b_i and r_j == b_j
        if disks:
            # two disks: exact closed form (no warm start to keep)
            dist = math.sqrt(dist2)
            inv = 1.0 / dist
            nx = dx * inv
            ny = dy * inv
            overlap = reach - dist
            arm = r_i - 0.5 * overlap
            ax = arm * nx
            ay = arm * ny
        else:
            ci = state[P_COS, i]
            si = state[P_SIN, i]
            cj = state[P_COS, j]
            sj = state[P_SIN, j]
            overlap, nx, ny, ax, ay, iters, fallback, converged = pair_contact_cs(
                dx, dy, ci, si, r_i, b_i, cj, sj, r_j, b_j, pdata[PD_NX, p], pdata[PD_NY, p],
                pdata[PD_WARM, p] != 0.0, tol, max_iter)
            iter_sum += iters
            solves += 1
            if iters > iter_max:
                iter_max = iters
            if fallback:
                fallbacks += 1
            if not converged:
                unconverged += 1
            pdata[PD_NX, p] = nx
            pdata[PD_NY, p] = ny
            pdata[PD_WARM, p] = 1.0 if converged else 0.0
        if overlap <= 0.0:
            pdata[PD_XI, p] = 0.0
            continue
        contacts += 1
        acc_n += 1.0
        state[P_NCONTACT, j] += 1.0
        b_min = min(b_i, b_j)
        if overlap > max_ratio * b_min:
            max_ratio = overlap / b_min
        if overlap > limit * b_min:
            istate[I_ERR] = ERR_OVERLAP
            istate[I_ERR_PARTICLE] = i
            diag[D_ERR_VALUE] = overlap / b_min
        # lever arms to the contact point
        bx = ax - dx
        by = ay - dy
        m_i = state[P_M, i]
        m_j = state[P_M, j]
        if m_i == m_j:
            m_eff = 0.5 * m_i
            c_lin = state[P_C_PP, i]
        else:
            m_eff = m_i * m_j / (m_i + m_j)
            c_lin = 2.0 * zeta * math.sqrt(m_eff * k)
        sm_i = 0.0
        si_i = 0.0
        sm_j = 0.0
        si_j = 0.0
        q = -1.0
        if split:
            if disks:
                q = state[P_SPLIT_Q, i] + state[P_SPLIT_Q, j]
            else:
                sm_i = state[P_SPLIT_M, i]
                si_i = state[P_SPLIT_I, i]
                sm_j = state[P_SPLIT_M, j]
                si_j = state[P_SPLIT_I, j]
        if normal_model == NORMAL_LINEAR:
            rho_i = 1.0
            rho_j = 1.0
        else:
            rho_i = radius_of_curvature(nx, ny, ci, si, r_i, b_i)
            rho_j = radius_of_curvature(nx, ny, cj, sj, r_j, b_j)
        fx, fy, tq_i, xi, e_el = contact_force(
            prm, cfg, nx, ny, overlap, ax, ay,
            state[P_VX, i], state[P_VY, i], state[P_W, i], bx, by,
            state[P_VX, j], state[P_VY, j], state[P_W, j], m_eff,
            k, zeta, c_lin, mu, rho_i, rho_j, pdata[PD_XI, p], dt_spring, sm_i, si_i, sm_j, si_j,
            q)
        pdata[PD_XI, p] = xi
        elastic += e_el
        acc_x += fx
        acc_y += fy
        acc_t += tq_i
        fxs[j] -= fx
        fys[j] -= fy
        tqs[j] -= bx * fy - by * fx
        if mu_roll > 0.0:       # R_r = r_i r_j / (r_i + r_j), the pair's rolling radius
            m_roll = rolling_torque(
                mu_roll, r_i * r_j / (r_i + r_j), -(fx * nx + fy * ny),
                state[P_W, i] - state[P_W, j],
                state[P_INV_I, i] * max(state[P_NCONTACT_PREV, i], 1.0)
                + state[P_INV_I, j] * max(state[P_NCONTACT_PREV, j], 1.0), dt)
            acc_t += m_roll
            tqs[j] -= m_roll
    if cur >= 0:
        fxs[cur] += acc_x
        fys[cur] += acc_y
        tqs[cur] += acc_t
        state[P_NCONTACT, cur] += acc_n
    istate[I_NCONTACT] = contacts
    diag[D_CONTACT_SUM] += contacts
    diag[D_MAX_OVERLAP] = max_ratio
    diag[D_FORCE_EVALS] += 1.0
    diag[D_E_ELASTIC] = elastic
    diag[D_WALL_FX] = wall_fx
    diag[D_WALL_FY] = wall_fy
    diag[D_ITER_SUM] += iter_sum
    diag[D_SOLVES] += solves
    diag[D_ITER_MAX] = max(diag[D_ITER_MAX], iter_max)
    diag[D_FALLBACKS] += fallbacks
    diag[D_UNCONVERGED] += unconverged
    return power
