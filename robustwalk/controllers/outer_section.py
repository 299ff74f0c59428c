"""The outer loop's Poincare section and its reading (App. H.2.3, (H.10)-(H.11)).

The event-based controller and the regression (``poincare/``) must read the same numbers, so
both take them from here. x+(k) is built from what the robot's encoders see (Sec. 2.3): the
relabelled link angles q_LA_st, q_LA_sw, the leg-shape motors q_mLS_st, q_mLS_sw, the stance
leg shape q_LS_st (the knee encoder) and the torso q_T (the boom), and their rates: the design
model's six coordinates (3.1) with its spring pulley q_Bsp_st, which no encoder reads, replaced
by q_LS_st, from which the robot infers it. Cable stretch (q_mLA against q_LA) and the ground's
deflection are seen by no sensor and are left out, so the same state can be read on the robot.
The section is the first 1 ms sample at or after ``delay`` s into the step (docs/outer_loop.md
says why it is not the relabelling itself).
"""

from __future__ import annotations

import numpy as np

from robustwalk import layout as L

#: the coordinates of x+ in a relabelled reading (3.27): positions; the rates are the same
#: indices of dq
SECTION_INDICES = np.array([L.LA, L.MLS, L.LS, L.LEG_BLOCK + L.LA, L.LEG_BLOCK + L.MLS, L.TORSO])
SECTION_NAMES = ("q_LA_st", "q_mLS_st", "q_LS_st", "q_LA_sw", "q_mLS_sw", "q_T")
#: size of x+ (positions and rates)
N_SECTION = 2 * len(SECTION_INDICES)
#: size of xi(k) (H.11): x+, v (2), d (1)
N_STATE = N_SECTION + 3


def section_state(q: np.ndarray, dq: np.ndarray) -> np.ndarray:
    """x+ of a relabelled reading (q, dq): the encoder-visible coordinates and rates."""
    return np.concatenate([np.asarray(q)[SECTION_INDICES], np.asarray(dq)[SECTION_INDICES]])


def eta_of(q: np.ndarray, dq: np.ndarray) -> float:
    """(H.10): dtheta + dq_T / 2 with theta = pi - q_LA_st - q_T (5.5)."""
    return float(-dq[L.LA] - 0.5 * dq[L.TORSO])
