"""Flat parameter vectors for the compiled dynamics, and the coordinate layout of both models.

The compiled (numba) functions take one float64 vector ``P``: a global block followed by two leg
blocks. The leg blocks are in the order of the coordinates they serve: (left, right) for the
detailed model in its own coordinates (3.14), (stance, swing) for the relabelled coordinates
(3.27) and for the design model (3.1). Relabelling swaps the two blocks, so the asymmetric
robot keeps each leg's own motor, spring and cable values whichever leg is in stance.

Detailed coordinates, per (3.14)/(3.27), leg block k = 0, 1 at offset 5k:
``[q_LA, q_mLA, q_LS, q_mLS, q_Bsp]``, then ``q_T`` (index 10) and the hip ``p_h, p_v`` (11, 12).
Actuator order follows the index set (2.5): ``[tau_mLS, tau_mLA]`` of leg 0, then of leg 1.
"""

from __future__ import annotations

import numpy as np

from robustwalk.params import Leg, MabelParams

# --- detailed-model coordinate indices (3.14) -------------------------------------------------
LA, MLA, LS, MLS, BSP = 0, 1, 2, 3, 4  # offsets inside a leg block
LEG_BLOCK = 5
TORSO = 10
HIP_X, HIP_Y = 11, 12
N_DETAILED = 13
DETAILED_NAMES = ("q_LA_{0}", "q_mLA_{0}", "q_LS_{0}", "q_mLS_{0}", "q_Bsp_{0}",
                  "q_LA_{1}", "q_mLA_{1}", "q_LS_{1}", "q_mLS_{1}", "q_Bsp_{1}",
                  "q_T", "p_hip_h", "p_hip_v")

# --- design-model coordinates (3.1) ------------------------------------------------------------
S_LA_ST, S_MLS_ST, S_BSP_ST, S_LA_SW, S_MLS_SW, S_T = range(6)
N_DESIGN = 6
DESIGN_NAMES = ("q_LA_st", "q_mLS_st", "q_Bsp_st", "q_LA_sw", "q_mLS_sw", "q_T")
#: the relabelled detailed index (3.27) of each design coordinate (3.1): the design state is
#: read off a relabelled reading as ``q_hat[DESIGN_FROM_DETAILED]`` (and the same for rates)
DESIGN_FROM_DETAILED = np.array([LA, MLS, BSP, LEG_BLOCK + LA, LEG_BLOCK + MLS, TORSO])

# --- global block of P ---------------------------------------------------------------------------
G_GRAVITY = 0
G_TORSO_M, G_TORSO_RX, G_TORSO_RY, G_TORSO_I = 1, 2, 3, 4
G_BOOM_MASS, G_BOOM_WEIGHT = 5, 6
G_KD_B, G_K_VD1, G_K_D1, G_K_VD2 = 7, 8, 9, 10
G_GAMMA_LS_MLS, G_GAMMA_LA_MLA, G_GAMMA_LS_BSP = 11, 12, 13
G_LAMBDA_A, G_LAMBDA_B, G_N, G_K_GROUND = 14, 15, 16, 17
G_SIGMA0, G_SIGMA1, G_ALPHA0, G_ALPHA2 = 18, 19, 20, 21
G_USE_PRELOAD = 22
G_STOP_PUSHES_ONLY = 23
#: the detailed model's integrator (``INTEGRATOR_*``), set per walk from ``SimOptions``
G_INTEGRATOR = 24
INTEGRATOR_RK4, INTEGRATOR_ETDRK4 = 0.0, 1.0
GLOBAL_SIZE = 32

# --- leg block of P ------------------------------------------------------------------------------
L_LEN_TH, L_LEN_SH = 0, 1
L_TH = 2  # m, rx, ry, I_com of the thigh at 2..5
L_SH = 6  # shin at 6..9
L_CSP = 10  # C_Spring link at 10..13
L_CSH = 14  # C_Shin link at 14..17
L_J_MLA, L_J_MLS, L_J_BSP = 18, 19, 20
L_K_B, L_PRELOAD = 21, 22
L_KC_MLA, L_KDC_MLA, L_KC_MLS, L_KDC_MLS = 23, 24, 25, 26
L_MU_MLA, L_MU_MLS = 27, 28
LEG_SIZE = 32
P_SIZE = GLOBAL_SIZE + 2 * LEG_SIZE


def leg_offset(k: int) -> int:
    """Offset of leg block k (0 or 1) in P."""
    return GLOBAL_SIZE + LEG_SIZE * k


def _leg_block(leg: Leg) -> np.ndarray:
    b = np.zeros(LEG_SIZE)
    b[L_LEN_TH] = leg.thigh.length
    b[L_LEN_SH] = leg.shin.length
    for off, link in ((L_TH, leg.thigh), (L_SH, leg.shin), (L_CSP, leg.spring_link),
                      (L_CSH, leg.shin_pulley_link)):
        b[off:off + 4] = (link.mass, link.com_x, link.com_y, link.inertia_about_com)
    b[L_J_MLA] = leg.motor_leg_angle.lumped_inertia
    b[L_J_MLS] = leg.motor_leg_shape.lumped_inertia
    b[L_J_BSP] = leg.pulley_bsp_inertia
    b[L_K_B] = leg.spring_stiffness
    b[L_PRELOAD] = leg.spring_preload
    b[L_KC_MLA] = leg.cable_stiffness_leg_angle
    b[L_KDC_MLA] = leg.cable_damping_leg_angle
    b[L_KC_MLS] = leg.cable_stiffness_leg_shape
    b[L_KDC_MLS] = leg.cable_damping_leg_shape
    b[L_MU_MLA] = leg.motor_leg_angle.viscous_friction
    b[L_MU_MLS] = leg.motor_leg_shape.viscous_friction
    return b


def pack(params: MabelParams, first: str = "left") -> np.ndarray:
    """The vector P with leg block 0 = ``first`` ('left' or 'right') and block 1 the other leg."""
    second = "right" if first == "left" else "left"
    if first not in ("left", "right"):
        raise ValueError(f"first must be 'left' or 'right', not {first!r}")
    P = np.zeros(P_SIZE)
    P[G_GRAVITY] = params.gravity
    t = params.torso
    P[G_TORSO_M:G_TORSO_I + 1] = (t.mass, t.com_x, t.com_y, t.inertia_about_com)
    P[G_BOOM_MASS] = params.boom.equivalent_hip_mass
    P[G_BOOM_WEIGHT] = params.boom.equivalent_hip_weight_mass
    hs = params.hard_stop
    P[G_KD_B], P[G_K_VD1], P[G_K_D1], P[G_K_VD2] = (hs.spring_damping, hs.stop_damping,
                                                    hs.stop_cubic_stiffness, hs.stop_sqrt_damping)
    tr = params.transmission
    P[G_GAMMA_LS_MLS], P[G_GAMMA_LA_MLA] = tr.ls_to_mls, tr.la_to_mla
    P[G_GAMMA_LS_BSP] = tr.ls_to_bsp
    g = params.ground
    P[G_LAMBDA_A:G_ALPHA2 + 1] = (g.damping_linear, g.damping_sqrt, g.exponent, g.stiffness,
                                  g.bristle_stiffness, g.bristle_damping, g.static_coefficient,
                                  g.viscous_coefficient)
    P[G_USE_PRELOAD] = 1.0 if params.use_spring_preload else 0.0
    P[G_STOP_PUSHES_ONLY] = 1.0 if hs.stop_pushes_only else 0.0
    P[leg_offset(0):leg_offset(0) + LEG_SIZE] = _leg_block(params.leg(first))
    P[leg_offset(1):leg_offset(1) + LEG_SIZE] = _leg_block(params.leg(second))
    return P


def swap_legs(P: np.ndarray) -> np.ndarray:
    """P with the two leg blocks exchanged (relabelling, (3.17))."""
    Q = P.copy()
    a, b = leg_offset(0), leg_offset(1)
    Q[a:a + LEG_SIZE], Q[b:b + LEG_SIZE] = P[b:b + LEG_SIZE], P[a:a + LEG_SIZE]
    return Q


def swap_leg_coordinates(x: np.ndarray) -> np.ndarray:
    """Relabel a detailed-model vector (positions, or positions+velocities stacked as 2x13):
    exchange the two leg blocks, keep torso and hip (the relabelling matrix of (3.17))."""
    y = np.array(x, dtype=float, copy=True)
    n = N_DETAILED
    for base in range(0, y.shape[0] - y.shape[0] % n, n):
        a = y[base:base + LEG_BLOCK].copy()
        y[base:base + LEG_BLOCK] = y[base + LEG_BLOCK:base + 2 * LEG_BLOCK]
        y[base + LEG_BLOCK:base + 2 * LEG_BLOCK] = a
    return y


def from_design(q_hat: np.ndarray, dq_hat: np.ndarray, stance: str = "left") -> np.ndarray:
    """(3.27)-(3.28): the detailed state (left/right order) from relabelled detailed
    coordinates built from a design state (``models.design.to_detailed``); bristles at rest."""
    if stance not in ("left", "right"):
        raise ValueError(f"stance must be 'left' or 'right', not {stance!r}")
    q = np.asarray(q_hat, float)
    dq = np.asarray(dq_hat, float)
    if stance == "right":
        q, dq = swap_leg_coordinates(q), swap_leg_coordinates(dq)
    return np.concatenate([q, dq, np.zeros(2)])


def to_relabelled(x: np.ndarray, stance: str) -> tuple[np.ndarray, np.ndarray]:
    """(3.27): the detailed coordinates and rates with the stance leg first."""
    q = x[:N_DETAILED]
    dq = x[N_DETAILED:2 * N_DETAILED]
    if stance == "right":
        return swap_leg_coordinates(q), swap_leg_coordinates(dq)
    return q.copy(), dq.copy()


def to_design(q_hat: np.ndarray, dq_hat: np.ndarray) -> np.ndarray:
    """(3.28) the other way: the design state (3.1) read off relabelled detailed coordinates
    (the states (3.27) has and (3.1) lacks are dropped)."""
    idx = DESIGN_FROM_DETAILED
    return np.concatenate([np.asarray(q_hat)[idx], np.asarray(dq_hat)[idx]])
