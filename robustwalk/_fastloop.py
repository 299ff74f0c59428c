"""Compiled stretches of the simulator's sample loop for :class:`~robustwalk.controller.CompiledController`.

Each function runs whole sample periods (read sensors, call the controller's kernel, record,
integrate, check) until something needs Python: an event inside a period, a failure check
that fires, the end of the run, or a full record buffer. The simulator then handles that
period with the same code it uses for any controller, so both paths produce the same run.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from robustwalk import layout as L
from robustwalk.models import design as D
from robustwalk.models import detailed as Dm
from robustwalk.terrain import height_at

STOP_LIMIT, STOP_EVENT, STOP_CHECK, STOP_BUFFER, STOP_BAD_TORQUE = 0, 1, 2, 3, 4


@nb.njit(cache=True)
def design_samples(kernel, cparams, cstate, x, anchor, P, T, A, c, R, xs, hs,
                   k, step_start, Ts, n_sub, k_stop, checks,
                   rec_t, rec_q, rec_dq, rec_u, rec_grf, n_rec):
    """Run design-model periods k, k+1, ... up to k_stop (exclusive).

    ``checks`` = [friction_limit, min_hip_height, max_torso_angle, record (0/1)].
    Returns (reason, x, k, n_rec, u of the stopping period, force at its start, event code,
    elapsed time in that period). On STOP_EVENT the period's state ``x`` is the event state.
    """
    sw = np.zeros(4)
    sw[0] = 1.0
    h = Ts / n_sub
    u = np.zeros(4)
    F = np.zeros(2)
    while k < k_stop:
        if checks[3] != 0.0 and n_rec >= rec_t.shape[0]:
            return STOP_BUFFER, x, k, n_rec, u, F, 0, 0.0
        t = k * Ts
        q_hat, dq_hat = D.relabelled_reading(x, P, T, A, c, anchor)
        hip_clear = q_hat[L.HIP_Y] - height_at(xs, hs, q_hat[L.HIP_X])
        if hip_clear < checks[1] or abs(q_hat[L.TORSO]) > checks[2]:
            return STOP_CHECK, x, k, n_rec, u, F, 0, 0.0
        u = kernel(t, t - step_start, q_hat, dq_hat, sw, cparams, cstate)
        for v in u:
            if not math.isfinite(v):
                return STOP_BAD_TORQUE, x, k, n_rec, u, F, 0, 0.0
        x_new, elapsed, code, F = D.advance(x, u, P, T, A, c, R, anchor, h, n_sub, xs, hs)
        if checks[3] != 0.0:
            rec_t[n_rec] = t
            rec_q[n_rec] = q_hat
            rec_dq[n_rec] = dq_hat
            rec_u[n_rec] = u
            rec_grf[n_rec, 0] = F[0]
            rec_grf[n_rec, 1] = F[1]
            n_rec += 1
        if code != D.EVENT_NONE:
            return STOP_EVENT, x_new, k, n_rec, u, F, code, elapsed
        if F[1] <= 0.0 or abs(F[0]) > checks[0] * F[1]:
            return STOP_CHECK, x_new, k + 1, n_rec, u, F, 0, Ts
        x = x_new
        k += 1
    return STOP_LIMIT, x, k, n_rec, u, F, 0, 0.0
