"""How every reflex design (Theta^SD, Theta^SU, Theta^RC) walks its step [t1, t2]: the rule
Secs. 5.2.3, 6.1 and 6.2.1 leave to us, stated once here.

1. **On the switching surface S^H alone** (3.12). The thesis's design-model optimisations
   have no terrain, only the surface ``p^v_toe_sw = H`` the step ends on; the platform a
   swing toe leaves, the riser it passes and the scuffs on them are dealt with later, on the
   detailed model (Sec. 5.3 (B), the hand tuning (6.11)-(6.14)). So [t1, t2] is walked on
   ``terrain.flat(H)``, H the height of the tread the step lands on: the lower tread after a
   drop (the swing toe starts above it), the upper tread or the obstacle's top after a rise
   (the swing toe starts below it and is judged against it once it has risen above it,
   ``simulator.DesignState.swing_below_surface``).
2. **The landing spring free at t1's impact** (``models.impact_map.impact_spring_free``). With
   the spring held at rest through (3.11) the impulse of a 20 cm drop reaches the leg-shape
   motor through a rigid cable and spins it to 140-170 rad/s, and the stance phase pays that
   back as a pulling F_n for 5-6 ms, whatever Theta is; free, the spring takes the impulse
   at a finite deflection rate, as on the robot, and the leg's collapse (the hip dropping
   on the spring) is what Theta must manage. Every impact of a reflex walk uses it
   (:func:`reflex_model`).
3. **The force constraints (5.11), (5.12) asked where the reflex could meet them**: a leading
   sample of [t1, t2] at which no torque of the stance motors (the two Theta acts on, each
   anywhere in +/-u_max, ``controllers.base.U_MAX``; the swing torques as commanded) would
   give the stance toe F_n >= C belongs to the impact's transient (:func:`transient_samples`)
   and is not held to (5.11)-(5.12); from the first sample at which some such torque could
   meet (5.12) on, every sample is. On the transient's samples one constraint of ours holds
   instead, ``no_added_unloading``: F_n no lower than with the stance motors idle (the reflex
   may not add to the impact's unloading, :func:`idle_normal_force`). Why: at the
   post-impact instant of a 20 cm drop the spring is at rest and exerts nothing, so the pin
   must pull the toe down while the knee flexes (F_n about -2 kN, at best -1.7 kN whatever
   the stance motors do); 1-2 ms later the spring's deflection carries the robot. On the
   robot the toe bounces for those ms; the design model, its toe pinned, cannot show it. A
   window without the second clause lets the optimiser buy its figures with torques that
   pull the toe off the ground inside it (measured: a Theta^RC whose first torques unload
   the toe to -740 N where idle motors leave +127 N). The walk does not stop at an unloaded
   sample (``SimOptions.min_normal_force = -inf``): an F_n <= 0 is measured, not the end of
   the walk. The design model's friction limit is off: the slip is (5.11)'s business.
"""

from __future__ import annotations

import math

import numpy as np

from robustwalk.controllers.base import U_MAX  # N m, every motor's saturation
from robustwalk.models import design as D
from robustwalk.models import impact_map as IM
from robustwalk.simulator import DesignModel, DesignState, SimOptions, simulate
from robustwalk.terrain import flat

#: the landing leg's spring through every impact of a reflex walk
LANDING_SPRING = "free"
#: the simulation of [t1, t2]
OPTIONS = SimOptions(friction_limit=math.inf, min_normal_force=-math.inf)

_MODEL: DesignModel | None = None


def reflex_model() -> DesignModel:
    """The design model, nominal symmetric robot, landing spring :data:`LANDING_SPRING`."""
    global _MODEL
    if _MODEL is None:
        _MODEL = DesignModel(landing_spring=LANDING_SPRING)
    return _MODEL


def landing(x_minus: np.ndarray, stance: str, anchor: np.ndarray, height: float) -> tuple:
    """x_s(t1): the impact (rule 2) of the pre-impact design state ``x_minus`` (stance leg
    ``stance``, its toe at ``anchor``), the new stance toe set on the tread at ``height``.
    Returns (the post-impact :class:`DesignState`, the impact's diagnostics)."""
    model = reflex_model()
    chart = model.chart(stance)
    x_plus, toe, _, info = IM.impact_map(np.asarray(x_minus, float), chart,
                                        np.asarray(anchor, float), LANDING_SPRING)
    new_anchor = np.array([float(toe[0]), float(height)])
    return DesignState(x_plus, new_anchor, "right" if stance == "left" else "left"), info


def swing_toe_height(state: DesignState) -> float:
    """The swing toe's height (m, world) in ``state``."""
    chart = reflex_model().chart(state.stance)
    p, _ = D.swing_toe(np.asarray(state.x, float), chart.P, chart.A, chart.c,
                       np.asarray(state.anchor, float))
    return float(p[1])


def walk_step(controller, t1: DesignState, height: float, steps: int = 1):
    """Walk ``controller`` from x_s(t1) on S^H at ``height`` alone (rule 1); the trajectory."""
    below = swing_toe_height(t1) < height
    start = DesignState(np.array(t1.x, float), np.array(t1.anchor, float), t1.stance,
                        swing_below_surface=below)
    return simulate(reflex_model(), controller, start, terrain=flat(height), steps=steps,
                    options=OPTIONS)


def _stance_force_gains(x: np.ndarray, u: np.ndarray, chart, anchor: np.ndarray):
    """F_n (N) with ``u``'s stance torques (u[0], u[1]) set to zero, and dF_n/du of those
    two: (3.7)-(3.9) are affine in u."""
    args = (chart.P, chart.T, chart.A, chart.c, chart.R, np.asarray(anchor, float), True)
    idle = np.array(u, float)
    idle[:2] = 0.0
    _, f0 = D.stance_dynamics(x, idle, *args)
    gains = []
    for i in range(2):
        e = idle.copy()
        e[i] = 1.0
        _, fi = D.stance_dynamics(x, e, *args)
        gains.append(fi[1] - f0[1])
    return float(f0[1]), np.array(gains)


def idle_normal_force(x, u, chart, anchor) -> float:
    """F_n (N) at the design state ``x`` with the swing torques of ``u`` and the stance motors
    idle."""
    return _stance_force_gains(x, u, chart, anchor)[0]


def best_normal_force(x, u, chart, anchor, u_max: float = U_MAX) -> float:
    """The largest F_n (N) any stance torques in [-u_max, u_max] give at ``x`` with the swing
    torques of ``u``."""
    f0, gains = _stance_force_gains(x, u, chart, anchor)
    return f0 + u_max * float(np.abs(gains).sum())


def transient(tr, samples: np.ndarray, c_min: float) -> tuple[int, float]:
    """Rule 3 on one step's ``samples`` (indices into the design-model trajectory ``tr``): how
    many leading samples no stance torque could load to F_n >= ``c_min``, and the smallest
    margin (N) of ``no_added_unloading`` over them (F_n less F_n with the stance motors idle;
    +inf on an empty transient)."""
    from robustwalk.controllers.outputs import design_state

    if not len(samples):
        return 0, math.inf
    start = tr.step_start_states[int(tr.step[samples[0]])]
    chart = reflex_model().chart(start.stance)
    n, margin = 0, math.inf
    for i in samples:
        x = design_state(tr.q[i], tr.dq[i])
        if best_normal_force(x, tr.u[i], chart, start.anchor) >= c_min:
            break
        margin = min(margin, float(tr.grf[i, 1]) - idle_normal_force(x, tr.u[i], chart,
                                                                      start.anchor))
        n += 1
    return n, margin
