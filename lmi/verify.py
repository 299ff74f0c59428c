"""Independent check of a Theorem H.1 design. Shares no code with synthesis or qlc.

Given the design's matrices it checks, from scratch:
1. the quasilinear loop Acl = A + B N K is Schur stable (eigenvalues);
2. ||T_wy||_inf <= gamma for Acl, Ccl = C + D N K, Bw, E: a dense sweep of the unit
   circle (z = e^{j theta}, theta in [0, pi] since the data are real) refined at the
   largest peaks by bounded scalar search; python-control's ``system_norm(., 'inf')``
   as a second opinion (it returns the L-infinity norm, so only after step 1, and only
   where it can: without slycot it refuses poles at z = 0);
3. the LMIs (H.24) and (H.25) rebuilt from (Pbar, L, gamma) have positive minimum
   eigenvalues, and L Pbar^-1 = N K;
4. the QLC fixed point (H.20)-(H.22): P from a Kronecker-product solve of (H.22),
   |N_i - erf(nu / (sqrt2 sigma_i))| <= tol.
"""
from __future__ import annotations

import math

import numpy as np
import scipy.optimize as sopt
from scipy.special import erf


def _arr(x, shape=None):
    a = np.atleast_2d(np.asarray(x, dtype=float)) if shape is None else np.asarray(x,
                                                                                   float).reshape(shape)
    return a


def _freq_gain(Acl, Bw, Ccl, E, theta):
    """Largest singular value of T_wy(e^{j theta}) for an array of theta."""
    theta = np.atleast_1d(theta)
    n = Acl.shape[0]
    Z = np.exp(1j * theta)[:, None, None] * np.eye(n)[None] - Acl[None]
    X = np.linalg.solve(Z, np.broadcast_to(Bw.astype(complex), (len(theta),) + Bw.shape))
    H = Ccl[None] @ X + E[None]
    return np.linalg.svd(H, compute_uv=False)[:, 0]


def hinf_by_sweep(Acl, Bw, Ccl, E, n_grid: int = 4096) -> tuple[float, float]:
    """(peak gain, theta of the peak) for a stable discrete system."""
    theta = np.linspace(0.0, math.pi, n_grid)
    gains = _freq_gain(Acl, Bw, Ccl, E, theta)
    # Refine the 5 largest local maxima of the grid (the true peak may be between points).
    idx = [i for i in range(n_grid)
           if gains[i] >= gains[max(i - 1, 0)] and gains[i] >= gains[min(i + 1, n_grid - 1)]]
    idx = sorted(idx, key=lambda i: -gains[i])[:5]
    best, best_theta = float(gains.max()), float(theta[gains.argmax()])
    h = math.pi / (n_grid - 1)
    for i in idx:
        lo, hi = max(theta[i] - h, 0.0), min(theta[i] + h, math.pi)
        res = sopt.minimize_scalar(lambda t: -_freq_gain(Acl, Bw, Ccl, E, t)[0],
                                   bounds=(lo, hi), method="bounded", options={"xatol": 1e-12})
        for t in (res.x, lo, hi):
            val = float(_freq_gain(Acl, Bw, Ccl, E, t)[0])
            if val > best:
                best, best_theta = val, float(t)
    return best, best_theta


def hinf_python_control(Acl, Bw, Ccl, E):
    """python-control's L-inf norm (equal to H-inf for a stable loop): (value, method).

    Without slycot, python-control refuses discrete systems with poles at z = 0 (the
    shift states v, d give such poles). Then the loop is mapped by the bilinear
    transform z = (1 + s)/(1 - s), which sends the unit circle onto the imaginary axis
    and so keeps the norm: Ac = (A - I)(A + I)^-1, Bc = sqrt2 (A + I)^-1 B,
    Cc = sqrt2 C (A + I)^-1, Dc = E - C (A + I)^-1 B; its continuous-time norm is
    computed by python-control's Hamiltonian method. Returns (None, reason) on refusal.
    """
    try:
        import control
    except ImportError as exc:  # pragma: no cover - control is a dependency
        return None, f"python-control unavailable: {exc}"
    try:
        return float(control.system_norm(control.ss(Acl, Bw, Ccl, E, dt=True), p="inf")), "discrete"
    except Exception:           # refusal is expected without slycot; try the bilinear image
        pass
    try:
        n = Acl.shape[0]
        M = np.linalg.inv(Acl + np.eye(n))
        Ac, Bc = (Acl - np.eye(n)) @ M, math.sqrt(2.0) * M @ Bw
        Cc, Dc = math.sqrt(2.0) * Ccl @ M, E - Ccl @ M @ Bw
        return float(control.system_norm(control.ss(Ac, Bc, Cc, Dc), p="inf")), "bilinear"
    except Exception as exc:    # a second opinion may be unavailable, never fatal
        return None, f"{type(exc).__name__}: {str(exc).splitlines()[0]}"


def lyapunov_kron(Acl, Bw):
    """P = Acl P Acl^T + Bw Bw^T by the vec / Kronecker identity (independent of scipy's)."""
    n = Acl.shape[0]
    M = np.eye(n * n) - np.kron(Acl, Acl)
    P = np.linalg.solve(M, (Bw @ Bw.T).reshape(-1)).reshape(n, n)
    return 0.5 * (P + P.T)


def lmi_matrices(A, B, Bw, C, D, E, Pbar, L, gamma, nu, sigma_w):
    """(H.24) and the per-input (H.25) matrices in the file's coordinates."""
    n, q, p = A.shape[0], Bw.shape[1], C.shape[0]
    X12 = A @ Pbar + B @ L
    X24 = Pbar @ C.T + L.T @ D.T
    H24 = np.block([
        [Pbar, X12, Bw, np.zeros((n, p))],
        [X12.T, Pbar, np.zeros((n, q)), X24],
        [Bw.T, np.zeros((q, n)), np.eye(q), E.T],
        [np.zeros((p, n)), X24.T, E, gamma ** 2 * np.eye(p)],
    ])
    corner = 2.0 * nu ** 2 / (math.pi * sigma_w ** 2)
    H25 = [np.block([[np.array([[corner]]), L[i:i + 1]], [L[i:i + 1].T, Pbar]])
           for i in range(L.shape[0])]
    return H24, H25


def _min_eig_scaled(M):
    """Smallest eigenvalue of D^-1/2 M D^-1/2, D = diag(M): congruence keeps the sign
    and removes the units' scale, so 'positive' is judged at the matrix's own size."""
    d = np.sqrt(np.maximum(np.abs(np.diag(M)), 1e-300))
    S = M / d[:, None] / d[None, :]
    return float(np.linalg.eigvalsh(0.5 * (S + S.T)).min())


def verify_design(d: dict, qlc_tol: float = 1e-8, hinf_rtol: float = 1e-7,
                  n_grid: int = 4096) -> dict:
    """Check a design dict (the design JSON's fields) and return a report with 'passed'."""
    A, B = _arr(d["A"]), _arr(d["B"])
    n, m = B.shape
    Bw, C = _arr(d["Bw"]).reshape(n, -1), _arr(d["C"]).reshape(-1, n)
    p, q = C.shape[0], Bw.shape[1]
    D = _arr(d["D"]).reshape(p, m) if d.get("D") is not None else np.zeros((p, m))
    E = _arr(d["E"]).reshape(p, q) if d.get("E") is not None else np.zeros((p, q))
    K = _arr(d["K"]).reshape(m, n)
    N = np.asarray(d["qlc"]["N"], float).reshape(m)
    # the bound the certificate is for: gamma_min, or the design's gamma above it
    gamma = float(d.get("gamma", d["gamma_min"]))
    nu = math.radians(float(d["nu_deg"]))
    sigma_w = float(d["sigma_w"])
    report: dict = {}

    NK = N[:, None] * K
    Acl = A + B @ NK
    Ccl = C + D @ NK
    rho = float(max(abs(np.linalg.eigvals(Acl))))
    report["spectral_radius"] = rho
    report["schur_stable"] = rho < 1.0
    report["N_in_0_1"] = bool(np.all((N > 0) & (N <= 1)))

    if report["schur_stable"]:
        peak, theta = hinf_by_sweep(Acl, Bw, Ccl, E, n_grid)
        pc, why = hinf_python_control(Acl, Bw, Ccl, E)
    else:
        peak, theta, pc, why = math.inf, math.nan, None, "loop not stable"
    report["hinf_sweep"] = peak
    report["hinf_peak_theta"] = theta
    report["hinf_python_control"] = pc
    report["hinf_python_control_method"] = why
    report["hinf_le_gamma"] = bool(peak <= gamma * (1 + hinf_rtol))
    if pc is not None:
        # The second opinion must also certify ||T_wy|| <= gamma. How closely the two methods
        # agree is reported, not required: the sweep's value is an exact evaluation of
        # |T(e^{j theta})| and so a lower bound of the norm, and python-control's bisection
        # (discrete-time Hamiltonian without slycot) is seen to land up to ~1e-4 below it.
        report["hinf_python_control_le_gamma"] = bool(pc <= gamma * (1 + hinf_rtol))
        report["hinf_methods_rel_diff"] = float(abs(pc - peak) / max(peak, 1e-300))

    cert = d.get("certificate") or {}
    if "P_bar" in cert and "L" in cert:
        Pbar = _arr(cert["P_bar"]).reshape(n, n)
        L = _arr(cert["L"]).reshape(m, n)
        H24, H25 = lmi_matrices(A, B, Bw, C, D, E, Pbar, L, gamma, nu, sigma_w)
        report["lmi_min_eig_H24"] = _min_eig_scaled(H24)
        report["lmi_min_eig_H25"] = [_min_eig_scaled(M) for M in H25]
        report["lmi_positive"] = bool(report["lmi_min_eig_H24"] > 0
                                      and min(report["lmi_min_eig_H25"]) > 0)
        Kt = np.linalg.solve(Pbar, L.T).T
        report["gain_residual"] = float(np.linalg.norm(Kt - NK) / max(np.linalg.norm(NK), 1e-300))
        report["gain_consistent"] = report["gain_residual"] <= 1e-6
    else:
        report["lmi_positive"] = None

    if report["schur_stable"]:
        P = lyapunov_kron(Acl, Bw)
        sig = sigma_w * np.sqrt(np.maximum(np.einsum("ij,jk,ik->i", K, P, K), 0.0))
        target = np.where(sig > 0, erf(nu / (math.sqrt(2) * np.where(sig > 0, sig, 1.0))), 1.0)
        report["qlc_residual"] = float(np.max(np.abs(N - target)))
        report["lyapunov_residual"] = float(np.linalg.norm(Acl @ P @ Acl.T - P + Bw @ Bw.T)
                                            / max(np.linalg.norm(P), 1e-300))
    else:
        report["qlc_residual"] = math.inf
    report["qlc_fixed_point"] = report["qlc_residual"] <= qlc_tol

    checks = ["schur_stable", "N_in_0_1", "hinf_le_gamma", "qlc_fixed_point"]
    if report["lmi_positive"] is not None:
        checks += ["lmi_positive", "gain_consistent"]
    if "hinf_python_control_le_gamma" in report:
        checks.append("hinf_python_control_le_gamma")
    report["checks"] = checks
    report["passed"] = bool(all(report[c] for c in checks))
    return report
