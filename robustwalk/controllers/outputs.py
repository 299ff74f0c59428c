"""Virtual-constraint outputs (5.1)-(5.5) and the compiled control law shared by the
``baseline`` and ``rw`` controllers.

What the controller sees is the :class:`~robustwalk.controllers.interface.Sensors` reading
(relabelled
detailed coordinates (3.27), stance first). From it the design coordinates (3.1) are read
directly, ``q_s = (q_LA_st, q_mLS_st, q_Bsp_st, q_LA_sw, q_mLS_sw, q_T)``: every one is an
encoder of Sec. 2.3.

Outputs. The controlled variables of the baseline controller (5.2) are
``h_0(q_s) = (q_mLS_st, q_LA_sw, q_mLS_sw, q_T)`` (output rows 0..3 here); the desired
evolutions (5.3) are degree-5 Bezier polynomials ``h^d_i(s) = b(alpha_i, s)`` of the phase
(5.4), and ``y = h_0(q_s) - h^d(s)`` (5.1). With ``theta = pi - q_LA_st - q_T`` (5.5),

    dy_i  = dq_i - b_i'(s) s_dot,          s_dot = (ds/dtheta) theta_dot,
    ddy_i = H_i ddq_s - b_i''(s) s_dot^2,  H_i = e_i + b_i'(s) (ds/dtheta) (e_LA_st + e_T).

The regular-walking controller (7.1) leaves row 0 out: the stance leg-shape motor is the
virtual compliance (5.7), ``u_mLS_st = -k_vc (q_mLS_st - q_mLS_vr) - k_vd dq_mLS_st``, with
k_vc multiplied by gamma_vc on the detailed model (App. E, (E.1)).

Two feedbacks drive y to zero (Sec. 5.1.1):

* law 0, computed torque (input-output linearisation) on the controller's model
  (``controllers.model``): with ``M_s ddq_s = f0 + B_s u``, solve
  ``H M_s^-1 B_s u = v + b'' s_dot^2 - H M_s^-1 (f0 + B_vc u_vc)`` for the output torques with
  ``v = -K_P y - K_D dy`` (K_P, K_D in 1/s^2 and 1/s: the output error obeys
  ``ddy + K_D dy + K_P y = 0`` on the model);
* law 1, feedforward plus PD(+I) (5.6), ``u = u*(s) - K_P y - K_D dy - K_I int y dt``, each
  output acting through its own motor: q_mLS_st and q_mLS_sw through their leg-shape motors
  (gains in N m/rad at the motor), q_LA_sw through the swing leg-angle motor and q_T through
  the stance leg-angle motor (gains in N m/rad at the joint, divided by the gear ratio
  gamma_LA->mLA = -23.53 of (2.3); the torso is driven by the reaction of the stance hip).
  u*(s) is the nominal torque along the periodic orbit, tabulated in s.

Sensing. ``sensing = 0`` uses the simulator's exact rates. ``sensing = 1`` ("realistic")
quantises each angle to its encoder's resolution (Sec. 2.3) and differentiates numerically
(backward difference over the sample period, then a first-order low-pass filter of time
constant ``dq_tau``), as the robot must.

Every torque is clipped to +/- ``u_max``.

Section snapshot (the outer loop, App. H.2.3, ``controllers.outer``). With
``params[K_SNAP_DELAY] = delay >= 0`` the first sample of a step with ``step_time >= delay -
1e-9`` copies its reading into ``state[S_SNAP_Q:]``, ``state[S_SNAP_DQ:]`` and sets
``state[S_SNAP_TAKEN]``; the Python hook ``on_step`` reads it at the next step's start and
clears the flag. The reading copied is the one the law itself uses, (qm, dqm) of
:func:`sense`: with exact sensing that is the very (q, dq) the simulator handed over (and
records, so the snapshot equals ``poincare.rollouts.section_reading`` of the recorded trajectory);
with realistic sensing it is the quantised angles and filtered numerical rates, the estimate
the robot would have. Off (``SNAP_OFF``, the default) nothing is written.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from robustwalk import layout as L
from robustwalk._linalg import cholesky, cholesky_solve, gauss_solve
from robustwalk.bezier import N_COEFF, bezier_all, phase, theta_of, theta_rate_of
from robustwalk.controllers.model import MODEL_SIZE, affine

# --- the params vector of the compiled law ---------------------------------------------------
K_KIND = 0  # 0 baseline (4 outputs), 1 rw (3 outputs + virtual compliance)
K_LAW = 1  # 0 computed torque, 1 feedforward + PD(+I)
K_SENSING = 2  # 0 exact rates, 1 quantised angles + numerical differentiation
K_THP, K_THM = 3, 4  # theta_plus, theta_minus
K_ALPHA = 5  # 4 x 6 Bezier coefficients, rows (mLS_st, LA_sw, mLS_sw, T)
N_OUT = 4
K_KP = K_ALPHA + N_OUT * N_COEFF
K_KD = K_KP + N_OUT
K_KI = K_KD + N_OUT
K_KVC = K_KI + N_OUT
K_KVD, K_QVR, K_GVC = K_KVC + 1, K_KVC + 2, K_KVC + 3
K_UMAX = K_KVC + 4
K_DQ_TAU = K_UMAX + 1
K_GLA = K_DQ_TAU + 1  # gamma_LA->mLA (2.3)
K_DT = K_GLA + 1  # the robot's sample period (s), the time step of the integral term
K_RES = K_DT + 1  # 13 encoder resolutions (rad, or m for the hip)
K_FF_N = K_RES + L.N_DETAILED
K_FF = K_FF_N + 1
FF_MAX = 101
K_MODEL = K_FF + N_OUT * FF_MAX
K_S_EXTEND = K_MODEL + MODEL_SIZE  # s up to which the outputs continue past s = 1 (1: none)
#: the outer loop's section snapshot: its delay into the step (s); < 0 (the default): off
K_SNAP_DELAY = K_S_EXTEND + 1
PARAMS_SIZE = K_SNAP_DELAY + 1
#: the value of params[K_SNAP_DELAY] that switches the snapshot off
SNAP_OFF = -1.0

# --- the state vector --------------------------------------------------------------------------
S_QPREV = 0
S_DQF = L.N_DETAILED
S_INIT = 2 * L.N_DETAILED
S_TPREV = S_INIT + 1
S_IY = S_TPREV + 1
#: the section snapshot (see vc_kernel): taken flag (1: taken this step), then the 13 q and
#: the 13 dq of the reading, in the step's own (relabelled) labels
S_SNAP_TAKEN = S_IY + N_OUT
S_SNAP_Q = S_SNAP_TAKEN + 1
S_SNAP_DQ = S_SNAP_Q + L.N_DETAILED
STATE_SIZE = S_SNAP_DQ + L.N_DETAILED

#: design coordinate (3.1) of each output row
OUTPUT_COORD = np.array([L.S_MLS_ST, L.S_LA_SW, L.S_MLS_SW, L.S_T])
OUTPUT_NAMES = ("q_mLS_st", "q_LA_sw", "q_mLS_sw", "q_T")
#: the rows of the 4 x 6 Bezier coefficients alpha, in the order of OUTPUT_NAMES
ROW_MLS_ST, ROW_LA_SW, ROW_MLS_SW, ROW_T = range(N_OUT)


@nb.njit(cache=True)
def design_state(q, dq):
    """x_s = (q_s, dq_s) (3.1) from a relabelled reading (3.27)."""
    x = np.empty(12)
    for i in range(6):
        x[i] = q[L.DESIGN_FROM_DETAILED[i]]
        x[6 + i] = dq[L.DESIGN_FROM_DETAILED[i]]
    return x


@nb.njit(cache=True)
def outputs(x, params):
    """y (4), dy (4), s, s_dot, ds/dtheta, H (4 x 6), b'' s_dot^2 (4) at design state x."""
    theta = theta_of(x[L.S_LA_ST], x[L.S_T])
    dtheta = theta_rate_of(x[6 + L.S_LA_ST], x[6 + L.S_T])
    s, dsdth = phase(theta, params[K_THP], params[K_THM])
    # past s = 1 (the swing toe has not found the ground where the gait expects it) the
    # outputs may continue along their tangent at s = 1 up to s = params[K_S_EXTEND], so that
    # the swing leg keeps the motion it had instead of stopping dead (see outputs_past_end)
    span = params[K_THM] - params[K_THP]
    s_past = (theta - params[K_THP]) / span
    extend = params[K_S_EXTEND] > 1.0 and s_past > 1.0
    s_ext = 1.0
    if extend:
        if s_past < params[K_S_EXTEND]:
            s_ext, dsdth = s_past, 1.0 / span
        else:
            s_ext, dsdth = params[K_S_EXTEND], 0.0
    sdot = dsdth * dtheta
    y = np.zeros(N_OUT)
    dy = np.zeros(N_OUT)
    H = np.zeros((N_OUT, 6))
    curv = np.zeros(N_OUT)
    for i in range(N_OUT):
        a = params[K_ALPHA + N_COEFF * i:K_ALPHA + N_COEFF * (i + 1)]
        b, db, ddb = bezier_all(a, s)
        if extend:
            b = b + db * (s_ext - 1.0)
            ddb = 0.0
        j = OUTPUT_COORD[i]
        y[i] = x[j] - b
        dy[i] = x[6 + j] - db * sdot
        H[i, j] += 1.0
        H[i, L.S_LA_ST] += db * dsdth
        H[i, L.S_T] += db * dsdth
        curv[i] = ddb * sdot * sdot
    return y, dy, s, sdot, dsdth, H, curv


@nb.njit(cache=True)
def feedforward(s, params):
    """u*(s): linear interpolation of the tabulated nominal torques."""
    n = int(params[K_FF_N])
    u = np.zeros(N_OUT)
    if n < 2:
        return u
    z = s * (n - 1)
    k = int(math.floor(z))
    if k >= n - 1:
        k = n - 2
    if k < 0:
        k = 0
    w = z - k
    for j in range(N_OUT):
        base = K_FF + FF_MAX * j
        u[j] = (1.0 - w) * params[base + k] + w * params[base + k + 1]
    return u


@nb.njit(cache=True)
def sense(t, q, dq, params, state):
    """The positions and rates the law uses: exact, or quantised and differentiated."""
    if params[K_SENSING] == 0.0:
        return q, dq
    qq = np.empty(L.N_DETAILED)
    for i in range(L.N_DETAILED):
        r = params[K_RES + i]
        qq[i] = r * math.floor(q[i] / r + 0.5) if r > 0.0 else q[i]
    if state[S_INIT] == 0.0:
        state[S_INIT] = 1.0
        state[S_TPREV] = t
        for i in range(L.N_DETAILED):
            state[S_QPREV + i] = qq[i]
            state[S_DQF + i] = dq[i]  # the robot starts from a known motion
        return qq, dq.copy()
    dt = t - state[S_TPREV]
    dqf = np.empty(L.N_DETAILED)
    if dt <= 0.0:
        for i in range(L.N_DETAILED):
            dqf[i] = state[S_DQF + i]
        return qq, dqf
    tau = params[K_DQ_TAU]
    w = dt / (tau + dt)
    for i in range(L.N_DETAILED):
        raw = (qq[i] - state[S_QPREV + i]) / dt
        state[S_DQF + i] += w * (raw - state[S_DQF + i])
        state[S_QPREV + i] = qq[i]
        dqf[i] = state[S_DQF + i]
    state[S_TPREV] = t
    return qq, dqf


@nb.njit(cache=True)
def vc_kernel(t, step_time, q, dq, switches, params, state):
    """The per-sample law of :class:`~robustwalk.controllers.baseline.Baseline` and
    :class:`~robustwalk.controllers.regular.RegularWalking` (see the module docstring)."""
    qm, dqm = sense(t, q, dq, params, state)
    snap_delay = params[K_SNAP_DELAY]
    if snap_delay >= 0.0 and state[S_SNAP_TAKEN] == 0.0 and step_time >= snap_delay - 1e-9:
        # the outer loop's section (App. H.2.3): the first sample at or after the delay; the
        # Python hook that reads it clears the flag at the next step's start
        state[S_SNAP_TAKEN] = 1.0
        for i in range(L.N_DETAILED):
            state[S_SNAP_Q + i] = qm[i]
            state[S_SNAP_DQ + i] = dqm[i]
    x = design_state(qm, dqm)
    y, dy, s, sdot, dsdth, H, curv = outputs(x, params)
    rw = params[K_KIND] == 1.0
    u = np.zeros(4)
    if rw:
        kvc = params[K_KVC] * params[K_GVC]
        u[0] = -kvc * (x[L.S_MLS_ST] - params[K_QVR]) - params[K_KVD] * x[6 + L.S_MLS_ST]
    first = 1 if rw else 0
    if params[K_LAW] == 0.0:
        Ms, f0, Bs = affine(x, params[K_MODEL:K_MODEL + MODEL_SIZE])
        chol = cholesky(Ms)  # M_s is symmetric positive definite: factor once
        Mif = cholesky_solve(chol, f0)
        MiB = np.empty((6, 4))
        for j in range(4):
            MiB[:, j] = cholesky_solve(chol, np.ascontiguousarray(Bs[:, j]))
        m = N_OUT - first
        D = np.zeros((m, m))
        r = np.zeros(m)
        for a in range(m):
            i = a + first
            v = -params[K_KP + i] * y[i] - params[K_KD + i] * dy[i]
            hf = 0.0
            hvc = 0.0
            for k in range(6):
                hf += H[i, k] * Mif[k]
                hvc += H[i, k] * MiB[k, 0]
            r[a] = v + curv[i] - hf - (hvc * u[0] if rw else 0.0)
            for b in range(m):
                hb = 0.0
                for k in range(6):
                    hb += H[i, k] * MiB[k, b + first]
                D[a, b] = hb
        sol = gauss_solve(D, r)
        for b in range(m):
            u[b + first] = sol[b]
    else:
        ff = feedforward(s, params)
        g = params[K_GLA]
        e = np.zeros(N_OUT)
        for i in range(N_OUT):
            state[S_IY + i] += y[i] * params[K_DT] if step_time > 0.0 else 0.0
            e[i] = (params[K_KP + i] * y[i] + params[K_KD + i] * dy[i]
                    + params[K_KI + i] * state[S_IY + i])
        if not rw:
            u[0] = ff[0] - e[0]
        u[1] = ff[1] + e[3] / g
        u[2] = ff[2] - e[2]
        u[3] = ff[3] - e[1] / g
    lim = params[K_UMAX]
    for j in range(4):
        if u[j] > lim:
            u[j] = lim
        elif u[j] < -lim:
            u[j] = -lim
    return u
