"""``python -m studies.figures --out DIR [--quick] [--json [FILE]]``: regenerate every figure.

Figures are never committed; this command makes them all, as PNG and PDF, by calling the
functions behind the package's commands (so each figure is exactly what its command produces):

* ``outer_loop/``: Fig. H.5 (gamma_min over nu, ``studies.tradeoff``) and Figs. H.6-H.7 (the
  saturated linear loop under 500 random disturbance sequences, ``studies.linear_verification``)
  on the design of ``python -m lmi --nu 5.14`` for the shipped example map;
* ``walks/``: the stored gait walked on the design model on flat ground, and on the detailed
  model over a blind 7.5 cm step-down and a 7 cm step-up (the panels of Figs. 5.8-5.9);
* ``courses/``: the blind courses of Chs. V-VII (``studies.courses`` with its default
  controller on the detailed model), one figure per course like Figs. 6.11 and 7.8;
* ``single_changes/``: the shipped outer-loop design on the detailed model against its own
  linear map after single drops and rises of 2, 3 and 5 cm (``studies.single_changes``);
* ``falls/``: why rw fails on the H.4 random terrain (``studies.falls``), from the 150-terrain
  study of ``studies.random_terrain --seed 9000`` stored in ``falls/study`` (resumable: a
  second run of this command walks only what is not stored there; ``--jobs`` walks in
  parallel).

``--quick`` uses 5 trade-off points, 50 disturbance runs, short walks, one course, two single
changes and 2 random terrains (for tests).
"""

from __future__ import annotations

import contextlib
import math
import sys
from pathlib import Path

from robustwalk.cli import (add_json_argument, emit_json, make_output_dir, make_parser, number,
                            output_dir, run_cli, save_figure, write_json)

#: (file stem, model, terrain, steps, quick steps)
WALKS = (
    ("design_flat", "design", "flat", 6, 3),
    ("detailed_stepdown_7_5cm", "detailed", "step:-0.075", 8, 3),
    ("detailed_stepup_7cm", "detailed", "step:0.07", 8, 3),
)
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


def _outer_loop(ol: Path, quick: bool) -> None:
    """Figs. H.5-H.7 on lmi's shipped example map: the design at nu = 5.14 deg, the trade-off
    and the saturated linear loop."""
    from lmi.record import design_record
    from lmi.synthesis import design
    from lmi.system import example_system_path, load_system_and_disturbance
    from lmi.verify import verify_design
    from studies import linear_verification, tradeoff

    path = str(example_system_path())
    sys_, lam, sigma_w = load_system_and_disturbance(path)
    rec = design_record(sys_, design(sys_, math.radians(5.14), sigma_w), lam, path)
    rec["verification"] = verify_design(rec)
    gain = ol / "design_example_nu5.14.json"
    write_json(gain, rec)
    sweep = tradeoff.sweep(sys_, lam, sigma_w, 5 if quick else 30, progress=False)
    sweep["files"] = tradeoff.write_outputs(sweep, make_output_dir(ol / "tradeoff"))
    write_json(ol / "tradeoff.json", sweep)
    res = linear_verification.run_study(linear_verification.load_gain(str(gain)),
                                        50 if quick else 500, 100, 0)
    res["files"] = linear_verification.write_figures(
        res, make_output_dir(ol / "linear_verification"))
    res.pop("_arrays")
    write_json(ol / "linear_verification.json", res)


def _walk(walks: Path, stem: str, model: str, terrain: str, steps: int) -> None:
    import matplotlib.pyplot as plt

    from robustwalk.walking import walk

    done = walk(model, "rw", terrain, steps)
    r = done.summary
    fig = done.figure(title=f"{model} model, rw, {terrain}: {r['outcome']} ({r['steps']} steps)")
    for suffix in ("png", "pdf"):
        save_figure(fig, walks / f"{stem}.{suffix}", dpi=110)
    plt.close(fig)
    write_json(walks / f"{stem}.json", r)


def _courses(course_dir: Path, quick: bool, jobs: int) -> None:
    from studies import courses

    names = courses.parse_courses(QUICK_COURSES if quick else None)
    result = courses.run_study(names, courses.DEFAULT_CONTROLLER, "detailed", "exact", None,
                               courses.STEPS_AFTER, jobs=jobs, out=course_dir, progress=False)
    courses.write_outputs(result, course_dir)
    write_json(course_dir / "courses.json", result)


def _falls(fall_dir: Path, quick: bool, jobs: int) -> None:
    from studies import falls, random_terrain

    runs, quick_runs, seed, controller = FALLS_STUDY
    study = make_output_dir(fall_dir / "study")
    done = random_terrain.run_study(quick_runs if quick else runs, seed, [controller],
                                    "detailed", study, jobs=jobs, progress=False)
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

    from robustwalk.controllers.outer import load_design
    from studies import single_changes

    design = load_design(None)
    changes = (-0.05, 0.03) if quick else single_changes.DEFAULT_CHANGES
    record, responses = single_changes.study(design, changes, steps=8 if quick else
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
                        default=1, help="parallel walks of the random-terrain study")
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
