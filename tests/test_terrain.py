"""Tests of robustwalk.terrain: heights, risers, contact penetration, parsing, the App. H.4
generator."""

import json
import re
import math

import numpy as np
import pytest

from robustwalk import terrain
from robustwalk.terrain import (
    COURSES,
    Terrain,
    flat,
    from_profile,
    height_at,
    load_profile,
    parse_terrain,
    penetration,
    random_terrain,
    step,
)

# A hand-made profile: 0 until 1.0, up to 0.1 until 2.0, down to -0.05 until 3.0, stays -0.05.
PROFILE = [
    {"x": 0.0, "h": 0.0},
    {"x": 1.0, "h": 0.1},
    {"x": 2.0, "h": -0.05},
    {"x": 3.0, "h": -0.05},
]


@pytest.fixture
def ground():
    return from_profile(PROFILE)


# --- heights ------------------------------------------------------------------------------------


def test_height_inside_segments_and_beyond_the_ends(ground):
    assert ground.height(-100.0) == 0.0  # the first segment extends to -inf
    assert ground.height(0.5) == 0.0
    assert ground.height(1.5) == pytest.approx(0.1)
    assert ground.height(2.5) == pytest.approx(-0.05)
    assert ground.height(1e6) == pytest.approx(-0.05)  # the last segment extends to +inf


def test_height_at_a_breakpoint_is_the_segment_starting_there(ground):
    assert ground.height(1.0) == pytest.approx(0.1)
    assert ground.height(2.0) == pytest.approx(-0.05)
    assert ground.height(np.nextafter(1.0, 0.0)) == 0.0
    assert ground.height(0.0) == 0.0


def test_height_accepts_arrays(ground):
    x = np.array([-1.0, 1.0, 1.99, 2.0, 5.0])
    np.testing.assert_allclose(ground.height(x), [0.0, 0.1, 0.1, -0.05, -0.05])
    assert isinstance(ground.height(1.5), float)


def test_flat_and_step_constructors():
    assert flat().height(-3.0) == flat().height(7.0) == 0.0
    up = step(0.125)
    assert up.height(0.99) == 0.0 and up.height(1.0) == pytest.approx(0.125)
    down = step(-0.2, at=2.5)
    assert down.height(2.49) == 0.0 and down.height(2.5) == pytest.approx(-0.2)
    with pytest.raises(ValueError):
        step(math.inf)


# --- risers and edges ---------------------------------------------------------------------------


def test_risers_skip_equal_heights(ground):
    x, h_low, h_high = ground.risers()
    np.testing.assert_allclose(x, [1.0, 2.0])
    np.testing.assert_allclose(h_low, [0.0, -0.05])
    np.testing.assert_allclose(h_high, [0.1, 0.1])
    assert flat().risers()[0].size == 0


def test_edge_points_are_top_corners_of_the_rises(ground):
    # the rise at x = 1 (0 -> 0.1); the drop at x = 2 (0.1 -> -0.05) cannot meet a shin's front
    np.testing.assert_allclose(ground.edge_points(), [[1.0, 0.1]])
    assert flat().edge_points().shape == (0, 2)


# --- penetration --------------------------------------------------------------------------------


def test_no_contact_above_or_on_the_surface(ground):
    assert ground.contact_penetration(0.5, 0.01)[0] == 0.0
    assert ground.contact_penetration(0.5, 0.0)[0] == 0.0
    assert ground.contact_penetration(1.5, 0.1)[0] == 0.0
    assert ground.contact_penetration(0.99, 0.05)[0] == 0.0  # in the air in front of the riser


def test_penetration_into_a_top(ground):
    depth, nx, ny = ground.contact_penetration(0.5, -0.003)
    assert depth == pytest.approx(0.003) and (nx, ny) == (0.0, 1.0)
    depth, nx, ny = ground.contact_penetration(1.5, 0.098)  # middle of the raised segment
    assert depth == pytest.approx(0.002) and (nx, ny) == (0.0, 1.0)


def test_toe_hitting_a_step_up_face_is_pushed_back(ground):
    # Just past the rise at x = 1.0, 5 cm below the top: 4 mm from the face, 5 cm from the top.
    depth, nx, ny = ground.contact_penetration(1.004, 0.05)
    assert depth == pytest.approx(0.004) and (nx, ny) == (-1.0, 0.0)


def test_face_of_a_drop_pushes_forward(ground):
    # Just before the drop at x = 2.0 (high side on the left), 3 mm from the face.
    depth, nx, ny = ground.contact_penetration(1.997, 0.0)
    assert depth == pytest.approx(0.003) and (nx, ny) == (1.0, 0.0)


def test_near_the_corner_the_nearer_surface_wins(ground):
    depth, nx, ny = ground.contact_penetration(1.01, 0.099)  # 1 mm under the top, 1 cm in
    assert depth == pytest.approx(0.001) and (nx, ny) == (0.0, 1.0)


def test_face_counts_only_where_it_spans_the_point(ground):
    # Below the low side of the rise (y < 0) the face has ended: the nearest exterior point is
    # the inner corner at its foot (1, 0), not the top 11 cm above.
    depth, nx, ny = ground.contact_penetration(1.002, -0.01)
    assert depth == pytest.approx(np.hypot(0.002, 0.01))
    assert (nx, ny) == pytest.approx((-0.002 / depth, 0.01 / depth))
    # Continuous where the face ends: just above the low side it is the face.
    above = ground.contact_penetration(1.002, 1e-9)
    below = ground.contact_penetration(1.002, -1e-9)
    assert above[0] == pytest.approx(below[0], abs=1e-8)
    assert above[1:] == pytest.approx(below[1:], abs=1e-5)
    # In the low column next to the rise: only its own top bounds it.
    depth, nx, ny = ground.contact_penetration(0.999, -0.004)
    assert depth == pytest.approx(0.004) and (nx, ny) == (0.0, 1.0)


def test_kernels_equal_class_methods_on_random_points():
    rng = np.random.default_rng(20240501)
    ground = random_terrain(7)
    x_starts, heights = ground.as_arrays()
    px = rng.uniform(-0.5, 8.0, 2000)
    py = rng.uniform(-0.25, 0.15, 2000)
    # Points within a few mm of the risers, where the riser faces matter.
    riser_x = ground.risers()[0]
    px[:400] = rng.choice(riser_x, 400) + rng.uniform(-0.005, 0.005, 400)
    expected_heights = ground.height(px)  # the vectorised numpy path
    faces = 0
    for k in range(px.size):
        assert height_at(x_starts, heights, px[k]) == expected_heights[k]
        assert ground.height(float(px[k])) == expected_heights[k]
        result = penetration(x_starts, heights, px[k], py[k])
        assert result == ground.contact_penetration(px[k], py[k])
        assert result == penetration.py_func(x_starts, heights, px[k], py[k])
        depth, nx, ny = result
        assert depth >= 0.0 and nx * nx + ny * ny == pytest.approx(1.0, abs=1e-14)
        if py[k] >= expected_heights[k]:
            assert depth == 0.0
        else:
            assert 0.0 < depth <= expected_heights[k] - py[k]
        faces += nx != 0.0
    assert faces > 0


def test_as_arrays_are_float64_and_read_only(ground):
    x_starts, heights = ground.as_arrays()
    assert x_starts.dtype == heights.dtype == np.float64
    with pytest.raises(ValueError):
        x_starts[0] = 5.0


# --- profiles -----------------------------------------------------------------------------------


def test_profile_round_trip(ground, tmp_path):
    assert ground.to_profile() == PROFILE
    assert from_profile(ground.to_profile()) == ground
    file = tmp_path / "ground.json"
    file.write_text(json.dumps(ground.to_profile()))
    assert load_profile(file) == ground
    rough = random_terrain(11)
    assert from_profile(json.loads(json.dumps(rough.to_profile()))) == rough


@pytest.mark.parametrize(
    "profile, message",
    [
        ([], "at least one segment"),
        ({"x": 0, "h": 0}, "must be a list"),
        ([{"x": 0.0}], 'exactly the keys "x" and "h"'),
        ([{"x": 0.0, "h": 0.0, "z": 1}], 'exactly the keys "x" and "h"'),
        ([{"x": "0", "h": 0.0}], "finite numbers"),
        ([{"x": 0.0, "h": float("nan")}], "finite numbers"),
        ([{"x": True, "h": 0.0}], "finite numbers"),
        ([{"x": 1.0, "h": 0.0}, {"x": 1.0, "h": 0.1}], "strictly increasing"),
        ([{"x": 1.0, "h": 0.0}, {"x": 0.5, "h": 0.1}], "strictly increasing"),
    ],
)
def test_bad_profiles_raise_one_line_value_errors(profile, message):
    with pytest.raises(ValueError, match=message) as error:
        from_profile(profile)
    assert "\n" not in str(error.value)


def test_load_profile_errors(tmp_path):
    with pytest.raises(ValueError, match="not found"):
        load_profile(tmp_path / "missing.json")
    broken = tmp_path / "broken.json"
    broken.write_text('[{"x": 0, "h": 0},')
    with pytest.raises(ValueError, match="malformed JSON") as error:
        load_profile(broken)
    assert "\n" not in str(error.value)
    nan = tmp_path / "nan.json"
    nan.write_text('[{"x": 0, "h": NaN}]')
    with pytest.raises(ValueError, match="not a finite number"):
        load_profile(nan)
    unsorted = tmp_path / "unsorted.json"
    unsorted.write_text('[{"x": 1, "h": 0}, {"x": 0, "h": 0}]')
    with pytest.raises(ValueError, match="invalid terrain profile .*strictly increasing"):
        load_profile(unsorted)


def test_terrain_is_immutable(ground):
    with pytest.raises(AttributeError):
        ground.heights = np.zeros(4)
    with pytest.raises(ValueError):
        Terrain(np.array([0.0, 1.0]), np.array([0.0]))


# --- parse_terrain ------------------------------------------------------------------------------


def test_parse_every_form(ground, tmp_path):
    assert parse_terrain("flat") == flat()
    assert parse_terrain("step:0.1") == step(0.1)
    assert parse_terrain("step:-0.2032") == step(-0.2032)
    assert parse_terrain("random:42") == random_terrain(42)
    for name, profile in COURSES.items():
        assert parse_terrain(f"course:{name}") == from_profile(profile)
    file = tmp_path / "ground.json"
    file.write_text(json.dumps(PROFILE))
    assert parse_terrain(str(file)) == ground


@pytest.mark.parametrize(
    "spec, message",
    [
        (
            "xyz",
            "unknown terrain 'xyz': expected flat, step:H, course:NAME, "
            "random:SEED[:HMIN:HMAX] or a JSON profile path",
        ),
        ("", "unknown terrain ''"),
        ("step:abc", "step:H needs H as a finite number"),
        ("step:", "step:H needs H as a finite number"),
        ("step:inf", "step:H needs H as a finite number"),
        ("random:1.5", "non-negative integer seed"),
        ("random:-3", "non-negative integer seed"),
        ("random:-3:0.02:0.04", "non-negative integer seed"),
        ("random:3:0.04:0.02", "need 0 <= HMIN <= HMAX <= 0.5 m"),
        ("random:3:0.02:0.6", "need 0 <= HMIN <= HMAX <= 0.5 m"),
        ("random:3:-0.01:0.02", "need 0 <= HMIN <= HMAX <= 0.5 m"),
        ("random:3:0.02", "expected HMIN:HMAX in metres"),
        ("random:3:a:b", "expected HMIN:HMAX in metres"),
        ("random:3:0.02:nan", "expected HMIN:HMAX in metres"),
        ("course:nowhere", "unknown course 'nowhere': expected one of"),
        ("no/such/file.json", "terrain profile file not found"),
    ],
)
def test_parse_errors(spec, message):
    with pytest.raises(ValueError, match=re.escape(message)) as error:
        parse_terrain(spec)
    assert "\n" not in str(error.value)


def test_unknown_terrain_message_is_exact():
    with pytest.raises(ValueError) as error:
        parse_terrain("xyz")
    assert str(error.value) == (
        "unknown terrain 'xyz': expected flat, step:H, course:NAME, random:SEED[:HMIN:HMAX] "
        "or a JSON profile path"
    )


@pytest.mark.parametrize("seed", [0, 9000, 123456])
def test_a_height_range_keeps_the_seeds_treads_and_signs(seed):
    """random:SEED:HMIN:HMAX draws the signs, magnitudes and treads of random:SEED in the same
    order: only the riser heights scale into the new range."""
    from robustwalk.terrain import H4_HEIGHTS, random_spec

    h4 = parse_terrain(f"random:{seed}")
    assert parse_terrain(f"random:{seed}:{H4_HEIGHTS[0]}:{H4_HEIGHTS[1]}") == h4
    for low, high in ((0.02, 0.065), (0.0, 0.01), (0.09, 0.09)):
        other = parse_terrain(f"random:{seed}:{low}:{high}")
        np.testing.assert_array_equal(other.x_starts, h4.x_starts)
        d_h4, d_other = np.diff(h4.heights), np.diff(other.heights)
        assert np.array_equal(np.sign(d_h4), np.sign(d_other)) or low == 0.0
        magnitudes = np.abs(d_other)
        assert np.all(magnitudes >= low - 1e-12) and np.all(magnitudes <= high + 1e-12)
        # the same uniform draw, mapped to the range
        u = (np.abs(d_h4) - H4_HEIGHTS[0]) / (H4_HEIGHTS[1] - H4_HEIGHTS[0])
        np.testing.assert_allclose(magnitudes, low + u * (high - low), atol=1e-12)
        assert parse_terrain(random_spec(seed, (low, high))) == other
    assert random_spec(seed) == f"random:{seed}"


def test_courses_have_the_thesis_heights():
    def changes(name):
        return np.round(np.diff(from_profile(COURSES[name]).heights), 6).tolist()

    assert changes("stepdown20") == [-0.2032]
    assert changes("stepup12_5") == [0.125]
    assert changes("bump7") == [0.07, -0.07]
    assert changes("platform10_5") == [0.105, -0.105]
    assert changes("two_up_one_down") == [0.105, 0.08, -0.185]
    assert changes("up_walk_down") == [0.105, -0.105]
    platform = from_profile(COURSES["platform10_5"])
    assert np.diff(platform.risers()[0]) == pytest.approx([1.9])  # 1.9 m long (Sec. 6.3)
    for profile in COURSES.values():
        course = from_profile(profile)
        # about 1 m ahead: the trip courses' risers stand where the swing leg meets them in
        # a chosen phase (studies.courses.place_riser), 0.86-1.11 m
        assert abs(course.risers()[0][0] - terrain.FIRST_RISER_X) <= 0.15
        assert course.height(0.0) == 0.0


# --- random terrain (App. H.4) ------------------------------------------------------------------


@pytest.mark.parametrize("seed", range(20))
def test_random_terrain_matches_h4(seed):
    rough = random_terrain(seed)
    x, h_low, h_high = rough.risers()
    assert x.size == 12  # 12 steps
    rises = np.diff(rough.heights)
    assert np.all((np.abs(rises) >= 0.015) & (np.abs(rises) <= 0.05))
    treads = np.diff(x)
    assert np.all((treads >= 0.35) & (treads <= 0.65))
    assert x[0] == pytest.approx(1.0)  # flat run-in up to 1 m
    assert rough.height(0.0) == 0.0 and rough.height(-50.0) == 0.0
    assert rough.height(x[-1] + 100.0) == rough.heights[-1]  # flat again after the last step


def test_random_terrain_has_rises_and_drops():
    rises = np.concatenate([np.diff(random_terrain(seed).heights) for seed in range(20)])
    assert np.any(rises > 0) and np.any(rises < 0)


def test_random_terrain_is_reproducible():
    assert random_terrain(5) == random_terrain(5)
    assert random_terrain(5) == random_terrain(np.random.default_rng(5))
    assert random_terrain(np.random.SeedSequence(9)) == random_terrain(9)
    assert random_terrain(5) != random_terrain(6)
    profiles = {tuple(random_terrain(seed).heights) for seed in range(50)}
    assert len(profiles) == 50


def test_random_terrain_parameters():
    rough = random_terrain(3, n_steps=4, run_in_end=2.0, tread_length_range=(0.5, 0.5))
    np.testing.assert_allclose(rough.risers()[0], [2.0, 2.5, 3.0, 3.5])
    with pytest.raises(ValueError):
        random_terrain("seed")
    with pytest.raises(ValueError):
        random_terrain(1, n_steps=0)
