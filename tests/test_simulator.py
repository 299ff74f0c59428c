"""Contracts of the hybrid simulator: identical compiled and Python paths, precise events,
failures reported instead of raised, and the benchmark command."""

import subprocess
import sys

import numpy as np
import pytest

from robustwalk import bench, simulator as S
from robustwalk.controllers.interface import Controller
from robustwalk.models import design as D
from robustwalk.terrain import flat, step


def test_compiled_and_python_loops_agree():
    """The compiled sample loop and the Python loop give the same run, impact included."""
    dm, ds, ctrl = bench.design_stance_phase()
    fast = S.simulate(dm, ctrl, ds, duration=0.6)
    slow = S.simulate(dm, ctrl, ds, duration=0.6, options=S.SimOptions(compiled=False))
    assert fast.steps == slow.steps == 1
    np.testing.assert_array_equal(fast.t, slow.t)
    np.testing.assert_array_equal(fast.q, slow.q)
    np.testing.assert_array_equal(fast.u, slow.u)
    assert fast.events == slow.events


def test_impact_is_located_on_the_surface():
    """The event state returned by the design model's integrator has the swing toe on the
    ground to within a nanometre, not at the first sample past the crossing."""
    dm, ds, ctrl = bench.design_stance_phase()
    chart = dm.chart("left")
    xs, hs = flat().as_arrays()
    x = ds.x.copy()
    for k in range(1000):
        q_hat, dq_hat = D.relabelled_reading(x, chart.P, chart.T, chart.A, chart.c, ds.anchor)
        from robustwalk.controllers.interface import Sensors
        u = ctrl.torques(Sensors(k * 1e-3, q_hat, dq_hat, (True, False), (False, False),
                                 "left", 0, k * 1e-3))
        x, elapsed, code, _ = D.advance(x, u, chart.P, chart.T, chart.A, chart.c, chart.R,
                                        ds.anchor, 1e-3, 1, xs, hs)
        if code != D.EVENT_NONE:
            break
    assert code == D.EVENT_IMPACT and 0.0 < elapsed <= 1e-3
    toe, vel = D.swing_toe(x, chart.P, chart.A, chart.c, ds.anchor)
    assert abs(toe[1]) < 1e-9 and vel[1] < 0


class _NaNController(Controller):
    def torques(self, sensors):
        return np.full(4, np.nan) if sensors.t > 0.01 else np.zeros(4)


def test_bad_torques_end_the_run_as_numerical():
    dm, ds, _ = bench.design_stance_phase()
    tr = S.simulate(dm, _NaNController(), ds, duration=0.1)
    assert tr.outcome == "fell" and tr.failure == "numerical"
    mm, ms, _ = bench.detailed_standing()
    tr = S.simulate(mm, _NaNController(), ms, duration=0.1)
    assert tr.outcome == "fell" and tr.failure == "numerical"


def test_swing_toe_into_a_riser_is_a_trip():
    """A step-up in the swing toe's path: the design model reports a trip, located at the face."""
    dm, ds, ctrl = bench.design_stance_phase()
    tr = S.simulate(dm, ctrl, ds, terrain=step(0.05, at=0.45), duration=0.6)
    assert tr.failure == "tripping"
    assert any(e["kind"] == "riser_contact" for e in tr.events)


def test_requires_an_end():
    dm, ds, ctrl = bench.design_stance_phase()
    try:
        S.simulate(dm, ctrl, ds)
    except ValueError as exc:
        assert "steps" in str(exc)
    else:
        raise AssertionError("simulate without steps or duration must refuse")


def test_zero_order_hold_torques_are_constant_within_a_period():
    """The recorded torque of each sample is what the controller returned at that sample."""
    dm, ds, ctrl = bench.design_stance_phase()
    tr = S.simulate(dm, ctrl, ds, duration=0.05, options=S.SimOptions(compiled=False))
    from robustwalk.controllers.interface import Sensors
    for i in (0, 10, 30):
        s = Sensors(tr.t[i], tr.q[i], tr.dq[i], (True, False), (False, False), "left", 0, tr.t[i])
        np.testing.assert_allclose(ctrl.torques(s), tr.u[i], rtol=1e-12)


@pytest.mark.slow  # the whole bench, quick: fresh interpreters, a counted Python-path walk
def test_bench_cli_refuses_an_unknown_option_in_one_line():
    # its JSON fields: the CLI contract's run of ``bench --quick`` (tests/test_cli_contract.py)
    r = subprocess.run([sys.executable, "-m", "robustwalk.bench", "--nonsense"],
                       capture_output=True, text=True)
    assert r.returncode == 2 and r.stderr.count("\n") == 1


def test_detailed_compiled_and_python_loops_agree():
    """Detailed model: rocking hard enough to lift a toe and land it again (touchdown events,
    switch changes, both loops handing over to each other) is the same run in the compiled
    and the Python sample loops (same samples, torques, forces, switches, events)."""
    mm, ms, ctrl = bench.detailed_standing()
    ctrl.params[bench.PD_ROCK_AMPLITUDE] = 0.2  # rock hard enough to lift and land a toe
    a = S.simulate(mm, ctrl, ms, duration=1.0)
    b = S.simulate(mm, ctrl, ms, duration=1.0, options=S.SimOptions(compiled=False))
    for field in ("t", "q", "dq", "u", "grf", "switches", "step", "stance"):
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field))
    assert a.events == b.events and a.failure == b.failure


def test_small_dense_solvers_match_lapack():
    """The loop-based solvers used inside compiled code agree with LAPACK."""
    from robustwalk._linalg import gauss_solve, spd_solve

    rng = np.random.default_rng(0)
    for n in (1, 3, 6, 13):
        M = rng.normal(size=(n, n))
        b = rng.normal(size=n)
        np.testing.assert_allclose(gauss_solve(M, b), np.linalg.solve(M, b), rtol=1e-9, atol=1e-12)
        S_ = M @ M.T + n * np.eye(n)
        np.testing.assert_allclose(spd_solve(S_, b), np.linalg.solve(S_, b), rtol=1e-12, atol=1e-14)
    assert np.isnan(gauss_solve(np.zeros((2, 2)), np.ones(2))).all()
