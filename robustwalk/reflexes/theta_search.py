"""COBYLA over a torso-and-compliance Theta (``controllers.torso_theta``), the optimiser of the
step-down (Sec. 5.2.3, (5.9)-(5.14)) and recovery (Sec. 6.2.1, (6.6)-(6.14)) designs.

The variables are scaled, Theta = Theta_0 + scale * xi, so COBYLA starts at xi = 0 with
rhobeg = 1. The objective is (5.9)'s J (``figures["J_rad"]``); the constraints are the design's
scaled margins (>= 0 when met) and, (5.7) being a shock absorber, k_vc >= 0 and k_vd >= 0
(COBYLA may step outside them; a point outside them is never kept). Every point is walked once
(COBYLA asks for the objective and the constraints at the same point; both read one memo), and
the result is the best feasible point evaluated, else the least infeasible one with
k_vc, k_vd >= 0 (largest smallest margin; ties keep the earliest, the start).

**Regeneration on another machine.** The objective is a sampled walk, so COBYLA's path turns
on the last bits of the arithmetic: a re-run on another CPU, or with other library versions,
ends at another iterate even when it stops by the trust-region rule. What a re-run is held to
(the tests, and ``--check``) is what it must satisfy, never the iterate: the stopping rule it
met (:attr:`ThetaSearch.converged`), feasibility, every margin, and the objective within
:data:`REGENERATED_J_RTOL` of the stored one. The spread of re-runs whose arithmetic differs
in the last bit, measured for each stored design (and Theta^SD's budget-stopped search, which
is not reproducible), is in docs/controllers.md ("Regenerated on another machine").
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable

import numpy as np

#: COBYLA's stopping tolerance on the (scaled) trust region
TOL = 1e-4
#: a re-run's objective against the stored one: 1 % of J, above the spread of converged
#: re-runs whose arithmetic differs in the last bit (docs/controllers.md)
REGENERATED_J_RTOL = 0.01
#: the smallest scaled margin a budget-stopped re-run may end on: Theta^SD's re-runs end
#: feasible or near an infeasible stationary point above it (docs/controllers.md)
REGENERATED_MARGIN_FLOOR = -0.2


@dataclass(frozen=True)
class ThetaSearch:
    """What :func:`cobyla_search` found."""

    theta: object  # the kept Theta (the start's class)
    figures: dict  # its figures
    feasible: bool  # a feasible point was evaluated
    evaluations: int  # distinct points walked
    n_feasible: int  # of which feasible
    seconds: float  # s, wall time of the search
    evaluated: tuple  # the figures of every point walked, in order
    converged: bool = False  # COBYLA stopped by its trust-region rule at a feasible point
    budget_spent: bool = False  # COBYLA stopped by the budget (maxfev function calls)

    def result(self, **extra) -> dict:
        """The design modules' result dict (``extra`` entries before the wall time)."""
        return {"theta": self.theta, "figures": self.figures, "feasible": self.feasible,
                "evaluations": self.evaluations, "n_feasible": self.n_feasible,
                "converged": self.converged, "budget_spent": self.budget_spent, **extra,
                "seconds": self.seconds}


def cobyla_search(start, figures_of: Callable[[object], dict],
                  scaled_margins: Callable[[dict], np.ndarray], scale: np.ndarray,
                  maxfev: int) -> ThetaSearch:
    """COBYLA from ``start`` (a ``TorsoTheta``) on J = ``figures_of(theta)["J_rad"]`` subject
    to ``scaled_margins(figures) >= 0`` and k_vc, k_vd >= 0, variables scaled by ``scale`` (one
    per number of Theta), at most ``maxfev`` iterations (module docstring)."""
    from scipy.optimize import minimize

    cls = type(start)
    v0 = start.vector()
    i_kvc, i_kvd = cls.NAMES.index("k_vc"), cls.NAMES.index("k_vd")
    memo, order = {}, []

    def ev(xi):
        key = tuple(np.round(xi, 12))
        if key not in memo:
            th = cls.from_vector(v0 + scale * np.asarray(xi))
            fig = figures_of(th)
            memo[key] = (th, fig, np.r_[scaled_margins(fig), th.k_vc / scale[i_kvc],
                                         th.k_vd / scale[i_kvd]])
            order.append(key)
        return memo[key]

    t = time.perf_counter()
    res = minimize(lambda xi: ev(xi)[1]["J_rad"], np.zeros(len(v0)), method="COBYLA",
                   constraints=[{"type": "ineq", "fun": lambda xi: ev(xi)[2]}],
                   options={"maxiter": maxfev, "rhobeg": 1.0, "tol": TOL})
    elapsed = time.perf_counter() - t
    feas = [k for k in order if memo[k][2].min() >= 0.0]
    if feas:
        key = min(feas, key=lambda k: memo[k][1]["J_rad"])
    else:  # the least infeasible with k_vc, k_vd >= 0 (max keeps the first of equals)
        physical = [k for k in order if memo[k][2][-2:].min() >= 0.0]
        key = max(physical, key=lambda k: memo[k][2].min())
    th, fig, _ = memo[key]
    # success: the trust radius reached TOL at a feasible point; a spent budget is no success,
    # nor is a trust radius that reaches TOL at an infeasible point (every scipy COBYLA)
    return ThetaSearch(th, fig, bool(feas), len(order), len(feas), elapsed,
                       tuple(memo[k][1] for k in order), converged=bool(res.success),
                       budget_spent=int(res.nfev) >= maxfev)


# --- the frame of a design: starts, margins, report, the stored result ------------------------

#: the starts a design is optimised from: rw's values (``of_gait``) and the thesis's printed
#: optimum (on its own gait, another than ours: a starting point)
STARTS = ("rw", "thesis")


def start_of(gait, name: str, thesis):
    """The start ``name`` (:data:`STARTS`) of a Theta whose thesis optimum is ``thesis``."""
    if name == "rw":
        return type(thesis).of_gait(gait)
    if name == "thesis":
        return thesis
    raise ValueError(f"unknown start {name!r}: expected one of {', '.join(STARTS)}")


def margins_of(fig: dict, constraints) -> dict:
    """Each constraint's margin (SI units, >= 0 when met); ``constraints`` rows are (name,
    equation, margin of the figures, unit COBYLA sees)."""
    return {name: float(m(fig)) for name, _eq, m, _u in constraints}


def scaled_margins_of(fig: dict, constraints) -> np.ndarray:
    """The margins in the units COBYLA sees."""
    return np.array([m(fig) / unit for _n, _eq, m, unit in constraints])


def constraint_report(fig: dict, constraints) -> dict:
    """The objective (5.9) and every constraint's value and margin, of figures ``fig``."""
    m = margins_of(fig, constraints)
    return {"J_deg": fig["torso_p2p_deg"], "J_rad": fig["J_rad"], "figures": fig,
            "constraints": [{"name": n, "equation": eq, "margin": m[n], "met": m[n] >= 0.0}
                            for n, eq, _f, _u in constraints],
            "feasible": all(v >= 0.0 for v in m.values())}


def optimise_from_starts(gait, starts, thesis, optimise_one: Callable, figures_of: Callable,
                       constraints, maxfev: int) -> tuple[dict, dict]:
    """Each start of ``starts`` (:func:`start_of`) optimised by ``optimise_one(Theta_0)`` (a result
    dict, :meth:`ThetaSearch.result`) and the best run kept: a feasible one with the lowest J,
    else the one with the largest smallest scaled margin, each re-walked (``figures_of``) from
    its stored dict; ties keep the first, the rw start. Returns the stored file's entries of
    the kept Theta (:func:`stored_theta`, its report re-walked) and of the runs
    (:func:`stored_runs`)."""
    cls = type(thesis)
    runs = []
    for name in starts:
        th0 = start_of(gait, name, thesis)
        r = optimise_one(th0)
        runs.append({"start": name, "start_theta": th0.to_dict(),
                     "start_report": constraint_report(figures_of(th0), constraints),
                     "theta": r["theta"].to_dict(), "J_deg": r["figures"]["torso_p2p_deg"],
                     **{k: v for k, v in r.items() if k not in ("theta", "figures")}})

    def rank(run):
        f = figures_of(cls.from_dict(run["theta"]))
        return (run["feasible"],
                -f["J_rad"] if run["feasible"] else scaled_margins_of(f, constraints).min())

    best = max(runs, key=rank)  # max keeps the first of equals: the rw start
    th = cls.from_dict(best["theta"])
    return (stored_theta(th, best["start"], constraint_report(figures_of(th), constraints)),
            stored_runs(runs, maxfev))


def stored_theta(theta, start: str, rep: dict) -> dict:
    """The stored file's entries of the kept Theta: its numbers, the start it came from and
    its report (:func:`constraint_report`)."""
    return {"theta": theta.to_dict(), "theta_vector": theta.vector().tolist(),
            "theta_names": list(type(theta).NAMES), "theta_units": list(type(theta).UNITS),
            "start": start, "feasible": rep["feasible"],
            "objective": {"J_deg": rep["J_deg"], "J_rad": rep["J_rad"]},
            "constraints": rep["constraints"], "figures": rep["figures"]}


def stored_runs(runs: list, maxfev: int) -> dict:
    """The stored file's entries of the runs (:func:`optimise_from_starts`)."""
    return {"evaluations": sum(r["evaluations"] for r in runs), "maxfev_per_start": maxfev,
            "runs": runs}
