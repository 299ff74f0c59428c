"""``python -m studies.landings``: where rw's swing leg is when it lands on rough ground, the data
behind the finite-state machine's q_early (``controllers.fsm_logic``, choice (e)).

rw walks the App. H.4 terrains ``random:SEED`` .. ``random:SEED+RUNS-1`` on the detailed model
(training terrains: the default seeds 100-199 are not the study's 9000 on). At every landing
that begins a step the absolute swing-leg angle q_abs = q_LA_sw + q_T of the landed leg is read:
the landed leg is the new stance leg, so it is q_LA_st + q_T of the new step's first reading
(the same instant, relabelled). Reported: the count, the minimum and percentiles, how many
landings the machine's q_early would call early trips, and the s_next_max of (e) that puts
q_early 1 deg below the lowest landing (``fsm_logic.S_NEXT_MAX`` is chosen from it).
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass

import numpy as np

from robustwalk.cli import (add_json_argument, emit_report, make_parser, number, positive_int,
                            run_cli)
from robustwalk.simulator.outcomes import Outcome

#: the training terrains (App. H.4's generator; the study's seeds start at 9000)
DEFAULT_SEED, DEFAULT_RUNS = 100, 100
#: steps a walk is given (H.4 terrains end 12 risers in, at about 6 m)
DEFAULT_STEPS = 25
#: how far below the lowest landing q_early is put (rad)
MARGIN = math.radians(1.0)


@dataclass(frozen=True)
class Landings:
    """q_abs (rad) at each landing of each walk (``per_walk``: seed, outcome, q_abs list) and
    the figures of the module docstring (``summary``)."""
    per_walk: list
    summary: dict


def landing_angles(seed: int, steps: int) -> tuple[int, str, list[float]]:
    """rw on ``random:seed``: (seed, outcome, q_abs at each landing that began a step)."""
    from robustwalk import layout as L
    from robustwalk.walkspec import WalkSpec, run_walk

    tr = run_walk(WalkSpec(model="detailed", controller="rw", terrain=f"random:{seed}",
                           steps=steps)).trajectory
    q_abs = [float(np.asarray(r.q)[L.LA] + np.asarray(r.q)[L.TORSO])
             for r in tr.step_start_readings[1:]]
    return seed, str(tr.outcome), q_abs


def study(seed: int = DEFAULT_SEED, *, runs: int = DEFAULT_RUNS, steps: int = DEFAULT_STEPS,
          jobs: int = 1, progress: bool = True) -> Landings:
    """rw's landings on ``runs`` H.4 terrains from ``seed`` (module docstring).

    Returns
    -------
    Landings
        ``summary``: ``landings``, ``q_abs_min``, ``q_abs_percentiles`` (0.1, 1, 5, 50 %),
        ``q_early`` and ``below_q_early`` (the machine's threshold for the stored gait),
        ``s_next_max_1deg_below_lowest``, ``falls`` (the seeds whose walk fell).
    """
    from joblib import Parallel, delayed
    from tqdm import tqdm

    from robustwalk.controllers import fsm_logic as FL
    from robustwalk.gait import load_gait

    seeds = range(seed, seed + runs)
    tasks = (delayed(landing_angles)(s, steps) for s in seeds)
    walks = list(tqdm(Parallel(n_jobs=jobs, return_as="generator")(tasks), total=runs,
                      desc="landings", file=sys.stderr, disable=not progress))
    q = np.array([v for _, _, qs in walks for v in qs])
    gait = load_gait()
    thp, thm = float(gait.theta_plus), float(gait.theta_minus)
    q_early = FL.q_early_for(thp, thm)
    summary = {"seed": seed, "runs": runs, "steps": steps, "landings": int(q.size),
               "q_abs_min": float(q.min()) if q.size else None,
               "q_abs_percentiles": (dict(zip(("0.1", "1", "5", "50"),
                                              np.percentile(q, [0.1, 1, 5, 50]).tolist()))
                                     if q.size else None),
               "q_early": q_early, "s_next_max": FL.S_NEXT_MAX,
               "below_q_early": int((q < q_early).sum()),
               "s_next_max_1deg_below_lowest": ((math.pi - (q.min() - MARGIN) - thp)
                                                / (thm - thp)) if q.size else None,
               "falls": [s for s, outcome, _ in walks if outcome != Outcome.COMPLETED]}
    return Landings(walks, summary)


def format_summary(s: dict) -> str:
    """The study's figures in one line."""
    if not s["landings"]:
        return f"no landings on {s['runs']} terrains (every walk fell in its first step)"
    return (f"{s['landings']} landings on {s['runs']} terrains; lowest q_abs "
            f"{s['q_abs_min']:.4f} rad; {s['below_q_early']} below q_early {s['q_early']:.4f} "
            f"rad; s_next_max for 1 deg below the lowest: "
            f"{s['s_next_max_1deg_below_lowest']:.3f} (in use: {s['s_next_max']})")


def main(argv: list[str] | None = None) -> int:
    parser = make_parser("python -m studies.landings",
                         "Where rw's swing leg lands on H.4 ground: the data behind the "
                         "finite-state machine's q_early.")
    parser.add_argument("--seed", type=number(int, 0, 2**32 - 1 - 10_000), default=DEFAULT_SEED,
                        help="the first terrain, random:SEED")
    parser.add_argument("--runs", type=number(int, 1, 10_000, why="each is a detailed walk"),
                        default=DEFAULT_RUNS, help="terrains random:SEED .. random:SEED+RUNS-1")
    parser.add_argument("--steps", type=number(int, 1, 200), default=DEFAULT_STEPS,
                        help="steps per walk")
    parser.add_argument("--jobs", type=positive_int, default=1, help="joblib workers")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    add_json_argument(parser)

    def body(args) -> int:
        from robustwalk.jitcache import announce_compilation

        announce_compilation()
        done = study(args.seed, runs=args.runs, steps=args.steps, jobs=args.jobs,
                     progress=not args.no_progress)
        emit_report({**done.summary, "walks": done.per_walk}, args.json, format_summary)
        return 0

    return run_cli(parser, body, argv)


if __name__ == "__main__":
    raise SystemExit(main())
