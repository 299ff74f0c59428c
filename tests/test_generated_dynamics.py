"""The generated closed forms (``models._generated``) against the generic assembly.

``rigid_body.mass_matrix_and_bias_in`` is the reference implementation (checked against an
independent Lagrangian in ``test_rigid_body.py``); the generated functions must reproduce it to
rounding for any parameter vector and either leg ordering, and the generator script must
reproduce the committed module byte for byte.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from robustwalk import layout as L
from robustwalk.kinematics import ANGLE_MATRIX, ANGLE_OFFSET
from robustwalk.models import _generated as G
from robustwalk.models import rigid_body as rb
from robustwalk.models.design import DesignChart, N_EXT
from robustwalk.params import MabelParams

ROOT = Path(__file__).resolve().parents[1]
RTOL = 1e-10


def _param_vectors():
    """(name, P): measured (asymmetric) and symmetric robots in both leg orders, and a vector
    with every entry perturbed (so a wrong index into P cannot hide behind equal values)."""
    asym = MabelParams()
    sym = asym.symmetric()
    out = []
    for label, params in (("asymmetric", asym), ("symmetric", sym)):
        for first in ("left", "right"):
            out.append((f"{label}-{first}", L.pack(params, first=first)))
    rng = np.random.default_rng(7)
    P = L.pack(asym, first="left")
    out.append(("perturbed", P * rng.uniform(0.7, 1.3, size=P.shape)))
    return out


PARAMS = _param_vectors()
IDS = [name for name, _ in PARAMS]


def _close(a, b):
    """Equal to RTOL relative to the largest entry of the reference."""
    scale = np.abs(b).max()
    return np.abs(a - b).max() <= RTOL * scale


def _detailed_point(rng):
    q = np.empty(L.N_DETAILED)
    for k in range(2):
        b = L.LEG_BLOCK * k
        q[b + L.LA] = np.pi + rng.uniform(-1.0, 1.0)
        q[b + L.MLA] = rng.uniform(-100.0, 100.0)
        q[b + L.LS] = rng.uniform(-0.2, 0.8)
        q[b + L.MLS] = rng.uniform(-30.0, 30.0)
        q[b + L.BSP] = rng.uniform(-0.1, 0.2)
    q[L.TORSO] = rng.uniform(-0.6, 0.6)
    q[L.HIP_X] = rng.uniform(-5.0, 5.0)
    q[L.HIP_Y] = rng.uniform(-1.0, 2.0)
    dq = rng.normal(size=L.N_DETAILED) * rng.uniform(0.1, 10.0)
    return q, dq


def _extended_point(rng):
    q = np.empty(N_EXT)
    q[L.S_LA_ST] = np.pi + rng.uniform(-1.0, 1.0)
    q[L.S_MLS_ST] = rng.uniform(-5.0, 25.0)
    q[L.S_BSP_ST] = rng.uniform(-0.1, 0.2)
    q[L.S_LA_SW] = np.pi + rng.uniform(-1.0, 1.0)
    q[L.S_MLS_SW] = rng.uniform(-5.0, 25.0)
    q[L.S_T] = rng.uniform(-0.6, 0.6)
    q[6] = rng.uniform(-5.0, 5.0)
    q[7] = rng.uniform(-1.0, 2.0)
    dq = rng.normal(size=N_EXT) * rng.uniform(0.1, 10.0)
    return q, dq


@pytest.mark.parametrize("name,P", PARAMS, ids=IDS)
def test_detailed_closed_form_equals_generic_assembly(name, P):
    rng = np.random.default_rng(1000 + IDS.index(name))
    for _ in range(25):
        q, dq = _detailed_point(rng)
        M0, h0 = rb.mass_matrix_and_bias_in(q, dq, P, ANGLE_MATRIX, ANGLE_OFFSET,
                                            rb.DETAILED_ROTORS, L.HIP_X, L.HIP_Y)
        M1, h1 = G.detailed_mass_matrix_and_bias(q, dq, P)
        assert _close(M1, M0)
        assert _close(h1, h0)
        assert np.array_equal(M1, M1.T)
        # the model's entry point is the closed form
        M2, h2 = rb.mass_matrix_and_bias(q, dq, P)
        assert np.array_equal(M2, M1) and np.array_equal(h2, h1)


@pytest.mark.parametrize("name,P", PARAMS, ids=IDS)
def test_extended_closed_form_equals_generic_assembly_in_the_design_chart(name, P):
    """The generic call of models.design, with the chart's A = ANGLE_MATRIX T, R = ROTORS T."""
    chart = DesignChart(P)
    rng = np.random.default_rng(2000 + IDS.index(name))
    for _ in range(25):
        q, dq = _extended_point(rng)
        M0, h0 = rb.mass_matrix_and_bias_in(q, dq, chart.P, chart.A, chart.c, chart.R, 6, 7)
        M1, h1 = G.extended_mass_matrix_and_bias(q, dq, chart.P)
        assert _close(M1, M0)
        assert _close(h1, h0)
        assert np.array_equal(M1, M1.T)


@pytest.mark.parametrize("name,P", PARAMS, ids=IDS)
def test_extended_closed_form_is_the_detailed_one_through_the_embedding(name, P):
    """D_e = T' D(T q_e) T and h_e = T' h(T q_e, T dq_e): T is constant."""
    chart = DesignChart(P)
    T = chart.T
    rng = np.random.default_rng(3000 + IDS.index(name))
    for _ in range(10):
        q, dq = _extended_point(rng)
        Md, hd = G.detailed_mass_matrix_and_bias(T @ q, T @ dq, chart.P)
        Me, he = G.extended_mass_matrix_and_bias(q, dq, chart.P)
        assert _close(Me, T.T @ Md @ T)
        assert _close(he, T.T @ hd)


def test_generator_reproduces_the_committed_module(tmp_path):
    """Regenerating writes exactly the committed file (the script is deterministic)."""
    pytest.importorskip("sympy")
    out = tmp_path / "_generated.py"
    subprocess.run([sys.executable, str(ROOT / "scripts" / "generate_dynamics.py"), str(out)],
                   check=True, cwd=ROOT, capture_output=True, timeout=600)
    committed = (ROOT / "robustwalk" / "models" / "_generated.py").read_bytes()
    assert out.read_bytes() == committed


@pytest.mark.parametrize("name,P", PARAMS, ids=IDS)
def test_extended_toes_equal_generic_point_kinematics(name, P):
    from robustwalk.kinematics import point_in

    chart = DesignChart(P)
    rng = np.random.default_rng(4000 + IDS.index(name))
    for _ in range(25):
        q, dq = _extended_point(rng)
        for leg, fn in ((0, G.extended_stance_toe), (1, G.extended_swing_toe)):
            l_sh = chart.P[L.leg_offset(leg) + L.L_LEN_SH]
            ref = point_in(q, dq, chart.P, chart.A, chart.c, 6, 7, leg, 2, 0.0, l_sh)
            got = fn(q, dq, chart.P)
            for a, b in zip(got, ref):
                assert a.shape == b.shape
                assert np.allclose(a, b, rtol=0.0, atol=1e-12 * max(1.0, np.abs(b).max()))


def test_stance_reduced_mass_matrix_is_the_congruence():
    from robustwalk._linalg import congruence

    rng = np.random.default_rng(5)
    for _ in range(20):
        X = rng.normal(size=(N_EXT, N_EXT))
        Me = X @ X.T
        Jt = rng.normal(size=(2, N_EXT))
        Jphi = np.zeros((N_EXT, 6))
        Jphi[:6, :6] = np.eye(6)
        Jphi[6:, :] = -Jt[:, :6]
        ref = congruence(Jphi, Me)
        got = G.stance_reduced_mass_matrix(Me, Jt)
        assert _close(got, ref)
        assert np.array_equal(got, got.T)
