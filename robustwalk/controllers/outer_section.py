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
from robustwalk.params import MabelParams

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


def toe_offsets(q: np.ndarray, params=None, stance: str = "left") -> tuple[float, float]:
    """The swing toe's position relative to the stance toe, (dx, dy) in m (x forward, y up),
    from a relabelled reading (3.27) by forward kinematics of the encoders alone
    (``kinematics.toe``; the hip cancels). ``params`` a :class:`~robustwalk.params.MabelParams`
    (default the measured robot's) and ``stance`` the physical stance leg, for the thigh and
    shin lengths. The finite-state machine reads the advance of the swing toe ((6.16)) from
    dx; :func:`height_change_estimate` is -dy at the first reading of a step."""
    p = params if params is not None else MabelParams()
    other = "right" if stance == "left" else "left"
    q = np.asarray(q, float)
    xs, ys = [], []
    for leg, side in ((0, stance), (1, other)):
        lg = p.leg(side)
        b = L.LEG_BLOCK * leg
        a_th = q[L.TORSO] + q[b + L.LA] + q[b + L.LS]
        a_sh = q[L.TORSO] + q[b + L.LA] - q[b + L.LS]
        # toe relative to the hip (kinematics.toe): -l sin(phi), l cos(phi) per link
        xs.append(-lg.thigh.length * np.sin(a_th) - lg.shin.length * np.sin(a_sh))
        ys.append(lg.thigh.length * np.cos(a_th) + lg.shin.length * np.cos(a_sh))
    return float(xs[1] - xs[0]), float(ys[1] - ys[0])


def height_change_estimate(q: np.ndarray, params=None, stance: str = "left") -> float:
    """The ground-height change of the landing that began a step, estimated from the encoders
    alone (Sec. 5.2.1 / 7.2: the height change at impact from the leg lengths and joint
    angles): at the first reading of the new step, relabelled (3.27), the new stance toe's
    height minus the new swing toe's (:func:`toe_offsets`): the tread just landed on relative
    to the one left (m, > 0 a step up).

    Measured against the terrain (flat, +/-5 cm steps): on the detailed model within 0.5 mm
    (the toes' penetration of the compliant ground); on the design model 3.4-4.1 mm too high
    on every step, its impact setting the old stance leg's spring at rest, which draws that toe
    about 4 mm into its tread (docs/outer_loop.md, "Walking with it").
    """
    return -toe_offsets(q, params, stance)[1]
