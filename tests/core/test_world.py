"""core.world: validated polygons, the forbidden set, and the certified clearance of paths.

The certified clearance is compared with an independent check (tests/core/dense_check.py: the
path re-integrated densely from its segments by the test's own curvature law and trapezoid rule,
its dense chords' exact distances): it must never exceed the true distance, and be close to it.
"""

from __future__ import annotations

import math
import os

import numpy as np
import pytest
import shapely
from dense_check import forbidden, independent_clearance

from smoothpath.core.errors import InvalidInput
from smoothpath.core.geometry.pose_table import PoseTable
from smoothpath.core.planners.batch import solve_many
from smoothpath.core.planners.two_pose import assemble
from smoothpath.core.shapes.tuning import Limits, tune
from smoothpath.core.world.clearance import TOLERANCE, certified_clearance, certified_clearances
from smoothpath.core.world.polygons import KEEP_IN, World, build_world
from smoothpath.core.world.roadmap import Roadmap

SQUARE = [[[0, 0], [2, 0], [2, 2], [0, 2], [0, 0]]]
#: make test-obstacles runs more seeds (SMOOTHPATH_OBSTACLE_SCENARIOS times as many).
SCALE = max(1, int(os.environ.get("SMOOTHPATH_OBSTACLE_SCENARIOS", "1")))


@pytest.fixture(scope="module")
def table():
    return PoseTable(tune(Limits(1.0, 1.0, None), "auto"))


# -- polygons -----------------------------------------------------------------------------
def test_a_self_intersecting_polygon_is_refused_with_shapelys_reason_and_its_index():
    bow = [[[0, 0], [2, 2], [2, 0], [0, 2], [0, 0]]]
    with pytest.raises(InvalidInput) as err:
        build_world([[SQUARE], [bow]])
    assert err.value.field == "obstacles[1]"
    assert "Self-intersection" in err.value.message and "[1 1]" in err.value.message


@pytest.mark.parametrize(
    "ring, why",
    [
        ([[0, 0], [1, 0], [0, 1]], "at least 4"),
        ([[0, 0], [1, 0], [1, 1], [0, 1]], "not closed"),
        ([[0, 0], [1, 0], [math.nan, 1], [0, 0]], "finite"),
    ],
)
def test_rings_that_are_too_short_unclosed_or_not_finite_name_their_ring(ring, why):
    with pytest.raises(InvalidInput) as err:
        build_world([[SQUARE, [ring]]])
    assert err.value.field == "obstacles[0][1][0]" and why in err.value.message


def test_a_multipolygon_whose_parts_overlap_is_refused():
    other = [[[1, 1], [3, 1], [3, 3], [1, 3], [1, 1]]]
    with pytest.raises(InvalidInput) as err:
        build_world([[SQUARE, other]])
    assert err.value.field == "obstacles[0]" and "MultiPolygon" in err.value.message


def test_points_inside_outside_or_too_near_are_refused_with_the_distance():
    world = build_world([[SQUARE]], keep_in=[[[-10, -10], [10, -10], [10, 10], [-10, 10], [-10, -10]]])
    with pytest.raises(InvalidInput, match="inside obstacles\\[0\\]") as err:
        world.check_point((1.0, 1.0), "start", 0.0)
    assert err.value.field == "start"
    with pytest.raises(InvalidInput, match="outside keep_in"):
        world.check_point((11.0, 0.0), "goal", 0.0)
    with pytest.raises(InvalidInput, match="0.5 m from obstacles\\[0\\], nearer than the clearance of 1 m"):
        world.check_point((2.5, 1.0), "waypoints[0]", 1.0)
    with pytest.raises(InvalidInput, match="0.5 m from keep_in \\(its boundary\\)"):
        world.check_point((9.5, 5.0), "goal", 1.0)
    assert world.check_point((5.0, 5.0), "goal", 1.0) == pytest.approx(math.hypot(3, 3))


def test_chord_distances_are_shapelys_and_name_the_nearest_piece():
    world = build_world([[SQUARE]], keep_in=[[[-10, -10], [10, -10], [10, 10], [-10, 10], [-10, -10]]])
    d, owner = world.chord_distances(
        np.array([4.0, -9.0, 1.0]), np.array([1.0, 0.0, -1.0]), np.array([5.0, -9.5, 1.0]), np.array([1.0, 0.0, 3.0])
    )
    assert d.tolist() == pytest.approx([2.0, 0.5, 0.0])
    assert owner.tolist() == [0, KEEP_IN, 0]


# -- the certified clearance ----------------------------------------------------------------
def _random_world(rng, n: int, size: float, keep_in: bool) -> World:
    c = rng.uniform(-size, size, (n, 2))
    wh = rng.uniform(0.3, 3.0, (n, 2))
    boxes = [shapely.box(x - w / 2, y - h / 2, x + w / 2, y + h / 2) for (x, y), (w, h) in zip(c, wh)]
    boxes = [shapely.affinity.rotate(b, rng.uniform(0, 180)) for b in boxes]
    fence = shapely.box(-1.5 * size, -1.5 * size, 1.5 * size, 1.5 * size) if keep_in else None
    return World(boxes, fence)


@pytest.mark.parametrize("seed", range(4 * SCALE))
def test_the_certified_clearance_is_a_lower_bound_of_the_independent_distance_and_close_to_it(table, seed):
    rng = np.random.default_rng(seed)
    n = 150
    starts = np.column_stack([rng.uniform(-12, 12, (n, 2)), rng.uniform(-math.pi, math.pi, n)])
    goals = np.column_stack([rng.uniform(-12, 12, (n, 2)), rng.uniform(-math.pi, math.pi, n)])
    solved = solve_many(table, starts, goals)
    paths = [assemble(table, tuple(a), tuple(b), w, e).path for a, b, (_, w, e) in zip(starts, goals, solved)]
    world = _random_world(rng, 6, 12.0, keep_in=bool(seed % 2))
    tree = forbidden(world)
    found = certified_clearances(paths, world)
    assert found == [certified_clearance(p, world) for p in paths[:10]] + found[10:]
    positive = 0
    for path, c in zip(paths, found):
        lower, upper = independent_clearance(path, tree)
        # never above the true distance (which is at most the dense points' least distance)...
        assert c.lower <= upper + 1e-12
        # ... and where the path is clear, close to it (within the refinement tolerance)
        if upper > 0.0:
            positive += 1
            assert c.lower >= lower - 2 * TOLERANCE - 1e-6  # the last pieces bound, both ways
            assert c.lower <= upper
        assert 0.0 <= c.s <= path.length
    assert positive > n // 4


def test_a_path_through_an_obstacle_has_no_positive_clearance(table):
    ((length, word, elems),) = solve_many(table, [(0, 0, 0)], [(10, 0, 0)])
    path = assemble(table, (0, 0, 0), (10, 0, 0), word, elems).path
    world = build_world([[[[[4, -1], [6, -1], [6, 1], [4, 1], [4, -1]]]]])
    c = certified_clearance(path, world)
    assert c.lower <= 0.0 and c.owner == 0 and 4.0 <= c.s <= 6.0


def test_an_empty_world_has_infinite_clearance(table):
    ((length, word, elems),) = solve_many(table, [(0, 0, 0)], [(3, 4, 1)])
    path = assemble(table, (0, 0, 0), (3, 4, 1), word, elems).path
    assert certified_clearance(path, World([])).lower == math.inf


# -- the roadmap ----------------------------------------------------------------------------
def test_the_roadmaps_polyline_keeps_the_inflation_and_the_visibility_path_is_not_longer():
    rng = np.random.default_rng(3)
    world = _random_world(rng, 25, 15.0, keep_in=False)
    a, b = (-20.0, -20.0), (20.0, 20.0)
    rm = Roadmap(world, 0.5, points=[a, b], pad=2.0)
    legs = rm.polyline([a, b])
    assert legs is not None
    poly = legs[0]
    assert np.allclose(poly[0], a) and np.allclose(poly[-1], b)
    lines = shapely.linestrings(np.stack([poly[:-1], poly[1:]], axis=1))
    d = shapely.distance(lines, shapely.union_all(list(world.parts)))
    assert d.min() >= 0.5 - 1e-6
    length = float(np.hypot(*np.diff(poly, axis=0).T).sum())
    lb = Roadmap(world, 0.5, points=[a, b], pad=2.0, join="round").visibility_path(a, b)
    assert lb is not None and lb[0] <= length + 1e-9 and lb[0] >= math.dist(a, b)


def test_a_wall_across_the_keep_in_leaves_no_polyline():
    world = build_world(
        [[[[[-1, -10], [1, -10], [1, 10], [-1, 10], [-1, -10]]]]],
        keep_in=[[[-10, -5], [10, -5], [10, 5], [-10, 5], [-10, -5]]],
    )
    assert Roadmap(world, 0.1).polyline([(-5, 0), (5, 0)]) is None
