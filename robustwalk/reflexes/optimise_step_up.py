"""``python -m robustwalk.reflexes.optimise_step_up --write [--maxfev N]`` re-optimises the step-up
controller's Theta^SU on the design model (Sec. 6.1, ``robustwalk.reflexes.theta_su``) and
replaces package data ``robustwalk/data/step_up.json``; ``--check`` re-evaluates the stored
Theta^SU ((5.9)-(5.14), (6.2)). Either prints a summary, or the whole result with
``--json [FILE]``. The command's frame is the step-down one's
(``robustwalk.reflexes.command.run_optimisation``)."""

from __future__ import annotations

from robustwalk.controllers.fsm_logic import Mode
from robustwalk.reflexes.command import (add_protocol_argument, optimisation_parser,
                                         run_optimisation, stored)
from robustwalk.controllers.step_up import STEP_UP_PATH, load_theta
from robustwalk.reflexes import theta_su as SU

#: COBYLA needs the 3 variables plus one evaluations to start
MIN_MAXFEV = 5


def write(gait, args) -> dict:
    return SU.optimise(gait, args.maxfev)


def check(gait, args) -> dict:
    theta = stored(load_theta)
    result = SU.report(gait, theta)
    result["theta"] = theta.to_dict()
    return result


def main(argv=None) -> int:
    parser = optimisation_parser(
        "python -m robustwalk.reflexes.optimise_step_up",
        "the step-up controller's Theta^SU (Sec. 6.1)", "Theta^SU",
        "optimise from rw's values and from (6.3), replace the package data", SU.MAXFEV,
        MIN_MAXFEV, "a few ms")
    add_protocol_argument(parser)
    return run_optimisation(parser, argv, STEP_UP_PATH, write, check, Mode.SU)


if __name__ == "__main__":
    raise SystemExit(main())
