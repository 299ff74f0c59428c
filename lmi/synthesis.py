"""Theorem H.1: quasilinear H-infinity state feedback for saturated inputs.

:class:`TheoremH1` states the problem once, in cvxpy (the reference statement, solved by
Clarabel or SCS); the structured interior-point method of :mod:`lmi.ipm` solves the same
scaled LMIs ~10x faster and is the default (``solver="ipm"``). Tests hold the IPM to the cvxpy
problem.

Problem (for given nu and sigma_w): minimise g = gamma^2 over Pbar = Pbar^T and L s.t.

  (H.24)  [ Pbar          A Pbar + B L   Bw    0                    ]
          [ (.)^T         Pbar           0     Pbar C^T + L^T D^T   ]  >  0
          [ Bw^T          0              I_q   E^T                  ]
          [ 0             (.)^T          E     g I_p                ]

  (H.25)  [ 2 nu^2/(pi sigma_w^2)   L_i  ]
          [ L_i^T                   Pbar ]  >  0,   i = 1..m (one per input row).

Then Kt = L Pbar^-1 is the quasilinear loop gain N K, and N, K follow from the QLC
fixed point (:func:`lmi.qlc.quasilinear_gains_for_loop`).

Derivation notes / departures from the text (see docs/outer_loop.md):
* (H.24) is the discrete bounded-real lemma for the loop (H.19): its Schur complement
  is Pbar - Bw Bw^T - Acl (Pbar^-1 - Ccl^T Ccl / g)^-1 Acl^T > 0 with Acl = A + B Kt,
  Ccl = C + D Kt, the dual H-infinity Riccati inequality of ||T_wy||_inf < gamma.
  D and E (zero in the thesis) enter as written above.
* (H.25) as printed has a scalar corner next to the m x n matrix L. What the QLC
  existence condition needs is, per input, (Kt P Kt^T)_ii < 2 nu^2/(pi sigma_w^2)
  (see lmi.qlc), and Pbar > P follows from (H.24), so we impose it row by row.
* (H.26) is the leading 3x3 block principal submatrix of (H.24), hence implied by
  it, and is dropped (it only made the solve 3x slower).
* Strict inequalities become ">= margin * I" in the scaled problem below.

Scaling. With rho = nu / sigma_w, a basis T (xi = T xi_s) and an output scale r:
  As = T^-1 A T, Bs = rho T^-1 B, Bws = T^-1 Bw, Cs = C T / r, Ds = rho D / r,
  Es = E / r,  Pbar = T Pbar_s T^T,  L = rho L_s T^T,  g = r^2 g_s,
and the congruences diag(T^-1, T^-1, I, 1/r) on (H.24) and diag(1/rho, T^-1) on
(H.25) turn the problem into the same LMIs in scaled data, with the corner of
(H.25) normalised to 2/pi. Only nu/sigma_w matters. All scaled matrices are cvxpy
Parameters, so one compiled problem per shape (n, m, q, p) serves every nu and
every basis. The default solver is not Clarabel but :class:`lmi.ipm.StructuredSDP`, an
interior-point method for exactly these LMIs (~10x faster, see docs/outer_loop.md);
Clarabel is its fallback. A first pass (loose gap tolerance) in a rough basis gives Pbar; the
final pass uses T = Pbar^(1/2) and r = gamma of the first pass, so that Pbar_s ~ I,
g_s ~ 1 and the margin is relative. Only the final pass's status counts.
"""
from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass, field

import cvxpy as cp
import numpy as np
import scipy.linalg as sla

from .ipm import OneBlasThread, StructuredSDP, ipm_solve
from .qlc import quasilinear_gains_for_loop
from .status import CERTIFIED, SOLVERS, Solver, SolverStatus
from .system import LinearMap

MARGIN = 1e-6            # strictness margin of every LMI, in scaled units
LOOSE = {"tol_gap_abs": 1e-4, "tol_gap_rel": 1e-4, "tol_feas": 1e-6}
IPM_TOL = 1e-8           # residuals and relative gap of an 'optimal' structured IPM solve
                         # (Clarabel's default optimality tolerances); it aims at 1e-9
IPM_LOOSE = 1e-5         # the same for the first (rough-basis) pass
#: SCS's options: its defaults (1e-4) are far looser than the optimum the design needs
SCS_OPTIONS = {"eps_abs": 1e-9, "eps_rel": 1e-9, "max_iters": 200_000}


class SynthesisError(RuntimeError):
    """Theorem H.1 returned no usable solution. ``status`` is the last solver status;
    :attr:`infeasible` tells a certified infeasible problem from numerical trouble. The message
    says which, in this package's words."""

    def __init__(self, nu: float, status: SolverStatus, detail: str = ""):
        self.nu = nu
        self.status = SolverStatus(status)
        self.infeasible = self.status.infeasible
        at = f"nu = {math.degrees(nu):.6g} deg"
        if detail:
            msg = f"Theorem H.1 at {at}: {detail}"
        elif self.infeasible:
            accuracy = " (to the solver's reduced accuracy)" if self.status.inaccurate else ""
            msg = (f"Theorem H.1 is infeasible at {at}: no gain meets (H.24)-(H.25) for this map"
                   f"{accuracy}")
        else:
            msg = (f"Theorem H.1 at {at}: numerical trouble, the solvers certified neither an "
                   f"optimum nor infeasibility (last status {self.status})")
        super().__init__(msg)


@dataclass
class Basis:
    """Scaling of one solve: xi = T xi_s, y = r y_s."""
    T: np.ndarray
    r: float


@dataclass
class RawSolution:
    """One pass of one solver, in the scaled coordinates of its basis; ``detail`` is the
    solver's own words when it raised."""
    status: SolverStatus
    g: float
    Pbar: np.ndarray
    L: np.ndarray
    solve_time: float
    iterations: int
    solver: str
    basis: Basis = field(repr=False, default=None)
    detail: str = ""


class TheoremH1:
    """Theorem H.1 for systems of shape (n, m, q, p): the structured interior-point
    solver (default) and the cvxpy + Clarabel problem (built on first use, compiled
    once; the fallback and the reference)."""

    def __init__(self, n: int, m: int, q: int, p: int, margin: float = MARGIN):
        self.shape = (n, m, q, p)
        self.margin = margin
        self.sdp = StructuredSDP(n, m, q, p)
        self._cvx = None
        self._gentlest = None

    def _build_cvxpy(self) -> None:
        n, m, q, p = self.shape
        self.As = cp.Parameter((n, n), name="As")
        self.Bs = cp.Parameter((n, m), name="Bs")
        self.Bws = cp.Parameter((n, q), name="Bws")
        self.Cs = cp.Parameter((p, n), name="Cs")
        self.Ds = cp.Parameter((p, m), name="Ds")
        self.Es = cp.Parameter((p, q), name="Es")
        self.Pbar = cp.Variable((n, n), symmetric=True, name="Pbar_s")
        self.L = cp.Variable((m, n), name="L_s")
        self.g = cp.Variable((1, 1), name="g_s")
        self._cvx = cp.Problem(cp.Minimize(self.g[0, 0]),
                               self._constraints(self.Pbar, self.L, self.g))

    def _constraints(self, Pb, L, g) -> list:
        """(H.24) with g (1 x 1, variable or parameter) and each row's (H.25), scaled."""
        n, m, q, p = self.shape
        margin = self.margin
        # Every block as an explicit 2-D piece; the lower triangle is the transpose
        # of the upper one, so the matrix is symmetric by construction.
        X12 = self.As @ Pb + self.Bs @ L                    # A Pbar + B L
        X24 = Pb @ self.Cs.T + L.T @ self.Ds.T               # (C Pbar + D L)^T
        Z = np.zeros
        H24 = cp.bmat([
            [Pb, X12, self.Bws, Z((n, p))],
            [X12.T, Pb, Z((n, q)), X24],
            [self.Bws.T, Z((q, n)), np.eye(q), self.Es.T],
            [Z((p, n)), X24.T, self.Es, g if p == 1 else cp.kron(np.eye(p), g)],
        ])
        cons = [H24 >> margin * np.eye(2 * n + q + p)]
        corner = np.full((1, 1), 2.0 / math.pi)              # 2 nu^2/(pi sigma_w^2), scaled
        for i in range(m):
            Li = L[i:i + 1, :]
            cons.append(cp.bmat([[corner, Li], [Li.T, Pb]]) >> margin * np.eye(n + 1))
        return cons

    def _build_gentlest(self) -> None:
        """Theorem H.1's LMIs at a fixed g, minimising sum_i t_i with
        [t_i, L_i; L_i^T, Pbar] >= 0, i.e. t_i >= Kt_i Pbar Kt_i^T, the bound (H.21) puts on
        the variance entering saturation i: the least effort that still guarantees gamma."""
        _ = self.problem  # builds the data parameters
        n, m = self.shape[0], self.shape[1]
        self.g_fixed = cp.Parameter((1, 1), name="g_fixed", nonneg=True)
        self.Pbar_e = cp.Variable((n, n), symmetric=True, name="Pbar_e")
        self.L_e = cp.Variable((m, n), name="L_e")
        t = cp.Variable((m, 1), name="t")
        cons = self._constraints(self.Pbar_e, self.L_e, self.g_fixed)
        for i in range(m):
            Li = self.L_e[i:i + 1, :]
            cons.append(cp.bmat([[t[i:i + 1, :], Li], [Li.T, self.Pbar_e]]) >> 0)
        self._gentlest = cp.Problem(cp.Minimize(cp.sum(t)), cons)

    def solve_gentlest(self, sys: LinearMap, rho: float, basis: Basis, g: float,
                       solver: Solver = Solver.CLARABEL) -> RawSolution:
        """The least-effort certificate at gamma^2 = ``g`` (unscaled), by cvxpy + ``solver``."""
        if getattr(self, "_gentlest", None) is None:
            self._build_gentlest()
        self.set_data(sys, rho, basis)
        self.g_fixed.value = np.full((1, 1), g / basis.r ** 2)
        kw = {"direct_solve_method": "faer"} if solver == Solver.CLARABEL else dict(SCS_OPTIONS)
        t0 = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            try:
                self._gentlest.solve(solver=Solver(solver).cvxpy_name, warm_start=False, **kw)
            except cp.error.SolverError as exc:
                return RawSolution(SolverStatus.SOLVER_ERROR, math.nan, None, None,
                                   time.perf_counter() - t0, 0, solver, basis, detail=str(exc))
        status = SolverStatus.of(self._gentlest.status)
        iters = self._gentlest.solver_stats.num_iters or 0
        if not status.solved:
            return RawSolution(status, math.nan, None, None, time.perf_counter() - t0, iters,
                               solver, basis)
        Pb_s = 0.5 * (self.Pbar_e.value + self.Pbar_e.value.T)
        return RawSolution(status, float(g), Pb_s, self.L_e.value.copy(),
                           time.perf_counter() - t0, iters, solver, basis)

    @property
    def problem(self) -> cp.Problem:
        if self._cvx is None:
            self._build_cvxpy()
        return self._cvx

    @staticmethod
    def scaled_data(sys: LinearMap, rho: float, basis: Basis):
        """(As, Bs, Bws, Cs, Ds, Es) of the scaled problem."""
        T, r = basis.T, basis.r
        Ti_A = np.linalg.solve(T, np.column_stack([sys.A @ T, sys.B, sys.Bw]))
        n, m = sys.n, sys.m
        return (Ti_A[:, :n], rho * Ti_A[:, n:n + m], Ti_A[:, n + m:], sys.C @ T / r,
                rho * sys.D / r, sys.E / r)

    def set_data(self, sys: LinearMap, rho: float, basis: Basis) -> None:
        _ = self.problem  # builds the cvxpy problem if needed
        (self.As.value, self.Bs.value, self.Bws.value, self.Cs.value, self.Ds.value,
         self.Es.value) = self.scaled_data(sys, rho, basis)

    def solve(self, sys: LinearMap, rho: float, basis: Basis, solver: Solver = Solver.IPM,
              **opts) -> RawSolution:
        if solver == Solver.IPM:
            return self._solve_ipm(sys, rho, basis, **opts)
        self.set_data(sys, rho, basis)
        kw = {"direct_solve_method": "faer"} if solver == Solver.CLARABEL else {}
        kw.update(opts)
        # no warm start: cvxpy would update the previous solve's solver in place (Clarabel
        # keeps the old data's equilibration; SCS starts from the old iterate), and a solve's
        # answer would depend on what was solved before it (a Clarabel solve of the shipped
        # example made Clarabel fail numerically on the example's A x 100 afterwards)
        kw.setdefault("warm_start", False)
        t0 = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")      # the status is checked below, not warned about
            try:
                self.problem.solve(solver=Solver(solver).cvxpy_name, **kw)
            except cp.error.SolverError as exc:
                return RawSolution(SolverStatus.SOLVER_ERROR, math.nan, None, None,
                                   time.perf_counter() - t0, 0, solver, basis, detail=str(exc))
        elapsed = time.perf_counter() - t0
        status = SolverStatus.of(self.problem.status)
        stats = self.problem.solver_stats
        if not status.solved:
            return RawSolution(status, math.nan, None, None, elapsed,
                               stats.num_iters or 0, solver, basis)
        r = basis.r
        Pb_s = 0.5 * (self.Pbar.value + self.Pbar.value.T)
        return RawSolution(status, float(self.g.value[0, 0]) * r * r, Pb_s, self.L.value.copy(),
                           elapsed, stats.num_iters or 0, solver, basis)

    def _solve_ipm(self, sys: LinearMap, rho: float, basis: Basis, tol: float = IPM_TOL,
                   **_ignored) -> RawSolution:
        t0 = time.perf_counter()
        self.sdp.set_data(*self.scaled_data(sys, rho, basis), self.margin, 2.0 / math.pi)
        with OneBlasThread():
            status, x, iters = ipm_solve(self.sdp, tol)
        elapsed = time.perf_counter() - t0
        if x is None or not np.all(np.isfinite(x)):
            return RawSolution(status, math.nan, None, None, elapsed, iters, Solver.IPM, basis)
        X = self.sdp.unpack(x)
        r = basis.r
        if status != SolverStatus.OPTIMAL:
            # A failed solve still hands back its last iterate when that satisfies the
            # LMIs (to 1e-6): not an answer, but a better basis for a retry.
            lmin = min(sla.eigvalsh(a + C, driver="evr", subset_by_index=[0, 0])[0]
                       for a, (_t, C) in zip(self.sdp.op(x), self.sdp.blocks))
            if not lmin >= -1e-6:
                return RawSolution(status, math.nan, None, None, elapsed, iters, Solver.IPM, basis)
        return RawSolution(status,
                           float(X["g"][0, 0]) * r * r, X["P"].copy(), X["L"].copy(),
                           elapsed, iters, Solver.IPM, basis)


_PROBLEMS: dict[tuple, TheoremH1] = {}


def compiled_problem(n: int, m: int, q: int, p: int) -> TheoremH1:
    """One compiled problem per shape and process (a sweep compiles once)."""
    key = (n, m, q, p)
    if key not in _PROBLEMS:
        _PROBLEMS[key] = TheoremH1(n, m, q, p)
    return _PROBLEMS[key]


def rough_basis(sys: LinearMap) -> Basis:
    """A first basis T = t I: t^2 the mean variance of a stabilised loop (cheap, robust)."""
    A, B, Bw = sys.A, sys.B, sys.Bw
    n = sys.n
    try:
        if max(abs(np.linalg.eigvals(A))) < 1.0:
            Acl = A
        else:
            X = sla.solve_discrete_are(A, B, np.eye(n), np.eye(sys.m))
            Acl = A - B @ np.linalg.solve(np.eye(sys.m) + B.T @ X @ B, B.T @ X @ A)
        P = sla.solve_discrete_lyapunov(Acl, Bw @ Bw.T)
        t2 = float(np.trace(P)) / n
    except (np.linalg.LinAlgError, ValueError):
        t2 = float(np.sum(Bw * Bw)) / n
    if not (math.isfinite(t2) and t2 > 0):
        t2 = 1.0
    t = math.sqrt(t2)
    r = max(float(np.linalg.norm(sys.C)) * t, 1e-12)
    return Basis(t * np.eye(n), r)


def basis_from(raw: RawSolution) -> Basis:
    """T = Pbar^(1/2) (symmetric square root) and r = gamma of a previous solve."""
    T0 = raw.basis.T
    Pbar = T0 @ raw.Pbar @ T0.T
    w, V = np.linalg.eigh(0.5 * (Pbar + Pbar.T))
    w = np.maximum(w, w.max() * 1e-12)
    return Basis((V * np.sqrt(w)) @ V.T, math.sqrt(max(raw.g, 1e-300)))


def unscale(raw: RawSolution, rho: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(Pbar, L, Kt) in the coordinates of the system file."""
    T = raw.basis.T
    Pbar = T @ raw.Pbar @ T.T
    L = rho * raw.L @ T.T
    # Kt = L Pbar^-1 = rho L_s Pbar_s^-1 T^-1, formed in the well-conditioned scaled basis.
    Kt = rho * np.linalg.solve(T.T, np.linalg.solve(raw.Pbar, raw.L.T)).T
    return 0.5 * (Pbar + Pbar.T), L, Kt


def _first_pass_options(name: str) -> dict:
    """A rough-basis pass only has to find a basis: loose tolerances."""
    return {Solver.IPM: {"tol": IPM_LOOSE}, Solver.CLARABEL: LOOSE,
            Solver.SCS: {**SCS_OPTIONS, "eps_abs": 1e-6, "eps_rel": 1e-6}}[Solver(name)]


def _final_pass_options(name: str) -> dict:
    return SCS_OPTIONS if name == Solver.SCS else {}


def solve_h1(sys: LinearMap, nu: float, sigma_w: float, basis: Basis | None = None,
             solver: str = "ipm", allow_scs: bool = True
             ) -> tuple[RawSolution, list[RawSolution]]:
    """Minimise gamma^2 of Theorem H.1 at saturation level nu (rad, units of u).

    Without a basis: a loose first pass in :func:`rough_basis`, then the final pass in
    the basis of its solution. With a basis (a sweep's warm start): one pass. With
    ``solver="ipm"`` each pass is the structured IPM first; if it stalls on a feasible point
    it is re-scaled there and retried, and if it still cannot certify the optimum, the cvxpy +
    Clarabel path takes over (with its own re-scaled retries, then SCS unless ``allow_scs`` is
    false). Clarabel also supplies the infeasibility certificate. ``"clarabel"`` starts at
    Clarabel; ``"scs"`` uses SCS alone. Raises SynthesisError unless the final status is
    OPTIMAL, ValueError for a bad ``nu`` or ``solver``.
    """
    if not (math.isfinite(nu) and nu > 0):
        raise ValueError(f"nu must be positive, got {nu}")
    if solver not in SOLVERS:
        raise ValueError(f"unknown solver {solver!r}: expected one of {', '.join(SOLVERS)}")
    chain = {Solver.IPM: (Solver.IPM, Solver.CLARABEL), Solver.CLARABEL: (Solver.CLARABEL,),
             Solver.SCS: (Solver.SCS,)}[Solver(solver)]
    prob = compiled_problem(sys.n, sys.m, sys.q, sys.p)
    rho = nu / sigma_w
    passes: list[RawSolution] = []

    def run(name: str, at: Basis, options: dict) -> RawSolution:
        passes.append(prob.solve(sys, rho, at, solver=name, **options))
        return passes[-1]

    if basis is None:
        for name in chain:
            first = run(name, rough_basis(sys), _first_pass_options(name))
            if first.Pbar is not None:
                break
        if first.Pbar is None and not first.status.infeasible:
            # Clarabel fails numerically in the rough basis of a strongly unstable map (x100 of
            # the example's A) but finds the certificate in the file's own coordinates
            first = run(chain[-1], Basis(np.eye(sys.n), 1.0), _final_pass_options(chain[-1]))
        if first.Pbar is None:
            raise SynthesisError(nu, first.status)
        basis = basis_from(first)
    for name in chain:
        for _attempt in range(3):
            raw = run(name, basis, _final_pass_options(name))
            if raw.status == SolverStatus.OPTIMAL:
                return raw, passes
            if raw.Pbar is None:
                break
            basis = basis_from(raw)      # stalled or inaccurate on a feasible point: re-scale
    if allow_scs and Solver.SCS not in chain and raw.status not in CERTIFIED:
        scs = run(Solver.SCS, basis, SCS_OPTIONS)
        if scs.status == SolverStatus.OPTIMAL:
            return scs, passes
    raise SynthesisError(nu, raw.status)


@dataclass(frozen=True)
class H1Design:
    """A Theorem H.1 design at saturation level ``nu`` (rad, units of u).

    ``K`` and ``N`` are the gain and the quasilinear gains of (H.20)-(H.22) (``Kt`` = N K
    the loop gain); ``P`` the state covariance of the loop, ``sigma_u`` the input standard
    deviations, ``qlc_residual`` the fixed point's residual; ``Pbar`` and ``L`` the LMIs'
    certificate (Kt = L Pbar^-1) in the map's coordinates. ``status`` and ``solver`` are the
    final pass's; the times and iterations count every pass; ``basis`` warm-starts a nearby
    solve (:func:`solve_h1`).
    """
    nu: float
    sigma_w: float
    gamma_min: float
    gamma_sq: float
    K: np.ndarray
    N: np.ndarray
    Kt: np.ndarray
    P: np.ndarray
    sigma_u: np.ndarray
    qlc_residual: float
    Pbar: np.ndarray
    L: np.ndarray
    status: SolverStatus
    solver: str
    solve_time_s: float
    final_solve_time_s: float
    iterations: list[int]
    basis: Basis = field(repr=False)
    #: the design guarantees gamma = gamma_factor * gamma_min (1: the optimum itself; above
    #: 1, the least-effort certificate at that gamma, :meth:`TheoremH1.solve_gentlest`)
    gamma_factor: float = 1.0

    @property
    def gamma(self) -> float:
        """The H-infinity bound the certificate (Pbar, L) guarantees."""
        return self.gamma_factor * self.gamma_min


def design(sys: LinearMap, nu: float, sigma_w: float, basis: Basis | None = None,
           solver: str = "ipm", allow_scs: bool = True,
           gamma_factor: float = 1.0) -> H1Design:
    """Theorem H.1 design at nu (rad): gamma_min, K, N and the LMI certificate; with
    ``gamma_factor`` > 1, the gain of least effort (sum of the variances entering the
    saturations, (H.21)) whose certificate still guarantees gamma_factor * gamma_min.

    Parameters
    ----------
    sys : LinearMap
        The discrete linear map (H.19).
    nu : float
        Saturation level of each input, in the units of u (rad for the robot).
    sigma_w : float
        Standard deviation of the disturbance (units of w).
    basis : Basis, optional
        Warm start: the ``basis`` of a nearby design (skips the rough first pass).
    solver : {"ipm", "clarabel", "scs"}
        See :func:`solve_h1`.
    allow_scs : bool
        Let the IPM and Clarabel fall back to SCS.
    gamma_factor : float
        >= 1: the bound the design guarantees, relative to gamma_min.

    Returns
    -------
    H1Design
        :func:`lmi.record.design_record` turns it into the design JSON.

    Raises
    ------
    SynthesisError
        Infeasible, numerical trouble, or no quasilinear fixed point for the solved LMIs.
    """
    if not (math.isfinite(gamma_factor) and gamma_factor >= 1.0):
        raise ValueError(f"gamma_factor must be >= 1, got {gamma_factor}")
    raw, passes = solve_h1(sys, nu, sigma_w, basis, solver=solver, allow_scs=allow_scs)
    rho = nu / sigma_w
    gamma_min, optimum = math.sqrt(raw.g), raw
    if gamma_factor > 1.0:
        prob = compiled_problem(sys.n, sys.m, sys.q, sys.p)
        raw = prob.solve_gentlest(sys, rho, basis_from(optimum), gamma_factor ** 2 * optimum.g)
        passes.append(raw)
        if raw.status != SolverStatus.OPTIMAL:
            raise SynthesisError(nu, raw.status,
                                 f"the least-effort gain at {gamma_factor:g} x gamma_min was "
                                 f"not found (status {raw.status})")
    Pbar, L, Kt = unscale(raw, rho)
    try:
        qlc = quasilinear_gains_for_loop(sys.A, sys.B, sys.Bw, Kt, nu, sigma_w)
    except ValueError as exc:
        raise SynthesisError(nu, SolverStatus.OPTIMAL,
                             f"the LMIs are solved, but {exc}") from None
    if not qlc.exists:
        raise SynthesisError(nu, SolverStatus.OPTIMAL,
                             f"the LMIs are solved, but {qlc.message}")
    return H1Design(
        nu=nu, sigma_w=sigma_w, gamma_min=gamma_min, gamma_sq=gamma_min ** 2,
        K=qlc.K, N=qlc.N, Kt=Kt, P=qlc.P, sigma_u=qlc.sigma,
        qlc_residual=qlc.residual, Pbar=Pbar, L=L,
        status=raw.status, solver=raw.solver,
        solve_time_s=sum(p.solve_time for p in passes),
        final_solve_time_s=raw.solve_time,
        iterations=[p.iterations for p in passes],
        basis=basis_from(optimum),
        gamma_factor=float(gamma_factor),
    )
