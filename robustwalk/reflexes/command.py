"""The frame the reflex optimisation commands share (``python -m
robustwalk.reflexes.optimise_step_down``, ``optimise_step_up``, ``optimise_recovery``):
``--write`` (re-optimise and store), ``--check`` (re-evaluate the stored Theta), ``--maxfev``,
``--protocol design|detailed`` (the design model's one scenario, or the detailed model over a
scenario set, ``reflexes.detailed_protocol``, stored apart), ``--jobs``, ``--json`` and the
summary of the objective and the margins. Part of the command-line layer: imported by those
commands only."""

from __future__ import annotations

from robustwalk.cli import (UsageError, add_json_argument, emit_json, make_parser, number,
                            positive_int, run_cli, write_json)
from robustwalk.reflexes import detailed_search as DP
from robustwalk.gait import load_gait
from robustwalk.jitcache import announce_compilation


#: the most COBYLA evaluations per start an optimisation command takes
MAX_MAXFEV = 100_000


def optimisation_parser(prog: str, target: str, symbol: str, write_help: str, maxfev: int,
                        min_maxfev: int, evaluation_time: str):
    """The parser of a reflex optimisation command: ``--write`` (``write_help``) or ``--check`` (the
    stored ``symbol``), ``--maxfev`` from ``min_maxfev`` to :data:`MAX_MAXFEV` (default
    ``maxfev``; ``evaluation_time``: what one evaluation costs, for the help). ``target``:
    what is designed, e.g. "the step-down controller's Theta^SD (Sec. 5.2.3)". A command adds
    its own options to it; :func:`run_optimisation` adds ``--json`` last."""
    parser = make_parser(prog, f"Re-optimise (--write) or re-evaluate (--check) {target}, on "
                               "the design model (--protocol design) or on the detailed model "
                               "over a scenario set (--protocol detailed).")
    grp = parser.add_mutually_exclusive_group(required=True)
    grp.add_argument("--write", action="store_true", help=write_help)
    grp.add_argument("--check", action="store_true", help=f"re-evaluate the stored {symbol}")
    parser.add_argument("--maxfev", default=None,
                        type=number(int, min_maxfev, MAX_MAXFEV,
                                    why=f"COBYLA needs {min_maxfev - 1} evaluations to start"),
                        help=f"--write: COBYLA evaluations per start, {min_maxfev} to "
                             f"{MAX_MAXFEV:,} (default {maxfev}, {evaluation_time} each, on the "
                             f"design model; {DP.MAXFEV}, a scenario set each, on the detailed)")
    parser.add_argument("--jobs", type=positive_int, default=2,
                        help="--protocol detailed: workers walking the scenarios")
    parser.set_defaults(design_maxfev=maxfev)
    return parser


def add_protocol_argument(parser, design_protocols=("design",), help_extra: str = "") -> None:
    """``--protocol``: the design protocols of the command (stored in the package data file)
    and ``detailed`` (``reflexes.detailed_protocol``, stored in its own file)."""
    parser.add_argument("--protocol", choices=(*design_protocols, "detailed"), default=None,
                        help="design: the design model's one scenario (the thesis's, default); "
                             "detailed: the detailed model over a scenario set, stored apart"
                             + help_extra)


def stored(load):
    """``load()`` of the package data; a missing file is a usage error (exit 2) whose message
    names the command that makes it."""
    try:
        return load()
    except FileNotFoundError as exc:
        raise UsageError(str(exc)) from None


def summary_lines(result: dict) -> list[str]:
    """The objective (5.9) and each constraint's margin, one line each; over a scenario set,
    then each scenario's verdict."""
    j = result["objective"]["J_deg"] if "objective" in result else result["J_deg"]
    width = 1 + max(len(c["name"]) for c in result["constraints"])
    over = " (mean over the scenarios; margins: the worst)" if "scenarios" in result else ""
    lines = [f"feasible {result['feasible']}   J (5.9) = {j:.4g} deg{over}"] + [
        f"  {c['equation']:7s} {c['name']:{width}s} margin {c['margin']:.6g}"
        f"  {'met' if c['met'] else 'VIOLATED'}" for c in result["constraints"]]
    for s in result.get("scenarios", []):
        fig = s.get("figures", s)
        bad = [n for n, m in fig["margins"].items() if m < 0.0]
        lines.append(f"  {s['label']}: {'completed' if fig['completed'] else 'FELL'}"
                     + (f", violated: {', '.join(bad)}" if bad else ""))
    if "regenerated" in result:
        lines.append(f"regenerated: {result['regenerated']} (verdicts the same "
                     f"{result['verdicts_same']}, J within {DP.CHECK_J_RTOL:.0%} "
                     f"{result['objective_within_tolerance']})")
    return lines


def _progress_line():
    """One line on stderr per evaluation of a detailed design: J, and how many scenarios
    completed."""
    import sys

    count = [0]

    def line(fig: dict) -> None:
        count[0] += 1
        worst = min(min(s["margins"].values()) for s in fig["scenarios"])
        print(f"evaluation {count[0]}: J {fig['torso_p2p_deg']:.3f} deg, completed "
              f"{fig['completed']} of {len(fig['scenarios'])}, worst margin {worst:.3g}",
              file=sys.stderr, flush=True)
    return line


def run_optimisation(parser, argv, path, write, check, reflex: str) -> int:
    """Run a reflex optimisation command for ``reflex`` (SD, SU, RC): ``--write`` stores
    ``write(gait, args)`` at ``path`` (package data), ``--check`` reports ``check(gait,
    args)``; with ``--protocol detailed`` the detailed protocol's
    (``reflexes.detailed_protocol.optimise`` / ``check``, its own file). Either is printed as
    a summary (:func:`summary_lines`) or emitted whole with ``--json [FILE]``."""
    add_json_argument(parser)

    def body(args) -> int:
        announce_compilation()
        gait = load_gait()
        detailed = args.protocol == "detailed"
        if detailed:
            out = DP.paths()[reflex]
            result = (DP.optimise(gait, reflex, args.maxfev or DP.MAXFEV, jobs=args.jobs,
                                  progress=_progress_line())
                      if args.write else stored(lambda: DP.check(gait, reflex, jobs=args.jobs)))
        else:
            out = path
            if args.maxfev is None:
                args.maxfev = args.design_maxfev
            result = write(gait, args) if args.write else check(gait, args)
        if args.write:
            write_json(out, result)
            result["written"] = str(out)
        if args.json is not None:
            emit_json(result, args.json)
        else:
            print("\n".join(summary_lines(result)))
        return 0

    return run_cli(parser, body, argv)
