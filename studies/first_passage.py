"""Mean first-passage time on long H.4 ground: how many steps a controller walks before it falls
(Byl and Tedrake 2009, "Metastable walking machines"), past the thesis's pass/fail over 12
risers.

``python -m studies.first_passage --runs N --seed S --risers R --controllers rw[,C...]
[--heights HMIN:HMAX] [--jobs J] [--backend loky|dask|ray] [--scheduler ADDRESS] [--out DIR]
[--json [FILE]]``.

Protocol. Walk i (0 <= i < N) walks ``random:S+i:HMIN:HMAX:R``: H.4's generator with R risers
instead of 12 (:func:`robustwalk.terrain.random_terrain`; R = 100 is about 50 m of rough
ground). Every controller walks every terrain from the stored gait's start. The steps counted
are those on the rough ground: from the first step that lands beyond the first riser up to the
step in which the walk falls (counted) or the last step begun before the stance toe passes the
last riser (the walk is then cut off, *censored*: the ground ran out, not the robot).

Estimate (:func:`studies.statistics.first_passage`): each step on rough ground is taken to fail
with one probability p (the metastable picture: after the start's transient the chance of a
fall does not depend on how long the robot has walked); F falls in S counted steps give
p = F / S and MFPT = S / F steps, with the Clopper-Pearson interval of p inverted. The
assumption is checked, not only made: ``summary.json`` also has the falls in the first and
the second half of each walk's counted steps, whose per-step rates should agree.
"""
from __future__ import annotations

import csv
import io
import math
import sys
import time
from pathlib import Path


from robustwalk.cli import (emit_report, UsageError, add_json_argument, make_output_dir,
                            make_parser, number, output_dir, run_cli, write_json, write_text)
from robustwalk.terrain import random_spec
from studies.statistics import first_passage, wilson_interval

#: risers of a first-passage terrain (H.4's generator; 12 in the thesis's study)
DEFAULT_RISERS = 100
#: riser heights (m): the rougher ground of the outer-loop study, where falls are frequent
#: enough to count in a few thousand steps (H.4's 1.5-5 cm with --heights 0.015:0.05)
DEFAULT_HEIGHTS = (0.02, 0.065)
#: a step length (m) shorter than any the walk takes (the gait's is 0.39 m): the steps a walk
#: is given are the rough ground's length over it plus a few; a walk that has not passed the
#: last riser by then is given twice as many, up to MAX_WALK_STEPS
STEP_LENGTH_LOWER = 0.30
MAX_WALK_STEPS = 2000
CSV_FIELDS = ("walk", "terrain", "controller", "model", "fell", "cause", "rough_steps",
              "steps_walked", "distance_m")


def rough_steps(toes: list[float], first_riser: float, last_riser: float, fell: bool) -> int:
    """The steps on rough ground of a walk whose stance toe stood at ``toes[k]`` (m) at the
    start of step k (module docstring): from the first step k0 whose landing (``toes[k0+1]``)
    is beyond ``first_riser`` to the step it fell in (``fell``: the last step walked) or to the
    last step begun with the stance toe before ``last_riser``."""
    k0 = next((k for k in range(len(toes) - 1) if toes[k + 1] > first_riser), None)
    if fell:
        return len(toes) - k0 if k0 is not None else 1  # the fatal step counted
    if k0 is None:
        return 0
    end = next((k for k in range(len(toes)) if toes[k] > last_riser), len(toes))
    return max(0, end - k0)


def walk_long(walk: int, *, terrain_seed: int, controller: str, model: str, heights, risers: int,
              gain=None, sensing: str = "exact", refine: int = 1,
              integrator: str | None = None) -> dict:
    """One first-passage walk (module docstring): its record. ``refine`` divides the
    integration step (``SimOptions.refined``: the verdict walked again finer); ``integrator``
    is the detailed model's (None: the default)."""
    from robustwalk import layout as L
    from robustwalk.controllers.registry import takes_gain
    from robustwalk.simulator.analysis import stance_toes
    from robustwalk.simulator.outcomes import Outcome
    from robustwalk.walkspec import WalkSpec, run_walk

    t0 = time.perf_counter()
    spec = random_spec(terrain_seed, heights, risers)
    walk_spec = WalkSpec(model=model, controller=controller, terrain=spec, sensing=sensing,
                         gain=gain if takes_gain(controller) else None, refine=refine,
                         integrator=integrator)
    x = walk_spec.ground().risers()[0]
    first, last = float(x[0]), float(x[-1])
    steps = math.ceil(last / STEP_LENGTH_LOWER) + 3
    while True:
        walked = run_walk(walk_spec.replace(steps=steps))
        traj, sim_model = walked.trajectory, walked.model
        toes = stance_toes(traj, sim_model.params)
        fell = traj.outcome != Outcome.COMPLETED
        if fell or toes[-1] > last or steps >= MAX_WALK_STEPS:
            break
        steps = min(2 * steps, MAX_WALK_STEPS)
    passed = toes[-1] > last
    return {"walk": walk, "terrain": spec, "terrain_seed": terrain_seed,
            "controller": controller, "model": model, "fell": bool(fell or not passed),
            "cause": traj.failure if fell else (None if passed else "stalled"),
            "rough_steps": rough_steps(toes, first, last, fell or not passed),
            "steps_walked": int(traj.steps_walked),
            "distance_m": float(traj.q[-1, L.HIP_X] - traj.q[0, L.HIP_X]),
            "wall_s": time.perf_counter() - t0}


def halves(records: list[dict]) -> dict:
    """Falls per counted step in the first and the second half of the walks' counted steps
    (a fall in step n of N counted steps is in the first half when n <= N / 2, with N the
    longest walk's count): the metastable assumption says the two rates agree."""
    n_max = max((r["rough_steps"] for r in records), default=0)
    cut = n_max / 2.0
    out = {}
    for name, test in (("first", lambda n: n <= cut), ("second", lambda n: n > cut)):
        steps = sum(min(r["rough_steps"], cut) if name == "first"
                    else max(0.0, r["rough_steps"] - cut) for r in records)
        falls = sum(r["fell"] and test(r["rough_steps"]) for r in records)
        out[name] = {"steps": float(steps), "falls": int(falls),
                     "p_step": falls / steps if steps else None}
    out["cut_step"] = cut
    return out


def summarise(records: list[dict], controllers: list[str]) -> dict:
    out = {}
    for c in controllers:
        mine = [r for r in records if r["controller"] == c]
        est = first_passage([r["rough_steps"] for r in mine], [r["fell"] for r in mine])
        causes = {}
        for r in mine:
            if r["fell"]:
                causes[r["cause"]] = causes.get(r["cause"], 0) + 1
        out[c] = {**est, "causes": causes, "halves": halves(mine),
                  "walks_fell_ci95": wilson_interval(sum(r["fell"] for r in mine), len(mine))}
    return out


def run_study(runs: int, *, seed: int, controllers: list[str], model: str = "detailed",
              heights=DEFAULT_HEIGHTS, risers: int = DEFAULT_RISERS, jobs: int = 1,
              backend_name: str = "loky", scheduler: str | None = None, gain=None,
              progress: bool = True, sensing: str = "exact", refine: int = 1,
              integrator: str | None = None) -> dict:
    """Every (terrain, controller) walked (module docstring); the summary: per controller the
    MFPT with its interval, the falls by cause, the halves check; and every walk's record in
    walk order (``walks``), whatever the backend, the workers or the order of completion."""
    from joblib import Parallel, delayed
    from tqdm import tqdm

    from poincare.parallel import backend

    t0 = time.perf_counter()
    heights = tuple(float(h) for h in heights)
    tasks = [(i, seed + i, c) for i in range(runs) for c in controllers]
    with backend(backend_name, scheduler, jobs) as n_jobs:
        results = Parallel(n_jobs=n_jobs, return_as="generator_unordered")(
            delayed(walk_long)(i, terrain_seed=s, controller=c, model=model, heights=heights,
                               risers=risers, gain=gain, sensing=sensing, refine=refine,
                               integrator=integrator)
            for i, s, c in tasks)
        done = {}
        with tqdm(total=len(tasks), desc="first passage", unit="walk", file=sys.stderr,
                  disable=not progress) as bar:
            for r in results:
                done[(r["walk"], r["controller"])] = r
                bar.update(1)
    records = [done[(i, c)] for i, _s, c in tasks]
    from robustwalk.simulator import SimOptions

    return {"model": model, "sensing": sensing, "refine": int(refine),
            "integration": SimOptions().with_integrator(integrator).refined(model, refine)
                           .integration(model), "runs": runs,
            "seed": seed, "risers": risers, "heights_m": list(heights),
            "controllers": summarise(records, controllers),
            "counted": "steps on rough ground: from the first landing beyond the first riser "
                       "to the fall, or to the last step begun before the last riser",
            "interval": "Clopper-Pearson 95 % on the per-step failure probability, inverted",
            "timing": {"wall_s": time.perf_counter() - t0, "jobs": jobs,
                       "backend": backend_name},
            "walks": [{k: v for k, v in r.items() if k != "wall_s"} for r in records]}


def walks_csv(records: list[dict]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(CSV_FIELDS)
    for r in records:
        w.writerow(["" if r[f] is None else r[f] for f in CSV_FIELDS])
    return buf.getvalue()


def format_table(summary: dict) -> str:
    lines = [f"{'controller':<14}{'walks':>6}{'falls':>6}{'steps':>8}"
             f"{'MFPT (steps, 95 % CI)':>30}  causes"]
    for c, e in summary["controllers"].items():
        if e["mfpt_steps"] is None:
            mfpt = f"> {e['mfpt_interval'][0]:.0f}" if e["mfpt_interval"] else "n/a"
        else:
            hi = e["mfpt_interval"][1]
            mfpt = f"{e['mfpt_steps']:.0f} ({e['mfpt_interval'][0]:.0f}-{hi:.0f})"
        causes = ", ".join(f"{k} {v}" for k, v in sorted(e["causes"].items()))
        lines.append(f"{c:<14}{e['walks']:>6}{e['falls']:>6}{e['steps']:>8}{mfpt:>30}  {causes}")
    h = summary["heights_m"]
    lines.append(f"{summary['model']} model; {summary['runs']} terrains of {summary['risers']} "
                 f"risers of {100 * h[0]:g}-{100 * h[1]:g} cm from random:{summary['seed']}; "
                 + (f"step / {summary['refine']}; " if summary.get("refine", 1) > 1 else "")
                 + f"wall {summary['timing']['wall_s']:.0f} s")
    return "\n".join(lines)


def build_parser():
    from robustwalk.controllers.registry import ALL_CONTROLLERS
    from studies.options import add_walk_arguments, height_range

    ap = make_parser("python -m studies.first_passage", __doc__.split("\n\n")[0],
                     epilog="\n\n".join(__doc__.split("\n\n")[2:]))
    ap.add_argument("--runs", type=number(int, 1, 10_000), default=50,
                    help="terrains (each walked by every controller)")
    ap.add_argument("--seed", type=number(int, 0, 2**32 - 1 - 10_000), default=30_000,
                    help="terrain seed of walk 0; walk i walks random:SEED+i:HMIN:HMAX:RISERS")
    ap.add_argument("--risers", type=number(int, 1, 10_000), default=DEFAULT_RISERS,
                    help="risers per terrain (H.4: 12)")
    ap.add_argument("--heights", default=DEFAULT_HEIGHTS, metavar="HMIN:HMAX", type=height_range,
                    help="riser heights (m)")
    ap.add_argument("--controllers", default="rw,rw+outer,rw+outer+re",
                    help=f"comma-separated, each one of {', '.join(ALL_CONTROLLERS)}")
    add_walk_arguments(ap)
    ap.add_argument("--refine", type=number(int, 1, 64), default=1, metavar="N",
                    help="divide the integration step by N (the study's verdicts walked again "
                         "finer, as studies.recheck does with 16)")
    ap.add_argument("--out", default=None, metavar="DIR", type=output_dir,
                    help="directory for summary.json and walks.csv, created if missing")
    ap.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    add_json_argument(ap)
    return ap


def body(args) -> int:
    from poincare.parallel import BackendError, check_backend
    from robustwalk.jitcache import announce_compilation
    from studies.options import check_gain, parse_controllers

    controllers = parse_controllers(args.controllers)
    heights = args.heights
    try:
        check_backend(args.backend, args.scheduler)
    except BackendError as exc:
        raise UsageError(str(exc)) from None
    if args.gain is not None:
        check_gain(args.gain)
    announce_compilation()
    try:
        summary = run_study(args.runs, seed=args.seed, controllers=controllers, model=args.model,
                            heights=heights, risers=args.risers, jobs=args.jobs,
                            backend_name=args.backend, scheduler=args.scheduler, gain=args.gain,
                            progress=not args.no_progress, sensing=args.sensing,
                            refine=args.refine, integrator=args.integrator)
    except BackendError as exc:
        raise UsageError(str(exc)) from None
    if args.out:
        out = Path(args.out)
        make_output_dir(out)
        write_json(out / "summary.json", summary)
        write_text(out / "walks.csv", walks_csv(summary["walks"]))
    emit_report(summary, args.json, lambda _: format_table(summary))
    return 0


def main(argv: list[str] | None = None) -> int:
    return run_cli(build_parser(), body, argv)


if __name__ == "__main__":
    sys.exit(main())
