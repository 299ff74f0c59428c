"""Theorem H.1: known answers derived by hand, random systems, trends, infeasibility."""
import math

import numpy as np
import pytest
import scipy.optimize as sopt

from lmi.bench import random_stable_map
from lmi.qlc import solve_fixed_point
from lmi.record import design_record
from lmi.status import SolverStatus
from lmi.synthesis import SynthesisError, design
from lmi.system import LinearMap
from lmi.verify import verify_design


def _map(A, B, Bw, C, lam=None, sigma_w=None):
    A, B, Bw, C = (np.atleast_2d(np.asarray(x, float)) for x in (A, B, Bw, C))
    return LinearMap(A, B, Bw, C, np.zeros((C.shape[0], B.shape[1])),
                     np.zeros((C.shape[0], Bw.shape[1])), lam, sigma_w)


def scalar_gamma_sq(a, b, bw, c, c_sat, grid=200001):
    """gamma_min^2 of Theorem H.1 for n = m = q = p = 1, derived by hand.

    With Kt the loop gain, a_cl = a + b Kt, p = Pbar > 0, L = Kt p:
    (H.25) [c_sat, L; L, p] >= 0  <=>  Kt^2 p <= c_sat,   c_sat = 2 nu^2/(pi sigma_w^2).
    (H.24): the Schur complement on the (I, g) blocks and then on p gives
        p - bw^2 - a_cl^2 p^2 / (p - c^2 p^2 / g) > 0
    <=> g > f(p) := c^2 p (p - bw^2) / (p (1 - a_cl^2) - bw^2),  p > bw^2/(1 - a_cl^2).
    df/dp = 0 <=> (1 - a_cl^2) p^2 - 2 bw^2 p + bw^4 = 0, whose admissible root is
    p* = bw^2 / (1 - |a_cl|), where f(p*) = c^2 bw^2 / (1 - |a_cl|)^2 (the H-inf norm
    of c bw / (z - a_cl) squared, as it must be); f falls on (bw^2/(1-a_cl^2), p*)
    and rises after. So for a given Kt the smallest g is f(min(p*, c_sat / Kt^2)),
    provided c_sat / Kt^2 > bw^2/(1 - a_cl^2) (else infeasible), and gamma_min^2 is
    the minimum of that one-variable function over Kt, found here on a dense grid
    and polished by a bounded scalar search (no LMI involved).
    """
    def h(kt):
        acl = a + b * kt
        if abs(acl) >= 1:
            return math.inf
        beta = 1 - acl * acl
        p = bw * bw / (1 - abs(acl))
        if kt != 0:
            p = min(p, c_sat / kt ** 2)
        if p <= bw * bw / beta:
            return math.inf
        return c * c * p * (p - bw * bw) / (p * beta - bw * bw)
    ks = np.linspace(-(1 + abs(a)) / abs(b), (1 + abs(a)) / abs(b), grid)
    vals = np.array([h(k) for k in ks])
    i = int(np.argmin(vals))
    res = sopt.minimize_scalar(h, bounds=(ks[max(i - 1, 0)], ks[min(i + 1, grid - 1)]),
                               method="bounded", options={"xatol": 1e-12})
    return min(res.fun, vals[i]), res.x


def _design_and_verify(sys_, nu, sigma_w):
    res = design(sys_, nu, sigma_w)
    rec = design_record(sys_, res, math.sqrt(3) * sigma_w)
    return res, verify_design(rec)


def test_scalar_known_answer():
    a, b, bw, c = 0.9, 1.0, 1.0, 1.0
    nu, sigma_w = 0.05, 0.1
    c_sat = 2 * nu ** 2 / (math.pi * sigma_w ** 2)
    g_hand, kt_hand = scalar_gamma_sq(a, b, bw, c, c_sat)
    # the saturation constraint binds: the unconstrained optimum Kt = -0.9 is not allowed
    assert g_hand > 1.0 + 1e-3
    res, ver = _design_and_verify(_map([[a]], [[b]], [[bw]], [[c]]), nu, sigma_w)
    assert res.gamma_sq == pytest.approx(g_hand, rel=2e-4)
    assert res.Kt[0, 0] == pytest.approx(kt_hand, abs=2e-3)
    assert ver["passed"], ver


def test_diagonal_system_is_worst_channel():
    """Two decoupled channels (A, B, Bw, C diagonal): flipping the sign of one
    coordinate maps feasible (Pbar, L) to feasible ones, so averaging (convexity)
    gives a diagonal optimum and gamma_min^2 = max of the two scalar answers."""
    a1, a2 = 0.9, -0.7
    nu, sigma_w = 0.05, 0.1
    c_sat = 2 * nu ** 2 / (math.pi * sigma_w ** 2)
    g1, _ = scalar_gamma_sq(a1, 1.0, 1.0, 1.0, c_sat)
    g2, _ = scalar_gamma_sq(a2, 1.0, 1.0, 1.0, c_sat)
    res, ver = _design_and_verify(_map(np.diag([a1, a2]), np.eye(2), np.eye(2), np.eye(2)),
                                  nu, sigma_w)
    assert res.gamma_sq == pytest.approx(max(g1, g2), rel=2e-4)
    assert ver["passed"], ver


def _random_unstable(n, seed, radius=1.05):
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(n, n))
    A *= radius / max(abs(np.linalg.eigvals(A)))
    return _map(A, rng.normal(size=(n, 2)), rng.normal(size=(n, 1)), rng.normal(size=(1, n)),
                lam=0.05 * math.sqrt(3))


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["stable", "unstable"])
def test_random_systems_pass_verification(kind):
    sys_ = random_stable_map(20, seed=3) if kind == "stable" else _random_unstable(20, seed=4)
    if kind == "unstable":
        assert max(abs(np.linalg.eigvals(sys_.A))) > 1
    _lam, sigma_w = sys_.disturbance_level()
    nu = math.radians(5.14)
    res, ver = _design_and_verify(sys_, nu, sigma_w)
    assert res.status == "optimal"
    assert ver["passed"], ver
    assert ver["qlc_residual"] <= 1e-8
    assert ver["hinf_sweep"] <= res.gamma_min
    # The gain-first QLC solver, started away from the design's N, lands on it.
    fp = solve_fixed_point(sys_.A, sys_.B, sys_.Bw, res.K, nu, sigma_w)
    assert fp.exists and fp.residual <= 1e-8
    np.testing.assert_allclose(fp.N, res.N, atol=1e-7)


def test_N_tends_to_identity_and_gamma_non_increasing():
    sys_ = random_stable_map(6, seed=11)
    _lam, sigma_w = sys_.disturbance_level()
    gammas, Ns = [], []
    for nu_deg in (0.3, 3.0, 30.0, 300.0):
        res = design(sys_, math.radians(nu_deg), sigma_w)
        gammas.append(res.gamma_min)
        Ns.append(res.N.min())
    assert all(b <= a * (1 + 1e-6) for a, b in zip(gammas, gammas[1:])), gammas
    assert gammas[-1] < gammas[0]
    assert Ns[-1] > 0.999 and Ns[-1] >= Ns[0], Ns


def test_uncontrollable_unstable_mode_is_infeasible():
    sys_ = _map(np.diag([1.2, 0.5]), [[0.0], [1.0]], [[1.0], [1.0]], [[1.0, 1.0]])
    with pytest.raises(SynthesisError) as info:
        design(sys_, math.radians(5.0), 0.05)
    assert info.value.status.startswith("infeasible")
    assert "nu = 5 deg" in str(info.value)


def _random_map(n, m, q, p, seed):
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(n, n))
    A *= 0.95 / max(abs(np.linalg.eigvals(A)))
    return LinearMap(A, rng.normal(size=(n, m)), rng.normal(size=(n, q)), rng.normal(size=(p, n)),
                     0.3 * rng.normal(size=(p, m)), 0.3 * rng.normal(size=(p, q)), None, 0.05)


def test_structured_operators_match_brute_force():
    """The structured IPM's A, A^* and Schur matrix sum_k <F_ki, G_k F_kj G_k>, checked
    against the explicit basis matrices F_ki = A_k(e_i), with D, E != 0 and q = p = 2."""
    from lmi.synthesis import Basis, TheoremH1
    sys_ = _random_map(3, 2, 2, 2, seed=1)
    prob = TheoremH1(3, 2, 2, 2)
    sdp = prob.sdp
    sdp.set_data(*prob.scaled_data(sys_, 1.7, Basis(np.eye(3), 1.0)), 1e-6, 2 / math.pi)
    rng = np.random.default_rng(2)
    F = [sdp.op(e) for e in np.eye(sdp.nx)]
    Zs = [(lambda Y: Y + Y.T)(rng.normal(size=C.shape)) for _t, C in sdp.blocks]
    x = rng.normal(size=sdp.nx)
    lhs = sum(np.sum(a * z) for a, z in zip(sdp.op(x), Zs))
    assert lhs == pytest.approx(x @ sdp.adj(Zs), rel=1e-12)
    Gs = [(lambda Y: Y @ Y.T)(rng.normal(size=C.shape)) for _t, C in sdp.blocks]
    M = np.array([[sum(np.sum(Fi[k] * (Gs[k] @ Fj[k] @ Gs[k])) for k in range(len(Gs)))
                   for Fj in F] for Fi in F])
    np.testing.assert_allclose(sdp.schur(Gs), M, rtol=1e-10, atol=1e-10 * abs(M).max())
    # The blocks are (H.24) and (H.25) as cvxpy writes them: compare at a random point.
    prob.set_data(sys_, 1.7, Basis(np.eye(3), 1.0))
    X = sdp.unpack(x)
    prob.Pbar.value, prob.L.value, prob.g.value = X["P"], X["L"], X["g"]
    for con, a, (_t, C) in zip(prob.problem.constraints, sdp.op(x), sdp.blocks):
        np.testing.assert_allclose(con.args[0].value, a + C, atol=1e-12)


@pytest.mark.parametrize("seed", [5, 6])
def test_structured_ipm_matches_clarabel(seed):
    """Same scaled problem, two solvers: both 'optimal', same gamma^2 to 1e-5 relative.

    (Clarabel's 'optimal' point may violate the margined LMIs by its feasibility
    tolerance, ~5e-7 here, which lowers its g by a few 1e-6; the structured IPM's point
    satisfies them, checked below.)"""
    from lmi.synthesis import compiled_problem, rough_basis, basis_from
    sys_ = _random_map(10, 2, 1, 1, seed=seed)
    prob = compiled_problem(10, 2, 1, 1)
    rho = math.radians(5.0) / 0.05
    first = prob.solve(sys_, rho, rough_basis(sys_), solver="clarabel",
                       tol_gap_abs=1e-4, tol_gap_rel=1e-4, tol_feas=1e-6)
    basis = basis_from(first)
    ipm = prob.solve(sys_, rho, basis)
    ref = prob.solve(sys_, rho, basis, solver="clarabel")
    assert ipm.status == ref.status == "optimal"
    assert ipm.solver == "ipm"
    assert ipm.g == pytest.approx(ref.g, rel=1e-5)
    sdp = prob.sdp
    x = np.concatenate([ipm.Pbar[np.triu_indices(10)], ipm.L.reshape(-1, order="F"),
                        [ipm.g / basis.r ** 2]])
    for a, (_t, C) in zip(sdp.op(x), sdp.blocks):
        assert np.linalg.eigvalsh(a + C)[0] >= -1e-9      # >= margin I, up to round-off


def test_ipm_failure_falls_back_to_clarabel(monkeypatch):
    import lmi.synthesis as syn
    sys_ = random_stable_map(6, seed=11)
    _lam, sigma_w = sys_.disturbance_level()
    ref = design(sys_, math.radians(3.0), sigma_w)
    assert ref.solver == "ipm"
    monkeypatch.setattr(syn, "ipm_solve",
                        lambda sdp, tol, **kw: (SolverStatus.STALLED, None, 0))
    res, ver = _design_and_verify(sys_, math.radians(3.0), sigma_w)
    assert res.solver == "clarabel" and res.status == "optimal" and ver["passed"]
    assert res.gamma_sq == pytest.approx(ref.gamma_sq, rel=1e-6)


@pytest.mark.slow
@pytest.mark.parametrize("kind, seed", [("stable", 5), ("unstable", 2)])
def test_thirty_state_designs_pass_verification(kind, seed):
    """n = 30: the stable seed-5 map is badly conditioned (its solve falls back to Clarabel),
    the unstable one has gamma_min near 21; both designs must pass the independent checks."""
    sys_ = random_stable_map(30, seed=seed) if kind == "stable" else _random_unstable(30, seed)
    _lam, sigma_w = sys_.disturbance_level()
    res, ver = _design_and_verify(sys_, math.radians(5.14), sigma_w)
    assert res.status == "optimal"
    assert ver["passed"], ver
    assert ver["hinf_sweep"] <= res.gamma_min * (1 + 1e-7)


@pytest.mark.parametrize("solver, name", [("clarabel", "clarabel"), ("scs", "scs")])
def test_every_solver_solves_the_same_theorem(solver, name):
    """The cvxpy statement of Theorem H.1, solved by Clarabel or by SCS alone, gives the
    structured IPM's optimum (to the solvers' tolerances) and a gain that passes the same
    independent verification."""
    from lmi.verify import verify_design

    sys_ = random_stable_map(8, seed=3)
    lam, sigma_w = sys_.disturbance_level()
    nu = math.radians(4.0)
    ipm = design(sys_, nu, sigma_w)
    other = design(sys_, nu, sigma_w, solver=solver, allow_scs=False)
    assert ipm.solver == "ipm" and other.solver == name
    assert other.status == SolverStatus.OPTIMAL and other.status.solved
    assert other.gamma_min == pytest.approx(ipm.gamma_min, rel=1e-5)
    rec = design_record(sys_, other, lam)
    assert rec["solver"]["name"] == name and rec["solver"]["status"] == "optimal"
    assert verify_design(rec)["passed"]


def test_an_unknown_solver_is_a_value_error():
    sys_ = random_stable_map(4, seed=1)
    with pytest.raises(ValueError, match="unknown solver"):
        design(sys_, 0.1, 0.03, solver="mosek")


def test_the_status_vocabulary_is_closed_and_grouped():
    from lmi import status as S

    assert S.SOLVED | S.CERTIFIED | S.TROUBLE == frozenset(SolverStatus)
    assert not (S.SOLVED & S.CERTIFIED) and not (S.TROUBLE & (S.SOLVED | S.CERTIFIED))
    assert SolverStatus.of("infeasible_inaccurate").infeasible
    assert SolverStatus.of("infeasible_inaccurate").inaccurate
    assert SolverStatus.OPTIMAL == "optimal"  # the JSON's value
    import cvxpy as cp

    for name in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE, cp.INFEASIBLE, cp.INFEASIBLE_INACCURATE,
                 cp.UNBOUNDED, cp.UNBOUNDED_INACCURATE, cp.SOLVER_ERROR, cp.USER_LIMIT):
        assert SolverStatus.of(name) == name  # every status cvxpy returns has a member
    with pytest.raises(ValueError):
        SolverStatus.of("done")


@pytest.mark.slow
def test_a_solve_does_not_depend_on_what_was_solved_before():
    """One compiled cvxpy problem serves every map of a shape; without warm starts a solve's
    verdict is the same after any earlier solve (a warm-started Clarabel kept the shipped
    example's equilibration and failed numerically on the example's A x 100, which is
    infeasible)."""
    from lmi.system import example_system_path, from_dict, load_system_and_disturbance
    import json

    example, _lam, sigma_w = load_system_and_disturbance(example_system_path())
    design(example, math.radians(5.14), sigma_w, solver="clarabel")
    d = json.loads(example_system_path().read_text())
    d["A"] = (100.0 * np.array(d["A"])).tolist()
    unstable = from_dict(d)
    with pytest.raises(SynthesisError) as info:
        design(unstable, math.radians(5.14), unstable.disturbance_level()[1])
    assert info.value.infeasible


def _effort(res):
    """sum_i Kt_i Pbar Kt_i^T: the certificate's bound on the variance entering saturation."""
    return float(np.trace(res.Kt @ res.Pbar @ res.Kt.T))


def test_gamma_above_the_minimum_gives_the_least_effort_gain():
    """gamma_factor > 1: the certificate guarantees factor x gamma_min (verified), and it
    takes no more effort than the optimum's, whose certificate is feasible at that gamma too;
    once gamma exceeds the open loop's norm (a stable map), the least effort is no gain."""
    sys_ = random_stable_map(6, seed=11)
    _lam, sigma_w = sys_.disturbance_level()
    nu = math.radians(5.14)
    best = design(sys_, nu, sigma_w)
    assert best.gamma_factor == 1.0 and best.gamma == best.gamma_min
    efforts = [_effort(best)]
    for factor in (1.1, 1.5):
        res = design(sys_, nu, sigma_w, gamma_factor=factor)
        assert res.gamma_min == pytest.approx(best.gamma_min, rel=1e-9)
        assert res.gamma == pytest.approx(factor * best.gamma_min, rel=1e-12)
        rec = design_record(sys_, res, math.sqrt(3) * sigma_w)
        assert rec["gamma"] == res.gamma and rec["gamma_factor"] == factor
        ver = verify_design(rec)
        assert ver["passed"], ver
        assert best.gamma_min * (1 - 1e-6) <= ver["hinf_sweep"] <= res.gamma
        efforts.append(_effort(res))
    assert efforts[0] > efforts[1] > efforts[2]
    open_norm = max(abs(np.asarray(sys_.C) @ np.linalg.solve(
        np.exp(1j * t) * np.eye(6) - sys_.A, sys_.Bw))[0, 0] for t in np.linspace(0, math.pi, 4001))
    loose = design(sys_, nu, sigma_w, gamma_factor=1.05 * open_norm / best.gamma_min)
    assert np.abs(loose.Kt).max() < 1e-3 * np.abs(best.Kt).max()
    with pytest.raises(ValueError, match="gamma_factor"):
        design(sys_, nu, sigma_w, gamma_factor=0.9)
