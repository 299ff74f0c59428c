"""The step-to-step update of the virtual constraints (App. H.2.2, (H.4)-(H.7))."""

import numpy as np
import pytest

from robustwalk import layout as L
from robustwalk.bezier import evaluate
from robustwalk.controllers.regular import RegularWalking
from robustwalk.controllers import update_law as U
from robustwalk.gait import load_gait
from robustwalk.gait.start import design_start
from robustwalk.simulator import DesignModel, simulate


@pytest.fixture(scope="module")
def gait():
    return load_gait()


def test_the_absolute_swing_leg_angle_is_unchanged_at_every_s():
    """q_T + q_LA_sw: the torso and swing-leg rows of h^ctrl cancel for any u, at every s."""
    s = np.linspace(0.0, 1.0, 101)
    for u in ([0.1, 0.0], [0.0, -0.07], [0.03, 0.05]):
        c = U.control_coefficients(u)
        np.testing.assert_allclose(evaluate(c[0], s) + evaluate(c[2], s), 0.0, atol=1e-15)
        np.testing.assert_array_equal(c[1], 0.0)  # the swing knee is not updated


def test_alpha1_moves_the_torso_at_the_start_and_alpha2_at_the_end():
    """Fig. H.4: alpha^1 shifts the torso's desired angle at s = 0 (and not at s = 1),
    alpha^2 at s = 1 (and not at s = 0); the swing leg moves the other way."""
    a1 = U.control_coefficients([0.1, 0.0])
    a2 = U.control_coefficients([0.0, 0.1])
    torso, leg = 2, 0
    assert evaluate(a1[torso], 0.0) == pytest.approx(0.1)
    assert evaluate(a1[torso], 1.0) == pytest.approx(0.0)
    assert evaluate(a2[torso], 0.0) == pytest.approx(0.0)
    assert evaluate(a2[torso], 1.0) == pytest.approx(0.1)
    assert evaluate(a2[leg], 1.0) == pytest.approx(-0.1)


def test_bad_u_is_refused():
    for bad in ([0.1], [0.1, np.nan], [[0.1, 0.2]]):
        with pytest.raises(ValueError):
            U.control_coefficients(bad)


def _walk(gait, ctrl, steps=3):
    return simulate(DesignModel(), ctrl, design_start(gait), steps=steps)


def test_u_zero_walks_bit_identically_to_rw(gait):
    plain = _walk(gait, RegularWalking(gait))
    ctrl = RegularWalking(gait)
    ctrl.update_policy = lambda sensors: np.zeros(2)
    zero = _walk(gait, ctrl)
    np.testing.assert_array_equal(plain.q, zero.q)
    np.testing.assert_array_equal(plain.u, zero.u)


def test_u_is_set_at_each_step_start_and_held_for_the_step(gait):
    """The policy is asked once per step, at its start; the coefficients it sets hold through
    the step (with u = [0, 0.02] the torso reaches each impact about 0.02 rad further back;
    q_T < 0 leans forward)."""
    asked = []

    def policy(sensors):
        asked.append(len(asked))
        return np.array([0.0, 0.02])

    ctrl = RegularWalking(gait)
    ctrl.update_policy = policy
    tr = _walk(gait, ctrl, steps=3)
    assert tr.outcome == "completed" and len(asked) == tr.steps + 1
    np.testing.assert_allclose(ctrl.alpha[1:], gait.alpha[1:] + U.control_coefficients([0.0, 0.02]))
    plain = _walk(gait, RegularWalking(gait), steps=3)
    # the torso just before each impact: nominal + alpha^2 (to the output's tracking error)
    pre = [np.nonzero(tr.step == k)[0][-1] for k in range(tr.steps)]
    pre_plain = [np.nonzero(plain.step == k)[0][-1] for k in range(plain.steps)]
    shift = tr.q[pre, L.TORSO] - plain.q[pre_plain, L.TORSO]
    assert np.all(shift[1:] > 0.01)
