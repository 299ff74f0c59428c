"""The 13-coordinate Lagrangian (3.14)-(3.15) against an independently summed one.

The reference kinetic and potential energies are written body by body in ``conftest.py`` from
Table 4.5 and the geometric conventions; here we check that the compiled D(q), C(q,dq)dq + G(q)
and V(q) are those of that Lagrangian, and that free motion conserves energy.
"""

from __future__ import annotations

import numpy as np
import pytest

from robustwalk import layout as L
from robustwalk.models import rigid_body as rb


def random_configuration(rng, consistent=True):
    """q_LA in pi +/- 0.6, q_LS in 0.05..0.6, q_T in +/- 0.4, hip anywhere; motor angles
    from (2.3)-(2.4) (``consistent``) or random, spring pulley in -0.05..0.15."""
    q = np.zeros(L.N_DETAILED)
    for k in range(2):
        b = L.LEG_BLOCK * k
        q[b + L.LA] = np.pi + rng.uniform(-0.6, 0.6)
        q[b + L.LS] = rng.uniform(0.05, 0.6)
        q[b + L.BSP] = rng.uniform(-0.05, 0.15)
        if consistent:
            q[b + L.MLA] = -23.53 * q[b + L.LA]
            q[b + L.MLS] = 31.42 * (q[b + L.LS] - q[b + L.BSP] / 5.18)
        else:
            q[b + L.MLA] = rng.uniform(-100, 100)
            q[b + L.MLS] = rng.uniform(-30, 30)
    q[L.TORSO] = rng.uniform(-0.4, 0.4)
    q[L.HIP_X] = rng.uniform(-5, 5)
    q[L.HIP_Y] = rng.uniform(-1, 2)
    return q


CONFIGS = [(seed, consistent) for seed in range(4) for consistent in (True, False)]


@pytest.mark.parametrize("seed,consistent", CONFIGS)
def test_mass_matrix_spd_and_equals_hessian_of_independent_kinetic_energy(ref, P, seed, consistent):
    """D is symmetric positive definite and equals the Hessian in dq of the body-by-body
    kinetic energy; dq' D dq / 2 equals that energy for random dq."""
    rng = np.random.default_rng(100 + seed)
    q = random_configuration(rng, consistent)
    D, _ = rb.mass_matrix_and_bias(q, np.zeros(L.N_DETAILED), P)
    assert np.allclose(D, D.T, rtol=0, atol=1e-12)
    w = np.linalg.eigvalsh(D)
    assert w.min() > 0.0
    # The smallest inertia anywhere is a rotor/pulley (~1e-3 kg m^2): D must not be nearly singular.
    assert w.min() > 1e-4
    D_ref = ref.mass_matrix(q)
    assert np.allclose(D, D_ref, rtol=1e-10, atol=1e-12 * np.abs(D_ref).max())
    for _ in range(5):
        dq = rng.normal(size=L.N_DETAILED) * rng.uniform(0.1, 5.0)
        K_ref = ref.kinetic_energy(q, dq)
        assert 0.5 * dq @ D @ dq == pytest.approx(K_ref, rel=1e-11)
        assert rb.kinetic_energy(q, dq, P) == pytest.approx(K_ref, rel=1e-11)


def test_mass_matrix_rigid_translation_and_rotor_entries(P):
    """Physical sums the Hessian must show: translating the whole robot moves 57.66 kg of links
    plus the boom's I/R^2 = 20.4951/2.25^2 kg; a motor coordinate alone moves only its lumped
    rotor inertia (J_exp,3/alpha_torque); the spring pulley alone is J_Bsp = 1.8686e-3."""
    rng = np.random.default_rng(7)
    q = random_configuration(rng)
    D, _ = rb.mass_matrix_and_bias(q, np.zeros(L.N_DETAILED), P)
    m_total = 40.8953 + 2 * (3.2818 + 1.5007 + 1.8987 + 1.6987) + 20.4951 / 2.25**2
    assert D[L.HIP_X, L.HIP_X] == pytest.approx(m_total, rel=1e-12)
    assert D[L.HIP_Y, L.HIP_Y] == pytest.approx(m_total, rel=1e-12)
    assert D[L.HIP_X, L.HIP_Y] == pytest.approx(0.0, abs=1e-12)
    assert D[L.MLS, L.MLS] == pytest.approx(1.112e-3 / 0.995, rel=1e-12)  # left leg-shape
    assert D[L.MLA, L.MLA] == pytest.approx(7.436e-4 / 1.332, rel=1e-12)
    assert D[5 + L.MLS, 5 + L.MLS] == pytest.approx(1.431e-3 / 1.287, rel=1e-12)  # right
    assert D[5 + L.MLA, 5 + L.MLA] == pytest.approx(7.328e-4 / 1.269, rel=1e-12)
    assert D[L.BSP, L.BSP] == pytest.approx(1.8686e-3, rel=1e-12)
    # Motors of one leg are not coupled to each other's coordinates nor to the links directly.
    assert D[L.MLS, L.LS] == 0.0 and D[L.MLA, L.LA] == 0.0 and D[L.MLS, L.MLA] == 0.0


@pytest.mark.parametrize("seed", range(3))
def test_potential_energy_and_gravity_vector(ref, P, seed):
    """V(q) equals the independently summed weights (links + boom share), and G(q) = dV/dq
    (h at zero velocity against central differences of V)."""
    rng = np.random.default_rng(200 + seed)
    q = random_configuration(rng, consistent=bool(seed % 2))
    assert rb.potential_energy(q, P) == pytest.approx(ref.potential_energy(q), rel=1e-12, abs=1e-9)
    _, G = rb.mass_matrix_and_bias(q, np.zeros(L.N_DETAILED), P)
    eps = 1e-6
    G_fd = np.array([(rb.potential_energy(q + eps * d, P) - rb.potential_energy(q - eps * d, P))
                     / (2 * eps) for d in np.eye(L.N_DETAILED)])
    assert np.allclose(G, G_fd, rtol=1e-7, atol=1e-6)
    # Total weight on the hip's vertical coordinate: (57.66 + m_boom r_c / R) g.
    assert G[L.HIP_Y] == pytest.approx(9.81 * (ref.ROBOT_MASS + 7.2575 * 1.48494153 / 2.25),
                                       rel=1e-12)
    assert G[L.HIP_X] == 0.0


@pytest.mark.parametrize("seed", range(3))
def test_bias_satisfies_lagranges_equations(ref, P, seed):
    """Lagrange: d/dt dK/d(dq) - dK/dq + dV/dq = D qdd + (dD/dt dq - dK/dq) + G, so the
    velocity part of the bias must be h(q,dq) - G(q) = dD/dt dq - dK/dq. Both terms are built
    from the independent reference KE: dD/dt dq by central differences of D_ref along dq,
    dK/dq by central differences of K_ref."""
    rng = np.random.default_rng(300 + seed)
    q = random_configuration(rng, consistent=seed != 1)
    dq = rng.normal(size=L.N_DETAILED) * 2.0
    _, h = rb.mass_matrix_and_bias(q, dq, P)
    _, G = rb.mass_matrix_and_bias(q, np.zeros(L.N_DETAILED), P)
    eps = 1e-5
    Ddot_dq = (ref.mass_matrix(q + eps * dq) - ref.mass_matrix(q - eps * dq)) @ dq / (2 * eps)
    dK_dq = np.array([(ref.kinetic_energy(q + eps * d, dq) - ref.kinetic_energy(q - eps * d, dq))
                      / (2 * eps) for d in np.eye(L.N_DETAILED)])
    expected = Ddot_dq - dK_dq
    assert np.abs(expected).max() > 1.0  # a real test: velocity terms are not negligible here
    assert np.allclose(h - G, expected, rtol=1e-6, atol=1e-6 * np.abs(expected).max())


def _free_flight_rhs(x, P):
    n = L.N_DETAILED
    D, h = rb.mass_matrix_and_bias(x[:n], x[n:], P)
    return np.concatenate([x[n:], np.linalg.solve(D, -h)])


def test_free_flight_conserves_energy(ref, P):
    """The whole robot in the air with every force off (no cables, springs, friction, motors,
    ground): D qdd + h = 0 is conservative, so K + V is constant. RK4 at 0.5 ms over 1 s,
    arbitrary initial velocities, gravity on. The energy is measured with the independent
    reference K and V, so a bias that is not that Lagrangian's would show as drift."""
    rng = np.random.default_rng(11)
    q = random_configuration(rng)
    q[L.HIP_Y] = 5.0
    dq = rng.normal(size=L.N_DETAILED) * np.r_[[3.0, 30.0, 3.0, 30.0, 2.0] * 2, 2.0, 1.0, 1.0]
    x = np.concatenate([q, dq])
    n = L.N_DETAILED
    energy = lambda x: ref.kinetic_energy(x[:n], x[n:]) + ref.potential_energy(x[:n])
    E0 = energy(x)
    K0 = ref.kinetic_energy(q, dq)
    dt = 5e-4
    worst = 0.0
    k_max = K0
    for step in range(2000):
        k1 = _free_flight_rhs(x, P)
        k2 = _free_flight_rhs(x + 0.5 * dt * k1, P)
        k3 = _free_flight_rhs(x + 0.5 * dt * k2, P)
        k4 = _free_flight_rhs(x + dt * k3, P)
        x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        if step % 50 == 49:
            worst = max(worst, abs(energy(x) - E0))
            k_max = max(k_max, ref.kinetic_energy(x[:n], x[n:]))
    # The robot falls ~5 m: energy really moves between K and V ...
    assert abs(ref.kinetic_energy(x[:n], x[n:]) - K0) > 0.1 * abs(K0)
    # ... and the total is conserved to 1e-6 relative (to the largest kinetic energy; V has an
    # arbitrary zero, so it is no scale).
    assert worst < 1e-6 * k_max
