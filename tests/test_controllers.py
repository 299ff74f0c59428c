"""The virtual-constraint controllers: outputs (5.1)-(5.5), the virtual compliance (5.7),
computed torque and PD laws, sensing, and convergence of the outputs within a step."""

import math

import numpy as np
import pytest

from robustwalk import layout as L
from robustwalk.controllers.interface import Sensors
from robustwalk.controllers.registry import make_controller
from robustwalk.controllers.baseline import Baseline
from robustwalk.controllers.regular import RegularWalking
from robustwalk.controllers import outputs as O
from robustwalk.controllers.model import affine, model_block
from robustwalk.gait import load_gait
from robustwalk.models import design as D
from robustwalk.simulator import DesignModel, DesignState, SimOptions, simulate


@pytest.fixture(scope="module")
def gait():
    return load_gait()


@pytest.fixture(scope="module")
def model():
    return DesignModel()


def _reading(model, x):
    chart = model.chart("left")
    return D.to_detailed(x, chart, np.zeros(2))


def test_affine_model_does_not_depend_on_anchor(gait, model):
    chart = model.chart("left")
    x = np.array(gait.fixed_point, float)
    a = D.affine_dynamics(x, chart.P, chart.T, chart.A, chart.c, chart.R, np.zeros(2))
    b = D.affine_dynamics(x, chart.P, chart.T, chart.A, chart.c, chart.R, np.array([3.7, 0.2]))
    for u, v in zip(a, b):
        assert np.allclose(u, v, rtol=1e-12, atol=1e-10)
    c = affine(x, model_block())
    for u, v in zip(a, c):
        assert np.allclose(u, v, rtol=1e-12, atol=1e-10)


def test_output_rates_are_time_derivatives(gait, model):
    ctrl = RegularWalking(gait)
    x = np.array(gait.fixed_point, float)
    x[L.S_LA_ST] -= 0.1  # mid-stance, so that s is not clipped
    x[L.S_T] += 0.02
    v = np.concatenate([x[6:], np.zeros(6)])
    eps = 1e-6
    y_p = O.outputs(x + eps * v, ctrl.params)[0]
    y_m = O.outputs(x - eps * v, ctrl.params)[0]
    y, dy, s, sdot, dsdth, H, _ = O.outputs(x, ctrl.params)
    assert 0.0 < s < 1.0
    assert np.allclose((y_p - y_m) / (2 * eps), dy, atol=1e-6)
    # H is the Jacobian of y
    for k in range(6):
        e = np.zeros(12)
        e[k] = eps
        col = (O.outputs(x + e, ctrl.params)[0] - O.outputs(x - e, ctrl.params)[0]) / (2 * eps)
        assert np.allclose(col, H[:, k], atol=1e-6)


def _state_at_phase(gait, s):
    """The fixed point with the stance leg turned so that theta (5.5) is at phase s (5.4)."""
    x = np.array(gait.fixed_point, float)
    span = gait.theta_minus - gait.theta_plus
    x[L.S_LA_ST] -= (gait.theta_plus + s * span) - (math.pi - x[L.S_LA_ST] - x[L.S_T])
    return x


@pytest.mark.parametrize("s_past", [1.05, 1.15])
def test_outputs_continue_along_their_tangent_past_the_end_of_the_step(gait, s_past):
    """Past s = 1 the desired outputs of rw continue as h(1) + h'(1)(s - 1) up to s_extend,
    with the rate h'(1) ds/dt, and hold beyond; before s = 1 nothing changes; the thesis's
    clamp is s_extend = 1."""
    from robustwalk.bezier import bezier, bezier_d

    ext = RegularWalking(gait)
    clamp = RegularWalking(gait, s_extend=1.0)
    assert ext.params[O.K_S_EXTEND] == pytest.approx(1.2)
    x = _state_at_phase(gait, s_past)
    y, dy, s, sdot, dsdth, H, curv = O.outputs(x, ext.params)
    yc, dyc, *_ = O.outputs(x, clamp.params)
    assert s == 1.0
    dtheta = -x[6 + L.S_LA_ST] - x[6 + L.S_T]
    span = gait.theta_minus - gait.theta_plus
    for i, j in enumerate(O.OUTPUT_COORD):
        a = gait.alpha[i]
        want = bezier(a, 1.0) + bezier_d(a, 1.0) * (s_past - 1.0)
        assert y[i] == pytest.approx(x[j] - want, abs=1e-12)
        assert dy[i] == pytest.approx(x[6 + j] - bezier_d(a, 1.0) * dtheta / span, abs=1e-10)
        assert yc[i] == pytest.approx(x[j] - bezier(a, 1.0), abs=1e-12)
        assert dyc[i] == pytest.approx(x[6 + j], abs=1e-12)
    assert np.all(curv == 0.0)
    # beyond s_extend the outputs hold at the tangent's end, at rest
    x_far = _state_at_phase(gait, 1.3)
    y_far, dy_far, *_ = O.outputs(x_far, ext.params)
    for i, j in enumerate(O.OUTPUT_COORD):
        a = gait.alpha[i]
        assert y_far[i] == pytest.approx(x_far[j] - bezier(a, 1.0) - 0.2 * bezier_d(a, 1.0),
                                         abs=1e-12)
        assert dy_far[i] == pytest.approx(x_far[6 + j], abs=1e-12)
    # inside the step the two controllers agree exactly
    x_in = _state_at_phase(gait, 0.9)
    for u, v in zip(O.outputs(x_in, ext.params), O.outputs(x_in, clamp.params)):
        np.testing.assert_array_equal(u, v)


def test_impact_compatible_outputs_vanish_at_the_fixed_point(gait, model):
    ctrl = RegularWalking(gait)
    q, dq = _reading(model, np.array(gait.fixed_point, float))
    y, dy, s = ctrl.output_values(q, dq)
    assert s == pytest.approx(0.0, abs=1e-12)
    assert np.allclose(y[1:], 0.0, atol=1e-10) and np.allclose(dy[1:], 0.0, atol=1e-8)


def test_virtual_compliance_torque(gait, model):
    for gvc in (1.0, 2.5):
        ctrl = RegularWalking(gait, gamma_vc=gvc)
        q, dq = _reading(model, np.array(gait.fixed_point, float))
        u = ctrl.torques(Sensors(0.0, q, dq, (True, False), (False, False), "left", 0, 0.0))
        k_vc, k_vd, q_vr = gait.vc
        ref = -gvc * k_vc * (q[L.MLS] - q_vr) - k_vd * dq[L.MLS]
        assert u[0] == pytest.approx(np.clip(ref, -10, 10), rel=1e-12)
    assert tuple(gait.vc) == (1.8, 0.1297, 2.7)  # (7.1)


@pytest.mark.parametrize("law", ["ct", "pd"])
def test_torso_and_swing_errors_push_the_right_way(gait, model, law):
    """A torso or swing leg moved behind its constraint (y grows) must be accelerated back
    (ddy drops): checked on the model itself, for both laws."""
    ctrl = RegularWalking(gait, law=law)
    chart = model.chart("left")
    from robustwalk.gait.section import poincare, section_of

    _, tr = poincare(gait, section_of(gait.fixed_point), record=True)
    k = len(tr.t) // 2  # mid-step, on the orbit (y = 0)
    x0 = O.design_state(tr.q[k], tr.dq[k])

    def ddy_of(x):
        q, dq = D.to_detailed(x, chart, np.zeros(2))
        u = ctrl.torques(Sensors(0.0, q, dq, (True, False), (False, False), "left", 0, 0.1))
        Ms, f0, Bs = D.affine_dynamics(x, chart.P, chart.T, chart.A, chart.c, chart.R, np.zeros(2))
        ddq = np.linalg.solve(Ms, f0 + Bs @ u)
        y, dy, s, sdot, dsdth, H, curv = O.outputs(x, ctrl.params)
        return y, H @ ddq - curv

    y0, a0 = ddy_of(x0)
    for coord, row in ((L.S_T, 3), (L.S_LA_SW, 1)):
        x = x0.copy()
        x[coord] += 0.005  # small enough that no torque saturates
        if coord == L.S_T:
            x[L.S_LA_ST] -= 0.005  # keep theta (and s) unchanged
        y, a = ddy_of(x)
        assert y[row] - y0[row] == pytest.approx(0.005, abs=1e-9)
        assert a[row] - a0[row] < -0.5, (law, row, a[row] - a0[row])


def test_relabel_only_late_in_the_step(gait, model):
    ctrl = RegularWalking(gait)
    x = np.array(gait.fixed_point, float)
    q, dq = _reading(model, x)
    sens = Sensors(0.0, q, dq, (True, True), (False, False), "left", 0, 0.2)
    assert not ctrl.allow_relabel(sens)
    span = gait.theta_minus - gait.theta_plus
    q2 = q.copy()
    q2[L.LA] -= 0.8 * span  # theta grows by 0.8 span: s = 0.8
    sens2 = Sensors(0.0, q2, dq, (True, True), (False, False), "left", 0, 0.2)
    assert ctrl.allow_relabel(sens2)


def test_make_controller():
    g = load_gait()
    assert isinstance(make_controller("baseline", g), Baseline)
    rw = make_controller("rw", g, model="detailed")
    assert rw.params[O.K_GVC] == 2.5 and rw.detailed_mods
    assert make_controller("rw", g).params[O.K_GVC] == 1.0
    with pytest.raises(ValueError):
        make_controller("fsm2", g)
    with pytest.raises(ValueError):
        make_controller("rw", g, sensing="psychic")


def test_realistic_sensing_quantises_and_differentiates(gait, model):
    ctrl = RegularWalking(gait, sensing="realistic")
    res = ctrl.params[O.K_RES:O.K_RES + 13]
    x = np.array(gait.fixed_point, float)
    q, dq = _reading(model, x)
    st = ctrl.state
    qq, _ = O.sense(0.0, q, dq, ctrl.params, st)
    assert np.allclose(qq / res, np.round(qq / res), atol=1e-9)
    assert np.all(np.abs(qq - q) <= 0.5 * res + 1e-15)
    # a constant-velocity motion: the filtered difference converges to the true rate
    v = np.zeros(13)
    v[L.TORSO] = 0.5
    rates = []
    for k in range(1, 120):
        qk, dqk = O.sense(k * 1e-3, q + v * k * 1e-3, v, ctrl.params, st)
        rates.append(dqk[L.TORSO])
    # the torso encoder (1.02 mrad) ticks every ~2 ms at 0.5 rad/s: the filtered difference
    # ripples around the true rate
    assert np.mean(rates[-40:]) == pytest.approx(0.5, abs=0.02)
    assert np.std(rates[-40:]) < 0.15


def _output_errors(ctrl, traj):
    """Output errors in joint units (leg-shape motor rows divided by the 31.42 gear ratio)."""
    ys = np.array([ctrl.output_values(q, dq)[0] for q, dq in zip(traj.q, traj.dq)])
    ys[:, [0, 2]] /= 31.42
    ss = np.array([ctrl.output_values(q, dq)[2] for q, dq in zip(traj.q, traj.dq)])
    return ys[:, ctrl.controlled_rows], ss


@pytest.mark.parametrize("name", ["rw", "baseline"])
def test_outputs_converge_within_a_step_from_a_perturbed_start(gait, model, name):
    ctrl = make_controller(name, gait)
    x = np.array(gait.fixed_point, float)
    x[L.S_T] += 0.04  # torso 2.3 deg behind its constraint
    x[L.S_LA_SW] -= 0.04
    x[6 + L.S_T] -= 0.3
    x[6 + L.S_MLS_SW] += 5.0
    traj = simulate(model, ctrl, DesignState(x), steps=1, duration=1.5)
    assert traj.outcome == "completed" and traj.steps == 1
    e, s = _output_errors(ctrl, traj)
    e, s = np.abs(e[traj.step == 0]), s[traj.step == 0]
    assert e[0].max() > 0.03
    late = (s > 0.5) & (s < 0.95)
    assert late.sum() > 50
    assert e[late].max() < 2e-3


def test_realistic_sensing_walks(gait, model):
    ctrl = make_controller("rw", gait, sensing="realistic")
    traj = simulate(model, ctrl, DesignState(np.array(gait.fixed_point, float)), steps=6,
                    options=SimOptions(record=True))
    assert traj.outcome == "completed", traj.failure
    assert 0.85 < traj.mean_speed < 1.15


@pytest.mark.parametrize("model", ["design", "detailed"])
def test_rw_clamped_is_rw_with_the_outputs_held_at_s_1(gait, model):
    """``rw-clamped`` (the thesis's rw, (5.4) with s clamped at 1) differs from ``rw`` in the
    one parameter that continues the outputs past s = 1, nothing else."""
    from robustwalk.controllers import outputs as O
    from robustwalk.controllers.regular import S_EXTEND_RW

    rw = make_controller("rw", gait, model=model)
    clamped = make_controller("rw-clamped", gait, model=model)
    assert type(clamped) is type(rw)
    assert rw.params[O.K_S_EXTEND] == S_EXTEND_RW and clamped.params[O.K_S_EXTEND] == 1.0
    differ = np.flatnonzero(rw.params != clamped.params)
    assert differ.tolist() == [O.K_S_EXTEND]
    assert clamped.options == {**rw.options, "s_extend": 1.0}


def test_rw_clamped_walks_rws_walk_while_s_stays_below_1():
    """On the design model's flat orbit s never passes 1, so the two walk the same walk bit
    for bit; down a 5 cm drop the step lasts past s = 1 and they part."""
    from robustwalk.walkspec import walk

    a = walk(model="design", controller="rw", terrain="flat", steps=4).trajectory
    b = walk(model="design", controller="rw-clamped", terrain="flat", steps=4).trajectory
    assert np.array_equal(a.u, b.u) and np.array_equal(a.q, b.q)
    a = walk(model="design", controller="rw", terrain="step:-0.05", steps=4).trajectory
    b = walk(model="design", controller="rw-clamped", terrain="step:-0.05", steps=4).trajectory
    assert not (a.u.shape == b.u.shape and np.array_equal(a.u, b.u))
