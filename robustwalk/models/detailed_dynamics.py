"""The detailed model's right-hand side (3.15)-(3.16): M ddq = gam - h with the cables, the
unilateral spring and its stop, the motors, and the contacts of ``models.ground_contact``;
the pulley rates on their stops held by Gauss's principle. The integrators of
``models.detailed`` and ``models.exponential_step`` step it."""

from __future__ import annotations

import numba as nb
import numpy as np

from robustwalk import layout as L
from robustwalk._linalg import cholesky, cholesky_solve
from robustwalk.models.forces import (add_cable_forces, add_motor_and_friction,
                                      spring_torque_soft, stop_torque)
from robustwalk.models.ground_contact import _add_toe_contact, shin_contact
from robustwalk.models.rigid_body import mass_matrix_and_bias

N_STATE = 2 * L.N_DETAILED + 2
@nb.njit(cache=True)
def equations_of_motion(x, u, P, xs, hs, ex, ey, soft):
    """The pieces of (3.15)-(3.16), ``M ddq = rhs``: M, rhs, the bristle rates (3.25) and the
    contact outputs [Fx_L, Fy_L, Fx_R, Fy_R, shin_L, shin_R] (world-frame toe forces, then the
    shin contact force sizes). ``soft`` leaves out the hard stop's dampers."""
    n = L.N_DETAILED
    q = x[:n]
    dq = x[n:2 * n]
    M, h = mass_matrix_and_bias(q, dq, P)
    gam = np.zeros(n)
    add_motor_and_friction(dq, u, P, gam)
    out = np.zeros(6)
    dd = np.zeros(2)
    for leg in range(2):
        base = L.LEG_BLOCK * leg
        add_cable_forces(q, dq, P, leg, gam)
        qb, dqb = q[base + L.BSP], dq[base + L.BSP]
        tau = spring_torque_soft(qb, dqb, P, leg)
        if not soft:
            tau += stop_torque(qb, dqb, P)
        gam[base + L.BSP] += tau
        fx, fy, dd[leg] = _add_toe_contact(q, dq, x[2 * n + leg], P, xs, hs, leg, gam)
        out[2 * leg] = fx
        out[2 * leg + 1] = fy
        if ex.shape[0] > 0:
            gs, fs = shin_contact(q, dq, P, ex, ey, leg)
            gam += gs
            out[4 + leg] = fs
    for j in range(n):  # the right-hand side gam - h, in gam's own array
        gam[j] -= h[j]
    return M, gam, dd, out


@nb.njit(cache=True)
def contact_outputs(x, P, xs, hs, ex, ey):
    """The contact outputs of :func:`equations_of_motion` alone (no mass matrix): the
    world-frame toe forces [Fx_L, Fy_L, Fx_R, Fy_R] and the shin contact force sizes."""
    n = L.N_DETAILED
    q = x[:n]
    dq = x[n:2 * n]
    out = np.zeros(6)
    scratch = np.zeros(n)
    for leg in range(2):
        fx, fy, _ = _add_toe_contact(q, dq, x[2 * n + leg], P, xs, hs, leg, scratch)
        out[2 * leg] = fx
        out[2 * leg + 1] = fy
        if ex.shape[0] > 0:
            _, fs = shin_contact(q, dq, P, ex, ey, leg)
            out[4 + leg] = fs
    return out


@nb.njit(cache=True)
def _held_rates(acc, Lf, held_rows):
    """Accelerations with the pulleys in ``held_rows`` (-1: unused slot) held at their rates:
    ``acc - M^-1 E lam`` with ``E' (acc - M^-1 E lam) = 0``. ``lam`` is the stop's reaction that
    holds them (Gauss's principle), returned in the slots' order."""
    n = acc.shape[0]
    lam = np.zeros(2)
    if held_rows[0] < 0 and held_rows[1] < 0:
        return acc, lam
    k = 0
    cols = np.zeros((2, n))
    rows = np.zeros(2, np.int64)
    for r in held_rows:
        if r >= 0:
            e = np.zeros(n)
            e[r] = 1.0
            cols[k] = cholesky_solve(Lf, e)
            rows[k] = r
            k += 1
    if k == 0:
        return acc, lam
    if k == 1:
        lam[0] = acc[rows[0]] / cols[0, rows[0]]
    else:
        s11, s12 = cols[0, rows[0]], cols[1, rows[0]]
        s21, s22 = cols[0, rows[1]], cols[1, rows[1]]
        det = s11 * s22 - s12 * s21
        lam[0] = (s22 * acc[rows[0]] - s12 * acc[rows[1]]) / det
        lam[1] = (s11 * acc[rows[1]] - s21 * acc[rows[0]]) / det
    out = acc.copy()
    for j in range(k):
        for i in range(n):
            out[i] -= cols[j, i] * lam[j]
    # a pair of slots used in order: lam[j] belongs to the j-th used slot
    res = np.zeros(2)
    j = 0
    for slot in range(2):
        if held_rows[slot] >= 0:
            res[slot] = lam[j]
            j += 1
    return out, res


@nb.njit(cache=True)
def _rates(x, u, P, xs, hs, ex, ey, soft, held_rows, Lf_known):
    """dx/dt with the pulley rates in ``held_rows`` held, the contact outputs and the stop's
    reaction that holds them. ``Lf_known``: M's Cholesky factor at these positions if known
    (else an empty array)."""
    n = L.N_DETAILED
    M, rhs, dd, out = equations_of_motion(x, u, P, xs, hs, ex, ey, soft)
    Lf = Lf_known if Lf_known.shape[0] > 0 else cholesky(M)
    acc, lam = _held_rates(cholesky_solve(Lf, rhs), Lf, held_rows)
    dx = np.empty(N_STATE)
    dx[:n] = x[n:2 * n]
    dx[n:2 * n] = acc
    dx[2 * n] = dd[0]
    dx[2 * n + 1] = dd[1]
    return dx, out, lam


NOT_HELD = np.array([-1, -1], np.int64)


@nb.njit(cache=True)
def dynamics(x, u, P, xs, hs, ex, ey, soft):
    """dx/dt of (3.15)-(3.16) and the contact outputs (see :func:`equations_of_motion`)."""
    dx, out, _ = _rates(x, u, P, xs, hs, ex, ey, soft, NOT_HELD, np.zeros((0, 0)))
    return dx, out
