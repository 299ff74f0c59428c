"""``python -m robustwalk.reflexes.optimise_recovery --write [--maxfev N]`` re-runs the recovery
controller's protocol (the late-trip scan on the detailed model) and re-optimises Theta^RC on the
design model (Sec. 6.2.1, ``robustwalk.reflexes.theta_rc``), replacing package data
``robustwalk/data/recovery.json``; ``--check`` re-evaluates the stored Theta^RC from the stored
riser position ((5.9)-(5.14), (6.7)-(6.14)). Either prints a summary, or the whole result with
``--json [FILE]``. The command's frame is the step-down one's
(``robustwalk.reflexes.command.run_optimisation``)."""

from __future__ import annotations

import json

from robustwalk.controllers.recovery import RECOVERY_PATH, load_theta
from robustwalk.reflexes import theta_rc as R
from robustwalk.controllers.fsm_logic import Mode
from robustwalk.reflexes.command import (add_protocol_argument, optimisation_parser,
                                         run_optimisation, stored)

#: COBYLA needs the 8 variables plus one evaluations to start
MIN_MAXFEV = 10


def stored_riser_x() -> float:
    """The riser position (m) of the stored design's late trip."""
    with open(RECOVERY_PATH) as fh:
        return json.load(fh)["trip"]["riser_x"]


def write(gait, args) -> dict:
    return R.optimise(gait, args.maxfev)


def check(gait, args) -> dict:
    theta, riser_x = stored(lambda: (load_theta(), stored_riser_x()))
    t1, _ = R.protocol(gait, riser_x)
    result = R.report(gait, theta, t1)
    result["theta"] = theta.to_dict()
    return result


def main(argv=None) -> int:
    parser = optimisation_parser(
        "python -m robustwalk.reflexes.optimise_recovery",
        "the recovery controller's Theta^RC (Sec. 6.2.1)", "Theta^RC",
        "scan for the late trip, optimise from rw's values and from (6.10), replace the "
        "package data", R.MAXFEV, MIN_MAXFEV, "a few ms")
    add_protocol_argument(parser)
    return run_optimisation(parser, argv, RECOVERY_PATH, write, check, Mode.RC)


if __name__ == "__main__":
    raise SystemExit(main())
