"""The fused time stepper: forces, velocity-Verlet integration, boundaries, guard.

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
  3. boundaries: periodic wrap, discharge over an open end, re-feed;
  4. new forces at the new positions with the half-step velocities;
  5. second half kick; work done by the vessel into the energy ledger;
  6. every ``cfg[C_GUARD_EVERY]`` steps and at the end of the call: energy balance check.
A failure (non-finite or runaway state, excessive overlap, energy created
without a source) stops the call with ``istate[I_ERR]`` set; the Python layer
turns it into ``SimulationUnstable``.
"""
import math

import numba as nb

from .drive import vessel_kinematics
from .forces import normal_force, radius_of_curvature, tangential_force
from .geometry import line_contact, pair_contact_cs, rotate_unit
from .layout import *  # noqa: F401,F403  (row and index names)
from .neighbors import build_pairs


@nb.njit(cache=True, error_model="numpy", inline="always")
def _wall_contact(state, i, px, py, mx, my, vwx, vwy, xi, prm, cfg, dt_spring):
    """Force (N), torque (N m), new spring, power in (W), elastic energy (J), overlap (m)."""
    r = state[P_R, i]
    cx = state[P_X, i]
    cy = state[P_Y, i]
    if (cx - px) * mx + (cy - py) * my >= r:      # bounding circle clear of the line
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -1.0
    cos_t = state[P_COS, i]
    sin_t = state[P_SIN, i]
    b = state[P_B, i]
    overlap, qx, qy = line_contact(cx, cy, cos_t, sin_t, r, b, px, py, mx, my)
    if overlap <= 0.0:
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, overlap
    ax = qx - cx
    ay = qy - cy
    w = state[P_W, i]
    rel_x = state[P_VX, i] - w * ay - vwx
    rel_y = state[P_VY, i] + w * ax - vwy
    # n = -m points from the particle into the wall; t = (-n_y, n_x)
    nx = -mx
    ny = -my
    tx = -ny
    ty = nx
    rate = rel_x * nx + rel_y * ny
    slip = rel_x * tx + rel_y * ty
    m_eff = state[P_M, i]
    k = prm[K_K_PW]
    rho_p = 1.0
    if cfg[C_NORMAL] != NORMAL_LINEAR:
        rho_p = radius_of_curvature(nx, ny, cos_t, sin_t, r, b)
    f_n, e_el = normal_force(cfg[C_NORMAL], overlap, rate, k, prm[K_ZETA_PW], m_eff,
                             prm[K_LENGTH], rho_p, rho_p, prm[K_DT])
    f_t, xi = tangential_force(cfg[C_FRICTION], slip, f_n, prm[K_MU_PW], prm[K_GAMMA_T],
                               m_eff, xi, prm[K_KT_RATIO] * k, dt_spring)
    fx = -f_n * nx + f_t * tx
    fy = -f_n * ny + f_t * ty
    tq = ax * fy - ay * fx
    power = fx * vwx + fy * vwy
    if cfg[C_FRICTION] != FRICTION_COULOMB:
        e_el += 0.5 * prm[K_KT_RATIO] * k * xi * xi
    return fx, fy, tq, xi, power, e_el, overlap


@nb.njit(cache=True, error_model="numpy")
def compute_forces(state, pairs, pdata, istate, diag, prm, cfg, ves_x, ves_y, ves_vx, ves_vy,
                   dt_spring):
    """Forces and torques of the current state into P_FX, P_FY, P_TQ.

    Returns the power (W) the vessel puts into the particles.  Sets
    ``istate[I_ERR]`` on an overlap beyond the limit.
    """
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
    has_left = not periodic and cfg[C_LEFT_WALL] == 1
    has_right = not periodic and right_x > 0.0
    for i in range(n):
        if act[i] == 0.0:
            continue
        m = state[P_M, i]
        fx = m * gx
        fy = m * gy
        tq = 0.0
        b_i = state[P_B, i]
        r_i = state[P_R, i]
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
            cfx, cfy, ctq, xi, pw, e_el, ovl = _wall_contact(
                state, i, wx, ves_y, mx, my, ves_vx, ves_vy, state[row, i], prm, cfg, dt_spring)
            state[row, i] = xi
            if ovl > 0.0:
                touching += 1.0
            fx += cfx
            fy += cfy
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
    k_t = prm[K_KT_RATIO] * k
    zeta = prm[K_ZETA_PP]
    mu = prm[K_MU_PP]
    gamma_t = prm[K_GAMMA_T]
    half_length = 0.5 * length
    contacts = 0
    iter_sum = 0
    solves = 0
    iter_max = 0
    fallbacks = 0
    unconverged = 0
    for p in range(istate[I_NPAIR]):
        i = pairs[0, p]
        j = pairs[1, p]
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
        if dx * dx + dy * dy >= reach * reach:
            pdata[PD_WARM, p] = 0.0
            pdata[PD_XI, p] = 0.0
            continue
        b_i = state[P_B, i]
        b_j = state[P_B, j]
        ci = state[P_COS, i]
        si = state[P_SIN, i]
        cj = state[P_COS, j]
        sj = state[P_SIN, j]
        overlap, nx, ny, ax, ay, iters, fallback, converged = pair_contact_cs(
            dx, dy, ci, si, r_i, b_i, cj, sj, r_j, b_j, pdata[PD_NX, p], pdata[PD_NY, p],
            pdata[PD_WARM, p] != 0.0, tol, max_iter)
        if iters > 0:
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
        state[P_NCONTACT, i] += 1.0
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
        w_i = state[P_W, i]
        w_j = state[P_W, j]
        rel_x = (state[P_VX, i] - w_i * ay) - (state[P_VX, j] - w_j * by)
        rel_y = (state[P_VY, i] + w_i * ax) - (state[P_VY, j] + w_j * bx)
        tx = -ny
        ty = nx
        rate = rel_x * nx + rel_y * ny
        slip = rel_x * tx + rel_y * ty
        m_i = state[P_M, i]
        m_j = state[P_M, j]
        m_eff = m_i * m_j / (m_i + m_j)
        if cfg[C_NORMAL] == NORMAL_LINEAR:
            rho_i = 1.0
            rho_j = 1.0
        else:
            rho_i = radius_of_curvature(nx, ny, ci, si, r_i, b_i)
            rho_j = radius_of_curvature(nx, ny, cj, sj, r_j, b_j)
        f_n, e_el = normal_force(cfg[C_NORMAL], overlap, rate, k, zeta, m_eff, prm[K_LENGTH],
                                 rho_i, rho_j, prm[K_DT])
        f_t, xi = tangential_force(cfg[C_FRICTION], slip, f_n, mu, gamma_t, m_eff,
                                   pdata[PD_XI, p], k_t, dt_spring)
        pdata[PD_XI, p] = xi
        elastic += e_el
        if cfg[C_FRICTION] != FRICTION_COULOMB:
            elastic += 0.5 * k_t * xi * xi
        # force on i: -f_n n + f_t t ; on j the opposite
        fx = -f_n * nx + f_t * tx
        fy = -f_n * ny + f_t * ty
        fxs[i] += fx
        fys[i] += fy
        tqs[i] += ax * fy - ay * fx
        fxs[j] -= fx
        fys[j] -= fy
        tqs[j] -= bx * fy - by * fx
    istate[I_NCONTACT] = contacts
    diag[D_CONTACT_SUM] += contacts
    diag[D_MAX_OVERLAP] = max_ratio
    diag[D_FORCE_EVALS] += 1.0
    diag[D_E_ELASTIC] = elastic
    diag[D_ITER_SUM] += iter_sum
    diag[D_SOLVES] += solves
    diag[D_ITER_MAX] = max(diag[D_ITER_MAX], iter_max)
    diag[D_FALLBACKS] += fallbacks
    diag[D_UNCONVERGED] += unconverged
    return power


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
    """Total kinetic + gravitational + elastic energy (J) of the active particles."""
    total = diag[D_E_ELASTIC]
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
    istate[I_OVERFLOW] = 0
    if istate[I_ERR] != 0:
        return 0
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
        vx0, vy0, vvx0, vvy0 = vessel_kinematics(diag[D_TIME], drive)
        compute_forces(state, pairs, pdata, istate, diag, prm, cfg, vx0, vy0, vvx0, vvy0, 0.0)
        istate[I_FORCES_VALID] = 1
        if istate[I_ERR] != 0:
            return 0
    for step in range(n_steps):
        if istate[I_FORCE_REBUILD] == 1:
            if not build_pairs(state, pairs, pdata, pairs2, pdata2, cells, istate, skin,
                               periodic_length):
                return step
            istate[I_FORCE_REBUILD] = 0
            for i in range(n):
                state[P_COS, i] = math.cos(state[P_TH, i])
                state[P_SIN, i] = math.sin(state[P_TH, i])
        for i in range(n):
            if act[i] == 0.0:
                continue
            inv_m = half / state[P_M, i]
            kx = inv_m * state[P_FX, i]
            ky = inv_m * state[P_FY, i]
            vx = state[P_VX, i] + kx
            vy = state[P_VY, i] + ky
            x_new = state[P_X, i] + vx * dt
            y_new = state[P_Y, i] + vy * dt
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
                kw = half * state[P_TQ, i] / state[P_I, i]
                w = state[P_W, i] + kw
                state[P_TH, i] += w * dt
                if state[P_R, i] != state[P_B, i]:   # a disk's contacts ignore its angle
                    # turn (cos, sin) by w dt (a Taylor series for small turns; re-synced
                    # with the angle at every neighbour-list build)
                    state[P_COS, i], state[P_SIN, i] = rotate_unit(state[P_COS, i],
                                                                   state[P_SIN, i], w * dt)
                state[P_KW, i] = kw
                state[P_W, i] = w + kw
            v2 = vx * vx + vy * vy
            if not (v2 <= speed2 and math.isfinite(state[P_X, i]) and math.isfinite(state[P_Y, i])
                    and math.isfinite(state[P_TH, i])):
                _fail(istate, ERR_NONFINITE if not math.isfinite(v2 + state[P_X, i] + state[P_Y, i]
                                                                + state[P_TH, i]) else ERR_SPEED, i)
                diag[D_ERR_VALUE] = math.sqrt(v2)
                diag[D_TIME] += dt
                return step
        t = diag[D_TIME] + dt
        diag[D_TIME] = t
        ves_x, ves_y, ves_vx, ves_vy = vessel_kinematics(t, drive)
        _apply_boundaries(state, istate, diag, prm, cfg, ves_x, ves_y, ves_vx, ves_vy)
        power = compute_forces(state, pairs, pdata, istate, diag, prm, cfg, ves_x, ves_y, ves_vx,
                               ves_vy, dt)
        for i in range(n):
            if act[i] == 0.0:
                continue
            inv_m = half / state[P_M, i]
            state[P_VX, i] += inv_m * state[P_FX, i] - state[P_KX, i]
            state[P_VY, i] += inv_m * state[P_FY, i] - state[P_KY, i]
            if rotation:
                state[P_W, i] += half * state[P_TQ, i] / state[P_I, i] - state[P_KW, i]
        diag[D_WORK_IN] += power * dt
        diag[D_WORK_ABS] += abs(power) * dt
        istate[I_STEP] += 1
        if istate[I_ERR] != 0:
            return step + 1
        # energy balance every guard_every steps and at the end of every call, so a short
        # call (a few steps of a fast impact) cannot return an energy gain unchecked
        if guard_every > 0 and (istate[I_STEP] % guard_every == 0 or step == n_steps - 1):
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
