"""Parameters: every number of the thesis tables is listed by the CLI with unit and source.

The expected values below are typed from the thesis (Tables 4.2-4.7, Fig. 4.13, (2.3)-(2.4),
(4.19), Secs. 2.3-2.4), not imported from the package.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys

import pytest

from robustwalk.params import MabelParams, parameter_table

# Table 4.2 (kg m^2).
TABLE_4_2 = {
    "J_mLS": 9.0144e-4, "J_mLA": 4.4928e-4, "J_Ath": 1.6680e-3, "J_Bth": 2.2181e-3,
    "J_Dth": 1.0826e-3, "J_Ash": 1.6974e-3, "J_Bsh": 2.2181e-3, "J_Dsh": 2.0542e-3,
    "J_Asp": 2.3464e-3, "J_Bsp": 1.8686e-3, "J_Dsp": 1.9313e-3, "J_mLSsd": 2.7117e-3,
    "J_mLAsd": 1.0950e-3,
}
# Table 4.4, columns mLS_L, mLA_L, mLS_R, mLA_R.
TABLE_4_4 = {
    "J_rotor_man": (8.755e-4, 4.880e-4, 8.755e-4, 4.880e-4),
    "K_T_man": (1.516, 0.577, 1.516, 0.577),
    "alpha_rotor": (0.934, 0.741, 0.930, 0.763),
    "alpha_torque": (0.995, 1.332, 1.287, 1.269),
    "b_transmission": (-0.1076, -0.04652, 0.02995, -0.001672),
}
# Table 4.6.
TABLE_4_6 = {"mu": (9.844e-3, 4.316e-3, 9.027e-3, 4.615e-3),
             "b_leg": (-8.417e-3, 2.597e-2, -1.446e-2, -2.461e-3)}
MOTORS = ("mLS_L", "mLA_L", "mLS_R", "mLA_R")
# Table 4.5: mass, r_x, r_y, I about the joint (and length).
TABLE_4_5 = {
    "C_Spring": (1.8987, 0.0009406, 0.1181, 0.04377),
    "torso": (40.8953, 0.01229, 0.18337, 2.3727),
    "C_Shin": (1.6987, 0.0004345, 0.08684, 0.03223),
    "thigh": (3.2818, 0.0003110, 0.1978, 0.1986),
    "shin": (1.5007, 0.0009671, 0.1570, 0.08813),
    "boom": (7.2575, 0.0, 1.48494153, 20.4951),
}
# Table 4.7.
TABLE_4_7 = {
    "Kd_B": 1.5, "K_vd1": 1000.0, "K_d1": 100.0, "K_vd2": 50.0,
    "K_C_mLS_L": 2.9565, "K_C_mLA_L": 3.5000, "K_C_mLS_R": 2.9565,
    "Kd_C_mLS_L": 0.0402, "Kd_C_mLA_L": 0.0889, "Kd_C_mLS_R": 0.0804,
    "lambda_v_a": 3.0e6, "lambda_v_b": 4.5e6, "ground_exponent_n": 1.5,
    "ground_stiffness_k": 4.38e7, "sigma_h0": 260.0, "sigma_h1": 2.25, "alpha_h0": 1.71,
    "alpha_h2": 0.54,
}
# Table 4.3: J_exp,1..3 (kg m^2) and mu_exp,1..3 (N m s/rad). mLS_L's J_exp,3 is printed
# 1.112e-4, below its own J_exp,1 although the third experiment drives the most pulleys (and
# the right side reads 1.431e-3): read as 1.112e-3, and the source must say so.
TABLE_4_3 = {
    "mLS_L": ((8.819e-4, 1.099e-3, 1.112e-3), (5.655e-3, 6.518e-3, 7.142e-3)),
    "mLA_L": ((5.514e-4, 7.223e-4, 7.436e-4), (2.332e-3, 4.365e-3, 3.858e-3)),
    "mLS_R": ((1.104e-3, 1.360e-3, 1.431e-3), (6.545e-3, 9.811e-3, 9.879e-3)),
    "mLA_R": ((5.217e-4, 6.900e-4, 7.328e-4), (1.718e-3, 4.048e-3, 4.703e-3)),
}
# J_exp,3 only where the lumped inertia uses it (mLS_L typo 1.112e-4 -> 1.112e-3).
J_EXP3 = {"mLS_L": 1.112e-3, "mLA_L": 7.436e-4, "mLS_R": 1.431e-3, "mLA_R": 7.328e-4}
# Sec. 2.3 encoder resolutions, deg/count as printed, with the counts per revolution printed
# next to them. The boom-pitch value is printed 0.09988, but its own count (2048 x 17.6 =
# 36,044.8 per revolution) gives 360/36044.8 = 0.009988 deg/count: a misprint by a factor of
# ten; the count is the primary number, so 0.009988 is expected.
ENCODERS_DEG = {"encoder_joint": 0.1758, "encoder_thigh": 0.008878, "encoder_torso": 0.05859,
                "encoder_boom_pitch": 0.09988 / 10, "encoder_tower": 0.001216}
ENCODER_COUNTS = {"encoder_joint": 2048, "encoder_thigh": 40550.4, "encoder_torso": 6144,
                  "encoder_boom_pitch": 36044.8, "encoder_tower": 295948}


@pytest.fixture(scope="module")
def cli_rows():
    proc = subprocess.run([sys.executable, "-m", "robustwalk.params", "--json"],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    data = json.loads(proc.stdout)
    rows = data["parameters"]
    names = [r["name"] for r in rows]
    assert len(names) == len(set(names)), "parameter names must be unique"
    return {r["name"]: r for r in rows}


def _value(rows, name):
    assert name in rows, f"{name} missing from the parameter listing"
    return rows[name]["value"]


def test_every_entry_has_name_value_unit_source(cli_rows):
    for name, r in cli_rows.items():
        assert set(r) >= {"name", "value", "unit", "source"}
        assert isinstance(r["value"], (int, float)) and math.isfinite(r["value"]), name
        assert r["unit"], name
        assert r["source"], name


def test_table_4_2_pulley_inertias(cli_rows):
    for name, value in TABLE_4_2.items():
        assert _value(cli_rows, name) == pytest.approx(value, rel=1e-12)
        assert "4.2" in cli_rows[name]["source"]


def test_table_4_3_transmission_experiments(cli_rows):
    for motor, (js, mus) in TABLE_4_3.items():
        for i, (j, mu) in enumerate(zip(js, mus), start=1):
            assert _value(cli_rows, f"J_exp{i}_{motor}") == pytest.approx(j, rel=1e-12)
            assert _value(cli_rows, f"mu_exp{i}_{motor}") == pytest.approx(mu, rel=1e-12)
    assert "typo" in cli_rows["J_exp3_mLS_L"]["source"]


def test_table_4_4_motor_constants_and_corrected_values(cli_rows):
    """Table 4.4, and alpha_rotor J_rotor,man (4.3), alpha_torque K_T,man (Sec. 4.4.2)."""
    for field, values in TABLE_4_4.items():
        for motor, v in zip(MOTORS, values):
            assert _value(cli_rows, f"{field}_{motor}") == pytest.approx(v, rel=1e-12)
    for i, motor in enumerate(MOTORS):
        a_rot, a_tq = TABLE_4_4["alpha_rotor"][i], TABLE_4_4["alpha_torque"][i]
        assert _value(cli_rows, f"J_rotor_{motor}") == pytest.approx(
            a_rot * TABLE_4_4["J_rotor_man"][i], rel=1e-12)
        assert _value(cli_rows, f"K_T_{motor}") == pytest.approx(
            a_tq * TABLE_4_4["K_T_man"][i], rel=1e-12)
        assert _value(cli_rows, f"J_lumped_{motor}") == pytest.approx(J_EXP3[motor] / a_tq,
                                                                      rel=1e-12)
    # the corrected rotor inertias quoted in Sec. 4.4.2: leg-shape within 7% of the
    # manufacturer's, leg-angle about 25% less
    assert _value(cli_rows, "J_rotor_mLS_L") == pytest.approx(8.177e-4, rel=1e-3)
    assert _value(cli_rows, "J_rotor_mLA_R") == pytest.approx(3.723e-4, rel=1e-3)


def test_table_4_5_links(cli_rows):
    for link, (m, rx, ry, inertia) in TABLE_4_5.items():
        suffixes = ("",) if link in ("torso", "boom") else ("_L", "_R")
        for s in suffixes:
            key = link + s
            assert _value(cli_rows, f"m_{key}") == pytest.approx(m, rel=1e-12)
            assert _value(cli_rows, f"rx_{key}") == pytest.approx(rx, rel=1e-12, abs=1e-15)
            assert _value(cli_rows, f"ry_{key}") == pytest.approx(ry, rel=1e-12)
            assert _value(cli_rows, f"I_{key}") == pytest.approx(inertia, rel=1e-12)
            assert cli_rows[f"m_{key}"]["unit"] == "kg"
    for s in ("_L", "_R"):
        assert _value(cli_rows, f"length_thigh{s}") == 0.5
        assert _value(cli_rows, f"length_shin{s}") == 0.5
    assert _value(cli_rows, "boom_length") == 2.25


def test_table_4_6_friction_and_bias(cli_rows):
    for field, values in TABLE_4_6.items():
        for motor, v in zip(MOTORS, values):
            assert _value(cli_rows, f"{field}_{motor}") == pytest.approx(v, rel=1e-12)
            assert "4.6" in cli_rows[f"{field}_{motor}"]["source"]


def test_table_4_7_spring_cable_ground(cli_rows):
    for name, value in TABLE_4_7.items():
        assert _value(cli_rows, name) == pytest.approx(value, rel=1e-12)
        assert "4.7" in cli_rows[name]["source"]


def test_fig_4_13_springs_and_gear_ratios(cli_rows):
    assert _value(cli_rows, "K_B_L") == pytest.approx(115.1)
    assert _value(cli_rows, "spring_preload_L") == pytest.approx(2.214)
    assert _value(cli_rows, "K_B_R") == pytest.approx(111.7)
    assert _value(cli_rows, "spring_preload_R") == pytest.approx(5.377)
    assert _value(cli_rows, "gamma_LS_to_mLS") == pytest.approx(31.42)
    assert _value(cli_rows, "gamma_LA_to_mLA") == pytest.approx(-23.53)
    assert _value(cli_rows, "gamma_LS_to_Bsp") == pytest.approx(5.18)
    assert _value(cli_rows, "spring_differential_ratio") == pytest.approx(2.59)
    # (4.19)-(4.20): the C_Spring-to-B_Spring torque ratio times 2 (4.17) is the LS->Bsp ratio
    assert 2 * _value(cli_rows, "spring_differential_ratio") == pytest.approx(
        _value(cli_rows, "gamma_LS_to_Bsp"))


def test_encoders_and_sample_period(cli_rows):
    """Sec. 2.3 prints deg/count to four significant digits; the 1 ms period is Sec. 2.4."""
    for name, deg in ENCODERS_DEG.items():
        assert cli_rows[name]["unit"] == "rad/count"
        got = math.degrees(_value(cli_rows, name))
        assert got == pytest.approx(deg, rel=6e-4), name  # half a unit in the 4th digit
        assert got == pytest.approx(360.0 / ENCODER_COUNTS[name], rel=1e-12), name
    assert _value(cli_rows, "sample_period") == pytest.approx(1e-3, rel=1e-12)
    assert cli_rows["sample_period"]["unit"] == "s"


def test_bad_flag_exits_2():
    proc = subprocess.run([sys.executable, "-m", "robustwalk.params", "--no-such-flag"],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert proc.stderr.strip() and len(proc.stderr.strip().splitlines()) == 1
    assert proc.stdout == ""


def test_json_to_file(tmp_path):
    out = tmp_path / "params.json"
    proc = subprocess.run([sys.executable, "-m", "robustwalk.params", "--json", str(out)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    rows = json.loads(out.read_text())["parameters"]
    assert {r["name"]: r["value"] for r in rows}["K_vd1"] == 1000.0


def test_robot_mass_and_boom():
    p = MabelParams()
    assert p.robot_mass == pytest.approx(57.66, abs=5e-3)
    assert p.robot_mass == pytest.approx(40.8953 + 2 * (1.8987 + 1.6987 + 3.2818 + 1.5007),
                                         rel=1e-12)
    # with the boom, the "65 kg" of Fig. 2.1
    assert p.robot_mass + 7.2575 == pytest.approx(65.0, abs=0.1)
    assert p.boom.equivalent_hip_mass == pytest.approx(20.4951 / 2.25**2, rel=1e-12)
    assert p.boom.equivalent_hip_weight_mass == pytest.approx(7.2575 * 1.48494153 / 2.25, rel=1e-12)


def test_symmetric_is_mean_of_left_and_right():
    p = MabelParams()
    s = p.symmetric()
    assert s.left == s.right
    assert s.left.spring_stiffness == pytest.approx((115.1 + 111.7) / 2)
    assert s.left.spring_preload == pytest.approx((2.214 + 5.377) / 2)
    assert s.left.cable_damping_leg_shape == pytest.approx((0.0402 + 0.0804) / 2)
    mls = s.left.motor_leg_shape
    assert mls.alpha_torque == pytest.approx((0.995 + 1.287) / 2)
    assert mls.alpha_rotor == pytest.approx((0.934 + 0.930) / 2)
    assert mls.viscous_friction == pytest.approx((9.844e-3 + 9.027e-3) / 2)
    assert mls.lumped_inertia_experiments[2] == pytest.approx((1.112e-3 + 1.431e-3) / 2)
    mla = s.left.motor_leg_angle
    assert mla.alpha_torque == pytest.approx((1.332 + 1.269) / 2)
    assert mla.bias_leg == pytest.approx((2.597e-2 - 2.461e-3) / 2)
    # the links and the rest of the robot are untouched
    assert s.torso == p.torso and s.boom == p.boom and s.left.thigh == p.left.thigh
    assert s.robot_mass == pytest.approx(p.robot_mass, rel=1e-12)
    # the original is not modified (frozen)
    assert p.left.spring_stiffness == 115.1 and p.right.spring_stiffness == 111.7


def test_parameter_table_matches_cli(cli_rows):
    rows = parameter_table()
    assert {r.name: r.value for r in rows} == {k: v["value"] for k, v in cli_rows.items()}
