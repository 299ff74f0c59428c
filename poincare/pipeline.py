"""The outer loop on the robot, end to end (App. H.2.3-H.3): rollouts -> regression ->
Theorem H.1 -> the verified gain: :func:`design_outer_loop`, or its two halves
:func:`fit_robot_map` (rollouts and regression) and :func:`design_on_map` (Theorem H.1 and the
verification), which ``python -m robustwalk.design`` calls in turn (writing the map between
them); a notebook calls either.

The steps: :func:`poincare.identify.identify` (the two-step rollouts, cached on disk, and the
least-squares map (H.12)-(H.14), fitted on the excited subspace unless ``excited_tol`` is 0),
the map as the file ``python -m lmi --system`` reads (:func:`poincare.regression.system_record`),
the Theorem H.1 design on it (:func:`lmi.synthesis.design`), its record
(:func:`lmi.record.design_record`, the fields of ``python -m lmi``) and its independent
verification (:func:`lmi.verify.verify_design`). The design record adds ``fit`` (the
regression's held-out report, ``fit.r2_holdout`` = R^2 of eta(k+1), and the gait's
eigenvalues beside the map's), ``rollouts`` (count, seed, model, walked, fell by cause, cache
key, whether the cache was hit, wall time), ``section`` (delay, x+*), ``projection`` (for a
reduced map: z = T xi) and ``map_file``.

``design_lambda`` is the W of the design (sigma_w = design_lambda/sqrt(3),
``rollouts.DESIGN_LAMBDA``); the rollouts draw their d, w from their own range
(``rollouts.ROLLOUT_LAMBDA``). The data, and so the design, do not depend on the
backend or the number of workers (:mod:`poincare.parallel`).
"""
from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from lmi import synthesis, verify
from lmi.record import design_record
from lmi.synthesis import H1Design
from lmi.system import from_dict
from poincare import identify as identification
from poincare.identify import DEFAULT_ROLLOUTS, DESIGN_EXCITED_TOL, Identified
from poincare.parallel import BackendError, backend
from poincare.regression import STATE_LABELS, compare_dominant, system_record
from poincare.rollouts import DESIGN_DELAY, DESIGN_LAMBDA, rollout_cache_dir
from poincare.variants import DEFAULT_VARIANT, Variant, design_matrices
from robustwalk.gait import GaitFileError, load_gait

GAIT_NOTE = ("gait: the design model's Poincare map at its fixed point (robustwalk.gait "
             "--check, 10 section coordinates); its state is not the regressed map's, but the "
             "dominant mode should be shared")


class FitFailed(RuntimeError):
    """The regression could not be fitted on the rollouts that walked."""


def _snapshot(directory: Path) -> dict:
    """name -> (size, mtime) of the files in ``directory`` (empty if it does not exist)."""
    try:
        return {p.name: (st.st_size, st.st_mtime_ns) for p in directory.iterdir()
                if p.is_file() and (st := p.stat())}
    except FileNotFoundError:
        return {}


def fit_record(report: dict) -> dict:
    """The regression's report as the design JSON's ``fit``: r2_holdout (held-out R^2 of
    eta(k+1)) first, then the rest of the report, and the gait's eigenvalues beside the map's
    (:func:`poincare.regression.compare_dominant`)."""
    fit = {"r2_holdout": report.get("r2_eta")}
    fit.update({k: v for k, v in report.items() if k not in ("rollouts", "x_star", "section",
                                                             "r2_holdout")})
    try:
        gait_ev = load_gait().figures["eigenvalues"]
    except (GaitFileError, KeyError) as exc:  # a report, never a reason to fail the design
        fit["gait_eigenvalues"] = None
        fit["gait_note"] = f"the stored gait's eigenvalues could not be read: {exc}"
        return fit
    fit["gait_eigenvalues"] = gait_ev
    fit["dominant_vs_gait"] = compare_dominant(report["eigenvalues"], gait_ev)
    fit["gait_note"] = GAIT_NOTE
    return fit


def section_record(report: dict) -> dict:
    """{"delay": s, "x_star": [...], "names": [...]}: the report's section when it gives one,
    else the rollouts module's default delay and the report's x+*."""
    from robustwalk.controllers.outer_section import SECTION_NAMES

    section = dict(report.get("section") or {})
    section.setdefault("delay", DESIGN_DELAY)
    section.setdefault("x_star", report.get("x_star"))
    # x+*: the readings, then their rates (per stance leg when the report gives two)
    section.setdefault("names", list(SECTION_NAMES) + [f"d{n}" for n in SECTION_NAMES])
    return section


@dataclass(frozen=True)
class RobotMap:
    """The regressed map of the robot: ``record`` as the file ``python -m lmi --system`` reads
    it, ``identified`` the rollouts and the fit, ``design_lambda`` the design's W (m),
    ``cache_hit`` whether
    every rollout came from the cache, ``rollouts`` what the design record says of them."""
    record: dict
    identified: Identified
    design_lambda: float
    cache_hit: bool
    wall_s: float
    rollouts: dict
    variant: Variant = DEFAULT_VARIANT


@dataclass(frozen=True)
class OuterLoopDesign:
    """An outer-loop design on the robot: ``record`` is the design JSON (the input of
    ``walk --controller rw+outer --gain``), ``h1`` the Theorem H.1 solution, ``map`` the map it
    was designed on."""
    record: dict
    h1: H1Design
    map: RobotMap

    @property
    def gamma_min(self) -> float:
        return self.h1.gamma_min

    @property
    def K(self) -> np.ndarray:
        return self.h1.K

    @property
    def verified(self) -> bool:
        return bool(self.record["verification"]["passed"])


def fit_robot_map(*, model: str = "detailed", rollouts: int = DEFAULT_ROLLOUTS,
                  design_lambda: float = DESIGN_LAMBDA, excited_tol: float = DESIGN_EXCITED_TOL,
                  seed: int = 0, jobs: int = -1, backend_name: str = "loky",
                  scheduler: str | None = None, cache: str | Path | None = None,
                  progress: bool = True, variant: Variant = DEFAULT_VARIANT) -> RobotMap:
    """The rollouts and the regressed map (H.12)-(H.14), in the form ``variant`` designs on
    (:func:`poincare.variants.design_matrices`); the parameters are :func:`design_outer_loop`'s.
    Raises :class:`poincare.parallel.BackendError` (before any work) or :class:`FitFailed`."""
    cache_dir = rollout_cache_dir(cache)
    tol = excited_tol or None
    before = _snapshot(cache_dir)
    t0 = time.perf_counter()
    try:
        # a degenerate fit's R^2 or error is reported as null, not warned about on stderr
        with backend(backend_name, scheduler, jobs) as n_jobs, \
                np.errstate(divide="ignore", invalid="ignore"):
            ident = identification.identify(rollouts, seed, model=model, n_jobs=n_jobs,
                                            cache_dir=cache_dir, progress=progress,
                                            excited_tol=tol, design_lambda=design_lambda,
                                            delay=variant.delay, outputs=variant.outputs,
                                            weights=variant.weights,
                                            rollout_lambda=variant.rollout_lambda,
                                            u_box=variant.u_box)
    except BackendError:
        raise
    except ValueError as exc:  # the fit: too few rollouts walked to split or fit
        raise FitFailed(f"the regression failed on {rollouts} rollouts: {exc}") from None
    wall = time.perf_counter() - t0
    f = ident.fitted
    unknowns = f.A.shape[0] + f.B.shape[1] + f.Bw.shape[1] + 1  # per row of (H.14), with c
    if f.n_train < unknowns:
        raise FitFailed(f"too few rollouts walked to fit the map: {f.n_train} training rows "
                        f"for {unknowns} unknowns per row ({ident.report['rollouts']['walked']}"
                        f" of {rollouts} walked); raise the rollout count")
    # a miss writes the dataset into the cache; a hit writes nothing
    cache_hit = _snapshot(cache_dir) == before
    # the home directory as ~: the shipped design should not carry one machine's paths
    ro = {**ident.report["rollouts"], "cache_hit": cache_hit,
          "cache_dir": str(cache_dir).replace(str(Path.home()), "~", 1),
          "wall_s": wall, "backend": backend_name, "jobs": jobs, "scheduler": scheduler}
    record = system_record(f, design_lambda=design_lambda, matrices=design_matrices(f, variant))
    record["variant"] = variant.record()
    return RobotMap(record, ident, design_lambda, cache_hit, wall, ro, variant)


def design_on_map(robot_map: RobotMap, nu_deg: float, *, solver: str = "ipm",
                  allow_scs: bool = True, map_file: str | None = None,
                  gamma_factor: float = 1.0) -> OuterLoopDesign:
    """Theorem H.1 on a regressed map at nu (deg), recorded and verified; the parameters are
    :func:`design_outer_loop`'s. Raises :class:`lmi.synthesis.SynthesisError`."""
    # the map as lmi reads it from its file (a JSON round trip leaves the floats unchanged)
    sys_ = from_dict(json.loads(json.dumps(robot_map.record)))
    lam, sigma_w = sys_.disturbance_level(robot_map.design_lambda)
    h1 = synthesis.design(sys_, math.radians(nu_deg), sigma_w, solver=solver,
                          allow_scs=allow_scs, gamma_factor=gamma_factor)
    rec = design_record(sys_, h1, lam, map_file)
    f = robot_map.identified.fitted
    report = robot_map.identified.report
    rec["fit"] = fit_record(report)
    rec["rollouts"] = dict(robot_map.rollouts)
    rec["section"] = section_record(report)
    rec["section"]["landing"] = robot_map.variant.landing
    rec["variant"] = robot_map.variant.record()
    # the inputs K moves (0 alpha^1, 1 alpha^2), as the rw+outer controller reads them
    rec["inputs"] = list(robot_map.variant.inputs)
    if f.projection is not None:
        # the matrix itself, as the rw+outer controller reads it (controllers.outer)
        rec["projection"] = f.projection
        rec["projection_info"] = {"excited_tol": report["excited_tol"],
                                  "states": int(f.projection.shape[0]),
                                  "of": list(STATE_LABELS),
                                  "note": "z = T xi, xi = (x+ - x+*, v, d) (H.11); K acts on z"}
    else:
        rec["projection"] = None
    rec["map_file"] = map_file
    rec["verification"] = verify.verify_design(rec)
    return OuterLoopDesign(rec, h1, robot_map)


def design_outer_loop(nu_deg: float, *, model: str = "detailed",
                      rollouts: int = DEFAULT_ROLLOUTS, design_lambda: float = DESIGN_LAMBDA,
                      excited_tol: float = DESIGN_EXCITED_TOL, seed: int = 0,
                      jobs: int = -1, backend_name: str = "loky", scheduler: str | None = None,
                      cache: str | Path | None = None, solver: str = "ipm",
                      allow_scs: bool = True, map_file: str | None = None,
                      progress: bool = True, variant: Variant = DEFAULT_VARIANT,
                      gamma_factor: float = 1.0) -> OuterLoopDesign:
    """The outer loop's saturated gain on the robot at nu (App. H): :func:`fit_robot_map`,
    then :func:`design_on_map`.

    Parameters
    ----------
    nu_deg : float
        Saturation level of each input, in degrees (App. H speaks of nu in deg; converted to
        rad, the units of u, in :func:`design_on_map` and nowhere else).
    model : {"detailed", "design"}
        The robot model the rollouts walk.
    rollouts : int
        Two-step rollouts of the fit (at least :data:`poincare.identify.MIN_ROLLOUTS`).
    design_lambda : float
        W = [-design_lambda, design_lambda] of the design, m; sigma_w = design_lambda/sqrt(3).
    excited_tol : float
        Fit the map on the directions whose singular value is at least this fraction of the
        largest; 0 fits the full 15-state map.
    seed : int
        Seed of the rollouts' SeedSequence.
    jobs, backend_name, scheduler
        Where the rollouts run (:func:`poincare.parallel.backend`).
    cache : path, optional
        Rollout cache directory (:func:`poincare.rollouts.rollout_cache_dir`).
    solver : {"ipm", "clarabel", "scs"}
        Theorem H.1's solver (:func:`lmi.synthesis.solve_h1`).
    allow_scs : bool
        Let the IPM and Clarabel fall back to SCS.
    map_file : str, optional
        Where the caller keeps the map: the record names it (``map_file``, ``system_file``).
    progress : bool
        Progress bars and stage lines on stderr.
    variant : poincare.variants.Variant
        The section, outputs, inputs and information of the design (default
        :data:`poincare.variants.DEFAULT_VARIANT`: eta, both inputs, the section 0.2 s into
        the step and the landing's estimate read when u is decided).
    gamma_factor : float
        1: the gain of gamma_min; above 1, the least-effort gain guaranteeing this multiple of
        gamma_min (:func:`lmi.synthesis.design`).

    Returns
    -------
    OuterLoopDesign
        Verified or not: ``verified`` (and ``record["verification"]``) says.

    Raises
    ------
    poincare.parallel.BackendError
        The backend cannot be used (before any work).
    FitFailed
        Too few rollouts walked to fit the map.
    lmi.synthesis.SynthesisError
        Theorem H.1 infeasible or in numerical trouble.
    """
    robot_map = fit_robot_map(model=model, rollouts=rollouts, design_lambda=design_lambda,
                              excited_tol=excited_tol,
                              seed=seed, jobs=jobs, backend_name=backend_name,
                              scheduler=scheduler, cache=cache, progress=progress,
                              variant=variant)
    return design_on_map(robot_map, nu_deg, solver=solver, allow_scs=allow_scs,
                         map_file=map_file, gamma_factor=gamma_factor)
