"""Planar kinematics of MABEL, (2.1)-(2.4), compiled with numba.

Conventions (the thesis leaves some open; they are fixed here, once):

* World frame: x forward (the walking direction), y up. Angles are counter-clockwise positive
  (Fig. 2.5) and measured from the upward vertical; a link at absolute angle phi has its axis
  along ``u(phi) = (-sin phi, cos phi)`` and its frame x-axis along ``e(phi) = (cos phi, sin phi)``
  (the axis turned 90 deg clockwise). Table 4.5's centre of mass [r_x, r_y] is read in that frame.
* ``q_T`` is the torso's angle from the vertical; a forward lean is ``q_T < 0`` (App. H, (6.4)).
* Thigh and shin angles relative to the torso (2.1)-(2.2): ``q_Th = q_LA + q_LS``,
  ``q_Sh = q_LA - q_LS``. ``q_LA = pi`` is the leg straight down (App. D); the knee angle is
  ``2 q_LS`` (Sec. 2.3). The virtual leg (hip to toe) has length ``2 l cos q_LS`` for equal
  thigh and shin lengths l = 0.5 m and points along ``u(q_T + q_LA)``.
* theta (5.5), the phase angle of the virtual constraints, is defined in ``robustwalk.bezier``.
* C_Spring turns about the hip at ``2 q_LS`` relative to the torso: the thigh and shin
  differentials add and subtract their A-inputs, so the leg shape follows half the C_Spring
  angle, and (4.17)'s torque ``W sin(q_LS)/2`` at C_Spring is virtual work of the toe load for
  that ratio. Its rest orientation (q_LS = 0) is taken hanging straight down from the hip.
  C_Shin turns about the hip with the shin (it is the shin differential's output, which drives
  the shin).

Positions are computed as sums of rotating vectors ``r_x e(phi_k) + r_y u(phi_k)`` whose angles
phi_k are linear in q, so Jacobians and velocity-product terms have closed forms
(``d/dphi c = r_x u - r_y e``, ``d^2/dphi^2 c = -c``).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from robustwalk import layout as L
from robustwalk._linalg import matvec

# Absolute link angles, as rows of a constant matrix applied to the detailed coordinates.
(ANGLE_TORSO, ANGLE_THIGH_0, ANGLE_SHIN_0, ANGLE_CSP_0,
 ANGLE_THIGH_1, ANGLE_SHIN_1, ANGLE_CSP_1) = range(7)
N_ANGLES = 7


def _angle_matrix() -> tuple[np.ndarray, np.ndarray]:
    A = np.zeros((N_ANGLES, L.N_DETAILED))
    c = np.zeros(N_ANGLES)
    A[ANGLE_TORSO, L.TORSO] = 1.0
    for k, (th, sh, csp) in enumerate(((ANGLE_THIGH_0, ANGLE_SHIN_0, ANGLE_CSP_0),
                                       (ANGLE_THIGH_1, ANGLE_SHIN_1, ANGLE_CSP_1))):
        base = L.LEG_BLOCK * k
        A[th, [L.TORSO, base + L.LA, base + L.LS]] = (1.0, 1.0, 1.0)
        A[sh, [L.TORSO, base + L.LA, base + L.LS]] = (1.0, 1.0, -1.0)
        A[csp, [L.TORSO, base + L.LS]] = (1.0, 2.0)
        c[csp] = math.pi
    return A, c


ANGLE_MATRIX, ANGLE_OFFSET = _angle_matrix()


@nb.njit(cache=True)
def thigh_shin_from_leg(q_la, q_ls):
    """(2.1)-(2.2) inverted: thigh and shin angles relative to the torso."""
    return q_la + q_ls, q_la - q_ls


@nb.njit(cache=True)
def leg_from_thigh_shin(q_th, q_sh):
    """(2.1)-(2.2): leg angle and leg shape from thigh and shin angles."""
    return 0.5 * (q_th + q_sh), 0.5 * (q_th - q_sh)


@nb.njit(cache=True)
def leg_shape_from_motor(q_mls, q_bsp, gamma_ls_mls, gamma_ls_bsp):
    """(2.4), rigid cables: q_LS = q_mLS / gamma_LS->mLS + q_Bsp / gamma_LS->Bsp."""
    return q_mls / gamma_ls_mls + q_bsp / gamma_ls_bsp


@nb.njit(cache=True)
def virtual_leg_length(q_ls, l_thigh, l_shin):
    """Hip-to-toe distance; 2 l cos(q_LS) for equal link lengths."""
    return math.sqrt(l_thigh**2 + l_shin**2 + 2.0 * l_thigh * l_shin * math.cos(2.0 * q_ls))


@nb.njit(cache=True)
def link_angles(q):
    """Absolute angles of torso, thighs, shins and C_Spring links (see ANGLE_* indices)."""
    return matvec(ANGLE_MATRIX, q) + ANGLE_OFFSET


@nb.njit(cache=True)
def _add_segment(A, k, rx, ry, phi, omega, p, J, Jdqd):
    """Accumulate one rotating vector rx e(phi_k) + ry u(phi_k) into position, Jacobian and
    the velocity-product term J-dot q-dot (angles phi = A q + c)."""
    s, c = math.sin(phi[k]), math.cos(phi[k])
    px = rx * c - ry * s
    py = rx * s + ry * c
    p[0] += px
    p[1] += py
    # d/dphi of the vector is (-py, px); its second derivative is minus the vector.
    for j in range(J.shape[1]):
        a = A[k, j]
        if a != 0.0:
            J[0, j] += -py * a
            J[1, j] += px * a
    w2 = omega[k] * omega[k]
    Jdqd[0] -= px * w2
    Jdqd[1] -= py * w2


@nb.njit(cache=True)
def point_in(q, dq, P, A, c, ix, iy, leg, which, rx, ry):
    """Position, Jacobian (2 x n) and J-dot q-dot of a body point, in any coordinates q in
    which the link angles are ``A q + c`` and the hip is ``(q[ix], q[iy])``.

    which: 0 torso frame (leg ignored), 1 thigh frame, 2 shin frame (origin at the knee),
    3 C_Spring frame, 4 C_Shin frame (origin at the hip, turning with the shin).
    """
    return point_at(q, matvec(A, q) + c, matvec(A, dq), P, A, ix, iy, leg, which, rx, ry)


@nb.njit(cache=True)
def point_at(q, phi, omega, P, A, ix, iy, leg, which, rx, ry):
    """:func:`point_in` with the link angles ``phi`` and rates ``omega`` already computed."""
    p = np.zeros(2)
    J = np.zeros((2, q.shape[0]))
    Jdqd = np.zeros(2)
    point_into(q, phi, omega, P, A, ix, iy, leg, which, rx, ry, p, J, Jdqd)
    return p, J, Jdqd


@nb.njit(cache=True)
def point_into(q, phi, omega, P, A, ix, iy, leg, which, rx, ry, p, J, Jdqd):
    """:func:`point_at` writing into the buffers p (2), J (2 x n), Jdqd (2)."""
    p[:] = 0.0
    J[:, :] = 0.0
    Jdqd[:] = 0.0
    if ix >= 0:
        p[0] = q[ix]
        p[1] = q[iy]
        J[0, ix] = 1.0
        J[1, iy] = 1.0
    off = L.GLOBAL_SIZE + L.LEG_SIZE * leg
    k_th = ANGLE_THIGH_0 if leg == 0 else ANGLE_THIGH_1
    k_sh = ANGLE_SHIN_0 if leg == 0 else ANGLE_SHIN_1
    k_csp = ANGLE_CSP_0 if leg == 0 else ANGLE_CSP_1
    if which == 0:
        _add_segment(A, ANGLE_TORSO, rx, ry, phi, omega, p, J, Jdqd)
    elif which == 1:
        _add_segment(A, k_th, rx, ry, phi, omega, p, J, Jdqd)
    elif which == 2:
        _add_segment(A, k_th, 0.0, P[off + L.L_LEN_TH], phi, omega, p, J, Jdqd)
        _add_segment(A, k_sh, rx, ry, phi, omega, p, J, Jdqd)
    elif which == 3:
        _add_segment(A, k_csp, rx, ry, phi, omega, p, J, Jdqd)
    else:
        _add_segment(A, k_sh, rx, ry, phi, omega, p, J, Jdqd)


@nb.njit(cache=True)
def detailed_point(q, dq, P, leg, which, rx, ry):
    """:func:`point_in` for the detailed coordinates (3.14)."""
    return point_in(q, dq, P, ANGLE_MATRIX, ANGLE_OFFSET, L.HIP_X, L.HIP_Y, leg, which, rx, ry)


@nb.njit(cache=True)
def _toe_chain(q, P, leg):
    """The toe's chain hip -> knee -> toe: thigh and shin lengths and the sines and cosines
    of phi_th = q_T + q_LA + q_LS and phi_sh = q_T + q_LA - q_LS (see :func:`toe`)."""
    off = L.GLOBAL_SIZE + L.LEG_SIZE * leg
    base = L.LEG_BLOCK * leg
    a_th = q[L.TORSO] + q[base + L.LA] + q[base + L.LS]
    a_sh = q[L.TORSO] + q[base + L.LA] - q[base + L.LS]
    return (P[off + L.L_LEN_TH], P[off + L.L_LEN_SH], math.sin(a_th), math.cos(a_th),
            math.sin(a_sh), math.cos(a_sh))


@nb.njit(cache=True)
def toe(q, dq, P, leg):
    """Toe position, Jacobian and J-dot q-dot of leg 0 or 1 in the detailed coordinates.

    The same point as ``detailed_point(q, dq, P, leg, 2, 0, l_shin)``, written out because the
    contact
    model needs it for both toes at every evaluation: toe = hip + l_th u(phi_th) + l_sh u(phi_sh)
    with phi_th = q_T + q_LA + q_LS, phi_sh = q_T + q_LA - q_LS; du/dphi = (-cos, -sin) and
    d^2u/dphi^2 = -u."""
    base = L.LEG_BLOCK * leg
    l1, l2, s1, c1, s2, c2 = _toe_chain(q, P, leg)
    w1 = dq[L.TORSO] + dq[base + L.LA] + dq[base + L.LS]
    w2 = dq[L.TORSO] + dq[base + L.LA] - dq[base + L.LS]
    p = np.empty(2)
    p[0] = q[L.HIP_X] - l1 * s1 - l2 * s2
    p[1] = q[L.HIP_Y] + l1 * c1 + l2 * c2
    J = np.zeros((2, q.shape[0]))
    J[0, L.HIP_X] = 1.0
    J[1, L.HIP_Y] = 1.0
    d1x, d1y = -l1 * c1, -l1 * s1  # l1 du/dphi at phi_th
    d2x, d2y = -l2 * c2, -l2 * s2
    J[0, L.TORSO] = J[0, base + L.LA] = d1x + d2x
    J[1, L.TORSO] = J[1, base + L.LA] = d1y + d2y
    J[0, base + L.LS] = d1x - d2x
    J[1, base + L.LS] = d1y - d2y
    Jdqd = np.empty(2)
    Jdqd[0] = l1 * s1 * w1 * w1 + l2 * s2 * w2 * w2
    Jdqd[1] = -l1 * c1 * w1 * w1 - l2 * c2 * w2 * w2
    return p, J, Jdqd


@nb.njit(cache=True)
def knee(q, P, leg):
    """Knee position of leg 0 or 1."""
    off = L.GLOBAL_SIZE + L.LEG_SIZE * leg
    p, _, _ = detailed_point(q, np.zeros_like(q), P, leg, 1, 0.0, P[off + L.L_LEN_TH])
    return p


@nb.njit(cache=True)
def toe_xy(q, P, leg):
    """Toe position (x, y) of leg 0 or 1: :func:`toe`'s position, the same expressions, without
    its Jacobian (the contact and clearance tests need only the point, many times a step)."""
    l1, l2, s1, c1, s2, c2 = _toe_chain(q, P, leg)
    return q[L.HIP_X] - l1 * s1 - l2 * s2, q[L.HIP_Y] + l1 * c1 + l2 * c2


@nb.njit(cache=True)
def toe_motion(q, dq, P, leg):
    """A toe's position and velocity, and its Jacobian's non-zero entries: :func:`toe`
    with scalars. The Jacobian's row x has (jxa, jxs, jxa, 1) in the columns of the leg's
    q_LA, q_LS, q_T and the hip's x, row y (jya, jys, jya, 1) with the hip's y; the velocity
    is summed in column order, as the full product J dq sums it (the skipped terms are
    zeros). Returns (px, py, vx, vy, jxa, jya, jxs, jys)."""
    b = L.LEG_BLOCK * leg
    l1, l2, s1, c1, s2, c2 = _toe_chain(q, P, leg)
    px = q[L.HIP_X] - l1 * s1 - l2 * s2
    py = q[L.HIP_Y] + l1 * c1 + l2 * c2
    d1x, d1y = -l1 * c1, -l1 * s1
    d2x, d2y = -l2 * c2, -l2 * s2
    jxa, jya = d1x + d2x, d1y + d2y
    jxs, jys = d1x - d2x, d1y - d2y
    vx = jxa * dq[b + L.LA] + jxs * dq[b + L.LS] + jxa * dq[L.TORSO] + dq[L.HIP_X]
    vy = jya * dq[b + L.LA] + jys * dq[b + L.LS] + jya * dq[L.TORSO] + dq[L.HIP_Y]
    return px, py, vx, vy, jxa, jya, jxs, jys


@nb.njit(cache=True)
def knee_and_toe(q, P, leg):
    """Knee and toe positions (kx, ky, tx, ty) of a leg, the points :func:`detailed_point`
    gives for the thigh's end and the shin's end, in its very arithmetic (angles summed as
    ``A q + c`` sums them, segments added as ``_add_segment`` adds them) without its
    Jacobians: the shin contact needs the two points at every evaluation, the Jacobian only
    at a corner it touches."""
    off = L.GLOBAL_SIZE + L.LEG_SIZE * leg
    b = L.LEG_BLOCK * leg
    l1, l2 = P[off + L.L_LEN_TH], P[off + L.L_LEN_SH]
    phi_th = ((q[b + L.LA] + q[b + L.LS]) + q[L.TORSO]) + 0.0
    phi_sh = ((q[b + L.LA] - q[b + L.LS]) + q[L.TORSO]) + 0.0
    s1, c1 = math.sin(phi_th), math.cos(phi_th)
    s2, c2 = math.sin(phi_sh), math.cos(phi_sh)
    kx = q[L.HIP_X] + (0.0 * c1 - l1 * s1)
    ky = q[L.HIP_Y] + (0.0 * s1 + l1 * c1)
    return kx, ky, kx + (0.0 * c2 - l2 * s2), ky + (0.0 * s2 + l2 * c2)


@nb.njit(cache=True)
def toe_position(q, P, leg):
    """Toe position of leg 0 or 1 as an array (:func:`toe_xy`)."""
    px, py = toe_xy(q, P, leg)
    p = np.empty(2)
    p[0] = px
    p[1] = py
    return p


@nb.njit(cache=True)
def body_coms(q, P):
    """Centres of mass of the nine bodies, rows: torso, then per leg thigh, shin, C_Spring,
    C_Shin; and their masses."""
    coms = np.zeros((9, 2))
    masses = np.zeros(9)
    zero = np.zeros_like(q)
    p, _, _ = detailed_point(q, zero, P, 0, 0, P[L.G_TORSO_RX], P[L.G_TORSO_RY])
    coms[0] = p
    masses[0] = P[L.G_TORSO_M]
    for leg in range(2):
        off = L.GLOBAL_SIZE + L.LEG_SIZE * leg
        for i, (which, moff) in enumerate(((1, L.L_TH), (2, L.L_SH), (3, L.L_CSP), (4, L.L_CSH))):
            p, _, _ = detailed_point(q, zero, P, leg, which, P[off + moff + 1], P[off + moff + 2])
            coms[1 + 4 * leg + i] = p
            masses[1 + 4 * leg + i] = P[off + moff]
    return coms, masses


@nb.njit(cache=True)
def center_of_mass(q, P):
    """Centre of mass of the robot (without the boom)."""
    coms, masses = body_coms(q, P)
    total = masses.sum()
    return np.array([(coms[:, 0] * masses).sum() / total, (coms[:, 1] * masses).sum() / total])


# --------------------------------------------------------------------------------------------
# What the encoders alone say of the toes (the controllers' view)
# --------------------------------------------------------------------------------------------

def _relative_points(q: np.ndarray, params, stance: str):
    """Per leg (0 stance, 1 swing, of a relabelled reading (3.27)), the knee's x and the
    toe's (x, y) relative to the hip (m), from the encoder angles and the thigh and shin
    lengths of ``params`` (default the measured robot's) for the physical ``stance`` leg."""
    from robustwalk.params import MabelParams

    p = params if params is not None else MabelParams()
    other = "right" if stance == "left" else "left"
    q = np.asarray(q, float)
    out = []
    for leg, side in ((0, stance), (1, other)):
        lg = p.leg(side)
        b = L.LEG_BLOCK * leg
        a_th = q[L.TORSO] + q[b + L.LA] + q[b + L.LS]
        a_sh = q[L.TORSO] + q[b + L.LA] - q[b + L.LS]
        # relative to the hip (as toe): -l sin(phi), l cos(phi) per link
        knee_x = -lg.thigh.length * np.sin(a_th)
        out.append((knee_x, knee_x - lg.shin.length * np.sin(a_sh),
                    lg.thigh.length * np.cos(a_th) + lg.shin.length * np.cos(a_sh)))
    return out


def toe_offsets(q: np.ndarray, params=None, stance: str = "left") -> tuple[float, float]:
    """The swing toe's position relative to the stance toe, (dx, dy) in m (x forward, y up),
    from a relabelled reading (3.27) by forward kinematics of the encoders alone
    (:func:`toe`'s chain, written for one reading; the hip cancels). ``params`` a
    :class:`~robustwalk.params.MabelParams`
    (default the measured robot's) and ``stance`` the physical stance leg, for the thigh and
    shin lengths. The finite-state machine reads the advance of the swing toe ((6.16)) from
    dx; :func:`height_change_estimate` is -dy at the first reading of a step."""
    (_, sx, sy), (_, wx, wy) = _relative_points(q, params, stance)
    return float(wx - sx), float(wy - sy)


def swing_shin_front(q: np.ndarray, params=None, stance: str = "left") -> float:
    """How far ahead of the stance toe the swing shin reaches (m, forward > 0): the larger x
    of its two ends, the knee and the toe, relative to the stance toe, from a relabelled
    reading by the encoders alone, as :func:`toe_offsets`. Negative: the whole swing shin is
    behind the stance toe, so anything it touches is too (``controllers.fsm_logic``, choice
    (j))."""
    (_, sx, _), (kx, wx, _) = _relative_points(q, params, stance)
    return float(max(kx, wx) - sx)


def height_change_estimate(q: np.ndarray, params=None, stance: str = "left") -> float:
    """The ground-height change of the landing that began a step, estimated from the encoders
    alone (Sec. 5.2.1 / 7.2: the height change at impact from the leg lengths and joint
    angles): at the first reading of the new step, relabelled (3.27), the new stance toe's
    height minus the new swing toe's (:func:`toe_offsets`): the tread just landed on relative
    to the one left (m, > 0 a step up).

    Measured against the terrain (flat, +/-5 cm steps): on the detailed model within 0.5 mm
    (the toes' penetration of the compliant ground); on the design model 3.4-4.1 mm too high
    on every step, its impact setting the old stance leg's spring at rest, which draws that toe
    about 4 mm into its tread (docs/outer_loop.md, "Walking with it"). The finite-state machine and
    the blind step-down
    read it (``controllers.fsm``, ``controllers.step_down``).
    """
    return -toe_offsets(q, params, stance)[1]
