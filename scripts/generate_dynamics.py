"""Generate ``robustwalk/models/_generated.py``: closed forms of D(q) and C(q,dq)dq + G(q).

The generic assembly ``robustwalk.models.rigid_body.mass_matrix_and_bias_in`` builds the mass
matrix body by body from Jacobians, with loops, branches and scratch arrays on every call. The
mechanism is fixed, so the same quantities can be derived once with sympy, simplified by common
subexpression elimination and written out as straight-line numba code. Two functions are
generated:

* ``detailed_mass_matrix_and_bias(q, dq, P)``: the 13 detailed coordinates (3.14);
* ``extended_mass_matrix_and_bias(qe, dqe, P)``: the 8 extended design coordinates
  ``(q_LA_st, q_mLS_st, q_Bsp_st, q_LA_sw, q_mLS_sw, q_T, p_hip_h, p_hip_v)`` of
  ``models.design`` (rigid cables ``q_mLA = gamma_LA q_LA``,
  ``q_LS = q_mLS/gamma_LS + q_Bsp/gamma_Bsp``, swing spring at rest ``q_Bsp_sw = 0``), i.e.
  the generic assembly with the DesignChart's ``A = ANGLE_MATRIX T``, ``R = DETAILED_ROTORS T``.

Every physical parameter (masses, centres of mass, inertias, lengths, rotor inertias, gear
ratios, gravity, boom terms) is read from the parameter vector ``P`` at run time, so the
generated code serves any parameter set and either leg ordering of ``layout.pack``.

Derivation (the same Lagrangian as ``models.rigid_body``): each body's centre of mass is a sum
of rotating vectors ``r_x e(phi) + r_y u(phi)`` whose angles phi are linear in q (the angle
matrix of ``robustwalk.kinematics``), so with phi as intermediate symbols

    J = (dp/dphi) A,   J-dot q-dot = sum_kl d2p/(dphi_k dphi_l) omega_k omega_l,  omega = A dq,
    D = sum_bodies m J'J + I_com a'a + sum_rotors J_r r r' + boom,
    h = sum_bodies m J'(J-dot q-dot) + m g J_y' + boom weight.

``--check`` also derives h from the Christoffel symbols of D and the gradient of V and compares
the two at random points.

Run from the repository root (needs sympy, ``pip install -e .[codegen]``)::

    python scripts/generate_dynamics.py                 # rewrites robustwalk/models/_generated.py
    python scripts/generate_dynamics.py OUT.py          # writes elsewhere (tests use this)
    python scripts/generate_dynamics.py --check         # also runs the Christoffel cross-check

The output is deterministic: symbols are named by index, expressions are emitted in a fixed
order, and the script re-executes itself with ``PYTHONHASHSEED=0`` so that no set or dict
ordering inside sympy can depend on the interpreter's hash seed.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_OUTPUT = ROOT / "robustwalk" / "models" / "_generated.py"

if os.environ.get("PYTHONHASHSEED") != "0":  # pragma: no cover - re-exec for determinism
    os.environ["PYTHONHASHSEED"] = "0"
    os.execv(sys.executable, [sys.executable, os.path.abspath(__file__), *sys.argv[1:]])

sys.path.insert(0, str(ROOT))

import sympy as sp  # noqa: E402
from sympy.printing.pycode import PythonCodePrinter  # noqa: E402

from robustwalk import layout as L  # noqa: E402

from dynamics_derivation import (ANGLE_CSP, ANGLE_SHIN, ANGLE_THIGH,  # noqa: E402
                                 ANGLE_TORSO, COS, N_ANGLES, N_Z, OMEGA, PHI, SIN, Coordinates,
                                 Derivation, check_angle_matrix, christoffel_check,
                                 detailed_coordinates, extended_coordinates, leg_p, segment,
                                 to_trig_symbols)

# --- code generation ----------------------------------------------------------------------------
class ScalarPrinter(PythonCodePrinter):
    """Plain scalar Python for numba: integer powers as products, float literals, math.*."""

    def _print_Pow(self, expr, rational=False):
        b, e = expr.as_base_exp()
        if e.is_Integer:
            k = int(e)
            base = self.parenthesize(b, 100)
            if k == 1:
                return base
            if k > 0:
                return "*".join([base] * k)
            return "(1.0/(" + "*".join([base] * (-k)) + "))"
        return super()._print_Pow(expr, rational=rational)

    def _print_Rational(self, expr):
        return repr(float(expr))

    def _print_Integer(self, expr):
        return f"{int(expr)}.0"

    def _print_Float(self, expr):
        return repr(float(expr))


PRINTER = ScalarPrinter({"standard": "python3", "fully_qualified_modules": True})


def emit(expr: sp.Expr) -> str:
    return PRINTER.doprint(expr)


def _free(exprs) -> set:
    out = set()
    for e in exprs:
        out |= e.free_symbols
    return out


def _p_index(s: sp.Symbol) -> int | None:
    name = s.name
    return int(name[1:]) if name[0] == "p" and name[1:].isdigit() else None


def trig_lines(d: Derivation, angles: list[int]) -> list[str]:
    """Sines and cosines of the seven link angles from five sin/cos pairs (one call costs
    about as much as the whole stage 2): the torso angle T, and per leg a = T + q_LA and
    b = q_LS, with thigh = a + b, shin = a - b, C_Spring = T + 2 b + pi."""
    assert angles == list(range(N_ANGLES))
    phi = d.phi_q
    out = [f"    aT = {emit(phi[ANGLE_TORSO])}", "    sT = math.sin(aT)", "    cT = math.cos(aT)"]
    for k in range(2):
        th, sh, csp = ANGLE_THIGH[k], ANGLE_SHIN[k], ANGLE_CSP[k]
        a = sp.expand((phi[th] + phi[sh]) / 2)
        b = sp.expand((phi[th] - phi[sh]) / 2)
        # the structure the formulas below rely on
        assert sp.expand(phi[csp] - phi[ANGLE_TORSO] - 2 * b - sp.pi) == 0
        out += [f"    a{k} = {emit(a)}", f"    b{k} = {emit(b)}",
                f"    sa{k} = math.sin(a{k})", f"    ca{k} = math.cos(a{k})",
                f"    sb{k} = math.sin(b{k})", f"    cb{k} = math.cos(b{k})",
                f"    s{th} = sa{k}*cb{k} + ca{k}*sb{k}", f"    c{th} = ca{k}*cb{k} - sa{k}*sb{k}",
                f"    s{sh} = sa{k}*cb{k} - ca{k}*sb{k}", f"    c{sh} = ca{k}*cb{k} + sa{k}*sb{k}",
                f"    s2b{k} = 2.0*sb{k}*cb{k}", f"    c2b{k} = cb{k}*cb{k} - sb{k}*sb{k}",
                f"    s{csp} = -(sT*c2b{k} + cT*s2b{k})", f"    c{csp} = sT*s2b{k} - cT*c2b{k}"]
    out += [f"    s{ANGLE_TORSO} = sT", f"    c{ANGLE_TORSO} = cT"]
    return out


def generate_function(name: str, doc: str, c: Coordinates, qname: str, dqname: str):
    """Source of one numba function and the Derivation it came from."""
    d = Derivation(c)
    n = c.n
    # stage 1: D_z, h_z
    z_pairs = [(a, b) for a in range(N_Z) for b in range(a, N_Z) if d.Mz[a, b] != 0]
    h_idx = [a for a in range(N_Z) if d.hz[a] != 0]
    Zsym = {(a, b): sp.Symbol(f"Dz{a}_{b}", real=True) for a, b in z_pairs}
    Hsym = {a: sp.Symbol(f"hz{a}", real=True) for a in h_idx}
    out1 = [d.Mz[a, b] for a, b in z_pairs] + [d.hz[a] for a in h_idx]
    subs1, red1 = sp.cse(out1, symbols=sp.numbered_symbols("t"), order="canonical")
    # stage 2: D, h in c from the placeholders
    Z = sp.Matrix(N_Z, N_Z, lambda a, b: Zsym.get((min(a, b), max(a, b)), sp.Integer(0)))
    H = sp.Matrix(N_Z, 1, lambda a, _: Hsym.get(a, sp.Integer(0)))
    M, h = d.stage2(Z, H)
    out2 = [M[i, j] for i in range(n) for j in range(i, n)] + [h[i] for i in range(n)]
    subs2, red2 = sp.cse(out2, symbols=sp.numbered_symbols("u"), order="canonical")

    body_exprs = [e for _, e in subs1] + red1 + [e for _, e in subs2] + red2
    used = _free(body_exprs)
    angles = [k for k in range(N_ANGLES) if SIN[k] in used or COS[k] in used]
    rates = [k for k in range(N_ANGLES) if OMEGA[k] in used]
    used |= _free([d.phi_q[k] for k in angles] + [d.omega_q[k] for k in rates])

    lines = ["@nb.njit(cache=True)", f"def {name}({qname}, {dqname}, P):", f'    """{doc}"""']
    for i in sorted(i for i in map(_p_index, used) if i is not None):
        lines.append(f"    p{i} = P[{i}]")
    for i in range(n):
        if c.q[i] in used:
            lines.append(f"    q{i} = {qname}[{i}]")
    for i in range(n):
        if c.dq[i] in used:
            lines.append(f"    dq{i} = {dqname}[{i}]")
    lines.extend(trig_lines(d, angles))
    for k in rates:
        lines.append(f"    w{k} = {emit(d.omega_q[k])}")
    lines.append("    # link coordinates z = (hip, link angles): D_z, h_z")
    for sym, e in subs1:
        lines.append(f"    {sym} = {emit(e)}")
    for (a, b), e in zip(z_pairs, red1[:len(z_pairs)]):
        lines.append(f"    {Zsym[(a, b)]} = {emit(e)}")
    for a, e in zip(h_idx, red1[len(z_pairs):]):
        lines.append(f"    {Hsym[a]} = {emit(e)}")
    lines.append("    # generalized coordinates: D = B' D_z B + rotors + boom, h = B' h_z + boom")
    for sym, e in subs2:
        lines.append(f"    {sym} = {emit(e)}")
    lines.append(f"    M = np.empty(({n}, {n}))")
    lines.append(f"    h = np.empty({n})")
    pos = 0
    for i in range(n):
        for j in range(i, n):
            v = emit(red2[pos])
            pos += 1
            if i == j:
                lines.append(f"    M[{i}, {i}] = {v}")
            else:
                lines.append(f"    M[{i}, {j}] = M[{j}, {i}] = {v}")
    for i in range(n):
        lines.append(f"    h[{i}] = {emit(red2[pos])}")
        pos += 1
    lines.append("    return M, h")
    return "\n".join(lines) + "\n", d


HEADER = '''"""Closed-form D(q) and C(q,dq)dq + G(q) of MABEL's Lagrangian (``models.rigid_body``).

GENERATED by ``scripts/generate_dynamics.py`` from the same mechanism as
``rigid_body.mass_matrix_and_bias_in`` (the reference implementation, used by the tests).
DO NOT EDIT BY HAND: change the script and regenerate from the repository root with

    python scripts/generate_dynamics.py

All parameters are read from the vector P (``robustwalk.layout``), so these functions serve any
parameter set and either leg ordering.
"""

# fmt: off
# flake8: noqa

import math

import numba as nb
import numpy as np

'''


def generate_toe_function(name: str, doc: str, c: Coordinates, leg: int) -> str:
    """Position, Jacobian (2 x n) and J-dot q-dot of the toe of leg block ``leg``:
    ``kinematics.point_in(q, dq, P, A, c, ix, iy, leg, 2, 0, l_shin)`` in closed form."""
    d = Derivation(c)
    n = c.n
    ix, iy = c.hip
    th, sh = ANGLE_THIGH[leg], ANGLE_SHIN[leg]
    r = segment(th, 0, leg_p(leg, L.L_LEN_TH)) + segment(sh, 0, leg_p(leg, L.L_LEN_SH))
    J = r.jacobian(PHI) * d.A
    jdqd = sp.zeros(2, 1)
    for a in (th, sh):
        jdqd += sp.diff(r, PHI[a], PHI[a]) * OMEGA[a] * OMEGA[a]
    pos = [to_trig_symbols(e) for e in r]
    outs = pos + [sp.expand(to_trig_symbols(J[i, j])) for i in range(2) for j in range(n)]
    outs += [sp.expand(to_trig_symbols(e)) for e in jdqd]
    subs, red = sp.cse(outs, symbols=sp.numbered_symbols("t"), order="canonical")
    used = _free([e for _, e in subs] + red) | {c.q[ix], c.q[iy]}
    a = sp.expand((d.phi_q[th] + d.phi_q[sh]) / 2)
    b = sp.expand((d.phi_q[th] - d.phi_q[sh]) / 2)
    used |= _free([a, b] + [d.omega_q[k] for k in (th, sh) if OMEGA[k] in used])
    lines = ["@nb.njit(cache=True)", f"def {name}(q, dq, P):", f'    """{doc}"""']
    for i in sorted(i for i in map(_p_index, used) if i is not None):
        lines.append(f"    p{i} = P[{i}]")
    for i in range(n):
        if c.q[i] in used:
            lines.append(f"    q{i} = q[{i}]")
    for i in range(n):
        if c.dq[i] in used:
            lines.append(f"    dq{i} = dq[{i}]")
    lines += [f"    a = {emit(a)}", f"    b = {emit(b)}",
              "    sa = math.sin(a)", "    ca = math.cos(a)",
              "    sb = math.sin(b)", "    cb = math.cos(b)",
              f"    s{th} = sa*cb + ca*sb", f"    c{th} = ca*cb - sa*sb",
              f"    s{sh} = sa*cb - ca*sb", f"    c{sh} = ca*cb + sa*sb"]
    for k in (th, sh):
        if OMEGA[k] in used:
            lines.append(f"    w{k} = {emit(d.omega_q[k])}")
    for sym, e in subs:
        lines.append(f"    {sym} = {emit(e)}")
    lines += ["    p = np.empty(2)", f"    J = np.empty((2, {n}))", "    Jdqd = np.empty(2)"]
    lines.append(f"    p[0] = q{ix} + {emit(red[0])}")
    lines.append(f"    p[1] = q{iy} + {emit(red[1])}")
    pos_ = 2
    for i in range(2):
        for j in range(n):
            v = red[pos_] + (1 if (i, j) in ((0, ix), (1, iy)) else 0)
            lines.append(f"    J[{i}, {j}] = {emit(v)}")
            pos_ += 1
    for i in range(2):
        lines.append(f"    Jdqd[{i}] = {emit(red[pos_])}")
        pos_ += 1
    lines.append("    return p, J, Jdqd")
    return "\n".join(lines) + "\n"


def generate_reduced_mass_matrix() -> str:
    """M_s = J_phi' M_e J_phi of models.design, with J_phi = [I_6; -J_toe[:, :6]]: the
    stance toe pinned, the hip eliminated (written out instead of a dense triple product)."""
    n, m = 8, 6
    Me = sp.Matrix(n, n, lambda i, j: sp.Symbol(f"m{min(i, j)}_{max(i, j)}", real=True))
    Jt = sp.Matrix(2, m, lambda i, j: sp.Symbol(f"j{i}_{j}", real=True))
    Jphi = sp.zeros(n, m)
    Jphi[:m, :m] = sp.eye(m)
    Jphi[m:, :] = -Jt
    Ms = (Jphi.T * Me * Jphi).applyfunc(sp.expand)
    outs = [Ms[i, j] for i in range(m) for j in range(i, m)]
    subs, red = sp.cse(outs, symbols=sp.numbered_symbols("t"), order="canonical")
    used = _free([e for _, e in subs] + red)
    lines = ["@nb.njit(cache=True)", "def stance_reduced_mass_matrix(Me, Jt):",
             '    """J_phi\' Me J_phi (6 x 6) with J_phi = [I_6; -Jt[:, :6]] (models.design)."""']
    for i in range(n):
        for j in range(i, n):
            if Me[i, j] in used:
                lines.append(f"    {Me[i, j]} = Me[{i}, {j}]")
    for i in range(2):
        for j in range(m):
            if Jt[i, j] in used:
                lines.append(f"    {Jt[i, j]} = Jt[{i}, {j}]")
    for sym, e in subs:
        lines.append(f"    {sym} = {emit(e)}")
    lines.append(f"    Ms = np.empty(({m}, {m}))")
    pos = 0
    for i in range(m):
        for j in range(i, m):
            v = emit(red[pos])
            pos += 1
            lines.append(f"    Ms[{i}, {j}] = {v}" if i == j
                         else f"    Ms[{i}, {j}] = Ms[{j}, {i}] = {v}")
    lines.append("    return Ms")
    return "\n".join(lines) + "\n"


def generate() -> tuple[str, dict]:
    check_angle_matrix()
    det_src, det = generate_function(
        "detailed_mass_matrix_and_bias",
        "D(q) (13 x 13) and C(q,dq)dq + G(q) (13) in the detailed coordinates (3.14).",
        detailed_coordinates(), "q", "dq")
    ext_src, ext = generate_function(
        "extended_mass_matrix_and_bias",
        "D and C dq + G (8 x 8, 8) in the extended design coordinates q_e of models.design\n"
        "    (rigid cables, swing spring at rest, gear ratios from P).",
        extended_coordinates(), "qe", "dqe")
    toe_src = [generate_toe_function(
        f"extended_{which}_toe",
        f"The {which} toe (leg block {leg}) in q_e: position, J (2 x 8) and J-dot q-dot, as\n"
        f"    kinematics.point_in(qe, dqe, P, A, c, 6, 7, {leg}, 2, 0.0, l_shin) "
        "for a DesignChart.",
        extended_coordinates(), leg) for leg, which in ((0, "stance"), (1, "swing"))]
    src = "\n\n".join([HEADER + "\n" + det_src, ext_src, *toe_src, generate_reduced_mass_matrix()])
    return src, {"detailed": det, "extended": ext}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("output", nargs="?", default=str(DEFAULT_OUTPUT),
                    help=f"where to write the module (default {DEFAULT_OUTPUT.relative_to(ROOT)})")
    ap.add_argument("--check", action="store_true",
                    help="also compare h with the Christoffel-symbol form at random points")
    args = ap.parse_args(argv)
    src, derived = generate()
    out = Path(args.output)
    tmp = out.with_name(out.name + ".tmp")
    tmp.write_text(src)
    os.replace(tmp, out)
    print(f"wrote {out}", file=sys.stderr)
    if args.check:
        for name, d in derived.items():
            err = christoffel_check(d)
            print(f"{name}: max relative |h_jacobian - h_christoffel| = {err:.2e}", file=sys.stderr)
            if err > 1e-10:
                return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
