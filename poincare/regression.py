"""The linearised Poincare map by least squares (App. H.2.3.2, (H.12)-(H.14)).

From the rollouts' (xi(k), u(k), w(k), xi(k+1), eta(k+1)) (:mod:`poincare.rollouts`):

* (H.13)-(H.14): [A B Bw c] = X_{k+1} [X_k; U_k; W_k; 1]^+ on the training rows. The constant
  column c is there because x+* is the nominal rollout's reading, not the exact fixed point; it
  is reported (:attr:`FittedMap.offset`) and left out of the written map: (H.12) has no offset,
  and a constant input shifts the equilibrium, not the gain from w to y.
* The pseudoinverse is taken of the column-scaled regressor (each column divided by its RMS):
  xi mixes rad, motor rad/s in the tens and m in the hundredths, and a relative ``rcond``
  on the raw matrix would cut the columns with small units, not the directions the data do not
  excite. The scaling is undone in the reported matrices.
* (H.10)-(H.12): y(k) = eta(k) - eta* = C xi(k) + D u(k) + E w(k). eta is a linear function of
  the same reading (eta = -dq_LA_st - dq_T / 2), so C is fitted by least squares of eta(k+1) on
  xi(k+1) (exact up to rounding on the rollouts; compare :func:`eta_row`) and D = E = 0: u(k)
  and w(k) act after the reading.
* Other output rows (``outputs``): ``"speed"``, the hip's mean speed over the step u(k) acts in
  (``Dataset.speed_u``) minus its nominal value, times a weight (rad/s per m/s, so that gamma
  keeps eta's units), regressed on [xi(k), u(k), w(k), 1]: its D and E are what u(k) and the
  landing w(k) do to that step's speed, which the LMIs see directly.
* The rows are split into training and held-out sets by a seeded permutation; R^2 and the
  one-step error are measured on the held-out rows, which the fit never saw.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from poincare.rollouts import DESIGN_LAMBDA, N_STATE, SECTION_NAMES, Dataset

#: relative cut of the scaled regressor's singular values in the pseudoinverse (numpy's
#: ``rcond`` of ``pinv``): below it a direction counts as not excited
RCOND = 1e-8
#: a singular value below this fraction of the largest marks a direction the data barely
#: excite (the default of the projection, :func:`excited_subspace`)
EXCITED_TOL = 1e-3
#: the output rows a map can carry: eta (H.10) and the speed of the step u(k) acts in
OUTPUTS = ("eta", "speed")
#: the units of a robot map's y (eta, (H.10), and the speed row, weighted into eta's units), of
#: its w (the landing's height change) and so of its gamma, the L2 gain from w to y (H.16)
Y_UNIT, W_UNIT = "rad/s", "m"
GAMMA_UNIT = f"({Y_UNIT})/{W_UNIT}"
#: the names of xi's coordinates (H.11)
STATE_LABELS = ([f"{n} - *" for n in SECTION_NAMES] + [f"d{n} - *" for n in SECTION_NAMES]
                + ["v_alpha1", "v_alpha2", "d"])


def eta_row() -> np.ndarray:
    """(H.10) as a row on xi: eta = -dq_LA_st - dq_T / 2 (theta = pi - q_LA_st - q_T, (5.5))."""
    row = np.zeros(N_STATE)
    rates = len(SECTION_NAMES)
    row[rates + SECTION_NAMES.index("q_LA_st")] = -1.0
    row[rates + SECTION_NAMES.index("q_T")] = -0.5
    return row


def r_squared(true: np.ndarray, pred: np.ndarray) -> np.ndarray:
    """1 - sum (true - pred)^2 / sum (true - mean true)^2, per column (nan for a column that
    does not vary)."""
    true, pred = np.asarray(true, float), np.asarray(pred, float)
    if true.ndim == 1:
        true, pred = true[:, None], pred.reshape(-1, 1)
    ss_res = np.sum((true - pred) ** 2, axis=0)
    ss_tot = np.sum((true - true.mean(axis=0)) ** 2, axis=0)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(ss_tot > 0, 1.0 - ss_res / ss_tot, np.nan)


def relative_error(true: np.ndarray, pred: np.ndarray) -> float:
    """||pred - true|| / ||true - mean true|| (Frobenius, over all rows and columns)."""
    true, pred = np.asarray(true, float), np.asarray(pred, float)
    return float(np.linalg.norm(pred - true) / np.linalg.norm(true - true.mean(axis=0)))


def split(n: int, holdout: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """(training rows, held-out rows): a permutation seeded by ``seed``, the last
    round(holdout n) rows held out."""
    if not 0.0 < holdout < 1.0:
        raise ValueError(f"holdout must be in (0, 1), not {holdout!r}")
    order = np.random.default_rng(seed).permutation(n)
    n_out = int(round(holdout * n))
    if n_out < 1 or n - n_out < 1:
        raise ValueError(f"{n} rows cannot be split with holdout {holdout}")
    return np.sort(order[: n - n_out]), np.sort(order[n - n_out:])


def scaled_lstsq(regressor: np.ndarray, target: np.ndarray, rcond: float = RCOND):
    """Theta with target ~ regressor @ Theta, by the pseudoinverse of the regressor with each
    column divided by its RMS (1 for a zero column); returns (Theta in the original units,
    singular values of the scaled regressor)."""
    scale = np.sqrt(np.mean(regressor ** 2, axis=0))
    scale = np.where(scale > 0, scale, 1.0)
    scaled = regressor / scale
    theta = np.linalg.pinv(scaled, rcond=rcond) @ target
    # undo the scaling: Theta_scaled multiplies x / s, so Theta = Theta_scaled / s per row
    theta = theta / (scale[:, None] if theta.ndim == 2 else scale)
    return theta, np.linalg.svd(scaled, compute_uv=False)


@dataclass
class FittedMap:
    """(H.12) from (H.14), with what the held-out rows say of it."""

    A: np.ndarray  # (n, n)
    B: np.ndarray  # (n, 2)
    Bw: np.ndarray  # (n, 1)
    C: np.ndarray  # (p, n), one row per output
    D: np.ndarray  # (p, 2)
    E: np.ndarray  # (p, 1)
    offset: np.ndarray  # (n,) the constant column c, not part of (H.12)
    singular_values: np.ndarray  # of the scaled [X_k; U_k; W_k; 1]^T, descending
    r2_state: np.ndarray  # (n,) held-out R^2 of each coordinate of xi(k+1)
    r2_eta: float  # held-out R^2 of eta(k+1) predicted as C (A xi + B u + Bw w + c)
    relative_error: float  # held-out ||pred - true|| / ||true - mean|| of xi(k+1)
    c_residual: float  # max |eta - C xi - eta*| over all rows: how exactly C gives (H.10)
    n_train: int
    n_holdout: int
    state_labels: list = field(default_factory=lambda: list(STATE_LABELS))
    #: (r, 15) rows T with z = T xi the reduced state, None when the full state is kept
    projection: np.ndarray | None = None
    #: the output rows of C, D, E (names of :data:`OUTPUTS`) and their weights
    outputs: tuple = ("eta",)
    weights: tuple = (1.0,)
    #: held-out R^2 of each output row (eta's as predicted through the map, the others directly)
    r2_outputs: dict = field(default_factory=dict)
    #: (1, n) eta(k) - eta* = C_eta xi(k), kept for the reports whatever the outputs are
    C_eta: np.ndarray | None = None

    @property
    def eigenvalues(self) -> np.ndarray:
        """Eigenvalues of A, largest modulus first."""
        ev = np.linalg.eigvals(self.A)
        return ev[np.argsort(-np.abs(ev))]

    def predict(self, xi: np.ndarray, u: np.ndarray, w: np.ndarray) -> np.ndarray:
        """A xi + B u + Bw w + c, one row per sample."""
        return (np.asarray(xi) @ self.A.T + np.asarray(u) @ self.B.T
                + np.asarray(w).reshape(-1, 1) @ self.Bw.T + self.offset)

    def summary(self) -> dict:
        """The report as plain numbers."""
        ev = self.eigenvalues
        return {"n_train": self.n_train, "n_holdout": self.n_holdout,
                "r2_eta": self.r2_eta, "r2_state": dict(zip(self.state_labels,
                                                            self.r2_state.tolist())),
                "relative_error": self.relative_error, "c_residual": self.c_residual,
                "singular_values": self.singular_values.tolist(),
                "eigenvalues": [[float(z.real), float(z.imag)] for z in ev],
                "spectral_radius": float(np.abs(ev).max()),
                "offset": self.offset.tolist(),
                "reduced": None if self.projection is None else int(self.projection.shape[0]),
                "outputs": list(self.outputs), "output_weights": list(self.weights),
                "r2_outputs": dict(self.r2_outputs)}


def _regressor(xi, u, w) -> np.ndarray:
    return np.column_stack([xi, u, np.asarray(w).reshape(-1, 1), np.ones(len(xi))])


def fit(dataset: Dataset, holdout: float = 0.3, seed: int = 0, *,
        rcond: float = RCOND, projection: np.ndarray | None = None,
        outputs: tuple = ("eta",), weights: tuple | None = None) -> FittedMap:
    """(H.13)-(H.14) on a seeded training split of ``dataset``, C from (H.10) (see the module
    docstring); R^2 and the one-step error on the held-out rows. With ``projection`` T (r, n)
    the map is fitted on the reduced state z = T xi (both sides; :func:`excited_subspace`),
    and C on z(k+1), so ``c_residual`` says whether z still carries eta. ``outputs`` names the
    rows of y (:data:`OUTPUTS`), ``weights`` multiplies each (default 1)."""
    outputs = tuple(outputs)
    weights = tuple(float(x) for x in (weights if weights is not None else [1.0] * len(outputs)))
    if not outputs or any(o not in OUTPUTS for o in outputs) or len(set(outputs)) < len(outputs):
        raise ValueError(f"outputs must be distinct names of {OUTPUTS}, not {outputs!r}")
    if len(weights) != len(outputs) or not all(w_ > 0 for w_ in weights):
        raise ValueError("give one positive weight per output")
    xi, u, w = dataset.xi_k, dataset.u_k, np.asarray(dataset.w_k).reshape(-1)
    xi_next, eta_next = dataset.xi_next, np.asarray(dataset.eta_next).reshape(-1)
    if projection is not None:
        xi, xi_next = xi @ projection.T, xi_next @ projection.T
    n_state, m = xi.shape[1], u.shape[1]
    train, held = split(len(xi), holdout, seed)
    regressor = _regressor(xi, u, w)
    theta, singular_values = scaled_lstsq(regressor[train], xi_next[train], rcond)
    A, B = theta[:n_state].T, theta[n_state:n_state + m].T
    Bw, offset = theta[n_state + m:n_state + m + 1].T, theta[-1]
    # y(k) of the same reading: eta(k+1) on xi(k+1) with a constant for eta*; D = E = 0
    c_theta, _ = scaled_lstsq(np.column_stack([xi_next[train], np.ones(len(train))]),
                              eta_next[train], rcond)
    C_eta = c_theta[:n_state].reshape(1, -1)
    eta_star = float(c_theta[-1])
    c_residual = float(np.max(np.abs(xi_next @ C_eta[0] + eta_star - eta_next)))
    pred = regressor[held] @ theta
    r2_eta = float(r_squared(eta_next[held], pred @ C_eta[0] + eta_star)[0])
    rows_C, rows_D, rows_E, r2_outputs = [], [], [], {}
    for name, weight in zip(outputs, weights):
        if name == "eta":
            rows_C.append(weight * C_eta[0])
            rows_D.append(np.zeros(m))
            rows_E.append(np.zeros(1))
            r2_outputs[name] = r2_eta
            continue
        speed = None if dataset.speed_u is None else np.asarray(dataset.speed_u, float)
        if speed is None or speed.shape != (len(xi),) or not np.all(np.isfinite(speed)):
            raise ValueError("the rollouts carry no step speed (speed_u): collect them with "
                             "speed=True")
        s_theta, _ = scaled_lstsq(regressor[train], speed[train], rcond)
        rows_C.append(weight * s_theta[:n_state])
        rows_D.append(weight * s_theta[n_state:n_state + m])
        rows_E.append(weight * s_theta[n_state + m:n_state + m + 1])
        r2_outputs[name] = float(r_squared(speed[held], regressor[held] @ s_theta)[0])
    fitted = FittedMap(A, B, Bw, np.array(rows_C), np.array(rows_D), np.array(rows_E), offset,
                       singular_values, r_squared(xi_next[held], pred), r2_eta,
                       relative_error(xi_next[held], pred), c_residual, len(train), len(held),
                       outputs=outputs, weights=weights, r2_outputs=r2_outputs, C_eta=C_eta)
    if projection is not None:
        fitted.state_labels, fitted.projection = [f"z{i}" for i in range(n_state)], projection
    elif n_state != len(STATE_LABELS):
        fitted.state_labels = [f"xi{i}" for i in range(n_state)]
    return fitted


def excited_subspace(xi: np.ndarray, tol: float = EXCITED_TOL) -> tuple[np.ndarray, np.ndarray]:
    """(T, L): z = T xi keeps the directions of xi that the rows ``xi`` excite, those whose
    singular value of the RMS-scaled rows is at least ``tol`` times the largest, and xi = L z
    gives them back. With S the column scales and V_r the kept right singular vectors,
    T = V_r^T S^-1 and L = S V_r, so T L = I and L T xi = xi for xi in the excited span."""
    scale = np.sqrt(np.mean(xi ** 2, axis=0))
    scale = np.where(scale > 0, scale, 1.0)
    _, s, vt = np.linalg.svd(xi / scale, full_matrices=False)
    keep = s >= tol * s[0]
    return vt[keep] / scale, (vt[keep] * scale).T


def compare_dominant(eigenvalues, reference, count: int = 3) -> dict:
    """The ``count`` largest moduli of ``eigenvalues`` (complex numbers, or [re, im] pairs as
    ``gait --check --json`` writes them) beside those of ``reference``, and the relative
    difference of the largest: a report of how closely two maps' dominant modes agree."""
    def moduli(ev):
        ev = np.asarray(ev)
        ev = ev[:, 0] + 1j * ev[:, 1] if ev.ndim == 2 else ev.astype(complex)
        return np.sort(np.abs(ev))[::-1][:count]

    ours, theirs = moduli(eigenvalues), moduli(reference)
    return {"moduli": ours.tolist(), "reference_moduli": theirs.tolist(),
            "dominant_relative_difference": float(abs(ours[0] - theirs[0]) / theirs[0])}


def system_record(fitted: FittedMap, *, design_lambda: float = DESIGN_LAMBDA,
                  matrices: dict | None = None) -> dict:
    """The map (H.12) as the file ``python -m lmi --system`` reads it: A, B, Bw, C, D, E,
    lambda (the design's W = [-design_lambda, design_lambda], m), the state labels, and the
    fit's report under ``fit`` (not read by lmi). ``matrices`` (A, B, Bw, C, D, E,
    state_labels) replaces the fitted ones: the map a variant is designed on
    (``poincare.variants.design_matrices``)."""
    mats = matrices or {"A": fitted.A, "B": fitted.B, "Bw": fitted.Bw, "C": fitted.C,
                        "D": fitted.D, "E": fitted.E, "state_labels": fitted.state_labels}
    obj = {k: np.asarray(mats[k]).tolist() for k in ("A", "B", "Bw", "C", "D", "E")}
    obj.update({"lambda": float(design_lambda), "state_labels": list(mats["state_labels"]),
                "fit": fitted.summary()})
    if fitted.projection is not None:
        obj["projection"] = fitted.projection.tolist()
    return obj


def evaluate(fitted: FittedMap, dataset: Dataset) -> dict:
    """How well ``fitted`` predicts rollouts it never saw (all rows of ``dataset``): R^2 of
    eta(k+1) and of each coordinate, and the relative one-step error, in the fitted map's own
    coordinates (its projection applied). eta* is re-estimated as the mean residual, since
    the fit's constant is not part of (H.12)."""
    xi, xi_next = dataset.xi_k, dataset.xi_next
    if fitted.projection is not None:
        xi, xi_next = xi @ fitted.projection.T, xi_next @ fitted.projection.T
    pred = fitted.predict(xi, dataset.u_k, dataset.w_k)
    eta = np.asarray(dataset.eta_next, float).reshape(-1)
    c_eta = (fitted.C if fitted.C_eta is None else fitted.C_eta)[0]
    eta_pred = pred @ c_eta
    eta_pred = eta_pred + np.mean(eta - xi_next @ c_eta)
    out = {"rows": int(len(xi)), "r2_eta": float(r_squared(eta, eta_pred)[0]),
           "r2_state": r_squared(xi_next, pred).tolist(),
           "relative_error": relative_error(xi_next, pred)}
    if "speed" in fitted.outputs and dataset.speed_u is not None:
        # the speed row's prediction, its constant re-estimated as eta*'s is
        i = fitted.outputs.index("speed")
        speed = np.asarray(dataset.speed_u, float) * fitted.weights[i]
        s_pred = (xi @ fitted.C[i] + np.asarray(dataset.u_k) @ fitted.D[i]
                  + np.asarray(dataset.w_k).reshape(-1) * fitted.E[i, 0])
        out["r2_speed"] = float(r_squared(speed, s_pred + np.mean(speed - s_pred))[0])
    return out
