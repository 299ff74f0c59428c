"""The Lagrangian of MABEL in the 13 detailed coordinates (3.14), (3.15): D(q), C(q,dq)dq, G(q).

Both models come from this one Lagrangian: the detailed model uses it as is; the design model
is the same mechanism with rigid cables (2.3)-(2.4), a locked swing spring and a pinned stance
toe (Sec. 3.1.1), obtained by constraining these coordinates (``models.design``).

Kinetic energy (3.3), summed over
* the links of Table 4.5: torso, and per leg thigh, shin, C_Spring and C_Shin (geometry in
  ``robustwalk.kinematics``), each ``m |v_com|^2 / 2 + I_com omega^2 / 2``;
* the transmission. Derivation and assumptions:
  - every pulley and rotor turns about an axis fixed in the torso, so its absolute angular
    velocity is its rate relative to the torso plus ``dq_T``;
  - each motor's path (rotor, step-down pulley and the differential pulleys it drives, with
    their cables) is one lumped inertia at the motor, identified in Table 4.3 (five-pulley
    experiment, divided by alpha_torque per (4.5)); it turns at ``dq_m + dq_T``. Treating the
    whole path as turning at the motor's rate in the torso-coupling term is exact for the rotor
    and errs for the slower pulleys only in a cross term ``J_k r_k dq_m dq_T`` with ``r_k << 1``;
  - the spring pulley B_Spring (Table 4.2, J_Bsp) turns at ``dq_Bsp + dq_T``; it is the only
    inertia of q_Bsp itself once the cables stretch;
  - the idlers D (Table 4.2) are inside the lumped paths (the five-pulley column); their
    coupling of the two motors of one leg is neglected; the pulley masses are in the torso's
    CAD mass, so they add no translational energy;
* the boom, in the planar approximation of Sec. 3.1.1: its yaw and pitch rates are
  ``v_x / R`` and ``v_y / R`` at radius R = 2.25 m, so it adds ``I_boom / R^2`` of translational
  inertia at the hip, and by a moment balance about the tower it loads the hip with the weight
  of ``m_boom r_com / R``.

Potential energy (3.4): link weights and the boom's share; the unilateral spring is an input
(Sec. 3.1.1), so it is not in V.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from robustwalk import layout as L
from robustwalk._linalg import matvec
from robustwalk.kinematics import (ANGLE_CSP_0, ANGLE_CSP_1, ANGLE_SHIN_0, ANGLE_SHIN_1,
                                   ANGLE_THIGH_0, ANGLE_THIGH_1,
                                   ANGLE_TORSO, body_coms, point_into)
from robustwalk.models._generated import detailed_mass_matrix_and_bias


def detailed_rotor_matrix(n: int = L.N_DETAILED) -> np.ndarray:
    """Rows: absolute rates of the six rotors/pulleys (mLA, mLS, Bsp of each leg) in the
    detailed coordinates: ``dq_m + dq_T``."""
    R = np.zeros((6, n))
    for leg in range(2):
        base = L.LEG_BLOCK * leg
        for i, idx in enumerate((L.MLA, L.MLS, L.BSP)):
            R[3 * leg + i, base + idx] = 1.0
            R[3 * leg + i, L.TORSO] = 1.0
    return R


DETAILED_ROTORS = detailed_rotor_matrix()


@nb.njit(cache=True)
def _add_body(M, h, m, I_com, A, k_angle, J, Jdqd, g, nz):
    """Add one body's m J'J + I_com a'a to the upper triangle of M and its velocity-product
    and gravity terms to h. Only the few columns a body moves (hip, torso, its own leg) are
    nonzero, so the products run over those (``nz`` is scratch space)."""
    n = M.shape[0]
    cnt = 0
    for i in range(n):
        if J[0, i] != 0.0 or J[1, i] != 0.0 or A[k_angle, i] != 0.0:
            nz[cnt] = i
            cnt += 1
    for a in range(cnt):
        i = nz[a]
        Ji0, Ji1, ai = J[0, i], J[1, i], A[k_angle, i]
        h[i] += m * (Ji0 * Jdqd[0] + Ji1 * Jdqd[1]) + m * g * Ji1
        for b in range(a, cnt):  # upper triangle (nz is increasing); mirrored at the end
            j = nz[b]
            M[i, j] += m * (Ji0 * J[0, j] + Ji1 * J[1, j]) + I_com * ai * A[k_angle, j]


@nb.njit(cache=True)
def mass_matrix_and_bias_in(q, dq, P, A, c, R, ix, iy):
    """D(q) and C(q,dq)dq + G(q) in any coordinates where the link angles are ``A q + c``,
    the hip is ``(q[ix], q[iy])`` and the rotors' absolute rates are ``R dq`` (rows in the
    order mLA, mLS, Bsp of leg 0, then of leg 1)."""
    n = q.shape[0]
    M = np.zeros((n, n))
    h = np.zeros(n)
    g = P[L.G_GRAVITY]
    phi = matvec(A, q) + c
    omega = matvec(A, dq)
    pb = np.zeros(2)
    Jb = np.zeros((2, n))
    Jdb = np.zeros(2)
    nz = np.zeros(n, np.int64)
    point_into(q, phi, omega, P, A, ix, iy, 0, 0, P[L.G_TORSO_RX], P[L.G_TORSO_RY], pb, Jb, Jdb)
    _add_body(M, h, P[L.G_TORSO_M], P[L.G_TORSO_I], A, ANGLE_TORSO, Jb, Jdb, g, nz)
    for leg in range(2):
        off = L.GLOBAL_SIZE + L.LEG_SIZE * leg
        k_th = ANGLE_THIGH_0 if leg == 0 else ANGLE_THIGH_1
        k_sh = ANGLE_SHIN_0 if leg == 0 else ANGLE_SHIN_1
        k_csp = ANGLE_CSP_0 if leg == 0 else ANGLE_CSP_1
        point_into(q, phi, omega, P, A, ix, iy, leg, 1, P[off + L.L_TH + 1], P[off + L.L_TH + 2],
                   pb, Jb, Jdb)
        _add_body(M, h, P[off + L.L_TH], P[off + L.L_TH + 3], A, k_th, Jb, Jdb, g, nz)
        point_into(q, phi, omega, P, A, ix, iy, leg, 2, P[off + L.L_SH + 1], P[off + L.L_SH + 2],
                   pb, Jb, Jdb)
        _add_body(M, h, P[off + L.L_SH], P[off + L.L_SH + 3], A, k_sh, Jb, Jdb, g, nz)
        point_into(q, phi, omega, P, A, ix, iy, leg, 3, P[off + L.L_CSP + 1], P[off + L.L_CSP + 2],
                   pb, Jb, Jdb)
        _add_body(M, h, P[off + L.L_CSP], P[off + L.L_CSP + 3], A, k_csp, Jb, Jdb, g, nz)
        point_into(q, phi, omega, P, A, ix, iy, leg, 4, P[off + L.L_CSH + 1], P[off + L.L_CSH + 2],
                   pb, Jb, Jdb)
        _add_body(M, h, P[off + L.L_CSH], P[off + L.L_CSH + 3], A, k_sh, Jb, Jdb, g, nz)
        for i, idx in enumerate((L.L_J_MLA, L.L_J_MLS, L.L_J_BSP)):
            J_rot = P[off + idx]
            row = 3 * leg + i
            for a in range(n):
                ra = R[row, a]
                if ra != 0.0:
                    for b in range(a, n):
                        M[a, b] += J_rot * ra * R[row, b]
    if ix >= 0:
        M[ix, ix] += P[L.G_BOOM_MASS]
        M[iy, iy] += P[L.G_BOOM_MASS]
        h[iy] += P[L.G_BOOM_WEIGHT] * g
    for i in range(n):
        for j in range(i):
            M[i, j] = M[j, i]
    return M, h


@nb.njit(cache=True)
def mass_matrix_and_bias(q, dq, P):
    """D(q) and C(q,dq)dq + G(q) of (3.15), in the detailed coordinates (13).

    The closed form generated by ``scripts/generate_dynamics.py`` from the same mechanism
    (about 10x faster); :func:`mass_matrix_and_bias_in` with the detailed ANGLE_MATRIX,
    DETAILED_ROTORS and hip indices is the reference it is tested against."""
    return detailed_mass_matrix_and_bias(q, dq, P)


@nb.njit(cache=True)
def potential_energy(q, P):
    """V(q) of (3.4) in detailed coordinates: link weights plus the boom's share at the hip."""
    coms, masses = body_coms(q, P)
    g = P[L.G_GRAVITY]
    return g * ((coms[:, 1] * masses).sum() + P[L.G_BOOM_WEIGHT] * q[L.HIP_Y])


@nb.njit(cache=True)
def kinetic_energy(q, dq, P):
    """K = dq' D(q) dq / 2 in detailed coordinates."""
    M, _ = mass_matrix_and_bias(q, np.zeros_like(dq), P)
    return 0.5 * dq @ (M @ dq)
