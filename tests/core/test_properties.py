"""Property tests (hypothesis) of the two-pose planner over arbitrary finite poses.

For any finite poses the planner either returns a path whose independent
re-integration reaches the goal within tolerance and meets every bound, or
raises the documented InvalidInput (poses too far apart to represent).
"""

import math

from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from smoothpath.core.checks import path_checks
from smoothpath.core.dubins import dubins_shortest
from smoothpath.core.errors import InvalidInput
from smoothpath.core.geometry.table_cache import PoseTableCache
from smoothpath.core.planners.two_pose import MAX_NORMALISED_DISTANCE, plan_two_pose
from smoothpath.core.shapes.tuning import Limits, tune

POS_TOL = 1e-9  # x max(1, 1/k_max) m
HEAD_TOL = 1e-9  # rad
CACHE = PoseTableCache(16)
SETTINGS = settings(max_examples=150, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])

scales = st.sampled_from([1e-6, 1e-3, 1.0, 10.0, 1e3, 1e6])  # turning radius (m)
headings = st.floats(-math.pi, math.pi, allow_nan=False)
unit = st.floats(-40.0, 40.0, allow_nan=False)  # in turning radii
shapes = st.sampled_from([(None, None), (1.0, None), (None, 1.0), (1.0, 1.0), (0.2, 0.05)])
offsets = st.floats(-1e6, 1e6, allow_nan=False)  # absolute placement, radii


def _table(scale, shape):
    k = 1.0 / scale
    sig = None if shape[0] is None else shape[0] * k * k
    rho = None if shape[1] is None else shape[1] * k**3
    return CACHE.get(tune(Limits(k, sig, rho)))


def _check(table, start, goal):
    k = table.tuning.k_max
    try:
        plan = plan_two_pose(table, start, goal)
    except InvalidInput as exc:
        dist = math.hypot(goal[0] - start[0], goal[1] - start[1]) * k
        assert exc.field == "goal" and dist > MAX_NORMALISED_DISTANCE
        return
    chk = path_checks(plan.path, goal, table.tuning)
    assert chk["end_position_error"] <= POS_TOL * max(1.0, 1.0 / k), chk
    assert chk["end_heading_error"] <= HEAD_TOL, chk
    assert chk["within_limits"], chk
    dub = dubins_shortest(start, goal, k).length
    assert plan.length >= dub * (1 - 1e-12) - 1e-12 * max(1.0, 1.0 / k)


@SETTINGS
@given(scales, shapes, offsets, offsets, headings, unit, unit, headings)
@example(1.0, (1.0, None), 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)  # start == goal
@example(1.0, (1.0, None), 0.0, 0.0, 0.0, 0.0, 0.0, math.pi)  # U-turn on the spot
@example(1e6, (None, 1.0), 1e6, -1e6, 1.0, 2.0, 0.0, -2.0)  # huge scale and offset
def test_any_poses_get_a_valid_path(scale, shape, ox, oy, h0, dx, dy, h1):
    table = _table(scale, shape)
    start = (ox * scale, oy * scale, h0)
    goal = ((ox + dx) * scale, (oy + dy) * scale, h1)
    _check(table, start, goal)


@SETTINGS
@given(scales, shapes, headings, st.floats(-1e-6, 1e-6), st.floats(0.0, 1e-9))
def test_near_equal_headings_and_coincident_points(scale, shape, h0, dh, d):
    table = _table(scale, shape)
    _check(table, (0.0, 0.0, h0), (d * scale, 0.0, h0 + dh))


@SETTINGS
@given(scales, shapes, headings, st.floats(0.0, 2 * math.pi), st.sampled_from([1.0, -1.0]))
def test_goal_on_a_turning_circle(scale, shape, h0, a, side):
    table = _table(scale, shape)
    # the point at angle a on the left/right unit circle of the start pose, tangent heading
    cx, cy = -side * math.sin(h0), side * math.cos(h0)
    gx = (cx + side * math.sin(h0 + side * a)) * scale
    gy = (cy - side * math.cos(h0 + side * a)) * scale
    _check(table, (0.0, 0.0, h0), (gx, gy, h0 + side * a))


@SETTINGS
@given(scales, shapes, headings, st.floats(0.0, 6.0))
def test_u_turns(scale, shape, h0, lateral):
    table = _table(scale, shape)
    gx, gy = -math.sin(h0) * lateral * scale, math.cos(h0) * lateral * scale
    _check(table, (0.0, 0.0, h0), (gx, gy, h0 + math.pi))


def test_far_beyond_the_representable_distance_is_invalid_input():
    table = _table(1.0, (None, None))
    try:
        plan_two_pose(table, (0.0, 0.0, 0.0), (2e6, 0.0, 0.0))
    except InvalidInput as exc:
        assert exc.field == "goal"
    else:
        raise AssertionError("expected InvalidInput")
