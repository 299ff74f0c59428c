"""Generalized forces shared by both models: the unilateral spring with hard stop (3.19), cable
stretch (3.20)-(3.22), joint friction (Table 4.6) and motor torques, all by virtual work (3.6).

The hard stop's damper is split off (:func:`stop_damping_decay`): K_vd1 = 1000 N m s/rad on
the few 1e-2 kg m^2 (design model) or 1.9e-3 kg m^2 (detailed model, pulley alone) that q_Bsp
carries is a time constant of 2-40 us, far below the 1 ms control period. Alone, that damper
``mu da/dt = -K_vd1 a - K_vd2 sqrt|a| sgn(a)`` (a = dq_Bsp, mu the effective inertia of q_Bsp)
has a closed-form solution, so the integrators apply it exactly in a Strang splitting and
integrate everything else explicitly.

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
def spring_torque(q_bsp, dq_bsp, P, leg):
    """The full (3.19): linear spring-damper when deflected, stiff damper on the stop."""
    tau = spring_torque_soft(q_bsp, dq_bsp, P, leg)
    if q_bsp <= 0.0:
        tau -= P[L.G_K_VD1] * dq_bsp
        if dq_bsp < 0.0:
            tau += P[L.G_K_VD2] * math.sqrt(-dq_bsp)
    return tau


@nb.njit(cache=True)
def stop_active(q_bsp):
    """The hard-stop branch of (3.19) applies."""
    return q_bsp <= 0.0


@nb.njit(cache=True)
def stop_damping_decay(a0, mu, dt, P):
    """Exact solution over dt of ``mu da/dt = -K_vd1 a - K_vd2 sqrt|a| sgn(a)`` (K_vd2 only
    while a < 0, (3.19)), with mu > 0 the effective inertia of q_Bsp.

    For a >= 0 it is an exponential decay. For a = -b^2 < 0 the equation becomes linear in b:
    ``db/dt = -(K_vd1 b + K_vd2) / (2 mu)``, so b reaches 0 in finite time and stays there.
    """
    k1 = P[L.G_K_VD1]
    k2 = P[L.G_K_VD2]
    if a0 >= 0.0:
        return a0 * math.exp(-k1 * dt / mu)
    b0 = math.sqrt(-a0)
    if k1 > 0.0:
        b = (b0 + k2 / k1) * math.exp(-k1 * dt / (2.0 * mu)) - k2 / k1
    else:
        b = b0 - k2 * dt / (2.0 * mu)
    if b <= 0.0:
        return 0.0
    return -b * b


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
