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


def _tolerant_cache_save(dispatcher):
    """numba pickles the whole cache index when it adds an overload; keys of overloads loaded
    from disk that take a first-class function (the controller kernel) hold dispatcher types
    whose weak references died with the process that wrote them, and pickling them raises
    ReferenceError. Such an overload is then simply not cached (compiled again next time)."""
    cache = getattr(dispatcher, "_cache", None)
    if cache is None or not hasattr(cache, "save_overload"):
        return
    save = cache.save_overload

    def save_overload(sig, data):
        try:
            save(sig, data)
        except ReferenceError:
            pass

    cache.save_overload = save_overload


_tolerant_cache_save(design_samples)


@nb.njit(cache=True)
def detailed_reading(x, stance_right):
    """Relabelled coordinates (3.27) of a detailed state: stance leg first."""
    n = L.N_DETAILED
    q = x[:n].copy()
    dq = x[n:2 * n].copy()
    if stance_right:
        for v in (q, dq):
            for i in range(L.LEG_BLOCK):
                a = v[i]
                v[i] = v[L.LEG_BLOCK + i]
                v[L.LEG_BLOCK + i] = a
    return q, dq


@nb.njit(cache=True)
def detailed_samples(kernel, cparams, cstate, x, out, stance_right, P, xs, hs, ex, ey,
                     k, step_start, toe_x0, tripped, Ts, n_sub, k_stop, checks,
                     rec_t, rec_q, rec_dq, rec_u, rec_grf, rec_sw, n_rec):
    """Run detailed-model periods k, k+1, ... up to k_stop (exclusive).

    Each period: read the sensors, call the kernel, record, integrate. After a period the loop
    hands back to Python (STOP_EVENT) if anything there needs it: a touchdown to record, a
    first shin contact, the swing toe switch closed (relabelling is the controller's call),
    a slide of the stance toe beyond ``checks[4]``, a fall, or a numerical failure.
    ``checks`` = [unused, min_hip_height, max_torso_angle, record (0/1), slip_distance].
    Returns (reason, x, out, k, n_rec, u of the last period, touchdown time or -1, ok).
    """
    h = Ts / n_sub
    st = 1 if stance_right else 0
    sw = 1 - st
    sensor_sw = np.zeros(4)
    u = np.zeros(4)
    while k < k_stop:
        if checks[3] != 0.0 and n_rec >= rec_t.shape[0]:
            return STOP_BUFFER, x, out, k, n_rec, u, -1.0, True
        t = k * Ts
        q_hat, dq_hat = detailed_reading(x, stance_right)
        sensor_sw[0] = 1.0 if out[2 * st + 1] > 0.0 else 0.0
        sensor_sw[1] = 1.0 if out[2 * sw + 1] > 0.0 else 0.0
        sensor_sw[2] = 1.0 if out[4 + st] > 0.0 else 0.0
        sensor_sw[3] = 1.0 if out[4 + sw] > 0.0 else 0.0
        u_rel = kernel(t, t - step_start, q_hat, dq_hat, sensor_sw, cparams, cstate)
        for v in u_rel:
            if not math.isfinite(v):
                return STOP_BAD_TORQUE, x, out, k, n_rec, u_rel, -1.0, True
        if stance_right:
            u[0], u[1], u[2], u[3] = u_rel[2], u_rel[3], u_rel[0], u_rel[1]
        else:
            u[0], u[1], u[2], u[3] = u_rel[0], u_rel[1], u_rel[2], u_rel[3]
        if checks[3] != 0.0:
            rec_t[n_rec] = t
            rec_q[n_rec] = q_hat
            rec_dq[n_rec] = dq_hat
            rec_u[n_rec] = u_rel
            rec_grf[n_rec, 0] = out[2 * st]
            rec_grf[n_rec, 1] = out[2 * st + 1]
            rec_grf[n_rec, 2] = out[2 * sw]
            rec_grf[n_rec, 3] = out[2 * sw + 1]
            for i in range(4):
                rec_sw[n_rec, i] = sensor_sw[i] != 0.0
            n_rec += 1
        x, out, touchdown, ok = Dm.advance(x, u, P, xs, hs, ex, ey, h, n_sub, sw)
        k += 1
        if not ok:
            return STOP_EVENT, x, out, k, n_rec, u_rel, touchdown, False
        shin = out[4] > 0.0 or out[5] > 0.0
        toe_x = Dm.toe_position_of(x, P, st)[0]
        q_hat, dq_hat = detailed_reading(x, stance_right)
        hip_clear = q_hat[L.HIP_Y] - height_at(xs, hs, q_hat[L.HIP_X])
        if (touchdown >= 0.0 or (shin and not tripped) or out[2 * sw + 1] > 0.0
                or abs(toe_x - toe_x0) > checks[4] or hip_clear < checks[1]
                or abs(q_hat[L.TORSO]) > checks[2]):
            return STOP_EVENT, x, out, k, n_rec, u_rel, touchdown, True
    return STOP_LIMIT, x, out, k, n_rec, u_rel, -1.0, True


_tolerant_cache_save(detailed_samples)
