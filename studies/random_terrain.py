"""App. H.4: failure rates of controllers walking random rough terrain (Fig. H.8).

``python -m studies.random_terrain --runs N --seed S --controllers rw[,C...] --jobs J --out DIR
[--model detailed|design] [--json [FILE]]``.

Protocol. Run i (0 <= i < N) walks the H.4 terrain ``random:S+i``
(:func:`robustwalk.terrain.random_terrain` with the int seed S + i: 12 risers of 1.5-5 cm up or
down, treads of 35-65 cm, flat again after the last riser), so any run can be replayed alone
with ``python -m robustwalk.walk --terrain random:SEED``. Every controller walks every terrain
from the stored gait's start on that terrain (the detailed model by default). A run *completes*
when the robot has taken five steps onto the flat after the last riser: five step starts whose
new stance toe is beyond the last riser; a run that ends before that (a fall, a slip, a stall,
a numerical failure) is a failure with the simulator's cause.

Files. ``DIR/runs/<model>/<controller>/<seed>.json``: one walk, written atomically when it ends,
with a compact per-step record (``per_step``, :func:`step_records`: where each step landed, the
height change it made, speed and torso, the touchdown's bounces and impact intensity) for
``studies.falls``; a rerun
walks only the runs not stored yet (a stored run made under another protocol, e.g. a changed
gait, is walked again; a change of the simulator's or a controller's code is not detected: give
such a study a new DIR). ``DIR/runs.csv`` and ``DIR/summary.json`` are rebuilt
from the stored runs in run order when an invocation finishes, so they do not depend on
``--jobs``, on the order in which walks finished, or on interruptions; they hold nothing of
the invocation itself (its wall time is in the report), so a rerun that walks nothing leaves
them byte for byte as they were. An interrupted invocation (Ctrl-C) keeps the walks it stored
and does not rebuild the two files; it says so, with how many walks are stored.

Paired comparison. Every controller walks the same terrains, so with two or more controllers
``summary.json`` has a ``paired`` section: for each pair (a, b), in the order of
``--controllers``, the terrains on which a fails and b survives and those on which b fails and
a survives (the discordant pairs), and the exact McNemar test's two-sided p-value, the binomial
test of one discordant count out of their sum at 1/2 (``studies.statistics.paired``). It uses what
the paired design knows and two independent failure rates do not: a terrain both survive, or
both fail on, says nothing about which controller is better.
"""
from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from robustwalk.cli import (emit_report, UsageError, add_json_argument, interrupt_note,
                            json_text, make_output_dir, make_parser, number, output_dir,
                            run_cli, write_text_if_changed)
from robustwalk.simulator.analysis import stance_toe_x
from robustwalk.terrain import H4_HEIGHTS, random_spec
from studies.per_step import ADDED_PER_STEP, PER_STEP_DECIMALS, step_records  # noqa: F401
from studies.per_step import post_impact_states
from studies.storage import design_digest, gait_digest, reflex_digest  # noqa: F401  (the study API)
from studies.statistics import paired, paired_sentence, wilson_interval  # noqa: F401  (the API)
# summary.json's causes: ``other`` there counts the simulator's other, stalled and numerical
# (each also reported on its own, so none is hidden)
from robustwalk.simulator.outcomes import SUMMARY_CAUSES, FailureCause, Outcome, summary_cause
from studies import storage
from studies.options import add_walk_arguments, check_gain, height_range, parse_controllers
from studies.storage import run_path, store_run

#: the most terrains a study walks: 150 is the thesis's study; every walk is minutes of CPU
MAX_RUNS = 10_000
#: terrain seeds are the int seeds of ``random:SEED``; kept to 32 bits so every seed of a study
#: (S + N - 1 included) is a plain non-negative integer
MAX_SEED = 2**32 - 1 - MAX_RUNS
#: steps onto the flat after the last riser that complete a run (H.4)
FLAT_STEPS = 5
#: a step length (m) shorter than any the walk should take on H.4 ground (the stored gait's is
#: 0.39 m): the number of steps a walk is given is the distance to the last riser over it,
#: plus FLAT_STEPS; a walk that ends its steps before completing is given twice as many
STEP_LENGTH_LOWER = 0.30
#: the longest walk a run is given (steps) before it is judged ``stalled``: at 0.1 m a step
#: the robot would have covered 20 m
MAX_WALK_STEPS = 200
#: a change of the completion rule or of the record's fields changes this, and stored runs of
#: the old protocol are walked again (2: every run keeps its per-step record, ``per_step``; 3:
#: its ``td_impact_ns`` is I_F by the thesis's definition, ``td_impact_window_ns`` ours)
PROTOCOL_VERSION = 3


CSV_FIELDS = ("run", "terrain_seed", "controller", "model", "outcome", "cause", "steps",
              "distance_m", "fall_time_s", "fall_hip_x_m", "fall_riser", "fall_riser_change_m",
              "fall_toe_x_m", "fall_tread", "step_speed_mps")


# --------------------------------------------------------------------------------------------
# Seeds, terrains, statistics
# --------------------------------------------------------------------------------------------

def terrain_seeds(seed: int, runs: int) -> list[int]:
    """The terrain seed of each run: ``seed + i`` for run i (so run i is ``random:seed+i``)."""
    return [seed + i for i in range(runs)]


def protocol(model: str, controller: str, heights=H4_HEIGHTS, gain=None,
             sensing: str = "exact", integrator: str | None = None,
             dt: float | None = None) -> dict:
    """What a stored run was made under; a run stored under another protocol is redone. An
    outer-loop controller walks a design file (``gain``, default the shipped one), so its
    digest is part of the protocol; a riser-height range other than H.4's is too (so a
    directory holds one range), and so are realistic sensing and the integration (integrator
    and step: a directory holds one kind); the fsm's reflex parameters are too."""
    from robustwalk.simulator import SimOptions
    from robustwalk.controllers.registry import OUTER_LOOP_CONTROLLERS, REGISTRY

    out = {"version": PROTOCOL_VERSION, "model": model, "controller": controller,
           "gait_sha256": gait_digest(), "flat_steps": FLAT_STEPS,
           "integration": SimOptions().with_integrator(integrator).with_step(model, dt)
                          .integration(model)}
    if controller in OUTER_LOOP_CONTROLLERS:
        out["design_sha256"] = design_digest(gain)
    if REGISTRY[controller].takes_thetas:
        out["reflexes_sha256"] = reflex_digest()
    if tuple(heights) != H4_HEIGHTS:
        out["heights_m"] = [float(h) for h in heights]
    if sensing != "exact":
        out["sensing"] = sensing
    return out


# --------------------------------------------------------------------------------------------
# One walk
# --------------------------------------------------------------------------------------------

def judge(traj, ground, params) -> dict:
    """The run's verdict from a trajectory on ``ground`` (H.4 completion rule, see the module
    docstring): ``{"outcome", "cause", "steps", "end_sample"}``, or None when the walk ended
    its requested steps before completing (it needs more steps)."""
    from robustwalk import layout as L

    packs = {"left": L.pack(params, first="left"), "right": L.pack(params, first="right")}
    last_riser = float(ground.risers()[0][-1])
    on_flat = 0
    for k in range(1, len(traj.step_start_times)):
        samples = np.flatnonzero(traj.step == k)
        if samples.size == 0:  # the impact that ends a completed walk starts no sample
            break
        if stance_toe_x(traj, int(samples[0]), packs) > last_riser:
            on_flat += 1
            if on_flat == FLAT_STEPS:
                return {"outcome": Outcome.COMPLETED, "cause": None, "steps": k,
                        "end_sample": int(samples[0])}
    if traj.outcome == Outcome.COMPLETED:
        return None
    return {"outcome": Outcome.FELL, "cause": traj.failure, "steps": traj.steps,
            "end_sample": len(traj.t) - 1}


def walk_run(run: int, *, terrain_seed: int, controller: str, model: str,
             heights=H4_HEIGHTS, gain=None, refine: int = 1, sensing: str = "exact",
             dt: float | None = None, options=None, integrator: str | None = None) -> dict:
    """Walk terrain ``random:terrain_seed`` (riser ``heights``, m) with ``controller`` on
    ``model`` (an outer-loop controller on the design file ``gain``, default the shipped one)
    and return the run's record (the row of runs.csv and what summary.json counts, plus the
    walk's wall time). ``refine`` divides the integration step (``SimOptions.refined``;
    ``studies.recheck`` walks a verdict again that way); ``sensing`` exact or realistic
    (quantised encoders, numerical rates: ``controllers.base``); ``integrator`` the detailed
    model's integrator, ``dt`` the integration step and ``options`` the simulator's settings
    (``WalkSpec``'s; ``studies.integrator_agreement`` walks one terrain with two integrators
    that way)."""
    from robustwalk import layout as L
    from robustwalk.controllers.registry import takes_gain
    from robustwalk.walkspec import WalkSpec, run_walk

    t0 = time.perf_counter()
    spec = random_spec(terrain_seed, heights)
    walk_spec = WalkSpec(model=model, controller=controller, terrain=spec, sensing=sensing,
                         gain=gain if takes_gain(controller) else None, refine=refine, dt=dt,
                         integrator=integrator,
                         **({} if options is None else {"options": options}))
    ground = walk_spec.ground()
    x, h_low, h_high = ground.risers()
    changes = np.diff(ground.heights)[np.diff(ground.heights) != 0.0]
    steps = math.ceil(float(x[-1]) / STEP_LENGTH_LOWER) + FLAT_STEPS  # the robot starts at x = 0
    while True:
        walked = run_walk(walk_spec.replace(steps=steps))
        traj, sim_model = walked.trajectory, walked.model
        verdict = judge(traj, ground, sim_model.params)
        if verdict is not None:
            break
        if steps >= MAX_WALK_STEPS:
            verdict = {"outcome": Outcome.FELL, "cause": FailureCause.STALLED, "steps": traj.steps,
                       "end_sample": len(traj.t) - 1}
            break
        steps = min(2 * steps, MAX_WALK_STEPS)
    end = verdict["end_sample"]
    hip_x = traj.q[:, L.HIP_X]
    t_end = float(traj.t[end])
    # the step the run ended in (a fall) or the last one it completed
    k_end = verdict["steps"] if verdict["outcome"] == Outcome.FELL else verdict["steps"] - 1
    k_end = max(0, min(k_end, len(traj.step_start_times) - 1))
    t_step = float(traj.step_start_times[k_end])
    t_step_end = t_end if verdict["outcome"] == Outcome.FELL else float(
        traj.step_start_times[min(k_end + 1, len(traj.step_start_times) - 1)])
    if t_step_end > t_step:
        speed = float((np.interp(t_step_end, traj.t, hip_x) - np.interp(t_step, traj.t, hip_x))
                      / (t_step_end - t_step))
    else:
        speed = None
    record = {
        "run": run, "terrain_seed": terrain_seed, "controller": controller, "model": model,
        "outcome": verdict["outcome"], "cause": verdict["cause"], "steps": verdict["steps"],
        "distance_m": float(hip_x[end] - hip_x[0]),
        "fall_time_s": t_end if verdict["outcome"] == Outcome.FELL else None,
        "fall_hip_x_m": None, "fall_riser": None, "fall_riser_change_m": None,
        "fall_toe_x_m": None, "fall_tread": None,
        "step_speed_mps": speed,
    }
    if verdict["outcome"] == Outcome.FELL:
        # the riser: how many risers the hip has passed at the fall (0: none, still over the
        # run-in), with that last riser's height change; the tread: the segment under the
        # stance toe at the fall (0 the run-in, 1..11 the treads, 12 the flat after the last
        # riser). A robot pitching forward may have its hip a riser or two ahead of its toe.
        from robustwalk import layout as L
        from robustwalk.terrain import segment_index

        passed = int(np.searchsorted(x, hip_x[end], side="right"))
        record["fall_hip_x_m"] = float(hip_x[end])
        record["fall_riser"] = passed
        record["fall_riser_change_m"] = float(changes[passed - 1]) if passed else None
        packs = {"left": L.pack(sim_model.params, first="left"),
                 "right": L.pack(sim_model.params, first="right")}
        toe_x = stance_toe_x(traj, end, packs)
        record["fall_toe_x_m"] = toe_x
        record["fall_tread"] = int(segment_index(ground.x_starts, toe_x))
    # the steps of the run: for a fall up to the one it ended in, for a completed run up to
    # the last before the step at whose start it completed
    record["per_step"] = step_records(traj, ground, sim_model.params, k_end, end)
    record["post_impact"] = post_impact_states(traj)
    record["steps_requested"] = steps
    record["sim_time_s"] = t_end
    record["protocol"] = protocol(model, controller, heights, gain, sensing, integrator, dt)
    record["refine"] = int(refine)
    record["dt"] = dt
    record["wall_s"] = time.perf_counter() - t0
    return record


# --------------------------------------------------------------------------------------------
# Stored runs and the tables rebuilt from them
# --------------------------------------------------------------------------------------------

def load_run(path: Path, expected_protocol: dict) -> dict | None:
    """A stored run of this study (``studies.storage.load_run`` with its fields)."""
    return storage.load_run(path, expected_protocol, (*CSV_FIELDS, "wall_s", "per_step"))


def runs_csv(records: list[dict]) -> str:
    return storage.runs_csv(records, CSV_FIELDS)


def summarise(records: list[dict], controllers: list[str]) -> dict:
    """Per controller: failure rate and the rate of each cause, each with its Wilson 95 %
    interval, and the counts."""
    out = {}
    for name in controllers:
        mine = [r for r in records if r["controller"] == name]
        n = len(mine)
        counts = {"runs": n, "completed": sum(r["outcome"] == Outcome.COMPLETED for r in mine)}
        counts["failures"] = n - counts["completed"]
        for cause in FailureCause:
            counts[cause] = sum(r["cause"] == cause for r in mine)
        grouped = {c: 0 for c in SUMMARY_CAUSES}
        for cause in FailureCause:
            grouped[summary_cause(cause)] += counts[cause]
        entry = {"failure_rate": counts["failures"] / n if n else None}
        entry.update({c: (grouped[c] / n if n else None) for c in SUMMARY_CAUSES})
        entry["stalled"] = counts["stalled"] / n if n else None
        entry["numerical"] = counts["numerical"] / n if n else None
        entry["ci95"] = {"failure_rate": wilson_interval(counts["failures"], n),
                         **{c: wilson_interval(grouped[c], n) for c in SUMMARY_CAUSES}}
        entry["counts"] = counts
        out[name] = entry
    return out


# --------------------------------------------------------------------------------------------
# The study
# --------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class TerrainStudy:
    """A random-terrain study: ``summary`` is its JSON (``summary.json``: per controller the
    failure rate and causes with Wilson 95 % intervals and counts, the paired comparisons),
    ``out`` the directory that stores its runs."""
    summary: dict
    out: Path

    @property
    def controllers(self) -> list[str]:
        return list(self.summary["controllers"])

    def failure_rate(self, controller: str) -> float:
        """The fraction of terrains ``controller`` fell on."""
        return self.summary["controllers"][controller]["failure_rate"]

    def interval(self, controller: str) -> list[float]:
        """The failure rate's Wilson 95 % interval."""
        return self.summary["controllers"][controller]["ci95"]["failure_rate"]

    def counts(self, controller: str) -> dict:
        """Runs, completions, failures and failures by cause."""
        return self.summary["controllers"][controller]["counts"]

    @property
    def paired(self) -> list[dict]:
        """Each pair of controllers on the same terrains: discordant counts and the exact
        McNemar p-value (:func:`studies.statistics.mcnemar_exact`)."""
        return self.summary.get("paired", [])


def run_study(runs: int, *, seed: int, controllers: list[str], model: str, out: Path,
              jobs: int = 1, progress: bool = True, heights=H4_HEIGHTS,
              gain=None, backend_name: str = "loky",
              scheduler: str | None = None, sensing: str = "exact",
              integrator: str | None = None) -> TerrainStudy:
    """The App. H.4 study: walk every (terrain, controller) not stored yet in ``out``, store
    each as it ends, then rebuild runs.csv and summary.json from the stored runs.

    Parameters
    ----------
    runs : int
        Terrains ``random:seed`` .. ``random:seed+runs-1``.
    seed : int
        The first terrain's seed.
    controllers : list of str
        Controller names (``robustwalk.controllers.make_controller``'s), each walked on every
        terrain.
    model : {"detailed", "design"}
        The model walked.
    out : Path
        Where the runs are stored (a rerun walks only what is missing).
    jobs : int
        joblib workers (the results do not depend on it).
    progress : bool
        A progress bar on stderr.
    heights : (float, float)
        The risers' height range (m): H.4's 1.5-5 cm by default; ``random:SEED:HMIN:HMAX``
        otherwise (the same treads and signs, :func:`robustwalk.terrain.random_terrain`).
    gain : path, optional
        The design file the outer-loop controllers walk (default: the shipped design).
    backend_name, scheduler : str
        Where the walks run (``poincare.parallel.backend``: loky on this machine, a dask
        cluster, ray); the results do not depend on it.
    sensing : {"exact", "realistic"}
        The controllers' readings (a directory holds one kind: it is in the protocol).
    integrator : str, optional
        The detailed model's integrator (``simulator.INTEGRATORS``; None: the default), at its
        default step (in the protocol too).

    Returns
    -------
    TerrainStudy
    """
    from joblib import Parallel, delayed
    from tqdm import tqdm

    t0 = time.perf_counter()
    seeds = terrain_seeds(seed, runs)
    heights = tuple(float(h) for h in heights)
    gain = None if gain is None else str(gain)
    protocols = {c: protocol(model, c, heights, gain, sensing, integrator) for c in controllers}
    tasks = [(i, s, c) for i, s in enumerate(seeds) for c in controllers]
    stored = {}
    for _i, s, c in tasks:
        record = load_run(run_path(out, model, c, s), protocols[c])
        if record is not None:
            stored[(s, c)] = record
    todo = [(i, s, c) for i, s, c in tasks if (s, c) not in stored]
    make_output_dir(out)
    if todo:
        from poincare.parallel import backend

        with backend(backend_name, scheduler, jobs) as n_jobs:
            results = Parallel(n_jobs=n_jobs, return_as="generator_unordered")(
                delayed(walk_run)(i, terrain_seed=s, controller=c, model=model,
                                  heights=heights, gain=gain, sensing=sensing,
                                  integrator=integrator)
                for i, s, c in todo)
            # the bar counts this invocation's walks only: its rate and time left are real
            done_before = len(tasks) - len(todo)
            desc = "random terrain" + (f" ({done_before} stored before)" if done_before else "")
            with (tqdm(total=len(todo), desc=desc, unit="walk", file=sys.stderr,
                       disable=not progress) as bar,
                  interrupt_note(lambda: f"{len(stored)} of {len(tasks)} walks stored in {out}; "
                                         "runs.csv and summary.json not rebuilt; the same "
                                         "command again walks the rest")):
                for record in results:
                    store_run(out, record)
                    stored[(record["terrain_seed"], record["controller"])] = record
                    bar.update(1)
    records = []
    for i, s, c in tasks:  # run order, whatever the order of completion
        record = dict(stored[(s, c)])
        record["run"] = i
        records.append(record)
    write_text_if_changed(out / "runs.csv", runs_csv(records))
    summary = {
        "model": model, "sensing": sensing, "controllers": summarise(records, controllers),
        "runs": runs, "seed": seed, "terrain_seeds": seeds,
        "terrains": [random_spec(s, heights) for s in seeds], "heights_m": list(heights),
        "completion": f"{FLAT_STEPS} steps onto the flat after the last riser",
        "other_includes": ["other", "stalled", "numerical"],
        "interval": "Wilson score, 95 %",
        "gait_sha256": gait_digest(),
        "walks_wall_s_total": float(sum(r["wall_s"] for r in records)),
    }
    if len(controllers) >= 2:
        summary["paired"] = paired(records, controllers)
    write_text_if_changed(out / "summary.json", json_text(summary))
    timing = {"wall_s": time.perf_counter() - t0, "walked_now": len(todo),
              "stored_before": len(tasks) - len(todo), "jobs": jobs, "backend": backend_name}
    return TerrainStudy({**summary, "timing": timing}, Path(out))



def format_table(summary: dict) -> str:
    lines = [f"{'controller':<12}{'runs':>6}{'failure rate (95 % CI)':>30}"
             + "".join(f"{c:>14}" for c in SUMMARY_CAUSES)]
    for name, e in summary["controllers"].items():
        ci = e["ci95"]["failure_rate"]
        rate = (f"{100 * e['failure_rate']:.1f} % ({100 * ci[0]:.1f}-{100 * ci[1]:.1f})"
                if ci else "n/a")
        causes = "".join(f"{100 * e[c]:>12.1f} %" if e[c] is not None else f"{'n/a':>14}"
                         for c in SUMMARY_CAUSES)
        lines.append(f"{name:<12}{e['counts']['runs']:>6}{rate:>30}{causes}")
    lines += [paired_sentence(p) for p in summary.get("paired", [])]
    t = summary["timing"]
    terrains = summary.get("terrains") or [f"random:{summary['seed']}",
                                            f"random:{summary['seed'] + summary['runs'] - 1}"]
    first, last = terrains[0], terrains[-1]
    lines.append(f"{summary['model']} model; terrains {first}..{last}; walked "
                 f"{t['walked_now']} now, {t['stored_before']} stored before; wall "
                 f"{t['wall_s']:.0f} s")
    return "\n".join(lines)


def build_parser():
    from robustwalk.controllers.registry import ALL_CONTROLLERS as CONTROLLERS

    ap = make_parser("python -m studies.random_terrain", __doc__.split("\n\n")[0],
                     epilog="\n\n".join(__doc__.split("\n\n")[2:]))
    ap.add_argument("--runs", type=number(int, 1, MAX_RUNS,
                                          why="each terrain is one walk per controller, "
                                              "minutes of CPU on the detailed model"),
                    default=150, help=f"terrains, 1 to {MAX_RUNS} (the thesis: 150)")
    ap.add_argument("--seed", type=number(int, 0, MAX_SEED,
                                          why="run i walks random:SEED+i, a 32-bit seed"),
                    default=0, help="terrain seed of run 0; run i walks random:SEED+i")
    ap.add_argument("--controllers", default="rw",
                    help=f"comma-separated, each one of {', '.join(CONTROLLERS)}")
    ap.add_argument("--heights", default=None, metavar="HMIN:HMAX", type=height_range,
                    help="riser heights (m) of the H.4 generator; default H.4's 0.015:0.05 "
                         "(terrains random:SEED:HMIN:HMAX: the same treads and signs)")
    add_walk_arguments(ap)
    ap.add_argument("--out", default="results/random_terrain", metavar="DIR", type=output_dir,
                    help="directory for runs/, runs.csv and summary.json, created if missing; "
                         "runs stored there are not walked again")
    ap.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    add_json_argument(ap)
    return ap


def body(args) -> int:
    from robustwalk.jitcache import announce_compilation

    from poincare.parallel import BackendError, check_backend

    controllers = parse_controllers(args.controllers)
    if args.gain is not None:
        check_gain(args.gain)
    try:
        check_backend(args.backend, args.scheduler)
    except BackendError as exc:
        raise UsageError(str(exc)) from None
    announce_compilation()
    try:
        done = run_study(args.runs, seed=args.seed, controllers=controllers, model=args.model,
                         out=Path(args.out),
                         jobs=args.jobs, progress=not args.no_progress,
                         heights=args.heights or H4_HEIGHTS, gain=args.gain,
                         backend_name=args.backend, scheduler=args.scheduler,
                         sensing=args.sensing, integrator=args.integrator)
    except BackendError as exc:
        raise UsageError(str(exc)) from None
    emit_report({**done.summary, "out": args.out}, args.json, lambda _: format_table(done.summary))
    return 0


def main(argv: list[str] | None = None) -> int:
    return run_cli(build_parser(), body, argv)


if __name__ == "__main__":
    sys.exit(main())
