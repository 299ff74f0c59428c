"""Rollouts -> regression -> the map the LMIs are solved on: the one entry point of
``python -m robustwalk.design`` (App. H.2.3). What the protocol is, and why, is in
:mod:`poincare.rollouts` and :mod:`poincare.regression`; this module only strings them
together and reports."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from poincare.regression import FittedMap, excited_subspace, fit
from poincare.rollouts import Dataset, collect

#: the rollout count ``design`` uses by default
DEFAULT_ROLLOUTS = 400


@dataclass
class Identified:
    """The data, the fitted map and the numbers the design JSON reports about them."""

    dataset: Dataset
    fitted: FittedMap
    report: dict


def identify(n: int = DEFAULT_ROLLOUTS, seed: int = 0, *, model: str = "detailed",
             n_jobs: int = -1, cache_dir=None, progress: bool = True,
             excited_tol: float | None = None) -> Identified:
    """Collect ``n`` rollouts (cached) and fit (H.12) to them; with ``excited_tol`` the map is
    fitted on the excited subspace (:func:`poincare.regression.excited_subspace`)."""
    data = collect(n, seed, model=model, n_jobs=n_jobs, cache_dir=cache_dir, progress=progress)
    projection = None
    if excited_tol is not None:
        projection, _ = excited_subspace(np.vstack([data.xi_k, data.xi_next]), excited_tol)
    fitted = fit(data, projection=projection)
    report = {"rollouts": {"count": n, "seed": seed, "model": model, "walked": len(data.xi_k),
                           "fell": data.n_fell, "fell_by_cause": dict(data.fell),
                           "cache_key": data.key},
              "x_star": data.x_star.tolist(),
              **fitted.summary()}
    return Identified(data, fitted, report)
