"""The look every study figure shares, one owner: one label and one colour per failure cause
(colour-blind safe: the Okabe-Ito palette), whichever figure draws it."""

from __future__ import annotations

from robustwalk.simulator.outcomes import FailureCause

#: a cause as a figure names it
CAUSE_LABELS = {FailureCause.FALLING_BACK: "falling back", FailureCause.TRIPPING: "tripping",
                FailureCause.SLIPPING: "slipping", FailureCause.STALLED: "stalled",
                FailureCause.NUMERICAL: "numerical", FailureCause.OTHER: "other"}
#: a cause's colour (Okabe-Ito)
CAUSE_COLOURS = {FailureCause.FALLING_BACK: "#0072B2", FailureCause.TRIPPING: "#D55E00",
                 FailureCause.SLIPPING: "#009E73", FailureCause.STALLED: "#CC79A7",
                 FailureCause.NUMERICAL: "#000000", FailureCause.OTHER: "#E69F00"}
