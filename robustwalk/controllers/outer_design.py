"""The outer loop's design file, one owner: :class:`OuterDesign` reads, checks and writes the
JSON that ``python -m robustwalk.design`` makes (the "gain" of ``--gain FILE``; the package
ships one, ``robustwalk/data/outer_design.json``), and :class:`DesignFileError` is the one
exception a design that cannot be used raises, its message one line.

The fields the controller reads (``controllers.outer``, "The design"): ``K`` (len(inputs) x
(r + landing)), optional ``projection`` (r x 15; absent: r = 15 and T = I), ``nu_rad`` (rad; if
absent ``nu_deg``, degrees), optional ``inputs``, ``section`` = {``delay``: s >= 0, ``x_star``:
12 numbers, or one list per stance leg, optional ``landing``: bool}. Every other field (the
map, gamma_min, the fit, the rollouts, the verification: ``lmi.record``,
``poincare.pipeline``) is kept as read in :attr:`OuterDesign.record`.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from robustwalk.controllers.outer_section import N_SECTION, N_STATE
from robustwalk.controllers.update_law import N_INPUTS


class DesignFileError(ValueError):
    """An outer-loop design that cannot be used (missing, unreadable, malformed or mis-shaped);
    the message is one line and names the file and the field."""


#: the package's default design file (made by ``python -m robustwalk.design``), and its map
#: (``<stem>.map.json``, the file ``python -m lmi --system`` and ``studies.tradeoff`` read)
DEFAULT_DESIGN = Path(__file__).resolve().parents[1] / "data" / "outer_design.json"
DEFAULT_MAP = DEFAULT_DESIGN.with_name("outer_design.map.json")
#: how to make them
MAKE_DESIGN = "python -m robustwalk.design --nu 5.14 --out robustwalk/data/outer_design.json"


def shipped_design() -> Path | None:
    """The robot's shipped design JSON, None until it is generated."""
    return DEFAULT_DESIGN if DEFAULT_DESIGN.is_file() else None


def shipped_map() -> Path | None:
    """The robot's shipped map, None until it is generated."""
    return DEFAULT_MAP if DEFAULT_MAP.is_file() else None


def _matrix(value, key: str, shape_text: str) -> np.ndarray:
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"design key {key!r} must be a numeric {shape_text}") from None
    if not np.all(np.isfinite(a)):
        raise ValueError(f"design key {key!r} must be finite")
    return a


def _inputs(design: dict) -> list[int]:
    inputs = design.get("inputs")
    if inputs is None:
        return list(range(N_INPUTS))
    if (not isinstance(inputs, list) or not inputs
            or any(not isinstance(i, int) or isinstance(i, bool) for i in inputs)
            or inputs != sorted(set(inputs)) or inputs[0] < 0 or inputs[-1] >= N_INPUTS):
        raise ValueError(f"design key 'inputs' must list distinct input indices in "
                         f"0..{N_INPUTS - 1} in order, not {inputs!r}")
    return inputs


def parse_design(design: dict) -> dict:
    """Check a design dict; returns {"K" (len(inputs), r + landing), "T" (r, 15), "nu" (rad,
    scalar or (2,)), "delay" (s), "x_star" (12,), "inputs", "landing"}. A missing or
    mis-shaped field raises ValueError naming it."""
    if not isinstance(design, dict):
        raise ValueError("the design must be a JSON object")
    if "K" not in design:
        raise ValueError("design key 'K' is missing")
    inputs = _inputs(design)
    sec = design.get("section")
    landing = isinstance(sec, dict) and sec.get("landing", False)
    if not isinstance(landing, bool):
        raise ValueError("design key 'section.landing' must be true or false")
    K = _matrix(design["K"], "K", f"{len(inputs)} x r matrix")
    if K.ndim != 2 or K.shape[0] != len(inputs) or K.shape[1] < 1 + landing:
        raise ValueError(f"design key 'K' must be {len(inputs)} x r (one row per input), "
                         f"not {K.shape}")
    r = K.shape[1] - landing
    if design.get("projection") is not None:
        T = _matrix(design["projection"], "projection", f"r x {N_STATE} matrix")
        if T.shape != (r, N_STATE):
            raise ValueError(f"design key 'projection' must be {r} x {N_STATE} (K is "
                             f"{K.shape[0]} x {K.shape[1]}), not {T.shape}")
    else:
        if r != N_STATE:
            raise ValueError(f"design key 'K' must be {len(inputs)} x {N_STATE + landing} "
                             f"without a 'projection', not {K.shape}")
        T = np.eye(N_STATE)
    if "nu_rad" in design:
        nu = _matrix(design["nu_rad"], "nu_rad", "number or 2 numbers (rad)")
        key = "nu_rad"
    elif "nu_deg" in design:
        nu = np.radians(_matrix(design["nu_deg"], "nu_deg", "number or 2 numbers (deg)"))
        key = "nu_deg"
    else:
        raise ValueError("design key 'nu_rad' (or 'nu_deg') is missing")
    if nu.shape not in ((), (N_INPUTS,)) or np.any(nu <= 0.0):
        raise ValueError(f"design key {key!r} must be one positive number or {N_INPUTS}")
    if not isinstance(sec, dict):
        raise ValueError("design key 'section' ({'delay': s, 'x_star': [12 numbers]}) is missing")
    if "delay" not in sec:
        raise ValueError("design key 'section.delay' is missing")
    delay = _matrix(sec["delay"], "section.delay", "number (s)")
    if delay.shape != () or float(delay) < 0.0:
        raise ValueError("design key 'section.delay' must be one number >= 0 (s)")
    if landing and float(delay) == 0.0:
        raise ValueError("design key 'section.landing' needs a delayed section (delay > 0)")
    if "x_star" not in sec:
        raise ValueError("design key 'section.x_star' is missing")
    raw = sec["x_star"]
    # one x+* for both legs, or one per physical stance leg (the detailed model's orbit is
    # period two: the measured robot's legs differ, Table 4.2)
    per_leg = raw if isinstance(raw, dict) else {"left": raw, "right": raw}
    x_star = {}
    for leg in ("left", "right"):
        if leg not in per_leg:
            raise ValueError(f"design key 'section.x_star.{leg}' is missing")
        x = _matrix(per_leg[leg], "section.x_star", f"list of {N_SECTION} numbers")
        if x.shape != (N_SECTION,):
            raise ValueError(f"design key 'section.x_star' must have {N_SECTION} numbers per "
                             f"leg, not shape {x.shape}")
        x_star[leg] = x
    return {"K": K, "T": T, "nu": nu, "delay": float(delay), "x_star": x_star,
            "inputs": inputs, "landing": landing}


@dataclass(frozen=True, eq=False)
class OuterDesign:
    """An outer-loop design, checked once: the numbers the controller walks with and the record
    as read. Build it with :meth:`load` (a file, or the shipped design) or :meth:`from_record`
    (a dict, e.g. ``lmi``'s or ``poincare.pipeline``'s record)."""

    K: np.ndarray  # (len(inputs), r + landing), u units per state unit
    T: np.ndarray  # (r, 15): z = T xi (identity without a projection)
    nu: np.ndarray  # rad, scalar or one per input: the saturation
    delay: float  # s into the step: the section
    x_star: dict  # {"left", "right"}: x+* (12,) per stance leg
    inputs: list  # the inputs K moves (0 alpha^1, 1 alpha^2)
    landing: bool  # the gain also reads the landing that begins the step u(k) acts in
    record: dict  # the JSON as read
    source: str | None = None  # the file read; None for a record given in code

    @classmethod
    def from_record(cls, record: dict, source: str | None = None) -> "OuterDesign":
        """Check ``record`` (:func:`parse_design`); DesignFileError naming ``source``."""
        try:
            d = parse_design(record)
        except ValueError as exc:
            raise DesignFileError(f"gain file {source}: {exc}" if source else str(exc)) from None
        return cls(record=record, source=source, **d)

    @classmethod
    def load(cls, path=None) -> "OuterDesign":
        """The design in ``path`` (None: the shipped design, or an error saying how to make it)."""
        if path is None:
            if not DEFAULT_DESIGN.is_file():
                raise DesignFileError(f"rw+outer needs a design: none at {DEFAULT_DESIGN}; make "
                                      f"it with `{MAKE_DESIGN}` or give --gain FILE")
            path = DEFAULT_DESIGN
        p = Path(path)
        if not p.is_file():
            raise DesignFileError(f"gain file not found: {path}")
        try:
            record = json.loads(p.read_text())
        except (json.JSONDecodeError, UnicodeDecodeError) as exc:
            raise DesignFileError(f"malformed gain file {path}: "
                                  f"{exc.msg if hasattr(exc, 'msg') else exc}") from None
        except OSError as exc:
            raise DesignFileError(f"cannot read gain file {path}: {exc.strerror}") from None
        return cls.from_record(record, source=str(path))

    @property
    def gamma_min(self) -> float | None:
        """gamma_min of Theorem H.1 (units of y per unit of w), None where the record has none;
        DesignFileError if it is not a positive number."""
        g = self.record.get("gamma_min")
        if g is None:
            return None
        if not (isinstance(g, (int, float)) and math.isfinite(g) and g > 0):
            raise DesignFileError(f"gain file {self.source}: gamma_min must be a positive number")
        return float(g)

    def save(self, path) -> None:
        """Write the record to ``path`` atomically (a temporary file in the same directory,
        then a rename: no half-written design)."""
        path = Path(path)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
        try:
            with os.fdopen(fd, "w") as fh:
                json.dump(self.record, fh, indent=1)
                fh.write("\n")
            os.replace(tmp, path)
        except BaseException:
            if os.path.exists(tmp):
                os.unlink(tmp)
            raise


def load_design(gain=None) -> OuterDesign:
    """``gain`` as a design: an :class:`OuterDesign` (returned as is), a record dict, a path,
    or None for the shipped design."""
    if isinstance(gain, OuterDesign):
        return gain
    if isinstance(gain, dict):
        return OuterDesign.from_record(gain)
    return OuterDesign.load(gain)


__all__ = ["OuterDesign", "DesignFileError", "load_design", "parse_design", "DEFAULT_DESIGN",
           "DEFAULT_MAP", "MAKE_DESIGN", "shipped_design", "shipped_map"]
