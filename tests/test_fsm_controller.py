"""The ``fsm`` controller (``robustwalk.controllers.fsm``): the machine of ``fsm_logic`` mapped
onto the simulator's hooks and the step modes' numbers."""

import copy
import json
import math

import numpy as np
import pytest

from robustwalk import layout as L
from robustwalk.controllers import fsm_logic as FL
from robustwalk.controllers.registry import make_controller
from robustwalk.controllers import outputs as O
from robustwalk.controllers.elevation import elevation
from robustwalk.controllers.outputs import ROW_MLS_SW
from robustwalk.controllers.fsm import FsmWalking, StepNumbers
from robustwalk.controllers.regular import GAMMA_VC_DETAILED, RegularWalking
from robustwalk.controllers.step_down import THETA_THESIS, StepDown
from robustwalk.controllers.step_up import THETA_SU_THESIS, StepUp
from robustwalk.gait import load_gait
from robustwalk.gait.start import design_start, detailed_start
from robustwalk.simulator import DesignModel, DetailedModel, simulate
from robustwalk.terrain import flat

#: q_early of the stored gait (``fsm_logic.q_early_for``)
Q_EARLY = FL.q_early_for(load_gait().theta_plus, load_gait().theta_minus)


@pytest.fixture(scope="module")
def gait():
    return load_gait()


def tagged_controllers(gait, **kw):
    """Step modes with numbers that differ from each other, so a test can tell which one the
    machine loaded: the thesis's (5.15) and (6.3), and for RC (6.3) without the swing rows
    (any controller with numbers of its own would do)."""
    return {"RW": RegularWalking(gait, **kw), "SD": StepDown(gait, THETA_THESIS, **kw),
            "SU": StepUp(gait, THETA_SU_THESIS, **kw),
            "RC": StepUp(gait, THETA_SU_THESIS, swing_modification=False, **kw)}


def loaded(ctrl) -> tuple:
    return (ctrl.alpha_nominal.copy(), ctrl.k_vc_nominal, float(ctrl.params[O.K_KVD]),
            float(ctrl.params[O.K_QVR]))


def assert_numbers(ctrl, numbers: StepNumbers):
    a, kvc, kvd, qvr = loaded(ctrl)
    np.testing.assert_array_equal(a, numbers.alpha)
    assert (kvc, kvd, qvr) == (numbers.k_vc, numbers.k_vd, numbers.q_mls_vr)


# --- on flat ground the machine is rw ------------------------------------------------------------

@pytest.mark.parametrize("sensing", ["exact", "realistic"])
def test_on_flat_ground_the_design_model_fsm_is_rw_bit_for_bit(gait, sensing):
    runs = []
    for c in (RegularWalking(gait, sensing=sensing),
              FsmWalking(gait, sensing=sensing, step_controllers=tagged_controllers(gait))):
        runs.append((simulate(DesignModel(), c, design_start(gait), terrain=flat(), steps=4), c))
    (a, _), (b, fsm) = runs
    assert a.outcome == b.outcome == "completed"
    np.testing.assert_array_equal(a.q, b.q)
    np.testing.assert_array_equal(a.u, b.u)
    assert b.step_modes == ["RW"] * 5
    impacts = [e for e in fsm.transitions if e["event"] == "impact"]
    assert len(impacts) == 4 and all(e["guard"] == FL.RW_73 for e in impacts)
    assert all(abs(e["height_change"]) < 0.005 for e in impacts)


def test_on_flat_ground_the_detailed_model_fsm_is_rw_bit_for_bit(gait):
    """Including the swing toe's re-touch of its footprint early in each step, which is not an
    event of the machine (fsm_logic, choice (g))."""
    kw = dict(law="pd", gamma_vc=GAMMA_VC_DETAILED, detailed_mods=True)
    det, _ = detailed_start(gait)
    runs = [simulate(DetailedModel(), c, copy.deepcopy(det), terrain=flat(), steps=3)
            for c in (RegularWalking(gait, **kw),
                      FsmWalking(gait, step_controllers=tagged_controllers(gait, **kw), **kw))]
    a, b = runs
    assert a.outcome == b.outcome == "completed"
    np.testing.assert_array_equal(a.q, b.q)
    assert b.step_modes == ["RW"] * 4 and not b.mode_changes[1:]


# --- the hooks, driven by hand -----------------------------------------------------------------

def reading_at(gait, s: float, *, shin=False, stance_reading=None, swing_knee=None, q_abs=None):
    """A first-step reading with the phase moved to ``s`` (through q_LA_st), the swing leg
    to the absolute angle ``q_abs`` (through q_LA_sw) and the swing shin's switch as given."""
    base = stance_reading
    q = np.array(base.q, float)
    theta = gait.theta_plus + s * (gait.theta_minus - gait.theta_plus)
    q[L.LA] = math.pi - q[L.TORSO] - theta
    if q_abs is not None:
        q[L.LEG_BLOCK + L.LA] = q_abs - q[L.TORSO]
    if swing_knee is not None:
        q[L.LEG_BLOCK + L.LS] = swing_knee
    r = copy.copy(base)
    r.q = q
    r.shin_switch = (False, bool(shin))
    r.toe_switch = (True, False)
    r.t = base.t + 0.2
    r.step_time = 0.2
    return r


@pytest.fixture(scope="module")
def start_reading(gait):
    tr = simulate(DesignModel(), RegularWalking(gait), design_start(gait), terrain=flat(), steps=1)
    return tr.step_start_readings[0]


def at_once(gait):
    """The thresholds of the thesis's (6.15): an early contact is RE at once (no (i))."""
    return FL.Thresholds.for_gait(gait.theta_plus, gait.theta_minus, confirm_time=0.0)


def test_an_early_shin_trip_elevates_the_swing_leg_by_app_f(gait, start_reading):
    fsm = FsmWalking(gait, step_controllers=tagged_controllers(gait), thresholds=at_once(gait))
    fsm.reset(start_reading)
    before = fsm.alpha.copy()
    trip = reading_at(gait, 0.3, shin=True, stance_reading=start_reading, swing_knee=0.35)
    fsm.on_event(trip, "shin_contact")
    assert fsm.mode == "RE" and fsm.fsm.trip_toe_x == pytest.approx(fsm.guard_values(trip)[2])
    expected = elevation(before[ROW_MLS_SW], fsm.guard_values(trip)[0], 0.35).alpha_tilde
    np.testing.assert_allclose(fsm.alpha[ROW_MLS_SW], expected)
    for row in (0, 1, 3):
        np.testing.assert_array_equal(fsm.alpha[row], before[row])
    # a second contact is absorbed: the row is not modified twice
    fsm.on_event(trip, "shin_contact")
    np.testing.assert_allclose(fsm.alpha[ROW_MLS_SW], expected)
    assert len(fsm.elevations) == 1
    # RE lands on (3.18) as printed, s >= s_early, the leg held back or not (choice (h))
    advanced = Q_EARLY + 0.05
    assert not fsm.allow_relabel(reading_at(gait, 0.5, stance_reading=start_reading,
                                            q_abs=advanced))
    assert fsm.allow_relabel(reading_at(gait, 0.9, stance_reading=start_reading,
                                        q_abs=Q_EARLY - 0.01))
    assert fsm.allow_relabel(reading_at(gait, 0.9, stance_reading=start_reading, q_abs=advanced))


def test_a_step_mode_lands_only_through_the_gate(gait, start_reading):
    fsm = FsmWalking(gait, step_controllers=tagged_controllers(gait))
    fsm.reset(start_reading)
    advanced = Q_EARLY + 0.05
    assert not fsm.allow_relabel(reading_at(gait, 0.5, stance_reading=start_reading,
                                            q_abs=advanced))
    assert not fsm.allow_relabel(reading_at(gait, 0.9, stance_reading=start_reading,
                                            q_abs=Q_EARLY - 0.01))
    assert fsm.allow_relabel(reading_at(gait, 0.9, stance_reading=start_reading, q_abs=advanced))
    assert fsm.mode == "RW"


def test_a_stance_shin_closure_is_not_a_trip(gait, start_reading):
    fsm = FsmWalking(gait, step_controllers=tagged_controllers(gait))
    fsm.reset(start_reading)
    r = reading_at(gait, 0.3, stance_reading=start_reading)
    r.shin_switch = (True, False)
    fsm.on_event(r, "shin_contact")
    assert fsm.mode == "RW" and fsm.transitions == []


def test_a_late_trip_keeps_the_controller_and_the_impact_loads_rc(gait, start_reading):
    ctrls = tagged_controllers(gait)
    fsm = FsmWalking(gait, step_controllers=ctrls)
    fsm.reset(start_reading)
    params = fsm.params.copy()
    late = reading_at(gait, 0.9, shin=True, stance_reading=start_reading, q_abs=Q_EARLY + 0.05)
    fsm.on_event(late, "shin_contact")
    assert fsm.mode == "RL"
    np.testing.assert_array_equal(fsm.params, params)  # "the controller is not changed"
    assert fsm.allow_relabel(reading_at(gait, 0.5, stance_reading=start_reading))  # RL: any
    first = copy.copy(start_reading)
    first.step = 1
    fsm.on_step(first)
    assert fsm.mode == "RC"
    assert_numbers(fsm, fsm.numbers["RC"])
    assert fsm.transitions[-1]["guard"] == FL.RL_IMPACT


def test_each_step_mode_loads_its_own_numbers(gait, start_reading):
    ctrls = tagged_controllers(gait)
    fsm = FsmWalking(gait, step_controllers=ctrls)
    for mode in FL.STEP_MODES:
        np.testing.assert_array_equal(fsm.numbers[mode].alpha, ctrls[mode].alpha_nominal)
        assert fsm.numbers[mode].k_vc == ctrls[mode].k_vc_nominal
    # the four sets differ, so the test above can tell them apart
    sets = {(fsm.numbers[m].alpha.tobytes(), fsm.numbers[m].k_vc) for m in FL.STEP_MODES}
    assert len(sets) == 4
    with pytest.raises(ValueError, match="lacks"):
        FsmWalking(gait, step_controllers={"RW": ctrls["RW"]})


def test_realistic_sensing_reads_quantised_angles(gait, start_reading):
    fsm = FsmWalking(gait, sensing="realistic", step_controllers=tagged_controllers(gait))
    q = fsm.measured_q(start_reading)
    res = fsm.params[O.K_RES:O.K_RES + L.N_DETAILED]
    pos = res > 0
    np.testing.assert_allclose(q[pos] / res[pos], np.round(q[pos] / res[pos]), atol=1e-9)
    assert np.max(np.abs(q - start_reading.q)) <= 0.5 * res.max() + 1e-12
    exact = FsmWalking(gait, step_controllers=tagged_controllers(gait))
    np.testing.assert_array_equal(exact.measured_q(start_reading), start_reading.q)


def test_q_early_follows_the_gait(gait):
    fsm = FsmWalking(gait, step_controllers=tagged_controllers(gait))
    assert fsm.thresholds.q_early == FL.q_early_for(gait.theta_plus, gait.theta_minus)


# --- on the robot ------------------------------------------------------------------------------

def test_the_7cm_bump_is_met_by_su_then_sd_on_the_detailed_model(gait):
    """Sec. 7.4.1's bump (``course:bump7``): the machine, told nothing, walks SU on the bump
    (the landing 7 cm up, (7.5)) and SD off it ((7.4)), then RW; the walk completes."""
    from robustwalk.walkspec import walk

    done = walk(model="detailed", controller="fsm", terrain="course:bump7", steps=10)
    r = done.summary
    assert r["outcome"] == "completed"
    impacts = [e for e in r["fsm_transitions"] if e["event"] == "impact"]
    su = [e for e in impacts if e["target"] == "SU"]
    sd = [e for e in impacts if e["target"] == "SD"]
    assert len(su) == 1 and len(sd) == 1
    assert su[0]["height_change"] == pytest.approx(0.07, abs=0.002)
    assert sd[0]["height_change"] == pytest.approx(-0.07, abs=0.002)
    assert r["modes"][-3:] == ["RW"] * 3
    assert r["mode_sequence"][0] == "RW" and "SU" in r["mode_sequence"]
    json.dumps(r["fsm_transitions"])  # plain numbers


def test_make_controller_knows_fsm(gait):
    from robustwalk.controllers import recovery, step_down, step_up
    from robustwalk.controllers.fsm import THETA_SETS, reflex_thetas

    c = make_controller("fsm", gait, model="detailed")
    assert isinstance(c, FsmWalking) and c.law == "pd" and c.detailed_mods
    assert c.params[O.K_GVC] == GAMMA_VC_DETAILED
    d = make_controller("fsm", gait, model="design")
    assert not d.detailed_mods and d.params[O.K_GVC] == 1.0
    # the reflexes' parameters: the detailed protocol's optima by default, the design
    # protocol's and the printed ones on request
    assert THETA_SETS == ("detailed", "design", "thesis") and c.thetas == "detailed"
    assert reflex_thetas("detailed") == {
        "SD": step_down.load_theta(step_down.STEP_DOWN_DETAILED_PATH),
        "SU": step_up.load_theta(step_up.STEP_UP_DETAILED_PATH),
        "RC": recovery.load_theta(recovery.RECOVERY_DETAILED_PATH)}
    assert reflex_thetas("design") == {"SD": step_down.load_theta(),
                                       "SU": step_up.load_theta(),
                                       "RC": recovery.load_theta()}
    assert reflex_thetas("thesis") == {"SD": THETA_THESIS, "SU": THETA_SU_THESIS,
                                       "RC": recovery.THETA_RC_THESIS}
    from robustwalk.controllers.fsm import SCHEDULE_FULL

    for thetas in ("detailed", "design", "thesis"):
        want = reflex_thetas(thetas)
        f = make_controller("fsm", gait, model="detailed", thetas=thetas)
        assert f.theta_sd == want["SD"]
        # each set is scheduled from the height it was designed for
        assert (f.sd_design_drop, f.su_design_rise) == (SCHEDULE_FULL[thetas]["SD"],
                                                       SCHEDULE_FULL[thetas]["SU"])
        su, rc = want["SU"], want["RC"]
        assert (f.numbers["SU"].k_vc, f.numbers["SU"].k_vd, f.numbers["SU"].q_mls_vr) == \
            su.as_tuple()
        assert (f.numbers["RC"].k_vc, f.numbers["RC"].k_vd, f.numbers["RC"].q_mls_vr) == \
            (rc.k_vc, rc.k_vd, rc.q_mLS_vr)
    with pytest.raises(ValueError, match="thetas"):
        make_controller("fsm", gait, thetas="best")
    with pytest.raises(ValueError, match="thetas"):
        FsmWalking(gait, step_controllers=tagged_controllers(gait), thetas="thesis")


def test_sd_is_scheduled_and_raised_for_its_drop_then_the_transition(gait, start_reading):
    """Sec. 5.3 (B) and (C) in the machine, and our schedule of Theta^SD on the drop: rw's
    values at Delta H, the stored Theta^SD from the design drop (20 cm) on, linear between;
    the swing leg-shape row raised for the drop; the transition built on the Theta walked."""
    from robustwalk.controllers.fsm import SD_DESIGN_DROP, TRANSITION_MODE
    from robustwalk.controllers.step_down import (ThetaSD, raised_swing_row,
                                                  transition_theta)

    fsm = FsmWalking(gait, step_controllers=tagged_controllers(gait),
                     sd_design_drop=SD_DESIGN_DROP)
    fsm.reset(start_reading)
    sd, rw = fsm.numbers["SD"], fsm.numbers["RW"]
    # without sd_design_drop, the schedule of the default set (the detailed one's 10 cm)
    assert FsmWalking(gait, step_controllers=tagged_controllers(gait)).sd_design_drop == 0.10
    rw_theta = ThetaSD.of_gait(gait)
    assert fsm.scheduled_theta_sd(FL.DELTA_H) == rw_theta
    assert fsm.scheduled_theta_sd(SD_DESIGN_DROP) == THETA_THESIS
    assert fsm.scheduled_theta_sd(0.40) == THETA_THESIS
    mid = fsm.scheduled_theta_sd(0.5 * (FL.DELTA_H + SD_DESIGN_DROP))
    np.testing.assert_allclose(mid.vector(), 0.5 * (rw_theta.vector() + THETA_THESIS.vector()))
    fsm._load("SD", -0.25)  # beyond the design drop: the stored Theta, raised for 25 cm
    np.testing.assert_array_equal(fsm.alpha_nominal[[0, 1, 3]], sd.alpha[[0, 1, 3]])
    np.testing.assert_array_equal(fsm.alpha_nominal[ROW_MLS_SW],
                                  raised_swing_row(sd.alpha[ROW_MLS_SW], 0.25))
    assert fsm.alpha_nominal[ROW_MLS_SW, 2] > sd.alpha[ROW_MLS_SW, 2]  # shorter leg: more bend
    assert (fsm.k_vc_nominal, fsm.params[O.K_KVD]) == (sd.k_vc, sd.k_vd)
    fsm._load(TRANSITION_MODE, 0.0)
    th = transition_theta(gait, THETA_THESIS)
    np.testing.assert_allclose(fsm.alpha_nominal[3, 1:5], th.alpha_T)
    assert fsm.k_vc_nominal == th.k_vc
    np.testing.assert_array_equal(fsm.alpha_nominal[ROW_MLS_SW], rw.alpha[ROW_MLS_SW])
    fsm._load("SD", -0.04)  # within Delta H (only the design model's rigid impact gets here)
    np.testing.assert_array_equal(fsm.alpha_nominal, rw.alpha)
    fixed = FsmWalking(gait, step_controllers=tagged_controllers(gait), sd_schedule=False)
    assert fixed.scheduled_theta_sd(0.06) == THETA_THESIS
    # below sd_schedule_from, rw's values; from it on the same share as without the floor
    floor = FsmWalking(gait, step_controllers=tagged_controllers(gait),
                       sd_design_drop=SD_DESIGN_DROP, sd_schedule_from=0.08)
    assert floor.scheduled_theta_sd(math.nextafter(0.08, 0.0)) == rw_theta
    assert floor.scheduled_theta_sd(0.08) == fsm.scheduled_theta_sd(0.08) != rw_theta
    with pytest.raises(ValueError, match="sd_schedule_from"):
        FsmWalking(gait, step_controllers=tagged_controllers(gait), sd_schedule_from=0.04)
    with pytest.raises(ValueError, match="sd_design_drop"):
        FsmWalking(gait, step_controllers=tagged_controllers(gait), sd_design_drop=0.05)


def test_the_blind_20cm_step_down_walks_sd_then_the_transition(gait):
    """``course:stepdown20`` on the detailed model: the landing 20.32 cm down switches SD in
    ((7.4), the estimate within 5 mm), the next step is the transition, then RW."""
    from robustwalk.walkspec import walk

    done = walk(model="detailed", controller="fsm", terrain="course:stepdown20", steps=9)
    r = done.summary
    sd = [e for e in r["fsm_transitions"] if e["event"] == "impact" and e["target"] == "SD"]
    assert len(sd) == 1 and sd[0]["height_change"] == pytest.approx(-0.2032, abs=0.005)
    k = sd[0]["step"]
    assert r["modes"][k] == "SD" and r["modes"][k + 1] == "SD->RW"
    assert set(r["modes"][k + 2:]) == {"RW"}
    assert r["outcome"] == "completed"


def test_an_early_contact_is_confirmed_before_re_and_a_graze_keeps_the_mode(gait):
    """fsm_logic choice (i) on the detailed model (random:105 at 2-6.5 cm, a trailing shin
    on a riser corner): every early contact is decided confirm_time after it, RE only where
    the leg lagged by block_lag; with confirm_time = 0 the same contact is RE at once (the
    thesis's (6.15))."""
    from robustwalk.walkspec import WalkSpec, run_walk

    run = run_walk(WalkSpec(model="detailed", controller="fsm", terrain="random:105:0.02:0.065",
                            steps=11))
    th = run.controller.thresholds
    decided = [t for t in run.controller.transitions if "lag" in t]
    assert any(t["guard"] == FL.GRAZE for t in decided)
    for t in decided:
        assert (t["target"] == "RE") == (t["lag"] >= th.block_lag)
        assert t["guard"] in (FL.GRAZE, FL.EARLY_TRIP_615)
    first = decided[0]
    at_once = FsmWalking(gait, law="pd", gamma_vc=GAMMA_VC_DETAILED, detailed_mods=True,
                         thresholds=FL.Thresholds.for_gait(gait.theta_plus, gait.theta_minus,
                                                           confirm_time=0.0))
    start, _ = detailed_start(gait, run.terrain)
    simulate(DetailedModel(), at_once, start, terrain=run.terrain, steps=11)
    same = [t for t in at_once.transitions if abs(t["t"] - first["t"] + th.confirm_time) < 2e-3]
    assert same and same[0]["target"] == "RE" and "lag" not in same[0]


def test_an_early_contact_waits_for_its_confirmation(gait, start_reading):
    """(i) in the controller, synthetic readings: the contact asks to be woken confirm_time
    later and keeps the mode; woken with the swing leg where it was heading it is a graze,
    held back by block_lag it is RE (App. F from the phase reached)."""
    for lag, mode in ((0.0, "RW"), (0.003, "RE")):
        fsm = FsmWalking(gait, step_controllers=tagged_controllers(gait))
        fsm.reset(start_reading)
        trip = reading_at(gait, 0.3, shin=True, stance_reading=start_reading)
        trip.dq = np.zeros_like(trip.dq)  # the leg at rest: it should stay where it is
        fsm.on_event(trip, "shin_contact")
        assert fsm.mode == "RW" and fsm.wake_time == pytest.approx(
            trip.t + fsm.thresholds.confirm_time)
        later = copy.copy(trip)
        later.t = fsm.wake_time
        later.q = trip.q.copy()
        later.q[L.LEG_BLOCK + L.LA] -= lag
        fsm.wake_time = None  # as the simulator does
        fsm.on_event(later, "wake")
        assert fsm.mode == mode and fsm.transitions[-1]["lag"] == pytest.approx(lag)
        assert len(fsm.elevations) == (mode == "RE")
    fsm.on_event(trip, "shin_contact")  # in RE: absorbed, nothing pending
    assert fsm.wake_time is None


def test_su_is_scheduled_on_the_rise(gait, start_reading):
    """Ours, as the step-down schedule: rw's numbers at Delta H, SU's from its design rise
    (10 cm) on, linear between; off with su_schedule=False."""
    from robustwalk.controllers.fsm import SU_DESIGN_RISE

    fsm = FsmWalking(gait, step_controllers=tagged_controllers(gait),
                     su_design_rise=SU_DESIGN_RISE)
    rw, su = fsm.numbers["RW"], fsm.numbers["SU"]
    assert fsm.step_numbers("SU", SU_DESIGN_RISE) is su
    low = fsm.step_numbers("SU", FL.DELTA_H)
    # w = 0: rw + 0 (SU - rw) is rw's numbers to the bit, on any CPU
    np.testing.assert_array_equal(low.alpha, rw.alpha)
    assert (low.k_vc, low.k_vd, low.q_mls_vr) == (rw.k_vc, rw.k_vd, rw.q_mls_vr)
    mid = fsm.step_numbers("SU", 0.5 * (FL.DELTA_H + SU_DESIGN_RISE))
    np.testing.assert_allclose(mid.alpha, 0.5 * (rw.alpha + su.alpha))
    assert mid.k_vc == pytest.approx(0.5 * (rw.k_vc + su.k_vc))
    fixed = FsmWalking(gait, step_controllers=tagged_controllers(gait), su_schedule=False)
    assert fixed.step_numbers("SU", 0.06) is fixed.numbers["SU"]
    with pytest.raises(ValueError, match="su_design_rise"):
        FsmWalking(gait, step_controllers=tagged_controllers(gait), su_design_rise=0.04)
