"""MABEL's physical parameters, each with its unit and its source in the thesis.

Every number the models use lives here, once. Sources are the thesis's tables and equations:
Table 4.2 (pulley inertias), Table 4.3 (lumped transmission inertias), Table 4.4 (motor
constants and correction factors), Table 4.5 (links), Table 4.6 (joint friction), Table 4.7
(hard stop, cables, ground), Fig. 4.13 (spring stiffness and preload), (2.3)-(2.4) and (4.19)
(gear ratios), Sec. 2.3 (encoders) and Sec. 2.4 (the 1 ms sample period).

Left and right sides are kept apart (the robot is asymmetric: a leg-shape motor was replaced,
Sec. 4.4.2); :func:`MabelParams.symmetric` gives the nominal symmetric robot (the mean of the
two sides) that the design model uses by default.

Assumptions made here (and nowhere else):

* Table 4.3 prints J_exp,3 of mLS_L as 1.112e-4, smaller than J_exp,1 = 8.819e-4: a typo for
  1.112e-3 (J_exp must grow with the number of pulleys; the right side reads 1.431e-3).
* Table 4.7 lost its fourth column (mLA_R) in the text: the right leg-angle cable is taken
  equal to the left one (K_C = 3.5 N m/rad, Kd_C = 0.0889 N m s/rad), as the two leg-shape
  cables share K_C = 2.9565.
* The lumped inertia at each motor is the five-pulley experiment of Table 4.3 divided by
  alpha_torque, (4.5): alpha_rotor J_rotor,man + J_pulley,3 + J_cable,3.
* Gravity 9.81 m/s^2.

``python -m robustwalk.params [--json [FILE]]`` lists every parameter.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

GRAVITY = 9.81  # m/s^2, standard value (not in the thesis)
SAMPLE_PERIOD = 1.0e-3  # s, Sec. 2.4


@dataclass(frozen=True)
class Parameter:
    """One documented number."""

    name: str
    value: float
    unit: str
    source: str


@dataclass(frozen=True)
class Link:
    """A rigid link of Table 4.5: mass, centre of mass [r_x, r_y] in the link frame, inertia
    about the link's joint (the origin of its frame, Fig. 2.3a) and length."""

    mass: float  # kg
    com_x: float  # m
    com_y: float  # m
    inertia_about_joint: float  # kg m^2
    length: float = 0.0  # m (0 when the table gives none)

    @property
    def inertia_about_com(self) -> float:
        """Parallel-axis theorem: I_com = I_joint - m |r|^2."""
        return self.inertia_about_joint - self.mass * (self.com_x**2 + self.com_y**2)


@dataclass(frozen=True)
class Motor:
    """A motor and its transmission path, Tables 4.3, 4.4 and 4.6."""

    rotor_inertia_manufacturer: float  # kg m^2, J_rotor,man, Table 4.4
    torque_constant_manufacturer: float  # N m/A, K_T,man, Table 4.4
    alpha_rotor: float  # -, Table 4.4
    alpha_torque: float  # -, Table 4.4
    bias_transmission: float  # N m, b of Table 4.4
    lumped_inertia_experiments: tuple[float, float, float]  # kg m^2, J_exp,1..3, Table 4.3
    friction_experiments: tuple[float, float, float]  # N m s/rad, mu_exp,1..3, Table 4.3
    viscous_friction: float  # N m s/rad, mu of Table 4.6
    bias_leg: float  # N m, b of Table 4.6

    @property
    def rotor_inertia(self) -> float:
        """alpha_rotor J_rotor,man, (4.3)."""
        return self.alpha_rotor * self.rotor_inertia_manufacturer

    @property
    def torque_constant(self) -> float:
        """K_T = alpha_torque K_T,man (Sec. 4.4.2)."""
        return self.alpha_torque * self.torque_constant_manufacturer

    @property
    def lumped_inertia(self) -> float:
        """Rotor plus all pulleys and cables of the path, seen at the motor:
        J_exp,3 / alpha_torque (4.5)."""
        return self.lumped_inertia_experiments[2] / self.alpha_torque


@dataclass(frozen=True)
class Leg:
    """Everything that belongs to one side of the robot."""

    thigh: Link
    shin: Link
    spring_link: Link  # C_Spring, Table 4.5
    shin_pulley_link: Link  # C_Shin, Table 4.5
    motor_leg_shape: Motor
    motor_leg_angle: Motor
    spring_stiffness: float  # N m/rad, K_B, Fig. 4.13
    spring_preload: float  # N m, Fig. 4.13
    cable_stiffness_leg_shape: float  # N m/rad, K_C, Table 4.7 (motor side)
    cable_damping_leg_shape: float  # N m s/rad, Kd_C, Table 4.7
    cable_stiffness_leg_angle: float  # N m/rad
    cable_damping_leg_angle: float  # N m s/rad
    pulley_bsp_inertia: float  # kg m^2, J_Bsp, Table 4.2


@dataclass(frozen=True)
class HardStop:
    """Spring damping and hard stop of (3.19), Table 4.7 (shared by both sides)."""

    spring_damping: float = 1.5  # N m s/rad, Kd_B
    stop_damping: float = 1000.0  # N m s/rad, K_vd1
    stop_cubic_stiffness: float = 100.0  # N m/rad^3, K_d1
    stop_sqrt_damping: float = 50.0  # N m/(rad/s)^0.5, K_vd2
    # (3.19) as printed keeps K_vd1 on while the pulley leaves the stop (q_Bsp <= 0,
    # dq_Bsp >= 0), so the stop can pull; True makes it a stop that only pushes (the dampers act
    # only while the pulley moves into the stop). Chosen in docs/model.md ("The hard stop").
    stop_pushes_only: bool = True


@dataclass(frozen=True)
class Ground:
    """Compliant ground and LuGre friction (3.23)-(3.26), Table 4.7."""

    damping_linear: float = 3.0e6  # lambda_v^a, N/m^1.5/(m/s)
    damping_sqrt: float = 4.5e6  # lambda_v^b, N/m^1.5/(m/s)^0.5
    exponent: float = 1.5  # n
    stiffness: float = 4.38e7  # k, N/m^1.5
    bristle_stiffness: float = 260.0  # sigma_h0, 1/m (mu per metre of bristle deflection)
    bristle_damping: float = 2.25  # sigma_h1, s/m
    static_coefficient: float = 1.71  # alpha_h0
    viscous_coefficient: float = 0.54  # alpha_h2, s/m


@dataclass(frozen=True)
class Transmission:
    """Gear ratios, (2.3), (2.4) and (4.19)."""

    ls_to_mls: float = 31.42  # gamma_LS->mLS
    la_to_mla: float = -23.53  # gamma_LA->mLA
    ls_to_bsp: float = 5.18  # gamma_LS->Bsp
    spring_differential: float = 2.59  # |tau at C_Spring| / |tau_Bsp|, (4.19)


@dataclass(frozen=True)
class Boom:
    """The boom of Table 4.5 and Sec. 2 (length 2.25 m)."""

    mass: float = 7.2575  # kg
    com_radius: float = 1.48494153  # m, from the tower
    inertia_about_tower: float = 20.4951  # kg m^2
    length: float = 2.25  # m, Sec. 2 (boom radius at the hip)

    @property
    def equivalent_hip_mass(self) -> float:
        """Translational inertia the boom adds at the hip in the planar approximation, I/R^2."""
        return self.inertia_about_tower / self.length**2

    @property
    def equivalent_hip_weight_mass(self) -> float:
        """Mass whose weight the hip carries: m r_c / R (moment balance about the tower)."""
        return self.mass * self.com_radius / self.length


@dataclass(frozen=True)
class Encoders:
    """Angular resolutions of Sec. 2.3 (rad per count)."""

    joint: float = 2.0 * 3.141592653589793 / 2048  # motors, pulleys, knee: 0.1758 deg/count
    thigh: float = 2.0 * 3.141592653589793 / 40550.4  # 2048 x 19.8: 0.008878 deg/count
    torso: float = 2.0 * 3.141592653589793 / 6144  # 2048 x 3: 0.05859 deg/count
    # 2048 x 17.6: 0.009988 deg/count (the text: 0.09988)
    boom_pitch: float = 2.0 * 3.141592653589793 / 36044.8
    tower: float = 2.0 * 3.141592653589793 / 295948  # 40000 x 7.3987: 0.001216 deg/count


# Table 4.2: pulley inertias from the CAD model (kg m^2).
PULLEY_INERTIAS: dict[str, float] = {
    "J_mLS": 9.0144e-4,
    "J_mLA": 4.4928e-4,
    "J_Ath": 1.6680e-3,
    "J_Bth": 2.2181e-3,
    "J_Dth": 1.0826e-3,
    "J_Ash": 1.6974e-3,
    "J_Bsh": 2.2181e-3,
    "J_Dsh": 2.0542e-3,
    "J_Asp": 2.3464e-3,
    "J_Bsp": 1.8686e-3,
    "J_Dsp": 1.9313e-3,
    "J_mLSsd": 2.7117e-3,
    "J_mLAsd": 1.0950e-3,
}

# Table 4.5 (identical links on both sides).
TORSO = Link(40.8953, 0.01229, 0.18337, 2.3727)
SPRING_LINK = Link(1.8987, 0.0009406, 0.1181, 0.04377)
SHIN_PULLEY_LINK = Link(1.6987, 0.0004345, 0.08684, 0.03223)
THIGH = Link(3.2818, 0.0003110, 0.1978, 0.1986, 0.5)
SHIN = Link(1.5007, 0.0009671, 0.1570, 0.08813, 0.5)


def _motor(j_man, kt_man, a_rot, a_tq, b_tr, j_exp, mu_exp, mu, b_leg) -> Motor:
    return Motor(j_man, kt_man, a_rot, a_tq, b_tr, tuple(j_exp), tuple(mu_exp), mu, b_leg)


LEFT = Leg(
    thigh=THIGH,
    shin=SHIN,
    spring_link=SPRING_LINK,
    shin_pulley_link=SHIN_PULLEY_LINK,
    # Table 4.3 J_exp,3 of mLS_L read as 1.112e-3 (typo 1.112e-4 in the table).
    motor_leg_shape=_motor(8.755e-4, 1.516, 0.934, 0.995, -0.1076,
                           (8.819e-4, 1.099e-3, 1.112e-3), (5.655e-3, 6.518e-3, 7.142e-3),
                           9.844e-3, -8.417e-3),
    motor_leg_angle=_motor(4.880e-4, 0.577, 0.741, 1.332, -0.04652,
                           (5.514e-4, 7.223e-4, 7.436e-4), (2.332e-3, 4.365e-3, 3.858e-3),
                           4.316e-3, 2.597e-2),
    spring_stiffness=115.1,
    spring_preload=2.214,
    cable_stiffness_leg_shape=2.9565,
    cable_damping_leg_shape=0.0402,
    cable_stiffness_leg_angle=3.5000,
    cable_damping_leg_angle=0.0889,
    pulley_bsp_inertia=PULLEY_INERTIAS["J_Bsp"],
)

RIGHT = Leg(
    thigh=THIGH,
    shin=SHIN,
    spring_link=SPRING_LINK,
    shin_pulley_link=SHIN_PULLEY_LINK,
    motor_leg_shape=_motor(8.755e-4, 1.516, 0.930, 1.287, 0.02995,
                           (1.104e-3, 1.360e-3, 1.431e-3), (6.545e-3, 9.811e-3, 9.879e-3),
                           9.027e-3, -1.446e-2),
    motor_leg_angle=_motor(4.880e-4, 0.577, 0.763, 1.269, -0.001672,
                           (5.217e-4, 6.900e-4, 7.328e-4), (1.718e-3, 4.048e-3, 4.703e-3),
                           4.615e-3, -2.461e-3),
    spring_stiffness=111.7,
    spring_preload=5.377,
    cable_stiffness_leg_shape=2.9565,
    cable_damping_leg_shape=0.0804,
    # Table 4.7's mLA_R column is missing from the text: taken equal to mLA_L.
    cable_stiffness_leg_angle=3.5000,
    cable_damping_leg_angle=0.0889,
    pulley_bsp_inertia=PULLEY_INERTIAS["J_Bsp"],
)


def _mean_dataclass(a, b):
    """Field-by-field mean of two instances of the same frozen dataclass (recursive)."""
    values = {}
    for f in dataclasses.fields(a):
        va, vb = getattr(a, f.name), getattr(b, f.name)
        if dataclasses.is_dataclass(va):
            values[f.name] = _mean_dataclass(va, vb)
        elif isinstance(va, tuple):
            values[f.name] = tuple(0.5 * (x + y) for x, y in zip(va, vb))
        else:
            values[f.name] = 0.5 * (va + vb)
    return type(a)(**values)


@dataclass(frozen=True)
class MabelParams:
    """The whole robot."""

    torso: Link = TORSO
    left: Leg = LEFT
    right: Leg = RIGHT
    boom: Boom = field(default_factory=Boom)
    hard_stop: HardStop = field(default_factory=HardStop)
    ground: Ground = field(default_factory=Ground)
    transmission: Transmission = field(default_factory=Transmission)
    encoders: Encoders = field(default_factory=Encoders)
    gravity: float = GRAVITY
    sample_period: float = SAMPLE_PERIOD
    use_spring_preload: bool = False  # (3.19) has none; Fig. 4.13's fit does. See models/forces.

    def leg(self, side: str) -> Leg:
        if side not in ("left", "right"):
            raise ValueError(f"side must be 'left' or 'right', not {side!r}")
        return self.left if side == "left" else self.right

    def symmetric(self) -> "MabelParams":
        """The nominal symmetric robot: both legs the mean of the measured left and right."""
        mean = _mean_dataclass(self.left, self.right)
        return dataclasses.replace(self, left=mean, right=mean)

    @property
    def robot_mass(self) -> float:
        """Mass of the robot without the boom (57.66 kg)."""
        legs = sum(l.thigh.mass + l.shin.mass + l.spring_link.mass + l.shin_pulley_link.mass
                   for l in (self.left, self.right))
        return self.torso.mass + legs


def parameter_table(params: MabelParams | None = None) -> list[Parameter]:
    """Every number above as a flat list of :class:`Parameter` (name, value, unit, source)."""
    p = params or MabelParams()
    rows: list[Parameter] = []
    add = lambda name, value, unit, source: rows.append(Parameter(name, float(value), unit, source))

    for name, link in (("torso", p.torso),):
        _link_rows(add, name, link)
    for side in ("left", "right"):
        leg = p.leg(side)
        s = "L" if side == "left" else "R"
        for lname, link in (("thigh", leg.thigh), ("shin", leg.shin), ("C_Spring", leg.spring_link),
                            ("C_Shin", leg.shin_pulley_link)):
            _link_rows(add, f"{lname}_{s}", link)
        for mname, motor in (("mLS", leg.motor_leg_shape), ("mLA", leg.motor_leg_angle)):
            key = f"{mname}_{s}"
            add(f"J_rotor_man_{key}", motor.rotor_inertia_manufacturer, "kg m^2", "Table 4.4")
            add(f"K_T_man_{key}", motor.torque_constant_manufacturer, "N m/A", "Table 4.4")
            add(f"alpha_rotor_{key}", motor.alpha_rotor, "-", "Table 4.4")
            add(f"alpha_torque_{key}", motor.alpha_torque, "-", "Table 4.4")
            add(f"b_transmission_{key}", motor.bias_transmission, "N m", "Table 4.4")
            for i, (j, mu) in enumerate(zip(motor.lumped_inertia_experiments,
                                            motor.friction_experiments), start=1):
                src = "Table 4.3" + (" (typo 1.112e-4 read as 1.112e-3)"
                                     if key == "mLS_L" and i == 3 else "")
                add(f"J_exp{i}_{key}", j, "kg m^2", src)
                add(f"mu_exp{i}_{key}", mu, "N m s/rad", "Table 4.3")
            add(f"J_rotor_{key}", motor.rotor_inertia, "kg m^2", "alpha_rotor x J_rotor,man (4.3)")
            add(f"K_T_{key}", motor.torque_constant, "N m/A", "alpha_torque x K_T,man (Sec. 4.4.2)")
            add(f"J_lumped_{key}", motor.lumped_inertia, "kg m^2", "J_exp,3 / alpha_torque (4.5)")
            add(f"mu_{key}", motor.viscous_friction, "N m s/rad", "Table 4.6")
            add(f"b_leg_{key}", motor.bias_leg, "N m", "Table 4.6")
        add(f"K_B_{s}", leg.spring_stiffness, "N m/rad", "Fig. 4.13")
        add(f"spring_preload_{s}", leg.spring_preload, "N m", "Fig. 4.13")
        cable_src = "Table 4.7" + (" (mLA_R column missing: taken = mLA_L)" if s == "R" else "")
        add(f"K_C_mLS_{s}", leg.cable_stiffness_leg_shape, "N m/rad", "Table 4.7")
        add(f"Kd_C_mLS_{s}", leg.cable_damping_leg_shape, "N m s/rad", "Table 4.7")
        add(f"K_C_mLA_{s}", leg.cable_stiffness_leg_angle, "N m/rad", cable_src)
        add(f"Kd_C_mLA_{s}", leg.cable_damping_leg_angle, "N m s/rad", cable_src)
    for pname, value in PULLEY_INERTIAS.items():
        add(pname, value, "kg m^2", "Table 4.2")
    _link_rows(add, "boom", Link(p.boom.mass, 0.0, p.boom.com_radius, p.boom.inertia_about_tower))
    add("boom_length", p.boom.length, "m", "Sec. 2 (2.25 m boom)")
    hs = p.hard_stop
    add("Kd_B", hs.spring_damping, "N m s/rad", "Table 4.7")
    add("K_vd1", hs.stop_damping, "N m s/rad", "Table 4.7")
    add("stop_pushes_only", float(hs.stop_pushes_only), "-",
        "(3.19) reading: 1 = dampers only while moving into the stop (docs/model.md)")
    add("K_d1", hs.stop_cubic_stiffness, "N m/rad^3", "Table 4.7")
    add("K_vd2", hs.stop_sqrt_damping, "N m/(rad/s)^0.5", "Table 4.7")
    g = p.ground
    add("lambda_v_a", g.damping_linear, "N/m^1.5/(m/s)", "Table 4.7")
    add("lambda_v_b", g.damping_sqrt, "N/m^1.5/(m/s)^0.5", "Table 4.7")
    add("ground_exponent_n", g.exponent, "-", "Table 4.7")
    add("ground_stiffness_k", g.stiffness, "N/m^1.5", "Table 4.7")
    add("sigma_h0", g.bristle_stiffness, "1/m", "Table 4.7 (printed N/m; mu is per unit |F_n|)")
    add("sigma_h1", g.bristle_damping, "s/m", "Table 4.7 (printed N s/m)")
    add("alpha_h0", g.static_coefficient, "-", "Table 4.7 (printed N)")
    add("alpha_h2", g.viscous_coefficient, "s/m", "Table 4.7 (printed N s/m)")
    t = p.transmission
    add("gamma_LS_to_mLS", t.ls_to_mls, "-", "(2.4)")
    add("gamma_LA_to_mLA", t.la_to_mla, "-", "(2.3)")
    add("gamma_LS_to_Bsp", t.ls_to_bsp, "-", "(2.4)")
    add("spring_differential_ratio", t.spring_differential, "-", "(4.19)")
    e = p.encoders
    add("encoder_joint", e.joint, "rad/count", "Sec. 2.3 (2048 counts/rev)")
    add("encoder_thigh", e.thigh, "rad/count", "Sec. 2.3 (2048 x 19.8)")
    add("encoder_torso", e.torso, "rad/count", "Sec. 2.3 (2048 x 3)")
    add("encoder_boom_pitch", e.boom_pitch, "rad/count",
        "Sec. 2.3 (2048 x 17.6 = 36044.8 counts/rev; the text misprints 0.09988 for 0.009988 "
        "deg/count)")
    add("encoder_tower", e.tower, "rad/count", "Sec. 2.3 (40000 x 7.3987)")
    add("sample_period", p.sample_period, "s", "Sec. 2.4")
    add("gravity", p.gravity, "m/s^2", "standard gravity (assumed)")
    return rows


def _link_rows(add, name: str, link: Link) -> None:
    add(f"m_{name}", link.mass, "kg", "Table 4.5")
    add(f"rx_{name}", link.com_x, "m", "Table 4.5")
    add(f"ry_{name}", link.com_y, "m", "Table 4.5")
    add(f"I_{name}", link.inertia_about_joint, "kg m^2", "Table 4.5 (about the joint)")
    if link.length:
        add(f"length_{name}", link.length, "m", "Table 4.5")
