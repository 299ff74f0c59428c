"""The compiled per-sample rules of the simulator, and the compiled stretches of its sample loop.

One sample of either model is always the same sequence: read the sensors, ask the controller
for torques, record, integrate one period with the torques held, then *detect* what happened
during the period. Detection is a bit set (``HAND_*``): something Python must decide about.
The compiled stretches (:func:`design_samples`, :func:`detailed_samples`) run samples for a
:class:`~robustwalk.controllers.interface.CompiledController` until a detection, the end of the
stretch or
a full record buffer; the Python path of :mod:`robustwalk.simulator` runs one sample at a time
through the *same* period-and-detect functions (:func:`design_period`, :func:`detailed_period`),
so the two paths integrate, record and detect identically, and everything they hand back is
decided by the same Python code.

The detections are conservative: a bit is set whenever the driver might act on it, never
decided here (compiled code detects and hands back, Python decides).

The stretches call a controller's kernel. Passed as an argument, a numba function makes its
caller's type depend on that very function object, so numba compiles the caller again in every
process (about 20 s) and cannot cache it. Instead :func:`stretches_for` binds the kernel as a
global of a copy of :func:`design_samples` / :func:`detailed_samples`, named for the kernel,
and compiles that copy with the cache on: once per installation and kernel
(``robustwalk.jitcache`` keys it by the code of this module and of the kernel's module).
"""

from __future__ import annotations

import math
import types
from functools import lru_cache

import numba as nb
import numpy as np

from robustwalk import layout as L
from robustwalk.models import design as D
from robustwalk.models import detailed as Dm
from robustwalk.cache import is_ours
from robustwalk.jitcache import DEPENDS_ATTRIBUTE
from robustwalk.terrain import height_at

# why a compiled stretch stopped
STOP_LIMIT, STOP_DETECT, STOP_BUFFER, STOP_BAD_TORQUE = 0, 1, 2, 3

# detections of one period (bit set)
HAND_NUMERICAL = 1  # a non-finite or exploding state
HAND_TOUCHDOWN = 2  # the swing toe reached the ground (detailed: touchdown located; design:
#                     any crossing of the switching surface (3.12): impact, riser or scuff)
HAND_SHIN_0 = 4  # the shin switch of leg block 0 (left) closed during the period
HAND_STEP = 8  # the swing toe is down, and it landed satisfying the step rule (:func:`is_step`)
HAND_SLIP = 16  # the stance toe slid beyond the slip distance with its bristles saturated
HAND_FALL = 32  # hip too low over the ground or torso beyond its limit
HAND_FORCE = 64  # design model: stance-toe force at the period's start unloaded or outside friction
HAND_SHIN_1 = 128  # the shin switch of leg block 1 (right) closed during the period
HAND_SHIN_BLOCKED = 256  # the shins' contact impulse in this step reached the trip impulse

# layout of the ``limits`` vector built by the simulator from SimOptions
LIM_MIN_HIP, LIM_MAX_TORSO, LIM_SLIP_DISTANCE, LIM_SLIP_BRISTLE = 0, 1, 2, 3
LIM_MIN_STEP_TIME, LIM_MIN_SWING_TRAVEL, LIM_FRICTION, LIM_RECORD = 4, 5, 6, 7
LIM_MAX_STANCE_FLIGHT, LIM_TRIP_IMPULSE, LIM_MIN_NORMAL = 8, 9, 10
N_LIMITS = 11

# layout of the detailed model's per-step ``track`` vector (see :func:`detailed_period`)
TRK_TOE_X0 = 0  # stance toe x when the step began or it last landed (the slip reference)
TRK_SWING_X0 = 1  # swing toe x when the step began (the step rule's swing travel)
TRK_STANCE_CONTACT = 2  # last sample instant the stance toe's switch was closed
TRK_LANDING = 3  # 1 while the swing toe is down after a landing that satisfied the step rule
TRK_SHIN_IMPULSE = 4  # N s of riser corners on the shins in this step (sampled each period)
N_TRACK = 5


# --------------------------------------------------------------------------------------------
# The per-sample rules, shared by both models and both paths
# --------------------------------------------------------------------------------------------

@nb.njit(cache=True)
def is_step(swing_x, stance_x, swing_x0, step_time, stance_flight, limits):
    """The step rule, added to (3.18)'s switching surface: a swing toe on the ground ends the
    step only if it is ahead of the stance toe, the step has lasted at least the minimum step
    time, the swing toe has travelled forward at least the minimum swing travel since the step
    began, and the stance toe is still a stance toe: on the ground, or off it (for
    ``stance_flight`` seconds) no longer than the maximum stance flight, a bounce of the
    compliant ground, so that support passes from one toe to the other. (3.18)'s own ``s >=
    s_early`` is the controller's
    ``allow_relabel``."""
    return (swing_x > stance_x and step_time >= limits[LIM_MIN_STEP_TIME]
            and swing_x - swing_x0 >= limits[LIM_MIN_SWING_TRAVEL]
            and stance_flight <= limits[LIM_MAX_STANCE_FLIGHT])


@nb.njit(cache=True)
def has_fallen(q_hat, xs, hs, limits):
    """The hip below the minimum height over the ground under it, or the torso past its limit."""
    hip_clear = q_hat[L.HIP_Y] - height_at(xs, hs, q_hat[L.HIP_X])
    return hip_clear < limits[LIM_MIN_HIP] or abs(q_hat[L.TORSO]) > limits[LIM_MAX_TORSO]


@nb.njit(cache=True)
def force_outside_cone(F, limits):
    """Design model: the pinned stance toe unloaded (F_n at or below the limit, 0 N unless a
    reflex design looks through the post-impact transient) or |F_t| beyond the friction limit
    times F_n (the pin would slide)."""
    return F[1] <= limits[LIM_MIN_NORMAL] or (F[1] > 0.0
                                              and abs(F[0]) > limits[LIM_FRICTION] * F[1])


@nb.njit(cache=True)
def swap_torques(u_rel, stance_right):
    """Torques in the model's own order from the relabelled order (3.27) (stance leg first)."""
    u = np.empty(4)
    if stance_right:
        u[0], u[1], u[2], u[3] = u_rel[2], u_rel[3], u_rel[0], u_rel[1]
    else:
        u[0], u[1], u[2], u[3] = u_rel[0], u_rel[1], u_rel[2], u_rel[3]
    return u


#: the controller kernel the stretch templates call; each compiled copy binds its own
#: (:func:`stretches_for`)
kernel = None


# --------------------------------------------------------------------------------------------
# Design model
# --------------------------------------------------------------------------------------------

@nb.njit(cache=True)
def design_period(x, u, P, T, A, c, R, anchor, h, n_sub, xs, hs, takeoff, limits, at_sample):
    """Integrate up to n_sub steps of h with u held (``models.design.advance_from``, with the
    step's takeoff tread ``takeoff``, updated in place) and detect.

    Returns (x, elapsed, event code, stance-toe force at the start, detections, reading at
    the end). On an event the state is the event state and the rest of the period is
    Python's to integrate. The force is checked only for a segment that starts at a sample
    (``at_sample``), where it is the force the controller's reading saw; the fall only at the
    end of a whole segment, from its reading (3.28), which is returned for the next sample."""
    x_new, elapsed, code, F = D.advance_from(x, u, P, T, A, c, R, anchor, h, n_sub, xs, hs,
                                             takeoff)
    q_hat, dq_hat = D.relabelled_reading(x_new, P, T, A, c, anchor)
    if code == D.EVENT_NUMERICAL:
        return x_new, elapsed, code, F, HAND_NUMERICAL, q_hat, dq_hat
    flags = 0
    if code != D.EVENT_NONE:
        flags |= HAND_TOUCHDOWN
    if at_sample and force_outside_cone(F, limits):
        flags |= HAND_FORCE
    if code == D.EVENT_NONE and has_fallen(q_hat, xs, hs, limits):
        flags |= HAND_FALL
    return x_new, elapsed, code, F, flags, q_hat, dq_hat


def design_samples(cparams, cstate, x, anchor, P, T, A, c, R, xs, hs, takeoff,
                   k, k_stop, step_start, Ts, n_sub, limits,
                   rec_t, rec_q, rec_dq, rec_u, rec_grf, n_rec):
    """Run design-model samples k, k+1, ... below k_stop until a detection, the torques from
    ``kernel`` (bound by :func:`stretches_for`; this template is never compiled itself).

    Returns (reason, x, k, n_rec, u, F, event code, elapsed, detections). On STOP_DETECT the
    period that started at (k - 1) Ts has been integrated up to ``elapsed`` (its end unless an
    event stopped it, see :func:`design_period`); on STOP_BAD_TORQUE sample k gave torques
    that are not finite and nothing of it was recorded."""
    sw = np.zeros(4)
    sw[0] = 1.0
    h = Ts / n_sub
    u = np.zeros(4)
    F = np.zeros(2)
    record = limits[LIM_RECORD] != 0.0
    # the sensors' reading of x (each period returns the reading of the state it ends in)
    q_hat, dq_hat = D.relabelled_reading(x, P, T, A, c, anchor)
    while k < k_stop:
        if record and n_rec >= rec_t.shape[0]:
            return STOP_BUFFER, x, k, n_rec, u, F, 0, 0.0, 0
        t = k * Ts
        u = kernel(t, t - step_start, q_hat, dq_hat, sw, cparams, cstate)
        for v in u:
            if not math.isfinite(v):
                return STOP_BAD_TORQUE, x, k, n_rec, u, F, 0, 0.0, 0
        x_new, elapsed, code, F, flags, q_next, dq_next = design_period(
            x, u, P, T, A, c, R, anchor, h, n_sub, xs, hs, takeoff, limits, True)
        if record:
            rec_t[n_rec] = t
            rec_q[n_rec] = q_hat
            rec_dq[n_rec] = dq_hat
            rec_u[n_rec] = u
            rec_grf[n_rec, 0] = F[0]
            rec_grf[n_rec, 1] = F[1]
            n_rec += 1
        k += 1
        if flags != 0:
            return STOP_DETECT, x_new, k, n_rec, u, F, code, elapsed, flags
        x = x_new
        q_hat, dq_hat = q_next, dq_next
    return STOP_LIMIT, x, k, n_rec, u, F, 0, 0.0, 0



# --------------------------------------------------------------------------------------------
# Detailed model
# --------------------------------------------------------------------------------------------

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
def detailed_switches(out, stance_right):
    """The contact switches [toe_st, toe_sw, shin_st, shin_sw] (Fig. 2.8) as 0/1 floats: a toe
    switch is closed while its toe's normal force is positive, a shin switch while a riser
    corner presses on the shin."""
    st = 1 if stance_right else 0
    sw = 1 - st
    s = np.zeros(4)
    s[0] = 1.0 if out[2 * st + 1] > 0.0 else 0.0
    s[1] = 1.0 if out[2 * sw + 1] > 0.0 else 0.0
    s[2] = 1.0 if out[4 + st] > 0.0 else 0.0
    s[3] = 1.0 if out[4 + sw] > 0.0 else 0.0
    return s


@nb.njit(cache=True)
def detailed_period(x, out, u_rel, stance_right, P, xs, hs, ex, ey, h, n_sub, t_end,
                    step_start, track, limits):
    """Integrate one period ending at t_end with the relabelled torques u_rel held
    (``models.detailed.advance``, watching the swing toe's touchdown) and detect what
    happened in it. ``track`` (updated in place, see ``TRK_*``) follows the step: where its
    toes were when it began, when the stance toe was last on the ground, and whether the
    swing toe's present contact began with a landing that satisfies the step rule
    (:func:`is_step`, judged at the landing: a toe that lands behind the stance toe does not
    become a step when the stance toe later moves behind it).

    Detections: a touchdown; a shin switch closing; the shins' contact impulse in the step
    (the force at each period's end times the period) reaching the trip impulse; the swing toe down
    after a landing that
    satisfied the step rule; the slip test of (3.24)-(3.26) -- the stance toe has slid more
    than the slip distance on the ground (since the step began, or since it last landed if it
    left the ground in the step) and its bristle deflection d is saturated,
    |d| >= the given fraction of alpha_h0/sigma_h0, the value (3.25) settles to while sliding
    (dd/dt = 0), which a toe that moved without sliding (lifted and set down) does not have;
    a fall. Returns (x, out, touchdown time in the period or -1, detections)."""
    st = 1 if stance_right else 0
    sw = 1 - st
    u = swap_torques(u_rel, stance_right)
    x_new, out_new, touchdown, ok = Dm.advance(x, u, P, xs, hs, ex, ey, h, n_sub, sw)
    if not ok:
        return x_new, out_new, touchdown, HAND_NUMERICAL
    flags = 0
    if touchdown >= 0.0:
        flags |= HAND_TOUCHDOWN
    if out_new[4] > 0.0 and not out[4] > 0.0:
        flags |= HAND_SHIN_0
    if out_new[5] > 0.0 and not out[5] > 0.0:
        flags |= HAND_SHIN_1
    shin_force = out_new[4] + out_new[5]
    if shin_force > 0.0:
        before = track[TRK_SHIN_IMPULSE]
        track[TRK_SHIN_IMPULSE] = before + shin_force * h * n_sub
        if before < limits[LIM_TRIP_IMPULSE] <= track[TRK_SHIN_IMPULSE]:
            flags |= HAND_SHIN_BLOCKED
    stance_x = Dm.toe_position_of(x_new, P, st)[0]
    if out_new[2 * st + 1] > 0.0:
        track[TRK_STANCE_CONTACT] = t_end
        if not out[2 * st + 1] > 0.0:
            # the stance toe lands again (it had bounced or been lifted): a slide is
            # measured on the ground, from here
            track[TRK_TOE_X0] = stance_x
    if out_new[2 * sw + 1] > 0.0:
        if not out[2 * sw + 1] > 0.0:  # the swing toe has just landed
            swing_x = Dm.toe_position_of(x_new, P, sw)[0]
            ok_step = is_step(swing_x, stance_x, track[TRK_SWING_X0], t_end - step_start,
                              t_end - track[TRK_STANCE_CONTACT], limits)
            track[TRK_LANDING] = 1.0 if ok_step else 0.0
        if track[TRK_LANDING] != 0.0:
            flags |= HAND_STEP
    else:
        track[TRK_LANDING] = 0.0
    if (abs(stance_x - track[TRK_TOE_X0]) > limits[LIM_SLIP_DISTANCE]
            and abs(x_new[2 * L.N_DETAILED + st]) >= limits[LIM_SLIP_BRISTLE]):
        flags |= HAND_SLIP
    q_hat, _ = detailed_reading(x_new, stance_right)
    if has_fallen(q_hat, xs, hs, limits):
        flags |= HAND_FALL
    return x_new, out_new, touchdown, flags


def detailed_samples(cparams, cstate, x, out, stance_right, P, xs, hs, ex, ey,
                     k, k_stop, step_start, track, Ts, n_sub, limits,
                     rec_t, rec_q, rec_dq, rec_u, rec_grf, rec_sw, n_rec):
    """Run detailed-model samples k, k+1, ... below k_stop until a detection, the torques
    from ``kernel`` (bound by :func:`stretches_for`; this template is never compiled itself).

    Returns (reason, x, out, k, n_rec, touchdown time in the last period or -1, detections);
    on STOP_BAD_TORQUE sample k gave torques that are not finite and nothing of it was
    recorded."""
    h = Ts / n_sub
    st = 1 if stance_right else 0
    sw = 1 - st
    record = limits[LIM_RECORD] != 0.0
    while k < k_stop:
        if record and n_rec >= rec_t.shape[0]:
            return STOP_BUFFER, x, out, k, n_rec, -1.0, 0
        t = k * Ts
        q_hat, dq_hat = detailed_reading(x, stance_right)
        switches = detailed_switches(out, stance_right)
        u_rel = kernel(t, t - step_start, q_hat, dq_hat, switches, cparams, cstate)
        for v in u_rel:
            if not math.isfinite(v):
                return STOP_BAD_TORQUE, x, out, k, n_rec, -1.0, 0
        if record:
            rec_t[n_rec] = t
            rec_q[n_rec] = q_hat
            rec_dq[n_rec] = dq_hat
            rec_u[n_rec] = u_rel
            rec_grf[n_rec, 0] = out[2 * st]
            rec_grf[n_rec, 1] = out[2 * st + 1]
            rec_grf[n_rec, 2] = out[2 * sw]
            rec_grf[n_rec, 3] = out[2 * sw + 1]
            for i in range(4):
                rec_sw[n_rec, i] = switches[i] != 0.0
            n_rec += 1
        k += 1
        x, out, touchdown, flags = detailed_period(x, out, u_rel, stance_right, P, xs, hs, ex,
                                                   ey, h, n_sub, k * Ts, step_start, track,
                                                   limits)
        if flags != 0:
            return STOP_DETECT, x, out, k, n_rec, touchdown, flags
    return STOP_LIMIT, x, out, k, n_rec, -1.0, 0



# --------------------------------------------------------------------------------------------
# The stretches of one controller kernel
# --------------------------------------------------------------------------------------------

def _bind_kernel(template, kernel):
    """A copy of ``template`` whose global ``kernel`` is ``kernel``, named for it (numba's
    cache files are named by the function's qualified name), compiled on first call; cached
    on disk when the kernel is one of ours (a kernel from elsewhere, e.g. a notebook, has no
    source stamp we can vouch for)."""
    py_kernel = kernel.py_func
    name = (f"{template.__name__}__{py_kernel.__module__.replace('.', '_')}_"
            f"{py_kernel.__qualname__.replace('.', '_').replace('<', '').replace('>', '')}")
    scope = dict(template.__globals__)
    scope["kernel"] = kernel
    code = template.__code__.replace(co_name=name, co_qualname=name)
    fn = types.FunctionType(code, scope, name, template.__defaults__)
    fn.__qualname__ = name
    fn.__module__ = template.__module__
    fn.__doc__ = template.__doc__
    setattr(fn, DEPENDS_ATTRIBUTE, (py_kernel.__module__,))
    return nb.njit(cache=is_ours(py_kernel.__module__))(fn)


@lru_cache(maxsize=None)
def stretches_for(kernel):
    """The compiled (design, detailed) sample stretches for controller ``kernel`` (an
    ``@numba.njit`` function ``kernel(t, step_time, q, dq, switches, params, state) -> u``):
    :func:`design_samples` and :func:`detailed_samples` with it bound."""
    return _bind_kernel(design_samples, kernel), _bind_kernel(detailed_samples, kernel)
