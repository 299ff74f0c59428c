"""The regression (H.12)-(H.14) on synthetic data from a known linear map."""

from __future__ import annotations

import json

import numpy as np
import pytest

from lmi import system as lmi_system
from poincare import regression as R
from poincare.rollouts import N_STATE, Dataset


def _stable_map(rng, n=N_STATE):
    A = rng.normal(size=(n, n))
    A *= 0.8 / np.abs(np.linalg.eigvals(A)).max()
    return A, rng.normal(size=(n, 2)), rng.normal(size=(n, 1)), rng.normal(size=(1, n))


def _dataset(A, B, Bw, C, *, rows=400, noise=0.0, offset=None, seed=1, xi=None):
    """Rows of xi(k+1) = A xi + B u + Bw w + offset (+ noise), eta(k+1) = C xi(k+1) + 0.3."""
    rng = np.random.default_rng(seed)
    n = A.shape[0]
    xi = rng.normal(size=(rows, n)) if xi is None else xi
    u, w = rng.uniform(-0.05, 0.05, (rows, 2)), rng.uniform(-0.05, 0.05, rows)
    offset = np.zeros(n) if offset is None else offset
    nxt = xi @ A.T + u @ B.T + np.outer(w, Bw[:, 0]) + offset + noise * rng.normal(size=(rows, n))
    eta = nxt @ C[0] + 0.3
    return Dataset(xi, u, w, nxt, eta, np.zeros(12), np.arange(rows))


def test_fit_recovers_the_map_and_offset():
    rng = np.random.default_rng(0)
    A, B, Bw, C = _stable_map(rng)
    offset = rng.normal(size=N_STATE) * 0.01
    f = R.fit(_dataset(A, B, Bw, C, noise=1e-6, offset=offset), holdout=0.3, seed=3)
    assert np.allclose(f.A, A, atol=1e-4)
    assert np.allclose(f.B, B, atol=1e-2)  # u is small (0.05): its columns are less certain
    assert np.allclose(f.Bw, Bw, atol=1e-2)
    assert np.allclose(f.offset, offset, atol=1e-4)
    assert np.allclose(f.C, C, atol=1e-8)
    assert np.all(f.D == 0) and np.all(f.E == 0)
    assert f.n_train == 280 and f.n_holdout == 120


def test_noiseless_held_out_r2_is_one():
    rng = np.random.default_rng(1)
    f = R.fit(_dataset(*_stable_map(rng)), seed=0)
    assert np.all(f.r2_state > 1 - 1e-10) and f.r2_eta > 1 - 1e-10
    assert f.relative_error < 1e-8 and f.c_residual < 1e-8


def test_r2_and_relative_error_by_hand():
    true, pred = np.array([1.0, 2.0, 3.0]), np.array([1.0, 2.5, 2.5])
    # mean 2, ss_tot = 2, ss_res = 0.5
    assert R.r_squared(true, pred)[0] == pytest.approx(1 - 0.5 / 2)
    assert R.relative_error(true[:, None], pred[:, None]) == pytest.approx(np.sqrt(0.5 / 2))
    assert np.isnan(R.r_squared(np.ones(3), np.ones(3))[0])


def test_split_is_seeded_and_disjoint():
    a, b = R.split(10, 0.3, 5)
    assert len(b) == 3 and not set(a) & set(b) and sorted([*a, *b]) == list(range(10))
    assert all(np.array_equal(x, y) for x, y in zip(R.split(10, 0.3, 5), (a, b)))
    with pytest.raises(ValueError):
        R.split(10, 1.0, 0)


def test_scaling_is_undone():
    """Rescaling a column of the regressor by 1e4 rescales its coefficient by 1e-4, nothing
    else (a fit in other units is the same fit)."""
    rng = np.random.default_rng(2)
    X, theta = rng.normal(size=(50, 4)), rng.normal(size=(4, 3))
    Y = X @ theta
    t1, s1 = R.scaled_lstsq(X, Y)
    X2 = X * np.array([1.0, 1e4, 1e-3, 1.0])
    t2, s2 = R.scaled_lstsq(X2, Y)
    assert np.allclose(t1, theta) and np.allclose(t2 * np.array([1, 1e4, 1e-3, 1])[:, None], theta)
    assert np.allclose(s1, s2)  # the scaled regressor, so the singular values, are unit-free


def test_unexcited_direction_is_found_and_the_projection_keeps_the_rest():
    rng = np.random.default_rng(3)
    A, B, Bw, C = _stable_map(rng)
    xi = rng.normal(size=(300, N_STATE))
    xi[:, 4] = 0.0  # a coordinate never excited
    xi[:, 7] = 2.0 * xi[:, 2]  # and a direction tied to another
    data = _dataset(A, B, Bw, C, xi=xi, rows=300)
    f = R.fit(data, seed=0)
    sv = f.singular_values
    assert (sv < R.EXCITED_TOL * sv[0]).sum() == 2
    T, lift = R.excited_subspace(xi)
    assert T.shape == (N_STATE - 2, N_STATE) and lift.shape == (N_STATE, N_STATE - 2)
    assert np.allclose(T @ lift, np.eye(N_STATE - 2))
    # xi in the data's span is kept exactly (z = T xi loses nothing of it) ...
    assert np.allclose(xi @ T.T @ lift.T, xi)
    # ... and the unexcited coordinate is not in it
    assert np.allclose(lift[4], 0.0)
    # the reduced fit predicts z(k+1) as T times the full fit's xi(k+1): both are the least
    # squares projection on the same column space
    g = R.fit(data, seed=0, projection=T)
    assert g.A.shape == (N_STATE - 2, N_STATE - 2) and g.state_labels[0] == "z0"
    assert np.allclose(g.predict(xi @ T.T, data.u_k, data.w_k),
                       f.predict(xi, data.u_k, data.w_k) @ T.T, atol=1e-8)
    # xi(k+1) leaves that span here (A mixes the coordinates): c_residual says z(k+1) no
    # longer carries eta exactly, where the full state does
    assert g.c_residual > 1e-3 > 1e-8 > f.c_residual


def test_written_json_loads_with_lmi(tmp_path):
    rng = np.random.default_rng(4)
    f = R.fit(_dataset(*_stable_map(rng)), seed=0)
    path = tmp_path / "map.json"
    path.write_text(json.dumps(R.system_record(f, design_lambda=0.05)))
    m = lmi_system.load_system(path)
    assert m.A.shape == (N_STATE, N_STATE) and m.B.shape == (N_STATE, 2)
    assert m.Bw.shape == (N_STATE, 1) and m.C.shape == (1, N_STATE)
    assert m.D.shape == (1, 2) and m.E.shape == (1, 1)
    assert m.disturbance_level() == pytest.approx((0.05, 0.05 / np.sqrt(3)))
    assert np.allclose(m.A, f.A) and m.state_labels == R.STATE_LABELS
    assert json.loads(path.read_text())["fit"]["r2_eta"] == pytest.approx(f.r2_eta)
    data = _dataset(*_stable_map(rng))
    T, _ = R.excited_subspace(data.xi_k @ np.diag([1.0] * 14 + [0.0]))
    path.write_text(json.dumps(R.system_record(R.fit(data, seed=0, projection=T))))
    m = lmi_system.load_system(path)
    assert m.A.shape == (N_STATE - 1, N_STATE - 1) and m.C.shape == (1, N_STATE - 1)
    assert np.allclose(json.loads(path.read_text())["projection"], T)


def test_eta_row_is_h10():
    row = R.eta_row()
    assert row.sum() == pytest.approx(-1.5) and np.count_nonzero(row) == 2


def test_compare_dominant_reads_gait_json_pairs():
    gait = [[0.87, 0.0], [-0.004, 0.0], [0.0, 0.001]]
    c = R.compare_dominant(np.array([0.6 + 0.6j, 0.6 - 0.6j, 0.1]), gait, count=2)
    assert c["reference_moduli"] == pytest.approx([0.87, 0.004])
    assert c["moduli"] == pytest.approx([0.6 * np.sqrt(2)] * 2)
    assert c["dominant_relative_difference"] == pytest.approx(abs(0.6 * np.sqrt(2) - 0.87) / 0.87)


def test_evaluate_on_fresh_rows_of_the_same_map_is_exact_and_degrades_with_curvature():
    """A map fitted on one data set predicts a second, independent one of the same linear map
    exactly; add a curvature in w the map cannot have and R^2(eta) drops below 1."""
    rng = np.random.default_rng(4)
    A, B, Bw, C = _stable_map(rng)
    f = R.fit(_dataset(A, B, Bw, C, seed=1))
    fresh = _dataset(A, B, Bw, C, seed=2)
    report = R.evaluate(f, fresh)
    assert report["rows"] == 400 and report["r2_eta"] == pytest.approx(1.0, abs=1e-9)
    assert report["relative_error"] < 1e-9
    curved = _dataset(A, B, Bw, C, seed=2)
    bend = 400.0 * curved.w_k ** 2
    curved.xi_next = curved.xi_next + np.outer(bend, Bw[:, 0])
    curved.eta_next = curved.eta_next + bend * float(C[0] @ Bw[:, 0])
    assert R.evaluate(f, curved)["r2_eta"] < 0.999


def _synthetic_rollouts(rng, A1, B1, Bw1, x_star, rows=300, frozen=None):
    """Rollout records made by a known linear step on x+ (12), as ``rollouts.rollout`` makes
    them from the simulator: section k with the right leg in stance, k+1 with the left, each
    leg's own x+*. ``frozen``: a coordinate of x+ that never moves (rank-deficient data)."""
    from poincare.rollouts import N_SECTION, Rollout

    out = []
    for _ in range(rows):
        z = rng.normal(size=N_SECTION) * 0.1
        if frozen is not None:
            z[frozen] = 0.0
        v, u = rng.uniform(-0.05, 0.05, 2), rng.uniform(-0.05, 0.05, 2)
        d, w = rng.uniform(-0.02, 0.02), rng.uniform(-0.02, 0.02)
        xi = np.concatenate([z, v, [d]])
        nxt = A1 @ xi + B1 @ u + Bw1 * w
        out.append(Rollout(v, d, u, w, x_star[1] + z, x_star[0] + nxt,
                           float(-nxt[6] - 0.5 * nxt[11] + 1.0), stances=(1, 0)))
    return out


def test_rollouts_of_a_known_linear_step_are_regressed_back_exactly():
    """The whole path from rollout records (per-leg x+* subtracted, v = u(k-1) and d = w(k-1)
    carried into the state) to (H.14): a linear step on x+ gives back A, B, Bw exactly, the
    copy rows of v and d included, and held-out R^2 = 1; C is (H.10)'s row."""
    from poincare.rollouts import N_SECTION, _assemble

    rng = np.random.default_rng(11)
    A1 = rng.normal(size=(N_SECTION, N_STATE)) * 0.2
    B1, Bw1 = rng.normal(size=(N_SECTION, 2)), rng.normal(size=N_SECTION)
    x_star = rng.normal(size=(2, N_SECTION))
    data = _assemble(_synthetic_rollouts(rng, A1, B1, Bw1, x_star), x_star, "synthetic")
    f = R.fit(data)
    A = np.vstack([A1, np.zeros((3, N_STATE))])
    B = np.vstack([B1, np.eye(2), np.zeros((1, 2))])
    Bw = np.concatenate([Bw1, [0.0, 0.0, 1.0]]).reshape(-1, 1)
    np.testing.assert_allclose(f.A, A, atol=1e-9)
    np.testing.assert_allclose(f.B, B, atol=1e-9)
    np.testing.assert_allclose(f.Bw, Bw, atol=1e-9)
    np.testing.assert_allclose(f.offset, 0.0, atol=1e-10)
    np.testing.assert_allclose(f.C[0], R.eta_row(), atol=1e-9)
    assert f.r2_eta == pytest.approx(1.0, abs=1e-12)


def test_rank_deficient_rollouts_are_reported_and_projected_not_inverted_blindly():
    """A coordinate of x+ the data never move: the scaled regressor has a zero singular value
    (reported), the pseudoinverse leaves that column of A at zero instead of inventing it, and
    the excited subspace drops exactly that direction."""
    from poincare.rollouts import N_SECTION, _assemble

    rng = np.random.default_rng(12)
    A1 = rng.normal(size=(N_SECTION, N_STATE)) * 0.2
    B1, Bw1 = rng.normal(size=(N_SECTION, 2)), rng.normal(size=N_SECTION)
    x_star = np.zeros((2, N_SECTION))
    data = _assemble(_synthetic_rollouts(rng, A1, B1, Bw1, x_star, frozen=4), x_star, "s")
    f = R.fit(data)
    assert f.singular_values[-1] < 1e-12 * f.singular_values[0]
    np.testing.assert_allclose(f.A[:, 4], 0.0, atol=1e-12)
    T, _ = R.excited_subspace(data.xi_k)
    assert T.shape == (N_STATE - 1, N_STATE)
    np.testing.assert_allclose(T[:, 4], 0.0, atol=1e-12)
