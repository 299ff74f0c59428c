"""The structured interior-point method for the LMIs of Theorem H.1 (the default solver).

A primal-dual method for exactly the blocks (H.24), (H.25)_1..m of :mod:`lmi.synthesis`, in
their scaled form; ~10x faster than a generic conic solver on a 24-state map
(docs/outer_loop.md, "The structured IPM"). It returns a status of
:class:`lmi.status.SolverStatus` and its iterate; the caller (:meth:`TheoremH1.solve`) decides
what to accept and falls back to cvxpy + Clarabel.
"""
from __future__ import annotations

import math

import numpy as np
import scipy.linalg as sla

from .status import SolverStatus

STEP = 0.98              # fraction of the step to the cone's boundary


class StructuredSDP:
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
    duality gap, and its LMIs are re-evaluated from x (see ``ipm_solve``).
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


class OneBlasThread:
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
                    paths = {ln.split()[-1] for ln in fh if "openblas" in ln.lower()
                             and ".so" in ln}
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


def ipm_solve(sdp: StructuredSDP, tol: float, max_iter: int = 80, log: list | None = None):
    """(status, x, iterations). status 'optimal' iff primal and dual residuals and the
    relative duality gap are <= tol and the LMIs evaluated at x hold (>= margin I up to
    tol); anything else is STALLED, MAX_ITER or NUMERICAL (the caller falls back)."""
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

    def finish(reason: SolverStatus, it: int):
        """The best iterate if it meets tol and its LMIs hold at x, else the reason."""
        m_, xb, itb = best
        if xb is not None and m_ <= tol:
            lmin = min(sla.eigvalsh(a + C, driver="evr", subset_by_index=[0, 0])[0]
                       for a, C in zip(sdp.op(xb), Cs))
            if lmin >= -tol:
                return SolverStatus.OPTIMAL, xb, it
            reason = SolverStatus.NUMERICAL     # the LMIs fail at the best iterate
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
            return finish(SolverStatus.OPTIMAL, it)
        if it == max_iter or slow >= 3 or stale >= 5:
            return finish(SolverStatus.MAX_ITER if it == max_iter else SolverStatus.STALLED, it)
        try:
            sc = [_nt_scaling(s_, z) for s_, z in zip(S, Z)]
            Gs = [Ri.T @ Ri for Ri, _l in sc]
            M = sdp.schur(Gs)
        except np.linalg.LinAlgError:
            return finish(SolverStatus.NUMERICAL, it)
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
    return finish(SolverStatus.MAX_ITER, max_iter)
