"""Integrators held to the fine-step reference: the verdicts of the detailed model's
integrators (``simulator.INTEGRATORS``, each at its default step) against RK4 at a sixteenth
of its default step (``REFERENCE_DT``), terrain by terrain.

``python -m studies.integrator_agreement --set convergence|h4|rough [--runs N] [--seed S]
[--controllers rw[,rw+outer]] [--integrators rk4,etdrk4] --out DIR [--jobs J] [--json [FILE]]``

Sets. ``convergence``: ``studies.convergence``'s 15 terrains (flat, drops and rises), rw, 12
steps, the walk's own verdict. ``h4``: ``random:S+i`` for i < N, App. H.4's 1.5-5 cm risers;
``rough``: the same at 2-6.5 cm (``random:SEED:0.02:0.065``); both judged by
``studies.random_terrain``'s completion rule (``walk_run``), seeds from ``SETS`` by default.

Per terrain and integrator: whether outcome and cause are the reference's (*agree*), the
difference of the fall times where both fell, and the largest differences of the post-impact
states of steps 1-3 (the 13 coordinates and their rates; ``random_terrain.post_impact_states``).
Per integrator: agreements out of the terrains, the disagreements named, the medians and maxima
of those differences, and its realtime factor (simulated over wall time of its walks).

Files: ``DIR/<integrator>/runs/detailed/<controller>/<seed>.json`` (``reference`` for the
reference; the convergence set by terrain index), the random-terrain study's records, so a
rerun walks only what is missing.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

from robustwalk.cli import (UsageError, add_json_argument, emit_report, make_output_dir,
                            make_parser, number, output_dir, run_cli, write_json)

#: the reference: RK4 at a sixteenth of its default 0.125 ms step
REFERENCE_DT = 7.8125e-6
REFERENCE = "reference"
#: the sets: riser heights (m) and first seed (None: the convergence study's terrains)
SETS = {"convergence": None, "h4": ((0.015, 0.05), 50000), "rough": ((0.02, 0.065), 60000)}
CONVERGENCE_STEPS = 12
#: two fall times closer than this (s) are the same fall
SAME_FALL_TIME = 0.005


def _terrains(name: str, runs: int | None, seed: int | None) -> list[tuple[int, str | None]]:
    """(seed or index, terrain spec or None for a random seed) of a set."""
    if SETS[name] is None:
        from studies.convergence import TERRAINS

        return [(i, t) for i, t in enumerate(TERRAINS)]
    first = SETS[name][1] if seed is None else seed
    return [(first + i, None) for i in range(runs)]


def _walk_convergence(index: int, terrain: str, integrator: str | None, dt: float | None) -> dict:
    """One ``convergence``-set walk: its verdict and post-impact states."""
    from robustwalk.walkspec import WalkSpec, run_walk
    from studies.random_terrain import post_impact_states

    t0 = time.perf_counter()
    traj = run_walk(WalkSpec(model="detailed", controller="rw", terrain=terrain,
                             steps=CONVERGENCE_STEPS, integrator=integrator, dt=dt)).trajectory
    fell = traj.outcome != "completed"
    return {"terrain_seed": index, "terrain": terrain, "controller": "rw", "model": "detailed",
            "outcome": traj.outcome, "cause": traj.failure,
            "fall_time_s": float(traj.t[-1]) if fell else None,
            "sim_time_s": float(traj.t[-1]), "post_impact": post_impact_states(traj),
            "protocol": {"set": "convergence", "steps": CONVERGENCE_STEPS,
                         "integration": _integration(integrator, dt)},
            "wall_s": time.perf_counter() - t0}


def _integration(integrator, dt) -> dict:
    from robustwalk.simulator import SimOptions

    return SimOptions().with_integrator(integrator).with_step("detailed", dt).integration(
        "detailed")


def _protocol(set_name: str, controller: str, integrator, dt) -> dict:
    if SETS[set_name] is None:
        return {"set": "convergence", "steps": CONVERGENCE_STEPS,
                "integration": _integration(integrator, dt)}
    from studies.random_terrain import protocol

    return protocol("detailed", controller, SETS[set_name][0], None, "exact", integrator, dt)


def _walk(set_name: str, seed: int, terrain, controller: str, label: str) -> dict:
    integrator, dt = ("rk4", REFERENCE_DT) if label == REFERENCE else (label, None)
    if terrain is not None:
        return _walk_convergence(seed, terrain, integrator, dt)
    from studies.random_terrain import walk_run

    return walk_run(0, terrain_seed=seed, controller=controller, model="detailed",
                    heights=SETS[set_name][0], integrator=integrator, dt=dt)


def _task(set_name: str, label: str, seed: int, terrain, controller: str):
    return label, seed, controller, _walk(set_name, seed, terrain, controller, label)


def compare(reference: dict, record: dict) -> dict:
    """One terrain: the integrator's verdict against the reference's."""
    a, b = reference.get("post_impact", []), record.get("post_impact", [])
    n = min(len(a), len(b))
    dpos = max((float(np.max(np.abs(np.subtract(x["q"], y["q"])))) for x, y in
                zip(a[:n], b[:n])), default=None)
    drate = max((float(np.max(np.abs(np.subtract(x["dq"], y["dq"])))) for x, y in
                 zip(a[:n], b[:n])), default=None)
    both_fell = reference["fall_time_s"] is not None and record["fall_time_s"] is not None
    return {"terrain_seed": record["terrain_seed"], "controller": record["controller"],
            "reference": [reference["outcome"], reference["cause"]],
            "verdict": [record["outcome"], record["cause"]],
            "agree": (record["outcome"], record["cause"]) == (reference["outcome"],
                                                              reference["cause"]),
            "fall_time_diff_s": (record["fall_time_s"] - reference["fall_time_s"]
                                 if both_fell else None),
            "post_impact_max_position_diff": dpos, "post_impact_max_rate_diff": drate}


def summarise(rows: list[dict], records: list[dict]) -> dict:
    """One integrator's agreement over a set (module docstring)."""
    def stats(values):
        values = [v for v in values if v is not None]
        return {"median": float(np.median(values)), "max": float(np.max(values))} if values \
            else None

    falls = [abs(r["fall_time_diff_s"]) for r in rows if r["fall_time_diff_s"] is not None]
    sim = sum(r.get("sim_time_s") or 0.0 for r in records)
    wall = sum(r["wall_s"] for r in records)
    return {"terrains": len(rows), "agree": sum(r["agree"] for r in rows),
            "disagreements": [r for r in rows if not r["agree"]],
            "same_fall_time": sum(d < SAME_FALL_TIME for d in falls), "both_fell": len(falls),
            "fall_time_abs_diff_s": stats(falls),
            "post_impact_max_position_diff": stats([r["post_impact_max_position_diff"]
                                                    for r in rows]),
            "post_impact_max_rate_diff": stats([r["post_impact_max_rate_diff"] for r in rows]),
            "realtime_factor": sim / wall if wall > 0 and sim > 0 else None}


def run_study(set_name: str, *, out: Path, runs: int | None = None, seed: int | None = None,
              controllers=("rw",), integrators=("rk4", "etdrk4"), jobs: int = 1,
              progress: bool = True, stored_reference_only: bool = False) -> dict:
    """Walk what is not stored yet (the reference and each integrator on every terrain of the
    set, per controller) and compare; returns the summary (module docstring). With
    ``stored_reference_only`` the reference is not walked: only the terrains whose reference
    walks are all stored are compared (a reference walked elsewhere, or still being walked)."""
    from joblib import Parallel, delayed
    from tqdm import tqdm

    from studies import storage

    if set_name not in SETS:
        raise ValueError(f"unknown set {set_name!r}: expected one of {', '.join(SETS)}")
    if SETS[set_name] is None:
        controllers = ("rw",)
    terrains = _terrains(set_name, runs, seed)
    labels = (REFERENCE, *integrators)
    tasks = [(label, s, t, c) for s, t in terrains for c in controllers for label in labels]
    stored = {}
    for label, s, _terrain, c in tasks:
        integrator, dt = ("rk4", REFERENCE_DT) if label == REFERENCE else (label, None)
        record = storage.load_run(storage.run_path(out / label, "detailed", c, s),
                                  _protocol(set_name, c, integrator, dt),
                                  ("outcome", "cause", "fall_time_s", "post_impact", "wall_s"))
        if record is not None:
            stored[label, s, c] = record
    if stored_reference_only:
        terrains = [(s, t) for s, t in terrains
                    if all((REFERENCE, s, c) in stored for c in controllers)]
        tasks = [task for task in tasks if any(task[1] == s for s, _ in terrains)]
    todo = [task for task in tasks if (task[0], task[1], task[3]) not in stored]
    if todo:
        results = Parallel(n_jobs=jobs, return_as="generator_unordered")(
            delayed(_task)(set_name, *task) for task in todo)
        before = len(tasks) - len(todo)  # the bar counts this invocation's walks only
        with tqdm(total=len(todo), desc="agreement" + (f" ({before} stored before)"
                                                       if before else ""),
                  unit="walk", file=sys.stderr, disable=not progress) as bar:
            for label, s, c, record in results:
                storage.store_run(out / label, record)
                stored[label, s, c] = record
                bar.update(1)
    summary = {"set": set_name, "reference": {"integrator": "rk4", "step_s": REFERENCE_DT},
               "controllers": list(controllers), "terrains": [s for s, _ in terrains],
               "integrators": {}}
    for label in integrators:
        for c in controllers:
            rows = [compare(stored[REFERENCE, s, c], stored[label, s, c]) for s, _ in terrains]
            records = [stored[label, s, c] for s, _ in terrains]
            summary["integrators"].setdefault(label, {})[c] = {
                "integration": _integration(label, None), **summarise(rows, records),
                "rows": rows}
    return summary


def format_table(summary: dict) -> str:
    """One line per integrator and controller."""
    lines = [f"set {summary['set']}: {len(summary['terrains'])} terrains against RK4 at "
             f"{summary['reference']['step_s']:g} s",
             f"{'integrator':<10} {'controller':<10} {'agree':>9} {'same fall t':>11} "
             f"{'dq med':>8} {'dq max':>8} {'ddq med':>8} {'ddq max':>8} {'realtime':>8}"]
    for label, by_controller in summary["integrators"].items():
        for c, s in by_controller.items():
            pos, rate = s["post_impact_max_position_diff"], s["post_impact_max_rate_diff"]
            rtf = s["realtime_factor"]
            lines.append(
                f"{label:<10} {c:<10} {s['agree']:>4}/{s['terrains']:<4} "
                f"{s['same_fall_time']:>5}/{s['both_fell']:<5} "
                f"{pos['median'] if pos else float('nan'):8.1e} "
                f"{pos['max'] if pos else float('nan'):8.1e} "
                f"{rate['median'] if rate else float('nan'):8.1e} "
                f"{rate['max'] if rate else float('nan'):8.1e} "
                f"{rtf if rtf else float('nan'):8.1f}")
            for d in s["disagreements"]:
                lines.append(f"    {d['terrain_seed']}: {'/'.join(map(str, d['verdict']))} "
                             f"(reference {'/'.join(map(str, d['reference']))})")
    return "\n".join(lines)


def main(argv=None) -> int:
    from studies.options import parse_controllers, parse_names

    ap = make_parser("python -m studies.integrator_agreement", __doc__.split("\n\n")[0])
    ap.add_argument("--set", choices=tuple(SETS), required=True, help="the terrains")
    ap.add_argument("--runs", type=number(int, 1, 10_000), default=300,
                    help="random terrains (h4, rough)")
    ap.add_argument("--seed", type=number(int, 0, 2**31), default=None,
                    help="the first terrain's seed (default: the set's)")
    ap.add_argument("--controllers", default="rw", help="comma-separated")
    ap.add_argument("--integrators", default="rk4,etdrk4",
                    help="the integrators held to the reference, each at its default step")
    ap.add_argument("--out", required=True, type=output_dir, metavar="DIR")
    ap.add_argument("--jobs", type=number(int, 1, 256), default=1, help="parallel walks")
    ap.add_argument("--stored-reference-only", action="store_true",
                    help="walk no reference: compare only the terrains whose reference walks "
                         "are stored in DIR")
    ap.add_argument("--no-progress", action="store_true")
    add_json_argument(ap)

    def body(args) -> int:
        from robustwalk.simulator import INTEGRATORS

        integrators = parse_names(args.integrators, "--integrators", "integrator", INTEGRATORS)
        controllers = parse_controllers(args.controllers)
        if args.set == "convergence" and controllers != ["rw"]:
            raise UsageError("argument --set: convergence walks rw only")
        summary = run_study(args.set, out=Path(args.out), runs=args.runs, seed=args.seed,
                            controllers=controllers, integrators=integrators, jobs=args.jobs,
                            progress=not args.no_progress,
                            stored_reference_only=args.stored_reference_only)
        make_output_dir(Path(args.out))
        write_json(Path(args.out) / f"summary-{args.set}.json", summary)
        emit_report(summary, args.json, lambda _: format_table(summary))
        return 0

    return run_cli(parser=ap, body=body, argv=argv)


if __name__ == "__main__":
    raise SystemExit(main())
