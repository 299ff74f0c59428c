"""The hybrid simulator: a controller sampled every 1 ms (Sec. 2.4) with zero-order hold,
the continuous dynamics integrated between samples, events located precisely, and a
trajectory record.

Integration (measured, see ``robustwalk.bench``): fixed-step RK4 for everything but the hard
stop's dampers, which are applied in closed form in a Strang splitting (``models.forces``).
The design model takes one 1 ms step per sample (its stiffest remaining mode, the stance
spring on the leg's reflected inertia, is about 55 rad/s); the detailed model takes eight
0.125 ms steps. Touchdown sets that: at 4-5 kN the friction damping (sigma_h1 + alpha_h2) F_n
on the landing toe's few kilograms is a rate of several thousand 1/s, and with 0.25 ms steps
the new stance toe bounces off and slips; 0.125 ms and 0.0625 ms agree.

Events: the design model's impact with the ground (3.12) and a swing toe hitting a riser face
are located by bisection on the step length to 1e-12 s, inside the period they occur in; the
torques stay held through an impact (they are physical motors). In the detailed model the legs
are relabelled (3.17) at the first sample that reads the swing toe's switch closed, if the
controller allows it ((3.18): s >= s_early); the touchdown instant itself is located to 1e-10 s
for the record.

Failures end the run; nothing raises out of :func:`simulate` for a physical or numerical
failure, so batches can run unattended: ``numerical`` (NaN, blow-up), ``tripping`` (swing toe
into a riser face, a scuff behind the stance toe, or a fall in a step with shin contact),
``slipping`` (design model: stance-toe force outside the friction limit; detailed model: the
stance toe slides more than ``slip_distance``), ``falling_back`` (a fall while the hip moves
backwards) and ``other`` (any other fall, or the design model's stance toe unloading).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from robustwalk import layout as L
from robustwalk import _fastloop
from robustwalk.controller import CompiledController, Controller, Sensors
from robustwalk.models import design as D
from robustwalk.models import detailed as Dm
from robustwalk.params import SAMPLE_PERIOD, MabelParams
from robustwalk.terrain import Terrain, flat

FAILURES = ("falling_back", "tripping", "slipping", "numerical", "other")


@dataclass(frozen=True)
class SimOptions:
    """Integration and failure-detection settings."""

    sample_period: float = SAMPLE_PERIOD  # s, Sec. 2.4
    design_substeps: int = 1  # RK4 steps per sample, design model
    detailed_substeps: int = 8  # RK4 steps per sample, detailed model (0.125 ms, see above)
    friction_limit: float = 1.0  # design model: |F_t / F_n| beyond this is a slip
    slip_distance: float = 0.02  # m, detailed model: stance-toe slide that counts as a slip
    min_hip_height: float = 0.5  # m above the ground under the hip: below it the robot fell
    max_torso_angle: float = 1.2  # rad, |q_T| beyond it the robot fell
    record: bool = True
    compiled: bool = True  # run CompiledController kernels in the compiled sample loop


# --------------------------------------------------------------------------------------------
# Models and their states
# --------------------------------------------------------------------------------------------

class DesignModel:
    """The simplified design model (3.1)-(3.13); symmetric nominal parameters by default."""

    name = "design"

    def __init__(self, params: MabelParams | None = None):
        self.params = params if params is not None else MabelParams().symmetric()

    def chart(self, stance: str) -> D.DesignChart:
        return D.DesignChart(L.pack(self.params, first=stance))


class DetailedModel:
    """The detailed model (3.14)-(3.26); the measured, asymmetric robot by default."""

    name = "detailed"

    def __init__(self, params: MabelParams | None = None):
        self.params = params if params is not None else MabelParams()
        self.P = L.pack(self.params, first="left")


@dataclass
class DesignState:
    """A design-model state (3.1) with its stance-toe anchor and which leg is in stance."""

    x: np.ndarray  # (12,) q_s, dq_s
    anchor: np.ndarray = field(default_factory=lambda: np.zeros(2))
    stance: str = "left"


@dataclass
class DetailedState:
    """A detailed-model state (3.14) in left/right order, bristles included (28,)."""

    x: np.ndarray
    stance: str = "left"


def design_to_detailed_state(state: DesignState, model: DesignModel) -> DetailedState:
    """(3.28): start the detailed model where the design model is."""
    chart = model.chart(state.stance)
    q_hat, dq_hat = D.to_detailed(state.x, chart, state.anchor)
    return DetailedState(Dm.from_design(q_hat, dq_hat, state.stance), state.stance)


# --------------------------------------------------------------------------------------------
# The record
# --------------------------------------------------------------------------------------------

@dataclass
class Trajectory:
    """What a run returns. Per-sample arrays are at the 1 ms controller samples."""

    model: str
    t: np.ndarray
    q: np.ndarray  # (N, 13) relabelled detailed coordinates (3.27): stance leg first
    dq: np.ndarray  # (N, 13)
    u: np.ndarray  # (N, 4) [tau_mLS_st, tau_mLA_st, tau_mLS_sw, tau_mLA_sw]
    stance: np.ndarray  # (N,) 0 = left, 1 = right in stance
    grf: np.ndarray  # (N, 4) stance toe (F_x, F_y), swing toe (F_x, F_y), world frame
    switches: np.ndarray  # (N, 4) toe_st, toe_sw, shin_st, shin_sw
    step: np.ndarray  # (N,) index of the step each sample belongs to
    events: list[dict]
    step_modes: list[str]
    step_start_times: list[float]
    outcome: str = "completed"
    failure: str | None = None
    final_state: object = None

    @property
    def steps(self) -> int:
        """Completed steps (impacts or relabellings)."""
        return len(self.step_start_times) - 1

    @property
    def duration(self) -> float:
        return float(self.t[-1]) if len(self.t) else 0.0

    @property
    def distance(self) -> float:
        """Horizontal hip travel (m)."""
        return float(self.q[-1, L.HIP_X] - self.q[0, L.HIP_X]) if len(self.t) else 0.0

    @property
    def mean_speed(self) -> float:
        return self.distance / self.duration if self.duration > 0 else 0.0

    def torso_p2p_deg(self) -> list[float]:
        """Peak-to-peak torso angle within each step (deg)."""
        out = []
        for k in range(self.steps + 1):
            sel = self.step == k
            if sel.any():
                qt = self.q[sel, L.TORSO]
                out.append(float(np.degrees(qt.max() - qt.min())))
        return out


class _Recorder:
    """Preallocated per-sample arrays, grown by doubling."""

    def __init__(self, n0: int = 4096):
        self.n = 0
        self._alloc(n0)

    def _alloc(self, size):
        self.t = np.zeros(size)
        self.q = np.zeros((size, 13))
        self.dq = np.zeros((size, 13))
        self.u = np.zeros((size, 4))
        self.stance = np.zeros(size, np.int8)
        self.grf = np.zeros((size, 4))
        self.switches = np.zeros((size, 4), bool)
        self.step = np.zeros(size, np.int32)

    def _grow(self):
        old = {k: getattr(self, k) for k in ("t", "q", "dq", "u", "stance", "grf", "switches", "step")}
        self._alloc(2 * len(self.t))
        for k, v in old.items():
            getattr(self, k)[: len(v)] = v

    def reserve(self, extra: int) -> None:
        """Room for at least ``extra`` more samples."""
        while len(self.t) < self.n + extra:
            self._grow()

    def fill_design_range(self, n_new: int, stance: str, step: int) -> None:
        """Complete the samples the compiled design loop wrote (t, q, dq, u, grf[:2])."""
        self.grf[self.n:n_new, 2:] = 0.0
        self.switches[self.n:n_new] = (True, False, False, False)
        self.fill_range(n_new, 0 if stance == "left" else 1, step)

    def fill_range(self, n_new: int, stance_code: int, step: int) -> None:
        """Complete the samples a compiled loop wrote: their stance and step labels."""
        sl = slice(self.n, n_new)
        self.stance[sl] = stance_code
        self.step[sl] = step
        self.n = n_new

    def add(self, t, q, dq, u, stance, grf, switches, step):
        if self.n == len(self.t):
            self._grow()
        i = self.n
        self.t[i] = t
        self.q[i] = q
        self.dq[i] = dq
        self.u[i] = u
        self.stance[i] = stance
        self.grf[i] = grf
        self.switches[i] = switches
        self.step[i] = step
        self.n += 1

    def arrays(self):
        n = self.n
        return dict(t=self.t[:n].copy(), q=self.q[:n].copy(), dq=self.dq[:n].copy(),
                    u=self.u[:n].copy(), stance=self.stance[:n].copy(), grf=self.grf[:n].copy(),
                    switches=self.switches[:n].copy(), step=self.step[:n].copy())


def _sample_count(max_t: float, T: float) -> int:
    """Number of whole sample periods in max_t (a float duration; unbounded if infinite)."""
    return int(math.floor(max_t / T + 1e-9)) if math.isfinite(max_t) else 2**62


def _swap_torques(u):
    return np.array([u[2], u[3], u[0], u[1]])


def _fall_check(q_hat, dq_hat, terrain: Terrain, opts: SimOptions, tripped: bool) -> str | None:
    """None if standing, else the failure category of the fall."""
    hip_clear = q_hat[L.HIP_Y] - terrain.height(q_hat[L.HIP_X])
    if hip_clear >= opts.min_hip_height and abs(q_hat[L.TORSO]) <= opts.max_torso_angle:
        return None
    if tripped:
        return "tripping"
    return "falling_back" if dq_hat[L.HIP_X] < 0.0 else "other"


# --------------------------------------------------------------------------------------------
# The runs
# --------------------------------------------------------------------------------------------

def simulate(model, controller: Controller, state, *, terrain: Terrain | None = None,
             steps: int | None = None, duration: float | None = None,
             options: SimOptions = SimOptions()) -> Trajectory:
    """Run ``controller`` on ``model`` (a :class:`DesignModel` or :class:`DetailedModel`) from
    ``state`` until ``steps`` steps are completed, ``duration`` seconds have passed, or the
    robot fails. At least one of ``steps`` and ``duration`` must be given."""
    if steps is None and duration is None:
        raise ValueError("give steps, duration or both")
    terrain = terrain if terrain is not None else flat()
    max_t = duration if duration is not None else math.inf
    max_steps = steps if steps is not None else 10**9
    if isinstance(model, DesignModel):
        run = _simulate_design
    elif isinstance(model, DetailedModel):
        run = _simulate_detailed
    else:
        raise TypeError(f"unknown model {model!r}")
    try:
        return run(model, controller, state, terrain, max_steps, max_t, options)
    except (ArithmeticError, np.linalg.LinAlgError) as exc:
        # a singular impact system or an overflow inside the compiled dynamics: a numerical
        # failure of this run, reported like any other so that batches carry on
        return _numerical_failure(model, state, exc)


def _numerical_failure(model, state, exc) -> Trajectory:
    empty = np.zeros((0, 13))
    return Trajectory(model.name, np.zeros(0), empty, empty, np.zeros((0, 4)), np.zeros(0, np.int8),
                      np.zeros((0, 4)), np.zeros((0, 4), bool), np.zeros(0, np.int32),
                      events=[{"t": None, "kind": "numerical", "error": f"{type(exc).__name__}: {exc}"}],
                      step_modes=[], step_start_times=[0.0], outcome="fell", failure="numerical",
                      final_state=state)


def _simulate_design(model: DesignModel, controller: Controller, state: DesignState,
                     terrain: Terrain, max_steps: int, max_t: float, opts: SimOptions) -> Trajectory:
    T = opts.sample_period
    xs, hs = terrain.as_arrays()
    stance = state.stance
    chart = model.chart(stance)
    x = np.array(state.x, float)
    anchor = np.array(state.anchor, float)
    rec = _Recorder()
    events: list[dict] = []
    step_starts = [0.0]
    step = 0
    k = 0
    k_end = _sample_count(max_t, T)
    failure = None
    compiled = isinstance(controller, CompiledController) and opts.compiled
    checks = np.array([opts.friction_limit, opts.min_hip_height, opts.max_torso_angle,
                       1.0 if opts.record else 0.0])
    n_sub = opts.design_substeps

    def reading(t_now):
        q_hat, dq_hat = D.relabelled_reading(x, chart.P, chart.T, chart.A, chart.c, anchor)
        return Sensors(t_now, q_hat, dq_hat, (True, False), (False, False), stance, step,
                       t_now - step_starts[-1])

    def record(t_now, sensors, u, F):
        if opts.record:
            rec.add(t_now, sensors.q, sensors.dq, u, 0 if stance == "left" else 1,
                    (F[0], F[1], 0.0, 0.0), (True, False, False, False), step)

    def force_failure(t_now, F):
        if F[1] <= 0.0:
            events.append({"t": t_now, "kind": "stance_toe_unloaded", "force": F.tolist()})
            return "other"
        if abs(F[0]) > opts.friction_limit * F[1]:
            events.append({"t": t_now, "kind": "friction_exceeded", "force": F.tolist()})
            return "slipping"
        return None

    def fall_failure(sensors):
        fell = _fall_check(sensors.q, sensors.dq, terrain, opts, False)
        if fell:
            events.append({"t": sensors.t, "kind": "fall"})
        return fell

    def finish_period(t0, u, code, elapsed):
        """Handle an event at t0 + elapsed and integrate the rest of the period (u held)."""
        nonlocal x, anchor, chart, stance, step
        while True:
            t_event = t0 + elapsed
            if code == D.EVENT_IMPACT:
                x, anchor, chart, info = D.impact_map(x, chart, anchor)
                anchor[1] = terrain.height(anchor[0])  # on the surface, not 1e-13 m off it
                impulse = info["impulse"]
                events.append({"t": t_event, "kind": "impact", "impulse": impulse.tolist(),
                               "anchor": anchor.tolist()})
                stance = "right" if stance == "left" else "left"
                u = _swap_torques(u)
                step += 1
                step_starts.append(t_event)
                if impulse[1] <= 0.0 or info["old_stance_toe_velocity"][1] < 0.0:
                    events.append({"t": t_event, "kind": "invalid_impact"})
                    return "other", t_event
                controller.on_step(reading(t_event))
                modes.append(controller.mode)
                if step >= max_steps:
                    return None, t_event
            elif code == D.EVENT_RISER:
                events.append({"t": t_event, "kind": "riser_contact"})
                return "tripping", t_event
            elif code == D.EVENT_SCUFF:
                events.append({"t": t_event, "kind": "scuff"})
                return "tripping", t_event
            elif code == D.EVENT_NUMERICAL:
                events.append({"t": t_event, "kind": "numerical"})
                return "numerical", t_event
            remaining = T - elapsed
            if remaining <= 1e-12:
                return None, t0 + T
            m = max(1, int(math.ceil(remaining / (T / n_sub) - 1e-9)))
            x, dt, code, _ = D.advance(x, u, chart.P, chart.T, chart.A, chart.c, chart.R,
                                       anchor, remaining / m, m, xs, hs)
            elapsed += dt
            if code == D.EVENT_NONE:
                return None, t0 + T

    controller.reset(reading(0.0))
    modes = [controller.mode]
    t_final = 0.0
    while failure is None and step < max_steps and k < k_end:
        t = k * T
        if compiled:
            if opts.record:
                rec.reserve(min(k_end - k, 200_000))
            reason, x, k, n_rec, u, F, code, elapsed = _fastloop.design_samples(
                type(controller).kernel, controller.params, controller.state, x, anchor,
                chart.P, chart.T, chart.A, chart.c, chart.R, xs, hs, k, step_starts[-1], T,
                n_sub, k_end, checks, rec.t, rec.q, rec.dq, rec.u, rec.grf, rec.n)
            if opts.record:
                rec.fill_design_range(n_rec, stance, step)
            t = k * T
            if reason in (_fastloop.STOP_LIMIT, _fastloop.STOP_BUFFER):
                t_final = t
                continue
            if reason == _fastloop.STOP_BAD_TORQUE:
                failure = "numerical"
                events.append({"t": t, "kind": "bad_torque"})
                break
            if reason == _fastloop.STOP_CHECK:
                failure = fall_failure(reading(t)) or force_failure(t - T, F) or "other"
                t_final = t
                break
        else:
            sensors = reading(t)
            failure = fall_failure(sensors)
            if failure:
                t_final = t
                break
            u = np.asarray(controller.torques(sensors), float)
            if u.shape != (4,) or not np.all(np.isfinite(u)):
                failure = "numerical"
                events.append({"t": t, "kind": "bad_torque"})
                break
            x_new, elapsed, code, F = D.advance(x, u, chart.P, chart.T, chart.A, chart.c,
                                                chart.R, anchor, T / n_sub, n_sub, xs, hs)
            record(t, sensors, u, F)
            x = x_new
            if code == D.EVENT_NONE:
                failure = force_failure(t, F)
                k += 1
                t_final = k * T
                continue
        failure, t_final = finish_period(t, u, code, elapsed)
        k += 1
    final = DesignState(x.copy(), anchor.copy(), stance)
    last = reading(t_final)
    record(t_final, last, np.zeros(4), np.zeros(2))
    return Trajectory("design", **rec.arrays(), events=events, step_modes=modes,
                      step_start_times=step_starts,
                      outcome="completed" if failure is None else "fell", failure=failure,
                      final_state=final)


def _simulate_detailed(model: DetailedModel, controller: Controller, state: DetailedState,
                       terrain: Terrain, max_steps: int, max_t: float, opts: SimOptions) -> Trajectory:
    T = opts.sample_period
    P = model.P
    xs, hs = terrain.as_arrays()
    edges = terrain.edge_points()
    ex = np.ascontiguousarray(edges[:, 0]) if len(edges) else np.zeros(0)
    ey = np.ascontiguousarray(edges[:, 1]) if len(edges) else np.zeros(0)
    n_sub = opts.detailed_substeps
    h = T / n_sub
    x = np.array(state.x, float)
    stance = state.stance
    rec = _Recorder()
    events: list[dict] = []
    step_starts = [0.0]
    step = 0
    k = 0
    k_end = _sample_count(max_t, T)
    failure = None
    tripped = False
    compiled = isinstance(controller, CompiledController) and opts.compiled
    checks = np.array([0.0, opts.min_hip_height, opts.max_torso_angle,
                       1.0 if opts.record else 0.0, opts.slip_distance])
    _, out = Dm.dynamics(x, np.zeros(4), P, xs, hs, ex, ey, True)

    def reading(t_now):
        q_hat, dq_hat = Dm.to_relabelled(x, stance)
        st = 0 if stance == "left" else 1
        sw = 1 - st
        toe_sw = (out[2 * st + 1] > 0.0, out[2 * sw + 1] > 0.0)
        shin_sw = (out[4 + st] > 0.0, out[4 + sw] > 0.0)
        return Sensors(t_now, q_hat, dq_hat, toe_sw, shin_sw, stance, step, t_now - step_starts[-1])

    def stance_toe_x():
        return Dm.toe_position_of(x, P, 0 if stance == "left" else 1)[0]

    def record(sensors, u_rel):
        if opts.record:
            st = 0 if stance == "left" else 1
            grf = (out[2 * st], out[2 * st + 1], out[2 * (1 - st)], out[2 * (1 - st) + 1])
            rec.add(sensors.t, sensors.q, sensors.dq, u_rel, st, grf,
                    sensors.toe_switch + sensors.shin_switch, step)

    sensors = reading(0.0)
    controller.reset(sensors)
    modes = [controller.mode]
    toe_x0 = stance_toe_x()
    while failure is None and step < max_steps and k < k_end:
        st = 0 if stance == "left" else 1
        # The compiled loop runs while the swing toe is in the air; while its switch is closed
        # and the legs are not relabelled (double support, a posture) Python asks the
        # controller each sample.
        if compiled and not sensors.toe_switch[1]:
            if opts.record:
                rec.reserve(min(k_end - k, 200_000))
            reason, x, out, k, n_rec, u_rel, touchdown, ok = _fastloop.detailed_samples(
                type(controller).kernel, controller.params, controller.state, x, out, st == 1,
                P, xs, hs, ex, ey, k, step_starts[-1], toe_x0, tripped, T, n_sub, k_end, checks,
                rec.t, rec.q, rec.dq, rec.u, rec.grf, rec.switches, rec.n)
            if opts.record:
                rec.fill_range(n_rec, st, step)
            if reason in (_fastloop.STOP_LIMIT, _fastloop.STOP_BUFFER):
                sensors = reading(k * T)
                continue
            if reason == _fastloop.STOP_BAD_TORQUE:
                failure = "numerical"
                events.append({"t": k * T, "kind": "bad_torque"})
                break
        else:
            u_rel = np.asarray(controller.torques(sensors), float)
            if u_rel.shape != (4,) or not np.all(np.isfinite(u_rel)):
                failure = "numerical"
                events.append({"t": k * T, "kind": "bad_torque"})
                break
            record(sensors, u_rel)
            u = u_rel if st == 0 else _swap_torques(u_rel)
            x, out, touchdown, ok = Dm.advance(x, u, P, xs, hs, ex, ey, h, n_sub, 1 - st)
            k += 1
        # the period that started at (k - 1) T has been integrated
        t = k * T
        if not ok:
            failure = "numerical"
            events.append({"t": t - T, "kind": "numerical"})
            break
        if touchdown >= 0.0:
            events.append({"t": t - T + touchdown, "kind": "touchdown"})
        sensors = reading(t)
        if sensors.shin_switch[1] or sensors.shin_switch[0]:
            if not tripped:
                events.append({"t": t, "kind": "shin_contact"})
            tripped = True
        if sensors.toe_switch[1] and controller.allow_relabel(sensors):
            stance = "right" if stance == "left" else "left"
            step += 1
            step_starts.append(t)
            events.append({"t": t, "kind": "relabel"})
            tripped = False
            sensors = reading(t)
            toe_x0 = stance_toe_x()
            controller.on_step(sensors)
            modes.append(controller.mode)
            if step >= max_steps:
                break
        if abs(stance_toe_x() - toe_x0) > opts.slip_distance:
            failure = "slipping"
            events.append({"t": t, "kind": "slip"})
            break
        fell = _fall_check(sensors.q, sensors.dq, terrain, opts, tripped)
        if fell:
            failure = fell
            events.append({"t": t, "kind": "fall"})
            break
    record(sensors, np.zeros(4))
    return Trajectory("detailed", **rec.arrays(), events=events, step_modes=modes,
                      step_start_times=step_starts,
                      outcome="completed" if failure is None else "fell", failure=failure,
                      final_state=DetailedState(x.copy(), stance))
