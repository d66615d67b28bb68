"""Contact force laws: normal (eq. 6) and tangential (eq. 7).

Normal
  linear  f_N = k delta + c delta', c = 2 zeta sqrt(m_eff k), no tension (f_N >= 0).
          zeta is calibrated so that a binary impact rebounds with the scene's e
          (see ``vibrogym.contact_params``).
  hertz   2D line contact of elastic cylinders (Johnson, Contact Mechanics, 1985,
          sec. 5.6): delta = P/(pi E*) [ln(4 R_1/a) + ln(4 R_2/a) - 1] with P = F/L and
          half-width a = sqrt(4 P R*/(pi E*)).  E* = k/L (the scene stiffness per
          unit length); R_i are the radii of curvature at the contact point; a
          flat wall takes the particle's own radius in its log term (the
          half-space alone has no finite approach).  F(delta) is found by Newton.
          Damping uses the local tangent stiffness dF/d delta.
Tangential
  coulomb        f_T = -sign(v_t) min(mu f_N, gamma_t m_eff |v_t|), its viscous
                 branch integrated implicitly (``implicit_coulomb_force``), so
                 gamma_t does not limit the time step
  cundall_strack spring k_t xi (xi integrates v_t) plus gamma_t m_eff v_t,
                 capped at mu f_N; at the cap xi is reset so k_t xi = mu f_N.
  explicit Coulomb (kernel switch FRICTION_COULOMB_EXPLICIT, the law as written,
                 evaluated with the step's slip; stable only for gamma_t-rate x dt < 2):
                 kept as the reference of the implicit law.

Also here: ``linear_coulomb_force`` (both default laws of one contact, from its relative
velocity), ``tangential_compliance`` (the implicit law's 1/m_t) and ``rolling_torque``
(rolling resistance, model A of Ai et al. 2011).

Forces in N, overlaps in m, velocities in m/s.
"""
import math

import numba as nb

from .layout import FRICTION_COULOMB, FRICTION_COULOMB_EXPLICIT, NORMAL_LINEAR


@nb.njit(cache=True, error_model="numpy")
def hertz_line_force(overlap, length, modulus, rho_1, rho_2):
    """Force (N) and tangent stiffness (N/m) of the Johnson line contact law."""
    r_star = rho_1 * rho_2 / (rho_1 + rho_2)
    # delta(P) = P/(pi E) * (ln(16 rho1 rho2 / a^2) - 1), a^2 = 4 P R*/(pi E)
    # solve for u = ln P by Newton; start from the linear estimate
    pe = math.pi * modulus
    p = overlap * pe / 10.0
    for _ in range(30):
        a2 = 4.0 * p * r_star / pe
        lam = math.log(16.0 * rho_1 * rho_2 / a2) - 1.0
        if lam < 1.0:
            lam = 1.0
        f = p * lam / pe - overlap
        dfdp = (lam - 1.0) / pe
        if dfdp <= 0.0:
            dfdp = 1.0 / pe
        p_new = p - f / dfdp
        if p_new <= 0.0:
            p_new = 0.5 * p
        if abs(p_new - p) <= 1e-12 * p:
            p = p_new
            break
        p = p_new
    a2 = 4.0 * p * r_star / pe
    lam = math.log(16.0 * rho_1 * rho_2 / a2) - 1.0
    if lam < 1.0:
        lam = 1.0
    tangent = length * pe / max(lam - 1.0, 1.0)
    return p * length, tangent


@nb.njit(cache=True, error_model="numpy", inline="always")
def normal_force(model, overlap, rate, stiffness, zeta, m_eff, length, rho_1, rho_2, dt, c_lin):
    """Normal force magnitude (N, >= 0) and stored elastic energy (J).

    ``c_lin`` is the linear law's dashpot 2 zeta sqrt(m_eff k) (N s/m), precomputed by
    the caller; the Hertz law computes its own from the tangent stiffness.

    ``rate`` is d(overlap)/dt (m/s), positive while approaching.  The dashpot
    switches on with a jump when a contact opens; its first impulse is
    scaled by the fraction of the step ``dt`` (s) the contact actually
    existed (the onset time overlap/rate is known), which removes the O(dt)
    error of the realised restitution.
    """
    if model == NORMAL_LINEAR:
        spring = stiffness * overlap
        energy = 0.5 * stiffness * overlap * overlap
        damping = c_lin * rate
    else:
        spring, k_loc = hertz_line_force(overlap, length, stiffness / length, rho_1, rho_2)
        energy = 0.5 * spring * overlap  # secant estimate, used only by the guard
        damping = 2.0 * zeta * math.sqrt(m_eff * k_loc) * rate
    if rate > 0.0 and overlap < 0.5 * rate * dt:
        damping *= 0.5 + overlap / (rate * dt)
    return max(spring + damping, 0.0), energy


@nb.njit(cache=True, error_model="numpy", inline="always")
def tangential_force(model, slip, f_n, mu, gamma_t, m_eff, xi, k_t, dt):
    """Tangential force (N) opposing slip (m/s), and the updated spring xi (m).

    The explicit laws: regularised Coulomb (``FRICTION_COULOMB`` or
    ``FRICTION_COULOMB_EXPLICIT``) as written, or Cundall-Strack.  The stepper's
    ``coulomb`` uses ``implicit_coulomb_force`` instead.
    """
    cap = mu * f_n
    if model == FRICTION_COULOMB or model == FRICTION_COULOMB_EXPLICIT:
        f_t = -gamma_t * m_eff * slip
        if f_t > cap:
            f_t = cap
        elif f_t < -cap:
            f_t = -cap
        return f_t, 0.0
    xi = xi + slip * dt
    f_t = -k_t * xi - gamma_t * m_eff * slip
    if f_t > cap:
        f_t = cap
        xi = -cap / k_t
    elif f_t < -cap:
        f_t = -cap
        xi = cap / k_t
    return f_t, xi


@nb.njit(cache=True, error_model="numpy", inline="always")
def radius_of_curvature(nx, ny, cos_t, sin_t, r, b):
    """Radius of curvature (m) of the ellipse where its outward normal is n."""
    l1 = nx * cos_t + ny * sin_t
    l2 = -nx * sin_t + ny * cos_t
    q = r * r * l1 * l1 + b * b * l2 * l2
    return r * r * b * b / (q * math.sqrt(q))


@nb.njit(cache=True, error_model="numpy", inline="always")
def implicit_coulomb_force(slip, f_n, mu, gamma_t, m_eff, compliance, f_prev, dt, dt_prev):
    """Regularised Coulomb friction with its viscous branch integrated implicitly (N).

    The law is f = -sign(v) min(mu f_N, c |v|), c = gamma_t m_eff.  Explicitly,
    the viscous branch is a stiff linear damper: the slip v of a contact
    responds to its own force as dv/dt = f / m_t, with the tangential
    effective mass 1/m_t = sum over both bodies of 1/m + (a.n)^2/I (a the lever
    arm to the contact point; a.n is the arm of a tangential force), so it
    decays at the rate lambda = c/m_t, and velocity Verlet is stable only for
    lambda dt < 2 (it chatters from lambda dt ~ 0.5): the old cap on dt.

    Here the viscous force is the backward-Euler one.  ``slip`` is the slip at
    the end of the step predicted with the previous forces (the stepper's
    extrapolated velocity), which includes this contact's previous force
    ``f_prev`` acting for ``dt_prev`` (dt; 0 when the velocities are not
    extrapolated).  Without it the slip would be v_free = slip - dt_prev f_prev/m_t;
    with the new force f it is v_free + dt f/m_t.  Asking f = -c (v_free + dt f/m_t)
    gives, with ``compliance`` for 1/m_t,

        f = -c v_free / (1 + c dt / m_t),   then |f| <= mu f_N (sliding),

    i.e. the end slip v_free / (1 + lambda dt) of backward Euler (L-stable).

    Properties (per contact, velocity Verlet, linear analysis in (v, f)):
    * unconditionally stable: the step's amplification matrix has trace
      1 - q/2 and determinant q/2 with q = lambda dt / (1 + lambda dt) < 1;
    * the force never exceeds what stops the free slip within the step
      (|f| dt / m_t < |v_free|), so the viscous branch cannot reverse it, and as
      lambda dt -> infinity it becomes a sticking constraint;
    * in steady state (f_prev = f) it is exactly f = -c v: a block below its
      friction angle creeps at g sin(alpha)/gamma_t at any dt, as with the
      explicit law at small dt;
    * for lambda dt << 1 it equals the explicit law to O((lambda dt)^2) while
      viscous, and the sliding branch (mu f_N) is unchanged.
    Several contacts on one body are solved independently (a Jacobi sweep per
    step), which can overshoot when they share a body; ``compliance`` = 1/m_t
    is therefore computed with each body's inverse mass and inertia multiplied
    by its number of contacts (mass splitting).  The split compliance D' bounds
    the coupled one (W <= D' by Cauchy-Schwarz), which keeps the coupled
    iteration stable for any dt (the per-mode analysis above with the
    eigenvalue r of D'^-1 W in (0, 1]: trace 1 + q - 3qr/2, determinant
    q (1 - r/2)); a single contact (n = 1) keeps the exact m_t.
    """
    c = gamma_t * m_eff
    gain = c / (1.0 + c * dt * compliance)   # for a disk independent of the geometry: early
    v_free = slip - dt_prev * compliance * f_prev
    f_t = -gain * v_free
    cap = mu * f_n
    # branch-free clamp: stick/slip flips often, and a mispredicted branch here would
    # wait for the division
    return min(max(f_t, -cap), cap)


@nb.njit(cache=True, error_model="numpy", inline="always")
def rolling_torque(mu_r, r_roll, f_n, w_rel, inv_inertia, dt):
    """Rolling-resistance torque (N m) on body i of a contact: the directional constant
    torque of model A in Ai et al. (2011, Powder Technol. 206, 269-282; Zhou et al. 1999,
    Physica A 269, 536), M = -mu_r R_r f_n sign(w_rel), with w_rel = w_i - w_j (rad/s) the
    relative spin and R_r the rolling radius (m).  Its known flaw is chatter about
    w_rel = 0; here the torque is capped at what stops the relative spin within one step,
    |M| <= |w_rel| / (dt * inv_inertia) (inv_inertia = the bodies' split inverse inertias
    summed, 1/(kg m^2)), so it never reverses the spin: it only dissipates, and a body at
    rest stays at rest while the driving torque is below mu_r R_r f_n."""
    if f_n <= 0.0 or w_rel == 0.0 or inv_inertia <= 0.0:
        return 0.0
    cap = abs(w_rel) / (dt * inv_inertia)
    m = min(mu_r * r_roll * f_n, cap)
    return -m if w_rel > 0.0 else m


@nb.njit(cache=True, error_model="numpy", inline="always")
def tangential_compliance(nx, ny, ax, ay, bx, by, sm_i, si_i, sm_j, si_j, q):
    """1/m_t (1/kg) of the implicit Coulomb law: ``q`` when given (>= 0), else from the split
    inverse masses and inertias and the arms a.n, b.n of a tangential force (see
    ``contact_force``)."""
    if q >= 0.0:
        return q
    l_i = ax * nx + ay * ny      # arm of a tangential force about each centre
    l_j = bx * nx + by * ny
    return sm_i + si_i * l_i * l_i + sm_j + si_j * l_j * l_j


@nb.njit(cache=True, error_model="numpy", inline="always")
def linear_coulomb_force(nx, ny, overlap, ax, ay, rel_x, rel_y, k, c_lin, mu, gamma_t, m_eff,
                         compliance, xi, dt, dt_spring):
    """``contact_force`` for the default laws -- the linear spring-dashpot and the implicit
    Coulomb friction -- from the relative velocity (rel_x, rel_y) of i against j at the
    contact point (m/s) and the tangential compliance (1/kg, ``tangential_compliance``);
    the other arguments and the returns as in ``contact_force``.  ``disk_forces`` calls it
    directly (``.disk_forces``)."""
    tx = -ny
    ty = nx
    rate = rel_x * nx + rel_y * ny
    slip = rel_x * tx + rel_y * ty
    f_n, e_el = normal_force(NORMAL_LINEAR, overlap, rate, k, 0.0, m_eff, 0.0, 1.0, 1.0, dt,
                             c_lin)
    f_t = implicit_coulomb_force(slip, f_n, mu, gamma_t, m_eff, compliance, xi, dt, dt_spring)
    # force on i: -f_n n + f_t t
    fx = -f_n * nx + f_t * tx
    fy = -f_n * ny + f_t * ty
    return fx, fy, ax * fy - ay * fx, f_t, e_el
