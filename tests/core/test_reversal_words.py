"""CCC words joined by the direct reversal (Eq. 10): closed-form geometry and solve."""

import math

import numpy as np
import pytest

from smoothpath.core.checks import path_checks
from smoothpath.core.geometry.path import Path, reintegrate
from smoothpath.core.geometry.pose_table import PoseTable
from smoothpath.core.planners.two_pose import _assemble
from smoothpath.core.shapes.tuning import Limits, tune
from smoothpath.core.words.reversal_words import reversal_ccc, reversal_pieces

POS_TOL = 1e-9  # normalised (k_max = 1) metres
ARC_TOL = 1e-8  # rad


@pytest.fixture(params=[Limits(1.0, 1.0), Limits(1.0, 1.0, 1.0), Limits(1.0, None, 0.5)], ids=["rate", "both", "accel"])
def table(request):
    return PoseTable(tune(request.param))


def test_reversal_has_zero_heading_change_and_bounded_rates(table):
    pieces, _, _ = reversal_pieces(table, 1.0, (0.3, 0.4, 0.5), 1.0)
    path = Path(pieces, heading_table=table.heading)
    chk = path_checks(path, path.end, table.tuning)
    assert chk["within_limits"]
    rev = Path([pieces[2]], heading_table=table.heading)
    assert abs(rev.end[2]) < 1e-15
    np.testing.assert_allclose(rev.end[:2], (table.z_rev.real, table.z_rev.imag), atol=1e-13)


@pytest.mark.parametrize("word", ["LRL", "RLR"])
def test_solver_recovers_the_arcs_of_a_built_path(table, word):
    rng = np.random.default_rng(5)
    s1 = 1.0 if word[0] == "L" else -1.0
    for _ in range(5):
        arcs = tuple(rng.uniform(0.1, 2.5, 3))
        pieces, angles, lengths = reversal_pieces(table, s1, arcs, 1.0)
        path = Path(pieces, heading_table=table.heading)
        x, y, th = reintegrate(path)
        cands = reversal_ccc(table, complex(x, y), th % (2 * math.pi), word)
        found = [c for c in cands if np.allclose(c[2][0][2:], arcs, atol=ARC_TOL)]
        assert found, (arcs, cands)
        assert math.isclose(found[0][0], path.length, rel_tol=1e-12)
        assert math.isclose(sum(lengths), path.length, rel_tol=1e-12)
        assert math.isclose(sum(angles), path.end[2], rel_tol=1e-12, abs_tol=1e-12)


@pytest.mark.parametrize("word", ["LRL", "RLR"])
def test_closed_form_finds_the_built_arcs_over_the_whole_range(table, word):
    """Arcs anywhere in [0, 2pi), tiny and near a full turn too: the built path is always a root,
    there are at most two (the intersections of two circles), and every root ends at the goal."""
    rng = np.random.default_rng(17)
    s1 = 1.0 if word[0] == "L" else -1.0
    arcs_all = np.concatenate(
        [
            rng.uniform(0.0, 2 * math.pi - 1e-3, (40, 3)),
            [[1e-6, 3.0, 2.0], [6.2, 0.05, 6.2], [0.0, 0.0, 0.0], [3.0, 6.28, 1e-4]],
        ]
    )
    for arcs in arcs_all:
        pieces, _, _ = reversal_pieces(table, s1, tuple(arcs), 1.0)
        path = Path(pieces, heading_table=table.heading)
        x, y, th = reintegrate(path)
        cands = reversal_ccc(table, complex(x, y), th % (2 * math.pi), word)
        assert 1 <= len(cands) <= 2, (arcs, cands)
        found = [c for c in cands if np.allclose(c[2][0][2:], arcs, atol=ARC_TOL)]
        assert found, (arcs, cands)
        for length, _w, elems in cands:
            got = Path(reversal_pieces(table, s1, elems[0][2:], 1.0)[0], heading_table=table.heading)
            end = reintegrate(got)
            assert math.hypot(end[0] - x, end[1] - y) <= POS_TOL
            assert abs(math.remainder(end[2] - th, 2 * math.pi)) <= 1e-9
            assert math.isclose(length, got.length, rel_tol=1e-12)


def test_assembled_reversal_plan_hits_the_goal(table):
    pieces, _, _ = reversal_pieces(table, -1.0, (1.0, 2.0, 0.5), 1.0)
    built = Path(pieces, start=(1.0, -2.0, 0.4), heading_table=table.heading)
    goal = reintegrate(built)
    p = complex(*(np.array(goal[:2]) - (1.0, -2.0))) * complex(math.cos(-0.4), math.sin(-0.4))
    cands = reversal_ccc(table, p, (goal[2] - 0.4) % (2 * math.pi), "RLR")
    length, word, elems = min(cands)
    plan = _assemble(table, (1.0, -2.0, 0.4), goal, word, elems, None)
    chk = path_checks(plan.path, goal, table.tuning)
    assert chk["end_position_error"] <= POS_TOL and chk["end_heading_error"] <= 1e-9
    assert chk["within_limits"]
    assert [t.direction for t in plan.turns] == ["R", "L", "R"]
    assert plan.length <= built.length * (1 + 1e-12)
