"""The detailed protocol's search and its stored result (``--protocol detailed --write`` and
``--check`` of ``optimise_step_down``, ``optimise_step_up``, ``optimise_recovery``): the
scenario set and the figures are ``reflexes.detailed_protocol``'s; here, how a Theta is found
over them, what is stored (``robustwalk/data/*.detailed.json``) and how a stored one is held
on another machine.

The search (:func:`optimise`): a sampled stage (:func:`sample_points`, scrambled Sobol points
around the design protocol's optimum), then COBYLA (``theta_search.cobyla_search``: the mean J
as objective, every scenario's scaled margins as constraints) from the design optimum and from
the best sampled point; points ranked by :func:`rank_key`. The stored file holds the Theta,
the report (each constraint's worst margin), every scenario with its figures and margins, the
other reflexes' Thetas it was designed with, the sampled stage and the runs.

Regeneration (:func:`check`): the stored Theta re-walked over its stored scenarios with the
other reflexes' stored Thetas, held to what any CPU meets (every verdict the same, the mean J
within :data:`CHECK_J_RTOL`), never to the digits.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from robustwalk.controllers.fsm_logic import Mode
from robustwalk.reflexes.detailed_protocol import (ORDER, Scenario, base_thetas, design_of,
                                                   load_theta, paths, scaled_set_margins,
                                                   select_scenarios, set_constraints,
                                                   set_figures, settings)

#: default COBYLA evaluations per start (an evaluation walks the whole set, about 1-2 s on
#: two cores)
MAXFEV = 80
#: the starts of COBYLA: the design protocol's stored optimum, and the best point of the
#: sampled stage (:func:`sample_points`); "rw" (rw's values) on request
STARTS = ("design", "sampled")
#: the sampled stage: scrambled Sobol points (seeded) in the box start +/- SAMPLE_SPAN scale
#: (k_vc, k_vd >= 0). Why: a walk's verdict changes with Theta in steps, not smoothly
#: (measured: over a 4 x 3 x 4 grid of Theta^SU the two 12.5 cm SU scenarios complete at
#: scattered points, none next to another), so COBYLA from one start stops on a plateau of
#: the worst margin; the samples find the plateau's edge first
SAMPLES = 64
SAMPLE_SPAN = 3.0
SAMPLE_SEED = 31
#: a regenerated walk's figures against the stored ones (``--check``): the objective within
#: 2 % and every scenario's verdict the same (another CPU's walk differs in the last digits)
CHECK_J_RTOL = 0.02


def commands() -> dict:
    return {Mode.SD: "python -m robustwalk.reflexes.optimise_step_down --write --protocol detailed",
            Mode.SU: "python -m robustwalk.reflexes.optimise_step_up --write --protocol detailed",
            Mode.RC: "python -m robustwalk.reflexes.optimise_recovery --write --protocol detailed"}


def sample_points(start, scale, n: int = SAMPLES, seed: int = SAMPLE_SEED) -> list:
    """``n`` Thetas of the sampled stage around ``start`` (module constants)."""
    from scipy.stats import qmc

    cls = type(start)
    v0, scale = start.vector(), np.asarray(scale, float)
    lo, hi = v0 - SAMPLE_SPAN * scale, v0 + SAMPLE_SPAN * scale
    for name in ("k_vc", "k_vd"):
        i = cls.NAMES.index(name)
        lo[i] = max(lo[i], 0.0)
    pts = qmc.Sobol(len(v0), scramble=True, seed=seed).random(n)
    return [cls.from_vector(lo + p * (hi - lo)) for p in pts]


def rank_key(fig: dict, scaled) -> tuple:
    """How two evaluated Thetas compare (larger is better): feasible ones by the lowest J;
    infeasible ones by how many scenarios complete, then the largest smallest scaled margin."""
    m = scaled(fig)
    if m.min() >= 0.0:
        return (1, len(fig["scenarios"]), -fig["J_rad"])
    return (0, fig["completed"], float(m.min()))


def _start(gait, reflex: str, name: str):
    """The start ``name``: the design protocol's optimum, or rw's values."""
    if name == "design":
        return load_theta(reflex)
    if name == "rw":
        return design_of(reflex).theta_class().of_gait(gait)
    raise ValueError(f"unknown start {name!r}: expected one of {', '.join(STARTS)}")


def optimise(gait=None, reflex: str = Mode.SD, maxfev: int = MAXFEV, starts=STARTS,
             jobs: int = 2, progress=None, samples: int = SAMPLES) -> dict:
    """The scenario set selected; the sampled stage (``samples`` points, :func:`sample_points`)
    when "sampled" is a start; every start optimised by COBYLA over the set
    (``theta_search.cobyla_search``: mean J, every scenario's margins); the best run kept
    (:func:`rank_key`), as stored."""
    from joblib import Parallel

    from robustwalk.gait.record import load_gait
    from robustwalk.reflexes.theta_search import cobyla_search, constraint_report

    gait = gait if gait is not None else load_gait()
    design = design_of(reflex)
    b = base_thetas()
    base = b["thetas"]
    with Parallel(n_jobs=jobs) as par:
        scenarios = select_scenarios(gait, reflex, base, jobs=jobs)
        if not scenarios:
            raise RuntimeError(f"no scenario of the rule enters {reflex}")

        def figures_of(theta):
            fig = set_figures(gait, reflex, theta, base, scenarios, parallel=par)
            if progress is not None:
                progress(fig)
            return fig

        scaled = scaled_set_margins(reflex)
        sampled = None
        if "sampled" in starts:
            pts = sample_points(_start(gait, reflex, "design"), design.rhobeg_scale,
                                samples)
            figs = [figures_of(th) for th in pts]
            i = max(range(len(pts)), key=lambda j: rank_key(figs[j], scaled))  # first of equals
            sampled = {"samples": len(pts), "span": SAMPLE_SPAN, "seed": SAMPLE_SEED,
                       "around": "design", "best": pts[i].to_dict(),
                       "best_completed": figs[i]["completed"],
                       "completed_counts": [f["completed"] for f in figs],
                       "feasible": int(sum(rank_key(f, scaled)[0] for f in figs))}
        runs = []
        for name in starts:
            th0 = pts[i] if name == "sampled" else _start(gait, reflex, name)
            found = cobyla_search(th0, figures_of, scaled, np.array(design.rhobeg_scale), maxfev)
            runs.append((name, th0, found))
    rows = set_constraints(reflex)
    # the best run (its best point); max keeps the first of equals
    name, _th0, best = max(runs, key=lambda r: rank_key(r[2].figures, scaled))
    rep = constraint_report(best.figures, rows)
    return {"reflex": str(reflex),
            "description": f"Theta of {reflex} optimised on the detailed model over a scenario "
                           "set (robustwalk.reflexes.detailed_protocol)",
            "command": commands()[reflex], "settings": settings(reflex, b["which"]),
            "other_thetas": {str(m): t.to_dict() for m, t in base.items() if m != reflex},
            "theta": best.theta.to_dict(), "theta_vector": best.theta.vector().tolist(),
            "theta_names": list(type(best.theta).NAMES), "start": name,
            "feasible": rep["feasible"],
            "objective": {"J_deg": rep["J_deg"], "J_rad": rep["J_rad"],
                          "worst_J_deg": best.figures["worst_torso_p2p_deg"]},
            "constraints": rep["constraints"],
            "scenarios": [{**s.to_dict(), "figures": f}
                          for s, f in zip(scenarios, best.figures["scenarios"])],
            "runs": [{"start": n, "start_theta": t.to_dict(), "theta": f.theta.to_dict(),
                      "J_deg": f.figures["torso_p2p_deg"], "feasible": f.feasible,
                      "evaluations": f.evaluations, "n_feasible": f.n_feasible,
                      "converged": f.converged, "budget_spent": f.budget_spent,
                      "start_completed": f.evaluated[0]["completed"],
                      "completed": f.figures["completed"], "seconds": f.seconds}
                     for n, t, f in runs],
            "sampled": sampled, "maxfev_per_start": maxfev}


def load(reflex: str) -> dict:
    """The stored detailed optimum of ``reflex``; a missing file names its command."""
    path = paths()[reflex]
    if not Path(path).is_file():
        raise FileNotFoundError(f"no detailed {reflex} design at {path}: make it with "
                                f"`{commands()[reflex]}`")
    return json.loads(Path(path).read_text())


def stored_base(stored: dict) -> dict:
    """Mode -> Theta of every reflex as a stored design walked them: its own and the others'
    (``other_thetas``)."""
    out = {}
    for mode in ORDER:
        cls = design_of(mode).theta_class()
        d = stored["theta"] if mode == stored["reflex"] else stored["other_thetas"][mode]
        out[mode] = cls.from_dict(d)
    return out


def check(gait=None, reflex: str = Mode.SD, jobs: int = 2, factor: int = 1) -> dict:
    """The stored detailed optimum re-walked over its stored scenarios, the other reflexes
    walking the Thetas it was designed with: its report, and whether it regenerates: the
    objective within :data:`CHECK_J_RTOL` of the stored one and every scenario's verdict the
    same."""
    from robustwalk.gait.record import load_gait
    from robustwalk.reflexes.theta_search import constraint_report

    gait = gait if gait is not None else load_gait()
    stored = load(reflex)
    cls = design_of(reflex).theta_class()
    theta = cls.from_dict(stored["theta"])
    scenarios = [Scenario.from_dict(s) for s in stored["scenarios"]]
    fig = set_figures(gait, reflex, theta, stored_base(stored), scenarios, jobs=jobs,
                      factor=factor)
    rep = constraint_report(fig, set_constraints(reflex))
    same = [s["figures"]["completed"] == f["completed"]
            for s, f in zip(stored["scenarios"], fig["scenarios"])]
    j_ok = abs(fig["J_rad"] - stored["objective"]["J_rad"]) <= CHECK_J_RTOL * abs(
        stored["objective"]["J_rad"])
    return {**rep, "theta": stored["theta"], "protocol": "detailed",
            "stored_J_deg": stored["objective"]["J_deg"],
            "verdicts_same": all(same), "objective_within_tolerance": bool(j_ok),
            "regenerated": bool(all(same) and j_ok and rep["feasible"] == stored["feasible"]),
            "scenarios": [{"label": s.label, "completed": f["completed"],
                           "margins": f["margins"]} for s, f in zip(scenarios,
                                                                     fig["scenarios"])]}
