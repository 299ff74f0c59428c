"""Where the trip courses' risers stand (``terrain.COURSES``): rw's swing leg on flat ground,
recorded, and a riser of each height put where that leg first meets it at a chosen phase. The
placement reads rw's flat walk only, never a controller's outcome on a course."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from robustwalk.controllers.fsm_logic import S_EARLY


@dataclass(frozen=True)
class Placement:
    """How the trip courses' risers are placed (:func:`place_riser`).

    rw walks flat ground on the detailed model from the stored start; the swing leg of step
    ``crossing_step`` (its swing toe goes from 0.39 m to 1.17 m, across x = 1 m) is recorded
    and a riser of height h is put where that leg first meets it (:func:`first_meeting`) at
    the target phase, to ``resolution``. Up to the meeting a blind walk on the course is this
    flat walk, so the placement is what the robot meets. The targets keep 0.14 in s (5-6 cm
    of riser position) from s_early = 0.66 either way; the latest early trip keeps 0.04
    (1.6 cm), more than the 1 mm by which the crossing steps of the flat walk differ."""

    crossing_step: int = 2  # the step whose swing toe crosses x = 1 m (stance toe at 0.78 m)
    s_early: float = S_EARLY  # the trips' boundary, fsm_logic's (3.18), (6.5), (6.15)
    margin: float = 0.14  # in s, of the early and the late trip from s_early
    latest_early_margin: float = 0.04  # in s, of the latest early trip below s_early
    resolution: float = 0.001  # m, the riser positions of the table
    model: str = "detailed"
    controller: str = "rw"

    @property
    def early_phase(self) -> float:
        """s of an early trip, 0.52: inside App. F's s0 > 0.5 branch."""
        return self.s_early - self.margin

    @property
    def late_phase(self) -> float:
        """s of a late trip, 0.80 (where q_abs - q_early = 0.116 rad)."""
        return self.s_early + self.margin

    @property
    def latest_early_phase(self) -> float:
        """s of the latest early trip, 0.62."""
        return self.s_early - self.latest_early_margin


PLACEMENT = Placement()
#: the trip courses of ``terrain.COURSES`` and how each is placed: (riser height m, phase name)
TRIP_COURSES = {
    "stepup10_late": (0.10, "late_phase"),
    "stepup10_early": (0.10, "early_phase"),
    "stepup12_5_late": (0.125, "late_phase"),
    "stepup12_5_early": (0.125, "early_phase"),
    "stepup10_failed_elevation": (0.10, "latest_early_phase"),
    "two_stairs": (0.10, "early_phase"),
}


@dataclass(frozen=True)
class SwingPath:
    """The swing leg of one step at every 1 ms sample: phase s (5.4), q_abs = q_LA_sw + q_T
    (rad, (6.5)), swing toe and knee (m, world frame): the shin's front is knee to toe."""

    s: np.ndarray
    q_abs: np.ndarray
    toe: np.ndarray  # (n, 2)
    knee: np.ndarray  # (n, 2)
    stance_toe_x: float


def swing_path(traj, step: int, theta_plus: float, theta_minus: float, params=None) -> SwingPath:
    """The :class:`SwingPath` of step ``step`` of a trajectory (relabelled coordinates (3.27):
    leg block 1 is the swing leg)."""
    from robustwalk import layout as L
    from robustwalk.bezier import phase_series, theta_of
    from robustwalk.kinematics import knee, toe_position
    from robustwalk.params import MabelParams

    params = params if params is not None else MabelParams()
    packs = (L.pack(params, first="left"), L.pack(params, first="right"))
    sel = np.flatnonzero(traj.step == step)
    if sel.size == 0:
        raise ValueError(f"the trajectory has no samples of step {step}")
    q = traj.q[sel]
    s = phase_series(theta_of(q[:, L.LA], q[:, L.TORSO]), theta_plus, theta_minus)
    toe = np.array([toe_position(np.ascontiguousarray(qi), packs[int(c)], 1)
                    for qi, c in zip(q, traj.stance[sel])])
    kn = np.array([knee(np.ascontiguousarray(qi), packs[int(c)], 1)
                   for qi, c in zip(q, traj.stance[sel])])
    st = toe_position(np.ascontiguousarray(q[0]), packs[int(traj.stance[sel[0]])], 0)
    return SwingPath(np.asarray(s), q[:, L.LEG_BLOCK + L.LA] + q[:, L.TORSO], toe, kn,
                     float(st[0]))


def first_meeting(path: SwingPath, riser_x: float, height: float) -> tuple[int, str] | None:
    """The first sample at which the swing leg meets a rise of ``height`` (m, above the
    ground it walks on) at ``riser_x``, and with what: "toe" (the toe inside the step: it
    presses on the riser's face and closes the toe switch, Fig. 2.8b) or "shin" (the corner
    behind the shin's front, knee to toe, with the corner ahead of the toe: the shin switch,
    Fig. 2.8a, as ``models.detailed.shin_contact``). None if the leg never meets it."""
    for i, ((tx, ty), (kx, ky)) in enumerate(zip(path.toe, path.knee)):
        if tx >= riser_x and ty < height:
            return i, "toe"
        if tx < riser_x < kx:
            y_front = ty + (riser_x - tx) / (kx - tx) * (ky - ty)  # the shin at x = riser_x
            if y_front < height:
                return i, "shin"
    return None


def meeting_phase(path: SwingPath, riser_x: float, height: float) -> float | None:
    hit = first_meeting(path, riser_x, height)
    return None if hit is None else float(path.s[hit[0]])


def place_riser(path: SwingPath, height: float, phase: float,
                resolution: float = PLACEMENT.resolution) -> float:
    """The riser position (m, on a ``resolution`` grid) at which the swing leg of ``path``
    first meets a rise of ``height`` at the phase nearest to ``phase``. The meeting phase grows
    with the riser's distance, so bisection between the stance toe and the landing toe."""
    lo = math.ceil(path.stance_toe_x / resolution)
    hi = math.floor(float(path.toe[-1, 0]) / resolution)

    def phase_at(k):
        got = meeting_phase(path, k * resolution, height)
        return math.inf if got is None else got

    if phase_at(lo) >= phase or phase_at(hi) < phase:
        raise ValueError(f"no riser of {height:g} m is met at s = {phase:g} in this step")
    while hi - lo > 1:  # phase_at(lo) < phase <= phase_at(hi)
        mid = (lo + hi) // 2
        if phase_at(mid) < phase:
            lo = mid
        else:
            hi = mid
    best = lo if abs(phase_at(lo) - phase) <= abs(phase_at(hi) - phase) else hi
    return round(best * resolution, 6)


def placement_walk(placement: Placement = PLACEMENT):
    """rw on flat ground from the stored start, to the end of the crossing step: (trajectory,
    gait)."""
    from robustwalk.walkspec import WalkSpec, run_walk

    run = run_walk(WalkSpec(model=placement.model, controller=placement.controller,
                            terrain="flat", steps=placement.crossing_step + 1))
    return run.trajectory, run.gait


def placement_table(placement: Placement = PLACEMENT) -> dict:
    """For each trip course: its height, target phase and the riser position the procedure
    gives, with the meeting's phase, q_abs - q_early, the part met and the clearance ahead of
    the previous landing (m)."""
    from robustwalk.controllers.fsm_logic import q_early_for

    traj, gait = placement_walk(placement)
    q_early = q_early_for(gait.theta_plus, gait.theta_minus)
    path = swing_path(traj, placement.crossing_step, gait.theta_plus, gait.theta_minus)
    out = {}
    for name, (height, which) in TRIP_COURSES.items():
        target = getattr(placement, which)
        x = place_riser(path, height, target, placement.resolution)
        i, part = first_meeting(path, x, height)
        out[name] = {"height_m": height, "target": which, "target_phase": target,
                     "riser_x_m": x, "phase": float(path.s[i]),
                     "q_abs_minus_q_early_rad": float(path.q_abs[i] - q_early), "part": part,
                     "ahead_of_stance_toe_m": x - path.stance_toe_x}
    return out
