"""The force evaluation of an all-disk world with the default laws: ``disk_forces``.

This module owns one specialisation of :func:`vibrogym.dem.contacts.compute_forces`: every
particle a disk (r == b), the linear spring-dashpot normal law and the implicit Coulomb
friction (the scenes' defaults, e.g. the paper's p = 1 pile and ``VibroConveyor-v0``'s
bed).  It does the same arithmetic in the same order as the general evaluation, so the
results are bit-identical (``tests/test_fast_instance.py`` compares the two after every
kind of contact), but the code has no ellipse geometry and no other force law in it, and
it treats the three walls one after the other instead of in a loop.  On the dense
environment bed (40 disks, about 2 contacts per particle) the force evaluation costs 72 ns
per particle instead of 93 (same-process A/B on a snapshot, this machine on a slow day; the
whole step: ``docs/speed.md``): the general code's unused branches (ellipse geometry, Hertz,
Cundall-Strack) cost registers and code layout in its hot loop even when never taken.

Units as in :mod:`.contacts`: N, m, m/s, N m, J.
"""
import math

import numba as nb

from .forces import linear_coulomb_force, rolling_torque
from .layout import *  # noqa: F401,F403  (row and index names)


@nb.njit(cache=True, error_model="numpy", inline="always")
def _disk_wall(state, i, px, py, mx, my, vwx, vwy, xi, k, mu, gamma_t, dt, dt_spring, q_i):
    """Disk i against the wall line through (px, py) with unit inward normal m, moving with
    (vwx, vwy): ``wall_contact`` of :mod:`.contacts` for a disk and the default laws.
    Returns force (N), torque (N m), new history, power in (W), elastic energy (J), overlap
    (m; <= 0 when not touching)."""
    r = state[P_R, i]
    cx = state[P_X, i]
    cy = state[P_Y, i]
    if (cx - px) * mx + (cy - py) * my >= r:      # bounding circle clear of the line
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -1.0
    overlap = r - ((cx - px) * mx + (cy - py) * my)
    half = r - 0.5 * overlap
    qx = cx - half * mx
    qy = cy - half * my
    if overlap <= 0.0:
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, overlap
    ax = qx - cx
    ay = qy - cy
    wi = state[P_W, i]
    # a wall: infinite mass, zero lever arm, no spin (the terms kept as the general code has them)
    fx, fy, tq, xi, e_el = linear_coulomb_force(
        -mx, -my, overlap, ax, ay, (state[P_VX, i] - wi * ay) - (vwx - 0.0 * 0.0),
        (state[P_VY, i] + wi * ax) - (vwy + 0.0 * 0.0), k, state[P_C_PW, i], mu, gamma_t,
        state[P_M, i], q_i, xi, dt, dt_spring)
    return fx, fy, tq, xi, fx * vwx + fy * vwy, e_el, overlap


@nb.njit(cache=True, error_model="numpy")
def disk_forces(state, pairs, pdata, istate, diag, prm, cfg, ves_x, ves_y, ves_vx, ves_vy,
                dt_spring):
    """``compute_forces`` of an all-disk world with the default laws (see the module
    docstring); the same arguments, effects and return value (power in, W)."""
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
    if prm[K_GATE] > 0.0:
        right_x = prm[K_GATE]
    else:
        right_x = length if right == RIGHT_WALL else 0.0
    power = 0.0
    elastic = 0.0
    wall_fx = 0.0
    wall_fy = 0.0
    has_left = not periodic and cfg[C_LEFT_WALL] == 1
    has_right = not periodic and right_x > 0.0
    rotation = cfg[C_ROTATION] == 1
    mu_roll = prm[K_MU_ROLL] if rotation else 0.0
    dt = prm[K_DT]
    k_w = prm[K_K_PW]
    mu_w = prm[K_MU_PW]
    gamma_t = prm[K_GAMMA_T]
    for i in range(n):
        if act[i] == 0.0:
            continue
        m = state[P_M, i]
        r_i = state[P_R, i]
        n_c = max(state[P_NCONTACT, i], 1.0)      # mass splitting, as in compute_forces
        if n_c != state[P_NCONTACT_PREV, i]:
            state[P_NCONTACT_PREV, i] = n_c
            state[P_SPLIT_M, i] = n_c * state[P_INV_M, i]
            state[P_SPLIT_I, i] = n_c * state[P_INV_I, i] if rotation else 0.0
            state[P_SPLIT_Q, i] = state[P_SPLIT_M, i] + state[P_SPLIT_I, i] * r_i * r_i
        q_i = state[P_SPLIT_Q, i]
        fx = m * gx
        fy = m * gy
        tq = 0.0
        cx = state[P_X, i]
        touching = 0.0
        for wall in range(3):
            # (the three walls written out instead of this loop: a further 4 % on the dense
            # bed's force evaluation, for three copies of this block)
            if wall == 0:
                if state[P_Y, i] - ves_y >= r_i:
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
            cfx, cfy, ctq, xi, pw, e_el, ovl = _disk_wall(
                state, i, wx, ves_y, mx, my, ves_vx, ves_vy, state[row, i], k_w, mu_w, gamma_t,
                dt, dt_spring, q_i)
            state[row, i] = xi
            if ovl > 0.0:
                touching += 1.0
                if mu_roll > 0.0:       # a wall does not spin; R_r = the radius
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
            if ovl > max_ratio * r_i:
                max_ratio = ovl / r_i
            if ovl > limit * r_i:
                istate[I_ERR] = ERR_OVERLAP
                istate[I_ERR_PARTICLE] = i
                diag[D_ERR_VALUE] = ovl / r_i
        fxs[i] = fx
        fys[i] = fy
        tqs[i] = tq
        state[P_NCONTACT, i] = touching
    # particle-particle: pairs sorted by i, the force on i summed in registers
    k = prm[K_K_PP]
    zeta = prm[K_ZETA_PP]
    mu = prm[K_MU_PP]
    half_length = 0.5 * length
    contacts = 0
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
        if periodic:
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
        dist = math.sqrt(dist2)
        inv = 1.0 / dist
        nx = dx * inv
        ny = dy * inv
        overlap = reach - dist
        arm = r_i - 0.5 * overlap
        ax = arm * nx
        ay = arm * ny
        if overlap <= 0.0:
            pdata[PD_XI, p] = 0.0
            continue
        contacts += 1
        acc_n += 1.0
        state[P_NCONTACT, j] += 1.0
        b_min = min(r_i, r_j)
        if overlap > max_ratio * b_min:
            max_ratio = overlap / b_min
        if overlap > limit * b_min:
            istate[I_ERR] = ERR_OVERLAP
            istate[I_ERR_PARTICLE] = i
            diag[D_ERR_VALUE] = overlap / b_min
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
        wi = state[P_W, i]
        wj = state[P_W, j]
        fx, fy, tq_i, xi, e_el = linear_coulomb_force(
            nx, ny, overlap, ax, ay, (state[P_VX, i] - wi * ay) - (state[P_VX, j] - wj * by),
            (state[P_VY, i] + wi * ax) - (state[P_VY, j] + wj * bx), k, c_lin, mu, gamma_t,
            m_eff, state[P_SPLIT_Q, i] + state[P_SPLIT_Q, j], pdata[PD_XI, p], dt, dt_spring)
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
                mu_roll, r_i * r_j / (r_i + r_j), -(fx * nx + fy * ny), wi - wj,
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
    diag[D_ITER_SUM] += 0       # no ellipse solves: the general code's sums, unchanged
    diag[D_SOLVES] += 0
    diag[D_ITER_MAX] = max(diag[D_ITER_MAX], 0)
    diag[D_FALLBACKS] += 0
    diag[D_UNCONVERGED] += 0
    return power
