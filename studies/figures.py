"""``python -m studies.figures --out DIR [--quick] [--json [FILE]]``: regenerate every figure.

Figures are never committed; this command makes them all, as PNG and PDF, from the package's
own commands (so each figure is exactly what its command produces):

* ``outer_loop/``: Fig. H.5 (gamma_min over nu, ``studies.tradeoff``) and Figs. H.6-H.7 (the
  saturated linear loop under 500 random disturbance sequences, ``studies.linear_verification``)
  on the design of ``python -m lmi --nu 5.14`` for the shipped example map;
* ``walks/``: the stored gait walked on the design model on flat ground, and on the detailed
  model over a blind 7.5 cm step-down and a 7 cm step-up (the panels of Figs. 5.8-5.9);
* ``courses/``: the blind courses of Chs. V-VII (``studies.courses`` with its default
  controller on the detailed model), one figure per course like Figs. 6.11 and 7.8;
* ``falls/``: why rw fails on the H.4 random terrain (``studies.falls``), from the 150-terrain
  study of ``studies.random_terrain --seed 9000`` stored in ``falls/study`` (resumable: a
  second run of this command walks only what is not stored there; ``--jobs`` walks in
  parallel).

``--quick`` uses 5 trade-off points, 50 disturbance runs, short walks, one course and 2
random terrains (for tests).
"""

from __future__ import annotations

import contextlib
import sys
from pathlib import Path

from lmi.cli import (add_json_argument, emit_json, make_output_dir, make_parser, number,
                     output_dir, run_cli)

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


def _run(label: str, main, argv: list[str]) -> dict:
    """Run one command's main in-process (Ctrl-C propagates out of it); a nonzero exit
    becomes part of the report. What the command prints for a reader goes to stderr, so that
    stdout carries only this command's JSON."""
    sys.stderr.write(f"[figures] {label}: {' '.join(argv)}\n")
    with contextlib.redirect_stdout(sys.stderr):
        code = main(argv)
    return {"figure": label, "exit_code": code, "argv": argv}


def make_figures(out: Path, quick: bool = False, jobs: int = 1) -> list[dict]:
    import lmi.__main__ as lmi_cli
    from robustwalk import walk
    from studies import courses, falls, linear_verification, random_terrain, tradeoff

    out = Path(out)
    ol = make_output_dir(out / "outer_loop")
    gain = ol / "design_example_nu5.14.json"
    done = [_run("design", lmi_cli.main, ["--nu", "5.14", "--json", str(gain)])]
    done.append(_run("fig_h5", tradeoff.main,
                     ["--points", "5" if quick else "30", "--out", str(ol / "tradeoff"),
                      "--json", str(ol / "tradeoff.json")]))
    if done[0]["exit_code"] == 0:
        done.append(_run("fig_h6_h7", linear_verification.main,
                         ["--gain", str(gain), "--runs", "50" if quick else "500",
                          "--out", str(ol / "linear_verification"),
                          "--json", str(ol / "linear_verification.json")]))
    walks = make_output_dir(out / "walks")
    for stem, model, terrain, steps, quick_steps in WALKS:
        done.append(_run(stem, walk.main,
                         ["--model", model, "--controller", "rw", "--terrain", terrain,
                          "--steps", str(quick_steps if quick else steps), "--no-progress",
                          "--plot", str(walks / f"{stem}.png"),
                          "--plot", str(walks / f"{stem}.pdf"),
                          "--json", str(walks / f"{stem}.json")]))
    course_dir = make_output_dir(out / "courses")
    done.append(_run("courses", courses.main,
                     (["--courses", QUICK_COURSES] if quick else [])
                     + ["--jobs", str(jobs), "--no-progress", "--out", str(course_dir),
                        "--json", str(course_dir / "courses.json")]))
    fall_dir = make_output_dir(out / "falls")
    runs, quick_runs, seed, controller = FALLS_STUDY
    done.append(_run("random_terrain", random_terrain.main,
                     ["--runs", str(quick_runs if quick else runs), "--seed", str(seed),
                      "--controllers", controller, "--jobs", str(jobs), "--no-progress",
                      "--out", str(fall_dir / "study"), "--json", str(fall_dir / "study.json")]))
    if done[-1]["exit_code"] == 0:
        done.append(_run("falls", falls.main,
                         [str(fall_dir / "study"), "--controller", controller, "--out",
                          str(fall_dir), "--json", str(fall_dir / "falls.json")]))
    return done


def main(argv: list[str] | None = None) -> int:
    parser = make_parser("python -m studies.figures", "Regenerate every figure (PNG and PDF).",
                         exit_codes={3: "a figure's command failed (the report lists it)"})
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
        failed = [d for d in done if d["exit_code"] != 0]
        if args.json is not None:
            emit_json({"out": args.out, "figures": files, "commands": done,
                       "failed": [d["figure"] for d in failed]}, args.json)
        else:
            print("\n".join(files))
        return 3 if failed else 0

    return run_cli(parser, body, argv)


if __name__ == "__main__":
    raise SystemExit(main())
