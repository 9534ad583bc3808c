"""Figure 8's ratios (bench/run.py, ``make bench``): each round against the references measured
right after it, so that a drift of the machine's speed between rounds falls on both."""

from __future__ import annotations

import pytest


@pytest.fixture(scope="module")
def run(bench_script):
    return bench_script("run")


def test_each_round_is_divided_by_its_own_reference(run):
    # the machine three times slower in the second round, twice in the third: every round is 10 x
    # its reference but the last (12 x); the ratio of the medians would say 12
    case = {"per_item_us": 24.0, "per_round_us": [10.0, 30.0, 24.0]}
    refs = {"core_us": [1.0, 3.0, 2.0]}
    assert run.round_ratio(case, refs, "core_us") == 10.0
    assert case["per_item_us"] / 2.0 == 12.0


def test_no_ratio_without_a_reference_per_round(run):
    case = {"per_item_us": 24.0, "per_round_us": [10.0, 30.0, 24.0]}
    assert run.round_ratio(case, {"core_us": [1.0, 3.0]}, "core_us") is None
    assert run.round_ratio(case, {}, "ompl_us") is None
    assert run.round_ratio({"per_item_us": 24.0}, {"core_us": [1.0]}, "core_us") is None
