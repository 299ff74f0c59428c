"""The closed vocabulary of how a run ends: its :class:`Outcome`, its :class:`FailureCause`,
the events that end it, and the one decision from the events to the cause
(:func:`failure_cause`).

The values are the strings every record has always carried (``outcome``, ``failure`` in the
walk JSON, the studies' tables); members compare equal to them, and the JSON writer writes the
values. No caller compares a bare string.

**Failure causes**, first match wins:

1. ``tripping``: a physical end (fall, slip, stall, or the design model's riser contact, scuff
   or premature touchdown) in a step in which the swing leg was blocked -- riser corners
   pressing on the shins with an impulse of at least ``SimOptions.trip_impulse`` (event
   ``shin_blocked``; a shin switch that closes for a graze is a ``shin_contact`` but blocks
   nothing), a riser contact, scuff or premature touchdown since the last relabelling. It
   takes precedence over the slip or fall that follows the trip.
2. ``falling_back``: a fall while the hip moves backwards.
3. ``slipping``: detailed model, the stance toe slid more than ``slip_distance`` on the ground
   (since the step began, or since it last landed) with its LuGre bristles saturated,
   |d| >= ``slip_saturation`` alpha_h0/sigma_h0 (3.25); design model, the stance-toe force
   outside the friction limit.
4. ``numerical``: NaN, blow-up, torques that are not finite, a singular impact: a defect of
   the simulation, never blamed on the robot, so a trip before it does not make it a trip.
5. ``stalled``.
6. ``other``: a forward fall, the design model's stance toe unloading or an invalid impact.
"""
from __future__ import annotations

import enum


class Outcome(enum.StrEnum):
    """How a run ended: every requested step walked (or the duration reached), or a fall."""

    COMPLETED = "completed"
    FELL = "fell"


class FailureCause(enum.StrEnum):
    """Why a run fell (see the module docstring)."""

    FALLING_BACK = "falling_back"
    TRIPPING = "tripping"
    SLIPPING = "slipping"
    STALLED = "stalled"
    NUMERICAL = "numerical"
    OTHER = "other"

    @property
    def of_the_robot(self) -> bool:
        """A failure of the robot, not a defect of the simulation."""
        return self is not FailureCause.NUMERICAL


#: every failure cause's value, in the order the studies tabulate them
FAILURES = tuple(c.value for c in FailureCause)
#: the causes App. H.4 splits failures into (Figs. H.8-H.10); the rest are ``other`` there
THESIS_CAUSES = (FailureCause.FALLING_BACK, FailureCause.TRIPPING, FailureCause.SLIPPING)
#: the four-way split the studies tabulate: App. H.4's three, and every other cause as other
SUMMARY_CAUSES = (*THESIS_CAUSES, FailureCause.OTHER)


def summary_cause(cause) -> FailureCause:
    """The cause of :data:`SUMMARY_CAUSES` a failure cause is tabulated under."""
    cause = FailureCause(cause)
    return cause if cause in THESIS_CAUSES else FailureCause.OTHER


#: events that end a run (they carry ``"terminal": True``)
TERMINAL_EVENTS = ("fall", "slip", "friction_exceeded", "stance_toe_unloaded", "invalid_impact",
                   "riser_contact", "scuff", "premature_touchdown", "numerical", "bad_torque",
                   "stalled")
#: the swing leg blocked: a trip, if the run ends physically in the same step
TRIP_EVIDENCE = ("shin_blocked", "riser_contact", "scuff", "premature_touchdown")
#: physical ends (not defects of the simulation)
PHYSICAL_ENDS = ("fall", "slip", "friction_exceeded", "stalled", "riser_contact", "scuff",
                  "premature_touchdown")


def failure_cause(events: list[dict]) -> FailureCause | None:
    """The failure cause of a run from its events, or None if no terminal event ended it.

    First match wins: tripping (a physical end in a step whose swing leg was blocked),
    falling_back (a fall with the hip moving backwards), slipping, numerical, stalled, other;
    see the module docstring."""
    terminal = [e for e in events if e.get("terminal")]
    if not terminal:
        return None
    kinds = {e["kind"] for e in terminal}
    last_relabel = max((i for i, e in enumerate(events) if e["kind"] == "relabel"), default=-1)
    final_step = events[last_relabel + 1:]
    if kinds & set(PHYSICAL_ENDS) and any(e["kind"] in TRIP_EVIDENCE for e in final_step):
        return FailureCause.TRIPPING
    falls = [e for e in terminal if e["kind"] == "fall"]
    if falls and falls[-1]["hip_velocity"] < 0.0:
        return FailureCause.FALLING_BACK
    if kinds & {"slip", "friction_exceeded"}:
        return FailureCause.SLIPPING
    if kinds & {"numerical", "bad_torque"}:
        return FailureCause.NUMERICAL
    if "stalled" in kinds:
        return FailureCause.STALLED
    return FailureCause.OTHER
