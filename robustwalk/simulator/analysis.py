"""What a run's record says, step by step: where the stance toe stood, how far the swing toe
reached, and the stance toe's normal force once a landing has settled (the studies' readings
of a :class:`~robustwalk.simulator.trajectory.Trajectory`)."""
from __future__ import annotations

import math

import numpy as np

from robustwalk import layout as L
from robustwalk.kinematics import toe_position
from robustwalk.params import SAMPLE_PERIOD


def first_sample(traj, k: int) -> int:
    """The first recorded sample of step ``k`` (the step labels never decrease)."""
    return min(int(np.searchsorted(traj.step, k)), len(traj.t) - 1)


def stance_toe_x(traj, i: int, packs: dict) -> float:
    """x of the stance toe at sample ``i`` (leg 0 of the relabelled coordinates (3.27))."""
    P = packs["right" if int(traj.stance[i]) == 1 else "left"]
    return float(toe_position(np.ascontiguousarray(traj.q[i]), P, 0)[0])


def stance_toes(traj, params) -> list[float]:
    """x (m) of the stance toe at the first sample of each step walked."""
    packs = {"left": L.pack(params, first="left"), "right": L.pack(params, first="right")}
    return [stance_toe_x(traj, first_sample(traj, k), packs) for k in range(traj.steps_walked)]


def swing_toe_reach(traj, params) -> list[float]:
    """The largest x (m) the swing toe reaches in each step walked."""
    packs = (L.pack(params, first="left"), L.pack(params, first="right"))
    out = []
    for k in range(traj.steps_walked):
        sel = np.flatnonzero(traj.step == k)
        out.append(max(float(toe_position(np.ascontiguousarray(traj.q[i]),
                                          packs[int(traj.stance[i])], 1)[0]) for i in sel)
                   if sel.size else -math.inf)
    return out


def settled_samples(traj, k: int, window: float) -> np.ndarray:
    return np.flatnonzero((traj.step == k) & (traj.t >= traj.step_start_times[k] + window))


def settled_stance_force(traj, k: int, window: float) -> float | None:
    """The smallest stance-toe normal force (N) over step k's samples later than ``window``
    after the step began (None if it has none)."""
    sel = settled_samples(traj, k, window)
    return float(traj.grf[sel, 1].min()) if sel.size else None


def unloaded_time(traj, k: int, window: float, threshold: float) -> float:
    """Time (s) of step k's samples later than ``window`` after its start with the stance
    toe's normal force at most ``threshold`` (N): the stance toe off the ground."""
    sel = settled_samples(traj, k, window)
    return float(np.sum(traj.grf[sel, 1] <= threshold)) * SAMPLE_PERIOD
