"""Rapid elevation of the swing leg, App. F (F.1)-(F.4): the modified swing leg-shape
constraint (``controllers.elevation``).

The expected numbers are derived here from the printed formulas with a Bernstein basis typed
out from (5.3) (``math.comb``), not from the package's Bezier code. Thesis coefficients
alpha_1..alpha_6 are a[0]..a[5].
"""

import json
import math
from pathlib import Path

import numpy as np
import pytest

from robustwalk.controllers import elevation as E
from robustwalk.controllers.outputs import ROW_MLS_SW

GAIT_FILE = Path(__file__).resolve().parents[1] / "robustwalk" / "data" / "gait.json"
G = 31.42  # gamma_LS->mLS, (2.4)


def bern(s):
    """The degree-5 Bernstein basis of (5.3) at s."""
    return np.array([math.comb(5, k) * s**k * (1.0 - s) ** (5 - k) for k in range(6)])


def dbern(s):
    """d/ds of the basis, term by term."""
    out = np.zeros(6)
    for k in range(6):
        t = 0.0
        if k > 0:
            t += k * s ** (k - 1) * (1.0 - s) ** (5 - k)
        if k < 5:
            t -= (5 - k) * s**k * (1.0 - s) ** (4 - k)
        out[k] = math.comb(5, k) * t
    return out


@pytest.fixture(scope="module")
def row():
    """The stored gait's swing leg-shape row (motor rad)."""
    return np.array(json.loads(GAIT_FILE.read_text())["alpha"][2], float)


OTHER_ROW = np.array([3.9, 5.1, 16.0, 21.0, 7.2, 4.4])  # a made-up row of the same kind
S0_F4 = [0.15, 0.2, 0.31, 0.45, 0.5, 0.5000001, 0.57, 0.66, 0.8, 0.93, 0.99]


def hand_c(a, s0, chi):
    """(F.1), (F.2), (F.4) by hand: c, the target chi'_qmLS and the modified row."""
    target = G * math.acos(math.cos(chi) - 0.15)
    b = bern(s0)
    if s0 > 0.5:
        h_hat = a[0] * b[0] + a[1] * b[1] + a[4] * b[4] + a[5] * b[5]
        h_one = b[2] + b[3]
        c = (target - h_hat) / h_one
        tilde = [a[0], a[1], c, c, a[4], a[5]]
    else:
        h_hat = a[0] * b[0] + a[4] * b[4] + a[5] * b[5]
        h_one = b[1] + b[2] + 0.6 * b[3]
        c = 30.0 if s0 < 0.15 else (target - h_hat) / h_one
        tilde = [a[0], c, c, 0.6 * c, a[4], a[5]]
    return c, target, np.array(tilde)


@pytest.mark.parametrize("s0", S0_F4)
@pytest.mark.parametrize("which", ["gait", "other"])
def test_value_at_s0_is_the_shortened_leg_target(row, s0, which):
    """(F.3): for s0 in [0.15, 1) the modified polynomial equals chi'_qmLS at s0, with
    chi' = arccos(cos chi - 0.15) (F.1) and chi'_qmLS = 31.42 chi' (F.2); c is (F.4)."""
    a = row if which == "gait" else OTHER_ROW
    chi = float(a @ bern(s0)) / G  # the default chi: the nominal leg shape at s0
    c, target, tilde = hand_c(a, s0, chi)
    e = E.elevation(a, s0)
    assert e.chi == pytest.approx(chi, abs=1e-14)
    assert e.target == pytest.approx(target, abs=1e-12)
    assert e.c == pytest.approx(c, rel=1e-12)
    assert np.allclose(e.alpha_tilde, tilde, rtol=1e-12, atol=1e-12)
    assert abs(float(e.alpha_tilde @ bern(s0)) - target) < 1e-12 * max(1.0, abs(c))
    assert not e.fixed_c and e.early == (s0 <= 0.5)
    # a measured chi other than the nominal one
    e2 = E.elevation(a, s0, chi=chi + 0.05)
    want = G * math.acos(math.cos(chi + 0.05) - 0.15)
    assert float(e2.alpha_tilde @ bern(s0)) == pytest.approx(want,
                                                             abs=1e-12 * max(1.0, abs(e2.c)))


@pytest.mark.parametrize("s0", S0_F4)
def test_the_leg_is_15_cm_shorter_at_s0(row, s0):
    """What (F.1) means: the virtual leg 2 l cos(q_LS) (l = 0.5 m) at s0 under the modified
    constraint is 0.15 m shorter than under the original (swing spring at rest)."""
    e = E.elevation(row, s0)
    length = lambda q_mls: 2 * 0.5 * math.cos(q_mls / G)  # noqa: E731
    assert length(row @ bern(s0)) - length(e.alpha_tilde @ bern(s0)) == pytest.approx(0.15,
                                                                                      abs=1e-12)


@pytest.mark.parametrize("s0", [0.0, 0.05, 0.12, 0.15, 0.3, 0.5, 0.51, 0.66, 0.9])
def test_joins_the_original_smoothly_at_the_end_of_the_step(row, s0):
    """a5, a6 are kept, so the value and slope at s = 1 are the original's, and so is the
    continuation past s = 1 (s_extend) the kernel adds."""
    e = E.elevation(row, s0)
    assert e.alpha_tilde[4:].tolist() == row[4:].tolist() and e.alpha_tilde[0] == row[0]
    assert float(e.alpha_tilde @ bern(1.0)) == pytest.approx(row[5], abs=1e-12)
    assert float(e.alpha_tilde @ dbern(1.0)) == pytest.approx(5 * (row[5] - row[4]), abs=1e-11)
    s = np.array([1.0, 1.05, 1.15, 1.2, 1.4])
    v, d = E.elevated_output(e.alpha_tilde, s, s_extend=1.2)
    v0, d0 = E.elevated_output(row, s, s_extend=1.2)
    assert np.allclose(v, v0, atol=1e-11) and np.allclose(d, d0, atol=1e-11)
    assert np.allclose(v[:4], row[5] + 5 * (row[5] - row[4]) * (s[:4] - 1.0), atol=1e-11)
    assert d[-1] == 0.0 and v[-1] == pytest.approx(v[3], abs=1e-12)


@pytest.mark.parametrize("s0", [0.2, 0.5, 0.66])
def test_the_reference_jumps_at_s0_by_the_repositioning(row, s0):
    """The join at s0 is a step of the reference, chi'_qmLS - h(s0, alpha) > 0 (the rapid
    repositioning of the motor), not a C1 joint; before s0 the original row governs."""
    e = E.elevation(row, s0)
    eps = 1e-9
    v, d = E.switched_output(e, [s0 - eps, s0, 0.5 * s0])
    chi = float(row @ bern(s0)) / G
    jump = G * (math.acos(math.cos(chi) - 0.15) - chi)
    assert v[1] - v[0] == pytest.approx(jump, abs=1e-6)
    assert jump > 8.0  # motor rad: 16 to 22 deg of leg shape on this gait
    assert v[2] == pytest.approx(float(row @ bern(0.5 * s0)), abs=1e-12)
    assert d[1] == pytest.approx(float(e.alpha_tilde @ dbern(s0)), abs=1e-10)


@pytest.mark.parametrize("s0", [0.51, 0.7])
def test_late_pattern_modifies_the_middle_two(row, s0):
    e = E.elevation(row, s0)
    t = e.alpha_tilde
    assert not e.early and t[2] == t[3] == e.c
    assert t[[0, 1, 4, 5]].tolist() == row[[0, 1, 4, 5]].tolist()


@pytest.mark.parametrize("s0", [0.15, 0.3, 0.5])
def test_early_pattern_sets_a2_a3_to_c_and_a4_to_0_6_c(row, s0):
    """s0 <= 0.5 (0.5 included, as printed): alpha~ = [a1, c, c, 0.6 c, a5, a6]."""
    e = E.elevation(row, s0)
    t = e.alpha_tilde
    assert e.early and t[1] == t[2] == e.c and t[3] == pytest.approx(0.6 * e.c, rel=1e-15)
    assert t[[0, 4, 5]].tolist() == row[[0, 4, 5]].tolist()


@pytest.mark.parametrize("s0", [0.0, 0.02, 0.1, 0.149999])
def test_c_is_30_below_0_15(row, s0):
    """s0 < 0.15: c = 30 (motor rad) in the s0 <= 0.5 pattern; (F.3) is then not imposed,
    the value at s0 is h(s0, alpha^) + 30 h(s0, 1^). s0 = 0 works (no division)."""
    e = E.elevation(row, s0)
    b = bern(s0)
    assert e.fixed_c and e.c == 30.0
    assert e.alpha_tilde.tolist() == [row[0], 30.0, 30.0, 18.0, row[4], row[5]]
    expected = row[0] * b[0] + row[4] * b[4] + row[5] * b[5] + 30.0 * (b[1] + b[2] + 0.6 * b[3])
    assert float(e.alpha_tilde @ b) == pytest.approx(expected, abs=1e-12)
    # c = 30 is on the scale (F.4) reaches at 0.15 on this gait (the unit reading: motor rad)
    assert 28.0 < E.elevation(row, 0.15).c < 33.0


def test_elevation_raises_the_knee_at_mid_swing(row):
    """Trip at s0 = 0.3: at mid-swing s = 0.5 the reference exceeds the original by
    (c - a2) 5/32 + (c - a3) 10/32 + (0.6 c - a4) 10/32 (the Bernstein weights at 1/2), with c
    from (F.4) by hand; on the stored gait that is 5.2 motor rad, 9.5 deg more leg shape
    (19 deg more knee bend)."""
    s0 = 0.3
    chi = float(row @ bern(s0)) / G
    target = G * math.acos(math.cos(chi) - 0.15)
    b = bern(s0)
    c = (target - (row[0] * b[0] + row[4] * b[4] + row[5] * b[5])) / (b[1] + b[2] + 0.6 * b[3])
    raise_mid = (c - row[1]) * 5 / 32 + (c - row[2]) * 10 / 32 + (0.6 * c - row[3]) * 10 / 32
    e = E.elevation(row, s0)
    v, _ = E.elevated_output(e.alpha_tilde, [0.5])
    assert v[0] - float(row @ bern(0.5)) == pytest.approx(raise_mid, abs=1e-12)
    assert 4.5 < raise_mid < 6.0
    assert math.degrees(raise_mid / G) > 8.0
    # the bend is raised up to s = 0.8; late in the step a4 = 0.6 c (15.7) is below the
    # original a4 (17.9), so the knee is then a little straighter than nominal (< 0.1 motor
    # rad, 0.2 deg of leg shape) before both end at a6
    s = np.linspace(s0, 0.8, 50)
    v, _ = E.elevated_output(e.alpha_tilde, s)
    v0, _ = E.elevated_output(row, s)
    assert np.all(v > v0)
    s = np.linspace(0.8, 1.0, 50)
    v, _ = E.elevated_output(e.alpha_tilde, s)
    v0, _ = E.elevated_output(row, s)
    assert np.all(v - v0 > -0.1)


@pytest.mark.parametrize("s0", [-0.01, 1.0, 1.2, float("nan"), float("inf"), "a", None])
def test_s0_outside_the_step_is_refused(row, s0):
    with pytest.raises(ValueError):
        E.elevation(row, s0)


@pytest.mark.parametrize("alpha", [np.zeros(5), np.zeros(7), np.zeros((4, 6)), np.zeros((1, 6)),
                                   [1.0, 2.0, float("nan"), 4.0, 5.0, 6.0]])
def test_a_row_that_is_not_six_numbers_is_refused(alpha):
    with pytest.raises(ValueError):
        E.elevation(alpha, 0.4)
    with pytest.raises(ValueError):
        E.elevated_output(alpha, [0.4])


def test_other_bad_inputs_are_refused(row):
    with pytest.raises(ValueError):
        E.elevation(row, 0.4, chi=math.pi)  # cos(pi) - 0.15 < -1: (F.1) has no solution
    with pytest.raises(ValueError):
        E.elevation(row, 0.4, chi=float("nan"))
    with pytest.raises(ValueError):
        E.elevated_output(row, [float("nan")])
    with pytest.raises(ValueError):
        E.elevated_output(row, [0.5], s_extend=0.9)


def test_row_index_is_the_swing_leg_shape_output():
    from robustwalk.controllers.outputs import OUTPUT_NAMES

    assert OUTPUT_NAMES[ROW_MLS_SW] == "q_mLS_sw"


def test_evaluator_matches_the_kernel_basis(row):
    """elevated_output on [0, 1] is b and b' of (5.3) (hand basis), clipped below 0."""
    e = E.elevation(row, 0.4)
    s = np.linspace(0.0, 1.0, 11)
    v, d = E.elevated_output(e.alpha_tilde, s)
    assert np.allclose(v, [e.alpha_tilde @ bern(x) for x in s], atol=1e-12)
    assert np.allclose(d, [e.alpha_tilde @ dbern(x) for x in s], atol=1e-10)
    v, d = E.elevated_output(e.alpha_tilde, [-0.2])
    assert v[0] == pytest.approx(row[0]) and d[0] == 0.0


# --- geometry: does the modified constraint clear the 10 cm obstacle? ------------------------

GEOMETRY_S0 = (0.1, 0.2, 0.3, 0.5, 0.66)


@pytest.fixture(scope="module")
def orbit():
    """The stored gait's periodic step on the design model (samples every 1 ms)."""
    from robustwalk.gait import load_gait, section

    gait = load_gait()
    _, tr = section.poincare(gait, section.section_of(gait.fixed_point), record=True)
    return gait, tr


def elevated_toe_heights(gait, tr, s0):
    """Kinematic check (``kinematics``): along the orbit from s0 on, the swing leg shape
    follows the modified constraint exactly (q_mLS_sw and q_LS_sw moved by h(s, alpha~) -
    h(s, alpha), swing spring at rest) while every other coordinate keeps its orbit value.
    Returns s0 as sampled, the nominal toe height at s0, the modified toe heights from s0 to
    the impact, the nominal ones, and the modified height where the toe passes the corner of
    a 10 cm riser met by the shin's front face at s0 (the shin point 0.10 m high)."""
    from robustwalk import kinematics as kin
    from robustwalk import layout as L
    from robustwalk.bezier import phase, theta_of
    from robustwalk.params import MabelParams

    P = L.pack(MabelParams(), "left")  # the recorded step is walked with leg 0 = left on stance
    sw = L.LEG_BLOCK
    s = np.array([phase(theta_of(q[L.LA], q[L.TORSO]), gait.theta_plus, gait.theta_minus)[0]
                  for q in tr.q])
    k0 = int(np.searchsorted(s, s0))
    e = E.elevation(gait.alpha[ROW_MLS_SW], s[k0])
    knee, toe0 = kin.knee(tr.q[k0], P, 1), kin.toe_position(tr.q[k0], P, 1)
    w = (0.10 - toe0[1]) / (knee[1] - toe0[1])
    x_corner = toe0[0] + w * (knee[0] - toe0[0])
    mod, nom, xs = [], [], []
    for k in range(k0, len(tr.q)):
        q = np.array(tr.q[k], float)
        nom.append(kin.toe_position(q, P, 1)[1])
        d = float((e.alpha_tilde - e.alpha) @ bern(s[k]))
        q[sw + L.MLS] += d
        q[sw + L.LS] += d / G
        p = kin.toe_position(q, P, 1)
        mod.append(p[1])
        xs.append(p[0])
    mod, xs = np.array(mod), np.array(xs)
    at_corner = mod[np.nonzero(xs >= x_corner)[0][0]]
    return s[k0], toe0[1], mod, np.array(nom), at_corner


@pytest.mark.slow
def test_elevated_swing_toe_clears_a_10_cm_obstacle(orbit):
    """The stored gait's swing toe peaks at 7.4 cm, below the 10 cm obstacle App. F designs
    for; with the modified constraint from an early trip at s0 (0.1 to 0.66) it peaks at 19 to
    26 cm and passes over the corner the shin met at 12 to 22 cm, then lands where the
    original does (a6 kept). Measured numbers: docs/controllers.md."""
    gait, tr = orbit
    for s0 in GEOMETRY_S0:
        s0k, toe0, mod, nom, at_corner = elevated_toe_heights(gait, tr, s0)
        assert toe0 < 0.10 and nom.max() < 0.08
        assert mod.max() > 0.18, (s0, mod.max())
        assert at_corner > 0.11, (s0, at_corner)
        assert mod[-1] == pytest.approx(nom[-1], abs=1e-9)
        if s0k >= 0.15:  # (F.3): at s0 the toe rises with the 15 cm shorter leg
            assert mod[0] - toe0 > 0.14
