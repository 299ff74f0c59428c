"""Rollouts -> regression -> the map the LMIs are solved on: the one entry point of
``python -m robustwalk.design`` (App. H.2.3). What the protocol is, and why, is in
:mod:`poincare.rollouts` and :mod:`poincare.regression`; this module strings them together
and reports what the design JSON says about the fit:

* held-out R^2 of eta(k+1) and of every state on the training set's held-out rows
  (the rollouts' own range, d, w in +/- ``rollouts.ROLLOUT_LAMBDA``);
* the same on a second, independent set of rollouts over the design's W = [-lambda, lambda]
  (``validation``): the map is a linearisation, and this says how far from linear the robot
  is over the disturbances the LMIs are told about;
* the map's eigenvalues beside the gait's (``gait --check``, the design model's Poincare map)
  and beside the dominant eigenvalue measured on the same model by the decay of a
  perturbation along flat walks (:mod:`poincare.decay`), which needs no fit.
"""

from __future__ import annotations

import json
import os
import sys
from dataclasses import dataclass

import numpy as np

from poincare.decay import dominant_eigenvalue
from poincare.regression import FittedMap, evaluate, excited_subspace, fit
from poincare.rollouts import (DEFAULT_PERTURBATION, DESIGN_DELAY, DESIGN_LAMBDA, ROLLOUT_LAMBDA,
                               DEFAULT_U_BOX, N_STATE, START_SCALES, Dataset, collect,
                               rollout_cache_dir)

#: the rollout count ``design`` uses by default: 400 detailed rollouts gave held-out R^2(eta)
#: 0.960-0.967 over five splits, 300 gave 0.958-0.969, 800 0.966-0.972 (docs/outer_loop.md)
DEFAULT_ROLLOUTS = 400
#: the projection's cut (``regression.excited_subspace``): the 15-state fit has one direction
#: the data barely excite, the stance leg-shape motor against the knee (the transmission's
#: stretch, singular value 0.008 of 49), and its eigenvalue there comes out anywhere from
#: -1.3 to 2 from one data set to the next; 0.01 drops that direction alone (14 states),
#: leaves R^2(eta) unchanged and C exact to 1e-3 rad/s
DESIGN_EXCITED_TOL = 0.01
#: the validation set over W: this fraction of the training count, seed + 1
VALIDATION_FRACTION = 0.25
#: the decay check's flat walks and their steps (``poincare.decay.dominant_eigenvalue``)
DECAY_WALKS, DECAY_STEPS = 4, 16
#: the fraction of walked rollouts the fit holds out (``regression.fit``'s default)
HOLDOUT = 0.3


def minimum_rollouts(holdout: float = HOLDOUT) -> int:
    """The fewest rollouts whose training rows, if every one walks, can determine a row of
    (H.14) on the full state: xi (15), u (2), w (1) and the constant. Known before any work, so
    a command rejects a smaller count up front (rollouts that fall make the real count
    smaller, which only the run can tell)."""
    unknowns = N_STATE + 2 + 1 + 1
    n = unknowns
    while n - int(round(holdout * n)) < unknowns:
        n += 1
    return n


MIN_ROLLOUTS = minimum_rollouts()


def _cached_decay(model: str, key: str, cache_dir, progress: bool = False) -> dict:
    """:func:`poincare.decay.dominant_eigenvalue` on ``model``, kept beside the rollouts it
    checks (``<rollout key>.decay.json``): it depends on the same model, gait and controller,
    and a warm design should simulate nothing."""
    path = rollout_cache_dir(cache_dir) / f"{key}.decay.json"
    if path.exists():
        return json.loads(path.read_text())
    if progress:
        print(f"decay check: {DECAY_WALKS} flat walks of {DECAY_STEPS} steps on the {model} "
              "model, a few seconds", file=sys.stderr)
    decay = dominant_eigenvalue(model, walks=DECAY_WALKS, steps=DECAY_STEPS)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(json.dumps(decay))
    os.replace(tmp, path)
    return decay


@dataclass
class Identified:
    """The data, the fitted map and the numbers the design JSON reports about them."""

    dataset: Dataset
    fitted: FittedMap
    report: dict


def identify(n: int = DEFAULT_ROLLOUTS, seed: int = 0, *, model: str = "detailed",
             design_lambda: float = DESIGN_LAMBDA, n_jobs: int = -1, cache_dir=None,
             progress: bool = True,
             excited_tol: float | None = DESIGN_EXCITED_TOL, validate: bool = True,
             decay_check: bool = True, delay: float = DESIGN_DELAY, outputs=("eta",),
             weights=(1.0,), rollout_lambda: float = ROLLOUT_LAMBDA,
             u_box: float = DEFAULT_U_BOX) -> Identified:
    """Collect ``n`` rollouts (cached) at the section ``delay`` and fit (H.12) to them, with
    the output rows ``outputs`` (``regression.fit``), on the excited subspace (``excited_tol``;
    None: the full 15 states); with ``validate``, a second set over the design's W =
    [-design_lambda, design_lambda] measures the map's error there; with ``decay_check``, the
    flat-walk decay gives the dominant eigenvalue without a fit. ``rollout_lambda`` and
    ``u_box`` are the rollouts' ranges of
    d, w (m) and u, v (rad)."""
    speed = "speed" in outputs  # the rollouts walk the step u acts in to its end
    data = collect(n, seed, model=model, n_jobs=n_jobs, cache_dir=cache_dir, progress=progress,
                   label="rollouts: fit", delay=delay, rollout_lambda=rollout_lambda,
                   u_box=u_box, speed=speed)
    projection = None
    if excited_tol is not None:
        projection, _ = excited_subspace(np.vstack([data.xi_k, data.xi_next]), excited_tol)
    fitted = fit(data, holdout=HOLDOUT, projection=projection, outputs=outputs, weights=weights)
    summary = fitted.summary()
    report = {"rollouts": {"count": n, "seed": seed, "model": model, "walked": len(data.xi_k),
                           "fell": data.n_fell,
                           "fell_by_cause": {k: v for k, v in data.fell.items() if v},
                           "cache_key": data.key, "lambda": float(rollout_lambda),
                           "u_box": float(u_box), "perturbation": DEFAULT_PERTURBATION,
                           "start_scales": START_SCALES.tolist()},
              "section": {"delay": float(delay),
                          "x_star": {"left": data.x_star[0].tolist(),
                                     "right": data.x_star[1].tolist()}},
              "r2_holdout": fitted.r2_eta, **summary,
              "excited_tol": excited_tol}
    if validate:
        n_val = max(8, int(round(VALIDATION_FRACTION * n)))
        val = collect(n_val, seed + 1, model=model, rollout_lambda=design_lambda, n_jobs=n_jobs,
                      cache_dir=cache_dir, progress=progress, label="rollouts: validation",
                      delay=delay, u_box=u_box, speed=speed)
        report["validation_over_W"] = {"lambda": design_lambda, "seed": seed + 1,
                                       "fell": val.n_fell, **evaluate(fitted, val)}
    if decay_check:
        decay = _cached_decay(model, data.key, cache_dir, progress)
        ours = float(np.abs(fitted.eigenvalues[0]))
        report["decay_check"] = {**decay, "map_dominant_modulus": ours,
                                 "relative_difference": abs(ours - decay["eigenvalue"])
                                 / decay["eigenvalue"]}
    return Identified(data, fitted, report)
