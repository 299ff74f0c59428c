"""The 20 cm step-down walks of docs/controllers.md ("Step-down controller (Sec. 5.2)"):
rw, and rw with SD switched in blind (``controllers.step_down.BlindStepDown``) with (5.15)
and with the stored Theta^SD, on the detailed model, terrain ``step:-0.20``; per step after
the drop its mode, duration, torso peak-to-peak, min/max F_n, max |F_t/F_n| over the samples
with F_n > 1 N, the fraction with F_n <= 1 N, and peak |dq_T|; the verdict.

    PYTHONPATH=. python scripts/step_down_walks.py [--factor 16]

``--factor`` divides the integration step (8 RK4 substeps per 1 ms sample by default), as
``studies.convergence`` does. Prints one JSON object.
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from robustwalk import layout as L
from robustwalk.controllers import make_controller
from robustwalk.controllers.regular import GAMMA_VC_DETAILED
from robustwalk.controllers.section import height_change_estimate
from robustwalk.controllers.step_down import THETA_THESIS, BlindStepDown, load_theta
from robustwalk.gait import load_gait
from robustwalk.gait.start import detailed_start
from robustwalk.simulator import DetailedModel, SimOptions, simulate
from robustwalk.terrain import parse_terrain


def walk(name: str, factor: int, steps: int = 8) -> dict:
    gait = load_gait()
    ter = parse_terrain("step:-0.20")
    if name == "rw":
        ctrl = make_controller("rw", gait, model="detailed")
    else:
        theta = THETA_THESIS if name == "sd_thesis" else load_theta()
        ctrl = BlindStepDown(gait, theta, law="pd", gamma_vc=GAMMA_VC_DETAILED,
                             detailed_mods=True)
    det, _ = detailed_start(gait, ter)
    opts = SimOptions(detailed_substeps=SimOptions().detailed_substeps * factor)
    tr = simulate(DetailedModel(), ctrl, det, terrain=ter, steps=steps, options=opts)
    n = len(tr.t) - 1
    # the step the landing on the lower tread began (the blind estimate, as BlindStepDown's)
    drop_step = next(k for k, r in enumerate(tr.step_start_readings)
                     if k > 0 and height_change_estimate(r.q, None, r.stance) < -0.05)
    rows = []
    for k in range(drop_step, tr.steps + (1 if tr.outcome == "fell" else 0)):
        sel = np.flatnonzero(tr.step[:n] == k)
        if not len(sel):
            continue
        fx, fn = tr.grf[sel, 0], tr.grf[sel, 1]
        ok = fn > 1.0
        qt = tr.q[sel, L.TORSO]
        rows.append({"step": k, "mode": tr.step_modes[k],
                     "duration": float(tr.t[sel[-1]] - tr.step_start_times[k]),
                     "torso_p2p_deg": float(np.degrees(qt.max() - qt.min())),
                     "min_Fn": float(fn.min()), "max_Fn": float(fn.max()),
                     "max_friction_ratio_loaded": (float((np.abs(fx[ok]) / fn[ok]).max())
                                                   if ok.any() else None),
                     "unloaded_fraction": float((~ok).mean()),
                     "max_torso_rate_deg_s": float(np.degrees(np.abs(tr.dq[sel, L.TORSO]).max()))})
    return {"controller": name, "outcome": tr.outcome, "failure": tr.failure, "steps": tr.steps,
            "modes": list(tr.step_modes), "torso_p2p_deg": tr.torso_p2p_deg(),
            "after_drop": rows}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--factor", type=int, default=1, help="divide the integration step by this")
    a = p.parse_args()
    print(json.dumps({"factor": a.factor,
                      "walks": [walk(n, a.factor) for n in ("rw", "sd_thesis", "sd_stored")]},
                     indent=1))


if __name__ == "__main__":
    main()
