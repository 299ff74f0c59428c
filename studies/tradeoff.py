"""Fig. H.5: the trade-off gamma_min(nu) of Theorem H.1 over nu in [0.114, 11.43] deg.

``python -m studies.tradeoff [--system FILE] [--points 30] [--lambda M] [--jobs J]
[--json [FILE]] [--out DIR]``. nu is log-spaced (the thesis's range spans a factor
100). One pilot design at the geometric middle of the range gives the LMI basis
(scaling) used by every point, so each point's answer depends on nothing but its nu:
the sweep is the same serial or in parallel (joblib). Each point is one structured-IPM
solve (Clarabel only as its fallback). Every point is verified independently (lmi.verify).
Default system: the robot's map, ``robustwalk/data/outer_design.map.json`` (written by
``python -m robustwalk.design --nu 5.14 --out robustwalk/data/outer_design.json``); until it
exists, the shipped example map of ``lmi``, with a one-line notice.
"""
from __future__ import annotations

import csv
import io
import math
import sys
import time
from pathlib import Path

import numpy as np
from joblib import Parallel, delayed
from tqdm import tqdm

from robustwalk.cli import (CommandFailed, UsageError, add_json_argument, add_solver_arguments,
                            emit_json, make_output_dir, make_parser, number, output_dir,
                            positive_float, positive_int, run_cli, save_paper_figure,
                            write_text)
from lmi.record import design_record
from lmi.synthesis import Basis, SynthesisError, design
from lmi.system import LinearMap, MapFileError, example_system_path, load_system_and_disturbance
from lmi.verify import verify_design
from robustwalk.controllers.outer import MAKE_DESIGN, shipped_map
from robustwalk.figure_style import BLUE, VERMILLION, in_paper_style, paper_figure

NU_RANGE_DEG = (0.114, 11.43)
#: the most points a sweep takes: each is one Theorem H.1 solve and its verification
MAX_POINTS = 1000


def nu_grid(points: int, lo: float = NU_RANGE_DEG[0], hi: float = NU_RANGE_DEG[1]) -> np.ndarray:
    return np.geomspace(lo, hi, points) if points > 1 else np.array([lo])


def _point(sys_: LinearMap, lam: float, sigma_w: float, nu_deg: float, T, r,
           solver: str = "ipm", allow_scs: bool = True) -> dict:
    try:
        res = design(sys_, math.radians(nu_deg), sigma_w, basis=Basis(np.asarray(T), r),
                     solver=solver, allow_scs=allow_scs)
    except SynthesisError as exc:
        return {"nu_deg": nu_deg, "gamma_min": None, "status": exc.status.value, "error": str(exc)}
    rec = design_record(sys_, res, lam)
    ver = verify_design(rec)
    return {"nu_deg": nu_deg, "gamma_min": res.gamma_min, "N": res.N.tolist(),
            "status": res.status.value, "solver": res.solver,
            "solve_time_s": res.solve_time_s, "iterations": res.iterations,
            "hinf": ver["hinf_sweep"], "verified": ver["passed"]}


def sweep(sys_: LinearMap, lam: float, sigma_w: float, points: int = 30, jobs: int = 1,
          progress: bool = True, solver: str = "ipm", allow_scs: bool = True) -> dict:
    """gamma_min at ``points`` log-spaced nu; returns the study's JSON object."""
    grid = nu_grid(points)
    t0 = time.perf_counter()
    pilot_nu = math.sqrt(NU_RANGE_DEG[0] * NU_RANGE_DEG[1])
    pilot = design(sys_, math.radians(pilot_nu), sigma_w, solver=solver, allow_scs=allow_scs)
    T, r = pilot.basis.T, pilot.basis.r
    tasks = (delayed(_point)(sys_, lam, sigma_w, float(nu), T, r, solver, allow_scs)
             for nu in grid)
    par = Parallel(n_jobs=jobs, return_as="generator")
    out = list(tqdm(par(tasks), total=len(grid), desc="gamma_min(nu)", file=sys.stderr,
                    disable=not progress))
    elapsed = time.perf_counter() - t0
    gam = [p["gamma_min"] for p in out]
    ok = all(g is not None for g in gam)
    # Non-increasing up to the solver's accuracy (relative 1e-6 of gamma).
    non_increasing = ok and all(b <= a * (1 + 1e-6) for a, b in zip(gam, gam[1:]))
    return {"points": out, "lambda": lam, "sigma_w": sigma_w, "pilot_nu_deg": pilot_nu,
            "pilot_time_s": pilot.solve_time_s, "sweep_time_s": elapsed, "jobs": jobs,
            "all_optimal": ok and all(p["status"] == "optimal" for p in out),
            "all_verified": ok and all(p["verified"] for p in out),
            "non_increasing": non_increasing,
            "solve_time_median_s": float(np.median([p["solve_time_s"] for p in out
                                                    if "solve_time_s" in p]))
            if ok else None}


@in_paper_style
def draw_fig_h5(result: dict, gamma_unit: str | None = None, design_point=None):
    """Fig. H.5, one column wide: gamma_min against the saturation level nu (log axis, in
    degrees), the design point ``(nu_deg, gamma)`` (the shipped design's) marked."""
    from matplotlib.ticker import ScalarFormatter

    pts = [p for p in result["points"] if p["gamma_min"] is not None]
    nu = np.array([p["nu_deg"] for p in pts], float)
    g = np.array([p["gamma_min"] for p in pts], float)
    fig = paper_figure("one", 2.6)
    ax = fig.subplots()
    ax.plot(nu, g, "o-", ms=3, color=BLUE, label=r"$\gamma_{\min}$ at each $\nu$ (LMI)")
    ax.set_xscale("log")  # the points are log-spaced over a factor of 100
    ax.set_xticks([0.1, 0.2, 0.5, 1, 2, 5, 10])
    ax.xaxis.set_major_formatter(ScalarFormatter())  # degrees as numbers, not powers of ten
    if design_point is not None:
        d_nu, d_gamma = design_point
        ax.plot([d_nu], [d_gamma], "*", ms=8, color=VERMILLION, zorder=3,
                label=fr"the design: $\nu$ = {d_nu:.3g} deg, $\gamma$ = {d_gamma:.3g}")
    ax.set_xlabel(r"saturation level $\nu$ (deg)")
    ax.set_ylabel(r"$\gamma_{\min}$" + f" ({gamma_unit or 'units of y per unit of w'})")
    ax.grid(True, alpha=0.3, lw=0.5)
    fig.legend(loc="outside lower center", ncol=1)
    fig.suptitle(r"Fig. H.5: the trade-off of $\nu$ and $\gamma_{\min}$ (Theorem H.1)")
    return fig


def write_outputs(result: dict, out: Path, gamma_unit: str | None = None,
                  stem: str = "tradeoff", design_point=None) -> list[str]:
    """Fig. H.5 (``stem``.png/.pdf, :func:`draw_fig_h5`) and the points' CSV; ``gamma_unit``
    labels gamma_min's axis (None: a map of unstated units, "units of y per unit of w");
    ``design_point``: (nu in deg, gamma) marked on the curve."""
    make_output_dir(out)
    files = save_paper_figure(draw_fig_h5(result, gamma_unit, design_point), out / stem)
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(["nu_deg", "gamma_min", "status", "verified", "solve_time_s"])
    for p in result["points"]:
        w.writerow([p["nu_deg"], p["gamma_min"], p["status"], p.get("verified"),
                    p.get("solve_time_s")])
    write_text(out / "tradeoff.csv", buf.getvalue())
    files.append(str(out / "tradeoff.csv"))
    return files


def gamma_unit_of(path) -> str | None:
    """gamma's unit for a map or design file: a robot map's (``robustwalk.design`` writes a
    ``variant`` into both; ``poincare.regression.GAMMA_UNIT``), None for a map of unstated
    units (lmi's example)."""
    import json

    from poincare.regression import GAMMA_UNIT

    try:
        record = json.loads(Path(path).read_text())
    except (OSError, ValueError):
        return None
    return GAMMA_UNIT if isinstance(record, dict) and "variant" in record else None


def default_system() -> tuple[str, str | None]:
    """(path, notice): the robot's shipped map, else lmi's example and a one-line notice."""
    robot = shipped_map()
    if robot is not None:
        return str(robot), None
    return (str(example_system_path()),
            f"no robot map yet ({MAKE_DESIGN} writes it): the sweep is of lmi's example map")


def build_parser():
    ap = make_parser("python -m studies.tradeoff", __doc__.split("\n\n")[0],
                     exit_codes={3: "the pilot design or a point of the sweep failed (infeasible "
                                    "or numerical trouble)"})
    ap.add_argument("--system", default=None, metavar="FILE",
                    help="linear-map JSON (default: the robot's map "
                         "robustwalk/data/outer_design.map.json, else lmi's example)")
    ap.add_argument("--points", type=number(int, 1, MAX_POINTS,
                                            why="each point is one Theorem H.1 solve"),
                    default=30, help=f"log-spaced values of nu, 1 to {MAX_POINTS} (each is one "
                                     "Theorem H.1 solve, about 0.1-1 s)")
    ap.add_argument("--lambda", dest="lam", type=positive_float, default=None, metavar="M",
                    help="w uniform in [-M, M] (default: the map file's lambda or sigma_w)")
    ap.add_argument("--jobs", type=positive_int, default=1, help="joblib workers")
    add_solver_arguments(ap)
    ap.add_argument("--out", default="results/tradeoff", metavar="DIR", type=output_dir,
                    help="directory for tradeoff.png/.pdf/.csv, created if missing")
    add_json_argument(ap)
    return ap


def body(args) -> int:
    path, notice = (args.system, None) if args.system else default_system()
    try:
        sys_, lam, sigma_w = load_system_and_disturbance(path, args.lam)
    except MapFileError as exc:
        raise UsageError(str(exc)) from None
    try:
        result = sweep(sys_, lam, sigma_w, args.points, args.jobs, solver=args.solver,
                       allow_scs=not args.no_scs)
    except SynthesisError as exc:
        raise CommandFailed(f"pilot design failed: {exc}") from None
    result["system_file"] = path
    result["system_notice"] = notice
    result["files"] = write_outputs(result, Path(args.out), gamma_unit_of(path))
    emit_json(result, args.json)
    if args.json != "-":
        for p in result["points"]:
            print(f"nu = {p['nu_deg']:8.4f} deg  gamma_min = "
                  + (f"{p['gamma_min']:.5f}" if p["gamma_min"] is not None else p["status"]))
        print(f"sweep {result['sweep_time_s']:.1f} s; non-increasing: {result['non_increasing']}; "
              f"all verified: {result['all_verified']}")
        if notice:
            print(f"note: {notice}")
    if not result["all_optimal"]:
        bad = [p for p in result["points"] if p["gamma_min"] is None]
        raise CommandFailed(f"{len(bad)} point(s) failed, first: {bad[0]['error']}")
    return 0


def main(argv: list[str] | None = None) -> int:
    return run_cli(build_parser(), body, argv)


if __name__ == "__main__":
    sys.exit(main())
