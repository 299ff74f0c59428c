"""``studies.single_changes``: the design's linear loop driven by one landing, beside the robot."""

import numpy as np
import pytest

from studies.single_changes import linear_response, single_change


def _design(landing: bool, K=None, n=3):
    rng = np.random.default_rng(1)
    A = 0.5 * np.eye(n) + 0.1 * rng.normal(size=(n, n))
    B, Bw = rng.normal(size=(n, 2)), rng.normal(size=(n, 1))
    C, D, E = rng.normal(size=(1, n)), np.zeros((1, 2)), np.zeros((1, 1))
    if landing:  # the augmented map of poincare.variants.design_matrices
        A = np.block([[A, Bw], [np.zeros((1, n + 1))]])
        B = np.vstack([B, np.zeros((1, 2))])
        Bw = np.vstack([np.zeros((n, 1)), np.ones((1, 1))])
        C = np.hstack([C, E])
    K = np.zeros((2, A.shape[0])) if K is None else K
    return {"A": A.tolist(), "B": B.tolist(), "Bw": Bw.tolist(), "C": C.tolist(),
            "D": D.tolist(), "E": E.tolist(), "K": np.asarray(K).tolist(), "nu_rad": 0.09,
            "section": {"delay": 0.15, "landing": landing}}


def test_open_linear_loop_is_the_impulse_response_of_the_map():
    d = _design(False)
    w = np.zeros(8)
    w[2] = -0.05
    u, y = linear_response(d, w)
    A, Bw, C = (np.asarray(d[k]) for k in ("A", "Bw", "C"))
    assert np.all(u == 0.0) and np.all(y[:3] == 0.0)
    for k in range(3, 8):
        expected = C @ np.linalg.matrix_power(A, k - 3) @ Bw[:, 0] * -0.05
        np.testing.assert_allclose(y[k], expected, atol=1e-15)


def test_landing_map_sees_the_landing_one_section_early_and_responds_the_same():
    """The augmented map reads w(k*) in its state at section k*: with K only on that entry,
    u(k*) = sat(K_w w), and y with K = 0 is the plain map's response, the same sections."""
    plain, aug = _design(False), _design(True)
    w = np.zeros(8)
    w[2] = 0.03
    np.testing.assert_allclose(linear_response(aug, w)[1], linear_response(plain, w)[1],
                               atol=1e-15)
    K = np.zeros((2, 4))
    K[:, -1] = [-2.0, -4.0]
    u, _ = linear_response(_design(True, K), w)
    np.testing.assert_allclose(u[2], [-0.06, -0.09])  # the second saturated at nu
    assert np.all(u[:2] == 0.0)


def test_zero_gain_robot_walk_has_no_update_and_measures_eta():
    """Design model, K = 0: the robot's u is zero at every section, the linear loop's too, and
    the -3 cm landing shows in the measured eta."""
    from poincare.rollouts import section_reading
    from robustwalk.controllers.registry import make_controller
    from robustwalk.controllers.outer_section import section_state
    from robustwalk.gait import load_gait
    from robustwalk.gait.start import design_start
    from robustwalk.simulator import DesignModel, simulate
    from robustwalk.terrain import parse_terrain

    gait = load_gait()
    tr = simulate(DesignModel(), make_controller("rw", gait, model="design"),
                  design_start(gait, parse_terrain("flat")), terrain=parse_terrain("flat"),
                  steps=2)
    x_star = section_state(*section_reading(tr, 1, 0.15))
    n = 3
    d = {**_design(False, n=n), "K": np.zeros((2, 15)).tolist(), "projection": None,
         "section": {"delay": 0.15, "x_star": x_star.tolist()}}
    d["C"] = np.zeros((1, 15)).tolist()
    for key, shape in (("A", (15, 15)), ("B", (15, 2)), ("Bw", (15, 1))):
        d[key] = np.zeros(shape).tolist()
    r = single_change(d, -0.03, model="design", steps=8, open_loop=False)
    assert r.outcome == "completed"
    assert np.all(r.robot_u == 0.0) and np.all(r.linear_u == 0.0)
    assert r.robot_y.shape == (len(r.k), 1)
    peak = int(np.argmax(r.robot_y[:, 0]))
    assert r.robot_y[peak, 0] > 0.1  # a drop speeds the walk up at the next section
    assert np.abs(r.robot_y[0, 0]) < 0.05  # before the riser, near the orbit
    with pytest.raises(KeyError):
        linear_response({k: v for k, v in d.items() if k != "A"}, np.zeros(3))
