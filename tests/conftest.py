"""Shared fixtures: an independent, plain-numpy reference model of MABEL's mechanics.

Everything here is typed from the thesis (Tables 4.2-4.5, (2.1)-(2.4)) and the geometric
conventions written in ``robustwalk.kinematics``'s docstring; nothing is imported from the
package except the coordinate index constants of ``robustwalk.layout`` (which only say where a
coordinate sits in a vector). The tests compare the package's compiled model against it.

Conventions (restated from the kinematics docstring, to be checked, not imported):

* x forward, y up; a link at absolute angle phi has its axis along u(phi) = (-sin phi, cos phi)
  and its frame x-axis along e(phi) = (cos phi, sin phi); a centre of mass [r_x, r_y] of
  Table 4.5 sits at origin + r_x e(phi) + r_y u(phi).
* absolute angles: torso q_T; thigh q_T + q_LA + q_LS; shin q_T + q_LA - q_LS ((2.1)-(2.2));
  C_Spring q_T + pi + 2 q_LS (about the hip); C_Shin turns with the shin, about the hip.
* the shin's origin is the knee, hip + l_th u(phi_thigh); the toe is knee + l_sh u(phi_shin).
* rotors and pulleys turn about axes fixed in the torso: absolute rate dq_m + dq_T. The lumped
  inertia of each motor path is J_exp,3 / alpha_torque (Tables 4.3, 4.4, (4.5)), the spring
  pulley is J_Bsp of Table 4.2.
* boom (planar approximation): a point mass I_boom / R^2 at the hip for kinetic energy, the
  weight of m_boom r_com / R at the hip for potential energy.

Velocities are computed by complex-step differentiation, v = Im p(q + i h dq) / h, which is
exact to rounding for analytic position functions (no subtraction error).
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from robustwalk import layout as L

G = 9.81
# Table 4.5: mass (kg), r_x, r_y (m), inertia about the joint (kg m^2).
LINKS = {
    "torso": (40.8953, 0.01229, 0.18337, 2.3727),
    "thigh": (3.2818, 0.0003110, 0.1978, 0.1986),
    "shin": (1.5007, 0.0009671, 0.1570, 0.08813),
    "C_Spring": (1.8987, 0.0009406, 0.1181, 0.04377),
    "C_Shin": (1.6987, 0.0004345, 0.08684, 0.03223),
}
L_THIGH = L_SHIN = 0.5
BOOM_MASS, BOOM_RCOM, BOOM_INERTIA, BOOM_R = 7.2575, 1.48494153, 20.4951, 2.25
# Table 4.3 J_exp,3 (mLS_L printed 1.112e-4: read as 1.112e-3) and Table 4.4 alpha_torque.
J_EXP3 = {"left": {"mLS": 1.112e-3, "mLA": 7.436e-4}, "right": {"mLS": 1.431e-3, "mLA": 7.328e-4}}
ALPHA_TORQUE = {"left": {"mLS": 0.995, "mLA": 1.332}, "right": {"mLS": 1.287, "mLA": 1.269}}
J_BSP = 1.8686e-3  # Table 4.2
GAMMA_LS_MLS, GAMMA_LA_MLA, GAMMA_LS_BSP = 31.42, -23.53, 5.18  # (2.3), (2.4)
K_B = {"left": 115.1, "right": 111.7}  # Fig. 4.13

BOOM_HIP_MASS = BOOM_INERTIA / BOOM_R**2
BOOM_HIP_WEIGHT = BOOM_MASS * BOOM_RCOM / BOOM_R
ROBOT_MASS = 40.8953 + 2 * (3.2818 + 1.5007 + 1.8987 + 1.6987)  # 57.66 kg


def u(phi):
    return np.array([-np.sin(phi), np.cos(phi)])


def e(phi):
    return np.array([np.cos(phi), np.sin(phi)])


def i_com(name):
    m, rx, ry, i_joint = LINKS[name]
    return i_joint - m * (rx * rx + ry * ry)


def _at(origin, phi, name):
    _, rx, ry, _ = LINKS[name]
    return origin + rx * e(phi) + ry * u(phi)


def bodies(q):
    """[(name, mass, I_com, com position, absolute angle)] of the nine links, detailed
    coordinates (3.14): torso, then per leg block thigh, shin, C_Spring, C_Shin."""
    hip = np.array([q[L.HIP_X], q[L.HIP_Y]])
    qt = q[L.TORSO]
    out = [("torso", LINKS["torso"][0], i_com("torso"), _at(hip, qt, "torso"), qt)]
    for k in range(2):
        b = L.LEG_BLOCK * k
        la, ls = q[b + L.LA], q[b + L.LS]
        ph_th = qt + la + ls
        ph_sh = qt + la - ls
        ph_csp = qt + math.pi + 2.0 * ls
        knee = hip + L_THIGH * u(ph_th)
        for name, origin, phi in (("thigh", hip, ph_th), ("shin", knee, ph_sh),
                                  ("C_Spring", hip, ph_csp), ("C_Shin", hip, ph_sh)):
            out.append((name, LINKS[name][0], i_com(name), _at(origin, phi, name), phi))
    return out


def toe(q, k):
    """Toe of leg block k: hip + l_th u(phi_thigh) + l_sh u(phi_shin)."""
    b = L.LEG_BLOCK * k
    hip = np.array([q[L.HIP_X], q[L.HIP_Y]])
    qt = q[L.TORSO]
    return (hip + L_THIGH * u(qt + q[b + L.LA] + q[b + L.LS])
            + L_SHIN * u(qt + q[b + L.LA] - q[b + L.LS]))


def rotor_inertias(sides=("left", "right")):
    """[(coordinate index, J)] of the six rotating transmission inertias."""
    out = []
    for k, side in enumerate(sides):
        b = L.LEG_BLOCK * k
        out.append((b + L.MLA, J_EXP3[side]["mLA"] / ALPHA_TORQUE[side]["mLA"]))
        out.append((b + L.MLS, J_EXP3[side]["mLS"] / ALPHA_TORQUE[side]["mLS"]))
        out.append((b + L.BSP, J_BSP))
    return out


CSTEP = 1e-30


def velocities(f, q, dq):
    """d/dt f(q(t)) along dq by complex step."""
    return np.imag(f(np.asarray(q, complex) + 1j * CSTEP * np.asarray(dq, float))) / CSTEP


def body_states(q, dq):
    """[(name, m, I_com, r, v, omega)] with v, omega by complex step."""
    qc = np.asarray(q, complex) + 1j * CSTEP * np.asarray(dq, float)
    out = []
    for name, m, I, r, phi in bodies(qc):
        out.append((name, m, I, np.real(r), np.imag(r) / CSTEP, np.imag(phi) / CSTEP))
    return out


def kinetic_energy(q, dq, sides=("left", "right")):
    """(3.3) summed body by body: links, transmission, boom."""
    K = 0.0
    for _, m, I, _, v, w in body_states(q, dq):
        K += 0.5 * m * (v @ v) + 0.5 * I * w * w
    for idx, J in rotor_inertias(sides):
        K += 0.5 * J * (dq[idx] + dq[L.TORSO]) ** 2
    K += 0.5 * BOOM_HIP_MASS * (dq[L.HIP_X] ** 2 + dq[L.HIP_Y] ** 2)
    return K


def potential_energy(q):
    """(3.4): link weights plus the boom's share at the hip (complex-safe)."""
    V = sum(m * G * r[1] for _, m, _, r, _ in bodies(q))
    return V + BOOM_HIP_WEIGHT * G * q[L.HIP_Y]


def mass_matrix(q, sides=("left", "right"), n=L.N_DETAILED, ke=None):
    """Hessian of the kinetic energy in dq by the polarization identity, exact for a
    quadratic form: D_ii = 2 K(e_i), D_ij = K(e_i + e_j) - K(e_i) - K(e_j)."""
    ke = ke or (lambda qq, v: kinetic_energy(qq, v, sides))
    I = np.eye(n)
    k1 = np.array([ke(q, I[i]) for i in range(n)])
    D = np.diag(2.0 * k1)
    for i in range(n):
        for j in range(i + 1, n):
            D[i, j] = D[j, i] = ke(q, I[i] + I[j]) - k1[i] - k1[j]
    return D


def momenta(q, dq, point, sides=("left", "right")):
    """Linear momentum (2) and angular momentum about ``point`` (z) of links, rotors and the
    boom's equivalent point mass at the hip."""
    p = np.zeros(2)
    H = 0.0
    cross = lambda a, b: a[0] * b[1] - a[1] * b[0]
    for _, m, I, r, v, w in body_states(q, dq):
        p += m * v
        H += m * cross(r - point, v) + I * w
    for idx, J in rotor_inertias(sides):
        H += J * (dq[idx] + dq[L.TORSO])
    hip = np.array([q[L.HIP_X], q[L.HIP_Y]])
    vh = np.array([dq[L.HIP_X], dq[L.HIP_Y]])
    p += BOOM_HIP_MASS * vh
    H += BOOM_HIP_MASS * cross(hip - point, vh)
    return p, H


def design_to_detailed(qs, anchor):
    """(3.28) written out: the detailed coordinates (3.27) of a design configuration whose
    stance toe (leg block 0) is at ``anchor``. Complex-safe."""
    qs = np.asarray(qs)
    q = np.zeros(L.N_DETAILED, dtype=qs.dtype)
    st, sw = 0, L.LEG_BLOCK
    q[st + L.LA] = qs[L.S_LA_ST]
    q[st + L.MLA] = GAMMA_LA_MLA * qs[L.S_LA_ST]
    q[st + L.MLS] = qs[L.S_MLS_ST]
    q[st + L.BSP] = qs[L.S_BSP_ST]
    q[st + L.LS] = qs[L.S_MLS_ST] / GAMMA_LS_MLS + qs[L.S_BSP_ST] / GAMMA_LS_BSP
    q[sw + L.LA] = qs[L.S_LA_SW]
    q[sw + L.MLA] = GAMMA_LA_MLA * qs[L.S_LA_SW]
    q[sw + L.MLS] = qs[L.S_MLS_SW]
    q[sw + L.BSP] = 0.0
    q[sw + L.LS] = qs[L.S_MLS_SW] / GAMMA_LS_MLS
    q[L.TORSO] = qs[L.S_T]
    rel = toe(q, 0)  # hip at the origin so far
    q[L.HIP_X] = anchor[0] - rel[0]
    q[L.HIP_Y] = anchor[1] - rel[1]
    return q


def design_gravity(qs, anchor=(0.0, 0.0)):
    """G_s = dV/dq_s of the pinned-toe design model, by complex step through (3.28)."""
    qs = np.asarray(qs, float)
    return np.array([np.imag(potential_energy(design_to_detailed(qs + 1j * CSTEP * d, anchor)))
                     / CSTEP for d in np.eye(qs.shape[0])])


def design_kinetic_energy(qs, dqs, anchor=(0.0, 0.0), sides=("left", "right")):
    """Kinetic energy of the pinned-toe design model: the detailed KE along (3.28)."""
    q = design_to_detailed(np.asarray(qs, float), anchor)
    dq = velocities(lambda z: design_to_detailed(z, anchor), qs, dqs)
    return kinetic_energy(q, dq, sides)


@pytest.fixture(scope="session")
def ref():
    """The independent reference model as a namespace of functions and constants."""
    return SimpleNamespace(**{k: v for k, v in globals().items()
                              if not k.startswith("_") and k not in ("pytest", "SimpleNamespace")})


@pytest.fixture(scope="session")
def params():
    from robustwalk.params import MabelParams
    return MabelParams()


@pytest.fixture(scope="session")
def P(params):
    """Packed parameters, leg block 0 = left."""
    return L.pack(params, "left")


@pytest.fixture(scope="session")
def zero_gain():
    """The shipped outer-loop design with K = 0: the section is read, u is always 0."""
    import numpy as np

    from robustwalk.controllers.outer_design import OuterDesign

    record = dict(OuterDesign.load().record)
    record["K"] = np.zeros_like(np.asarray(record["K"], float)).tolist()
    return OuterDesign.from_record(record)


def _study_summary(counts_by_controller: dict) -> dict:
    from studies.statistics import wilson_interval

    out = {}
    for name, (runs, fb, tr, sl, other) in counts_by_controller.items():
        fails = fb + tr + sl + other
        counts = {"runs": runs, "completed": runs - fails, "failures": fails,
                  "falling_back": fb, "tripping": tr, "slipping": sl, "other": other,
                  "stalled": 0, "numerical": 0}
        out[name] = {"failure_rate": fails / runs, "falling_back": fb / runs,
                     "tripping": tr / runs, "slipping": sl / runs, "other": other / runs,
                     "ci95": {"failure_rate": wilson_interval(fails, runs)}, "counts": counts}
    return {"controllers": out, "terrains": [f"random:{i}" for i in range(
        max(c[0] for c in counts_by_controller.values()))], "model": "detailed"}


@pytest.fixture(scope="session")
def study_summary():
    """A maker of ``studies.random_terrain`` summaries for the figures:
    ``study_summary({name: (runs, falling back, tripping, slipping, other)})``."""
    return _study_summary
