"""Tests of core.geometry.path (Path, sample_positions, reintegrate, true_maxima) and of turns
built with core.geometry.turn.turn_pieces.

End poses are checked against an independent ODE integration (scipy DOP853) of
x' = cos(phi), y' = sin(phi), phi' = k(s), with k(s) evaluated here from the
paper's closed form k = a tanh(c tan(d s + f)) + b and the segment data, never
from Path itself.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from smoothpath.core.geometry.path import DEFAULT_SAMPLE_COUNT, Path, reintegrate, sample_positions, true_maxima
from smoothpath.core.geometry.pose_table import PoseTable
from smoothpath.core.geometry.turn import turn_pieces
from smoothpath.core.planners.two_pose import plan_two_pose
from smoothpath.core.profiles import make_profile, paper_profile
from smoothpath.core.shapes.tuning import Limits, tune

SEED = 11
#: ODE integration settings (DOP853; rtol dimensionless, atol in m / rad).
ODE_RTOL = 1e-13
ODE_ATOL = 1e-14
#: max_step of the ODE solver as a fraction of the segment length.
ODE_MAX_STEP_FRACTION = 1.0 / 200.0
#: Path.end vs ODE (m, rad), for k_max = 1 paths of length O(10 m).
ODE_TOL = 1e-10
#: The unit rise end pose (NOTES.md point 7, to 8 decimals): x, y (m), heading (rad).
UNIT_RISE_END = (0.97812364, 0.14138958, 0.5)
UNIT_RISE_LITERAL_TOL = 5e-9
#: Heading change of a turn vs requested angle (rad), relative to max(1, |angle|).
HEADING_TOL = 1e-12
#: reintegrate vs Path.end (m, rad), relative to max(1 m, path length).
REINTEGRATE_TOL = 1e-12
#: Mirror symmetry of left/right turns (m, rad).
MIRROR_TOL = 1e-13
#: Start / end poses from sample() (m, rad), relative to max(1 m, path length).
SAMPLE_END_TOL = 1e-12
#: Curvature (1/m, 1/m^2, 1/m^3) on both sides of a join, relative to the path's maxima.
JOIN_TOL = 1e-12
#: true_maxima vs dense sampled maxima (relative).
MAXIMA_REL_TOL = 1e-6
SAMPLES_PER_SEGMENT = 4000
REFINE_POINTS = 2001
#: Round-off allowance (relative) of sampled values against exact maxima: a few ulps.
ROUNDOFF_REL = 8 * np.finfo(float).eps

#: Shapes used for the turn tests: (limits, c).
SHAPES = [
    (Limits(1.0), 1.0),
    (Limits(1.0, 1.0), "auto"),
    (Limits(1.0, None, 1.0), "auto"),
    (Limits(1.0, 0.6, 0.3), 3.0),
    (Limits(1.0, 2.0, 0.8), 0.5),
]
SHAPE_IDS = ["plain-c1", "sigma-auto", "rho-auto", "both-c3", "both-c0.5"]


def _table(limits, c):
    return PoseTable(tune(limits, c))


def _turn_path(table, angle, k_max=1.0, start=(0.0, 0.0, 0.0)):
    pieces, info = turn_pieces(table, angle, k_max)
    return Path(pieces, start=start, heading_table=table.heading), info


# -- independent reference ---------------------------------------------------------------


def _paper_k(a, b, c, d, f):
    """k(s) = a tanh(c tan(d s + f)) + b (paper Eq. 7), vectorised."""
    return lambda s: a * np.tanh(c * np.tan(d * np.asarray(s) + f)) + b


def _ode_pieces(curvatures, start):
    """Integrate the pose through [(k(s), s_begin, s_end)] pieces, starting at ``start``."""
    y = np.array(start, dtype=float)
    for k, s_a, s_b in curvatures:

        def rhs(s, z, k=k):
            return [math.cos(z[2]), math.sin(z[2]), float(k(s))]

        sol = solve_ivp(
            rhs,
            (s_a, s_b),
            y,
            method="DOP853",
            rtol=ODE_RTOL,
            atol=ODE_ATOL,
            max_step=(s_b - s_a) * ODE_MAX_STEP_FRACTION,
        )
        assert sol.success
        y = sol.y[:, -1]
    return tuple(float(v) for v in y)


def _ode_end(path):
    """ODE end pose from the path's segment data (kind, length, k0, k1, c) only."""
    curv = []
    for g in path.segments:
        if g.kind == "transition":
            # the segment over local s in [0, L]: d = pi/L, f = -pi/2
            a, b = 0.5 * (g.curvature_end - g.curvature_start), 0.5 * (g.curvature_end + g.curvature_start)
            curv.append((_paper_k(a, b, g.c, math.pi / g.length, -0.5 * math.pi), 0.0, g.length))
        else:
            curv.append((lambda s, k0=g.curvature_start: k0, 0.0, g.length))
    return _ode_pieces(curv, path.start)


def _assert_pose_close(got, want, tol):
    for gv, wv in zip(got, want):
        assert abs(gv - wv) <= tol, (got, want)


# -- 5. end poses against the ODE -----------------------------------------------------------


def test_unit_rise_end_pose_matches_ode_and_notes():
    # paper Figure 4: c = 1, d = pi, f = pi/2, from 0 to 1 over s in [-1, 0]
    ode = _ode_pieces([(_paper_k(0.5, 0.5, 1.0, math.pi, 0.5 * math.pi), -1.0, 0.0)], (0, 0, 0))
    prof = paper_profile(0.5, 0.5, 1.0, math.pi, 0.5 * math.pi)
    end = prof.path.end
    _assert_pose_close(end, ode, ODE_TOL)
    _assert_pose_close(end, UNIT_RISE_END, UNIT_RISE_LITERAL_TOL)
    assert end[2] == 0.5
    # the design doc's x = 0.97807 is off by ~5e-5
    assert abs(end[0] - 0.97807) > 1e-5


def test_unit_rise_from_make_profile_matches_ode():
    tuning = tune(Limits(1.0), 1.0)
    prof = make_profile(tuning, PoseTable(tuning), "rise")
    _assert_pose_close(prof.end_pose, _ode_end(prof.path), ODE_TOL)
    _assert_pose_close(prof.end_pose, UNIT_RISE_END, UNIT_RISE_LITERAL_TOL)


@pytest.mark.parametrize("limits, c", [(Limits(1.0), 1.0), (Limits(1.0, 1.0), "auto"), (Limits(1.0, 0.6, 0.3), 3.0)])
def test_reversal_end_pose_matches_ode(limits, c):
    tuning = tune(limits, c)
    prof = make_profile(tuning, PoseTable(tuning), "reversal")
    assert prof.path.segments[0].curvature_start == -1.0
    _assert_pose_close(prof.end_pose, _ode_end(prof.path), ODE_TOL)
    assert abs(prof.end_pose[2]) <= 1e-15  # -1 -> 1 is odd: no net heading change


@pytest.mark.parametrize("limits, c", SHAPES[1:4], ids=SHAPE_IDS[1:4])
def test_small_and_large_turn_end_poses_match_ode(limits, c):
    table = _table(limits, c)
    start = (0.3, -1.2, 0.7)
    for angle in (0.01 * table.L1, -0.6 * table.L1, table.L1 * 1.3, -(table.L1 + 2.5)):
        path, info = _turn_path(table, angle, start=start)
        assert info.kind == ("small" if abs(angle) < table.L1 else "large")
        _assert_pose_close(path.end, _ode_end(path), ODE_TOL)


@pytest.mark.parametrize("limits, c", SHAPES, ids=SHAPE_IDS)
def test_reintegrate_agrees_with_path_end(limits, c):
    table = _table(limits, c)
    rng = np.random.default_rng(SEED)
    for k_max in (1.0, 0.2, 5.0):
        for angle in rng.uniform(-3 * table.L1, 3 * table.L1, 8):
            start = tuple(rng.uniform(-5, 5, 3))
            path, _ = _turn_path(table, float(angle), k_max, start)
            tol = REINTEGRATE_TOL * max(1.0, path.length)
            _assert_pose_close(reintegrate(path), path.end, tol)


# -- 4. turns ---------------------------------------------------------------------------


@pytest.mark.parametrize("limits, c", SHAPES, ids=SHAPE_IDS)
def test_turn_heading_change_equals_requested_angle(limits, c):
    table = _table(limits, c)
    rng = np.random.default_rng(SEED + 1)
    angles = np.concatenate(
        [
            [0.0, 1e-10, -1e-10, table.L1, -table.L1],
            rng.uniform(-4 * math.pi, 4 * math.pi, 20),
            np.sign(rng.uniform(-1, 1, 6)) * 10 ** rng.uniform(-9, -1, 6),
        ]
    )
    for k_max in (1.0, 3.0):
        for angle in angles:
            path, info = _turn_path(table, float(angle), k_max, start=(1.0, 2.0, -0.4))
            dh = path.end[2] - path.start[2]
            assert abs(dh - angle) <= HEADING_TOL * max(1.0, abs(angle)), angle
            assert info.angle == angle


def test_zero_turn_is_an_empty_path():
    table = _table(Limits(1.0), 1.0)
    path, info = _turn_path(table, 0.0, start=(1.0, 2.0, 3.0))
    assert path.segments == [] and path.length == 0.0
    assert path.end == (1.0, 2.0, 3.0)


@pytest.mark.parametrize("limits, c", SHAPES, ids=SHAPE_IDS)
def test_small_and_large_classification_and_peak(limits, c):
    k_max = 2.0
    sigma, rho = limits.max_curvature_rate, limits.max_curvature_accel
    tuning = tune(
        Limits(k_max, None if sigma is None else sigma * k_max**2, None if rho is None else rho * k_max**3), c
    )
    table = PoseTable(tuning)
    L1 = table.L1
    assert L1 == pytest.approx(tuning.transition_length * k_max, rel=1e-15)
    for frac in (1e-6, 0.1, 0.5, 0.9, 1.0 - 1e-6):
        path, info = _turn_path(table, frac * L1, k_max)
        assert info.kind == "small"
        assert info.peak_curvature < k_max
        assert true_maxima(path)["curvature"] < k_max
        assert len(path.segments) == 2 and all(g.kind == "transition" for g in path.segments)
    for extra in (0.0, 1e-9, 0.5, 4.0):
        path, info = _turn_path(table, -(L1 + extra), k_max)
        assert info.kind == "large" and info.direction == "R"
        assert info.peak_curvature == k_max
        assert true_maxima(path)["curvature"] == k_max


@pytest.mark.parametrize("limits, c", SHAPES, ids=SHAPE_IDS)
def test_end_pose_is_continuous_in_angle_across_the_boundary(limits, c):
    """|dE/ddelta| <= 1 + 2 L1 (|dchord| <= 1 + L1, |chord| <= 2 L1 near the boundary)."""
    table = _table(limits, c)
    L1 = table.L1
    lip = 1.0 + 2.0 * L1
    for eps in (1e-2, 1e-4, 1e-6, 1e-8, 1e-10):
        lo, _ = _turn_path(table, L1 * (1 - eps))
        hi, _ = _turn_path(table, L1 * (1 + eps))
        dist = math.hypot(hi.end[0] - lo.end[0], hi.end[1] - lo.end[1])
        assert dist <= lip * 2 * eps * L1 * (1 + 1e-6) + 1e-13, eps
    # and on a dense scan through the boundary
    deltas = np.linspace(0.5 * L1, 1.5 * L1, 401)
    ends = np.array([_turn_path(table, float(d))[0].end[:2] for d in deltas])
    steps = np.hypot(*np.diff(ends, axis=0).T)
    assert np.all(steps <= lip * np.diff(deltas) * (1 + 1e-6) + 1e-13)


@pytest.mark.parametrize("limits, c", SHAPES, ids=SHAPE_IDS)
def test_peak_curvature_is_monotone_in_angle(limits, c):
    table = _table(limits, c)
    deltas = np.concatenate([[0.0], np.geomspace(1e-9, 3 * table.L1, 600)])
    peaks = np.array([turn_pieces(table, float(d), 1.0)[1].peak_curvature for d in deltas])
    assert np.all(np.diff(peaks) >= 0.0)
    assert peaks[-1] == 1.0


@pytest.mark.parametrize("limits, c", SHAPES, ids=SHAPE_IDS)
def test_left_and_right_turns_are_mirror_images(limits, c):
    table = _table(limits, c)
    rng = np.random.default_rng(SEED + 2)
    for angle in np.concatenate([rng.uniform(0, 3 * table.L1, 10), [1e-8]]):
        left, li = _turn_path(table, float(angle))
        right, ri = _turn_path(table, -float(angle))
        assert (li.direction, ri.direction) == ("L", "R")
        _assert_pose_close(right.end, (left.end[0], -left.end[1], -left.end[2]), MIRROR_TOL)
        s = np.linspace(0, left.length, 50)
        a, b = left.sample(s), right.sample(s)
        assert np.allclose(b["y"], -a["y"], rtol=0, atol=MIRROR_TOL)
        assert np.allclose(b["curvature"], -a["curvature"], rtol=0, atol=1e-15)


# -- 7. Path ----------------------------------------------------------------------------


def _mixed_path():
    """line, small turn, 0 -> -0.3 -> arc -> 0, large turn, line: every kind of join."""
    tuning = tune(Limits(1.0, 0.8, 0.5), "auto")
    table = PoseTable(tuning)
    p1, _ = turn_pieces(table, 0.4 * table.L1, 1.0)
    p2, _ = turn_pieces(table, -(table.L1 + 1.3), 1.0)
    L3 = tuning.length_hat(0.3)
    p3 = [("transition", L3, 0.0, -0.3), ("arc", 0.7, -0.3, -0.3), ("transition", L3, -0.3, 0.0)]
    pieces = [("line", 1.5, 0.0, 0.0)] + p1 + p3 + p2 + [("line", 0.2, 0.0, 0.0)]
    return Path(pieces, start=(2.0, -1.0, 0.3), heading_table=table.heading)


def test_sample_at_ends_gives_start_and_end_pose():
    path = _mixed_path()
    out = path.sample(np.array([0.0, path.length]))
    tol = SAMPLE_END_TOL * max(1.0, path.length)
    _assert_pose_close((out["x"][0], out["y"][0], out["heading"][0]), path.start, tol)
    _assert_pose_close((out["x"][1], out["y"][1], out["heading"][1]), path.end, tol)


def test_sample_returns_the_shape_of_its_input():
    path = _mixed_path()
    assert path.sample(1.0)["x"].shape == ()
    assert path.sample(np.zeros((3, 4)))["curvature"].shape == (3, 4)


def test_sample_positions_with_count():
    s = sample_positions(7.5, count=31)
    assert s.size == 31 and s[0] == 0.0 and s[-1] == 7.5
    assert np.allclose(np.diff(s), 0.25, rtol=1e-13, atol=0)
    d = sample_positions(3.0)
    assert d.size == DEFAULT_SAMPLE_COUNT and d[0] == 0.0 and d[-1] == 3.0


@pytest.mark.parametrize(
    "length, step", [(3.0, 0.7), (1.0, 0.1), (0.3, 0.1), (10.0, 2.5), (1.0 + 1e-13, 0.1), (5.0, 7.0)]
)
def test_sample_positions_with_step(length, step):
    s = sample_positions(length, step=step)
    assert s[0] == 0.0 and s[-1] == length
    gaps = np.diff(s)
    assert np.all(gaps > 0)
    assert np.allclose(gaps[:-1], step, rtol=1e-12, atol=0)
    assert gaps[-1] <= step * (1 + 1e-12)
    assert s.size == math.ceil(length / step - 1e-9) + 1


def test_sample_positions_of_zero_length_path_is_one_sample():
    for kw in ({}, {"count": 10}, {"step": 0.5}):
        s = sample_positions(0.0, **kw)
        assert s.shape == (1,) and s[0] == 0.0


def test_empty_path_samples_its_start_pose():
    path = Path([], start=(1.0, 2.0, 0.5))
    out = path.sample(np.array([0.0, 3.0]))
    assert np.all(out["x"] == 1.0) and np.all(out["y"] == 2.0) and np.all(out["heading"] == 0.5)
    assert np.all(out["curvature"] == 0.0)


def test_curvature_is_continuous_across_segment_joins():
    path = _mixed_path()
    tm = true_maxima(path)
    joins = path.s0[1:-1]
    assert joins.size == len(path.segments) - 1 >= 6
    for key, scale in (
        ("curvature", tm["curvature"]),
        ("curvature_rate", tm["curvature_rate"]),
        ("curvature_accel", tm["curvature_accel"]),
    ):
        for left in (np.nextafter(joins, -np.inf), joins - 1e-9):
            a, b = path.sample(left)[key], path.sample(joins)[key]
            assert np.all(np.abs(a - b) <= JOIN_TOL * scale), key
    # the pose is continuous too
    a, b = path.sample(np.nextafter(joins, -np.inf)), path.sample(joins)
    for key in ("x", "y", "heading"):
        assert np.all(np.abs(a[key] - b[key]) <= 1e-12 * max(1.0, path.length))


def _dense_max(path, key):
    """Max of |key| over dense samples, refined around the best sample."""
    best = 0.0
    for g in path.segments:
        s = np.linspace(g.s0, g.s0 + g.length, SAMPLES_PER_SEGMENT)
        vals = np.abs(path.sample(s)[key])
        i = int(np.argmax(vals))
        h = g.length / (SAMPLES_PER_SEGMENT - 1)
        fine = np.linspace(max(g.s0, s[i] - 2 * h), min(g.s0 + g.length, s[i] + 2 * h), REFINE_POINTS)
        best = max(best, vals[i], np.abs(path.sample(fine)[key]).max())
    return best


@pytest.mark.parametrize("c", [0.2, 0.77, 1.0, 3.0, 10.0])
def test_true_maxima_match_dense_sampling(c):
    table = _table(Limits(1.0, 0.7, 0.4), c)
    for angle in (0.3 * table.L1, table.L1 + 1.0):
        path, _ = _turn_path(table, angle, 2.0)
        tm = true_maxima(path)
        for key in ("curvature", "curvature_rate", "curvature_accel"):
            dense = _dense_max(path, key)
            assert tm[key] >= dense * (1 - ROUNDOFF_REL), key
            assert tm[key] - dense <= MAXIMA_REL_TOL * tm[key], key


def test_segment_start_is_the_pose_where_each_segment_begins():
    table = PoseTable(tune(Limits(1.0, 1.0)))
    path = plan_two_pose(table, (1.0, -2.0, 0.4), (9.0, 5.0, -2.0)).path
    assert path.segment_start(0) == path.start
    assert path.segment_start(len(path.segments)) == path.end
    for i, g in enumerate(path.segments):
        x, y, th = path.segment_start(i)
        s = path.sample(np.array([g.s0]))
        assert abs(x - s["x"][0]) <= 1e-12 and abs(y - s["y"][0]) <= 1e-12 and abs(th - s["heading"][0]) <= 1e-12


def test_reintegrate_survives_another_thread_clearing_the_shared_memo(monkeypatch):
    """The end-pose memo is shared by the service's threads, and a full one is cleared: if that
    happens between reintegrate's quadrature and its reading of the poses, the answer is the
    same (POST /plan/batch under load once raised KeyError there)."""
    import smoothpath.core.geometry.path as cp

    table = PoseTable(tune(Limits(1.0, 1.0)))
    plan = plan_two_pose(table, (0.0, 0.0, 0.0), (7.3, 4.1, 2.0))
    cp._ENDPOSES.clear()
    expected = reintegrate(plan.path)
    cp._ENDPOSES.clear()
    real = cp._integrate_into

    def integrate_then_clear(memo, shape, todo):
        real(memo, shape, todo)
        for other in list(cp._ENDPOSES.values()):  # what a concurrent clear does
            other.clear()

    monkeypatch.setattr(cp, "_integrate_into", integrate_then_clear)
    assert reintegrate(plan.path) == expected
