"""The recovery controller Theta^RC (Sec. 6.2.1, (6.6)-(6.14)), its late-trip protocol and its
design-model optimisation (``robustwalk.reflexes.theta_rc``, package data
``robustwalk/data/recovery.json``)."""

import json
import math

import numpy as np
import pytest

from robustwalk import layout as L
from robustwalk.controllers import outputs as O
from robustwalk.controllers.fsm_logic import S_EARLY, q_early_for
from robustwalk.gait import load_gait
from robustwalk.controllers.recovery import (ALPHA_T_INDEX, Q_LS_LANDING, RECOVERY_PATH,
                                             THETA_RC_THESIS, Recovery, ThetaRC, load_theta,
                                             rc_swing_rows)
from robustwalk.controllers.regular import RegularWalking
from robustwalk.reflexes import theta_rc as R
from robustwalk.gait.section import design_model, one_step
from robustwalk.kinematics import toe_position
from robustwalk.simulator import DesignState, simulate
from robustwalk.terrain import flat

#: q_early of the stored gait (``fsm_logic.q_early_for``)
Q_EARLY = q_early_for(load_gait().theta_plus, load_gait().theta_minus)


@pytest.fixture(scope="module")
def gait():
    return load_gait()


@pytest.fixture(scope="module")
def stored():
    with open(RECOVERY_PATH) as fh:
        return json.load(fh)


@pytest.fixture(scope="module")
def t1(gait, stored):
    """The protocol at the stored riser position (one detailed-model walk)."""
    return R.protocol(gait, stored["trip"]["riser_x"])[0]


# --- Theta^RC and the controller ---------------------------------------------------------------

def test_theta_has_the_eight_numbers_of_6_10():
    """(6.6): the torso row's 6 coefficients but the last, and the 3 numbers of (5.7)."""
    assert ALPHA_T_INDEX == (0, 1, 2, 3, 4)
    assert THETA_RC_THESIS.vector().tolist() == [-0.0910, -0.1702, 0.0655, -0.2912, -0.1901,
                                                 1.2421, 0.3, 2.7]
    th = ThetaRC.from_vector(THETA_RC_THESIS.vector())
    assert th == THETA_RC_THESIS and ThetaRC.from_dict(th.to_dict()) == th
    with pytest.raises(ValueError):
        ThetaRC((0.1, 0.2, 0.3, 0.4), 1.0, 0.1, 2.7)
    with pytest.raises(AttributeError):
        th.k_vc = 3.0  # frozen


def test_with_rws_values_and_rws_swing_rows_rc_is_rw(gait):
    """The contract: Theta^RC = rw's values without our swing rows gives rw's params and,
    walked, rw's torques."""
    rw = RegularWalking(gait)
    rc = Recovery(gait, ThetaRC.of_gait(gait), swing_rows=False)
    assert rc.mode == "RC" and rw.mode == "RW"
    np.testing.assert_array_equal(rc.params, rw.params)
    np.testing.assert_array_equal(rc.alpha_nominal, rw.alpha_nominal)
    assert rc.k_vc_nominal == rw.k_vc_nominal
    runs = [simulate(design_model(), c, DesignState(np.array(gait.fixed_point)), terrain=flat(),
                     steps=2) for c in (rw, rc)]
    np.testing.assert_array_equal(runs[0].u, runs[1].u)


def test_rc_changes_the_torso_but_its_last_the_compliance_and_the_swing_rows(gait):
    rw, rc = RegularWalking(gait), Recovery(gait, THETA_RC_THESIS)
    diff = set(np.flatnonzero(rc.params != rw.params))
    allowed = {O.K_ALPHA + 6 * 3 + k for k in ALPHA_T_INDEX} | {O.K_KVC, O.K_KVD, O.K_QVR}
    allowed |= {O.K_ALPHA + 6 * r + k for r in (1, 2) for k in range(6)}
    assert diff <= allowed
    assert rc.alpha[3, 5] == rw.alpha[3, 5]  # the last torso coefficient is rw's
    np.testing.assert_array_equal(rc.alpha[3, :5], THETA_RC_THESIS.alpha_T)
    assert rc.k_vc_nominal == THETA_RC_THESIS.k_vc


def test_the_swing_rows_rule(gait):
    """rw's swing leg angle; App. F from s0 = 0 on the leg-shape motor, its landing held at
    23 deg of leg shape (the middle of (6.14)) times gamma_LS->mLS = 31.42."""
    a = np.asarray(gait.alpha, float).reshape(4, 6)
    la, mls = rc_swing_rows(a)
    np.testing.assert_array_equal(la, a[1])
    assert mls[0] == a[2, 0]
    np.testing.assert_allclose(mls[1:4], [30.0, 30.0, 18.0])
    assert mls[4] == mls[5] == pytest.approx(31.42 * math.radians(23.0))
    assert Q_LS_LANDING == pytest.approx(math.radians(23.0))


def test_s1_is_where_the_orbits_swing_toe_passes_the_stance_toe(gait):
    """S1_RC's reason (reflexes.theta_rc): on the stored orbit the swing toe passes the stance toe
    within 0.02 of s = 0.45."""
    tr = one_step(gait, np.array(gait.fixed_point), record=True)
    P = L.pack(design_model().params, first="left")
    n = len(tr.t) - 1
    rel = np.array([toe_position(tr.q[i], P, 1)[0] - toe_position(tr.q[i], P, 0)[0]
                    for i in range(n)])
    i = int(np.flatnonzero(rel > 0.0)[0])
    s = (math.pi - tr.q[i, L.LA] - tr.q[i, L.TORSO] - gait.theta_plus) / (
        gait.theta_minus - gait.theta_plus)
    assert abs(s - R.S1_RC) < 0.02
    assert R.S2_RC == S_EARLY


# --- the protocol -----------------------------------------------------------------------------

def test_the_protocols_trip_is_late_and_lands_on_the_lower_tread(gait, stored, t1):
    """The swing shin meets the riser with s >= s_early and q_LA_sw + q_T >= q_early (6.5),
    read off the recorded sample independently of the protocol's code; the foot then lands on
    the lower tread, behind the riser, and x_s(t1) is a valid rigid impact there."""
    trip = t1.trip
    tr = trip.trajectory
    ev = next(e for e in tr.events if e["kind"] == "shin_contact" and e["leg"] == "swing")
    i = int(np.searchsorted(tr.t, ev["t"] - 1e-9))
    assert tr.switches[i, 3]  # the swing shin switch is closed at that sample
    theta = math.pi - tr.q[i, L.LA] - tr.q[i, L.TORSO]
    s = (theta - gait.theta_plus) / (gait.theta_minus - gait.theta_plus)
    q_abs = tr.q[i, L.LEG_BLOCK + L.LA] + tr.q[i, L.TORSO]
    assert s >= S_EARLY and q_abs >= Q_EARLY
    assert trip.contact["s"] == pytest.approx(s) and trip.contact["late"]
    land = trip.landing()
    assert abs(land["y"]) < R.TREAD_TOL and land["x"] < trip.riser_x
    assert t1.valid and t1.state.anchor[1] == 0.0
    assert t1.state.anchor[0] == pytest.approx(land["x"], abs=0.005)
    # the stored scan's rule picks the stored position, and its band is the late trips only
    rows = stored["trip"]["scan"]
    assert R.protocol_riser_x(rows) == stored["trip"]["riser_x"]
    for r in rows:
        if r["contact"] is not None:
            assert r["late"] == (r["contact"]["s"] >= S_EARLY and r["contact"]["q_abs"] >= Q_EARLY)


def test_the_two_scenarios_end_on_their_switching_surfaces(gait, t1):
    """Stored Theta^RC from x_s(t1), each scenario on its S^H alone (reflexes.surface): (a) the
    swing toe rises above the 10 cm top and lands on it, (b) lands on the ground ahead; t2a
    comes before t2b."""
    fig, trs = R.evaluate(gait, load_theta(), t1)
    assert trs["a"].step_start_states[1].anchor[1] == pytest.approx(R.OBSTACLE_H)
    assert trs["b"].step_start_states[1].anchor[1] == 0.0
    for tr in trs.values():
        assert tr.step_start_states[1].anchor[0] > t1.state.anchor[0]
    assert fig["t2a"] < trs["b"].t[-1]
    assert fig["landed_a"] and fig["landed_b"]


def test_margins_signs_on_a_hand_checked_case():
    """Each margin by hand: met >= 0, violated < 0, at the Sec. 6.2.1 settings."""
    fig = {"p2h_t2": 0.2, "max_friction_ratio": 0.7, "min_normal_force": 350.0, "s_t2": 0.85,
           "added_unloading_margin": 5.0,
           "max_torso_rate": math.radians(230.0), "dqT_t2b": -math.radians(120.0),
           "qT_t2b": math.radians(-12.0), "dqT_t2a": 0.0, "min_dqLA_sw_mid": 0.1,
           "min_dqLA_sw_early": math.radians(-350.0), "min_toe_height_mid": 0.12,
           "qLS_sw_t2b": math.radians(18.0), "landed_a": True, "landed_b": False}
    m = R.margins(fig)
    assert m["swing_toe_ahead"] == pytest.approx(0.2)
    assert m["friction"] == pytest.approx(-0.1)  # 0.6 - 0.7
    assert m["normal_force"] == pytest.approx(50.0)  # 350 - 300
    assert m["no_premature_impact"] == pytest.approx(-0.05)  # 0.85 - 0.9
    assert m["torso_rate"] == pytest.approx(math.radians(10.0))  # 240 - 230 deg/s
    assert m["torso_rate_t2b"] == pytest.approx(math.radians(-5.0))  # 115 - |-120|
    assert m["torso_angle_t2b"] == pytest.approx(math.radians(-2.0))  # -12 - (-10)
    assert m["torso_pitching_forward_t2a"] == 0.0  # (6.9) is <= 0: met at zero
    assert m["landed_on_top_a"] == 0.0 and m["landed_b"] == -1.0
    assert [c[0] for c in R.CONSTRAINTS] == list(m)
    # (6.11)-(6.14): the hand-tuning criteria, reported, not constraints
    m = {c["name"]: c["margin"] for c in R.hand_tuning_report(fig)}
    assert m["swing_leg_advancing"] == pytest.approx(0.1)
    assert m["swing_leg_backward_rate"] == pytest.approx(math.radians(-10.0))
    assert m["toe_clearance"] == pytest.approx(0.02)
    assert m["swing_leg_shape_t2b_low"] == pytest.approx(math.radians(-2.0))
    assert m["swing_leg_shape_t2b_high"] == pytest.approx(math.radians(8.0))
    assert not {c[1] for c in R.CONSTRAINTS} & {"(6.11)", "(6.12)", "(6.13)", "(6.14)"}


# --- the stored optimum -------------------------------------------------------------------------

def test_the_stored_file_has_the_settings_and_the_figures(stored):
    s = stored["settings"]
    assert (s["delta"], s["gamma_qT_deg_s"], s["C"], s["mu_s"]) == (0.1, 240.0, 300.0, 0.6)
    assert (s["gamma_qT_rc_deg_s"], s["gamma_qT_end_deg"], s["gamma_dqLAsw_deg_s"]) == (
        115.0, -10.0, -340.0)
    assert s["obstacle_h"] == 0.10 and s["qLS_sw_t2b_band_deg"] == [20.0, 26.0]
    assert [c["equation"] for c in stored["constraints"]] == [
        "(5.10)", "(5.11)", "(5.12)", "(5.13)", "(5.14)", "ours", "(6.7)", "(6.8)", "(6.9)",
        "ours", "ours"]
    assert [c["equation"] for c in stored["hand_tuning"]] == [
        "(6.11)", "(6.12)", "(6.13)", "(6.14)", "(6.14)"]
    assert stored["feasible"] == all(c["met"] for c in stored["constraints"])
    assert stored["evaluations"] == sum(r["evaluations"] for r in stored["runs"])
    assert {r["start"] for r in stored["runs"]} == {"rw", "thesis"}
    for r in stored["runs"]:  # (5.7) a shock absorber
        assert r["theta"]["k_vc"] >= 0.0 and r["theta"]["k_vd"] >= 0.0


def test_the_stored_theta_re_evaluates_to_the_stored_figures(gait, t1, stored):
    rep = R.report(gait, load_theta(), t1)
    assert rep["feasible"] == stored["feasible"]
    assert rep["J_deg"] == pytest.approx(stored["objective"]["J_deg"], abs=1e-9)
    for got, want in zip(rep["constraints"], stored["constraints"]):
        assert got["name"] == want["name"]
        assert got["margin"] == pytest.approx(want["margin"], rel=1e-9, abs=1e-9)
    np.testing.assert_allclose(t1.state.x, stored["t1"]["state"], atol=1e-12)


@pytest.mark.slow
def test_re_running_the_optimisation_from_the_stored_start_regenerates_the_stored_optimum(
        gait, t1, stored):
    """Held to what it must satisfy on any machine, not to its iterate
    (``reflexes.theta_search``, "Regeneration on another machine"): COBYLA stops by its
    trust-region rule, the kept point is feasible with every margin >= 0, and its J is within
    REGENERATED_J_RTOL of the stored optimum's."""
    from robustwalk.reflexes.theta_search import REGENERATED_J_RTOL

    run = next(r for r in stored["runs"] if r["start"] == stored["start"])
    r = R.optimise_from(gait, ThetaRC.from_dict(run["start_theta"]), t1,
                   maxfev=stored["maxfev_per_start"])
    assert r["converged"] and r["feasible"] == stored["feasible"] is True
    rep = R.report(gait, r["theta"], t1)
    assert rep["feasible"] and all(c["margin"] >= 0.0 for c in rep["constraints"])
    assert rep["J_deg"] == pytest.approx(stored["objective"]["J_deg"], rel=REGENERATED_J_RTOL)


def test_the_command_checks_the_stored_theta_and_refuses_a_bad_budget(capsys, stored):
    from robustwalk.reflexes.optimise_recovery import main

    assert main(["--check", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["feasible"] == stored["feasible"]
    assert main(["--write", "--maxfev", "1"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "maxfev" in err


@pytest.mark.slow
def test_re_running_the_scan_reproduces_the_stored_band_and_riser(gait, stored):
    """The protocol's scan (26 detailed-model rw walks) gives the stored late/tread flags, trip
    phases and riser position."""
    rows = R.scan(gait)
    want = stored["trip"]["scan"]
    assert [r["riser_x"] for r in rows] == [r["riser_x"] for r in want]
    for got, w in zip(rows, want):
        assert (got["late"], got["on_lower_tread"]) == (w["late"], w["on_lower_tread"])
        if w["contact"] is not None:
            assert got["contact"]["s"] == pytest.approx(w["contact"]["s"], abs=1e-9)
    assert R.protocol_riser_x(rows) == stored["trip"]["riser_x"]
