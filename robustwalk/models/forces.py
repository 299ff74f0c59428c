"""Generalized forces shared by both models: the unilateral spring with hard stop (3.19), cable
stretch (3.20)-(3.22), joint friction (Table 4.6) and motor torques, all by virtual work (3.6).

The hard stop's dampers (:func:`stop_torque`) are stiff: K_vd1 = 1000 N m s/rad on the
1.9e-3 kg m^2 (detailed model, pulley alone) or few 1e-2 kg m^2 (design model) that q_Bsp
carries is a time constant of 2-40 us, far below the integration step. The models integrate
them by the splitting of docs/model.md ("The hard stop"), whose stiff half is
:func:`stop_relax`. Reading of (3.19): by default the stop only pushes
(``HardStop.stop_pushes_only``), the choice and its evidence are in docs/model.md.

Spring preload: (3.19) has none; Fig. 4.13's fit ``tau = K_B q + tau_0`` does. With
``MabelParams.use_spring_preload`` the preload is added to the deflected branch (q_Bsp > 0),
where the spring cable is taut; on the stop the stop takes it. Default off, as in (3.19).
Sign: tau_Bsp is the torque the spring applies to pulley B_Spring; a deflection q_Bsp > 0
is resisted (the spring compresses under load, Fig. 4.12).
"""

from __future__ import annotations

import math

import numba as nb

from robustwalk import layout as L


@nb.njit(cache=True)
def spring_torque_soft(q_bsp, dq_bsp, P, leg):
    """(3.19) without the hard stop's dampers K_vd1, K_vd2 (applied by the splitting)."""
    off = L.GLOBAL_SIZE + L.LEG_SIZE * leg
    k_b = P[off + L.L_K_B]
    if q_bsp > 0.0:
        tau = -k_b * q_bsp - P[L.G_KD_B] * dq_bsp
        if P[L.G_USE_PRELOAD] != 0.0:
            tau -= P[off + L.L_PRELOAD]
        return tau
    return -k_b * q_bsp - P[L.G_K_D1] * q_bsp**3


@nb.njit(cache=True)
def stop_torque(q_bsp, dq_bsp, P):
    """The hard stop's dampers of (3.19): ``-K_vd1 a - K_vd2 sqrt|a| sgn(a)`` (K_vd2 only
    while a = dq_Bsp < 0) on the stop, q_Bsp <= 0. With ``G_STOP_PUSHES_ONLY`` they act only
    while the pulley moves into the stop (a < 0): a stop pushes, it cannot pull."""
    if q_bsp > 0.0:
        return 0.0
    if dq_bsp >= 0.0:
        if P[L.G_STOP_PUSHES_ONLY] != 0.0:
            return 0.0
        return -P[L.G_K_VD1] * dq_bsp
    return -P[L.G_K_VD1] * dq_bsp + P[L.G_K_VD2] * math.sqrt(-dq_bsp)


@nb.njit(cache=True)
def stop_has_dampers(P):
    """The stop's dampers are present (zero K_vd1 and K_vd2 leave a non-stiff model)."""
    return P[L.G_K_VD1] != 0.0 or P[L.G_K_VD2] != 0.0


@nb.njit(cache=True)
def stop_engaged(q_bsp, dq_bsp, forcing, P):
    """The stop's dampers can act on the pulley during the coming step: it is on the stop and
    either the stop pulls (3.19 as printed) or the pulley moves, or is pushed, into it."""
    if q_bsp > 0.0 or not stop_has_dampers(P):
        return False
    if P[L.G_STOP_PUSHES_ONLY] == 0.0:
        return True
    return dq_bsp < 0.0 or forcing < 0.0


STOP_RELAX_SUBSTEPS = 4  # implicit Euler sub-steps per half step (see stop_relax)


@nb.njit(cache=True)
def stop_relax(a0, forcing, mu, on_stop, dt, P):
    """The stiff half of the balanced splitting: the pulley rate a = dq_Bsp over dt under
    ``mu da/dt = forcing + stop_torque(q_Bsp, a)`` with q_Bsp (on the stop or not) and
    ``forcing`` (the rest of the generalized force on the pulley, frozen at the start of the
    step) held.

    Implicit Euler in ``STOP_RELAX_SUBSTEPS`` sub-steps: each is solved exactly (the damper is
    monotone in a; on a < 0 the equation is a quadratic in b = sqrt(-a)), so the scheme is
    L-stable and its fixed point is the exact creep rate of the stop (forcing/K_vd1 without
    K_vd2); a transient decays by (1 + x/n)^-n in place of e^-x, x = K_vd1 dt/mu (>= 12 at the
    models' steps, so both are below 4e-3)."""
    k1 = P[L.G_K_VD1]
    k2 = P[L.G_K_VD2]
    pulls = P[L.G_STOP_PUSHES_ONLY] == 0.0
    h = dt / STOP_RELAX_SUBSTEPS
    beta = mu / h
    a = a0
    for _ in range(STOP_RELAX_SUBSTEPS):
        r = forcing + beta * a
        if not on_stop:
            a = r / beta
        elif r >= 0.0:
            a = r / (beta + k1) if pulls else r / beta
        else:
            # beta a = r + K_vd1 b^2 + K_vd2 b with a = -b^2, b > 0
            c2 = beta + k1
            b = (-k2 + math.sqrt(k2 * k2 - 4.0 * c2 * r)) / (2.0 * c2)
            a = -b * b
    return a


@nb.njit(cache=True)
def stop_entry_time(q0, v0, q1, v1, h):
    """Time in (0, h] at which a pulley reaches the stop (q_Bsp = 0), from the cubic Hermite
    interpolant of its angle and rate at the ends of the step (bisection)."""
    lo, hi = 0.0, h
    for _ in range(40):
        t = 0.5 * (lo + hi)
        s = t / h
        h00 = 2 * s**3 - 3 * s**2 + 1
        h10 = s**3 - 2 * s**2 + s
        h01 = -2 * s**3 + 3 * s**2
        h11 = s**3 - s**2
        q = h00 * q0 + h10 * h * v0 + h01 * q1 + h11 * h * v1
        if q > 0.0:
            lo = t
        else:
            hi = t
    return hi


@nb.njit(cache=True)
def cable_stretch(q, dq, P, leg):
    """(3.20) constraint values c and rates for one leg, detailed coordinates:
    c1 = q_mLA - gamma_LA q_LA, c2 = q_mLS - gamma_LS q_LS + (gamma_LS/gamma_Bsp) q_Bsp."""
    base = L.LEG_BLOCK * leg
    g_la = P[L.G_GAMMA_LA_MLA]
    g_ls = P[L.G_GAMMA_LS_MLS]
    r = g_ls / P[L.G_GAMMA_LS_BSP]
    c1 = q[base + L.MLA] - g_la * q[base + L.LA]
    c2 = q[base + L.MLS] - g_ls * q[base + L.LS] + r * q[base + L.BSP]
    dc1 = dq[base + L.MLA] - g_la * dq[base + L.LA]
    dc2 = dq[base + L.MLS] - g_ls * dq[base + L.LS] + r * dq[base + L.BSP]
    return c1, c2, dc1, dc2


@nb.njit(cache=True)
def add_cable_forces(q, dq, P, leg, gamma_out):
    """Add ``-B_cable tau_cable`` (3.21)-(3.22) of one leg to the generalized forces.

    tau_cable = K_C c + Kd_C dc is the cable tension expressed at the motor; it resists the
    stretch, so it enters with a minus sign (the potential K_C c^2 / 2 and its damper)."""
    off = L.GLOBAL_SIZE + L.LEG_SIZE * leg
    base = L.LEG_BLOCK * leg
    c1, c2, dc1, dc2 = cable_stretch(q, dq, P, leg)
    t1 = P[off + L.L_KC_MLA] * c1 + P[off + L.L_KDC_MLA] * dc1
    t2 = P[off + L.L_KC_MLS] * c2 + P[off + L.L_KDC_MLS] * dc2
    g_la = P[L.G_GAMMA_LA_MLA]
    g_ls = P[L.G_GAMMA_LS_MLS]
    r = g_ls / P[L.G_GAMMA_LS_BSP]
    gamma_out[base + L.MLA] -= t1
    gamma_out[base + L.LA] += g_la * t1
    gamma_out[base + L.MLS] -= t2
    gamma_out[base + L.LS] += g_ls * t2
    gamma_out[base + L.BSP] -= r * t2


@nb.njit(cache=True)
def add_motor_and_friction(dq, u, P, gamma_out):
    """Motor torques u = [tau_mLS_0, tau_mLA_0, tau_mLS_1, tau_mLA_1] (index set (2.5)) and
    viscous joint friction (Table 4.6) on the motor coordinates, which are relative to the
    torso, so the stator's reaction on the torso is included by virtual work."""
    for leg in range(2):
        off = L.GLOBAL_SIZE + L.LEG_SIZE * leg
        base = L.LEG_BLOCK * leg
        gamma_out[base + L.MLS] += u[2 * leg] - P[off + L.L_MU_MLS] * dq[base + L.MLS]
        gamma_out[base + L.MLA] += u[2 * leg + 1] - P[off + L.L_MU_MLA] * dq[base + L.MLA]
    return gamma_out
