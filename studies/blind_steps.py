"""``python -m studies.blind_steps drops|rises``: the finite-state machine walks blind drops of
several heights, or blind rises at many riser positions, on the detailed model, with a choice
of its step modes' numbers; the measurements behind the fsm controller's choices of Theta^SD
and Theta^SU (``robustwalk.controllers.fsm``, docs/controllers.md "The fsm controller").

Drops are ``step:-H`` (the riser at x = 1 m); rises of each height stand at each riser
position. ``--thetas detailed|design|thesis`` picks the set of the three Thetas
(``controllers.fsm.THETA_SETS``: the detailed protocol's optima, the default as the fsm's; the
design protocol's; the thesis's (5.15)/(6.3)/(6.10)), and ``--sd``/``--su``/``--rc`` one
reflex's from another set, each scheduled as its own set schedules it
(``fsm.SCHEDULE_FULL``); ``--no-schedule`` walks Theta^SD unscheduled, and ``--factor F``
divides the integration step by F (the check that a verdict holds at a finer step). Per walk:
outcome, cause, steps, the mode sequence and the torso's largest peak-to-peak from the fourth
step on.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass

import numpy as np

from robustwalk.cli import (UsageError, add_json_argument, emit_report, make_parser, number,
                            positive_int, run_cli)
from robustwalk.controllers.fsm import DEFAULT_THETAS, THETA_SETS as THETAS
from robustwalk.controllers.fsm_logic import Mode
from robustwalk.simulator.outcomes import Outcome

KINDS = ("drops", "rises")
#: the drops (m) and rises (m) walked by default, and the riser positions of the rises (m)
DEFAULT_DROPS = (0.06, 0.07, 0.10, 0.15, 0.18, 0.2032, 0.22, 0.25, 0.30, 0.35, 0.40)
DEFAULT_RISES = (0.10, 0.125)
DEFAULT_RISERS = (0.79, 1.19, 0.02)
#: steps a walk is given: drops, rises
DEFAULT_STEPS = {"drops": 12, "rises": 10}
#: the torso's peak-to-peak is taken from this step on (the first steps are the start's)
TORSO_FROM_STEP = 3


@dataclass(frozen=True)
class Choice:
    """The step modes' numbers the machine walks with."""
    sd: str = DEFAULT_THETAS
    su: str = DEFAULT_THETAS
    rc: str = DEFAULT_THETAS
    schedule: bool = True


def machine(gait, choice: Choice):
    """The fsm controller (detailed model) with the chosen Theta^SD, Theta^SU and Theta^RC."""
    from robustwalk.controllers import fsm as F
    from robustwalk.controllers.recovery import Recovery
    from robustwalk.controllers.regular import GAMMA_VC_DETAILED, RegularWalking
    from robustwalk.controllers.step_down import StepDown
    from robustwalk.controllers.step_up import StepUp

    kw = dict(law="pd", gamma_vc=GAMMA_VC_DETAILED, detailed_mods=True)
    sets = {name: F.reflex_thetas(name) for name in {choice.sd, choice.su, choice.rc}}
    ctrls = {Mode.RW: RegularWalking(gait, **kw),
             Mode.SD: StepDown(gait, sets[choice.sd][Mode.SD], **kw),
             Mode.SU: StepUp(gait, sets[choice.su][Mode.SU], **kw),
             Mode.RC: Recovery(gait, sets[choice.rc][Mode.RC], **kw)}
    return F.FsmWalking(gait, step_controllers=ctrls, sd_schedule=choice.schedule,
                        sd_design_drop=F.SCHEDULE_FULL[choice.sd][Mode.SD],
                        sd_schedule_from=F.SCHEDULE_FROM[choice.sd],
                        su_design_rise=F.SCHEDULE_FULL[choice.su][Mode.SU], **kw)


def walk(terrain, label: str, steps: int, factor: int, choice: Choice) -> dict:
    """One blind walk of the machine on ``terrain`` (a :class:`robustwalk.terrain.Terrain`)."""
    from robustwalk.walkspec import WalkSpec, run_walk

    def fsm_with_choice(gait, **_kw):  # the detailed model's law and modifications, fixed
        return machine(gait, choice)

    tr = run_walk(WalkSpec(model="detailed", controller=fsm_with_choice, terrain=terrain,
                           steps=steps, refine=factor)).trajectory
    p2p = tr.torso_p2p_deg()
    return {"terrain": label, "outcome": tr.outcome, "failure": tr.failure, "steps": tr.steps,
            "mode_sequence": tr.mode_sequence,
            "torso_p2p_max_deg": max(p2p[TORSO_FROM_STEP:] or [0.0])}


def terrains(kind: str, heights, risers) -> list[tuple[float, float | None, str, object]]:
    """(height, riser x or None, label, terrain) of every walk: a drop of each height at
    x = 1 m (``risers`` None) or at each riser position, or a rise of each height at each riser
    position."""
    from robustwalk.terrain import from_profile, parse_terrain

    if kind == "drops" and risers is None:
        return [(h, None, f"step:{-h:g}", parse_terrain(f"step:{-h}")) for h in heights]
    lo, hi, dx = risers if risers is not None else DEFAULT_RISERS
    xs = np.round(np.arange(lo, hi + 0.5 * dx, dx), 4)
    sign, word = (-1.0, "drop") if kind == "drops" else (1.0, "rise")
    return [(h, float(x), f"{word} {h:g} m at {x:g} m",
             from_profile([{"x": 0.0, "h": 0.0}, {"x": float(x), "h": sign * h}]))
            for h in heights for x in xs]


def study(kind: str, *, heights=None, risers=None, choice: Choice = Choice(),
          steps: int | None = None, factor: int = 1, jobs: int = 1,
          progress: bool = True) -> dict:
    """Every walk of ``kind`` (module docstring): the walks, and per height how many
    completed."""
    from joblib import Parallel, delayed
    from tqdm import tqdm

    heights = tuple(heights) if heights is not None else (
        DEFAULT_DROPS if kind == "drops" else DEFAULT_RISES)
    steps = steps or DEFAULT_STEPS[kind]
    todo = terrains(kind, heights, risers)
    tasks = (delayed(walk)(terrain, label, steps, factor, choice)
             for _, _, label, terrain in todo)
    walks = list(tqdm(Parallel(n_jobs=jobs, return_as="generator")(tasks), total=len(todo),
                      desc=kind, file=sys.stderr, disable=not progress))
    for (h, x, _, _), w in zip(todo, walks):
        w.update({"height_m": h, "riser_x_m": x})
    completed = {f"{h:g}": sum(w["outcome"] == Outcome.COMPLETED for w in walks
                               if w["height_m"] == h)
                 for h in heights}
    return {"kind": kind, "sd": choice.sd, "su": choice.su, "rc": choice.rc,
            "schedule": choice.schedule,
            "steps": steps, "factor": factor, "walks": walks, "completed": completed}


def format_result(result: dict) -> str:
    """One line per walk, then per height how many completed."""
    kind = result["kind"][:-1]
    lines = []
    for w in result["walks"]:
        where = f" at {w['riser_x_m']:.2f} m" if w["riser_x_m"] is not None else ""
        lines.append(f"{kind} {w['height_m']:.4f} m{where}: {w['outcome']} {w['failure'] or ''} "
                     f"steps={w['steps']} modes={'-'.join(w['mode_sequence'])} "
                     f"torso_p2p={w['torso_p2p_max_deg']:.1f}")
    for h, n in result["completed"].items():
        total = sum(f"{w['height_m']:g}" == h for w in result["walks"])
        lines.append(f"{kind} {h} m: {n} of {total} completed")
    return "\n".join(lines)


def _heights(text: str) -> tuple[float, ...]:
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        raise UsageError(f"argument --heights: comma-separated numbers (m), not {text!r}") from None
    if not all(0.0 < v <= 0.5 for v in values):
        raise UsageError(f"argument --heights: each must be in (0, 0.5] m (a riser is at most "
                         f"half a leg), got {text}")
    return values


def _risers(text: str) -> tuple[float, float, float]:
    try:
        lo, hi, dx = (float(v) for v in text.split(":"))
    except ValueError:
        raise UsageError(f"argument --risers: FIRST:LAST:STEP in m, not {text!r}") from None
    if not (0.3 <= lo <= hi <= 5.0 and dx > 0.0 and (hi - lo) / dx <= 1000):
        raise UsageError(f"argument --risers: 0.3 <= FIRST <= LAST <= 5 m, STEP > 0, at most 1000 "
                         f"positions, got {text}")
    return lo, hi, dx


def main(argv: list[str] | None = None) -> int:
    parser = make_parser("python -m studies.blind_steps",
                         "The fsm controller on blind drops or rises (detailed model).")
    parser.add_argument("kind", choices=KINDS, help="drops (step:-H) or rises at each position")
    parser.add_argument("--heights", default=None, metavar="H,...",
                        help="heights (m); default: drops "
                             f"{','.join(f'{h:g}' for h in DEFAULT_DROPS)}, rises "
                             f"{','.join(f'{h:g}' for h in DEFAULT_RISES)}")
    parser.add_argument("--risers", default=None, metavar="FIRST:LAST:STEP",
                        help="riser positions (m); default: rises at "
                             f"{':'.join(f'{v:g}' for v in DEFAULT_RISERS)}, drops at x = 1 m "
                             "only")
    parser.add_argument("--thetas", choices=THETAS, default=DEFAULT_THETAS,
                        help="the set of the three Thetas (default %(default)s)")
    parser.add_argument("--sd", choices=THETAS, default=None, help="Theta^SD's set (--thetas)")
    parser.add_argument("--su", choices=THETAS, default=None, help="Theta^SU's set (--thetas)")
    parser.add_argument("--rc", choices=THETAS, default=None, help="Theta^RC's set (--thetas)")
    parser.add_argument("--no-schedule", action="store_true", help="Theta^SD unscheduled")
    parser.add_argument("--steps", type=number(int, 1, 200), default=None,
                        help="steps per walk (default: 12 drops, 10 rises)")
    parser.add_argument("--factor", type=number(int, 1, 64, why="a finer step is hours per walk"),
                        default=1, help="divide the integration step by this")
    parser.add_argument("--jobs", type=positive_int, default=1, help="joblib workers")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    add_json_argument(parser)

    def body(args) -> int:
        from robustwalk.jitcache import announce_compilation

        heights = _heights(args.heights) if args.heights is not None else None
        risers = _risers(args.risers) if args.risers is not None else (
            DEFAULT_RISERS if args.kind == "rises" else None)
        announce_compilation()
        result = study(args.kind, heights=heights, risers=risers,
                       choice=Choice(args.sd or args.thetas, args.su or args.thetas,
                                     args.rc or args.thetas, not args.no_schedule),
                       steps=args.steps, factor=args.factor, jobs=args.jobs,
                       progress=not args.no_progress)
        emit_report(result, args.json, format_result)
        return 0

    return run_cli(parser, body, argv)


if __name__ == "__main__":
    raise SystemExit(main())
