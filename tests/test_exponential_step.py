"""The exponential integrator of the detailed model (``models.exponential_step``): its linear
part against a dense matrix exponential, its stages against RK4, and the physics the model's
tests hold RK4 to (energy in flight, the hard stop's creep; the weight on the toes is
``test_detailed_model``'s, for both integrators) at its own 1 ms step."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import expm

from robustwalk import layout as L, simulator as S
from robustwalk.controllers.registry import make_controller
from robustwalk.gait import load_gait
from robustwalk.gait.start import detailed_start
from robustwalk.models import detailed as Dm
from robustwalk.models import exponential_step as E
from robustwalk.params import MabelParams
from robustwalk.terrain import flat
from tests.test_detailed_model import _conservative, _energy, _flight_state
from tests.test_hard_stop import SWING_BSP, _early_swing, _params, _reference_rk4

NO_EDGES = np.zeros(0)
NOT_HELD = np.array([-1, -1], np.int64)
N = L.N_DETAILED
ETD_STEP = S.SimOptions(detailed_integrator="etdrk4").integration_step("detailed")


def _etd(P):
    P = P.copy()
    P[L.G_INTEGRATOR] = L.INTEGRATOR_ETDRK4
    return P


@pytest.fixture(scope="module")
def stance():
    """A mid-stance state of rw on flat ground (the stance toe loaded and stuck), its P, the
    ground and the torques rw applied."""
    gait = load_gait()
    start, _ = detailed_start(gait)
    model = S.DetailedModel()
    ctrl = make_controller("rw", gait, model="detailed")
    tr = S.simulate(model, ctrl, start, duration=0.15)
    assert tr.outcome == "completed"
    xs, hs = flat().as_arrays()
    return tr.final_state.x.copy(), model.P.copy(), xs, hs, tr.u[-2].copy()


def test_phi_functions_are_continuous_where_the_series_hands_over():
    """phi_1..phi_4 by their series below |z| = 0.5 and by the recurrence above agree at the
    hand-over, and match the closed forms phi_1 = (e^z - 1)/z, phi_2 = (e^z - 1 - z)/z^2."""
    for z in (-0.4999999, -0.5000001, -3.0, -40.0):
        ph = E.phi_functions(z)
        assert ph[0] == pytest.approx((np.exp(z) - 1) / z, rel=1e-12)
        assert ph[1] == pytest.approx((np.exp(z) - 1 - z) / z**2, rel=1e-10)
    below, above = E.phi_functions(-0.4999999), E.phi_functions(-0.5000001)
    assert np.allclose(below, above, rtol=1e-6)
    assert np.allclose(E.phi_functions(0.0), [1.0, 0.5, 1 / 6, 1 / 24], rtol=1e-15)


def test_the_linear_part_is_the_exact_exponential_of_the_toes_damping(stance):
    """exp(tau L) and phi_1(tau L) applied through the rank-k formula equal scipy's expm of
    the dense operator L v = -M^-1 A' C A v built from the same pieces, to 1e-10."""
    x, P, xs, hs, _ = stance
    op = E.damping_operator(x, P, xs, hs, np.zeros((0, 0)), NOT_HELD)
    k, A, W, R, s = op
    assert k >= 1 and np.all(s[:k] > 0.0)  # a loaded toe: damping, a decaying mode
    dense = -(W[:k].T @ (R[:k, :k] @ R[:k, :k].T) @ A[:k])  # acts on the rates
    z = np.random.default_rng(1).normal(size=x.shape[0])
    for tau in (1e-4, 1e-3):
        out = np.zeros_like(z)
        E.apply_function(z, 1.0, E.EXP, tau, op, out, 1.0)
        expected = z.copy()
        expected[N:2 * N] = expm(tau * dense) @ z[N:2 * N]
        assert np.allclose(out, expected, rtol=1e-10, atol=1e-12)
        # phi_1 through the augmented exponential [[tau L, v], [0, 0]]
        aug = np.zeros((N + 1, N + 1))
        aug[:N, :N] = tau * dense
        aug[:N, N] = z[N:2 * N]
        phi1 = expm(aug)[:N, N]
        out = np.zeros_like(z)
        E.apply_function(z, 1.0, E.PHI1, tau, op, out, 1.0)
        assert np.allclose(out[N:2 * N], phi1, rtol=1e-9, atol=1e-12)
        assert np.array_equal(out[:N], z[:N])  # positions: 0 + 1.0 * z, exact in IEEE


def test_without_contacts_the_step_is_rk4(stance):
    """With no toe on the ground the linear part is empty and ETDRK4's stages are RK4's."""
    rng = np.random.default_rng(4)
    P = L.pack(MabelParams())
    xs, hs = flat(-10.0).as_arrays()
    x = _flight_state(rng)
    u = np.array([0.3, -0.2, 0.1, 0.4])
    a, _ = E.etdrk4(x, u, P, xs, hs, NO_EDGES, NO_EDGES, 1e-3, NOT_HELD, np.zeros((0, 0)))
    b, _ = Dm._rk4(x, u, P, xs, hs, NO_EDGES, NO_EDGES, 1e-3, NOT_HELD, np.zeros((0, 0)))
    assert np.allclose(a, b, rtol=1e-13, atol=1e-13)


def test_in_stance_the_step_converges_to_the_reference_at_fourth_order(stance):
    """10 ms of stance from the same state, torques held: ETDRK4 at 1, 0.5 and 0.25 ms against
    RK4 at 1/128 ms. The error falls by at least 8x per halving (4th order is 16x) and at
    1/128 ms the two integrators agree to 1e-9."""
    x0, P, xs, hs, u = stance

    def run(P, h, steps):
        x = x0.copy()
        for _ in range(steps):
            x = Dm.step(x, u, P, xs, hs, NO_EDGES, NO_EDGES, h)
        return x

    reference = run(P, 1e-3 / 128, 1280)
    errors = [np.abs(run(_etd(P), 1e-3 / m, 10 * m) - reference)[:2 * N].max()
              for m in (1, 2, 4)]
    assert errors[0] / errors[1] > 8.0 and errors[1] / errors[2] > 8.0
    assert np.abs(run(_etd(P), 1e-3 / 128, 1280) - reference).max() < 1e-9


@pytest.mark.parametrize("springs", [False, True])
def test_energy_conserved_in_flight_at_the_exponential_step(springs):
    """The conservative flight of ``test_detailed_model`` at the exponential integrator's
    1 ms step: K + V constant to 1e-5 relative over 1 s."""
    P = _etd(_conservative(L.pack(MabelParams()), springs))
    xs, hs = flat(-10.0).as_arrays()
    x = _flight_state(np.random.default_rng(3))
    e0 = _energy(x, P)
    for _ in range(int(round(1.0 / ETD_STEP))):
        x = Dm.step(x, np.zeros(4), P, xs, hs, NO_EDGES, NO_EDGES, ETD_STEP)
    assert abs(_energy(x, P) - e0) <= 1e-5 * abs(e0)


@pytest.mark.slow
def test_hard_stop_creep_at_the_exponential_step():
    """The swing pulley on its stop (3.19): over 20 ms of early swing at the exponential
    integrator's 1 ms step the pulley creeps as the 0.25 us reference of the unsplit equations
    does, within 1 %, and the other coordinates agree to 1e-5."""
    params = _params()
    P = L.pack(params, first="left")
    x0, u = _early_swing(params)
    ref = _reference_rk4(x0, u, P, 2.5e-7, int(round(0.02 / 2.5e-7)))
    x = x0.copy()
    for _ in range(int(round(0.02 / ETD_STEP))):
        x = Dm.step(x, u, _etd(P), np.array([-1e3]), np.array([0.0]), NO_EDGES, NO_EDGES,
                    ETD_STEP)
    creep, creep_ref = x[SWING_BSP] - x0[SWING_BSP], ref[-1, SWING_BSP] - x0[SWING_BSP]
    assert abs(creep - creep_ref) <= 0.01 * abs(creep_ref)
    others = [i for i in range(N) if i not in (L.BSP, SWING_BSP)]
    assert np.max(np.abs(x[others] - ref[-1, others])) < 1e-5


def test_the_integrator_is_the_walks_not_the_models():
    """The walk writes its integrator into its own copy of P: the model's P is untouched, and a
    walk with the reference integrator after one with the exponential one is the reference's."""
    from robustwalk.walkspec import WalkSpec, run_walk

    spec = WalkSpec(model="detailed", controller="rw", terrain="flat", steps=2)
    first = run_walk(spec.replace(integrator="rk4"))
    etd = run_walk(spec.replace(integrator="etdrk4"))
    again = run_walk(spec.replace(integrator="rk4"))
    assert etd.model.P[L.G_INTEGRATOR] == L.INTEGRATOR_RK4
    # the same walk twice in one process: bit-identical unless the integrator leaked
    assert np.array_equal(first.trajectory.q, again.trajectory.q)
    assert not np.array_equal(first.trajectory.q[-1], etd.trajectory.q[-1])


def test_integration_is_named_and_checked():
    """The integrator is a closed vocabulary with its own default step; an unknown one is a
    ValueError naming the known ones."""
    assert S.SimOptions(detailed_integrator="etdrk4").substeps("detailed") == 1
    assert S.SimOptions(detailed_integrator="rk4").substeps("detailed") == 8
    assert S.SimOptions().with_integrator("etdrk4").integration("detailed") == {
        "integrator": "etdrk4", "step_s": 1e-3}
    opts = S.SimOptions(detailed_integrator="etdrk4").refined("detailed", 16)
    assert opts.integration_step("detailed") == pytest.approx(1e-3 / 16)
    with pytest.raises(ValueError, match="rk4, etdrk4"):
        S.SimOptions(detailed_integrator="euler")
