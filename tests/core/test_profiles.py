"""Tests of core.profiles: the paper's (a, b, c, d, f) form, single profiles, turn families.

The paper's closed forms of k' and k'' (NOTES.md "Notation", copied below) are
evaluated here and compared with what a Path of one transition samples.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from smoothpath.core.errors import InvalidInput
from smoothpath.core.geometry.path import Path
from smoothpath.core.geometry.pose_table import HeadingTable, PoseTable
from smoothpath.core.geometry.turn import turn_pieces
from smoothpath.core.profiles import (
    MAX_PAPER_TURN,
    MAX_TURN_ANGLE,
    make_profile,
    paper_from_transition,
    paper_profile,
    transition_from_paper,
    turn_family,
)
from smoothpath.core.shapes.shape import TanhTanShape
from smoothpath.core.shapes.tuning import Limits, tune

SEED = 3
#: Random paper parameter sets.
N_PAPER = 40
SAMPLES = 500
#: Path-sampled k, k', k'' vs the paper's closed forms, relative to the peak of each
#: quantity (dimensionless): d s + f and tan(.) near +-pi/2 are evaluated differently
#: on the two sides, which costs a few 1e-14 relative (observed <= 4e-14).
PAPER_FORM_REL_TOL = 1e-12
#: paper_from_transition(transition_from_paper(.)) round trip (relative, max(1, |x|)).
ROUND_TRIP_TOL = 1e-12
#: End poses of the same curve computed two ways (m, rad), relative to max(1 m, length).
POSE_TOL = 1e-12
#: Unit rise end pose literal (NOTES.md point 7) and its tolerance (m).
UNIT_RISE_END = (0.97812364, 0.14138958, 0.5)
UNIT_RISE_LITERAL_TOL = 5e-9


def _paper_derivatives(a, b, c, d, f, s):
    t = np.tan(d * s + f)
    w = 1.0 + t * t
    sech2 = 1.0 / np.cosh(c * t) ** 2
    k = a * np.tanh(c * t) + b
    k1 = a * c * d * w * sech2
    k2 = a * d * d * 2 * c * w * sech2 * (t - c * w * np.tanh(c * t))
    return k, k1, k2


def _random_paper(rng):
    a = float(rng.uniform(0.1, 5.0)) * (1 if rng.random() < 0.5 else -1)
    b = float(rng.uniform(-5.0, 5.0))
    c = float(rng.uniform(0.2, 10.0))
    d = float(math.exp(rng.uniform(math.log(0.2), math.log(10.0))))
    f = float(rng.uniform(-10.0, 10.0))
    return a, b, c, d, f


def test_paper_closed_forms_match_sampled_transition():
    rng = np.random.default_rng(SEED)
    with np.errstate(over="ignore"):
        for _ in range(N_PAPER):
            a, b, c, d, f = _random_paper(rng)
            k0, k1, L, s1, s2 = transition_from_paper(a, b, c, d, f)
            path = Path([("transition", L, k0, k1)], heading_table=HeadingTable(TanhTanShape(c)))
            u = L * rng.uniform(0.0, 1.0, SAMPLES)
            out = path.sample(u)
            k, dk, d2k = _paper_derivatives(a, b, c, d, f, s1 + u)
            for got, want in ((out["curvature"], k), (out["curvature_rate"], dk), (out["curvature_accel"], d2k)):
                scale = np.abs(want).max()
                assert np.abs(got - want).max() <= PAPER_FORM_REL_TOL * scale, (a, b, c, d, f)


def test_paper_peak_of_k_prime_is_a_c_d_for_c_at_least_one():
    """max |k'| = |a| c d for c >= 1 (NOTES.md point 4), via true_maxima of a paper profile."""
    for a, c, d in ((0.5, 1.0, math.pi), (-2.0, 3.0, 0.7), (1.5, 10.0, 2.0)):
        prof = paper_profile(a, 0.3, c, d, 0.1)
        assert prof.maxima["curvature_rate"] == pytest.approx(abs(a) * c * d, rel=1e-14)


def test_paper_transition_round_trip():
    rng = np.random.default_rng(SEED + 1)
    for _ in range(200):
        a, b, c, d, f = _random_paper(rng)
        k0, k1, L, s1, s2 = transition_from_paper(a, b, c, d, f)
        assert s2 - s1 == pytest.approx(L, rel=1e-15)
        back = paper_from_transition(k0, k1, L, c, s1)
        for name, want in zip("abcdf", (a, b, c, d, f)):
            assert abs(back[name] - want) <= ROUND_TRIP_TOL * max(1.0, abs(want)), name
        assert back["s1"] == s1
        assert abs(back["s2"] - s2) <= ROUND_TRIP_TOL * max(1.0, abs(s2))
    for _ in range(200):
        k0, k1 = rng.uniform(-5, 5, 2)
        L = float(rng.uniform(0.1, 10.0))
        s1 = float(rng.uniform(-10, 10))
        p = paper_from_transition(k0, k1, L, 1.0, s1)
        got = transition_from_paper(p["a"], p["b"], p["c"], p["d"], p["f"])
        for g, w in zip(got, (k0, k1, L, s1, s1 + L)):
            assert abs(g - w) <= ROUND_TRIP_TOL * max(1.0, abs(w))


def test_figure_4_parameters_give_interval_minus_one_to_zero():
    k0, k1, L, s1, s2 = transition_from_paper(0.5, 0.5, 1.0, math.pi, 0.5 * math.pi)
    assert (s1, s2) == (-1.0, 0.0)
    assert (k0, k1, L) == (0.0, 1.0, 1.0)


# -- make_profile ------------------------------------------------------------------------

TUNINGS = [
    (Limits(1.0), 1.0),
    (Limits(2.0, 3.0), "auto"),
    (Limits(0.5, None, 0.1), "auto"),
    (Limits(4.0, 20.0, 50.0), 2.0),
]
TUNING_IDS = ["unit", "sigma", "rho", "both"]
#: A slow rate bound: the full transition turns by L1 ~ 28 rad > BETA_MAX = 8 pi.
LONG = (Limits(1.0, 0.05), "auto")


def _setup(limits, c):
    tuning = tune(limits, c)
    return tuning, PoseTable(tuning)


def _end_curvatures(prof):
    out = prof.path.sample(np.array([0.0, prof.path.length]))
    return tuple(out["curvature"])


@pytest.mark.parametrize("limits, c", TUNINGS, ids=TUNING_IDS)
def test_rise_fall_reversal_end_curvatures_and_length(limits, c):
    tuning, table = _setup(limits, c)
    k = tuning.k_max
    cases = {
        "rise": ((0.0, k), tuning.transition_length),
        "fall": ((k, 0.0), tuning.transition_length),
        "reversal": ((-k, k), tuning.length_hat(2.0) / k),
    }
    for kind, (ends, length) in cases.items():
        prof = make_profile(tuning, table, kind)
        assert _end_curvatures(prof) == pytest.approx(ends, abs=1e-15 * k)
        assert prof.path.length == pytest.approx(length, rel=1e-15)
        assert prof.parameters["transition_length"] == pytest.approx(length, rel=1e-15)
        assert prof.maxima["curvature"] == pytest.approx(k, rel=1e-15)
        assert prof.end_pose == prof.path.end
        assert prof.turn is None


@pytest.mark.parametrize("limits, c", TUNINGS, ids=TUNING_IDS)
def test_turn_profile_end_curvatures_and_length(limits, c):
    tuning, table = _setup(limits, c)
    k = tuning.k_max
    for angle in (0.3 * table.L1, -(table.L1 + 1.0), 0.0):
        prof = make_profile(tuning, table, "turn", turn_angle=angle)
        if angle != 0.0:
            assert _end_curvatures(prof) == (0.0, 0.0)
        assert prof.parameters["transition_length"] == pytest.approx(tuning.transition_length, rel=1e-15)
        assert prof.turn["angle"] == angle
        assert prof.turn["kind"] == ("small" if abs(angle) < table.L1 else "large")
        assert prof.turn["direction"] == ("L" if angle >= 0 else "R")
        assert prof.end_pose[2] == pytest.approx(angle, abs=1e-12)
        if prof.turn["kind"] == "large":
            assert prof.turn["peak_curvature"] == k


@pytest.mark.parametrize("limits, c", TUNINGS, ids=TUNING_IDS)
def test_fall_is_the_mirror_of_the_rise(limits, c):
    """k_fall(u) = k_rise(L - u)  =>  z_fall = exp(i phi) conj(z_rise), same heading phi."""
    tuning, table = _setup(limits, c)
    rx, ry, phi = make_profile(tuning, table, "rise").end_pose
    fx, fy, fphi = make_profile(tuning, table, "fall").end_pose
    L = tuning.transition_length
    assert fphi == pytest.approx(phi, abs=1e-15)
    assert abs(fx - (rx * math.cos(phi) + ry * math.sin(phi))) <= POSE_TOL * max(1.0, L)
    assert abs(fy - (rx * math.sin(phi) - ry * math.cos(phi))) <= POSE_TOL * max(1.0, L)
    # the curvature profile itself is reversed
    rise = make_profile(tuning, table, "rise").path
    fall = make_profile(tuning, table, "fall").path
    u = np.linspace(0.0, L, 101)
    assert np.allclose(fall.sample(u)["curvature"], rise.sample(L - u)["curvature"], rtol=0, atol=1e-12 * tuning.k_max)


def test_paper_form_of_figure_4_equals_the_unit_rise():
    tuning, table = _setup(Limits(1.0), 1.0)
    rise = make_profile(tuning, table, "rise")
    paper = paper_profile(0.5, 0.5, 1.0, math.pi, 0.5 * math.pi)
    for a, b in zip(paper.end_pose, rise.end_pose):
        assert abs(a - b) <= POSE_TOL
    for a, b in zip(paper.end_pose, UNIT_RISE_END):
        assert abs(a - b) <= UNIT_RISE_LITERAL_TOL
    assert paper.parameters["s1"] == -1.0 and paper.parameters["s2"] == 0.0
    for name, want in zip("abcdf", (0.5, 0.5, 1.0, math.pi, 0.5 * math.pi)):
        assert paper.parameters[name] == want
    # make_profile reports the same curve on s in [0, L] (f = -pi/2): a shift of s by 1
    for name, want in zip("abcdf", (0.5, 0.5, 1.0, math.pi, -0.5 * math.pi)):
        assert rise.parameters[name] == pytest.approx(want, abs=1e-15)
    assert (rise.parameters["s1"], rise.parameters["s2"]) == (0.0, 1.0)
    s = np.linspace(0.0, 1.0, 201)
    for key in ("curvature", "curvature_rate", "curvature_accel", "x", "y", "heading"):
        assert np.allclose(paper.path.sample(s)[key], rise.path.sample(s)[key], rtol=0, atol=1e-13), key


@pytest.mark.parametrize("limits, c", TUNINGS, ids=TUNING_IDS)
@pytest.mark.parametrize("count", [1, 5, 12])
def test_turn_family_shapes_and_headings(limits, c, count):
    tuning, table = _setup(limits, c)
    fam = turn_family(tuning, table, count)
    L1 = table.L1
    for name in ("small", "large"):
        for key in ("x", "y", "heading", "angle"):
            assert fam[name][key].shape == (count,)
    small, large = fam["small"]["heading"], fam["large"]["heading"]
    assert np.all(np.diff(small) > 0) and np.all(np.diff(large) > 0)
    assert np.all(small > 0) and np.all(small <= L1)
    assert small[-1] == pytest.approx(L1, rel=1e-15)
    assert np.all(large > L1)


@pytest.mark.parametrize("limits, c", TUNINGS + [LONG], ids=TUNING_IDS + ["long"])
def test_turn_family_poses_match_built_turns(limits, c):
    tuning, table = _setup(limits, c)
    fam = turn_family(tuning, table, 20)
    k = tuning.k_max
    for name in ("small", "large"):
        for x, y, delta in zip(fam[name]["x"], fam[name]["y"], fam[name]["heading"]):
            pieces, _ = turn_pieces(table, float(delta), k)
            path = Path(pieces, heading_table=table.heading)
            tol = POSE_TOL * max(1.0, path.length)
            assert abs(path.end[0] - x) <= tol and abs(path.end[1] - y) <= tol, (name, delta)
            assert path.end[2] == pytest.approx(delta, abs=1e-12)


def test_unknown_kind_is_invalid():
    tuning, table = _setup(Limits(1.0), 1.0)
    with pytest.raises(InvalidInput) as exc:
        make_profile(tuning, table, "spiral")
    assert exc.value.field == "kind"


@pytest.mark.parametrize("angle", [None, float("nan"), float("inf")])
def test_turn_without_a_finite_angle_is_invalid(angle):
    tuning, table = _setup(Limits(1.0), 1.0)
    with pytest.raises(InvalidInput) as exc:
        make_profile(tuning, table, "turn", turn_angle=angle)
    assert exc.value.field == "turn_angle"


@pytest.mark.parametrize("angle", [4 * math.pi * (1 + 1e-12), -4 * math.pi - 1e-9, 100.0])
def test_turn_angle_beyond_four_pi_is_invalid(angle):
    tuning, table = _setup(Limits(1.0), 1.0)
    with pytest.raises(InvalidInput) as exc:
        make_profile(tuning, table, "turn", turn_angle=angle)
    assert exc.value.field == "turn_angle"


@pytest.mark.parametrize("angle", [MAX_TURN_ANGLE, -MAX_TURN_ANGLE])
def test_turn_angle_of_four_pi_is_accepted(angle):
    tuning, table = _setup(Limits(1.0), 1.0)
    prof = make_profile(tuning, table, "turn", turn_angle=angle)
    assert prof.end_pose[2] == pytest.approx(angle, abs=1e-12)


@pytest.mark.parametrize(
    "kw, field",
    [
        ({"c": 0.1}, "paper.c"),
        ({"c": 11.0}, "paper.c"),
        ({"d": 0.0}, "paper.d"),
        ({"d": -1.0}, "paper.d"),
        ({"d": float("inf")}, "paper.d"),
    ],
)
def test_invalid_paper_parameters_name_their_field(kw, field):
    args = dict(a=0.5, b=0.5, c=1.0, d=math.pi, f=0.5 * math.pi)
    args.update(kw)
    with pytest.raises(InvalidInput) as exc:
        paper_profile(**args)
    assert exc.value.field == field


def test_a_paper_form_past_its_turning_cap_is_refused_and_one_below_it_is_exact():
    """The paper form's cost grows with its turning (a quadrature panel per 0.3 rad): one turning
    just below MAX_PAPER_TURN is built, its heading change that of its curvature's integral
    (L (k0 + k1) / 2, the bump being point-symmetric); one just past it is refused naming paper."""
    for turn, c in ((0.99 * MAX_PAPER_TURN, 1.0), (0.99 * MAX_PAPER_TURN, 0.2)):
        # a = b = 1: k from 0 to 2 over L = pi / d, turning 2 L
        d = 2.0 * math.pi / turn
        k0, k1, L, _, _ = transition_from_paper(1.0, 1.0, c, d, 0.0)
        assert L * max(abs(k0), abs(k1)) == pytest.approx(turn, rel=1e-12)
        heading = paper_profile(1.0, 1.0, c, d, 0.0).end_pose[2]
        want = 0.5 * (k0 + k1) * L
        assert abs(heading - want) <= 1e-9 * want
    with pytest.raises(InvalidInput) as refused:
        paper_profile(1.0, 1.0, 1.0, 2.0 * math.pi / (1.01 * MAX_PAPER_TURN), 0.0)
    assert refused.value.field == "paper" and f"{MAX_PAPER_TURN:g} rad" in str(refused.value)
