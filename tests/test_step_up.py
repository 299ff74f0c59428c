"""The step-up controller SU (Sec. 6.1) and its stored design-model optimum
(``robustwalk/data/step_up.json``, ``python -m robustwalk.reflexes.optimise_step_up --write``)."""

import json
import math

import numpy as np
import pytest

from robustwalk.controllers import outputs as O
from robustwalk.controllers.outputs import design_state
from robustwalk.controllers.regular import RegularWalking
from robustwalk.controllers.step_up import (ALPHA_MLS_SW_THESIS, STEP_UP_PATH, THETA_RW,
                                            StepUp, StepUpApproach, SwitchAtStep, ThetaSU,
                                            approach_swing_row, load_theta, su_swing_rows)
from robustwalk.controllers.interface import Sensors
from robustwalk.gait import load_gait
from robustwalk.reflexes import theta_su as G
from robustwalk.gait.robustness import height_change_walk
from robustwalk.gait.section import design_model
from robustwalk.models import design as D


@pytest.fixture(scope="module")
def gait():
    return load_gait()


@pytest.fixture(scope="module")
def stored():
    return json.loads(STEP_UP_PATH.read_text())


def _reading(x, step=0):
    q = np.zeros(13)
    dq = np.zeros(13)
    from robustwalk import layout as L
    for i in range(6):
        q[L.DESIGN_FROM_DETAILED[i]] = x[i]
        dq[L.DESIGN_FROM_DETAILED[i]] = x[6 + i]
    return Sensors(t=0.0, q=q, dq=dq, toe_switch=(True, False), shin_switch=(False, False),
                   stance="left",
                   step=step, step_time=0.0)


def test_with_rw_values_and_no_swing_modification_su_is_rw(gait):
    """The contract: SU with Theta^SU = alpha_vc^RW (7.1) and rw's swing rows is rw."""
    su = StepUp(gait, THETA_RW, swing_modification=False)
    rw = RegularWalking(gait)
    assert su.mode == "SU" and rw.mode == "RW"
    np.testing.assert_array_equal(su.params, rw.params)
    rng = np.random.default_rng(11)
    x0 = np.array(gait.fixed_point, float)
    for _ in range(5):
        x = x0 + 0.02 * rng.standard_normal(12)
        for c in (su, rw):
            c.reset(_reading(x))
        y1, dy1, s1 = su.output_values(_reading(x).q, _reading(x).dq)
        y2, dy2, s2 = rw.output_values(_reading(x).q, _reading(x).dq)
        np.testing.assert_array_equal(y1, y2)
        np.testing.assert_array_equal(dy1, dy2)
        assert s1 == s2
        np.testing.assert_array_equal(su.torques(_reading(x)), rw.torques(_reading(x)))


def test_su_sets_theta_and_the_swing_rows_by_the_rule(gait):
    th = ThetaSU(1.2, 0.14, 2.6)
    su = StepUp(gait, th)
    assert (su.params[O.K_KVC], su.params[O.K_KVD], su.params[O.K_QVR]) == th.as_tuple()
    la, mls = su_swing_rows(gait.alpha)
    np.testing.assert_array_equal(su.alpha[1], la)
    np.testing.assert_array_equal(su.alpha[2], mls)
    rw = np.asarray(gait.alpha, float)
    assert la[0] == rw[1, 0] and mls[0] == rw[2, 0] and mls[5] == rw[2, 5]  # the ends are ours
    assert la[1] < rw[1, 0]  # the leg moved backward at the start
    assert tuple(mls[2:5]) == ALPHA_MLS_SW_THESIS[2:5]  # the thesis's knee bend
    np.testing.assert_array_equal(su.alpha[[0, 3]], rw[[0, 3]])  # torso (and row 0) rw's
    # the approach row is App. F's elevation from s0 = 0
    np.testing.assert_array_equal(approach_swing_row(gait.alpha)[[0, 4, 5]], rw[2, [0, 4, 5]])
    assert tuple(approach_swing_row(gait.alpha)[1:4]) == (30.0, 30.0, 18.0)


def test_the_stored_theta_walks_up_the_10cm_step_as_recorded(gait, stored):
    """Re-evaluated from the stored Theta^SU: the approach lands on the tread, SU walks the
    step on S^H (the upper tread) to its impact there; every constraint's margin is the one
    stored, all met."""
    a = G.approach(gait)
    assert a.t1 is not None and a.t1.anchor[1] == pytest.approx(G.HEIGHT)
    rep = G.report(gait, load_theta(), a)
    assert rep["feasible"] == stored["feasible"] is True
    for got, want in zip(rep["constraints"], stored["constraints"]):
        assert got["name"] == want["name"]
        assert got["margin"] == pytest.approx(want["margin"], rel=1e-9, abs=1e-9)
    assert rep["J_deg"] == pytest.approx(stored["objective"]["J_deg"], rel=1e-9)
    _, tr = G.evaluate(gait, load_theta(), a)
    assert tr.steps == 1 and tr.step_start_states[1].anchor[1] == pytest.approx(G.HEIGHT)
    s = stored["settings"]
    assert (s["C"], s["mu_s"], s["delta"], s["gamma_qT_deg_s"]) == (200.0, 0.5, 0.07, 180.0)


def _toe_heights_at_riser(gait, controller, height):
    """Per step: the swing toe's lowest height while it is within 1 cm of the riser's x
    (behind or above the corner), from the recorded samples."""
    walk = height_change_walk(gait, gait.fixed_point, height, 1, controller=controller)
    tr = walk.trajectory
    model = design_model()
    out = {}
    for k in range(tr.steps + 1):
        start = tr.step_start_states[k]
        chart = model.chart(start.stance)
        lo = math.inf
        for i in np.flatnonzero(tr.step[:len(tr.t) - 1] == k):
            p, _ = D.swing_toe(design_state(tr.q[i], tr.dq[i]), chart.P, chart.A, chart.c,
                               start.anchor)
            if abs(p[0] - walk.riser_x) <= 0.01:
                lo = min(lo, float(p[1]))
        out[k] = lo
    return walk, out


def test_the_swing_modification_keeps_the_toe_above_the_risers_corner(gait):
    """Kinematics of the recorded swing toe on the real riser (design model): with the
    approach row over [t0, t1] and SU's rows over [t1, t2] the toe passes the riser's x above
    its top (10 cm) in both steps; with rw's rows in the SU step the toe from the lower tread
    strikes the riser. (The optimisation walks [t1, t2] on S^H alone; this is the check that
    its swing rows suit the real step.)"""
    theta = load_theta()
    walk, low = _toe_heights_at_riser(gait, SwitchAtStep(StepUpApproach(gait),
                                                         StepUp(gait, theta), at=1), 0.10)
    assert walk.outcome == "completed" and walk.trajectory.step_modes[:2] == ["RW", "SU"]
    assert low[0] > 0.10 and low[1] > 0.10
    plain = SwitchAtStep(StepUpApproach(gait), StepUp(gait, theta, swing_modification=False),
                         at=1)
    walk2 = height_change_walk(gait, gait.fixed_point, 0.10, 1, controller=plain)
    assert walk2.failure_kind == "riser_contact" and walk2.failure_step == 1


def test_rw_trips_on_the_riser_before_t1(gait):
    assert G.approach(gait, modified=False).failure_kind == "riser_contact"


@pytest.mark.slow
def test_the_stored_optimum_is_regenerated(gait, stored):
    """The design re-run (both starts, the stored budget), held to what it must satisfy on any
    machine, not to its iterate (``reflexes.theta_search``, "Regeneration on another
    machine"): both runs stop by COBYLA's trust-region rule, the kept Theta^SU is feasible with
    every margin >= 0, and its J is within REGENERATED_J_RTOL of the stored optimum's (the two
    starts converge 0.02 % apart, and which one is kept moves between machines)."""
    from robustwalk.reflexes.theta_search import REGENERATED_J_RTOL

    rec = G.optimise(gait, maxfev=stored["maxfev_per_start"])
    assert all(run["converged"] for run in rec["runs"])
    assert rec["feasible"] and all(c["margin"] >= 0.0 for c in rec["constraints"])
    assert rec["objective"]["J_deg"] == pytest.approx(stored["objective"]["J_deg"],
                                                     rel=REGENERATED_J_RTOL)
