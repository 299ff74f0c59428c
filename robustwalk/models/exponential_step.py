"""An exponential integrator for the detailed model: ETDRK4 (Cox and Matthews 2002) with the
toes' LuGre damping as its linear part (docs/model.md, "The exponential integrator").

Why. The fastest mode of the detailed model in stance is not the ground's stiffness but the
tangential LuGre damping (3.24)-(3.26) on the light toe: (sigma_h1 + alpha_h2) F_n / m_t,
2000-3700 1/s in stance and about 1.7e4 1/s at a hard touchdown (m_t ~ 0.6 kg, the toe's
effective mass along the ground). RK4 must resolve it (rate x step <= 1,
``models.detailed.CONTACT_RATE_STEP``); an exponential integrator takes it exactly and steps
the rest, whose fastest rates are a few hundred 1/s, at the 1 ms sample period.

The split. With mu = sigma_h0 d + kappa v_t exactly, kappa = sigma_h1 (1 - sgn(v_t) sigma_h0 d /
alpha_h0) + alpha_h2 (the LuGre coefficient of the sliding speed v_t, (3.24)-(3.25)), each toe
in contact pulls with -F_n kappa v_t along its tangent t. Frozen at the start of a step, with
A the rows t'J of the toes in contact (J the toe Jacobian) and C = diag(F_n kappa), this is the
linear operator on the rates L v = -M^-1 A' C A v; everything else, including the change of F_n,
kappa and J within the step, is the nonlinear part N = F - L x, evaluated by the stages.

The phi functions of L. L has rank k <= 2: with G = A M^-1 A' and the symmetric
S = C^1/2 G C^1/2 = Q diag(s) Q', f(tau L) v = f(0) v - tau M^-1 A' R diag(g(-tau s)) R' A v, R =
C^1/2 Q, for each f(z) = f(0) + z g(z) of ETDRK4 (exp, phi_1, and the three weights of the last
stage), exact for any step. So a step costs four right-hand sides, one factorisation of M and
two 2x2 eigenproblems, like RK4's four.

Assumption. The frozen operator describes the step when F_n, kappa and the contact set change
little within it. ``models.detailed`` checks that before each step (:func:`frozen_damping_holds`)
and takes the reference method (RK4 on the contact-rate rule) where it does not: a toe landing
or lifting (F_n changing by more than ``FORCE_CHANGE`` of itself in the step), bristles near
saturation (kappa jumps with the sign of v_t there: the onset of sliding) and a shin on a riser
corner (a contact this operator leaves out).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from robustwalk import layout as L
from robustwalk._linalg import cholesky, cholesky_solve
from robustwalk.kinematics import toe, toe_motion
from robustwalk.models.detailed_dynamics import _held_rates, _rates
from robustwalk.models.ground_contact import ground_force, shin_contact
from robustwalk.models.rigid_body import mass_matrix_and_bias
from robustwalk.terrain import penetration

#: the most a toe's normal force may change in a step, as a fraction of itself (at least 1 N),
#: for the frozen operator to describe that step (chosen on training terrains, docs/model.md)
FORCE_CHANGE = 3.0
#: bristles past this fraction of their sliding deflection alpha_h0 / sigma_h0 are near the
#: onset of sliding, where kappa depends on the sign of v_t
SATURATED_FRACTION = 0.5
#: the smallest normal force (N) a relative change is measured against
FORCE_FLOOR = 1.0
#: below this |z| the phi functions are summed as their Taylor series
_TAYLOR_BELOW = 0.5


@nb.njit(cache=True)
def frozen_damping_holds(x, P, xs, hs, ex, ey, h):
    """Whether the damping operator frozen at x describes a step of h (module docstring), and
    which toes are in the ground (bit 0 the left, bit 1 the right): it holds if no toe's F_n
    changes by more than FORCE_CHANGE of itself over h at its present penetration rate, no toe
    in contact has bristles past SATURATED_FRACTION of alpha_h0 / sigma_h0, and no shin presses
    on a riser corner."""
    n = L.N_DETAILED
    q = x[:n]
    dq = x[n:2 * n]
    saturation = P[L.G_ALPHA0] / P[L.G_SIGMA0]
    holds = True
    mask = 0
    for leg in range(2):
        px, py, vx, vy, _, _, _, _ = toe_motion(q, dq, P, leg)
        depth, nx, ny = penetration(xs, hs, px, py)
        if depth <= 0.0:
            continue
        mask |= 1 << leg
        if abs(x[2 * n + leg]) > SATURATED_FRACTION * saturation:
            holds = False
            continue
        rate = -(vx * nx + vy * ny)
        fn = ground_force(depth, rate, P)
        fn_next = ground_force(max(depth + rate * h, 0.0), rate, P)
        if abs(fn_next - fn) > FORCE_CHANGE * max(fn, FORCE_FLOOR):
            holds = False
    if holds and ex.shape[0] > 0:
        for leg in range(2):
            _, force = shin_contact(q, dq, P, ex, ey, leg)
            if force > 0.0:
                holds = False
    return holds, mask


@nb.njit(cache=True)
def damping_operator(x, P, xs, hs, Lf, held_rows):
    """The toes' LuGre damping frozen at x as a rank-k operator on the rates (module
    docstring): ``(k, A, W, R, s)`` with A (k used rows) the tangent rows t'J of the toes in
    contact, W = (M_h^-1 A')' row by row, and S = C^1/2 G C^1/2 = Q diag(s) Q', R = C^1/2 Q,
    G = A M_h^-1 A'. M_h^-1 is the mobility with the pulleys in ``held_rows`` held (on their
    stops): the projection ``_held_rates`` makes of every acceleration, so that the linear
    part is the damping the held dynamics feel and the nonlinear part keeps no stiff remainder.
    ``Lf``: M's Cholesky factor at x if known (else empty)."""
    n = L.N_DETAILED
    q = x[:n]
    dq = x[n:2 * n]
    A = np.zeros((2, n))
    c = np.zeros(2)
    k = 0
    s0, s1, a0, a2 = P[L.G_SIGMA0], P[L.G_SIGMA1], P[L.G_ALPHA0], P[L.G_ALPHA2]
    for leg in range(2):
        p, J, _ = toe(q, dq, P, leg)
        vx = 0.0
        vy = 0.0
        for j in range(n):
            vx += J[0, j] * dq[j]
            vy += J[1, j] * dq[j]
        depth, nx, ny = penetration(xs, hs, p[0], p[1])
        if depth <= 0.0:
            continue
        fn = ground_force(depth, -(vx * nx + vy * ny), P)
        if fn <= 0.0:
            continue
        tx, ty = ny, -nx
        vt = vx * tx + vy * ty
        kappa = s1 * (1.0 - math.copysign(1.0, vt) * s0 * x[2 * n + leg] / a0) + a2
        if kappa <= 0.0:
            continue
        for j in range(n):
            A[k, j] = tx * J[0, j] + ty * J[1, j]
        c[k] = fn * kappa
        k += 1
    W = np.zeros((2, n))
    R = np.zeros((2, 2))
    s = np.zeros(2)
    if k == 0:
        return k, A, W, R, s
    if Lf.shape[0] == 0:
        M, _ = mass_matrix_and_bias(q, dq, P)
        Lf = cholesky(M)
    for i in range(k):
        W[i], _ = _held_rates(cholesky_solve(Lf, A[i].copy()), Lf, held_rows)
    G = np.zeros((2, 2))
    for i in range(k):
        for m in range(k):
            acc = 0.0
            for j in range(n):
                acc += A[i, j] * W[m, j]
            G[i, m] = acc
    if k == 1:
        R[0, 0] = math.sqrt(c[0])
        s[0] = c[0] * G[0, 0]
        return k, A, W, R, s
    r0, r1 = math.sqrt(c[0]), math.sqrt(c[1])
    s00, s01, s11 = c[0] * G[0, 0], r0 * r1 * 0.5 * (G[0, 1] + G[1, 0]), c[1] * G[1, 1]
    mean = 0.5 * (s00 + s11)
    radius = math.sqrt(0.25 * (s00 - s11) ** 2 + s01 * s01)
    s[0], s[1] = mean + radius, mean - radius
    if abs(s01) > 1e-14 * (abs(s00) + abs(s11)):
        for i in range(2):
            e0, e1 = s01, s[i] - s00
            norm = math.sqrt(e0 * e0 + e1 * e1)
            R[0, i] = r0 * e0 / norm
            R[1, i] = r1 * e1 / norm
    elif s00 >= s11:
        R[0, 0], R[1, 1] = r0, r1
    else:
        s[0], s[1] = s11, s00
        R[1, 0], R[0, 1] = r1, r0
    return k, A, W, R, s


@nb.njit(cache=True)
def phi_functions(z):
    """phi_1..phi_4 at z <= 0 (phi_j(z) = sum_m z^m / (m + j)!; phi_j(0) = 1/j!): the
    recurrence phi_{j+1} = (phi_j - 1/j!) / z away from 0, the series near it (where the
    recurrence cancels)."""
    out = np.empty(4)
    if abs(z) < _TAYLOR_BELOW:
        for j in range(1, 5):
            term = 1.0
            for i in range(1, j + 1):
                term /= i
            acc = term
            for m in range(1, 18):
                term *= z / (m + j)
                acc += term
            out[j - 1] = acc
        return out
    out[0] = (math.exp(z) - 1.0) / z
    out[1] = (out[0] - 1.0) / z
    out[2] = (out[1] - 0.5) / z
    out[3] = (out[2] - 1.0 / 6.0) / z
    return out


# the functions f(z) = f(0) + z g(z) of an ETDRK4 step, by g
EXP, PHI1, WEIGHT_A, WEIGHT_BC, WEIGHT_D = 0, 1, 2, 3, 4


@nb.njit(cache=True)
def _g(which, ph):
    """g(z) of f(z) = f(0) + z g(z) from the phi functions at z: exp (g = phi_1), phi_1 (g =
    phi_2), and Cox and Matthews's weights 4 phi_3 - 3 phi_2 + phi_1 -> phi_1 - 3 phi_2 + 4 phi_3
    etc. written as their g."""
    if which == EXP:
        return ph[0]
    if which == PHI1:
        return ph[1]
    if which == WEIGHT_A:
        return ph[1] - 3.0 * ph[2] + 4.0 * ph[3]
    if which == WEIGHT_BC:
        return ph[2] - 2.0 * ph[3]
    return -ph[2] + 4.0 * ph[3]


@nb.njit(cache=True)
def _modal(z, op):
    """The modal coordinates R' A z_v of the rates of z (k used entries)."""
    k, A, W, R, s = op
    n = L.N_DETAILED
    y = np.zeros(2)
    for i in range(k):
        for j in range(n):
            y[i] += A[i, j] * z[n + j]
    t = np.zeros(2)
    for m in range(k):
        acc = 0.0
        for i in range(k):
            acc += R[i, m] * y[i]
        t[m] = acc
    return t


@nb.njit(cache=True)
def _add_lifted(t, op, out, factor):
    """out_v += factor W' R t: modal coordinates back onto the rates."""
    k, A, W, R, s = op
    n = L.N_DETAILED
    for i in range(k):
        acc = 0.0
        for m in range(k):
            acc += R[i, m] * t[m]
        for j in range(n):
            out[n + j] += factor * W[i, j] * acc


@nb.njit(cache=True)
def apply_function(z, f0, which, tau, op, out, scale):
    """out += scale f(tau L) z for the function ``which`` with f(0) = ``f0`` and the operator
    ``op`` of :func:`damping_operator`: f0 z - tau W' R diag(g(-tau s)) R' A z_v."""
    k, A, W, R, s = op
    for i in range(z.shape[0]):
        out[i] += scale * f0 * z[i]
    if k == 0:
        return
    t = _modal(z, op)
    for m in range(k):
        t[m] = t[m] * _g(which, phi_functions(-tau * s[m]))
    _add_lifted(t, op, out, -(scale * tau))


@nb.njit(cache=True)
def _nonlinear(z, u, P, xs, hs, ex, ey, held_rows, Lf_known, op):
    """N(z) = F(z) - L z (L z = -W' R R' A z_v) and the stop's reaction of F (``_rates``)."""
    F, _, lam = _rates(z, u, P, xs, hs, ex, ey, True, held_rows, Lf_known)
    if op[0] > 0:
        _add_lifted(_modal(z, op), op, F, 1.0)
    return F, lam


@nb.njit(cache=True)
def etdrk4(x, u, P, xs, hs, ex, ey, h, held_rows, Lf0):
    """One ETDRK4 step of h of the soft dynamics (Cox and Matthews 2002, their (26)-(29)) with
    the pulleys in ``held_rows`` held at their rates, and the stop's reaction at the last stage:
    ``models.detailed._rk4``'s contract. ``Lf0``: M's Cholesky factor at x if known."""
    none = np.zeros((0, 0))
    op = damping_operator(x, P, xs, hs, Lf0, held_rows)
    half = 0.5 * h
    N0, _ = _nonlinear(x, u, P, xs, hs, ex, ey, held_rows, Lf0, op)
    size = x.shape[0]
    e_half_x = np.zeros(size)
    apply_function(x, 1.0, EXP, half, op, e_half_x, 1.0)
    a = e_half_x.copy()
    apply_function(N0, 1.0, PHI1, half, op, a, half)
    Na, _ = _nonlinear(a, u, P, xs, hs, ex, ey, held_rows, none, op)
    b = e_half_x.copy()
    apply_function(Na, 1.0, PHI1, half, op, b, half)
    Nb, _ = _nonlinear(b, u, P, xs, hs, ex, ey, held_rows, none, op)
    c = np.zeros(size)
    apply_function(a, 1.0, EXP, half, op, c, 1.0)
    apply_function(2.0 * Nb - N0, 1.0, PHI1, half, op, c, half)
    Nc, lam = _nonlinear(c, u, P, xs, hs, ex, ey, held_rows, none, op)
    y = np.zeros(size)
    apply_function(x, 1.0, EXP, h, op, y, 1.0)
    apply_function(N0, 1.0 / 6.0, WEIGHT_A, h, op, y, h)
    apply_function(2.0 * (Na + Nb), 1.0 / 6.0, WEIGHT_BC, h, op, y, h)
    apply_function(Nc, 1.0 / 6.0, WEIGHT_D, h, op, y, h)
    return y, lam
