"""The driver: one loop for both models (:func:`simulate`). Every sample: read the sensors,
ask the controller, record, integrate one period with the torques held, detect; what was
detected is decided here, in the documented order, with the model's own events decided by its
adapter (:meth:`robustwalk.simulator.adapters.ModelAdapter.handle_events`)."""
from __future__ import annotations

import math

import numpy as np

from robustwalk import _fastloop as F
from robustwalk import layout as L
from robustwalk.controllers.interface import CompiledController, Controller, Sensors
from robustwalk.simulator.adapters import Detection, Handled, adapter_for
from robustwalk.simulator.options import SimOptions
from robustwalk.simulator.outcomes import Outcome, failure_cause
from robustwalk.simulator.trajectory import Recorder, Trajectory
from robustwalk.terrain import Terrain, flat


def _sample_count(max_t: float, T: float) -> int:
    """Number of whole sample periods in max_t (a float duration; unbounded if infinite)."""
    return int(math.floor(max_t / T + 1e-9)) if math.isfinite(max_t) else 2**62


def _first_sample_at_or_after(t: float, T: float) -> int:
    """Index of the first sample instant k T >= t (unbounded if t is infinite)."""
    return int(math.ceil(t / T - 1e-9)) if math.isfinite(t) else 2**62


def simulate(model, controller: Controller, state, *, terrain: Terrain | None = None,
             steps: int | None = None, duration: float | None = None,
             options: SimOptions = SimOptions(), progress=None,
             after_last_step: float = 0.0) -> Trajectory:
    """Run ``controller`` on ``model`` (a :class:`DesignModel` or :class:`DetailedModel`) from
    ``state`` until ``steps`` steps are completed, ``duration`` seconds have passed, or the
    robot fails (see the module docstring for steps, events and failure causes). At least one
    of ``steps`` and ``duration`` must be given; with ``steps``, a step longer than
    ``options.stall_time`` ends the run ``stalled``. ``after_last_step`` (s) walks on that long
    after the last requested step begins, so that a reading some time into it is recorded (the
    run's last record is the first sample at or after it). ``progress``, if given, is called
    with the number of completed steps each time a step begins (for progress bars)."""
    if steps is None and duration is None:
        raise ValueError("give steps, duration or both")
    if not (math.isfinite(after_last_step) and after_last_step >= 0.0):
        raise ValueError(f"after_last_step must be a finite number >= 0, not {after_last_step!r}")
    terrain = terrain if terrain is not None else flat()
    adapter = adapter_for(model, state, terrain, options)  # TypeError for an unknown model
    return _Run(model.name, adapter, controller, terrain, steps, duration, options,
                progress, after_last_step).run()


class _End(Exception):
    """The requested steps are done."""


class _Run:
    """One run of the driver loop; the decisions on what the adapters detect."""

    def __init__(self, name, adapter, controller, terrain, steps, duration, opts, progress,
                 after_last_step=0.0):
        self.name = name
        self.after_last_step = after_last_step
        self.ad = adapter
        self.ctrl = controller
        self.terrain = terrain
        self.opts = opts
        self.T = opts.sample_period
        self.max_steps = steps
        self.k_end = _sample_count(duration if duration is not None else math.inf, self.T)
        # with steps requested, a step may last at most stall_time: the run lasts at most
        # steps * stall_time
        self.stall_time = opts.stall_time if steps is not None else math.inf
        self.progress = progress
        self.compiled = isinstance(controller, CompiledController) and opts.compiled
        self.record = opts.record
        self.rec = Recorder()
        self.events: list[dict] = []
        self.step = 0
        self.step_starts = [0.0]
        self.modes: list[str] = []
        self.states: list = []
        self.readings: list[Sensors] = []
        self.mode = None
        self.t_now = 0.0  # the time of the adapter's state
        self.blew_up = False  # the integration gave a state that is not finite

    # -- bookkeeping -----------------------------------------------------------------------
    def reading(self, t) -> Sensors:
        return self.ad.reading(t, self.step, t - self.step_starts[-1])

    def note_mode(self, t) -> None:
        """Record a change of the controller's mode (after any call into the controller)."""
        mode = self.ctrl.mode
        if mode != self.mode:
            self.events.append({"t": t, "kind": "mode", "mode": mode, "previous": self.mode})
            self.mode = mode

    def notify(self, sensors: Sensors, kind: str) -> None:
        self.ctrl.on_event(sensors, kind)
        self.note_mode(sensors.t)

    def terminal(self, t, kind, **info) -> None:
        self.events.append({"t": t, "kind": kind, "terminal": True, **info})

    def begin_step(self, t) -> None:
        """A new step begins at t (the legs have been relabelled): tell the controller and
        record the step's start."""
        self.step += 1
        self.step_starts.append(t)
        self.events.append({"t": t, "kind": "relabel"})
        self.ad.begin_step(t)
        sensors = self.reading(t)
        self.notify(sensors, "relabel")
        self.ctrl.on_step(sensors)
        self.note_mode(t)
        self.modes.append(self.ctrl.mode)
        self.states.append(self.ad.state())
        self.readings.append(sensors)
        if self.progress is not None:
            self.progress(self.step)
        if self.max_steps is not None and self.step >= self.max_steps:
            if self.after_last_step == 0.0 or self.step > self.max_steps:
                raise _End
            # walk on into the last step: the loop stops at this sample, recorded last
            self.k_end = min(self.k_end,
                             _first_sample_at_or_after(t + self.after_last_step, self.T))

    # -- the loop ----------------------------------------------------------------------------
    def run(self) -> Trajectory:
        ad, ctrl, T = self.ad, self.ctrl, self.T
        sensors = self.reading(0.0)
        ctrl.reset(sensors)
        self.mode = ctrl.mode
        self.modes.append(ctrl.mode)
        self.states.append(ad.state())
        self.readings.append(sensors)
        ad.begin_step(0.0)
        k = 0
        try:
            while True:
                k_stall = _first_sample_at_or_after(self.step_starts[-1] + self.stall_time, T)
                if k >= k_stall:
                    self.terminal(k * T, "stalled", step_time=k * T - self.step_starts[-1])
                    break
                if k >= self.k_end:
                    break
                k_wake = self.wake_sample(k)
                if k_wake == k:  # the controller asked to look at this sample's reading
                    ctrl.wake_time = None
                    self.notify(self.reading(k * T), "wake")
                    k_wake = self.wake_sample(k)
                if self.compiled:
                    reason, k, det = ad.compiled_stretch(ctrl, k,
                                                         min(self.k_end, k_stall, k_wake),
                                                         self.step, self.step_starts[-1],
                                                         self.rec, self.record)
                    self.t_now = k * T
                    if reason == F.STOP_BAD_TORQUE:
                        self.terminal(k * T, "bad_torque")
                        break
                    if reason != F.STOP_DETECT:
                        continue
                else:
                    t = k * T
                    sensors = self.reading(t)
                    u = np.asarray(ctrl.torques(sensors), float)
                    self.note_mode(t)
                    if u.shape != (4,) or not np.all(np.isfinite(u)):
                        self.terminal(t, "bad_torque")
                        break
                    det = ad.python_sample(sensors, u, k, self.step_starts[-1], self.step,
                                           self.rec, self.record)
                    k += 1
                if self.decide(det):
                    break
        except _End:
            pass
        except (ArithmeticError, np.linalg.LinAlgError) as exc:
            # a singular impact system or an overflow: a numerical failure of this run,
            # reported like any other so that batches carry on
            self.terminal(self.t_now, "numerical", error=f"{type(exc).__name__}: {exc}")
        if self.record and not self.blew_up:
            ad.final_record(self.rec, self.t_now, self.reading(self.t_now), self.step)
        failure = failure_cause(self.events)
        return Trajectory(self.name, **self.rec.arrays(), events=self.events,
                          step_modes=self.modes, step_start_times=self.step_starts,
                          outcome=Outcome.COMPLETED if failure is None else Outcome.FELL,
                          failure=failure,
                          final_state=ad.state(), step_start_states=self.states,
                          step_start_readings=self.readings)

    def wake_sample(self, k: int) -> int:
        """The sample at which the controller asked to be woken (``Controller.wake_time``),
        no earlier than ``k``; a large number when it asked nothing."""
        t = getattr(self.ctrl, "wake_time", None)
        if t is None:
            return 1 << 62
        return max(k, _first_sample_at_or_after(t, self.T))

    def decide(self, det: Detection) -> bool:
        """Act on what a period handed back, in the documented order; True ends the run.
        Raises _End when the requested steps are done."""
        while det is not None:
            self.t_now = det.t_end
            f = det.flags
            if f & F.HAND_NUMERICAL:
                # the state is the last finite one, from inside the period: the sample that
                # began the period is the last one recorded
                self.terminal(det.t_start, "numerical")
                self.t_now = det.t_start
                self.blew_up = True
                return True
            if f & F.HAND_FORCE:
                # the force at the start of the period: before anything else in it
                Fst = det.F
                kind = ("stance_toe_unloaded" if Fst[1] <= self.opts.min_normal_force
                        else "friction_exceeded")
                self.terminal(det.t_start, kind, force=[float(Fst[0]), float(Fst[1])])
                if f & F.HAND_FALL:
                    self.fall(det.t_end)
                return True
            handled, again = self.ad.handle_events(self, det)
            if handled is Handled.END:
                return True
            if handled is Handled.AGAIN:
                det = again
                continue
            if f & F.HAND_FALL:
                self.fall(det.t_end)
                return True
            return False
        return False

    def fall(self, t) -> None:
        s = self.reading(t)
        self.terminal(t, "fall", hip_velocity=float(s.dq[L.HIP_X]),
                      hip_clearance=float(s.q[L.HIP_Y] - self.terrain.height(s.q[L.HIP_X])),
                      torso=float(s.q[L.TORSO]))
