"""The simulator's one driver: identical compiled and Python paths on runs that fail, for each
cause on both models; the step rule ((3.18) and the simulator's additions); every run ends;
failure causes decided in one place from the events; events and the on_event hook."""

import dataclasses
import math

import numpy as np
import pytest

from robustwalk import _fastloop as F
from robustwalk import bench, layout as L, simulator as S
from robustwalk.controllers.interface import Controller
from robustwalk.controllers.registry import make_controller
from robustwalk.controllers.regular import RegularWalking
from robustwalk.gait import load_gait
from robustwalk.gait.start import detailed_start
from robustwalk.models import design as D
from robustwalk.models import detailed as Dm
from robustwalk.simulator.adapters import model_limits
from robustwalk.params import MabelParams
from robustwalk.terrain import step

N = L.N_DETAILED
RECORDED = ("t", "q", "dq", "u", "grf", "switches", "step", "stance")


@pytest.fixture(scope="module")
def gait():
    return load_gait()


@pytest.fixture(scope="module")
def det_start(gait):
    state, _ = detailed_start(gait)
    return state


class ZeroTorques(Controller):
    """Motors off: the robot collapses however it was moving."""

    def torques(self, sensors):
        return np.zeros(4)


class NaNTorques(Controller):
    def torques(self, sensors):
        return np.full(4, np.nan) if sensors.t > 0.01 else np.zeros(4)


class RelabelAnytime(bench.PosturePD):
    """The standing posture of ``bench.detailed_standing``, held by a controller that would
    relabel the legs at any touchdown."""

    def __init__(self):
        _, _, posture = bench.detailed_standing()
        self.params = posture.params.copy()
        self.state = posture.state.copy()

    def allow_relabel(self, sensors) -> bool:
        return True


# --- the failing runs, one per cause and model (constructed unless named after a terrain) ---

def _detailed_tripping(g, d0):
    # a 30 cm wall in the first swing: the shin meets its corner, then the robot goes down
    return S.DetailedModel(), lambda: make_controller("rw", g, model="detailed"), d0, \
        dict(terrain=step(0.3, at=0.3), steps=3)


def _detailed_slipping(g, d0):
    p = MabelParams()
    ice = dataclasses.replace(p.ground, static_coefficient=0.1, viscous_coefficient=0.0)
    return S.DetailedModel(dataclasses.replace(p, ground=ice)), \
        lambda: make_controller("rw", g, model="detailed"), d0, dict(steps=3)


def _detailed_falling_back(g, d0):
    x = d0.x.copy()
    x[N:2 * N] *= 0.2
    x[N + L.TORSO] += 4.0  # torso pitching backwards, motors off
    return S.DetailedModel(), ZeroTorques, S.DetailedState(x, d0.stance), dict(steps=3)


def _detailed_other(g, d0):
    return S.DetailedModel(), ZeroTorques, d0, dict(steps=3)  # collapses walking forward


def _detailed_numerical(g, d0):
    x = d0.x.copy()
    x[N + L.HIP_X] = 2e6  # a blown-up state
    return S.DetailedModel(), lambda: make_controller("rw", g, model="detailed"), \
        S.DetailedState(x, d0.stance), dict(steps=3)


def _detailed_stalled(g, d0):
    model, state, _ = bench.detailed_standing()
    return model, RelabelAnytime, state, dict(steps=2)


def _design_tripping(g, d0):
    return S.DesignModel(), lambda: make_controller("rw", g), \
        S.DesignState(np.array(g.fixed_point, float)), dict(terrain=step(0.05, at=0.3), steps=3)


def _design_slipping(g, d0):
    # the pinned toe's friction limit set far below what walking needs
    return S.DesignModel(), lambda: make_controller("rw", g), \
        S.DesignState(np.array(g.fixed_point, float)), \
        dict(steps=3, options=S.SimOptions(friction_limit=0.05))


def _design_falling_back(g, d0):
    dm, ds, _ = bench.design_stance_phase()
    ds.x[L.S_T] = -1.25  # torso beyond the limit while the hip moves backwards
    ds.x[6 + L.S_LA_ST] = 1.0
    q_hat, _ = D.to_detailed(ds.x, dm.chart("left"), ds.anchor)
    return dm, lambda: bench.PosturePD(q_hat, torso=(0.0, 0.0)), ds, dict(steps=1)


def _design_other(g, d0):
    x = np.array(g.fixed_point, float)
    x[6:] = 0.0
    x[6 + L.S_T] = 4.0  # standing still, a torso kick that lifts the stance toe off the ground
    return S.DesignModel(), lambda: make_controller("rw", g), S.DesignState(x), dict(steps=3)


def _design_numerical(g, d0):
    return S.DesignModel(), NaNTorques, S.DesignState(np.array(g.fixed_point, float)), \
        dict(steps=3)


def _design_stalled(g, d0):
    # the posture vault takes about 0.3 s to its impact: a step limit of 0.1 s stalls it
    dm, ds, _ = bench.design_stance_phase()
    return dm, lambda: bench.design_stance_phase()[2], ds, \
        dict(steps=1, options=S.SimOptions(stall_periods=0.1 / S.SimOptions().step_period))


CASES = {
    ("detailed", "tripping"): _detailed_tripping,
    ("detailed", "slipping"): _detailed_slipping,
    ("detailed", "falling_back"): _detailed_falling_back,
    ("detailed", "other"): _detailed_other,
    ("detailed", "numerical"): _detailed_numerical,
    ("detailed", "stalled"): _detailed_stalled,
    ("design", "tripping"): _design_tripping,
    ("design", "slipping"): _design_slipping,
    ("design", "falling_back"): _design_falling_back,
    ("design", "other"): _design_other,
    ("design", "numerical"): _design_numerical,
    ("design", "stalled"): _design_stalled,
}


def _both_paths(model, make_ctrl, state, kw):
    opts = kw.pop("options", S.SimOptions())
    fast = S.simulate(model, make_ctrl(), state, options=opts, **kw)
    slow = S.simulate(model, make_ctrl(), state, options=dataclasses.replace(opts, compiled=False),
                      **kw)
    return fast, slow


@pytest.mark.parametrize("model_name, cause", sorted(CASES))
def test_compiled_and_python_paths_agree_on_failing_runs(gait, det_start, model_name, cause):
    """Each failure cause on each model: the compiled sample loop and the Python loop give the
    same samples, events and verdict."""
    model, make_ctrl, state, kw = CASES[(model_name, cause)](gait, det_start)
    fast, slow = _both_paths(model, make_ctrl, state, dict(kw))
    assert fast.outcome == slow.outcome == "fell"
    assert fast.failure == slow.failure == cause
    for name in RECORDED:
        np.testing.assert_array_equal(getattr(fast, name), getattr(slow, name), err_msg=name)
    assert fast.events == slow.events
    assert fast.step_start_times == slow.step_start_times
    # the verdict is the one decision from the events
    assert S.failure_cause(fast.events) == cause


# --- failure causes: the order, on constructed event lists -----------------------------------

def _ev(t, kind, **kw):
    return {"t": t, "kind": kind, **kw}


def _end(t, kind, **kw):
    return {"t": t, "kind": kind, "terminal": True, **kw}


def test_failure_cause_order():
    shin = _ev(1.0, "shin_blocked", impulse=20.0)
    relabel = _ev(1.1, "relabel")
    slip = _end(1.2, "slip", slide=0.03, bristle_ratio=0.95)
    fall_back = _end(1.2, "fall", hip_velocity=-0.3)
    fall_fwd = _end(1.2, "fall", hip_velocity=0.4)
    assert S.failure_cause([]) is None
    assert S.failure_cause([shin, relabel]) is None  # no terminal event: not a failure
    # a blocked swing leg takes precedence over the slip or fall that follows it...
    assert S.failure_cause([shin, slip]) == "tripping"
    assert S.failure_cause([shin, fall_back]) == "tripping"
    assert S.failure_cause([shin, _end(2.0, "stalled")]) == "tripping"
    # ...in the step it happened in: a trip followed by a new step does not count
    assert S.failure_cause([shin, relabel, slip]) == "slipping"
    assert S.failure_cause([shin, relabel, fall_back]) == "falling_back"
    # falling back before slipping, both seen at the same sample
    assert S.failure_cause([slip, fall_back]) == "falling_back"
    assert S.failure_cause([slip, fall_fwd]) == "slipping"
    # a numerical end is a defect of the simulation, never blamed on the robot
    assert S.failure_cause([shin, _end(1.3, "numerical")]) == "numerical"
    assert S.failure_cause([_end(1.3, "bad_torque")]) == "numerical"
    assert S.failure_cause([_end(2.0, "stalled")]) == "stalled"
    assert S.failure_cause([fall_fwd]) == "other"
    # a shin switch that closed for a graze blocked nothing
    graze = _ev(1.0, "shin_contact", leg="swing")
    assert S.failure_cause([graze, fall_back]) == "falling_back"
    assert S.failure_cause([_end(0.1, "stance_toe_unloaded")]) == "other"
    # design model: the rigid model's blocked swing ends are trips of their own
    for kind in ("riser_contact", "scuff", "premature_touchdown"):
        assert S.failure_cause([relabel, _end(1.3, kind)]) == "tripping"
    assert S.failure_cause([_end(0.2, "friction_exceeded")]) == "slipping"
    assert set(S.FAILURES) == {"falling_back", "tripping", "slipping", "stalled", "numerical",
                               "other"}


def test_step_up_trip_is_tripping_not_slipping(gait, det_start):
    """A recorded case: rw on the detailed model at a 10 cm step-up (the issue's 7.5 cm
    case now completes with the hard stop and contacts integrated as they are). The swing shin
    meets the riser in the step that ends the walk; the stance toe's slide that follows is part
    of the trip."""
    ctrl = make_controller("rw", gait, model="detailed")
    tr = S.simulate(S.DetailedModel(), ctrl, det_start, terrain=step(0.10), steps=12)
    assert tr.failure == "tripping"
    t_last = tr.step_start_times[-1]
    assert any(e["kind"] == "shin_blocked" and e["t"] >= t_last
               and e["impulse"] >= S.SimOptions().trip_impulse for e in tr.events)
    end = [e for e in tr.events if e.get("terminal")]
    assert end and all(e["t"] >= t_last for e in end)


# --- the slip test -----------------------------------------------------------------------------

def test_slip_needs_the_stance_toe_sliding_with_saturated_bristles(det_start):
    """(3.25): a sliding toe's bristles settle at |d| = alpha_h0/sigma_h0. A stance toe far
    from where its step began is a slip only with its bristles near that value."""
    model = S.DetailedModel()
    opts = S.SimOptions()
    limits = model_limits(model, opts)
    g = model.params.ground
    saturated = g.static_coefficient / g.bristle_stiffness
    xs, hs = step(0.0, at=5.0).as_arrays()
    empty = np.zeros(0)
    x = det_start.x.copy()
    _, out = Dm.dynamics(x, np.zeros(4), model.P, xs, hs, empty, empty, True)
    toe_x = Dm.toe_position_of(x, model.P, 0)[0]

    def slipped(d):
        y = x.copy()
        y[2 * N] = d  # the left (stance) toe's bristles
        track = np.array([toe_x - 0.05, toe_x, 0.0, 0.0])  # the step began 5 cm away
        u = np.zeros(4)
        n_sub = opts.substeps("detailed")
        *_, flags = F.detailed_period(y, out, u, False, model.P, xs, hs, empty, empty,
                                      opts.sample_period / n_sub, n_sub, 1e-3, 0.0, track,
                                      limits)
        return bool(flags & F.HAND_SLIP)

    assert slipped(saturated)
    assert slipped(-saturated)
    assert not slipped(0.0)  # moved without sliding: lifted and set down
    assert not slipped(0.5 * saturated)


def test_a_slip_is_recorded_with_its_slide_and_bristles(gait, det_start):
    model, make_ctrl, state, kw = _detailed_slipping(gait, det_start)
    tr = S.simulate(model, make_ctrl(), state, **kw)
    (slip,) = [e for e in tr.events if e["kind"] == "slip"]
    assert abs(slip["slide"]) > S.SimOptions().slip_distance
    assert slip["bristle_ratio"] >= S.SimOptions().slip_saturation


# --- step counting -----------------------------------------------------------------------------

def test_step_rule():
    """(3.18) plus the simulator's rule: ahead of the stance toe, minimum step time and swing
    travel, stance toe still on the ground."""
    lim = model_limits(S.DetailedModel(), S.SimOptions())
    o = S.SimOptions()
    assert F.is_step(0.2, 0.0, -0.2, 0.4, 0.0, lim)
    assert not F.is_step(-0.05, 0.0, -0.2, 0.4, 0.0, lim)  # behind the stance toe
    assert not F.is_step(0.2, 0.0, -0.2, 0.5 * o.min_step_time, 0.0, lim)  # too early
    assert not F.is_step(0.02, 0.0, 0.0, 0.4, 0.0, lim)  # too short a swing
    assert not F.is_step(0.2, 0.0, -0.2, 0.4, 2.0 * o.max_stance_flight, lim)  # no stance toe
    assert F.is_step(0.2, 0.0, -0.2, 0.4, 0.5 * o.max_stance_flight, lim)  # a bounce is fine


def test_relabel_storm_is_not_counted_as_steps():
    """A controller that would relabel at any touchdown, standing on both feet: the old rule
    relabelled every 50 ms and counted each as a step; a step now needs a swing toe that
    travelled and landed ahead, so the robot takes no step, and a run asking for steps ends
    stalled instead of completing."""
    model, state, _ = bench.detailed_standing()
    tr = S.simulate(model, RelabelAnytime(), state, steps=3)
    assert tr.steps == 0 and not tr.events_of("relabel")
    assert tr.outcome == "fell" and tr.failure == "stalled"
    assert tr.duration == pytest.approx(S.SimOptions().stall_time, abs=2e-3)


def test_step_down_relabels_only_after_real_steps(gait, det_start):
    """The recorded storm: rw at a 15 cm step-down used to relabel nine times in 12 ms, each
    counted as a step. Every step now starts at least min_step_time after the last, with the
    swing toe landing ahead of the stance toe."""
    ctrl = make_controller("rw", gait, model="detailed")
    tr = S.simulate(S.DetailedModel(), ctrl, det_start, terrain=step(-0.15), steps=12)
    gaps = np.diff(tr.step_start_times)
    assert gaps.min() >= S.SimOptions().min_step_time
    touchdowns = tr.events_of("touchdown")
    for t in tr.step_start_times[1:]:
        landing = [e for e in touchdowns if e["t"] <= t][-1]
        assert landing["swing_toe_x"] > landing["stance_toe_x"]


# --- every run ends ----------------------------------------------------------------------------

def test_a_run_that_stops_stepping_ends_stalled(gait, det_start):
    """rw started at 40 % of the gait's speed stops in double support; asked for steps, the run
    ends stalled one stall time after its last step began (about four gait periods), not
    never."""
    x = det_start.x.copy()
    x[N:2 * N] *= 0.4
    ctrl = make_controller("rw", gait, model="detailed")
    tr = S.simulate(S.DetailedModel(), ctrl, S.DetailedState(x, det_start.stance), steps=12)
    assert tr.failure == "stalled"
    (end,) = [e for e in tr.events if e.get("terminal")]
    assert end["step_time"] == pytest.approx(S.SimOptions().stall_time, abs=1e-3)
    assert tr.duration <= 12 * S.SimOptions().stall_time
    # without steps there is no step limit: the same run goes on for its duration
    tr = S.simulate(S.DetailedModel(), make_controller("rw", gait, model="detailed"),
                    S.DetailedState(x, det_start.stance), duration=1.0)
    assert tr.outcome == "completed" and tr.steps == 0 and tr.duration == pytest.approx(1.0)


def test_stall_time_is_in_periods_of_the_stored_gait(gait):
    """The step-time limits are stated in periods of the stored gait: the documented period
    must be that gait's."""
    period = gait.figures["period"]
    assert S.SimOptions().step_period == pytest.approx(period, rel=0.02)
    assert S.SimOptions().stall_time == pytest.approx(4 * period, rel=0.02)


# --- the record: step starts, events, the on_event hook, mode changes --------------------------

class EventLog(RegularWalking):
    """rw that logs its events and switches mode at the first touchdown of each step, as a
    finite-state machine may (and back at the start of the next)."""

    def __init__(self, gait, **kw):
        super().__init__(gait, **kw)
        self.log = []

    def on_event(self, sensors, kind):
        self.log.append((sensors.t, kind, sensors.step))
        if kind == "touchdown":
            self.mode = "TD"

    def on_step(self, sensors):
        super().on_step(sensors)
        self.mode = "RW"


@pytest.mark.parametrize("model_name", ["design", "detailed"])
def test_events_hook_and_mode_changes(gait, det_start, model_name):
    detailed = model_name == "detailed"
    kw = dict(gamma_vc=2.5, detailed_mods=True, law="pd") if detailed else {}
    model = S.DetailedModel() if detailed else S.DesignModel()
    state = det_start if detailed else S.DesignState(np.array(gait.fixed_point, float))
    runs = []
    for compiled in (True, False):
        ctrl = EventLog(gait, **kw)
        tr = S.simulate(model, ctrl, state, steps=2, options=S.SimOptions(compiled=compiled))
        runs.append((tr, ctrl))
    (tr, ctrl), (tr2, ctrl2) = runs
    assert tr.outcome == "completed" and tr.steps == 2
    assert tr.events == tr2.events and ctrl.log == ctrl2.log
    for name in RECORDED:
        np.testing.assert_array_equal(getattr(tr, name), getattr(tr2, name))
    kinds = [k for _, k, _ in ctrl.log]
    assert kinds.count("relabel") == 2 and "touchdown" in kinds
    # every hook call has a recorded event at the same time, in the same order
    hooked = [e for e in tr.events if e["kind"] in ("touchdown", "impact", "relabel",
                                                    "shin_contact")]
    relabels = [e["t"] for e in hooked if e["kind"] == "relabel"]
    assert relabels == tr.step_start_times[1:]
    # the mode changed mid-step at the touchdown, back at the step's start
    changes = tr.mode_changes
    assert [c["mode"] for c in changes] == ["TD", "RW", "TD", "RW"]
    touch_times = [t for t, k, _ in ctrl.log if k == "touchdown"]
    assert changes[0]["t"] == touch_times[0] and changes[0]["previous"] == "RW"
    assert tr.step_modes == ["RW", "RW", "RW"]


def test_step_start_states_and_readings(gait):
    """Each step's start is recorded: on the design model the post-impact state (3.11) that
    the Poincare map returns, and the reading on_step received."""
    seen = []

    class Log(RegularWalking):
        def on_step(self, sensors):
            super().on_step(sensors)
            seen.append(sensors)

    x0 = np.array(gait.fixed_point, float)
    tr = S.simulate(S.DesignModel(), Log(gait), S.DesignState(x0), steps=2)
    assert len(tr.step_start_states) == len(tr.step_start_readings) == tr.steps + 1 == 3
    np.testing.assert_array_equal(tr.step_start_states[0].x, x0)
    np.testing.assert_array_equal(tr.step_start_states[-1].x, tr.final_state.x)
    assert [r.t for r in tr.step_start_readings] == tr.step_start_times
    assert len(seen) == 2
    for recorded, given in zip(tr.step_start_readings[1:], seen):
        assert recorded is given
    one = S.simulate(S.DesignModel(), RegularWalking(gait), S.DesignState(x0), steps=1)
    np.testing.assert_array_equal(one.step_start_states[1].x, tr.step_start_states[1].x)
    assert tr.step_start_states[1].stance == "right"
    impacts = tr.events_of("impact")
    assert len(impacts) == 2 and impacts[0]["t"] == tr.step_start_times[1]
    assert math.isclose(tr.step_start_states[1].anchor[0], impacts[0]["anchor"][0])


# --- a controller's wake-up call (Controller.wake_time) ------------------------------------------

class WakesEvery7ms(RegularWalking):
    """rw that asks to be woken 7 ms after every wake, from 20 ms on; it only records."""

    def reset(self, sensors):
        super().reset(sensors)
        self.woken = []
        self.wake_time = 0.020

    def on_event(self, sensors, kind):
        if kind == "wake":
            assert self.wake_time is None  # the driver cleared it first
            self.woken.append(sensors.t)
            self.wake_time = sensors.t + 0.007


@pytest.mark.parametrize("compiled", [True, False])
def test_a_controller_is_woken_at_the_sample_it_asked_for(gait, det_start, compiled):
    """The first sample at or after wake_time, on either path, and the walk is rw's."""
    ctrl = WakesEvery7ms(gait, law="pd", detailed_mods=True)
    opts = S.SimOptions(compiled=compiled)
    tr = S.simulate(S.DetailedModel(), ctrl, det_start, terrain=step(0.0), duration=0.2,
                    options=opts)
    np.testing.assert_allclose(ctrl.woken, 0.020 + 0.007 * np.arange(len(ctrl.woken)),
                               atol=1e-9)
    assert len(ctrl.woken) == int((0.2 - 0.020) / 0.007) + 1
    ref = S.simulate(S.DetailedModel(), RegularWalking(gait, law="pd", detailed_mods=True),
                     det_start, terrain=step(0.0), duration=0.2, options=opts)
    # both walks in this process, the same arithmetic sample by sample (a wake only splits
    # the compiled stretch): bit-identical on any CPU
    np.testing.assert_array_equal(tr.u, ref.u)
