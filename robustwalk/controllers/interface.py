"""The interface between the simulator and a controller (SPEC: neither imports the other's
internals).

Every sample period (1 ms, Sec. 2.4) the simulator hands the controller a :class:`Sensors`
reading and holds the returned motor torques until the next sample (zero-order hold). The
reading is what MABEL's encoders and switches give (Sec. 2.3), relabelled so that the stance
leg comes first, (3.27): positions and rates of ``q_LA, q_mLA, q_LS, q_mLS, q_Bsp`` of the
stance leg, the same of the swing leg, ``q_T`` and the hip position (boom encoders). Rates are
exact by default; a controller that wants the robot's own numerical differentiation does it on
the positions.

Torques are returned in the relabelled order ``[tau_mLS_st, tau_mLA_st, tau_mLS_sw, tau_mLA_sw]``
(the index set (2.5) with stance first).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
import enum

import numpy as np


@dataclass
class Sensors:
    """One sample of the robot's sensors, stance leg first (3.27)."""

    t: float
    q: np.ndarray  # (13,) relabelled detailed coordinates (3.27)
    dq: np.ndarray  # (13,) their rates
    toe_switch: tuple[bool, bool]  # (stance, swing), Fig. 2.8b
    shin_switch: tuple[bool, bool]  # (stance, swing), Fig. 2.8a
    stance: str  # "left" or "right": which physical leg is in stance
    step: int  # steps completed (impacts / relabellings so far)
    step_time: float  # time since the current step began (s)


class Sensing(enum.StrEnum):
    """What the controllers read (``controllers.base``): exact readings, or the robot's
    quantised encoders with numerically differentiated rates."""

    EXACT = "exact"
    REALISTIC = "realistic"


#: the sensing modes' names, as every command's ``--sensing`` takes them
SENSING = tuple(s.value for s in Sensing)


class Capability(enum.StrEnum):
    """What a controller declares it can do beyond the simulator's interface (its
    :attr:`Controller.capabilities`); a wrapper or a walk record asks these, never ``hasattr``."""

    #: takes a step-to-step update u(k) (App. H.2.2): ``set_update``, ``update_policy`` (called
    #: at each step's start) and the compiled law's section snapshot (``outputs.K_SNAP_DELAY``)
    STEP_UPDATE = "step_update"
    #: a finite-state machine: ``transitions`` (the arcs taken), ``thetas`` (its reflexes' set)
    FSM = "fsm"
    #: an outer loop (App. H): ``delay``, ``applied`` (u in force per step), ``log`` (sections)
    OUTER_LOOP = "outer_loop"


class Controller(ABC):
    """Base class of controllers: explicit state, stepped by the simulator.

    Subclasses implement :meth:`torques`; the hooks have safe defaults.
    """

    #: what it can do beyond this interface (:class:`Capability`)
    capabilities: frozenset = frozenset()

    #: the finite-state-machine mode ("RW", "SD", ...): recorded at the start of each step, and
    #: every change of it (after any hook) as a "mode" event
    mode: str = "--"
    #: s: a time at which the controller asks to look at a reading although nothing happened:
    #: the simulator calls ``on_event(sensors, "wake")`` at the first sample at or after it
    #: (and sets it back to None first); None asks nothing
    wake_time: float | None = None

    def reset(self, sensors: Sensors) -> None:
        """Called once before the first sample."""

    @abstractmethod
    def torques(self, sensors: Sensors) -> np.ndarray:
        """Motor torques [tau_mLS_st, tau_mLA_st, tau_mLS_sw, tau_mLA_sw] (N m)."""

    def allow_relabel(self, sensors: Sensors) -> bool:
        """Detailed model: may the legs swap now that the swing toe touched down? Asked only
        when the simulator's step rule holds (the toe ahead of the stance toe, minimum step
        time and swing travel); (3.18)'s ``s >= s_early`` test belongs here. By default yes
        after 50 ms of step."""
        return sensors.step_time > 0.05

    def on_step(self, sensors: Sensors) -> None:
        """Called right after an impact (design model) or a relabelling (detailed model),
        with the first reading of the new step."""

    def on_event(self, sensors: Sensors, kind: str) -> None:
        """Called inside a step when something happens, with the reading of the sample that
        saw it: ``kind`` is ``"touchdown"`` (the swing toe reached the ground; on the design
        model the reading just before its impact), ``"shin_contact"`` (a shin switch closed,
        Fig. 2.8a), ``"relabel"`` (a new step begins; called just before :meth:`on_step`) or
        ``"wake"`` (the sample :attr:`wake_time` asked for).
        A finite-state machine may change :attr:`mode` (and a compiled controller its
        ``params``) here: the simulator records the change with its time."""


class CompiledController(Controller):
    """A controller whose per-sample law is a numba function, so that the simulator can run
    whole stretches of samples without returning to Python.

    ``kernel(t, step_time, q, dq, switches, params, state) -> u`` must be an
    ``@numba.njit`` function; ``params`` and ``state`` are float64 arrays (``state`` may be
    updated in place: integrators, filters). ``switches`` is a float64 array
    [toe_st, toe_sw, shin_st, shin_sw]. The Python hooks (``reset``, ``on_step``,
    ``on_event``, ``allow_relabel``) still run at events, and may change ``params``
    (event-based updates, App. H). :meth:`torques` calls the same kernel, so both paths give the
    same torques.
    """

    kernel = None  # set by subclasses: a numba function, see above
    params: np.ndarray
    state: np.ndarray

    def law_kernel(self):
        """The numba function of the per-sample law (a wrapper answers its inner's)."""
        return type(self).kernel

    def torques(self, sensors: Sensors) -> np.ndarray:
        sw = np.array([sensors.toe_switch[0], sensors.toe_switch[1],
                       sensors.shin_switch[0], sensors.shin_switch[1]], dtype=float)
        return self.law_kernel()(sensors.t, sensors.step_time, sensors.q, sensors.dq, sw,
                                 self.params, self.state)
