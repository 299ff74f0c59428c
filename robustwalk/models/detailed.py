"""The detailed model (3.14)-(3.26): 13 DOF with a floating hip, cable stretch, the unilateral
spring with hard stop, and compliant ground with LuGre friction at both toes.

State ``x = (q, dq, d)`` (28): the coordinates (3.14) in (left, right) order (leg block 0 =
left), their rates, and the two LuGre bristle deflections (3.25). The robot never relabels its
own coordinates; relabelling (3.17) is a change of names done for the controller
(``layout.swap_leg_coordinates``), so P keeps block 0 = left.

Contact (Fig. 3.2, (3.23)-(3.26)) against a terrain of flat segments and vertical risers:
* each toe is a point; its penetration depth z and the outward normal n of the surface it
  entered come from ``terrain.penetration`` (tops and riser faces);
* normal force: ``F_n = z^n (k + lambda_a dz + lambda_b sgn(dz) sqrt|dz|)``, clipped at 0
  (no adhesion), with dz = d z/dt > 0 going deeper. (3.23) prints the damping terms with a
  minus sign: its z-dot is the toe's velocity along the outward normal, i.e. -dz here;
* LuGre friction (3.24)-(3.26): tangent t = (n_y, -n_x), slip velocity v = v_toe . t,
  ``dd/dt = v - |v| (sigma_0/alpha_0) d``, ``mu = sigma_0 d + sigma_1 dd/dt + alpha_2 v`` and
  the friction force ``-mu F_n t`` opposes slip. The bristle state rests at 0 out of contact;
* the front of each shin (the segment from knee to toe) is pushed back by any riser corner it
  has crossed, with the same normal law (no friction); that contact closes the shin switch
  (Fig. 2.8a). The toe switch closes when the toe's normal force is positive.

The hard-stop dampers on q_Bsp_L, q_Bsp_R act on the pulley B_Spring alone (1.9e-3 kg m^2):
a 2 us time constant, applied exactly by the splitting of ``models.forces``.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from robustwalk import layout as L
from robustwalk._linalg import matvec, spd_solve
from robustwalk.kinematics import _point, toe
from robustwalk.models.forces import (add_cable_forces, add_motor_and_friction,
                                      spring_torque_soft, stop_active, stop_damping_decay)
from robustwalk.models.rigid_body import mass_matrix_and_bias
from robustwalk.terrain import height_at, penetration

N_STATE = 2 * L.N_DETAILED + 2
SHIN_CONTACT_MAX_DEPTH = 0.05  # m: deeper "crossings" are the corner behind the shin, not on it


@nb.njit(cache=True)
def ground_force(depth, rate, P):
    """Normal force of (3.23) for penetration ``depth`` >= 0 growing at ``rate``."""
    if depth <= 0.0:
        return 0.0
    zn = depth ** P[L.G_N]
    fn = zn * (P[L.G_K_GROUND] + P[L.G_LAMBDA_A] * rate
               + P[L.G_LAMBDA_B] * math.copysign(math.sqrt(abs(rate)), rate))
    return fn if fn > 0.0 else 0.0


@nb.njit(cache=True)
def toe_contact(q, dq, d, P, xs, hs, leg):
    """Force on a toe (world frame), the bristle rate and the normal force (3.23)-(3.26)."""
    p, J, _ = toe(q, dq, P, leg)
    v = matvec(J, dq)
    depth, nx, ny = penetration(xs, hs, p[0], p[1])
    if depth <= 0.0:
        return np.zeros(2), 0.0, 0.0, J
    rate = -(v[0] * nx + v[1] * ny)
    fn = ground_force(depth, rate, P)
    tx, ty = ny, -nx
    vt = v[0] * tx + v[1] * ty
    sigma0, sigma1, alpha0, alpha2 = P[L.G_SIGMA0], P[L.G_SIGMA1], P[L.G_ALPHA0], P[L.G_ALPHA2]
    dd = vt - abs(vt) * (sigma0 / alpha0) * d
    mu = sigma0 * d + sigma1 * dd + alpha2 * vt
    f = np.empty(2)
    f[0] = fn * nx - mu * fn * tx
    f[1] = fn * ny - mu * fn * ty
    return f, dd, fn, J


@nb.njit(cache=True)
def shin_contact(q, dq, P, ex, ey, leg):
    """Generalized force of riser corners pressing on the front of a shin, and its size."""
    off = L.GLOBAL_SIZE + L.LEG_SIZE * leg
    l_sh = P[off + L.L_LEN_SH]
    knee, _, _ = _point(q, dq, P, leg, 1, 0.0, P[off + L.L_LEN_TH])
    toe_p, _, _ = _point(q, dq, P, leg, 2, 0.0, l_sh)
    ux = (toe_p[0] - knee[0]) / l_sh
    uy = (toe_p[1] - knee[1]) / l_sh
    # forward normal of the shin: the axis turned 90 deg counter-clockwise (pointing +x when
    # the shin hangs down)
    fx, fy = -uy, ux
    if fx < 0.0:
        fx, fy = -fx, -fy
    gen = np.zeros(L.N_DETAILED)
    total = 0.0
    for i in range(ex.shape[0]):
        rx = ex[i] - knee[0]
        ry = ey[i] - knee[1]
        along = rx * ux + ry * uy
        if along <= 0.0 or along >= l_sh:
            continue
        # the corner is behind the shin's front face by ``depth``
        depth = -(rx * fx + ry * fy)
        if depth <= 0.0 or depth > SHIN_CONTACT_MAX_DEPTH:
            continue
        pc, Jc, _ = _point(q, dq, P, leg, 2, 0.0, along)
        vc = matvec(Jc, dq)
        rate = vc[0] * fx + vc[1] * fy  # the shin moving forward drives the corner deeper
        fn = ground_force(depth, rate, P)
        if fn <= 0.0:
            continue
        total += fn
        for j in range(L.N_DETAILED):
            gen[j] += Jc[0, j] * (-fn * fx) + Jc[1, j] * (-fn * fy)
    return gen, total


@nb.njit(cache=True)
def dynamics(x, u, P, xs, hs, ex, ey, soft):
    """dx/dt of (3.15)-(3.16) and the contact outputs [Ft_L, Fn_L, Ft_R, Fn_R, shin_L, shin_R]
    (world-frame toe forces as (F_x, F_y) per toe, then the shin contact force sizes).
    ``soft`` leaves the hard-stop dampers to the splitting."""
    n = L.N_DETAILED
    q = x[:n]
    dq = x[n:2 * n]
    M, h = mass_matrix_and_bias(q, dq, P)
    gam = np.zeros(n)
    add_motor_and_friction(dq, u, P, gam)
    out = np.zeros(6)
    dx = np.empty(N_STATE)
    for leg in range(2):
        base = L.LEG_BLOCK * leg
        add_cable_forces(q, dq, P, leg, gam)
        qb, dqb = q[base + L.BSP], dq[base + L.BSP]
        tau = spring_torque_soft(qb, dqb, P, leg)
        if not soft and stop_active(qb):
            tau -= P[L.G_K_VD1] * dqb
            if dqb < 0.0:
                tau += P[L.G_K_VD2] * math.sqrt(-dqb)
        gam[base + L.BSP] += tau
        f, dd, fn, J = toe_contact(q, dq, x[2 * n + leg], P, xs, hs, leg)
        for j in range(n):
            gam[j] += J[0, j] * f[0] + J[1, j] * f[1]
        dx[2 * n + leg] = dd
        out[2 * leg] = f[0]
        out[2 * leg + 1] = f[1]
        if ex.shape[0] > 0:
            gs, fs = shin_contact(q, dq, P, ex, ey, leg)
            gam += gs
            out[4 + leg] = fs
    dx[:n] = dq
    dx[n:2 * n] = spd_solve(M, gam - h)
    return dx, out


@nb.njit(cache=True)
def _apply_stop_dampers(x, P, dt):
    """Exact sub-step of the hard-stop dampers (each spring pulley in turn)."""
    n = L.N_DETAILED
    y = x
    M = np.zeros((1, 1))
    have_M = False
    for leg in range(2):
        i = L.LEG_BLOCK * leg + L.BSP
        if not stop_active(y[i]):
            continue
        if not have_M:
            M, _ = mass_matrix_and_bias(y[:n], y[n:2 * n], P)
            have_M = True
            y = y.copy()
        e = np.zeros(n)
        e[i] = 1.0
        w = spd_solve(M, e)
        mu = 1.0 / w[i]
        a_old = y[n + i]
        a_new = stop_damping_decay(a_old, mu, dt, P)
        y[n:2 * n] += w * (mu * (a_new - a_old))
    return y


@nb.njit(cache=True)
def _relax_bristles(x, P, xs, hs):
    """Out of contact the bristles rest (LuGre's state has no meaning off the ground)."""
    n = L.N_DETAILED
    for leg in range(2):
        p, _, _ = toe(x[:n], x[n:2 * n], P, leg)
        depth, _, _ = penetration(xs, hs, p[0], p[1])
        if depth <= 0.0:
            x[2 * n + leg] = 0.0


@nb.njit(cache=True)
def step(x, u, P, xs, hs, ex, ey, h):
    """One Strang step: exact stop dampers h/2, RK4 of the rest over h, dampers h/2."""
    x = _apply_stop_dampers(x, P, 0.5 * h)
    k1, _ = dynamics(x, u, P, xs, hs, ex, ey, True)
    k2, _ = dynamics(x + 0.5 * h * k1, u, P, xs, hs, ex, ey, True)
    k3, _ = dynamics(x + 0.5 * h * k2, u, P, xs, hs, ex, ey, True)
    k4, _ = dynamics(x + h * k3, u, P, xs, hs, ex, ey, True)
    x = x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    x = _apply_stop_dampers(x, P, 0.5 * h)
    _relax_bristles(x, P, xs, hs)
    return x


@nb.njit(cache=True)
def _toe_clearance(x, P, xs, hs, leg):
    """Height of a toe above the top under it (negative inside the ground)."""
    n = L.N_DETAILED
    p, _, _ = toe(x[:n], x[n:2 * n], P, leg)
    return p[1] - height_at(xs, hs, p[0])


@nb.njit(cache=True)
def advance(x, u, P, xs, hs, ex, ey, h, n_sub, watch_leg):
    """Integrate one control period (n_sub steps of h) with the torques held (zero-order hold).

    If the toe of ``watch_leg`` (0/1; -1 for none) touches down during the period, the instant
    is located by bisection on the step length (the state itself is integrated on as usual).
    Returns the final state, the contact outputs at the end, the touchdown time within the
    period (-1 if none) and a finite-ness flag."""
    touchdown = -1.0
    elapsed = 0.0
    for _ in range(n_sub):
        x_new = step(x, u, P, xs, hs, ex, ey, h)
        for v in x_new:
            if not math.isfinite(v) or abs(v) > 1e6:
                return x, np.zeros(6), touchdown, False
        if watch_leg >= 0 and touchdown < 0.0 and _toe_clearance(x_new, P, xs, hs, watch_leg) <= 0.0 \
                and _toe_clearance(x, P, xs, hs, watch_leg) > 0.0:
            lo, hi = 0.0, h
            for _it in range(50):
                mid = 0.5 * (lo + hi)
                if _toe_clearance(step(x, u, P, xs, hs, ex, ey, mid), P, xs, hs, watch_leg) > 0.0:
                    lo = mid
                else:
                    hi = mid
                if hi - lo < 1e-10:
                    break
            touchdown = elapsed + hi
        x = x_new
        elapsed += h
    _, out = dynamics(x, u, P, xs, hs, ex, ey, True)
    return x, out, touchdown, True


@nb.njit(cache=True)
def toe_position_of(x, P, leg):
    """Toe position of leg 0 (left) or 1 (right) in a detailed state."""
    n = L.N_DETAILED
    p, _, _ = toe(x[:n], x[n:2 * n], P, leg)
    return p


def from_design(q_hat: np.ndarray, dq_hat: np.ndarray, stance: str = "left") -> np.ndarray:
    """(3.27)-(3.28): the detailed state (left/right order) from relabelled detailed
    coordinates built from a design state (``models.design.to_detailed``); bristles at rest."""
    if stance not in ("left", "right"):
        raise ValueError(f"stance must be 'left' or 'right', not {stance!r}")
    q = np.asarray(q_hat, float)
    dq = np.asarray(dq_hat, float)
    if stance == "right":
        q, dq = L.swap_leg_coordinates(q), L.swap_leg_coordinates(dq)
    return np.concatenate([q, dq, np.zeros(2)])


def to_relabelled(x: np.ndarray, stance: str) -> tuple[np.ndarray, np.ndarray]:
    """(3.27): the detailed coordinates and rates with the stance leg first."""
    q = x[:L.N_DETAILED]
    dq = x[L.N_DETAILED:2 * L.N_DETAILED]
    if stance == "right":
        return L.swap_leg_coordinates(q), L.swap_leg_coordinates(dq)
    return q.copy(), dq.copy()


def to_design(q_hat: np.ndarray, dq_hat: np.ndarray) -> np.ndarray:
    """(3.28) the other way: the design state (3.1) read off relabelled detailed coordinates
    (the states (3.27) has and (3.1) lacks are dropped)."""
    idx = L.DESIGN_FROM_DETAILED
    return np.concatenate([np.asarray(q_hat)[idx], np.asarray(dq_hat)[idx]])
