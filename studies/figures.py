"""``python -m studies.figures --out DIR [--quick] [--jobs J] [--json [FILE]]``: regenerate
every figure.

Figures are never committed; this command makes them all, as PNG and PDF, by calling the
functions behind the package's commands (so each figure is exactly what its command produces).
Files named for a thesis figure carry its number (``fig_h5`` ... ``fig_h10``):

* ``outer_loop/``: Fig. H.5 (gamma_min over nu on the robot's map, ``studies.tradeoff``),
  Figs. H.6-H.7 (the robot's gain in the saturated linear loop under 500 random disturbance
  sequences, ``studies.linear_verification``), the shipped design
  ``robustwalk/data/outer_design.json`` and its map;
* ``appendix_h/``: Fig. H.8 (an H.4 terrain with the robot's hip and toe paths, rw+outer+re
  walking it), Figs. H.9 (rw, rw+outer) and H.10 (rw, rw+outer, rw+outer+re and ours,
  rw+outer+fsm): failure rates
  with Wilson intervals and the causes, from the 150-terrain study of
  ``studies.random_terrain --seed 9000`` at H.4's 1.5-5 cm and at 2-6.5 cm, stored in
  ``appendix_h/study_*`` (resumable: a second run walks only what is not stored there);
* ``attenuation/``: the nonlinear attenuation figure (``studies.attenuation``, rw and rw+outer
  under 50 random height sequences);
* ``roughness/``: the failure rate against the riser height (``studies.roughness``, rw,
  rw+outer, rw+outer+re, rw+outer+fsm; studies stored below it, resumable);
* ``walks/``: the stored gait walked on the design model on flat ground, and on the detailed
  model over a blind 7.5 cm step-down and a 7 cm step-up (the panels of Figs. 5.8-5.9);
* ``courses/``: the blind courses of Chs. V-VII (``studies.courses`` with its default
  controller on the detailed model), one figure per course like Figs. 6.11 and 7.8;
* ``single_changes/``: the shipped outer-loop design on the detailed model against its own
  linear map after single drops and rises of 2, 3 and 5 cm (``studies.single_changes``);
* ``falls/``: why rw fails on the H.4 random terrain (``studies.falls``), from the 150-terrain
  study of ``studies.random_terrain --seed 9000`` stored in ``falls/study``.

Every figure is drawn in the paper style (``robustwalk.figure_style``: one or two columns
wide, 300 dpi PNG and vector PDF) and held to the layout rules of ``robustwalk.figure_check``
as it is saved. ``index.html`` shows them all, each with its caption, the command that makes
it alone, its data and what the layout check found.

``--quick`` uses 5 trade-off points, 50 disturbance runs, short walks (still past the riser),
one course, two single changes, 1 random terrain per App. H study and roughness level, 2 for
the fall analysis, and 2 attenuation sequences (for tests: every figure drawn, from the least
data that draws it); each quick figure says so in its corner, with how much it was drawn
from. ``--jobs`` walks the studies in parallel.
"""

from __future__ import annotations

import contextlib
import sys
import time
from pathlib import Path

from robustwalk.cli import (FIGURE_DEFECTS, add_json_argument, emit_json, figure_note,
                            make_output_dir, make_parser, number, output_dir, run_cli,
                            save_paper_figure, write_json, write_text)
from robustwalk.controllers.interface import Sensing
from robustwalk.models import ModelName

#: (file stem, model, terrain, steps, quick steps); the quick walks still pass the riser at
#: x = 1 m (the stored gait's step is 0.39 m)
WALKS = (
    ("design_flat", "design", "flat", 6, 3),
    ("detailed_stepdown_7_5cm", "detailed", "step:-0.075", 8, 5),
    ("detailed_stepup_7cm", "detailed", "step:0.07", 8, 5),
)
#: App. H.5's three controllers and ours, the loop around the whole fsm, and the two ranges
#: their study is drawn at: H.4's and the rougher ground where the outer loop shows (m)
H_CONTROLLERS = ("rw", "rw+outer", "rw+outer+re", "rw+outer+fsm")
H_RANGES = ((0.015, 0.05), (0.02, 0.065))
#: the App. H study: terrains, quick terrains, seed of the first; Fig. H.8's terrain
H_STUDY = (150, 1, 9000)
H8_TERRAIN = "random:9000"
#: the course of ``--quick`` (one riser: a short walk)
QUICK_COURSES = "stepup12_5"
#: the fall analysis's study (App. H.4): terrains, quick terrains, seed of the first, controller
FALLS_STUDY = (150, 2, 9000, "rw")


def _entry(stem: Path, caption: str, command: str, data=()) -> dict:
    return {"stem": Path(stem), "caption": caption, "command": command,
            "data": [Path(d) for d in data]}


def _figure(label: str, make, *args, **kw) -> tuple[dict, list[dict]]:
    """Make one figure group by calling its study's function (which returns its figures'
    index entries); a failure (an exception other than Ctrl-C) becomes part of the report, in
    one line, and the next group is made."""
    sys.stderr.write(f"[figures] {label}\n")
    try:
        with contextlib.redirect_stdout(sys.stderr):
            entries = make(*args, **kw)
    except (ValueError, RuntimeError, OSError) as exc:
        return {"figure": label, "ok": False, "error": " ".join(str(exc).split())}, []
    return {"figure": label, "ok": True, "error": None}, entries


def _quick(quick: bool, what: str):
    return figure_note(what if quick else None)


def _outer_loop(ol: Path, quick: bool) -> list[dict]:
    """Figs. H.5-H.7 on the robot: the trade-off on the shipped design's map, the shipped
    design in the saturated linear loop."""
    from lmi.system import load_system_and_disturbance
    from robustwalk.controllers.outer import shipped_design, shipped_map
    from lmi.record import load_linear_design
    from robustwalk.controllers.outer_design import MAKE_DESIGN, OuterDesign
    from studies import linear_verification, tradeoff

    design, robot_map = shipped_design(), shipped_map()
    if design is None or robot_map is None:
        raise RuntimeError(f"no shipped design and map: {MAKE_DESIGN} makes them")
    unit = tradeoff.gamma_unit_of(robot_map)
    record = OuterDesign.load(str(design)).record
    sys_, lam, sigma_w = load_system_and_disturbance(str(robot_map))
    points, runs = (5, 50) if quick else (30, 500)
    sweep = tradeoff.sweep(sys_, lam, sigma_w, points, progress=False)
    sweep["system_file"] = str(robot_map)
    with _quick(quick, f"{points} values of nu"):
        sweep["files"] = tradeoff.write_outputs(sweep, ol, unit, stem="fig_h5",
                                                design_point=(record["nu_deg"], record["gamma"]))
    write_json(ol / "fig_h5.json", sweep)
    res = linear_verification.run_study(load_linear_design(str(design)), runs=runs, steps=100,
                                        seed=0)
    res["gain_file"] = str(design)
    with _quick(quick, f"{runs} disturbance sequences"):
        res["files"] = linear_verification.write_figures(res, ol, unit)
    res.pop("_arrays")
    write_json(ol / "fig_h6_h7.json", res)
    return [
        _entry(ol / "fig_h5", "Fig. H.5 on the robot: the least gain bound gamma_min of "
               "Theorem H.1 against the saturation level nu, on the shipped design's regressed "
               "map; the star is the shipped design.",
               f"python -m studies.tradeoff --system {robot_map} --points {points} --out {ol}",
               [ol / "fig_h5.json", ol / "tradeoff.csv"]),
        _entry(ol / "fig_h6", "Fig. H.6 on the robot: one run of the shipped design in the "
               "saturated linear loop (H.18): (a) the running gain against gamma, (b) the "
               "inputs between -nu and +nu (the first of the sequences of Fig. H.7).",
               f"python -m studies.linear_verification --runs {runs} --steps 100 --seed 0 "
               f"--out {ol}",
               [ol / "fig_h6_h7.json"]),
        _entry(ol / "fig_h7", f"Fig. H.7 on the robot: the gain of each of {runs} random "
               "disturbance sequences, closed and open loop, against gamma.",
               f"python -m studies.linear_verification --runs {runs} --steps 100 --seed 0 "
               f"--out {ol}",
               [ol / "fig_h6_h7.json"]),
    ]


def _appendix_h(h_dir: Path, quick: bool, jobs: int) -> list[dict]:
    """Fig. H.8 from a walk, Figs. H.9-H.10 from the four controllers' study at each range."""
    from robustwalk.params import MabelParams
    from robustwalk.walkspec import walk
    from studies import appendix_h, random_terrain

    runs, quick_runs, seed = H_STUDY
    n = quick_runs if quick else runs
    steps = 8 if quick else 32
    done = walk(model="detailed", controller="rw+outer+re", terrain=H8_TERRAIN, steps=steps)
    run = done.run
    write_json(h_dir / "fig_h8.json", done.summary)
    with _quick(quick, f"{steps} steps"):
        save_paper_figure(appendix_h.fig_h8(
            run.trajectory, run.terrain, MabelParams().symmetric(),
            f"Fig. H.8 on the robot: {H8_TERRAIN} (App. H.4), rw+outer+re on the detailed "
            f"model: {done.outcome} ({done.summary['steps']} steps)"), h_dir / "fig_h8")
    entries = [_entry(h_dir / "fig_h8", "Fig. H.8 on the robot: an App. H.4 terrain, the hip's "
                      "height and each step's swing-toe path (a rapid elevation's in its own "
                      "colour) over it.",
                      f"python -m robustwalk.walk --model detailed --controller rw+outer+re "
                      f"--terrain {H8_TERRAIN} --steps {steps} --plot fig_h8.png",
                      [h_dir / "fig_h8.json"])]
    for low, high in H_RANGES:
        tag = f"{100 * low:g}-{100 * high:g}cm"
        study = make_output_dir(h_dir / f"study_{tag}")
        result = random_terrain.run_study(n, seed=seed, controllers=list(H_CONTROLLERS),
                                          model=ModelName.DETAILED, out=study, jobs=jobs,
                                          progress=False, heights=(low, high))
        write_json(h_dir / f"study_{tag}.json", {**result.summary, "out": str(study)})
        where = f"risers {100 * low:g}-{100 * high:g} cm"
        command = (f"python -m studies.random_terrain --runs {n} --seed {seed} --heights "
                   f"{low:g}:{high:g} --controllers {','.join(H_CONTROLLERS)} --model detailed "
                   f"--out {study}")
        with _quick(quick, f"{n} terrain{'s' if n != 1 else ''} per controller"):
            for fig_n, names in (("9", H_CONTROLLERS[:2]), ("10", H_CONTROLLERS)):
                save_paper_figure(appendix_h.failure_figure(
                    result.summary, names, f"Fig. H.{fig_n} on the robot: {where}"),
                    h_dir / f"fig_h{fig_n}_{tag}")
                entries.append(_entry(
                    h_dir / f"fig_h{fig_n}_{tag}",
                    f"Fig. H.{fig_n} on the robot, {where}: the failure rate of "
                    f"{', '.join(names)} on the same {n} App. H.4 terrains (detailed model), "
                    "split by cause, with its Wilson 95 % interval.", command,
                    [h_dir / f"study_{tag}.json", study / "runs.csv"]))
    return entries


def _attenuation(a_dir: Path, quick: bool, jobs: int) -> list[dict]:
    from robustwalk.controllers.outer_design import OuterDesign
    from studies import attenuation

    design = OuterDesign.load()
    sequences, steps = (2, 6) if quick else (50, 20)
    result = attenuation.run_study(sequences, steps=steps, w_bound=attenuation.DESIGN_LAMBDA,
                                   seed=0, controllers=["rw", "rw+outer"],
                                   model=ModelName.DETAILED, delay=design.delay,
                                   gain=design.record, jobs=jobs, progress=False)
    result["gain_file"] = design.source
    with _quick(quick, f"{sequences} sequences of {steps} steps"):
        attenuation.write_outputs(result, a_dir)
    return [_entry(a_dir / "attenuation", f"The attenuation on the robot: rw and rw+outer under "
                   f"{sequences} random height sequences of {steps} steps within the design's "
                   "bound; (a) each run's gain against gamma_min, (b) the output of the "
                   "completed runs.",
                   f"python -m studies.attenuation --sequences {sequences} --steps {steps} "
                   "--seed 0 --controllers rw,rw+outer --model detailed",
                   [a_dir / "attenuation.json", a_dir / "runs.csv"])]


def _roughness(r_dir: Path, quick: bool, jobs: int) -> list[dict]:
    from studies import roughness

    levels = roughness.DEFAULT_LEVELS[:2] if quick else roughness.DEFAULT_LEVELS
    runs = 1 if quick else roughness.DEFAULT_RUNS
    result = roughness.study(levels, runs=runs, seed=roughness.DEFAULT_SEED,
                             controllers=H_CONTROLLERS, model=ModelName.DETAILED, out=r_dir,
                             jobs=jobs, progress=False)
    write_json(r_dir / "roughness.json", result.record())
    with _quick(quick, f"{len(levels)} levels, {runs} terrain{'s' if runs != 1 else ''} each"):
        roughness.figure(result, r_dir / "roughness")
    spec = ",".join(f"{lo:g}:{hi:g}" for lo, hi in levels)
    return [_entry(r_dir / "roughness", "The failure rate against the riser heights of the "
                   f"terrain ({runs} App. H.4 terrains per level, the same seeds at every "
                   f"level), {', '.join(H_CONTROLLERS)}, with Wilson 95 % intervals.",
                   f"python -m studies.roughness --levels {spec} --runs {runs} --seed "
                   f"{roughness.DEFAULT_SEED} --controllers {','.join(H_CONTROLLERS)} "
                   f"--out {r_dir}", [r_dir / "roughness.json"])]


def _walk(walks: Path, stem: str, model: str, terrain: str, steps: int,
          quick: bool) -> list[dict]:
    from robustwalk.walkspec import walk

    done = walk(model=model, controller="rw", terrain=terrain, steps=steps)
    r = done.summary
    write_json(walks / f"{stem}.json", r)
    with _quick(quick, f"{steps} steps"):
        save_paper_figure(done.figure(title=f"{model} model, rw, {terrain}: {r['outcome']} "
                                    f"({r['steps']} steps)"), walks / stem)
    return [_entry(walks / stem, f"A walk of rw on the {model} model over {terrain} (the "
                   "panels of Figs. 5.8-5.9): the robot to scale, then the torso's pitch, the "
                   "phase variable, the stance spring and the stance toe's normal force.",
                   f"python -m robustwalk.walk --model {model} --controller rw --terrain "
                   f"{terrain} --steps {steps} --plot {stem}.png", [walks / f"{stem}.json"])]


def _courses(course_dir: Path, quick: bool, jobs: int) -> list[dict]:
    from studies import courses

    names = courses.parse_courses(QUICK_COURSES if quick else None)
    # one process: the figures are drawn (noted, checked) where the walks run
    del jobs
    with _quick(quick, f"{len(names)} course"):
        result = courses.run_study(names, controller=courses.DEFAULT_CONTROLLER,
                                   model=ModelName.DETAILED, sensing=Sensing.EXACT, dt=None,
                                   steps_after=courses.STEPS_AFTER, jobs=1, out=course_dir,
                                   progress=False)
    courses.write_outputs(result, course_dir)
    write_json(course_dir / "courses.json", result)
    return [_entry(course_dir / c, f"The blind course {c} walked by the "
                   f"{courses.DEFAULT_CONTROLLER} on the detailed model (like Figs. 6.11 and "
                   "7.8): each step's stick figure and swing-toe path, the torso's pitch, the "
                   "phase and the mode.",
                   f"python -m studies.courses --courses {c} --controller "
                   f"{courses.DEFAULT_CONTROLLER} --model detailed --out {course_dir}",
                   [course_dir / "courses.json", course_dir / "courses.csv"]) for c in names]


def _falls(fall_dir: Path, quick: bool, jobs: int) -> list[dict]:
    from studies import falls, random_terrain

    runs, quick_runs, seed, controller = FALLS_STUDY
    n = quick_runs if quick else runs
    study = make_output_dir(fall_dir / "study")
    done = random_terrain.run_study(n, seed=seed, controllers=[controller],
                                    model=ModelName.DETAILED, out=study, jobs=jobs,
                                    progress=False)
    write_json(fall_dir / "study.json", {**done.summary, "out": str(study)})
    stored, older = falls.load_runs(study, "detailed", controller)
    analysis = falls.analyse(stored)
    title = f"Why {controller} fails: {analysis['runs']} App. H.4 terrains, detailed model"
    with _quick(quick, f"{n} terrains"):
        files = falls.write_outputs(falls.step_rows(stored), analysis, fall_dir, title)
    write_json(fall_dir / "falls.json", {"dir": str(study), "model": "detailed",
                                         "controller": controller,
                                         "older_protocol_runs": older, **analysis,
                                         "files": files})
    return [_entry(fall_dir / "falls", f"Why {controller} fails on {n} App. H.4 terrains: (a) "
                   "the failures by cause against the fall step's height change, (b) the hip "
                   "speed at each step against its streak's height change, (c) the stance "
                   "toe's bounces after touchdown.",
                   f"python -m studies.falls {study} --controller {controller} --out "
                   f"{fall_dir}", [fall_dir / "falls.json", fall_dir / "falls_steps.csv"])]


def _single_changes(sc_dir: Path, quick: bool) -> list[dict]:
    from robustwalk.controllers.outer_design import OuterDesign
    from studies import single_changes

    design = OuterDesign.load().record
    changes = (-0.05, 0.03) if quick else single_changes.DEFAULT_CHANGES
    steps = 8 if quick else single_changes.DEFAULT_STEPS
    record, responses = single_changes.study(design, changes=changes, steps=steps)
    with _quick(quick, f"{len(changes)} changes, {steps} steps"):
        save_paper_figure(single_changes.figure(responses, design), sc_dir / "single_changes")
    write_json(sc_dir / "single_changes.json", record)
    spec = ",".join(f"{c:g}" for c in changes)
    return [_entry(sc_dir / "single_changes", "The shipped design on the detailed model "
                   "against its own linear loop after one drop or rise of the ground: the "
                   "output eta and the inputs section by section.",
                   f"python -m studies.single_changes --changes {spec} --out {sc_dir}",
                   [sc_dir / "single_changes.json"])]


def make_figures(out: Path, quick: bool = False, jobs: int = 1) -> list[dict]:
    """Every figure under ``out`` (the module docstring lists them) and ``out``/index.html;
    one report entry per group: ``{"figure", "ok", "error", "seconds"}``."""
    from studies.figure_index import Entry, index_html, relative

    out = Path(out)
    groups = [("outer_loop", _outer_loop, (quick,)),
              ("appendix_h", _appendix_h, (quick, jobs)),
              ("attenuation", _attenuation, (quick, jobs)),
              ("roughness", _roughness, (quick, jobs))]
    groups += [(stem, _walk, (stem, model, terrain, quick_steps if quick else steps, quick))
               for stem, model, terrain, steps, quick_steps in WALKS]
    groups += [("courses", _courses, (quick, jobs)), ("single_changes", _single_changes, (quick,)),
               ("falls", _falls, (quick, jobs))]
    done, entries = [], []
    for label, make, args in groups:
        where = make_output_dir(out / ("walks" if make is _walk else label))
        t0 = time.perf_counter()
        report, made = _figure(label, make, where, *args)
        done.append({**report, "seconds": round(time.perf_counter() - t0, 1)})
        entries += made
    page = [Entry(png=relative(f"{e['stem']}.png", out), pdf=relative(f"{e['stem']}.pdf", out),
                  caption=e["caption"], command=e["command"],
                  data=tuple(relative(d, out) for d in e["data"]),
                  defects=tuple(FIGURE_DEFECTS.get(f"{e['stem']}.png", ())))
            for e in entries]
    made_by = f"python -m studies.figures --out {out}" + (" --quick" if quick else "")
    write_text(out / "index.html", index_html(
        page, title="robustwalk: every figure" + (" (quick)" if quick else ""),
        made_by=made_by, failed=[d for d in done if not d["ok"]]))
    return done


def main(argv: list[str] | None = None) -> int:
    parser = make_parser("python -m studies.figures",
                         "Regenerate every figure (PNG and PDF) and an index page of them.",
                         exit_codes={3: "a figure group failed (the report lists it)"})
    parser.add_argument("--out", default="results/figures", metavar="DIR", type=output_dir,
                        help="output directory, created if missing")
    parser.add_argument("--quick", action="store_true",
                        help="fewer sweep points, runs and steps (for tests)")
    parser.add_argument("--jobs", type=number(int, 1, 256, why="joblib worker processes"),
                        default=1, help="parallel walks of the studies")
    add_json_argument(parser)

    def body(args) -> int:
        done = make_figures(Path(args.out), quick=args.quick, jobs=args.jobs)
        files = sorted(str(p) for p in Path(args.out).rglob("*") if p.suffix in (".png", ".pdf"))
        failed = [d for d in done if not d["ok"]]
        index = str(Path(args.out) / "index.html")
        defects = {f: d for f, d in FIGURE_DEFECTS.items() if d and f in files}
        if args.json is not None:
            emit_json({"out": args.out, "index": index, "figures": files, "groups": done,
                       "failed": [d["figure"] for d in failed], "layout_defects": defects},
                      args.json)
        else:
            print("\n".join(files + [index]))
            if defects:
                print(f"{len(defects)} figures with layout defects (listed in {index})")
        return 3 if failed else 0

    return run_cli(parser, body, argv)


if __name__ == "__main__":
    raise SystemExit(main())
