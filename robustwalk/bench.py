"""``python -m robustwalk.bench [--json [FILE]]``: simulator and solver speed on one core.

The model timings walk the stored regular-walking gait (``robustwalk.gait``) on flat ground
under the ``rw`` controller (computed torque). The PD posture motions
(:func:`design_stance_phase`, :func:`detailed_standing`) remain as simple examples.
Each figure is the best of a few repeats (the machines are noisy; report ratios).
"""

from __future__ import annotations

import math
import time

import numba as nb
import numpy as np

from robustwalk import layout as L
from robustwalk.cli import add_json_argument, emit_json, make_parser, run_cli
from robustwalk.controllers.interface import CompiledController
from robustwalk.models import design as D
from robustwalk.models import detailed as Dm
from robustwalk.simulator import (DesignModel, DesignState, DetailedModel, DetailedState,
                                  SimOptions, simulate)

#: what rollout_ms times
ROLLOUT_NOTE = ("median wall time of one two-step rollout (poincare.rollouts.rollout: random "
                "u, v, d, w at the defaults, section 0.15 s into the second step)")

#: SPEC's targets ("Targets"), printed beside each figure
TARGETS = {"design_model.realtime_factor": {"must": 50, "goal": 200},
           "detailed_model.realtime_factor": {"must": 12, "goal": 20},
           "rollout_ms": {"must": 120, "goal": 40},
           "lmi_solve_ms": {"must": 200, "goal": 50},
           "warm_start_s": {"must": 3, "goal": 1}}

# layout of PosturePD.params after the 13 targets
PD_GAMMA_LA, PD_KP_T, PD_KD_T, PD_KP_LA, PD_KD_LA, PD_KP_LS, PD_KD_LS = range(13, 20)
PD_ROCK_AMPLITUDE, PD_ROCK_FREQUENCY, PD_DOUBLE_SUPPORT = 20, 21, 22


@nb.njit(cache=True)
def posture_pd_kernel(t, step_time, q, dq, switches, params, state):
    """PD posture law of :class:`PosturePD`; params = [target (13), gamma_LA, Kp_T, Kd_T,
    Kp_LA, Kd_LA, kp_LS, kd_LS, rock amplitude, rock frequency, double support (0/1)]."""
    sw = L.LEG_BLOCK
    g_la = params[PD_GAMMA_LA]
    rock = params[PD_ROCK_AMPLITUDE] * math.sin(2.0 * math.pi * params[PD_ROCK_FREQUENCY] * t)
    kp_la, kd_la = params[PD_KP_LA], params[PD_KD_LA]
    if params[PD_DOUBLE_SUPPORT] != 0.0:
        # double support: both leg angles held relative to the torso; rocking turns both
        tau_la_st = -kp_la * (q[L.LA] - params[L.LA] - rock) - kd_la * dq[L.LA]
    else:
        tau_la_st = (params[PD_KP_T] * (q[L.TORSO] - params[L.TORSO] - rock)
                     + params[PD_KD_T] * dq[L.TORSO])
        rock = 0.0
    tau_la_sw = -kp_la * (q[sw + L.LA] - params[sw + L.LA] - rock) - kd_la * dq[sw + L.LA]
    kp_ls, kd_ls = params[PD_KP_LS], params[PD_KD_LS]
    u = np.empty(4)
    u[0] = -kp_ls * (q[L.MLS] - params[L.MLS]) - kd_ls * dq[L.MLS]
    u[1] = tau_la_st / g_la
    u[2] = -kp_ls * (q[sw + L.MLS] - params[sw + L.MLS]) - kd_ls * dq[sw + L.MLS]
    u[3] = tau_la_sw / g_la
    return u


class PosturePD(CompiledController):
    """PD posture control in joint units. Single support: torso through the stance leg-angle
    motor, swing leg angle through its motor. Double support: both leg angles held relative to
    the torso (the legs and the ground then form a closed chain that fixes hip and torso).
    Leg-shape motors at fixed angles. Leg-angle gains are at the joint and divided by the gear
    ratio gamma_LA->mLA = -23.53 (2.3); leg-shape gains are at the motor. An optional sinusoid
    rocks the torso (single support) or both legs (double support)."""

    mode = "PD"
    kernel = posture_pd_kernel

    def __init__(self, q_hat_target, gamma_la=-23.53, torso=(300.0, 30.0), leg_angle=(150.0, 8.0),
                 leg_shape=(5.0, 0.05), rock=(0.0, 0.0), double_support=False):
        self.params = np.concatenate([np.asarray(q_hat_target, float),
                                      [gamma_la, *torso, *leg_angle, *leg_shape, *rock,
                                       1.0 if double_support else 0.0]])
        self.state = np.zeros(0)

    def allow_relabel(self, sensors) -> bool:
        """A posture is held, not walked: the legs keep their roles on touchdown."""
        return False


def design_stance_phase() -> tuple[DesignModel, DesignState, PosturePD]:
    """The design model at the start of a stance phase, vaulting forward at about 1 m/s."""
    model = DesignModel()
    g_ls = model.params.transmission.ls_to_mls
    x = np.zeros(12)
    x[L.S_LA_ST] = np.pi + 0.22
    x[L.S_MLS_ST] = 0.12 * g_ls
    x[L.S_LA_SW] = np.pi - 0.30
    x[L.S_MLS_SW] = 0.45 * g_ls
    x[L.S_T] = -0.10
    x[6 + L.S_LA_ST] = -1.1  # theta grows: the hip moves forward over the toe
    state = DesignState(x)
    q_hat, _ = D.to_detailed(x, model.chart("left"), state.anchor)
    target = q_hat.copy()
    target[L.LEG_BLOCK + L.LA] = np.pi + 0.25  # bring the swing leg forward
    return model, state, PosturePD(target)


def detailed_standing() -> tuple[DetailedModel, DetailedState, PosturePD]:
    """The detailed model on both feet, legs apart, toes just on the ground, rocking its torso."""
    from robustwalk.kinematics import toe_position

    model = DetailedModel()
    tr = model.params.transmission
    q = np.zeros(L.N_DETAILED)
    # Feet wide apart and knees nearly straight: on its compliant legs (spring and cables in
    # series, about 2.4e4 N/m each at q_LS = 0.25) a narrow stance cannot hold the 65 kg
    # inverted pendulum against gravity without balance feedback.
    for leg, la in ((0, np.pi + 0.25), (1, np.pi - 0.25)):
        b = L.LEG_BLOCK * leg
        q[b + L.LA] = la
        q[b + L.MLA] = tr.la_to_mla * la
        q[b + L.LS] = 0.15
        q[b + L.MLS] = tr.ls_to_mls * 0.15
    q[L.HIP_Y] = -toe_position(q, model.P, 0)[1] + 5e-4
    x = np.concatenate([q, np.zeros(L.N_DETAILED), np.zeros(2)])
    target = q.copy()
    ctrl = PosturePD(target, leg_angle=(400.0, 15.0), rock=(0.05, 1.0), double_support=True)
    return model, DetailedState(x, "left"), ctrl


def design_walking():
    """The design model on the stored gait's fixed point, walking on flat ground under rw."""
    from robustwalk.controllers.registry import make_controller
    from robustwalk.gait import load_gait
    from robustwalk.gait.start import design_start

    gait = load_gait()
    return DesignModel(), design_start(gait), make_controller("rw", gait)


def detailed_walking():
    """The detailed model started on the stored gait, walking on flat ground under rw."""
    from robustwalk.controllers.registry import make_controller
    from robustwalk.gait import load_gait
    from robustwalk.gait.start import detailed_start

    gait = load_gait()
    state, _ = detailed_start(gait)
    return DetailedModel(), state, make_controller("rw", gait, model="detailed")


def _best_of(fn, repeats):
    best = None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        wall = time.perf_counter() - t0
        if best is None or wall < best[0]:
            best = (wall, out)
    return best


def realtime_factor(model, state, controller, duration, options=SimOptions(), repeats=3):
    """Simulated seconds per wall-clock second, and the run it timed."""
    simulate(model, controller, state, duration=duration, options=options)  # compile everything
    wall, traj = _best_of(lambda: simulate(model, controller, state, duration=duration,
                                           options=options), repeats)
    return traj.duration / wall, traj


def rollout_ms(model: str, repeats: int = 5) -> dict:
    """Median wall time (ms) of one two-step rollout of the outer loop (App. H.2.3) on
    ``model``, in this process (one core), after one untimed rollout that compiles and builds
    the gait's start."""
    from poincare.rollouts import rollout

    rollout(0, model=model)
    walls, fell = [], 0
    for i in range(1, repeats + 1):
        t0 = time.perf_counter()
        r = rollout(i, model=model)
        walls.append(time.perf_counter() - t0)
        fell += r.failure is not None
    return {"ms": 1e3 * float(np.median(walls)), "repeats": repeats, "fell": fell}


#: the command whose fresh-interpreter wall time is ``warm_start_s``
WARM_START_ARGS = ["--model", "detailed", "--controller", "rw", "--terrain", "flat", "--steps",
                   "1", "--no-progress", "--json"]
WARM_START_NOTE = ("wall time of a fresh interpreter running python -m robustwalk.walk "
                   + " ".join(WARM_START_ARGS) + " with the compile cache warm (best of the runs "
                   "after a first that fills the cache if it is cold)")


def warm_start_probe_source(count_compilations: bool = False) -> str:
    """The text of a Python program that runs ``python -m robustwalk.walk`` with
    :data:`WARM_START_ARGS` and prints its JSON's outcome as one line; with
    ``count_compilations``, also the names of our functions numba compiled instead of loading
    them from its cache (numba's ``numba:compile`` event fires only for a compilation)."""
    listener = ""
    if count_compilations:
        listener = (
            "from numba.core import event\n"
            "class Count(event.Listener):\n"
            "    def on_start(self, ev):\n"
            "        f = getattr((ev.data or {}).get('dispatcher'), 'py_func', None)\n"
            "        if f is not None and f.__module__.startswith('robustwalk'):\n"
            "            compiled.append(f.__qualname__)\n"
            "    def on_end(self, ev):\n"
            "        pass\n"
            "event.register('numba:compile', Count())\n")
    return ("import contextlib, io, json\n"
            "compiled = []\n" + listener +
            "from robustwalk.walk import main\n"
            "out = io.StringIO()\n"
            "with contextlib.redirect_stdout(out):\n"
            f"    code = main({WARM_START_ARGS!r})\n"
            "res = json.loads(out.getvalue())\n"
            "print(json.dumps({'code': code, 'outcome': res['outcome'], 'compiled': compiled}))\n")


def warm_start_seconds(repeats: int = 3) -> dict:
    """``warm_start_s``: the best wall time of ``repeats`` fresh interpreters each running a
    one-step detailed walk, after one that fills the compile cache if it is cold; and how many
    of our functions the last of them compiled (0 when the cache works)."""
    import json
    import subprocess
    import sys

    script = warm_start_probe_source(count_compilations=True)

    def run():
        t0 = time.perf_counter()
        done = subprocess.run([sys.executable, "-c", script], capture_output=True, check=True)
        return time.perf_counter() - t0, json.loads(done.stdout.decode().strip().splitlines()[-1])

    first, _ = run()
    walls, last = [], None
    for _ in range(repeats):
        wall, last = run()
        walls.append(wall)
    return {"s": min(walls), "walls_s": walls, "first_s": first,
            "compiled_in_last": len(last["compiled"]), "outcome": last["outcome"],
            "note": WARM_START_NOTE}


@nb.njit(cache=True)
def _repeat_rhs(x, u, P, xs, hs, ex, ey, n):
    """n evaluations of the detailed model's right-hand side (3.15)-(3.16) at x."""
    acc = 0.0
    for _ in range(n):
        dx, _ = Dm.dynamics(x, u, P, xs, hs, ex, ey, True)
        acc += dx[0]
    return acc


def detailed_profile(duration: float = 1.0, repeats: int = 3) -> dict:
    """Where the detailed model's time goes, walking flat ground under rw from the stored
    gait's start: microseconds per right-hand side (``models.detailed.dynamics``, timed in a
    compiled loop at the start state), right-hand sides per simulated second (counted on the
    same walk run through the models' Python sources with only the right-hand side compiled,
    so every evaluation the integrator makes is seen: RK stages, analyses, touchdown
    bisection, contact refinement), and the share of wall time outside the compiled sample
    loop (the simulator's Python: events, relabelling, recording, controller hooks)."""
    from numba.core.registry import CPUDispatcher

    from robustwalk import _fastloop as F
    from robustwalk.models import detailed as Dm_

    model, state, ctrl = detailed_walking()
    xs, hs = np.array([-1e9]), np.array([0.0])
    ex = ey = np.zeros(0)
    u = np.zeros(4)
    n = 2000
    _repeat_rhs(state.x, u, model.P, xs, hs, ex, ey, 1)
    wall, _ = _best_of(lambda: _repeat_rhs(state.x, u, model.P, xs, hs, ex, ey, n), repeats)
    us_per_rhs = 1e6 * wall / n

    # count: the models' and the sample loop's period functions run as Python
    count = [0]
    compiled_eom = Dm_.equations_of_motion

    def counting_eom(*args):
        count[0] += 1
        return compiled_eom(*args)

    swapped = {}
    for module in (Dm_, F):
        for name, value in list(vars(module).items()):
            if isinstance(value, CPUDispatcher) and name != "equations_of_motion":
                swapped[(module, name)] = value
    try:
        for (module, name), value in swapped.items():
            setattr(module, name, value.py_func)
        Dm_.equations_of_motion = counting_eom
        counted = simulate(model, make_fresh(ctrl), state, duration=duration,
                           options=SimOptions(compiled=False))
    finally:
        for (module, name), value in swapped.items():
            setattr(module, name, value)
        Dm_.equations_of_motion = compiled_eom
    rhs_per_s = count[0] / counted.duration

    # share outside the compiled stretches, timed around each stretch call
    inside = [0.0]
    real = F.stretches_for

    def timed(fn):
        def call(*args):
            t0 = time.perf_counter()
            try:
                return fn(*args)
            finally:
                inside[0] += time.perf_counter() - t0
        return call

    def timed_stretches(kernel):
        return tuple(timed(fn) for fn in real(kernel))

    simulate(model, make_fresh(ctrl), state, duration=duration)  # compiled / loaded
    F.stretches_for = timed_stretches
    try:
        t0 = time.perf_counter()
        walked = simulate(model, make_fresh(ctrl), state, duration=2 * duration)
        total = time.perf_counter() - t0
    finally:
        F.stretches_for = real
    return {"us_per_rhs": us_per_rhs, "rhs_per_simulated_s": rhs_per_s,
            "rhs_share_of_wall": us_per_rhs * 1e-6 * rhs_per_s * walked.duration / total,
            "outside_compiled_loop_share": 1.0 - inside[0] / total,
            "realtime_factor": walked.duration / total,
            "counted_on_s": counted.duration, "counted_outcome": counted.outcome,
            "note": " ".join(detailed_profile.__doc__.split("\n\n")[0].split())}


def make_fresh(controller):
    """A copy of ``controller`` in its initial state (a controller keeps state between
    samples; each timed walk starts from the same one)."""
    import copy

    return copy.deepcopy(controller)


def run_bench(quick: bool = False) -> dict:
    repeats = 1 if quick else 3
    dm, ds, dc = design_walking()
    rt_design, tr_design = realtime_factor(dm, ds, dc, duration=2.0 if quick else 5.0,
                                           repeats=repeats)
    mm, ms, mc = detailed_walking()
    rt_detailed, tr_detailed = realtime_factor(mm, ms, mc, duration=1.0 if quick else 2.0,
                                               repeats=repeats)
    from lmi.bench import bench_solve
    from lmi.system import example_system_path, load_system

    # the shipped 24-state example stands in for the robot's regressed Poincare map
    lmi_info = bench_solve(system=load_system(example_system_path()), nu_deg=5.14,
                           repeats=2 if quick else 5)
    lmi_info["system"] = "lmi/data/example_system.json (24 states)"
    lmi_ms = lmi_info["ms"]
    rollout_detailed = rollout_ms("detailed", repeats=3 if quick else 7)
    rollout_design = rollout_ms("design", repeats=3 if quick else 7)
    warm = warm_start_seconds(repeats=2 if quick else 3)
    profile = detailed_profile(duration=0.2 if quick else 1.0)
    result = {
        "design_model": {"realtime_factor": rt_design,
                         "motion": "walking on flat ground, rw controller, stored gait",
                         "simulated_s": tr_design.duration, "outcome": tr_design.outcome,
                         "failure": tr_design.failure},
        "detailed_model": {"realtime_factor": rt_detailed,
                           "motion": "walking on flat ground, rw controller, stored gait",
                           "simulated_s": tr_detailed.duration, "outcome": tr_detailed.outcome,
                           "failure": tr_detailed.failure, "profile": profile},
        "rollout_ms": rollout_detailed["ms"],
        "rollout_ms_note": ROLLOUT_NOTE,
        "rollout": {"detailed": rollout_detailed, "design": rollout_design},
        "lmi_solve_ms": lmi_ms,
        "lmi": lmi_info,
        "warm_start_s": warm["s"],
        "warm_start": warm,
        "targets": TARGETS,
    }
    return result


def main(argv=None) -> int:
    parser = make_parser("python -m robustwalk.bench", "Simulator and solver speed on one core.",
                         epilog=f"rollout_ms: {ROLLOUT_NOTE}, detailed model.")
    add_json_argument(parser)
    parser.add_argument("--quick", action="store_true", help="one repeat, shorter runs")

    def body(args) -> int:
        from robustwalk.jitcache import announce_compilation

        announce_compilation()
        result = run_bench(quick=args.quick)
        if args.json is not None:
            emit_json(result, args.json)
        else:
            for key in ("design_model", "detailed_model"):
                r = result[key]
                t = result["targets"][f"{key}.realtime_factor"]
                print(f"{key:15s} {r['realtime_factor']:8.1f}x real time "
                      f"(must {t['must']}x, goal {t['goal']}x)  [{r['motion']}: {r['outcome']}]")
            t = result["targets"]["rollout_ms"]
            print(f"{'rollout_ms':15s} {result['rollout_ms']:8.1f} ms "
                  f"(must <= {t['must']} ms, goal <= {t['goal']} ms)  [detailed model; design "
                  f"model {result['rollout']['design']['ms']:.1f} ms]")
            t = result["targets"]["lmi_solve_ms"]
            print(f"{'lmi_solve_ms':15s} {result['lmi_solve_ms']:8.1f} ms "
                  f"(must <= {t['must']} ms, goal <= {t['goal']} ms)")
            t = result["targets"]["warm_start_s"]
            print(f"{'warm_start_s':15s} {result['warm_start_s']:8.2f} s  "
                  f"(must <= {t['must']} s, goal <= {t['goal']} s)  "
                  f"[{result['warm_start']['compiled_in_last']} kernels compiled]")
        return 0

    return run_cli(parser, body, argv)


if __name__ == "__main__":
    raise SystemExit(main())
