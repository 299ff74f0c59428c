"""Does the outer loop attenuate on the robot? The H.2.1 disturbance on the nonlinear model.

``python -m studies.attenuation [--sequences 50] [--steps 20] [--lambda 0.05] [--seed S]
[--controllers rw[,rw+outer]] [--gain FILE] [--model detailed|design] [--jobs J] [--out DIR]
[--json [FILE]]``.

The thesis checks the attenuation level gamma only on the linear map (Figs. H.6-H.7,
``studies.linear_verification``); this walks the robot model itself through the disturbance
the map was regressed for (App. H.2.1) and measures the same ratio ||y||_2 / ||w||_2 (H.16).

Protocol. Sequence i (0 <= i < n) is drawn from ``SeedSequence(seed).spawn(n)[i]``: a
ground-height change w(k) uniform in [-lambda, lambda] for each step k = 0..steps-1. The ground
is flat treads joined by risers (:func:`height_sequence_terrain`): the robot starts (the
stored gait's start, stance toe at x = 0, as ``robustwalk.walk``) on a tread at 0, and step k
lands on a tread w(0) + ... + w(k) high. Each riser stands half a nominal step length (the
gait's ``figures["step_length"]``) ahead of the stance toe of the step that crosses it, as in
``poincare.rollouts.rollout_terrain``, so each landing is on the tread meant for it, far from
a riser.

*Risers follow the actual landings.* Placed at the *nominal* toes ((k + 1/2) L), the risers
do not stay between the toes: on the detailed model the toes drift from the nominal ones by
2 mm a step on flat ground and by -65 to +77 cm over 20 disturbed steps (50 sequences, the
robot lengthens its steps going down), and the nominal placement had landings within 0.5 mm of a
riser. Riser
k is therefore placed half a nominal step length ahead of the stance toe at which step k
actually began, to within ``RISER_TOLERANCE`` (1 cm), by a fixed-point iteration
(:func:`walk_sequence`): simulate with the risers planned from the nominal toes, re-plan them
from the toes as walked, simulate again, until every stance toe is within the tolerance of
its plan (3.6 simulations a run on average, at most 9, on the detailed model). While each
landing is on its own tread, away from a riser, the walk hardly depends on where exactly the
risers stand (measured: two versions of the iteration, which left the risers at different
places within the tolerance, gave the same ratio to the last digit on 31 of 50 detailed-model
walks and within 0.7 % on the others), so the final walk is the walk of the sequence w. Every
controller walks the same sequences w, with the risers at
the same place *relative to its own landings*. The closest any landing toe came to any riser
is reported (``clearance_min_m``), with the same figure for the nominal placement (the first
simulation, ``clearance_nominal_placement_m``).

Per run: outcome and the simulator's failure cause, steps walked, the sequence w(k) as walked
(from the touchdown's toes), eta at each step's section reading (``delay`` s after the step
starts, the reading of ``robustwalk.controllers.outer_section`` and ``poincare.rollouts``) and
y(k) = eta(k+1) - eta*(k+1): the reading of the step that *begins* with the landing of w(k),
as the map's y(k) = eta(k+1) (H.10). eta*(j) is the same reading of step j of a flat walk of
the same controller from the same start (so the start's transient and the detailed robot's
left/right alternation of eta, about +/-0.012 rad/s, are not counted as response to w). The
ratio is ||y||_2 / ||w||_2 over the steps walked that have both (all ``steps`` for a
completed run). Per controller: falls by cause; completed runs with a step shorter than the
delay (a stumble: no section reading there, ``section_missed``), counted and left out of the
ratio statistics; and the ratios' median, max and quantiles over the other completed runs;
with ``--gain``, gamma_min of the design for comparison.

Files in ``--out DIR``: ``attenuation.json`` (everything, per run with w, eta, y, toes and
risers), ``runs.csv`` (one row per run), ``attenuation.png``/``.pdf`` (ratio per run with
gamma_min, and y(k)'s median with its 10-90 % band per controller). Results do not depend on
``--jobs``.
"""
from __future__ import annotations

import hashlib
import sys
import time
from pathlib import Path

import numpy as np

from robustwalk.cli import (emit_report, add_gain_argument, CommandFailed, UsageError,
                            add_json_argument, make_output_dir, make_parser, number,
                            output_dir, run_cli, save_paper_figure, write_json, write_text)
from robustwalk.models import ModelName, MODELS
from robustwalk.simulator.outcomes import Outcome
from poincare import rollouts
from studies import storage
from studies.attenuation_figure import attenuation_figure

#: the disturbance of App. H.2.1, the W the design is told about (m; its one owner,
#: ``poincare.rollouts``): not the rollouts' own fitting range (2 cm), where the map is linear
DESIGN_LAMBDA = rollouts.DESIGN_LAMBDA
#: most sequences and steps: every 1 ms sample of a walk is held in memory while it is judged
MAX_SEQUENCES = 100_000
MAX_STEPS = 200
#: (m) how far a stance toe may be from where its riser was planned before the riser and those
#: after it are moved (see the module docstring): each riser stands L/2 +/- this ahead of the
#: stance toe that crosses it
RISER_TOLERANCE = 0.01
#: quantiles of the ratio reported per controller
QUANTILES = (0.05, 0.25, 0.5, 0.75, 0.95)
CSV_FIELDS = ("sequence", "controller", "model", "outcome", "cause", "steps",
              "section_missed", "pairs",
              "ratio", "y_l2", "w_l2", "y_mean", "simulations", "clearance_min_m")


# --------------------------------------------------------------------------------------------
# Disturbances and terrain
# --------------------------------------------------------------------------------------------

def draw_sequences(seed: int, n: int, steps: int, w_bound: float) -> list[np.ndarray]:
    """w of sequence i: ``steps`` draws uniform in [-w_bound, w_bound] from
    ``SeedSequence(seed).spawn(n)[i]`` (so sequence i does not depend on n or on --jobs)."""
    return [np.random.default_rng(ss).uniform(-w_bound, w_bound, steps)
            for ss in np.random.SeedSequence(seed).spawn(n)]


def height_sequence_terrain(heights, step_length: float, toes=None):
    """Flat treads for the height changes ``heights`` = w(0), w(1), ...: the start's tread at 0
    (extending to -inf), then tread k+1 at w(0) + ... + w(k), its riser (riser k) at
    ``toes[k] + step_length / 2``: half a step ahead of step k's stance toe ``toes[k]``
    (default the nominal toes ``k * step_length``, the start's stance toe at x = 0)."""
    from robustwalk.terrain import from_profile

    w = np.asarray(heights, float)
    half = 0.5 * float(step_length)
    toes = np.arange(len(w)) * float(step_length) if toes is None else np.asarray(toes, float)
    if toes.shape != w.shape:
        raise ValueError(f"one stance toe per height change: {toes.size} toes, {w.size} heights")
    levels = np.cumsum(w)
    return from_profile([{"x": min(-10.0, float(toes[0]) - 10.0), "h": 0.0}]
                        + [{"x": float(t + half), "h": float(h)} for t, h in zip(toes, levels)])


def stance_toes(tr) -> np.ndarray:
    """x of the stance toe at the start of each step begun (index 0: the start, x = 0): the
    design model's impact anchors; the detailed model's landing toe of the last touchdown
    before each relabelling."""
    if tr.model == ModelName.DESIGN:
        return np.array([0.0] + [float(e["anchor"][0]) for e in tr.events_of("impact")])
    landings = tr.events_of("touchdown")
    toes = [0.0]
    for t_start in tr.step_start_times[1:]:
        toes.append(float([e for e in landings if e["t"] <= t_start + 1e-12][-1]["swing_toe_x"]))
    return np.array(toes)


def clearance(toes, terrain) -> float | None:
    """The closest any landing toe (``toes[1:]``) came to any riser of ``terrain`` (m)."""
    x, _, _ = terrain.risers()
    if len(toes) < 2 or x.size == 0:
        return None
    return float(np.min(np.abs(np.asarray(toes[1:])[:, None] - x[None, :])))


# --------------------------------------------------------------------------------------------
# One walk
# --------------------------------------------------------------------------------------------

def _simulate(controller: str, model: str, terrain, steps: int, delay: float, gain):
    """The walk of one sequence (``WalkSpec``), walked ``delay`` past its last step's start so
    that the last section is read."""
    from robustwalk.controllers.registry import takes_gain
    from robustwalk.walkspec import WalkSpec, run_walk

    spec = WalkSpec(model=model, controller=controller, terrain=terrain, steps=steps,
                    gain=gain if takes_gain(controller) else None, after_last_step=delay)
    return run_walk(spec).trajectory


def section_etas(tr, delay: float) -> list[float]:
    """eta (H.10) at the section reading of each step 1, 2, ... begun, until one is missing."""
    from poincare.rollouts import section_reading
    from robustwalk.controllers.outer_section import eta_of

    out = []
    for k in range(1, len(tr.step_start_times)):
        reading = section_reading(tr, k, delay)
        if reading is None:
            break
        out.append(eta_of(*reading))
    return out


def walked_changes(toes, terrain) -> list[float]:
    """The ground-height change of each landing: the tread under the new stance toe minus the
    one under the previous."""
    h = terrain.height(np.asarray(toes, float))
    return [float(v) for v in np.diff(h)]


def walk_sequence(w, controller: str, model: str, step_length: float, delay: float,
                  gain=None, tolerance: float = RISER_TOLERANCE) -> dict:
    """Walk the sequence ``w`` with each riser half a nominal step length ahead of the stance
    toe that actually crosses it, to within ``tolerance`` (module docstring); returns the final
    walk's record (without y, see :func:`run_record`).

    A fixed-point iteration on the planned stance toes (riser k at planned[k] + L/2): plan the
    nominal toes; simulate; at the first stance toe k more than ``tolerance`` from its plan,
    re-plan toe k and the toes of the landings after it made on their intended treads as they
    were walked, the rest from the last of them at the recent step length, and simulate
    again. The walk up to toe k does not depend on the risers from k on, so toe k stays put and
    the first toe off its plan moves on: at most ``len(w)`` simulations, and as long as each
    landing is on its own tread, far from a riser, the walk does not depend on where exactly
    the risers stand, so a few suffice. A step shorter than L/2 (a robot about to fall back)
    lands before its riser, on the tread it left; that is the walk, recorded as walked."""
    w = np.asarray(w, float)
    n = len(w)
    levels = np.cumsum(w)
    planned = np.arange(n) * float(step_length)
    first_clearance = None
    settled = False
    for simulations in range(1, n + 2):
        terrain = height_sequence_terrain(w, step_length, planned)
        tr = _simulate(controller, model, terrain, n, delay, gain)
        toes = stance_toes(tr)
        if simulations == 1:
            first_clearance = clearance(toes, terrain)
        checked = range(1, min(len(toes), n))
        if all(abs(toes[k] - planned[k]) <= tolerance for k in checked):
            settled = True
            break
        # the first stance toe off its plan, k, is what the risers before it made it: plan
        # riser k on it, then on each later toe that landed on the tread meant for it (tread j
        # at levels[j-1]), and the rest from the last of them at the recent step length
        k = next(k for k in checked if abs(toes[k] - planned[k]) > tolerance)
        planned[k] = toes[k]
        m = k
        while m + 1 < min(len(toes), n) and terrain.height(toes[m + 1]) == levels[m]:
            m += 1
            planned[m] = toes[m]
        back = max(0, m - 4)
        recent = (toes[m] - toes[back]) / (m - back) if m > back else float(step_length)
        planned[m + 1:] = toes[m] + (np.arange(m + 1, n) - m) * recent
    etas = section_etas(tr, delay)
    outcome, cause = tr.outcome, tr.failure
    # a completed walk with a step shorter than the delay (a stumble) has no reading there
    missed = outcome == Outcome.COMPLETED and len(etas) < n
    x, _, _ = terrain.risers()
    k = min(len(toes), len(x))
    return {"outcome": outcome, "cause": cause, "steps": tr.steps, "section_missed": missed,
            "w_drawn": w.tolist(),
            "w_walked": walked_changes(toes, terrain), "eta": etas, "toes_m": toes.tolist(),
            "risers_m": x.tolist(), "simulations": simulations, "placement_settled": settled,
            "riser_offset_max_m": float(np.max(np.abs(x[:k] - 0.5 * step_length - toes[:k]))),
            "clearance_min_m": clearance(toes, terrain),
            "clearance_nominal_placement_m": first_clearance}


class FlatWalkFailed(RuntimeError):
    """A controller's flat reference walk fell: the study has no eta* for it."""


def flat_reference(controller: str, model: str, steps: int, delay: float, gain=None) -> dict:
    """eta*(j): the section reading's eta at each step j = 1..steps of a flat walk of the
    controller from the same start."""
    from robustwalk.terrain import flat

    tr = _simulate(controller, model, flat(), steps, delay, gain)
    etas = section_etas(tr, delay)
    if tr.outcome != Outcome.COMPLETED or len(etas) < steps:
        raise FlatWalkFailed(f"{controller} does not walk {steps} steps on flat ground "
                             f"({tr.failure or 'a step shorter than the section delay'})")
    return {"controller": controller, "eta": etas}


def l2_ratio(y, w) -> tuple[float | None, float, float, int]:
    """(||y||_2 / ||w||_2, ||y||_2, ||w||_2, pairs) over the first min(len(y), len(w)) steps
    (None for no disturbance)."""
    n = min(len(y), len(w))
    y_l2 = float(np.sqrt(np.sum(np.square(np.asarray(y[:n], float)))))
    w_l2 = float(np.sqrt(np.sum(np.square(np.asarray(w[:n], float)))))
    return (y_l2 / w_l2 if w_l2 > 0.0 else None), y_l2, w_l2, n


def run_record(sequence: int, controller: str, model: str, walk: dict, eta_star) -> dict:
    """The run's record: the walk, y(k) = eta(k+1) - eta*(k+1) and the ratio."""
    y = [float(e - s) for e, s in zip(walk["eta"], eta_star)]
    ratio, y_l2, w_l2, pairs = l2_ratio(y, walk["w_walked"])
    return {"sequence": sequence, "controller": controller, "model": model, **walk, "y": y,
            "ratio": ratio, "y_l2": y_l2, "w_l2": w_l2, "pairs": pairs,
            "y_mean": float(np.mean(y[:pairs])) if pairs else None}


def _walk_task(sequence, w, controller, model, step_length, delay, gain):
    t0 = time.perf_counter()
    walk = walk_sequence(w, controller, model, step_length, delay, gain)
    walk["wall_s"] = time.perf_counter() - t0
    return sequence, controller, walk


# --------------------------------------------------------------------------------------------
# The study
# --------------------------------------------------------------------------------------------

def summarise(records: list[dict], controllers: list[str], gamma: float | None) -> dict:
    from robustwalk.simulator import FAILURES

    out = {}
    for name in controllers:
        mine = [r for r in records if r["controller"] == name]
        completed = [r for r in mine if r["outcome"] == Outcome.COMPLETED]
        # the ratio's runs: completed, with a section reading at every step
        done = [r for r in completed if not r["section_missed"]]
        ratios = np.array([r["ratio"] for r in done if r["ratio"] is not None], float)
        causes = {}
        for r in mine:
            if r["outcome"] != Outcome.COMPLETED:
                causes[r["cause"]] = causes.get(r["cause"], 0) + 1
        entry = {"runs": len(mine), "completed": len(completed),
                 "falls": len(mine) - len(completed),
                 "falls_by_cause": {c: causes.get(c, 0) for c in FAILURES if causes.get(c, 0)},
                 "section_missed": len(completed) - len(done),
                 "ratio_runs": int(ratios.size),
                 "ratio_median": float(np.median(ratios)) if ratios.size else None,
                 "ratio_max": float(ratios.max()) if ratios.size else None,
                 "ratio_min": float(ratios.min()) if ratios.size else None,
                 "ratio_quantiles": ({str(q): float(np.quantile(ratios, q)) for q in QUANTILES}
                                     if ratios.size else None),
                 # a linear map's y has zero mean under zero-mean w; the robot's need not
                 "y_mean_median": (float(np.median([r["y_mean"] for r in done]))
                                   if done else None),
                 "clearance_min_m": min((r["clearance_min_m"] for r in done
                                         if r["clearance_min_m"] is not None), default=None),
                 "clearance_min_all_runs_m": min((r["clearance_min_m"] for r in mine
                                                  if r["clearance_min_m"] is not None),
                                                 default=None),
                 "placement_unsettled": sum(not r["placement_settled"] for r in mine),
                 "clearance_nominal_placement_min_m": min(
                     (r["clearance_nominal_placement_m"] for r in mine
                      if r["clearance_nominal_placement_m"] is not None), default=None),
                 "simulations_per_run_mean": float(np.mean([r["simulations"] for r in mine]))
                 if mine else None}
        if gamma is not None:
            entry["fraction_below_gamma"] = float(np.mean(ratios < gamma)) if ratios.size else None
        out[name] = entry
    return out


def run_study(sequences: int, *, steps: int, w_bound: float, seed: int, controllers: list[str],
              model: str, delay: float, gain: dict | None = None, jobs: int = 1,
              progress: bool = True) -> dict:
    from joblib import Parallel, delayed
    from tqdm import tqdm

    from robustwalk.gait import GAIT_PATH, load_gait

    t0 = time.perf_counter()
    step_length = float(load_gait().figures["step_length"])
    ws = draw_sequences(seed, sequences, steps, w_bound)
    try:
        flats = Parallel(n_jobs=jobs)(delayed(flat_reference)(c, model, steps, delay, gain)
                                      for c in controllers)
    except FlatWalkFailed as exc:  # no eta*: nothing to measure y against
        raise CommandFailed(str(exc)) from None
    eta_star = {f["controller"]: f["eta"] for f in flats}
    tasks = [(i, c) for i in range(sequences) for c in controllers]
    results = Parallel(n_jobs=jobs, return_as="generator")(
        delayed(_walk_task)(i, ws[i], c, model, step_length, delay, gain) for i, c in tasks)
    records = []
    for i, c, walk in tqdm(results, total=len(tasks), desc="attenuation", unit="walk",
                           file=sys.stderr, disable=not progress):
        records.append(run_record(i, c, model, walk, eta_star[c]))
    gamma = None if gain is None else gain.get("gamma_min")
    return {
        "model": model, "sequences": sequences, "steps": steps, "lambda": w_bound, "seed": seed,
        "delay": delay, "controllers": summarise(records, controllers, gamma),
        "gamma_min": gamma, "gain_nu_deg": None if gain is None else gain.get("nu_deg"),
        "step_length_m": step_length, "riser_tolerance_m": RISER_TOLERANCE,
        "eta_star": eta_star,
        "gait_sha256": hashlib.sha256(Path(GAIT_PATH).read_bytes()).hexdigest()[:16],
        "runs": records,
        "timing": {"wall_s": time.perf_counter() - t0, "jobs": jobs,
                   "walks_wall_s_total": float(sum(r["wall_s"] for r in records))},
    }


def runs_csv(records: list[dict]) -> str:
    return storage.runs_csv(records, CSV_FIELDS)


def write_outputs(result: dict, out: Path) -> list[str]:
    """attenuation.json, runs.csv and the figure (PNG, PDF)."""
    make_output_dir(out)
    write_json(out / "attenuation.json", result)
    write_text(out / "runs.csv", runs_csv(result["runs"]))
    return save_paper_figure(attenuation_figure(result), out / "attenuation")


def format_table(result: dict) -> str:
    gamma = result["gamma_min"]
    lines = [f"{'controller':<14}{'runs':>6}{'falls':>7}  {'by cause':<28}{'ratio runs':>11}"
             f"{'median':>9}"
             f"{'max':>9}{'q95':>9}{'mean y':>9}" + (f"{'< gamma':>9}" if gamma is not None
                                                     else "")]
    for name, e in result["controllers"].items():
        causes = ", ".join(f"{c} {k}" for c, k in e["falls_by_cause"].items()) or "-"
        fmt = (lambda v: f"{v:>9.3f}" if v is not None else f"{'n/a':>9}")
        q95 = e["ratio_quantiles"]["0.95"] if e["ratio_quantiles"] else None
        lines.append(f"{name:<14}{e['runs']:>6}{e['falls']:>7}  {causes:<28}"
                     f"{e['ratio_runs']:>11}{fmt(e['ratio_median'])}{fmt(e['ratio_max'])}{fmt(q95)}"
                     f"{fmt(e['y_mean_median'])}"
                     + (fmt(e.get("fraction_below_gamma")) if gamma is not None else ""))
    t = result["timing"]
    clear = [e["clearance_min_m"] for e in result["controllers"].values()
             if e["clearance_min_m"] is not None]
    lines.append("ratio ||y||_2/||w||_2 ((rad/s)/m) over the completed runs with a section "
                 "reading at every step (ratio runs), mean y the median of their means (rad/s); "
                 + (f"gamma_min {gamma:.4g}; " if gamma is not None else "")
                 + (f"closest landing to a riser {100 * min(clear):.1f} cm; " if clear else "")
                 + f"{result['model']} model; wall {t['wall_s']:.0f} s")
    return "\n".join(lines)


# --------------------------------------------------------------------------------------------
# Command line
# --------------------------------------------------------------------------------------------

def build_parser():
    from robustwalk.controllers.registry import ALL_CONTROLLERS as CONTROLLERS

    ap = make_parser("python -m studies.attenuation", __doc__.split("\n\n")[0],
                     exit_codes={3: "a controller does not walk on flat ground (no eta*)"},
                     epilog="\n\n".join(__doc__.split("\n\n")[3:]))
    ap.add_argument("--sequences", type=number(int, 1, MAX_SEQUENCES), default=50,
                    help="disturbance sequences (one walk each per controller)")
    ap.add_argument("--steps", type=number(int, 1, MAX_STEPS,
                                           why="every 1 ms sample of a walk is kept while it "
                                               "is judged"),
                    default=20, help=f"steps of each sequence, 1 to {MAX_STEPS}")
    ap.add_argument("--lambda", dest="lam", type=number(float, 0.0, 0.2, low_open=True,
                                                        why="W = [-lambda, lambda], metres"),
                    default=DESIGN_LAMBDA, metavar="M",
                    help="w uniform in [-M, M] (m); default the design's W")
    ap.add_argument("--seed", type=number(int, 0, why="a SeedSequence takes seeds >= 0"),
                    default=0, help="seed of the SeedSequence the sequences are spawned from")
    ap.add_argument("--controllers", default="rw",
                    help=f"comma-separated, each one of {', '.join(CONTROLLERS)}")
    add_gain_argument(ap, "that the outer-loop controllers walk; its gamma_min is drawn and "
                          "compared")
    ap.add_argument("--model", choices=MODELS, default="detailed", help="the robot model")
    ap.add_argument("--delay", type=number(float, 0.0, 0.3, why="seconds into the step"),
                    default=None, metavar="S",
                    help="section reading this long after each step starts (s); default the "
                         "design's own section (its file's section.delay)")
    ap.add_argument("--jobs", type=number(int, 1, 256, why="joblib worker processes"),
                    default=1, help="parallel walks (joblib)")
    ap.add_argument("--out", default="results/attenuation", metavar="DIR", type=output_dir,
                    help="directory for attenuation.json, runs.csv and the figure")
    ap.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    add_json_argument(ap)
    return ap


def body(args) -> int:
    from studies.options import parse_controllers
    from robustwalk.jitcache import announce_compilation
    from robustwalk.controllers.outer_design import DesignFileError, OuterDesign

    from robustwalk.controllers.registry import OUTER_LOOP_CONTROLLERS
    from robustwalk.controllers.outer import DEFAULT_DESIGN

    controllers = parse_controllers(args.controllers)
    if args.gain is None and any(c in OUTER_LOOP_CONTROLLERS for c in controllers):
        # the outer loop walks the shipped design: compare against its gamma_min
        args.gain = str(DEFAULT_DESIGN)
    try:
        design = OuterDesign.load(args.gain) if args.gain is not None else None
        gain = design.record if design is not None else None
        if design is not None:
            _ = design.gamma_min  # a positive number, if there is one
    except DesignFileError as exc:
        raise UsageError(f"argument --gain: {exc}") from None
    # y(k) is read at the design's own section unless told otherwise: one owner of the delay
    delay = args.delay if args.delay is not None else (
        design.delay if design is not None else rollouts.DESIGN_DELAY)
    announce_compilation()
    result = run_study(args.sequences, steps=args.steps, w_bound=args.lam, seed=args.seed,
                       controllers=controllers, model=args.model, delay=delay, gain=gain,
                       jobs=args.jobs,
                       progress=not args.no_progress)
    result["gain_file"] = args.gain
    result["files"] = write_outputs(result, Path(args.out))
    report = {k: v for k, v in result.items() if k != "runs"}
    report["out"] = args.out
    emit_report(report, args.json, lambda _: format_table(result))
    return 0


def main(argv: list[str] | None = None) -> int:
    return run_cli(build_parser(), body, argv)


if __name__ == "__main__":
    sys.exit(main())
