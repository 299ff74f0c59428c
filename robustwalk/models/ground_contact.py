"""Contact of the detailed model with the ground (Fig. 3.2, (3.23)-(3.26)).

Against a terrain of flat segments and vertical risers:
* each toe is a point; its penetration depth z and the outward normal n of the surface it
  entered come from ``terrain.penetration`` (tops and riser faces);
* normal force: ``F_n = z^n (k + lambda_a dz + lambda_b sgn(dz) sqrt|dz|)``, clipped at 0
  (no adhesion), with dz = d z/dt > 0 going deeper. (3.23) prints the damping terms with a
  minus sign: its z-dot is the toe's velocity along the outward normal, i.e. -dz here;
* LuGre friction (3.24)-(3.26): tangent t = (n_y, -n_x), slip velocity v = v_toe . t,
  ``dd/dt = v - |v| (sigma_0/alpha_0) d``, ``mu = sigma_0 d + sigma_1 dd/dt + alpha_2 v`` and
  the friction force ``-mu F_n t`` opposes slip. The bristle state rests at 0 out of contact;
* the front of each shin (the segment from knee to toe) is pushed back by any rise's top
  corner it has crossed (``Terrain.edge_points``: a drop's corner can meet only a shin's back),
  with the same normal law (no friction); that contact closes the shin switch
  (Fig. 2.8a). Only a corner ahead of the toe can be on the front face: a shin reaches a corner
  behind its toe (the toe descending just past a drop's edge) with its back, so such a corner
  is not a front crossing. The back face is not modelled (a walking shin moves forward, away
  from the corners behind it). The toe switch closes when the toe's normal force is positive.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from robustwalk import layout as L
from robustwalk._linalg import matvec
from robustwalk.kinematics import detailed_point, knee_and_toe, toe, toe_motion
from robustwalk.terrain import penetration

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
def _contact_force(px, py, vx, vy, d, P, xs, hs):
    """(3.23)-(3.26) at a toe at (px, py) moving at (vx, vy) with bristle deflection d: the
    force on it (world frame), the bristle rate and the normal force; all zero out of
    contact."""
    depth, nx, ny = penetration(xs, hs, px, py)
    if depth <= 0.0:
        return 0.0, 0.0, 0.0, 0.0
    rate = -(vx * nx + vy * ny)
    fn = ground_force(depth, rate, P)
    tx, ty = ny, -nx
    vt = vx * tx + vy * ty
    sigma0, sigma1, alpha0, alpha2 = P[L.G_SIGMA0], P[L.G_SIGMA1], P[L.G_ALPHA0], P[L.G_ALPHA2]
    dd = vt - abs(vt) * (sigma0 / alpha0) * d
    mu = sigma0 * d + sigma1 * dd + alpha2 * vt
    return fn * nx - mu * fn * tx, fn * ny - mu * fn * ty, dd, fn


@nb.njit(cache=True)
def toe_contact(q, dq, d, P, xs, hs, leg):
    """Force on a toe (world frame), the bristle rate and the normal force (3.23)-(3.26),
    and the toe's Jacobian."""
    p, J, _ = toe(q, dq, P, leg)
    v = matvec(J, dq)
    fx, fy, dd, fn = _contact_force(p[0], p[1], v[0], v[1], d, P, xs, hs)
    f = np.empty(2)
    f[0] = fx
    f[1] = fy
    return f, dd, fn, J


@nb.njit(cache=True)
def _add_toe_contact(q, dq, d, P, xs, hs, leg, gam):
    """:func:`toe_contact` with its generalized force J' f added to ``gam`` in place through
    the Jacobian's non-zero entries (``kinematics.toe_motion``), in column order: every sum is the
    one the full product forms. Returns (f_x, f_y, bristle rate)."""
    b = L.LEG_BLOCK * leg
    px, py, vx, vy, jxa, jya, jxs, jys = toe_motion(q, dq, P, leg)
    fx, fy, dd, fn = _contact_force(px, py, vx, vy, d, P, xs, hs)
    if fn != 0.0 or fx != 0.0 or fy != 0.0:
        gam[b + L.LA] += jxa * fx + jya * fy
        gam[b + L.LS] += jxs * fx + jys * fy
        gam[L.TORSO] += jxa * fx + jya * fy
        gam[L.HIP_X] += fx
        gam[L.HIP_Y] += fy
    return fx, fy, dd


@nb.njit(cache=True)
def shin_contact(q, dq, P, ex, ey, leg):
    """Generalized force of riser corners pressing on the front of a shin, and its size."""
    off = L.GLOBAL_SIZE + L.LEG_SIZE * leg
    l_sh = P[off + L.L_LEN_SH]
    knee_x, knee_y, toe_x, toe_y = knee_and_toe(q, P, leg)
    ux = (toe_x - knee_x) / l_sh
    uy = (toe_y - knee_y) / l_sh
    # forward normal of the shin: the axis turned 90 deg counter-clockwise (pointing +x when
    # the shin hangs down)
    fx, fy = -uy, ux
    if fx < 0.0:
        fx, fy = -fx, -fy
    gen = np.zeros(L.N_DETAILED)
    total = 0.0
    for i in range(ex.shape[0]):
        if ex[i] < toe_x:
            continue  # behind the toe: the back face's side, not a crossing of the front
        rx = ex[i] - knee_x
        ry = ey[i] - knee_y
        along = rx * ux + ry * uy
        if along <= 0.0 or along >= l_sh:
            continue
        # the corner is behind the shin's front face by ``depth``
        depth = -(rx * fx + ry * fy)
        if depth <= 0.0 or depth > SHIN_CONTACT_MAX_DEPTH:
            continue
        pc, Jc, _ = detailed_point(q, dq, P, leg, 2, 0.0, along)
        vc = matvec(Jc, dq)
        rate = vc[0] * fx + vc[1] * fy  # the shin moving forward drives the corner deeper
        fn = ground_force(depth, rate, P)
        if fn <= 0.0:
            continue
        total += fn
        for j in range(L.N_DETAILED):
            gen[j] += Jc[0, j] * (-fn * fx) + Jc[1, j] * (-fn * fy)
    return gen, total
