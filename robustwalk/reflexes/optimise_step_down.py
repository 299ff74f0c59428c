"""``python -m robustwalk.reflexes.optimise_step_down --write [--maxfev N]`` re-optimises the
step-down controller's Theta^SD on the design model (Sec. 5.2.3,
``robustwalk.reflexes.theta_sd``) and replaces package data ``robustwalk/data/step_down.json``;
``--check`` re-evaluates the stored Theta^SD ((5.9)-(5.14)). Either prints a summary, or the
whole result with ``--json [FILE]``.

The command's frame (``--write``/``--check``/``--maxfev``/``--json``, the summary) is
:func:`robustwalk.reflexes.command.optimisation_parser` and
:func:`robustwalk.reflexes.command.run_optimisation`, which the recovery controller's command
(``reflexes.optimise_recovery``) uses too."""

from __future__ import annotations

from robustwalk.cli import UsageError
from robustwalk.controllers.fsm_logic import Mode
from robustwalk.reflexes.command import (add_protocol_argument, optimisation_parser,
                                         run_optimisation, stored)
from robustwalk.controllers.step_down import STEP_DOWN_PATH, load_theta
from robustwalk.reflexes import theta_sd as S

#: COBYLA needs the 7 variables plus one evaluations to start
MIN_MAXFEV = 9


def stored_protocol() -> str:
    """The protocol the stored Theta^SD was optimised with (files before the option: design)."""
    import json

    with open(STEP_DOWN_PATH) as fh:
        return json.load(fh)["settings"].get("protocol", "design")


def write(gait, args) -> dict:
    return S.optimise(gait, args.maxfev, protocol=args.protocol or "design")


def check(gait, args) -> dict:
    theta = stored(load_theta)
    if args.protocol is not None:
        raise UsageError("argument --check: reads the design file's protocol from it; --protocol "
                         "detailed checks the detailed file")
    protocol = stored_protocol()
    result = S.report(gait, theta, S.make_drop(gait, protocol))
    result["theta"] = theta.to_dict()
    result["protocol"] = protocol
    return result


def main(argv=None) -> int:
    parser = optimisation_parser(
        "python -m robustwalk.reflexes.optimise_step_down",
        "the step-down controller's Theta^SD (Sec. 5.2.3)", "Theta^SD",
        "optimise from rw's values and from (5.15), replace the package data", S.MAXFEV,
        MIN_MAXFEV, "about 1 ms")
    add_protocol_argument(parser, S.PROTOCOLS,
                          "; detailed-landing: the design model's step from the detailed "
                          "model's landing mapped by (3.28) and (3.11) (as Sec. 6.2.1); "
                          "--check of the design file uses the protocol stored in it")
    return run_optimisation(parser, argv, STEP_DOWN_PATH, write, check, Mode.SD)


if __name__ == "__main__":
    raise SystemExit(main())
