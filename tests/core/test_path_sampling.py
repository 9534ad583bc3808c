"""Tests of the vectorised evaluation of core.geometry.path: Path.sample against an independent
reference, continuity, ends, shapes of the output, and the batched end-pose checks.

The reference for transition samples never touches core.geometry.path, core.geometry.pose_table or
core.shapes.quadrature: the curvature is the paper's closed form k(s) = a tanh(c tan(d s + f)) + b
from the segment data, the heading is scipy.integrate.quad of k and the position is quad
of (cos, sin) of that heading.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad

import smoothpath.core.geometry.path as path_mod
from smoothpath.core.geometry.path import Path, reintegrate, sample_positions, true_maxima
from smoothpath.core.geometry.pose_table import PoseTable
from smoothpath.core.geometry.turn import turn_pieces
from smoothpath.core.planners.route import plan_route
from smoothpath.core.planners.two_pose import plan_two_pose
from smoothpath.core.profiles import make_profile
from smoothpath.core.shapes.quadrature import transition_endpose, transition_endposes
from smoothpath.core.shapes.shape import C_MAX, C_MIN, TanhTanShape
from smoothpath.core.shapes.tuning import Limits, tune

SEED = 23
#: quad settings of the reference (absolute / relative, and subintervals).
QUAD_EPS = 1e-13
QUAD_LIMIT = 200
#: Longest piece (m) of one quad call of the reference.
REF_PIECE = 0.25
#: Transition samples vs the quad reference (m, rad), relative to max(1 m, L).
REF_TOL = 1e-11
#: Pose on both sides of a join, and at the ends (m, rad), relative to max(1 m, length).
POSE_TOL = 1e-12
#: Curvature and its derivatives on both sides of a join, relative to the path's maxima.
JOIN_TOL = 1e-12
#: Lines and arcs against their closed form about the centre (m), relative to max(1 m, length).
ARC_TOL = 1e-12

LIMITS = [
    (Limits(1.0, 1.0), "auto"),
    (Limits(1.0), "auto"),
    (Limits(2.0, 0.5, 0.3), "auto"),
    (Limits(1.0, 0.6, 0.3), 3.0),
    (Limits(1.0), 0.2),
    (Limits(1.0), 10.0),
]
LIMIT_IDS = ["sigma", "plain", "both", "both-c3", "c0.2", "c10"]
_TABLES: dict = {}


def _table(limits, c) -> PoseTable:
    key = (limits, c)
    if key not in _TABLES:
        _TABLES[key] = PoseTable(tune(limits, c))
    return _TABLES[key]


# -- the independent reference ----------------------------------------------------------


def _reference_transition(k0, k1, L, c, start, u_values):
    """Poses at local arc lengths ``u_values`` of the transition k0 -> k1 over L from ``start``.

    quad on pieces of at most REF_PIECE (m): the heading at the piece edges is the sum of
    the integrals of k over the pieces before, inside a piece it is that plus the integral
    from the edge; the position is the sum of the integrals of (cos, sin) over the pieces.
    """
    a, b, d, f = 0.5 * (k1 - k0), 0.5 * (k1 + k0), math.pi / L, -0.5 * math.pi
    opts = {"epsabs": QUAD_EPS, "epsrel": QUAD_EPS, "limit": QUAD_LIMIT}

    def k(s):
        return a * math.tanh(c * math.tan(d * s + f)) + b if 0.0 < s < L else (k0 if s <= 0 else k1)

    out = []
    for u in u_values:
        edges = np.linspace(0.0, u, max(2, int(math.ceil(u / REF_PIECE)) + 1))
        x, y, th = start
        for e0, e1 in zip(edges[:-1], edges[1:]):

            def phi(s, e0=e0, th=th):
                return th + quad(k, e0, s, **opts)[0]

            x += quad(lambda s: math.cos(phi(s)), e0, e1, **opts)[0]
            y += quad(lambda s: math.sin(phi(s)), e0, e1, **opts)[0]
            th = phi(e1)
        out.append((x, y, th, k(u)))
    return np.array(out)


TRANSITIONS = [  # (k0, k1, L): rises, falls, reversals, long turning transitions
    (0.0, 1.0, 1.0),
    (1.0, 0.0, 1.0),
    (0.0, -0.7, 0.8),
    (-1.0, 1.0, 2.0),
    (0.5, 1.2, 3.0),
    (2.0, -3.0, 5.0),
    (0.0, 1e-3, 0.5),
]


@pytest.mark.parametrize("c", [C_MIN, 1.0, 3.0, C_MAX])
@pytest.mark.parametrize("k0, k1, L", TRANSITIONS)
def test_transition_samples_match_quad_reference(k0, k1, L, c):
    tuning = tune(Limits(1.0), c)
    table = _table(Limits(1.0), c)
    assert table.heading.shape == tuning.shape
    start = (0.7, -1.3, 0.4)
    path = Path([("transition", L, k0, k1)], start=start, heading_table=table.heading)
    rng = np.random.default_rng(SEED)
    u = np.concatenate([[0.0, 1e-9 * L, 0.01 * L, 0.5 * L, 0.999 * L, L], rng.uniform(0.0, L, 4)])
    ref = _reference_transition(k0, k1, L, c, start, u)
    got = path.sample(u)
    tol = REF_TOL * max(1.0, L)
    assert np.max(np.abs(got["x"] - ref[:, 0])) <= tol
    assert np.max(np.abs(got["y"] - ref[:, 1])) <= tol
    assert np.max(np.abs(got["heading"] - ref[:, 2])) <= tol
    assert np.max(np.abs(got["curvature"] - ref[:, 3])) <= 1e-12 * max(abs(k0), abs(k1))


def test_transition_samples_inside_a_turn_and_after_other_segments():
    """A transition that starts after lines, arcs and other transitions (its start pose and
    frame come from the path) against the reference from its own start pose."""
    table = _table(Limits(1.0, 0.6, 0.3), 3.0)
    pieces, _ = turn_pieces(table, -2.5, 1.0)
    pieces = (
        [("line", 2.0, 0.0, 0.0), ("arc", 1.5, 0.4, 0.4)]
        + [("transition", 1.7, 0.4, 0.0)]
        + pieces
        + [("line", 0.5, 0.0, 0.0)]
    )
    path = Path(pieces, start=(10.0, -4.0, 2.9), heading_table=table.heading)
    for i, g in enumerate(path.segments):
        if g.kind != "transition":
            continue
        start = path.sample(g.s0)
        u = np.array([0.1, 0.37, 0.8, 1.0]) * g.length
        ref = _reference_transition(
            g.curvature_start,
            g.curvature_end,
            g.length,
            g.c,
            (float(start["x"]), float(start["y"]), float(start["heading"])),
            u,
        )
        got = path.sample(g.s0 + u)
        # the last sample is the join with the next segment: sampled there, exactly s0 + L
        tol = REF_TOL * max(1.0, path.length)
        for key, col in (("x", 0), ("y", 1), ("heading", 2)):
            assert np.max(np.abs(got[key] - ref[:, col])) <= tol, (i, key)


def test_lines_and_arcs_match_their_closed_form_about_the_centre():
    pieces = [
        ("line", 1.3, 0.0, 0.0),
        ("arc", 25.0, 0.8, 0.8),
        ("arc", 2.0, -1e-7, -1e-7),
        ("arc", 3.0, -2.0, -2.0),
        ("line", 0.4, 0.0, 0.0),
    ]
    start = (3.0, 1.0, -0.6)
    path = Path(pieces, start=start)
    s = np.linspace(0.0, path.length, 501)
    got = path.sample(s)
    x, y, th = start
    want = {"x": [], "y": [], "heading": []}
    idx = np.clip(np.searchsorted(path.s0, s, side="right") - 1, 0, len(pieces) - 1)
    starts = []
    for g in path.segments:  # pose at every segment start, closed form
        starts.append((x, y, th))
        k, L = g.curvature_start, g.length
        if k == 0.0:
            x, y = x + L * math.cos(th), y + L * math.sin(th)
        else:
            x, y = x + (math.sin(th + k * L) - math.sin(th)) / k, y - (math.cos(th + k * L) - math.cos(th)) / k
        th += k * L
    for si, i in zip(s, idx):
        g = path.segments[i]
        x0, y0, t0 = starts[i]
        u, k = si - g.s0, g.curvature_start
        if k == 0.0:
            want["x"].append(x0 + u * math.cos(t0))
            want["y"].append(y0 + u * math.sin(t0))
        else:
            want["x"].append(x0 + (math.sin(t0 + k * u) - math.sin(t0)) / k)
            want["y"].append(y0 - (math.cos(t0 + k * u) - math.cos(t0)) / k)
        want["heading"].append(t0 + k * u)
    # the centre form loses ~|1/k| ulps for tiny k: scale the tolerance for that arc
    tol = ARC_TOL * max(1.0, path.length) * 1e3
    for key in want:
        assert np.max(np.abs(got[key] - np.array(want[key]))) <= tol, key
    assert np.array_equal(got["curvature"], np.array([path.segments[i].curvature_start for i in idx]))
    assert np.all(got["curvature_rate"] == 0.0) and np.all(got["curvature_accel"] == 0.0)
    assert abs(got["x"][-1] - path.end[0]) <= POSE_TOL * path.length
    assert abs(got["y"][-1] - path.end[1]) <= POSE_TOL * path.length


# -- planned paths: ends, continuity, consistency -------------------------------------------


def _plans():
    """Paths of two-pose plans at several limits, routes and profiles (built once)."""
    out = []
    rng = np.random.default_rng(SEED + 1)
    for limits, c in LIMITS[:4]:
        table = _table(limits, c)
        for _ in range(6):
            a = (*rng.uniform(-15, 15, 2), rng.uniform(-math.pi, math.pi))
            b = (*rng.uniform(-15, 15, 2), rng.uniform(-math.pi, math.pi))
            out.append(plan_two_pose(table, a, b).path)
        near = (1.0, 2.0, 0.3)
        out.append(plan_two_pose(table, near, (1.2, 2.1, 0.5)).path)
        for kind in ("rise", "reversal"):
            out.append(make_profile(table.tuning, table, kind).path)
    table = _table(Limits(1.0, 1.0), "auto")
    pts = rng.uniform(-20, 20, size=(8, 2))
    out.append(plan_route(table, (0.0, 0.0, 0.3), [tuple(p) for p in pts], (5.0, 5.0, 1.0), crossing="mid_turn").path)
    return out


_PLANS: list = []


def _plan_paths():
    if not _PLANS:
        _PLANS.extend(_plans())
    return _PLANS


def test_sample_at_zero_is_the_start_and_at_length_the_end():
    for path in _plan_paths():
        out = path.sample(np.array([0.0, path.length]))
        assert (out["x"][0], out["y"][0], out["heading"][0]) == path.start
        tol = POSE_TOL * max(1.0, path.length)
        assert abs(out["x"][1] - path.end[0]) <= tol
        assert abs(out["y"][1] - path.end[1]) <= tol
        assert abs(out["heading"][1] - path.end[2]) <= tol


def test_samples_are_continuous_across_every_join():
    for path in _plan_paths():
        joins = path.s0[1:-1]
        if joins.size == 0:
            continue
        tm = true_maxima(path)
        a, b = path.sample(np.nextafter(joins, -np.inf)), path.sample(joins)
        tol = POSE_TOL * max(1.0, path.length)
        for key in ("x", "y", "heading"):
            assert np.max(np.abs(a[key] - b[key])) <= tol, key
        for key, scale in (
            ("curvature", tm["curvature"]),
            ("curvature_rate", tm["curvature_rate"]),
            ("curvature_accel", tm["curvature_accel"]),
        ):
            assert np.max(np.abs(a[key] - b[key])) <= JOIN_TOL * max(scale, 1e-300), key


def test_segment_start_poses_are_the_samples_there():
    """``_z0`` (read by core.planners.route_midturn) and the samples at the segment starts agree."""
    for path in _plan_paths():
        if not path.segments:
            continue
        out = path.sample(path.s0[:-1])
        z0 = np.array([path._z0[i] for i in range(len(path._z0))])
        assert len(path._z0) == len(path.segments)
        tol = POSE_TOL * max(1.0, path.length)
        assert np.max(np.abs(out["x"] - z0.real)) <= tol
        assert np.max(np.abs(out["y"] - z0.imag)) <= tol


def test_samples_do_not_depend_on_order_batching_or_memo():
    rng = np.random.default_rng(SEED + 2)
    for path in _plan_paths():
        s = rng.uniform(0.0, path.length, 64)
        whole = path.sample(s)
        order = np.argsort(s)
        ordered = path.sample(s[order])
        one = [path.sample(float(v)) for v in s[:8]]
        path_mod._PANELS.clear()
        fresh = Path(
            [(g.kind, g.length, g.curvature_start, g.curvature_end) for g in path.segments],
            start=path.start,
            heading_table=path.heading_table,
        ).sample(s)
        tol = POSE_TOL * max(1.0, path.length)
        for key in whole:
            assert np.array_equal(whole[key][order], ordered[key]), key
            assert np.array_equal(whole[key][:8], np.array([o[key] for o in one])), key
            # a Path without the closed-form displacements integrates them itself
            assert np.max(np.abs(whole[key] - fresh[key])) <= tol * max(1.0, np.max(np.abs(whole[key]))), key


# -- shapes of the output ----------------------------------------------------------------


def test_output_shapes_follow_the_input():
    path = _plan_paths()[0]
    keys = {"x", "y", "heading", "curvature", "curvature_rate", "curvature_accel"}
    L = path.length
    for s, shape in (
        (0.3 * L, ()),
        (np.float64(L), ()),
        ([0.0, L], (2,)),
        (np.zeros((3, 4)), (3, 4)),
        (np.linspace(0.0, L, 24).reshape(2, 3, 4), (2, 3, 4)),
        (np.zeros(0), (0,)),
    ):
        out = path.sample(s)
        assert set(out) == keys
        for key, v in out.items():
            assert isinstance(v, np.ndarray) and v.shape == shape and v.dtype == np.float64, key
            assert v.flags.c_contiguous, key
    grid = np.linspace(0.0, L, 24)
    flat, cube = path.sample(grid), path.sample(grid.reshape(2, 3, 4))
    for key in keys:
        assert np.array_equal(flat[key], cube[key].ravel()), key
    # beyond the ends: clipped to [0, length]
    out, ref = path.sample([-5.0, L + 5.0]), path.sample([0.0, L])
    for key in keys:
        assert np.array_equal(out[key], ref[key]), key


@pytest.mark.parametrize("heading_table", [False, True])
def test_empty_path_samples_its_start_in_any_shape(heading_table):
    table = _table(Limits(1.0), "auto").heading if heading_table else None
    path = Path([("line", 0.0, 0.0, 0.0), ("transition", 0.0, 0.0, 1.0)], start=(1.0, -2.0, 0.5), heading_table=table)
    assert path.segments == [] and path.length == 0.0 and path.end == (1.0, -2.0, 0.5)
    assert reintegrate(path) == (1.0, -2.0, 0.5)
    for s, shape in ((0.0, ()), (np.zeros((2, 3)), (2, 3)), ([0.0, 4.0], (2,))):
        out = path.sample(s)
        assert out["x"].shape == shape
        assert np.all(out["x"] == 1.0) and np.all(out["y"] == -2.0) and np.all(out["heading"] == 0.5)
        for key in ("curvature", "curvature_rate", "curvature_accel"):
            assert out[key].shape == shape and np.all(out[key] == 0.0)
    assert sample_positions(path.length).shape == (1,)


# -- the fused shape derivatives ------------------------------------------------------------


@pytest.mark.parametrize("c", [C_MIN, 0.5, 1.0, 2.7, C_MAX])
def test_fused_shape_derivatives_equal_the_shape_methods(c):
    shape = TanhTanShape(c)
    rng = np.random.default_rng(SEED + 3)
    v = np.concatenate(
        [
            [0.0, 1e-300, 1e-12, 1e-3, 0.5, 1.0 - 1e-12, np.nextafter(1.0, 0.0), 1.0],
            rng.uniform(0.0, 1.0, 200),
            rng.uniform(0.0, 1e-2, 50),
            1.0 - rng.uniform(0.0, 1e-2, 50),
        ]
    )
    h, dh, d2h = path_mod._shape_derivs(shape, v)
    assert np.array_equal(h, shape.h(v))
    assert np.array_equal(dh, shape.dh(v))
    assert np.array_equal(d2h, shape.d2h(v))
    # just past the end (a rounded u / L) is the end
    over = np.array([np.nextafter(1.0, 2.0), 1.0 + 1e-12])
    h, dh, d2h = path_mod._shape_derivs(shape, over)
    assert np.all(h == 1.0) and np.all(dh == 0.0) and np.all(d2h == 0.0)


def test_other_shapes_use_their_own_methods():
    class Shifted(TanhTanShape):
        family = "shifted"

        def h(self, v):
            return super().h(v) + 0.25

    shape = Shifted(1.0)
    v = np.linspace(0.0, 1.0, 11)
    h, dh, _ = path_mod._shape_derivs(shape, v)
    assert np.array_equal(h, shape.h(v)) and np.array_equal(dh, shape.dh(v))


# -- batched end poses ------------------------------------------------------------------------


def test_batched_transition_endposes_equal_one_at_a_time():
    shape = TanhTanShape(1.7)
    rng = np.random.default_rng(SEED + 4)
    k0 = np.concatenate([rng.uniform(-2, 2, 20), [0.0, 1.0, 5.0]])
    k1 = np.concatenate([rng.uniform(-2, 2, 20), [1.0, 0.0, -40.0]])
    L = np.concatenate([rng.uniform(0.01, 8.0, 20), [1.0, 0.0, 30.0]])
    x, y, th = transition_endposes(shape, k0, k1, L)
    for i in range(k0.size):
        assert (x[i], y[i], th[i]) == transition_endpose(shape, float(k0[i]), float(k1[i]), float(L[i])), i
    ex, ey, eh = transition_endposes(shape, [], [], [])
    assert ex.shape == ey.shape == eh.shape == (0,)


def _reintegrate_one_at_a_time(path):
    """The sequential re-integration with one transition_endpose call per transition."""
    z = complex(path.start[0], path.start[1])
    th = path.start[2]
    for g in path.segments:
        if g.kind == "transition":
            x, y, dth = transition_endpose(
                path.shape,
                g.curvature_start,
                g.curvature_end,
                g.length,
                path_mod.CHECK_GRADED_LEVELS,
                path_mod.CHECK_NODES,
                path_mod.CHECK_UNIFORM_PANELS,
            )
            z += complex(x, y) * complex(math.cos(th), math.sin(th))
        else:
            k, L = g.curvature_start, g.length
            x = k * L
            rel = (
                complex(L, 0.0)
                if k == 0.0
                else complex(math.sin(x) * (1.0 / k), 2.0 * math.sin(0.5 * x) ** 2 * (1.0 / k))
            )
            z += rel * complex(math.cos(th), math.sin(th))
            dth = k * L
        th += dth
    return z.real, z.imag, th


def test_reintegrate_equals_the_sequential_one_transition_at_a_time_pass():
    for path in _plan_paths():
        want = _reintegrate_one_at_a_time(path)
        path_mod._ENDPOSES.clear()
        assert reintegrate(path) == want
        assert reintegrate(path) == want  # from the memo: the same bits


def test_true_maxima_are_the_maxima_over_the_segments():
    for path in _plan_paths():
        tm = true_maxima(path)
        want = {"curvature": 0.0, "curvature_rate": 0.0, "curvature_accel": 0.0}
        for g in path.segments:
            want["curvature"] = max(want["curvature"], abs(g.curvature_start), abs(g.curvature_end))
            if g.kind == "transition":
                d = abs(g.curvature_end - g.curvature_start)
                want["curvature_rate"] = max(want["curvature_rate"], d * path.shape.max_dh / g.length)
                want["curvature_accel"] = max(want["curvature_accel"], d * path.shape.max_d2h / g.length**2)
        assert tm == want


def test_segments_are_ordinary_frozen_segments():
    import dataclasses

    from smoothpath.core.geometry.path import Segment

    path = _plan_paths()[0]
    assert path.segments
    for g in path.segments:
        twin = Segment(g.kind, g.s0, g.length, g.curvature_start, g.curvature_end, g.c)
        assert type(g) is Segment and g == twin and hash(g) == hash(twin) and repr(g) == repr(twin)
        assert dataclasses.astuple(g) == dataclasses.astuple(twin)
        with pytest.raises(dataclasses.FrozenInstanceError):
            g.length = 1.0


def test_samples_in_blocks_equal_samples_at_once(monkeypatch):
    rng = np.random.default_rng(SEED + 5)
    for path in _plan_paths()[:6] + _plan_paths()[-3:]:
        s = rng.uniform(-1.0, path.length + 1.0, 1000).reshape(10, 100)
        whole = path.sample(s)
        monkeypatch.setattr(path_mod, "SAMPLE_BLOCK", 7)
        blocks = path.sample(s)
        monkeypatch.setattr(path_mod, "SAMPLE_BLOCK", 2048)
        for key in whole:
            assert blocks[key].shape == (10, 100)
            assert np.array_equal(whole[key], blocks[key]), key


# -- the position rules against a much finer one ---------------------------------------------
#: The sampler's and reintegrate's position rules (core.geometry.path PANEL_* and CHECK_*) against a
#: much finer composite rule (64 uniform panels, 20 graded levels, 16 nodes), relative to
#: max(1 m, length): agreement to rounding.
RULE_TOL = 4e-15
FINE_UNIFORM, FINE_GRADED = 64, 20


def _fine_endpose(shape, k0, k1, L):
    from smoothpath.core.shapes.quadrature import heading_nodes, panel_edges

    v, w, H = heading_nodes(
        shape, panel_edges(max(FINE_UNIFORM, int(math.ceil((abs(k0) + abs(k1)) * L / 0.1))), FINE_GRADED)
    )
    return L * np.sum(w * np.exp(1j * (k0 * L * v + (k1 - k0) * L * H)))


@pytest.mark.parametrize("c", [C_MIN, 0.5, 1.0, 3.0, C_MAX])
def test_reintegrate_rule_agrees_with_a_much_finer_rule(c):
    shape = TanhTanShape(c)
    rng = np.random.default_rng(SEED + 7)
    # rises, falls, partial transitions of small turns, a reversal and a long fast one
    k0 = np.concatenate([np.zeros(12), rng.uniform(0.05, 1.0, 12), [1.0, 3.0]])
    k1 = np.concatenate([rng.uniform(0.05, 1.0, 12), np.zeros(12), [-1.0, 0.0]])
    L = np.concatenate([rng.uniform(0.02, 5.0, 24), [2.0, 12.0]])
    x, y, _ = transition_endposes(
        shape, k0, k1, L, path_mod.CHECK_GRADED_LEVELS, path_mod.CHECK_NODES, path_mod.CHECK_UNIFORM_PANELS
    )
    for i in range(L.size):
        ref = _fine_endpose(shape, float(k0[i]), float(k1[i]), float(L[i]))
        assert abs(complex(x[i], y[i]) - ref) <= RULE_TOL * max(1.0, L[i]), (c, i)


@pytest.mark.parametrize("limits, c", LIMITS, ids=LIMIT_IDS)
def test_sampler_rule_agrees_with_a_much_finer_rule(limits, c, monkeypatch):
    table = _table(limits, c)
    rng = np.random.default_rng(SEED + 8)
    pairs = [
        (
            (*rng.uniform(-15, 15, 2), rng.uniform(-math.pi, math.pi)),
            (*rng.uniform(-15, 15, 2), rng.uniform(-math.pi, math.pi)),
        )
        for _ in range(8)
    ]
    pairs.append(((1.0, 2.0, 0.3), (1.2, 2.1, 0.5)))  # small turns only
    got = []
    for a, b in pairs:
        path = plan_two_pose(table, a, b).path
        got.append((path.length, path.sample(np.linspace(0.0, path.length, 501))))
    monkeypatch.setattr(path_mod, "PANEL_GRADED_LEVELS", FINE_GRADED)
    monkeypatch.setattr(path_mod, "MIN_UNIFORM_PANELS", FINE_UNIFORM)
    monkeypatch.setattr(path_mod, "_PANELS", {})  # no panel table from the memo
    for (a, b), (length, out) in zip(pairs, got):
        path = plan_two_pose(table, a, b).path
        fine = path.sample(np.linspace(0.0, length, 501))
        for key in ("x", "y", "heading"):
            assert np.max(np.abs(out[key] - fine[key])) <= RULE_TOL * max(1.0, length), (key, a, b)


def test_prefetched_end_poses_are_the_bits_reintegrate_computes_path_by_path():
    paths = _plan_paths()
    path_mod._ENDPOSES.clear()
    one_by_one = [reintegrate(path) for path in paths]
    path_mod._ENDPOSES.clear()
    path_mod.prefetch_endposes(paths)
    memo = {key: pose for shape_memo in path_mod._ENDPOSES.values() for key, pose in shape_memo.items()}
    wanted = {
        (g.curvature_start, g.curvature_end, g.length)
        for path in paths
        for g in path.segments
        if g.kind == "transition"
    }
    assert wanted <= set(memo)  # every transition is in the memo ...
    for path in paths:  # ... with the pose reintegrate integrates alone
        for g in path.segments:
            if g.kind == "transition":
                key = (g.curvature_start, g.curvature_end, g.length)
                assert memo[key] == transition_endpose(
                    path.shape, *key, path_mod.CHECK_GRADED_LEVELS, path_mod.CHECK_NODES, path_mod.CHECK_UNIFORM_PANELS
                )
    assert [reintegrate(path) for path in paths] == one_by_one
    path_mod.prefetch_endposes([])  # nothing to do
