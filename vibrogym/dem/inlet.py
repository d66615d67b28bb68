"""Hopper inlet at the left end: gate contact and particle insertion from a reservoir.

This module owns the kernel side of ``left_end = "hopper"`` (``cfg[C_LEFT_END] ==
LEFT_HOPPER``).  Geometry, in the vessel frame (x from the left end wall, y above
the floor):

* the vessel's left wall at x = 0 is the hopper's back wall (``compute_forces``);
* the gate is a thin vertical plate at x = x_g (``prm[K_INLET_GATE_X]``) from its
  lower edge at y = h_g (``prm[K_INLET_GATE_H]``) upwards; particles under it pass.
  A particle meets either a face of the plate (the ellipse-line contact of the
  walls, ``wall_contact``) or its lower edge, a point: the ellipse-point contact is
  the ellipse-ellipse common-normal solve against a disk of radius ``EDGE_RADIUS``
  (1 nm, i.e. a point) -- for a convex body and an interior point,
  min_n (h(n) - d.n) is the point's depth.  The face applies while the ellipse's
  deepest point into the plate's plane lies at or above the edge, the edge
  otherwise (both give the same depth at the switch).  Both go through
  ``contact_force`` with the particle-wall constants, the plate moving with the
  vessel (:func:`gate_forces`, called after ``compute_forces``);
* the insertion slots: a grid of disks of radius r (the inserted particle's
  bounding circle) in the chute between back wall and gate below h_g, at a pitch of
  at most 2 r s (s = ``SLOT_SPACING``): columns evenly from x = r s (a gap r (s - 1)
  from the back wall) to x_g - r s, rows evenly from y = r s (the same gap above the
  floor) to y = h_g + head - r (the top slot touches the gate's edge height, or the
  head ``prm[K_INLET_HEAD]`` above it: a hopper whose material stands that high above
  the edge, held back by the plate, and presses the bed under it), so the whole
  chute is covered however h_g and x_g compare with the particle size
  (:func:`slot_grid`, :func:`slot_centre`; neighbouring slots may overlap, which
  only means that filling one blocks the other).  Every slot lies below h_g + head
  and clear of the floor, the back wall and the plate.  The lowest ``MAX_SLOTS`` slots
  are used.

Insertion rule (:func:`hopper_inlet`, once per step after the drift): "the bed
under the gate is below h_g" (with a head: "the hopper's material stands below
h_g + head") means some slot is free, i.e. no active particle's
bounding circle overlaps it (|c_j - s| < r_j + r).  When a slot is free, the
reservoir is not empty (``istate[I_RESERVOIR]`` > 0) and at least
``prm[K_INLET_INTERVAL]`` has passed since the last insertion, the reservoir
particle of lowest index is activated in the lowest free slot (bottom row first,
then from the back wall), at rest relative to the tray (velocity = the vessel's,
no spin) with its pre-drawn angle ``P_INSERT_TH`` -- no random numbers in the
kernel.  One insertion per step at most.  Its bounding circle is clear of every
active particle, so the neighbour list is rebuilt at the next step.
"""
import math

import numba as nb

from .contacts import contact_force, wall_contact
from .forces import radius_of_curvature
from .geometry import pair_contact_cs, support_point
from .layout import *  # noqa: F401,F403  (row and index names)

SLOT_SPACING = 1.02     # slot pitch / particle diameter: a 1 % gap each side of a slot
EDGE_RADIUS = 1e-9      # m: the gate's lower edge is a point (a disk this small)
MAX_SLOTS = 64          # slots of one inlet (one bit each in the occupancy mask)


@nb.njit(cache=True, error_model="numpy")
def slot_grid(gate_x, gate_h, r):
    """Columns and rows of the insertion slots for particles of semi-major axis r (m) in a
    chute of width gate_x whose slots reach up to gate_h (m; the gate height plus the head)."""
    pitch = 2.0 * r * SLOT_SPACING
    span_x = max(gate_x - pitch, 0.0)
    span_y = max(gate_h - r - 0.5 * pitch, 0.0)
    return 1 + int(math.ceil(span_x / pitch - 1e-9)), 1 + int(math.ceil(span_y / pitch - 1e-9))


@nb.njit(cache=True, error_model="numpy")
def slot_centre(k, n_cols, n_rows, gate_x, gate_h, r):
    """Centre (x, y) of slot k (row-major from the bottom row, the back wall first),
    relative to the vessel's left end and floor (m)."""
    row = k // n_cols
    col = k - row * n_cols
    half = r * SLOT_SPACING
    if n_cols > 1:
        x = half + col * (gate_x - 2.0 * half) / (n_cols - 1)
    else:
        x = 0.5 * gate_x
    y = half
    if n_rows > 1:
        y += row * (gate_h - r - half) / (n_rows - 1)
    return x, y


@nb.njit(cache=True, error_model="numpy")
def free_slot(state, prm, ves_x, ves_y, r):
    """Lowest free insertion slot for a particle of semi-major axis r, and a clearance.

    Returns (k, margin): k the index of the lowest free slot, or -1 when every slot is
    blocked; then ``margin`` (m) is the smallest, over the slots, of the deepest blocker's
    overlap ``r_j + r - |c_j - s|`` with the slot: no slot can come free before some
    active particle has moved more than ``margin`` relative to the vessel (the stepper
    skips the scan until then, :func:`inlet_scan_due`).  ``margin`` is -1 when k >= 0
    or there are no slots.
    """
    gate_x = prm[K_INLET_GATE_X]
    gate_h = prm[K_INLET_GATE_H] + prm[K_INLET_HEAD]     # the slots' top
    n_cols, n_rows = slot_grid(gate_x, gate_h, r)
    n_slots = min(n_cols * n_rows, MAX_SLOTS)
    if n_slots <= 0:
        return -1, -1.0
    act = state[P_ACTIVE]
    n = state.shape[1]
    margin = 1e300
    for k in range(n_slots):          # bottom row first, from the back wall: the lowest first
        sx, sy = slot_centre(k, n_cols, n_rows, gate_x, gate_h, r)
        deepest = 0.0
        for j in range(n):
            if act[j] == 0.0:
                continue
            reach = state[P_R, j] + r
            dx = state[P_X, j] - ves_x - sx
            dy = state[P_Y, j] - ves_y - sy
            if dx >= reach or dy >= reach or dx <= -reach or dy <= -reach:
                continue                 # cheap rejection
            d2 = dx * dx + dy * dy
            if d2 < reach * reach:
                depth = reach - math.sqrt(d2)
                if depth > deepest:
                    deepest = depth
        if deepest <= 0.0:
            return k, -1.0
        if deepest < margin:
            margin = deepest
    return -1, margin


@nb.njit(cache=True, error_model="numpy", inline="always")
def inlet_scan_due(margin, moved):
    """Whether :func:`hopper_inlet` must look for a free slot: always when the last scan's
    clearance ``margin`` is unknown (< 0), else once the particles may have moved,
    relative to the vessel, by half of it (``moved``: a bound, m, summed since that scan;
    the factor 2 keeps round-off from ever skipping a slot that an exact scan would find).
    A skipped step is one where the scan would have found every slot blocked: the
    insertions are exactly those of scanning every step."""
    return margin < 0.0 or moved >= 0.5 * margin


@nb.njit(cache=True, error_model="numpy")
def hopper_inlet(state, istate, diag, prm, ves_x, ves_y, ves_vx, ves_vy):
    """Insert one reservoir particle if the rule of the module docstring allows it.

    Returns (the inserted particle's index or -1, the clearance margin of
    :func:`free_slot`: > 0 only when it scanned and found every slot blocked).  Call
    after the drift, with the vessel's displacement and velocity at the new time
    ``diag[D_TIME]``.
    """
    if istate[I_RESERVOIR] <= 0:
        return -1, -1.0
    t = diag[D_TIME]
    # the 1e-9 dt slack keeps an interval of a whole number of steps from losing one to rounding
    if t - diag[D_LAST_INSERT] < prm[K_INLET_INTERVAL] - 1e-9 * prm[K_DT]:
        return -1, -1.0
    n = state.shape[1]
    i = -1
    for k in range(n):
        if state[P_RESERVOIR, k] != 0.0:
            i = k
            break
    if i < 0:             # counter out of step with the rows: trust the rows
        istate[I_RESERVOIR] = 0
        return -1, -1.0
    r = state[P_R, i]
    k, margin = free_slot(state, prm, ves_x, ves_y, r)
    if k < 0:
        return -1, margin
    gate_x = prm[K_INLET_GATE_X]
    gate_h = prm[K_INLET_GATE_H] + prm[K_INLET_HEAD]
    n_cols, n_rows = slot_grid(gate_x, gate_h, r)
    sx, sy = slot_centre(k, n_cols, n_rows, gate_x, gate_h, r)
    x_new = ves_x + sx
    state[P_UNWRAP, i] += state[P_X, i] - x_new    # unwrapped x continues (as a re-feed)
    state[P_X, i] = x_new
    state[P_Y, i] = ves_y + sy
    th = state[P_INSERT_TH, i]
    state[P_TH, i] = th
    state[P_COS, i] = math.cos(th)
    state[P_SIN, i] = math.sin(th)
    state[P_VX, i] = ves_vx
    state[P_VY, i] = ves_vy
    state[P_W, i] = 0.0
    state[P_KX, i] = 0.0
    state[P_KY, i] = 0.0
    state[P_KW, i] = 0.0
    state[P_FX, i] = 0.0
    state[P_FY, i] = 0.0
    state[P_TQ, i] = 0.0
    state[P_XI_FLOOR, i] = 0.0
    state[P_XI_LEFT, i] = 0.0
    state[P_XI_RIGHT, i] = 0.0
    state[P_XI_GATE, i] = 0.0
    state[P_NCONTACT, i] = 0.0
    state[P_NCONTACT_PREV, i] = 0.0
    state[P_RESERVOIR, i] = 0.0
    state[P_INSERT_TIME, i] = t
    state[P_ACTIVE, i] = 1.0
    istate[I_RESERVOIR] -= 1
    istate[I_NINSERTED] += 1
    istate[I_FORCE_REBUILD] = 1
    diag[D_LAST_INSERT] = t
    return i, -1.0


@nb.njit(cache=True, error_model="numpy", inline="always")
def _edge_contact(state, i, ex, ey, vwx, vwy, xi, prm, cfg, dt_spring, sm_i, si_i):
    """Particle i against the gate's lower edge, the point (ex, ey).  Same returns as
    ``wall_contact``: force, torque, history, power, elastic energy, overlap."""
    cx = state[P_X, i]
    cy = state[P_Y, i]
    r = state[P_R, i]
    b = state[P_B, i]
    cos_t = state[P_COS, i]
    sin_t = state[P_SIN, i]
    overlap, nx, ny, ax, ay, _it, _fb, _conv = pair_contact_cs(
        ex - cx, ey - cy, cos_t, sin_t, r, b, 1.0, 0.0, EDGE_RADIUS, EDGE_RADIUS, 1.0, 0.0,
        False, prm[K_TOL], cfg[C_MAX_ITER])
    if overlap <= 0.0:
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, overlap
    k = prm[K_K_PW]
    rho_p = 1.0
    if cfg[C_NORMAL] != NORMAL_LINEAR:
        rho_p = radius_of_curvature(nx, ny, cos_t, sin_t, r, b)
    fx, fy, tq, xi, e_el = contact_force(
        prm, cfg, nx, ny, overlap, ax, ay, state[P_VX, i], state[P_VY, i], state[P_W, i],
        0.0, 0.0, vwx, vwy, 0.0, state[P_M, i], k, prm[K_ZETA_PW], state[P_C_PW, i],
        prm[K_MU_PW], rho_p, rho_p, xi, dt_spring, sm_i, si_i, 0.0, 0.0, -1.0)
    return fx, fy, tq, xi, fx * vwx + fy * vwy, e_el, overlap


@nb.njit(cache=True, error_model="numpy")
def gate_forces(state, istate, diag, prm, cfg, ves_x, ves_y, ves_vx, ves_vy, dt_spring):
    """Add the gate's contact forces to P_FX, P_FY, P_TQ (after ``compute_forces``).

    Returns the power (W) the gate puts into the particles; adds its elastic energy to
    ``diag[D_E_ELASTIC]``, its forces on the particles to ``diag[D_WALL_FX]``, ``D_WALL_FY`` and its contacts to ``P_NCONTACT``; flags an overlap beyond
    the limit like ``compute_forces``.
    """
    gx = ves_x + prm[K_INLET_GATE_X]
    gy = ves_y + prm[K_INLET_GATE_H]
    limit = prm[K_OVERLAP_LIMIT]
    split = cfg[C_FRICTION] == FRICTION_COULOMB
    act = state[P_ACTIVE]
    power = 0.0
    elastic = 0.0
    max_ratio = diag[D_MAX_OVERLAP]
    for i in range(state.shape[1]):
        if act[i] == 0.0:
            continue
        r = state[P_R, i]
        cx = state[P_X, i]
        cy = state[P_Y, i]
        if abs(cx - gx) >= r or cy + r <= gy:      # bounding circle clear of the plate
            state[P_XI_GATE, i] = 0.0
            continue
        sm_i = state[P_SPLIT_M, i] if split else 0.0
        si_i = state[P_SPLIT_I, i] if split else 0.0
        q_i = state[P_SPLIT_Q, i] if split and r == state[P_B, i] else -1.0   # disk: see contacts
        mx = -1.0 if cx < gx else 1.0               # the face on the particle's side
        _h, ox, oy = support_point(mx, 0.0, state[P_COS, i], state[P_SIN, i], r, state[P_B, i])
        if cy - oy >= gy:    # deepest point into the plate's plane at or above the edge: face
            fx, fy, tq, xi, pw, e_el, ovl = wall_contact(
                state, i, gx, gy, mx, 0.0, ves_vx, ves_vy, state[P_XI_GATE, i], prm, cfg,
                dt_spring, sm_i, si_i, q_i)
        else:
            fx, fy, tq, xi, pw, e_el, ovl = _edge_contact(
                state, i, gx, gy, ves_vx, ves_vy, state[P_XI_GATE, i], prm, cfg, dt_spring,
                sm_i, si_i)
        if ovl <= 0.0:
            state[P_XI_GATE, i] = 0.0
            continue
        state[P_XI_GATE, i] = xi
        state[P_FX, i] += fx
        state[P_FY, i] += fy
        state[P_TQ, i] += tq
        state[P_NCONTACT, i] += 1.0
        diag[D_WALL_FX] += fx      # the gate is part of the tray (its reaction, see .tray)
        diag[D_WALL_FY] += fy
        power += pw
        elastic += e_el
        b = state[P_B, i]
        if ovl > max_ratio * b:
            max_ratio = ovl / b
        if ovl > limit * b:
            istate[I_ERR] = ERR_OVERLAP
            istate[I_ERR_PARTICLE] = i
            diag[D_ERR_VALUE] = ovl / b
    diag[D_MAX_OVERLAP] = max_ratio
    diag[D_E_ELASTIC] += elastic
    return power
