"""What differs between the models, behind one interface the driver calls
(:class:`ModelAdapter`): reading the sensors, integrating a period (in Python or in a compiled
stretch of samples), recording, and deciding the model's own events (the design model's rigid
impact; the detailed model's touchdown, shin contacts, relabelling and slip).
"""
from __future__ import annotations

import enum
import math
from abc import ABC, abstractmethod

import numpy as np

from robustwalk import _fastloop as F
from robustwalk import layout as L
from robustwalk.controllers.interface import Sensors
from robustwalk.models import design as D
from robustwalk.models import impact_map as IM
from robustwalk.models import detailed as Dm
from robustwalk.simulator.handles import DesignModel, DesignState, DetailedModel, DetailedState
from robustwalk.simulator.options import SimOptions
from robustwalk.terrain import Terrain


class Handled(enum.Enum):
    """What :meth:`ModelAdapter.handle_events` decided: the run ends; the driver decides
    again on the detection handed back (the rest of a period after an event); or the driver
    goes on to the checks common to both models."""

    END = "end"
    AGAIN = "again"
    ON = "on"


class ModelAdapter(ABC):
    """One model as the driver sees it (:mod:`robustwalk.simulator.driver`). ``limits`` are
    :func:`model_limits`; ``x`` the state; ``stance`` the leg in stance ("left", "right")."""

    limits: np.ndarray
    stance: str

    def stance_code(self) -> int:
        return 0 if self.stance == "left" else 1

    @abstractmethod
    def reading(self, t, step, step_time) -> Sensors:
        """What the robot's sensors read now, stance leg first (3.27)."""

    @abstractmethod
    def state(self):
        """A copy of the model state (a DesignState or DetailedState)."""

    @abstractmethod
    def begin_step(self, t) -> None:
        """A step begins at t: note what the step rule and the failure tests follow."""

    @abstractmethod
    def python_sample(self, sensors: Sensors, u, k, step_start, step, rec,
                      record) -> "Detection":
        """Record sample k and integrate one period with the torques ``u`` held."""

    @abstractmethod
    def compiled_stretch(self, controller, k, k_stop, step, step_start, rec, record):
        """Samples k.. in compiled code, with a compiled controller, until something is
        detected or k_stop: (reason, k, Detection or None)."""

    @abstractmethod
    def handle_events(self, run, det: "Detection") -> tuple[Handled, "Detection | None"]:
        """Decide this model's events in ``det`` on the run ``run`` (its ``terminal``,
        ``notify``, ``reading``, ``begin_step``, ``events``)."""

    @abstractmethod
    def final_record(self, rec, t, sensors, step) -> None:
        """The run's last sample."""


class Detection:
    """What one period (or the part of it after a design-model event) handed back: its
    detections and the data to decide on them."""

    __slots__ = ("flags", "period_start", "t_start", "t_end", "touchdown", "code", "F", "u",
                 "elapsed")

    def __init__(self, flags, period_start, t_start, t_end, touchdown=-1.0, code=0, F=None,
                 u=None, elapsed=0.0):
        self.flags = flags
        self.period_start = period_start  # the sample instant the period began at
        self.t_start = t_start  # where this part of it began
        self.t_end = t_end  # the time of the state it ended in: the next sample, or an event
        self.touchdown = touchdown  # detailed model: touchdown time within the period, or -1
        self.code = code  # design model: the event code of models.design.advance
        self.F = F  # design model: the stance-toe force at t_start
        self.u = u  # design model: the torques held (chart order: stance leg first)
        self.elapsed = elapsed  # design model: time from period_start to t_end


class DesignAdapter(ModelAdapter):
    """The design model: state x, anchor and chart of the current stance leg."""

    def __init__(self, model: DesignModel, state: DesignState, terrain: Terrain,
                 opts: SimOptions):
        limits = model_limits(model, opts)
        self.stance = state.stance
        self.chart = model.chart(self.stance)
        self.landing_spring = model.landing_spring
        self.x = np.array(state.x, float)
        self.anchor = np.array(state.anchor, float)
        self.xs, self.hs = terrain.as_arrays()
        self.terrain = terrain
        self.T = opts.sample_period
        self.n_sub = opts.design_substeps
        self.limits = limits
        self.swing_x0 = 0.0
        #: the tread the swing toe took off from (``models.design.takeoff_tread``)
        self.takeoff = D.level_takeoff()
        self.surface_from_below = state.swing_below_surface

    def reading(self, t, step, step_time) -> Sensors:
        c = self.chart
        q_hat, dq_hat = D.relabelled_reading(self.x, c.P, c.T, c.A, c.c, self.anchor)
        return Sensors(t, q_hat, dq_hat, (True, False), (False, False), self.stance, step,
                       step_time)

    def state(self) -> DesignState:
        return DesignState(self.x.copy(), self.anchor.copy(), self.stance)

    def swing_toe_x(self) -> float:
        c = self.chart
        return float(D.swing_toe(self.x, c.P, c.A, c.c, self.anchor)[0][0])

    def begin_step(self, t) -> None:
        """A step begins: where its swing toe starts, and the tread it takes off from (set
        aside until the toe clears it if the step began at a height change)."""
        self.swing_x0 = self.swing_toe_x()
        self.takeoff = D.takeoff_tread(self.xs, self.hs, self.swing_x0, self.anchor[0])
        if self.surface_from_below:  # the first step, on S^H alone (DesignState)
            self.takeoff = D.surface_takeoff(float(self.terrain.height(self.swing_x0)))
            self.surface_from_below = False

    def _detection(self, flags, code, Fst, u, period_start, t_start, elapsed, k_next):
        whole = code == D.EVENT_NONE and not flags & F.HAND_NUMERICAL
        t_end = k_next * self.T if whole else period_start + elapsed
        return Detection(flags, period_start, t_start, t_end, code=code, F=Fst, u=u,
                          elapsed=elapsed)

    def python_sample(self, sensors: Sensors, u, k, step_start, step, rec, record) -> Detection:
        c = self.chart
        self.x, elapsed, code, Fst, flags, _, _ = F.design_period(
            self.x, u, c.P, c.T, c.A, c.c, c.R, self.anchor, self.T / self.n_sub, self.n_sub,
            self.xs, self.hs, self.takeoff, self.limits, True)
        if record:
            rec.add(sensors.t, sensors.q, sensors.dq, u, self.stance_code(),
                    (Fst[0], Fst[1], 0.0, 0.0), (True, False, False, False), step)
        t = k * self.T
        return self._detection(flags, code, Fst, u, t, t, elapsed, k + 1)

    def compiled_stretch(self, controller, k, k_stop, step, step_start, rec, record):
        c = self.chart
        if record:
            rec.reserve(min(k_stop - k, 200_000))
        design_samples, _ = F.stretches_for(controller.law_kernel())
        reason, self.x, k, n_rec, u, Fst, code, elapsed, flags = design_samples(
            controller.params, controller.state, self.x, self.anchor,
            c.P, c.T, c.A, c.c, c.R, self.xs, self.hs, self.takeoff, k, k_stop, step_start,
            self.T, self.n_sub, self.limits, rec.t, rec.q, rec.dq, rec.u, rec.grf, rec.n)
        if record:
            rec.fill_design_range(n_rec, self.stance, step)
        if reason != F.STOP_DETECT:
            return reason, k, None
        t = (k - 1) * self.T
        return reason, k, self._detection(flags, code, Fst, u, t, t, elapsed, k)

    def finish_period(self, det: Detection) -> Detection | None:
        """After an event at det.t_end, integrate the rest of its period with the torques held
        (swapped to the new labels) in as many equal steps as the period had left."""
        remaining = self.T - det.elapsed
        if remaining <= 1e-12:
            return None
        m = max(1, int(math.ceil(remaining / (self.T / self.n_sub) - 1e-9)))
        u = F.swap_torques(det.u, True)
        c = self.chart
        self.x, dt, code, Fst, flags, _, _ = F.design_period(
            self.x, u, c.P, c.T, c.A, c.c, c.R, self.anchor, remaining / m, m, self.xs,
            self.hs, self.takeoff, self.limits, False)
        k_next = int(round((det.period_start + self.T) / self.T))
        return self._detection(flags, code, Fst, u, det.period_start, det.t_end,
                               det.elapsed + dt, k_next)

    def impact(self, t_event) -> tuple[dict, bool]:
        """(3.11): the rigid impact and relabelling; the event record and whether it is valid
        (positive vertical impulse, the old stance toe lifting off)."""
        self.x, self.anchor, self.chart, info = IM.impact_map(self.x, self.chart, self.anchor,
                                                             self.landing_spring)
        self.anchor[1] = self.terrain.height(self.anchor[0])  # on the surface, not 1e-13 m off it
        self.stance = "right" if self.stance == "left" else "left"
        impulse = info["impulse"]
        ev = {"t": t_event, "kind": "impact", "impulse": impulse.tolist(),
              "anchor": self.anchor.tolist()}
        return ev, bool(impulse[1] > 0.0 and info["old_stance_toe_velocity"][1] >= 0.0)

    def final_record(self, rec, t, sensors, step):
        rec.add(t, sensors.q, sensors.dq, np.zeros(4), self.stance_code(), (0.0, 0.0, 0.0, 0.0),
                (True, False, False, False), step)

    def handle_events(self, run, det: Detection) -> tuple[Handled, Detection | None]:
        """The swing toe crossed the switching surface: the impact, or the end of the run;
        after an impact, the rest of the period (``finish_period``) is decided again."""
        if not det.flags & F.HAND_TOUCHDOWN:
            return Handled.ON, None
        if self._touchdown(run, det):
            return Handled.END, None
        return Handled.AGAIN, self.finish_period(det)

    def _touchdown(self, run, det: Detection) -> bool:
        """The design model's swing toe crossed the switching surface (3.12) at det.t_end:
        a riser face or a scuff ends the run; an impact ahead of the stance toe begins a new
        step if the step rule holds, else it is a premature touchdown. True ends the run."""
        t = det.t_end
        if det.code == D.EVENT_RISER:
            run.terminal(t, "riser_contact")
            return True
        if det.code == D.EVENT_SCUFF:
            run.terminal(t, "scuff")
            return True
        swing_x = self.swing_toe_x()
        step_time = t - run.step_starts[-1]
        # (the design model's stance toe is pinned: it never leaves the ground)
        if not F.is_step(swing_x, self.anchor[0], self.swing_x0, step_time, 0.0, self.limits):
            run.terminal(t, "premature_touchdown", step_time=step_time,
                          swing_travel=swing_x - self.swing_x0)
            return True
        run.notify(run.reading(t), "touchdown")
        ev, valid = self.impact(t)
        run.events.append(ev)
        if not valid:
            run.terminal(t, "invalid_impact")
            return True
        run.begin_step(t)
        return False


class DetailedAdapter(ModelAdapter):
    """The detailed model: state x in left/right order, the contact outputs of the last
    period, and which physical leg is in stance (the robot never relabels itself)."""

    def __init__(self, model: DetailedModel, state: DetailedState, terrain: Terrain,
                 opts: SimOptions):
        limits = model_limits(model, opts)
        # a copy: the walk's integrator is written into it, the model stays as it was made
        self.P = model.P.copy()
        self.P[L.G_INTEGRATOR] = opts.integrator_code
        self.x = np.array(state.x, float)
        self.stance = state.stance
        self.xs, self.hs = terrain.as_arrays()
        edges = terrain.edge_points()
        self.ex = np.ascontiguousarray(edges[:, 0]) if len(edges) else np.zeros(0)
        self.ey = np.ascontiguousarray(edges[:, 1]) if len(edges) else np.zeros(0)
        self.T = opts.sample_period
        self.n_sub = opts.substeps("detailed")
        self.limits = limits
        _, self.out = Dm.dynamics(self.x, np.zeros(4), self.P, self.xs, self.hs, self.ex,
                                  self.ey, True)
        g = model.params.ground
        #: |d| of a sliding toe's bristles, alpha_h0/sigma_h0: (3.25) with dd/dt = 0
        self.bristle_saturation = g.static_coefficient / g.bristle_stiffness
        #: what the step rule and the slip test follow through a step (``_fastloop.TRK_*``)
        self.track = np.zeros(F.N_TRACK)

    def reading(self, t, step, step_time) -> Sensors:
        right = self.stance == "right"
        q_hat, dq_hat = F.detailed_reading(self.x, right)
        s = F.detailed_switches(self.out, right)
        return Sensors(t, q_hat, dq_hat, (bool(s[0]), bool(s[1])), (bool(s[2]), bool(s[3])),
                       self.stance, step, step_time)

    def state(self) -> DetailedState:
        return DetailedState(self.x.copy(), self.stance)

    def toe_x(self, leg: int) -> float:
        return float(Dm.toe_position_of(self.x, self.P, leg)[0])

    @property
    def toe_x0(self) -> float:
        return float(self.track[F.TRK_TOE_X0])

    def begin_step(self, t) -> None:
        """A step begins: the new stance toe is on the ground; the new swing toe's present
        contact (if any) began in the last step, so it must lift and land again."""
        st = self.stance_code()
        self.track[F.TRK_TOE_X0] = self.toe_x(st)
        self.track[F.TRK_SWING_X0] = self.toe_x(1 - st)
        self.track[F.TRK_STANCE_CONTACT] = t
        self.track[F.TRK_LANDING] = 0.0
        self.track[F.TRK_SHIN_IMPULSE] = 0.0

    def relabel(self) -> None:
        self.stance = "right" if self.stance == "left" else "left"

    def grf(self):
        st = self.stance_code()
        o = self.out
        return (o[2 * st], o[2 * st + 1], o[2 * (1 - st)], o[2 * (1 - st) + 1])

    def python_sample(self, sensors: Sensors, u_rel, k, step_start, step, rec,
                      record) -> Detection:
        if record:
            rec.add(sensors.t, sensors.q, sensors.dq, u_rel, self.stance_code(), self.grf(),
                    sensors.toe_switch + sensors.shin_switch, step)
        t = k * self.T
        self.x, self.out, touchdown, flags = F.detailed_period(
            self.x, self.out, u_rel, self.stance == "right", self.P, self.xs, self.hs, self.ex,
            self.ey, self.T / self.n_sub, self.n_sub, (k + 1) * self.T, step_start,
            self.track, self.limits)
        return Detection(flags, t, t, (k + 1) * self.T, touchdown=touchdown)

    def compiled_stretch(self, controller, k, k_stop, step, step_start, rec, record):
        if record:
            rec.reserve(min(k_stop - k, 200_000))
        _, detailed_samples = F.stretches_for(controller.law_kernel())
        reason, self.x, self.out, k, n_rec, touchdown, flags = detailed_samples(
            controller.params, controller.state, self.x, self.out,
            self.stance == "right", self.P, self.xs, self.hs, self.ex, self.ey, k, k_stop,
            step_start, self.track, self.T, self.n_sub, self.limits, rec.t, rec.q, rec.dq,
            rec.u, rec.grf, rec.switches, rec.n)
        if record:
            rec.fill_range(n_rec, self.stance_code(), step)
        if reason != F.STOP_DETECT:
            return reason, k, None
        t = (k - 1) * self.T
        return reason, k, Detection(flags, t, t, k * self.T, touchdown=touchdown)

    def final_record(self, rec, t, sensors, step):
        rec.add(t, sensors.q, sensors.dq, np.zeros(4), self.stance_code(), self.grf(),
                sensors.toe_switch + sensors.shin_switch, step)

    def handle_events(self, run, det: Detection) -> tuple[Handled, Detection | None]:
        """Touchdown, shin contact, the end of the step and slip."""
        return (Handled.END if self._events(run, det) else Handled.ON), None

    def _events(self, run, det: Detection) -> bool:
        """Touchdown, shin contact, the end of the step and slip, in that order, of a
        detailed-model period that ended at det.t_end. True ends the run."""
        f = det.flags
        t = det.t_end
        sensors = run.reading(t)
        st = self.stance_code()
        if f & F.HAND_TOUCHDOWN:
            run.events.append({"t": det.t_start + det.touchdown, "kind": "touchdown",
                                "swing_toe_x": self.toe_x(1 - st), "stance_toe_x": self.toe_x(st)})
            run.notify(sensors, "touchdown")
        for leg, bit in ((0, F.HAND_SHIN_0), (1, F.HAND_SHIN_1)):
            if f & bit:
                run.events.append({"t": t, "kind": "shin_contact",
                                    "leg": "stance" if leg == st else "swing"})
                run.notify(sensors, "shin_contact")
        if f & F.HAND_SHIN_BLOCKED:
            run.events.append({"t": t, "kind": "shin_blocked",
                                "impulse": float(self.track[F.TRK_SHIN_IMPULSE])})
        relabelled = False
        if f & F.HAND_STEP:
            allow = run.ctrl.allow_relabel(sensors)
            run.note_mode(t)
            if allow:
                self.relabel()
                relabelled = True
                run.begin_step(t)
        if f & F.HAND_SLIP and not relabelled:
            # (after relabelling, the new stance toe is the slip test's reference: no slide yet)
            run.terminal(t, "slip", slide=self.toe_x(st) - self.toe_x0,
                          bristle_ratio=float(abs(self.x[2 * L.N_DETAILED + st])
                                              / self.bristle_saturation))
            if f & F.HAND_FALL:
                run.fall(t)
            return True
        return False


def model_limits(model, opts: SimOptions) -> np.ndarray:
    """The limits the compiled period-and-detect functions read (``_fastloop.LIM_*``)."""
    lim = np.zeros(F.N_LIMITS)
    lim[F.LIM_MIN_HIP] = opts.min_hip_height
    lim[F.LIM_MAX_TORSO] = opts.max_torso_angle
    lim[F.LIM_SLIP_DISTANCE] = opts.slip_distance
    g = model.params.ground
    lim[F.LIM_SLIP_BRISTLE] = opts.slip_saturation * g.static_coefficient / g.bristle_stiffness
    lim[F.LIM_MIN_STEP_TIME] = opts.min_step_time
    lim[F.LIM_MIN_SWING_TRAVEL] = opts.min_swing_travel
    lim[F.LIM_FRICTION] = opts.friction_limit
    lim[F.LIM_RECORD] = 1.0 if opts.record else 0.0
    lim[F.LIM_MAX_STANCE_FLIGHT] = opts.max_stance_flight
    lim[F.LIM_TRIP_IMPULSE] = opts.trip_impulse
    lim[F.LIM_MIN_NORMAL] = opts.min_normal_force
    return lim


#: the driver's view of each model: the adapter that steps it
ADAPTERS = {DesignModel: DesignAdapter, DetailedModel: DetailedAdapter}


def adapter_for(model, state, terrain: Terrain, opts: SimOptions) -> ModelAdapter:
    """The adapter of ``model`` (a :class:`DesignModel` or :class:`DetailedModel`) from
    ``state``."""
    kind = ADAPTERS.get(type(model))
    if kind is None:
        raise TypeError(f"unknown model {model!r}: expected a DesignModel or a DetailedModel")
    return kind(model, state, terrain, opts)
