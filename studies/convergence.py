"""Walk verdicts at the default integration step and at finer ones (issue: converged verdicts).

Every number the outer loop and the random-terrain study rest on is a verdict of the detailed
model: whether a walk completes, why it fell, and the post-impact states. A verdict is a
measurement of the integrator as much as of the robot, so this study walks a fixed set of
terrains with ``rw`` on the detailed model at the default step and at 1/2, 1/4 and 1/16 of it
(``SimOptions.detailed_substeps`` multiplied; the contact refinement of ``models.detailed.step``
refines with it), and tabulates outcome, failure cause, distance and the post-impact reading of
the first three steps.

A terrain *agrees* when outcome and failure cause are the same at every step size. The
post-impact readings (the 13 encoder-visible coordinates (3.27) and their rates at the first
sample after each relabelling) are compared between the default and the finest step; the
tolerances ``POSITION_TOL`` and ``RATE_TOL`` are the ones this study holds them to.
"""

from __future__ import annotations

import sys
import time

import numpy as np

from robustwalk.cli import emit_report, UsageError, add_json_argument, make_parser, number, run_cli

#: flat ground, step-downs 2-20 cm and step-ups 2-12 cm, each about 1 m ahead
TERRAINS = ("flat", "step:-0.02", "step:-0.04", "step:-0.06", "step:-0.08", "step:-0.10",
            "step:-0.12", "step:-0.15", "step:-0.20", "step:0.02", "step:0.04", "step:0.06",
            "step:0.08", "step:0.10", "step:0.12")
FACTORS = (1, 2, 4, 16)  # the default step divided by these
STEPS = 12
POST_IMPACT_STEPS = 3
POSITION_TOL = 1.0e-3  # rad (m for the hip): post-impact positions, default vs finest step
RATE_TOL = 0.1  # rad/s (m/s): post-impact rates


def walk_at(terrain: str, factor: int, steps: int = STEPS) -> dict:
    """One rw walk on the detailed model with the integration step divided by ``factor``."""
    from robustwalk.walkspec import WalkSpec, run_walk

    spec = WalkSpec(model="detailed", controller="rw", terrain=terrain, steps=steps,
                    refine=factor)
    options = spec.sim_options()
    t0 = time.perf_counter()
    traj = run_walk(spec).trajectory
    wall = time.perf_counter() - t0
    post = []
    for t_step in traj.step_start_times[1:1 + POST_IMPACT_STEPS]:
        i = int(np.searchsorted(traj.t, t_step - 1e-9))
        if i < len(traj.t):
            post.append({"t": float(traj.t[i]), "q": traj.q[i].tolist(), "dq": traj.dq[i].tolist()})
    return {"terrain": terrain, "factor": factor,
            "step_s": options.integration_step("detailed"),
            "outcome": traj.outcome, "failure": traj.failure, "steps": traj.steps,
            "distance": traj.distance, "duration": traj.duration, "wall_s": wall,
            "post_impact": post}


def _compare(runs: list[dict]) -> dict:
    """Agreement of one terrain's runs (ordered by factor): verdicts and post-impact states."""
    default, finest = runs[0], runs[-1]
    agree = all((r["outcome"], r["failure"]) == (default["outcome"], default["failure"])
                for r in runs)
    n = min(len(default["post_impact"]), len(finest["post_impact"]))
    dq_pos = dq_rate = 0.0
    dt_step = 0.0
    for a, b in zip(default["post_impact"][:n], finest["post_impact"][:n]):
        dq_pos = max(dq_pos, float(np.max(np.abs(np.subtract(a["q"], b["q"])))))
        dq_rate = max(dq_rate, float(np.max(np.abs(np.subtract(a["dq"], b["dq"])))))
        dt_step = max(dt_step, abs(a["t"] - b["t"]))
    same_count = len(default["post_impact"]) == len(finest["post_impact"])
    states_agree = same_count and dq_pos <= POSITION_TOL and dq_rate <= RATE_TOL
    return {"terrain": default["terrain"], "agree": bool(agree), "states_agree": bool(states_agree),
            "outcome": {str(r["factor"]): r["outcome"] for r in runs},
            "failure": {str(r["factor"]): r["failure"] for r in runs},
            "distance": {str(r["factor"]): r["distance"] for r in runs},
            "steps": {str(r["factor"]): r["steps"] for r in runs},
            "wall_s": {str(r["factor"]): r["wall_s"] for r in runs},
            "post_impact_max_position_diff": dq_pos, "post_impact_max_rate_diff": dq_rate,
            "post_impact_max_time_diff": dt_step}


def convergence(terrains=TERRAINS, factors=FACTORS, steps: int = STEPS, jobs: int = 1,
                progress: bool = True) -> dict:
    """Walk every terrain at every step size (in parallel with joblib) and compare."""
    from joblib import Parallel, delayed

    tasks = [(t, f) for t in terrains for f in factors]
    t0 = time.perf_counter()
    gen = Parallel(n_jobs=jobs, return_as="generator")(
        delayed(walk_at)(t, f, steps) for t, f in tasks)
    if progress:
        from tqdm import tqdm

        gen = tqdm(gen, total=len(tasks), desc="convergence", unit="walk", file=sys.stderr)
    runs = list(gen)
    wall = time.perf_counter() - t0
    by_terrain = {t: sorted((r for r in runs if r["terrain"] == t), key=lambda r: r["factor"])
                  for t in terrains}
    rows = [_compare(by_terrain[t]) for t in terrains]
    return {"model": "detailed", "controller": "rw", "steps": steps, "factors": list(factors),
            "default_step_s": runs[0]["step_s"] if runs else None,
            "position_tol": POSITION_TOL, "rate_tol": RATE_TOL,
            "all_agree": all(r["agree"] for r in rows),
            "all_states_agree": all(r["states_agree"] for r in rows),
            "wall_s": wall, "terrains": rows, "runs": runs}


def format_table(result: dict) -> str:
    """The table a person reads: one line per terrain."""
    factors = [str(f) for f in result["factors"]]
    head = f"{'terrain':<12}" + "".join(f"{'h/' + f:>22}"
                                        for f in factors) + "  agree  dpos    drate"
    lines = [head]
    for r in result["terrains"]:
        verdicts = [(r["failure"][f] or r["outcome"][f])[:12] + " %.3f" % r["distance"][f]
                    for f in factors]
        cells = "".join(f"{v:>22}" for v in verdicts)
        lines.append(f"{r['terrain']:<12}{cells}  {'yes' if r['agree'] else 'NO ':<5}"
                     f"  {r['post_impact_max_position_diff']:.1e}  "
                     f"{r['post_impact_max_rate_diff']:.1e}")
    lines.append(f"all verdicts agree: {result['all_agree']}; post-impact states within "
                 f"{result['position_tol']} / {result['rate_tol']}: {result['all_states_agree']}; "
                 f"wall {result['wall_s']:.0f} s")
    return "\n".join(lines)


def _factor(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise UsageError(f"argument --factors: not an integer: {text!r}") from None
    if not 1 <= value <= 64:
        raise UsageError(f"argument --factors: each must be 1-64 (a finer step is hours per "
                         f"walk), got {value}")
    return value


def main(argv=None) -> int:
    ap = make_parser("python -m studies.convergence", __doc__.split("\n\n")[0])
    ap.add_argument("--terrains", default=",".join(TERRAINS),
                    help="comma-separated terrains (flat, step-downs 2-20 cm, step-ups 2-12 cm)")
    ap.add_argument("--factors", default=",".join(map(str, FACTORS)),
                    help="divide the default step by these, 1-64 each; the first must be 1")
    ap.add_argument("--steps", type=number(int, 1, 1000, why="every sample of a walk is recorded"),
                    default=STEPS, help="steps per walk")
    ap.add_argument("--jobs", type=number(int, 1, 256), default=1, help="parallel walks")
    add_json_argument(ap)

    def body(args):
        from robustwalk.terrain import parse_terrain

        terrains = [t.strip() for t in args.terrains.split(",") if t.strip()]
        for t in terrains:
            try:
                parse_terrain(t)
            except ValueError as exc:
                raise UsageError(str(exc)) from None
        factors = [_factor(f) for f in args.factors.split(",") if f.strip()]
        if not factors or factors[0] != 1:
            raise UsageError("argument --factors: must start with 1 (the default step)")
        result = convergence(terrains, factors, args.steps, args.jobs)
        emit_report(result, args.json, lambda _: format_table(result))
        return 0

    return run_cli(ap, body, argv)


if __name__ == "__main__":
    sys.exit(main())
