"""The reflex designs' detailed protocol (``--protocol detailed`` of ``optimise_step_down``,
``optimise_step_up`` and ``optimise_recovery``): Theta^SD, Theta^SU and Theta^RC chosen where
they act, on the detailed model, over a set of scenarios, by one mechanism for all three.

Why. The design protocol (``theta_sd``, ``theta_su``, ``theta_rc``) gives each Theta one
scenario walked on the design model, and the two things that make the fsm fall on the courses
are what that model cannot show: the RC step after RL starts with the foot a centimetre from
the riser and its shin on it (Sec. 6.2.1 already takes RC's start from the detailed model, the
design model having no double support), and SU's leg extension, asked by (6.2), vaults the
robot off the compliant ground. Sec. 7.3 modifies every controller for the detailed model
before the experiments; this protocol is that step, done by the optimiser instead of by hand.

**The scenarios** (:func:`candidate_scenarios`, :func:`select_scenarios`), a stated rule:

* heights: SD drops of :data:`SD_DROPS`; SU rises of :data:`SU_RISES`; RC late trips over
  risers of :data:`RC_RISES`, each as the thesis's scenario a (a step: the foot lands on the
  top, t2a) and b (an obstacle :data:`THIN_WIDTH` wide, the foot lands on the ground beyond
  it, t2b);
* the phase at which rw's swing leg meets the riser: the riser at :data:`POSITIONS`, 0.80 to
  1.20 m by 4 cm (every even centimetre step of it, off the sweeps' 0.79-1.19 m odd-centimetre
  grid of ``studies.blind_steps``), the robot starting at the gait's detailed start;
* kept: the positions at which the machine enters the reflex from rw (SD or SU the first
  mode after RW at an impact; RC after RL, a late trip), which do not depend on the Theta
  being designed (the steps before it are walked by the other modes); of those, at most
  :data:`PER_HEIGHT` per height and shape, evenly spread over the kept positions.

``terrain.COURSES`` and the sweeps' positions are never used for choosing.

**A candidate's walk** (:func:`scenario_walk`): the whole fsm (``controllers.fsm``, detailed
model, the law and modifications of ``make_controller(..., model="detailed")``), its mode
walking the candidate and the other reflexes the Thetas of :func:`base_thetas`, from the
gait's detailed start, until the reflex step (step k, the first walked in the mode) and the
step after it are complete (the courses judge a reflex by what follows it). The fsm's
schedule of that Theta is the one it will walk it with (``fsm.SCHEDULE_FULL``): full from the
smallest height of the set.

**The figures of one scenario** (:func:`scenario_figures`), over the samples of step k,
[t1, t2], t2 the touchdown that ends it:

* (5.9) J = max q_T - min q_T (rad);
* (5.10) p_2^h(t2) > 0: the swing toe ahead of the stance toe at the last sample of the step;
* (5.11)-(5.12), **substitute**: on the detailed model the toe's contact is compliant and the
  toe bounces at every landing (F_n falls to 0 for milliseconds in nominal walking, for
  25 ms after a 10 cm drop), so (5.11) max |F_t/F_n| < mu_s and (5.12) min F_n > C are asked
  of the forces averaged over :data:`FORCE_WINDOW` (20 ms, two bounce periods), in single
  support (from the first sample at which the trailing toe is off the ground to the
  touchdown that ends the step) after the landing's transient: the samples before the toe
  first stays pressed for a whole window, at most :data:`TRANSIENT_MAX` (the design
  protocol's transient rule, ``reflexes.surface``, in the detailed model's terms). A vault
  (the stance toe off the ground for longer than the window) fails (5.12), its margin
  lowered by C per window of the longest unloaded stretch (``unloaded_s``), so the optimiser
  sees a shorter vault as nearer;
* (5.13) s(t2) > 1 - delta, s unclipped at the last sample of the step (for RC scenario b
  only, as the thesis asks it of t2b);
* (5.14) max |dq_T| < gamma over the step;
* (6.2), SU: q_LS_st(t2) < 5 deg;
* (6.7)-(6.8), RC: |dq_T(t2)| < 115 deg/s, q_T(t2) > -10 deg; (6.9), RC scenario a:
  dq_T(t2a) <= 0;
* ours, ``completed``: the reflex step and the step after it complete; a walk that falls has
  the margin -(1 - t/:data:`SURVIVAL_HORIZON`), t the time from t1 to the fall, so the
  optimiser sees how far it got.

The settings (mu_s, C, delta, gamma) are each reflex's thesis values (Secs. 5.2.3, 6.1,
6.2.1).

**Objective and constraints over the set.** The objective is the mean J over the scenarios:
the machine meets each of them, and a worst-case J would be decided by one scenario and be
non-smooth where two trade places; the constraints are the worst case, each scenario's margin
a constraint of its own for COBYLA (``reflexes.detailed_search``), and the stored report
gives each constraint's smallest margin over the set and every scenario's margins.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from robustwalk import layout as L
from robustwalk.bezier import theta_of
from robustwalk.controllers.fsm_logic import Mode

# --- the scenario rule ----------------------------------------------------------------------
#: m: riser positions (the robot starts with its stance toe at x = 0)
POSITIONS = tuple(round(0.80 + 0.04 * i, 2) for i in range(11))
SD_DROPS = (0.10, 0.15, 0.20, 0.25)  # m
SU_RISES = (0.08, 0.10, 0.125)  # m
RC_RISES = (0.08, 0.10, 0.125)  # m
#: m: the thin obstacle of RC's scenario b ("an obstacle with a very small width")
THIN_WIDTH = 0.03
#: the most positions kept per height and shape
PER_HEIGHT = {Mode.SD: 3, Mode.SU: 3, Mode.RC: 2}
#: steps a selection walk is given to reach the reflex
SELECTION_STEPS = 7

# --- the figures ----------------------------------------------------------------------------
#: s: the averaging window of (5.11)-(5.12) (module docstring)
FORCE_WINDOW = 0.020
#: s: the longest landing transient (the toe's bounce) not held to (5.11)-(5.12)
TRANSIENT_MAX = 0.100
#: s: the time from t1 a walk must last to score ``completed`` = 0 when it falls (two steps)
SURVIVAL_HORIZON = 0.8
#: the smallest margin of ``completed`` a fall has (a late fall is still a fall)
FALL_MARGIN_MIN = 0.05
#: the friction figure of a window whose mean F_n <= 0
RATIO_CAP = 10.0
#: the margin of a constraint that a scenario does not ask (RC's (5.13) on a, (6.9) on b)
NOT_ASKED = 10.0


@dataclass(frozen=True)
class Scenario:
    """One terrain of a reflex's set: a riser ``height`` (m; < 0 a drop) at ``riser_x`` (m),
    ``width`` (m) the obstacle's (None: a step, the tread continuing)."""

    height: float
    riser_x: float
    width: float | None = None
    reflex_step: int | None = None  # the step the machine enters the reflex in (selection)

    @property
    def shape(self) -> str:
        """RC's scenario letter: "a" (a step) or "b" (a thin obstacle)."""
        return "a" if self.width is None else "b"

    @property
    def label(self) -> str:
        kind = "drop" if self.height < 0 else "rise"
        what = f"{kind} {abs(self.height) * 100:g} cm at {self.riser_x:.2f} m"
        return what if self.width is None else f"{what}, {self.width * 100:g} cm wide"

    def terrain(self):
        from robustwalk.terrain import from_profile

        pts = [{"x": 0.0, "h": 0.0}, {"x": self.riser_x, "h": self.height}]
        if self.width is not None:
            pts.append({"x": round(self.riser_x + self.width, 6), "h": 0.0})
        return from_profile(pts)

    def to_dict(self) -> dict:
        return {"height": self.height, "riser_x": self.riser_x, "width": self.width,
                "reflex_step": self.reflex_step, "label": self.label}

    @classmethod
    def from_dict(cls, d: dict) -> "Scenario":
        return cls(d["height"], d["riser_x"], d["width"], d["reflex_step"])


def candidate_scenarios(reflex: str) -> list[Scenario]:
    """Every scenario of the rule for ``reflex`` (module docstring), before selection."""
    if reflex == Mode.SD:
        return [Scenario(-h, x) for h in SD_DROPS for x in POSITIONS]
    if reflex == Mode.SU:
        return [Scenario(h, x) for h in SU_RISES for x in POSITIONS]
    if reflex == Mode.RC:
        return [Scenario(h, x, w) for h in RC_RISES for w in (None, THIN_WIDTH)
                for x in POSITIONS]
    raise ValueError(f"no detailed protocol for {reflex!r}: SD, SU or RC")


def entered_at(step_modes, reflex: str) -> int | None:
    """The step the machine enters ``reflex`` in, if it does so from rw (SD, SU: the first
    step mode after RW; RC: after RL, which is not a step mode, so also the first); None
    otherwise."""
    first = next((k for k, m in enumerate(step_modes) if m != Mode.RW), None)
    if first is None or step_modes[first] != reflex:
        return None
    return first


# --- the designs ------------------------------------------------------------------------------
@dataclass(frozen=True)
class ReflexDesign:
    """What differs between the three detailed designs."""

    reflex: str
    mu_s: float
    c_min: float  # N
    delta: float
    gamma_qt: float  # rad/s
    rhobeg_scale: tuple
    extra: tuple = field(default_factory=tuple)  # the reflex's own constraint rows

    def theta_class(self):
        from robustwalk.controllers.recovery import ThetaRC
        from robustwalk.controllers.step_down import ThetaSD
        from robustwalk.controllers.step_up import ThetaSU

        return {Mode.SD: ThetaSD, Mode.SU: ThetaSU, Mode.RC: ThetaRC}[self.reflex]

    def constraints(self) -> tuple:
        """Rows (name, equation, margin of one scenario's figures, unit COBYLA sees)."""
        return (
            ("swing_toe_ahead", "(5.10)", lambda f: f["p2h_t2"], 0.1),
            ("friction", "(5.11)*", lambda f: self.mu_s - f["max_friction_ratio"], 0.1),
            ("normal_force", "(5.12)*", lambda f: f["min_normal_force"] - self.c_min
             - self.c_min * f["unloaded_s"] / FORCE_WINDOW, 100.0),
            ("no_premature_impact", "(5.13)",
             lambda f: (f["s_t2"] - (1.0 - self.delta)) if f["asks_s_t2"] else NOT_ASKED, 0.05),
            ("torso_rate", "(5.14)", lambda f: self.gamma_qt - f["max_torso_rate"], 1.0),
        ) + tuple(self.extra) + (
            ("completed", "ours", lambda f: f["completed_margin"], 1.0),
        )


_QLS_END = math.radians(5.0)
DESIGNS = {
    Mode.SD: ReflexDesign(Mode.SD, 0.5, 200.0, 0.05, math.radians(250.0),
                          (0.1, 0.1, 0.1, 0.1, 0.5, 0.05, 0.5)),
    Mode.SU: ReflexDesign(Mode.SU, 0.5, 200.0, 0.07, math.radians(180.0), (0.5, 0.05, 0.5),
                          (("stance_leg_shape_end", "(6.2)",
                            lambda f: _QLS_END - f["qLS_st_t2"], math.radians(5.0)),)),
    Mode.RC: ReflexDesign(Mode.RC, 0.6, 300.0, 0.1, math.radians(240.0),
                          (0.1, 0.1, 0.1, 0.1, 0.1, 0.5, 0.05, 0.5),
                          (("torso_rate_t2", "(6.7)",
                            lambda f: math.radians(115.0) - abs(f["dqT_t2"]), 1.0),
                           ("torso_angle_t2", "(6.8)",
                            lambda f: f["qT_t2"] - math.radians(-10.0), 0.1),
                           ("torso_pitching_forward_t2a", "(6.9)",
                            lambda f: -f["dqT_t2"] if f["shape"] == "a" else NOT_ASKED,
                            1.0))),
}


def design_of(reflex: str) -> ReflexDesign:
    if reflex not in DESIGNS:
        raise ValueError(f"no detailed protocol for {reflex!r}: SD, SU or RC")
    return DESIGNS[reflex]


#: the order the three are designed in: RC's scenario a ends on a rise, so RC's walks meet SU
ORDER = (Mode.SD, Mode.SU, Mode.RC)


def paths() -> dict:
    """Mode -> the detailed optimum's package data path."""
    from robustwalk.controllers import recovery, step_down, step_up

    return {Mode.SD: step_down.STEP_DOWN_DETAILED_PATH, Mode.SU: step_up.STEP_UP_DETAILED_PATH,
            Mode.RC: recovery.RECOVERY_DETAILED_PATH}


def load_theta(reflex: str, path=None):
    """``reflex``'s stored Theta: the design protocol's, or the file ``path``."""
    from robustwalk.controllers import recovery, step_down, step_up

    return {Mode.SD: step_down, Mode.SU: step_up, Mode.RC: recovery}[reflex].load_theta(path)


def base_thetas() -> dict:
    """The Thetas the other modes walk in a design's scenario walks: each reflex's detailed
    optimum where it is stored, else its design-protocol optimum (``which`` says which)."""
    out, which = {}, {}
    for mode, path in paths().items():
        detailed = Path(path).is_file()
        out[mode] = load_theta(mode, path if detailed else None)
        which[mode] = "detailed" if detailed else "design"
    return {"thetas": out, "which": which}


def scenario_machine(gait, reflex: str, theta, base: dict, sensing: str = "exact"):
    """The fsm on the detailed model whose ``reflex`` walks ``theta`` and whose other reflexes
    walk ``base`` (mode -> Theta), with the detailed set's schedules (``fsm.SCHEDULE_FULL``)."""
    from robustwalk.controllers import fsm as F
    from robustwalk.controllers.recovery import Recovery
    from robustwalk.controllers.registry import make_controller
    from robustwalk.controllers.regular import GAMMA_VC_DETAILED, RegularWalking
    from robustwalk.controllers.step_down import StepDown
    from robustwalk.controllers.step_up import StepUp

    kw = dict(law="pd", gamma_vc=GAMMA_VC_DETAILED, detailed_mods=True, sensing=sensing)
    th = dict(base)
    th[reflex] = theta
    ctrls = {Mode.RW: RegularWalking(gait, **kw), Mode.SD: StepDown(gait, th[Mode.SD], **kw),
             Mode.SU: StepUp(gait, th[Mode.SU], **kw), Mode.RC: Recovery(gait, th[Mode.RC], **kw)}
    full = F.SCHEDULE_FULL["detailed"]
    return make_controller("fsm", gait, model="detailed", sensing=sensing,
                           step_controllers=ctrls, sd_design_drop=full[Mode.SD],
                           sd_schedule_from=F.SCHEDULE_FROM["detailed"],
                           su_design_rise=full[Mode.SU])


def scenario_walk(gait, reflex: str, theta, base: dict, scenario: Scenario, steps: int,
                  factor: int = 1):
    """The scenario's walk (module docstring), ``steps`` steps, the integration step divided
    by ``factor``; the trajectory."""
    from robustwalk.walkspec import WalkSpec, run_walk

    def machine(g, **_kw):
        return scenario_machine(g, reflex, theta, base)

    return run_walk(WalkSpec(model="detailed", controller=machine, terrain=scenario.terrain(),
                             steps=steps, refine=factor)).trajectory


def _window_mean(x: np.ndarray, n: int) -> np.ndarray:
    if len(x) <= n:
        return np.array([x.mean()]) if len(x) else np.array([0.0])
    c = np.cumsum(np.r_[0.0, x])
    return (c[n:] - c[:-n]) / n


def _longest_run(mask: np.ndarray) -> int:
    """The longest run of True in ``mask``."""
    best = run = 0
    for m in mask:
        run = run + 1 if m else 0
        best = max(best, run)
    return best


def _settled(fn: np.ndarray, w: int, most: int) -> int:
    """The landing transient's length (samples): up to the first run of ``w`` samples with
    F_n > 0, at most ``most``."""
    pressed = np.r_[fn > 0.0, False]
    run = 0
    for i, p in enumerate(pressed[:-1]):
        run = run + 1 if p else 0
        if run >= w:
            return min(i + 1 - w, most)
    return min(len(fn), most)


def _packed(stance: str):
    from robustwalk.simulator import DetailedModel

    return L.pack(DetailedModel().params, first=stance)


def scenario_figures(gait, tr, k: int, scenario: Scenario, reflex: str) -> dict:
    """The figures of the module docstring on step ``k`` of the detailed trajectory ``tr`` of
    ``reflex``'s ``scenario``."""
    from robustwalk.kinematics import toe_position

    n = len(tr.t) - 1
    sel = np.flatnonzero(tr.step[:n] == k)
    if not len(sel):
        raise ValueError(f"the walk has no samples in step {k}")
    t1 = float(tr.t[sel[0]])
    completed = tr.steps >= k + 2
    survived = float(tr.t[-1]) - t1
    last = sel[-1]
    qT, dqT = tr.q[sel, L.TORSO], tr.dq[sel, L.TORSO]
    # single support: the trailing toe off the ground, up to the touchdown that ends the step
    off = np.flatnonzero(tr.grf[sel, 3] <= 0.0)
    t_end = tr.step_start_times[k + 1] if k + 1 < len(tr.step_start_times) else math.inf
    tds = [e["t"] for e in tr.events if e["kind"] == "touchdown" and t1 <= e["t"] <= t_end]
    t_td = max(tds) if (tds and k + 1 < len(tr.step_start_times)) else float(tr.t[last]) + 1.0
    single = sel[off[0]:] if len(off) else sel[:0]
    single = single[tr.t[single] < t_td]
    w = max(1, int(round(FORCE_WINDOW / (tr.t[1] - tr.t[0])))) if len(tr.t) > 1 else 1
    settle = _settled(tr.grf[single, 1], w, int(round(TRANSIENT_MAX / FORCE_WINDOW)) * w)
    single = single[settle:]
    if len(single):
        fn = _window_mean(tr.grf[single, 1], w)
        ft = _window_mean(tr.grf[single, 0], w)
        ratio = np.where(fn > 0.0, np.abs(ft) / np.where(fn > 0.0, fn, 1.0), RATIO_CAP)
        min_fn, max_ratio = float(fn.min()), float(min(ratio.max(), RATIO_CAP))
        unloaded = _longest_run(fn <= 0.0) * (tr.t[1] - tr.t[0])
    else:
        min_fn, max_ratio = 0.0, RATIO_CAP
        unloaded = FORCE_WINDOW
    stance = "left" if int(tr.stance[last]) == 0 else "right"
    P = _packed(stance)
    q_last = np.ascontiguousarray(tr.q[last])
    p2h = float(toe_position(q_last, P, 1)[0] - toe_position(q_last, P, 0)[0])
    th = theta_of(tr.q[last, L.LA], tr.q[last, L.TORSO])
    s_t2 = (th - gait.theta_plus) / (gait.theta_minus - gait.theta_plus)
    return {"J_rad": float(qT.max() - qT.min()),
            "torso_p2p_deg": math.degrees(float(qT.max() - qT.min())),
            "max_friction_ratio": max_ratio, "min_normal_force": min_fn,
            "unloaded_s": float(unloaded),
            "max_torso_rate": float(np.abs(dqT).max()),
            "max_torso_rate_deg_s": math.degrees(float(np.abs(dqT).max())),
            "s_t2": float(s_t2), "asks_s_t2": reflex != Mode.RC or scenario.shape == "b",
            "p2h_t2": p2h,
            "qLS_st_t2": float(tr.q[last, L.LS]), "qT_t2": float(tr.q[last, L.TORSO]),
            "dqT_t2": float(tr.dq[last, L.TORSO]), "shape": scenario.shape,
            "completed": bool(completed),
            "completed_margin": 0.0 if completed else
            -max(FALL_MARGIN_MIN, 1.0 - min(survived, SURVIVAL_HORIZON) / SURVIVAL_HORIZON),
            "survived_s": survived, "duration": float(tr.t[last]) - t1,
            "single_support_samples": int(len(single)),
            "outcome": str(tr.outcome), "failure": None if tr.failure is None
            else str(tr.failure), "modes": [str(m) for m in tr.mode_sequence]}


# --- the set: selection, evaluation -----------------------------------------------------------
def _entered(gait, reflex: str, base: dict, scenario: Scenario) -> Scenario | None:
    tr = scenario_walk(gait, reflex, base[reflex], base, scenario, SELECTION_STEPS)
    k = entered_at(tr.step_modes[:tr.steps + 1], reflex)
    return None if k is None else Scenario(scenario.height, scenario.riser_x, scenario.width, k)


def spread(items: list, n: int) -> list:
    """At most ``n`` of ``items``, evenly spread (the first and the last kept)."""
    if len(items) <= n:
        return list(items)
    idx = np.unique(np.round(np.linspace(0, len(items) - 1, n)).astype(int))
    return [items[i] for i in idx]


def select_scenarios(gait, reflex: str, base: dict, jobs: int = 1) -> list[Scenario]:
    """The scenario set of ``reflex`` by the rule (module docstring): the candidates the
    machine enters the reflex in from rw, at most :data:`PER_HEIGHT` per height and shape."""
    from joblib import Parallel, delayed

    cands = candidate_scenarios(reflex)
    kept = Parallel(n_jobs=jobs)(delayed(_entered)(gait, reflex, base, c) for c in cands)
    out = []
    for h, w in dict.fromkeys((c.height, c.width) for c in cands):
        group = [s for s in kept if s is not None and s.height == h and s.width == w]
        out += spread(group, PER_HEIGHT[reflex])
    return out


def _scenario_figures(gait, reflex, theta, base, scenario, factor=1) -> dict:
    tr = scenario_walk(gait, reflex, theta, base, scenario, scenario.reflex_step + 2, factor)
    return scenario_figures(gait, tr, scenario.reflex_step, scenario, reflex)


def set_figures(gait, reflex: str, theta, base: dict, scenarios, jobs: int = 1,
                factor: int = 1, parallel=None) -> dict:
    """Every scenario walked with ``theta``: the mean J (the objective) and each scenario's
    figures and margins, in the scenarios' order."""
    from joblib import Parallel, delayed

    par = parallel if parallel is not None else Parallel(n_jobs=jobs)
    figs = par(delayed(_scenario_figures)(gait, reflex, theta, base, s, factor)
               for s in scenarios)
    rows = design_of(reflex).constraints()
    for f in figs:
        f["margins"] = {name: float(m(f)) for name, _eq, m, _u in rows}
    j = float(np.mean([f["J_rad"] for f in figs]))
    return {"J_rad": j, "torso_p2p_deg": math.degrees(j),
            "worst_torso_p2p_deg": max(f["torso_p2p_deg"] for f in figs),
            "completed": sum(f["completed"] for f in figs), "scenarios": figs}


def set_constraints(reflex: str) -> tuple:
    """The stored report's rows: each constraint's smallest margin over the set."""
    return tuple((name, eq, (lambda f, n=name: min(s["margins"][n] for s in f["scenarios"])),
                  unit) for name, eq, _m, unit in design_of(reflex).constraints())


def scaled_set_margins(reflex: str):
    """COBYLA's constraints: every scenario's margins (those it asks), each in its unit."""
    rows = design_of(reflex).constraints()

    def scaled(fig: dict) -> np.ndarray:
        return np.array([s["margins"][name] / unit for s in fig["scenarios"]
                         for name, _eq, _m, unit in rows])
    return scaled


def settings(reflex: str, base_which: dict) -> dict:
    """The stored file's ``settings``: the rule, the figures' settings, the other reflexes' sets."""
    d = design_of(reflex)
    return {"model": "detailed", "protocol": "detailed", "mu_s": d.mu_s, "C": d.c_min,
            "delta": d.delta, "gamma_qT_deg_s": math.degrees(d.gamma_qt),
            "force_window_s": FORCE_WINDOW, "survival_horizon_s": SURVIVAL_HORIZON,
            "positions_m": list(POSITIONS), "per_height": PER_HEIGHT[reflex],
            "heights_m": list({Mode.SD: SD_DROPS, Mode.SU: SU_RISES, Mode.RC: RC_RISES}[reflex]),
            "thin_width_m": THIN_WIDTH if reflex == Mode.RC else None,
            "objective": "mean J (5.9) over the scenarios",
            "constraints": "worst case over the scenarios; (5.11)-(5.12) on "
                           f"{FORCE_WINDOW * 1e3:g} ms means in single support",
            "other_reflexes": {str(k): v for k, v in base_which.items() if k != reflex},
            "law": "pd (5.6), gamma_vc (E.1), the 7.3 modifications (make_controller)"}
