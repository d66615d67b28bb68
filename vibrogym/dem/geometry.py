"""Contact geometry of elliptic cylinders: ellipse-line and ellipse-ellipse.

An ellipse with semi-axes (r, b) turned by theta has the support function
``h(n) = sqrt(r^2 (n.e1)^2 + b^2 (n.e2)^2)`` (e1, e2 its body axes); with the
normal angle phi this is ``h(phi)^2 = S + D cos 2(phi - theta)``,
``S = (r^2 + b^2)/2``, ``D = (r^2 - b^2)/2``.

* Ellipse-line (floor, end walls): closed form, overlap ``h(m) - dist``.
* Ellipse-ellipse: the common normal of the paper (points A_i, A_j whose normals
  are collinear with A_iA_j) is the stationary point of the separation
  ``g(phi) = d.n - h_i(phi) - h_j(phi)`` (d = c_j - c_i); the overlap is
  ``-max g``.  Since ``g + g'' = -(rho_i + rho_j)`` (rho the radii of
  curvature), g is concave wherever the pair is separated or only slightly
  overlapping, so Newton's method converges quadratically from a warm start.
  The normal is carried as a unit vector and turned by each Newton step
  (no trigonometry on the warm path).  On a cold start, or when Newton
  stalls, a bracketed safeguarded Newton on ``g'`` starts from the best of
  ``N_SAMPLE`` sampled normals.
* Disks (r == b) take the exact closed form.

Lengths in m, angles in rad.  n points from particle i to particle j.
"""
import math

import numba as nb

N_SAMPLE = 32      # sampled normals of the robust (cold-start) solve
TRACK_GAP = 0.25   # separated pairs farther apart than this x the minor axis skip the Newton update


@nb.njit(cache=True, error_model="numpy", inline="always")
def support_point(nx, ny, cos_t, sin_t, r, b):
    """Support value h(n) (m) and support point offset from the centre (m)."""
    l1 = nx * cos_t + ny * sin_t
    l2 = -nx * sin_t + ny * cos_t
    h = math.sqrt(r * r * l1 * l1 + b * b * l2 * l2)
    p1 = r * r * l1 / h
    p2 = b * b * l2 / h
    return h, cos_t * p1 - sin_t * p2, sin_t * p1 + cos_t * p2


@nb.njit(cache=True, error_model="numpy", inline="always")
def line_contact(cx, cy, cos_t, sin_t, r, b, px, py, mx, my):
    """Ellipse against the line through (px, py) with unit inward normal (mx, my).

    Returns (overlap m, contact point x, y).  Overlap <= 0 means no contact.
    The contact point is midway between the ellipse's deepest point and the line.
    """
    h, ox, oy = support_point(mx, my, cos_t, sin_t, r, b)
    dist = (cx - px) * mx + (cy - py) * my
    overlap = h - dist
    half = 0.5 * overlap
    return overlap, cx - ox + half * mx, cy - oy + half * my


@nb.njit(cache=True, error_model="numpy", inline="always")
def _gap(nx, ny, dx, dy, ci, si, r2_i, b2_i, cj, sj, r2_j, b2_j):
    """g(n) = d.n - h_i - h_j, with the body-frame components of n and h_i, h_j."""
    l1i = nx * ci + ny * si
    l2i = -nx * si + ny * ci
    l1j = nx * cj + ny * sj
    l2j = -nx * sj + ny * cj
    h_i = math.sqrt(r2_i * l1i * l1i + b2_i * l2i * l2i)
    h_j = math.sqrt(r2_j * l1j * l1j + b2_j * l2j * l2j)
    return dx * nx + dy * ny - h_i - h_j, l1i, l2i, l1j, l2j, h_i, h_j


@nb.njit(cache=True, error_model="numpy", inline="always")
def _slopes(nx, ny, dx, dy, l1i, l2i, l1j, l2j, h_i, h_j, dr_i, dr_j):
    """g'(phi), g''(phi) and h_i', h_j' from the terms of ``_gap`` (dr = r^2 - b^2)."""
    inv_i = 1.0 / h_i
    inv_j = 1.0 / h_j
    h1_i = -dr_i * l1i * l2i * inv_i
    h1_j = -dr_j * l1j * l2j * inv_j
    h2_i = (-dr_i * (l1i * l1i - l2i * l2i) - h1_i * h1_i) * inv_i
    h2_j = (-dr_j * (l1j * l1j - l2j * l2j) - h1_j * h1_j) * inv_j
    g1 = -dx * ny + dy * nx - h1_i - h1_j
    g2 = -(dx * nx + dy * ny) - h2_i - h2_j
    return g1, g2, h1_i, h1_j


@nb.njit(cache=True, error_model="numpy", inline="always")
def _separation(nx, ny, dx, dy, ci, si, dr_i, r2_i, b2_i, cj, sj, dr_j, r2_j, b2_j):
    """g(n), g', g'' (derivatives with respect to the normal angle), h_i, h_j, h_i', h_j'.

    Support points follow as h n + h' t.  ``dr = r^2 - b^2``, ``r2 = r^2``, ``b2 = b^2``.
    """
    g, l1i, l2i, l1j, l2j, h_i, h_j = _gap(nx, ny, dx, dy, ci, si, r2_i, b2_i, cj, sj, r2_j, b2_j)
    g1, g2, h1_i, h1_j = _slopes(nx, ny, dx, dy, l1i, l2i, l1j, l2j, h_i, h_j, dr_i, dr_j)
    return g, g1, g2, h_i, h_j, h1_i, h1_j


@nb.njit(cache=True, error_model="numpy", inline="always")
def rotate_unit(nx, ny, angle):
    """Unit vector n turned by ``angle`` (rad); a Taylor series for tiny angles."""
    if abs(angle) < 1e-3:
        a2 = angle * angle
        c = 1.0 - 0.5 * a2 * (1.0 - a2 / 12.0)
        s = angle * (1.0 - a2 / 6.0 * (1.0 - a2 / 20.0))
    else:
        c = math.cos(angle)
        s = math.sin(angle)
    return c * nx - s * ny, s * nx + c * ny


@nb.njit(cache=True, error_model="numpy")
def _robust_normal(dx, dy, ci, si, dr_i, r2_i, b2_i, cj, sj, dr_j, r2_j, b2_j, tol, max_iter,
                   iters):
    """Robust path of ``ellipse_normal_cs``: sample, bracket, safeguarded Newton on g'(phi)."""
    dphi = 2.0 * math.pi / N_SAMPLE
    base = math.atan2(dy, dx)
    best_g = -1e300
    best_phi = base
    for k in range(N_SAMPLE):
        phi = base + k * dphi
        g, g1, g2, h_i, h_j, h1_i, h1_j = _separation(math.cos(phi), math.sin(phi), dx, dy, ci, si,
                                                      dr_i, r2_i, b2_i, cj, sj, dr_j, r2_j, b2_j)
        if g > best_g:
            best_g = g
            best_phi = phi
    lo = best_phi - dphi
    hi = best_phi + dphi
    phi = best_phi
    converged = False
    for _ in range(4 * max_iter + 60):
        g, g1, g2, h_i, h_j, h1_i, h1_j = _separation(math.cos(phi), math.sin(phi), dx, dy, ci, si,
                                                      dr_i, r2_i, b2_i, cj, sj, dr_j, r2_j, b2_j)
        iters += 1
        if g2 < 0.0 and abs(g1 / g2) < tol:
            phi -= g1 / g2
            converged = True
            break
        if g1 > 0.0:
            lo = phi
        else:
            hi = phi
        if hi - lo < tol:
            converged = True
            break
        trial = phi - g1 / g2 if g2 < 0.0 else 0.5 * (lo + hi)
        if trial <= lo or trial >= hi:
            trial = 0.5 * (lo + hi)
        phi = trial
    nx = math.cos(phi)
    ny = math.sin(phi)
    if not converged:
        g, g1, g2, h_i, h_j, h1_i, h1_j = _separation(nx, ny, dx, dy, ci, si, dr_i, r2_i, b2_i,
                                                      cj, sj, dr_j, r2_j, b2_j)
    return nx, ny, -g, iters, True, converged, h_i, h_j, h1_i, h1_j



@nb.njit(cache=True, error_model="numpy", inline="always")
def ellipse_normal_cs(dx, dy, ci, si, r_i, b_i, cj, sj, r_j, b_j, nx0, ny0, warm, tol, max_iter):
    """Common normal of two ellipses, d = c_j - c_i, orientations as (cos, sin).

    Maximises the separation g(n) = d.n - h_i(n) - h_j(n).  Returns
    (nx, ny, overlap m, iterations, used_fallback, converged, h_i, h_j, h_i', h_j').
    A Newton step below ``tol`` (rad) is accepted as the last one: Newton
    converges quadratically, so the normal's error after it is of order
    tol^2 (the ratio of the third to the second derivative of g is of order
    one).  Separated pairs (g > 0) closer than TRACK_GAP minor axes take one
    Newton step per call to keep tracking the closest-approach direction as
    the next warm start; farther ones only evaluate g.  Cold
    starts first try the centre line d: if g > 0 there the pair is
    separated; otherwise (and when Newton stalls) the best of ``N_SAMPLE``
    sampled normals starts a bracketed, safeguarded Newton.
    """
    r2_i = r_i * r_i
    b2_i = b_i * b_i
    r2_j = r_j * r_j
    b2_j = b_j * b_j
    dr_i = r2_i - b2_i
    dr_j = r2_j - b2_j
    iters = 0
    if warm:
        nx = nx0
        ny = ny0
    else:
        dist = math.sqrt(dx * dx + dy * dy)
        nx = dx / dist
        ny = dy / dist
    b_min = min(b_i, b_j)
    for it in range(max_iter if warm else 1):
        g, l1i, l2i, l1j, l2j, h_i, h_j = _gap(nx, ny, dx, dy, ci, si, r2_i, b2_i, cj, sj,
                                               r2_j, b2_j)
        iters += 1
        if it == 0 and g > TRACK_GAP * b_min:
            # clearly separated along the start normal: no contact, nothing to refine yet
            return nx, ny, -g, iters, False, True, h_i, h_j, 0.0, 0.0
        g1, g2, h1_i, h1_j = _slopes(nx, ny, dx, dy, l1i, l2i, l1j, l2j, h_i, h_j, dr_i, dr_j)
        if g2 >= 0.0:
            break
        step = -g1 / g2
        if step > 0.5:
            step = 0.5
        elif step < -0.5:
            step = -0.5
        if g > 0.0 and it == 0:
            # separated (max g >= g > 0): no contact; track the nearest direction
            nx, ny = rotate_unit(nx, ny, step)
            return nx, ny, -g, iters, False, True, h_i, h_j, h1_i, h1_j
        if not warm:
            break      # overlapping on the centre line without a warm start: robust path
        nx, ny = rotate_unit(nx, ny, step)
        if abs(step) < tol:
            return nx, ny, -g, iters, False, True, h_i, h_j, h1_i, h1_j
    # ---- robust path (a called function: it is rare, and large) ----
    return _robust_normal(dx, dy, ci, si, dr_i, r2_i, b2_i, cj, sj, dr_j, r2_j, b2_j, tol,
                          max_iter, iters)


@nb.njit(cache=True, error_model="numpy", inline="always")
def pair_contact_cs(dx, dy, ci, si, r_i, b_i, cj, sj, r_j, b_j, nx0, ny0, warm, tol, max_iter):
    """Overlap and contact geometry of particles i and j, d = c_j - c_i (m).

    Returns (overlap m, nx, ny, contact point relative to c_i (m, m),
    iterations, used_fallback, converged).  Disks use the exact formula.
    """
    if r_i == b_i and r_j == b_j:
        dist = math.sqrt(dx * dx + dy * dy)
        nx = dx / dist
        ny = dy / dist
        overlap = r_i + r_j - dist
        arm = r_i - 0.5 * overlap
        return overlap, nx, ny, arm * nx, arm * ny, 0, False, True
    nx, ny, overlap, iters, fallback, converged, h_i, h_j, h1_i, h1_j = ellipse_normal_cs(
        dx, dy, ci, si, r_i, b_i, cj, sj, r_j, b_j, nx0, ny0, warm, tol, max_iter)
    # support points: A_i = c_i + h_i n + h_i' t and A_j = c_j - (h_j n + h_j' t), t = (-ny, nx);
    # the contact point is their midpoint
    cpx = 0.5 * ((h_i - h_j) * nx - (h1_i - h1_j) * ny + dx)
    cpy = 0.5 * ((h_i - h_j) * ny + (h1_i - h1_j) * nx + dy)
    return overlap, nx, ny, cpx, cpy, iters, fallback, converged


@nb.njit(cache=True, error_model="numpy")
def ellipse_normal(dx, dy, th_i, r_i, b_i, th_j, r_j, b_j, phi_start, warm, tol, max_iter):
    """Angles (rad) in; (phi, overlap, iterations, used_fallback, converged) out."""
    res = ellipse_normal_cs(dx, dy, math.cos(th_i), math.sin(th_i), r_i, b_i, math.cos(th_j),
                            math.sin(th_j), r_j, b_j, math.cos(phi_start), math.sin(phi_start),
                            warm, tol, max_iter)
    return math.atan2(res[1], res[0]), res[2], res[3], res[4], res[5]


@nb.njit(cache=True, error_model="numpy")
def pair_contact(dx, dy, th_i, r_i, b_i, th_j, r_j, b_j, phi_start, warm, tol, max_iter):
    """Angles (rad) in; (overlap, nx, ny, cpx, cpy, phi, iterations, fallback, converged) out."""
    res = pair_contact_cs(dx, dy, math.cos(th_i), math.sin(th_i), r_i, b_i, math.cos(th_j),
                          math.sin(th_j), r_j, b_j, math.cos(phi_start), math.sin(phi_start),
                          warm, tol, max_iter)
    return (res[0], res[1], res[2], res[3], res[4], math.atan2(res[2], res[1]), res[5], res[6],
            res[7])
