"""The landing data behind the finite-state machine's q_early (``controllers.fsm_logic``,
choice (e)): the absolute swing-leg angle q_abs = q_LA_sw + q_T at every landing rw makes on
App. H.4 training terrains, detailed model.

    python scripts/fsm_thresholds.py [--seeds 100:200] [--steps 25] [--jobs 2] [--json FILE]

The landed leg is the new stance leg, so q_abs at the landing is q_LA_st + q_T of the new
step's first reading (the same instant, relabelled). Prints the count, the minimum and
percentiles, how many landings the current Q_EARLY would call early trips, and the
S_NEXT_MAX that puts q_early 1 deg below the lowest landing.
"""

from __future__ import annotations

import argparse
import json
import math

import numpy as np
from joblib import Parallel, delayed


def landings(seed: int, steps: int) -> tuple[int, str, list[float]]:
    from robustwalk import layout as L
    from robustwalk.walk import run_walk

    r, traj, _, _ = run_walk("detailed", "rw", f"random:{seed}", steps)
    q_abs = [float(np.asarray(rd.q)[L.LA] + np.asarray(rd.q)[L.TORSO])
             for rd in traj.step_start_readings[1:]]
    return seed, r["outcome"], q_abs


def main() -> None:
    from robustwalk.controllers import fsm_logic as FL

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="100:200", help="first:last+1 H.4 terrain seeds")
    ap.add_argument("--steps", type=int, default=25)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--json", metavar="FILE")
    a = ap.parse_args()
    lo, hi = (int(v) for v in a.seeds.split(":"))
    runs = Parallel(n_jobs=a.jobs)(delayed(landings)(s, a.steps) for s in range(lo, hi))
    q = np.array([v for _, _, qs in runs for v in qs])
    thp, thm = FL.GAIT_THETA_PLUS, FL.GAIT_THETA_MINUS
    q_target = q.min() - math.radians(1.0)
    s_next = (math.pi - q_target - thp) / (thm - thp)
    out = {"seeds": [lo, hi], "steps": a.steps, "landings": int(q.size),
           "q_abs_min": float(q.min()),
           "q_abs_percentiles": dict(zip(("0.1", "1", "5", "50"),
                                         np.percentile(q, [0.1, 1, 5, 50]).tolist())),
           "q_early": FL.Q_EARLY, "below_q_early": int((q < FL.Q_EARLY).sum()),
           "s_next_max_1deg_below_lowest": s_next,
           "falls": [s for s, o, _ in runs if o != "completed"]}
    print(json.dumps(out, indent=1))
    if a.json:
        with open(a.json, "w") as fh:
            json.dump({**out, "runs": runs}, fh)


if __name__ == "__main__":
    main()
