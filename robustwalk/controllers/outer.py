"""The event-based outer loop of App. H on rw: ``rw+outer``, u(k) = sat_nu(K xi(k)).

**Timing** (the protocol the map was identified with, ``poincare.rollouts``, "Causality at a
delayed section"). The Poincare section of step k is the controller's own reading ``delay`` s
into step k: the first 1 ms sample with ``step_time >= delay - 1e-9``, snapshotted by the
compiled law (``outputs.vc_kernel``, ``K_SNAP_DELAY``). At the start of step k+1 (the impact
or relabelling) :meth:`OuterLoopWalking.start_of_step`, through ``update_policy``, builds

    xi(k) = (x+(k) - x+*, v(k), d(k))      (H.11), 15 numbers,

with x+(k) = ``section_state`` of the snapshot, v(k) = u(k-1) the update in force during step
k, and d(k) the height change of the landing that began step k, estimated from the encoders
at that landing (``kinematics.height_change_estimate``); it then sets

    u(k) = clip(K T xi(k), -nu, nu)        ((H.15), T the design's projection, identity if none)

with ``RegularWalking.set_update`` for the whole of step k+1. The first step of a walk (no
section yet; with delay 0 too) and a step that follows one shorter than ``delay`` (no section taken) get u = 0.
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

import json
import math
from pathlib import Path

import numpy as np

from robustwalk.controllers import outputs as O
from robustwalk.controllers.regular import RegularWalking
from robustwalk.controllers.outer_section import N_SECTION, N_STATE, section_state
from robustwalk.kinematics import height_change_estimate
from robustwalk.controllers.update_law import N_INPUTS
from robustwalk.params import MabelParams

#: the package's default design file (made by ``python -m robustwalk.design``), and its map
#: (``<stem>.map.json``, the file ``python -m lmi --system`` and ``studies.tradeoff`` read)
DEFAULT_DESIGN = Path(__file__).resolve().parents[1] / "data" / "outer_design.json"
DEFAULT_MAP = DEFAULT_DESIGN.with_name("outer_design.map.json")
#: how to make them
MAKE_DESIGN = "python -m robustwalk.design --nu 5.14 --out robustwalk/data/outer_design.json"


def shipped_design() -> Path | None:
    """The robot's shipped design JSON, None until it is generated."""
    return DEFAULT_DESIGN if DEFAULT_DESIGN.is_file() else None


def shipped_map() -> Path | None:
    """The robot's shipped map, None until it is generated."""
    return DEFAULT_MAP if DEFAULT_MAP.is_file() else None


def _matrix(value, key: str, shape_text: str) -> np.ndarray:
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"design key {key!r} must be a numeric {shape_text}") from None
    if not np.all(np.isfinite(a)):
        raise ValueError(f"design key {key!r} must be finite")
    return a


def _inputs(design: dict) -> list[int]:
    inputs = design.get("inputs")
    if inputs is None:
        return list(range(N_INPUTS))
    if (not isinstance(inputs, list) or not inputs
            or any(not isinstance(i, int) or isinstance(i, bool) for i in inputs)
            or inputs != sorted(set(inputs)) or inputs[0] < 0 or inputs[-1] >= N_INPUTS):
        raise ValueError(f"design key 'inputs' must list distinct input indices in "
                         f"0..{N_INPUTS - 1} in order, not {inputs!r}")
    return inputs


def parse_design(design: dict) -> dict:
    """Check a design dict; returns {"K" (len(inputs), r + landing), "T" (r, 15), "nu" (rad,
    scalar or (2,)), "delay" (s), "x_star" (12,), "inputs", "landing"}. A missing or
    mis-shaped field raises ValueError naming it."""
    if not isinstance(design, dict):
        raise ValueError("the design must be a JSON object")
    if "K" not in design:
        raise ValueError("design key 'K' is missing")
    inputs = _inputs(design)
    sec = design.get("section")
    landing = isinstance(sec, dict) and sec.get("landing", False)
    if not isinstance(landing, bool):
        raise ValueError("design key 'section.landing' must be true or false")
    K = _matrix(design["K"], "K", f"{len(inputs)} x r matrix")
    if K.ndim != 2 or K.shape[0] != len(inputs) or K.shape[1] < 1 + landing:
        raise ValueError(f"design key 'K' must be {len(inputs)} x r (one row per input), "
                         f"not {K.shape}")
    r = K.shape[1] - landing
    if design.get("projection") is not None:
        T = _matrix(design["projection"], "projection", f"r x {N_STATE} matrix")
        if T.shape != (r, N_STATE):
            raise ValueError(f"design key 'projection' must be {r} x {N_STATE} (K is "
                             f"{K.shape[0]} x {K.shape[1]}), not {T.shape}")
    else:
        if r != N_STATE:
            raise ValueError(f"design key 'K' must be {len(inputs)} x {N_STATE + landing} "
                             f"without a 'projection', not {K.shape}")
        T = np.eye(N_STATE)
    if "nu_rad" in design:
        nu = _matrix(design["nu_rad"], "nu_rad", "number or 2 numbers (rad)")
        key = "nu_rad"
    elif "nu_deg" in design:
        nu = np.radians(_matrix(design["nu_deg"], "nu_deg", "number or 2 numbers (deg)"))
        key = "nu_deg"
    else:
        raise ValueError("design key 'nu_rad' (or 'nu_deg') is missing")
    if nu.shape not in ((), (N_INPUTS,)) or np.any(nu <= 0.0):
        raise ValueError(f"design key {key!r} must be one positive number or {N_INPUTS}")
    if not isinstance(sec, dict):
        raise ValueError("design key 'section' ({'delay': s, 'x_star': [12 numbers]}) is missing")
    if "delay" not in sec:
        raise ValueError("design key 'section.delay' is missing")
    delay = _matrix(sec["delay"], "section.delay", "number (s)")
    if delay.shape != () or float(delay) < 0.0:
        raise ValueError("design key 'section.delay' must be one number >= 0 (s)")
    if landing and float(delay) == 0.0:
        raise ValueError("design key 'section.landing' needs a delayed section (delay > 0)")
    if "x_star" not in sec:
        raise ValueError("design key 'section.x_star' is missing")
    raw = sec["x_star"]
    # one x+* for both legs, or one per physical stance leg (the detailed model's orbit is
    # period two: the measured robot's legs differ, Table 4.2)
    per_leg = raw if isinstance(raw, dict) else {"left": raw, "right": raw}
    x_star = {}
    for leg in ("left", "right"):
        if leg not in per_leg:
            raise ValueError(f"design key 'section.x_star.{leg}' is missing")
        x = _matrix(per_leg[leg], "section.x_star", f"list of {N_SECTION} numbers")
        if x.shape != (N_SECTION,):
            raise ValueError(f"design key 'section.x_star' must have {N_SECTION} numbers per "
                             f"leg, not shape {x.shape}")
        x_star[leg] = x
    return {"K": K, "T": T, "nu": nu, "delay": float(delay), "x_star": x_star,
            "inputs": inputs, "landing": landing}


def load_design(gain=None) -> dict:
    """A design dict from ``gain``: a dict (returned as is), a path to the design JSON, or None
    for the package's default file (an error that says how to make it if absent)."""
    if isinstance(gain, dict):
        return gain
    path = Path(gain) if gain is not None else DEFAULT_DESIGN
    if not path.is_file():
        if gain is None:
            raise FileNotFoundError(f"no outer-loop design at {DEFAULT_DESIGN}: make it with "
                                    f"`{MAKE_DESIGN}`, or give a gain file (--gain FILE)")
        raise FileNotFoundError(f"gain file not found: {path}")
    with open(path) as fh:
        return json.load(fh)


class OuterLoopWalking(RegularWalking):
    """rw with the event-based update u(k) = sat_nu(K T xi(k)) (module docstring).

    Explicit state: :attr:`last_u` (the update in force this step, v of the next section),
    :attr:`last_d` (the height-change estimate of the landing that began this step),
    :attr:`log` (one dict per section used: ``k``, ``xi`` (15), ``u`` (2), ``applied_in_step``),
    :attr:`applied` (the update in force in each step begun, index = step).
    """

    mode = "RW"

    def __init__(self, gait, design, **kw):
        super().__init__(gait, **kw)
        d = parse_design(design)
        self.K, self.projection, self.nu = d["K"], d["T"], d["nu"]
        self.delay, self.x_star = d["delay"], d["x_star"]
        self.inputs, self.landing = d["inputs"], d["landing"]
        self.robot = kw.get("params") if kw.get("params") is not None else MabelParams()
        self.params[O.K_SNAP_DELAY] = self.delay if self.delay > 0.0 else O.SNAP_OFF
        self.update_policy = self._policy
        self._clear()

    def _clear(self) -> None:
        self.last_u = np.zeros(N_INPUTS)
        self.last_d = 0.0
        self.log: list[dict] = []
        self.applied: list[np.ndarray] = []

    def outer_law(self, xi, w=None) -> np.ndarray:
        """u = clip(K T xi, -nu, nu) (rad), or clip(K [T xi; w], -nu, nu) with the landing's
        estimate w; the inputs K does not move are 0."""
        z = self.projection @ np.asarray(xi, float)
        if self.landing:
            z = np.append(z, float(w))
        u = np.zeros(N_INPUTS)
        nu = np.broadcast_to(self.nu, (N_INPUTS,))[self.inputs]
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
        super().reset(sensors)

    def _d_estimate(self, sensors) -> float:
        if sensors.step == 0:
            return 0.0  # the walk's first step: no landing began it
        return height_change_estimate(sensors.q, self.robot, sensors.stance)

    def _policy(self, sensors) -> np.ndarray:
        """``update_policy``: called by ``RegularWalking.start_of_step`` at every step's start
        (after the relabelling, before the detailed-model modifications)."""
        step = int(sensors.step)
        if self.delay == 0.0:
            # the section is this very reading; u(k) acts in step k (none in the first step)
            d = self._d_estimate(sensors)
            u = np.zeros(N_INPUTS)
            if step > 0:
                xi = self.xi_of(sensors.q, sensors.dq, self.last_u, d, sensors.stance)
                u = self.outer_law(xi)
                self.log.append({"k": step, "xi": xi, "u": u, "applied_in_step": step})
        else:
            snap = self.snapshot() if step > 0 else None
            # the landing that began this step: d of the next section, w(k) of this decision
            d = self._d_estimate(sensors)
            if snap is not None:
                # the section was read in the step that just ended, on the other leg
                previous = "right" if sensors.stance == "left" else "left"
                xi = self.xi_of(snap[0], snap[1], self.last_u, self.last_d, previous)
                u = self.outer_law(xi, d)
                entry = {"k": step - 1, "xi": xi, "u": u, "applied_in_step": step}
                if self.landing:
                    entry["w"] = d
                self.log.append(entry)
            else:
                u = np.zeros(N_INPUTS)  # no section read in the step before (or no step before)
            self.state[O.S_SNAP_TAKEN] = 0.0  # the new step's section is still to come
        self.last_u, self.last_d = u, d
        self.applied.append(u)
        return u


__all__ = ["OuterLoopWalking", "parse_design", "load_design", "DEFAULT_DESIGN", "DEFAULT_MAP",
           "MAKE_DESIGN", "shipped_design", "shipped_map"]
