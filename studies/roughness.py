"""``python -m studies.roughness``: failure rate against roughness, per controller, on the same
terrain seeds at several riser-height ranges of the App. H.4 generator.

Each level is a range HMIN:HMAX (m) of the risers' heights: the terrains
``random:SEED:HMIN:HMAX`` keep each seed's treads and signs and scale its heights into the
range (``robustwalk.terrain.random_terrain``), so the levels differ in roughness alone. Every
level is a random-terrain study of its own (``studies.random_terrain.run_study``, stored in
``OUT/level_HMIN_HMAX``, resumable): per controller the failure rate with its Wilson 95 %
interval and the causes, and per pair of controllers the exact McNemar test on the same
terrains. The figure draws the failure rate against the level's largest riser, one line per
controller, with the intervals.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from robustwalk.cli import (UsageError, add_json_argument, emit_report, make_output_dir,
                            make_parser, number, output_dir, run_cli, write_json)
from robustwalk.models import MODELS
from robustwalk.terrain import parse_height_range

#: the default levels: H.4's 1.5-5 cm and the same range scaled by 1.3, 1.6 and 1.9
DEFAULT_LEVELS = ((0.015, 0.05), (0.0195, 0.065), (0.024, 0.08), (0.0285, 0.095))
DEFAULT_RUNS, DEFAULT_SEED = 150, 9000


@dataclass(frozen=True)
class RoughnessStudy:
    """The levels (HMIN, HMAX in m) and, per level, its random-terrain study."""
    levels: list
    studies: list

    def curve(self, controller: str) -> list[dict]:
        """Per level: HMIN, HMAX, failure rate, its interval and the failures by cause."""
        return [{"heights_m": list(level), "failure_rate": s.failure_rate(controller),
                 "ci95": s.interval(controller), "counts": s.counts(controller)}
                for level, s in zip(self.levels, self.studies)]

    def record(self) -> dict:
        controllers = self.studies[0].controllers if self.studies else []
        return {"levels_m": [list(level) for level in self.levels],
                "curves": {c: self.curve(c) for c in controllers},
                "paired": [{"heights_m": list(level), "pairs": s.paired}
                           for level, s in zip(self.levels, self.studies)],
                "terrains": [s.summary["terrains"][0] + " .. " + s.summary["terrains"][-1]
                             for s in self.studies],
                "model": self.studies[0].summary["model"] if self.studies else None}


def level_dir(out: Path, level) -> Path:
    """Where a level's study is stored."""
    return Path(out) / f"level_{level[0]:g}_{level[1]:g}"


def study(levels, *, runs: int = DEFAULT_RUNS, seed: int = DEFAULT_SEED,
          controllers=("rw", "rw+outer"), model: str = "detailed",
          out: Path = Path("results/roughness"), jobs: int = 1,
          progress: bool = True) -> RoughnessStudy:
    """Every level's random-terrain study (module docstring).

    Parameters
    ----------
    levels : sequence of (float, float)
        Riser-height ranges (m).
    runs, seed : int
        Terrains ``random:SEED:..`` .. ``random:SEED+RUNS-1:..`` at every level.
    controllers : sequence of str
        Controller names, each walked on every terrain of every level.
    model : {"detailed", "design"}
    out : Path
        One directory per level below it (:func:`level_dir`).
    jobs : int
        joblib workers.

    Returns
    -------
    RoughnessStudy
    """
    from studies.random_terrain import run_study

    levels = [tuple(float(h) for h in level) for level in levels]
    done = [run_study(runs, seed=seed, controllers=list(controllers), model=model,
                      out=level_dir(out, level), jobs=jobs, progress=progress, heights=level)
            for level in levels]
    return RoughnessStudy(levels, done)


def draw_figure(result: RoughnessStudy, title: str | None = None):
    """The roughness figure, one column wide (a matplotlib Figure; the caller saves it): the
    failure rate (%) at each level, named by its riser range (cm), one colour and marker per
    controller with its Wilson 95 % interval. At a level the controllers stand side by side
    (an offset of the drawing only, the legend's title says so) so no marker or whisker hides
    another; the legend sits under the axes, clear of every point."""
    import numpy as np

    from robustwalk import figure_style as S

    rec = result.record()
    with S.paper_style():
        fig = S.paper_figure("one", 3.1)
        ax = fig.subplots()
        n = len(rec["curves"])
        levels = rec["levels_m"]
        tops = [0.0]
        for k, (controller, curve) in enumerate(rec["curves"].items()):
            x = np.arange(len(curve)) + 0.12 * (k - (n - 1) / 2)
            y = np.array([100 * p["failure_rate"] for p in curve])
            lo = np.array([100 * p["ci95"][0] for p in curve])
            hi = np.array([100 * p["ci95"][1] for p in curve])
            tops.append(float(hi.max()))
            ax.errorbar(x, y, yerr=[np.clip(y - lo, 0, None), np.clip(hi - y, 0, None)],
                        color=S.controller_colour(controller),
                        marker=S.controller_marker(controller), ms=3.5, lw=0.9, capsize=1.8,
                        clip_on=False, label=controller)
        ax.set_xticks(range(len(levels)), [f"{100 * lo:g}-{100 * hi:g}" for lo, hi in levels])
        ax.set_xlim(-0.5, len(levels) - 0.5)
        S.percent_axis(ax, max(tops), headroom=1.0)
        ax.set_xlabel("riser heights of the level (cm)")
        ax.set_ylabel("failure rate (%)")
        ax.grid(axis="y", alpha=0.3, lw=0.5)
        fig.legend(loc="outside lower center", ncol=min(3, max(n, 1)),
                   title="at each level side by side, left to right:")
        runs = sorted({len(s.summary["terrains"]) for s in result.studies})
        many = S.plural(runs[0], "terrain") if len(runs) == 1 else "terrains"
        fig.suptitle(title or f"Failure rate against roughness ({rec['model']} model, {many} "
                     f"per level, the same seeds at every level)", wrap=True)
    return fig


def figure(result: RoughnessStudy, path_stem: Path) -> list[str]:
    """:func:`draw_figure` as PNG and PDF."""
    from robustwalk.cli import save_paper_figure

    return save_paper_figure(draw_figure(result), path_stem)


def format_table(record: dict) -> str:
    from studies.statistics import paired_sentence

    lines = [f"{'level (m)':16s}" + "".join(f"{c:>26s}" for c in record["curves"])]
    for i, level in enumerate(record["levels_m"]):
        cells = []
        for curve in record["curves"].values():
            p = curve[i]
            lo, hi = p["ci95"]
            cells.append(f"{100 * p['failure_rate']:7.1f} % ({100 * lo:4.1f}-{100 * hi:4.1f})")
        lines.append(f"{level[0]:g}:{level[1]:g}".ljust(16) + "".join(f"{c:>26s}" for c in cells))
        lines += [f"{'':16s}{paired_sentence(pair)}" for pair in record["paired"][i]["pairs"]]
    return "\n".join(lines)


def _levels(text: str) -> list[tuple[float, float]]:
    try:
        levels = [parse_height_range(part) for part in text.split(",") if part.strip()]
    except ValueError as exc:
        raise UsageError(f"argument --levels: {exc}") from None
    if not levels:
        raise UsageError("argument --levels: give at least one HMIN:HMAX")
    return levels


def main(argv: list[str] | None = None) -> int:
    from robustwalk.controllers.registry import ALL_CONTROLLERS

    parser = make_parser("python -m studies.roughness",
                         "Failure rate against roughness: the same H.4 seeds at several "
                         "riser-height ranges.")
    parser.add_argument("--levels", metavar="HMIN:HMAX,...",
                        default=",".join(f"{a:g}:{b:g}" for a, b in DEFAULT_LEVELS),
                        help="riser-height ranges (m)")
    parser.add_argument("--runs", type=number(int, 1, 10_000), default=DEFAULT_RUNS,
                        help="terrains per level")
    parser.add_argument("--seed", type=number(int, 0, 2**32 - 1 - 10_000),
                        default=DEFAULT_SEED, help="the first terrain's seed")
    parser.add_argument("--controllers", default="rw,rw+outer",
                        help=f"comma-separated, each one of {', '.join(ALL_CONTROLLERS)}")
    parser.add_argument("--model", choices=MODELS, default="detailed", help="the robot model")
    parser.add_argument("--jobs", type=number(int, 1, 256), default=1, help="joblib workers")
    parser.add_argument("--out", default="results/roughness", metavar="DIR", type=output_dir,
                        help="one study per level below it, and the figure")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    add_json_argument(parser)

    def body(args) -> int:
        from robustwalk.jitcache import announce_compilation
        from studies.options import parse_controllers

        levels = _levels(args.levels)
        controllers = parse_controllers(args.controllers)
        announce_compilation()
        out = make_output_dir(args.out)
        result = study(levels, runs=args.runs, seed=args.seed, controllers=controllers,
                       model=args.model, out=out, jobs=args.jobs, progress=not args.no_progress)
        record = result.record()
        record["files"] = figure(result, out / "roughness")
        write_json(out / "roughness.json", record)
        emit_report(record, args.json, format_table)
        return 0

    return run_cli(parser, body, argv)


if __name__ == "__main__":
    raise SystemExit(main())
