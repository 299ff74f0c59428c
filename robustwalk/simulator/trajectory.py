"""What a run returns (:class:`Trajectory`: the 1 ms samples, the events, the steps) and the
recorder that fills it."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from robustwalk import layout as L
from robustwalk.simulator.outcomes import FailureCause, Outcome


@dataclass
class Trajectory:
    """What a run returns. Per-sample arrays are at the 1 ms controller samples."""

    model: str
    t: np.ndarray
    q: np.ndarray  # (N, 13) relabelled detailed coordinates (3.27): stance leg first
    dq: np.ndarray  # (N, 13)
    u: np.ndarray  # (N, 4) [tau_mLS_st, tau_mLA_st, tau_mLS_sw, tau_mLA_sw]
    stance: np.ndarray  # (N,) 0 = left, 1 = right in stance
    grf: np.ndarray  # (N, 4) stance toe (F_x, F_y), swing toe (F_x, F_y), world frame
    switches: np.ndarray  # (N, 4) toe_st, toe_sw, shin_st, shin_sw
    step: np.ndarray  # (N,) index of the step each sample belongs to
    events: list[dict]  # every event with its time "t" and "kind" (see the module docstring)
    step_modes: list[str]  # the controller's mode at the start of each step
    step_start_times: list[float]
    outcome: Outcome = Outcome.COMPLETED
    failure: FailureCause | None = None
    final_state: object = None
    #: the model state at the start of each step (index 0: the initial state): the design
    #: model's post-impact state (3.11), the detailed model's state at relabelling (3.17)
    step_start_states: list = field(default_factory=list)
    #: the controller's reading at the start of each step (what ``on_step`` received; index 0:
    #: what ``reset`` received)
    step_start_readings: list = field(default_factory=list)

    @property
    def steps(self) -> int:
        """Completed steps (impacts or relabellings)."""
        return len(self.step_start_times) - 1

    @property
    def duration(self) -> float:
        return float(self.t[-1]) if len(self.t) else 0.0

    @property
    def distance(self) -> float:
        """Horizontal hip travel (m)."""
        return float(self.q[-1, L.HIP_X] - self.q[0, L.HIP_X]) if len(self.t) else 0.0

    @property
    def mean_speed(self) -> float:
        return self.distance / self.duration if self.duration > 0 else 0.0

    @property
    def steps_walked(self) -> int:
        """Steps with samples: the completed ones and the one a fall ended."""
        return self.steps + (1 if self.outcome == Outcome.FELL else 0)

    @property
    def mode_changes(self) -> list[dict]:
        """The ``mode`` events: when the controller's mode changed, from what to what."""
        return [e for e in self.events if e["kind"] == "mode"]

    @property
    def mode_sequence(self) -> list[str]:
        """The controller's modes in the order they ran: the mode at the start, then every
        "mode" event's (noted after every controller hook, also inside a step), repeats
        dropped: e.g. RW RE SU RW."""
        return mode_sequence_of(self.step_modes, self.mode_changes)

    def events_of(self, kind: str) -> list[dict]:
        return [e for e in self.events if e["kind"] == kind]

    def torso_p2p_deg(self) -> list[float]:
        """Peak-to-peak torso angle within each step (deg)."""
        out = []
        for k in range(self.steps + 1):
            sel = self.step == k
            if sel.any():
                qt = self.q[sel, L.TORSO]
                out.append(float(np.degrees(qt.max() - qt.min())))
        return out


class Recorder:
    """Preallocated per-sample arrays, grown by doubling."""

    def __init__(self, n0: int = 4096):
        self.n = 0
        self._alloc(n0)

    def _alloc(self, size):
        self.t = np.zeros(size)
        self.q = np.zeros((size, 13))
        self.dq = np.zeros((size, 13))
        self.u = np.zeros((size, 4))
        self.stance = np.zeros(size, np.int8)
        self.grf = np.zeros((size, 4))
        self.switches = np.zeros((size, 4), bool)
        self.step = np.zeros(size, np.int32)

    def _grow(self):
        old = {k: getattr(self, k) for k in ("t", "q", "dq", "u", "stance", "grf", "switches",
                                             "step")}
        self._alloc(2 * len(self.t))
        for k, v in old.items():
            getattr(self, k)[: len(v)] = v

    def reserve(self, extra: int) -> None:
        """Room for at least ``extra`` more samples."""
        while len(self.t) < self.n + extra:
            self._grow()

    def fill_design_range(self, n_new: int, stance: str, step: int) -> None:
        """Complete the samples the compiled design loop wrote (t, q, dq, u, grf[:2])."""
        self.grf[self.n:n_new, 2:] = 0.0
        self.switches[self.n:n_new] = (True, False, False, False)
        self.fill_range(n_new, 0 if stance == "left" else 1, step)

    def fill_range(self, n_new: int, stance_code: int, step: int) -> None:
        """Complete the samples a compiled loop wrote: their stance and step labels."""
        sl = slice(self.n, n_new)
        self.stance[sl] = stance_code
        self.step[sl] = step
        self.n = n_new

    def add(self, t, q, dq, u, stance, grf, switches, step):
        if self.n == len(self.t):
            self._grow()
        i = self.n
        self.t[i] = t
        self.q[i] = q
        self.dq[i] = dq
        self.u[i] = u
        self.stance[i] = stance
        self.grf[i] = grf
        self.switches[i] = switches
        self.step[i] = step
        self.n += 1

    def arrays(self):
        n = self.n
        return dict(t=self.t[:n].copy(), q=self.q[:n].copy(), dq=self.dq[:n].copy(),
                    u=self.u[:n].copy(), stance=self.stance[:n].copy(), grf=self.grf[:n].copy(),
                    switches=self.switches[:n].copy(), step=self.step[:n].copy())


def compress_modes(modes) -> list[str]:
    """``modes`` with consecutive repeats dropped: RW RW RE SU SU RW -> RW RE SU RW."""
    out: list[str] = []
    for m in modes:
        if not out or out[-1] != m:
            out.append(m)
    return out


def mode_sequence_of(step_modes, mode_changes) -> list[str]:
    """:attr:`Trajectory.mode_sequence` from its two records."""
    return compress_modes(list(step_modes[:1]) + [e["mode"] for e in mode_changes])
