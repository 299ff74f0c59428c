"""Piecewise-flat ground profiles: flat segments joined by vertical risers.

Conventions (SI units; x forward, y up, as in the sagittal plane of the thesis, Fig. 3.2):

* A terrain is a list of segments.  Segment ``i`` has height ``heights[i]`` and covers
  ``[x_starts[i], x_starts[i+1])``; the first segment extends to ``-inf`` whatever its
  ``x_starts[0]`` (that value only anchors the profile), the last one to ``+inf``.
* A riser is the vertical face at ``x_starts[i]`` (``i >= 1``) between two segments of
  different height.  At a riser ``x`` exactly, the height is that of the segment starting there.
* The robot starts at x = 0 on the run-in, at whatever height the ground has there;
  ``step:H`` and every course put their first riser about 1 m ahead (x = 1.0; the trip
  courses between 0.85 and 1.11 m, where the swing leg meets it in a chosen phase), as in the
  blind tests of Chs. V-VII.
* A riser is at most :data:`MAX_RISER` (0.5 m) and a height at most :data:`MAX_HEIGHT`
  (100 m) either way; every constructor refuses more with a one-line ``ValueError``.

The contact rule of :func:`penetration` feeds the compliant ground model (3.22)-(3.26), which
needs a penetration depth and the direction of the surface that was penetrated (Fig. 3.2).
The top corners of the rises (:meth:`Terrain.edge_points`) are what presses on the front of a
shin (the shin contact switch, Fig. 2.8 and Sec. 6.2). A drop's corner cannot: its face looks
forward, so a shin that moves forward meets it only with its back.

This module imports nothing else of the package (it depends only on numpy, numba and the
standard library).
"""
from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass
from numbers import Integral, Real
from pathlib import Path

import numba
import numpy as np

__all__ = ["COURSES", "Terrain", "flat", "from_profile", "height_at", "load_profile",
           "parse_terrain", "penetration", "random_terrain", "random_spec", "parse_height_range",
           "H4_HEIGHTS", "H4_RISERS", "read_json_file", "segment_index", "step"]

#: Where the first riser of ``step:H`` and of every course stands (m): "about 1 m ahead".
FIRST_RISER_X = 1.0
#: The tallest riser a terrain may have (m): half of MABEL's 1 m leg, beyond which no step up
#: or down can be walked (the thesis's tallest is the 20 cm step-down of Sec. 5.3).
MAX_RISER = 0.5
#: The largest |height| of a segment (m): a walkway, not a mountain (a larger number is a unit
#: mistake, and positions far from 0 lose precision in the contact model).
MAX_HEIGHT = 100.0

_UNKNOWN_TERRAIN = (
    "unknown terrain {spec!r}: expected flat, step:H, course:NAME, random:SEED[:HMIN:HMAX] "
    "or a JSON profile path"
)


# ---------------------------------------------------------------------------------------------
# Array kernels (numba).  The simulator calls these at every integration step with the arrays
# of Terrain.as_arrays(); the Terrain methods are thin wrappers around them.
# ---------------------------------------------------------------------------------------------


@numba.njit(cache=True)
def segment_index(x_starts, x):
    """Index of the segment under ``x``: the last ``i`` with ``x_starts[i] <= x``, else 0."""
    lo = 0
    hi = x_starts.shape[0]
    while lo < hi:
        mid = (lo + hi) // 2
        if x_starts[mid] <= x:
            lo = mid + 1
        else:
            hi = mid
    return lo - 1 if lo > 0 else 0


@numba.njit(cache=True)
def height_at(x_starts, heights, x):
    """Height (m) of the top surface at ``x``."""
    return heights[segment_index(x_starts, x)]


@numba.njit(cache=True)
def _nearer_riser(d, py, h_low, side, depth, nx, ny):
    """The nearer of (depth, nx, ny) and a riser face at horizontal distance ``d`` >= 0 from
    the point, whose low side (top ``h_low``) lies in x-direction ``side`` (+1 or -1). Above
    ``h_low`` the face itself (normal (side, 0)); below it the face has ended and the nearest
    exterior point is the inner corner at its foot (the point is inside both columns'
    material there), so depth and normal stay continuous as a toe slides down the face past
    the lower tread."""
    if py > h_low:
        if d < depth:
            return d, side, 0.0
        return depth, nx, ny
    dy = h_low - py
    dc = math.sqrt(d * d + dy * dy)
    if 0.0 < dc < depth:
        return dc, side * d / dc, dy / dc
    return depth, nx, ny


@numba.njit(cache=True)
def penetration(x_starts, heights, px, py):
    """Penetration of the point (px, py) into the ground: ``(depth, nx, ny)``.

    ``depth >= 0`` is the distance to the surface being penetrated and ``(nx, ny)`` its outward
    unit normal.  Out of contact (``py >= height(px)``) the result is ``(0.0, 0.0, 1.0)``.

    A point under the top of its own column (segment) is inside the solid.  The surfaces bounding
    that column are its top (normal (0, 1), depth ``h - py``) and the faces of the risers for
    which the column is the high side (normal pointing to the low side, depth the horizontal
    distance to the face), a face counting only where it spans the point's height
    (``py > h_low``); below ``h_low`` the face has ended and its foot, the inner corner
    ``(x_riser, h_low)``, is the nearest exterior point (normal from the point to the corner).
    The nearest of these wins; on a tie, the top.  A toe that runs into the vertical face of a
    step-up is thus pushed back horizontally rather than popped onto the top, and one that slides
    down a face past the lower tread stays pushed out of the corner instead of being found deep
    under the higher top.
    """
    n = x_starts.shape[0]
    i = segment_index(x_starts, px)
    h = heights[i]
    if py >= h:
        return 0.0, 0.0, 1.0
    depth = h - py
    nx = 0.0
    ny = 1.0
    # The riser at the column's left end (low side to the left, outward x-direction -1) and at
    # its right end (+1), where the column is the high side.
    if i >= 1 and heights[i - 1] < h:
        depth, nx, ny = _nearer_riser(px - x_starts[i], py, heights[i - 1], -1.0, depth, nx, ny)
    if i + 1 < n and heights[i + 1] < h:
        depth, nx, ny = _nearer_riser(x_starts[i + 1] - px, py, heights[i + 1], 1.0, depth, nx, ny)
    return depth, nx, ny


# ---------------------------------------------------------------------------------------------
# The terrain object
# ---------------------------------------------------------------------------------------------


def _frozen_float_array(values) -> np.ndarray:
    array = np.array(values, dtype=np.float64).reshape(-1)
    array.setflags(write=False)
    return array


@dataclass(frozen=True, eq=False)
class Terrain:
    """A piecewise-flat ground profile (immutable).

    ``x_starts`` (m, strictly increasing) are the segment starts and ``heights`` (m) their
    heights; see the module docstring for the segment convention.
    """

    x_starts: np.ndarray
    heights: np.ndarray

    def __post_init__(self):
        x_starts = _frozen_float_array(self.x_starts)
        heights = _frozen_float_array(self.heights)
        if x_starts.size == 0:
            raise ValueError("terrain needs at least one segment")
        if x_starts.shape != heights.shape:
            raise ValueError(
                f"terrain needs one height per segment start: got {x_starts.size} starts "
                f"and {heights.size} heights"
            )
        if not (np.all(np.isfinite(x_starts)) and np.all(np.isfinite(heights))):
            raise ValueError("terrain segment starts and heights must be finite numbers")
        if np.any(np.diff(x_starts) <= 0.0):
            raise ValueError("terrain segment starts x must be strictly increasing")
        tall = np.flatnonzero(np.abs(np.diff(heights)) > MAX_RISER)
        if tall.size:
            k = tall[0] + 1
            raise ValueError(f"terrain riser of {heights[k] - heights[k - 1]:g} m at "
                             f"x = {x_starts[k]:g}: at most {MAX_RISER:g} m (half of MABEL's 1 m "
                             "leg)")
        high = np.flatnonzero(np.abs(heights) > MAX_HEIGHT)
        if high.size:
            raise ValueError(f"terrain height {heights[high[0]]:g} m at x = {x_starts[high[0]]:g}: "
                             f"heights are limited to +/-{MAX_HEIGHT:g} m")
        object.__setattr__(self, "x_starts", x_starts)
        object.__setattr__(self, "heights", heights)

    # -- value semantics ----------------------------------------------------------------------
    def __eq__(self, other):
        if not isinstance(other, Terrain):
            return NotImplemented
        return np.array_equal(self.x_starts, other.x_starts) and np.array_equal(
            self.heights, other.heights
        )

    def __hash__(self):
        return hash((self.x_starts.tobytes(), self.heights.tobytes()))

    def __len__(self):
        """Number of flat segments."""
        return int(self.x_starts.size)

    # -- queries ------------------------------------------------------------------------------
    def as_arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """``(x_starts, heights)`` as read-only contiguous float64 arrays, for the kernels."""
        return self.x_starts, self.heights

    def height(self, x):
        """Height (m) of the top surface at ``x`` (a float, or an array for an array ``x``)."""
        if np.ndim(x) == 0:
            return float(height_at(self.x_starts, self.heights, float(x)))
        index = np.searchsorted(self.x_starts, np.asarray(x, dtype=np.float64), side="right")
        return self.heights[np.maximum(index - 1, 0)]

    def contact_penetration(self, px: float, py: float) -> tuple[float, float, float]:
        """``(depth, nx, ny)`` of the point (px, py); see :func:`penetration`."""
        depth, nx, ny = penetration(self.x_starts, self.heights, float(px), float(py))
        return float(depth), float(nx), float(ny)

    def risers(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(x, h_low, h_high)`` of every riser (consecutive segments of different height)."""
        h_before = self.heights[:-1]
        h_after = self.heights[1:]
        is_riser = h_before != h_after
        x = self.x_starts[1:][is_riser]
        h_low = np.minimum(h_before, h_after)[is_riser]
        h_high = np.maximum(h_before, h_after)[is_riser]
        return x.copy(), h_low, h_high

    def edge_points(self) -> np.ndarray:
        """Top corners ``(x_r, h_high)`` of the rises (risers whose ground is higher ahead),
        shape (n_rises, 2): what can press on the front of a shin (shin contact switch,
        Fig. 2.8). Below a drop's corner the ground lies behind, so a shin reaches that corner
        from ahead, with its back (not modelled), never with its front."""
        rising = self.heights[1:] > self.heights[:-1]
        return np.column_stack((self.x_starts[1:][rising], self.heights[1:][rising]))

    def to_profile(self) -> list[dict]:
        """The JSON profile ``[{"x": start_m, "h": height_m}, ...]`` (inverse of from_profile)."""
        return [{"x": float(x), "h": float(h)} for x, h in zip(self.x_starts, self.heights)]


# ---------------------------------------------------------------------------------------------
# Constructors
# ---------------------------------------------------------------------------------------------


def flat(height: float = 0.0) -> Terrain:
    """Level ground at ``height`` (m)."""
    return Terrain(np.array([0.0]), np.array([float(height)]))


def step(height: float, at: float = FIRST_RISER_X) -> Terrain:
    """Level ground at 0 with a rise (``height > 0``) or drop (``height < 0``) of ``height`` m at
    ``x = at`` (Secs. 5.2, 6.1: the blind step-down and step-up tests)."""
    height = float(height)
    at = float(at)
    if not (math.isfinite(height) and math.isfinite(at)):
        raise ValueError(f"step height and position must be finite numbers, got {height}, {at}")
    return Terrain(np.array([min(0.0, at - 1.0), at]), np.array([0.0, height]))


def _is_number(value) -> bool:
    return isinstance(value, Real) and not isinstance(value, bool)


def from_profile(profile) -> Terrain:
    """Terrain from the JSON profile ``[{"x": start_m, "h": height_m}, ...]``.

    Each entry starts a flat segment at ``x`` with height ``h``; the first extends to -inf, the
    last to +inf.  Raises ``ValueError`` (one line) unless there is at least one segment, every
    ``x`` and ``h`` is a finite number and the ``x`` are strictly increasing.
    """
    if not isinstance(profile, (list, tuple)):
        raise ValueError(
            'terrain profile must be a list of {"x": start_m, "h": height_m} objects, '
            f"got {type(profile).__name__}"
        )
    if len(profile) == 0:
        raise ValueError("terrain profile needs at least one segment")
    x_starts = []
    heights = []
    for k, entry in enumerate(profile):
        if not isinstance(entry, dict) or set(entry) != {"x", "h"}:
            raise ValueError(
                f'terrain profile entry {k} must be an object with exactly the keys "x" and "h", '
                f"got {entry!r}"
            )
        x, h = entry["x"], entry["h"]
        if not (_is_number(x) and _is_number(h) and math.isfinite(x) and math.isfinite(h)):
            raise ValueError(
                f"terrain profile entry {k}: x and h must be finite numbers, got {entry!r}"
            )
        if x_starts and not x > x_starts[-1]:
            raise ValueError(
                f"terrain profile entry {k}: x = {x} must be greater than the previous "
                f"x = {x_starts[-1]} (segment starts strictly increasing)"
            )
        x_starts.append(float(x))
        heights.append(float(h))
    return Terrain(np.array(x_starts), np.array(heights))


def _reject_json_constant(name: str):
    raise ValueError(f"{name} is not a finite number")


def read_json_file(path, what: str):
    """The JSON value in the input file ``path`` (a ``what``, e.g. "gait file"), read
    strictly: NaN and Infinity are refused. A missing or unreadable file or malformed JSON
    raises ``ValueError`` with a one-line message naming the file. (The package's one reader
    of input files; it lives here because this module may import nothing else of ours.)"""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ValueError(f"{what} not found: {path}") from None
    except (OSError, UnicodeDecodeError) as error:
        raise ValueError(f"cannot read {what} {path}: {error}") from None
    try:
        return json.loads(text, parse_constant=_reject_json_constant)
    except json.JSONDecodeError as error:
        raise ValueError(
            f"malformed JSON in {what} {path}: {error.msg} "
            f"(line {error.lineno}, column {error.colno})"
        ) from None
    except ValueError as error:
        raise ValueError(f"malformed JSON in {what} {path}: {error}") from None


def load_profile(path) -> Terrain:
    """Terrain from a JSON profile file (see :func:`from_profile`).

    A missing or unreadable file, malformed JSON or an invalid profile raises ``ValueError``
    with a one-line message naming the file.
    """
    profile = read_json_file(path, "terrain profile file")
    try:
        return from_profile(profile)
    except ValueError as error:
        raise ValueError(f"invalid terrain profile {path}: {error}") from None


def random_terrain(
    seed_or_generator,
    n_steps: int = 12,
    step_height_range: tuple[float, float] = (0.015, 0.05),
    tread_length_range: tuple[float, float] = (0.35, 0.65),
    run_in_end: float = FIRST_RISER_X,
) -> Terrain:
    """The random rough terrain of App. H.4 (Fig. H.8).

    H.4: "12 steps with heights and depths from 1.5 cm to 5 cm and lengths from 35 cm to 65 cm
    ... After 12 steps of random ground variations, the terrain becomes flat again."  Here:

    * a flat run-in at height 0 from -inf to ``run_in_end`` (the robot starts at a fixed point
      on flat floor, x = 0);
    * ``n_steps`` risers; each changes the height relative to the previous level by a magnitude
      drawn uniformly from ``step_height_range`` with a random sign (rise or drop, probability
      1/2 each).  The thesis gives no sign rule and no bound on the accumulated level; none is
      imposed, so the level is a random walk;
    * the treads between consecutive risers (``n_steps - 1`` of them) have lengths drawn
      uniformly from ``tread_length_range``; after the last riser the ground stays flat to +inf.

    ``seed_or_generator`` is an int seed, a ``numpy.random.SeedSequence`` or a
    ``numpy.random.Generator`` (drawn from in place); the same seed gives the same terrain.
    """
    if isinstance(seed_or_generator, np.random.Generator):
        rng = seed_or_generator
    elif isinstance(seed_or_generator, np.random.SeedSequence) or (
        isinstance(seed_or_generator, Integral) and not isinstance(seed_or_generator, bool)
    ):
        rng = np.random.default_rng(seed_or_generator)
    else:
        raise ValueError(
            "random_terrain needs an int seed, a SeedSequence or a numpy.random.Generator, "
            f"got {type(seed_or_generator).__name__}"
        )
    if not (isinstance(n_steps, Integral) and n_steps >= 1):
        raise ValueError(f"random_terrain needs n_steps >= 1, got {n_steps!r}")
    h_min, h_max = (float(v) for v in step_height_range)
    l_min, l_max = (float(v) for v in tread_length_range)
    if not 0.0 <= h_min <= h_max:
        raise ValueError(f"step_height_range must satisfy 0 <= min <= max, got {step_height_range}")
    if not 0.0 < l_min <= l_max:
        raise ValueError(f"tread_length_range must satisfy 0 < min <= max, "
                         f"got {tread_length_range}")

    signs = np.where(rng.random(n_steps) < 0.5, -1.0, 1.0)
    magnitudes = rng.uniform(h_min, h_max, n_steps)
    treads = rng.uniform(l_min, l_max, n_steps - 1)

    riser_x = float(run_in_end) + np.concatenate(([0.0], np.cumsum(treads)))
    levels = np.cumsum(signs * magnitudes)
    x_starts = np.concatenate(([min(0.0, float(run_in_end) - 1.0)], riser_x))
    heights = np.concatenate(([0.0], levels))
    return Terrain(x_starts, heights)


#: The thesis's blind courses (Chs. V-VII), first riser at x = 1.0, run-in at height 0: their
#: profiles, with the source and our choices of each, are ``robustwalk/data/courses.json``.
COURSES: dict[str, list[dict]] = {
    name: course["profile"] for name, course in json.loads(
        (Path(__file__).resolve().parent / "data" / "courses.json").read_text())["courses"].items()}


#: App. H.4's riser heights (m): "heights and depths from 1.5 cm to 5 cm"
H4_HEIGHTS = (0.015, 0.05)
#: H.4's riser count ("12 steps with heights and depths from 1.5 cm to 5 cm")
H4_RISERS = 12


def parse_height_range(text: str) -> tuple[float, float]:
    """``HMIN:HMAX`` (m) of the H.4 generator's riser heights: 0 <= HMIN <= HMAX <= the
    largest riser (:data:`MAX_RISER`). Raises ``ValueError`` with a one-line message."""
    low, sep, high = str(text).partition(":")
    try:
        h_min, h_max = float(low), float(high)
    except ValueError:
        h_min = h_max = math.nan
    if not (sep and math.isfinite(h_min) and math.isfinite(h_max)):
        raise ValueError(f"bad riser heights {text!r}: expected HMIN:HMAX in metres")
    if not 0.0 <= h_min <= h_max <= MAX_RISER:
        raise ValueError(f"bad riser heights {text!r}: need 0 <= HMIN <= HMAX <= {MAX_RISER:g} m")
    return h_min, h_max


def random_spec(seed: int, heights: tuple[float, float] = H4_HEIGHTS,
                risers: int = H4_RISERS) -> str:
    """The terrain spec of the H.4 generator at ``seed`` with riser ``heights`` (m) and
    ``risers`` risers: ``random:SEED`` for the thesis's 1.5-5 cm and 12 risers,
    ``random:SEED:HMIN:HMAX`` for other heights, ``random:SEED:HMIN:HMAX:RISERS`` for another
    count."""
    if int(risers) != H4_RISERS:
        return f"random:{int(seed)}:{heights[0]:g}:{heights[1]:g}:{int(risers)}"
    if tuple(float(h) for h in heights) == H4_HEIGHTS:
        return f"random:{int(seed)}"
    return f"random:{int(seed)}:{heights[0]:g}:{heights[1]:g}"


def parse_terrain(spec: str) -> Terrain:
    """Terrain from a command-line string: ``flat``, ``step:H`` (a rise or drop of H m at
    x = 1.0), ``course:NAME`` (a key of :data:`COURSES`), ``random:SEED`` (App. H.4, a
    non-negative int seed), ``random:SEED:HMIN:HMAX`` (the same generator with riser heights
    drawn from [HMIN, HMAX] m: the same seed gives the same treads and signs at any range),
    ``random:SEED:HMIN:HMAX:RISERS`` (RISERS risers instead of H.4's 12: long rough ground for
    first-passage walks; its first 12 risers are not those of ``random:SEED:HMIN:HMAX``, the
    generator drawing each kind of number in one block) or the path of a JSON profile file.  Bad
    strings raise ``ValueError`` with a one-line
    message."""
    if not isinstance(spec, str):
        raise ValueError(_UNKNOWN_TERRAIN.format(spec=spec))
    text = spec.strip()
    kind, sep, argument = text.partition(":")
    if text == "flat":
        return flat()
    if sep and kind == "step":
        try:
            height = float(argument)
        except ValueError:
            height = math.nan
        if not math.isfinite(height):
            raise ValueError(f"bad terrain {spec!r}: step:H needs H as a finite number of metres")
        return step(height)
    if sep and kind == "random":
        seed_text, sep_h, heights_text = argument.partition(":")
        try:
            seed = int(seed_text)
        except ValueError:
            seed = -1
        if seed < 0:
            raise ValueError(f"bad terrain {spec!r}: random:SEED needs a non-negative integer seed")
        if not sep_h:
            return random_terrain(seed)
        range_text, risers = heights_text, H4_RISERS
        if heights_text.count(":") == 2:
            range_text, _, risers_text = heights_text.rpartition(":")
            try:
                risers = int(risers_text)
            except ValueError:
                risers = 0
            if risers < 1:
                raise ValueError(f"bad terrain {spec!r}: random:SEED:HMIN:HMAX:RISERS needs "
                                 f"RISERS as a positive integer")
        try:
            heights = parse_height_range(range_text)
        except ValueError as exc:
            raise ValueError(f"bad terrain {spec!r}: {exc}") from None
        return random_terrain(seed, n_steps=risers, step_height_range=heights)
    if sep and kind == "course":
        if argument not in COURSES:
            raise ValueError(
                f"unknown course {argument!r}: expected one of {', '.join(sorted(COURSES))}"
            )
        return from_profile(COURSES[argument])
    if text and os.path.isfile(text):
        return load_profile(text)
    if text.lower().endswith(".json") or os.sep in text or (os.altsep and os.altsep in text):
        raise ValueError(f"terrain profile file not found: {text}")
    raise ValueError(_UNKNOWN_TERRAIN.format(spec=spec))
