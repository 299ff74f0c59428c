"""The design model's impact map Delta of (3.11), with the landing leg's spring held at rest
through the impact ("locked", as (3.11) has it) or free (ours).

(3.11) holds the swing spring at rest through the impact, as the design model holds it
through the swing ("locked"): the impulse on the shin then reaches the leg-shape motor
through a rigid cable, and after a 20 cm drop it spins that motor to 140-170 rad/s within
the impact, which the stance phase pays back as a pulling (negative) F_n for some ms. The
thesis does not say which it assumes. "free": the landing leg's spring pulley is a free
coordinate of the impact (its spring exerts no impulse, a finite torque), so the shin's
impulse goes mostly into the light pulley and deflects the spring at a finite rate, as on
the robot; if the impulse would drive the pulley into its hard stop (q_Bsp < 0) the stop
holds it and the impact is the locked one. The gait and the outer loop use "locked" (their
impacts land on level ground, where the two differ little); the reflex designs choose.
"""

from __future__ import annotations

import numpy as np

from robustwalk import layout as L
from robustwalk.kinematics import ANGLE_MATRIX, point_in
from robustwalk.models.design import (E_HIP_X, E_HIP_Y, N_EXT, DesignChart, extended_state,
                                      impact, relabel, swing_toe)
LANDING_SPRINGS = ("locked", "free")


def _embedding_spring_free(P: np.ndarray, T: np.ndarray) -> np.ndarray:
    """T (13 x 9): :func:`embedding` with a ninth column, the swing leg's q_Bsp."""
    col = np.zeros(L.N_DETAILED)
    col[L.LEG_BLOCK + L.LS] = 1.0 / P[L.G_GAMMA_LS_BSP]
    col[L.LEG_BLOCK + L.BSP] = 1.0
    return np.column_stack([T, col])


def impact_spring_free(x: np.ndarray, chart: DesignChart, anchor: np.ndarray):
    """(3.11) in q_e extended by the swing leg's q_Bsp (at rest, q_Bsp = 0, before the
    impact): ``M_9 (dq+ - dq-) = J_sw' dF``, ``J_sw dq+ = 0``, with ``M_9 = T_9' D T_9`` the
    detailed mass matrix (3.14) constrained by the rigid cables only. Returns (q_e, dq_e+,
    the landing spring's rate dq_Bsp+ (>= 0), impulse, old stance toe velocity); dq_Bsp+ < 0
    (into the stop) falls back to the locked impact (:func:`impact`) with rate 0."""
    from robustwalk.models._generated import detailed_mass_matrix_and_bias

    anchor = np.asarray(anchor, float)
    P = chart.P
    qe, dqe, _, _ = extended_state(x[:6], x[6:], P, chart.A, chart.c, anchor)
    T9 = _embedding_spring_free(P, chart.T)
    A9 = np.ascontiguousarray(ANGLE_MATRIX @ T9)
    q9, dq9 = np.r_[qe, 0.0], np.r_[dqe, 0.0]
    M13, _ = detailed_mass_matrix_and_bias(T9 @ q9, np.zeros(L.N_DETAILED), P)
    M9 = T9.T @ M13 @ T9
    _, Jsw, _ = point_in(q9, dq9, P, A9, chart.c, E_HIP_X, E_HIP_Y, 1, 2, 0.0,
                         P[L.GLOBAL_SIZE + L.LEG_SIZE + L.L_LEN_SH])
    n = N_EXT + 1
    K = np.zeros((n + 2, n + 2))
    K[:n, :n], K[:n, n:], K[n:, :n] = M9, -Jsw.T, Jsw
    sol = np.linalg.solve(K, np.r_[M9 @ dq9, 0.0, 0.0])
    dq9_plus, impulse = sol[:n], sol[n:]
    if dq9_plus[N_EXT] < 0.0:  # into the hard stop: the stop holds the spring
        qe, dqe_plus, impulse, old_toe_vel = impact(x, P, chart.T, chart.A, chart.c, chart.R,
                                                    anchor)
        return qe, dqe_plus, 0.0, impulse, old_toe_vel
    _, Jst, _ = point_in(q9, dq9, P, A9, chart.c, E_HIP_X, E_HIP_Y, 0, 2, 0.0,
                         P[L.GLOBAL_SIZE + L.L_LEN_SH])
    return qe, dq9_plus[:N_EXT], float(dq9_plus[N_EXT]), impulse, Jst @ dq9_plus


def impact_map(x: np.ndarray, chart: DesignChart, anchor: np.ndarray,
               landing_spring: str = "locked"):
    """Delta of (3.11): post-impact, relabelled state, the new anchor (old swing toe), the new
    chart (legs swapped) and a dict of impact diagnostics (impulse, old stance toe velocity,
    the new stance spring's rate). ``landing_spring`` (:data:`LANDING_SPRINGS`): the landing
    leg's spring held at rest through the impact (3.11) or free (:func:`impact_spring_free`)."""
    anchor = np.asarray(anchor, float)
    if landing_spring == "locked":
        qe, dqe_plus, impulse, old_toe_vel = impact(x, chart.P, chart.T, chart.A, chart.c,
                                                    chart.R, anchor)
        spring_rate = 0.0
    elif landing_spring == "free":
        qe, dqe_plus, spring_rate, impulse, old_toe_vel = impact_spring_free(x, chart, anchor)
    else:
        raise ValueError(f"unknown landing_spring {landing_spring!r}: expected one of "
                         f"{', '.join(LANDING_SPRINGS)}")
    toe_pos, _ = swing_toe(x, chart.P, chart.A, chart.c, anchor)
    x_plus = relabel(qe, dqe_plus)
    x_plus[6 + L.S_BSP_ST] = spring_rate
    info = {"impulse": impulse, "old_stance_toe_velocity": old_toe_vel,
            "extended_pre": qe, "extended_velocity_post": dqe_plus,
            "landing_spring_rate": spring_rate}
    return x_plus, toe_pos, chart.swapped(), info
