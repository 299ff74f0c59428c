"""``python -m robustwalk.design --nu DEG``: rollouts -> regression -> Theorem H.1 -> the
outer loop's gain (App. H.2.3-H.3).

The pipeline: :func:`poincare.identify.identify` (the two-step rollouts, cached on disk, and
the least-squares map (H.12)-(H.14), fitted on the excited subspace unless
``--excited-tol 0``), the map written next to the design as ``<stem>.map.json`` (the file
``python -m lmi --system`` reads), the Theorem H.1 design on it (:func:`lmi.synthesis.design`),
its record (:func:`lmi.record.design_record`, the fields of ``python -m lmi``) and its
independent verification (:func:`lmi.verify.verify_design`). The design JSON adds ``fit`` (the
regression's held-out report, ``fit.r2_holdout`` = R^2 of eta(k+1), and the gait's
eigenvalues beside the map's), ``rollouts`` (count, seed, model, walked, fell by cause, cache
key, whether the cache was hit, wall time), ``section`` (delay, x+*), ``projection`` (for a
reduced map: z = T xi) and ``map_file``.

nu is read in degrees and converted to rad once, here (u are rad). ``--lambda`` is the W of
the design (sigma_w = lambda/sqrt(3)); the rollouts draw their d, w from the protocol's own
W (:mod:`poincare.rollouts`). Backends: :mod:`poincare.parallel`; the data, and so the design,
do not depend on the backend or ``--jobs``.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from lmi.cli import (CommandFailed, UsageError, add_json_argument, check_output_file,
                     emit_json, make_parser, number, output_dir, output_file, positive_float,
                     run_cli, write_json)

#: the largest --nu (deg), as python -m lmi: u are angles
NU_MAX_DEG = 180.0
#: the W of the design, m (App. H.2.1: steps of up to 5 cm)
DEFAULT_LAMBDA = 0.05
#: default cut of the excited subspace (poincare.regression.excited_subspace): the 15-state
#: maps are ill-conditioned for the LMIs ("numerical trouble", docs/outer_loop.md), the maps
#: reduced at 0.05 are solved
DEFAULT_EXCITED_TOL = 0.05
MAX_ROLLOUTS = 100_000
MODELS = ("detailed", "design")
BACKENDS = ("loky", "dask", "ray")
EXIT_CODES = {3: "the regression could not be fitted (too few rollouts walked), Theorem H.1 "
                 "is infeasible or in numerical trouble, or the design fails its verification "
                 "(then the JSON is written, with the failed checks)"}
GAIT_NOTE = ("gait: the design model's Poincare map at its fixed point (robustwalk.gait "
             "--check, 10 section coordinates); its state is not the regressed map's, but the "
             "dominant mode should be shared")


def _jobs(text: str) -> int:
    val = number(int, -1, 256, why="joblib workers; -1: every core")(text)
    if val == 0:
        raise argparse.ArgumentTypeError("must be -1 (every core) or 1 to 256, got 0")
    return val


def default_cache_dir() -> Path:
    """The rollouts module's default: $ROBUSTWALK_ROLLOUT_CACHE, else its DEFAULT_CACHE."""
    from poincare import rollouts

    return Path(os.environ.get(rollouts.CACHE_ENV) or rollouts.DEFAULT_CACHE).expanduser()


def build_parser():
    from poincare.identify import DEFAULT_ROLLOUTS

    ap = make_parser("python -m robustwalk.design",
                     "Rollouts -> regression -> Theorem H.1: the outer loop's saturated gain "
                     "(App. H).", exit_codes=EXIT_CODES,
                     epilog="Outputs: FILE (the design JSON: python -m lmi's fields plus fit, "
                            "rollouts, section, projection, map_file) and <stem>.map.json "
                            "beside it (the map, for python -m lmi --system).")
    ap.add_argument("--nu", required=True, metavar="DEG",
                    type=number(float, 0.0, NU_MAX_DEG, low_open=True,
                                why="u are angles: beyond half a turn the saturation never acts"),
                    help=f"saturation level of each input, in degrees, in (0, {NU_MAX_DEG:g}]")
    ap.add_argument("--model", choices=MODELS, default="detailed",
                    help="the robot model the rollouts walk")
    ap.add_argument("--rollouts", type=number(int, 1, MAX_ROLLOUTS, why="each is a simulation"),
                    default=DEFAULT_ROLLOUTS, metavar="N", help="two-step rollouts")
    ap.add_argument("--lambda", dest="lam", type=positive_float, default=DEFAULT_LAMBDA,
                    metavar="M", help="W = [-M, M] of the design (m); sigma_w = M/sqrt(3)")
    ap.add_argument("--excited-tol", type=number(float, 0.0, 1.0), default=DEFAULT_EXCITED_TOL,
                    metavar="TOL", help="fit the map on the directions whose singular value "
                                        "is >= TOL times the largest; 0: the full 15-state map")
    ap.add_argument("--jobs", type=_jobs, default=-1, metavar="J",
                    help="joblib workers (-1: every core; dask: the LocalCluster's workers)")
    ap.add_argument("--backend", choices=BACKENDS, default="loky",
                    help="joblib backend of the rollouts")
    ap.add_argument("--scheduler", default=None, metavar="ADDRESS",
                    help="dask only: the scheduler to connect to (default: a LocalCluster on "
                         "this machine)")
    ap.add_argument("--cache", default=None, metavar="DIR", type=output_dir,
                    help="rollout cache directory (default: $ROBUSTWALK_ROLLOUT_CACHE, else "
                         "~/.cache/robustwalk/rollouts)")
    ap.add_argument("--seed", type=number(int, 0, why="a numpy SeedSequence takes "
                                                     "non-negative seeds"),
                    default=0, help="seed of the rollouts' SeedSequence")
    ap.add_argument("--out", default="design.json", metavar="FILE", type=output_file,
                    help="the design JSON; the map is written beside it as <stem>.map.json")
    ap.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    add_json_argument(ap)
    return ap


def map_path_for(out: Path) -> Path:
    """``<stem>.map.json`` beside the design file."""
    return out.with_name(f"{out.stem}.map.json")


def _snapshot(directory: Path) -> dict:
    """name -> (size, mtime) of the files in ``directory`` (empty if it does not exist)."""
    try:
        return {p.name: (st.st_size, st.st_mtime_ns) for p in directory.iterdir()
                if p.is_file() and (st := p.stat())}
    except FileNotFoundError:
        return {}


def _write_map(fitted, path: Path, lam: float) -> dict:
    """poincare.regression.write_system_json through a temporary file in the target's
    directory, renamed over ``path``: never a half-written map."""
    from poincare.regression import write_system_json

    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".part")
    os.close(fd)
    try:
        obj = write_system_json(fitted, tmp, lam=lam)
        os.chmod(tmp, 0o644 & ~_umask())
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return obj


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def fit_record(report: dict) -> dict:
    """The regression's report as the design JSON's ``fit``: r2_holdout (held-out R^2 of
    eta(k+1)) first, then the rest of the report, and the gait's eigenvalues beside the map's
    (:func:`poincare.regression.compare_dominant`)."""
    from poincare.regression import compare_dominant

    fit = {"r2_holdout": report.get("r2_eta")}
    fit.update({k: v for k, v in report.items() if k not in ("rollouts", "x_star", "section")})
    try:
        from robustwalk.gait import load_gait

        gait_ev = load_gait().figures["eigenvalues"]
        fit["gait_eigenvalues"] = gait_ev
        fit["dominant_vs_gait"] = compare_dominant(report["eigenvalues"], gait_ev)
        fit["gait_note"] = GAIT_NOTE
    except Exception as exc:  # the comparison is a report, never a reason to fail the design
        fit["gait_eigenvalues"] = None
        fit["gait_note"] = f"the stored gait's eigenvalues could not be read: {exc}"
    return fit


def section_record(report: dict) -> dict:
    """{"delay": s, "x_star": [...], "names": [...]}: the report's section when it gives one,
    else the rollouts module's default delay and the report's x+*."""
    from poincare import rollouts
    from robustwalk.controllers.section import SECTION_NAMES

    section = dict(report.get("section") or {})
    section.setdefault("delay", getattr(rollouts, "DEFAULT_DELAY", None))
    section.setdefault("x_star", report.get("x_star"))
    names = list(SECTION_NAMES)
    if section["x_star"] is not None and len(section["x_star"]) == 2 * len(names):
        names += [f"d{n}" for n in SECTION_NAMES]  # the readings, then their rates
    section.setdefault("names", names)
    return section


def body(args) -> int:
    from poincare.parallel import BackendError, backend, check_backend

    try:
        check_backend(args.backend, args.scheduler)
    except BackendError as exc:
        raise UsageError(str(exc)) from None
    out = Path(args.out)
    map_path = map_path_for(out)
    check_output_file(str(map_path))
    cache_dir = Path(args.cache).expanduser() if args.cache else default_cache_dir()
    tol = args.excited_tol or None

    from poincare.identify import identify

    before = _snapshot(cache_dir)
    t0 = time.perf_counter()
    try:
        # a degenerate fit's R^2 or error is reported as null, not warned about on stderr
        with backend(args.backend, args.scheduler, args.jobs) as n_jobs, \
                np.errstate(divide="ignore", invalid="ignore"):
            ident = identify(args.rollouts, args.seed, model=args.model, n_jobs=n_jobs,
                             cache_dir=cache_dir, progress=not args.no_progress,
                             excited_tol=tol)
    except BackendError as exc:
        raise UsageError(str(exc)) from None
    except ValueError as exc:  # the fit: too few rollouts walked to split or fit
        raise CommandFailed(f"the regression failed on {args.rollouts} rollouts: {exc}") from None
    wall = time.perf_counter() - t0
    f = ident.fitted
    unknowns = f.A.shape[0] + f.B.shape[1] + f.Bw.shape[1] + 1  # per row of (H.14), with c
    if f.n_train < unknowns:
        raise CommandFailed(f"too few rollouts walked to fit the map: {f.n_train} training rows "
                            f"for {unknowns} unknowns per row ({ident.report['rollouts']['walked']}"
                            f" of {args.rollouts} walked); raise --rollouts")
    # a miss writes the dataset into the cache; a hit writes nothing
    cache_hit = _snapshot(cache_dir) == before

    from lmi.record import design_record
    from lmi.synthesis import SynthesisError, design
    from lmi.system import SystemError_, load_system_and_disturbance
    from lmi.verify import verify_design

    _write_map(ident.fitted, map_path, args.lam)
    try:
        sys_, lam, sigma_w = load_system_and_disturbance(map_path, args.lam)
    except SystemError_ as exc:  # our own file: a bug, not bad input
        raise CommandFailed(f"the written map {map_path} is not readable by lmi: {exc}") from None
    nu = math.radians(args.nu)                     # the one deg -> rad conversion
    try:
        result = design(sys_, nu, sigma_w)
    except SynthesisError as exc:
        raise CommandFailed(f"{exc} (the map is in {map_path})") from None
    rec = design_record(sys_, result, lam, str(map_path))
    report = ident.report
    rec["fit"] = fit_record(report)
    rec["rollouts"] = {**report["rollouts"], "cache_hit": cache_hit, "cache_dir": cache_dir,
                       "wall_s": wall, "backend": args.backend, "jobs": args.jobs,
                       "scheduler": args.scheduler}
    rec["section"] = section_record(report)
    if ident.fitted.projection is not None:
        from poincare.regression import STATE_LABELS

        rec["projection"] = {"T": ident.fitted.projection, "excited_tol": tol,
                             "states": int(ident.fitted.projection.shape[0]),
                             "of": list(STATE_LABELS),
                             "note": "z = T xi, xi = (x+ - x+*, v, d) (H.11); K acts on z"}
    else:
        rec["projection"] = None
    rec["map_file"] = str(map_path)
    rec["verification"] = verify_design(rec)
    write_json(out, rec)
    emit_json(rec, args.json)
    v = rec["verification"]
    if args.json != "-":
        ro = rec["rollouts"]
        fell = ", ".join(f"{c} {k}" for c, k in ro["fell_by_cause"].items() if k) or "none"
        r2 = rec["fit"]["r2_holdout"]
        print(f"nu = {args.nu:g} deg: gamma_min = {rec['gamma_min']:.6g}, N = "
              f"{[round(x, 6) for x in rec['qlc']['N']]}, K {len(rec['K'])}x{len(rec['K'][0])}"
              f" ({sys_.n} states{', reduced' if rec['projection'] else ''})\n"
              f"fit: R^2 eta (held out) = {'n/a' if r2 is None else f'{r2:.3f}'}, "
              f"spectral radius of A {rec['fit']['spectral_radius']:.3g}\n"
              f"rollouts ({ro['model']}): {ro['walked']} of {ro['count']} walked, fell: {fell}; "
              f"{'cached' if cache_hit else 'simulated'}, {wall:.1f} s\n"
              f"verification {'passed' if v['passed'] else 'FAILED'}; wrote {out} and {map_path}")
    if not v["passed"]:
        failed = [c for c in v["checks"] if not v[c]]
        raise CommandFailed(f"design at nu = {args.nu:g} deg failed verification: "
                            f"{', '.join(failed)}")
    return 0


def main(argv: list[str] | None = None) -> int:
    return run_cli(build_parser(), body, argv)


if __name__ == "__main__":
    sys.exit(main())
