"""The per-step record of a walk: where and how each step of a run was taken (the columns
``studies.random_terrain`` stores with every run, ``record["per_step"]``, and
``studies.falls`` reads)."""
from __future__ import annotations

import math

import numpy as np

from robustwalk.params import SAMPLE_PERIOD
from robustwalk.simulator.analysis import first_sample, stance_toe_x
from robustwalk.models import ModelName

#: the window after a landing in which the new stance toe's lift-offs are counted (s): a quarter
#: of the gait's 0.41 s period, and the simulator's shortest step (``SimOptions.min_step_time``),
#: so the window never reaches the next landing of a step that goes on
TOUCHDOWN_WINDOW = 0.1
#: the per-step record's columns (``record["per_step"]``, one value per step the run began), each
#: rounded to the given decimals: well below what the study resolves, so the file stays small
PER_STEP_DECIMALS = {
    "step": None, "start_s": 4, "toe_x_m": 5, "height_change_m": 6, "same_sign_run": None,
    "same_sign_change_m": 6, "hip_speed_mps": 5, "hip_rate_start_mps": 5, "torso_rad": 6,
    "torso_rate_radps": 5, "td_liftoffs": None, "td_airborne_s": 4, "td_peak_force_n": 1,
    "td_impact_ns": 2, "td_impact_window_ns": 2,
}
#: per-step columns added after the current PROTOCOL_VERSION's runs were stored: a
#: post-processing of the recorded trajectory that changes no verdict, so those runs are not
#: walked again; a reader takes a missing one as None for each step (``studies.falls``)
ADDED_PER_STEP = ()


def same_sign_runs(changes) -> tuple[list[int], list[float]]:
    """For each step's ground-height change, the number of same-sign changes in a row ending
    at it and their sum (m). The row is taken over the walk's nonzero changes, the terrain
    steps ("12 steps with heights and depths", H.4) as the robot met them: a second step on one
    tread changes no height, so it gets 0 and neither ends nor breaks the row. Example:
    changes (0, -2, 0, -3, +1, +2, -1) cm give (0, 1, 0, 2, 1, 2, 1) and
    (0, -2, 0, -5, +1, +3, -1) cm."""
    lengths, sums = [], []
    sign, length, total = 0.0, 0, 0.0
    for change in changes:
        change = float(change)
        if change == 0.0:
            lengths.append(0)
            sums.append(0.0)
            continue
        if math.copysign(1.0, change) == sign:
            length, total = length + 1, total + change
        else:
            sign, length, total = math.copysign(1.0, change), 1, change
        lengths.append(length)
        sums.append(total)
    return lengths, sums


def touchdown_contact(traj, k: int, last_sample: int,
                      window: float = TOUCHDOWN_WINDOW) -> tuple[int, float, float] | None:
    """The landing that began step ``k`` (k >= 1) on the detailed model's compliant ground
    (3.22)-(3.26): ``(lift-offs, airborne time (s), peak normal force (N))`` of the new stance
    toe in the ``window`` after its touchdown, read from the toe switch (closed while the toe's
    normal force is positive, Fig. 2.8b) as the controller sees it every 1 ms (Sec. 2.4), up to
    sample ``last_sample`` (the end of the run). A lift-off is the switch opening again; a
    bounce shorter than a sample may fall between two samples and go unseen. None on the design
    model, whose stance toe is pinned by its rigid impact (3.11), and for a step that began
    without a located touchdown."""
    if traj.model != ModelName.DETAILED or k < 1:
        return None
    t_start = traj.step_start_times[k]
    landings = [e["t"] for e in traj.events if e["kind"] == "touchdown" and e["t"] <= t_start]
    if not landings:
        return None
    t_touch = max(landings)  # the touchdown the step rule accepted: the last before relabelling
    first = first_sample(traj, k)
    leg = traj.stance[first]  # the physical leg that landed
    i0 = int(np.searchsorted(traj.t, t_touch, side="right"))
    i1 = min(int(np.searchsorted(traj.t, t_touch + window, side="right")), last_sample + 1)
    if i1 <= i0:
        return 0, 0.0, 0.0
    own = traj.stance[i0:i1] == leg  # before relabelling the landing toe is still the swing toe
    closed = np.where(own, traj.switches[i0:i1, 0], traj.switches[i0:i1, 1])
    normal = np.where(own, traj.grf[i0:i1, 1], traj.grf[i0:i1, 3])
    opened = ~closed
    before = np.concatenate(([True], closed[:-1]))  # the toe was down at the touchdown
    return (int(np.sum(opened & before)), float(np.sum(opened)) * SAMPLE_PERIOD,
            float(normal.max()))


def step_records(traj, ground, params, last_step: int, end_sample: int) -> dict:
    """The run's per-step record, one value per step 0..``last_step`` in each column of
    :data:`PER_STEP_DECIMALS`: the step's start time; the new stance toe's x at the start; the
    ground-height change the step made (the height under the new stance toe minus that under the
    previous one; 0 for step 0, the stored start on the run-in); the same-sign row ending at it
    (:func:`same_sign_runs`); the hip's mean speed over the step (to the end of the run for its last
    step); the hip rate, torso angle q_T and its rate at the start (the controller's reading; a
    forward lean is q_T < 0); and the touchdown contact of the landing that began it
    (:func:`touchdown_contact`) and its impact intensity (N s, ``robustwalk.impact_intensity``):
    ``td_impact_ns`` I_F by the thesis's definition (the rigid impact map at the reading before the
    touchdown; on the design model the rigid impact's own impulse), ``td_impact_window_ns`` ours
    (the landing toe's vertical impulse beyond the weight the other toe leaves uncarried over the
    0.1 s after the touchdown, None if the run
    ended inside it)."""
    from robustwalk import layout as L
    from robustwalk.impact_intensity import landing_intensities

    packs = {"left": L.pack(params, first="left"), "right": L.pack(params, first="right")}
    hip_x = traj.q[:, L.HIP_X]
    t_end = float(traj.t[end_sample])
    cols = {name: [] for name in PER_STEP_DECIMALS}
    impacts = {r["step"]: r for r in landing_intensities(traj, params)}
    toe_prev = None
    for k in range(last_step + 1):
        toe_x = stance_toe_x(traj, first_sample(traj, k), packs)
        change = 0.0 if toe_prev is None else float(ground.height(toe_x) - ground.height(toe_prev))
        toe_prev = toe_x
        t0 = float(traj.step_start_times[k])
        t1 = (float(traj.step_start_times[k + 1]) if k + 1 < len(traj.step_start_times)
              and k < last_step else t_end)
        speed = (float((np.interp(t1, traj.t, hip_x) - np.interp(t0, traj.t, hip_x)) / (t1 - t0))
                 if t1 > t0 else None)
        reading = traj.step_start_readings[k]
        contact = touchdown_contact(traj, k, end_sample)
        cols["step"].append(k)
        cols["start_s"].append(t0)
        cols["toe_x_m"].append(toe_x)
        cols["height_change_m"].append(change)
        cols["hip_speed_mps"].append(speed)
        cols["hip_rate_start_mps"].append(float(reading.dq[L.HIP_X]))
        cols["torso_rad"].append(float(reading.q[L.TORSO]))
        cols["torso_rate_radps"].append(float(reading.dq[L.TORSO]))
        cols["td_impact_ns"].append(impacts.get(k, {}).get("intensity_Ns"))
        cols["td_impact_window_ns"].append(impacts.get(k, {}).get("window_Ns"))
        for name, value in zip(("td_liftoffs", "td_airborne_s", "td_peak_force_n"),
                               contact if contact is not None else (None, None, None)):
            cols[name].append(value)
    cols["same_sign_run"], cols["same_sign_change_m"] = same_sign_runs(cols["height_change_m"])
    return {name: [v if v is None or digits is None else round(v, digits) for v in cols[name]]
            for name, digits in PER_STEP_DECIMALS.items()}


#: steps whose post-impact state a run's record keeps (``post_impact_states``)
POST_IMPACT_STEPS = 3


def post_impact_states(traj, steps: int = POST_IMPACT_STEPS) -> list[dict]:
    """The state at the first sample of each of steps 1..``steps`` (after the impact that
    started it, relabelled): ``{"t", "q", "dq"}`` each, for comparing two integrations."""
    out = []
    for t_step in traj.step_start_times[1:1 + steps]:
        i = int(np.searchsorted(traj.t, t_step - 1e-9))
        if i < len(traj.t):
            out.append({"t": float(traj.t[i]), "q": traj.q[i].tolist(),
                        "dq": traj.dq[i].tolist()})
    return out
