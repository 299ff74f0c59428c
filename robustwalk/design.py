"""``python -m robustwalk.design --nu DEG``: rollouts -> regression -> Theorem H.1 -> the
outer loop's gain (App. H.2.3-H.3), a shell over :func:`poincare.pipeline.fit_robot_map` and
:func:`poincare.pipeline.design_on_map` (the two halves of ``design_outer_loop``; what they do,
and the fields of the design JSON, are documented there).

Outputs: the design JSON (``--out``) and the map beside it as ``<stem>.map.json`` (the file
``python -m lmi --system`` reads), both written atomically. nu is read in degrees (u are rad).
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path


from robustwalk.cli import (emit_report, CommandFailed, UsageError, add_json_argument,
                            add_solver_arguments, as_type, cache_directory, check_output_file,
                            make_parser, number, output_file, positive_float, run_cli,
                            write_json)
from robustwalk.models import MODELS

#: the largest --nu (deg), as python -m lmi: u are angles
NU_MAX_DEG = 180.0
MAX_ROLLOUTS = 100_000
EXIT_CODES = {3: "the regression could not be fitted (too few rollouts walked), Theorem H.1 "
                 "is infeasible or in numerical trouble, or the design fails its verification "
                 "(then the JSON is written, with the failed checks)"}


def _jobs(text: str) -> int:
    val = number(int, -1, 256, why="joblib workers; -1: every core")(text)
    if val == 0:
        raise argparse.ArgumentTypeError("must be -1 (every core) or 1 to 256, got 0")
    return val


INPUT_NAMES = ("alpha1", "alpha2")


def _check_outputs(text: str) -> None:
    from poincare.variants import parse_outputs

    parse_outputs(text)


def _check_input_names(text: str) -> None:
    names = [n.strip() for n in text.split(",")]
    if not names or any(n not in INPUT_NAMES for n in names) or len(set(names)) != len(names):
        raise ValueError(f"give alpha1, alpha2 or both, comma-separated, not {text!r}")


_outputs = as_type(_check_outputs, ValueError)
_input_names = as_type(_check_input_names, ValueError)


def variant_of(args):
    """The ``poincare.variants.Variant`` the options ask for (UsageError if inconsistent)."""
    from poincare.variants import Variant, parse_outputs

    outputs, weights = parse_outputs(args.outputs, args.speed_weight)
    from poincare.variants import DEFAULT_VARIANT

    inputs = tuple(sorted(INPUT_NAMES.index(n.strip()) for n in args.inputs.split(",")))
    landing = args.landing
    if landing is None:  # at delay 0 the landing is already in the state, as d(k)
        landing = DEFAULT_VARIANT.landing and args.delay > 0.0
    try:
        return Variant(delay=args.delay, outputs=outputs, weights=weights, inputs=inputs,
                       landing=landing, rollout_lambda=args.rollout_lambda,
                       u_box=args.u_box)
    except ValueError as exc:
        raise UsageError(f"argument --landing/--delay: {exc}") from None


def build_parser():
    from poincare.identify import DEFAULT_ROLLOUTS, DESIGN_EXCITED_TOL, MIN_ROLLOUTS
    from poincare.parallel import add_backend_arguments
    from poincare.rollouts import DESIGN_LAMBDA
    from poincare.variants import DEFAULT_VARIANT, SPEED_WEIGHT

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
    ap.add_argument("--rollouts", type=number(int, MIN_ROLLOUTS, MAX_ROLLOUTS,
                                              why="the fewest whose training rows can fit the "
                                                  "map; each is a simulation"),
                    default=DEFAULT_ROLLOUTS, metavar="N", help="two-step rollouts")
    ap.add_argument("--lambda", dest="lam", type=positive_float, default=DESIGN_LAMBDA,
                    metavar="M", help="W = [-M, M] of the design (m); sigma_w = M/sqrt(3)")
    ap.add_argument("--excited-tol", type=number(float, 0.0, 1.0), default=DESIGN_EXCITED_TOL,
                    metavar="TOL", help="fit the map on the directions whose singular value "
                                        "is >= TOL times the largest; 0: the full 15-state map")
    ap.add_argument("--jobs", type=_jobs, default=-1, metavar="J",
                    help="joblib workers (-1: every core; dask: the LocalCluster's workers)")
    add_backend_arguments(ap, "the rollouts")
    ap.add_argument("--cache", default=None, metavar="DIR", type=cache_directory,
                    help="rollout cache directory (default: $ROBUSTWALK_ROLLOUT_CACHE, else "
                         "~/.cache/robustwalk/rollouts)")
    ap.add_argument("--seed", type=number(int, 0, why="a numpy SeedSequence takes "
                                                     "non-negative seeds"),
                    default=0, help="seed of the rollouts' SeedSequence")
    ap.add_argument("--delay", type=number(float, 0.0, 0.3), default=DEFAULT_VARIANT.delay,
                    metavar="S", help="the section, s into the step (0: the relabelling, u(k) "
                                      "acting in step k)")
    ap.add_argument("--outputs", type=_outputs, default="+".join(DEFAULT_VARIANT.outputs),
                    metavar="Y", help="regulated outputs: eta, speed (of the step u(k) acts "
                                      "in) or eta+speed")
    ap.add_argument("--speed-weight", type=positive_float, default=SPEED_WEIGHT, metavar="W",
                    help="rad/s of y per m/s of step speed")
    ap.add_argument("--inputs", type=_input_names, default=",".join(
                        INPUT_NAMES[i] for i in DEFAULT_VARIANT.inputs), metavar="NAMES",
                    help="inputs the loop moves: alpha1,alpha2, alpha1 or alpha2")
    ap.add_argument("--landing", action=argparse.BooleanOptionalAction, default=None,
                    help="full information: the gain also reads the estimate of the landing "
                         "that begins the step u(k) acts in (a delayed section only; default: "
                         f"{'on' if DEFAULT_VARIANT.landing else 'off'} with a delay, off at "
                         "--delay 0)")
    ap.add_argument("--rollout-lambda", type=number(float, 0.0, 0.1, low_open=True),
                    default=DEFAULT_VARIANT.rollout_lambda, metavar="M",
                    help="the rollouts' d, w uniform in [-M, M] (m): where the map is fitted")
    ap.add_argument("--u-box", type=number(float, 0.0, 0.3, low_open=True),
                    default=DEFAULT_VARIANT.u_box, metavar="RAD",
                    help="the rollouts' u, v uniform in [-RAD, RAD]")
    ap.add_argument("--gamma-factor", type=number(float, 1.0, 100.0), default=1.0,
                    metavar="F", help="1: the gain of gamma_min; above 1, the least-effort gain "
                                      "that still guarantees F x gamma_min")
    add_solver_arguments(ap)
    ap.add_argument("--out", default="design.json", metavar="FILE", type=output_file,
                    help="the design JSON; the map is written beside it as <stem>.map.json")
    ap.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    add_json_argument(ap)
    return ap


def map_path_for(out: Path) -> Path:
    """``<stem>.map.json`` beside the design file."""
    return out.with_name(f"{out.stem}.map.json")


def body(args) -> int:
    from lmi.record import VerificationFailed, require_verified
    from lmi.synthesis import SynthesisError
    from poincare.parallel import BackendError, check_backend
    from poincare.pipeline import FitFailed, design_on_map, fit_robot_map
    from robustwalk.jitcache import announce_compilation

    try:
        check_backend(args.backend, args.scheduler)
    except BackendError as exc:
        raise UsageError(str(exc)) from None
    variant = variant_of(args)
    out = Path(args.out)
    map_path = map_path_for(out)
    check_output_file(str(map_path))
    if not args.no_progress:
        announce_compilation()  # the kernels compile here, once, before the workers start
    try:
        robot_map = fit_robot_map(
            model=args.model, rollouts=args.rollouts, design_lambda=args.lam,
            excited_tol=args.excited_tol, seed=args.seed, jobs=args.jobs,
            backend_name=args.backend, scheduler=args.scheduler, cache=args.cache,
            progress=not args.no_progress, variant=variant)
    except BackendError as exc:
        raise UsageError(str(exc)) from None
    except FitFailed as exc:
        raise CommandFailed(str(exc)) from None
    write_json(map_path, robot_map.record)
    try:
        result = design_on_map(robot_map, args.nu, solver=args.solver,
                               allow_scs=not args.no_scs, map_file=str(map_path),
                               gamma_factor=args.gamma_factor)
    except SynthesisError as exc:
        raise CommandFailed(f"{exc} (the map is in {map_path})") from None
    rec = result.record
    write_json(out, rec)
    emit_report(rec, args.json, lambda _: design_summary(rec, out, map_path))
    try:
        require_verified(rec, args.nu)
    except VerificationFailed as exc:
        raise CommandFailed(str(exc)) from None
    return 0


def _finite(x) -> bool:
    return isinstance(x, (int, float)) and math.isfinite(x)


#: what each of the verification's checks (``lmi.verify``) establishes, in words
CHECK_WORDS = {
    "schur_stable": "A + B N K Schur stable (spectral radius {spectral_radius:.3g})",
    "N_in_0_1": "every N_i in (0, 1]",
    "qlc_fixed_point": "N the quasilinear fixed point (H.20)",
    "hinf_le_gamma": "||T_wy||_inf = {hinf_sweep:.4g} <= gamma by a frequency sweep",
    "hinf_python_control_le_gamma": "the same by python-control ({hinf_python_control_method})",
    "lmi_positive": "the LMIs (H.24)-(H.25) positive definite at the solution",
    "gain_consistent": "K recovered from the LMI variables",
}


def design_summary(rec: dict, out: Path, map_path: Path) -> str:
    """The lines the command prints: gamma_min with its unit, N and K in words and numbers, the
    fit, the rollouts (counts and wall time, cached or simulated now), what the verification
    checked, and where the files went (pure; ``rec`` is the design JSON)."""
    from poincare.regression import GAMMA_UNIT

    ro, fit, v = rec["rollouts"], rec["fit"], rec["verification"]
    unit = GAMMA_UNIT if "variant" in rec else "units of y per unit of w"
    K = [[float(x) for x in row] for row in rec["K"]]
    n_in, n_z = len(K), len(K[0]) if K else 0
    labels = rec.get("state_labels") or []
    landing = bool(labels) and labels[-1].startswith("w")
    reduced = rec.get("projection") is not None
    states = (f"{n_z - landing} {'reduced directions z = T xi' if reduced else 'states xi'} "
              f"(H.11){' and the landing estimate w' if landing else ''}")
    fell = ", ".join(f"{c} {k}" for c, k in ro["fell_by_cause"].items() if k) or "none"
    r2 = fit["r2_holdout"]
    checks = "; ".join(words.format(**v) for c, words in CHECK_WORDS.items()
                       if c in v.get("checks", ()) and v.get(c, True))
    y = " + ".join(rec.get("variant", {}).get("outputs", ["y"]))
    failed = [c for c in v.get("checks", ()) if not v.get(c, True)]
    kmax = max((abs(x) for row in K for x in row), default=0.0)
    return "\n".join([
        f"outer-loop design at nu = {rec['nu_deg']:g} deg (the saturation of each input, "
        f"App. H):",
        f"  gamma_min = {rec['gamma_min']:.4g} {unit}: the guaranteed L2 gain from the landing "
        f"height change w (m) to the regulated output y = {y}",
        f"  N = [{', '.join(f'{x:.4f}' for x in rec['qlc']['N'])}]: the quasilinear gains (H.20), "
        f"the share of each input's linear command that passes the saturation",
        f"  K: {n_in} inputs (alpha^1, alpha^2) x {n_z} columns ({states}), "
        f"largest |K_ij| {kmax:.3g}; every entry in {out}, field \"K\"",
        f"  fit: held-out R^2 of eta {f'{r2:.3f}' if _finite(r2) else 'n/a'} "
        f"({fit['n_holdout']} rollouts), spectral radius of A {fit['spectral_radius']:.3g}",
        f"  rollouts: {ro['count']} two-step {ro['model']}-model walks, {ro['walked']} walked, "
        f"fell: {fell}; {'read from the cache' if ro['cache_hit'] else 'simulated now'}, "
        f"wall time {ro['wall_s']:.1f} s",
        f"  verification {'passed' if v['passed'] else 'FAILED (' + ', '.join(failed) + ')'}: "
        f"{checks}",
        f"  wrote {out} (the design: walk --controller rw+outer --gain {out}) and "
        f"{map_path} (the map: python -m lmi --system {map_path})",
    ])


def main(argv: list[str] | None = None) -> int:
    return run_cli(build_parser(), body, argv)


if __name__ == "__main__":
    sys.exit(main())
