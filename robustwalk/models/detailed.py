"""The detailed model (3.14)-(3.26): 13 DOF with a floating hip, cable stretch, the unilateral
spring with hard stop, and compliant ground with LuGre friction at both toes.

State ``x = (q, dq, d)`` (28): the coordinates (3.14) in (left, right) order (leg block 0 =
left), their rates, and the two LuGre bristle deflections (3.25). The robot never relabels its
own coordinates; relabelling (3.17) is a change of names done for the controller
(``layout.swap_leg_coordinates``), so P keeps block 0 = left.

Contact (Fig. 3.2, (3.23)-(3.26)): ``models.ground_contact`` (the toes on the compliant ground
with LuGre friction, the shins against riser corners).

The hard-stop dampers on q_Bsp_L, q_Bsp_R act on the pulley B_Spring alone (1.9e-3 kg m^2):
a 2 us time constant, integrated by the splitting of docs/model.md ("The hard stop"); hard
touchdowns are resolved by dividing the step (:func:`step`, "Stiff contacts").
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from robustwalk import layout as L
from robustwalk._linalg import cholesky, cholesky_solve
from robustwalk.kinematics import toe, toe_motion, toe_position, toe_xy
from robustwalk.models.ground_contact import ground_force
from robustwalk.models.forces import (stop_engaged, stop_entry_time,
                                      stop_has_dampers, stop_relax)
from robustwalk.models.rigid_body import mass_matrix_and_bias
from robustwalk.models.exponential_step import etdrk4, frozen_damping_holds
from robustwalk.models.detailed_dynamics import (  # noqa: F401  (the model's API)
    N_STATE, NOT_HELD, _held_rates, _rates, contact_outputs, dynamics, equations_of_motion)
from robustwalk.terrain import height_at, penetration


@nb.njit(cache=True)
def _rk4(x, u, P, xs, hs, ex, ey, h, held_rows, Lf0):
    """Classical RK4 over h of the soft dynamics with the pulleys in ``held_rows`` held at
    their rates; also the stop's reaction at the last stage. ``Lf0``: M's Cholesky factor at
    x's positions if known (the stiff half-step before moves only velocities)."""
    none = np.zeros((0, 0))
    half = 0.5 * h
    n = x.shape[0]
    stage = np.empty(n)
    # the stages written as loops (one buffer, no temporaries), the same arithmetic as
    # x + 0.5 h k1 ... elementwise
    k1, _, _ = _rates(x, u, P, xs, hs, ex, ey, True, held_rows, Lf0)
    for i in range(n):
        stage[i] = x[i] + half * k1[i]
    k2, _, _ = _rates(stage, u, P, xs, hs, ex, ey, True, held_rows, none)
    for i in range(n):
        stage[i] = x[i] + half * k2[i]
    k3, _, _ = _rates(stage, u, P, xs, hs, ex, ey, True, held_rows, none)
    for i in range(n):
        stage[i] = x[i] + h * k3[i]
    k4, _, lam = _rates(stage, u, P, xs, hs, ex, ey, True, held_rows, none)
    sixth = h / 6.0
    y = np.empty(n)
    for i in range(n):
        y[i] = x[i] + sixth * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
    return y, lam


@nb.njit(cache=True)
def _stop_forcing(x, acc, Lf, P, held):
    """Which legs' stops are engaged for the coming step and the force each must balance: the
    reaction that would hold the pulley's rate (Gauss's principle on the soft accelerations
    ``acc``, with M's Cholesky factor ``Lf``). Leg ``held`` (-1: none) has just reached its stop
    and counts as on it."""
    engaged = np.zeros(2, np.bool_)
    forcing = np.zeros(2)
    if not stop_has_dampers(P):
        return engaged, forcing
    n = L.N_DETAILED
    candidates = np.array([-1, -1], np.int64)
    for leg in range(2):
        i = L.LEG_BLOCK * leg + L.BSP
        if x[i] <= 0.0 or leg == held:
            candidates[leg] = i
    if candidates[0] < 0 and candidates[1] < 0:
        return engaged, forcing
    _, lam = _held_rates(acc, Lf, candidates)
    for leg in range(2):
        i = candidates[leg]
        if i >= 0 and stop_engaged(min(x[i], 0.0), x[n + i], lam[leg], P):
            engaged[leg] = True
            forcing[leg] = lam[leg]
    if engaged[0] != (candidates[0] >= 0) or engaged[1] != (candidates[1] >= 0):
        # a candidate that is not engaged moves freely: the others' reactions without it
        rows = np.array([-1, -1], np.int64)
        for leg in range(2):
            if engaged[leg]:
                rows[leg] = candidates[leg]
        _, lam = _held_rates(acc, Lf, rows)
        for leg in range(2):
            if engaged[leg]:
                forcing[leg] = lam[leg]
    return engaged, forcing


@nb.njit(cache=True)
def _stop_half_step(x, engaged, forcing, held, P, dt, Lf):
    """The stiff sub-problem over dt, positions held: each engaged pulley's rate relaxes under
    its forcing and the stop (``forces.stop_relax``); the impulse on q_Bsp moves the
    velocities along M^-1 e_Bsp (so momentum is untouched: e_Bsp has no hip component).
    ``Lf``: the Cholesky factor of M at these positions, or an empty array to compute it; the
    factor used is returned with the state."""
    n = L.N_DETAILED
    y = x.copy()
    if Lf.shape[0] == 0:
        M, _ = mass_matrix_and_bias(y[:n], y[n:2 * n], P)
        Lf = cholesky(M)
    for leg in range(2):
        if not engaged[leg]:
            continue
        i = L.LEG_BLOCK * leg + L.BSP
        e = np.zeros(n)
        e[i] = 1.0
        w = cholesky_solve(Lf, e)
        mu = 1.0 / w[i]
        a_old = y[n + i]
        a_new = stop_relax(a_old, forcing[leg], mu, y[i] <= 0.0 or leg == held, dt, P)
        impulse = mu * (a_new - a_old)
        for j in range(n):
            y[n + j] += w[j] * impulse
    return y, Lf


@nb.njit(cache=True)
def contact_mobility(x, P, Lf):
    """Each toe's inverse effective mass J M^-1 J' (2 x 2, world axes) as rows
    [G_xx, G_xy, G_yy] per toe, with M's Cholesky factor ``Lf`` at x."""
    n = L.N_DETAILED
    G = np.zeros((2, 3))
    for leg in range(2):
        _, J, _ = toe(x[:n], x[n:2 * n], P, leg)
        zx = cholesky_solve(Lf, J[0].copy())
        zy = cholesky_solve(Lf, J[1].copy())
        gxx = gxy = gyy = 0.0
        for k in range(n):
            gxx += J[0, k] * zx[k]
            gxy += J[0, k] * zy[k]
            gyy += J[1, k] * zy[k]
        G[leg, 0], G[leg, 1], G[leg, 2] = gxx, gxy, gyy
    return G


MIN_SQRT_RATE = 1.0e-3  # m/s: below it the sqrt damping's slope is taken at this penetration rate


@nb.njit(cache=True)
def _contact_rate(x, P, xs, hs, G, with_damping):
    """:func:`contact_rate` with the toes' mobility ``G`` (:func:`contact_mobility`) given;
    without the LuGre damping's rate if not ``with_damping`` (an exponential step takes it
    exactly)."""
    n = L.N_DETAILED
    q = x[:n]
    dq = x[n:2 * n]
    rate = 0.0
    damping = P[L.G_SIGMA1] + P[L.G_ALPHA2]
    expo = P[L.G_N]
    for leg in range(2):
        px, py, vx, vy, _, _, _, _ = toe_motion(q, dq, P, leg)
        depth, nx, ny = penetration(xs, hs, px, py)
        if depth <= 0.0:
            continue
        dz = -(vx * nx + vy * ny)
        fn = ground_force(depth, dz, P)
        tx, ty = ny, -nx
        gxx, gxy, gyy = G[leg, 0], G[leg, 1], G[leg, 2]
        inv_t = tx * tx * gxx + 2.0 * tx * ty * gxy + ty * ty * gyy
        inv_n = nx * nx * gxx + 2.0 * nx * ny * gxy + ny * ny * gyy
        vt = vx * tx + vy * ty
        tangential = abs(vt) * P[L.G_SIGMA0] / P[L.G_ALPHA0]
        if with_damping:
            tangential += damping * fn * inv_t
        zn = depth ** expo
        stiffness = expo * depth ** (expo - 1.0) * (P[L.G_K_GROUND] + P[L.G_LAMBDA_A] * dz)
        slope = zn * (P[L.G_LAMBDA_A] + P[L.G_LAMBDA_B] / (2.0 * math.sqrt(max(abs(dz),
                                                                               MIN_SQRT_RATE))))
        normal = math.sqrt(max(stiffness, 0.0) * inv_n) + slope * inv_n
        rate = max(rate, tangential, normal)
    return rate


@nb.njit(cache=True)
def contact_rate(x, P, xs, hs):
    """The fastest rate of the toe contacts (1/s), on each toe's effective mass (J M^-1 J'):
    along the surface the LuGre damping (sigma_h1 + alpha_h2) F_n of (3.24)-(3.26) and the
    bristle relaxation |v| sigma_h0 / alpha_h0 of (3.25); along the normal the ground's
    frequency sqrt(dF_n/dz / m) and damping dF_n/d(dz) / m of (3.23) (its sqrt term's slope
    taken at no less than MIN_SQRT_RATE). A 5 kN touchdown on a leg of a few kilograms is about
    1e4 1/s; a light toe with its spring pulley free can be faster."""
    n = L.N_DETAILED
    M, _ = mass_matrix_and_bias(x[:n], x[n:2 * n], P)
    return _contact_rate(x, P, xs, hs, contact_mobility(x, P, cholesky(M)), True)


@nb.njit(cache=True)
def _analyse(x, u, P, xs, hs, ex, ey, held):
    """What a step needs to know of its starting state, from one evaluation and one
    factorisation of M: the contacts' fastest rate, the engaged stops and their forcing, and
    M's Cholesky factor."""
    M, rhs, _, _ = equations_of_motion(x, u, P, xs, hs, ex, ey, True)
    Lf = cholesky(M)
    acc = cholesky_solve(Lf, rhs)
    engaged, forcing = _stop_forcing(x, acc, Lf, P, held)
    return _contact_rate(x, P, xs, hs, contact_mobility(x, P, Lf), True), engaged, forcing, Lf


@nb.njit(cache=True)
def _balanced_step(x, u, P, xs, hs, ex, ey, h, held, engaged, forcing, Lf, exponential):
    """One step of h from x (analysed by :func:`_analyse`), by RK4 or, if ``exponential``, by
    ETDRK4 (``models.exponential_step``; "RK4" below is either): RK4 where no stop is engaged,
    else the splitting of docs/model.md: the stop relaxes each engaged pulley's rate under the
    force on it (h/2), the rest moves with those rates held (RK4, h; the held rates' reaction
    is the stop's force), the stop relaxes them under the new force (h/2). Also returns M's
    Cholesky factor at the new positions and the force of the last RK stage (both empty /
    zero without an engaged stop): what the next step starts from."""
    rows = np.array([-1, -1], np.int64)
    if not (engaged[0] or engaged[1]):
        if exponential:
            y, _ = etdrk4(x, u, P, xs, hs, ex, ey, h, rows, Lf)
        else:
            y, _ = _rk4(x, u, P, xs, hs, ex, ey, h, rows, Lf)
        return y, np.zeros((0, 0)), np.zeros(2)
    for leg in range(2):
        if engaged[leg]:
            rows[leg] = L.LEG_BLOCK * leg + L.BSP
    y, Lf_start = _stop_half_step(x, engaged, forcing, held, P, 0.5 * h, Lf)
    if exponential:
        y, forcing_end = etdrk4(y, u, P, xs, hs, ex, ey, h, rows, Lf_start)
    else:
        y, forcing_end = _rk4(y, u, P, xs, hs, ex, ey, h, rows, Lf_start)
    y, Lf_end = _stop_half_step(y, engaged, forcing_end, held, P, 0.5 * h, np.zeros((0, 0)))
    return y, Lf_end, forcing_end


# A step resolves the fastest contact mode to rate x step <= this. RK4 is stable to 2.78; at 1
# it decays a damped mode by 0.375 per step where the exact factor is 0.368 (2 % of a mode
# that loses 63 % in the step), and an oscillation's amplitude by 0.14 % per step.
CONTACT_RATE_STEP = 1.0
MAX_CONTACT_REFINEMENT = 64
#: s: the exponential integrator's step where its frozen operator does not hold
#: (``exponential_step.frozen_damping_holds``): RK4 at the reference integrator's default step
FALLBACK_STEP = 1.25e-4
#: rad/s (m/s): a larger change of a rate in one exponential step is divergence, not motion
#: (motor rates reach ~1000 rad/s and change by < 100 in 1 ms even when a leg bounces)
DIVERGED_RATE_CHANGE = 500.0


@nb.njit(cache=True)
def _step_once(x, u, P, xs, hs, ex, ey, h, engaged, forcing, Lf, exponential):
    """One step of h with a pulley that reaches its stop inside the step stopped there: the
    step is split at that instant, so the stop acts from the moment of contact. Also returns
    what the next step may start from (:func:`_balanced_step`; empty after a split)."""
    n = L.N_DETAILED
    y, Lf_end, forcing_end = _balanced_step(x, u, P, xs, hs, ex, ey, h, -1, engaged, forcing, Lf,
                                            exponential)
    if stop_has_dampers(P):
        t_hit = h
        hit = -1
        for leg in range(2):
            i = L.LEG_BLOCK * leg + L.BSP
            if x[i] > 0.0 and y[i] <= 0.0:
                t = stop_entry_time(x[i], x[n + i], y[i], y[n + i], h)
                if t < t_hit:
                    t_hit, hit = t, leg
        if hit >= 0:
            y, _, _ = _balanced_step(x, u, P, xs, hs, ex, ey, t_hit, -1, engaged, forcing, Lf,
                                     exponential)
            _, eng2, forcing2, Lf2 = _analyse(y, u, P, xs, hs, ex, ey, hit)
            y, _, _ = _balanced_step(y, u, P, xs, hs, ex, ey, h - t_hit, hit, eng2, forcing2, Lf2,
                                     exponential)
            Lf_end = np.zeros((0, 0))
    _relax_bristles(y, P, xs, hs)
    return y, Lf_end, forcing_end


@nb.njit(cache=True)
def _carried_analysis(x, P, engaged, forcing, Lf):
    """Whether what the last step ended with (M's factor at these positions and the stops'
    force at its last RK stage, as the merged stiff half-steps of a Strang splitting share it)
    still describes x: the same stops on, and each still engaged under that force. With no
    pulley on its stop there is nothing to describe."""
    n = L.N_DETAILED
    on_stop = False
    for leg in range(2):
        i = L.LEG_BLOCK * leg + L.BSP
        if x[i] <= 0.0 and stop_has_dampers(P):
            on_stop = True
        if (x[i] <= 0.0 and stop_has_dampers(P)) != engaged[leg]:
            return False
        if engaged[leg] and not stop_engaged(x[i], x[n + i], forcing[leg], P):
            return False
    return Lf.shape[0] > 0 or not on_stop


@nb.njit(cache=True)
def _step_from(x, u, P, xs, hs, ex, ey, h, engaged, forcing, Lf, G):
    """One integration step of h (docs/model.md, "Integration"), starting from a carried
    analysis if it is valid (:func:`_carried_analysis`), else from a fresh one. By RK4, or by
    ETDRK4 if P's integrator is it and its frozen operator describes the step (else RK4 in
    steps of at most ``FALLBACK_STEP``). h is divided
    into as many equal parts as the contacts' fastest rate needs (``CONTACT_RATE_STEP``; an
    exponential step leaves out the LuGre damping it takes exactly),
    judged with the toes' mobility ``G`` of the period (:func:`contact_mobility`: the
    effective masses change little in 1 ms, the contact forces a lot). Returns the state and
    what the next step may start from."""
    if not _carried_analysis(x, P, engaged, forcing, Lf):
        _, engaged, forcing, Lf = _analyse(x, u, P, xs, hs, ex, ey, -1)
    if P[L.G_INTEGRATOR] == L.INTEGRATOR_ETDRK4:
        holds, mask = frozen_damping_holds(x, P, xs, hs, ex, ey, h)
        if holds:
            y, engaged_end, forcing_end, Lf_end = _substeps(x, u, P, xs, hs, ex, ey, h, engaged,
                                                            forcing, Lf, G, True)
            # a contact that begins, ends or slides within the step is not what the operator
            # frozen at its start described: the step is taken again by the fallback
            holds_end, mask_end = frozen_damping_holds(y, P, xs, hs, ex, ey, h)
            if holds_end and mask_end == mask and not _diverged(x, y):
                return y, engaged_end, forcing_end, Lf_end
        # the fallback: RK4 as the reference takes it, in pieces of at most FALLBACK_STEP each
        # divided by the contact-rate rule at its own start
        pieces = int(math.ceil(h / FALLBACK_STEP - 1e-9))
        if pieces > 1:
            for _ in range(pieces):
                if not _carried_analysis(x, P, engaged, forcing, Lf):
                    _, engaged, forcing, Lf = _analyse(x, u, P, xs, hs, ex, ey, -1)
                x, engaged, forcing, Lf = _substeps(x, u, P, xs, hs, ex, ey, h / pieces,
                                                    engaged, forcing, Lf, G, False)
            return x, engaged, forcing, Lf
    return _substeps(x, u, P, xs, hs, ex, ey, h, engaged, forcing, Lf, G, False)


@nb.njit(cache=True)
def _diverged(x, y):
    """Whether a step from x to y changed some rate by more than ``DIVERGED_RATE_CHANGE``: no
    physical step of 1 ms does (a leg in the air with its spring pulley on the stop, stepped
    whole, can), so it is taken again by the fallback."""
    n = L.N_DETAILED
    for j in range(n, 2 * n):
        if not abs(y[j] - x[j]) <= DIVERGED_RATE_CHANGE:
            return True
    return False


@nb.njit(cache=True)
def _substeps(x, u, P, xs, hs, ex, ey, h, engaged, forcing, Lf, G, exponential):
    """:func:`_step_from`'s step of h by one method, exponential or RK4, divided by the
    contact-rate rule."""
    rate = _contact_rate(x, P, xs, hs, G, not exponential)
    m = int(math.ceil(rate * h / CONTACT_RATE_STEP))
    if m <= 1:
        y, Lf_end, forcing_end = _step_once(x, u, P, xs, hs, ex, ey, h, engaged, forcing, Lf,
                                            exponential)
        return y, engaged, forcing_end, Lf_end
    m = min(m, MAX_CONTACT_REFINEMENT)
    y, Lf_end, forcing_end = _step_once(x, u, P, xs, hs, ex, ey, h / m, engaged, forcing, Lf,
                                        exponential)
    for _ in range(m - 1):
        if _carried_analysis(y, P, engaged, forcing_end, Lf_end):
            forcing, Lf = forcing_end, Lf_end
        else:
            _, engaged, forcing, Lf = _analyse(y, u, P, xs, hs, ex, ey, -1)
        y, Lf_end, forcing_end = _step_once(y, u, P, xs, hs, ex, ey, h / m, engaged, forcing, Lf,
                                            exponential)
    return y, engaged, forcing_end, Lf_end


@nb.njit(cache=True)
def _period_mobility(x, P):
    """The toes' mobility at x and M's Cholesky factor there (the first step's, too)."""
    n = L.N_DETAILED
    M, _ = mass_matrix_and_bias(x[:n], x[n:2 * n], P)
    Lf = cholesky(M)
    return contact_mobility(x, P, Lf), Lf


@nb.njit(cache=True)
def step(x, u, P, xs, hs, ex, ey, h):
    """One integration step of h from x alone (a fresh analysis): see :func:`_step_from`."""
    G, Lf = _period_mobility(x, P)
    y, _, _, _ = _step_from(x, u, P, xs, hs, ex, ey, h, np.zeros(2, np.bool_), np.zeros(2), Lf,
                            G)
    return y


@nb.njit(cache=True)
def _relax_bristles(x, P, xs, hs):
    """Out of contact the bristles rest (LuGre's state has no meaning off the ground)."""
    n = L.N_DETAILED
    for leg in range(2):
        px, py = toe_xy(x, P, leg)
        depth, _, _ = penetration(xs, hs, px, py)
        if depth <= 0.0:
            x[2 * n + leg] = 0.0


@nb.njit(cache=True)
def _toe_clearance(x, P, xs, hs, leg):
    """Height of a toe above the top under it (negative inside the ground)."""
    px, py = toe_xy(x, P, leg)
    return py - height_at(xs, hs, px)


@nb.njit(cache=True)
def advance(x, u, P, xs, hs, ex, ey, h, n_sub, watch_leg):
    """Integrate one control period (n_sub steps of h) with the torques held (zero-order hold).

    Consecutive steps share the analysis the last one ended with (:func:`_step_from`).
    If the toe of ``watch_leg`` (0/1; -1 for none) touches down during the period, the instant
    is located by bisection on the step length (the state itself is integrated on as usual).
    Returns the final state, the contact outputs at the end, the touchdown time within the
    period (-1 if none) and a finite-ness flag."""
    touchdown = -1.0
    elapsed = 0.0
    engaged = np.zeros(2, np.bool_)
    forcing = np.zeros(2)
    G, Lf = _period_mobility(x, P)  # Lf: what the first step carries (M's factor at x)
    for _ in range(n_sub):
        x_new, engaged, forcing, Lf = _step_from(x, u, P, xs, hs, ex, ey, h, engaged, forcing, Lf,
                                                 G)
        for v in x_new:
            if not math.isfinite(v) or abs(v) > 1e6:
                return x, np.zeros(6), touchdown, False
        if (
            watch_leg >= 0
            and touchdown < 0.0
            and _toe_clearance(x_new, P, xs, hs, watch_leg) <= 0.0
            and _toe_clearance(x, P, xs, hs, watch_leg) > 0.0
        ):
            lo, hi = 0.0, h
            for _it in range(50):
                mid = 0.5 * (lo + hi)
                if _toe_clearance(step(x, u, P, xs, hs, ex, ey, mid), P, xs, hs, watch_leg) > 0.0:
                    lo = mid
                else:
                    hi = mid
                if hi - lo < 1e-10:
                    break
            touchdown = elapsed + hi
            if P[L.G_INTEGRATOR] == L.INTEGRATOR_ETDRK4 and hi < h:
                # the contact force is not smooth at the landing and one long exponential step
                # would straddle it: the step is divided there (what the next step carries
                # from the undivided one no longer describes the state)
                x_new = step(step(x, u, P, xs, hs, ex, ey, hi), u, P, xs, hs, ex, ey, h - hi)
                engaged = np.zeros(2, np.bool_)
                forcing = np.zeros(2)
                Lf = np.zeros((0, 0))
        x = x_new
        elapsed += h
    return x, contact_outputs(x, P, xs, hs, ex, ey), touchdown, True


@nb.njit(cache=True)
def toe_position_of(x, P, leg):
    """Toe position of leg 0 (left) or 1 (right) in a detailed state."""
    return toe_position(x, P, leg)
