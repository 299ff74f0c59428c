"""The hard stop of (3.19) integrated at the simulator's step: the pulley creeps into the stop
at the damper's rate, as a fine-step integration of the unsplit equations says it does."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from robustwalk import layout as L
from robustwalk.controllers.registry import make_controller
from robustwalk.gait import load_gait
from robustwalk.gait.start import detailed_start
from robustwalk.models import detailed as Dm
from robustwalk.models import forces
from robustwalk.params import MabelParams
from robustwalk.simulator import DetailedModel, SimOptions, simulate

DEFAULT_STEP = SimOptions().sample_period / SimOptions().substeps("detailed")
SWING_BSP = L.LEG_BLOCK + L.BSP  # the right leg swings in the first step
N = L.N_DETAILED


def _params(**hard_stop):
    p = MabelParams()
    return dataclasses.replace(p, hard_stop=dataclasses.replace(p.hard_stop, **hard_stop))


def _early_swing(params):
    """A detailed-model state 20 ms into the first step of the stored gait under rw, and the
    torques rw applied there (left leg in stance, so relabelled = physical order)."""
    gait = load_gait()
    ctrl = make_controller("rw", gait, model="detailed")
    det, _ = detailed_start(gait)
    tr = simulate(DetailedModel(params), ctrl, det, duration=0.02)
    assert tr.outcome == "completed" and tr.steps == 0 and tr.final_state.stance == "left"
    return tr.final_state.x.copy(), tr.u[-2].copy()


def _reference_rk4(x, u, P, h, n):
    """Plain RK4 of the unsplit equations (3.19 with its dampers in the right-hand side) at a
    step far below the stop's time constant: the reference the simulator's step is held to."""
    e = np.zeros(0)
    xs, hs = np.array([-1e3]), np.array([0.0])
    out = [x.copy()]
    for _ in range(n):
        k1, _ = Dm.dynamics(x, u, P, xs, hs, e, e, False)
        k2, _ = Dm.dynamics(x + 0.5 * h * k1, u, P, xs, hs, e, e, False)
        k3, _ = Dm.dynamics(x + 0.5 * h * k2, u, P, xs, hs, e, e, False)
        k4, _ = Dm.dynamics(x + h * k3, u, P, xs, hs, e, e, False)
        x = x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        out.append(x.copy())
    return np.array(out)


def _default_step_and_reference(params, duration=0.02, h_ref=2.5e-7):
    """20 ms of early swing from the same state with the torques held: the model's own step at
    the default step, and the fine reference. Returns (x0, u, P, state at the end, reference)."""
    P = L.pack(params, first="left")
    x0, u = _early_swing(params)
    ref = _reference_rk4(x0, u, P, h_ref, int(round(duration / h_ref)))
    x = x0.copy()
    e = np.zeros(0)
    for _ in range(int(round(duration / DEFAULT_STEP))):
        x = Dm.step(x, u, P, np.array([-1e3]), np.array([0.0]), e, e, DEFAULT_STEP)
    return x0, u, P, x, ref


def _effective_forcing(x, u, P):
    """The soft generalized force on the swing pulley, (M^-1 rhs)_i / (M^-1)_ii, by numpy."""
    e = np.zeros(0)
    M, rhs, _, _ = Dm.equations_of_motion(x, u, P, np.array([-1e3]), np.array([0.0]), e, e, True)
    Minv = np.linalg.inv(M)
    return (Minv @ rhs)[SWING_BSP] / Minv[SWING_BSP, SWING_BSP]


@pytest.mark.slow
def test_swing_pulley_creeps_into_the_stop_at_the_damper_rate():
    """K_vd2 = 0: on the stop the pulley's rate is its forcing over K_vd1 (the stop's time
    constant is about 2 us). At the default step the creep over 20 ms matches both that rate
    integrated along a 0.25 us reference and the reference's own creep, within 1 %."""
    params = _params(stop_sqrt_damping=0.0)
    duration = 0.02
    x0, u, P, x, ref = _default_step_and_reference(params, duration)
    assert x0[SWING_BSP] <= 0.0 and x0[N + SWING_BSP] < 0.0  # on the stop, moving in
    creep = x[SWING_BSP] - x0[SWING_BSP]
    creep_ref = ref[-1, SWING_BSP] - x0[SWING_BSP]
    k_vd1 = params.hard_stop.stop_damping
    rate = [_effective_forcing(s, u, P) / k_vd1 for s in ref[::400]]
    creep_damper = float(np.mean(rate)) * duration
    assert creep < 0.0
    assert abs(creep - creep_ref) <= 0.01 * abs(creep_ref)
    assert abs(creep - creep_damper) <= 0.01 * abs(creep_damper)


@pytest.mark.slow
@pytest.mark.parametrize("pushes_only", [True, False])
def test_stop_with_sqrt_damper_matches_fine_reference(pushes_only):
    """The full (3.19), K_vd2 included, both readings of the stop: the swing pulley's creep
    at the default step within 1 % of the 0.25 us reference; the other coordinates too."""
    x0, u, P, x, ref = _default_step_and_reference(_params(stop_pushes_only=pushes_only))
    creep = x[SWING_BSP] - x0[SWING_BSP]
    creep_ref = ref[-1, SWING_BSP] - x0[SWING_BSP]
    assert abs(creep - creep_ref) <= 0.01 * abs(creep_ref)
    others = [i for i in range(N) if i not in (L.BSP, SWING_BSP)]
    assert np.max(np.abs(x[others] - ref[-1, others])) < 1e-5


def test_stop_torque_pushes_only_when_asked():
    """(3.19) as printed pulls a pulley leaving the stop; the stop that only pushes does not."""
    P_printed = L.pack(_params(stop_pushes_only=False))
    P_push = L.pack(_params(stop_pushes_only=True))
    assert forces.stop_torque(-0.01, 0.5, P_printed) == pytest.approx(-1000.0 * 0.5)
    assert forces.stop_torque(-0.01, 0.5, P_push) == 0.0
    for P in (P_printed, P_push):
        assert forces.stop_torque(0.01, -0.5, P) == 0.0  # off the stop
        assert forces.stop_torque(-0.01, -0.25, P) == pytest.approx(1000.0 * 0.25 + 50.0 * 0.5)


@pytest.mark.parametrize("pushes_only", [True, False])
def test_stop_relax_reaches_the_creep_rate(pushes_only):
    """The stiff sub-problem's fixed point is the exact creep rate: K_vd1 a + K_vd2 sqrt(-a)
    balances the forcing, from any starting rate (a pulley leaving a stop that only pushes
    moves freely until the forcing has turned it round: 2.5 ms is enough here)."""
    P = L.pack(_params(stop_pushes_only=pushes_only))
    k1, k2 = 1000.0, 50.0
    for forcing in (-20.0, -2.0):
        b = (-k2 + np.sqrt(k2**2 + 4 * k1 * -forcing)) / (2 * k1)
        for a0 in (-3.0, 0.0, 2.0):
            a = a0
            for _ in range(40):
                a = forces.stop_relax(a, forcing, 1.9e-3, True, DEFAULT_STEP / 2, P)
            assert a == pytest.approx(-b * b, rel=1e-6)
