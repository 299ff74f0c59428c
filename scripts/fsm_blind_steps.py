"""The detailed-model verification behind the fsm controller's choices of Theta^SD and
Theta^SU (``robustwalk.controllers.fsm``, docs/controllers.md "The fsm controller"): the machine
walks blind drops of several heights, or blind rises at many riser positions, with a choice of
step-mode parameters; each walk's verdict and mode sequence is printed.

    python scripts/fsm_blind_steps.py drops [--heights 0.06,0.07,...] [--sd stored|thesis]
                                            [--no-schedule] [--steps 12] [--factor 1]
    python scripts/fsm_blind_steps.py rises [--heights 0.10,0.125] [--risers 0.79:1.19:0.02]
                                            [--su stored|thesis] [--steps 10] [--factor 1]

``--factor F`` divides the integration step by F (the check that a verdict holds at a finer
step). Drops are ``step:-H`` (the riser at x = 1 m); rises stand at each riser position.
"""

from __future__ import annotations

import argparse

import numpy as np


def machine(gait, sd: str, su: str, schedule: bool):
    """The fsm controller (detailed model) with the chosen Theta^SD and Theta^SU."""
    from robustwalk.controllers import fsm as F
    from robustwalk.controllers.regular import GAMMA_VC_DETAILED
    from robustwalk.controllers.step_down import THETA_THESIS, StepDown, load_theta
    from robustwalk.controllers.step_up import THETA_SU_THESIS, StepUp
    from robustwalk.controllers.step_up import load_theta as load_su

    kw = dict(law="pd", gamma_vc=GAMMA_VC_DETAILED, detailed_mods=True)
    ctrls = F.default_step_controllers(gait, **kw)
    ctrls["SD"] = StepDown(gait, THETA_THESIS if sd == "thesis" else load_theta(), **kw)
    ctrls["SU"] = StepUp(gait, THETA_SU_THESIS if su == "thesis" else load_su(), **kw)
    return F.FsmWalking(gait, step_controllers=ctrls, sd_schedule=schedule, **kw)


def walk(terrain, steps: int, factor: int, **choice):
    from robustwalk.gait import load_gait
    from robustwalk.gait.start import detailed_start
    from robustwalk.simulator import DetailedModel, SimOptions, simulate

    gait = load_gait()
    ctrl = machine(gait, **choice)
    det, _ = detailed_start(gait, terrain)
    opts = SimOptions(detailed_substeps=SimOptions().detailed_substeps * factor)
    tr = simulate(DetailedModel(), ctrl, det, terrain=terrain, steps=steps, options=opts)
    seq = [tr.step_modes[0]] + [e["mode"] for e in tr.mode_changes if e["previous"] is not None]
    p2p = tr.torso_p2p_deg()
    return tr.outcome, tr.failure, tr.steps, "-".join(seq), max(p2p[3:] or [0.0])


def main() -> None:
    from robustwalk.terrain import from_profile, parse_terrain

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("kind", choices=("drops", "rises"))
    ap.add_argument("--heights", default=None, help="comma-separated heights (m)")
    ap.add_argument("--risers", default="0.79:1.19:0.02", help="first:last:step (m), rises")
    ap.add_argument("--sd", choices=("stored", "thesis"), default="thesis")
    ap.add_argument("--su", choices=("stored", "thesis"), default="thesis")
    ap.add_argument("--no-schedule", action="store_true", help="Theta^SD unscheduled")
    ap.add_argument("--steps", type=int, default=None)
    ap.add_argument("--factor", type=int, default=1)
    a = ap.parse_args()
    choice = dict(sd=a.sd, su=a.su, schedule=not a.no_schedule)
    if a.kind == "drops":
        heights = [float(h) for h in (a.heights or "0.06,0.07,0.10,0.15,0.18,0.2032,0.22,"
                                      "0.25,0.30,0.35,0.40").split(",")]
        for h in heights:
            r = walk(parse_terrain(f"step:{-h}"), a.steps or 12, a.factor, **choice)
            print(f"drop {h:.4f} m: {r[0]} {r[1]} steps={r[2]} modes={r[3]} torso_p2p={r[4]:.1f}")
        return
    lo, hi, dx = (float(v) for v in a.risers.split(":"))
    xs = np.round(np.arange(lo, hi + 0.5 * dx, dx), 4)
    for h in [float(v) for v in (a.heights or "0.10,0.125").split(",")]:
        done = 0
        for x in xs:
            ter = from_profile([{"x": 0.0, "h": 0.0}, {"x": float(x), "h": h}])
            r = walk(ter, a.steps or 10, a.factor, **choice)
            done += r[0] == "completed"
            print(f"rise {h:.3f} m at {x:.2f} m: {r[0]} {r[1]} steps={r[2]} modes={r[3]}")
        print(f"rise {h:.3f} m: {done} of {len(xs)} completed")


if __name__ == "__main__":
    main()
