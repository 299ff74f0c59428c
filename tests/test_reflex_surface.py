"""The rule the reflex designs walk [t1, t2] by (``robustwalk.reflexes.surface``): the landing
spring free at t1's impact (``models.impact_map.impact_spring_free``), the step on S^H alone, and
(5.11)-(5.12) asked where the reflex could meet them."""

import json
import math

import numpy as np
import pytest

from robustwalk import layout as L
from robustwalk.controllers import recovery, step_down, step_up
from robustwalk.controllers.outputs import design_state
from robustwalk.controllers.regular import RegularWalking
from robustwalk.gait import load_gait
from robustwalk.gait.section import design_model
from robustwalk.models import design as D
from robustwalk.models import impact_map as IM
from robustwalk.models._generated import detailed_mass_matrix_and_bias
from robustwalk.kinematics import ANGLE_MATRIX, point_in
from robustwalk.reflexes import surface
from robustwalk.reflexes import theta_rc as R
from robustwalk.reflexes import theta_sd as SD
from robustwalk.reflexes import theta_su as SU
from robustwalk.simulator import SimOptions, simulate


@pytest.fixture(scope="module")
def gait():
    return load_gait()


@pytest.fixture(scope="module")
def drop(gait):
    return SD.drop(gait)


@pytest.fixture(scope="module")
def pre_impact(gait):
    """The design state at the last sample before rw's toe lands after a 20 cm drop (stance
    chart, anchor): the swing toe 20 cm below where it took off, falling."""
    d = SD.drop(gait)
    tr = d.trajectory
    i = int(np.flatnonzero(tr.step[:-1] == 0)[-1])
    st = tr.step_start_states[0]
    return design_state(tr.q[i], tr.dq[i]), design_model().chart(st.stance), st.anchor


def _nine(x, chart, anchor):
    """M_9, J_sw (9 coordinates) and the pre-impact rates, as impact_spring_free builds them."""
    qe, dqe, _, _ = D.extended_state(x[:6], x[6:], chart.P, chart.A, chart.c, anchor)
    T9 = IM._embedding_spring_free(chart.P, chart.T)
    q9, dq9 = np.r_[qe, 0.0], np.r_[dqe, 0.0]
    M13, _ = detailed_mass_matrix_and_bias(T9 @ q9, np.zeros(13), chart.P)
    _, J, _ = point_in(q9, dq9, chart.P, np.ascontiguousarray(ANGLE_MATRIX @ T9), chart.c,
                       D.E_HIP_X, D.E_HIP_Y, 1, 2, 0.0,
                       chart.P[L.GLOBAL_SIZE + L.LEG_SIZE + L.L_LEN_SH])
    return T9.T @ M13 @ T9, J, dq9


def test_the_free_spring_impact_balances_momentum_and_stops_the_toe(pre_impact):
    """(3.11) in 9 coordinates: M_9 (dq+ - dq-) = J' dF, J dq+ = 0, the spring opening."""
    x, chart, anchor = pre_impact
    _, dqe_plus, rate, impulse, _ = IM.impact_spring_free(x, chart, anchor)
    M9, J, dq9 = _nine(x, chart, anchor)
    dq9_plus = np.r_[dqe_plus, rate]
    np.testing.assert_allclose(M9 @ (dq9_plus - dq9), J.T @ impulse, atol=1e-9)
    np.testing.assert_allclose(J @ dq9_plus, 0.0, atol=1e-12)
    assert rate > 0.0 and impulse[1] > 0.0


def test_the_locked_impact_dissipates_more_and_spins_the_motor(pre_impact):
    """Locking the spring is one constraint more on a plastic impact, so it loses more kinetic
    energy (Bertrand's theorem); both lose some. Free, the shin's impulse goes into the
    spring pulley, not through a rigid cable into the leg-shape motor."""
    x, chart, anchor = pre_impact
    M9, _, dq9 = _nine(x, chart, anchor)
    _, free, rate, _, _ = IM.impact_spring_free(x, chart, anchor)
    _, locked, _, _ = D.impact(x, chart.P, chart.T, chart.A, chart.c, chart.R, anchor)
    ke = [0.5 * v @ M9 @ v for v in (dq9, np.r_[free, rate], np.r_[locked, 0.0])]
    assert ke[0] > ke[1] > ke[2]
    # the landing leg is the swing leg before relabelling: its leg-shape motor
    assert abs(free[L.S_MLS_SW]) < 0.2 * abs(locked[L.S_MLS_SW])
    x_plus, _, _, info = IM.impact_map(x, chart, anchor, "free")
    assert x_plus[6 + L.S_BSP_ST] == info["landing_spring_rate"] == rate
    with pytest.raises(ValueError, match="landing_spring"):
        IM.impact_map(x, chart, anchor, "stiff")


def test_the_reflex_walks_use_the_free_spring_and_read_forces_themselves(gait, drop):
    """The SD step from x_s(t1): the default options end it at the first unloaded sample, the
    reflex walk's (min_normal_force = -inf) walk it to its impact."""
    model = surface.reflex_model()
    assert model.landing_spring == "free" and design_model().landing_spring == "locked"
    ctrl = step_down.StepDown(gait, step_down.load_theta())
    stopped = simulate(model, ctrl, drop.t1_state, terrain=drop.terrain, steps=1,
                       options=SimOptions(friction_limit=math.inf))
    assert [e["kind"] for e in stopped.events if e.get("terminal")] == ["stance_toe_unloaded"]
    fig, tr = SD.evaluate(gait, step_down.load_theta(), drop)
    assert tr.steps == 1 and fig["completed"]


def test_a_step_on_S_H_from_below_rises_above_it_and_lands_on_it(gait):
    """SU's approach leaves the swing toe on the lower tread, the surface 10 cm above it: the
    toe is judged against S^H once it has risen above it, and the step ends on it."""
    a = SU.approach(gait)
    assert surface.swing_toe_height(a.t1) < SU.HEIGHT
    tr = surface.walk_step(RegularWalking(gait), a.t1, SU.HEIGHT)
    assert tr.steps == 1 and tr.step_start_states[1].anchor[1] == SU.HEIGHT
    chart = surface.reflex_model().chart(a.t1.stance)
    heights = [D.swing_toe(design_state(tr.q[i], tr.dq[i]), chart.P, chart.A, chart.c,
                           a.t1.anchor)[0][1] for i in range(len(tr.t) - 1)]
    assert max(heights) > SU.HEIGHT


def _protocols(gait):
    d = SD.drop(gait)
    yield "SD", lambda th: SD.evaluate(gait, th, d)[1], step_down.load_theta(), SD.C_MIN
    a = SU.approach(gait)
    yield "SU", lambda th: SU.evaluate(gait, th, a)[1], step_up.load_theta(), SU.MIN_NORMAL
    rc_riser = json.loads(recovery.RECOVERY_PATH.read_text())["trip"]["riser_x"]
    t1, _ = R.protocol(gait, rc_riser)
    yield "RC", lambda th: R.evaluate(gait, th, t1)[1]["b"], recovery.load_theta(), R.C_MIN


def test_the_transient_is_what_no_stance_torque_could_load(gait):
    """Rule 3 by its definition, on each design's walk with its stored Theta: every
    transient sample has a best stance-torque F_n below C, the first held one at least C; on
    the transient the reflex unloads the toe no more than idle stance motors would (the
    stored optima are feasible). After a 20 cm drop the post-impact sample is in it whatever
    the motors do (F_n < 0 at best)."""
    for name, walk, theta, c_min in _protocols(gait):
        tr = walk(theta)
        sel = np.flatnonzero(tr.step[:-1] == 0)
        n, margin = surface.transient(tr, sel, c_min)
        st = tr.step_start_states[0]
        chart = surface.reflex_model().chart(st.stance)
        best = [surface.best_normal_force(design_state(tr.q[i], tr.dq[i]), tr.u[i], chart,
                                          st.anchor) for i in sel[:n + 1]]
        assert all(b < c_min for b in best[:n]) and best[n] >= c_min, name
        assert margin >= 0.0, name
        if name == "SD":
            assert n >= 1 and best[0] < 0.0


def test_best_and_idle_forces_bracket_the_walked_force(gait, drop):
    """F_n is affine in the stance torques: the walked sample's force lies between the
    extremes the box allows, and idle motors give the force at zero stance torque."""
    _, tr = SD.evaluate(gait, step_down.load_theta(), drop)
    st = tr.step_start_states[0]
    chart = surface.reflex_model().chart(st.stance)
    for i in (0, 5, 50):
        x, u = design_state(tr.q[i], tr.dq[i]), tr.u[i]
        best = surface.best_normal_force(x, u, chart, st.anchor)
        _, f = D.stance_dynamics(x, u, chart.P, chart.T, chart.A, chart.c, chart.R, st.anchor,
                                 True)
        assert f[1] <= best + 1e-6
        idle = u.copy()
        idle[:2] = 0.0
        _, f0 = D.stance_dynamics(x, idle, chart.P, chart.T, chart.A, chart.c, chart.R,
                                  st.anchor, True)
        assert surface.idle_normal_force(x, u, chart, st.anchor) == pytest.approx(f0[1])


@pytest.mark.parametrize("module, path", [(SD, step_down.STEP_DOWN_PATH),
                                          (SU, step_up.STEP_UP_PATH),
                                          (R, recovery.RECOVERY_PATH)])
def test_every_stored_optimum_states_the_rule_and_is_feasible(module, path):
    stored = json.loads(path.read_text())
    s = stored["settings"]
    assert s["landing_spring"] == surface.LANDING_SPRING and s["walked_on"].startswith("S^H")
    assert stored["feasible"] and all(c["met"] for c in stored["constraints"])
    assert "no_added_unloading" in [c["name"] for c in stored["constraints"]]
    assert [c[0] for c in module.CONSTRAINTS] == [c["name"] for c in stored["constraints"]]
