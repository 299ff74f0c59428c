"""``python -m studies.recheck DIR``: the verdicts a random-terrain comparison rests on, walked
again at a finer integration step.

A paired comparison (``studies.random_terrain``'s ``paired``, the exact McNemar test) rests on
its discordant terrains: those where one controller fell and the other did not. Each walk of
such a terrain, for both controllers, is walked again with the integration step divided by
``--factor`` (default 16, ``SimOptions.refined``), and its outcome and cause compared with the
stored one (``--falls`` adds every other fall of the study; ``--controllers`` restricts both to
those controllers and their pairs). Reported: each rechecked walk
(seed, controller, stored and refined outcome and cause, whether it held), and the paired
counts and McNemar p-value with the refined verdicts in place of the stored ones. The walks of
an outer-loop controller need the design file they were made with (``--gain``, default the
shipped design; its digest must match the stored runs').
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from robustwalk.cli import (add_gain_argument, UsageError, add_json_argument, emit_report,
                            make_parser, number, run_cli)
from robustwalk.simulator.outcomes import Outcome

#: the default division of the integration step (App. H.4's verdicts, SPEC's rule)
DEFAULT_FACTOR = 16


def _runs(directory: Path, summary: dict) -> dict:
    """(controller, seed) -> the stored record, for the study's controllers and seeds."""
    from studies.storage import run_path

    out = {}
    for controller in summary["controllers"]:
        for seed in summary["terrain_seeds"]:
            path = run_path(directory, summary["model"], controller, seed)
            if path.is_file():
                out[controller, seed] = json.loads(path.read_text())
    return out


def to_check(summary: dict, runs: dict, falls: bool = False) -> list[tuple]:
    """(controller, seed) of every walk on a discordant terrain of any pair (and, with
    ``falls``, of every fall), in the study's order."""
    fell = {key: r["outcome"] != Outcome.COMPLETED for key, r in runs.items()}
    controllers = list(summary["controllers"])
    seeds = set()
    for i, a in enumerate(controllers):
        for b in controllers[i + 1:]:
            seeds |= {s for s in summary["terrain_seeds"]
                      if (a, s) in fell and (b, s) in fell and fell[a, s] != fell[b, s]}
    keys = [(c, s) for s in summary["terrain_seeds"] for c in controllers
            if s in seeds and (c, s) in runs]
    if falls:
        keys += [k for k in ((c, s) for s in summary["terrain_seeds"] for c in controllers)
                 if fell.get(k) and k not in keys]
    return keys


def recheck(directory, factor: int = DEFAULT_FACTOR, gain=None, jobs: int = 1,
            falls: bool = False, progress: bool = True, controllers=None) -> dict:
    """Walk the study in ``directory`` again where its comparison is decided (module
    docstring), for ``controllers`` (default: the study's); returns the report."""
    from joblib import Parallel, delayed
    from tqdm import tqdm

    from studies.random_terrain import design_digest, paired, walk_run

    directory = Path(directory)
    summary = json.loads((directory / "summary.json").read_text())
    if controllers is not None:
        unknown = [c for c in controllers if c not in summary["controllers"]]
        if unknown:
            raise ValueError(f"the study has no {', '.join(unknown)} (it walked "
                             f"{', '.join(summary['controllers'])})")
        summary = {**summary, "controllers": list(controllers),
                   "paired": [p for p in summary.get("paired", [])
                              if p["a"] in controllers and p["b"] in controllers]}
    runs = _runs(directory, summary)
    heights = tuple(summary.get("heights_m") or (0.015, 0.05))
    keys = to_check(summary, runs, falls)
    from robustwalk.controllers.registry import OUTER_LOOP_CONTROLLERS

    digest = design_digest(gain)
    for c, s in keys:
        stored = runs[c, s]["protocol"].get("design_sha256")
        if c in OUTER_LOOP_CONTROLLERS and stored != digest:
            raise ValueError(f"the stored {c} runs were walked with design {stored}, not the "
                             f"given one ({digest}): give their --gain")
    sensing = summary.get("sensing", "exact")
    tasks = [delayed(walk_run)(0, terrain_seed=s, controller=c, model=summary["model"],
                               heights=heights, gain=gain if c in OUTER_LOOP_CONTROLLERS else None,
                               refine=factor, sensing=sensing)
             for c, s in keys]
    results = list(tqdm(Parallel(n_jobs=jobs, return_as="generator")(tasks), total=len(tasks),
                        desc=f"recheck at step / {factor}", file=sys.stderr,
                        disable=not progress))
    walks, refined = [], dict(runs)
    for (c, s), new in zip(keys, results):
        old = runs[c, s]
        walks.append({"terrain_seed": s, "controller": c, "stored": [old["outcome"], old["cause"]],
                      "refined": [new["outcome"], new["cause"]],
                      "held": (old["outcome"], old["cause"]) == (new["outcome"], new["cause"]),
                      "outcome_held": old["outcome"] == new["outcome"]})
        refined[c, s] = new
    records = [dict(refined[c, s], controller=c, terrain_seed=s)
               for s in summary["terrain_seeds"] for c in summary["controllers"]
               if (c, s) in refined]
    return {"directory": str(directory), "factor": int(factor), "rechecked": len(walks),
            "outcomes_held": sum(w["outcome_held"] for w in walks),
            "causes_held": sum(w["held"] for w in walks), "walks": walks,
            "paired_stored": summary.get("paired", []),
            "paired_refined": paired(records, list(summary["controllers"]))}


def summary_text(report: dict) -> str:
    lines = [f"rechecked {report['rechecked']} walks at step / {report['factor']}: outcome held "
             f"in {report['outcomes_held']}, outcome and cause in {report['causes_held']}"]
    for w in report["walks"]:
        if not w["held"]:
            lines.append(f"  random:{w['terrain_seed']} {w['controller']}: {w['stored']} -> "
                         f"{w['refined']}")
    for before, after in zip(report["paired_stored"], report["paired_refined"]):
        lines.append(f"{after['a']} vs {after['b']}: discordant {before['a_fails_b_survives']}/"
                     f"{before['b_fails_a_survives']} (p {before['mcnemar_exact_p']:.3g}) -> "
                     f"{after['a_fails_b_survives']}/{after['b_fails_a_survives']} "
                     f"(p {after['mcnemar_exact_p']:.3g})")
    return "\n".join(lines)


def build_parser():
    ap = make_parser("python -m studies.recheck", __doc__.split("\n\n")[0])
    ap.add_argument("directory", metavar="DIR", help="a studies.random_terrain --out directory")
    ap.add_argument("--factor", type=number(int, 2, 64, why="each factor multiplies the cost"),
                    default=DEFAULT_FACTOR, help="divide the integration step by this")
    add_gain_argument(ap, "that the study's outer-loop runs were walked with")
    ap.add_argument("--falls", action="store_true", help="also every other fall")
    ap.add_argument("--controllers", default=None, metavar="A,B",
                    help="only these of the study's controllers (default: all)")
    ap.add_argument("--jobs", type=number(int, 1, 256), default=1, help="parallel walks")
    ap.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    add_json_argument(ap)
    return ap


def body(args) -> int:
    from robustwalk.jitcache import announce_compilation

    if not (Path(args.directory) / "summary.json").is_file():
        raise UsageError(f"{args.directory}: no summary.json (not a random-terrain study)")
    announce_compilation()
    try:
        controllers = None if args.controllers is None else args.controllers.split(",")
        report = recheck(args.directory, args.factor, args.gain, args.jobs, args.falls,
                         progress=not args.no_progress, controllers=controllers)
    except (OSError, ValueError) as exc:
        raise UsageError(str(exc)) from None
    emit_report(report, args.json, summary_text)
    return 0


def main(argv: list[str] | None = None) -> int:
    return run_cli(build_parser(), body, argv)


if __name__ == "__main__":
    sys.exit(main())
