"""The event-based outer loop of App. H, u(k) = sat_nu(K xi(k)): :class:`OuterLoop`, a
wrapper over any inner controller that takes a step-to-step update (``rw+outer`` is it over
rw, ``rw+outer+re`` over the fsm restricted to RW and RE; ``controllers.registry``).

**Composition.** The outer loop owns the design, the section's bookkeeping and the update law;
the inner controller owns the torques, the hooks and the numbers of each step. The wrapper is
the controller the simulator steps: every hook and the compiled law are the inner's, and the
inner calls the wrapper back at each step's start through its ``update_policy`` (the inner
declares ``Capability.STEP_UPDATE``). So the outer loop walks exactly what the inner walks, plus
u(k); with K = 0 it walks the inner bit for bit. An inner that is a finite-state machine is
updated in every step, whatever its mode (u(k) is added to the step's own coefficients); which
steps a loop over the whole machine should act in is that loop's choice (its own rule, e.g.
``update_modes``), not the wrapper's.

**Timing** (the protocol the map was identified with, ``poincare.rollouts``, "Causality at a
delayed section"). The Poincare section of step k is the controller's own reading ``delay`` s
into step k: the first 1 ms sample with ``step_time >= delay - 1e-9``, snapshotted by the
compiled law (``outputs.vc_kernel``, ``K_SNAP_DELAY``). At the start of step k+1 (the impact
or relabelling) the inner's ``start_of_step`` calls :meth:`OuterLoop._policy`, which builds

    xi(k) = (x+(k) - x+*, v(k), d(k))      (H.11), 15 numbers,

with x+(k) = ``section_state`` of the snapshot, v(k) = u(k-1) the update in force during step
k, and d(k) the height change of the landing that began step k, estimated from the encoders
at that landing (``kinematics.height_change_estimate``); it then sets

    u(k) = clip(K T xi(k), -nu, nu)        ((H.15), T the design's projection, identity if none)

with ``RegularWalking.set_update`` for the whole of step k+1. The first step of a walk (no
section yet; with delay 0 too) and a step that follows one shorter than ``delay`` (no section taken)
get u = 0.
d of the walk's first step is 0 (the walk starts on level ground, no landing began it). With
``delay = 0`` the section is the reading at the step's start and u(k) acts in step k itself, as
in the thesis and in the rollouts' delay-0 protocol.

**Variants** (``poincare.variants``): ``inputs`` lists the inputs K moves (0 alpha^1, 1
alpha^2; default both), the others held at 0; with ``section.landing`` (a delayed section
only) the gain also reads the landing that begins the step u(k) acts in, w(k), estimated from
the encoders at that landing: u(k) = clip(K [T xi(k); w(k)], -nu, nu), full information.

**The design** (a dict, the design JSON of ``python -m robustwalk.design``): ``K``
(len(inputs) x (r + landing)), optional ``projection`` (r x 15; absent: r = 15 and T = I),
``nu_rad`` (rad; if absent ``nu_deg``, degrees), optional ``inputs``, ``section`` =
{``delay``: s >= 0, ``x_star``: 12 numbers, x+* in the order of ``section.SECTION_NAMES`` then
their rates, optional ``landing``: bool}. :func:`parse_design` checks them.
"""

from __future__ import annotations


import numpy as np

from robustwalk.controllers import outputs as O
from robustwalk.controllers.interface import Capability, CompiledController
from robustwalk.controllers.regular import RegularWalking
from robustwalk.controllers.outer_section import section_state
from robustwalk.kinematics import height_change_estimate
from robustwalk.controllers.update_law import N_INPUTS
from robustwalk.params import MabelParams

from robustwalk.controllers.outer_design import (  # noqa: F401 (re-exported)
    DEFAULT_DESIGN, DEFAULT_MAP, MAKE_DESIGN, DesignFileError, OuterDesign, load_design,
    parse_design, shipped_design, shipped_map)


class OuterLoop(CompiledController):
    """The outer loop (module docstring) around ``inner``, a controller that declares
    ``Capability.STEP_UPDATE``. ``design``: an ``OuterDesign``, its record or a path (None: the
    shipped design). ``robot``: the ``MabelParams`` the landing's height estimate uses (default
    the measured robot's). ``update_modes``: the step modes u(k) acts in (None: every step); in
    a step of another mode u = 0 is in force, and it is v of the next section. ``skip_after``:
    the step modes whose section is not used (None: none); in the step that follows one of
    them u = 0 is in force (the section was read on another gait than the one x+* is of).
    ``nu_after``: mode -> factor; a step whose inner ended in that mode (e.g. "RE", a rapid
    elevation) is followed by one whose saturation is nu times the factor (H.5's remedy,
    "increase nu after a rapid elevation").

    Explicit state: :attr:`last_u` (the update in force this step, v of the next section),
    :attr:`last_d` (the height-change estimate of the landing that began this step),
    :attr:`log` (one dict per section used: ``k``, ``xi`` (15), ``u`` (2), ``applied_in_step``),
    :attr:`applied` (the update in force in each step begun, index = step).
    """

    def __init__(self, inner, design=None, *, robot: MabelParams | None = None,
                 update_modes=None, skip_after=None, nu_after=None):
        if Capability.STEP_UPDATE not in inner.capabilities:
            raise ValueError(f"{type(inner).__name__} takes no step-to-step update: the outer "
                             f"loop cannot wrap it")
        self.inner = inner
        d = load_design(design)
        self.design = d
        self.K, self.projection, self.nu = d.K, d.T, d.nu
        self.delay, self.x_star = d.delay, d.x_star
        self.inputs, self.landing = d.inputs, d.landing
        self.robot = robot if robot is not None else MabelParams()
        self.update_modes = None if update_modes is None else frozenset(update_modes)
        self.skip_after = frozenset() if skip_after is None else frozenset(skip_after)
        self.nu_after = {} if nu_after is None else {m: float(f) for m, f in nu_after.items()}
        if any(not f > 0.0 for f in self.nu_after.values()):
            raise ValueError("nu_after's factors must be positive")
        inner.params[O.K_SNAP_DELAY] = self.delay if self.delay > 0.0 else O.SNAP_OFF
        inner.update_policy = self._policy
        self._clear()

    # -- the simulator's interface: the inner's ----------------------------------------------
    @property
    def capabilities(self) -> frozenset:
        return self.inner.capabilities | {Capability.OUTER_LOOP}

    @property
    def params(self) -> np.ndarray:
        return self.inner.params

    @property
    def state(self) -> np.ndarray:
        return self.inner.state

    @property
    def mode(self) -> str:
        return self.inner.mode

    @mode.setter
    def mode(self, value: str) -> None:
        self.inner.mode = value

    @property
    def wake_time(self):
        return self.inner.wake_time

    @wake_time.setter
    def wake_time(self, value) -> None:
        self.inner.wake_time = value

    def law_kernel(self):
        return self.inner.law_kernel()

    def torques(self, sensors):
        return self.inner.torques(sensors)

    def allow_relabel(self, sensors) -> bool:
        return self.inner.allow_relabel(sensors)

    def on_step(self, sensors) -> None:
        self._end_mode = self.inner.mode  # before the inner's machine takes the impact
        self.inner.on_step(sensors)

    def on_event(self, sensors, kind: str) -> None:
        self.inner.on_event(sensors, kind)

    def __getattr__(self, name: str):
        # read-only views of the inner (gait, law, alpha, transitions, ...); the interface
        # above is explicit, so nothing the simulator calls is found this way
        if name == "inner":
            raise AttributeError(name)
        return getattr(self.inner, name)

    def _clear(self) -> None:
        self.last_u = np.zeros(N_INPUTS)
        self.last_d = 0.0
        self.log: list[dict] = []
        self.applied: list[np.ndarray] = []
        self._step_mode = None  # the mode the current step began in (None: before the walk)
        self._end_mode = None  # the mode the inner was in when the last step ended

    def outer_law(self, xi, w=None, nu_scale: float = 1.0) -> np.ndarray:
        """u = clip(K T xi, -nu, nu) (rad), or clip(K [T xi; w], -nu, nu) with the landing's
        estimate w; the inputs K does not move are 0; ``nu_scale`` multiplies nu."""
        z = self.projection @ np.asarray(xi, float)
        if self.landing:
            z = np.append(z, float(w))
        u = np.zeros(N_INPUTS)
        nu = nu_scale * np.broadcast_to(self.nu, (N_INPUTS,))[self.inputs]
        u[self.inputs] = np.clip(self.K @ z, -nu, nu)
        return u

    def xi_of(self, q, dq, v, d, stance: str = "left") -> np.ndarray:
        """xi = (x+ - x+*, v, d) (H.11) of a section reading taken with ``stance`` in stance."""
        return np.concatenate([section_state(q, dq) - self.x_star[stance],
                               np.asarray(v, float), [d]])

    def snapshot(self):
        """(q, dq) of this step's section reading, or None if not (yet) taken."""
        s = self.state
        if s[O.S_SNAP_TAKEN] == 0.0:
            return None
        n = O.S_SNAP_DQ - O.S_SNAP_Q
        return (s[O.S_SNAP_Q:O.S_SNAP_Q + n].copy(), s[O.S_SNAP_DQ:O.S_SNAP_DQ + n].copy())

    def reset(self, sensors) -> None:
        self._clear()
        self.inner.reset(sensors)

    def _d_estimate(self, sensors) -> float:
        if sensors.step == 0:
            return 0.0  # the walk's first step: no landing began it
        return height_change_estimate(sensors.q, self.robot, sensors.stance)

    def _policy(self, sensors) -> np.ndarray | None:
        """The inner's ``update_policy``: called by ``RegularWalking.start_of_step`` at every
        step's start (after the relabelling and the step's numbers, before the detailed-model
        modifications); None in a step whose mode is not in :attr:`update_modes`."""
        u = self._decide(sensors, self.nu_after.get(self._end_mode, 1.0))
        if self.update_modes is not None and self.inner.mode not in self.update_modes:
            u = None
        if self._step_mode in self.skip_after:
            u = None
        self._step_mode = self.inner.mode
        self.last_u = np.zeros(N_INPUTS) if u is None else u
        self.applied.append(self.last_u)
        return u

    def _decide(self, sensors, nu_scale: float = 1.0) -> np.ndarray:
        """u(k) for the step that begins (module docstring), the section logged."""
        step = int(sensors.step)
        if self.delay == 0.0:
            # the section is this very reading; u(k) acts in step k (none in the first step)
            d = self._d_estimate(sensors)
            u = np.zeros(N_INPUTS)
            if step > 0:
                xi = self.xi_of(sensors.q, sensors.dq, self.last_u, d, sensors.stance)
                u = self.outer_law(xi, nu_scale=nu_scale)
                self.log.append({"k": step, "xi": xi, "u": u, "applied_in_step": step})
        else:
            snap = self.snapshot() if step > 0 else None
            # the landing that began this step: d of the next section, w(k) of this decision
            d = self._d_estimate(sensors)
            if snap is not None:
                # the section was read in the step that just ended, on the other leg
                previous = "right" if sensors.stance == "left" else "left"
                xi = self.xi_of(snap[0], snap[1], self.last_u, self.last_d, previous)
                u = self.outer_law(xi, d, nu_scale)
                entry = {"k": step - 1, "xi": xi, "u": u, "applied_in_step": step}
                if self.landing:
                    entry["w"] = d
                self.log.append(entry)
            else:
                u = np.zeros(N_INPUTS)  # no section read in the step before (or no step before)
            self.state[O.S_SNAP_TAKEN] = 0.0  # the new step's section is still to come
        self.last_d = d
        return u


def outer_loop_rw(gait, design=None, **kw) -> OuterLoop:
    """``rw+outer``: the outer loop around rw (``RegularWalking(gait, **kw)``)."""
    return OuterLoop(RegularWalking(gait, **kw), design, robot=kw.get("params"))


__all__ = ["OuterLoop", "outer_loop_rw", "OuterDesign", "DesignFileError", "parse_design",
           "load_design", "DEFAULT_DESIGN", "DEFAULT_MAP", "MAKE_DESIGN", "shipped_design",
           "shipped_map"]
