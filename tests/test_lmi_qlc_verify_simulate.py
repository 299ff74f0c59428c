"""QLC fixed point (H.20)-(H.22), the independent verification, and the (H.18) simulation."""
import math

import numpy as np
import pytest
from scipy.special import erf

from lmi.qlc import SQRT_PI_2, _erf_root, quasilinear_gains_for_loop, solve_fixed_point
from lmi.simulate import l2_ratios, simulate_saturated
from lmi.verify import hinf_by_sweep, hinf_python_control, lyapunov_kron, verify_design


def test_erf_root_threshold_and_equation():
    assert _erf_root(SQRT_PI_2 * 0.999) == 0.0
    for a in (SQRT_PI_2 * 1.01, 1.5, 3.0, 10.0):
        x = _erf_root(a)
        assert 0 < x <= 1 and abs(erf(a * x) - x) < 1e-14   # erf(10) == 1.0 in doubles


def test_loop_first_and_gain_first_agree():
    rng = np.random.default_rng(5)
    n, m = 5, 2
    A = rng.normal(size=(n, n))
    A *= 0.8 / max(abs(np.linalg.eigvals(A)))
    B, Bw = rng.normal(size=(n, m)), rng.normal(size=(n, 1))
    Kt = 0.1 * rng.normal(size=(m, n))
    nu, sigma_w = 0.2, 0.1
    sol = quasilinear_gains_for_loop(A, B, Bw, Kt, nu, sigma_w)
    assert sol.exists and sol.residual < 1e-12
    np.testing.assert_allclose(sol.N[:, None] * sol.K, Kt, rtol=1e-12)
    # (H.20) with sigma from (H.21)-(H.22), written out
    sig = sigma_w * np.sqrt(np.diag(sol.K @ sol.P @ sol.K.T))
    np.testing.assert_allclose(sol.N, erf(nu / (math.sqrt(2) * sig)), atol=1e-13)
    fp = solve_fixed_point(A, B, Bw, sol.K, nu, sigma_w)
    assert fp.exists
    np.testing.assert_allclose(fp.N, sol.N, atol=1e-10)


def test_existence_condition_fails_for_large_loop_gain():
    """(*) of lmi.qlc: no nonzero N when (Kt P Kt^T)_ii >= 2 nu^2 / (pi sigma_w^2)."""
    A, B, Bw = np.array([[0.5]]), np.array([[1.0]]), np.array([[1.0]])
    Kt = np.array([[-0.4]])            # a_cl = 0.1, P = 1/(1 - 0.01)
    s2 = 0.16 / 0.99
    sigma_w = 1.0
    nu_edge = math.sqrt(math.pi * s2 / 2)
    assert quasilinear_gains_for_loop(A, B, Bw, Kt, 1.001 * nu_edge, sigma_w).exists
    assert not quasilinear_gains_for_loop(A, B, Bw, Kt, 0.999 * nu_edge, sigma_w).exists


def test_hinf_sweep_first_order_and_second_opinion():
    a, c = -0.8, 2.0                   # peak at z = -1: |c| / (1 - |a|) = 10
    A, Bw, C, E = np.array([[a]]), np.array([[1.0]]), np.array([[c]]), np.zeros((1, 1))
    peak, theta = hinf_by_sweep(A, Bw, C, E)
    assert peak == pytest.approx(10.0, rel=1e-12) and theta == pytest.approx(math.pi)
    pc, _how = hinf_python_control(A, Bw, C, E)
    assert pc == pytest.approx(10.0, rel=1e-5)


def test_kronecker_lyapunov():
    rng = np.random.default_rng(1)
    A = rng.normal(size=(4, 4))
    A *= 0.9 / max(abs(np.linalg.eigvals(A)))
    Bw = rng.normal(size=(4, 2))
    P = lyapunov_kron(A, Bw)
    np.testing.assert_allclose(A @ P @ A.T - P + Bw @ Bw.T, 0, atol=1e-12)


def _scalar_design(gamma):
    # a hand-made 'design': u = sat(K xi) with N = erf(...) at its true fixed point
    A, B, Bw, C = [[0.9]], [[1.0]], [[1.0]], [[1.0]]
    K, nu, sigma_w = np.array([[-0.3]]), 0.5, 0.2
    sol = solve_fixed_point(np.array(A), np.array(B), np.array(Bw), K, nu, sigma_w)
    return {"A": A, "B": B, "Bw": Bw, "C": C, "K": K.tolist(), "qlc": {"N": sol.N.tolist()},
            "gamma_min": gamma, "nu_deg": math.degrees(nu), "sigma_w": sigma_w}, sol


def test_verification_catches_bad_designs():
    d, sol = _scalar_design(gamma=10.0)
    acl = 0.9 - 0.3 * sol.N[0]
    true_norm = 1.0 / (1 - abs(acl))
    good = verify_design(d)
    assert good["passed"] and good["hinf_sweep"] == pytest.approx(true_norm, rel=1e-10)
    assert not verify_design({**d, "gamma_min": 0.99 * true_norm})["hinf_le_gamma"]
    bad_N = {**d, "qlc": {"N": [sol.N[0] * 0.99]}}
    assert not verify_design(bad_N)["qlc_fixed_point"]
    unstable = {**d, "K": [[+0.5]]}
    rep = verify_design(unstable)
    assert not rep["schur_stable"] and not rep["passed"]


def test_saturated_simulation_matches_direct_loop():
    rng = np.random.default_rng(2)
    A, B = np.array([[0.9, 0.2], [-0.1, 0.7]]), np.array([[1.0], [0.5]])
    Bw, C, D = np.array([[1.0], [0.0]]), np.array([[1.0, -1.0]]), np.array([[0.3]])
    K, nu = np.array([[-0.8, 0.4]]), 0.05
    w = rng.uniform(-0.1, 0.1, size=(3, 40, 1))
    y, u = simulate_saturated(A, B, Bw, C, K, nu, w, D=D)
    for r in range(3):
        xi = np.zeros(2)
        for k in range(40):
            uk = min(max(float(K[0] @ xi), -nu), nu)
            assert u[r, k, 0] == pytest.approx(uk, abs=1e-15)
            assert y[r, k, 0] == pytest.approx(C[0] @ xi + D[0, 0] * uk, abs=1e-14)
            xi = A @ xi + B[:, 0] * uk + Bw[:, 0] * w[r, k, 0]
    assert np.any(np.abs(u) == nu)          # the case exercises the saturation
    ratios = l2_ratios(y, w)
    assert ratios[0] == pytest.approx(np.linalg.norm(y[0]) / np.linalg.norm(w[0]))
    y_ol, u_ol = simulate_saturated(A, B, Bw, C, K, nu, w, D=D, closed_loop=False)
    assert np.all(u_ol == 0)
