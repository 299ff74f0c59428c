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
from robustwalk.profiling import best_of, detailed_profile, make_fresh  # noqa: F401
from robustwalk.simulator import (DesignModel, DesignState, DetailedModel, DetailedState,
                                  SimOptions, simulate)

#: what rollout_ms times
ROLLOUT_NOTE = ("median wall time of one two-step rollout (poincare.rollouts.rollout: random "
                "u, v, d, w at the defaults, section 0.15 s into the second step)")

#: SPEC's targets ("Targets"), printed beside each figure
TARGETS = {"design_model.realtime_factor": {"must": 50, "goal": 200},
           "detailed_model.realtime_factor": {"must": 40, "goal": 100},
           "rollout_ms": {"must": 40, "goal": 15},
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


def realtime_factor(model, state, controller, duration, options=SimOptions(), repeats=3):
    """Simulated seconds per wall-clock second, and the run it timed."""
    simulate(model, controller, state, duration=duration, options=options)  # compile everything
    wall, traj = best_of(lambda: simulate(model, controller, state, duration=duration,
                                           options=options), repeats)
    return traj.duration / wall, traj


def rollout_ms(model: str, repeats: int = 5, integrator: str | None = None) -> dict:
    """Median wall time (ms) of one two-step rollout of the outer loop (App. H.2.3) on
    ``model``, in this process (one core), after one untimed rollout that compiles and builds
    the gait's start; ``integrator``: the detailed model's (None: the default)."""
    from poincare.rollouts import rollout

    rollout(0, model=model, integrator=integrator)
    walls, fell = [], 0
    for i in range(1, repeats + 1):
        t0 = time.perf_counter()
        r = rollout(i, model=model, integrator=integrator)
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


#: the integrator the detailed model's figures are also measured with, for their ratio
REFERENCE_INTEGRATOR = "rk4"


def study_wall_s(runs: int = 150, seed: int = 9000, jobs: int = 2,
                 integrator: str | None = None) -> dict:
    """Wall time (s) of ``python -m studies.random_terrain`` (rw, detailed model, H.4 terrains
    ``random:seed``..) as a whole process, walked fresh into a temporary directory."""
    import json
    import subprocess
    import sys
    import tempfile
    from pathlib import Path

    with tempfile.TemporaryDirectory() as tmp:
        cmd = [sys.executable, "-m", "studies.random_terrain", "--runs", str(runs), "--seed",
               str(seed), "--controllers", "rw", "--jobs", str(jobs), "--out", tmp,
               "--no-progress", "--json", str(Path(tmp) / "summary.json")]
        t0 = time.perf_counter()
        subprocess.run(cmd + (["--integrator", integrator] if integrator else []), check=True,
                       capture_output=True)
        wall = time.perf_counter() - t0
        summary = json.loads((Path(tmp) / "summary.json").read_text())
    return {"s": wall, "runs": runs, "seed": seed, "jobs": jobs,
            "failure_rate": summary["controllers"]["rw"]["failure_rate"],
            **SimOptions().with_integrator(integrator).integration("detailed")}


def run_bench(quick: bool = False, study: bool = False) -> dict:
    """Every figure of the bench; with ``study``, also the 150-terrain study's wall time on 2
    workers with each integrator (minutes)."""
    repeats = 1 if quick else 3
    dm, ds, dc = design_walking()
    rt_design, tr_design = realtime_factor(dm, ds, dc, duration=2.0 if quick else 5.0,
                                           repeats=repeats)
    mm, ms, mc = detailed_walking()
    rt_detailed, tr_detailed = realtime_factor(mm, ms, mc, duration=1.0 if quick else 2.0,
                                               repeats=repeats)
    from robustwalk.simulator import INTEGRATORS

    # every integrator of the detailed model, each at its own default step, in turn
    by_integrator = {}
    for name in INTEGRATORS:
        opts = SimOptions().with_integrator(name)
        rt, _ = realtime_factor(mm, ms, mc, duration=1.0 if quick else 2.0, repeats=repeats,
                                options=opts)
        by_integrator[name] = {"realtime_factor": rt, **opts.integration("detailed")}
    from lmi.bench import bench_solve
    from lmi.system import example_system_path, load_system

    # the shipped 24-state example stands in for the robot's regressed Poincare map
    lmi_info = bench_solve(system=load_system(example_system_path()), nu_deg=5.14,
                           repeats=2 if quick else 5)
    lmi_info["system"] = "lmi/data/example_system.json (24 states)"
    lmi_ms = lmi_info["ms"]
    rollout_detailed = rollout_ms("detailed", repeats=3 if quick else 7)
    for name, entry in by_integrator.items():
        entry["rollout_ms"] = rollout_ms("detailed", repeats=3 if quick else 7,
                                         integrator=name)["ms"]
    rollout_design = rollout_ms("design", repeats=3 if quick else 7)
    warm = warm_start_seconds(repeats=2 if quick else 3)
    profiles = {}
    for name, entry in by_integrator.items():
        pr = profiles[name] = detailed_profile(detailed_walking(), duration=0.2 if quick else 1.0,
                                               options=SimOptions().with_integrator(name))
        entry.update(evaluations_per_simulated_s=pr["rhs_per_simulated_s"],
                     us_per_evaluation=pr["us_per_rhs"],
                     outside_compiled_loop_share=pr["outside_compiled_loop_share"])
    ref = by_integrator[REFERENCE_INTEGRATOR]
    for entry in by_integrator.values():
        entry["realtime_ratio_to_reference"] = entry["realtime_factor"] / ref["realtime_factor"]
        entry["rollout_ratio_to_reference"] = entry["rollout_ms"] / ref["rollout_ms"]
    result = {
        "design_model": {"realtime_factor": rt_design,
                         "motion": "walking on flat ground, rw controller, stored gait",
                         "simulated_s": tr_design.duration, "outcome": tr_design.outcome,
                         "failure": tr_design.failure},
        "detailed_model": {"realtime_factor": rt_detailed,
                           "motion": "walking on flat ground, rw controller, stored gait",
                           "simulated_s": tr_detailed.duration, "outcome": tr_detailed.outcome,
                           "failure": tr_detailed.failure,
                           "profile": profiles[SimOptions().detailed_integrator],
                           **SimOptions().integration("detailed"),
                           "integrators": by_integrator,
                           "reference_integrator": REFERENCE_INTEGRATOR},
        "rollout_ms": rollout_detailed["ms"],
        "rollout_ms_note": ROLLOUT_NOTE,
        "rollout": {"detailed": rollout_detailed, "design": rollout_design},
        "lmi_solve_ms": lmi_ms,
        "lmi": lmi_info,
        "warm_start_s": warm["s"],
        "warm_start": warm,
        "targets": TARGETS,
    }
    if study:
        result["study_150_wall"] = {name: study_wall_s(integrator=name) for name in INTEGRATORS}
    return result


def main(argv=None) -> int:
    parser = make_parser("python -m robustwalk.bench", "Simulator and solver speed on one core.",
                         epilog=f"rollout_ms: {ROLLOUT_NOTE}, detailed model.")
    add_json_argument(parser)
    parser.add_argument("--quick", action="store_true", help="one repeat, shorter runs")
    parser.add_argument("--study", action="store_true",
                        help="also the 150-terrain study's wall time on 2 workers, with the "
                             "default and the reference integrator (minutes)")

    def body(args) -> int:
        from robustwalk.jitcache import announce_compilation

        announce_compilation()
        result = run_bench(quick=args.quick, study=args.study)
        if args.json is not None:
            emit_json(result, args.json)
        else:
            for key in ("design_model", "detailed_model"):
                r = result[key]
                t = result["targets"][f"{key}.realtime_factor"]
                print(f"{key:15s} {r['realtime_factor']:8.1f}x real time "
                      f"(must {t['must']}x, goal {t['goal']}x)  [{r['motion']}: {r['outcome']}]")
            d = result["detailed_model"]
            for name, r in d["integrators"].items():
                print(f"  {name} at {r['step_s'] * 1e3:g} ms: {r['realtime_factor']:.1f}x real "
                      f"time, {r['evaluations_per_simulated_s']:,.0f} evaluations per simulated "
                      f"s, {r['us_per_evaluation']:.2f} us each, rollout {r['rollout_ms']:.1f} "
                      f"ms; to {d['reference_integrator']}: realtime x"
                      f"{r['realtime_ratio_to_reference']:.2f}, rollout x"
                      f"{r['rollout_ratio_to_reference']:.2f}")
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
            if "study_150_wall" in result:
                for name, r in result["study_150_wall"].items():
                    print(f"  150-terrain study, {r['jobs']} workers, {name} ({r['integrator']}): "
                          f"{r['s']:.0f} s wall, rw fails {100 * r['failure_rate']:.1f} %")
        return 0

    return run_cli(parser, body, argv)


if __name__ == "__main__":
    raise SystemExit(main())
