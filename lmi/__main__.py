"""``python -m lmi --system FILE --nu DEG [--lambda M] [--json [OUT]]``: Theorem H.1 design.

nu is read in degrees (App. H speaks of nu in deg) and converted to radians once,
here; inside, nu is in the units of u (rad for the robot's Bezier-coefficient
changes). Exit codes: 0 ok, 2 bad input, 3 infeasible, numerical trouble in the solvers, or a
design that fails its verification.
"""
from __future__ import annotations

import math
import sys

from .cli import (CommandFailed, UsageError, add_json_argument, add_solver_arguments, emit_json,
                  make_parser, number, positive_float, run_cli)
from .system import MapFileError, example_system_path, load_system_and_disturbance

#: the largest --nu (deg): u are angles, and a saturation beyond half a turn never acts
NU_MAX_DEG = 180.0
EXIT_CODES = {3: "Theorem H.1 infeasible, numerical trouble in the solvers, or a design that "
                 "fails its verification (the JSON is written, with the failed checks)"}


def build_parser():
    ap = make_parser("python -m lmi",
                     "Quasilinear H-infinity design for saturated inputs (Theorem H.1) on a "
                     "discrete linear map.", exit_codes=EXIT_CODES)
    ap.add_argument("--system", default=None, metavar="FILE",
                    help="linear-map JSON (A, B, Bw, C; optional D, E, lambda, sigma_w); "
                         "default: the shipped 24-state example")
    ap.add_argument("--nu", required=True, metavar="DEG",
                    type=number(float, 0.0, NU_MAX_DEG, low_open=True,
                                why="u are angles: beyond half a turn the saturation never acts"),
                    help=f"saturation level of each input, in degrees, in (0, {NU_MAX_DEG:g}]")
    ap.add_argument("--lambda", dest="lam", type=positive_float, default=None,
                    metavar="M", help="w uniform in [-M, M]; sigma_w = M/sqrt(3) (overrides the "
                                      "file)")
    add_solver_arguments(ap)
    add_json_argument(ap)
    return ap


def body(args) -> int:
    from .record import VerificationFailed, design_record, require_verified
    from .synthesis import SynthesisError, design
    from .verify import verify_design

    path = args.system or str(example_system_path())
    try:
        sys_, lam, sigma_w = load_system_and_disturbance(path, args.lam)
    except MapFileError as exc:
        raise UsageError(str(exc)) from None
    nu = math.radians(args.nu)                     # the one deg -> rad conversion
    try:
        result = design(sys_, nu, sigma_w, solver=args.solver, allow_scs=not args.no_scs)
    except SynthesisError as exc:
        raise CommandFailed(str(exc)) from None
    rec = design_record(sys_, result, lam, path)
    rec["verification"] = verify_design(rec)
    emit_json(rec, args.json)
    if args.json != "-":
        v = rec["verification"]
        print(
            f"nu = {args.nu:g} deg: gamma_min = {rec['gamma_min']:.6g}, N = "
            f"{[round(x, 6) for x in rec['qlc']['N']]}, status {rec['solver']['status']}, "
            f"{rec['solver']['time_s']:.2f} s, verification {'passed' if v['passed'] else 'FAILED'}"
        )
    try:
        require_verified(rec, args.nu)
    except VerificationFailed as exc:
        raise CommandFailed(str(exc)) from None
    return 0


def main(argv: list[str] | None = None) -> int:
    return run_cli(build_parser(), body, argv)


if __name__ == "__main__":
    sys.exit(main())
