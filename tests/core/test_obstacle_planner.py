"""core.planners.obstacles on seeded scenarios: every answer keeps the clearance asked for.

Each answer is checked independently (tests/core/dense_check.py: the path re-integrated densely
from its segments by the test's own curvature law, its dense chords' exact distances): its true
clearance is at least the requested one (to the check's resolution), the reported
``min_clearance`` is at least the requested one and never above the true distance, the path ends
at the goal and keeps the curvature limits.  Scenarios: the benchmark's families
(bench/obstacle_scenarios.py) and fleets of random two-pose queries on random box maps.
``SMOOTHPATH_OBSTACLE_SCENARIOS`` multiplies the counts (``make test-obstacles``).
"""

from __future__ import annotations

import importlib.util
import math
import os
import time
from pathlib import Path

import numpy as np
import pytest
import shapely
from dense_check import STEP, forbidden, independent_clearance

from smoothpath.core.checks import path_checks
from smoothpath.core.errors import InvalidInput, NoPath
from smoothpath.core.geometry.pose_table import PoseTable
from smoothpath.core.planners.batch import solve_many
from smoothpath.core.planners.obstacles import WorldPlan, plan_in_world
from smoothpath.core.planners.two_pose import assemble
from smoothpath.core.shapes.tuning import Limits, tune
from smoothpath.core.world.clearance import certified_clearances
from smoothpath.core.world.polygons import World, build_world

ROOT = Path(__file__).resolve().parents[2]
SCALE = max(1, int(os.environ.get("SMOOTHPATH_OBSTACLE_SCENARIOS", "1")))
#: Resolution of the independent check: the dense chords' bound (STEP^2 / 8 at k_max = 1) and the
#: re-integration's error.
RESOLUTION = STEP**2 / 8 + 1e-6


def _scenarios():
    spec = importlib.util.spec_from_file_location(
        "smoothpath_obstacle_scenarios", ROOT / "bench" / "obstacle_scenarios.py"
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


SC = _scenarios()


@pytest.fixture(scope="module")
def table():
    return PoseTable(tune(Limits(1.0, 1.0, None), "auto"))


def _assert_clear(table, plan, goal, world: World, tree, clearance: float, reported: float) -> None:
    path = plan.path
    checks = path_checks(path, goal, table.tuning)
    assert checks["within_limits"]
    assert checks["end_position_error"] < 1e-8 and checks["end_heading_error"] < 1e-9
    lower, upper = independent_clearance(path, tree)
    assert reported >= clearance
    assert reported <= upper + 1e-12  # a lower bound of the true distance
    assert lower >= clearance - RESOLUTION  # the true clearance is the one asked for
    if clearance == 0.0:
        assert upper > 0.0  # never into an obstacle


def _world(s) -> World:
    return build_world([[o] for o in s["obstacles"]], s["keep_in"])


@pytest.mark.parametrize("family", SC.FAMILIES)
def test_every_answer_of_a_family_keeps_its_clearance(table, family):
    count = {"boxes200": 2}.get(family, 8) * SCALE
    solved = 0
    for s in SC.scenarios(family, count, seed=1000):
        world = _world(s)
        try:
            found = plan_in_world(
                table, s["start"], s["goal"], world, s["clearance"], deadline=time.perf_counter() + 10.0
            )
        except NoPath as exc:
            assert exc.code == "no_path" and "m" in exc.message
            continue
        solved += 1
        _assert_clear(table, found.plan, s["goal"], world, forbidden(world), s["clearance"], found.clearance.lower)
    if family in ("corridor", "boxes20", "wall_gap"):
        assert solved == count
    assert solved >= count // 2


def _fleet(rng, n_boxes: int, size: float):
    boxes = []
    for _ in range(n_boxes):
        w, h = rng.uniform(0.5, 3.0, 2)
        cx, cy = rng.uniform(-size, size, 2)
        boxes.append(
            shapely.affinity.rotate(shapely.box(cx - w / 2, cy - h / 2, cx + w / 2, cy + h / 2), rng.uniform(0, 180))
        )
    keep = shapely.box(-1.6 * size, -1.6 * size, 1.6 * size, 1.6 * size) if rng.random() < 0.5 else None
    return World(boxes, keep)


@pytest.mark.parametrize("seed", range(3))
def test_fleets_on_one_map_keep_their_clearance(table, seed):
    """Many two-pose queries on one map, as POST /plan/batch plans them: the obstacle-free paths all
    certified at once, the ones that clip planned around; points too near are refused."""
    rng = np.random.default_rng(seed)
    world = _fleet(rng, 8, 15.0)
    tree = forbidden(world)
    clearance = float(rng.choice([0.0, 0.3, 0.8]))
    n = 250 * SCALE
    starts = np.column_stack([rng.uniform(-20, 20, (n, 2)), rng.uniform(-math.pi, math.pi, n)])
    goals = np.column_stack([rng.uniform(-20, 20, (n, 2)), rng.uniform(-math.pi, math.pi, n)])
    ds, _ = world.point_distances(starts[:, 0], starts[:, 1])
    dg, _ = world.point_distances(goals[:, 0], goals[:, 1])
    ok = (np.minimum(ds, dg) >= clearance) & (np.minimum(ds, dg) > 0.0)
    # the refused points: each really is inside, outside or too near (shapely's distance)
    for i in np.flatnonzero(~ok)[:20]:
        with pytest.raises(InvalidInput):
            plan_in_world(table, tuple(starts[i]), tuple(goals[i]), world, clearance)
    starts, goals = starts[ok], goals[ok]
    plans = [
        assemble(table, tuple(a), tuple(b), w, e)
        for a, b, (_, w, e) in zip(starts, goals, solve_many(table, starts, goals))
    ]
    found = certified_clearances([p.path for p in plans], world)
    answered = routes = 0
    deadline = time.perf_counter() + 60.0 * SCALE
    for a, b, plan, c in zip(starts, goals, plans, found):
        if not (c.lower >= clearance and (clearance > 0.0 or c.lower > 0.0)):
            if time.perf_counter() > deadline:
                continue
            try:
                wp = plan_in_world(table, tuple(a), tuple(b), world, clearance, deadline=time.perf_counter() + 5.0)
            except NoPath:
                continue
            routes += 1
            plan, c = wp.plan, wp.clearance
        _assert_clear(table, plan, tuple(b), world, tree, clearance, c.lower)
        answered += 1
    assert answered >= 0.9 * len(plans) and routes > 0


def test_a_clear_obstacle_free_answer_is_the_answer(table):
    world = build_world([[[[[20, 20], [21, 20], [21, 21], [20, 21], [20, 20]]]]])
    found = plan_in_world(table, (0, 0, 0), (10, 3, 1), world, 1.0)
    assert isinstance(found, WorldPlan) and found.method == "free" and found.attempts == 0
    from smoothpath.core.planners.two_pose import plan_two_pose

    free = plan_two_pose(table, (0, 0, 0), (10, 3, 1))
    assert found.plan.word == free.word and found.plan.length == free.length


def test_a_wall_with_a_gap_is_passed_through_the_gap(table):
    wall = [[[[[4, -30], [5, -30], [5, 6], [4, 6], [4, -30]]]], [[[[4, 10], [5, 10], [5, 30], [4, 30], [4, 10]]]]]
    world = build_world(wall)
    found = plan_in_world(table, (0, 0, 0), (10, 0, 0), world, 0.5)
    assert found.method == "route" and found.clearance.lower >= 0.5 and found.via_points
    x = found.plan.path.sample(np.linspace(0, found.plan.path.length, 2000))
    cross = np.flatnonzero((x["x"][:-1] < 4.5) & (x["x"][1:] >= 4.5))
    assert cross.size == 1 and 6.5 <= x["y"][cross[0]] <= 9.5


def test_no_path_names_what_blocks_it(table):
    world = build_world(
        [[[[[-1, -10], [1, -10], [1, 10], [-1, 10], [-1, -10]]]]],
        keep_in=[[[-10, -5], [10, -5], [10, 5], [-10, 5], [-10, -5]]],
    )
    with pytest.raises(NoPath) as err:
        plan_in_world(table, (-5, 0, 0), (5, 0, 0), world, 0.5)
    assert err.value.code == "no_path" and err.value.field == "obstacles[0]"
    assert "close every way" in err.value.message


def test_the_via_points_of_a_route_are_kept_among_obstacles(table):
    world = build_world([[[[[4, -1], [6, -1], [6, 1], [4, 1], [4, -1]]]]])
    found = plan_in_world(table, (0, 0, 0), (20, 0, 0), world, 0.5, via_points=[(10, 0)])
    plan = found.plan
    assert len(plan.waypoint_s) == 1 and found.clearance.lower >= 0.5
    from smoothpath.core.planners.route import waypoint_errors

    assert max(waypoint_errors(plan, [(10, 0)])) < 1e-8
