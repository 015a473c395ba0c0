"""Tests of the sonar and the clearances (the kernels, through plant.sensing and plant.analysis).

Oracles: hand-computed clearances on hand-made configurations (the arm straight along +x unless
said otherwise: link 1 from (0, 0) to (1.2, 0), link 2 from (1.2, 0) to (2.3, 0)); brute-force
sampling of the links and the obstacles' boundaries (tests/oracles.py); a plain-Python reading
of the documented rule among discs; finite differences of the clearance for the side (an
obstacle is on the left exactly when increasing q_i brings the link closer); mirror symmetry.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import oracles
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fuzzyrled.errors import InputError
from plant.analysis import clearances, obstacle_positions
from plant.obstacles import Box, Disc, Obstacle, Segment
from plant.sensing import Sonar, sense


@dataclass(frozen=True)
class _Arm:
    lengths: tuple[float, float] = (1.2, 1.1)


ARM = _Arm()
STRAIGHT = np.array([0.0, 0.0])
HW = 0.02


# ------------------------------------------------------------------------------------------------
# Discs: hand values and sides
# ------------------------------------------------------------------------------------------------


def test_disc_above_straight_arm_is_on_the_left_of_both_joints() -> None:
    # centre 0.4 above link 2: clearance 0.4 - 0.1 - 0.02 = 0.28 from link 2; link 1's is larger
    reading = sense(ARM, STRAIGHT, [Disc(center=(1.8, 0.4), radius=0.1)], 0.0)
    np.testing.assert_allclose(reading.d, [-0.28, -0.28], atol=1e-12)
    np.testing.assert_allclose(reading.clearance, 0.28, atol=1e-12)
    assert reading.nearest.tolist() == [0, 0]
    assert not reading.collided


def test_disc_below_straight_arm_is_on_the_right_of_both_joints() -> None:
    reading = sense(ARM, STRAIGHT, [Disc(center=(1.8, -0.4), radius=0.1)], 0.0)
    np.testing.assert_allclose(reading.d, [0.28, 0.28], atol=1e-12)


def test_clearance_is_centre_distance_minus_radius_minus_half_width() -> None:
    c = clearances(ARM, STRAIGHT, [Disc(center=(0.6, 0.5), radius=0.1)], 0.0)
    # link 1: straight below the centre; link 2: closest at the elbow (1.2, 0)
    np.testing.assert_allclose(c, [[0.5 - 0.1 - HW], [math.hypot(0.6, 0.5) - 0.1 - HW]])


def test_half_width_is_configurable() -> None:
    c = clearances(ARM, STRAIGHT, [Disc(center=(0.6, 0.5), radius=0.1)], 0.0, half_width=0.0)
    np.testing.assert_allclose(c[0, 0], 0.4)


def test_vertical_arm_sees_disc_on_the_minus_x_side_as_left() -> None:
    up = [math.pi / 2, 0.0]
    left = sense(ARM, up, [Disc(center=(-0.5, 1.0), radius=0.1)], 0.0)
    right = sense(ARM, up, [Disc(center=(0.5, 1.0), radius=0.1)], 0.0)
    np.testing.assert_allclose(left.d[0], -(0.5 - 0.1 - HW), atol=1e-12)
    np.testing.assert_allclose(right.d[0], 0.5 - 0.1 - HW, atol=1e-12)


def test_joint_2_ignores_link_1_clearance_of_a_disc_beside_link_1() -> None:
    disc = [Disc(center=(0.6, 0.5), radius=0.1)]
    reading = sense(ARM, STRAIGHT, disc, 0.0, sweep=False)
    assert reading.d[0] == pytest.approx(-0.38)
    # joint 2 measures from link 2 only: closest at the elbow; the disc is behind the elbow, on
    # the side link 2 reaches first when it swings counter-clockwise (left)
    assert reading.d[1] == pytest.approx(-(math.hypot(0.6, 0.5) - 0.12))
    short = sense(ARM, STRAIGHT, disc, 0.0, sonar_range=0.5, sweep=False)
    assert short.d.tolist() == pytest.approx([-0.38, 0.5])
    assert short.nearest.tolist() == [0, -1]


def test_disc_beside_link_2_counts_for_both_joints() -> None:
    reading = sense(ARM, [0.0, math.pi / 2], [Disc(center=(0.5, 0.6), radius=0.1)], 0.0)
    # link 2 is vertical from (1.2, 0) to (1.2, 1.1); the disc 0.7 to its -x side -> left of
    # joint 2; for joint 1 link 1 (0.6 below the centre) is nearer: 0.6 - 0.12 = 0.48, left
    assert reading.d.tolist() == pytest.approx([-0.48, -(0.7 - 0.12)])


def test_nothing_in_range_gives_plus_range_and_no_index() -> None:
    reading = sense(ARM, STRAIGHT, [Disc(center=(10.0, 10.0), radius=0.5)], 0.0)
    assert reading.d.tolist() == [2.8, 2.8]
    assert reading.nearest.tolist() == [-1, -1]
    assert reading.clearance == pytest.approx(math.hypot(10.0 - 2.3, 10.0) - 0.52)
    assert not reading.collided


def test_no_obstacles_gives_infinite_clearance_and_keeps_shapes() -> None:
    reading = sense(ARM, np.zeros((3, 2)), [], 0.0)
    assert reading.d.shape == (3, 2) and np.all(reading.d == 2.8)
    assert reading.nearest.shape == (3, 2) and np.all(reading.nearest == -1)
    assert reading.clearance.shape == (3,) and np.all(np.isinf(reading.clearance))
    assert not reading.collided.any()
    assert clearances(ARM, np.zeros((3, 2)), [], 0.0).shape == (3, 2, 0)


def test_range_boundary_is_inclusive() -> None:
    # dyadic numbers: clearance 0.75 - 0.1875 - 0.0625 = 0.5 exactly
    def at(y: float) -> tuple[list[float], list[int]]:
        disc = [Disc(center=(0.5, y), radius=0.1875)]
        r = sense(ARM, STRAIGHT, disc, 0.0, sonar_range=0.5, half_width=0.0625)
        return r.d.tolist(), r.nearest.tolist()

    assert at(0.75) == ([-0.5, 0.5], [0, -1])
    assert at(0.75 + 1e-9) == ([0.5, 0.5], [-1, -1])


def test_nearest_picks_the_closer_of_two_obstacles_per_joint() -> None:
    obstacles = [
        Disc(center=(2.0, -0.5), radius=0.1),  # below link 2: 0.5 - 0.12
        Disc(center=(0.3, 0.3), radius=0.1),  # above link 1: 0.3 - 0.12; from link 2: 0.83
    ]
    reading = sense(ARM, STRAIGHT, obstacles, 0.0)
    assert reading.nearest.tolist() == [1, 0]
    # joint 1 has one on each side: the nearer (left) one, moved towards the far reading
    r = 0.18 / 0.38
    assert reading.d[0] == pytest.approx(-(0.18 + 2.62 * r * r * (3 - 2 * r)))
    expected, nearest, _ = oracles.sonar_reading_discs(
        ARM.lengths, STRAIGHT, tuple(obstacles), 0.0, half_width=HW, sonar_range=2.8, sweep=True
    )
    assert reading.d.tolist() == pytest.approx(expected) and nearest == [1, 0]
    assert reading.clearance == pytest.approx(0.18)


# ------------------------------------------------------------------------------------------------
# Time: moving and appearing obstacles
# ------------------------------------------------------------------------------------------------


def test_moving_disc_position_at_t() -> None:
    disc = Disc(center=(1.0, 1.0), radius=0.1, velocity=(0.0, -0.25))
    pos = obstacle_positions([disc], np.array([[0.0, 1.0, 2.0]]))
    assert pos.shape == (1, 3, 1, 2)
    np.testing.assert_allclose(pos[0, :, 0], [[1.0, 1.0], [1.0, 0.75], [1.0, 0.5]])
    c = clearances(ARM, STRAIGHT, [disc], 2.0)
    np.testing.assert_allclose(c[0, 0], 0.5 - 0.1 - HW)


def test_position_is_given_at_the_time_the_obstacle_appears() -> None:
    disc = Disc(center=(1.0, 1.0), radius=0.1, velocity=(0.5, 0.0), appear_at=2.0)
    box = Box(center=(0.0, 2.0), size=(1.0, 1.0), velocity=(0.0, 1.0), appear_at=1.0)
    seg = Segment(start=(3.0, 0.0), end=(3.0, 1.0), velocity=(-1.0, 0.0))
    pos = obstacle_positions([disc, box, seg], 3.0)
    np.testing.assert_allclose(pos, [[1.5, 1.0], [0.0, 4.0], [0.0, 0.0]])


def test_appearing_obstacle_is_invisible_and_not_collidable_before_its_time() -> None:
    overlapping = Disc(center=(0.6, 0.0), radius=0.1, appear_at=1.0)
    reading = sense(ARM, STRAIGHT, [overlapping], [0.0, 0.999, 1.0, 2.0])
    assert reading.collided.tolist() == [False, False, True, True]
    assert reading.nearest[:2].tolist() == [[-1, -1], [-1, -1]]
    assert np.all(reading.d[:2] == 2.8)
    assert np.all(np.isinf(reading.clearance[:2]))
    c = clearances(ARM, STRAIGHT, [overlapping], 0.5)
    assert np.all(np.isinf(c))


def test_moving_obstacle_sensed_along_a_trajectory_in_one_call() -> None:
    disc = Disc(center=(1.9, 1.4), radius=0.15, velocity=(0.0, -0.3))
    t = np.array([0.0, 1.0, 2.0])
    reading = sense(ARM, STRAIGHT, [disc], t)
    expected = 1.4 - 0.3 * t - 0.15 - HW
    np.testing.assert_allclose(reading.clearance, expected)
    np.testing.assert_allclose(reading.d, -np.stack([expected, expected], -1))


# ------------------------------------------------------------------------------------------------
# Collision
# ------------------------------------------------------------------------------------------------


def test_tangent_disc_collides_and_a_hair_away_does_not() -> None:
    # dyadic numbers: 0.25 - 0.1875 - 0.0625 == 0 exactly
    def collided(y: float) -> bool:
        disc = [Disc(center=(0.5, y), radius=0.1875)]
        return bool(sense(ARM, STRAIGHT, disc, 0.0, half_width=0.0625).collided)

    assert collided(0.25)
    assert not collided(0.25 + 1e-9)


def test_disc_over_the_link_has_negative_clearance_and_zero_distance() -> None:
    reading = sense(ARM, STRAIGHT, [Disc(center=(0.6, 0.05), radius=0.1)], 0.0)
    assert reading.clearance == pytest.approx(0.05 - 0.12)
    assert reading.collided
    assert reading.d[0] == 0.0


# ------------------------------------------------------------------------------------------------
# Segments and boxes: hand values
# ------------------------------------------------------------------------------------------------


def test_wall_crossing_link_1_collides() -> None:
    wall = [Segment(start=(0.6, -0.5), end=(0.6, 0.5))]
    c = clearances(ARM, STRAIGHT, wall, 0.0)
    np.testing.assert_allclose(c[:, 0], [-HW, 0.6 - HW])
    reading = sense(ARM, STRAIGHT, wall, 0.0, sweep=False)
    assert reading.collided
    assert reading.d[0] == 0.0
    assert reading.d[1] == pytest.approx(0.58)  # from link 2 (at the elbow)
    # along the sweep, turning link 2 about the elbow neither nears nor leaves the wall behind it
    swept = sense(ARM, STRAIGHT, wall, 0.0)
    assert swept.collided and swept.d[0] == 0.0 and swept.d[1] == pytest.approx(2.8)


def test_thick_bar_above_the_arm_is_left_with_its_half_thickness_removed() -> None:
    bar = [Segment(start=(0.0, 0.5), end=(3.0, 0.5), thickness=0.1)]
    reading = sense(ARM, STRAIGHT, bar, 0.0)
    np.testing.assert_allclose(reading.d, [-0.43, -0.43])
    np.testing.assert_allclose(clearances(ARM, STRAIGHT, bar, 0.0), [[0.43], [0.43]])


def test_slanted_segment_beyond_the_tip() -> None:
    seg = [Segment(start=(1.5, 1.0), end=(2.5, 0.5))]
    c = clearances(ARM, STRAIGHT, seg, 0.0)
    # link 2: tip (2.3, 0) to the end point (2.5, 0.5); link 1: elbow (1.2, 0) to the segment,
    # foot parameter ((-0.3, -1) . (1, -0.5)) / 1.25 = 0.16, i.e. at (1.66, 0.92)
    np.testing.assert_allclose(c[:, 0], [math.hypot(0.46, 0.92) - HW, math.hypot(0.2, 0.5) - HW])


def test_segment_below_the_arm_is_on_the_right() -> None:
    reading = sense(ARM, STRAIGHT, [Segment(start=(1.5, -0.3), end=(2.0, -0.3))], 0.0)
    np.testing.assert_allclose(reading.d, [0.28, 0.28])


def test_axis_aligned_box_above_link_1() -> None:
    box = [Box(center=(1.0, 0.5), size=(0.4, 0.2))]
    reading = sense(ARM, STRAIGHT, box, 0.0)
    assert reading.d[0] == pytest.approx(-(0.4 - HW))
    assert reading.clearance == pytest.approx(0.38)


def test_rotated_box_is_closest_at_its_lowest_corner() -> None:
    box = [Box(center=(1.0, 1.0), size=(0.2, 0.2), angle=math.pi / 4)]
    c = clearances(ARM, STRAIGHT, box, 0.0)
    np.testing.assert_allclose(c[0, 0], 1.0 - 0.1 * math.sqrt(2.0) - HW)


def test_box_below_the_arm_is_on_the_right() -> None:
    reading = sense(ARM, STRAIGHT, [Box(center=(2.0, -0.5), size=(0.4, 0.2))], 0.0)
    np.testing.assert_allclose(reading.d, [0.38, 0.38])


def test_box_crossed_by_a_link_gives_minus_penetration_depth() -> None:
    # box x in [0.5, 0.7], y in [-0.5, 0.5]: deepest point of link 1 is the centre, 0.1 deep
    box = [Box(center=(0.6, 0.0), size=(0.2, 1.0))]
    reading = sense(ARM, STRAIGHT, box, 0.0)
    assert reading.clearance == pytest.approx(-0.1 - HW)
    assert reading.collided
    assert reading.d[0] == 0.0


def test_link_entirely_inside_a_box() -> None:
    # box x in [-0.4, 1.6], y in [-0.5, 0.5]; link 1 lies inside, link 2 leaves it at x = 1.6
    box = [Box(center=(0.6, 0.0), size=(2.0, 1.0))]
    c = clearances(ARM, STRAIGHT, box, 0.0)
    np.testing.assert_allclose(c[:, 0], [-0.5 - HW, -0.4 - HW])


def test_mixed_kinds_keep_the_order_of_the_obstacle_list() -> None:
    obstacles: list[Obstacle] = [
        Box(center=(1.0, 0.5), size=(0.4, 0.2)),
        Disc(center=(1.8, -0.4), radius=0.1),
        Segment(start=(0.0, 0.7), end=(3.0, 0.7)),
    ]
    c = clearances(ARM, STRAIGHT, obstacles, 0.0)
    np.testing.assert_allclose(c[0], [0.38, math.hypot(0.6, 0.4) - 0.12, 0.68])
    np.testing.assert_allclose(c[1], [0.38, 0.28, 0.68])  # box corner (1.2, 0.4) above the elbow


# ------------------------------------------------------------------------------------------------
# Shapes and validation
# ------------------------------------------------------------------------------------------------


def test_single_configuration_has_no_batch_axes() -> None:
    reading = sense(ARM, STRAIGHT, [Disc(center=(1.0, 1.0), radius=0.1)], 0.0)
    assert reading.d.shape == (2,)
    assert reading.nearest.shape == (2,)
    assert isinstance(reading.clearance, np.ndarray) and reading.clearance.shape == ()
    assert isinstance(reading.collided, np.ndarray) and reading.collided.shape == ()


def test_q_and_t_batch_axes_broadcast() -> None:
    obstacles = [Disc(center=(1.0, 1.0), radius=0.1)]
    assert sense(ARM, np.zeros((4, 1, 2)), obstacles, np.zeros(3)).d.shape == (4, 3, 2)
    assert sense(ARM, STRAIGHT, obstacles, np.zeros(5)).clearance.shape == (5,)
    assert clearances(ARM, np.zeros((4, 2)), obstacles * 3, 0.0).shape == (4, 2, 3)


@pytest.mark.parametrize(
    ("make", "match"),
    [
        (lambda: Disc(center=(0.0, 0.0), radius=0.0), r"Disc: radius: expected .*> 0, got 0.0"),
        (lambda: Disc(center=(0.0, 0.0), radius=-1.0, name="rock"), r"Disc 'rock': radius"),
        (lambda: Disc(center=(math.nan, 0.0), radius=1.0), r"center: expected a pair .*got"),
        (lambda: Disc(center=(0.0, 0.0, 0.0), radius=1.0), r"center: expected a pair"),  # type: ignore[arg-type]
        (lambda: Disc(center=(0.0, 0.0), radius=math.inf), r"radius: expected a finite"),
        (lambda: Disc(center=(0, 0), radius=1, velocity=(math.inf, 0)), r"velocity: expected"),
        (lambda: Disc(center=(0, 0), radius=1, appear_at=math.nan), r"appear_at: expected"),
        (lambda: Segment(start=(1.0, 1.0), end=(1.0, 1.0)), r"end: expected a point distinct"),
        (lambda: Segment(start=(0, 0), end=(1, 0), thickness=-0.1), r"thickness: expected .*>= 0"),
        (lambda: Box(center=(0.0, 0.0), size=(1.0, 0.0)), r"size: expected two sides > 0"),
        (lambda: Box(center=(0.0, 0.0), size=(1.0, 1.0), angle=math.nan), r"angle: expected"),
    ],
)
def test_invalid_obstacle_raises_value_error_saying_what_was_expected(
    make: object, match: str
) -> None:
    with pytest.raises(ValueError, match=match):
        make()  # type: ignore[operator]


def test_obstacle_fields_are_normalised_to_float_tuples() -> None:
    disc = Disc(center=np.array([1, 2]), radius=1)  # type: ignore[arg-type]
    assert disc.center == (1.0, 2.0) and isinstance(disc.center[0], float)
    assert disc.velocity == (0.0, 0.0)


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda: sense(ARM, [0.0, 0.0, 0.0], [], 0.0), r"q: expected .*shape \(\.\.\., 2\)"),
        (lambda: sense(ARM, [math.nan, 0.0], [], 0.0), r"q: expected finite"),
        (lambda: sense(ARM, STRAIGHT, [], 0.0, sonar_range=0.0), r"sonar_range.*> 0"),
        (lambda: sense(ARM, STRAIGHT, [], 0.0, half_width=-1.0), r"half_width.*>= 0"),
        (lambda: sense(ARM, STRAIGHT, ["rock"], 0.0), r"expected Disc, Segment or Box"),  # type: ignore[list-item]
        (lambda: clearances(ARM, STRAIGHT, [], math.inf), r"t: expected finite"),
    ],
)
def test_invalid_call_raises_input_error(call: object, match: str) -> None:
    with pytest.raises(InputError, match=match):
        call()  # type: ignore[operator]


# ------------------------------------------------------------------------------------------------
# Brute-force oracle for the distances
# ------------------------------------------------------------------------------------------------


coord = st.floats(-3.0, 3.0, allow_nan=False)
point = st.tuples(coord, coord)
angle = st.floats(-math.pi, math.pi, allow_nan=False)
discs = st.builds(lambda c, r: Disc(center=c, radius=r), point, st.floats(0.01, 0.8))
segments = st.builds(
    lambda ab, w: Segment(start=ab[0], end=ab[1], thickness=w),
    st.tuples(point, point).filter(lambda ab: math.dist(*ab) > 0.01),
    st.floats(0.0, 0.2),
)
boxes = st.builds(
    lambda c, w, h, th: Box(center=c, size=(w, h), angle=th),
    point,
    st.floats(0.01, 2.0),
    st.floats(0.01, 2.0),
    angle,
)
any_obstacle = st.one_of(discs, segments, boxes)


@settings(max_examples=60, deadline=None)
@given(
    q=st.tuples(angle, angle),
    obstacle=any_obstacle,
    half_width=st.sampled_from([0.0, HW, 0.1]),
)
def test_clearances_match_brute_force_sampling(
    q: tuple[float, float], obstacle: Obstacle, half_width: float
) -> None:
    exact = clearances(ARM, q, [obstacle], 0.0, half_width=half_width)[:, 0]
    brute, err = oracles.brute_clearance(ARM.lengths, np.array(q), obstacle, 0.0, half_width)
    np.testing.assert_array_less(np.abs(exact - brute), err + 1e-9)


@settings(max_examples=30, deadline=None)
@given(
    q=st.tuples(angle, angle),
    obstacle=st.builds(
        lambda o, v, t0: type(o)(
            **{**{f: getattr(o, f) for f in o.__dataclass_fields__}, "velocity": v,
               "appear_at": t0}
        ),
        any_obstacle, st.tuples(st.floats(-1, 1), st.floats(-1, 1)), st.floats(0.0, 3.0),
    ),
    t=st.floats(0.0, 4.0),
)
def test_clearances_of_moving_and_appearing_obstacles_match_brute_force_sampling(
    q: tuple[float, float], obstacle: Obstacle, t: float
) -> None:
    exact = clearances(ARM, q, [obstacle], t)[:, 0]
    brute, err = oracles.brute_clearance(ARM.lengths, np.array(q), obstacle, t, HW)
    if t < obstacle.appear_at:
        np.testing.assert_array_equal(exact, np.inf)
    else:
        np.testing.assert_array_less(np.abs(exact - brute), err + 1e-9)


# ------------------------------------------------------------------------------------------------
# Side: d < 0 exactly when increasing q_i brings the link closer (finite differences)
# ------------------------------------------------------------------------------------------------


def _random_obstacle(rng: np.random.Generator) -> Obstacle:
    kind = rng.integers(3)
    centre = tuple(rng.uniform(-2.5, 2.5, 2))
    if kind == 0:
        return Disc(center=centre, radius=rng.uniform(0.05, 0.3))
    if kind == 1:
        return Segment(start=centre, end=tuple(np.array(centre) + rng.uniform(-1, 1, 2)))
    return Box(center=centre, size=tuple(rng.uniform(0.05, 0.6, 2)), angle=rng.uniform(-3, 3))


def test_sign_of_d_matches_the_direction_that_shrinks_the_clearance() -> None:
    rng = np.random.default_rng(0)
    eps, checked = 1e-6, 0
    for _ in range(150):
        q = rng.uniform(-math.pi, math.pi, 2)
        obstacles = [_random_obstacle(rng) for _ in range(3)]
        reading = sense(ARM, q, obstacles, 0.0, sweep=False)
        for joint in range(2):
            k = int(reading.nearest[joint])
            if k < 0 or reading.clearance <= 0.0:
                continue
            links = slice(0, 2) if joint == 0 else slice(1, 2)
            step = np.zeros(2)
            step[joint] = eps
            up = clearances(ARM, q + step, obstacles, 0.0)[links, k].min()
            down = clearances(ARM, q - step, obstacles, 0.0)[links, k].min()
            if abs(up - down) < 1e-9:  # obstacle behind the joint: rotation does not matter
                continue
            checked += 1
            assert (reading.d[joint] < 0) == (up < down)
    assert checked > 150


# ------------------------------------------------------------------------------------------------
# Symmetry and batching
# ------------------------------------------------------------------------------------------------


def _reflect(p: tuple[float, float], phi: float) -> tuple[float, float]:
    c, s = math.cos(2 * phi), math.sin(2 * phi)
    return (c * p[0] + s * p[1], s * p[0] - c * p[1])


def _mirror(o: Obstacle, phi: float) -> Obstacle:
    """Mirror image of an obstacle in the line through the origin at angle phi."""
    if isinstance(o, Disc):
        return Disc(center=_reflect(o.center, phi), radius=o.radius)
    if isinstance(o, Segment):
        return Segment(
            start=_reflect(o.start, phi), end=_reflect(o.end, phi), thickness=o.thickness
        )
    return Box(center=_reflect(o.center, phi), size=o.size, angle=2 * phi - o.angle)


def _to_world(along: float, offset: float, phi: float) -> tuple[float, float]:
    c, s = math.cos(phi), math.sin(phi)
    return (c * along - s * offset, s * along + c * offset)


side = st.sampled_from([-1.0, 1.0])


@st.composite
def one_side_obstacle(draw: st.DrawFn, phi: float) -> Obstacle:
    """An obstacle lying strictly on one side of the line at angle phi (in arm coordinates)."""
    sign = draw(side)
    along = draw(st.floats(-1.0, 3.0))
    offset = sign * draw(st.floats(0.05, 1.5))
    kind = draw(st.integers(0, 2))
    if kind == 0:
        return Disc(center=_to_world(along, offset, phi), radius=draw(st.floats(0.01, 0.5)))
    if kind == 1:
        along2 = draw(st.floats(-1.0, 3.0))
        offset2 = sign * draw(st.floats(0.05, 1.5))
        return Segment(
            start=_to_world(along, offset, phi),
            end=_to_world(along2, offset2 + 1e-3 * sign, phi),
            thickness=draw(st.floats(0.0, 0.05)),
        )
    w, h = draw(st.floats(0.01, 0.5)), draw(st.floats(0.01, 0.5))
    centre_offset = offset + sign * math.hypot(w, h) / 2  # every corner on the same side
    return Box(center=_to_world(along, centre_offset, phi), size=(w, h), angle=draw(angle))


@settings(max_examples=100, deadline=None)
@given(data=st.data(), phi=angle)
def test_mirroring_in_the_straight_arm_line_flips_the_sign_of_d(
    data: st.DataObject, phi: float
) -> None:
    obstacle = data.draw(one_side_obstacle(phi))
    q = [phi, 0.0]
    original = sense(ARM, q, [obstacle], 0.0)
    mirrored = sense(ARM, q, [_mirror(obstacle, phi)], 0.0)
    sensed = original.nearest >= 0
    np.testing.assert_allclose(mirrored.d[sensed], -original.d[sensed], atol=1e-9)
    np.testing.assert_array_equal(mirrored.d[~sensed], 2.8)
    if original.clearance > 0.0:
        assert np.all(original.d[sensed] != 0.0)
    np.testing.assert_allclose(mirrored.clearance, original.clearance, atol=1e-9)


def test_mirroring_a_bent_arm_in_the_line_of_link_1_flips_the_sign_of_d() -> None:
    rng = np.random.default_rng(0)
    for _ in range(100):
        q = rng.uniform(-math.pi, math.pi, 2)
        obstacle = _random_obstacle(rng)
        original = sense(ARM, q, [obstacle], 0.0)
        mirrored = sense(ARM, [q[0], -q[1]], [_mirror(obstacle, q[0])], 0.0)
        assert mirrored.nearest.tolist() == original.nearest.tolist()
        expected = np.where(original.nearest >= 0, -original.d, 2.8)
        np.testing.assert_allclose(mirrored.d, expected, atol=1e-9)
        np.testing.assert_allclose(mirrored.clearance, original.clearance, atol=1e-9)


moving_obstacle = st.builds(
    lambda o, v, t0: type(o)(
        **{**{f: getattr(o, f) for f in o.__dataclass_fields__}, "velocity": v, "appear_at": t0}
    ),
    any_obstacle,
    st.tuples(st.floats(-1, 1), st.floats(-1, 1)),
    st.floats(0.0, 3.0),
)


@settings(max_examples=60, deadline=None)
@given(
    q=st.lists(st.tuples(angle, angle), min_size=1, max_size=6),
    times=st.lists(st.floats(0.0, 4.0), min_size=6, max_size=6),
    obstacles=st.lists(moving_obstacle, max_size=5),
)
def test_batch_call_equals_per_sample_calls(
    q: list[tuple[float, float]], times: list[float], obstacles: list[Obstacle]
) -> None:
    qs, ts = np.array(q), np.array(times[: len(q)])
    batch = sense(ARM, qs, obstacles, ts, sonar_range=1.5)
    for k in range(len(q)):
        one = sense(ARM, qs[k], obstacles, ts[k], sonar_range=1.5)
        np.testing.assert_allclose(batch.d[k], one.d, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(batch.clearance[k], one.clearance, rtol=1e-12)
        assert batch.nearest[k].tolist() == one.nearest.tolist()
        assert bool(batch.collided[k]) == bool(one.collided)
    assert np.all(np.abs(batch.d) <= 1.5)
    # joint 1 sees every link: |d_1| is never below the overall clearance (clipped to
    # [0, range]), the balance of the two sides only moves it towards the range ...
    literal = sense(ARM, qs, obstacles, ts, sonar_range=1.5, sweep=False)
    expected = np.where(batch.clearance <= 1.5, np.clip(batch.clearance, 0.0, 1.5), 1.5)
    assert np.all(np.abs(literal.d[:, 0]) >= expected - 1e-12)


def test_sweep_distance_of_a_disc_beside_a_link_is_its_clearance() -> None:
    # disc straight above the middle of link 1: the motion of the closest point points at it
    reading = sense(ARM, STRAIGHT, [Disc(center=(0.6, 0.5), radius=0.1)], 0.0)
    assert reading.d[0] == pytest.approx(-(0.5 - 0.1 - HW))


def test_sweep_distance_is_continuous_as_an_obstacle_crosses_the_link_line() -> None:
    # a disc beyond the tip moving down across the arm's line: the literal signed distance jumps
    # from -0.73 to +0.73 m, the sweep distance changes side only once the obstacle is "far"
    ys = np.linspace(0.6, -0.6, 241)
    swept, literal = [], []
    for y in ys:
        disc = [Disc(center=(3.2, float(y)), radius=0.15)]
        swept.append(sense(ARM, STRAIGHT, disc, 0.0).d[0])
        literal.append(sense(ARM, STRAIGHT, disc, 0.0, sweep=False).d[0])
    swept_d, literal_d = np.array(swept), np.array(literal)
    flips = np.flatnonzero(np.sign(swept_d[1:]) != np.sign(swept_d[:-1]))
    assert len(flips) == 1 and swept_d[0] < 0 < swept_d[-1]  # left above the line, right below
    assert np.abs(swept_d[flips]).min() > 2.0 and np.abs(swept_d[flips + 1]).min() > 2.0
    flip = np.flatnonzero(np.sign(literal_d[1:]) != np.sign(literal_d[:-1]))
    assert np.abs(literal_d[flip]).max() < 0.8
    # so the paper's planner force, whose far terms add nothing, is continuous along the way
    import fuzzyrled

    ctl = fuzzyrled.compile(fuzzyrled.load_builtin("rled_avoidance"))
    force = ctl({"d": swept_d, "e": 0.0})["F"]
    assert np.abs(np.diff(force)).max() < 0.05
    assert np.abs(np.diff(ctl({"d": literal_d, "e": 0.0})["F"])).max() > 0.5


# ---------------------------------------------------------------------- the Sonar fast path

SONAR_SETS: dict[str, tuple[Obstacle, ...]] = {
    "paper": (
        Disc(center=(1.9, 1.4), radius=0.15, velocity=(0.0, -0.3)),
        Disc(center=(3.4, 0.2), radius=0.15),
    ),
    "discs appearing": (
        Disc(center=(0.6, 0.5), radius=0.1),
        Disc(center=(-0.5, 0.8), radius=0.3, appear_at=1.0),
        Disc(center=(0.0, -1.5), radius=0.2, velocity=(0.3, 0.3), appear_at=-0.5),
    ),
    "static discs": (Disc(center=(1.0, 1.0), radius=0.2), Disc(center=(-1.0, 0.5), radius=0.1)),
    "mixed": (
        Disc(center=(0.6, 0.5), radius=0.1),
        Segment(start=(1.5, -2.0), end=(2.0, 2.0), thickness=0.1),
        Box(center=(-1.2, 1.2), size=(0.6, 0.3), angle=-0.3, appear_at=2.0),
    ),
}


@pytest.mark.parametrize("sweep", [True, False])
def test_sonar_matches_a_per_state_reference_of_the_documented_rule(sweep: bool) -> None:
    discs = SONAR_SETS["discs appearing"] + SONAR_SETS["paper"]
    sonar = Sonar.from_arm(ARM, discs, sweep=sweep)
    rng = np.random.default_rng(2)
    q = rng.uniform(-math.pi, math.pi, (150, 2))
    q[:3] = [[0.0, 0.0], [0.0, math.pi / 2], [math.pi, -math.pi / 2]]
    t = rng.uniform(0.0, 3.0, 150)
    reading = sonar(t, q)
    for b in range(150):
        d, nearest, clearance = oracles.sonar_reading_discs(
            ARM.lengths, (float(q[b, 0]), float(q[b, 1])), discs, float(t[b]), half_width=HW,
            sonar_range=2.8, sweep=sweep,
        )
        np.testing.assert_allclose(reading.d[b], d, rtol=1e-12, atol=1e-12)
        assert reading.nearest[b].tolist() == nearest
        assert reading.clearance[b] == pytest.approx(clearance, rel=1e-12, abs=1e-12)
        assert bool(reading.collided[b]) == (clearance <= 0.0)


def test_disc_behind_the_base_is_sided_by_the_direction_of_link_1() -> None:
    # closest point of link 1 is the base itself: the lever is link 1's direction (+x), and the
    # disc above that line is on the left of joint 1
    sonar = Sonar.from_arm(ARM, [Disc(center=(-0.5, 0.3), radius=0.1)], sweep=False)
    reading = sonar(0.0, STRAIGHT)
    assert reading.d[0] == pytest.approx(-(math.hypot(0.5, 0.3) - 0.1 - HW))
    assert reading.d[1] == pytest.approx(-(math.hypot(1.7, 0.3) - 0.1 - HW))


def test_sonar_of_an_empty_batch_keeps_the_shapes() -> None:
    reading = Sonar.from_arm(ARM, SONAR_SETS["paper"])(0.0, np.zeros((0, 2)))
    assert reading.d.shape == (0, 2) and reading.nearest.shape == (0, 2)
    assert reading.clearance.shape == (0,) and reading.collided.shape == (0,)


def test_sonar_from_arm_takes_the_link_lengths_and_options() -> None:
    sonar = Sonar.from_arm(_Arm(lengths=(1.0, 2.0)), [], sonar_range=1.5, sweep=False)
    assert (sonar.lengths, sonar.sonar_range, sonar.half_width, sonar.sweep) == (
        (1.0, 2.0), 1.5, 0.02, False
    )
    assert sonar(0.0, STRAIGHT).d.tolist() == [1.5, 1.5]


@pytest.mark.parametrize(
    ("t", "q", "match"),
    [
        (0.0, [0.0, math.nan], "finite joint angles"),
        (0.0, [0.0, 0.0, 0.0], r"shape \(\.\.\., 2\)"),
        (math.inf, [0.0, 0.0], "finite times"),
    ],
)
def test_sonar_call_refuses_bad_angles_and_times(t: float, q: list[float], match: str) -> None:
    with pytest.raises(InputError, match=match):
        Sonar.from_arm(ARM, SONAR_SETS["paper"])(t, q)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"sonar_range": 0.0}, "sonar_range"),
        ({"half_width": -0.1}, "half_width"),
    ],
)
def test_sonar_checks_its_options_once_at_construction(
    kwargs: dict[str, float], match: str
) -> None:
    with pytest.raises(InputError, match=match):
        Sonar.from_arm(ARM, SONAR_SETS["paper"], **kwargs)  # type: ignore[arg-type]
