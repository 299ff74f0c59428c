"""The symbolic half of ``scripts/generate_dynamics.py``: the mechanism's constant structure
(mirrored from ``robustwalk.kinematics`` and ``models.rigid_body``), the coordinates, the
Lagrangian's D and h derived with sympy, and the Christoffel-symbol cross-check of h. The
script writes the code; this module derives what it writes. Imported by the script only (it
puts this directory on the path)."""

from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402
import sympy as sp  # noqa: E402

from robustwalk import layout as L  # noqa: E402

# --- the mechanism's constant structure, mirrored from kinematics / rigid_body -----------------
# Absolute link angles (kinematics.ANGLE_MATRIX / ANGLE_OFFSET): index, name.
ANGLE_TORSO, ANGLE_THIGH, ANGLE_SHIN, ANGLE_CSP = 0, (1, 4), (2, 5), (3, 6)
N_ANGLES = 7


def P_sym(i: int) -> sp.Symbol:
    """The symbol of entry i of the parameter vector P (read as ``p{i} = P[i]``)."""
    return sp.Symbol(f"p{i}", real=True)


def leg_p(leg: int, i: int) -> sp.Symbol:
    return P_sym(L.leg_offset(leg) + i)


class Coordinates:
    """Symbolic generalized coordinates and the detailed coordinates (3.14) they map to."""

    def __init__(self, name: str, n: int):
        self.n = n
        self.q = [sp.Symbol(f"q{i}", real=True) for i in range(n)]
        self.dq = [sp.Symbol(f"dq{i}", real=True) for i in range(n)]
        self.detailed: list[sp.Expr] = []  # 13 expressions, linear in q
        self.hip = (0, 0)


def detailed_coordinates() -> Coordinates:
    c = Coordinates("detailed", L.N_DETAILED)
    c.detailed = list(c.q)
    c.hip = (L.HIP_X, L.HIP_Y)
    return c


def extended_coordinates() -> Coordinates:
    """q_d = T q_e of ``models.design.embedding`` with the gear ratios taken from P."""
    c = Coordinates("extended", 8)
    g_la, g_ls, g_bsp = P_sym(L.G_GAMMA_LA_MLA), P_sym(L.G_GAMMA_LS_MLS), P_sym(L.G_GAMMA_LS_BSP)
    q = c.q
    d = [sp.Integer(0)] * L.N_DETAILED
    st, sw = 0, L.LEG_BLOCK
    d[st + L.LA] = q[L.S_LA_ST]
    d[st + L.MLA] = g_la * q[L.S_LA_ST]
    d[st + L.LS] = q[L.S_MLS_ST] / g_ls + q[L.S_BSP_ST] / g_bsp
    d[st + L.MLS] = q[L.S_MLS_ST]
    d[st + L.BSP] = q[L.S_BSP_ST]
    d[sw + L.LA] = q[L.S_LA_SW]
    d[sw + L.MLA] = g_la * q[L.S_LA_SW]
    d[sw + L.LS] = q[L.S_MLS_SW] / g_ls
    d[sw + L.MLS] = q[L.S_MLS_SW]
    d[sw + L.BSP] = sp.Integer(0)  # swing spring held at rest
    d[L.TORSO] = q[L.S_T]
    d[L.HIP_X] = q[6]
    d[L.HIP_Y] = q[7]
    c.detailed = d
    c.hip = (6, 7)
    return c


def link_angles(qd: list[sp.Expr]) -> list[sp.Expr]:
    """kinematics.ANGLE_MATRIX qd + ANGLE_OFFSET, written out."""
    phi = [sp.Integer(0)] * N_ANGLES
    phi[ANGLE_TORSO] = qd[L.TORSO]
    for k in range(2):
        b = L.LEG_BLOCK * k
        phi[ANGLE_THIGH[k]] = qd[L.TORSO] + qd[b + L.LA] + qd[b + L.LS]
        phi[ANGLE_SHIN[k]] = qd[L.TORSO] + qd[b + L.LA] - qd[b + L.LS]
        phi[ANGLE_CSP[k]] = qd[L.TORSO] + 2 * qd[b + L.LS] + sp.pi
    return phi


def check_angle_matrix() -> None:
    """The written-out angles must be the package's ANGLE_MATRIX (single source of truth)."""
    from robustwalk.kinematics import ANGLE_MATRIX, ANGLE_OFFSET

    c = detailed_coordinates()
    phi = link_angles(c.detailed)
    for k in range(N_ANGLES):
        row = [float(sp.diff(phi[k], qi)) for qi in c.q]
        off = float(phi[k].subs({qi: 0 for qi in c.q}))
        assert np.array_equal(np.array(row), ANGLE_MATRIX[k]), k
        assert off == ANGLE_OFFSET[k], k


# Trig of the absolute angles: intermediate symbols s_k = sin(phi_k), c_k = cos(phi_k).
PHI = [sp.Symbol(f"phi{k}", real=True) for k in range(N_ANGLES)]
SIN = [sp.Symbol(f"s{k}", real=True) for k in range(N_ANGLES)]
COS = [sp.Symbol(f"c{k}", real=True) for k in range(N_ANGLES)]


def segment(k: int, rx, ry):
    """rx e(phi_k) + ry u(phi_k), e = (cos, sin), u = (-sin, cos), in the phi symbols."""
    s, c = sp.sin(PHI[k]), sp.cos(PHI[k])
    return sp.Matrix([rx * c - ry * s, rx * s + ry * c])


def bodies():
    """[(mass, I_com, angle index, COM relative to the hip as a function of PHI)] in the order
    of rigid_body.mass_matrix_and_bias_in: torso, then per leg thigh, shin, C_Spring, C_Shin."""
    out = [(P_sym(L.G_TORSO_M), P_sym(L.G_TORSO_I), ANGLE_TORSO,
            segment(ANGLE_TORSO, P_sym(L.G_TORSO_RX), P_sym(L.G_TORSO_RY)))]
    for leg in range(2):
        th, sh, csp = ANGLE_THIGH[leg], ANGLE_SHIN[leg], ANGLE_CSP[leg]
        knee = segment(th, 0, leg_p(leg, L.L_LEN_TH))
        for k, origin, off in ((th, None, L.L_TH), (sh, knee, L.L_SH), (csp, None, L.L_CSP),
                               (sh, None, L.L_CSH)):
            r = segment(k, leg_p(leg, off + 1), leg_p(leg, off + 2))
            if origin is not None:
                r = r + origin
            out.append((leg_p(leg, off), leg_p(leg, off + 3), k, r))
    return out


def rotors(qd_rate):
    """[(J, absolute rate)] of the six rotors/pulleys: dq_m + dq_T (DETAILED_ROTORS)."""
    out = []
    for leg in range(2):
        b = L.LEG_BLOCK * leg
        for idx, pidx in ((L.MLA, L.L_J_MLA), (L.MLS, L.L_J_MLS), (L.BSP, L.L_J_BSP)):
            out.append((leg_p(leg, pidx), qd_rate[b + idx] + qd_rate[L.TORSO]))
    return out


def to_trig_symbols(e: sp.Expr) -> sp.Expr:
    return e.xreplace({sp.sin(PHI[k]): SIN[k] for k in range(N_ANGLES)}
                      | {sp.cos(PHI[k]): COS[k] for k in range(N_ANGLES)})


def reduce_trig(e: sp.Expr) -> sp.Expr:
    """Expand a polynomial in the SIN/COS symbols and use s_k^2 = 1 - c_k^2."""
    e = sp.expand(to_trig_symbols(e))
    return sp.expand(e.xreplace({SIN[k] ** 2: 1 - COS[k] ** 2 for k in range(N_ANGLES)}))


# Rates of the absolute angles, omega = A dq: intermediate symbols w_k.
OMEGA = [sp.Symbol(f"w{k}", real=True) for k in range(N_ANGLES)]
N_Z = 2 + N_ANGLES  # z = (hip x, hip y, phi_0 .. phi_6)


class Derivation:
    """The Lagrangian in two stages. Stage 1, in the 9 "link" coordinates z = (hip, phi) in
    which every body's COM is hip + a sum of rotating vectors: D_z (9 x 9) and h_z (9), whose
    entries are short trigonometric polynomials. Stage 2, in the coordinates c: with the
    constant map z = B q + const (B: hip identity rows and the angle matrix A),
    D = B' D_z B + rotors + boom and h = B' h_z + boom weight (B constant: no extra velocity
    terms)."""

    def __init__(self, c: Coordinates):
        n = c.n
        self.c = c
        self.phi_q = link_angles(c.detailed)
        self.A = sp.Matrix(N_ANGLES, n, lambda k, j: sp.diff(self.phi_q[k], c.q[j]))
        self.omega_q = list(self.A * sp.Matrix(c.dq))
        ix, iy = c.hip
        B = sp.zeros(N_Z, n)
        B[0, ix] = 1
        B[1, iy] = 1
        B[2:, :] = self.A
        self.B = B
        g = P_sym(L.G_GRAVITY)
        Mz = sp.zeros(N_Z, N_Z)
        hz = sp.zeros(N_Z, 1)
        for m, I_com, k, r in bodies():
            J = sp.zeros(2, N_Z)
            J[0, 0] = 1
            J[1, 1] = 1
            J[:, 2:] = r.jacobian(PHI)
            jdqd = sp.zeros(2, 1)
            for a in range(N_ANGLES):
                for b in range(N_ANGLES):
                    d2 = sp.diff(r, PHI[a], PHI[b])
                    if d2 != sp.zeros(2, 1):
                        jdqd += d2 * OMEGA[a] * OMEGA[b]
            Mz += m * (J.T * J)
            Mz[2 + k, 2 + k] += I_com
            hz += m * (J.T * jdqd) + m * g * J[1, :].T
        self.Mz = Mz.applyfunc(reduce_trig)
        self.hz = hz.applyfunc(reduce_trig)
        hz_boom = sp.zeros(n, 1)
        hz_boom[iy] = P_sym(L.G_BOOM_WEIGHT) * g
        rates = [sp.expand(sum(sp.diff(qd, qj) * dqj for qj, dqj in zip(c.q, c.dq)))
                 for qd in c.detailed]
        Mrot = sp.zeros(n, n)
        for Jr, w in rotors(rates):
            rrow = sp.Matrix([[sp.diff(w, dqj) for dqj in c.dq]])
            Mrot += Jr * (rrow.T * rrow)
        Mrot[ix, ix] += P_sym(L.G_BOOM_MASS)
        Mrot[iy, iy] += P_sym(L.G_BOOM_MASS)
        self.Mrot = Mrot
        self.h_boom = hz_boom

    def stage2(self, Z, H):
        """D and h in c with placeholders Z (9 x 9 symmetric) for D_z and H (9) for h_z."""
        B = self.B
        M = B.T * Z * B + self.Mrot
        h = B.T * H + self.h_boom
        return M.applyfunc(sp.expand), h.applyfunc(sp.expand)

    def full(self):
        """D and h in c written out in the SIN/COS/w symbols (for checks)."""
        Z = sp.Matrix(N_Z, N_Z, lambda a, b: self.Mz[min(a, b), max(a, b)])
        return self.stage2(Z, self.hz)


# --- cross-check: h from the Christoffel symbols of D and the gradient of V --------------------
def christoffel_check(d: Derivation, n_points: int = 3, seed: int = 0) -> float:
    """Largest relative difference between h (body-Jacobian form) and C(q,dq)dq + G(q) from
    the Christoffel symbols of D and the gradient of V, at random points (random parameters
    too: the identity must hold for any P)."""
    c = d.c
    n = c.n
    M, h = d.full()
    trig = {SIN[k]: sp.sin(d.phi_q[k]) for k in range(N_ANGLES)}
    trig |= {COS[k]: sp.cos(d.phi_q[k]) for k in range(N_ANGLES)}
    trig |= {OMEGA[k]: d.omega_q[k] for k in range(N_ANGLES)}
    Mq = M.applyfunc(lambda e: e.xreplace(trig))
    g = P_sym(L.G_GRAVITY)
    iy = c.hip[1]
    V = g * P_sym(L.G_BOOM_WEIGHT) * c.q[iy]
    for m, _, _, r in bodies():
        ry = r[1].xreplace({PHI[k]: d.phi_q[k] for k in range(N_ANGLES)})
        V += m * g * (c.q[iy] + ry)
    dM = [Mq.diff(qk) for qk in c.q]
    hc = sp.zeros(n, 1)
    for i in range(n):
        e = sp.diff(V, c.q[i])
        for j in range(n):
            for k in range(n):
                gam = (dM[k][i, j] + dM[j][i, k] - dM[i][j, k]) / 2
                if gam != 0:
                    e += gam * c.dq[j] * c.dq[k]
        hc[i] = e
    hq = h.applyfunc(lambda e: e.xreplace(trig))
    syms = sorted(hq.free_symbols | hc.free_symbols, key=lambda s: s.name)
    f1 = sp.lambdify(syms, hq, "numpy")
    f2 = sp.lambdify(syms, hc, "numpy")
    rng = np.random.default_rng(seed)
    worst = 0.0
    for _ in range(n_points):
        vals = [rng.uniform(0.5, 2.0) if s.name.startswith("p") else rng.uniform(-2, 2)
                for s in syms]
        a = np.asarray(f1(*vals), float).ravel()
        b = np.asarray(f2(*vals), float).ravel()
        worst = max(worst, float(np.abs(a - b).max() / np.abs(b).max()))
    return worst
