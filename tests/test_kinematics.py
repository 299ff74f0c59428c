"""Planar kinematics: the virtual leg of (2.1)-(2.2), the transmission (2.3)-(2.4), theta (5.5).

Expected values come from geometry written here (thigh and shin 0.5 m, Table 4.5), not from
the package's own formulas.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from robustwalk import kinematics as kin
from robustwalk import layout as L
from robustwalk._linalg import matvec
from robustwalk.bezier import theta_of


def configuration(rng):
    q = np.zeros(L.N_DETAILED)
    for k in range(2):
        b = L.LEG_BLOCK * k
        q[b + L.LA] = math.pi + rng.uniform(-0.8, 0.8)
        q[b + L.LS] = rng.uniform(0.0, 0.8)
        q[b + L.MLA] = rng.uniform(-80, 80)
        q[b + L.MLS] = rng.uniform(-20, 20)
        q[b + L.BSP] = rng.uniform(-0.1, 0.2)
    q[L.TORSO] = rng.uniform(-0.5, 0.5)
    q[L.HIP_X], q[L.HIP_Y] = rng.uniform(-3, 3), rng.uniform(0, 2)
    return q


def unit(phi):
    """Axis of a link at absolute angle phi from the upward vertical, counter-clockwise."""
    return np.array([-math.sin(phi), math.cos(phi)])


@pytest.mark.parametrize("seed", range(5))
def test_toe_is_hip_plus_cos_qls_along_the_leg_angle(P, seed):
    """With thigh = shin = 0.5 m the virtual leg has length 2 (0.5) cos(q_LS) = cos(q_LS) and
    points along u(q_T + q_LA): toe = hip + cos(q_LS) u(q_T + q_LA), for both legs."""
    rng = np.random.default_rng(seed)
    q = configuration(rng)
    hip = q[[L.HIP_X, L.HIP_Y]]
    for k in range(2):
        b = L.LEG_BLOCK * k
        la, ls = q[b + L.LA], q[b + L.LS]
        expected = hip + math.cos(ls) * unit(q[L.TORSO] + la)
        assert np.allclose(kin.toe_position(q, P, k), expected, atol=1e-14)
        assert np.linalg.norm(kin.toe_position(q, P, k) - hip) == pytest.approx(math.cos(ls),
                                                                                abs=1e-14)
        assert kin.virtual_leg_length(ls, 0.5, 0.5) == pytest.approx(math.cos(ls), abs=1e-14)


def test_leg_straight_down_at_qla_pi(P):
    """q_LA = pi with q_T = 0, q_LS = 0: toe 1 m straight below the hip (App. D)."""
    q = np.zeros(L.N_DETAILED)
    q[L.LA] = q[L.LEG_BLOCK + L.LA] = math.pi
    q[L.HIP_X], q[L.HIP_Y] = 0.3, 1.2
    for k in range(2):
        assert np.allclose(kin.toe_position(q, P, k), [0.3, 0.2], atol=1e-14)
        assert np.allclose(kin.knee(q, P, k), [0.3, 0.7], atol=1e-14)
    # Tilting the torso by q_T with q_LA = pi tilts the leg with it (q_LA is relative): a
    # counter-clockwise turn of 0.3 rad swings the downward leg forward (+x) by 0.3 rad.
    q[L.TORSO] = 0.3
    t = kin.toe_position(q, P, 0) - q[[L.HIP_X, L.HIP_Y]]
    assert math.atan2(t[0], -t[1]) == pytest.approx(0.3, abs=1e-14)


@pytest.mark.parametrize("seed", range(5))
def test_knee_angle_is_twice_leg_shape(P, seed):
    """Sec. 2.3: q_LS is half the knee angle. The angle between the thigh (hip->knee) and
    the shin (knee->toe) directions is 2 q_LS, both link lengths are 0.5 m, and the knee sits
    off the hip-toe line on the side of the +q_LS rotation."""
    rng = np.random.default_rng(10 + seed)
    q = configuration(rng)
    hip = q[[L.HIP_X, L.HIP_Y]]
    for k in range(2):
        ls = q[L.LEG_BLOCK * k + L.LS]
        knee = kin.knee(q, P, k)
        toe = kin.toe_position(q, P, k)
        a, b = knee - hip, toe - knee
        assert np.linalg.norm(a) == pytest.approx(0.5, abs=1e-14)
        assert np.linalg.norm(b) == pytest.approx(0.5, abs=1e-14)
        signed = math.atan2(a[0] * b[1] - a[1] * b[0], a @ b)  # from thigh to shin, CCW
        assert signed == pytest.approx(-2.0 * ls, abs=1e-12)
        # law of cosines: |toe - hip|^2 = 2 l^2 (1 + cos(knee angle))
        assert np.sum((toe - hip) ** 2) == pytest.approx(0.5 * (1 + math.cos(2 * ls)), abs=1e-14)


def test_thigh_shin_relations_2_1_2_2():
    """(2.1) q_LA = (q_Th + q_Sh)/2, (2.2) q_LS = (q_Th - q_Sh)/2, and their inverse."""
    q_th, q_sh = 3.5, 2.9
    la, ls = kin.leg_from_thigh_shin(q_th, q_sh)
    assert (la, ls) == pytest.approx((3.2, 0.3), abs=1e-15)
    assert kin.thigh_shin_from_leg(la, ls) == pytest.approx((q_th, q_sh), abs=1e-15)


def test_leg_shape_from_motor_2_4():
    """(2.4): q_LS = q_mLS/31.42 + q_Bsp/5.18."""
    assert kin.leg_shape_from_motor(6.284, 0.518, 31.42, 5.18) == pytest.approx(0.3, abs=1e-15)


@pytest.mark.parametrize("seed", range(3))
def test_theta_5_5_is_stance_leg_angle_from_downward_vertical(P, seed):
    """(5.5) theta = pi - q_LA_st - q_T is the angle of the toe->hip line from the upward
    vertical, positive with the hip ahead (+x) of the toe, i.e. growing as the robot walks
    forward over a planted toe."""
    rng = np.random.default_rng(20 + seed)
    q = configuration(rng)
    hip = q[[L.HIP_X, L.HIP_Y]]
    toe = kin.toe_position(q, P, 0)
    d = hip - toe
    theta_geom = math.atan2(d[0], d[1])
    theta = theta_of(q[L.LA], q[L.TORSO])
    assert theta == pytest.approx(math.pi - q[L.LA] - q[L.TORSO], abs=1e-15)
    assert theta == pytest.approx(theta_geom, abs=1e-12)


@pytest.mark.parametrize("seed", range(3))
def test_body_coms_follow_table_4_5_in_link_frames(ref, P, seed):
    """Each centre of mass is its joint + r_x e(phi) + r_y u(phi) with Table 4.5's [r_x, r_y]
    (shin from the knee; C_Spring at q_T + pi + 2 q_LS and C_Shin at the shin angle, both about
    the hip), the masses are Table 4.5's, and the overall COM is their weighted mean."""
    rng = np.random.default_rng(30 + seed)
    q = configuration(rng)
    coms, masses = kin.body_coms(q, P)
    expected = ref.bodies(q)
    assert np.allclose(coms, np.array([b[3] for b in expected]), atol=1e-14)
    assert np.allclose(masses, [40.8953] + [3.2818, 1.5007, 1.8987, 1.6987] * 2, rtol=0, atol=0)
    assert masses.sum() == pytest.approx(57.66, abs=5e-3)
    # torso centre of mass, written out: hip + 0.01229 e(q_T) + 0.18337 u(q_T)
    qt = q[L.TORSO]
    hip = q[[L.HIP_X, L.HIP_Y]]
    torso = hip + 0.01229 * np.array([math.cos(qt), math.sin(qt)]) + 0.18337 * unit(qt)
    assert np.allclose(coms[0], torso, atol=1e-14)
    com = kin.center_of_mass(q, P)
    assert np.allclose(com, (masses[:, None] * coms).sum(0) / masses.sum(), atol=1e-14)


@pytest.mark.parametrize("seed", range(3))
def test_toe_jacobian_and_acceleration_term(P, seed):
    """toe() returns J = dp/dq and J-dot dq-dot: check both by central differences of the
    toe position along dq (second difference gives d^2p/ds^2 = Jdot dq along q + s dq)."""
    rng = np.random.default_rng(40 + seed)
    q = configuration(rng)
    dq = rng.normal(size=L.N_DETAILED)
    eps = 1e-4
    for k in range(2):
        p, J, Jdqd = kin.toe(q, dq, P, k)
        pp = kin.toe_position(q + eps * dq, P, k)
        pm = kin.toe_position(q - eps * dq, P, k)
        assert np.allclose(J @ dq, (pp - pm) / (2 * eps), atol=1e-7)
        assert np.allclose(Jdqd, (pp - 2 * p + pm) / eps**2, atol=1e-5)
        # the toe does not depend on motor or spring-pulley angles
        for idx in (L.MLA, L.MLS, L.BSP):
            assert np.all(J[:, L.LEG_BLOCK * k + idx] == 0.0)


def _random_states(count=25, seed=3):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        q = rng.normal(size=L.N_DETAILED)
        q[L.HIP_X], q[L.HIP_Y] = rng.uniform(-2, 2), rng.uniform(0.5, 1.2)
        yield q, rng.normal(size=L.N_DETAILED)


@pytest.mark.parametrize("leg", [0, 1])
def test_the_scalar_toe_is_the_toe_bit_for_bit(leg, P):
    """toe_motion and toe_xy are toe() without arrays: the same position, the same Jacobian
    entries, and J dq summed in the full product's order (the fast contact path relies on
    this being exact, not close)."""
    for q, dq in _random_states():
        p, J, _ = kin.toe(q, dq, P, leg)
        px, py, vx, vy, jxa, jya, jxs, jys = kin.toe_motion(q, dq, P, leg)
        b = L.LEG_BLOCK * leg
        assert (px, py) == (p[0], p[1]) == kin.toe_xy(q, P, leg)
        assert (jxa, jya, jxs, jys) == (J[0, b + L.LA], J[1, b + L.LA], J[0, b + L.LS],
                                        J[1, b + L.LS])
        assert (J[0, L.TORSO], J[1, L.TORSO]) == (jxa, jya)
        assert np.count_nonzero(J) <= 8
        v = matvec(J, dq)
        assert (vx, vy) == (v[0], v[1])


@pytest.mark.parametrize("leg", [0, 1])
def test_the_scalar_knee_and_toe_are_the_generic_points_bit_for_bit(leg, P):
    off = L.GLOBAL_SIZE + L.LEG_SIZE * leg
    for q, dq in _random_states():
        knee, _, _ = kin.detailed_point(q, dq, P, leg, 1, 0.0, P[off + L.L_LEN_TH])
        toe_p, _, _ = kin.detailed_point(q, dq, P, leg, 2, 0.0, P[off + L.L_LEN_SH])
        assert kin.knee_and_toe(q, P, leg) == (knee[0], knee[1], toe_p[0], toe_p[1])
