"""The 6-DOF design model (3.1)-(3.13): reduced mass matrix, energy, impact map (3.11),
the change of coordinates (3.28) and the one-leg static balance of Sec. 4.6.

Reference quantities come from the independent model of ``conftest.py`` (body-by-body
kinetic and potential energy, and (3.28) written out with the pinned stance toe).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import fsolve

from robustwalk import layout as L
from robustwalk.models import design, impact_map
from robustwalk.params import MabelParams

GAMMA_LS_MLS, GAMMA_LA_MLA, GAMMA_LS_BSP = 31.42, -23.53, 5.18


def walking_state(ls=0.25, bsp=0.05, qt=-0.1, theta=0.2, dtheta=1.0):
    """A late-stance state of forward walking (+x): stance toe behind the hip (theta > 0),
    swing leg as far ahead with the same leg shape, so its toe is at the stance toe's height;
    stance leg rotating forward at ``dtheta``, swing leg extending, torso pitching slowly."""
    qs = np.array([math.pi - theta - qt, GAMMA_LS_MLS * (ls - bsp / GAMMA_LS_BSP), bsp,
                   math.pi + theta - qt, GAMMA_LS_MLS * ls, qt])
    dqt = 0.1
    dqs = np.array([-dtheta - dqt, 0.0, 0.0, 0.3, GAMMA_LS_MLS * (-0.5), dqt])
    return np.concatenate([qs, dqs])


def conservative(P, keep_spring=False):
    """P with damping, friction and (unless ``keep_spring``) the spring switched off."""
    P = P.copy()
    for i in (L.G_KD_B, L.G_K_VD1, L.G_K_VD2):
        P[i] = 0.0
    if not keep_spring:
        P[L.G_K_D1] = 0.0
    for k in range(2):
        o = L.leg_offset(k)
        for i in (L.L_MU_MLA, L.L_MU_MLS) + (() if keep_spring else (L.L_K_B,)):
            P[o + i] = 0.0
    return P


# ------------------------------------------------------------------------------------------
# reduced mass matrix and gravity


@pytest.mark.parametrize("seed", range(3))
def test_reduced_mass_matrix_is_hessian_of_pinned_kinetic_energy(ref, P, seed):
    """M_s of the pinned-toe model is the Hessian in dq_s of the detailed kinetic energy
    evaluated along (3.28) (rigid cables, q_Bsp_sw = 0, hip from the pinned toe), all written
    independently in conftest. Also SPD, and the reduced gravity vector J_phi' G_e equals
    dV/dq_s of the same chain."""
    rng = np.random.default_rng(500 + seed)
    anchor = np.array([rng.uniform(-2, 2), rng.uniform(-0.1, 0.1)])
    qs = np.array([math.pi + rng.uniform(-0.5, 0.5), rng.uniform(2, 18), rng.uniform(-0.05, 0.15),
                   math.pi + rng.uniform(-0.6, 0.6), rng.uniform(2, 25), rng.uniform(-0.4, 0.4)])
    dqs = rng.normal(size=6) * np.array([1.0, 10.0, 0.5, 2.0, 10.0, 0.5])
    chart = design.DesignChart(P)
    qe, dqe, Me, he, Jphi, a0, Ms = design._stance_system(qs, dqs, P, chart.T, chart.A, chart.c,
                                                          chart.R, anchor)
    Ms_ref = ref.mass_matrix(qs, n=6, ke=lambda q, v: ref.design_kinetic_energy(q, v, anchor))
    assert np.allclose(Ms, Ms.T, atol=1e-12)
    assert np.linalg.eigvalsh(Ms).min() > 0.0
    assert np.allclose(Ms, Ms_ref, rtol=1e-10, atol=1e-11 * np.abs(Ms_ref).max())
    assert 0.5 * dqs @ Ms @ dqs == pytest.approx(ref.design_kinetic_energy(qs, dqs, anchor),
                                                 rel=1e-11)
    _, _, _, G_e, Jphi0, _, _ = design._stance_system(qs, np.zeros(6), P, chart.T, chart.A, chart.c,
                                                      chart.R, anchor)
    assert np.allclose(Jphi0.T @ G_e, ref.design_gravity(qs, anchor), rtol=1e-10, atol=1e-9)


def _energy(ref, x, anchor, k_b=0.0, k_d1=0.0):
    qd = ref.design_to_detailed(x[:6], anchor)
    V = ref.potential_energy(qd)
    q = x[L.S_BSP_ST]
    V += 0.5 * k_b * q * q + (0.25 * k_d1 * q**4 if q <= 0 else 0.0)
    return ref.design_kinetic_energy(x[:6], x[6:], anchor) + V


@pytest.mark.parametrize("keep_spring", [False, True])
def test_pinned_design_model_conserves_energy(ref, P, keep_spring):
    """With no damping, friction or torques, the pinned-toe stance dynamics is conservative:
    K + V (independent K and V along (3.28)) is constant over 1 s of ``stance_step`` at
    h = 1e-4. Without the spring the stance leg folds and the robot falls about the toe (the
    pinned model ignores the ground); with the spring (3.19) kept, but its dampers off, the
    spring is the potential K_B q^2/2 (+ K_d1 q^4/4 on the stop), which checks the spring's
    sign and its entry through q_Bsp."""
    Pc = conservative(P, keep_spring)
    k_b = Pc[L.leg_offset(0) + L.L_K_B]
    k_d1 = Pc[L.G_K_D1]
    chart = design.DesignChart(Pc)
    anchor = np.zeros(2)
    x = walking_state(theta=0.05, dtheta=0.5)
    u = np.zeros(4)
    E0 = _energy(ref, x, anchor, k_b, k_d1)
    h = 1e-4
    worst, k_max, bsp_min, bsp_max = 0.0, 0.0, x[L.S_BSP_ST], x[L.S_BSP_ST]
    for step in range(10000):
        x = design.stance_step(x, u, Pc, chart.T, chart.A, chart.c, chart.R, anchor, h)
        if step % 50 == 49:
            worst = max(worst, abs(_energy(ref, x, anchor, k_b, k_d1) - E0))
            k_max = max(k_max, ref.design_kinetic_energy(x[:6], x[6:], anchor))
            bsp_min, bsp_max = min(bsp_min, x[L.S_BSP_ST]), max(bsp_max, x[L.S_BSP_ST])
    assert k_max > 50.0  # energy really changes form
    if keep_spring:
        assert bsp_min < 0.0 < bsp_max  # the spring went through the stop (both branches)
    assert worst < 1e-6 * k_max


# ------------------------------------------------------------------------------------------
# impact map (3.11)


@pytest.fixture(scope="module")
def impact_case():
    P = MabelParams()  # asymmetric: left stance
    from robustwalk import layout
    Pv = layout.pack(P, "left")
    chart = design.DesignChart(Pv)
    anchor = np.array([0.2, 0.05])
    x = walking_state()
    x_plus, toe, chart_plus, info = impact_map.impact_map(x, chart, anchor)
    return dict(P=Pv, chart=chart, anchor=anchor, x=x, x_plus=x_plus, toe=toe,
                chart_plus=chart_plus, info=info)


def test_pre_impact_state_is_on_the_switching_surface(ref, impact_case):
    """(3.10): the chosen state has its swing toe on the ground, moving down and forward."""
    c = impact_case
    p, v = design.swing_toe(c["x"], c["P"], c["chart"].A, c["chart"].c, c["anchor"])
    assert p[1] == pytest.approx(c["anchor"][1], abs=1e-12)
    assert v[1] < -0.1 and v[0] > 0.0
    # the same from the independent geometry
    qd = ref.design_to_detailed(c["x"][:6], c["anchor"])
    assert np.allclose(ref.toe(qd, 1), p, atol=1e-12)
    dqd = ref.velocities(lambda z: ref.design_to_detailed(z, c["anchor"]), c["x"][:6], c["x"][6:])
    assert np.allclose(ref.velocities(lambda z: ref.toe(z, 1), qd, dqd), v, atol=1e-12)
    assert np.allclose(c["toe"], p, atol=0)


def test_impact_stops_the_new_stance_toe(ref, impact_case):
    """No rebound, no slip: the post-impact extended velocity moves the swing toe not at all
    (central difference of the independent toe position along T dq_e+), and the old stance
    toe lifts off (upward velocity)."""
    c = impact_case
    T = c["chart"].T
    qe, dqe_plus = c["info"]["extended_pre"], c["info"]["extended_velocity_post"]
    eps = 1e-6
    v_new = (ref.toe(T @ (qe + eps * dqe_plus), 1) - ref.toe(T @ (qe - eps * dqe_plus),
                                                             1)) / (2 * eps)
    assert np.abs(v_new).max() < 1e-8
    v_old = ref.velocities(lambda z: ref.toe(z, 0), T @ qe, T @ dqe_plus)
    assert np.allclose(v_old, c["info"]["old_stance_toe_velocity"], atol=1e-12)
    assert v_old[1] > 0.0


def test_impact_conserves_angular_momentum_about_the_impact_point(ref, impact_case):
    """The impulse acts at the new stance toe, so the angular momentum about that point of
    links (m r x v + I omega), rotors (J omega_abs) and the boom's point mass at the hip is
    unchanged; the linear momentum changes by exactly the impulse, which pushes up."""
    c = impact_case
    T, P, chart, anchor = c["chart"].T, c["P"], c["chart"], c["anchor"]
    qe, dqe_plus = c["info"]["extended_pre"], c["info"]["extended_velocity_post"]
    _, dqe_minus, _, _ = design.extended_state(c["x"][:6], c["x"][6:], P, chart.A, chart.c, anchor)
    qd = T @ qe
    p_minus, H_minus = ref.momenta(qd, T @ dqe_minus, c["toe"])
    p_plus, H_plus = ref.momenta(qd, T @ dqe_plus, c["toe"])
    assert H_plus == pytest.approx(H_minus, rel=1e-10, abs=1e-10)
    impulse = c["info"]["impulse"]
    assert np.allclose(p_plus - p_minus, impulse, rtol=1e-10, atol=1e-10)
    assert impulse[1] > 1.0  # N s, upward
    # and about another point it is not conserved (the test can tell)
    _, Hm_other = ref.momenta(qd, T @ dqe_minus, c["toe"] + np.array([0.0, 1.0]))
    _, Hp_other = ref.momenta(qd, T @ dqe_plus, c["toe"] + np.array([0.0, 1.0]))
    assert abs(Hp_other - Hm_other) > 0.5


def test_relabelled_state_continues_the_post_impact_motion(impact_case):
    """After relabelling, the new stance leg is the old swing leg with its toe as anchor:
    hip position and velocity reconstructed from the relabelled state equal the impact's
    post-impact extended values, and the new chart carries the legs' own parameters (right
    leg in stance now: K_B = 111.7)."""
    c = impact_case
    xp, chart_p = c["x_plus"], c["chart_plus"]
    qe2, dqe2, _, _ = design.extended_state(xp[:6], xp[6:], chart_p.P, chart_p.A, chart_p.c,
                                            c["toe"])
    qe, dqe_plus = c["info"]["extended_pre"], c["info"]["extended_velocity_post"]
    assert np.allclose(qe2[6:], qe[6:], atol=1e-12)
    assert np.allclose(dqe2[6:], dqe_plus[6:], atol=1e-12)
    assert chart_p.P[L.leg_offset(0) + L.L_K_B] == 111.7
    assert chart_p.P[L.leg_offset(1) + L.L_K_B] == 115.1


def test_relabel_twice_returns_positions_except_the_reset_spring(impact_case):
    """Relabelling swaps stance and swing. Twice, it returns every position, except the old
    stance spring: (3.11) resets the new swing leg's spring to rest by design (Sec. 3.1.2,
    "the post-transition spring position on the new swing leg is non-deflected"), so q_Bsp_st
    comes back as 0 (and with q_mLS kept, that leg straightens by q_Bsp/5.18)."""
    c = impact_case
    qe, dqe_plus = c["info"]["extended_pre"], c["info"]["extended_velocity_post"]
    y1 = c["x_plus"]
    pad = np.zeros(2)
    y2 = design.relabel(np.concatenate([y1[:6], pad]), np.concatenate([y1[6:], pad]))
    others = [i for i in range(6) if i != L.S_BSP_ST]
    assert np.array_equal(y2[others], qe[others])
    assert np.array_equal(y2[[6 + i for i in others]], dqe_plus[others])
    assert y2[L.S_BSP_ST] == 0.0 and y2[6 + L.S_BSP_ST] == 0.0
    assert qe[L.S_BSP_ST] != 0.0  # the pre-impact stance spring was deflected
    # the first relabelling really swapped the legs
    assert y1[L.S_LA_ST] == qe[L.S_LA_SW] and y1[L.S_LA_SW] == qe[L.S_LA_ST]
    assert y1[L.S_MLS_ST] == qe[L.S_MLS_SW] and y1[L.S_MLS_SW] == qe[L.S_MLS_ST]


def test_swap_leg_coordinates_twice_is_identity():
    rng = np.random.default_rng(9)
    for n in (L.N_DETAILED, 2 * L.N_DETAILED):
        x = rng.normal(size=n)
        y = L.swap_leg_coordinates(x)
        assert np.array_equal(L.swap_leg_coordinates(y), x)
        for base in range(0, n, L.N_DETAILED):
            assert np.array_equal(y[base:base + 5], x[base + 5:base + 10])
            assert np.array_equal(y[base + 5:base + 10], x[base:base + 5])
            assert np.array_equal(y[base + 10:base + 13], x[base + 10:base + 13])
    P = L.pack(MabelParams(), "left")
    assert np.array_equal(L.swap_legs(L.swap_legs(P)), P)
    assert np.array_equal(L.swap_legs(P), L.pack(MabelParams(), "right"))


# ------------------------------------------------------------------------------------------
# (3.28)


@pytest.mark.parametrize("seed", range(3))
def test_to_detailed_round_trip_and_constraints(ref, P, seed):
    """(3.28): selecting the design coordinates of ``to_detailed`` gives the state back; the
    others satisfy (2.3) q_mLA = -23.53 q_LA and (2.4) q_LS = q_mLS/31.42 + q_Bsp/5.18 (rates
    too), q_Bsp_sw = 0, and the hip is where the stance toe is at the anchor, not moving."""
    rng = np.random.default_rng(600 + seed)
    chart = design.DesignChart(P)
    anchor = np.array([rng.uniform(-3, 3), rng.uniform(-0.1, 0.1)])
    x = walking_state() + np.concatenate([rng.normal(size=6) * 0.05, rng.normal(size=6)])
    qd, dqd = design.to_detailed(x, chart, anchor)
    pick = [L.LA, L.MLS, L.BSP, L.LEG_BLOCK + L.LA, L.LEG_BLOCK + L.MLS, L.TORSO]
    assert np.array_equal(qd[pick], x[:6])
    assert np.allclose(dqd[pick], x[6:], atol=1e-15)
    for k in range(2):
        b = L.LEG_BLOCK * k
        for v in (qd, dqd):
            assert v[b + L.MLA] == pytest.approx(-23.53 * v[b + L.LA], rel=1e-14)
            assert v[b + L.LS] == pytest.approx(v[b + L.MLS] / 31.42 + v[b + L.BSP] / 5.18,
                                                rel=1e-13, abs=1e-15)
    assert qd[L.LEG_BLOCK + L.BSP] == 0.0 and dqd[L.LEG_BLOCK + L.BSP] == 0.0
    assert np.allclose(ref.toe(qd, 0), anchor, atol=1e-14)
    assert np.allclose(ref.velocities(lambda z: ref.toe(z, 0), qd, dqd), 0.0, atol=1e-13)
    assert np.allclose(qd, ref.design_to_detailed(x[:6], anchor), atol=1e-14)


# ------------------------------------------------------------------------------------------
# Sec. 4.6: static balance on one leg, (4.17)-(4.20)

SWING_TUCKED = (math.pi + 1.0, GAMMA_LS_MLS * 1.3)  # swing leg folded forward and up (Fig. 4.12)


def _balance(ref, P, q_ls):
    """Solve the one-leg static posture of Fig. 4.12 in the design model: stance leg angle
    held at q_LA = pi, leg shape q_LS (via the held motor angle q_mLS), swing leg tucked;
    unknowns q_mLS, q_Bsp and q_T with
    * (2.4): q_mLS/31.42 + q_Bsp/5.18 = q_LS;
    * the q_Bsp row at rest: tau_Bsp(q_Bsp) = -K_B q_Bsp must balance the generalized gravity
      force, i.e. K_B q_Bsp = -dV/dq_Bsp (the motor torque does not enter this row; the
      motor rigidly holds q_mLS);
    * the q_T row at rest: dV/dq_T = 0. Turning q_T with the other coordinates fixed turns the
      whole robot about the pinned toe, and no actuator acts on it (the motors act between
      torso and legs): this is the experimenter's balancing, "the centre of mass of robot plus
      boom over the toe".
    V is the independent potential along (3.28)."""
    k_b = P[L.leg_offset(0) + L.L_K_B]

    def qs_of(z):
        return np.array([math.pi, z[0], z[1], SWING_TUCKED[0], SWING_TUCKED[1], z[2]])

    def residual(z):
        G = ref.design_gravity(qs_of(z))
        return [z[0] / GAMMA_LS_MLS + z[1] / GAMMA_LS_BSP - q_ls,
                (G[L.S_BSP_ST] + k_b * z[1]) / k_b, G[L.S_T] / 100.0]

    z = fsolve(residual, [GAMMA_LS_MLS * q_ls, 0.05, 0.0], xtol=1e-13)
    assert np.abs(residual(z)).max() < 1e-12
    return qs_of(z), k_b


@pytest.mark.parametrize("side", ["left", "right"])
@pytest.mark.parametrize("q_ls_deg", [10.0, 20.0, 30.0])
def test_static_balance_on_one_leg_matches_4_20(ref, params, side, q_ls_deg):
    """(4.17)-(4.20) from the design model in the posture of Fig. 4.12.

    Equilibrium: see ``_balance``. With holding torques on the four motor coordinates
    (u = the gravity rows they carry), ``stance_dynamics`` at zero velocity must then give zero
    acceleration and a toe reaction equal to the weight of robot plus boom share,
    F = (0, (57.66 + 7.2575 x 1.48494153/2.25) g): the horizontal force vanishes because the
    COM is over the toe; had we not balanced q_T, the robot would accelerate about the toe and
    F would not be the weight (for (4.20) itself only the q_Bsp row matters, and the tilt
    enters only through cos(phi) below).

    Exact relation, by virtual work. Vary q_Bsp by d with q_mLS, q_LA, q_T, the swing leg and
    the toe fixed: q_LS changes by d/5.18. The hip is toe - cos(q_LS) u(phi), phi = q_T + q_LA,
    so it moves up by sin(q_LS) cos(phi) d/5.18 (down for phi near pi), and so does every body
    rigidly attached to it (torso, swing leg, boom share). The stance thigh, shin, C_Spring and
    C_Shin move relative to the hip by d(y_i - y_hip)/dq_LS x d/5.18. Equilibrium of the
    q_Bsp row, K_B q_Bsp = -dV/dq_Bsp, is therefore

        5.18 K_B q_Bsp = -cos(phi) sin(q_LS) W - g sum_{stance-leg links} m_i d(y_i - y_hip)/dq_LS

    with W = F_n the whole weight on the toe. (4.17) keeps only the first term with phi = pi:
    it treats all the weight as riding on the hip, neglecting that the legs' own links do not
    drop with the hip (the shin hardly moves, its end is the toe). That makes (4.20) predict a
    slightly larger deflection than the model: here the stance leg's links carry 8.38 of
    62.45 kg, and thigh, shin, C_Spring (which turns at 2 q_LS about the hip, per the
    kinematics conventions) and C_Shin together account for 4.3-4.6 % of the load. Asserted:
    (4.20) within 5 % and from above (bounded by the legs' mass share, 13 %), and the exact
    relation to 1e-6. The relative terms are differentiated by hand here:
      thigh  y - y_hip = r_x sin(a) + r_y cos(a), a = phi + q_LS: d/dq_LS = r_x cos a - r_y sin a
      shin   0.5 cos(a) + r_x sin(b) + r_y cos(b), b = phi - q_LS: -0.5 sin a - r_x cos b + r_y sin
      b
      C_Spr  r_x sin(c) + r_y cos(c), c = q_T + pi + 2 q_LS:          2 (r_x cos c - r_y sin c)
      C_Shin r_x sin(b) + r_y cos(b):                                  -r_x cos b + r_y sin b
    """
    P = L.pack(params, side)
    chart = design.DesignChart(P)
    qs, k_b = _balance(ref, P, math.radians(q_ls_deg))
    q_bsp = qs[L.S_BSP_ST]
    q_ls = qs[L.S_MLS_ST] / GAMMA_LS_MLS + q_bsp / GAMMA_LS_BSP
    assert q_ls == pytest.approx(math.radians(q_ls_deg), rel=1e-12)
    assert k_b == (115.1 if side == "left" else 111.7)

    # the package agrees this is a static equilibrium, and gives the toe load
    G = ref.design_gravity(qs)
    u = np.array([G[L.S_MLS_ST], G[L.S_LA_ST] / GAMMA_LA_MLA, G[L.S_MLS_SW],
                  G[L.S_LA_SW] / GAMMA_LA_MLA])
    x = np.concatenate([qs, np.zeros(6)])
    anchor = np.zeros(2)
    dx, F = design.stance_dynamics(x, u, P, chart.T, chart.A, chart.c, chart.R, anchor, False)
    assert np.abs(dx[6:]).max() < 1e-8
    W = 9.81 * (40.8953 + 2 * (3.2818 + 1.5007 + 1.8987 + 1.6987) + 7.2575 * 1.48494153 / 2.25)
    assert F[1] == pytest.approx(W, rel=1e-10)
    assert F[0] == pytest.approx(0.0, abs=1e-8)

    # (4.20) as printed, W = F_n
    q_bsp_420 = F[1] * math.sin(q_ls) / (GAMMA_LS_BSP * k_b)
    shortfall = 1.0 - q_bsp / q_bsp_420
    assert 0.0 < shortfall < 0.05

    # exact relation, legs' own weight included
    phi = qs[L.S_T] + qs[L.S_LA_ST]
    a, b, c = phi + q_ls, phi - q_ls, qs[L.S_T] + math.pi + 2 * q_ls
    m_th, rx_th, ry_th, _ = ref.LINKS["thigh"]
    m_sh, rx_sh, ry_sh, _ = ref.LINKS["shin"]
    m_sp, rx_sp, ry_sp, _ = ref.LINKS["C_Spring"]
    m_cs, rx_cs, ry_cs, _ = ref.LINKS["C_Shin"]
    legs = (m_th * (rx_th * math.cos(a) - ry_th * math.sin(a))
            + m_sh * (-0.5 * math.sin(a) - rx_sh * math.cos(b) + ry_sh * math.sin(b))
            + m_sp * 2.0 * (rx_sp * math.cos(c) - ry_sp * math.sin(c))
            + m_cs * (-rx_cs * math.cos(b) + ry_cs * math.sin(b)))
    exact = (-math.cos(phi) * math.sin(q_ls) * F[1] - 9.81 * legs) / (GAMMA_LS_BSP * k_b)
    assert q_bsp == pytest.approx(exact, rel=1e-6)
    # and the legs' term is what (4.17) neglects: it explains the whole shortfall
    assert -9.81 * legs < 0.0
