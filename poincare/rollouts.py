"""Two-step rollouts for the regression of the Poincare map (App. H.2.3, (H.8)-(H.11)).

**The state** (H.11): xi(k) = (x+(k) - x+*, v(k), d(k)) with v(k) = u(k-1), the update of the
step before, and d(k) = w(k-1), that step's ground-height change. x+(k) is built from what the
robot's encoders see (:data:`SECTION_INDICES`): the relabelled link angles q_LA_st, q_LA_sw,
the leg-shape motors q_mLS_st, q_mLS_sw, the stance leg shape q_LS_st (the knee encoder), the
torso q_T (the boom), and their rates: the design model's six coordinates (3.1) with its
spring pulley q_Bsp_st, which no encoder reads, replaced by q_LS_st, from which the robot
infers it. Cable stretch (q_mLA against q_LA) and the ground's deflection (the hip height
under a sunk toe) are seen by no sensor and are left out, so the same state can be read on
the robot. The hip's horizontal rate (the boom encoder) is not added: with the stance toe on
the ground it follows from the link angles and rates above (to the ground's small give).

**The section instant.** x+(k) is the controller's reading ``delay`` s after step k begins
(the first 1 ms sample at or after it; ``delay = 0``: the reading at the relabelling (3.17),
or the design model's post-impact state (3.11)). At the relabelling the detailed model's rates
still ring with the touchdown; a reading later in the step is a smoother function of the step
before (docs/outer_loop.md).

**The output** (H.10): eta(k) = dtheta + dq_T / 2 of the same reading, theta = pi - q_LA_st -
q_T (5.5), so eta = -dq_LA_st - dq_T / 2.

**The step speed** of the step u(k) acts in (step k with delay 0, step k + 1 with a delay):
the hip's horizontal travel over that step divided by its duration, recorded with each rollout
(``speed_u``), so that an output row can weigh it (:mod:`poincare.regression`): u(k) moves it
directly (a D term). At delay 0 that step is the rollout's second and always walked; with a
delay it is the third, and the rollout walks it to its end (three steps, not two and the
delay) only when asked to (``speed=True``; otherwise ``speed_u`` is None).

**x+*** is the orbit's section reading for each stance leg (:func:`nominal_sections`): the
measured robot is asymmetric, so the detailed model's orbit is period two; xi subtracts the
x+* of the leg in stance at that section.

**Causality at a delayed section.** With ``delay`` > 0 the outer loop reads x+(k) inside step
k, after that step's update was set (the update law sets u at a step's start and holds it,
App. H.2.2): u(k), computed from xi(k), first acts in step k + 1, and v(k) = u(k-1) is the
update in force between sections k and k+1 (:func:`step_updates`). So xi(k+1) is a function
of xi(k), u(k) and w(k) alone, the form (H.8) needs; applying u(k) at step k's start, before
x+(k) is read, would not be (tested). With delay 0 it is the thesis's: u(k) acts in step k.

**A rollout** (H.8)-(H.9): from the gait's start (``gait.start``) a first step (delay 0: with
the update v; delay > 0: with a random earlier update u(k-2)) onto a tread d higher (d in W =
[-lambda, lambda]) puts the robot in a physically consistent xi(k); the next step (delay 0:
update u(k); delay > 0: v, and u(k) from the third step's start to its section) onto a tread
w(k) higher gives x+(k+1) and y(k) = eta(k+1). u, v (and u(k-2)) are uniform in the box
|alpha_i| <= ``u_box`` (rad), d and w uniform in [-lambda, lambda] with the rollouts' own lambda
(:data:`ROLLOUT_LAMBDA`), and the start is the gait's fixed point perturbed in
+/- ``perturbation`` * :data:`START_SCALES` (design coordinates, mapped by (3.28)). Risers stand
half a nominal step length
ahead of each step's nominal stance toe (as ``gait.robustness.height_change_walk``), so every
landing is on the tread meant for it; d and w are recorded as walked, from the touchdown's toe
positions. The updates are applied through ``RegularWalking.update_policy``, indexed by the
step.

``model="design"`` is the fast alternative: rigid impacts (3.11), no cable stretch, no ground
compliance and no friction dynamics, so it cannot represent touchdown bounce, stance-toe slip
or the transmission's ringing; its falls are the design model's (unloading, friction limit,
scuff), and its xi differs from the detailed model's by the orbit offset.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import os
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from robustwalk.cache import cache_root, source_hash
from robustwalk.controllers.registry import make_controller
from robustwalk.controllers.outer_section import (N_SECTION, N_STATE,  # noqa: F401
                                                  SECTION_INDICES, SECTION_NAMES, eta_of,
                                                  section_state)
from robustwalk.gait import GAIT_PATH, load_gait
from robustwalk.gait.section import StepFailed
from robustwalk.gait.start import design_start, detailed_start
from robustwalk.simulator import FAILURES, DesignModel, DetailedModel, simulate
from robustwalk.terrain import from_profile
from robustwalk.models import ModelName, MODELS
from robustwalk.simulator.outcomes import Outcome

#: where the rollouts are cached unless told otherwise (this environment variable, then the
#: ``rollouts`` directory of ``robustwalk.cache.cache_root()``: ~/.cache/robustwalk/rollouts)
CACHE_ENV = "ROBUSTWALK_ROLLOUT_CACHE"
#: the section of the outer-loop design (s into the step), one owner for every layer (the
#: rollouts', the variants' and the studies' sections default to it): held-out R^2 of eta(k+1)
#: rises with the delay (docs/outer_loop.md), and of the variants walked paired with rw on
#: training terrains the one with the section 0.2 s in failed least ("Variants")
DESIGN_DELAY = 0.2
#: the default u box (rad): |alpha_i| <= this
DEFAULT_U_BOX = 0.05
#: the rollouts' height range (m): d, w uniform in [-this, this]. Not the design's W (0.05 m):
#: eta(k+1) is a smooth but curved function of w, and a straight line through it over
#: +/-5 cm explains at most 0.89-0.90 of its variance at any section (design model too),
#: over +/-2 cm 0.97-0.99 (docs/outer_loop.md); the map is a linearisation, so it is fitted
#: where it is linear, and its error over W is reported beside it
ROLLOUT_LAMBDA = 0.02
#: the design's W = [-this, this] (m, App. H.2.1): the ground-height change per step the
#: H-infinity design is told about (sigma_w = this / sqrt(3)); not the rollouts' range above
DESIGN_LAMBDA = 0.05
#: the half-widths of the start's perturbation, in the design coordinates (3.1) of the
#: gait's fixed point (q_LA_st, q_mLS_st, q_Bsp_st, q_LA_sw, q_mLS_sw, q_T, then rates):
#: 0.01 rad on links, 0.3 motor rad (0.0095 rad of leg shape) on the leg-shape motors, 0.1
#: rad/s and 3 motor rad/s on the rates. q_Bsp_st sits on its hard stop on the orbit, and is
#: not moved. Without it every x+(k) is a function of the first step's few draws, the data
#: excite x+ in a handful of directions, and the fitted A is unstable in the others
START_SCALES = np.array([0.01, 0.3, 0.0, 0.01, 0.3, 0.01, 0.1, 3.0, 0.0, 0.1, 3.0, 0.1])
#: the default multiplier of START_SCALES: the start is the fixed point plus a uniform draw
#: in +/- perturbation * START_SCALES
DEFAULT_PERTURBATION = 1.0
#: the cause recorded for a rollout that walked but has no section reading of its second step
SECTION_MISSED = "section_missed"
#: the cause recorded for a perturbed start the detailed model could not be put in (its
#: swing toe would not lift off the ground, ``gait.start.detailed_start``)
START_FAILED = "start_failed"


@dataclass
class Rollout:
    """One two-step rollout: the draws, and what it gave (x+ None if it fell)."""

    v: np.ndarray  # (2,) u(k-1), rad
    d: float  # m, w(k-1) as walked
    u: np.ndarray  # (2,) u(k), rad
    w: float  # m, w(k) as walked
    x_plus: np.ndarray | None  # (12,) section reading at step k
    x_next: np.ndarray | None  # (12,) at step k+1
    eta_next: float | None  # y(k) = eta(k+1)
    failure: str | None = None  # the simulator's cause, None if it walked both steps
    stances: tuple = (1, 0)  # the stance leg (0 left, 1 right) at sections k and k+1
    speed_u: float | None = None  # m/s, the hip's mean speed over the step u(k) acts in


@dataclass
class Dataset:
    """Rollouts that walked, as arrays (H.12); those that fell, by index and cause."""

    xi_k: np.ndarray  # (n, N_STATE)
    u_k: np.ndarray  # (n, 2)
    w_k: np.ndarray  # (n,)
    xi_next: np.ndarray  # (n, N_STATE)
    eta_next: np.ndarray  # (n,)
    x_star: np.ndarray  # (2, N_SECTION): x+* with the left leg in stance, then the right
    index: np.ndarray  # (n,) each row's rollout index (its seed is spawn(count)[index])
    #: (n, 2) the stance leg (0 left, 1 right) at sections k and k+1 (None: not recorded)
    stances: np.ndarray | None = None
    #: (n,) m/s, the hip's mean speed over the step u(k) acts in (None: not recorded)
    speed_u: np.ndarray | None = None
    fell: dict = field(default_factory=dict)  # cause -> count
    fallen: list = field(default_factory=list)  # [rollout index, cause] of each that fell
    key: str = ""

    #: the fields stored as arrays in the cache file
    ARRAYS = ("xi_k", "u_k", "w_k", "xi_next", "eta_next", "x_star", "index", "stances",
              "speed_u")

    @property
    def n_fell(self) -> int:
        return int(sum(self.fell.values()))


@functools.lru_cache(maxsize=None)
def stored_gait():
    return load_gait()


@functools.lru_cache(maxsize=None)
def _detailed_start():
    # the rollout terrain is level at 0 under the start's stance toe: one start serves all
    return detailed_start(stored_gait())[0]


def start_state(model: str, offset=None):
    """The rollout's start: the gait's fixed point plus ``offset`` (12 design coordinates,
    None: none) on the design model, or the detailed state (3.28) made from it
    (``gait.start.detailed_start``, which raises ``StepFailed`` if the swing toe cannot lift)."""
    gait = stored_gait()
    if offset is not None and np.any(offset):
        gait = dataclasses.replace(
            gait, fixed_point=(np.asarray(gait.fixed_point, float) + offset).tolist())
    elif model == ModelName.DETAILED:
        return _detailed_start()
    return design_start(gait) if model == ModelName.DESIGN else detailed_start(gait)[0]


def rollout_terrain(d: float, w: float):
    """Flat treads at 0, d and d + w, risers half a nominal step length ahead of the nominal
    stance toes of steps 0 and 1 (stance toe at x = 0 at the start)."""
    half = 0.5 * float(stored_gait().figures["step_length"])
    return from_profile([{"x": -10.0, "h": 0.0}, {"x": half, "h": float(d)},
                         {"x": 3.0 * half, "h": float(d) + float(w)}])


def section_reading(tr, k: int, delay: float):
    """(q, dq) of step k's section reading, or None if the run ended before it."""
    if k >= len(tr.step_start_times):
        return None
    if delay == 0.0:
        s = tr.step_start_readings[k]
        return s.q, s.dq
    i = int(np.searchsorted(tr.t, tr.step_start_times[k] + delay - 1e-9))
    if i >= len(tr.t) or tr.step[i] != k:
        return None
    return tr.q[i], tr.dq[i]


def _walked_height_changes(tr, terrain) -> list[float]:
    """The height change of each completed step, landing tread minus stance tread: from the
    last touchdown before each relabelling (detailed model) or from the impacts' new stance
    toes (design model, whose first stance toe is at x = 0)."""
    out = []
    if tr.model == ModelName.DESIGN:
        toes = [0.0] + [e["anchor"][0] for e in tr.events_of("impact")]
        return [float(terrain.height(b) - terrain.height(a)) for a, b in zip(toes, toes[1:])]
    landings = tr.events_of("touchdown")
    for t_start in tr.step_start_times[1:]:
        e = [e for e in landings if e["t"] <= t_start + 1e-12][-1]
        out.append(float(terrain.height(e["swing_toe_x"]) - terrain.height(e["stance_toe_x"])))
    return out


def step_updates(v, u, earlier, delay: float) -> tuple:
    """The update in force in each of a rollout's steps (0, 1, 2), causal for the section
    ``delay``: with delay 0 u(k) is decided at step k's start, so step 0 (ending at section k)
    has v and steps 1 (and 2) u; with delay > 0 u(k) is decided at the section, inside step k,
    and first acts in step k + 1, so step 0 has ``earlier`` (u(k-2)), step 1 v, step 2 u."""
    v, u = np.asarray(v, float), np.asarray(u, float)
    if delay == 0.0:
        return (v, u, u)
    return (np.zeros(2) if earlier is None else np.asarray(earlier, float), v, u)


def simulate_rollout(v, d, u, w, *, model: str = "detailed", delay: float = DESIGN_DELAY,
                     earlier=None, offset=None, speed: bool = False,
                     integrator: str | None = None):
    """Walk one rollout with the given draws (``earlier``: u(k-2), used when delay > 0,
    default 0; ``offset``: the start's perturbation, :func:`start_state`; ``speed``: walk the
    step u(k) acts in to its end; ``integrator``: the detailed model's, None the default);
    returns (trajectory, terrain)."""
    from robustwalk.simulator import SimOptions

    gait = stored_gait()
    if model not in MODELS:
        raise ValueError(f"model must be one of {', '.join(MODELS)}, not {model!r}")
    sim_model = DetailedModel() if model == ModelName.DETAILED else DesignModel()
    state = start_state(model, offset)
    terrain = rollout_terrain(d, w)
    ctrl = make_controller("rw", gait, model=model)
    updates = step_updates(v, u, earlier, delay)
    options = SimOptions().with_integrator(integrator)
    # step-indexed, set at each step's start and held (App. H.2.2)
    ctrl.update_policy = lambda sensors: updates[min(sensors.step, 2)]
    if delay > 0.0 and speed:
        # the step u(k) acts in, step 2, walked to its end for its speed
        tr = simulate(sim_model, ctrl, state, terrain=terrain, steps=3, options=options)
    else:
        tr = simulate(sim_model, ctrl, state, terrain=terrain, steps=2, after_last_step=delay,
                      options=options)
    return tr, terrain


def acting_step(delay: float) -> int:
    """The rollout step u(k) acts in (its first): 1 at delay 0, 2 with a delay."""
    return 1 if delay == 0.0 else 2


def step_speed(tr, k: int) -> float | None:
    """The hip's mean horizontal speed over step k (m/s), None if step k did not end."""
    from robustwalk import layout as L

    if k + 1 >= len(tr.step_start_times):
        return None
    t0, t1 = float(tr.step_start_times[k]), float(tr.step_start_times[k + 1])
    hip_x = tr.q[:, L.HIP_X]
    return float((np.interp(t1, tr.t, hip_x) - np.interp(t0, tr.t, hip_x)) / (t1 - t0))


def rollout(seed, *, model: str = "detailed", rollout_lambda: float = ROLLOUT_LAMBDA,
            u_box: float = DEFAULT_U_BOX, delay: float = DESIGN_DELAY,
            perturbation: float = DEFAULT_PERTURBATION, speed: bool = False,
            integrator: str | None = None) -> Rollout:
    """One rollout from ``seed`` (a ``SeedSequence`` or an int): v, u (and, with delay > 0,
    u(k-2), see :func:`step_updates`) uniform in the u box, d, w uniform in
    [-rollout_lambda, rollout_lambda], the
    start perturbed uniformly in +/- perturbation * START_SCALES. With ``speed`` (or at delay
    0) the speed of the step u(k) acts in is recorded. ``integrator``: the detailed model's
    (None: the simulator's default; the bench times the reference this way)."""
    ss = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
    rng = np.random.default_rng(ss)
    v = rng.uniform(-u_box, u_box, 2)
    d = float(rng.uniform(-rollout_lambda, rollout_lambda))
    u = rng.uniform(-u_box, u_box, 2)
    w = float(rng.uniform(-rollout_lambda, rollout_lambda))
    # drawn last, so that the other draws do not depend on the delay
    earlier = rng.uniform(-u_box, u_box, 2)
    offset = perturbation * START_SCALES * rng.uniform(-1.0, 1.0, N_SECTION)
    try:
        tr, terrain = simulate_rollout(v, d, u, w, model=model, delay=delay, earlier=earlier,
                                       offset=offset, speed=speed, integrator=integrator)
    except StepFailed:
        return Rollout(v, d, u, w, None, None, None, START_FAILED)
    first, second = section_reading(tr, 1, delay), section_reading(tr, 2, delay)
    if tr.outcome != Outcome.COMPLETED or first is None or second is None:
        # (completed without a section reading: a third step began within the delay)
        return Rollout(v, d, u, w, None, None, None, tr.failure or SECTION_MISSED)
    walked = _walked_height_changes(tr, terrain)
    return Rollout(v, walked[0], u, walked[1], section_state(*first), section_state(*second),
                   eta_of(*second), stances=(_stance_at(tr, 1, delay), _stance_at(tr, 2, delay)),
                   speed_u=step_speed(tr, acting_step(delay)) if speed or delay == 0.0 else None)


def _stance_at(tr, k: int, delay: float) -> int:
    """The stance leg (0 left, 1 right) of step k's section sample."""
    i = int(np.searchsorted(tr.t, tr.step_start_times[k] + delay - 1e-9))
    return int(tr.stance[min(i, len(tr.t) - 1)])


#: the flat steps walked from the gait's start before x+* is read: the detailed model's
#: orbit differs from the design model's, and a perturbation decays by about 0.76 a step
#: (``poincare.decay``), so after 20 steps it is below 1e-2 of its size
NOMINAL_STEPS = 20


@functools.lru_cache(maxsize=None)
def nominal_sections(model: str, delay: float) -> tuple:
    """x+* by stance leg: ((left), (right)), the section readings of the last two of
    NOMINAL_STEPS steps of rw on flat ground from the unperturbed start. The measured robot is
    asymmetric (Table 4.2's legs differ), so on the detailed model its orbit is period two and
    each leg has its own x+*; on the design model the two agree."""
    if model not in MODELS:
        raise ValueError(f"model must be one of {', '.join(MODELS)}, not {model!r}")
    sim = DetailedModel() if model == ModelName.DETAILED else DesignModel()
    ctrl = make_controller("rw", stored_gait(), model=model)
    tr = simulate(sim, ctrl, start_state(model, None), terrain=from_profile([{"x": -10.0,
                                                                              "h": 0.0}]),
                  steps=NOMINAL_STEPS, after_last_step=delay)
    out = [None, None]
    for k in (NOMINAL_STEPS - 1, NOMINAL_STEPS):
        reading = section_reading(tr, k, delay)
        if tr.outcome != Outcome.COMPLETED or reading is None:
            raise RuntimeError(f"the nominal flat walk fell ({tr.failure})")
        out[_stance_at(tr, k, delay)] = tuple(section_state(*reading))
    return tuple(out)


def cache_key(n: int, seed: int, *, model: str, rollout_lambda: float, u_box: float,
              delay: float, perturbation: float = DEFAULT_PERTURBATION, speed: bool = False) -> str:
    """sha256 of everything that changes the data: the model, the gait file, the controller's
    parameters, lambda, the u box, the section delay, the start's perturbation (multiplier and
    scales), whether the step speeds are walked for, the count, the seed, and the code that
    simulates them: ``robustwalk.cache.source_hash``
    of this module, i.e. its source and that of every module of ours it imports, transitively
    (the simulator, the models, the controllers, the gait's start), so an edit to any of them
    invalidates the cached rollouts and an edit elsewhere does not."""
    ctrl = make_controller("rw", stored_gait(), model=model)
    controller = {k: (np.asarray(v).tolist() if isinstance(v, np.ndarray) else v)
                  for k, v in vars(ctrl).items()
                  if isinstance(v, (int, float, str, bool, np.ndarray)) and not k.startswith("_")}
    blob = json.dumps({"model": model, "gait": hashlib.sha256(GAIT_PATH.read_bytes()).hexdigest(),
                       "controller": controller, "lambda": float(rollout_lambda),
                       "u_box": float(u_box),
                       "delay": float(delay), "perturbation": float(perturbation),
                       "start_scales": START_SCALES.tolist(), "n": int(n), "seed": int(seed),
                       "code": source_hash(__name__),
                       **({"speed": True} if speed else {})}, sort_keys=True, default=str)
    return hashlib.sha256(blob.encode()).hexdigest()


#: wall seconds of one rollout on one core, per model (``python -m robustwalk.bench``'s
#: ``rollout`` figures, rounded up), and of starting one worker process that loads the kernels
ROLLOUT_SECONDS = {"detailed": 0.1, "design": 0.03}
WORKER_START_SECONDS = 3.0


def estimate_seconds(n: int, model: str, workers: int) -> float:
    """About how long ``n`` rollouts of ``model`` take on ``workers`` processes."""
    return WORKER_START_SECONDS + n * ROLLOUT_SECONDS[model] / max(1, workers)


def rollout_cache_dir(cache_dir=None) -> Path:
    """The rollout cache directory: ``cache_dir`` if given, else $ROBUSTWALK_ROLLOUT_CACHE,
    else ``robustwalk.cache.cache_root()/rollouts``."""
    if cache_dir is None:
        cache_dir = os.environ.get(CACHE_ENV) or cache_root() / "rollouts"
    return Path(cache_dir).expanduser()


def _assemble(rollouts: list[Rollout], x_star: np.ndarray, key: str) -> Dataset:
    x_star = np.asarray(x_star, float).reshape(2, N_SECTION)
    ok = [r for r in rollouts if r.failure is None]
    fell = {c: 0 for c in (*FAILURES, SECTION_MISSED, START_FAILED)}
    fallen = []
    for i, r in enumerate(rollouts):
        if r.failure is not None:
            fell[r.failure] = fell.get(r.failure, 0) + 1
            fallen.append([i, r.failure])
    xi_k = np.array([np.concatenate([r.x_plus - x_star[r.stances[0]], r.v, [r.d]])
                     for r in ok]).reshape(-1, N_STATE)
    xi_next = np.array([np.concatenate([r.x_next - x_star[r.stances[1]], r.u, [r.w]])
                        for r in ok]).reshape(-1, N_STATE)
    return Dataset(xi_k, np.array([r.u for r in ok]).reshape(-1, 2),
                   np.array([r.w for r in ok], float), xi_next,
                   np.array([r.eta_next for r in ok], float), x_star,
                   np.array([i for i, r in enumerate(rollouts) if r.failure is None], int),
                   np.array([r.stances for r in ok], int).reshape(-1, 2),
                   np.array([r.speed_u for r in ok], float), fell=fell,
                   fallen=fallen, key=key)


def collect(n: int, seed: int, *, model: str = "detailed",
            rollout_lambda: float = ROLLOUT_LAMBDA,
            u_box: float = DEFAULT_U_BOX, delay: float = DESIGN_DELAY,
            perturbation: float = DEFAULT_PERTURBATION, n_jobs: int = -1, cache_dir=None,
            progress: bool = True, label: str = "rollouts", speed: bool = False) -> Dataset:
    """n rollouts (H.8)-(H.9), rollout i seeded by ``SeedSequence(seed).spawn(n)[i]`` (so the
    data do not depend on ``n_jobs``), run through joblib; those that fell are counted in
    ``fell`` and left out. Cached on disk under :func:`cache_key` (``cache_dir``, else
    $ROBUSTWALK_ROLLOUT_CACHE, else ~/.cache/robustwalk/rollouts, :func:`rollout_cache_dir`): a
    second call with the same
    arguments simulates nothing. With ``progress``, a line on stderr says what is about to run
    and about how long it takes (:func:`estimate_seconds`), then a bar labelled ``label``.
    ``speed``: walk the step u(k) acts in to its end and record its speed (:func:`rollout`)."""
    if model not in MODELS:
        raise ValueError(f"model must be one of {', '.join(MODELS)}, not {model!r}")
    if not (isinstance(n, int) and n > 0):
        raise ValueError(f"n must be a positive integer, not {n!r}")
    if not (rollout_lambda >= 0.0 and u_box >= 0.0 and delay >= 0.0 and perturbation >= 0.0):
        raise ValueError("rollout_lambda, u_box, delay and perturbation must be >= 0")
    key = cache_key(n, seed, model=model, rollout_lambda=rollout_lambda, u_box=u_box,
                    delay=delay,
                    perturbation=perturbation, speed=speed)
    path = rollout_cache_dir(cache_dir) / f"{key}.npz"
    if path.exists():
        with np.load(path) as z:
            falls = json.loads(str(z["falls"]))
            return Dataset(**{name: z[name] for name in Dataset.ARRAYS}, fell=falls["fell"],
                           fallen=falls["fallen"], key=key)
    from joblib import Parallel, delayed, effective_n_jobs
    from tqdm import tqdm

    # the nominal walk runs here, first: a first run compiles the kernels in this process
    # (its notice shows), and the workers then load them from the cache
    x_star = np.array(nominal_sections(model, float(delay)))
    if progress:
        workers = effective_n_jobs(n_jobs)
        tqdm.write(f"{label}: {n} two-step rollouts of the {model} model on {workers} "
                   f"worker{'s' if workers != 1 else ''}, about "
                   f"{estimate_seconds(n, model, workers):.0f} s "
                   f"(cached in {path.parent} for the next run)", file=sys.stderr)
    seeds = np.random.SeedSequence(seed).spawn(n)
    # ordered results: rollout i is row i whatever finished first
    results = Parallel(n_jobs=n_jobs, return_as="generator")(
        delayed(rollout)(s, model=model, rollout_lambda=rollout_lambda, u_box=u_box, delay=delay,
                         perturbation=perturbation, speed=speed) for s in seeds)
    rollouts = list(tqdm(results, total=n, desc=label, disable=not progress))
    data = _assemble(rollouts, x_star, key)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{key}.{os.getpid()}.tmp.npz")
    np.savez(tmp, **{name: getattr(data, name) for name in Dataset.ARRAYS},
             falls=json.dumps({"fell": data.fell, "fallen": data.fallen}))
    os.replace(tmp, path)
    return data
