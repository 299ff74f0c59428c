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

``--quick`` uses 5 trade-off points, 50 disturbance runs, short walks (still past the riser),
one course, two single changes, 1 random terrain per App. H study and roughness level, 2 for
the fall analysis, and 2 attenuation sequences (for tests: every figure drawn, from the least
data that draws it). ``--jobs`` walks the studies in parallel.
"""

from __future__ import annotations

import contextlib
import sys
from pathlib import Path

from robustwalk.cli import (add_json_argument, emit_json, make_output_dir, make_parser, number,
                            output_dir, run_cli, save_figure, write_json)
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


def _figure(label: str, make, *args, **kw) -> dict:
    """Make one figure group by calling its study's function; a failure (an exception other
    than Ctrl-C) becomes part of the report, in one line, and the next group is made."""
    sys.stderr.write(f"[figures] {label}\n")
    try:
        with contextlib.redirect_stdout(sys.stderr):
            make(*args, **kw)
    except (ValueError, RuntimeError, OSError) as exc:
        return {"figure": label, "ok": False, "error": " ".join(str(exc).split())}
    return {"figure": label, "ok": True, "error": None}


def save_both(fig, stem: Path, dpi: int = 200) -> list[str]:
    """``stem``.png and ``stem``.pdf of a paper figure; the figure is closed."""
    import matplotlib.pyplot as plt

    files = []
    for ext in ("png", "pdf"):
        path = Path(f"{stem}.{ext}")
        save_figure(fig, path, dpi=dpi, bbox_inches="tight")
        files.append(str(path))
    plt.close(fig)
    return files


def _outer_loop(ol: Path, quick: bool) -> None:
    """Figs. H.5-H.7 on the robot: the trade-off on the shipped design's map, the shipped
    design in the saturated linear loop."""
    from lmi.system import load_system_and_disturbance
    from robustwalk.controllers.outer import shipped_design, shipped_map
    from lmi.record import load_linear_design
    from robustwalk.controllers.outer_design import MAKE_DESIGN
    from studies import linear_verification, tradeoff

    design, robot_map = shipped_design(), shipped_map()
    if design is None or robot_map is None:
        raise RuntimeError(f"no shipped design and map: {MAKE_DESIGN} makes them")
    unit = tradeoff.gamma_unit_of(robot_map)
    sys_, lam, sigma_w = load_system_and_disturbance(str(robot_map))
    sweep = tradeoff.sweep(sys_, lam, sigma_w, 5 if quick else 30, progress=False)
    sweep["system_file"] = str(robot_map)
    sweep["files"] = tradeoff.write_outputs(sweep, ol, unit, stem="fig_h5")
    write_json(ol / "fig_h5.json", sweep)
    res = linear_verification.run_study(load_linear_design(str(design)),
                                        runs=50 if quick else 500, steps=100, seed=0)
    res["gain_file"] = str(design)
    res["files"] = linear_verification.write_figures(res, ol, unit)
    res.pop("_arrays")
    write_json(ol / "fig_h6_h7.json", res)


def _appendix_h(h_dir: Path, quick: bool, jobs: int) -> None:
    """Fig. H.8 from a walk, Figs. H.9-H.10 from the three controllers' study at each range."""
    from robustwalk.params import MabelParams
    from robustwalk.walkspec import walk
    from studies import appendix_h, random_terrain

    runs, quick_runs, seed = H_STUDY
    done = walk(model="detailed", controller="rw+outer+re", terrain=H8_TERRAIN,
                steps=8 if quick else 32)
    run = done.run
    save_both(appendix_h.fig_h8(
        run.trajectory, run.terrain, MabelParams().symmetric(),
        f"{H8_TERRAIN} (H.4), rw+outer+re on the detailed model: {done.outcome} "
        f"({done.summary['steps']} steps)"),
        h_dir / "fig_h8")
    for low, high in H_RANGES:
        tag = f"{100 * low:g}-{100 * high:g}cm"
        study = make_output_dir(h_dir / f"study_{tag}")
        result = random_terrain.run_study(quick_runs if quick else runs, seed=seed,
                                          controllers=list(H_CONTROLLERS),
                                          model=ModelName.DETAILED, out=study, jobs=jobs,
                                          progress=False, heights=(low, high))
        write_json(h_dir / f"study_{tag}.json", {**result.summary, "out": str(study)})
        where = f"risers {100 * low:g}-{100 * high:g} cm"
        save_both(appendix_h.failure_figure(
            result.summary, H_CONTROLLERS[:2], f"Fig. H.9 on the robot: {where}"),
            h_dir / f"fig_h9_{tag}")
        save_both(appendix_h.failure_figure(
            result.summary, H_CONTROLLERS, f"Fig. H.10 on the robot: {where}"),
            h_dir / f"fig_h10_{tag}")


def _attenuation(a_dir: Path, quick: bool, jobs: int) -> None:
    from robustwalk.controllers.outer_design import OuterDesign
    from studies import attenuation

    design = OuterDesign.load()
    gain = design.record
    result = attenuation.run_study(2 if quick else 50, steps=6 if quick else 20,
                                   w_bound=attenuation.DESIGN_LAMBDA, seed=0,
                                   controllers=["rw", "rw+outer"], model=ModelName.DETAILED,
                                   delay=design.delay, gain=gain, jobs=jobs, progress=False)
    result["gain_file"] = design.source
    attenuation.write_outputs(result, a_dir)


def _roughness(r_dir: Path, quick: bool, jobs: int) -> None:
    from studies import roughness

    levels = roughness.DEFAULT_LEVELS[:2] if quick else roughness.DEFAULT_LEVELS
    result = roughness.study(levels, runs=1 if quick else roughness.DEFAULT_RUNS,
                             seed=roughness.DEFAULT_SEED, controllers=H_CONTROLLERS,
                             model=ModelName.DETAILED, out=r_dir, jobs=jobs, progress=False)
    write_json(r_dir / "roughness.json", result.record())
    roughness.figure(result, r_dir / "roughness")


def _walk(walks: Path, stem: str, model: str, terrain: str, steps: int) -> None:
    import matplotlib.pyplot as plt

    from robustwalk.walkspec import walk

    done = walk(model=model, controller="rw", terrain=terrain, steps=steps)
    r = done.summary
    fig = done.figure(title=f"{model} model, rw, {terrain}: {r['outcome']} ({r['steps']} steps)")
    for suffix in ("png", "pdf"):
        save_figure(fig, walks / f"{stem}.{suffix}", dpi=110)
    plt.close(fig)
    write_json(walks / f"{stem}.json", r)


def _courses(course_dir: Path, quick: bool, jobs: int) -> None:
    from studies import courses

    names = courses.parse_courses(QUICK_COURSES if quick else None)
    result = courses.run_study(names, controller=courses.DEFAULT_CONTROLLER,
                               model=ModelName.DETAILED, sensing=Sensing.EXACT, dt=None,
                               steps_after=courses.STEPS_AFTER, jobs=jobs, out=course_dir,
                               progress=False)
    courses.write_outputs(result, course_dir)
    write_json(course_dir / "courses.json", result)


def _falls(fall_dir: Path, quick: bool, jobs: int) -> None:
    from studies import falls, random_terrain

    runs, quick_runs, seed, controller = FALLS_STUDY
    study = make_output_dir(fall_dir / "study")
    done = random_terrain.run_study(quick_runs if quick else runs, seed=seed,
                                    controllers=[controller], model=ModelName.DETAILED,
                                    out=study, jobs=jobs, progress=False)
    write_json(fall_dir / "study.json", {**done.summary, "out": str(study)})
    stored, older = falls.load_runs(study, "detailed", controller)
    analysis = falls.analyse(stored)
    title = f"{controller} on the detailed model, {analysis['runs']} H.4 terrains"
    files = falls.write_outputs(falls.step_rows(stored), analysis, fall_dir, title)
    write_json(fall_dir / "falls.json", {"dir": str(study), "model": "detailed",
                                         "controller": controller,
                                         "older_protocol_runs": older, **analysis,
                                         "files": files})


def _single_changes(sc_dir: Path, quick: bool) -> None:
    import matplotlib.pyplot as plt

    from robustwalk.controllers.outer_design import OuterDesign
    from studies import single_changes

    design = OuterDesign.load().record
    changes = (-0.05, 0.03) if quick else single_changes.DEFAULT_CHANGES
    record, responses = single_changes.study(design, changes=changes, steps=8 if quick else
                                             single_changes.DEFAULT_STEPS)
    fig = single_changes.figure(responses, design)
    for suffix in ("png", "pdf"):
        save_figure(fig, sc_dir / f"single_changes.{suffix}", dpi=130)
    plt.close(fig)
    write_json(sc_dir / "single_changes.json", record)


def make_figures(out: Path, quick: bool = False, jobs: int = 1) -> list[dict]:
    """Every figure under ``out`` (the module docstring lists them); one report entry per
    group: ``{"figure", "ok", "error"}``."""
    out = Path(out)
    done = [_figure("outer_loop", _outer_loop, make_output_dir(out / "outer_loop"), quick)]
    done.append(_figure("appendix_h", _appendix_h, make_output_dir(out / "appendix_h"), quick,
                        jobs))
    done.append(_figure("attenuation", _attenuation, make_output_dir(out / "attenuation"),
                        quick, jobs))
    done.append(_figure("roughness", _roughness, make_output_dir(out / "roughness"), quick,
                        jobs))
    walks = make_output_dir(out / "walks")
    for stem, model, terrain, steps, quick_steps in WALKS:
        done.append(_figure(stem, _walk, walks, stem, model, terrain,
                            quick_steps if quick else steps))
    done.append(_figure("courses", _courses, make_output_dir(out / "courses"), quick, jobs))
    done.append(_figure("single_changes", _single_changes,
                        make_output_dir(out / "single_changes"), quick))
    done.append(_figure("falls", _falls, make_output_dir(out / "falls"), quick, jobs))
    return done


def main(argv: list[str] | None = None) -> int:
    parser = make_parser("python -m studies.figures", "Regenerate every figure (PNG and PDF).",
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
        if args.json is not None:
            emit_json({"out": args.out, "figures": files, "groups": done,
                       "failed": [d["figure"] for d in failed]}, args.json)
        else:
            print("\n".join(files))
        return 3 if failed else 0

    return run_cli(parser, body, argv)


if __name__ == "__main__":
    raise SystemExit(main())
