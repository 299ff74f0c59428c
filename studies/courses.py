"""The blind courses of Chs. V-VII walked one by one.

``python -m studies.courses [--courses a,b,...] [--controller C] [--model detailed|design]
[--sensing exact|realistic] [--dt SECONDS] [--steps-after N] [--jobs J] [--out DIR]
[--thetas detailed|design|thesis] [--json [FILE]] [--no-progress]``.

Protocol. Each course (``robustwalk.terrain.COURSES``, ``--terrain course:NAME``) is walked
blind by the controller from the stored gait's start (stance toe at x = 0 on the run-in, as
``robustwalk.walk``). A course *completes* when the walk did not fall and at least N
(``--steps-after``, default 5) steps were completed with the stance toe beyond the course's
last riser: a step counts when it began with its stance toe past that riser and the next
step began too. The walk is given ceil(x_last / 0.30 m) + N + 1 steps (0.30 m is shorter than
any step the gait takes, ``studies.random_terrain.STEP_LENGTH_LOWER``) and twice as many, up
to 200, while it completes them without reaching N steps past the last riser.

Per course: ``outcome`` ("completed"/"fell"), ``failure`` (the simulator's cause), ``modes``
(the controller's mode at the start of each step walked), ``mode_sequence`` (the compressed
sequence of the "mode" events, e.g. RW RE SU RW), ``steps_after_last_obstacle``, and from the
*event step* on (the first step whose swing toe comes within 5 cm of the first riser or passes
it: the step whose swing leg meets or crosses it): ``torso_p2p_deg``, the largest per-step torso
peak-to-peak; ``min_stance_force_N``, the smallest stance-toe normal force over each step's
samples later than ``IMPACT_WINDOW`` (0.1 s) after the step began (the landing's bounces, which
leave the new stance toe airborne for a few ms on flat ground too, are left out: they are the
impact intensity's business), and ``stance_unloaded_s``, the time in those samples with the
stance toe's F_n <= 1 N; and per drop riser, the impact intensity of the landing that first
put the stance toe on the lower tread (N s, Fig. 5.4, ``robustwalk.impact_intensity``): I_F by the
thesis's definition (``impact_after_step_down_Ns``, the rigid impact map at the reading before
the touchdown) and our momentum window (``impact_after_step_down_window_Ns``). The
flat-ground walk of the same controller gives the reference values (``flat_reference``).

Files in ``--out DIR``: ``summary.json`` (the JSON object), ``courses.csv`` (one row per course)
and ``<course>.png``/``.pdf``: stick figures with the swing-toe paths over the ground, the torso
angle, the phase s and the mode against time (like Figs. 6.11 and 7.8). Results do not depend
on ``--jobs``.

Trip courses. Where a riser is met decides the kind of trip (Sec. 6.2): the swing leg meeting
it at s < s_early is an early trip (6.15), at s >= s_early with the leg past q_early a late
one (6.5). The trip courses' risers are placed by :func:`place_riser`, which looks only at rw
walking flat ground (see :data:`PLACEMENT`), never at a controller's outcome on the course.
"""
from __future__ import annotations

import csv
import io
import math
import sys
import time
from pathlib import Path


from robustwalk.cli import (emit_report, UsageError, add_json_argument, make_output_dir,
                            make_parser, number, output_dir, positive_float, run_cli,
                            save_paper_figure, write_json, write_text)
from robustwalk.models import MODELS
from robustwalk.simulator.analysis import (settled_stance_force, stance_toes, swing_toe_reach,
                                           unloaded_time)
from robustwalk.simulator.outcomes import FailureCause, Outcome
from studies.course_placement import PLACEMENT

SENSING = ("exact", "realistic")
#: steps after the last riser that complete a course (at least 5 walked past the last obstacle)
STEPS_AFTER = 5
#: the controller the courses are walked with by default (Ch. VII's machine)
DEFAULT_CONTROLLER = "fsm"
#: the longest walk a course is given (steps)
MAX_COURSE_STEPS = 200
#: (m) a swing toe this close to the first riser has met it: the shin meets a 10-12.5 cm
#: corner with the toe 0.5-1.5 cm behind it (``placement_table``), a 7 cm one closer still
EVENT_REACH = 0.05
#: (N) a stance toe carrying no more than this is off the ground (the toe switch opens at 0)
UNLOADED_N = 1.0
#: steps of the flat-ground reference walk (its first step is the start's, the rest settled)
FLAT_REFERENCE_STEPS = 8
CSV_FIELDS = ("course", "outcome", "failure", "steps", "steps_after_last_obstacle",
              "mode_sequence", "event_step", "torso_p2p_deg", "min_stance_force_N",
              "stance_unloaded_s", "impact_after_step_down_Ns",
              "impact_after_step_down_window_Ns")


# --------------------------------------------------------------------------------------------
# One course
# --------------------------------------------------------------------------------------------

def steps_past(toes, riser_x: float, completed_steps: int) -> int:
    """Completed steps (index < ``completed_steps``, step 0 excluded: the start) that began with
    the stance toe beyond ``riser_x``."""
    return sum(1 for k in range(1, min(len(toes), completed_steps)) if toes[k] > riser_x)


def event_step(reach, first_riser_x: float, ahead: float = EVENT_REACH) -> int:
    """The first step whose swing toe comes within ``ahead`` of the first riser or passes it:
    the step whose swing leg meets or crosses it (the last step walked if none does)."""
    return next((k for k, x in enumerate(reach) if x >= first_riser_x - ahead),
                max(len(reach) - 1, 0))


def step_down_impacts(traj, ground, toes, params) -> list[dict]:
    """For each drop riser: the landing that first put the stance toe beyond it (the step
    after the step-down) and its impact intensity (``robustwalk.impact_intensity``)."""
    from robustwalk.impact_intensity import landing_intensities

    landings = {r["step"]: r for r in landing_intensities(traj, params)}
    out = []
    for i in range(1, len(ground)):
        drop = float(ground.heights[i] - ground.heights[i - 1])
        if drop >= 0.0:
            continue
        x = float(ground.x_starts[i])
        k = next((k for k in range(1, len(toes)) if toes[k] > x), None)
        rec = landings.get(k, {})
        out.append({"riser_x_m": x, "drop_m": drop, "step": k,
                    "intensity_Ns": rec.get("intensity_Ns"), "window_Ns": rec.get("window_Ns"),
                    "peak_N": rec.get("peak_N")})
    return out


def _simulate(terrain_spec: str, controller: str, model: str, sensing: str, dt, steps: int,
              thetas: str | None = None):
    from robustwalk.walkspec import WalkSpec, run_walk

    run = run_walk(WalkSpec(model=model, controller=controller, terrain=terrain_spec, steps=steps,
                            sensing=sensing, dt=dt, thetas=thetas))
    return run.trajectory, run.terrain, run.gait, run.model.params


def walk_course(name: str, *, controller: str, model: str = "detailed", sensing: str = "exact",
                dt: float | None = None, steps_after: int = STEPS_AFTER,
                figure_dir: Path | None = None, thetas: str | None = None) -> dict:
    """Walk course ``name`` and judge it (module docstring); with ``figure_dir``, its figure
    is written there as ``<name>.png`` and ``.pdf``. ``thetas``: the fsm's reflex parameters
    (``controllers.fsm.THETA_SETS``; default the stored optima)."""
    from robustwalk.impact_intensity import IMPACT_WINDOW
    from robustwalk.terrain import parse_terrain
    from studies.random_terrain import STEP_LENGTH_LOWER

    t0 = time.perf_counter()
    riser_x = parse_terrain(f"course:{name}").risers()[0]
    steps = math.ceil(float(riser_x[-1]) / STEP_LENGTH_LOWER) + steps_after + 1
    while True:
        traj, ground, gait, params = _simulate(f"course:{name}", controller, model, sensing, dt,
                                               steps, thetas)
        toes = stance_toes(traj, params)
        after = steps_past(toes, float(riser_x[-1]), traj.steps)
        if traj.outcome == Outcome.FELL or after >= steps_after or steps >= MAX_COURSE_STEPS:
            break
        steps = min(2 * steps, MAX_COURSE_STEPS)
    if traj.outcome == Outcome.FELL:
        outcome, failure = Outcome.FELL, traj.failure
    elif after >= steps_after:
        outcome, failure = Outcome.COMPLETED, None
    else:
        outcome, failure = Outcome.FELL, FailureCause.STALLED
    walked = traj.steps_walked
    k_event = event_step(swing_toe_reach(traj, params), float(riser_x[0]))
    p2p = traj.torso_p2p_deg()
    forces = [(settled_stance_force(traj, k, IMPACT_WINDOW), k) for k in range(k_event, walked)]
    forces = [f for f in forces if f[0] is not None]
    impacts = step_down_impacts(traj, ground, toes, params)
    record = {
        "course": name, "outcome": outcome, "failure": failure, "steps": traj.steps,
        "steps_requested": steps, "steps_after_last_obstacle": after,
        "modes": list(traj.step_modes[:walked]), "mode_sequence": traj.mode_sequence,
        "event_step": k_event,
        "torso_p2p_deg": max(p2p[k_event:walked]) if p2p[k_event:walked] else None,
        "torso_p2p_deg_per_step": p2p[:walked],
        "min_stance_force_N": min(forces)[0] if forces else None,
        "min_stance_force_step": min(forces)[1] if forces else None,
        "stance_unloaded_s": sum(unloaded_time(traj, k, IMPACT_WINDOW, UNLOADED_N)
                                 for k in range(k_event, walked)),
        "step_down_impacts": impacts,
        "impact_after_step_down_Ns": max((r["intensity_Ns"] for r in impacts
                                          if r["intensity_Ns"] is not None), default=None),
        "impact_after_step_down_window_Ns": max((r["window_Ns"] for r in impacts
                                                 if r["window_Ns"] is not None), default=None),
        "stance_toes_m": [round(x, 4) for x in toes],
        "shin_events": [{"t": e["t"], "kind": e["kind"]} for e in traj.events
                  if e["kind"] in ("shin_contact", "shin_blocked")],
        "risers": ground.to_profile(),
    }
    if figure_dir is not None:
        record["figures"] = course_figures(traj, gait, ground, record, controller, model,
                                           Path(figure_dir))
    record["wall_s"] = time.perf_counter() - t0
    return record


def flat_reference(controller: str, model: str, sensing: str, dt,
                   steps: int = FLAT_REFERENCE_STEPS, thetas: str | None = None) -> dict:
    """The same measurements on flat ground (steps 1..steps-1: the start's step left out)."""
    from robustwalk.impact_intensity import IMPACT_WINDOW, landing_intensities, summary

    traj, _, _, params = _simulate("flat", controller, model, sensing, dt, steps, thetas)
    walked = traj.steps_walked
    p2p = traj.torso_p2p_deg()[1:walked]
    forces = [f for f in (settled_stance_force(traj, k, IMPACT_WINDOW)
                          for k in range(1, walked)) if f is not None]
    landings = landing_intensities(traj, params)
    return {"outcome": traj.outcome, "failure": traj.failure, "steps": traj.steps,
            "torso_p2p_deg": max(p2p) if p2p else None,
            "min_stance_force_N": min(forces) if forces else None,
            "stance_unloaded_s": sum(unloaded_time(traj, k, IMPACT_WINDOW, UNLOADED_N)
                                     for k in range(1, walked)),
            "impact_intensity_Ns": summary([r["intensity_Ns"] for r in landings]),
            "impact_intensity_window_Ns": summary([r["window_Ns"] for r in landings])}


def course_title(record: dict, controller: str, model: str) -> str:
    """A course figure's title: the course, the walk's outcome and the modes it walked; a long
    course's modes run over several lines (a two-column figure holds about 100 characters)."""
    import textwrap

    cause = "" if record["failure"] is None else f" ({record['failure']})"
    modes = " \u2192 ".join(record["mode_sequence"])
    return textwrap.fill(f"{record['course']}: {model} model, {controller}: "
                         f"{record['outcome']}{cause}; modes walked: {modes}", width=100)


def course_figures(traj, gait, ground, record, controller, model, out: Path) -> list[str]:
    from robustwalk.plotting import course_figure

    fig = course_figure(traj, gait.theta_plus, gait.theta_minus, ground,
                        title=course_title(record, controller, model),
                        steps_walked=len(record["modes"]))
    make_output_dir(out)
    return save_paper_figure(fig, out / record["course"])


# --------------------------------------------------------------------------------------------
# The study
# --------------------------------------------------------------------------------------------

def protocol(controller: str, model: str, sensing: str, dt, steps_after: int,
             thetas: str | None = None) -> dict:
    from dataclasses import asdict

    from robustwalk.impact_intensity import IMPACT_WINDOW
    from robustwalk.simulator import SimOptions
    from studies.random_terrain import gait_digest

    opts = SimOptions().with_step(model, dt)
    from robustwalk.controllers.fsm import DEFAULT_THETAS

    return {"controller": controller, "model": model, "sensing": sensing,
            "thetas": (thetas or DEFAULT_THETAS) if controller == "fsm" else None,
            "integration_step_s": opts.integration_step(model),
            "integrator": opts.integration(model)["integrator"], "steps_after": steps_after,
            "completion": f"not fallen and {steps_after} completed steps begun with the "
                          "stance toe beyond the last riser",
            "event_step": f"the first step whose swing toe comes within {EVENT_REACH:g} m of "
                          "the first riser or passes it",
            "torso_p2p_deg": "largest per-step torso peak-to-peak from the event step on",
            "min_stance_force_N": f"smallest stance-toe F_n from the event step on, each "
                                  f"step's samples {IMPACT_WINDOW:g} s after its start on",
            "impact": "I_F by the thesis's definition (robustwalk.impact_intensity, intensity_Ns) "
                      "and "
                      "our momentum window (window_Ns) of the landing that first put the "
                      "stance toe beyond each drop riser",
            "gait_sha256": gait_digest(),
            "placement": {**asdict(PLACEMENT),
                          **{name: getattr(PLACEMENT, name) for name in
                             ("early_phase", "late_phase", "latest_early_phase")}}}


def run_study(courses: list[str], *, controller: str, model: str, sensing: str, dt,
              steps_after: int, jobs: int = 1, out: Path | None = None,
              progress: bool = True, thetas: str | None = None) -> dict:
    from joblib import Parallel, delayed
    from tqdm import tqdm

    t0 = time.perf_counter()
    figure_dir = None if out is None else Path(out)
    tasks = [delayed(walk_course)(c, controller=controller, model=model, sensing=sensing, dt=dt,
                                  steps_after=steps_after, figure_dir=figure_dir, thetas=thetas)
             for c in courses]
    tasks.append(delayed(flat_reference)(controller, model, sensing, dt, thetas=thetas))
    records, flat = {}, None
    results = Parallel(n_jobs=jobs, return_as="generator_unordered")(tasks)
    with tqdm(total=len(tasks), desc="courses", unit="walk", file=sys.stderr,
              disable=not progress) as bar:
        for r in results:
            if "course" in r:
                records[r["course"]] = r
            else:
                flat = r
            bar.update(1)
    return {"courses": [records[c] for c in courses], "flat_reference": flat,
            "protocol": protocol(controller, model, sensing, dt, steps_after, thetas),
            "wall_s": time.perf_counter() - t0, "jobs": jobs}


def courses_csv(result: dict) -> str:
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(CSV_FIELDS)
    for r in result["courses"]:
        row = dict(r, mode_sequence=" ".join(r["mode_sequence"]))
        writer.writerow(["" if row[f] is None else row[f] for f in CSV_FIELDS])
    return buf.getvalue()


def _fmt(value, spec: str) -> str:
    return "-" if value is None else format(value, spec)


def format_table(result: dict) -> str:
    width = max([5] + [len(" ".join(r["mode_sequence"])) for r in result["courses"]]) + 1
    lines = [f"{'course':<27}{'outcome':<22}{'steps':>6}{'after':>6}  {'modes':<{width}}"
             f"{'torso p2p':>10}{'min F_n':>9}{'I_F down':>9}"]
    for r in result["courses"]:
        verdict = r["outcome"] + ("" if r["failure"] is None else f" ({r['failure']})")
        lines.append(f"{r['course']:<27}{verdict:<22}{r['steps']:>6}"
                     f"{r['steps_after_last_obstacle']:>6}  {' '.join(r['mode_sequence']):<{width}}"
                     f"{_fmt(r['torso_p2p_deg'], '.1f'):>10}"
                     f"{_fmt(r['min_stance_force_N'], '.0f'):>9}"
                     f"{_fmt(r['impact_after_step_down_Ns'], '.1f'):>9}")
    f = result["flat_reference"]
    p = result["protocol"]
    lines.append(f"{'flat (reference)':<27}{f['outcome']:<22}{f['steps']:>6}{'':>6}  {'':<{width}}"
                 f"{_fmt(f['torso_p2p_deg'], '.1f'):>10}{_fmt(f['min_stance_force_N'], '.0f'):>9}"
                 f"{_fmt(f['impact_intensity_Ns']['mean'], '.1f'):>9}")
    lines.append(f"{p['model']} model, {p['controller']}, sensing {p['sensing']}, integration "
                 f"step {p['integration_step_s']:.6g} s; torso p2p (deg) and min F_n (N) from "
                 f"the event step on; I_F (N s) of the landing after a step-down; wall "
                 f"{result['wall_s']:.0f} s")
    return "\n".join(lines)


def write_outputs(result: dict, out: Path) -> list[str]:
    make_output_dir(out)
    write_text(out / "courses.csv", courses_csv(result))
    files = [str(out / "courses.csv")] + [p for r in result["courses"]
                                          for p in r.get("figures", [])]
    result["files"] = files + [str(out / "summary.json")]
    write_json(out / "summary.json", result)
    return result["files"]


# --------------------------------------------------------------------------------------------
# The command
# --------------------------------------------------------------------------------------------

def parse_courses(text: str | None) -> list[str]:
    """``--courses``: distinct names of ``terrain.COURSES``, comma-separated (default all)."""
    from robustwalk.terrain import COURSES
    from studies.options import parse_names

    if text is None:
        return list(COURSES)
    return parse_names(text, "--courses", "course", COURSES)


def build_parser():
    from robustwalk.controllers.fsm import THETA_SETS
    from robustwalk.controllers.registry import ALL_CONTROLLERS

    ap = make_parser("python -m studies.courses", __doc__.split("\n\n")[0],
                     epilog="\n\n".join(__doc__.split("\n\n")[2:]))
    ap.add_argument("--courses", default=None, metavar="A,B,...",
                    help="comma-separated course names (default: every course of "
                         "robustwalk.terrain.COURSES)")
    ap.add_argument("--controller", default=DEFAULT_CONTROLLER,
                    help=f"one of {', '.join(ALL_CONTROLLERS)}")
    ap.add_argument("--model", choices=MODELS, default="detailed", help="the robot model")
    ap.add_argument("--sensing", choices=SENSING, default="exact",
                    help="exact or realistic (quantised encoders, numerical rates)")
    ap.add_argument("--dt", type=positive_float, default=None, metavar="SECONDS",
                    help="integration step, a whole fraction of the 1 ms sample period "
                         "(default 1e-3 design, 1.25e-4 detailed); divide it to check a verdict")
    ap.add_argument("--steps-after", type=number(int, 1, 50, why="steps walked after the "
                                                 "last riser"),
                    default=STEPS_AFTER, metavar="N",
                    help="completed steps beyond the last riser that complete a course")
    ap.add_argument("--jobs", type=number(int, 1, 256, why="joblib worker processes"),
                    default=1, help="parallel walks (joblib)")
    ap.add_argument("--out", default=None, metavar="DIR", type=output_dir,
                    help="directory for summary.json, courses.csv and one figure per course "
                         "(PNG and PDF), created if missing")
    ap.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    ap.add_argument("--thetas", choices=THETA_SETS, default=None,
                    help="fsm: the reflexes' parameters: the detailed protocol's optima "
                         "(detailed, the default), the design protocol's (design) or the "
                         "thesis's printed ones (thesis)")
    add_json_argument(ap)
    return ap


def body(args) -> int:
    from robustwalk.jitcache import announce_compilation
    from robustwalk.controllers.registry import ALL_CONTROLLERS
    from robustwalk.simulator import SimOptions

    courses = parse_courses(args.courses)
    if args.controller not in ALL_CONTROLLERS:
        raise UsageError(f"unknown controller {args.controller!r}: expected one of "
                         f"{', '.join(ALL_CONTROLLERS)}")
    if args.thetas is not None and args.controller != "fsm":
        raise UsageError(f"argument --thetas: goes with --controller fsm, not {args.controller}")
    try:  # a --dt that does not divide the sample period: exit 2
        SimOptions().with_step(args.model, args.dt)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    announce_compilation()
    out = None if args.out is None else Path(args.out)
    result = run_study(courses, controller=args.controller, model=args.model,
                       sensing=args.sensing, dt=args.dt, steps_after=args.steps_after,
                       jobs=args.jobs, out=out, progress=not args.no_progress, thetas=args.thetas)
    if out is not None:
        write_outputs(result, out)
    emit_report(result, args.json, lambda _: format_table(result))
    return 0


def main(argv: list[str] | None = None) -> int:
    return run_cli(build_parser(), body, argv)


if __name__ == "__main__":
    sys.exit(main())
