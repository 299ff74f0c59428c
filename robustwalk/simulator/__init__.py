"""The hybrid simulator: a controller sampled every 1 ms (Sec. 2.4) with zero-order hold,
the continuous dynamics integrated between samples, events located precisely, and a
trajectory record.

Integration (measured, see ``robustwalk.bench``): fixed-step RK4 for everything but the hard
stop's dampers, which are applied in closed form in a Strang splitting (``models.forces``).
The design model takes one 1 ms step per sample (its stiffest remaining mode, the stance
spring on the leg's reflected inertia, is about 55 rad/s); the detailed model takes eight
0.125 ms steps. Touchdown sets that: at 4-5 kN the friction damping (sigma_h1 + alpha_h2) F_n
on the landing toe's few kilograms is a rate of several thousand 1/s, and with 0.25 ms steps
the new stance toe bounces off and slips; 0.125 ms and 0.0625 ms agree.

**One driver.** :func:`simulate` runs one loop for both models; a small adapter per model
(:mod:`robustwalk.simulator.adapters`) reads the sensors, integrates, records and decides the
model's own events; the driver (:mod:`robustwalk.simulator.driver`) calls it through one
interface.
Every sample is: read the sensors, ask the controller, record, integrate one period with the
torques held, detect (``robustwalk._fastloop``: the same compiled period-and-detect functions
serve the compiled stretches of a :class:`~robustwalk.controllers.interface.CompiledController` and
the
Python path, so both give the same run); what was detected is decided in Python, in this
order: numerical state; (design model) stance-toe force at the period's start; swing-toe
touchdown; shin contact; the end of the step; slip; fall.

Events (``Trajectory.events``, each with its time ``t``): ``touchdown`` (detailed model: the
swing toe reaches the ground, located to 1e-10 s), ``impact`` (design model: the swing toe's
rigid impact (3.11), located to 1e-12 s by bisection; the torques stay held through it),
``shin_contact`` (a shin switch closes, Fig. 2.8a), ``relabel`` (a new step begins, (3.17)),
``mode`` (the controller's ``mode`` changed; checked after every controller hook, so a
finite-state machine may switch in the middle of a step), and the terminal events below. The
controller's ``on_event(sensors, kind)`` is called at ``touchdown`` (both models; on the
design model with the reading just before the impact), ``shin_contact`` and ``relabel``.

**Step counting** (3.17)-(3.18). (3.18)'s switching surface is the swing toe reaching the
ground (any height H) with s >= s_early, the controller's ``allow_relabel``. A new step
begins only when, in addition, the swing toe lands ahead of the stance toe, at least
``SimOptions.min_step_time`` after the step began, at least ``min_swing_travel`` forward of
where it was when the step began, and while the stance toe is on the ground or has been off it
for at most ``max_stance_flight`` (``_fastloop.is_step``). The rule is judged at the landing
and holds while that contact lasts. On the detailed model a touchdown that fails it is just a
swing toe on the ground (the robot may lift it again, stall, or fall); so legs relabelled back
and forth while both toes are down (a "relabel storm") can never count as steps. The rigid
design model cannot go on with a toe on the ground: a touchdown behind the stance toe ends the
run as a ``scuff``, one that fails the rule as a ``premature_touchdown`` (Fig. 6.4b), both
trips. After an impact onto a higher or lower tread the new swing toe still stands on the
other level; the design model assumes it left the ground at the impact (3.11), so that tread
is not its switching surface until the toe has cleared it (``models.design.advance_from``).
``docs/model.md`` gives the measurements behind the limits.

**Every run ends.** With ``steps`` requested a run ends ``stalled`` when one step lasts longer
than ``stall_periods`` gait periods (``SimOptions.step_period``), so a run of N steps lasts at
most N ``stall_periods`` gait periods. A ``duration`` ends a run too, as "completed" if nothing
failed before it.

**Failure causes** are decided in one place, :func:`robustwalk.simulator.outcomes.failure_cause`,
from the events alone (the vocabulary and the order are documented there).

Nothing raises out of :func:`simulate` for a physical or numerical failure, so batches run
unattended.

The package, by topic: :mod:`~robustwalk.simulator.options` (SimOptions),
:mod:`~robustwalk.simulator.handles` (the models and their states),
:mod:`~robustwalk.simulator.trajectory` (the record), :mod:`~robustwalk.simulator.outcomes`
(outcomes, failure causes and events), :mod:`~robustwalk.simulator.adapters` (what differs
between the models) and :mod:`~robustwalk.simulator.driver` (the loop).
"""

from robustwalk.simulator.driver import simulate
from robustwalk.simulator.handles import (DesignModel, DesignState, DetailedModel, DetailedState,
                                          design_to_detailed_state)
from robustwalk.simulator.options import INTEGRATORS, Integrator, SimOptions
from robustwalk.simulator.outcomes import (FAILURES, TERMINAL_EVENTS, TRIP_EVIDENCE,
                                           FailureCause, Outcome, failure_cause)
from robustwalk.simulator.trajectory import Trajectory, compress_modes, mode_sequence_of

__all__ = ["simulate", "SimOptions", "Integrator", "INTEGRATORS", "DesignModel",
           "DetailedModel", "DesignState",
           "DetailedState", "design_to_detailed_state", "Trajectory", "Outcome", "FailureCause",
           "FAILURES", "TERMINAL_EVENTS", "TRIP_EVIDENCE", "failure_cause", "compress_modes",
           "mode_sequence_of"]
