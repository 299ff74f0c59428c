"""``python -m studies.recovery_walks``: the late-trip walks of docs/controllers.md ("Recovery
controller (Sec. 6.2.1)"): on the
detailed model rw walks into a 10 cm riser and trips late (``robustwalk.reflexes.theta_rc``'s
protocol); then either rw throughout, or RC (``controllers.recovery.Recovery``, the stored
Theta^RC) for the one step after t1 and rw again, switched in by :class:`RecoveryAtStep`, a
test harness (not the FSM) that knows which step follows the trip. Per walk: the trip's s and
q_abs, the verdict, each step's mode and torso peak-to-peak, and the step after t1's figures.

    python -m studies.recovery_walks [--factor 16] [--band] [--json [FILE]]

``--factor`` divides the integration step (8 RK4 substeps per 1 ms sample by default);
``--band`` walks every riser position of the stored scan's late-trip band, not only the
protocol's.
"""

from __future__ import annotations

import json

import numpy as np

from robustwalk import layout as L
from robustwalk.cli import add_json_argument, emit_report, make_parser, number, run_cli
from robustwalk.controllers.registry import make_controller
from robustwalk.controllers.recovery import RECOVERY_PATH, Recovery, load_theta
from robustwalk.controllers.regular import GAMMA_VC_DETAILED
from robustwalk.controllers.step_up import SwitchAtStep
from robustwalk.gait import load_gait
from robustwalk.reflexes import theta_rc as R

STEPS = 8


class RecoveryAtStep(SwitchAtStep):
    """``first`` for every step but step ``at``, which ``then`` walks (one step, not on)."""

    def _pick(self, sensors):
        return self._then if sensors.step == self._at else self._first


def walk(gait, riser_x: float, rc: bool, factor: int) -> dict:
    rw = make_controller("rw", gait, model="detailed")
    ctrl = rw
    if rc:
        # the step after t1: the trip happens in the protocol's trip step (the same rw walk)
        k = R.trip_walk(gait, riser_x).trip_step + 1
        then = Recovery(gait, load_theta(), law="pd", gamma_vc=GAMMA_VC_DETAILED,
                        detailed_mods=True)
        ctrl = RecoveryAtStep(rw, then, at=k)
    trip = R.trip_walk(gait, riser_x, steps=STEPS, factor=factor, controller=ctrl)
    tr = trip.trajectory
    k1 = trip.trip_step + 1 if trip.trip_step is not None else None
    after = None
    if k1 is not None and k1 <= tr.steps:
        n = len(tr.t) - 1
        sel = np.flatnonzero(tr.step[:n] == k1)
        qt, fn = tr.q[sel, L.TORSO], tr.grf[sel, 1]
        after = {"step": k1, "mode": tr.step_modes[k1],
                 "duration": float(tr.t[sel[-1]] - tr.step_start_times[k1]),
                 "torso_p2p_deg": float(np.degrees(qt.max() - qt.min())),
                 "min_Fn": float(fn.min()), "unloaded_fraction": float((fn <= 1.0).mean()),
                 "max_torso_rate_deg_s": float(np.degrees(np.abs(tr.dq[sel, L.TORSO]).max())),
                 "completed": bool(tr.steps > k1)}
    return {"riser_x": riser_x, "controller": "rc" if rc else "rw", "factor": factor,
            "trip": trip.contact, "landing": trip.landing(), "outcome": tr.outcome,
            "failure": tr.failure, "steps": tr.steps, "modes": list(tr.step_modes),
            "torso_p2p_deg": [round(v, 3) for v in tr.torso_p2p_deg()], "after_t1": after}


def study(factor: int = 1, *, band: bool = False) -> dict:
    """rw, and RC for the step after t1, at the stored protocol's riser (or, with ``band``,
    at every riser of the stored scan's late-trip band)."""
    gait = load_gait()
    with open(RECOVERY_PATH) as fh:
        stored = json.load(fh)["trip"]
    xs = ([r["riser_x"] for r in stored["scan"] if r["late"] and r["on_lower_tread"]]
          if band else [stored["riser_x"]])
    return {"factor": factor, "protocol_riser_x": stored["riser_x"],
            "walks": [walk(gait, x, rc, factor) for x in xs for rc in (False, True)]}


def format_walks(result: dict) -> str:
    """One line per walk: the verdict and the step after t1."""
    lines = []
    for w in result["walks"]:
        after = w["after_t1"] or {}
        p2p = after.get("torso_p2p_deg")
        lines.append(f"riser {w['riser_x']:.3f} m, {w['controller']} (h/{w['factor']}): "
                     f"{w['outcome']} {w['failure'] or ''} steps={w['steps']}; the step after "
                     f"t1: {after.get('mode')}, torso p2p "
                     f"{'n/a' if p2p is None else f'{p2p:.1f} deg'}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = make_parser("python -m studies.recovery_walks",
                         "rw's late trip over a 10 cm riser, and the recovery controller for "
                         "the step after it (detailed model).")
    parser.add_argument("--factor", type=number(int, 1, 64, why="a finer step is hours per walk"),
                        default=1, help="divide the integration step by this")
    parser.add_argument("--band", action="store_true", help="every riser of the late-trip band")
    add_json_argument(parser)

    def body(args) -> int:
        from robustwalk.jitcache import announce_compilation

        announce_compilation()
        result = study(args.factor, band=args.band)
        emit_report(result, args.json, format_walks)
        return 0

    return run_cli(parser, body, argv)


if __name__ == "__main__":
    raise SystemExit(main())
