"""The design limits of the gait optimisation (Sec. 5.1.1), written once: the optimiser
constrains them and ``gait --check`` verifies them.

On the periodic orbit: average speed L_step / T_step in [0.95, 1.05] m/s (1.0 +/- 0.1 with
margin); stance-toe friction |F_t / F_n| <= 0.5 and F_n >= 20 N at every sample; every
commanded motor torque |u_j| <= 8 N m (the thesis reports up to about +/-10 N m; the
controller saturates at 10); the swing toe at least 2 cm above the ground for s in
[0.35, 0.65] (a 2 cm obstacle at mid-step); a valid impact (positive vertical impulse); a
gentle touchdown, the swing toe's velocity just before impact at most 0.3 m/s horizontally and
0.5 m/s downwards (a rigid impact does not care, the detailed model's compliant ground with
friction does: a toe landing at 2 m/s forward slides).

Robustness (for rough ground, App. H.4): the spectral radius of the Poincare map's Jacobian at
the fixed point (coefficients frozen) at most 0.9, and the design model walking a 2 cm drop and
a 2 cm rise from the orbit, 6 steps on the new level (``gait.robustness``), with the stance
toe's |F_t/F_n| at most 1 at every sample (the design model slips at 1; the largest ratio is
at the post-impact instant on the new level, and it grows with speed: about 0.83 at 0.84 m/s,
0.93 at 0.96 m/s on trial gaits, so a bound of 0.8 excludes the 0.95-1.05 m/s range).
"""

from __future__ import annotations

import numpy as np

from robustwalk.controllers.base import U_MAX
from robustwalk.gait.robustness import ROBUSTNESS_HEIGHTS

SPEED_RANGE = (0.95, 1.05)  # m/s
FRICTION_LIMIT = 0.5  # |F_t / F_n| at the stance toe
MIN_NORMAL_FORCE = 20.0  # N
TORQUE_LIMIT = 8.0  # N m at each motor
CLEARANCE = 0.02  # m, swing-toe height for s in CLEARANCE_S
CLEARANCE_S = (0.35, 0.65)
TOUCHDOWN_VX = 0.3  # m/s, |horizontal swing-toe velocity| just before impact
TOUCHDOWN_VY = 0.5  # m/s, downward swing-toe velocity just before impact
#: robustness (issue of the rough-ground baseline): the Poincare map's spectral radius at the
#: fixed point, and the stance-toe friction ratio over +/-2 cm height changes walked from the
#: orbit (``gait.robustness.robustness_figures``), below the design model's slip at 1
SPECTRAL_RADIUS_MAX = 0.9
HEIGHT_CHANGE_FRICTION = 1.0

#: (name, margin of the orbit figures, unit the optimiser measures it in). A margin is in SI
#: units and >= 0 when the limit is met; COBYLA sees margin / unit, so that every constraint
#: it balances is of order one.
CONSTRAINTS = (
    ("speed_min", lambda f: f["speed"] - SPEED_RANGE[0], 1.0),
    ("speed_max", lambda f: SPEED_RANGE[1] - f["speed"], 1.0),
    ("friction_ratio", lambda f: FRICTION_LIMIT - f["max_friction_ratio"], 1.0),
    ("normal_force", lambda f: f["min_normal_force"] - MIN_NORMAL_FORCE, 100.0),
    ("torque", lambda f: TORQUE_LIMIT - f["max_torque"], 1.0),
    ("clearance", lambda f: f["min_mid_step_clearance"] - CLEARANCE, 0.1),
    ("impulse", lambda f: f["impulse"][1], 10.0),
    ("touchdown_vx", lambda f: TOUCHDOWN_VX - abs(f["touchdown_velocity"][0]), 1.0),
    ("touchdown_vy", lambda f: TOUCHDOWN_VY + f["touchdown_velocity"][1], 1.0),
    ("spectral_radius", lambda f: SPECTRAL_RADIUS_MAX - f["spectral_radius"], 0.1),
    ("height_change_friction",
     lambda f: HEIGHT_CHANGE_FRICTION - f["height_change_friction"], 1.0),
)
#: how far outside a limit a stored gait may be (rounding of the stored numbers)
TOLERANCE = 1e-6


def margins(figures: dict) -> dict[str, float]:
    """Every constraint's margin (SI units, >= 0 met) on an orbit's figures."""
    return {name: float(margin(figures)) for name, margin, _unit in CONSTRAINTS}


def optimiser_margins(figures: dict) -> np.ndarray:
    """The constraint vector COBYLA keeps >= 0: each margin in its unit."""
    return np.array([margin(figures) / unit for _name, margin, unit in CONSTRAINTS])


def satisfied(figures: dict) -> bool:
    """Every limit met, to :data:`TOLERANCE` (the impulse strictly positive)."""
    m = margins(figures)
    return m["impulse"] > 0.0 and all(v >= -TOLERANCE for v in m.values())


def limits() -> dict:
    """The limits as stored with a gait."""
    return {"speed_range": list(SPEED_RANGE), "friction_ratio": FRICTION_LIMIT,
            "min_normal_force": MIN_NORMAL_FORCE, "torque_design": TORQUE_LIMIT,
            "torque_saturation": U_MAX, "clearance": CLEARANCE,
            "clearance_s": list(CLEARANCE_S), "touchdown_vx": TOUCHDOWN_VX,
            "touchdown_vy": TOUCHDOWN_VY, "spectral_radius": SPECTRAL_RADIUS_MAX,
            "height_change_friction": HEIGHT_CHANGE_FRICTION,
            "height_changes": list(ROBUSTNESS_HEIGHTS)}
