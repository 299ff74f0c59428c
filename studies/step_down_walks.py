"""``python -m studies.step_down_walks``: the blind step-down walks of docs/controllers.md
("Step-down controller (Sec. 5.2)") on the
detailed model: rw, and rw with SD switched in blind (``controllers.step_down.BlindStepDown``) with
(5.15) or the stored Theta^SD, with and without Sec. 5.3's (B) swing raise and (C) transition step.
Per walk: the verdict, the mode sequence, the steps walked after the drop, and of the step after the
drop (the SD step) its torso peak-to-peak and the impact intensity (``robustwalk.impact_intensity``,
Fig. 5.4) of the landing that began it (on the lower tread, t1) and of the one that ended it (t2);
per step after the drop its mode, duration, torso peak-to-peak, min F_n, max |F_t/F_n| over the
samples with F_n > 1 N, the fraction with F_n <= 1 N, peak |dq_T|, and how far the swing toe slid
along the platform (behind the riser, its toe switch closed: the scuff of (B)) and its normal-force
impulse there from 10 ms into the step on (the old stance toe's own unloading excluded).

``--h4 SEED COUNT`` instead walks the App. H.4 terrains ``random:SEED`` .. ``random:SEED+COUNT-1``
with rw and with BlindStepDown (stored Theta^SD, (B), (C)) and reports, per terrain, whether SD
was switched in, whether the two walks are equal bit for bit (torques and states) and both
verdicts. Each walk is walked at every ``--factor`` (integration step
divided by it).

    python -m studies.step_down_walks [--factor 1,16] [--terrain course:stepdown20]
        [--controllers rw,sd_thesis,sd_thesis_B,sd_thesis_BC,sd_stored_BC] [--steps 10]
        [--sensing exact|realistic] [--h4 SEED:COUNT] [--json [FILE]]
"""

from __future__ import annotations

import numpy as np

from robustwalk import layout as L
from robustwalk.cli import (UsageError, add_json_argument, emit_report, make_parser, number,
                            run_cli)
from robustwalk.controllers.registry import make_controller
from robustwalk.controllers.regular import GAMMA_VC_DETAILED
from robustwalk.kinematics import height_change_estimate
from robustwalk.controllers.step_down import THETA_THESIS, BlindStepDown, load_theta
from robustwalk.gait import load_gait
from robustwalk.gait.start import detailed_start
from robustwalk.impact_intensity import landing_intensities
from robustwalk.kinematics import toe_position
from robustwalk.params import SAMPLE_PERIOD, MabelParams
from robustwalk.simulator import DetailedModel, SimOptions, simulate
from robustwalk.terrain import parse_terrain
from robustwalk.walkspec import WalkSpec, run_walk
from robustwalk.controllers.fsm_logic import Mode

#: name -> (Theta^SD, (B), (C)); "rw" is rw alone
CONTROLLERS = {
    "sd_thesis": ("thesis", False, False),
    "sd_thesis_B": ("thesis", True, False),
    "sd_thesis_C": ("thesis", False, True),
    "sd_thesis_BC": ("thesis", True, True),
    "sd_stored": ("stored", False, False),
    "sd_stored_B": ("stored", True, False),
    "sd_stored_BC": ("stored", True, True),
}
P_SYM = L.pack(MabelParams().symmetric())
DEFAULT = ("rw", "sd_thesis", "sd_thesis_B", "sd_thesis_BC", "sd_stored_BC")


def controller(name: str, gait, sensing: str = "exact"):
    if name == "rw":
        return make_controller("rw", gait, model="detailed", sensing=sensing)
    which, b, c = CONTROLLERS[name]
    theta = THETA_THESIS if which == "thesis" else load_theta()
    return BlindStepDown(gait, theta, law="pd", gamma_vc=GAMMA_VC_DETAILED, detailed_mods=True,
                         raise_swing=b, transition=c, sensing=sensing)


def walk(name: str, terrain: str, factor: int, steps: int = 10, sensing: str = "exact") -> dict:
    def blind_step_down(gait, *, sensing, **_kw):  # the detailed model's law, fixed
        return controller(name, gait, sensing)

    spec = WalkSpec(model="detailed", controller=blind_step_down, terrain=terrain, steps=steps,
                    sensing=sensing, refine=factor)
    riser_x = float(spec.ground().risers()[0][0])
    tr = run_walk(spec).trajectory
    n = len(tr.t) - 1
    # the step the landing on the lower tread began (the blind estimate, as BlindStepDown's)
    drop_step = next((k for k, r in enumerate(tr.step_start_readings)
                      if k > 0 and height_change_estimate(r.q, None, r.stance) < -0.05), None)
    out = {"controller": name, "terrain": terrain, "factor": factor, "sensing": sensing,
           "outcome": tr.outcome,
           "failure": tr.failure, "steps": tr.steps, "modes": list(tr.step_modes),
           "drop_step": drop_step}
    if drop_step is None:
        return out
    landings = {r["step"]: r for r in landing_intensities(tr)}
    rows = []
    for k in range(drop_step, tr.steps_walked):
        sel = np.flatnonzero(tr.step[:n] == k)
        if not len(sel):
            continue
        fx, fn = tr.grf[sel, 0], tr.grf[sel, 1]
        ok = fn > 1.0
        qt = tr.q[sel, L.TORSO]
        sw_x = np.array([toe_position(np.ascontiguousarray(tr.q[i]), P_SYM, 1)[0] for i in sel])
        drag = (tr.switches[sel, 1] > 0) & (sw_x < riser_x)
        late = drag & (tr.t[sel] >= tr.step_start_times[k] + 0.01)
        rows.append({"step": k, "mode": tr.step_modes[k],
                     "duration": float(tr.t[sel[-1]] - tr.step_start_times[k]),
                     "torso_p2p_deg": float(np.degrees(qt.max() - qt.min())),
                     "min_Fn": float(fn.min()),
                     "max_friction_ratio_loaded": (float((np.abs(fx[ok]) / fn[ok]).max())
                                                   if ok.any() else None),
                     "unloaded_fraction": float((~ok).mean()),
                     "max_torso_rate_deg_s": float(np.degrees(np.abs(tr.dq[sel, L.TORSO]).max())),
                     "swing_drag_m": float(np.ptp(sw_x[drag])) if drag.any() else 0.0,
                     "swing_drag_impulse_Ns": float(tr.grf[sel, 3][late].sum() * SAMPLE_PERIOD),
                     "impact_intensity_Ns": landings.get(k, {}).get("intensity_Ns"),
                     "impact_intensity_window_Ns": landings.get(k, {}).get("window_Ns")})
    sd = rows[0] if rows else {}
    out.update({"steps_after_drop": tr.steps - drop_step,
                "sd_step_torso_p2p_deg": sd.get("torso_p2p_deg"),
                "impact_intensity_t1_Ns": landings.get(drop_step, {}).get("intensity_Ns"),
                "impact_intensity_t2_Ns": landings.get(drop_step + 1, {}).get("intensity_Ns"),
                "impact_intensity_window_t1_Ns": landings.get(drop_step, {}).get("window_Ns"),
                "impact_intensity_window_t2_Ns": landings.get(drop_step + 1, {}).get(
                    "window_Ns"),
                "riser_x": riser_x, "after_drop": rows})
    return out


def h4_pair(terrain: str, factor: int, steps: int) -> dict:
    """rw and BlindStepDown (stored Theta^SD, (B), (C)) on one terrain: equal bit for bit?"""
    gait = load_gait()
    ter = parse_terrain(terrain)
    opts = SimOptions().refined("detailed", factor)
    runs = []
    for name in ("rw", "sd_stored_BC"):
        det, _ = detailed_start(gait, ter)
        runs.append(simulate(DetailedModel(), controller(name, gait), det, terrain=ter,
                             steps=steps, options=opts))
    a, b = runs
    same = a.u.shape == b.u.shape and bool(np.array_equal(a.u, b.u) and np.array_equal(a.q, b.q))
    sd_steps = [k for k, m in enumerate(b.step_modes) if m == Mode.SD]
    return {"terrain": terrain, "factor": factor, "sd_steps": sd_steps,
            "bit_for_bit": same, "rw": [a.outcome, a.failure, a.steps],
            "blind_step_down": [b.outcome, b.failure, b.steps]}


def _list(text: str, option: str, kind=str) -> list:
    try:
        values = [kind(v) for v in text.split(",") if v]
    except ValueError:
        raise UsageError(f"argument {option}: comma-separated values, not {text!r}") from None
    if not values:
        raise UsageError(f"argument {option}: give at least one value")
    return values


def study(terrains, *, controllers, factors, steps: int = 10, sensing: str = "exact") -> dict:
    """Every (terrain, controller, factor) walk (:func:`walk`)."""
    return {"walks": [walk(c, t, f, steps, sensing) for t in terrains for c in controllers
                      for f in factors]}


def h4_study(seed: int, count: int, factors, steps: int = 10) -> dict:
    """:func:`h4_pair` on ``random:seed`` .. ``random:seed+count-1`` at every factor."""
    return {"h4": [h4_pair(f"random:{seed + i}", f, steps) for i in range(count)
                   for f in factors]}


def format_result(result: dict) -> str:
    """One line per walk (or per H.4 pair)."""
    lines = [f"{w['terrain']} {w['controller']} (h/{w['factor']}): {w['outcome']} "
             f"{w['failure'] or ''} steps={w['steps']} modes={' '.join(w['modes'])}"
             for w in result.get("walks", [])]
    lines += [f"{p['terrain']} (h/{p['factor']}): SD steps {p['sd_steps']}, bit for bit "
              f"{p['bit_for_bit']}, rw {p['rw']}, blind step-down {p['blind_step_down']}"
              for p in result.get("h4", [])]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = make_parser("python -m studies.step_down_walks",
                         "rw and the blind step-down controller over a drop (detailed model).")
    parser.add_argument("--factor", default="1", metavar="F,...",
                        help="divide the integration step by each of these (1 to 64)")
    parser.add_argument("--terrain", default="course:stepdown20", metavar="T,...",
                        help="terrains (walk --terrain's specs) with a drop")
    parser.add_argument("--controllers", default=",".join(DEFAULT), metavar="C,...",
                        help=f"of rw, {', '.join(CONTROLLERS)}")
    parser.add_argument("--steps", type=number(int, 1, 200), default=10, help="steps per walk")
    parser.add_argument("--sensing", choices=("exact", "realistic"), default="exact")
    parser.add_argument("--h4", default=None, metavar="SEED:COUNT",
                        help="instead: rw against BlindStepDown (stored Theta^SD, (B), (C)) on "
                             "the H.4 terrains random:SEED.., bit for bit")
    add_json_argument(parser)

    def body(args) -> int:
        from robustwalk.jitcache import announce_compilation
        from robustwalk.terrain import parse_terrain

        factors = _list(args.factor, "--factor", int)
        if not all(1 <= f <= 64 for f in factors):
            raise UsageError(f"argument --factor: each must be 1 to 64, got {args.factor}")
        controllers = _list(args.controllers, "--controllers")
        unknown = [c for c in controllers if c != "rw" and c not in CONTROLLERS]
        if unknown:
            raise UsageError(f"argument --controllers: unknown {', '.join(unknown)}; of rw, "
                             f"{', '.join(CONTROLLERS)}")
        terrains = _list(args.terrain, "--terrain")
        for t in terrains:
            try:
                if not parse_terrain(t).risers():
                    raise ValueError(f"terrain {t!r} has no riser")
            except ValueError as exc:
                raise UsageError(str(exc)) from None
        h4 = None
        if args.h4 is not None:
            try:
                h4 = [int(v) for v in args.h4.split(":")]
                assert len(h4) == 2 and h4[0] >= 0 and 1 <= h4[1] <= 10_000
            except (ValueError, AssertionError):
                raise UsageError(f"argument --h4: SEED:COUNT (SEED >= 0, COUNT 1 to 10000), not "
                                 f"{args.h4!r}") from None
        announce_compilation()
        result = (h4_study(h4[0], h4[1], factors, args.steps) if h4 is not None
                  else study(terrains, controllers=controllers, factors=factors, steps=args.steps,
                        sensing=args.sensing))
        emit_report(result, args.json, format_result)
        return 0

    return run_cli(parser, body, argv)


if __name__ == "__main__":
    raise SystemExit(main())
