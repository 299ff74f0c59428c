"""Measurements of the step-up controller SU (Sec. 6.1): rw against SU on the design model's
10 cm step (the optimisation's protocol, ``robustwalk.reflexes.theta_su``), and the detailed model
walking up 10 and 12.5 cm with SU switched in by a small test harness (not an FSM):
:class:`SwitchOnRise` walks rw and, at the start of a step whose new stance toe landed more than
Delta H = 5 cm above the swing toe (the impact that reveals the rise, (7.5)), SU for that one
step, then rw again. Every detailed-model verdict is re-walked with the integration step
divided by 16 (``SimOptions(detailed_substeps=... * 16)``, as ``studies.convergence``).

``python -m studies.step_up [--json [FILE]]`` prints them (a few minutes on one core).
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np

from robustwalk import layout as L
from robustwalk.controllers.regular import GAMMA_VC_DETAILED
from robustwalk.controllers.regular import RegularWalking
from robustwalk.controllers.step_up import (DELTA_H, StepUp, StepUpApproach, SwitchAtStep,
                                            load_theta)
from robustwalk.gait import load_gait
from robustwalk.reflexes import theta_su as G
from robustwalk.kinematics import toe_position
from robustwalk.params import MabelParams
from robustwalk.terrain import step
from robustwalk.walkspec import WalkSpec, run_walk

P_SYM = L.pack(MabelParams().symmetric())
HEIGHTS = (0.10, 0.125)
#: where the riser stands (m; the stance toe starts at 0): the toe's landing relative to the
#: corner decides much, so several
RISER_XS = (0.9, 1.0, 1.1, 1.2)
STEPS = 8
FACTORS = (1, 16)


class SwitchOnRise(SwitchAtStep):
    """rw, and SU for the one step after an impact that landed more than ``rise`` above the
    (new) swing toe. ``approach``: the step before (the stance toe within ``approach_reach`` m
    behind ``riser_x``) walks :class:`StepUpApproach`'s swing row (the design protocol's
    [t0, t1]; needs the riser's place, so it is not blind)."""

    def __init__(self, rw, su, approach=None, riser_x=None, approach_reach=0.55,
                 rise=DELTA_H):
        super().__init__(rw, su, at=10 ** 9)
        self._approach, self._riser_x, self._reach, self._rise = (approach, riser_x,
                                                                  approach_reach, rise)
        self.switches = []

    def _pick(self, sensors):
        q = np.asarray(sensors.q, float)
        st, sw = toe_position(q, P_SYM, 0), toe_position(q, P_SYM, 1)
        if sensors.step >= 1 and st[1] - sw[1] > self._rise:
            self.switches.append((sensors.step, float(st[1] - sw[1])))
            return self._then
        if (self._approach is not None and 0.0 < self._riser_x - st[0] < self._reach):
            return self._approach
        return self._first


def detailed_walk(height: float, factor: int = 1, *, su: bool = True, approach: bool = False,
                  steps: int = STEPS, at: float | None = None) -> dict:
    ground = step(height) if at is None else step(height, at=at)
    x_r = float(ground.risers()[0][0])

    def switch_on_rise(gait, **_kw):  # the detailed model's law and modifications, fixed
        kw = dict(law="pd", gamma_vc=GAMMA_VC_DETAILED, detailed_mods=True)
        rw = RegularWalking(gait, **kw)
        then = StepUp(gait, load_theta(), **kw) if su else RegularWalking(gait, **kw)
        appr = StepUpApproach(gait, **kw) if approach else None
        return SwitchOnRise(rw, then, appr, x_r)

    t0 = time.perf_counter()
    run = run_walk(WalkSpec(model="detailed", controller=switch_on_rise, terrain=ground,
                            steps=steps, refine=factor))
    tr, ctrl = run.trajectory, run.controller
    terminal = next((e for e in tr.events if e.get("terminal")), None)
    starts = [(float(toe_position(np.asarray(r.q, float), P_SYM, 0)[0]),
               float(toe_position(np.asarray(r.q, float), P_SYM, 0)[1]))
              for r in tr.step_start_readings]
    return {"height": height, "riser_x": x_r, "factor": factor, "su": su, "approach": approach,
            "stance_toes": [(round(a, 3), round(b, 3)) for a, b in starts],
            "outcome": tr.outcome, "failure": tr.failure,
            "end": terminal["kind"] if terminal else None, "steps": tr.steps,
            "modes": list(tr.step_modes), "su_switches": ctrl.switches,
            "torso_p2p_deg": [round(v, 2) for v in tr.torso_p2p_deg()],
            "wall_s": time.perf_counter() - t0}


def design_comparison() -> dict:
    """The design protocol (``reflexes.theta_su``): rw without the approach row never lands on
    the tread; from the approach's landing, [t1, t2] on S^H with rw, SU and SU's Theta on rw's
    swing rows; each walk's figures and margins."""
    gait = load_gait()
    theta = load_theta()
    a = G.approach(gait)
    runs = {"rw_without_approach_row": {"outcome": "never lands on the tread",
                                        "failure_kind": G.approach(gait, modified=False)
                                        .failure_kind}}
    for name, th, swing in (("rw_with_approach_row", None, True), ("su", theta, True),
                            ("su_theta_only_rw_swing", theta, False)):
        fig, _ = G.evaluate(gait, th, a, swing_modification=swing)
        runs[name] = {**{k: fig.get(k) for k in ("completed", "torso_p2p_deg",
                                                  "min_normal_force", "max_friction_ratio",
                                                  "qLS_st_t2_deg", "s_t2", "failure")},
                      "margins": G.margins(fig)}
    return runs


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m studies.step_up",
                                 description=__doc__.split("\n")[0])
    ap.add_argument("--json", nargs="?", const="-", default=None, metavar="FILE")
    args = ap.parse_args(argv)
    out = {"design": design_comparison(), "detailed": []}
    for h in HEIGHTS:
        for at in RISER_XS:
            for su, approach in ((False, False), (True, False), (False, True), (True, True)):
                for f in FACTORS:
                    r = detailed_walk(h, f, su=su, approach=approach, at=at)
                    out["detailed"].append(r)
                    print(json.dumps(r), file=sys.stderr)
    text = json.dumps(out, indent=1, default=float)
    if args.json in (None, "-"):
        print(text)
    else:
        import os

        tmp = f"{args.json}.tmp{os.getpid()}"
        with open(tmp, "w") as f:  # never a half-written output: a temporary name, renamed
            f.write(text)
        os.replace(tmp, args.json)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
