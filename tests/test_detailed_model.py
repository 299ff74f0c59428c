"""Physics checks of the detailed model (3.14)-(3.26) and its agreement with the design model."""

import dataclasses

import numpy as np
import pytest

from robustwalk import bench, layout as L, simulator as S
from robustwalk.kinematics import toe_position
from robustwalk.models import detailed as Dm
from robustwalk.models import ground_contact as GC
from robustwalk.models.rigid_body import mass_matrix_and_bias, potential_energy
from robustwalk.params import MabelParams
from robustwalk.terrain import flat

NO_EDGES = np.zeros(0)


def _flight_state(rng):
    """Both legs in the air, 0.5 m above the ground, random rates: a free flight."""
    q = np.zeros(L.N_DETAILED)
    for leg in range(2):
        b = L.LEG_BLOCK * leg
        q[b + L.LA] = np.pi + rng.uniform(-0.3, 0.3)
        q[b + L.LS] = rng.uniform(0.1, 0.4)
        q[b + L.MLA] = -23.53 * q[b + L.LA] + rng.uniform(-0.2, 0.2)
        q[b + L.MLS] = 31.42 * q[b + L.LS] + rng.uniform(-0.2, 0.2)
        q[b + L.BSP] = rng.uniform(-0.02, 0.1)
    q[L.TORSO] = rng.uniform(-0.2, 0.2)
    q[L.HIP_Y] = 1.5
    dq = rng.normal(scale=0.5, size=L.N_DETAILED)
    dq[[L.MLA, L.MLS, L.LEG_BLOCK + L.MLA, L.LEG_BLOCK + L.MLS]] *= 10.0
    return np.concatenate([q, dq, np.zeros(2)])


def _conservative(P, springs: bool):
    """P with every damper, friction and (optionally) spring switched off."""
    P = P.copy()
    for k in (L.G_KD_B, L.G_K_VD1, L.G_K_VD2):
        P[k] = 0.0
    if not springs:
        P[L.G_K_D1] = 0.0
    for leg in range(2):
        o = L.leg_offset(leg)
        for k in (L.L_MU_MLA, L.L_MU_MLS, L.L_KDC_MLA, L.L_KDC_MLS):
            P[o + k] = 0.0
        if not springs:
            for k in (L.L_K_B, L.L_KC_MLA, L.L_KC_MLS):
                P[o + k] = 0.0
    return P


def _energy(x, P):
    """Kinetic + gravity + the spring potentials: (3.19) without dampers is the potential
    K_B q^2/2 (+ K_d1 q^4/4 on the stop side) and (3.22) is K_C c^2/2 per cable."""
    n = L.N_DETAILED
    q, dq = x[:n], x[n:2 * n]
    M, _ = mass_matrix_and_bias(q, np.zeros(n), P)
    e = 0.5 * dq @ M @ dq + potential_energy(q, P)
    g_la, g_ls, g_bsp = P[L.G_GAMMA_LA_MLA], P[L.G_GAMMA_LS_MLS], P[L.G_GAMMA_LS_BSP]
    for leg in range(2):
        b, o = L.LEG_BLOCK * leg, L.leg_offset(leg)
        qb = q[b + L.BSP]
        e += 0.5 * P[o + L.L_K_B] * qb**2 + (0.25 * P[L.G_K_D1] * qb**4 if qb <= 0 else 0.0)
        c1 = q[b + L.MLA] - g_la * q[b + L.LA]
        c2 = q[b + L.MLS] - g_ls * q[b + L.LS] + g_ls / g_bsp * q[b + L.BSP]
        e += 0.5 * P[o + L.L_KC_MLA] * c1**2 + 0.5 * P[o + L.L_KC_MLS] * c2**2
    return e


@pytest.mark.parametrize("springs", [False, True])
def test_energy_conserved_in_flight(springs):
    """With dampers, friction and torques off the flight is conservative: K + V constant to
    1e-6 relative over 1 s (gravity on; with ``springs`` the cable and spring potentials count)."""
    P = _conservative(L.pack(MabelParams()), springs)
    xs, hs = flat(-10.0).as_arrays()
    x = _flight_state(np.random.default_rng(3))
    e0 = _energy(x, P)
    h = 1e-4
    for _ in range(int(round(1.0 / h))):
        x = Dm.step(x, np.zeros(4), P, xs, hs, NO_EDGES, NO_EDGES, h)
    assert abs(_energy(x, P) - e0) <= 1e-6 * abs(e0)


def test_horizontal_momentum_in_flight_without_boom_gravity_is_conserved():
    """No horizontal external force in flight: the total horizontal momentum sum m v_x (links,
    plus the boom's equivalent mass at the hip) is constant; rate = D[hip_x, :] dq."""
    P = L.pack(MabelParams())
    xs, hs = flat(-10.0).as_arrays()
    x = _flight_state(np.random.default_rng(5))
    n = L.N_DETAILED

    def momentum(x):
        M, _ = mass_matrix_and_bias(x[:n], np.zeros(n), P)
        return M[L.HIP_X] @ x[n:2 * n]

    p0 = momentum(x)
    for _ in range(2000):
        x = Dm.step(x, np.array([0.3, -0.2, 0.1, 0.4]), P, xs, hs, NO_EDGES, NO_EDGES, 2.5e-4)
    assert abs(momentum(x) - p0) < 1e-8 * max(1.0, abs(p0))


def _standing():
    model, state, ctrl = bench.detailed_standing()
    return model, state, ctrl


@pytest.mark.parametrize("integrator", S.INTEGRATORS)
def test_standing_weight_on_toes(integrator):
    """Standing still, the toes carry the weight of robot and boom share, (3.23), with either
    integrator at its own step."""
    model, state, ctrl = _standing()
    ctrl.params[bench.PD_ROCK_AMPLITUDE] = 0.0
    tr = S.simulate(model, ctrl, state, duration=2.0,
                    options=S.SimOptions(detailed_integrator=integrator))
    assert tr.outcome == "completed"
    p = model.params
    weight = (p.robot_mass + p.boom.equivalent_hip_weight_mass) * p.gravity
    fn = tr.grf[-1000:-1, 1] + tr.grf[-1000:-1, 3]
    assert abs(fn.mean() - weight) < 0.01 * weight


def test_halving_the_step_changes_positions_little():
    """0.5 s of the rocking stance: positions with the default step and half of it agree to 1e-4."""
    model, state, ctrl = _standing()
    n_sub = S.SimOptions().substeps("detailed")
    a = S.simulate(model, ctrl, state, duration=0.5)
    b = S.simulate(model, ctrl, state, duration=0.5,
                   options=S.SimOptions(detailed_substeps=2 * n_sub))
    n = L.N_DETAILED
    assert np.abs(a.final_state.x[:n] - b.final_state.x[:n]).max() < 1e-4


def _stiffened(p: MabelParams) -> MabelParams:
    """Cables 1000x stiffer, ground and bristles 100x stiffer (dampers scaled to stay damped):
    the detailed model's constraints approach the design model's rigid ones."""
    legs = {}
    for side in ("left", "right"):
        lg = p.leg(side)
        legs[side] = dataclasses.replace(
            lg, cable_stiffness_leg_shape=lg.cable_stiffness_leg_shape * 1e3,
            cable_stiffness_leg_angle=lg.cable_stiffness_leg_angle * 1e3,
            cable_damping_leg_shape=lg.cable_damping_leg_shape * 30,
            cable_damping_leg_angle=lg.cable_damping_leg_angle * 30)
    g = dataclasses.replace(p.ground, stiffness=p.ground.stiffness * 100,
                            damping_linear=p.ground.damping_linear * 10,
                            bristle_stiffness=p.ground.bristle_stiffness * 100,
                            bristle_damping=p.ground.bristle_damping * 10)
    return dataclasses.replace(p, left=legs["left"], right=legs["right"], ground=g)


@pytest.mark.slow
def test_stiff_detailed_model_follows_design_model():
    """(3.28) maps a design-model stance start into the detailed model; with cables and ground
    made very stiff the two follow each other within 1 mm and 0.5 deg for 100 ms."""
    dm, ds, ctrl = bench.design_stance_phase()
    design = S.simulate(dm, ctrl, ds, duration=0.1)
    detailed_model = S.DetailedModel(_stiffened(dm.params))
    start = S.design_to_detailed_state(ds, dm)
    detailed = S.simulate(detailed_model, ctrl, start, duration=0.1,
                          options=S.SimOptions(detailed_substeps=50))
    assert design.outcome == detailed.outcome == "completed"
    n = min(len(design.t), len(detailed.t))
    diff = detailed.q[:n] - design.q[:n]
    assert np.abs(diff[:, [L.HIP_X, L.HIP_Y]]).max() < 1e-3
    angles = [L.LA, L.LS, L.LEG_BLOCK + L.LA, L.LEG_BLOCK + L.LS, L.TORSO]
    assert np.degrees(np.abs(diff[:, angles]).max()) < 0.5


def test_design_to_detailed_round_trip():
    """(3.28) both ways: design -> detailed -> design is the identity; the reconstructed
    states satisfy (2.3)-(2.4) with q_Bsp_sw = 0, and the stance toe sits on the anchor."""
    dm, ds, _ = bench.design_stance_phase()
    for stance in ("left", "right"):
        ds.stance = stance
        st = S.design_to_detailed_state(ds, dm)
        q_hat, dq_hat = L.to_relabelled(st.x, stance)
        np.testing.assert_allclose(L.to_design(q_hat, dq_hat), ds.x, atol=1e-12)
        for v in (q_hat, dq_hat):
            for leg in range(2):
                b = L.LEG_BLOCK * leg
                assert v[b + L.MLA] == pytest.approx(-23.53 * v[b + L.LA])
                assert v[b + L.LS] == pytest.approx(v[b + L.MLS] / 31.42 + v[b + L.BSP] / 5.18)
            assert v[L.LEG_BLOCK + L.BSP] == 0.0
        P = L.pack(dm.params, first=stance)
        np.testing.assert_allclose(toe_position(q_hat, P, 0), ds.anchor, atol=1e-12)


def test_relabelling_twice_is_identity():
    x = _flight_state(np.random.default_rng(9))
    q, dq = L.to_relabelled(x, "right")
    back = L.from_design(q, dq, "right")
    np.testing.assert_array_equal(back[:2 * L.N_DETAILED], x[:2 * L.N_DETAILED])


def test_toe_on_riser_face_is_pushed_back():
    """A toe that has entered a step-up's vertical face feels a horizontal force backwards."""
    from robustwalk.terrain import step

    P = L.pack(MabelParams())
    xs, hs = step(0.10, at=0.5).as_arrays()
    x = _flight_state(np.random.default_rng(1))
    q = x[:L.N_DETAILED]
    q[L.HIP_Y] = 0.0
    toe = toe_position(q, P, 0)
    q[L.HIP_X] += 0.5 + 0.002 - toe[0]  # toe 2 mm into the face at x = 0.5
    q[L.HIP_Y] += 0.05 - toe[1]  # halfway up the 10 cm riser
    x[L.N_DETAILED:] = 0.0
    f, _, fn, _ = GC.toe_contact(q, np.zeros(L.N_DETAILED), 0.0, P, xs, hs, 0)
    assert fn > 0 and f[0] < 0 and abs(f[1]) <= abs(f[0])


def _shin_point(q, P, leg, frac, normal_offset):
    """A point ``frac`` of the way from knee to toe, moved ``normal_offset`` along the shin's
    forward normal (negative: behind its front face)."""
    from robustwalk.kinematics import knee

    k, t = knee(q, P, leg), toe_position(q, P, leg)
    u = (t - k) / np.linalg.norm(t - k)
    n = np.array([-u[1], u[0]])
    n = n if n[0] >= 0 else -n
    return k + frac * (t - k) + normal_offset * n


def test_shin_front_meets_corners_ahead_of_the_toe_only():
    """A riser corner 3 mm behind the front face of a shin pushes the shin backwards when the
    corner is ahead of the toe (a swing shin, knee leading, has run into a step-up's corner);
    a corner behind the toe at the same depth (a toe-leading shin descending just past a drop's
    edge) is on the shin's back, and gives no force."""
    P = L.pack(MabelParams())
    cases = {3: "knee leading", 4: "toe leading"}  # _flight_state seeds: leg 0's shin
    for seed, kind in cases.items():
        x = _flight_state(np.random.default_rng(seed))
        q, dq = x[:L.N_DETAILED], np.zeros(L.N_DETAILED)
        from robustwalk.kinematics import knee

        leading = toe_position(q, P, 0)[0] > knee(q, P, 0)[0]
        assert leading == (kind == "toe leading")
        for frac in (0.3, 0.7, 0.98):
            c = _shin_point(q, P, 0, frac, -0.003)
            gen, fn = GC.shin_contact(q, dq, P, np.array([c[0]]), np.array([c[1]]), 0)
            if kind == "knee leading":
                assert c[0] > toe_position(q, P, 0)[0]
                # pushed back: a forward shift of the hip does negative work against it
                assert fn > 0 and gen[L.HIP_X] < 0
            else:
                assert c[0] < toe_position(q, P, 0)[0]
                assert fn == 0 and not gen.any()


def test_closed_form_toe_equals_generic_chain():
    """kinematics.toe (written out for speed) equals the generic rotating-vector chain."""
    from robustwalk.kinematics import detailed_point, toe

    P = L.pack(MabelParams())
    rng = np.random.default_rng(11)
    for _ in range(20):
        x = _flight_state(rng)
        q, dq = x[:L.N_DETAILED], x[L.N_DETAILED:2 * L.N_DETAILED]
        q[L.HIP_X] = rng.normal()
        for leg in range(2):
            ref = detailed_point(q, dq, P, leg, 2, 0.0, 0.5)
            for a, b in zip(toe(q, dq, P, leg), ref):
                np.testing.assert_allclose(a, b, rtol=1e-13, atol=1e-13)


def test_contact_rate_is_the_lugre_damping_on_the_toes_effective_mass():
    """The rate that sets the step's refinement (docs/model.md, "Stiff contacts"): for a toe
    pressed into flat ground, (sigma_h1 + alpha_h2) F_n / m_t with m_t the toe's horizontal
    effective mass 1/(J M^-1 J')_xx, here from numpy's inverse and a finite-difference Jacobian,
    the normal law (3.23) evaluated from Table 4.7; and a touchdown at several kN is refined."""
    from robustwalk.gait import load_gait
    from robustwalk.gait.start import detailed_start

    params = MabelParams()
    P = L.pack(params)
    det, _ = detailed_start(load_gait())
    x = det.x.copy()
    n = L.N_DETAILED
    x[n:2 * n] = 0.0  # at rest: the tangential term alone, no bristle or sqrt-damping terms
    xs, hs = np.array([-1e3]), np.array([0.0])
    q = x[:n]
    eps = 1e-7
    J = np.zeros((2, n))
    for j in range(n):
        dq = np.zeros(n)
        dq[j] = eps
        J[:, j] = (toe_position(q + dq, P, 0) - toe_position(q - dq, P, 0)) / (2 * eps)
    M, _ = mass_matrix_and_bias(q, np.zeros(n), P)
    inv_mass = np.linalg.inv(M)
    depth = -toe_position(q, P, 0)[1]
    assert depth > 0.0 and toe_position(q, P, 1)[1] > 0.0  # only the stance toe in the ground
    g = params.ground
    fn = g.stiffness * depth ** g.exponent
    tangential = (g.bristle_damping + g.viscous_coefficient) * fn * (J @ inv_mass @ J.T)[0, 0]
    normal = np.sqrt(g.exponent * g.stiffness * depth ** (g.exponent - 1) * (J @ inv_mass @ J.T)[1,
                                                                                                 1])
    normal += (
        depth**g.exponent
        * (g.damping_linear + g.damping_sqrt / (2 * np.sqrt(Dm.MIN_SQRT_RATE)))
        * (J @ inv_mass @ J.T)[1, 1]
    )
    assert Dm.contact_rate(x, P, xs, hs) == pytest.approx(max(tangential, normal), rel=1e-6)
    # pressed ten times deeper (several kN): the default step is divided
    x[L.HIP_Y] -= 9 * depth
    h = S.SimOptions().sample_period / S.SimOptions().substeps("detailed")
    assert Dm.contact_rate(x, P, xs, hs) * h > Dm.CONTACT_RATE_STEP


@pytest.mark.parametrize("leg", [0, 1])
def test_the_in_place_toe_contact_adds_exactly_the_jacobian_transpose_force(leg, P):
    """_add_toe_contact is toe_contact's force added through J' f, bit for bit (the full
    product's sums with their zero terms left out): a penetrating, sliding toe."""
    rng = np.random.default_rng(leg)
    xs, hs = np.array([-1e3]), np.array([0.0])
    for _ in range(10):
        q = rng.normal(scale=0.3, size=L.N_DETAILED)
        dq = rng.normal(size=L.N_DETAILED)
        q[L.HIP_Y] -= toe_position(q, P, leg)[1] + 0.002  # 2 mm into the ground
        f, dd, fn, J = GC.toe_contact(q, dq, 1e-4, P, xs, hs, leg)
        assert fn > 0.0
        gam = rng.normal(size=L.N_DETAILED)
        want = gam.copy()
        for j in range(L.N_DETAILED):
            want[j] += J[0, j] * f[0] + J[1, j] * f[1]
        fx, fy, dd2 = GC._add_toe_contact(q, dq, 1e-4, P, xs, hs, leg, gam)
        assert (fx, fy, dd2) == (f[0], f[1], dd)
        np.testing.assert_array_equal(gam, want)
