"""The linear-map file: a discrete LTI model (H.12) with saturated input u.

JSON object with
  A (n x n), B (n x m), Bw (n x q), C (p x n)         required
  D (p x m), E (p x q)                                 optional, zero if absent
  state_labels (n strings)                             optional
  lambda   w uniform in [-lambda, lambda] (App. H.2.1)  optional
  sigma_w  standard deviation of w used in (H.21)       optional
If only ``lambda`` is given, sigma_w = lambda / sqrt(3) (std of a uniform law);
if only ``sigma_w`` is given, lambda = sqrt(3) sigma_w. A 1-D list for Bw is read
as one column and for C as one row (the thesis's single w and single y).
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import numpy as np


class MapFileError(ValueError):
    """Bad linear-map input; the message is one line fit for the command line."""


@dataclass(frozen=True)
class LinearMap:
    A: np.ndarray
    B: np.ndarray
    Bw: np.ndarray
    C: np.ndarray
    D: np.ndarray
    E: np.ndarray
    lam: float | None = None
    sigma_w: float | None = None
    state_labels: list[str] | None = field(default=None)

    @property
    def n(self) -> int:
        return self.A.shape[0]

    @property
    def m(self) -> int:
        return self.B.shape[1]

    @property
    def q(self) -> int:
        return self.Bw.shape[1]

    @property
    def p(self) -> int:
        return self.C.shape[0]

    def disturbance_level(self, lam: float | None = None) -> tuple[float, float]:
        """(lambda, sigma_w): an explicit ``lam`` wins over the file's values."""
        if lam is not None:
            if not (math.isfinite(lam) and lam > 0):
                raise MapFileError(f"lambda must be a positive finite number, got {lam}")
            return float(lam), float(lam) / math.sqrt(3.0)
        if self.sigma_w is not None:
            lam_ = self.lam if self.lam is not None else math.sqrt(3.0) * self.sigma_w
            return float(lam_), float(self.sigma_w)
        if self.lam is not None:
            return float(self.lam), float(self.lam) / math.sqrt(3.0)
        raise MapFileError("the system file gives neither lambda nor sigma_w; pass --lambda")


def _matrix(obj: dict, key: str, *, vector_as: str | None = None) -> np.ndarray:
    try:
        arr = np.asarray(obj[key], dtype=float)
    except (TypeError, ValueError):
        raise MapFileError(f"'{key}' is not a numeric matrix") from None
    if arr.ndim == 1 and vector_as == "column":
        arr = arr[:, None]
    elif arr.ndim == 1 and vector_as == "row":
        arr = arr[None, :]
    elif arr.ndim == 0:
        arr = arr.reshape(1, 1)
    if arr.ndim != 2:
        raise MapFileError(f"'{key}' must be a 2-D matrix, got {arr.ndim}-D")
    if arr.size == 0:
        raise MapFileError(f"'{key}' is empty")
    if not np.all(np.isfinite(arr)):
        raise MapFileError(f"'{key}' has non-finite entries")
    return arr


def from_dict(obj: dict) -> LinearMap:
    """Validate shapes and finiteness; raise MapFileError with a one-line message."""
    if not isinstance(obj, dict):
        raise MapFileError("the system file must hold a JSON object")
    for key in ("A", "B", "Bw", "C"):
        if key not in obj:
            raise MapFileError(f"the system file lacks '{key}'")
    A = _matrix(obj, "A")
    B = _matrix(obj, "B", vector_as="column")
    Bw = _matrix(obj, "Bw", vector_as="column")
    C = _matrix(obj, "C", vector_as="row")
    n = A.shape[0]
    if A.shape != (n, n):
        raise MapFileError(f"A must be square, got {A.shape[0]}x{A.shape[1]}")
    if B.shape[0] != n:
        raise MapFileError(f"B has {B.shape[0]} rows, A has {n}")
    if Bw.shape[0] != n:
        raise MapFileError(f"Bw has {Bw.shape[0]} rows, A has {n}")
    if C.shape[1] != n:
        raise MapFileError(f"C has {C.shape[1]} columns, A has {n}")
    m, q, p = B.shape[1], Bw.shape[1], C.shape[0]
    D = _matrix(obj, "D", vector_as="row") if obj.get("D") is not None else np.zeros((p, m))
    E = _matrix(obj, "E", vector_as="row") if obj.get("E") is not None else np.zeros((p, q))
    if D.shape != (p, m):
        raise MapFileError(f"D must be {p}x{m}, got {D.shape[0]}x{D.shape[1]}")
    if E.shape != (p, q):
        raise MapFileError(f"E must be {p}x{q}, got {E.shape[0]}x{E.shape[1]}")
    lam = obj.get("lambda")
    sigma_w = obj.get("sigma_w")
    for name, val in (("lambda", lam), ("sigma_w", sigma_w)):
        if val is not None and not (isinstance(val, (int, float)) and math.isfinite(val)
                                    and val > 0):
            raise MapFileError(f"'{name}' must be a positive finite number, got {val!r}")
    labels = obj.get("state_labels")
    if labels is not None and (not isinstance(labels, list) or len(labels) != n
                               or not all(isinstance(s, str) for s in labels)):
        raise MapFileError(f"'state_labels' must be a list of {n} strings")
    return LinearMap(A, B, Bw, C, D, E,
                     None if lam is None else float(lam),
                     None if sigma_w is None else float(sigma_w), labels)


def load_system(path: str | Path) -> LinearMap:
    """Read and validate a linear-map JSON file."""
    path = Path(path)
    try:
        text = path.read_text()
    except FileNotFoundError:
        raise MapFileError(f"system file not found: {path}") from None
    except OSError as exc:
        raise MapFileError(f"cannot read {path}: {exc.strerror}") from None
    try:
        obj = json.loads(text)
    except json.JSONDecodeError as exc:
        raise MapFileError(f"malformed JSON in {path}: {exc.msg} at line {exc.lineno}") from None
    return from_dict(obj)


def load_system_and_disturbance(path: str | Path | None, lam: float | None = None):
    """The map in ``path`` (the shipped example if None) and its disturbance level
    (lambda, sigma_w), ``lam`` overriding the file's. Raises MapFileError on bad input."""
    sys_ = load_system(path if path is not None else example_system_path())
    lam_, sigma_w = sys_.disturbance_level(lam)
    return sys_, lam_, sigma_w


def example_system_path() -> Path:
    """The shipped 24-state example map (see lmi/data/make_example.py)."""
    return Path(str(resources.files("lmi").joinpath("data/example_system.json")))
