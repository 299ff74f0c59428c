"""The simplified design model (3.1)-(3.13): 6 DOF, stance toe pinned, rigid cables, swing
spring at rest.

It is the detailed Lagrangian (``models.rigid_body``) constrained by
* rigid cables (2.3)-(2.4): ``q_mLA = gamma_LA q_LA``, ``q_LS = q_mLS/gamma_LS + q_Bsp/gamma_Bsp``;
* the swing spring held at rest, ``q_Bsp_sw = 0`` (Sec. 3.1.1);
* the stance toe pinned at an anchor point (no slip, no rebound).

The rigid-cable constraints are linear, so the "extended" coordinates
``q_e = (q_s, p_hip_h, p_hip_v)`` (8 DOF, the floating robot of the method of [52]) map to the
detailed ones by a constant matrix ``T`` (13 x 8) and the link angles stay linear in q_e. The
stance phase eliminates the hip through the pinned toe; the impact (3.11) is solved in q_e.

State ``x = (q_s, dq_s)`` (12) in the order of (3.1); the stance-toe anchor (its position on the
ground) is carried alongside. Inputs ``u = [tau_mLS_st, tau_mLA_st, tau_mLS_sw, tau_mLA_sw]``.
Leg block 0 of P is the stance leg, block 1 the swing leg (``layout.swap_legs`` on impact).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from robustwalk import layout as L
from robustwalk._linalg import congruence, matTvec, matvec, spd_solve
from robustwalk.kinematics import ANGLE_MATRIX, ANGLE_OFFSET, point_in
from robustwalk.models.forces import (add_motor_and_friction, spring_torque_soft, stop_active,
                                      stop_damping_decay)
from robustwalk.models.rigid_body import DETAILED_ROTORS, mass_matrix_and_bias_in
from robustwalk.terrain import height_at, penetration

N_EXT = 8  # extended coordinates: q_s plus the hip
E_HIP_X, E_HIP_Y = 6, 7


def embedding(P: np.ndarray) -> np.ndarray:
    """T (13 x 8): detailed coordinates (3.27) from the extended design coordinates, (3.28)."""
    g_la, g_ls, g_bsp = P[L.G_GAMMA_LA_MLA], P[L.G_GAMMA_LS_MLS], P[L.G_GAMMA_LS_BSP]
    T = np.zeros((L.N_DETAILED, N_EXT))
    st, sw = 0, L.LEG_BLOCK
    T[st + L.LA, L.S_LA_ST] = 1.0
    T[st + L.MLA, L.S_LA_ST] = g_la
    T[st + L.LS, L.S_MLS_ST] = 1.0 / g_ls
    T[st + L.LS, L.S_BSP_ST] = 1.0 / g_bsp
    T[st + L.MLS, L.S_MLS_ST] = 1.0
    T[st + L.BSP, L.S_BSP_ST] = 1.0
    T[sw + L.LA, L.S_LA_SW] = 1.0
    T[sw + L.MLA, L.S_LA_SW] = g_la
    T[sw + L.LS, L.S_MLS_SW] = 1.0 / g_ls
    T[sw + L.MLS, L.S_MLS_SW] = 1.0
    # q_Bsp_sw = 0: row sw + BSP stays zero.
    T[L.TORSO, L.S_T] = 1.0
    T[L.HIP_X, E_HIP_X] = 1.0
    T[L.HIP_Y, E_HIP_Y] = 1.0
    return T


class DesignChart:
    """The constant matrices of the extended coordinates for one parameter vector."""

    def __init__(self, P: np.ndarray):
        self.P = np.ascontiguousarray(P, dtype=float)
        self.T = embedding(self.P)
        self.A = np.ascontiguousarray(ANGLE_MATRIX @ self.T)
        self.c = ANGLE_OFFSET.copy()
        self.R = np.ascontiguousarray(DETAILED_ROTORS @ self.T)

    def swapped(self) -> "DesignChart":
        """The chart after relabelling (leg blocks of P exchanged)."""
        return DesignChart(L.swap_legs(self.P))


@nb.njit(cache=True)
def extended_state(qs, dqs, P, A, c, anchor):
    """Hip position and velocity from the pinned stance toe: q_e, dq_e, and the toe's
    J (2 x 8) and J-dot q-dot in q_e (the hip columns of J are the identity)."""
    qe = np.zeros(N_EXT)
    dqe = np.zeros(N_EXT)
    qe[:6] = qs
    dqe[:6] = dqs
    p_rel, J, Jdqd = point_in(qe, dqe, P, A, c, E_HIP_X, E_HIP_Y, 0, 2, 0.0,
                              P[L.GLOBAL_SIZE + L.L_LEN_SH])
    qe[E_HIP_X] = anchor[0] - p_rel[0]
    qe[E_HIP_Y] = anchor[1] - p_rel[1]
    for i in range(2):
        v = 0.0
        for j in range(6):
            v += J[i, j] * dqs[j]
        dqe[E_HIP_X + i] = -v
    return qe, dqe, J, Jdqd


@nb.njit(cache=True)
def _generalized_forces(qe, dqe, u, P, T, soft):
    """Gamma in q_e: T' (motor torques, joint friction, stance spring (3.19))."""
    qd = matvec(T, qe)
    dqd = matvec(T, dqe)
    gam = np.zeros(L.N_DETAILED)
    add_motor_and_friction(dqd, u, P, gam)
    if soft:
        gam[L.BSP] += spring_torque_soft(qd[L.BSP], dqd[L.BSP], P, 0)
    else:
        tau = spring_torque_soft(qd[L.BSP], dqd[L.BSP], P, 0)
        if stop_active(qd[L.BSP]):
            tau -= P[L.G_K_VD1] * dqd[L.BSP]
            if dqd[L.BSP] < 0.0:
                tau += P[L.G_K_VD2] * math.sqrt(-dqd[L.BSP])
        gam[L.BSP] += tau
    return matTvec(T, gam)


@nb.njit(cache=True)
def _stance_system(qs, dqs, P, T, A, c, R, anchor):
    """Reduced mass matrix M_s, the projection J_phi and the extended-coordinate terms."""
    qe, dqe, Jt, Jdqd = extended_state(qs, dqs, P, A, c, anchor)
    Me, he = mass_matrix_and_bias_in(qe, dqe, P, A, c, R, E_HIP_X, E_HIP_Y)
    Jphi = np.zeros((N_EXT, 6))
    for i in range(6):
        Jphi[i, i] = 1.0
    for i in range(2):
        for j in range(6):
            Jphi[E_HIP_X + i, j] = -Jt[i, j]
    a0 = np.zeros(N_EXT)
    a0[E_HIP_X] = -Jdqd[0]
    a0[E_HIP_Y] = -Jdqd[1]
    Ms = congruence(Jphi, Me)
    return qe, dqe, Me, he, Jphi, a0, Ms


@nb.njit(cache=True)
def stance_dynamics(x, u, P, T, A, c, R, anchor, soft):
    """(3.7)-(3.9): dx/dt and the ground reaction force on the stance toe (F_t, F_n).

    ``soft`` leaves out the hard stop's dampers (applied exactly by :func:`stance_step`)."""
    qs = x[:6]
    dqs = x[6:]
    qe, dqe, Me, he, Jphi, a0, Ms = _stance_system(qs, dqs, P, T, A, c, R, anchor)
    gam = _generalized_forces(qe, dqe, u, P, T, soft)
    rhs = matTvec(Jphi, gam - he - matvec(Me, a0))
    ddqs = spd_solve(Ms, rhs)
    ddqe = matvec(Jphi, ddqs) + a0
    resid = matvec(Me, ddqe) + he - gam
    dx = np.empty(12)
    dx[:6] = dqs
    dx[6:] = ddqs
    F = np.array([resid[E_HIP_X], resid[E_HIP_Y]])
    return dx, F


@nb.njit(cache=True)
def _apply_stop_damper(x, P, T, A, c, R, anchor, dt):
    """Exact half-step of the hard stop's dampers on q_Bsp_st (see models.forces)."""
    if not stop_active(x[L.S_BSP_ST]):
        return x
    qe, dqe, Me, he, Jphi, a0, Ms = _stance_system(x[:6], x[6:], P, T, A, c, R, anchor)
    e = np.zeros(6)
    e[L.S_BSP_ST] = 1.0
    w = spd_solve(Ms, e)
    mu = 1.0 / w[L.S_BSP_ST]
    a_old = x[6 + L.S_BSP_ST]
    a_new = stop_damping_decay(a_old, mu, dt, P)
    y = x.copy()
    y[6:] += w * (mu * (a_new - a_old))
    return y


@nb.njit(cache=True)
def stance_step_with_force(x, u, P, T, A, c, R, anchor, h):
    """One Strang step: exact stop damper h/2, RK4 of the rest over h, exact damper h/2.
    Also returns the stance-toe force at the start of the step (from the first RK stage)."""
    x = _apply_stop_damper(x, P, T, A, c, R, anchor, 0.5 * h)
    k1, F = stance_dynamics(x, u, P, T, A, c, R, anchor, True)
    k2, _ = stance_dynamics(x + 0.5 * h * k1, u, P, T, A, c, R, anchor, True)
    k3, _ = stance_dynamics(x + 0.5 * h * k2, u, P, T, A, c, R, anchor, True)
    k4, _ = stance_dynamics(x + h * k3, u, P, T, A, c, R, anchor, True)
    x = x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return _apply_stop_damper(x, P, T, A, c, R, anchor, 0.5 * h), F


@nb.njit(cache=True)
def stance_step(x, u, P, T, A, c, R, anchor, h):
    """One Strang step of the stance dynamics (see :func:`stance_step_with_force`)."""
    x_new, _ = stance_step_with_force(x, u, P, T, A, c, R, anchor, h)
    return x_new


@nb.njit(cache=True)
def swing_toe(x, P, A, c, anchor):
    """Swing-toe position and velocity (world frame)."""
    qe, dqe, _, _ = extended_state(x[:6], x[6:], P, A, c, anchor)
    p, J, _ = point_in(qe, dqe, P, A, c, E_HIP_X, E_HIP_Y, 1, 2, 0.0,
                       P[L.GLOBAL_SIZE + L.LEG_SIZE + L.L_LEN_SH])
    return p, matvec(J, dqe)


@nb.njit(cache=True)
def impact(x, P, T, A, c, R, anchor):
    """Rigid impact of the swing toe (3.11) by the extended-coordinates method: solve
    ``M_e (dq+ - dq-) = J_sw' dF``, ``J_sw dq+ = 0``. Returns the post-impact extended
    velocity (before relabelling), the impulse dF (on the new stance toe) and the old stance
    toe's post-impact velocity (it must lift off: no rebound of the new toe, no drag of the old).
    """
    qe, dqe, _, _ = extended_state(x[:6], x[6:], P, A, c, anchor)
    Me, _ = mass_matrix_and_bias_in(qe, np.zeros(N_EXT), P, A, c, R, E_HIP_X, E_HIP_Y)
    _, Jsw, _ = point_in(qe, dqe, P, A, c, E_HIP_X, E_HIP_Y, 1, 2, 0.0,
                         P[L.GLOBAL_SIZE + L.LEG_SIZE + L.L_LEN_SH])
    K = np.zeros((N_EXT + 2, N_EXT + 2))
    K[:N_EXT, :N_EXT] = Me
    K[:N_EXT, N_EXT:] = -Jsw.T
    K[N_EXT:, :N_EXT] = Jsw
    rhs = np.zeros(N_EXT + 2)
    rhs[:N_EXT] = Me @ dqe
    sol = np.linalg.solve(K, rhs)
    dqe_plus = sol[:N_EXT]
    impulse = sol[N_EXT:]
    _, Jst, _ = point_in(qe, dqe, P, A, c, E_HIP_X, E_HIP_Y, 0, 2, 0.0,
                         P[L.GLOBAL_SIZE + L.L_LEN_SH])
    return qe, dqe_plus, impulse, Jst @ dqe_plus


@nb.njit(cache=True)
def relabel(qe, dqe_plus):
    """Swap stance and swing (3.11): the old swing leg becomes the stance leg with its spring
    at rest (it was held there), the old stance leg's spring is set to rest (Sec. 3.1.2) with
    its motor angle kept, so its leg shape straightens by q_Bsp/gamma_Bsp."""
    y = np.empty(12)
    y[L.S_LA_ST] = qe[L.S_LA_SW]
    y[L.S_MLS_ST] = qe[L.S_MLS_SW]
    y[L.S_BSP_ST] = 0.0
    y[L.S_LA_SW] = qe[L.S_LA_ST]
    y[L.S_MLS_SW] = qe[L.S_MLS_ST]
    y[L.S_T] = qe[L.S_T]
    y[6 + L.S_LA_ST] = dqe_plus[L.S_LA_SW]
    y[6 + L.S_MLS_ST] = dqe_plus[L.S_MLS_SW]
    y[6 + L.S_BSP_ST] = 0.0
    y[6 + L.S_LA_SW] = dqe_plus[L.S_LA_ST]
    y[6 + L.S_MLS_SW] = dqe_plus[L.S_MLS_ST]
    y[6 + L.S_T] = dqe_plus[L.S_T]
    return y


def impact_map(x: np.ndarray, chart: DesignChart, anchor: np.ndarray):
    """Delta of (3.11): post-impact, relabelled state, the new anchor (old swing toe), the new
    chart (legs swapped) and a dict of impact diagnostics (impulse, old stance toe velocity)."""
    qe, dqe_plus, impulse, old_toe_vel = impact(x, chart.P, chart.T, chart.A, chart.c,
                                                chart.R, np.asarray(anchor, float))
    toe_pos, _ = swing_toe(x, chart.P, chart.A, chart.c, np.asarray(anchor, float))
    x_plus = relabel(qe, dqe_plus)
    info = {"impulse": impulse, "old_stance_toe_velocity": old_toe_vel,
            "extended_pre": qe, "extended_velocity_post": dqe_plus}
    return x_plus, toe_pos, chart.swapped(), info


def to_detailed(x: np.ndarray, chart: DesignChart, anchor: np.ndarray):
    """(3.28): the relabelled detailed coordinates (3.27) and rates from a design state."""
    return relabelled_reading(np.asarray(x, float), chart.P, chart.T, chart.A, chart.c,
                              np.asarray(anchor, float))


# --- events on the switching surface S^H (3.12) -------------------------------------------------
EVENT_NONE, EVENT_IMPACT, EVENT_RISER, EVENT_SCUFF, EVENT_NUMERICAL = 0, 1, 2, 3, 4


@nb.njit(cache=True)
def _swing_guard(x, P, A, c, anchor, xs, hs, kind, riser_x, riser_nx):
    """Signed distance of the swing toe to the surface it would cross: its height above the
    top under it (kind 1), or its gap to the riser face at riser_x whose outward normal has
    x-component riser_nx (kind 2); positive before the crossing."""
    p, _ = swing_toe(x, P, A, c, anchor)
    if kind == 2:
        return riser_nx * (p[0] - riser_x)
    return p[1] - height_at(xs, hs, p[0])


@nb.njit(cache=True)
def advance(x, u, P, T, A, c, R, anchor, h, n_sub, xs, hs):
    """Integrate up to n_sub Strang steps of h with u held, stopping at the first crossing of
    the switching surface (3.12) by the swing toe, located to 1e-12 s by bisection on the
    step length. Returns (x, elapsed time, event code, stance-toe force at the start)."""
    elapsed = 0.0
    F0 = np.zeros(2)
    for i_sub in range(n_sub):
        x_new, F = stance_step_with_force(x, u, P, T, A, c, R, anchor, h)
        if i_sub == 0:
            F0 = F
        for v in x_new:
            if not math.isfinite(v) or abs(v) > 1e6:
                return x, elapsed, EVENT_NUMERICAL, F0
        p, v_sw = swing_toe(x_new, P, A, c, anchor)
        depth, nx, ny = penetration(xs, hs, p[0], p[1])
        if depth > 0.0:
            kind = 2 if abs(nx) > abs(ny) else 1
            riser_x = p[0] + nx * depth
            lo, hi = 0.0, h
            x_hit = x_new
            for _it in range(60):
                mid = 0.5 * (lo + hi)
                x_mid = stance_step(x, u, P, T, A, c, R, anchor, mid)
                g = _swing_guard(x_mid, P, A, c, anchor, xs, hs, kind, riser_x, nx)
                if g > 0.0:  # not yet through the surface
                    lo = mid
                else:
                    hi = mid
                    x_hit = x_mid
                if hi - lo < 1e-12:
                    break
            if kind == 2:
                code = EVENT_RISER
            elif p[0] <= anchor[0]:
                code = EVENT_SCUFF
            else:
                code = EVENT_IMPACT
            return x_hit, elapsed + hi, code, F0
        x = x_new
        elapsed += h
    return x, elapsed, EVENT_NONE, F0


@nb.njit(cache=True)
def relabelled_reading(x, P, T, A, c, anchor):
    """The sensors' view (3.27)-(3.28) of a design state: relabelled detailed coordinates."""
    qe, dqe, _, _ = extended_state(x[:6], x[6:], P, A, c, anchor)
    return matvec(T, qe), matvec(T, dqe)


@nb.njit(cache=True)
def affine_dynamics(x, P, T, A, c, R, anchor):
    """The stance dynamics (3.8)-(3.9) in the control-affine form ``M_s ddq = f0 + B_s u``:
    returns (M_s (6x6), f0 (6), B_s (6x4)). The full (3.19) spring is in f0. This is the
    model a computed-torque (input-output linearising) controller inverts (Sec. 5.1.1)."""
    qs = x[:6]
    dqs = x[6:]
    qe, dqe, Me, he, Jphi, a0, Ms = _stance_system(qs, dqs, P, T, A, c, R, anchor)
    gam0 = _generalized_forces(qe, dqe, np.zeros(4), P, T, False)
    f0 = matTvec(Jphi, gam0 - he - matvec(Me, a0))
    Bs = np.zeros((6, 4))
    for j in range(4):
        e = np.zeros(4)
        e[j] = 1.0
        gd = np.zeros(L.N_DETAILED)
        # torque columns: motor coordinates only (friction is in f0)
        base = L.LEG_BLOCK * (j // 2)
        gd[base + (L.MLS if j % 2 == 0 else L.MLA)] = 1.0
        Bs[:, j] = matTvec(Jphi, matTvec(T, gd))
    return Ms, f0, Bs
