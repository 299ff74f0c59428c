"""Theorem H.1: quasilinear H-infinity state feedback for saturated inputs, in cvxpy + Clarabel.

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
every basis. The default solver is not Clarabel but :class:`_StructuredSDP`, an
interior-point method for exactly these LMIs (~10x faster, see docs/outer_loop.md);
Clarabel is the fallback and the reference. A first pass (loose gap tolerance) in a rough basis gives Pbar; the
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

from .qlc import quasilinear_gains_for_loop
from .system import LinearMap

MARGIN = 1e-6            # strictness margin of every LMI, in scaled units
LOOSE = {"tol_gap_abs": 1e-4, "tol_gap_rel": 1e-4, "tol_feas": 1e-6}
IPM_TOL = 1e-8           # residuals and relative gap of an 'optimal' structured IPM solve
                         # (Clarabel's default optimality tolerances); it aims at 1e-9
STEP = 0.98
IPM_LOOSE = 1e-5         # the same for the first (rough-basis) pass


class SynthesisError(RuntimeError):
    """Theorem H.1 returned no usable solution. ``status`` is the last solver status (cvxpy's
    name, without the solver's own advice); :attr:`infeasible` tells a certified infeasible
    problem from numerical trouble. The message says which, in this package's words."""

    def __init__(self, nu: float, status: str, detail: str = ""):
        self.nu = nu
        self.status = str(status).split(":")[0]   # "solver_error: <cvxpy's advice>"
        self.infeasible = self.status.startswith("infeasible")
        at = f"nu = {math.degrees(nu):.6g} deg"
        if detail:
            msg = f"Theorem H.1 at {at}: {detail}"
        elif self.infeasible:
            accuracy = " (to the solver's reduced accuracy)" if "inaccurate" in self.status else ""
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
    status: str
    g: float
    Pbar: np.ndarray
    L: np.ndarray
    solve_time: float
    iterations: int
    solver: str
    basis: Basis = field(repr=False, default=None)


class _StructuredSDP:
    """Primal-dual interior-point method specialised to the LMIs of Theorem H.1.

    The problem is  min g  s.t.  S_k(x) = sum_t sym(U_t X_t V_t^T) + C_k >= 0  for the
    blocks k = (H.24), (H.25)_1..m, with X_t one of Pbar (n x n symmetric), L (m x n)
    or g, sym(Y) = Y + Y^T, and x = [triu(Pbar), vec L, g] (349 numbers at n = 24).
    A generic conic solver factors a KKT matrix holding the dense 1275 x 1275 scaling
    block of the 50 x 50 cone (~0.7 GFlop per iteration). Here each iteration forms
    the Schur complement M_ij = sum_k <F_ki, W_k^-1 F_kj W_k^-1> of the Nesterov-Todd
    direction directly from the structure: every (i, j) block of M is a sum of
    Kronecker products of small Gram matrices U_s^T G U_t, V_s^T G V_t (G = W^-1), so M
    costs O(terms^2 n^4) and its Cholesky factor (349 x 349) is the only dense solve.
    Mehrotra predictor-corrector, infeasible start S = Z = I, separate primal and dual
    step lengths. The answer is accepted by the caller only with small residuals and
    duality gap, and its LMIs are re-evaluated from x (see ``_ipm_solve``).
    """

    def __init__(self, n: int, m: int, q: int, p: int):
        self.n, self.m, self.q, self.p = n, m, q, p
        self.shapes = {"P": (n, n), "L": (m, n), "g": (1, 1)}
        self.offs = {"P": 0, "L": n * n, "g": n * n + m * n}
        self.nvec = n * n + m * n + 1
        iu, ju = np.triu_indices(n)
        nP = len(iu)
        self.nx = nP + m * n + 1
        Q = np.zeros((self.nvec, self.nx))              # x -> [vec P; vec L; g] (column-major)
        Q[iu + n * ju, np.arange(nP)] = 1.0
        Q[ju + n * iu, np.arange(nP)] = 1.0
        Q[np.arange(n * n, self.nvec), np.arange(nP, self.nx)] = 1.0
        # Q selects (each row one 1), so x -> Q x and v -> Q^T v are index operations:
        # Q x = x[q_index]; Q^T v sums the two mirror entries of each triu(P) coordinate
        self.q_index = Q.argmax(axis=1)
        self.iu, self.ju = iu, ju
        # the P-P blocks of the Schur matrix are reduced straight to triu(P) coordinates:
        # coordinate r is entry (iu, ju) of vec P and its mirror (ju, iu), the same entry
        # on the diagonal, which the weight 1/2 then counts once
        self.f1, self.f2 = iu + n * ju, ju + n * iu
        w = np.where(iu == ju, 0.5, 1.0)
        self.p_weight = w
        self.pp_weight = 2.0 * np.outer(w, w)
        self.c = np.zeros(self.nx)
        self.c[-1] = 1.0
        self.perm = {}
        for v, (r, c) in self.shapes.items():
            ii, jj = np.meshgrid(np.arange(r), np.arange(c), indexing="ij")
            self.perm[v] = (jj + c * ii).reshape(-1, order="F")     # vec(Y) -> vec(Y^T)
        self.blocks = None

    def set_data(self, As, Bs, Bws, Cs, Ds, Es, margin: float, corner: float) -> None:
        n, m, q, p = self.n, self.m, self.q, self.p
        N1 = 2 * n + q + p
        o2, o3, o4 = n, 2 * n, 2 * n + q
        I1 = np.eye(N1)
        E1, E2, E4 = I1[:, :o2], I1[:, o2:o3], I1[:, o4:]
        # (H.24): sym(E1 A P E2^T) is the (1,2) block A Pbar and its transpose, etc.
        t1 = [("P", 0.5 * E1, E1), ("P", 0.5 * E2, E2), ("P", E1 @ As, E2),
              ("L", E1 @ Bs, E2), ("P", E2, E4 @ Cs), ("L", E4 @ Ds, E2)]
        t1 += [("g", 0.5 * E4[:, k:k + 1], E4[:, k:k + 1]) for k in range(p)]
        C1 = -margin * I1
        C1[:o2, o3:o4] += Bws
        C1[o3:o4, :o2] += Bws.T
        C1[o3:o4, o3:o4] += np.eye(q)
        C1[o4:, o3:o4] += Es
        C1[o3:o4, o4:] += Es.T
        blocks = [(t1, C1)]
        I2 = np.eye(n + 1)
        for i in range(m):                                   # (H.25), one per row of L
            Ui = np.zeros((n + 1, m))
            Ui[0, i] = 1.0
            C2 = -margin * I2
            C2[0, 0] += corner
            blocks.append(([("L", Ui, I2[:, 1:]), ("P", 0.5 * I2[:, 1:], I2[:, 1:])], C2))
        self.blocks = blocks
        self.groups = []
        for terms, _C in blocks:
            Ucat = np.hstack([U for _v, U, _V in terms])
            Vcat = np.hstack([V for _v, _U, V in terms])
            ro = np.cumsum([0] + [U.shape[1] for _v, U, _V in terms])
            co = np.cumsum([0] + [V.shape[1] for _v, _U, V in terms])
            pairs: dict = {}
            for s_, (vs, _a, _b) in enumerate(terms):
                for t_, (vt, _c, _d) in enumerate(terms):
                    pairs.setdefault((vs, vt), []).append((s_, t_))
            self.groups.append((Ucat, Vcat, {key: self._gram_indices(key, st, ro, co)
                                              for key, st in pairs.items()}))

    def _gram_indices(self, key, st, ro, co):
        """Index arrays that gather, for the term pairs ``st`` of variables ``key``, the
        stacks of Gram blocks the Schur matrix needs (see :meth:`schur`) in one step each:
        U_s^T G U_t, V_s^T G V_t, U_s^T G V_t and (U_t^T G V_s)^T."""
        (rs, cs), (rt, ct) = self.shapes[key[0]], self.shapes[key[1]]
        a = np.array([s_ for s_, _t in st])[:, None, None]
        b = np.array([t_ for _s, t_ in st])[:, None, None]

        def rows(off, size):
            return off + np.arange(size)[None, :, None]

        def cols(off, size):
            return off + np.arange(size)[None, None, :]

        return ((rows(ro[a], rs), cols(ro[b], rt)), (rows(co[a], cs), cols(co[b], ct)),
                (rows(ro[a], rs), cols(co[b], ct)), (cols(ro[b], rt), rows(co[a], cs)))

    def unpack(self, x):
        v = x[self.q_index]
        return {k: v[self.offs[k]:self.offs[k] + r * c].reshape((r, c), order="F")
                for k, (r, c) in self.shapes.items()}

    def op(self, x):
        """The linear part A(x) of every block."""
        X = self.unpack(x)
        out = []
        for terms, C in self.blocks:
            Y = np.zeros_like(C)
            for var, U, V in terms:
                Y += U @ X[var] @ V.T
            out.append(Y + Y.T)
        return out

    def adj(self, Zs):
        """A^*(Z): <A(x), Z> = x^T A^*(Z)."""
        v = np.zeros(self.nvec)
        for (terms, _C), Z in zip(self.blocks, Zs):
            for var, U, V in terms:
                o = self.offs[var]
                r, c = self.shapes[var]
                v[o:o + r * c] += 2.0 * (U.T @ Z @ V).reshape(-1, order="F")
        return self.reduce(v)

    def reduce(self, v):
        """Q^T v along the first axis: vec P's two mirror entries summed per triu(P)
        coordinate (the one diagonal entry counted once), vec L and g as they are."""
        n2 = self.n * self.n
        top = v[self.f1] + v[self.f2]
        top *= self.p_weight.reshape((-1,) + (1,) * (v.ndim - 1))
        return np.concatenate([top, v[n2:]])

    def schur(self, Gs):
        """M = sum_k A_k^*(G_k A_k(.) G_k) in x coordinates.

        Every block of M for a pair of variables is a sum of Kronecker products of small Gram
        matrices (below) over the term pairs of every LMI: all of them are stacked and
        contracted at once. The P-P block (n^2 x n^2 in vec P) dominates: its two products
        are summed in one contraction and reduced to triu(P) straight away (rows and
        columns f1, f2); as every column of the reduced block is a symmetric direction, the
        transposition Perm of the second product leaves it unchanged and is not applied.
        The other blocks are assembled in vec coordinates and reduced by Q."""
        # the Gram blocks of every LMI block, stacked per pair of variables: the sum over
        # blocks is a sum over more term pairs of the same Kronecker form
        stacks: dict = {}
        for (Ucat, Vcat, pairs), G in zip(self.groups, Gs):
            GU, GV = G @ Ucat, G @ Vcat
            UGU, VGV, UGV = Ucat.T @ GU, Vcat.T @ GV, Ucat.T @ GV
            for key, (iA1, iB1, iA2, iB2) in pairs.items():
                stacks.setdefault(key, []).append((UGU[iA1], VGV[iB1], UGV[iA2], UGV[iB2]))
        Mv = np.zeros((self.nvec, self.nvec))
        n2 = self.n * self.n
        Mpp = None
        for (vs, vt), parts in stacks.items():
            rs, cs = self.shapes[vs]
            rt, ct = self.shapes[vt]
            # <sym(U_s X V_s^T), G sym(U_t Y V_t^T) G> = 2 vec(X)^T [(V_s^T G V_t) kron
            # (U_s^T G U_t) + ((V_s^T G U_t) kron (U_s^T G V_t)) Perm] vec(Y), summed over
            # the term pairs (s, t) of these variables (stacked along the first axis)
            A1, B1, A2, B2 = (np.concatenate(z) for z in zip(*parts))
            if vs == vt == "P":
                both = np.tensordot(np.concatenate([B1, B2]), np.concatenate([A1, A2]),
                                    axes=(0, 0)).transpose(0, 2, 1, 3).reshape(n2, n2)
                rows = both[self.f1] + both[self.f2]
                Mpp = rows[:, self.f1] + rows[:, self.f2]
                continue
            k1 = np.tensordot(B1, A1, axes=(0, 0)).transpose(0, 2, 1, 3).reshape(cs * rs, ct * rt)
            k2 = np.tensordot(B2, A2, axes=(0, 0)).transpose(0, 2, 1, 3).reshape(cs * rs, rt * ct)
            os_, ot = self.offs[vs], self.offs[vt]
            Mv[os_:os_ + rs * cs, ot:ot + rt * ct] += 2.0 * (k1 + k2[:, self.perm[vt]])
        M = self.reduce(self.reduce(Mv).T).T
        nP = len(self.f1)
        M[:nP, :nP] += self.pp_weight * Mpp
        return M


class _OneBlasThread:
    """Context manager: OpenBLAS (numpy's and scipy's copies) on one thread.

    The structured IPM makes thousands of small LAPACK/BLAS calls; with two OpenBLAS
    thread pools spinning on a busy 2-core machine they cost 10-100x their single-thread
    time (a 349 x 349 Cholesky: 0.6 ms alone, ~40 ms inside the solve loop). Uses
    threadpoolctl when installed, else the libraries' own set_num_threads entry points
    found in the process's loaded objects; a no-op where neither is available."""

    _libs = None
    _NAMES = ("scipy_openblas_set_num_threads64_", "scipy_openblas_set_num_threads",
              "openblas_set_num_threads64_", "openblas_set_num_threads")

    @classmethod
    def _find(cls):
        if cls._libs is None:
            cls._libs = []
            try:
                import ctypes
                with open("/proc/self/maps") as fh:
                    paths = {ln.split()[-1] for ln in fh if "openblas" in ln.lower() and ".so" in ln}
                for path in sorted(paths):
                    lib = ctypes.CDLL(path)
                    for name in cls._NAMES:
                        if hasattr(lib, name):
                            get = getattr(lib, name.replace("set_", "get_"), None)
                            cls._libs.append((getattr(lib, name), get))
                            break
            except (OSError, AttributeError, IndexError):
                pass
        return cls._libs

    def __enter__(self):
        self._saved = []
        try:
            from threadpoolctl import threadpool_limits
            self._tp = threadpool_limits(1, user_api="blas")
            return self
        except ImportError:
            self._tp = None
        for set_, get in self._find():
            self._saved.append((set_, get() if get is not None else None))
            set_(1)
        return self

    def __exit__(self, *exc):
        if self._tp is not None:
            self._tp.restore_original_limits()
        for set_, n in self._saved:
            if n is not None:
                set_(n)
        return False


def _nt_scaling(S, Z):
    """R with R^-1 S R^-T = R^T Z R = diag(lam) (Nesterov-Todd); returns (R^-1, lam).

    scipy's LAPACK drivers throughout: numpy's gesdd/syevd spin up BLAS threads that
    cost ~100x on a busy 2-core machine for these 50 x 50 matrices."""
    L1 = sla.cholesky(S, lower=True)
    L2 = sla.cholesky(Z, lower=True)
    _U, lam, Vt = sla.svd(L2.T @ L1, lapack_driver="gesvd")
    Ri = (np.sqrt(lam)[:, None] * Vt) @ sla.solve_triangular(L1, np.eye(len(lam)), lower=True)
    return Ri, lam


def _max_step(lam, D) -> float:
    """Largest alpha with diag(lam) + alpha D >= 0."""
    s = 1.0 / np.sqrt(lam)
    w = sla.eigvalsh(s[:, None] * D * s[None, :], driver="evr", subset_by_index=[0, 0])[0]
    return math.inf if w >= 0 else -1.0 / w


def _all_pd(Ms) -> bool:
    try:
        for M in Ms:
            sla.cholesky(M, lower=True)
        return True
    except np.linalg.LinAlgError:
        return False


def _ipm_solve(sdp: _StructuredSDP, tol: float, max_iter: int = 80, log: list | None = None):
    """(status, x, iterations). status 'optimal' iff primal and dual residuals and the
    relative duality gap are <= tol and the LMIs evaluated at x hold (>= margin I up to
    tol); anything else is 'stalled' / 'max_iter' / 'numerical' (the caller falls back)."""
    Cs = [C for _t, C in sdp.blocks]
    Ntot = sum(C.shape[0] for C in Cs)
    c = sdp.c
    x = np.zeros(sdp.nx)
    S = [np.eye(C.shape[0]) for C in Cs]
    Z = [np.eye(C.shape[0]) for C in Cs]
    normC = 1.0 + math.sqrt(sum(float(np.sum(C * C)) for C in Cs))
    slow = 0
    best = (math.inf, None, 0)          # (max residual, x, iteration) of the best iterate
    stale = 0

    def finish(reason: str, it: int):
        """The best iterate if it meets tol and its LMIs hold at x, else the reason."""
        m_, xb, itb = best
        if xb is not None and m_ <= tol:
            lmin = min(sla.eigvalsh(a + C, driver="evr", subset_by_index=[0, 0])[0]
                       for a, C in zip(sdp.op(xb), Cs))
            if lmin >= -tol:
                return "optimal", xb, it
            reason = "numerical (LMI at x)"
        return reason, x, it

    for it in range(max_iter + 1):
        AX = sdp.op(x)
        E = [a + C - s_ for a, C, s_ in zip(AX, Cs, S)]          # dS = A(dx) + E
        rd = c - sdp.adj(Z)
        gap = sum(float(np.sum(s_ * z)) for s_, z in zip(S, Z))
        mu = gap / Ntot
        pobj = float(c @ x)
        dobj = -sum(float(np.sum(z * C)) for z, C in zip(Z, Cs))
        pres = math.sqrt(sum(float(np.sum(e * e)) for e in E)) / normC
        dres = float(np.linalg.norm(rd)) / (1.0 + float(np.linalg.norm(c)))
        relgap = max(abs(pobj - dobj), gap) / (1.0 + abs(pobj) + abs(dobj))
        if log is not None:
            log.append((it, pobj, pres, dres, relgap))
        merit = max(pres, dres, relgap)
        if merit < best[0]:
            best, stale = (merit, x, it), 0
        else:
            stale += 1
        # Stop at tol/10, or once the residuals stop falling (round-off floor).
        if merit <= 0.1 * tol or (best[0] <= tol and stale >= 2):
            return finish("optimal", it)
        if it == max_iter or slow >= 3 or stale >= 5:
            return finish("max_iter" if it == max_iter else "stalled", it)
        try:
            sc = [_nt_scaling(s_, z) for s_, z in zip(S, Z)]
            Gs = [Ri.T @ Ri for Ri, _l in sc]
            M = sdp.schur(Gs)
        except np.linalg.LinAlgError:
            return finish("numerical (scaling)", it)
        # M is positive definite in exact arithmetic but loses that in round-off near
        # the optimum: then a tiny diagonal shift, undone by iterative refinement.
        reg, dM = 0.0, float(np.diag(M).max())
        while True:
            try:
                cf = sla.cho_factor(M + reg * np.eye(len(M)) if reg else M, lower=True)
                break
            except np.linalg.LinAlgError:
                reg = max(100.0 * reg, 1e-14 * dM)
                if reg > 1e-6 * dM:
                    return "numerical (Schur matrix)", x, it

        def msolve(rhs):
            dx = sla.cho_solve(cf, rhs)
            if reg:
                for _ in range(3):
                    dx += sla.cho_solve(cf, rhs - M @ dx)
            return dx

        def direction(Ys):
            W = [Ri.T @ Y @ Ri - G @ e @ G for (Ri, _l), Y, G, e in zip(sc, Ys, Gs, E)]
            dx = msolve(sdp.adj(W) - rd)
            # Refine against the operators themselves (not the rounded M): the dual
            # equation A^*(dZ) = rd, dZ = W - G A(dx) G, is what stalls otherwise.
            for _ in range(2):
                res = sdp.adj([w - G @ a @ G for w, G, a in zip(W, Gs, sdp.op(dx))]) - rd
                dx += msolve(res)
            AdX = sdp.op(dx)
            dS = [a + e for a, e in zip(AdX, E)]
            dSt = [Ri @ d @ Ri.T for (Ri, _l), d in zip(sc, dS)]
            dZt = [Y - d for Y, d in zip(Ys, dSt)]
            # dZ from the same expression the refinement used, so A^*(dZ) = rd holds to
            # round-off (R^-T dZt R^-1 loses digits when R is ill-conditioned).
            dZ = [(lambda D: 0.5 * (D + D.T))(w - G @ a @ G) for w, G, a in zip(W, Gs, AdX)]
            return dx, dS, dZ, dSt, dZt

        def steps(dSt, dZt):
            ap = min([1.0] + [_max_step(l, d) for (_R, l), d in zip(sc, dSt)])
            ad = min([1.0] + [_max_step(l, d) for (_R, l), d in zip(sc, dZt)])
            return ap, ad

        # predictor (affine scaling), then Mehrotra's corrector with sigma = (mu_aff/mu)^3
        dx, dS, dZ, dSt, dZt = direction([-np.diag(l) for _Ri, l in sc])
        ap, ad = steps(dSt, dZt)
        gap_aff = sum(float(np.sum((s_ + ap * ds) * (z + ad * dz)))
                      for s_, ds, z, dz in zip(S, dS, Z, dZ))
        sigma = min(1.0, (gap_aff / gap) ** 3)
        Ys = []
        for (_Ri, l), a, b in zip(sc, dSt, dZt):
            H = sigma * mu * np.eye(len(l)) - np.diag(l * l) - 0.5 * (a @ b + b @ a)
            Ys.append(2.0 * H / (l[:, None] + l[None, :]))
        dx, dS, dZ, dSt, dZt = direction(Ys)
        ap, ad = steps(dSt, dZt)
        ap, ad = min(1.0, STEP * ap), min(1.0, STEP * ad)
        for _ in range(20):                       # guard against round-off at the boundary
            Sn = [s_ + ap * d for s_, d in zip(S, dS)]
            if _all_pd(Sn):
                break
            ap *= 0.8
        for _ in range(20):
            Zn = [z + ad * d for z, d in zip(Z, dZ)]
            if _all_pd(Zn):
                break
            ad *= 0.8
        slow = slow + 1 if max(ap, ad) < 1e-2 else 0
        if log is not None:
            log.append(("step", ap, ad, sigma, mu))
        x = x + ap * dx
        S, Z = Sn, Zn
    return finish("max_iter", max_iter)


class TheoremH1:
    """Theorem H.1 for systems of shape (n, m, q, p): the structured interior-point
    solver (default) and the cvxpy + Clarabel problem (built on first use, compiled
    once; the fallback and the reference)."""

    def __init__(self, n: int, m: int, q: int, p: int, margin: float = MARGIN):
        self.shape = (n, m, q, p)
        self.margin = margin
        self.sdp = _StructuredSDP(n, m, q, p)
        self._cvx = None

    def _build_cvxpy(self) -> None:
        n, m, q, p = self.shape
        margin = self.margin
        self.As = cp.Parameter((n, n), name="As")
        self.Bs = cp.Parameter((n, m), name="Bs")
        self.Bws = cp.Parameter((n, q), name="Bws")
        self.Cs = cp.Parameter((p, n), name="Cs")
        self.Ds = cp.Parameter((p, m), name="Ds")
        self.Es = cp.Parameter((p, q), name="Es")
        self.Pbar = cp.Variable((n, n), symmetric=True, name="Pbar_s")
        self.L = cp.Variable((m, n), name="L_s")
        self.g = cp.Variable((1, 1), name="g_s")
        Pb, L = self.Pbar, self.L
        # Every block as an explicit 2-D piece; the lower triangle is the transpose
        # of the upper one, so the matrix is symmetric by construction.
        X12 = self.As @ Pb + self.Bs @ L                    # A Pbar + B L
        X24 = Pb @ self.Cs.T + L.T @ self.Ds.T               # (C Pbar + D L)^T
        Z = np.zeros
        H24 = cp.bmat([
            [Pb, X12, self.Bws, Z((n, p))],
            [X12.T, Pb, Z((n, q)), X24],
            [self.Bws.T, Z((q, n)), np.eye(q), self.Es.T],
            [Z((p, n)), X24.T, self.Es, self.g if p == 1 else cp.kron(np.eye(p), self.g)],
        ])
        cons = [H24 >> margin * np.eye(2 * n + q + p)]
        corner = np.full((1, 1), 2.0 / math.pi)              # 2 nu^2/(pi sigma_w^2), scaled
        for i in range(m):
            Li = L[i:i + 1, :]
            cons.append(cp.bmat([[corner, Li], [Li.T, Pb]]) >> margin * np.eye(n + 1))
        self._cvx = cp.Problem(cp.Minimize(self.g[0, 0]), cons)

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
        self.problem            # builds the cvxpy problem if needed
        (self.As.value, self.Bs.value, self.Bws.value, self.Cs.value, self.Ds.value,
         self.Es.value) = self.scaled_data(sys, rho, basis)

    def solve(self, sys: LinearMap, rho: float, basis: Basis, solver: str = "IPM",
              **opts) -> RawSolution:
        if solver == "IPM":
            return self._solve_ipm(sys, rho, basis, **opts)
        self.set_data(sys, rho, basis)
        kw = {"direct_solve_method": "faer"} if solver == "CLARABEL" else {}
        kw.update(opts)
        t0 = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")      # the status is checked below, not warned about
            try:
                self.problem.solve(solver=solver, **kw)
            except cp.error.SolverError as exc:
                return RawSolution(f"solver_error: {exc}", math.nan, None, None,
                                   time.perf_counter() - t0, 0, solver, basis)
        elapsed = time.perf_counter() - t0
        status = self.problem.status
        stats = self.problem.solver_stats
        if status not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE):
            return RawSolution(status, math.nan, None, None, elapsed,
                               stats.num_iters or 0, solver, basis)
        T, r = basis.T, basis.r
        Pb_s = 0.5 * (self.Pbar.value + self.Pbar.value.T)
        return RawSolution(status, float(self.g.value[0, 0]) * r * r, Pb_s, self.L.value.copy(),
                           elapsed, stats.num_iters or 0, solver, basis)

    def _solve_ipm(self, sys: LinearMap, rho: float, basis: Basis, tol: float = IPM_TOL,
                   **_ignored) -> RawSolution:
        t0 = time.perf_counter()
        self.sdp.set_data(*self.scaled_data(sys, rho, basis), self.margin, 2.0 / math.pi)
        with _OneBlasThread():
            status, x, iters = _ipm_solve(self.sdp, tol)
        elapsed = time.perf_counter() - t0
        if x is None or not np.all(np.isfinite(x)):
            return RawSolution(status, math.nan, None, None, elapsed, iters, "IPM", basis)
        X = self.sdp.unpack(x)
        r = basis.r
        if status != "optimal":
            # A failed solve still hands back its last iterate when that satisfies the
            # LMIs (to 1e-6): not an answer, but a better basis for a retry.
            lmin = min(sla.eigvalsh(a + C, driver="evr", subset_by_index=[0, 0])[0]
                       for a, (_t, C) in zip(self.sdp.op(x), self.sdp.blocks))
            if not lmin >= -1e-6:
                return RawSolution(status, math.nan, None, None, elapsed, iters, "IPM", basis)
        return RawSolution(cp.OPTIMAL if status == "optimal" else status,
                           float(X["g"][0, 0]) * r * r, X["P"].copy(), X["L"].copy(),
                           elapsed, iters, "IPM", basis)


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


def solve_h1(sys: LinearMap, nu: float, sigma_w: float, basis: Basis | None = None,
             allow_scs: bool = True) -> tuple[RawSolution, list[RawSolution]]:
    """Minimise gamma^2 of Theorem H.1 at saturation level nu (rad, units of u).

    Without a basis: a loose first pass in :func:`rough_basis`, then the final pass in
    the basis of its solution. With a basis (a sweep's warm start): one pass. Each pass
    is the structured IPM first; if it stalls on a feasible point it is re-scaled there
    and retried, and if it still cannot certify the optimum, the cvxpy + Clarabel path
    takes over (with its own re-scaled retries, then SCS). Clarabel also supplies the
    infeasibility certificate. Raises SynthesisError unless the final status is 'optimal'.
    """
    if not (math.isfinite(nu) and nu > 0):
        raise ValueError(f"nu must be positive, got {nu}")
    prob = compiled_problem(sys.n, sys.m, sys.q, sys.p)
    rho = nu / sigma_w
    passes: list[RawSolution] = []
    if basis is None:
        first = prob.solve(sys, rho, rough_basis(sys), tol=IPM_LOOSE)
        passes.append(first)
        if first.Pbar is None:           # the structured IPM gave up: Clarabel's rough pass
            first = prob.solve(sys, rho, rough_basis(sys), solver="CLARABEL", **LOOSE)
            passes.append(first)
        if first.Pbar is None and not str(first.status).startswith("infeasible"):
            # Clarabel fails numerically in the rough basis of a strongly unstable map (x100 of
            # the example's A) but finds the certificate in the file's own coordinates
            first = prob.solve(sys, rho, Basis(np.eye(sys.n), 1.0), solver="CLARABEL")
            passes.append(first)
        if first.Pbar is None:
            raise SynthesisError(nu, first.status)
        basis = basis_from(first)
    for _attempt in range(3):
        raw = prob.solve(sys, rho, basis)
        passes.append(raw)
        if raw.status == cp.OPTIMAL:
            return raw, passes
        if raw.Pbar is None:
            break
        basis = basis_from(raw)          # stalled on a feasible point: re-scale there, retry
    for _attempt in range(3):
        raw = prob.solve(sys, rho, basis, solver="CLARABEL")
        passes.append(raw)
        if raw.status == cp.OPTIMAL:
            return raw, passes
        if raw.Pbar is None:
            break
        basis = basis_from(raw)          # inaccurate: re-scale on what it found, retry
    if allow_scs and not str(raw.status).startswith(("infeasible", "unbounded")):
        scs = prob.solve(sys, rho, basis, solver="SCS", eps_abs=1e-9, eps_rel=1e-9,
                         max_iters=200_000)
        passes.append(scs)
        if scs.status == cp.OPTIMAL:
            return scs, passes
    raise SynthesisError(nu, raw.status)


def design(sys: LinearMap, nu: float, sigma_w: float, basis: Basis | None = None,
           allow_scs: bool = True) -> dict:
    """Theorem H.1 design at nu (rad): gamma_min, K, N and the LMI certificate.

    Returns plain arrays/floats; :mod:`lmi.__main__` turns them into the design JSON.
    """
    raw, passes = solve_h1(sys, nu, sigma_w, basis, allow_scs)
    rho = nu / sigma_w
    Pbar, L, Kt = unscale(raw, rho)
    try:
        qlc = quasilinear_gains_for_loop(sys.A, sys.B, sys.Bw, Kt, nu, sigma_w)
    except ValueError as exc:
        raise SynthesisError(nu, "optimal", f"the LMIs are solved, but {exc}") from None
    if not qlc.exists:
        raise SynthesisError(nu, "optimal", f"the LMIs are solved, but {qlc.message}")
    return {
        "nu": nu, "sigma_w": sigma_w, "gamma_min": math.sqrt(raw.g), "gamma_sq": raw.g,
        "K": qlc.K, "N": qlc.N, "Kt": Kt, "P": qlc.P, "sigma_u": qlc.sigma,
        "qlc_residual": qlc.residual, "Pbar": Pbar, "L": L,
        "status": raw.status, "solver": raw.solver,
        "solve_time_s": sum(p.solve_time for p in passes),
        "final_solve_time_s": raw.solve_time,
        "iterations": [p.iterations for p in passes],
        "basis": basis_from(raw),
    }
